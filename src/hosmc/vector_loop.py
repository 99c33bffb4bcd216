"""The sampled-data closed loop of a plant with n degrees of freedom and m = n inputs.

The plant is ``q'' = F(t, q, q') + G(t, q, q') (u + d_u(t)) + rho(t)`` with ``q`` in R^n and ``u`` in R^m
(:mod:`hosmc.vector_plant`, general or Lagrangian form). At ``t_k = t0 + k Ts`` the loop runs the stages of
the scalar loop (:mod:`hosmc.simulator`) channel by channel, with the same stage functions
(:mod:`hosmc.stages`, :func:`hosmc.realism.estimate`):

1. *sense*: each measured channel ``q_i`` has its own sensor (noise, quantisation, delay; the noise draws
   are taken channel by channel, ``q_i`` then ``q_i'``, from one seeded stream) and its own estimator;
2. *reference and nominal model*: one reference per channel, ``F_n, G_n`` at the estimated state;
3. *control*, the nominal decoupling of a fully actuated plant: channel ``i``'s scalar law, with its own
   state and gains, sees the channel as ``q_i'' = F_n,i + w_i`` (unit input gain) and gives a virtual
   input ``w_i``; its previous control is the limited input of the previous sample mapped into its channel
   (:func:`hosmc.decoupling.previous_virtual`: its own previous ``w_i`` when no input was limited). Then
   ``u = G_n^{-1} w`` by an LU solve (:mod:`hosmc.linalg`); a singular ``G_n`` stops the run (reason
   ``singular_input_map``, status ``diverged``);
4. *actuate*: each input has its own actuator chain (clip, rate limit, lag, faults);
5. *integrate*: ``n_sub`` RK4 sub-steps of the whole state, ``u_a`` held (or the lag's output at each
   stage), disturbances per channel as in the scalar loop.

With ``n = m = 1`` and ``G_n = 1`` the arithmetic is the scalar loop's, operation for operation: the tests
run scalar plants through both loops and compare the bits. By default the loop is specialised to the plant and
the law (their functions inlined) and cached on disk per plant and law (:mod:`hosmc.specialize_cache`);
``specialize=False``, and a plant or law another process cannot import again, run the loop compiled once for
every plant and law (their functions first-class arguments, cached on disk), with the same bits. The loop holds
its tables and its own arrays *borrowed* (:mod:`hosmc.borrow`): no reference is counted in the sample loop (a
row view, a slice or an array argument would each cost an atomic increment and decrement); its own arrays are
owned by a tuple it keeps up to each return.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import time
import types
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from . import _jit, rng, specialize_cache
from .borrow import borrowed, kept
from .controllers import ControllerParams, get_controller, kernel_of, njit_step_of
from .controllers.underactuated import is_underactuated
from .decoupling import any_limited, previous_virtual, solve_decoupled
from .loop_rules import (
    DEFAULT_SPECIALIZE,
    IDEAL_ACTUATOR,
    IDEAL_SENSOR,
    NO_ESTIMATOR,
    NO_SIGNAL,
    ZERO_REFERENCE,
    check_measurement,
    n_samples,
    py_safe,
)
from .loop_table import with_controller_counter, with_error_counters
from .plant import N_ERROR_SLOTS
from .realism import ESTIMATOR_STATE, Actuator, Estimator, Sensor, actuator_memory, estimate
from .results import Reason, SimResult, Status
from .signals import (
    NO_PULSES,
    Signal,
    reference_eval,
    signal_point_inline,
    signal_pulse_average_inline,
    signal_smooth_inline,
)
from .stages import faults, lag_stages, limit, measure, stuck_at
from .validation import MAX_SUBSTEPS, InputError, ParameterError, check_number

__all__ = [
    "VectorSetup", "prepare_vector", "run_vector", "per_channel", "channel_laws", "control_channels", "vector_inputs",
    "new_vector_traces", "vector_result", "SIG_N_ROWS", "SIG_M_ROWS", "law_kind", "specialized", "run_sizes",
    "sized_loop",
]  # fmt: skip

#: Rows of the n-sized traces (samples x n each) and of the m-sized ones.
SIG_N_ROWS = ("q", "q_dot", "q_meas", "q_dot_meas", "q_hat", "q_dot_hat", "rho", "w")
SIG_M_ROWS = ("u", "u_applied", "u_limited", "d_u")
N_SIG_N = len(SIG_N_ROWS)
N_SIG_M = len(SIG_M_ROWS)
_Q, _QD, _QM, _QDM, _QH, _QDH, _RHO, _W = range(N_SIG_N)
_U, _UA, _UL, _DU = range(N_SIG_M)

_OK = int(Reason.OK)
_CONTROL = int(Reason.NON_FINITE_CONTROL)
_STATE = int(Reason.STATE_DIVERGED)
_REGION = int(Reason.LEFT_VALID_REGION)
_USER0 = int(Reason.F_RAISED)
_CTRL_RAISED = int(Reason.CONTROLLER_RAISED)


class VectorInputs(NamedTuple):
    """Everything the vector loop reads (one run). Per-channel tables are 2-D, one row per channel (n rows:
    ``cp``, ``cstate``, ``ref``, ``rho``, ``sens``, ``est``, ``est_state``) or per input (m rows: ``du``,
    ``act``, ``act_mem``); packed signals of different lengths are zero-padded, which reads the same.
    ``p_true``, ``p_nom`` carry the plant's error counters after the fields, each row of ``cp`` the
    controller's error counter after its fields. ``x0`` is ``(q, q')`` as a 2 x n array."""

    p_true: np.ndarray
    p_nom: np.ndarray
    cp: np.ndarray
    cstate: np.ndarray
    x0: np.ndarray
    t0: float
    Ts: float
    n_steps: int
    n_sub: int
    blowup: float
    ref: np.ndarray
    rho: np.ndarray
    du: np.ndarray
    act: np.ndarray
    sens: np.ndarray
    rng: np.ndarray
    est: np.ndarray
    est_state: np.ndarray
    act_mem: np.ndarray
    work: np.ndarray


class VectorTraces(NamedTuple):
    """What the vector loop writes: ``sig_n`` (rows :data:`SIG_N_ROWS` x samples x n), ``sig_m`` (rows
    :data:`SIG_M_ROWS` x samples x m), ``ref`` (samples x n x 3), ``info`` (samples x n x info signals) and
    ``final`` (2 x n), the state where the run ended."""

    sig_n: np.ndarray
    sig_m: np.ndarray
    ref: np.ndarray
    info: np.ndarray
    final: np.ndarray


def _flag(p_true: np.ndarray, p_nom: np.ndarray) -> int:
    """The user-error reason of the first plant function side (F, G, valid) whose counter is up, or 0."""
    it = p_true.shape[0] - N_ERROR_SLOTS
    inom = p_nom.shape[0] - N_ERROR_SLOTS
    for j in range(N_ERROR_SLOTS):
        if p_true[it + j] != 0.0 or p_nom[inom + j] != 0.0:
            return _USER0 + j
    return 0


_flag = _jit.njit(_flag)


@_jit.njit(inline="always")
def control_channels(
    dyn: Any, ctrl: Any, t: float, Ts: float, qh: np.ndarray, qdh: np.ndarray, R: np.ndarray, p_nom: np.ndarray,
    cp: np.ndarray, cstate: np.ndarray, u_prev: np.ndarray, last: bool, Fn: np.ndarray, Gn: np.ndarray,
    Gp: np.ndarray, W: np.ndarray, A: np.ndarray, piv: np.ndarray, w: np.ndarray, u: np.ndarray,
    infos: np.ndarray,
) -> int:  # fmt: skip
    """One sample of the nominal decoupling: ``F_n, G_n`` at the controller's view ``qh, qdh``, each channel's
    law on its virtual input, then ``u = G_n^-1 w``; returns a :class:`hosmc.results.Reason` code.

    Channel ``i``'s law (parameters ``cp[i]``, state ``cstate[i]``, advanced in place unless ``last``: the
    sample whose control is recorded but never applied steps a copy) gets ``F_n,i``, the unit input gain and
    its previous control mapped into its channel, with the reference ``R[i] = (q_d, q_d', q_d'')``; its virtual
    input goes to ``w[i]``, its signals to ``infos[i]``.

    The previous control a law sees is ``(G_n u_prev)_i`` with ``u_prev`` the limiter's output of the previous
    sample and ``G_n`` the nominal input map that sample was computed with (``Gp``). When no input was limited
    (``u_prev`` equal to the previous command, which ``u`` holds on entry) that is the law's own previous
    ``w_i``, which ``w`` holds on entry, and it gets that value exactly: a solve and a product in floating point
    would not give it back, and a saturation-aware law would see a limit that is not there. ``w``, ``u`` and
    ``Gp`` therefore persist from one sample to the next (zeros before the first).

    ``u`` is NaN when a law or the nominal model raised (their error counters) or ``G_n`` is singular
    (:data:`hosmc.linalg.SINGULAR_TOL`). ``A, piv`` (n x n, n) and ``W`` (the plant's work array) are scratch.
    The one implementation: the loop and the real-time controller of a plant with several axes call it.
    """
    n = qh.shape[0]
    n_info = infos.shape[1]
    e_ctrl = cp.shape[1] - 1  # each row's controller error counter (hosmc.controllers.base.counted_step)
    limited = any_limited(u_prev, u)
    dyn(t, qh, qdh, p_nom, Fn, Gn, W)
    code = _OK
    for i in range(n):
        wp = previous_virtual(i, limited, Gp, u_prev, w)
        info = infos[i]
        if last:
            w[i] = ctrl(cp[i], cstate[i].copy(), t, Ts, qh[i], qdh[i], R[i, 0], R[i, 1], R[i, 2], Fn[i], 1.0, wp, info)
        else:
            w[i] = ctrl(cp[i], cstate[i], t, Ts, qh[i], qdh[i], R[i, 0], R[i, 1], R[i, 2], Fn[i], 1.0, wp, info)
        if cp[i, e_ctrl] != 0.0:  # the law raised
            code = _CTRL_RAISED
            w[i] = math.nan
            for j in range(n_info):
                info[j] = math.nan
    return solve_decoupled(code, p_nom, Gn, Gp, w, A, piv, u)


@_jit.njit(inline="always")
def run_sizes(inp: VectorInputs, tr: VectorTraces) -> tuple[int, int, int]:
    """``(n, m, n_info)`` of a run: its axes, inputs and law signals per channel, read from its arrays (the loop
    compiled once for every size; the specialised loop has them as compile-time constants, :func:`sized_loop`)."""
    return inp.x0.shape[1], inp.act.shape[0], tr.info.shape[2]


def _vector_loop(dyn, valid, ctrl, inp, tr):  # noqa: ANN001, ANN202, C901, PLR0912, PLR0915 - the loop body
    """Run the vector closed loop of one :class:`VectorInputs` into :class:`VectorTraces`; return
    ``(reason, n_recorded, t_end)`` as the scalar loop does (see the module docstring for the order)."""
    p_true = borrowed(inp.p_true)
    p_nom = borrowed(inp.p_nom)
    cp = borrowed(inp.cp)
    cstate = borrowed(inp.cstate)
    t0 = inp.t0
    Ts = inp.Ts
    n_steps = inp.n_steps
    n_sub = inp.n_sub
    blowup = inp.blowup
    ref = borrowed(inp.ref)
    rho = borrowed(inp.rho)
    du = borrowed(inp.du)
    act = borrowed(inp.act)
    sens = borrowed(inp.sens)
    rng_state = borrowed(inp.rng)
    est = borrowed(inp.est)
    z = borrowed(inp.est_state)
    am = borrowed(inp.act_mem)
    W = borrowed(inp.work)
    n, m, n_info = run_sizes(inp, tr)
    e_true = p_true.shape[0] - N_ERROR_SLOTS
    T_n = borrowed(tr.sig_n)
    T_m = borrowed(tr.sig_m)
    T_ref = borrowed(tr.ref)
    T_info = borrowed(tr.info)
    final = borrowed(tr.final)
    infos = np.full((n, n_info), np.nan)  # a signal a law never writes is NaN, not uninitialised memory
    R = np.empty((n, 3))
    h = Ts / n_sub
    q = inp.x0[0].copy()
    qd = inp.x0[1].copy()
    # the sensors' delay lines, one segment of delay + 1 samples per channel
    nb = np.empty(n, dtype=np.int64)
    off = np.empty(n, dtype=np.int64)
    tot = 0
    for i in range(n):
        nb[i] = int(sens[i, 4]) + 1
        off[i] = tot
        tot += nb[i]
    buf_x = np.empty(tot)
    buf_xd = np.empty(tot)
    e_half = np.empty(m)
    e_full = np.empty(m)
    for j in range(m):
        lag = act[j, 8]
        e_half[j] = math.exp(-0.5 * h / lag) if lag > 0.0 else 0.0
        e_full[j] = e_half[j] * e_half[j]
    # the actuators' memories (hosmc.realism.ACTUATOR_MEMORY, one row per input)
    u_c = am[:, 0].copy()
    u_rl = am[:, 1].copy()
    u_l = am[:, 2].copy()
    ua_prev = am[:, 3].copy()
    stuck_hold = am[:, 4].copy()
    stuck_set = am[:, 5] != 0.0
    loe_on = np.zeros(m, dtype=np.bool_)
    bias_on = np.zeros(m, dtype=np.bool_)
    qh = np.empty(n)
    qdh = np.empty(n)
    qm = np.empty(n)
    qdm = np.empty(n)
    Fn = np.empty(n)
    Gn = np.empty((n, m))
    Gp = np.zeros((n, m))  # the nominal input map of the previous sample
    A = np.empty((n, n))
    piv = np.empty(n)
    # the previous sample's virtual inputs and commands (control_channels reads them on entry): from rest
    w = np.zeros(n)
    u = inp.act_mem[:, 0].copy()
    ua = np.empty(m)
    ua_a = np.empty(m)
    ua_m = np.empty(m)
    ua_b = np.empty(m)
    um_ = np.empty(m)
    ub_ = np.empty(m)
    dsm = np.empty(m)
    pdv = np.empty(m)
    prv = np.empty(n)
    F = np.empty(n)
    G = np.empty((n, m))
    qs = np.empty(n)
    qds = np.empty(n)
    kx = np.empty((4, n))  # the RK4 slopes of q and q', one row per stage
    kv = np.empty((4, n))
    qn = np.empty(n)
    qdn = np.empty(n)
    # the loop's own arrays, borrowed (hosmc.borrow: no reference counts in the sample loop); owned by this tuple,
    # which kept() holds up to each return
    owners = (infos, R, q, qd, nb, off, buf_x, buf_xd, e_half, e_full, u_c, u_rl, u_l, ua_prev, stuck_hold,
        stuck_set, loe_on, bias_on, qh, qdh, qm, qdm, Fn, Gn, Gp, A, piv, w, u, ua, ua_a, ua_m, ua_b, um_, ub_, dsm,
        pdv, prv, F, G, qs, qds, kx, kv, qn, qdn)
    infos, R, q, qd, nb, off = borrowed(infos), borrowed(R), borrowed(q), borrowed(qd), borrowed(nb), borrowed(off)
    buf_x, buf_xd, e_half, e_full = borrowed(buf_x), borrowed(buf_xd), borrowed(e_half), borrowed(e_full)
    u_c, u_rl, u_l, ua_prev = borrowed(u_c), borrowed(u_rl), borrowed(u_l), borrowed(ua_prev)
    stuck_hold, stuck_set, loe_on = borrowed(stuck_hold), borrowed(stuck_set), borrowed(loe_on)
    bias_on, qh, qdh, qm, qdm = borrowed(bias_on), borrowed(qh), borrowed(qdh), borrowed(qm), borrowed(qdm)
    Fn, Gn, Gp, A, piv, w = borrowed(Fn), borrowed(Gn), borrowed(Gp), borrowed(A), borrowed(piv), borrowed(w)
    u, ua, ua_a, ua_m, ua_b = borrowed(u), borrowed(ua), borrowed(ua_a), borrowed(ua_m), borrowed(ua_b)
    um_, ub_, dsm, pdv, prv, F = borrowed(um_), borrowed(ub_), borrowed(dsm), borrowed(pdv), borrowed(prv), borrowed(F)
    G, qs, qds, kx, kv, qn = borrowed(G), borrowed(qs), borrowed(qds), borrowed(kx), borrowed(kv), borrowed(qn)
    qdn = borrowed(qdn)
    for k in range(n_steps + 1):
        t = t0 + k * Ts
        # 1. sense and estimate, channel by channel
        for i in range(n):
            mx, mxd = measure(k, q[i], qd[i], sens[i, 0], sens[i, 1], sens[i, 2], sens[i, 3], int(sens[i, 4]),
                              buf_x, buf_xd, off[i], rng_state)  # fmt: skip
            qm[i] = mx
            qdm[i] = mxd
            if est[i, 0] != 0.0:
                mx, mxd = estimate(est[i], z[i], k == 0, mx, mxd, Ts)
            qh[i] = mx
            qdh[i] = mxd
        # 2. references, 3. nominal model and control (control_channels: the one order of these steps)
        for i in range(n):
            r0, r1, r2 = reference_eval(ref[i], t)
            R[i, 0] = r0
            R[i, 1] = r1
            R[i, 2] = r2
            T_ref[k, i, 0] = r0
            T_ref[k, i, 1] = r1
            T_ref[k, i, 2] = r2
        code = control_channels(dyn, ctrl, t, Ts, qh, qdh, R, p_nom, cp, cstate, u_c, k == n_steps, Fn, Gn, Gp, W,
                                A, piv, w, u, infos)  # fmt: skip
        for i in range(n):
            for j in range(n_info):
                T_info[k, i, j] = infos[i, j]
        # 4. actuate, input by input
        if k == n_steps:  # the actuators' memory at t_N (before the last control, never applied)
            for j in range(m):
                am[j, 0] = u_c[j]
                am[j, 1] = u_rl[j]
                am[j, 2] = u_l[j]
                am[j, 3] = ua_prev[j]
                am[j, 4] = stuck_hold[j]
                am[j, 5] = 1.0 if stuck_set[j] else 0.0
        finite = True
        for j in range(m):
            u_c[j], u_rl[j] = limit(u[j], act[j, 9], act[j, 0], act[j, 1], Ts, u_rl[j])
            loe_on[j] = t >= act[j, 3]
            bias_on[j] = t >= act[j, 5]
            stuck_hold[j], stuck_set[j] = stuck_at(t, act[j, 6], act[j, 7], ua_prev[j], stuck_hold[j], stuck_set[j])
            v = u_l[j] if act[j, 8] > 0.0 else u_c[j]
            ua[j] = faults(v, loe_on[j], act[j, 2], bias_on[j], act[j, 4], stuck_set[j], stuck_hold[j])
            ua_prev[j] = ua[j]
            ua_a[j] = ua[j]
            ua_m[j] = ua[j]
            ua_b[j] = ua[j]
            T_m[_U, k, j] = u[j]
            T_m[_UA, k, j] = ua[j]
            T_m[_UL, k, j] = u_c[j]
            T_m[_DU, k, j] = signal_point_inline(du[j], t)
            if not (math.isfinite(u[j]) and math.isfinite(ua[j])):
                finite = False
        for i in range(n):
            T_n[_Q, k, i] = q[i]
            T_n[_QD, k, i] = qd[i]
            T_n[_QM, k, i] = qm[i]
            T_n[_QDM, k, i] = qdm[i]
            T_n[_QH, k, i] = qh[i]
            T_n[_QDH, k, i] = qdh[i]
            T_n[_RHO, k, i] = signal_point_inline(rho[i], t)
            T_n[_W, k, i] = w[i]
        if code != _OK or not finite:
            for i in range(n):
                final[0, i] = q[i]
                final[1, i] = qd[i]
            kept(owners)
            return (_CONTROL if code == _OK else code), k + 1, t
        if k == n_steps:
            break
        # 5. integrate over [t_k, t_k+1]: RK4 sub-steps
        for s in range(n_sub):
            ta = t + s * h
            tb = t + (s + 1) * h
            tm = ta + 0.5 * h
            for j in range(m):
                if act[j, 8] > 0.0:
                    um_[j], ub_[j] = lag_stages(u_c[j], u_l[j], e_half[j], e_full[j])
                    ua_a[j] = faults(u_l[j], loe_on[j], act[j, 2], bias_on[j], act[j, 4], stuck_set[j], stuck_hold[j])
                    ua_m[j] = faults(um_[j], loe_on[j], act[j, 2], bias_on[j], act[j, 4], stuck_set[j], stuck_hold[j])
                    ua_b[j] = faults(ub_[j], loe_on[j], act[j, 2], bias_on[j], act[j, 4], stuck_set[j], stuck_hold[j])
                    u_l[j] = ub_[j]
                pdv[j] = signal_pulse_average_inline(du[j], ta, tb)
            for i in range(n):
                prv[i] = signal_pulse_average_inline(rho[i], ta, tb)
            # the four RK4 stages, (ta, q, q'), (tm, q + h/2 k1x, q' + h/2 k1v), (tm, .. k2), (tb, q + h k3x, ..):
            # q'' = F + G (u_a + d_u) + rho of the true plant with the applied input of the stage (the lag's output)
            # and the pulses' averages over the sub-step (pdv per input, prv per axis). The operand order is the
            # scalar loop's, channel by channel (((F + G (u_a + d_u_smooth + d_u_pulse)) + rho_smooth) + rho_pulse),
            # so that one axis gives its bits. Written once for the four stages in the loop body, not as a function
            # inlined four times: numba counts a reference for every array argument of an inlined call (atomic
            # increments and decrements that cost more than the stage's arithmetic).
            for st in range(4):
                if st == 0:
                    ts = ta
                    for i in range(n):
                        qs[i] = q[i]
                        qds[i] = qd[i]
                else:
                    c = h if st == 3 else 0.5 * h
                    ts = tb if st == 3 else tm
                    for i in range(n):
                        qs[i] = q[i] + c * kx[st - 1, i]
                        qds[i] = qd[i] + c * kv[st - 1, i]
                for i in range(n):
                    kx[st, i] = qds[i]
                dyn(ts, qs, qds, p_true, F, G, W)
                for j in range(m):
                    uas = ua_a[j] if st == 0 else (ua_b[j] if st == 3 else ua_m[j])
                    dsm[j] = uas + signal_smooth_inline(du[j], ts) + pdv[j]
                for i in range(n):
                    a = F[i]
                    for j in range(m):
                        a = a + G[i, j] * dsm[j]
                    kv[st, i] = a + signal_smooth_inline(rho[i], ts) + prv[i]
            bad = False
            for i in range(n):
                qn[i] = q[i] + (h / 6.0) * (kx[0, i] + 2.0 * kx[1, i] + 2.0 * kx[2, i] + kx[3, i])
                qdn[i] = qd[i] + (h / 6.0) * (kv[0, i] + 2.0 * kv[1, i] + 2.0 * kv[2, i] + kv[3, i])
                if not (math.isfinite(qn[i]) and math.isfinite(qdn[i])) or abs(qn[i]) > blowup or abs(qdn[i]) > blowup:
                    bad = True
            if p_true[e_true] + p_true[e_true + 1] != 0.0:
                for i in range(n):
                    final[0, i] = q[i]
                    final[1, i] = qd[i]
                kept(owners)
                return _flag(p_true, p_nom), k + 1, ta
            if bad:
                for i in range(n):
                    final[0, i] = qn[i]
                    final[1, i] = qdn[i]
                kept(owners)
                return _STATE, k + 1, tb
            for i in range(n):
                q[i] = qn[i]
                qd[i] = qdn[i]
            if valid(tb, q, qd, p_true) < 0.5:
                for i in range(n):
                    final[0, i] = q[i]
                    final[1, i] = qd[i]
                if p_true[e_true + 2] != 0.0:
                    kept(owners)
                    return _USER0 + 2, k + 1, tb
                kept(owners)
                return _REGION, k + 1, tb
    for i in range(n):
        final[0, i] = q[i]
        final[1, i] = qd[i]
    kept(owners)
    return _OK, n_steps + 1, math.nan


# -- per-channel laws --------------------------------------------------------------------------------------
@functools.cache
def default_law(cls: type[ControllerParams]) -> ControllerParams:
    """The law class's defaults, built and checked once (a frozen law, shared by every run that names it)."""
    return cls()


def per_channel(
    law: ControllerParams | str | type[ControllerParams], n: int, **gains: Any
) -> tuple[ControllerParams, ...]:
    """``n`` copies of a scalar law, one per channel, with the given parameters per channel.

    Parameters
    ----------
    law : ControllerParams, str or class
        The law of every channel (an instance gives the parameters not listed in ``gains``; a name or a
        class its defaults).
    n : int
        Number of channels.
    **gains : float or sequence of n floats
        A parameter of the law: one number (every channel) or one per channel,
        e.g. ``per_channel("smc", 2, c=(5.0, 8.0))``.

    Raises
    ------
    ParameterError
        A sequence whose length is not ``n``, or a value the law refuses (the message names the channel).
    """
    if isinstance(law, str):
        law = default_law(get_controller(law))
    elif isinstance(law, type) and issubclass(law, ControllerParams):
        law = default_law(law)
    if not isinstance(law, ControllerParams):
        raise TypeError(f"'law' must be controller parameters, a controller class or a name, got {type(law).__name__}")
    n = int(n)
    names = {f.name for f in dataclasses.fields(law)}
    for key, v in gains.items():
        if key not in names:
            raise ParameterError(law.LABEL, key, f"be one of the parameters {', '.join(sorted(names))}", v)
        if _is_sequence(v) and len(v) != n:
            raise ParameterError(law.LABEL, key, f"be one number or {n} numbers (one per channel)", v)
    # the same parameters on every channel: one law (frozen), validated once and shared by the channels
    shared = not any(_is_sequence(v) for v in gains.values())
    out = []
    for i in range(1 if shared else n):
        changes = {k: (v[i] if _is_sequence(v) else v) for k, v in gains.items()}
        try:
            out.append(dataclasses.replace(law, **changes) if changes else law)
        except ParameterError as err:
            raise ParameterError(f"{err.owner} (channel {i + 1})", err.parameter, err.problem, err.value) from None
    return tuple(out) * n if shared else tuple(out)


def channel_laws(plant: Any, controller: Any) -> tuple[ControllerParams, ...]:
    """The ``n`` per-channel laws of ``controller`` (a law or a name: every channel; or ``n`` laws of one
    class) on a plant with ``n`` axes; refuses a plant that is not fully actuated (``m != n``). An underactuated
    law (:mod:`hosmc.controllers.underactuated`, given as a law or a name) is one law for the whole plant: the
    result is ``(law,)``, after its :meth:`~hosmc.controllers.underactuated.UnderactuatedLaw.check_plant`."""
    n, m = int(plant.n), int(plant.m)
    if isinstance(controller, str):
        controller = default_law(get_controller(controller))
    if _is_sequence(controller) and len(controller) == 1 and is_underactuated(controller[0]):
        controller = controller[0]  # the laws of a setup: the one law of the whole plant
    if is_underactuated(controller) and isinstance(controller, ControllerParams):
        controller.check_plant(plant)  # one law on the whole state (hosmc.underactuated_loop)
        return (controller,)
    if m != n:
        raise InputError(
            f"plant '{plant.name}' has {n} axes and {m} inputs: the per-channel laws need a fully actuated plant "
            "(as many inputs as axes)"
        )
    if isinstance(controller, ControllerParams | str):
        return per_channel(controller, n)
    if _is_sequence(controller) and len(controller) == n and all(isinstance(c, ControllerParams) for c in controller):
        laws = tuple(controller)
        if len({type(c) for c in laws}) != 1:
            raise ParameterError("simulation", "controller", "be laws of one class (one per channel)", controller)
        return laws
    raise ParameterError(
        "simulation", "controller", f"be a law, a name or {n} laws of one class (one per channel)", controller
    )


def _is_sequence(v: Any) -> bool:
    return isinstance(v, Sequence | np.ndarray) and not isinstance(v, str | bytes)


def _channels(what: str, value: Any, count: int, kind: type, default: Any) -> tuple[Any, ...]:
    """``value`` as ``count`` objects of ``kind``: None (the default on every channel), one object (every
    channel) or a sequence of ``count``."""
    if value is None:
        return (default,) * count
    if isinstance(value, kind):
        return (value,) * count
    if _is_sequence(value) and len(value) == count and all(isinstance(v, kind) for v in value):
        return tuple(value)
    raise ParameterError(
        "simulation", what, f"be one {kind.__name__} or a sequence of {count} (one per channel)", value
    )


# -- the setup -----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class VectorSetup:
    """A validated run of a plant with several axes (from :func:`prepare_vector`)."""

    plant: Any
    laws: tuple[ControllerParams, ...]
    x0: tuple[tuple[float, ...], tuple[float, ...]]
    T: float
    Ts: float
    n_sub: int
    n_steps: int
    t0: float
    references: tuple[Signal, ...]
    rho: tuple[Signal, ...]
    d_u: tuple[Signal, ...]
    actuators: tuple[Actuator, ...]
    sensors: tuple[Sensor, ...]
    seed: int
    blowup: float
    estimators: tuple[Estimator, ...]

    @property
    def controller(self) -> ControllerParams:
        """The law of the first channel (every channel runs the same class)."""
        return self.laws[0]

    def describe(self) -> dict[str, Any]:
        """Plain-data description of every input of the run (:meth:`hosmc.results.SimResult.meta`)."""
        return {
            "plant": self.plant.describe(), "controller": [c.describe() for c in self.laws],
            "x0": [list(self.x0[0]), list(self.x0[1])], "T": self.T, "Ts": self.Ts, "n_sub": self.n_sub,
            "t0": self.t0, "reference": [r.describe() for r in self.references],
            "rho": [r.describe() for r in self.rho], "d_u": [r.describe() for r in self.d_u],
            "actuator": [dict(vars(a)) for a in self.actuators], "sensor": [dict(vars(s)) for s in self.sensors],
            "estimator": [dict(vars(e)) for e in self.estimators], "seed": self.seed, "blowup": self.blowup,
        }  # fmt: skip


def prepare_vector(
    plant: Any, controller: Any, *, x0: Any, T: float, Ts: float, n_sub: int = 1, t0: float = 0.0,
    reference: Any = None, rho: Any = None, d_u: Any = None, actuator: Any = None, sensor: Any = None,
    seed: int = 0, blowup: float = 1e8, estimator: Any = None,
) -> VectorSetup:  # fmt: skip
    """Validate a run of a plant with n axes; the keywords are those of :func:`hosmc.simulate`, each
    per-channel one given once (every channel) or as a sequence (n for ``reference``, ``rho``, ``sensor``,
    ``estimator`` and the laws, m for ``d_u`` and ``actuator``)."""
    n, m = int(plant.n), int(plant.m)
    laws = channel_laws(plant, controller)
    check_channels = getattr(type(laws[0]), "check_channels", None)
    if check_channels is not None:  # a multivariable law: its joint gains are one number for every channel
        check_channels(laws)
    n_steps = n_samples(T, Ts)
    if isinstance(n_sub, bool) or not isinstance(n_sub, numbers.Integral) or not 1 <= n_sub <= MAX_SUBSTEPS:
        raise ParameterError("simulation", "n_sub", f"be an integer in [1, {MAX_SUBSTEPS}]", n_sub)
    try:
        q0 = np.asarray(x0, dtype=np.float64)
    except (TypeError, ValueError):
        q0 = None
    if q0 is None or q0.shape != (2, n) or not np.isfinite(q0).all():
        raise ParameterError("simulation", "x0", f"be (q, q_dot): two sequences of {n} finite numbers", x0)
    t0 = check_number("simulation", "t0", t0)
    refs = _channels("reference", reference, n, Signal, ZERO_REFERENCE)
    rhos = _channels("rho", rho, n, Signal, NO_SIGNAL)
    dus = _channels("d_u", d_u, m, Signal, NO_SIGNAL)
    for i, sig in enumerate(refs):
        if not sig.is_smooth:
            raise ParameterError("simulation", f"reference[{i}]", NO_PULSES, sig.pulses)
    for name, sigs in (("rho", rhos), ("d_u", dus)):
        for i, sig in enumerate(sigs):
            if sig.pieces:
                why = "have no pieces (steps, ramps, tables are references)"
                raise ParameterError("simulation", f"{name}[{i}]", why, sig.pieces)
    acts = _channels("actuator", actuator, m, Actuator, IDEAL_ACTUATOR)
    senss = _channels("sensor", sensor, n, Sensor, IDEAL_SENSOR)
    ests = _channels("estimator", estimator, n, Estimator, NO_ESTIMATOR)
    for law, sen, est in zip(laws * n if len(laws) == 1 else laws, senss, ests, strict=True):
        check_measurement(law, sen, est)
    x0t = (tuple(float(v) for v in q0[0]), tuple(float(v) for v in q0[1]))
    # the first time: the plant's functions checked and compiled (the kernels of its disk-cached specialised
    # loops, whose valid-region test is cached too; else the kernels compiled in this process)
    fns = specialize_cache.vector_plant_module(plant)
    q0 = np.ascontiguousarray(q0)
    inside = fns.valid_at(t0, q0[0], q0[1], plant.p_true) > 0.5 if fns is not None else plant.is_valid(t0, q0[0], q0[1])
    if not inside:
        raise InputError(f"simulation parameter 'x0' = {x0t} is outside the valid region of plant '{plant.name}'")
    rng.seed_state(seed)
    blowup = check_number("simulation", "blowup", blowup, lo=0.0, lo_open=True, finite=False)
    return VectorSetup(
        plant, laws, x0t, float(T), float(Ts), int(n_sub), n_steps, float(t0), refs, rhos, dus, acts, senss,
        int(seed), float(blowup), ests,
    )  # fmt: skip


def _rows(packs: Sequence[np.ndarray]) -> np.ndarray:
    """Packed arrays as the rows of one table, zero-padded at their ends (which reads the same)."""
    width = max(len(p) for p in packs)
    out = np.zeros((len(packs), width))
    for i, p in enumerate(packs):
        out[i, : len(p)] = p
    return out


def vector_inputs(setup: VectorSetup) -> VectorInputs:
    """The kernel's :class:`VectorInputs` of a prepared run (the one place that packs them)."""
    plant = setup.plant
    return VectorInputs(
        p_true=with_error_counters(plant.p_true),
        p_nom=with_error_counters(plant.p_nominal),
        cp=_rows([with_controller_counter(c.pack()) for c in setup.laws]),
        cstate=_rows([c.initial_state().astype(np.float64) for c in setup.laws])
        if setup.laws[0].STATE_NAMES else np.zeros((len(setup.laws), 1)),
        x0=np.array(setup.x0, dtype=np.float64),
        t0=setup.t0,
        Ts=setup.Ts,
        n_steps=setup.n_steps,
        n_sub=setup.n_sub,
        blowup=setup.blowup,
        ref=_rows([r.pack() for r in setup.references]),
        rho=_rows([r.pack() for r in setup.rho]),
        du=_rows([r.pack() for r in setup.d_u]),
        act=_rows([a.pack() for a in setup.actuators]),
        sens=_rows([s.pack() for s in setup.sensors]),
        rng=rng.seed_state(setup.seed),
        est=_rows([e.pack() for e in setup.estimators]),
        est_state=np.zeros((plant.n, ESTIMATOR_STATE)),
        act_mem=np.array([actuator_memory(0.0) for _ in setup.actuators]),
        work=np.zeros(max(int(plant.n_work), 1)),
    )


def new_vector_traces(samples: int, n: int, m: int, n_info: int) -> VectorTraces:
    """Trace buffers (``np.empty``: the loop writes every entry it reports)."""
    return VectorTraces(
        sig_n=np.empty((N_SIG_N, samples, n)), sig_m=np.empty((N_SIG_M, samples, m)),
        ref=np.empty((samples, n, 3)), info=np.empty((samples, n, n_info)), final=np.full((2, n), np.nan),
    )  # fmt: skip


# -- compiling and running -------------------------------------------------------------------------------
def loop_with_stage(stage: Any, name: str) -> Any:
    """:func:`_vector_loop` (plain Python) with ``stage`` as its control stage: the loop of the laws that are not
    per channel (:mod:`hosmc.joint_loop`, :mod:`hosmc.underactuated_loop`), whose stage takes the arguments of
    :func:`control_channels`. The body is rebound, not copied, so sensing, references, actuators, integration
    and the stopping rules stay this loop's, operation for operation."""
    fn = types.FunctionType(_vector_loop.__code__, {**globals(), "control_channels": stage}, name)
    fn.__qualname__ = name  # numba's disk cache is keyed by name and line: its own entry
    fn.__doc__ = _vector_loop.__doc__
    return fn


def _constant_sizes(n: int, m: int, n_info: int) -> Any:
    def run_sizes(inp, tr):  # noqa: ANN001, ANN202, ARG001 - numba types; the sizes are frozen constants
        return n, m, n_info

    return _jit.njit(run_sizes, cache=False, inline="always")


def sized_loop(loop: Any, n: int, m: int, n_info: int) -> Any:
    """The specialised ``loop`` (:data:`vector_loop_specialized` or one of :func:`loop_with_stage`'s, compiled with
    ``inline="always"``) with a run's sizes as compile-time constants: ``n`` axes, ``m`` inputs, ``n_info`` law
    signals per channel (:func:`run_sizes` rebound). The generated module of a plant and a law
    (:func:`hosmc.specialize_cache.vector_loop_module`) knows them, so the loops over the channels have constant
    trip counts (unrolled) and the loop's arrays constant shapes. The body is the same code object (one source);
    the arithmetic and its order are unchanged, so are the bits. The loop must only be run on inputs of these
    sizes (not checked in the compiled code)."""
    py = getattr(loop, "py_func", loop)
    fn = types.FunctionType(py.__code__, {**py.__globals__, "run_sizes": _constant_sizes(int(n), int(m), int(n_info))},
                            py.__name__)  # fmt: skip
    fn.__qualname__ = f"{py.__qualname__}_{n}x{m}x{n_info}"
    fn.__doc__ = py.__doc__
    if not _jit.JIT_ENABLED:
        return fn
    return _jit.njit(fn, cache=False, inline="always")


#: Signatures of the plant's functions as first-class functions of the cached loop:
#: ``dynamics(t, q, q_dot, p, F, G, W) -> 0.0`` (fills F and G) and ``valid(t, q, q_dot, p) -> 1.0 / 0.0``.
DYNAMICS_SIG = _jit.types.float64(
    _jit.types.float64, _jit.types.float64[::1], _jit.types.float64[::1], _jit.types.float64[::1],
    _jit.types.float64[::1], _jit.types.float64[:, ::1], _jit.types.float64[::1],
)  # fmt: skip
VALID_SIG = _jit.types.float64(
    _jit.types.float64, _jit.types.float64[::1], _jit.types.float64[::1], _jit.types.float64[::1]
)

#: The vector loop compiled once for every plant and law (first-class function arguments), cached on disk.
vector_loop = _jit.njit(_vector_loop)
#: The same loop specialised per plant and law (callees inlined): inlined (numba IR) into the entry points of
#: the generated modules of :mod:`hosmc.specialize_cache`, which pass the functions as globals and are cached on
#: disk (a function passed as a value would be a dynamic global, which numba cannot cache); the adapters'
#: steppers compile it in their process.
vector_loop_specialized = _jit.njit(_vector_loop, cache=False, inline="always")
_FIRST_CLASS: dict[int, tuple[Any, Any]] = {}
#: Loops of laws that are not per channel, by kind: ``"multivariable"`` (laws on the whole sliding vector) is
#: filled by :mod:`hosmc.joint_loop`, ``"underactuated"`` (one law on the whole state, ``m <= n``) by
#: :mod:`hosmc.underactuated_loop`; both build their loops from this module's body (they import this module).
LAW_LOOPS: dict[str, Any] = {}


def _first_class(kern: Any) -> tuple[Any, Any]:
    """The plant's dynamics and valid as first-class functions of the cached loop (once per kernels)."""
    hit = _FIRST_CLASS.get(id(kern))
    if hit is None:
        dynamics, valid = kern.dynamics, kern.valid

        def dyn_fc(t, q, qd, p, F, G, W):  # noqa: ANN001, ANN202 - numba types
            dynamics(t, q, qd, p, F, G, W)
            return 0.0

        def valid_fc(t, q, qd, p):  # noqa: ANN001, ANN202
            return valid(t, q, qd, p)

        hit = (_jit.cfunc(DYNAMICS_SIG, dyn_fc, cache=False), _jit.cfunc(VALID_SIG, valid_fc, cache=False))
        _FIRST_CLASS[id(kern)] = hit
        hit[0].__hosmc_kernels__ = kern  # keeps the kernels alive as long as the entry
    return hit


def law_kind(cls: type) -> str:
    """The kind of a law class on a plant with several axes, which picks its loop: ``"multivariable"`` (a law on
    the whole sliding vector, :mod:`hosmc.joint_loop`), ``"underactuated"`` (one law on the whole state,
    :mod:`hosmc.underactuated_loop`) or ``"channels"`` (a scalar law per channel, this module's loop)."""
    if getattr(cls, "MULTIVARIABLE", False):
        return "multivariable"
    if is_underactuated(cls):
        return "underactuated"
    return "channels"


def specialized(setup: VectorSetup) -> Any:
    """The disk-cached module of the loop specialised to the setup's plant and law
    (:func:`hosmc.specialize_cache.vector_loop_module`), or None where there is none: the first-class loop runs."""
    cls = type(setup.laws[0])
    return specialize_cache.vector_loop_module(setup.plant, cls, law_kind(cls))


def _loop_for(setup: VectorSetup, specialize: bool) -> tuple[Any, Any, Any, Any]:
    """``(loop, dynamics, valid, step)``: the cached loop with first-class functions, or the loop
    specialised to the plant's kernels and the law, compiled in this process (the adapters' steppers; a run
    takes its disk-cached form, :func:`specialized`)."""
    kern = setup.plant.kernels
    cls = type(setup.laws[0])
    kind = law_kind(cls)
    if kind != "channels":  # a law on the whole sliding vector or on the whole state: the loop of its stage
        return LAW_LOOPS[kind](setup, specialize)
    if not _jit.JIT_ENABLED:
        return _vector_loop, kern.dynamics, kern.valid, py_safe(kernel_of(cls))
    if specialize:
        return vector_loop_specialized, kern.dynamics, kern.valid, njit_step_of(cls)
    return (vector_loop, *_first_class(kern), kernel_of(cls))


def run_vector(setup: VectorSetup, specialize: bool = DEFAULT_SPECIALIZE) -> SimResult:
    """Simulate a prepared run of a plant with several axes.

    ``specialize`` (default :data:`hosmc.simulator.DEFAULT_SPECIALIZE`): the disk-cached specialised loop
    where there is one (:func:`specialized`), else the first-class loop; the same bits. A law or a plant
    function that raises inside the specialised loop (its exception leaves the compiled code) is run again
    with the first-class loop, whose results are identical and which stops the run as ``user_error``.
    """
    spec = specialized(setup) if specialize else None
    if spec is None:
        loop, dyn, valid, ctrl = _loop_for(setup, False)
    inp = vector_inputs(setup)
    plant = setup.plant
    cls = type(setup.laws[0])
    tr = new_vector_traces(setup.n_steps + 1, plant.n, plant.m, len(cls.INFO_NAMES))
    with _jit.capture_cfunc_errors() as raised:
        wall0 = time.perf_counter()
        if spec is None:
            reason, n_rec, t_end = loop(dyn, valid, ctrl, inp, tr)
        else:
            try:
                reason, n_rec, t_end = spec.run(inp, tr)
            except Exception:
                return run_vector(setup, specialize=False)
        wall = time.perf_counter() - wall0
    texts = raised.here + (getattr(ctrl, "errors", []) if spec is None else [])
    return vector_result(setup, tr, reason, n_rec, t_end, inp.cstate, wall, texts[0] if texts else None)


def vector_result(
    setup: VectorSetup, tr: VectorTraces, reason: int, n_rec: int, t_end: float, cstate: np.ndarray,
    wall_time_s: float = math.nan, error: str | None = None,
) -> SimResult:  # fmt: skip
    """The :class:`SimResult` of a vector run: 2-D signals (samples x channels), each channel also by its
    plant label (``res["q"][:, 1]`` is ``res["q2"]`` for the arm's labels)."""
    plant = setup.plant
    cls = type(setup.laws[0])
    k = int(n_rec)
    t = setup.t0 + np.arange(k) * setup.Ts
    sn, sm, ref = tr.sig_n[:, :k], tr.sig_m[:, :k], tr.ref[:k]
    sig: dict[str, np.ndarray] = {}
    for r, name in enumerate(SIG_N_ROWS):
        sig[name] = sn[r]
    sig["q_d"], sig["q_d_dot"], sig["q_d_ddot"] = ref[:, :, 0], ref[:, :, 1], ref[:, :, 2]
    sig["e"] = sn[_Q] - ref[:, :, 0]
    sig["e_dot"] = sn[_QD] - ref[:, :, 1]
    sig["e_norm"] = row_norm(sig["e"])
    for r, name in enumerate(SIG_M_ROWS):
        sig[name] = sm[r]
    one_law = is_underactuated(cls)  # one law on the whole state: one row of signals and of state
    for j, name in enumerate(cls.INFO_NAMES):
        sig[f"ctrl.{name}"] = tr.info[:k, 0, j] if one_law else tr.info[:k, :, j]
    code = Reason(int(reason))
    status = code.status
    final = (tuple(map(float, tr.final[0])), tuple(map(float, tr.final[1])))
    labels = tuple(plant.labels)
    names = cls.STATE_NAMES
    if one_law:
        state = {name: float(cstate[0, j]) for j, name in enumerate(names)}
    else:
        state = {f"{name}.{labels[i]}": float(cstate[i, j]) for i in range(plant.n) for j, name in enumerate(names)}
    slot = {Reason.F_RAISED: 0, Reason.G_RAISED: 1, Reason.VALID_RAISED: 2}.get(code)
    fail = code.describe(plant.name, error, cls.NAME, None if slot is None else plant.slot_names[slot])
    return SimResult(
        t=t, signals=sig, status=status, t_fail=None if status is Status.OK else float(t_end),
        state_fail=None if status is Status.OK else final, final_state=final, controller_state=state, setup=setup,
        wall_time_s=wall_time_s, fail_reason=fail, reason=code, channels=channel_aliases(plant),
    )  # fmt: skip


def row_norm(e: np.ndarray) -> np.ndarray:
    """The Euclidean norm of each row of ``e`` (samples x channels), ``sqrt(sum_j e_j^2)``.

    The bits of ``np.sqrt(np.sum(e ** 2, axis=1))``, which sums each row from left to right when it has fewer
    than 8 entries (its pairwise sum takes blocks of 8): so with fewer than 8 channels the squares are summed
    column after column, whole columns at a time. ``np.sum`` over rows of 2 entries runs its reduction loop
    once per sample, about 8 times the cost of the two column operations on the arm's 10,001 samples.
    """
    if e.shape[1] >= 8:
        return np.sqrt(np.sum(e**2, axis=1))
    acc = e[:, 0] ** 2
    for j in range(1, e.shape[1]):
        acc += e[:, j] ** 2
    return np.sqrt(acc, out=acc)


def channel_aliases(plant: Any) -> dict[str, tuple[str, int]]:
    """Names of single channels: ``label -> (signal, column)`` from the plant's labels (``"q2"`` is column 1
    of ``"q"``, ``"q2_dot"`` of ``"q_dot"``, ``"q2_d"`` of ``"q_d"``, ``"e_q2"`` of ``"e"``; an input label
    ``"tau1"`` column 0 of ``"u"``, ``"tau1_applied"`` of ``"u_applied"``)."""
    out: dict[str, tuple[str, int]] = {}
    for i, lab in enumerate(plant.labels):
        out |= {lab: ("q", i), f"{lab}_dot": ("q_dot", i), f"{lab}_d": ("q_d", i), f"e_{lab}": ("e", i)}
    for j, lab in enumerate(plant.input_labels):
        out |= {lab: ("u", j), f"{lab}_applied": ("u_applied", j)}
    return out
