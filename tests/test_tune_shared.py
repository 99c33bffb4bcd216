"""Several tuning processes on one Optuna study, the conventional way: two processes optimise
:func:`hosmc.study.tune.tune_objective` on one journal file (or SQLite database) at the same time, and the
study ends with the trials of both, each with the cost hosmc computes for its parameters; trials added
that way to the storage of a ``hosmc tune`` directory are refused by its next run, which keeps its outputs."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

pytest.importorskip("optuna")

from test_tune_spec import STUDY  # noqa: E402

from hosmc.study import tune as tm  # noqa: E402
from hosmc.study.store import StoreError  # noqa: E402
from hosmc.study.tune_spec import load_tune, parse_tune  # noqa: E402

WORKER = """
import sys
import optuna
from hosmc.study.tune import journal_storage, tune_objective
from hosmc.study.tune_spec import load_tune

study_file, kind, where, name, seed, n = sys.argv[1:]
storage = journal_storage(where) if kind == "journal" else where
study = optuna.create_study(study_name=name, storage=storage, direction="minimize", load_if_exists=True,
                            sampler=optuna.samplers.RandomSampler(seed=int(seed)))
study.optimize(tune_objective(load_tune(study_file), workers=1), n_trials=int(n))
"""


def _processes(study_file: Path, kind: str, where: str, name: str, n: int, count: int = 2) -> None:
    """``count`` worker processes at once, ``n`` trials each; they must all succeed."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(Path(tm.__file__).parents[2]), env.get("PYTHONPATH", "")])
    procs = [subprocess.Popen([sys.executable, "-c", WORKER, str(study_file), kind, where, name, str(10 + i),
                               str(n)], env=env, stderr=subprocess.PIPE, text=True) for i in range(count)]  # fmt: skip
    errs = [p.communicate(timeout=600)[1] for p in procs]
    assert [p.returncode for p in procs] == [0] * count, errs


def _storage(kind: str, tmp_path: Path):
    if kind == "journal":
        path = tmp_path / "tune.journal"
        return str(path), lambda: tm.journal_storage(path)
    url = f"sqlite:///{tmp_path / 'tune.db'}"
    return url, lambda: url


# SQLite (an RDB storage) is slow: the journal, Optuna's file storage for processes on one machine, keeps the rule fast
@pytest.mark.parametrize("kind", ["journal", pytest.param("sqlite", marks=pytest.mark.slow)])
def test_two_processes_on_one_study_keep_every_trial(tmp_path: Path, kind: str) -> None:
    import optuna

    study_file = tmp_path / "study.toml"
    study_file.write_text(STUDY)
    where, storage = _storage(kind, tmp_path)
    # the study is created once, then the processes load it (two creating the tables of one SQLite file at the
    # same time may collide; Optuna's `optuna create-study` is that first step)
    optuna.create_study(study_name="shared", storage=storage(), direction="minimize")
    _processes(study_file, kind, where, "shared", n=3)
    st = optuna.load_study(study_name="shared", storage=storage())
    trials = st.get_trials()
    assert sorted(t.number for t in trials) == list(range(6))  # both processes' trials, none lost
    assert all(t.state.name == "COMPLETE" for t in trials)
    assert len({tuple(sorted(t.params.items())) for t in trials}) == 6  # two samplers, two seeds
    # every value is the cost hosmc computes for those parameters, bit for bit
    spec = load_tune(study_file)
    runs = tm._RunSet.of(spec.train, spec.controller)
    evs = tm.evaluate_candidates(spec, runs, [dict(t.params) for t in trials])
    assert [t.value for t in trials] == [ev.cost for ev in evs]
    assert [t.user_attrs["failed_runs"] for t in trials] == [int((ev.status != 0).sum()) for ev in evs]


def test_foreign_trials_in_a_tune_directory_are_refused(tmp_path: Path) -> None:
    """Processes pointed at the storage of a ``hosmc tune`` directory: its next run refuses the trials it
    did not record (one line naming optuna.db) and leaves its outputs as they were."""
    doc = tomllib.loads(STUDY)
    doc["tune"].update(budget=4)
    spec = parse_tune(doc, str(tmp_path / "study.toml"), tmp_path)
    out = tmp_path / "out"
    tm.tune(spec, out, plots=False)
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file() and not p.name.startswith("optuna.db")}
    study_file = tmp_path / "study.toml"
    study_file.write_text(STUDY)
    _processes(study_file, "sqlite", f"sqlite:///{out / tm.STORAGE}", tm.STUDY_NAME, n=1, count=1)
    with pytest.raises(StoreError, match=r"optuna\.db: trial 4 is finished but trials\.jsonl has no cost for it"):
        tm.tune(spec, out, plots=False)
    after = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file() and not p.name.startswith("optuna.db")}
    assert after == before
