"""The exported C controller of a plant with several axes against the vector loop: bit-identical in double.

The laws run per channel through the nominal decoupling (:func:`hosmc.vector_loop.control_channels`); the C
module (:mod:`hosmc.export.vector`) has the plant's model functions and hosmc.linalg's LU translated from their
Python source. A run of :func:`hosmc.simulate` is replayed sample by sample through the C step: the
controller's view (``q_hat``, ``q_dot_hat``), the references and the limited inputs of the previous sample
(``u_prev``) go in, and every control and info signal must equal the loop's to the bit. Input limits make
``u_prev`` differ from the controller's own command, so the anti-windup paths are compared too.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess

import numpy as np
import pytest

import hosmc
from hosmc.arm import ArmParams, two_link_arm
from hosmc.export import CController, CVectorController, ExportError, export_c, generate_sources
from hosmc.realism import Actuator, Estimator, Sensor
from hosmc.resources import scenario_dir
from hosmc.results import Reason
from hosmc.validation import InputError
from hosmc.vector_loop import per_channel
from hosmc.vector_plant import VectorPlant
from hosmc.vessel import surface_vessel

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc)")

Ts = 1e-3
ARM_REF = [hosmc.sine(1.0, 1.0), hosmc.sine(1.0, 1.0, phase=math.pi / 2)]  # q_d = (sin t, cos t)
# the true arm picks up 0.5 kg at 0.5 s and has friction; the model expects 0.2 kg from 1 s (so the
# payload branch of the model's own link-2 function is exported and runs) and no friction
ARM = two_link_arm(m_p=0.5, t_p=0.5, b1=0.1, b2=0.1, fc1=0.2, fc2=0.2).replace(nominal=ArmParams(m_p=0.2, t_p=1.0))
ARM_RUN = dict(x0=([0.2, 0.8], [0.0, 0.0]), T=2.0, Ts=Ts, reference=ARM_REF)
# the laws and the torque limits [N m] of the joints, which each law meets
ARM_LAWS = {
    "smc": (per_channel("smc", 2, K=(30.0, 25.0)), (40.0, 10.0)),  # a gain per channel: the struct array law[i]
    "super_twisting": (hosmc.SuperTwisting(alpha=15.0, beta=110.0), (30.0, 8.0)),
    "apid_tosmc": (hosmc.APIDTOSMC(), (40.0, 10.0)),
}
SHIP = surface_vessel().with_nominal(m=26.0)  # the model's mass 2.2 kg off
SHIP_RUN = dict(x0=([0.1, 0.3, 0.0], [0.0, 0.0, 0.0]), T=2.0, Ts=Ts,
                reference=[hosmc.sine(1.0, 0.5), hosmc.sine(0.5, 0.5, phase=math.pi / 2), hosmc.sine(0.3, 0.5)],
                actuator=[Actuator(u_max=30.0), Actuator(u_max=30.0), Actuator(u_max=5.0)])  # fmt: skip


@pytest.fixture(scope="module")
def compiled(tmp_path_factory: pytest.TempPathFactory):
    """One export and compilation per (plant, law), shared by the tests of this module."""
    cache: dict = {}
    root = tmp_path_factory.mktemp("vexport")

    def get(key: str, laws, plant) -> CVectorController:
        if key not in cache:
            cache[key] = CVectorController(laws, Ts, plant=plant, workdir=root / key)
        return cache[key]

    return get


def replay(cc: CVectorController, res: hosmc.SimResult, reload: bool = True, view: str = "hat") -> None:
    """Every sample of ``res`` through the C step: u and the info signals bit for bit (``reload``: the run's
    laws loaded into the C struct first; else the values the export compiled in). ``view = "meas"``: the
    measurements go in (an export with the estimator stage estimates them), else the controller's view."""
    laws = res.setup.laws
    if reload:
        cc.set_params(laws)
    n_info = len(laws[0].INFO_NAMES)
    u_c = np.empty_like(res["u"])
    info = np.empty((len(res.t), cc.n, n_info))
    for k in range(len(res.t)):
        u_prev = res["u_limited"][k - 1] if k else np.zeros(cc.m)
        u_c[k] = cc.step(0.0 + k * Ts, res[f"q_{view}"][k], res[f"q_dot_{view}"][k], res["q_d"][k],
                         res["q_d_dot"][k], res["q_d_ddot"][k], u_prev=u_prev)  # fmt: skip
        info[k] = cc.info_array()
        assert cc.code == 0, k
    assert u_c.view(np.int64).tolist() == res["u"].view(np.int64).tolist()
    for j, sig in enumerate(laws[0].INFO_NAMES):
        assert np.array_equal(info[:, :, j], res[f"ctrl.{sig}"], equal_nan=True), sig


@pytest.mark.parametrize("name", sorted(ARM_LAWS))
def test_arm_bit_identical_to_the_vector_loop(name: str, compiled) -> None:
    laws, limits = ARM_LAWS[name]
    res = hosmc.simulate(ARM, laws, actuator=[Actuator(u_max=v) for v in limits], **ARM_RUN)
    assert res.ok, res.status_line()
    # the limits act (the previous control the laws see is not their own) on the second joint at least
    assert np.any(res["u"][:, 1] != res["u_limited"][:, 1])
    replay(compiled(f"arm_{name}", laws, ARM), res)


def test_vessel_bit_identical_to_the_vector_loop(compiled) -> None:
    """APID-TOSMC reads u_prev (its anti-windup): mapped into each channel by the vessel's G_n, which, unlike
    the arm's M^-1, is not symmetric."""
    law = hosmc.APIDTOSMC()
    res = hosmc.simulate(SHIP, law, **SHIP_RUN)
    assert res.ok, res.status_line()
    assert np.any(res["u"] != res["u_limited"])
    replay(compiled("ship_apid_tosmc", law, SHIP), res)


# the multivariable laws (one law on the sliding vector): a surface slope per joint, limits that act
MV_LAWS = {
    "mv_super_twisting": (per_channel("mv_super_twisting", 2, lam=(10.0, 6.0)), (20.0, 4.0)),
    "unit_vector_smc": (per_channel("unit_vector_smc", 2, lam=(10.0, 6.0), K=25.0), (40.0, 10.0)),
}


@pytest.mark.parametrize("name", sorted(MV_LAWS))
def test_multivariable_law_on_the_arm_bit_identical_to_the_joint_loop(name: str, compiled) -> None:
    """The law's mv_kernel translated (its norm over the column s of the 2-D info table included), the glue
    of hosmc.joint_loop.control_joint: u and every info signal of the run, bit for bit."""
    laws, limits = MV_LAWS[name]
    res = hosmc.simulate(ARM, laws, actuator=[Actuator(u_max=v) for v in limits], **ARM_RUN)
    assert res.ok, res.status_line()
    assert np.any(res["u"][:, 1] != res["u_limited"][:, 1])
    cc = compiled(f"arm_{name}", laws, ARM)
    assert cc.manifest["step_codes"]["CONTROLLER_RAISED"] == 2 and cc.n == 2
    replay(cc, res)


def test_multivariable_law_on_the_vessel_bit_identical(compiled) -> None:
    law = per_channel("mv_super_twisting", 3, lam=(2.0, 2.0, 4.0), k1=1.5, k2=1.0)
    res = hosmc.simulate(SHIP, law, **SHIP_RUN)
    assert res.ok, res.status_line()
    assert np.any(res["u"] != res["u_limited"])
    replay(compiled("ship_mv_super_twisting", law, SHIP), res)


def test_multivariable_export_refuses_joint_gains_per_channel() -> None:
    """The loop refuses a joint gain that differs between channels; so does the export, in one line."""
    with pytest.raises(ExportError, match=r"export of plant 'two_link_arm': .*'K' must be one number for every"):
        generate_sources(per_channel("unit_vector_smc", 2, K=(20.0, 30.0)), plant=ARM)
    with pytest.raises(InputError, match=r"'K' must be one number for every"):
        hosmc.simulate(ARM, per_channel("unit_vector_smc", 2, K=(20.0, 30.0)), **ARM_RUN)


# -- the estimator stage: one Levant differentiator per channel ---------------------------------------------
def test_estimator_per_channel_on_the_arm_bit_identical(tmp_path) -> None:
    """Noisy joint angles, a Levant differentiator per joint (another L on each): NAME_step_model estimates
    each channel from its measurement (hosmc.realism.estimate translated, the scalar module's), then the model
    at the estimates and the laws; u and the info signals of the run, bit for bit, from the measurements."""
    ests = [Estimator("levant", L=40.0), Estimator("levant", L=60.0, order=3)]
    law = per_channel("smc", 2, K=(30.0, 25.0))
    res = hosmc.simulate(ARM, law, sensor=Sensor(sigma_x=1e-4), estimator=ests, seed=3,
                         actuator=[Actuator(u_max=40.0), Actuator(u_max=10.0)], **ARM_RUN)  # fmt: skip
    assert res.ok, res.status_line()
    assert not np.array_equal(res["q_hat"], res["q_meas"]) and not np.array_equal(res["q_dot_hat"], res["q_dot_meas"])
    cc = CVectorController(law, Ts, plant=ARM, estimator=ests, workdir=tmp_path)
    assert [e["L"] for e in cc.manifest["estimator"]] == [40.0, 60.0]
    replay(cc, res, view="meas")


def test_estimator_on_some_channels_with_a_multivariable_law(tmp_path) -> None:
    """The vessel under the multivariable super-twisting law, the heading estimated and the positions not."""
    ests = [Estimator(), Estimator(), Estimator("levant", L=5.0)]
    law = per_channel("mv_super_twisting", 3, lam=(2.0, 2.0, 4.0), k1=1.5, k2=1.0)
    res = hosmc.simulate(SHIP, law, estimator=ests, **SHIP_RUN)
    assert res.ok, res.status_line()
    assert np.array_equal(res["q_hat"][:, :2], res["q_meas"][:, :2])
    assert not np.array_equal(res["q_dot_hat"][:, 2], res["q_dot_meas"][:, 2])
    replay(CVectorController(law, Ts, plant=SHIP, estimator=ests, workdir=tmp_path), res, view="meas")


def test_estimator_export_refuses_what_the_loop_refuses() -> None:
    """A law that cannot run on the estimator's output is refused as the loop refuses it; so is an estimator
    with an underactuated law (its stage is not exported) and a list of the wrong length."""
    st = hosmc.SuperTwisting(discretization="implicit_compensated")
    lev = Estimator("levant", L=40.0)
    with pytest.raises(InputError) as loop_err:
        hosmc.simulate(ARM, st, estimator=lev, **ARM_RUN)
    with pytest.raises(ExportError, match="export of plant 'two_link_arm': ") as exp_err:
        generate_sources(st, plant=ARM, estimator=lev)
    assert str(loop_err.value) in str(exp_err.value)
    with pytest.raises(ExportError, match=r"'estimator' must be one Estimator or 2 \(one per channel"):
        generate_sources(hosmc.SMC(), plant=ARM, estimator=[lev] * 3)


@pytest.mark.parametrize("which", ["arm", "vessel"])
def test_compiled_nominal_model_equals_the_plant_kernel(which: str, compiled) -> None:
    """``NAME_model`` (the plant's functions and, for the Lagrangian arm, the LU solves, all translated) gives
    the F_n, G_n of the plant's own kernel, bit for bit, across the state space and the payload time."""
    plant = {"arm": ARM, "vessel": SHIP}[which]
    cc = compiled(f"model_{which}", hosmc.SMC(), plant)
    rng = np.random.default_rng(7)
    for _ in range(200):
        t = float(rng.uniform(0.0, 2.0))
        q, qd = rng.normal(size=plant.n) * 2.0, rng.normal(size=plant.n) * 3.0
        F, G = plant.evaluate(t, q, qd, nominal=True)
        Fc, Gc = cc.nominal(t, q, qd)
        assert Fc.view(np.int64).tolist() == F.view(np.int64).tolist()
        assert Gc.view(np.int64).tolist() == G.view(np.int64).tolist()


def _control_channels(law, t, q, qd, R, Fn, Gn, u_prev, cp, cstate, memory):
    """hosmc.vector_loop.control_channels (its Python source, the step compiled) with F_n, G_n given;
    ``memory`` = (w, u, Gp), the previous sample's virtual inputs, commands and input map, carried over."""
    from hosmc.controllers import njit_step_of
    from hosmc.vector_loop import control_channels

    def dyn(t, q, qd, p, F, G, W):  # noqa: ANN001, ANN202 - the plant kernel's signature
        F[:] = Fn
        G[:] = Gn

    n = len(q)
    w, u, Gp = memory
    infos = np.empty((n, len(law.INFO_NAMES)))
    code = control_channels.py_func(
        dyn, njit_step_of(type(law)), t, Ts, np.array(q), np.array(qd), R, np.zeros(3), cp, cstate,
        np.array(u_prev), False, np.empty(n), np.empty((n, n)), Gp, np.empty(1), np.empty((n, n)), np.empty(n), w,
        u, infos,
    )  # fmt: skip
    return code, u.copy(), infos


def test_step_maps_u_prev_into_the_channels_as_control_channels(tmp_path) -> None:
    """``NAME_step`` with F_n, G_n given equals control_channels for an input map that is not symmetric: the
    previous inputs reach channel i as (G_n u_prev)_i with the previous sample's G_n when an input was limited,
    as the channel's own previous w otherwise, which APID-TOSMC's anti-windup compares with its own last
    command (a transposed G_n would give other controls, checked below)."""
    from hosmc.simulator import with_controller_counter

    law = hosmc.APIDTOSMC()
    cc = CVectorController(law, Ts, plant=ARM, workdir=tmp_path)
    Fn, Gn = np.array([0.5, -1.0]), np.array([[2.0, 1.0], [0.0, 1.0]])
    R = np.array([[0.1, 0.0, 0.0], [-0.2, 0.0, 0.0]])
    # u_prev differs from the previous commands at every sample here: the mapped limited input every time
    u_prevs = [[1.0, -2.0], [0.0, 0.0], [0.5, 0.25], [-1.0, 3.0]]
    runs = {}
    for G in (Gn, Gn.T):
        cp = np.array([with_controller_counter(law.pack())] * 2)
        cstate = np.array([law.initial_state()] * 2)
        memory = (np.zeros(2), np.zeros(2), np.zeros((2, 2)))
        runs[G is Gn] = [
            _control_channels(law, k * Ts, [0.3, 0.2 - 0.01 * k], [0.1, -0.4], R, Fn, G, up, cp, cstate, memory)
            for k, up in enumerate(u_prevs)
        ]  # fmt: skip
    for k, up in enumerate(u_prevs):
        u = cc.step_kernel(k * Ts, [0.3, 0.2 - 0.01 * k], [0.1, -0.4], R[:, 0], R[:, 1], R[:, 2], Fn, Gn, u_prev=up)
        code, u_py, info_py = runs[True][k]
        assert cc.code == code == 0
        assert u.view(np.int64).tolist() == u_py.view(np.int64).tolist()
        assert np.array_equal(cc.info_array(), info_py)
    assert any(not np.array_equal(a[1], b[1]) for a, b in zip(runs[True], runs[False], strict=True))


def test_singular_nominal_input_map_gives_the_loops_code(compiled, tmp_path) -> None:
    """A model with a massless joint 2 (M singular): the loop stops at t = 0 as singular_input_map; the C
    step returns NAME_SINGULAR_INPUT_MAP with u NaN, and its model NaN."""
    dead = ARM.replace(nominal=ArmParams(l1=1.0, lc2=0.0, I2=0.0, m2=1.0))
    res = hosmc.simulate(dead, "smc", **ARM_RUN)
    assert res.reason == Reason.SINGULAR_INPUT_MAP and res.t_fail == 0.0
    cc = CVectorController(hosmc.SMC(), Ts, plant=dead, workdir=tmp_path)
    u = cc.step(0.0, [0.2, 0.8], [0.0, 0.0], [0.0, 1.0])
    assert cc.code == cc.manifest["step_codes"]["SINGULAR_INPUT_MAP"] == 1
    assert np.all(np.isnan(u)) and np.all(np.isnan(res["u"][0]))
    assert np.all(np.isnan(cc.nominal(0.0, [0.2, 0.8], [0.0, 0.0])[1]))


def test_harness_output_equals_the_library_step(tmp_path) -> None:
    """The Makefile fragment builds the harness; its %a output (code, u, info) equals the library's step."""
    if shutil.which("make") is None:
        pytest.skip("no make")
    law = hosmc.APIDTOSMC()
    export_c(law, tmp_path, plant=ARM)
    # every target: the harness in double and in float (-DAPID_TOSMC_USE_FLOAT), the shared library
    subprocess.run(["make", "-s", "-f", "apid_tosmc.mk", "all"], cwd=tmp_path, check=True)
    assert (tmp_path / "apid_tosmc_harness_float").exists()
    rng = np.random.default_rng(3)
    rows = [[k * Ts, Ts, *rng.normal(size=12)] for k in range(20)]  # t dt q q_dot q_d q_d_dot q_d_ddot u_prev
    text = "\n".join(" ".join(float(v).hex() for v in r) for r in rows) + "\n"
    out = subprocess.run([str(tmp_path / "apid_tosmc_harness")], input=text, capture_output=True, text=True,
                         check=True).stdout.splitlines()  # fmt: skip
    cc = CVectorController(tmp_path, Ts)
    for r, line in zip(rows, out, strict=True):
        u = cc.step(r[0], r[2:4], r[4:6], r[6:8], r[8:10], r[10:12], u_prev=r[12:14])
        code, *vals = line.split()
        assert int(code) == cc.code and [float.fromhex(v) for v in vals] == [*u, *cc.info_array().ravel()]


def test_the_scalar_loader_refuses_a_vector_export(tmp_path) -> None:
    export_c(hosmc.SMC(), tmp_path, plant=ARM)
    with pytest.raises(ExportError, match="several axes; load it with CVectorController"):
        CController(tmp_path, Ts)


# -- a user plant, and what the translator refuses ------------------------------------------------------------
_PUCK = '''
from dataclasses import dataclass


@dataclass(frozen=True)
class Mass:
    mass: float = 2.0
    drag: float = 0.3


def F(t, q, qd, p, out):
    for i in range(2):
        out[i] = -p.drag * qd[i] * abs(qd[i]) / p.mass


def G(t, q, qd, p, out):
    out[0, 0] = 1.0 / p.mass
    out[1, 1] = 1.0 / p.mass
    out[0, 1] = 0.1 * q[1] / p.mass


def G_row(t, q, qd, p, out):
    out[0] = 1.0 / p.mass


def G_outside(t, q, qd, p, out):
    out[0, 0] = 1.0 / p.mass
    out[1, 1] = 1.0 / p.mass
    if q[0] > 1.0:
        out[2, 0] = 1.0
'''


def _puck_module(tmp_path):
    import importlib.util

    path = tmp_path / "puck_plant.py"
    path.write_text(_PUCK)
    spec = importlib.util.spec_from_file_location("puck_plant", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_user_vector_plant_bit_identical(tmp_path) -> None:
    """A VectorPlant of the user's own (a loop over range, a 2-D input map with an off-diagonal entry)."""
    mod = _puck_module(tmp_path)
    puck = VectorPlant("puck", mod.F, mod.G, mod.Mass(), n=2, m=2, nominal=mod.Mass(mass=2.4))
    law = hosmc.SuperTwisting(alpha=6.0, beta=20.0)
    res = hosmc.simulate(puck, law, x0=([0.5, -0.5], [0.0, 0.0]), T=1.0, Ts=Ts,
                         reference=[hosmc.sine(1.0, 1.0), hosmc.constant(0.3)])  # fmt: skip
    assert res.ok, res.status_line()
    replay(CVectorController(law, Ts, plant=puck, workdir=tmp_path / "out"), res)


def test_translator_refuses_a_row_of_a_2d_array_with_file_and_line(tmp_path) -> None:
    """``out[0] = ...`` on the (n, m) input map sets a row in NumPy; the C cannot: refused, naming the line."""
    mod = _puck_module(tmp_path)
    puck = VectorPlant("puck", mod.F, mod.G_row, mod.Mass(), n=2, m=2)
    line = _PUCK.splitlines().index("    out[0] = 1.0 / p.mass")  # the file starts with the string's first line
    with pytest.raises(ExportError, match=rf"puck_plant\.py:{line + 1}: .*a row of a 2-D array"):
        generate_sources(hosmc.SMC(), plant=puck)


def test_translator_refuses_an_index_outside_the_shape(tmp_path) -> None:
    """An entry outside the (2, 2) input map on a branch the construction check (at q = 0) does not take:
    C would write over other memory; refused, naming the line."""
    mod = _puck_module(tmp_path)
    puck = VectorPlant("puck", mod.F, mod.G_outside, mod.Mass(), n=2, m=2)
    line = _PUCK.splitlines().index("        out[2, 0] = 1.0")
    with pytest.raises(ExportError, match=rf"puck_plant\.py:{line + 1}: .*index 2 on axis 0 of an array of shape"):
        generate_sources(hosmc.SMC(), plant=puck)


def test_export_refuses_what_the_loop_refuses() -> None:
    with pytest.raises(ExportError, match=r"be a law, a name or 2 laws of one class"):
        generate_sources([hosmc.SMC()] * 3, plant=ARM)
    with pytest.raises(ExportError, match=r"laws of one class"):
        generate_sources([hosmc.SMC(), hosmc.SuperTwisting()], plant=ARM)


# -- the command line -----------------------------------------------------------------------------------------
def test_cli_export_of_the_arm_with_a_gain_per_channel(tmp_path) -> None:
    from hosmc.cli import main

    out = tmp_path / "out"
    argv = ["export-c", "smc", "--plant", "two_link_arm", "--set", "K=[30, 20]", "--set", "plant.m_p=0.3",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    cc = CVectorController(out, Ts)
    assert (cc.params.law[0].K, cc.params.law[1].K, cc.params.plant.m_p) == (30.0, 20.0, 0.3)
    same = CVectorController(per_channel("smc", 2, K=(30.0, 20.0)), Ts, plant=two_link_arm().with_nominal(m_p=0.3),
                             workdir=tmp_path / "api")  # fmt: skip
    for k in range(5):
        args = (k * Ts, [0.2, 0.1 * k], [0.0, -0.3], [0.1, 0.0])
        assert cc.step(*args).tolist() == same.step(*args).tolist()


def test_cli_export_with_the_estimator_of_every_channel(tmp_path) -> None:
    from hosmc.cli import main

    out = tmp_path / "out"
    argv = ["export-c", "smc", "--plant", "two_link_arm", "--estimator", "--set", "estimator.kind=levant",
            "--set", "estimator.L=40", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    cc = CVectorController(out, Ts)
    assert [(e["kind"], e["L"]) for e in cc.manifest["estimator"]] == [("levant", 40.0)] * 2
    same = CVectorController(hosmc.SMC(), Ts, plant=two_link_arm(), estimator=Estimator("levant", L=40.0),
                             workdir=tmp_path / "api")  # fmt: skip
    for k in range(5):  # the estimators' states evolve: the samples must follow each other in both
        args = (k * Ts, [0.2, 0.1 * k], [0.0, -0.3], [0.1, 0.0])
        assert cc.step(*args).tolist() == same.step(*args).tolist()
    assert cc.step(5 * Ts, [0.2, 0.5], [0.0, 0.0]).tolist() != CVectorController(
        hosmc.SMC(), Ts, plant=two_link_arm(), workdir=tmp_path / "none").step(5 * Ts, [0.2, 0.5], [0.0, 0.0]).tolist()


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--plant", "two_link_arm", "--set", "K=[1, 2, 3]"], "'K' must be one number or 2 numbers"),
        (["--plant", "two_link_arm", "--set", "K=[1, -2]"], "(channel 2) parameter 'K' must be >= 0"),
        (["--plant", "two_link_arm", "--set", "Q=[1, 2]"], "'Q' must be one of the parameters"),
        (["--set", "K=[1, 2]"], "one value per channel needs a plant with several axes"),
        (["--plant", "surface_vessel", "--set", "plant.zz=1"], "--set plant.zz: plant 'surface_vessel' has"),
        (["--plant", "surface_vessel", "--real", "float", "--set", "K=1e39"],
         "controller SMC (channel 1): K = 1e+39 is outside the range of float"),
    ],
)
def test_cli_export_vector_bad_input_one_line(argv, match, tmp_path, capsys, monkeypatch) -> None:
    from hosmc.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["export-c", "smc", *argv, "--out", "X"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and match in err, err
    assert not (tmp_path / "X").exists()


@pytest.mark.parametrize(("path", "name"), [("arm/tracking.toml", "smc"), ("vessel/move.toml", "super_twisting")])
def test_cli_export_from_a_scenario_of_a_vector_plant_bit_identical(path: str, name: str, tmp_path) -> None:
    """``--from`` a scenario of a plant with several axes exports its laws with their per-channel values (the
    vessel's ``lam = [2, 2, 4]``, a ``--set`` of one per channel on top) and its plant's nominal model (the
    vessel's damping 30 % low): the C replays the scenario's own run bit for bit, with the values the export
    compiled in (not reloaded from Python)."""
    from hosmc import scenario_io
    from hosmc.cli import main

    src = str(scenario_dir() / path)
    out = tmp_path / "out"
    sets = {"smc": "K=[4, 6]", "super_twisting": "alpha=[1.5, 2.0, 1.0]"}[name]
    assert main(["export-c", name, "--from", src, "--set", sets, "--out", str(out)]) == 0
    key, vals = sets.split("=")
    sc = scenario_io.load(src, horizon=1.0, overrides={f"controllers.{name}.{key}": json.loads(vals)})
    res = sc.run(name)
    assert res.ok, res.status_line()
    cc = CVectorController(out, Ts)
    assert [getattr(cc.params.law[i], key) for i in range(cc.n)] == json.loads(vals)
    nominal = cc.manifest["plant"]["values"]
    assert nominal == [float(v) for v in sc.plant.p_nominal[: len(nominal)]]
    replay(cc, res, reload=False)


def test_cli_export_from_a_vector_scenario_without_the_law_is_one_line(tmp_path, capsys) -> None:
    from hosmc.cli import main

    f = tmp_path / "arm.toml"
    f.write_text('[scenario]\nname = "arm"\nT = 1.0\nTs = 0.001\ncontrollers = ["smc"]\n\n'
                 '[plant]\nmodel = "two_link_arm"\n')  # fmt: skip
    assert main(["export-c", "super_twisting", "--from", str(f), "--out", str(tmp_path / "X")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "has no 'super_twisting'" in err and "arm.toml" in err
    assert not (tmp_path / "X").exists()
