"""``set_params`` of a compiled export: other parameters of the law the module was exported for, and nothing else.

A supervisor's module is generated for its pair of law classes (``hosmc.controllers.supervisor``): parameters of a
supervisor of another pair are refused in one line naming both, before anything reaches the C struct; parameters
of the same pair are loaded and step exactly as a module exported for them. The plain path follows the same rule
(:func:`hosmc.export.common.check_same_law`): a class that shares the exported controller's name but packs other
numbers is refused too.
"""

from __future__ import annotations

import ctypes
import dataclasses
import shutil
from dataclasses import dataclass

import numpy as np
import pytest

import hosmc
from hosmc.controllers import SMC, SuperTwisting
from hosmc.export import CController, CVectorController, ExportError
from hosmc.export.runner import scenario_controller
from hosmc.resources import scenario_dir
from hosmc.scenario import load_scenario

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc)")

SCENARIO = scenario_dir() / "underactuated" / "cart_pole_supervised.toml"


def _raw(cc: CController | CVectorController) -> tuple[bytes, bytes]:
    """The bytes of the module's parameter struct and state struct."""
    return ctypes.string_at(ctypes.addressof(cc.params), ctypes.sizeof(cc.params)), ctypes.string_at(
        ctypes.addressof(cc._state), ctypes.sizeof(cc._state)
    )


def _steps(cc: CVectorController) -> list[list[int]]:
    """A few samples near upright and far from it (both laws of a supervisor act): u, info and state as bits."""
    out = []
    for k, theta in enumerate((3.0, 2.0, 0.1, 0.05, -0.02, 0.5, 0.01)):
        u = cc.step(k * 1e-3, [0.01 * k, theta], [0.0, -0.1 * k])
        row = [*u, *cc.info_array().ravel(), *cc.state.ravel()]
        out.append(np.asarray(row, dtype=np.float64).view(np.int64).tolist())
    return out


@pytest.fixture(scope="module")
def supervised(tmp_path_factory: pytest.TempPathFactory):  # noqa: ANN201
    pytest.importorskip("scipy")
    sc = load_scenario(str(SCENARIO))
    cc = scenario_controller(sc, "supervisor", workdir=tmp_path_factory.mktemp("sup"))
    return sc, cc


def test_a_supervisor_of_another_pair_is_refused_and_nothing_is_written(supervised) -> None:  # noqa: ANN001
    sc, cc = supervised
    law = sc.controllers["supervisor"]
    assert cc.manifest["law"] == "supervisor(energy_swing_up, lqr_smc)"
    cc.step(0.0, [0.0, 3.0], [0.0, 0.0])  # a state of its own, which a refusal must leave as it is
    before = _raw(cc)
    swapped = dataclasses.replace(law, first=law.second, second=law.first)  # the same numbers, another module
    assert len(swapped.pack()) == len(law.pack())
    with pytest.raises(ExportError) as err:
        cc.set_params(swapped)
    msg = str(err.value)
    assert msg == (f"{cc.name}: exported for 'supervisor(energy_swing_up, lqr_smc)', got parameters of "
                   "'supervisor(lqr_smc, energy_swing_up)'")  # fmt: skip
    assert "\n" not in msg and _raw(cc) == before
    with pytest.raises(ExportError, match=r"exported for 'supervisor\(energy_swing_up, lqr_smc\)', got parameters "
                                          r"of 'energy_swing_up'"):  # fmt: skip
        cc.set_params(law.first)
    assert _raw(cc) == before


def test_a_supervisor_of_the_same_pair_steps_as_its_own_export(supervised, tmp_path) -> None:  # noqa: ANN001
    """Other values of the same pair (a field of its own, one of a law's) loaded by set_params give the module
    exported for them, bit for bit: the same struct and the same steps."""
    sc, cc = supervised
    law = sc.controllers["supervisor"]
    other = dataclasses.replace(law, theta_on=0.2, first=dataclasses.replace(law.first, k=2.0 * law.first.k))
    direct = CVectorController(other, sc.Ts, plant=sc.plant, workdir=tmp_path / "direct")
    cc.set_params(other)
    assert _raw(cc)[0] == _raw(direct)[0]
    assert _steps(cc) == _steps(direct)


@dataclass(frozen=True)
class _SMCWithMore(SMC):
    """Named 'smc' (inherited) but packing one number more than the exported SMC."""

    extra: float = 1.0


def test_the_plain_path_refuses_another_class_under_the_same_name(tmp_path) -> None:  # noqa: ANN001
    cc = CController(SMC(), 1e-3, plant=hosmc.inverted_pendulum(), workdir=tmp_path / "smc")
    before = _raw(cc)
    with pytest.raises(ExportError, match=r"exported for 'smc', got parameters of 'super_twisting'$"):
        cc.set_params(SuperTwisting())
    with pytest.raises(ExportError) as err:
        cc.set_params(_SMCWithMore())
    assert str(err.value).startswith(f"{cc.name}: exported for 'smc' with the parameters (")
    assert "got _SMCWithMore with (" in str(err.value) and "extra)" in str(err.value)
    assert _raw(cc) == before
    # the accepted form: the struct of a module exported for those values
    other = SMC(K=2.0 * SMC().K)
    cc.set_params(other)
    direct = CController(other, 1e-3, plant=hosmc.inverted_pendulum(), workdir=tmp_path / "direct")
    assert _raw(cc)[0] == _raw(direct)[0]
    assert [cc.step(0.01 * k, 0.3 - 0.01 * k, 0.1) for k in range(5)] == [
        direct.step(0.01 * k, 0.3 - 0.01 * k, 0.1) for k in range(5)
    ]
