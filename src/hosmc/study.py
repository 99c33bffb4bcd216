"""Robustness studies as data: grids and Monte Carlo over scenario parameters, resumable, local or on Dask.

A study file (TOML, strict like scenario files; every key in ``docs/studies.md``) names a base scenario,
the controllers to compare and what varies::

    [study]
    name = "monte_carlo_setpoint"
    base = "../scenarios/setpoint.toml"     # relative to the study file
    controllers = ["apid_tosmc", "apid_sosmc", "atosmc"]
    mode = "monte_carlo"                     # or "grid"
    samples = 1000                           # Monte Carlo draws (grid: repeats of each grid point)
    seed = 2022
    chunk_size = 300                         # runs per result chunk

    [set.actuator]                           # optional: a partial scenario merged over the base
    loe_onset = 3.0

    [[vary]]
    key = "plant.true.mc"                    # any dotted scenario key
    dist = "relative"                        # uniform (low, high) | normal (mean, std) | relative (pct)
    pct = 30.0                               # | integers (low, high); grid: values = [...] | linspace

Runs. Sample ``j`` is grid point ``g = j // samples`` (C order over the grid entries, the first slowest)
and repeat ``r = j % samples``; its random values are drawn from
``SeedSequence(seed, spawn_key=(r, entry))``, one independent stream per repeat and ``[[vary]]`` entry,
so they depend only on the study seed and the sample, never on chunking, workers or backend, and every
grid point sees the same draws (common random numbers). Every controller runs every sample:
``run_id = j * n_controllers + controller index``. A run is the base document, the ``[set]`` table, the
sample's overrides (:func:`hosmc.scenario.apply_override`), then :func:`hosmc.scenario.parse_scenario` and
:meth:`~hosmc.scenario.Scenario.setup`. Varying ``plant.true.*`` keeps the controller's nominal model at
the base scenario's values (the study writes them all into ``plant.nominal``), so the variation is a
model error as in the paper's Eq. (2). Every sample is validated before anything runs.

Output directory::

    study.json            the resolved study and its hash (a sweep refuses to resume a different study)
    chunks/*.parquet      one file per finished chunk, written atomically, reused on rerun
    runs.parquet          one row per run, sorted by run id: run_id, sample, point, repeat, controller,
                          every varied value, status, status_code, t_fail, every metric
    summary.csv, .md      per controller: stable share, median / 90th percentile / worst IAE, ISE, TV
    levels.csv            grid studies: stable share per controller and grid level
    plots/*.png           metric distributions per controller; stable share against each grid level

An interrupted sweep rerun with the same command computes only the missing chunks; the final
``runs.parquet`` is byte-identical to that of an uninterrupted run, whatever the backend, the number of
workers or the chunk size.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import hashlib
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .batch import max_workers, run_batch
from .controllers import REGISTRY as CONTROLLERS
from .metrics import MetricSpec
from .results import STATUS_NAMES, atomic_write_text
from .scenario import (
    Scenario,
    ScenarioError,
    _merge,
    _number,
    apply_override,
    controller_names,
    load_document,
    parse_scenario,
    read_toml,
)

__all__ = [
    "Vary",
    "Study",
    "SweepResult",
    "load_study",
    "parse_study",
    "run_chunk",
    "run_sweep",
    "summarize",
    "add_sweep_arguments",
    "sweep_command",
    "SUMMARY_METRICS",
]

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
#: Metrics the summary reports (TV is the chattering: total variation over the chattering window).
SUMMARY_METRICS: tuple[str, ...] = ("IAE", "ISE", "TV")
_RESERVED_COLUMNS = ("run_id", "sample", "point", "repeat", "controller", "status", "status_code", "t_fail")
_META_HASH = b"hosmc.study_hash"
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
    a, b : float
        Distribution parameters: (low, high), (mean, std), (pct, nominal value) or (low, high).
    """

    index: int
    key: str
    label: str
    values: tuple[Any, ...] | None = None
    dist: str | None = None
    a: float = math.nan
    b: float = math.nan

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
        return int(g.integers(int(self.a), int(self.b), endpoint=True))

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
        doc = copy.deepcopy(self.document)
        for k, v in self.sample_values(j).items():
            apply_override(doc, k, v, self.source)
        return parse_scenario(doc, self.source)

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


def _int(src: str, key: str, v: Any, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ScenarioError(src, key, "expected an integer", v)
    if v < lo:
        raise ScenarioError(src, key, f"must be >= {lo}", v)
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
        if kinds == {"number"} and any(isinstance(v, float) for v in vals):
            vals = [float(v) for v in vals]
        for v in vals:
            if isinstance(v, float) and not math.isfinite(v):
                raise ScenarioError(src, f"{key}.values", "values must be finite", v)
        return tuple(vals)
    ls = entry["linspace"]
    if not isinstance(ls, list) or len(ls) != 3:
        raise ScenarioError(src, f"{key}.linspace", "expected [start, stop, count]", ls)
    a = _finite(src, f"{key}.linspace", ls[0])
    b = _finite(src, f"{key}.linspace", ls[1])
    n = _int(src, f"{key}.linspace", ls[2], 1)
    return tuple(float(x) for x in np.linspace(a, b, n))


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
    if len(parts) < 2 or not all(parts):
        raise ScenarioError(src, f"{key}.key", "expected a dotted scenario key such as 'plant.true.mc'", dotted)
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
        a = _int(src, f"{key}.low", entry["low"], 0 if dotted == "scenario.seed" else -(2**62))
        b = _int(src, f"{key}.high", entry["high"], a)
        return Vary(i, dotted, label, dist=dist, a=float(a), b=float(b))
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
    if dist == "normal" and not b >= 0.0:
        raise ScenarioError(src, f"{key}.std", "must be >= 0", entry["std"])
    return Vary(i, dotted, label, dist=dist, a=a, b=b)


def load_study(path: str | os.PathLike[str], *, validate: bool = True) -> Study:
    """Read and validate a study file (see the module docstring); errors are one-line ScenarioErrors."""
    p = Path(path)
    doc = read_toml(p, "study file")
    return parse_study(doc, str(path), p.parent, validate=validate)


def parse_study(
    doc: dict[str, Any], source: str, root: str | os.PathLike[str] = ".", *, validate: bool = True
) -> Study:
    """Validate a study document; ``root`` is the directory ``base`` is relative to.

    With ``validate`` (default) every sample's scenario is parsed once, so that a value the scenario
    rejects is reported, naming the ``[[vary]]`` entry and the sample, before anything runs.
    """
    src = source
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
    name = _str(src, "study.name", st["name"])
    if not name or any(c in name for c in "/\\\0"):
        raise ScenarioError(src, "study.name", "must be a non-empty name without path separators", name)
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
    )
    if validate:
        _validate_samples(study)
    return study


def _validate_samples(study: Study) -> None:
    """Parse every sample's scenario; the first one rejected names the vary entry, the sample and the value."""
    for j in range(study.n_samples):
        try:
            study.scenario(j)
        except ScenarioError as err:
            vals = study.sample_values(j)
            hit = next((v for v in study.vary if err.key == v.key or err.key.startswith(v.key + ".")), None)
            if hit is None:
                hit = next((v for v in study.vary if v.key.startswith(err.key)), None)
            if hit is not None:
                raise ScenarioError(
                    study.source,
                    f"vary.{hit.index}",
                    f"'{hit.key}' = {vals[hit.key]!r} (sample {j}) is rejected by the scenario: {err.problem}",
                ) from None
            raise ScenarioError(
                study.source, "vary", f"sample {j} ({vals}) is rejected by the scenario: {err}"
            ) from None


# -- running chunks -----------------------------------------------------------------------------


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


def columns_of(study: Study) -> list[tuple[str, str]]:
    """``(name, type)`` of every column of ``runs.parquet``, in order."""
    cols = [("run_id", "int64"), ("sample", "int64"), ("point", "int64"), ("repeat", "int64"), ("controller", "string")]
    cols += list(_vary_types(study).items())
    cols += [("status", "string"), ("status_code", "int8"), ("t_fail", "float64")]
    cols += [(m, "float64") for m in MetricSpec.NAMES]
    return cols


@dataclass
class _Chunk:
    """The prepared runs of one chunk and its columns other than the results."""

    start: int
    stop: int
    setups: list[Any]
    specs: list[MetricSpec]
    cols: dict[str, Any]


def _prepare_chunk(study: Study, start: int, stop: int) -> _Chunk:
    """Parse the samples of runs ``start .. stop-1`` and prepare their setups (pure Python, holds the GIL)."""
    nc = len(study.controllers)
    rids = np.arange(start, stop, dtype=np.int64)
    samples = rids // nc
    cidx = rids % nc
    setups = []
    specs = []
    values: dict[str, list[Any]] = {v.key: [] for v in study.vary}
    cache: dict[int, tuple[Scenario, dict[str, Any]]] = {}
    for j, c in zip(samples.tolist(), cidx.tolist(), strict=True):
        if j not in cache:
            cache = {j: (study.scenario(j), study.sample_values(j))}  # runs are sample-major: keep one
        sc, vals = cache[j]
        setups.append(sc.setup(study.controllers[c]))
        specs.append(sc.metrics)
        for k, v in vals.items():
            values[k].append(v)
    cols: dict[str, Any] = {
        "run_id": rids,
        "sample": samples,
        "point": samples // study.repeats,
        "repeat": samples % study.repeats,
        "controller": [study.controllers[c] for c in cidx.tolist()],
    }
    return _Chunk(start, stop, setups, specs, cols | values)


def _compute_chunk(ch: _Chunk, workers: int, specialize: bool) -> dict[str, Any]:
    """Simulate a prepared chunk (the compiled kernel releases the GIL) and add the result columns."""
    res = run_batch(ch.setups, metrics=ch.specs, workers=workers, specialize=specialize)
    cols = dict(ch.cols)
    cols["status"] = [STATUS_NAMES[s] for s in res.status.tolist()]
    cols["status_code"] = res.status
    cols["t_fail"] = res.t_fail
    for m in MetricSpec.NAMES:
        cols[m] = res.metrics[m]
    return cols


def run_chunk(study: Study, start: int, stop: int, workers: int = 1, specialize: bool = False) -> dict[str, Any]:
    """Simulate runs ``start .. stop-1`` of ``study``; return their columns (see :func:`columns_of`).

    Module-level and deterministic, so a Dask worker can run it: the result depends only on the study and
    the run ids. ``workers`` threads (1: the serial kernel, safe inside a multi-threaded worker).
    """
    return _compute_chunk(_prepare_chunk(study, start, stop), workers, specialize)


def _run_local(
    study: Study,
    todo: list[tuple[int, int]],
    workers: int,
    specialize: bool,
    finished: Callable[[int, int, dict[str, Any]], None],
) -> None:
    """Chunks in order, pipelined: the next chunk's scenarios are parsed (Python) while the current one is
    simulated (compiled, in a helper thread, without the GIL); results are written in order."""
    with ThreadPoolExecutor(1, thread_name_prefix="hosmc-sweep") as pool:
        running: tuple[int, int, Any] | None = None
        for a, b in todo:
            ch = _prepare_chunk(study, a, b)
            if running is not None:
                finished(running[0], running[1], running[2].result())
            running = (a, b, pool.submit(_compute_chunk, ch, workers, specialize))
        if running is not None:
            finished(running[0], running[1], running[2].result())


def _table(study: Study, cols: dict[str, Any]) -> Any:
    import pyarrow as pa

    types = {"int64": pa.int64(), "int8": pa.int8(), "float64": pa.float64(), "string": pa.string(), "bool": pa.bool_()}
    spec = columns_of(study)
    arrays = [
        pa.array(np.asarray(cols[n]) if t != "string" else [str(x) for x in cols[n]], type=types[t]) for n, t in spec
    ]
    schema = pa.schema([pa.field(n, types[t]) for n, t in spec], metadata={_META_HASH: study.hash.encode()})
    return pa.Table.from_arrays(arrays, schema=schema)


def _write_parquet(table: Any, path: Path) -> None:
    """Write atomically (temporary file + rename) with fixed settings, so equal tables give equal bytes."""
    import pyarrow.parquet as pq

    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    pq.write_table(table.combine_chunks(), tmp, compression="zstd", row_group_size=1 << 20)
    os.replace(tmp, path)


def _chunk_name(a: int, b: int) -> str:
    return f"chunk-{a:010d}-{b:010d}.parquet"


def _read_chunk(study: Study, path: Path) -> tuple[int, int] | None:
    """``(start, stop)`` of a chunk file that is complete and belongs to this study, else None."""
    import pyarrow.parquet as pq

    try:
        a_s, b_s = path.stem.split("-")[1:3]
        a, b = int(a_s), int(b_s)
        pf = pq.ParquetFile(path)
        meta = pf.schema_arrow.metadata or {}
        if meta.get(_META_HASH) != study.hash.encode() or pf.metadata.num_rows != b - a:
            return None
        if [f.name for f in pf.schema_arrow] != [n for n, _ in columns_of(study)]:
            return None
        rid = pf.read(columns=["run_id"]).column(0).to_numpy()
        if not np.array_equal(rid, np.arange(a, b)):
            return None
        return a, b
    except Exception:  # noqa: BLE001 - a half-written or foreign file is simply recomputed
        return None


def _plan(study: Study, chunk_dir: Path, chunk_size: int) -> tuple[list[tuple[int, int]], int]:
    """Chunks still to run, and the number of runs already done (valid chunk files are kept)."""
    for tmp in chunk_dir.glob(".chunk-*.tmp*"):
        tmp.unlink(missing_ok=True)  # left by a killed process
    done: list[tuple[int, int]] = []
    for f in sorted(chunk_dir.glob("chunk-*.parquet")):
        rng_ = _read_chunk(study, f)
        if rng_ is None or rng_[1] > study.n_runs or any(rng_[0] < b and a < rng_[1] for a, b in done):
            f.unlink(missing_ok=True)  # invalid, foreign or overlapping: recompute that range
            continue
        done.append(rng_)
    done.sort()
    todo = []
    cur = 0
    for a, b in [*done, (study.n_runs, study.n_runs)]:
        while cur < a:  # split the gap at multiples of the chunk size
            nxt = min(a, (cur // chunk_size + 1) * chunk_size)
            todo.append((cur, nxt))
            cur = nxt
        cur = max(cur, b)
    return todo, sum(b - a for a, b in done)


@dataclass
class SweepResult:
    """What :func:`run_sweep` did and where it wrote it."""

    out: Path
    runs: Path
    summary_csv: Path
    summary_md: Path
    n_runs: int
    computed: int
    wall_time_s: float
    plots: list[Path] = dataclasses.field(default_factory=list)

    @property
    def runs_per_s(self) -> float:
        return self.computed / self.wall_time_s if self.wall_time_s > 0 else math.nan


def _study_json(study: Study, chunk_size: int) -> str:
    d = {
        "hash": study.hash,
        "source": study.source,
        "description": study.description,
        "n_runs": study.n_runs,
        "n_samples": study.n_samples,
        "chunk_size": chunk_size,
        "study": study.describe(),
    }
    return json.dumps(d, indent=2, sort_keys=True, default=str) + "\n"


def _check_out(study: Study, out: Path, chunk_size: int) -> None:
    sj = out / "study.json"
    if sj.exists():
        try:
            old = json.loads(sj.read_text()).get("hash")
        except (OSError, ValueError):
            old = None
        if old != study.hash:
            raise ScenarioError(
                str(sj),
                "hash",
                f"the output directory holds a different study ({old!r:.20}); use another --out or delete it",
                study.hash[:16],
            )
    out.mkdir(parents=True, exist_ok=True)
    (out / "chunks").mkdir(exist_ok=True)
    atomic_write_text(sj, _study_json(study, chunk_size))


def run_sweep(
    study: Study,
    out: str | os.PathLike[str],
    *,
    backend: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    chunk_size: int | None = None,
    specialize: bool = False,
    progress: bool = True,
    plots: bool = True,
    on_chunk: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Run (or resume) a study and write its results (see the module docstring for the layout).

    Parameters
    ----------
    study : Study
        From :func:`load_study`.
    out : path
        Output directory; a rerun into it computes only the chunks that are missing.
    backend : {"local", "dask"}
        ``local``: chunks one after another in this process, each a multi-threaded batch. ``dask``: chunks
        as tasks on a dask.distributed cluster (a LocalCluster of ``workers`` single-threaded processes
        unless ``scheduler`` is given).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``); dask backend only.
    workers : int, optional
        Local: threads (default every core). Dask LocalCluster: worker processes (default every core).
    chunk_size : int, optional
        Runs per chunk (default: the study's ``chunk_size``); it does not change the results.
    specialize : bool
        Use the per-process specialised loop (faster steps, a few seconds of compilation per controller and
        process) instead of the disk-cached one. Results are identical.
    progress : bool
        Show a progress bar (runs done, rate, ETA) on stderr.
    plots : bool
        Write the plots.
    on_chunk : callable, optional
        Called as ``on_chunk(start, stop)`` after each chunk file is written (monitoring, tests).

    Returns
    -------
    SweepResult
    """
    t0 = time.perf_counter()
    if backend not in ("local", "dask"):
        raise ScenarioError("--backend", "backend", "must be 'local' or 'dask'", backend)
    if scheduler is not None and backend != "dask":
        raise ScenarioError("--scheduler", "scheduler", "needs --backend dask", scheduler)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ScenarioError("--workers", "workers", "must be an integer >= 1", workers)
    if backend == "local" and workers is not None and workers > max_workers():
        raise ScenarioError(
            "--workers", "workers", f"at most {max_workers()} threads here (NUMBA_NUM_THREADS)", workers
        )
    cs = study.chunk_size if chunk_size is None else chunk_size
    if isinstance(cs, bool) or not isinstance(cs, int) or cs < 1:
        raise ScenarioError("--chunk-size", "chunk_size", "must be an integer >= 1", cs)
    outp = Path(out)
    _check_out(study, outp, cs)
    chunk_dir = outp / "chunks"
    todo, done = _plan(study, chunk_dir, cs)
    bar = _progress(study, done, progress)
    try:
        if todo:

            def finished(a: int, b: int, cols: dict[str, Any]) -> None:
                _write_parquet(_table(study, cols), chunk_dir / _chunk_name(a, b))
                bar.update(b - a)
                if on_chunk is not None:
                    on_chunk(a, b)

            if backend == "local":
                _run_local(study, todo, max_workers() if workers is None else workers, specialize, finished)
            else:
                _run_dask(study, todo, scheduler, workers, specialize, finished)
    finally:
        bar.close()
    runs = _assemble(study, outp, chunk_dir)
    summary_csv, summary_md = summarize(study, runs, outp)
    pl = _plots(study, runs, outp) if plots else []
    wall = time.perf_counter() - t0
    return SweepResult(outp, runs, summary_csv, summary_md, study.n_runs, study.n_runs - done, wall, pl)


def _progress(study: Study, done: int, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=study.n_runs,
        initial=done,
        unit="run",
        desc=study.name,
        disable=None if enabled else True,  # None: shown on a terminal, silent in logs and pipes
        file=sys.stderr,
        smoothing=0.1,
        dynamic_ncols=True,
    )


def _run_dask(
    study: Study,
    todo: list[tuple[int, int]],
    scheduler: str | None,
    workers: int | None,
    specialize: bool,
    finished: Callable[[int, int, dict[str, Any]], None],
) -> None:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ScenarioError(
            "--backend", "backend", "'dask' needs the optional extra: pip install 'hosmc[dask]'", "dask"
        ) from None
    cluster = None
    if scheduler is None:
        n = workers or os.cpu_count() or 1
        # one single-threaded process per core: each chunk runs the serial kernel, numba never nests
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        st = client.scatter(study, broadcast=True)
        spans: dict[str, tuple[int, int]] = {}
        pending = []
        for a, b in todo:
            # retries: a task whose worker died is rescheduled (the scheduler also does so on its own)
            f = client.submit(
                run_chunk, st, a, b, 1, specialize, key=f"hosmc-{study.hash[:12]}-{a}-{b}", retries=3, pure=False
            )
            spans[f.key] = (a, b)
            pending.append(f)
        for fut, cols in as_completed(pending, with_results=True):
            a, b = spans[fut.key]
            finished(a, b, cols)
            fut.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _assemble(study: Study, out: Path, chunk_dir: Path) -> Path:
    """Concatenate the chunk files in run-id order into ``runs.parquet`` (atomically); check completeness."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted(chunk_dir.glob("chunk-*.parquet"))
    tables = [pq.read_table(f) for f in files]
    table = pa.concat_tables(tables) if tables else _table(study, {n: [] for n, _ in columns_of(study)})
    rid = table.column("run_id").to_numpy()
    if not np.array_equal(rid, np.arange(study.n_runs)):
        raise RuntimeError(f"{out}: chunks do not cover runs 0..{study.n_runs - 1} exactly once; rerun the sweep")
    table = table.replace_schema_metadata({_META_HASH: study.hash.encode()})
    path = out / "runs.parquet"
    _write_parquet(table, path)
    return path


# -- summary and plots --------------------------------------------------------------------------


def _stats(x: np.ndarray) -> tuple[float, float, float]:
    """Median, 90th percentile (linear interpolation) and worst (max) of the finite values; NaN if none."""
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return math.nan, math.nan, math.nan
    return float(np.median(x)), float(np.percentile(x, 90.0)), float(np.max(x))


def _label(name: str) -> str:
    cls = CONTROLLERS[name]
    return f"{cls.LABEL} (reconstruction)" if cls.RECONSTRUCTION else cls.LABEL


def _load_runs(runs: Path, columns: Sequence[str]) -> dict[str, np.ndarray]:
    import pyarrow.parquet as pq

    t = pq.read_table(runs, columns=list(columns))
    return {c: t.column(c).to_numpy(zero_copy_only=False) for c in columns}


def summary_rows(study: Study, runs: Path) -> list[dict[str, Any]]:
    """Per controller: runs, stable share, settled share, and median / p90 / worst of IAE, ISE and TV.

    *Stable* = status ``ok`` (reached the horizon inside the valid region, finite). *Settled* = stable and
    ``|e|`` inside the scenario's settling band until the end (finite ``settling_time``). The metric
    statistics are over the stable runs: a run that fell has no meaningful IAE over the horizon.
    """
    d = _load_runs(runs, ["controller", "status_code", "settling_time", *SUMMARY_METRICS])
    rows = []
    for c in study.controllers:
        sel = d["controller"] == c
        ok = sel & (d["status_code"] == 0)
        n = int(sel.sum())
        row: dict[str, Any] = {
            "controller": c,
            "label": _label(c),
            "runs": n,
            "stable": int(ok.sum()),
            "stable_share": ok.sum() / n if n else math.nan,
            "settled_share": (ok & np.isfinite(d["settling_time"])).sum() / n if n else math.nan,
        }
        for m in SUMMARY_METRICS:
            med, p90, worst = _stats(d[m][ok])
            row[f"{m}_median"], row[f"{m}_p90"], row[f"{m}_worst"] = med, p90, worst
        rows.append(row)
    return rows


def level_rows(study: Study, runs: Path) -> list[dict[str, Any]]:
    """Grid studies, per grid entry, level and controller: stable and settled share, and the median IAE
    and TV of the stable runs (a level can keep every run stable and still degrade it)."""
    keys = [v.key for v in study.grid]
    d = _load_runs(runs, ["controller", "status_code", "settling_time", "IAE", "TV", *keys])
    rows = []
    for v in study.grid:
        for level in v.values:  # type: ignore[union-attr]
            at = d[v.key] == level
            for c in study.controllers:
                sel = at & (d["controller"] == c)
                ok = sel & (d["status_code"] == 0)
                n = int(sel.sum())
                rows.append(
                    {
                        "key": v.key,
                        "value": level,
                        "controller": c,
                        "runs": n,
                        "stable_share": ok.sum() / n if n else math.nan,
                        "settled_share": (ok & np.isfinite(d["settling_time"])).sum() / n if n else math.nan,
                        "IAE_median": _stats(d["IAE"][ok])[0],
                        "TV_median": _stats(d["TV"][ok])[0],
                    }
                )
    return rows


def _csv(rows: list[dict[str, Any]]) -> str:
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(rows[0]) if rows else [])
    for r in rows:
        w.writerow([repr(float(v)) if isinstance(v, float | np.floating) else v for v in r.values()])
    return buf.getvalue()


def _fmt(v: Any) -> str:
    if isinstance(v, float | np.floating):
        return "-" if not math.isfinite(v) else f"{v:.4g}"
    return str(v)


def summarize(study: Study, runs: str | os.PathLike[str], out: str | os.PathLike[str]) -> tuple[Path, Path]:
    """Write ``summary.csv`` and ``summary.md`` (and ``levels.csv`` for a grid) from ``runs.parquet``."""
    runs, out = Path(runs), Path(out)
    rows = summary_rows(study, runs)
    csv_path, md_path = out / "summary.csv", out / "summary.md"
    atomic_write_text(csv_path, _csv(rows))
    lines = [
        f"# Study `{study.name}`",
        "",
        study.description or "",
        "",
        f"{study.n_runs} runs: {len(study.controllers)} controllers x {study.n_samples} samples "
        f"({study.mode}, seed {study.seed}); base scenario `{study.base}`; study hash `{study.hash[:16]}`.",
        "Stable = the run reached its horizon inside the valid region (status ok); settled = stable and the error "
        "inside the settling band until the end. IAE, ISE and TV (chattering: total variation of u over the "
        "chattering window) are over the stable runs: median / 90th percentile / worst.",
        "",
        "| controller | runs | stable | settled | IAE med | IAE p90 | IAE worst | ISE med | ISE p90 | ISE worst "
        "| TV med | TV p90 | TV worst |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        cells = [r["label"], str(r["runs"]), f"{100 * r['stable_share']:.1f}%", f"{100 * r['settled_share']:.1f}%"]
        cells += [_fmt(r[f"{m}_{s}"]) for m in SUMMARY_METRICS for s in ("median", "p90", "worst")]
        lines.append("| " + " | ".join(cells) + " |")
    if study.grid:
        lv = level_rows(study, runs)
        atomic_write_text(out / "levels.csv", _csv(lv))
        for v in study.grid:
            lines += [
                "",
                f"Against `{v.key}` ({v.label}): stable share / median IAE of the stable runs",
                "",
                "| " + v.label + " | " + " | ".join(_label(c) for c in study.controllers) + " |",
                "|---:|" + "---:|" * len(study.controllers),
            ]
            for level in v.values:  # type: ignore[union-attr]
                at = {r["controller"]: r for r in lv if r["key"] == v.key and r["value"] == level}
                cells = [f"{100 * at[c]['stable_share']:.1f}% / {_fmt(at[c]['IAE_median'])}" for c in study.controllers]
                lines.append(f"| {_fmt(level)} | " + " | ".join(cells) + " |")
    atomic_write_text(md_path, "\n".join(lines) + "\n")
    return csv_path, md_path


def _plots(study: Study, runs: Path, out: Path) -> list[Path]:
    """Metric distributions (empirical CDFs) per controller; stable share against each grid level."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    pdir = out / "plots"
    pdir.mkdir(exist_ok=True)
    d = _load_runs(runs, ["controller", "status_code", *MetricSpec.NAMES, *(v.key for v in study.grid)])
    written = []
    names = [m for m in MetricSpec.NAMES if np.isfinite(d[m]).any()]
    ncol = 3
    nrow = math.ceil(len(names) / ncol)
    fig = Figure(figsize=(4.2 * ncol, 3.2 * nrow), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    for ax, m in zip(axes, names, strict=False):
        for c in study.controllers:
            sel = (d["controller"] == c) & (d["status_code"] == 0)
            x = np.sort(d[m][sel][np.isfinite(d[m][sel])])
            if len(x):
                ax.step(x, np.arange(1, len(x) + 1) / len(x), where="post", label=_label(c))
        finite = d[m][np.isfinite(d[m])]
        if len(finite) and finite.min() > 0 and finite.max() / finite.min() > 100:
            ax.set_xscale("log")
        ax.set_xlabel(m)
        ax.set_ylabel("share of stable runs <= x")
        ax.grid(alpha=0.3)
    for ax in axes[len(names) :]:
        ax.set_visible(False)
    axes[0].legend(fontsize="small")
    fig.suptitle(f"{study.name}: distribution of each metric over the stable runs")
    p = pdir / "distributions.png"
    fig.savefig(p, dpi=110)
    written.append(p)
    if study.grid:
        lv = level_rows(study, runs)
        fig = Figure(figsize=(11.0, 3.6 * len(study.grid)), layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(len(study.grid), 2, squeeze=False)
        for (ax, ax2), v in zip(axes, study.grid, strict=True):
            levels = list(v.values)  # type: ignore[arg-type]
            xs = levels if _value_type(levels) in ("int64", "float64") else list(range(len(levels)))
            for c in study.controllers:
                rows = [
                    next(r for r in lv if r["key"] == v.key and r["value"] == x and r["controller"] == c)
                    for x in levels
                ]
                ax.plot(xs, [r["stable_share"] for r in rows], marker="o", label=_label(c))
                ax2.plot(xs, [r["IAE_median"] for r in rows], marker="o", label=_label(c))
            for a_ in (ax, ax2):
                if xs is not levels:
                    a_.set_xticks(xs, [str(x) for x in levels])
                a_.set_xlabel(v.label)
                a_.grid(alpha=0.3)
            ax.set_ylabel("stable share")
            ax.set_ylim(-0.03, 1.03)
            ax2.set_ylabel("median IAE of the stable runs")
            ax2.set_yscale("log")
            ax.legend(fontsize="small")
        fig.suptitle(f"{study.name}: share of runs that stayed stable, and how well they did")
        p = pdir / "stable_share.png"
        fig.savefig(p, dpi=110)
        written.append(p)
    return written


# -- command line -------------------------------------------------------------------------------


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``hosmc sweep`` to ``parser``."""
    parser.add_argument("study", help="study file (TOML; see docs/studies.md)")
    parser.add_argument("--out", metavar="DIR", default=None, help="output directory (default: results/<study name>)")
    parser.add_argument(
        "--backend",
        choices=("local", "dask"),
        default="local",
        help="local: this process, all cores (default); dask: a dask.distributed cluster",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="address of a running Dask scheduler (default: start a LocalCluster)",
    )
    parser.add_argument(
        "--workers",
        metavar="N",
        type=int,
        default=None,
        help="local: threads; Dask LocalCluster: worker processes (default: every core)",
    )
    parser.add_argument(
        "--chunk-size",
        metavar="RUNS",
        type=int,
        default=None,
        help="runs per result chunk (default: the study's chunk_size); results do not depend on it",
    )
    parser.add_argument(
        "--specialize",
        action="store_true",
        help="compile the loop specialised per controller: faster steps, slower start (same results)",
    )
    parser.add_argument("--no-plots", action="store_true", help="do not write plots")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def sweep_command(args: argparse.Namespace) -> int:
    """Run ``hosmc sweep``: validate the study, run or resume it, write the results; return the exit code."""
    study = load_study(args.study)
    out = Path(args.out) if args.out else Path("results") / study.name
    t0 = time.perf_counter()
    try:
        res = run_sweep(
            study,
            out,
            backend=args.backend,
            scheduler=args.scheduler,
            workers=args.workers,
            chunk_size=args.chunk_size,
            specialize=args.specialize,
            progress=not args.quiet,
            plots=not args.no_plots,
        )
    except KeyboardInterrupt:
        n = len(list((out / "chunks").glob("chunk-*.parquet"))) if (out / "chunks").is_dir() else 0
        print(
            f"hosmc sweep: interrupted after {time.perf_counter() - t0:.1f} s; {n} chunk file(s) kept in "
            f"{out / 'chunks'}; rerun the same command to resume",
            file=sys.stderr,
        )
        raise
    rate = f", {res.runs_per_s:.0f} runs/s" if res.computed else ""
    print(f"{study.name}: {res.n_runs} runs ({res.computed} computed) in {res.wall_time_s:.1f} s{rate}")
    for r in summary_rows(study, res.runs):
        print(
            f"  {r['label']:<30} stable {100 * r['stable_share']:5.1f}%  IAE median {_fmt(r['IAE_median'])}  "
            f"p90 {_fmt(r['IAE_p90'])}  worst {_fmt(r['IAE_worst'])}"
        )
    print(
        f"wrote {res.runs}, {res.summary_csv}, {res.summary_md}" + (f", {len(res.plots)} plot(s)" if res.plots else "")
    )
    return 0
