"""The sampled-data closed loop: controller at period ``Ts``, zero-order hold, plant by fixed-step RK4.

At ``t_k = t0 + k Ts`` (computed, never accumulated) the loop

1. measures the plant (sensor noise, quantisation and delay, :class:`hosmc.realism.Sensor`);
2. evaluates the reference ``x_d, x_d', x_d''`` analytically and the nominal model ``F_n, G_n`` at the
   measured state;
3. calls the controller's step kernel, which returns ``u(t_k)`` and advances its own state to ``t_{k+1}``;
   the kernel also receives ``u_prev``, the limiter's output of the previous sample (below), so that a
   saturation-aware controller knows what its last command became;
4. passes ``u`` through the actuator chain of :mod:`hosmc.realism` (clip to ``[u_min, u_max]``, rate
   limit, lag, loss of effectiveness, bias, stuck); the output of clip and rate limit, recorded as
   ``u_limited``, is the next sample's ``u_prev``;
5. integrates ``x'' = F + G (u_a + d_u) + rho`` with the true parameters over ``[t_k, t_{k+1}]`` by
   ``n_sub`` RK4 sub-steps, ``u_a`` held. Smooth disturbances are evaluated at the RK4 stages; pulses
   are integrated exactly over each sub-step, so their impulse does not depend on ``Ts``.

How a run ends is one :class:`hosmc.results.Reason` code returned by the kernel:

* a non-finite control stops the run as ``diverged`` at that sample;
* after every sub-step, a state that is non-finite or beyond ``blowup`` is ``diverged``; outside the
  plant's valid region is ``left_valid_region``;
* a plant function (``F``, ``G`` or ``valid``) that raised is ``user_error``, naming the function; the run
  stops at the start of the sub-step (or at the sample) where it raised, with the state there. A function
  that raises while its arguments are already non-finite is divergence, not a user error (``math.cos(inf)``
  raises in plain Python and gives NaN compiled);
* a controller step that raised is ``user_error`` too, naming the controller, at the sample where it raised
  (its error counter is the slot after the packed parameters, :func:`hosmc.controllers.base.counted_step`).

The loop kernel is one function compiled two ways: specialised to a plant and a controller (their functions
inlined; the default, cached on disk per plant and controller by :mod:`hosmc.specialize_cache`), and with the
plant functions and the controller step as numba first-class functions, compiled once (and cached on disk)
for every plant and controller (``specialize=False``, and where a specialisation cannot be cached). Its inputs
are one
:class:`LoopInputs` and its outputs one :class:`LoopTraces`, both built here (:func:`loop_inputs`,
:func:`new_traces`) and turned into a :class:`~hosmc.results.SimResult` in one place
(:func:`result_of`) for single runs, batches and the adapters alike.
"""

from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from . import _jit, rng, specialize_cache
from ._jit import njit
from .controllers import ControllerParams, get_controller, kernel_of, njit_step_of
from .controllers.base import check_initial_state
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
from .loop_table import INPUTS, LoopInputs, with_controller_counter, with_error_counters
from .plant import N_ERROR_SLOTS, Plant
from .realism import Actuator, Estimator, Sensor, actuator_memory
from .results import Reason, SimResult, Status
from .signals import NO_PULSES, Signal, reference_eval
from .signals import signal_pulse_average_inline as signal_pulse_average
from .signals import signal_pulses_onto_inline as signal_pulses_onto
from .signals import signal_smooth_inline as signal_smooth
from .stages import faults, lag_stages, limit, measure, observe, stuck_at
from .validation import MAX_SUBSTEPS, InputError, ParameterError, check_number

__all__ = [
    "simulate", "LoopSetup", "LoopInputs", "LoopTraces", "prepare", "run_setup", "loop_inputs", "new_traces",
    "result_of", "closed_loop", "closed_loop_specialized", "n_samples", "DEFAULT_SPECIALIZE", "SIGNAL_ROWS",
    "with_controller_counter", "with_error_counters", "specialized",
]  # fmt: skip

#: The default of ``specialize`` everywhere (:data:`hosmc.loop_rules.DEFAULT_SPECIALIZE`, re-exported here).

#: Rows of :attr:`LoopTraces.sig`, in order (the remaining traces are ``ref`` and ``info``).
#: ``u_limited`` is the limiter's output (clip, rate limit: what the controller receives as ``u_prev`` next).
SIGNAL_ROWS = (
    "x", "x_dot", "x_meas", "x_dot_meas", "u", "u_applied", "rho", "d_u", "x_hat", "x_dot_hat", "u_limited",
)  # fmt: skip
_X, _XD, _XM, _XDM, _U, _UA, _RHO, _DU, _XH, _XDH, _UL = range(len(SIGNAL_ROWS))

# Reason codes as plain ints for the compiled kernel (see hosmc.results.Reason)
_OK = int(Reason.OK)
_CONTROL = int(Reason.NON_FINITE_CONTROL)
_STATE = int(Reason.STATE_DIVERGED)
_REGION = int(Reason.LEFT_VALID_REGION)
_USER0 = int(Reason.F_RAISED)  # + 0 F, 1 G, 2 valid: the plant wrappers' error counters, in order
_CTRL_RAISED = int(Reason.CONTROLLER_RAISED)




class LoopTraces(NamedTuple):
    """What the loop writes: ``sig`` (rows :data:`SIGNAL_ROWS` x samples), ``ref`` (samples x 3: ``x_d``
    and two derivatives), ``info`` (samples x controller info signals) and ``final``, the state where the
    run ended (its last state, or where it stopped)."""

    sig: np.ndarray
    ref: np.ndarray
    info: np.ndarray
    final: np.ndarray


def _flag(p_true: np.ndarray, p_nom: np.ndarray) -> int:
    """The user-error reason of the first plant function (F, G, valid) whose error counter is up, or 0."""
    it = p_true.shape[0] - N_ERROR_SLOTS
    inom = p_nom.shape[0] - N_ERROR_SLOTS
    for j in range(N_ERROR_SLOTS):
        if p_true[it + j] != 0.0 or p_nom[inom + j] != 0.0:
            return _USER0 + j
    return 0


_flag = njit(_flag)


def _closed_loop(F, G, valid, ctrl, inp, tr):
    """Run the closed loop of one :class:`LoopInputs` into :class:`LoopTraces`; return ``(reason, n, t_end)``.

    Traces have ``n_steps + 1`` samples (``t_0 .. t_N``); the first ``n`` are filled. ``reason`` is a
    :class:`hosmc.results.Reason` code, ``t_end`` the time where a failed run stopped (NaN for a complete
    run) and ``tr.final`` the state there. ``inp.cstate`` is advanced in place; a completed run leaves it
    as the controller state at ``t_N``. See the module docstring for the order of operations.
    """
    p_true = inp.p_true
    p_nom = inp.p_nom
    cp = inp.cp
    cstate = inp.cstate
    t0 = inp.t0
    Ts = inp.Ts
    n_steps = inp.n_steps
    n_sub = inp.n_sub
    blowup = inp.blowup
    ref = inp.ref
    rho = inp.rho
    du = inp.du
    act = inp.act
    sens = inp.sens
    rng_state = inp.rng
    est = inp.est
    z = inp.est_state  # the estimator's state, advanced in place
    est_kind = est[0]
    T_x = tr.sig[_X]
    T_xd = tr.sig[_XD]
    T_xm = tr.sig[_XM]
    T_xdm = tr.sig[_XDM]
    T_u = tr.sig[_U]
    T_ua = tr.sig[_UA]
    T_rho = tr.sig[_RHO]
    T_du = tr.sig[_DU]
    T_xh = tr.sig[_XH]
    T_xdh = tr.sig[_XDH]
    T_ul = tr.sig[_UL]
    T_ref = tr.ref
    T_info = tr.info
    final = tr.final
    e_true = p_true.shape[0] - N_ERROR_SLOTS  # error counters of F and G (then valid) on each array
    e_nom = p_nom.shape[0] - N_ERROR_SLOTS
    e_ctrl = cp.shape[0] - 1  # the controller step's error counter (hosmc.controllers.base.counted_step)
    h = Ts / n_sub
    x = inp.x0[0]
    xd = inp.x0[1]
    u_max = act[0]
    rate_max = act[1]
    loe = act[2]
    loe_onset = act[3]
    bias = act[4]
    bias_onset = act[5]
    stuck_onset = act[6]
    stuck_value = act[7]
    lag = act[8]
    u_min = act[9]  # -u_max unless given (hosmc.realism.Actuator.lower)
    # a first-order lag over a sub-step of length h with its input held: u_l(ta + s) = c + (u_l(ta) - c) e^(-s/lag)
    e_half = math.exp(-0.5 * h / lag) if lag > 0.0 else 0.0
    e_full = e_half * e_half
    sig_x = sens[0]
    sig_xd = sens[1]
    q_x = sens[2]
    q_xd = sens[3]
    delay = int(sens[4])
    buf_x = np.empty(delay + 1)
    buf_xd = np.empty(delay + 1)
    # The controller writes its info signals into one scratch row that is copied into the trace: a view
    # ``T_info[k]`` per sample would cost a reference-count round trip (two atomics) at every step.
    n_info = T_info.shape[1]
    info = np.full(n_info, np.nan)  # a signal a law never writes is NaN, not uninitialised memory
    am = inp.act_mem  # the actuator's memory (hosmc.realism.ACTUATOR_MEMORY): zeros for a run from rest
    # the limiter's output (clip, rate limit), held over the period as the lag's input; at the next sample
    # the controller receives it as u_prev
    u_c = am[0]
    u_rl = am[1]  # the rate limiter's own output at the previous sample
    u_l = am[2]  # the lag's output (its state)
    ua_prev = am[3]  # the input applied at the previous sample (what a stuck actuator holds)
    stuck_hold = am[4]
    stuck_set = am[5] != 0.0
    for k in range(n_steps + 1):
        t = t0 + k * Ts
        # 1. measurement (hosmc.stages.measure: noise, quantisation, delay)
        mx, mxd = measure(k, x, xd, sig_x, sig_xd, q_x, q_xd, delay, buf_x, buf_xd, 0, rng_state)
        # 1b-2. estimator -> nominal model at what the controller sees (hosmc.stages.observe), the reference
        xh, xdh, Fn, Gn = observe(F, G, p_nom, est, z, k == 0, t, Ts, mx, mxd)
        r0, r1, r2 = reference_eval(ref, t)
        # the smooth disturbances at t_k: recorded (with their pulses) and the first RK4 stage's (t + 0 h is t bit
        # for bit, as t is never -0.0: t0 + 0 Ts is +0.0 for t0 = -0.0)
        rho_a = signal_smooth(rho, t)
        du_a = signal_smooth(du, t)
        # 3. controller
        if k < n_steps:
            u = ctrl(cp, cstate, t, Ts, xh, xdh, r0, r1, r2, Fn, Gn, u_c, info)
        else:
            # the last sample's control is recorded but never applied: step a copy, so that cstate ends
            # as the controller state at t_N (and a run resumed from it continues exactly)
            u = ctrl(cp, cstate.copy(), t, Ts, xh, xdh, r0, r1, r2, Fn, Gn, u_c, info)
        code = _OK
        if p_nom[e_nom] + p_nom[e_nom + 1] != 0.0 or cp[e_ctrl] != 0.0:
            # the nominal model or the controller raised at this sample: its control is undefined
            code = _flag(p_true, p_nom) if cp[e_ctrl] == 0.0 else _CTRL_RAISED
            u = math.nan
            for j in range(n_info):
                info[j] = math.nan
        for j in range(n_info):
            T_info[k, j] = info[j]
        # 4. actuator (hosmc.realism): clip -> rate limit (own memory) -> lag -> loss of effectiveness -> bias
        # -> stuck
        if k == n_steps:
            # its memory at t_N, before the last control (recorded, never applied): a run resumed from it,
            # one period at a time in the adapters, continues exactly
            am[0] = u_c
            am[1] = u_rl
            am[2] = u_l
            am[3] = ua_prev
            am[4] = stuck_hold
            am[5] = 1.0 if stuck_set else 0.0
        u_c, u_rl = limit(u, u_min, u_max, rate_max, Ts, u_rl)
        loe_on = t >= loe_onset
        bias_on = t >= bias_onset
        stuck_hold, stuck_set = stuck_at(t, stuck_onset, stuck_value, ua_prev, stuck_hold, stuck_set)
        ua = faults(u_l if lag > 0.0 else u_c, loe_on, loe, bias_on, bias, stuck_set, stuck_hold)
        ua_prev = ua
        # the applied input at the RK4 stages of a sub-step (start, middle, end): ua itself without a lag
        ua_a = ua
        ua_m = ua
        ua_b = ua
        T_x[k] = x
        T_xd[k] = xd
        T_xm[k] = mx
        T_xdm[k] = mxd
        if est_kind != 0.0:  # without an estimator the controller saw x_meas: result_of reuses those rows
            T_xh[k] = xh
            T_xdh[k] = xdh
        T_ref[k, 0] = r0
        T_ref[k, 1] = r1
        T_ref[k, 2] = r2
        T_u[k] = u
        T_ua[k] = ua
        T_ul[k] = u_c
        T_rho[k] = signal_pulses_onto(rho, t, rho_a)  # signal_point(rho, t)
        T_du[k] = signal_pulses_onto(du, t, du_a)
        if code != _OK or not (math.isfinite(u) and math.isfinite(ua)):
            final[0] = x
            final[1] = xd
            return (_CONTROL if code == _OK else code), k + 1, t
        if k == n_steps:
            break
        # 5. plant over [t_k, t_k+1]
        for i in range(n_sub):
            ta = t + i * h
            tb = t + (i + 1) * h
            if lag > 0.0:
                u_m, u_b = lag_stages(u_c, u_l, e_half, e_full)
                ua_a = faults(u_l, loe_on, loe, bias_on, bias, stuck_set, stuck_hold)
                ua_m = faults(u_m, loe_on, loe, bias_on, bias, stuck_set, stuck_hold)
                ua_b = faults(u_b, loe_on, loe, bias_on, bias, stuck_set, stuck_hold)
                u_l = u_b
            pr = signal_pulse_average(rho, ta, tb)
            pd = signal_pulse_average(du, ta, tb)
            tm = ta + 0.5 * h
            # the smooth disturbances at the middle of the sub-step serve the second and the third stage, those at
            # its end the fourth and the next sub-step's first (the same arguments, so the same bits)
            du_m = signal_smooth(du, tm)
            rho_m = signal_smooth(rho, tm)
            du_b = signal_smooth(du, tb)
            rho_b = signal_smooth(rho, tb)
            # x'' = F + G (u_a + d_u) + rho at each RK4 stage, written out: passing the plant functions on
            # to a second jitted function kept it from being inlined and made every stage a slow generic
            # call (the cached first-class-function loop ran 2.5x slower).
            k1x = xd
            k1v = (
                F(ta, x, xd, p_true)
                + G(ta, x, xd, p_true) * (ua_a + du_a + pd)
                + rho_a
                + pr
            )
            k2x = xd + 0.5 * h * k1v
            k2v = (
                F(tm, x + 0.5 * h * k1x, k2x, p_true)
                + G(tm, x + 0.5 * h * k1x, k2x, p_true) * (ua_m + du_m + pd)
                + rho_m
                + pr
            )
            k3x = xd + 0.5 * h * k2v
            k3v = (
                F(tm, x + 0.5 * h * k2x, k3x, p_true)
                + G(tm, x + 0.5 * h * k2x, k3x, p_true) * (ua_m + du_m + pd)
                + rho_m
                + pr
            )
            k4x = xd + h * k3v
            k4v = (
                F(tb, x + h * k3x, k4x, p_true)
                + G(tb, x + h * k3x, k4x, p_true) * (ua_b + du_b + pd)
                + rho_b
                + pr
            )
            xn = x + (h / 6.0) * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            xdn = xd + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            if p_true[e_true] + p_true[e_true + 1] != 0.0:
                # F or G raised during this sub-step: report where the sub-step started
                final[0] = x
                final[1] = xd
                return _flag(p_true, p_nom), k + 1, ta
            if not (math.isfinite(xn) and math.isfinite(xdn)) or abs(xn) > blowup or abs(xdn) > blowup:
                final[0] = xn
                final[1] = xdn
                return _STATE, k + 1, tb
            x = xn
            xd = xdn
            # the next sub-step starts at this one's end, t + (i + 1) h: the same expression, so the same bits
            rho_a = rho_b
            du_a = du_b
            if valid(tb, x, xd, p_true) < 0.5:
                final[0] = x
                final[1] = xd
                if p_true[e_true + 2] != 0.0:  # valid itself raised
                    return _USER0 + 2, k + 1, tb
                return _REGION, k + 1, tb
    final[0] = x
    final[1] = xd
    return _OK, n_steps + 1, math.nan


#: The loop compiled once for every plant and controller (first-class function arguments), cached on disk.
closed_loop = njit(_closed_loop)
#: The same loop specialised per plant and controller (callees inlined): faster steps. Called by the generated
#: modules of :mod:`hosmc.specialize_cache` with the functions as globals, which cache it on disk.
closed_loop_specialized = njit(_closed_loop, cache=False, inline="always")



@dataclass(frozen=True)
class LoopSetup:
    """A validated run (from :func:`prepare`): what :func:`loop_inputs` packs for the kernel."""

    plant: Plant
    controller: ControllerParams
    x0: tuple[float, float]
    T: float
    Ts: float
    n_sub: int
    n_steps: int
    t0: float
    reference: Signal
    rho: Signal
    d_u: Signal
    actuator: Actuator
    sensor: Sensor
    seed: int
    blowup: float
    estimator: Estimator = Estimator()

    def arrays(self) -> dict[str, Any]:
        """The parameter packs of :data:`hosmc.loop_table.INPUTS` (``param`` rows) by input name: the plant
        parameters without the error-counter slots, the controller's with its error counter. The packs of
        :func:`prepare`'s frozen defaults are made once (:data:`_DEFAULT_PACKS`) and copied."""
        out = {}
        for r in _PARAM_ROWS:
            v = getattr(self, r.source)
            packed = _DEFAULT_PACKS.get((r.name, id(v)))
            out[r.name] = r.pack(v) if packed is None else packed.copy()
        return out


_PARAM_ROWS = tuple(r for r in INPUTS if r.param)
#: The packs of the defaults of :func:`prepare` by (input, object id), by the table's own ``pack``: the defaults are
#: frozen and live as long as this module (so the id stays theirs), and packing them anew was a fifth of the
#: Python time of packing a run's inputs.
_DEFAULTS = {"reference": ZERO_REFERENCE, "rho": NO_SIGNAL, "d_u": NO_SIGNAL, "actuator": IDEAL_ACTUATOR,
             "sensor": IDEAL_SENSOR, "estimator": NO_ESTIMATOR}  # fmt: skip
_DEFAULT_PACKS: dict[tuple[str, int], np.ndarray] = {
    (r.name, id(_DEFAULTS[r.source])): r.pack(_DEFAULTS[r.source]) for r in _PARAM_ROWS if r.source in _DEFAULTS
}


def loop_inputs(
    setup: LoopSetup, *, arrays: dict[str, np.ndarray] | None = None, u_prev0: float = 0.0, **given: Any
) -> LoopInputs:
    """The kernel's :class:`LoopInputs` of a prepared run (the one place that packs them), by the table
    :data:`hosmc.loop_table.INPUTS`.

    ``arrays`` reuses packed parameters (:meth:`LoopSetup.arrays`); a keyword named after an input replaces
    the setup's (the adapters advance a run one sample at a time from a given ``cstate``, ``x0``, ``t0``,
    ``n_steps`` and ``act_mem``), converted to its type (an array of the right type is used as it is, not
    copied); ``act_mem`` defaults to the actuator's memory from rest with the controller seeing ``u_prev0``
    at its first sample.
    """
    unknown = sorted(set(given) - {r.name for r in INPUTS})
    if unknown:
        raise TypeError(f"loop_inputs: no loop input named {', '.join(unknown)}")
    a = setup.arrays() if arrays is None else arrays
    given.setdefault("act_mem", actuator_memory(float(u_prev0)))
    out = {}
    for r in INPUTS:
        if r.name in given:
            v = given[r.name]
            out[r.name] = np.asarray(v, dtype=r.dtype) if r.is_array else r.dtype(v)
        elif r.param:
            out[r.name] = a[r.name] if r.load is None else r.load(a[r.name])
        else:
            out[r.name] = r.pack(getattr(setup, r.source))
    return LoopInputs(**out)


def new_traces(n_samples_: int, n_info: int, fill: float | None = None) -> LoopTraces:
    """Trace buffers for ``n_samples_`` samples (``np.empty``: the loop writes every row it reports)."""
    make = np.empty if fill is None else (lambda shape: np.full(shape, fill))
    return LoopTraces(
        sig=make((len(SIGNAL_ROWS), n_samples_)), ref=make((n_samples_, 3)), info=make((n_samples_, n_info)),
        final=np.full(2, np.nan),
    )  # fmt: skip


def specialized(setup: LoopSetup) -> Any:
    """The disk-cached module of the loop specialised to the setup's plant and controller
    (:func:`hosmc.specialize_cache.loop_module`), or None where there is none: the first-class loop runs."""
    return specialize_cache.loop_module(setup.plant, type(setup.controller))


def loop_functions(setup: LoopSetup, specialize: bool) -> tuple[Any, Any, Any, Any, Any]:
    """The loop and the plant/controller functions to pass it (first-class or inlinable; the inlinable ones
    compile the specialised loop in this process: :func:`specialized` is its disk-cached form)."""
    kern = setup.plant.kernels
    cls = type(setup.controller)
    if specialize:
        loop, plant_fns = closed_loop_specialized, (kern.F_inline, kern.G_inline, kern.valid_inline)
    else:
        loop, plant_fns = closed_loop, (kern.F, kern.G, kern.valid)
    if not _jit.JIT_ENABLED:
        return (loop, *plant_fns, py_safe(kernel_of(cls)))
    return (loop, *plant_fns, njit_step_of(cls) if specialize else kernel_of(cls))


def _derived(sig, ref, t0, Ts, m, xh, xdh):
    """The derived signals of the first ``m`` samples, in one pass into one array: the rows ``t = t0 + k Ts`` (the
    loop's own expression), ``e = x - x_d``, ``e' = x' - x_d'``, ``x_hat - x`` and ``x_hat' - x'`` (``xh``, ``xdh``:
    the rows of :data:`SIGNAL_ROWS` the controller saw). The same operations as NumPy's on the traces, so the same
    bits; five NumPy expressions made five passes over the traces (a strided one over ``ref``) and five arrays."""
    out = np.empty((5, m))
    for k in range(m):
        x = sig[_X, k]
        xd = sig[_XD, k]
        out[0, k] = t0 + k * Ts
        out[1, k] = x - ref[k, 0]
        out[2, k] = xd - ref[k, 1]
        out[3, k] = sig[xh, k] - x
        out[4, k] = sig[xdh, k] - xd
    return out


_derived = njit(_derived)


def result_of(
    setup: LoopSetup, tr: LoopTraces, reason: int, n_rec: int, t_end: float, cstate: np.ndarray,
    wall_time_s: float = math.nan, error: str | None = None,
) -> SimResult:  # fmt: skip
    """The :class:`SimResult` of one run from the kernel's outputs: the one place results are built.

    Single runs (:func:`run_setup`), kept batch traces (:func:`hosmc.batch.run_batch`) and the adapters
    all come through here, so their signals, status, failure time, state and reason agree. ``error`` is
    the text of the exception a plant function raised, when it is known.
    """
    c = setup.controller
    m = int(n_rec)
    sig, ref = tr.sig, tr.ref
    # the loop writes the estimates only when there is an estimator; otherwise they are the measurements
    estimated = setup.estimator.kind != "none"
    xh, xdh = (_XH, _XDH) if estimated else (_XM, _XDM)
    t, e, e_dot, x_hat_error, x_dot_hat_error = _derived(sig, ref, float(setup.t0), float(setup.Ts), m, xh, xdh)
    signals = {
        "x": sig[_X, :m], "x_dot": sig[_XD, :m], "x_d": ref[:m, 0], "x_d_dot": ref[:m, 1],
        "x_d_ddot": ref[:m, 2], "e": e, "e_dot": e_dot,
        "u": sig[_U, :m], "u_applied": sig[_UA, :m], "u_limited": sig[_UL, :m], "rho": sig[_RHO, :m],
        "d_u": sig[_DU, :m],
        "x_meas": sig[_XM, :m], "x_dot_meas": sig[_XDM, :m],
    }  # fmt: skip
    signals["x_hat"] = sig[_XH, :m] if estimated else signals["x_meas"]
    signals["x_dot_hat"] = sig[_XDH, :m] if estimated else signals["x_dot_meas"]
    # what the controller's view is off by (sensor and estimator together)
    signals["x_hat_error"] = x_hat_error
    signals["x_dot_hat_error"] = x_dot_hat_error
    for i, name in enumerate(c.INFO_NAMES):
        signals[f"ctrl.{name}"] = tr.info[:m, i]
    code = Reason(int(reason))
    status = code.status
    final = (float(tr.final[0]), float(tr.final[1]))
    return SimResult(
        t=t,
        signals=signals,
        status=status,
        t_fail=None if status is Status.OK else float(t_end),
        state_fail=None if status is Status.OK else final,
        final_state=final,
        controller_state=dict(zip(c.STATE_NAMES, map(float, cstate[: len(c.STATE_NAMES)]), strict=True)),
        setup=setup,
        wall_time_s=wall_time_s,
        fail_reason=code.describe(setup.plant.name, error or _plain_error(setup, code.function), setup.controller.NAME),
        reason=code,
    )


def _plain_error(setup: LoopSetup, function: str | None) -> str | None:
    # the exception texts of plant functions are recorded in plain-Python mode only (hosmc.plant.PlantKernels)
    return None if function is None or _jit.JIT_ENABLED else setup.plant.kernels.last_error(function)


def run_setup(setup: LoopSetup, specialize: bool = DEFAULT_SPECIALIZE) -> SimResult:
    """Simulate a prepared run and return its traces and status.

    ``specialize`` (default :data:`DEFAULT_SPECIALIZE`): the disk-cached specialised loop where there is one
    (:func:`specialized`), else the first-class loop. A controller step that raises inside the specialised loop
    (where its exception leaves the compiled code, no ``try`` can catch it in the inlined step and one around
    it would cost every step) is run again with the first-class loop, whose results are identical and which
    stops the run as ``user_error``.
    """
    spec = specialized(setup) if specialize else None
    if spec is None:
        loop, F, G, valid, ctrl = loop_functions(setup, False)
        setup.plant.kernels.clear_errors()
    inp = loop_inputs(setup)
    tr = new_traces(setup.n_steps + 1, len(setup.controller.INFO_NAMES))
    with _jit.capture_cfunc_errors() as raised:
        wall0 = time.perf_counter()
        if spec is None:
            reason, n_rec, t_end = loop(F, G, valid, ctrl, inp, tr)
        else:
            try:
                reason, n_rec, t_end = spec.run(inp, tr)
            except Exception:
                return run_setup(setup, specialize=False)
        wall = time.perf_counter() - wall0
    # compiled: numba's swallowed text; plain: the step's
    texts = raised.here + (getattr(ctrl, "errors", []) if spec is None else [])
    return result_of(setup, tr, reason, n_rec, t_end, inp.cstate, wall, texts[0] if texts else None)


def prepare(
    plant: Plant,
    controller: ControllerParams | str,
    *,
    x0: tuple[float, float],
    T: float,
    Ts: float,
    n_sub: int = 1,
    t0: float = 0.0,
    reference: Signal | None = None,
    rho: Signal | None = None,
    d_u: Signal | None = None,
    actuator: Actuator | None = None,
    sensor: Sensor | None = None,
    seed: int = 0,
    blowup: float = 1e8,
    estimator: Estimator | None = None,
) -> LoopSetup:
    """Validate a run's inputs into a :class:`LoopSetup`; every error names the offending parameter.

    The parameters are those of :func:`simulate` (without ``specialize``), documented there.
    """
    if not isinstance(plant, Plant):
        raise TypeError(f"'plant' must be a hosmc Plant, got {type(plant).__name__}")
    if isinstance(controller, str):
        controller = get_controller(controller)()
    if not isinstance(controller, ControllerParams):
        raise TypeError(f"'controller' must be controller parameters or a name, got {type(controller).__name__}")
    for kind in ("MULTIVARIABLE", "UNDERACTUATED"):  # laws over every axis of a plant with several
        if getattr(controller, kind, False):
            raise InputError(f"{controller.LABEL} ('{controller.NAME}') is a law for a plant with several axes; "
                             f"plant '{plant.name}' has one")  # fmt: skip
    check_initial_state(type(controller), controller.initial_state())  # of these parameters (the class's is tried)
    n_steps = n_samples(T, Ts)
    if isinstance(n_sub, bool) or not isinstance(n_sub, numbers.Integral) or not 1 <= n_sub <= MAX_SUBSTEPS:
        raise ParameterError("simulation", "n_sub", f"be an integer in [1, {MAX_SUBSTEPS}]", n_sub)
    n_sub = int(n_sub)
    if (
        isinstance(x0, str | bytes)
        or not hasattr(x0, "__len__")
        or len(x0) != 2
        or not all((type(v) is float or isinstance(v, numbers.Real) and not isinstance(v, bool)) and math.isfinite(v)
                   for v in x0)
    ):
        raise ParameterError("simulation", "x0", "be two finite numbers (x, x_dot)", x0)
    t0 = check_number("simulation", "t0", t0)
    reference = ZERO_REFERENCE if reference is None else reference
    for name, sig in (("reference", reference), ("rho", rho), ("d_u", d_u)):
        if sig is not None and not isinstance(sig, Signal):
            raise TypeError(f"simulation parameter '{name}' must be a hosmc Signal, got {type(sig).__name__}")
    if not reference.is_smooth:
        raise ParameterError("simulation", "reference", NO_PULSES, reference.pulses)
    for name, sig in (("rho", rho), ("d_u", d_u)):
        if sig is not None and sig.pieces:  # the disturbance kernels evaluate offset, sines and pulses only
            raise ParameterError("simulation", name, "have no pieces (steps, ramps, tables are references)", sig.pieces)
    x0 = (float(x0[0]), float(x0[1]))
    # the first time: F, G and valid checked once in plain Python at x0, then compiled (their disk-cached
    # wrappers of the specialised loops, else the first-class kernels)
    fns = specialize_cache.plant_module(plant, (t0, *x0))
    if fns is None:
        plant.compile(t0, *x0)
    if not (fns.valid_at(t0, *x0, plant.p_true) > 0.5 if fns is not None else plant.is_valid(t0, *x0)):
        raise InputError(f"simulation parameter 'x0' = {x0} is outside the valid region of plant '{plant.name}'")
    rng.seed_state(seed)  # validates the seed
    blowup = check_number("simulation", "blowup", blowup, lo=0.0, lo_open=True, finite=False)
    if estimator is not None and not isinstance(estimator, Estimator):
        raise TypeError(f"simulation parameter 'estimator' must be a hosmc Estimator, got {type(estimator).__name__}")
    sensor = IDEAL_SENSOR if sensor is None else sensor
    estimator = NO_ESTIMATOR if estimator is None else estimator
    check_measurement(controller, sensor, estimator)
    return LoopSetup(
        plant, controller, x0, float(T), float(Ts), n_sub, n_steps, float(t0), reference,
        NO_SIGNAL if rho is None else rho, NO_SIGNAL if d_u is None else d_u,
        IDEAL_ACTUATOR if actuator is None else actuator, sensor, int(seed), float(blowup), estimator,
    )  # fmt: skip


def simulate(
    plant: Plant,
    controller: ControllerParams | str,
    *,
    x0: tuple[float, float],
    T: float,
    Ts: float,
    n_sub: int = 1,
    t0: float = 0.0,
    reference: Signal | None = None,
    rho: Signal | None = None,
    d_u: Signal | None = None,
    actuator: Actuator | None = None,
    sensor: Sensor | None = None,
    seed: int = 0,
    blowup: float = 1e8,
    estimator: Estimator | None = None,
    specialize: bool | None = None,
) -> SimResult:
    """Simulate one closed-loop run.

    Parameters
    ----------
    plant : Plant
        The plant (true parameters simulated, nominal ones given to the controller).
    controller : ControllerParams or str
        Controller parameters (e.g. ``APIDTOSMC()``) or a registered name (its defaults).
    x0 : (float, float)
        Initial ``(x, x')``; for a plant with n axes (:mod:`hosmc.vector_plant`), ``(q, q')`` as two sequences
        of n numbers. A plant with several axes runs the loop of :mod:`hosmc.vector_loop`: ``controller`` is
        then one law for every channel, or n laws of one class (:func:`hosmc.vector_loop.per_channel`), and
        ``reference``, ``rho``, ``sensor``, ``estimator`` (one per axis), ``d_u`` and ``actuator`` (one per
        input) are each one object for every channel or a sequence of them.
    T, Ts : float
        Horizon and control period [s]; ``T`` must be a whole multiple of ``Ts``.
    n_sub : int, optional
        RK4 sub-steps per control period (default 1).
    t0 : float, optional
        Start time [s] (default 0).
    reference : Signal, optional
        Smooth reference ``x_d(t)`` (default 0).
    rho, d_u : Signal, optional
        Acceleration-channel and input-channel disturbances (default none).
    actuator, sensor : Actuator, Sensor, optional
        Actuator limits/faults and sensor imperfections (default ideal).
    estimator : Estimator, optional
        What turns the measured ``x`` into the controller's ``x_hat, x_hat'`` (default none: the measured
        state; ``Estimator("levant", order, L)`` for output feedback).
    seed : int, optional
        Seed of the sensor-noise stream.
    blowup : float, optional
        ``|x|`` or ``|x'|`` above this counts as divergence (default 1e8).
    specialize : bool, optional
        The loop. True (the default, :data:`DEFAULT_SPECIALIZE`): the loop specialised
        to this plant and controller, their functions inlined; compiled at the first run of a plant and
        controller with this version of hosmc, cached on disk and loaded by every later process
        (:mod:`hosmc.specialize_cache`; a change of the plant's code compiles it again). Where the plant's
        functions or the controller cannot be imported again by another process (a lambda, a function of an
        interactive session or inside another function), the first-class loop runs instead. False: the
        first-class loop, compiled once for all plants and controllers and cached on disk, with dearer steps.
        The same default for a plant with several axes (every kind of law). Results are identical.

    Returns
    -------
    SimResult
        Time-major traces and the run's :class:`~hosmc.results.Status` (``ok``, ``diverged``,
        ``left_valid_region`` or ``user_error``) with the time, state and reason where a run stopped.
    """
    if not isinstance(plant, Plant) and hasattr(plant, "n_work"):  # a plant with several axes
        from .vector_loop import prepare_vector, run_vector

        return run_vector(prepare_vector(
            plant, controller, x0=x0, T=T, Ts=Ts, n_sub=n_sub, t0=t0, reference=reference, rho=rho, d_u=d_u,
            actuator=actuator, sensor=sensor, seed=seed, blowup=blowup, estimator=estimator,
        ), specialize=DEFAULT_SPECIALIZE if specialize is None else bool(specialize))  # fmt: skip
    setup = prepare(
        plant, controller, x0=x0, T=T, Ts=Ts, n_sub=n_sub, t0=t0, reference=reference, rho=rho, d_u=d_u,
        actuator=actuator, sensor=sensor, seed=seed, blowup=blowup, estimator=estimator,
    )  # fmt: skip
    return run_setup(setup, specialize=DEFAULT_SPECIALIZE if specialize is None else specialize)
