"""Tuning throughput: candidate evaluations per second and runs per second of ``hosmc tune``.

The work: the shipped motor tuning study (``studies/tune_motor.toml``: APID-TOSMC on the current-limited
DC motor, 5 s at Ts = 1e-3, 5,000 steps per run) with its 16 training draws, and a round of 4 candidates
(the starting gains and 3 drawn within the default search space, seeded): 64 runs. Measured in
interleaved rounds, in this one process, after a warm-up that compiles every kernel:

* ``round``: :func:`hosmc.study.tune.evaluate_candidates` on the 4 candidates, one batch call of 64 runs
  (what a round of ``hosmc tune`` does), on every core and on one;
* ``per_candidate``: the same 4 candidates as 4 batch calls of 16 runs each;
* ``batch``: :func:`hosmc.batch.run_batch` on the same 64 prepared runs alone (the floor: no candidate
  building, no cost);
* ``simulate_loop``: the same 64 runs as a Python loop of :func:`hosmc.simulate` and
  :func:`hosmc.metrics.evaluate`, one run after another;
* ``dask_round``: the same round on a Dask LocalCluster of 2 single-threaded worker processes (what a round
  of ``hosmc tune --backend dask`` does: the runs in 2 chunks of draws x candidates, one per worker, the
  prepared runs kept on the workers between rounds), started once beforehand (its start-up, and the first
  round that imports and prepares on the workers, are reported apart); skipped without dask.distributed;
* ``tune``: :func:`hosmc.study.tune.tune` end to end (Optuna's CMA-ES sampler, its SQLite storage, the
  rounds, the held-out evaluation and the summary files; no plots) with a budget of 12 trials, timed once
  per round of the comparison in a fresh directory.

The costs of every candidate from ``round``, ``per_candidate``, ``simulate_loop`` and ``dask_round`` are
checked to be equal (the same work, bit for bit); ``dask_over_round`` is the Dask round's wall time over the
local batch's on the same runs (the overhead of the cluster, as a ratio). ``python -m benchmarks.tune``
prints the JSON result; ``python -m benchmarks.run --only tune`` stores it in ``results.json`` and
``BENCHMARKS.md``.
"""

from __future__ import annotations

import argparse
import math
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from .common import emit, interleaved, summary

N_CAND = 4


def _candidates(spec: Any) -> list[dict[str, float]]:
    rng = np.random.default_rng(2026)
    out = [dict(spec.start)]
    for _ in range(N_CAND - 1):
        c = {}
        for p in spec.params:
            u = rng.uniform()
            c[p.name] = float(p.low * (p.high / p.low) ** u) if p.log else float(p.low + u * (p.high - p.low))
        out.append(c)
    return out


def main(quick: bool) -> dict[str, Any]:
    try:
        import optuna  # noqa: F401
    except ImportError:
        return {"status": "pending: optuna not installed (pip install 'hosmc[tune]')"}
    import dataclasses

    import hosmc
    from hosmc import metrics as hm
    from hosmc.batch import max_workers, run_batch
    from hosmc.resources import study_dir
    from hosmc.scenario import ScenarioError
    from hosmc.study import tune as tm
    from hosmc.study.tune_spec import load_tune

    spec = load_tune(study_dir() / "tune_motor.toml")
    train = tm._RunSet.of(spec.train, spec.controller)
    cands = _candidates(spec)
    scen = [spec.train.scenario(j) for j in range(spec.train.n_samples)]
    setups = [dataclasses.replace(s, controller=dataclasses.replace(s.controller, **c)) for c in cands
              for s in train.setups]  # fmt: skip
    specs = train.specs * len(cands)
    n_runs = len(setups)
    steps = sum(s.n_steps for s in setups)
    cores = max_workers()
    rounds = 3 if quick else 5

    def loop_costs() -> list[float]:
        out = []
        for c in cands:
            status, mets = [], {m: [] for m in hm.MetricSpec.NAMES}
            for sc in scen:
                ctrl = dataclasses.replace(sc.controllers[spec.controller], **c)
                res = hosmc.simulate(
                    sc.plant, ctrl, x0=sc.x0, T=sc.T, Ts=sc.Ts, n_sub=sc.n_sub, reference=sc.reference, rho=sc.rho,
                    d_u=sc.d_u, actuator=sc.actuator, sensor=sc.sensor, seed=sc.seed,
                )  # fmt: skip
                m = hm.evaluate(res, sc.metrics)
                status.append(0 if res.ok else 1)
                for k in mets:
                    mets[k].append(m[k])
            out.append(tm.candidate_cost(spec, np.array(status), {k: np.array(v) for k, v in mets.items()})[0])
        return out

    tune_dirs: list[Path] = []

    def run_tune() -> None:
        d = Path(tempfile.mkdtemp(prefix="hosmc-bench-tune-"))
        tune_dirs.append(d)
        tm.tune(dataclasses.replace(spec, budget=12), d / "out", plots=False, workers=cores)

    pool = dask_cands = None
    dask_start: dict[str, float] = {}
    try:
        from hosmc.study.executors import DaskPool
        from hosmc.study.tune_cost import DaskCandidates

        t0 = time.perf_counter()
        pool = DaskPool(None, 2)  # a LocalCluster of 2 single-threaded worker processes
        dask_start["cluster_start_s"] = time.perf_counter() - t0
        dask_cands = DaskCandidates(pool)
    except (ImportError, ScenarioError):  # dask.distributed is not installed: the local rows only
        pass
    t0 = time.perf_counter()
    same = {
        "round": [e.cost for e in tm.evaluate_candidates(spec, train, cands, workers=cores)],
        "per_candidate": [tm.evaluate_candidates(spec, train, [c], workers=cores)[0].cost for c in cands],
        "simulate_loop": loop_costs(),
    }
    warm = time.perf_counter() - t0
    if dask_cands is not None:
        t0 = time.perf_counter()
        same["dask_round"] = [e.cost for e in tm.evaluate_candidates(spec, train, cands, dask=dask_cands)]
        dask_start["first_round_s"] = time.perf_counter() - t0
    fns = {
        "round": lambda: tm.evaluate_candidates(spec, train, cands, workers=cores) and None,
        "round_1_core": lambda: tm.evaluate_candidates(spec, train, cands, workers=1) and None,
        "per_candidate": lambda: [tm.evaluate_candidates(spec, train, [c], workers=cores) for c in cands] and None,
        "batch": lambda: run_batch(setups, metrics=specs, workers=cores, hf_share=False) and None,
        "simulate_loop": lambda: loop_costs() and None,
        "tune": run_tune,
    }
    if dask_cands is not None:
        fns["dask_round"] = lambda: tm.evaluate_candidates(spec, train, cands, dask=dask_cands) and None
    try:
        times = interleaved(fns, rounds, warmup=1)
    finally:
        for d in tune_dirs:
            shutil.rmtree(d, ignore_errors=True)
        if pool is not None:
            pool.close()
    med = {k: summary(v)["median"] for k, v in times.items()}
    out: dict[str, Any] = {
        "status": "ok",
        "study": "tune_motor",
        "draws": len(train.setups),
        "candidates_per_round": len(cands),
        "runs_per_round": n_runs,
        "steps_per_round": steps,
        "cores": cores,
        "rounds": rounds,
        "warmup_s": warm,
        "wall": {k: summary(v) for k, v in times.items()},
        "same_costs": all(v == same["round"] for v in same.values()),
        "costs": same,
        "tune_budget": 12,
    }
    for k in ("round", "round_1_core", "per_candidate", "batch", "simulate_loop"):
        out[f"{k}_evals_per_s"] = len(cands) / med[k]
        out[f"{k}_runs_per_s"] = n_runs / med[k]
    out["tune_trials_per_s"] = 12 / med["tune"]
    if "dask_round" in times:
        out["dask_round_evals_per_s"] = len(cands) / med["dask_round"]
        out["dask_round_runs_per_s"] = n_runs / med["dask_round"]
        out["dask_workers"] = 2
        out["dask_start"] = dask_start

    # ratios within each round of the comparison (the load drifts between rounds)
    def ratio(a: str, b: str) -> float:
        return float(np.median(np.array(times[a]) / np.array(times[b])))

    out["speedup_round_vs_simulate_loop"] = ratio("simulate_loop", "round")
    out["round_over_batch"] = ratio("round", "batch")
    out["per_candidate_over_round"] = ratio("per_candidate", "round")
    out["parallel_speedup_round"] = ratio("round_1_core", "round")
    if "dask_round" in times:  # the cluster's overhead on the same runs (> 1: slower than the local batch)
        out["dask_over_round"] = ratio("dask_round", "round")
    # one trial of tune() (sampler, storage, share of the held-out evaluation) against one candidate of a round
    out["tune_trial_over_round_candidate"] = (med["tune"] / 12) / (med["round"] / len(cands))
    out["note"] = "quick mode: 3 rounds" if quick else None
    return out if not math.isnan(med["round"]) else {"status": "failed: no timing"}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    emit(main(a.quick))
