"""The reproduction pipeline: end to end on a short horizon, the regression tables, and the claim rules."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from hosmc import cli
from hosmc import reproduce as rp

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"

#: Tolerance of the regression tables (stated in tests/data/README.md).
RTOL = 1e-6
ATOL = 1e-12


# -- end to end -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def short_repro(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("repro") / "paper"
    root_report = ROOT / "REPRODUCTION.md"
    before = root_report.stat().st_mtime_ns if root_report.exists() else None
    assert cli.main(["reproduce", "--out", str(out), "--horizon", "1", "-q"]) == 0
    after = root_report.stat().st_mtime_ns if root_report.exists() else None
    assert before == after, "a shortened run must not overwrite REPRODUCTION.md"
    return out


def test_pipeline_writes_every_file(short_repro: Path) -> None:
    expected = [f"{f.stem}.{ext}" for f in rp.FIGURES for ext in ("png", "pdf")]
    expected += ["table1_setpoint.csv", "table1_setpoint.md", "table2_path_following.csv",
                 "table2_path_following.md", "sensitivity.csv", "sensitivity.md", "claims.json", "metrics.json",
                 "REPORT.md"]  # fmt: skip
    for key in ("setpoint", "path_following"):
        for n in ("apid_tosmc", "apid_sosmc", "atosmc"):
            expected += [f"runs/{key}/{n}.csv", f"runs/{key}/{n}.json"]
    missing = [f for f in expected if not (short_repro / f).is_file() or (short_repro / f).stat().st_size == 0]
    assert not missing
    # the paper's numbering: Figs. 2 to 13, each once
    assert [f.number for f in rp.FIGURES] == list(range(2, 14))
    assert {p.name for p in short_repro.glob("fig*.png")} == {f"{f.stem}.png" for f in rp.FIGURES}


def test_report_covers_every_claim_figure_and_variant(short_repro: Path) -> None:
    report = (short_repro / "REPORT.md").read_text()
    assert report.splitlines()[2].startswith("> **Not the paper's experiment:**")
    claims = json.loads((short_repro / "claims.json").read_text())
    assert [c["key"] for c in claims] == ["table1", "table2", "chattering", "robustness", "gains", "stability",
                                          "tracking"]  # fmt: skip
    for c in claims:
        assert c["verdict"] in ("supported", "partly", "not supported")
        assert f"{c['title']}: **{c['verdict']}**" in report
    for f in rp.FIGURES:
        assert f"]({f.stem}.png)" in report
    for v in sorted((ROOT / "scenarios" / "variants").glob("*.toml")):
        assert f"`{v.stem}`" in report, v.stem
    # baselines carry their reconstruction marks, and the paper's values are shown as "paper"
    assert "APID-SOSMC†" in report and "ATOSMC‡" in report and "**paper** IAE" in report
    for spec_item in range(1, 29):
        assert f"\n| {spec_item} | " in report, f"SPEC 5 #{spec_item} missing from the assumptions"


def test_report_numbers_are_the_tables_numbers(short_repro: Path) -> None:
    """Every number of the report's tables is the CSV value, formatted: nothing is typed by hand."""
    report = (short_repro / "REPORT.md").read_text()
    for stem in ("table1_setpoint", "table2_path_following"):
        with (short_repro / f"{stem}.csv").open() as f:
            rows = list(csv.DictReader(f))
        for row in rows:
            label = rp.label(row["controller"])
            (line,) = [x for x in report.splitlines() if x.startswith(f"| {label} | ") and stem in _section(report, x)]
            cells = [c.strip() for c in line.strip("|").split("|")]
            for col, idx in (("IAE", 2), ("ITAE", 3), ("ISE", 4), ("IAE_sum", 5), ("paper_IAE", 8)):
                digits = 6 if col.startswith("paper") else 4
                assert cells[idx] == f"{float(row[col]):.{digits}g}", (stem, label, col)


def _section(report: str, line: str) -> str:
    """The table stem of the section a table line belongs to (by the nearest 'source' header above)."""
    head = report[: report.index(line)]
    return "table1_setpoint" if head.rfind("**Table 1") > head.rfind("**Table 2") else "table2_path_following"


def test_metrics_json_has_every_run(short_repro: Path) -> None:
    runs = json.loads((short_repro / "metrics.json").read_text())
    n_var = len(list((ROOT / "scenarios" / "variants").glob("*.toml")))
    assert len(runs) == 3 * (2 + 2 + n_var)  # base, base without pulses, variants
    assert {r["status"] for r in runs} <= {"ok", "diverged", "left_valid_region"}


def test_sensitivity_table_reports_failed_runs(tmp_path: Path) -> None:
    # at the full horizon the literal singular term fails on path following (SPEC 2.1.5); it must be shown
    sdir = tmp_path / "scen"
    (sdir / "variants").mkdir(parents=True)
    for f in ("setpoint.toml", "path_following.toml"):
        (sdir / f).write_text((ROOT / "scenarios" / f).read_text())
    (sdir / "variants" / "path_singular_paper.toml").write_text(
        (ROOT / "scenarios" / "variants" / "path_singular_paper.toml").read_text())
    res = rp.reproduce(tmp_path / "out", scenario_dir=sdir, formats=("png",), traces=False, progress=False,
                       report_copy=False)  # fmt: skip
    rows = list(csv.DictReader((tmp_path / "out" / "sensitivity.csv").open()))
    (row,) = [r for r in rows if r["variant"] == "path_singular_paper"]
    assert row["status_apid_tosmc"] == "left_valid_region"
    assert 5.0 < float(row["t_fail_apid_tosmc"]) < 10.0
    assert row["rank_IAE"].endswith("apid_tosmc")  # a failed run ranks last
    assert "APID-TOSMC (failed)" in (tmp_path / "out" / "sensitivity.md").read_text()
    assert res.report_copy is None


# -- regression -----------------------------------------------------------------------------------


@pytest.mark.parametrize("bs", rp.BASE_SCENARIOS, ids=lambda b: b.key)
def test_tables_match_regression_data(bs: rp.BaseScenario) -> None:
    """Tables 1 and 2 at the default settings vs tests/data (regenerate: see tests/data/README.md)."""
    runs = rp.run_scenario(rp.load(ROOT / "scenarios" / bs.file), keep=False)
    got = rp.table_rows(bs.key, runs)
    with (DATA / f"{bs.table_stem}.csv").open() as f:
        ref = list(csv.DictReader(f))
    assert list(ref[0]) == list(rp.TABLE_COLUMNS)
    assert [r["controller"] for r in ref] == [r["controller"] for r in got]
    for g, r in zip(got, ref, strict=True):
        for col in rp.TABLE_COLUMNS:
            if isinstance(g[col], float):
                want = float(r[col])
                if math.isnan(want):
                    assert math.isnan(g[col]), (bs.key, g["controller"], col)
                else:
                    assert g[col] == pytest.approx(want, rel=RTOL, abs=ATOL), (bs.key, g["controller"], col)
            else:
                assert str(g[col]) == r[col], (bs.key, g["controller"], col)


def test_paper_values_are_the_papers_tables() -> None:
    # SPEC 4.2 (EXACT): the only hand-typed numbers of the report
    t1, t2 = rp.PAPER_TABLES["setpoint"], rp.PAPER_TABLES["path_following"]
    assert t1["apid_tosmc"] == {"IAE": 15.1146, "ITAE": 20.6926, "ISE": 1.1023}
    assert t2["apid_sosmc"] == {"IAE": 24.0608, "ITAE": 128.4390, "ISE": 0.1741}
    for key, table in rp.PAPER_TABLES.items():
        with (DATA / f"{dict((b.key, b.table_stem) for b in rp.BASE_SCENARIOS)[key]}.csv").open() as f:
            for row in csv.DictReader(f):
                for m in ("IAE", "ITAE", "ISE"):
                    assert float(row[f"paper_{m}"]) == table[row["controller"]][m]


# -- decision rules on synthetic numbers ----------------------------------------------------------


def _runs(values: dict[str, dict[str, float]], status: dict[str, str] | None = None) -> dict[str, rp.Run]:
    out = {}
    for n, v in values.items():
        m = dict.fromkeys(("IAE", "ITAE", "ISE", "IAE_sum", "ITAE_sum", "ISE_sum", "TV", "hf_share"), math.nan)
        m.update(v)
        st = (status or {}).get(n, "ok")
        out[n] = rp.Run("setpoint", n, st, None if st == "ok" else 1.0, m)
    return out


def _paper_like(scale: float) -> dict[str, dict[str, float]]:
    p = rp.PAPER_TABLES["setpoint"]
    return {n: {k: scale * v for k, v in p[n].items()} | {f"{k}_sum": v for k, v in p[n].items()} for n in p}


def test_ranking_rule() -> None:
    bs = rp.BASE_SCENARIOS[0]
    assert rp.claim_ranking(bs, _runs(_paper_like(0.01))).verdict == "supported"
    v = _paper_like(0.01)
    v["apid_sosmc"]["IAE"] = 0.0  # APID-SOSMC best on one metric: the order differs, APID-TOSMC still first elsewhere
    assert rp.claim_ranking(bs, _runs(v)).verdict == "partly"
    worst = {n: {k: (100.0 if n == "apid_tosmc" else 1.0) for k in ("IAE", "ITAE", "ISE", "IAE_sum", "ITAE_sum",
                                                                    "ISE_sum")} for n in v}  # fmt: skip
    assert rp.claim_ranking(bs, _runs(worst)).verdict == "not supported"
    # a failed APID-TOSMC run is never "first", whatever its partial metrics
    failed = _runs(_paper_like(0.01), {"apid_tosmc": "diverged"})
    assert rp.ranking(failed, "IAE")[-1] == "apid_tosmc"
    assert rp.claim_ranking(bs, failed).verdict == "not supported"


def test_chattering_rule() -> None:
    from types import SimpleNamespace

    from hosmc.metrics import MetricSpec

    sc = SimpleNamespace(metrics=MetricSpec(chattering_window=(5.0, 10.0)))  # only the metric spec is read
    names = ("apid_tosmc", "apid_sosmc", "atosmc")

    def verdict(tv: tuple[float, ...], hf: tuple[float, ...]) -> str:
        runs = _runs({n: {"TV": a, "hf_share": b, "u_max": 1.0} for n, a, b in zip(names, tv, hf, strict=True)})
        return rp.claim_chattering({"setpoint": (sc, runs)}, {}).verdict

    assert verdict((1.0, 2.0, 3.0), (0.1, 0.2, 0.3)) == "supported"
    assert verdict((1.0, 2.0, 3.0), (0.5, 0.2, 0.3)) == "partly"
    assert verdict((9.0, 2.0, 3.0), (0.5, 0.2, 0.3)) == "not supported"


def test_horizon_overrides_scale_events_and_windows() -> None:
    from hosmc.scenario import load_document

    doc = load_document(ROOT / "scenarios" / "setpoint.toml")
    ov = rp.horizon_overrides(doc, 2.0)
    assert ov["scenario.T"] == 2.0
    assert ov["disturbance.d_u.pulses.0.start"] == pytest.approx(0.5)
    assert ov["metrics.chattering_window"] == pytest.approx([1.0, 2.0])
    sc = rp.load(ROOT / "scenarios" / "setpoint.toml", horizon=2.0)
    assert sc.T == 2.0 and sc.metrics.event_time == pytest.approx(0.5)
    assert np.isclose(sc.d_u.pulses[0].duration, 1e-3)  # durations are not scaled: the impulse is the paper's


def test_metrics_of_a_run_that_stopped_before_the_chattering_window() -> None:
    """A failed run gets NaN for what it has no samples for, never an exception or a made-up number."""
    sc = rp.load(ROOT / "scenarios" / "variants" / "path_singular_paper.toml",
                 overrides={"metrics.chattering_window": [8.0, 10.0]})  # fmt: skip
    res = sc.run("apid_tosmc")
    assert res.status == "left_valid_region" and res.t[-1] < 8.0
    m = rp.run_metrics(res, sc.metrics)
    assert all(math.isnan(m[k]) for k in ("TV", "hf_share", "effort", "u_max"))
    assert m["IAE"] > 0.0 and math.isfinite(m["peak_after_event"])  # the error metrics cover t <= t_fail
    # an event after the last sample has no "peak after the event"
    sc2 = rp.load(ROOT / "scenarios" / "setpoint.toml",
                  overrides={"scenario.T": 2.0, "metrics.chattering_window": [0.0, 2.0]})  # fmt: skip
    m2 = rp.run_metrics(sc2.run("atosmc"), sc2.metrics)
    assert math.isnan(m2["peak_after_event"]) and math.isfinite(m2["TV"])


def test_root_copy_only_for_the_default_run(tmp_path: Path) -> None:
    sdir = ROOT / "scenarios"
    default = ROOT / "results" / "paper"
    assert rp._report_copy_target(True, default, sdir, None) == ROOT / "REPRODUCTION.md"
    assert rp._report_copy_target(True, default, sdir, 1.0) is None  # shortened: not the paper's experiment
    assert rp._report_copy_target(True, tmp_path, sdir, None) is None  # its figure links would point elsewhere
    assert rp._report_copy_target(False, default, sdir, None) is None
    assert rp._report_copy_target(str(tmp_path / "R.md"), tmp_path, sdir, None) == tmp_path / "R.md"
