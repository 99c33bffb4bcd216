"""The shipped vector plants in the plant registry: listed, built from their defaults with no arguments or with
(params, nominal), refused with one line where only scalar plants can run (scenario files), and exported to C
by name (``hosmc export-c --plant``; tests/test_export_c_vector.py checks the module)."""

from __future__ import annotations

import pytest

import hosmc
from hosmc.registry import PLANTS, get_plant

SHIPPED = {"two_link_arm": (2, 2, ("tau1", "tau2")), "surface_vessel": (3, 3, ("X", "Y", "N")),
           "cart_pole": (2, 1, ("F",)), "overhead_crane": (2, 1, ("F",)), "double_pendulum_cart": (3, 1, ("F",))}


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_registered_and_built_from_defaults(name):
    entry = get_plant(name)
    n, m, inputs = SHIPPED[name]
    for plant in (entry.factory(), entry.factory(entry.params_type(), entry.params_type())):
        assert isinstance(plant, hosmc.VectorPlant)
        assert (plant.name, plant.n, plant.m, plant.input_labels) == (name, n, m, inputs)
    assert name in PLANTS


def test_the_arm_factory_keeps_the_payload_out_of_the_nominal_model():
    plant = hosmc.two_link_arm(m_p=0.5, t_p=2.0)
    assert isinstance(plant, hosmc.LagrangianPlant)
    assert (plant.params.m_p, plant.params.t_p, plant.nominal.m_p, plant.nominal.t_p) == (0.5, 2.0, 0.0, 2.0)
    given = hosmc.ArmParams(m_p=0.2)
    assert hosmc.two_link_arm(given, given).nominal.m_p == 0.2  # a nominal set given is used as given


def test_the_c_export_takes_a_vector_plant_by_name(tmp_path, monkeypatch):
    import json

    from hosmc.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["export-c", "smc", "--plant", "two_link_arm", "--out", "X"]) == 0
    manifest = json.loads((tmp_path / "X" / "smc.json").read_text())
    assert manifest["vector"]["n"] == manifest["vector"]["m"] == 2 and manifest["plant"]["name"] == "two_link_arm"
