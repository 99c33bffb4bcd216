"""The reproduction's verdicts through hosmc.stats: the measured envelope, the tie rule in the claims and the
sensitivity table, and the paired comparison on held-out draws."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from hosmc.batch import run_batch
from hosmc.metrics import MetricSpec
from hosmc.paper import claims as pc
from hosmc.paper import data as pd
from hosmc.paper import envelope as env
from hosmc.paper import fair
from hosmc.paper.report import envelope_markdown
from hosmc.paper.runs import Run, run_scenario, without_force
from hosmc.paper.tables import first_text
from hosmc.scenario import ScenarioError
from hosmc.scenario_io import find_scenario_dir, load
from hosmc.stats import Envelope
from hosmc.study import load_study

pytest.importorskip("scipy")

ROOT = Path(__file__).resolve().parents[1]


# -- the envelope ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def path_envelope() -> tuple[object, dict[str, dict[str, Envelope]]]:
    sc = load(find_scenario_dir() / "path_following.toml")
    runs = run_scenario(sc)
    nof = run_scenario(without_force(sc))
    return sc, env.measure(sc, runs, nof=nof, traces=True)


def test_envelope_of_the_sign_switching_controller_is_far_above_rounding(path_envelope) -> None:
    """A 1e-13 relative change of an input moves a metric of a smooth, well-conditioned run by ~1e-13 (times
    a condition number); APID-TOSMC's explicit sign term flips a switching decision and moves its metrics by
    far more. Every perturbed rerun is one of :data:`STEPS` x (knobs with a nonzero input)."""
    sc, e = path_envelope
    me = e["apid_tosmc"]
    assert {m for m in MetricSpec.NAMES} <= set(me) and "max_deviation" in me and "excursion_k_p_hat" in me
    assert me["IAE"].n == len(env.STEPS) * len(env.KNOBS)
    worst = max(me[m].relative for m in ("IAE", "ITAE", "ISE", "TV", "max_deviation"))
    assert worst > 1e-4, worst  # nine orders of magnitude above the perturbation
    # ATOSMC's law is continuous (super-twisting): its IAE moves at rounding level only
    assert e["atosmc"]["IAE"].relative < 1e-7
    # the report shows the measured value in its table
    md = envelope_markdown({"path_following": e}, {"path_following": sc}, list(env.KNOBS), env.EPSILON, env.STEPS)
    assert f"{100 * me['ITAE'].relative:.2g} %" in md
    assert "*Rule*" in md and "1e-13" in md


def test_the_literal_reading_of_the_papers_initial_gains_is_numerically_fragile() -> None:
    """APID-TOSMC with initial gains (20, 5, 2) on the setpoint experiment: the 1000 N pulse scaled by
    1 ± k·1e-13 alone moves IAE and ITAE by more than 0.1 % (rounding would move them by ~1e-12)."""
    sc = load(find_scenario_dir() / "setpoint.toml")
    ctrl = dataclasses.replace(sc.controllers["apid_tosmc"], k_p_hat0=20.0, k_i_hat0=5.0, k_d_hat0=2.0)
    base = dataclasses.replace(sc.setup("apid_tosmc"), controller=ctrl)
    pert = [p for knob, _, p in env.perturbed_setups(base) if knob == "force pulses"]
    assert len(pert) == len(env.STEPS)
    b = run_batch([base, *pert], metrics=sc.metrics)
    for m in ("IAE", "ITAE"):
        v = b.metrics[m]
        assert (v.max() - v.min()) / v[0] > 1e-3, (m, v)


def test_perturbations_leave_the_sampling_and_windows_alone() -> None:
    sc = load(find_scenario_dir() / "setpoint.toml")
    s = sc.setup("apid_tosmc")
    for knob, k, p in env.perturbed_setups(s):
        assert (p.Ts, p.n_steps, p.t0) == (s.Ts, s.n_steps, s.t0)
        f = 1.0 + k * env.EPSILON
        if knob == "force pulses":
            assert p.d_u.pulses[0].magnitude == s.d_u.pulses[0].magnitude * f
            assert p.d_u.pulses[0].start == s.d_u.pulses[0].start
        if knob == "initial state":
            assert p.x0[0] == s.x0[0] * f


# -- the tie rule in the claims -------------------------------------------------------------------


def _runs(values: dict[str, dict[str, float]]) -> dict[str, Run]:
    out = {}
    for n, v in values.items():
        m = dict.fromkeys(MetricSpec.NAMES, math.nan) | v
        out[n] = Run("setpoint", n, "ok", None, m)
    return out


def _envelopes(case: str, spreads: dict[str, float], metrics: tuple[str, ...]) -> dict:
    return {case: {n: {m: Envelope(1.0, 1.0, 1.0 + s, 8) for m in metrics} for n, s in spreads.items()}}


METRICS6 = ("IAE", "ITAE", "ISE", "IAE_sum", "ITAE_sum", "ISE_sum")


def test_a_margin_inside_the_envelope_is_a_tie_and_not_first() -> None:
    bs = pd.BASE_SCENARIOS[0]
    vals = {n: dict.fromkeys(METRICS6, 1.0) for n in ("apid_tosmc", "apid_sosmc", "atosmc")}
    for m in METRICS6:
        vals["apid_tosmc"][m] = 0.99  # 1 % better than both
        vals["atosmc"][m] = 1.5
    runs = _runs(vals)
    decided = pc.claim_ranking(bs, runs)
    assert decided.numbers["first_pairs"] == 6 and decided.verdict == "partly"
    # a 2 % spread of APID-TOSMC's values: every 1 % margin is inside it
    tied = pc.claim_ranking(bs, runs, _envelopes("setpoint", {"apid_tosmc": 0.02}, METRICS6))
    assert tied.verdict == "not supported"
    assert tied.numbers["first_pairs"] == 0 and tied.numbers["tied_first_pairs"] == 6
    v = tied.numbers["IAE"]["verdict_ours"]
    assert v["outcome"] == "tie" and v["reason"] == "below sensitivity"
    assert v["sensitivity"] == pytest.approx(0.02)
    assert tied.numbers["IAE"]["ours_integral_relations"] == ["", "≈", "<"]
    # the spread is the envelope of the case the runs belong to: another case's envelope changes nothing
    other = pc.claim_ranking(bs, runs, _envelopes("path_following", {"apid_tosmc": 0.02}, METRICS6))
    assert other.numbers["first_pairs"] == 6


def test_chattering_and_sensitivity_first_use_the_tie_rule() -> None:
    from types import SimpleNamespace

    sc = SimpleNamespace(metrics=MetricSpec(chattering_window=(5.0, 10.0)))
    runs = _runs({
        "apid_tosmc": {"TV": 99.0, "hf_share": 0.1, "u_max": 1.0, "IAE": 0.99},
        "apid_sosmc": {"TV": 100.0, "hf_share": 0.2, "u_max": 1.0, "IAE": 1.0},
        "atosmc": {"TV": 300.0, "hf_share": 0.3, "u_max": 1.0, "IAE": 2.0},
    })  # fmt: skip
    assert pc.claim_chattering({"setpoint": (sc, runs)}, {}).verdict == "supported"
    envs = _envelopes("setpoint", {"apid_tosmc": 5.0}, ("TV",))
    c = pc.claim_chattering({"setpoint": (sc, runs)}, {}, envs)
    assert c.verdict == "partly"  # TV 1 % lower, inside a 5 N spread: only the HF share is decided
    assert c.numbers["scenarios"]["setpoint"]["verdicts"]["apid_sosmc"]["TV"]["outcome"] == "tie"
    assert first_text(runs, "setpoint", "IAE", None) == "yes"
    assert first_text(runs, "setpoint", "IAE", _envelopes("setpoint", {"apid_sosmc": 0.05}, ("IAE",))) == "tie"
    assert first_text(runs, "setpoint", "TV", {"setpoint": {}}) == "yes"


def test_robustness_least_deviation_is_decided_with_its_envelope() -> None:
    """On the path-following experiment APID-TOSMC's max |e − e_nf| and APID-SOSMC's differ by less than
    APID-TOSMC's own measured spread: the claim calls it a tie; without the envelope it is decided."""
    sc = load(find_scenario_dir() / "path_following.toml")
    runs = run_scenario(sc)
    nof = {"path_following": run_scenario(without_force(sc))}
    base = {"path_following": (sc, runs)}
    e = {"path_following": env.measure(sc, runs, nof=nof["path_following"], traces=True)}
    plain = pc.claim_robustness(base, nof, {})
    with_env = pc.claim_robustness(base, nof, {}, e)
    d0 = plain.numbers["scenarios"]["path_following"]["controllers"]
    d1 = with_env.numbers["scenarios"]["path_following"]["controllers"]
    margin = abs(d0["apid_tosmc"]["max_deviation"] - d0["apid_sosmc"]["max_deviation"])
    spread = d1["apid_tosmc"]["max_deviation_sensitivity"] + d1["apid_sosmc"]["max_deviation_sensitivity"]
    lower = d0["apid_tosmc"]["max_deviation"] < d0["apid_sosmc"]["max_deviation"]
    expected = "tie" if margin <= spread else "better" if lower else "worse"
    assert d1["apid_sosmc"]["verdict_proposed"]["outcome"] == expected
    assert d0["apid_sosmc"]["verdict_proposed"]["outcome"] != "tie"  # a nonzero margin, no envelope


# -- the paired comparison on held-out draws ------------------------------------------------------


@pytest.fixture(scope="module")
def heldout_small() -> fair.PairedComparison:
    study = fair.with_draws(fair.heldout_study("setpoint"), samples=8)
    return fair.compare_on_heldout(study, sensitivity_draws=1, n_resamples=999)


def test_heldout_studies_exist_and_new_draws_are_new() -> None:
    for key in fair.HELDOUT_STUDIES:
        st = fair.heldout_study(key)
        assert st.mode == "monte_carlo" and set(fair.FAIR_CONTROLLERS) <= set(st.controllers)
        assert st.repeats >= 50
    st = fair.heldout_study("setpoint")
    other = fair.with_draws(st, seed=st.seed + 1)
    assert other.hash != st.hash and other.seed == st.seed + 1
    assert st.sample_values(0) != other.sample_values(0)
    assert fair.with_draws(st, samples=5).sample_values(3) == st.sample_values(3)  # a prefix of the same draws
    # the shipped Monte Carlo study of the setpoint case draws other plants than the held-out set
    mc = load_study(ROOT / "studies" / "monte_carlo_setpoint.toml")
    assert mc.seed != st.seed
    with pytest.raises(ScenarioError, match="training study's seed"):
        fair.compare_on_heldout(st, training_seed=st.seed)


def test_paired_verdicts_on_heldout_draws(heldout_small: fair.PairedComparison) -> None:
    c = heldout_small
    assert set(c.verdicts) == set(fair.FAIR_CONTROLLERS) - {"apid_tosmc"}
    assert c.samples == 8 and all(v == 0 for v in c.failed.values())
    n_pert = len(env.perturbed_setups(fair.heldout_study("setpoint").scenario(0).setup("apid_tosmc")))
    assert c.runs == len(fair.FAIR_CONTROLLERS) * (8 + n_pert)
    # on the paper's case ATOSMC's IAE is more than twice APID-TOSMC's: clear on 8 draws
    v = c.verdicts["atosmc"]["IAE"]
    assert v.outcome == "better" and v.ci is not None and v.ci[1] < 0.0 and v.n == 8
    # the means are the means of the paired values
    assert v.a == pytest.approx(c.means["apid_tosmc"]["IAE"]) and v.b == pytest.approx(c.means["atosmc"]["IAE"])
    # the explicit sign term chatters: APID-TOSMC's TV is orders of magnitude above the continuous laws'
    assert c.verdicts["super_twisting"]["TV"].outcome == "worse"
    md = fair.fair_markdown([c])
    assert "held-out study `heldout_setpoint`" in md and "CI [" in md and "registered defaults, untuned" in md
    json.dumps(c.as_dict(), allow_nan=True)


def test_paired_comparison_is_deterministic_and_uses_the_given_parameters(
    heldout_small: fair.PairedComparison, tmp_path: Path
) -> None:
    study = fair.with_draws(fair.heldout_study("setpoint"), samples=8)
    again = fair.compare_on_heldout(study, sensitivity_draws=1, n_resamples=999)
    assert again.verdicts == heldout_small.verdicts and again.means == heldout_small.means
    f = tmp_path / "best.toml"
    f.write_text("[controllers.super_twisting]\nalpha = 40.0\n")
    params = fair.read_parameters(f)
    assert params == {"super_twisting": {"alpha": 40.0}}
    tuned = fair.compare_on_heldout(study, params, label="tuned", sensitivity_draws=0, n_resamples=999)
    assert tuned.means["super_twisting"]["IAE"] != heldout_small.means["super_twisting"]["IAE"]
    for n in ("apid_tosmc", "apid_sosmc", "atosmc", "smc"):  # the others are untouched
        assert tuned.means[n] == heldout_small.means[n]
    assert all(s == 0.0 for per in tuned.sensitivity.values() for s in per.values())
    assert "alpha = 40" in fair.fair_markdown([tuned])


def test_paired_spec_from_tuning_results(tmp_path: Path) -> None:
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text("[controllers.smc]\nK = 30.0\n")
    b.write_text("[controllers.super_twisting]\nalpha = 12.0\n")
    spec = fair.PairedSpec.from_files({"setpoint": [a, b]}, samples=4, training_seeds={"setpoint": 7})
    assert spec.params == {"setpoint": {"smc": {"K": 30.0}, "super_twisting": {"alpha": 12.0}}}
    assert spec.label == "tuned" and spec.training_seeds == {"setpoint": 7} and str(a) in spec.source
    with pytest.raises(ScenarioError, match=r"controllers\.smc.*also set by"):
        fair.PairedSpec.from_files({"setpoint": [a, a]})


def test_bad_parameter_files_name_the_file_and_key(tmp_path: Path) -> None:
    study = fair.with_draws(fair.heldout_study("setpoint"), samples=2)
    bad = tmp_path / "bad.toml"
    bad.write_text("[controllers.nonesuch]\nk = 1.0\n")
    with pytest.raises(ScenarioError, match=r"bad\.toml.*controllers\.nonesuch"):
        fair.read_parameters(bad)
    (tmp_path / "empty.toml").write_text("x = 1\n")
    with pytest.raises(ScenarioError, match="controllers"):
        fair.read_parameters(tmp_path / "empty.toml")
    with pytest.raises(ScenarioError, match=r"best\.toml.*controllers\.smc\.K"):
        fair.compare_on_heldout(study, {"smc": {"K": -1.0}}, source="best.toml")
    with pytest.raises(ScenarioError, match="nested_hosm3"):
        fair.compare_on_heldout(study, {"nested_hosm3": {"alpha": 1.0}}, source="best.toml")


@pytest.mark.slow
def test_pipeline_writes_the_paired_section(tmp_path: Path) -> None:
    from hosmc.paper.pipeline import reproduce

    out = tmp_path / "paper"
    res = reproduce(out, horizon=1.0, formats=("png",), variants=False, traces=False, progress=False,
                    paired=fair.PairedSpec(samples=3))  # fmt: skip
    assert "## Paired comparison on held-out draws" in res.report
    assert "## Numerical sensitivity: how verdicts are decided" in res.report
    data = json.loads((out / "paired.json").read_text())
    assert [d["study"] for d in data] == ["heldout_setpoint", "heldout_path_following"]
    rows = json.loads((out / "envelope.json").read_text())["rows"]
    assert {r["case"] for r in rows} == {"setpoint", "path_following"}
    assert np.all([r["n"] > 0 for r in rows])


def test_paired_draws_on_disk_recompute_every_interval(heldout_small: fair.PairedComparison, tmp_path: Path) -> None:
    """paired_draws.parquet holds every draw's metrics: the pairs read back from it give each verdict's mean and
    interval again, with the resamples, seed and confidence the comparison states (and the report prints)."""
    import pyarrow.parquet as pq

    from hosmc import stats

    c = heldout_small
    path = fair.write_draws(tmp_path / "paired_draws.parquet", [c])
    tab = pq.read_table(path).to_pylist()
    assert len(tab) == c.samples * len(c.failed)
    assert list(tab[0])[: len(fair.DRAW_COLUMNS)] == list(fair.DRAW_COLUMNS)
    rows = {(r["controller"], r["draw"]): r for r in tab}
    for other, per in c.verdicts.items():
        for m, v in per.items():
            both = [j for j in range(c.samples) if rows[("apid_tosmc", j)]["ok"] and rows[(other, j)]["ok"]]
            a = np.array([rows[("apid_tosmc", j)][m] for j in both])
            b = np.array([rows[(other, j)][m] for j in both])
            again = stats.compare_paired(
                a, b, v.sensitivity, confidence=c.confidence, n_resamples=c.n_resamples, seed=c.bootstrap_seed
            )
            assert again == v, (other, m)
    md = fair.fair_markdown([c])
    assert f"{c.n_resamples} resamples, seed {c.bootstrap_seed}" in md and "paired_draws.parquet" in md


def test_paired_comparison_defaults_to_the_stats_resamples_and_reports_robust_means(
    heldout_small: fair.PairedComparison,
) -> None:
    """One source for the bootstrap settings: the comparison's defaults are hosmc.stats'; the median and the
    trimmed mean of every metric are those of the ok draws, beside the mean."""
    import inspect

    from hosmc import stats

    sig = inspect.signature(fair.compare_on_heldout).parameters
    assert sig["n_resamples"].default == stats.DEFAULT_RESAMPLES == 9999
    assert sig["seed"].default == stats.DEFAULT_SEED
    c = heldout_small
    for n, per in c.draws.items():
        ok = per["ok"]
        tv = per["TV"][ok]
        assert c.medians[n]["TV"] == pytest.approx(float(np.median(tv)))
        k = int(fair.TRIM * len(tv))
        trimmed = float(np.mean(np.sort(tv)[k : len(tv) - k]))
        assert c.trimmed_means[n]["TV"] == pytest.approx(trimmed)
    md = fair.fair_markdown([c])
    assert "median TV" in md and "trimmed mean TV" in md


def _fake_comparison(budget: str, outcome: str) -> fair.PairedComparison:
    from hosmc.stats import compare_paired

    a = np.linspace(1.0, 2.0, 6)
    b = a + (0.5 if outcome == "better" else -0.5 if outcome == "worse" else 0.0)
    v = compare_paired(a, b, 1.0 if outcome == "tie" else 0.0, n_resamples=199)
    assert v.outcome == outcome
    return fair.PairedComparison(
        scenario="setpoint", study="s", seed=1, samples=6, parameters={}, label=f"budget {budget}", failed={
            "apid_tosmc": 0, "smc": 0}, means={"apid_tosmc": {"IAE": 1.0}, "smc": {"IAE": 1.0}},
        sensitivity={"apid_tosmc": {"IAE": 0.0}, "smc": {"IAE": 0.0}}, verdicts={"smc": {"IAE": v}},
        pairs={"smc": 6}, runs=12, medians={"apid_tosmc": {"IAE": 1.0}, "smc": {"IAE": 1.0}},
        trimmed_means={"apid_tosmc": {"IAE": 1.0}, "smc": {"IAE": 1.0}}, budget=budget,
    )  # fmt: skip


def test_verdicts_that_change_with_the_budget_are_the_headline() -> None:
    """Two comparisons of one experiment at different budgets: every verdict that differs is listed and the
    section starts with it; the same budget twice, or equal verdicts, report no change."""
    worse, better = _fake_comparison("equal", "worse"), _fake_comparison("apid_tosmc 256", "better")
    assert fair.budget_changes([worse, better]) == [
        ("setpoint", "equal", "apid_tosmc 256", "smc", "IAE", "worse", "better")
    ]
    md = fair.fair_markdown([worse, better])
    assert md.startswith("**Budget.** 1 paired verdicts of APID-TOSMC change with the tuning budget")
    assert "IAE against" in md.split("\n")[0] and "worse → better" in md.split("\n")[0]
    same = _fake_comparison("apid_tosmc 256", "worse")
    assert fair.budget_changes([worse, same]) == []
    assert fair.budget_headline([worse, same]).startswith("No paired verdict")
    assert fair.budget_headline([worse]) == "" and not fair.fair_markdown([worse]).startswith("**Budget.**")


def test_budget_headline_goes_under_the_claims_overview() -> None:
    from hosmc.paper.report import render_report

    worse, better = _fake_comparison("equal", "worse"), _fake_comparison("apid_tosmc 256", "better")
    head = fair.budget_headline([worse, better])
    sc = load(find_scenario_dir() / "setpoint.toml", horizon=1.0)
    md = render_report(
        scenarios={"setpoint": sc}, tables={}, claims=[], sensitivity="", assumptions="", horizon=1.0, command="x",
        n_runs=0, formats=(), fair=fair.fair_markdown([worse, better]), fair_headline=head,
    )  # fmt: skip
    overview = md[md.index("## Claims at a glance") : md.index("## Tables")]
    assert head in overview and "worse → better" in overview
