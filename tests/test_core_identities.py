"""Closed-loop identities of every controller at random states (reconstruction §2.1.5, §2.2, §2.3), with model
error.

Each controller's step kernel is called directly with the nominal model ``F_n, G_n``. The true acceleration comes
from a *different* plant (``m = 0.13, l = 0.45`` instead of 0.1, 0.5) plus an extra ``rho``, and
``mu = x'' - F_n - G_n u`` is the lumped uncertainty of Eqs. (2)-(3). The surface derivative formed from its
definition (e.g. Eq. 6) must equal the closed-loop right-hand side the design promises. Everything on the
expected side is recomputed here from the reconstruction (docs/reconstruction.md), not taken from the kernel.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import hosmc
from hosmc.controllers import njit_step_of

NOMINAL = hosmc.inverted_pendulum()
TRUE = NOMINAL.with_true(m=0.13, l=0.45)
N_DRAWS = 150
REL = 1e-9


def sw(v: float, switching: str, phi: float) -> float:
    if switching == "sign":
        return float(np.sign(v))
    return float(np.clip(v / phi, -1.0, 1.0))


def proj(a: float, tau_K: float) -> float:
    """The implicit sign: the projection of ``a / (tau K)`` onto [-1, 1] (docs/implicit.md)."""
    return float(np.clip(a / tau_K, -1.0, 1.0)) if tau_K > 0.0 else float(np.sign(a))


def options(switching: str) -> dict[str, str]:
    """``"implicit"`` stands for the implicit discretisation of the sign law."""
    if switching == "implicit":
        return {"switching": "sign", "discretization": "implicit"}
    return {"switching": switching}


def R_of(s2: float, eps: float, mode: str) -> float:
    if mode == "paper":
        return 1.0 / (s2 - eps)
    if mode == "bounded":
        return 1.0 / (s2 + eps) if s2 >= 0.0 else 1.0 / (s2 - eps)
    return s2 / (s2 * s2 + eps * eps)


def step_fn(cls, impl):
    return cls.step if impl == "python" else njit_step_of(cls)


def random_context(rng):
    """Measured state, reference, nominal and true model values and an extra acceleration disturbance."""
    c = {
        "t": rng.uniform(0.0, 10.0),
        "dt": 10.0 ** rng.uniform(-4, -2),
        "x": rng.uniform(-1.2, 1.2),
        "xd": rng.uniform(-3.0, 3.0),
        "r0": rng.uniform(-0.3, 0.3),
        "r1": rng.uniform(-0.5, 0.5),
        "r2": rng.uniform(-0.5, 0.5),
        "rho": rng.uniform(-3.0, 3.0),
    }
    c["Fn"], c["Gn"] = NOMINAL.evaluate(c["t"], c["x"], c["xd"], nominal=True)
    c["Ft"], c["Gt"] = TRUE.evaluate(c["t"], c["x"], c["xd"])
    assert c["Ft"] != c["Fn"] and c["Gt"] != c["Gn"]  # there really is model error
    return c


def call(step, cp, state, c, n_info, u_prev=0.0):
    """One step; ``u_prev`` is the last command applied (pass the state's ``u_cmd``: the actuator did not limit)."""
    info = np.full(n_info, np.nan)
    st = state.copy()  # the kernel advances the state in place
    u = step(cp, st, c["t"], c["dt"], c["x"], c["xd"], c["r0"], c["r1"], c["r2"], c["Fn"], c["Gn"], u_prev, info)
    x_dd = c["Ft"] + c["Gt"] * u + c["rho"]  # true acceleration
    mu = x_dd - c["Fn"] - c["Gn"] * u  # lumped uncertainty, Eqs. (2)-(3)
    return u, st, info, x_dd, mu


def assert_identity(lhs, rhs, terms):
    scale = sum(abs(v) for v in terms) + 1.0
    assert abs(lhs - rhs) <= REL * scale, (lhs, rhs, scale)


# --- APID-TOSMC ---------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("impl", ["python", "compiled"])
@pytest.mark.parametrize("switching", ["sign", "sat", "implicit"])
@pytest.mark.parametrize("singular", ["paper", "bounded", "smooth"])
def test_apid_tosmc_closed_loop_identity(singular, switching, impl):
    """s''' from Eq. (6) equals -k2 s' - k3 sw(s'') - s'' P - k1 s s' R(s'') + k_d_hat mu; info, Eq. (8), (9), (16).

    ``implicit``: ``sw`` is the projection of the predicted free motion of ``s''`` (docs/implicit.md).
    """
    modes = ["sign", "sat", "implicit"]
    rng = np.random.default_rng([["paper", "bounded", "smooth"].index(singular), modes.index(switching)])
    step = step_fn(hosmc.APIDTOSMC, impl)
    names = hosmc.APIDTOSMC.INFO_NAMES
    for _ in range(N_DRAWS):
        g = {
            "beta1": rng.uniform(0, 1), "beta2": rng.uniform(0, 1), "k1": rng.uniform(0.1, 3),
            "k2": rng.uniform(0.1, 3), "k3": rng.uniform(1, 100), "gamma_p": rng.uniform(0.01, 2),
            "gamma_i": rng.uniform(0.01, 2), "gamma_d": rng.uniform(0.01, 2), "eps": rng.uniform(0.005, 0.1),
            "phi": 10 ** rng.uniform(-1.3, 1.7), "k_p_star": rng.uniform(1, 20), "k_i_star": rng.uniform(0, 10),
            "k_d_star": rng.uniform(0.2, 3),
        }  # fmt: skip
        ctrl = hosmc.APIDTOSMC(singular=singular, **options(switching), **g)
        zI, s, s1 = rng.uniform(-1, 1), rng.uniform(-2, 2), rng.uniform(-2, 2)
        kp, ki, kd = rng.uniform(1, 20), rng.uniform(0, 10), rng.uniform(0.2, 3)
        u_cmd = rng.uniform(-50, 50)  # the previous command, applied as computed
        state = np.array([zI, s, s1, kp, ki, kd, u_cmd])
        c = random_context(rng)
        u, new, info, x_dd, mu = call(step, ctrl.pack(), state, c, len(names), u_prev=u_cmd)
        assert new[6] == u  # the command is remembered for the next sample's anti-windup test
        I = dict(zip(names, info, strict=True))

        e, e1, e2 = c["x"] - c["r0"], c["xd"] - c["r1"], x_dd - c["r2"]
        P = kd * e1 + kp * e + ki * zI
        s2 = P - g["beta2"] * s1 - g["beta1"] * s  # Eq. (4), algebraic
        s3 = -g["beta1"] * s1 - g["beta2"] * s2 + kd * e2 + kp * e1 + ki * e  # Eq. (6)
        Rv = R_of(s2, g["eps"], singular)
        if switching == "implicit":
            sw_ = proj(s2 + c["dt"] * (-g["k2"] * s1 - s2 * P - g["k1"] * s * s1 * Rv), c["dt"] * g["k3"])
        else:
            sw_ = sw(s2, switching, g["phi"])
        rhs = -g["k2"] * s1 - g["k3"] * sw_ - s2 * P - g["k1"] * s * s1 * Rv + kd * mu
        assert_identity(s3, rhs, [g["k2"] * s1, g["k3"], s2 * P, g["k1"] * s * s1 * Rv, kd * mu, kd * c["Gn"] * u])

        # internal signals at t_k
        assert I["s_ddot"] == pytest.approx(s2, rel=1e-12, abs=1e-12)
        assert I["P_hat"] == pytest.approx(P, rel=1e-12, abs=1e-12)
        assert (I["s"], I["s_dot"], I["z_I"], I["k_p_hat"], I["k_i_hat"], I["k_d_hat"]) == (s, s1, zI, kp, ki, kd)
        den = kd * c["Gn"]
        r_eq = (g["beta1"] * s1 + g["beta2"] * s2 - kd * c["Fn"] + kd * c["r2"] - kp * e1 - ki * e) / den  # Eq. (8)
        r_s = -(g["k2"] * s1 + g["k3"] * sw_ + s2 * P + g["k1"] * s * s1 * Rv) / den  # Eq. (14)
        assert I["r_eq"] == pytest.approx(r_eq, rel=1e-10, abs=1e-10)
        assert I["r_s"] == pytest.approx(r_s, rel=1e-10, abs=1e-10)
        assert u == pytest.approx(r_eq + r_s, rel=1e-10, abs=1e-10)
        V_s = 0.5 * s2**2 + 0.5 * g["k2"] * s1**2 + 0.5 * g["k1"] * s**2  # Eq. (9)
        V = V_s + sum(
            (kh - g[f"k_{n}_star"]) ** 2 / (2 * g[f"gamma_{n}"]) for kh, n in ((kp, "p"), (ki, "i"), (kd, "d"))
        )
        assert I["V_s"] == pytest.approx(V_s, rel=1e-12)
        assert I["V"] == pytest.approx(V, rel=1e-12)

        # explicit Euler of reconstruction §2.1.10 and the adaptation laws Eq. (16), projection k_d_hat >= k_d_min
        dt, w = c["dt"], s2 * s2
        kd_new = max(kd + dt * g["gamma_d"] * e1 * w, ctrl.k_d_min)
        expected = [zI + dt * e, s + dt * s1, s1 + dt * s2, kp + dt * g["gamma_p"] * e * w,
                    ki + dt * g["gamma_i"] * zI * w, kd_new, u]  # fmt: skip
        np.testing.assert_allclose(new, expected, rtol=1e-12, atol=1e-12)


def test_apid_tosmc_projection_floor_and_off():
    """A step that would push k_d_hat below k_d_min is clipped to k_d_min; with projection=False it is not."""
    c = {"t": 0.0, "dt": 0.01, "x": 0.0, "xd": -2.0, "r0": 0.0, "r1": 0.0, "r2": 0.0, "rho": 0.0}
    c["Fn"], c["Gn"] = NOMINAL.evaluate(0.0, 0.0, -2.0, nominal=True)
    c["Ft"], c["Gt"] = c["Fn"], c["Gn"]
    state = np.array([0.0, 0.0, 0.0, 10.0, 5.0, 0.15, 0.0])  # e = 0, so s'' = P = k_d_hat e' = -0.3
    ctrl = hosmc.APIDTOSMC(gamma_d=100.0, k_d_hat0=1.0)
    # unprojected: k_d_hat + dt gamma_d e' s''^2 = 0.15 + 0.01 * 100 * (-2) * 0.09 = -0.03 < k_d_min
    _, new, *_ = call(njit_step_of(hosmc.APIDTOSMC), ctrl.pack(), state, c, len(ctrl.INFO_NAMES))
    assert new[5] == ctrl.k_d_min == 0.1
    ctrl_off = hosmc.APIDTOSMC(gamma_d=100.0, k_d_hat0=1.0, projection=False)
    _, new, *_ = call(njit_step_of(hosmc.APIDTOSMC), ctrl_off.pack(), state, c, len(ctrl.INFO_NAMES))
    assert new[5] == pytest.approx(0.15 + 0.01 * 100.0 * (-2.0) * 0.09, rel=1e-12)


# --- APID-SOSMC ---------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("impl", ["python", "compiled"])
@pytest.mark.parametrize("switching", ["sign", "sat", "implicit"])
def test_apid_sosmc_closed_loop_identity(switching, impl):
    """s'' = -k1 s - k2 sw(s') - s' P + k_d_hat mu (reconstruction §2.2), with V and the Euler/adaptation update."""
    rng = np.random.default_rng({"sign": 7, "sat": 8, "implicit": 9}[switching])
    step = step_fn(hosmc.APIDSOSMC, impl)
    names = hosmc.APIDSOSMC.INFO_NAMES
    for _ in range(N_DRAWS):
        g = {
            "beta": rng.uniform(0, 1), "k1": rng.uniform(0.1, 3), "k2": rng.uniform(1, 100),
            "gamma_p": rng.uniform(0.01, 2), "gamma_i": rng.uniform(0.01, 2), "gamma_d": rng.uniform(0.01, 2),
            "phi": 10 ** rng.uniform(-1.3, 1.7), "k_p_star": rng.uniform(1, 20), "k_i_star": rng.uniform(0, 10),
            "k_d_star": rng.uniform(0.2, 3),
        }  # fmt: skip
        ctrl = hosmc.APIDSOSMC(**options(switching), **g)
        zI, s = rng.uniform(-1, 1), rng.uniform(-2, 2)
        kp, ki, kd = rng.uniform(1, 20), rng.uniform(0, 10), rng.uniform(0.2, 3)
        u_cmd = rng.uniform(-50, 50)  # the previous command, applied as computed
        state = np.array([zI, s, kp, ki, kd, u_cmd])
        c = random_context(rng)
        u, new, info, x_dd, mu = call(step, ctrl.pack(), state, c, len(names), u_prev=u_cmd)
        assert new[5] == u
        I = dict(zip(names, info, strict=True))

        e, e1, e2 = c["x"] - c["r0"], c["xd"] - c["r1"], x_dd - c["r2"]
        P = kd * e1 + kp * e + ki * zI
        s1 = P - g["beta"] * s
        s2 = -g["beta"] * s1 + kd * e2 + kp * e1 + ki * e  # derivative of s' + beta s = P (gains frozen)
        if switching == "implicit":
            sw_ = proj(s1 + c["dt"] * (-g["k1"] * s - s1 * P), c["dt"] * g["k2"])
        else:
            sw_ = sw(s1, switching, g["phi"])
        rhs = -g["k1"] * s - g["k2"] * sw_ - s1 * P + kd * mu
        assert_identity(s2, rhs, [g["k1"] * s, g["k2"], s1 * P, kd * mu, kd * c["Gn"] * u])

        assert I["s_dot"] == pytest.approx(s1, rel=1e-12, abs=1e-12)
        assert I["r_eq"] + I["r_s"] == pytest.approx(u, rel=1e-12, abs=1e-12)
        V_s = 0.5 * s1**2 + 0.5 * g["k1"] * s**2
        V = V_s + sum(
            (kh - g[f"k_{n}_star"]) ** 2 / (2 * g[f"gamma_{n}"]) for kh, n in ((kp, "p"), (ki, "i"), (kd, "d"))
        )
        assert I["V"] == pytest.approx(V, rel=1e-12)
        dt, w = c["dt"], s1 * s1
        kd_new = max(kd + dt * g["gamma_d"] * e1 * w, ctrl.k_d_min)
        expected = [zI + dt * e, s + dt * s1, kp + dt * g["gamma_p"] * e * w, ki + dt * g["gamma_i"] * zI * w,
                    kd_new, u]  # fmt: skip
        np.testing.assert_allclose(new, expected, rtol=1e-12, atol=1e-12)


# --- ATOSMC -------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("impl", ["python", "compiled"])
def test_atosmc_closed_loop_identity(impl):
    """s' = -alpha |s|^0.5 sgn(s) + v + k_d mu (reconstruction §2.3), and the v / alpha updates."""
    rng = np.random.default_rng(11)
    step = step_fn(hosmc.ATOSMC, impl)
    names = hosmc.ATOSMC.INFO_NAMES
    n_low = 0
    for _ in range(N_DRAWS):
        g = {
            "k_p": rng.uniform(0, 20), "k_i": rng.uniform(0, 10), "k_d": rng.uniform(0.2, 3),
            "omega": rng.uniform(0, 30), "gamma_st": rng.uniform(0, 4), "mu_st": rng.uniform(0, 2),
            "eps_st": rng.uniform(0, 1), "alpha_min": rng.uniform(0.05, 1), "eta": rng.uniform(0, 2),
        }  # fmt: skip
        ctrl = hosmc.ATOSMC(**g)
        zI, v, alpha = rng.uniform(-1, 1), rng.uniform(-5, 5), rng.uniform(0.0, 10)
        n_low += alpha <= g["alpha_min"]
        u_cmd = rng.uniform(-50, 50)  # the previous command, applied as computed
        state = np.array([zI, v, alpha, u_cmd])
        c = random_context(rng)
        u, new, info, x_dd, mu = call(step, ctrl.pack(), state, c, len(names), u_prev=u_cmd)
        I = dict(zip(names, info, strict=True))

        e, e1, e2 = c["x"] - c["r0"], c["xd"] - c["r1"], x_dd - c["r2"]
        s = g["k_d"] * e1 + g["k_p"] * e + g["k_i"] * zI
        s1 = g["k_d"] * e2 + g["k_p"] * e1 + g["k_i"] * e
        rhs = -alpha * math.sqrt(abs(s)) * np.sign(s) + v + g["k_d"] * mu
        assert_identity(s1, rhs, [alpha * math.sqrt(abs(s)), v, g["k_d"] * mu, g["k_d"] * c["Gn"] * u])
        assert I["s"] == pytest.approx(s, rel=1e-12, abs=1e-12)
        beta_st = 2 * g["eps_st"] * alpha
        assert I["beta_st"] == pytest.approx(beta_st, rel=1e-12, abs=1e-15)
        dt = c["dt"]
        if alpha > g["alpha_min"]:
            a_new = alpha + dt * g["omega"] * math.sqrt(g["gamma_st"] / 2) * np.sign(abs(s) - g["mu_st"])
        else:
            a_new = alpha + dt * g["eta"]
        expected = [zI + dt * e, v - dt * beta_st * np.sign(s), max(a_new, 0.0), u]
        np.testing.assert_allclose(new, expected, rtol=1e-12, atol=1e-14)
    assert n_low > 0  # the alpha <= alpha_min branch was exercised


# --- classic SMC and super-twisting -------------------------------------------------------------------------------


@pytest.mark.parametrize("impl", ["python", "compiled"])
@pytest.mark.parametrize("switching", ["sign", "sat", "implicit"])
def test_smc_closed_loop_identity(switching, impl):
    """s = e' + lam e obeys s' = -K sw(s) - k_s s + mu."""
    rng = np.random.default_rng(21)
    step = step_fn(hosmc.SMC, impl)
    for _ in range(N_DRAWS):
        lam, K, k_s, phi = rng.uniform(0, 20), rng.uniform(0, 50), rng.uniform(0, 10), 10 ** rng.uniform(-2, 1)
        ctrl = hosmc.SMC(lam=lam, K=K, k_s=k_s, phi=phi, **options(switching))
        c = random_context(rng)
        u, new, info, x_dd, mu = call(step, ctrl.pack(), np.zeros(0), c, len(ctrl.INFO_NAMES))
        e, e1, e2 = c["x"] - c["r0"], c["xd"] - c["r1"], x_dd - c["r2"]
        s = e1 + lam * e
        xi = proj(s - c["dt"] * k_s * s, c["dt"] * K) if switching == "implicit" else sw(s, switching, phi)
        rhs = -K * xi - k_s * s + mu
        assert_identity(e2 + lam * e1, rhs, [K, k_s * s, mu, c["Gn"] * u])
        assert info[0] == pytest.approx(s, rel=1e-12, abs=1e-12)
        assert new.size == 0


@pytest.mark.parametrize("impl", ["python", "compiled"])
def test_super_twisting_closed_loop_identity(impl):
    """s' = -alpha |s|^0.5 sgn(s) + v + mu and v <- v - dt beta sgn(s)."""
    rng = np.random.default_rng(31)
    step = step_fn(hosmc.SuperTwisting, impl)
    for _ in range(N_DRAWS):
        lam, alpha, beta = rng.uniform(0, 20), rng.uniform(0, 10), rng.uniform(0, 10)
        ctrl = hosmc.SuperTwisting(lam=lam, alpha=alpha, beta=beta)
        v = rng.uniform(-5, 5)
        c = random_context(rng)
        u, new, info, x_dd, mu = call(step, ctrl.pack(), np.array([v, 0.0, 0.0, 0.0]), c, len(ctrl.INFO_NAMES))
        e, e1, e2 = c["x"] - c["r0"], c["xd"] - c["r1"], x_dd - c["r2"]
        s = e1 + lam * e
        rhs = -alpha * math.sqrt(abs(s)) * np.sign(s) + v + mu
        assert_identity(e2 + lam * e1, rhs, [alpha * math.sqrt(abs(s)), v, mu, c["Gn"] * u])
        assert new[0] == pytest.approx(v - c["dt"] * beta * np.sign(s), rel=1e-13, abs=1e-15)


@pytest.mark.parametrize("impl", ["python", "compiled"])
def test_implicit_super_twisting_closed_loop_identity(impl):
    """Implicit super-twisting (Brogliato, Polyakov, Efimov 2020; docs/implicit.md).

    With the nominal prediction ``s_{k+1} = s_k + dt (s' - mu)``: ``s' = -alpha |s_{k+1}|^0.5 xi + v_{k+1} + mu``,
    ``v_{k+1} = v_k - dt beta xi`` and ``xi`` in ``Sgn(s_{k+1})``.
    """
    rng = np.random.default_rng(32)
    step = step_fn(hosmc.SuperTwisting, impl)
    n_band = 0
    for _ in range(N_DRAWS):
        lam, alpha, beta = rng.uniform(0, 20), rng.uniform(0, 10), rng.uniform(0.1, 10)
        ctrl = hosmc.SuperTwisting(lam=lam, alpha=alpha, beta=beta, discretization="implicit")
        c = random_context(rng)
        dt = c["dt"]
        e, e1 = c["x"] - c["r0"], c["xd"] - c["r1"]
        s = e1 + lam * e
        # half the draws put s_k + dt v_k inside the band |.| <= dt^2 beta, where the prediction lands on 0
        v = (-s + rng.uniform(-1, 1) * dt * dt * beta) / dt if rng.uniform() < 0.5 else rng.uniform(-5, 5)
        u, new, info, x_dd, mu = call(step, ctrl.pack(), np.array([v, 0.0, 0.0, 0.0]), c, len(ctrl.INFO_NAMES))
        e2 = x_dd - c["r2"]
        v1 = new[0]
        xi = (v - v1) / (dt * beta)
        scale = abs(s) + dt * abs(v) + 1e-12
        s_next = s + dt * (e2 + lam * e1 - mu)  # the nominal prediction the command was chosen for
        in_band = abs(s_next) <= 1e-9 * scale
        n_band += in_band
        rhs = -alpha * math.sqrt(abs(s_next)) * xi + v1 + mu
        assert_identity(e2 + lam * e1, rhs, [alpha * math.sqrt(abs(s_next)), abs(v) + abs(v1), mu, c["Gn"] * u])
        assert -1.0 - 1e-9 <= xi <= 1.0 + 1e-9
        if not in_band:
            assert xi == pytest.approx(np.sign(s_next), abs=1e-9)  # xi in Sgn(s_{k+1})
    assert 0 < n_band < N_DRAWS


@pytest.mark.parametrize("impl", ["python", "compiled"])
def test_compensated_implicit_super_twisting_subtracts_the_last_samples_disturbance(impl):
    """``implicit_compensated``: the implicit command less ``mu_hat = (s_k - s_{k-1}) / dt - c_{k-1}``; at the
    first sample (nothing to difference) it is the implicit law itself."""
    rng = np.random.default_rng(33)
    step = step_fn(hosmc.SuperTwisting, impl)
    for _ in range(N_DRAWS):
        lam, alpha, beta = rng.uniform(0, 20), rng.uniform(0, 10), rng.uniform(0.1, 10)
        imp = hosmc.SuperTwisting(lam=lam, alpha=alpha, beta=beta, discretization="implicit")
        comp = hosmc.SuperTwisting(lam=lam, alpha=alpha, beta=beta, discretization="implicit_compensated")
        c = random_context(rng)
        v, s_prev, c_prev = rng.uniform(-5, 5), rng.uniform(-1, 1), rng.uniform(-5, 5)
        n = len(imp.INFO_NAMES)
        u_i, new_i, _, _, _ = call(step, imp.pack(), np.array([v, s_prev, c_prev, 1.0]), c, n)
        u_c, new_c, info, _, _ = call(step, comp.pack(), np.array([v, s_prev, c_prev, 1.0]), c, n)
        s = c["xd"] - c["r1"] + lam * (c["x"] - c["r0"])
        mu_hat = (s - s_prev) / c["dt"] - c_prev
        assert info[4] == pytest.approx(mu_hat, rel=1e-12, abs=1e-9)
        assert u_c == pytest.approx(u_i - mu_hat / c["Gn"], rel=1e-10, abs=1e-9)
        assert new_c[0] == new_i[0] and new_c[1] == s and new_c[3] == 1.0  # v as the implicit law's
        assert new_c[2] == pytest.approx(new_i[2] - mu_hat, rel=1e-12, abs=1e-9)
        u_0, *_ = call(step, comp.pack(), np.array([v, s_prev, c_prev, 0.0]), c, n)  # not primed
        assert u_0 == u_i
