"""Plants and controllers from a Python file next to a scenario (``source``) or given by ``--plugin``.

The whole path from the command line: ``check``, ``run`` and ``tune`` of the shipped maglev example, whose
plant is defined in ``examples/maglev/maglev.py``; a study whose ``[set]`` names a file; every way a file can
be wrong (missing, a name it does not define, an object of the wrong kind, an import that raises) as one
line with exit code 2; and a file imported once however many scenarios name it.
"""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest

from hosmc import cli, sources
from hosmc.controllers import REGISTRY
from hosmc.registry import PLANTS
from hosmc.scenario_io import load

ROOT = Path(__file__).resolve().parents[1]
MAGLEV = ROOT / "examples" / "maglev"

PLANT_FILE = '''
import os
from dataclasses import dataclass

from hosmc import Plant
from hosmc.registry import PlantEntry

if os.environ.get("SRC_TEST_LOG"):
    with open(os.environ["SRC_TEST_LOG"], "a") as f:
        f.write("imported\\n")


@dataclass(frozen=True)
class SpringParams:
    k: float = 4.0  # stiffness [1/s^2]
    b: float = 2.0  # input gain [m/s^2 per N]


def F(t, x, xd, p):
    return -p.k * x


def G(t, x, xd, p):
    return p.b


def spring(params, nominal):
    return Plant("src_spring", F, G, params, nominal=nominal, units=("m", "m/s", "N"))


SPRING = PlantEntry("src_spring", SpringParams, spring, "a mass on a spring (file plug-in)")
'''

CONTROLLER_FILE = '''
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from hosmc.controllers import ControllerParams


def pd_kernel(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    e = x - x_d
    info[0] = e
    return (x_d_ddot - F_n - p.kp * e - p.kd * (x_dot - x_d_dot)) / G_n


@dataclass(frozen=True)
class SrcPD(ControllerParams):
    NAME: ClassVar[str] = "src_pd"
    LABEL: ClassVar[str] = "file PD"
    STATE_NAMES: ClassVar[tuple] = ()
    INFO_NAMES: ClassVar[tuple] = ("e",)
    kernel = staticmethod(pd_kernel)

    kp: float = 25.0
    kd: float = 10.0

    def initial_state(self):
        return np.zeros(0)
'''

SCENARIO = """
[scenario]
name = "src_case"
T = 0.2
Ts = 1e-3
controllers = [{controllers}]

[plant]
{plant}

[initial]
x = 0.1

{extra}
"""


@pytest.fixture(autouse=True)
def isolated(monkeypatch: pytest.MonkeyPatch):
    """Every test starts without the files' plants and controllers, and forgets the files it imported."""
    plants, ctrls = dict(PLANTS._items), dict(REGISTRY._items)
    monkeypatch.setattr(sources, "_MODULES", {})
    yield
    for reg, before in ((PLANTS, plants), (REGISTRY, ctrls)):
        for name in list(reg._items):
            if name not in before:
                del reg._items[name]


def _write(d: Path, name: str, text: str) -> Path:
    p = d / name
    p.write_text(textwrap.dedent(text))
    return p


def _scenario(d: Path, plant: str = 'source = "spring.py:SPRING"', controllers: str = '"smc"', extra: str = "",
              name: str = "s.toml") -> Path:  # fmt: skip
    return _write(d, name, SCENARIO.format(plant=plant, controllers=controllers, extra=extra))


def _error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("hosmc: error: ") and "Traceback" not in err, err
    return lines[0]


# -- the shipped example, from the command line ------------------------------------------------------


def test_maglev_example_checks_runs_and_tunes_from_the_command_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)  # the file is found next to the scenario, not in the working directory
    scen = MAGLEV / "maglev.toml"
    assert cli.main(["check", str(scen)]) == 0
    assert "scenario 'maglev_step'" in capsys.readouterr().out
    out = tmp_path / "run"
    assert cli.main(["run", str(scen), "--out", str(out), "-q", "--no-plots", "--horizon", "0.3",
                     "--controllers", "apid_tosmc"]) == 0  # fmt: skip
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["controllers"]["apid_tosmc"]["status"] == "ok"
    capsys.readouterr()

    # a tiny tuning of the shipped study: 2 training and 2 held-out draws, 4 candidates, a shorter move
    study = (MAGLEV / "tune_maglev.toml").read_text()
    study = study.replace('base = "maglev.toml"', f'base = "{scen}"').replace("samples = 8 ", "samples = 2 ")
    study = study.replace("budget = 24 ", "budget = 4 ").replace("test_samples = 16", "test_samples = 2")
    study += '\n[set.scenario]\nT = 0.3\n[set.metrics]\nchattering_window = [0.2, 0.3]\nevent_time = 0.2\n'
    sfile = _write(tmp_path, "tune_small.toml", study)
    tout = tmp_path / "tune"
    assert cli.main(["tune", str(sfile), "--out", str(tout), "--no-plots", "--workers", "1", "--no-progress"]) == 0
    assert "best:" in capsys.readouterr().out
    # best.toml starts from maglev.toml, which names its plant file relative to itself: it runs from anywhere
    assert cli.main(["check", str(tout / "best.toml")]) == 0
    assert "maglev" in capsys.readouterr().out


def test_source_is_relative_to_the_file_that_names_it_through_a_base_chain(tmp_path: Path) -> None:
    (tmp_path / "lib").mkdir()
    _write(tmp_path / "lib", "spring.py", PLANT_FILE)
    _scenario(tmp_path / "lib", name="base.toml")
    (tmp_path / "variant.toml").write_text('base = "lib/base.toml"\n[initial]\nx = 0.2\n')
    sc = load(tmp_path / "variant.toml")
    assert sc.plant.name == "src_spring" and sc.x0 == (0.2, 0.0)
    assert type(sc.plant.params).__name__ == "SpringParams"
    # the first-class loop (cached on disk, the same bits): a specialised loop would be compiled for the module
    # of every new temporary directory, which is not what this test is about
    res = sc.run("smc", specialize=False)
    assert res.ok and abs(res["x"][-1]) < abs(res["x"][0])  # the spring's own dynamics, under control


def test_a_file_is_imported_once_however_often_it_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    log = tmp_path / "imports.log"
    monkeypatch.setenv("SRC_TEST_LOG", str(log))
    _write(tmp_path, "spring.py", PLANT_FILE)
    a = _scenario(tmp_path, name="a.toml")
    b = _scenario(tmp_path, name="b.toml", plant='source = "./spring.py"\nmodel = "src_spring"')
    assert load(a).plant.name == load(b).plant.name == load(a).plant.name == "src_spring"
    assert log.read_text() == "imported\n"


def test_a_controller_from_a_file_runs_beside_the_built_in_ones(tmp_path: Path) -> None:
    _write(tmp_path, "spring.py", PLANT_FILE)
    _write(tmp_path, "pd.py", CONTROLLER_FILE)
    extra = '[controllers.src_pd]\nsource = "pd.py:SrcPD"\nkp = 9.0'
    p = _scenario(tmp_path, controllers='"src_pd", "smc"', extra=extra)
    sc = load(p)
    assert list(sc.controllers) == ["src_pd", "smc"] and sc.controllers["src_pd"].kp == 9.0
    assert sc.run("src_pd", specialize=False).ok  # first-class loop: see the base-chain test above


def test_a_study_set_names_a_plant_file_relative_to_the_study(tmp_path: Path) -> None:
    from hosmc.study import load_study

    (tmp_path / "plants").mkdir()
    _write(tmp_path / "plants", "spring.py", PLANT_FILE)
    base = _scenario(tmp_path, plant="", name="base.toml")  # the pendulum by default; [set] names the file
    study = _write(tmp_path, "study.toml", f"""
        [study]
        name = "src_study"
        base = "{base.name}"
        mode = "monte_carlo"
        samples = 2
        [set.plant]
        source = "plants/spring.py:SPRING"
        [[vary]]
        key = "plant.true.k"
        dist = "relative"
        pct = 10.0
        """)  # fmt: skip
    st = load_study(study)
    assert st.scenario(0).plant.name == "src_spring"
    assert st.scenario(0).plant.params.k != st.scenario(1).plant.params.k


# -- --plugin -----------------------------------------------------------------------------------------


def test_plugin_registers_what_the_file_defines(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _write(tmp_path, "spring.py", PLANT_FILE)
    pd = _write(tmp_path, "pd.py", CONTROLLER_FILE)
    p = _scenario(tmp_path, plant='model = "src_spring"', controllers='"src_pd"')
    plugin = str(tmp_path / "spring.py")
    assert cli.main(["check", str(p)]) == 2  # without the plug-ins the names are unknown
    assert "unknown controller" in _error(capsys)
    assert cli.main(["check", str(p), "--plugin", plugin, f"--plugin={pd}"]) == 0
    assert "src_case" in capsys.readouterr().out
    assert cli.main(["--plugin", plugin, "list"]) == 0
    assert "src_spring" in capsys.readouterr().out


@pytest.mark.parametrize("command", ["run", "check", "sweep", "tune", "hil", "export-c", "reproduce", "list"])
def test_plugin_with_a_missing_file_is_one_line_on_every_command(
    tmp_path: Path, command: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main([command, "--plugin", str(tmp_path / "nope.py")]) == 2
    line = _error(capsys)
    assert "--plugin" in line and "nope.py: Python file not found" in line


def test_plugin_without_a_file_name_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["check", "--plugin"]) == 2
    assert "--plugin expects a Python file" in _error(capsys)


def test_plugin_file_that_defines_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = _write(tmp_path, "empty.py", "X = 1\n")
    assert cli.main(["list", "--plugin", str(f)]) == 2
    assert "defines no plant entry" in _error(capsys)


# -- every way a source can be wrong: one line naming file, key and value, exit 2 ------------------------

BAD = {
    "missing_file": ('source = "nope.py:SPRING"', None, "Python file not found"),
    "missing_name": ('source = "spring.py:SPRNG"', PLANT_FILE,
                     "defines no 'SPRNG' (a hosmc.registry.PlantEntry: it defines SPRING)"),  # fmt: skip
    "wrong_kind": ('source = "spring.py:SpringParams"', PLANT_FILE,
                   "'SpringParams' is a class SpringParams, not a hosmc.registry.PlantEntry"),  # fmt: skip
    "raises_on_import": ('source = "spring.py:SPRING"', "import math\nmath.sqrt(-1)\n",
                         "importing it raised ValueError: math domain error"),  # fmt: skip
    "syntax_error": ('source = "spring.py:SPRING"', "def f(:\n", "importing it raised SyntaxError"),
    "exits_on_import": ('source = "spring.py:SPRING"', "raise SystemExit(3)\n", "importing it raised SystemExit"),
    "not_a_string": ("source = 3", None, "expected a string"),
    "a_directory": ('source = "."', None, "is not a regular file"),
    "model_differs": ('source = "spring.py:SPRING"\nmodel = "dc_motor"', PLANT_FILE, "names another plant"),
}


@pytest.mark.parametrize("command", ["check", "run"])
@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_plant_source_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str,
                                             command: str) -> None:  # fmt: skip
    plant, text, words = BAD[name]
    if text is not None:
        _write(tmp_path, "spring.py", text)
    p = _scenario(tmp_path, plant=plant)
    argv = [command, str(p)] + (["--out", str(tmp_path / "o"), "-q", "--no-plots"] if command == "run" else [])
    assert cli.main(argv) == 2
    line = _error(capsys)
    assert "s.toml" in line and words in line, line
    key = "plant.model" if name == "model_differs" else "plant.source"
    assert f"key '{key}'" in line, line
    assert not (tmp_path / "o").exists()


def test_controller_source_whose_class_has_another_name(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _write(tmp_path, "spring.py", PLANT_FILE)
    _write(tmp_path, "pd.py", CONTROLLER_FILE)
    p = _scenario(tmp_path, controllers='"my_pd"', extra='[controllers.my_pd]\nsource = "pd.py:SrcPD"')
    assert cli.main(["check", str(p)]) == 2
    line = _error(capsys)
    assert "key 'controllers.my_pd.source'" in line and "defines controller 'src_pd'" in line, line


def test_an_import_error_is_kept_and_not_retried(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    log = tmp_path / "imports.log"
    f = _write(tmp_path, "bad.py", f"open({str(log)!r}, 'a').write('x')\nraise RuntimeError('boom')\n")
    for _ in range(2):
        with pytest.raises(sources.SourceError, match="importing it raised RuntimeError: boom"):
            sources.load_plugin(f)
    assert log.read_text() == "x"


def test_export_c_of_a_controller_from_a_plugin_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``hosmc export-c NAME --plugin FILE``: a controller defined in a file is exported like a built-in one."""
    pd = _write(tmp_path, "pd.py", CONTROLLER_FILE)
    out = tmp_path / "c"
    assert cli.main(["export-c", "src_pd", "--out", str(out)]) == 2  # not registered without the file
    assert "src_pd" in _error(capsys)
    assert cli.main(["export-c", "src_pd", "--out", str(out), "--plugin", str(pd)]) == 0
    code = (out / "src_pd.c").read_text()
    assert "(p->kp * e)" in code and "p->kp = SRC_PD_R(0x1.9000000000000p+4); /* 25.0 */" in code
