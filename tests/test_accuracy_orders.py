"""Sliding accuracy against the sample period: Levant's accuracy orders, fitted as log-log slopes.

An r-th order sliding mode kept by a controller sampled with period ``tau`` gives
``|sigma| ~ tau^r, |sigma'| ~ tau^(r-1)`` (Levant 1993; 2003, Theorem 3). Each controller here tracks
``x_d = 0.1 sin t`` on the inverted pendulum with a smooth acceleration disturbance ``rho = sin(pi t / 2)``;
the error after the transient (t > 5 s) is measured at five sample periods spanning 1.3 decades, and the
slope of ``log max|.|`` against ``log tau`` is compared with the theory. Run with ``-s`` to see the slopes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import hosmc
from hosmc.controllers.levant_hosm import NestedHOSM3, QuasiContinuousHOSM3

TAUS = [1e-4, 2e-4, 5e-4, 1e-3, 2e-3]
PLANT = hosmc.inverted_pendulum()


def late_max(ctrl, Ts: float, signal) -> float:
    r = hosmc.simulate(
        PLANT, ctrl, x0=(0.1, 0.0), T=10.0, Ts=Ts, reference=hosmc.sine(0.1, 1.0), rho=hosmc.sine(1.0, math.pi / 2)
    )
    assert r.ok, r.status_line()
    late = r.t > 5.0
    return float(np.max(np.abs(signal(r)[late])))


def slope(ctrl, signal) -> float:
    errs = [late_max(ctrl, Ts, signal) for Ts in TAUS]
    return float(np.polyfit(np.log(TAUS), np.log(errs), 1)[0])


def s_of(lam):
    return lambda r: r["e_dot"] + lam * r["e"]


CASES = [
    # (controller, what is measured, its name, theory)
    (hosmc.SMC(), s_of(10.0), "s", 1.0),
    (hosmc.SuperTwisting(), s_of(10.0), "s", 2.0),
    (hosmc.SMC(discretization="implicit"), s_of(10.0), "s", 1.0),
    # measured, not the theory: inside its band the implicit super-twisting step lands its *nominal* prediction
    # on s = 0 (a dead-beat command -s_k / Ts), which discards v's estimate of the disturbance; the unknown
    # rho then leaves |s| ~ Ts |rho| (docs/implicit.md). The test pins that first order so a change shows.
    (hosmc.SuperTwisting(discretization="implicit"), s_of(10.0), "s", 1.0),
    # with the last sample's disturbance compensated, the implicit step keeps the explicit order
    (hosmc.SuperTwisting(discretization="implicit_compensated"), s_of(10.0), "s", 2.0),
    (NestedHOSM3(), lambda r: r["e"], "sigma", 3.0),
    (NestedHOSM3(), lambda r: r["e_dot"], "sigma'", 2.0),
    (QuasiContinuousHOSM3(), lambda r: r["e"], "sigma", 3.0),
    (QuasiContinuousHOSM3(), lambda r: r["e_dot"], "sigma'", 2.0),
]


@pytest.mark.parametrize(("ctrl", "signal", "what", "theory"), CASES, ids=lambda v: getattr(v, "NAME", None))
def test_accuracy_order(ctrl, signal, what, theory):
    got = slope(ctrl, signal)
    disc = getattr(ctrl, "discretization", "explicit")
    print(f"{ctrl.LABEL} ({disc}): |{what}| ~ tau^{got:.2f}, tau in [{TAUS[0]:g}, {TAUS[-1]:g}] s (theory {theory:g})")
    assert abs(got - theory) < 0.15, got


def test_three_sliding_control_integrates_a_bounded_switching_derivative():
    """``u_{k+1} = u_k + Ts v_k`` with ``|v_k| G_n(x_k) = alpha`` (nested law): u is continuous, only u' switches."""
    c = NestedHOSM3()
    Ts = 1e-3
    r = hosmc.simulate(PLANT, c, x0=(0.1, 0.0), T=2.0, Ts=Ts)
    v = r["ctrl.u_dot"]
    np.testing.assert_allclose(np.diff(r["u"]), Ts * v[:-1], rtol=1e-12, atol=1e-15)
    states = zip(r.t, r["x"], r["x_dot"], strict=True)
    G_n = np.array([PLANT.evaluate(t, x, xd, nominal=True)[1] for t, x, xd in states])
    np.testing.assert_allclose(np.abs(v) * G_n, c.alpha, rtol=1e-12)
    assert np.sum(np.diff(np.sign(v)) != 0) > 100  # it really is a sliding mode of u': v switches


# -- measurement noise ---------------------------------------------------------------------------------------------

EPS = [1e-4, 3e-4, 1e-3, 3e-3, 1e-2]  # sensor noise (rad, rad/s), two decades


def noisy_late_max(ctrl, eps: float) -> float:
    """max |s| after the transient with white measurement noise of standard deviation ``eps`` on x and x'."""
    r = hosmc.simulate(
        PLANT, ctrl, x0=(0.1, 0.0), T=10.0, Ts=1e-4, reference=hosmc.sine(0.1, 1.0), rho=hosmc.sine(1.0, math.pi / 2),
        sensor=hosmc.Sensor(sigma_x=eps, sigma_x_dot=eps), seed=1,
    )  # fmt: skip
    assert r.ok, r.status_line()
    late = r.t > 5.0
    return float(np.max(np.abs(s_of(10.0)(r)[late])))


@pytest.mark.parametrize("cls", [hosmc.SMC, hosmc.SuperTwisting], ids=lambda c: c.NAME)
def test_implicit_law_keeps_the_explicit_accuracy_under_measurement_noise(cls):
    """With noise dominating the sampling error (Ts = 1e-4 s), the implicit law's |s| follows the explicit one's
    at every noise level: the same slope in eps and the same magnitude (the same seed draws the same noise)."""
    expl = [noisy_late_max(cls(), e) for e in EPS]
    impl = [noisy_late_max(cls(discretization="implicit"), e) for e in EPS]
    k_e = float(np.polyfit(np.log(EPS), np.log(expl), 1)[0])
    k_i = float(np.polyfit(np.log(EPS), np.log(impl), 1)[0])
    print(f"{cls.LABEL}: |s| ~ eps^{k_e:.2f} explicit, eps^{k_i:.2f} implicit, eps in [{EPS[0]:g}, {EPS[-1]:g}]")
    assert k_e > 0.4 and abs(k_i - k_e) < 0.1  # noise really sets the accuracy, and the order is kept
    np.testing.assert_allclose(impl, expl, rtol=0.2)


def test_the_compensated_implicit_law_pays_for_its_order_under_noise():
    """Differencing the measurement amplifies noise by 1 / Ts: with noise, ``implicit_compensated`` is less
    accurate than the explicit law at every level (docs/implicit.md states the trade)."""
    expl = [noisy_late_max(hosmc.SuperTwisting(), e) for e in EPS[::2]]
    comp = [noisy_late_max(hosmc.SuperTwisting(discretization="implicit_compensated"), e) for e in EPS[::2]]
    print("max|s| explicit", [f"{v:.2e}" for v in expl], "compensated", [f"{v:.2e}" for v in comp])
    assert all(c > 2.0 * x for c, x in zip(comp, expl, strict=True))
