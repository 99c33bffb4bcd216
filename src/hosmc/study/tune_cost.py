"""The cost of a tuning candidate: every candidate on every training draw in one batch call, then the
per-run cost and the robust aggregate (:mod:`hosmc.study.tune`, "Cost")."""

from __future__ import annotations

import dataclasses
import functools
import math
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..batch import run_batch
from ..metrics import MetricSpec
from ..simulator import DEFAULT_SPECIALIZE
from ..validation import ParameterError
from .executors import DaskPool, run_grouped
from .spec import Study
from .tune_spec import ESTIMATOR_PREFIX, TuneSpec, with_values

__all__ = ["CandidateEval", "DaskCandidates", "candidate_cost", "candidates_chunk", "evaluate_candidates"]


@dataclass
class _RunSet:
    """The runs of draws ``lo .. hi-1`` of a study (one per draw) for the tuned controller, prepared on first
    use (a coordinator whose rounds run on Dask never prepares them)."""

    study: Study
    controller: str
    lo: int = 0
    hi: int = -1

    def __post_init__(self) -> None:
        if self.hi < 0:
            self.hi = self.study.n_samples

    @classmethod
    def of(cls, study: Study, controller: str, lo: int = 0, hi: int = -1) -> _RunSet:
        return cls(study, controller, lo, hi)

    @property
    def n(self) -> int:
        return self.hi - self.lo

    @functools.cached_property
    def _prepared(self) -> tuple[list[Any], list[MetricSpec]]:
        setups, specs = [], []
        for j in range(self.lo, self.hi):
            sc = self.study.scenario(j)
            setups.append(sc.setup(self.controller))
            specs.append(sc.metrics)
        return setups, specs

    @property
    def setups(self) -> list[Any]:
        return self._prepared[0]

    @property
    def specs(self) -> list[MetricSpec]:
        return self._prepared[1]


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


def _with_candidate(s: Any, values: dict[str, float], vector: bool, memo: dict[Any, Any]) -> Any:
    """The prepared run ``s`` with a candidate's values: its controller's and its estimator's fields, of every
    channel or of the channel a name ``P.I`` (``estimator.P.I``) tunes on a plant with several axes."""
    laws, ests = (s.laws, s.estimators) if vector else ((s.controller,), (s.estimator,))
    for objs, prefix in ((laws, ""), (ests, ESTIMATOR_PREFIX)):  # the laws and the estimators memoised apart
        if (prefix, objs) not in memo:
            memo[prefix, objs] = with_values(objs, values, prefix)
    laws, ests = memo["", laws], memo[ESTIMATOR_PREFIX, ests]
    if vector:
        return dataclasses.replace(s, laws=laws, estimators=ests)
    return dataclasses.replace(s, controller=laws[0], estimator=ests[0])


def _simulate(
    runs: _RunSet, candidates: Sequence[dict[str, float]], workers: int | None, specialize: bool, hf: bool
) -> tuple[dict[int, str], np.ndarray, dict[str, np.ndarray]]:
    """Every candidate on every run of ``runs`` in one batch call: ``(refused, status, metrics)``, with
    ``status[i, j]`` and ``metrics[name][i, j]`` of candidate ``i`` on run ``j`` and ``refused[i]`` the
    message of a candidate the controller refuses (its row: status 3, metrics NaN)."""
    n = runs.n
    setups: list[Any] = []
    specs: list[MetricSpec] = []
    accepted: list[int] = []
    refused: dict[int, str] = {}
    for i, cand in enumerate(candidates):
        memo: dict[Any, Any] = {}  # one law / estimator object per distinct base one: packed once
        try:
            mine = [_with_candidate(s, cand, runs.study.is_vector, memo) for s in runs.setups]
        except ParameterError as err:
            refused[i] = str(err)
            continue
        accepted.append(i)
        setups += mine
        specs += runs.specs
    names = runs.study.metric_columns
    k = len(candidates)
    status = np.full((k, n), 3, dtype=np.int8)
    mets = {m: np.full((k, n), np.nan) for m in names}
    res = None
    if setups and runs.study.is_vector:  # the vector batch runs one group per call: run_grouped groups them
        res = run_grouped(setups, specs, workers=workers, specialize=specialize, hf_share=hf)
    elif setups:
        b = run_batch(setups, metrics=specs, workers=workers, specialize=specialize, hf_share=hf)
        res = (b.status, b.t_fail, b.metrics)
    if res is not None:
        status[accepted] = res[0].reshape(len(accepted), n)
        for m in names:
            mets[m][accepted] = res[2][m].reshape(len(accepted), n)
    return refused, status, mets


#: Prepared run sets a Dask worker keeps between rounds (the same draws come back every round), keyed by the
#: scattered study object itself (held here, so its id is not reused): a new tuning run scatters a new one.
_WORKER_RUNS: dict[tuple[int, str, int, int], tuple[Study, _RunSet]] = {}
_WORKER_RUNS_MAX = 64


def candidates_chunk(
    study: Study, controller: str, lo: int, hi: int, candidates: Sequence[dict[str, float]], specialize: bool,
    hf: bool,
) -> tuple[dict[int, str], np.ndarray, dict[str, np.ndarray]]:
    """:func:`_simulate` of ``candidates`` on draws ``lo .. hi-1`` of ``study``, the serial kernel: the task
    of a Dask worker (module-level and deterministic, so a chunk whose worker died is run again elsewhere)."""
    key = (id(study), controller, lo, hi)
    hit = _WORKER_RUNS.get(key)
    if hit is not None and hit[0] is study:
        runs = hit[1]
    else:
        if len(_WORKER_RUNS) >= _WORKER_RUNS_MAX:
            _WORKER_RUNS.pop(next(iter(_WORKER_RUNS)))
        runs = _RunSet.of(study, controller, lo, hi)
        _WORKER_RUNS[key] = (study, runs)
    return _simulate(runs, candidates, 1, specialize, hf)


@dataclass
class DaskCandidates:
    """The candidates of a round on the workers of a :class:`hosmc.study.executors.DaskPool`, in chunks of
    draws x candidates of about ``chunk_size`` runs (default: the round split evenly over the cluster's
    worker threads). The results do not depend on the chunks: each run is simulated alone."""

    pool: DaskPool
    chunk_size: int | None = None
    _round: int = 0
    _token: str = dataclasses.field(default_factory=lambda: uuid.uuid4().hex[:12])

    def simulate(
        self, runs: _RunSet, candidates: Sequence[dict[str, float]], specialize: bool, hf: bool
    ) -> tuple[dict[int, str], np.ndarray, dict[str, np.ndarray]]:
        """What :func:`_simulate` returns, the chunks computed on the cluster."""
        k, n = len(candidates), runs.n
        cs = self.chunk_size or max(1, math.ceil(k * n / self.pool.threads()))
        cb = min(k, cs)  # candidates per chunk, then draws per chunk to make about cs runs
        db = max(1, cs // cb)
        blocks = [(c0, min(c0 + cb, k), d0, min(d0 + db, n)) for c0 in range(0, k, cb) for d0 in range(0, n, db)]
        self._round += 1
        # a task's key names its result on the cluster: unique to this evaluation (another tuning run of the
        # same study on the same scheduler, or a rerun of this one, asks other candidates in its round 1)
        tag = f"hosmc-tune-{runs.study.hash[:12]}-{self._token}-{self._round}"
        st = self.pool.shared(runs.study.hash, runs.study)
        calls = [(runs.controller, runs.lo + d0, runs.lo + d1, list(candidates[c0:c1]), specialize, hf)
                 for c0, c1, d0, d1 in blocks]  # fmt: skip
        names = runs.study.metric_columns
        status = np.empty((k, n), dtype=np.int8)
        mets = {m: np.empty((k, n)) for m in names}
        first: dict[int, tuple[int, str]] = {}  # a refused candidate: the message of its first draw, as locally
        for i, (ref, st_i, me) in self.pool.run(candidates_chunk, st, calls, [f"{tag}-{b[0]}-{b[2]}" for b in blocks]):
            c0, c1, d0, d1 = blocks[i]
            status[c0:c1, d0:d1] = st_i
            for m in names:
                mets[m][c0:c1, d0:d1] = me[m]
            for c, msg in ref.items():
                if c0 + c not in first or d0 < first[c0 + c][0]:
                    first[c0 + c] = (d0, msg)
        for c in first:  # refused on some draws: refused on all (its row as :func:`_simulate` writes it)
            status[c] = 3
            for m in names:
                mets[m][c] = np.nan
        return {c: msg for c, (_, msg) in sorted(first.items())}, status, mets


def evaluate_candidates(
    spec: TuneSpec,
    runs: _RunSet,
    candidates: Sequence[dict[str, float]],
    *,
    workers: int | None = None,
    specialize: bool = DEFAULT_SPECIALIZE,
    hf_share: bool = False,
    dask: DaskCandidates | None = None,
) -> list[CandidateEval]:
    """Simulate every candidate on every run of ``runs`` in one batch call (or in chunks on the Dask
    workers of ``dask``: the same numbers); the cost of each candidate."""
    hf = hf_share or spec.cost.get("hf_share", 0.0) > 0.0  # the FFT only when something reads it
    if dask is None:
        refused, status, mets = _simulate(runs, candidates, workers, specialize, hf)
    else:
        refused, status, mets = dask.simulate(runs, candidates, specialize, hf)
    out = []
    for i, cand in enumerate(candidates):
        row = {m: v[i] for m, v in mets.items()}
        agg, c = candidate_cost(spec, status[i], row)
        out.append(CandidateEval(dict(cand), agg, c, status[i], row, refused.get(i, "")))
    return out
