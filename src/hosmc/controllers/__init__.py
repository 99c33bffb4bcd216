"""Controllers: the paper's APID-TOSMC, its two (reconstructed) baselines and the classic SMC family.

A controller is one module with a parameter dataclass and a step kernel (contract in
:mod:`hosmc.controllers.base`), made available by name with :func:`register_controller`, or, from
another installed package, by an entry point in the group ``hosmc.controllers`` (``docs/extending.md``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from ..plugins import PluginError, Registry
from ..validation import InputError, bounds_problem, check_number
from . import aggregated_apid, hierarchical, lqr_surface, supervisor, swing_up  # noqa: F401 - they register their laws
from .apid_sosmc import APIDSOSMC
from .apid_tosmc import APIDTOSMC
from .atosmc import ATOSMC
from .base import ControllerParams, fields_view, kernel_of, njit_step_of, trial_step
from .levant_hosm import NestedHOSM3, QuasiContinuousHOSM3
from .multivariable import MVSuperTwisting, UnitVectorSMC, trial_mv_step
from .open_loop import OpenLoop
from .smc import SMC
from .super_twisting import SuperTwisting
from .underactuated import UNDERACTUATED_LAWS, trial_ua_step

__all__ = [
    "APIDTOSMC", "APIDSOSMC", "ATOSMC", "SMC", "SuperTwisting", "NestedHOSM3", "QuasiContinuousHOSM3", "OpenLoop",
    "ControllerParams", "REGISTRY",
    "ENTRY_POINT_GROUP", "get_controller", "make_controller", "register_controller", "kernel_of", "njit_step_of",
    "fields_view", "law_kind", "scalar_controllers",
]  # fmt: skip

#: Entry-point group in which other installed packages declare their controller classes.
ENTRY_POINT_GROUP = "hosmc.controllers"


def _check_names(cls: type, attr: str) -> None:
    names = getattr(cls, attr, None)
    if not isinstance(names, tuple) or not all(isinstance(n, str) and n.isidentifier() for n in names):
        raise PluginError(f"controller {cls.__name__}: {attr} must be a tuple of identifiers, got {names!r}")
    if len(set(names)) != len(names):
        raise PluginError(f"controller {cls.__name__}: {attr} repeats a name: {names!r}")


def check_controller_class(cls: Any) -> type[ControllerParams]:
    """``cls`` if it satisfies the controller contract's shape; otherwise :class:`PluginError` saying why.

    Checked: a dataclass subclassing :class:`ControllerParams`, a ``NAME`` that is an identifier, a
    ``LABEL``, a step (``kernel`` or ``step``), ``STATE_NAMES`` / ``INFO_NAMES`` tuples of distinct
    identifiers, ``OPTIONS`` naming fields and, when every field has a default, defaults that validate
    and an initial state of ``len(STATE_NAMES)`` float64 entries.
    """
    if not (isinstance(cls, type) and issubclass(cls, ControllerParams)):
        raise PluginError(f"a controller must be a subclass of hosmc.controllers.ControllerParams, got {cls!r}")
    where = f"controller {cls.__name__}"
    if "__dataclass_fields__" not in cls.__dict__:
        raise PluginError(f"{where}: must be decorated with @dataclasses.dataclass(frozen=True)")
    if not (isinstance(cls.NAME, str) and cls.NAME.isidentifier()):
        raise PluginError(f"{where}: NAME must be an identifier such as 'my_pid', got {cls.NAME!r}")
    if not (isinstance(cls.LABEL, str) and cls.LABEL):
        raise PluginError(f"{where}: LABEL must be a non-empty string, got {cls.LABEL!r}")
    if not isinstance(cls.DESCRIPTION, str):
        raise PluginError(f"{where}: DESCRIPTION must be a string (one line for 'hosmc list'), got {cls.DESCRIPTION!r}")
    underactuated = bool(getattr(cls, "UNDERACTUATED", False))
    multivariable = bool(getattr(cls, "MULTIVARIABLE", False))
    try:
        if not (underactuated or multivariable):  # laws over every axis have no scalar step: tried below
            cls.step  # noqa: B018 - derives the packed step from ``kernel`` (or finds the class's own ``step``)
    except AttributeError:
        raise PluginError(f"{where}: has no step kernel; set kernel = staticmethod(my_kernel)") from None
    _check_names(cls, "STATE_NAMES")
    _check_names(cls, "INFO_NAMES")
    fields = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(cls.OPTIONS) - fields)
    if unknown:
        raise PluginError(f"{where}: OPTIONS name no field: {', '.join(unknown)}")
    _check_tune_space(cls, where)
    if all(f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
           for f in dataclasses.fields(cls)):  # fmt: skip
        try:
            cls()
        except InputError as err:
            raise PluginError(f"{where}: its defaults are invalid: {err}") from None
        # the initial state's length and type too (hosmc.controllers.base.check_initial_state)
        (trial_ua_step if underactuated else trial_mv_step if multivariable else trial_step)(cls)
    return cls


def _check_tune_space(cls: type[ControllerParams], where: str) -> None:
    """Refuse a ``TUNE_SPACE`` that ``hosmc tune`` could not search: each entry must name a numeric field (not an
    option) and give ``(low, high, log)`` with finite bounds that :func:`~hosmc.validation.bounds_problem`
    accepts, the rule a study's ``[tune.params]`` follows. Checked at registration, so the error names the
    class that declares the space rather than a key of a study the user wrote."""
    space = cls.TUNE_SPACE
    if not isinstance(space, dict):
        raise PluginError(f"{where}: TUNE_SPACE must be a dict {{field: (low, high, log)}}, got {space!r}")
    numeric = cls.numeric_fields()
    for name, spec in space.items():
        entry = f"TUNE_SPACE[{name!r}]"
        key = f"{where}: {entry}"
        if name not in numeric:
            why = "is an option, not a number" if name in cls.OPTIONS else "is not a field"
            raise PluginError(f"{key} {why}; numeric fields: {', '.join(numeric)}")
        if not (isinstance(spec, tuple) and len(spec) == 3):
            raise PluginError(f"{key} must be a tuple (low, high, log), got {spec!r}")
        low, high, log = spec
        if not isinstance(log, bool):
            raise PluginError(f"{key}: log must be True or False, got {log!r}")
        try:
            lo = check_number(entry, "low", low)
            hi = check_number(entry, "high", high)
        except InputError as err:
            raise PluginError(f"{where}: {err}") from None
        problem = bounds_problem(lo, hi, log)
        if problem:
            raise PluginError(f"{key}: {problem[0]}: {problem[1]}, got {spec!r}")


def _adopt(name: str, obj: Any) -> type[ControllerParams]:
    cls = check_controller_class(obj)
    if cls.NAME != name:
        raise PluginError(f"the class {cls.__name__} is named '{cls.NAME}'; the entry point must be named so too")
    return cls


#: Registered controllers by name: the feedback laws to compare. ``OpenLoop`` is not one of them; it is
#: how external agents (adapters) feed an input into the loop. Other installed packages' controllers
#: (entry points of :data:`ENTRY_POINT_GROUP`) appear here when first looked up.
REGISTRY: Registry[type[ControllerParams]] = Registry("controller", ENTRY_POINT_GROUP, _adopt)


def register_controller(cls: type[ControllerParams], *, replace: bool = False) -> type[ControllerParams]:
    """Make controller ``cls`` available by its ``NAME`` to scenario files, study files and the CLI.

    Usable as a class decorator. Registering the same class again does nothing; another class under a
    name already taken is a :class:`~hosmc.plugins.PluginError` (a subclass of
    :class:`~hosmc.validation.InputError`) unless ``replace=True``, as is a class that does not satisfy the
    contract of :mod:`hosmc.controllers.base` (see :func:`check_controller_class`).
    """
    check_controller_class(cls)
    REGISTRY.register(cls.NAME, cls, lambda c: f"{c.__module__}.{c.__qualname__}", replace=replace)
    return cls


for _cls in (APIDTOSMC, APIDSOSMC, ATOSMC, SMC, SuperTwisting, NestedHOSM3, QuasiContinuousHOSM3,
             MVSuperTwisting, UnitVectorSMC, *UNDERACTUATED_LAWS):
    register_controller(_cls)


def law_kind(cls: Any) -> str:
    """What a law (class or instance) acts on: ``"scalar"`` (one axis, or each channel of a fully actuated plant
    through the decoupling), ``"multivariable"`` (the sliding vector of every axis at once,
    :mod:`hosmc.controllers.multivariable`) or ``"underactuated"`` (the whole state of a plant with ``m <= n``
    inputs, :mod:`hosmc.controllers.underactuated`)."""
    if getattr(cls, "UNDERACTUATED", False):
        return "underactuated"
    if getattr(cls, "MULTIVARIABLE", False):
        return "multivariable"
    return "scalar"


def scalar_controllers() -> dict[str, type[ControllerParams]]:
    """The registered laws with a scalar step, by name (those a plant with one axis runs)."""
    return {n: c for n, c in REGISTRY.items() if law_kind(c) == "scalar"}


def get_controller(name: str) -> type[ControllerParams]:
    """The parameter class registered as ``name``; unknown names list the valid ones."""
    if name not in REGISTRY:
        raise InputError(f"unknown controller '{name}'; valid: {', '.join(sorted(REGISTRY))}")
    return REGISTRY[name]


def make_controller(name: str, **params: object) -> ControllerParams:
    """Build the parameters of controller ``name``; unknown parameter names are errors."""
    cls = get_controller(name)
    valid = {f.name for f in dataclasses.fields(cls)}
    for k in params:
        if k not in valid:
            raise InputError(f"unknown parameter '{k}' for controller '{name}'; valid: {', '.join(sorted(valid))}")
    return cls(**params)  # type: ignore[arg-type]
