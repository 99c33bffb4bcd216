"""The two-link arm's physics, apart from any closed loop: the compiled ``plant.kernels.dynamics`` driven by a
fixed-step RK4 written here, against an independent reference model built from the links' kinematics alone
(mass matrix from the Jacobians of the centres of mass, Coriolis terms from its Christoffel symbols, gravity
from the potential; derivatives by complex step, exact to rounding)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _lagrange import rk4  # RK4 of the plant's compiled kernel

from hosmc.arm import ArmParams, arm_energy, arm_M, two_link_arm, two_link_arm_explicit

scipy_integrate = pytest.importorskip("scipy.integrate")


# -- the reference model ------------------------------------------------------------------------------------
def _kinematics(q, P: ArmParams):
    """Jacobians of the two centres of mass and of the tip (2 x 2 each), and the heights, for real or complex q."""
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    J1 = np.array([[-P.lc1 * s1, 0.0 * s1], [P.lc1 * c1, 0.0 * s1]])
    J2 = np.array([[-P.l1 * s1 - P.lc2 * s12, -P.lc2 * s12], [P.l1 * c1 + P.lc2 * c12, P.lc2 * c12]])
    Jt = np.array([[-P.l1 * s1 - P.l2 * s12, -P.l2 * s12], [P.l1 * c1 + P.l2 * c12, P.l2 * c12]])
    heights = (P.lc1 * s1, P.l1 * s1 + P.lc2 * s12, P.l1 * s1 + P.l2 * s12)
    return J1, J2, Jt, heights


def _payload(t, P):
    return P.m_p if (P.m_p > 0.0 and t >= P.t_p) else 0.0


def ref_M(t, q, P):
    """Spong's ``M = sum_i m_i Jv_i^T Jv_i + I_i Jw_i^T Jw_i``, plus the payload as a point mass at the tip."""
    J1, J2, Jt, _ = _kinematics(q, P)
    w1, w2 = np.array([1.0, 0.0]), np.array([1.0, 1.0])
    M = P.m1 * J1.T @ J1 + P.m2 * J2.T @ J2 + P.I1 * np.outer(w1, w1) + P.I2 * np.outer(w2, w2)
    return M + _payload(t, P) * Jt.T @ Jt


def ref_V(t, q, P):
    _, _, _, (y1, y2, yt) = _kinematics(q, P)
    return P.g * (P.m1 * y1 + P.m2 * y2 + _payload(t, P) * yt)


def _complex_step(f, q, k, eps=1e-30):
    dq = np.zeros(2, dtype=complex)
    dq[k] = 1j * eps
    return np.imag(f(np.asarray(q, dtype=complex) + dq)) / eps


def ref_h(t, q, qd, P):
    """``C(q, q') q' + dV/dq + friction`` with ``c_ijk = (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) / 2``."""
    dM = [_complex_step(lambda z: ref_M(t, z, P), q, k) for k in range(2)]
    c = np.zeros(2)
    for k in range(2):
        for i in range(2):
            for j in range(2):
                c[k] += 0.5 * (dM[i][k, j] + dM[j][k, i] - dM[k][i, j]) * qd[i] * qd[j]
    grav = np.array([_complex_step(lambda z: ref_V(t, z, P), q, k) for k in range(2)])
    fric = np.array([P.b1, P.b2]) * qd + np.array([P.fc1, P.fc2]) * np.tanh(np.asarray(qd) / P.v_c)
    return c + grav + fric


def ref_qdd(t, q, qd, u, P):
    return np.linalg.solve(ref_M(t, q, P), u - ref_h(t, q, qd, P))


FRICTION = dict(b1=0.2, b2=0.1, fc1=0.05, fc2=0.02)


@pytest.fixture(scope="module")
def arm():
    return two_link_arm()


@pytest.fixture(scope="module")
def swing(arm):
    """A frictionless, unforced, large swing (q1, q2 wrapping through the whole range) at four step sizes."""
    hs = (1e-2, 5e-3, 2e-3, 1e-3)
    return hs, [rk4(arm, [0.5, 1.0], [2.0, -3.0], [0.0, 0.0], h, int(round(2.0 / h))) for h in hs]


def test_energy_is_conserved_to_rk4_order(arm, swing):
    hs, runs = swing
    errs = []
    for traj in runs:
        E0 = arm_energy(arm.params, traj[0][1], traj[0][2])
        errs.append(max(abs(arm_energy(arm.params, q, qd, t) - E0) for t, q, qd in traj))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert 3.5 <= slope <= 4.5, (slope, errs)
    assert errs[-1] < 1e-6 * abs(E0) and errs[-1] > 1e3 * np.finfo(float).eps * abs(E0)  # truncation, not rounding


def test_mass_matrix_is_symmetric_positive_definite_along_a_run(swing):
    _, runs = swing
    for P in (ArmParams(), ArmParams(m_p=2.0, I2=0.0, lc2=0.0)):
        for t, q, _ in runs[0]:
            M = np.zeros((2, 2))
            arm_M(t, q, P, M)
            assert M[0, 1] == M[1, 0]
            np.linalg.cholesky(M)  # raises unless positive definite
            assert np.linalg.eigvalsh(M).min() > 1e-3
            np.testing.assert_allclose(M, ref_M(t, q, P), rtol=1e-13, atol=1e-15)


def test_open_loop_matches_solve_ivp():
    P = ArmParams(**FRICTION, m_p=0.3, t_p=0.0)  # payload carried throughout: no switch inside the run
    plant = two_link_arm(P)
    u = np.array([6.0, 1.0])
    q0, qd0, T, h = [0.2, 0.3], [0.1, -0.2], 1.0, 2e-4
    traj = rk4(plant, q0, qd0, u, h, int(round(T / h)))

    def rhs(t, x):
        return np.concatenate([x[2:], ref_qdd(t, x[:2], x[2:], u, P)])

    ts = np.array([s[0] for s in traj])
    sol = scipy_integrate.solve_ivp(rhs, (0.0, T), [*q0, *qd0], method="DOP853", rtol=1e-12, atol=1e-12,
                                    t_eval=ts[::500])  # fmt: skip
    assert sol.success
    ours = np.array([np.concatenate([q, qd]) for _, q, qd in traj[::500]])
    err = abs(ours - sol.y.T).max()
    assert err < 1e-9, err
    assert abs(ours[-1, :2] - ours[0, :2]).max() > 0.3  # the arm did move


def test_lagrangian_form_equals_the_explicit_form():
    rng = np.random.default_rng(7)
    P = ArmParams(**FRICTION, m_p=0.4, t_p=0.5)
    lag, exp = two_link_arm(P), two_link_arm_explicit(P)
    worst = 0.0
    for _ in range(200):
        t = rng.uniform(0.0, 1.0)  # with and without the payload
        q = rng.uniform(-np.pi, np.pi, 2)
        qd = rng.uniform(-5.0, 5.0, 2)
        for nominal in (False, True):
            F1, G1 = lag.evaluate(t, q, qd, nominal=nominal)
            F2, G2 = exp.evaluate(t, q, qd, nominal=nominal)
            worst = max(worst, abs(F1 - F2).max() / abs(F2).max(), abs(G1 - G2).max() / abs(G2).max())
    assert worst < 1e-12, worst


def test_model_matches_the_reference_at_random_states():
    rng = np.random.default_rng(11)
    P = ArmParams(**FRICTION, m_p=0.4, t_p=0.5)
    plant = two_link_arm(P)
    for _ in range(50):
        t = rng.uniform(0.0, 1.0)
        q = rng.uniform(-np.pi, np.pi, 2)
        qd = rng.uniform(-5.0, 5.0, 2)
        u = rng.uniform(-10.0, 10.0, 2)
        F, G = plant.evaluate(t, q, qd)
        np.testing.assert_allclose(F + G @ u, ref_qdd(t, q, qd, u, P), rtol=1e-11, atol=1e-11)


def test_payload_changes_the_true_plant_from_t_p_on_only():
    plant = two_link_arm(m_p=0.5, t_p=0.4)
    assert plant.nominal == dataclasses.replace(plant.params, m_p=0.0)
    q, qd = np.array([0.3, -0.8]), np.array([1.0, 0.5])
    for t in (0.0, 0.2, 0.3999):
        Ft, Gt = plant.evaluate(t, q, qd)
        Fn, Gn = plant.evaluate(t, q, qd, nominal=True)
        np.testing.assert_array_equal(Ft, Fn)
        np.testing.assert_array_equal(Gt, Gn)
    for t in (0.4, 1.0):
        Ft, Gt = plant.evaluate(t, q, qd)
        Fn, Gn = plant.evaluate(t, q, qd, nominal=True)
        assert abs(Ft - Fn).max() > 1e-3 * abs(Fn).max() and abs(Gt - Gn).max() > 0.1 * abs(Gn).max()
    # open loop: the same trajectory as the nominal arm up to t_p, a different one after
    h, u = 1e-3, [4.0, 0.5]
    true = rk4(plant, [0.0, 0.0], [0.0, 0.0], u, h, 800)
    nom = rk4(plant, [0.0, 0.0], [0.0, 0.0], u, h, 800, nominal=True)
    k_p = 399  # the step [0.399, 0.400]: its last stage is the first with the payload
    for (_, q1, v1), (_, q2, v2) in zip(true[: k_p + 1], nom[: k_p + 1], strict=True):
        np.testing.assert_array_equal(q1, q2)
        np.testing.assert_array_equal(v1, v2)
    assert abs(true[-1][1] - nom[-1][1]).max() > 1e-2


def test_same_model_as_opensmc_two_link_arm():
    plants = pytest.importorskip("opensmc.plants.two_link_arm")
    peer = plants.TwoLinkArm(b1=0.2, b2=0.1)
    ours = two_link_arm(b1=0.2, b2=0.1)
    rng = np.random.default_rng(3)
    for _ in range(50):
        q, qd, u = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-5.0, 5.0, 2), rng.uniform(-10.0, 10.0, 2)
        F, G = ours.evaluate(0.0, q, qd)
        xdot = peer.dynamics(0.0, np.array([q[0], qd[0], q[1], qd[1]]), u)
        np.testing.assert_allclose(F + G @ u, xdot[[1, 3]], rtol=1e-12, atol=1e-12)
