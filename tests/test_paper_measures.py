"""What the reproduction's claims measure: recovery against the run without the pulse, a chattering window
clear of the pulse response, the long run behind the third-order claim, and V with the implicit law."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from hosmc import metrics as hm
from hosmc.paper import claims as pc
from hosmc.paper.runs import Run, force_deviation, implicit_run, run_scenario, sliding_run, without_force
from hosmc.scenario_io import find_scenario_dir, load


class _Res(SimpleNamespace):
    """The part of a SimResult the claims read: ``t``, signals by name, ``ok`` and ``status``."""

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]


def _res(t: np.ndarray, **signals: np.ndarray) -> _Res:
    return _Res(t=t, signals=signals, ok=True, status="ok")


def test_recovery_time_is_measured_against_the_run_without_the_pulse() -> None:
    """A slow transient that both runs share, and a kick that decays with tau = 0.2 s: the recovery time is the
    kick's, tau ln(1/fraction), while the band on |e| itself is left only when the transient has decayed."""
    t = np.arange(0, 10001) * 1e-3
    t_ev, tau, frac = 2.5, 0.2, 0.1
    shared = 0.01 * np.exp(-t / 3.0)  # the transient still decaying at the event
    kick = np.where(t >= t_ev, 0.02 * np.exp(-(t - t_ev) / tau), 0.0)
    res, ref = _res(t, e=shared + kick), _res(t, e=shared)
    peak, rec = force_deviation(res, ref, t_ev, frac)
    assert peak == pytest.approx(0.02)
    assert rec == pytest.approx(tau * math.log(1 / frac), abs=1.5e-3)  # to the 1 ms grid
    assert hm.recovery_time(t, res["e"], t_ev, frac) > 3 * rec  # the transient's decay (1.74 s), not the kick's
    # a deviation that never decays (an offset the force left) never recovers
    stuck = _res(t, e=shared + np.where(t >= t_ev, 0.02, 0.0))
    assert math.isnan(force_deviation(stuck, ref, t_ev, frac)[1])


@pytest.fixture(scope="module")
def path_runs():
    sc = load(find_scenario_dir() / "path_following.toml")
    return sc, run_scenario(sc), run_scenario(without_force(sc))


def test_path_following_chattering_window_holds_no_pulse_response(path_runs) -> None:
    """The chattering window of the path-following case starts after the pulse response: the pulse changes
    ATOSMC's and APID-SOSMC's TV over it by less than RULES["pulse_tv_share"], and the continuous law's
    |e - e_nf| is back within its recovery band before the window starts. A window from the pulse on is
    flagged. (APID-TOSMC's TV stays higher after the pulse for good: its adaptive gains moved during it, a
    lasting change that no later window excludes, and the claim shows it.)"""
    sc, runs, nof = path_runs
    t_ev, (c0, _) = sc.metrics.event_time, sc.metrics.chattering_window
    rec = force_deviation(runs["atosmc"].result, nof["atosmc"].result, t_ev, sc.metrics.recovery_fraction)[1]
    assert math.isfinite(rec) and t_ev + rec <= c0
    c = pc.claim_chattering({"path_following": (sc, runs)}, {}, nof={"path_following": nof})
    ctrl = c.evidence.scenarios["path_following"].controllers
    assert ctrl["atosmc"].in_window is False and ctrl["apid_sosmc"].in_window is False, ctrl
    for n, x in ctrl.items():
        tv, tv_nf = runs[n].metrics["TV"], nof[n].metrics["TV"]
        assert x.pulse_tv_share == pytest.approx(abs(tv - tv_nf) / tv) and x.TV_without_pulse == tv_nf
    # claims.json holds the same record as plain data
    assert c.numbers["scenarios"]["path_following"]["controllers"]["atosmc"]["in_window"] is False
    # the same rule flags a window that starts at the pulse
    at_pulse = load(find_scenario_dir() / "path_following.toml", overrides={"metrics.chattering_window": [5.0, 10.0]})
    twin = {"path_following": run_scenario(without_force(at_pulse))}
    c = pc.claim_chattering({"path_following": (at_pulse, run_scenario(at_pulse))}, {}, nof=twin)
    assert c.evidence.scenarios["path_following"].controllers["atosmc"].in_window is True


def test_third_order_claim_rests_on_the_long_run() -> None:
    """Over a long run only s'' slides: s' settles at a non-zero value, s grows, and the error settles where
    s'' = 0 puts it, beta1 s' / k_i_hat. Slopes that would pass Levant's orders do not save the claim then."""
    sc = without_force(load(find_scenario_dir() / "setpoint.toml"))
    d = sliding_run(sc, T=30.0)  # at the report's Ts = 1e-4 s; the report runs 100 s
    assert d.finished and d.T == 30.0 and d.Ts == 1e-4
    assert d.s_end > d.s_early > 0.0 and d.s_slope > 0.0
    assert d.s_dot_min > 0.0 and d.s_ddot_max < 0.2 * d.s_dot_mean
    assert d.e_mean == pytest.approx(d.e_implied, rel=0.05)
    good = {"discretization": "explicit", "rows": [], "slopes": {"s": 3.0, "s_dot": 2.0, "s_ddot": 1.0}}
    assert pc.claim_third_order({"setpoint": [good]}).verdict == "supported"
    c = pc.claim_third_order({"setpoint": [good]}, {"setpoint": d})
    assert c.verdict == "not supported" and c.evidence.s_grows == {"setpoint": True}
    from hosmc.paper.report import claim_summary

    text = claim_summary(c, {"setpoint": sc})
    assert text.startswith("first-order sliding on s''; s and s' do not converge")
    assert f"{d.s_dot_mean:.2g}" in text
    from hosmc.paper.report import claim_evidence

    assert "only s'' stays near 0" in claim_evidence(c, {"setpoint": sc})
    # a long run whose s does not grow: the orders decide, and the evidence does not claim a drift
    import dataclasses

    calm = dataclasses.replace(d, s_end=0.5 * d.s_early)
    c = pc.claim_third_order({"setpoint": [good]}, {"setpoint": calm})
    assert c.verdict == "supported" and "s does not grow" in claim_evidence(c, {"setpoint": sc})


def test_stability_claim_counts_v_with_the_implicit_law() -> None:
    """V increases with the implicit sign term on the real setpoint case; a run whose V never increases is
    "partly" alone and "not supported" once the implicit law's increases are counted."""
    sc = load(find_scenario_dir() / "setpoint.toml", horizon=2.0)
    imp = implicit_run(sc)
    assert imp.ok and str(imp.status.value) == "ok"
    t = np.linspace(0.0, 1.0, 101)
    flat = _res(t, **{"ctrl.V": np.exp(-t), "ctrl.s_ddot": np.zeros_like(t), "ctrl.P_hat": np.ones_like(t)})
    runs = {"apid_tosmc": Run("setpoint", "apid_tosmc", "ok", None, {}, flat)}
    assert pc.claim_stability({"setpoint": (sc, runs)}, {}).verdict == "partly"
    c = pc.claim_stability({"setpoint": (sc, runs)}, {}, implicit={"setpoint": imp})
    share = c.evidence.scenarios["setpoint"].implicit.share_increase
    assert share > 0.0 and c.verdict == "not supported"
    dV = np.diff(imp["ctrl.V"])
    assert share == pytest.approx(np.mean(dV > pc.RULES["v_increase_rel_tol"] * np.max(np.abs(imp["ctrl.V"]))))


def test_claims_carry_typed_evidence_and_json_the_same_as_plain_data() -> None:
    """A claim's evidence is a record of hosmc.paper.evidence (a misspelt field is an error, not a KeyError in
    a report); claims.json stores it as plain data, verdicts as their as_dict."""
    import json

    from hosmc.paper import evidence as ev
    from hosmc.stats import compare_single

    v = compare_single(1.0, 2.0, 0.0, 0.0)
    run = ev.RobustnessRun("ok", None, 0.1, 0.2, 1.5, 0.05, 0.4, verdict_proposed=v)
    with pytest.raises(AttributeError):
        run.recovery_tme  # noqa: B018 - a misspelt field
    scn = ev.RobustnessScenario("supported", True, True, 2.5, 0.1, ev.Pulse(1000.0, 1e-3), {"smc": run})
    claim = pc.Claim("robustness", "t", "p", "supported", "r", {}, ev.RobustnessEvidence({"setpoint": scn}, {}))
    d = claim.as_dict()["numbers"]
    assert d["scenarios"]["setpoint"]["controllers"]["smc"]["verdict_proposed"] == v.as_dict()
    assert d["scenarios"]["setpoint"]["pulse"] == {"magnitude": 1000.0, "duration": 1e-3}
    json.dumps(claim.as_dict(), allow_nan=True)
    from hosmc.paper.report import claim_summary

    sc = load(find_scenario_dir() / "setpoint.toml", horizon=1.0)
    assert "better than SMC" in claim_summary(claim, {"setpoint": sc})
