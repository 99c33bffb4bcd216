"""Controllers: the paper's APID-TOSMC, its two (reconstructed) baselines and the classic SMC family.

A new controller is one module with a parameter dataclass and a step kernel (contract in
:mod:`hosmc.controllers.base`) plus one entry in :data:`REGISTRY`.
"""

from __future__ import annotations

from .apid_sosmc import APIDSOSMC
from .apid_tosmc import APIDTOSMC
from .atosmc import ATOSMC
from .base import ControllerParams, kernel_of, njit_step_of
from .levant_hosm import NestedHOSM3, QuasiContinuousHOSM3
from .open_loop import OpenLoop
from .smc import SMC
from .super_twisting import SuperTwisting

__all__ = [
    "APIDTOSMC", "APIDSOSMC", "ATOSMC", "SMC", "SuperTwisting", "NestedHOSM3", "QuasiContinuousHOSM3", "OpenLoop",
    "ControllerParams", "REGISTRY",
    "get_controller", "make_controller", "kernel_of", "njit_step_of",
]  # fmt: skip

#: Registered controllers by name: the feedback laws to compare. ``OpenLoop`` is not one of them; it is
#: how external agents (adapters) feed an input into the loop.
REGISTRY: dict[str, type[ControllerParams]] = {
    c.NAME: c for c in (APIDTOSMC, APIDSOSMC, ATOSMC, SMC, SuperTwisting, NestedHOSM3, QuasiContinuousHOSM3)
}


def get_controller(name: str) -> type[ControllerParams]:
    """The parameter class registered as ``name``; unknown names list the valid ones."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown controller '{name}'; valid: {', '.join(sorted(REGISTRY))}") from None


def make_controller(name: str, **params: object) -> ControllerParams:
    """Build the parameters of controller ``name``; unknown parameter names are errors."""
    import dataclasses

    cls = get_controller(name)
    valid = {f.name for f in dataclasses.fields(cls)}
    for k in params:
        if k not in valid:
            raise ValueError(f"unknown parameter '{k}' for controller '{name}'; valid: {', '.join(sorted(valid))}")
    return cls(**params)  # type: ignore[arg-type]
