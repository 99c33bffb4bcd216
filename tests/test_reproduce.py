"""The reproduction pipeline: end to end on a short horizon, the regression tables, and the claim rules."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import re
import shutil
import subprocess
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from hosmc import cli
from hosmc.controllers import REGISTRY as CONTROLLERS
from hosmc.metrics import MetricSpec
from hosmc.paper import claims as pc
from hosmc.paper import data as pd
from hosmc.paper import fmt, regen, tables
from hosmc.paper.pipeline import ReproduceResult, reproduce
from hosmc.paper.runs import Run, ranking, run_scenario
from hosmc.paper.tuned import tune_all
from hosmc.registry import PLANTS
from hosmc.scenario_io import load

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"
VARIANTS = sorted((ROOT / "scenarios" / "variants").glob("*.toml"))

#: Tolerance of the regression tables (stated in tests/data/README.md).
RTOL = 1e-6
ATOL = 1e-12


def _strict_json(path: Path) -> object:
    """Parse JSON refusing the non-standard tokens NaN, Infinity and -Infinity."""

    def bad(token: str) -> None:
        raise AssertionError(f"{path.name}: bare {token} token")

    return json.loads(path.read_text(), parse_constant=bad)


# -- end to end -----------------------------------------------------------------------------------


BROKEN_PLUGIN = "hosmc_broken_plugin"
#: A wall time as hosmc.study.progress.format_duration writes it.
DURATION = r"(\d+ min \d+|\d+\.\d) s"


def _broken_plugin_site(root: Path) -> Path:
    """An installed distribution (as pip lays it out) whose controller and plant entry points raise on import."""
    root.mkdir(parents=True, exist_ok=True)
    (root / f"{BROKEN_PLUGIN}.py").write_text('raise RuntimeError("broken on purpose")\n')
    info = root / f"{BROKEN_PLUGIN}-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: hosmc-broken-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        f"[hosmc.controllers]\nbroken_ctrl = {BROKEN_PLUGIN}:Ctrl\n"
        f"[hosmc.plants]\nbroken_plant = {BROKEN_PLUGIN}:plant\n"
    )
    return root


@contextlib.contextmanager
def broken_plugin_installed(root: Path) -> Iterator[None]:
    """The broken distribution on ``sys.path``, the registries rediscovering their entry points (then restored)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(_broken_plugin_site(root)))
        for reg in (CONTROLLERS, PLANTS):
            mp.setattr(reg, "_pending", None)
            mp.setattr(reg, "_errors", {})
        yield


@dataclass
class Repro:
    out: Path
    stdout: str
    stderr: str


@pytest.fixture(scope="module")
def short_repro_run(tmp_path_factory: pytest.TempPathFactory) -> Repro:
    """``hosmc reproduce --horizon 1`` with its progress bar, in an environment with a broken plug-in installed."""
    tmp = tmp_path_factory.mktemp("repro")
    out = tmp / "paper"
    o, e = io.StringIO(), io.StringIO()
    with broken_plugin_installed(tmp / "site"), contextlib.redirect_stdout(o), contextlib.redirect_stderr(e):
        code = cli.main(["reproduce", "--out", str(out), "--horizon", "1"])
    assert code == 0, e.getvalue()
    return Repro(out, o.getvalue(), e.getvalue())


@pytest.fixture(scope="module")
def short_repro(short_repro_run: Repro) -> Path:
    return short_repro_run.out


def test_progress_ends_at_100_percent_and_the_total_time_is_printed(short_repro_run: Repro) -> None:
    lines = [x.strip() for x in short_repro_run.stderr.replace("\r", "\n").splitlines() if x.strip()]
    bars = [x for x in lines if x.startswith("hosmc reproduce:")]
    done, total = map(int, re.search(r"(\d+)/(\d+)", bars[-1]).groups())
    assert done == total and " 100%|" in bars[-1] and bars[-1].endswith("report]"), bars[-1]
    assert re.fullmatch(rf"wrote \d+ files to .+/ in {DURATION}", short_repro_run.stdout.splitlines()[-1])


def test_a_broken_plugin_is_a_warning_and_the_reproduction_goes_on(short_repro_run: Repro, tmp_path: Path) -> None:
    """The paper's controllers and plant are hosmc's own: a plug-in that does not import is reported, not fatal."""
    warned = [x for x in short_repro_run.stderr.splitlines() if x.startswith("hosmc: warning: ")]
    assert len(warned) == 2, short_repro_run.stderr  # the controller and the plant entry point, once each
    assert all(BROKEN_PLUGIN in w and "RuntimeError: broken on purpose" in w for w in warned)
    assert "Traceback" not in short_repro_run.stderr
    assert (short_repro_run.out / "REPORT.md").is_file()
    # the warning comes before anything is written
    seen: list[bool] = []

    def stop(msg: str) -> None:
        seen.append((tmp_path / "out").exists())
        raise KeyboardInterrupt

    with broken_plugin_installed(tmp_path / "site"), pytest.raises(KeyboardInterrupt):
        reproduce(tmp_path / "out", horizon=1, formats=("png",), progress=False, on_warning=stop)
    assert seen == [False]


def test_tunings_say_when_they_are_resumed(tmp_path: Path) -> None:
    said: list[str] = []
    for _ in range(2):
        tune_all(tmp_path, keys=("setpoint",), budget=2, controllers=("smc",), progress=said.append)
    assert said[0].startswith("[1/1] tuning smc on setpoint (2 trials)")
    assert re.fullmatch(rf"\[1/1\] smc on setpoint: 2 trials computed, {DURATION}", said[1]), said[1]
    assert re.fullmatch(rf"\[1/1\] smc on setpoint: resumed: all 2 trials were stored, {DURATION}", said[3]), said[3]


def test_pipeline_writes_every_file(short_repro: Path) -> None:
    expected = [f"{f.stem}.{ext}" for f in pd.FIGURES for ext in ("png", "pdf")]
    expected += ["table1_setpoint.csv", "table1_setpoint.md", "table2_path_following.csv",
                 "table2_path_following.md", "sensitivity.csv", "sensitivity.md", "claims.json", "metrics.json",
                 "REPORT.md"]  # fmt: skip
    for key in ("setpoint", "path_following"):
        for n in ("apid_tosmc", "apid_sosmc", "atosmc"):
            expected += [f"runs/{key}/{n}.csv", f"runs/{key}/{n}.json"]
    missing = [f for f in expected if not (short_repro / f).is_file() or (short_repro / f).stat().st_size == 0]
    assert not missing
    # the paper's numbering: Figs. 2 to 13, each once
    assert [f.number for f in pd.FIGURES] == list(range(2, 14))
    assert {p.name for p in short_repro.glob("fig*.png")} == {f"{f.stem}.png" for f in pd.FIGURES}


@pytest.fixture(scope="module")
def full_repro(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, set[Path], ReproduceResult]:
    """The default settings (full horizon, out = <repo>/results/paper) in a copy of a repository, with one
    variant (the literal singular term, which fails on path following): ``(repo, out, files before, result)``.

    The scenario directory sits in a copy of a repository (it has a pyproject.toml), the layout in which
    the reproduction used to write REPRODUCTION.md and docs/reproduction/ next to it.
    """
    repo = tmp_path_factory.mktemp("full") / "repo"
    (repo / "scenarios" / "variants").mkdir(parents=True)
    (repo / "pyproject.toml").write_text((ROOT / "pyproject.toml").read_text())
    for f in ("setpoint.toml", "path_following.toml", "variants/path_singular_paper.toml"):
        (repo / "scenarios" / f).write_text((ROOT / "scenarios" / f).read_text())
    before = {p for p in repo.rglob("*")}
    out = repo / "results" / "paper"
    res = reproduce(out, scenario_dir=repo / "scenarios", formats=("png",), traces=False, progress=False)
    return repo, out, before, res


def test_writes_nothing_outside_out(full_repro: tuple[Path, Path, set[Path], ReproduceResult]) -> None:
    repo, out, before, res = full_repro
    new = {p for p in repo.rglob("*")} - before
    inside = {out, *out.parents}
    outside = sorted(str(p.relative_to(repo)) for p in new if out not in p.parents and p not in inside)
    assert not outside
    assert all(out in p.parents for p in res.files)


def test_report_covers_every_claim_figure_and_variant(short_repro: Path) -> None:
    report = (short_repro / "REPORT.md").read_text()
    assert report.splitlines()[2].startswith("> **Not the paper's experiment:**")
    claims = _strict_json(short_repro / "claims.json")
    assert [c["key"] for c in claims] == ["table1", "table2", "chattering", "robustness", "gains", "stability",
                                          "tracking", "third_order"]  # fmt: skip
    for c in claims:
        assert c["verdict"] in pc.VERDICTS
        assert f"{c['title']}: **{c['verdict']}**" in report
    for f in pd.FIGURES:
        assert f"]({f.stem}.png)" in report
    for v in VARIANTS:
        assert f"`{v.stem}`" in report, v.stem
    # baselines carry their reconstruction marks, and the paper's values are shown as "paper"
    assert "APID-SOSMC†" in report and "ATOSMC‡" in report and "**paper** IAE" in report
    for item in range(1, 29):
        assert f"\n| {item} | " in report, f"reconstruction §5 #{item} missing from the assumptions"


def test_report_cites_the_paper_and_stands_alone(short_repro: Path) -> None:
    report = (short_repro / "REPORT.md").read_text()
    assert "10.32604/cmc.2022.025247" in report.splitlines()[0]
    assert "https://doi.org/10.32604/cmc.2022.025247" in report
    # words about how the project is developed, or files outside the repository (spelled as patterns so
    # that this file does not contain them)
    for pattern in (r"\bS[P]EC\b", r"\.\./s[h]ared", r"DESIG[N]\.md", r"PEER[S]\.md", r"this [m]achine"):
        assert re.search(pattern, report) is None, pattern
    assert re.search(r"\bissue\s*#?\d", report, re.IGNORECASE) is None
    assert "reconstruction §2.1.7" in report and "docs/reconstruction.md" in report
    history = report[report.index("\n## History\n") :]
    assert len(re.findall(r"^\d+\. ", history, re.MULTILINE)) == len(pd.HISTORY)


def test_report_numbers_are_the_tables_numbers(short_repro: Path) -> None:
    """Every number of the report's tables is the CSV value, formatted: nothing is typed by hand."""
    full = (short_repro / "REPORT.md").read_text()
    report = full[full.index("\n## Tables\n") : full.index("\n## Figures\n")]  # other tables list controllers too
    for stem in ("table1_setpoint", "table2_path_following"):
        with (short_repro / f"{stem}.csv").open() as f:
            rows = list(csv.DictReader(f))
        for row in rows:
            label = fmt.label(row["controller"])
            (line,) = [x for x in report.splitlines() if x.startswith(f"| {label} | ") and stem in _section(report, x)]
            cells = [c.strip() for c in line.strip("|").split("|")]
            cols = {"IAE": 2, "ITAE": 3, "ISE": 4, "IAE_sum": 5, "paper_IAE": 8, "u_max": 14, "u_applied_max": 15}
            for col, idx in cols.items():
                digits = 6 if col.startswith("paper") else 4
                assert cells[idx] == f"{float(row[col]):.{digits}g}", (stem, label, col)


def _section(report: str, line: str) -> str:
    """The table stem of the section a table line belongs to (by the nearest 'source' header above)."""
    head = report[: report.index(line)]
    return "table1_setpoint" if head.rfind("**Table 1") > head.rfind("**Table 2") else "table2_path_following"


def test_max_u_covers_the_whole_run_commanded_and_applied(short_repro: Path) -> None:
    """max |u| of Tables 1-2 is over the whole run (it was over the chattering window), commanded and applied."""
    for key, stem in (("setpoint", "table1_setpoint"), ("path_following", "table2_path_following")):
        with (short_repro / f"{stem}.csv").open() as f:
            rows = {r["controller"]: r for r in csv.DictReader(f)}
        for n, row in rows.items():
            trace = np.genfromtxt(short_repro / "runs" / key / f"{n}.csv", delimiter=",", names=True)
            assert float(row["u_max"]) == np.max(np.abs(trace["u"])), (key, n)
            assert float(row["u_applied_max"]) == np.max(np.abs(trace["u_applied"])), (key, n)
    # the largest control of the setpoint runs is at t = 0, outside the chattering window
    sc = load(ROOT / "scenarios" / "setpoint.toml", horizon=1.0)
    assert sc.metrics.chattering_window[0] > 0.0


def test_every_metric_header_says_what_and_where(short_repro: Path) -> None:
    """Each metric column names its signal and its span (whole run or a window), as METRIC_INFO says."""
    md = (short_repro / "table1_setpoint.md").read_text()
    header = [c.strip() for c in re.split(r"(?<!\\)\|", md.splitlines()[2].strip("|"))]
    sc = load(ROOT / "scenarios" / "setpoint.toml", horizon=1.0)
    for m in tables.TABLE_METRICS:
        h = fmt.metric_header(m, sc).replace("|", "\\|")
        assert h in header, m
    by_name = dict(zip(tables.TABLE_METRICS, [fmt.metric_header(m, sc) for m in tables.TABLE_METRICS], strict=True))
    assert by_name["u_max"].endswith("(commanded u, whole run)")
    assert by_name["u_applied_max"].endswith("(applied u, whole run)")
    assert by_name["TV"].endswith("(commanded u, t ∈ [0.5, 1] s)")
    assert "over the whole run" in md and "t ∈ [0.5, 1] s" in md


def test_json_files_have_no_nan_tokens_and_claims_no_markdown(short_repro: Path) -> None:
    runs = _strict_json(short_repro / "metrics.json")
    assert any(r["metrics"]["peak_after_event"] is None or r["t_fail"] is None for r in runs)  # NaN/None -> null
    claims = _strict_json(short_repro / "claims.json")

    def strings(v: object) -> list[str]:
        if isinstance(v, str):
            return [v]
        if isinstance(v, dict):
            return [s for x in v.values() for s in strings(x)] + [k for k in v if isinstance(k, str)]
        if isinstance(v, list):
            return [s for x in v for s in strings(x)]
        return []

    for c in claims:
        for s in strings(c):
            assert "\\|" not in s and "**" not in s and "\n" not in s, (c["key"], s)
        assert set(c) >= {"key", "title", "paper", "verdict", "rule", "thresholds", "numbers"}


def test_metrics_json_has_every_run(short_repro: Path) -> None:
    runs = _strict_json(short_repro / "metrics.json")
    assert len(runs) == 3 * (2 + 2 + len(VARIANTS))  # base, base without pulses, variants
    assert {r["status"] for r in runs} <= {"ok", "diverged", "left_valid_region"}


def test_makefile_copy_keeps_the_figure_links(short_repro: Path, tmp_path: Path) -> None:
    """``make publish-report`` (the second half of ``make reproduce``) copies the report with working links."""
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    subprocess.run(["make", "-s", "-C", str(tmp_path), "-f", str(ROOT / "Makefile"), "publish-report",
                    f"PAPER_OUT={short_repro}"], check=True, capture_output=True)  # fmt: skip
    copy = (tmp_path / "REPRODUCTION.md").read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", copy)
    assert len(links) == len(pd.FIGURES)
    for link in links:
        assert link.startswith("docs/reproduction/") and (tmp_path / link).is_file(), link
    assert re.sub(r"\]\(docs/reproduction/(fig)", r"](\1", copy) == (short_repro / "REPORT.md").read_text()


def test_sensitivity_table_reports_failed_runs(full_repro: tuple[Path, Path, set[Path], ReproduceResult]) -> None:
    # at the full horizon the literal singular term fails on path following (reconstruction §2.1.5)
    out = full_repro[1]
    rows = list(csv.DictReader((out / "sensitivity.csv").open()))
    (row,) = [r for r in rows if r["variant"] == "path_singular_paper"]
    assert row["status_apid_tosmc"] == "left_valid_region"
    assert 5.0 < float(row["t_fail_apid_tosmc"]) < 10.0
    assert row["rank_IAE"].endswith("apid_tosmc")  # a failed run ranks last
    assert "APID-TOSMC (failed)" in (out / "sensitivity.md").read_text()


# -- regression -----------------------------------------------------------------------------------


@pytest.mark.parametrize("bs", pd.BASE_SCENARIOS, ids=lambda b: b.key)
def test_tables_match_regression_data(bs: pd.BaseScenario) -> None:
    """Tables 1 and 2 at the default settings vs tests/data (regenerate: see tests/data/README.md)."""
    runs = run_scenario(load(ROOT / "scenarios" / bs.file), keep=False)
    got = tables.table_rows(bs.key, runs)
    with (DATA / f"{bs.table_stem}.csv").open() as f:
        ref = list(csv.DictReader(f))
    assert list(ref[0]) == list(tables.TABLE_COLUMNS)
    assert [r["controller"] for r in ref] == [r["controller"] for r in got]
    for g, r in zip(got, ref, strict=True):
        for col in tables.TABLE_COLUMNS:
            if isinstance(g[col], float):
                want = float(r[col])
                if math.isnan(want):
                    assert math.isnan(g[col]), (bs.key, g["controller"], col)
                else:
                    assert g[col] == pytest.approx(want, rel=RTOL, abs=ATOL), (bs.key, g["controller"], col)
            else:
                assert str(g[col]) == r[col], (bs.key, g["controller"], col)


def test_paper_values_are_the_papers_tables() -> None:
    # reconstruction §4.2 (EXACT): the only hand-typed numbers of the report
    t1, t2 = pd.PAPER_TABLES["setpoint"], pd.PAPER_TABLES["path_following"]
    assert t1["apid_tosmc"] == {"IAE": 15.1146, "ITAE": 20.6926, "ISE": 1.1023}
    assert t2["apid_sosmc"] == {"IAE": 24.0608, "ITAE": 128.4390, "ISE": 0.1741}
    for key, table in pd.PAPER_TABLES.items():
        with (DATA / f"{pd.base_scenario(key).table_stem}.csv").open() as f:
            for row in csv.DictReader(f):
                for m in ("IAE", "ITAE", "ISE"):
                    assert float(row[f"paper_{m}"]) == table[row["controller"]][m]


def test_regen_writes_the_tables_and_refuses_bad_arguments(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert regen.main(["--bogus"]) == 2
    assert regen.main([str(tmp_path / "a"), str(tmp_path / "b")]) == 2
    assert regen.main([str(tmp_path)]) == 0
    for bs in pd.BASE_SCENARIOS:
        with (tmp_path / f"{bs.table_stem}.csv").open() as f:
            assert next(csv.reader(f)) == list(tables.TABLE_COLUMNS)
    assert regen.main([str(tmp_path)]) == 0  # idempotent into an existing directory
    capsys.readouterr()


# -- decision rules on synthetic numbers ----------------------------------------------------------


def _runs(values: dict[str, dict[str, float]], status: dict[str, str] | None = None) -> dict[str, Run]:
    out = {}
    for n, v in values.items():
        m = dict.fromkeys(MetricSpec.NAMES, math.nan) | dict.fromkeys(("u_applied_max", "TV_applied"), math.nan)
        m.update(v)
        st = (status or {}).get(n, "ok")
        out[n] = Run("setpoint", n, st, None if st == "ok" else 1.0, m)
    return out


def _paper_like(scale: float) -> dict[str, dict[str, float]]:
    p = pd.PAPER_TABLES["setpoint"]
    return {n: {k: scale * v for k, v in p[n].items()} | {f"{k}_sum": v for k, v in p[n].items()} for n in p}


def test_ranking_rule() -> None:
    bs = pd.BASE_SCENARIOS[0]
    assert pc.claim_ranking(bs, _runs(_paper_like(0.01))).verdict == "supported"
    v = _paper_like(0.01)
    v["apid_sosmc"]["IAE"] = 0.0  # APID-SOSMC best on one metric: the order differs, APID-TOSMC still first elsewhere
    assert pc.claim_ranking(bs, _runs(v)).verdict == "partly"
    worst = {n: {k: (100.0 if n == "apid_tosmc" else 1.0) for k in ("IAE", "ITAE", "ISE", "IAE_sum", "ITAE_sum",
                                                                    "ISE_sum")} for n in v}  # fmt: skip
    assert pc.claim_ranking(bs, _runs(worst)).verdict == "not supported"
    # a failed APID-TOSMC run is never "first", whatever its partial metrics
    failed = _runs(_paper_like(0.01), {"apid_tosmc": "diverged"})
    assert ranking(failed, "IAE")[-1] == "apid_tosmc"
    c = pc.claim_ranking(bs, failed)
    assert c.verdict == "not supported" and c.numbers["failed"] == ["apid_tosmc"]


def test_chattering_rule() -> None:
    from types import SimpleNamespace

    sc = SimpleNamespace(metrics=MetricSpec(chattering_window=(5.0, 10.0)))  # only the metric spec is read
    names = ("apid_tosmc", "apid_sosmc", "atosmc")

    def verdict(tv: tuple[float, ...], hf: tuple[float, ...]) -> str:
        runs = _runs({n: {"TV": a, "hf_share": b, "u_max": 1.0} for n, a, b in zip(names, tv, hf, strict=True)})
        return pc.claim_chattering({"setpoint": (sc, runs)}, {}).verdict

    assert verdict((1.0, 2.0, 3.0), (0.1, 0.2, 0.3)) == "supported"
    assert verdict((1.0, 2.0, 3.0), (0.5, 0.2, 0.3)) == "partly"
    assert verdict((9.0, 2.0, 3.0), (0.5, 0.2, 0.3)) == "not supported"


def test_run_metrics_of_a_failed_run_follow_the_early_stop_rule() -> None:
    """The paper's runs take their metrics from hosmc.metrics.evaluate: a run that failed at 5-10 s did not record
    the end of any of its windows (metric window and whole run to 10 s, chattering window [5, 10] s), so every
    metric is NaN, never a partial value; its status and failure time say why."""
    from hosmc.metrics import evaluate

    sc = load(ROOT / "scenarios" / "variants" / "path_singular_paper.toml")
    r = run_scenario(sc, keep=True)["apid_tosmc"]
    assert r.status == "left_valid_region" and r.t_fail is not None and 5.0 < r.t_fail < 10.0
    assert r.metrics.keys() == evaluate(r.result, sc.metrics).keys() == set(MetricSpec.NAMES)
    assert all(math.isnan(v) for v in r.metrics.values())


def test_third_order_claim_measures_the_accuracy_orders():
    """The title's claim is decided from Levant's accuracy orders: a controller that keeps a true 3-sliding
    mode would pass the rule; APID-TOSMC's own orders are measured on the base scenarios (no pulse)."""
    from hosmc.paper.claims import claim_third_order
    from hosmc.paper.runs import ORDER_PERIODS, order_runs
    from hosmc.scenario_io import find_scenario_dir, load

    sc = load(find_scenario_dir() / "setpoint.toml", horizon=2.0)
    o = order_runs(sc, "explicit")
    assert [r.Ts for r in o.rows] == list(ORDER_PERIODS) and all(r.status == "ok" for r in o.rows)
    # the sign term acts on s'' directly: a first-order sliding mode on s'' (|s''| ~ Ts)
    assert abs(o.slopes["s_ddot"] - 1.0) < 0.3, o.slopes
    c = claim_third_order({"setpoint": [o]})
    assert c.verdict == "not supported"
    # the rule itself: orders (3, 2, 1) pass, and one order short fails
    good = {"discretization": "explicit", "rows": [], "slopes": {"s": 2.9, "s_dot": 1.95, "s_ddot": 1.0}}
    assert claim_third_order({"x": [good]}).verdict == "supported"
    short = {**good, "slopes": {"s": 2.9, "s_dot": 1.0, "s_ddot": 1.0}}
    assert claim_third_order({"x": [short]}).verdict == "not supported"


def test_chattering_study_rows_and_what_they_show():
    """Every configuration at every period and lag; the implicit sign law removes the numerical chattering of
    the explicit one (TV at least 100 times smaller) for each sign law, and a lag makes the applied control
    differ from the commanded one."""
    from hosmc.paper.runs import CHATTERING_CONFIGS, CHATTERING_LAGS, CHATTERING_PERIODS, chattering_runs
    from hosmc.scenario_io import find_scenario_dir, load

    sc = load(find_scenario_dir() / "setpoint.toml", horizon=2.0)
    rows = chattering_runs(sc)
    assert len(rows) == len(CHATTERING_CONFIGS) * len(CHATTERING_PERIODS) * len(CHATTERING_LAGS)
    assert all(r["status"] == "ok" for r in rows), [r for r in rows if r["status"] != "ok"]
    by = {(r["controller"], r["option"], r["Ts"], r["lag"]): r for r in rows}
    for name in ("apid_tosmc", "apid_sosmc", "smc"):
        for Ts in CHATTERING_PERIODS:
            explicit = by[(name, "sign, explicit", Ts, 0.0)]
            implicit = by[(name, "sign, implicit", Ts, 0.0)]
            assert implicit["TV"] < 1e-2 * explicit["TV"], (name, Ts, explicit["TV"], implicit["TV"])
            assert implicit["IAE"] == pytest.approx(explicit["IAE"], rel=0.1)
    lagged = by[("apid_tosmc", "sign, explicit", 1e-3, 2e-3)]
    assert lagged["TV_applied"] < lagged["TV"]  # the lag filters what reaches the plant


def test_tuned_reproduction_validates_the_scenarios_before_tuning(tmp_path: Path, monkeypatch, capsys) -> None:
    """A bad scenario file is the one-line error before the tunings (minutes of work) write anything."""
    import hosmc.paper.tuned

    def no_tuning(*a: object, **k: object) -> None:
        raise AssertionError("tuned before the scenario files were validated")

    monkeypatch.setattr(hosmc.paper.tuned, "tune_all", no_tuning)
    sdir = tmp_path / "scen"
    sdir.mkdir()
    bad = (ROOT / "scenarios" / "setpoint.toml").read_text().replace("Ts = 1e-3", "Ts = -1")
    (sdir / "setpoint.toml").write_text(bad)
    (sdir / "path_following.toml").write_text((ROOT / "scenarios" / "path_following.toml").read_text())
    out = tmp_path / "out"
    assert cli.main(["reproduce", "--tuned", "--scenarios", str(sdir), "--out", str(out), "-q"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert "setpoint.toml" in line and "scenario.Ts" in line and "-1" in line
    assert not out.exists()
