"""Study files: parsing and validation, the ``[[vary]]`` entries, and the rule that turns a sample id into
its values and its scenario (see :mod:`hosmc.study`)."""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__, code_fingerprint
from ..metrics import MetricSpec
from ..scenario import (
    Scenario,
    ScenarioError,
    _merge,
    _number,
    anchor_paths,
    apply_override,
    controller_names,
    load_document,
    load_sources,
    parse_scenario,
    read_toml,
)
from ..validation import ParameterError, check_name, short_repr
from ..vector_batch import channel_metric_names
from .progress import progress_bar

_STUDY_KEYS = {"name", "description", "base", "controllers", "mode", "samples", "seed", "chunk_size"}
_TOP_KEYS = {"study", "set", "vary"}
_DISTS: dict[str, tuple[str, ...]] = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "relative": ("pct",),
    "integers": ("low", "high"),
}
_VARY_KEYS = {"key", "label", "values", "linspace", "dist", "low", "high", "mean", "std", "pct"}
_MODES = ("grid", "monte_carlo")
#: A dotted key has at most this many parts (the deepest scenario key, ``disturbance.rho.sines.0.amplitude``,
#: has 5); a deeper one would only build a deeper document before the scenario rejects it.
_MAX_KEY_PARTS = 8
_KEY_PART = re.compile(r"^[A-Za-z0-9_]+$")
#: Largest number of parameter samples (grid points x repeats) of a study; each one is validated first.
MAX_STUDY_SAMPLES = 10**8
#: Largest number of values of one grid entry (``values`` or ``linspace``).
MAX_GRID_VALUES = 10**6
#: Bounds of ``dist = "integers"``: the ``int64`` column of ``runs.parquet``; draws are exact integers.
INT64_MIN, INT64_MAX = -(2**63), 2**63 - 1
#: Integers beyond this magnitude are not exact as floats (2^53), so they cannot join a list of floats.
_FLOAT_EXACT = 2**53


_DEFAULT_CHUNK = 256


# -- the study ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Vary:
    """One ``[[vary]]`` entry: a dotted scenario key and either grid values or a distribution.

    Attributes
    ----------
    index : int
        Position in the file (``vary.<index>`` in error messages; the random stream of the entry).
    key : str
        Dotted scenario key, e.g. ``"plant.true.mc"``.
    label : str
        Axis label for plots (default: the key).
    values : tuple or None
        Grid values (``values`` or ``linspace``); ``None`` for a distribution.
    dist : str or None
        ``"uniform"``, ``"normal"``, ``"relative"`` or ``"integers"``; ``None`` for a grid entry.
    a, b : float or int
        Distribution parameters: (low, high), (mean, std), (pct, nominal value) or, exact ints,
        (low, high) of ``integers``.
    """

    index: int
    key: str
    label: str
    values: tuple[Any, ...] | None = None
    dist: str | None = None
    a: float | int = math.nan
    b: float | int = math.nan

    @property
    def is_grid(self) -> bool:
        return self.values is not None

    def draw(self, seed: int, repeat: int) -> Any:
        """The entry's value for repeat ``repeat`` (its own stream: ``SeedSequence(seed, (repeat, index))``)."""
        g = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(repeat, self.index)))
        if self.dist == "uniform":
            return float(g.uniform(self.a, self.b))
        if self.dist == "normal":
            return float(g.normal(self.a, self.b))
        if self.dist == "relative":
            return float(self.b * (1.0 + g.uniform(-self.a / 100.0, self.a / 100.0)))
        # int64 bounds, exact: the draw never passes through a float
        return int(g.integers(int(self.a), int(self.b), endpoint=True, dtype=np.int64))

    def describe(self) -> dict[str, Any]:
        d: dict[str, Any] = {"key": self.key, "label": self.label}
        if self.is_grid:
            d["values"] = list(self.values)  # type: ignore[arg-type]
        else:
            d["dist"] = self.dist
            names = _DISTS[self.dist]  # type: ignore[index]
            d |= {names[0]: self.a}
            d |= {"nominal": self.b} if self.dist == "relative" else {names[1]: self.b}
        return d


@dataclass(frozen=True)
class Study:
    """A validated study: the document every run starts from and the rule that makes each run.

    Attributes
    ----------
    name, description : str
        From ``[study]``.
    source : str
        The study file (named in error messages).
    base : str
        The base scenario's path, relative to the study file.
    controllers : tuple of str
        Controllers compared; every sample runs each of them.
    mode : {"grid", "monte_carlo"}
    repeats : int
        Draws per grid point (``samples``; the number of draws in Monte Carlo mode).
    seed : int
        Seed of every draw.
    chunk_size : int
        Runs per result chunk (default of :func:`run_sweep`).
    document : dict
        Base scenario + ``[set]`` + controllers (+ the pinned nominal model): where every run starts.
    vary : tuple of Vary
        The ``[[vary]]`` entries, in file order.
    grid_shape : tuple of int
        Number of values of each grid entry (empty for Monte Carlo).
    metrics : MetricSpec
        The metric settings of ``document`` (each run uses those of its own scenario).
    hash : str
        SHA-256 of :meth:`describe`: everything that determines the runs, not how they are executed.
    channels : tuple of str
        The axis labels of a plant with several axes (``("q1", "q2")``); empty for a plant with one axis.
    """

    name: str
    description: str
    source: str
    base: str
    controllers: tuple[str, ...]
    mode: str
    repeats: int
    seed: int
    chunk_size: int
    document: dict[str, Any]
    vary: tuple[Vary, ...]
    grid_shape: tuple[int, ...]
    metrics: MetricSpec
    hash: str
    channels: tuple[str, ...] = ()

    @property
    def is_vector(self) -> bool:
        """True when the base scenario's plant has several axes (its runs are vector runs)."""
        return bool(self.channels)

    @property
    def metric_columns(self) -> tuple[str, ...]:
        """The metric columns of every run: :attr:`MetricSpec.NAMES` for a plant with one axis; for several
        axes ``NAME.LABEL`` per channel then ``NAME`` (the norm row), as :func:`hosmc.batch.run_batch` gives."""
        return tuple(channel_metric_names(self.channels)) if self.channels else MetricSpec.NAMES

    @property
    def n_points(self) -> int:
        """Grid points (1 for Monte Carlo)."""
        return int(np.prod(self.grid_shape)) if self.grid_shape else 1

    @property
    def n_samples(self) -> int:
        """Parameter samples: grid points x repeats."""
        return self.n_points * self.repeats

    @property
    def n_runs(self) -> int:
        """Runs: samples x controllers."""
        return self.n_samples * len(self.controllers)

    @property
    def grid(self) -> tuple[Vary, ...]:
        return tuple(v for v in self.vary if v.is_grid)

    @property
    def random(self) -> tuple[Vary, ...]:
        return tuple(v for v in self.vary if not v.is_grid)

    def sample_values(self, j: int) -> dict[str, Any]:
        """``{key: value}`` of sample ``j`` (grid values and draws), in ``[[vary]]`` order."""
        point, repeat = divmod(int(j), self.repeats)
        idx = np.unravel_index(point, self.grid_shape) if self.grid_shape else ()
        grid_vals = {v.key: v.values[int(i)] for v, i in zip(self.grid, idx, strict=True)}  # type: ignore[index]
        return {v.key: (grid_vals[v.key] if v.is_grid else v.draw(self.seed, repeat)) for v in self.vary}

    def scenario(self, j: int) -> Scenario:
        """The parsed scenario of sample ``j``."""
        return self.sample(j)[1]

    def sample(self, j: int) -> tuple[dict[str, Any], Scenario]:
        """:meth:`sample_values` and :meth:`scenario` of sample ``j``, its draws made once."""
        values = self.sample_values(j)
        doc = copy.deepcopy(self.document)
        for k, v in values.items():
            apply_override(doc, k, v, self.source)
        return values, parse_scenario(doc, self.source, owned=True)  # the copy is this sample's alone

    def describe(self) -> dict[str, Any]:
        """Plain data: everything that determines the runs (hashed into :attr:`hash`)."""
        return _describe(
            self.name, self.base, self.controllers, self.mode, self.repeats, self.seed, self.document, self.vary
        )


def _describe(
    name: str,
    base: str,
    controllers: Sequence[str],
    mode: str,
    repeats: int,
    seed: int,
    document: dict[str, Any],
    vary: Sequence[Vary],
) -> dict[str, Any]:
    return {
        "hosmc": __version__,
        "code": code_fingerprint(),  # a resumed sweep or tuning run never mixes two versions of the code
        "name": name,
        "base": base,
        "controllers": list(controllers),
        "mode": mode,
        "repeats": repeats,
        "seed": seed,
        "document": document,
        "vary": [v.describe() for v in vary],
    }


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str, allow_nan=True)


def _cut(text: str, limit: int = 80) -> str:
    """A long string from a file cut for an error message (the message must stay one readable line)."""
    return text if len(text) <= limit else text[: limit - 5] + "[...]"


def _int(src: str, key: str, v: Any, lo: int, hi: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ScenarioError(src, key, "expected an integer", v)
    if v < lo:
        raise ScenarioError(src, key, f"must be >= {lo}", v)
    if hi is not None and v > hi:
        raise ScenarioError(src, key, f"must be <= {hi}", v)
    return int(v)


def _str(src: str, key: str, v: Any) -> str:
    if not isinstance(v, str):
        raise ScenarioError(src, key, "expected a string", v)
    return v


def _finite(src: str, key: str, v: Any) -> float:
    x = _number(src, key, v)
    if not math.isfinite(x):
        raise ScenarioError(src, key, "must be finite", v)
    return x


def _nominal_value(sc: Scenario, key: str) -> Any:
    """The parsed base scenario's value at a dotted key (for ``relative``); raises KeyError/IndexError."""
    parts = key.split(".")
    top, rest = parts[0], parts[1:]
    if top == "plant" and len(rest) == 2 and rest[0] in ("true", "nominal"):
        obj = sc.plant.params if rest[0] == "true" else sc.plant.nominal
        return getattr(obj, rest[1])
    if top == "initial" and rest in (["x"], ["x_dot"]):
        return sc.x0[0 if rest == ["x"] else 1]
    if top in ("sensor", "actuator", "metrics") and len(rest) == 1:
        return getattr({"sensor": sc.sensor, "actuator": sc.actuator, "metrics": sc.metrics}[top], rest[0])
    if top == "controllers" and len(rest) == 2:
        return getattr(sc.controllers[rest[0]], rest[1])
    if top == "scenario" and len(rest) == 1 and rest[0] in ("T", "Ts", "n_sub", "seed"):
        return getattr(sc, rest[0])
    if top == "reference" and rest and rest[0] in ("offset", "steps", "ramps"):
        # the file's values: with steps or ramps the offset is their start level, not Signal.offset
        node: Any = sc.document.get("reference", {})
        if rest == ["offset"]:
            return _number(sc.source, key, node.get("offset", 0.0))
        if len(rest) != 3 or not rest[1].isdigit():
            raise KeyError(key)
        return _number(sc.source, key, node[rest[0]][int(rest[1])][rest[2]])
    sig = None
    if top == "reference":
        sig = sc.reference
    elif top == "disturbance" and rest and rest[0] in ("rho", "d_u"):
        sig, rest = (sc.rho if rest[0] == "rho" else sc.d_u), rest[1:]
    if sig is not None:
        if rest == ["offset"]:
            return sig.offset
        if len(rest) == 3 and rest[0] in ("sines", "pulses") and rest[1].isdigit():
            return getattr(getattr(sig, rest[0])[int(rest[1])], rest[2])
    raise KeyError(key)


def _grid_values(src: str, key: str, entry: dict[str, Any]) -> tuple[Any, ...]:
    if "values" in entry:
        vals = entry["values"]
        if not isinstance(vals, list) or not vals:
            raise ScenarioError(src, f"{key}.values", "expected a non-empty array", vals)
        kinds = {
            ("number" if isinstance(v, int | float) and not isinstance(v, bool) else type(v).__name__) for v in vals
        }
        if len(kinds) != 1 or not kinds <= {"number", "str", "bool"}:
            raise ScenarioError(src, f"{key}.values", "values must be all numbers, all strings or all booleans", vals)
        if len(vals) > MAX_GRID_VALUES:
            raise ScenarioError(src, f"{key}.values", f"has {len(vals)} values; at most {MAX_GRID_VALUES}")
        if kinds == {"number"} and any(isinstance(v, float) for v in vals):
            for v in vals:
                if isinstance(v, int) and abs(v) > _FLOAT_EXACT:
                    raise ScenarioError(
                        src, f"{key}.values", "mixes floats with an integer beyond 2^53 (not exact as a float)", v
                    )
            vals = [float(v) for v in vals]
        for v in vals:
            if isinstance(v, float) and not math.isfinite(v):
                raise ScenarioError(src, f"{key}.values", "values must be finite", v)
        _no_repeats(src, f"{key}.values", vals)
        return tuple(vals)
    ls = entry["linspace"]
    if not isinstance(ls, list) or len(ls) != 3:
        raise ScenarioError(src, f"{key}.linspace", "expected [start, stop, count]", ls)
    a = _finite(src, f"{key}.linspace", ls[0])
    b = _finite(src, f"{key}.linspace", ls[1])
    n = _int(src, f"{key}.linspace", ls[2], 1, MAX_GRID_VALUES)
    vals = [float(x) for x in np.linspace(a, b, n)]
    if not all(math.isfinite(x) for x in vals):
        raise ScenarioError(src, f"{key}.linspace", "gives values beyond the float range", ls)
    _no_repeats(src, f"{key}.linspace", vals)
    return tuple(vals)


def _no_repeats(src: str, key: str, vals: Sequence[Any]) -> None:
    """A grid level listed twice would run twice and count twice in ``levels.csv``: an error instead."""
    seen: set[Any] = set()
    for v in vals:
        k = (type(v), v)  # True is not 1 here, -0.0 is 0.0
        if k in seen:
            raise ScenarioError(src, key, "lists a value twice (each grid level once)", v)
        seen.add(k)


def _vary_entry(src: str, i: int, entry: Any, base_sc: Scenario) -> Vary:
    key = f"vary.{i}"
    if not isinstance(entry, dict):
        raise ScenarioError(src, key, "expected a table", entry)
    for k in entry:
        if k not in _VARY_KEYS:
            raise ScenarioError(src, f"{key}.{k}", f"unknown key; valid keys here: {', '.join(sorted(_VARY_KEYS))}")
    if "key" not in entry:
        raise ScenarioError(src, f"{key}.key", "is required (a dotted scenario key such as 'plant.true.mc')")
    dotted = _str(src, f"{key}.key", entry["key"])
    parts = dotted.split(".")
    if not 2 <= len(parts) <= _MAX_KEY_PARTS or not all(_KEY_PART.match(p) for p in parts):
        raise ScenarioError(
            src,
            f"{key}.key",
            f"expected a dotted scenario key such as 'plant.true.mc' (2 to {_MAX_KEY_PARTS} names of letters, digits "
            "and '_')",
            _cut(dotted),
        )
    if dotted in ("scenario.controllers", "scenario.name") or parts[0] == "base":
        raise ScenarioError(src, f"{key}.key", "cannot be varied (the study sets it)", dotted)
    label = _str(src, f"{key}.label", entry.get("label", dotted))
    forms = [f for f in ("values", "linspace", "dist") if f in entry]
    if len(forms) != 1:
        raise ScenarioError(src, key, "needs exactly one of 'values', 'linspace' or 'dist'", forms or None)
    if forms[0] != "dist":
        for k in ("low", "high", "mean", "std", "pct"):
            if k in entry:
                raise ScenarioError(src, f"{key}.{k}", "is a distribution parameter; this entry is a grid")
        return Vary(i, dotted, label, values=_grid_values(src, key, entry))
    dist = entry["dist"]
    if not isinstance(dist, str) or dist not in _DISTS:
        raise ScenarioError(src, f"{key}.dist", f"must be one of {', '.join(_DISTS)}", dist)
    need = _DISTS[dist]
    for k in ("low", "high", "mean", "std", "pct"):
        if k in entry and k not in need:
            raise ScenarioError(src, f"{key}.{k}", f"is not a parameter of dist '{dist}' (it takes {', '.join(need)})")
    for k in need:
        if k not in entry:
            raise ScenarioError(src, f"{key}.{k}", f"is required by dist '{dist}'")
    if dist == "integers":
        a = _int(src, f"{key}.low", entry["low"], 0 if dotted == "scenario.seed" else INT64_MIN, INT64_MAX)
        b = _int(src, f"{key}.high", entry["high"], a, INT64_MAX)
        return Vary(i, dotted, label, dist=dist, a=a, b=b)
    if dist == "relative":
        pct = _finite(src, f"{key}.pct", entry["pct"])
        if not pct > 0.0:
            raise ScenarioError(src, f"{key}.pct", "must be > 0 (percent)", entry["pct"])
        try:
            nominal = _nominal_value(base_sc, dotted)
        except (KeyError, IndexError, AttributeError):
            raise ScenarioError(
                src, f"{key}.key", "'relative' needs a numeric value of this key in the base scenario", dotted
            ) from None
        if isinstance(nominal, bool) or not isinstance(nominal, int | float) or not math.isfinite(nominal):
            raise ScenarioError(
                src, f"{key}.key", f"'relative' needs a finite number here, the base has {nominal!r}", dotted
            )
        return Vary(i, dotted, label, dist=dist, a=pct, b=float(nominal))
    a = _finite(src, f"{key}.{need[0]}", entry[need[0]])
    b = _finite(src, f"{key}.{need[1]}", entry[need[1]])
    if dist == "uniform" and not a <= b:
        raise ScenarioError(src, f"{key}.high", f"must be >= low = {a!r}", entry["high"])
    if dist == "uniform" and not math.isfinite(b - a):
        raise ScenarioError(src, f"{key}.high", f"high - low must be a finite number (low = {a!r})", entry["high"])
    if dist == "normal" and not b >= 0.0:
        raise ScenarioError(src, f"{key}.std", "must be >= 0", entry["std"])
    return Vary(i, dotted, label, dist=dist, a=a, b=b)


def load_study(path: str | os.PathLike[str], *, validate: bool = True, progress: bool = False) -> Study:
    """Read and validate a study file (see the module docstring); errors are one-line ScenarioErrors.

    ``progress`` shows a bar on stderr (on a terminal) while every sample is validated.
    """
    p = Path(path)
    doc = read_toml(p, "study file")
    return parse_study(doc, str(path), p.parent, validate=validate, progress=progress)


def parse_study(
    doc: dict[str, Any],
    source: str,
    root: str | os.PathLike[str] = ".",
    *,
    validate: bool = True,
    progress: bool = False,
) -> Study:
    """Validate a study document; ``root`` is the directory ``base`` is relative to.

    With ``validate`` (default) every sample's scenario is parsed once, so that a value the scenario
    rejects is reported, naming the ``[[vary]]`` entry and the sample, before anything runs.
    """
    src = source
    if "tune" in doc:  # a tuning study: its draws are run by hosmc tune, which reads [tune] too
        raise ScenarioError(src, "tune", "this is a tuning study (it has a [tune] table); run it with hosmc tune")
    for k in doc:
        if k not in _TOP_KEYS:
            raise ScenarioError(src, k, f"unknown key; valid keys here: {', '.join(sorted(_TOP_KEYS))}")
    st = doc.get("study")
    if not isinstance(st, dict):
        raise ScenarioError(src, "study", "a [study] table is required")
    for k in st:
        if k not in _STUDY_KEYS:
            raise ScenarioError(src, f"study.{k}", f"unknown key; valid keys here: {', '.join(sorted(_STUDY_KEYS))}")
    for req in ("name", "base", "mode"):
        if req not in st:
            raise ScenarioError(src, f"study.{req}", "is required")
    try:
        name = check_name("study", "name", st["name"])
    except ParameterError as err:  # the name becomes the output directory results/<name>
        raise ScenarioError(src, "study.name", f"must {err.problem}", st["name"]) from None
    description = _str(src, "study.description", st.get("description", ""))
    mode = st["mode"]
    if mode not in _MODES:
        raise ScenarioError(src, "study.mode", f"must be one of {', '.join(repr(m) for m in _MODES)}", mode)
    base_rel = _str(src, "study.base", st["base"])
    base_path = (Path(root) / base_rel).resolve()
    if not base_path.is_file():
        raise ScenarioError(src, "study.base", f"base scenario not found: {base_path}", base_rel)
    base_doc = load_document(base_path)  # errors name the base file
    base_sc = parse_scenario(base_doc, str(base_path))
    if isinstance(doc.get("set"), dict):  # [set] may name a plant or controllers by file, relative to the study
        anchor_paths(doc["set"], root)
        load_sources(doc["set"], src, prefix="set")
    ctrls = controller_names(src, "study.controllers", st.get("controllers", list(base_sc.controllers)))
    seed = _int(src, "study.seed", st.get("seed", 0), 0)
    chunk = _int(src, "study.chunk_size", st.get("chunk_size", _DEFAULT_CHUNK), 1)
    entries = doc.get("vary", [])
    if not isinstance(entries, list) or not entries:
        raise ScenarioError(src, "vary", "at least one [[vary]] entry is required")

    # the document every run starts from: base + [set] + the study's controllers
    document = copy.deepcopy(base_doc)
    set_tab = doc.get("set", {})
    if not isinstance(set_tab, dict):
        raise ScenarioError(src, "set", "expected a table (a partial scenario merged over the base)", set_tab)
    if "base" in set_tab:
        raise ScenarioError(src, "set.base", "is not allowed here; use study.base")
    for k, v in set_tab.items():
        # every part of a scenario is a table ([scenario], [plant], ...), or on a plant with several axes an array
        # of one table per channel or input ([[set.estimator]]): which parts take an array, and how many tables,
        # is the scenario's rule, checked when the merged document is parsed below
        if not isinstance(v, dict | list):
            raise ScenarioError(src, f"set.{k}", "expected a table (a part of a scenario, e.g. [set.scenario]) or an "
                                "array of tables (one per channel, e.g. [[set.estimator]])", v)  # fmt: skip
    if isinstance(set_tab.get("scenario"), dict) and "controllers" in set_tab["scenario"]:
        raise ScenarioError(src, "set.scenario.controllers", "is not allowed here; use study.controllers")
    _merge(document, set_tab)
    document.setdefault("scenario", {})["controllers"] = list(ctrls)
    ctab = document.get("controllers")
    if isinstance(ctab, dict):
        for c in list(ctab):
            if c not in ctrls and c not in set_tab.get("controllers", {}):
                del ctab[c]  # parameters of a base controller this study does not run
    try:
        set_sc = parse_scenario(document, src)
    except ScenarioError as err:
        top = err.key.split(".")[0]
        key = (
            f"set.{err.key}"
            if top in set_tab
            else ("study.controllers" if top in ("scenario", "controllers") else err.key)
        )
        raise ScenarioError(src, key, err.problem, err.value) from None
    if set_sc.is_vector:
        _expand_channel_keys(src, entries, document, set_sc)
    vary = tuple(_vary_entry(src, i, e, set_sc) for i, e in enumerate(entries))
    seen: dict[str, int] = {}
    for v in vary:
        if v.key in seen:
            raise ScenarioError(src, f"vary.{v.index}.key", f"is already varied by vary.{seen[v.key]}", v.key)
        seen[v.key] = v.index
    grid = [v for v in vary if v.is_grid]
    rand = [v for v in vary if not v.is_grid]
    if mode == "monte_carlo":
        if grid:
            raise ScenarioError(
                src,
                f"vary.{grid[0].index}",
                "mode 'monte_carlo' needs a 'dist' in every entry (values/linspace make a grid)",
            )
        if "samples" not in st:
            raise ScenarioError(src, "study.samples", "is required in mode 'monte_carlo'")
        repeats = _int(src, "study.samples", st["samples"], 1)
    else:
        if not grid:
            raise ScenarioError(src, "vary", "mode 'grid' needs at least one entry with 'values' or 'linspace'")
        if rand and "samples" not in st:
            raise ScenarioError(
                src, "study.samples", "is required when a grid study has 'dist' entries (random draws per grid point)"
            )
        repeats = _int(src, "study.samples", st.get("samples", 1), 1)
    if any(v.key.startswith("plant.true.") for v in vary):
        # pin the controller's model: without it the nominal parameters would follow the true ones
        nominal = dataclasses.asdict(set_sc.plant.nominal)
        pinned = document.setdefault("plant", {}).setdefault("nominal", {})
        for k, val in nominal.items():
            pinned.setdefault(k, val)
    grid_shape = tuple(len(v.values) for v in grid)  # type: ignore[arg-type]
    n_samples = math.prod(grid_shape) * repeats
    if n_samples > MAX_STUDY_SAMPLES:
        raise ScenarioError(
            src,
            "study.samples",
            f"the study has {n_samples} samples ({' x '.join(map(str, grid_shape)) or '1'} grid point(s) x "
            f"{repeats}); at most {MAX_STUDY_SAMPLES}",
            repeats,
        )
    base_str = os.path.relpath(base_path, Path(root).resolve()) if root else str(base_path)
    desc = _describe(name, base_str, ctrls, mode, repeats, seed, document, vary)
    digest = hashlib.sha256(_canonical(desc).encode()).hexdigest()
    study = Study(
        name,
        description,
        src,
        base_str,
        tuple(ctrls),
        mode,
        repeats,
        seed,
        chunk,
        document,
        vary,
        grid_shape,
        set_sc.metrics,
        digest,
        tuple(set_sc.plant.labels) if set_sc.is_vector else (),
    )
    if validate:
        _validate_samples(study, progress)
    return study


def _expand_channel_keys(src: str, entries: Any, document: dict[str, Any], sc: Scenario) -> None:
    """A vary key ``controllers.NAME.PARAM.I`` varies channel ``I``'s value of a per-channel law parameter:
    where the document holds one value for every channel (or none: the law's default), it becomes an array of
    that value per channel, so the key addresses one entry (the other channels keep their value)."""
    if not isinstance(entries, list):
        return
    for e in entries:
        key = e.get("key") if isinstance(e, dict) else None
        parts = key.split(".") if isinstance(key, str) else []
        if len(parts) != 4 or parts[0] != "controllers" or not parts[3].isdigit() or parts[1] not in sc.laws:
            continue
        laws = sc.laws[parts[1]]
        if not all(hasattr(law, parts[2]) for law in laws):
            continue  # the scenario names the unknown parameter when the sample is parsed
        table = document.setdefault("controllers", {}).setdefault(parts[1], {})
        if isinstance(table, dict) and not isinstance(table.get(parts[2]), list):
            table[parts[2]] = [getattr(law, parts[2]) for law in laws]


def _validate_samples(study: Study, progress: bool = False) -> None:
    """Parse every sample's scenario; the first one rejected names the vary entry, the sample and the value."""
    with progress_bar(study.n_samples, f"{study.name}: validating", "sample", progress) as bar:
        for j in range(study.n_samples):
            _validate_sample(study, j)
            bar.update(1)


def _validate_sample(study: Study, j: int) -> None:
    try:
        study.scenario(j)
    except ScenarioError as err:
        vals = study.sample_values(j)
        hit = next((v for v in study.vary if err.key == v.key or err.key.startswith(v.key + ".")), None)
        if hit is None and err.key:
            hit = next((v for v in study.vary if v.key.startswith(err.key + ".")), None)
        if hit is not None:
            raise ScenarioError(
                study.source,
                f"vary.{hit.index}",
                f"{short_repr(hit.key)} = {short_repr(vals[hit.key])} (sample {j}) is rejected by the scenario: "
                f"{err.problem}",
            ) from None
        where = f"key '{err.key}': " if err.key else ""
        raise ScenarioError(
            study.source, "vary", f"sample {j} ({short_repr(vals)}) is rejected by the scenario: {where}{err.problem}"
        ) from None


def _value_type(values: Sequence[Any]) -> str:
    if all(isinstance(v, bool) for v in values):
        return "bool"
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return "int64"
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return "float64"
    return "string"


def _vary_types(study: Study) -> dict[str, str]:
    out = {}
    for v in study.vary:
        if v.is_grid:
            out[v.key] = _value_type(v.values)  # type: ignore[arg-type]
        else:
            out[v.key] = "int64" if v.dist == "integers" else "float64"
    return out
