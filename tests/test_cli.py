"""The ``hosmc`` command line: run, check, list, sweep delegation, and the one-line error contract."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from hosmc import cli, metrics
from hosmc.controllers import REGISTRY
from hosmc.registry import PLANTS
from hosmc.validation import ParameterError

ROOT = Path(__file__).resolve().parents[1]
SETPOINT = ROOT / "scenarios" / "setpoint.toml"


def _one_error_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("hosmc: error: "), err
    assert "Traceback" not in err
    return lines[0]


def _read_trace(path: Path) -> dict[str, np.ndarray]:
    with path.open() as f:
        header = next(csv.reader(f))
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return {name: data[:, i] for i, name in enumerate(header)}


# -- run ------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run") / "out"
    code = cli.main(["run", str(SETPOINT), "--horizon", "1", "--out", str(out), "-q",
                     "--set", "controllers.apid_tosmc.eps=0.02"])  # fmt: skip
    assert code == 0
    return out


def test_run_writes_traces_metrics_and_plots(short_run: Path) -> None:
    for n in ("apid_tosmc", "apid_sosmc", "atosmc"):
        assert (short_run / f"{n}.csv").stat().st_size > 0
        assert (short_run / f"{n}.json").stat().st_size > 0
    for stem in ("theta", "error", "control", "gains_apid_tosmc", "gains_apid_sosmc"):  # theta: the plant's label
        for ext in ("png", "pdf"):
            assert (short_run / f"{stem}.{ext}").stat().st_size > 1000, stem
    assert not (short_run / "gains_atosmc.png").exists()  # ATOSMC has no adaptive PID gains


def test_run_metrics_are_those_of_the_written_traces(short_run: Path) -> None:
    doc = json.loads((short_run / "metrics.json").read_text())
    assert doc["T"] == 1.0 and doc["Ts"] == 0.001
    for n, entry in doc["controllers"].items():
        tr = _read_trace(short_run / f"{n}.csv")
        assert len(tr["t"]) == 1001 and tr["t"][-1] == pytest.approx(1.0)
        m = entry["metrics"]
        assert m["IAE"] == pytest.approx(metrics.iae(tr["t"], tr["e"]), rel=1e-12)
        assert m["ISE"] == pytest.approx(metrics.ise(tr["t"], tr["e"]), rel=1e-12)
        # the event of the shortened run is the pulse moved to 2.5 s * (1 / 10)
        assert m["peak_after_event"] == pytest.approx(metrics.peak_after(tr["t"], tr["e"], 0.25), rel=1e-12)
        assert entry["status"] == "ok"
        assert (entry["reconstruction"] is None) == (n == "apid_tosmc")


def test_run_applies_overrides_and_horizon(short_run: Path) -> None:
    meta = json.loads((short_run / "apid_tosmc.json").read_text())
    assert meta["controller"]["params"]["eps"] == 0.02
    assert meta["T"] == 1.0
    assert meta["d_u"]["pulses"][0]["start"] == pytest.approx(0.25)
    assert meta["scenario"]["document"]["metrics"]["chattering_window"] == [0.5, 1.0]


def test_run_subset_of_controllers(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = cli.main(["run", str(SETPOINT), "--horizon", "0.5", "--out", str(tmp_path), "--controllers", "atosmc",
                     "--no-plots", "-q"])  # fmt: skip
    assert code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [".hosmc-output", "atosmc.csv", "atosmc.json",
                                                          "metrics.json"]  # fmt: skip
    out = capsys.readouterr().out
    assert "atosmc" in out and "reconstructed guess of ref. [29]" in out


def test_run_reports_a_failed_run_without_hiding_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # the literal singular term on path following leaves |theta| < pi/2 (reconstruction §2.1.5): status and
    # time reported, the results written, and the exit code says that a run failed
    variant = ROOT / "scenarios" / "variants" / "path_singular_paper.toml"
    code = cli.main(["run", str(variant), "--out", str(tmp_path), "--controllers", "apid_tosmc", "--no-plots", "-q"])
    assert code == cli.EXIT_RUN_FAILED == 3
    doc = json.loads((tmp_path / "metrics.json").read_text())
    entry = doc["controllers"]["apid_tosmc"]
    assert entry["status"] == "left_valid_region"
    assert 5.0 < entry["t_fail"] < 10.0
    out = capsys.readouterr()
    assert "left_valid_region at t =" in out.out
    assert out.err.strip() == "hosmc: 1 of 1 runs failed: apid_tosmc"


# -- usage errors ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, must",
    [
        (["frobnicate"], "invalid choice"),
        (["run"], "required: scenario"),
        (["run", str(SETPOINT), "--horizon", "-1"], "positive"),
        (["run", str(SETPOINT), "--set", "novalue"], "KEY=VALUE"),
        (["run", str(SETPOINT), "--controllers", "smc"], "'smc' is not in scenario"),
        (["run", str(SETPOINT), "--set", "scenario.Ts=0.003"], "multiple of Ts"),
        (["reproduce", "--scenarios", "/nonexistent"], "cannot find the scenario directory"),
    ],
)
def test_usage_errors_are_one_line_exit_2(argv: list[str], must: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(argv) == 2
    assert must in _one_error_line(capsys.readouterr().err)


def test_no_command_prints_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main([]) == 2
    assert "reproduce" in capsys.readouterr().out


def test_keyboard_interrupt_exits_130(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    def boom(args: object) -> int:
        raise KeyboardInterrupt

    monkeypatch.setitem(cli._COMMANDS, "list", boom)
    assert cli.main(["list"]) == 130
    err = capsys.readouterr().err
    assert err.strip() == "hosmc: interrupted"


def test_input_error_is_one_line_unless_debugging(monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    def bad(args: object) -> int:
        raise ParameterError("Actuator", "u_max", "be > 0", "first line\nsecond line")

    monkeypatch.setitem(cli._COMMANDS, "list", bad)
    assert cli.main(["list"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert line == "hosmc: error: Actuator parameter 'u_max' must be > 0, got 'first line\\nsecond line'"
    monkeypatch.setenv("HOSMC_DEBUG", "1")
    with pytest.raises(ParameterError, match="u_max"):
        cli.main(["list"])


@pytest.mark.parametrize("exc", [ValueError("a bug"), TypeError("a bug"), ZeroDivisionError("a bug")])
def test_a_bug_keeps_its_traceback(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
                                   exc: Exception) -> None:  # fmt: skip
    """Only bad input is turned into one line: any other exception, a ValueError too, propagates."""

    def bug(args: object) -> int:
        raise exc

    monkeypatch.setitem(cli._COMMANDS, "list", bug)
    with pytest.raises(type(exc), match="a bug"):
        cli.main(["list"])
    assert capsys.readouterr().err == ""


def test_a_bug_through_the_real_entry_point_prints_a_traceback(tmp_path: Path) -> None:
    code = "import sys, hosmc.cli as c; c._COMMANDS['list'] = lambda a: int('x'); sys.exit(c.main(['list']))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 1
    assert "Traceback" in proc.stderr and "invalid literal for int()" in proc.stderr
    assert "hosmc: error" not in proc.stderr


def test_parse_set_reads_toml_values() -> None:
    got = cli.parse_set(["a.b=2", "c=1e-3", 'd="pi/8"', "e=true", "f=[5.0, 10.0]", "g=paper", "h = 3"])
    assert got == {"a.b": 2, "c": 1e-3, "d": "pi/8", "e": True, "f": [5.0, 10.0], "g": "paper", "h": 3}


# -- list -----------------------------------------------------------------------------------------


def test_list_names_controllers_plants_and_scenarios(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    for name, cls in REGISTRY.items():
        (line,) = [x for x in lines if x.split()[:1] == [name]]
        assert ("[reconstruction]" in line) == (cls.RECONSTRUCTION is not None)
    for name in PLANTS:
        assert any(x.split()[:1] == [name] for x in lines)
    for f in ["scenarios/setpoint.toml", "scenarios/path_following.toml", "scenarios/variants/path_sat.toml"]:
        (line,) = [x for x in lines if f in x]
        assert len(line.split(maxsplit=1)) == 2  # one line each, with a description


def test_list_describes_each_controller_by_its_own_line(capsys: pytest.CaptureFixture[str]) -> None:
    """Two controllers of one module (Levant's nested and quasi-continuous laws) are told apart."""
    assert cli.main(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    start = lines.index("controllers:")
    stop = next(i for i, x in enumerate(lines) if i > start and not x.startswith("  "))
    desc = {x.split(maxsplit=1)[0]: x.split(maxsplit=1)[1] for x in lines[start + 1 : stop]}
    assert set(desc) == set(REGISTRY)
    assert len(set(desc.values())) == len(desc), desc
    assert "nested" in desc["nested_hosm3"] and "quasi-continuous" in desc["qc_hosm3"]
    for name, cls in REGISTRY.items():
        assert desc[name].removesuffix(" [reconstruction]") == cls.summary()


# -- sweep delegation -----------------------------------------------------------------------------


def test_sweep_unavailable_is_one_line(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setitem(sys.modules, "hosmc.study", None)  # makes 'import hosmc.study' fail
    assert cli.main(["sweep", "x.toml"]) == 2
    assert "'sweep' is not available" in _one_error_line(capsys.readouterr().err)


def test_other_commands_never_import_study(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setitem(sys.modules, "hosmc.study", None)
    assert cli.main(["list"]) == 0
    assert cli.main(["check", str(SETPOINT)]) == 0
    capsys.readouterr()


def test_sweep_is_delegated_to_study(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: dict[str, object] = {}
    fake = types.ModuleType("hosmc.study")

    def add_sweep_arguments(parser: object) -> None:
        parser.add_argument("study")  # type: ignore[attr-defined]
        parser.add_argument("--runs", type=int, default=1)  # type: ignore[attr-defined]

    def sweep_command(args: object) -> int:
        seen["args"] = args
        return 3

    fake.add_sweep_arguments = add_sweep_arguments  # type: ignore[attr-defined]
    fake.sweep_command = sweep_command  # type: ignore[attr-defined]
    import hosmc

    monkeypatch.setitem(sys.modules, "hosmc.study", fake)
    monkeypatch.setattr(hosmc, "study", fake, raising=False)
    assert cli.main(["sweep", "s.toml", "--runs", "7"]) == 3
    args = seen["args"]
    assert args.study == "s.toml" and args.runs == 7  # type: ignore[attr-defined]


def test_sweep_errors_follow_the_contract(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    fake = types.ModuleType("hosmc.study")
    fake.add_sweep_arguments = lambda parser: None  # type: ignore[attr-defined]

    def sweep_command(args: object) -> int:
        from hosmc.scenario import ScenarioError

        raise ScenarioError("study.toml", "sweep.n", "must be >= 1", 0)

    fake.sweep_command = sweep_command  # type: ignore[attr-defined]
    import hosmc

    monkeypatch.setitem(sys.modules, "hosmc.study", fake)
    monkeypatch.setattr(hosmc, "study", fake, raising=False)
    assert cli.main(["sweep"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert line == "hosmc: error: study.toml: key 'sweep.n': must be >= 1 (got 0)"
