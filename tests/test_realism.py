"""Sensor and actuator imperfections and faults (hosmc.realism): each one's exact effect on the loop, and its
consequence for holding the pendulum."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hosmc
from hosmc import rng

TS = 1e-3
RHO = hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),))  # the setpoint experiment's rho(t)
PAPER = ("apid_tosmc", "apid_sosmc", "atosmc")


def setpoint(name: str, T: float = 3.0, **kw):
    """The paper's setpoint experiment (pi/8, rho = 1 + sin(pi t/2)), shortened, with one realism feature."""
    return hosmc.simulate(hosmc.inverted_pendulum(), name, x0=(math.pi / 8, 0.0), T=T, Ts=TS, rho=RHO, **kw)


def free_oscillator(oscillator, zero_control, T: float = 2.0, **kw):
    """The conftest oscillator under a controller whose output is exactly 0 whatever it measures, so the
    plant's motion does not depend on the sensor, and ``u_applied`` is the actuator's own doing."""
    return hosmc.simulate(oscillator(), zero_control, x0=(0.3, -0.2), T=T, Ts=TS, **kw)


def assert_same_run(a, b):
    assert a.status == b.status
    assert np.array_equal(a.t, b.t)
    for k in a.signals:
        assert np.array_equal(a[k], b[k], equal_nan=True), k


# -- sensor -------------------------------------------------------------------------------------


def test_noise_with_sigma_zero_is_no_noise_bit_for_bit():
    """sigma = 0 on both channels equals the ideal sensor, whatever the seed; the seed matters only with noise."""
    ideal = setpoint("apid_tosmc", T=1.0)
    for seed in (0, 7):
        silent = hosmc.Sensor(sigma_x=0.0, sigma_x_dot=0.0)
        assert_same_run(ideal, setpoint("apid_tosmc", T=1.0, sensor=silent, seed=seed))
    noisy = setpoint("apid_tosmc", T=1.0, sensor=hosmc.Sensor(sigma_x=1e-4), seed=7)
    assert not np.array_equal(noisy["x_meas"], ideal["x_meas"])


def test_noise_is_the_seeded_gaussian_stream(oscillator, zero_control):
    """x_meas - x is sigma times the run's MRG32k3a normals (x first, then x' at each sample): exact, and
    with the stated standard deviation; a channel with sigma = 0 is measured exactly."""
    sx = 0.02
    r = free_oscillator(oscillator, zero_control, sensor=hosmc.Sensor(sigma_x=sx), seed=11)
    st = rng.seed_state(11)
    draws = np.array([[rng.normal(st), rng.normal(st)] for _ in range(len(r.t))])
    assert np.array_equal(r["x_meas"], r["x"] + sx * draws[:, 0])
    assert np.array_equal(r["x_dot_meas"], r["x_dot"])
    n = (r["x_meas"] - r["x"]) / sx
    assert abs(n.mean()) < 4.0 / math.sqrt(len(n))
    assert n.std() == pytest.approx(1.0, rel=0.06)
    assert abs(np.corrcoef(n[:-1], n[1:])[0, 1]) < 0.1  # white


def test_a_seed_is_expanded_once_and_every_state_is_a_new_array(monkeypatch):
    """``seed_state`` is asked twice per run (validation, packing) and once per run of a study: the SeedSequence
    of a seed is computed once per process, and each call still returns its own array (the loop advances it)."""
    made = []
    real = np.random.SeedSequence

    def counted(*args, **kwargs):
        made.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(np.random, "SeedSequence", counted)
    seed = 918_273_645  # not used elsewhere in the suite: not yet expanded in this process
    a = rng.seed_state(seed)
    b = rng.seed_state(np.int64(seed))
    assert len(made) == 1
    assert a is not b and a.dtype == np.int64 and np.array_equal(a, b)
    moduli = np.array([4294967087] * 3 + [4294944443] * 3)  # MRG32k3a's m1 and m2
    expected = real(seed).generate_state(6, dtype=np.uint32).astype(np.int64) % moduli
    assert np.array_equal(a, expected)
    rng.uniform(a)  # advancing one stream leaves the next run's untouched
    assert np.array_equal(rng.seed_state(seed), b)


def test_noise_raises_chattering():
    """Measurement noise feeds the switching: ATOSMC's total variation of u grows with the noise level."""
    tv = []
    for s in (0.0, 1e-4, 1e-3, 1e-2):
        r = setpoint("atosmc", T=2.0, sensor=hosmc.Sensor(sigma_x=s, sigma_x_dot=10 * s), seed=3)
        assert r.ok
        tv.append(hosmc.metrics.total_variation(r.t, r["u"], (1.0, 2.0)))
    assert all(a < b for a, b in zip(tv, tv[1:], strict=False)), tv
    assert tv[-1] > 100 * tv[0]


def test_delay_shifts_the_measurement_by_whole_samples(oscillator, zero_control):
    """With a delay of d samples the controller sees x(t_{k-d}) (and x(t_0) before the first d samples)."""
    d = 7
    r = free_oscillator(oscillator, zero_control, sensor=hosmc.Sensor(delay=d))
    assert np.array_equal(r["x_meas"][d:], r["x"][:-d])
    assert np.array_equal(r["x_dot_meas"][d:], r["x_dot"][:-d])
    assert np.all(r["x_meas"][:d] == r["x"][0])


def test_long_delay_loses_the_pendulum():
    """20 ms of delay is tolerated; 100 ms (100 samples) is not, for any of the paper's three controllers."""
    for name in PAPER:
        assert setpoint(name, T=2.0, sensor=hosmc.Sensor(delay=20)).ok
        r = setpoint(name, T=2.0, sensor=hosmc.Sensor(delay=100))
        assert r.status in ("left_valid_region", "diverged"), name


def test_quantisation_rounds_to_the_grid(oscillator, zero_control):
    """Measurements are the nearest multiples of the quantisation step."""
    q, qd = 0.01, 0.05
    r = free_oscillator(oscillator, zero_control, sensor=hosmc.Sensor(quant_x=q, quant_x_dot=qd))
    assert np.array_equal(r["x_meas"], q * np.floor(r["x"] / q + 0.5))
    assert np.array_equal(r["x_dot_meas"], qd * np.floor(r["x_dot"] / qd + 0.5))
    assert np.all(np.abs(r["x_meas"] - r["x"]) <= q / 2 * (1 + 1e-12))
    assert len(np.unique(np.round(r["x_meas"] / q))) < len(r.t) / 10  # really coarse


def test_quantised_sensor_limits_accuracy():
    """A 0.05 rad quantiser still holds the pendulum but leaves a larger residual error than the ideal sensor."""
    ideal = setpoint("apid_tosmc", T=2.0)
    coarse = setpoint("apid_tosmc", T=2.0, sensor=hosmc.Sensor(quant_x=0.05, quant_x_dot=0.05))
    assert coarse.ok
    late = slice(-500, None)
    assert np.max(np.abs(coarse["e"][late])) > 1.5 * np.max(np.abs(ideal["e"][late]))


# -- actuator -----------------------------------------------------------------------------------


def test_saturation_clips_and_too_little_force_loses_the_pendulum():
    """|u_applied| <= u_max, equal to clip(u); 1 N cannot hold pi/8 (F/G ~ 4.5 N is needed), 10 N can."""
    for name in PAPER:
        r = setpoint(name, T=2.0, actuator=hosmc.Actuator(u_max=10.0))
        assert r.ok, name
        assert np.max(np.abs(r["u_applied"])) <= 10.0
        assert np.array_equal(r["u_applied"], np.clip(r["u"], -10.0, 10.0))
        assert np.max(np.abs(r["u"])) > 10.0  # the clip was active
        assert not setpoint(name, T=2.0, actuator=hosmc.Actuator(u_max=1.0)).ok, name


def test_rate_limit_bounds_the_slope_from_rest():
    """|u_applied(t_k) - u_applied(t_{k-1})| <= rate_max Ts, starting from 0; a slow actuator loses the pendulum."""
    rate = 1000.0
    r = setpoint("atosmc", T=2.0, actuator=hosmc.Actuator(rate_max=rate))
    assert r.ok
    steps = np.abs(np.diff(np.concatenate(([0.0], r["u_applied"]))))
    assert np.all(steps <= rate * TS * (1 + 1e-12))
    assert np.max(steps) == pytest.approx(rate * TS)  # it was binding
    for name in PAPER:
        assert not setpoint(name, T=2.0, actuator=hosmc.Actuator(rate_max=10.0)).ok, name


@pytest.mark.parametrize("loe", [0.3, 0.8])
def test_loss_of_effectiveness_scales_u_after_onset(loe):
    """u_applied = u before the onset and (1 - loe) u from it on (exactly)."""
    onset = 1.0
    r = setpoint("apid_tosmc", T=2.0, actuator=hosmc.Actuator(loe=loe, loe_onset=onset))
    assert r.ok
    before = r.t < onset
    assert np.array_equal(r["u_applied"][before], r["u"][before])
    assert np.array_equal(r["u_applied"][~before], (1.0 - loe) * r["u"][~before])


@pytest.mark.parametrize("name", PAPER)
def test_total_loss_of_effectiveness_cannot_hold_the_pendulum(name):
    """100 % loss of effectiveness from t = 1 s: no force reaches the cart and the pendulum falls after 1 s."""
    r = setpoint(name, T=3.0, actuator=hosmc.Actuator(loe=1.0, loe_onset=1.0))
    assert r.status in ("left_valid_region", "diverged")
    assert r.t_fail > 1.0
    after = r.t >= 1.0
    finite = np.isfinite(r["u"])  # a diverging controller's last u is not finite, and 0 * inf is NaN
    assert np.all(r["u_applied"][after & finite] == 0.0)
    assert setpoint(name, T=3.0, actuator=hosmc.Actuator(loe=0.5, loe_onset=1.0)).ok


def test_bias_adds_after_onset_and_drives_the_plant(oscillator, zero_control):
    """u_applied = u + b from the onset; on x'' = -w2 x + b u it moves the rest point to b/w2 exactly as
    the forced oscillator does (RK4 accuracy)."""
    b, onset = 2.0, 0.5
    r = hosmc.simulate(oscillator(), zero_control, x0=(0.0, 0.0), T=2.0, Ts=TS,
                       actuator=hosmc.Actuator(bias=b, bias_onset=onset))  # fmt: skip
    assert np.all(r["u_applied"][r.t < onset] == 0.0)
    assert np.all(r["u_applied"][r.t >= onset] == b)
    w = 2.0  # w2 = 4
    expected = np.where(r.t >= onset, b / w**2 * (1.0 - np.cos(w * (r.t - onset))), 0.0)
    np.testing.assert_allclose(r["x"], expected, atol=1e-9)


def test_large_bias_loses_the_pendulum():
    """5 N of bias from 1 s is rejected; 500 N is not (for each of the paper's controllers)."""
    for name in PAPER:
        assert setpoint(name, T=2.0, actuator=hosmc.Actuator(bias=5.0, bias_onset=1.0)).ok, name
        r = setpoint(name, T=2.0, actuator=hosmc.Actuator(bias=500.0, bias_onset=1.0))
        assert not r.ok and r.t_fail > 1.0, name


def test_stuck_actuator_holds_its_last_value_or_the_given_one():
    """From the onset the actuator applies the value it applied at the last sample before (NaN stuck_value),
    or the given value; either way the pendulum is lost."""
    onset = 1.0
    r = setpoint("atosmc", T=3.0, actuator=hosmc.Actuator(stuck_onset=onset))
    k = int(np.searchsorted(r.t, onset))
    assert np.all(r["u_applied"][k:] == r["u_applied"][k - 1])
    assert np.array_equal(r["u_applied"][:k], r["u"][:k])
    assert not r.ok and r.t_fail > onset
    for name in PAPER:
        r = setpoint(name, T=3.0, actuator=hosmc.Actuator(stuck_onset=onset, stuck_value=0.0))
        assert np.all(r["u_applied"][r.t >= onset] == 0.0)  # even a non-finite u is replaced
        assert not r.ok and r.t_fail > onset, name


def test_actuator_features_off_equal_the_ideal_loop():
    """Explicit neutral actuator settings (infinite limits and onsets, faults that never start) are
    bit-identical to the defaults."""
    ideal = setpoint("apid_tosmc", T=1.0)
    neutral = setpoint(
        "apid_tosmc", T=1.0,
        actuator=hosmc.Actuator(u_max=math.inf, rate_max=math.inf, loe=0.7, loe_onset=math.inf, bias=3.0,
                                bias_onset=math.inf, stuck_onset=math.inf),
    )  # fmt: skip
    assert_same_run(ideal, neutral)


def test_default_sensor_gives_the_controller_the_true_state():
    """With the sensor off (the default), the controller acts on the true state at every sample: the
    measurements are ``x, x'`` bit for bit, and the run's controls are those of the controller stepped
    outside the loop on the true states (:class:`hosmc.realtime.RealtimeController`). A hidden delay, noise or
    rounding would change the measurements and, through the controller, ``u``."""
    from hosmc.realtime import RealtimeController

    r = setpoint("apid_tosmc", T=1.0, seed=7)
    assert np.array_equal(r["x_meas"], r["x"]) and np.array_equal(r["x_dot_meas"], r["x_dot"])
    assert np.all(r["x_hat_error"] == 0.0) and np.all(r["x_dot_hat_error"] == 0.0)
    rt = RealtimeController(hosmc.inverted_pendulum(), "apid_tosmc", Ts=TS)
    u = [rt.step(t, x, xd) for t, x, xd in zip(r.t.tolist(), r["x"].tolist(), r["x_dot"].tolist(), strict=True)]
    assert np.array_equal(u, r["u"])
