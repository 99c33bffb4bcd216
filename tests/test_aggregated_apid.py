"""APID-TOSMC on the aggregated surface (hosmc's extension): the surfaces and the virtual channel against a
re-statement, the paper's closed-loop identity on that channel, and the crane reaching S = 0."""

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
from hosmc.controllers.aggregated_apid import EXTENSION_LABEL, AggregatedAPIDTOSMC, aggregated_apid_step
from hosmc.controllers.apid_tosmc import APIDTOSMC, singular_term
from hosmc.results import Status
from hosmc.validation import InputError, ParameterError


@pytest.fixture(scope="module")
def plant():  # noqa: ANN201
    return hosmc.overhead_crane()


@pytest.fixture(scope="module")
def kernel():  # noqa: ANN201
    return _jit.njit(aggregated_apid_step)


def test_labelled_as_hosmcs_extension() -> None:
    assert "hosmc's extension, not the paper's" in EXTENSION_LABEL
    assert "extension" in AggregatedAPIDTOSMC.LABEL and AggregatedAPIDTOSMC.RECONSTRUCTION
    assert AggregatedAPIDTOSMC.NAME == "aggregated_apid_tosmc"


def test_fields_extend_the_scalar_law_in_its_order() -> None:
    names = [f.name for f in dataclasses.fields(AggregatedAPIDTOSMC)]
    assert names[: len(dataclasses.fields(APIDTOSMC))] == [f.name for f in dataclasses.fields(APIDTOSMC)]
    assert names[-3:] == ["c1", "c2", "alpha"]
    law = AggregatedAPIDTOSMC(c1=0.5)
    np.testing.assert_array_equal(law.pack()[: len(APIDTOSMC().pack())], APIDTOSMC().pack())
    np.testing.assert_array_equal(law.initial_state(), np.concatenate([[0.0], APIDTOSMC().initial_state()]))


def test_validation_and_plant_check(plant) -> None:  # noqa: ANN001
    with pytest.raises(ParameterError, match="alpha"):
        AggregatedAPIDTOSMC(alpha=0.0)
    with pytest.raises(ParameterError, match="c2"):
        AggregatedAPIDTOSMC(c2=-1.0)
    with pytest.raises(ParameterError, match="k_d_hat0"):
        AggregatedAPIDTOSMC(k_d_hat0=0.0)  # the scalar law's own check
    AggregatedAPIDTOSMC().check_plant(plant)

    class ThreeAxes:
        n, m, name = 3, 1, "three_axes"

    with pytest.raises(InputError, match="written for a plant with 2 axes and 1 input; plant 'three_axes'"):
        AggregatedAPIDTOSMC().check_plant(ThreeAxes())


def test_time_scaling_extends_the_scalar_rule() -> None:
    law = AggregatedAPIDTOSMC(c1=0.7, c2=8.0, alpha=-2.0)
    fast = law.time_scaled(3.0)
    assert (fast.c1, fast.c2, fast.alpha) == pytest.approx((2.1, 24.0, -2.0), rel=1e-15)
    base = APIDTOSMC().time_scaled(3.0)
    assert all(getattr(fast, f.name) == getattr(base, f.name) for f in dataclasses.fields(APIDTOSMC))


@pytest.mark.parametrize("disc", ["explicit", "implicit"])
def test_kernel_against_restatement(plant, kernel, disc) -> None:  # noqa: ANN001
    """At random states: S, s1, s2, sigma as written; P_hat = k_d S + k_p sigma + k_i z_I; and, with the control
    applied to the nominal plant, the paper's closed loop on the channel,
    s''' = -k2 s' - k3 xi - s'' P_hat - k1 s s' R(s'') (reconstruction §2.1.5), xi the law's sign."""
    law = AggregatedAPIDTOSMC(c1=0.8, c2=6.0, alpha=-2.0, k3=20.0, discretization=disc)
    p = law
    rng = np.random.default_rng(5)
    dt = 1e-3
    for _ in range(40):
        q = rng.normal(scale=[1.0, 0.2])
        qd = rng.normal(scale=[0.5, 0.3])
        R = rng.normal(scale=0.2, size=(2, 3))
        F, G = plant.evaluate(0.0, q, qd, nominal=True)
        state0 = law.initial_state()
        state0[0] = rng.normal(scale=0.5)  # sigma
        state0[1:4] = rng.normal(scale=0.3, size=3)  # z_I, s, s'
        state0[4:7] += rng.normal(scale=0.5, size=3)  # the gains away from their initial values
        outs = []
        for fn in (aggregated_apid_step, kernel):
            state = state0.copy()
            u = np.zeros(1)
            info = np.zeros(len(law.INFO_NAMES))
            assert fn(law.pack(), state, 0.0, dt, q, qd, R, F, G, np.zeros(1), u, info) == 0.0
            outs.append((u[0], state, info))
        (u_py, st_py, info_py), (u_jit, st_jit, info_jit) = outs
        assert u_py == u_jit and np.array_equal(st_py, st_jit) and np.array_equal(info_py, info_jit)
        sig = dict(zip(law.INFO_NAMES, info_py, strict=True))

        e, e_d = q - R[:, 0], qd - R[:, 1]
        s1 = p.c1 * e[0] + e_d[0]
        s2 = p.c2 * e[1] + e_d[1]
        S = p.alpha * s1 + s2
        sigma, z_I, s, s_d, k_p, k_i, k_d = state0[:7]
        assert (sig["s1"], sig["s2"], sig["S"], sig["sigma"]) == pytest.approx((s1, s2, S, sigma), rel=1e-12)
        assert st_py[0] == pytest.approx(sigma + dt * S, rel=1e-12)
        P_hat = k_d * S + k_p * sigma + k_i * z_I
        assert sig["P_hat"] == pytest.approx(P_hat, rel=1e-12)
        s_dd = P_hat - p.beta2 * s_d - p.beta1 * s
        assert sig["s_ddot"] == pytest.approx(s_dd, rel=1e-12, abs=1e-14)

        # the channel's acceleration from the plant itself: S' = alpha (c1 e1' + e1'') + c2 e2' + e2''
        e_dd = F + G[:, 0] * u_py - R[:, 2]
        S_d = p.alpha * (p.c1 * e_d[0] + e_dd[0]) + p.c2 * e_d[1] + e_dd[1]
        s_ddd = (k_d * S_d + k_p * S + k_i * sigma) - p.beta2 * s_dd - p.beta1 * s_d
        rest = -p.k2 * s_d - s_dd * P_hat - p.k1 * s * s_d * singular_term(s_dd, p.eps, 2.0)
        xi = (rest - s_ddd) / p.k3
        if disc == "explicit":
            assert xi == pytest.approx(math.copysign(1.0, s_dd), abs=1e-8)
        else:
            assert -1.0 - 1e-8 <= xi <= 1.0 + 1e-8
            if abs(xi) < 1.0 - 1e-6:  # inside the band: the prediction lands on s''_{k+1} = 0
                assert s_dd + dt * (rest - p.k3 * xi) == pytest.approx(0.0, abs=1e-9)


def test_vanishing_channel_gain_gives_a_non_finite_control(kernel) -> None:  # noqa: ANN001
    law = AggregatedAPIDTOSMC()
    F = np.array([0.1, -0.2])
    G = np.array([[1.0], [-law.alpha * 1.0]])  # alpha b1 + b2 = 0
    u = np.zeros(1)
    kernel(law.pack(), law.initial_state(), 0.0, 1e-3, np.array([0.1, 0.05]), np.array([0.0, 0.1]),
           np.zeros((2, 3)), F, G, np.zeros(1), u, np.zeros(len(law.INFO_NAMES)))  # fmt: skip
    assert not math.isfinite(u[0])


def test_crane_reaches_the_aggregated_surface(plant) -> None:  # noqa: ANN001
    """The crane 2 m from its target at rest, the scalar law's defaults (the paper's gains) and the aggregated
    gains of OpenSMC's crane benchmark: S reaches 0 and the trolley and the swing settle."""
    reach = {}
    # the explicit third-order law keeps a chattering band on s'' (about 0.1 in S here), the implicit one not
    for disc, tol in (("explicit", 5e-2), ("implicit", 1e-3)):
        law = AggregatedAPIDTOSMC(discretization=disc)
        res = hosmc.simulate(plant, law, x0=((-2.0, 0.0), (0.0, 0.0)), T=15.0, Ts=1e-3)
        assert res.status is Status.OK
        t, q, S = res.t, res["q"], res["ctrl.S"]
        band = np.abs(S) >= tol * abs(S[0])
        assert not band[-1]
        reach[disc] = t[np.nonzero(band)[0][-1] + 1]  # from here on |S| < tol |S(0)|
        late = t >= 12.0
        assert np.max(np.abs(q[late, 0])) < 2e-3 and np.max(np.abs(q[late, 1])) < 2e-3
        if disc == "implicit":
            assert np.max(np.abs(S[late])) < 1e-5 * abs(S[0])  # no chattering band left
    assert reach["explicit"] < 3.0 and reach["implicit"] < 3.0


def test_the_loop_runs_the_kernel_as_written(plant, kernel) -> None:  # noqa: ANN001
    """The loop's run and the plain loop of the tests (the kernel called directly, RK4 with u held) agree, and
    the registry knows the law; a plant of another shape is refused before the run."""
    assert get_controller("aggregated_apid_tosmc") is AggregatedAPIDTOSMC
    law = AggregatedAPIDTOSMC(discretization="implicit")
    res = hosmc.simulate(plant, law, x0=((-2.0, 0.0), (0.0, 0.0)), T=1.0, Ts=1e-3)
    out = run_loop(plant, law, kernel, [-2.0, 0.0], 1.0, 1e-3)
    np.testing.assert_allclose(res["q"][:-1], out["q"], rtol=0.0, atol=1e-10)
    np.testing.assert_allclose(res["ctrl.S"][:-1], out["info"][:, 0], rtol=0.0, atol=1e-9)
    with pytest.raises(InputError, match="written for a plant with 2 axes and 1 input; plant 'two_link_arm'"):
        hosmc.simulate(hosmc.two_link_arm(), law, x0=((0, 0), (0, 0)), T=0.01, Ts=1e-3)
    with pytest.raises(AttributeError, match="has no scalar step"):
        AggregatedAPIDTOSMC.step  # noqa: B018 - the scalar law's step is not this law's


def test_runs_on_the_cart_pole_shape() -> None:
    """The law needs only two axes and one input: on the (unstable) cart-pole it is accepted, and the channel
    gain it divides by is alpha b1 + b2 of that plant."""
    plant = hosmc.cart_pole()
    law = AggregatedAPIDTOSMC()
    law.check_plant(plant)
    F, G = plant.evaluate(0.0, [0.0, 0.1], [0.0, 0.0], nominal=True)
    info = np.zeros(len(law.INFO_NAMES))
    u = np.zeros(1)
    aggregated_apid_step(law.pack(), law.initial_state(), 0.0, 1e-3, np.array([0.0, 0.1]), np.zeros(2),
                         np.zeros((2, 3)), F, G, np.zeros(1), u, info)  # fmt: skip
    r_eq = info[law.INFO_NAMES.index("r_eq")]
    k_d = law.k_d_hat0
    den = k_d * (law.alpha * G[0, 0] + G[1, 0])
    S = info[0]
    F_S = law.alpha * F[0] + law.c2 * 0.0 + F[1]
    # Eq. (8) on the channel at rest with s = s' = 0, z_I = 0, sigma = 0
    s_dd = k_d * S
    assert r_eq == pytest.approx((law.beta2 * s_dd - k_d * F_S - law.k_p_hat0 * S) / den, rel=1e-12)


PLAIN = """
import json, sys
sys.path.insert(0, {tests!r})
import hosmc
from hosmc.controllers.aggregated_apid import AggregatedAPIDTOSMC
law = AggregatedAPIDTOSMC(discretization={disc!r})
r = hosmc.simulate(hosmc.overhead_crane(), law, x0=((-2.0, 0.0), (0.0, 0.0)), T=0.1, Ts=1e-3)
print(json.dumps([r["q"].tolist(), r["u"].tolist(), r["ctrl.S"].tolist(), r["ctrl.k_d_hat"].tolist()]))
"""


@pytest.mark.parametrize("disc", ["explicit", "implicit"])
def test_plain_python_gives_the_compiled_bits(plant, disc) -> None:  # noqa: ANN001
    env = {**os.environ, "HOSMC_DISABLE_JIT": "1", "PYTHONPATH": str(Path(hosmc.__file__).parents[1])}
    code = PLAIN.format(tests=str(Path(__file__).parent), disc=disc)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    q, u, S, k_d = json.loads(out.stdout.strip().splitlines()[-1])
    res = hosmc.simulate(plant, AggregatedAPIDTOSMC(discretization=disc), x0=((-2.0, 0.0), (0.0, 0.0)), T=0.1,
                         Ts=1e-3)  # fmt: skip
    assert np.array_equal(np.array(q), res["q"]) and np.array_equal(np.array(u), res["u"])
    assert np.array_equal(np.array(S), res["ctrl.S"]) and np.array_equal(np.array(k_d), res["ctrl.k_d_hat"])
