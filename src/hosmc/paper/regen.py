"""Regenerate the regression data of the reproduction: ``python -m hosmc.paper.regen [DATA_DIR]``.

Writes ``table1_setpoint.csv`` and ``table2_path_following.csv`` (the paper's Tables 1 and 2 at the default
settings, computed by the functions :func:`hosmc.paper.reproduce` uses) into ``DATA_DIR``, by default the
repository's ``tests/data``. Run it only on purpose, after checking that a change of the numbers is
intended (see tests/data/README.md).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path

from ..scenario import ScenarioError
from ..scenario_io import find_scenario_dir, load
from ..validation import InputError
from .data import BASE_SCENARIOS
from .runs import run_scenario
from .tables import table_rows, write_table_csv

__all__ = ["regen_test_data", "main"]


def regen_test_data(
    data_dir: str | os.PathLike[str] | None = None, scenario_dir: str | os.PathLike[str] | None = None
) -> list[Path]:
    """Rewrite the two regression tables; return their paths.

    Parameters
    ----------
    data_dir : path, optional
        Where to write; default the ``tests/data`` of the repository this module is in (an editable
        install). An installed package has no such directory: then ``data_dir`` is required.
    scenario_dir : path, optional
        The scenario directory (:func:`hosmc.scenario_io.find_scenario_dir`).

    Raises
    ------
    InputError
        No ``data_dir`` given and hosmc does not run from its repository.
    """
    sdir = find_scenario_dir(scenario_dir, required=tuple(b.file for b in BASE_SCENARIOS))
    if data_dir is None:
        repo = Path(__file__).resolve().parents[3]  # src/hosmc/paper/regen.py -> the repository
        if not (repo / "pyproject.toml").is_file() or not (repo / "tests").is_dir():
            raise InputError("hosmc does not run from its repository: give the data directory, "
                             "python -m hosmc.paper.regen DATA_DIR")  # fmt: skip
        data_dir = repo / "tests" / "data"
    ddir = Path(data_dir)
    ddir.mkdir(parents=True, exist_ok=True)
    out = []
    for bs in BASE_SCENARIOS:
        runs = run_scenario(load(sdir / bs.file), keep=False)
        p = ddir / f"{bs.table_stem}.csv"
        write_table_csv(p, table_rows(bs.key, runs))
        out.append(p)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m hosmc.paper.regen [DATA_DIR]``; bad input is one line on stderr and exit code 2."""
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) > 1 or (args and args[0].startswith("-")):
        print("usage: python -m hosmc.paper.regen [DATA_DIR]", file=sys.stderr)
        return 2
    try:
        for p in regen_test_data(args[0] if args else None):
            print(f"wrote {p}")
    except (ScenarioError, InputError) as err:
        print(f"hosmc: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
