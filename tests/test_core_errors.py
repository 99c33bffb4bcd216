"""Every bad parameter raises an error that names the parameter."""

from __future__ import annotations

import dataclasses
import math

import pytest

import hosmc
from hosmc.cart_pole import cart_pole
from hosmc.controllers.lqr_surface import lqr_surface
from hosmc.controllers.supervisor import Supervisor
from hosmc.controllers.swing_up import EnergySwingUp

PLANT = hosmc.inverted_pendulum()
OK = dict(x0=(0.1, 0.0), T=0.01, Ts=1e-3)


def sim(**changes):
    return hosmc.simulate(PLANT, "smc", **(OK | changes))


@pytest.mark.parametrize("Ts", [0.0, -1e-3, math.nan, math.inf])
def test_bad_Ts(Ts):
    with pytest.raises(ValueError, match=r"'Ts'"):
        sim(Ts=Ts)


@pytest.mark.parametrize("T", [0.0, -1.0, math.nan])
def test_bad_T(T):
    with pytest.raises(ValueError, match=r"'T'"):
        sim(T=T)


@pytest.mark.parametrize(("T", "Ts"), [(0.0105, 1e-3), (1.0, 0.3), (1e-4, 1e-3)])
def test_T_not_a_multiple_of_Ts(T, Ts):
    with pytest.raises(ValueError, match=r"'T'.*not a whole multiple of Ts"):
        sim(T=T, Ts=Ts)


def test_T_multiple_of_Ts_up_to_rounding_is_accepted():
    r = sim(T=0.3, Ts=0.1)  # 0.3 / 0.1 = 2.9999999999999996
    assert len(r.t) == 4
    assert r.t[-1] == pytest.approx(0.3, abs=1e-15)


@pytest.mark.parametrize("n_sub", [0, -1, 1.5, True])
def test_bad_n_sub(n_sub):
    with pytest.raises(ValueError, match=r"'n_sub'"):
        sim(n_sub=n_sub)


@pytest.mark.parametrize("x0", [(1.6, 0.0), (-math.pi / 2, 0.0), (3.0, 1.0)])
def test_x0_outside_valid_region(x0):
    with pytest.raises(ValueError, match=r"'x0'.*outside the valid region"):
        sim(x0=x0)


@pytest.mark.parametrize("x0", [(math.nan, 0.0), (0.1,), (0.1, math.inf)])
def test_x0_malformed(x0):
    with pytest.raises(ValueError, match=r"'x0'"):
        sim(x0=x0)


@pytest.mark.parametrize("cls", [hosmc.APIDTOSMC, hosmc.APIDSOSMC])
@pytest.mark.parametrize("v", [0.0, -1.0])
def test_k_d_hat0_not_positive(cls, v):
    with pytest.raises(ValueError, match=r"'k_d_hat0'.*> 0"):
        cls(k_d_hat0=v)


def _example(cls):
    """Valid parameters of ``cls``: its defaults, or, for a law that has none for some fields (a surface designed
    for a plant, a supervisor of two laws), an instance built for the cart-pole."""
    if cls.NAME == "lqr_smc":
        return lqr_surface(cart_pole())
    if cls.NAME == "supervisor":
        return Supervisor(EnergySwingUp(), lqr_surface(cart_pole()))
    return cls()


def _numeric_fields(cls):
    return [f.name for f in dataclasses.fields(cls) if f.name not in cls.OPTIONS and f.name not in ("first", "second")]


@pytest.mark.parametrize(
    ("cls", "field"),
    [(cls, name) for cls in hosmc.CONTROLLERS.values() for name in _numeric_fields(cls)],
    ids=lambda v: v if isinstance(v, str) else v.NAME,
)
def test_nan_in_any_controller_parameter(cls, field):
    with pytest.raises(ValueError, match=rf"parameter '{field}' must be finite"):
        dataclasses.replace(_example(cls), **{field: math.nan})


@pytest.mark.parametrize(
    ("cls", "option"),
    [(cls, name) for cls in hosmc.CONTROLLERS.values() for name in cls.OPTIONS if name != "projection"],
    ids=lambda v: v if isinstance(v, str) else v.NAME,
)
def test_unknown_option_value(cls, option):
    with pytest.raises(ValueError, match=rf"parameter '{option}' must be one of"):
        dataclasses.replace(_example(cls), **{option: "foo"})


def test_option_cases_cover_the_documented_options():
    """Guard for the parametrisation above: it really contains the switching / singular options."""
    pairs = {(cls.NAME, name) for cls in hosmc.CONTROLLERS.values() for name in cls.OPTIONS}
    assert {("apid_tosmc", "switching"), ("apid_tosmc", "singular"), ("apid_sosmc", "switching"),
            ("smc", "switching")} <= pairs  # fmt: skip
    with pytest.raises(ValueError, match=r"'projection' must be one of"):
        hosmc.APIDTOSMC(projection="yes")


def test_unknown_controller_name():
    with pytest.raises(ValueError, match=r"unknown controller 'nope'; valid: .*apid_tosmc"):
        hosmc.make_controller("nope")
    with pytest.raises(ValueError, match=r"unknown controller 'nope'"):
        hosmc.simulate(PLANT, "nope", **OK)


def test_unknown_parameter_name_for_make_controller():
    with pytest.raises(ValueError, match=r"unknown parameter 'bogus' for controller 'smc'"):
        hosmc.make_controller("smc", bogus=1.0)
    assert hosmc.make_controller("smc", K=7.0) == hosmc.SMC(K=7.0)


@pytest.mark.parametrize("name", ["mc", "m", "l", "g"])
@pytest.mark.parametrize("v", [-0.1, 0.0])
def test_non_positive_pendulum_parameter(name, v):
    with pytest.raises(ValueError, match=rf"pendulum parameter '{name}' must be > 0"):
        hosmc.PendulumParams(**{name: v})


def test_negative_mass_via_with_true():
    with pytest.raises(ValueError, match=r"'m'"):
        PLANT.with_true(m=-0.1)


@pytest.mark.parametrize("d", [0.0, -1e-3])
def test_pulse_duration_not_positive(d):
    with pytest.raises(ValueError, match=r"'duration' must be > 0"):
        hosmc.Pulse(1.0, 0.5, d)
    with pytest.raises(ValueError, match=r"'duration'"):
        hosmc.pulse(1000.0, 0.5, d)


def test_negative_gain_names_the_gain():
    with pytest.raises(ValueError, match=r"'k3' must be >= 0"):
        hosmc.APIDTOSMC(k3=-1.0)
    with pytest.raises(ValueError, match=r"'gamma_d' must be > 0"):
        hosmc.APIDTOSMC(gamma_d=0.0)
    with pytest.raises(ValueError, match=r"'k_d' must be > 0"):
        hosmc.ATOSMC(k_d=0.0)
