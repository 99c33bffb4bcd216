"""``hosmc run`` never loses an earlier result: validate first, write a fresh directory, replace only on --force."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from hosmc import cli
from hosmc.controllers import REGISTRY

ROOT = Path(__file__).resolve().parents[1]
SETPOINT = ROOT / "scenarios" / "setpoint.toml"
QUICK = ["--horizon", "0.05", "--no-plots", "-q"]


def _run(out: Path, *extra: str) -> int:
    return cli.main(["run", str(SETPOINT), "--out", str(out), *QUICK, *extra])


def _snapshot(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def _one_error(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("hosmc: error: ") and "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def earlier(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    """The output of an earlier run, with a file of the user's next to it."""
    out = tmp_path / "D"
    assert _run(out, "--controllers", "atosmc,apid_sosmc") == 0
    (out / "notes.txt").write_text("mine\n")
    capsys.readouterr()
    return out


@pytest.mark.parametrize("subset", [",", " , ", "atosmc,", ",atosmc", "atosmc,atosmc", "nope"])
def test_bad_controller_subset_writes_nothing(earlier: Path, capsys: pytest.CaptureFixture[str],
                                              subset: str) -> None:  # fmt: skip
    before = _snapshot(earlier)
    assert _run(earlier, "--force", "--controllers", subset) == 2
    assert "--controllers" in _one_error(capsys.readouterr().err)
    assert _snapshot(earlier) == before
    assert sorted(p.name for p in earlier.parent.iterdir()) == ["D"]  # no staging directory left behind


def test_existing_output_is_refused_without_force(earlier: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = _snapshot(earlier)
    assert _run(earlier, "--controllers", "atosmc") == 2
    line = _one_error(capsys.readouterr().err)
    assert str(earlier) in line and "--force" in line
    assert _snapshot(earlier) == before


def test_force_replaces_the_whole_directory(earlier: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(earlier, "--force", "--controllers", "atosmc") == 0
    # no stale file of the earlier run (apid_sosmc) and nothing that mixes the two runs; the user's file kept
    assert sorted(p.name for p in earlier.iterdir()) == [".hosmc-output", "atosmc.csv", "atosmc.json",
                                                         "metrics.json", "notes.txt"]  # fmt: skip
    assert (earlier / "notes.txt").read_text() == "mine\n"
    doc = json.loads((earlier / "metrics.json").read_text())
    assert list(doc["controllers"]) == ["atosmc"]
    assert sorted(p.name for p in earlier.parent.iterdir()) == ["D"]


def test_force_never_replaces_what_is_not_a_run_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = tmp_path / "precious"
    d.mkdir()
    (d / "thesis.tex").write_text("years of work\n")
    (d / "metrics.json").write_text('{"something": "else"}\n')
    assert _run(d, "--force") == 2
    assert "does not hold the output of 'hosmc run'" in _one_error(capsys.readouterr().err)
    assert _snapshot(d) == {"thesis.tex": b"years of work\n", "metrics.json": b'{"something": "else"}\n'}


def test_force_never_replaces_the_working_directory(earlier: Path, monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    before = _snapshot(earlier)
    monkeypatch.chdir(earlier)
    assert cli.main(["run", str(SETPOINT), "--out", ".", *QUICK, "--force"]) == 2
    assert "working directory" in _one_error(capsys.readouterr().err)
    assert _snapshot(earlier) == before


def test_an_empty_existing_directory_is_fresh(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = tmp_path / "empty"
    d.mkdir()
    assert _run(d, "--controllers", "atosmc") == 0
    assert (d / "metrics.json").is_file()


def test_out_that_is_a_file_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    assert _run(f, "--force") == 2
    assert "not a directory" in _one_error(capsys.readouterr().err)
    assert f.read_text() == "x"


def test_an_interrupted_run_leaves_the_earlier_output_intact(earlier: Path, monkeypatch: pytest.MonkeyPatch,
                                                             capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    from hosmc.scenario import Scenario

    before = _snapshot(earlier)
    real_run = Scenario.run
    calls = []

    def run_then_interrupt(self: Scenario, controller: str, **kw: object) -> object:
        calls.append(controller)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real_run(self, controller, **kw)

    monkeypatch.setattr(Scenario, "run", run_then_interrupt)
    assert _run(earlier, "--force") == 130
    assert calls == ["apid_tosmc", "apid_sosmc"]
    assert _snapshot(earlier) == before
    assert sorted(p.name for p in earlier.parent.iterdir()) == ["D"]


def test_a_directory_appearing_during_the_run_is_kept(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    from hosmc.scenario import Scenario

    out = tmp_path / "D"
    real_run = Scenario.run

    def run_while_someone_writes(self: Scenario, controller: str, **kw: object) -> object:
        out.mkdir(exist_ok=True)
        (out / "theirs.txt").write_text("theirs\n")
        return real_run(self, controller, **kw)

    monkeypatch.setattr(Scenario, "run", run_while_someone_writes)
    assert _run(out, "--controllers", "atosmc") == 2
    assert "not empty" in _one_error(capsys.readouterr().err)
    assert _snapshot(out) == {"theirs.txt": b"theirs\n"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["D"]


def test_default_output_is_results_slash_name_and_not_reused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                             capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    monkeypatch.chdir(tmp_path)
    argv = ["run", str(SETPOINT), *QUICK, "--controllers", "atosmc"]
    assert cli.main(argv) == 0
    assert (tmp_path / "results" / "setpoint" / "metrics.json").is_file()
    assert cli.main(argv) == 2
    assert "--force" in _one_error(capsys.readouterr().err)
    assert cli.main([*argv, "--force"]) == 0


def test_force_and_exit_codes_are_documented() -> None:
    doc = cli.__doc__ or ""
    assert "--force" in doc
    for code in ("0", "1", "2", "3", "130"):
        assert re.search(rf"^\* {code}: ", doc, re.M), code
    readme = (ROOT / "README.md").read_text()
    assert "--force" in readme and re.search(r"exit (code|status) 3", readme)


def test_docs_describe_only_registered_controllers() -> None:
    """Every ``[controllers.<name>]`` section of docs/scenarios.md is a controller a file may name."""
    text = (ROOT / "docs" / "scenarios.md").read_text()
    documented = set(re.findall(r"^### `\[controllers\.(\w+)\]`", text, re.M))
    assert documented == set(REGISTRY), (sorted(documented - set(REGISTRY)), sorted(set(REGISTRY) - documented))


def test_run_holds_one_controllers_traces_at_a_time(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Each controller's result is written and its traces released before the next runs: the peak memory of
    ``hosmc run`` with three controllers exceeds that with one by far less than one run's traces."""
    import tracemalloc

    from hosmc.scenario import trace_bytes

    def peak(controllers: str, out: str) -> int:
        argv = ["run", str(SETPOINT), "--out", str(tmp_path / out), "-q", "--no-plots", "--horizon", "2",
                "--controllers", controllers]  # fmt: skip
        assert cli.main(argv) == 0  # once untraced: compilation and imports are not what is measured
        tracemalloc.start()
        try:
            assert cli.main([*argv[:2], "--out", str(tmp_path / f"{out}_traced"), *argv[4:]]) == 0
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    one = peak("apid_tosmc", "one")
    three = peak("apid_tosmc,apid_sosmc,atosmc", "three")
    per_run = trace_bytes(2000, 10)  # 2 s at Ts = 1 ms, APID-TOSMC's 10 ctrl.* signals
    assert three - one < 0.5 * per_run, (one, three, per_run)
    print(f"peak {one} B with one controller, {three} B with three; one run's traces {per_run} B")
    # what is written is complete: every controller's traces and metrics
    doc = json.loads((tmp_path / "three_traced" / "metrics.json").read_text())
    assert list(doc["controllers"]) == ["apid_tosmc", "apid_sosmc", "atosmc"]
    for n in doc["controllers"]:
        assert (tmp_path / "three_traced" / f"{n}.csv").stat().st_size > 0.2 * per_run
