"""The supervisor: the switching rule with hysteresis at the right samples, the inactive law's state (held,
restarted at entry), its layouts, compiled and plain-Python steps alike, and the swing-up and catch of a
cart-pole from hanging."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pickle
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

from hosmc import _jit
from hosmc.controllers.supervisor import Supervisor, Switch, mode_switches, supervisor_class, switch_times, wrap_angle
from hosmc.controllers.swing_up import EnergySwingUp
from hosmc.controllers.underactuated import UA_STEP_SIG, UnderactuatedLaw, counted_ua_step
from hosmc.loop_table import with_controller_counter
from hosmc.validation import InputError, ParameterError


# -- test doubles: two laws that say which of them ran ----------------------------------------------------
def counter_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN201
    info[0] = state[0]
    state[0] += 1.0
    u[0] = cp[0]
    return 0.0


@dataclass(frozen=True)
class Counter(UnderactuatedLaw):
    """TEST DOUBLE: ``u = c``; its state counts the samples it ran."""

    NAME: ClassVar[str] = "test_counter"
    LABEL: ClassVar[str] = "Counter"
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("n",)
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("n",)
    ua_kernel = staticmethod(counter_step)
    c: float = -1.0

    def initial_state(self) -> np.ndarray:
        return np.zeros(1)


def integral_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN201
    v = state[0]
    info[0] = v
    info[1] = q[1]
    state[0] = v + dt * cp[1]
    u[0] = v
    return 0.0


@dataclass(frozen=True)
class Integral(UnderactuatedLaw):
    """TEST DOUBLE: an integrator ``v' = rate`` from ``v0`` (as a super-twisting integral), ``u = v``."""

    NAME: ClassVar[str] = "test_integral"
    LABEL: ClassVar[str] = "Integral"
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("v",)
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("v", "theta_seen")
    ua_kernel = staticmethod(integral_step)
    v0: float = 0.7
    rate: float = 100.0

    def initial_state(self) -> np.ndarray:
        return np.array([self.v0])


def linear_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN201
    ex, eth = q[0] - R[0, 0], q[1] - R[1, 0]
    exd, ethd = q_dot[0] - R[0, 1], q_dot[1] - R[1, 1]
    u[0] = -(cp[0] * ex + cp[1] * eth + cp[2] * exd + cp[3] * ethd)
    info[0] = u[0]
    return 0.0


@dataclass(frozen=True)
class LinearFeedback(UnderactuatedLaw):
    """TEST DOUBLE (not a hosmc law): ``u = -K (e_x, e_theta, e_x', e_theta')``, gains from an LQR design on
    the upright linearisation computed in the test."""

    NAME: ClassVar[str] = "test_linear_feedback"
    LABEL: ClassVar[str] = "Linear feedback"
    STATE_NAMES: ClassVar[tuple[str, ...]] = ()
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("u",)
    ua_kernel = staticmethod(linear_step)
    k_x: float = 0.0
    k_th: float = 0.0
    k_xd: float = 0.0
    k_thd: float = 0.0

    def initial_state(self) -> np.ndarray:
        return np.zeros(0)


DT = 1e-3
#: a scripted pole angle, sample by sample, and the mode the rule must give (theta_on 0.3, theta_off 0.6)
SCRIPT = [
    (2.0, 0), (0.9, 0), (0.31, 0),
    (0.29, 1),  # catch: the first sample below theta_on
    (0.35, 1), (0.29, 1), (0.5, 1), (0.2, 1), (0.59, 1), (0.6, 1),  # in the band: no switch
    (0.61, 0),  # release: the first sample above theta_off
    (0.5, 0), (0.35, 0), (0.45, 0),  # in the band from above: still first
    (-0.1, 1),  # catch again (|wrap| < theta_on)
    (2 * math.pi + 0.05, 1),  # a full turn later: wrapped, 0.05
    (-2 * math.pi - 0.7, 0),  # wrapped -0.7: release
]  # fmt: skip


def run_script(step, sup):  # noqa: ANN001, ANN201
    cp = sup.pack()
    state = sup.initial_state()
    info = np.zeros(len(type(sup).INFO_NAMES))
    R = np.zeros((2, 3))
    rows = []
    for k, (th, _) in enumerate(SCRIPT):
        u = np.zeros(1)
        step(cp, state, k * DT, DT, np.array([0.0, th]), np.zeros(2), R, np.zeros(2), np.ones((2, 1)), np.zeros(1),
             u, info)  # fmt: skip
        rows.append((info.copy(), state.copy(), u[0]))
    return rows


@pytest.fixture(scope="module")
def sup():
    return Supervisor(Counter(c=-1.0), Integral(v0=0.7, rate=100.0), theta_on=0.3, theta_off=0.6)


@pytest.fixture(scope="module")
def compiled(sup):
    return _jit.njit(type(sup).ua_kernel)


def expected_modes():
    return [m for _, m in SCRIPT]


@pytest.mark.parametrize("jit", [False, True])
def test_switches_at_the_right_samples_with_hysteresis(sup, compiled, jit):
    rows = run_script(compiled if jit else type(sup).ua_kernel, sup)
    modes = [int(info[0]) for info, _, _ in rows]
    assert modes == expected_modes()
    t = np.arange(len(SCRIPT)) * DT
    sw = mode_switches(t, [info[0] for info, _, _ in rows])
    # four switches only, though theta crossed theta_on six times inside the band
    assert [(s.k, s.before, s.after) for s in sw] == [(3, 0, 1), (10, 1, 0), (14, 0, 1), (16, 1, 0)]
    assert sw[0].t == t[3]


def test_active_law_computes_u_and_inactive_state_is_held_then_restarted(sup, compiled):
    rows = run_script(compiled, sup)
    names = type(sup).INFO_NAMES
    assert names == ("mode", "first_n", "second_v", "second_theta_seen")
    assert type(sup).STATE_NAMES == ("mode", "first_n", "second_v")
    n_first = 0
    v_expected = None
    for k, (info, state, u) in enumerate(rows):
        mode = SCRIPT[k][1]
        entered = k > 0 and SCRIPT[k - 1][1] != mode
        if mode == 0:
            if entered:
                n_first = 0  # restarted from its initial state when it takes over again
            assert u == -1.0
            assert info[1] == n_first  # the counter ran once per first-mode sample
            n_first += 1
            assert np.isnan(info[2:]).all()  # the inactive law computed nothing
        else:
            if entered:
                v_expected = 0.7  # restarted from its initial state at every catch, not from where it stopped
            assert u == pytest.approx(v_expected, abs=1e-15)
            assert info[2] == u
            assert np.isnan(info[1])
            v_expected += DT * 100.0
        assert state[1] == n_first  # the first law's state, held while the second runs
        if mode == 0 and k > 3:
            assert state[2] == pytest.approx(v_expected, abs=1e-15)  # the second's, held while the first runs
    # at the second catch the integral had reached 0.7 + 7 * 0.1 before; it restarted from 0.7
    assert rows[14][2] == 0.7


def test_laws_see_the_wrapped_angle_unless_told_otherwise(sup, compiled):
    rows = run_script(compiled, sup)
    assert rows[15][0][3] == pytest.approx(0.05, abs=1e-12)  # the catch law saw 2 pi + 0.05 as 0.05
    raw = dataclasses.replace(sup, wrap_laws=False)
    rows = run_script(_jit.njit(type(raw).ua_kernel), raw)
    assert rows[15][0][3] == 2 * math.pi + 0.05
    assert [int(r[0][0]) for r in rows] == expected_modes()  # the rule wraps either way


def test_first_class_function_of_the_loops_signature(sup):
    """Compiled as a numba first-class function of UA_STEP_SIG, called as the loop calls it."""
    cf = _jit.cfunc(UA_STEP_SIG, type(sup).ua_kernel, cache=False)

    @_jit.njit
    def call(fn, cp, state, q, R, F, G, u, info):  # noqa: ANN001, ANN202
        return fn(cp, state, 0.0, DT, q, np.zeros(2), R, F, G, np.zeros(1), u, info)

    cp, state = sup.pack(), sup.initial_state()
    u, info = np.zeros(1), np.zeros(4)
    R = np.zeros((2, 3))
    for th, mode in SCRIPT[:5]:
        call(cf, cp, state, np.array([0.0, th]), R, np.zeros(2), np.ones((2, 1)), u, info)
        assert info[0] == mode
    assert u[0] == pytest.approx(0.7 + DT * 100.0)


#: a short supervised run on hosmc's cart-pole that catches after a few samples: both laws act in it
SHORT = {"x0": ((0.0, 0.4), (0.0, -2.0)), "T": 0.2, "Ts": 2e-3}


def test_plain_python_mode_gives_the_same_bits(sup, compiled):
    """Under HOSMC_DISABLE_JIT=1 the generated step runs the plain kernels: the same modes, inputs, states, and
    a supervised run through :func:`hosmc.simulate` gives the compiled run's bits."""
    import hosmc
    from hosmc.cart_pole import cart_pole

    K = tuple(float(k) for k in _lqr_of(cart_pole()))
    code = (
        "import json, numpy as np, test_supervisor as ts, hosmc\n"
        "from hosmc import _jit\n"
        "from hosmc.cart_pole import cart_pole\n"
        "assert not _jit.JIT_ENABLED\n"
        "s = ts.Supervisor(ts.Counter(c=-1.0), ts.Integral(v0=0.7, rate=100.0), theta_on=0.3, theta_off=0.6)\n"
        "rows = ts.run_script(type(s).ua_kernel, s)\n"
        f"r = hosmc.simulate(cart_pole(), ts.Supervisor(ts.EnergySwingUp(), ts.LinearFeedback(*{K!r})), **ts.SHORT)\n"
        "print(json.dumps([[[r[0].tolist(), r[1].tolist(), r[2]] for r in rows],\n"
        "                  [r['q'].tolist(), r['u'].tolist(), r['ctrl.mode'].tolist()]]))\n"
    )
    here = Path(__file__).parent
    env = dict(os.environ, HOSMC_DISABLE_JIT="1", PYTHONPATH=os.pathsep.join([str(here), *sys.path]))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300,
                         check=True)  # fmt: skip
    plain, (q, u, mode) = json.loads(out.stdout.strip().splitlines()[-1].replace("NaN", '"nan"'))
    rows = run_script(compiled, sup)
    for (info, state, uk), (p_info, p_state, p_u) in zip(rows, plain, strict=True):
        assert [("nan" if math.isnan(v) else v) for v in info.tolist()] == p_info
        assert state.tolist() == p_state
        assert uk == p_u
    res = hosmc.simulate(cart_pole(), Supervisor(EnergySwingUp(), LinearFeedback(*K)), **SHORT)
    assert res["ctrl.mode"][0] == 0.0 and res["ctrl.mode"][-1] == 1.0  # both laws acted
    assert np.array_equal(res["q"], q) and np.array_equal(res["u"], u) and np.array_equal(res["ctrl.mode"], mode)


def test_several_angle_coordinates_and_the_rate_band():
    """The rule takes the largest wrapped error of every angle coordinate; with rate_check the rates too."""
    sup = Supervisor(Counter(), Counter(c=1.0), theta_on=0.2, theta_off=0.4, angle_first=1, angle_last=2,
                     rate_check=True, rate_on=1.0, rate_off=2.0)  # fmt: skip
    step = type(sup).ua_kernel
    cp, state = sup.pack(), sup.initial_state()
    R = np.zeros((3, 3))
    R[2, 0] = math.pi  # the second angle's reference: hanging
    info = np.zeros(3)
    seq = [  # (theta1, theta2, theta1', mode)
        (0.1, math.pi + 0.3, 0.0, 0),  # theta2 is 0.3 from its reference
        (0.1, -math.pi + 0.1, 0.0, 1),  # -pi + 0.1 is 0.1 from pi after wrapping: catch
        (0.1, math.pi, 1.5, 1),  # the rate is in its band
        (0.1, math.pi, 2.5, 0),  # ... and out of it: release
        (0.1, math.pi, 1.5, 0),  # no catch with the rate above rate_on
        (0.1, math.pi, 0.5, 1),
        (0.45, math.pi, 0.5, 0),
    ]
    for th1, th2, w1, mode in seq:
        u = np.zeros(1)
        step(cp, state, 0.0, DT, np.array([0.0, th1, th2]), np.array([0.0, w1, 0.0]), R, np.zeros(3),
             np.ones((3, 1)), np.zeros(1), u, info)  # fmt: skip
        assert (info[0], u[0]) == (mode, -1.0 if mode == 0 else 1.0)


@pytest.mark.parametrize(
    "a", [0.0, 1.0, -1.0, math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 2 * math.pi + 0.1, -7.5, 100.0, 1e-300])
def test_wrap_angle(a):
    w = wrap_angle(a)
    assert -math.pi < w <= math.pi
    assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-12)
    assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-12)
    if -math.pi < a <= math.pi:
        assert w == a


def test_layout_pickle_replace_and_checks(sup):
    assert isinstance(sup, Supervisor) and type(sup) is supervisor_class(Counter, Integral)
    own = [0.3, 0.6, 1.0, -1.0, 0.0, 3.0, 6.0, 1.0]
    assert sup.pack().tolist() == [*own, -1.0, 0.7, 100.0, 0.0, 0.7]
    assert type(sup).PACKED_SIZE == len(sup.pack())
    assert sup.initial_state().tolist() == [0.0, 0.0, 0.7]
    assert pickle.loads(pickle.dumps(sup)) == sup
    other = dataclasses.replace(sup, second=Counter(c=2.0))
    assert type(other) is supervisor_class(Counter, Counter) and other.second.c == 2.0 and other.theta_on == 0.3
    d = sup.describe()
    assert d["params"]["second"]["name"] == "test_integral" and d["params"]["theta_off"] == 0.6
    with pytest.raises(ParameterError, match="theta_off"):
        Supervisor(Counter(), Counter(), theta_on=0.5, theta_off=0.4)
    with pytest.raises(ParameterError, match="second"):
        Supervisor(Counter(), 3.0)
    with pytest.raises(ParameterError, match="angle_first"):
        Supervisor(Counter(), Counter(), angle_first=0.5)
    with pytest.raises(ParameterError, match="rate_check"):
        Supervisor(Counter(), Counter(), rate_check=1.0)
    with pytest.raises(ParameterError, match="theta_on"):
        Supervisor(Counter(), Counter(), theta_on=math.nan)

    class P:
        name, n, m = "cart", 2, 1

    with pytest.raises(InputError, match="n = 2"):
        Supervisor(Counter(), Counter(), angle_first=1, angle_last=2).check_plant(P())
    Supervisor(EnergySwingUp(), Counter()).check_plant(P())
    P.n = 3
    with pytest.raises(InputError, match="3 axes"):  # the swing-up refuses the plant through the supervisor
        Supervisor(EnergySwingUp(), Counter()).check_plant(P())


def test_switch_times_of_a_result():
    class Res:
        t = np.arange(5) * 0.1
        signals = {"ctrl.mode": np.array([1.0, 1.0, 0.0, 0.0, 1.0])}

        def __getitem__(self, k):  # noqa: ANN001, ANN204
            return self.signals[k]

    assert switch_times(Res()) == (Switch(0.0, 0, 0, 1), Switch(0.2, 2, 1, 0), Switch(0.4, 4, 0, 1))
    Res.signals = {}
    with pytest.raises(InputError, match="ctrl.mode"):
        switch_times(Res())


# -- the error counter, the closed loop ------------------------------------------------------------------
def raising_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN201
    raise RuntimeError("a law that fails")


@dataclass(frozen=True)
class Raising(UnderactuatedLaw):
    """TEST DOUBLE: a law whose step raises."""

    NAME: ClassVar[str] = "test_raising"
    LABEL: ClassVar[str] = "Raising"
    ua_kernel = staticmethod(raising_step)
    a: float = 5.0


def test_the_loops_error_counter_sits_after_the_whole_packed_vector():
    """The loop appends its error counter after ``pack()``: the counted step raises that slot (not a slot of
    the laws' parameters) when a law's step raises, and leaves the parameters as they were."""
    sup = Supervisor(Integral(), Raising(), theta_on=0.3)
    cp = with_controller_counter(sup.pack())
    step = counted_ua_step(type(sup))  # the wrapper the loop compiles (plain Python here, the step inside jitted)
    args = (0.0, DT, np.array([0.0, 2.0]), np.zeros(2), np.zeros((2, 3)), np.zeros(2), np.ones((2, 1)), np.zeros(1),
            np.zeros(1), np.zeros(len(type(sup).INFO_NAMES)))  # fmt: skip
    state = sup.initial_state()
    step(cp, state, *args)  # mode 0: Integral runs
    assert cp.tolist() == [*sup.pack(), 0.0]
    args[2][1] = 0.1  # catch: the raising law runs
    with pytest.raises(RuntimeError, match="fails"):
        step(cp, state, *args)
    assert cp[-1] == 1.0
    assert cp[:-1].tolist() == sup.pack().tolist()


def _lqr_of(plant):  # noqa: ANN001, ANN202
    """LQR gain (Q = diag(1, 10, 1, 1), R = 1) of ``plant``'s linearisation at upright rest (central
    differences of its nominal model): the gains of the catch law, a test double."""
    linalg = pytest.importorskip("scipy.linalg")
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    for j in range(4):
        x = np.zeros(4)
        x[j] = 1e-6
        Fp, _ = plant.evaluate(0.0, x[:2], x[2:])
        Fm, _ = plant.evaluate(0.0, -x[:2], -x[2:])
        A[2:, j] = (Fp - Fm) / 2e-6
    _, G0 = plant.evaluate(0.0, np.zeros(2), np.zeros(2))
    B = np.vstack([np.zeros((2, 1)), G0])
    return (B.T @ linalg.solve_continuous_are(A, B, np.diag([1.0, 10.0, 1.0, 1.0]), np.eye(1)))[0]


def _in_loop_setup():
    """The underactuated loop's test cart-pole (a point-mass pole, ``J = m l^2``, no rail) and a supervisor of
    the swing-up and an LQR state feedback on it."""
    sys.path.insert(0, str(Path(__file__).parent))
    from _ua_models import LinearFeedback as UALinear
    from _ua_models import test_cart_pole

    plant = test_cart_pole()
    pole = {"m": 0.1, "l": 0.5, "g": 9.8, "J": 0.1 * 0.5**2}  # the plant's pole: a point mass at l
    return plant, Supervisor(EnergySwingUp(**pole), UALinear(*_lqr_of(plant)), theta_on=0.3, theta_off=0.6)


def test_swing_up_and_catch_in_the_loop():
    """The same task through :func:`hosmc.simulate` (the compiled loop, the supervisor as a first-class step):
    one catch, recorded by :func:`switch_times`, the pole upright and the cart within 2 m at the end."""
    import hosmc

    plant, sup = _in_loop_setup()
    res = hosmc.simulate(plant, sup, x0=((0.0, math.pi - 0.01), (0.0, 0.0)), T=10.0, Ts=2e-3)
    assert res.ok, res.message
    sw = switch_times(res)
    assert len(sw) == 1 and (sw[0].before, sw[0].after) == (0, 1), sw
    mode = res["ctrl.mode"]
    assert np.all(mode[: sw[0].k] == 0.0) and np.all(mode[sw[0].k :] == 1.0)
    assert np.isnan(res["ctrl.first_E_err"][sw[0].k :]).all() and np.isnan(res["ctrl.second_s"][: sw[0].k]).all()
    assert abs(wrap_angle(res["theta"][sw[0].k])) < 0.3 <= abs(wrap_angle(res["theta"][sw[0].k - 1]))
    assert abs(wrap_angle(res["theta"][-1])) < 1e-3 and np.abs(res["x"]).max() < 2.0


def test_knocked_out_the_pole_is_released_swung_up_and_caught_again():
    """A pulse on the pole (100 rad/s^2 for 0.1 s at t = 6 s) throws it out of the catch law's band: the
    supervisor releases it to the swing-up (above theta_off), which brings it back and hands it over again
    (measured: release at 6.63 s, catch at 8.02 s); the pole ends upright."""
    import hosmc
    from hosmc.signals import pulse, zero

    plant, sup = _in_loop_setup()
    res = hosmc.simulate(plant, sup, x0=((0.0, math.pi - 0.01), (0.0, 0.0)), T=16.0, Ts=2e-3,
                         rho=[zero(), pulse(100.0, 6.0, 0.1)])  # fmt: skip
    assert res.ok, res.message
    sw = switch_times(res)
    assert [(s.before, s.after) for s in sw] == [(0, 1), (1, 0), (0, 1)], sw
    assert sw[0].t < 6.0 < sw[1].t < sw[2].t
    th = np.abs([wrap_angle(a) for a in res["theta"]])
    assert th[sw[1].k] > 0.6 >= th[sw[1].k - 1]  # released at the first sample above theta_off
    assert abs(wrap_angle(res["theta"][-1])) < 1e-3


def test_swing_up_and_catch_on_the_cart_pole_within_its_rail():
    """On hosmc's cart-pole (Liu's parameters, theta positive towards -x, the 2.4 m rail its valid region):
    swing-up then catch by an LQR state feedback; the run ends ok (the rail is never left), the pole upright."""
    import hosmc
    from hosmc.cart_pole import cart_pole

    sys.path.insert(0, str(Path(__file__).parent))
    from _ua_models import LinearFeedback as UALinear

    plant = cart_pole()
    K = _lqr_of(plant)
    sup = Supervisor(EnergySwingUp(), UALinear(*K), theta_on=0.3, theta_off=0.6)
    x0 = ((0.0, math.pi - 0.01), (0.0, 0.0))
    res = hosmc.simulate(plant, sup, x0=x0, T=10.0, Ts=2e-3)
    assert res.ok, res.message
    sw = switch_times(res)
    assert [(s.before, s.after) for s in sw] == [(0, 1)]
    assert abs(wrap_angle(res["theta"][-1])) < 1e-3 and np.abs(res["x"]).max() < 1.0
