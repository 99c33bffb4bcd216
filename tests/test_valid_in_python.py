"""The valid-region test before a run is the user's function in plain Python: loading a scenario compiles no
plant, and the plain-Python answer is the compiled kernel's at states inside, outside and on the way out."""

from __future__ import annotations

import numpy as np
import pytest

import hosmc
from hosmc.plant import Plant
from hosmc.resources import scenario_dir
from hosmc.scenario import load_scenario
from hosmc.vector_plant import VectorPlant


def _refuse_compiling(monkeypatch: pytest.MonkeyPatch) -> None:
    def boom(self, *a, **k):  # noqa: ANN001, ANN002, ANN003, ANN202
        raise AssertionError(f"compiled the kernels of plant {self.name!r}")

    monkeypatch.setattr(VectorPlant, "compile", boom)
    monkeypatch.setattr(Plant, "compile", boom)


@pytest.mark.parametrize("name", ["arm/payload.toml", "vessel/move.toml", "underactuated/crane_step.toml",
                                  "underactuated/double_pendulum_offset.toml", "setpoint.toml"])  # fmt: skip
def test_loading_a_scenario_compiles_no_plant(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    _refuse_compiling(monkeypatch)
    sc = load_scenario(scenario_dir() / name)
    assert sc.plant.name


def test_an_initial_state_off_the_rail_is_still_refused(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:  # noqa: ANN001
    _refuse_compiling(monkeypatch)
    base = scenario_dir() / "underactuated" / "crane_step.toml"
    f = tmp_path / "off.toml"
    f.write_text(f'base = "{base}"\n[initial]\nq = [9.0, 0.0]\nq_dot = [0.0, 0.0]\n')
    with pytest.raises(hosmc.scenario.ScenarioError) as info:
        load_scenario(f)
    assert "initial" in str(info.value) and "valid" in str(info.value)


@pytest.mark.parametrize("factory", ["cart_pole", "overhead_crane", "double_pendulum_cart"])
def test_plain_python_answers_as_the_compiled_kernel(factory: str) -> None:
    plant = getattr(hosmc, factory)()
    rng = np.random.default_rng(3)
    kern = plant.kernels.valid
    p = plant.p_true
    answers = set()
    for scale in (0.1, 1.0, 3.0, 10.0):  # inside the rail and angle limits, and ever further out
        for _ in range(25):
            q, qd = scale * rng.standard_normal(plant.n), scale * rng.standard_normal(plant.n)
            want = bool(kern(0.0, q, qd, p.copy()) > 0.5)
            assert plant.is_valid(0.0, q, qd) is want, (q, qd)
            answers.add(want)
    assert answers == {True, False}  # both sides of the region were visited


def test_a_scalar_plants_test_answers_as_its_kernel() -> None:
    plant = hosmc.Plant("bounded", hosmc.inverted_pendulum().F, hosmc.inverted_pendulum().G,
                        hosmc.inverted_pendulum().params, valid=_inside)  # fmt: skip
    kern = plant.kernels.valid
    for x in (-2.0, -1.0, 0.0, 0.99, 1.0, 1.01, 5.0):
        assert plant.is_valid(0.0, x, 0.0) is bool(kern(0.0, x, 0.0, plant.p_true) > 0.5)
    assert plant.is_valid(0.0, 0.5, 0.0) and not plant.is_valid(0.0, 1.5, 0.0)


def _inside(t, x, xd, p):  # noqa: ANN001, ANN202
    return abs(x) < 1.0
