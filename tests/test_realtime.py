"""RealtimeController: driven sample by sample with the plant integrated here, it must reproduce simulate().

The plant is stepped by the simulator's own recipe (zero-order hold, one RK4 step per sample, smooth
disturbances at the stage times, pulses averaged over the step), written out below in plain Python. Because
the wrapper calls the same step kernel with the same nominal model, every control value, controller
signal and state matches :func:`hosmc.simulate` bit for bit. No timing is asserted here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import hosmc
from hosmc.controllers import scalar_controllers
from hosmc.realtime import RealtimeController
from hosmc.signals import signal_pulse_average, signal_smooth

TS = 1e-3
T = 3.0
X0 = (math.pi / 8, 0.0)
RHO = hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),))
D_U = hosmc.pulse(1000.0, 1.5, 1e-3)


def drive(rt: RealtimeController, plant: hosmc.Plant, n_steps: int, rho: hosmc.Signal, d_u: hosmc.Signal) -> dict:
    """Run ``rt`` against ``plant`` (true parameters) for ``n_steps`` samples, as the simulator's loop does."""
    rho_p, du_p = rho.pack(), d_u.pack()
    h = rt.Ts
    x, xd = X0
    out: dict[str, list] = {"x": [], "x_dot": [], "u": [], "info": [], "state": []}

    for k in range(n_steps + 1):
        t = 0.0 + k * h
        u = rt.step(t, x, xd)
        out["x"].append(x)
        out["x_dot"].append(xd)
        out["u"].append(u)
        out["info"].append(list(rt.info.values()))
        out["state"].append(list(rt.state.values()))
        if k == n_steps:
            break
        # one RK4 step over [t, t + h] with u held (simulator: n_sub = 1, i = 0)
        ta = t + 0 * h
        tb = t + 1 * h
        pr = signal_pulse_average(rho_p, ta, tb)
        pd = signal_pulse_average(du_p, ta, tb)
        tm = ta + 0.5 * h

        def acc(tt: float, xx: float, vv: float, u: float = u, pr: float = pr, pd: float = pd) -> float:
            F, G = plant.evaluate(tt, xx, vv)
            return F + G * (u + signal_smooth(du_p, tt) + pd) + signal_smooth(rho_p, tt) + pr

        k1x = xd
        k1v = acc(ta, x, xd)
        k2x = xd + 0.5 * h * k1v
        k2v = acc(tm, x + 0.5 * h * k1x, k2x)
        k3x = xd + 0.5 * h * k2v
        k3v = acc(tm, x + 0.5 * h * k2x, k3x)
        k4x = xd + h * k3v
        k4v = acc(tb, x + h * k3x, k4x)
        x = x + (h / 6.0) * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
        xd = xd + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    return {k: np.array(v) for k, v in out.items()}


@pytest.mark.parametrize("disturbed", [False, True], ids=["undisturbed", "disturbed"])
@pytest.mark.parametrize("name", sorted(scalar_controllers()))
def test_reproduces_simulate_bit_for_bit(name: str, disturbed: bool) -> None:
    plant = hosmc.inverted_pendulum()
    ctrl = hosmc.get_controller(name)()
    rho, d_u = (RHO, D_U) if disturbed else (hosmc.Signal(), hosmc.Signal())
    ref = hosmc.simulate(plant, ctrl, x0=X0, T=T, Ts=TS, rho=rho, d_u=d_u)
    assert ref.ok
    n = ref.setup.n_steps
    got = drive(RealtimeController(plant, ctrl, TS), plant, n, rho, d_u)

    assert np.array_equal(got["u"], ref["u"])
    assert np.array_equal(got["x"], ref["x"])
    assert np.array_equal(got["x_dot"], ref["x_dot"])
    for i, sig in enumerate(ctrl.INFO_NAMES):
        assert np.array_equal(got["info"][:, i], ref[f"ctrl.{sig}"]), sig
    if ctrl.STATE_NAMES:
        # the simulator's final controller state is the state at t_N: the one after the step at t_{N-1}
        assert got["state"][-2].tolist() == list(ref.controller_state.values())


def test_nominal_model_is_used() -> None:
    """The wrapper evaluates F_n, G_n with the nominal parameters (true ones only move the plant)."""
    true = hosmc.inverted_pendulum()
    mismatched = true.with_true(m=0.3)  # same nominal model, heavier true pole
    ctrl = hosmc.APIDTOSMC()
    ref = hosmc.simulate(mismatched, ctrl, x0=X0, T=1.0, Ts=TS)
    got = drive(RealtimeController(mismatched, ctrl, TS), mismatched, ref.setup.n_steps, hosmc.Signal(), hosmc.Signal())
    assert np.array_equal(got["u"], ref["u"])
    # and a controller given the heavier pole as its *nominal* model computes a different control
    other = RealtimeController(true.with_nominal(m=0.3), ctrl, TS)
    assert other.step(0.0, *X0) != RealtimeController(true, ctrl, TS).step(0.0, *X0)


@pytest.mark.parametrize("name", sorted(scalar_controllers()))
def test_reset_restores_initial_state(name: str) -> None:
    plant = hosmc.inverted_pendulum()
    ctrl = hosmc.get_controller(name)()
    rt = RealtimeController(plant, ctrl, TS)
    initial = rt.state
    assert initial == dict(zip(ctrl.STATE_NAMES, ctrl.initial_state().tolist(), strict=True))
    assert all(math.isnan(v) for v in rt.info.values())

    first = drive(rt, plant, 500, RHO, D_U)
    assert rt.state.keys() == initial.keys()
    if ctrl.STATE_NAMES:
        assert rt.state != initial  # the run moved the state
    rt.reset()
    assert rt.state == initial
    assert all(math.isnan(v) for v in rt.info.values())
    again = drive(rt, plant, 500, RHO, D_U)
    assert np.array_equal(first["u"], again["u"])
    assert np.array_equal(first["info"], again["info"], equal_nan=True)


def test_accepts_names_and_integer_inputs() -> None:
    plant = hosmc.inverted_pendulum()
    a = RealtimeController(plant, "smc", TS)
    b = RealtimeController(plant, hosmc.SMC(), TS)
    assert a.step(0, 0, 1) == b.step(0.0, 0.0, 1.0)
    assert isinstance(a.step(0.0, 0.1, 0.0), float)
    assert set(a.info) == set(hosmc.SMC.INFO_NAMES)
    assert "SMC" in repr(a)


@pytest.mark.parametrize(
    ("args", "exc", "match"),
    [
        ((hosmc.SMC(), "pendulum", 1e-3), TypeError, "plant"),
        ((42, None, 1e-3), TypeError, "controller"),
        ((hosmc.SMC(), None, 0.0), ValueError, "Ts"),
        ((hosmc.SMC(), None, math.nan), ValueError, "Ts"),
        ((hosmc.SMC(), None, True), ValueError, "Ts"),
        (("no_such_controller", None, 1e-3), ValueError, "unknown controller"),
    ],
)
def test_invalid_arguments(args: tuple, exc: type, match: str) -> None:
    ctrl, plant, Ts = args
    with pytest.raises(exc, match=match):
        RealtimeController(hosmc.inverted_pendulum() if plant is None else plant, ctrl, Ts)


@pytest.mark.parametrize(
    "estimator",
    [hosmc.realism.Estimator("levant", order=2, L=1000.0), hosmc.realism.Estimator("finite_difference")],
    ids=["levant", "finite_difference"],
)
def test_estimator_stage_reproduces_simulate_bit_for_bit(estimator) -> None:
    """The same estimator function runs in the real-time step: output feedback gives simulate()'s controls,
    and reset() starts the estimator again at the next measurement."""
    plant, ctrl = hosmc.inverted_pendulum(), hosmc.SuperTwisting()
    ref = hosmc.simulate(plant, ctrl, x0=X0, T=T, Ts=TS, rho=RHO, d_u=D_U, estimator=estimator)
    assert ref.ok
    rt = RealtimeController(plant, ctrl, TS, estimator=estimator)
    got = drive(rt, plant, ref.setup.n_steps, RHO, D_U)
    assert np.array_equal(got["u"], ref["u"])
    assert not np.array_equal(ref["u"], hosmc.simulate(plant, ctrl, x0=X0, T=T, Ts=TS, rho=RHO, d_u=D_U)["u"])
    rt.reset()
    again = drive(rt, plant, ref.setup.n_steps, RHO, D_U)
    assert np.array_equal(again["u"], ref["u"])


def test_a_step_that_raises_stops_with_the_simulators_status() -> None:
    """The loop's rule in the real-time wrapper: the step that raised returns NaN and sets ``user_error``
    (naming the controller, at that time), later steps stay stopped, and reset starts again."""
    from test_loop_user_errors import RaisingController

    rt = RealtimeController(hosmc.inverted_pendulum(), RaisingController(), Ts=1e-3)
    assert rt.step(0.05, 0.1, 0.0) == pytest.approx(-1.0) and rt.status == "ok"
    assert math.isnan(rt.step(0.2, 0.1, 0.0))
    assert rt.status == "user_error" and rt.t_fail == 0.2
    assert rt.fail_reason.startswith("controller 'raising': its step raised an exception")
    assert math.isnan(rt.step(0.05, 0.1, 0.0))  # stopped, although this sample would not raise
    rt.reset()
    assert rt.status == "ok" and rt.step(0.05, 0.1, 0.0) == pytest.approx(-1.0)
