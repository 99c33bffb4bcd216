"""Controllers by name: kernels read named fields, classes register by NAME, validators raise ParameterError."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import textwrap
from typing import ClassVar

import numpy as np
import pytest

import hosmc
from hosmc.controllers import (
    REGISTRY,
    ControllerParams,
    fields_view,
    get_controller,
    kernel_of,
    make_controller,
    njit_step_of,
    register_controller,
)
from hosmc.controllers.adaptive_pid import AdaptivePIDParams
from hosmc.plugins import PluginError
from hosmc.validation import InputError, ParameterError

# -- a user controller written against named fields --------------------------------------------------


def offset_kernel(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    """``u = big - 2 small - x``: wrong if a field were read at another field's position."""
    info[0] = p.big
    state[0] = state[0] + dt
    return p.big - 2.0 * p.small - x


@dataclasses.dataclass(frozen=True)
class BigSmall(ControllerParams):
    NAME: ClassVar[str] = "test_big_small"
    LABEL: ClassVar[str] = "big-small"
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("clock",)
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("big",)
    kernel = staticmethod(offset_kernel)

    big: float = 100.0
    small: float = 1.0

    def initial_state(self) -> np.ndarray:
        return np.zeros(1)


@dataclasses.dataclass(frozen=True)
class SmallBig(ControllerParams):
    """The same kernel, fields declared in the other order."""

    NAME: ClassVar[str] = "test_small_big"
    LABEL: ClassVar[str] = "small-big"
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("clock",)
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("big",)
    kernel = staticmethod(offset_kernel)

    small: float = 1.0
    big: float = 100.0

    def initial_state(self) -> np.ndarray:
        return np.zeros(1)


def call(step, ctrl):
    state, info = ctrl.initial_state(), np.zeros(len(ctrl.INFO_NAMES))
    u = step(ctrl.pack(), state, 0.0, 0.5, 3.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, info)
    return u, state, info


@pytest.mark.parametrize("cls", [BigSmall, SmallBig])
@pytest.mark.parametrize("path", ["python", "njit", "cfunc"])
def test_kernel_reads_fields_by_name_whatever_their_order(cls, path):
    """Packed as ``[big, small]`` or ``[small, big]``, the kernel sees ``p.big`` and ``p.small``."""
    ctrl = cls(big=10.0, small=2.0)
    step = {"python": cls.step, "njit": njit_step_of(cls), "cfunc": kernel_of(cls)}[path]
    if path == "cfunc" and not hosmc._jit.JIT_ENABLED:
        pytest.skip("first-class functions exist only when compiled")
    u, state, info = call(step, ctrl)
    assert u == 10.0 - 4.0 - 3.0 and info[0] == 10.0 and state[0] == 0.5


def test_user_controller_in_the_loop_and_in_realtime():
    """The packed-array contract is unchanged for the simulator, its specialised loop and RealtimeController."""
    plant = hosmc.inverted_pendulum()
    a = hosmc.simulate(plant, SmallBig(big=0.5, small=0.0), x0=(0.1, 0.0), T=0.05, Ts=1e-3, specialize=False)
    b = hosmc.simulate(plant, SmallBig(big=0.5, small=0.0), x0=(0.1, 0.0), T=0.05, Ts=1e-3, specialize=True)
    np.testing.assert_array_equal(a["u"], b["u"])
    assert a["u"][0] == 0.5 - 0.1 and np.array_equal(a["ctrl.big"], np.full(len(a.t), 0.5))
    rt = hosmc.RealtimeController(plant, SmallBig(big=0.5, small=0.0), 1e-3)
    assert rt.step(0.0, 0.1, 0.0) == a["u"][0]


def test_view_is_the_field_names():
    assert fields_view(hosmc.APIDTOSMC)._fields == tuple(f.name for f in dataclasses.fields(hosmc.APIDTOSMC))
    view = fields_view(hosmc.SMC)(*hosmc.SMC(K=7.0, switching="sat").pack())
    assert view.K == 7.0 and view.switching == 1.0  # options read as their numbers


def test_controllers_import_without_sources():
    """Nothing reads controller source text at import (a regex check once did, failing without sources)."""
    code = textwrap.dedent(
        """
        import inspect, linecache
        def no_source(*a, **k):
            raise OSError("could not get source code")
        inspect.getsource = inspect.getsourcelines = inspect.findsource = no_source
        import hosmc
        r = hosmc.simulate(hosmc.inverted_pendulum(), "apid_tosmc", x0=(0.1, 0.0), T=0.01, Ts=1e-3)
        print(r.status)
        """
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "ok"


# -- the shared adaptive PID part -------------------------------------------------------------------------


@pytest.mark.parametrize("cls", [hosmc.APIDTOSMC, hosmc.APIDSOSMC])
def test_adaptive_pid_part_is_shared(cls):
    """Both adaptive controllers take gains, projection and ideal gains from one definition."""
    assert issubclass(cls, AdaptivePIDParams)
    shared = {f.name for f in dataclasses.fields(AdaptivePIDParams)}
    assert shared == {
        "gamma_p", "gamma_i", "gamma_d", "k_p_hat0", "k_i_hat0", "k_d_hat0", "k_d_min", "projection",
        "k_p_star", "k_i_star", "k_d_star", "anti_windup",
    }  # fmt: skip
    c = cls(k_i_hat0=3.0, k_d_star=0.5)
    assert (c.k_p_star, c.k_i_star, c.k_d_star) == (10.0, 3.0, 0.5)  # None means the initial gain
    assert list(c.initial_state()[-4:]) == [10.0, 3.0, 1.0, 0.0]  # the gains, then u_cmd
    with pytest.raises(ParameterError, match=r"'k_d_hat0' must be >= k_d_min when projection is on, got 0.05"):
        cls(k_d_hat0=0.05)
    assert cls(k_d_hat0=0.05, projection=False).k_d_hat0 == 0.05


@pytest.mark.parametrize("cls", [hosmc.APIDTOSMC, hosmc.APIDSOSMC])
def test_projection_floor_in_both_kernels(cls):
    """One step that would push k_d_hat below k_d_min stops at k_d_min (and does not without projection)."""
    on, off = cls(gamma_d=50.0, k_d_min=0.9), cls(gamma_d=50.0, k_d_min=0.9, projection=False)
    kd = []
    for c in (on, off):
        state, info = c.initial_state(), np.zeros(len(c.INFO_NAMES))
        # e' = -1 with a large surface derivative: k_d_hat' = gamma_d e' w is strongly negative
        njit_step_of(cls)(c.pack(), state, 0.0, 1e-2, 0.0, -1.0, 0.0, 0.0, 0.0, 10.0, 1.0, 0.0, info)
        kd.append(state[cls.STATE_NAMES.index("k_d_hat")])
    assert kd[0] == 0.9 and kd[1] < 0.9


# -- validation -----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "parameter", "problem", "value"),
    [
        (lambda: hosmc.APIDTOSMC(k3=-1.0), "k3", "be >= 0", -1.0),
        (lambda: hosmc.APIDSOSMC(gamma_i=0.0), "gamma_i", "be > 0 (it divides V, Eq. 9)", 0.0),
        (lambda: hosmc.ATOSMC(k_d=np.float32(0.0)), "k_d", "be > 0 (it divides the control)", 0.0),
        (lambda: hosmc.SMC(K=float("inf")), "K", "be finite", float("inf")),
        (lambda: hosmc.SMC(K=True), "K", "be a real number", True),
        (lambda: hosmc.SMC(switching="tanh"), "switching", "be one of 'sign', 'sat'", "tanh"),
        (lambda: hosmc.APIDTOSMC(projection=1), "projection", "be one of True, False", 1),
    ],
)
def test_validators_raise_parameter_error(make, parameter, problem, value):
    with pytest.raises(ParameterError) as err:
        make()
    e = err.value
    assert e.parameter == parameter and e.problem == problem and e.value == value
    assert e.owner in {"APID-TOSMC", "APID-SOSMC", "ATOSMC", "SMC"}


def test_numpy_scalars_are_numbers():
    """NumPy scalars of any width are accepted and stored as the Python numbers they hold."""
    c = hosmc.APIDTOSMC(k3=np.float32(40.0), beta1=np.int64(0), projection=np.bool_(False))
    assert c == hosmc.APIDTOSMC(k3=40.0, beta1=0, projection=False)
    assert type(c.k3) is float and type(c.projection) is bool
    np.testing.assert_array_equal(c.pack(), hosmc.APIDTOSMC(k3=40.0, beta1=0.0, projection=False).pack())


def test_unknown_names_are_input_errors():
    with pytest.raises(InputError, match=r"unknown controller 'nope'; valid: .*apid_tosmc"):
        get_controller("nope")
    with pytest.raises(InputError, match=r"unknown parameter 'bogus' for controller 'smc'"):
        make_controller("smc", bogus=1.0)


# -- register_controller ------------------------------------------------------------------------------------


@pytest.fixture
def registered():
    before = dict(REGISTRY.items())
    yield
    for name in list(REGISTRY):
        if name not in before:
            del REGISTRY[name]


def test_register_controller_makes_it_usable_by_name(registered):
    assert register_controller(BigSmall) is BigSmall
    assert register_controller(BigSmall) is BigSmall  # again: nothing changes
    assert get_controller("test_big_small") is BigSmall and "test_big_small" in hosmc.CONTROLLERS
    res = hosmc.simulate(hosmc.inverted_pendulum(), "test_big_small", x0=(0.0, 0.0), T=0.01, Ts=1e-3)
    assert res["u"][0] == 100.0 - 2.0


def test_register_controller_refuses_a_taken_name(registered):
    @dataclasses.dataclass(frozen=True)
    class Impostor(hosmc.SMC):
        pass

    with pytest.raises(PluginError, match=r"controller name 'smc' is taken by hosmc.controllers.smc.SMC"):
        register_controller(Impostor)
    assert get_controller("smc") is hosmc.SMC


def _bad(**attrs):
    base = {"NAME": "test_bad", "LABEL": "bad", "kernel": staticmethod(offset_kernel), "__annotations__": {}}
    base.update(attrs)
    return dataclasses.dataclass(frozen=True)(type("Bad", (ControllerParams,), base))


@pytest.mark.parametrize(
    ("cls", "message"),
    [
        (dict, "must be a subclass of hosmc.controllers.ControllerParams"),
        (type("Plain", (ControllerParams,), {"NAME": "plain", "LABEL": "p"}), "must be decorated with @dataclasses"),
        (_bad(NAME="not a name"), "NAME must be an identifier"),
        (_bad(LABEL=""), "LABEL must be a non-empty string"),
        (_bad(kernel=None), "has no step kernel; set kernel = staticmethod(my_kernel)"),
        (_bad(INFO_NAMES=["big"]), "INFO_NAMES must be a tuple of identifiers"),
        (_bad(STATE_NAMES=("a", "a")), "STATE_NAMES repeats a name"),
        (_bad(STATE_NAMES=("clock",), initial_state=lambda self: np.zeros(0)), "initial_state() has 0 entries"),
        (_bad(OPTIONS={"mode": {"a": 0.0}}), "OPTIONS name no field: mode"),
    ],
)
def test_register_controller_explains_what_is_wrong(registered, cls, message):
    with pytest.raises(PluginError) as err:
        register_controller(cls)
    assert message in str(err.value)
    assert "\n" not in str(err.value)
    assert "test_bad" not in REGISTRY


def _with_space(space):
    """A copy of SMC under a test name declaring ``space`` as its default search space."""
    return dataclasses.dataclass(frozen=True)(type("Spaced", (hosmc.SMC,), {"NAME": "test_bad", "TUNE_SPACE": space}))


@pytest.mark.parametrize(
    ("space", "message"),
    [
        ([("K", (1.0, 2.0, True))], "controller Spaced: TUNE_SPACE must be a dict {field: (low, high, log)}"),
        ({"Kx": (1.0, 2.0, True)}, "TUNE_SPACE['Kx'] is not a field; numeric fields: lam, K, k_s, phi"),
        ({"switching": (0.0, 1.0, False)}, "TUNE_SPACE['switching'] is an option, not a number"),
        ({"K": (1.0, 2.0)}, "TUNE_SPACE['K'] must be a tuple (low, high, log), got (1.0, 2.0)"),
        ({"K": (1.0, 2.0, 1)}, "TUNE_SPACE['K']: log must be True or False, got 1"),
        ({"K": ("1", 2.0, True)}, "controller Spaced: TUNE_SPACE['K'] parameter 'low' must be a real number, got '1'"),
        ({"K": (1.0, math.inf, False)}, "controller Spaced: TUNE_SPACE['K'] parameter 'high' must be finite, got inf"),
        ({"K": (2.0, 1.0, False)}, "TUNE_SPACE['K']: high: must be > low = 2.0, got (2.0, 1.0, False)"),
        ({"K": (-1e308, 1e308, False)}, "TUNE_SPACE['K']: high: high - low must be a finite number"),
        ({"k_s": (0.0, 1e2, True)}, "TUNE_SPACE['k_s']: low: must be > 0 on a log scale (log = true)"),
    ],
)
def test_register_controller_refuses_a_default_search_space_tune_could_not_search(registered, space, message):
    """The space is checked where it is declared, with the rule a study's [tune.params] follows, so the error
    names the class and the entry (before, a bad entry surfaced only in `hosmc tune`, keyed by a study key
    the user never wrote)."""
    with pytest.raises(PluginError) as err:
        register_controller(_with_space(space))
    assert message in str(err.value)
    assert "\n" not in str(err.value)
    assert "test_bad" not in REGISTRY

