"""Actuator and sensor effects compose in the documented order (hosmc.realism), whatever their combination.

The reference below is the chain of :mod:`hosmc.realism` written out in plain Python, applied to what a run
recorded (the commanded ``u``, the true ``x, x'``, the seed): it must give the run's ``u_applied`` and
``x_meas, x_dot_meas`` exactly, for every combination of clip, rate limit, loss of effectiveness, bias,
stuck actuator, noise, quantisation and delay.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hosmc
from hosmc import rng

TS = 1e-3


@dataclass(frozen=True)
class MassParams:
    m: float = 1.0


def free_mass() -> hosmc.Plant:
    """``x'' = u / m``: nothing but the applied force moves it."""
    return hosmc.Plant("free_mass", lambda t, x, xd, p: 0.0, lambda t, x, xd, p: 1.0 / p.m, MassParams())


def reference_actuator(t: np.ndarray, u: np.ndarray, a: hosmc.Actuator, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """clip to [u_min, u_max] -> rate limit (its own memory, from rest) -> loss of effectiveness -> bias -> stuck;
    the applied input and the limiter's output (clip, rate limit)."""
    out = np.empty(len(u))
    lim = np.empty(len(u))
    lower = -a.u_max if a.u_min is None else a.u_min
    u_rl = 0.0
    ua_prev = 0.0
    hold = None
    for k, (tk, uk) in enumerate(zip(t.tolist(), u.tolist(), strict=True)):
        ua = uk
        if ua > a.u_max:
            ua = a.u_max
        elif ua < lower:
            ua = lower
        if a.rate_max < math.inf:
            dmax = a.rate_max * Ts
            if ua > u_rl + dmax:
                ua = u_rl + dmax
            elif ua < u_rl - dmax:
                ua = u_rl - dmax
            u_rl = ua
        lim[k] = ua
        if tk >= a.loe_onset:
            ua = (1.0 - a.loe) * ua
        if tk >= a.bias_onset:
            ua = ua + a.bias
        if tk >= a.stuck_onset:
            if hold is None:
                hold = ua_prev if math.isnan(a.stuck_value) else a.stuck_value
            ua = hold
        ua_prev = ua
        out[k] = ua
    return out, lim


def reference_sensor(x: np.ndarray, xd: np.ndarray, s: hosmc.Sensor, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``m_k = quantise(x_k + sigma n_k)`` (x, then x' drawn at each sample), seen ``delay`` samples late."""
    state = rng.seed_state(seed)
    noisy = s.sigma_x > 0.0 or s.sigma_x_dot > 0.0
    mx, mxd = [], []
    for xk, xdk in zip(x.tolist(), xd.tolist(), strict=True):
        a, b = xk, xdk
        if noisy:
            a = a + s.sigma_x * rng.normal(state)
            b = b + s.sigma_x_dot * rng.normal(state)
        if s.quant_x > 0.0:
            a = s.quant_x * math.floor(a / s.quant_x + 0.5)
        if s.quant_x_dot > 0.0:
            b = s.quant_x_dot * math.floor(b / s.quant_x_dot + 0.5)
        mx.append(a)
        mxd.append(b)
    d = s.delay
    seen = [max(k - d, 0) for k in range(len(mx))]
    return np.array(mx)[seen], np.array(mxd)[seen]


def check_run(actuator: hosmc.Actuator, sensor: hosmc.Sensor, seed: int = 3, T: float = 0.4) -> hosmc.SimResult:
    r = hosmc.simulate(
        hosmc.inverted_pendulum(), "apid_tosmc", x0=(math.pi / 8, 0.0), T=T, Ts=TS, actuator=actuator,
        sensor=sensor, seed=seed,
    )  # fmt: skip
    expected, limited = reference_actuator(r.t, r["u"], actuator, TS)
    assert np.array_equal(r["u_applied"], expected, equal_nan=True)
    assert np.array_equal(r["u_limited"], limited, equal_nan=True)
    mx, mxd = reference_sensor(r["x"], r["x_dot"], sensor, seed)
    assert np.array_equal(r["x_meas"], mx) and np.array_equal(r["x_dot_meas"], mxd)
    return r


# -- the cases of the issue -----------------------------------------------------------------------


@pytest.mark.parametrize(("bias", "expected"), [(0.0, 50.0), (5.0, 55.0)])
def test_rate_limit_remembers_its_own_output_not_the_faulted_value(bias, expected):
    """100 N commanded, 1000 N/s, 50 % loss of effectiveness (and 5 N bias): the rate limiter ramps to
    100 N in 0.1 s, of which 50 N (55 N) reach the mass; its memory is not the value after the faults."""
    act = hosmc.Actuator(rate_max=1000.0, loe=0.5, loe_onset=0.0, bias=bias, bias_onset=0.0)
    r = hosmc.simulate(free_mass(), hosmc.OpenLoop(u0=100.0), x0=(0.0, 0.0), T=0.5, Ts=TS, actuator=act)
    ramp = np.minimum(np.arange(1, len(r.t) + 1) * 1.0, 100.0)  # rate limiter output: 1 N per sample
    assert np.array_equal(r["u_applied"], 0.5 * ramp + bias)
    assert r["u_applied"][-1] == expected
    assert np.max(r["u_applied"]) == expected


def test_stuck_actuator_holds_the_applied_value_after_faults():
    """Stuck from 0.2 s (NaN stuck_value): it holds what it applied just before, faults included."""
    act = hosmc.Actuator(rate_max=1000.0, loe=0.5, loe_onset=0.0, bias=5.0, bias_onset=0.0, stuck_onset=0.05)
    r = hosmc.simulate(free_mass(), hosmc.OpenLoop(u0=100.0), x0=(0.0, 0.0), T=0.2, Ts=TS, actuator=act)
    k = int(np.searchsorted(r.t, 0.05 - 1e-12))
    held = 0.5 * (k * 1.0) + 5.0  # applied at sample k-1: ramp value k N, halved, plus bias
    assert np.all(r["u_applied"][k:] == held)
    assert r["u_applied"][k - 1] == held


# -- every combination ----------------------------------------------------------------------------

ACTUATOR_EFFECTS = {
    "clip": {"u_max": 8.0},
    "floor": {"u_min": -3.0},  # with "clip": the asymmetric range [-3, 8]; alone: a lower limit only
    "rate": {"rate_max": 2000.0},
    "loe": {"loe": 0.4, "loe_onset": 0.1},
    "bias": {"bias": -1.5, "bias_onset": 0.15},
    "stuck": {"stuck_onset": 0.3},
}
SENSOR_EFFECTS = {
    "noise": {"sigma_x": 1e-3, "sigma_x_dot": 1e-2},
    "quant": {"quant_x": 2e-3, "quant_x_dot": 1e-2},
    "delay": {"delay": 3},
}


def _subsets(names):
    return [c for n in range(len(names) + 1) for c in itertools.combinations(names, n)]


@pytest.mark.parametrize("effects", _subsets(ACTUATOR_EFFECTS), ids=lambda c: "+".join(c) or "ideal")
def test_every_combination_of_actuator_and_sensor_effects(effects):
    act = hosmc.Actuator(**{k: v for e in effects for k, v in ACTUATOR_EFFECTS[e].items()})
    for sens_effects in _subsets(SENSOR_EFFECTS):
        sensor = hosmc.Sensor(**{k: v for e in sens_effects for k, v in SENSOR_EFFECTS[e].items()})
        check_run(act, sensor)


def test_a_stuck_value_overrides_every_other_effect():
    act = hosmc.Actuator(u_max=8.0, rate_max=2000.0, loe=0.4, loe_onset=0.0, bias=1.0, bias_onset=0.0,
                         stuck_onset=0.1, stuck_value=-2.0)  # fmt: skip
    r = check_run(act, hosmc.Sensor())
    assert np.all(r["u_applied"][r.t >= 0.1] == -2.0)


_onset = st.one_of(st.just(math.inf), st.floats(0.0, 0.4))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    u_max=st.one_of(st.just(math.inf), st.floats(0.5, 50.0)),
    u_min=st.one_of(st.none(), st.floats(-50.0, 0.25)),  # below every u_max drawn; may exclude 0 from the range
    rate_max=st.one_of(st.just(math.inf), st.floats(10.0, 1e5)),
    loe=st.floats(0.0, 1.0),
    loe_onset=_onset,
    bias=st.floats(-20.0, 20.0),
    bias_onset=_onset,
    stuck_onset=_onset,
    stuck_value=st.one_of(st.just(math.nan), st.floats(-30.0, 30.0)),
    sigma=st.one_of(st.just(0.0), st.floats(1e-5, 1e-2)),
    quant=st.one_of(st.just(0.0), st.floats(1e-4, 1e-2)),
    delay=st.integers(0, 6),
    seed=st.integers(0, 2**31),
)
def test_random_compositions_match_the_reference_chain(
    u_max, u_min, rate_max, loe, loe_onset, bias, bias_onset, stuck_onset, stuck_value, sigma, quant, delay, seed
):
    act = hosmc.Actuator(u_max=u_max, u_min=u_min, rate_max=rate_max, loe=loe, loe_onset=loe_onset, bias=bias,
                         bias_onset=bias_onset, stuck_onset=stuck_onset, stuck_value=stuck_value)  # fmt: skip
    sensor = hosmc.Sensor(sigma_x=sigma, sigma_x_dot=10 * sigma, quant_x=quant, quant_x_dot=quant, delay=delay)
    check_run(act, sensor, seed=seed, T=0.3)


ALL_EFFECTS = (
    "hosmc.Actuator(u_max=8.0, u_min=-3.0, rate_max=2000.0, loe=0.4, loe_onset=0.1, bias=-1.5, bias_onset=0.15,"
    " stuck_onset=0.3)",
    "hosmc.Sensor(sigma_x=1e-3, sigma_x_dot=1e-2, quant_x=2e-3, quant_x_dot=1e-2, delay=3)",
)
CHILD = f"""
import math, sys
import numpy as np
import hosmc
assert not hosmc._jit.JIT_ENABLED
r = hosmc.simulate(hosmc.inverted_pendulum(), "apid_tosmc", x0=(math.pi / 8, 0.0), T=0.4, Ts=1e-3,
                   actuator={ALL_EFFECTS[0]}, sensor={ALL_EFFECTS[1]}, seed=3)
np.savez(sys.argv[1], **r.signals)
"""


@pytest.mark.skipif(not hosmc._jit.JIT_ENABLED, reason="this process must run compiled")
def test_plain_python_path_composes_the_same_way(tmp_path):
    import os
    import subprocess
    import sys

    out = tmp_path / "plain.npz"
    env = dict(os.environ, HOSMC_DISABLE_JIT="1")
    proc = subprocess.run([sys.executable, "-c", CHILD, str(out)], env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    r = check_run(eval(ALL_EFFECTS[0]), eval(ALL_EFFECTS[1]))  # noqa: S307 - the test's own literals
    with np.load(out) as z:
        for k in r.signals:
            np.testing.assert_allclose(z[k], r[k], rtol=1e-12, atol=1e-12, err_msg=k)
