"""One-sided and asymmetric actuator limits ``[u_min, u_max]`` through the whole chain, and what
``saturated_share`` counts: the limiter's doing (either bound, the rate limit), never a lag's or a fault's."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

import hosmc
from hosmc.batch import run_batch
from hosmc.metrics import MetricSpec, evaluate, saturated_share
from hosmc.scenario import ScenarioError
from hosmc.validation import ParameterError

TS = 1e-3
RHO = hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),))  # the setpoint experiment's rho(t)
#: Both bounds bind on the setpoint run below (it commands about -55 N to +53 N).
ASYM = hosmc.Actuator(u_min=-20.0, u_max=30.0)


@dataclass(frozen=True)
class MassParams:
    m: float = 1.0


def free_mass() -> hosmc.Plant:
    """``x'' = u / m``: nothing but the applied force moves it."""
    return hosmc.Plant("free_mass", lambda t, x, xd, p: 0.0, lambda t, x, xd, p: 1.0 / p.m, MassParams())


def setpoint(controller="apid_tosmc", T: float = 1.0, **kw) -> hosmc.SimResult:
    return hosmc.simulate(hosmc.inverted_pendulum(), controller, x0=(math.pi / 8, 0.0), T=T, Ts=TS, rho=RHO, **kw)


def assert_same_run(a: hosmc.SimResult, b: hosmc.SimResult) -> None:
    assert a.status == b.status
    for k in a.signals:
        assert np.array_equal(a[k], b[k], equal_nan=True), k


# -- the default is the symmetric limit, bit for bit ------------------------------------------------


def test_u_min_not_given_is_minus_u_max_bit_for_bit():
    """Without ``u_min`` the lower limit is ``-u_max``: the run equals the one with ``u_min = -u_max`` given,
    with a rate limit and a lag in the chain too; the packed slots of the other fields keep their places."""
    kw = {"u_max": 8.0, "rate_max": 2000.0, "lag": 0.002}
    sym, given = hosmc.Actuator(**kw), hosmc.Actuator(**kw, u_min=-8.0)
    assert sym.u_min is None and sym.lower == -8.0 and given.lower == -8.0
    assert np.array_equal(sym.pack(), given.pack(), equal_nan=True)
    assert np.array_equal(sym.pack()[:9], [8.0, 2000.0, 0.0, math.inf, 0.0, math.inf, math.inf, math.nan, 0.002],
                          equal_nan=True)  # fmt: skip
    assert_same_run(setpoint(actuator=sym), setpoint(actuator=given))


# -- the chain with both bounds ---------------------------------------------------------------------


def test_asymmetric_limits_clip_to_the_range_and_saturation_counts_either_bound():
    r = setpoint(actuator=ASYM)
    assert r.ok
    u = r["u"]
    assert np.any(u < -20.0) and np.any(u > 30.0)  # both bounds bind
    assert np.array_equal(r["u_applied"], np.clip(u, -20.0, 30.0))
    assert np.array_equal(r["u_limited"], r["u_applied"])  # no lag, no fault: what the limiter let through
    m = evaluate(r, MetricSpec())
    assert m["saturated_share"] == np.count_nonzero((u < -20.0) | (u > 30.0)) / len(u)
    assert m["u_applied_max"] == 30.0 or m["u_applied_max"] == 20.0


def test_one_sided_actuator_never_pushes_the_other_way():
    """``[0, 5]`` (a thrust): a command of -10 N applies nothing, 10 N applies 5 N; saturated all the time."""
    act = hosmc.Actuator(u_min=0.0, u_max=5.0)
    for u0, applied in ((-10.0, 0.0), (10.0, 5.0), (3.0, 3.0)):
        r = hosmc.simulate(free_mass(), hosmc.OpenLoop(u0=u0), x0=(0.0, 0.0), T=0.1, Ts=TS, actuator=act)
        assert np.all(r["u_applied"] == applied) and np.all(r["u_limited"] == applied)
        assert evaluate(r, MetricSpec())["saturated_share"] == (0.0 if u0 == 3.0 else 1.0)
    # a brake [-10, 0]: u_max = 0 is admissible once the lower limit is given
    brake = hosmc.Actuator(u_min=-10.0, u_max=0.0)
    r = hosmc.simulate(free_mass(), hosmc.OpenLoop(u0=4.0), x0=(0.0, 1.0), T=0.1, Ts=TS, actuator=brake)
    assert np.all(r["u_applied"] == 0.0) and r["x_dot"][-1] == 1.0


def test_rate_limit_ramps_from_rest_into_a_range_that_excludes_zero():
    """``[2, 5]`` at 1000 N/s (1 N a sample): the limiter starts from rest at 0 and ramps into the range."""
    act = hosmc.Actuator(u_min=2.0, u_max=5.0, rate_max=1000.0)
    r = hosmc.simulate(free_mass(), hosmc.OpenLoop(u0=10.0), x0=(0.0, 0.0), T=0.02, Ts=TS, actuator=act)
    assert np.array_equal(r["u_limited"], np.minimum(np.arange(1, len(r.t) + 1) * 1.0, 5.0))
    r = hosmc.simulate(free_mass(), hosmc.OpenLoop(u0=-10.0), x0=(0.0, 0.0), T=0.02, Ts=TS, actuator=act)
    assert np.array_equal(r["u_limited"], np.minimum(np.arange(1, len(r.t) + 1) * 1.0, 2.0))  # up to u_min


def test_anti_windup_sees_the_lower_limit():
    """``u_prev`` is the limiter's output, so a guarded law reacts to a lower limit alone: guarded and
    unguarded runs differ under ``u_min = -10`` (no upper limit) and are equal where neither limit binds."""
    free = hosmc.Actuator(u_min=-1e6, u_max=1e6)
    low = hosmc.Actuator(u_min=-10.0)
    assert low.u_max == math.inf
    guarded, plain = hosmc.APIDTOSMC(anti_windup="conditional"), hosmc.APIDTOSMC(anti_windup="none")
    assert_same_run(setpoint(guarded, actuator=free), setpoint(plain, actuator=free))
    g, p = setpoint(guarded, actuator=low), setpoint(plain, actuator=low)
    assert g.ok and p.ok and np.all(g["u_applied"] >= -10.0)
    assert not np.array_equal(g["ctrl.z_I"], p["ctrl.z_I"])


# -- validation ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"u_min": 5.0, "u_max": 5.0}, r"'u_min' must be < u_max = 5.0, got 5.0"),
        ({"u_min": 0.0, "u_max": -1.0}, r"'u_min' must be < u_max = -1.0"),
        ({"u_min": math.nan}, r"'u_min' must be a number \(not NaN\)"),
        ({"u_min": -math.inf}, r"'u_min' must be finite"),
        ({"u_min": "0"}, r"'u_min' must be a real number"),
        ({"u_max": 0.0}, r"'u_max' must be > 0"),  # symmetric: the one limit needs room on both sides
        ({"u_min": 0.0, "u_max": math.nan}, r"'u_max' must be a number"),
    ],
)
def test_bad_limits_are_refused_naming_the_parameter(kw, match):
    with pytest.raises(ParameterError, match=match):
        hosmc.Actuator(**kw)


def test_scenario_and_set_take_u_min():
    """``--set actuator.u_min=0`` (a scenario override) gives a one-sided actuator; a bad one is a one-line
    error naming the file and the key."""
    from hosmc import scenario_io

    path = scenario_io.find_scenario_dir() / "setpoint.toml"
    sc = scenario_io.load(path, overrides={"actuator.u_min": 0, "actuator.u_max": 50.0})
    assert sc.actuator.u_min == 0.0 and sc.actuator.lower == 0.0
    assert sc.setup(next(iter(sc.controllers))).actuator.pack()[9] == 0.0
    with pytest.raises(ScenarioError, match=r"key 'actuator.u_min': must be < u_max = 10.0 \(got 20.0\)"):
        scenario_io.load(path, overrides={"actuator.u_min": 20.0, "actuator.u_max": 10.0})


# -- batches and period-by-period stepping carry u_min ----------------------------------------------


def test_batch_with_asymmetric_limits_equals_single_runs():
    setups = [
        hosmc.simulator.prepare(hosmc.inverted_pendulum(), "apid_tosmc", x0=(math.pi / 8, 0.0), T=1.0, Ts=TS, rho=RHO,
                                actuator=a)  # fmt: skip
        for a in (ASYM, hosmc.Actuator(u_max=30.0), hosmc.Actuator(u_min=0.0, u_max=60.0))
    ]
    spec = MetricSpec(chattering_window=(0.5, 1.0))
    b = run_batch(setups, metrics=spec, workers=1, keep_traces=True)
    for i, s in enumerate(setups):
        r = hosmc.simulator.run_setup(s)
        assert_same_run(b.traces[i], r)
        m = evaluate(r, spec)
        for k, v in m.items():
            assert np.array_equal(b.metrics[k][i], v, equal_nan=True), k
    assert b.metrics["saturated_share"][0] != b.metrics["saturated_share"][1]


def test_sample_stepper_carries_the_asymmetric_limiter():
    """The adapters' and the HIL plant's period-by-period stepper: the run of simulate, and ``u_prev`` the
    limiter's output at each sample."""
    from hosmc.adapters._stepper import SampleStepper

    act = hosmc.Actuator(u_min=-20.0, u_max=30.0, rate_max=5e3)
    ref = setpoint(actuator=act, T=0.3)
    st = SampleStepper(hosmc.inverted_pendulum(), TS, 1, RHO, None, act)
    x, xd = ref["x"][0], ref["x_dot"][0]
    for k in range(len(ref.t) - 1):
        _, x, xd, ua, _ = st.advance(ref.t[k], x, xd, float(ref["u"][k]))
        assert ua == ref["u_applied"][k] and st.u_prev == ref["u_limited"][k]
        assert x == ref["x"][k + 1] and xd == ref["x_dot"][k + 1]


# -- saturated_share is the limiter's doing ------------------------------------------------------------


@pytest.mark.parametrize("lag", [1e-12, 0.005])
def test_a_lag_is_not_saturation(lag):
    """A lag changes ``u_applied`` at every sample but limits nothing: 0 % saturated; with a clip as well, the
    share is that of the samples the clip changed."""
    r = setpoint(actuator=hosmc.Actuator(lag=lag))
    assert r.ok and np.count_nonzero(r["u_applied"] != r["u"]) > 0.9 * len(r.t)
    assert evaluate(r, MetricSpec())["saturated_share"] == 0.0
    lagged = setpoint(actuator=hosmc.Actuator(u_max=40.0, lag=lag))
    share = evaluate(lagged, MetricSpec())["saturated_share"]
    assert share == np.count_nonzero(np.abs(lagged["u"]) > 40.0) / len(lagged.t) > 0.0


def test_a_fault_is_not_saturation():
    """Loss of effectiveness and a bias change what reaches the plant, not what the limiter let through."""
    r = setpoint(actuator=hosmc.Actuator(loe=0.3, loe_onset=0.2, bias=1.0, bias_onset=0.5))
    assert r.ok and np.any(r["u_applied"] != r["u"])
    assert np.array_equal(r["u_limited"], r["u"])
    assert evaluate(r, MetricSpec())["saturated_share"] == 0.0
    t, u = r.t, r["u"]
    assert saturated_share(t, u, np.clip(u, -20.0, 30.0)) == np.mean((u < -20.0) | (u > 30.0))


def test_hil_plant_applies_the_asymmetric_limiter_and_sends_it_back_as_u_prev():
    """Over UDP, the plant side carries ``u_min`` as ``simulate`` does: the run is simulate()'s bit for bit,
    the limiter's output is recorded, and it is what the controller receives as ``u_prev``."""
    from test_hil import SETPOINT, Recording, assert_equal_to_simulate, run_loop

    from hosmc.scenario_io import load

    sc = load(SETPOINT, horizon=0.3, overrides={"actuator.u_min": -20.0, "actuator.u_max": 30.0})
    ctl = Recording(sc)
    run, _ = run_loop(sc, controller=ctl)
    assert_equal_to_simulate(run, sc)
    res, ref = run.result, sc.run("apid_tosmc")
    assert np.array_equal(res["u_limited"], ref["u_limited"])
    assert np.any(res["u"] < -20.0) and np.all(res["u_applied"] >= -20.0)  # the lower bound binds
    assert ctl.u_prev == [0.0, *res["u_limited"][:-1].tolist()]


def test_cli_set_takes_u_min_and_refuses_a_bad_one_in_one_line(capsys):
    """``hosmc check --set actuator.u_min=0`` (refused as an unknown key before); ``u_min >= u_max`` is one
    line naming the file and the key, exit code 2."""
    from hosmc import cli, scenario_io

    path = str(scenario_io.find_scenario_dir() / "setpoint.toml")
    assert cli.main(["check", path, "--set", "actuator.u_min=0"]) == 0
    assert cli.main(["check", path, "--set", "actuator.u_min=0", "--set", "actuator.u_max=50"]) == 0
    capsys.readouterr()
    assert cli.main(["check", path, "--set", "actuator.u_min=60", "--set", "actuator.u_max=50"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("hosmc: error: ")
    assert line.endswith("setpoint.toml: key 'actuator.u_min': must be < u_max = 50.0 (got 60.0)")


def test_a_sweep_over_u_min_is_validated_sample_by_sample(tmp_path):
    """A study varies the lower limit like any actuator key; a level at or above ``u_max`` is refused before
    anything runs, naming the vary entry, the sample and why."""
    import textwrap

    from hosmc import scenario_io
    from hosmc.study import load_study

    head = f"""
    [study]
    name = "floor"
    base = "{scenario_io.find_scenario_dir() / 'setpoint.toml'}"
    mode = "grid"
    [set.actuator]
    u_max = 40.0
    [[vary]]
    key = "actuator.u_min"
    """
    good = tmp_path / "good.toml"
    good.write_text(textwrap.dedent(head + "values = [-40.0, -10.0, 0.0]\n"))
    st = load_study(good)
    assert [st.scenario(j).actuator.lower for j in range(st.n_samples)] == [-40.0, -10.0, 0.0]
    bad = tmp_path / "bad.toml"
    bad.write_text(textwrap.dedent(head + "values = [0.0, 40.0]\n"))
    with pytest.raises(ScenarioError, match=r"key 'vary.0': 'actuator.u_min' = 40.0 \(sample 1\) is rejected by the "
                       r"scenario: must be < u_max = 40.0"):  # fmt: skip
        load_study(bad)
