"""Shared pieces of the benchmark suite: the paper's scenario, timing statistics, machine facts, children.

Every timing is summarised by :func:`summary` (median of the repeats, with min, max and quartiles, so
that the spread is visible). The machine is shared and noisy, so medians of several repeats after a
warm-up are the figures; comparisons between two implementations are measured in interleaved rounds
(see :func:`interleaved`), so that a burst of load hits both sides alike.
"""

from __future__ import annotations

import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
BENCH_DIR = ROOT / "benchmarks"

#: The paper's setpoint scenario (reconstruction §3.1): APID-TOSMC on the pendulum, x0 = (pi/8, 0), rho(t) = 1 +
#: sin(pi t / 2) rad/s^2 and a 1000 N, 1 ms force pulse at t = 2.5 s.
SETPOINT_X0 = (math.pi / 8, 0.0)


def setpoint_kwargs(T: float = 10.0, Ts: float = 1e-4) -> dict[str, Any]:
    """Keyword arguments of :func:`hosmc.simulate` for the paper's setpoint scenario."""
    import hosmc

    return {
        "x0": SETPOINT_X0,
        "T": T,
        "Ts": Ts,
        "rho": hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),)),
        "d_u": hosmc.pulse(1000.0, 2.5, 1e-3),
    }


def summary(values: Sequence[float], unit_scale: float = 1.0) -> dict[str, Any]:
    """Median, min, max and quartiles of repeated measurements (scaled by ``unit_scale``).

    Parameters
    ----------
    values : sequence of float
        The repeated measurements (seconds unless stated).
    unit_scale : float, optional
        Factor applied to every value (e.g. 1e6 for microseconds).

    Returns
    -------
    dict
        ``median, min, max, q1, q3, n`` and the raw ``values`` (scaled).
    """
    v = sorted(float(x) * unit_scale for x in values)
    if not v:
        return {"median": math.nan, "min": math.nan, "max": math.nan, "q1": math.nan, "q3": math.nan, "n": 0}
    q = statistics.quantiles(v, n=4, method="inclusive") if len(v) > 1 else [v[0]] * 3
    return {
        "median": statistics.median(v),
        "min": v[0],
        "max": v[-1],
        "q1": q[0],
        "q3": q[2],
        "n": len(v),
        "values": v,
    }


def repeat(fn: Callable[[], Any], repeats: int, warmup: int = 1) -> tuple[list[float], Any]:
    """Wall times [s] of ``repeats`` calls of ``fn`` after ``warmup`` untimed calls; also the last result."""
    out = None
    for _ in range(warmup):
        out = fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return times, out


def interleaved(fns: dict[str, Callable[[], float | None]], rounds: int, warmup: int = 1) -> dict[str, list[float]]:
    """Run every function once per round, in turn, and collect their wall times [s].

    A function may return its own measured time (e.g. a C program that times its loop internally);
    ``None`` means "use the wall time of the call".
    """
    for fn in fns.values():
        for _ in range(warmup):
            fn()
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(rounds):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            own = fn()
            times[name].append(time.perf_counter() - t0 if own is None else float(own))
    return times


#: Back-to-back runs of each side in a round of :func:`c_share_paired` (the C program repeats one more, dropped).
SHARE_REPEATS = 3


def c_share_paired(c_program: Callable[[int], Sequence[float]], loops: dict[str, Callable[[], Any]],
                   rounds: int) -> dict[str, Any]:  # fmt: skip
    """C's run time over hosmc's in one configuration, measured directly (hosmc's share of the C ceiling).

    ``rounds`` interleaved rounds of the C program and of each of hosmc's ``loops`` (their order reversed every
    other round), each side the fastest of :data:`SHARE_REPEATS` back-to-back runs (a 10,000-step run lasts a
    few time slices of a loaded machine: one preemption doubles it), and per loop the median over the rounds of
    C / hosmc within a round (both under the same load). No peer run enters it, so no peer's noise does either.

    Parameters
    ----------
    c_program : callable
        ``c_program(repeats)`` runs the C reference once, repeating the run ``repeats`` times inside the
        process, and gives the ``repeats`` run times [s]; the first is a warm-up and is dropped.
    loops : dict
        hosmc's runs by loop name (e.g. ``"default"``, ``"first_class"``), each a call of one whole run.
    rounds : int
        Interleaved rounds.

    Returns
    -------
    dict
        ``rounds``, ``repeats``, per loop the median ratio (1 = as fast as C) and ``ratios``, the per-round ones.
    """
    ratios: dict[str, list[float]] = {k: [] for k in loops}
    order = list(loops.items())
    for i in range(rounds):
        c = min(list(c_program(SHARE_REPEATS + 1))[1:])
        for loop, fn in order if i % 2 == 0 else order[::-1]:
            ratios[loop].append(c / min(repeat(fn, SHARE_REPEATS, 0)[0]))
    return {"rounds": rounds, "repeats": SHARE_REPEATS, **{k: statistics.median(v) for k, v in ratios.items()},
            "ratios": ratios}  # fmt: skip


def machine_info() -> dict[str, Any]:
    """CPU, core count, memory, OS, compiler and Python: the facts a reader needs to place the figures."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem_gb = math.nan
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                mem_gb = round(int(line.split()[1]) / 1024**2, 1)
    except OSError:
        pass
    try:
        cc = subprocess.run(["cc", "--version"], capture_output=True, text=True, check=False).stdout.splitlines()[0]
    except (OSError, IndexError):
        cc = "unavailable"
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "cores_usable": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "memory_gb": mem_gb,
        "os": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "cc": cc,
        "load_average_at_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
    }


def package_versions() -> dict[str, str | None]:
    """Versions of hosmc, its numerical stack and the peers (``None`` when not installed)."""
    from importlib import metadata

    out: dict[str, str | None] = {}
    for name in ("hosmc", "numpy", "scipy", "numba", "llvmlite", "opensmc", "control"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def peak_rss_mb() -> float:
    """Peak resident set size of this process [MB]: since the last :func:`reset_peak_rss`, else since start.

    Read from ``VmHWM`` in ``/proc/self/status`` (what ``ru_maxrss`` reports, but resettable); falls back
    to ``ru_maxrss`` (KiB on Linux) where ``/proc`` is not available.
    """
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def current_rss_mb() -> float:
    """Resident set size of this process now [MB] (``VmRSS``; NaN where ``/proc`` is not available)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return math.nan


def reset_peak_rss() -> bool:
    """Reset the peak-RSS mark to the current RSS (Linux >= 4.0: ``5`` to ``/proc/self/clear_refs``).

    Used so that the peak of a batch is not the peak of the compilation before it. Returns False when the
    kernel does not allow it (the peak then covers the whole process).
    """
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return True
    except OSError:
        return False


def emit(result: dict[str, Any]) -> None:
    """Print a section's result as the last line of stdout (what :func:`run_section` reads)."""
    sys.stdout.write("\n" + json.dumps(result, default=_json_default) + "\n")
    sys.stdout.flush()


def _json_default(o: Any) -> Any:
    if hasattr(o, "tolist"):
        return o.tolist()
    if hasattr(o, "item"):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def run_section(
    module: str, args: Sequence[str] = (), env: dict[str, str] | None = None, timeout: float = 1800.0
) -> dict:
    """Run ``python -m benchmarks.<module> ARGS`` in a fresh process and return its JSON result.

    A failing section is recorded as ``{"status": "failed: ..."}`` instead of stopping the suite.
    """
    cmd = [sys.executable, "-m", f"benchmarks.{module}", *args]
    full_env = dict(os.environ)
    full_env.update(env or {})
    try:
        proc = subprocess.run(cmd, cwd=ROOT, env=full_env, capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return {"status": f"failed: timed out after {timeout:.0f} s"}
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-5:]
        return {"status": f"failed (exit {proc.returncode}): " + " | ".join(tail)}
    lines = [ln for ln in proc.stdout.strip().splitlines() if ln.startswith("{")]
    if not lines:
        return {"status": "failed: no result printed"}
    return json.loads(lines[-1])


def fmt_s(v: float | None) -> str:
    """A duration for tables: ms below one second, s above."""
    if v is None or not isinstance(v, int | float) or math.isnan(v):
        return "n/a"
    if v < 1e-3:
        return f"{v * 1e6:.1f} us"
    if v < 1.0:
        return f"{v * 1e3:.2f} ms"
    return f"{v:.2f} s"


def usable_cores() -> int:
    """The cores this process may run on (its affinity mask; ``os.cpu_count()`` where there is none)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def batch_child(make_setups: Callable[[int], Sequence[Any]], runs: int, workers: int, repeats: int) -> dict[str, Any]:
    """One batch configuration in this (fresh) process: build ``runs`` setups with ``make_setups``, warm up
    (a small batch that compiles the kernels), then time ``repeats`` batches of all of them through
    :func:`hosmc.batch.run_batch` on ``workers`` threads."""
    import numpy as np

    import hosmc.batch as hb

    t0 = time.perf_counter()
    setups = make_setups(runs)
    t_setups = time.perf_counter() - t0
    t0 = time.perf_counter()
    hb.run_batch(setups[: max(2 * workers, 4)], workers=workers)  # compiles the kernels
    t_warm = time.perf_counter() - t0
    times, res = [], None
    for _ in range(repeats):
        res = None
        t0 = time.perf_counter()
        res = hb.run_batch(setups, workers=workers)
        times.append(time.perf_counter() - t0)
    return {
        "runs": runs, "workers": workers, "steps": sum(s.n_steps for s in setups), "wall": summary(times),
        "setups_build_s": t_setups, "warmup_compile_s": t_warm,
        "runs_ok": int(np.sum(np.asarray(res.status) == 0)),
    }  # fmt: skip


def batch_scaling(section: str, runs: int, repeats: int, note: str | None = None) -> dict[str, Any]:
    """Throughput of a section's batch on one core and on all usable cores, each configuration in a fresh
    process (``python -m benchmarks.<section> --batch-child RUNS WORKERS REPEATS``, which calls
    :func:`batch_child`): wall time, runs/s, steps/s and the parallel efficiency (steps/s on all cores over
    the number of cores times steps/s on one)."""
    cores = usable_cores()
    res = {}
    for name, w in (("single_core", 1), ("all_cores", cores)):
        res[name] = run_section(section, ["--batch-child", str(runs), str(w), str(repeats)], timeout=3600)
        if "status" in res[name]:
            return {"supported": True, "status": f"failed in {name}: {res[name]['status']}", "configs": res}
    one, many = res["single_core"], res["all_cores"]
    sps_1, sps_n = one["steps"] / one["wall"]["median"], many["steps"] / many["wall"]["median"]
    return {
        "supported": True,
        "status": "ok",
        "runs": runs,
        "cores": cores,
        "wall_s": many["wall"]["median"],
        "single_core_wall_s": one["wall"]["median"],
        "runs_per_s": runs / many["wall"]["median"],
        "single_core_runs_per_s": runs / one["wall"]["median"],
        "steps_per_s": sps_n,
        "single_core_steps_per_s": sps_1,
        "parallel_efficiency": sps_n / (cores * sps_1),
        "configs": res,
        "note": note,
    }


def dynamics_ns(plant: Any, x0: Any, t0: float, calls: int, repeats: int) -> list[float]:
    """ns per evaluation of a vector plant's dynamics kernel (``F`` and ``G`` at a state; what the vector loop
    calls ``1 + 4 n_sub`` times a sample: the nominal model and the RK4 stages), in a compiled loop of ``calls``
    evaluations at ``q = q0 + 1e-7 k``, ``q' = q0'`` and the true parameters (the C references' ``dynamics``
    mode makes the same evaluations); one figure per repeat, after a compiling call."""
    import numpy as np

    from hosmc._jit import njit
    from hosmc.simulator import with_error_counters

    dyn = plant.kernels.dynamics
    n_in = plant.m

    @njit(cache=False)
    def loop(calls, t0, q0, qd0, p, W):  # noqa: ANN001, ANN202 - numba types
        n = q0.shape[0]
        q = np.empty(n)
        qd = np.empty(n)
        F = np.empty(n)
        G = np.zeros((n, n_in))
        acc = 0.0
        for k in range(calls):
            for i in range(n):
                q[i] = q0[i] + 1e-7 * k
                qd[i] = qd0[i]
            dyn(t0, q, qd, p, F, G, W)
            acc += F[0] + G[0, n_in - 1]
        return acc

    p = with_error_counters(plant.p_true)
    W = np.zeros(max(int(plant.n_work), 1))
    q0, qd0 = np.array(x0[0], dtype=float), np.array(x0[1], dtype=float)
    loop(10, t0, q0, qd0, p, W)  # compiles
    out = []
    for _ in range(repeats):
        t_start = time.perf_counter()
        loop(calls, t0, q0, qd0, p, W)
        out.append((time.perf_counter() - t_start) * 1e9 / calls)
    return out
