"""hosmc.underactuated_loop: one law on the whole state of a plant with fewer inputs than axes, in the vector
loop's body (the same stages), compiled first-class, specialised, in a batch and as plain Python."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hosmc
from hosmc.controllers import SMC, register_controller
from hosmc.controllers.lqr_surface import lqr_design
from hosmc.controllers.underactuated import ZeroInput
from hosmc.metrics import MetricSpec, evaluate_channels
from hosmc.plugins import PluginError
from hosmc.results import Reason, Status
from hosmc.validation import InputError
from hosmc.vector_loop import prepare_vector

sys.path.insert(0, str(Path(__file__).parent))
from _ua_models import FailingLaw, HalfInfoLaw, LinearFeedback, OverflowingLaw, test_cart_pole  # noqa: E402

SRC = Path(__file__).resolve().parents[1] / "src"
X0 = ((0.2, 0.1), (0.0, 0.0))


def _lqr_gains(plant) -> tuple[float, ...]:  # noqa: ANN001
    """The LQR gain of the linearisation at the upright equilibrium (Q = I, R = 1): a stabilising state feedback
    for the tests (hosmc.controllers.lqr_surface's design, which checks that A - B K is Hurwitz)."""
    pytest.importorskip("scipy.linalg")
    return tuple(float(k) for k in lqr_design(plant).K)


@pytest.fixture(scope="module")
def plant():
    return test_cart_pole()


@pytest.fixture(scope="module")
def law(plant):
    k = _lqr_gains(plant)
    return LinearFeedback(k1=k[0], k2=k[1], k3=k[2], k4=k[3])


def test_a_full_state_law_regulates_cart_and_pole_and_w_is_the_nominal_map_of_u(plant, law):
    res = hosmc.simulate(plant, law, x0=X0, T=8.0, Ts=1e-3)
    assert res.status is Status.OK
    assert res["q"].shape == (8001, 2) and res["u"].shape == (8001, 1)
    # cart and pole both regulated (the per-channel laws cannot do this: they refuse the plant)
    assert np.max(np.abs(res["q"][-1000:])) < 5e-3  # from 0.2 m and 0.1 rad: a 40-fold decay at least
    assert abs(res["q"][0, 0] - 0.2) == 0.0 and np.max(np.abs(res["q"][:, 1])) < 0.2
    # the law's signals are one row; the info it wrote is the loop's G_n at the controller's view
    assert res["ctrl.s"].shape == (8001,)
    k = 1234
    F, G = plant.evaluate(float(res.t[k]), res["q_hat"][k], res["q_dot_hat"][k])
    assert res["ctrl.b2"][k] == G[1, 0]
    assert np.array_equal(res["w"][k], G[:, 0] * res["u"][k, 0])
    assert res["ctrl.s"][k] == -res["u"][k, 0]


@pytest.mark.slow  # the specialised loop compiles for every process (the batch test below keeps the rule fast)
def test_the_specialised_loop_gives_the_first_class_bits(plant, law):
    a = hosmc.simulate(plant, law, x0=X0, T=1.0, Ts=1e-3)
    b = hosmc.simulate(plant, law, x0=X0, T=1.0, Ts=1e-3, specialize=True)
    for k in ("q", "q_dot", "u", "w", "ctrl.s"):
        assert np.array_equal(a[k], b[k]), k


def test_a_batch_gives_the_bits_and_the_metrics_of_single_runs(plant, law):
    a = hosmc.simulate(plant, law, x0=X0, T=1.0, Ts=1e-3)
    setups = [prepare_vector(plant, law, x0=((x, 0.1), (0.0, 0.0)), T=1.0, Ts=1e-3) for x in (0.2, -0.1, 0.0)]
    batch = hosmc.run_batch(setups, workers=2, keep_traces=True)
    assert np.array_equal(batch.traces[0]["q"], a["q"])
    rows = evaluate_channels(a, MetricSpec())
    for name in ("IAE", "ISE", "effort", "TV"):
        for lab in ("x", "theta"):
            assert batch.metrics[f"{name}.{lab}"][0] == rows[lab][name], (name, lab)
    # one input: every axis row's input metrics are the force's (hosmc.metrics.channel_input)
    assert rows["x"]["effort"] == rows["theta"]["effort"] == batch.metrics["effort.theta"][0]
    assert rows["x"]["TV"] > 0.0


def test_a_law_that_raises_stops_the_run_with_the_time_and_the_state(plant):
    res = hosmc.simulate(plant, FailingLaw(t_fail=0.05), x0=X0, T=1.0, Ts=1e-3)
    assert res.reason is Reason.CONTROLLER_RAISED and res.status is not Status.OK
    assert res.t_fail == pytest.approx(0.05)
    assert np.isfinite(res.state_fail).all()
    assert np.isnan(res["u"][-1]).all()


def test_a_non_finite_input_stops_the_run(plant):
    res = hosmc.simulate(plant, FailingLaw(t_fail=0.05, how=1.0), x0=X0, T=1.0, Ts=1e-3)
    assert res.reason is Reason.NON_FINITE_CONTROL
    assert res.t_fail == pytest.approx(0.05)
    # the law's state advanced once per applied sample before it failed
    assert res.controller_state == {"samples": 51.0}


def test_a_signal_the_law_never_writes_is_nan(plant):
    res = hosmc.simulate(plant, HalfInfoLaw(), x0=X0, T=0.01, Ts=1e-3)
    assert np.array_equal(res["ctrl.t"], res.t)
    assert np.isnan(res["ctrl.unwritten"]).all()  # it was whatever the loop's buffer held


def test_writes_past_the_inputs_are_refused_before_the_run(plant):
    with pytest.raises(PluginError, match=r"writes u\[1\], outside the 1 entries"):
        hosmc.simulate(plant, OverflowingLaw(), x0=X0, T=0.1, Ts=1e-3)
    with pytest.raises(PluginError, match=r"u\[1\]"):
        register_controller(OverflowingLaw)


def test_laws_and_plants_that_do_not_fit_are_refused(plant, law):
    with pytest.raises(InputError, match="per-channel laws need a fully actuated plant"):
        hosmc.simulate(plant, SMC(), x0=X0, T=0.1, Ts=1e-3)
    arm = hosmc.two_link_arm()
    with pytest.raises(InputError, match="written for a plant with 2 axes and 1 input; plant 'two_link_arm'"):
        hosmc.simulate(arm, law, x0=((0, 0), (0, 0)), T=0.1, Ts=1e-3)
    # the constant input fits any plant with m <= n, and a fully actuated one too
    res = hosmc.simulate(arm, ZeroInput(u0=0.5), x0=((0, 0), (0, 0)), T=0.01, Ts=1e-3)
    assert np.all(res["u"] == 0.5)
    with pytest.raises(InputError, match="is a law for a plant with several axes; plant .inverted_pendulum. has one"):
        hosmc.simulate(hosmc.inverted_pendulum(), ZeroInput(), x0=(0.1, 0.0), T=0.1, Ts=1e-3)


PLAIN = """
import json, sys
sys.path.insert(0, {tests!r})
import hosmc
from _ua_models import LinearFeedback, FailingLaw, test_cart_pole
p = test_cart_pole()
r = hosmc.simulate(p, LinearFeedback(k1={k[0]!r}, k2={k[1]!r}, k3={k[2]!r}, k4={k[3]!r}), x0={x0!r}, T=0.2, Ts=1e-3)
f = hosmc.simulate(p, FailingLaw(t_fail=0.05), x0={x0!r}, T=0.2, Ts=1e-3)
print(json.dumps([r["q"].tolist(), r["u"].tolist(), f.reason.name, f.t_fail]))
"""


def test_plain_python_gives_the_compiled_bits(plant, law):
    k = (law.k1, law.k2, law.k3, law.k4)
    env = {**os.environ, "HOSMC_DISABLE_JIT": "1", "PYTHONPATH": str(SRC)}
    code = PLAIN.format(tests=str(Path(__file__).parent), k=k, x0=X0)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    q, u, reason, t_fail = json.loads(out.stdout.strip().splitlines()[-1])
    res = hosmc.simulate(plant, law, x0=X0, T=0.2, Ts=1e-3)
    assert np.array_equal(np.array(q), res["q"]) and np.array_equal(np.array(u), res["u"])
    assert reason == "CONTROLLER_RAISED" and t_fail == pytest.approx(0.05)
