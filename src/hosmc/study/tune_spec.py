"""The ``[tune]`` table of a study file: what is tuned, within which bounds, for which cost (``docs/tuning.md``).

A tuning study is a study file (:mod:`hosmc.study.spec`) with one more table. The study's draws are the
*training set*: every candidate runs on all of them. The *held-out set* is the same study drawn with
another seed (``test_seed``), so its random draws differ from the training ones; the optimiser never sees
it. Example::

    [tune]
    controller = "apid_tosmc"      # a registered controller
    budget = 60                    # candidate evaluations (Optuna trials)
    batch = 4                      # candidates asked at once, evaluated in one batch call
    sampler = "cmaes"              # or "tpe"
    seed = 1                       # of the sampler
    test_seed = 2                  # of the held-out draws (default: the study seed + 1)
    test_samples = 64              # held-out draws (default: the study's samples)
    aggregate = "mean_worst"       # cost of a candidate: mean + worst_weight * worst over the runs
    worst_weight = 0.5             # ... or aggregate = "cvar", cvar_level = 0.9 (mean of the worst 10 %)
    penalty = 1e3                  # cost of a run that failed (diverged, left the valid region)

    [tune.cost]                    # weights of metrics of hosmc.metrics (MetricSpec.NAMES)
    IAE = 1.0
    saturated_share = 0.5

    [tune.params.k3]               # a tuned parameter: bounds, and log scale for a gain spanning decades
    low = 1.0
    high = 500.0
    log = true

Without ``[tune.params]`` the controller's default search space is tuned: the ``TUNE_SPACE`` its class
declares where it is defined (:data:`DEFAULT_SPACES` lists them). On a plant with several axes each of its fields
is one dimension for every channel where the channels start from one value, else one per channel (``lam.0``,
``lam.1``), each from its channel's start (:meth:`_Group.default_names`). Every key is checked here, before
anything runs: an error is one line naming the file, the key and the value.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..controllers import REGISTRY as CONTROLLERS
from ..metrics import NORM_ROW_NAN, MetricSpec
from ..realism import Estimator
from ..scenario import ScenarioError, _table, read_toml
from ..validation import MISSING, ParameterError, bounds_problem
from .spec import Study, _canonical, _finite, _int, _str, parse_study

__all__ = [
    "Param", "TuneSpec", "TuneWork", "MAX_TUNE_SAMPLES", "MAX_PREPARED_RUNS", "DEFAULT_SPACES", "default_space",
    "load_tune", "parse_tune", "channel_values", "with_values", "SAMPLERS", "AGGREGATES", "ESTIMATOR_PARAMS",
    "ESTIMATOR_PREFIX",
]  # fmt: skip

SAMPLERS = ("cmaes", "tpe")
AGGREGATES = ("mean_worst", "cvar")
_TUNE_KEYS = {
    "controller", "budget", "batch", "sampler", "seed", "test_seed", "test_samples", "aggregate", "worst_weight",
    "cvar_level", "penalty", "cost", "params",
}  # fmt: skip
_PARAM_KEYS = {"low", "high", "log"}
#: Largest budget (trials) of one tuning run; each trial is a batch over the whole training set.
MAX_BUDGET = 100_000
#: Largest number of candidates asked at once.
MAX_BATCH = 1024

def default_space(controller: str) -> dict[str, tuple[float, float, bool]]:
    """The default search space of a registered controller, declared where it is defined (its class's
    ``TUNE_SPACE``, built-in or plug-in); an empty dict when it declares none."""
    own = getattr(CONTROLLERS[controller], "TUNE_SPACE", None)
    return dict(own) if isinstance(own, dict) else {}


class _Spaces(Mapping[str, dict[str, tuple[float, float, bool]]]):
    """``{controller: default_space(controller)}`` over the registered controllers that declare one, read
    from the registry on every access (a view, not a second table)."""

    def __getitem__(self, name: str) -> dict[str, tuple[float, float, bool]]:
        space = default_space(name) if name in CONTROLLERS else {}
        if not space:
            raise KeyError(name)
        return space

    def __iter__(self) -> Iterator[str]:
        return iter([n for n in CONTROLLERS if default_space(n)])

    def __len__(self) -> int:
        return sum(1 for _ in self)


#: The default search spaces of the registered controllers (each class's ``TUNE_SPACE``).
DEFAULT_SPACES: Mapping[str, dict[str, tuple[float, float, bool]]] = _Spaces()


@dataclass(frozen=True)
class Param:
    """One tuned parameter: a numeric field of the controller and its bounds (in the field's unit)."""

    name: str
    low: float
    high: float
    log: bool

    def describe(self) -> dict[str, Any]:
        return {"low": self.low, "high": self.high, "log": self.log}


@dataclass(frozen=True)
class TuneSpec:
    """A validated tuning study: the training and held-out studies and the ``[tune]`` table.

    Attributes
    ----------
    source : str
        The study file.
    controller : str
        The tuned controller.
    params : tuple of Param
        The tuned parameters, in file order (or the default space's order).
    start : dict of str to float
        The starting value of every tuned parameter: the base scenario's (with the study's ``[set]``).
    cost : dict of str to float
        Metric weights (names of :attr:`hosmc.metrics.MetricSpec.NAMES`).
    aggregate : {"mean_worst", "cvar"}
    worst_weight : float
        ``w`` of ``mean + w * worst`` (>= 0).
    cvar_level : float
        ``alpha`` in [0, 1) of CVaR: the mean of the worst ``1 - alpha`` share of the runs.
    penalty : float
        Cost of one failed run (> 0); it must exceed the cost of any acceptable run.
    budget, batch, seed : int
        Trials, candidates per round, sampler seed.
    sampler : {"cmaes", "tpe"}
    train, test : Study
        The training study (the file's draws) and the held-out one (``test_seed``, ``test_samples``).
    root : str
        The directory the study's ``base`` is relative to.
    set_table : dict
        The study file's ``[set]`` table (``best.toml`` applies it over the base scenario).
    hash : str
        SHA-256 of everything that determines the trials (a tuning run resumes only the same hash).
    """

    source: str
    controller: str
    params: tuple[Param, ...]
    start: dict[str, float]
    cost: dict[str, float]
    aggregate: str
    worst_weight: float
    cvar_level: float
    penalty: float
    budget: int
    batch: int
    seed: int
    sampler: str
    train: Study
    test: Study
    root: str
    set_table: dict[str, Any]
    hash: str

    def describe(self) -> dict[str, Any]:
        """Plain data of the ``[tune]`` table as resolved (hashed, with the two studies' hashes)."""
        return {
            "controller": self.controller,
            "params": {p.name: p.describe() for p in self.params},
            "start": self.start,
            "cost": self.cost,
            "aggregate": self.aggregate,
            "worst_weight": self.worst_weight,
            "cvar_level": self.cvar_level,
            "penalty": self.penalty,
            "budget": self.budget,
            "batch": self.batch,
            "seed": self.seed,
            "sampler": self.sampler,
            "train": {"hash": self.train.hash, "samples": self.train.n_samples, "seed": self.train.seed},
            "test": {"hash": self.test.hash, "samples": self.test.n_samples, "seed": self.test.seed},
        }


def _bool(src: str, key: str, v: Any) -> bool:
    if not isinstance(v, bool):
        raise ScenarioError(src, key, "expected true or false", v)
    return v


#: Tunable fields of the estimator (``[tune.params.estimator.L]``): its real-valued ones (``order`` is an
#: integer and ``kind``, ``discretization`` are options: fix them in ``[set.estimator]``).
ESTIMATOR_PARAMS = tuple(f.name for f in dataclasses.fields(Estimator) if "float" in str(f.type))
#: Estimator kinds whose behaviour the tunable fields change.
_USES_L = ("levant",)
#: The prefix of a tuned name that sets a field of the estimator (``estimator.L``, ``estimator.L.1``).
ESTIMATOR_PREFIX = "estimator."


def _by_channel(name: str, spec: Any) -> dict[str, Any]:
    """``{name: spec}``, with each channel table of ``spec`` (``[tune.params.lam.1]``) as ``{name.I: table}``: a
    table that holds both the bounds and channel tables gives both names (which :meth:`_Group.check` refuses)."""
    if not isinstance(spec, dict):
        return {name: spec}
    channels = {k: v for k, v in spec.items() if k.isdigit() and isinstance(v, dict)}
    rest = {k: v for k, v in spec.items() if k not in channels}
    return ({name: rest} if rest or not channels else {}) | {f"{name}.{k}": v for k, v in channels.items()}


def _flatten_params(src: str, table: dict[str, Any]) -> dict[str, Any]:
    """``[tune.params]`` with the estimator's nested table ``estimator.NAME`` as names ``"estimator.NAME"`` and
    a table of channel tables ``NAME.I`` (``[tune.params.lam.1]``, ``[tune.params.estimator.L.1]``) as names
    ``"NAME.I"``."""
    out: dict[str, Any] = {}
    for name, spec in table.items():
        if name == "estimator":
            est = _table(src, "tune.params.estimator", spec)
            if not est or not all(isinstance(v, dict) for v in est.values()):
                raise ScenarioError(src, "tune.params.estimator", "expected one table per tuned field of the "
                                    f"estimator, e.g. [tune.params.estimator.L] (fields: "
                                    f"{', '.join(ESTIMATOR_PARAMS)})", spec)  # fmt: skip
            for k, v in est.items():
                out.update(_by_channel(f"{ESTIMATOR_PREFIX}{k}", v))
        else:
            out.update(_by_channel(name, spec))
    return out


def _parts(name: str) -> tuple[str, str, str]:
    """``(prefix, field, channel)`` of a tuned name: ``"lam"`` -> ("", lam, ""), ``"lam.1"`` -> ("", lam, 1),
    ``"estimator.L.1"`` -> ("estimator.", L, 1)."""
    prefix = ESTIMATOR_PREFIX if name.startswith(ESTIMATOR_PREFIX) else ""
    field, _, i = name[len(prefix) :].partition(".")
    return prefix, field, i


def channel_values(values: Mapping[str, float], n: int, prefix: str = "") -> list[dict[str, float]]:
    """The fields of each of ``n`` channels from a candidate's values: of the controller's laws (``prefix``
    "") or of the estimators (``prefix`` :data:`ESTIMATOR_PREFIX`). A name ``P`` sets ``P`` of every channel,
    ``P.I`` of channel ``I`` only; on a plant with one axis ``n`` is 1 and no name has a channel."""
    out: list[dict[str, float]] = [{} for _ in range(n)]
    for k, v in values.items():
        p, field, i = _parts(k)
        if p == prefix:
            for c in range(n) if not i else (int(i),):
                out[c][field] = v
    return out


def with_values(objs: tuple[Any, ...], values: Mapping[str, float], prefix: str = "") -> tuple[Any, ...]:
    """Each channel's object of ``objs`` (laws, or estimators with ``prefix`` :data:`ESTIMATOR_PREFIX`) with
    its fields of a candidate's ``values`` (:func:`channel_values`); an object without one is kept as it is.
    Raises the ParameterError of an object that refuses its values."""
    own = channel_values(values, len(objs), prefix)
    return tuple(dataclasses.replace(o, **ch) if ch else o for o, ch in zip(objs, own, strict=True))


@dataclass(frozen=True)
class _Group:
    """What one kind of tuned name sets, with the rules every name of it must pass (:meth:`check`): the
    controller's laws (names ``P``, ``P.I``) or the estimators (``estimator.P``, ``estimator.P.I``).

    Attributes
    ----------
    prefix : str
        ``""`` (the controller) or :data:`ESTIMATOR_PREFIX`.
    objs : tuple
        The starting object of each channel (one on a plant with one axis, or for a law on the whole state).
    per_channel : bool
        Names may address a channel (a plant with several axes).
    what, owner : str
        In errors: whose field it is (``"controller 'smc'"``, ``"the estimator"``) and who refuses a bound
        (``"the controller"``, ``"the estimator"``).
    """

    prefix: str
    objs: tuple[Any, ...]
    per_channel: bool
    what: str
    owner: str

    def field_problem(self, field: str) -> str:
        """Why ``field`` cannot be tuned ("" if it can)."""
        cls = type(self.objs[0])
        names = {f.name for f in dataclasses.fields(cls)}
        if self.prefix:  # the estimator: its real-valued fields
            if field in ESTIMATOR_PARAMS:
                return ""
            why = "is not a field" if field not in names else "cannot be tuned (an integer or an option)"
            return (f"{why} of the estimator; tunable fields: {', '.join(ESTIMATOR_PARAMS)} (fix the others in "
                    "[set.estimator])")
        numeric = cls.numeric_fields()
        if field in numeric:
            return ""
        why = "is an option, not a number" if field in cls.OPTIONS else "is not a parameter"
        return f"{why} of {self.what}; numeric parameters: {', '.join(numeric)}"

    def check(self, src: str, key: str, name: str, tuned: set[str]) -> None:
        """Refuse ``name`` (``key`` in errors) unless its field can be tuned on the channels it names, from one
        starting value where it names every channel, and is not also tuned per channel / for every channel
        (``tuned``: the names before it)."""
        _, field, i = _parts(name)
        problem = self.field_problem(field)
        if problem:
            raise ScenarioError(src, key, problem)
        n = len(self.objs)
        if i and not self.per_channel:
            raise ScenarioError(src, key, "names a channel, but the scenario's plant has one axis (tune "
                                f"'{self.prefix}{field}' itself)")  # fmt: skip
        if i and (not (i.isascii() and i.isdigit()) or int(i) >= n):
            raise ScenarioError(src, key, f"channel must be an integer below {n} (the plant's axes)", i)
        channels = range(n) if not i else (int(i),)
        if self.prefix:  # the estimator of each channel it tunes must have the field
            for c in channels:
                kind = self.objs[c].kind
                if kind not in _USES_L:
                    where = f" of channel {c}" if self.per_channel else ""
                    raise ScenarioError(src, key, f"tunes the estimator, but the scenario's estimator{where} is "
                                        f"'{kind}', which has no {field}; set [set.estimator] kind = 'levant'",
                                        kind)  # fmt: skip
        if not i and not self.one_start(field):
            raise ScenarioError(src, key, f"tunes one value for every channel, but the channels start from "
                                f"different values {self.starts(field)}; tune "
                                f"{', '.join(self.channel_names(field))} instead")  # fmt: skip
        base = f"{self.prefix}{field}"
        if i and base in tuned or not i and any(o.startswith(f"{base}.") for o in tuned):
            raise ScenarioError(src, key, f"is tuned both for every channel ('{base}') and per channel")

    def starts(self, field: str) -> list[Any]:
        """The starting value of ``field`` on each channel."""
        return [getattr(o, field) for o in self.objs]

    def one_start(self, field: str) -> bool:
        """Whether every channel starts ``field`` from one value: the condition for one name (``P``) to tune it on
        every channel; otherwise each channel is tuned from its own start (``P.I``)."""
        return len(set(self.starts(field))) <= 1

    def channel_names(self, field: str) -> list[str]:
        """The name of ``field`` of each channel (``P.0``, ``P.1``, ...)."""
        return [f"{self.prefix}{field}.{c}" for c in range(len(self.objs))]

    def default_names(self, field: str) -> list[str]:
        """The names that tune ``field`` on every channel in a default search space: the field itself where the
        channels start from one value (as a name ``P`` must, :meth:`check`), else one name per channel, each
        from its own start, with the field's bounds (never one channel's start taken for all)."""
        return [f"{self.prefix}{field}"] if self.one_start(field) else self.channel_names(field)

    def replaced(self, values: Mapping[str, float]) -> tuple[Any, ...]:
        """The object of each channel with the group's fields of ``values`` (a ParameterError if refused)."""
        return with_values(self.objs, values, self.prefix)

    def start(self, name: str) -> float:
        """The starting value of a tuned name of the group (channel 0's where it names every channel)."""
        _, field, i = _parts(name)
        return float(getattr(self.objs[int(i or 0)], field))


def _groups(controller: str, sc: Any) -> dict[str, _Group]:
    """The two groups of tuned names of ``controller`` on the starting scenario ``sc``, by prefix."""
    vector = sc.is_vector
    laws = tuple(sc.laws[controller]) if vector else (sc.controllers[controller],)
    ests = tuple(sc.estimator) if vector else (sc.estimator,)
    return {"": _Group("", laws, vector, f"controller '{controller}'", "the controller"),
            ESTIMATOR_PREFIX: _Group(ESTIMATOR_PREFIX, ests, vector, "the estimator", "the estimator")}  # fmt: skip


def _params(src: str, controller: str, table: Any, groups: dict[str, _Group]) -> tuple[Param, ...]:
    """The tuned parameters, each checked against its group (:func:`_groups`)."""
    if table is MISSING:
        space = default_space(controller)
        if not space:
            raise ScenarioError(
                src, "tune.params", f"is required: controller '{controller}' has no default search space", MISSING
            )
        out_d: list[Param] = []
        seen: set[str] = set()
        for field, (lo, hi, lg) in space.items():
            for name in groups[""].default_names(field):  # the names an explicit table would give, checked alike
                groups[""].check(src, f"tune.params.{name}", name, seen)
                seen.add(name)
                out_d.append(Param(name, float(lo), float(hi), bool(lg)))
        out = tuple(out_d)
    else:
        table = _table(src, "tune.params", table)
        if not table:
            raise ScenarioError(src, "tune.params", "names no parameter; leave it out for the default search space")
        out_l = []
        tuned: set[str] = set()
        for name, spec in _flatten_params(src, table).items():
            key = f"tune.params.{name}"
            groups[_parts(name)[0]].check(src, key, name, tuned)
            tuned.add(name)
            spec = _table(src, key, spec)
            for k in spec:
                if k not in _PARAM_KEYS:
                    raise ScenarioError(
                        src, f"{key}.{k}", f"unknown key; valid keys here: {', '.join(sorted(_PARAM_KEYS))}"
                    )
            for k in ("low", "high"):
                if k not in spec:
                    raise ScenarioError(src, f"{key}.{k}", "is required")
            lo = _finite(src, f"{key}.low", spec["low"])
            hi = _finite(src, f"{key}.high", spec["high"])
            log = _bool(src, f"{key}.log", spec.get("log", False))
            problem = bounds_problem(lo, hi, log)
            if problem:
                raise ScenarioError(src, f"{key}.{problem[0]}", problem[1], spec[problem[0]])
            out_l.append(Param(name, lo, hi, log))
        out = tuple(out_l)
    # each bound must be a value the controller (the estimator) accepts, with the other parameters at their start
    for p in out:
        group = groups[_parts(p.name)[0]]
        for which, v in (("low", p.low), ("high", p.high)):
            try:
                group.replaced({p.name: v})
            except ParameterError as err:
                raise ScenarioError(
                    src, f"tune.params.{p.name}.{which}", f"is refused by {group.owner}: {err.parameter} must "
                    f"{err.problem}", v,
                ) from None  # fmt: skip
    return out


def _cost(src: str, table: Any, study: Study) -> dict[str, float]:
    """The metric weights; the names are ``study``'s metric columns (:attr:`Study.metric_columns`): for a plant
    with several axes ``NAME.LABEL`` (a channel's metric) or ``NAME`` (the norm row)."""
    if table is MISSING:
        return {"IAE": 1.0}
    table = _table(src, "tune.cost", table)
    out = {}
    for name, w in _flatten_cost(table).items():
        key = f"tune.cost.{name}"
        if name not in study.metric_columns:
            if study.is_vector:
                raise ScenarioError(src, key, f"unknown metric; valid: NAME.LABEL (a channel's metric, labels "
                                    f"{', '.join(study.channels)}) or NAME (the norm row), NAME one of "
                                    f"{', '.join(MetricSpec.NAMES)}")  # fmt: skip
            raise ScenarioError(src, key, f"unknown metric; valid: {', '.join(MetricSpec.NAMES)}")
        if study.is_vector and name in NORM_ROW_NAN:
            raise ScenarioError(src, key, f"is not defined on the norm row (NaN there); name a channel's, e.g. "
                                f"{name}.{study.channels[0]}")  # fmt: skip
        x = _finite(src, key, w)
        if x < 0.0:
            raise ScenarioError(src, key, "must be a weight >= 0", w)
        out[name] = x
    if not any(w > 0.0 for w in out.values()):
        raise ScenarioError(src, "tune.cost", "needs at least one metric with a weight > 0", table)
    return out


def _flatten_cost(table: dict[str, Any]) -> dict[str, Any]:
    """``[tune.cost]`` with a table ``IAE = { q2 = 1.0 }`` (TOML's reading of ``IAE.q2 = 1.0``) as ``"IAE.q2"``."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, dict):
            out.update({f"{k}.{lab}": w for lab, w in v.items()})
        else:
            out[k] = v
    return out


#: Largest work of one tuning run without ``allow_large`` (``--allow-large``): simulated samples in all runs
#: (about 3 h on two cores at the batch engine's ~5e6 samples/s per core, BENCHMARKS.md section 3) ...
MAX_TUNE_SAMPLES = 10**11
#: ... and prepared runs held at once (about 4 KiB each, measured on the shipped tuning studies).
MAX_PREPARED_RUNS = 10**6
#: Rough rates of the estimate: samples per second and core, seconds to prepare one run, bytes per prepared run.
_RATE, _PREPARE_S, _SETUP_BYTES = 5e6, 5e-3, 4096


@dataclass(frozen=True)
class TuneWork:
    """The size of a tuning run, estimated before anything is prepared or simulated.

    Attributes
    ----------
    runs : int
        Simulated runs: ``budget`` candidates on every training draw, then the starting and the best
        parameters on the training and the held-out draws.
    samples : int
        Simulated samples of all runs (``runs`` x samples per run of the base scenario).
    prepared : int
        Prepared runs held in memory at once (the training and held-out sets, and a round's candidates).
    """

    runs: int
    samples: int
    prepared: int

    @classmethod
    def of(cls, budget: int, batch: int, train: Study, test: Study) -> TuneWork:
        sc = train.scenario(0)
        per_run = max(1, round(sc.T / sc.Ts))
        runs = budget * train.n_samples + 2 * (train.n_samples + test.n_samples)
        return cls(runs, runs * per_run, (1 + batch) * train.n_samples + test.n_samples)

    def describe(self) -> str:
        from ..batch import max_workers

        cores = max_workers()
        hours = (self.samples / (_RATE * cores) + self.prepared * _PREPARE_S) / 3600.0
        gib = self.prepared * _SETUP_BYTES / 2**30
        return (f"{self.runs:.3g} runs, {self.samples:.3g} simulated samples (~{hours:.3g} h on {cores} core(s)), "
                f"{self.prepared:.3g} runs prepared at once (~{gib:.3g} GiB)")  # fmt: skip

    def check(self, src: str, key: str, value: Any) -> None:
        """A ScenarioError saying the estimate if the work exceeds :data:`MAX_TUNE_SAMPLES` or
        :data:`MAX_PREPARED_RUNS`."""
        if self.samples > MAX_TUNE_SAMPLES or self.prepared > MAX_PREPARED_RUNS:
            raise ScenarioError(
                src, key, f"makes a tuning run of {self.describe()}, above the limit of {MAX_TUNE_SAMPLES:.0e} "
                f"samples and {MAX_PREPARED_RUNS:.0e} prepared runs; reduce it, or pass --allow-large "
                "(allow_large=True) to run it anyway", value,
            )  # fmt: skip


def load_tune(path: str | os.PathLike[str], *, validate: bool = True, allow_large: bool = False) -> TuneSpec:
    """Read and validate a tuning study file (a study file with a ``[tune]`` table)."""
    p = Path(path)
    doc = read_toml(p, "study file")
    return parse_tune(doc, str(path), p.parent, validate=validate, allow_large=allow_large)


def parse_tune(
    doc: dict[str, Any],
    source: str,
    root: str | os.PathLike[str] = ".",
    *,
    validate: bool = True,
    allow_large: bool = False,
) -> TuneSpec:
    """Validate a tuning study document; ``root`` is the directory its ``base`` is relative to.

    The training study is the document with ``study.controllers = [controller]``; the held-out study the
    same with ``study.seed = test_seed`` and ``study.samples = test_samples``. Its size (:class:`TuneWork`)
    is checked before every draw is validated: above :data:`MAX_TUNE_SAMPLES` simulated samples or
    :data:`MAX_PREPARED_RUNS` prepared runs it is refused, unless ``allow_large``.
    """
    src = source
    if "tune" not in doc:
        raise ScenarioError(src, "tune", "a [tune] table is required (this is a study file without one)")
    tt = _table(src, "tune", doc["tune"])
    for k in tt:
        if k not in _TUNE_KEYS:
            raise ScenarioError(src, f"tune.{k}", f"unknown key; valid keys here: {', '.join(sorted(_TUNE_KEYS))}")
    if "controller" not in tt:
        raise ScenarioError(src, "tune.controller", "is required (the controller to tune)")
    controller = _str(src, "tune.controller", tt["controller"])
    if controller not in CONTROLLERS:
        raise ScenarioError(src, "tune.controller", f"unknown controller; valid: {', '.join(sorted(CONTROLLERS))}",
                            controller)  # fmt: skip
    st = doc.get("study")
    if isinstance(st, dict) and "controllers" in st:
        given = st["controllers"]
        if not isinstance(given, list) or controller not in given:
            raise ScenarioError(src, "study.controllers", f"must include the tuned controller '{controller}'", given)
    if "budget" not in tt:
        raise ScenarioError(src, "tune.budget", "is required (the number of candidate evaluations)")
    budget = _int(src, "tune.budget", tt["budget"], 1, MAX_BUDGET)
    batch = _int(src, "tune.batch", tt.get("batch", 4), 1, MAX_BATCH)
    seed = _int(src, "tune.seed", tt.get("seed", 0), 0, 2**63 - 1)
    sampler = tt.get("sampler", "cmaes")
    if sampler not in SAMPLERS:
        raise ScenarioError(src, "tune.sampler", f"must be one of {', '.join(map(repr, SAMPLERS))}", sampler)
    aggregate = tt.get("aggregate", "mean_worst")
    if aggregate not in AGGREGATES:
        raise ScenarioError(src, "tune.aggregate", f"must be one of {', '.join(map(repr, AGGREGATES))}", aggregate)
    if aggregate == "cvar" and "worst_weight" in tt:
        raise ScenarioError(src, "tune.worst_weight", "belongs to aggregate = 'mean_worst', not 'cvar'")
    if aggregate == "mean_worst" and "cvar_level" in tt:
        raise ScenarioError(src, "tune.cvar_level", "belongs to aggregate = 'cvar', not 'mean_worst'")
    w = _finite(src, "tune.worst_weight", tt.get("worst_weight", 0.5))
    if w < 0.0:
        raise ScenarioError(src, "tune.worst_weight", "must be >= 0", tt["worst_weight"])
    level = _finite(src, "tune.cvar_level", tt.get("cvar_level", 0.9))
    if not 0.0 <= level < 1.0:
        raise ScenarioError(src, "tune.cvar_level", "must be in [0, 1) (0: the mean; 0.9: the worst 10 %)",
                            tt["cvar_level"])  # fmt: skip
    penalty = _finite(src, "tune.penalty", tt.get("penalty", 1e3))
    if not penalty > 0.0:
        raise ScenarioError(src, "tune.penalty", "must be > 0 (the cost of a failed run)", tt["penalty"])

    # the training study: the file's study, running the tuned controller only
    sdoc = {k: copy.deepcopy(v) for k, v in doc.items() if k != "tune"}
    if isinstance(sdoc.get("study"), dict):
        sdoc["study"]["controllers"] = [controller]
    # parsed without validating every draw first: the size of the work is checked before that work too
    train = parse_study(sdoc, src, root, validate=False)
    cost = _cost(src, tt.get("cost", MISSING), train)
    if not train.random:
        raise ScenarioError(
            src, "vary", "a tuning study needs at least one random entry ('dist'): the held-out set is a second "
            "draw of them (a grid alone would give the optimiser the held-out runs)",
        )  # fmt: skip
    test_seed = _int(src, "tune.test_seed", tt.get("test_seed", train.seed + 1), 0)
    if test_seed == train.seed:
        raise ScenarioError(src, "tune.test_seed", f"must differ from study.seed = {train.seed} (the held-out "
                            "draws would be the training draws)", test_seed)  # fmt: skip
    test_samples = _int(src, "tune.test_samples", tt.get("test_samples", train.repeats), 1)
    tdoc = copy.deepcopy(sdoc)
    tdoc["study"]["seed"], tdoc["study"]["samples"] = test_seed, test_samples
    test = parse_study(tdoc, src, root, validate=False)
    work = TuneWork.of(budget, batch, train, test)
    if not allow_large:
        work.check(src, "tune.test_samples" if test.n_samples > budget * train.n_samples else "tune.budget",
                   tt.get("test_samples", budget))  # fmt: skip
    if validate:
        train = parse_study(sdoc, src, root, validate=True)
        test = parse_study(tdoc, src, root, validate=True)

    groups = _groups(controller, train.scenario(0))
    params = _params(src, controller, tt.get("params", MISSING), groups)
    # a varied key that a tuned name sets (on any channel): controllers.NAME.FIELD[.I], estimator[.I].FIELD
    tuned = {_parts(p.name)[0] + _parts(p.name)[1] for p in params}
    for v in train.vary:
        parts = v.key.split(".")
        own = v.key.startswith(f"controllers.{controller}.") and parts[2] in tuned
        if own or parts[0] == "estimator" and f"{ESTIMATOR_PREFIX}{parts[-1]}" in tuned:
            raise ScenarioError(src, f"vary.{v.index}.key", "varies a parameter that is tuned", v.key)
    start = {p.name: groups[_parts(p.name)[0]].start(p.name) for p in params}
    root_s = str(Path(root).resolve())
    spec = TuneSpec(
        src, controller, params, start, cost, aggregate, w, level, penalty, budget, batch, seed, sampler, train,
        test, root_s, copy.deepcopy(doc.get("set", {})), "",
    )  # fmt: skip
    digest = hashlib.sha256(_canonical(spec.describe()).encode()).hexdigest()
    return dataclasses.replace(spec, hash=digest)


def is_within(spec: TuneSpec, values: dict[str, float]) -> bool:
    """Whether every value lies within its parameter's bounds."""
    return all(p.low <= values[p.name] <= p.high for p in spec.params)
