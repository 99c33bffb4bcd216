"""Scenario files: one experiment as strict TOML data.

A scenario names the plant (true and nominal parameters), the initial state, the reference, the
disturbances, the sensor and actuator, the controllers to compare (with parameter overrides), the sampling
and the metrics. Every field, its unit and its default is listed in ``docs/scenarios.md``; the schema
below is the single source of truth for both.

Strictness: an unknown key, a wrong type or an out-of-range value raises :class:`ScenarioError`, whose
one-line message names the file, the dotted key and the value. A file may start from another with
``base = "other.toml"`` (path relative to the file): tables are merged key by key, arrays replaced.

Numbers may be written as multiples of pi (``"pi/8"``, ``"-pi/60"``, ``"0.5*pi"``) since the paper states
angles that way; nothing else is evaluated.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .controllers import REGISTRY as CONTROLLERS
from .controllers import ControllerParams
from .metrics import MetricSpec
from .plant import Plant
from .realism import Actuator, Sensor
from .registry import PLANTS, get_plant
from .results import SimResult
from .signals import Pulse, Signal, Sine
from .simulator import LoopSetup, n_samples, prepare, run_setup

__all__ = [
    "Scenario", "ScenarioError", "load_scenario", "parse_scenario", "apply_override", "load_document", "read_toml",
]  # fmt: skip


class ScenarioError(ValueError):
    """A scenario or study file is invalid. ``str(err)`` is one line: file, key, problem, value."""

    def __init__(self, source: str, key: str, problem: str, value: Any = dataclasses.MISSING) -> None:
        self.source, self.key, self.problem, self.value = source, key, problem, value
        got = "" if value is dataclasses.MISSING else f" (got {value!r})"
        where = f"key '{key}': " if key else ""
        super().__init__(f"{source}: {where}{problem}{got}")


_PI_RE = re.compile(r"^\s*([+-])?\s*(\d+(?:\.\d*)?(?:[eE][+-]?\d+)?)?\s*\*?\s*pi\s*(?:/\s*(\d+(?:\.\d*)?))?\s*$")


def _number(src: str, key: str, v: Any) -> float:
    if isinstance(v, bool):
        raise ScenarioError(src, key, "expected a number, not a boolean", v)
    if isinstance(v, int | float):
        if math.isnan(v):
            raise ScenarioError(src, key, "expected a number, not NaN", v)
        return float(v)
    if isinstance(v, str):
        m = _PI_RE.match(v)
        if m:
            sign = -1.0 if m.group(1) == "-" else 1.0
            factor = float(m.group(2)) if m.group(2) else 1.0
            div = float(m.group(3)) if m.group(3) else 1.0
            if div == 0.0:
                raise ScenarioError(src, key, "division by zero", v)
            return sign * factor * math.pi / div
        raise ScenarioError(src, key, "expected a number or a multiple of pi such as 'pi/8'", v)
    raise ScenarioError(src, key, f"expected a number, got a {type(v).__name__}", v)


def _integer(src: str, key: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ScenarioError(src, key, "expected an integer", v)
    return int(v)


def _string(src: str, key: str, v: Any) -> str:
    if not isinstance(v, str):
        raise ScenarioError(src, key, "expected a string", v)
    return v


def _table(src: str, key: str, v: Any) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise ScenarioError(src, key, "expected a table", v)
    return v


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


_TOP = {"base", "scenario", "plant", "initial", "reference", "disturbance", "sensor", "actuator", "controllers",
        "metrics"}  # fmt: skip
_SCENARIO = {"name", "description", "T", "Ts", "n_sub", "controllers", "seed", "notes"}


def read_toml(path: str | Path, what: str = "file") -> dict[str, Any]:
    """Parse a TOML file; a missing file, a syntax error or a non-UTF-8 file is a one-line ScenarioError."""
    p = Path(path)
    src = str(path)
    if not p.is_file():
        raise ScenarioError(src, "", f"{what} not found")
    try:
        return tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(src, "", f"TOML syntax error: {err}") from None
    except UnicodeDecodeError:
        raise ScenarioError(src, "", "not a UTF-8 text file") from None


def load_document(path: str | Path, _seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    """Read a TOML file, resolving ``base = "..."`` chains; errors name the file."""
    p = Path(path)
    src = str(path)
    doc = read_toml(p)
    base = doc.pop("base", None)
    if base is None:
        return doc
    base_path = (p.parent / _string(src, "base", base)).resolve()
    if base_path in _seen or base_path == p.resolve():
        raise ScenarioError(src, "base", "circular base chain", base)
    if not base_path.is_file():
        raise ScenarioError(src, "base", f"base file not found: {base_path}", base)
    merged = load_document(base_path, (*_seen, p.resolve()))
    _merge(merged, doc)
    return merged


def _merge(into: dict[str, Any], over: dict[str, Any]) -> None:
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(into.get(k), dict):
            _merge(into[k], v)
        else:
            into[k] = copy.deepcopy(v)


def apply_override(doc: dict[str, Any], key: str, value: Any, source: str = "<override>") -> None:
    """Set the dotted ``key`` (``"plant.true.mc"``, ``"disturbance.rho.sines.0.amplitude"``) in ``doc``.

    Missing tables are created; list elements are addressed by index. The result is validated later by
    :func:`parse_scenario`, so a misspelt key is still an error there.
    """
    parts = key.split(".")
    node: Any = doc
    for i, part in enumerate(parts[:-1]):
        if isinstance(node, list):
            node = _list_item(node, part, ".".join(parts[: i + 1]), source)
            continue
        if part not in node:
            node[part] = {}
        node = node[part]
        if not isinstance(node, dict | list):
            raise ScenarioError(source, ".".join(parts[: i + 1]), "is not a table or array")
    last = parts[-1]
    if isinstance(node, list):
        idx = _index(last, key, source, len(node))
        node[idx] = value
    else:
        node[last] = value


def _index(part: str, key: str, source: str, n: int) -> int:
    if not part.isdigit() or int(part) >= n:
        raise ScenarioError(source, key, f"array index must be an integer below {n}", part)
    return int(part)


def _list_item(node: list[Any], part: str, key: str, source: str) -> Any:
    return node[_index(part, key, source, len(node))]


def _dataclass_from(src: str, prefix: str, cls: type, table: dict[str, Any], base: Any | None = None) -> Any:
    """Build (or update ``base`` of) dataclass ``cls`` from a table, with per-key type checks."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    _keys(src, prefix, table, set(fields))
    kwargs: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}.{k}"
        ftype = str(fields[k].type)
        opts = getattr(cls, "OPTIONS", {}).get(k)
        if opts is not None:
            if not isinstance(v, str | bool) or v not in opts or type(v) is not type(next(iter(opts))):
                raise ScenarioError(src, key, f"must be one of {sorted(map(repr, opts))}", v)
            kwargs[k] = v
        elif ftype == "int":
            kwargs[k] = _integer(src, key, v)
        elif "str" in ftype and "float" not in ftype:
            kwargs[k] = _string(src, key, v)
        else:
            kwargs[k] = _number(src, key, v)
    try:
        return dataclasses.replace(base, **kwargs) if base is not None else cls(**kwargs)
    except ValueError as err:
        m = re.search(r"parameter '(\w+)'", str(err))
        name = m.group(1) if m else ""
        key = f"{prefix}.{name}" if name else prefix
        value = kwargs.get(name, dataclasses.MISSING) if name else dataclasses.MISSING
        raise ScenarioError(src, key, str(err).split(", got ")[0], value) from None


def _signal(src: str, prefix: str, table: dict[str, Any], allow_pulses: bool) -> Signal:
    allowed = {"offset", "sines", "pulses"} if allow_pulses else {"offset", "sines"}
    _keys(src, prefix, table, allowed)
    offset = _number(src, f"{prefix}.offset", table.get("offset", 0.0))
    out = []
    for kind, cls in (("sines", Sine), ("pulses", Pulse)):
        items = table.get(kind, [])
        if not isinstance(items, list):
            raise ScenarioError(src, f"{prefix}.{kind}", "expected an array of tables", items)
        built = []
        for i, item in enumerate(items):
            built.append(_dataclass_from(src, f"{prefix}.{kind}.{i}", cls, _table(src, f"{prefix}.{kind}.{i}", item)))
        out.append(tuple(built))
    return Signal(offset, out[0], out[1])


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: everything needed to run each of its controllers."""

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

    def setup(self, controller: str) -> LoopSetup:
        """The prepared run of one of the scenario's controllers."""
        if controller not in self.controllers:
            raise ValueError(
                f"{self.source}: controller '{controller}' is not in this scenario; it has "
                f"{', '.join(self.controllers)}"
            )
        return prepare(
            self.plant, self.controllers[controller], x0=self.x0, T=self.T, Ts=self.Ts, n_sub=self.n_sub,
            reference=self.reference, rho=self.rho, d_u=self.d_u, actuator=self.actuator, sensor=self.sensor,
            seed=self.seed,
        )  # fmt: skip

    def run(self, controller: str, specialize: bool = False) -> SimResult:
        """Simulate one controller; the result's metadata names this scenario."""
        res = run_setup(self.setup(controller), specialize=specialize)
        res.extra_meta["scenario"] = {"name": self.name, "source": self.source, "document": self.document}
        return res


def parse_scenario(doc: dict[str, Any], source: str = "<scenario>") -> Scenario:
    """Validate a scenario document (a dict as read from TOML) into a :class:`Scenario`."""
    src = source
    doc = copy.deepcopy(doc)
    doc.pop("base", None)
    _keys(src, "", doc, _TOP)
    sc = _table(src, "scenario", doc.get("scenario", {}))
    _keys(src, "scenario", sc, _SCENARIO)
    for req in ("name", "T", "Ts", "controllers"):
        if req not in sc:
            raise ScenarioError(src, f"scenario.{req}", "is required")
    name = _string(src, "scenario.name", sc["name"])
    description = _string(src, "scenario.description", sc.get("description", ""))
    _string(src, "scenario.notes", sc.get("notes", ""))
    T = _number(src, "scenario.T", sc["T"])
    Ts = _number(src, "scenario.Ts", sc["Ts"])
    if not (math.isfinite(Ts) and Ts > 0.0):
        raise ScenarioError(src, "scenario.Ts", "must be a positive number of seconds", sc["Ts"])
    if not (math.isfinite(T) and T > 0.0):
        raise ScenarioError(src, "scenario.T", "must be a positive number of seconds", sc["T"])
    try:
        n_samples(T, Ts)
    except ValueError:
        raise ScenarioError(src, "scenario.T", f"must be a whole multiple of Ts = {Ts!r} s", sc["T"]) from None
    n_sub = _integer(src, "scenario.n_sub", sc.get("n_sub", 1))
    if n_sub < 1:
        raise ScenarioError(src, "scenario.n_sub", "must be >= 1", n_sub)
    seed = _integer(src, "scenario.seed", sc.get("seed", 0))
    if seed < 0:
        raise ScenarioError(src, "scenario.seed", "must be >= 0", seed)
    names = controller_names(src, "scenario.controllers", sc["controllers"])

    pl = _table(src, "plant", doc.get("plant", {}))
    _keys(src, "plant", pl, {"model", "true", "nominal"})
    model = _string(src, "plant.model", pl.get("model", "inverted_pendulum"))
    if model not in PLANTS:
        raise ScenarioError(src, "plant.model", f"unknown plant; valid: {', '.join(sorted(PLANTS))}", model)
    entry = get_plant(model)
    p_true = _dataclass_from(src, "plant.true", entry.params_type, _table(src, "plant.true", pl.get("true", {})))
    nom_tab = _table(src, "plant.nominal", pl.get("nominal", {}))
    # the nominal model starts from the true parameters, so a file states only where they differ
    p_nom = _dataclass_from(src, "plant.nominal", entry.params_type, nom_tab, base=p_true)
    plant = entry.factory(p_true, p_nom)

    ini = _table(src, "initial", doc.get("initial", {}))
    _keys(src, "initial", ini, {"x", "x_dot"})
    x0 = (_number(src, "initial.x", ini.get("x", 0.0)), _number(src, "initial.x_dot", ini.get("x_dot", 0.0)))
    if not plant.is_valid(0.0, *x0):
        raise ScenarioError(src, "initial.x", f"outside the valid region of plant '{model}'", ini.get("x", 0.0))

    reference = _signal(src, "reference", _table(src, "reference", doc.get("reference", {})), allow_pulses=False)
    dist = _table(src, "disturbance", doc.get("disturbance", {}))
    _keys(src, "disturbance", dist, {"rho", "d_u"})
    rho = _signal(src, "disturbance.rho", _table(src, "disturbance.rho", dist.get("rho", {})), True)
    d_u = _signal(src, "disturbance.d_u", _table(src, "disturbance.d_u", dist.get("d_u", {})), True)
    sensor = _dataclass_from(src, "sensor", Sensor, _table(src, "sensor", doc.get("sensor", {})))
    actuator = _dataclass_from(src, "actuator", Actuator, _table(src, "actuator", doc.get("actuator", {})))

    ctab = _table(src, "controllers", doc.get("controllers", {}))
    _keys(src, "controllers", ctab, set(CONTROLLERS))
    controllers: dict[str, ControllerParams] = {}
    for n in names:
        over = _table(src, f"controllers.{n}", ctab.get(n, {}))
        controllers[n] = _dataclass_from(src, f"controllers.{n}", CONTROLLERS[n], over)
    for n in ctab:
        if n not in names:
            raise ScenarioError(src, f"controllers.{n}", "has parameters but is not in scenario.controllers")

    mt = _table(src, "metrics", doc.get("metrics", {}))
    _keys(src, "metrics", mt, {f.name for f in dataclasses.fields(MetricSpec)})
    mkw: dict[str, Any] = {}
    for k, v in mt.items():
        key = f"metrics.{k}"
        if k in ("window", "chattering_window"):
            if not isinstance(v, list) or len(v) != 2:
                raise ScenarioError(src, key, "expected [t_start, t_end] in seconds", v)
            a, b = (_number(src, key, x) for x in v)
            if not (0.0 <= a <= b <= T):
                raise ScenarioError(src, key, f"must satisfy 0 <= t_start <= t_end <= T = {T}", v)
            mkw[k] = (a, b)
        else:
            mkw[k] = _number(src, key, v)
    for k in ("sum_period", "hf_cut", "settle_tol"):
        if k in mkw and not mkw[k] > 0.0:
            raise ScenarioError(src, f"metrics.{k}", "must be > 0", mt[k])
    if "sum_period" in mkw:
        m = round(mkw["sum_period"] / Ts)
        if m < 1 or abs(m * Ts - mkw["sum_period"]) > 1e-6 * mkw["sum_period"]:
            raise ScenarioError(
                src, "metrics.sum_period", f"must be a whole multiple of Ts = {Ts!r} s", mt["sum_period"]
            )
    if "event_time" not in mkw:
        starts = [p.start for p in (*rho.pulses, *d_u.pulses) if p.start <= T]  # a pulse after T never acts
        if starts:
            mkw["event_time"] = min(starts)
    elif not 0.0 <= mkw["event_time"] <= T:
        raise ScenarioError(src, "metrics.event_time", f"must be within [0, T = {T}]", mt["event_time"])
    metrics = MetricSpec(**mkw)

    return Scenario(
        name, description, source, doc, plant, x0, T, Ts, n_sub, seed, reference, rho, d_u, sensor, actuator,
        controllers, metrics,
    )  # fmt: skip


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Read, merge (``base``), override (dotted keys) and validate a scenario file."""
    doc = load_document(path)
    for k, v in (overrides or {}).items():
        apply_override(doc, k, v, str(path))
    return parse_scenario(doc, str(path))
