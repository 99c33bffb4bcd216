"""Performance metrics of a run: one compiled kernel for single runs, batches, sweeps and the report.

:func:`evaluate` gives the standard metric set of one :class:`~hosmc.results.SimResult`, :func:`evaluate_channels`
the same set per channel (and of the error norm) of a run of a plant with several axes;
:func:`hosmc.batch.run_batch` calls the very same compiled :func:`metrics_row` inside its parallel loop,
so a run alone and the same run in a batch or a sweep give bit-identical metrics (the high-frequency share
included: its FFT runs inside numba, see below). :func:`metric_params` validates a :class:`MetricSpec`
against a run's time grid and finds every window's sample indices once.

Metrics
-------
:attr:`MetricSpec.NAMES`; the label, unit, signal and window of each are in :data:`METRIC_INFO`.

Over the **metric window** (``MetricSpec.window``), on the error ``e = x - x_d`` (see
docs/reconstruction.md §4.1):

* ``IAE = int |e| dt`` [x·s], ``ITAE = int t |e| dt`` (absolute time ``t``) [x·s²], ``ISE = int e² dt``
  [x²·s], by the trapezoid rule on the sample grid;
* ``IAE_sum = sum |e_k|``, ``ITAE_sum = sum t_k |e_k|``, ``ISE_sum = sum e_k²``: the paper's apparent
  convention (reconstruction §4.3), plain sums of the samples taken every ``sum_period`` seconds, no
  ``dt`` factor;
* ``settling_time``: the first time after which ``|e| <= settle_tol`` until the window's end [s].

Over the **chattering window** (``MetricSpec.chattering_window``): ``effort = int u² dt`` [u²·s],
``TV = sum |u_{k+1} - u_k|`` [u] and ``hf_share`` (share of the power of the detrended, Hann-windowed ``u``
above ``hf_cut``, 0..1) of the *commanded* control ``u``; ``TV_applied``, the total variation of the *applied*
control ``u_applied`` (what the actuator delivered after saturation, rate limit and faults).

Over the **whole run** (the horizon ``[t0, t0 + T]``): ``u_max = max |u|`` (commanded) and
``u_applied_max = max |u_applied|`` [u]; ``saturated_share``, the share of samples at which the actuator's
limiter (clip to ``[u_min, u_max]``, rate limit) changed the command, i.e. ``u_limited != u``, 0..1. A lag or
a fault changes ``u_applied`` without saturating: they do not count (:mod:`hosmc.realism`).

**After the event** (``[event_time, t0 + T]``): ``peak_after_event = max |e|`` [x] and
``recovery_time`` [s], the time from the event until ``|e|`` returns *for good* into
``recovery_fraction`` times that peak (default 0.1: back to 10 % of the worst error after the event). The
band is relative to the peak, so the time measures the recovery whatever the size of the disturbance: an
absolute band (``settle_tol``) wider than the peak would give 0 (the paper's setpoint kick at 2.5 s never
leaves 0.01 rad), and the peak sample itself is always outside its band, so the time is never 0 unless
``e`` is 0 throughout. An error still outside the band at the end (a disturbance whose effect does not
decay below chattering or an offset) gives NaN. Whatever else drives ``e`` after the event (a transient
still decaying, a persistent disturbance) counts too: isolating the event's own effect needs a twin run
without it, which a single run does not have.

A window ``(t_start, t_end)`` is in absolute time and includes its ends (tolerant to the rounding of the
grid ``t_k = t0 + k Ts``); ``None`` is the whole run.

Runs that stopped early
-----------------------
**Rule: a metric is a number only if the run recorded every sample of its window; otherwise it is NaN,
never a partial value and never 0. The run's status and failure time say why.** A window is covered when
the last recorded sample is at or after the window's end, so a run that fell at ``t_fail`` keeps every
metric whose window ends before ``t_fail`` (an IAE over [0, 2] s of a run that fell at 7 s), and has NaN
for every metric of a window it did not reach: TV, effort and HF share of a pendulum that fell before the
chattering window are NaN, not 0, and the whole-run and after-the-event metrics of any failed run are NaN.
The same rule, in the same compiled function, serves :func:`evaluate`, batches and ``runs.parquet``.

A spec that cannot fit the run's grid (a window past the horizon or holding no sample, a chattering window
of fewer than four samples, a ``sum_period`` that is not a whole multiple of ``Ts``, an event after the
horizon) is an error (:class:`hosmc.validation.ParameterError`) for every run, not a NaN.

Keyword names
-------------
The functions' keywords are :class:`MetricSpec`'s field names (``sum_period``, ``hf_cut``, ``settle_tol``,
``event_time``, ``recovery_fraction``). The earlier names ``period``, ``f_cut``, ``tol``, ``t_event`` and
``fraction`` meant the same and are still accepted, with a ``DeprecationWarning``.

High-frequency share
--------------------
The window's samples are detrended (their least-squares line ``a + b k`` removed) and tapered by the periodic
Hann window ``w_k = sin²(π k / n)``: ``P_k = |rfft(w (u - a - b k))|²``. A finite window of a smooth control
that is not periodic in it jumps between its ends; without the line and the taper that jump leaks power into
every bin, and a control with no high frequency at all scores 1e-4 to 1e-3 (the floor the smooth laws of the
paper's experiments sat on). With both, such a control scores below 1e-8 (Hann side lobes fall as ``f^-3``)
and sign switching at every sample still scores about 1. Each one-sided bin stands for two two-sided bins
except DC and the Nyquist bin (even length), which stand for one and are halved: sign switching at every
sample is the Nyquist bin, and counting it twice would inflate chattering. ``hf_share = sum_{f_k > hf_cut} P_k
/ sum_k P_k``: 0 for a line (a residual within :data:`HF_ROUNDING` of ``max |u|`` is the rounding of the fit,
not power; a constant is a line), NaN for a non-finite control. The FFT is numpy.fft's ``rfft``
compiled by numba through the ``rocket-fft`` package (DUCC0, the library behind ``scipy.fft``): it runs in
every batch thread, deterministic for a given length, so single runs and batches agree bit for bit. Under
``HOSMC_DISABLE_JIT=1`` NumPy's own FFT runs instead; the two agree to rounding (about 1e-15).
"""

from __future__ import annotations

import functools
import importlib.util
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np

from ._jit import JIT_ENABLED, njit
from .validation import SUM_PERIOD_RTOL, InputError, ParameterError, check_number

if JIT_ENABLED and importlib.util.find_spec("rocket_fft") is None:  # numba cannot compile np.fft without it
    raise ImportError("hosmc needs the package 'rocket-fft' (numpy.fft inside numba): pip install 'rocket-fft>=0.4'")

__all__ = [
    "window_slice", "iae", "itae", "ise", "sum_metrics", "control_effort", "max_abs", "total_variation",
    "hf_power_share", "settling_time", "peak_after", "recovery_time", "saturated_share", "trapezoid",
    "integral_metrics", "MetricSpec", "MetricInfo", "METRIC_INFO", "metric_unit", "MetricParams",
    "metric_params", "metrics_row", "evaluate", "evaluate_channels", "NORM_ROW", "NORM_ROW_NAN", "saturation_warning",
]  # fmt: skip

#: Relative rounding tolerance of a window's ends against the sample grid (scaled by max(1, |t|)).
WINDOW_TOL = 1e-9


def window_slice(t: np.ndarray, window: tuple[float, float] | None) -> slice:
    """Indices of the samples with ``t_start <= t_k <= t_end`` (tolerant to rounding of ``t_k``)."""
    if window is None:
        return slice(0, len(t))
    t_start, t_end = _window("metrics", "window", window)
    tol = WINDOW_TOL * max(1.0, abs(t_end))
    i0 = int(np.searchsorted(t, t_start - tol, side="left"))
    i1 = int(np.searchsorted(t, t_end + tol, side="right"))
    return slice(i0, i1)


def _window(owner: str, name: str, window: Any) -> tuple[float, float]:
    try:
        a, b = window
    except (TypeError, ValueError):
        raise ParameterError(owner, name, "be (t_start, t_end) in seconds", window) from None
    a = check_number(owner, name, a)
    b = check_number(owner, name, b)
    if b < a:
        raise ParameterError(owner, name, "satisfy t_start <= t_end", window)
    return a, b


# -- the compiled kernels: each metric once ------------------------------------------------------------


@njit
def trapezoid(t: np.ndarray, y: np.ndarray) -> float:
    """Trapezoid rule ``int y dt`` over the samples."""
    acc = 0.0
    for k in range(len(t) - 1):
        acc += 0.5 * (t[k + 1] - t[k]) * (y[k] + y[k + 1])
    return acc


@njit
def _integrals(t: np.ndarray, e: np.ndarray, i0: int, i1: int) -> tuple[float, float, float]:
    """IAE, ITAE, ISE by the trapezoid rule on the samples ``[i0, i1)``."""
    iae_ = 0.0
    itae_ = 0.0
    ise_ = 0.0
    for k in range(i0, i1 - 1):
        dt = t[k + 1] - t[k]
        a0 = abs(e[k])
        a1 = abs(e[k + 1])
        iae_ += 0.5 * dt * (a0 + a1)
        itae_ += 0.5 * dt * (t[k] * a0 + t[k + 1] * a1)
        ise_ += 0.5 * dt * (e[k] * e[k] + e[k + 1] * e[k + 1])
    return iae_, itae_, ise_


@njit
def _sums(t: np.ndarray, e: np.ndarray, i0: int, i1: int, stride: int) -> tuple[float, float, float]:
    """The paper's plain sums of every ``stride``-th sample of ``[i0, i1)``, starting at ``i0``."""
    a = 0.0
    b = 0.0
    c = 0.0
    for k in range(i0, i1, stride):
        v = abs(e[k])
        a += v
        b += t[k] * v
        c += e[k] * e[k]
    return a, b, c


@njit
def _effort(t: np.ndarray, u: np.ndarray, i0: int, i1: int) -> float:
    """``int u² dt`` on ``[i0, i1)``: :func:`trapezoid` of ``u²``, the same operations."""
    acc = 0.0
    for k in range(i0, i1 - 1):
        acc += 0.5 * (t[k + 1] - t[k]) * (u[k] * u[k] + u[k + 1] * u[k + 1])
    return acc


@njit
def _tv(u: np.ndarray, i0: int, i1: int) -> float:
    """``sum |u_{k+1} - u_k|`` on ``[i0, i1)``."""
    acc = 0.0
    for k in range(i0, i1 - 1):
        acc += abs(u[k + 1] - u[k])
    return acc


@njit
def _max_abs(y: np.ndarray, i0: int, i1: int) -> float:
    """``max |y|`` on the non-empty ``[i0, i1)``; NaN if any sample is NaN (``max`` is exact)."""
    acc = abs(y[i0])
    if acc != acc:
        return math.nan
    for k in range(i0 + 1, i1):
        v = abs(y[k])
        if v != v:
            return math.nan
        if v > acc:
            acc = v
    return acc


@njit
def _differ_share(u: np.ndarray, ua: np.ndarray, i0: int, i1: int) -> float:
    """Share of the samples of ``[i0, i1)`` with ``ua != u`` (NaN if either is NaN there)."""
    n = 0
    for k in range(i0, i1):
        if u[k] != u[k] or ua[k] != ua[k]:
            return math.nan
        if ua[k] != u[k]:
            n += 1
    return n / (i1 - i0)


#: A detrended control whose residual is within this share of ``max |u|`` is rounding, not power: its HF
#: share is 0 (a ramp, or a constant whose mean does not round exactly, has no fluctuation to share out).
HF_ROUNDING = 1e-12


@njit
def _hf_share(u: np.ndarray, i0: int, i1: int, d: float, f_cut: float, work: np.ndarray) -> float:
    """High-frequency power share of ``u[i0:i1]`` (sample period ``d``) above ``f_cut``; ``work`` >= i1 - i0.

    The samples are detrended (least-squares line removed) and tapered by a periodic Hann window before the
    FFT (module notes): without both, the jump between the window's ends leaks a smooth control's power into
    every bin, a floor of 1e-4 to 1e-3 on the share of a control with no high frequency at all.
    """
    n = i1 - i0
    s = 0.0
    scale = 0.0
    for k in range(n):
        v = u[i0 + k]
        s += v
        scale = max(scale, abs(v))
    if not (math.isfinite(s) and math.isfinite(scale)):
        return math.nan
    # least-squares line a + b (k - kbar), from centred sums (no cancellation of large offsets)
    kbar = 0.5 * (n - 1)
    a = s / n
    sk = 0.0
    for k in range(n):
        sk += (k - kbar) * (u[i0 + k] - a)
    b = sk / (n * (n * n - 1.0) / 12.0)  # sum (k - kbar)^2, exactly
    peak = 0.0
    for k in range(n):
        r = u[i0 + k] - a - b * (k - kbar)
        work[k] = r
        peak = max(peak, abs(r))
    if not peak > HF_ROUNDING * scale:
        return 0.0  # a line (a constant included): no fluctuation beyond the rounding of its fit
    for k in range(n):
        w = math.sin(math.pi * k / n)  # periodic Hann window sin^2(pi k / n)
        work[k] *= w * w
    X = np.fft.rfft(work[:n])
    nb = len(X)
    val = 1.0 / (n * d)  # numpy.fft.rfftfreq: f_k = k * (1 / (n d))
    total = 0.0
    high = 0.0
    for k in range(nb):
        p = X[k].real * X[k].real + X[k].imag * X[k].imag
        if k == 0 or (k == nb - 1 and n % 2 == 0):
            p *= 0.5  # DC and Nyquist bins stand for one two-sided bin, the others for two
        total += p
        if k * val > f_cut:
            high += p
    return high / total if total > 0.0 else 0.0


@njit
def _settling(t: np.ndarray, e: np.ndarray, tol: float, i0: int, i1: int) -> float:
    """First ``t_k`` of ``[i0, i1)`` after which ``|e| <= tol`` to ``i1``; NaN if outside at the end."""
    if i1 <= i0 or not abs(e[i1 - 1]) <= tol:
        return math.nan
    for k in range(i1 - 1, i0 - 1, -1):
        if not abs(e[k]) <= tol:
            return t[k + 1]
    return t[i0]


@njit
def _recovery(t: np.ndarray, e: np.ndarray, t_event: float, fraction: float, j0: int, j1: int) -> float:
    """Time from ``t_event`` until ``|e| <= fraction * max |e|`` on ``[j0, j1)`` for good (module notes)."""
    peak = _max_abs(e, j0, j1)
    if peak != peak:
        return math.nan
    if peak == 0.0:
        return 0.0
    band = fraction * peak
    if abs(e[j1 - 1]) > band:
        return math.nan  # not recovered by the end
    for k in range(j1 - 1, j0 - 1, -1):
        if abs(e[k]) > band:  # the last exit; the peak itself is outside the band, so there is one
            return t[k + 1] - t_event
    return math.nan  # unreachable: the peak sample is outside the band


# -- the standard set ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class MetricSpec:
    """Which metrics to report and over what. Every field is explicit; nothing is inferred from data.

    Attributes
    ----------
    sum_period : float
        Sampling period [s] of the paper's sum convention (reconstruction §4.3); a whole multiple of
        ``Ts``. Default 0.01 s.
    window : (float, float) or None
        Metric window of IAE/ITAE/ISE, of the sums and of the settling time [s]; ``None`` = the whole run.
    chattering_window : (float, float) or None
        Window of effort, total variations and high-frequency share [s]; ``None`` = the whole run.
    hf_cut : float
        Cut-off frequency [Hz] of the high-frequency power share. Default 50 Hz.
    settle_tol : float
        Absolute band on ``|e|`` [x-units] of the settling time. Default 0.01.
    event_time : float or None
        Time [s] of a disturbance event, for the peak error and the recovery time; ``None`` = none (NaN).
    recovery_fraction : float
        Recovery band as a fraction of the peak ``|e|`` after the event, in (0, 1). Default 0.1.
    saturation_warn : float
        A run whose ``saturated_share`` exceeds this share (in [0, 1]) is flagged as saturated
        (:func:`saturation_warning`): its control was not what the law computed. Default 0.05.
    """

    sum_period: float = 0.01
    window: tuple[float, float] | None = None
    chattering_window: tuple[float, float] | None = None
    hf_cut: float = 50.0
    settle_tol: float = 0.01
    event_time: float | None = None
    recovery_fraction: float = 0.1
    saturation_warn: float = 0.05

    def __post_init__(self) -> None:
        # the checks that need no time grid, here once (those against a run's grid: metric_params)
        own = "metrics"
        for name in ("sum_period", "hf_cut", "settle_tol"):
            object.__setattr__(self, name, check_number(own, name, getattr(self, name), lo=0.0, lo_open=True))
        frac = check_number(
            own, "recovery_fraction", self.recovery_fraction, lo=0.0, lo_open=True, hi=1.0, hi_open=True
        )
        object.__setattr__(self, "recovery_fraction", frac)
        warn = check_number(own, "saturation_warn", self.saturation_warn, lo=0.0, hi=1.0)
        object.__setattr__(self, "saturation_warn", warn)
        for name in ("window", "chattering_window"):
            w = getattr(self, name)
            object.__setattr__(self, name, None if w is None else _window(own, name, w))
        if self.event_time is not None:
            object.__setattr__(self, "event_time", check_number(own, "event_time", self.event_time))

    #: names of the metrics :func:`evaluate` returns, in order (the columns of :func:`metrics_row`)
    NAMES: ClassVar[tuple[str, ...]] = (
        "IAE", "ITAE", "ISE", "IAE_sum", "ITAE_sum", "ISE_sum", "effort", "TV", "hf_share", "TV_applied",
        "u_max", "u_applied_max", "saturated_share", "settling_time", "peak_after_event", "recovery_time",
    )  # fmt: skip


(_IAE, _ITAE, _ISE, _IAE_SUM, _ITAE_SUM, _ISE_SUM, _EFFORT, _TV, _HF, _TVA, _UMAX, _UAMAX, _SAT, _SETTLE, _PEAK,
 _RECOV) = range(len(MetricSpec.NAMES))  # fmt: skip
N_METRICS = len(MetricSpec.NAMES)


@dataclass(frozen=True)
class MetricInfo:
    """What a metric is: for table headers and captions, so none hard-codes what a metric covers.

    Attributes
    ----------
    label : str
        Short label of the quantity, e.g. ``"max |u|"``; which signal and where are :attr:`signal` and
        :attr:`over` (``u_max`` and ``u_applied_max`` share the label and differ in the signal).
    unit : str
        Unit template: ``{x}`` stands for the unit of the state ``x``, ``{u}`` for that of the input
        (:func:`metric_unit` fills them in); ``""`` for a share (dimensionless), ``"s"`` for a time.
    signal : str
        The signal it is computed from: ``"e"``, ``"u"`` (commanded), ``"u_applied"`` or ``"u_limited"``
        (the actuator limiter's output, against ``u``).
    over : str
        Where: ``"metric window"``, ``"chattering window"``, ``"whole run"`` or ``"after the event"``.
    """

    label: str
    unit: str
    signal: str
    over: str

    def __getitem__(self, key: str) -> str:
        return str(getattr(self, key))


_MW, _CW, _RUN, _EV = "metric window", "chattering window", "whole run", "after the event"

#: Description of every metric of :attr:`MetricSpec.NAMES`.
METRIC_INFO: dict[str, MetricInfo] = {
    "IAE": MetricInfo("IAE", "{x}·s", "e", _MW),
    "ITAE": MetricInfo("ITAE", "{x}·s²", "e", _MW),
    "ISE": MetricInfo("ISE", "{x}²·s", "e", _MW),
    "IAE_sum": MetricInfo("IAE_sum", "{x}", "e", _MW),
    "ITAE_sum": MetricInfo("ITAE_sum", "{x}·s", "e", _MW),
    "ISE_sum": MetricInfo("ISE_sum", "{x}²", "e", _MW),
    "effort": MetricInfo("effort ∫u² dt", "{u}²·s", "u", _CW),
    "TV": MetricInfo("TV", "{u}", "u", _CW),
    "hf_share": MetricInfo("HF share", "", "u", _CW),
    "TV_applied": MetricInfo("TV", "{u}", "u_applied", _CW),
    "u_max": MetricInfo("max |u|", "{u}", "u", _RUN),
    "u_applied_max": MetricInfo("max |u|", "{u}", "u_applied", _RUN),
    "saturated_share": MetricInfo("saturated share", "", "u_limited", _RUN),
    "settling_time": MetricInfo("settling time", "s", "e", _MW),
    "peak_after_event": MetricInfo("peak |e| after the event", "{x}", "e", _EV),
    "recovery_time": MetricInfo("recovery time", "s", "e", _EV),
}
if tuple(METRIC_INFO) != MetricSpec.NAMES:  # one list of names
    raise RuntimeError("METRIC_INFO must describe MetricSpec.NAMES, in order")


def metric_unit(name: str, x: str = "x-units", u: str = "input units") -> str:
    """The unit of metric ``name`` with the state's unit ``x`` and the input's unit ``u``, e.g. ``"rad·s"``."""
    return METRIC_INFO[name].unit.format(x=x, u=u)


# index parameters (int64) and float parameters of metrics_row
(_I0, _I1, _NEED_W, _STRIDE, _C0, _C1, _NEED_C, _NEED_RUN, _J0, _HAS_EVENT, _DO_HF) = range(11)
N_IP = 11
_TOL, _EVENT, _FCUT, _FRAC, _DT = range(5)
N_FP = 5


class MetricParams(NamedTuple):
    """What :func:`metrics_row` needs besides the samples: from :func:`metric_params`."""

    ip: np.ndarray  #: int64 window indices, sum stride, samples needed per window, flags
    fp: np.ndarray  #: float64 settle tolerance, event time, cut-off, recovery fraction, sample period

    @property
    def n_work(self) -> int:
        """Length of the work buffer :func:`metrics_row` needs (the chattering window's samples)."""
        return max(1, int(self.ip[_C1] - self.ip[_C0]))


def metric_params(spec: MetricSpec, t0: float, Ts: float, n_steps: int, *, hf_share: bool = True) -> MetricParams:
    """Validate ``spec`` for the grid ``t_k = t0 + k Ts``, ``k = 0 .. n_steps``, and find its window indices.

    Parameters
    ----------
    spec : MetricSpec
        The metric set.
    t0, Ts : float
        Start time and sample period of the run [s].
    n_steps : int
        Control periods of the horizon (``n_steps + 1`` samples for a complete run).
    hf_share : bool, optional
        Compute the high-frequency share (default True); False leaves it NaN.

    Raises
    ------
    ParameterError
        A field of ``spec`` that does not fit the grid (see the module notes), named.
    """
    if not isinstance(spec, MetricSpec):
        raise InputError(f"metrics: expected a MetricSpec, got {type(spec).__name__}")
    own = "metrics"
    n = int(n_steps) + 1
    t = t0 + np.arange(n) * Ts  # the grid run_setup reports
    t_end = float(t[-1])
    dt = float(t[1] - t[0]) if n >= 2 else float(Ts)  # as the recorded grid gives it
    period = check_number(own, "sum_period", spec.sum_period, lo=0.0, lo_open=True)
    stride = round(period / dt)
    if stride < 1 or abs(stride * dt - period) > SUM_PERIOD_RTOL * period:
        raise ParameterError(own, "sum_period", f"be a whole multiple of Ts = {dt!r} s", period)
    f_cut = check_number(own, "hf_cut", spec.hf_cut, lo=0.0, lo_open=True)
    tol = check_number(own, "settle_tol", spec.settle_tol, lo=0.0, lo_open=True)
    frac = check_number(own, "recovery_fraction", spec.recovery_fraction, lo=0.0, lo_open=True, hi=1.0, hi_open=True)

    def indices(name: str, window: Any) -> tuple[int, int, int]:
        """``[i0, i1)`` of the window and the samples a run must record to cover it."""
        if window is None:
            return 0, n, n
        a, b = _window(own, name, window)
        w_tol = WINDOW_TOL * max(1.0, abs(b))
        if b - w_tol > t_end:
            raise ParameterError(own, name, f"end within the run's horizon [{t0!r}, {t_end!r}] s", window)
        i0 = int(np.searchsorted(t, a - w_tol, side="left"))
        i1 = int(np.searchsorted(t, b + w_tol, side="right"))
        if i1 <= i0:
            raise ParameterError(own, name, f"hold at least one sample of the grid t0 + k·Ts (Ts = {Ts!r} s)", window)
        need = int(np.searchsorted(t, b - w_tol, side="left")) + 1  # up to the first sample at or after b
        return i0, i1, need

    i0, i1, need_w = indices("window", spec.window)
    c0, c1, need_c = indices("chattering_window", spec.chattering_window)
    if hf_share and c1 - c0 < 4:
        raise ParameterError(
            own, "chattering_window", "hold at least 4 samples for the HF share", spec.chattering_window
        )
    if spec.event_time is None:
        ev, j0, has_ev = math.nan, 0, 0
    else:
        ev = check_number(own, "event_time", spec.event_time)
        e_tol = WINDOW_TOL * max(1.0, abs(ev))
        if ev - e_tol > t_end:
            raise ParameterError(own, "event_time", f"be within the run's horizon [{t0!r}, {t_end!r}] s", ev)
        j0 = int(np.searchsorted(t, ev - e_tol, side="left"))
        has_ev = 1
    ip = np.array([i0, i1, need_w, stride, c0, c1, need_c, n, j0, has_ev, int(hf_share)], dtype=np.int64)
    fp = np.array([tol, ev, f_cut, frac, dt], dtype=np.float64)
    return MetricParams(ip, fp)


@njit
def metrics_row(
    t: np.ndarray, e: np.ndarray, u: np.ndarray, u_applied: np.ndarray, u_limited: np.ndarray, m: int,
    ip: np.ndarray, fp: np.ndarray, work: np.ndarray, out: np.ndarray,
) -> None:  # fmt: skip
    """Every metric of :attr:`MetricSpec.NAMES` of a run's first ``m`` samples, into ``out``.

    Parameters
    ----------
    t, e, u, u_applied, u_limited : ndarray of float64
        Time [s], error, commanded, applied control and the actuator limiter's output; at least ``m``
        samples each (more are ignored).
    m : int
        Samples the run recorded.
    ip, fp : ndarray
        :attr:`MetricParams.ip` and :attr:`MetricParams.fp` from :func:`metric_params`.
    work : ndarray of float64
        Scratch of at least :attr:`MetricParams.n_work` samples (the high-frequency share).
    out : ndarray of float64
        Receives the metrics, in :attr:`MetricSpec.NAMES` order; NaN where the rule of the module notes
        says so (a window the ``m`` samples do not cover).
    """
    for k in range(len(out)):
        out[k] = math.nan
    if m >= ip[_NEED_W]:
        i0 = ip[_I0]
        i1 = ip[_I1]
        out[_IAE], out[_ITAE], out[_ISE] = _integrals(t, e, i0, i1)
        out[_IAE_SUM], out[_ITAE_SUM], out[_ISE_SUM] = _sums(t, e, i0, i1, ip[_STRIDE])
        out[_SETTLE] = _settling(t, e, fp[_TOL], i0, i1)
    if m >= ip[_NEED_C]:
        c0 = ip[_C0]
        c1 = ip[_C1]
        out[_EFFORT] = _effort(t, u, c0, c1)
        out[_TV] = _tv(u, c0, c1)
        out[_TVA] = _tv(u_applied, c0, c1)
        if ip[_DO_HF] != 0:
            out[_HF] = _hf_share(u, c0, c1, fp[_DT], fp[_FCUT], work)
    if m >= ip[_NEED_RUN]:
        out[_UMAX] = _max_abs(u, 0, m)
        out[_UAMAX] = _max_abs(u_applied, 0, m)
        out[_SAT] = _differ_share(u, u_limited, 0, m)
        if ip[_HAS_EVENT] != 0:
            out[_PEAK] = _max_abs(e, ip[_J0], m)
            out[_RECOV] = _recovery(t, e, fp[_EVENT], fp[_FRAC], ip[_J0], m)


def _f64(y: Any) -> np.ndarray:
    return np.ascontiguousarray(y, dtype=np.float64)


def evaluate(res: Any, spec: MetricSpec) -> dict[str, float]:
    """The standard metric set of one run (:attr:`MetricSpec.NAMES`), valid for runs that stopped early.

    Parameters
    ----------
    res : SimResult
        The run (its ``t``, ``e``, ``u``, ``u_applied`` and, for the horizon, its ``setup``).
    spec : MetricSpec
        The windows and tolerances.

    Returns
    -------
    dict of str to float
        Every metric, NaN where the run did not record its window (the rule of the module notes).

    Raises
    ------
    ParameterError
        ``spec`` does not fit the run's time grid (see :func:`metric_params`).
    """
    if np.ndim(res["e"]) != 1:
        raise InputError("metrics: a run of a plant with several axes has metrics per channel: evaluate_channels")
    mp = _params_of(res, spec)
    return _row(_f64(res.t), _f64(res["e"]), _f64(res["u"]), _f64(res["u_applied"]), _f64(res["u_limited"]), mp)


def _params_of(res: Any, spec: MetricSpec) -> MetricParams:
    """The :class:`MetricParams` of a run's horizon (from its setup; a complete run's samples without one)."""
    t = res.t
    setup = getattr(res, "setup", None)
    if setup is not None:
        return metric_params(spec, setup.t0, setup.Ts, setup.n_steps)
    if res.ok and len(t) >= 2:  # a complete run: its samples are the horizon
        return metric_params(spec, float(t[0]), float(t[1] - t[0]), len(t) - 1)
    raise InputError("metrics: a run that stopped early needs its setup (the horizon) to be evaluated")


#: The row of the error norm in :func:`evaluate_channels`.
NORM_ROW = "e_norm"
#: Metrics the error-norm row leaves NaN: a total variation or a spectrum of the input norm ``|u|_2`` is not the
#: inputs' chattering, and the limiter acts input by input (the channels' rows carry them).
NORM_ROW_NAN = ("TV", "TV_applied", "hf_share", "saturated_share")


@njit
def channel_input(c: int, n: int, m: int) -> int:
    """The input whose metrics (effort, peaks, chattering) stand in channel ``c``'s row of a run with ``n``
    axes and ``m`` inputs: input ``c`` of a fully actuated plant (``m = n``), the one input when ``m = 1``
    (a cart-pole's force acts on every axis), else ``-1``: the Euclidean norm of the input vector (whose
    chattering is NaN, as in the norm row)."""
    if m == n:
        return c
    if m == 1:
        return 0
    return -1


def evaluate_channels(res: Any, spec: MetricSpec) -> dict[str, dict[str, float]]:
    """The standard metric set of each channel of a run with several axes, and of the error norm.

    Channel ``i`` (row named by the plant's label, ``"q1"``) has every metric of :attr:`MetricSpec.NAMES` on its
    error ``e_i`` and on the input :func:`channel_input` pairs with it (``u_i``, ``u_applied,i``,
    ``u_limited,i``): input ``i`` of a fully actuated plant, the one input of a plant with one. The row
    :data:`NORM_ROW` has the error metrics of ``|e|_2`` (IAE of the
    Euclidean norm of the error vector, its settling time, peak and recovery after the event) and, of the input
    vector, ``effort = int |u|_2^2 dt`` (the channels' efforts summed) and ``max |u|_2`` (commanded and
    applied); :data:`NORM_ROW_NAN` are NaN there. The same compiled kernel as :func:`evaluate`, with its rule
    for runs that stopped early (a window the run did not cover is NaN).

    Parameters
    ----------
    res : SimResult
        A run of :mod:`hosmc.vector_loop` (signals samples x channels).
    spec : MetricSpec
        The windows and tolerances.

    Returns
    -------
    dict of str to dict of str to float
        Row name (channel label, then :data:`NORM_ROW`) to its metrics.
    """
    e = np.asarray(res["e"])
    if e.ndim != 2:
        raise InputError("metrics: evaluate_channels needs a run of a plant with several axes (evaluate: one axis)")
    u, ua, ul = (np.asarray(res[k]) for k in ("u", "u_applied", "u_limited"))
    n, m = e.shape[1], u.shape[1]
    mp = _params_of(res, spec)
    t = _f64(res.t)
    plant = getattr(getattr(res, "setup", None), "plant", None)
    labels = tuple(plant.labels) if plant is not None else tuple(f"q{i + 1}" for i in range(n))
    norms = [_f64(np.sqrt(np.sum(y * y, axis=1))) for y in (u, ua, ul)]
    rows = {}
    for i in range(n):
        j = channel_input(i, n, m)
        ins = norms if j < 0 else [_f64(y[:, j]) for y in (u, ua, ul)]
        row = _row(t, _f64(e[:, i]), *ins, mp)
        rows[labels[i]] = row | dict.fromkeys(NORM_ROW_NAN, math.nan) if j < 0 else row
    norm = _row(t, _f64(res["e_norm"]), *norms, mp)
    rows[NORM_ROW] = norm | dict.fromkeys(NORM_ROW_NAN, math.nan)
    return rows


def _row(
    t: np.ndarray, e: np.ndarray, u: np.ndarray, ua: np.ndarray, ul: np.ndarray, mp: MetricParams
) -> dict[str, float]:
    out = np.empty(N_METRICS)
    metrics_row(t, e, u, ua, ul, len(t), mp.ip, mp.fp, np.empty(mp.n_work), out)
    return {k: float(v) for k, v in zip(MetricSpec.NAMES, out, strict=True)}


# -- single metrics on arrays: thin wrappers of the same kernels -----------------------------------------


def _renamed_keywords(**renames: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Accept the earlier keyword names ``old=new`` of a metric function, with a DeprecationWarning.

    The functions' keywords are :class:`MetricSpec`'s field names (``sum_period``, ``hf_cut``,
    ``settle_tol``, ``event_time``, ``recovery_fraction``); the earlier ones (``period``, ``f_cut``, ``tol``,
    ``t_event``, ``fraction``) meant exactly the same, so a call written with them gives the same result.
    """

    def deco(fn: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(fn)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            for old, new in renames.items():
                if old in kwargs:
                    if new in kwargs:
                        raise TypeError(f"{fn.__name__}() got both '{new}' and its deprecated name '{old}'")
                    warnings.warn(
                        f"{fn.__name__}(): the keyword '{old}' is deprecated; write '{new}' (the MetricSpec field "
                        "of the same meaning)", DeprecationWarning, stacklevel=2,
                    )  # fmt: skip
                    kwargs[new] = kwargs.pop(old)
            return fn(*args, **kwargs)

        return wrapper

    return deco


def _check_pair(t: np.ndarray, y: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    t = _f64(t)
    y = _f64(y)
    if t.ndim != 1 or t.shape != y.shape:
        raise InputError(f"metric input '{name}' must have the shape of t {t.shape}, got {y.shape}")
    return t, y


def integral_metrics(t: np.ndarray, e: np.ndarray, window: tuple[float, float] | None = None) -> dict[str, float]:
    """``{"IAE", "ITAE", "ISE"}`` by the trapezoid rule over ``window`` (reconstruction §4.1)."""
    t, e = _check_pair(t, e, "e")
    w = window_slice(t, window)
    a, b, c = _integrals(t, e, w.start, w.stop)
    return {"IAE": a, "ITAE": b, "ISE": c}


def iae(t: np.ndarray, e: np.ndarray, window: tuple[float, float] | None = None) -> float:
    """``int |e| dt`` over ``window``."""
    return integral_metrics(t, e, window)["IAE"]


def itae(t: np.ndarray, e: np.ndarray, window: tuple[float, float] | None = None) -> float:
    """``int t |e| dt`` over ``window`` (``t`` absolute)."""
    return integral_metrics(t, e, window)["ITAE"]


def ise(t: np.ndarray, e: np.ndarray, window: tuple[float, float] | None = None) -> float:
    """``int e^2 dt`` over ``window``."""
    return integral_metrics(t, e, window)["ISE"]


@_renamed_keywords(period="sum_period")
def sum_metrics(
    t: np.ndarray, e: np.ndarray, sum_period: float, window: tuple[float, float] | None = None
) -> dict[str, float]:
    """The paper's apparent convention (reconstruction §4.3): plain sums of samples every ``sum_period`` s.

    ``sum_period`` must be a whole multiple of the sample period of ``t``. Returns
    ``{"IAE_sum", "ITAE_sum", "ISE_sum"}``.
    """
    t, e = _check_pair(t, e, "e")
    if len(t) < 2:
        raise InputError("sum metrics need at least two samples")
    Ts = float(t[1] - t[0])
    period = check_number("metrics", "sum_period", sum_period, lo=0.0, lo_open=True)
    stride = round(period / Ts)
    if stride < 1 or abs(stride * Ts - period) > SUM_PERIOD_RTOL * period:
        raise ParameterError("metrics", "sum_period", f"be a whole multiple of Ts = {Ts!r} s", period)
    w = window_slice(t, window)
    a, b, c = _sums(t, e, w.start, w.stop, stride)
    return {"IAE_sum": a, "ITAE_sum": b, "ISE_sum": c}


def control_effort(t: np.ndarray, u: np.ndarray, window: tuple[float, float] | None = None) -> float:
    """``int u^2 dt`` over ``window`` [input-units^2 s]."""
    t, u = _check_pair(t, u, "u")
    w = window_slice(t, window)
    return _effort(t, u, w.start, w.stop)


def max_abs(t: np.ndarray, y: np.ndarray, window: tuple[float, float] | None = None) -> float:
    """``max |y|`` over ``window``; NaN for a window without samples."""
    t, y = _check_pair(t, y, "y")
    w = window_slice(t, window)
    return _max_abs(y, w.start, w.stop) if w.stop > w.start else math.nan


def total_variation(t: np.ndarray, u: np.ndarray, window: tuple[float, float] | None = None) -> float:
    """Chattering as total variation ``sum |u_{k+1} - u_k|`` over ``window`` [input units]."""
    t, u = _check_pair(t, u, "u")
    w = window_slice(t, window)
    return _tv(u, w.start, w.stop)


def saturated_share(
    t: np.ndarray, u: np.ndarray, u_limited: np.ndarray, window: tuple[float, float] | None = None
) -> float:
    """Share of the samples in ``window`` where the limiter changed the command, ``u_limited != u`` (0..1);
    NaN for an empty window. ``u_limited`` is a run's limiter output (clip, rate limit), not ``u_applied``,
    which a lag or a fault changes too."""
    t, u = _check_pair(t, u, "u")
    _, ua = _check_pair(t, u_limited, "u_limited")
    w = window_slice(t, window)
    return _differ_share(u, ua, w.start, w.stop) if w.stop > w.start else math.nan


@_renamed_keywords(f_cut="hf_cut")
def hf_power_share(t: np.ndarray, u: np.ndarray, hf_cut: float, window: tuple[float, float] | None = None) -> float:
    """Share of the detrended, Hann-windowed control's power above ``hf_cut`` [Hz] over ``window`` (0..1).

    The power spectrum is ``|rfft(w (u - a - b k))|^2`` on the sample grid (least-squares line removed,
    periodic Hann window ``w``), DC and Nyquist bins halved (module notes); 0 when ``u`` is a line (a
    constant included), NaN when it is not finite.
    """
    t, u = _check_pair(t, u, "u")
    f_cut = check_number("metrics", "hf_cut", hf_cut, lo=0.0, lo_open=True)
    w = window_slice(t, window)
    if w.stop - w.start < 4 or len(t) < 2:
        raise InputError("hf_power_share needs at least four samples in the window")
    return _hf_share(u, w.start, w.stop, float(t[1] - t[0]), f_cut, np.empty(w.stop - w.start))


@_renamed_keywords(tol="settle_tol")
def settling_time(t: np.ndarray, e: np.ndarray, settle_tol: float, window: tuple[float, float] | None = None) -> float:
    """First time in ``window`` after which ``|e| <= settle_tol`` [x-units] until the window's end; NaN if never."""
    t, e = _check_pair(t, e, "e")
    tol = check_number("metrics", "settle_tol", settle_tol, lo=0.0, lo_open=True)
    w = window_slice(t, window)
    return _settling(t, e, tol, w.start, w.stop)


@_renamed_keywords(t_event="event_time")
def peak_after(t: np.ndarray, e: np.ndarray, event_time: float, t_end: float | None = None) -> float:
    """``max |e|`` on ``[event_time, t_end]`` [x-units] (default: to the end of the run)."""
    t, e = _check_pair(t, e, "e")
    end = float(t[-1]) if t_end is None else t_end
    return max_abs(t, e, (event_time, end))


@_renamed_keywords(t_event="event_time", fraction="recovery_fraction")
def recovery_time(t: np.ndarray, e: np.ndarray, event_time: float, recovery_fraction: float = 0.1) -> float:
    """Time [s] from ``event_time`` until ``|e|`` stays within ``recovery_fraction`` of its peak after the event.

    0 if ``e`` is 0 after the event; NaN if it is still outside the band at the last sample (module notes).
    """
    t, e = _check_pair(t, e, "e")
    t_event = check_number("metrics", "event_time", event_time)
    fraction = check_number(
        "metrics", "recovery_fraction", recovery_fraction, lo=0.0, lo_open=True, hi=1.0, hi_open=True
    )
    w = window_slice(t, (t_event, max(t_event, float(t[-1]))))
    if w.stop <= w.start:
        raise InputError(f"metrics: no sample at or after the event time {t_event!r} s")
    return _recovery(t, e, t_event, fraction, w.start, w.stop)


def saturation_warning(m: dict[str, float], spec: MetricSpec) -> str | None:
    """The flag of a run whose actuator limited the control more than ``spec.saturation_warn`` of the time.

    ``m`` is a run's metrics (:func:`evaluate`). Returns one line for tables and logs, or ``None``.
    """
    share = m.get("saturated_share", math.nan)
    if not share > spec.saturation_warn:
        return None
    return (
        f"saturated: the actuator's limiter changed the commanded control {100.0 * share:.1f} % of the time "
        f"(above {100.0 * spec.saturation_warn:g} %)"
    )
