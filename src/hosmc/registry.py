"""Registered plants, by name, so scenario files and the CLI can refer to them.

A plant entry is its parameter dataclass and a factory ``factory(params, nominal)`` returning a scalar
:class:`~hosmc.plant.Plant` or a :class:`~hosmc.vector_plant.VectorPlant` (the arm, the vessel). A user plant
becomes available to scenario files with :func:`register_plant` (in the same process), or from another
installed package by an entry point in the group ``hosmc.plants`` that names a :class:`PlantEntry`
(``docs/extending.md``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .arm import ArmParams, two_link_arm
from .cart_pole import CartPoleParams, cart_pole
from .crane import CraneParams, overhead_crane
from .double_pendulum import DoublePendulumParams, double_pendulum_cart
from .motor import MotorParams, dc_motor
from .pendulum import PendulumParams, inverted_pendulum
from .plant import Plant
from .plugins import PluginError, Registry
from .validation import InputError
from .vector_plant import VectorPlant
from .vessel import VesselParams, surface_vessel

__all__ = ["PlantEntry", "PLANTS", "ENTRY_POINT_GROUP", "register_plant", "get_plant", "is_vector_plant"]

#: Entry-point group in which other installed packages declare their plants (each a :class:`PlantEntry`).
ENTRY_POINT_GROUP = "hosmc.plants"


@dataclass(frozen=True)
class PlantEntry:
    """A registered plant: parameter type, factory and a one-line description.

    Attributes
    ----------
    name : str
        How scenario files name it (``[plant] model = "..."``); an identifier.
    params_type : type
        The parameter dataclass; every field has a default (the plant's nominal values).
    factory : callable
        ``factory(params, nominal) -> Plant | VectorPlant``: the plant with true and nominal parameters.
    description : str
        One line for ``hosmc list``.
    """

    name: str
    params_type: type
    factory: Callable[[Any, Any], Plant | VectorPlant]
    description: str


def is_vector_plant(plant: Any) -> bool:
    """True for a plant with several axes (:mod:`hosmc.vector_plant`, run by :mod:`hosmc.vector_loop`), False
    for a scalar :class:`~hosmc.plant.Plant`: the one test of which loop a plant needs."""
    return not isinstance(plant, Plant) and hasattr(plant, "n_work")


def _check_entry(entry: Any) -> PlantEntry:
    if not isinstance(entry, PlantEntry):
        raise PluginError(f"a plant must be a hosmc.registry.PlantEntry, got {type(entry).__name__}")
    where = f"plant '{entry.name}'"
    if not (isinstance(entry.name, str) and entry.name.isidentifier()):
        raise PluginError(f"a plant name must be an identifier such as 'my_arm', got {entry.name!r}")
    if not (isinstance(entry.params_type, type) and dataclasses.is_dataclass(entry.params_type)):
        raise PluginError(f"{where}: params_type must be a dataclass, got {entry.params_type!r}")
    if not callable(entry.factory):
        raise PluginError(f"{where}: factory must be callable, got {entry.factory!r}")
    if not isinstance(entry.description, str):
        raise PluginError(f"{where}: description must be a string, got {entry.description!r}")
    _trial(entry, where)
    return entry


def _trial(entry: PlantEntry, where: str) -> None:
    """Build the plant from its defaults and call its functions once in plain Python (:meth:`Plant.check`):
    a function that cannot work is refused when it is registered, not when a scenario first runs it."""
    try:
        params = entry.params_type()
        plant = entry.factory(params, params)
    except InputError as err:
        raise PluginError(f"{where}: cannot be built from its defaults: {err}") from None
    except Exception as err:  # noqa: BLE001 - a user's factory: any failure is reported as one line
        raise PluginError(f"{where}: its factory raises {type(err).__name__}: {err}") from None
    if not isinstance(plant, Plant | VectorPlant):
        raise PluginError(
            f"{where}: its factory must return a hosmc.Plant or a hosmc.VectorPlant, got {type(plant).__name__}"
        )
    plant.check()


def _adopt(name: str, obj: Any) -> PlantEntry:
    entry = _check_entry(obj)
    if entry.name != name:
        raise PluginError(f"the entry is named '{entry.name}'; the entry point must be named so too")
    return entry


#: Registered plants by name; other installed packages' plants (entry points of
#: :data:`ENTRY_POINT_GROUP`) appear here when first looked up.
PLANTS: Registry[PlantEntry] = Registry("plant", ENTRY_POINT_GROUP, _adopt)


def _origin(entry: PlantEntry) -> str:
    f = entry.factory
    return f"{getattr(f, '__module__', '?')}.{getattr(f, '__qualname__', type(f).__name__)}"


def register_plant(
    name: str, params_type: type, factory: Callable[[Any, Any], Plant | VectorPlant], description: str, *,
    replace: bool = False,
) -> None:
    """Make a plant available to scenario files under ``name``.

    Registering the same plant again does nothing; another plant under a name already taken is a
    :class:`~hosmc.plugins.PluginError` unless ``replace=True`` (the rule of :func:`register_controller`).
    """
    PLANTS.register(name, _check_entry(PlantEntry(name, params_type, factory, description)), _origin, replace=replace)


def get_plant(name: str) -> PlantEntry:
    """The registered plant ``name``; unknown names list the valid ones."""
    if name not in PLANTS:
        raise InputError(f"unknown plant '{name}'; valid: {', '.join(sorted(PLANTS))}")
    return PLANTS[name]


register_plant(
    "inverted_pendulum",
    PendulumParams,
    inverted_pendulum,
    "cart-pole of Liu's benchmark (mc=1 kg, m=0.1 kg, l=0.5 m, g=9.8), the paper's plant (INFERRED)",
)
register_plant(
    "dc_motor",
    MotorParams,
    dc_motor,
    "DC motor position loop (J=0.01 kg m^2, b=0.1 N m s/rad, K_t=0.05 N m/A, Coulomb friction GUESS), "
    "input current [A]",
)
register_plant(
    "two_link_arm",
    ArmParams,
    two_link_arm,
    "planar two-link arm (Spong et al. 2006; OpenSMC's TwoLinkArm defaults), n = m = 2, joint torques [N m], "
    "friction and a payload m_p from t_p (nominal: none)",
)
register_plant(
    "surface_vessel",
    VesselParams,
    surface_vessel,
    "CyberShip II, Fossen's 3-DOF ship model (Skjetne et al. 2004), n = m = 3, q = (x, y, psi) in NED, "
    "surge/sway forces [N] and yaw moment [N m]",
)
register_plant(
    "cart_pole",
    CartPoleParams,
    cart_pole,
    "cart-pole with the cart as a state (Liu's parameters, Barto et al. 1983), q = (x, theta), theta = 0 upright, "
    "n = 2, m = 1, force [N], rail |x| <= x_max",
)
register_plant(
    "overhead_crane",
    CraneParams,
    overhead_crane,
    "single-pendulum overhead crane of Qian and Yi 2015 (M = 37.32 kg, m = 5 kg, l = 1.05 m), q = (x, theta), "
    "theta = 0 hanging, n = 2, m = 1, force [N]",
)
register_plant(
    "double_pendulum_cart",
    DoublePendulumParams,
    double_pendulum_cart,
    "double inverted pendulum on a cart (dip-smc-pso's parameters), q = (x, theta1, theta2), absolute angles, "
    "n = 3, m = 1, force [N]",
)
