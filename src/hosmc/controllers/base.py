"""What every controller shares: validated frozen parameters, an explicit state and one step kernel.

Contract for a controller module (numbered so an implementer can check each point):

1. A frozen dataclass subclassing :class:`ControllerParams` with the paper's names and defaults; its
   ``_validate`` raises ``ValueError`` naming the offending parameter.
2. ``STATE_NAMES`` / ``INFO_NAMES``: names of the state vector and of the internal signals it reports.
3. ``initial_state()``: the state at ``t0`` as a float64 array.
4. A module-level kernel ``step(cp, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, info) -> u``
   of signature :data:`hosmc._jit.CTRL_STEP_SIG`. It reads ``state`` at ``t_k`` and overwrites it with the
   state at ``t_k + dt`` (explicit Euler, SPEC 2.1.10), writes ``info`` (signals at ``t_k``) and returns
   the control ``u(t_k)``, held by the simulator over ``[t_k, t_k + dt)``. All of ``state`` is read before
   any of it is written. The sample period ``dt`` is an argument: no controller keeps a copy of it.
5. ``pack()``: the kernel's parameter array ``cp`` (options such as ``"sign"`` encoded as numbers).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from .. import _jit
from .._jit import njit

__all__ = ["ControllerParams", "SWITCHING", "ONOFF", "check_layout", "sgn", "switch_fn", "kernel_of", "njit_step_of"]

#: Switching functions: the paper's signum, or a boundary layer ``sat(s / phi)``.
SWITCHING = {"sign": 0.0, "sat": 1.0}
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
    OPTIONS: ClassVar[dict[str, dict[str, float]]] = {}
    step: ClassVar[Callable[..., float]]

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name in self.OPTIONS:
                allowed = self.OPTIONS[f.name]
                if v not in allowed:
                    raise ValueError(
                        f"{self.LABEL} parameter '{f.name}' must be one of {sorted(allowed)}, got {v!r}"
                    )
                continue
            if isinstance(v, bool) or not isinstance(v, numbers.Real):
                raise ValueError(f"{self.LABEL} parameter '{f.name}' must be a real number, got {v!r}")
            if not math.isfinite(v):
                raise ValueError(f"{self.LABEL} parameter '{f.name}' must be finite, got {v!r}")
        self._validate()

    def _validate(self) -> None:  # pragma: no cover - overridden
        pass

    def _require(self, name: str, ok: bool, what: str) -> None:
        if not ok:
            raise ValueError(f"{self.LABEL} parameter '{name}' must be {what}, got {getattr(self, name)!r}")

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


def check_layout(cls: type[ControllerParams], step: Callable[..., float]) -> None:
    """Check that the kernel reads each parameter at its field's position (``name = cp[i]`` lines).

    The kernels index the packed array by position for speed; this runs at import so that adding or
    reordering a field can never silently shift a parameter.
    """
    import inspect
    import re

    names = [f.name for f in dataclasses.fields(cls)]
    for name, idx in re.findall(r"^\s+(\w+) = cp\[(\d+)\]", inspect.getsource(step), re.M):
        if name not in names or names.index(name) != int(idx):
            raise AssertionError(f"{cls.__name__}: kernel reads '{name}' at cp[{idx}], field order disagrees")


@functools.cache
def kernel_of(cls: type[ControllerParams]) -> Any:
    """The step kernel as a numba first-class function (compiled once, cached on disk)."""
    return _jit.cfunc(_jit.CTRL_STEP_SIG, cls.step, cache=True)


@functools.cache
def njit_step_of(cls: type[ControllerParams]) -> Any:
    """The step kernel as an ordinary jitted function, cheap to call from Python (real-time use)."""
    return _jit.njit(cls.step)
