"""The LQR-surface sliding-mode law: the design (CARE, linearisation, stability on the surface), the kernel
against a plain re-statement, and the closed loop on a cart-pole regulated from an offset."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _underactuated_helpers import run_loop

import hosmc
from hosmc import _jit
from hosmc.controllers import get_controller
from hosmc.controllers.lqr_surface import LQRSurfaceSMC, linearize, lqr_design, lqr_smc_step, lqr_surface
from hosmc.controllers.underactuated import trial_ua_step
from hosmc.results import Status
from hosmc.validation import InputError, ParameterError

Q_CP = [1.0, 10.0, 1.0, 1.0]
R_CP = 0.1


@pytest.fixture(scope="module")
def plant():  # noqa: ANN201
    return hosmc.cart_pole()


def cart_pole_linear(p: hosmc.CartPoleParams) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of :mod:`hosmc.cart_pole` at the upright equilibrium, by hand: with
    ``M0 = [[mc + m, -m l], [-m l, 4/3 m l^2]]`` the linear terms of ``h`` are ``(b_c x', -m g l theta + b_p theta')``,
    so ``q'' = M0^-1 ((0, m g l theta) - (b_c x', b_p theta') + (u, 0))``."""
    M0 = np.array([[p.mc + p.m, -p.m * p.l], [-p.m * p.l, 4.0 / 3.0 * p.m * p.l * p.l]])
    Minv = np.linalg.inv(M0)
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2:, 1] = Minv @ np.array([0.0, p.m * p.g * p.l])
    A[2:, 2:] = -Minv @ np.diag([p.b_c, p.b_p])
    B = np.zeros((4, 1))
    B[2:, 0] = Minv @ np.array([1.0, 0.0])
    return A, B


@pytest.fixture(scope="module")
def kernel():  # noqa: ANN201
    return _jit.njit(lqr_smc_step)


# -- design ----------------------------------------------------------------------------------------------------
def test_linearisation_matches_the_hand_derived_one() -> None:
    rough = hosmc.cart_pole(b_c=0.3, b_p=0.02)  # friction: the velocity columns of dF too
    A, B = linearize(rough)
    A0, B0 = cart_pole_linear(rough.nominal)
    assert A0[2, 2] != 0.0 and A0[3, 3] != 0.0
    np.testing.assert_allclose(A, A0, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(B, B0, rtol=1e-12, atol=0.0)


def test_care_solution_and_the_stability_it_promises(plant) -> None:  # noqa: ANN001
    d = lqr_design(plant, Q=Q_CP, R=R_CP)
    A, B, P, Q, R = d.A, d.B, d.P, d.Q, d.R
    residual = A.T @ P + P @ A - P @ B @ B.T @ P / R + Q
    assert np.max(np.abs(residual)) < 1e-9 * np.max(np.abs(P))
    assert np.all(np.linalg.eigvalsh(P) > 0.0)
    np.testing.assert_allclose(d.K, (B.T @ P).ravel() / R, rtol=1e-14)
    Acl = A - B @ d.K.reshape(1, -1)
    assert np.all(np.linalg.eigvals(Acl).real < 0.0)  # the LQR closes a stable loop
    # the motion on s = K x = 0: x' = (I - B (K B)^-1 K) A x; V = x^T P x decreases as -x^T Q x there
    K = d.K.reshape(1, -1)
    Aeq = (np.eye(4) - B @ K / (K @ B)[0, 0]) @ A
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = rng.normal(size=4)
        x -= (K @ x)[0] / (K @ K.T)[0, 0] * K.ravel()  # onto the surface
        assert abs((K @ x)[0]) < 1e-12
        V_dot = 2.0 * x @ P @ (Aeq @ x)
        assert V_dot == pytest.approx(-x @ Q @ x, rel=1e-9)
        assert abs((K @ Aeq @ x)[0]) < 1e-9  # the motion stays on the surface
    assert d.sliding_poles.shape == (3,) and np.all(d.sliding_poles.real < 0.0)
    assert (K @ B)[0, 0] > 0.0  # the input enters s' at the equilibrium


def test_analytic_linearisation_gives_the_same_surface(plant) -> None:  # noqa: ANN001
    A0, B0 = cart_pole_linear(plant.nominal)
    law_num = lqr_surface(plant, Q=Q_CP, R=R_CP)
    law_ana = lqr_surface(plant, Q=Q_CP, R=R_CP, A=A0, B=B0)
    np.testing.assert_allclose(law_num.coefficients, law_ana.coefficients, rtol=1e-6)
    K = lqr_design(plant, Q=Q_CP, R=R_CP).K
    assert law_num.surface(2) == pytest.approx(K, rel=1e-15)
    assert law_num.c3 == 0.0 and law_num.d3 == 0.0


def test_design_refuses_bad_input(plant) -> None:  # noqa: ANN001
    with pytest.raises(InputError, match="not an equilibrium"):
        lqr_design(plant, q_eq=[0.0, 0.3])
    with pytest.raises(InputError, match="parameter .Q. must be a symmetric"):
        lqr_design(plant, Q=[1.0, 1.0])
    with pytest.raises(InputError, match="positive semi-definite"):
        lqr_design(plant, Q=[1.0, -1.0, 1.0, 1.0])
    with pytest.raises(ParameterError, match="R"):
        lqr_design(plant, R=0.0)
    with pytest.raises(InputError, match="come from the design"):
        lqr_surface(plant, c1=1.0)


def test_design_without_scipy_says_how_to_install_it(plant, monkeypatch) -> None:  # noqa: ANN001
    monkeypatch.setitem(sys.modules, "scipy.linalg", None)
    with pytest.raises(ModuleNotFoundError, match=r"hosmc\[stats\]") as err:
        lqr_design(plant)
    assert err.value.name == "scipy"


def test_check_plant(plant) -> None:  # noqa: ANN001
    law = lqr_surface(plant, Q=Q_CP, R=R_CP)
    law.check_plant(plant)
    with pytest.raises(ParameterError, match="c3"):
        dataclasses.replace(law, c3=1.0).check_plant(plant)
    with pytest.raises(InputError, match="velocity coefficient"):
        dataclasses.replace(law, d1=0.0, d2=0.0).check_plant(plant)

    class TwoInputs:
        n, m, name = 2, 2, "two_inputs"

    with pytest.raises(InputError, match="one input; plant 'two_inputs' has 2 axes and 2 inputs"):
        law.check_plant(TwoInputs())


# -- kernel against a re-statement ---------------------------------------------------------------------------
def _restated(law: LQRSurfaceSMC, state, dt, q, qd, R, F, G):  # noqa: ANN001, ANN202
    """``(u, v_next)`` of the module docstring's equations, written out again."""
    n = q.size
    c = law.surface(n)
    x = np.concatenate([q - R[:, 0], qd - R[:, 1]])
    s = c @ x
    a = c[:n] @ (qd - R[:, 1]) + c[n:] @ (F - R[:, 2])
    b = c[n:] @ G[:, 0]
    v = state[0]
    sg = math.copysign(1.0, s) if s != 0.0 else 0.0
    if law.reaching == "super_twisting" and law.discretization == "explicit":
        return (-a - law.alpha * math.sqrt(abs(s)) * sg + v) / b, v - dt * law.beta * sg, s, a, b
    if law.reaching == "smc":
        if law.discretization == "explicit":
            xi = sg
        else:
            xi = min(1.0, max(-1.0, (s - dt * law.k_s * s) / (dt * law.K)))
        return (-a - law.K * xi - law.k_s * s) / b, v, s, a, b
    return None, None, s, a, b  # implicit super-twisting: checked through its defining relation


@pytest.mark.parametrize("reaching,disc", [("super_twisting", "explicit"), ("super_twisting", "implicit"),
                                           ("smc", "explicit"), ("smc", "implicit")])  # fmt: skip
def test_kernel_against_restatement(plant, kernel, reaching, disc) -> None:  # noqa: ANN001
    law = lqr_surface(plant, Q=Q_CP, R=R_CP, reaching=reaching, discretization=disc, K=3.0, k_s=0.5)
    rng = np.random.default_rng(11)
    dt = 1e-3
    for _ in range(50):
        q = rng.normal(scale=[0.5, 0.3])
        qd = rng.normal(scale=[0.5, 0.5])
        R = np.column_stack([rng.normal(scale=0.3, size=2), rng.normal(scale=0.1, size=2),
                             rng.normal(scale=0.1, size=2)])  # fmt: skip
        F, G = plant.evaluate(0.0, q, qd, nominal=True)
        # a small s now and then, so the implicit laws are met inside their band too
        if rng.random() < 0.3:
            c = law.surface(2)
            q[0] -= (c @ np.concatenate([q - R[:, 0], qd - R[:, 1]])) / c[0] * (1.0 - 1e-6)
        state0 = np.array([rng.normal(scale=0.2), 0.0, 0.0, 0.0])
        u_exp, v_exp, s, a, b = _restated(law, state0, dt, q, qd, R, F, G)
        outs = []
        for fn in (lqr_smc_step, kernel):
            state = state0.copy()
            u = np.zeros(1)
            info = np.zeros(len(law.INFO_NAMES))
            assert fn(law.pack(), state, 0.0, dt, q, qd, R, F, G, np.zeros(1), u, info) == 0.0
            outs.append((u[0], state.copy(), info.copy()))
        (u_py, st_py, info_py), (u_jit, st_jit, info_jit) = outs
        assert u_py == u_jit and np.array_equal(st_py, st_jit) and np.array_equal(info_py, info_jit)
        assert info_py[0] == pytest.approx(s, rel=1e-12, abs=1e-12)  # s cancels when placed near 0
        assert info_py[5] == pytest.approx(b, rel=1e-12)
        assert info_py[2] == pytest.approx(-a / b, rel=1e-12, abs=1e-12)
        assert info_py[2] + info_py[3] == pytest.approx(u_py, rel=1e-12, abs=1e-12)
        if u_exp is not None:
            assert u_py == pytest.approx(u_exp, rel=1e-10, abs=1e-10)
            if reaching == "super_twisting":
                assert st_py[0] == pytest.approx(v_exp, rel=1e-12, abs=1e-15)
        else:
            # implicit super-twisting: s_{k+1} = s_k + dt s'_cmd with s'_cmd = a + b u must solve
            # s_{k+1} = s_k + dt (-alpha |s_{k+1}|^(1/2) xi + v_{k+1}), v_{k+1} = v_k - dt beta xi, xi in Sgn(s_{k+1})
            s_next = s + dt * (a + b * u_py)
            v_next = st_py[0]
            xi = (state0[0] - v_next) / (dt * law.beta)
            assert -1.0 - 1e-9 <= xi <= 1.0 + 1e-9
            if abs(s_next) > 1e-12:
                assert xi == pytest.approx(math.copysign(1.0, s_next), abs=1e-9)
            rhs = s + dt * (-law.alpha * math.sqrt(abs(s_next)) * xi + v_next)
            assert s_next == pytest.approx(rhs, rel=1e-9, abs=1e-12)


def test_vanishing_input_gain_gives_a_non_finite_control(plant, kernel) -> None:  # noqa: ANN001
    """At theta = 90 degrees the pole's row of G vanishes, and so does b if the surface has no cart-velocity
    term: the compiled kernel must return a non-finite u (the loop stops the run), never a clipped one."""
    law = dataclasses.replace(lqr_surface(plant, Q=Q_CP, R=R_CP), d1=0.0)
    q = np.array([0.1, 0.5 * math.pi])
    qd = np.array([0.2, 0.1])
    F, G = plant.evaluate(0.0, q, qd, nominal=True)
    assert abs(G[1, 0]) < 1e-12
    G[1, 0] = 0.0
    u = np.zeros(1)
    kernel(law.pack(), law.initial_state(), 0.0, 1e-3, q, qd, np.zeros((2, 3)), F, G, np.zeros(1), u,
           np.zeros(len(law.INFO_NAMES)))  # fmt: skip
    assert not math.isfinite(u[0])


# -- registration and the loop -----------------------------------------------------------------------------
def test_registered_and_refused_where_it_does_not_fit(plant) -> None:  # noqa: ANN001
    law = lqr_surface(plant, Q=Q_CP, R=R_CP)
    assert get_controller("lqr_smc") is LQRSurfaceSMC
    trial_ua_step(LQRSurfaceSMC, law)  # the designed law's step within its declared arrays
    with pytest.raises(InputError, match="1 to 3 axes and one input; plant 'two_link_arm'"):
        hosmc.simulate(hosmc.two_link_arm(), law, x0=((0, 0), (0, 0)), T=0.01, Ts=1e-3)
    with pytest.raises(TypeError):
        LQRSurfaceSMC()  # no surface without a design


# -- closed loop on the cart-pole ----------------------------------------------------------------------------
@pytest.mark.parametrize("reaching,extra", [("super_twisting", {}), ("super_twisting", {"discretization": "implicit"}),
                                            ("smc", {"K": 5.0, "k_s": 2.0}),
                                            ("smc", {"K": 5.0, "k_s": 2.0, "discretization": "implicit"})])  # fmt: skip
def test_cart_pole_regulated_from_an_offset(plant, reaching, extra) -> None:  # noqa: ANN001
    """Cart at 0.5 m, pole at 0.2 rad, at rest: s reaches 0, both axes converge, the cart stays on its rail."""
    law = lqr_surface(plant, Q=Q_CP, R=R_CP, reaching=reaching, **extra)
    T = 12.0
    res = hosmc.simulate(plant, law, x0=((0.5, 0.2), (0.0, 0.0)), T=T, Ts=1e-3)
    assert res.status is Status.OK  # the rail is the plant's valid region: leaving it stops the run
    q, s, t = res["q"], res["ctrl.s"], res.t
    assert np.max(np.abs(q[:, 0])) < plant.params.x_max
    off = np.abs(s) >= 1e-3 * abs(s[0])
    assert not off[-1]
    t_reach = t[np.nonzero(off)[0][-1] + 1]  # from here on |s| < 1e-3 |s(0)|
    assert t_reach < 4.0
    late = t >= T - 2.0
    assert np.max(np.abs(q[late, 0])) < 0.01 and np.max(np.abs(q[late, 1])) < 0.005


def test_implicit_reaching_removes_the_chattering_band(plant) -> None:  # noqa: ANN001
    """First-order reaching: explicit sampling leaves |s| up to dt K on the surface, the implicit one nearly 0."""
    dt, K = 1e-3, 5.0
    band = {}
    for disc in ("explicit", "implicit"):
        law = lqr_surface(plant, Q=Q_CP, R=R_CP, reaching="smc", K=K, k_s=2.0, discretization=disc)
        res = hosmc.simulate(plant, law, x0=((0.5, 0.2), (0.0, 0.0)), T=4.0, Ts=dt)
        assert res.status is Status.OK
        band[disc] = np.max(np.abs(res["ctrl.s"][res.t >= 2.0]))
    assert 0.1 * dt * K < band["explicit"] <= 1.1 * dt * K
    assert band["implicit"] < 1e-3 * dt * K


def test_the_reaching_law_rejects_a_model_error() -> None:
    """A pole 50 % heavier than the model and unknown cart and joint friction: super-twisting still holds s at 0
    and brings cart and pole to rest; without its switching term (first order, K = 0) s stays away from 0."""
    nominal = hosmc.CartPoleParams()
    wrong = hosmc.cart_pole(params=dataclasses.replace(nominal, m=0.15, b_c=0.2, b_p=0.002), nominal=nominal)
    runs = {}
    for name, gains in (("st", {}), ("linear", {"reaching": "smc", "K": 0.0, "k_s": 2.0})):
        law = lqr_surface(wrong, Q=Q_CP, R=R_CP, **gains)
        res = hosmc.simulate(wrong, law, x0=((0.5, 0.2), (0.0, 0.0)), T=12.0, Ts=1e-3)
        assert res.status is Status.OK
        runs[name] = res
    st, lin = runs["st"], runs["linear"]
    s0 = abs(st["ctrl.s"][0])
    assert np.max(np.abs(st["ctrl.s"][st.t >= 4.0])) < 1e-5 * s0
    assert np.max(np.abs(st["q"][st.t >= 10.0, 0])) < 0.01 and np.max(np.abs(st["q"][st.t >= 10.0, 1])) < 0.005
    assert np.max(np.abs(lin["ctrl.s"][(lin.t >= 2.0) & (lin.t < 5.0)])) > 1e-2 * s0


def test_the_loop_runs_the_kernel_as_written(plant, kernel) -> None:  # noqa: ANN001
    """The loop's run and the plain loop of the tests (the kernel called directly, RK4 with u held) agree."""
    law = lqr_surface(plant, Q=Q_CP, R=R_CP)
    res = hosmc.simulate(plant, law, x0=((0.5, 0.2), (0.0, 0.0)), T=1.0, Ts=1e-3)
    out = run_loop(plant, law, kernel, [0.5, 0.2], 1.0, 1e-3)
    np.testing.assert_allclose(res["q"][:-1], out["q"], rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(res["u"][:-1, 0], out["u"], rtol=0.0, atol=1e-9)


# -- three axes: the layout's third coefficients ------------------------------------------------------------
def test_double_pendulum_on_a_cart_uses_the_third_coefficients() -> None:
    """The double inverted pendulum on a cart (n = 3, one force): the design fills c1..c3, d1..d3, the kernel
    matches the re-statement, and the loop brings s to 0 and cart and links upright, on the rail, the links
    decaying at the designed rate of the motion on the surface."""
    dip = hosmc.double_pendulum_cart()
    Q, R = [1.0, 10.0, 10.0, 1.0, 1.0, 1.0], 0.1
    law = lqr_surface(dip, Q=Q, R=R, alpha=30.0, beta=100.0, discretization="implicit")
    assert all(v != 0.0 for v in law.coefficients)
    rng = np.random.default_rng(2)
    for reaching in ("super_twisting", "smc"):
        probe = dataclasses.replace(law, reaching=reaching, discretization="explicit")
        for _ in range(10):
            q, qd = rng.normal(scale=[0.3, 0.1, 0.1]), rng.normal(scale=0.2, size=3)
            F, G = dip.evaluate(0.0, q, qd, nominal=True)
            R3 = np.zeros((3, 3))
            state = np.array([rng.normal(), 0.0, 0.0, 0.0])
            u_exp, v_exp, s, _, _ = _restated(probe, state, 1e-3, q, qd, R3, F, G)
            u, info = np.zeros(1), np.zeros(len(law.INFO_NAMES))
            lqr_smc_step(probe.pack(), state, 0.0, 1e-3, q, qd, R3, F, G, np.zeros(1), u, info)
            assert info[0] == pytest.approx(s, rel=1e-12) and u[0] == pytest.approx(u_exp, rel=1e-10, abs=1e-10)
            assert state[0] == pytest.approx(v_exp, rel=1e-12)
    res = hosmc.simulate(dip, law, x0=((0.3, 0.05, -0.05), (0.0, 0.0, 0.0)), T=15.0, Ts=1e-3)
    assert res.status is Status.OK
    s, t, q = res["ctrl.s"], res.t, res["q"]
    assert np.max(np.abs(q[:, 0])) < dip.params.x_max
    off = np.abs(s) >= 1e-3 * abs(s[0])
    assert not off[-1] and t[np.nonzero(off)[0][-1] + 1] < 2.0
    slow = np.max(lqr_design(dip, Q=Q, R=R).sliding_poles.real)
    early, late = np.max(np.abs(q[(t >= 5.0) & (t < 7.0)])), np.max(np.abs(q[t >= 13.0]))
    assert late < 3.0 * math.exp(8.0 * slow) * early
    assert np.max(np.abs(q[t >= 13.0, 0])) < 0.02 and np.max(np.abs(q[t >= 13.0, 1:])) < 5e-3


PLAIN = """
import json, sys
sys.path.insert(0, {tests!r})
import hosmc
from hosmc.controllers.lqr_surface import LQRSurfaceSMC
law = LQRSurfaceSMC(**{fields!r})
r = hosmc.simulate(hosmc.cart_pole(), law, x0=((0.5, 0.2), (0.0, 0.0)), T=0.1, Ts=1e-3)
print(json.dumps([r["q"].tolist(), r["u"].tolist(), r["ctrl.s"].tolist()]))
"""


@pytest.mark.parametrize("reaching", ["super_twisting", "smc"])
def test_plain_python_gives_the_compiled_bits(plant, reaching) -> None:  # noqa: ANN001
    law = lqr_surface(plant, Q=Q_CP, R=R_CP, reaching=reaching, discretization="implicit")
    env = {**os.environ, "HOSMC_DISABLE_JIT": "1", "PYTHONPATH": str(Path(hosmc.__file__).parents[1])}
    code = PLAIN.format(tests=str(Path(__file__).parent), fields=dataclasses.asdict(law))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    q, u, s = json.loads(out.stdout.strip().splitlines()[-1])
    res = hosmc.simulate(plant, law, x0=((0.5, 0.2), (0.0, 0.0)), T=0.1, Ts=1e-3)
    assert np.array_equal(np.array(q), res["q"]) and np.array_equal(np.array(u), res["u"])
    assert np.array_equal(np.array(s), res["ctrl.s"])
