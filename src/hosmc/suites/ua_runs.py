"""Runs of the underactuated suite: many prepared runs with their traces, their metrics and their envelopes.

A *case* is one prepared run (:class:`hosmc.vector_loop.VectorSetup`). :func:`run_cases` runs the cases and,
for each that asks for it, its rounding-level reruns (:func:`hosmc.suites.perturb.perturbed_setups`) through
the batch engine (:func:`hosmc.batch.run_batch`, the loop of a run alone, bit for bit), a few runs at a time so
that the traces of long runs at ``Ts = 1e-4`` s never pile up. Every metric of a run is computed from its
traces by one function, :func:`run_metrics` (hosmc's metrics, :func:`hosmc.metrics.evaluate_channels`, and the
suite's few derived ones, plus OpenSMC's crane metrics where asked for); its envelope
(:func:`hosmc.stats.envelope`) is its spread over the reruns, the numerical sensitivity the verdicts use.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..batch import run_batch
from ..metrics import NORM_ROW, MetricSpec, evaluate_channels, window_slice
from ..results import SimResult
from ..stats import Envelope, envelope
from ..vector_loop import VectorSetup
from .crane_metrics import matlab_metrics, opensmc_layout
from .perturb import perturbed_setups

__all__ = ["Case", "Outcome", "run_metrics", "run_cases", "run_setups", "CHUNK"]

#: Runs per batch call: both cores busy, the traces of at most this many runs in memory.
CHUNK = 4


@dataclass(frozen=True)
class Case:
    """One run to make.

    Attributes
    ----------
    key : str
        Its name in the report and the data files.
    setup : VectorSetup
        The prepared run.
    spec : MetricSpec
        Its metric windows (the scenario's).
    opensmc : bool
        Also compute OpenSMC's crane metrics (:func:`hosmc.suites.crane_metrics.matlab_metrics`).
    envelope : bool
        Measure the numerical sensitivity of its metrics (rounding-level reruns).
    keep : bool
        Keep its traces (figures, trace files).
    """

    key: str
    setup: VectorSetup
    spec: MetricSpec
    opensmc: bool = False
    envelope: bool = True
    keep: bool = True


@dataclass
class Outcome:
    """What a case gave: its status, metrics, envelopes and (if kept) its run."""

    key: str
    status: str
    t_fail: float
    metrics: dict[str, float]
    envelopes: dict[str, Envelope] = field(default_factory=dict)
    result: SimResult | None = None
    reruns: int = 0
    #: other data of the run (the supervisor's switch times), plain data
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Whether the run reached its horizon."""
        return self.status == "ok"

    def spread(self, metric: str) -> float:
        """The numerical sensitivity of ``metric`` (0 where none was measured)."""
        e = self.envelopes.get(metric)
        if e is None:
            return 0.0
        s = e.spread
        return 0.0 if math.isnan(s) else s

    def as_dict(self) -> dict[str, Any]:
        """Plain data (JSON)."""
        return {"case": self.key, "status": self.status, "t_fail": self.t_fail, "metrics": self.metrics,
                "envelopes": {m: e.as_dict() for m, e in self.envelopes.items()}, "reruns": self.reruns,
                **self.extra}  # fmt: skip


def run_metrics(res: SimResult, spec: MetricSpec, opensmc: bool = False) -> dict[str, float]:
    """Every metric the suite reports of one run of a plant with several axes.

    * ``IAE.<axis>`` [axis unit · s] for every axis, ``IAE`` of the error norm, over the metric window;
    * ``effort`` (``int u^2 dt`` [N^2 s]), ``TV`` (total variation of the commanded force [N], the chattering
      measure) and ``hf_share`` over the chattering window; ``u_max`` [N] over the run (commanded);
    * ``residual_swing_deg``: the largest ``|e_i|`` of the angle axes (every axis but the first) over the
      chattering window, in degrees;
    * ``max_abs_x`` [m]: the largest ``|q_1|`` over the run (the rail's use);
    * ``final_abs_e.<axis>``: ``|e_i|`` at the end;
    * with ``opensmc``, OpenSMC's crane metrics prefixed ``opensmc.``.

    A run that stopped early has NaN wherever it did not cover the window (the rule of :mod:`hosmc.metrics`).
    """
    labels = res.setup.plant.labels
    ch = evaluate_channels(res, spec)
    out = {f"IAE.{lab}": ch[lab]["IAE"] for lab in labels}
    out["IAE"] = ch[NORM_ROW]["IAE"]
    for m in ("effort", "TV", "hf_share", "u_max"):
        out[m] = ch[labels[0]][m]
    t = np.asarray(res.t, dtype=float)
    e = np.asarray(res["e"], dtype=float)
    q = np.asarray(res["q"], dtype=float)
    complete = res.ok
    w = window_slice(t, spec.chattering_window)
    out["residual_swing_deg"] = math.degrees(float(np.max(np.abs(e[w, 1:])))) if complete else math.nan
    out["max_abs_x"] = float(np.max(np.abs(q[:, 0])))
    for i, lab in enumerate(labels):
        out[f"final_abs_e.{lab}"] = float(abs(e[-1, i])) if complete else math.nan
    if opensmc:
        om = matlab_metrics(**opensmc_layout(res)) if complete else {}
        for k in ("rmse", "settling_time", "overshoot", "control_effort", "max_swing_deg", "residual_swing_deg",
                  "position_overshoot"):  # fmt: skip
            out[f"opensmc.{k}"] = float(om.get(k, math.nan))
    return out


def run_setups(setups: Sequence[VectorSetup], each: Callable[[int, SimResult], None]) -> None:
    """Run ``setups`` :data:`CHUNK` at a time with their traces; call ``each(i, result)`` for every run."""
    for i0 in range(0, len(setups), CHUNK):
        chunk = list(setups[i0:i0 + CHUNK])
        b = run_batch(chunk, keep_traces=True, hf_share=True, workers=min(len(chunk), 2))
        for j, res in enumerate(b.traces or []):
            each(i0 + j, res)


def _run_case(c: Case) -> Outcome:
    """One case and its reruns."""
    pert = perturbed_setups(c.setup) if c.envelope else []
    setups = [c.setup] + [p for _, _, p in pert]
    got: dict[int, dict[str, float]] = {}
    first: list[SimResult] = []

    def each(i: int, res: SimResult) -> None:
        got[i] = run_metrics(res, c.spec, c.opensmc)
        if i == 0:
            first.append(res)

    run_setups(setups, each)
    r0 = first[0]
    nominal = got[0]
    envs = {m: envelope(v, [got[i][m] for i in range(1, len(setups))]) for m, v in nominal.items()} if pert else {}
    t_fail = math.nan if r0.t_fail is None else float(r0.t_fail)
    return Outcome(c.key, r0.status.value, t_fail, nominal, envs, r0 if c.keep else None, len(pert))


def run_cases(cases: Sequence[Case], tick: Callable[[str], None] | None = None) -> dict[str, Outcome]:
    """Run every case and its reruns; the outcomes by key (with the run where the case keeps it)."""
    out: dict[str, Outcome] = {}
    for c in cases:
        out[c.key] = _run_case(c)
        if tick is not None:
            tick(c.key)
    return out
