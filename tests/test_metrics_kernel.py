"""The one metric kernel: names and descriptions, commanded vs applied control, the recovery time, the
compiled high-frequency share against NumPy's FFT, and the spec checks against a run's grid."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hosmc
from hosmc import metrics
from hosmc.metrics import METRIC_INFO, MetricSpec, evaluate, metric_params, metric_unit
from hosmc.validation import ParameterError

ROOT = Path(__file__).resolve().parents[1]


def numpy_hf_share(t: np.ndarray, u: np.ndarray, f_cut: float) -> float:
    """The high-frequency share as NumPy computes it (the reference the compiled kernel must match): the
    least-squares line removed (np.polyfit), a periodic Hann window, DC and Nyquist bins halved."""
    n = len(u)
    k = np.arange(n)
    y = u - np.polyval(np.polyfit(k, u, 1), k)
    if np.max(np.abs(y)) <= metrics.HF_ROUNDING * np.max(np.abs(u)):
        return 0.0
    y = y * np.sin(np.pi * k / n) ** 2
    P = np.abs(np.fft.rfft(y)) ** 2
    P[0] *= 0.5
    if n % 2 == 0:
        P[-1] *= 0.5  # the Nyquist bin stands for one two-sided bin
    f = np.fft.rfftfreq(n, d=float(t[1] - t[0]))
    total = float(P.sum())
    return float(P[f > f_cut].sum() / total) if total > 0.0 else 0.0


# -- names and descriptions --------------------------------------------------------------------------


def test_metric_info_describes_every_metric():
    assert tuple(METRIC_INFO) == MetricSpec.NAMES
    for name, info in METRIC_INFO.items():
        assert info.signal in ("e", "u", "u_applied", "u_limited"), name
        assert info.over in ("metric window", "chattering window", "whole run", "after the event"), name
        assert info["label"] == info.label
    assert METRIC_INFO["u_max"].over == "whole run" and METRIC_INFO["u_max"].signal == "u"
    assert METRIC_INFO["u_applied_max"].signal == "u_applied"
    assert METRIC_INFO["TV"].over == "chattering window" and METRIC_INFO["TV_applied"].signal == "u_applied"
    assert metric_unit("ITAE", x="rad") == "rad·s²"
    assert metric_unit("effort", u="N") == "N²·s"
    assert metric_unit("hf_share") == "" and metric_unit("recovery_time") == "s"
    assert {METRIC_INFO[k].label for k in ("u_max", "u_applied_max")} == {"max |u|"}  # the signal tells them apart


# -- commanded and applied control (max |u| over the whole run) --------------------------------------


def test_u_max_is_the_whole_run_and_applied_control_is_reported_apart():
    """The actuator saturates at 20 N: u_max is the commanded maximum over the whole run (not the chattering
    window), u_applied_max the delivered one (<= 20 N), saturated_share the share of samples where they differ."""
    spec = MetricSpec(window=(0.0, 2.0), chattering_window=(1.0, 2.0))
    # the unguarded law: the guarded ones hold z_I while saturated, which this metrics check does not need
    r = hosmc.simulate(hosmc.inverted_pendulum(), hosmc.APIDTOSMC(anti_windup="none"), x0=(math.pi / 8, 0.0),
                       T=2.0, Ts=1e-3, actuator=hosmc.Actuator(u_max=20.0))  # fmt: skip
    assert r.ok
    m = evaluate(r, spec)
    u, ua = r["u"], r["u_applied"]
    assert m["u_max"] == np.max(np.abs(u)) > 20.0
    assert m["u_max"] > metrics.max_abs(r.t, u, spec.chattering_window)  # the early transient counts
    assert m["u_applied_max"] == np.max(np.abs(ua)) == 20.0
    assert m["saturated_share"] == np.count_nonzero(u != ua) / len(u)
    assert 0.0 < m["saturated_share"] < 1.0
    w = (r.t >= 1.0 - 1e-9) & (r.t <= 2.0 + 1e-9)
    assert m["TV"] == pytest.approx(np.abs(np.diff(u[w])).sum(), rel=1e-12)
    assert m["TV_applied"] == pytest.approx(np.abs(np.diff(ua[w])).sum(), rel=1e-12)
    assert m["TV_applied"] < m["TV"]


# -- recovery time -----------------------------------------------------------------------------------


def test_recovery_time_known_answer():
    """After the event at 2 s the error rises linearly from c to c + A at 2.1 s, then decays as
    c + A exp(-(t - 2.1)/tau). Back into 10 % of the peak c + A for good when A exp(-s/tau) = 0.1 (c + A) - c,
    i.e. at 2.1 + tau ln(A / (0.1 (c + A) - c)), the first grid sample from there on."""
    Ts, c, A, tau = 1e-3, 0.001, 0.02, 0.05
    t = np.arange(0, 4001) * Ts
    e = c + np.where(t < 2.0, 0.0, np.where(t < 2.1, A * (t - 2.0) / 0.1, A * np.exp(-(t - 2.1) / tau)))
    expected = math.ceil((2.1 + tau * math.log(A / (0.1 * (c + A) - c))) / Ts) * Ts - 2.0
    assert 0.2 < expected < 0.3
    assert metrics.recovery_time(t, e, 2.0, recovery_fraction=0.1) == pytest.approx(expected, abs=1e-12)
    res = evaluate_arrays(t, e, MetricSpec(event_time=2.0, recovery_fraction=0.1, settle_tol=0.05))
    assert res["recovery_time"] == pytest.approx(expected, abs=1e-12)
    assert res["peak_after_event"] == pytest.approx(c + A, rel=1e-12)
    # an absolute band wider than the peak (settle_tol 0.05 > c + A) says 0: that measured nothing
    assert metrics.settling_time(t, e, 0.05, (2.0, 4.0)) - 2.0 == 0.0


def evaluate_arrays(t: np.ndarray, e: np.ndarray, spec: MetricSpec) -> dict[str, float]:
    """evaluate() of a complete synthetic run with zero control."""
    return evaluate(_Res(t, e), spec)


class _Res:
    """The parts of a SimResult that evaluate() reads (a complete run without setup)."""

    ok = True
    setup = None

    def __init__(self, t: np.ndarray, e: np.ndarray) -> None:
        self.t = t
        self.signals = {"e": e, "u": np.zeros_like(t), "u_applied": np.zeros_like(t), "u_limited": np.zeros_like(t)}

    def __getitem__(self, k: str) -> np.ndarray:
        return self.signals[k]


def test_setpoint_recovery_time_measures_the_recovery():
    """The paper's setpoint run: at the 1000 N kick (2.5 s) |e| is already inside the 0.01 rad band and stays
    there, so a recovery "into settle_tol" was 0 s. Into 10 % of the peak after the kick it is a positive time,
    and it is where |e| last leaves that band."""
    from hosmc.scenario import load_scenario

    sc = load_scenario(ROOT / "scenarios" / "setpoint.toml")
    r = sc.run("apid_tosmc")
    assert r.ok and sc.metrics.event_time == 2.5
    m = evaluate(r, sc.metrics)
    after = r.t >= 2.5 - 1e-9
    err = np.abs(r["e"][after])
    assert err.max() <= sc.metrics.settle_tol  # the absolute band is never left after the event
    assert m["peak_after_event"] == err.max()
    assert m["recovery_time"] > 1.0  # |e| is driven by rho(t) too: back to 10 % of 0.01 rad takes seconds
    k = int(round(m["recovery_time"] / sc.Ts))  # samples after the event
    assert err[k - 1] > 0.1 * err.max() >= err[k:].max()  # the last exit from 10 % of the peak


# -- high-frequency share: compiled FFT vs NumPy ------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(4, 3000),
    amps=st.lists(st.floats(0.0, 10.0), min_size=3, max_size=3),
    freqs=st.lists(st.floats(0.5, 499.0), min_size=2, max_size=2),
    offset=st.floats(-100.0, 100.0),
    f_cut=st.floats(1.0, 480.0),
    seed=st.integers(0, 2**31),
)
def test_hf_share_matches_numpy(n, amps, freqs, offset, f_cut, seed):
    """Odd and even lengths, sines, sample-rate sign switching and noise: the compiled share equals NumPy's to
    1e-12 relative (or 1e-14 absolute: the FFT's rounding is relative to the total power; more where the
    detrended residual is small against max|u|)."""
    t = np.arange(n) * 1e-3
    rng = np.random.default_rng(seed)
    u = (offset + amps[0] * np.sin(2 * np.pi * freqs[0] * t) + amps[1] * np.sin(2 * np.pi * freqs[1] * t + 0.3)
         + amps[2] * (-1.0) ** np.arange(n) + 1e-3 * rng.standard_normal(n))  # fmt: skip
    got = metrics.hf_power_share(t, u, f_cut)
    # the fitted line is rounded relative to max|u|, so the residual it leaves (the signal the share is of)
    # carries an error relative to max|u| / max|residual|: tiny noise on a large offset has a looser bound
    k = np.arange(n)
    y = u - np.polyval(np.polyfit(k, u, 1), k)
    spread = float(np.max(np.abs(u)) / max(float(np.max(np.abs(y))), 1e-300))
    assert got == pytest.approx(numpy_hf_share(t, u, f_cut), rel=1e-12, abs=1e-14 + 1e-13 * spread)
    assert 0.0 <= got <= 1.0


def test_hf_share_edge_cases():
    t = np.arange(8) * 1e-3
    assert metrics.hf_power_share(t, np.full(8, 0.1), 50.0) == 0.0  # constant, whatever the rounding of its mean
    assert metrics.hf_power_share(t, 3.0 - 0.7 * t, 50.0) == 0.0  # a line: detrended, nothing is left
    # sample-rate switching: the Hann window spreads the Nyquist bin over its neighbours, all above the cut;
    # on 8 samples the fitted line takes a little of it to DC (0.9985)
    assert 0.99 < metrics.hf_power_share(t, (-1.0) ** np.arange(8), 50.0) < 1.0
    u = np.sin(np.arange(8.0))
    u[3] = np.nan
    assert math.isnan(metrics.hf_power_share(t, u, 50.0))  # not 0: a NaN control has no share


def test_hf_share_of_a_smooth_control_has_no_leakage_floor():
    """A smooth control that is not periodic in its window (an offset, a ramp, a slow transient and a slow
    sine, as a tuned law's control after a kick) has no power above 50 Hz: its share is below 1e-8. Without the
    line and the window, the jump between the window's ends scored 1e-4 to 1e-3."""
    t = 5.0 + np.arange(5001) * 1e-3  # the paper's chattering window [5, 10] s at Ts = 1e-3
    u = 12.0 + 0.8 * (t - 5.0) + 3.0 * np.exp(-(t - 5.0) / 0.7) + 0.4 * np.sin(2 * np.pi * 0.37 * t + 0.2)
    share = metrics.hf_power_share(t, u, 50.0)
    assert 0.0 <= share < 1e-8
    bare = u - u.mean()  # what the share was without detrending and window: the leakage floor
    P = np.abs(np.fft.rfft(bare)) ** 2
    f = np.fft.rfftfreq(len(u), 1e-3)
    assert P[f > 50.0].sum() / P[1:].sum() > 1e-5
    # sign switching at every sample on top of the same control: near 1 (its power dwarfs the slow part's)
    chatter = u + 20.0 * (-1.0) ** np.arange(len(u))
    assert metrics.hf_power_share(t, chatter, 50.0) > 0.95


# -- the spec against the grid -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("spec", "param", "problem"),
    [
        (MetricSpec(window=(0.0, 1.5)), "window", "end within the run's horizon"),
        (MetricSpec(window=(0.5004, 0.5008)), "window", "hold at least one sample"),
        (MetricSpec(chattering_window=(0.9, 0.902)), "chattering_window", "hold at least 4 samples"),
        (MetricSpec(event_time=1.2), "event_time", "be within the run's horizon"),
        (MetricSpec(sum_period=0.0015), "sum_period", "be a whole multiple of Ts"),
    ],
)
def test_spec_that_does_not_fit_the_grid_is_an_error(spec, param, problem):
    with pytest.raises(ParameterError, match=problem) as err:
        metric_params(spec, 0.0, 1e-3, 1000)
    assert err.value.parameter == param


@pytest.mark.parametrize(
    ("kw", "problem"),
    [
        ({"window": (0.6, 0.5)}, "satisfy t_start <= t_end"),
        ({"window": (0.0, math.inf)}, "be finite"),
        ({"chattering_window": (0.0,)}, r"be \(t_start, t_end\)"),
        ({"sum_period": math.inf}, "be finite"),
        ({"hf_cut": 0.0}, "be > 0"),
        ({"settle_tol": -1.0}, "be > 0"),
        ({"recovery_fraction": 1.0}, "be < 1"),
        ({"event_time": math.nan}, "not NaN"),
        ({"settle_tol": "0.01"}, "be a real number"),
    ],
)
def test_spec_fields_are_checked_when_made(kw, problem):
    (param,) = kw
    with pytest.raises(ParameterError, match=problem) as err:
        MetricSpec(**kw)
    assert err.value.parameter == param


def test_spec_normalises_windows():
    spec = MetricSpec(window=[0, 1], chattering_window=(np.float32(0.5), 1))
    assert spec.window == (0.0, 1.0) and type(spec.window[0]) is float and spec.chattering_window == (0.5, 1.0)
    assert hash(spec) == hash(MetricSpec(window=(0.0, 1.0), chattering_window=(0.5, 1.0)))


def test_metric_params_indices():
    mp = metric_params(MetricSpec(window=(0.1, 0.5), chattering_window=(0.5, 1.0), event_time=0.25), 0.0, 1e-3, 1000)
    i0, i1, need_w, stride, c0, c1, need_c, need_run, j0 = mp.ip[:9]
    assert (i0, i1, need_w, stride) == (100, 501, 501, 10)
    assert (c0, c1, need_c, need_run) == (500, 1001, 1001, 1001)
    assert j0 == 250
    assert mp.n_work == 501
    # a window end between two samples is covered by the first sample after it
    mp2 = metric_params(MetricSpec(window=(0.0, 0.2005)), 0.0, 1e-3, 1000)
    assert tuple(mp2.ip[:3]) == (0, 201, 202)
