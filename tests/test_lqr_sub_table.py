"""The LQR surface designed from weights in a law's sub-table (a supervisor's ``first`` / ``second``, also in a
supervisor inside a supervisor): the law a top-level ``[controllers.lqr_smc]`` table with the same weights gives,
bit for bit, and each bad weight one line naming the key with its full path and the value (exit code 2)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from hosmc import cli
from hosmc.scenario import ScenarioError, load_scenario

pytest.importorskip("scipy")
from hosmc.controllers.lqr_surface import LQRSurfaceSMC, lqr_surface  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SUPERVISED = ROOT / "scenarios" / "underactuated" / "cart_pole_supervised.toml"
OFFSET = ROOT / "scenarios" / "underactuated" / "cart_pole_offset.toml"

HEAD = """
[scenario]
name = "lqr_sub"
T = 0.05
Ts = 1e-3
controllers = ["{controller}"]

[plant]
model = "cart_pole"
nominal = {{ m = 0.12 }}          # the design is on the nominal model

[initial]
q = [0.0, 0.1]
q_dot = [0.0, 0.0]
"""

WEIGHTS = "lqr_Q = [1.0, 10.0, 1.0, 1.0]\nlqr_R = 0.1\nlqr_q_eq = [0.0, 0.0]\nbeta = 6.0\n"

TOP = HEAD.format(controller="lqr_smc") + "[controllers.lqr_smc]\n{law}"

SUB = HEAD.format(controller="supervisor") + """
[controllers.supervisor]
theta_on = 0.3
[controllers.supervisor.first]
name = "energy_swing_up"
[controllers.supervisor.second]
name = "lqr_smc"
{law}"""

NESTED = HEAD.format(controller="supervisor") + """
[controllers.supervisor.first]
name = "energy_swing_up"
[controllers.supervisor.second]
name = "supervisor"
[controllers.supervisor.second.first]
name = "energy_swing_up"
[controllers.supervisor.second.second]
name = "lqr_smc"
{law}"""


def _load(tmp_path: Path, text: str, law: str):
    path = tmp_path / "law.toml"
    path.write_text(text.replace("{law}", law))
    return load_scenario(path)


def _bits(law: LQRSurfaceSMC) -> dict[str, object]:
    """Every field, the numbers as their exact bits (``-0.0`` is not ``0.0``)."""
    return {k: v.hex() if isinstance(v, float) else v for k, v in dataclasses.asdict(law).items()}


def test_weights_in_a_sub_table_give_the_top_level_law(tmp_path: Path) -> None:
    top = _load(tmp_path, TOP, WEIGHTS).controllers["lqr_smc"]
    sc = _load(tmp_path, SUB, WEIGHTS)
    sub = sc.controllers["supervisor"].second
    assert isinstance(sub, LQRSurfaceSMC) and _bits(sub) == _bits(top)
    # which is lqr_surface's on the scenario's plant (its nominal model: m = 0.12, not the true 0.1)
    want = lqr_surface(sc.plant, Q=[1.0, 10.0, 1.0, 1.0], R=0.1, q_eq=[0.0, 0.0], beta=6.0)
    assert _bits(sub) == _bits(want)
    true_plant = sc.plant.with_nominal(m=0.1)
    assert lqr_surface(true_plant, Q=[1.0, 10.0, 1.0, 1.0], R=0.1).c2 != sub.c2
    # in a supervisor inside a supervisor
    nested = _load(tmp_path, NESTED, WEIGHTS).controllers["supervisor"].second.second
    assert _bits(nested) == _bits(top)


@pytest.mark.parametrize(
    ("text", "law", "key", "problem", "value"),
    [
        (SUB, "lqr_Q = [1.0, 10.0, 1.0]\nlqr_R = 0.1\n", "controllers.supervisor.second.lqr_Q",
         "must be a symmetric 4 x 4 matrix", "[1.0, 10.0, 1.0]"),
        (SUB, "lqr_Q = [1.0, 10.0, 1.0, 1.0]\nlqr_R = -1.0\n", "controllers.supervisor.second.lqr_R", "must be > 0",
         "-1.0"),
        (SUB, "lqr_Q = [1.0, 10.0, 1.0, 1.0]\n", "controllers.supervisor.second.lqr_R", "must be given with lqr_Q",
         None),
        (SUB, WEIGHTS + "c2 = 40.0\n", "controllers.supervisor.second.c2", "comes from the design", "40.0"),
        (SUB, WEIGHTS.replace("lqr_q_eq = [0.0, 0.0]", "lqr_q_eq = [0.0, 0.5]"),
         "controllers.supervisor.second.lqr_q_eq", "must be an equilibrium of the plant", "[0.0, 0.5]"),
        (NESTED, "lqr_Q = [1.0, -10.0, 1.0, 1.0]\nlqr_R = 0.1\n", "controllers.supervisor.second.second.lqr_Q",
         "must be positive semi-definite", "[1.0, -10.0, 1.0, 1.0]"),
        # a design key in a law that designs nothing is an unknown key, named with its path
        (SUB.replace('name = "lqr_smc"', 'name = "aggregated_hsmc"'), "lqr_Q = [1.0, 10.0, 1.0, 1.0]\n",
         "controllers.supervisor.second.lqr_Q", "unknown key", None),
    ],
)  # fmt: skip
def test_a_bad_weight_in_a_sub_table_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, law: str, key: str, problem: str,
    value: str | None,
) -> None:  # fmt: skip
    path = tmp_path / "law.toml"
    path.write_text(text.replace("{law}", law))
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}: key '{key}': {problem}"), msg
    if value is not None:
        assert f"(got {value}" in msg, msg
    assert cli.main(["check", str(path)]) == cli.EXIT_USAGE
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"'{key}'" in err and str(path) in err, err


def test_the_shipped_supervised_scenario_designs_its_catch_law() -> None:
    """cart_pole_supervised.toml states the weights of cart_pole_offset.toml's law, not its coefficients; the
    law it loads is the one cart_pole_offset.toml copies and the report's swing-up case runs, bit for bit."""
    import tomllib

    from hosmc.suites.underactuated import DESIGNS

    table = tomllib.loads(SUPERVISED.read_text())["controllers"]["supervisor"]["second"]
    Q, R = DESIGNS["cart_pole_offset"]["lqr_smc"]
    assert table == {"name": "lqr_smc", "lqr_Q": list(Q), "lqr_R": R}
    sc = load_scenario(SUPERVISED)
    law = sc.controllers["supervisor"].second
    assert _bits(law) == _bits(load_scenario(OFFSET).controllers["lqr_smc"])
    assert _bits(law) == _bits(lqr_surface(sc.plant, Q=list(Q), R=R))
