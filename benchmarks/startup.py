"""Item 5: time from a fresh process to the first finished run, with and without the compile cache.

A new Python process imports hosmc and runs the paper's setpoint scenario (10 s at Ts = 1e-4) once. The
parent takes ``time.monotonic()`` just before starting the process; the child takes it when
``simulate()`` has returned (CLOCK_MONOTONIC is system-wide on Linux, so the two are comparable), and
reports its own breakdown. The numba cache lives in a temporary ``NUMBA_CACHE_DIR``: empty for the
"cold" start (everything compiled), then populated by that run for the "cached" starts. The repository's
own ``__pycache__`` is never touched. hosmc keys its cache by the code (``hosmc._jit.cache_dir``), so the
cold start is also what the first process after any edit of the package pays.

Both loops are measured: the default one is cached on disk; ``specialize=True`` is compiled in every
process by design, so its start-up pays the compilation whatever the cache holds.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from typing import Any

from .common import ROOT, emit, summary

CHILD = r"""
import time
t_start = time.monotonic()
import math
import hosmc
t_import = time.monotonic()
r = hosmc.simulate(hosmc.inverted_pendulum(), hosmc.APIDTOSMC(), specialize={spec}, x0=(math.pi / 8, 0.0), T=10.0,
                   Ts=1e-4, rho=hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),)),
                   d_u=hosmc.pulse(1000.0, 2.5, 1e-3))
t_done = time.monotonic()
import json
print(json.dumps({{"t_start": t_start, "t_import": t_import, "t_done": t_done, "loop_s": r.wall_time_s,
                  "status": r.status}}))
"""


def _start(spec: bool, cache_dir: str) -> dict[str, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    env.pop("HOSMC_DISABLE_JIT", None)
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-c", CHILD.format(spec=spec)], cwd=ROOT, env=env, capture_output=True, text=True, check=True
    )
    t_end = time.monotonic()
    d = json.loads(proc.stdout.strip().splitlines()[-1])
    return {
        "to_first_result_s": d["t_done"] - t0,
        "interpreter_s": d["t_start"] - t0,
        "import_s": d["t_import"] - d["t_start"],
        "first_run_s": d["t_done"] - d["t_import"],
        "loop_s": d["loop_s"],
        "process_exit_s": t_end - d["t_done"],
    }


def main(quick: bool) -> dict[str, Any]:
    reps = 3 if quick else 7
    out: dict[str, Any] = {}
    for name, spec in (("default", False), ("specialized", True)):
        cache = tempfile.mkdtemp(prefix="hosmc-numba-cache-")
        try:
            cold = _start(spec, cache)
            warm = [_start(spec, cache) for _ in range(reps)]
        finally:
            shutil.rmtree(cache, ignore_errors=True)
        parts = {k: summary([w[k] for w in warm])["median"] for k in warm[0]}
        out[name] = {
            "cold_s": cold["to_first_result_s"],
            "cold_breakdown": cold,
            "cached_s": summary([w["to_first_result_s"] for w in warm])["median"],
            "cached": summary([w["to_first_result_s"] for w in warm]),
            "cached_breakdown_median": parts,
        }
    out["cached"] = out["default"]["cached_s"]
    out["cold"] = out["default"]["cold_s"]
    out["note"] = "cold = empty NUMBA_CACHE_DIR (one start); cached = the same cache, populated (median of repeats)"
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    emit(main(ap.parse_args().quick))
