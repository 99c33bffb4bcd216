"""What every controller shares: validated frozen parameters, an explicit state and one step kernel.

Contract for a controller (numbered so an implementer can check each point; ``docs/extending.md`` has a
worked example):

1. A frozen dataclass subclassing :class:`ControllerParams` with the paper's names and defaults. Every
   field is a real number (NumPy scalars included) or one of the values listed in ``OPTIONS``; its
   ``_validate`` raises :class:`hosmc.validation.ParameterError` (use :meth:`ControllerParams._require`).
2. ``NAME`` (how scenario files and the command line call it), ``LABEL`` (tables, messages),
   ``STATE_NAMES`` / ``INFO_NAMES``: names of the state vector and of the internal signals it reports.
3. ``initial_state()``: the state at ``t0`` as a float64 array of ``len(STATE_NAMES)``.
4. A module-level kernel
   ``kernel(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info) -> u``
   in which ``p`` has the dataclass's fields as attributes (``p.k3``; an option reads as its number in
   ``OPTIONS``) and ``u_prev`` is the control the actuator's limiter let through at the previous sample (clip
   and rate limit; 0 at the first sample; equal to the previous returned ``u`` when nothing limited it), so a
   controller can guard its integrators against windup. It reads ``state`` at ``t_k`` and overwrites it with the
   state at ``t_k + dt`` (explicit Euler, reconstruction §2.1.10), writes ``info`` (signals at ``t_k``) and
   returns the control ``u(t_k)``, held by the simulator over ``[t_k, t_k + dt)``. All of ``state`` is read
   before any of it is written. The sample period ``dt`` is an argument: no controller keeps a copy of it. The
   class names it as ``kernel = staticmethod(my_kernel)``; define both in one module (numba's disk cache follows
   the kernel's source file).
5. ``pack()``: the parameters as the float64 array ``cp`` the loop passes around, one entry per field in
   declaration order (options encoded as numbers).

From 4 and 5 the class derives ``step(cp, state, ...)``, the kernel behind a wrapper generated from the
field names that builds the attribute view from ``cp`` (signature :data:`hosmc._jit.CTRL_STEP_SIG`);
:func:`kernel_of` and :func:`njit_step_of` compile it. The view is a tuple of floats the compiler keeps
in registers, so reading ``p.k3`` costs what reading ``cp[4]`` did, and no field can be read at a wrong
position. (A class may instead define ``step`` itself, reading ``cp`` by position.)
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import math
from collections import namedtuple
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from .. import _jit
from .._jit import njit
from ..validation import ParameterError, check_number

__all__ = [
    "ControllerParams", "SWITCHING", "DISCRETIZATION", "ONOFF", "sgn", "switch_fn", "kernel_of", "njit_step_of",
    "fields_view", "packed_step", "kernel_function",
]  # fmt: skip

#: Switching functions: the paper's signum, or a boundary layer ``sat(s / phi)``.
SWITCHING = {"sign": 0.0, "sat": 1.0}
#: Discretisation of a sign law: the paper's explicit ``sgn(sigma_k)`` or the implicit (Acary-Brogliato)
#: selection of ``Sgn(sigma_{k+1})`` consistent with a one-step prediction (:mod:`hosmc.controllers.implicit`).
DISCRETIZATION = {"explicit": 0.0, "implicit": 1.0}
#: Boolean options as kernel numbers.
ONOFF = {True: 1.0, False: 0.0}


@njit
def sgn(v: float) -> float:
    """Signum with ``sgn(0) = 0``."""
    if v > 0.0:
        return 1.0
    if v < 0.0:
        return -1.0
    return 0.0


@njit
def switch_fn(v: float, mode: float, phi: float) -> float:
    """``sgn(v)`` (mode 0) or ``sat(v / phi)`` (mode 1, boundary layer of half-width ``phi``)."""
    if mode == 0.0:
        return sgn(v)
    y = v / phi
    if y > 1.0:
        return 1.0
    if y < -1.0:
        return -1.0
    return y


class _Step:
    """``cls.step``: the packed-array step derived from ``cls.kernel`` (generated once per class)."""

    def __get__(self, obj: object, owner: type[ControllerParams]) -> Callable[..., float]:
        if not callable(getattr(owner, "kernel", None)):
            raise AttributeError(f"controller {owner.__name__} defines neither 'kernel' nor 'step'")
        return packed_step(owner)


@dataclasses.dataclass(frozen=True)
class ControllerParams:
    """Base of every controller's parameter set; see the module docstring for the contract."""

    NAME: ClassVar[str] = ""
    LABEL: ClassVar[str] = ""
    #: ``None`` for a controller implemented from a complete source; otherwise why it is a reconstruction.
    RECONSTRUCTION: ClassVar[str | None] = None
    STATE_NAMES: ClassVar[tuple[str, ...]] = ()
    INFO_NAMES: ClassVar[tuple[str, ...]] = ()
    #: option fields and their allowed values
    OPTIONS: ClassVar[dict[str, dict[Any, float]]] = {}
    #: Default search space of ``hosmc tune``, ``{name: (low, high, log)}`` (empty: the study must name it).
    TUNE_SPACE: ClassVar[dict[str, tuple[float, float, bool]]] = {}
    #: the step kernel written against the attribute view of the parameters (contract point 4)
    kernel: ClassVar[Callable[..., float]]
    #: the same kernel taking the packed array ``cp`` (contract point 5), derived from ``kernel``
    step: ClassVar[Callable[..., float]] = _Step()  # type: ignore[assignment]

    def __post_init__(self) -> None:
        owner = self.LABEL or type(self).__name__
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.generic):  # a NumPy scalar is the number it holds (kept as a Python one)
                v = v.item()
                object.__setattr__(self, f.name, v)
            if f.name in self.OPTIONS:
                allowed = list(self.OPTIONS[f.name])
                if not any(type(v) is type(a) and v == a for a in allowed):
                    raise ParameterError(owner, f.name, f"be one of {', '.join(map(repr, allowed))}", v)
                continue
            if math.isnan(check_number(owner, f.name, v, allow_nan=True)):
                raise ParameterError(owner, f.name, "be finite", v)  # as for inf: a gain has no "missing" value
        self._validate()

    def _validate(self) -> None:  # pragma: no cover - overridden
        pass

    def _require(self, name: str, ok: bool, what: str) -> None:
        """Raise :class:`ParameterError` for field ``name`` unless ``ok``; ``what`` follows "must be"."""
        if not ok:
            raise ParameterError(self.LABEL or type(self).__name__, name, f"be {what}", getattr(self, name))

    def pack(self) -> np.ndarray:
        """Kernel parameter array: every field in declaration order, options encoded as numbers."""
        vals = []
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            vals.append(self.OPTIONS[f.name][v] if f.name in self.OPTIONS else float(v))
        return np.array(vals, dtype=np.float64)

    def initial_state(self) -> np.ndarray:  # pragma: no cover - overridden
        """State at ``t0`` (float64 array of ``len(STATE_NAMES)``)."""
        return np.zeros(len(self.STATE_NAMES))

    def describe(self) -> dict[str, Any]:
        """Plain-data description for metadata files."""
        return {
            "name": self.NAME,
            "label": self.LABEL,
            "reconstruction": self.RECONSTRUCTION,
            "params": dataclasses.asdict(self),
        }


@functools.cache
def fields_view(cls: type[ControllerParams]) -> type:
    """The attribute view of ``cls``'s parameters inside a kernel: a namedtuple of its field names."""
    names = [f.name for f in dataclasses.fields(cls)]
    view = namedtuple(f"{cls.__name__}Fields", names)  # noqa: PYI024 - built from field names at run time
    view.__module__ = cls.__module__
    view.__qualname__ = f"{cls.__qualname__}Fields"
    return view


_STEP_SRC = """
def step(cp, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    return kernel(View({args}), state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info)
"""


def kernel_function(cls: type[ControllerParams]) -> Callable[..., float] | None:
    """The Python function named by ``cls.kernel`` (a staticmethod unwrapped), or None if there is none."""
    kernel = cls.__dict__.get("kernel")
    if kernel is None:
        kernel = getattr(cls, "kernel", None)
    if isinstance(kernel, staticmethod):
        kernel = kernel.__func__
    return kernel if callable(kernel) else None


@functools.cache
def packed_step(cls: type[ControllerParams]) -> Callable[..., float]:
    """``cls.step``: ``cls.kernel`` behind a wrapper that builds the attribute view from ``cp``.

    The wrapper is generated from the dataclass's field names only (``View(cp[0], ..., cp[n-1])``). It
    is attributed to the kernel's source file, so numba caches its compiled form there and invalidates it
    when that file changes, exactly as for a function written in it.
    """
    kernel = kernel_function(cls)
    if kernel is None:
        raise AttributeError(f"controller {cls.__name__} defines neither 'kernel' nor 'step'")
    n = len(dataclasses.fields(cls))
    # inlined at the level of numba IR, so the compiled step is the kernel itself, with no call between
    ns: dict[str, Any] = {"kernel": _jit.njit(kernel, cache=False, inline="always"), "View": fields_view(cls)}
    try:
        filename = inspect.getfile(kernel)
    except TypeError:
        filename = "<generated>"
    src = _STEP_SRC.format(args=", ".join(f"cp[{i}]" for i in range(n)))
    exec(compile(src, filename, "exec"), ns)  # noqa: S102 - generated from field names only, never user text
    step = ns["step"]
    step.__qualname__ = f"{cls.__qualname__}.step"
    step.__module__ = cls.__module__
    step.__doc__ = f"{cls.__name__}'s kernel on the packed parameters ``cp`` (see ``{cls.__name__}.kernel``)."
    return step


@functools.cache
def kernel_of(cls: type[ControllerParams]) -> Any:
    """The step kernel as a numba first-class function (compiled once, cached on disk)."""
    return _jit.cfunc(_jit.CTRL_STEP_SIG, cls.step, cache=True)


@functools.cache
def njit_step_of(cls: type[ControllerParams]) -> Any:
    """The step kernel as an ordinary jitted function, cheap to call from Python (real-time use)."""
    return _jit.njit(cls.step)
