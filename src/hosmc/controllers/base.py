"""What every controller shares: validated frozen parameters, an explicit state and one step kernel.

Contract for a controller (numbered so an implementer can check each point; ``docs/extending.md`` has a
worked example):

1. A frozen dataclass subclassing :class:`ControllerParams` with the paper's names and defaults. Every
   field is a real number (NumPy scalars included) or one of the values listed in ``OPTIONS``; its
   ``_validate`` raises :class:`hosmc.validation.ParameterError` (use :meth:`ControllerParams._require`).
2. ``NAME`` (how scenario files and the command line call it), ``LABEL`` (tables, messages),
   ``STATE_NAMES`` / ``INFO_NAMES``: names of the state vector and of the internal signals it reports;
   optionally ``DESCRIPTION``, the one line ``hosmc list`` shows (by default the first line of the module's
   docstring: set it when a module defines several controllers).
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
import numbers
import sys
import types
from collections import namedtuple
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from .. import _jit
from .._jit import njit
from ..plugins import PluginError
from ..validation import ParameterError, check_number

__all__ = [
    "ControllerParams", "SWITCHING", "DISCRETIZATION", "ONOFF", "sgn", "switch_fn", "kernel_of", "njit_step_of",
    "fields_view", "packed_step", "counted_step", "kernel_function", "trial_step", "check_initial_state",
    "TRIAL_SAMPLE",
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
    #: one line for ``hosmc list``; empty: the first line of the module's docstring (see ``describe``)
    DESCRIPTION: ClassVar[str] = ""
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

    @classmethod
    def numeric_fields(cls) -> list[str]:
        """The fields that hold numbers (every field but the ``OPTIONS``), in declaration order: the ones a
        tuning can vary."""
        return [f.name for f in dataclasses.fields(cls) if f.name not in cls.OPTIONS]

    def initial_state(self) -> np.ndarray:  # pragma: no cover - overridden
        """State at ``t0`` (float64 array of ``len(STATE_NAMES)``)."""
        return np.zeros(len(self.STATE_NAMES))

    @classmethod
    def summary(cls) -> str:
        """The one line ``hosmc list`` shows: ``DESCRIPTION``, else the module docstring's first line, else
        ``LABEL``."""
        if cls.DESCRIPTION:
            return " ".join(cls.DESCRIPTION.split())
        doc = (sys.modules[cls.__module__].__doc__ or "").strip() if cls.__module__ in sys.modules else ""
        return doc.splitlines()[0].strip() if doc else cls.LABEL

    def describe(self) -> dict[str, Any]:
        """Plain-data description for metadata files."""
        return {
            "name": self.NAME,
            "label": self.LABEL,
            "reconstruction": self.RECONSTRUCTION,
            "params": dataclasses.asdict(self),
        }


def field_index(cls: type, name: str) -> int:
    """Position of field ``name`` in ``cls``'s packed parameters (:meth:`ControllerParams.pack`; the kernels
    of the laws over every axis read ``cp`` by it)."""
    return [f.name for f in dataclasses.fields(cls)].index(name)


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
    step.__hosmc_source__ = src  # type: ignore[attr-defined] - its source for the C export (hosmc.export.translate)
    step.__qualname__ = f"{cls.__qualname__}.step"
    step.__module__ = cls.__module__
    step.__doc__ = f"{cls.__name__}'s kernel on the packed parameters ``cp`` (see ``{cls.__name__}.kernel``)."
    return step


# ``cp`` may carry the loop's controller error counter after the fields (hosmc.simulator.loop_inputs). It is
# incremented before the step and decremented after it, so it stays up when the step raised: numba swallows
# an exception inside a first-class function (and returns 0.0), and a ``try`` there would cost several times
# the call. The loop then stops the run as ``user_error``. Arrays without the slot are never written.
_COUNTED_SRC = """
def {name}({args}):
    counted = cp.shape[{axis}] > {n}
    if counted:
        cp[{row}{n}] += 1.0
    r = step({args})
    if counted:
        cp[{row}{n}] -= 1.0
    return r
"""


def behind_counter(cls: type, step: Any, name: str, args: str, n: int, *, rows: bool = False,
                   source: Any = None) -> Callable[..., float]:  # fmt: skip
    """``step`` behind the loop's error counter: the slot after the ``n`` packed parameters (of row 0 when
    ``rows``: the laws whose parameters are one row per channel) is raised before the step and lowered after
    it, so it stays up when the step raised. The one generator of the counted steps of every kind of law
    (scalar, multivariable, underactuated); ``args`` is the step's argument list, ``source`` the function whose
    file the generated code is attributed to (numba caches it there)."""
    fn = source if source is not None else step
    try:
        filename = inspect.getfile(getattr(fn, "py_func", fn))
    except TypeError:
        filename = "<generated>"
    ns: dict[str, Any] = {"step": _jit.njit(step, cache=False, inline="always") if _jit.JIT_ENABLED else step}
    src = _COUNTED_SRC.format(name=name, args=args, n=n, axis=1 if rows else 0, row="0, " if rows else "")
    exec(compile(src, filename, "exec"), ns)  # noqa: S102 - generated from names and a count only
    out = ns[name]
    out.__qualname__ = f"{cls.__qualname__}.{name}"
    out.__module__ = cls.__module__
    return out


@functools.cache
def counted_step(cls: type[ControllerParams]) -> Callable[..., float]:
    """``cls.step`` behind the loop's error counter: a ``cp`` with one slot after the fields has that slot
    left non-zero when the step raised (plain Python, compiled or first-class alike)."""
    step = getattr(cls.step, "py_func", cls.step)
    fn = kernel_function(cls) if "step" not in cls.__dict__ else step
    args = "cp, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info"
    return behind_counter(cls, step, "counted_step", args, len(dataclasses.fields(cls)), source=fn)


@functools.cache
def kernel_of(cls: type[ControllerParams]) -> Any:
    """The step kernel behind the loop's error counter (:func:`counted_step`) as a numba first-class
    function (compiled once, cached on disk), after its :func:`trial_step` (a class used without being
    registered is tried here)."""
    trial_step(cls)
    return _jit.cfunc(_jit.CTRL_STEP_SIG, counted_step(cls), cache=True)


@functools.cache
def njit_step_of(cls: type[ControllerParams]) -> Any:
    """The step kernel as an ordinary jitted function, cheap to call from Python (real-time use), after
    its :func:`trial_step`."""
    trial_step(cls)
    return _jit.njit(cls.step)


# -- the trial step of registration ---------------------------------------------------------------------
#: The sample of the trial step: ``(t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev)``.
TRIAL_SAMPLE = (0.0, 1e-3, 0.1, -0.05, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)
_SAMPLE_NAMES = ("t", "dt", "x", "x_dot", "x_d", "x_d_dot", "x_d_ddot", "F_n", "G_n", "u_prev")


class _OutOfBoundsError(Exception):
    def __init__(self, array: str, index: Any, size: int, write: bool) -> None:
        self.array, self.index, self.size, self.write = array, index, size, write
        super().__init__(f"{array}[{index}]")


class _Bounded(np.ndarray):
    """A float64 array whose integer indices are checked against its length, naming the array.

    Compiled code does not check them: a kernel writing ``info[3]`` with one info signal writes over other
    memory and the run still reports ``ok``."""

    label = "array"

    @classmethod
    def of(cls, values: np.ndarray, label: str) -> _Bounded:
        out = np.array(values, dtype=np.float64).view(cls)
        out.label = label
        return out

    def __array_finalize__(self, obj: Any) -> None:  # a row of a checked table is checked, under its name
        self.label = getattr(obj, "label", "array")

    def _check(self, i: Any, write: bool) -> None:
        idx = i if isinstance(i, tuple) else (i,)
        for d, k in enumerate(idx[: self.ndim]):  # each index against its own axis (a 2-D table's columns too)
            size = self.shape[d]
            if isinstance(k, numbers.Integral) and not -size <= int(k) < size:
                where = int(k) if self.ndim == 1 else ", ".join(str(v) for v in idx)
                raise _OutOfBoundsError(self.label, where, size, write)

    def __getitem__(self, i: Any) -> Any:
        self._check(i, False)
        return super().__getitem__(i)

    def __setitem__(self, i: Any, v: Any) -> None:
        self._check(i, True)
        super().__setitem__(i, v)


def _plain(fn: Any, memo: dict[Any, Any]) -> Any:
    """``fn`` as plain Python: a numba dispatcher is replaced by its Python function, in ``fn`` and in the
    module-level functions it calls, so the trial step compiles nothing and sees every array access."""
    py = getattr(fn, "py_func", None)
    if py is not None and isinstance(py, types.FunctionType):
        fn = py
    if not isinstance(fn, types.FunctionType):
        return fn
    if fn in memo:
        return memo[fn]
    g = dict(fn.__globals__)
    new = types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)
    memo[fn] = new
    for name in fn.__code__.co_names:
        v = g.get(name)
        if isinstance(v, types.FunctionType) or isinstance(getattr(v, "py_func", None), types.FunctionType):
            g[name] = _plain(v, memo)
    return new


def _where(cls: type[ControllerParams]) -> str:
    """How the contract's messages name a controller class."""
    return f"controller {cls.__name__} ('{cls.NAME}')"


def check_initial_state(cls: type[ControllerParams], state: Any) -> None:
    """Refuse, with a :class:`~hosmc.plugins.PluginError` naming the controller, an initial state that is not
    a float64 array of ``len(STATE_NAMES)`` entries (contract point 3): the loop reads and writes the state by
    those positions and names the final state by ``STATE_NAMES``, so a shorter one is memory the compiled
    step does not own and a longer one a state nobody can read back."""
    where = _where(cls)
    names = f"STATE_NAMES {len(cls.STATE_NAMES)} ({', '.join(cls.STATE_NAMES) or 'none'})"
    if not isinstance(state, np.ndarray):
        raise PluginError(f"{where}: initial_state() must return a float64 array of its {names}, "
                          f"got {type(state).__name__}")  # fmt: skip
    if state.ndim != 1:
        raise PluginError(f"{where}: initial_state() has shape {state.shape}, not ({len(cls.STATE_NAMES)},): {names}")
    if state.shape[0] != len(cls.STATE_NAMES):
        raise PluginError(f"{where}: initial_state() has {state.shape[0]} entries, {names}")
    if state.dtype != np.float64:
        raise PluginError(f"{where}: initial_state() has {state.dtype} entries, not float64 ({names})")


#: What :func:`run_trial` returns when the trial step met a float error (compiled code gives inf or NaN there).
_FLOAT_ERROR = object()


def run_trial(cls: type, call: Callable[[], Any], declared: dict[str, tuple[str, tuple[str, ...]]], at: str) -> Any:
    """The result of ``call()``, one plain-Python step of ``cls`` on bounds-checked arrays (:class:`_Bounded`);
    the one rule of every trial step (scalar, multivariable, underactuated laws): an index outside an array's
    declared size, or a step that raises, is a :class:`~hosmc.plugins.PluginError` naming the law; a float
    error gives :data:`_FLOAT_ERROR` (the run that meets it reports it). ``declared`` names the declaration of
    the arrays other than ``p``, ``state`` and ``info`` (e.g. ``{"u": ("inputs of the plant", ("u1",))}``);
    ``at`` ends the message of a step that raised."""
    where = _where(cls)
    try:
        return call()
    except _OutOfBoundsError as err:
        names = {"state": ("STATE_NAMES", cls.STATE_NAMES), "info": ("INFO_NAMES", cls.INFO_NAMES),
                 "p": ("fields", tuple(f.name for f in dataclasses.fields(cls))), **declared}[err.array]  # fmt: skip
        raise PluginError(
            f"{where}: its kernel {'writes' if err.write else 'reads'} {err.array}[{err.index}], outside the "
            f"{err.size} entries its {names[0]} declare ({', '.join(names[1]) or 'none'})"
        ) from None
    except ArithmeticError:
        return _FLOAT_ERROR
    except Exception as err:  # noqa: BLE001 - a user's kernel: any failure is reported as one line
        if isinstance(err, ValueError) and str(err) == "math domain error":
            return _FLOAT_ERROR
        raise PluginError(f"{where}: its kernel raises {type(err).__name__}: {err}{at}") from None


def trial_step(cls: type[ControllerParams], ctrl: ControllerParams | None = None) -> None:
    """Run one step of ``cls`` (with the parameters ``ctrl``, by default its defaults) in plain Python at
    :data:`TRIAL_SAMPLE`; refuse what breaks its contract with a :class:`~hosmc.plugins.PluginError` naming
    the controller.

    Refused: an initial state that is not a float64 array of ``len(STATE_NAMES)`` (:func:`check_initial_state`);
    an index of ``state``, ``info`` or ``cp`` outside their declared lengths (``STATE_NAMES``,
    ``INFO_NAMES``, the fields), which compiled code would not notice; a kernel that raises (other than a
    float error, which compiled code turns into inf or NaN, reported by the run that meets it); a return
    value that is not a real number (a tuple fails to compile in the loop, ``None`` too). Without ``ctrl``, a
    class whose fields lack defaults is not tried (nothing to build it from).
    """
    if ctrl is None:
        if not all(f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
                   for f in dataclasses.fields(cls)):  # fmt: skip
            return
        ctrl = cls()
    where = _where(cls)
    state0 = ctrl.initial_state()
    check_initial_state(cls, state0)
    cp = _Bounded.of(ctrl.pack(), "p")
    state = _Bounded.of(state0, "state")
    info = _Bounded.of(np.zeros(len(cls.INFO_NAMES)), "info")
    kernel = kernel_function(cls)
    memo: dict[Any, Any] = {}

    def call() -> Any:
        if kernel is not None and "step" not in cls.__dict__:
            # by the kernel's own argument names: a kernel may leave out u_prev (the export reads them so)
            sample = dict(zip(_SAMPLE_NAMES, TRIAL_SAMPLE, strict=True))
            names = list(inspect.signature(kernel).parameters)[2:-1]
            args = [sample[n] if n in sample else math.nan for n in names]
            return _plain(kernel, memo)(fields_view(cls)(*ctrl.pack()), state, *args, info)
        return _plain(cls.step, memo)(cp, state, *TRIAL_SAMPLE, info)

    at = f" at the trial step (t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev) = {TRIAL_SAMPLE}"
    u = run_trial(cls, call, {}, at)
    if u is _FLOAT_ERROR:
        return
    if not isinstance(u, numbers.Real) or isinstance(u, np.ndarray):
        got = "an array" if isinstance(u, np.ndarray) else type(u).__name__
        raise PluginError(f"{where}: its kernel must return the control u as one real number, got {got}")
