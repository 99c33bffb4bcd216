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
    * for a supervised run (signal ``ctrl.mode``), ``first_catch_t`` [s]: the first sample in a higher mode;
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
    if "ctrl.mode" in res.signals:  # a supervised run: the first catch (the first change to a higher mode)
        mode = np.asarray(res["ctrl.mode"], dtype=float)
        up = np.flatnonzero(np.diff(mode) > 0)
        out["first_catch_t"] = float(t[up[0] + 1]) if up.size else math.nan
    if opensmc:
        om = matlab_metrics(**opensmc_layout(res)) if complete else {}
        for k in ("rmse", "settling_time", "overshoot", "control_effort", "max_swing_deg", "residual_swing_deg",
                  "position_overshoot"):  # fmt: skip
            out[f"opensmc.{k}"] = float(om.get(k, math.nan))
    return out


def _group(s: VectorSetup) -> tuple[Any, ...]:
    """What one vector batch call needs in common (:func:`hosmc.vector_batch.run_vector_batch`)."""
    return (s.plant.kernels, type(s.laws[0]), s.Ts, s.n_steps, s.n_sub, s.plant.n, s.plant.m)


def run_setups(setups: Sequence[VectorSetup], each: Callable[[int, SimResult], None]) -> None:
    """Run ``setups`` with their traces, :data:`CHUNK` at a time (consecutive runs of one group), on two threads;
    call ``each(i, result)`` for every run, in order."""
    i = 0
    while i < len(setups):
        key = _group(setups[i])
        j = i + 1
        while j < len(setups) and j - i < CHUNK and _group(setups[j]) == key:
            j += 1
        b = run_batch(list(setups[i:j]), keep_traces=True, hf_share=True, workers=min(j - i, 2))
        for k, res in enumerate(b.traces or []):
            each(i + k, res)
        i = j


def run_cases(cases: Sequence[Case], tick: Callable[[str], None] | None = None) -> dict[str, Outcome]:
    """Run every case and its reruns, pooled into batch calls; the outcomes by key (with the run where the case
    keeps it). ``tick(key)`` after each case."""
    flat: list[tuple[int, VectorSetup]] = []  # (case, setup): the case's run first, then its reruns
    n_pert = []
    for ci, c in enumerate(cases):
        pert = perturbed_setups(c.setup) if c.envelope else []
        n_pert.append(len(pert))
        flat += [(ci, c.setup)] + [(ci, p) for _, _, p in pert]
    got: list[list[dict[str, float]]] = [[] for _ in cases]
    first: dict[int, SimResult] = {}  # the kept runs only: a crane run's traces are ~10^2 MB
    status: dict[int, tuple[str, float]] = {}

    def each(i: int, res: SimResult) -> None:
        ci = flat[i][0]
        c = cases[ci]
        if not got[ci]:
            status[ci] = (res.status.value, math.nan if res.t_fail is None else float(res.t_fail))
            if c.keep:
                first[ci] = res
        got[ci].append(run_metrics(res, c.spec, c.opensmc))
        if len(got[ci]) == 1 + n_pert[ci] and tick is not None:
            tick(c.key)

    run_setups([s for _, s in flat], each)
    out: dict[str, Outcome] = {}
    for ci, c in enumerate(cases):
        vals = got[ci]
        nominal = vals[0]
        envs = {m: envelope(v, [x[m] for x in vals[1:]]) for m, v in nominal.items()} if n_pert[ci] else {}
        out[c.key] = Outcome(c.key, *status[ci], nominal, envs, first.get(ci), n_pert[ci])
    return out
