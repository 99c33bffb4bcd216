"""Shared by the tests of the underactuated plants: an independent Lagrangian reference model and a fixed-step
RK4 of a plant's compiled kernel.

The reference is built from the bodies' kinematics alone: for each rigid body its mass, its moment of inertia
about its centre of mass, the Jacobian of its centre of mass ``Jv`` (2 x n), of its angle ``Jw`` (n,) and the
height of its centre of mass. Then ``M = sum m Jv^T Jv + I Jw^T Jw``, the Coriolis terms from the
Christoffel symbols of ``M``, gravity from the potential ``g sum m y`` (derivatives by complex step, exact to
rounding), viscous friction from a Rayleigh dissipation function ``sum b (w . q')^2 / 2``. Nothing of it is
shared with the plants' hand-derived ``M`` and ``h``.
"""

from __future__ import annotations

import numpy as np


def ref_M(kin, q):
    """``M(q)`` from ``kin(q) -> [(mass, inertia, Jv, Jw, y), ...]`` (q real or complex)."""
    n = len(q)
    M = np.zeros((n, n), dtype=np.result_type(q, float))
    for mass, inertia, Jv, Jw, _ in kin(q):
        Jv, Jw = np.asarray(Jv), np.asarray(Jw, dtype=float)
        M = M + mass * Jv.T @ Jv + inertia * np.outer(Jw, Jw)
    return M


def ref_V(kin, q, g):
    return g * sum(mass * y for mass, _, _, _, y in kin(q))


def _complex_step(f, q, k, eps=1e-30):
    dq = np.zeros(len(q), dtype=complex)
    dq[k] = 1j * eps
    return np.imag(f(np.asarray(q, dtype=complex) + dq)) / eps


def ref_h(kin, q, qd, g, dissipation=()):
    """``C(q, q') q' + dV/dq + dD/dq'`` with ``c_ijk = (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) / 2`` and the
    Rayleigh function ``D = sum b (w . q')^2 / 2`` of ``dissipation = [(b, w), ...]``."""
    n = len(q)
    dM = [_complex_step(lambda z: ref_M(kin, z), q, k) for k in range(n)]
    c = np.zeros(n)
    for k in range(n):
        for i in range(n):
            for j in range(n):
                c[k] += 0.5 * (dM[i][k, j] + dM[j][k, i] - dM[k][i, j]) * qd[i] * qd[j]
    grav = np.array([_complex_step(lambda z: ref_V(kin, z, g), q, k) for k in range(n)])
    fric = np.zeros(n)
    for b, w in dissipation:
        w = np.asarray(w, dtype=float)
        fric += b * (w @ qd) * w
    return c + grav + fric


def ref_qdd(kin, q, qd, g, tau, dissipation=()):
    """``q'' = M^{-1} (tau - h)`` with the generalized input forces ``tau`` (n,)."""
    return np.linalg.solve(ref_M(kin, np.asarray(q, dtype=float)), np.asarray(tau) - ref_h(kin, q, qd, g, dissipation))


def rk4(plant, q0, qd0, u, h, n_steps, *, nominal=False):
    """Classic RK4 of ``q'' = F + G u`` with the plant's compiled dynamics kernel and a constant input ``u``
    (m,); ``[(t, q, q'), ...]`` at every step."""
    p = plant.p_nominal if nominal else plant.p_true
    dyn = plant.kernels.dynamics
    F = np.zeros(plant.n)
    G = np.zeros((plant.n, plant.m))
    W = np.zeros(max(plant.n_work, 1))
    u = np.asarray(u, dtype=float)

    def acc(t, q, qd):
        dyn(t, q, qd, p, F, G, W)
        return F + G @ u

    q, qd = np.array(q0, dtype=float), np.array(qd0, dtype=float)
    out = [(0.0, q.copy(), qd.copy())]
    for k in range(n_steps):
        t = k * h
        a1 = acc(t, q, qd)
        v2 = qd + 0.5 * h * a1
        a2 = acc(t + 0.5 * h, q + 0.5 * h * qd, v2)
        v3 = qd + 0.5 * h * a2
        a3 = acc(t + 0.5 * h, q + 0.5 * h * v2, v3)
        v4 = qd + h * a3
        a4 = acc(t + h, q + h * v3, v4)
        q = q + h / 6.0 * (qd + 2.0 * v2 + 2.0 * v3 + v4)
        qd = qd + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        out.append(((k + 1) * h, q.copy(), qd.copy()))
    return out


def energy_drift_slope(energy, plant, q0, qd0, hs=(1e-2, 5e-3, 2e-3, 1e-3), T=2.0):
    """The largest energy error of an unforced RK4 run at each step size in ``hs`` and the slope of
    ``log(error)`` against ``log(h)`` (4 for RK4): ``(slope, errors)``."""
    errs = []
    for h in hs:
        traj = rk4(plant, q0, qd0, np.zeros(plant.m), h, int(round(T / h)))
        E0 = energy(plant.params, traj[0][1], traj[0][2])
        errs.append(max(abs(energy(plant.params, q, qd) - E0) for _, q, qd in traj))
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0]), errs


def power_balance(energy, plant, q, qd, u, eps=1e-6):
    """``dE/dt`` along the plant's motion at ``(q, q')`` with input ``u``, by a central difference of
    ``energy`` along ``(q', q'')``."""
    F, G = plant.evaluate(0.0, q, qd)
    qdd = F + G @ np.atleast_1d(u)
    up = energy(plant.params, q + eps * qd, qd + eps * qdd)
    down = energy(plant.params, q - eps * qd, qd - eps * qdd)
    return (up - down) / (2.0 * eps)


def check_run_leaves_valid_region(plant, rhs, margin, q0, qd0, u0, *, T, Ts=1e-3, n_sub=5, atol=1e-9):
    """An open-loop run of ``plant`` through :func:`hosmc.simulate` with the constant input ``u0`` stops when it
    leaves the valid region: status ``left_valid_region``, every recorded sample inside, the state at the stop
    outside, the stop time on the RK4 sub-step grid within one sub-step after the crossing of ``margin(q) = 0``
    by :func:`scipy.integrate.solve_ivp` (DOP853, rtol 1e-12) on the reference right-hand side ``rhs(t, s)``,
    whose trajectory the recorded samples follow to ``atol``. Returns ``(result, crossing time)``."""
    import math

    from scipy.integrate import solve_ivp

    import hosmc
    from hosmc.controllers.underactuated import ZeroInput

    n = plant.n
    res = hosmc.simulate(plant, ZeroInput(u0=u0), x0=(q0, qd0), T=T, Ts=Ts, n_sub=n_sub)
    assert res.status == "left_valid_region", res
    assert all(plant.is_valid(0.0, q, qd) for q, qd in zip(res["q"], res["q_dot"], strict=True))
    q_fail, qd_fail = (np.asarray(v) for v in res.state_fail)
    assert not plant.is_valid(res.t_fail, q_fail, qd_fail)

    def event(t, s):
        return margin(s[:n])

    event.terminal = True
    sol = solve_ivp(rhs, (0.0, T), [*q0, *qd0], method="DOP853", rtol=1e-12, atol=1e-12, events=event,
                    dense_output=True)  # fmt: skip
    assert sol.status == 1, "the reference run does not leave the valid region"
    t_star = float(sol.t_events[0][0])
    h = Ts / n_sub
    assert t_star - 1e-9 <= res.t_fail < t_star + h + 1e-9, (res.t_fail, t_star)
    assert math.isclose(res.t_fail, round(res.t_fail / h) * h, abs_tol=1e-12)  # on the sub-step grid
    ref = sol.sol(res.t).T
    err = max(abs(res["q"] - ref[:, :n]).max(), abs(res["q_dot"] - ref[:, n:]).max())
    assert err < atol, err
    return res, t_star


def open_loop_against_solve_ivp(plant, kin, g, dissipation, u, q0, qd0, T, h, every=500):
    """The plant's RK4 open loop (constant input ``u``, step ``h``) beside ``solve_ivp`` (DOP853, rtol 1e-12) of
    the independent reference ``ref_qdd`` (input on the first axis); returns ``(max error, our samples)``, the
    samples every ``every`` steps as rows ``(q, q')``."""
    from scipy import integrate

    n = len(q0)
    traj = rk4(plant, q0, qd0, u, h, int(round(T / h)))
    tau = [u[0]] + [0.0] * (n - 1)

    def rhs(t, s):
        return np.concatenate([s[n:], ref_qdd(kin, s[:n], s[n:], g, tau, dissipation)])

    ts = np.array([s[0] for s in traj])
    sol = integrate.solve_ivp(rhs, (0.0, T), [*q0, *qd0], method="DOP853", rtol=1e-12, atol=1e-12,
                              t_eval=ts[::every])  # fmt: skip
    assert sol.success
    ours = np.array([np.concatenate([q, qd]) for _, q, qd in traj[::every]])
    return abs(ours - sol.y.T).max(), ours
