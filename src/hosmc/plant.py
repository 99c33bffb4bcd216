"""Scalar second-order, control-affine plants.

.. math::  x'' = F(t, x, x') + G(t, x, x')\\,(u + d_u(t)) + d_a(t)

A plant is a frozen dataclass of primary parameters plus two pure functions ``F(t, x, x_dot, p)`` and
``G(t, x, x_dot, p)`` and an optional valid-region test ``valid(t, x, x_dot, p) -> bool``. Inside those
functions ``p`` has the dataclass's fields as attributes (``p.mc``), so a user plant reads like its
equations. The same functions run compiled (numba) or as plain Python (see :mod:`hosmc._jit`).

Parametric uncertainty is the paper's Eq. (2): the simulated plant uses the *true* parameter set, the
controller's nominal model ``F_n, G_n`` the *nominal* one. By default they are equal.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections import namedtuple
from collections.abc import Callable
from typing import Any

import numpy as np

from . import _jit

__all__ = ["Plant", "PlantKernels", "pack_params"]


def _check_params(params: Any, where: str) -> None:
    if not dataclasses.is_dataclass(params) or isinstance(params, type):
        raise TypeError(f"{where}: plant parameters must be a dataclass instance, got {type(params).__name__}")
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise TypeError(f"{where}: parameter '{f.name}' must be a real number, got {v!r}")
        if not math.isfinite(float(v)):
            raise ValueError(f"{where}: parameter '{f.name}' must be finite, got {v!r}")


def pack_params(params: Any) -> np.ndarray:
    """Pack a parameter dataclass into a float64 array in field order (the kernels' ``p``)."""
    return np.array([float(getattr(params, f.name)) for f in dataclasses.fields(params)], dtype=np.float64)


@dataclasses.dataclass(frozen=True)
class PlantKernels:
    """Compiled (or plain-Python) F, G and valid-region functions taking packed parameter arrays."""

    F: Any
    G: Any
    valid: Any
    #: the same wrappers as ordinary jitted functions, for loops specialised (inlined) per plant
    F_inline: Any = None
    G_inline: Any = None
    valid_inline: Any = None


_KERNEL_CACHE: dict[tuple[Any, ...], PlantKernels] = {}

_WRAP_SRC = """
def wrapped(t, x, xd, p):
    return {ret}
"""


def _wrap(fn: Callable[..., Any], nt: type, n: int, as_valid: bool) -> Callable[..., float]:
    """Turn ``fn(t, x, xd, params)`` into ``wrapped(t, x, xd, p_array)`` for a fixed arity ``n``."""
    args = ", ".join(f"p[{i}]" for i in range(n))
    call = f"fn(t, x, xd, NT({args}))"
    ret = f"1.0 if {call} else 0.0" if as_valid else f"float({call})" if not _jit.JIT_ENABLED else call
    ns: dict[str, Any] = {"fn": fn, "NT": nt}
    exec(_WRAP_SRC.format(ret=ret), ns)  # noqa: S102 - generated from field names only, never user text
    return ns["wrapped"]


def _always_valid(t: float, x: float, xd: float, p: Any) -> bool:
    return True


def _compile_kernels(F: Callable, G: Callable, valid: Callable | None, param_type: type) -> PlantKernels:
    key = (F, G, valid, param_type)
    hit = _KERNEL_CACHE.get(key)
    if hit is not None:
        return hit
    names = [f.name for f in dataclasses.fields(param_type)]
    nt = namedtuple(f"{param_type.__name__}Tuple", names)  # noqa: PYI024
    valid_fn = valid if valid is not None else _always_valid
    if _jit.JIT_ENABLED:
        Fj, Gj, Vj = (_jit.njit(f, cache=False) for f in (F, G, valid_fn))
    else:
        Fj, Gj, Vj = F, G, valid_fn
    n = len(names)
    wF, wG, wV = _wrap(Fj, nt, n, False), _wrap(Gj, nt, n, False), _wrap(Vj, nt, n, True)
    kern = PlantKernels(
        F=_jit.cfunc(_jit.PLANT_FN_SIG, wF, cache=False),
        G=_jit.cfunc(_jit.PLANT_FN_SIG, wG, cache=False),
        valid=_jit.cfunc(_jit.PLANT_FN_SIG, wV, cache=False),
        F_inline=_jit.njit(wF, cache=False),
        G_inline=_jit.njit(wG, cache=False),
        valid_inline=_jit.njit(wV, cache=False),
    )
    _KERNEL_CACHE[key] = kern
    return kern


class Plant:
    """A scalar second-order control-affine plant with a true and a nominal parameter set.

    Parameters
    ----------
    name : str
        Short identifier, used in outputs.
    F, G : callable
        Pure functions ``F(t, x, x_dot, p) -> float`` [x-units/s^2] and ``G(t, x, x_dot, p) -> float``
        [x-units/s^2 per input unit]. ``p`` exposes the parameter dataclass's fields as attributes.
        They must be numba-compilable (plain arithmetic and ``math`` functions).
    params : dataclass instance
        True (simulated) parameter set; every field a finite real number.
    nominal : dataclass instance, optional
        The controller's model ``F_n, G_n`` (Eq. 2). Defaults to ``params`` (no parametric error).
    valid : callable, optional
        ``valid(t, x, x_dot, p) -> bool``; a run stops with status ``left_valid_region`` when it is False.
    labels : tuple of str
        Names of ``x``, ``x_dot`` and ``u`` for plots and files, e.g. ``("theta", "theta_dot", "force")``.
    units : tuple of str
        Units of ``x``, ``x_dot`` and ``u``, e.g. ``("rad", "rad/s", "N")``.
    """

    def __init__(
        self,
        name: str,
        F: Callable[..., float],
        G: Callable[..., float],
        params: Any,
        *,
        nominal: Any | None = None,
        valid: Callable[..., bool] | None = None,
        labels: tuple[str, str, str] = ("x", "x_dot", "u"),
        units: tuple[str, str, str] = ("", "", ""),
    ) -> None:
        _check_params(params, f"plant '{name}'")
        nominal = params if nominal is None else nominal
        _check_params(nominal, f"plant '{name}' (nominal)")
        if type(nominal) is not type(params):
            raise TypeError(
                f"plant '{name}': nominal parameters must be a {type(params).__name__}, "
                f"got {type(nominal).__name__}"
            )
        self.name = name
        self.F = F
        self.G = G
        self.valid = valid
        self.params = params
        self.nominal = nominal
        self.labels = labels
        self.units = units

    # -- derived views -------------------------------------------------------------------------
    @property
    def kernels(self) -> PlantKernels:
        """The compiled kernels (compiled once per process for a given F, G, valid and dataclass)."""
        return _compile_kernels(self.F, self.G, self.valid, type(self.params))

    @property
    def p_true(self) -> np.ndarray:
        """True parameters packed as a float64 array."""
        return pack_params(self.params)

    @property
    def p_nominal(self) -> np.ndarray:
        """Nominal parameters packed as a float64 array."""
        return pack_params(self.nominal)

    def replace(self, *, params: Any | None = None, nominal: Any | None = None) -> Plant:
        """Return a copy with another true and/or nominal parameter set."""
        return Plant(
            self.name,
            self.F,
            self.G,
            self.params if params is None else params,
            nominal=self.nominal if nominal is None else nominal,
            valid=self.valid,
            labels=self.labels,
            units=self.units,
        )

    def with_true(self, **changes: float) -> Plant:
        """Copy whose *true* parameters differ (the nominal model is kept): parametric uncertainty."""
        return self.replace(params=dataclasses.replace(self.params, **changes))

    def with_nominal(self, **changes: float) -> Plant:
        """Copy whose *nominal* (controller model) parameters differ."""
        return self.replace(nominal=dataclasses.replace(self.nominal, **changes))

    def evaluate(self, t: float, x: float, x_dot: float, nominal: bool = False) -> tuple[float, float]:
        """``(F, G)`` at one state, with the true (default) or nominal parameters."""
        p = self.p_nominal if nominal else self.p_true
        k = self.kernels
        return float(k.F(t, x, x_dot, p)), float(k.G(t, x, x_dot, p))

    def is_valid(self, t: float, x: float, x_dot: float) -> bool:
        """The plant's valid-region test at one state (true parameters)."""
        return bool(self.kernels.valid(t, x, x_dot, self.p_true) > 0.5)

    def describe(self) -> dict[str, Any]:
        """Plain-data description for metadata files."""
        return {
            "name": self.name,
            "params": dataclasses.asdict(self.params),
            "nominal": dataclasses.asdict(self.nominal),
            "labels": list(self.labels),
            "units": list(self.units),
        }

    def __repr__(self) -> str:
        return f"Plant({self.name!r}, params={self.params!r}, nominal={self.nominal!r})"
