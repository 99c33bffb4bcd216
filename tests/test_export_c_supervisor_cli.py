"""``hosmc export-c supervisor --from FILE --plant``: the supervisor a scenario file composes from its
``first`` and ``second`` sub-tables, exported from the command line with the values the scenario's run uses."""

from __future__ import annotations

import json

import numpy as np

from hosmc.cli import main
from hosmc.resources import scenario_dir
from hosmc.scenario import load_scenario

SCENARIO = str(scenario_dir() / "underactuated" / "cart_pole_supervised.toml")


def _values(out) -> list[float]:  # noqa: ANN001
    manifest = json.loads((out / "supervisor.json").read_text())
    assert manifest["underactuated"] is True and manifest["vector"]["n"] == 2
    return manifest["values"][0]


def test_the_cli_exports_the_scenarios_supervisor(tmp_path, capsys) -> None:  # noqa: ANN001
    """The exported numbers are the pack() of the law the scenario runs (its own fields, then each law's), and
    a --set on one of the supervisor's own fields reaches the C module; the header carries the plant."""
    path = SCENARIO
    law = load_scenario(path).controllers["supervisor"]
    out = tmp_path / "o"
    assert main(["export-c", "supervisor", "--from", str(path), "--plant", "--out", str(out)]) == 0
    assert np.array_equal(np.asarray(_values(out)), law.pack())
    assert "cart_pole" in (out / "supervisor.h").read_text()
    out2 = tmp_path / "o2"
    assert main(["export-c", "supervisor", "--from", str(path), "--plant", "--set", "theta_on=0.2",
                 "--out", str(out2)]) == 0  # fmt: skip
    got = np.asarray(_values(out2))
    assert got[0] == 0.2 and np.array_equal(got[1:], law.pack()[1:])
    capsys.readouterr()


def test_a_bad_value_for_the_supervisor_is_refused_in_one_line(tmp_path, capsys) -> None:  # noqa: ANN001
    """theta_off below theta_on (no hysteresis band) is refused before anything is written, exit code 2."""
    out = tmp_path / "o"
    assert main(["export-c", "supervisor", "--from", SCENARIO, "--plant", "--set", "theta_off=0.1",
                 "--out", str(out)]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "theta_off" in err and "0.1" in err
    assert not out.exists()
