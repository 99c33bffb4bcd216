"""The first-order actuator lag: exact response, placement in the chain, and the no-lag path unchanged."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

import hosmc


@dataclass(frozen=True)
class MassParams:
    m: float = 2.0


def free_mass() -> hosmc.Plant:
    """``x'' = u / m``."""
    return hosmc.Plant("free_mass", lambda t, x, xd, p: 0.0, lambda t, x, xd, p: 1.0 / p.m, MassParams())


@pytest.mark.parametrize("n_sub", [1, 4])
def test_lagged_step_is_the_exact_first_order_response(n_sub):
    """A constant command u0 through a lag tau from rest: u_l = u0 (1 - e^(-t/tau)); the mass's velocity is
    its integral over m, u0/m (t - tau (1 - e^(-t/tau))), to RK4 accuracy; applied = u_l at the samples."""
    tau, u0, Ts = 0.05, 3.0, 1e-3
    r = hosmc.simulate(
        free_mass(), hosmc.OpenLoop(u0=u0), x0=(0.0, 0.0), T=0.5, Ts=Ts, n_sub=n_sub, actuator=hosmc.Actuator(lag=tau)
    )
    t = r.t
    np.testing.assert_allclose(r["u_applied"], u0 * (1.0 - np.exp(-t / tau)), rtol=1e-12, atol=1e-14)
    v = u0 / 2.0 * (t - tau * (1.0 - np.exp(-t / tau)))
    # RK4 integrates the lagged input as Simpson's rule: error ~ h^4 u0 / (2880 m tau^3) = 4e-12 here
    np.testing.assert_allclose(r["x_dot"], v, rtol=0, atol=2e-11 / n_sub**4)
    # held instead of lagged, the velocity would be u_applied(t_k) Ts summed: visibly different
    assert np.max(np.abs(np.cumsum(np.r_[0.0, r["u_applied"][:-1]]) * Ts / 2.0 - v)) > 1e-5


def test_faults_act_on_the_lag_output_and_saturation_before_it():
    """clip -> lag -> loss of effectiveness -> bias: a command of 100 clipped to 10, lagged, halved, plus 1."""
    tau = 0.02
    act = hosmc.Actuator(u_max=10.0, lag=tau, loe=0.5, loe_onset=0.0, bias=1.0, bias_onset=0.0)
    r = hosmc.simulate(free_mass(), hosmc.OpenLoop(u0=100.0), x0=(0.0, 0.0), T=0.2, Ts=1e-3, actuator=act)
    expected = 0.5 * 10.0 * (1.0 - np.exp(-r.t / tau)) + 1.0
    np.testing.assert_allclose(r["u_applied"], expected, rtol=1e-12)


def test_no_lag_is_the_held_input_bit_for_bit():
    """lag = 0 leaves the loop as it was: the applied input is held over each period, so the velocity of the
    mass is the running sum of u_applied Ts / m exactly (one RK4 step of a constant acceleration is exact)."""
    act = hosmc.Actuator(rate_max=200.0)
    r = hosmc.simulate(free_mass(), hosmc.OpenLoop(u0=3.0), x0=(0.0, 0.0), T=0.1, Ts=1e-3, actuator=act)
    v = np.cumsum(np.r_[0.0, r["u_applied"][:-1]] * 1e-3 / 2.0)
    np.testing.assert_allclose(r["x_dot"], v, rtol=1e-13, atol=1e-16)


def test_lag_must_be_non_negative():
    with pytest.raises(hosmc.validation.ParameterError, match="'lag' must be >= 0"):
        hosmc.Actuator(lag=-1e-3)


def test_lag_turns_sign_switching_into_a_limit_cycle():
    """With parasitic actuator dynamics the explicit sign law of classic SMC chatters with a finite amplitude
    set by the lag (here: |s| grows with tau), which is what the paper's chattering is about."""
    plant = hosmc.inverted_pendulum()
    late = {}
    for tau in (0.0, 2e-3, 8e-3):
        r = hosmc.simulate(plant, hosmc.SMC(), x0=(0.1, 0.0), T=4.0, Ts=1e-4, actuator=hosmc.Actuator(lag=tau))
        assert r.ok, r.status_line()
        s = r["e_dot"] + 10.0 * r["e"]
        late[tau] = float(np.max(np.abs(s[r.t > 2.0])))
    assert late[0.0] < late[2e-3] < late[8e-3], late
    assert math.isfinite(late[8e-3])
