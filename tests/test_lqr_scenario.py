"""The LQR surface designed from weights stated in a scenario file (``lqr_Q``, ``lqr_R``, ``lqr_q_eq`` in the
controller's table): the coefficients are :func:`hosmc.controllers.lqr_surface.lqr_surface`'s, and each bad
input is one line naming the file, the key and the value (exit code 2)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import pytest

from hosmc.cli import main
from hosmc.scenario import ScenarioError, load_scenario

pytest.importorskip("scipy")
from hosmc.controllers.lqr_surface import lqr_surface  # noqa: E402

FIELDS = ("c1", "c2", "c3", "d1", "d2", "d3")

SCENARIO = """
[scenario]
name = "lqr_from_weights"
T = 0.05
Ts = 1e-3
controllers = ["lqr_smc"]

[plant]
model = "{model}"

[initial]
q = {q0}
q_dot = {qd0}

[controllers.lqr_smc]
{table}
"""


def _write(tmp_path: Path, table: str, model: str = "cart_pole", n: int = 2) -> Path:
    path = tmp_path / "lqr.toml"
    zeros = [0.0] * n
    path.write_text(SCENARIO.format(model=model, table=table, q0=[0.0, 0.1, 0.0][:n] if n < 3 else [0.0, 0.1, 0.1],
                                    qd0=zeros))  # fmt: skip
    return path


def test_designed_surface_is_lqr_surfaces(tmp_path: Path) -> None:
    sc = load_scenario(_write(tmp_path, "lqr_Q = [1.0, 10.0, 1.0, 1.0]\nlqr_R = 0.1\nbeta = 6.0"))
    want = lqr_surface(sc.plant, Q=[1.0, 10.0, 1.0, 1.0], R=0.1, beta=6.0)
    assert sc.controllers["lqr_smc"] == want  # every field, the designed ones to the bit
    assert want.c2 != 0.0 and want.d2 != 0.0
    # a full matrix and an equilibrium given; the double pendulum's three axes
    sc = load_scenario(_write(tmp_path, "lqr_Q = [[2, 0, 0, 0], [0, 3, 0, 0], [0, 0, 1, 0.5], [0, 0, 0.5, 1]]\n"
                                        "lqr_R = 2\nlqr_q_eq = [0.3, 0.0]"))  # fmt: skip
    Q = [[2, 0, 0, 0], [0, 3, 0, 0], [0, 0, 1, 0.5], [0, 0, 0.5, 1]]
    assert sc.controllers["lqr_smc"] == lqr_surface(sc.plant, Q=Q, R=2.0, q_eq=[0.3, 0.0])
    sc = load_scenario(_write(tmp_path, "lqr_Q = [1, 10, 10, 1, 1, 1]\nlqr_R = 0.1", "double_pendulum_cart", 3))
    assert sc.controllers["lqr_smc"] == lqr_surface(sc.plant, Q=[1, 10, 10, 1, 1, 1], R=0.1)


def test_the_suites_designs_are_what_a_file_with_the_weights_gives(tmp_path: Path) -> None:
    """The cart-pole file's copied coefficients (checked by the suite against its design) equal the design a file
    stating the same weights gives."""
    from hosmc.scenario_io import find_scenario_dir
    from hosmc.suites.underactuated import DESIGNS

    copied = load_scenario(find_scenario_dir() / "underactuated" / "cart_pole_offset.toml").controllers["lqr_smc"]
    Q, R = DESIGNS["cart_pole_offset"]["lqr_smc"]
    sc = load_scenario(_write(tmp_path, f"lqr_Q = {list(Q)}\nlqr_R = {R}"))
    for f in FIELDS:
        assert math.isclose(getattr(sc.controllers["lqr_smc"], f), getattr(copied, f), rel_tol=1e-6, abs_tol=1e-12)


@pytest.mark.parametrize(
    ("table", "key", "problem", "value"),
    [
        ("lqr_Q = [1.0, 10.0, 1.0]\nlqr_R = 0.1", "controllers.lqr_smc.lqr_Q",
         "must be a symmetric 4 x 4 matrix of finite numbers or its diagonal (4 numbers: the plant has 2 axes)",
         "[1.0, 10.0, 1.0]"),
        ("lqr_Q = [[1, 2], [3, 4]]\nlqr_R = 0.1", "controllers.lqr_smc.lqr_Q", "must be a symmetric 4 x 4", "[[1, 2]"),
        ("lqr_Q = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]\nlqr_R = 0.1",
         "controllers.lqr_smc.lqr_Q", "must be a symmetric 4 x 4", "[[1, 0, 0, 0]"),
        ("lqr_Q = [1.0, -10.0, 1.0, 1.0]\nlqr_R = 0.1", "controllers.lqr_smc.lqr_Q",
         "must be positive semi-definite (its smallest eigenvalue is -10)", "[1.0, -10.0, 1.0, 1.0]"),
        ("lqr_Q = [1.0, 10.0, 1.0, 1.0]\nlqr_R = 0.0", "controllers.lqr_smc.lqr_R", "must be > 0", "0.0"),
        ("lqr_Q = [1.0, 10.0, 1.0, 1.0]\nlqr_R = -1", "controllers.lqr_smc.lqr_R", "must be > 0", "-1"),
        ("lqr_Q = [1.0, 10.0, 1.0, 1.0]", "controllers.lqr_smc.lqr_R", "must be given with lqr_Q", None),
        ("lqr_Q = [1.0, 10.0, 1.0, 1.0]\nlqr_R = 0.1\nc1 = 2.0", "controllers.lqr_smc.c1",
         "comes from the design (lqr_Q, lqr_R); give the weights or the coefficients, not both", "2.0"),
        ("lqr_Q = [1.0, 10.0, 1.0, 1.0]\nlqr_R = 0.1\nlqr_q_eq = [0.0, 0.5]", "controllers.lqr_smc.lqr_q_eq",
         "must be an equilibrium of the plant", "[0.0, 0.5]"),
    ],
)  # fmt: skip
def test_bad_weights_are_one_line_naming_file_key_value(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], table: str, key: str, problem: str, value: str | None
) -> None:
    path = _write(tmp_path, table)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: key '{key}': {problem}"), msg
    if value is not None:
        assert f"(got {value}" in msg, msg
    # through the command line: one line on stderr, exit code 2, nothing written
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and key in err, err
    assert not (tmp_path / "out").exists()


# -- a plant whose linearisation is not stabilisable: an unstable axis the input does not reach ----------------
@dataclass(frozen=True)
class SplitParams:
    a: float = 4.0  # q2'' = a q2: an unstable mode, no input in it [1/s^2]


def split_M(t, q, p, out):  # noqa: ANN001, ANN201
    out[0, 0] = 1.0
    out[0, 1] = 0.0
    out[1, 0] = 0.0
    out[1, 1] = 1.0


def split_h(t, q, qd, p, out):  # noqa: ANN001, ANN201
    out[0] = 0.0
    out[1] = -p.a * q[1]


def split_B(t, q, p, out):  # noqa: ANN001, ANN201
    out[0, 0] = 1.0
    out[1, 0] = 0.0


@pytest.fixture
def split_plant(monkeypatch: pytest.MonkeyPatch) -> str:
    from hosmc.registry import PLANTS, PlantEntry
    from hosmc.vector_plant import LagrangianPlant

    def make(p: SplitParams, nom: SplitParams) -> LagrangianPlant:
        return LagrangianPlant("lqr_test_split", split_M, split_h, split_B, p, n=2, m=1, labels=("x", "y"),
                               input_labels=("F",)).with_nominal(**vars(nom))  # fmt: skip

    monkeypatch.setitem(PLANTS._items, "lqr_test_split", PlantEntry("lqr_test_split", SplitParams, make, "test"))
    return "lqr_test_split"


def test_a_plant_that_is_not_stabilisable_is_named(tmp_path: Path, split_plant: str,
                                                   capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    path = _write(tmp_path, "lqr_Q = [1.0, 1.0, 1.0, 1.0]\nlqr_R = 1.0", model=split_plant)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: key 'plant.model': must have a stabilisable linearisation at q_eq = [0.0, 0.0] "
                          "for an LQR surface; the input does not reach its modes 2"), msg  # fmt: skip
    assert "(controllers.lqr_smc) (got 'lqr_test_split')" in msg, msg
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.strip().count("\n") == 0
