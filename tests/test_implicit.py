"""The implicit sign and super-twisting steps solve their set-valued one-step equations (random draws)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hosmc.controllers.implicit import implicit_sgn, implicit_super_twisting


def in_Sgn(xi: float, s: float) -> bool:
    """``xi`` belongs to the set-valued sign of ``s``."""
    if s > 0.0:
        return xi == 1.0
    if s < 0.0:
        return xi == -1.0
    return -1.0 <= xi <= 1.0


@pytest.mark.parametrize("seed", range(3))
def test_implicit_sgn_is_the_consistent_selection(seed):
    rng = np.random.default_rng(seed)
    hits_band = 0
    for _ in range(2000):
        tau_K = 10.0 ** rng.uniform(-5, 0)
        a = rng.choice([-1.0, 1.0]) * tau_K * 10.0 ** rng.uniform(-2, 1)
        xi = implicit_sgn(a, tau_K)
        s_next = a - tau_K * xi
        if abs(a) <= tau_K:
            hits_band += 1
            assert abs(s_next) <= 1e-15 * max(1.0, abs(a)), (a, tau_K, xi)  # lands on sigma = 0
        else:
            assert in_Sgn(xi, s_next), (a, tau_K, xi, s_next)
            assert abs(s_next) == pytest.approx(abs(a) - tau_K)  # the explicit law outside the band
    assert 0 < hits_band < 2000  # both branches were exercised


def test_implicit_sgn_without_switching_authority_is_the_sign():
    assert implicit_sgn(0.3, 0.0) == 1.0 and implicit_sgn(-0.3, 0.0) == -1.0 and implicit_sgn(0.0, 0.0) == 0.0


@pytest.mark.parametrize("seed", range(3))
def test_implicit_super_twisting_solves_its_step(seed):
    rng = np.random.default_rng(seed)
    n_zero = 0
    for _ in range(2000):
        tau = 10.0 ** rng.uniform(-5, -1)
        alpha, beta = 10.0 ** rng.uniform(-1, 2), 10.0 ** rng.uniform(-1, 2)
        s = rng.normal() * 10.0 ** rng.uniform(-8, 0)
        v = rng.normal() * 10.0 ** rng.uniform(-4, 1)
        s1, v1, xi = implicit_super_twisting(s, v, tau, alpha, beta)
        # the implicit Euler equations, Brogliato-Polyakov-Efimov (2020)
        scale = abs(s) + tau * abs(v) + tau * tau * beta + 1e-300
        assert s1 == pytest.approx(s + tau * (-alpha * math.sqrt(abs(s1)) * xi + v1), abs=1e-12 * scale)
        assert v1 == pytest.approx(v - tau * beta * xi, abs=1e-12 * (abs(v) + tau * beta))
        assert in_Sgn(xi, s1)
        n_zero += s1 == 0.0
    assert 0 < n_zero < 2000


# -- in the closed loop ---------------------------------------------------------------------------------------------


def _double_integrator():
    import hosmc
    from hosmc.pendulum import PendulumParams  # any dataclass of reals would do: F, G ignore it

    return hosmc.Plant("double_integrator", lambda t, x, xd, p: 0.0, lambda t, x, xd, p: 1.0, PendulumParams())


def test_implicit_smc_reaches_the_surface_exactly_and_stays_without_switching():
    """On its nominal model with ``s' `` constant over a sample (``lam = 0`` on ``x'' = u``) the prediction is
    exact: ``s = x'`` reaches 0 in finitely many samples and the control then stays at 0. The explicit law
    switches at every sample instead, with ``|s|`` of order ``Ts K``."""
    import hosmc

    plant = _double_integrator()
    Ts, K = 1e-3, 5.0
    kw = {"x0": (0.0, 0.3), "T": 1.0, "Ts": Ts}
    imp = hosmc.simulate(plant, hosmc.SMC(lam=0.0, K=K, discretization="implicit"), **kw)
    exp = hosmc.simulate(plant, hosmc.SMC(lam=0.0, K=K), **kw)
    n_reach = int(np.ceil(0.3 / (Ts * K)))  # samples the explicit part needs at full authority K
    after = slice(n_reach + 1, None)
    assert np.max(np.abs(imp["x_dot"][after])) < 1e-15
    assert np.max(np.abs(imp["u"][after])) < 1e-12
    assert np.abs(imp["x_dot"][n_reach - 2]) > 0.0  # it was not there earlier
    flips = np.sum(np.diff(np.sign(exp["u"][after])) != 0)
    assert flips > 0.9 * len(exp["u"][after])  # explicit: a switch at (almost) every sample
    assert np.max(np.abs(exp["x_dot"][after])) == pytest.approx(Ts * K, rel=0.5)


def test_implicit_laws_keep_the_explicit_accuracy_with_far_less_chattering():
    """The paper's setpoint experiment (model error-free, rho and the 1000 N pulse): the same IAE within 5 %
    and a total variation of the control over [5, 10] s at least 1000 times smaller, for every sign law."""
    import math

    import hosmc
    from hosmc import metrics as hm

    plant = hosmc.inverted_pendulum()
    rho = hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),))
    kw = {"x0": (math.pi / 8, 0.0), "T": 10.0, "Ts": 1e-3, "rho": rho, "d_u": hosmc.pulse(1000.0, 2.5)}
    for name in ("apid_tosmc", "apid_sosmc", "smc"):
        out = {}
        for disc in ("explicit", "implicit"):
            r = hosmc.simulate(plant, hosmc.make_controller(name, discretization=disc), **kw)
            assert r.ok, r.status_line()
            out[disc] = (hm.iae(r.t, r["e"]), hm.total_variation(r.t, r["u"], (5.0, 10.0)))
        print(name, out)
        assert out["implicit"][0] == pytest.approx(out["explicit"][0], rel=0.05)
        assert out["implicit"][1] < 1e-3 * out["explicit"][1]


# -- implicit_compensated: hosmc's own construction, and its envelope (docs/implicit.md) ---------------------


def _scenario(path: str, horizon: float | None = None, **overrides):
    from hosmc import scenario_io

    ov = {"scenario.controllers": ["super_twisting"], **overrides}
    return scenario_io.load(scenario_io.find_scenario_dir() / path, horizon=horizon, overrides=ov)


def _compensated_run_unchecked(path: str, T: float, *, discretization: str = "implicit_compensated", **loop):
    """The run of the scenario's super-twisting with ``discretization`` over ``[0, T]`` (its events where they
    are) and a sensor or estimator that validation would refuse: the setup is prepared without them and they
    are put in afterwards."""
    import dataclasses

    import hosmc

    sc = _scenario(path, **{"scenario.T": T, "metrics.chattering_window": [0.0, T], "metrics.window": [0.0, T]})
    ctrl = hosmc.SuperTwisting(discretization=discretization)
    setup = dataclasses.replace(sc.setup("super_twisting"), controller=ctrl, **loop)
    return hosmc.simulator.run_setup(setup)


def test_compensated_step_falls_on_a_delayed_or_differentiated_measurement():
    """The envelope the refusal rests on: one sample of sensor delay makes the pendulum fall on the setpoint
    case, and so does the Levant differentiator of the output-feedback variant, where the plain implicit
    step holds it."""
    import hosmc

    delayed = {"sensor": hosmc.Sensor(delay=1)}
    levant = {"estimator": hosmc.realism.Estimator("levant", 2, 5000.0)}
    for loop, T in ((delayed, 2.0), (levant, 0.5)):
        bad = _compensated_run_unchecked("setpoint.toml", T, **loop)
        assert bad.status == "left_valid_region" and bad.t_fail < T, loop
        assert _compensated_run_unchecked("setpoint.toml", T, discretization="implicit", **loop).ok, loop


def test_compensated_step_is_refused_where_it_falls(tmp_path, capsys):
    """Refused at validation, with the file, the key and why, wherever the loop is built: scenario files,
    simulate(), the real-time wrapper and export-c; without delay or differentiator it runs."""
    import hosmc
    from hosmc import cli
    from hosmc.realtime import RealtimeController
    from hosmc.scenario import ScenarioError
    from hosmc.validation import ParameterError

    comp = {"controllers.super_twisting.discretization": "implicit_compensated"}
    with pytest.raises(ScenarioError, match=r"setpoint.toml: key 'controllers.super_twisting.discretization': must "
                       r"not be 'implicit_compensated' with sensor.delay = 1: .*unstable"):  # fmt: skip
        _scenario("setpoint.toml", **comp, **{"sensor.delay": 1})
    for variant in ("variants/setpoint_output_feedback.toml", "variants/path_output_feedback.toml"):
        with pytest.raises(ScenarioError, match=r"with estimator.kind = 'levant'"):
            _scenario(variant, **comp)
    ok = _scenario("setpoint.toml", **comp, **{"estimator.kind": "finite_difference", "sensor.sigma_x": 1e-4})
    assert ok.controllers["super_twisting"].discretization == "implicit_compensated"
    comp_st = hosmc.SuperTwisting(discretization="implicit_compensated")
    with pytest.raises(ParameterError, match=r"'discretization' must not be 'implicit_compensated' with sensor.delay"):
        hosmc.simulate(hosmc.inverted_pendulum(), comp_st, x0=(0.1, 0.0), T=0.01, Ts=1e-3,
                       sensor=hosmc.Sensor(delay=2))  # fmt: skip
    with pytest.raises(ParameterError, match=r"with estimator.kind = 'levant'"):
        RealtimeController(
            hosmc.inverted_pendulum(), comp_st, 1e-3, estimator=hosmc.realism.Estimator("levant", L=5000.0)
        )
    out = tmp_path / "c"
    export = ["export-c", "super_twisting", "--out", str(out), "--plant", "--estimator", "--set",
              "discretization=implicit_compensated", "--set", "estimator.L=5000"]  # fmt: skip
    assert cli.main([*export, "--set", "estimator.kind=levant"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "'discretization' must not be 'implicit_compensated' with estimator.kind = 'levant'" in err
    assert not out.exists()
    assert cli.main([*export, "--set", "estimator.kind=finite_difference"]) == 0
    assert (out / "super_twisting.c").is_file()


def test_compensated_step_answers_a_short_pulse_with_its_opposite():
    """Its estimate of a 1 ms, 1000 N pulse arrives one sample late, when the pulse is over: it then commands
    about -1000 N (the plain implicit step: about -12 N); the pendulum survives it."""
    r = _compensated_run_unchecked("path_following.toml", 5.1)
    plain = _compensated_run_unchecked("path_following.toml", 5.1, discretization="implicit")
    k = int(np.searchsorted(r.t, 5.001 - 1e-9))
    assert r.ok and plain.ok
    assert -1100.0 < r["u"][k] < -900.0
    assert abs(plain["u"][k]) < 50.0


def test_compensated_step_is_labelled_as_hosmcs_own_construction():
    """Wherever the reproduction offers it (the chattering study's rows and the report's history), the
    label says it is not a published discretisation."""
    from hosmc.paper.data import HISTORY
    from hosmc.paper.runs import CHATTERING_CONFIGS

    labels = [option for _, option, over in CHATTERING_CONFIGS if ("discretization", "implicit_compensated") in over]
    assert labels and all("hosmc's construction" in label for label in labels)
    notes = [change for change, _ in HISTORY if "implicit_compensated" in change]
    assert notes and all("hosmc's own construction, not a published discretisation" in n for n in notes)
