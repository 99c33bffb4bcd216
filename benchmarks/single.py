"""Item 1: one run of the paper's setpoint scenario against the limit.

APID-TOSMC on the pendulum, 10 s at Ts = 1e-4 (100,000 steps, RK4, one sub-step), in

* hosmc, the default loop (``specialize=None``: plant and controller inlined, compiled once per plant and
  controller and cached on disk);
* hosmc, the first-class loop (``specialize=False``: plant and controller as numba first-class functions,
  cached on disk; the fallback where a specialisation cannot be cached);
* ``closed_loop_ref.c``, the same closed loop in C, compiled here with the system ``cc -O3``; it must give
  the same IAE as hosmc to 1e-9 (it gives the same bits), which is what makes it the same work;
* the plain-Python path: the same hosmc code with ``HOSMC_DISABLE_JIT=1``, in a child process.

hosmc and C are timed in interleaved rounds; each ratio is the median over the rounds of the ratio within
a round (both sides under the same load). "Run" times are what a caller waits for: ``simulate()`` end
to end (validation, trace allocation, loop, result) against C's trace allocation + loop; "loop" times
are the compiled loop alone on both sides.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from .common import BENCH_DIR, emit, setpoint_kwargs, summary

C_SOURCE = BENCH_DIR / "closed_loop_ref.c"
#: No -ffast-math (IEEE results), and no fused multiply-add: numba does not contract a*b+c either, and
#: on targets whose base ISA has FMA (aarch64) cc would otherwise fuse and change the bits.
C_FLAGS = ["-O3", "-ffp-contract=off"]
IAE_TOL = 1e-9
#: The two compiled loops every scalar benchmark times side by side, as (name in the results, ``specialize``):
#: the default (``None``: specialised to the plant and controller, cached on disk) and the first-class loop.
LOOPS = (("default", None), ("first_class", False))


def compile_reference(workdir: Path, source: Path = C_SOURCE) -> tuple[Path, list[str]]:
    """Compile a C reference (default ``closed_loop_ref.c``) with the system ``cc``; return the binary and the
    command used."""
    exe = workdir / source.stem
    cmd = ["cc", *C_FLAGS, "-o", str(exe), str(source), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return exe, cmd


#: The controller parameters the C program reads, by name, in the positions it reads them: the C reference
#: is a separate implementation with its own layout, so the packed array is re-ordered by field name here
#: (hosmc's own field order is free to change). It implements the explicit sign laws only.
C_PARAMS: dict[str, tuple[str, ...]] = {
    "apid_tosmc": (
        "beta1", "beta2", "k1", "k2", "k3", "gamma_p", "gamma_i", "gamma_d", "eps", "phi", "singular", "switching",
        "k_p_hat0", "k_i_hat0", "k_d_hat0", "k_d_min", "projection", "s0", "s_dot0", "k_p_star", "k_i_star",
        "k_d_star",
    ),
    "smc": ("lam", "K", "k_s", "phi", "switching"),
    "super_twisting": ("lam", "alpha", "beta", "v0"),
}  # fmt: skip


def c_params(controller: Any) -> list[float]:
    """The packed parameters of ``controller`` in the C program's layout (:data:`C_PARAMS`)."""
    import dataclasses

    if getattr(controller, "discretization", "explicit") != "explicit":
        raise ValueError("the C reference implements the explicit sign laws only")
    packed = dict(zip((f.name for f in dataclasses.fields(controller)), controller.pack(), strict=True))
    return [float(packed[n]) for n in C_PARAMS[controller.NAME]]


def c_input(setup: Any, mode: str, repeats: int) -> str:
    """The C program's stdin for a prepared hosmc run: every number as a C99 hex float (exact)."""
    act = setup.actuator
    if getattr(setup.controller, "anti_windup", "none") != "none" and (act.u_max < math.inf or act.rate_max < math.inf):
        raise ValueError("the C reference has no anti-windup: with a limiting actuator use anti_windup = 'none'")
    a = {**setup.arrays(), "cp": c_params(setup.controller)}
    toks = [mode, str(repeats), setup.controller.NAME]
    toks += [float(v).hex() for v in (setup.x0[0], setup.x0[1], setup.t0, setup.Ts)]
    toks += [str(setup.n_steps), str(setup.n_sub), float(setup.blowup).hex()]
    for key in ("p_true", "p_nom", "cp", "ref", "rho", "du", "act", "sens"):
        toks += [str(len(a[key]))] + [float(v).hex() for v in a[key]]
    return " ".join(toks)


def run_c(exe: Path, stdin: str) -> dict[str, Any]:
    """Run the C reference once (it repeats internally) and parse its JSON line."""
    out = subprocess.run([str(exe)], input=stdin, capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def plain_child(T: float, repeats: int) -> None:
    """Child process under HOSMC_DISABLE_JIT=1: time the plain-Python path of the same scenario."""
    import hosmc

    assert not hosmc._jit.JIT_ENABLED, "plain-Python child must run with HOSMC_DISABLE_JIT=1"
    P, C = hosmc.inverted_pendulum(), hosmc.APIDTOSMC()
    hosmc.simulate(P, C, **setpoint_kwargs(T=0.01))  # first-call costs (imports, caches) out of the timing
    times, iaes = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = hosmc.simulate(P, C, **setpoint_kwargs(T=T))
        times.append(time.perf_counter() - t0)
        iaes.append(hosmc.metrics.iae(r.t, r["e"]))
    emit({"T": T, "steps": r.setup.n_steps, "times_s": times, "iae": iaes[-1], "status": r.status})


def main(quick: bool) -> dict[str, Any]:
    import hosmc

    rounds = 8 if quick else 15
    P, C = hosmc.inverted_pendulum(), hosmc.APIDTOSMC()
    kw = setpoint_kwargs()
    setup = hosmc.simulator.prepare(P, C, **kw)
    steps = setup.n_steps

    # hosmc, both compiled loops: each first call loads its machine code from the disk cache (the default's
    # specialisation for this plant and controller, the first-class loop's cfunc kernels), or compiles it
    # where the cache is cold
    results: dict[str, Any] = {}
    iae: dict[str, float] = {}
    for name, spec in LOOPS:
        t0 = time.perf_counter()
        r = hosmc.simulate(P, C, specialize=spec, **kw)
        results[f"first_call_{name}_s"] = time.perf_counter() - t0
        iae[name] = hosmc.metrics.iae(r.t, r["e"])
        del r

    # the C reference, compiled at benchmark time
    workdir = Path(tempfile.mkdtemp(prefix="hosmc-bench-"))
    try:
        exe, cmd = compile_reference(workdir)
        stdin_tr = c_input(setup, "traces", 3)
        stdin_iae = c_input(setup, "iae", 3)
        c_tr = run_c(exe, stdin_tr)
        c_iae = run_c(exe, stdin_iae)
        iae["c_traces"], iae["c_iae_only"] = c_tr["iae"], c_iae["iae"]

        # interleaved rounds: per round, the C program (3 internal repeats, the first dropped as warm-up)
        # and one simulate() call of each hosmc loop; garbage from the previous call is freed first
        t = {k: [] for k in ("c_run", "c_loop", "c_iae_only_loop", "h_run", "h_loop", "hf_run", "hf_loop")}
        paired = {k: [] for k in ("h_run", "h_loop", "hf_run", "hf_loop")}
        for _ in range(rounds):
            d = run_c(exe, stdin_tr)
            c_run, c_loop = d["times_s"][1:], d["loop_times_s"][1:]
            t["c_run"] += c_run
            t["c_loop"] += c_loop
            t["c_iae_only_loop"] += run_c(exe, stdin_iae)["loop_times_s"][1:]
            for key, spec in (("h", None), ("hf", False)):
                gc.collect()
                t0 = time.perf_counter()
                r = hosmc.simulate(P, C, specialize=spec, **kw)
                t[f"{key}_run"].append(time.perf_counter() - t0)
                t[f"{key}_loop"].append(r.wall_time_s)
                del r
                # the ratio within the round: both sides saw the same load
                paired[f"{key}_run"].append(t[f"{key}_run"][-1] / statistics.median(c_run))
                paired[f"{key}_loop"].append(t[f"{key}_loop"][-1] / statistics.median(c_loop))
    finally:
        shutil.rmtree(workdir, ignore_errors=True)

    # plain-Python path in a child (quick mode: 1 s of the 10 s horizon, scaled by the step count)
    T_plain = 1.0 if quick else 10.0
    env = dict(os.environ, HOSMC_DISABLE_JIT="1")
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks.single", "--plain-child", "--T", str(T_plain), "--repeats", "3"],
        cwd=BENCH_DIR.parent, env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    plain = json.loads(proc.stdout.strip().splitlines()[-1])
    scale = steps / plain["steps"]
    r_short = hosmc.simulate(P, C, **setpoint_kwargs(T=T_plain))
    iae_compiled_same_T = hosmc.metrics.iae(r_short.t, r_short["e"])

    s = {k: summary(v) for k, v in t.items()}
    plain_s = summary([x * scale for x in plain["times_s"]])
    med = {k: v["median"] for k, v in s.items()}
    iae_ok = all(abs(iae[k] - iae["default"]) <= IAE_TOL for k in iae)
    results.update(
        {
            "scenario": "setpoint (reconstruction §3.1): APID-TOSMC, pendulum, x0=(pi/8,0), rho=1+sin(pi t/2), "
            "1000 N x 1 ms pulse at 2.5 s; T=10 s, Ts=1e-4, RK4, n_sub=1",
            "steps": steps,
            "hosmc_s": med["h_run"],
            "hosmc_loop_s": med["h_loop"],
            "hosmc_first_class_s": med["hf_run"],
            "hosmc_first_class_loop_s": med["hf_loop"],
            "c_reference_s": med["c_run"],
            "c_reference_loop_s": med["c_loop"],
            "c_reference_iae_only_loop_s": med["c_iae_only_loop"],
            "plain_python_s": plain_s["median"],
            # ratios: median over the rounds of (hosmc / C in the same round), robust to load that drifts
            # between rounds; the ratios of the medians are kept alongside
            "ratio_to_c": statistics.median(paired["h_run"]),
            "ratio_to_c_first_class": statistics.median(paired["hf_run"]),
            "ratio_loop_to_c_loop": statistics.median(paired["h_loop"]),
            "ratio_loop_to_c_loop_first_class": statistics.median(paired["hf_loop"]),
            "ratio_of_medians": {
                "run": med["h_run"] / med["c_run"],
                "run_first_class": med["hf_run"] / med["c_run"],
                "loop": med["h_loop"] / med["c_loop"],
                "loop_first_class": med["hf_loop"] / med["c_loop"],
            },
            "paired_ratios": {k: summary(v) for k, v in paired.items()},
            # the fastest of the repeats: closest to the intrinsic cost when the load is bursty
            "ratio_of_minima": {
                "run": s["h_run"]["min"] / s["c_run"]["min"],
                "run_first_class": s["hf_run"]["min"] / s["c_run"]["min"],
                "loop": s["h_loop"]["min"] / s["c_loop"]["min"],
                "loop_first_class": s["hf_loop"]["min"] / s["c_loop"]["min"],
            },
            "speedup_vs_plain_python": plain_s["median"] / med["h_run"],
            "ns_per_step": {k: 1e9 * v / steps for k, v in med.items()},
            "plain_python": {
                "horizon_s": plain["T"],
                "scaled_by": scale,
                "note": "measured on the full 10 s horizon"
                if scale == 1.0
                else f"measured on {plain['T']} s ({plain['steps']} steps) and scaled x{scale:g} to 100,000 steps",
                "iae": plain["iae"],
                "iae_compiled_same_horizon": iae_compiled_same_T,
                "iae_equal_to_compiled": plain["iae"] == iae_compiled_same_T,
            },
            "iae": iae,
            "iae_hex": {k: float(v).hex() for k, v in iae.items()},
            "iae_match": iae_ok,
            "iae_max_abs_diff": max(abs(iae[k] - iae["default"]) for k in iae),
            "c_compile_command": " ".join(["cc", *C_FLAGS, "-o", "closed_loop_ref", "closed_loop_ref.c", "-lm"]),
            "rounds": rounds,
            "timings": {**s, "plain_python_run_scaled": plain_s},
        }
    )
    if not iae_ok:
        results["status"] = "IAE mismatch: the C reference does not do the same work"
    if math.isnan(results["ratio_to_c"]):
        results["status"] = "failed: no timing"
    return results


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--plain-child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--T", type=float, default=10.0, help=argparse.SUPPRESS)
    ap.add_argument("--repeats", type=int, default=3, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.plain_child:
        plain_child(a.T, a.repeats)
    else:
        emit(main(a.quick))
