"""A fair comparison: every controller with its own (tuned) parameters on the same held-out draws, paired.

The held-out set of each paper experiment is a Monte Carlo study around it (``studies/heldout/<key>.toml``:
plant parameters, disturbance amplitude, initial angle and force drawn around the paper's values), the
same draws for every controller (common random numbers, :mod:`hosmc.study`). Each controller runs with its
parameter set (``params[name]``, the ``[controllers.NAME]`` table of a tuning result such as
``best.toml``; the registered defaults where none is given) on every draw, in **one batch call per
controller** (:func:`hosmc.batch.run_batch`), which also holds the rounding-level reruns
(:mod:`hosmc.paper.envelope`) of the first few draws that measure each metric's numerical sensitivity.

APID-TOSMC is then compared with each other controller on each metric by :func:`hosmc.stats.compare_paired`:
the mean of the per-draw differences with a seeded bootstrap interval, a tie when the interval covers 0 or
the mean difference is within the numerical sensitivity (the measured relative spreads of the two
controllers times their means: conservative, since a mean over draws averages the noise of single runs).
Draws on which either controller failed are left out of that pair's comparison and counted.

A held-out set must not be the set the parameters were tuned on: :func:`compare_on_heldout` refuses a study
whose seed is the training study's (``training_seed``), and :func:`with_draws` makes new draws of the same
distribution.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..batch import run_batch
from ..controllers import REGISTRY as CONTROLLERS
from ..resources import study_dir
from ..scenario import Scenario, ScenarioError, apply_override, parse_scenario, read_toml
from ..stats import DEFAULT_CONFIDENCE, DEFAULT_RESAMPLES, DEFAULT_SEED, Verdict, compare_paired, envelope
from ..study.spec import Study, _canonical, load_study
from .data import PROPOSED
from .envelope import perturbed_setups
from .fmt import footnotes, g, label, md_table, verdict_text

__all__ = [
    "FAIR_CONTROLLERS",
    "FAIR_METRICS",
    "HELDOUT_STUDIES",
    "heldout_study",
    "with_draws",
    "read_parameters",
    "PairedComparison",
    "compare_on_heldout",
    "fair_markdown",
    "PairedSpec",
    "run_paired",
    "write_draws",
    "budget_changes",
    "budget_headline",
    "trimmed_mean",
    "TRIM",
    "DRAW_COLUMNS",
]

#: The controllers of the fair comparison: APID-TOSMC, its two baselines and the two textbook laws.
FAIR_CONTROLLERS: tuple[str, ...] = ("apid_tosmc", "apid_sosmc", "atosmc", "smc", "super_twisting")
#: The metrics compared (names of :func:`hosmc.metrics.evaluate`; lower is better for each).
FAIR_METRICS: tuple[str, ...] = ("IAE", "ITAE", "ISE", "TV")
#: The held-out study of each paper experiment, relative to :func:`hosmc.resources.study_dir`.
HELDOUT_STUDIES: dict[str, str] = {
    "setpoint": "heldout/setpoint.toml",
    "path_following": "heldout/path_following.toml",
}


def heldout_study(key: str, *, directory: str | os.PathLike[str] | None = None) -> Study:
    """The held-out study of paper experiment ``key`` (``"setpoint"``, ``"path_following"``)."""
    if key not in HELDOUT_STUDIES:
        raise ScenarioError("held-out set", "scenario", f"no held-out study; known: {', '.join(HELDOUT_STUDIES)}", key)
    root = Path(directory) if directory is not None else study_dir()
    return load_study(root / HELDOUT_STUDIES[key])


def with_draws(study: Study, *, seed: int | None = None, samples: int | None = None) -> Study:
    """The same study (base, controllers, distributions) with other draws: another ``seed`` and/or number of
    ``samples`` (Monte Carlo draws). Draw ``j`` depends only on the seed and ``j``, so fewer samples are the
    first draws of the full set."""
    if study.mode != "monte_carlo":
        raise ScenarioError(study.source, "study.mode", "new draws need a Monte Carlo study", study.mode)
    s = dataclasses.replace(
        study,
        seed=study.seed if seed is None else int(seed),
        repeats=study.repeats if samples is None else int(samples),
    )
    if s.repeats < 2:
        raise ScenarioError(study.source, "study.samples", "a paired comparison needs at least 2 draws", s.repeats)
    return dataclasses.replace(s, hash=hashlib.sha256(_canonical(s.describe()).encode()).hexdigest())


def read_parameters(path: str | os.PathLike[str]) -> dict[str, dict[str, Any]]:
    """The ``[controllers.NAME]`` tables of a parameter override file (a tuning result such as ``best.toml``).

    Returns ``{controller: {parameter: value}}``; an unknown controller or a file without a ``controllers``
    table is a one-line :class:`hosmc.scenario.ScenarioError` naming the file and the key. The values are
    validated when they are applied (:func:`compare_on_heldout`).
    """
    doc = read_toml(Path(path), "parameter file")
    tab = doc.get("controllers")
    if not isinstance(tab, dict) or not tab:
        raise ScenarioError(str(path), "controllers", "a [controllers.NAME] table is required")
    out = {}
    for name, over in tab.items():
        if name not in CONTROLLERS:
            valid = ", ".join(CONTROLLERS)
            raise ScenarioError(str(path), f"controllers.{name}", f"unknown controller; valid: {valid}")
        if not isinstance(over, dict):
            raise ScenarioError(str(path), f"controllers.{name}", "expected a table of parameters", over)
        out[name] = dict(over)
    return out


@dataclass
class PairedComparison:
    """APID-TOSMC against each other controller on held-out draws, per metric.

    Attributes
    ----------
    scenario : str
        The paper experiment (base scenario name).
    study : str
        The held-out study's name; ``seed`` and ``samples`` its draws.
    seed, samples : int
    parameters : dict
        ``{controller: {parameter: value}}`` applied over the base scenario (empty: registered defaults).
    label : str
        Where the parameters come from (``"tuned"``, ``"registered defaults, untuned"``).
    failed : dict of str to int
        Draws on which each controller did not reach the horizon.
    means : dict
        ``{controller: {metric: mean over its ok draws}}``.
    sensitivity : dict
        ``{controller: {metric: relative numerical sensitivity}}``: the largest relative spread over the
        perturbed reruns of the first ``sensitivity_draws`` draws.
    verdicts : dict
        ``{other controller: {metric: Verdict}}``: APID-TOSMC (``a``) against it (``b``); None where fewer
        than 2 draws had both ok.
    pairs : dict
        ``{other controller: draws on which both were ok}``.
    runs : int
        Simulation runs (draws x controllers, and the perturbed reruns).
    sensitivity_draws : int
        Draws whose perturbed reruns measured the sensitivity.
    confidence, n_resamples, bootstrap_seed
        Of the bootstrap intervals (:func:`hosmc.stats.compare_paired`), stated in the report.
    medians, trimmed_means : dict
        ``{controller: {metric: median / trimmed mean over its ok draws}}``: a mean over draws can be one draw's
        (one diverging gain reached 4e8 N of TV); the trimmed mean drops :data:`TRIM` of each tail.
    budget : str
        The tuning budget of the parameters (:class:`PairedSpec`).
    draws : dict
        ``{controller: {"ok": bool array, metric: float array}}``, every draw's metrics in draw order: what
        every interval is computed from (:func:`write_draws` stores them; not in :meth:`as_dict`).
    """

    scenario: str
    study: str
    seed: int
    samples: int
    parameters: dict[str, dict[str, Any]]
    label: str
    failed: dict[str, int]
    means: dict[str, dict[str, float]]
    sensitivity: dict[str, dict[str, float]]
    verdicts: dict[str, dict[str, Verdict | None]]
    pairs: dict[str, int]
    runs: int
    sensitivity_draws: int = 0
    confidence: float = DEFAULT_CONFIDENCE
    n_resamples: int = DEFAULT_RESAMPLES
    bootstrap_seed: int = DEFAULT_SEED
    medians: dict[str, dict[str, float]] = field(default_factory=dict)
    trimmed_means: dict[str, dict[str, float]] = field(default_factory=dict)
    draws: dict[str, dict[str, np.ndarray]] = field(default_factory=dict, repr=False, compare=False)
    budget: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """Plain data (JSON), without the per-draw arrays (:func:`write_draws`)."""
        d = {f.name: copy.deepcopy(getattr(self, f.name)) for f in dataclasses.fields(self) if f.name != "draws"}
        d["verdicts"] = {
            o: {m: (v.as_dict() if v is not None else None) for m, v in per.items()} for o, per in self.verdicts.items()
        }
        return d


def _document(study: Study, params: Mapping[str, Mapping[str, Any]], source: str) -> dict[str, Any]:
    """The study's document with each controller's parameters merged over its ``[controllers.NAME]`` table;
    checked once against the base scenario so that a bad value names ``source`` and the key."""
    doc = copy.deepcopy(study.document)
    for name, over in params.items():
        if name not in study.controllers:
            raise ScenarioError(source, f"controllers.{name}", f"is not a controller of study '{study.name}'")
        for k, v in over.items():
            apply_override(doc, f"controllers.{name}.{k}", v, source)
    parse_scenario(doc, source)
    return doc


def _scenario(study: Study, doc: dict[str, Any], j: int) -> Scenario:
    d = copy.deepcopy(doc)
    for k, v in study.sample_values(j).items():
        apply_override(d, k, v, study.source)
    return parse_scenario(d, study.source)


def compare_on_heldout(
    study: Study,
    params: Mapping[str, Mapping[str, Any]] | None = None,
    *,
    label: str = "registered defaults, untuned",
    source: str = "<parameters>",
    metrics: Sequence[str] = FAIR_METRICS,
    proposed: str = PROPOSED,
    training_seed: int | None = None,
    sensitivity_draws: int = 2,
    confidence: float = DEFAULT_CONFIDENCE,
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = DEFAULT_SEED,
    budget: str = "",
) -> PairedComparison:
    """Run every controller of ``study`` on its draws with its parameters and compare ``proposed`` with each.

    Parameters
    ----------
    study : Study
        The held-out set (:func:`heldout_study`, :func:`with_draws`); a Monte Carlo study.
    params : mapping, optional
        ``{controller: {parameter: value}}`` (:func:`read_parameters`); controllers not in it keep their
        parameters of the base scenario (or the registered defaults).
    label : str
        Where the parameters come from, for the report.
    source : str
        Named in the error when a parameter is rejected (the override file).
    metrics : sequence of str
        Metrics compared; lower is better for each.
    proposed : str
        The controller compared with every other.
    training_seed : int, optional
        Seed of the study the parameters were tuned on: equal to the held-out seed is an error.
    sensitivity_draws : int
        Draws whose rounding-level reruns measure the numerical sensitivity (0: none, the floor is 0).
    confidence, n_resamples, seed
        Of the bootstrap (:func:`hosmc.stats.compare_paired`).
    budget : str
        The tuning budget of ``params``, for the report (:class:`PairedSpec`).

    Returns
    -------
    PairedComparison
    """
    if training_seed is not None and int(training_seed) == study.seed:
        raise ScenarioError(
            study.source, "study.seed", "is the training study's seed: held-out draws must be new draws", study.seed
        )
    if proposed not in study.controllers:
        raise ScenarioError(study.source, "study.controllers", f"must include '{proposed}'", list(study.controllers))
    params = {k: dict(v) for k, v in (params or {}).items()}
    doc = _document(study, params, source)
    n = study.n_samples
    scenarios = [_scenario(study, doc, j) for j in range(n)]
    k_sens = min(max(0, int(sensitivity_draws)), n)
    values: dict[str, dict[str, np.ndarray]] = {}
    ok: dict[str, np.ndarray] = {}
    sens: dict[str, dict[str, float]] = {}
    n_runs = 0
    for name in study.controllers:
        setups = [sc.setup(name) for sc in scenarios]
        specs = [sc.metrics for sc in scenarios]
        pert: list[tuple[int, int]] = []  # (draw, index into the batch) of every perturbed rerun
        for j in range(k_sens):
            for _, _, p in perturbed_setups(setups[j]):
                pert.append((j, len(setups)))
                setups.append(p)
                specs.append(scenarios[j].metrics)
        b = run_batch(setups, metrics=specs)  # one compiled call per controller: the draws and the reruns
        n_runs += len(setups)
        ok[name] = b.ok[:n].copy()
        values[name] = {m: b.metrics[m][:n].copy() for m in metrics}
        sens[name] = {}
        for m in metrics:
            rel = 0.0
            for j in range(k_sens):
                idx = [i for jj, i in pert if jj == j]
                e = envelope(b.metrics[m][j], b.metrics[m][idx])
                r = e.relative if e.lost == 0 else math.inf
                if not math.isnan(r):
                    rel = max(rel, r)
            sens[name][m] = rel
    def over_ok(c: str, f: Any) -> dict[str, float]:
        return {m: float(f(values[c][m][ok[c]])) if ok[c].any() else math.nan for m in metrics}

    means = {c: over_ok(c, np.mean) for c in study.controllers}
    medians = {c: over_ok(c, np.median) for c in study.controllers}
    trimmed = {c: over_ok(c, trimmed_mean) for c in study.controllers}
    verdicts: dict[str, dict[str, Verdict | None]] = {}
    pairs: dict[str, int] = {}
    for other in study.controllers:
        if other == proposed:
            continue
        both = ok[proposed] & ok[other]
        pairs[other] = int(both.sum())
        verdicts[other] = {}
        for m in metrics:
            a, b_ = values[proposed][m][both], values[other][m][both]
            fin = np.isfinite(a) & np.isfinite(b_)
            a, b_ = a[fin], b_[fin]
            if a.size < 2:
                verdicts[other][m] = None
                continue
            floor = sens[proposed][m] * abs(float(np.mean(a))) + sens[other][m] * abs(float(np.mean(b_)))
            verdicts[other][m] = compare_paired(
                a, b_, floor, confidence=confidence, n_resamples=n_resamples, seed=seed
            )
    return PairedComparison(
        scenario=scenarios[0].name,
        study=study.name,
        seed=study.seed,
        samples=n,
        parameters=params,
        label=label,
        failed={c: int(n - ok[c].sum()) for c in study.controllers},
        means=means,
        sensitivity=sens,
        verdicts=verdicts,
        pairs=pairs,
        runs=n_runs,
        sensitivity_draws=k_sens,
        confidence=float(confidence),
        n_resamples=int(n_resamples),
        bootstrap_seed=int(seed),
        medians=medians,
        trimmed_means=trimmed,
        draws={c: {"ok": ok[c], **values[c]} for c in study.controllers},
        budget=budget,
    )


#: Share of each tail that :func:`trimmed_mean` drops.
TRIM = 0.1


def trimmed_mean(x: np.ndarray) -> float:
    """Mean of ``x`` without the lowest and the highest :data:`TRIM` of its values (``scipy.stats.trim_mean``)."""
    from scipy.stats import trim_mean

    return float(trim_mean(np.asarray(x, dtype=float), TRIM)) if len(x) else math.nan


#: Columns of ``paired_draws.parquet`` besides the metrics, in order.
DRAW_COLUMNS: tuple[str, ...] = ("scenario", "study", "seed", "budget", "label", "draw", "controller", "ok")


def write_draws(path: str | os.PathLike[str], comparisons: Sequence[PairedComparison]) -> Path:
    """Every draw's metrics of every comparison as one Parquet table, one row per (comparison, draw,
    controller): :data:`DRAW_COLUMNS` and one column per compared metric (NaN where the run did not record
    it). A reader recomputes every interval from it: the pairs of APID-TOSMC and another controller are the
    rows of the same comparison and draw with ``ok`` true for both, and the bootstrap's resamples, seed and
    confidence are in ``paired.json``."""
    import pyarrow as pa

    from ..outdir import atomic_write
    from ..study.store import _parquet_bytes

    cols: dict[str, list[Any]] = {k: [] for k in DRAW_COLUMNS}
    metrics = list(dict.fromkeys(m for c in comparisons for per in c.draws.values() for m in per if m != "ok"))
    for m in metrics:
        cols[m] = []
    for c in comparisons:
        for name, per in c.draws.items():
            for j in range(len(per["ok"])):
                row = (c.scenario, c.study, c.seed, c.budget, c.label, j, name, bool(per["ok"][j]))
                for k, v in zip(DRAW_COLUMNS, row, strict=True):
                    cols[k].append(v)
                for m in metrics:
                    cols[m].append(float(per[m][j]) if m in per else math.nan)
    path = Path(path)
    atomic_write(path, _parquet_bytes(pa.table(cols)))
    return path


def _params_text(c: PairedComparison, name: str) -> str:
    p = c.parameters.get(name)
    if not p:
        return "base scenario / registered defaults"
    return ", ".join(f"{k} = {g(v) if isinstance(v, float) else v}" for k, v in p.items())


def _summary_line(c: PairedComparison, metrics: Sequence[str]) -> str:
    """One sentence of the verdicts of APID-TOSMC against the others: how many comparisons of each outcome."""
    counts = {"better": 0, "worse": 0, "tie": 0}
    undecided = 0
    for per in c.verdicts.values():
        for v in per.values():
            if v is None:
                undecided += 1
            else:
                counts[v.outcome] = counts.get(v.outcome, 0) + 1
    n = sum(counts.values()) + undecided
    parts = [f"{k} in {v}" for k, v in counts.items() if v]
    if undecided:
        parts.append(f"undecided in {undecided}")
    return (
        f"In short: of the {n} comparisons of APID-TOSMC with the {len(c.verdicts)} other controllers on "
        f"{', '.join(metrics)}, APID-TOSMC is " + ", ".join(parts) + "."
    )


def budget_changes(comparisons: Sequence[PairedComparison]) -> list[tuple[str, str, str, str, str, str, str]]:
    """The verdicts that change with the budget: for each experiment, each pair of comparisons with different
    budgets (the first against each later one), every (other controller, metric) whose outcome differs.
    Rows ``(scenario, budget a, budget b, other, metric, outcome at a, outcome at b)``."""
    out = []
    by_scn: dict[str, list[PairedComparison]] = {}
    for c in comparisons:
        by_scn.setdefault(c.scenario, []).append(c)
    for scn, cs in by_scn.items():
        first = cs[0]
        for c in cs[1:]:
            if c.budget == first.budget:
                continue
            for other, per in first.verdicts.items():
                for m, v in per.items():
                    w = c.verdicts.get(other, {}).get(m)
                    a = v.outcome if v is not None else "undecided"
                    b = w.outcome if w is not None else "undecided"
                    if a != b:
                        out.append((scn, first.budget, c.budget, other, m, a, b))
    return out


def budget_headline(comparisons: Sequence[PairedComparison]) -> str:
    """One sentence: which of APID-TOSMC's paired verdicts change with the tuning budget (empty with one budget)."""
    budgets = list(dict.fromkeys(c.budget for c in comparisons))
    if len(budgets) < 2:
        return ""
    ch = budget_changes(comparisons)
    if not ch:
        return f"No paired verdict of APID-TOSMC changes between the budgets ({'; '.join(budgets)})."
    return (
        f"{len(ch)} paired verdicts of APID-TOSMC change with the tuning budget ({budgets[0]} → {budgets[1]}): "
        + "; ".join(f"{scn}, {m} against {label(o)}: {a} → {b}" for scn, _, _, o, m, a, b in ch)
        + "."
    )


def fair_markdown(comparisons: Sequence[PairedComparison]) -> str:
    """The report section: per held-out set and budget, the parameters, failures, means (and median and trimmed
    mean of TV), APID-TOSMC's verdicts, and the verdicts that change with the budget."""
    out = []
    head = budget_headline(comparisons)
    if head:
        out += [f"**Budget.** {head}", ""]
    for c in comparisons:
        names = list(c.failed)
        metrics = list(c.means[names[0]])
        robust = [m for m in ("TV",) if m in metrics]
        out += [
            f"**{c.scenario}**: held-out study `{c.study}`, {c.samples} draws (seed {c.seed}), parameters: "
            f"{c.label}.",
            "",
            md_table(
                ["controller", "parameters", "failed draws", *(f"mean {m}" for m in metrics),
                 *(f"{w} {m}" for m in robust for w in ("median", f"{g(100 * TRIM)} % trimmed mean")),
                 *(f"numerical sensitivity of {m}" for m in metrics)],
                [
                    [label(n), _params_text(c, n), c.failed[n], *(g(c.means[n][m]) for m in metrics),
                     *(g(x[n][m]) for m in robust for x in (c.medians, c.trimmed_means)),
                     *(f"{g(100 * v, 2)} %" if math.isfinite(v) else "∞" for v in c.sensitivity[n].values())]
                    for n in names
                ],
            ),  # fmt: skip
        ]
        out += [_summary_line(c, metrics), ""]
        rows = [
            [label(o), c.pairs[o], *(verdict_text(None if v is None else v.as_dict()) for v in c.verdicts[o].values())]
            for o in c.verdicts
        ]
        out += [
            "APID-TOSMC against each controller: mean of the per-draw differences (APID-TOSMC − other, relative to "
            f"the other's mean) with its {g(100 * c.confidence)} % bootstrap interval (BCa, {c.n_resamples} "
            f"resamples, seed {c.bootstrap_seed}); draws on which either failed are left out.",
            "",
            md_table(["against", "draws with both ok", *metrics], rows),
        ]
    if not out:
        return ""
    ch = budget_changes(comparisons)
    if ch:
        out += [
            "",
            "Verdicts that change with the budget:",
            "",
            md_table(
                ["experiment", "budget", "other budget", "against", "metric", "verdict", "other verdict"],
                [[scn, a_b, b_b, label(o), m, a, b] for scn, a_b, b_b, o, m, a, b in ch],
            ),
        ]
    out.append(
        "Rule (hosmc.stats, docs/verdicts.md): a tie when the interval covers 0 or the mean difference is within "
        "the numerical sensitivity (each controller's largest relative spread over rounding-level reruns of the "
        f"first {comparisons[0].sensitivity_draws} draws, times its mean). Every draw's metrics are in "
        "`paired_draws.parquet` (one row per comparison, draw and controller), so each interval can be "
        "recomputed; the mean, not the median, is what the verdict compares. " + footnotes(CONTROLLERS)
    )
    return "\n".join(out) + "\n"


@dataclass(frozen=True)
class PairedSpec:
    """What the reproduction's paired section runs: parameters per experiment and where they come from.

    Attributes
    ----------
    params : mapping
        ``{experiment key: {controller: {parameter: value}}}`` (e.g. each controller's ``best.toml`` of a
        tuning on that experiment's training study); an experiment or controller not in it keeps the
        defaults.
    label : str
        Where the parameters come from, for the report (``"tuned, equal budget"``).
    samples : int, optional
        Held-out draws (default: the held-out study's ``samples``).
    training_seeds : mapping of str to int
        Seed of the training study of each experiment: a held-out study with that seed is refused.
    source : str
        Named in an error about a parameter.
    budget : str
        The tuning budget the parameters had (``"equal"``, or each controller's trials), for the report; the
        report compares the verdicts of specs with different budgets.
    """

    params: Mapping[str, Mapping[str, Mapping[str, Any]]] = field(default_factory=dict)
    label: str = "registered defaults, untuned"
    samples: int | None = None
    training_seeds: Mapping[str, int] = field(default_factory=dict)
    source: str = "<parameters>"
    budget: str = ""

    @classmethod
    def from_files(
        cls, files: Mapping[str, Sequence[str | os.PathLike[str]]], *, label: str = "tuned",
        samples: int | None = None, training_seeds: Mapping[str, int] | None = None, budget: str = "",
    ) -> PairedSpec:  # fmt: skip
        """The parameters of each experiment from override files (one ``best.toml`` per tuned controller):
        ``files[experiment key] = [path, ...]``, their ``[controllers.NAME]`` tables merged. Two files of one
        experiment that set the same controller are an error naming both."""
        params: dict[str, dict[str, dict[str, Any]]] = {}
        for key, paths in files.items():
            seen: dict[str, str] = {}
            per: dict[str, dict[str, Any]] = {}
            for p in paths:
                for name, over in read_parameters(p).items():
                    if name in seen:
                        raise ScenarioError(str(p), f"controllers.{name}", f"is also set by {seen[name]}")
                    seen[name] = str(p)
                    per[name] = over
            params[key] = per
        src = ", ".join(str(p) for paths in files.values() for p in paths) or "<parameters>"
        return cls(params, label, samples, dict(training_seeds or {}), src, budget)


def run_paired(keys: Sequence[str], spec: PairedSpec) -> list[PairedComparison]:
    """:func:`compare_on_heldout` on the held-out study of each experiment of ``keys`` with ``spec``."""
    out = []
    for k in keys:
        study = with_draws(heldout_study(k), samples=spec.samples)
        out.append(
            compare_on_heldout(
                study, spec.params.get(k), label=spec.label, source=spec.source,
                training_seed=spec.training_seeds.get(k), budget=spec.budget,
            )
        )  # fmt: skip
    return out
