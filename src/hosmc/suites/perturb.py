"""Rounding-level perturbations of a run of a plant with several axes: the numerical sensitivity's reruns.

The rule of :mod:`hosmc.paper.envelope` (one input scaled by ``1 + k·ε`` at a time, ε = ``EPSILON``, ``k`` in
``STEPS``, the same constants) carried over to :class:`hosmc.vector_loop.VectorSetup`: its initial state, its
input and acceleration disturbances (offsets, sine amplitudes, pulse magnitudes) and its true plant parameters.
None changes the sampling grid or the controller's model, so a physical comparison cannot depend on them; the
spread of a metric over the reruns is its numerical sensitivity (:func:`hosmc.stats.envelope`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from ..paper.envelope import EPSILON, STEPS
from ..signals import Signal
from ..vector_loop import VectorSetup

__all__ = ["EPSILON", "STEPS", "KNOBS", "perturbed_setups"]


def _scale_signal(sig: Signal, f: float) -> Signal:
    sines = tuple(dataclasses.replace(s, amplitude=s.amplitude * f) for s in sig.sines)
    pulses = tuple(dataclasses.replace(p, magnitude=p.magnitude * f) for p in sig.pulses)
    return dataclasses.replace(sig, offset=sig.offset * f, sines=sines, pulses=pulses)


def _active(sig: Signal) -> bool:
    return sig.offset != 0.0 or bool(sig.sines) or bool(sig.pulses)


def _scale_disturbance(s: VectorSetup, f: float) -> VectorSetup | None:
    if not any(_active(x) for x in (*s.d_u, *s.rho)):
        return None
    return dataclasses.replace(s, d_u=tuple(_scale_signal(x, f) for x in s.d_u),
                               rho=tuple(_scale_signal(x, f) for x in s.rho))  # fmt: skip


def _scale_x0(s: VectorSetup, f: float) -> VectorSetup | None:
    if not any(v != 0.0 for v in (*s.x0[0], *s.x0[1])):
        return None
    return dataclasses.replace(s, x0=(tuple(v * f for v in s.x0[0]), tuple(v * f for v in s.x0[1])))


def _scale_plant(s: VectorSetup, f: float) -> VectorSetup | None:
    p = s.plant.params
    changes = {fl.name: getattr(p, fl.name) * f for fl in dataclasses.fields(p)
               if isinstance(getattr(p, fl.name), float) and getattr(p, fl.name) != 0.0}  # fmt: skip
    return dataclasses.replace(s, plant=s.plant.with_true(**changes)) if changes else None


#: What is perturbed, by name: ``(setup, factor) -> perturbed setup`` (None when the input is zero).
KNOBS: dict[str, Callable[[VectorSetup, float], VectorSetup | None]] = {
    "disturbances": _scale_disturbance,
    "initial state": _scale_x0,
    "true plant parameters": _scale_plant,
}


def perturbed_setups(setup: VectorSetup, knobs: Any = None) -> list[tuple[str, int, VectorSetup]]:
    """Every perturbation of ``setup``: ``(knob, k, setup)`` for each knob of :data:`KNOBS` (or of ``knobs``,
    a subset of its names) with a nonzero input and each ``k`` of ``STEPS``."""
    out = []
    for name, fn in KNOBS.items():
        if knobs is not None and name not in knobs:
            continue
        for k in STEPS:
            p = fn(setup, 1.0 + k * EPSILON)
            if p is not None:
                out.append((name, k, p))
    return out
