"""The overhead crane under the three hierarchical sliding-mode laws, in hosmc and in OpenSMC, side by side.

The benchmark of OpenSMC's ``examples/example_benchmark_crane.m``: the single-pendulum crane of Qian and Yi
(M = 37.32 kg, m = 5 kg, l = 1.05 m, g = 9.81 m/s^2) from rest at ``x = 0``, ``theta = 0``, the trolley to
``x_d = 2 m`` with ``theta_d = 0``; ``dt = 1e-4`` (hosmc: ``Ts = 1e-4``, one RK4 step per sample, ideal sensor
and actuator, no force limit); T = 8 s (OpenSMC's script) and 15 s (its paper); the gains of its script
(aggregated c1 = 0.7, c2 = 8.2, alpha = -2.3, kappa = 3, eta = 0.1; incremental c1 = 0.85, c2 = 3.6, c3 = 0.4,
kappa = 0.3, eta = 0.02; combining c = 0.242, alpha = 0.487, kappa = 1, eta = 0.05); nominal, and with its
disturbance ``d(t) = 5 sin(2 pi 0.5 t)``.

* **hosmc**: :func:`hosmc.simulate` on :func:`hosmc.crane.overhead_crane` with the laws of
  :mod:`hosmc.controllers.hierarchical` (their defaults are these gains).
* **C**: ``crane_ref.c``, the same closed loop written in C from the equations (the crane's ``M, h, B`` solved
  by a 2x2 elimination with pivoting, the three laws, RK4, ZOH), compiled here with ``cc -O3
  -ffp-contract=off``; its trajectory must be hosmc's bit for bit (checked every run, and in
  ``tests/test_bench_crane.py``), which makes it the same work: the floor of any implementation, and OpenSMC's
  time over C's the ceiling of any speed-up over OpenSMC.
* **OpenSMC** (``opensmc`` on PyPI, 2.0.0): its ``Simulator(dt, T, method="rk4")`` and its Python HSMC classes
  (``opensmc.controllers.hsmc``, ``u_max = inf``: its default clip at 50 N is not in the MATLAB benchmark)
  on a subclass of its ``SinglePendulumCrane`` (:class:`PeerCrane`) that adds two things the peer lacks:
  ``get_fb`` (the HSMC classes call ``plant.get_fb(x)`` and, when the plant has none, silently use a crane
  with M = 1, m = 0.8, l = 0.305; the crane has only ``get_dynamics_components``, which returns
  ``(f1, b1, f2, b2)`` where ``get_fb`` returns ``(f1, f2, b1, b2)``), and a ``dynamics`` that takes the
  shape-(1,) control array the simulator passes (its own calls ``float(u)``, an error under NumPy 2).

The disturbance. OpenSMC's MATLAB simulator adds ``d(t_k)`` (held over the RK4 step) to EVERY state
derivative of ``(x, x', theta, theta')`` (``xdot = f(x, u) + d`` with ``d = 5 sin(pi t) (1, 1, 1, 1)``): the
kinematic rows ``x' = v + d``, ``theta' = omega + d`` too. Its Python crane adds its ``d`` to the force
instead (``u + d``). hosmc's plant is ``q'' = F + G (u + d_u) + rho``: ``d_u`` is the Python semantics exactly
(except that hosmc evaluates a smooth disturbance at the RK4 stages where OpenSMC holds ``d(t_k)``); ``rho =
(d, d)`` is the acceleration half of the MATLAB one; its kinematic half is outside hosmc's plant class (a
velocity that is not the derivative of the position). Cases run: ``nominal``; ``force`` (``d`` on the force,
both tools); ``matlab`` (OpenSMC with MATLAB's every-derivative disturbance, and hosmc with its acceleration
half ``rho``, which is not the same plant: the difference is reported, not asserted).

Speed: the script's nominal 8 s run in C, hosmc's two loops and OpenSMC in interleaved rounds; the plant kernel's
cost in hosmc and in C; and the throughput of a 10,000-draw study (the load's mass, the rope's length and the
trolley's friction drawn; :func:`make_batch_setups`) through :func:`hosmc.batch.run_batch` on one core and all.

The table uses OpenSMC's MATLAB metric definitions (``+benchmark/Metrics.m``), restated once in
:func:`hosmc.suites.crane_metrics.matlab_metrics` (the underactuated report uses the same), on both tools'
trajectories.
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

# CONFIGS (the script's and the published table's gain sets), METRICS and PUBLISHED re-exported
from hosmc.suites.crane_metrics import CONFIGS, METRICS, PUBLISHED, matlab_metrics, opensmc_layout  # noqa: F401

from .common import BENCH_DIR, batch_child, batch_scaling, c_share_paired, dynamics_ns, emit, interleaved, summary
from .single import C_FLAGS

CRANE = {"M": 37.32, "m": 5.0, "l": 1.05, "g": 9.81}  # Qian and Yi's crane [kg, kg, m, m/s^2]
TS = 1e-4
T_SCRIPT, T_PAPER = 8.0, 15.0
X_TARGET = 2.0  # [m]
D_AMP, D_FREQ = 5.0, 0.5  # MATLAB utils.disturbances.sinusoidal(5.0, 0.5, 4): 5 sin(2 pi 0.5 t)
LAWS = ("aggregated_hsmc", "incremental_hsmc", "combining_hsmc")
PEER_CLASS = {"aggregated_hsmc": "AggregatedHSMC", "incremental_hsmc": "IncrementalHSMC",
              "combining_hsmc": "CombiningHSMC"}  # fmt: skip
CASES = ("nominal", "force", "matlab")


def disturbance(t: float) -> float:
    """OpenSMC's sinusoidal disturbance ``5 sin(2 pi 0.5 t)``."""
    return D_AMP * math.sin(2.0 * math.pi * D_FREQ * t)


def window(run: dict[str, np.ndarray], T: float) -> dict[str, np.ndarray]:
    """The samples of ``run`` at ``t <= T`` (a run of 15 s holds the run of 8 s: the same start, the same law)."""
    keep = run["t"] <= T + 0.5 * TS
    return {k: (v[..., keep] if k in ("x", "xref") else v[keep]) for k, v in run.items()}


# -- hosmc ---------------------------------------------------------------------------------------------------
def crane_plant() -> Any:
    """hosmc's overhead crane with the benchmark's parameters."""
    from hosmc.crane import overhead_crane

    return overhead_crane(**CRANE)


def law_of(name: str, config: str = "script") -> Any:
    """hosmc's law ``name`` with the gains of ``config`` (:data:`CONFIGS`; "script": its defaults)."""
    from hosmc.controllers import get_controller

    return get_controller(name)(**CONFIGS[config]["gains"][name])


def hosmc_kwargs(name: str, case: str, T: float, config: str = "script") -> dict[str, Any]:
    """Keyword arguments of :func:`hosmc.simulate` for one law, case and configuration."""
    import hosmc

    d = hosmc.Signal(sines=(hosmc.Sine(D_AMP, 2.0 * math.pi * D_FREQ),))
    kw: dict[str, Any] = {"x0": ((0.0, 0.0), (0.0, 0.0)), "T": T, "Ts": TS, "n_sub": 1,
                          "reference": (hosmc.Signal(offset=X_TARGET), hosmc.Signal())}  # fmt: skip
    if case == "force":
        kw["d_u"] = (d,)
    elif case == "matlab":
        kw["rho"] = (d, d)
    u_max = CONFIGS[config]["u_max"][name]
    if math.isfinite(u_max):  # OpenSMC clips inside its law; an actuator clip applies the same force
        kw["actuator"] = (hosmc.Actuator(u_max=u_max),)
    return kw


def hosmc_run(name: str, case: str, T: float, config: str = "script", specialize: bool | None = None) -> Any:
    """hosmc's run of law ``name`` on the crane (``specialize``: None the default loop, specialised to this plant
    and law and cached on disk; False the first-class loop)."""
    import hosmc

    return hosmc.simulate(crane_plant(), law_of(name, config), specialize=specialize,
                          **hosmc_kwargs(name, case, T, config))  # fmt: skip


def hosmc_arrays(r: Any) -> dict[str, np.ndarray]:
    """A hosmc result in OpenSMC's layout (:func:`hosmc.suites.crane_metrics.opensmc_layout`)."""
    return opensmc_layout(r)


# -- OpenSMC -------------------------------------------------------------------------------------------------
def peer_crane(mode: str = "none") -> Any:
    """OpenSMC's ``SinglePendulumCrane`` with the benchmark's parameters, ``get_fb`` and a ``dynamics`` that
    accepts the simulator's arrays; ``mode`` says where the simulator's disturbance vector ``d`` goes:
    ``"none"``, ``"force"`` (``d[0]`` on the force: OpenSMC's Python crane) or ``"matlab"`` (``d`` added to
    every state derivative: OpenSMC's MATLAB crane)."""
    from opensmc.plants.crane import SinglePendulumCrane

    class PeerCrane(SinglePendulumCrane):
        def get_fb(self, x: np.ndarray) -> tuple[float, float, float, float]:
            f1, b1, f2, b2 = self.get_dynamics_components(x)
            return f1, f2, b1, b2

        def dynamics(self, t: float, x: np.ndarray, u: Any, d: Any = None) -> np.ndarray:
            u0 = float(np.ravel(u)[0])
            if mode == "force":
                return super().dynamics(t, x, u0, float(np.ravel(d)[0]))
            out = super().dynamics(t, x, u0, 0.0)
            return out + np.asarray(d, dtype=float) if mode == "matlab" else out

    return PeerCrane(M=CRANE["M"], m=CRANE["m"], l=CRANE["l"], g=CRANE["g"])


def peer_law(name: str, config: str = "script") -> Any:
    """OpenSMC's Python HSMC class for ``name`` with the gains of ``config`` (the same as hosmc's) and its clip
    (``u_max``; ``inf`` for none)."""
    from opensmc.controllers import hsmc

    gains = {k: v for k, v in dataclasses.asdict(law_of(name, config)).items() if k != "discretization"}
    return getattr(hsmc, PEER_CLASS[name])(**gains, u_max=CONFIGS[config]["u_max"][name])


def opensmc_run(name: str, case: str, T: float, config: str = "script") -> dict[str, np.ndarray]:
    """OpenSMC's run (its ``Simulator``, RK4, ``d(t_k)`` and ``u_k`` held over each step)."""
    from opensmc.simulator import Simulator

    mode = "none" if case == "nominal" else case
    dist = (lambda t: np.zeros(4)) if case == "nominal" else (lambda t: np.full(4, disturbance(t)))
    ref = np.array([X_TARGET, 0.0, 0.0, 0.0])
    res = Simulator(dt=TS, T=T, method="rk4").run(peer_law(name, config), peer_crane(mode), ref_fn=lambda t: ref,
                                                  dist_fn=dist, x0=np.zeros(4))  # fmt: skip
    return {"t": res["t"], "x": res["x"].T.copy(), "u": res["u"][:, 0].copy(), "xref": res["xref"].T.copy()}


# -- C -------------------------------------------------------------------------------------------------------
C_SOURCE = BENCH_DIR / "crane_ref.c"
#: The crane's parameters the C program reads, in the positions it reads them (re-ordered by name here, so that
#: hosmc's field order is free to change).
C_CRANE_PARAMS = ("M", "m", "l", "g", "b_x", "x_max")
#: Each law's gains in the order the C program reads them (it implements the explicit sign law only).
C_GAINS = {"aggregated_hsmc": ("c1", "c2", "alpha", "kappa", "eta"),
           "incremental_hsmc": ("c1", "c2", "c3", "kappa", "eta"),
           "combining_hsmc": ("c", "alpha", "kappa", "eta")}  # fmt: skip


def compile_reference(workdir: Path) -> tuple[Path, list[str]]:
    """Compile ``crane_ref.c`` with the system ``cc`` (``-O3 -ffp-contract=off``, as the other references)."""
    from .single import compile_reference as compile_c

    return compile_c(workdir, C_SOURCE)


def setup_of(name: str, case: str = "nominal", T: float = T_SCRIPT, config: str = "script") -> Any:
    """The prepared hosmc run of law ``name`` (:func:`hosmc.vector_loop.prepare_vector`): what the C program is
    fed, and what :func:`hosmc_run` runs."""
    from hosmc.vector_loop import prepare_vector

    return prepare_vector(crane_plant(), law_of(name, config), **hosmc_kwargs(name, case, T, config))


def c_input(setup: Any, mode: str, repeats: int, path: Path | None = None) -> str:
    """The C program's stdin for a prepared crane run, every number as a C99 hex float; refuses what the C
    reference does not implement (it would not be the same run): another plant or law, a sensor, actuator or
    estimator that is not ideal, the implicit sign law."""
    from hosmc.realism import Actuator, Estimator, Sensor

    plant, law = setup.plant, setup.laws[0]
    if plant.name != "overhead_crane":
        raise ValueError(f"the C reference implements the overhead crane only, not plant '{plant.name}'")
    if law.NAME not in C_GAINS or law.discretization != "explicit":
        raise ValueError(f"the C reference implements {', '.join(C_GAINS)} with the explicit sign law only")
    ideal = (
        all(np.array_equal(a.pack(), Actuator().pack(), equal_nan=True) for a in setup.actuators)
        and all(np.array_equal(s.pack(), Sensor().pack()) for s in setup.sensors)
        and all(np.array_equal(e.pack(), Estimator().pack()) for e in setup.estimators)
    )
    if not ideal:
        raise ValueError("the crane's C reference implements the ideal sensor and actuator only")
    hx = float.hex
    toks = [mode, str(repeats), law.NAME]
    toks += [hx(float(v)) for v in (*setup.x0[0], *setup.x0[1], setup.t0, setup.Ts)]
    toks += [str(setup.n_steps), str(setup.n_sub), hx(float(setup.blowup))]

    def arr(values: Any) -> None:
        values = [float(v) for v in values]
        toks.extend([str(len(values)), *(hx(v) for v in values)])

    arr(getattr(plant.params, k) for k in C_CRANE_PARAMS)
    arr(getattr(plant.nominal, k) for k in C_CRANE_PARAMS)
    arr(getattr(law, k) for k in C_GAINS[law.NAME])
    for sig in (*setup.references, *setup.rho, *setup.d_u):
        arr(sig.pack())
    toks.append("-" if path is None else str(path))
    return " ".join(toks)


def run_c(exe: Path, stdin: str) -> dict[str, Any]:
    """Run the C reference once (it repeats internally) and parse its JSON line."""
    from .single import run_c as run_program

    return run_program(exe, stdin)


def c_traces(exe: Path, setup: Any) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The C program's run of ``setup`` (one repeat, traces mode) and its trajectory: ``q`` (samples, 2),
    ``q_dot`` (samples, 2) and ``u`` (samples,) [m, rad; m/s, rad/s; N]."""
    with tempfile.TemporaryDirectory(prefix="hosmc-crane-c-") as d:
        path = Path(d) / "traces.f64"
        out = run_c(exe, c_input(setup, "traces", 1, path))
        raw = np.fromfile(path, dtype=np.float64)
    n = int(out["n_recorded"])
    if raw.shape != (5 * n,):
        raise RuntimeError(f"crane_ref wrote {raw.shape[0]} numbers for {n} samples (expected {5 * n})")
    return out, {"q": raw[: 2 * n].reshape(n, 2), "q_dot": raw[2 * n : 4 * n].reshape(n, 2), "u": raw[4 * n :]}


def c_agreement(r: Any, c_out: dict[str, Any], c_tr: dict[str, np.ndarray]) -> dict[str, Any]:
    """hosmc's run ``r`` against the C program's, sample by sample: the same number of samples and status, the
    max ``|dq|``, ``|dq'|``, ``|du|`` over the run, bit identity, and each axis' IAE in both."""
    from hosmc.metrics import iae

    q, qd, u = np.asarray(r["q"]), np.asarray(r["q_dot"]), np.asarray(r["u"])[:, 0]
    n = min(len(q), len(c_tr["q"]))
    dq = np.abs(c_tr["q"][:n] - q[:n])
    dv = np.abs(c_tr["q_dot"][:n] - qd[:n])
    du = np.abs(c_tr["u"][:n] - u[:n])
    same = (c_tr["q"][:n] == q[:n]).all() and (c_tr["q_dot"][:n] == qd[:n]).all() and (c_tr["u"][:n] == u[:n]).all()
    e = np.asarray(r["e"])
    iae_h = [float(iae(r.t, e[:, i])) for i in range(2)]
    return {
        "samples_hosmc": len(q),
        "samples_c": len(c_tr["q"]),
        "status_hosmc": str(r.status),
        "status_c": int(c_out["status"]),
        "bit_identical": bool(same) and len(q) == len(c_tr["q"]),
        "max_abs_dq": [float(v) for v in dq.max(axis=0)],
        "max_abs_dq_dot": [float(v) for v in dv.max(axis=0)],
        "max_abs_du": float(du.max()),
        "iae_hosmc": iae_h,
        "iae_c": [float(v) for v in c_out["iae"]],
        "iae_max_abs_diff": max(abs(a - b) for a, b in zip(iae_h, c_out["iae"], strict=True)),
    }


# -- comparison ----------------------------------------------------------------------------------------------
def agreement(h: dict[str, np.ndarray], p: dict[str, np.ndarray]) -> dict[str, Any]:
    """Sample by sample: max ``|dx|``, ``|dtheta|`` (and the rates, ``|du|``) over the common samples, where
    the first difference is, and how the position difference grows (max ``|dx|`` up to 1 s, 2 s, 4 s, 8 s)."""
    n = min(len(h["t"]), len(p["t"]))
    dt_max = float(np.max(np.abs(h["t"][:n] - p["t"][:n])))
    dx = np.abs(h["x"][:, :n] - p["x"][:, :n])
    du = np.abs(h["u"][:n] - p["u"][:n])
    diff = np.any(dx > 0.0, axis=0)
    first = int(np.argmax(diff)) if np.any(diff) else None
    t = h["t"][:n]
    growth = {f"{T:g}": float(np.max(dx[0, t <= T])) for T in (0.01, 0.1, 1.0, 2.0, 4.0, 8.0, 15.0) if T <= t[-1] + TS}
    return {
        "samples": n,
        "max_abs_dt": dt_max,
        "bit_identical": first is None,
        "max_abs_dx": float(dx[0].max()),
        "max_abs_dx_dot": float(dx[1].max()),
        "max_abs_dtheta": float(dx[2].max()),
        "max_abs_dtheta_dot": float(dx[3].max()),
        "max_abs_du": float(du.max()),
        "first_differing_sample_t": None if first is None else float(t[first]),
        "max_abs_dx_up_to_t": growth,
    }


def _json(m: dict[str, float]) -> dict[str, float | str]:
    """Metrics for results.json: MATLAB's ``Inf`` (a run that ends unsettled) as the string ``"inf"``."""
    return {k: "inf" if v == math.inf else v for k, v in m.items()}


def _timed(fn: Any) -> tuple[float, Any]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


# -- speed ---------------------------------------------------------------------------------------------------
def _speed(exe: Path, name: str, rounds: int) -> dict[str, Any]:
    """The script's nominal 8 s run of law ``name`` in C, hosmc's two loops and OpenSMC, in interleaved rounds
    (:func:`benchmarks.common.interleaved`; one warm-up round that also compiles hosmc's loops), and the C
    program's trajectory against hosmc's. Per round: hosmc's time over OpenSMC's (the speed ratio), OpenSMC's
    over C's (the ceiling: the speed-up of the C loop) and C's over hosmc's (hosmc's share of the ceiling,
    ``(OpenSMC / hosmc) / (OpenSMC / C)``); medians over the rounds. C's figure in a round is the median of its
    internal repeats after the first (its warm-up); its "run" is trace allocation + loop, hosmc's
    ``simulate()`` end to end."""
    setup = setup_of(name)
    r = hosmc_run(name, "nominal", T_SCRIPT)
    c_out, c_tr = c_traces(exe, setup)
    same = c_agreement(r, c_out, c_tr)
    del r, c_tr
    stdin, stdin_iae = c_input(setup, "traces", 4), c_input(setup, "iae", 4)
    loops: dict[str, list[float]] = {"c_reference": [], "c_iae_only": [], "hosmc": [], "hosmc_first_class": []}

    def c_run(stdin: str, key: str) -> float:
        d = run_c(exe, stdin)
        loops[key].append(statistics.median(d["loop_times_s"][1:]))
        return statistics.median(d["times_s"][1:])

    def h_run(spec: bool | None, key: str) -> float:
        gc.collect()  # a collection the earlier calls left pending is not charged to this one
        t0 = time.perf_counter()
        res = hosmc_run(name, "nominal", T_SCRIPT, specialize=spec)
        wall = time.perf_counter() - t0
        loops[key].append(res.wall_time_s)
        return wall

    times = interleaved({
        "c_reference": lambda: c_run(stdin, "c_reference"),
        "c_iae_only": lambda: c_run(stdin_iae, "c_iae_only"),
        "hosmc": lambda: h_run(None, "hosmc"),
        "hosmc_first_class": lambda: h_run(False, "hosmc_first_class"),
        "opensmc": lambda: _none(opensmc_run(name, "nominal", T_SCRIPT)),
    }, rounds)  # fmt: skip
    loops = {k: v[1:] for k, v in loops.items()}  # the warm-up round's entries
    p, c, h, hf = times["opensmc"], times["c_reference"], times["hosmc"], times["hosmc_first_class"]

    def med(a: list[float], b: list[float]) -> float:
        return statistics.median(x / y for x, y in zip(a, b, strict=True))

    steps = setup.n_steps
    # hosmc's share of the C ceiling, the target's figure: C's time over hosmc's in rounds of the two alone (the
    # method of the peers' and the arm's sections); the interleaved rounds' figure is kept beside it
    paired = c_share_paired(
        lambda repeats: run_c(exe, c_input(setup, "traces", repeats))["times_s"],
        {"default": lambda: hosmc_run(name, "nominal", T_SCRIPT),
         "first_class": lambda: hosmc_run(name, "nominal", T_SCRIPT, specialize=False)},
        rounds,
    )  # fmt: skip
    return {
        "steps": steps, "rounds": rounds,
        "opensmc": summary(p), "c_reference": summary(c), "hosmc": summary(h), "hosmc_first_class": summary(hf),
        "c_reference_loop": summary(loops["c_reference"]), "c_iae_only_loop": summary(loops["c_iae_only"]),
        "hosmc_loop": summary(loops["hosmc"]), "hosmc_first_class_loop": summary(loops["hosmc_first_class"]),
        "ns_per_step": {k: 1e9 * statistics.median(v) / steps for k, v in (*times.items(), *(
            (f"{k}_loop", v) for k, v in loops.items()))},
        "ratio_hosmc_to_opensmc": med(h, p), "ratio_first_class_to_opensmc": med(hf, p),
        "speedup_vs_opensmc": med(p, h), "speedup_first_class_vs_opensmc": med(p, hf),
        "ceiling_vs_opensmc": med(p, c),
        "c_share_paired": paired,
        "share_of_c_ceiling": paired["default"], "share_of_c_ceiling_first_class": paired["first_class"],
        "share_of_c_ceiling_interleaved": med(c, h), "share_of_c_ceiling_first_class_interleaved": med(c, hf),
        "share_of_c_loop": med(loops["c_reference"], loops["hosmc"]),
        "share_of_c_loop_first_class": med(loops["c_reference"], loops["hosmc_first_class"]),
        "c_agreement": same,
    }  # fmt: skip


def _none(_: Any) -> None:
    """Discard a result (:func:`benchmarks.common.interleaved` then times the call)."""


DYNAMICS_CALLS = 1_000_000


def _dynamics_cost(exe: Path, repeats: int) -> dict[str, Any]:
    """ns per evaluation of the crane's dynamics (``M, h, B``, the solve, ``F`` and ``G``) in hosmc's kernel and
    in C (:func:`benchmarks.common.dynamics_ns`; five evaluations a sample)."""
    setup = setup_of("aggregated_hsmc")
    ours = dynamics_ns(setup.plant, setup.x0, setup.t0, DYNAMICS_CALLS, repeats)
    c = run_c(exe, c_input(setup, "dynamics", repeats))
    h, cc = summary(ours), summary(c["ns_per_call"])
    return {"calls": DYNAMICS_CALLS, "hosmc_ns": h, "c_ns": cc, "ratio": h["median"] / cc["median"],
            "per_sample": 1 + 4 * setup.n_sub}  # fmt: skip


# -- batch ---------------------------------------------------------------------------------------------------
BATCH_RUNS, BATCH_RUNS_QUICK = 10_000, 400
BATCH_LAW = "aggregated_hsmc"
BATCH_T, BATCH_TS = 8.0, 1e-3  # the script's horizon; a coarser sample time than the single runs' 1e-4
#: The spread of the draws, uniform: the load's mass and the rope's length relative to the nominal crane's, and
#: the trolley's viscous friction [N s/m] (the nominal model the law uses has none).
BATCH_SPREAD = {"m": (0.8, 1.2), "l": (0.8, 1.2), "b_x": (0.0, 5.0)}


def make_batch_setups(n: int, seed: int = 2022) -> list:
    """``n`` draws of the crane's step to 2 m under the aggregated law (the script's gains) on a true crane with
    the load's mass, the rope's length and the trolley's friction drawn from :data:`BATCH_SPREAD` (seeded); the
    law's nominal model is Qian and Yi's crane."""
    from hosmc.crane import CraneParams, overhead_crane
    from hosmc.vector_loop import prepare_vector

    rng = np.random.default_rng(seed)
    base = CraneParams(**CRANE)
    law = law_of(BATCH_LAW)
    kw = {**hosmc_kwargs(BATCH_LAW, "nominal", BATCH_T), "Ts": BATCH_TS}
    out = []
    for _ in range(n):
        (m_lo, m_hi), (l_lo, l_hi), (b_lo, b_hi) = BATCH_SPREAD["m"], BATCH_SPREAD["l"], BATCH_SPREAD["b_x"]
        true = dataclasses.replace(base, m=base.m * float(rng.uniform(m_lo, m_hi)),
                                   l=base.l * float(rng.uniform(l_lo, l_hi)), b_x=float(rng.uniform(b_lo, b_hi)))
        out.append(prepare_vector(overhead_crane(params=true, nominal=base), law, **kw))
    return out


#: (configuration, case) pairs run: the script's gains in every case, the paper's nominal.
RUNS = (("script", "nominal"), ("script", "force"), ("script", "matlab"), ("paper", "nominal"))


def main(quick: bool) -> dict[str, Any]:
    import opensmc  # noqa: F401 - import costs out of any timing

    import hosmc  # noqa: F401

    T_long = T_SCRIPT if quick else T_PAPER
    horizons = (T_SCRIPT,) if quick else (T_SCRIPT, T_PAPER)
    out: dict[str, Any] = {
        "scenario": __doc__.split("\n\n")[1].replace("\n", " "),
        "published": PUBLISHED,
        "configs": CONFIGS,
        "horizons": list(horizons),
        "runs": {},
        "implicit": {},
        "speed": {},
    }
    for config, case in RUNS:
        rows: dict[str, Any] = {}
        for name in LAWS:
            r = hosmc_run(name, case, T_long, config)
            h = hosmc_arrays(r)
            p = opensmc_run(name, case, T_long, config)
            row: dict[str, Any] = {"hosmc_status": str(r.status), "hosmc_t_end": float(r.t[-1]),
                                   "agreement": agreement(h, p), "metrics": {}}  # fmt: skip
            for T in horizons:
                row["metrics"][f"{T:g}"] = {"hosmc": _json(matlab_metrics(**window(h, T))),
                                            "opensmc": _json(matlab_metrics(**window(p, T)))}  # fmt: skip
            rows[name] = row
        out["runs"][f"{config}/{case}"] = rows
    for name in LAWS:  # what OpenSMC has not: the implicit sign law (hosmc only), the script's gains, nominal
        row = {}
        for disc in ("explicit", "implicit"):
            law = law_of(name, "script")
            r = hosmc.simulate(crane_plant(), type(law)(**{**dataclasses.asdict(law), "discretization": disc}),
                               **hosmc_kwargs(name, "nominal", T_long))  # fmt: skip
            S = np.asarray(r[f"ctrl.{type(law).INFO_NAMES[2]}"])
            row[disc] = {"status": str(r.status), **_json(matlab_metrics(**hosmc_arrays(r))),
                         "max_abs_S_last_20pc": float(np.max(np.abs(S[int(0.8 * len(S)):])))}  # fmt: skip
        out["implicit"][name] = row
    workdir = Path(tempfile.mkdtemp(prefix="hosmc-bench-crane-"))
    try:
        exe, _ = compile_reference(workdir)
        out["c_compile_command"] = " ".join(["cc", *C_FLAGS, "-o", "crane_ref", "crane_ref.c", "-lm"])
        for name in LAWS:
            out["speed"][name] = _speed(exe, name, 3 if quick else 7)
        out["dynamics"] = _dynamics_cost(exe, 3 if quick else 7)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    for key in ("share_of_c_ceiling", "share_of_c_ceiling_first_class"):  # the worst law's: the target's figure
        out[key] = min(v[key] for v in out["speed"].values())
    out["c_bit_identical"] = all(v["c_agreement"]["bit_identical"] for v in out["speed"].values())
    if not out["c_bit_identical"]:
        out["status"] = "the C reference's trajectory differs from hosmc's: it is not the same work"
    runs = BATCH_RUNS_QUICK if quick else BATCH_RUNS
    note = f"quick mode: {runs:,} draws (the full suite runs {BATCH_RUNS:,})" if quick else None
    out["batch"] = {**batch_scaling("crane", runs, 1 if quick else 2, note), "law": BATCH_LAW, "T": BATCH_T,
                    "Ts": BATCH_TS, "spread": BATCH_SPREAD}  # fmt: skip
    out["note"] = "quick mode: T = 8 s only, 3 timing rounds" if quick else None
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--batch-child", nargs=3, type=int, metavar=("RUNS", "WORKERS", "REPEATS"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    emit(batch_child(make_batch_setups, *a.batch_child) if a.batch_child else main(a.quick))
