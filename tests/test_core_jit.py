"""Compiled (numba) and plain-Python paths agree on full closed-loop runs; specialize=True is bit-identical."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import hosmc
import hosmc._jit
from hosmc.controllers import scalar_controllers

# The same source runs in this process (compiled) and in a subprocess under HOSMC_DISABLE_JIT=1.
SCENARIO_SRC = '''
import math
import numpy as np
import hosmc
from hosmc.controllers import scalar_controllers


def run_all():
    """Every registered controller on the setpoint scenario (2 s); returns {name: SimResult}."""
    plant = hosmc.inverted_pendulum()
    rho = hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),))
    d_u = hosmc.pulse(1000.0, 0.5, 1e-3)
    return {
        name: hosmc.simulate(plant, name, x0=(math.pi / 8, 0.0), T=2.0, Ts=1e-3, rho=rho, d_u=d_u)
        for name in sorted(scalar_controllers())
    }


def flatten(results):
    out = {}
    for name, r in results.items():
        out[f"{name}|t"] = r.t
        out[f"{name}|status"] = np.array(r.status)
        out[f"{name}|cstate"] = np.array(list(r.controller_state.values()), dtype=float)
        for sig, v in r.signals.items():
            out[f"{name}|{sig}"] = v
    return out
'''

SUBPROCESS_MAIN = """
import sys
import hosmc._jit, hosmc.simulator
assert hosmc._jit.JIT_ENABLED is False, "JIT still enabled"
assert hosmc.simulator.closed_loop is hosmc.simulator._closed_loop, "loop is compiled"
ns = {}
exec(open(sys.argv[1]).read(), ns)
import numpy as np
np.savez(sys.argv[2], jit_enabled=np.array(hosmc._jit.JIT_ENABLED), **ns["flatten"](ns["run_all"]()))
"""


def scenario():
    ns: dict = {}
    exec(SCENARIO_SRC, ns)  # noqa: S102 - test-local source
    return ns


@pytest.mark.skipif(not hosmc._jit.JIT_ENABLED, reason="this process must run compiled")
def test_compiled_and_python_paths_agree(tmp_path):
    """Every controller, 2 s of the setpoint scenario with rho and the 1000 N pulse: all signals agree to 1e-12."""
    src = tmp_path / "scenario.py"
    src.write_text(SCENARIO_SRC)
    out = tmp_path / "nojit.npz"
    env = dict(os.environ, HOSMC_DISABLE_JIT="1")
    proc = subprocess.run(
        [sys.executable, "-c", SUBPROCESS_MAIN, str(src), str(out)], env=env, capture_output=True, text=True,
        timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    ns = scenario()
    compiled = ns["flatten"](ns["run_all"]())
    with np.load(out) as z:
        plain = {k: z[k] for k in z.files}
    assert not bool(plain.pop("jit_enabled"))
    assert set(plain) == set(compiled)
    assert len({k.split("|")[0] for k in compiled}) == len(scalar_controllers())
    for key, v in compiled.items():
        if key.endswith("|status"):
            assert str(plain[key]) == str(v) == "ok", key
            continue
        assert plain[key].shape == v.shape, key
        np.testing.assert_allclose(plain[key], v, rtol=1e-12, atol=1e-12, err_msg=key)


@pytest.mark.parametrize("name", ["apid_tosmc", "atosmc"])
def test_specialize_is_bit_identical(name):
    """simulate(..., specialize=True) (callees inlined, the default) gives exactly the same bits as the
    first-class loop."""
    plant = hosmc.inverted_pendulum()
    rho = hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, np.pi / 2),))
    kw = dict(x0=(np.pi / 8, 0.0), T=1.0, Ts=1e-3, rho=rho, d_u=hosmc.pulse(1000.0, 0.5, 1e-3))
    a = hosmc.simulate(plant, name, specialize=False, **kw)
    b = hosmc.simulate(plant, name, specialize=True, **kw)
    assert a.status == b.status == "ok"
    assert a.signals.keys() == b.signals.keys()
    for k in a.signals:
        assert np.array_equal(a[k], b[k]), k
    assert a.controller_state == b.controller_state
