"""Determinism, and how failed runs are reported: left_valid_region and diverged, with their times and states."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hosmc

MC, M, L, GRAV = 1.0, 0.1, 0.5, 9.8
LOE_TOTAL = hosmc.Actuator(loe=1.0, loe_onset=0.0)  # 100 % loss of effectiveness: the applied force is 0


def pendulum_F(th: float, thd: float) -> float:
    c, s = math.cos(th), math.sin(th)
    return (GRAV * s - M * L * thd * thd * c * s / (MC + M)) / (L * (4.0 / 3.0 - M * c * c / (MC + M)))


def test_same_inputs_give_bit_identical_results():
    """Two runs with the same inputs (sensor noise with a seed, pulse, rho, model error) agree bit for bit."""
    plant = hosmc.inverted_pendulum().with_true(m=0.12)
    kw = dict(
        x0=(math.pi / 8, 0.0), T=1.0, Ts=1e-3, n_sub=2, reference=hosmc.sine(0.1, 1.0),
        rho=hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),)), d_u=hosmc.pulse(1000.0, 0.5),
        sensor=hosmc.Sensor(sigma_x=1e-3, sigma_x_dot=1e-2, delay=1), seed=5,
    )  # fmt: skip
    for name in ("apid_tosmc", "super_twisting"):
        a = hosmc.simulate(plant, name, **kw)
        b = hosmc.simulate(plant, name, **kw)
        assert a.status == b.status == "ok"
        assert np.array_equal(a.t, b.t)
        for k in a.signals:
            assert np.array_equal(a[k], b[k], equal_nan=True), k
        assert a.controller_state == b.controller_state
        # the seed really drives the noise: another seed changes the measurements
        c = hosmc.simulate(plant, name, **(kw | {"seed": 6}))
        assert not np.array_equal(a["x_meas"], c["x_meas"])


@pytest.mark.parametrize("n_sub", [1, 4])
def test_falling_pendulum_reports_left_valid_region(n_sub):
    """With the actuator dead the pendulum falls from 0.3 rad: status, t_fail and state_fail against solve_ivp."""
    Ts = 1e-3
    r = hosmc.simulate(hosmc.inverted_pendulum(), "smc", x0=(0.3, 0.0), T=3.0, Ts=Ts, n_sub=n_sub, actuator=LOE_TOTAL)
    assert r.status == "left_valid_region"
    assert r.ok is False
    assert np.all(r["u_applied"] == 0.0)
    assert np.all(np.abs(r["x"]) < math.pi / 2)  # every recorded sample is still valid
    assert abs(r.state_fail[0]) >= math.pi / 2
    h = Ts / n_sub
    assert r.t[-1] < r.t_fail <= r.t[-1] + Ts + 1e-12
    # the first sub-step end after the true crossing time of the unforced pendulum theta'' = F(theta, theta')
    ev = lambda t, y: abs(y[0]) - math.pi / 2  # noqa: E731
    ev.terminal = True
    sol = solve_ivp(lambda t, y: [y[1], pendulum_F(y[0], y[1])], (0, 3), [0.3, 0.0], events=ev, rtol=1e-11, atol=1e-12)
    t_star = float(sol.t_events[0][0])
    assert t_star - 1e-9 <= r.t_fail < t_star + h + 1e-9, (r.t_fail, t_star)
    assert r.t_fail == pytest.approx(round(r.t_fail / h) * h, abs=1e-12)  # on the sub-step grid


def test_non_finite_control_is_reported_as_diverged_at_that_sample():
    """APID-TOSMC with a dead actuator: the adaptive gains escape (k_p' = gamma_p e s''^2 grows like k_p^2), u
    overflows, and the run stops as 'diverged' at the sample whose u is not finite."""
    r = hosmc.simulate(hosmc.inverted_pendulum(), "apid_tosmc", x0=(0.3, 0.0), T=3.0, Ts=1e-3, actuator=LOE_TOTAL)
    assert r.status == "diverged"
    assert not r.ok
    assert not math.isfinite(r["u"][-1])
    assert np.all(np.isfinite(r["u"][:-1]))
    assert r.t_fail == pytest.approx(r.t[-1], abs=1e-12)
    assert abs(r.state_fail[0]) < math.pi / 2  # the plant itself was still valid
    assert r["ctrl.k_p_hat"][-2] > 1e100  # the mechanism: gain escape


def test_literal_singular_law_fails_on_path_following():
    """reconstruction §2.1.5: the literal 1/(s'' - eps) diverges on path following. In hosmc (eps = 0.01,
    Ts = 1 ms) the run does not reach NaN; the pendulum falls (left_valid_region) after the pulse at 5 s, while
    the smooth reading holds it with a small error. Test what is true of this implementation."""
    kw = dict(
        x0=(math.pi / 6, 0.0), T=10.0, Ts=1e-3, reference=hosmc.sine(0.1, 1.0), rho=hosmc.sine(0.2, 0.25),
        d_u=hosmc.pulse(1000.0, 5.0, 1e-3),
    )  # fmt: skip
    plant = hosmc.inverted_pendulum()
    lit = hosmc.simulate(plant, hosmc.APIDTOSMC(singular="paper"), **kw)
    smooth = hosmc.simulate(plant, hosmc.APIDTOSMC(singular="smooth"), **kw)
    assert lit.status == "left_valid_region"
    assert 5.0 < lit.t_fail < 10.0
    assert smooth.ok
    assert np.max(np.abs(smooth["e"][smooth.t >= 8.0])) < 0.05
    assert np.max(np.abs(lit["u"])) > 10 * np.max(np.abs(smooth["u"]))
