"""The Optuna side of ``hosmc tune``: the storage, the seeded samplers, the rounds of asked and told trials,
and the reconciliation of the storage with the run's record (:mod:`hosmc.study.tune`, "Determinism and
resuming")."""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .store import StoreError
from .tune_cost import DaskCandidates, _RunSet, evaluate_candidates
from .tune_record import TrialRecord, reconcile
from .tune_spec import TuneSpec, is_within

__all__ = ["STORAGE", "STUDY_NAME", "journal_storage", "tune_objective"]

STORAGE, STUDY_NAME = "optuna.db", "hosmc-tune"


def _optuna() -> Any:
    """Optuna, quiet (a missing extra is a ModuleNotFoundError that the CLI turns into an install hint)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def _sampler_seed(spec: TuneSpec, number: int) -> int:
    return int(np.random.SeedSequence(spec.seed, spawn_key=(number,)).generate_state(1)[0])


def _storage(optuna: Any, path: Path) -> Any:
    """Optuna's SQLite storage at ``path``, in write-ahead-log mode with ``synchronous = NORMAL``.

    Every trial commits several times (its parameters one by one); with SQLite's default rollback journal
    each commit waits for the disk, which made the storage cost more than the simulation of a small
    training set (benchmarks/tune.py). In WAL mode a commit survives a killed process; only a power loss
    may lose the last trials (never the database), and those are recomputed identically on resume.
    """
    import sqlalchemy

    st = optuna.storages.RDBStorage(f"sqlite:///{path.resolve()}")

    def pragmas(conn: Any, _record: Any) -> None:
        cur = conn.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute("PRAGMA synchronous=NORMAL")
        cur.close()

    sqlalchemy.event.listen(st.engine, "connect", pragmas)
    st.engine.dispose()  # connections opened before the listener reconnect with the pragmas
    return st


def _sampler(optuna: Any, spec: TuneSpec, number: int) -> Any:
    """A fresh sampler for trial ``number``, seeded from (seed, number): the same on every rerun."""
    s = _sampler_seed(spec, number)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ExperimentalWarning of options, nothing to act on
        if spec.sampler == "tpe":
            return optuna.samplers.TPESampler(
                seed=s, n_startup_trials=min(10, max(1, spec.budget // 4)), multivariate=True, constant_liar=True,
                warn_independent_sampling=False,
            )  # fmt: skip
        x0 = spec.start if is_within(spec, spec.start) else None
        return optuna.samplers.CmaEsSampler(
            x0=x0, seed=s, n_startup_trials=0, warn_independent_sampling=False,
            independent_sampler=optuna.samplers.RandomSampler(seed=s),
        )  # fmt: skip


def _distributions(optuna: Any, spec: TuneSpec) -> dict[str, Any]:
    return {p.name: optuna.distributions.FloatDistribution(p.low, p.high, log=p.log) for p in spec.params}


def _delete_trials(storage: Any, trial_ids: Sequence[int]) -> None:
    """Delete trials from Optuna's SQLite storage (every table that refers to them), in one transaction.

    Optuna has no API to delete a trial; a trial a killed run left half-asked must go so that asking it
    again gives it the same number (Optuna numbers a trial by the trials before it)."""
    import sqlalchemy

    with storage.engine.begin() as conn:
        tables = [r[0] for r in conn.execute(sqlalchemy.text("SELECT name FROM sqlite_master WHERE type = 'table'"))]
        for name in tables:
            cols = [r[1] for r in conn.execute(sqlalchemy.text(f'PRAGMA table_info("{name}")'))]
            if "trial_id" in cols and name != "trials":
                for tid in trial_ids:
                    conn.execute(sqlalchemy.text(f'DELETE FROM "{name}" WHERE trial_id = :t'), {"t": tid})
        for tid in trial_ids:
            conn.execute(sqlalchemy.text("DELETE FROM trials WHERE trial_id = :t"), {"t": tid})


def _open_study(optuna: Any, spec: TuneSpec, out: Path, record: TrialRecord) -> Any:
    """Optuna's study in ``out``, created if missing and checked against the run's record.

    A new storage is made under a temporary name and renamed into place once Optuna has set it up, so a
    kill never leaves a half-made ``optuna.db``. An existing one is reconciled with ``trials.jsonl``
    (:func:`hosmc.study.tune_record.reconcile`): a trial the record does not know was being asked when
    the run was killed and is deleted, to be asked again."""
    db = out / STORAGE
    if not db.exists():
        tmp = out / f".{STORAGE}.tmp"
        for p in (tmp, tmp.with_name(tmp.name + "-journal")):
            p.unlink(missing_ok=True)
        st = optuna.storages.RDBStorage(f"sqlite:///{tmp.resolve()}")  # rollback journal: one file once closed
        optuna.create_study(study_name=STUDY_NAME, storage=st, direction="minimize")
        st.engine.dispose()
        os.replace(tmp, db)
    storage = _storage(optuna, db)
    try:
        study = optuna.load_study(study_name=STUDY_NAME, storage=storage)
    except KeyError:  # a valid SQLite file without the study: not this run's storage
        raise StoreError(db, f"holds no study '{STUDY_NAME}' (not the storage of a hosmc tuning run); delete the "
                         "output directory to start over, or use another --out") from None  # fmt: skip
    stale = reconcile(study.get_trials(deepcopy=False), record.read(), db)
    if stale:
        _delete_trials(storage, [t._trial_id for t in stale])
        study = optuna.load_study(study_name=STUDY_NAME, storage=storage)  # a fresh cache of the trials
    if not study.get_trials(deepcopy=False) and is_within(spec, spec.start):
        study.enqueue_trial(dict(spec.start))  # trial 0: the starting point (one atomic insert)
    return study


def study_path(study: Any) -> str:
    """The storage file of an Optuna study (for messages)."""
    url = str(getattr(getattr(study, "_storage", None), "url", "") or getattr(
        getattr(getattr(study, "_storage", None), "_backend", None), "url", ""))  # fmt: skip
    return url.removeprefix("sqlite:///") or STORAGE


def _optimise(
    optuna: Any,
    spec: TuneSpec,
    study: Any,
    record: TrialRecord,
    train: _RunSet,
    workers: int | None,
    specialize: bool,
    bar: Any,
    on_round: Callable[[int], None] | None,
    stop: int,
    dask: DaskCandidates | None = None,
) -> int:
    """Run the rounds still missing, until ``stop`` trials are told (whole rounds); return the number of
    trials computed by this call. ``dask``: the rounds' runs on a Dask cluster (the same values); the study
    and its storage stay in this process."""
    TS = optuna.trial.TrialState
    dists = _distributions(optuna, spec)
    computed = 0
    while True:
        trials = sorted(study.get_trials(deepcopy=False), key=lambda t: t.number)
        finished = [t for t in trials if t.state.is_finished()]
        n_fin = len(finished)
        if n_fin >= min(stop, spec.budget):
            return computed
        if [t.number for t in finished] != list(range(n_fin)):
            raise StoreError(study_path(study), "the trials in storage are not those of a hosmc tuning run")
        end = min((n_fin // spec.batch + 1) * spec.batch, spec.budget)
        running = [t for t in trials if t.state == TS.RUNNING]
        for number in range(n_fin + len(running), end):
            study.sampler = _sampler(optuna, spec, number)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                t = study.ask(dists)
            if t.number != number:
                raise StoreError(study_path(study), f"trial {t.number} was created where {number} was expected")
            record.asked(number, t.params)
        batch = [t for t in sorted(study.get_trials(deepcopy=False), key=lambda t: t.number) if n_fin <= t.number < end]
        evals = evaluate_candidates(spec, train, [dict(t.params) for t in batch], workers=workers,
                                    specialize=specialize, dask=dask)  # fmt: skip
        record.told([(t.number, dict(t.params), ev.cost) for t, ev in zip(batch, evals, strict=True)])
        for t, ev in zip(batch, evals, strict=True):
            study.tell(t.number, ev.cost)
            computed += 1
            bar.update(1)
        if on_round is not None:
            on_round(end)


# -- several processes on one study ----------------------------------------------------------------


def journal_storage(path: str | os.PathLike[str]) -> Any:
    """Optuna's journal storage in the file ``path``, shared by every process that opens it on one machine
    (or on a file system with working locks): Optuna's ``JournalFileBackend`` (``JournalFileStorage``
    before Optuna 4)."""
    optuna = _optuna()
    journal = getattr(optuna.storages, "journal", None)
    backend = getattr(journal, "JournalFileBackend", None) if journal is not None else None
    if backend is None:  # Optuna 3
        backend = optuna.storages.JournalFileStorage
    return optuna.storages.JournalStorage(backend(str(path)))


def tune_objective(
    spec: TuneSpec, *, workers: int | None = None, specialize: bool = False
) -> Callable[[Any], float]:
    """An objective for ``optuna.Study.optimize``: the cost of a trial's parameters on the training draws.

    The way to run several tuning processes on one Optuna study: each process opens the same study in a
    storage they share (:func:`journal_storage`, or an RDB URL such as ``sqlite:///tune.db`` or a
    PostgreSQL server) and calls ``study.optimize(tune_objective(spec), n_trials=...)``; Optuna's storage
    keeps every trial of every process. The search space is the study's ``[tune.params]``, the cost its
    ``[tune.cost]`` and aggregate, the same as :func:`hosmc.study.tune.tune` computes for the same
    parameters. Which parameters are tried depends on the order in which the processes ask, so such a
    study is not reproducible trial by trial; ``hosmc tune`` is, and writes its own storage.

    Parameters
    ----------
    spec : TuneSpec
        From :func:`hosmc.study.tune_spec.load_tune`.
    workers : int, optional
        Threads of the batch engine per trial (default every core; several processes on one machine share
        the cores).
    specialize : bool
        The loop specialised per controller (same costs).

    Returns
    -------
    callable
        ``objective(trial) -> cost``; the trial's user attribute ``failed_runs`` counts the runs that failed
        (``refused``: the controller's message, when it refuses the parameters).
    """
    optuna = _optuna()
    dists = _distributions(optuna, spec)
    train = _RunSet.of(spec.train, spec.controller)

    def objective(trial: Any) -> float:
        params = {k: trial.suggest_float(k, d.low, d.high, log=d.log) for k, d in dists.items()}
        ev = evaluate_candidates(spec, train, [params], workers=workers, specialize=specialize)[0]
        trial.set_user_attr("failed_runs", int((ev.status != 0).sum()))
        if ev.refused:
            trial.set_user_attr("refused", ev.refused)
        return ev.cost

    return objective
