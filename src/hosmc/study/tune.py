"""``hosmc tune``: robust gain tuning of a controller over a study's draws, with Optuna, resumable.

A tuning study (:mod:`hosmc.study.tune_spec`) names a controller, the parameters to tune with their
bounds, a cost and a budget. Every candidate set of parameters is simulated on every training draw by one
call of the batch engine (:func:`hosmc.batch.run_batch`); the candidates of one round (``batch`` of them,
asked of the sampler together) share that call, so the compiled loop runs ``batch x draws`` runs on all
cores at once.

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
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._version import code_fingerprint
from ..batch import max_workers, run_batch
from ..metrics import METRIC_INFO, MetricSpec
from ..results import atomic_write_text, dumps_json
from ..scenario import ScenarioError, load_document
from ..validation import ParameterError
from .progress import progress_bar
from .spec import Study
from .store import StoreError, check_recorded_hash, lock_output_dir
from .tune_record import RECORD, TrialRecord, reconcile
from .tune_spec import TuneSpec, is_within, load_tune, split_params

__all__ = [
    "TuneResult", "tune", "evaluate_candidates", "candidate_cost", "add_tune_arguments", "tune_command",
    "TUNE_JSON", "TUNE_LOCK", "STORAGE", "STUDY_NAME", "REPORT_METRICS",
]  # fmt: skip

TUNE_JSON, TUNE_LOCK, STORAGE, STUDY_NAME = "tune.json", "tune.lock", "optuna.db", "hosmc-tune"
#: Files and directories a tuning run writes into its output directory (and only these).
OUTPUTS = (
    TUNE_JSON,
    TUNE_LOCK,
    STORAGE,
    f".{STORAGE}.tmp",
    RECORD,
    f"{STORAGE}-wal",
    f"{STORAGE}-shm",
    "trials.csv",
    "best.toml",
    "summary.json",
    "summary.md",
    "plots",
)
#: Metrics of the per-metric tables of the summary (besides those of the cost).
REPORT_METRICS: tuple[str, ...] = (
    "IAE", "ITAE", "ISE", "TV", "effort", "u_max", "saturated_share", "settling_time", "peak_after_event",
)  # fmt: skip


# -- evaluating candidates -------------------------------------------------------------------------


@dataclass
class _RunSet:
    """The prepared runs of a study (one per draw) for the tuned controller."""

    study: Study
    setups: list[Any]
    specs: list[MetricSpec]

    @classmethod
    def of(cls, study: Study, controller: str) -> _RunSet:
        setups, specs = [], []
        for j in range(study.n_samples):
            sc = study.scenario(j)
            setups.append(sc.setup(controller))
            specs.append(sc.metrics)
        return cls(study, setups, specs)


@dataclass
class CandidateEval:
    """One candidate on a set of runs: the cost of each run, their statuses and metrics, the aggregate."""

    params: dict[str, float]
    cost: float
    run_costs: np.ndarray
    status: np.ndarray
    metrics: dict[str, np.ndarray]
    refused: str = ""


def candidate_cost(spec: TuneSpec, status: np.ndarray, metrics: dict[str, np.ndarray]) -> tuple[float, np.ndarray]:
    """The aggregate cost of a candidate and the cost of each of its runs (see the module docstring)."""
    n = len(status)
    c = np.zeros(n)
    for m, w in spec.cost.items():
        if w > 0.0:
            c = c + w * metrics[m]
    bad = (status != 0) | ~np.isfinite(c)
    # a failed run costs the penalty and a completed one at most that: failing is never preferred
    c = np.where(bad, spec.penalty, np.minimum(c, spec.penalty))
    if spec.aggregate == "mean_worst":
        agg = float(np.mean(c) + spec.worst_weight * np.max(c))
    else:
        k = max(1, math.ceil((1.0 - spec.cvar_level) * n - 1e-9))
        agg = float(np.mean(np.sort(c)[n - k :]))
    return agg, c


def evaluate_candidates(
    spec: TuneSpec,
    runs: _RunSet,
    candidates: Sequence[dict[str, float]],
    *,
    workers: int | None = None,
    specialize: bool = False,
    hf_share: bool = False,
) -> list[CandidateEval]:
    """Simulate every candidate on every run of ``runs`` in one batch call; the cost of each candidate."""
    n = len(runs.setups)
    setups: list[Any] = []
    specs: list[MetricSpec] = []
    accepted: list[int] = []
    refused: dict[int, str] = {}
    for i, cand in enumerate(candidates):
        memo: dict[Any, Any] = {}  # one controller object per distinct base controller: packed once
        own, est = split_params(cand)
        try:
            mine = []
            for s in runs.setups:
                ctrl = memo.get(s.controller)
                if ctrl is None:
                    ctrl = memo[s.controller] = dataclasses.replace(s.controller, **own)
                change = {"estimator": dataclasses.replace(s.estimator, **est)} if est else {}
                mine.append(dataclasses.replace(s, controller=ctrl, **change))
        except ParameterError as err:
            refused[i] = str(err)
            continue
        accepted.append(i)
        setups += mine
        specs += runs.specs
    hf = hf_share or spec.cost.get("hf_share", 0.0) > 0.0  # the FFT only when something reads it
    res = run_batch(setups, metrics=specs, workers=workers, specialize=specialize, hf_share=hf) if setups else None
    out = []
    for i, cand in enumerate(candidates):
        if i in refused:
            status = np.full(n, 3, dtype=np.int8)
            mets = {m: np.full(n, np.nan) for m in MetricSpec.NAMES}
        else:
            assert res is not None
            k = accepted.index(i)
            sl = slice(k * n, (k + 1) * n)
            status = res.status[sl]
            mets = {m: res.metrics[m][sl] for m in MetricSpec.NAMES}
        agg, c = candidate_cost(spec, status, mets)
        out.append(CandidateEval(dict(cand), agg, c, status, mets, refused.get(i, "")))
    return out


# -- the output directory ----------------------------------------------------------------------------


class _TuneDir:
    """The output directory of a tuning run, locked while open (see the module docstring)."""

    def __init__(self, spec: TuneSpec, out: Path, force: bool) -> None:
        self.spec, self.out, self.force = spec, out, force
        self._lock: Any = None

    def __enter__(self) -> _TuneDir:
        out, tj = self.out, self.out / TUNE_JSON
        if (out / STORAGE).exists() and not tj.exists():
            raise StoreError(out, f"holds {STORAGE} but no {TUNE_JSON}: not a complete tuning run; use another --out "
                             "or move it away")  # fmt: skip
        self._lock = lock_output_dir(out, TUNE_LOCK, "tune", OUTPUTS, self.force, "tuning run")
        try:
            if tj.exists():
                check_recorded_hash(tj, self.spec.hash, "tuning run")
            doc = {"hash": self.spec.hash, "code": code_fingerprint(), "source": self.spec.source,
                   "tune": self.spec.describe()}  # fmt: skip
            atomic_write_text(tj, dumps_json(doc, indent=2, sort_keys=True) + "\n")
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        if self._lock is not None:
            self._lock.release()
            self._lock = None


# -- the optimiser -----------------------------------------------------------------------------------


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
    study = optuna.load_study(study_name=STUDY_NAME, storage=storage)
    stale = reconcile(study.get_trials(deepcopy=False), record.read(), db)
    if stale:
        _delete_trials(storage, [t._trial_id for t in stale])
        study = optuna.load_study(study_name=STUDY_NAME, storage=storage)  # a fresh cache of the trials
    if not study.get_trials(deepcopy=False) and is_within(spec, spec.start):
        study.enqueue_trial(dict(spec.start))  # trial 0: the starting point (one atomic insert)
    return study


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
) -> int:
    """Run the rounds still missing, until ``stop`` trials are told (whole rounds); return the number of
    trials computed by this call."""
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
            raise StoreError(spec.source, "the trials in storage are not those of a hosmc tuning run")
        end = min((n_fin // spec.batch + 1) * spec.batch, spec.budget)
        running = [t for t in trials if t.state == TS.RUNNING]
        for number in range(n_fin + len(running), end):
            study.sampler = _sampler(optuna, spec, number)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                t = study.ask(dists)
            if t.number != number:
                raise StoreError(spec.source, f"trial {t.number} was created where {number} was expected")
            record.asked(number, t.params)
        batch = [t for t in sorted(study.get_trials(deepcopy=False), key=lambda t: t.number) if n_fin <= t.number < end]
        evals = evaluate_candidates(spec, train, [dict(t.params) for t in batch], workers=workers,
                                    specialize=specialize)  # fmt: skip
        record.told([(t.number, dict(t.params), ev.cost) for t, ev in zip(batch, evals, strict=True)])
        for t, ev in zip(batch, evals, strict=True):
            study.tell(t.number, ev.cost)
            computed += 1
            bar.update(1)
        if on_round is not None:
            on_round(end)


# -- outputs -------------------------------------------------------------------------------------------


def best_toml(spec: TuneSpec, best: dict[str, float], out: Path, set_table: dict[str, Any]) -> str:
    """The text of ``best.toml``: the study's base scenario, its ``[set]`` table, the tuned parameters."""
    base = Path(spec.root) / spec.train.base
    try:
        rel = os.path.relpath(base.resolve(), out.resolve())
    except ValueError:  # another drive (Windows)
        rel = str(base.resolve())
    doc = copy.deepcopy(set_table)
    doc.setdefault("scenario", {})
    doc["scenario"]["name"] = f"{spec.train.name}_tuned"
    doc["scenario"]["description"] = (
        f"{spec.train.name}: {spec.controller} with the parameters tuned by hosmc tune (budget {spec.budget}, "
        f"seed {spec.seed})"
    )
    # the base scenario's controllers, with the tuned one (a [controllers.NAME] table needs NAME listed)
    listed = list(load_document(base).get("scenario", {}).get("controllers", []))
    if spec.controller not in listed:
        doc["scenario"]["controllers"] = [*listed, spec.controller]
    own, est = split_params(best)
    ctab = doc.setdefault("controllers", {})
    ctab.setdefault(spec.controller, {}).update({k: float(v) for k, v in own.items()})
    if est:  # the tuned estimator, which every controller of the scenario then runs with
        doc.setdefault("estimator", {}).update({k: float(v) for k, v in est.items()})
    import tomli_w

    head = [
        f"# The best parameters of {spec.controller} found by 'hosmc tune {spec.source}' (hash {spec.hash[:16]}).",
        '# Run it: hosmc run best.toml; or start a scenario of your own from it with base = "<path to this file>".',
    ]
    return "\n".join(head) + "\n" + tomli_w.dumps({"base": rel, **doc})


def _stats(x: np.ndarray) -> dict[str, float | None]:
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return {"mean": None, "median": None, "worst": None}
    return {"mean": float(np.mean(x)), "median": float(np.median(x)), "worst": float(np.max(x))}


def _table_of(ev: CandidateEval, names: Sequence[str]) -> dict[str, Any]:
    ok = ev.status == 0
    return {
        "cost": ev.cost,
        "runs": len(ev.status),
        "failed": int((~ok).sum()),
        "metrics": {m: _stats(ev.metrics[m][ok]) for m in names},
    }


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


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return "-" if not math.isfinite(v) else f"{v:.4g}"
    return str(v)


def _summary_md(spec: TuneSpec, summary: dict[str, Any]) -> str:
    lines = [
        f"# Tuning `{spec.controller}` on `{spec.train.name}`",
        "",
        f"Study `{spec.source}`; {spec.budget} trials ({spec.sampler}, seed {spec.seed}, {spec.batch} per round); "
        f"training set {spec.train.n_samples} draws (seed {spec.train.seed}), held-out set {spec.test.n_samples} "
        f"draws (seed {spec.test.seed}, never seen by the optimiser).",
        "",
        "Cost per run: " + " + ".join(f"{w:g} x {m}" for m, w in spec.cost.items()) + f", or {spec.penalty:g} for a "
        "failed run; per candidate: "
        + (f"mean + {spec.worst_weight:g} x worst" if spec.aggregate == "mean_worst"
           else f"CVaR at {spec.cvar_level:g} (mean of the worst {100 * (1 - spec.cvar_level):.3g} %)")
        + ".",
        "",
        "| parameter | start | best | low | high | scale |",
        "|---|---:|---:|---:|---:|---|",
    ]  # fmt: skip
    for p in spec.params:
        lines.append(
            f"| {p.name} | {_fmt(spec.start[p.name])} | {_fmt(summary['best_params'][p.name])} | {p.low:g} | "
            f"{p.high:g} | {'log' if p.log else 'linear'} |"
        )
    lines += ["", "| cost | start | best |", "|---|---:|---:|"]
    for s in ("train", "test"):
        t = summary["tables"][s]
        lines.append(f"| {s} ({t['start']['runs']} runs) | {_fmt(t['start']['cost'])} | {_fmt(t['best']['cost'])} |")
    for s in ("train", "test"):
        t = summary["tables"][s]
        lines += [
            "",
            f"Per metric, {'training' if s == 'train' else 'held-out'} set: mean / worst over the runs that did not "
            f"fail (start: {t['start']['failed']} failed, best: {t['best']['failed']} failed)",
            "",
            "| metric | over | start mean | best mean | start worst | best worst |",
            "|---|---|---:|---:|---:|---:|",
        ]
        for m in summary["metrics"]:
            a, b = t["start"]["metrics"][m], t["best"]["metrics"][m]
            lines.append(
                f"| {m} | {METRIC_INFO[m].over} | {_fmt(a['mean'])} | {_fmt(b['mean'])} | {_fmt(a['worst'])} | "
                f"{_fmt(b['worst'])} |"
            )
    return "\n".join(lines) + "\n"


def _plots(optuna: Any, spec: TuneSpec, study: Any, out: Path) -> list[Path]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    pdir = out / "plots"
    pdir.mkdir(exist_ok=True)
    trials = sorted((t for t in study.get_trials(deepcopy=False) if t.value is not None), key=lambda t: t.number)
    vals = np.array([t.value for t in trials])
    best = np.minimum.accumulate(vals)
    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.plot(np.arange(len(vals)), vals, ".", color="0.6", label="trial")
    ax.step(np.arange(len(vals)), best, where="post", color="C0", label="best so far")
    if len(vals) and vals.min() > 0 and vals.max() / vals.min() > 30:
        ax.set_yscale("log")
    ax.set_xlabel("evaluation (trial)")
    ax.set_ylabel("training cost")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(f"{spec.controller} on {spec.train.name}: convergence")
    p1 = pdir / "convergence.png"
    fig.savefig(p1, dpi=110)

    names = [p.name for p in spec.params]
    importances: dict[str, float] = {}
    if len(trials) >= 4 and len(names) > 1:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                importances = optuna.importance.get_param_importances(
                    study, evaluator=optuna.importance.PedAnovaImportanceEvaluator()
                )
        except (ValueError, RuntimeError, ImportError, ZeroDivisionError):
            importances = {}
    fig = Figure(figsize=(11.0, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(1, 2, width_ratios=(1, 2.2))
    if importances:
        ax1.barh(list(importances), list(importances.values()))
        ax1.invert_yaxis()
        ax1.set_xlabel("importance (PED-ANOVA)")
    else:
        ax1.text(0.5, 0.5, "too few trials for importances", ha="center", va="center", transform=ax1.transAxes)
    order = np.argsort(-vals)  # the best drawn last, on top
    ranks = np.empty(len(vals))
    ranks[np.argsort(vals)] = np.arange(len(vals))
    for i in order:
        t = trials[i]
        ys = []
        for p in spec.params:
            v = t.params[p.name]
            ys.append((math.log(v / p.low) / math.log(p.high / p.low)) if p.log else (v - p.low) / (p.high - p.low))
        ax2.plot(range(len(names)), ys, color=_color(ranks[i] / max(1, len(vals) - 1)), alpha=0.6, lw=1)
    ax2.set_xticks(range(len(names)), names, rotation=30)
    ax2.set_ylabel("position within the bounds (log scale where log)")
    ax2.set_title("parallel coordinates: dark = low cost")
    ax2.grid(alpha=0.3)
    p2 = pdir / "parameters.png"
    fig.savefig(p2, dpi=110)
    return [p1, p2]


def _color(x: float) -> tuple[float, float, float]:
    """Dark blue for the best (x = 0) to pale grey for the worst (x = 1)."""
    x = min(1.0, max(0.0, float(x)))
    return (0.1 + 0.75 * x, 0.2 + 0.65 * x, 0.5 + 0.35 * x)


def _trials_csv(spec: TuneSpec, study: Any) -> str:
    names = [p.name for p in spec.params]
    rows = ["number,cost," + ",".join(names)]
    for t in sorted(study.get_trials(deepcopy=False), key=lambda t: t.number):
        if t.value is None:
            continue
        rows.append(f"{t.number},{t.value!r}," + ",".join(repr(float(t.params[n])) for n in names))
    return "\n".join(rows) + "\n"


# -- the API ---------------------------------------------------------------------------------------


def tune(
    study: str | os.PathLike[str] | TuneSpec,
    out_dir: str | os.PathLike[str],
    *,
    workers: int | None = None,
    progress: bool = False,
    force: bool = False,
    specialize: bool = False,
    plots: bool = True,
    budget: int | None = None,
    on_round: Callable[[int], None] | None = None,
    allow_large: bool = False,
) -> TuneResult:
    """Tune a controller's parameters for the robust cost of a tuning study, or resume a tuning run.

    Parameters
    ----------
    study : path or TuneSpec
        A tuning study file (a study file with a ``[tune]`` table) or :func:`load_tune`'s result.
    out_dir : path
        Output directory (see the module docstring). A rerun into it resumes the trials in its storage.
    workers : int, optional
        Threads of the batch engine (default every core). The results do not depend on it.
    progress : bool
        Show a progress bar of the trials on stderr (on a terminal).
    force : bool
        Write into a directory of files no hosmc command wrote (kept; refused if one bears the name of an
        output, :func:`hosmc.outdir.claim`).
    specialize : bool
        Use the loop specialised per controller (faster steps, compiled per process); same results.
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

    Returns
    -------
    TuneResult
    """
    t0 = time.perf_counter()
    spec = study if isinstance(study, TuneSpec) else load_tune(study, allow_large=allow_large)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ScenarioError("--workers", "workers", "must be an integer >= 1", workers)
    if workers is not None and workers > max_workers():
        raise ScenarioError("--workers", "workers", f"at most {max_workers()} threads here (NUMBA_NUM_THREADS)",
                            workers)  # fmt: skip
    stop = spec.budget if budget is None else budget
    if isinstance(stop, bool) or not isinstance(stop, int) or not 1 <= stop <= spec.budget:
        raise ScenarioError("budget", "budget", f"must be an integer in [1, {spec.budget}]", budget)
    optuna = _optuna()
    out = Path(out_dir)
    import sqlalchemy.exc

    try:
        return _tune(optuna, spec, out, t0, workers, progress, force, specialize, plots, stop, on_round)
    except (sqlalchemy.exc.SQLAlchemyError, optuna.exceptions.StorageInternalError) as err:
        # a damaged storage file, a full disk: one line naming the file, never the driver's traceback
        reason = " ".join(str(getattr(err, "orig", None) or err).split())[:160]
        raise StoreError(out / STORAGE, f"cannot be used ({reason}); free disk space, or delete the output "
                         "directory to start over, or use another --out") from None  # fmt: skip


def _tune(
    optuna: Any, spec: TuneSpec, out: Path, t0: float, workers: int | None, progress: bool, force: bool,
    specialize: bool, plots: bool, stop: int, on_round: Callable[[int], None] | None,
) -> TuneResult:
    """:func:`tune` once its arguments are checked."""
    with _TuneDir(spec, out, force):
        record = TrialRecord(out / RECORD, spec.hash)
        ostudy = _open_study(optuna, spec, out, record)
        train = _RunSet.of(spec.train, spec.controller)
        n0 = sum(t.state.is_finished() for t in ostudy.get_trials(deepcopy=False))
        bar = progress_bar(spec.budget, f"tune {spec.controller}", "trial", progress, initial=min(n0, spec.budget))
        try:
            computed = _optimise(optuna, spec, ostudy, record, train, workers, specialize, bar, on_round, stop)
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
                                                    specialize=specialize, hf_share=True)  # fmt: skip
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
    parser.add_argument("--workers", metavar="N", type=int, default=None, help="threads (default: every core)")
    parser.add_argument(
        "--force",
        action="store_true",
        help="write into --out even though it holds files no hosmc command wrote (kept; refused if one bears the "
        "name of an output of the tuning run)",
    )
    parser.add_argument("--specialize", action="store_true", help="specialised compiled loop (same results)")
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
                   specialize=args.specialize, plots=not args.no_plots, allow_large=args.allow_large)  # fmt: skip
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
