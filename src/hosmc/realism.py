"""Sensor and actuator imperfections and actuator faults. Every one is off by default.

Order in the loop at sample ``t_k`` (see :mod:`hosmc.simulator`):

* sensor: ``m_k = quantise(x_k + sigma n_k)`` with ``n_k`` standard normal from a seeded MRG32k3a stream,
  then the controller sees ``m_{k - delay}`` (whole samples; before the first ``delay`` samples it sees
  ``m_0``);
* actuator: ``u -> clip(u, -u_max, u_max) -> rate limit`` (``|du/dt| <= rate_max``, starting from rest at 0),
  then the faults of fault-tolerant SMC (ref. [29] of the paper): loss of effectiveness
  ``u <- (1 - loe) u`` for ``t >= loe_onset``; bias ``u <- u + bias`` for ``t >= bias_onset``; a stuck
  actuator that, from ``stuck_onset`` on, holds ``stuck_value`` or, when that is NaN, the value it applied
  at the last sample before the onset.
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
        # inf switches a limit or a fault off, so limits and onsets may be infinite; NaN never
        for n in ("u_max", "rate_max"):
            _store(self, n, check_number("Actuator", n, getattr(self, n), finite=False, lo=0.0, lo_open=True))
        _store(self, "loe", check_number("Actuator", "loe", self.loe, lo=0.0, hi=1.0))
        _store(self, "bias", check_number("Actuator", "bias", self.bias))
        for n in ("loe_onset", "bias_onset", "stuck_onset"):
            _store(self, n, check_number("Actuator", n, getattr(self, n), finite=False))
        # NaN is the marker for "hold the last applied value"
        _store(self, "stuck_value", check_number("Actuator", "stuck_value", self.stuck_value, allow_nan=True))

    def pack(self) -> np.ndarray:
        return np.array([getattr(self, f.name) for f in fields(self)], dtype=np.float64)
