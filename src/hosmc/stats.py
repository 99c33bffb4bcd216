"""Statistical verdicts: is one controller better than another on a metric, worse, or is it a tie?

Two kinds of evidence, one rule.

*Paired draws* (a Monte Carlo study: both controllers ran on the same ``n`` draws of plant, disturbance and
initial state). The per-draw differences ``d_j = a_j - b_j`` are paired, so the comparison is on their mean
``mean(d)`` with a bootstrap confidence interval (:func:`scipy.stats.bootstrap`, resampling the draws with
the pairs kept together, BCa interval by default, seeded)::

    tie      if the interval covers 0, or |mean(d)| <= the numerical sensitivity of the metric,
    better   if mean(d) < 0 (for a metric where lower is better) and neither holds,
    worse    if mean(d) > 0 and neither holds.

*Single runs* (one run per controller, as in a paper's table). There is no sampling distribution, only the
numerical sensitivity: ``tie`` when ``|a - b|`` does not exceed it, otherwise the sign decides.

The numerical sensitivity is measured, never assumed: rerun the same case with perturbations at rounding
level (a parameter scaled by ``1 ± k·1e-13``) and take the spread of the metric, :func:`envelope`. With
discontinuous control laws (sign switching) the spread can be percent-sized; a difference smaller than it
says nothing about the controllers. The sensitivity of a difference ``a - b`` of two independent runs is
the sum of the two spreads (each value may move by its own spread).

Everything here is generic: arrays of numbers in, verdicts as data out; it knows nothing about
controllers or scenarios. numpy, and scipy for the bootstrap (``pip install 'hosmc[stats]'``).

Examples
--------
>>> v = compare_single(0.1000, 0.1010, sens_a=0.002, sens_b=0.0)
>>> v.outcome, v.reason
('tie', 'below sensitivity')
>>> compare_single(0.090, 0.100, sens_a=0.002).outcome
'better'
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "OUTCOMES",
    "REASONS",
    "Envelope",
    "Verdict",
    "envelope",
    "decide",
    "compare_single",
    "paired_difference",
    "compare_paired",
    "ordering",
    "DEFAULT_CONFIDENCE",
    "DEFAULT_RESAMPLES",
    "DEFAULT_SEED",
]

#: The possible outcomes of a comparison of ``a`` against ``b``.
OUTCOMES: tuple[str, ...] = ("better", "worse", "tie")
#: Why a comparison is a tie ("" when it is not).
REASONS: tuple[str, ...] = ("", "interval covers 0", "below sensitivity")
#: Default confidence level of the bootstrap interval.
DEFAULT_CONFIDENCE = 0.95
#: Default number of bootstrap resamples (the reproduction's paired verdicts use it too, and state it).
DEFAULT_RESAMPLES = 9999
#: Default seed of the bootstrap's resampling (the same seed gives the same interval).
DEFAULT_SEED = 0


# -- the numerical sensitivity ------------------------------------------------------------------------


@dataclass(frozen=True)
class Envelope:
    """The spread of one metric over reruns of one case perturbed at rounding level.

    Attributes
    ----------
    nominal : float
        The metric of the unperturbed run [metric unit].
    low, high : float
        Smallest and largest value over the nominal and the perturbed runs that have a finite value.
    n : int
        Perturbed runs.
    lost : int
        Perturbed runs without a finite value while the nominal has one (a run that failed, a window it did
        not reach), or with one while the nominal has none: the metric is then not numerically defined and
        the spread is infinite.
    """

    nominal: float
    low: float
    high: float
    n: int
    lost: int = 0

    @property
    def spread(self) -> float:
        """``high - low`` [metric unit]; ``inf`` when a perturbation lost the value, NaN without values."""
        if self.lost:
            return math.inf
        return self.high - self.low if math.isfinite(self.low) else math.nan

    @property
    def relative(self) -> float:
        """``spread / |nominal|`` (dimensionless); NaN when the nominal is 0 or not finite."""
        s = self.spread
        if not math.isfinite(self.nominal) or self.nominal == 0.0:
            return math.nan
        return s / abs(self.nominal)

    def as_dict(self) -> dict[str, Any]:
        """Plain data (JSON)."""
        return {
            "nominal": self.nominal, "low": self.low, "high": self.high, "n": self.n, "lost": self.lost,
            "spread": self.spread, "relative": self.relative,
        }  # fmt: skip


def envelope(nominal: float, perturbed: Sequence[float] | np.ndarray) -> Envelope:
    """The numerical sensitivity of a metric: its spread over perturbed reruns of one case.

    Parameters
    ----------
    nominal : float
        The metric of the unperturbed run.
    perturbed : sequence of float
        The same metric of runs that differ from it only at rounding level (inputs scaled by ``1 ± k·1e-13``).

    Returns
    -------
    Envelope
        ``spread = max - min`` over the nominal and the perturbed values; infinite if a perturbation turned
        a finite value into NaN (or the reverse).

    Examples
    --------
    >>> e = envelope(1.0, [1.0, 1.02, 0.99])
    >>> round(e.spread, 12), round(e.relative, 12)
    (0.03, 0.03)
    >>> envelope(1.0, [1.0, float("nan")]).spread
    inf
    """
    p = np.asarray(perturbed, dtype=np.float64).ravel()
    nom = float(nominal)
    fin = np.isfinite(p)
    lost = int(np.sum(~fin)) if math.isfinite(nom) else int(np.sum(fin))
    vals = np.concatenate([[nom], p[fin]]) if math.isfinite(nom) else p[fin]
    if vals.size == 0:
        return Envelope(nom, math.nan, math.nan, int(p.size), lost)
    return Envelope(nom, float(vals.min()), float(vals.max()), int(p.size), lost)


# -- verdicts -------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Verdict:
    """``a`` against ``b`` on one metric: better, worse or tie, and the numbers that decided it.

    Attributes
    ----------
    outcome : str
        One of :data:`OUTCOMES`, for ``a`` (``"better"``: ``a`` is better than ``b``).
    reason : str
        One of :data:`REASONS`: why it is a tie (``""`` otherwise).
    a, b : float
        The two values compared (single runs) or the two means over the draws (paired).
    difference : float
        ``a - b`` (single) or the mean of the paired differences ``a_j - b_j`` [metric unit].
    sensitivity : float
        The numerical sensitivity of the difference [metric unit]: differences up to it are ties.
    ci : tuple of float or None
        Bootstrap confidence interval of the mean difference (paired); None for single runs.
    confidence : float or None
        Its confidence level.
    n : int
        Number of pairs (1 for single runs).
    lower_is_better : bool
        Direction of the metric.
    """

    outcome: str
    reason: str
    a: float
    b: float
    difference: float
    sensitivity: float
    ci: tuple[float, float] | None = None
    confidence: float | None = None
    n: int = 1
    lower_is_better: bool = True

    @property
    def margin(self) -> float:
        """The difference relative to ``|b|`` (dimensionless; NaN when ``b`` is 0)."""
        return self.difference / abs(self.b) if self.b != 0.0 and math.isfinite(self.b) else math.nan

    @property
    def relative_sensitivity(self) -> float:
        """The sensitivity relative to ``|b|`` (dimensionless; NaN when ``b`` is 0)."""
        return self.sensitivity / abs(self.b) if self.b != 0.0 and math.isfinite(self.b) else math.nan

    def as_dict(self) -> dict[str, Any]:
        """Plain data (JSON)."""
        return {
            "outcome": self.outcome, "reason": self.reason, "a": self.a, "b": self.b,
            "difference": self.difference, "margin": self.margin, "sensitivity": self.sensitivity,
            "relative_sensitivity": self.relative_sensitivity, "ci": list(self.ci) if self.ci else None,
            "confidence": self.confidence, "n": self.n, "lower_is_better": self.lower_is_better,
        }  # fmt: skip


def _check_sensitivity(s: float, what: str) -> float:
    s = float(s)
    if math.isnan(s) or s < 0.0:
        raise ValueError(f"stats: {what} must be >= 0 (inf allowed), got {s!r}")
    return s


def decide(
    difference: float, sensitivity: float, ci: tuple[float, float] | None = None, *, lower_is_better: bool = True
) -> tuple[str, str]:
    """The tie rule: ``(outcome, reason)`` of a difference ``a - b``.

    Parameters
    ----------
    difference : float
        ``a - b`` (or the mean of paired differences) [metric unit]; finite.
    sensitivity : float
        Numerical sensitivity of the difference [metric unit], ``>= 0`` (``inf``: nothing can be decided).
    ci : (float, float), optional
        Confidence interval of the difference; a tie when it covers 0 (its ends included).
    lower_is_better : bool
        True for costs (IAE, TV, ...): a negative difference means ``a`` is better.

    Returns
    -------
    (str, str)
        An outcome of :data:`OUTCOMES` and a reason of :data:`REASONS`.

    Examples
    --------
    >>> decide(-0.5, 0.1)
    ('better', '')
    >>> decide(-0.05, 0.1)
    ('tie', 'below sensitivity')
    >>> decide(-0.5, 0.0, ci=(-1.0, 0.2))
    ('tie', 'interval covers 0')
    >>> decide(-0.5, 0.0, lower_is_better=False)
    ('worse', '')
    """
    d = float(difference)
    if not math.isfinite(d):
        raise ValueError(f"stats: the difference must be finite, got {d!r}")
    s = _check_sensitivity(sensitivity, "the sensitivity")
    if ci is not None and ci[0] <= 0.0 <= ci[1]:
        return "tie", "interval covers 0"
    if abs(d) <= s:
        return "tie", "below sensitivity"
    a_lower = d < 0.0
    return ("better" if a_lower == lower_is_better else "worse"), ""


def compare_single(
    a: float, b: float, sens_a: float = 0.0, sens_b: float = 0.0, *, lower_is_better: bool = True
) -> Verdict:
    """One run of ``a`` against one run of ``b``: a tie when ``|a - b| <= sens_a + sens_b``.

    Parameters
    ----------
    a, b : float
        The metric of each run [metric unit]; finite (a failed run is the caller's to rank).
    sens_a, sens_b : float
        The numerical sensitivity of each value (:attr:`Envelope.spread`) [metric unit].
    lower_is_better : bool
        Direction of the metric.

    Returns
    -------
    Verdict
    """
    a, b = float(a), float(b)
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"stats: compare_single needs finite values, got a = {a!r}, b = {b!r}")
    s = _check_sensitivity(sens_a, "sens_a") + _check_sensitivity(sens_b, "sens_b")
    outcome, reason = decide(a - b, s, lower_is_better=lower_is_better)
    return Verdict(outcome, reason, a, b, a - b, s, lower_is_better=lower_is_better)


def _pairs(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(a, dtype=np.float64).ravel()
    y = np.asarray(b, dtype=np.float64).ravel()
    if x.shape != y.shape:
        raise ValueError(f"stats: paired samples must have the same length, got {x.size} and {y.size}")
    if x.size < 2:
        raise ValueError(f"stats: a paired comparison needs at least 2 pairs, got {x.size}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("stats: paired samples must be finite (drop or penalise failed runs first)")
    return x, y


def _mean_difference(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(x - y, axis=axis)


def paired_difference(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    *,
    confidence: float = DEFAULT_CONFIDENCE,
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = DEFAULT_SEED,
    method: str = "BCa",
) -> tuple[float, tuple[float, float]]:
    """Mean of the paired differences ``a_j - b_j`` and its bootstrap confidence interval.

    The pairs are resampled together (:func:`scipy.stats.bootstrap` with ``paired=True``), so what two
    controllers share on a draw (its plant, disturbance, initial state) cancels in the difference.

    Parameters
    ----------
    a, b : array_like, shape (n,)
        The metric of each controller on the same ``n >= 2`` draws; finite.
    confidence : float
        Confidence level of the interval, in (0, 1).
    n_resamples : int
        Bootstrap resamples.
    seed : int
        Seed of the resampling: the same seed gives the same interval.
    method : {"BCa", "percentile", "basic"}
        Interval method of :func:`scipy.stats.bootstrap`.

    Returns
    -------
    (float, (float, float))
        The mean difference and ``(low, high)`` [metric unit]. When every difference is the same the
        interval is that value (the bootstrap distribution is a point).
    """
    x, y = _pairs(a, b)
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"stats: confidence must be in (0, 1), got {confidence!r}")
    d = x - y
    mean = float(np.mean(d))
    if np.ptp(d) == 0.0:  # a degenerate sample: BCa is undefined, every resample has this mean
        return mean, (mean, mean)
    from scipy.stats import bootstrap

    with warnings.catch_warnings():
        # BCa on a nearly degenerate sample may warn and still return a usable interval
        warnings.simplefilter("ignore", RuntimeWarning)
        res = bootstrap(
            (x, y), _mean_difference, n_resamples=int(n_resamples), paired=True, vectorized=True,
            confidence_level=confidence, method=method, rng=np.random.default_rng(seed),
        )  # fmt: skip
    lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    if not (math.isfinite(lo) and math.isfinite(hi)):  # BCa failed: fall back on the percentile interval
        boot = res.bootstrap_distribution
        q = 100.0 * (1.0 - confidence) / 2.0
        lo, hi = float(np.percentile(boot, q)), float(np.percentile(boot, 100.0 - q))
    return mean, (lo, hi)


def compare_paired(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    sensitivity: float = 0.0,
    *,
    lower_is_better: bool = True,
    confidence: float = DEFAULT_CONFIDENCE,
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = DEFAULT_SEED,
    method: str = "BCa",
) -> Verdict:
    """``a`` against ``b`` over paired draws: bootstrap interval of the mean difference and the tie rule.

    Parameters
    ----------
    a, b : array_like, shape (n,)
        The metric of each controller on the same draws.
    sensitivity : float
        Numerical sensitivity of the mean difference [metric unit]; ``|mean| <= sensitivity`` is a tie.
    lower_is_better : bool
        Direction of the metric.
    confidence, n_resamples, seed, method
        As in :func:`paired_difference`.

    Returns
    -------
    Verdict
        With ``a, b`` the two means, ``ci`` the interval of the mean difference and ``n`` the pairs.
    """
    x, y = _pairs(a, b)
    mean, ci = paired_difference(x, y, confidence=confidence, n_resamples=n_resamples, seed=seed, method=method)
    s = _check_sensitivity(sensitivity, "the sensitivity")
    outcome, reason = decide(mean, s, ci, lower_is_better=lower_is_better)
    return Verdict(
        outcome, reason, float(np.mean(x)), float(np.mean(y)), mean, s, ci, confidence, int(x.size), lower_is_better
    )


def ordering(
    values: Mapping[str, float], sensitivity: Mapping[str, float] | None = None, *, lower_is_better: bool = True
) -> list[tuple[str, str]]:
    """Names sorted best first, each with its relation to the one before: ``"<"`` (decided) or ``"≈"`` (tie).

    Neighbours are compared with :func:`compare_single` (``sensitivity[name]`` the spread of each value);
    the first entry's relation is ``""``. A tie is not transitive: ``A ≈ B ≈ C`` says only that neighbours
    are ties. Non-finite values are left out (the caller places failed runs).

    Examples
    --------
    >>> ordering({"a": 1.0, "b": 1.01, "c": 2.0}, {"a": 0.02, "b": 0.0, "c": 0.0})
    [('a', ''), ('b', '≈'), ('c', '<')]
    """
    sens = sensitivity or {}
    fin = {k: float(v) for k, v in values.items() if math.isfinite(v)}
    names = sorted(fin, key=lambda k: fin[k], reverse=not lower_is_better)
    out: list[tuple[str, str]] = []
    for i, n in enumerate(names):
        if i == 0:
            out.append((n, ""))
            continue
        p = names[i - 1]
        v = compare_single(fin[p], fin[n], sens.get(p, 0.0), sens.get(n, 0.0), lower_is_better=lower_is_better)
        out.append((n, "≈" if v.outcome == "tie" else "<"))
    return out
