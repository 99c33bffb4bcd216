"""A supervisor that runs one underactuated law until a state condition holds, then another, with hysteresis.

:class:`Supervisor` holds two :class:`~hosmc.controllers.underactuated.UnderactuatedLaw` objects, ``first``
(mode 0, e.g. an energy swing-up) and ``second`` (mode 1, e.g. a stabilising law that catches the pole), and
one switching rule on the angle coordinates ``q_i``, ``i`` from ``angle_first`` to ``angle_last``, measured
from their references and wrapped to ``(-pi, pi]``: ``e_i = wrap(q_i - q_d,i)``. At every sample ``t_k``,
from the mode ``m_{k-1}`` of the previous sample (``m_{-1} = 0``):

* ``m_{k-1} = 0`` (first): switch to 1 when ``max_i |e_i| < theta_on`` (and, with ``rate_check``,
  ``max_i |e_i'| < rate_on``);
* ``m_{k-1} = 1`` (second): switch back to 0 when ``max_i |e_i| > theta_off`` (or, with ``rate_check``,
  ``max_i |e_i'| > rate_off``);
* otherwise ``m_k = m_{k-1}``.

``theta_off >= theta_on`` (and ``rate_off >= rate_on``) is the hysteresis band: a trajectory that crosses
``theta_on`` back and forth while staying below ``theta_off`` switches once. The mode decided at ``t_k``
is applied at ``t_k``: the law of mode ``m_k`` computes ``u(t_k)``.

Only the active law runs. The other law's state is held while it is inactive (nothing integrates an error it
does not act on), and a law that becomes active is restarted from its initial state
(``initial_state()`` of the law as given): a super-twisting integral or an adaptive gain of a catch law
starts afresh at every catch, as in a run of that law alone, never from what a previous, failed catch left.
The inactive law's info signals are NaN at that sample (it computed nothing). With ``wrap_laws`` (default)
the laws see each angle coordinate within ``pi`` of its reference, ``q_d,i + wrap(q_i - q_d,i)``, so a catch
law is not handed ``theta = 2 pi + 0.1`` after the pole went round once.

The packed parameters are ``[own fields, first.pack(), second.pack(), first.initial_state(),
second.initial_state()]`` (the initial states are what a restart copies), the state is ``[mode, first's
state, second's state]``, the info ``[mode, first's info, second's info]`` (named ``mode``, ``first_<name>``,
``second_<name>``). The step
is generated per pair of law classes (:func:`supervisor_class`): it calls the two laws' kernels on slices of
``cp``, ``state`` and ``info``, compiled (the kernels inlined) or in plain Python alike.

Without ``rate_check`` the catch condition is on the angles only. For a pendulum, the angle and rate bands
bound the energy error too: ``|E - E0| <= J rate_on^2 / 2 + m g l (1 - cos(theta_on))`` at the catch (a band
on the energy itself needs the plant's physics, which a generic supervisor does not have).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, NamedTuple

import numpy as np

from .. import _jit
from ..validation import InputError, ParameterError
from .base import ONOFF, ControllerParams
from .underactuated import UnderactuatedLaw, register_underactuated, ua_kernel_function

__all__ = ["Supervisor", "supervisor_class", "packed_names", "laws_view_into", "wrap_angle", "switch_mode", "Switch",
           "switch_times", "mode_switches"]

#: the two modes, as the ``mode`` state and info signal hold them
FIRST = 0.0
SECOND = 1.0


@_jit.njit(inline="always")
def wrap_angle(a: float) -> float:
    """``a`` wrapped to ``(-pi, pi]`` [rad]; an angle already inside is returned unchanged (bit for bit)."""
    if -math.pi < a <= math.pi:
        return a
    w = a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))
    # the rounding of the line above may leave w a hair outside (-pi, pi]
    if w <= -math.pi:
        w += 2.0 * math.pi
    elif w > math.pi:
        w -= 2.0 * math.pi
    return w


@_jit.njit(inline="always")
def switch_mode(prev, q, q_dot, R, theta_on, theta_off, first, last, rate_check, rate_on, rate_off):  # noqa: ANN001, ANN201
    """The mode at ``t_k`` from the mode ``prev`` of ``t_{k-1}`` (rule in the module docstring).

    ``first``, ``last``: the angle coordinates (``last < 0``: the last coordinate of ``q``). A NaN angle or
    rate keeps the mode (no comparison with NaN holds)."""
    n = q.shape[0]
    lo = int(first)
    hi = int(last) if last >= 0.0 else n - 1
    worst = 0.0
    worst_rate = 0.0
    nan = False
    for i in range(lo, hi + 1):
        e = abs(wrap_angle(q[i] - R[i, 0]))
        r = abs(q_dot[i] - R[i, 1])
        if e != e or r != r:
            nan = True
        if e > worst:
            worst = e
        if r > worst_rate:
            worst_rate = r
    if nan:
        return prev
    if prev == FIRST:
        if worst < theta_on and (rate_check == 0.0 or worst_rate < rate_on):
            return SECOND
        return FIRST
    if worst > theta_off or (rate_check != 0.0 and worst_rate > rate_off):
        return FIRST
    return SECOND


@_jit.njit(inline="always")
def angles_inside(q, R, first, last):  # noqa: ANN001, ANN201
    """Whether every angle coordinate ``i`` of ``q`` is within ``pi`` of its reference (``wrap(e) = e``)."""
    n = q.shape[0]
    lo = int(first)
    hi = int(last) if last >= 0.0 else n - 1
    inside = True
    for i in range(lo, hi + 1):
        e = q[i] - R[i, 0]
        if not -math.pi < e <= math.pi:
            inside = False
    return inside


@_jit.njit(inline="always")
def wrap_into(q, R, first, last, out):  # noqa: ANN001, ANN201
    """Write the ``q`` the laws see into ``out``: ``q`` itself when every angle is within ``pi`` of its
    reference, else ``q`` with each angle coordinate ``i`` replaced by ``q_d,i + wrap(q_i - q_d,i)``.

    The one statement of the rule: :func:`wrapped_view` and the exported C both write through it."""
    n = q.shape[0]
    for i in range(n):
        out[i] = q[i]
    if not angles_inside(q, R, first, last):
        lo = int(first)
        hi = int(last) if last >= 0.0 else n - 1
        for i in range(lo, hi + 1):
            out[i] = R[i, 0] + wrap_angle(q[i] - R[i, 0])


@_jit.njit(inline="always")
def wrapped_view(q, R, first, last):  # noqa: ANN001, ANN201
    """``q`` with each angle coordinate ``i`` replaced by ``q_d,i + wrap(q_i - q_d,i)`` (within ``pi`` of its
    reference): ``q`` itself when every angle is already there (no copy), else a wrapped copy
    (:func:`wrap_into`)."""
    if angles_inside(q, R, first, last):
        return q
    out = q.copy()
    wrap_into(q, R, first, last, out)
    return out


@register_underactuated
@dataclass(frozen=True)
class Supervisor(UnderactuatedLaw):
    """Run ``first`` until the angles are near their references, then ``second``; back with hysteresis.

    ``Supervisor(first, second, ...)`` is an instance of the class of its pair of law classes
    (:func:`supervisor_class`), which carries the step, ``STATE_NAMES`` and ``INFO_NAMES`` of that pair.

    Attributes
    ----------
    first : UnderactuatedLaw
        The law of mode 0 (e.g. :class:`~hosmc.controllers.swing_up.EnergySwingUp`); the run starts in it.
    second : UnderactuatedLaw
        The law of mode 1 (e.g. a hierarchical SMC or an LQR-surface law that catches the pole).
    theta_on : float
        Catch: switch to ``second`` when every wrapped angle error is below it [rad]. Default 0.3 (GUESS:
        about 17 degrees, the usual order of a linear catch region of a cart-pole).
    theta_off : float
        Release: switch back to ``first`` when an angle error exceeds it [rad], ``>= theta_on``. Default 0.6
        (GUESS: twice ``theta_on``).
    angle_first : float
        Index of the first angle coordinate of ``q`` (an integer). Default 1 (``q = (x, theta, ...)``).
    angle_last : float
        Index of the last angle coordinate (an integer); -1: the last coordinate of ``q``. Default -1.
    rate_check : bool
        Also require the angle rates within a band (``rate_on`` to catch, ``rate_off`` to release).
        Default False.
    rate_on : float
        Catch only when every angle rate error is below it [rad/s] (with ``rate_check``). Default 3 (GUESS).
    rate_off : float
        Release when an angle rate error exceeds it [rad/s] (with ``rate_check``), ``>= rate_on``. Default 6
        (GUESS).
    wrap_laws : bool
        The laws see each angle coordinate within ``pi`` of its reference, ``q_d,i + wrap(q_i - q_d,i)``
        (a pole caught after a full turn, at ``theta = 2 pi + 0.1``, is at 0.1 for the catch law). Default
        True. Off: the laws see ``q`` as the loop gives it.
    """

    NAME: ClassVar[str] = "supervisor"
    LABEL: ClassVar[str] = "Supervisor"
    DESCRIPTION: ClassVar[str] = "switches between two underactuated laws on the angles, with hysteresis"
    OPTIONS: ClassVar[dict[str, dict[Any, float]]] = {"rate_check": ONOFF, "wrap_laws": ONOFF}
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("mode",)
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("mode",)
    #: the pair of law classes of a pair class (None on :class:`Supervisor` itself)
    PAIR: ClassVar[tuple[type, type] | None] = None
    #: the length of ``pack()`` of a pair class (None on :class:`Supervisor` itself)
    PACKED_SIZE: ClassVar[int | None] = None
    #: the name of every number of ``pack()`` of a pair class (None on :class:`Supervisor` itself)
    PACKED_NAMES: ClassVar[tuple[str, ...] | None] = None
    #: the core of a pair class's step, on the ``q`` the laws see as a 13th argument (None on
    #: :class:`Supervisor` itself; the C export translates it)
    CORE: ClassVar[Callable[..., float] | None] = None

    first: UnderactuatedLaw
    second: UnderactuatedLaw
    theta_on: float = 0.3
    theta_off: float = 0.6
    angle_first: float = 1.0
    angle_last: float = -1.0
    rate_check: bool = False
    rate_on: float = 3.0
    rate_off: float = 6.0
    wrap_laws: bool = True

    def __new__(cls, *args: Any, **kwargs: Any) -> Supervisor:
        given = dict(zip(("first", "second"), args, strict=False)) | kwargs
        for name in ("first", "second"):
            if not isinstance(given.get(name), UnderactuatedLaw):
                raise ParameterError(cls.LABEL, name, "be an underactuated law", type(given.get(name)).__name__)
        obj = object.__new__(supervisor_class(type(given["first"]), type(given["second"])))
        if not isinstance(obj, cls):  # dataclasses.replace with laws of other classes: Python skips __init__ then
            obj.__init__(*args, **kwargs)
        return obj

    def __repr__(self) -> str:
        fields = ", ".join(f"{f.name}={getattr(self, f.name)!r}" for f in dataclasses.fields(self))
        return f"Supervisor({fields})"

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled as ``Supervisor(**fields)``: the pair class is rebuilt, not looked up by name."""
        return (_rebuild, ({f.name: getattr(self, f.name) for f in dataclasses.fields(self)},))

    def __post_init__(self) -> None:
        # the base's rules for every number and option, on the own fields alone
        rule = _rule_params()(**{n: getattr(self, n) for n in _OWN})
        for n in _OWN:
            object.__setattr__(self, n, getattr(rule, n))
        self._validate()

    def _validate(self) -> None:
        self._require("theta_on", self.theta_on > 0.0, "> 0")
        self._require("theta_off", self.theta_off >= self.theta_on, f">= theta_on ({self.theta_on:g})")
        for n in ("angle_first", "angle_last"):
            self._require(n, float(getattr(self, n)).is_integer(), "an integer index")
        self._require("angle_first", self.angle_first >= 0.0, ">= 0")
        self._require("angle_last", self.angle_last >= -1.0, ">= -1 (-1: the last coordinate)")
        if self.angle_last >= 0.0:
            self._require("angle_last", self.angle_last >= self.angle_first, f">= angle_first ({self.angle_first:g})")
        self._require("rate_on", self.rate_on > 0.0, "> 0")
        self._require("rate_off", self.rate_off >= self.rate_on, f">= rate_on ({self.rate_on:g})")

    def own_pack(self) -> np.ndarray:
        """The supervisor's own fields packed (options as numbers), in declaration order."""
        return _rule_params()(**{n: getattr(self, n) for n in _OWN}).pack()

    def pack(self) -> np.ndarray:
        """``[own fields, first.pack(), second.pack(), first.initial_state(), second.initial_state()]``."""
        return np.concatenate([self.own_pack(), self.first.pack(), self.second.pack(),
                               self.first.initial_state(), self.second.initial_state()]).astype(np.float64)  # fmt: skip

    def initial_state(self) -> np.ndarray:
        """``[mode = 0, first's initial state, second's initial state]``."""
        return np.concatenate([[FIRST], self.first.initial_state(), self.second.initial_state()]).astype(np.float64)

    def check_plant(self, plant: Any) -> None:
        """Both laws must fit the plant, and the angle indices must lie in ``q``."""
        self.first.check_plant(plant)
        self.second.check_plant(plant)
        last = plant.n - 1 if self.angle_last < 0.0 else int(self.angle_last)
        if not 0 <= int(self.angle_first) <= last < plant.n:
            raise InputError(f"{self.LABEL}: angle coordinates {int(self.angle_first)}..{last} are not coordinates "
                             f"of plant '{plant.name}' (n = {plant.n})")  # fmt: skip

    def describe(self) -> dict[str, Any]:
        """Plain data: the own parameters and each law's own description."""
        own = {n: getattr(self, n) for n in _OWN}
        return {"name": self.NAME, "label": self.LABEL, "reconstruction": None,
                "params": {**own, "first": self.first.describe(), "second": self.second.describe()}}  # fmt: skip


#: the supervisor's own fields (everything but the two laws), in declaration order
_OWN = tuple(f.name for f in dataclasses.fields(Supervisor) if f.name not in ("first", "second"))


def _rebuild(fields: dict[str, Any]) -> Supervisor:
    return Supervisor(**fields)


@functools.cache
def _rule_params() -> type[ControllerParams]:
    """The supervisor's own fields as a plain parameter class: validated and packed by the base's rules."""
    specs = [(f.name, f.type, dataclasses.field(default=f.default)) for f in dataclasses.fields(Supervisor)
             if f.name in _OWN]  # fmt: skip
    ns = {"LABEL": Supervisor.LABEL, "OPTIONS": Supervisor.OPTIONS, "__module__": __name__}
    return dataclasses.make_dataclass("SupervisorRule", specs, bases=(ControllerParams,), frozen=True, namespace=ns)


_ON = _OWN.index("theta_on")
_OFF = _OWN.index("theta_off")
_A0 = _OWN.index("angle_first")
_A1 = _OWN.index("angle_last")
_RC = _OWN.index("rate_check")
_WL = _OWN.index("wrap_laws")
_RON = _OWN.index("rate_on")
_ROFF = _OWN.index("rate_off")

# The step of one pair of law classes, generated from the sizes of their parameters, states and infos only
# (never user text). The two kernels are called on slices of the arrays: views, no copy. The step is the core
# on the q the laws see; the core takes that q as an argument so that the exported C (which has no arrays
# that come and go) writes it into an array of its own (laws_view_into) and translates the core as it is.
_STEP_SRC = """
def supervisor_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):
    qw = wrapped_view(q, R, cp[{a0}], cp[{a1}]) if cp[{wl}] != 0.0 else q
    return supervisor_core(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info, qw)
"""
_CORE_SRC = """
def supervisor_core(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info, qw):
    prev = state[0]
    mode = switch_mode(prev, q, q_dot, R, cp[{on}], cp[{off}], cp[{a0}], cp[{a1}], cp[{rc}], cp[{ron}], cp[{roff}])
    if mode != prev:
        if mode == 0.0:
            for j in range({s1}):
                state[1 + j] = cp[{z1} + j]
        else:
            for j in range({s2}):
                state[{b2} + j] = cp[{z2} + j]
    if mode == 0.0:
        first(cp[{o1}:{o2}], state[1:{b2}], t, dt, qw, q_dot, R, F_n, G_n, u_prev, u, info[1:{c2}])
        for j in range({n2}):
            info[{c2} + j] = math.nan
    else:
        second(cp[{o2}:{z1}], state[{b2}:{b3}], t, dt, qw, q_dot, R, F_n, G_n, u_prev, u, info[{c2}:{c3}])
        for j in range({n1}):
            info[1 + j] = math.nan
    state[0] = mode
    info[0] = mode
    return 0.0
"""


@_jit.njit(inline="always")
def laws_view_into(cp, q, R, out):  # noqa: ANN001, ANN201
    """The ``q`` the two laws of a supervisor with packed parameters ``cp`` see, written into ``out``: wrapped
    (:func:`wrap_into`) with ``wrap_laws``, else ``q`` itself. What the exported C passes as ``qw`` to the
    core of the step (the compiled step passes :func:`wrapped_view`'s, the same numbers without a copy)."""
    if cp[_WL] != 0.0:
        wrap_into(q, R, cp[_A0], cp[_A1], out)
    else:
        for i in range(q.shape[0]):
            out[i] = q[i]


def _ua_kernel(cls: type) -> Callable[..., float]:
    """The Python function of ``cls``'s step (a jitted one's own function: the pair's step compiles it)."""
    kernel = ua_kernel_function(cls)
    return getattr(kernel, "py_func", kernel)


def _code_digest(*kernels: Any) -> str:
    """A digest of the kernels' names and source files, in the pair class's name.

    The compiled step is cached on disk by its name (numba keys the cache by the name and checks the stamp
    of one file, ``supervisor.py``): with the digest, an edit of either law's file gives a new name, so a
    step compiled from the laws' old code is never loaded for the new."""
    h = hashlib.sha256()
    for k in kernels:
        k = getattr(k, "py_func", k)
        h.update(f"{k.__module__}.{k.__qualname__}".encode())
        try:
            h.update(Path(inspect.getfile(k)).read_bytes())
        except (OSError, TypeError):  # no file (an interactive session): the bytecode stands for it
            h.update(k.__code__.co_code)
            h.update(repr(k.__code__.co_consts).encode())
    return h.hexdigest()[:16]


def _names(first: tuple[str, ...], second: tuple[str, ...]) -> tuple[str, ...]:
    """``("mode", "first_<name>", ..., "second_<name>", ...)``."""
    return ("mode", *(f"first_{n}" for n in first), *(f"second_{n}" for n in second))


def packed_size(cls: type) -> int:
    """Length of ``pack()`` of a law class: its fields, or a supervisor pair's ``PACKED_SIZE``."""
    size = getattr(cls, "PACKED_SIZE", None)
    return len(dataclasses.fields(cls)) if size is None else int(size)


def packed_names(cls: type) -> tuple[str, ...]:
    """The name of every number of ``pack()`` of a law class: its fields, or a supervisor pair's
    ``PACKED_NAMES``."""
    names = getattr(cls, "PACKED_NAMES", None)
    return tuple(f.name for f in dataclasses.fields(cls)) if names is None else tuple(names)


def _packed_names(first: type, second: type) -> tuple[str, ...]:
    """``pack()``'s layout by name: the own fields, ``first_<name>`` and ``second_<name>`` of each law's
    packed numbers, then ``first_init_<state>`` and ``second_init_<state>`` of their initial states."""
    return (*_OWN, *(f"first_{n}" for n in packed_names(first)), *(f"second_{n}" for n in packed_names(second)),
            *(f"first_init_{n}" for n in first.STATE_NAMES), *(f"second_init_{n}" for n in second.STATE_NAMES))


@functools.cache
def supervisor_class(first: type[UnderactuatedLaw], second: type[UnderactuatedLaw]) -> type[Supervisor]:
    """The :class:`Supervisor` subclass of one pair of law classes: its generated step (``ua_kernel``),
    ``STATE_NAMES`` ``("mode", "first_<name>", ..., "second_<name>", ...)``, ``INFO_NAMES`` alike and
    ``PACKED_SIZE`` (the length of ``pack()``)."""
    for law in (first, second):
        if not (isinstance(law, type) and issubclass(law, UnderactuatedLaw)):
            raise TypeError(f"a supervisor switches between underactuated laws, got {law!r}")
    p1, p2 = packed_size(first), packed_size(second)
    s1, s2 = len(first.STATE_NAMES), len(second.STATE_NAMES)
    n1, n2 = len(first.INFO_NAMES), len(second.INFO_NAMES)
    o1 = len(_OWN)
    o2 = o1 + p1
    z1 = o2 + p2
    sizes = {"s1": s1, "s2": s2, "n1": n1, "n2": n2, "o1": o1, "o2": o2, "z1": z1, "z2": z1 + s1,
             "b2": 1 + s1, "b3": 1 + s1 + s2, "c2": 1 + n1, "c3": 1 + n1 + n2}  # fmt: skip
    idx = {"on": _ON, "off": _OFF, "a0": _A0, "a1": _A1, "rc": _RC, "ron": _RON, "roff": _ROFF, "wl": _WL}
    k1, k2 = _ua_kernel(first), _ua_kernel(second)
    if _jit.JIT_ENABLED:  # inlined at the level of numba IR: the pair's step is one function
        k1, k2 = _jit.njit(k1, cache=False, inline="always"), _jit.njit(k2, cache=False, inline="always")
    ns: dict[str, Any] = {"first": k1, "second": k2, "switch_mode": switch_mode, "wrapped_view": wrapped_view,
                          "math": math}  # fmt: skip
    name = f"Supervisor_{first.__name__}_{second.__name__}_{_code_digest(k1, k2)}"
    fns = {}
    for fname, template in (("supervisor_core", _CORE_SRC), ("supervisor_step", _STEP_SRC)):
        src = template.format(**idx, **sizes)
        exec(compile(src, inspect.getfile(Supervisor), "exec"), ns)  # noqa: S102 - generated from sizes only
        fn = ns[fname]
        fn.__hosmc_source__ = src  # its source for the C export (hosmc.export.translate)
        fn.__qualname__ = f"{name}.{fname}"
        fn.__module__ = __name__
        fns[fname] = fn
        if fname == "supervisor_core" and _jit.JIT_ENABLED:  # the step calls it inlined, as the laws' kernels
            ns[fname] = _jit.njit(fn, cache=False, inline="always")
    step = fns["supervisor_step"]
    attrs = {
        "PAIR": (first, second),
        "PACKED_SIZE": z1 + s1 + s2,  # len(PACKED_NAMES)
        "STATE_NAMES": _names(first.STATE_NAMES, second.STATE_NAMES),
        "INFO_NAMES": _names(first.INFO_NAMES, second.INFO_NAMES),
        "ua_kernel": staticmethod(step),
        "CORE": staticmethod(fns["supervisor_core"]),
        "PACKED_NAMES": _packed_names(first, second),
        "__module__": __name__,
        "__qualname__": name,
    }  # fmt: skip
    # a frozen dataclass without fields of its own: the fields, __init__ and checks are Supervisor's
    return dataclass(frozen=True, repr=False)(type(name, (Supervisor,), attrs))


# -- the switch times of a run ------------------------------------------------------------------------------
class Switch(NamedTuple):
    """One change of mode: at sample ``k`` (time ``t`` [s]) from mode ``before`` to ``after`` (0: first,
    1: second); ``after > before`` is a catch (first to second), ``after < before`` a release."""

    t: float
    k: int
    before: int
    after: int


def mode_switches(t: Any, mode: Any) -> tuple[Switch, ...]:
    """The samples where ``mode`` differs from the sample before: ``mode[k] != mode[k-1]`` at ``t[k]``.

    A run that starts in mode 1 (the condition held at ``t0``) has a switch at ``t[0]`` from 0, the mode
    before the first sample."""
    t = np.asarray(t, dtype=float)
    mode = np.asarray(mode, dtype=float).reshape(len(t), -1)[:, 0]
    before = np.concatenate([[FIRST], mode[:-1]])
    ks = np.flatnonzero(mode != before)
    return tuple(Switch(float(t[k]), int(k), int(before[k]), int(mode[k])) for k in ks)


def switch_times(result: Any) -> tuple[Switch, ...]:
    """The mode changes of a supervised run (a :class:`~hosmc.results.SimResult` with the signal
    ``ctrl.mode``), in time order, each with its direction (:class:`Switch`)."""
    try:
        mode = result["ctrl.mode"]
    except KeyError:
        raise InputError("switch_times: the run has no signal 'ctrl.mode' (was its controller a supervisor?)") from None
    return mode_switches(result.t, mode)
