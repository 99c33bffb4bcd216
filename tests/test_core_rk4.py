"""RK4 plant integration: 4th-order convergence against closed forms (zero control, so no ZOH error)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hosmc

W = 2.0  # natural frequency [rad/s], w2 = 4
OM = 3.0  # forcing frequency [rad/s]
T = 2.0


def forced_closed_form(t: np.ndarray, amp: float) -> tuple[np.ndarray, np.ndarray]:
    """x'' = -W^2 x + amp sin(OM t), x(0) = 1, x'(0) = 0."""
    k = amp / (W * W - OM * OM)
    C = 1.0
    D = -k * OM / W
    x = C * np.cos(W * t) + D * np.sin(W * t) + k * np.sin(OM * t)
    v = -C * W * np.sin(W * t) + D * W * np.cos(W * t) + k * OM * np.cos(OM * t)
    return x, v


def fitted_order(hs, errs) -> float:
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def max_error(r: hosmc.SimResult, amp: float) -> float:
    x, v = forced_closed_form(r.t, amp)
    return float(max(np.max(np.abs(r["x"] - x)), np.max(np.abs(r["x_dot"] - v))))


# each case: (true plant parameters, extra simulate kwargs, forcing amplitude seen by x'')
CASES = {
    "homogeneous": ({}, {}, 0.0),
    "rho_sine": ({}, {"rho": hosmc.sine(1.5, OM)}, 1.5),
    "F_time_varying": ({"A": 1.5}, {}, 1.5),
    "d_u_sine_through_G": ({"b": 0.5}, {"d_u": hosmc.sine(3.0, OM)}, 1.5),
}


@pytest.mark.parametrize("case", list(CASES))
def test_rk4_order_vs_control_period(case, oscillator, zero_control):
    """Vary Ts (n_sub = 1): the error against the closed form falls as h^4 (slope of log-log fit in [3.7, 4.3])."""
    params, kw, amp = CASES[case]
    plant = oscillator(w2=W * W, Om=OM, **params)
    hs = [0.1, 0.05, 0.025, 0.0125]
    errs = []
    for h in hs:
        r = hosmc.simulate(plant, zero_control, x0=(1.0, 0.0), T=T, Ts=h, **kw)
        assert r.ok
        assert np.all(r["u"] == 0.0)  # the setup really isolates the integrator
        errs.append(max_error(r, amp))
    assert errs[-1] < 1e-6  # it converges to the closed form, not just at some rate
    slope = fitted_order(hs, errs)
    assert 3.7 <= slope <= 4.3, (errs, slope)


@pytest.mark.parametrize("case", ["homogeneous", "rho_sine"])
def test_rk4_order_vs_substeps(case, oscillator, zero_control):
    """Fix Ts = 0.2 and vary n_sub: h = Ts/n_sub, again 4th order, and the samples agree with n_sub=1 at Ts=h."""
    params, kw, amp = CASES[case]
    plant = oscillator(w2=W * W, Om=OM, **params)
    Ts = 0.2
    subs = [2, 4, 8, 16]
    errs = []
    for n in subs:
        r = hosmc.simulate(plant, zero_control, x0=(1.0, 0.0), T=T, Ts=Ts, n_sub=n, **kw)
        errs.append(max_error(r, amp))
    slope = fitted_order([Ts / n for n in subs], errs)
    assert 3.7 <= slope <= 4.3, (errs, slope)
    # n_sub=4 at Ts=0.2 takes the same RK4 steps as n_sub=1 at Ts=0.05 (only the time stamps are formed differently)
    a = hosmc.simulate(plant, zero_control, x0=(1.0, 0.0), T=T, Ts=Ts, n_sub=4, **kw)
    b = hosmc.simulate(plant, zero_control, x0=(1.0, 0.0), T=T, Ts=Ts / 4, **kw)
    np.testing.assert_allclose(a["x"], b["x"][::4], rtol=0, atol=1e-13)


def test_rk4_one_step_matches_hand_rk4(oscillator, zero_control):
    """One step of the loop equals one RK4 step written out by hand, stage times included (rho evaluated at stages)."""
    plant = oscillator(w2=W * W, Om=OM)
    h = 0.3
    rho = hosmc.sine(1.5, OM, phase=0.4)

    def f(t, y):
        return np.array([y[1], -W * W * y[0] + 1.5 * math.sin(OM * t + 0.4)])

    y = np.array([0.7, -0.2])
    t = 0.0
    k1 = f(t, y)
    k2 = f(t + h / 2, y + h / 2 * k1)
    k3 = f(t + h / 2, y + h / 2 * k2)
    k4 = f(t + h, y + h * k3)
    y1 = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    r = hosmc.simulate(plant, zero_control, x0=(0.7, -0.2), T=h, Ts=h, rho=rho)
    np.testing.assert_allclose([r["x"][1], r["x_dot"][1]], y1, rtol=1e-14, atol=1e-15)
