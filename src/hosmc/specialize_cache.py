"""Specialised loops cached on disk: the loop compiled for one plant and one controller, loaded as machine code
by every later process.

A specialised loop inlines the plant's ``F``, ``G`` and ``valid`` and the controller's step into the loop body
(:func:`hosmc.simulator.run_setup`). numba cannot cache a function that takes other jitted functions as
arguments (their type is no stable key across processes), so each specialisation is written as a small
Python module of its own into the cache directory (:func:`hosmc._jit.cache_dir`, whose name is hosmc's code
fingerprint). The module imports the user's functions by module name and qualified name, generates the plant
wrappers from the same templates as :mod:`hosmc.plant` (:func:`hosmc.plant.wrapper_source`) and defines cached
entry points that call the loop body with those functions as globals. numba caches the entry points in the
module's file; the next process imports the file and loads machine code.

The file is named by a key (SHA-256) of:

* hosmc's code (the cache directory), the Python and numba versions, ``NUMBA_BOUNDSCHECK``;
* the kind of module (plant functions, or loop) and the names of the plant's parameter fields;
* for every user function involved (``F``, ``G``, ``valid``; the controller's kernel, its generated step and
  the class's fields): its module and qualified name and a digest of what numba freezes when it compiles
  it: the bytecode, constants and names of the function and of every function, numba dispatcher and class it
  reads as a global (transitively), and the values of the global constants it reads (numbers, strings,
  tuples, NumPy arrays and scalars), also through an imported module (``helpers.K``).

So a user plant whose code or constants change gets a new key and is compiled again; it is never run stale.

Plants with several axes (:mod:`hosmc.vector_plant`) have modules of their own, keyed the same way by the
plant's functions (``F``, ``G`` or ``M``, ``h``, ``B``, and ``valid``), its parameter dataclass, ``n`` and
``m``: the plant's kernels rebuilt from the functions by name (:func:`vector_plant_module`), the loop of the
law's kind (per channel, multivariable or underactuated, :data:`VECTOR_LAWS`) with its batch kernels
(:func:`vector_loop_module`), and the step of :class:`hosmc.vector_realtime.VectorRealtimeController` per
buffer layout (:func:`vector_realtime_step`). A plant class of its own (deriving from
:class:`~hosmc.vector_plant.VectorPlant`, whose methods are not keyed) and a parameter dataclass another
process cannot import are not cached.

Not tracked (documented limits): a global constant reassigned in the running process after its first
specialised run there (the process keeps the machine code it compiled, as numba itself does); attributes read
through an object that is not a module, a class or a constant.

Where a function cannot be found again by import in another process (a lambda, a function defined in an
interactive session, inside another function, by ``exec``, or with closure cells), nothing is cached:
:func:`plant_module` and :func:`loop_module` return None and the caller runs the first-class loop (compiled
once, cached on disk, the same bits).

Files are written atomically (a temporary file, then a rename) with a fixed modification time, so that
processes generating the same module at once (a parallel test run, workers of a study) never read a partial
file and agree on numba's source stamp.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import importlib.util
import os
import sys
import threading
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np

from . import _jit
from .plant import INLINE_TEMPLATES, Plant, always_valid, wrapper_source

__all__ = [
    "NotCacheableError", "plant_module", "loop_module", "locate", "digest", "resolve", "controller_step",
    "vector_plant_module", "vector_loop_module", "vector_realtime_step", "vector_kernels", "VECTOR_LAWS",
]  # fmt: skip

#: Subdirectory of :func:`hosmc._jit.cache_dir` holding the generated modules.
SUBDIR = "specialized"
#: Modification time of every generated file [ns since the epoch]: fixed, so that two processes writing the
#: same module give numba the same source stamp.
_STAMP_NS = 1_000_000_000 * 10**9

_lock = threading.RLock()
#: Modules (or None: not cacheable) by the identity of the functions they were generated for, per process.
_PLANTS: dict[tuple[Any, ...], Any] = {}
_LOOPS: dict[tuple[Any, ...], Any] = {}


class NotCacheableError(Exception):
    """A function that another process cannot import again; the message says which and why."""


# -- locating and digesting user code ---------------------------------------------------------------------


def resolve(module: str, qualname: str) -> Any:
    """The object ``qualname`` (dotted) of module ``module``, importing the module if needed."""
    obj: Any = sys.modules.get(module) or importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


def locate(obj: Any) -> tuple[str, str]:
    """``(module, qualname)`` by which ``obj`` (a function, a numba dispatcher or a class) is imported again in
    another process; :class:`NotCacheableError` when it cannot be."""
    py = getattr(obj, "py_func", obj)
    mod, qual = getattr(py, "__module__", None), getattr(py, "__qualname__", None)
    what = getattr(py, "__name__", repr(obj))
    if not isinstance(mod, str) or not isinstance(qual, str) or "<" in qual:
        raise NotCacheableError(f"{what}: a lambda or a function defined inside another function")
    m = sys.modules.get(mod)
    path = getattr(m, "__file__", None)
    if m is None or not path or not os.path.isfile(path):
        raise NotCacheableError(f"{what}: module {mod!r} has no source file (an interactive session)")
    if isinstance(py, types.FunctionType):
        if py.__closure__:
            raise NotCacheableError(f"{what}: a closure (its cell variables are not importable)")
        if os.path.realpath(py.__code__.co_filename) != os.path.realpath(path):
            raise NotCacheableError(f"{what}: its code does not come from {path} (exec'd or generated)")
    try:
        found = resolve(mod, qual)
    except (ImportError, AttributeError):
        found = None
    if found is not obj:
        raise NotCacheableError(f"{what}: {mod}.{qual} is not this object")
    return mod, qual


_SIMPLE = (type(None), bool, int, float, complex, str, bytes)


def _value(v: Any, h: Any, seen: set[int], names: tuple[str, ...] = ()) -> None:
    """Feed what numba freezes of the global value ``v`` into the hash ``h``."""
    if isinstance(v, _SIMPLE):
        h.update(f"{type(v).__name__}:{v!r};".encode())
    elif isinstance(v, tuple):
        h.update(f"tuple{len(v)}:{type(v).__qualname__}(".encode())
        for e in v:
            _value(e, h, seen)
        h.update(b")")
    elif isinstance(v, np.ndarray):
        h.update(f"array:{v.dtype.str}:{v.shape};".encode() + np.ascontiguousarray(v).tobytes())
    elif isinstance(v, np.generic):
        h.update(f"np:{v.dtype.str}:{v!r};".encode())
    elif isinstance(v, types.FunctionType) or hasattr(v, "py_func"):
        _function(getattr(v, "py_func", v), h, seen, getattr(v, "targetoptions", None))
    elif isinstance(v, types.ModuleType):
        # attribute reads through a module (helpers.K, math.cos): the names the code uses
        h.update(f"module:{v.__name__};".encode())
        key = id(v), names
        if key in seen:
            return
        seen.add(key)  # type: ignore[arg-type]
        for n in names:
            if n in vars(v):
                h.update(f"{n}=".encode())
                _value(vars(v)[n], h, seen)
    elif isinstance(v, type):
        h.update(f"class:{v.__module__}.{v.__qualname__};".encode())
        if dataclasses.is_dataclass(v):
            h.update(repr([f.name for f in dataclasses.fields(v)]).encode())
        if hasattr(v, "_fields"):
            h.update(repr(v._fields).encode())
    elif isinstance(v, (types.BuiltinFunctionType, np.ufunc)):
        h.update(f"builtin:{getattr(v, '__module__', '')}.{getattr(v, '__qualname__', v.__name__)};".encode())
    else:
        text = repr(v)
        if " at 0x" in text:  # an object numba cannot freeze anyway: its repr would change in every process
            raise NotCacheableError(f"global {text} cannot be keyed")
        h.update(f"{type(v).__qualname__}:{text};".encode())


def _code(co: types.CodeType, h: Any, seen: set[int], glb: dict[str, Any]) -> None:
    h.update(co.co_code)
    h.update(repr((co.co_argcount, co.co_kwonlyargcount, co.co_varnames, co.co_names, co.co_freevars)).encode())
    for c in co.co_consts:
        if isinstance(c, types.CodeType):
            _code(c, h, seen, glb)
        elif isinstance(c, frozenset):  # its order follows string hashing, which changes with every process
            h.update(repr(sorted(map(repr, c))).encode())
        else:
            h.update(f"{type(c).__name__}:{c!r};".encode())
    for n in co.co_names:
        if n in glb:
            h.update(f"global {n}=".encode())
            _value(glb[n], h, seen, co.co_names)


def _function(fn: types.FunctionType, h: Any, seen: set[int], options: Any = None) -> None:
    h.update(f"function:{fn.__module__}.{fn.__qualname__}:{options!r};".encode())
    if id(fn) in seen:
        return
    seen.add(id(fn))
    _code(fn.__code__, h, seen, fn.__globals__)
    for cell in fn.__closure__ or ():  # a helper's closure: numba freezes the cells' values
        _value(cell.cell_contents, h, seen)


def digest(*objs: Any) -> str:
    """SHA-256 (hex) of what numba freezes when it compiles the functions ``objs`` (see the module docstring)."""
    h = hashlib.sha256()
    seen: set[int] = set()
    for o in objs:
        _value(o, h, seen)
    return h.hexdigest()


def _key(*parts: Any) -> str:
    h = hashlib.sha256()
    h.update(repr((sys.version, numba.__version__, np.__version__, bool(numba.config.BOUNDSCHECK))).encode())
    for p in parts:
        h.update(repr(p).encode() + b"\0")
    return h.hexdigest()[:32]


# -- generated modules ------------------------------------------------------------------------------------


def _directory() -> Path | None:
    base = _jit.cache_dir()
    if base is None:
        return None
    d = base / SUBDIR
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return d


def _write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` unless it exists: a temporary file, then a rename (atomic)."""
    if path.exists():
        return
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    tmp.write_text(text)
    os.utime(tmp, ns=(_STAMP_NS, _STAMP_NS))
    os.replace(tmp, path)


def _import(path: Path, name: str) -> Any:
    """The generated module ``name`` at ``path``, imported once per process."""
    mod = sys.modules.get(name)
    if mod is not None:
        return mod
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[name]
        raise
    return mod


def _import_or_none(path: Path, name: str) -> Any:
    # a user module found here by its name but not importable as such (its directory left sys.path, or its
    # object renamed since): no specialisation, the first-class loop runs
    try:
        return _import(path, name)
    except (ImportError, AttributeError):
        return None


def _generated(prefix: str, key: str, source: Callable[[], str]) -> Any:
    """The generated module ``{prefix}_{key}`` of this code's cache directory: written from ``source()`` when
    it does not exist yet (:func:`_write`), then imported (None where it cannot be imported again)."""
    d = _directory()
    if d is None:
        return None
    name = f"{prefix}_{key}"
    path = d / f"{name}.py"
    if not path.exists():
        _write(path, source())
    return _import_or_none(path, name)


def load(name: str) -> Any:
    """The generated module ``name`` of this code's cache directory (generated modules import each other so)."""
    d = _directory()
    assert d is not None
    return _import(d / f"{name}.py", name)


_PLANT_SRC = '''"""Generated by hosmc.specialize_cache: the wrappers of plant {plant!r}'s functions. Do not edit."""
import math
from collections import namedtuple

from hosmc import specialize_cache as _sc
from hosmc._jit import njit as _njit

NT = namedtuple({nt_name!r}, {fields!r})
{functions}

@_njit
def valid_at(t, x, xd, p):
    return valid_w(t, x, xd, p)
'''

_PLANT_FN_SRC = '''
{which}_user = _sc.resolve({module!r}, {qualname!r})
{which}_fn = _njit({which}_user, cache=False, boundscheck=True)
{wrapper}
{which}_w = _njit({which}_w, cache=False)
'''


def _plant_key(plant: Plant) -> tuple[str, list[tuple[str, Callable[..., Any], tuple[str, str]]]]:
    fns = [("F", plant.F), ("G", plant.G), ("valid", plant.valid if plant.valid is not None else always_valid)]
    located = [(w, f, locate(f)) for w, f in fns]
    fields = [f.name for f in dataclasses.fields(plant.params)]
    key = _key("plant", fields, type(plant.params).__name__, [(w, loc, digest(f)) for w, f, loc in located])
    return key, located


def plant_module(plant: Plant, sample: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Any:
    """The generated module of ``plant``'s functions (``F_w``, ``G_w``, ``valid_w``: the inlinable wrappers of
    :mod:`hosmc.plant`; ``valid_at``, cached), generated at the first use of this code; None when they cannot be
    cached (see the module docstring) or nothing is compiled (``HOSMC_DISABLE_JIT=1``).

    The first generation checks and compiles the plant's functions (:meth:`hosmc.plant.Plant.compile` at the
    state ``sample``), so a function that cannot work raises its :class:`hosmc.plant.PlantFunctionError` here.
    """
    if not _jit.JIT_ENABLED:
        return None
    ident = (plant.F, plant.G, plant.valid, type(plant.params))
    with _lock:
        if ident in _PLANTS:
            return _PLANTS[ident]
        mod = None
        try:
            key, located = _plant_key(plant)
        except NotCacheableError:
            key = None

        def source() -> str:
            templates = plant.compile(*sample).inline_templates  # checks the functions, gives the templates
            fields = [f.name for f in dataclasses.fields(plant.params)]
            parts = [
                _PLANT_FN_SRC.format(
                    which=w, module=loc[0], qualname=loc[1],
                    wrapper=wrapper_source(w, len(fields), INLINE_TEMPLATES[templates[w]], fn=f"{w}_fn",
                                           name=f"{w}_w"),
                )
                for w, _, loc in located
            ]  # fmt: skip
            return _PLANT_SRC.format(plant=plant.name, nt_name=f"{type(plant.params).__name__}Tuple", fields=fields,
                                     functions="".join(parts))  # fmt: skip

        if key is not None:
            mod = _generated("hosmc_plant", key, source)
        _PLANTS[ident] = mod
        return mod


def controller_step(module: str, qualname: str) -> Any:
    """The jitted step of the controller class ``module.qualname`` (:func:`hosmc.controllers.njit_step_of`)."""
    from .controllers import njit_step_of

    return njit_step_of(resolve(module, qualname))


def _controller_key(cls: type) -> tuple[str, str, str]:
    from .controllers.base import kernel_function

    loc = locate(cls)
    step = cls.step  # its own (or inherited) step, or the one generated from the kernel
    source = getattr(step, "__hosmc_source__", None)
    code = digest(step) if source is None else digest(kernel_function(cls), source)
    return loc[0], loc[1], digest(cls) + code


_LOOP_SRC = '''"""Generated by hosmc.specialize_cache: the loop of plant {plant!r}, controller {ctrl!r}. Do not edit."""
from hosmc import specialize_cache as _sc
from hosmc._jit import njit as _njit
from hosmc.batch import _batch_parallel, _batch_serial
from hosmc.simulator import closed_loop_specialized as _closed_loop

_plant = _sc.load({plant_module!r})
F, G, valid = _plant.F_w, _plant.G_w, _plant.valid_w
ctrl = _sc.controller_step({module!r}, {qualname!r})


@_njit
def run(inp, tr):
    return _closed_loop(F, G, valid, ctrl, inp, tr)


@_njit(nogil=True, parallel=True)
def batch_parallel(g, keep, TR, TREF, TINFO, TFIN, WT, WE, WORK, out_status, out_nrec, out_f, out_m):
    _batch_parallel(F, G, valid, ctrl, g, keep, TR, TREF, TINFO, TFIN, WT, WE, WORK, out_status, out_nrec, out_f,
                    out_m)


@_njit(nogil=True)
def batch_serial(g, keep, TR, TREF, TINFO, TFIN, WT, WE, WORK, out_status, out_nrec, out_f, out_m):
    _batch_serial(F, G, valid, ctrl, g, keep, TR, TREF, TINFO, TFIN, WT, WE, WORK, out_status, out_nrec, out_f,
                  out_m)
'''


def loop_module(plant: Plant, cls: type) -> Any:
    """The generated module of the loop specialised to ``plant`` and the controller class ``cls``: ``run(inp,
    tr)`` (:func:`hosmc.simulator.run_setup`), ``batch_parallel`` and ``batch_serial`` (:func:`hosmc.batch.run_batch`),
    each compiled at its first call with this code and loaded from disk afterwards. None when the plant's
    functions or the controller cannot be cached (the caller then runs the first-class loop)."""
    pm = plant_module(plant)
    if pm is None:
        return None
    ident = (plant.F, plant.G, plant.valid, type(plant.params), cls)
    with _lock:
        if ident in _LOOPS:
            return _LOOPS[ident]
        mod = None
        try:
            module, qualname, code = _controller_key(cls)
        except NotCacheableError:
            module = None
        if module is not None:
            mod = _generated("hosmc_loop", _key("loop", pm.__name__, module, qualname, code), lambda: _LOOP_SRC.format(
                plant=plant.name, ctrl=cls.__name__, plant_module=pm.__name__, module=module, qualname=qualname))
        _LOOPS[ident] = mod
        return mod


_RT_SRC = '''"""Generated by hosmc.specialize_cache: the real-time step of plant {plant!r}, controller {ctrl!r}, buffer
layout {layout}. Do not edit."""
from hosmc import specialize_cache as _sc
from hosmc._jit import njit as _njit
from hosmc.realtime import RT_SIG, rt_body_inline as _rt_body

_loop = _sc.load({loop_module!r})
F, G, ctrl = _loop.F, _loop.G, _loop.ctrl


@_njit
def step(buf, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, u_prev):
    return _rt_body(ctrl, F, G, {offsets}, buf, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, u_prev)


step.compile(RT_SIG)  # eagerly (loaded from disk after the first time): the first real step pays nothing
'''


def realtime_step(plant: Plant, cls: type, layout: tuple[int, ...]) -> Any:
    """The compiled step of :class:`hosmc.realtime.RealtimeController` for ``plant``, the controller class
    ``cls`` and the buffer ``layout`` (six ends), compiled once per version of the code and loaded from disk
    afterwards; None where the loop cannot be cached (:func:`loop_module`)."""
    lm = loop_module(plant, cls)
    if lm is None:
        return None
    with _lock:
        mod = _generated("hosmc_rt", _key("realtime", lm.__name__, tuple(layout)), lambda: _RT_SRC.format(
            plant=plant.name, ctrl=cls.__name__, layout=tuple(layout), loop_module=lm.__name__,
            offsets=", ".join(map(str, layout))))
        return None if mod is None else mod.step


# -- plants with several axes -----------------------------------------------------------------------------
#: Per kind of law on a plant with several axes (:func:`hosmc.vector_loop.law_kind`): the module of its
#: specialised loop, that loop, the law's step as the loop inlines it (by class), and the module of the
#: specialised batch kernels (``batch_parallel_specialized``, ``batch_serial_specialized``).
VECTOR_LAWS = {
    "channels": ("hosmc.vector_loop", "vector_loop_specialized", "njit_step_of", "hosmc.vector_batch"),
    "multivariable": ("hosmc.joint_loop", "joint_loop_specialized", "mv_njit_step_of", "hosmc.joint_batch"),
    "underactuated": ("hosmc.underactuated_loop", "underactuated_loop_specialized", "ua_njit_step_of",
                      "hosmc.underactuated_loop"),
}  # fmt: skip

_VPLANTS: dict[tuple[Any, ...], Any] = {}
_VLOOPS: dict[tuple[Any, ...], Any] = {}


def _own_names(fn: Any, module: str, seen: set[int]) -> None:
    """Give the functions a vector plant's kernel is built of (hosmc.vector_plant's closures, the generated field
    view) the generated module ``module`` as theirs, through the closures that hold them.

    numba names a compiled function by its module, qualified name, argument types and a counter of the process
    that compiled it; a cached entry point carries its callees under those names. The kernels of two plants are
    the same closures of :mod:`hosmc.vector_plant` with the same argument types, so two cached loops compiled in
    two processes could carry two different kernels under one name, and a process loading both would link one
    plant's kernel into the other's loop. Named after the module of their plant's key, they cannot."""
    py = getattr(fn, "py_func", fn)
    if not isinstance(py, types.FunctionType) or id(py) in seen:
        return
    seen.add(id(py))
    if py.__module__ in (None, "hosmc.vector_plant"):
        py.__module__ = module
        for cell in py.__closure__ or ():
            _own_names(cell.cell_contents, module, seen)


def vector_kernels(plant_class: tuple[str, str], params_class: tuple[str, str], functions: dict[str, Any], n: int,
                   m: int, module: str) -> Any:  # fmt: skip
    """The kernels (:class:`hosmc.vector_plant.VectorPlantKernels`) of a plant with several axes, built in the
    generated module ``module`` from names only: the plant class, the parameter dataclass and the user's
    functions (``{attribute: (module, qualname) or None}``), each imported again. Nothing is compiled here (the
    functions compiled when the module was generated; numba compiles them where a loop first uses them); their
    compiled names are the module's (:func:`_own_names`)."""
    cls = resolve(*plant_class)
    pcls = resolve(*params_class)
    params = object.__new__(pcls)  # a stand-in of the field layout: only the fields' names are read
    for f in dataclasses.fields(pcls):
        object.__setattr__(params, f.name, 0.0)
    shell = object.__new__(cls)
    shell.__dict__.update(name=plant_class[1], n=n, m=m, params=params,
                          **{w: None if loc is None else resolve(*loc) for w, loc in functions.items()})  # fmt: skip
    kern = shell.compile(check=False)
    seen: set[int] = set()
    for fn in (kern.dynamics, kern.valid):
        _own_names(fn, module, seen)
    return kern


_VPLANT_SRC = '''"""Generated by hosmc.specialize_cache: the kernels of plant {plant!r} ({n} axes, {m} inputs).
Do not edit."""
from hosmc import specialize_cache as _sc
from hosmc._jit import njit as _njit

kernels = _sc.vector_kernels({plant_class!r}, {params_class!r}, {functions!r}, {n}, {m}, __name__)
dynamics, valid = kernels.dynamics, kernels.valid


@_njit
def valid_at(t, q, q_dot, p):
    return valid(t, q, q_dot, p)
'''


def _vector_plant_key(plant: Any) -> tuple[str, dict[str, tuple[str, str] | None], tuple[str, str], tuple[str, str]]:
    fns = {w: spec[0] for w, spec in plant._functions().items()}
    located = {w: None if f is None else locate(f) for w, f in fns.items()}
    plant_class = locate(type(plant))
    params_class = locate(type(plant.params))
    code = [(w, located[w], None if f is None else digest(f)) for w, f in fns.items()]
    key = _key("vector plant", plant_class, params_class, digest(type(plant.params)), plant.n, plant.m, code)
    return key, located, plant_class, params_class


def vector_plant_module(plant: Any) -> Any:
    """The generated module of the kernels of ``plant``, a :class:`hosmc.vector_plant.VectorPlant` or
    :class:`~hosmc.vector_plant.LagrangianPlant` (``dynamics``, ``valid``: the kernels of
    :meth:`~hosmc.vector_plant.VectorPlant.compile`; ``valid_at``, cached); None where they cannot be cached
    (the rules of :func:`plant_module`; a parameter dataclass another process cannot import; a plant class of
    its own) or nothing is compiled. Its first generation compiles the plant's kernels (:meth:`~hosmc.
    vector_plant.VectorPlant.compile`: a function numba cannot compile raises its error here)."""
    from .vector_plant import LagrangianPlant, VectorPlant

    # a plant class of its own (its methods are not keyed) or a stand-in for one: nothing cached, nothing kept
    if not _jit.JIT_ENABLED or type(plant) not in (VectorPlant, LagrangianPlant):
        return None
    ident = plant._kernel_key()
    with _lock:
        if ident in _VPLANTS:
            return _VPLANTS[ident]
        mod = None
        try:
            key, located, plant_class, params_class = _vector_plant_key(plant)
        except NotCacheableError:
            key = None

        def source() -> str:
            plant.compile()  # checks and compiles the functions: a file exists only for code that compiles
            return _VPLANT_SRC.format(plant=plant.name, n=plant.n, m=plant.m, plant_class=plant_class,
                                      params_class=params_class, functions=located)  # fmt: skip

        if key is not None:
            mod = _generated("hosmc_vplant", key, source)
        _VPLANTS[ident] = mod
        return mod


def _vector_controller_key(cls: type, kind: str) -> tuple[str, str, str]:
    """``(module, qualname, digest)`` of a law on a plant with several axes: the per-channel laws as the scalar
    ones (:func:`_controller_key`), the others by their counted step (whose globals reach the law's kernel)."""
    if kind == "channels":
        return _controller_key(cls)
    from .controllers.multivariable import counted_mv_step
    from .controllers.underactuated import counted_ua_step

    loc = locate(cls)
    step = counted_mv_step(cls) if kind == "multivariable" else counted_ua_step(cls)
    return loc[0], loc[1], digest(cls) + digest(step)


_VLOOP_SRC = '''"""Generated by hosmc.specialize_cache: the loop of plant {plant!r} (several axes), law {ctrl!r}
({kind}). Do not edit."""
from hosmc import specialize_cache as _sc
from hosmc._jit import njit as _njit
from hosmc.vector_loop import sized_loop as _sized
from {loop_module} import {loop} as _loop, {step_of} as _step_of
from {batch_module} import batch_parallel_specialized as _parallel, batch_serial_specialized as _serial

_plant = _sc.load({plant_module!r})
dyn, valid = _plant.dynamics, _plant.valid
ctrl = _step_of(_sc.resolve({module!r}, {qualname!r}))
# the single run's loop with the sizes of this plant and law as constants ({n} axes, {m} inputs, {n_info} signals)
loop = _sized(_loop, {n}, {m}, {n_info})


@_njit
def run(inp, tr):
    return loop(dyn, valid, ctrl, inp, tr)


@_njit(nogil=True, parallel=True)
def batch_parallel(args):
    _parallel(dyn, valid, ctrl, args)


@_njit(nogil=True)
def batch_serial(args):
    _serial(dyn, valid, ctrl, args)
'''


def vector_loop_module(plant: Any, cls: type, kind: str) -> Any:
    """The generated module of the loop of a plant with several axes specialised to ``plant`` and the law
    class ``cls`` of kind ``kind`` (:data:`VECTOR_LAWS`): ``run(inp, tr)`` (:func:`hosmc.vector_loop.run_vector`;
    its loop, ``loop``, has the plant's ``n``, ``m`` and the law's signal count as constants,
    :func:`hosmc.vector_loop.sized_loop`),
    ``batch_parallel`` and ``batch_serial`` (:func:`hosmc.vector_batch.run_vector_batch`, the kernels' argument
    after ``dyn, valid, ctrl``), each compiled at its first call with this code and loaded from disk afterwards.
    None where the plant or the law cannot be cached (the caller runs the first-class loop)."""
    pm = vector_plant_module(plant)
    if pm is None:
        return None
    ident = (plant._kernel_key(), cls, kind)
    with _lock:
        if ident in _VLOOPS:
            return _VLOOPS[ident]
        mod = None
        try:
            module, qualname, code = _vector_controller_key(cls, kind)
        except NotCacheableError:
            module = None
        if module is not None:
            loop_module, loop, step_of, batch_module = VECTOR_LAWS[kind]
            sizes = {"n": int(plant.n), "m": int(plant.m), "n_info": len(cls.INFO_NAMES)}
            mod = _generated("hosmc_vloop", _key("vector loop", kind, pm.__name__, module, qualname, code, sizes),
                             lambda: _VLOOP_SRC.format(
                                 plant=plant.name, ctrl=cls.__name__, kind=kind, loop_module=loop_module, loop=loop,
                                 step_of=step_of, batch_module=batch_module, plant_module=pm.__name__, module=module,
                                 qualname=qualname, **sizes))  # fmt: skip
        _VLOOPS[ident] = mod
        return mod


_VRT_SRC = '''"""Generated by hosmc.specialize_cache: the real-time step of plant {plant!r} (several axes), law
{ctrl!r}, buffer layout {layout}. Do not edit."""
from hosmc import specialize_cache as _sc
from hosmc._jit import njit as _njit
from hosmc.vector_realtime import RT_SIG, rt_body_of as _body_of

_loop = _sc.load({loop_module!r})
dyn = _loop.dyn
_body, ctrl = _body_of(_sc.resolve({module!r}, {qualname!r}))


@_njit
def step(buf, t, dt, q, q_dot, r0, r1, r2, u_prev):
    return _body(dyn, ctrl, {layout}, buf, t, dt, q, q_dot, r0, r1, r2, u_prev)


step.compile(RT_SIG)  # eagerly (loaded from disk after the first time): the first real step pays nothing
'''


def vector_realtime_step(plant: Any, cls: type, kind: str, layout: tuple[int, ...]) -> Any:
    """The compiled step of :class:`hosmc.vector_realtime.VectorRealtimeController` for ``plant``, the law class
    ``cls`` of kind ``kind`` and the buffer ``layout`` (the sizes and ends of
    :func:`hosmc.vector_realtime.rt_body`), compiled once per version of the code and loaded from disk
    afterwards; None where the loop cannot be cached (:func:`vector_loop_module`)."""
    lm = vector_loop_module(plant, cls, kind)
    if lm is None:
        return None
    loc = locate(cls)
    with _lock:
        mod = _generated("hosmc_vrt", _key("vector realtime", lm.__name__, tuple(layout)), lambda: _VRT_SRC.format(
            plant=plant.name, ctrl=cls.__name__, layout=tuple(layout), loop_module=lm.__name__, module=loc[0],
            qualname=loc[1]))  # fmt: skip
        return None if mod is None else mod.step
