"""Scenario file I/O for the command line: find, show and load scenario files.

``hosmc run``, ``check`` and ``list`` read scenario files through this module, never through the paper's
pipeline. :func:`find_scenario_dir` and :func:`horizon_overrides` are those of :mod:`hosmc.reproduce`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from . import reproduce as _rp
from .reproduce import horizon_overrides
from .scenario import Scenario, apply_override, load_document, parse_scenario
from .validation import InputError, check_number

__all__ = ["load", "horizon_overrides", "find_scenario_dir", "display_path"]


def find_scenario_dir(explicit: str | os.PathLike[str] | None = None) -> Path:
    """The directory of the shipped scenarios (see :func:`hosmc.reproduce.find_scenario_dir`).

    A directory that cannot be found is bad input (an :class:`~hosmc.validation.InputError`).
    """
    try:
        return _rp.find_scenario_dir(explicit)
    except InputError:
        raise
    except ValueError as err:
        raise InputError(str(err)) from None


def display_path(path: Path) -> str:
    """``path`` relative to the working directory when it is below it (shorter, stable messages).

    A path that cannot be resolved (a symlink loop) is shown as given.
    """
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:  # not below the working directory
        return str(path)
    except (OSError, RuntimeError):  # a symlink loop cannot be resolved: relative as written, if it is
        try:
            return str(path.absolute().relative_to(Path.cwd()))
        except ValueError:
            return str(path)


def load(
    path: str | os.PathLike[str], *, horizon: float | None = None, overrides: Mapping[str, Any] | None = None
) -> Scenario:
    """Read, merge, override and validate a scenario file; ``horizon`` [s] shortens it.

    See :func:`hosmc.reproduce.horizon_overrides` for what a shorter horizon scales.
    """
    p = Path(path)
    src = display_path(p)
    doc = load_document(p, source=src)
    for k, v in (overrides or {}).items():
        apply_override(doc, k, v, src)
    if horizon is not None:
        h = check_number("load", "horizon", horizon, lo=0.0, lo_open=True)
        for k, v in horizon_overrides(doc, h, src).items():
            apply_override(doc, k, v, src)
    return parse_scenario(doc, src)
