"""Typed records of the claims' evidence: what :mod:`hosmc.paper.claims` decides from and the report shows.

One dataclass per thing a claim measures (a run's chattering, its recovery, a gain's excursion ...), nested
per scenario and per controller. :mod:`hosmc.paper.claims` builds them, :mod:`hosmc.paper.report` reads their
attributes, and :func:`plain` turns them into the plain data of ``claims.json`` (a :class:`hosmc.stats.Verdict`
becomes its :meth:`~hosmc.stats.Verdict.as_dict`). A misspelt field is then an error where it is written or
read, not a silent ``KeyError`` in a report.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..stats import Verdict

__all__ = [
    "plain", "RankingMetric", "RankingEvidence", "ChatteringRun", "ChatteringScenario", "SatCompared",
    "SatVariant", "ChatteringEvidence", "Pulse", "RobustnessRun", "RobustnessScenario", "PulseVariantRun",
    "PulseVariant", "RobustnessEvidence", "GainRecord", "GainsScenario", "GainsEvidence", "VIncrease",
    "StabilityScenario", "LiteralRun", "StabilityEvidence", "TrackingRun", "TrackingScenario", "TrackingEvidence",
    "OrderRow", "OrderRuns", "SlidingRun", "ThirdOrderEvidence", "Evidence",
]  # fmt: skip


def plain(obj: Any) -> Any:
    """Plain data (dicts, lists, numbers, strings, None) of a record, for JSON: dataclasses field by field,
    a :class:`~hosmc.stats.Verdict` by its ``as_dict``, a record's own ``as_dict`` where it has one."""
    if isinstance(obj, Verdict):
        return obj.as_dict()
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        own = getattr(obj, "as_dict", None)
        if own is not None:
            return own()
        return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {k: plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    return obj


def _fields(obj: Any) -> dict[str, Any]:
    return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}


# -- Tables 1 and 2 -------------------------------------------------------------------------------


@dataclass
class RankingMetric:
    """One metric of a ranking claim: the paper's order and ours, in both conventions, and the margin of
    APID-TOSMC to the best other controller (the paper's and ours, ``margin_*_pct`` in %)."""

    paper_order: list[str]
    ours_integral: list[str]
    ours_integral_relations: list[str]
    ours_sum: list[str]
    ours_sum_relations: list[str]
    best_other_paper: str
    margin_paper_pct: float
    best_other_ours: str | None
    margin_ours_pct: float
    verdict_ours: Verdict | None


@dataclass
class RankingEvidence:
    """Table 1 or 2: per metric (IAE, ITAE, ISE) a :class:`RankingMetric`; how many (metric, convention) pairs
    APID-TOSMC is first in, ties for first in, and matches the paper's order in."""

    scenario: str
    controllers: list[str]
    failed: list[str]
    metrics: dict[str, RankingMetric]
    first_pairs: int
    tied_first_pairs: int
    matching_pairs: int
    pairs: int

    def as_dict(self) -> dict[str, Any]:
        """The layout of ``claims.json``: the metrics at the top level, by name."""
        d = _fields(self)
        return {**{k: v for k, v in d.items() if k != "metrics"}, **d["metrics"]}


# -- chattering -----------------------------------------------------------------------------------


@dataclass
class ChatteringRun:
    """One run's chattering over the chattering window, and whether the window holds the pulse response.

    ``in_window`` is None without the run without the pulse (``TV_without_pulse``); ``pulse_tv_share`` is
    ``|TV - TV_nf| / TV``; ``recovered_at`` the time [s] by which ``|e - e_nf|`` was back in its band."""

    role: str
    status: str
    t_fail: float | None
    TV: float
    hf_share: float
    mean_jump: float
    u_max: float
    u_applied_max: float
    recovered_at: float = math.nan
    in_window: bool | None = None
    TV_without_pulse: float = math.nan
    pulse_tv_share: float = math.nan


@dataclass
class ChatteringScenario:
    """Chattering on one experiment: the verdict, the paper's figure, the controllers compared, APID-TOSMC's
    verdicts against each (``verdicts[other][metric]``) and every run."""

    verdict: str
    figure: int | None
    compared: list[str]
    lower_tv: bool
    lower_hf_share: bool
    verdicts: dict[str, dict[str, Verdict | None]]
    chattering_window: tuple[float, float] | None
    event_time: float | None
    hf_cut: float
    controllers: dict[str, ChatteringRun]


@dataclass
class SatCompared:
    """A compared controller on a ``sat`` variant, and APID-TOSMC's verdicts against it."""

    TV: float
    hf_share: float
    verdicts: dict[str, Verdict | None]


@dataclass
class SatVariant:
    """A variant that smooths APID-TOSMC's switching (``sat``): its chattering and the compared runs'."""

    scenario: str
    TV: float
    hf_share: float
    compared: dict[str, SatCompared]
    lower_in_both: bool


@dataclass
class ChatteringEvidence:
    scenarios: dict[str, ChatteringScenario]
    sat_variants: dict[str, SatVariant]


# -- robustness -----------------------------------------------------------------------------------


@dataclass
class Pulse:
    magnitude: float  #: [N]
    duration: float  #: [s]


@dataclass
class RobustnessRun:
    """One run against its twin without the pulse: ``max_deviation = max |e - e_nf|`` after the event and the
    ``recovery_time`` [s] of that deviation; ``error_recovery`` the recovery of ``|e|`` itself (transient
    included); ``verdict_proposed``: APID-TOSMC against this run on ``max_deviation``."""

    status: str
    t_fail: float | None
    abs_e_at_event: float
    peak_after_event: float
    error_recovery: float
    max_deviation: float
    recovery_time: float
    verdict_proposed: Verdict | None = None
    max_deviation_sensitivity: float | None = None


@dataclass
class RobustnessScenario:
    verdict: str
    recovered: bool
    smallest_deviation: bool
    event_time: float
    recovery_fraction: float
    pulse: Pulse | None
    controllers: dict[str, RobustnessRun]


@dataclass
class PulseVariantRun:
    status: str
    t_fail: float | None
    peak_after_event: float
    error_recovery: float


@dataclass
class PulseVariant:
    """A variant with a longer pulse: no twin run, so only the recovery of ``|e|``."""

    scenario: str
    pulse: Pulse
    controllers: dict[str, PulseVariantRun]


@dataclass
class RobustnessEvidence:
    scenarios: dict[str, RobustnessScenario]
    pulse_variants: dict[str, PulseVariant]


# -- adaptive gains -------------------------------------------------------------------------------


@dataclass
class GainRecord:
    """One adaptive gain over a run: initial, final, range, largest relative excursion and its numerical
    sensitivity, its comparisons with the two thresholds, and the time ``t_share`` [s] by which it had made
    ``RULES["gain_t_share"]`` of its final change."""

    sensitivity: float | None
    vs_supported: Verdict | None
    vs_partly: Verdict | None
    initial: float
    final: float
    min: float
    max: float
    max_rel_excursion: float
    t_share: float


@dataclass
class GainsScenario:
    verdict: str
    gains: dict[str, GainRecord]


@dataclass
class GainsEvidence:
    scenarios: dict[str, GainsScenario]


# -- stability ------------------------------------------------------------------------------------


@dataclass
class VIncrease:
    """How the proof's function V behaved over one run: first, last and largest value, the share of sample
    steps on which it increased and the sum of those increases; ``status`` of the run."""

    status: str
    V0: float
    VT: float
    Vmax: float
    share_increase: float
    sum_increase: float


@dataclass
class StabilityScenario:
    """V with the paper's explicit sign term (``explicit``) and with the implicit one (``implicit``), and the
    share of samples on which the Eq. (18) term is positive."""

    explicit: VIncrease
    share_term_positive: float
    implicit: VIncrease | None = None


@dataclass
class LiteralRun:
    """APID-TOSMC with the literal singular term of Eq. (14); its reruns perturbed at rounding level."""

    status: str
    t_fail: float | None
    u_max: float
    reruns: int | None = None
    reruns_status_changed: int | None = None


@dataclass
class StabilityEvidence:
    scenarios: dict[str, StabilityScenario]
    literal_singular: dict[str, LiteralRun]


# -- tracking -------------------------------------------------------------------------------------


@dataclass
class TrackingRun:
    status: str
    t_fail: float | None
    settling_time: float
    tail_max_abs_e: float


@dataclass
class TrackingScenario:
    settle_tol: float
    controllers: dict[str, TrackingRun]


@dataclass
class TrackingEvidence:
    scenarios: dict[str, TrackingScenario]


# -- third order ----------------------------------------------------------------------------------


@dataclass
class OrderRow:
    """One run of the accuracy orders: ``Ts`` [s], its status and ``max |s|, |s'|, |s''|`` over its second half."""

    Ts: float
    status: str
    s: float
    s_dot: float
    s_ddot: float


@dataclass
class OrderRuns:
    """APID-TOSMC at every sample period with one discretisation of its sign term, and the log-log slopes."""

    discretization: str
    rows: list[OrderRow]
    slopes: dict[str, float]

    @classmethod
    def of(cls, d: OrderRuns | Mapping[str, Any]) -> OrderRuns:
        """The record of ``d``, or ``d`` itself when it is one."""
        if isinstance(d, OrderRuns):
            return d
        return cls(d["discretization"], [r if isinstance(r, OrderRow) else OrderRow(**r) for r in d["rows"]],
                   dict(d["slopes"]))  # fmt: skip


@dataclass
class SlidingRun:
    """A long run of APID-TOSMC (:func:`hosmc.paper.runs.sliding_run`); NaN fields when it did not finish.

    ``s_early`` is ``s`` at ``t_early`` (a tenth of the run) and ``s_end`` at ``T``; ``s_slope`` the fitted
    ``ds/dt`` over the second half; ``s_dot_*`` the mean and range of ``s'`` and ``s_ddot_max`` the largest
    ``|s''|`` there; ``e_mean`` the mean error over the last tenth and ``e_implied = beta1 s' / k_i_hat``."""

    T: float
    Ts: float
    status: str
    t_early: float = math.nan
    s_early: float = math.nan
    s_end: float = math.nan
    s_slope: float = math.nan
    s_dot_mean: float = math.nan
    s_dot_min: float = math.nan
    s_dot_max: float = math.nan
    s_ddot_max: float = math.nan
    e_mean: float = math.nan
    e_implied: float = math.nan
    beta1: float = math.nan
    k_i_hat: float = math.nan

    @property
    def finished(self) -> bool:
        return self.status == "ok"

    @classmethod
    def of(cls, d: SlidingRun | Mapping[str, Any]) -> SlidingRun:
        """The record of ``d``, or ``d`` itself when it is one."""
        return d if isinstance(d, SlidingRun) else cls(**d)


@dataclass
class ThirdOrderEvidence:
    """The accuracy-order runs per scenario, their periods, the long runs and whether ``s`` grew in each."""

    scenarios: dict[str, list[OrderRuns]]
    periods: list[float]
    sliding: dict[str, SlidingRun] = field(default_factory=dict)
    s_grows: dict[str, bool] = field(default_factory=dict)


Evidence = (
    RankingEvidence | ChatteringEvidence | RobustnessEvidence | GainsEvidence | StabilityEvidence | TrackingEvidence
    | ThirdOrderEvidence
)  # fmt: skip
