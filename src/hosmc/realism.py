"""Sensor and actuator imperfections and actuator faults. Every one is off by default.

Order in the loop at sample ``t_k`` (see :mod:`hosmc.simulator`):

* sensor: ``m_k = quantise(x_k + sigma n_k)`` with ``n_k`` standard normal from a seeded MRG32k3a stream
  (one draw for ``x``, then one for ``x'``, at every sample, when either sigma is non-zero), then the
  controller sees ``m_{k - delay}`` (whole samples; before the first ``delay`` samples it sees ``m_0``);
* actuator: the commanded ``u_k`` passes, in this order,

  1. saturation ``c_k = clip(u_k, u_min, u_max)`` (``u_min = -u_max`` unless given);
  2. rate limit ``r_k = clip(c_k, r_{k-1} - rate_max Ts, r_{k-1} + rate_max Ts)``, from rest
     (``r_{-1} = 0``). Its memory ``r_{k-1}`` is its *own* previous output, the force the actuator
     produces before any fault, so faults never feed back into the slope. When 0 lies outside
     ``[u_min, u_max]``, the output ramps from rest into the range;
  3. optionally a first-order lag ``l' = (r_k - l) / lag`` (``lag > 0``; ``l(t_0) = 0``), integrated
     exactly with ``r_k`` held: its output ``l(t)`` varies within the period (default off: ``l = r_k``);
  4. the faults of fault-tolerant SMC (ref. [29] of the paper), each from its onset on: loss of
     effectiveness ``a = (1 - loe) l`` for ``t_k >= loe_onset``, then bias ``a <- a + bias`` for
     ``t_k >= bias_onset``;
  5. a stuck actuator: from ``stuck_onset`` on, ``a`` is ``stuck_value``, or, when that is NaN, the
     value applied (faults included) at the last sample before the onset (0 if the onset is ``t_0``).

  ``a_k = a(t_k)`` is ``u_applied``; without a lag it is held over ``[t_k, t_{k+1})``, with one the plant
  sees ``a(t)`` at every RK4 stage. ``r_k``, the limiter's output, is ``u_limited``: what the controller
  receives as ``u_prev`` at the next sample, and what ``saturated_share`` compares with ``u_k``
  (:mod:`hosmc.metrics`): saturation is the limiter's doing, never the lag's or a fault's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ._jit import njit
from .estimators.levant import DISCRETIZATIONS, MAX_ORDER, levant_gains, levant_step
from .validation import MAX_SAMPLES, TIME_GRID_RTOL, ParameterError, check_choice, check_integer, check_number

__all__ = [
    "Sensor", "Estimator", "Actuator", "ESTIMATOR_KINDS", "ESTIMATOR_STATE", "ACTUATOR_MEMORY", "actuator_memory",
    "estimate",
]

#: Estimator kinds as the loop encodes them.
ESTIMATOR_KINDS = {"none": 0.0, "levant": 1.0, "finite_difference": 2.0}
#: Length of the estimator's state in the loop: a Levant differentiator of the highest order, 5, holds its six
#: estimates, then its six gains (:func:`hosmc.estimators.levant.levant_gains`).
ESTIMATOR_STATE = 2 * (MAX_ORDER + 1)
#: The actuator chain's memory from one sample to the next, in the loop's order: the limiter's output
#: (the controller's ``u_prev``), the rate limiter's own output, the lag's output, the input applied at the
#: previous sample (what a stuck actuator holds), the stuck value and whether it is set (1.0) or not (0.0).
ACTUATOR_MEMORY = ("u_prev", "u_rate", "u_lag", "u_applied_prev", "stuck_hold", "stuck_set")


def actuator_memory(u_prev: float = 0.0) -> np.ndarray:
    """The actuator's memory (:data:`ACTUATOR_MEMORY`) of a run from rest whose controller sees ``u_prev``
    at its first sample."""
    m = np.zeros(len(ACTUATOR_MEMORY))
    m[0] = u_prev
    return m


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
        Measurement delay in whole samples (control periods). 0 = none. A delay in seconds is converted by
        :meth:`samples_of` (``Sensor(delay=Sensor.samples_of(0.002, Ts))``), which refuses one that is not a
        whole number of samples; scenario files take either ``delay`` (samples) or ``delay_s`` (seconds).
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

    @staticmethod
    def samples_of(delay_s: float, Ts: float) -> int:
        """The delay ``delay_s`` [s] as whole samples of the control period ``Ts`` [s].

        Raises
        ------
        ParameterError
            (parameter ``delay_s``) ``delay_s`` is negative, not finite, longer than :data:`MAX_SAMPLES`
            samples or not a whole multiple of ``Ts`` (to :data:`hosmc.validation.TIME_GRID_RTOL`): the loop
            delays by whole samples, so a fraction would silently be rounded.
        """
        Ts = check_number("Sensor", "Ts", Ts, lo=0.0, lo_open=True)
        d = check_number("Sensor", "delay_s", delay_s, lo=0.0, hi=MAX_SAMPLES * Ts)
        n = round(d / Ts)
        if abs(n * Ts - d) > TIME_GRID_RTOL * max(d, Ts):
            raise ParameterError(
                "Sensor", "delay_s", f"be a whole number of samples of Ts = {Ts!r} s (e.g. {n * Ts!r} s = {n} "
                "samples)", delay_s,
            )  # fmt: skip
        return int(n)

    def pack(self) -> np.ndarray:
        return np.array([self.sigma_x, self.sigma_x_dot, self.quant_x, self.quant_x_dot, float(self.delay)])


@dataclass(frozen=True)
class Estimator:
    """What turns the measured ``x`` into the ``x_hat, x_hat'`` the controller sees (output feedback).

    Between the sensor and the controller, at every sample: ``"none"`` passes the measured ``x, x'`` (full
    state feedback, the default); ``"levant"`` runs Levant's robust exact differentiator of ``order`` on the
    measured ``x`` alone (:mod:`hosmc.estimators.levant`; its state starts at the first measurement, the
    derivatives at 0) and gives its estimates ``z_0, z_1`` at ``t_k``; ``"finite_difference"`` gives the
    measured ``x`` and ``(x_k - x_(k-1)) / Ts`` (0 at the first sample). The nominal model ``F_n, G_n`` is
    evaluated at the estimates, and the traces record them as ``x_hat``, ``x_dot_hat``.

    Attributes
    ----------
    kind : {"none", "levant", "finite_difference"}
        The estimator.
    order : int
        Order of the differentiator (1 to 5): it estimates ``x, x', ..., x^(order)``. Default 2.
    L : float or None
        Bound of ``|x^(order+1)|`` [x-units/s^(order+1)] of the differentiator, > 0. Required with
        ``kind="levant"``: it depends on the plant's units and bandwidth, and no default suits every plant
        (``docs/estimators.md`` says how to choose it). Unused, and may be left out, by the other kinds.
    discretization : {"homogeneous", "euler"}
        The differentiator's discrete step. Default ``"homogeneous"`` (Livne and Levant).
    """

    OPTIONS = {"kind": ESTIMATOR_KINDS, "discretization": {k: float(v) for k, v in DISCRETIZATIONS.items()}}

    kind: str = "none"
    order: int = 2
    L: float | None = None
    discretization: str = "homogeneous"

    def __post_init__(self) -> None:
        check_choice("Estimator", "kind", self.kind, ESTIMATOR_KINDS)
        _store(self, "order", check_integer("Estimator", "order", self.order, lo=1, hi=MAX_ORDER))
        if self.L is not None:
            _store(self, "L", check_number("Estimator", "L", self.L, lo=0.0, lo_open=True))
        elif self.kind == "levant":
            # the one rule for the Python API, scenario files and export-c: a wrong bound makes the loop fail
            # (100 rad/s^3 lets APID-TOSMC drop the paper's pendulum), so the caller states it
            n = self.order + 1
            raise ParameterError(
                "Estimator", "L", f"be given with kind = 'levant': the bound of |x^({n})| [x-units/s^{n}] depends on "
                "the plant (docs/estimators.md says how to choose it)",
            )  # fmt: skip
        check_choice("Estimator", "discretization", self.discretization, DISCRETIZATIONS)

    def pack(self) -> np.ndarray:
        """``[kind, order, L, discretization]`` as the loop reads them (``L`` 0 when a kind does not use it)."""
        L = 0.0 if self.L is None else self.L
        return np.array(
            [ESTIMATOR_KINDS[self.kind], float(self.order), L, float(DISCRETIZATIONS[self.discretization])]
        )


@njit(inline="always")
def estimate(est: np.ndarray, z: np.ndarray, first: bool, mx: float, mxd: float, Ts: float) -> tuple[float, float]:
    """One sample of the estimator stage (:class:`Estimator`): ``(x_hat, x_hat')`` at ``t_k`` from the
    measurement ``mx, mxd``; ``z`` (length :data:`ESTIMATOR_STATE`) is advanced in place. The one
    implementation, used by the simulator's loop and by :class:`hosmc.realtime.RealtimeController`."""
    kind = est[0]
    if kind == 1.0:  # Levant's differentiator of the measured x: its estimates at t_k, then the update
        n = int(est[1])
        if first:  # the estimate starts at the first measurement; the gains depend on L alone
            z[0] = mx
            levant_gains(z, MAX_ORDER + 1, n, est[2])
        xh = z[0]
        xdh = z[1]
        levant_step(z, 0, n, mx, Ts, MAX_ORDER + 1, int(est[3]))
        return xh, xdh
    if kind == 2.0:  # backward difference of the measured x
        xdh = 0.0 if first else (mx - z[0]) / Ts
        z[0] = mx
        return mx, xdh
    return mx, mxd


@dataclass(frozen=True)
class Actuator:
    """Actuator limits and faults (``inf`` onsets/limits mean off).

    Attributes
    ----------
    u_max : float
        Upper saturation limit ``u <= u_max`` [input units] (``inf``: none).
    u_min : float or None
        Lower saturation limit ``u >= u_min`` [input units], finite and below ``u_max``; ``None`` (the
        default) is the symmetric ``-u_max``. A one-sided or asymmetric actuator (a thrust, a brake, a coil
        current squared) is ``[u_min, u_max]``, e.g. ``u_min = 0``; ``u_max`` may then be any number above
        ``u_min``.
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
    # last, so that the positional order of the fields above (and their packed slots) is unchanged
    u_min: float | None = None

    def __post_init__(self) -> None:
        # inf switches a limit or a fault off, so limits and onsets may be infinite; NaN never
        if self.u_min is None:  # symmetric: the one limit must leave room on both sides of 0
            _store(self, "u_max", check_number("Actuator", "u_max", self.u_max, finite=False, lo=0.0, lo_open=True))
        else:
            u_min = check_number("Actuator", "u_min", self.u_min)
            _store(self, "u_min", u_min)
            u_max = check_number("Actuator", "u_max", self.u_max, finite=False)
            if not u_max > u_min:
                raise ParameterError("Actuator", "u_min", f"be < u_max = {u_max!r}", self.u_min)
            _store(self, "u_max", u_max)
        _store(self, "rate_max", check_number("Actuator", "rate_max", self.rate_max, finite=False, lo=0.0,
                                              lo_open=True))  # fmt: skip
        _store(self, "loe", check_number("Actuator", "loe", self.loe, lo=0.0, hi=1.0))
        _store(self, "bias", check_number("Actuator", "bias", self.bias))
        for n in ("loe_onset", "bias_onset", "stuck_onset"):
            _store(self, n, check_number("Actuator", n, getattr(self, n), finite=False))
        # NaN is the marker for "hold the last applied value"
        _store(self, "stuck_value", check_number("Actuator", "stuck_value", self.stuck_value, allow_nan=True))
        _store(self, "lag", check_number("Actuator", "lag", self.lag, lo=0.0))

    @property
    def lower(self) -> float:
        """The lower limit in force: ``u_min``, or ``-u_max`` when it is not given [input units]."""
        return -self.u_max if self.u_min is None else self.u_min

    def pack(self) -> np.ndarray:
        """The fields in declaration order as the loop reads them, ``u_min`` resolved (:attr:`lower`)."""
        return np.array([self.lower if f.name == "u_min" else getattr(self, f.name) for f in fields(self)],
                        dtype=np.float64)  # fmt: skip
