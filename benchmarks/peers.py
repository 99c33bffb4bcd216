"""Item 2: the closed loop that hosmc, OpenSMC and python-control can all express, side by side.

The loop: Liu's pendulum (hosmc's, reconstruction §1.1) from ``x0 = (pi/8, 0)``, regulated to 0 under a constant
acceleration disturbance ``rho = 1 rad/s^2``, by classic SMC (``s = e' + 10 e``, ``K = 5``, signum) or by
super-twisting (``alpha = 1.5 sqrt 5``, ``beta = 5.5``), both with the model-based equivalent control of
:mod:`hosmc.controllers.smc` / :mod:`hosmc.controllers.super_twisting`; 10 s at ``Ts = 1e-3`` and ``1e-4``.
A constant disturbance is the one every tool can express exactly (OpenSMC holds its disturbance over a
step, hosmc evaluates smooth ones at the RK4 stages: for a constant they agree).

* **hosmc**: :func:`hosmc.simulate`, its default loop (specialised to the plant and controller, cached on disk)
  and its first-class loop (``specialize=False``).
* **C**: ``closed_loop_ref.c`` (see :mod:`benchmarks.single`) on the same prepared run, which must give the same
  IAE bit for bit: the floor any implementation of this loop could reach, hence the ceiling of any speed-up.
  hosmc's share of that ceiling is C's time over hosmc's, measured in interleaved rounds of the two
  (:func:`c_share_paired`); the same ratio from the speed-ups over each peer is kept beside it.
* **OpenSMC** (``opensmc`` on PyPI): its ``Simulator(dt=Ts, method="rk4")``, a user plant subclass for the
  Liu pendulum (OpenSMC's own ``InvertedPendulum`` is a different cart-pole model, and its ``dynamics``
  fails under NumPy 2 on ``float(u)`` of a shape-(1,) array, so the subclass takes ``u[0]``), and a user
  ``Controller`` subclass built from OpenSMC's ``LinearSurface`` and its ``ConstantRate`` /
  ``SuperTwisting`` reaching laws (its ``ClassicalSMC`` has no model-based equivalent control). The
  super-twisting law integrates its own state with a private ``dt``: it is set to ``Ts``.
* **python-control** (``control`` on PyPI): (a) the loop as a discrete-time ``nlsys`` (``dt = Ts``) whose
  update is one control sample plus one RK4 step of the plant with the control held, simulated by
  ``input_output_response``; (b) the loop as a continuous ``nlsys`` (the control law evaluated inside the
  right-hand side, no sampling) integrated by ``input_output_response``'s default ``solve_ivp`` (RK45).

Methods (a), OpenSMC and hosmc are the same numerical method (ZOH control, one RK4 step per sample,
explicit-Euler controller state), written with the same operations: their trajectories are compared
sample by sample. (b) is a different method (continuous control, adaptive steps): its difference is
reported, not asserted.
"""

from __future__ import annotations

import argparse
import math
import shutil
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .common import c_share_paired as common_c_share_paired
from .common import emit, summary
from .single import c_input, compile_reference, run_c

X0 = (math.pi / 8, 0.0)
RHO = 1.0  # constant acceleration disturbance [rad/s^2]
LAM, K_SMC = 10.0, 5.0  # hosmc.SMC() defaults
ALPHA, BETA = 1.5 * math.sqrt(5.0), 5.5  # hosmc.SuperTwisting() defaults
#: The peers whose speed-up the C loop's bounds (the ceiling): those that run the same numerical method.
CEILING_PEERS = ("opensmc", "python_control")


def _sgn(v: float) -> float:
    """Signum with sgn(0) = 0 (as :func:`hosmc.controllers.base.sgn` and ``np.sign``)."""
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


def _liu() -> tuple[Callable, Callable, Any]:
    """hosmc's own pendulum functions (plain Python) and default parameters: the same model everywhere."""
    from hosmc.pendulum import PendulumParams, pendulum_F, pendulum_G

    return pendulum_F, pendulum_G, PendulumParams()


# -- hosmc -------------------------------------------------------------------------------------------------


def _setup(ctrl: str, T: float, Ts: float) -> Any:
    """The prepared hosmc run of the loop (also what the C reference is fed)."""
    import hosmc

    c = hosmc.SMC() if ctrl == "smc" else hosmc.SuperTwisting()
    return hosmc.simulator.prepare(hosmc.inverted_pendulum(), c, x0=X0, T=T, Ts=Ts, rho=hosmc.constant(RHO))


def hosmc_run(ctrl: str, T: float, Ts: float, specialize: bool | None) -> dict[str, np.ndarray]:
    """hosmc's ``simulate()`` of the loop (validation and result assembly included in any timing)."""
    import hosmc

    c = hosmc.SMC() if ctrl == "smc" else hosmc.SuperTwisting()
    r = hosmc.simulate(hosmc.inverted_pendulum(), c, x0=X0, T=T, Ts=Ts, rho=hosmc.constant(RHO), specialize=specialize)
    assert r.ok, r.status
    return {"t": r.t, "x": r["x"], "x_dot": r["x_dot"], "u": r["u"]}


# -- OpenSMC -----------------------------------------------------------------------------------------------


def opensmc_run(ctrl: str, T: float, Ts: float) -> dict[str, np.ndarray]:
    """The loop in OpenSMC's ``Simulator`` (RK4, control and disturbance held over each step)."""
    from opensmc.core import Controller, Plant
    from opensmc.reaching import ConstantRate, SuperTwisting
    from opensmc.simulator import Simulator
    from opensmc.surfaces import LinearSurface

    F, G, p = _liu()

    class LiuPendulum(Plant):
        """Liu's pendulum, ``x'' = F + G u + d``; ``u[0]``, ``d[0]`` because the simulator passes arrays."""

        def __init__(self) -> None:
            super().__init__(n_states=2, n_inputs=1, n_outputs=1, name="LiuPendulum")

        def dynamics(self, t: float, x: np.ndarray, u: Any, d: Any = None) -> np.ndarray:
            th, thd = float(x[0]), float(x[1])
            return np.array([thd, F(t, th, thd, p) + G(t, th, thd, p) * float(u[0]) + float(d[0])])

    class ModelBasedSMC(Controller):
        """``u = (x_d'' - F_n - c e' + reaching(s)) / G_n`` with OpenSMC's surface and reaching law."""

        def compute(self, t: float, x: np.ndarray, xref: np.ndarray, plant: Any = None, **kw: Any) -> tuple:
            th, thd = float(x[0]), float(x[1])
            e = th - float(xref[0])  # hosmc's convention e = x - x_d
            e_d = thd - float(xref[1])
            s = self.surface.compute(e, e_d)
            Fn, Gn = F(t, th, thd, p), G(t, th, thd, p)
            u_eq = (0.0 - Fn - self.surface.c * e_d) / Gn
            u = u_eq + self.reaching.compute(s) / Gn
            return u, {"s": s}

    reaching = ConstantRate(k=K_SMC) if ctrl == "smc" else SuperTwisting(k1=ALPHA, k2=BETA, dt=Ts)
    controller = ModelBasedSMC(surface=LinearSurface(c=LAM), reaching=reaching)
    sim = Simulator(dt=Ts, T=T, method="rk4")
    res = sim.run(controller, LiuPendulum(), dist_fn=lambda t: np.array([RHO, 0.0]), x0=np.array(X0))
    return {"t": res["t"], "x": res["x"][:, 0], "x_dot": res["x"][:, 1], "u": res["u"][:, 0]}


# -- python-control ----------------------------------------------------------------------------------------


def _law(ctrl: str, Ts: float) -> Callable[[float, float, float, float], tuple[float, float]]:
    """The control law as plain floats: ``(t, x, x', v) -> (u, v_next)``, operations as in hosmc's kernels."""
    F, G, p = _liu()

    def smc(t: float, x: float, xd: float, v: float) -> tuple[float, float]:
        e, e_d = x - 0.0, xd - 0.0
        s = e_d + LAM * e
        Fn, Gn = F(t, x, xd, p), G(t, x, xd, p)
        u_eq = (0.0 - Fn - LAM * e_d) / Gn
        u_s = -(K_SMC * _sgn(s) + 0.0 * s) / Gn
        return u_eq + u_s, v

    def st(t: float, x: float, xd: float, v: float) -> tuple[float, float]:
        e, e_d = x - 0.0, xd - 0.0
        s = e_d + LAM * e
        Fn, Gn = F(t, x, xd, p), G(t, x, xd, p)
        u_eq = (0.0 - Fn - LAM * e_d) / Gn
        u_s = (-ALPHA * math.sqrt(abs(s)) * _sgn(s) + v) / Gn
        return u_eq + u_s, v - Ts * BETA * _sgn(s)

    return smc if ctrl == "smc" else st


def control_discrete_run(ctrl: str, T: float, Ts: float) -> dict[str, np.ndarray]:
    """The loop as a discrete-time ``nlsys``: update = one control sample + one RK4 step (u held)."""
    import control as ct

    F, G, p = _liu()
    law = _law(ctrl, Ts)
    h = Ts

    def acc(t: float, x: float, xd: float, u: float) -> float:
        return F(t, x, xd, p) + G(t, x, xd, p) * u + RHO

    def update(t: float, z: np.ndarray, u_in: np.ndarray, params: dict) -> np.ndarray:
        x, xd, v = float(z[0]), float(z[1]), float(z[2])
        u, v_next = law(t, x, xd, v)
        tm, tb = t + 0.5 * h, t + h
        k1x, k1v = xd, acc(t, x, xd, u)
        k2x = xd + 0.5 * h * k1v
        k2v = acc(tm, x + 0.5 * h * k1x, k2x, u)
        k3x = xd + 0.5 * h * k2v
        k3v = acc(tm, x + 0.5 * h * k2x, k3x, u)
        k4x = xd + h * k3v
        k4v = acc(tb, x + h * k3x, k4x, u)
        return np.array(
            [x + (h / 6.0) * (k1x + 2.0 * k2x + 2.0 * k3x + k4x), xd + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
             v_next]
        )  # fmt: skip

    sys_d = ct.nlsys(update, None, inputs=0, outputs=3, states=3, dt=Ts, name="closed_loop")
    n = round(T / Ts)
    tp = np.arange(n + 1) * Ts
    resp = ct.input_output_response(sys_d, tp, 0.0, [X0[0], X0[1], 0.0])
    return {"t": resp.time, "x": resp.states[0], "x_dot": resp.states[1]}


def control_continuous_run(ctrl: str, T: float, Ts: float) -> dict[str, np.ndarray]:
    """The loop as a continuous ``nlsys`` (control inside the right-hand side), default RK45."""
    import control as ct

    F, G, p = _liu()

    def rhs(t: float, z: np.ndarray, u_in: np.ndarray, params: dict) -> np.ndarray:
        x, xd, v = float(z[0]), float(z[1]), float(z[2])
        s = xd + LAM * x
        Fn, Gn = F(t, x, xd, p), G(t, x, xd, p)
        u_eq = (0.0 - Fn - LAM * xd) / Gn
        if ctrl == "smc":
            u, v_dot = u_eq - K_SMC * _sgn(s) / Gn, 0.0
        else:
            u, v_dot = u_eq + (-ALPHA * math.sqrt(abs(s)) * _sgn(s) + v) / Gn, -BETA * _sgn(s)
        return np.array([xd, F(t, x, xd, p) + G(t, x, xd, p) * u + RHO, v_dot])

    sys_c = ct.nlsys(rhs, None, inputs=0, outputs=3, states=3, dt=0, name="closed_loop_ct")
    n = round(T / Ts)
    tp = np.arange(n + 1) * Ts
    resp = ct.input_output_response(sys_c, tp, 0.0, [X0[0], X0[1], 0.0])
    return {"t": resp.time, "x": resp.states[0], "x_dot": resp.states[1]}


# -- the section -------------------------------------------------------------------------------------------


def _agreement(ref: dict[str, np.ndarray], other: dict[str, np.ndarray]) -> dict[str, Any]:
    """How far a trajectory is from hosmc's: max |d theta|, |d theta'| over the samples; IAE of both."""
    from hosmc.metrics import iae

    n = min(len(ref["x"]), len(other["x"]))
    dx = np.abs(np.asarray(other["x"][:n], dtype=float) - ref["x"][:n])
    dv = np.abs(np.asarray(other["x_dot"][:n], dtype=float) - ref["x_dot"][:n])
    i_ref = iae(ref["t"][:n], ref["x"][:n])
    i_oth = iae(np.asarray(other["t"][:n], dtype=float), np.asarray(other["x"][:n], dtype=float))
    diff = (dx > 0.0) | (dv > 0.0)
    first = int(np.argmax(diff)) if np.any(diff) else None
    out = {
        "samples": n,
        "bit_identical": bool(np.array_equal(dx, np.zeros_like(dx)) and np.array_equal(dv, np.zeros_like(dv))),
        "max_abs_dtheta": float(dx.max()),
        "max_abs_dtheta_dot": float(dv.max()),
        "iae_hosmc": i_ref,
        "iae_peer": i_oth,
        "iae_rel_diff": abs(i_oth - i_ref) / i_ref,
        "first_differing_sample_t": None if first is None else float(ref["t"][first]),
    }
    if "u" in other and "u" in ref:
        du = np.abs(np.asarray(other["u"][:n], dtype=float) - ref["u"][:n])
        out["max_abs_du"] = float(du.max())
    return out


def main(quick: bool) -> dict[str, Any]:
    # imports (seconds for python-control) and hosmc's kernel loading happen before any timing
    import control  # noqa: F401
    import opensmc  # noqa: F401

    import hosmc  # noqa: F401
    from hosmc.metrics import iae

    workdir = Path(tempfile.mkdtemp(prefix="hosmc-bench-"))
    try:
        exe, _ = compile_reference(workdir)
        return _main(quick, exe, iae)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)


def _main(quick: bool, exe: Path, iae: Callable) -> dict[str, Any]:
    T_full = 10.0
    out: dict[str, Any] = {"scenario": __doc__.split("\n\n")[1].replace("\n", " "), "cases": {}}
    # horizons of the slow baselines: the full mode runs all of them on the full 10 s except the
    # continuous sign-SMC case, whose adaptive RK45 crawls through the chattering (minutes per run);
    # the quick mode runs them on 1 s at Ts = 1e-4 and scales by the step count
    for ctrl in ("smc", "super_twisting"):
        for Ts in (1e-3, 1e-4):
            case: dict[str, Any] = {"controller": ctrl, "Ts": Ts, "T": T_full, "steps": round(T_full / Ts)}
            steps = case["steps"]
            slow_T = T_full if (not quick or Ts == 1e-3) else 1.0
            # continuous loop: the same ODE whatever Ts (Ts only sets the output grid); with the sign law
            # RK45's cost grows with the chattering (10 s took 340 s in a trial), so SMC runs 2 s
            cont_T = 1.0 if quick else (2.0 if ctrl == "smc" else T_full)
            reps_fast = 5 if quick else 9
            reps_slow = 1 if quick else (3 if Ts == 1e-3 else 2)

            ref = hosmc_run(ctrl, T_full, Ts, None)
            times: dict[str, Any] = {}
            # the same loop in C (benchmarks/closed_loop_ref.c): the floor any implementation could reach
            c_stdin = c_input(_setup(ctrl, T_full, Ts), "traces", 3)
            case["c_reference_iae_equal"] = run_c(exe, c_stdin)["iae"] == iae(ref["t"], ref["x"])
            c_times = [v for _ in range(reps_fast // 2 + 1) for v in run_c(exe, c_stdin)["times_s"][1:]]
            times["c_reference"] = {"horizon_s": T_full, "scale": 1.0, **summary(c_times)}
            for key, spec in (("hosmc", None), ("hosmc_first_class", False)):
                ts, r = _timed(lambda c=ctrl, dt=Ts, spec=spec: hosmc_run(c, T_full, dt, spec), reps_fast)
                times[key] = {"horizon_s": T_full, "scale": 1.0, **summary(ts)}
                if spec is False:
                    case["agreement_first_class"] = _agreement(ref, r)
            peers = (
                ("opensmc", opensmc_run, slow_T, reps_slow),
                ("python_control", control_discrete_run, slow_T, reps_slow),
                ("python_control_continuous", control_continuous_run, cont_T, 1),
            )
            agreement = {}
            paired: dict[str, dict[str, list[float]]] = {}
            for key, fn, T_run, reps in peers:
                scale = T_full / T_run
                ts, hs, hfs, cs, r = [], [], [], [], None
                for _ in range(reps):
                    t0 = time.perf_counter()
                    r = fn(ctrl, T_run, Ts)
                    ts.append((time.perf_counter() - t0) * scale)
                    # hosmc right after each peer run, so that each speed-up compares runs under the same load
                    for acc, spec in ((hs, None), (hfs, False)):
                        acc.append(statistics.median(
                            _timed(lambda c=ctrl, dt=Ts, spec=spec: hosmc_run(c, T_full, dt, spec), 3, 0)[0]))
                    cs.append(statistics.median(run_c(exe, c_stdin)["times_s"][1:]))
                times[key] = {"horizon_s": T_run, "scale": scale, **summary(ts)}
                paired[key] = {
                    "default": [a / b for a, b in zip(ts, hs, strict=True)],
                    "first_class": [a / b for a, b in zip(ts, hfs, strict=True)],
                    "c_reference": [a / b for a, b in zip(ts, cs, strict=True)],
                }
                agreement[key] = _agreement(ref, r)
            case["times"] = times
            case["agreement"] = agreement
            # speed-ups: median over the peer's repeats of (peer run / hosmc runs right after it)
            sp = {k: {m: statistics.median(v) for m, v in d.items()} for k, d in paired.items()}
            case["speedup_vs_opensmc"] = sp["opensmc"]["default"]
            case["speedup_vs_python_control"] = sp["python_control"]["default"]
            case["speedup_vs_python_control_continuous"] = sp["python_control_continuous"]["default"]
            case["speedup_first_class_vs_opensmc"] = sp["opensmc"]["first_class"]
            case["speedup_first_class_vs_python_control"] = sp["python_control"]["first_class"]
            case["speedup_first_class_vs_python_control_continuous"] = sp["python_control_continuous"]["first_class"]
            case["ceiling_vs_opensmc"] = sp["opensmc"]["c_reference"]
            case["ceiling_vs_python_control"] = sp["python_control"]["c_reference"]
            case["c_share_paired"] = c_share_paired(ctrl, T_full, Ts, exe, reps_fast)
            case.update(ceiling_shares(sp, case["c_share_paired"]))
            case["paired_speedups"] = paired
            med = {k: v["median"] for k, v in times.items()}
            case["steps_per_s"] = {k: steps / v for k, v in med.items()}
            out["cases"][f"{ctrl}@Ts={Ts:g}"] = case
    head = out["cases"]["smc@Ts=0.0001"]
    for tag in ("", "_first_class"):  # the worst configuration: what the target is judged on
        worst = min(out["cases"], key=lambda k, tag=tag: out["cases"][k][f"share_of_c_ceiling{tag}"])
        out[f"share_of_c_ceiling{tag}"] = out["cases"][worst][f"share_of_c_ceiling{tag}"]
        out[f"share_of_c_ceiling{tag}_case"] = worst
    out.update(
        {
            "headline_case": "smc@Ts=0.0001",
            "hosmc_s": head["times"]["hosmc"]["median"],
            "hosmc_first_class_s": head["times"]["hosmc_first_class"]["median"],
            "opensmc_s": head["times"]["opensmc"]["median"],
            "python_control_s": head["times"]["python_control"]["median"],
            "python_control_continuous_s": head["times"]["python_control_continuous"]["median"],
            "speedup_vs_opensmc": head["speedup_vs_opensmc"],
            "speedup_vs_python_control": head["speedup_vs_python_control"],
            "speedup_vs_python_control_continuous": head["speedup_vs_python_control_continuous"],
            "speedup_first_class_vs_opensmc": head["speedup_first_class_vs_opensmc"],
            "speedup_first_class_vs_python_control": head["speedup_first_class_vs_python_control"],
            "speedup_note": "median over the peer's repeats of (peer run / median of 3 hosmc runs right after it)",
            "c_reference_s": head["times"]["c_reference"]["median"],
            "ceiling_vs_opensmc": head["ceiling_vs_opensmc"],
            "ceiling_vs_python_control": head["ceiling_vs_python_control"],
        }
    )
    return out


def c_share_paired(ctrl: str, T: float, Ts: float, exe: Path, rounds: int) -> dict[str, Any]:
    """C's run time over hosmc's in one configuration, measured directly (:func:`benchmarks.common.c_share_paired`,
    on the C reference and hosmc's default and first-class loops)."""
    setup = _setup(ctrl, T, Ts)
    return common_c_share_paired(
        lambda repeats: run_c(exe, c_input(setup, "traces", repeats))["times_s"],
        {"default": lambda: hosmc_run(ctrl, T, Ts, None), "first_class": lambda: hosmc_run(ctrl, T, Ts, False)},
        rounds,
    )


def ceiling_shares(speedups: dict[str, dict[str, float]], paired: dict[str, Any] | None = None) -> dict[str, Any]:
    """hosmc's share of the C ceiling in one configuration, for each loop.

    The share is C's time over hosmc's (1 = as fast as C). With ``paired`` (:func:`c_share_paired`) it is that
    ratio measured directly; the per-peer figures, (peer / hosmc) / (peer / C) from the speed-ups, are kept
    beside it (``..._by_peer``): mathematically the same ratio, but the peer's run enters it twice (its noise
    does not cancel between the two medians) and only a few peer runs are made.

    Parameters
    ----------
    speedups : dict
        Per peer, the paired speed-ups (peer time / time, dimensionless) of ``default`` (hosmc's default loop),
        ``first_class`` (``specialize=False``) and ``c_reference`` (the C loop: the ceiling).
    paired : dict, optional
        The direct C / hosmc ratios of :func:`c_share_paired`; without them the share is the worse over
        :data:`CEILING_PEERS` of the per-peer figures (the method of earlier results).

    Returns
    -------
    dict
        ``share_of_c_ceiling`` (default loop) and ``share_of_c_ceiling_first_class``, and the ``..._by_peer``
        dicts of the per-peer figures.
    """
    out: dict[str, Any] = {}
    for loop, tag in (("default", ""), ("first_class", "_first_class")):
        share = {k: speedups[k][loop] / speedups[k]["c_reference"] for k in CEILING_PEERS}
        out[f"share_of_c_ceiling{tag}_by_peer"] = share
        out[f"share_of_c_ceiling{tag}"] = min(share.values()) if paired is None else paired[loop]
    return out


def _timed(fn: Callable[[], Any], repeats: int, warmup: int = 1) -> tuple[list[float], Any]:
    res = None
    for _ in range(warmup):
        res = fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = fn()
        ts.append(time.perf_counter() - t0)
    return ts, res


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    emit(main(ap.parse_args().quick))
