"""One switch between compiled (numba) and plain-Python execution of the same step math.

Every kernel in hosmc is a plain Python function. At import time it is compiled with numba unless
``HOSMC_DISABLE_JIT=1`` (or numba's own ``NUMBA_DISABLE_JIT=1``) is set, in which case the very same
function runs as Python. Nothing is written twice, so the two paths can be compared bit for bit.

Plant functions and controller steps enter the first-class loop as numba first-class functions (``cfunc``
objects of a fixed signature). That loop is compiled once, cached on disk, and reused for every plant and
controller, including user-defined ones: a new plant compiles only its own small functions, never the loop
again. The default loop is specialised to one plant and controller instead and cached per pair
(:mod:`hosmc.specialize_cache`, which writes its generated modules under :func:`cache_dir`).

The disk cache follows the code (:func:`cache_dir`). numba's own cache checks only the source file of the
function it compiles, not the modules whose functions it calls (and inlines): after an edit of
``signals.py`` the loop would run the old ``reference_eval``. Every function compiled here is cached under
a directory named by :func:`hosmc._version.code_fingerprint`, so an edit anywhere in the package starts an
empty cache and nothing stale can ever be loaded.
"""

from __future__ import annotations

import contextlib
import functools
import os
import shutil
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numba
from numba import types
from numba.core import caching, sigutils
from numba.core.ccallback import CFunc

from ._version import code_fingerprint

__all__ = [
    "JIT_ENABLED", "njit", "cfunc", "PLANT_FN_SIG", "CTRL_STEP_SIG", "capture_cfunc_errors", "CfuncErrors",
    "cache_dir",
]  # fmt: skip


def _env_flag(name: str) -> bool:
    return os.environ.get(name, "").strip() not in ("", "0", "false", "False")


#: True when kernels are compiled; False under HOSMC_DISABLE_JIT=1 or NUMBA_DISABLE_JIT=1.
JIT_ENABLED: bool = not (_env_flag("HOSMC_DISABLE_JIT") or bool(numba.config.DISABLE_JIT))

#: Signature of a plant function F, G or the valid-region test: ``f(t, x, x_dot, p) -> float``,
#: ``p`` the plant's primary parameters packed as a float64 array in dataclass field order.
PLANT_FN_SIG = types.float64(types.float64, types.float64, types.float64, types.float64[::1])

#: Signature of a controller step kernel, see :mod:`hosmc.controllers.base`.
CTRL_STEP_SIG = types.float64(
    types.float64[::1],  # controller parameters
    types.float64[::1],  # controller state, updated in place
    types.float64,  # t [s]
    types.float64,  # dt = Ts [s]
    types.float64,  # measured x
    types.float64,  # measured x'
    types.float64,  # x_d
    types.float64,  # x_d'
    types.float64,  # x_d''
    types.float64,  # F_n at the measured state
    types.float64,  # G_n at the measured state
    types.float64,  # u_prev: the actuator limiter's output over the previous sample
    types.float64[::1],  # info signals, written
)


#: IEEE arithmetic in compiled code: ``x / 0`` gives inf or NaN, which the loop reports as ``diverged``.
#: (numba's default "python" model raises, and an exception raised inside a first-class function is
#: printed and swallowed, which would hide the failure.) In plain-Python mode the same division raises
#: ZeroDivisionError, with a traceback to the line: that mode is for debugging.
ERROR_MODEL = "numpy"


# -- a disk cache keyed by the code ---------------------------------------------------------------------
#: Name of a cache directory: the first hex digits of the code fingerprint.
_CACHE_PREFIX = "numba-"
#: Cache directories of earlier code not used for this long are removed when a new one is made [s].
_CACHE_KEEP_S = 3600.0


def _writable_dir(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError:
        return False
    return True


def _prune(parent: Path, keep: Path) -> None:
    """Remove the cache directories of earlier code in ``parent`` that no process has used for an hour.

    A process still running earlier code whose directory is removed only recompiles what it has not yet
    loaded (numba recreates the directory before it saves).
    """
    now = time.time()
    for old in parent.glob(_CACHE_PREFIX + "*"):
        try:
            if old != keep and old.is_dir() and now - old.stat().st_mtime > _CACHE_KEEP_S:
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            continue


@functools.cache
def cache_dir() -> Path | None:
    """The directory of hosmc's compiled cache in this process: ``numba-<fingerprint>`` under a base
    (``-boundscheck`` appended under ``NUMBA_BOUNDSCHECK=1``).

    The base is ``$NUMBA_CACHE_DIR/hosmc`` if numba's cache directory is set, else the package's own
    ``__pycache__``, else (a read-only installation) ``hosmc`` in the user's cache directory. ``None``
    when none is writable: then nothing is cached.
    """
    name = _CACHE_PREFIX + code_fingerprint()[:20]
    if numba.config.BOUNDSCHECK:  # numba's cache index does not tell code with bounds checks from code without
        name += "-boundscheck"
    if numba.config.CACHE_DIR:
        bases = [Path(numba.config.CACHE_DIR) / "hosmc"]
    else:
        from numba.misc.appdirs import AppDirs

        bases = [Path(__file__).parent / "__pycache__", Path(AppDirs("hosmc", appauthor=False).user_cache_dir)]
    for base in bases:
        target = base / name
        fresh = not target.exists()
        if _writable_dir(target):
            if fresh:
                _prune(base, target)
            return target
    return None


class _CodeKeyedLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
    """numba cache locator: ``cache_dir() / <source directory>``; as numba's own, the entry of a function is
    also stamped with its source file's hash (which covers a user's kernel edited in its own file)."""

    def __init__(self, py_func: Any, py_file: str) -> None:
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(cache_dir() / self.get_suitable_cache_subpath(py_file))

    def get_cache_path(self) -> str:
        return self._cache_path

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        if cache_dir() is None:
            return None
        return super().from_function(py_func, py_file)


class _CodeKeyedImpl(caching.CompileResultCacheImpl):
    # the only locator: a function it cannot place is compiled without a cache, never cached elsewhere
    _locator_classes = [_CodeKeyedLocator]


class _CodeKeyedCache(caching.FunctionCache):
    _impl_class = _CodeKeyedImpl


def _code_keyed_cache(py_func: Callable[..., Any]) -> Any:
    """numba's function cache with the code-keyed locator; RuntimeError when the function has no source
    file (an interactive session, generated code) or no cache directory is writable."""
    if getattr(numba.config, "CACHE_LOCATOR_CLASSES", ""):  # numba would use those, ignoring ours
        raise RuntimeError("NUMBA_CACHE_LOCATOR_CLASSES is set: hosmc's kernels are not cached")
    return _CodeKeyedCache(py_func)


def njit(fn: Callable[..., Any] | None = None, *, cache: bool = True, **kw: Any) -> Any:
    """Compile ``fn`` with ``numba.njit`` unless JIT is disabled; then return ``fn`` itself.

    ``cache=True``: cached on disk under :func:`cache_dir` (when the function has a source file).
    """

    def deco(f: Callable[..., Any]) -> Any:
        if not JIT_ENABLED:
            return f
        disp = numba.njit(cache=False, error_model=ERROR_MODEL, **kw)(f)
        if cache:
            with contextlib.suppress(RuntimeError):  # no locator: compiled in every process
                disp._cache = _code_keyed_cache(f)  # what numba's enable_caching() does, with our locator
        return disp

    return deco if fn is None else deco(fn)


def cfunc(sig: Any, fn: Callable[..., Any], *, cache: bool = True) -> Any:
    """Compile ``fn`` as a numba first-class function of signature ``sig`` (or return ``fn``).

    ``cache=True``: cached on disk under :func:`cache_dir`. Functions defined without a source file (an
    interactive session, generated code) cannot be cached; for those the compilation is redone once per
    process.
    """
    if not JIT_ENABLED:
        return fn
    # numba.cfunc(sig, cache=True) with the code-keyed cache in place of numba's own
    res = CFunc(fn, sigutils.normalize_signature(sig), locals={}, options={"error_model": ERROR_MODEL})
    if cache:
        with contextlib.suppress(RuntimeError):
            res._cache = _code_keyed_cache(fn)
    res.compile()
    return res


# -- exceptions inside first-class functions ------------------------------------------------------------
# numba cannot propagate an exception out of a ``cfunc``: its wrapper reports it through
# ``sys.unraisablehook`` ("Exception ignored in: <numba.core.cpu.CPUContext ...>") and returns 0.0. The
# plant wrappers count such a call (hosmc.plant), so the loop stops the run as ``user_error``; this hook
# keeps the exception's text for the result instead of printing it, once per call, on stderr.

_capture = threading.local()
_blocks: list[CfuncErrors] = []  # the active capture blocks, of every thread
_hook_lock = threading.Lock()
_previous_hook: Any = None


class CfuncErrors:
    """Texts of the exceptions numba swallowed inside first-class functions during a capture block:
    ``here`` raised in the block's own thread, ``elsewhere`` in other threads (numba's workers)."""

    def __init__(self) -> None:
        self.here: list[str] = []
        self.elsewhere: list[str] = []

    def __bool__(self) -> bool:
        return bool(self.here or self.elsewhere)


def _is_cfunc_event(unraisable: Any) -> bool:
    obj = getattr(unraisable, "object", None)
    return isinstance(obj, str) and obj.startswith("<numba.core.") and "Context" in obj


def _hook(unraisable: Any) -> None:
    if _blocks and _is_cfunc_event(unraisable):
        exc = unraisable.exc_value
        text = f"{type(exc).__name__}: {exc}" if exc is not None else "exception"
        mine = getattr(_capture, "block", None)
        if mine is not None:
            mine.here.append(text)
        else:  # a worker thread of a parallel batch: every active block hears of it
            for b in list(_blocks):
                b.elsewhere.append(text)
        return
    (_previous_hook or sys.__unraisablehook__)(unraisable)


@contextlib.contextmanager
def capture_cfunc_errors() -> Iterator[CfuncErrors]:
    """Within the block, exceptions swallowed by numba first-class functions are collected, not printed.

    Yields a :class:`CfuncErrors`. The loop learns of a plant function that raised by its own counters
    (:mod:`hosmc.plant`); the texts serve its message, and any other such exception (a controller's) is
    turned into an error by the caller rather than lost.
    """
    global _previous_hook
    found = CfuncErrors()
    with _hook_lock:
        if sys.unraisablehook is not _hook:
            _previous_hook = sys.unraisablehook
            sys.unraisablehook = _hook
        _blocks.append(found)
    outer = getattr(_capture, "block", None)
    _capture.block = found
    try:
        yield found
    finally:
        _capture.block = outer
        with _hook_lock:
            _blocks.remove(found)
