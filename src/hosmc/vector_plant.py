"""Control-affine plants with n degrees of freedom and m inputs.

.. math::  q'' = F(t, q, q', p) + G(t, q, q', p)\\,(u + d_u(t)) + \\rho(t),
           \\quad q \\in R^n,\\ u \\in R^m,\\ F \\in R^n,\\ G \\in R^{n \\times m}

Two ways to write one:

* :class:`VectorPlant`, the general form: the user gives ``F`` and ``G`` directly.
* :class:`LagrangianPlant`, the form of mechanics (Spong, Hutchinson and Vidyasagar, *Robot Modeling and
  Control*, Wiley, 2006, ch. 7): ``M(t, q) q'' + h(t, q, q') = B(t, q) u`` with the mass matrix ``M``
  (symmetric positive definite), ``h`` the Coriolis/centrifugal, gravity and friction terms and the input
  map ``B``. Then ``F = -M^{-1} h`` and ``G = M^{-1} B``, computed at every evaluation by one LU
  factorization of ``M`` and ``1 + m`` solves (:mod:`hosmc.linalg`; ``n^3/3 + n^2 (1 + m)`` multiply-add
  pairs, never an inverse). A singular ``M`` gives NaN in ``F`` and ``G``.

As for the scalar :class:`hosmc.plant.Plant`, the parameters are a frozen dataclass, and inside the user's
functions ``p`` has its fields as attributes (``p.m1``). The functions fill an output array instead of
returning a number::

    F(t, q, q_dot, p, out)      out: float64 (n,)       [q-units/s^2]
    G(t, q, q_dot, p, out)      out: float64 (n, m)     [q-units/s^2 per input unit]
    M(t, q, p, out)             out: float64 (n, n)
    h(t, q, q_dot, p, out)      out: float64 (n,)
    B(t, q, p, out)             out: float64 (n, m)
    valid(t, q, q_dot, p) -> bool                        (optional)

``out`` is C-contiguous and zeroed before each call (write the non-zero entries); ``q`` and ``q_dot`` are
float64 (n,) and must not be written. The functions must be numba-compilable; under ``HOSMC_DISABLE_JIT=1``
they run as plain Python through the same kernels.

The loop calls ``plant.kernels.dynamics(t, q, q_dot, p, F, G, W)``: it fills the loop's own ``F`` and ``G``
and keeps its scratch (the factors of ``M`` and the pivots) in the work array ``W`` of ``plant.n_work``
floats, so nothing is allocated per call. The packed parameters ``p`` may carry
:data:`hosmc.plant.N_ERROR_SLOTS` error counters after the fields, with the convention of the scalar
plants: slot 0 the ``F`` side (``F``, or ``M`` or ``h``), slot 1 the ``G`` side (``G``, or ``B``), slot 2
``valid``. When a user function raises, its counter is incremented and ``F`` and ``G`` are NaN (``valid``:
0.0), so the loop stops the run as ``user_error`` naming the function.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections import namedtuple
from collections.abc import Callable
from typing import Any

import numba
import numpy as np

from . import _jit
from .borrow import borrowed, borrowed_as
from .linalg import SINGULAR_TOL, lu_factor, lu_solve, lu_solve_columns
from .plant import (
    N_ERROR_SLOTS,
    PlantFunctionError,
    _always_valid,
    _check_params,
    _is_numba_error,
    _trial_call,
    error_slots,
    pack_params,
    valid_in_python,
)  # fmt: skip
from .validation import InputError, check_integer, short_repr

__all__ = ["VectorPlant", "LagrangianPlant", "VectorPlantKernels"]


@dataclasses.dataclass(frozen=True)
class VectorPlantKernels:
    """The compiled (or plain-Python) kernels of a vector plant, taking packed parameter arrays.

    Attributes
    ----------
    dynamics : callable
        ``dynamics(t, q, q_dot, p, F, G, W) -> None``: fills ``F`` (n,) and ``G`` (n, m) at the state, with
        the scratch array ``W`` (at least ``max(n_work, 1)`` floats). NaN in both when a user function
        raised (its counter in ``p`` incremented) or ``M`` is singular (no counter).
    valid : callable
        ``valid(t, q, q_dot, p) -> float``: 1.0 inside the valid region, 0.0 outside or when the test raised
        (counter 2 incremented).
    slot_names : tuple of str
        What each error counter stands for, for messages: ``("F", "G", "valid")`` or
        ``("M or h", "B", "valid")``.
    errors : dict
        Plain-Python mode: the text of the last exception per slot name.
    """

    dynamics: Any
    valid: Any
    slot_names: tuple[str, str, str]
    errors: dict[str, str] = dataclasses.field(default_factory=dict)

    def last_error(self, slot: str | None) -> str | None:
        """The text of the last exception of the functions of ``slot`` (plain-Python mode only), or None."""
        return None if slot is None else self.errors.get(slot)

    def clear_errors(self) -> None:
        """Forget the recorded exception texts (before a run)."""
        self.errors.clear()


_KERNEL_CACHE: dict[tuple[Any, ...], VectorPlantKernels] = {}
#: The parameters' attribute view (namedtuple) class of each parameter dataclass (VectorPlant._view_type).
_VIEW_TYPES: dict[type, type] = {}
#: Plants whose construction check passed (:meth:`VectorPlant.check`), by functions, sizes and true parameters;
#: emptied when it reaches :data:`_CHECKED_MAX` entries (a Monte Carlo of many parameter draws)
_CHECKED: set[tuple[Any, ...]] = set()
_CHECKED_MAX = 1024

_ARR1 = numba.types.float64[::1]
_ARR2 = numba.types.float64[:, ::1]


def _view_builder(nt: type, n_fields: int) -> Callable[[np.ndarray], Any]:
    """``view(p_array) -> nt(p[0], ..., p[k-1])``: the attribute view of the packed fields (fixed arity)."""
    args = ", ".join(f"p[{i}]" for i in range(n_fields))
    ns: dict[str, Any] = {"NT": nt}
    exec(f"def view(p):\n    return NT({args})\n", ns)  # noqa: S102 - generated from the field count only
    return _jit.njit(ns["view"], cache=False, inline="always")


def _finite(a: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(a)))


def _caller(fn: Callable, with_qd: bool, slot: int, last: int, key: str, errors: dict[str, str]) -> Callable:
    """``call(t, q, qd, view, out, p) -> bool`` running the user's ``fn`` into ``out``; False when it raised.

    Compiled: any exception counts (``p[slot] += 1`` when ``p`` carries the counters). Plain Python: float
    errors (ZeroDivisionError, OverflowError, "math domain error") give False without a count, as IEEE
    arithmetic gives NaN compiled; any other exception counts unless the state is already not finite, and
    its text is kept in ``errors[key]``.
    """
    if _jit.JIT_ENABLED:
        # No try block (numba's costs about a quarter of the arm's kernel): the counter goes up before the call
        # and down after it. An exception leaves it up: in the loop compiled once (the kernel behind a
        # first-class function) numba swallows the exception at that boundary and the loop, which reads the
        # counters, stops the run as user_error; in a specialised loop it propagates and the run is repeated
        # with the first-class loop (hosmc.vector_loop.run_vector), as for scalar plants.
        if with_qd:

            def call(t, q, qd, view, out, p):  # type: ignore[no-untyped-def]
                counted = p.shape[0] > last
                if counted:
                    p[slot] += 1.0
                fn(t, q, qd, view, out)
                if counted:
                    p[slot] -= 1.0
                return True
        else:

            def call(t, q, qd, view, out, p):  # type: ignore[no-untyped-def]
                counted = p.shape[0] > last
                if counted:
                    p[slot] += 1.0
                fn(t, q, view, out)
                if counted:
                    p[slot] -= 1.0
                return True

        return _jit.njit(call, cache=False, inline="always")

    def pycall(t, q, qd, view, out, p):  # type: ignore[no-untyped-def]
        try:
            if with_qd:
                fn(t, q, qd, view, out)
            else:
                fn(t, q, view, out)
        except ArithmeticError:
            return False
        except Exception as err:  # noqa: BLE001 - counted and kept for the run's message
            if not (isinstance(err, ValueError) and str(err) == "math domain error"):
                if p.shape[0] > last and _finite(q) and _finite(qd):
                    p[slot] += 1.0
                    errors[key] = f"{type(err).__name__}: {err}"
            return False
        return True

    return pycall


def _valid_kernel(fn: Callable, view: Callable, slot: int, last: int, errors: dict[str, str]) -> Callable:
    """``valid(t, q, qd, p) -> float`` (1.0 / 0.0) around the user's test; raising counts in ``slot``."""
    if _jit.JIT_ENABLED:

        def valid(t, q, qd, p):  # type: ignore[no-untyped-def]
            v = view(p)
            try:
                r = fn(t, q, qd, v)
            except Exception:  # noqa: BLE001
                if p.shape[0] > last:
                    p[slot] += 1.0
                return 0.0
            return 1.0 if r else 0.0

        return _jit.njit(valid, cache=False)

    def pyvalid(t, q, qd, p):  # type: ignore[no-untyped-def]
        try:
            return 1.0 if fn(t, q, qd, view(p)) else 0.0
        except ArithmeticError:
            return 0.0
        except Exception as err:  # noqa: BLE001
            if not (isinstance(err, ValueError) and str(err) == "math domain error"):
                if p.shape[0] > last and _finite(q) and _finite(qd):
                    p[slot] += 1.0
                    errors["valid"] = f"{type(err).__name__}: {err}"
            return 0.0

    return pyvalid


@_jit.njit(inline="always")
def _fill1(a: np.ndarray, value: float) -> None:
    """``a.fill(value)`` for a 1-D array: ``fill`` compiled goes through numba's slice assignment, several times
    the cost of this loop on the few entries of a plant's arrays."""
    for i in range(a.shape[0]):
        a[i] = value


@_jit.njit(inline="always")
def _fill2(a: np.ndarray, value: float) -> None:
    """``a.fill(value)`` for a 2-D array (see :func:`_fill1`)."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            a[i, j] = value


#: The dynamics kernels are compiled with LLVM's ``alwaysinline`` (numba's ``forceinline``): a loop that calls one
#: directly (the specialised loops, five evaluations a sample) gets the kernel's body instead of a call that passes
#: seven arrays field by field, which cost about 40 % of the crane's kernel. The inlining is LLVM's, on the
#: optimised module, not numba's ``inline="always"``, which deep-copies the kernel's numba IR at every call site
#: (again in every batch kernel that inlines the loop) and made a cold compile of a suite of plants and laws run for
#: more than half an hour. The first-class loop calls the kernel through a pointer, which nothing inlines.
KERNEL_JIT_OPTIONS = {"cache": False, "forceinline": True}


def _general_dynamics(view: Callable, call_F: Callable, call_G: Callable, n: int, m: int) -> Callable:
    """The kernel of the general form: ``F`` and ``G`` straight from the user's functions."""

    def dynamics(t, q, qd, p, F, G, W):  # type: ignore[no-untyped-def]
        # borrowed, with the plant's sizes as constants (hosmc.borrow): no reference counts, no bounds to test
        q, qd, p = borrowed_as(q, (n,)), borrowed_as(qd, (n,)), borrowed(p)
        F, G = borrowed_as(F, (n,)), borrowed_as(G, (n, m))
        v = view(p)
        _fill1(F, 0.0)
        _fill2(G, 0.0)
        if not (call_F(t, q, qd, v, F, p) and call_G(t, q, qd, v, G, p)):
            _fill1(F, math.nan)
            _fill2(G, math.nan)

    return _jit.njit(dynamics, **KERNEL_JIT_OPTIONS)


def _lagrangian_dynamics(
    view: Callable, call_M: Callable, call_h: Callable, call_B: Callable, n: int, m: int
) -> Callable:
    """The kernel of the Lagrangian form: ``M``, ``h``, ``B`` from the user's functions (``M`` and its pivots
    in ``W``, ``h`` in ``F``, ``B`` in ``G``), then ``F = -M^{-1} h``, ``G = M^{-1} B`` in place."""
    nn = n * n

    def dynamics(t, q, qd, p, F, G, W):  # type: ignore[no-untyped-def]
        # borrowed, with the plant's sizes as constants (hosmc.borrow): no reference counts, no bounds to test
        q, qd, p = borrowed_as(q, (n,)), borrowed_as(qd, (n,)), borrowed(p)
        F, G = borrowed_as(F, (n,)), borrowed_as(G, (n, m))
        W = borrowed(W)
        v = view(p)
        Mw = borrowed_as(W, (n, n))
        piv = W[nn : nn + n]
        _fill2(Mw, 0.0)
        _fill1(F, 0.0)
        _fill2(G, 0.0)
        ok = call_M(t, q, qd, v, Mw, p) and call_h(t, q, qd, v, F, p) and call_B(t, q, qd, v, G, p)
        if ok:
            ok = lu_factor(Mw, piv, SINGULAR_TOL)
        if not ok:
            _fill1(F, math.nan)
            _fill2(G, math.nan)
            return
        lu_solve(Mw, piv, F)
        for i in range(n):
            F[i] = -F[i]
        lu_solve_columns(Mw, piv, G)

    return _jit.njit(dynamics, **KERNEL_JIT_OPTIONS)


def _labels(plant: str, what: str, given: Any, default: tuple[str, ...]) -> tuple[str, ...]:
    if given is None:
        return default
    out = tuple(given) if isinstance(given, list | tuple) else None
    if out is None or len(out) != len(default) or not all(isinstance(s, str) for s in out):
        raise InputError(f"plant '{plant}': {what} must be {len(default)} strings, got {short_repr(given)}")
    return out


class VectorPlant:
    """A control-affine plant ``q'' = F + G (u + d_u) + rho`` with ``n`` degrees of freedom and ``m`` inputs.

    Parameters
    ----------
    name : str
        Short identifier, used in outputs.
    F, G : callable
        ``F(t, q, q_dot, p, out)`` fills ``out`` (n,) [q-units/s^2]; ``G(t, q, q_dot, p, out)`` fills ``out``
        (n, m) [q-units/s^2 per input unit]. Numba-compilable; ``p`` exposes the dataclass's fields as
        attributes; ``out`` is zeroed before the call; return nothing.
    params : dataclass instance
        True (simulated) parameter set; every field a finite real number.
    n, m : int
        Number of degrees of freedom (entries of ``q``) and of inputs (entries of ``u``), >= 1.
    nominal : dataclass instance, optional
        The controller's model ``F_n, G_n``. Defaults to ``params``.
    valid : callable, optional
        ``valid(t, q, q_dot, p) -> bool``; a run stops with status ``left_valid_region`` when it is False.
    labels, units : tuple of str, optional
        Names and units of the ``n`` coordinates (default ``("q1", ..., "qn")`` and ``("",) * n``).
    input_labels, input_units : tuple of str, optional
        Names and units of the ``m`` inputs (default ``("u1", ..., "um")`` and ``("",) * m``).

    Raises
    ------
    PlantFunctionError
        At construction, when a user function called once in plain Python on zeros reads a field that does
        not exist, raises a type, name, index or value error, writes an array of the wrong shape or a value
        that is not a number, or returns something (the functions fill ``out``).

    Examples
    --------
    A point mass in the plane driven by two forces, ``q'' = u / mass``:

    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Mass:
    ...     mass: float = 2.0
    >>> def F(t, q, qd, p, out):
    ...     pass
    >>> def G(t, q, qd, p, out):
    ...     out[0, 0] = 1.0 / p.mass
    ...     out[1, 1] = 1.0 / p.mass
    >>> plant = VectorPlant("puck", F, G, Mass(), n=2, m=2)
    >>> F_, G_ = plant.evaluate(0.0, [0.0, 0.0], [0.0, 0.0])
    >>> G_
    array([[0.5, 0. ],
           [0. , 0.5]])
    """

    #: "general" (F, G given) or "lagrangian" (M, h, B given)
    form = "general"

    def __init__(
        self,
        name: str,
        F: Callable[..., None],
        G: Callable[..., None],
        params: Any,
        *,
        n: int,
        m: int,
        nominal: Any | None = None,
        valid: Callable[..., bool] | None = None,
        labels: tuple[str, ...] | None = None,
        units: tuple[str, ...] | None = None,
        input_labels: tuple[str, ...] | None = None,
        input_units: tuple[str, ...] | None = None,
    ) -> None:
        self.F = F
        self.G = G
        self._setup(name, params, nominal, n, m, valid, labels, units, input_labels, input_units)

    def _setup(
        self, name: str, params: Any, nominal: Any, n: int, m: int, valid: Callable | None,
        labels: Any, units: Any, input_labels: Any, input_units: Any,
    ) -> None:  # fmt: skip
        where = f"plant '{name}'"
        self.n = check_integer(where, "n", n, lo=1)
        self.m = check_integer(where, "m", m, lo=1)
        _check_params(params, where)
        nominal = params if nominal is None else nominal
        _check_params(nominal, f"{where} (nominal)")
        if type(nominal) is not type(params):
            raise TypeError(
                f"{where}: nominal parameters must be a {type(params).__name__}, got {type(nominal).__name__}"
            )
        self.name = name
        self.params = params
        self.nominal = nominal
        self.valid = valid
        self.labels = _labels(name, "labels", labels, tuple(f"q{i + 1}" for i in range(self.n)))
        self.units = _labels(name, "units", units, ("",) * self.n)
        self.input_labels = _labels(name, "input_labels", input_labels, tuple(f"u{j + 1}" for j in range(self.m)))
        self.input_units = _labels(name, "input_units", input_units, ("",) * self.m)
        self.check()

    # -- the user's functions, by form ---------------------------------------------------------
    def _functions(self) -> dict[str, tuple[Callable | None, bool, tuple[int, ...] | None, int]]:
        """``{name: (function, takes q_dot, shape of out or None for valid, error slot)}``."""
        n, m = self.n, self.m
        return {"F": (self.F, True, (n,), 0), "G": (self.G, True, (n, m), 1), "valid": (self.valid, True, None, 2)}

    @property
    def slot_names(self) -> tuple[str, str, str]:
        """What each error counter stands for: ``("F", "G", "valid")``."""
        return ("F", "G", "valid")

    @property
    def n_work(self) -> int:
        """Length of the float64 work array the dynamics kernel needs (0 here: pass an array of size 1)."""
        return 0

    def _kernel_key(self) -> tuple[Any, ...]:
        return (self.form, self.F, self.G, self.valid, type(self.params), self.n, self.m)

    def _build_dynamics(self, view: Callable, calls: dict[str, Callable]) -> Callable:
        return _general_dynamics(view, calls["F"], calls["G"], self.n, self.m)

    def _rebuild(self, params: Any, nominal: Any) -> VectorPlant:
        return VectorPlant(
            self.name, self.F, self.G, params, n=self.n, m=self.m, nominal=nominal, valid=self.valid,
            labels=self.labels, units=self.units, input_labels=self.input_labels, input_units=self.input_units,
        )  # fmt: skip

    # -- checks and kernels --------------------------------------------------------------------
    def _view_type(self) -> type:
        """The attribute view of the parameters: one namedtuple class per parameter dataclass (a new class on
        every construction cost an eighth of the Python work of a run of the arm)."""
        cls = type(self.params)
        names = tuple(f.name for f in dataclasses.fields(self.params))
        hit = _VIEW_TYPES.get(cls)
        if hit is None or hit._fields != names:  # a class redefined under the same identity: its own view
            hit = _VIEW_TYPES[cls] = namedtuple(f"{cls.__name__}Tuple", names)  # noqa: PYI024
        return hit

    def check(self, t: float = 0.0, q: Any = None, q_dot: Any = None) -> None:
        """Call each user function once in plain Python at ``(t, q, q_dot)`` (default zeros; true parameters)
        and raise :class:`PlantFunctionError` naming what cannot work. Nothing is compiled."""
        values = tuple(float(getattr(self.params, f.name)) for f in dataclasses.fields(self.params))
        # the construction check (at the zero state) depends on the functions, the sizes and the true parameters
        # only: a plant built again from the same ones (a run of a script, a benchmark) has passed it already
        key = (type(self), tuple((k, v[0]) for k, v in self._functions().items()), self.n, self.m,
               type(self.params), values) if t == 0.0 and q is None and q_dot is None else None  # fmt: skip
        if key is not None and key in _CHECKED:
            return
        qv = np.zeros(self.n) if q is None else np.array(q, dtype=np.float64)
        qdv = np.zeros(self.n) if q_dot is None else np.array(q_dot, dtype=np.float64)
        nt = self._view_type()
        p = nt(*values)
        shown = f"t={t!r}, q={qv.tolist()}, q_dot={qdv.tolist()}"
        for which, (fn, with_qd, shape, _) in self._functions().items():
            if fn is None:
                continue
            out = None if shape is None else np.zeros(shape)
            args = (t, qv.copy(), qdv.copy(), p) if with_qd else (t, qv.copy(), p)
            if out is not None:
                args = (*args, out)
            ran, r = _trial_call(self.name, which, lambda fn=fn, a=args: fn(*a), self.params, p, shown,
                                 value_errors=True)  # fmt: skip
            if not ran:
                continue
            if shape is None:
                if not isinstance(r, bool | np.bool_ | numbers.Real):
                    raise PlantFunctionError(self.name, which, f"must return a bool, got {type(r).__name__}")
            elif r is not None:
                raise PlantFunctionError(
                    self.name, which, f"must fill its out array (shape {shape}) and return nothing, "
                    f"got {type(r).__name__}",
                )  # fmt: skip
        if key is not None:
            if len(_CHECKED) >= _CHECKED_MAX:
                _CHECKED.clear()
            _CHECKED.add(key)

    def compile(self, check: bool = True) -> VectorPlantKernels:
        """The kernels, compiled once per process for the same functions, dataclass type, n and m.

        Raises :class:`PlantFunctionError` naming a function numba cannot compile. ``check=False`` builds the
        kernels without compiling them (numba compiles them where they are first used), new ones each call and
        not kept: the disk-cached specialised loops (:mod:`hosmc.specialize_cache`), whose functions compiled when
        they were generated and which give them names of their own.
        """
        key = self._kernel_key()
        hit = _KERNEL_CACHE.get(key) if check else None
        if hit is not None:
            return hit
        nt = self._view_type()
        k = len(dataclasses.fields(self.params))
        last = k + N_ERROR_SLOTS - 1
        slots = error_slots(k)
        errors: dict[str, str] = {}
        names = self.slot_names
        view = _view_builder(nt, k)
        view_type = numba.typeof(nt(*([0.0] * k))) if _jit.JIT_ENABLED else None
        calls: dict[str, Callable] = {}
        valid_fn: Callable = _always_valid
        for which, (fn, with_qd, shape, slot) in self._functions().items():
            if fn is None:
                continue
            # indices checked as plain Python does: a write outside out is an IndexError (user_error)
            fj = _jit.njit(fn, cache=False, boundscheck=True) if _jit.JIT_ENABLED else fn
            if _jit.JIT_ENABLED and check:
                try:
                    out_t = None if shape is None else (_ARR1 if len(shape) == 1 else _ARR2)
                    sig = (numba.types.float64, _ARR1) + ((_ARR1,) if with_qd else ()) + (view_type,)
                    fj.compile(sig if out_t is None else (*sig, out_t))
                except Exception as err:
                    if not _is_numba_error(err):
                        raise
                    msg = short_repr(" ".join(str(err).split()), 240)[1:-1]
                    raise PlantFunctionError(self.name, which, f"cannot be compiled by numba: {msg}") from None
            if shape is None:
                valid_fn = fj
            else:
                calls[which] = _caller(fj, with_qd, slots[slot], last, names[slot], errors)
                # a name per function: numba names a compiled function by its module, name and argument types
                # (M's and B's callers have the same types), which cached loops carry (hosmc.specialize_cache)
                getattr(calls[which], "py_func", calls[which]).__qualname__ = f"_caller.<locals>.call_{which}"
        if self.valid is None and _jit.JIT_ENABLED:
            valid_fn = _jit.njit(_always_valid, cache=False)
        dyn = self._build_dynamics(view, calls)
        valid = _valid_kernel(valid_fn, view, slots[2], last, errors)
        if _jit.JIT_ENABLED and check:
            dyn.compile((numba.types.float64, _ARR1, _ARR1, _ARR1, _ARR1, _ARR2, _ARR1))
            valid.compile((numba.types.float64, _ARR1, _ARR1, _ARR1))
        kern = VectorPlantKernels(dynamics=dyn, valid=valid, slot_names=names, errors=errors)
        if check:
            _KERNEL_CACHE[key] = kern
        return kern

    @property
    def kernels(self) -> VectorPlantKernels:
        """The compiled kernels (:meth:`compile`)."""
        return self.compile()

    # -- parameters ----------------------------------------------------------------------------
    @property
    def p_true(self) -> np.ndarray:
        """True parameters packed as a float64 array (field order)."""
        return pack_params(self.params)

    @property
    def p_nominal(self) -> np.ndarray:
        """Nominal parameters packed as a float64 array (field order)."""
        return pack_params(self.nominal)

    def replace(self, *, params: Any | None = None, nominal: Any | None = None) -> VectorPlant:
        """Return a copy with another true and/or nominal parameter set."""
        return self._rebuild(self.params if params is None else params, self.nominal if nominal is None else nominal)

    def with_true(self, **changes: float) -> VectorPlant:
        """Copy whose *true* parameters differ (the nominal model is kept): parametric uncertainty."""
        return self.replace(params=dataclasses.replace(self.params, **changes))

    def with_nominal(self, **changes: float) -> VectorPlant:
        """Copy whose *nominal* (controller model) parameters differ."""
        return self.replace(nominal=dataclasses.replace(self.nominal, **changes))

    # -- evaluation (Python helpers) -----------------------------------------------------------
    def evaluate(self, t: float, q: Any, q_dot: Any, nominal: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """``(F, G)`` at one state, with the true (default) or nominal parameters: F (n,), G (n, m)."""
        p = self.p_nominal if nominal else self.p_true
        F = np.empty(self.n)
        G = np.empty((self.n, self.m))
        W = np.empty(max(self.n_work, 1))
        qv = np.ascontiguousarray(q, dtype=np.float64).reshape(self.n)
        qdv = np.ascontiguousarray(q_dot, dtype=np.float64).reshape(self.n)
        self.kernels.dynamics(float(t), qv, qdv, p, F, G, W)
        return F, G

    def is_valid(self, t: float, q: Any, q_dot: Any) -> bool:
        """The plant's valid-region test at one state (true parameters), in plain Python
        (:func:`hosmc.plant.valid_in_python`: nothing is compiled)."""
        qv = np.ascontiguousarray(q, dtype=np.float64).reshape(self.n)
        qdv = np.ascontiguousarray(q_dot, dtype=np.float64).reshape(self.n)
        return valid_in_python(self.valid, self.params, (float(t), qv, qdv))

    def describe(self) -> dict[str, Any]:
        """Plain-data description for metadata files."""
        return {
            "name": self.name,
            "form": self.form,
            "n": self.n,
            "m": self.m,
            "params": dataclasses.asdict(self.params),
            "nominal": dataclasses.asdict(self.nominal),
            "labels": list(self.labels),
            "units": list(self.units),
            "input_labels": list(self.input_labels),
            "input_units": list(self.input_units),
        }

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}({self.name!r}, n={self.n}, m={self.m}, params={self.params!r}, "
            f"nominal={self.nominal!r})"
        )


class LagrangianPlant(VectorPlant):
    """A plant written ``M(t, q) q'' + h(t, q, q') = B(t, q) u``: ``F = -M^{-1} h``, ``G = M^{-1} B``.

    Parameters
    ----------
    name : str
        Short identifier, used in outputs.
    M : callable
        ``M(t, q, p, out)`` fills ``out`` (n, n) with the mass matrix (symmetric positive definite)
        [generalized inertia: kg, kg m^2, ...].
    h : callable
        ``h(t, q, q_dot, p, out)`` fills ``out`` (n,) with the Coriolis/centrifugal, gravity and friction
        terms [generalized force: N, N m, ...].
    B : callable
        ``B(t, q, p, out)`` fills ``out`` (n, m) with the input map [generalized force per input unit].
    params, n, m, nominal, valid, labels, units, input_labels, input_units
        As for :class:`VectorPlant`.

    Notes
    -----
    Each evaluation factors ``M`` once (LU with partial pivoting, :func:`hosmc.linalg.lu_factor`) and
    solves for ``h`` and the ``m`` columns of ``B``: about ``n^3/3 + n^2 (1 + m)`` multiply-add pairs, in
    the work array of ``n_work = n^2 + n`` floats. ``M`` with ``|pivot| <= SINGULAR_TOL * max|M|`` gives
    NaN in ``F`` and ``G`` (the loop stops the run as diverged). The error counters: slot 0 for ``M`` or
    ``h``, slot 1 for ``B``, slot 2 for ``valid``.
    """

    form = "lagrangian"

    def __init__(
        self,
        name: str,
        M: Callable[..., None],
        h: Callable[..., None],
        B: Callable[..., None],
        params: Any,
        *,
        n: int,
        m: int,
        nominal: Any | None = None,
        valid: Callable[..., bool] | None = None,
        labels: tuple[str, ...] | None = None,
        units: tuple[str, ...] | None = None,
        input_labels: tuple[str, ...] | None = None,
        input_units: tuple[str, ...] | None = None,
    ) -> None:
        self.M = M
        self.h = h
        self.B = B
        self._setup(name, params, nominal, n, m, valid, labels, units, input_labels, input_units)

    def _functions(self) -> dict[str, tuple[Callable | None, bool, tuple[int, ...] | None, int]]:
        n, m = self.n, self.m
        return {
            "M": (self.M, False, (n, n), 0), "h": (self.h, True, (n,), 0), "B": (self.B, False, (n, m), 1),
            "valid": (self.valid, True, None, 2),
        }  # fmt: skip

    @property
    def slot_names(self) -> tuple[str, str, str]:
        """What each error counter stands for: ``("M or h", "B", "valid")``."""
        return ("M or h", "B", "valid")

    @property
    def n_work(self) -> int:
        """Length of the float64 work array of the dynamics kernel: ``n^2`` for the factors of ``M``, ``n``
        for its pivots."""
        return self.n * self.n + self.n

    def _kernel_key(self) -> tuple[Any, ...]:
        return (self.form, self.M, self.h, self.B, self.valid, type(self.params), self.n, self.m)

    def _build_dynamics(self, view: Callable, calls: dict[str, Callable]) -> Callable:
        return _lagrangian_dynamics(view, calls["M"], calls["h"], calls["B"], self.n, self.m)

    def _rebuild(self, params: Any, nominal: Any) -> LagrangianPlant:
        return LagrangianPlant(
            self.name, self.M, self.h, self.B, params, n=self.n, m=self.m, nominal=nominal, valid=self.valid,
            labels=self.labels, units=self.units, input_labels=self.input_labels, input_units=self.input_units,
        )  # fmt: skip
