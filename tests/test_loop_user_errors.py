"""A user plant that raises or cannot work: a failure status naming the function, never a silent success.

Compiled, numba swallows an exception raised inside a first-class function (it prints "Exception ignored"
and returns 0.0); the plant wrappers count such calls, so the run stops as ``user_error``. The same cases run
in plain Python (``HOSMC_DISABLE_JIT=1``) in a child process and must end the same way. A function that
cannot work at all (a missing field, a wrong return type) is refused before compiling, naming it.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import dataclass

import numpy as np
import pytest

import hosmc
import hosmc._jit
from hosmc.plant import PlantFunctionError
from hosmc.results import Reason, Status
from hosmc.validation import InputError


@dataclass(frozen=True)
class ArmParams:
    m: float = 1.0
    l: float = 0.5
    b: float = 0.1


def arm_F(t, x, xd, p):
    if x > 0.5:
        raise ValueError("arm beyond its stop")
    return -p.b * xd


def arm_G(t, x, xd, p):
    return 1.0 / (p.m * p.l)


def arm_G_raising(t, x, xd, p):
    if t >= 0.25:
        raise RuntimeError("G gave up")
    return 1.0 / (p.m * p.l)


def arm_valid_raising(t, x, xd, p):
    if x > 0.2:
        raise ValueError("valid gave up")
    return True


def nominal_F_raising(t, x, xd, p):
    if p.b > 0.15:  # only with the nominal parameters (b = 0.2)
        raise ValueError("nominal model gave up")
    return -p.b * xd


#: a lookup table of the plant's: x beyond 0.3 reads past its end
ARM_TABLE = np.array([0.0, -0.01, -0.02])


def arm_F_table(t, x, xd, p):
    return ARM_TABLE[int(x * 10.0)] - p.b * xd


def arm_F_none(t, x, xd, p):
    if x > 0.3:
        return None  # a path without a number: the plant's error, never the controller's
    return -p.b * xd


def _arm(F=arm_F, G=arm_G, valid=None, **kw):
    return hosmc.Plant("arm", F, G, ArmParams(), valid=valid, **kw)


def _push(plant, specialize=False):
    """Open loop, 1 N from rest: x'' = u / (m l) - b x' / ... = 2 while F holds (b x' is small): x ~ t^2."""
    return hosmc.simulate(plant, hosmc.OpenLoop(u0=1.0), x0=(0.0, 0.0), T=2.0, Ts=1e-3, specialize=specialize)


@pytest.mark.parametrize("specialize", [False, True])
def test_F_that_raises_is_a_user_error_with_time_state_and_function(specialize, capfd):
    res = _push(_arm(), specialize)
    assert res.status == Status.USER_ERROR == "user_error"
    assert not res.ok and not res.success
    assert res.reason is Reason.F_RAISED
    assert "F raised" in res.fail_reason and "plant 'arm'" in res.fail_reason
    # x ~ t^2 passes 0.5 near t = 0.71 s; the run stops at the start of the sub-step whose RK4 stages
    # reached x > 0.5, with the state there (still <= 0.5, finite); the sample before is recorded
    x, xd = res.state_fail
    assert 0.5 - 2e-3 < x <= 0.5 and math.isfinite(xd)
    assert 0.70 < res.t_fail < 0.72
    assert res.t_fail == res.t[-1]  # n_sub = 1: the sub-step starts at the last recorded sample
    assert (res["x"][-1], res["x_dot"][-1]) == res.state_fail
    assert "user_error" in res.message and "F raised" in res.message
    assert "Exception ignored" not in capfd.readouterr().err  # not hundreds of lines on stderr


def test_compiled_default_path_keeps_the_exception_text():
    res = _push(_arm())
    assert "ValueError: arm beyond its stop" in res.fail_reason


@pytest.mark.parametrize(
    ("kw", "reason", "t_max"),
    [
        ({"G": arm_G_raising}, Reason.G_RAISED, 0.25),
        ({"valid": arm_valid_raising}, Reason.VALID_RAISED, 0.46),
    ],
)
def test_G_and_valid_that_raise_name_their_function(kw, reason, t_max):
    a = _push(_arm(**kw))
    b = _push(_arm(**kw), specialize=True)
    for res in (a, b):
        assert res.status == "user_error" and res.reason is reason
        assert f"{reason.function} raised" in res.fail_reason
        assert 0.0 < res.t_fail <= t_max
    assert a.t_fail == b.t_fail and a.state_fail == b.state_fail
    for k in a.signals:
        assert np.array_equal(a[k], b[k], equal_nan=True), k


def test_nominal_model_that_raises_stops_at_that_sample():
    plant = _arm(F=nominal_F_raising).with_nominal(b=0.2)
    res = hosmc.simulate(plant, "smc", x0=(0.1, 0.0), T=1.0, Ts=1e-3)
    assert res.status == "user_error" and res.reason is Reason.F_RAISED
    assert res.t_fail == 0.0 and len(res.t) == 1
    assert math.isnan(res["u"][0])  # the sample's control is undefined, not computed from F_n = 0


def test_batch_reports_user_errors_with_reason():
    from hosmc.batch import run_batch

    ok = hosmc.simulator.prepare(_arm(), hosmc.OpenLoop(u0=0.1), x0=(0.0, 0.0), T=2.0, Ts=1e-3)
    bad = hosmc.simulator.prepare(_arm(), hosmc.OpenLoop(u0=1.0), x0=(0.0, 0.0), T=2.0, Ts=1e-3)
    res = run_batch([ok, bad], keep_traces=True, hf_share=False)
    assert list(res.status_name) == ["ok", "user_error"]
    assert res.reason.tolist() == [Reason.OK, Reason.F_RAISED]
    assert res.fail_reason[0] == "" and "F raised" in res.fail_reason[1]
    single = hosmc.simulator.run_setup(bad)
    assert res.traces[1].t_fail == single.t_fail == res.t_fail[1]
    assert res.traces[1].state_fail == single.state_fail


# -- refused before compiling -------------------------------------------------------------------------


def test_missing_field_is_named_before_compiling():
    def F(t, x, xd, p):
        return -p.bb * xd

    with pytest.raises(PlantFunctionError) as err:
        _push(_arm(F=F))
    msg = str(err.value)
    assert msg == "plant 'arm': F reads 'p.bb', which is not a field of ArmParams; fields: m, l, b"
    assert isinstance(err.value, InputError) and err.value.function == "F"
    assert "\n" not in msg


@pytest.mark.parametrize(
    ("which", "fn", "got"),
    [
        ("F", lambda t, x, xd, p: np.array([1.0]), "ndarray"),
        ("G", lambda t, x, xd, p: None, "NoneType"),
        ("G", lambda t, x, xd, p: (1.0, 2.0), "tuple"),
        ("valid", lambda t, x, xd, p: "yes", "str"),
    ],
)
def test_wrong_return_type_is_named(which, fn, got):
    kw = {"F": arm_F, "G": arm_G, "valid": None} | {which: fn}
    plant = hosmc.Plant("arm", kw["F"], kw["G"], ArmParams(), valid=kw["valid"])
    pattern = rf"^plant 'arm': {which} must return a (real number|bool), got {got}$"
    with pytest.raises(PlantFunctionError, match=pattern):
        plant.compile()


def test_name_error_is_named_with_the_sample_state():
    def F(t, x, xd, p):
        return undefined_thing * x  # noqa: F821

    with pytest.raises(PlantFunctionError, match=r"^plant 'arm': F raises NameError at \(0\.0, 0\.3, 0\.0\)"):
        hosmc.simulate(_arm(F=F), "smc", x0=(0.3, 0.0), T=0.01, Ts=1e-3)


def test_a_raise_at_the_sample_state_is_not_an_error_of_form():
    """An exception of the user's own (here at x0) is a runtime matter: the run reports it, not the check."""

    def F(t, x, xd, p):
        if x >= 0.0:
            raise ValueError("only negative x")
        return 0.0

    res = hosmc.simulate(_arm(F=F), hosmc.OpenLoop(), x0=(0.0, 0.0), T=0.01, Ts=1e-3)
    assert res.status == "user_error" and res.t_fail == 0.0


# -- divergence stays divergence ------------------------------------------------------------------


@dataclass(frozen=True)
class CubicParams:
    k: float = 1e6


def cubic_F(t, x, xd, p):
    # math.cos(inf) raises "math domain error" in plain Python (and is NaN compiled): once the RK4 stages
    # overflow, that is divergence, not a user error
    return p.k * x * x * x + 0.0 * math.cos(x)


def cubic_G(t, x, xd, p):
    return 1.0


def test_overflowing_state_is_diverged_not_a_user_error():
    plant = hosmc.Plant("cubic", cubic_F, cubic_G, CubicParams())
    res = hosmc.simulate(plant, hosmc.OpenLoop(), x0=(10.0, 0.0), T=1.0, Ts=1e-2, blowup=math.inf)
    assert res.status == "diverged" and res.reason is Reason.STATE_DIVERGED
    assert res.fail_reason == "state non-finite or beyond blowup"


# -- the plain-Python path ends the same way --------------------------------------------------------

CHILD = r"""
import json, math, sys
sys.path.insert(0, sys.argv[1])
import hosmc, hosmc._jit
import test_loop_user_errors as T
assert not hosmc._jit.JIT_ENABLED
out = {}
r = T._push(T._arm()); out["F"] = [r.status.value, r.t_fail, list(r.state_fail), r.fail_reason]
r = T._push(T._arm(G=T.arm_G_raising)); out["G"] = [r.status.value, r.t_fail, list(r.state_fail), r.fail_reason]
r = T._push(T._arm(F=T.arm_F_table)); out["table"] = [r.status.value, r.t_fail, list(r.state_fail), r.fail_reason]
r = T._push(T._arm(F=T.arm_F_none)); out["none"] = [r.status.value, r.t_fail, list(r.state_fail), r.fail_reason]
plant = hosmc.Plant("cubic", T.cubic_F, T.cubic_G, T.CubicParams())
r = hosmc.simulate(plant, hosmc.OpenLoop(), x0=(10.0, 0.0), T=1.0, Ts=1e-2, blowup=math.inf)
out["cubic"] = [r.status.value, r.t_fail, r.fail_reason]
# G = 0: every controller divides by G_n; plain Python raises ZeroDivisionError inside the controller
from dataclasses import dataclass
plant = hosmc.Plant("no_input", lambda t, x, xd, p: -p.b * x, lambda t, x, xd, p: 0.0, T.ArmParams())
r = hosmc.simulate(plant, hosmc.SMC(), x0=(1.0, 0.0), T=1.0, Ts=1e-3)
out["zero_div"] = [r.status.value, r.t_fail, r.fail_reason]
print(json.dumps(out))
"""


@pytest.mark.skipif(not hosmc._jit.JIT_ENABLED, reason="this process must run compiled")
def test_plain_python_path_gives_the_same_statuses():
    here = os.path.dirname(__file__)
    env = dict(os.environ, HOSMC_DISABLE_JIT="1")
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, here], env=env, capture_output=True, text=True, timeout=300
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    plain = json.loads(proc.stdout.strip().splitlines()[-1])
    compiled_F = _push(_arm())
    assert plain["F"][:3] == ["user_error", compiled_F.t_fail, list(compiled_F.state_fail)]
    assert "ValueError: arm beyond its stop" in plain["F"][3]
    compiled_G = _push(_arm(G=arm_G_raising))
    assert plain["G"][:3] == ["user_error", compiled_G.t_fail, list(compiled_G.state_fail)]
    assert "RuntimeError: G gave up" in plain["G"][3]
    assert plain["cubic"][0] == "diverged" and plain["cubic"][2] == "state non-finite or beyond blowup"
    assert plain["zero_div"] == ["diverged", 0.0, "non-finite control"]
    # a read past the end of a table: an IndexError on both paths, never garbage and "ok" compiled
    for specialize in (False, True):
        compiled_table = _push(_arm(F=arm_F_table), specialize=specialize)
        assert plain["table"][:3] == ["user_error", compiled_table.t_fail, list(compiled_table.state_fail)]
        assert compiled_table.status == "user_error" and "F" in compiled_table.fail_reason
    assert "IndexError" in plain["table"][3]
    # F returning None: the plant's user_error at the same sample on every path (it was blamed on the controller)
    for specialize in (False, True):
        compiled_none = _push(_arm(F=arm_F_none), specialize=specialize)
        assert plain["none"][:3] == ["user_error", compiled_none.t_fail, list(compiled_none.state_fail)]
        assert compiled_none.fail_reason.startswith("plant 'arm': F raised")
    assert "F returned None" in _push(_arm(F=arm_F_none)).fail_reason


# -- a controller that raises is the user's error: the run stops with a status, never a silent success ---


def bad_step(cp, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    if t > 0.1:
        raise ValueError("controller gave up")
    return -cp[0] * x


@dataclass(frozen=True)
class RaisingController(hosmc.controllers.ControllerParams):
    NAME = "raising"
    LABEL = "raising"
    step = staticmethod(bad_step)
    k: float = 10.0

    def initial_state(self):
        return np.zeros(0)


def late_kernel(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    info[0] = x
    if t > 0.1:
        raise ValueError("kernel gave up")
    return -p.k * x


@dataclass(frozen=True)
class RaisingKernel(hosmc.controllers.ControllerParams):
    """The same failure written as a ``kernel`` (the attribute view) rather than a packed ``step``."""

    NAME = "raising_kernel"
    LABEL = "raising kernel"
    INFO_NAMES = ("x_seen",)
    kernel = staticmethod(late_kernel)
    k: float = 10.0

    def initial_state(self):
        return np.zeros(0)


def _raising_run(ctrl, specialize=False):
    return hosmc.simulate(hosmc.inverted_pendulum(), ctrl, x0=(0.1, 0.0), T=0.3, Ts=1e-3, specialize=specialize)


@pytest.mark.parametrize("specialize", [False, True])
@pytest.mark.parametrize("ctrl", [RaisingController(), RaisingKernel()], ids=["step", "kernel"])
def test_controller_that_raises_stops_the_run_as_user_error(ctrl, specialize, capfd):
    r = _raising_run(ctrl, specialize)
    assert r.status == "user_error" and r.reason is hosmc.results.Reason.CONTROLLER_RAISED
    assert r.t_fail == pytest.approx(0.101)  # the first sample with t > 0.1, with the state there
    # the failing sample is recorded with its state and an undefined (NaN) control, as for the nominal model
    assert len(r.t) == 102 and r.state_fail == (r.signals["x"][-1], r.signals["x_dot"][-1])
    assert np.isnan(r.signals["u"][-1]) and np.all(np.isfinite(r.signals["u"][:-1]))
    assert r.fail_reason.startswith(f"controller '{ctrl.NAME}': its step raised an exception")
    assert "gave up" in r.fail_reason  # the first-class path keeps numba's text
    assert "Exception ignored" not in capfd.readouterr().err


@pytest.mark.parametrize("specialize", [False, True])
@pytest.mark.parametrize("workers", [1, None])
def test_controller_that_raises_in_a_batch_is_a_user_error(workers, specialize):
    from hosmc.batch import run_batch

    plant = hosmc.inverted_pendulum()
    setups = [
        hosmc.simulator.prepare(plant, c, x0=(0.1, 0.0), T=0.3, Ts=1e-3) for c in (RaisingController(), hosmc.SMC())
    ]
    b = run_batch(setups * 2, workers=workers, hf_share=False, specialize=specialize)
    assert list(b.status_name) == ["user_error", "ok"] * 2
    assert b.fail_reason[0].startswith("controller 'raising': its step raised") and b.fail_reason[1] == ""
    single = _raising_run(RaisingController())
    assert np.all(b.t_fail[::2] == single.t_fail)


PLAIN_CONTROLLER = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
import hosmc, hosmc._jit
import test_loop_user_errors as T
from hosmc.batch import run_batch
assert not hosmc._jit.JIT_ENABLED
out = {}
for c in (T.RaisingController(), T.RaisingKernel()):
    r = T._raising_run(c)
    out[c.NAME] = [r.status.value, r.t_fail, list(r.state_fail), r.fail_reason]
b = run_batch([hosmc.simulator.prepare(hosmc.inverted_pendulum(), T.RaisingController(), x0=(0.1, 0.0), T=0.3,
                                       Ts=1e-3)], hf_share=False)
out["batch"] = [str(b.status_name[0]), float(b.t_fail[0])]
print(json.dumps(out))
"""


@pytest.mark.skipif(not hosmc._jit.JIT_ENABLED, reason="this process must run compiled")
def test_controller_that_raises_ends_the_same_way_in_plain_python():
    env = dict(os.environ, HOSMC_DISABLE_JIT="1")
    proc = subprocess.run(
        [sys.executable, "-c", PLAIN_CONTROLLER, os.path.dirname(__file__)], env=env, capture_output=True, text=True,
        timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    plain = json.loads(proc.stdout.strip().splitlines()[-1])
    for c in (RaisingController(), RaisingKernel()):
        r = _raising_run(c)
        assert plain[c.NAME][:3] == ["user_error", r.t_fail, list(r.state_fail)]
        assert plain[c.NAME][3] == r.fail_reason  # the same text: the exception's own words
    assert plain["batch"] == ["user_error", _raising_run(RaisingController()).t_fail]
