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

``arm_default`` and ``arm_first_class``: the same for the two-link arm of :mod:`benchmarks.arm` (a plant with
several axes; its first-class loop is ``specialize=False``).

``core_install`` is the default case in a fresh venv with only hosmc's core dependencies (numpy, numba,
rocket-fft, the versions of this environment): without SciPy, which rocket-fft imports when it is there.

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

# the two-link arm of benchmarks/arm.py (APID-TOSMC per joint, 10 s at Ts = 1e-3): the start of a plant with
# several axes; the benchmark module's own import is timed apart and not counted in the first run
ARM_CHILD = r"""
import time
t_start = time.monotonic()
import hosmc
t_import = time.monotonic()
from benchmarks import arm
t_bench = time.monotonic()
r = arm.hosmc_run("apid_tosmc", specialize={spec})
t_done = time.monotonic()
import json
print(json.dumps({{"t_start": t_start, "t_import": t_import, "t_done": t_done - (t_bench - t_import),
                  "loop_s": r.wall_time_s, "status": r.status}}))
"""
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
t1 = time.monotonic()
from numba.core import entrypoints
entrypoints.init_all()  # what numba runs before its first compilation or cache load: every numba_extensions hook
t2 = time.monotonic()
from floor_probe import f
f(1.0)
t3 = time.monotonic()
print(t3 - t0, sum(f.stats.cache_hits.values()), t1 - t0, t2 - t1, t3 - t2)
"""
FLOOR_MODULE = "import numba\n\n\n@numba.njit(cache=True)\ndef f(x):\n    return x + 1.0\n"


def _start(spec: bool, cache_dir: str, plant: str = PENDULUM, path: str | None = None,
           python: str = sys.executable, child: str = CHILD) -> dict[str, float]:  # fmt: skip
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    if path is not None:
        env["PYTHONPATH"] = os.pathsep.join([path, env.get("PYTHONPATH", "")])
    env.pop("HOSMC_DISABLE_JIT", None)
    t0 = time.monotonic()
    proc = subprocess.run([python, "-c", child.format(spec=spec, plant=plant)], cwd=ROOT, env=env,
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
    """numba's own start: the whole probe process's time to its first cached call, and its parts (``import
    numba``; the ``numba_extensions`` entry points of the installed packages, e.g. rocket-fft, which numba loads
    before its first compilation or cache load; then the first call of one trivial cached function, which pays
    numba's typing and target set-up). ``after_import_s`` (extensions + first call) is the part comparable with
    a first ``simulate()`` after ``import hosmc``."""
    tmp = Path(tempfile.mkdtemp(prefix="hosmc-numba-floor-"))
    try:
        (tmp / "floor_probe.py").write_text(FLOOR_MODULE)
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp / "cache"), PYTHONPATH=str(tmp))
        rows = []
        for i in range(reps + 1):
            out = subprocess.run([sys.executable, "-c", FLOOR], cwd=tmp, env=env, capture_output=True, text=True,
                                 check=True).stdout.split()  # fmt: skip
            if i:  # the first fills the cache
                assert out[1] == "1", "the probe was not loaded from the cache"
                rows.append([float(v) for v in (out[0], out[2], out[3], out[4])])
        out_d = summary([r[0] for r in rows])
        for j, key in ((1, "import_numba_s"), (2, "extensions_s"), (3, "first_cached_call_s")):
            out_d[key] = summary([r[j] for r in rows])["median"]
        out_d["after_import_s"] = summary([r[2] + r[3] for r in rows])["median"]
        return out_d
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _case(spec: bool | None, reps: int, path: str | None = None, python: str = sys.executable,
          child: str = CHILD) -> dict[str, Any]:  # fmt: skip
    cache = tempfile.mkdtemp(prefix="hosmc-numba-cache-")
    try:
        cold = _start(spec, cache, path=path, python=python, child=child)
        warm = [_start(spec, cache, path=path, python=python, child=child) for _ in range(reps)]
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


#: The core install (README): hosmc needs these and nothing else.
CORE = ("numpy", "numba", "rocket-fft")


def _core_install(reps: int) -> dict[str, Any]:
    """The default case again in a fresh venv holding only the core dependencies, at the versions of this
    environment (hosmc from the source tree): the start a user of the core install gets, without SciPy, whose
    presence makes rocket-fft import ``scipy.fft`` when numba loads its extensions."""
    from importlib.metadata import version

    tmp = Path(tempfile.mkdtemp(prefix="hosmc-core-venv-"))
    try:
        venv = tmp / "venv"
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, capture_output=True)
        py = str(venv / "bin" / "python")
        pins = [f"{name}=={version(name)}" for name in CORE]
        pip = subprocess.run([py, "-m", "pip", "install", "--quiet", *pins], capture_output=True, text=True)
        if pip.returncode != 0:
            return {"status": f"not run: pip install {' '.join(pins)} failed ({pip.stderr.strip()[-200:]})"}
        probe = subprocess.run([py, "-c", "import importlib.util as u; print(u.find_spec('scipy') is None)"],
                               capture_output=True, text=True, check=True)  # fmt: skip
        out = _case(True, reps, path=str(ROOT / "src"), python=py)
        out["packages"] = pins
        out["scipy_absent"] = probe.stdout.strip() == "True"
        return out
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main(quick: bool) -> dict[str, Any]:
    reps = 3 if quick else 7
    out: dict[str, Any] = {"default": _case(True, reps), "first_class": _case(False, reps),
                           "arm_default": _case(None, reps, child=ARM_CHILD),
                           "arm_first_class": _case(False, reps, child=ARM_CHILD)}  # fmt: skip
    out["plant_change"] = _plant_change()
    out["numba_floor_s"] = _floor(reps)
    out["core_install"] = _core_install(reps)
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
