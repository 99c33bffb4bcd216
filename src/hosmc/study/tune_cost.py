"""The cost of a tuning candidate: every candidate on every training draw in one batch call, then the
per-run cost and the robust aggregate (:mod:`hosmc.study.tune`, "Cost")."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..batch import run_batch
from ..metrics import MetricSpec
from ..simulator import DEFAULT_SPECIALIZE
from ..validation import ParameterError
from .executors import run_grouped
from .spec import Study
from .tune_spec import TuneSpec, channel_values, split_params

__all__ = ["CandidateEval", "candidate_cost", "evaluate_candidates"]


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
    specialize: bool = DEFAULT_SPECIALIZE,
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
                if runs.study.is_vector:  # the laws of every channel (a name P.I tunes channel I's P)
                    key = s.laws
                    if key not in memo:
                        memo[key] = tuple(dataclasses.replace(law, **ch) for law, ch
                                          in zip(s.laws, channel_values(own, len(s.laws)), strict=True))  # fmt: skip
                    mine.append(dataclasses.replace(s, laws=memo[key]))
                    continue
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
    names = runs.study.metric_columns
    res = None
    if setups and runs.study.is_vector:  # the vector batch runs one group per call: run_grouped groups them
        res = run_grouped(setups, specs, workers=workers, specialize=specialize, hf_share=hf)
    elif setups:
        b = run_batch(setups, metrics=specs, workers=workers, specialize=specialize, hf_share=hf)
        res = (b.status, b.t_fail, b.metrics)
    out = []
    for i, cand in enumerate(candidates):
        if i in refused:
            status = np.full(n, 3, dtype=np.int8)
            mets = {m: np.full(n, np.nan) for m in names}
        else:
            assert res is not None
            k = accepted.index(i)
            sl = slice(k * n, (k + 1) * n)
            status = res[0][sl]
            mets = {m: res[2][m][sl] for m in names}
        agg, c = candidate_cost(spec, status, mets)
        out.append(CandidateEval(dict(cand), agg, c, status, mets, refused.get(i, "")))
    return out
