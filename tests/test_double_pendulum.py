"""The double inverted pendulum on a cart, apart from any closed loop: the compiled kernel driven by a fixed-step
RK4, against an independent reference built from the bodies' kinematics (``tests/_lagrange.py``), its energy
balance with the joint frictions, and its valid region."""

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

from hosmc.double_pendulum import (
    FORCE_LIMIT,
    DoublePendulumParams,
    double_pendulum_cart,
    double_pendulum_energy,
    double_pendulum_M,
)  # fmt: skip
from hosmc.validation import InputError

scipy_integrate = pytest.importorskip("scipy.integrate")

FRICTIONLESS = dict(b_c=0.0, b1=0.0, b2=0.0)


def kinematics(P: DoublePendulumParams):
    """Cart at ``(x, 0)``; the links' centres at ``x - lc1 sin(theta1), lc1 cos(theta1)`` and
    ``x - L1 sin(theta1) - lc2 sin(theta2), L1 cos(theta1) + lc2 cos(theta2)`` (absolute angles)."""

    def kin(q):
        s1, c1, s2, c2 = np.sin(q[1]), np.cos(q[1]), np.sin(q[2]), np.cos(q[2])
        z = 0.0 * s1
        cart = (P.mc, 0.0, [[1.0 + z, z, z], [z, z, z]], [0.0, 0.0, 0.0], z)
        link1 = (P.m1, P.I1, [[1.0 + z, -P.lc1 * c1, z], [z, -P.lc1 * s1, z]], [0.0, 1.0, 0.0], P.lc1 * c1)
        link2 = (P.m2, P.I2, [[1.0 + z, -P.L1 * c1, -P.lc2 * c2], [z, -P.L1 * s1, -P.lc2 * s2]], [0.0, 0.0, 1.0],
                 P.L1 * c1 + P.lc2 * c2)  # fmt: skip
        return [cart, link1, link2]

    return kin


def dissipation(P: DoublePendulumParams):
    """Cart on the rail, joint 1 on theta1', joint 2 on the relative rate theta2' - theta1'."""
    return [(P.b_c, [1.0, 0.0, 0.0]), (P.b1, [0.0, 1.0, 0.0]), (P.b2, [0.0, -1.0, 1.0])]


def random_states(rng, k):
    for _ in range(k):
        yield rng.uniform(-np.pi, np.pi, 3), rng.uniform(-5.0, 5.0, 3), rng.uniform(-FORCE_LIMIT, FORCE_LIMIT)


@pytest.fixture(scope="module")
def swing():
    """Frictionless, unforced: both links fall from near upright and tumble (1 s, four step sizes)."""
    plant = double_pendulum_cart(**FRICTIONLESS)
    return plant, energy_drift_slope(double_pendulum_energy, plant, [0.0, 0.4, -0.3], [0.0, 2.0, -3.0], T=1.0)


def test_energy_is_conserved_to_rk4_order(swing):
    plant, (slope, errs) = swing
    P = plant.params
    scale = P.g * (P.m1 * P.lc1 + P.m2 * P.L1 + P.m2 * P.lc2)
    assert 3.5 <= slope <= 4.5, (slope, errs)
    assert 1e3 * np.finfo(float).eps * scale < errs[-1] < 1e-6 * scale, errs  # truncation, not rounding


def test_mass_matrix_is_symmetric_positive_definite_along_a_run():
    plant = double_pendulum_cart(**FRICTIONLESS)
    traj = rk4(plant, [0.0, 0.4, -0.3], [0.0, 2.0, -3.0], [0.0], 1e-2, 100)
    assert min(np.ptp([q[1] for _, q, _ in traj]), np.ptp([q[2] for _, q, _ in traj])) > 1.0  # both links swing
    for P in (plant.params, DoublePendulumParams(m1=2.0, m2=3.0, lc1=0.4, lc2=0.0, I1=1e-4, I2=1e-4)):
        for _, q, _ in traj:
            M = np.zeros((3, 3))
            double_pendulum_M(0.0, q, P, M)
            np.testing.assert_array_equal(M, M.T)
            np.linalg.cholesky(M)  # raises unless positive definite
            np.testing.assert_allclose(M, ref_M(kinematics(P), q), rtol=1e-13, atol=1e-15)


def test_model_matches_the_reference_at_random_states():
    rng = np.random.default_rng(12)
    P = DoublePendulumParams()  # the default frictions, all three non-zero
    plant = double_pendulum_cart(P)
    for q, qd, u in random_states(rng, 50):
        F, G = plant.evaluate(0.0, q, qd)
        ref = ref_qdd(kinematics(P), q, qd, P.g, [u, 0.0, 0.0], dissipation(P))
        np.testing.assert_allclose(F + G[:, 0] * u, ref, rtol=1e-11, atol=1e-11)


def test_open_loop_matches_solve_ivp():
    P = DoublePendulumParams()
    plant = double_pendulum_cart(P)
    u = np.array([2.0])
    q0, qd0, T, h = [0.0, 0.1, -0.05], [0.0, 0.0, 0.3], 1.0, 2e-4
    err, ours = open_loop_against_solve_ivp(plant, kinematics(P), P.g, dissipation(P), u, q0, qd0, T, h)
    assert err < 1e-9, err
    assert abs(ours[-1, :3] - ours[0, :3]).min() > 0.1  # the cart ran, both links fell


def test_energy_balance_with_friction_and_force():
    """dE/dt = u x' - b_c x'^2 - b1 theta1'^2 - b2 (theta2' - theta1')^2: joint 2's friction acts on the
    relative rate of the links."""
    rng = np.random.default_rng(1)
    P = DoublePendulumParams(b_c=0.2, b1=0.05, b2=0.04)
    plant = double_pendulum_cart(P)
    for q, qd, u in random_states(rng, 20):
        want = u * qd[0] - P.b_c * qd[0] ** 2 - P.b1 * qd[1] ** 2 - P.b2 * (qd[2] - qd[1]) ** 2
        assert power_balance(double_pendulum_energy, plant, q, qd, u) == pytest.approx(want, rel=1e-6, abs=1e-6)
    assert double_pendulum_energy(P, [0.7, 0.0, 0.0], [0.0, 0.0, 0.0]) == 0.0
    hanging = double_pendulum_energy(P, [0.0, np.pi, np.pi], [0.0, 0.0, 0.0])
    assert hanging == pytest.approx(-2.0 * P.g * (P.m1 * P.lc1 + P.m2 * P.L1 + P.m2 * P.lc2))


def test_valid_region_is_the_rail():
    plant = double_pendulum_cart(x_max=0.5)
    assert plant.is_valid(0.0, [0.5, 3.0, -3.0], [5.0, 5.0, 5.0])
    assert not plant.is_valid(0.0, [-0.5 - 1e-12, 0.0, 0.0], [0.0, 0.0, 0.0])


def test_a_run_stops_at_the_end_of_the_rail():
    """A constant force pushes the cart to the end of a 0.3 m rail while both links fall: the loop's run follows
    solve_ivp until it stops there, with the status and the time."""
    P = DoublePendulumParams(x_max=0.3)
    u = 3.0

    def rhs(t, s):
        return np.concatenate([s[3:], ref_qdd(kinematics(P), s[:3], s[3:], P.g, [u, 0.0, 0.0], dissipation(P))])

    res, t_star = check_run_leaves_valid_region(double_pendulum_cart(P), rhs, lambda q: P.x_max - abs(q[0]),
                                                [0.0, 0.1, -0.05], [0.0, 0.0, 0.3], u, T=3.0)  # fmt: skip
    assert res.state_fail[0][0] > P.x_max


def test_labels_defaults_and_bad_parameters():
    plant = double_pendulum_cart()
    assert (plant.n, plant.m, plant.labels, plant.input_labels) == (3, 1, ("x", "theta1", "theta2"), ("F",))
    P = plant.params
    assert (P.mc, P.m1, P.m2, P.L1, P.L2, P.lc1, P.lc2, P.I1, P.I2) == (1.5, 0.2, 0.15, 0.4, 0.3, 0.2, 0.15,
                                                                         0.0081, 0.0034)  # fmt: skip
    assert (P.b_c, P.b1, P.b2, FORCE_LIMIT) == (0.2, 0.005, 0.004, 150.0)
    for bad in (dict(m1=0.0), dict(I2=0.0), dict(lc2=0.31), dict(lc1=-0.1), dict(b2=-1.0)):
        with pytest.raises(InputError, match=next(iter(bad))):
            double_pendulum_cart(**bad)
