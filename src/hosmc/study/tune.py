"""``hosmc tune``: robust gain tuning of a controller over a study's draws, with Optuna, resumable.

A tuning study (:mod:`hosmc.study.tune_spec`) names a controller, the parameters to tune with their
bounds, a cost and a budget. Every candidate set of parameters is simulated on every training draw by one
call of the batch engine (:func:`hosmc.batch.run_batch`); the candidates of one round (``batch`` of them,
asked of the sampler together) share that call, so the compiled loop runs ``batch x draws`` runs on all
cores at once. With ``backend="dask"`` (``hosmc tune --backend dask [--scheduler ADDRESS]``) the same runs
are tasks on a dask.distributed cluster, in blocks of draws x candidates
(:class:`hosmc.study.tune_cost.DaskCandidates`), while the Optuna study and its storage stay in this
process; the numbers are the same. Several processes can also share one Optuna study of their own
(:func:`~hosmc.study.tune_optuna.tune_objective`, :func:`~hosmc.study.tune_optuna.journal_storage`).

Cost
----
Per run: ``c = min(sum_m w_m * metric_m, penalty)`` over the metrics of ``[tune.cost]``
(:mod:`hosmc.metrics`), or the ``penalty`` when the run failed (diverged, left the valid region, raised) or
any weighted metric is not a finite number (e.g. a settling time the run never reached): a failed run is
never cheaper than a completed one. Per candidate, over the ``N`` runs:
``mean(c) + w * max(c)`` (``aggregate = "mean_worst"``) or ``CVaR_alpha(c)``, the mean of the
``ceil((1 - alpha) N)`` largest costs (``aggregate = "cvar"``). A candidate the controller refuses
(a ``ParameterError``) costs the penalty on every run.

Determinism and resuming
------------------------
The trials live in Optuna's SQLite storage ``DIR/optuna.db`` (``optuna.load_study(study_name="hosmc-tune",
storage="sqlite:///DIR/optuna.db")`` opens it). Trial ``n`` is asked of a sampler created afresh and
seeded with ``SeedSequence(seed, spawn_key=(n,))``, so what it proposes depends only on the seed, ``n`` and
the trials in storage. Round ``r`` holds trials ``r * batch .. (r + 1) * batch - 1``: all are asked before
any is evaluated, and they are told in order. A killed run leaves a prefix of told trials and asked ones
(state RUNNING, their parameters stored); rerunning the same command asks the rest of the open round,
evaluates the asked ones and goes on, so the trials, their values and the best parameters equal those of
an uninterrupted run with the same seed. A trial a kill left half-asked (stored before its parameters)
is deleted and asked again; every other trial in storage is checked against the run's own record,
``trials.jsonl`` (:mod:`hosmc.study.tune_record`), and an edited one is refused. Trial 0 is the starting
point (the scenario's parameters) when it lies within the bounds, so the best is never worse on the
training set than where the tuning started.

Output directory::

    tune.lock        held while a tuning run writes here: a second one fails at once
    tune.json        the resolved tuning study and its hash (a rerun resumes only the same study, same code)
    .hosmc-output    the ownership marker (:mod:`hosmc.outdir`)
    trials.jsonl     the run's record of every trial asked and told (verifies optuna.db on resume)
    optuna.db        Optuna's storage (every trial, its parameters and value; SQLite in WAL mode, so
                     optuna.db-wal and optuna.db-shm exist while it is open)
    trials.csv       one row per finished trial: number, cost, parameters
    best.toml        the best parameters as a scenario for hosmc run: base = the study's base scenario, its
                     [set] table, [controllers.NAME] (the base's controllers run, the tuned one added)
    summary.json     training and held-out cost of the best and of the starting parameters, per metric
    summary.md       the same for a reader
    plots/convergence.png, plots/parameters.png

Modules, one concept each: :mod:`~hosmc.study.tune_spec` (the ``[tune]`` table, the work estimate),
:mod:`~hosmc.study.tune_cost` (candidates on the draws, the cost), :mod:`~hosmc.study.tune_record`
(``trials.jsonl``), :mod:`~hosmc.study.tune_optuna` (storage, samplers, rounds), :mod:`~hosmc.study.tune_dir`
(the directory, its lock and ``tune.json``), :mod:`~hosmc.study.tune_best` (``best.toml``),
:mod:`~hosmc.study.tune_summary` (tables), :mod:`~hosmc.study.tune_plots` (plots), and this one (the API and
the command).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..results import atomic_write_text, dumps_json
from ..scenario import ScenarioError
from ..simulator import DEFAULT_SPECIALIZE
from .executors import DaskPool, check_backend
from .progress import progress_bar
from .store import StoreError
from .tune_best import best_toml
from .tune_cost import DaskCandidates, _RunSet, candidate_cost, evaluate_candidates
from .tune_dir import TUNE_JSON, TUNE_LOCK, _TuneDir
from .tune_optuna import STORAGE, STUDY_NAME, _open_study, _optimise, _optuna, journal_storage, tune_objective
from .tune_plots import _plots
from .tune_record import RECORD, TrialRecord
from .tune_spec import TuneSpec, load_tune
from .tune_summary import REPORT_METRICS, _fmt, _summary_md, _table_of, _trials_csv

__all__ = [
    "TuneResult", "tune", "evaluate_candidates", "candidate_cost", "add_tune_arguments", "tune_command",
    "TUNE_JSON", "TUNE_LOCK", "STORAGE", "STUDY_NAME", "REPORT_METRICS", "best_toml", "journal_storage",
    "tune_objective",
]  # fmt: skip


@dataclass
class TuneResult:
    """What :func:`tune` found and where it wrote it.

    Attributes
    ----------
    best_params, start_params : dict of str to float
        The best parameters (lowest training cost) and the starting ones.
    train_cost, test_cost : float
        Aggregate cost of the best parameters on the training and the held-out draws.
    start_train_cost, start_test_cost : float
        The same for the starting parameters.
    tables : dict
        Per-metric statistics (mean, median, worst over the runs that did not fail) and failed runs:
        ``tables[set][which]`` with set ``"train"``/``"test"`` and which ``"start"``/``"best"``.
    n_trials, computed : int
        Trials in storage, and trials computed by this call (the others were resumed).
    out, best_toml, summary_json, summary_md : Path
    plots : list of Path
    wall_time_s : float
    """

    best_params: dict[str, float]
    start_params: dict[str, float]
    train_cost: float
    test_cost: float
    start_train_cost: float
    start_test_cost: float
    tables: dict[str, dict[str, Any]]
    n_trials: int
    computed: int
    out: Path
    best_toml: Path
    summary_json: Path
    summary_md: Path
    plots: list[Path] = field(default_factory=list)
    wall_time_s: float = math.nan
    trial_values: list[float] = field(default_factory=list)


# -- the API ---------------------------------------------------------------------------------------


def tune(
    study: str | os.PathLike[str] | TuneSpec,
    out_dir: str | os.PathLike[str],
    *,
    workers: int | None = None,
    progress: bool = False,
    force: bool = False,
    specialize: bool = DEFAULT_SPECIALIZE,
    plots: bool = True,
    budget: int | None = None,
    on_round: Callable[[int], None] | None = None,
    allow_large: bool = False,
    backend: str = "local",
    scheduler: str | None = None,
    chunk_size: int | None = None,
) -> TuneResult:
    """Tune a controller's parameters for the robust cost of a tuning study, or resume a tuning run.

    Parameters
    ----------
    study : path or TuneSpec
        A tuning study file (a study file with a ``[tune]`` table) or :func:`load_tune`'s result.
    out_dir : path
        Output directory (see the module docstring). A rerun into it resumes the trials in its storage.
    workers : int, optional
        Local: threads of the batch engine (default every core). Dask LocalCluster: worker processes
        (default every core). The results do not depend on it.
    progress : bool
        Show a progress bar of the trials on stderr (on a terminal).
    force : bool
        Write into a directory of files no hosmc command wrote (kept; refused if one bears the name of an
        output, :func:`hosmc.outdir.claim`).
    specialize : bool
        The loop specialised per plant and controller, cached on disk (default,
        :data:`hosmc.simulator.DEFAULT_SPECIALIZE`), or the first-class loop; same results.
    plots : bool
        Write the plots.
    budget : int, optional
        Stop once this many trials are told (at the end of the round that reaches it; at most the study's
        budget), without writing the summary unless the study's budget is reached: a partial run that a
        later call resumes (tests, staged runs). Default: the study's budget.
    on_round : callable, optional
        Called as ``on_round(n_trials)`` after each round is told (monitoring, tests).
    allow_large : bool
        Run a study whose estimated work exceeds the limits of :class:`hosmc.study.tune_spec.TuneWork`
        (when ``study`` is a path; a TuneSpec was checked when it was parsed).
    backend : {"local", "dask"}
        ``local``: each round's candidates x draws in one batch call on this process's cores. ``dask``: the
        same runs as chunks on the workers of a dask.distributed cluster (a LocalCluster of ``workers``
        single-threaded processes unless ``scheduler`` is given); Optuna's study and storage stay in this
        process. The trials, their values and the best equal those of a local run with the same seed.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``); dask backend only.
    chunk_size : int, optional
        Dask: runs per task, a block of draws x candidates (default: a round split evenly over the
        cluster's worker threads); it does not change the results.

    Returns
    -------
    TuneResult
    """
    t0 = time.perf_counter()
    spec = study if isinstance(study, TuneSpec) else load_tune(study, allow_large=allow_large)
    check_backend(backend, scheduler, workers)
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1):
        raise ScenarioError("--chunk-size", "chunk_size", "must be an integer >= 1", chunk_size)
    if chunk_size is not None and backend != "dask":
        raise ScenarioError("--chunk-size", "chunk_size", "needs --backend dask", chunk_size)
    stop = spec.budget if budget is None else budget
    if isinstance(stop, bool) or not isinstance(stop, int) or not 1 <= stop <= spec.budget:
        raise ScenarioError("budget", "budget", f"must be an integer in [1, {spec.budget}]", budget)
    optuna = _optuna()
    out = Path(out_dir)
    import sqlalchemy.exc

    try:
        if backend == "local":
            return _tune(optuna, spec, out, t0, workers, progress, force, specialize, plots, stop, on_round, None)
        with DaskPool(scheduler, workers) as pool:
            dask = DaskCandidates(pool, chunk_size)
            return _tune(optuna, spec, out, t0, None, progress, force, specialize, plots, stop, on_round, dask)
    except (sqlalchemy.exc.SQLAlchemyError, optuna.exceptions.StorageInternalError) as err:
        # a damaged storage file, a full disk: one line naming the file, never the driver's traceback
        reason = " ".join(str(getattr(err, "orig", None) or err).split())[:160]
        raise StoreError(out / STORAGE, f"cannot be used ({reason}); free disk space, or delete the output "
                         "directory to start over, or use another --out") from None  # fmt: skip


def _tune(
    optuna: Any, spec: TuneSpec, out: Path, t0: float, workers: int | None, progress: bool, force: bool,
    specialize: bool, plots: bool, stop: int, on_round: Callable[[int], None] | None, dask: DaskCandidates | None,
) -> TuneResult:
    """:func:`tune` once its arguments are checked."""
    with _TuneDir(spec, out, force):
        record = TrialRecord(out / RECORD, spec.hash)
        ostudy = _open_study(optuna, spec, out, record)
        train = _RunSet.of(spec.train, spec.controller)
        n0 = sum(t.state.is_finished() for t in ostudy.get_trials(deepcopy=False))
        bar = progress_bar(spec.budget, f"tune {spec.controller}", "trial", progress, initial=min(n0, spec.budget))
        try:
            computed = _optimise(optuna, spec, ostudy, record, train, workers, specialize, bar, on_round, stop, dask)
        finally:
            bar.close()
            record.close()
        trials = sorted((t for t in ostudy.get_trials(deepcopy=False) if t.value is not None), key=lambda t: t.number)
        atomic_write_text(out / "trials.csv", _trials_csv(spec, ostudy))
        best_t = min(trials, key=lambda t: (t.value, t.number))
        best = {p.name: float(best_t.params[p.name]) for p in spec.params}
        names = list(dict.fromkeys([*spec.cost, *REPORT_METRICS]))
        paths = (out / "best.toml", out / "summary.json", out / "summary.md")
        if len(trials) < spec.budget:  # a partial run: the trials are stored, nothing is summarised yet
            return TuneResult(best, dict(spec.start), best_t.value, math.nan, math.nan, math.nan, {}, len(trials),
                              computed, out, *paths, [], time.perf_counter() - t0,
                              [t.value for t in trials])  # fmt: skip
        # the held-out draws are prepared and run only now, after the last trial was told
        tables: dict[str, dict[str, Any]] = {}
        costs: dict[str, dict[str, float]] = {}
        for name, runs in (("train", train), ("test", _RunSet.of(spec.test, spec.controller))):
            start_ev, best_ev = evaluate_candidates(spec, runs, [spec.start, best], workers=workers,
                                                    specialize=specialize, hf_share=True, dask=dask)  # fmt: skip
            tables[name] = {"start": _table_of(start_ev, names), "best": _table_of(best_ev, names)}
            costs[name] = {"start": start_ev.cost, "best": best_ev.cost}
        summary = {
            "controller": spec.controller,
            "source": spec.source,
            "hash": spec.hash,
            "trials": len(trials),
            "best_trial": best_t.number,
            "best_params": best,
            "start_params": dict(spec.start),
            "cost": costs,
            "metrics": names,
            "tables": tables,
            "tune": spec.describe(),
        }
        atomic_write_text(paths[0], best_toml(spec, best, out, spec.set_table))
        atomic_write_text(paths[1], dumps_json(summary, indent=2) + "\n")
        atomic_write_text(paths[2], _summary_md(spec, summary))
        pl = _plots(optuna, spec, ostudy, out) if plots else []
    return TuneResult(
        best, dict(spec.start), costs["train"]["best"], costs["test"]["best"], costs["train"]["start"],
        costs["test"]["start"], tables, len(trials), computed, out, *paths, pl, time.perf_counter() - t0,
        [t.value for t in trials],
    )  # fmt: skip


# -- the command -----------------------------------------------------------------------------------


def add_tune_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``hosmc tune`` to ``parser``."""
    parser.add_argument("study", help="tuning study file (a study file with a [tune] table; docs/tuning.md)")
    parser.add_argument(
        "--out", metavar="DIR", required=True, help="output directory; rerun the same command to resume"
    )
    parser.add_argument("--backend", choices=("local", "dask"), default="local",
                        help="local: each round in one batch on this process's cores (default); dask: each round's "
                        "runs in chunks on a dask.distributed cluster (the same trials)")  # fmt: skip
    parser.add_argument("--scheduler", metavar="ADDRESS", default=None,
                        help="address of a running Dask scheduler (default: start a LocalCluster)")  # fmt: skip
    parser.add_argument("--workers", metavar="N", type=int, default=None,
                        help="local: threads; Dask LocalCluster: worker processes (default: every core)")  # fmt: skip
    parser.add_argument("--chunk-size", metavar="RUNS", type=int, default=None,
                        help="dask: runs per task, a block of draws x candidates (default: a round split evenly "
                        "over the workers); results do not depend on it")  # fmt: skip
    parser.add_argument(
        "--force",
        action="store_true",
        help="write into --out even though it holds files no hosmc command wrote (kept; refused if one bears the "
        "name of an output of the tuning run)",
    )
    parser.add_argument("--specialize", action=argparse.BooleanOptionalAction, default=DEFAULT_SPECIALIZE,
                        help="the specialised loop, cached on disk (default); --no-specialize: the first-class loop "
                        "(same results)")  # fmt: skip
    parser.add_argument("--no-plots", action="store_true", help="do not write plots")
    parser.add_argument("--allow-large", action="store_true",
                        help="run a study whose estimated work exceeds the limits (1e11 simulated samples, 1e6 "
                        "prepared runs); without it such a study is refused with the estimate")  # fmt: skip
    parser.add_argument("--progress", action=argparse.BooleanOptionalAction, default=True,
                        help="progress bar on stderr (default: on, on a terminal)")  # fmt: skip


def tune_command(args: argparse.Namespace) -> int:
    """Run ``hosmc tune``; return the exit code."""
    t0 = time.perf_counter()
    try:
        res = tune(args.study, args.out, workers=args.workers, progress=args.progress, force=args.force,
                   specialize=args.specialize, plots=not args.no_plots, allow_large=args.allow_large,
                   backend=args.backend, scheduler=args.scheduler, chunk_size=args.chunk_size)  # fmt: skip
    except KeyboardInterrupt:
        print(f"hosmc tune: interrupted after {time.perf_counter() - t0:.1f} s; the trials are kept in "
              f"{Path(args.out) / STORAGE}; rerun the same command to resume", file=sys.stderr)  # fmt: skip
        raise
    print(f"{res.n_trials} trials ({res.computed} computed) in {res.wall_time_s:.1f} s")
    print(f"  cost   start  train {_fmt(res.start_train_cost)}  held-out {_fmt(res.start_test_cost)}")
    print(f"         best   train {_fmt(res.train_cost)}  held-out {_fmt(res.test_cost)}")
    print("  best: " + ", ".join(f"{k} = {v:.6g}" for k, v in res.best_params.items()))
    plots = f", {len(res.plots)} plot(s)" if res.plots else ""
    print(f"wrote {res.best_toml}, {res.summary_json}, {res.summary_md}{plots}")
    return 0
