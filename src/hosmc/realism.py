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
  3. optionally a first-order lag ``l' = (r_k - l) / lag`` (``lag > 0``; ``l(t_0) = 0``), integrated
     exactly with ``r_k`` held: its output ``l(t)`` varies within the period (default off: ``l = r_k``);
  4. the faults of fault-tolerant SMC (ref. [29] of the paper), each from its onset on: loss of
     effectiveness ``a = (1 - loe) l`` for ``t_k >= loe_onset``, then bias ``a <- a + bias`` for
     ``t_k >= bias_onset``;
  5. a stuck actuator: from ``stuck_onset`` on, ``a`` is ``stuck_value``, or, when that is NaN, the
     value applied (faults included) at the last sample before the onset (0 if the onset is ``t_0``).

  ``a_k = a(t_k)`` is ``u_applied``; without a lag it is held over ``[t_k, t_{k+1})``, with one the plant
  sees ``a(t)`` at every RK4 stage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .validation import MAX_SAMPLES, check_integer, check_number

__all__ = ["Sensor", "Actuator"]


def _store(obj: object, name: str, value: float | int) -> None:
    """Keep the checked value as a plain float/int (a NumPy scalar in, a Python number stored)."""
    object.__setattr__(obj, name, value)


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
        for n in ("sigma_x", "sigma_x_dot", "quant_x", "quant_x_dot"):
            _store(self, n, check_number("Sensor", n, getattr(self, n), lo=0.0))
        # the delay line holds delay + 1 samples: a delay longer than any admissible run is a mistake
        _store(self, "delay", check_integer("Sensor", "delay", self.delay, lo=0, hi=MAX_SAMPLES))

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
    lag : float
        Time constant [s] of a first-order actuator lag ``u_l' = (u_c - u_l) / lag`` between the rate
        limiter and the faults (parasitic actuator dynamics, the physical source of chattering); 0 = none.
        Its output starts from rest at 0 and is integrated exactly over each RK4 sub-step (the command
        ``u_c`` is held), so the plant sees it continuously, not as a held value.
    """

    u_max: float = math.inf
    rate_max: float = math.inf
    loe: float = 0.0
    loe_onset: float = math.inf
    bias: float = 0.0
    bias_onset: float = math.inf
    stuck_onset: float = math.inf
    stuck_value: float = math.nan
    lag: float = 0.0

    def __post_init__(self) -> None:
        # inf switches a limit or a fault off, so limits and onsets may be infinite; NaN never
        for n in ("u_max", "rate_max"):
            _store(self, n, check_number("Actuator", n, getattr(self, n), finite=False, lo=0.0, lo_open=True))
        _store(self, "loe", check_number("Actuator", "loe", self.loe, lo=0.0, hi=1.0))
        _store(self, "bias", check_number("Actuator", "bias", self.bias))
        for n in ("loe_onset", "bias_onset", "stuck_onset"):
            _store(self, n, check_number("Actuator", n, getattr(self, n), finite=False))
        # NaN is the marker for "hold the last applied value"
        _store(self, "stuck_value", check_number("Actuator", "stuck_value", self.stuck_value, allow_nan=True))
        _store(self, "lag", check_number("Actuator", "lag", self.lag, lo=0.0))

    def pack(self) -> np.ndarray:
        return np.array([getattr(self, f.name) for f in fields(self)], dtype=np.float64)
