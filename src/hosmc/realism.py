"""Sensor and actuator imperfections and actuator faults. Every one is off by default.

Order in the loop at sample ``t_k`` (see :mod:`hosmc.simulator`):

* sensor: ``m_k = quantise(x_k + sigma n_k)`` with ``n_k`` standard normal from a seeded MRG32k3a stream
  (one draw for ``x``, then one for ``x'``, at every sample, when either sigma is non-zero), then the
  controller sees ``m_{k - delay}`` (whole samples; before the first ``delay`` samples it sees ``m_0``);
* actuator: the commanded ``u_k`` passes, in this order,

  1. saturation ``c_k = clip(u_k, -u_max, u_max)``;
  2. rate limit ``r_k = clip(c_k, r_{k-1} - rate_max Ts, r_{k-1} + rate_max Ts)``, from rest
     (``r_{-1} = 0``). Its memory ``r_{k-1}`` is its *own* previous output, the force the actuator
     produces before any fault, so faults never feed back into the slope;
  3. the faults of fault-tolerant SMC (ref. [29] of the paper), each from its onset on: loss of
     effectiveness ``a_k = (1 - loe) r_k`` for ``t_k >= loe_onset``, then bias ``a_k <- a_k + bias`` for
     ``t_k >= bias_onset``;
  4. a stuck actuator: from ``stuck_onset`` on, ``a_k`` is ``stuck_value``, or, when that is NaN, the
     value applied (faults included) at the last sample before the onset (0 if the onset is ``t_0``).

  ``a_k`` is ``u_applied``, held over ``[t_k, t_{k+1})``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["Sensor", "Actuator"]


def _check(obj: object, name: str, ok: bool, what: str) -> None:
    if not ok:
        raise ValueError(f"{type(obj).__name__} parameter '{name}' must be {what}, got {getattr(obj, name)!r}")


def _numbers(obj: object, allow_nan: tuple[str, ...] = ()) -> None:
    for f in fields(obj):  # type: ignore[arg-type]
        v = getattr(obj, f.name)
        _check(obj, f.name, isinstance(v, int | float) and not isinstance(v, bool), "a number")
        if f.name not in allow_nan:
            _check(obj, f.name, not math.isnan(v), "a number (not NaN)")


@dataclass(frozen=True)
class Sensor:
    """Measurement of ``x`` and ``x'``.

    Attributes
    ----------
    sigma_x, sigma_x_dot : float
        Standard deviation of additive Gaussian noise [x-units, x-units/s]. 0 = none.
    quant_x, quant_x_dot : float
        Quantisation step (round to nearest multiple). 0 = none.
    delay : int
        Measurement delay in whole samples. 0 = none.
    """

    sigma_x: float = 0.0
    sigma_x_dot: float = 0.0
    quant_x: float = 0.0
    quant_x_dot: float = 0.0
    delay: int = 0

    def __post_init__(self) -> None:
        _numbers(self)
        for n in ("sigma_x", "sigma_x_dot", "quant_x", "quant_x_dot"):
            _check(self, n, math.isfinite(getattr(self, n)) and getattr(self, n) >= 0.0, "finite and >= 0")
        _check(self, "delay", isinstance(self.delay, int) and self.delay >= 0, "an integer >= 0")

    def pack(self) -> np.ndarray:
        return np.array([self.sigma_x, self.sigma_x_dot, self.quant_x, self.quant_x_dot, float(self.delay)])


@dataclass(frozen=True)
class Actuator:
    """Actuator limits and faults (``inf`` onsets/limits mean off).

    Attributes
    ----------
    u_max : float
        Saturation ``|u| <= u_max`` [input units].
    rate_max : float
        Rate limit ``|du/dt| <= rate_max`` [input units/s].
    loe, loe_onset : float
        Loss of effectiveness in [0, 1] and its onset [s].
    bias, bias_onset : float
        Additive bias [input units] and its onset [s].
    stuck_onset, stuck_value : float
        Onset [s] of a stuck actuator and the value it sticks at (NaN: the last applied value).
    """

    u_max: float = math.inf
    rate_max: float = math.inf
    loe: float = 0.0
    loe_onset: float = math.inf
    bias: float = 0.0
    bias_onset: float = math.inf
    stuck_onset: float = math.inf
    stuck_value: float = math.nan

    def __post_init__(self) -> None:
        _numbers(self, allow_nan=("stuck_value",))
        _check(self, "u_max", self.u_max > 0.0, "> 0")
        _check(self, "rate_max", self.rate_max > 0.0, "> 0")
        _check(self, "loe", 0.0 <= self.loe <= 1.0, "in [0, 1]")
        _check(self, "bias", math.isfinite(self.bias), "finite")
        _check(self, "stuck_value", not math.isinf(self.stuck_value), "finite or NaN")

    def pack(self) -> np.ndarray:
        return np.array([getattr(self, f.name) for f in fields(self)], dtype=np.float64)
