"""The pendulum's F, G against the cart-pole Lagrange equations solved numerically (reconstruction §1.1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hosmc


def lagrange_theta_ddot(th, thd, f, mc, m, l, g):
    """theta'' of a cart (mass mc) with a uniform rod (mass m, half-length l, J_centre = m l^2/3), cart force f.

    (mc+m) xc'' + m l cos(th) th'' - m l th'^2 sin(th) = f
    m l cos(th) xc'' + (4/3) m l^2 th'' - m g l sin(th) = 0
    """
    M = np.array([[mc + m, m * l * math.cos(th)], [m * l * math.cos(th), 4.0 / 3.0 * m * l * l]])
    rhs = np.array([f + m * l * thd * thd * math.sin(th), m * g * l * math.sin(th)])
    return np.linalg.solve(M, rhs)[1]


def test_reference_values_spec_1_1():
    """reconstruction §1.1 numbers: G(0) = 1.46341, F(pi/8, 0) = 5.973, G(pi/8) = 1.3377, G(pi/6) = 1.2446."""
    p = hosmc.inverted_pendulum()
    F0, G0 = p.evaluate(0.0, 0.0, 0.0)
    assert F0 == 0.0
    assert G0 == pytest.approx(1.46341, abs=5e-6)
    F8, G8 = p.evaluate(0.0, math.pi / 8, 0.0)
    assert F8 == pytest.approx(5.973, abs=5e-4)
    assert G8 == pytest.approx(1.3377, abs=5e-5)
    assert p.evaluate(0.0, math.pi / 6, 0.0)[1] == pytest.approx(1.2446, abs=5e-5)


def test_F_G_match_lagrange_at_random_states():
    """th'' = F + G u with u = -f (hosmc's sign convention) at 300 random states, inputs and parameter sets."""
    rng = np.random.default_rng(1)
    for _ in range(30):
        mc, m, l, g = rng.uniform(0.3, 3.0), rng.uniform(0.02, 1.0), rng.uniform(0.1, 1.5), rng.uniform(1.0, 20.0)
        plant = hosmc.inverted_pendulum(hosmc.PendulumParams(mc=mc, m=m, l=l, g=g))
        for _ in range(10):
            th = rng.uniform(-1.5, 1.5)
            thd = rng.uniform(-10.0, 10.0)
            u = rng.uniform(-50.0, 50.0)
            F, G = plant.evaluate(rng.uniform(0, 10), th, thd)
            expected = lagrange_theta_ddot(th, thd, -u, mc, m, l, g)
            assert F + G * u == pytest.approx(expected, rel=1e-12, abs=1e-12)
            # G alone: response to a unit force, with the sign flip u = -f
            dG = lagrange_theta_ddot(th, thd, -1.0, mc, m, l, g) - lagrange_theta_ddot(th, thd, 0.0, mc, m, l, g)
            assert G == pytest.approx(dG, rel=1e-10)


def test_true_and_nominal_parameter_sets_are_separate():
    """with_true changes only the simulated model; evaluate(nominal=True) keeps the controller's model."""
    base = hosmc.inverted_pendulum()
    unc = base.with_true(m=0.13, l=0.45)
    th, thd = 0.3, -1.2
    assert unc.evaluate(0.0, th, thd, nominal=True) == base.evaluate(0.0, th, thd)
    F, G = unc.evaluate(0.0, th, thd)
    assert F == pytest.approx(lagrange_theta_ddot(th, thd, 0.0, 1.0, 0.13, 0.45, 9.8), rel=1e-12)
    assert G != pytest.approx(base.evaluate(0.0, th, thd)[1], rel=1e-3)


def test_valid_region_edge():
    """G vanishes at |theta| = pi/2, the edge of the valid region."""
    p = hosmc.inverted_pendulum()
    assert p.evaluate(0.0, math.pi / 2, 0.0)[1] == pytest.approx(0.0, abs=1e-15)
    assert p.is_valid(0.0, 1.5707, 0.0)
    assert not p.is_valid(0.0, math.pi / 2, 0.0)
    assert not p.is_valid(0.0, -1.6, 0.0)
