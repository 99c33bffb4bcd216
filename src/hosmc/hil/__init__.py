"""A real-time loop over the network, in the shape of hardware-in-the-loop.

The plant side (:class:`~hosmc.hil.plant.PlantServer`) steps a scenario's plant in real time at ``Ts``
behind a UDP socket; the controller side (:class:`~hosmc.hil.control.ControlClient`) answers each
measurement with the control of its sample. The wire format is :mod:`hosmc.hil.protocol`, the injected
impairments :mod:`hosmc.hil.link`, the statistics :mod:`hosmc.hil.stats`, the commands ``hosmc hil plant``
and ``hosmc hil control`` :mod:`hosmc.hil.command`. ``docs/hil.md`` describes the whole.
"""

from __future__ import annotations

from .control import ControlClient, ControlReport, SampleController
from .link import Impairment
from .plant import FALLBACKS, HilRun, PlantServer
from .stats import HilStats

__all__ = [
    "PlantServer", "ControlClient", "ControlReport", "SampleController", "Impairment", "HilRun", "HilStats",
    "FALLBACKS",
]  # fmt: skip
