"""Laws over every axis in the controller registry: the multivariable laws (one law on the sliding vector) and
the underactuated ones (one law on the whole state) are registered by name, tried at registration with
bounds-checked tables, usable by name from Python and scenario files, and refused on a plant with one axis."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

import hosmc
from hosmc import cli
from hosmc.controllers import REGISTRY, register_controller
from hosmc.controllers.multivariable import MultivariableLaw, MVSuperTwisting, UnitVectorSMC
from hosmc.plugins import PluginError
from hosmc.scenario import ScenarioError
from hosmc.scenario_io import load
from hosmc.validation import InputError
from hosmc.vector_loop import per_channel

ARM_SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "arm" / "tracking.toml"


def test_the_multivariable_laws_are_registered_and_run_by_name():
    assert REGISTRY["mv_super_twisting"] is MVSuperTwisting and REGISTRY["unit_vector_smc"] is UnitVectorSMC
    arm = hosmc.two_link_arm()
    kw = dict(x0=((0.0, 1.0), (1.0, 0.0)), T=0.05, Ts=1e-3)
    by_name = hosmc.simulate(arm, "unit_vector_smc", **kw)
    by_laws = hosmc.simulate(arm, per_channel(UnitVectorSMC(), 2), **kw)
    assert np.array_equal(by_name["u"], by_laws["u"])


def test_a_law_over_every_axis_is_refused_on_a_plant_with_one(capsys):
    with pytest.raises(InputError, match="is a law for a plant with several axes; plant 'inverted_pendulum'"):
        hosmc.simulate(hosmc.inverted_pendulum(), "mv_super_twisting", x0=(0.1, 0.0), T=0.1, Ts=1e-3)


def _bad_info_step(cp, state, t, dt, q, q_dot, R, F_n, w_prev, w, info):  # noqa: ANN001, ANN201
    for i in range(q.shape[0]):
        w[i] = 0.0
        info[i, 1] = 0.0  # one info signal declared: column 1 does not exist
    return 0.0


@dataclasses.dataclass(frozen=True)
class BadInfo(MultivariableLaw):
    NAME: ClassVar[str] = "bad_info_mv"
    LABEL: ClassVar[str] = "Bad info"
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("s",)
    mv_kernel = staticmethod(_bad_info_step)

    def _validate(self) -> None:
        pass


def test_a_multivariable_kernel_writing_past_its_info_columns_is_refused_at_registration():
    # the column is checked against the info table's columns, not its rows (two channels, one signal)
    with pytest.raises(PluginError, match=r"writes info\[0, 1\], outside the 1 entries its INFO_NAMES declare \(s\)"):
        register_controller(BadInfo)
    assert "bad_info_mv" not in REGISTRY


def _arm_file(tmp_path: Path, table: str) -> Path:
    text = ARM_SCENARIO.read_text().replace('controllers = ["smc", "super_twisting"]',
                                            'controllers = ["mv_super_twisting"]')  # fmt: skip
    text = text.replace("[controllers.smc]", "[controllers.mv_super_twisting]").replace("K = 5.0\n", table)
    path = tmp_path / "arm_mv.toml"
    path.write_text(text)
    return path


def test_a_scenario_names_a_multivariable_law_with_per_channel_slopes(tmp_path):
    sc = load(_arm_file(tmp_path, "k1 = 20.0\n"))
    laws = sc.laws["mv_super_twisting"]
    assert [law.lam for law in laws] == [10.0, 10.0] and {law.k1 for law in laws} == {20.0}


def test_a_scenario_giving_a_joint_gain_per_channel_is_one_line(tmp_path, capsys):
    path = _arm_file(tmp_path, "k1 = [20.0, 30.0]\n")
    with pytest.raises(ScenarioError, match="controllers.mv_super_twisting.k1"):
        load(path)
    assert cli.main(["check", str(path)]) == cli.EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and "k1" in err[0] and "(20.0, 30.0)" in err[0], err


# -- a law made of laws in a scenario file: the supervisor's two laws as sub-tables ------------------------------
SUPERVISED = Path(__file__).resolve().parents[1] / "scenarios" / "underactuated" / "cart_pole_supervised.toml"


def test_a_scenario_names_the_supervisors_two_laws_in_sub_tables():
    from hosmc.controllers.lqr_surface import LQRSurfaceSMC
    from hosmc.controllers.supervisor import Supervisor
    from hosmc.controllers.swing_up import EnergySwingUp

    law = load(SUPERVISED).controllers["supervisor"]
    assert isinstance(law, Supervisor) and (law.theta_on, law.theta_off) == (0.3, 0.6)
    assert law.first == EnergySwingUp()
    assert isinstance(law.second, LQRSurfaceSMC) and law.second.c2 == 49.5071684188436


@pytest.mark.parametrize(
    ("old", "new", "key", "shown"),
    [('name = "energy_swing_up"', 'name = "energy_swing_upp"', "controllers.supervisor.first.name",
      "energy_swing_upp"),
     ('name = "energy_swing_up"\n', "k = 20.0\n", "controllers.supervisor.first.name", "is required"),
     ("lqr_R = 0.1", "lqr_R = nan", "controllers.supervisor.second.lqr_R", "nan")],
)  # fmt: skip
def test_a_bad_sub_table_of_a_law_is_one_line(tmp_path, capsys, old, new, key, shown):
    text = SUPERVISED.read_text()
    assert old in text
    path = tmp_path / "sup.toml"
    path.write_text(text.replace(old, new, 1))
    assert cli.main(["check", str(path)]) == cli.EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and key in err[0] and shown in err[0], err


def test_run_prints_each_axis_with_the_one_force_of_an_underactuated_plant(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["run", str(SUPERVISED), "--horizon", "0.05", "--out", str(out), "--quiet"]) == 0
    table = capsys.readouterr().out
    assert "x/F" in table and "theta/F" in table and "|e|_2" in table, table
