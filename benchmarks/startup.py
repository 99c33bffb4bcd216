"""Item 5: time from a fresh process to the first finished run, with and without the compile cache.

A new Python process imports hosmc and runs the paper's setpoint scenario (10 s at Ts = 1e-4) once. The
parent takes ``time.monotonic()`` just before starting the process; the child takes it when
``simulate()`` has returned (CLOCK_MONOTONIC is system-wide on Linux, so the two are comparable), and
reports its own breakdown. The numba cache lives in a temporary ``NUMBA_CACHE_DIR``: empty for the
"cold" start (everything compiled), then populated by that run for the "cached" starts. The repository's
own ``__pycache__`` is never touched. hosmc keys its cache by the code (``hosmc._jit.cache_dir``), so the
cold start is also what the first process after any edit of the package pays.

Three cases:

* ``default``: the specialised loop (plant and controller inlined), cached on disk per plant and controller
  (:mod:`hosmc.specialize_cache`);
* ``first_class``: ``specialize=False``, the loop compiled once for every plant and controller;
* ``plant_change``: a user plant in its own file (the pendulum's equations), run once, then its ``F`` edited:
  the first run after the edit compiles the specialised loop of the new plant (the rest of the cache stays
  warm), and the run after that loads it.

``numba_floor_s`` is what any process pays before its first cached numba function returns (importing numba,
initialising its compiler and its extensions, loading one trivial function from the disk cache): no hosmc
start can be shorter.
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
from pathlib import Path
from typing import Any

from .common import ROOT, emit, summary

CHILD = r"""
import time
t_start = time.monotonic()
import math
import hosmc
t_import = time.monotonic()
{plant}
r = hosmc.simulate(plant, hosmc.APIDTOSMC(), specialize={spec}, x0=(math.pi / 8, 0.0), T=10.0,
                   Ts=1e-4, rho=hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),)),
                   d_u=hosmc.pulse(1000.0, 2.5, 1e-3))
t_done = time.monotonic()
import json
print(json.dumps({{"t_start": t_start, "t_import": t_import, "t_done": t_done, "loop_s": r.wall_time_s,
                  "status": r.status}}))
"""

PENDULUM = "plant = hosmc.inverted_pendulum()"
USER = "import bench_user_plant as m\nplant = hosmc.Plant('user_pendulum', m.F, m.G, m.Params())"

# the pendulum's equations in a user's file; {edit} changes F between the runs
USER_PLANT = '''
import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Params:
    mc: float = 1.0
    m: float = 0.1
    l: float = 0.5
    g: float = 9.81


def F(t, x, xd, p):
    c = math.cos(x)
    num = p.g * math.sin(x) - c * p.m * p.l * xd * xd * math.sin(x) / (p.mc + p.m)
    return num / (p.l * (4.0 / 3.0 - p.m * c * c / (p.mc + p.m))){edit}


def G(t, x, xd, p):
    c = math.cos(x)
    return -(c / (p.mc + p.m)) / (p.l * (4.0 / 3.0 - p.m * c * c / (p.mc + p.m)))
'''

FLOOR = r"""
import time
t0 = time.monotonic()
import numba
from floor_probe import f
f(1.0)
print(time.monotonic() - t0, sum(f.stats.cache_hits.values()))
"""
FLOOR_MODULE = "import numba\n\n\n@numba.njit(cache=True)\ndef f(x):\n    return x + 1.0\n"


def _start(spec: bool, cache_dir: str, plant: str = PENDULUM, path: str | None = None) -> dict[str, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    if path is not None:
        env["PYTHONPATH"] = os.pathsep.join([path, env.get("PYTHONPATH", "")])
    env.pop("HOSMC_DISABLE_JIT", None)
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-c", CHILD.format(spec=spec, plant=plant)], cwd=ROOT, env=env,
                          capture_output=True, text=True, check=True)  # fmt: skip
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


def _floor(reps: int) -> dict[str, Any]:
    tmp = Path(tempfile.mkdtemp(prefix="hosmc-numba-floor-"))
    try:
        (tmp / "floor_probe.py").write_text(FLOOR_MODULE)
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp / "cache"), PYTHONPATH=str(tmp))
        times = []
        for i in range(reps + 1):
            out = subprocess.run([sys.executable, "-c", FLOOR], cwd=tmp, env=env, capture_output=True, text=True,
                                 check=True).stdout.split()  # fmt: skip
            if i:  # the first fills the cache
                assert out[1] == "1", "the probe was not loaded from the cache"
                times.append(float(out[0]))
        return summary(times)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _case(spec: bool, reps: int) -> dict[str, Any]:
    cache = tempfile.mkdtemp(prefix="hosmc-numba-cache-")
    try:
        cold = _start(spec, cache)
        warm = [_start(spec, cache) for _ in range(reps)]
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    parts = {k: summary([w[k] for w in warm])["median"] for k in warm[0]}
    return {
        "cold_s": cold["to_first_result_s"],
        "cold_breakdown": cold,
        "cached_s": summary([w["to_first_result_s"] for w in warm])["median"],
        "cached": summary([w["to_first_result_s"] for w in warm]),
        "cached_breakdown_median": parts,
    }


def _plant_change() -> dict[str, Any]:
    """A user plant edited between processes: the run after the edit compiles its loop, the next loads it."""
    cache = tempfile.mkdtemp(prefix="hosmc-numba-cache-")
    tmp = Path(tempfile.mkdtemp(prefix="hosmc-user-plant-"))
    module = tmp / "bench_user_plant.py"
    try:
        module.write_text(USER_PLANT.format(edit=""))
        first = _start(True, cache, USER, str(tmp))  # everything cold
        warm = _start(True, cache, USER, str(tmp))
        module.write_text(USER_PLANT.format(edit=" + 0.0 * xd"))
        edited = _start(True, cache, USER, str(tmp))
        after = _start(True, cache, USER, str(tmp))
    finally:
        shutil.rmtree(cache, ignore_errors=True)
        shutil.rmtree(tmp, ignore_errors=True)
    return {
        "first_s": first["to_first_result_s"],
        "cached_s": warm["to_first_result_s"],
        "after_edit_s": edited["to_first_result_s"],
        "compile_after_edit_s": edited["to_first_result_s"] - warm["to_first_result_s"],
        "cached_after_edit_s": after["to_first_result_s"],
        "after_edit_breakdown": edited,
    }


def main(quick: bool) -> dict[str, Any]:
    reps = 3 if quick else 7
    out: dict[str, Any] = {"default": _case(True, reps), "first_class": _case(False, reps)}
    out["plant_change"] = _plant_change()
    out["numba_floor_s"] = _floor(reps)
    out["cached"] = out["default"]["cached_s"]
    out["cold"] = out["default"]["cold_s"]
    out["note"] = (
        "cold = empty NUMBA_CACHE_DIR (one start); cached = the same cache, populated (median of repeats); "
        "default = the specialised loop cached per plant and controller, first_class = specialize=False"
    )
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    emit(main(ap.parse_args().quick))
