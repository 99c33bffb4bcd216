"""The numerical sensitivity of every metric of the reproduction: reruns perturbed at rounding level.

A run is rerun with one input scaled by ``1 + k·ε`` (ε = :data:`EPSILON` = 1e-13, ``k`` in
:data:`STEPS`), one input at a time: the force pulses' magnitudes, the initial state, the disturbance
``rho`` (offset and sine amplitudes) and the true plant parameters (:data:`KNOBS`). None of these changes
the sampling grid, the metric windows or the model the controller uses beyond rounding, so a physical
comparison cannot depend on them. A metric's spread over the nominal and the perturbed runs
(:func:`hosmc.stats.envelope`) is its numerical sensitivity; :mod:`hosmc.stats` calls a difference that
does not exceed the sum of the two runs' spreads a tie. With sign switching the spread is not
rounding-sized: a 1e-13 change flips one switching decision, and the run goes another way.

Every perturbed run of one (scenario, controller) is one call of the batch engine (:func:`hosmc.batch.
run_batch`), the same loop and metric kernel as the run it perturbs. Derived quantities of the claims
(the deviation the force causes, the adaptive gains' excursion) are measured on the traces the same way:
with the functions of :mod:`hosmc.paper.runs` that the claims use.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..batch import run_batch
from ..metrics import MetricSpec
from ..scenario import Scenario
from ..simulator import LoopSetup
from ..stats import Envelope, envelope
from .runs import Run, force_deviation, gain_excursion

__all__ = [
    "EPSILON",
    "STEPS",
    "KNOBS",
    "GAIN_SIGNALS",
    "DERIVED",
    "Envelopes",
    "perturbed_setups",
    "measure",
    "spread",
    "envelope_rows",
]

#: Relative size of one perturbation step (a few units in the last place of a double is ~1e-16: ε is
#: well above rounding noise of the inputs, well below anything physical).
EPSILON = 1e-13
#: Multiples ``k`` of :data:`EPSILON`: each perturbed input is scaled by ``1 + k·ε``.
STEPS: tuple[int, ...] = (1, -1, 2, -2, 3, -3, 5, -5)
#: The adaptive gains whose excursion the gains claim judges (signals ``ctrl.<name>``).
GAIN_SIGNALS: tuple[str, ...] = ("k_p_hat", "k_i_hat", "k_d_hat")
#: Quantities measured on the traces rather than by :func:`hosmc.metrics.evaluate`.
DERIVED: tuple[str, ...] = ("max_deviation", *(f"excursion_{g}" for g in GAIN_SIGNALS))

#: ``envelopes[case][controller][metric]``; a case is a base scenario key or a variant's name.
Envelopes = Mapping[str, Mapping[str, Mapping[str, Envelope]]]


def _scale_pulses(s: LoopSetup, f: float) -> LoopSetup | None:
    if not (s.d_u.pulses or s.rho.pulses):
        return None

    def sc(sig: Any) -> Any:
        pulses = tuple(dataclasses.replace(p, magnitude=p.magnitude * f) for p in sig.pulses)
        return dataclasses.replace(sig, pulses=pulses)

    return dataclasses.replace(s, d_u=sc(s.d_u), rho=sc(s.rho))


def _scale_x0(s: LoopSetup, f: float) -> LoopSetup | None:
    if s.x0 == (0.0, 0.0):
        return None
    return dataclasses.replace(s, x0=(s.x0[0] * f, s.x0[1] * f))


def _scale_rho(s: LoopSetup, f: float) -> LoopSetup | None:
    r = s.rho
    if r.offset == 0.0 and not r.sines:
        return None
    sines = tuple(dataclasses.replace(x, amplitude=x.amplitude * f) for x in r.sines)
    return dataclasses.replace(s, rho=dataclasses.replace(r, offset=r.offset * f, sines=sines))


def _scale_plant(s: LoopSetup, f: float) -> LoopSetup | None:
    p = s.plant.params
    changes = {
        fl.name: getattr(p, fl.name) * f
        for fl in dataclasses.fields(p)
        if isinstance(getattr(p, fl.name), float) and getattr(p, fl.name) != 0.0
    }
    return dataclasses.replace(s, plant=s.plant.with_true(**changes)) if changes else None


#: What is perturbed, by name: ``(setup, factor) -> perturbed setup`` (None when the input is zero).
KNOBS: dict[str, Callable[[LoopSetup, float], LoopSetup | None]] = {
    "force pulses": _scale_pulses,
    "initial state": _scale_x0,
    "rho": _scale_rho,
    "true plant parameters": _scale_plant,
}


def perturbed_setups(setup: LoopSetup) -> list[tuple[str, int, LoopSetup]]:
    """Every perturbation of ``setup``: ``(knob, k, setup)`` for each knob of :data:`KNOBS` with a nonzero
    input and each ``k`` of :data:`STEPS`."""
    out = []
    for name, fn in KNOBS.items():
        for k in STEPS:
            p = fn(setup, 1.0 + k * EPSILON)
            if p is not None:
                out.append((name, k, p))
    return out


def measure(
    sc: Scenario,
    runs: Mapping[str, Run],
    *,
    nof: Mapping[str, Run] | None = None,
    traces: bool = False,
    tick: Callable[[str], None] | None = None,
) -> dict[str, dict[str, Envelope]]:
    """The envelope of every metric of every controller of ``sc``.

    Parameters
    ----------
    sc : Scenario
        The case.
    runs : mapping of str to Run
        Its nominal runs (the values the envelopes are centred on), by controller.
    nof : mapping of str to Run, optional
        The same runs without the force pulses, with traces: the envelope of ``max_deviation`` (the largest
        ``|e - e_nf|`` after the event) is then measured too.
    traces : bool
        Keep the perturbed runs' traces to measure :data:`DERIVED` (base scenarios); costs memory for the
        duration of one controller's batch.
    tick : callable, optional
        Called with a short text after each controller.

    Returns
    -------
    dict
        ``{controller: {metric: Envelope}}``: every metric of :attr:`hosmc.metrics.MetricSpec.NAMES`, with
        ``traces`` the derived quantities the traces allow, and ``"status"``, whose ``lost`` counts the
        reruns that failed where the run did not (or the reverse).
    """
    out: dict[str, dict[str, Envelope]] = {}
    spec: MetricSpec = sc.metrics
    t_ev = spec.event_time
    for name, run in runs.items():
        pert = perturbed_setups(sc.setup(name))
        b = run_batch([p for _, _, p in pert], metrics=spec, keep_traces=traces)
        env = {m: envelope(run.metrics[m], b.metrics[m]) for m in MetricSpec.NAMES}
        # the status as a value that a failed run loses: ``lost`` counts the reruns whose status differs
        env["status"] = envelope(1.0 if run.ok else math.nan, np.where(b.ok, 1.0, math.nan))
        if traces and b.traces is not None and run.result is not None:
            res = run.result
            ref = nof.get(name) if nof is not None else None
            if ref is not None and ref.result is not None and t_ev is not None:
                frac = spec.recovery_fraction
                nominal = force_deviation(res, ref.result, t_ev, frac)[0] if run.ok else math.nan
                vals = [force_deviation(tr, ref.result, t_ev, frac)[0] if tr.ok else math.nan for tr in b.traces]
                env["max_deviation"] = envelope(nominal, vals)
            for g in GAIN_SIGNALS:
                if f"ctrl.{g}" in res.signals:
                    vals = [gain_excursion(tr, g) for tr in b.traces]
                    env[f"excursion_{g}"] = envelope(gain_excursion(res, g), vals)
        out[name] = env
        if tick is not None:
            tick(f"envelope {sc.name}/{name}")
    return out


def spread(envelopes: Envelopes | None, case: str, controller: str, metric: str) -> float:
    """The numerical sensitivity of one value [metric unit]: its envelope's spread, 0 where none was measured
    (a failed run's NaN envelope included: failed runs are never compared by value)."""
    if envelopes is None:
        return 0.0
    e = envelopes.get(case, {}).get(controller, {}).get(metric)
    if e is None:
        return 0.0
    s = e.spread
    return 0.0 if math.isnan(s) else s


def envelope_rows(envelopes: Envelopes, metrics: tuple[str, ...]) -> list[dict[str, Any]]:
    """One row per (case, controller, metric) of ``metrics`` that was measured: plain data for the report
    and ``envelope.json``."""
    rows = []
    for case, per in envelopes.items():
        for ctrl, env in per.items():
            for m in metrics:
                if m in env:
                    rows.append({"case": case, "controller": ctrl, "metric": m, **env[m].as_dict()})
    return rows
