"""The scenario files of the repository, their documentation, and the one-line errors of bad files."""

from __future__ import annotations

import dataclasses
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from hosmc import cli
from hosmc import scenario as scn
from hosmc.controllers import REGISTRY
from hosmc.metrics import MetricSpec
from hosmc.realism import Actuator, Sensor
from hosmc.registry import PLANTS
from hosmc.scenario_io import load
from hosmc.signals import Pulse, Sine

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "scenarios"
FILES = sorted(SCEN.glob("*.toml")) + sorted((SCEN / "variants").glob("*.toml"))
VARIANTS = sorted((SCEN / "variants").glob("*.toml"))
DOCS = ROOT / "docs" / "scenarios.md"


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_every_scenario_file_is_valid(path: Path) -> None:
    sc = load(path)
    assert sc.controllers, path
    assert sc.description, f"{path.name} has no description (shown by 'hosmc list')"
    # the paper's three approaches are compared in every experiment and variant
    assert list(sc.controllers) == ["apid_tosmc", "apid_sosmc", "atosmc"]


@pytest.mark.parametrize("path", VARIANTS, ids=lambda p: p.name)
def test_variants_derive_from_a_base_file_and_say_why(path: Path) -> None:
    text = path.read_text()
    assert re.search(r'^base = "\.\./(setpoint|path_following)\.toml"', text, re.M), path.name
    assert re.search(r"\b(GUESS|RECON|INFERRED|EXACT)\b", text), f"{path.name}: no confidence tag"
    assert re.search(r"reconstruction §\d", text), f"{path.name}: cite the section of docs/reconstruction.md"


def _pair(variant: str) -> tuple[scn.Scenario, scn.Scenario]:
    v = load(SCEN / "variants" / f"{variant}.toml")
    base = "setpoint" if variant.startswith("setpoint") else "path_following"
    return v, load(SCEN / f"{base}.toml")


def test_variant_theta0() -> None:
    v, b = _pair("path_theta0_pi60")
    assert v.x0[0] == pytest.approx(math.pi / 60) and b.x0[0] == pytest.approx(math.pi / 6)
    assert v.reference == b.reference and v.d_u == b.d_u


@pytest.mark.parametrize("which", ["setpoint", "path"])
def test_variant_pulse_10ms(which: str) -> None:
    v, b = _pair(f"{which}_pulse10ms")
    (pv,), (pb,) = v.d_u.pulses, b.d_u.pulses
    assert pv.duration == pytest.approx(10e-3) and pb.duration == pytest.approx(1e-3)
    assert (pv.magnitude, pv.start) == (pb.magnitude, pb.start) == (1000.0, pb.start)


@pytest.mark.parametrize("which", ["setpoint", "path"])
def test_variant_rho_in_force_channel(which: str) -> None:
    v, b = _pair(f"{which}_rho_force")
    # the same offset and sines, moved from x'' to the input; the pulse stays where it was
    assert v.rho.offset == 0.0 and v.rho.sines == () and v.rho.pulses == b.rho.pulses
    assert v.d_u.offset == b.rho.offset and v.d_u.sines == b.rho.sines and v.d_u.pulses == b.d_u.pulses


@pytest.mark.parametrize("which", ["setpoint", "path"])
def test_variant_singular_and_sat_change_only_apid_tosmc(which: str) -> None:
    for name, field, value in (("singular_paper", "singular", "paper"), ("sat", "switching", "sat")):
        v, b = _pair(f"{which}_{name}")
        assert getattr(v.controllers["apid_tosmc"], field) == value
        assert getattr(b.controllers["apid_tosmc"], field) != value
        assert v.controllers["apid_sosmc"] == b.controllers["apid_sosmc"]
        assert v.controllers["atosmc"] == b.controllers["atosmc"]


def test_variant_torque_pulse_horizon_reference() -> None:
    v, b = _pair("setpoint_torque_pulse")
    assert v.d_u.pulses == () and v.rho.pulses == (Pulse(1000.0, 2.5, 1e-3),)
    v, b = _pair("setpoint_T5")
    assert (v.T, b.T) == (5.0, 10.0) and v.metrics.chattering_window == (2.5, 5.0)
    v, b = _pair("path_ref_pi30")
    assert v.reference.sines == (Sine(math.pi / 30, 1.0, 0.0),)


def test_base_files_keep_the_paper_values() -> None:
    sp = load(SCEN / "setpoint.toml")
    assert sp.x0 == (pytest.approx(math.pi / 8), 0.0) and sp.reference.offset == 0.0
    assert sp.rho.offset == 1.0 and sp.rho.sines == (Sine(1.0, math.pi / 2, 0.0),)
    assert sp.d_u.pulses == (Pulse(1000.0, 2.5, 1e-3),)
    pf = load(SCEN / "path_following.toml")
    assert pf.x0 == (pytest.approx(math.pi / 6), 0.0) and pf.rho.sines == (Sine(0.2, 0.25, 0.0),)
    assert pf.d_u.pulses == (Pulse(1000.0, 5.0, 1e-3),)
    c = sp.controllers["apid_tosmc"]
    paper = dict(beta1=0.008, beta2=0.005, k1=1.0, k2=1.0, k3=50.0, gamma_p=1.1, gamma_i=0.06, gamma_d=0.036)
    assert {k: getattr(c, k) for k in paper} == paper
    assert pf.controllers["apid_tosmc"] == c  # "the same set for both scenarios" (EXACT)


def _schema_keys() -> set[str]:
    keys = set(scn._TOP) | set(scn._SCENARIO) | {"model", "true", "nominal", "x", "x_dot", "offset", "sines",
                                                 "pulses", "rho", "d_u"}  # fmt: skip
    for cls in (Sine, Pulse, Sensor, Actuator, MetricSpec, *(e.params_type for e in PLANTS.values())):
        keys |= {f.name for f in dataclasses.fields(cls)}
    return keys


def test_docs_list_every_key_of_the_schema() -> None:
    text = DOCS.read_text()
    documented = set(re.findall(r"^\| `([A-Za-z_0-9]+)` \|", text, re.M))
    missing = sorted(_schema_keys() - documented)
    assert not missing, f"docs/scenarios.md does not document: {missing}"


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_docs_list_every_controller_parameter(name: str) -> None:
    text = DOCS.read_text()
    m = re.search(rf"^### `\[controllers\.{name}\]`.*?(?=^##)", text, re.M | re.S)
    assert m, f"docs/scenarios.md has no section for controller '{name}'"
    documented = set(re.findall(r"^\| `(\w+)` \|", m.group(0), re.M))
    # a law's fields and the scenario keys it designs them from (the LQR surface's weights)
    fields = {f.name for f in dataclasses.fields(REGISTRY[name])} | set(getattr(REGISTRY[name], "DESIGN_KEYS", ()))
    assert fields == documented, (sorted(fields - documented), sorted(documented - fields))


# -- bad files: one line on stderr, exit code 2 ---------------------------------------------------

GOOD = (SCEN / "setpoint.toml").read_text()

BAD = {
    # name: (file text, substrings the one-line message must contain)
    "unknown_key": (GOOD.replace("n_sub = 1 ", "n_sub = 1\nsampling = 3 "), ["scenario.sampling", "unknown key"]),
    "wrong_type": (GOOD.replace('x = "pi/8"', 'x = "eight"'), ["initial.x", "'eight'"]),
    "negative_Ts": (GOOD.replace("Ts = 1e-3", "Ts = -1e-3"), ["scenario.Ts", "positive", "-0.001"]),
    "T_not_multiple": (GOOD.replace("T = 10.0", "T = 10.0005"), ["scenario.T", "multiple of Ts", "10.0005"]),
    "toml_syntax": (GOOD.replace("[initial]", "[initial"), ["TOML syntax error"]),
    "wrong_type_table": (GOOD.replace("seed = 0", 'seed = "zero"'), ["scenario.seed", "integer", "'zero'"]),
    "bad_option": (GOOD + '\n[controllers.apid_tosmc]\nsingular = "exact"\n', ["controllers.apid_tosmc.singular",
                                                                             "'exact'"]),  # fmt: skip
}


def _write_bad(tmp_path: Path, name: str) -> Path:
    p = tmp_path / f"{name}.toml"
    p.write_text(BAD[name][0])
    return p


def _assert_one_line(err: str, must: list[str], path: str) -> None:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("hosmc: error: "), err
    assert path in lines[0], err
    for s in must:
        assert s in lines[0], (s, err)
    assert "Traceback" not in err


@pytest.mark.parametrize("name", sorted(BAD))
@pytest.mark.parametrize("command", ["run", "check"])
def test_bad_file_gives_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str,
                                            command: str) -> None:  # fmt: skip
    p = _write_bad(tmp_path, name)
    code = cli.main([command, str(p)])
    out = capsys.readouterr()
    assert code == 2
    _assert_one_line(out.err, BAD[name][1], p.name)


def test_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "nope.toml"
    assert cli.main(["run", str(p)]) == 2
    _assert_one_line(capsys.readouterr().err, ["file not found"], "nope.toml")


def test_bad_override_names_the_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = cli.main(["check", str(SCEN / "setpoint.toml"), "--set", "controllers.apid_tosmc.epsilon=0.1"])
    assert code == 2
    _assert_one_line(capsys.readouterr().err, ["controllers.apid_tosmc.epsilon", "unknown key"], "setpoint.toml")


def test_variant_error_names_the_variant_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # an error in a merged file names the file the user ran, with the key of the merged document
    (tmp_path / "base.toml").write_text(GOOD)
    v = tmp_path / "v.toml"
    v.write_text('base = "base.toml"\n[initial]\nx = "pi/0"\n')
    assert cli.main(["check", str(v)]) == 2
    _assert_one_line(capsys.readouterr().err, ["initial.x", "division by zero"], "v.toml")


@pytest.mark.parametrize("name", ["unknown_key", "negative_Ts", "toml_syntax"])
def test_bad_file_through_the_installed_command(tmp_path: Path, name: str) -> None:
    """The real entry point: exit status 2 and a single stderr line, no traceback."""
    p = _write_bad(tmp_path, name)
    exe = Path(sys.executable).with_name("hosmc")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "hosmc.cli"]
    proc = subprocess.run([*cmd, "run", str(p), "--out", str(tmp_path / "o")], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    _assert_one_line(proc.stderr, BAD[name][1], p.name)
    assert not (tmp_path / "o").exists()  # nothing is written for an invalid file


def test_missing_file_through_the_installed_command(tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("hosmc")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "hosmc.cli"]
    proc = subprocess.run([*cmd, "run", str(tmp_path / "missing.toml")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    _assert_one_line(proc.stderr, ["file not found"], "missing.toml")
