"""One switch between compiled (numba) and plain-Python execution of the same step math.

Every kernel in hosmc is a plain Python function. At import time it is compiled with numba unless
``HOSMC_DISABLE_JIT=1`` (or numba's own ``NUMBA_DISABLE_JIT=1``) is set, in which case the very same
function runs as Python. Nothing is written twice, so the two paths can be compared bit for bit.

Plant functions and controller steps enter the simulation loop as numba first-class functions
(``cfunc`` objects of a fixed signature). The loop is then compiled once, cached on disk, and reused for
every plant and controller, including user-defined ones: a new plant compiles only its own small
functions, never the loop again.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any

import numba
from numba import types

__all__ = ["JIT_ENABLED", "njit", "cfunc", "PLANT_FN_SIG", "CTRL_STEP_SIG", "capture_cfunc_errors", "CfuncErrors"]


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


def njit(fn: Callable[..., Any] | None = None, *, cache: bool = True, **kw: Any) -> Any:
    """Compile ``fn`` with ``numba.njit`` unless JIT is disabled; then return ``fn`` itself."""

    def deco(f: Callable[..., Any]) -> Any:
        if not JIT_ENABLED:
            return f
        return numba.njit(cache=cache, error_model=ERROR_MODEL, **kw)(f)

    return deco if fn is None else deco(fn)


def cfunc(sig: Any, fn: Callable[..., Any], *, cache: bool = True) -> Any:
    """Compile ``fn`` as a numba first-class function of signature ``sig`` (or return ``fn``).

    Functions defined without a source file (an interactive session, generated code) cannot be cached;
    for those the compilation is redone once per process.
    """
    if not JIT_ENABLED:
        return fn
    if cache:
        try:
            return numba.cfunc(sig, cache=True, error_model=ERROR_MODEL)(fn)
        except RuntimeError:  # no cache locator for this function
            pass
    return numba.cfunc(sig, cache=False, error_model=ERROR_MODEL)(fn)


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
