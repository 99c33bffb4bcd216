"""The cart-pole's physics, apart from any closed loop: the compiled kernel driven by a fixed-step RK4, against an
independent reference built from the bodies' kinematics (``tests/_lagrange.py``), against the paper's scalar
pendulum, and its valid region."""

from __future__ import annotations

import numpy as np
import pytest
from _lagrange import (
    check_run_leaves_valid_region,
    energy_drift_slope,
    open_loop_against_solve_ivp,
    power_balance,
    ref_M,
    ref_qdd,
    rk4,
)  # fmt: skip

from hosmc.cart_pole import CartPoleParams, cart_pole, cart_pole_energy, cart_pole_M, pole_energy
from hosmc.pendulum import PendulumParams, pendulum_F, pendulum_G
from hosmc.validation import InputError

scipy_integrate = pytest.importorskip("scipy.integrate")

FRICTION = dict(b_c=0.3, b_p=0.01)


def kinematics(P: CartPoleParams):
    """Cart at ``(x, 0)``; the pole, a uniform rod, its centre at ``(x - l sin(theta), l cos(theta))``."""

    def kin(q):
        s, c = np.sin(q[1]), np.cos(q[1])
        cart = (P.mc, 0.0, [[1.0, 0.0 * s], [0.0, 0.0 * s]], [0.0, 0.0], 0.0 * s)
        pole = (P.m, P.m * P.l**2 / 3.0, [[1.0 + 0.0 * s, -P.l * c], [0.0 * s, -P.l * s]], [0.0, 1.0], P.l * c)
        return [cart, pole]

    return kin


def dissipation(P: CartPoleParams):
    return [(P.b_c, [1.0, 0.0]), (P.b_p, [0.0, 1.0])]


@pytest.fixture(scope="module")
def plant():
    return cart_pole()


def test_energy_is_conserved_to_rk4_order(plant):
    # the pole swings over the top while the cart runs: a large, fast motion
    slope, errs = energy_drift_slope(cart_pole_energy, plant, [0.0, 2.5], [0.5, 6.0])
    scale = 2.0 * plant.params.m * plant.params.g * plant.params.l
    assert 3.5 <= slope <= 4.5, (slope, errs)
    assert 1e3 * np.finfo(float).eps * scale < errs[-1] < 1e-6 * scale, errs  # truncation, not rounding


def test_mass_matrix_is_symmetric_positive_definite_along_a_run(plant):
    traj = rk4(plant, [0.0, 2.5], [0.5, 6.0], [0.0], 1e-2, 200)
    assert np.ptp([q[1] for _, q, _ in traj]) > np.pi  # the angle covers more than half a turn
    for P in (plant.params, CartPoleParams(mc=0.01, m=5.0, l=2.0)):
        for _, q, _ in traj:
            M = np.zeros((2, 2))
            cart_pole_M(0.0, q, P, M)
            assert M[0, 1] == M[1, 0]
            np.linalg.cholesky(M)  # raises unless positive definite
            np.testing.assert_allclose(M, ref_M(kinematics(P), q), rtol=1e-13, atol=1e-15)


def test_model_matches_the_reference_at_random_states():
    rng = np.random.default_rng(5)
    P = CartPoleParams(**FRICTION)
    plant = cart_pole(P)
    for _ in range(50):
        q, qd, u = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-5.0, 5.0, 2), rng.uniform(-10.0, 10.0, 1)
        F, G = plant.evaluate(0.0, q, qd)
        ref = ref_qdd(kinematics(P), q, qd, P.g, [u[0], 0.0], dissipation(P))
        np.testing.assert_allclose(F + G @ u, ref, rtol=1e-12, atol=1e-12)


def test_open_loop_matches_solve_ivp():
    P = CartPoleParams(**FRICTION)
    plant = cart_pole(P)
    u = np.array([0.8])
    q0, qd0, T, h = [0.0, 0.3], [0.0, -0.5], 1.0, 2e-4
    err, ours = open_loop_against_solve_ivp(plant, kinematics(P), P.g, dissipation(P), u, q0, qd0, T, h)
    assert err < 1e-9, err
    assert abs(ours[-1, :2] - ours[0, :2]).min() > 0.1  # cart and pole both moved


def test_pole_row_is_the_scalar_pendulum():
    """Without friction the theta-row of q'' is Liu's scalar model F + G u at every state; with friction the
    pole sees the force u - b_c x' and the joint's torque -b_p theta'."""
    rng = np.random.default_rng(9)
    liu = PendulumParams()
    for P in (CartPoleParams(), CartPoleParams(**FRICTION)):
        plant = cart_pole(P)
        for _ in range(50):
            q, qd, u = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-5.0, 5.0, 2), rng.uniform(-10.0, 10.0)
            F, G = plant.evaluate(0.0, q, qd)
            th, w = q[1], qd[1]
            S = P.l * (4.0 / 3.0 - P.m * np.cos(th) ** 2 / (P.mc + P.m))
            want = (pendulum_F(0.0, th, w, liu) + pendulum_G(0.0, th, w, liu) * (u - P.b_c * qd[0])
                    - P.b_p * w / (P.m * P.l * S))  # fmt: skip
            assert F[1] + G[1, 0] * u == pytest.approx(want, rel=1e-12, abs=1e-12)
            if P.b_c == 0.0 and P.b_p == 0.0:
                assert G[1, 0] == pytest.approx(pendulum_G(0.0, th, w, liu), rel=1e-13)


def test_energy_balance_with_friction_and_force():
    """dE/dt = u x' - b_c x'^2 - b_p theta'^2 (the force's power less the friction's), and for the pole's own
    energy d/dt = m l cos(theta) theta' x'' - b_p theta'^2."""
    rng = np.random.default_rng(2)
    P = CartPoleParams(**FRICTION)
    plant = cart_pole(P)
    for _ in range(20):
        q, qd, u = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3.0, 3.0, 2), rng.uniform(-10.0, 10.0)
        want = u * qd[0] - P.b_c * qd[0] ** 2 - P.b_p * qd[1] ** 2
        assert power_balance(cart_pole_energy, plant, q, qd, u) == pytest.approx(want, rel=1e-6, abs=1e-7)
        F, G = plant.evaluate(0.0, q, qd)
        qdd = F + G[:, 0] * u
        eps = 1e-6
        dE = (pole_energy(P, q[1] + eps * qd[1], qd[1] + eps * qdd[1])
              - pole_energy(P, q[1] - eps * qd[1], qd[1] - eps * qdd[1])) / (2 * eps)  # fmt: skip
        want_p = P.m * P.l * np.cos(q[1]) * qd[1] * qdd[0] - P.b_p * qd[1] ** 2
        assert dE == pytest.approx(want_p, rel=1e-6, abs=1e-7)
    assert cart_pole_energy(P, [0.3, 0.0], [0.0, 0.0]) == 0.0
    assert pole_energy(P, np.pi, 0.0) == pytest.approx(-2.0 * P.m * P.g * P.l)


def test_valid_region_is_the_rail():
    plant = cart_pole(x_max=1.0)
    assert plant.is_valid(0.0, [1.0, 3.0], [5.0, 5.0])  # the edge of the rail counts, the angle is free
    assert plant.is_valid(0.0, [-1.0, -2.0], [0.0, 0.0])
    assert not plant.is_valid(0.0, [1.0 + 1e-12, 0.0], [0.0, 0.0])
    assert not plant.is_valid(0.0, [-1.5, 0.0], [0.0, 0.0])


def test_a_run_stops_at_the_end_of_the_rail():
    """A constant force pushes the cart to the end of a 0.5 m rail while the pole swings: the loop's run follows
    solve_ivp until it stops there, with the status and the time."""
    P = CartPoleParams(x_max=0.5, **FRICTION)
    u = 2.0

    def rhs(t, s):
        return np.concatenate([s[2:], ref_qdd(kinematics(P), s[:2], s[2:], P.g, [u, 0.0], dissipation(P))])

    res, t_star = check_run_leaves_valid_region(cart_pole(P), rhs, lambda q: P.x_max - abs(q[0]), [0.0, 0.1],
                                                [0.0, 0.0], u, T=3.0)  # fmt: skip
    assert res.state_fail[0][0] > P.x_max and 0.5 < t_star < 1.0


def test_labels_defaults_and_bad_parameters():
    plant = cart_pole()
    assert (plant.n, plant.m, plant.labels, plant.input_labels) == (2, 1, ("x", "theta"), ("F",))
    assert plant.units == ("m", "rad") and plant.input_units == ("N",)
    liu = PendulumParams()
    assert (plant.params.mc, plant.params.m, plant.params.l, plant.params.g) == (liu.mc, liu.m, liu.l, liu.g)
    assert plant.nominal == plant.params
    assert cart_pole(m=0.2).with_true(m=0.3).nominal.m == 0.2
    for bad in (dict(mc=0.0), dict(l=-1.0), dict(b_c=-0.1), dict(x_max=0.0), dict(g=float("nan"))):
        with pytest.raises(InputError, match=next(iter(bad))):
            cart_pole(**bad)
