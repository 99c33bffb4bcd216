"""Item 4: the cost of one controller step called from Python, as a real-time loop would call it.

:class:`hosmc.realtime.RealtimeController` (APID-TOSMC, pendulum nominal model, Ts = 1e-4) is fed the
measurements of the paper's setpoint run (precomputed by :func:`hosmc.simulate`, so the controller sees
realistic values and takes its real branches) one sample at a time: measurement in, control out, state
kept. Every call is timed with ``time.perf_counter_ns``; the percentiles are over 100,000 calls after a
warm-up. The timer's own cost (two back-to-back reads) is measured and reported, not subtracted. The
controls are checked against the simulation's, bit for bit: the timed calls did the real work.
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import numpy as np

from .common import emit, setpoint_kwargs

N_CALLS = 100_000


def _percentiles(ns: np.ndarray) -> dict[str, float]:
    us = ns / 1e3
    return {
        "median": float(np.median(us)),
        "p90": float(np.percentile(us, 90)),
        "p99": float(np.percentile(us, 99)),
        "p999": float(np.percentile(us, 99.9)),
        "max": float(us.max()),
        "mean": float(us.mean()),
    }


def main(quick: bool) -> dict[str, Any]:
    import hosmc
    from hosmc.realtime import RealtimeController

    Ts = 1e-4
    P, C = hosmc.inverted_pendulum(), hosmc.APIDTOSMC()
    ref = hosmc.simulate(P, C, **setpoint_kwargs(T=10.0, Ts=Ts))
    t_s, x_s, xd_s = ref.t.tolist(), ref["x_meas"].tolist(), ref["x_dot_meas"].tolist()
    u_ref = ref["u"]

    t_build = time.perf_counter()
    rt = RealtimeController(P, C, Ts)
    t_build = time.perf_counter() - t_build
    step = rt.step  # bound once, as a control loop would
    clock = time.perf_counter_ns

    # warm-up on the first samples, then restart from the initial state for the timed pass
    for k in range(10_000):
        step(t_s[k], x_s[k], xd_s[k])
    rt.reset()

    lat = np.empty(N_CALLS, dtype=np.int64)
    u = np.empty(N_CALLS)
    for k in range(N_CALLS):
        t0 = clock()
        uk = step(t_s[k], x_s[k], xd_s[k])
        lat[k] = clock() - t0
        u[k] = uk
    matches = bool(np.array_equal(u, u_ref[:N_CALLS]))

    # the same calls without a timer around each: the mean cost when the loop is not instrumented
    rt.reset()
    t0 = time.perf_counter()
    for k in range(N_CALLS):
        step(t_s[k], x_s[k], xd_s[k])
    bulk_us = (time.perf_counter() - t0) / N_CALLS * 1e6

    # the timer's own cost, and the compiled kernel called directly (what the wrapper method adds)
    timer = np.empty(N_CALLS, dtype=np.int64)
    for k in range(N_CALLS):
        t0 = clock()
        timer[k] = clock() - t0
    kern, buf = rt._kernel, rt._buf
    rt.reset()
    direct = np.empty(N_CALLS, dtype=np.int64)
    for k in range(N_CALLS):
        t0 = clock()
        kern(buf, t_s[k], Ts, x_s[k], xd_s[k], 0.0, 0.0, 0.0, math.nan)  # u_prev not given, as step() passes it
        direct[k] = clock() - t0

    p = _percentiles(lat)
    return {
        "calls": N_CALLS,
        "controller": "APID-TOSMC",
        "Ts": Ts,
        "median": p["median"],
        "p99": p["p99"],
        "p999": p["p999"],
        "all_us": p,
        "mean_uninstrumented_us": bulk_us,
        "timer_overhead_us": _percentiles(timer),
        "kernel_direct_us": _percentiles(direct),
        "share_of_period": {
            "1kHz_median": p["median"] / 1000.0,
            "1kHz_p999": p["p999"] / 1000.0,
            "10kHz_median": p["median"] / 100.0,
            "10kHz_p999": p["p999"] / 100.0,
        },
        "controls_match_simulate": matches,
        "build_s": t_build,
        "note": "per-call times include one perf_counter_ns pair (see timer_overhead_us); GC left enabled",
    }


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    emit(main(ap.parse_args().quick))
