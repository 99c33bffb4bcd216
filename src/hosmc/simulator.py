"""The sampled-data closed loop: controller at period ``Ts``, zero-order hold, plant by fixed-step RK4.

At ``t_k = t0 + k Ts`` (computed, never accumulated) the loop

1. measures the plant (sensor noise, quantisation and delay, :class:`hosmc.realism.Sensor`);
2. evaluates the reference ``x_d, x_d', x_d''`` analytically and the nominal model ``F_n, G_n`` at the
   measured state;
3. calls the controller's step kernel, which returns ``u(t_k)`` and advances its own state to ``t_{k+1}``;
4. passes ``u`` through the actuator (saturation, rate limit, faults, :class:`hosmc.realism.Actuator`);
5. integrates ``x'' = F + G (u_a + d_u) + rho`` with the true parameters over ``[t_k, t_{k+1}]`` by
   ``n_sub`` RK4 sub-steps, ``u_a`` held. Smooth disturbances are evaluated at the RK4 stages; pulses
   are integrated exactly over each sub-step, so their impulse does not depend on ``Ts``.

After every sub-step the state is checked: non-finite or beyond ``blowup`` is ``diverged``; outside the
plant's valid region is ``left_valid_region``. The run then stops and reports the time and the state.
A non-finite control stops the run as ``diverged`` at that sample.

The loop kernel takes the plant functions and the controller step as numba first-class functions, so it is
compiled once (and cached on disk) for every plant and controller.
"""

from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import rng
from ._jit import njit
from .controllers import ControllerParams, get_controller, kernel_of, njit_step_of
from .plant import Plant
from .realism import Actuator, Sensor
from .results import STATUS_NAMES, SimResult
from .signals import Signal, constant, reference_eval, signal_point, signal_pulse_average, signal_smooth

__all__ = ["simulate", "LoopSetup", "prepare", "run_setup", "closed_loop", "closed_loop_specialized", "n_samples"]

OK = 0
DIVERGED = 1
LEFT_VALID_REGION = 2


def _closed_loop(
    F, G, valid, ctrl,
    p_true, p_nom, cp, cstate, x0, xd0, t0, Ts, n_steps, n_sub, blowup,
    ref, rho, du, act, sens, rng_state,
    T_x, T_xd, T_xm, T_xdm, T_ref, T_u, T_ua, T_rho, T_du, T_info,
):  # fmt: skip
    """Run the closed loop in place; return ``(status, n_recorded, t_fail, x_fail, x_dot_fail)``.

    Traces ``T_*`` have ``n_steps + 1`` rows (samples ``t_0 .. t_N``); the first ``n_recorded`` are
    filled. ``cstate`` is advanced in place; a completed run leaves it as the controller state at ``t_N``.
    See the module docstring for the order of operations.
    """
    h = Ts / n_sub
    x = x0
    xd = xd0
    u_max = act[0]
    rate_max = act[1]
    loe = act[2]
    loe_onset = act[3]
    bias = act[4]
    bias_onset = act[5]
    stuck_onset = act[6]
    stuck_value = act[7]
    sig_x = sens[0]
    sig_xd = sens[1]
    q_x = sens[2]
    q_xd = sens[3]
    delay = int(sens[4])
    noisy = sig_x > 0.0 or sig_xd > 0.0
    nb = delay + 1
    buf_x = np.empty(nb)
    buf_xd = np.empty(nb)
    # The controller writes its info signals into one scratch row that is copied into the trace: a view
    # ``T_info[k]`` per sample would cost a reference-count round trip (two atomics) at every step.
    n_info = T_info.shape[1]
    info = np.empty(n_info)
    u_prev = 0.0
    stuck_hold = 0.0
    stuck_set = False
    for k in range(n_steps + 1):
        t = t0 + k * Ts
        # 1. measurement
        mx = x
        mxd = xd
        if noisy:
            mx = mx + sig_x * rng.normal(rng_state)
            mxd = mxd + sig_xd * rng.normal(rng_state)
        if q_x > 0.0:
            mx = q_x * math.floor(mx / q_x + 0.5)
        if q_xd > 0.0:
            mxd = q_xd * math.floor(mxd / q_xd + 0.5)
        buf_x[k % nb] = mx
        buf_xd[k % nb] = mxd
        j = (k - delay) % nb if k >= delay else 0
        mx = buf_x[j]
        mxd = buf_xd[j]
        # 2. reference and nominal model
        r0, r1, r2 = reference_eval(ref, t)
        Fn = F(t, mx, mxd, p_nom)
        Gn = G(t, mx, mxd, p_nom)
        # 3. controller
        if k < n_steps:
            u = ctrl(cp, cstate, t, Ts, mx, mxd, r0, r1, r2, Fn, Gn, info)
        else:
            # the last sample's control is recorded but never applied: step a copy, so that cstate ends
            # as the controller state at t_N (and a run resumed from it continues exactly)
            u = ctrl(cp, cstate.copy(), t, Ts, mx, mxd, r0, r1, r2, Fn, Gn, info)
        for j in range(n_info):
            T_info[k, j] = info[j]
        # 4. actuator
        ua = u
        if ua > u_max:
            ua = u_max
        elif ua < -u_max:
            ua = -u_max
        if rate_max < math.inf:
            dmax = rate_max * Ts
            if ua > u_prev + dmax:
                ua = u_prev + dmax
            elif ua < u_prev - dmax:
                ua = u_prev - dmax
        if t >= loe_onset:
            ua = (1.0 - loe) * ua
        if t >= bias_onset:
            ua = ua + bias
        if t >= stuck_onset:
            if not stuck_set:
                stuck_hold = u_prev if math.isnan(stuck_value) else stuck_value
                stuck_set = True
            ua = stuck_hold
        u_prev = ua
        T_x[k] = x
        T_xd[k] = xd
        T_xm[k] = mx
        T_xdm[k] = mxd
        T_ref[k, 0] = r0
        T_ref[k, 1] = r1
        T_ref[k, 2] = r2
        T_u[k] = u
        T_ua[k] = ua
        T_rho[k] = signal_point(rho, t)
        T_du[k] = signal_point(du, t)
        if not (math.isfinite(u) and math.isfinite(ua)):
            return DIVERGED, k + 1, t, x, xd
        if k == n_steps:
            break
        # 5. plant over [t_k, t_k+1]
        for i in range(n_sub):
            ta = t + i * h
            tb = t + (i + 1) * h
            pr = signal_pulse_average(rho, ta, tb)
            pd = signal_pulse_average(du, ta, tb)
            tm = ta + 0.5 * h
            # x'' = F + G (u_a + d_u) + rho at each RK4 stage, written out: passing the plant functions on
            # to a second jitted function kept it from being inlined and made every stage a slow generic
            # call (the cached first-class-function loop ran 2.5x slower).
            k1x = xd
            k1v = (
                F(ta, x, xd, p_true)
                + G(ta, x, xd, p_true) * (ua + signal_smooth(du, ta) + pd)
                + signal_smooth(rho, ta)
                + pr
            )
            k2x = xd + 0.5 * h * k1v
            k2v = (
                F(tm, x + 0.5 * h * k1x, k2x, p_true)
                + G(tm, x + 0.5 * h * k1x, k2x, p_true) * (ua + signal_smooth(du, tm) + pd)
                + signal_smooth(rho, tm)
                + pr
            )
            k3x = xd + 0.5 * h * k2v
            k3v = (
                F(tm, x + 0.5 * h * k2x, k3x, p_true)
                + G(tm, x + 0.5 * h * k2x, k3x, p_true) * (ua + signal_smooth(du, tm) + pd)
                + signal_smooth(rho, tm)
                + pr
            )
            k4x = xd + h * k3v
            k4v = (
                F(tb, x + h * k3x, k4x, p_true)
                + G(tb, x + h * k3x, k4x, p_true) * (ua + signal_smooth(du, tb) + pd)
                + signal_smooth(rho, tb)
                + pr
            )
            x = x + (h / 6.0) * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            xd = xd + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            if not (math.isfinite(x) and math.isfinite(xd)) or abs(x) > blowup or abs(xd) > blowup:
                return DIVERGED, k + 1, tb, x, xd
            if valid(tb, x, xd, p_true) < 0.5:
                return LEFT_VALID_REGION, k + 1, tb, x, xd
    return OK, n_steps + 1, math.nan, x, xd


#: The loop compiled once for every plant and controller (first-class function arguments), cached on disk.
closed_loop = njit(_closed_loop)
#: The same loop specialised per plant and controller (callees inlined): faster steps, compiled per
#: process. Selected by ``simulate(..., specialize=True)``.
closed_loop_specialized = njit(_closed_loop, cache=False)


def n_samples(T: float, Ts: float) -> int:
    """Number of control periods in ``T``; ``T`` must be a whole multiple of ``Ts``."""
    for name, v in (("Ts", Ts), ("T", T)):
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v) or not v > 0.0:
            raise ValueError(f"simulation parameter '{name}' must be a positive finite number of seconds, got {v!r}")
    n = round(T / Ts)
    if n < 1 or abs(n * Ts - T) > 1e-9 * max(T, 1.0):
        raise ValueError(f"simulation parameter 'T' = {T!r} s is not a whole multiple of Ts = {Ts!r} s")
    return int(n)


@dataclass(frozen=True)
class LoopSetup:
    """Everything :func:`closed_loop` needs, packed as arrays (shared by single runs and batches)."""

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

    def arrays(self) -> dict[str, Any]:
        return {
            "p_true": self.plant.p_true,
            "p_nom": self.plant.p_nominal,
            "cp": self.controller.pack(),
            "ref": self.reference.pack(),
            "rho": self.rho.pack(),
            "du": self.d_u.pack(),
            "act": self.actuator.pack(),
            "sens": self.sensor.pack(),
        }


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
) -> LoopSetup:
    """Validate a run's inputs; every error names the offending parameter."""
    if not isinstance(plant, Plant):
        raise TypeError(f"'plant' must be a hosmc Plant, got {type(plant).__name__}")
    if isinstance(controller, str):
        controller = get_controller(controller)()
    if not isinstance(controller, ControllerParams):
        raise TypeError(f"'controller' must be controller parameters or a name, got {type(controller).__name__}")
    n_steps = n_samples(T, Ts)
    if isinstance(n_sub, bool) or not isinstance(n_sub, numbers.Integral) or n_sub < 1:
        raise ValueError(f"simulation parameter 'n_sub' must be an integer >= 1, got {n_sub!r}")
    n_sub = int(n_sub)
    if len(x0) != 2 or not all(isinstance(v, numbers.Real) and math.isfinite(v) for v in x0):
        raise ValueError(f"simulation parameter 'x0' must be two finite numbers (x, x_dot), got {x0!r}")
    if not math.isfinite(t0):
        raise ValueError(f"simulation parameter 't0' must be finite, got {t0!r}")
    reference = constant(0.0) if reference is None else reference
    if not reference.is_smooth:
        raise ValueError("simulation parameter 'reference' must not contain pulses (it needs derivatives)")
    x0 = (float(x0[0]), float(x0[1]))
    if not plant.is_valid(t0, *x0):
        raise ValueError(f"simulation parameter 'x0' = {x0} is outside the valid region of plant '{plant.name}'")
    rng.seed_state(seed)  # validates the seed
    if not (blowup > 0.0):
        raise ValueError(f"simulation parameter 'blowup' must be > 0, got {blowup!r}")
    return LoopSetup(
        plant, controller, x0, float(T), float(Ts), n_sub, n_steps, float(t0), reference,
        Signal() if rho is None else rho, Signal() if d_u is None else d_u,
        Actuator() if actuator is None else actuator, Sensor() if sensor is None else sensor,
        int(seed), float(blowup),
    )  # fmt: skip


def loop_functions(setup: LoopSetup, specialize: bool) -> tuple[Any, Any, Any, Any, Any]:
    """The loop and the plant/controller functions to pass it (first-class or inlinable)."""
    kern = setup.plant.kernels
    cls = type(setup.controller)
    if specialize:
        return closed_loop_specialized, kern.F_inline, kern.G_inline, kern.valid_inline, njit_step_of(cls)
    return closed_loop, kern.F, kern.G, kern.valid, kernel_of(cls)


def run_setup(setup: LoopSetup, specialize: bool = False) -> SimResult:
    """Simulate a prepared run and return its traces and status."""
    c = setup.controller
    loop, F, G, valid, ctrl = loop_functions(setup, specialize)
    a = setup.arrays()
    n = setup.n_steps + 1
    n_info = len(c.INFO_NAMES)
    # np.empty, not a NaN fill: the loop writes every row it reports, and the result keeps only those
    T_x, T_xd, T_xm, T_xdm, T_u, T_ua, T_rho, T_du = (np.empty(n) for _ in range(8))
    T_ref = np.empty((n, 3))
    T_info = np.empty((n, n_info))
    cstate = c.initial_state().astype(np.float64)
    wall0 = time.perf_counter()
    status, n_rec, t_fail, x_fail, xd_fail = loop(
        F, G, valid, ctrl,
        a["p_true"], a["p_nom"], a["cp"], cstate, setup.x0[0], setup.x0[1], setup.t0, setup.Ts,
        setup.n_steps, setup.n_sub, setup.blowup,
        a["ref"], a["rho"], a["du"], a["act"], a["sens"], rng.seed_state(setup.seed),
        T_x, T_xd, T_xm, T_xdm, T_ref, T_u, T_ua, T_rho, T_du, T_info,
    )  # fmt: skip
    wall = time.perf_counter() - wall0
    m = int(n_rec)
    t = setup.t0 + np.arange(m) * setup.Ts
    signals = {
        "x": T_x[:m], "x_dot": T_xd[:m], "x_d": T_ref[:m, 0], "x_d_dot": T_ref[:m, 1],
        "x_d_ddot": T_ref[:m, 2], "e": T_x[:m] - T_ref[:m, 0], "e_dot": T_xd[:m] - T_ref[:m, 1],
        "u": T_u[:m], "u_applied": T_ua[:m], "rho": T_rho[:m], "d_u": T_du[:m],
        "x_meas": T_xm[:m], "x_dot_meas": T_xdm[:m],
    }  # fmt: skip
    for i, name in enumerate(c.INFO_NAMES):
        signals[f"ctrl.{name}"] = T_info[:m, i]
    st = STATUS_NAMES[int(status)]
    reason = ""
    if st == "diverged":
        reason = "non-finite control" if not np.isfinite(T_u[m - 1]) else "state non-finite or beyond blowup"
    elif st == "left_valid_region":
        reason = f"outside the valid region of plant '{setup.plant.name}'"
    return SimResult(
        t=t,
        signals=signals,
        status=st,
        t_fail=None if st == "ok" else float(t_fail),
        state_fail=None if st == "ok" else (float(x_fail), float(xd_fail)),
        final_state=(float(x_fail), float(xd_fail)),
        controller_state=dict(zip(c.STATE_NAMES, map(float, cstate), strict=True)),
        setup=setup,
        wall_time_s=wall,
        fail_reason=reason,
    )


def simulate(
    plant: Plant, controller: ControllerParams | str, *, specialize: bool = False, **kwargs: Any
) -> SimResult:
    """Simulate one closed-loop run.

    Parameters
    ----------
    plant : Plant
        The plant (true parameters simulated, nominal ones given to the controller).
    controller : ControllerParams or str
        Controller parameters (e.g. ``APIDTOSMC()``) or a registered name (its defaults).
    x0 : (float, float)
        Initial ``(x, x')``.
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
    seed : int, optional
        Seed of the sensor-noise stream.
    blowup : float, optional
        ``|x|`` or ``|x'|`` above this counts as divergence (default 1e8).
    specialize : bool, optional
        False (default): the loop compiled once for all plants and controllers and cached on disk, so a
        new process starts fast. True: a loop specialised to this plant and controller, with their
        functions inlined; each step is cheaper, but it compiles once per process. Results are identical.

    Returns
    -------
    SimResult
        Time-major traces and the run's status (``ok``, ``diverged`` or ``left_valid_region``).
    """
    return run_setup(prepare(plant, controller, **kwargs), specialize=specialize)
