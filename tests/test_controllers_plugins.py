"""Plants and controllers of another installed package, found through entry points.

The "installed package" is a directory on ``sys.path`` holding a module and a ``*.dist-info`` directory
with ``entry_points.txt``: exactly what pip leaves behind, and what ``importlib.metadata`` reads.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import hosmc
from hosmc.controllers import ENTRY_POINT_GROUP, _adopt
from hosmc.plugins import PluginError, Registry

PKG = "hosmc_demo_plugin"

MODULE = '''
"""A plant and a controller of a package that is not hosmc."""
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from hosmc import Plant
from hosmc.controllers import ControllerParams
from hosmc.registry import PlantEntry

LOADS = []  # one entry per import of this module


@dataclass(frozen=True)
class SpringParams:
    k: float = 4.0  # stiffness [1/s^2]
    b: float = 2.0  # input gain [m/s^2 per N]


def F(t, x, xd, p):
    return -p.k * x


def G(t, x, xd, p):
    return p.b


def spring(params, nominal):
    return Plant("demo_spring", F, G, params, nominal=nominal, units=("m", "m/s", "N"))


SPRING = PlantEntry("demo_spring", SpringParams, spring, "a mass on a spring (demo plug-in)")


def pd_kernel(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    e = x - x_d
    info[0] = e
    state[0] = state[0] + dt * e
    return (x_d_ddot - F_n - p.kp * e - p.kd * (x_dot - x_d_dot) - p.ki * state[0]) / G_n


@dataclass(frozen=True)
class DemoPID(ControllerParams):
    NAME: ClassVar[str] = "demo_pid"
    LABEL: ClassVar[str] = "demo PID"
    STATE_NAMES: ClassVar[tuple] = ("z",)
    INFO_NAMES: ClassVar[tuple] = ("e",)
    kernel = staticmethod(pd_kernel)

    kp: float = 25.0
    kd: float = 10.0
    ki: float = 0.0

    def initial_state(self):
        return np.zeros(1)


LOADS.append(1)
'''

ENTRY_POINTS = f"""
[hosmc.plants]
demo_spring = {PKG}:SPRING

[hosmc.controllers]
demo_pid = {PKG}:DemoPID
"""

SCENARIO = """
[scenario]
name = "spring"
T = 2.0
Ts = 1e-3
controllers = ["demo_pid", "smc"]

[plant]
model = "demo_spring"
nominal = { k = 4.0, b = 2.0 }

[plant.true]
k = 5.0

[initial]
x = 0.5
x_dot = 0.0

[controllers.demo_pid]
kd = 12.0
"""

STUDY = """
[study]
name = "spring_grid"
base = "spring.toml"
controllers = ["demo_pid"]
mode = "grid"

[[vary]]
key = "plant.true.k"
values = [3.0, 6.0]
"""


def make_distribution(root: Path, entry_points: str = ENTRY_POINTS, module: str = MODULE) -> Path:
    """Install the demo package into ``root`` the way pip would lay it out (module + dist-info)."""
    (root / f"{PKG}.py").write_text(textwrap.dedent(module))
    info = root / f"{PKG}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {PKG.replace('_', '-')}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(textwrap.dedent(entry_points))
    return root


def hosmc_cli(args: list[str], cwd: Path, site: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run(
        [sys.executable, "-m", "hosmc.cli", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600
    )


def _site(tmp_path: Path, **kw: str) -> Path:
    d = tmp_path / "site"
    d.mkdir()
    return make_distribution(d, **kw)


def test_entry_points_load_lazily_and_once(tmp_path, monkeypatch):
    """Names are known without importing the package; a lookup imports it once; listing adopts all."""
    monkeypatch.syspath_prepend(str(_site(tmp_path)))
    monkeypatch.delitem(sys.modules, PKG, raising=False)
    reg = Registry("controller", ENTRY_POINT_GROUP, _adopt)
    assert "demo_pid" in reg and "demo_pid" in list(reg)
    assert PKG not in sys.modules  # discovery reads metadata only
    cls = reg["demo_pid"]
    assert cls.__module__ == PKG and cls.NAME == "demo_pid"
    assert reg["demo_pid"] is cls and sys.modules[PKG].LOADS == [1]


def test_user_plant_and_controller_in_run_and_list(tmp_path):
    """A scenario names the other package's plant and controller; run and list use them (sweep: below)."""
    site = _site(tmp_path)
    (tmp_path / "spring.toml").write_text(SCENARIO)
    (tmp_path / "study.toml").write_text(STUDY)

    listed = hosmc_cli(["list"], tmp_path, site)
    assert listed.returncode == 0, listed.stderr
    assert "demo_pid" in listed.stdout and "a mass on a spring (demo plug-in)" in listed.stdout

    run = hosmc_cli(["run", "spring.toml", "--out", "out", "--no-plots", "-q"], tmp_path, site)
    assert run.returncode == 0, run.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert "demo_pid" in json.dumps(metrics) and "smc" in json.dumps(metrics)
    meta = json.loads((tmp_path / "out" / "demo_pid.json").read_text())
    assert meta["plant"]["params"] == {"k": 5.0, "b": 2.0} and meta["plant"]["nominal"]["k"] == 4.0
    assert meta["controller"]["params"]["kd"] == 12.0

    # the same run in this process, with the classes imported directly: identical traces
    sys.path.insert(0, str(site))
    try:
        import hosmc_demo_plugin as demo  # noqa: PLC0415 - only importable once the site exists

        plant = demo.spring(demo.SpringParams(k=5.0), demo.SpringParams())
        res = hosmc.simulate(plant, demo.DemoPID(kd=12.0), x0=(0.5, 0.0), T=2.0, Ts=1e-3)
    finally:
        sys.path.remove(str(site))
        sys.modules.pop(PKG, None)
    header, *rows = (tmp_path / "out" / "demo_pid.csv").read_text().splitlines()
    col = header.split(",").index("u")
    assert float(rows[-1].split(",")[col]) == pytest.approx(float(res["u"][-1]), rel=1e-12, abs=1e-12)
    assert abs(res["x"][-1]) < 0.01  # the PD law brings x from 0.5 m to rest: a real controller, not a constant


@pytest.mark.slow  # a fresh process compiles the batch kernels specialised to the plug-in's plant and law
def test_user_plant_and_controller_in_a_sweep(tmp_path):
    """A study over a scenario that names the other package's plant and controller runs with hosmc sweep."""
    site = _site(tmp_path)
    (tmp_path / "spring.toml").write_text(SCENARIO)
    (tmp_path / "study.toml").write_text(STUDY)
    sweep = hosmc_cli(["sweep", "study.toml", "--out", "sw", "--no-plots", "--quiet", "--workers", "1"], tmp_path, site)
    assert sweep.returncode == 0, sweep.stderr
    assert (tmp_path / "sw" / "runs.parquet").is_file()


def test_broken_entry_point_is_one_line_naming_it(tmp_path):
    """An entry point whose module does not import: one line with the entry point, its package, the cause."""
    broken = ENTRY_POINTS.replace(
        f"demo_pid = {PKG}:DemoPID", f"demo_pid = {PKG}:DemoPID\nghost = not_a_module_anywhere:Ctrl"
    )
    site = _site(tmp_path, entry_points=broken)
    res = hosmc_cli(["list"], tmp_path, site)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert "hosmc.controllers entry point 'ghost' (not_a_module_anywhere:Ctrl)" in lines[0]
    assert "hosmc-demo-plugin" in lines[0] and "No module named 'not_a_module_anywhere'" in lines[0]
    # a scenario that does not use it still runs
    (tmp_path / "spring.toml").write_text(SCENARIO)
    run = hosmc_cli(["run", "spring.toml", "--out", "out", "--no-plots", "-q"], tmp_path, site)
    assert run.returncode == 0, run.stderr


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (f"{PKG}:SpringParams", "must be a subclass of hosmc.controllers.ControllerParams"),
        (f"{PKG}:Renamed", "the class Renamed is named 'demo_pid'; the entry point must be named so too"),
    ],
)
def test_entry_point_with_wrong_object(tmp_path, monkeypatch, value, message):
    module = MODULE + "\n\n@dataclass(frozen=True)\nclass Renamed(DemoPID):\n    pass\n"
    eps = f"[hosmc.controllers]\nwrong = {value}\n"
    monkeypatch.syspath_prepend(str(_site(tmp_path, entry_points=eps, module=module)))
    monkeypatch.delitem(sys.modules, PKG, raising=False)
    reg = Registry("controller", ENTRY_POINT_GROUP, _adopt)
    with pytest.raises(PluginError) as err:
        reg["wrong"]
    assert str(err.value).startswith(f"hosmc.controllers entry point 'wrong' ({value})")
    assert message in str(err.value)
    with pytest.raises(PluginError):  # the failure is kept, not retried into another error
        list(reg.values())


def _blocks(text: str, lang: str) -> list[str]:
    return [b.split("\n", 1)[1] for b in text.split("```")[1::2] if b.startswith(lang + "\n")]


def test_worked_example_of_the_docs(tmp_path):
    """docs/extending.md: its package, entry points and scenario work as shown."""
    import tomllib

    doc = (Path(__file__).resolve().parents[1] / "docs" / "extending.md").read_text()
    module = next(b for b in _blocks(doc, "python") if "class PIDFL" in b)
    tomls = _blocks(doc, "toml")
    project = tomllib.loads(next(b for b in tomls if "[project]" in b))["project"]
    scenario = next(b for b in tomls if "[scenario]" in b)
    site = tmp_path / "site"
    site.mkdir()
    (site / "hosmc_arm.py").write_text(module)
    info = site / "hosmc_arm-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {project['name']}\nVersion: {project['version']}\n")
    eps = "".join(
        f"[{group}]\n" + "".join(f"{k} = {v}\n" for k, v in table.items())
        for group, table in project["entry-points"].items()
    )
    (info / "entry_points.txt").write_text(eps)
    (tmp_path / "arm.toml").write_text(scenario)
    run = hosmc_cli(["run", "arm.toml", "--out", "out", "--no-plots", "-q"], tmp_path, site)
    assert run.returncode == 0, run.stderr
    header, *rows = (tmp_path / "out" / "pid_fl.csv").read_text().splitlines()
    last = dict(zip(header.split(","), rows[-1].split(","), strict=True))
    assert abs(float(last["x"]) - 0.5) < 1e-3  # PID-FL with integral action reaches the 0.5 rad setpoint
