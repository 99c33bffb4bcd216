"""One place for every input rule: structured errors, number checks and named tolerances.

Every validator in hosmc (plants, controllers, signals, sensors, actuators, the simulator, scenario and
study files) raises :class:`ParameterError`, which carries *what* was checked (``owner``), *which*
parameter, the *problem* and the offending *value* as data. The scenario layer turns it into a
:class:`hosmc.scenario.ScenarioError` by prefixing the file and the table of the key, without reading the
message text; the command line reports every :class:`InputError` as one line with exit code 2 and lets
any other exception (a bug) keep its traceback.

Examples
--------
>>> from hosmc.validation import ParameterError, check_number
>>> check_number("Actuator", "u_max", 20, lo=0.0, lo_open=True)
20.0
>>> try:
...     check_number("Actuator", "u_max", -1.0, lo=0.0, lo_open=True)
... except ParameterError as err:
...     print(err.parameter, "|", err)
u_max | Actuator parameter 'u_max' must be > 0, got -1.0
"""

from __future__ import annotations

import errno
import math
import numbers
import os
import re
import stat
from collections.abc import Iterable
from typing import Any

__all__ = [
    "InputError", "ParameterError", "MISSING", "short_repr", "check_number", "bounds_problem", "check_integer",
    "check_choice", "check_bool", "check_name", "TIME_GRID_RTOL", "SUM_PERIOD_RTOL", "MAX_SAMPLES", "MAX_SUBSTEPS",
    "MAX_RK4_STEPS", "MAX_TRACE_BYTES", "MAX_REPR", "MAX_NAME", "FileInputError", "read_input_file",
]  # fmt: skip

#: Relative tolerance with which a horizon must be a whole multiple of the sample period (``T = n Ts``).
TIME_GRID_RTOL = 1e-9
#: Relative tolerance with which a metric's sum period must be a whole multiple of the sample period.
SUM_PERIOD_RTOL = 1e-6
#: Largest number of control periods one run may have (``T / Ts``); 10^8 samples of traces is ~13 GB.
MAX_SAMPLES = 10**8
#: Largest number of RK4 sub-steps per control period.
MAX_SUBSTEPS = 10**4
#: Largest number of RK4 sub-steps of one run (``T / Ts * n_sub``): beyond this a run takes hours.
MAX_RK4_STEPS = 10**10
#: Largest estimated size of one run's traces in memory (float64 samples of every signal), in bytes.
MAX_TRACE_BYTES = 8 * 2**30
#: Longest echo of a bad value in an error message, in characters.
MAX_REPR = 80
#: Longest name of a scenario or study (it becomes a file or directory name).
MAX_NAME = 100

_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")


class _Missing:
    def __repr__(self) -> str:
        return "MISSING"


#: Marker for "no value to echo" in :class:`ParameterError`.
MISSING: Any = _Missing()


def short_repr(value: Any, limit: int = MAX_REPR) -> str:
    """``repr(value)`` cut to ``limit`` characters (an error must stay one readable line)."""
    text = repr(value)
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 5] + "[...]"


class InputError(ValueError):
    """Bad input from a user: a file, a parameter, a command-line value. Reported as one line, exit 2."""


class ParameterError(InputError):
    """A parameter failed a check.

    Parameters
    ----------
    owner : str
        What the parameter belongs to, e.g. ``"APID-TOSMC"``, ``"Actuator"``, ``"simulation"``.
    parameter : str
        The parameter's name as the user writes it (a dataclass field, a keyword argument).
    problem : str
        What is wrong, phrased to follow "must", e.g. ``"be > 0"``.
    value : object, optional
        The offending value, echoed (cut to :data:`MAX_REPR` characters).
    """

    def __init__(self, owner: str, parameter: str, problem: str, value: Any = MISSING) -> None:
        self.owner, self.parameter, self.problem, self.value = owner, parameter, problem, value
        got = "" if value is MISSING else f", got {short_repr(value)}"
        super().__init__(f"{owner} parameter '{parameter}' must {problem}{got}")


def check_number(
    owner: str,
    name: str,
    value: Any,
    *,
    finite: bool = True,
    allow_nan: bool = False,
    lo: float | None = None,
    lo_open: bool = False,
    hi: float | None = None,
    hi_open: bool = False,
) -> float:
    """``value`` as a float if it is a real number within the bounds; otherwise :class:`ParameterError`.

    Any real number is accepted (``int``, ``float``, NumPy scalars of every float and integer type);
    ``bool`` is not a number here. ``finite`` rejects ``inf``; ``allow_nan`` admits NaN (as a marker),
    which then skips the bounds.
    """
    if type(value) is float:  # the common case, without the ABC checks of numbers.Real
        v = value
    elif isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(owner, name, "be a real number", value)
    else:
        try:
            v = float(value)
        except (OverflowError, ValueError):  # an integer beyond the float range
            raise ParameterError(owner, name, "be a real number within the float range", value) from None
    if math.isnan(v):
        if allow_nan:
            return v
        raise ParameterError(owner, name, "be a number (not NaN)", value)
    if finite and math.isinf(v):
        raise ParameterError(owner, name, "be finite", value)
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ParameterError(owner, name, f"be {'>' if lo_open else '>='} {lo:g}", value)
    if hi is not None and (v >= hi if hi_open else v > hi):
        raise ParameterError(owner, name, f"be {'<' if hi_open else '<='} {hi:g}", value)
    return v


def bounds_problem(low: float, high: float, log: bool) -> tuple[str, str] | None:
    """Why ``[low, high]`` (finite floats) cannot be a search range, on a log scale if ``log``: ``(bound, reason)``
    with ``bound`` the end at fault (``"low"`` or ``"high"``), or None if it can. The samplers draw uniformly
    in ``[low, high]`` (in ``[log low, log high]`` on a log scale), so the width must be a finite number."""
    if not high > low:
        return "high", f"must be > low = {low!r}"
    if not math.isfinite(high - low):
        return "high", f"high - low must be a finite number (low = {low!r}); narrow the bounds or use log = true"
    if log and not low > 0.0:
        return "low", "must be > 0 on a log scale (log = true)"
    return None


def check_integer(owner: str, name: str, value: Any, *, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as an int if it is an integer (not a bool, not a float) in ``[lo, hi]``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ParameterError(owner, name, "be an integer", value)
    v = int(value)
    if lo is not None and v < lo:
        raise ParameterError(owner, name, f"be an integer >= {lo}", value)
    if hi is not None and v > hi:
        raise ParameterError(owner, name, f"be an integer <= {hi}", value)
    return v


def check_choice(owner: str, name: str, value: Any, allowed: Iterable[Any]) -> Any:
    """``value`` if it is one of ``allowed`` (same type, so ``1`` is not ``True``)."""
    allowed = list(allowed)
    if not any(type(value) is type(a) and value == a for a in allowed):
        raise ParameterError(owner, name, f"be one of {', '.join(map(repr, allowed))}", value)
    return value


def check_bool(owner: str, name: str, value: Any) -> bool:
    """``value`` if it is a bool."""
    if not isinstance(value, bool):
        raise ParameterError(owner, name, "be true or false", value)
    return value


def check_name(owner: str, name: str, value: Any) -> str:
    """``value`` if it can name a file or directory of its own: one path component, never a path.

    A name is 1 to :data:`MAX_NAME` ASCII letters, digits, ``.``, ``_`` or ``-`` and starts with a letter
    or a digit. So ``""``, ``"."``, ``".."``, ``"../x"``, ``"/abs"``, ``"a/b"``, ``"a\\b"``, hidden names and
    names that read as command-line options are refused: a name never steers a write outside the
    directory it is joined to.

    Examples
    --------
    >>> check_name("scenario", "name", "setpoint_T5")
    'setpoint_T5'
    >>> try:
    ...     check_name("scenario", "name", "../../x")
    ... except ParameterError as err:
    ...     print(err.parameter, "|", err.value)
    name | ../../x
    """
    if not isinstance(value, str) or len(value) > MAX_NAME or not _NAME_RE.fullmatch(value):
        raise ParameterError(
            owner, name, "be a name of letters, digits, '.', '_' or '-' starting with a letter or digit "
            f"(at most {MAX_NAME} characters; it names files)", value,
        )  # fmt: skip
    return value


class FileInputError(InputError):
    """An input file that cannot be read as one: ``problem`` follows the file's name (``"not found"``)."""

    def __init__(self, path: str, problem: str) -> None:
        self.path, self.problem = path, problem
        super().__init__(f"{path}: {problem}")


_READ_CHUNK = 1 << 20


def read_input_file(path: str | os.PathLike[str], *, limit: int, what: str = "file") -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them; every input file is read by this.

    Only a regular file is read: a directory, a character device (``/dev/zero``, ``/dev/urandom``), a FIFO
    or a socket is refused before a byte is read, so an input can neither grow memory without bound nor
    block. The file is opened without blocking (opening a FIFO for reading would wait for a writer), checked
    on the open descriptor (no window between the check and the read) and read in chunks up to
    ``limit + 1`` bytes, so a file that grows while it is read is refused too.

    Parameters
    ----------
    path : path
        The file.
    limit : int
        Largest size accepted [bytes].
    what : str
        What the file is, for messages (``"scenario file"``, ``"reference table"``).

    Raises
    ------
    FileInputError
        Missing, a symlink loop, unreadable, not a regular file, or larger than ``limit``; ``problem``
        says which (``str(err)`` is ``"<path>: <problem>"``).
    """
    shown = str(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except (FileNotFoundError, NotADirectoryError):
        raise FileInputError(shown, f"{what} not found") from None
    except OSError as err:
        if err.errno == errno.ELOOP:
            raise FileInputError(shown, f"{what} is a symlink loop") from None
        raise FileInputError(shown, f"cannot read the {what}: {err.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise FileInputError(shown, f"{what} is not a regular file")
        if st.st_size > limit:
            raise FileInputError(shown, f"{what} has {st.st_size} bytes, more than {limit}")
        chunks, n = [], 0
        while n <= limit:
            b = os.read(fd, min(_READ_CHUNK, limit + 1 - n))
            if not b:
                break
            chunks.append(b)
            n += len(b)
        if n > limit:
            raise FileInputError(shown, f"{what} has more than {limit} bytes")
        return b"".join(chunks)
    except OSError as err:
        raise FileInputError(shown, f"cannot read the {what}: {err.strerror}") from None
    finally:
        os.close(fd)
