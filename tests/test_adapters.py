"""Adapters: Gymnasium env and python-control systems reproduce hosmc.simulate, and pass their checkers."""

import math

import numpy as np
import pytest

import hosmc

gym = pytest.importorskip("gymnasium")
ct = pytest.importorskip("control")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from hosmc.adapters.control import closed_loop_nlsys, controller_nlsys  # noqa: E402
from hosmc.adapters.gym import SlidingModeEnv  # noqa: E402
from hosmc.controllers import njit_step_of  # noqa: E402
from hosmc.realism import ACTUATOR_MEMORY, actuator_memory  # noqa: E402

RHO = hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),))
KICK = hosmc.pulse(1000.0, 0.3004, 1e-3)  # off the sample grid on purpose


def _env(**kw):
    return SlidingModeEnv(hosmc.inverted_pendulum(), Ts=1e-3, T=0.5, x0=(math.pi / 8, 0.0), rho=RHO, d_u=KICK, **kw)


@pytest.mark.filterwarnings("ignore:.*(normalized space|infinity):UserWarning")
def test_env_passes_gymnasium_checker():
    check_env(_env(), skip_render_check=True)


def test_env_reset_is_seeded():
    a, _ = _env(x0_spread=(0.1, 0.1)).reset(seed=3)
    b, _ = _env(x0_spread=(0.1, 0.1)).reset(seed=3)
    c, _ = _env(x0_spread=(0.1, 0.1)).reset(seed=4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def _policy_episode(env, params):
    """Drive the env with a hosmc controller computed from the observation, as an agent would."""
    step = njit_step_of(type(params))
    plant = env.plant
    cp, st, info = params.pack(), params.initial_state(), np.empty(len(params.INFO_NAMES))
    obs, _ = env.reset(options={"x0": (math.pi / 8, 0.0)})
    xs, us, k, done = [obs[0]], [], 0, False
    u_prev = 0.0  # the actuator limiter's output at the previous sample, as the simulator passes it
    while not done:
        t = k * env.Ts
        Fn, Gn = plant.evaluate(t, obs[0], obs[1], nominal=True)
        u = step(cp, st, t, env.Ts, obs[0], obs[1], obs[2], obs[3], obs[4], Fn, Gn, u_prev, info)
        obs, _, term, trunc, inf = env.step(np.array([u]))
        u_prev = inf["u_prev"]
        xs.append(obs[0])
        us.append(u)
        k += 1
        done = term or trunc
    return np.array(xs), np.array(us), inf


@pytest.mark.parametrize("name", ["apid_tosmc", "super_twisting"])
def test_env_episode_under_a_hosmc_policy_reproduces_simulate(name):
    params = hosmc.get_controller(name)()
    env = _env(u_max=1e9)
    xs, us, info = _policy_episode(env, params)
    ref = hosmc.simulate(env.plant, params, x0=(math.pi / 8, 0.0), T=0.5, Ts=1e-3, rho=RHO, d_u=KICK)
    assert info["status"] == "ok"
    assert np.array_equal(xs, ref["x"])
    assert np.array_equal(us, ref["u"][:-1])


def test_env_terminates_when_the_pendulum_falls():
    env = _env()
    env.reset(options={"x0": (1.2, 0.0)})
    for _ in range(500):
        _, _, term, trunc, info = env.step(np.array([0.0]))
        if term or trunc:
            break
    assert term and not trunc and info["status"] == "left_valid_region"
    assert 0.0 < info["t_fail"] < 0.5


#: Every effect of the actuator chain, each with memory from one sample to the next: a rate limit that
#: binds, a lag, and faults that switch on inside the episode (the stuck one holding the last applied input).
STATEFUL = hosmc.Actuator(u_max=40.0, rate_max=3e3, lag=0.004, loe=0.3, loe_onset=0.1, bias=1.5, bias_onset=0.2,
                          stuck_onset=0.45)  # fmt: skip


@pytest.mark.parametrize("name", ["apid_tosmc", "super_twisting"])
def test_env_with_a_stateful_actuator_reproduces_simulate(name):
    """The actuator's memory is carried from step to step and cleared at reset: two episodes, each the
    simulator's run bit for bit; ``info["u_prev"]`` is the limiter's output the simulator's controller sees."""
    params = hosmc.get_controller(name)()
    env = _env(actuator=STATEFUL)
    ref = hosmc.simulate(env.plant, params, x0=(math.pi / 8, 0.0), T=0.5, Ts=1e-3, rho=RHO, d_u=KICK,
                         actuator=STATEFUL)  # fmt: skip
    assert ref.ok
    # the effects are active: the rate limit binds (its output, recomputed here, is not the clipped command)
    # and the stuck actuator holds
    clipped = np.clip(ref["u"][:-1], -40.0, 40.0)
    limited, prev = [], 0.0
    for c in clipped:
        prev = min(max(c, prev - 3e3 * 1e-3), prev + 3e3 * 1e-3)
        limited.append(prev)
    assert np.any(np.array(limited) != clipped) and np.ptp(ref["u_applied"][-40:]) == 0.0
    for _ in range(2):
        xs, us, info = _policy_episode(env, params)
        assert info["status"] == "ok"
        assert np.array_equal(xs, ref["x"])
        assert np.array_equal(us, ref["u"][:-1])
        assert info["u_prev"] == limited[-1]


def test_closed_loop_nlsys_reproduces_simulate():
    params = hosmc.APIDTOSMC()
    plant = hosmc.inverted_pendulum()
    sys = closed_loop_nlsys(plant, params, 1e-3, rho=RHO, d_u=KICK)
    t = np.arange(501) * 1e-3
    resp = ct.input_output_response(sys, t, 0, X0=[math.pi / 8, 0.0, *params.initial_state(), *actuator_memory()])
    ref = hosmc.simulate(plant, params, x0=(math.pi / 8, 0.0), T=0.5, Ts=1e-3, rho=RHO, d_u=KICK)
    assert np.array_equal(resp.outputs[0], ref["x"])
    assert np.array_equal(resp.outputs[2], ref["u"])
    assert np.array_equal(resp.states[2 + 5], ref["ctrl.k_d_hat"])  # k_d_hat, the 6th controller state


def test_closed_loop_nlsys_with_a_stateful_actuator_reproduces_simulate():
    """The actuator's memory is the system's last states: rate limit, lag and faults as in simulate()."""
    params = hosmc.APIDTOSMC()
    plant = hosmc.inverted_pendulum()
    sys = closed_loop_nlsys(plant, params, 1e-3, rho=RHO, d_u=KICK, actuator=STATEFUL)
    assert sys.state_labels[-len(ACTUATOR_MEMORY):] == list(ACTUATOR_MEMORY)
    t = np.arange(501) * 1e-3
    resp = ct.input_output_response(sys, t, 0, X0=[math.pi / 8, 0.0, *params.initial_state(), *actuator_memory()])
    ref = hosmc.simulate(plant, params, x0=(math.pi / 8, 0.0), T=0.5, Ts=1e-3, rho=RHO, d_u=KICK, actuator=STATEFUL)
    assert np.array_equal(resp.outputs[0], ref["x"]) and np.array_equal(resp.outputs[2], ref["u"])
    u_prev = resp.states[-len(ACTUATOR_MEMORY)]
    assert u_prev[0] == 0.0 and np.any(u_prev[1:] != np.clip(ref["u"][:-1], -40.0, 40.0))  # the rate limit binds


def test_closed_loop_nlsys_simulates_each_period_once(monkeypatch):
    """python-control asks for the output and then the update at every sample: both come from one run of the
    loop's period (the update's input ``w`` included), and the response is still simulate()'s."""
    import hosmc.adapters.control as adapter

    calls = []
    loop = adapter.closed_loop

    def counted(*args):
        calls.append(args[-2].t0)
        return loop(*args)

    monkeypatch.setattr(adapter, "closed_loop", counted)
    params = hosmc.SMC()
    plant = hosmc.inverted_pendulum()
    sys = closed_loop_nlsys(plant, params, 1e-3, rho=RHO, actuator=STATEFUL)
    t = np.arange(201) * 1e-3
    w = np.where(t >= 0.1, 2.0, 0.0)  # an input that changes the update, not the output of its sample
    resp = ct.input_output_response(sys, t, w, X0=[math.pi / 8, 0.0, *params.initial_state(), *actuator_memory()])
    assert len(calls) == len(t) and len(set(calls)) == len(t)
    ref = hosmc.simulate(plant, params, x0=(math.pi / 8, 0.0), T=0.2, Ts=1e-3, rho=RHO, actuator=STATEFUL,
                         d_u=hosmc.Signal(pulses=(hosmc.Pulse(2.0, 0.1, 1.0),)))  # fmt: skip
    assert np.array_equal(resp.outputs[0], ref["x"]) and np.array_equal(resp.outputs[2], ref["u"])


def test_controller_nlsys_steps_the_kernel_once_per_sample(monkeypatch):
    import hosmc.adapters.control as adapter

    calls = []
    njit_step = adapter.njit_step_of

    def counting_step_of(cls):
        step = njit_step(cls)

        def counted(*args):
            calls.append(args[2])
            return step(*args)

        return counted

    monkeypatch.setattr(adapter, "njit_step_of", counting_step_of)
    params = hosmc.APIDTOSMC()
    sys = controller_nlsys(hosmc.inverted_pendulum(), params, 1e-3)
    t = np.arange(50) * 1e-3
    w = np.vstack([0.3 * np.cos(t), -0.2 + t, 0 * t, 0 * t, 0 * t, 0 * t])
    resp = ct.input_output_response(sys, t, w, X0=params.initial_state())
    assert len(calls) == len(t)
    # the states and outputs are those of the kernel stepped once per sample
    st, us = params.initial_state(), []
    step, plant = njit_step(type(params)), hosmc.inverted_pendulum()
    for k in range(len(t)):
        Fn, Gn = plant.evaluate(t[k], w[0, k], w[1, k], nominal=True)
        us.append(step(params.pack(), st, t[k], 1e-3, *w[:5, k], Fn, Gn, w[5, k], np.empty(len(params.INFO_NAMES))))
    assert np.array_equal(np.ravel(resp.outputs), us)


def test_controller_nlsys_matches_the_kernel_one_sample():
    params = hosmc.APIDTOSMC()
    plant = hosmc.inverted_pendulum()
    sys = controller_nlsys(plant, params, 1e-3)
    assert sys.isdtime() and sys.ninputs == 6 and sys.noutputs == 1
    xc = params.initial_state()
    w = np.array([0.3, -0.2, 0.05, 0.1, -0.05, 1.5])
    u = sys._out(0.0, xc, w)[0]
    x_next = sys._rhs(0.0, xc, w)
    st = xc.copy()
    Fn, Gn = plant.evaluate(0.0, 0.3, -0.2, nominal=True)
    u_ref = params.step(params.pack(), st, 0.0, 1e-3, *w[:5], Fn, Gn, w[5], np.empty(len(params.INFO_NAMES)))
    assert u == u_ref and np.array_equal(x_next, st)
    assert np.array_equal(xc, params.initial_state())  # the system's functions must not mutate their input


def test_env_has_one_action_bound_shared_with_the_actuator():
    from hosmc.validation import ParameterError

    assert _env().action_space.high[0] == 100.0  # neither gives one: the default
    assert _env(u_max=30.0).action_space.high[0] == 30.0
    env = _env(actuator=hosmc.Actuator(u_max=20.0))  # the actuator's bound is the action bound
    assert env.u_max == 20.0 and env.action_space.high[0] == 20.0
    assert _env(u_max=20.0, actuator=hosmc.Actuator(u_max=20.0)).u_max == 20.0
    with pytest.raises(ParameterError, match=r"'u_max' must equal the actuator's u_max = 20.0.*got 100"):
        _env(u_max=100.0, actuator=hosmc.Actuator(u_max=20.0))
    # a one-sided or asymmetric actuator: its lower limit is the action's
    env = _env(actuator=hosmc.Actuator(u_min=-5.0, u_max=20.0))
    assert (env.action_space.low[0], env.action_space.high[0]) == (-5.0, 20.0)
    env.reset(options={"x0": (0.1, 0.0)})
    assert env.step(np.array([-50.0]))[4]["u_applied"] == -5.0
    assert _env(actuator=hosmc.Actuator(u_min=0.0)).action_space.low[0] == 0.0  # upper: the default 100
    with pytest.raises(ParameterError, match=r"'u_max' must be > the actuator's u_min = 200.0"):
        _env(actuator=hosmc.Actuator(u_min=200.0))


def test_time_response_to_pandas_and_plot_work():
    pytest.importorskip("pandas")
    import matplotlib

    matplotlib.use("Agg")
    params = hosmc.SMC()
    sys = closed_loop_nlsys(hosmc.inverted_pendulum(), params, 1e-3)
    t = np.arange(101) * 1e-3
    resp = ct.input_output_response(sys, t, 0, X0=[0.2, 0.0, *params.initial_state(), *actuator_memory()])
    df = resp.to_pandas()
    assert {"time", "x", "x_dot", "u"} <= set(df.columns) and len(df) == 101
    ref = hosmc.simulate(hosmc.inverted_pendulum(), params, x0=(0.2, 0.0), T=0.1, Ts=1e-3)
    assert np.array_equal(df["x"].to_numpy(), ref["x"])
    cplt = resp.plot()
    assert len(cplt.lines.flatten()) > 0 or len(cplt.axes.flatten()) > 0


def test_closed_loop_input_is_an_input_channel_disturbance():
    """w = 5 N held over every period is exactly d_u = constant(5) in hosmc.simulate."""
    params = hosmc.APIDTOSMC()
    plant = hosmc.inverted_pendulum()
    t = np.arange(201) * 1e-3
    sys = closed_loop_nlsys(plant, params, 1e-3)
    resp = ct.input_output_response(sys, t, 5.0, X0=[0.3, 0.0, *params.initial_state(), *actuator_memory()])
    ref = hosmc.simulate(plant, params, x0=(0.3, 0.0), T=0.2, Ts=1e-3, d_u=hosmc.constant(5.0))
    assert np.array_equal(resp.outputs[0], ref["x"]) and np.array_equal(resp.outputs[2], ref["u"])


def test_env_episode_after_a_plant_error_starts_clean():
    """A plant function that raised ends the episode as user_error; the next episode is not tainted."""
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class P:
        k: float = 1.0

    def F(t, x, xd, p):
        if x > 0.3:
            raise ValueError("too far")
        return -p.k * x

    env = SlidingModeEnv(hosmc.Plant("spring", F, lambda t, x, xd, p: 1.0, P()), Ts=1e-3, T=0.2, x0=(0.0, 0.0),
                         x0_spread=(0.0, 0.0))  # fmt: skip
    env.reset()
    for _ in range(200):
        _, _, term, trunc, info = env.step(np.array([50.0]))
        if term or trunc:
            break
    assert term and info["status"] == "user_error"
    env.reset()
    _, _, term, trunc, info = env.step(np.array([0.0]))
    assert info["status"] == "ok" and not term
