"""The exported C step (``hosmc export-c``) against the compiled Python step, per call, and the float variant.

For every registered controller the step is driven over the same inputs: the 10,000 samples of measured
state, reference and nominal model ``F_n, G_n`` that the controller saw in the paper's setpoint scenario at
Ts = 1e-3 s (taken from a ``hosmc.simulate`` run), repeated. Four ways of calling it, in interleaved
rounds; in each round a figure is the fastest of several passes over the 10,000 samples (the machine is
shared: load only ever adds time), and the table shows the median over rounds:

* **C**: the exported ``NAME_step``, compiled with the export's flags (``-O2``, no contraction), timed by a C
  loop (``clock_gettime``) over the inputs, each pass from the initial state (so the controller state follows
  the simulated run exactly: replaying the inputs from a drifted state would time other branches); also
  ``NAME_step_model`` with the pendulum's nominal model compiled in, and the ``float`` variant of ``NAME_step``;
* **numba, in the compiled loop**: the njit step called from a numba loop over the same arrays (inlined,
  as in ``simulate(..., specialize=True)``), and the cfunc kernel called through its function pointer (as
  in the default loop);
* **numba, from Python**: the njit step called once per sample from a Python loop;
* **ctypes, from Python**: the exported library through :class:`hosmc.export.CController`.

The operation count per step is the static count of the translated syntax tree (every branch once). The
float variant's deviation is that of a full closed-loop run (hosmc's plant, the C float controller) from
the double run: max |theta| difference and the relative differences of IAE, ITAE, ISE.

Usage: ``python -m benchmarks.export_c [--quick]`` (or ``python -m benchmarks.run --only export_c``).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from .common import emit, summary

_C_TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "{N}.h"

static double now(void)
{{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}}

int main(int argc, char **argv)
{{
    long n, reps, r, k;
    int mode;
    double *in;
    FILE *f;
    {N}_params p;
    {N}_state s;
    {N}_real info[{NI}];
    volatile {N}_real sink = 0;
    double t0, t1, best = 1e300;
    if (argc < 4) return 2;
    n = atol(argv[2]);
    reps = atol(argv[3]);
    mode = argc > 4 ? atoi(argv[4]) : 0;
    in = malloc(sizeof(double) * (size_t)n * 9);
    f = fopen(argv[1], "rb");
    if (f == NULL || fread(in, sizeof(double), (size_t)n * 9, f) != (size_t)n * 9) return 3;
    fclose(f);
    {N}_init(&p, &s);
    for (r = 0; r < reps; ++r) {{
        {N}_reset(&s); /* every pass replays the simulated run from its initial state */
        t0 = now();
        for (k = 0; k < n; ++k) {{
            const double *v = in + 9 * k;
            if (mode == 0) {{
                sink = {N}_step(&p, &s, {KARGS}, info);
            }} else {{
                sink = {N}_step_model(&p, &s, {MARGS}, info);
            }}
        }}
        t1 = now();
        if (t1 - t0 < best) best = t1 - t0; /* the fastest pass: load on the machine only ever adds time */
    }}
    printf("%.6f\n", best / (double)n * 1e9);
    (void)sink;
    free(in);
    return 0;
}}
"""

# the columns of the input file: t, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev
_COL = {"t": 0, "x": 1, "x_dot": 2, "x_d": 3, "x_d_dot": 4, "x_d_ddot": 5, "F_n": 6, "G_n": 7, "u_prev": 8}


def _inputs(name: str) -> tuple[np.ndarray, Any]:
    """The (n, 9) inputs the controller saw in the setpoint scenario at Ts = 1e-3 (state feedback)."""
    import hosmc
    from hosmc import scenario_io

    sc = scenario_io.load(scenario_io.find_scenario_dir() / "setpoint.toml")
    ctrl = hosmc.get_controller(name)()
    res = hosmc.simulate(sc.plant, ctrl, x0=sc.x0, T=sc.T, Ts=sc.Ts, rho=sc.rho, d_u=sc.d_u, reference=sc.reference)
    t = res.t
    x, xd = res["x"], res["x_dot"]
    F = np.empty_like(t)
    G = np.empty_like(t)
    for k in range(len(t)):
        F[k], G[k] = sc.plant.evaluate(t[k], x[k], xd[k], nominal=True)
    u_prev = np.concatenate([[0.0], res["u"][:-1]])
    cols = [t, x, xd, res["x_d"], res["x_d_dot"], res["x_d_ddot"], F, G, u_prev]
    return np.ascontiguousarray(np.stack(cols, axis=1)), sc


def _numba_loops(cls: Any, args: list[str]) -> tuple[Any, Any]:
    """numba loops over the inputs: the njit step inlined, and the cfunc kernel through its pointer."""
    import numba

    from hosmc._jit import ERROR_MODEL
    from hosmc.controllers import kernel_of, njit_step_of

    call = ", ".join("dt" if a == "dt" else f"inp[k, {_COL[a]}]" for a in args)
    src = (
        "def loop(step, cp, state, info, inp, reps, dt):\n"
        "    acc = 0.0\n"
        "    state0 = state.copy()\n"
        "    for r in range(reps):\n"
        "        state[:] = state0\n"
        "        for k in range(inp.shape[0]):\n"
        f"            acc += step(cp, state, {call}, info)\n"
        "    return acc\n"
    )
    ns: dict[str, Any] = {}
    exec(compile(src, "<export_c benchmark loop>", "exec"), ns)  # noqa: S102 - built from the kernel's argument names
    loop = numba.njit(error_model=ERROR_MODEL)(ns["loop"])
    return (lambda *a: loop(njit_step_of(cls), *a)), (lambda *a: loop(kernel_of(cls), *a))


def _float_deviation(name: str, workdir: Path) -> dict[str, Any]:
    import hosmc
    from hosmc import scenario_io
    from hosmc.adapters._stepper import SampleStepper
    from hosmc.export import CController
    from hosmc.metrics import integral_metrics
    from hosmc.signals import reference_eval

    sc = scenario_io.load(scenario_io.find_scenario_dir() / "setpoint.toml")
    ctrl = hosmc.get_controller(name)()
    ref = hosmc.simulate(sc.plant, ctrl, x0=sc.x0, T=sc.T, Ts=sc.Ts, rho=sc.rho, d_u=sc.d_u, reference=sc.reference)
    cc = CController(ctrl, sc.Ts, plant=sc.plant, real="float", workdir=workdir / f"{name}_float")
    st = SampleStepper(sc.plant, sc.Ts, sc.n_sub, sc.rho, sc.d_u)
    x, xd = sc.x0
    rp = sc.reference.pack()
    n = len(ref["u"])
    X = np.empty(n)
    for k in range(n):
        t = 0.0 + k * sc.Ts
        X[k] = x
        u = cc.step(t, x, xd, *reference_eval(rp, t))
        if k + 1 < n:
            _, x, xd, _, _ = st.advance(t, x, xd, u)
    md = integral_metrics(ref.t, ref["e"])
    mf = integral_metrics(ref.t, X - ref["x_d"])
    return {
        "max_abs_dtheta_rad": float(np.max(np.abs(X - ref["x"]))),
        **{f"{k}_rel_diff": float(abs(mf[k] - md[k]) / abs(md[k])) for k in ("IAE", "ITAE", "ISE")},
        "IAE_double": md["IAE"],
        "IAE_float": mf["IAE"],
    }


def _bench_one(name: str, rounds: int, reps: int, work: Path, cc_path: str) -> tuple[dict[str, Any], int]:
    """The timings, ratios, operation counts and float deviation of one controller."""
    import hosmc
    from hosmc.controllers import njit_step_of
    from hosmc.export import CFLAGS, CController, export_c, kernel_arguments

    cls = hosmc.get_controller(name)
    args = kernel_arguments(cls)
    inp, sc = _inputs(name)
    n = inp.shape[0]
    d = work / name
    res = export_c(cls(), d, plant=sc.plant)
    N = res.name

    def carg(a: str, N: str = N) -> str:
        return f"({N}_real){sc.Ts!r}" if a == "dt" else f"({N}_real)v[{_COL[a]}]"

    kargs = ", ".join(carg(a) for a in args)
    margs = ", ".join(carg(a) for a in args if a not in ("F_n", "G_n"))
    (d / "timer.c").write_text(_C_TIMER.format(N=N, NI=max(len(cls.INFO_NAMES), 1), KARGS=kargs, MARGS=margs))
    binfile = d / "inputs.bin"
    binfile.write_bytes(inp.tobytes())
    exes = {}
    for real in ("double", "float"):
        exe = d / f"timer_{real}"
        extra = [f"-D{N.upper()}_USE_FLOAT"] if real == "float" else []
        subprocess.run([cc_path, *CFLAGS, *extra, "-o", str(exe), str(d / "timer.c"), str(d / f"{N}.c"), "-lm"],
                       check=True)  # fmt: skip
        exes[real] = exe

    def c_time(real: str, mode: int, exes: dict = exes, binfile: Path = binfile, n: int = n) -> float:
        p = subprocess.run([str(exes[real]), str(binfile), str(n), str(reps), str(mode)], capture_output=True,
                           text=True, check=True)  # fmt: skip
        return float(p.stdout.strip())

    cp = cls().pack()
    state0 = cls().initial_state()
    info = np.zeros(max(len(cls.INFO_NAMES), 1))
    inlined, pointer = _numba_loops(cls, args)
    inlined(cp, state0.copy(), info, inp[:10], 1, sc.Ts)  # compile
    pointer(cp, state0.copy(), info, inp[:10], 1, sc.Ts)
    step = njit_step_of(cls)
    cols = [(_COL[a] if a != "dt" else None) for a in args]
    rows = [[sc.Ts if c is None else float(inp[k, c]) for c in cols] for k in range(n)]

    def py_time() -> float:
        best = float("inf")
        for _ in range(3):
            st = state0.copy()
            t0 = time.perf_counter()
            for row in rows:
                step(cp, st, *row, info)
            best = min(best, time.perf_counter() - t0)
        return best / n * 1e9

    ctl = CController(cls(), sc.Ts, plant=sc.plant, workdir=d / "ctypes")

    def ctypes_time() -> float:
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            for row in rows:
                ctl._step(ctl._pp, ctl._sp, *row, ctl._info)
            best = min(best, time.perf_counter() - t0)
        return best / n * 1e9

    def nb_time(fn: Any) -> float:
        best = float("inf")
        for _ in range(reps):
            st = state0.copy()
            t0 = time.perf_counter()
            fn(cp, st, info, inp, 1, sc.Ts)
            best = min(best, time.perf_counter() - t0)
        return best / n * 1e9

    py_time()
    ctypes_time()
    kinds = ("c_step", "c_step_model", "c_step_float", "numba_inlined_loop", "numba_pointer_loop",
             "numba_from_python", "ctypes_from_python")  # fmt: skip
    series: dict[str, list[float]] = {k: [] for k in kinds}
    ratios: dict[str, list[float]] = {"numba_inlined_loop": [], "numba_pointer_loop": [], "numba_from_python": [],
                                      "ctypes_from_python": [], "c_step_float": []}  # fmt: skip
    for _ in range(rounds):
        got = {
            "c_step": c_time("double", 0),
            "c_step_model": c_time("double", 1),
            "c_step_float": c_time("float", 0),
            "numba_inlined_loop": nb_time(inlined),
            "numba_pointer_loop": nb_time(pointer),
            "numba_from_python": py_time(),
            "ctypes_from_python": ctypes_time(),
        }
        for k, v in got.items():
            series[k].append(v)
        for k in ratios:
            ratios[k].append(got[k] / got["c_step"])
    return {
        "ns_per_call": {k: summary(v) for k, v in series.items()},
        "ratio_to_c_step": {k: statistics.median(v) for k, v in ratios.items()},
        "ops_step": res.manifest["ops_step"],
        "ops_step_model": res.manifest["ops_step_model"],
        "float_deviation": _float_deviation(name, work),
    }, n * reps


def main(quick: bool) -> dict[str, Any]:
    import hosmc
    from hosmc.export import CFLAGS, find_cc

    cc_path = find_cc()
    if cc_path is None:
        return {"status": "failed: no C compiler"}
    import datetime as dt
    import os

    load0 = list(os.getloadavg())
    rounds = 3 if quick else 7
    reps = 5 if quick else 20
    work = Path(tempfile.mkdtemp(prefix="hosmc_bench_export_"))
    out: dict[str, Any] = {"rounds": rounds, "samples_per_round": None, "cflags": list(CFLAGS), "controllers": {}}
    for name in sorted(hosmc.CONTROLLERS):
        out["controllers"][name], out["samples_per_round"] = _bench_one(name, rounds, reps, work, cc_path)
    out["date"] = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    out["load_average_at_start"] = load0
    out["load_average_at_end"] = list(os.getloadavg())
    c = out["controllers"]
    out["worst_c_step_ns"] = max(v["ns_per_call"]["c_step"]["median"] for v in c.values())
    out["worst_float_max_abs_dtheta_rad"] = max(v["float_deviation"]["max_abs_dtheta_rad"] for v in c.values())
    out["worst_float_metric_rel_diff"] = max(
        max(v["float_deviation"][f"{k}_rel_diff"] for k in ("IAE", "ITAE", "ISE")) for v in c.values()
    )
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    emit(main(ap.parse_args().quick))
