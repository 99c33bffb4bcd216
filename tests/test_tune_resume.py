"""``hosmc tune`` killed at any instant resumes to the uninterrupted result; an edited ``optuna.db`` is refused.

A kill can land between any two writes to disk (each SQLite commit is atomic, each record line is
written in one call): the in-process test stops the run at every such write in turn, including inside
Optuna's ask, where a trial is stored before its parameters; the subprocess test kills a real
``hosmc tune`` with SIGKILL at random instants."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

optuna = pytest.importorskip("optuna")

from test_tune_spec import STUDY  # noqa: E402

from hosmc import cli  # noqa: E402
from hosmc.study import tune as tm  # noqa: E402
from hosmc.study import tune_record  # noqa: E402
from hosmc.study.store import StoreError  # noqa: E402
from hosmc.study.tune_spec import parse_tune  # noqa: E402

WRITES = ("create_new_trial", "_set_trial_param", "set_trial_state_values", "set_trial_system_attr",
          "set_trial_user_attr")  # fmt: skip


class _Killed(BaseException):
    """Not an Exception: nothing in the code under test may catch it, as nothing catches SIGKILL."""


def _spec(tmp_path: Path, **tune: object):
    doc = tomllib.loads(STUDY)
    doc["study"]["samples"] = 2
    doc["tune"].update({"budget": 6, "batch": 3, **tune})
    return parse_tune(doc, str(tmp_path / "study.toml"), tmp_path)


class _Faults:
    """Counts the writes of a tuning run (storage commits, record lines) and stops it at write ``at``."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.n, self.at = 0, -1
        rdb = optuna.storages.RDBStorage
        for name in WRITES:
            real = getattr(rdb, name)
            monkeypatch.setattr(rdb, name, self._wrap(real))
        real_append = tune_record.TrialRecord._append

        def append(rec, lines, sync):
            self.n += 1
            if self.n == self.at:  # a line torn by the kill
                text = "".join(lines)
                real_append(rec, [text[: len(text) // 2]], sync)
                raise _Killed
            return real_append(rec, lines, sync)

        monkeypatch.setattr(tune_record.TrialRecord, "_append", append)

    def _wrap(self, real):
        def write(*a, **k):
            self.n += 1
            if self.n == self.at:
                raise _Killed
            return real(*a, **k)

        return write

    def run(self, spec, out: Path, at: int = -1):
        self.n, self.at = 0, at
        return tm.tune(spec, out, plots=False)


@pytest.mark.parametrize(
    ("sampler", "step"),
    # fast: CMA-ES, the shipped studies' sampler; TPE with every write in the slow variant only
    [("cmaes", 9), pytest.param("tpe", 7, marks=pytest.mark.slow), pytest.param("cmaes", 1, marks=pytest.mark.slow),
     pytest.param("tpe", 1, marks=pytest.mark.slow)],
)  # fmt: skip
def test_a_kill_at_every_write_resumes_to_the_uninterrupted_run(
    tmp_path: Path, monkeypatch, sampler: str, step: int
) -> None:
    """Killed at write k (every ``step``-th write of a run; every one in the slow variant), then resumed."""
    spec = _spec(tmp_path, sampler=sampler)
    faults = _Faults(monkeypatch)
    full = faults.run(spec, tmp_path / "full")
    n_writes = faults.n
    assert n_writes > 3 * spec.budget  # several writes per trial: a kill may fall inside the ask
    csv = (tmp_path / "full" / "trials.csv").read_bytes()
    for at in range(1 + step // 2, n_writes + 1, step):
        out = tmp_path / f"k{at}"
        with pytest.raises(_Killed):
            faults.run(spec, out, at=at)
        res = faults.run(spec, out)  # the same command again
        assert res.trial_values == full.trial_values, at
        assert res.best_params == full.best_params, at
        assert (out / "trials.csv").read_bytes() == csv, at
        res = faults.run(spec, out)  # and every later rerun too
        assert res.computed == 0 and res.trial_values == full.trial_values, at


def test_a_trial_killed_inside_the_ask_is_asked_again(tmp_path: Path, monkeypatch) -> None:
    spec = _spec(tmp_path)
    faults = _Faults(monkeypatch)
    full = faults.run(spec, tmp_path / "full")
    # stop at the second parameter of trial 1: a trial with one of its three parameters
    calls = {"n": 0}
    real = optuna.storages.RDBStorage._set_trial_param

    def param(self, trial_id, name, *a, **k):
        calls["n"] += 1
        if calls["n"] == 5:  # trial 0 (enqueued) stores 3, trial 1 its first, then this one
            raise _Killed
        return real(self, trial_id, name, *a, **k)

    monkeypatch.setattr(optuna.storages.RDBStorage, "_set_trial_param", param)
    with pytest.raises(_Killed):
        tm.tune(spec, tmp_path / "r", plots=False)
    monkeypatch.setattr(optuna.storages.RDBStorage, "_set_trial_param", real)
    left = optuna.load_study(study_name=tm.STUDY_NAME, storage=f"sqlite:///{tmp_path / 'r' / tm.STORAGE}")
    partial = [t for t in left.get_trials() if t.number == 1][0]
    assert 0 < len(partial.params) < len(spec.params)  # really half-asked
    res = tm.tune(spec, tmp_path / "r", plots=False)
    assert res.trial_values == full.trial_values and res.best_params == full.best_params


def _edit(db: Path, sql: str) -> None:
    con = sqlite3.connect(db)
    con.execute(sql)
    con.commit()
    con.close()


@pytest.mark.parametrize(
    "sql",
    [
        "UPDATE trial_values SET value = 0.0 WHERE trial_id = (SELECT trial_id FROM trials WHERE number = 4)",
        "UPDATE trial_params SET param_value = param_value * 1.5 WHERE param_id = (SELECT MIN(param_id) FROM "
        "trial_params WHERE trial_id = (SELECT trial_id FROM trials WHERE number = 2))",
    ],
    ids=["value", "param"],
)
def test_an_edited_storage_is_refused_naming_the_file(tmp_path: Path, monkeypatch, sql: str, capsys) -> None:
    spec = _spec(tmp_path)
    out = tmp_path / "t"
    tm.tune(spec, out, plots=False)
    best = (out / "best.toml").read_bytes()
    _edit(out / tm.STORAGE, sql)
    with pytest.raises(StoreError, match=r"optuna\.db: trial \d does not match what the run recorded"):
        tm.tune(spec, out, plots=False)
    assert (out / "best.toml").read_bytes() == best  # the earlier result is kept


def test_a_damaged_storage_is_a_one_line_error(tmp_path: Path, capsys) -> None:
    study = tmp_path / "study.toml"
    study.write_text(STUDY.replace("budget = 8", "budget = 4"))
    out = tmp_path / "t"
    assert cli.main(["tune", str(study), "--out", str(out), "--no-plots", "--no-progress"]) == 0
    db = out / tm.STORAGE
    data = bytearray(db.read_bytes())
    data[0:100] = os.urandom(100)  # the SQLite header
    db.write_bytes(bytes(data))
    capsys.readouterr()
    assert cli.main(["tune", str(study), "--out", str(out), "--no-plots", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "optuna.db" in err and "Traceback" not in err, err


_CHILD = """
import sys
from hosmc.study.tune import tune
print("imported", flush=True)
tune(sys.argv[1], sys.argv[2], plots=False)
"""


@pytest.mark.parametrize("n_kills", [2, pytest.param(8, marks=pytest.mark.slow)])
def test_sigkill_at_random_instants_then_resume(tmp_path: Path, n_kills: int) -> None:
    """A real process killed with SIGKILL at random instants of its tuning, several times, then resumed."""
    doc = STUDY.replace("samples = 4", "samples = 2").replace("budget = 8", "budget = 12").replace(
        "batch = 4", "batch = 2")  # fmt: skip
    study = tmp_path / "study.toml"
    study.write_text(doc)
    full = tm.tune(study, tmp_path / "full", plots=False)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(tm.__file__).parents[2]),
                                                         os.environ.get("PYTHONPATH", "")])}  # fmt: skip
    rng = np.random.default_rng(n_kills)
    out = tmp_path / "killed"
    kills = 0
    for _ in range(n_kills):
        p = subprocess.Popen([sys.executable, "-c", _CHILD, str(study), str(out)], env=env, stdout=subprocess.PIPE)
        assert p.stdout is not None and p.stdout.readline() == b"imported\n"
        # a random instant of the tuning itself (its length is that of the run above, in this process)
        try:
            p.wait(timeout=float(rng.uniform(0.0, 1.2)) * full.wall_time_s)
        except subprocess.TimeoutExpired:
            p.send_signal(signal.SIGKILL)
            kills += 1
        p.wait()
        p.stdout.close()
    res = tm.tune(study, out, plots=False)
    assert kills >= 1
    assert res.trial_values == full.trial_values and res.best_params == full.best_params
    assert (out / "trials.csv").read_bytes() == (tmp_path / "full" / "trials.csv").read_bytes()


def test_a_full_disk_during_tune_is_a_one_line_error(tmp_path: Path, monkeypatch, capsys) -> None:
    """SQLite's 'database or disk is full' (SQLAlchemy's OperationalError) and ENOSPC on the record: one line
    naming the file, exit 2; the rerun after space is freed resumes to the uninterrupted result."""
    import errno

    import sqlalchemy.exc

    study = tmp_path / "study.toml"
    study.write_text(STUDY.replace("budget = 8", "budget = 4"))
    argv = ["tune", str(study), "--no-plots", "--no-progress"]
    assert cli.main([*argv, "--out", str(tmp_path / "full")]) == 0
    capsys.readouterr()
    real = optuna.storages.RDBStorage.set_trial_state_values
    calls = {"n": 0}

    def full(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 3:
            raise sqlalchemy.exc.OperationalError("UPDATE trials", {}, sqlite3.OperationalError("database or disk "
                                                                                               "is full"))  # fmt: skip
        return real(self, *a, **k)

    monkeypatch.setattr(optuna.storages.RDBStorage, "set_trial_state_values", full)
    out = tmp_path / "t"
    assert cli.main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "optuna.db: cannot be used (database or disk is full)" in err, err
    monkeypatch.undo()

    def enospc(rec, lines, sync):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(tune_record.TrialRecord, "_write", enospc)
    assert cli.main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "trials.jsonl: cannot be written (No space left on device)" in err, err
    monkeypatch.undo()
    assert cli.main([*argv, "--out", str(out)]) == 0
    assert (out / "trials.csv").read_bytes() == (tmp_path / "full" / "trials.csv").read_bytes()


def test_a_storage_without_the_study_is_named(tmp_path: Path) -> None:
    spec = _spec(tmp_path)
    out = tmp_path / "t"
    tm.tune(spec, out, budget=3, plots=False)
    db = out / tm.STORAGE
    db.unlink()
    sqlite3.connect(db).close()  # an empty SQLite file where the storage was
    with pytest.raises(StoreError, match=r"optuna\.db: (holds no study|cannot be used)"):
        tm.tune(spec, out, plots=False)
