"""Registered plants, by name, so scenario files and the CLI can refer to them.

A plant entry is its parameter dataclass and a factory ``factory(params, nominal) -> Plant``. A user plant
becomes available to scenario files with :func:`register_plant`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .pendulum import PendulumParams, inverted_pendulum
from .plant import Plant

__all__ = ["PlantEntry", "PLANTS", "register_plant", "get_plant"]


@dataclass(frozen=True)
class PlantEntry:
    """A registered plant: parameter type, factory and a one-line description."""

    name: str
    params_type: type
    factory: Callable[[Any, Any], Plant]
    description: str


PLANTS: dict[str, PlantEntry] = {}


def register_plant(name: str, params_type: type, factory: Callable[[Any, Any], Plant], description: str) -> None:
    """Make a plant available to scenario files under ``name`` (re-registering replaces it)."""
    PLANTS[name] = PlantEntry(name, params_type, factory, description)


def get_plant(name: str) -> PlantEntry:
    """The registered plant ``name``; unknown names list the valid ones."""
    try:
        return PLANTS[name]
    except KeyError:
        raise ValueError(f"unknown plant '{name}'; valid: {', '.join(sorted(PLANTS))}") from None


register_plant(
    "inverted_pendulum",
    PendulumParams,
    inverted_pendulum,
    "cart-pole of Liu's benchmark (mc=1 kg, m=0.1 kg, l=0.5 m, g=9.8), the paper's plant (INFERRED)",
)
