"""The million-run study (studies/million_setpoint.toml): throughput of ``hosmc sweep`` and its memory.

The study's first draws (a slice: the same draws as the whole study's first ones, ``[study] samples``
lowered) are swept by :func:`hosmc.study.run_sweep` (local backend, the disk-cached loop, no plots) into a
fresh directory, in chunks of 1000 runs: quick mode 5,000 draws on 1 worker and 5,000 and 20,000 on every
core, full mode 20,000 and 100,000. Each configuration runs in its own fresh process, after a warm-up sweep
of a few draws that loads the kernels; its peak RSS mark is reset after the warm-up, so the peak is the
sweep's (the chunk pipeline, the chunk files, the streamed ``runs.parquet`` and the summary). Two slice
sizes 4-5x apart show whether the memory grows with the runs. The wall time is that of ``run_sweep``
(simulation, chunk files, assembly, summary); the validation of every sample that ``hosmc sweep`` does
first is measured apart, per sample. The parallel efficiency compares the two sweeps of the smaller slice.

From the rate per core on every core: the cores needed for 10^8 runs in one hour and for 10^6 in one minute
(a cluster of such cores, no overhead counted), and the wall time of the whole 10^6-run study here.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import Any

from .common import ROOT, emit, peak_rss_mb, reset_peak_rss, run_section

STUDY = ROOT / "studies" / "million_setpoint.toml"
#: Runs per chunk in the benchmark (the study's own is 5000): a slice of a few chunks only would time the
#: first chunk's preparation, which the pipeline overlaps with the simulation of the previous one afterwards.
CHUNK = 1000


def _slice(samples: int, validate: bool = False) -> Any:
    from hosmc.study.spec import parse_study, read_toml

    doc = read_toml(STUDY, "study file")
    doc["study"]["samples"] = samples
    return parse_study(doc, str(STUDY), STUDY.parent, validate=validate)


def child(draws: int, workers: int) -> dict[str, Any]:
    """One configuration in this (fresh) process: warm up, reset the peak RSS, sweep ``draws`` draws."""
    from hosmc.study import run_sweep

    with tempfile.TemporaryDirectory(prefix="hosmc-bench-study-") as tmp:
        run_sweep(_slice(2 * workers), Path(tmp) / "warm", workers=workers, progress=False, plots=False)
        study = _slice(draws)
        reset_ok = reset_peak_rss()
        res = run_sweep(study, Path(tmp) / "run", workers=workers, chunk_size=CHUNK, progress=False, plots=False)
        size = sum(p.stat().st_size for p in (Path(tmp) / "run").rglob("*") if p.is_file())
    return {
        "draws": draws,
        "runs": res.n_runs,
        "workers": workers,
        "chunk_size": CHUNK,
        "wall_s": res.wall_time_s,
        "runs_per_s": res.n_runs / res.wall_time_s,
        "peak_rss_mb": peak_rss_mb(),
        "peak_rss_is_sweep_only": reset_ok,
        "output_mb": size / 2**20,
    }


def validation_rate(samples: int) -> dict[str, Any]:
    """Seconds per sample of the validation ``hosmc sweep`` runs before any run (every sample parsed)."""
    _slice(10)  # imports
    t0 = time.perf_counter()
    _slice(samples, validate=True)
    dt = time.perf_counter() - t0
    return {"samples": samples, "s_per_sample": dt / samples}


def main(quick: bool) -> dict[str, Any]:
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    small, large = (5_000, 20_000) if quick else (20_000, 100_000)
    configs = {"one_worker": (small, 1), "all_cores_small": (small, cores), "all_cores": (large, cores)}
    res: dict[str, Any] = {}
    for name, (n, w) in configs.items():
        res[name] = run_section("study", ["--child", str(n), str(w)], timeout=7200)
        if "status" in res[name]:
            return {"status": f"failed in {name}: {res[name]['status']}", "configs": res}
    val = run_section("study", ["--validate", "2000"], timeout=1800)
    one, many = res["one_worker"], res["all_cores"]
    per_core = many["runs_per_s"] / cores
    n_full = 10**6
    return {
        "status": "ok",
        "study": "studies/million_setpoint.toml",
        "cores": cores,
        "slice_draws": large,
        "runs_per_s": many["runs_per_s"],
        "runs_per_s_per_core": per_core,
        "runs_per_s_one_worker": one["runs_per_s"],
        "parallel_efficiency": res["all_cores_small"]["runs_per_s"] / (cores * one["runs_per_s"]),
        "peak_rss_mb": many["peak_rss_mb"],
        "peak_rss_mb_small": res["all_cores_small"]["peak_rss_mb"],
        "peak_rss_ratio_large_to_small": many["peak_rss_mb"] / res["all_cores_small"]["peak_rss_mb"],
        "validation_s_per_sample": val.get("s_per_sample"),
        "projected_full_study_s": n_full / many["runs_per_s"] + n_full * val.get("s_per_sample", 0.0),
        "cores_for_1e8_in_1h": 1e8 / (3600.0 * per_core),
        "cores_for_1e6_in_1min": 1e6 / (60.0 * per_core),
        "configs": res,
        "note": f"{'quick' if quick else 'full'} mode: slices of {small:,} and {large:,} draws",
    }


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--child", nargs=2, type=int, metavar=("DRAWS", "WORKERS"), help=argparse.SUPPRESS)
    ap.add_argument("--validate", type=int, metavar="SAMPLES", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        emit(child(*a.child))
    elif a.validate:
        emit(validation_rate(a.validate))
    else:
        emit(main(a.quick))
