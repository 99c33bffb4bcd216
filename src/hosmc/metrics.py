"""Performance metrics of a run. Every metric takes the signal and the window explicitly; none guesses.

Integral metrics (SPEC 4.1), by the trapezoid rule on the sample grid, over ``window = (t_start, t_end)``
(inclusive; ``None`` = the whole run):

* ``IAE = int |e| dt`` [x-units s], ``ITAE = int t |e| dt`` (absolute time ``t``) [x-units s^2],
  ``ISE = int e^2 dt`` [x-units^2 s].

The paper's apparent convention (SPEC 4.3) is a plain sum of samples taken every ``period`` seconds, with
no ``dt`` factor: ``IAE_sum = sum |e_k|``, ``ITAE_sum = sum t_k |e_k|``, ``ISE_sum = sum e_k^2``.

Control: ``effort = int u^2 dt``, ``max |u|``; chattering as the total variation ``sum |u_{k+1} - u_k|``
and as the share of the (mean-removed) control's power above a cut-off frequency. Transients: settling
time into an absolute band, and peak error and recovery time after an event (a disturbance pulse).

The kernels are compiled; a single run and a batch compute metrics with the very same functions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ._jit import njit

__all__ = [
    "window_slice", "iae", "itae", "ise", "sum_metrics", "control_effort", "max_abs", "total_variation",
    "hf_power_share", "settling_time", "peak_after", "recovery_time", "trapezoid", "MetricSpec", "evaluate",
    "integral_metrics",
]  # fmt: skip


def window_slice(t: np.ndarray, window: tuple[float, float] | None) -> slice:
    """Indices of the samples with ``t_start <= t_k <= t_end`` (tolerant to rounding of ``t_k``)."""
    if window is None:
        return slice(0, len(t))
    t_start, t_end = (float(w) for w in window)
    if not (math.isfinite(t_start) and math.isfinite(t_end)) or t_end < t_start:
        raise ValueError(f"metric window must be (t_start, t_end) with t_start <= t_end, got {window!r}")
    tol = 1e-9 * max(1.0, abs(t_end))
    i0 = int(np.searchsorted(t, t_start - tol, side="left"))
    i1 = int(np.searchsorted(t, t_end + tol, side="right"))
    return slice(i0, i1)


@njit
def trapezoid(t: np.ndarray, y: np.ndarray) -> float:
    """Trapezoid rule ``int y dt`` over the samples."""
    acc = 0.0
    for k in range(len(t) - 1):
        acc += 0.5 * (t[k + 1] - t[k]) * (y[k] + y[k + 1])
    return acc


@njit
def _integrals(t: np.ndarray, e: np.ndarray) -> tuple[float, float, float]:
    iae_ = 0.0
    itae_ = 0.0
    ise_ = 0.0
    for k in range(len(t) - 1):
        dt = t[k + 1] - t[k]
        a0 = abs(e[k])
        a1 = abs(e[k + 1])
        iae_ += 0.5 * dt * (a0 + a1)
        itae_ += 0.5 * dt * (t[k] * a0 + t[k + 1] * a1)
        ise_ += 0.5 * dt * (e[k] * e[k] + e[k + 1] * e[k + 1])
    return iae_, itae_, ise_


def _check_pair(t: np.ndarray, y: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    t = np.ascontiguousarray(t, dtype=np.float64)
    y = np.ascontiguousarray(y, dtype=np.float64)
    if t.ndim != 1 or t.shape != y.shape:
        raise ValueError(f"metric input '{name}' must have the shape of t {t.shape}, got {y.shape}")
    return t, y


def integral_metrics(t: np.ndarray, e: np.ndarray, window: tuple[float, float] | None = None) -> dict[str, float]:
    """``{"IAE", "ITAE", "ISE"}`` by the trapezoid rule over ``window``."""
    t, e = _check_pair(t, e, "e")
    w = window_slice(t, window)
    a, b, c = _integrals(t[w], e[w])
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


@njit
def _sums(t: np.ndarray, e: np.ndarray, stride: int) -> tuple[float, float, float]:
    a = 0.0
    b = 0.0
    c = 0.0
    for k in range(0, len(t), stride):
        v = abs(e[k])
        a += v
        b += t[k] * v
        c += e[k] * e[k]
    return a, b, c


def sum_metrics(
    t: np.ndarray, e: np.ndarray, period: float, window: tuple[float, float] | None = None
) -> dict[str, float]:
    """The paper's apparent convention (SPEC 4.3): plain sums of samples taken every ``period`` s.

    ``period`` must be a whole multiple of the sample period of ``t``. Returns
    ``{"IAE_sum", "ITAE_sum", "ISE_sum"}``.
    """
    t, e = _check_pair(t, e, "e")
    if len(t) < 2:
        raise ValueError("sum metrics need at least two samples")
    Ts = float(t[1] - t[0])
    stride = round(period / Ts) if period > 0 else 0
    if stride < 1 or abs(stride * Ts - period) > 1e-6 * period:
        raise ValueError(f"metric parameter 'period' = {period!r} s is not a whole multiple of Ts = {Ts!r} s")
    w = window_slice(t, window)
    a, b, c = _sums(t[w], e[w], stride)
    return {"IAE_sum": a, "ITAE_sum": b, "ISE_sum": c}


def control_effort(t: np.ndarray, u: np.ndarray, window: tuple[float, float] | None = None) -> float:
    """``int u^2 dt`` over ``window`` [input-units^2 s]."""
    t, u = _check_pair(t, u, "u")
    w = window_slice(t, window)
    return trapezoid(t[w], u[w] * u[w])


def max_abs(t: np.ndarray, y: np.ndarray, window: tuple[float, float] | None = None) -> float:
    """``max |y|`` over ``window``."""
    t, y = _check_pair(t, y, "y")
    w = window_slice(t, window)
    return float(np.max(np.abs(y[w]))) if len(y[w]) else math.nan


@njit
def _tv(u: np.ndarray) -> float:
    acc = 0.0
    for k in range(len(u) - 1):
        acc += abs(u[k + 1] - u[k])
    return acc


def total_variation(t: np.ndarray, u: np.ndarray, window: tuple[float, float] | None = None) -> float:
    """Chattering as total variation ``sum |u_{k+1} - u_k|`` over ``window`` [input units]."""
    t, u = _check_pair(t, u, "u")
    return _tv(u[window_slice(t, window)])


def hf_power_share(
    t: np.ndarray, u: np.ndarray, f_cut: float, window: tuple[float, float] | None = None
) -> float:
    """Share of the mean-removed control's power above ``f_cut`` [Hz] over ``window`` (0..1).

    The power spectrum is ``|rfft(u - mean u)|^2`` on the sample grid; 0 when ``u`` is constant.
    """
    t, u = _check_pair(t, u, "u")
    if not f_cut > 0.0:
        raise ValueError(f"metric parameter 'f_cut' must be > 0 Hz, got {f_cut!r}")
    w = window_slice(t, window)
    y = u[w] - np.mean(u[w])
    if len(y) < 4:
        raise ValueError("hf_power_share needs at least four samples in the window")
    P = np.abs(np.fft.rfft(y)) ** 2
    if len(y) % 2 == 0:
        # each one-sided bin stands for two two-sided bins, except the Nyquist bin, which stands for one;
        # sign switching at every sample is exactly that bin, so counting it twice would inflate chattering
        P[-1] *= 0.5
    f = np.fft.rfftfreq(len(y), d=float(t[1] - t[0]))
    total = float(P[1:].sum())
    return float(P[f > f_cut].sum() / total) if total > 0.0 else 0.0


def settling_time(
    t: np.ndarray, e: np.ndarray, tol: float, window: tuple[float, float] | None = None
) -> float:
    """First time in ``window`` after which ``|e| <= tol`` [x-units] until the window's end; NaN if never."""
    t, e = _check_pair(t, e, "e")
    if not tol > 0.0:
        raise ValueError(f"metric parameter 'tol' must be > 0, got {tol!r}")
    w = window_slice(t, window)
    tw, ew = t[w], np.abs(e[w])
    if len(tw) == 0 or ew[-1] > tol:
        return math.nan
    outside = np.nonzero(ew > tol)[0]
    return float(tw[0] if len(outside) == 0 else tw[outside[-1] + 1])


def peak_after(t: np.ndarray, e: np.ndarray, t_event: float, t_end: float | None = None) -> float:
    """``max |e|`` on ``[t_event, t_end]`` (default: to the end of the run)."""
    t, e = _check_pair(t, e, "e")
    end = float(t[-1]) if t_end is None else t_end
    return max_abs(t, e, (t_event, end))


def recovery_time(t: np.ndarray, e: np.ndarray, t_event: float, tol: float) -> float:
    """Time from ``t_event`` until ``|e| <= tol`` for good [s]; NaN if it never recovers."""
    ts = settling_time(t, e, tol, (t_event, float(t[-1])))
    return ts - t_event if math.isfinite(ts) else math.nan


# -- the standard set, as used by the CLI, the reproduction and the batch engine ----------------------


@dataclass(frozen=True)
class MetricSpec:
    """Which metrics to report and over what. Every field is explicit; nothing is inferred from data.

    Attributes
    ----------
    sum_period : float
        Sampling period [s] of the paper's sum convention (SPEC 4.3). Default 0.01 s.
    window : (float, float) or None
        Window of IAE/ITAE/ISE and of the sums [s]; ``None`` = the whole run.
    chattering_window : (float, float) or None
        Window of total variation, high-frequency share and effort [s]; ``None`` = the whole run.
    hf_cut : float
        Cut-off frequency [Hz] of the high-frequency power share. Default 50 Hz.
    settle_tol : float
        Absolute band on ``|e|`` [x-units] for settling and recovery times. Default 0.01.
    event_time : float or None
        Time [s] of a disturbance event for peak error and recovery time; ``None`` = none.
    """

    sum_period: float = 0.01
    window: tuple[float, float] | None = None
    chattering_window: tuple[float, float] | None = None
    hf_cut: float = 50.0
    settle_tol: float = 0.01
    event_time: float | None = None

    #: names of the metrics :func:`evaluate` returns, in order
    NAMES: ClassVar[tuple[str, ...]] = (
        "IAE", "ITAE", "ISE", "IAE_sum", "ITAE_sum", "ISE_sum", "effort", "u_max", "TV", "hf_share",
        "settling_time", "peak_after_event", "recovery_time",
    )  # fmt: skip


def evaluate(t: np.ndarray, e: np.ndarray, u: np.ndarray, spec: MetricSpec) -> dict[str, float]:
    """The standard metric set of one run (see :class:`MetricSpec`); ``u`` is the controller output."""
    out = integral_metrics(t, e, spec.window)
    out |= sum_metrics(t, e, spec.sum_period, spec.window)
    cw = spec.chattering_window
    out["effort"] = control_effort(t, u, cw)
    out["u_max"] = max_abs(t, u, cw)
    out["TV"] = total_variation(t, u, cw)
    out["hf_share"] = hf_power_share(t, u, spec.hf_cut, cw)
    out["settling_time"] = settling_time(t, e, spec.settle_tol, spec.window)
    if spec.event_time is None:
        out["peak_after_event"] = math.nan
        out["recovery_time"] = math.nan
    else:
        out["peak_after_event"] = peak_after(t, e, spec.event_time)
        out["recovery_time"] = recovery_time(t, e, spec.event_time, spec.settle_tol)
    return {k: float(out[k]) for k in MetricSpec.NAMES}
