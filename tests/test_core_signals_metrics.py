"""Signals (pulse impulse, reference derivatives) and metrics against closed forms and hand computations."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hosmc
from hosmc import metrics
from hosmc.signals import reference_eval, signal_point
from hosmc.validation import ParameterError

# --- pulses -------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("channel", ["d_u", "rho"])
@pytest.mark.parametrize(("Ts", "n_sub"), [(1e-3, 1), (3e-4, 1), (1e-4, 1), (1e-3, 3)])
@pytest.mark.parametrize(("start", "duration"), [(0.01234, 1e-3), (0.0101, 3e-5)])
def test_pulse_delivers_the_same_impulse_for_any_Ts(oscillator, zero_control, channel, Ts, n_sub, start, duration):
    """x'' = pulse(t) (F = 0, G = 1, u = 0): x'(T) = M d exactly, even off the grid or shorter than one step;
    x(T) = M d (T - t_centre) up to the held-average error M d h / 2."""
    plant = oscillator(w2=0.0, b=1.0)
    M = 1000.0
    T = 0.03
    sig = hosmc.pulse(M, start, duration)
    r = hosmc.simulate(plant, zero_control, x0=(0.0, 0.0), T=T, Ts=Ts, n_sub=n_sub, **{channel: sig})
    assert r.ok
    assert np.all(r["u"] == 0.0)
    assert r["x_dot"][-1] == pytest.approx(M * duration, rel=1e-12)
    assert np.all(r["x_dot"][r.t <= start] == 0.0)
    h = Ts / n_sub
    assert abs(r["x"][-1] - M * duration * (T - start - duration / 2)) <= 0.5 * M * duration * h * (1 + 1e-9)


def test_pulse_point_values_are_half_open():
    sig = hosmc.pulse(2.0, 1.0, 0.5).pack()
    assert [signal_point(sig, t) for t in (0.999, 1.0, 1.25, 1.4999, 1.5)] == [0.0, 2.0, 2.0, 2.0, 0.0]
    np.testing.assert_array_equal(hosmc.pulse(2.0, 1.0, 0.5)(np.array([0.999, 1.0, 1.5])), [0.0, 2.0, 0.0])


# --- reference derivatives ----------------------------------------------------------------------------------------

REF = hosmc.Signal(offset=0.2, sines=(hosmc.Sine(0.1, 1.0), hosmc.Sine(0.05, 3.7, 0.9)))


def test_reference_derivatives_match_finite_differences():
    packed = REF.pack()
    h = 1e-4
    for t in np.linspace(0.0, 7.0, 23):
        r0, r1, r2 = reference_eval(packed, t)
        f = REF(np.array([t - h, t, t + h]))
        assert r0 == pytest.approx(f[1], abs=1e-15)
        assert r1 == pytest.approx((f[2] - f[0]) / (2 * h), abs=1e-8)
        assert r2 == pytest.approx((f[2] - 2 * f[1] + f[0]) / h**2, abs=1e-6)


def test_simulated_reference_traces(oscillator, zero_control):
    """The traces x_d, x_d', x_d'' equal the analytic values at the sample times; e = x - x_d."""
    r = hosmc.simulate(oscillator(), zero_control, x0=(0.0, 0.0), T=0.5, Ts=0.01, reference=REF)
    t = r.t
    x_d = 0.2 + 0.1 * np.sin(t) + 0.05 * np.sin(3.7 * t + 0.9)
    x_d1 = 0.1 * np.cos(t) + 0.05 * 3.7 * np.cos(3.7 * t + 0.9)
    x_d2 = -0.1 * np.sin(t) - 0.05 * 3.7**2 * np.sin(3.7 * t + 0.9)
    np.testing.assert_allclose(r["x_d"], x_d, atol=1e-15)
    np.testing.assert_allclose(r["x_d_dot"], x_d1, atol=1e-15)
    np.testing.assert_allclose(r["x_d_ddot"], x_d2, atol=1e-14)
    np.testing.assert_array_equal(r["e"], r["x"] - r["x_d"])


# --- integral metrics ---------------------------------------------------------------------------------------------

T_END = 3.0
TG = np.linspace(0.0, T_END, 30001)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_integral_metrics_closed_forms(sign):
    e = sign * np.exp(-TG)
    assert metrics.iae(TG, e) == pytest.approx(1 - math.exp(-T_END), rel=1e-8)
    assert metrics.itae(TG, e) == pytest.approx(1 - (T_END + 1) * math.exp(-T_END), rel=1e-8)
    assert metrics.ise(TG, e) == pytest.approx((1 - math.exp(-2 * T_END)) / 2, rel=1e-8)
    # a window: int_1^2 exp(-t) dt and int_1^2 t exp(-t) dt = 2/e - 3/e^2
    assert metrics.iae(TG, e, (1.0, 2.0)) == pytest.approx(math.exp(-1) - math.exp(-2), rel=1e-8)
    assert metrics.itae(TG, e, (1.0, 2.0)) == pytest.approx(2 * math.exp(-1) - 3 * math.exp(-2), rel=1e-8)


def test_control_effort_and_max_abs():
    t = np.linspace(0.0, math.pi, 20001)
    u = 3.0 * np.sin(t)
    assert metrics.control_effort(t, u) == pytest.approx(9.0 * math.pi / 2, rel=1e-8)
    assert metrics.max_abs(t, -u) == pytest.approx(3.0, rel=1e-8)


def test_sum_metrics_by_hand():
    t = np.arange(11) * 0.1
    e = np.array([1, -2, 3, -4, 5, -6, 7, -8, 9, -10, 11], dtype=float)
    # period 0.2: samples 0, 2, ..., 10 -> |e| = 1, 3, 5, 7, 9, 11 at t = 0, 0.2, ..., 1.0
    s = metrics.sum_metrics(t, e, 0.2)
    assert s["IAE_sum"] == pytest.approx(36.0, rel=1e-14)
    assert s["ITAE_sum"] == pytest.approx(0.2 * 3 + 0.4 * 5 + 0.6 * 7 + 0.8 * 9 + 1.0 * 11, rel=1e-14)
    assert s["ISE_sum"] == pytest.approx(1 + 9 + 25 + 49 + 81 + 121, rel=1e-14)
    s = metrics.sum_metrics(t, e, 0.1)
    assert s["IAE_sum"] == pytest.approx(66.0, rel=1e-14)
    assert s["ISE_sum"] == pytest.approx(sum(k * k for k in range(1, 12)), rel=1e-14)


@pytest.mark.parametrize("period", [0.15, 0.05, 0.0, -0.2])
def test_sum_metrics_bad_period(period):
    t = np.arange(11) * 0.1
    with pytest.raises(ParameterError, match=r"'sum_period' must be (a whole multiple|> 0)"):
        metrics.sum_metrics(t, np.ones(11), period)


# --- chattering ---------------------------------------------------------------------------------------------------


def test_total_variation():
    t = np.arange(6.0)
    assert metrics.total_variation(t, np.array([0.0, 1.0, -1.0, 2.0, 2.0, 0.0])) == 8.0
    tt = np.linspace(0.0, 2 * math.pi, 4001)
    assert metrics.total_variation(tt, 1.5 * np.sin(tt)) == pytest.approx(6.0, rel=1e-12)  # 4 A per period


DT = 1e-3
N = 1000
TF = np.arange(N) * DT


TC = TF - 0.5 * (N - 1) * DT  # time from the window's centre: a cosine of it is orthogonal to any line


def test_hf_power_share_of_two_sines():
    """Cosines at 5 Hz (amplitude 2) and 200 Hz (amplitude 0.5) on whole periods, centred so that the removed
    line is the offset alone: the Hann window spreads each over three bins by the same factors, so the share is
    0.5^2 / (0.5^2 + 2^2)."""
    u = 3.0 + 2.0 * np.cos(2 * np.pi * 5 * TC) + 0.5 * np.cos(2 * np.pi * 200 * TC)
    assert metrics.hf_power_share(TF, u, 50.0) == pytest.approx(0.25 / 4.25, rel=1e-10)
    assert metrics.hf_power_share(TF, u, 300.0) == pytest.approx(0.0, abs=1e-20)
    assert metrics.hf_power_share(TF, u, 1.0) == pytest.approx(1.0, rel=1e-12)
    assert metrics.hf_power_share(TF, np.full(N, 2.0), 50.0) == 0.0


def test_hf_power_share_of_sample_rate_chattering():
    """Chattering that flips sign every sample (u_k = a (-1)^k, the Nyquist frequency: what sgn produces) plus a
    5 Hz cosine. Windowed, the two parts keep their bins apart, so the share is the windowed energy of the
    switching over the total (Parseval): a^2 / (a^2 + b^2/2) up to the Hann window's edge bins and the line the
    fit takes from the switching (relative 1e-5)."""
    a, b = 0.5, 2.0
    u = b * np.cos(2 * np.pi * 5 * TC) + a * (-1.0) ** np.arange(N)
    w = np.sin(np.pi * np.arange(N) / N) ** 2
    expected = np.sum((w * a * (-1.0) ** np.arange(N)) ** 2) / np.sum((w * u) ** 2)
    assert expected == pytest.approx(a * a / (a * a + b * b / 2), rel=1e-3)
    assert metrics.hf_power_share(TF, u, 50.0) == pytest.approx(expected, rel=1e-4)


# --- transients ---------------------------------------------------------------------------------------------------


def test_settling_time_of_exponential():
    """exp(-t) enters |e| <= 0.1 for good at the first grid time >= ln 10."""
    t = np.arange(0, 5001) * 1e-3
    e = np.exp(-t)
    ts = metrics.settling_time(t, e, 0.1)
    assert ts == pytest.approx(math.ceil(math.log(10.0) / 1e-3) * 1e-3, abs=1e-12)
    assert np.exp(-ts) <= 0.1 < np.exp(-(ts - 1e-3))


def test_settling_and_recovery_after_an_event():
    """A bump of 1 on [2.0, 2.5) and one of -0.3 on [3.0, 3.2): the settling into |e| <= 0.2 is at 3.2 (for good).
    Recovery from the event at 2.0 into 20 % of the peak |e| (1.0) takes 1.2 s, into 50 % only the first bump
    counts (0.5 s); an offset of 1 that never decays is never recovered from."""
    t = np.arange(0, 5001) * 1e-3
    e = np.where((t >= 2.0) & (t < 2.5 - 1e-9), 1.0, 0.0) + np.where((t >= 3.0) & (t < 3.2 - 1e-9), -0.3, 0.0)
    assert metrics.settling_time(t, e, 0.2) == pytest.approx(3.2, abs=1e-12)
    assert metrics.recovery_time(t, e, 2.0, 0.2) == pytest.approx(1.2, abs=1e-12)
    assert metrics.recovery_time(t, e, 2.0, 0.5) == pytest.approx(0.5, abs=1e-12)
    assert metrics.peak_after(t, e, 2.6) == pytest.approx(0.3)
    assert metrics.peak_after(t, e, 0.0, 1.9) == 0.0
    assert metrics.settling_time(t, e, 0.2, (0.0, 1.5)) == 0.0  # in the band on the whole window
    assert math.isnan(metrics.settling_time(t, e, 0.2, (0.0, 2.2)))  # still outside at the window's end
    assert math.isnan(metrics.recovery_time(t, 1.0 + e, 2.0, 0.2))
    assert metrics.recovery_time(t, np.zeros_like(t), 2.0) == 0.0  # nothing to recover from
    assert math.isnan(metrics.recovery_time(t, np.where(t >= 2.0, 1.0, 0.0), 2.0))  # a step: never back
    with pytest.raises(ParameterError, match=r"'settle_tol' must be > 0"):
        metrics.settling_time(t, e, 0.0)
    with pytest.raises(ParameterError, match=r"'recovery_fraction' must be < 1"):
        metrics.recovery_time(t, e, 2.0, 1.0)


def test_metric_keywords_are_the_metric_spec_field_names():
    """One vocabulary: each function's keyword is the MetricSpec field of the same meaning; the earlier names
    still give the same result, with a DeprecationWarning, and both at once are refused."""
    import dataclasses
    import inspect
    import warnings

    t = np.linspace(0.0, 4.0, 401)
    e = np.where(t < 2.0, 0.0, np.exp(-(t - 2.0)) * np.cos(20.0 * t))
    fields = {f.name for f in dataclasses.fields(metrics.MetricSpec)}
    calls = [  # function, new keywords, old keywords (same values)
        (metrics.sum_metrics, {"sum_period": 0.1}, {"period": 0.1}),
        (metrics.hf_power_share, {"hf_cut": 50.0}, {"f_cut": 50.0}),
        (metrics.settling_time, {"settle_tol": 0.1}, {"tol": 0.1}),
        (metrics.peak_after, {"event_time": 2.0}, {"t_event": 2.0}),
        (metrics.recovery_time, {"event_time": 2.0, "recovery_fraction": 0.2}, {"t_event": 2.0, "fraction": 0.2}),
    ]
    for fn, new, old in calls:
        assert set(new) <= set(inspect.signature(fn).parameters) and set(new) <= fields, fn.__name__
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            want = fn(t, e, **new)
        with pytest.warns(DeprecationWarning) as rec:
            got = fn(t, e, **old)
        said = [str(w.message) for w in rec]
        for o, n in zip(old, new, strict=True):
            assert any(f"'{o}' is deprecated; write '{n}'" in m for m in said), (fn.__name__, o)
        assert got == want, fn.__name__
    with pytest.raises(TypeError, match="both 'settle_tol' and its deprecated name 'tol'"):
        metrics.settling_time(t, e, settle_tol=0.1, tol=0.1)
