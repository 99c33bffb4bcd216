"""Smooth APID-TOSMC against scipy's solve_ivp on the continuous closed loop: the sampled loop converges at O(Ts).

The continuous right-hand side is written here from reconstruction §1.1 and §2.1 (plant, Eqs. 4, 8, 14, 16),
independent of the kernel: state (theta, theta', z_I, s, s', k_p_hat, k_i_hat, k_d_hat). hosmc's sampled-data
loop (zero-order hold of u, explicit Euler of the controller states, RK4 plant) differs from it by O(Ts).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hosmc

MC, M, L, GRAV = 1.0, 0.1, 0.5, 9.8
A_REF, W_REF = 0.1, 1.0
T = 1.5
X0 = (0.3, 0.0)
CTRL = hosmc.APIDTOSMC(switching="sat", singular="smooth")


def pendulum_FG(th: float, thd: float) -> tuple[float, float]:
    c, s = math.cos(th), math.sin(th)
    S = L * (4.0 / 3.0 - M * c * c / (MC + M))
    return (GRAV * s - M * L * thd * thd * c * s / (MC + M)) / S, c / (MC + M) / S


def continuous_rhs(t: float, y: np.ndarray) -> list[float]:
    c = CTRL
    th, thd, zI, s, s1, kp, ki, kd = y
    r0 = A_REF * math.sin(W_REF * t)
    r1 = A_REF * W_REF * math.cos(W_REF * t)
    r2 = -A_REF * W_REF**2 * math.sin(W_REF * t)
    e, e1 = th - r0, thd - r1
    F, G = pendulum_FG(th, thd)
    P = kd * e1 + kp * e + ki * zI
    s2 = P - c.beta2 * s1 - c.beta1 * s  # Eq. (4)
    den = kd * G
    r_eq = (c.beta1 * s1 + c.beta2 * s2 - kd * F + kd * r2 - kp * e1 - ki * e) / den  # Eq. (8)
    sat = min(1.0, max(-1.0, s2 / c.phi))
    R = s2 / (s2 * s2 + c.eps**2)
    r_s = -(c.k2 * s1 + c.k3 * sat + s2 * P + c.k1 * s * s1 * R) / den  # Eq. (14), smooth reading
    u = r_eq + r_s
    rho = 1.0 + math.sin(math.pi * t / 2.0)
    w = s2 * s2
    return [thd, F + G * u + rho, e, s1, s2, c.gamma_p * e * w, c.gamma_i * zI * w, c.gamma_d * e1 * w]  # Eq. (16)


@pytest.fixture(scope="module")
def reference_solution():
    y0 = [X0[0], X0[1], 0.0, CTRL.s0, CTRL.s_dot0, CTRL.k_p_hat0, CTRL.k_i_hat0, CTRL.k_d_hat0]
    sol = solve_ivp(continuous_rhs, (0.0, T), y0, method="DOP853", rtol=1e-10, atol=1e-12, dense_output=True)
    assert sol.success
    return sol


def run(Ts: float) -> hosmc.SimResult:
    return hosmc.simulate(
        hosmc.inverted_pendulum(), CTRL, x0=X0, T=T, Ts=Ts, n_sub=1, reference=hosmc.sine(A_REF, W_REF),
        rho=hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),)),
    )  # fmt: skip


def test_sampled_loop_converges_to_continuous_closed_loop_at_first_order(reference_solution):
    """max|theta - theta_ivp| <= 0.6 Ts rad at Ts = 2e-4 and 1e-4, and halving Ts halves it (ratio in [1.6, 2.5])."""
    errs = {}
    for Ts in (2e-4, 1e-4):
        r = run(Ts)
        assert r.ok
        Y = reference_solution.sol(r.t)
        assert r["ctrl.k_d_hat"].min() > CTRL.k_d_min  # projection inactive, so the ODE above is the whole law
        errs[Ts] = float(np.max(np.abs(r["x"] - Y[0])))
        assert errs[Ts] <= 0.6 * Ts, (Ts, errs[Ts])
        # the controller states follow the continuous ones too
        for i, name in ((3, "ctrl.s"), (4, "ctrl.s_dot"), (5, "ctrl.k_p_hat"), (7, "ctrl.k_d_hat")):
            assert np.max(np.abs(r[name] - Y[i])) <= 50 * Ts * (1 + np.max(np.abs(Y[i]))), name
    ratio = errs[2e-4] / errs[1e-4]
    assert 1.6 <= ratio <= 2.5, (errs, ratio)


def test_the_run_is_not_trivial(reference_solution):
    """Guard for the test above: the reference moves, the gains adapt and the controller works (error shrinks)."""
    Y = reference_solution.sol(np.linspace(0.0, T, 301))
    assert abs(Y[5, -1] - CTRL.k_p_hat0) > 1e-3  # k_p_hat adapted
    e = Y[0] - A_REF * np.sin(W_REF * np.linspace(0.0, T, 301))
    assert abs(e[0]) == pytest.approx(0.3)
    assert np.max(np.abs(e[-50:])) < 0.05
