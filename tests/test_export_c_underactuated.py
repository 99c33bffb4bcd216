"""The exported C module of an underactuated law against the loop: bit-identical in double.

One law on the whole state of a plant with fewer inputs than axes (:mod:`hosmc.export.underactuated`, the
control stage :func:`hosmc.underactuated_loop.control_underactuated`). A run of :func:`hosmc.simulate` is
replayed sample by sample through the C step: the controller's view (``q_hat``, ``q_dot_hat``), the references
and the previous limited inputs go in, and every input, info signal and the law's state must equal the loop's
to the bit; and the C runs in the loop itself (the loop integrates the plant, the C gives the inputs), whose
trajectory must be :func:`hosmc.simulate`'s.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hosmc
from hosmc.controllers import get_controller
from hosmc.controllers.underactuated import UnderactuatedLaw, ZeroInput
from hosmc.export import CController, CVectorController, ExportError, export_c, generate_sources
from hosmc.realism import Actuator, Sensor
from hosmc.results import Reason

sys.path.insert(0, str(Path(__file__).parent))
from _ua_models import FailingLaw, LinearFeedback, test_cart_pole  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc)")

Ts = 1e-3
SRC = Path(__file__).resolve().parents[1] / "src"
X0 = ((0.2, 0.1), (0.0, 0.0))
#: a state feedback that holds the test cart-pole up over the short runs here (u = -K (q - q_d, q' - q_d'))
GAINS = dict(k1=-1.0, k2=-30.0, k3=-2.0, k4=-6.0)
#: the cart follows a sine, a force limit acts at the start (u_prev differs from u), the sensor quantises
RUN = dict(x0=X0, T=0.3, Ts=Ts, reference=[hosmc.sine(0.05, 2.0), hosmc.constant(0.0)],
           actuator=Actuator(u_max=2.0), sensor=[Sensor(quant_x=1e-4), Sensor(quant_x=1e-4)])  # fmt: skip


@pytest.fixture(scope="module")
def plant():
    return test_cart_pole()


@pytest.fixture(scope="module")
def compiled(tmp_path_factory: pytest.TempPathFactory, plant):
    """One export and compilation per law class and plant, shared by the tests of this module."""
    cache: dict = {}
    root = tmp_path_factory.mktemp("uaexport")

    def get(key: str, law, on=None) -> CVectorController:
        if key not in cache:
            cache[key] = CVectorController(law, Ts, plant=plant if on is None else on, workdir=root / key)
        return cache[key]

    return get


def replay(cc: CVectorController, res: hosmc.SimResult) -> list[int]:
    """Every sample of ``res`` through the C step (``NAME_step_model``): u, the info signals and the law's
    state bit for bit; returns the step codes."""
    (law,) = res.setup.laws
    cc.set_params(law)
    u_c = np.empty_like(res["u"])
    info = np.empty((len(res.t), len(law.INFO_NAMES)))
    codes = []
    for k in range(len(res.t)):
        before = cc.state.tolist()
        u_prev = res["u_limited"][k - 1] if k else np.zeros(cc.m)
        u_c[k] = cc.step(float(res.t[k]), res["q_hat"][k], res["q_dot_hat"][k], res["q_d"][k], res["q_d_dot"][k],
                         res["q_d_ddot"][k], u_prev=u_prev)  # fmt: skip
        info[k] = cc.info_array()
        codes.append(cc.code)
    assert u_c.view(np.int64).tolist() == res["u"].view(np.int64).tolist()
    for j, sig in enumerate(law.INFO_NAMES):
        assert np.array_equal(info[:, j], res[f"ctrl.{sig}"], equal_nan=True), sig
    # the loop's state at the end: a run that reached T does not advance it at its last sample (recorded, never
    # applied); a run that stopped did at the sample that stopped it
    final = before if res.ok else cc.state.tolist()
    assert dict(zip(law.STATE_NAMES, final, strict=True)) == res.controller_state
    return codes


def test_state_feedback_bit_identical_to_the_loop(plant, compiled) -> None:
    law = LinearFeedback(**GAINS)
    res = hosmc.simulate(plant, law, **RUN)
    assert res.ok, res.status_line()
    assert np.any(res["u"] != res["u_limited"]) and np.any(res["q_hat"] != res["q"])  # the limit, the sensor act
    assert replay(compiled("feedback", law), res) == [0] * len(res.t)
    # the C's info is one row (N_INFO): its G_n[1, 0] is the nominal model's at the controller's view
    cc = compiled("feedback", law)
    assert cc.info_array().shape == (2,) and cc.info["b2"] == res["ctrl.b2"][-1]


def test_the_law_run_by_the_loop_on_the_c_gives_the_trajectory_of_simulate(plant, compiled) -> None:
    """Closed loop: the loop (plain Python, which gives the compiled loop's bits) integrates the plant and
    calls the C step (``NAME_step`` with the loop's own F_n, G_n) as its law; q, q', u equal simulate's."""
    law = LinearFeedback(**GAINS)
    cc = compiled("feedback", law)
    res = hosmc.simulate(plant, law, **{**RUN, "T": 0.2})
    closed_loop_on_the_c(cc, res, law=f"LinearFeedback(**{GAINS!r})", plant="test_cart_pole()",
                         run="x0=((0.2, 0.1), (0.0, 0.0)), T=0.2, reference=[hosmc.sine(0.05, 2.0), "
                             "hosmc.constant(0.0)], actuator=Actuator(u_max=2.0), sensor=[Sensor(quant_x=1e-4), "
                             "Sensor(quant_x=1e-4)]")  # fmt: skip


def closed_loop_on_the_c(cc: CVectorController, res: hosmc.SimResult, *, law: str, plant: str, run: str) -> None:
    """The loop in plain Python (``HOSMC_DISABLE_JIT``) on ``plant`` with the C module ``cc`` loaded with ``law``
    (both Python expressions) as its law, run with the keywords ``run``: q, q', u equal ``res``'s bit for bit."""
    code = CLOSED_LOOP.format(tests=str(Path(__file__).parent), directory=str(cc.directory), Ts=Ts, law=law,
                              plant=plant, run=run)  # fmt: skip
    env = {**os.environ, "HOSMC_DISABLE_JIT": "1", "PYTHONPATH": str(SRC)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    q, qd, u, calls = json.loads(out.stdout.strip().splitlines()[-1])
    assert calls == len(res.t)  # every sample's input came from the C
    assert np.array_equal(np.array(u), res["u"]) and np.array_equal(np.array(q), res["q"])
    assert np.array_equal(np.array(qd), res["q_dot"])


CLOSED_LOOP = """
import json, sys
from dataclasses import dataclass
from typing import ClassVar
sys.path.insert(0, {tests!r})
import math
import numpy as np
import hosmc
from hosmc.controllers import get_controller
from hosmc.controllers.underactuated import UnderactuatedLaw
from hosmc.export import CVectorController
from hosmc.realism import Actuator, Sensor
from hosmc.controllers.supervisor import Supervisor
from hosmc.controllers.lqr_surface import lqr_surface
from _ua_models import LinearFeedback, test_cart_pole

CC = CVectorController({directory!r}, {Ts!r})
CALLS = [0]


def c_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):
    CALLS[0] += 1
    u[:] = CC.step_kernel(t, q, q_dot, R[:, 0], R[:, 1], R[:, 2], F_n, G_n, u_prev=u_prev)
    info[:] = CC.info_array()
    return 0.0


@dataclass(frozen=True)
class InC(UnderactuatedLaw):
    NAME: ClassVar[str] = "in_c"
    LABEL: ClassVar[str] = "the exported law"
    INFO_NAMES: ClassVar[tuple] = tuple(CC.manifest["info_names"])
    ua_kernel = staticmethod(c_step)

    def _validate(self):
        pass


CC.set_params({law})
res = hosmc.simulate({plant}, InC(), Ts={Ts!r}, {run})
assert res.ok, res.status_line()
print(json.dumps([res["q"].tolist(), res["q_dot"].tolist(), res["u"].tolist(), CALLS[0]]))
"""


def test_a_law_that_raises_gives_the_loops_code_nan_and_state(plant, compiled) -> None:
    """The kernel's ``raise`` is the C step's NAME_CONTROLLER_RAISED with u and info NaN, at the sample where
    the loop stops as controller_raised; the state the law advanced before it raised is the loop's."""
    law = FailingLaw(t_fail=0.05)
    res = hosmc.simulate(plant, law, **RUN)
    assert res.reason is Reason.CONTROLLER_RAISED and res.t_fail == pytest.approx(0.05)
    cc = compiled("failing", law)
    codes = replay(cc, res)
    raised = cc.manifest["step_codes"]["CONTROLLER_RAISED"]
    assert codes == [0] * (len(res.t) - 1) + [raised] and raised != 0
    assert np.isnan(cc.step(0.06, [0.0, 0.0], [0.0, 0.0])).all() and cc.code == raised


def test_a_non_finite_input_is_returned_as_the_loop_computes_it(plant, compiled) -> None:
    """A law that writes NaN did not raise: the code is OK and u is NaN, as the stage gives it to the loop
    (which then stops as non_finite_control)."""
    law = FailingLaw(t_fail=0.05, how=1.0)
    res = hosmc.simulate(plant, law, **RUN)
    assert res.reason is Reason.NON_FINITE_CONTROL
    assert replay(compiled("failing", law), res) == [0] * len(res.t)


def test_constant_input_on_a_fully_actuated_plant(compiled) -> None:
    """An underactuated law fits a plant with m = n too; ``u.shape[0]`` is the plant's m in the C."""
    arm = hosmc.two_link_arm()
    law = ZeroInput(u0=0.75)
    res = hosmc.simulate(arm, law, x0=((0.1, 0.2), (0.0, 0.0)), T=0.05, Ts=Ts)
    assert res.ok and np.all(res["u"] == 0.75)
    cc = compiled("arm_constant", law, arm)
    assert cc.underactuated and cc.m == 2
    replay(cc, res)


def test_harness_output_equals_the_library_step(plant, compiled, tmp_path) -> None:
    """The harness (compiled as the Makefile does) prints the code, u and the one row of info."""
    law = LinearFeedback(**GAINS)
    res = export_c(law, tmp_path, plant=plant)
    flags = res.manifest["cflags"]
    exe = tmp_path / "harness"
    subprocess.run([shutil.which("cc"), *flags, "-o", str(exe), str(tmp_path / f"{res.name}_harness.c"),
                    str(tmp_path / f"{res.name}.c"), "-lm"], check=True)  # fmt: skip
    rng = np.random.default_rng(5)
    rows = [[k * Ts, Ts, *rng.normal(size=11) * 0.3] for k in range(10)]  # t dt q q_dot q_d q_d_dot q_d_ddot u_prev
    text = "\n".join(" ".join(float(v).hex() for v in r) for r in rows) + "\n"
    out = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True).stdout.splitlines()
    cc = compiled("feedback", law)
    cc.set_params(law)
    for r, line in zip(rows, out, strict=True):
        u = cc.step(r[0], r[2:4], r[4:6], r[6:8], r[8:10], r[10:12], u_prev=r[12:13])
        code, *vals = line.split()
        assert int(code) == cc.code == 0 and [float.fromhex(v) for v in vals] == [*u, *cc.info_array()]


def test_float_build_follows_the_double_one(plant, compiled) -> None:
    """The module compiled in float (-DNAME_USE_FLOAT) gives the double's inputs to float precision."""
    law = LinearFeedback(**GAINS)
    res = hosmc.simulate(plant, law, **RUN)
    cf = CVectorController(compiled("feedback", law).directory, Ts, real="float")
    u = np.array([cf.step(float(res.t[k]), res["q_hat"][k], res["q_dot_hat"][k], res["q_d"][k], res["q_d_dot"][k],
                          res["q_d_ddot"][k], u_prev=res["u_limited"][k - 1] if k else None)
                  for k in range(len(res.t))])  # fmt: skip
    err = np.max(np.abs(u - res["u"]))
    assert 0.0 < err < 1e-5 * np.max(np.abs(res["u"]))  # float, not double: close, not equal


def test_loaders_and_sizes(plant, compiled, tmp_path) -> None:
    law = LinearFeedback(**GAINS)
    cc = compiled("feedback", law)
    assert cc.manifest["underactuated"] and cc.manifest["vector"]["m"] == 1
    with pytest.raises(ExportError, match="1 law of 'ua_test_feedback' expected"):
        cc.set_params([law, law])
    with pytest.raises(ExportError, match="several axes; load it with CVectorController"):
        CController(cc.directory, Ts)
    with pytest.raises(ExportError, match="is a law for a plant with several axes: export it with its plant"):
        generate_sources(law)
    # the law's check of the plant, as the loop's
    with pytest.raises(ExportError, match="written for a plant with 2 axes and 1 input; plant 'two_link_arm'"):
        generate_sources(law, plant=hosmc.two_link_arm())


# -- the shipped laws -----------------------------------------------------------------------------------------
def _shipped(module: str):  # noqa: ANN202
    """A module of the shipped underactuated plants and laws (skipped where it is not part of the tree yet)."""
    return pytest.importorskip(module, reason=f"{module} is not in this tree")


CRANE_RUN = dict(x0=((0.0, 0.0), (0.0, 0.0)), T=0.3, Ts=Ts, reference=[hosmc.constant(2.0), hosmc.constant(0.0)],
                 sensor=[Sensor(quant_x=1e-4), Sensor(quant_x=1e-4)])  # fmt: skip


@pytest.mark.parametrize("factory", ["cart_pole", "overhead_crane", "double_pendulum_cart"])
def test_shipped_plants_nominal_model_bit_identical(factory: str, compiled) -> None:
    """``NAME_model`` of each underactuated plant (its M, h, B translated, F_n = -M^-1 h and G_n = M^-1 B by
    the LU solves) gives the plant's own F_n, G_n bit for bit across the state space."""
    make = getattr(hosmc, factory, None)
    if make is None:
        pytest.skip(f"hosmc.{factory} is not in this tree")
    plant = make()
    cc = compiled(f"model_{factory}", ZeroInput(u0=0.3), plant)
    rng = np.random.default_rng(11)
    for _ in range(100):
        t = float(rng.uniform(0.0, 2.0))
        q, qd = rng.normal(size=plant.n), rng.normal(size=plant.n) * 2.0
        F, G = plant.evaluate(t, q, qd, nominal=True)
        Fc, Gc = cc.nominal(t, q, qd)
        assert Fc.view(np.int64).tolist() == F.view(np.int64).tolist()
        assert Gc.view(np.int64).tolist() == G.view(np.int64).tolist()
    assert cc.step(0.0, np.zeros(plant.n), np.zeros(plant.n)).tolist() == [0.3]


@pytest.mark.parametrize("name", ["aggregated_hsmc", "incremental_hsmc", "combining_hsmc"])
def test_hierarchical_laws_on_the_crane_bit_identical(name: str, compiled) -> None:
    """The three hierarchical laws (their gains of the crane benchmark), explicit and implicit, on the crane
    stepping to 2 m: one compiled module per law, the option loaded as a number."""
    _shipped("hosmc.controllers.hierarchical")
    crane = _shipped("hosmc.crane").overhead_crane()
    cls = get_controller(name)
    for disc in ("explicit", "implicit"):
        law = cls(discretization=disc)
        res = hosmc.simulate(crane, law, **CRANE_RUN)
        assert res.ok, res.status_line()
        assert replay(compiled(f"crane_{name}", law, crane), res) == [0] * len(res.t)


def test_lqr_surface_law_on_the_cart_pole_bit_identical(compiled) -> None:
    """The LQR-surface law with either reaching law (super-twisting, SMC with sign or boundary layer), explicit
    and implicit: the scalar kernels it calls on a parameter view are translated with it."""
    lqr = _shipped("hosmc.controllers.lqr_surface")
    pytest.importorskip("scipy")
    cart = _shipped("hosmc.cart_pole").cart_pole()
    laws = [lqr.lqr_surface(cart, discretization=d) for d in ("explicit", "implicit")]
    laws += [lqr.lqr_surface(cart, reaching="smc", K=2.0, switching=sw) for sw in ("sign", "sat")]
    laws.append(lqr.lqr_surface(cart, reaching="smc", K=2.0, discretization="implicit"))
    for law in laws:
        res = hosmc.simulate(cart, law, x0=((0.1, 0.1), (0.0, 0.0)), T=0.3, Ts=Ts, actuator=Actuator(u_max=5.0))
        assert res.ok, res.status_line()
        assert replay(compiled("cart_lqr", law, cart), res) == [0] * len(res.t)


def test_aggregated_apid_tosmc_on_the_crane_bit_identical(compiled) -> None:
    """hosmc's APID-TOSMC on the aggregated surface: the scalar law's packed step on slices of the state and
    info, with the previous limited input (a force limit acts)."""
    _shipped("hosmc.controllers.aggregated_apid")
    crane = _shipped("hosmc.crane").overhead_crane()
    for disc in ("explicit", "implicit"):
        law = get_controller("aggregated_apid_tosmc")(discretization=disc)
        res = hosmc.simulate(crane, law, x0=((-2.0, 0.0), (0.0, 0.0)), T=0.3, Ts=Ts, actuator=Actuator(u_max=100.0))
        assert res.ok, res.status_line()
        assert np.any(res["u"] != res["u_limited"])
        assert replay(compiled("crane_agg_apid", law, crane), res) == [0] * len(res.t)


def test_energy_swing_up_on_the_cart_pole_bit_identical(compiled) -> None:
    """The energy swing-up from near hanging (its energy through np.cos of a number: numba's math cos)."""
    _shipped("hosmc.controllers.swing_up")
    cart = _shipped("hosmc.cart_pole").cart_pole()
    law = get_controller("energy_swing_up")()
    res = hosmc.simulate(cart, law, x0=((0.0, 3.0), (0.0, 0.0)), T=0.3, Ts=Ts)
    assert res.ok, res.status_line()
    assert replay(compiled("cart_swing_up", law, cart), res) == [0] * len(res.t)


#: a supervised cart-pole that switches both ways in a short run: the pole starts a turn away from upright (the
#: laws see it wrapped), the angle's reference oscillates across the catch and release bands, a force limit acts
SUP_RUN = dict(x0=((0.1, 2.0 * math.pi + 0.1), (0.0, 0.0)), T=0.3, Ts=Ts,
               reference=[hosmc.constant(0.0), hosmc.sine(0.3, 30.0)], actuator=Actuator(u_max=5.0))  # fmt: skip
SUP_LAW = ("Supervisor(get_controller('energy_swing_up')(), lqr_surface(hosmc.cart_pole()), theta_on=0.15, "
           "theta_off=0.25{extra})")  # fmt: skip


def _supervisor(**extra: object):  # noqa: ANN202
    """The supervisor of SUP_LAW (the energy swing-up, then the LQR-surface law with its super-twisting state)."""
    sup = _shipped("hosmc.controllers.supervisor")
    lqr = _shipped("hosmc.controllers.lqr_surface")
    _shipped("hosmc.controllers.swing_up")
    pytest.importorskip("scipy")
    ns = {"Supervisor": sup.Supervisor, "get_controller": get_controller, "lqr_surface": lqr.lqr_surface,
          "hosmc": hosmc}  # fmt: skip
    return eval(SUP_LAW.format(extra="".join(f", {k}={v!r}" for k, v in extra.items())), ns)  # noqa: S307


@pytest.mark.parametrize("extra", [{}, {"wrap_laws": False}, {"rate_check": True, "rate_on": 2.0, "rate_off": 4.0}])
def test_supervisor_bit_identical_to_the_loop(extra: dict, compiled) -> None:
    """A supervisor's C (the two laws' translated kernels in its translated core, the switching rule, the restart
    of the law that becomes active, the wrapped view of the angles) replays the loop's run bit for bit: u, each
    law's info (NaN while inactive), the mode and the composite state. The options are numbers of one compiled
    module."""
    from hosmc.controllers.supervisor import switch_times

    cart = _shipped("hosmc.cart_pole").cart_pole()
    law = _supervisor(**extra)
    res = hosmc.simulate(cart, law, **SUP_RUN)
    assert res.ok, res.status_line()
    switches = switch_times(res)
    assert {s.after for s in switches} == {0, 1}  # caught and released
    cc = compiled("supervisor", law, cart)
    assert cc.manifest["params"] == list(type(law).PACKED_NAMES) and len(type(law).PACKED_NAMES) == len(law.pack())
    assert replay(cc, res) == [0] * len(res.t)


def test_supervisor_run_by_the_loop_on_the_c_gives_the_trajectory_of_simulate(compiled) -> None:
    cart = _shipped("hosmc.cart_pole").cart_pole()
    law = _supervisor()
    res = hosmc.simulate(cart, law, **{**SUP_RUN, "T": 0.2})
    assert res.ok, res.status_line()
    closed_loop_on_the_c(compiled("supervisor", law, cart), res, law=SUP_LAW.format(extra=""),
                         plant="hosmc.cart_pole()",
                         run="x0=((0.1, 2.0 * math.pi + 0.1), (0.0, 0.0)), T=0.2, reference=[hosmc.constant(0.0), "
                             "hosmc.sine(0.3, 30.0)], actuator=Actuator(u_max=5.0)")  # fmt: skip


# -- what a law's kernel may call: the scalar laws (their packed steps, their kernels on a view), slices ---------
_COMPOSITE = '''
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from hosmc.controllers import SMC, SuperTwisting
from hosmc.controllers.base import DISCRETIZATION, SWITCHING, fields_view
from hosmc.controllers.smc import smc_step
from hosmc.controllers.super_twisting import super_twisting_step
from hosmc.controllers.underactuated import UnderactuatedLaw, field_index

from hosmc import _jit

# the scalar laws' functions as the shipped underactuated laws call them: inlined where compiled
_SMC_STEP = _jit.njit(SMC.step, cache=False, inline="always") if _jit.JIT_ENABLED else SMC.step
_smc = _jit.njit(smc_step, cache=False, inline="always") if _jit.JIT_ENABLED else smc_step
_st = _jit.njit(super_twisting_step, cache=False, inline="always") if _jit.JIT_ENABLED else super_twisting_step
_SMC_VIEW = fields_view(SMC)
_ST_VIEW = fields_view(SuperTwisting)


def composite_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):
    if cp[_MODE] == 0.0:
        u[0] = _SMC_STEP(cp, state[1:], t, dt, q[1], q_dot[1], R[1, 0], R[1, 1], R[1, 2], F_n[1], G_n[1, 0],
                         u_prev[0], info[1:])
    elif cp[_MODE] == 1.0:
        view = _SMC_VIEW(cp[0], cp[1], cp[2], cp[3], cp[4], cp[5])
        u[0] = _smc(view, state[1:], t, dt, q[1], q_dot[1], R[1, 0], R[1, 1], R[1, 2], F_n[1], G_n[1, 0],
                        u_prev[0], info[1:4])
    else:
        view = _ST_VIEW(cp[0], cp[_ALPHA], cp[_BETA], 0.0, cp[5])
        u[0] = _st(view, state[1:], t, dt, q[1], q_dot[1], R[1, 0], R[1, 1], R[1, 2], F_n[1],
                                   G_n[1, 0], u_prev[0], info[1:])
    if cp[_MODE] != 2.0:  # SMC's three signals: the law writes the rest of its own
        info[4] = 0.0
        info[5] = 0.0
    state[0] = state[0] + dt
    info[0] = np.cos(q[1])
    return 0.0


@dataclass(frozen=True)
class Composite(UnderactuatedLaw):
    NAME: ClassVar[str] = "composite"
    LABEL: ClassVar[str] = "composite"
    OPTIONS: ClassVar[dict] = {"switching": SWITCHING, "discretization": DISCRETIZATION}
    STATE_NAMES: ClassVar[tuple] = ("time", "v", "s_prev", "c_prev", "primed")
    INFO_NAMES: ClassVar[tuple] = ("cos_theta", "s", "v", "u_eq", "u_s", "mu_hat")
    ua_kernel = staticmethod(composite_step)

    lam: float = 10.0
    K: float = 5.0
    k_s: float = 1.0
    phi: float = 0.05
    switching: str = "sign"
    discretization: str = "explicit"
    alpha: float = 4.0
    beta: float = 6.0
    mode: float = 0.0

    def _validate(self):
        pass

    def initial_state(self):
        st = SuperTwisting(lam=self.lam, alpha=self.alpha, beta=self.beta).initial_state()
        return np.concatenate([[0.0], st]).astype(np.float64)


_MODE = field_index(Composite, "mode")
_ALPHA = field_index(Composite, "alpha")
_BETA = field_index(Composite, "beta")
'''


def test_scalar_laws_called_from_a_kernel_bit_identical(plant, compiled, tmp_path_factory) -> None:
    """A law's kernel calling a scalar law three ways, translated with it: SMC's packed step on slices of the
    state and info (mode 0), SMC's kernel on a parameter view built from cp (mode 1, the same numbers), and
    super-twisting's kernel on another view bound to the same name (mode 2); np.cos of a number."""
    import importlib.util

    path = tmp_path_factory.mktemp("composite") / "ua_composite.py"
    path.write_text(_COMPOSITE)
    spec = importlib.util.spec_from_file_location("ua_composite", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    us = {}
    for mode, extra in ((0.0, {}), (1.0, {}), (2.0, {}), (0.0, {"switching": "sat"}),
                        (2.0, {"discretization": "implicit"})):  # fmt: skip
        law = mod.Composite(mode=mode, **extra)
        res = hosmc.simulate(plant, law, **RUN)
        assert res.ok, res.status_line()
        assert replay(compiled("composite", law), res) == [0] * len(res.t)
        us[mode, tuple(extra)] = res["u"]
    assert np.array_equal(us[0.0, ()], us[1.0, ()]) and not np.array_equal(us[0.0, ()], us[2.0, ()])


# -- what the translator refuses in a law's kernel ------------------------------------------------------------
_KERNELS = '''
import math


def past_u(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):
    u[0] = -cp[0] * q[1]
    u[1] = 0.0
    return 0.0


def helper_raises(v):
    if v > 1.0:
        raise ValueError("too big")
    return v


def raise_in_helper(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):
    u[0] = helper_raises(q[0])
    return 0.0


def writes_the_model(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):
    G_n[0, 0] = 2.0
    u[0] = 0.0
    return 0.0
'''


def _law(tmp_path, fn_name: str) -> UnderactuatedLaw:
    import importlib.util

    path = tmp_path / "ua_kernels.py"
    path.write_text(_KERNELS)
    spec = importlib.util.spec_from_file_location("ua_kernels", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)

    @dataclasses.dataclass(frozen=True)
    class K(UnderactuatedLaw):
        NAME = "k"
        LABEL = "k"
        ua_kernel = staticmethod(getattr(mod, fn_name))
        gain: float = 1.0

        def _validate(self) -> None:
            pass

    return K()


@pytest.mark.parametrize(
    ("fn", "line", "match"),
    [
        ("past_u", "    u[1] = 0.0", r"index 1 of an array of 1 entries \(index out of range\)"),
        ("raise_in_helper", '        raise ValueError("too big")', r"only the step of an underactuated law may raise"),
        ("writes_the_model", "    G_n[0, 0] = 2.0", r"writing into something that is not a mutable array"),
    ],
)
def test_translator_refuses_with_file_and_line(tmp_path, plant, fn: str, line: str, match: str) -> None:
    """An input past the plant's m (C would write over other memory), a raise outside the law's own kernel
    (its error flag is the kernel's), a write into the loop's model: refused, naming the file and the line."""
    law = _law(tmp_path, fn)
    lineno = _KERNELS.splitlines().index(line)  # the file starts with the string's first (empty) line
    with pytest.raises(ExportError, match=rf"ua_kernels\.py:{lineno + 1}: .*{match}"):
        generate_sources(law, plant=plant)


# -- the command line -----------------------------------------------------------------------------------------
@pytest.fixture
def registered(monkeypatch):
    """The test cart-pole and state feedback under their names, for this test only (as the shipped plants and
    laws are registered)."""
    from _ua_models import CartPoleParams

    from hosmc.controllers import REGISTRY
    from hosmc.registry import PLANTS, PlantEntry

    entry = PlantEntry("ua_test_cart_pole", CartPoleParams,
                       lambda p, nom: test_cart_pole(**vars(p)).with_nominal(**vars(nom)), "the test cart-pole")
    monkeypatch.setitem(PLANTS._items, entry.name, entry)
    monkeypatch.setitem(REGISTRY._items, LinearFeedback.NAME, LinearFeedback)


def test_cli_exports_an_underactuated_law_on_a_plant_with_fewer_inputs(registered, plant, compiled, tmp_path) -> None:
    from hosmc.cli import main

    out = tmp_path / "out"
    sets = [a for k, v in GAINS.items() for a in ("--set", f"{k}={v}")]
    argv = ["export-c", "ua_test_feedback", "--plant", "ua_test_cart_pole", *sets, "--set", "plant.m=0.12",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    cc = CVectorController(out, Ts)
    assert cc.underactuated and (cc.n, cc.m) == (2, 1)
    assert (cc.params.law.k2, cc.params.plant.m) == (GAINS["k2"], 0.12)
    same = CVectorController(LinearFeedback(**GAINS), Ts, plant=plant.with_nominal(m=0.12), workdir=tmp_path / "api")
    for k in range(5):
        args = (k * Ts, [0.2, 0.1 - 0.01 * k], [0.0, -0.3], [0.1, 0.0])
        assert cc.step(*args).tolist() == same.step(*args).tolist()
        assert cc.info_array().tolist() == same.info_array().tolist()


def test_cli_refuses_a_value_per_channel_for_one_law(registered, tmp_path, capsys, monkeypatch) -> None:
    from hosmc.cli import main

    monkeypatch.chdir(tmp_path)
    argv = ["export-c", "ua_test_feedback", "--plant", "ua_test_cart_pole", "--set", "k1=[1, 2]", "--out", "X"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "one law on the whole state of plant 'ua_test_cart_pole'" in err, err
    assert not (tmp_path / "X").exists()
