"""Items 3 and 6: Monte Carlo throughput on one core and on all cores, and the peak memory of the batch.

10,000 runs of the paper's setpoint scenario at Ts = 1e-3 (10 s, 10,000 steps each: 1e8 steps), with the
true pendulum parameters (cart mass, pole mass, pole length) drawn uniformly within +-20 % of nominal and
the initial angle within [pi/16, 3 pi/16] (seeded; the controller keeps the nominal model), through
``hosmc.batch.run_batch(setups, workers=N)``. Each configuration runs in its own fresh process, so that
its peak RSS is its own; the batch is timed after a small warm-up batch that compiles the kernels, and the
peak-RSS mark is reset after that warm-up (``/proc/self/clear_refs``), so that the peak is the batch's and
not the compiler's. Memory is measured for two batch sizes (10x apart): if it does not grow with
runs x steps, the two peaks are about equal.

When ``hosmc.batch`` is not importable the section is recorded as pending instead of failing.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from typing import Any

import numpy as np

from .common import current_rss_mb, emit, peak_rss_mb, reset_peak_rss, run_section, setpoint_kwargs, summary

TS = 1e-3
T = 10.0


def make_setups(n: int, seed: int = 2022) -> list:
    """``n`` prepared Monte Carlo runs of the setpoint scenario (true parameters and x0 perturbed)."""
    import hosmc
    from hosmc.simulator import prepare

    rng = np.random.default_rng(seed)
    base = hosmc.inverted_pendulum()
    C = hosmc.APIDTOSMC()
    kw = setpoint_kwargs(T=T, Ts=TS)
    out = []
    for i in range(n):
        mc, m, ln = (float(v) for v in rng.uniform(0.8, 1.2, 3) * (1.0, 0.1, 0.5))
        kw["x0"] = (float(rng.uniform(math.pi / 16, 3 * math.pi / 16)), 0.0)
        out.append(prepare(base.with_true(mc=mc, m=m, l=ln), C, seed=i, **kw))
    return out


def child(runs: int, workers: int, repeats: int) -> dict[str, Any]:
    """One configuration, in this (fresh) process: build, warm up, time ``repeats`` batches, peak RSS."""
    rss0 = peak_rss_mb()
    import hosmc.batch as hb

    rss_import = peak_rss_mb()
    t0 = time.perf_counter()
    setups = make_setups(runs)
    t_setups = time.perf_counter() - t0
    rss_setups = peak_rss_mb()
    t0 = time.perf_counter()
    hb.run_batch(setups[: max(2 * workers, 4)], workers=workers, specialize=True)  # compiles the kernels
    t_warm = time.perf_counter() - t0
    rss_compiled = current_rss_mb()
    peak_compile = peak_rss_mb()
    # the peak of interest is the batch's, not that of the LLVM compilation just before it
    reset_ok = reset_peak_rss()
    times = []
    res = None
    for _ in range(repeats):
        res = None  # free the previous result before the next batch
        t0 = time.perf_counter()
        res = hb.run_batch(setups, workers=workers, specialize=True)
        times.append(time.perf_counter() - t0)
    n_ok = int(np.sum(np.asarray(res.status) == 0)) if hasattr(res, "status") else None
    steps = sum(s.n_steps for s in setups)
    return {
        "runs": runs,
        "workers": workers,
        "steps": steps,
        "wall": summary(times),
        "setups_build_s": t_setups,
        "warmup_compile_s": t_warm,
        "runs_ok": n_ok,
        "results_returned": len(res) if hasattr(res, "__len__") else None,
        "peak_rss_mb": peak_rss_mb(),
        "peak_rss_is_batch_only": reset_ok,
        "peak_rss_mb_incl_compile": max(peak_compile, peak_rss_mb()),
        "rss_mb_at_start": rss0,
        "rss_mb_after_import": rss_import,
        "rss_mb_after_setups": rss_setups,
        "rss_mb_after_compile": rss_compiled,
        # what the batch itself added on top of the interpreter, the compiled kernels and the setups list
        "batch_rss_increase_mb": peak_rss_mb() - rss_compiled,
    }


def main(quick: bool) -> dict[str, Any]:
    try:
        import hosmc.batch as hb

        hb.run_batch  # noqa: B018 - the entry point the benchmark calls must exist
    except (ImportError, AttributeError) as exc:
        return {"status": f"pending: hosmc.batch not available ({type(exc).__name__}: {exc})"}
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    runs = 1_000 if quick else 10_000
    small = 200 if quick else 1_000
    reps = 1 if quick else 2
    configs = {"single_core": (runs, 1, reps), "all_cores": (runs, cores, reps), "all_cores_small": (small, cores, 1)}
    res: dict[str, Any] = {}
    for name, (n, w, r) in configs.items():
        res[name] = run_section("batch", ["--child", str(n), str(w), str(r)], timeout=3600)
        if "status" in res[name]:
            return {"status": f"failed in {name}: {res[name]['status']}", "configs": res}
    one, many = res["single_core"], res["all_cores"]
    sps_1 = one["steps"] / one["wall"]["median"]
    sps_n = many["steps"] / many["wall"]["median"]
    return {
        "status": "ok",
        "runs": runs,
        "steps_per_run": round(T / TS),
        "cores": cores,
        "wall_s": many["wall"]["median"],
        "single_core_wall_s": one["wall"]["median"],
        "steps_per_s": sps_n,
        "single_core_steps_per_s": sps_1,
        "parallel_efficiency": sps_n / (cores * sps_1),
        "peak_rss_mb": many["peak_rss_mb"],
        "peak_rss_mb_single_core": one["peak_rss_mb"],
        "peak_rss_mb_small_batch": res["all_cores_small"]["peak_rss_mb"],
        "small_batch_runs": small,
        "peak_rss_ratio_large_to_small": many["peak_rss_mb"] / res["all_cores_small"]["peak_rss_mb"],
        "configs": res,
        "note": None if not quick else f"quick mode: {runs} runs (the full suite runs 10,000)",
    }


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--child", nargs=3, type=int, metavar=("RUNS", "WORKERS", "REPEATS"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    emit(child(*a.child) if a.child else main(a.quick))
