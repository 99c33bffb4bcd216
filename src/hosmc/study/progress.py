"""Progress bars of long jobs (validation of every sample, runs of a sweep, trials of a tuning, the steps of
the reproduction): tqdm on stderr."""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["progress_bar", "format_duration"]


def progress_bar(
    total: int, desc: str, unit: str, enabled: bool, initial: int = 0, *, terminal_only: bool = True
) -> Any:
    """A tqdm bar on stderr, never shown if not ``enabled``.

    Use it as a context manager or call ``close()``; ``update(n)`` advances it.

    Parameters
    ----------
    total : int
        Number of units of the whole job: the bar is at 100 % after ``total`` updates of 1.
    desc, unit : str
        The bar's label and the name of one unit.
    enabled : bool
        Show the bar (subject to ``terminal_only``).
    initial : int
        Units already done (a resumed job).
    terminal_only : bool
        Show the bar only when stderr is a terminal (silent in logs and pipes). ``False`` shows it on any
        stderr, for jobs whose log should say how far they got.
    """
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        unit=unit,
        desc=desc,
        # None: tqdm shows the bar only when stderr is a terminal
        disable=(None if terminal_only else False) if enabled else True,
        file=sys.stderr,
        mininterval=0.25,
        smoothing=0.1,
        dynamic_ncols=True,
        leave=True,
    )


def format_duration(seconds: float) -> str:
    """A wall time for people: ``"42.0 s"`` below a minute, ``"8 min 45 s"`` above.

    >>> format_duration(42.04), format_duration(525.4)
    ('42.0 s', '8 min 45 s')
    """
    if not seconds >= 60.0:
        return f"{seconds:.1f} s"
    m, s = divmod(round(seconds), 60)
    return f"{m} min {s} s"
