"""Saturation-aware control: the limiter's output reaches the controller as ``u_prev``, and the anti-windup
guards of the adaptive controllers act only while the actuator limits."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pytest

import hosmc
from hosmc.metrics import MetricSpec, evaluate, saturation_warning
from hosmc.scenario import load_scenario
from hosmc.validation import ParameterError

GUARDED = [hosmc.APIDTOSMC, hosmc.APIDSOSMC, hosmc.ATOSMC]


@dataclass(frozen=True)
class MotorParams:
    """A DC motor position loop, theta'' = -(b/J) theta' + (K_t/J) i - (tau_c/J) tanh(theta'/w)."""

    J: float = 0.01  # kg m^2
    b: float = 0.1  # N m s/rad
    K_t: float = 0.05  # N m/A
    tau_c: float = 0.02  # N m, Coulomb friction (smoothed over w = 0.01 rad/s)


def _F(t, x, x_dot, p):
    return -(p.b / p.J) * x_dot - (p.tau_c / p.J) * math.tanh(x_dot / 0.01)


def _G(t, x, x_dot, p):
    return p.K_t / p.J


MOTOR = hosmc.Plant("test_motor", _F, _G, MotorParams())
STEP = dict(x0=(0.0, 0.0), T=10.0, Ts=1e-3, reference=hosmc.constant(1.0))  # a 1 rad step at t = 0
LIMIT = hosmc.Actuator(u_max=2.0)  # a 2 A current limit


def _run(ctrl, actuator=LIMIT, **kw):
    return hosmc.simulate(MOTOR, ctrl, actuator=actuator, **(STEP | kw))


@pytest.mark.parametrize("cls", GUARDED)
def test_the_guards_change_nothing_when_the_actuator_never_limits(cls):
    """The paper's setpoint case (with its 1000 N pulse): every guard gives the unguarded run to the bit."""
    sc = load_scenario(hosmc.resources.scenario_dir() / "setpoint.toml")
    kw = dict(x0=sc.x0, T=sc.T, Ts=sc.Ts, n_sub=sc.n_sub, reference=sc.reference, rho=sc.rho, d_u=sc.d_u)
    ref = hosmc.simulate(sc.plant, cls(anti_windup="none"), **kw)
    for mode in ("conditional", "freeze_adaptation"):
        r = hosmc.simulate(sc.plant, cls(anti_windup=mode), **kw)
        for name in ref.signals:
            assert np.array_equal(r[name], ref[name], equal_nan=True), (mode, name)


def test_conditional_integration_keeps_z_I_bounded_where_the_paper_law_winds_up():
    """Motor, 2 A limit, the paper's APID-TOSMC gains, a 1 rad step: the unguarded z_I winds up and the
    position overshoots; the guarded one stays near zero and the overshoot is gone."""
    free = _run(hosmc.APIDTOSMC(anti_windup="none"))
    cond = _run(hosmc.APIDTOSMC(anti_windup="conditional"))
    assert free.ok and cond.ok
    z_free, z_cond = np.abs(free["ctrl.z_I"]).max(), np.abs(cond["ctrl.z_I"]).max()
    over_free, over_cond = free["x"].max() - 1.0, cond["x"].max() - 1.0
    print(f"max|z_I|: unguarded {z_free:.3g}, conditional {z_cond:.3g} rad s; "
          f"overshoot: {over_free:.3g} vs {over_cond:.3g} rad")  # fmt: skip
    assert z_free > 10.0 * z_cond
    assert over_free > 0.5 and over_cond < 0.1


def test_a_limited_step_of_z_I_is_never_taken_away_from_zero():
    """Whenever the previous command was clipped, z_I either holds or moves toward zero."""
    r = _run(hosmc.APIDTOSMC(anti_windup="conditional"), T=2.0)
    z, u, ua = r["ctrl.z_I"], r["u"], r["u_applied"]
    limited = u[:-2] != ua[:-2]  # sample k-1 limited: the step from z_I(t_k) to z_I(t_k+1) is guarded
    dz = z[2:] - z[1:-1]
    guarded = dz[limited]
    assert limited.sum() > 100  # the case really saturates
    assert np.all((guarded == 0.0) | (guarded * z[1:-1][limited] < 0.0))
    free = dz[~limited]
    assert np.count_nonzero(free) > 0 or (~limited).sum() == 0


@pytest.mark.parametrize("cls", [hosmc.APIDTOSMC, hosmc.APIDSOSMC])
def test_freeze_adaptation_holds_the_gains_while_limited(cls):
    r = _run(cls(anti_windup="freeze_adaptation"), T=1.0)
    u, ua = r["u"], r["u_applied"]
    limited = u[:-2] != ua[:-2]
    assert limited.any()
    for g in ("k_p_hat", "k_i_hat", "k_d_hat"):
        k = r[f"ctrl.{g}"]
        assert np.array_equal(k[2:][limited], k[1:-1][limited]), g
    conditional = _run(cls(anti_windup="conditional"), T=1.0)
    assert not np.array_equal(conditional["ctrl.k_p_hat"], r["ctrl.k_p_hat"])  # there it adapts on


def test_atosmc_guards_v_and_alpha():
    r = _run(hosmc.ATOSMC(anti_windup="freeze_adaptation"), T=1.0)
    u, ua = r["u"], r["u_applied"]
    limited = u[:-2] != ua[:-2]
    assert limited.any()
    a, v = r["ctrl.alpha"], r["ctrl.v"]
    assert np.array_equal(a[2:][limited], a[1:-1][limited])
    dv = v[2:][limited] - v[1:-1][limited]
    assert np.all((dv == 0.0) | (dv * v[1:-1][limited] < 0.0))


def test_u_prev_is_the_limiter_output_not_the_faults():
    """A bias after the limiter changes u_applied, not u_prev: the guarded law stays the unguarded one."""
    act = hosmc.Actuator(bias=0.3, bias_onset=0.0, loe=0.2, loe_onset=0.5)
    free = _run(hosmc.APIDTOSMC(anti_windup="none"), actuator=act, T=1.0)
    cond = _run(hosmc.APIDTOSMC(anti_windup="conditional"), actuator=act, T=1.0)
    assert np.any(free["u"] != free["u_applied"])
    assert np.array_equal(free["u"], cond["u"]) and np.array_equal(free["ctrl.z_I"], cond["ctrl.z_I"])


def test_rate_limit_also_counts_as_limited():
    act = hosmc.Actuator(rate_max=20.0)  # A/s: the step's command cannot be followed
    free = _run(hosmc.APIDTOSMC(anti_windup="none"), actuator=act, T=1.0)
    cond = _run(hosmc.APIDTOSMC(anti_windup="conditional"), actuator=act, T=1.0)
    assert not np.array_equal(free["ctrl.z_I"], cond["ctrl.z_I"])


@pytest.mark.parametrize("mode", ["conditional", "none"])
def test_realtime_controller_takes_u_prev_and_reproduces_the_saturated_loop(mode):
    """Fed the simulator's measurements and the limiter's previous output, the real-time step gives the
    simulated control to the bit; without u_prev it assumes its own last command was applied."""
    ctrl = hosmc.APIDTOSMC(anti_windup=mode)
    r = _run(ctrl, T=0.5)
    rt = hosmc.RealtimeController(MOTOR, ctrl, 1e-3)
    u_prev = 0.0
    us = []
    for k in range(len(r.t)):
        us.append(rt.step(r.t[k], r["x"][k], r["x_dot"][k], r["x_d"][k], r["x_d_dot"][k], r["x_d_ddot"][k],
                          u_prev=u_prev))  # fmt: skip
        u_prev = r["u_applied"][k]  # clip only: the limiter's output is the applied control
    assert np.array_equal(np.array(us), r["u"])
    # unlimited: the default u_prev (the last command) is what the simulator passes
    free = hosmc.simulate(MOTOR, ctrl, **(STEP | {"T": 0.5}))
    rt.reset()
    us = [rt.step(free.t[k], free["x"][k], free["x_dot"][k], 1.0) for k in range(len(free.t))]
    assert np.array_equal(np.array(us), free["u"])


def test_saturated_runs_are_flagged():
    spec = MetricSpec()
    sat = evaluate(_run(hosmc.APIDTOSMC(), T=1.0), spec)
    free = evaluate(hosmc.simulate(MOTOR, hosmc.APIDTOSMC(), **(STEP | {"T": 1.0})), spec)
    assert sat["saturated_share"] > 0.9 and free["saturated_share"] == 0.0
    assert "saturated" in saturation_warning(sat, spec) and saturation_warning(free, spec) is None
    assert saturation_warning(sat, dataclasses.replace(spec, saturation_warn=1.0)) is None
    with pytest.raises(ParameterError, match="saturation_warn"):
        MetricSpec(saturation_warn=1.5)


@pytest.mark.parametrize("cls", GUARDED)
def test_anti_windup_is_validated(cls):
    with pytest.raises(ParameterError, match="anti_windup"):
        cls(anti_windup="back_calculation")
    assert cls().anti_windup == "conditional"
    assert "u_cmd" in cls.STATE_NAMES and cls().initial_state()[cls.STATE_NAMES.index("u_cmd")] == 0.0
