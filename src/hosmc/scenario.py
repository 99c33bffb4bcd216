"""Scenario files: one experiment as strict TOML data.

A scenario names the plant (true and nominal parameters), the initial state, the reference, the
disturbances, the sensor and actuator, the controllers to compare (with parameter overrides), the sampling
and the metrics. Every field, its unit and its default is listed in ``docs/scenarios.md``; the schema
below is the single source of truth for both.

Strictness: an unknown key, a wrong type or an out-of-range value raises :class:`ScenarioError`, whose
one-line message names the file, the dotted key and the value. A parameter object that refuses a value
raises :class:`hosmc.validation.ParameterError`; it is re-keyed here by its ``parameter`` attribute (the
message text is never parsed). A file may start from another with ``base = "other.toml"`` (path relative
to the file): tables are merged key by key, arrays replaced.

Sizes are checked before anything runs, so that ``hosmc check`` refuses what would exhaust the machine:
the number of samples (:data:`hosmc.validation.MAX_SAMPLES`), the RK4 work
(:data:`hosmc.validation.MAX_RK4_STEPS`), the memory of the traces (:func:`trace_bytes`,
:data:`hosmc.validation.MAX_TRACE_BYTES`), the length of a ``base`` chain (:data:`MAX_BASE_CHAIN`), the size
of a file (:data:`MAX_FILE_BYTES`) and the nesting of its tables (:data:`MAX_NESTING`).

Numbers may be written as multiples of pi (``"pi/8"``, ``"-pi/60"``, ``"0.5*pi"``) since the paper states
angles that way; nothing else is evaluated.
"""

from __future__ import annotations

import copy
import dataclasses
import errno
import math
import os
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .controllers import REGISTRY as CONTROLLERS
from .controllers import ControllerParams
from .controllers.underactuated import is_underactuated
from .loop_rules import check_measurement, n_samples
from .metrics import MetricSpec
from .plant import Plant
from .realism import Actuator, Estimator, Sensor
from .registry import PLANTS, get_plant, is_vector_plant
from .results import SimResult
from .signals import NO_PULSES, OUTSIDE, SPLINE_BC, Piecewise, Profile, Pulse, Ramp, Signal, Sine, Step, Table
from .simulator import DEFAULT_SPECIALIZE, SIGNAL_ROWS, LoopSetup, prepare, run_setup
from .sources import SourceError, controller_from_file, plant_from_file, split_source
from .validation import (
    MAX_REPR,
    MAX_RK4_STEPS,
    MAX_SAMPLES,
    MAX_SUBSTEPS,
    MAX_TRACE_BYTES,
    MISSING,
    SUM_PERIOD_RTOL,
    FileInputError,
    InputError,
    ParameterError,
    check_choice,
    check_integer,
    check_name,
    check_number,
    read_input_file,
    short_repr,
)
from .vector_loop import VectorSetup, prepare_vector, run_vector

__all__ = [
    "Scenario", "ScenarioError", "load_scenario", "parse_scenario", "apply_override", "load_document", "read_toml",
    "controller_names", "load_sources", "anchor_paths", "trace_bytes", "TRACE_SIGNALS", "MAX_BASE_CHAIN",
    "MAX_FILE_BYTES", "MAX_NESTING",
]  # fmt: skip

MAX_FLOAT = 1.7976931348623157e308  # sys.float_info.max
#: Longest ``base`` chain: a file and at most this many files it starts from, directly or not.
MAX_BASE_CHAIN = 32
#: Largest scenario or study file, in bytes (the shipped ones are below 5 kB).
MAX_FILE_BYTES = 1_000_000
#: Deepest nesting of tables and arrays in a file (the schema needs 5: disturbance.rho.pulses.0.start).
MAX_NESTING = 16
#: Traces of every run besides the controller's ``ctrl.*`` signals: the time t, the loop's recorded rows
#: (:data:`hosmc.simulator.SIGNAL_ROWS`), the reference x_d and its two derivatives, e, e_dot, and the errors
#: of the controller's view x_hat_error, x_dot_hat_error.
TRACE_SIGNALS = 1 + len(SIGNAL_ROWS) + 3 + 2 + 2


class ScenarioError(InputError):
    """A scenario or study file is invalid. ``str(err)`` is one line: file, key, problem, value.

    Parameters
    ----------
    source : str
        The file (or ``"<override>"``) the error is in.
    key : str
        The dotted key, e.g. ``"scenario.T"``; empty for the file as a whole.
    problem : str
        What is wrong, e.g. ``"must be > 0"``.
    value : object, optional
        The offending value, echoed cut to :data:`hosmc.validation.MAX_REPR` characters.
    """

    def __init__(self, source: str, key: str, problem: str, value: Any = MISSING) -> None:
        self.source, self.key, self.problem, self.value = source, key, problem, value
        got = "" if value is MISSING or value is dataclasses.MISSING else f" (got {short_repr(value)})"
        shown = key if len(key) <= MAX_REPR else key[: MAX_REPR - 5] + "[...]"
        where = f"key '{shown}': " if key else ""
        super().__init__(" ".join(f"{source}: {where}{problem}{got}".split()))


def _rekeyed(src: str, prefix: str, err: ParameterError, names: set[str] | None = None) -> ScenarioError:
    """The ScenarioError of a refused parameter: key ``prefix.parameter``, from the error's attributes."""
    if names is None or err.parameter in names:
        key = f"{prefix}.{err.parameter}" if prefix else err.parameter
        return ScenarioError(src, key, f"must {err.problem}", err.value)
    # a check of a derived quantity: the table is the key, the parameter is named in the problem
    return ScenarioError(src, prefix, f"{err.owner} parameter '{err.parameter}' must {err.problem}", err.value)


_PI_RE = re.compile(r"^\s*([+-])?\s*(\d+(?:\.\d*)?(?:[eE][+-]?\d+)?)?\s*\*?\s*pi\s*(?:/\s*(\d+(?:\.\d*)?))?\s*$")


def _number(src: str, key: str, v: Any, *, finite: bool = False) -> float:
    """A TOML number (or a multiple of pi) as a float, by :func:`hosmc.validation.check_number`.

    NaN is refused; ``inf`` too when ``finite``.
    """
    x = v
    if isinstance(v, str):
        m = _PI_RE.match(v) if len(v) <= MAX_REPR else None
        if not m:
            raise ScenarioError(src, key, "expected a number or a multiple of pi such as 'pi/8'", v)
        sign = -1.0 if m.group(1) == "-" else 1.0
        factor = float(m.group(2)) if m.group(2) else 1.0
        div = float(m.group(3)) if m.group(3) else 1.0
        if div == 0.0:
            raise ScenarioError(src, key, "division by zero", v)
        x = sign * factor * math.pi / div
    try:
        return check_number("scenario", key, x, finite=finite)
    except ParameterError as err:
        raise ScenarioError(src, key, f"must {err.problem}", v) from None


def _integer(src: str, key: str, v: Any, lo: int | None = None, hi: int | None = None) -> int:
    """A TOML integer within ``[lo, hi]``, by :func:`hosmc.validation.check_integer`."""
    try:
        return check_integer("scenario", key, v, lo=lo, hi=hi)
    except ParameterError as err:
        raise ScenarioError(src, key, f"must {err.problem}", v) from None


def _string(src: str, key: str, v: Any) -> str:
    if not isinstance(v, str):
        raise ScenarioError(src, key, "expected a string", v)
    return v


def _table(src: str, key: str, v: Any) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise ScenarioError(src, key, "expected a table", v)
    return v


def trace_bytes(n_steps: int, n_info: int) -> int:
    """Memory of one run's traces [bytes]: ``n_steps + 1`` float64 samples of every recorded signal.

    Parameters
    ----------
    n_steps : int
        Control periods of the run (``T / Ts``).
    n_info : int
        The controller's ``ctrl.*`` signals (``len(cls.INFO_NAMES)``).
    """
    return (int(n_steps) + 1) * (TRACE_SIGNALS + int(n_info)) * 8


def _gib(nbytes: float) -> str:
    return f"{nbytes / 2**30:.3g} GiB"


def controller_names(src: str, key: str, v: Any) -> list[str]:
    """A non-empty array of distinct registered controller names, or a ScenarioError naming ``key``."""
    if not isinstance(v, list) or not v or not all(isinstance(n, str) for n in v):
        raise ScenarioError(src, key, "expected a non-empty array of controller names", v)
    for n in v:
        if n not in CONTROLLERS:
            raise ScenarioError(src, key, f"unknown controller; valid: {', '.join(sorted(CONTROLLERS))}", n)
    if len(set(v)) != len(v):
        raise ScenarioError(src, key, "lists a controller twice", v)
    return v


def _keys(src: str, prefix: str, table: dict[str, Any], allowed: set[str] | list[str]) -> None:
    for k in table:
        if k not in allowed:
            key = f"{prefix}.{k}" if prefix else k
            raise ScenarioError(src, key, f"unknown key; valid keys here: {', '.join(sorted(allowed))}")


_TOP = {"base", "scenario", "plant", "initial", "reference", "disturbance", "sensor", "estimator", "actuator",
        "controllers", "metrics"}  # fmt: skip
_SCENARIO = {"name", "description", "T", "Ts", "n_sub", "controllers", "seed", "notes"}


def _depth(doc: Any) -> int:
    """Nesting depth of tables and arrays, counted without recursion (a hostile file may be deep)."""
    deepest, stack = 0, [(doc, 0)]
    while stack:
        node, d = stack.pop()
        if isinstance(node, dict | list):
            deepest = max(deepest, d + 1)
            if deepest > MAX_NESTING:
                return deepest
            stack.extend((v, d + 1) for v in (node.values() if isinstance(node, dict) else node))
    return deepest


def read_toml(path: str | Path, what: str = "file", *, name: str | None = None) -> dict[str, Any]:
    """Parse a TOML file into a dict; every problem with it is a one-line :class:`ScenarioError`.

    A missing file, a directory, a symlink loop, an unreadable file, a file over :data:`MAX_FILE_BYTES`,
    a non-UTF-8 file, a syntax error and nesting deeper than :data:`MAX_NESTING` are all refused here,
    before anything else reads the document. ``name`` names the file in errors (default ``str(path)``).
    """
    src = str(path) if name is None else name
    try:
        data = read_input_file(path, limit=MAX_FILE_BYTES, what=what)
    except FileInputError as err:
        raise ScenarioError(src, "", err.problem) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(src, "", "not a UTF-8 text file") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(src, "", f"TOML syntax error: {err}") from None
    except RecursionError:  # tomllib recurses into nested arrays and inline tables
        raise ScenarioError(src, "", f"tables or arrays nested deeper than {MAX_NESTING} levels") from None
    if _depth(doc) > MAX_NESTING:
        raise ScenarioError(src, "", f"tables or arrays nested deeper than {MAX_NESTING} levels")
    return doc


def _real_path(path: Path) -> tuple[Path | None, str]:
    """``path`` with every symlink resolved, or ``(None, why)`` when it is missing or a symlink loop."""
    try:
        return path.resolve(strict=True), ""
    except (FileNotFoundError, NotADirectoryError):
        return None, "not found"
    except RuntimeError:  # Python < 3.13 reports a symlink loop as RuntimeError
        return None, "is a symlink loop"
    except OSError as err:
        return None, "is a symlink loop" if err.errno == errno.ELOOP else f"cannot be read ({err.strerror})"


def load_document(path: str | Path, *, source: str | None = None) -> dict[str, Any]:
    """Read a TOML file and the ``base = "..."`` chain it starts from, merged; errors name the file.

    The chain is followed in a loop, not by recursion: at most :data:`MAX_BASE_CHAIN` base files, each
    at most once (a file that is its own base, directly or through symlinks, is a circular chain).
    Each ``base`` is relative to the directory of the file that names it. A broken chain is reported
    for key ``base`` of ``path`` (the file the user gave), naming the file where it breaks; a base file
    that is not valid TOML is reported for that file. The merge starts from the last file of the chain:
    tables are merged key by key and arrays replaced. ``source`` names ``path`` in errors (default
    ``str(path)``).
    """
    top = str(path) if source is None else source
    current, src = Path(path), top
    doc = read_toml(current, name=top)
    _anchor_files(doc, current.parent)
    top_base = doc.get("base", MISSING)
    chain = [doc]
    real, _ = _real_path(current)
    seen = {real}

    def broken(problem: str, base: Any) -> ScenarioError:
        if len(chain) == 1:  # the file the user gave
            return ScenarioError(top, "base", problem, base)
        return ScenarioError(top, "base", f"{problem} (in {src}: base = {short_repr(base)})", top_base)

    while "base" in doc:
        base = doc.pop("base")
        if not isinstance(base, str) or not base:
            raise broken("expected the path of a scenario file", base)
        if len(chain) > MAX_BASE_CHAIN:
            raise broken(f"the base chain is longer than {MAX_BASE_CHAIN} files", base)
        nxt = current.parent / base
        real, why = _real_path(nxt)
        if real is None:
            raise broken(f"base file {why}: {nxt}", base)
        if real in seen:
            raise broken("circular base chain", base)
        seen.add(real)
        current, src = real, str(real)
        doc = read_toml(real, "base file")
        _anchor_files(doc, real.parent)
        chain.append(doc)
    merged = chain.pop()
    while chain:
        _merge(merged, chain.pop())
    return merged


def _merge(into: dict[str, Any], over: dict[str, Any]) -> None:
    """Merge ``over`` into ``into``: tables key by key, everything else (arrays too) replaced."""
    stack = [(into, over)]
    while stack:
        dst, src = stack.pop()
        for k, v in src.items():
            if isinstance(v, dict) and isinstance(dst.get(k), dict):
                stack.append((dst[k], v))
            else:
                dst[k] = copy.deepcopy(v)


def apply_override(doc: dict[str, Any], key: str, value: Any, source: str = "<override>") -> None:
    """Set the dotted ``key`` (``"plant.true.mc"``, ``"disturbance.rho.sines.0.amplitude"``) in ``doc``.

    Missing tables are created; list elements are addressed by index. The result is validated later by
    :func:`parse_scenario`, so a misspelt key is still an error there. ``base`` cannot be overridden:
    it is resolved when the file is read, so setting it afterwards would be silently ignored.
    """
    parts = key.split(".") if isinstance(key, str) else []
    if not parts or any(not part for part in parts):
        raise ScenarioError(source, "", "expected a dotted key such as 'plant.true.mc'", key)
    if len(parts) + _depth(value) > MAX_NESTING:
        raise ScenarioError(source, key, f"nests tables or arrays deeper than {MAX_NESTING} levels", value)
    if parts[0] == "base":
        raise ScenarioError(
            source, key, "cannot be overridden (it is resolved when the file is read); write a file with "
            "base = \"...\" instead", value,
        )  # fmt: skip
    node: Any = doc
    for i, part in enumerate(parts[:-1]):
        if isinstance(node, list):
            node = _list_item(node, part, ".".join(parts[: i + 1]), source)
        else:
            if part not in node:
                node[part] = {}
            node = node[part]
        if not isinstance(node, dict | list):
            raise ScenarioError(source, ".".join(parts[: i + 1]), "is not a table or array, so it has no keys", node)
    last = parts[-1]
    if isinstance(node, list):
        idx = _index(last, key, source, len(node))
        node[idx] = value
    else:
        node[last] = value


def _index(part: str, key: str, source: str, n: int) -> int:
    if not (part.isascii() and part.isdigit()) or int(part) >= n:
        raise ScenarioError(source, key, f"array index must be an integer below {n}", part)
    return int(part)


def _list_item(node: list[Any], part: str, key: str, source: str) -> Any:
    return node[_index(part, key, source, len(node))]


def _dataclass_from(
    src: str, prefix: str, cls: type, table: dict[str, Any], base: Any | None = None, *, finite: bool = True
) -> Any:
    """Build (or update ``base`` of) dataclass ``cls`` from a table, with per-key type checks.

    ``finite=False`` lets ``inf`` through to the class (where it switches a limit off). A
    :class:`~hosmc.validation.ParameterError` of the class is re-keyed by its ``parameter``; a plain
    ValueError of a parameter class that does not use :mod:`hosmc.validation` (a third-party plant or
    controller) is reported for the whole table.
    """
    fields = {f.name: f for f in dataclasses.fields(cls)}
    _keys(src, prefix, table, set(fields))
    if base is None:
        for f in fields.values():  # a field without a default must be written (not a TypeError of the class)
            if f.init and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                if f.name not in table:
                    raise ScenarioError(src, f"{prefix}.{f.name}", "is required", table)
    kwargs: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}.{k}"
        ftype = str(fields[k].type)
        opts = getattr(cls, "OPTIONS", {}).get(k)
        if _is_law(fields[k]):  # a law inside a law (a supervisor's two): its own table, named by `name`
            kwargs[k] = _law_table(src, key, v)
        elif opts is not None:
            try:
                kwargs[k] = check_choice(prefix, k, v, opts)
            except ParameterError as err:
                raise ScenarioError(src, key, f"must {err.problem}", v) from None
        elif ftype == "int":
            kwargs[k] = _integer(src, key, v)
        elif "str" in ftype and "float" not in ftype:
            kwargs[k] = _string(src, key, v)
        else:
            kwargs[k] = _number(src, key, v, finite=finite)
    try:
        return dataclasses.replace(base, **kwargs) if base is not None else cls(**kwargs)
    except ParameterError as err:
        raise _rekeyed(src, prefix, err, set(fields)) from None
    except ScenarioError:
        raise
    except ValueError as err:  # InputError, or a class that does not use hosmc.validation
        raise ScenarioError(src, prefix, str(err)) from None


def _is_law(field: dataclasses.Field[Any]) -> bool:
    """Whether a parameter field holds a law (a supervisor's ``first``, ``second``): a sub-table of the law's
    table, ``{ name = "...", <its parameters> }`` (:func:`_law_table`)."""
    return "Law" in str(field.type)


def _law_table(src: str, key: str, v: Any) -> Any:
    """The law of a sub-table ``{ name = "...", <its parameters> }`` (a law that is a parameter of another, such
    as a supervisor's ``first`` and ``second``), built with the rules of every law's table."""
    table = _table(src, key, v)
    if "name" not in table:
        raise ScenarioError(src, f"{key}.name", "is required (the registered name of the law)")
    name = _string(src, f"{key}.name", table["name"])
    if name not in CONTROLLERS:
        raise ScenarioError(src, f"{key}.name", f"unknown controller; valid: {', '.join(sorted(CONTROLLERS))}", name)
    rest = {k: x for k, x in table.items() if k != "name"}
    return _dataclass_from(src, key, CONTROLLERS[name], rest)


def _signal(
    src: str, prefix: str, table: dict[str, Any], allow_pulses: bool, extra: frozenset[str] = frozenset()
) -> Signal:
    allowed = ({"offset", "sines", "pulses"} if allow_pulses else {"offset", "sines"}) | extra
    _keys(src, prefix, table, allowed)
    offset = _number(src, f"{prefix}.offset", table.get("offset", 0.0), finite=True)
    out = []
    for kind, cls in (("sines", Sine), ("pulses", Pulse)):
        built = []
        for i, item in enumerate(_array(src, f"{prefix}.{kind}", table.get(kind, []))):
            built.append(_dataclass_from(src, f"{prefix}.{kind}.{i}", cls, _table(src, f"{prefix}.{kind}.{i}", item)))
        out.append(tuple(built))
    return Signal(offset, out[0], out[1])


def _array(src: str, key: str, v: Any) -> list[Any]:
    if not isinstance(v, list):
        raise ScenarioError(src, key, "expected an array of tables", v)
    return v


_PIECE_KEYS = frozenset({"steps", "ramps", "piecewise", "tables"})


def _numbers(src: str, key: str, v: Any) -> tuple[float, ...]:
    if not isinstance(v, list):
        raise ScenarioError(src, key, "expected an array of numbers", v)
    return tuple(_number(src, f"{key}.{i}", x, finite=True) for i, x in enumerate(v))


def _piece_error(src: str, prefix: str, err: ParameterError) -> ScenarioError:
    """A piece's refusal, keyed by its parameter (``breaks[2]`` becomes ``prefix.breaks.2``)."""
    key = f"{prefix}.{err.parameter.replace('[', '.').rstrip(']')}"
    return ScenarioError(src, key, f"must {err.problem}", err.value)


def _choice(src: str, key: str, v: Any, choices: tuple[str, ...]) -> str:
    try:
        return check_choice("scenario", key, v, choices)
    except ParameterError as err:
        raise ScenarioError(src, key, f"must {err.problem}", v) from None


def _reference(src: str, table: dict[str, Any], prefix: str = "reference") -> Signal:
    """``[reference]``: offset and sines, and the pieces of :mod:`hosmc.signals` (docs/references.md).

    ``steps`` and ``ramps`` are the moves of one :class:`~hosmc.signals.Profile` that starts at ``offset``,
    taken in time order; ``piecewise`` and ``tables`` add to it.
    """
    if "pulses" in table:
        raise ScenarioError(src, f"{prefix}.pulses", f"a reference must {NO_PULSES}", table["pulses"])
    base = _signal(src, prefix, table, False, _PIECE_KEYS)
    moves: list[tuple[str, Step | Ramp]] = []
    for kind, cls in (("steps", Step), ("ramps", Ramp)):
        for i, item in enumerate(_array(src, f"{prefix}.{kind}", table.get(kind, []))):
            key = f"{prefix}.{kind}.{i}"
            moves.append((key, _dataclass_from(src, key, cls, _table(src, key, item))))
    moves.sort(key=lambda km: km[1].at)
    pieces: list[Profile | Piecewise | Table] = []
    if moves:
        try:
            pieces.append(Profile(base.offset, tuple(m for _, m in moves)))
        except ParameterError as err:  # parameter "moves.<i>.at": the i-th move in time order
            i = int(err.parameter.split(".")[1])
            problem = f"must {err.problem}; the previous move is {moves[i - 1][0]}"
            raise ScenarioError(src, f"{moves[i][0]}.at", problem, err.value) from None
    for i, item in enumerate(_array(src, f"{prefix}.piecewise", table.get("piecewise", []))):
        key = f"{prefix}.piecewise.{i}"
        pw = _table(src, key, item)
        _keys(src, key, pw, {"breaks", "coefficients", "continuity", "outside"})
        for k in ("breaks", "coefficients"):
            if k not in pw:
                raise ScenarioError(src, f"{key}.{k}", "is required")
        rows = pw["coefficients"]
        if not isinstance(rows, list):
            raise ScenarioError(src, f"{key}.coefficients", "expected an array of arrays of numbers", rows)
        rows = tuple(_numbers(src, f"{key}.coefficients.{j}", r) for j, r in enumerate(rows))
        try:
            pieces.append(Piecewise(
                _numbers(src, f"{key}.breaks", pw["breaks"]), rows,
                _integer(src, f"{key}.continuity", pw.get("continuity", 2)),
                _choice(src, f"{key}.outside", pw.get("outside", "hold"), OUTSIDE),
            ))  # fmt: skip
        except ParameterError as err:
            raise _piece_error(src, key, err) from None
    for i, item in enumerate(_array(src, f"{prefix}.tables", table.get("tables", []))):
        key = f"{prefix}.tables.{i}"
        tb = _table(src, key, item)
        _keys(src, key, tb, {"times", "values", "file", "bc", "outside"})
        bc, outside = (
            _choice(src, f"{key}.{k}", tb.get(k, default), choices)
            for k, default, choices in (("bc", "not-a-knot", SPLINE_BC), ("outside", "hold", OUTSIDE))
        )
        if ("file" in tb) == ("times" in tb or "values" in tb):
            raise ScenarioError(src, key, "needs either 'file' (a CSV file) or 'times' and 'values'")
        try:
            if "file" in tb:
                path = _string(src, f"{key}.file", tb["file"])
                try:
                    pieces.append(Table.from_csv(path, bc=bc, outside=outside))
                except InputError as err:
                    raise ScenarioError(src, f"{key}.file", str(err), path) from None
            else:
                for k in ("times", "values"):
                    if k not in tb:
                        raise ScenarioError(src, f"{key}.{k}", "is required")
                times, values = (_numbers(src, f"{key}.{k}", tb[k]) for k in ("times", "values"))
                pieces.append(Table(times, values, bc, outside))
        except ParameterError as err:
            raise _piece_error(src, key, err) from None
    if not pieces:
        return base
    offset = 0.0 if moves else base.offset  # with moves, the offset is the profile's start level
    return Signal(offset, base.sines, (), tuple(pieces))


def _anchor_files(doc: dict[str, Any], directory: Path) -> None:
    """Make the paths one file of a base chain names relative to that file's directory.

    ``reference.tables.*.file`` (``reference.<i>.tables.*.file`` of a reference per channel) is joined to the
    directory; ``plant.source`` and ``controllers.*.source``
    (Python files, :mod:`hosmc.sources`) become absolute, so a document written elsewhere (a tuning's
    ``best.toml``) still names the same file. An absolute path stays as it is.
    """
    ref = doc.get("reference")
    for table in ref if isinstance(ref, list) else [ref]:  # one reference, or one per channel
        tables = table.get("tables") if isinstance(table, dict) else None
        for item in tables if isinstance(tables, list) else []:
            if isinstance(item, dict) and isinstance(item.get("file"), str) and item["file"]:
                item["file"] = str(directory / item["file"])  # an absolute path stays as it is
    for table in _source_tables(doc):
        if isinstance(table.get("source"), str) and table["source"]:
            path, name = split_source(table["source"])
            full = os.path.abspath(directory / path)
            table["source"] = full if name is None else f"{full}:{name}"


def anchor_paths(doc: dict[str, Any], directory: str | os.PathLike[str]) -> None:
    """Make the file paths of a partial scenario ``doc`` (a study's ``[set]``) relative to ``directory``."""
    _anchor_files(doc, Path(directory))


def _source_tables(doc: dict[str, Any]) -> list[dict[str, Any]]:
    """The tables of ``doc`` that may hold a ``source`` key: ``[plant]`` and each ``[controllers.NAME]``."""
    out = []
    if isinstance(doc.get("plant"), dict):
        out.append(doc["plant"])
    ctab = doc.get("controllers")
    if isinstance(ctab, dict):
        out.extend(t for t in ctab.values() if isinstance(t, dict))
    return out


def load_sources(doc: dict[str, Any], source: str = "<scenario>", prefix: str = "") -> None:
    """Import and register the plant and controllers that ``doc`` names by ``source`` (:mod:`hosmc.sources`).

    Each file is imported once per process. A controller's class must have the ``NAME`` of its table
    (``[controllers.pid_fl] source = "pid.py:PIDFL"`` needs ``PIDFL.NAME == "pid_fl"``); a plant named by
    ``source`` and ``model`` must have that name. ``prefix`` is put before keys in errors (``"set"``).
    """
    pre = f"{prefix}." if prefix else ""
    pl = doc.get("plant")
    if isinstance(pl, dict) and "source" in pl:
        text = _string(source, f"{pre}plant.source", pl["source"])
        try:
            entry = plant_from_file(text)
        except SourceError as err:
            raise ScenarioError(source, f"{pre}plant.source", err.problem, _shown_source(text)) from None
        if "model" in pl and pl["model"] != entry.name:
            raise ScenarioError(
                source, f"{pre}plant.model", f"names another plant than plant.source, which defines '{entry.name}'",
                pl["model"],
            )  # fmt: skip
    ctab = doc.get("controllers")
    for n, table in (ctab.items() if isinstance(ctab, dict) else ()):
        if not (isinstance(table, dict) and "source" in table):
            continue
        key = f"{pre}controllers.{n}.source"
        text = _string(source, key, table["source"])
        try:
            cls = controller_from_file(text)
        except SourceError as err:
            raise ScenarioError(source, key, err.problem, _shown_source(text)) from None
        if cls.NAME != n:
            raise ScenarioError(
                source, key, f"defines controller '{cls.NAME}' ({cls.__qualname__}.NAME), not '{n}'; name the table "
                f"[controllers.{cls.NAME}]", _shown_source(text),
            )  # fmt: skip


def _shown_source(text: str) -> str:
    """A ``source`` value as a user reads it: relative to the working directory when below it."""
    path, name = split_source(text)
    try:
        rel = os.path.relpath(path)
        path = rel if not rel.startswith("..") else path
    except ValueError:  # another drive
        pass
    return path if name is None else f"{path}:{name}"


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: everything needed to run each of its controllers.

    For a plant with several axes (:func:`hosmc.registry.is_vector_plant`) the per-channel fields hold one
    entry per channel (``reference``, ``rho``, ``sensor``, ``estimator``: n) or per input (``d_u``,
    ``actuator``: m), ``x0`` is ``(q, q_dot)`` as two tuples of n numbers, ``laws`` holds each controller's n
    per-channel laws and ``controllers`` the law of the first channel (its class, label and defaults).
    """

    name: str
    description: str
    source: str
    document: dict[str, Any]
    plant: Plant
    x0: tuple[float, float]
    T: float
    Ts: float
    n_sub: int
    seed: int
    reference: Signal
    rho: Signal
    d_u: Signal
    sensor: Sensor
    actuator: Actuator
    controllers: dict[str, ControllerParams]
    metrics: MetricSpec
    estimator: Estimator = Estimator()
    laws: dict[str, tuple[ControllerParams, ...]] = dataclasses.field(default_factory=dict)

    @property
    def is_vector(self) -> bool:
        """True when the plant has several axes (the run is :mod:`hosmc.vector_loop`'s)."""
        return is_vector_plant(self.plant)

    def require_one_axis(self, what: str) -> None:
        """Refuse a plant with several axes where only the scalar loop runs (``what``: ``"hosmc sweep"``...)."""
        if self.is_vector:
            raise ScenarioError(self.source, "plant.model", f"has {self.plant.n} axes: {what} runs plants with one "
                                "axis (hosmc run runs this scenario)", self.plant.name)  # fmt: skip

    def setup(self, controller: str) -> LoopSetup | VectorSetup:
        """The prepared run of one of the scenario's controllers."""
        if controller not in self.controllers:
            raise ScenarioError(
                self.source, "scenario.controllers", f"has no controller '{controller}'; it has "
                f"{', '.join(self.controllers)}",
            )  # fmt: skip
        if self.is_vector:
            return prepare_vector(
                self.plant, self.laws[controller], x0=self.x0, T=self.T, Ts=self.Ts, n_sub=self.n_sub,
                reference=self.reference, rho=self.rho, d_u=self.d_u, actuator=self.actuator, sensor=self.sensor,
                seed=self.seed, estimator=self.estimator,
            )  # fmt: skip
        return prepare(
            self.plant, self.controllers[controller], x0=self.x0, T=self.T, Ts=self.Ts, n_sub=self.n_sub,
            reference=self.reference, rho=self.rho, d_u=self.d_u, actuator=self.actuator, sensor=self.sensor,
            seed=self.seed, estimator=self.estimator,
        )  # fmt: skip

    def run(self, controller: str, specialize: bool | None = None) -> SimResult:
        """Simulate one controller; the result's metadata names this scenario. ``specialize``: as for
        :func:`hosmc.simulator.simulate` (None: :data:`~hosmc.simulator.DEFAULT_SPECIALIZE`, whatever the number
        of axes)."""
        setup = self.setup(controller)
        specialize = DEFAULT_SPECIALIZE if specialize is None else bool(specialize)
        res = run_vector(setup, specialize) if self.is_vector else run_setup(setup, specialize=specialize)
        res.extra_meta["scenario"] = {"name": self.name, "source": self.source, "document": self.document}
        return res


def _sampling(src: str, sc: dict[str, Any], names: list[str]) -> tuple[float, float, int, int]:
    """``(T, Ts, n_sub, n_steps)``, with the run's size checked before anything is allocated."""
    T = _number(src, "scenario.T", sc["T"])
    Ts = _number(src, "scenario.Ts", sc["Ts"])
    if not (math.isfinite(Ts) and Ts > 0.0):
        raise ScenarioError(src, "scenario.Ts", "must be a positive number of seconds", sc["Ts"])
    if not (math.isfinite(T) and T > 0.0):
        raise ScenarioError(src, "scenario.T", "must be a positive number of seconds", sc["T"])
    n_info = max(len(CONTROLLERS[n].INFO_NAMES) for n in names)
    ratio = T / Ts  # may be inf: the estimate must not overflow where the run would
    if not ratio <= MAX_SAMPLES * (1.0 + 1e-9):
        if math.isfinite(ratio):
            count, need = f"{ratio:.3g}", f"~{_gib(trace_bytes(int(ratio), n_info))}"
        else:
            count, need = "more than 1e308", "more than 1e308 bytes"
        raise ScenarioError(
            src, "scenario.T", f"gives {count} samples at Ts = {Ts:g} s ({need} of traces per run); at most "
            f"{MAX_SAMPLES:.0e} samples per run are allowed", sc["T"],
        )  # fmt: skip
    if not math.isfinite(T * T):  # ITAE integrates t |e| dt and RK4 steps by Ts^2: products of times stay finite
        raise ScenarioError(src, "scenario.T", f"must be at most {math.sqrt(MAX_FLOAT):.3g} s (T² must be finite)",
                            sc["T"])  # fmt: skip
    try:
        n_steps = n_samples(T, Ts)
    except ValueError:
        raise ScenarioError(src, "scenario.T", f"must be a whole multiple of Ts = {Ts!r} s", sc["T"]) from None
    nbytes = trace_bytes(n_steps, n_info)
    if nbytes > MAX_TRACE_BYTES:
        raise ScenarioError(
            src, "scenario.T", f"gives {n_steps} samples at Ts = {Ts:g} s, ~{_gib(nbytes)} of traces per run; at "
            f"most {_gib(MAX_TRACE_BYTES)} are allowed", sc["T"],
        )  # fmt: skip
    n_sub = _integer(src, "scenario.n_sub", sc.get("n_sub", 1), lo=1, hi=MAX_SUBSTEPS)
    if n_steps * n_sub > MAX_RK4_STEPS:
        raise ScenarioError(
            src, "scenario.n_sub", f"gives {n_steps} x {n_sub} = {n_steps * n_sub:.3g} RK4 steps per run; at most "
            f"{MAX_RK4_STEPS:.0e} are allowed", n_sub,
        )  # fmt: skip
    return T, Ts, n_sub, n_steps


def _sensor(src: str, prefix: str, table: dict[str, Any], Ts: float, n_steps: int) -> Sensor:
    """A ``[sensor]`` table as a :class:`Sensor`; ``delay_s`` (seconds) becomes a whole number of samples."""
    sens_tab = dict(table)
    delay_key = f"{prefix}.delay"
    if "delay_s" in sens_tab:  # the delay in seconds: a whole number of samples (Sensor.samples_of)
        if "delay" in sens_tab:
            raise ScenarioError(src, f"{prefix}.delay_s", "gives the delay in seconds; 'delay' gives it in samples: "
                                "write one of them", sens_tab["delay_s"])  # fmt: skip
        delay_key, given = f"{prefix}.delay_s", sens_tab.pop("delay_s")
        try:
            sens_tab["delay"] = Sensor.samples_of(_number(src, delay_key, given, finite=True), Ts)
        except ParameterError as err:
            raise ScenarioError(src, delay_key, f"must {err.problem}", given) from None
    sensor = _dataclass_from(src, prefix, Sensor, sens_tab)
    if sensor.delay >= n_steps:
        shown = sensor.delay if delay_key == f"{prefix}.delay" else table["delay_s"]
        raise ScenarioError(
            src, delay_key, f"must be shorter than the run ({n_steps} samples of Ts = {Ts:g} s): the controller "
            "would never see a measurement", shown,
        )  # fmt: skip
    return sensor


def _controller_tables(src: str, doc: dict[str, Any], names: list[str]) -> dict[str, dict[str, Any]]:
    """The parameter table of each controller of ``names`` (``source`` removed); a table of a controller the
    scenario does not run is an error."""
    ctab = _table(src, "controllers", doc.get("controllers", {}))
    _keys(src, "controllers", ctab, set(CONTROLLERS))
    out = {}
    for n in names:
        over = dict(_table(src, f"controllers.{n}", ctab.get(n, {})))
        over.pop("source", None)  # the class's file (load_sources), not a parameter
        out[n] = over
    for n in ctab:
        if n not in names:
            raise ScenarioError(src, f"controllers.{n}", "has parameters but is not in scenario.controllers")
    return out


# -- plants with several axes ------------------------------------------------------------------------------
def _numbers_of(src: str, key: str, v: Any, count: int, what: str) -> tuple[float, ...]:
    """One finite number (every channel) or an array of ``count`` (one per ``what``)."""
    if not isinstance(v, list):
        return (_number(src, key, v, finite=True),) * count
    if len(v) != count:
        raise ScenarioError(src, key, f"expected one number or an array of {count} numbers (one per {what})", v)
    return tuple(_number(src, f"{key}.{i}", x, finite=True) for i, x in enumerate(v))


def _each(src: str, key: str, v: Any, count: int, what: str, parse: Any) -> tuple[Any, ...]:
    """``parse(key, table)`` of one table (every ``what``: channel or input) or of each of an array of
    ``count`` tables (``[[key]]``, keyed ``key.i``)."""
    if isinstance(v, dict):
        return (parse(key, v),) * count
    if not isinstance(v, list) or len(v) != count:
        raise ScenarioError(src, key, f"expected one table (every {what}) or an array of {count} tables (one per "
                            f"{what})", v)  # fmt: skip
    return tuple(parse(f"{key}.{i}", _table(src, f"{key}.{i}", t)) for i, t in enumerate(v))


def _channel_laws(src: str, prefix: str, cls: type, table: dict[str, Any], count: int) -> tuple[Any, ...]:
    """The law of each of ``count`` channels: a parameter is one value (every channel) or an array of
    ``count`` values (one per channel, keyed ``prefix.name.i`` in errors)."""
    listed = {k for k, v in table.items() if isinstance(v, list)}
    for k in sorted(listed):
        if len(table[k]) != count:
            raise ScenarioError(src, f"{prefix}.{k}", f"expected one value (every channel) or an array of {count} "
                                "values (one per channel)", table[k])  # fmt: skip
    laws = []
    for i in range(count):
        try:
            laws.append(_dataclass_from(src, prefix, cls, {k: (v[i] if k in listed else v) for k, v in table.items()}))
        except ScenarioError as err:
            k = err.key[len(prefix) + 1 :] if err.key.startswith(f"{prefix}.") else ""
            if k in listed:
                raise ScenarioError(src, f"{err.key}.{i}", err.problem, err.value) from None
            if listed:  # a check of several parameters together: on this channel's values
                raise ScenarioError(src, err.key, f"{err.problem} on channel {i}", err.value) from None
            raise
    return tuple(laws)


def _designed(src: str, prefix: str, cls: type, table: dict[str, Any], plant: Any) -> dict[str, Any]:
    """``table`` with the keys a law designs from (its class's ``DESIGN_KEYS``, e.g. the LQR surface's ``lqr_Q``,
    ``lqr_R``) replaced by the fields its ``design_fields(plant, given)`` computes on the scenario's plant; a
    field also written in the table is refused (it would be overwritten). The same in the sub-table of each law
    inside the law (a supervisor's ``first``, ``second``, at any depth), its keys named with their path
    (``controllers.supervisor.second.lqr_Q``); a sub-table without a registered ``name`` is left to
    :func:`_law_table`, which names the problem."""
    subs = {}
    for f in dataclasses.fields(cls) if dataclasses.is_dataclass(cls) else ():
        sub = table.get(f.name)
        name = sub.get("name") if isinstance(sub, dict) else None
        if _is_law(f) and isinstance(name, str) and name in CONTROLLERS:
            rest = {k: v for k, v in sub.items() if k != "name"}
            subs[f.name] = {"name": name, **_designed(src, f"{prefix}.{f.name}", CONTROLLERS[name], rest, plant)}
    table = {**table, **subs}
    keys = getattr(cls, "DESIGN_KEYS", ())
    given = {k: table[k] for k in keys if k in table}
    if not given:
        return table
    try:
        fields = cls.design_fields(plant, given)
    except ParameterError as err:
        if err.parameter == "plant":
            raise ScenarioError(src, "plant.model", f"must {err.problem} ({prefix})", err.value) from None
        raise _rekeyed(src, prefix, err) from None
    both = sorted(set(fields) & set(table))
    if both:
        raise ScenarioError(src, f"{prefix}.{both[0]}", f"comes from the design ({', '.join(given)}); give the "
                            "weights or the coefficients, not both", table[both[0]])  # fmt: skip
    return {**{k: v for k, v in table.items() if k not in keys}, **fields}


def _check_trace_size(src: str, laws: list[Any], n: int, n_steps: int, Ts: float, T: float) -> None:
    """Refuse a run of ``n`` channels whose traces would exceed :data:`MAX_TRACE_BYTES` (``laws``: names or
    classes; the largest number of info signals counts)."""
    n_info = max(len((CONTROLLERS[c] if isinstance(c, str) else c).INFO_NAMES) for c in laws)
    nbytes = trace_bytes(n_steps, n_info) * n
    if nbytes > MAX_TRACE_BYTES:
        raise ScenarioError(
            src, "scenario.T", f"gives {n_steps} samples of {n} channels at Ts = {Ts:g} s, ~{_gib(nbytes)} of traces "
            f"per run; at most {_gib(MAX_TRACE_BYTES)} are allowed", T,
        )  # fmt: skip


def _vector_scenario(
    src: str, doc: dict[str, Any], plant: Any, names: list[str], sampling: tuple[float, float, int, int], seed: int,
    name: str, description: str,
) -> Scenario:  # fmt: skip
    """The rest of a scenario whose plant has several axes (:mod:`hosmc.vector_plant`): each per-channel table
    is one table (every channel) or an array of n tables (m for the input side: ``actuator``,
    ``disturbance.d_u``), the initial state two arrays ``q``, ``q_dot`` of n numbers, a controller parameter
    one number or n numbers (docs/scenarios.md, "Plants with several axes")."""
    T, Ts, n_sub, n_steps = sampling
    n, m = int(plant.n), int(plant.m)
    one_law = {c: is_underactuated(CONTROLLERS[c]) for c in names}  # one law on the whole state, else per channel
    per_channel = [c for c in names if not one_law[c]]
    if m != n and per_channel:
        raise ScenarioError(src, "plant.model", f"has {n} axes and {m} inputs: controller '{per_channel[0]}' is a "
                            "per-channel law, which needs a fully actuated plant (as many inputs as axes)",
                            plant.name)  # fmt: skip
    _check_trace_size(src, names, n, n_steps, Ts, T)
    ini = _table(src, "initial", doc.get("initial", {}))
    _keys(src, "initial", ini, {"q", "q_dot"})
    q0 = _numbers_of(src, "initial.q", ini.get("q", 0.0), n, "axis")
    qd0 = _numbers_of(src, "initial.q_dot", ini.get("q_dot", 0.0), n, "axis")
    if not plant.is_valid(0.0, np.array(q0), np.array(qd0)):
        raise ScenarioError(src, "initial.q", f"outside the valid region of plant '{plant.name}'", ini.get("q", 0.0))
    references = _each(src, "reference", doc.get("reference", {}), n, "channel",
                       lambda k, t: _reference(src, t, k))  # fmt: skip
    dist = _table(src, "disturbance", doc.get("disturbance", {}))
    _keys(src, "disturbance", dist, {"rho", "d_u"})
    rho = _each(src, "disturbance.rho", dist.get("rho", {}), n, "channel", lambda k, t: _signal(src, k, t, True))
    d_u = _each(src, "disturbance.d_u", dist.get("d_u", {}), m, "input", lambda k, t: _signal(src, k, t, True))
    sensors = _each(src, "sensor", doc.get("sensor", {}), n, "channel", lambda k, t: _sensor(src, k, t, Ts, n_steps))
    actuators = _each(src, "actuator", doc.get("actuator", {}), m, "input",
                      lambda k, t: _dataclass_from(src, k, Actuator, t, finite=False))  # fmt: skip
    estimators = _each(src, "estimator", doc.get("estimator", {}), n, "channel",
                       lambda k, t: _dataclass_from(src, k, Estimator, t))  # fmt: skip
    tables = {c: _designed(src, f"controllers.{c}", CONTROLLERS[c], over, plant) if one_law[c] else over
              for c, over in _controller_tables(src, doc, names).items()}  # fmt: skip
    laws = {c: _channel_laws(src, f"controllers.{c}", CONTROLLERS[c], over, 1 if one_law[c] else n)
            for c, over in tables.items()}  # fmt: skip
    # the traces of the laws as built (a supervisor's signals are its two laws' too)
    _check_trace_size(src, [type(row[0]) for row in laws.values()], n, n_steps, Ts, T)
    for c, row in laws.items():
        if one_law[c]:
            try:
                row[0].check_plant(plant)
            except InputError as err:
                raise ScenarioError(src, f"controllers.{c}", str(err), plant.name) from None
        check_channels = getattr(CONTROLLERS[c], "check_channels", None)
        if check_channels is not None:  # a multivariable law: its joint gains are one number for every channel
            try:
                check_channels(row)
            except ParameterError as err:
                raise _rekeyed(src, f"controllers.{c}", err) from None
    for c, row in laws.items():  # a law that cannot run on a channel's measurement is refused with the file
        for i, (law, sen, est) in enumerate(zip(row * n if one_law[c] else row, sensors, estimators, strict=True)):
            try:
                check_measurement(law, sen, est)
            except ParameterError as err:
                e = _rekeyed(src, f"controllers.{c}", err)
                raise ScenarioError(src, e.key, f"{e.problem} (channel {i})", e.value) from None
    metrics = _metric_spec(src, _table(src, "metrics", doc.get("metrics", {})), T, Ts, (*rho, *d_u))
    return Scenario(
        name, description, src, doc, plant, (q0, qd0), T, Ts, n_sub, seed, references, rho, d_u, sensors, actuators,
        {c: row[0] for c, row in laws.items()}, metrics, estimators, laws,
    )  # fmt: skip


def parse_scenario(doc: dict[str, Any], source: str = "<scenario>", *, owned: bool = False) -> Scenario:
    """Validate a scenario document (a dict as read from TOML) into a :class:`Scenario`.

    ``doc`` must be resolved (:func:`load_document` follows ``base``); a ``base`` key left in it is an
    error rather than silently ignored. The scenario keeps a copy of ``doc``; with ``owned``, ``doc`` is a
    copy the caller made for this call alone (a study's sample) and is kept as it is, not copied again.
    """
    src = source
    if not owned:
        doc = copy.deepcopy(doc)
    if "base" in doc:
        raise ScenarioError(src, "base", "must be resolved before validation (read the file with load_document)",
                            doc["base"])  # fmt: skip
    _keys(src, "", doc, _TOP)
    sc = _table(src, "scenario", doc.get("scenario", {}))
    _keys(src, "scenario", sc, _SCENARIO)
    for req in ("name", "T", "Ts", "controllers"):
        if req not in sc:
            raise ScenarioError(src, f"scenario.{req}", "is required")
    try:
        # the name becomes a directory (results/<name>) and file names: it must not be a path
        name = check_name("scenario", "name", sc["name"])
    except ParameterError as err:
        raise _rekeyed(src, "scenario", err) from None
    description = _string(src, "scenario.description", sc.get("description", ""))
    _string(src, "scenario.notes", sc.get("notes", ""))
    load_sources(doc, src)  # a plant or controller from a Python file: registered before names are checked
    names = controller_names(src, "scenario.controllers", sc["controllers"])
    T, Ts, n_sub, n_steps = _sampling(src, sc, names)
    seed = _integer(src, "scenario.seed", sc.get("seed", 0), lo=0)

    pl = _table(src, "plant", doc.get("plant", {}))
    _keys(src, "plant", pl, {"model", "source", "true", "nominal"})
    if "source" in pl:
        model = plant_from_file(pl["source"]).name  # imported and checked by load_sources above
    else:
        model = _string(src, "plant.model", pl.get("model", "inverted_pendulum"))
    if model not in PLANTS:
        raise ScenarioError(src, "plant.model", f"unknown plant; valid: {', '.join(sorted(PLANTS))}", model)
    entry = get_plant(model)
    p_true = _dataclass_from(src, "plant.true", entry.params_type, _table(src, "plant.true", pl.get("true", {})))
    nom_tab = _table(src, "plant.nominal", pl.get("nominal", {}))
    # the nominal model starts from the true parameters, so a file states only where they differ
    p_nom = _dataclass_from(src, "plant.nominal", entry.params_type, nom_tab, base=p_true)
    plant = entry.factory(p_true, p_nom)
    if is_vector_plant(plant):
        return _vector_scenario(src, doc, plant, names, (T, Ts, n_sub, n_steps), seed, name, description)
    for c in names:
        if is_underactuated(CONTROLLERS[c]):
            raise ScenarioError(src, "scenario.controllers", f"names '{c}', a law for plants with several axes and "
                                f"fewer inputs; plant '{plant.name}' has one axis", c)  # fmt: skip

    ini = _table(src, "initial", doc.get("initial", {}))
    _keys(src, "initial", ini, {"x", "x_dot"})
    x0 = tuple(_number(src, f"initial.{k}", ini.get(k, 0.0), finite=True) for k in ("x", "x_dot"))
    if not plant.is_valid(0.0, *x0):
        raise ScenarioError(src, "initial.x", f"outside the valid region of plant '{model}'", ini.get("x", 0.0))

    reference = _reference(src, _table(src, "reference", doc.get("reference", {})))
    dist = _table(src, "disturbance", doc.get("disturbance", {}))
    _keys(src, "disturbance", dist, {"rho", "d_u"})
    rho = _signal(src, "disturbance.rho", _table(src, "disturbance.rho", dist.get("rho", {})), True)
    d_u = _signal(src, "disturbance.d_u", _table(src, "disturbance.d_u", dist.get("d_u", {})), True)
    sensor = _sensor(src, "sensor", _table(src, "sensor", doc.get("sensor", {})), Ts, n_steps)
    actuator = _dataclass_from(src, "actuator", Actuator, _table(src, "actuator", doc.get("actuator", {})),
                               finite=False)  # fmt: skip
    est_tab = _table(src, "estimator", doc.get("estimator", {}))
    estimator = _dataclass_from(src, "estimator", Estimator, est_tab)

    controllers: dict[str, ControllerParams] = {
        n: _dataclass_from(src, f"controllers.{n}", CONTROLLERS[n], over)
        for n, over in _controller_tables(src, doc, names).items()
    }
    for n, c in controllers.items():  # a law that cannot run on this measurement is refused with the file
        try:
            check_measurement(c, sensor, estimator)
        except ParameterError as err:
            raise _rekeyed(src, f"controllers.{n}", err) from None

    metrics = _metric_spec(src, _table(src, "metrics", doc.get("metrics", {})), T, Ts, (rho, d_u))
    return Scenario(
        name, description, source, doc, plant, (x0[0], x0[1]), T, Ts, n_sub, seed, reference, rho, d_u, sensor,
        actuator, controllers, metrics, estimator,
    )  # fmt: skip


def _metric_spec(src: str, mt: dict[str, Any], T: float, Ts: float, disturbances: tuple[Signal, ...]) -> MetricSpec:
    """The ``[metrics]`` table as a :class:`MetricSpec`, checked against the horizon and the sample period;
    the default event time is the first pulse of the ``disturbances``."""
    _keys(src, "metrics", mt, {f.name for f in dataclasses.fields(MetricSpec)})
    mkw: dict[str, Any] = {}
    for k, v in mt.items():
        key = f"metrics.{k}"
        if k in ("window", "chattering_window"):
            if not isinstance(v, list) or len(v) != 2:
                raise ScenarioError(src, key, "expected [t_start, t_end] in seconds", v)
            a, b = (_number(src, key, x) for x in v)
            if not (0.0 <= a <= b <= T):
                raise ScenarioError(src, key, f"must satisfy 0 <= t_start <= t_end <= T = {T:g}", v)
            mkw[k] = (a, b)
        else:
            mkw[k] = _number(src, key, v, finite=True)
    for k in ("sum_period", "hf_cut", "settle_tol"):
        if k in mkw and not mkw[k] > 0.0:
            raise ScenarioError(src, f"metrics.{k}", "must be > 0", mt[k])
    # the default sum period too: a scenario whose Ts does not divide it must say which one it means
    period = mkw.get("sum_period", MetricSpec.sum_period)
    given = "" if "sum_period" in mkw else f" (the default {period:g} s; set metrics.sum_period)"
    shown = mt.get("sum_period", period)
    if "sum_period" in mkw and period > T:
        raise ScenarioError(src, "metrics.sum_period", f"must be at most T = {T:g} s", shown)
    m = round(period / Ts)  # finite: sum_period <= max(T, 0.01 s) and T / Ts <= MAX_SAMPLES
    if m < 1 or abs(m * Ts - period) > SUM_PERIOD_RTOL * period:
        raise ScenarioError(src, "metrics.sum_period", f"must be a whole multiple of Ts = {Ts!r} s{given}", shown)
    if "event_time" not in mkw:
        starts = [p.start for sig in disturbances for p in sig.pulses if p.start <= T]  # after T: never acts
        if starts:
            mkw["event_time"] = min(starts)
    elif not 0.0 <= mkw["event_time"] <= T:
        raise ScenarioError(src, "metrics.event_time", f"must be within [0, T = {T:g}]", mt["event_time"])
    try:
        return MetricSpec(**mkw)
    except ParameterError as err:
        raise _rekeyed(src, "metrics", err, set(mkw)) from None


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Read, merge (``base``), override (dotted keys) and validate a scenario file."""
    doc = load_document(path)
    for k, v in (overrides or {}).items():
        apply_override(doc, k, v, str(path))
    return parse_scenario(doc, str(path))
