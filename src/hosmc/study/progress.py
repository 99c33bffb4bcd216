"""Progress bars of a study (validation of every sample, runs of a sweep): tqdm on stderr."""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["progress_bar"]


def progress_bar(total: int, desc: str, unit: str, enabled: bool, initial: int = 0) -> Any:
    """A tqdm bar on stderr, shown only on a terminal (silent in logs and pipes) and never if not ``enabled``.

    Use it as a context manager or call ``close()``; ``update(n)`` advances it.
    """
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        unit=unit,
        desc=desc,
        disable=None if enabled else True,  # None: tqdm shows the bar only when stderr is a terminal
        file=sys.stderr,
        mininterval=0.25,
        smoothing=0.1,
        dynamic_ncols=True,
    )
