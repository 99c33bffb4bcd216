"""The exported C controller of a plant with several axes in the real-time loop over UDP on loopback.

``hosmc hil control SCENARIO --factory hosmc.export:scenario_controller`` runs the C module of the scenario's
laws (:class:`hosmc.export.CVectorController`) against ``hosmc hil plant``: the run equals ``hosmc.simulate``'s
bit for bit, on the arm and on the vessel; a controller of another plant is refused in one line.
"""

from __future__ import annotations

import shutil
import threading
from pathlib import Path

import numpy as np
import pytest
from test_hil import _free_port, run_loop, wait_for_file
from test_hil_vector import ARM_TRACKING, COMPARED

from hosmc import cli
from hosmc.export import CVectorController, scenario_controller
from hosmc.scenario_io import load
from hosmc.validation import InputError

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc)")

VESSEL_MOVE = ARM_TRACKING.parent.parent / "vessel" / "move.toml"


def test_the_exported_c_of_the_arm_over_loopback_equals_simulate_bit_for_bit(tmp_path: Path) -> None:
    """The per-joint SMC of the arm's scenario, exported and compiled, answers the plant over UDP."""
    sc = load(ARM_TRACKING, horizon=0.3)
    cc = scenario_controller(sc, "smc", workdir=tmp_path)
    assert isinstance(cc, CVectorController) and cc.manifest["values"][0][0] == 10.0  # lam of joint 1
    run, rep = run_loop(sc, "smc", controller=cc, ctrl_kw={"name": "smc"})
    ref = sc.run("smc")
    res = run.result
    assert ref.ok and res.status == ref.status and np.array_equal(res.t, ref.t)
    for s in COMPARED:
        assert np.array_equal(res[s], ref[s]), s
    assert res.final_state == ref.final_state
    assert rep.measurements == 301 and rep.stopped and rep.status_code == 0


def test_cli_pair_runs_the_exported_c_on_the_vessel(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """``hosmc hil plant`` on the vessel's scenario, ``hosmc hil control --factory
    hosmc.export:scenario_controller``: the trace (three axes, forces limited) is simulate()'s."""
    port = _free_port()
    out, tok = tmp_path / "hil", tmp_path / "token"
    common = [str(VESSEL_MOVE), "--horizon", "0.2", "--controller", "super_twisting"]
    codes: dict[str, int] = {}
    tp = threading.Thread(target=lambda: codes.setdefault("plant", cli.main(
        ["hil", "plant", *common, "--listen", f"127.0.0.1:{port}", "--timeout", "5", "--out", str(out),
         "--token-file", str(tok)])))  # fmt: skip
    tp.start()
    wait_for_file(tok)
    codes["control"] = cli.main(["hil", "control", *common, "--plant", f"127.0.0.1:{port}", "--token-file", str(tok),
                                 "--factory", "hosmc.export:scenario_controller"])  # fmt: skip
    tp.join(120)
    assert codes == {"plant": 0, "control": 0}, capsys.readouterr()
    header = (out / "super_twisting.csv").read_text().splitlines()[0].split(",")
    data = np.loadtxt(out / "super_twisting.csv", delimiter=",", skiprows=1)
    ref = load(VESSEL_MOVE, horizon=0.2).run("super_twisting")
    assert ref.ok and data.shape[0] == 201
    labels = [h for h in header if h in ("x", "y", "psi")]
    assert len(labels) == 3
    for j, name in enumerate(labels):
        assert np.array_equal(data[:, header.index(name)], ref["q"][:, j]), name


def test_a_controller_of_another_plant_is_refused_in_one_line(tmp_path: Path) -> None:
    """Against the vessel's plant (3 axes, 3 inputs): the C controller of the arm refuses the 3 measured
    axes, and a controller that takes them but returns 2 inputs is refused at its first sample, naming the
    sizes; both in one line (exit 2 on the command line), before a control is sent."""

    class TwoInputs:
        def step(self, t, q, q_dot, q_d, q_d_dot, q_d_ddot):  # noqa: ANN001, ANN201, ARG002
            return np.zeros(2)

    ship = load(VESSEL_MOVE, horizon=0.05)
    cc = scenario_controller(load(ARM_TRACKING, horizon=0.05), "smc", workdir=tmp_path)
    for ctrl, match in ((cc, "smc: q must have 2 entries, got 3"),
                        (TwoInputs(), "hil control: controller 'smc' returned 2 numbers at its first sample; the "
                         "scenario's plant has 3 axes and 3 inputs")):  # fmt: skip
        with pytest.raises(InputError) as err:
            # the plant holds its fallback for this long at each sample of the horizon
            run_loop(ship, "smc", controller=ctrl, ctrl_kw={"name": "smc"}, plant_kw={"timeout": 0.02})
        assert "\n" not in str(err.value) and match in str(err.value), str(err.value)
