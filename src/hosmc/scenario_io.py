"""Scenario file I/O for the command line: find, show and load scenario files.

This module re-exports the loader of :mod:`hosmc.reproduce` under the name the command line uses, so
that ``hosmc run``, ``check`` and ``list`` do not import the paper's pipeline by name.
"""

from __future__ import annotations

import os
from pathlib import Path

from . import reproduce as _rp
from .reproduce import display_path, horizon_overrides, load
from .validation import InputError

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
