"""The specialised loop of plants with several axes is the default and is cached on disk: a new process loads the
machine code of the loop, its batch kernels and the real-time step (per-channel, multivariable and underactuated
laws), a user plant that changes is compiled again, and what cannot be imported again runs the first-class loop
with the same bits.

The subprocess tests use hosmc's own cache directory (as a user does), so after their first run they load from
disk and stay fast; their user plant lives in a module of a fixed name in a temporary directory.
"""

from __future__ import annotations

import inspect
import json
import math
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import hosmc
from hosmc import _jit, batch, simulator, specialize_cache, vector_batch, vector_loop, vector_realtime
from hosmc.vector_plant import VectorPlant
from hosmc.vector_realtime import VectorRealtimeController

pytestmark = pytest.mark.skipif(not _jit.JIT_ENABLED, reason="the disk cache holds compiled code")

SRC = Path(hosmc.__file__).parent.parent

#: The runs of both processes: the arm under a per-channel law and under a multivariable law, the crane under
#: an underactuated law (short horizons: the bits, not the physics).
SETUPS = """
import hosmc
from hosmc.arm import two_link_arm
from hosmc.controllers.hierarchical import AggregatedHSMC
from hosmc.controllers.multivariable import UnitVectorSMC
from hosmc.crane import overhead_crane
from hosmc.vector_loop import prepare_vector

ARM = dict(x0=((0.2, 0.8), (0.0, 0.0)), T=0.05, Ts=1e-3, d_u=(hosmc.Signal(offset=0.3), hosmc.Signal()),
           reference=(hosmc.Signal(offset=0.0), hosmc.Signal(offset=1.0)))
CRANE = dict(x0=((0.0, 0.0), (0.0, 0.0)), T=0.05, Ts=1e-3, reference=(hosmc.Signal(offset=1.0), hosmc.Signal()))


def setups():
    return {"arm": prepare_vector(two_link_arm(), hosmc.SMC(K=30.0), **ARM),
            "multivariable": prepare_vector(two_link_arm(), UnitVectorSMC(), **ARM),
            "crane": prepare_vector(overhead_crane(), AggregatedHSMC(), **CRANE)}
"""

RUN = """
import json
from hosmc import batch, vector_loop
from hosmc.vector_realtime import VectorRealtimeController
{setups}
def hexes(a):
    return [v.hex() for v in a.ravel()]

out = {{}}
for name, setup in setups().items():
    r = vector_loop.run_vector(setup)  # the default
    b = batch.run_batch([setup, setup], workers=1)
    spec = vector_loop.specialized(setup)
    rt = VectorRealtimeController(setup.plant, setup.laws[0] if len(setup.laws) == 1 else setup.laws, Ts=setup.Ts)
    out[name] = {{
        "q": hexes(r["q"]), "u": hexes(r["u"]), "status": str(r.status), "batch_q": hexes(b.final_x),
        "batch_iae": hexes(b.metrics["IAE"]), "specialized": spec is not None,
        "file": None if spec is None else spec.__file__, "rt_module": rt._kernel.__module__,
    }}
    if spec is not None:
        for fn in ("run", "batch_serial"):
            stats = getattr(spec, fn).stats
            out[name][fn] = [sum(stats.cache_hits.values()), sum(stats.cache_misses.values())]
        out[name]["rt"] = [sum(rt._kernel.stats.cache_hits.values()), sum(rt._kernel.stats.cache_misses.values())]
print(json.dumps(out))
"""

USER_PLANT = '''
from dataclasses import dataclass

K = {K}


@dataclass(frozen=True)
class P:
    a: float = 4.0
    b: float = 1.5


def F(t, q, qd, p, out):
    out[0] = -p.a * q[0] + {extra}K * q[1]
    out[1] = -p.a * q[1]


def G(t, q, qd, p, out):
    out[0, 0] = p.b
    out[1, 1] = p.b
'''

USER_RUN = """
import json
import hosmc
import hosmc_probe_vector_plant as m
from hosmc import vector_loop
from hosmc.vector_plant import VectorPlant

plant = VectorPlant("probe", m.F, m.G, m.P(), n=2, m=2)
setup = vector_loop.prepare_vector(plant, hosmc.SMC(), x0=((0.2, -0.1), (0.0, 0.0)), T=0.05, Ts=1e-3)
r = vector_loop.run_vector(setup)
f = vector_loop.run_vector(setup, specialize=False)
spec = vector_loop.specialized(setup)
print(json.dumps({"q": [v.hex() for v in r["q"].ravel()], "q_first_class": [v.hex() for v in f["q"].ravel()],
                  "specialized": spec is not None, "file": None if spec is None else spec.__file__}))
"""


def _child(tmp: Path, script_text: str) -> dict:
    script = tmp / "child.py"
    script.write_text(script_text)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(SRC), str(tmp)]))
    for k in ("HOSMC_DISABLE_JIT", "NUMBA_DISABLE_JIT"):
        env.pop(k, None)
    proc = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=900,
                          cwd=tmp)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _setups() -> dict:
    ns: dict = {}
    exec(SETUPS, ns)  # noqa: S102 - the fixed runs the child process runs too
    return ns["setups"]()


def _hex(a: np.ndarray) -> list[str]:
    return [v.hex() for v in np.asarray(a).ravel()]


def test_a_new_process_loads_the_vector_loops_from_disk_with_the_first_class_bits(tmp_path):
    script = RUN.format(setups=SETUPS)
    _child(tmp_path, script)  # fills the cache if this code has not run it yet
    warm = _child(tmp_path, script)
    for name, setup in _setups().items():
        out = warm[name]
        assert out["specialized"], name
        # machine code loaded, nothing compiled: the loop, the batch kernel and the real-time step
        assert out["run"] == [1, 0] and out["batch_serial"] == [1, 0] and out["rt"][1] == 0, (name, out)
        assert out["rt"][0] >= 1 and out["rt_module"].startswith("hosmc_vrt_"), (name, out)
        assert Path(out["file"]).parent.parent == _jit.cache_dir()  # under the directory named by the code
        ref = vector_loop.run_vector(setup, specialize=False)
        assert out["status"] == str(ref.status) == "ok", name
        assert out["q"] == _hex(ref["q"]) and out["u"] == _hex(ref["u"]), name
        b = batch.run_batch([setup, setup], workers=1, specialize=False)
        assert out["batch_q"] == _hex(b.final_x) and out["batch_iae"] == _hex(b.metrics["IAE"]), name
        assert out["batch_q"] == _hex(np.stack([ref.final_state[0]] * 2)), name  # a run alone, the same bits


def test_a_user_vector_plant_edited_between_processes_runs_its_new_code(tmp_path):
    module = tmp_path / "hosmc_probe_vector_plant.py"
    runs = []
    for extra in ("", "0.5 * qd[0] + "):  # the function's own code changes
        module.write_text(USER_PLANT.format(K="1.0", extra=extra))
        out = _child(tmp_path, USER_RUN)
        assert out["specialized"]
        assert out["q"] == out["q_first_class"]  # the specialised loop runs the file as it is now
        runs.append(out)
    assert runs[0]["file"] != runs[1]["file"]
    assert runs[0]["q"] != runs[1]["q"]


@dataclass(frozen=True)
class _Damped:
    a: float = 3.0


def _G(t, q, qd, p, out):  # noqa: ANN001, ANN202 - a plant function
    out[0, 0] = 1.0
    out[1, 1] = 1.0


def _closure_plant() -> VectorPlant:
    c = 0.5

    def F(t, q, qd, p, out):  # noqa: ANN001, ANN202 - a closure: its cell is not importable
        out[0] = -p.a * q[0] - c * qd[0]
        out[1] = -p.a * q[1]

    return VectorPlant("closure", F, _G, _Damped(), n=2, m=2)


def _lambda_plant() -> VectorPlant:
    return VectorPlant("lambda", lambda t, q, qd, p, out: None, _G, _Damped(), n=2, m=2)


@pytest.mark.parametrize("make", [_lambda_plant, _closure_plant])
def test_a_vector_plant_another_process_cannot_import_runs_the_first_class_loop_with_the_same_bits(make):
    plant = make()
    assert specialize_cache.vector_plant_module(plant) is None
    kw = dict(x0=((0.2, -0.1), (0.0, 0.0)), T=0.03, Ts=1e-3)
    setup = vector_loop.prepare_vector(plant, hosmc.SMC(), **kw)
    assert vector_loop.specialized(setup) is None
    default = hosmc.simulate(plant, hosmc.SMC(), **kw)
    first_class = hosmc.simulate(plant, hosmc.SMC(), specialize=False, **kw)
    assert _hex(default["q"]) == _hex(first_class["q"]) and _hex(default["u"]) == _hex(first_class["u"])
    b = batch.run_batch([setup, setup], workers=1)
    assert _hex(b.final_x) == _hex(np.stack([first_class.final_state[0]] * 2))


def test_the_specialised_loop_is_the_default_of_vector_runs_batches_and_the_realtime_step(monkeypatch):
    for fn in (vector_loop.run_vector, vector_batch.run_vector_batch):
        assert inspect.signature(fn).parameters["specialize"].default is simulator.DEFAULT_SPECIALIZE is True
    setup = _setups()["arm"]
    # the real-time controller's stand-in of the plant (every state valid) is no plant to cache, and leaves the
    # plant's specialisation alone (in a process that has not looked it up yet)
    monkeypatch.setattr(specialize_cache, "_VPLANTS", {})
    monkeypatch.setattr(specialize_cache, "_VLOOPS", {})
    assert specialize_cache.vector_plant_module(vector_realtime._AnyState(setup.plant)) is None
    spec = vector_loop.specialized(setup)
    assert spec is not None
    calls: list[str] = []
    for name in ("run", "batch_serial"):  # spies on the generated entry points: the default paths call them
        fn = getattr(spec, name)
        monkeypatch.setattr(spec, name, lambda *a, fn=fn, name=name: (calls.append(name), fn(*a))[1])
    law = setup.laws[0]
    kw = dict(x0=setup.x0, T=setup.T, Ts=setup.Ts, d_u=setup.d_u, reference=setup.references)
    r = hosmc.simulate(setup.plant, law, **kw)
    b = batch.run_batch([setup], workers=1)
    assert calls == ["run", "batch_serial"]
    assert _hex(b.final_x[0]) == _hex(r.final_state[0])
    rt = VectorRealtimeController(setup.plant, law, Ts=setup.Ts)
    assert rt._kernel.__module__.startswith("hosmc_vrt_")  # the step of a generated, disk-cached module
    assert all(math.isfinite(v) for v in rt.step(0.0, [0.2, 0.8], [0.0, 0.0]))


def test_the_kernels_of_two_plants_have_names_of_their_own_in_the_cached_loops():
    """numba names a compiled function by its module, name, argument types and a counter of the process that
    compiled it, and a cached loop carries its callees under those names: the kernels of every vector plant are
    the same closures of hosmc.vector_plant, so each plant's module gives them its own name (else a process that
    loads two plants' loops compiled elsewhere may link one plant's kernel into the other's loop)."""
    setups = _setups()  # the arm and the crane: their plant modules, loaded in this process
    mods = {name: specialize_cache.vector_plant_module(s.plant) for name, s in setups.items()}

    def names(fn, seen):  # noqa: ANN001, ANN202 - (module, qualname) of the functions a kernel is built of
        py = getattr(fn, "py_func", fn)
        if not hasattr(py, "__code__") or id(py) in seen:
            return []
        seen.add(id(py))
        out = [(py.__module__, py.__qualname__)]
        for cell in py.__closure__ or ():
            out += names(cell.cell_contents, seen)
        return out

    for name in ("arm", "crane"):
        pm = mods[name]
        seen: set[int] = set()
        found = names(pm.dynamics, seen) + names(pm.valid, seen)
        modules = {m for m, _ in found}
        assert "hosmc.vector_plant" not in modules and None not in modules, (name, found)
        own = [q for m, q in found if m == pm.__name__]
        assert own and len(set(own)) == len(own), (name, own)  # M's and B's callers too: a name each
    # the sequence that linked the crane's valid-region test into the arm's loop: the crane's module loaded
    # first, then a loop of the arm under another law (left_valid_region at t = 0.52 s instead of ok)
    from hosmc.arm import two_link_arm
    from hosmc.controllers.multivariable import UnitVectorSMC

    ref = [hosmc.sine(1.0, 1.0), hosmc.sine(1.0, 1.0, phase=math.pi / 2)]
    kw = dict(x0=([0.2, 0.8], [0.0, 0.0]), T=0.6, Ts=2e-3, reference=ref)
    default = hosmc.simulate(two_link_arm(m_p=0.5), UnitVectorSMC(), **kw)
    first_class = hosmc.simulate(two_link_arm(m_p=0.5), UnitVectorSMC(), specialize=False, **kw)
    assert default.ok and first_class.ok
    assert _hex(default["q"]) == _hex(first_class["q"])


def test_the_cached_loop_of_a_single_run_has_the_sizes_of_its_plant_and_law_as_constants():
    """The generated module knows the plant's n and m and the law's signal count: its single-run loop has them as
    compile-time constants (the loops over the channels unrolled, the loop's arrays of constant shape), from the
    same body as the first-class loop, which reads them from its arrays; the bits are the first-class loop's."""
    for name, setup in _setups().items():
        spec = vector_loop.specialized(setup)
        sizes = spec.loop.py_func.__globals__["run_sizes"]
        want = (setup.plant.n, setup.plant.m, len(type(setup.laws[0]).INFO_NAMES))
        assert sizes.py_func(None, None) == want, name
        assert spec.loop.py_func.__code__ is vector_loop._vector_loop.__code__, name  # one body, not a copy
        inp = vector_loop.vector_inputs(setup)
        assert vector_loop.run_sizes.py_func(inp, vector_loop.new_vector_traces(2, *want)) == want
        r, ref = vector_loop.run_vector(setup), vector_loop.run_vector(setup, specialize=False)
        assert _hex(r["q"]) == _hex(ref["q"]) and _hex(r["u"]) == _hex(ref["u"]), name
