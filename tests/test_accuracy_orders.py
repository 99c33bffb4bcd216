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
    (NestedHOSM3(), lambda r: r["e"], "sigma", 3.0),
    (NestedHOSM3(), lambda r: r["e_dot"], "sigma'", 2.0),
    (QuasiContinuousHOSM3(), lambda r: r["e"], "sigma", 3.0),
    (QuasiContinuousHOSM3(), lambda r: r["e_dot"], "sigma'", 2.0),
]


@pytest.mark.parametrize(("ctrl", "signal", "what", "theory"), CASES, ids=lambda v: getattr(v, "NAME", None))
def test_accuracy_order(ctrl, signal, what, theory):
    got = slope(ctrl, signal)
    print(f"{ctrl.LABEL}: |{what}| ~ tau^{got:.2f} over tau in [{TAUS[0]:g}, {TAUS[-1]:g}] s (theory {theory:g})")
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
