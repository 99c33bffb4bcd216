"""Laws for plants with fewer inputs than degrees of freedom: one law on the whole state.

A plant ``q'' = F(t, q, q') + G(t, q, q') u`` with ``q`` in R^n and ``u`` in R^m, ``m < n`` (a cart-pole, an
overhead crane, a double pendulum on a cart), cannot be decoupled channel by channel as
:mod:`hosmc.vector_loop` does for ``m = n``: the unactuated axes move only through the coupling. Its laws
(hierarchical sliding modes, a sliding surface designed on the linearisation, swing-up) read every axis at
once and give the ``m`` inputs directly. The loop's control stage for them is
:func:`hosmc.underactuated_loop.control_underactuated`.

Contract of an underactuated law (it differs from the scalar contract of :mod:`hosmc.controllers.base` in the
step only):

1. A frozen dataclass subclassing :class:`UnderactuatedLaw` (``UNDERACTUATED = True``). The loop holds one
   instance for the whole plant: one parameter vector, one state vector (``STATE_NAMES``), one info vector
   (``INFO_NAMES``).
2. ``ua_kernel(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info) -> 0.0``, signature
   :data:`UA_STEP_SIG`: ``cp`` the packed parameters (:meth:`ControllerParams.pack`, options as their float
   codes) with the loop's error counter after them; ``state`` read at ``t_k`` and overwritten with the state
   at ``t_k + dt``; ``q, q_dot`` the state as the controller sees it (n); ``R[i] = (q_d,i, q_d,i',
   q_d,i'')``; ``F_n`` (n) and ``G_n`` (n x m) the nominal model at the controller's view of the state;
   ``u_prev`` the previous sample's limited input (m, zeros before the first); it writes the input ``u``
   (m) and ``info``. Errors are ``e_i = q_i - q_d,i``. Fields are read by their positions in the dataclass
   (module constants from :func:`field_index`).
3. :meth:`UnderactuatedLaw.check_plant` refuses a plant whose ``n`` and ``m`` the law does not fit.

Registered laws (:func:`register_underactuated`) are in the controller registry of
:mod:`hosmc.controllers` under their ``NAME``, so scenario files, studies and ``hosmc list`` know them; the
registration runs one plain-Python step with bounds-checked arrays (:func:`trial_ua_step`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .. import _jit
from ..plugins import PluginError
from ..validation import InputError
from .base import (
    _FLOAT_ERROR,
    ControllerParams,
    _Bounded,
    _plain,
    _where,
    behind_counter,
    check_initial_state,
    field_index,
    run_trial,
)  # fmt: skip

__all__ = [
    "UnderactuatedLaw", "ZeroInput", "UA_STEP_SIG", "TRIAL_UA_SAMPLE", "field_index", "counted_ua_step",
    "ua_kernel_of", "ua_njit_step_of", "trial_ua_step", "is_underactuated", "register_underactuated",
    "UNDERACTUATED_LAWS",
]  # fmt: skip

#: The underactuated laws shipped with hosmc, in the order :func:`register_underactuated` saw them;
#: :mod:`hosmc.controllers` registers each under its ``NAME`` (it imports their modules, which cannot import
#: the registry without a cycle).
UNDERACTUATED_LAWS: list[type] = []

#: Signature of an underactuated law's step:
#: ``(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info) -> 0.0``.
UA_STEP_SIG = _jit.types.float64(
    _jit.types.float64[::1],  # parameters (+ the loop's error counter)
    _jit.types.float64[::1],  # state, updated in place
    _jit.types.float64,  # t [s]
    _jit.types.float64,  # dt = Ts [s]
    _jit.types.float64[::1],  # q as the controller sees it (n)
    _jit.types.float64[::1],  # q' (n)
    _jit.types.float64[:, ::1],  # reference rows (q_d, q_d', q_d''), n x 3
    _jit.types.float64[::1],  # F_n (n)
    _jit.types.float64[:, ::1],  # G_n (n x m)
    _jit.types.float64[::1],  # the previous limited input (m)
    _jit.types.float64[::1],  # u, written (m)
    _jit.types.float64[::1],  # info, written
)


class _NoScalarStep:
    """``cls.step`` of an underactuated law: there is none, and the scalar loop says why."""

    def __get__(self, obj: object, owner: type) -> Any:
        raise AttributeError(
            f"{owner.LABEL} ('{owner.NAME}') is a law for a plant with several axes and fewer inputs: it reads "
            "the whole state and has no scalar step"
        )


def is_underactuated(cls: Any) -> bool:
    """Whether ``cls`` (a class or an instance) is an underactuated law (:class:`UnderactuatedLaw`)."""
    return bool(getattr(cls, "UNDERACTUATED", False))


class UnderactuatedLaw(ControllerParams):
    """Base of the laws for plants with ``m <= n`` inputs (contract in the module docstring)."""

    #: the marker the loop's dispatch reads: one law on the whole state
    UNDERACTUATED: ClassVar[bool] = True
    #: the step over arrays (contract point 2)
    ua_kernel: ClassVar[Callable[..., float]]
    #: no scalar step: the scalar loop refuses the law with a message saying so
    step: ClassVar[Callable[..., float]] = _NoScalarStep()  # type: ignore[assignment]

    def check_plant(self, plant: Any) -> None:
        """Raise :class:`~hosmc.validation.InputError` unless the law fits ``plant`` (contract point 3); the
        base accepts any plant with ``1 <= m <= n``."""
        n, m = int(plant.n), int(plant.m)
        if not 1 <= m <= n:
            raise InputError(f"{self.LABEL} needs a plant with 1 <= m <= n inputs; plant '{plant.name}' has "
                             f"n = {n}, m = {m}")  # fmt: skip

    def require_axes(self, plant: Any, n: int, m: int) -> None:
        """Raise :class:`~hosmc.validation.InputError` unless ``plant`` has ``n`` axes and ``m`` inputs (the
        check of a law written for one structure, such as ``q = (x, theta)`` and one force)."""
        if (int(plant.n), int(plant.m)) != (n, m):
            raise InputError(
                f"{self.LABEL} is written for a plant with {n} axes and {m} input{'s' if m > 1 else ''}; plant "
                f"'{plant.name}' has {plant.n} axes and {plant.m} input{'s' if plant.m > 1 else ''}"
            )


def register_underactuated(cls: type) -> type:
    """Class decorator of a shipped underactuated law: listed in :data:`UNDERACTUATED_LAWS`, which
    :mod:`hosmc.controllers` registers by name (a user's law is registered with
    :func:`hosmc.controllers.register_controller`, as any law)."""
    if cls not in UNDERACTUATED_LAWS:
        UNDERACTUATED_LAWS.append(cls)
    return cls


# -- the step behind the loop's error counter ---------------------------------------------------------------
def ua_kernel_function(cls: type) -> Callable[..., float]:
    """The Python function named by ``cls.ua_kernel`` (a staticmethod unwrapped)."""
    kernel = cls.__dict__.get("ua_kernel", None) or getattr(cls, "ua_kernel", None)
    if isinstance(kernel, staticmethod):
        kernel = kernel.__func__
    if not callable(kernel):
        raise PluginError(f"underactuated law {cls.__name__} has no ua_kernel; set ua_kernel = staticmethod(step)")
    return kernel


@functools.cache
def counted_ua_step(cls: type[UnderactuatedLaw]) -> Callable[..., float]:
    """``cls.ua_kernel`` behind the loop's error counter (:func:`hosmc.controllers.base.behind_counter`; plain
    Python, compiled or first-class alike)."""
    # the counter follows pack(): a composite law (hosmc.controllers.supervisor) packs more than its fields
    n = getattr(cls, "PACKED_SIZE", None) or len(dataclasses.fields(cls))
    args = "cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info"
    return behind_counter(cls, ua_kernel_function(cls), "counted_ua_step", args, n)


@functools.cache
def ua_kernel_of(cls: type[UnderactuatedLaw]) -> Any:
    """The counted step as a numba first-class function of :data:`UA_STEP_SIG` (cached on disk), after its
    :func:`trial_ua_step`."""
    trial_ua_step(cls)
    return _jit.cfunc(UA_STEP_SIG, counted_ua_step(cls), cache=True)


@functools.cache
def ua_njit_step_of(cls: type[UnderactuatedLaw]) -> Any:
    """The counted step as an ordinary jitted function (the specialised loop inlines it; real-time use)."""
    trial_ua_step(cls)
    return _jit.njit(counted_ua_step(cls), cache=False)


# -- the trial step of registration ---------------------------------------------------------------------
#: The sample of the trial step, a plant with two axes and one input:
#: ``(t, dt, q, q_dot, R, F_n, G_n, u_prev)``.
TRIAL_UA_SAMPLE = (0.0, 1e-3, (0.1, -0.05), (0.0, 0.02), ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), (0.0, 0.1),
                   ((1.0,), (-0.5,)), (0.0,))  # fmt: skip


def trial_ua_step(cls: type[UnderactuatedLaw], law: UnderactuatedLaw | None = None, n: int = 2, m: int = 1) -> None:
    """Run one step of ``cls`` (parameters ``law``, by default its defaults) in plain Python at
    :data:`TRIAL_UA_SAMPLE` (or, for another ``n, m``, at a sample of that size) with bounds-checked arrays;
    refuse what breaks the contract with a :class:`~hosmc.plugins.PluginError` naming the law.

    Refused, as for the scalar laws (:func:`hosmc.controllers.base.trial_step`): an initial state that is not
    ``len(STATE_NAMES)`` float64 entries, an index of ``cp``, ``state``, ``info`` or ``u`` outside their
    declared lengths, a step that raises (other than a float error), a return value that is not a number.
    """
    if law is None:
        if not all(f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
                   for f in dataclasses.fields(cls)):  # fmt: skip
            return
        law = cls()
    where = _where(cls)
    state0 = law.initial_state()
    check_initial_state(cls, state0)
    t, dt, q, qd, R, Fn, Gn, up = TRIAL_UA_SAMPLE
    if (n, m) != (2, 1):
        q, qd = tuple(0.1 * (-1) ** i for i in range(n)), (0.0,) * n
        R, Fn = ((0.0, 0.0, 0.0),) * n, (0.1,) * n
        Gn, up = tuple(tuple(1.0 if i == j else 0.5 for j in range(m)) for i in range(n)), (0.0,) * m
    arrays = {
        "cp": _Bounded.of(law.pack(), "p"), "state": _Bounded.of(state0, "state"),
        "info": _Bounded.of(np.zeros(len(cls.INFO_NAMES)), "info"), "u": _Bounded.of(np.zeros(m), "u"),
    }  # fmt: skip
    args = (np.array(q, dtype=np.float64), np.array(qd, dtype=np.float64), np.array(R, dtype=np.float64),
            np.array(Fn, dtype=np.float64), np.array(Gn, dtype=np.float64), np.array(up, dtype=np.float64))  # fmt: skip
    step = _plain(ua_kernel_function(cls), {})
    declared = {"u": ("inputs of the plant", tuple(f"u{j + 1}" for j in range(m)))}
    r = run_trial(cls, lambda: step(arrays["cp"], arrays["state"], t, dt, *args, arrays["u"], arrays["info"]),
                  declared, " at the trial step")  # fmt: skip
    if r is _FLOAT_ERROR:
        return
    if not isinstance(r, numbers.Real) or isinstance(r, np.ndarray):
        raise PluginError(f"{where}: its kernel must return 0.0 (it writes u), got {type(r).__name__}")


# -- the open loop ------------------------------------------------------------------------------------------
def zero_input_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN201
    """``u = u_0`` on every input (the free response of the plant when ``u_0 = 0``)."""
    for j in range(u.shape[0]):
        u[j] = cp[0]
    return 0.0


@dataclass(frozen=True)
class ZeroInput(UnderactuatedLaw):
    """A constant input on every input channel, ``u = u0`` (default 0: the plant's free response), for open-loop
    runs of a plant with several axes (energy checks, a comparison with an ODE solver).

    Attributes
    ----------
    u0 : float
        The input of every channel [input units]. Default 0.
    """

    NAME: ClassVar[str] = "constant_input"
    LABEL: ClassVar[str] = "Constant input"
    DESCRIPTION: ClassVar[str] = "a constant input on every channel (open loop; 0 gives the free response)"
    ua_kernel = staticmethod(zero_input_step)

    u0: float = 0.0

    def _validate(self) -> None:
        self._require("u0", math.isfinite(self.u0), "be finite")
