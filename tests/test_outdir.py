"""One ownership rule for every command that writes a directory (hosmc.outdir): a command refuses a
directory another command made, or one holding files it did not write (with --force, unless one of them
bears a name it writes); it never leaves a mix of its files and someone else's."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hosmc import cli, outdir
from hosmc.outdir import MARKER, OutputDirError, claim

ROOT = Path(__file__).resolve().parents[1]
SETPOINT = ROOT / "scenarios" / "setpoint.toml"


def _snapshot(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def _one_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("hosmc: error: ") and "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def run_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    out = tmp_path / "run"
    assert cli.main(["run", str(SETPOINT), "--out", str(out), "--horizon", "0.05", "--no-plots", "-q",
                     "--controllers", "atosmc"]) == 0  # fmt: skip
    capsys.readouterr()
    return out


def test_claim_rules(tmp_path: Path) -> None:
    d = tmp_path / "d"
    claim(d, "sweep", ["summary.md", "plots"])  # new: the sweep's
    assert json.loads((d / MARKER).read_text()) == {"command": "sweep", "files": ["plots", "summary.md"]}
    (d / "summary.md").write_text("the sweep's")
    claim(d, "sweep", ["summary.md", "plots"])  # its own again: fine
    with pytest.raises(OutputDirError, match="holds the output of 'hosmc sweep'"):
        claim(d, "tune", ["summary.md"], force=True)  # another command's, even with force
    with pytest.raises(OutputDirError, match="already holds summary.md of an earlier 'hosmc sweep'"):
        claim(d, "sweep", ["summary.md"], replace=False)
    u = tmp_path / "user"
    u.mkdir()
    (u / "REPORT.md").write_text("mine")
    with pytest.raises(OutputDirError, match="did not write"):
        claim(u, "reproduce", [])
    with pytest.raises(OutputDirError, match="holds REPORT.md, which 'hosmc export-c' would overwrite"):
        claim(u, "export-c", ["REPORT.md"], force=True)
    assert not (u / MARKER).exists()  # a refusal writes nothing
    claim(u, "export-c", ["x.c"], force=True)  # beside the user's file, none of whose names it takes
    assert outdir.owner(u) == ("export-c", {"x.c"}) and (u / "REPORT.md").read_text() == "mine"


def test_reproduce_refuses_a_run_output(run_out: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (run_out / "REPORT.md").write_text("my report\n")
    before = _snapshot(run_out)
    assert cli.main(["reproduce", "--out", str(run_out), "--horizon", "0.05", "--no-pdf", "-q"]) == 2
    assert "holds the output of 'hosmc run'" in _one_error(capsys)
    assert _snapshot(run_out) == before  # its metrics.json and the user's REPORT.md untouched


def test_run_force_replaces_only_its_own_files(run_out: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    argv = ["run", str(SETPOINT), "--horizon", "0.05", "--no-plots", "-q", "--force"]
    (run_out / "REPORT.md").write_text("my report\n")
    (run_out / "apid_sosmc.csv").write_text("my own table\n")  # a name the next run writes
    before = _snapshot(run_out)
    assert cli.main([*argv, "--out", str(run_out), "--controllers", "atosmc,apid_sosmc"]) == 2
    assert "holds apid_sosmc.csv, which 'hosmc run' would overwrite but did not write" in _one_error(capsys)
    assert _snapshot(run_out) == before
    (run_out / "apid_sosmc.csv").unlink()
    assert cli.main([*argv, "--out", str(run_out), "--controllers", "atosmc,apid_sosmc"]) == 0
    assert (run_out / "REPORT.md").read_text() == "my report\n"  # kept, not replaced nor lost
    assert outdir.owner(run_out) == ("run", {"atosmc.csv", "atosmc.json", "apid_sosmc.csv", "apid_sosmc.json",
                                             "metrics.json"})  # fmt: skip
    # a directory another command made, e.g. an export: refused even with --force
    exp = tmp_path / "exp"
    assert cli.main(["export-c", "smc", "--out", str(exp)]) == 0
    capsys.readouterr()
    assert cli.main([*argv, "--out", str(exp)]) == 2
    assert "does not hold the output of 'hosmc run' (made by 'hosmc export-c')" in _one_error(capsys)


def test_export_refuses_another_commands_directory_and_a_users_file(
    run_out: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = _snapshot(run_out)
    assert cli.main(["export-c", "smc", "--out", str(run_out), "--force"]) == 2
    assert "holds the output of 'hosmc run'" in _one_error(capsys)
    assert _snapshot(run_out) == before
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "smc.c").write_text("/* my controller */\n")
    assert cli.main(["export-c", "smc", "--out", str(mine), "--force"]) == 2
    assert "holds smc.c, which 'hosmc export-c' would overwrite" in _one_error(capsys)
    assert (mine / "smc.c").read_text() == "/* my controller */\n"
    out = tmp_path / "exp"
    assert cli.main(["export-c", "smc", "--out", str(out)]) == 0
    assert cli.main(["export-c", "smc", "--out", str(out), "--set", "K=9", "--force"]) == 0  # its own files
    assert "K" in (out / "smc.c").read_text()


def test_tune_force_refuses_a_sweeps_directory(tmp_path: Path) -> None:
    """``hosmc tune --force`` into a sweep's output once replaced its summary.md and plots."""
    pytest.importorskip("optuna")
    import tomllib

    from test_tune_spec import STUDY

    from hosmc.study import tune as tm
    from hosmc.study.store import OUTPUTS
    from hosmc.study.tune_spec import parse_tune

    spec = parse_tune(tomllib.loads(STUDY), str(tmp_path / "study.toml"), tmp_path)
    d = tmp_path / "sweep_out"
    d.mkdir()
    outdir.write_marker(d, "sweep", OUTPUTS)
    (d / "summary.md").write_text("the sweep's summary\n")
    (d / "plots").mkdir()
    before = _snapshot(d)
    with pytest.raises(OutputDirError, match="holds the output of 'hosmc sweep'"):
        tm.tune(spec, d, force=True, plots=False)
    assert _snapshot(d) == before
