"""The loop's tests under ``NUMBA_BOUNDSCHECK=1``: compiled code then checks every array index, as plain Python
does, so an index outside its array anywhere in the loop or its kernels fails a test instead of reading or
writing other memory. The registration trial step (``test_contracts_registration``) is the fast check of the
same rule for controllers; this one covers every branch the loop tests take."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import hosmc
import hosmc._jit

HERE = Path(__file__).parent
#: the loop's own tests: interface, statuses, actuator chain, estimator stage
LOOP_TESTS = ["test_loop_interface.py", "test_core_status.py", "test_loop_actuator_chain.py", "test_loop_estimator.py"]

# a controller whose out-of-bounds write happens on a branch the trial sample (t = 0) does not take
LATE_WRITE = r"""
import dataclasses, sys
import numpy as np
import hosmc
from hosmc.controllers import ControllerParams


def late_step(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    info[0] = x
    if t > 0.05:
        info[int(p.k)] = x_dot
    return -p.k * x


@dataclasses.dataclass(frozen=True)
class Late(ControllerParams):
    NAME = "late"
    LABEL = "late"
    INFO_NAMES = ("a",)
    kernel = staticmethod(late_step)
    k: float = 4.0

    def initial_state(self):
        return np.zeros(0)


r = hosmc.simulate(hosmc.inverted_pendulum(), Late(), x0=(0.1, 0.0), T=0.1, Ts=1e-3)
print("status", r.status.value, r.fail_reason)
"""


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=str(Path(hosmc.__file__).parent.parent), **extra)
    env.pop("HOSMC_DISABLE_JIT", None)
    env.pop("NUMBA_DISABLE_JIT", None)
    return env


def test_bounds_checked_code_has_a_cache_of_its_own() -> None:
    """numba's cache index does not tell the two apart: code without checks must never be loaded for a
    bounds-checked run."""
    code = "import hosmc._jit as j; print(j.cache_dir())"
    env = _env(NUMBA_BOUNDSCHECK="1")
    checked = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert checked.stdout.strip() == f"{hosmc._jit.cache_dir()}-boundscheck"


@pytest.mark.slow
@pytest.mark.skipif(not hosmc._jit.JIT_ENABLED, reason="bounds checks of compiled code")
def test_loop_tests_pass_with_bounds_checks() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", "-m", "not slow", *LOOP_TESTS],
        cwd=HERE, env=_env(NUMBA_BOUNDSCHECK="1"), capture_output=True, text=True, timeout=1800,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert " passed" in proc.stdout.strip().splitlines()[-1]


@pytest.mark.slow
@pytest.mark.skipif(not hosmc._jit.JIT_ENABLED, reason="bounds checks of compiled code")
def test_bounds_checks_catch_what_the_trial_step_cannot_see() -> None:
    """A write past ``info`` on a later branch: unchecked, the run reports ok; checked, it is the
    controller's user error."""
    runs = {}
    for flag in ("0", "1"):
        proc = subprocess.run([sys.executable, "-c", LATE_WRITE], env=_env(NUMBA_BOUNDSCHECK=flag),
                              capture_output=True, text=True, timeout=900)  # fmt: skip
        assert proc.returncode == 0, proc.stderr[-2000:]
        runs[flag] = proc.stdout.strip().splitlines()[-1]
    assert runs["0"] == "status ok"
    assert runs["1"].startswith("status user_error controller 'late': its step raised an exception: IndexError")
