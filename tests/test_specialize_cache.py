"""The specialised loop is the default and is cached on disk: a new process loads its machine code, a user plant
that changes is compiled again (never run stale), and what cannot be imported again runs the first-class loop.

The subprocess tests use hosmc's own cache directory (as a user does), so after their first run they load
from disk and stay fast; their user plant lives in a module of a fixed name in a temporary directory.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import os
import subprocess
import sys
import types
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import hosmc
from hosmc import _jit, batch, simulator, specialize_cache
from hosmc.realtime import RealtimeController

pytestmark = pytest.mark.skipif(not _jit.JIT_ENABLED, reason="the disk cache holds compiled code")

SRC = Path(hosmc.__file__).parent.parent

RUN = """
import json, math, sys
import hosmc
from hosmc import simulator
{prelude}
setup = simulator.prepare(plant, hosmc.SMC(), x0=(0.2, 0.0), T=0.05, Ts=1e-3, d_u=hosmc.Signal(offset=0.3))
r = simulator.run_setup(setup)
spec = simulator.specialized(setup)
out = {{"x": [v.hex() for v in r.signals["x"]], "u": [v.hex() for v in r.signals["u"]], "status": str(r.status),
        "specialized": spec is not None}}
if spec is not None:
    out["hits"] = sum(spec.run.stats.cache_hits.values())
    out["misses"] = sum(spec.run.stats.cache_misses.values())
    out["file"] = spec.__file__
if {first_class}:
    f = simulator.run_setup(setup, specialize=False)
    out["x_first_class"] = [v.hex() for v in f.signals["x"]]
print(json.dumps(out))
"""

PENDULUM = "plant = hosmc.inverted_pendulum()"

USER_PLANT = '''
import math
from dataclasses import dataclass

K = {K}


@dataclass(frozen=True)
class P:
    w2: float = 4.0
    b: float = 1.5


def F(t, x, xd, p):
    return -p.w2 * x + {F_extra}K * math.sin(x)


def G(t, x, xd, p):
    return p.b
'''


def _child(tmp: Path, prelude: str, first_class: bool = False) -> dict:
    script = tmp / "child.py"
    script.write_text(RUN.format(prelude=prelude, first_class=first_class))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(SRC), str(tmp)]))
    for k in ("HOSMC_DISABLE_JIT", "NUMBA_DISABLE_JIT"):
        env.pop(k, None)
    proc = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=600,
                          cwd=tmp)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _hex(r: hosmc.SimResult, name: str) -> list[str]:
    return [v.hex() for v in r.signals[name]]


def test_a_new_process_loads_the_specialised_loop_from_disk_with_the_first_class_bits(tmp_path):
    _child(tmp_path, PENDULUM)  # fills the cache if this code has not run it yet
    warm = _child(tmp_path, PENDULUM)
    assert warm["specialized"]
    assert warm["hits"] == 1 and warm["misses"] == 0, warm  # machine code loaded, nothing compiled
    assert Path(warm["file"]).parent.parent == _jit.cache_dir()  # under the directory named by the code
    setup = simulator.prepare(hosmc.inverted_pendulum(), hosmc.SMC(), x0=(0.2, 0.0), T=0.05, Ts=1e-3,
                              d_u=hosmc.Signal(offset=0.3))  # fmt: skip
    ref = simulator.run_setup(setup, specialize=False)
    assert warm["x"] == _hex(ref, "x") and warm["u"] == _hex(ref, "u")


def test_a_user_plant_edited_between_processes_runs_its_new_code(tmp_path):
    module = tmp_path / "hosmc_probe_user_plant.py"
    prelude = "import hosmc_probe_user_plant as m\nplant = hosmc.Plant('probe', m.F, m.G, m.P())"
    runs = []
    # the function's own code changes (a constant it reads: test_the_digest_follows_code_constants_and_helpers)
    for K, extra in (("1.0", ""), ("1.0", "0.5 * xd + ")):
        module.write_text(USER_PLANT.format(K=K, F_extra=extra))
        out = _child(tmp_path, prelude, first_class=True)
        assert out["specialized"]
        assert out["x"] == out["x_first_class"]  # the specialised loop runs the file as it is now
        runs.append(out)
    assert runs[0]["file"] != runs[1]["file"]
    assert runs[0]["x"] != runs[1]["x"]


@dataclass(frozen=True)
class _Lin:
    a: float = 3.0


def test_a_lambda_plant_runs_the_first_class_loop_with_the_same_bits():
    plant = hosmc.Plant("lam", lambda t, x, xd, p: -p.a * x, lambda t, x, xd, p: 1.0, _Lin())
    assert specialize_cache.plant_module(plant) is None
    setup = simulator.prepare(plant, hosmc.SMC(), x0=(0.2, 0.0), T=0.05, Ts=1e-3)
    assert simulator.specialized(setup) is None
    default = hosmc.simulate(plant, hosmc.SMC(), x0=(0.2, 0.0), T=0.05, Ts=1e-3)
    first_class = hosmc.simulate(plant, hosmc.SMC(), x0=(0.2, 0.0), T=0.05, Ts=1e-3, specialize=False)
    assert _hex(default, "x") == _hex(first_class, "x") and _hex(default, "u") == _hex(first_class, "u")
    b = batch.run_batch([setup, setup], workers=1)
    assert np.array_equal(b.final_x, [first_class.final_state[0]] * 2)


def _interactive_function():
    """A function as an interactive session defines it: in ``__main__`` without a source file."""
    mod = types.ModuleType("hosmc_probe_interactive")
    exec("def F(t, x, xd, p):\n    return -x\n", mod.__dict__)  # noqa: S102 - a fixed test source
    sys.modules[mod.__name__] = mod
    return mod.F


def _closure(k):
    def F(t, x, xd, p):
        return -k * x

    return F


def _exec_in_this_file():
    ns = {"__name__": __name__}
    exec("def F(t, x, xd, p):\n    return -x\n", ns)  # noqa: S102 - a fixed test source
    return ns["F"]


@pytest.mark.parametrize(("make", "why"), [
    (lambda: (lambda t, x, xd, p: -x), "lambda"),
    (_interactive_function, "no source file"),
    (lambda: _closure(2.0), "inside another function"),
    (_exec_in_this_file, "does not come from"),
])  # fmt: skip
def test_functions_another_process_cannot_import_are_not_cached(make, why):
    with pytest.raises(specialize_cache.NotCacheableError, match=why):
        specialize_cache.locate(make())


def test_the_digest_follows_code_constants_and_helpers():
    src = "K = {K}\ndef h(x):\n    return {h}\ndef F(t, x, xd, p):\n    return K * h(x)\n"

    def digest_of(**kw):
        ns: dict = {"__name__": "probe"}
        exec(src.format(**kw), ns)  # noqa: S102 - a fixed test source
        return specialize_cache.digest(ns["F"])

    base = digest_of(K=1.0, h="x * x")
    assert digest_of(K=1.0, h="x * x") == base  # the same code in another module object: the same key
    assert digest_of(K=2.0, h="x * x") != base  # a constant the function reads
    assert digest_of(K=1.0, h="x * x * x") != base  # a helper it calls
    arr = types.ModuleType("probe_arrays")
    arr.T = np.arange(3.0)
    ns = {"__name__": "probe", "tab": arr}
    exec("def F(t, x, xd, p):\n    return tab.T[0]\n", ns)  # noqa: S102 - a fixed test source
    before = specialize_cache.digest(ns["F"])
    arr.T = np.arange(3.0) + 1.0  # a table read through a module
    assert specialize_cache.digest(ns["F"]) != before


def test_the_specialised_loop_is_the_default_of_single_runs_batches_and_the_realtime_step(monkeypatch):
    assert simulator.DEFAULT_SPECIALIZE is True
    assert inspect.signature(hosmc.simulate).parameters["specialize"].default is None  # one axis: the default
    for fn in (simulator.run_setup, batch.run_batch):
        assert inspect.signature(fn).parameters["specialize"].default is simulator.DEFAULT_SPECIALIZE
    plant = hosmc.inverted_pendulum()
    setup = simulator.prepare(plant, hosmc.SMC(), x0=(0.2, 0.0), T=0.02, Ts=1e-3)
    spec = simulator.specialized(setup)
    assert spec is not None
    calls: list[str] = []
    for name in ("run", "batch_serial"):  # spies on the generated entry points: the default path calls them
        fn = getattr(spec, name)
        monkeypatch.setattr(spec, name, lambda *a, fn=fn, name=name: (calls.append(name), fn(*a))[1])
    r = hosmc.simulate(plant, hosmc.SMC(), x0=(0.2, 0.0), T=0.02, Ts=1e-3)
    b = batch.run_batch([setup], workers=1)
    assert calls == ["run", "batch_serial"]
    assert b.final_x[0] == r.final_state[0]
    rt = RealtimeController(plant, hosmc.SMC(), Ts=1e-3)
    assert rt._kernel.__module__.startswith("hosmc_rt_")  # the step of a generated, disk-cached module
    assert math.isfinite(rt.step(0.0, 0.2, 0.0))


def test_generated_files_are_complete_and_never_rewritten(tmp_path):
    path = tmp_path / "m.py"
    specialize_cache._write(path, "x = 1\n")
    stamp = path.stat().st_mtime_ns
    specialize_cache._write(path, "x = 2\n")  # another process's copy of the same key: the file is kept
    assert path.read_text() == "x = 1\n" and path.stat().st_mtime_ns == stamp
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_a_parameter_dataclass_with_other_fields_is_another_module():
    @dataclass(frozen=True)
    class Q:
        w2: float = 4.0
        b: float = 1.0

    from conftest import OscParams, osc_F, osc_G

    a = hosmc.Plant("a", osc_F, osc_G, OscParams())
    q = hosmc.Plant("q", osc_F, osc_G, Q())
    assert dataclasses.fields(Q()) != dataclasses.fields(OscParams())
    assert specialize_cache._plant_key(a)[0] != specialize_cache._plant_key(q)[0]
