"""The two-link arm in hosmc's vector loop, in C and in OpenSMC, side by side in one run.

The loop: :func:`hosmc.arm.two_link_arm` (OpenSMC's ``TwoLinkArm`` defaults: m = 1 kg, l = 1 m, lc = 0.5 m,
I = 0.083 kg m^2 per link, g = 9.81 m/s^2; no friction, no payload, so the nominal model is the true one)
from rest at ``q = (0, 0)``, tracking ``q_d = (sin t, cos t)`` rad; 10 s at ``Ts = 1e-3`` (10,000 samples),
one RK4 step per sample, ideal sensor and actuator. Each joint runs its own scalar law on the virtual input
``w_i`` (``q_i'' = F_n,i + w_i``) and the torques are ``u = G_n^{-1} w`` (:mod:`hosmc.vector_loop`).

* **hosmc**: :func:`hosmc.simulate` on the arm, the default loop (``specialize=None``: plant and laws inlined,
  compiled once per plant and law and cached on disk) and the first-class loop (``specialize=False``: the
  fallback where a specialisation cannot be cached).
* **C**: ``arm_ref.c``, the same loop in C (the arm's ``M, h, B``, the LU of :mod:`hosmc.linalg`, the laws of
  ``laws_ref.h``), compiled here with ``cc -O3 -ffp-contract=off``; it must give hosmc's per-joint IAE to
  1e-9 (the bits are meant to be equal), which makes it the same work: the floor of any implementation.
* **OpenSMC** (``opensmc`` on PyPI): its ``Simulator(dt=Ts, method="rk4")`` on its own ``TwoLinkArm`` with the
  same parameters, and a per-joint classic SMC built from its ``LinearSurface`` and ``ConstantRate`` (or
  ``Saturation``) reaching law, with the computed-torque equivalent control ``tau = M (q_d'' - lam e' +
  reaching(s)) + C q' + g`` from the arm's own ``mass_matrix``, ``coriolis_vector`` and ``gravity_vector``
  (OpenSMC has no multi-joint model-based SMC); APID-TOSMC as below.

OpenSMC has no APID-TOSMC: its side of that case runs hosmc's compiled step as the law of an OpenSMC
``Controller`` (:func:`opensmc_apid_controller`), so the time is OpenSMC's simulator, plant and decoupling
around the same law. Every law is timed in all three, and the trajectories are compared sample by sample.
OpenSMC and hosmc run the same numerical method (zero-order hold, one RK4 step per sample, the same laws)
but not the same operations: OpenSMC's plant solves ``M q'' = tau - C q' - g`` by
LAPACK, hosmc computes ``q'' = F + G u`` with ``F = -M^{-1} h`` and ``G = M^{-1}`` from its own LU, and its
control solves ``G_n u = w`` where OpenSMC multiplies ``M w``. The trajectories are therefore not equal bit for
bit; how far apart they drift over the run depends on how strongly each closed loop amplifies a last-bit
difference, which is measured.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import math
import shutil
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from . import single
from .common import BENCH_DIR, batch_scaling, c_share_paired, dynamics_ns, emit, summary
from .common import batch_child as common_batch_child
from .single import C_FLAGS, IAE_TOL, c_params, run_c

C_SOURCE = BENCH_DIR / "arm_ref.c"

T_FULL = 10.0
TS = 1e-3
Q0 = ((0.0, 0.0), (0.0, 0.0))  # (q, q') at t = 0 [rad, rad/s]

#: The arm's parameters the C program reads, by name, in the positions it reads them (hosmc's field order
#: is free to change: the packed array is re-ordered by name here).
C_ARM_PARAMS = ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "g", "b1", "b2", "fc1", "fc2", "v_c", "m_p", "t_p")


def compile_reference(workdir: Path) -> tuple[Path, list[str]]:
    """Compile ``arm_ref.c`` with the system ``cc``, as :mod:`benchmarks.single` compiles its reference."""
    return single.compile_reference(workdir, C_SOURCE)


def arm_params(packed: np.ndarray, params: Any) -> list[float]:
    """A packed parameter vector of the arm in the C program's layout (:data:`C_ARM_PARAMS`)."""
    names = [f.name for f in dataclasses.fields(params)]
    by_name = dict(zip(names, packed[: len(names)], strict=True))
    return [float(by_name[n]) for n in C_ARM_PARAMS]


def c_input(setup: Any, mode: str, repeats: int) -> str:
    """The C program's stdin for a prepared vector run (:func:`hosmc.vector_loop.prepare_vector`), every
    number as a C99 hex float; refuses what the C reference does not implement (it is not the same run)."""
    from hosmc.realism import Actuator, Estimator, Sensor

    if setup.plant.name != "two_link_arm":
        raise ValueError(f"the C reference implements the two-link arm only, not plant '{setup.plant.name}'")
    ideal = (
        all(np.array_equal(a.pack(), Actuator().pack(), equal_nan=True) for a in setup.actuators)
        and all(np.array_equal(s.pack(), Sensor().pack()) for s in setup.sensors)
        and all(np.array_equal(e.pack(), Estimator().pack()) for e in setup.estimators)
    )
    if not ideal:
        raise ValueError("the arm's C reference implements the ideal sensor and actuator only")
    for law in setup.laws:
        if getattr(law, "anti_windup", "none") != "none":
            raise ValueError("the arm's C reference has no anti-windup")
    plant = setup.plant
    hx = float.hex
    toks = [mode, str(repeats), setup.laws[0].NAME, str(plant.n), str(plant.m)]
    toks += [hx(float(v)) for v in (*setup.x0[0], *setup.x0[1], setup.t0, setup.Ts)]
    toks += [str(setup.n_steps), str(setup.n_sub), hx(setup.blowup)]

    def arr(values: Any) -> None:
        values = [float(v) for v in values]
        toks.extend([str(len(values)), *(hx(v) for v in values)])

    arr(arm_params(plant.p_true, plant.params))
    arr(arm_params(plant.p_nominal, plant.nominal))
    for i in range(plant.n):
        arr(c_params(setup.laws[i]))
        arr(setup.references[i].pack())
        arr(setup.rho[i].pack())
    for j in range(plant.m):
        arr(setup.d_u[j].pack())
    return " ".join(toks)


# -- hosmc ---------------------------------------------------------------------------------------------------


def two_link_arm(**overrides: float) -> Any:
    """hosmc's two-link arm (:func:`hosmc.arm.two_link_arm`)."""
    from hosmc import arm as hosmc_arm

    return hosmc_arm.two_link_arm(**overrides)


def references() -> tuple[Any, Any]:
    """``q_d = (sin t, cos t)`` as hosmc signals."""
    import hosmc

    return (hosmc.Signal(sines=(hosmc.Sine(1.0, 1.0),)), hosmc.Signal(sines=(hosmc.Sine(1.0, 1.0, math.pi / 2),)))


def laws(name: str) -> tuple[Any, ...]:
    """The per-joint laws of the benchmark: the law's defaults on both joints (``smc_sat``: SMC with a
    boundary layer). APID-TOSMC runs ``anti_windup = "none"``: the actuator is ideal, so the guard has
    nothing to guard, and the C reference implements the unguarded law."""
    from hosmc.controllers import get_controller
    from hosmc.vector_loop import per_channel

    if name == "smc_sat":
        return per_channel("smc", 2, switching="sat")
    if "anti_windup" in {f.name for f in dataclasses.fields(get_controller(name))}:
        return per_channel(name, 2, anti_windup="none")
    return per_channel(name, 2)


def run_kwargs(T: float = T_FULL, Ts: float = TS) -> dict[str, Any]:
    """Keyword arguments of :func:`hosmc.simulate` for the arm's run."""
    return {"x0": Q0, "T": T, "Ts": Ts, "reference": references()}


def setup_of(name: str, T: float = T_FULL, Ts: float = TS) -> Any:
    """The prepared hosmc run (what the C reference is fed)."""

    from hosmc.vector_loop import prepare_vector

    return prepare_vector(two_link_arm(), laws(name), **run_kwargs(T, Ts))


def hosmc_run(name: str, T: float = T_FULL, Ts: float = TS, specialize: bool | None = None) -> Any:
    """hosmc's ``simulate()`` of the arm (validation and result assembly included in any timing)."""

    import hosmc

    return hosmc.simulate(two_link_arm(), laws(name), specialize=specialize, **run_kwargs(T, Ts))


def iae_per_joint(r: Any) -> list[float]:
    """hosmc's IAE of each joint's tracking error (:func:`hosmc.metrics.iae`)."""
    from hosmc.metrics import iae

    return [float(iae(r.t, r["e"][:, i])) for i in range(r["e"].shape[1])]


# -- OpenSMC -------------------------------------------------------------------------------------------------


def opensmc_run(name: str, T: float = T_FULL, Ts: float = TS) -> dict[str, np.ndarray]:
    """The arm in OpenSMC's ``Simulator`` (RK4, control held over each step) under per-joint classic SMC
    (OpenSMC's surface and reaching laws) or APID-TOSMC (:func:`opensmc_apid_controller`)."""
    from opensmc.core import Controller
    from opensmc.plants import TwoLinkArm
    from opensmc.reaching import ConstantRate, Saturation
    from opensmc.simulator import Simulator
    from opensmc.surfaces import LinearSurface

    arm = TwoLinkArm()  # its defaults are hosmc's arm defaults (checked by benchmarks.arm.same_arm)

    def desired(t: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        s, c = math.sin(t), math.cos(t)
        return (s, c, -s), (c, -s, -c)

    class JointSMC(Controller):
        """Per-joint ``s_i = e_i' + lam e_i`` (hosmc's ``e = q - q_d``) and a reaching law; computed torque
        ``tau = M(q) v + C(q, q') q' + g(q) + b q'`` with ``v_i = q_d,i'' - lam e_i' + reaching_i(s_i)``."""

        def __init__(self) -> None:
            super().__init__()
            # hosmc's per-joint laws' gains (k_s = 0: no proportional term), so both run the same law
            g = [(law.lam, law.K, law.phi) for law in laws(name)]
            assert all(law.k_s == 0.0 for law in laws(name))
            self.surfaces = tuple(LinearSurface(c=lam) for lam, _, _ in g)
            if name == "smc_sat":
                self.laws = tuple(Saturation(k=K, phi=phi) for _, K, phi in g)
            else:
                self.laws = tuple(ConstantRate(k=K) for _, K, _ in g)

        def reset(self) -> None:
            for part in (*self.surfaces, *self.laws):
                part.reset()

        def compute(self, t: float, x: np.ndarray, xref: np.ndarray, plant: Any = None, **kw: Any) -> tuple:
            q1, q1d, q2, q2d = (float(v) for v in x)
            v = np.empty(2)
            s = np.empty(2)
            for i, (q, qd, (r0, r1, r2)) in enumerate(zip((q1, q2), (q1d, q2d), desired(t), strict=True)):
                e, e_d = q - r0, qd - r1
                s[i] = self.surfaces[i].compute(e, e_d)
                v[i] = r2 - self.surfaces[i].c * e_d + self.laws[i].compute(s[i])
            tau = (arm.mass_matrix(q1, q2) @ v + arm.coriolis_vector(q1, q2, q1d, q2d) + arm.gravity_vector(q1, q2)
                   + np.array([arm.b1 * q1d, arm.b2 * q2d]))  # fmt: skip
            return tau, {"s": s}

    def ref_fn(t: float) -> np.ndarray:
        (a0, a1, _), (b0, b1, _) = desired(t)
        return np.array([a0, a1, b0, b1])

    sim = Simulator(dt=Ts, T=T, method="rk4")
    ctrl = opensmc_apid_controller(arm, desired, Ts) if name == "apid_tosmc" else JointSMC()
    res = sim.run(ctrl, arm, ref_fn=ref_fn, x0=np.array([Q0[0][0], Q0[1][0], Q0[0][1], Q0[1][1]]))
    return {"t": res["t"], "q": res["x"][:, [0, 2]], "q_dot": res["x"][:, [1, 3]], "u": res["u"]}


def opensmc_apid_controller(arm: Any, desired: Any, Ts: float) -> Any:
    """An OpenSMC ``Controller`` running hosmc's APID-TOSMC step per joint (OpenSMC has no such law).

    The law is hosmc's own compiled step (:func:`hosmc.controllers.njit_step_of`, called from Python with the
    joint's packed parameters and state), so both sides run one law; OpenSMC's side supplies the nominal model
    from its arm, ``F_n = M^{-1} (-C q' - g - b q')``, and the decoupling ``tau = M w`` (``q'' = F + M^{-1}
    tau``, so the joint sees ``q_i'' = F_n,i + w_i`` as in :mod:`hosmc.vector_loop`)."""
    from opensmc.core import Controller

    from hosmc.controllers import njit_step_of

    joint_laws = laws("apid_tosmc")
    step = njit_step_of(type(joint_laws[0]))

    class JointAPIDTOSMC(Controller):
        def __init__(self) -> None:
            super().__init__()
            self.cp = [law.pack() for law in joint_laws]
            self.info = np.empty(len(joint_laws[0].INFO_NAMES))
            self.reset()

        def reset(self) -> None:
            # OpenSMC calls compute once before the run to size its arrays, then reset: the states restart
            self.state = [law.initial_state() for law in joint_laws]

        def compute(self, t: float, x: np.ndarray, xref: np.ndarray, plant: Any = None, **kw: Any) -> tuple:
            q1, q1d, q2, q2d = (float(v) for v in x)
            M = arm.mass_matrix(q1, q2)
            h = arm.coriolis_vector(q1, q2, q1d, q2d) + arm.gravity_vector(q1, q2) + np.array([arm.b1 * q1d,
                                                                                               arm.b2 * q2d])
            Fn = np.linalg.solve(M, -h)
            w = np.empty(2)
            for i, (q, qd, (r0, r1, r2)) in enumerate(zip((q1, q2), (q1d, q2d), desired(t), strict=True)):
                w[i] = step(self.cp[i], self.state[i], t, Ts, q, qd, r0, r1, r2, float(Fn[i]), 1.0, 0.0, self.info)
            return M @ w, {"s": w}

    return JointAPIDTOSMC()


def same_arm() -> dict[str, Any]:
    """hosmc's arm parameters against OpenSMC's ``TwoLinkArm`` defaults, field by field."""
    from opensmc.plants import TwoLinkArm

    ours = dataclasses.asdict(two_link_arm().params)
    theirs = vars(TwoLinkArm())
    shared = {k: (ours[k], theirs[k]) for k in ours if k in theirs}
    return {"equal": all(a == b for a, b in shared.values()), "fields": shared}


def agreement(ref: Any, other: dict[str, np.ndarray]) -> dict[str, Any]:
    """How far a trajectory is from hosmc's, per joint: max |dq|, |dq'| over the samples; IAE of both."""
    from hosmc.metrics import iae

    q_ref, qd_ref = np.asarray(ref["q"]), np.asarray(ref["q_dot"])
    n = min(len(q_ref), len(other["q"]))
    dq = np.abs(np.asarray(other["q"][:n], dtype=float) - q_ref[:n])
    dv = np.abs(np.asarray(other["q_dot"][:n], dtype=float) - qd_ref[:n])
    t = np.asarray(ref.t[:n])
    e_ref = q_ref[:n] - np.asarray(ref["q_d"][:n])
    e_oth = np.asarray(other["q"][:n], dtype=float) - np.asarray(ref["q_d"][:n])
    diff = np.any((dq > 0.0) | (dv > 0.0), axis=1)
    first = int(np.argmax(diff)) if np.any(diff) else None
    out: dict[str, Any] = {
        "samples": n,
        "bit_identical": not bool(np.any(diff)),
        "max_abs_dq": [float(v) for v in dq.max(axis=0)],
        "max_abs_dq_dot": [float(v) for v in dv.max(axis=0)],
        "iae_hosmc": [float(iae(t, e_ref[:, i])) for i in range(e_ref.shape[1])],
        "iae_peer": [float(iae(t, e_oth[:, i])) for i in range(e_oth.shape[1])],
        "first_differing_sample_t": None if first is None else float(t[first]),
    }
    out["iae_rel_diff"] = [abs(a - b) / b for a, b in zip(out["iae_peer"], out["iae_hosmc"], strict=True)]
    if "u" in other:
        du = np.abs(np.asarray(other["u"][:n], dtype=float) - np.asarray(ref["u"][:n]))
        out["max_abs_du"] = [float(v) for v in du.max(axis=0)]
    return out


# -- the section ---------------------------------------------------------------------------------------------


def _c_vs_hosmc(exe: Path, name: str, rounds: int) -> dict[str, Any]:
    """One law: hosmc's two loops against the C reference in interleaved rounds, and the same-work check."""
    setup = setup_of(name)
    out: dict[str, Any] = {"law": name, "steps": setup.n_steps}
    first = {}
    iae: dict[str, list[float]] = {}
    for key, spec in (("default", None), ("first_class", False)):
        t0 = time.perf_counter()
        r = hosmc_run(name, specialize=spec)
        first[key] = time.perf_counter() - t0
        assert r.ok, r.status
        iae[key] = iae_per_joint(r)
        if key == "default":
            q_final = [float(v) for v in r["q"][-1]]
        del r
    stdin_tr, stdin_iae = c_input(setup, "traces", 3), c_input(setup, "iae", 3)
    c_tr, c_iae = run_c(exe, stdin_tr), run_c(exe, stdin_iae)
    iae["c_traces"], iae["c_iae_only"] = c_tr["iae"], c_iae["iae"]
    t = {k: [] for k in ("c_run", "c_loop", "c_iae_only_loop", "h_run", "h_loop", "hf_run", "hf_loop")}
    paired = {k: [] for k in ("h_run", "h_loop", "hf_run", "hf_loop")}
    for _ in range(rounds):
        d = run_c(exe, stdin_tr)
        c_run, c_loop = d["times_s"][1:], d["loop_times_s"][1:]  # the first internal repeat is the warm-up
        t["c_run"] += c_run
        t["c_loop"] += c_loop
        t["c_iae_only_loop"] += run_c(exe, stdin_iae)["loop_times_s"][1:]
        for key, spec in (("h", None), ("hf", False)):
            gc.collect()
            t0 = time.perf_counter()
            r = hosmc_run(name, specialize=spec)
            t[f"{key}_run"].append(time.perf_counter() - t0)
            t[f"{key}_loop"].append(r.wall_time_s)
            del r
            paired[f"{key}_run"].append(t[f"{key}_run"][-1] / statistics.median(c_run))
            paired[f"{key}_loop"].append(t[f"{key}_loop"][-1] / statistics.median(c_loop))
    s = {k: summary(v) for k, v in t.items()}
    diffs = [abs(a - b) for k in iae for a, b in zip(iae[k], iae["default"], strict=True)]
    out.update(
        {
            "first_call_s": first,
            "iae": iae,
            "iae_hex": {k: [float(v).hex() for v in vs] for k, vs in iae.items()},
            "iae_max_abs_diff": max(diffs),
            "iae_match": max(diffs) <= IAE_TOL,
            "iae_bit_identical": all(iae[k] == iae["default"] for k in iae),
            "q_final_bit_identical": [float.fromhex(h) for h in c_tr["q_final_hex"]] == q_final,
            "ratio_to_c": statistics.median(paired["h_run"]),
            "ratio_to_c_first_class": statistics.median(paired["hf_run"]),
            "ratio_loop_to_c_loop": statistics.median(paired["h_loop"]),
            "ratio_loop_to_c_loop_first_class": statistics.median(paired["hf_loop"]),
            "ratio_of_minima": {
                "run": s["h_run"]["min"] / s["c_run"]["min"],
                "run_first_class": s["hf_run"]["min"] / s["c_run"]["min"],
            },
            "paired_ratios": {k: summary(v) for k, v in paired.items()},
            "ns_per_step": {k: 1e9 * v["median"] / setup.n_steps for k, v in s.items()},
            "rounds": rounds,
            "timings": s,
        }
    )
    return out


def c_share(exe: Path, name: str, rounds: int, T: float = T_FULL, Ts: float = TS) -> dict[str, Any]:
    """hosmc's share of the C ceiling under one law, measured directly: C's run time over hosmc's in
    interleaved rounds of the C reference and hosmc's default and first-class loops
    (:func:`benchmarks.common.c_share_paired`, the method of the peers' section)."""
    setup = setup_of(name, T, Ts)
    return c_share_paired(
        lambda repeats: run_c(exe, c_input(setup, "traces", repeats))["times_s"],
        {"default": lambda: hosmc_run(name, T, Ts), "first_class": lambda: hosmc_run(name, T, Ts, False)},
        rounds,
    )


def _opensmc_case(exe: Path, name: str, reps: int, share_rounds: int) -> dict[str, Any]:
    """One law: OpenSMC's run against hosmc's and C's right after it (paired), the trajectories, and hosmc's
    share of the C ceiling measured directly (:func:`c_share`)."""
    ref = hosmc_run(name)
    assert ref.ok, ref.status
    peer = opensmc_run(name)
    stdin = c_input(setup_of(name), "traces", 3)
    ts, hs, hfs, cs = [], [], [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        opensmc_run(name)
        ts.append(time.perf_counter() - t0)
        for spec, acc in ((None, hs), (False, hfs)):
            rr = []
            for _ in range(3):
                t0 = time.perf_counter()
                hosmc_run(name, specialize=spec)
                rr.append(time.perf_counter() - t0)
            acc.append(statistics.median(rr))
        cs.append(statistics.median(run_c(exe, stdin)["times_s"][1:]))
    share = c_share(exe, name, share_rounds)
    sp = {
        "default": [a / b for a, b in zip(ts, hs, strict=True)],
        "first_class": [a / b for a, b in zip(ts, hfs, strict=True)],
        "c_reference": [a / b for a, b in zip(ts, cs, strict=True)],
    }
    return {
        "law": name,
        "times": {"opensmc": summary(ts), "hosmc": summary(hs), "hosmc_first_class": summary(hfs),
                  "c_reference": summary(cs)},  # fmt: skip
        "speedup_vs_opensmc": statistics.median(sp["default"]),
        "speedup_first_class_vs_opensmc": statistics.median(sp["first_class"]),
        "ceiling_vs_opensmc": statistics.median(sp["c_reference"]),
        # OpenSMC's speed as a fraction of the C loop's (1 = at the ceiling)
        "opensmc_fraction_of_c": statistics.median(1.0 / v for v in sp["c_reference"]),
        "paired_speedups": sp,
        # C's time over hosmc's (1 = as fast as C), measured directly; the same ratio from the speed-ups over
        # OpenSMC, (OpenSMC / hosmc) / (OpenSMC / C), is kept beside it (OpenSMC's few runs enter it twice)
        "c_share_paired": share,
        "share_of_c_ceiling": share["default"],
        "share_of_c_ceiling_first_class": share["first_class"],
        "share_of_c_ceiling_by_opensmc": statistics.median(sp["default"]) / statistics.median(sp["c_reference"]),
        "share_of_c_ceiling_first_class_by_opensmc": (statistics.median(sp["first_class"])
                                                      / statistics.median(sp["c_reference"])),
        "agreement": agreement(ref, peer),
        "c_reference_iae_equal": run_c(exe, stdin)["iae"] == iae_per_joint(ref),
    }


def worst_share(cases: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The worst law's share of the C ceiling, per loop (the target's figure), and that law."""
    out: dict[str, Any] = {}
    for key in ("share_of_c_ceiling", "share_of_c_ceiling_first_class"):
        law = min(cases, key=lambda k: cases[k][key])
        out[key], out[f"{key}_law"] = cases[law][key], law
    return out


DYNAMICS_CALLS = 1_000_000
BATCH_RUNS, BATCH_RUNS_QUICK = 10_000, 400


def _dynamics_cost(exe: Path, repeats: int) -> dict[str, Any]:
    """ns per evaluation of the arm's dynamics (M, h, B, LU, F and G) in hosmc's kernel and in C."""
    setup = setup_of("smc")
    ours = dynamics_ns(setup.plant, setup.x0, setup.t0, DYNAMICS_CALLS, repeats)
    c = run_c(exe, c_input(setup, "dynamics", repeats))
    h, cc = summary(ours), summary(c["ns_per_call"])
    return {"calls": DYNAMICS_CALLS, "hosmc_ns": h, "c_ns": cc, "ratio": h["median"] / cc["median"],
            "per_sample": 5 * setup.n_sub}  # fmt: skip


def make_batch_setups(n: int, seed: int = 2022) -> list:
    """``n`` Monte Carlo runs of the arm under APID-TOSMC: true link masses within +-20 % of nominal and the
    initial joint angles within +-0.1 rad (seeded; the nominal model keeps the defaults)."""
    from hosmc import arm as hosmc_arm
    from hosmc.vector_loop import prepare_vector

    rng = np.random.default_rng(seed)
    base = hosmc_arm.ArmParams()
    law = laws("apid_tosmc")
    kw = run_kwargs()
    out = []
    for _ in range(n):
        m1, m2 = (float(v) for v in rng.uniform(0.8, 1.2, 2) * (base.m1, base.m2))
        q0 = tuple(float(v) for v in rng.uniform(-0.1, 0.1, 2))
        plant = hosmc_arm.two_link_arm(params=dataclasses.replace(base, m1=m1, m2=m2), nominal=base)
        out.append(prepare_vector(plant, law, **{**kw, "x0": (q0, (0.0, 0.0))}))
    return out


def batch_child(runs: int, workers: int, repeats: int) -> dict[str, Any]:
    """One batch configuration of :func:`make_batch_setups` in this (fresh) process
    (:func:`benchmarks.common.batch_child`)."""
    return common_batch_child(make_batch_setups, runs, workers, repeats)


def _batch(quick: bool) -> dict[str, Any]:
    """Throughput of ``hosmc.batch.run_batch`` on arm runs on one core and on all, each in a fresh process
    (:func:`benchmarks.common.batch_scaling`); when ``run_batch`` refuses a vector-loop run, that is the result."""
    import hosmc.batch as hb

    try:
        hb.run_batch([setup_of("smc", T=0.01)], workers=1)
    except Exception as exc:  # noqa: BLE001 - any refusal is the finding, recorded with its message
        return {"supported": False,
                "status": f"not supported: hosmc.batch.run_batch refuses a vector-loop run ({type(exc).__name__}: "
                          f"{str(exc).splitlines()[0][:160]})"}  # fmt: skip
    runs = BATCH_RUNS_QUICK if quick else BATCH_RUNS
    note = f"quick mode: {runs:,} runs (the full suite runs {BATCH_RUNS:,})" if quick else None
    return batch_scaling("arm", runs, 1 if quick else 2, note)


def main(quick: bool) -> dict[str, Any]:
    import opensmc  # noqa: F401 - import costs out of any timing

    import hosmc  # noqa: F401

    rounds = 5 if quick else 15
    reps = 2 if quick else 5
    workdir = Path(tempfile.mkdtemp(prefix="hosmc-bench-arm-"))
    try:
        exe, _ = compile_reference(workdir)
        out: dict[str, Any] = {
            "scenario": __doc__.split("\n\n")[1].replace("\n", " "),
            "c_compile_command": " ".join(["cc", *C_FLAGS, "-o", "arm_ref", "arm_ref.c", "-lm"]),
            "same_arm_as_opensmc": same_arm(),
            "laws": {},
            "opensmc": {},
        }
        for name in ("apid_tosmc", "smc"):
            out["laws"][name] = _c_vs_hosmc(exe, name, rounds if name == "apid_tosmc" else max(3, rounds // 3))
        for name in ("apid_tosmc", "smc", "smc_sat"):
            out["opensmc"][name] = _opensmc_case(exe, name, reps, rounds)
        out["dynamics"] = _dynamics_cost(exe, 3 if quick else 7)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    out["batch"] = _batch(quick)
    head, peer = out["laws"]["apid_tosmc"], out["opensmc"]["apid_tosmc"]
    out.update(
        {
            "ratio_to_c": head["ratio_to_c"],
            "ratio_to_c_first_class": head["ratio_to_c_first_class"],
            "iae_match": all(v["iae_match"] for v in out["laws"].values()),
            "iae_bit_identical": all(v["iae_bit_identical"] for v in out["laws"].values()),
            "speedup_vs_opensmc": peer["speedup_vs_opensmc"],
            "speedup_first_class_vs_opensmc": peer["speedup_first_class_vs_opensmc"],
            "ceiling_vs_opensmc": peer["ceiling_vs_opensmc"],
            "opensmc_fraction_of_c": peer["opensmc_fraction_of_c"],
            **worst_share(out["opensmc"]),
            "note": f"quick mode: {rounds} rounds, {reps} OpenSMC repeats" if quick else None,
        }
    )
    if not out["iae_match"]:
        out["status"] = "IAE mismatch: the C reference does not do the same work"
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--batch-child", nargs=3, type=int, metavar=("RUNS", "WORKERS", "REPEATS"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    emit(batch_child(*a.batch_child) if a.batch_child else main(a.quick))
