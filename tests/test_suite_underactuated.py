"""``hosmc reproduce --suite underactuated``: it writes only under --out, its tables are its runs', its inputs are
checked before anything runs, and a bad suite name is one line with exit code 2."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from hosmc import cli
from hosmc.outdir import MARKER, OutputDirError, write_marker
from hosmc.paper.fmt import g
from hosmc.scenario import ScenarioError
from hosmc.suites import underactuated as ua
from hosmc.suites.crane_metrics import CONFIGS, PUBLISHED, law_gains
from hosmc.suites.ua_figures import FIGURES
from hosmc.suites.ua_report import PUBLISHED_RUNS

ROOT = Path(__file__).resolve().parents[1]
#: A smoke run: every scenario cut to this horizon [s], two draws per paired study.
HORIZON = 0.05


@pytest.fixture(scope="module")
def smoke(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, ua.UAResult]:
    """One smoke run through the command line, from an empty working directory beside --out."""
    base = tmp_path_factory.mktemp("ua")
    cwd, out = base / "cwd", base / "out"
    cwd.mkdir()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        rc = cli.main(["reproduce", "--suite", "underactuated", "--out", str(out), "--horizon", str(HORIZON),
                       "--draws", "2", "--no-pdf", "-q", "--scenarios", str(ROOT / "scenarios")])  # fmt: skip
    finally:
        os.chdir(old)
    assert rc == 0
    return base, cwd, out


def test_writes_only_under_out(smoke: tuple[Path, Path, Path]) -> None:
    base, cwd, out = smoke
    assert sorted(p.name for p in base.iterdir()) == ["cwd", "out"]
    assert list(cwd.iterdir()) == []  # nothing in the working directory
    marker = json.loads((out / MARKER).read_text())
    assert marker["command"] == ua.COMMAND
    top = {p.name for p in out.iterdir()} - {MARKER}
    assert top == set(marker["files"])  # every name it wrote is recorded as its own
    assert {"REPORT.md", "cart_pole.csv", "crane_opensmc_metrics.csv", "metrics.json", "runs",
            "ua_crane_nominal.png", "ua_swing_up.png"} <= top  # fmt: skip
    assert "Smoke run: every scenario shortened" in (out / "REPORT.md").read_text()


def test_table_is_the_runs(smoke: tuple[Path, Path, Path]) -> None:
    """IAE of the cart position recomputed from the written trace equals the CSV table's and the report's."""
    _, _, out = smoke
    with (out / "runs" / "cart_pole_offset" / "lqr_smc.csv").open() as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["t"]) for r in rows])
    e = np.array([float(r["e_x"]) for r in rows])
    iae = float(np.trapezoid(np.abs(e), t))  # the metric window is the whole run
    with (out / "cart_pole.csv").open() as f:
        table = {r["case"]: r for r in csv.DictReader(f)}
    have = float(table["cart_pole_offset/lqr_smc"]["IAE.x"])
    assert math.isclose(have, iae, rel_tol=1e-9)
    report = (out / "REPORT.md").read_text()
    row = "| LQR-surface SMC [surface DESIGN, reaching GUESS] | ok"
    line = next(ln for ln in report.splitlines() if ln.startswith(row))
    assert line.split(" | ")[2].split(" ±")[0] == g(iae, 4)
    # and the swing-up's switch times in the report are the trace's mode changes
    with (out / "runs" / "cart_pole_swing_up" / "supervisor.csv").open() as f:
        sw = list(csv.DictReader(f))
    mode = np.array([float(r["ctrl.mode"]) for r in sw])
    assert report.count("(catch)") == int(np.sum(np.diff(mode) > 0))


def test_refuses_a_paper_directory(tmp_path: Path) -> None:
    """The suite never writes into (never replaces the REPORT.md of) the paper's output directory."""
    write_marker(tmp_path, "reproduce", ["REPORT.md"])
    (tmp_path / "REPORT.md").write_text("the paper's report\n")
    with pytest.raises(OutputDirError, match="hosmc reproduce"):
        ua.reproduce(tmp_path, scenario_dir=ROOT / "scenarios", horizon=HORIZON, progress=False)
    assert (tmp_path / "REPORT.md").read_text() == "the paper's report\n"


def test_designed_coefficients_are_checked(tmp_path: Path) -> None:
    """A scenario file whose LQR-surface coefficient is not the design is refused, naming the file and the key."""
    sdir = tmp_path / "scenarios"
    shutil.copytree(ROOT / "scenarios" / "underactuated", sdir / "underactuated")
    f = sdir / "underactuated" / "cart_pole_offset.toml"
    f.write_text(f.read_text().replace("c2 = 49.5071684188436", "c2 = 49.6"))
    with pytest.raises(ScenarioError, match=r"cart_pole_offset\.toml.*controllers\.lqr_smc\.c2.*49\.6"):
        ua.load_scenarios(sdir)
    assert not (tmp_path / "out").exists()


def test_published_rows_are_the_runs_with_the_published_tables_gains(smoke: tuple[Path, Path, Path]) -> None:
    """The rows set beside the published table are the runs with the gains and clip of the script that made it
    (CONFIGS["paper"]): the incremental and combining laws' come from crane_published.toml, not from the example
    script's gains of crane_step.toml, and the scenario's laws and force limit are that gain set."""
    _, _, out = smoke
    with (out / "crane_opensmc_metrics.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if r["gains"] == "paper"]
    assert {r["controller"]: r["scenario"] for r in rows} == PUBLISHED_RUNS
    assert set(PUBLISHED_RUNS) == set(PUBLISHED)
    assert PUBLISHED_RUNS["combining_hsmc"] == "crane_published"
    scs = ua.load_scenarios(ROOT / "scenarios")
    for name, key in PUBLISHED_RUNS.items():
        sc = scs[key]
        assert dataclasses.asdict(sc.controllers[name]) == law_gains(name, "paper"), (key, name)
        assert sc.actuator[0].u_max == CONFIGS["paper"]["u_max"][name], (key, name)
    # and the two gain sets differ where the published table's script departs from the example's
    assert law_gains("combining_hsmc", "paper") != law_gains("combining_hsmc", "script")
    # and the report shows them as the table of those gains
    report = (out / "REPORT.md").read_text()
    assert "**With the gains that made the published table** (examples/run_final_tables.m)" in report


@pytest.mark.parametrize("old, new, key", [
    ("eta = 0.03", "eta = 0.04", r"controllers\.incremental_hsmc\.eta.*0\.03.*got 0\.04"),
    ("u_max = 500.0", "u_max = 400.0", r"actuator\.u_max.*500\.0.*got 400\.0"),
])  # fmt: skip
def test_published_gain_copies_are_checked(old: str, new: str, key: str, tmp_path: Path) -> None:
    """crane_published.toml's gains and force limit are copies of CONFIGS["paper"]: a differing copy is refused,
    naming the file and the key, before anything runs."""
    sdir = tmp_path / "scenarios"
    shutil.copytree(ROOT / "scenarios" / "underactuated", sdir / "underactuated")
    f = sdir / "underactuated" / "crane_published.toml"
    text = f.read_text()
    assert old in text
    f.write_text(text.replace(old, new))
    with pytest.raises(ScenarioError, match=r"crane_published\.toml.*" + key):
        ua.load_scenarios(sdir)


@pytest.mark.parametrize("argv, must", [
    (["reproduce", "--suite", "nope"], "invalid choice: 'nope'"),
    (["reproduce", "--suite", "underactuated", "--tuned"], "--tuned is an option of --suite paper"),
    (["reproduce", "--draws", "3"], "--draws is an option of --suite underactuated"),
])  # fmt: skip
def test_bad_suite_arguments_are_one_line_exit_2(argv: list[str], must: str, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    rc = cli.main([*argv, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and must in err
    assert not (tmp_path / "o").exists()


def test_makefile_publishes_the_report_with_working_links(smoke: tuple[Path, Path, Path], tmp_path: Path) -> None:
    """``make publish-underactuated`` (the last step of ``make reproduce``) copies the report and its figures."""
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    _, _, out = smoke
    subprocess.run(["make", "-s", "-C", str(tmp_path), "-f", str(ROOT / "Makefile"), "publish-underactuated",
                    f"UA_OUT={out}"], check=True, capture_output=True)  # fmt: skip
    copy = (tmp_path / "UNDERACTUATED.md").read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", copy)
    assert len(links) == len(FIGURES)
    for link in links:
        assert link.startswith("docs/underactuated/ua_") and (tmp_path / link).is_file(), link
    assert re.sub(r"\]\(docs/underactuated/(ua_)", r"](\1", copy) == (out / "REPORT.md").read_text()


def test_tuning_under_spread_is_reported_and_paired_on_held_out_draws(smoke: tuple[Path, Path, Path]) -> None:
    """The aggregated law tuned by hosmc tune (its directory under --out), the gains the report and verdicts.json
    give are those of the tuning run's summary and best.toml, and the tuned law ran on every draw of the spread
    study, paired with OpenSMC's gains on each metric."""
    _, _, out = smoke
    summary = json.loads((out / ua.TUNING / "summary.json").read_text())
    best = summary["best_params"]
    assert set(best) == {"c1", "c2", "alpha", "kappa", "eta"}
    best_toml = (out / ua.TUNING / "best.toml").read_text()
    for k, v in best.items():
        assert f"{k} = {v!r}" in best_toml
    tuned = json.loads((out / "verdicts.json").read_text())["crane_tuned"]
    assert tuned["tuning"]["best"] == best and tuned["tuning"]["start"] == summary["start_params"]
    assert {(r["a"], r["b"]) for r in tuned["pairs"]} == {(ua.TUNED, "aggregated_hsmc")}
    assert {r["metric"] for r in tuned["pairs"]} == set(ua.PAIRED_METRICS)
    keys = {r["case"] for r in json.loads((out / "metrics.json").read_text())}
    assert {f"crane_spread/{ua.TUNED}/{j}" for j in range(2)} <= keys
    report = (out / "REPORT.md").read_text()
    assert "### 1.4 Tuning under parameter spread" in report
    assert f"| c1 | {g(summary['start_params']['c1'], 4)} | {g(best['c1'], 4)} |" in report
