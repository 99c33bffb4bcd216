"""The loop of plants with several axes: the scalar loop's stages channel by channel, bit for bit.

A scalar plant seen as a plant with one axis (below, ``_OneAxis``) runs through :mod:`hosmc.vector_loop`; with
an input gain of exactly 1 the decoupling ``u = G_n^-1 w`` is the identity, so every recorded signal must be
the scalar loop's to the last bit, with the whole sensor, estimator and actuator chain switched on. Then the
rules only a vector loop has: a singular input map, a law that raises, per-channel parameters.
"""

from __future__ import annotations

import dataclasses
import math
import types

import numpy as np
import pytest

import hosmc
from hosmc import _jit
from hosmc import signals as sg
from hosmc.controllers import APIDTOSMC
from hosmc.plant import Plant
from hosmc.realism import Actuator, Estimator, Sensor
from hosmc.validation import ParameterError
from hosmc.vector_loop import per_channel, prepare_vector, row_norm, run_vector


@dataclasses.dataclass(frozen=True)
class PendParams:
    a: float = 2.0
    b: float = 0.3
    g: float = 1.0


def pend_F(t, x, xd, p):
    return -p.a * math.sin(x) - p.b * xd


def pend_G(t, x, xd, p):
    return p.g


class _OneAxis:
    """A scalar :class:`hosmc.plant.Plant` as a plant with one axis (the vector loop's interface)."""

    n = m = 1
    n_work = 0

    def __init__(self, plant: Plant) -> None:
        self.plant, self.name = plant, plant.name
        self.labels, self.input_labels = (plant.labels[0],), (plant.labels[2],)
        self.p_true, self.p_nominal = plant.p_true, plant.p_nominal
        k = plant.kernels
        Fi, Gi, vi = k.F_inline, k.G_inline, k.valid_inline

        def dynamics(t, q, qd, p, F, G, W):
            F[0] = Fi(t, q[0], qd[0], p)
            G[0, 0] = Gi(t, q[0], qd[0], p)

        def valid(t, q, qd, p):
            return vi(t, q[0], qd[0], p)

        self.kernels = types.SimpleNamespace(dynamics=_jit.njit(dynamics, cache=False),
                                             valid=_jit.njit(valid, cache=False))  # fmt: skip

    def is_valid(self, t, q, qd):
        return self.plant.is_valid(t, float(q[0]), float(qd[0]))

    def describe(self):
        return self.plant.describe()


SCALAR = Plant("pend_g1", pend_F, pend_G, PendParams(), nominal=PendParams(a=1.8, b=0.25))
ONE = _OneAxis(SCALAR)
PAIRS = (("x", "q"), ("x_dot", "q_dot"), ("u", "u"), ("u_applied", "u_applied"), ("u_limited", "u_limited"),
         ("x_meas", "q_meas"), ("x_dot_meas", "q_dot_meas"), ("x_hat", "q_hat"), ("x_dot_hat", "q_dot_hat"),
         ("rho", "rho"), ("d_u", "d_u"), ("x_d", "q_d"), ("e", "e"))  # fmt: skip
CHAIN = {
    "plain": {},
    "realism": dict(
        sensor=Sensor(sigma_x=1e-3, sigma_x_dot=1e-2, quant_x=1e-4, delay=2),
        actuator=Actuator(u_max=5.0, rate_max=200.0, lag=0.01, loe=0.2, loe_onset=0.5, bias=0.1, bias_onset=1.0,
                          stuck_onset=1.5),  # fmt: skip
        rho=sg.pulse(3.0, 0.7, 0.05), d_u=sg.sine(0.2, 5.0),
    ),
    "levant": dict(estimator=Estimator("levant", 2, 50.0)),
}


@pytest.mark.parametrize("chain", sorted(CHAIN))
@pytest.mark.parametrize("law", ["apid_tosmc", "smc", "super_twisting"])
def test_one_axis_is_the_scalar_loop_bit_for_bit(law, chain):
    kw = dict(T=2.0, Ts=1e-3, n_sub=2, reference=sg.sine(0.3, 2.0), seed=3, **CHAIN[chain])
    rs = hosmc.simulate(SCALAR, law, x0=(0.2, 0.0), **kw)
    rv = run_vector(prepare_vector(ONE, law, x0=([0.2], [0.0]), **kw))
    assert rv.status == rs.status and rv.reason == rs.reason and len(rv.t) == len(rs.t) > 100
    for a, b in PAIRS:
        np.testing.assert_array_equal(rv[b][:, 0], rs[a], err_msg=f"{a} vs {b}")
    for name in rs.setup.controller.INFO_NAMES:
        np.testing.assert_array_equal(rv[f"ctrl.{name}"][:, 0], rs[f"ctrl.{name}"], err_msg=name)
    if not rs.ok:
        assert rv.t_fail == rs.t_fail and rv.state_fail == ((rs.state_fail[0],), (rs.state_fail[1],))


def test_specialised_vector_loop_equals_the_cached_one():
    kw = dict(T=0.5, Ts=1e-3, reference=sg.sine(0.3, 2.0), **CHAIN["realism"])
    a = run_vector(prepare_vector(ONE, "smc", x0=([0.2], [0.0]), **kw))
    b = run_vector(prepare_vector(ONE, "smc", x0=([0.2], [0.0]), **kw), specialize=True)
    for _, name in PAIRS:
        np.testing.assert_array_equal(a[name], b[name])


def test_a_singular_input_map_stops_the_run_with_its_time():
    flat = _OneAxis(SCALAR.replace(nominal=PendParams(g=0.0)))
    res = run_vector(prepare_vector(flat, "smc", x0=([0.2], [0.0]), T=0.1, Ts=1e-3))
    assert res.status == "diverged" and res.reason == hosmc.results.Reason.SINGULAR_INPUT_MAP
    assert res.t_fail == 0.0 and "singular" in res.fail_reason and np.isnan(res["u"][0, 0])


def test_per_channel_parameters():
    laws = per_channel("smc", 3, lam=(1.0, 2.0, 3.0), K=4.0)
    assert [law.lam for law in laws] == [1.0, 2.0, 3.0] and {law.K for law in laws} == {4.0}
    with pytest.raises(ParameterError, match="one number or 3 numbers"):
        per_channel("smc", 3, lam=(1.0, 2.0))
    with pytest.raises(ParameterError, match="channel 2"):
        per_channel("smc", 2, lam=(1.0, -2.0))
    with pytest.raises(ParameterError, match="x0"):
        prepare_vector(ONE, "smc", x0=(0.2, 0.0), T=0.1, Ts=1e-3)


def test_one_law_for_every_channel_is_one_object_validated_once(monkeypatch):
    """The same parameters on every channel build and check the law once (a frozen law, shared); a bad value
    still names the first channel."""
    laws = per_channel("apid_tosmc", 3, anti_windup="none", gamma_p=2.0)
    assert laws[0] is laws[1] is laws[2] and laws[0].gamma_p == 2.0 and laws[0].anti_windup == "none"
    law, built = APIDTOSMC(), []
    real = APIDTOSMC._validate
    monkeypatch.setattr(APIDTOSMC, "_validate", lambda self: (built.append(self), real(self)))
    per_channel(law, 2, gamma_p=2.0)
    assert len(built) == 1
    with pytest.raises(ParameterError, match=r"channel 1\).*gamma_p"):
        per_channel("apid_tosmc", 2, gamma_p=-1.0)
    assert [law.lam for law in per_channel("smc", 2, lam=(1.0, 2.0))] == [1.0, 2.0]  # per channel: its own laws


@pytest.mark.parametrize("n", range(1, 10))
def test_the_error_norm_has_the_bits_of_the_sum_of_squares_over_each_row(n):
    e = np.random.default_rng(n).standard_normal((257, n)) * np.logspace(-3, 3, n)
    e[5] = np.nan
    got, want = row_norm(e), np.sqrt(np.sum(e**2, axis=1))
    assert np.array_equal(got, want, equal_nan=True) and got.shape == (257,)


def test_a_vector_batch_gives_the_single_runs_bits_and_metrics():
    from hosmc.batch import run_batch
    from hosmc.metrics import MetricSpec, evaluate

    kw = dict(T=0.6, Ts=1e-3, reference=sg.sine(0.3, 2.0), **CHAIN["realism"])
    setups = [prepare_vector(ONE, law, x0=([x], [0.0]), seed=s, **kw)
              for x, s, law in ((0.2, 1, "smc"), (-0.1, 2, "smc"), (0.4, 3, "smc"))]  # fmt: skip
    batch = run_batch(setups, keep_traces=True, workers=2)
    spec = MetricSpec()
    for i, s in enumerate(setups):
        single = run_vector(s)
        scalar = hosmc.simulate(SCALAR, "smc", x0=(s.x0[0][0], 0.0), seed=s.seed, **kw)
        np.testing.assert_array_equal(batch.traces[i]["q"], single["q"])
        np.testing.assert_array_equal(batch.traces[i]["u"], single["u"])
        want = evaluate(scalar, spec)  # one axis: its channel row is the scalar run's metrics
        for name in MetricSpec.NAMES:
            got = batch.metrics[f"{name}.{ONE.labels[0]}"][i]
            assert got == want[name] or (np.isnan(got) and np.isnan(want[name])), name
        assert batch.metrics["IAE"][i] == want["IAE"]  # the norm of one channel's error is |e|
    assert batch.final_x.shape == (3, 1) and batch.status.tolist() == [0, 0, 0]
