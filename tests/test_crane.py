"""The overhead crane's physics, apart from any closed loop: the compiled kernel driven by a fixed-step RK4,
against an independent reference built from the bodies' kinematics (``tests/_lagrange.py``), against OpenSMC's
``SinglePendulumCrane``, and its valid region."""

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

from hosmc.crane import CraneParams, crane_energy, crane_M, overhead_crane
from hosmc.validation import InputError

scipy_integrate = pytest.importorskip("scipy.integrate")


def kinematics(P: CraneParams):
    """Trolley at ``(x, 0)``; the load, a point mass, at ``(x + l sin(theta), -l cos(theta))``."""

    def kin(q):
        s, c = np.sin(q[1]), np.cos(q[1])
        trolley = (P.M, 0.0, [[1.0, 0.0 * s], [0.0, 0.0 * s]], [0.0, 0.0], 0.0 * s)
        load = (P.m, 0.0, [[1.0 + 0.0 * s, P.l * c], [0.0 * s, P.l * s]], [0.0, 1.0], -P.l * c)
        return [trolley, load]

    return kin


def dissipation(P: CraneParams):
    return [(P.b_x, [1.0, 0.0])]


def random_states(rng, k):
    for _ in range(k):
        yield rng.uniform(-1.5, 1.5, 2), rng.uniform(-3.0, 3.0, 2), rng.uniform(-100.0, 100.0)


@pytest.fixture(scope="module")
def plant():
    return overhead_crane()


@pytest.mark.parametrize("params", [CraneParams(), CraneParams(M=1.0, m=2.0, l=0.3)], ids=["book", "light"])
def test_energy_is_conserved_to_rk4_order(params):
    # a large swing (about 70 degrees) with the trolley moving: the book's crane and a light one with a short
    # rope, whose faster motion makes the truncation error larger
    plant = overhead_crane(params)
    slope, errs = energy_drift_slope(crane_energy, plant, [0.0, 1.2], [0.5, 0.0])
    scale = params.m * params.g * params.l
    assert 3.5 <= slope <= 4.5, (slope, errs)
    assert 1e3 * np.finfo(float).eps * scale < errs[-1] < 1e-6 * scale, errs  # truncation, not rounding


def test_mass_matrix_is_symmetric_positive_definite_along_a_run(plant):
    traj = rk4(plant, [0.0, 1.2], [0.5, 0.0], [0.0], 1e-2, 300)
    assert np.ptp([q[1] for _, q, _ in traj]) > 2.0  # it swings from one side to the other
    for P in (plant.params, CraneParams(M=0.01, m=50.0, l=3.0)):
        for _, q, _ in traj:
            M = np.zeros((2, 2))
            crane_M(0.0, q, P, M)
            assert M[0, 1] == M[1, 0]
            np.linalg.cholesky(M)  # raises unless positive definite
            np.testing.assert_allclose(M, ref_M(kinematics(P), q), rtol=1e-13, atol=1e-15)


def test_model_matches_the_reference_at_random_states():
    rng = np.random.default_rng(4)
    P = CraneParams(b_x=2.0)
    plant = overhead_crane(P)
    for q, qd, u in random_states(rng, 50):
        F, G = plant.evaluate(0.0, q, qd)
        ref = ref_qdd(kinematics(P), q, qd, P.g, [u, 0.0], dissipation(P))
        np.testing.assert_allclose(F + G[:, 0] * u, ref, rtol=1e-12, atol=1e-12)


def test_open_loop_matches_solve_ivp():
    P = CraneParams(b_x=2.0)
    plant = overhead_crane(P)
    u = np.array([40.0])
    q0, qd0, T, h = [0.0, 0.2], [0.0, -0.3], 2.0, 4e-4
    err, ours = open_loop_against_solve_ivp(plant, kinematics(P), P.g, dissipation(P), u, q0, qd0, T, h)
    assert err < 1e-9, err
    assert abs(ours[-1, 0] - ours[0, 0]) > 0.5 and np.ptp(ours[:, 1]) > 0.3  # the trolley ran, the load swung


def test_same_model_as_opensmc_single_pendulum_crane():
    cranes = pytest.importorskip("opensmc.plants.crane")
    peer = cranes.SinglePendulumCrane(M=37.32, m=5, l=1.05)
    ours = overhead_crane()
    rng = np.random.default_rng(8)
    for q, qd, u in random_states(rng, 100):
        F, G = ours.evaluate(0.0, q, qd)
        x = np.array([q[0], qd[0], q[1], qd[1]])  # OpenSMC's order: (x, x', theta, theta')
        xdot = peer.dynamics(0.0, x, u)
        np.testing.assert_allclose(F + G[:, 0] * u, xdot[[1, 3]], rtol=1e-12, atol=1e-12)
        f1, b1, f2, b2 = peer.get_dynamics_components(x)
        np.testing.assert_allclose(F, [f1, f2], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(G[:, 0], [b1, b2], rtol=1e-12, atol=1e-12)


def test_energy_balance_with_friction_and_force():
    """dE/dt = u x' - b_x x'^2: the force's power less the trolley friction's."""
    rng = np.random.default_rng(6)
    P = CraneParams(b_x=2.0)
    plant = overhead_crane(P)
    for q, qd, u in random_states(rng, 20):
        want = u * qd[0] - P.b_x * qd[0] ** 2
        assert power_balance(crane_energy, plant, q, qd, u) == pytest.approx(want, rel=1e-6, abs=1e-6)
    assert crane_energy(P, [1.0, 0.0], [0.0, 0.0]) == 0.0


def test_valid_region_is_the_rail_and_the_load_below_the_trolley():
    plant = overhead_crane(x_max=3.0)
    assert plant.is_valid(0.0, [3.0, 1.5], [2.0, 5.0])
    assert plant.is_valid(0.0, [-3.0, -1.5], [0.0, 0.0])
    assert not plant.is_valid(0.0, [3.0 + 1e-12, 0.0], [0.0, 0.0])
    assert not plant.is_valid(0.0, [0.0, 0.5 * np.pi], [0.0, 0.0])
    assert not plant.is_valid(0.0, [0.0, -2.0], [0.0, 0.0])


@pytest.mark.parametrize(("u", "swing", "which"), [(60.0, 0.0, "rail"), (0.0, 5.0, "angle")])
def test_a_run_stops_when_it_leaves_the_valid_region(u, swing, which):
    """60 N runs the trolley off a 1 m rail; an initial swing rate of 5 rad/s (kinetic energy above m g l)
    lifts the load above the trolley's height first. The loop's run follows solve_ivp until it stops there,
    with the status and the time."""
    P = CraneParams(x_max=1.0, b_x=2.0)

    def rhs(t, s):
        return np.concatenate([s[2:], ref_qdd(kinematics(P), s[:2], s[2:], P.g, [u, 0.0], dissipation(P))])

    def margin(q):
        return min(P.x_max - abs(q[0]), 0.5 * np.pi - abs(q[1]))

    res, _ = check_run_leaves_valid_region(overhead_crane(P), rhs, margin, [0.0, 0.0], [0.0, swing], u, T=3.0)
    q_fail = res.state_fail[0]
    if which == "rail":
        assert abs(q_fail[0]) > P.x_max and abs(q_fail[1]) < 0.5 * np.pi
    else:
        assert abs(q_fail[0]) < P.x_max and abs(q_fail[1]) >= 0.5 * np.pi


def test_labels_defaults_and_bad_parameters():
    plant = overhead_crane()
    assert (plant.n, plant.m, plant.labels, plant.input_labels) == (2, 1, ("x", "theta"), ("F",))
    P = plant.params
    assert (P.M, P.m, P.l, P.g, P.b_x) == (37.32, 5.0, 1.05, 9.81, 0.0)
    for bad in (dict(M=0.0), dict(l=-1.0), dict(b_x=-0.1), dict(x_max=float("inf"))):
        with pytest.raises(InputError, match=next(iter(bad))):
            overhead_crane(**bad)
