"""hosmc.vector_realtime.VectorRealtimeController with the laws that are not per channel: the loop's stage for
each kind (control_underactuated for an underactuated law, control_joint for a multivariable one), stepped from
outside, gives the loop's samples bit for bit."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import hosmc
from hosmc.realism import Actuator, Sensor
from hosmc.results import Reason, Status
from hosmc.validation import InputError
from hosmc.vector_realtime import VectorRealtimeController

sys.path.insert(0, str(Path(__file__).parent))
from _ua_models import FailingLaw, LinearFeedback, test_cart_pole  # noqa: E402

Ts = 1e-3
RUN = dict(x0=((0.2, 0.1), (0.0, 0.0)), T=0.3, Ts=Ts, reference=[hosmc.sine(0.05, 2.0), hosmc.constant(0.0)],
           actuator=Actuator(u_max=2.0), sensor=[Sensor(quant_x=1e-4), Sensor(quant_x=1e-4)])  # fmt: skip


def _drive(rt: VectorRealtimeController, res: hosmc.SimResult) -> tuple[np.ndarray, list[dict]]:
    """Every sample of ``res`` through the controller: the loop's view, references and limited inputs in."""
    u = np.empty_like(res["u"])
    infos = []
    for k in range(len(res.t)):
        u[k] = rt.step(float(res.t[k]), res["q_hat"][k], res["q_dot_hat"][k], res["q_d"][k], res["q_d_dot"][k],
                       res["q_d_ddot"][k], u_prev=res["u_limited"][k - 1] if k else None)  # fmt: skip
        infos.append(rt.info[0])
    return u, infos


def test_steps_equal_the_loops_samples_bit_for_bit() -> None:
    plant = test_cart_pole()
    law = LinearFeedback(k1=-1.0, k2=-30.0, k3=-2.0, k4=-6.0)
    res = hosmc.simulate(plant, law, **RUN)
    assert res.ok and np.any(res["u"] != res["u_limited"])
    rt = VectorRealtimeController(plant, law, Ts)
    u, infos = _drive(rt, res)
    assert u.view(np.int64).tolist() == res["u"].view(np.int64).tolist()
    for name in law.INFO_NAMES:
        assert np.array_equal([i[name] for i in infos], res[f"ctrl.{name}"]), name
    # one law on the whole state: one entry of signals and of state; w is the nominal map of u
    assert len(rt.info) == 1 and rt.state == [{}] and rt.state_array.shape == (1, 0)
    F, G = plant.evaluate(float(res.t[-1]), res["q_hat"][-1], res["q_dot_hat"][-1])
    assert np.array_equal(rt.w, G[:, 0] * u[-1, 0])
    with pytest.raises(InputError, match="the state must be 1 x 0"):
        rt.load_state(np.zeros((2, 0)))
    rt.reset()
    assert np.array_equal(_drive(rt, res)[0], u)


def test_a_law_that_raises_stops_the_controller_as_the_loop_stops_the_run() -> None:
    plant = test_cart_pole()
    law = FailingLaw(t_fail=0.05)
    res = hosmc.simulate(plant, law, **RUN)
    assert res.reason is Reason.CONTROLLER_RAISED
    rt = VectorRealtimeController(plant, law, Ts)
    u, _ = _drive(rt, res)
    assert np.array_equal(u, res["u"], equal_nan=True) and np.isnan(u[-1]).all()
    assert rt.status is Status.USER_ERROR and rt.t_fail == res.t_fail
    assert rt.state == [res.controller_state]  # the samples it counted, the one that raised included


def test_a_multivariable_law_steps_as_the_loop() -> None:
    """A multivariable law (one law on the sliding vector, through the decoupling): control_joint, with its
    previous control in channel coordinates under input limits."""
    from hosmc.controllers.multivariable import MVSuperTwisting

    arm = hosmc.two_link_arm()
    law = MVSuperTwisting()
    res = hosmc.simulate(arm, law, x0=([0.2, 0.8], [0.0, 0.0]), T=0.3, Ts=Ts,
                         reference=[hosmc.sine(1.0, 1.0), hosmc.constant(1.0)],
                         actuator=[Actuator(u_max=40.0), Actuator(u_max=5.0)])  # fmt: skip
    assert res.ok and np.any(res["u"] != res["u_limited"])
    rt = VectorRealtimeController(arm, law, Ts)
    u = np.empty_like(res["u"])
    for k in range(len(res.t)):
        u[k] = rt.step(float(res.t[k]), res["q_hat"][k], res["q_dot_hat"][k], res["q_d"][k], res["q_d_dot"][k],
                       res["q_d_ddot"][k], u_prev=res["u_limited"][k - 1] if k else None)  # fmt: skip
    assert u.view(np.int64).tolist() == res["u"].view(np.int64).tolist()
    assert all(rt.info[i]["s"] == res["ctrl.s"][-1, i] for i in range(2))
