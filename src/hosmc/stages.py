"""The sensor and actuator rules of the sampled-data loop, written once for every loop that runs them.

Each function is one stage of :mod:`hosmc.realism`'s chain for one channel, over scalars and the small state
arrays the caller owns, compiled inline into the loop that calls it: the scalar loop
(:mod:`hosmc.simulator`) and the loop of plants with several axes (:mod:`hosmc.vector_loop`) call the same
functions, once per measured channel and once per input, so a rule cannot differ between them.

Order at the sample ``t_k`` (the module docstring of :mod:`hosmc.realism` states each rule):

* :func:`measure`: noise, then quantisation, then the delay line;
* :func:`observe`: the estimator, then the nominal model ``F_n, G_n`` at what the controller sees (the
  controller's step follows, in the caller: the loop and :mod:`hosmc.realtime`'s compiled step);
* :func:`limit`: clip to ``[u_min, u_max]``, then the rate limit with its own memory;
* :func:`stuck_at`: the stuck actuator's onset (what it holds from then on);
* :func:`faults`: on the lag's output, loss of effectiveness, then bias; a stuck actuator holds its value;
* :func:`lag_stages`: the lag's output at the start, middle and end of an RK4 sub-step, its input held.
"""

from __future__ import annotations

import math

import numpy as np

from . import rng
from ._jit import njit
from .realism import estimate

__all__ = ["measure", "observe", "limit", "stuck_at", "faults", "lag_stages", "CONTROL_ORDER"]

#: The order of a sample's control: the calls of :func:`observe` (estimator, nominal model), then the controller's
#: step. The loop, the real-time step and the exported C sample (``NAME_step_model`` of
#: :mod:`hosmc.export.generate`) are checked against it by ``tests/test_loop_table.py``.
CONTROL_ORDER = ("estimate", "F", "G", "ctrl")


@njit(inline="always")
def measure(
    k: int, x: float, xd: float, sig_x: float, sig_xd: float, q_x: float, q_xd: float, delay: int,
    buf_x: np.ndarray, buf_xd: np.ndarray, off: int, rng_state: np.ndarray,
) -> tuple[float, float]:  # fmt: skip
    """The measurement ``(x_meas, x_dot_meas)`` of one channel at sample ``k``.

    ``m_k = quantise(x_k + sigma n_k)`` (one normal draw for ``x``, then one for ``x'``, when either sigma is
    non-zero), then the delay line: the value stored ``delay`` samples ago (``m_0`` before that). The delay
    line of the channel is ``buf_x[off : off + delay + 1]`` (and ``buf_xd``), written here (not used when
    ``delay`` is 0).

    Parameters
    ----------
    k : int
        Sample index (from 0).
    x, xd : float
        The true state of the channel [x-units, x-units/s].
    sig_x, sig_xd, q_x, q_xd : float
        Noise standard deviations and quantisation steps (0: none).
    delay : int
        Delay in whole samples.
    buf_x, buf_xd : ndarray
        Delay lines (at least ``off + delay + 1`` long).
    off : int
        Offset of this channel's delay line in the buffers.
    rng_state : ndarray
        The run's MRG32k3a stream (:mod:`hosmc.rng`), advanced in place.
    """
    mx = x
    mxd = xd
    if sig_x > 0.0 or sig_xd > 0.0:
        mx = mx + sig_x * rng.normal(rng_state)
        mxd = mxd + sig_xd * rng.normal(rng_state)
    if q_x > 0.0:
        mx = q_x * math.floor(mx / q_x + 0.5)
    if q_xd > 0.0:
        mxd = q_xd * math.floor(mxd / q_xd + 0.5)
    if delay == 0:  # the line would give back what it stores: no integer divisions for the common case
        return mx, mxd
    nb = delay + 1
    buf_x[off + k % nb] = mx
    buf_xd[off + k % nb] = mxd
    j = off + ((k - delay) % nb if k >= delay else 0)
    return buf_x[j], buf_xd[j]


@njit(inline="always")
def observe(
    F, G, p_nom: np.ndarray, est: np.ndarray, z: np.ndarray, first: bool, t: float, Ts: float, mx: float, mxd: float
) -> tuple[float, float, float, float]:  # noqa: ANN001 - F, G are numba functions
    """What the controller is given at ``t`` from the measurement ``mx, mxd``: ``(x_hat, x_dot_hat, F_n, G_n)``.

    The estimator (:func:`hosmc.realism.estimate`, when ``est`` names one; its state ``z`` starts at the
    ``first`` measurement) gives ``x_hat, x_dot_hat`` (the measurement itself without one); then the nominal
    model at them, ``F_n = F(t, x_hat, x_dot_hat, p_nom)`` and ``G_n`` likewise. Its order is
    :data:`CONTROL_ORDER`; the caller then runs the controller's step on these values and the reference.
    (The step is called by the caller, not here: inside this inlined function it made the specialised loop
    about 15 % slower.)
    """
    xh = mx
    xdh = mxd
    if est[0] != 0.0:
        xh, xdh = estimate(est, z, first, mx, mxd, Ts)
    return xh, xdh, F(t, xh, xdh, p_nom), G(t, xh, xdh, p_nom)


@njit(inline="always")
def limit(u: float, u_min: float, u_max: float, rate_max: float, Ts: float, u_rl: float) -> tuple[float, float]:
    """The limiter of one input: ``(u_limited, u_rl)``, clip to ``[u_min, u_max]`` then the rate limit.

    ``u_rl`` is the rate limiter's own output at the previous sample (its memory, returned updated);
    ``u_limited`` is what the controller receives as ``u_prev`` at the next sample and the lag's input.
    """
    ua = u
    if ua > u_max:
        ua = u_max
    elif ua < u_min:
        ua = u_min
    if rate_max < math.inf:
        dmax = rate_max * Ts
        if ua > u_rl + dmax:
            ua = u_rl + dmax
        elif ua < u_rl - dmax:
            ua = u_rl - dmax
        u_rl = ua
    return ua, u_rl


@njit(inline="always")
def stuck_at(
    t: float, stuck_onset: float, stuck_value: float, ua_prev: float, stuck_hold: float, stuck_set: bool
) -> tuple[float, bool]:
    """The stuck actuator at ``t_k``: ``(stuck_hold, stuck_set)``. At the first sample at or after the onset it
    sticks at ``stuck_value``, or, when that is NaN, at ``ua_prev``, the value applied at the previous sample."""
    if t >= stuck_onset and not stuck_set:
        stuck_hold = ua_prev if math.isnan(stuck_value) else stuck_value
        stuck_set = True
    return stuck_hold, stuck_set


@njit(inline="always")
def faults(v: float, loe_on: bool, loe: float, bias_on: bool, bias: float, stuck: bool, hold: float) -> float:
    """The input applied by one actuator whose lag gives ``v``: loss of effectiveness ``(1 - loe) v``, then
    ``+ bias``, each when on; a stuck actuator applies ``hold`` instead."""
    if stuck:
        return hold
    if loe_on:
        v = (1.0 - loe) * v
    if bias_on:
        v = v + bias
    return v


@njit(inline="always")
def lag_stages(u_c: float, u_l: float, e_half: float, e_full: float) -> tuple[float, float]:
    """The lag's output at the middle and the end of a sub-step of length ``h`` that starts at ``u_l``, its
    input ``u_c`` held: ``u_l(t + s) = u_c + (u_l - u_c) e^(-s / lag)`` with ``e_half = e^(-h / (2 lag))``
    and ``e_full = e_half^2`` (exact for a first-order lag)."""
    return u_c + (u_l - u_c) * e_half, u_c + (u_l - u_c) * e_full
