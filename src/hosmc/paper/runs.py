"""Runs of the paper's scenarios: one :class:`Run` per (scenario, controller), with its metrics.

Metrics come from :func:`hosmc.metrics.evaluate` and nothing else: the paper pipeline has no metric rule of
its own. This module also derives the counterfactual of a scenario (the same run without its disturbance
pulses) and finds the base experiment a variant file derives from.
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import metrics as hm
from ..controllers.super_twisting import COMPENSATED_LABEL
from ..metrics import evaluate
from ..results import SimResult
from ..scenario import Scenario, parse_scenario
from .evidence import OrderRow, OrderRuns, SlidingRun

__all__ = [
    "Run", "run_scenario", "ranking", "without_force", "base_of", "order_runs", "ORDER_PERIODS", "ORDER_SIGNALS",
    "chattering_runs", "CHATTERING_CONFIGS", "CHATTERING_PERIODS", "CHATTERING_LAGS", "force_deviation",
    "gain_excursion", "implicit_run", "sliding_run", "SLIDING_HORIZONS", "SLIDING_TS",
]  # fmt: skip


@dataclass
class Run:
    """One controller on one scenario: status, metrics and (when kept) the traces.

    Attributes
    ----------
    scenario, controller : str
        Scenario name and controller name.
    status : str
        ``"ok"``, ``"diverged"`` or ``"left_valid_region"``.
    t_fail : float or None
        Time [s] at which a failed run stopped; None for a run that reached its horizon.
    metrics : dict of str to float
        :func:`hosmc.metrics.evaluate` of the run.
    result : SimResult or None
        The traces, when kept.
    """

    scenario: str
    controller: str
    status: str
    t_fail: float | None
    metrics: dict[str, float]
    result: SimResult | None = None

    @property
    def ok(self) -> bool:
        """True when the run reached its horizon."""
        return self.status == "ok"

    def as_dict(self) -> dict[str, Any]:
        """Plain data for ``metrics.json`` (no traces)."""
        return {
            "scenario": self.scenario,
            "controller": self.controller,
            "status": self.status,
            "t_fail": self.t_fail,
            "metrics": self.metrics,
        }


def _status(res: SimResult) -> str:
    # a str-valued enum (or a plain str): the value, so that files and messages read "ok", not "Status.OK"
    return str(getattr(res.status, "value", res.status))


def _t_fail(res: SimResult) -> float | None:
    t = res.t_fail
    return None if t is None or not math.isfinite(t) else float(t)


def run_scenario(sc: Scenario, *, keep: bool = True, tick: Callable[[str], None] | None = None) -> dict[str, Run]:
    """Run every controller of ``sc`` and evaluate its metrics (reconstruction §4.1).

    Parameters
    ----------
    sc : Scenario
        The validated scenario.
    keep : bool
        Keep the traces (``Run.result``); variants need only the metrics.
    tick : callable, optional
        Called with a short text after each run (progress).

    Returns
    -------
    dict of str to Run
        By controller name, in the scenario's order.
    """
    out = {}
    for name in sc.controllers:
        res = sc.run(name)
        out[name] = Run(sc.name, name, _status(res), _t_fail(res), evaluate(res, sc.metrics), res if keep else None)
        if tick is not None:
            tick(f"{sc.name}/{name}")
    return out


def ranking(runs: Mapping[str, Run], metric: str) -> list[str]:
    """Controllers sorted by ``metric`` (ascending, best first); failed runs last, in run order.

    A failed run is never ranked by its partial metrics (they cover only the time before it stopped).
    """
    ok = [n for n, r in runs.items() if r.ok and math.isfinite(r.metrics[metric])]
    bad = [n for n in runs if n not in ok]
    return sorted(ok, key=lambda n: runs[n].metrics[metric]) + bad


def force_deviation(res: SimResult, ref: SimResult, t_event: float, fraction: float) -> tuple[float, float]:
    """What the force itself did to a run, against ``ref``, the same run without the force (:func:`without_force`).

    Returns ``max |e - e_nf|`` after the event [x-units] and the **recovery time** [s]: the time from the event
    until ``|e - e_nf|`` stays within ``fraction`` times that peak to the end of the run (the rule of
    :func:`hosmc.metrics.recovery_time`, applied to the deviation instead of the error, so a transient that
    both runs share does not count as the force's). NaN recovery: the deviation was still outside the band at
    the end. Both NaN when ``res`` stopped before the event.
    """
    n = min(len(res.t), len(ref.t))
    t = res.t[:n]
    d = res["e"][:n] - ref["e"][:n]
    if t[-1] < t_event:
        return math.nan, math.nan
    return hm.peak_after(t, d, t_event), hm.recovery_time(t, d, t_event, fraction)


def gain_excursion(res: SimResult, gain: str) -> float:
    """``max |k(t) - k(0)| / |k(0)|`` of the recorded gain ``ctrl.<gain>`` (dimensionless); NaN if ``k(0) = 0``."""
    y = res[f"ctrl.{gain}"]
    k0 = float(y[0])
    return float(np.max(np.abs(y - k0)) / abs(k0)) if k0 != 0.0 else math.nan


def without_force(sc: Scenario) -> Scenario:
    """The same scenario with every disturbance pulse removed: the counterfactual of the 1000 N force."""
    doc = copy.deepcopy(sc.document)
    for ch in ("rho", "d_u"):
        tab = doc.get("disturbance", {}).get(ch)
        if isinstance(tab, dict) and "pulses" in tab:
            tab["pulses"] = []
    return parse_scenario(doc, f"{sc.source} (without pulses)")


def base_of(path: Path, bases: Mapping[Path, str]) -> str | None:
    """The base experiment (a key of ``bases``, by resolved path) a variant file derives from via ``base``.

    Follows the chain of ``base = "..."`` keys; None when it reaches no file of ``bases`` (or a file that
    cannot be read, or a loop).
    """
    seen: set[Path] = set()
    p = path.resolve()
    while p not in seen:
        seen.add(p)
        if p in bases:
            return bases[p]
        try:
            b = tomllib.loads(p.read_text()).get("base")
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            return None
        if not isinstance(b, str):
            return None
        p = (p.parent / b).resolve()
    return None


#: Sample periods [s] of the accuracy-order runs: 1.3 decades, each a divisor of the paper's horizons.
ORDER_PERIODS: tuple[float, ...] = (1e-4, 2e-4, 5e-4, 1e-3, 2e-3)
#: The sliding variables whose accuracy orders are measured, and the orders of a third-order sliding mode.
ORDER_SIGNALS: tuple[tuple[str, int], ...] = (("s", 3), ("s_dot", 2), ("s_ddot", 1))


def order_runs(sc: Scenario, discretization: str, tick: Callable[[str], None] | None = None) -> OrderRuns:
    """APID-TOSMC on ``sc`` at every period of :data:`ORDER_PERIODS`: ``max |s|, |s'|, |s''|`` over the
    second half of the run and their log-log slopes against ``Ts``. ``tick(text)`` is called after each run.

    Levant's accuracy orders of an r-th order sliding mode under sampling, ``|s| ~ Ts^r``, ``|s'| ~ Ts^(r-1)``,
    ..., say what order a sliding mode is in fact; for a third-order sliding mode on ``s`` they are 3, 2, 1.
    Only ``Ts`` changes between the runs (and the discretisation of the sign term).
    """
    import dataclasses

    from ..simulator import simulate

    ctrl = dataclasses.replace(sc.controllers["apid_tosmc"], discretization=discretization)
    rows: list[OrderRow] = []
    for Ts in ORDER_PERIODS:
        res = simulate(
            sc.plant, ctrl, x0=sc.x0, T=sc.T, Ts=Ts, n_sub=sc.n_sub, reference=sc.reference, rho=sc.rho,
            d_u=sc.d_u, actuator=sc.actuator, sensor=sc.sensor, seed=sc.seed, estimator=sc.estimator,
        )  # fmt: skip
        late = res.t >= 0.5 * sc.T
        peak = {n: float(np.max(np.abs(res[f"ctrl.{n}"][late]))) if res.ok else math.nan for n, _ in ORDER_SIGNALS}
        rows.append(OrderRow(Ts=Ts, status=str(res.status), **peak))
        if tick is not None:
            tick(f"{sc.name}: accuracy order, {discretization}, Ts = {Ts:g} s")
    slopes = {}
    for name, _ in ORDER_SIGNALS:
        y = np.array([getattr(r, name) for r in rows])
        ok = np.isfinite(y) & (y > 0)
        fit = np.polyfit(np.log(np.array(ORDER_PERIODS)[ok]), np.log(y[ok]), 1)[0] if ok.sum() >= 3 else math.nan
        slopes[name] = float(fit)
    return OrderRuns(discretization, rows, slopes)


#: The long run of the title's "third order": its horizon in horizons of the scenario (100 s for the paper's
#: 10 s experiments) and its sample period [s].
SLIDING_HORIZONS, SLIDING_TS = 10, 1e-4


def _simulate_as(sc: Scenario, ctrl: Any, **over: Any) -> SimResult:
    """``sc`` run with controller ``ctrl``, ``over`` replacing ``T`` or ``Ts``."""
    from ..simulator import simulate

    kw = dict(T=sc.T, Ts=sc.Ts) | over
    return simulate(
        sc.plant, ctrl, x0=sc.x0, n_sub=sc.n_sub, reference=sc.reference, rho=sc.rho, d_u=sc.d_u,
        actuator=sc.actuator, sensor=sc.sensor, seed=sc.seed, estimator=sc.estimator, **kw,
    )  # fmt: skip


def implicit_run(sc: Scenario, name: str = "apid_tosmc") -> SimResult:
    """Controller ``name`` of ``sc`` with the implicit discretisation of its sign term (docs/implicit.md), the
    rest of the scenario unchanged: does a verdict on the explicit law survive without sample-rate switching?"""
    import dataclasses

    return _simulate_as(sc, dataclasses.replace(sc.controllers[name], discretization="implicit"))


def sliding_run(sc: Scenario, *, T: float | None = None, Ts: float = SLIDING_TS) -> SlidingRun:
    """What APID-TOSMC's sliding variables do over a long run (``T`` seconds at ``Ts``, explicit sign; ``T``
    defaults to :data:`SLIDING_HORIZONS` times the scenario's horizon).

    A third-order sliding mode on ``s`` would keep ``s``, ``s'`` and ``s''`` near 0. Returned, from the
    recorded ``ctrl.*`` signals: ``s`` at ``T/10`` and at ``T`` and its fitted slope over the second half
    [1/s · s-units], the mean and the range of ``s'`` and the max ``|s''|`` over the second half, the mean error
    over the last tenth and what ``s'' = 0`` with a constant ``s'`` implies for it, ``beta1 s' / k_i_hat``
    (Eq. (4): then ``P_hat`` grows as ``beta1 s' t``, which only ``k_i_hat z_I`` can follow, so ``e`` settles
    at ``beta1 s' / k_i_hat``).
    """
    T = float(SLIDING_HORIZONS * sc.T if T is None else T)
    res = _simulate_as(sc, sc.controllers["apid_tosmc"], T=T, Ts=Ts)
    status = str(getattr(res.status, "value", res.status))
    if not res.ok:
        return SlidingRun(T, Ts, status)
    t = res.t
    s, sd, sdd = res["ctrl.s"], res["ctrl.s_dot"], res["ctrl.s_ddot"]
    half = t >= 0.5 * T
    tail = t >= 0.9 * T
    k10 = int(np.searchsorted(t, 0.1 * T))
    beta1 = float(sc.controllers["apid_tosmc"].beta1)
    sd_tail = float(np.mean(sd[tail]))
    k_i = float(np.mean(res["ctrl.k_i_hat"][tail]))
    return SlidingRun(
        T, Ts, status, t_early=float(t[k10]), s_early=float(s[k10]), s_end=float(s[-1]),
        s_slope=float(np.polyfit(t[half], s[half], 1)[0]), s_dot_mean=float(np.mean(sd[half])),
        s_dot_min=float(np.min(sd[half])), s_dot_max=float(np.max(sd[half])),
        s_ddot_max=float(np.max(np.abs(sdd[half]))),
        e_mean=float(np.mean(res["e"][tail])), e_implied=beta1 * sd_tail / k_i if k_i != 0.0 else math.nan,
        beta1=beta1, k_i_hat=k_i,
    )  # fmt: skip


#: The chattering study: each controller with the sampling options of its switching term (label, overrides).
CHATTERING_CONFIGS: tuple[tuple[str, str, tuple[tuple[str, Any], ...]], ...] = (
    ("apid_tosmc", "sign, explicit", ()),
    ("apid_tosmc", "sat(s''/φ), φ = 0.1", (("switching", "sat"),)),
    ("apid_tosmc", "sign, implicit", (("discretization", "implicit"),)),
    ("apid_sosmc", "sign, explicit", ()),
    ("apid_sosmc", "sat(s'/φ), φ = 0.1", (("switching", "sat"),)),
    ("apid_sosmc", "sign, implicit", (("discretization", "implicit"),)),
    ("atosmc", "super-twisting, explicit", ()),
    ("smc", "sign, explicit", ()),
    ("smc", "sat(s/φ), φ = 0.05", (("switching", "sat"),)),
    ("smc", "sign, implicit", (("discretization", "implicit"),)),
    ("super_twisting", "explicit", ()),
    ("super_twisting", "implicit", (("discretization", "implicit"),)),
    ("super_twisting", COMPENSATED_LABEL, (("discretization", "implicit_compensated"),)),
    ("nested_hosm3", "sign on u', differentiator", ()),
    ("qc_hosm3", "quasi-continuous on u', differentiator", ()),
)
#: Sample periods [s] and actuator lags [s] of the chattering study.
CHATTERING_PERIODS: tuple[float, ...] = (1e-3, 1e-4)
CHATTERING_LAGS: tuple[float, ...] = (0.0, 2e-3)


def chattering_runs(sc: Scenario, tick: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """Every controller of :data:`CHATTERING_CONFIGS` on ``sc`` at each period and actuator lag; one row each.

    ``tick(text)`` is called after each run.

    A row holds the status and the metrics of :func:`hosmc.metrics.evaluate` that chattering is judged by
    (IAE over the metric window; TV of the commanded and applied control and the HF share over the chattering
    window). Controllers the scenario does not list run with their registered defaults.
    """
    import dataclasses

    from ..controllers import make_controller
    from ..simulator import simulate

    rows = []
    for name, option, over in CHATTERING_CONFIGS:
        base = sc.controllers.get(name) or make_controller(name)
        ctrl = dataclasses.replace(base, **dict(over))
        for Ts in CHATTERING_PERIODS:
            for lag in CHATTERING_LAGS:
                res = simulate(
                    sc.plant, ctrl, x0=sc.x0, T=sc.T, Ts=Ts, n_sub=sc.n_sub, reference=sc.reference, rho=sc.rho,
                    d_u=sc.d_u, actuator=dataclasses.replace(sc.actuator, lag=lag), sensor=sc.sensor, seed=sc.seed,
                    estimator=sc.estimator,
                )  # fmt: skip
                m = evaluate(res, sc.metrics)
                rows.append({
                    "controller": name, "option": option, "Ts": Ts, "lag": lag, "status": str(res.status),
                    "t_fail": res.t_fail, **{k: m[k] for k in ("IAE", "TV", "TV_applied", "hf_share")},
                })  # fmt: skip
                if tick is not None:
                    tick(f"{sc.name}: chattering, {name} ({option}), Ts = {Ts:g} s, lag = {lag:g} s")
    return rows
