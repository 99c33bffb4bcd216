"""The scalar loop evaluates each smooth disturbance once per distinct time: at the sample (recorded, and the first
RK4 stage's), and at the middle and the end of every sub-step (the second and third stages share the middle; the end
is also the next sub-step's start). Counted in plain Python (``HOSMC_DISABLE_JIT=1``, where the loop calls the
module's functions by name), whose bits are the compiled loops'."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import hosmc

#: the run, as source for the child process and evaluated here
CASE = ("hosmc.inverted_pendulum(), 'smc', x0=(0.1, 0.0), T=5e-3, Ts=1e-3, n_sub=2, "
        "rho=hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, 2.0),)), d_u=hosmc.pulse(5.0, 0.002, 0.0015)")

PLAIN = f"""
import json, hosmc
from hosmc import simulator
evaluated = []
smooth = simulator.signal_smooth
def counted(sig, t):
    evaluated.append(t)
    return smooth(sig, t)
simulator.signal_smooth = counted
r = hosmc.simulate({CASE})
print(json.dumps({{"evaluated": len(evaluated), **{{k: r[k].tolist() for k in ("x", "rho", "d_u")}}}}))
"""


def test_each_smooth_disturbance_is_evaluated_once_per_distinct_time() -> None:
    env = {**os.environ, "HOSMC_DISABLE_JIT": "1", "PYTHONPATH": str(Path(hosmc.__file__).parents[1])}
    out = subprocess.run([sys.executable, "-c", PLAIN], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    n_steps, n_sub, signals = 5, 2, 2  # rho and d_u
    # every sample t_0 .. t_N, then two times (middle, end) per sub-step of the N periods
    assert got["evaluated"] == signals * ((n_steps + 1) + 2 * n_sub * n_steps)
    r = eval(f"hosmc.simulate({CASE})", {"hosmc": hosmc})  # noqa: S307 - the constant above
    for name in ("x", "rho", "d_u"):  # the same bits as the compiled default loop
        assert np.array_equal(np.array(got[name]), r[name]), name
