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

import numba
import numpy as np

from . import _jit
from .validation import InputError, check_number, short_repr

__all__ = [
    "Plant", "PlantKernels", "PlantFunctionError", "pack_params", "error_slots", "N_ERROR_SLOTS", "valid_in_python",
]  # fmt: skip


def _check_params(params: Any, where: str) -> None:
    if not dataclasses.is_dataclass(params) or isinstance(params, type):
        raise TypeError(f"{where}: plant parameters must be a dataclass instance, got {type(params).__name__}")
    for f in dataclasses.fields(params):
        check_number(where, f.name, getattr(params, f.name))


def pack_params(params: Any) -> np.ndarray:
    """Pack a parameter dataclass into a float64 array in field order (the kernels' ``p``)."""
    return np.array([float(getattr(params, f.name)) for f in dataclasses.fields(params)], dtype=np.float64)


class PlantFunctionError(InputError):
    """A user plant function (``F``, ``G`` or ``valid``) that cannot run: a missing field, a wrong return
    type, a name error, or code numba cannot compile. Raised before the first run, naming the function."""

    def __init__(self, plant: str, function: str, problem: str) -> None:
        self.plant, self.function, self.problem = plant, function, problem
        super().__init__(f"plant '{plant}': {function} {problem}")


@dataclasses.dataclass(frozen=True)
class PlantKernels:
    """Compiled (or plain-Python) F, G and valid-region functions taking packed parameter arrays.

    A parameter array may carry three error counters after the fields (:data:`N_ERROR_SLOTS`, one per
    function F, G, valid; :func:`error_slots`). Each wrapper leaves its counter non-zero when the user's
    function raised, so the loop can stop the run as ``user_error`` naming the function:

    * first-class (``F``, ``G``, ``valid``, numba ``cfunc``): the counter is incremented before the call
      and decremented after it, so it stays up when the call raised. (numba prints and swallows an
      exception inside a ``cfunc`` and returns 0.0; :func:`hosmc._jit.capture_cfunc_errors` keeps its text
      instead of printing it. A ``try`` block would cost several times the call itself.)
    * inlinable (``*_inline``, for specialised loops): ``try``/``except``, returning NaN (``valid``: 0.0);
      inlined, it costs nothing measurable.
    * plain Python (``HOSMC_DISABLE_JIT=1``): ``try``/``except``; float errors (ZeroDivisionError,
      OverflowError, "math domain error") give NaN without a flag, as IEEE arithmetic does compiled, and
      any exception raised while the arguments are already non-finite is left to the loop's divergence
      check. The text of the exception is kept (:meth:`last_error`).

    Arrays without the counters (``Plant.p_true``) are never written.
    """

    F: Any
    G: Any
    valid: Any
    #: the same functions as ordinary jitted functions, for loops specialised (inlined) per plant
    F_inline: Any = None
    G_inline: Any = None
    valid_inline: Any = None
    #: plain-Python mode: the last exception text per function ("F", "G", "valid")
    errors: dict[str, str] = dataclasses.field(default_factory=dict)
    #: the template of each inlinable wrapper (:data:`INLINE_TEMPLATES`), by function: what the disk-cached
    #: specialised loops (:mod:`hosmc.specialize_cache`) generate again
    inline_templates: dict[str, str] = dataclasses.field(default_factory=dict)

    def last_error(self, function: str | None) -> str | None:
        """The text of the last exception ``function`` raised (plain-Python mode only), or None."""
        return None if function is None else self.errors.get(function)

    def clear_errors(self) -> None:
        """Forget the recorded exception texts (before a run)."""
        self.errors.clear()


#: Error counters after the fields of a packed parameter array: F, G, valid (in this order).
N_ERROR_SLOTS = 3
_SLOT = {"F": 0, "G": 1, "valid": 2}


def error_slots(n_fields: int) -> tuple[int, int, int]:
    """Indices of the F, G and valid error counters in a packed array of a plant with ``n_fields`` fields."""
    return (n_fields, n_fields + 1, n_fields + 2)


_KERNEL_CACHE: dict[tuple[Any, ...], PlantKernels] = {}

_WRAP_CFUNC = """
def {wrapped}(t, x, xd, p):
    if p.shape[0] > {last}:
        p[{slot}] += 1.0
        r = {ret}
        if r is None:  # a path of the user's returning None: its counter stays up, not the controller's
            raise TypeError("{name} returned None, not a number")
        p[{slot}] -= 1.0
        return r
    return {ret}
"""

_WRAP_TRY = """
def {wrapped}(t, x, xd, p):
    try:
        r = {ret}
    except Exception:
        if p.shape[0] > {last}:
            p[{slot}] += 1.0
        r = {fail}
    return r
"""

# the inlinable wrapper of a function that returns None on some path (numba types it Optional): None is
# the user's error, and the product by 1.0 (exact for every float) makes the value a float64 again
_WRAP_TRY_OPTIONAL = """
def {wrapped}(t, x, xd, p):
    try:
        v = {ret}
    except Exception:
        v = None
    if v is None:
        if p.shape[0] > {last}:
            p[{slot}] += 1.0
        return {fail}
    return v * 1.0
"""

_WRAP_PY = """
def {wrapped}(t, x, xd, p):
    try:
        r = {ret}
    except ArithmeticError:
        r = {fail}
    except Exception as err:
        if not (isinstance(err, ValueError) and str(err) == "math domain error"):
            if p.shape[0] > {last} and math.isfinite(x) and math.isfinite(xd):
                p[{slot}] += 1.0
                errors[{name!r}] = f"{{type(err).__name__}}: {{err}}"
        r = {fail}
    return r
"""


#: The templates of the inlinable wrappers by name (:attr:`PlantKernels.inline_templates`).
INLINE_TEMPLATES = {"try": _WRAP_TRY, "try_optional": _WRAP_TRY_OPTIONAL}


def wrapper_source(which: str, n: int, template: str, *, fn: str = "fn", nt: str = "NT", name: str = "wrapped") -> str:
    """The source of the wrapper ``name(t, x, xd, p_array)`` of the function ``which`` ("F", "G", "valid") of a
    plant with ``n`` fields: it calls the global ``fn(t, x, xd, nt(p[0], ..., p[n-1]))``. The one generator of
    the wrappers, executed here and written into the disk-cached specialised loops
    (:mod:`hosmc.specialize_cache`)."""
    args = ", ".join(f"p[{i}]" for i in range(n))
    call = f"{fn}(t, x, xd, {nt}({args}))"
    as_valid = which == "valid"
    ret = f"1.0 if {call} else 0.0" if as_valid else call if _jit.JIT_ENABLED else f"float({call})"
    return template.format(
        ret=ret, last=n + N_ERROR_SLOTS - 1, slot=n + _SLOT[which], fail="0.0" if as_valid else "math.nan",
        name=which, wrapped=name,
    )  # fmt: skip


def _wrap(
    fn: Callable[..., Any], nt: type, n: int, which: str, errors: dict[str, str], template: str
) -> Callable[..., float]:
    """Turn ``fn(t, x, xd, params)`` into ``wrapped(t, x, xd, p_array)`` for a fixed arity ``n``."""
    ns: dict[str, Any] = {"fn": fn, "NT": nt, "math": math, "errors": errors}
    exec(wrapper_source(which, n, template), ns)  # noqa: S102 - generated from field names only, never user text
    return ns["wrapped"]


def always_valid(t: float, x: float, xd: float, p: Any) -> bool:
    """The valid-region test of a plant that has none."""
    return True


_always_valid = always_valid  # its earlier name (hosmc.vector_plant)


def _trial_call(
    plant: str, which: str, call: Callable[[], Any], params: Any, p: Any, shown: Any, *, value_errors: bool = False
) -> tuple[bool, Any]:
    """Run ``call()`` (a user function on the attribute view ``p`` of ``params``) once in plain Python.

    Returns ``(True, result)``, or ``(False, None)`` when it failed at run time (a float error, the user's own
    ``raise``: reported by the run that meets it). An error of the function's form (a field that does not
    exist, a name error, a call with wrong types, an index outside an array; with ``value_errors`` also a
    ValueError other than a math domain error, such as an array of the wrong shape written) raises
    :class:`PlantFunctionError` naming ``which`` and the state ``shown``.
    """
    try:
        return True, call()
    except AttributeError as err:
        if getattr(err, "obj", None) is p and err.name:
            owner = type(params).__name__
            fields = ", ".join(f.name for f in dataclasses.fields(params))
            problem = f"reads 'p.{err.name}', which is not a field of {owner}; fields: {fields}"
            raise PlantFunctionError(plant, which, problem) from None
        raise PlantFunctionError(plant, which, f"raises AttributeError at {shown}: {err}") from None
    except (TypeError, NameError, LookupError) as err:
        raise PlantFunctionError(plant, which, f"raises {type(err).__name__} at {shown}: {err}") from None
    except ValueError as err:
        if value_errors and str(err) != "math domain error":
            raise PlantFunctionError(plant, which, f"raises ValueError at {shown}: {err}") from None
        return False, None
    except Exception:  # noqa: BLE001 - a runtime failure at this state, reported by the run that meets it
        return False, None


def valid_in_python(valid: Callable | None, params: Any, args: tuple[Any, ...]) -> bool:
    """``valid(*args, p)`` in plain Python, ``p`` the attribute view of ``params`` (their values as floats, as
    the compiled kernels see them): a plant's valid-region test at one state with nothing compiled.

    The checks before a run (a scenario's initial state, :func:`hosmc.simulate`'s, an environment's reset) use
    it, so that validating a file (``hosmc check``, ``hosmc list``) does not compile every plant it names; the
    loop makes the same test, compiled, after every step. The user's function itself runs (its Python function
    where it is a numba dispatcher). No test (``valid`` None): True. A test that raises is outside (False), as
    the compiled test returns for a state where it raises.
    """
    if valid is None:
        return True
    fn = getattr(valid, "py_func", valid)
    names = [f.name for f in dataclasses.fields(params)]
    p = _view_type(type(params))(*(float(getattr(params, k)) for k in names))
    try:
        return bool(fn(*args, p))
    except Exception:  # noqa: BLE001 - outside, as compiled
        return False


_VIEW_TYPES: dict[type, type] = {}


def _view_type(param_type: type) -> type:
    """The attribute view's namedtuple class of a parameter dataclass (one per class)."""
    nt = _VIEW_TYPES.get(param_type)
    if nt is None:
        names = [f.name for f in dataclasses.fields(param_type)]
        nt = _VIEW_TYPES[param_type] = namedtuple(f"{param_type.__name__}Tuple", names)  # noqa: PYI024
    return nt


def _check_functions(
    plant: str, fns: dict[str, Callable | None], params: Any, nt: type, sample: tuple[float, float, float]
) -> None:
    """Call each user function once in plain Python at ``sample = (t, x, x_dot)``; name what cannot work.

    Catches before compilation what numba would report as a long typing error: a field that does not
    exist, a name error, a call with wrong types, a return value that is not a number. An exception of
    another kind (a float error, the user's own ``raise``) is not an error of the function's form: it is
    reported by the run that meets it (status ``user_error`` or ``diverged``).
    """
    names = [f.name for f in dataclasses.fields(params)]
    p = nt(*(float(getattr(params, k)) for k in names))
    t, x, xd = sample
    for which, fn in fns.items():
        if fn is None:
            continue
        ran, r = _trial_call(plant, which, lambda fn=fn: fn(t, x, xd, p), params, p, sample)
        if not ran:
            continue
        if which == "valid":
            ok = isinstance(r, bool | np.bool_ | numbers.Real)
        else:
            ok = isinstance(r, numbers.Real) and not isinstance(r, bool | np.bool_)
        if not ok:
            what = "a bool" if which == "valid" else "a real number"
            raise PlantFunctionError(plant, which, f"must return {what}, got {type(r).__name__}")


def _compile_kernels(
    name: str, F: Callable, G: Callable, valid: Callable | None, params: Any,
    sample: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> PlantKernels:  # fmt: skip
    param_type = type(params)
    key = (F, G, valid, param_type)
    hit = _KERNEL_CACHE.get(key)
    if hit is not None:
        return hit
    names = [f.name for f in dataclasses.fields(param_type)]
    nt = namedtuple(f"{param_type.__name__}Tuple", names)  # noqa: PYI024
    _check_functions(name, {"F": F, "G": G, "valid": valid}, params, nt, sample)
    valid_fn = valid if valid is not None else always_valid
    n = len(names)
    errors: dict[str, str] = {}
    built: dict[str, tuple[Any, Any]] = {}
    templates: dict[str, str] = {}
    for which, fn in (("F", F), ("G", G), ("valid", valid_fn)):
        try:
            if _jit.JIT_ENABLED:
                # indices checked as plain Python does: a read past a table of the user's is an IndexError
                # (status user_error), not garbage; a function that indexes nothing compiles as before
                fj = _jit.njit(fn, cache=False, boundscheck=True)
                cf = _jit.cfunc(_jit.PLANT_FN_SIG, _wrap(fj, nt, n, which, errors, _WRAP_CFUNC), cache=False)
                # compiled when a specialised loop first needs it (the cfunc above has checked fn compiles)
                optional = any(isinstance(sig.return_type, numba.types.Optional) for sig in fj.nopython_signatures)
                templates[which] = "try_optional" if optional and which != "valid" else "try"
                inl = _jit.njit(_wrap(fj, nt, n, which, errors, INLINE_TEMPLATES[templates[which]]), cache=False)
            else:
                cf = inl = _wrap(fn, nt, n, which, errors, _WRAP_PY)
        except Exception as err:
            if not _is_numba_error(err):
                raise
            msg = short_repr(" ".join(str(err).split()), 240)[1:-1]
            raise PlantFunctionError(name, which, f"cannot be compiled by numba: {msg}") from None
        built[which] = (cf, inl)
    kern = PlantKernels(
        F=built["F"][0], G=built["G"][0], valid=built["valid"][0],
        F_inline=built["F"][1], G_inline=built["G"][1], valid_inline=built["valid"][1], errors=errors,
        inline_templates=templates,
    )  # fmt: skip
    _KERNEL_CACHE[key] = kern
    return kern


def _is_numba_error(err: BaseException) -> bool:
    try:
        from numba.core.errors import NumbaError
    except ImportError:  # pragma: no cover - numba is a dependency
        return False
    return isinstance(err, NumbaError)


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
        return self.compile()

    def check(self, t: float = 0.0, x: float = 0.0, x_dot: float = 0.0) -> None:
        """Call F, G and valid once in plain Python at the state ``(t, x, x_dot)`` (true parameters) and raise
        :class:`PlantFunctionError` naming what cannot work: a missing field, a name error, an index outside a
        table, a return value that is not a number. Nothing is compiled (registration calls it)."""
        names = [f.name for f in dataclasses.fields(self.params)]
        nt = namedtuple(f"{type(self.params).__name__}Tuple", names)  # noqa: PYI024
        _check_functions(self.name, {"F": self.F, "G": self.G, "valid": self.valid}, self.params, nt, (t, x, x_dot))

    def compile(self, t: float = 0.0, x: float = 0.0, x_dot: float = 0.0) -> PlantKernels:
        """The compiled kernels; before the first compilation, check F, G and valid once in plain Python
        at the state ``(t, x, x_dot)`` and raise :class:`PlantFunctionError` naming what cannot work."""
        return _compile_kernels(self.name, self.F, self.G, self.valid, self.params, (t, x, x_dot))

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
        """The plant's valid-region test at one state (true parameters), in plain Python
        (:func:`valid_in_python`: nothing is compiled)."""
        return valid_in_python(self.valid, self.params, (float(t), float(x), float(x_dot)))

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
