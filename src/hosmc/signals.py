"""References and disturbances as data: an offset, a sum of sines and rectangular pulses.

A :class:`Signal` is ``offset + sum_i A_i sin(w_i t + phi_i) + sum_j pulse_j(t)``. References use the
smooth part only and give ``x_d, x_d', x_d''`` analytically. Disturbances enter the plant in two places
(see :mod:`hosmc.plant`): ``rho`` adds to ``x''`` (the paper's gamma(t), rad/s^2 for the pendulum) and
``d_u`` adds to the input (a force, N).

Pulses are defined by start and duration in seconds, never by "one step". Inside the simulator the smooth
part is evaluated at every RK4 stage, while a pulse is integrated exactly over each sub-step (its average
over the sub-step is held), so the impulse a pulse delivers is the same for any ``Ts``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from ._jit import njit
from .validation import ParameterError, check_number

__all__ = ["Sine", "Pulse", "Signal", "constant", "sine", "pulse", "zero"]


def _finite_fields(obj: object, positive: tuple[str, ...] = ()) -> None:
    """Check every field of a frozen signal dataclass as a finite number and store it as a float.

    Any real number is accepted (NumPy scalars included); storing plain floats keeps equality, hashing
    and the JSON metadata independent of the type the caller used.
    """
    owner = type(obj).__name__
    for f in fields(obj):  # type: ignore[arg-type]
        v = check_number(owner, f.name, getattr(obj, f.name), lo=0.0 if f.name in positive else None,
                         lo_open=True)  # fmt: skip
        object.__setattr__(obj, f.name, v)


@dataclass(frozen=True)
class Sine:
    """``amplitude * sin(omega t + phase)``; omega [rad/s], phase [rad], amplitude in the signal's unit."""

    amplitude: float
    omega: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        _finite_fields(self)


@dataclass(frozen=True)
class Pulse:
    """Rectangular pulse of ``magnitude`` on ``[start, start + duration)``; times in seconds."""

    magnitude: float
    start: float
    duration: float = 1e-3

    def __post_init__(self) -> None:
        _finite_fields(self, positive=("duration",))


@dataclass(frozen=True)
class Signal:
    """``offset + sum of sines + sum of pulses``. ``Signal()`` is identically zero."""

    offset: float = 0.0
    sines: tuple[Sine, ...] = field(default_factory=tuple)
    pulses: tuple[Pulse, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        object.__setattr__(self, "offset", check_number("Signal", "offset", self.offset))
        for name, cls in (("sines", Sine), ("pulses", Pulse)):
            items = getattr(self, name)
            if isinstance(items, str | bytes) or not hasattr(items, "__iter__"):
                raise ParameterError("Signal", name, f"be a sequence of {cls.__name__}", items)
            items = tuple(items)
            for item in items:
                if not isinstance(item, cls):
                    raise ParameterError("Signal", name, f"hold only {cls.__name__} items", item)
            object.__setattr__(self, name, items)

    def __add__(self, other: Signal) -> Signal:
        return Signal(self.offset + other.offset, self.sines + other.sines, self.pulses + other.pulses)

    def pack(self) -> np.ndarray:
        """Layout ``[offset, n_s, (A, w, phi) * n_s, n_p, (M, start, duration) * n_p]`` (float64)."""
        out = [self.offset, float(len(self.sines))]
        for s in self.sines:
            out += [s.amplitude, s.omega, s.phase]
        out.append(float(len(self.pulses)))
        for p in self.pulses:
            out += [p.magnitude, p.start, p.duration]
        return np.array(out, dtype=np.float64)

    @property
    def is_smooth(self) -> bool:
        """True when the signal has no pulses (so it can be a reference)."""
        return not self.pulses

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        """Point values at times ``t`` (pulses included; for plots and checks)."""
        t = np.asarray(t, dtype=float)
        y = np.full_like(t, self.offset)
        for s in self.sines:
            y = y + s.amplitude * np.sin(s.omega * t + s.phase)
        for p in self.pulses:
            y = y + np.where((t >= p.start) & (t < p.start + p.duration), p.magnitude, 0.0)
        return y

    def describe(self) -> dict:
        """Plain-data description for metadata."""
        return {
            "offset": self.offset,
            "sines": [vars(s) | {} for s in self.sines],
            "pulses": [vars(p) | {} for p in self.pulses],
        }


def zero() -> Signal:
    """The zero signal."""
    return Signal()


def constant(value: float) -> Signal:
    """A constant signal (a set-point reference)."""
    return Signal(offset=value)


def sine(amplitude: float, omega: float, phase: float = 0.0, offset: float = 0.0) -> Signal:
    """``offset + amplitude sin(omega t + phase)``."""
    return Signal(offset=offset, sines=(Sine(amplitude, omega, phase),))


def pulse(magnitude: float, start: float, duration: float = 1e-3) -> Signal:
    """A single rectangular pulse (default 1 ms, reconstruction §1.3)."""
    return Signal(pulses=(Pulse(magnitude, start, duration),))


# -- kernels --------------------------------------------------------------------------------------


@njit
def signal_smooth(sig: np.ndarray, t: float) -> float:
    """Smooth part (offset + sines) of a packed signal at time ``t``."""
    y = sig[0]
    ns = int(sig[1])
    for i in range(ns):
        j = 2 + 3 * i
        y += sig[j] * math.sin(sig[j + 1] * t + sig[j + 2])
    return y


@njit
def signal_pulse_average(sig: np.ndarray, ta: float, tb: float) -> float:
    """Average of the signal's pulses over ``[ta, tb]`` (exact impulse over a sub-step)."""
    ns = int(sig[1])
    j0 = 2 + 3 * ns
    npl = int(sig[j0])
    acc = 0.0
    for i in range(npl):
        j = j0 + 1 + 3 * i
        lo = max(ta, sig[j + 1])
        hi = min(tb, sig[j + 1] + sig[j + 2])
        if hi > lo:
            acc += sig[j] * (hi - lo)
    return acc / (tb - ta)


@njit
def signal_point(sig: np.ndarray, t: float) -> float:
    """Point value, pulses included (recorded in traces)."""
    y = signal_smooth(sig, t)
    ns = int(sig[1])
    j0 = 2 + 3 * ns
    npl = int(sig[j0])
    for i in range(npl):
        j = j0 + 1 + 3 * i
        if sig[j + 1] <= t < sig[j + 1] + sig[j + 2]:
            y += sig[j]
    return y


@njit
def reference_eval(sig: np.ndarray, t: float) -> tuple[float, float, float]:
    """``(x_d, x_d', x_d'')`` of the smooth part, analytically."""
    r0 = sig[0]
    r1 = 0.0
    r2 = 0.0
    ns = int(sig[1])
    for i in range(ns):
        j = 2 + 3 * i
        a = sig[j]
        w = sig[j + 1]
        ph = w * t + sig[j + 2]
        s = math.sin(ph)
        r0 += a * s
        r1 += a * w * math.cos(ph)
        r2 -= a * w * w * s
    return r0, r1, r2
