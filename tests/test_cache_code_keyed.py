"""The compiled cache follows the code: after an edit anywhere in the package, a new process runs the new code.

numba's own disk cache checks only the source file of the function it loads, so a cached caller in one module
kept the machine code of a callee in another module after that callee was edited. Each test copies the package
to a temporary tree, runs a fresh process, edits ``signals.reference_eval`` in the copy and runs another.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import hosmc

PACKAGE = Path(hosmc.__file__).parent

# a cached function in another file than the callee it inlines: the case numba's cache misses
PROBE = '''
import json, sys
import numpy as np
import hosmc
from hosmc import _jit
from hosmc.signals import reference_eval


@_jit.njit
def probe(sig, t):
    r0, r1, r2 = reference_eval(sig, t)
    return r0


sig = hosmc.Signal(offset=1.0).pack()
value = probe(sig, 0.5)
print(json.dumps({"compiled": value, "evaluate": float(hosmc.Signal(offset=1.0).evaluate(0.5)[0]),
                  "hits": sum(probe.stats.cache_hits.values()), "cache": str(_jit.cache_dir())}))
'''

LOOP = '''
import json, math
import hosmc
r = hosmc.simulate(hosmc.inverted_pendulum(), hosmc.SMC(), x0=(0.1, 0.0), T=0.01, Ts=1e-3,
                   reference=hosmc.Signal(offset=1.0))
print(json.dumps({"x_d": float(r.signals["x_d"][0]), "evaluate": float(hosmc.Signal(offset=1.0).evaluate(0.0)[0])}))
'''


def _copy_package(tmp: Path) -> Path:
    src = tmp / "src"
    shutil.copytree(PACKAGE, src / "hosmc", ignore=shutil.ignore_patterns("__pycache__"))
    return src


def _run(src: Path, script: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src))
    for k in ("HOSMC_DISABLE_JIT", "NUMBA_DISABLE_JIT", "NUMBA_CACHE_DIR"):
        env.pop(k, None)
    proc = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=600,
                          cwd=script.parent)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _edit_reference_eval(src: Path) -> None:
    """Shift every reference by 1000 in the copy's one evaluator of references."""
    path = src / "hosmc" / "signals.py"
    text = path.read_text()
    old = "    r0 = sig[0]\n    r1 = 0.0\n"
    assert text.count(old) == 1, "signals.reference_eval no longer starts as this test expects"
    path.write_text(text.replace(old, "    r0 = sig[0] + 1000.0\n    r1 = 0.0\n"))


def test_an_edit_in_another_module_reaches_a_cached_caller(tmp_path: Path) -> None:
    src = _copy_package(tmp_path)
    script = tmp_path / "probe.py"
    script.write_text(PROBE)
    first = _run(src, script)
    again = _run(src, script)
    assert first["compiled"] == again["compiled"] == 1.0
    assert first["hits"] == 0 and again["hits"] == 1, "the second process must load the cached machine code"
    assert Path(first["cache"]).is_relative_to(src / "hosmc" / "__pycache__")
    _edit_reference_eval(src)
    edited = _run(src, script)
    assert edited["evaluate"] == 1001.0
    assert edited["compiled"] == 1001.0, "a cached caller ran the old reference_eval"
    assert edited["hits"] == 0 and edited["cache"] != first["cache"]


@pytest.mark.slow
def test_an_edit_in_signals_reaches_the_compiled_loop(tmp_path: Path) -> None:
    src = _copy_package(tmp_path)
    script = tmp_path / "loop.py"
    script.write_text(LOOP)
    assert _run(src, script) == {"x_d": 1.0, "evaluate": 1.0}
    _edit_reference_eval(src)
    assert _run(src, script) == {"x_d": 1001.0, "evaluate": 1001.0}
