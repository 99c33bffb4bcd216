"""The paper's claims, decided by code from the runs: each function returns a :class:`Claim` as data.

A claim carries the paper's statement, the decision rule (plain text, with its thresholds from
:data:`hosmc.paper.data.RULES`), the verdict, and every number behind it as a typed record of
:mod:`hosmc.paper.evidence`. Nothing here formats a number or writes Markdown: :mod:`hosmc.paper.report`
renders claims from their records, and ``claims.json`` stores them as plain data (:meth:`Claim.as_dict`).

Verdicts are ``"supported"``, ``"partly"`` or ``"not supported"``. A run that failed (diverged, or left
the valid region) never counts in favour of a claim. Every comparison of two runs (a ranking, "lowest",
"moves least") and every comparison of a value with a threshold goes through :mod:`hosmc.stats` with the
values' measured numerical sensitivity (:mod:`hosmc.paper.envelope`): a margin inside it is a tie, and a
tie never counts as "lower" or "first". Without envelopes (``envelopes=None``) the sensitivity is 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import metrics as hm
from ..results import SimResult
from ..scenario import Scenario
from ..stats import Verdict, compare_single
from .compare import beats, outcome, ranked, relations_text, versus
from .data import BASE_SCENARIOS, PAPER_TABLES, PROPOSED, RULES, BaseScenario
from .envelope import GAIN_SIGNALS, Envelopes, spread
from .evidence import (
    ChatteringEvidence,
    ChatteringRun,
    ChatteringScenario,
    Evidence,
    GainRecord,
    GainsEvidence,
    GainsScenario,
    LiteralRun,
    OrderRuns,
    Pulse,
    PulseVariant,
    PulseVariantRun,
    RankingEvidence,
    RankingMetric,
    RobustnessEvidence,
    RobustnessRun,
    RobustnessScenario,
    SatCompared,
    SatVariant,
    SlidingRun,
    StabilityEvidence,
    StabilityScenario,
    ThirdOrderEvidence,
    TrackingEvidence,
    TrackingRun,
    TrackingScenario,
    VIncrease,
    plain,
)  # fmt: skip
from .runs import ORDER_PERIODS, ORDER_SIGNALS, Run, force_deviation, gain_excursion, ranking

__all__ = [
    "VERDICTS",
    "Claim",
    "ranking",
    "claim_ranking",
    "claim_chattering",
    "claim_robustness",
    "claim_gains",
    "claim_stability",
    "claim_tracking",
    "decide_claims",
    "GAINS",
    "CHATTERING_FIGURES",
]

#: The tie rule, as the report states it with every verdict that compares values.
TIE_RULE = (
    "a comparison of two runs is a tie when |a − b| does not exceed the sum of the two values' numerical "
    "sensitivities (their spreads over reruns perturbed at rounding level, see *Numerical sensitivity*); a "
    "tie is neither lower nor first"
)

#: The possible verdicts, best first.
VERDICTS = ("supported", "partly", "not supported")

#: The adaptive gains of APID-TOSMC (signal ``ctrl.<name>``).
GAINS = GAIN_SIGNALS

#: Per scenario: the paper's figure of the control, and the controllers it compares APID-TOSMC with.
CHATTERING_FIGURES: dict[str, tuple[int, tuple[str, ...]]] = {
    "setpoint": (7, ("apid_sosmc", "atosmc")),
    "path_following": (13, ("apid_sosmc",)),
}

#: ``base[key] = (scenario, runs by controller)``
Base = Mapping[str, tuple[Scenario, Mapping[str, Run]]]
#: ``variants[base key][variant name] = (scenario, runs by controller)``
Variants = Mapping[str, Mapping[str, tuple[Scenario, Mapping[str, Run]]]]


@dataclass
class Claim:
    """One claim of the paper, our verdict, and the numbers the verdict was decided from.

    Attributes
    ----------
    key : str
        Short identifier (``"table1"``, ``"chattering"`` ...).
    title : str
        What the claim is about, with the paper's figure or table numbers.
    paper : str
        The paper's statement (quoted or paraphrased).
    verdict : str
        One of :data:`VERDICTS`.
    rule : str
        The decision rule, in words, with its thresholds.
    thresholds : dict of str to float
        The entries of :data:`~hosmc.paper.data.RULES` the rule uses.
    evidence : Evidence
        Everything the verdict was decided from, and what the report shows with it: the claim's record of
        :mod:`hosmc.paper.evidence`.
    """

    key: str
    title: str
    paper: str
    verdict: str
    rule: str
    thresholds: dict[str, float] = field(default_factory=dict)
    evidence: Evidence | None = None

    @property
    def numbers(self) -> dict[str, Any]:
        """The evidence as plain data (what ``claims.json`` stores under ``"numbers"``)."""
        return plain(self.evidence) if self.evidence is not None else {}

    def as_dict(self) -> dict[str, Any]:
        """Plain data for ``claims.json``."""
        return {
            "key": self.key,
            "title": self.title,
            "paper": self.paper,
            "verdict": self.verdict,
            "rule": self.rule,
            "thresholds": self.thresholds,
            "numbers": self.numbers,
        }


def _verdict(all_ok: bool, some_ok: bool) -> str:
    return "supported" if all_ok else "partly" if some_ok else "not supported"


def _combine(verdicts: Sequence[str]) -> str:
    """Overall verdict of per-scenario verdicts: supported (not supported) only if every one is."""
    if not verdicts:
        return "not supported"
    if all(v == "supported" for v in verdicts):
        return "supported"
    if all(v == "not supported" for v in verdicts):
        return "not supported"
    return "partly"


def _rel_pct(a: float, b: float) -> float:
    """``100 (a - b) / b`` [%]; NaN when ``b`` is zero."""
    return 100.0 * (a - b) / b if b != 0.0 else math.nan


def _failed(runs: Mapping[str, Run]) -> list[str]:
    return [n for n, r in runs.items() if not r.ok]


def _status(r: Run) -> dict[str, Any]:
    """The status fields of a record (``status``, ``t_fail``) of run ``r``."""
    return {"status": r.status, "t_fail": r.t_fail}


# -- Tables 1 and 2 -------------------------------------------------------------------------------


def claim_ranking(bs: BaseScenario, runs: Mapping[str, Run], envelopes: Envelopes | None = None) -> Claim:
    """Table 1/2: APID-TOSMC < ATOSMC < APID-SOSMC on IAE, ITAE, ISE (the paper's order).

    Every pair is compared through :mod:`hosmc.stats` with the runs' envelopes (``envelopes[bs.key]``): our
    order matches the paper's only if every pair the paper orders is decided the same way (no tie), and
    APID-TOSMC is first only if it is better than each other controller (no tie).
    """
    case = bs.key
    paper = PAPER_TABLES[case]
    matches, firsts, tied, per_metric = [], [], [], {}
    for m in ("IAE", "ITAE", "ISE"):
        p_order = sorted(paper, key=lambda n: paper[n][m])
        others = [n for n in paper if n != PROPOSED]
        d: dict[str, Any] = {"paper_order": p_order}
        for conv, metric in (("integral", m), ("sum", f"{m}_sum")):
            order = ranked(runs, case, metric, envelopes)
            d[f"ours_{conv}"] = [n for n, _ in order]
            d[f"ours_{conv}_relations"] = relations_text(order)
            match = all(
                outcome(runs, case, p_order[i], p_order[j], metric, envelopes) == "better"
                for i in range(len(p_order))
                for j in range(i + 1, len(p_order))
                if p_order[i] in runs and p_order[j] in runs
            ) and all(n in runs for n in p_order)
            mine = [n for n in others if n in runs]
            first = PROPOSED in runs and runs[PROPOSED].ok and beats(runs, case, PROPOSED, mine, metric, envelopes)
            tie_first = (
                PROPOSED in runs and runs[PROPOSED].ok and not first
                and all(outcome(runs, case, o, PROPOSED, metric, envelopes) != "better" for o in mine)
            )  # fmt: skip
            matches.append(match)
            firsts.append(first)
            tied.append(tie_first)
        best_p = min(others, key=lambda n: paper[n][m])
        ok_others = [n for n in others if n in runs and runs[n].ok]
        v = None
        if ok_others and runs[PROPOSED].ok:
            best_o: str | None = min(ok_others, key=lambda n: runs[n].metrics[m])
            v = versus(runs, case, PROPOSED, best_o, m, envelopes)
        else:
            best_o = None
        per_metric[m] = RankingMetric(
            **d, best_other_paper=best_p, margin_paper_pct=_rel_pct(paper[PROPOSED][m], paper[best_p][m]),
            best_other_ours=best_o, margin_ours_pct=100.0 * v.margin if v is not None else math.nan, verdict_ours=v,
        )  # fmt: skip
    return Claim(
        f"table{bs.table}",
        f"Ranking of Table {bs.table} ({bs.title})",
        f"APID-TOSMC has the lowest IAE, ITAE and ISE, then ATOSMC, then APID-SOSMC (Table {bs.table}).",
        _verdict(all(matches), any(firsts)),
        "supported if our order equals the paper's, every pair decided, for all three metrics in both "
        "conventions; partly if APID-TOSMC is better than each other controller in at least one (metric, "
        f"convention); otherwise not supported; {TIE_RULE}",
        {},
        RankingEvidence(
            scenario=case, controllers=list(runs), failed=_failed(runs), metrics=per_metric,
            first_pairs=sum(firsts), tied_first_pairs=sum(tied), matching_pairs=sum(matches), pairs=len(firsts),
        ),  # fmt: skip
    )


# -- chattering (Figs. 7 and 13) ------------------------------------------------------------------


def _per_sample(res: SimResult | None, tv: float, window: tuple[float, float] | None) -> float:
    """Mean ``|Δu|`` per sample interval of a run that reached its horizon: its TV over the intervals."""
    if res is None or not res.ok or not math.isfinite(tv):
        return math.nan
    a, b = window if window is not None else (float(res.t[0]), float(res.t[-1]))
    n = round((b - a) / float(res.t[1] - res.t[0]))
    return tv / n if n > 0 else math.nan


def _pulse_response(sc: Scenario, r: Run, ref: Run | None) -> dict[str, Any]:
    """Does the chattering window hold the response to the scenario's event? ``ref`` is the same run without
    the pulse: the share of the window's TV that the pulse changed, ``|TV - TV_nf| / TV``, above
    ``RULES["pulse_tv_share"]`` says yes; the time by which ``|e - e_nf|`` was back within its recovery band
    (:func:`force_deviation`) is shown with it. The fields of :class:`~hosmc.paper.evidence.ChatteringRun`
    (none without ``ref``)."""
    t_ev = sc.metrics.event_time
    if t_ev is None or ref is None or r.result is None or ref.result is None or not (r.ok and ref.ok):
        return {}
    rec = force_deviation(r.result, ref.result, t_ev, sc.metrics.recovery_fraction)[1]
    tv, tv_nf = r.metrics["TV"], ref.metrics["TV"]
    share = abs(tv - tv_nf) / tv if tv > 0.0 else 0.0
    return {
        "recovered_at": t_ev + rec if math.isfinite(rec) else math.nan,
        "TV_without_pulse": tv_nf,
        "pulse_tv_share": share,
        "in_window": bool(share > RULES["pulse_tv_share"]),
    }


def claim_chattering(
    base: Base, variants: Variants, envelopes: Envelopes | None = None,
    nof: Mapping[str, Mapping[str, Run]] | None = None,
) -> Claim:  # fmt: skip
    """Figs. 7 and 13: the control of APID-TOSMC chatters less than the others'.

    Chattering is measured on the commanded control ``u`` (what the controller's law produces) by its
    total variation and its high-frequency power share over the chattering window. With ``nof`` (the runs
    without the pulses) each run also says whether the window holds the pulse response (it must not: a
    chattering window that starts at the pulse measures the response to it, not chattering).
    """
    verdicts, per_scn = [], {}
    for key, (sc, runs) in base.items():
        if PROPOSED not in runs:
            continue
        fig, compared = CHATTERING_FIGURES.get(key, (None, ()))
        others = [n for n in compared if n in runs]
        lower_tv = beats(runs, key, PROPOSED, others, "TV", envelopes)
        lower_hf = beats(runs, key, PROPOSED, others, "hf_share", envelopes)
        v = "supported" if (lower_tv and lower_hf) else "partly" if (lower_tv or lower_hf) else "not supported"
        verdicts.append(v)
        cw = sc.metrics.chattering_window
        per_scn[key] = ChatteringScenario(
            verdict=v, figure=fig, compared=others, lower_tv=lower_tv, lower_hf_share=lower_hf,
            verdicts={n: {m: versus(runs, key, PROPOSED, n, m, envelopes) for m in ("TV", "hf_share")} for n in others},
            chattering_window=cw, event_time=sc.metrics.event_time, hf_cut=sc.metrics.hf_cut,
            controllers={
                n: ChatteringRun(
                    role="proposed" if n == PROPOSED else "compared" if n in others else "not in the figure",
                    **_status(r), TV=r.metrics["TV"], hf_share=r.metrics["hf_share"],
                    mean_jump=_per_sample(r.result, r.metrics["TV"], cw), u_max=r.metrics["u_max"],
                    u_applied_max=r.metrics["u_applied_max"], **_pulse_response(sc, r, (nof or {}).get(key, {}).get(n)),
                )
                for n, r in runs.items()
            },
        )  # fmt: skip
    # the variants that smooth APID-TOSMC's switching: does the claim hold then?
    sat = {}
    for key, vmap in variants.items():
        for vname, (vsc, vruns) in vmap.items():
            c = vsc.controllers.get(PROPOSED)
            if c is None or getattr(c, "switching", "sign") != "sat" or not vruns[PROPOSED].ok:
                continue
            others = [n for n in CHATTERING_FIGURES.get(key, (None, ()))[1] if n in vruns]
            me = vruns[PROPOSED].metrics
            sat[vname] = SatVariant(
                scenario=key, TV=me["TV"], hf_share=me["hf_share"],
                compared={
                    n: SatCompared(
                        vruns[n].metrics["TV"], vruns[n].metrics["hf_share"],
                        {m: versus(vruns, vname, PROPOSED, n, m, envelopes) for m in ("TV", "hf_share")},
                    )
                    for n in others
                },
                lower_in_both=beats(vruns, vname, PROPOSED, others, "TV", envelopes)
                and beats(vruns, vname, PROPOSED, others, "hf_share", envelopes),
            )  # fmt: skip
    return Claim(
        "chattering",
        "Less chattering (Figs. 7 and 13)",
        "The control signal of APID-TOSMC has less chattering than APID-SOSMC and ATOSMC (Fig. 7, setpoint) "
        "and than APID-SOSMC (Fig. 13, path following).",
        _combine(verdicts),
        "per scenario: supported if APID-TOSMC has both the lowest total variation and the lowest HF share "
        "of its commanded control among the controllers of the paper's figure, partly if one of the two, "
        f"otherwise not supported; overall: supported only if both scenarios are; {TIE_RULE}",
        {},
        ChatteringEvidence(per_scn, sat),
    )


# -- robustness to the force ----------------------------------------------------------------------


def claim_robustness(
    base: Base, nof: Mapping[str, Mapping[str, Run]], variants: Variants, envelopes: Envelopes | None = None
) -> Claim:
    """Robustness to the 1000 N force: the run stays ok and recovers; APID-TOSMC deviates least.

    ``nof`` holds the same runs without the pulses (:func:`hosmc.paper.runs.without_force`), so that
    ``e - e_nf`` is what the force itself caused.
    """
    verdicts, per_scn = [], {}
    for key, (sc, runs) in base.items():
        t_ev = sc.metrics.event_time
        if t_ev is None or PROPOSED not in runs:
            continue
        frac = sc.metrics.recovery_fraction
        ctrl = {}
        for n, r in runs.items():
            ref = nof[key][n]
            dev = (math.nan, math.nan)
            if r.result is not None and ref.result is not None:
                dev = force_deviation(r.result, ref.result, t_ev, frac)
            e_ev = float(np.interp(t_ev, r.result.t, np.abs(r.result["e"]))) if r.result is not None else math.nan
            ctrl[n] = RobustnessRun(
                **_status(r), abs_e_at_event=e_ev, peak_after_event=r.metrics["peak_after_event"],
                error_recovery=r.metrics["recovery_time"], max_deviation=dev[0], recovery_time=dev[1],
            )  # fmt: skip
        me = runs[PROPOSED]
        recovered = me.ok and math.isfinite(ctrl[PROPOSED].recovery_time)
        devs = {n: d.max_deviation for n, d in ctrl.items()}
        others = [n for n in runs if n != PROPOSED]
        smallest = beats(runs, key, PROPOSED, others, "max_deviation", envelopes, values=devs)
        for n in others:
            ctrl[n].verdict_proposed = versus(runs, key, PROPOSED, n, "max_deviation", envelopes, values=devs)
        for n in ctrl:
            ctrl[n].max_deviation_sensitivity = spread(envelopes, key, n, "max_deviation")
        v = "supported" if (recovered and smallest) else "partly" if recovered else "not supported"
        verdicts.append(v)
        pulses = [*sc.d_u.pulses, *sc.rho.pulses]
        per_scn[key] = RobustnessScenario(
            verdict=v, recovered=recovered, smallest_deviation=smallest, event_time=t_ev, recovery_fraction=frac,
            pulse=Pulse(pulses[0].magnitude, pulses[0].duration) if pulses else None, controllers=ctrl,
        )  # fmt: skip
    pulse_variants = {}
    for key, vmap in variants.items():
        base_p = base[key][0].d_u.pulses if key in base else ()
        for vname, (vsc, vruns) in vmap.items():
            if not vsc.d_u.pulses or not base_p or vsc.d_u.pulses == base_p:
                continue
            if vsc.d_u.pulses[0].duration == base_p[0].duration:
                continue
            p = vsc.d_u.pulses[0]
            pulse_variants[vname] = PulseVariant(
                key, Pulse(p.magnitude, p.duration),
                {
                    n: PulseVariantRun(**_status(r), peak_after_event=r.metrics["peak_after_event"],
                                       error_recovery=r.metrics["recovery_time"])
                    for n, r in vruns.items()
                },
            )  # fmt: skip
    return Claim(
        "robustness",
        "Robustness to the abrupt 1000 N force (Figs. 2-3, 8-9)",
        'APID-TOSMC is "very robust even in the existence of external perturbations and uncertainties '
        'compared to other approaches".',
        _combine(verdicts),
        "per scenario: supported if APID-TOSMC stays ok, recovers (|e − e_nf| back within its recovery band for "
        "good), and the force moves its error least (max |e − e_nf|) of the three; partly if it stays ok and "
        f"recovers; otherwise not supported; {TIE_RULE}",
        {},
        RobustnessEvidence(per_scn, pulse_variants),
    )


# -- adaptive gains -------------------------------------------------------------------------------


def _meets(value: float, threshold: float, sensitivity: float) -> Verdict | None:
    """``value >= threshold``, decided through :mod:`hosmc.stats` (it meets it when the outcome is "better"):
    a margin inside the sensitivity is a tie (it does not meet the threshold); None for a non-finite value."""
    if not math.isfinite(value):
        return None
    return compare_single(value, threshold, sensitivity, 0.0, lower_is_better=False)


def _met(v: Verdict | None) -> bool:
    return v is not None and v.outcome == "better"


def claim_gains(base: Base, envelopes: Envelopes | None = None) -> Claim:
    """Figs. 4-6, 10-12: the PID gains of APID-TOSMC adapt online."""
    verdicts, per_scn = [], {}
    for key, (_sc, runs) in base.items():
        r = runs.get(PROPOSED)
        if r is None or r.result is None:
            continue
        res = r.result
        gains, sup, part = {}, [], []
        for g in GAINS:
            y = res[f"ctrl.{g}"]
            k0, kT = float(y[0]), float(y[-1])
            exc = gain_excursion(res, g)
            change = abs(kT - k0)
            hit = np.nonzero(np.abs(y - k0) >= RULES["gain_t_share"] * change)[0] if change > 0 else []
            sens = spread(envelopes, key, PROPOSED, f"excursion_{g}")
            m_sup, m_part = _meets(exc, RULES["gain_supported"], sens), _meets(exc, RULES["gain_partly"], sens)
            sup.append(_met(m_sup))
            part.append(_met(m_part))
            gains[g] = GainRecord(
                sensitivity=sens, vs_supported=m_sup, vs_partly=m_part, initial=k0, final=kT, min=float(y.min()),
                max=float(y.max()), max_rel_excursion=exc, t_share=float(res.t[hit[0]]) if len(hit) else math.nan,
            )  # fmt: skip
        v = _verdict(all(sup), any(part))
        verdicts.append(v)
        per_scn[key] = GainsScenario(v, gains)
    return Claim(
        "gains",
        "Adaptive PID gains (Figs. 4-6 and 10-12)",
        'The PID sliding-surface gains are "adaptively changing over time", tuned online towards an optimal estimate.',
        _combine(verdicts),
        f"per scenario: supported if every gain moves by at least {100 * RULES['gain_supported']:g} % of its "
        f"initial value, partly if at least one moves by {100 * RULES['gain_partly']:g} % or more, otherwise "
        "not supported; an excursion within its numerical sensitivity of a threshold is a tie and does not "
        "meet it",
        {k: RULES[k] for k in ("gain_supported", "gain_partly", "gain_t_share")},
        GainsEvidence(per_scn),
    )


# -- stability proof ------------------------------------------------------------------------------


def _v_increase(res: SimResult) -> VIncrease:
    """How often the proof's function V (``ctrl.V``) increases over one run: the share of the sample steps on
    which ``V_(k+1) - V_k`` exceeds ``RULES["v_increase_rel_tol"] · max |V|``, and the sum of the increases."""
    V = res["ctrl.V"]
    V = V[np.isfinite(V)]
    dV = np.diff(V)
    tol = RULES["v_increase_rel_tol"] * float(np.max(np.abs(V))) if len(V) else 0.0
    inc = dV > tol
    return VIncrease(
        status=str(getattr(res.status, "value", res.status)),
        V0=float(V[0]) if len(V) else math.nan,
        VT=float(V[-1]) if len(V) else math.nan,
        Vmax=float(V.max()) if len(V) else math.nan,
        share_increase=float(np.mean(inc)) if len(dV) else math.nan,
        sum_increase=float(np.sum(dV[inc])),
    )


def claim_stability(
    base: Base, variants: Variants, envelopes: Envelopes | None = None,
    implicit: Mapping[str, SimResult] | None = None,
) -> Claim:  # fmt: skip
    """Eq. (18) / "global stability": reconstruction §2.1.7 shows the inequality is false; test V numerically.

    ``implicit[key]`` (:func:`hosmc.paper.runs.implicit_run`) is APID-TOSMC with the implicit sign term on the
    same scenario: V is counted on it too, so that the verdict does not rest on the explicit law's
    sample-rate switching alone.
    """
    per_scn, any_increase = {}, False
    for key, (_sc, runs) in base.items():
        r = runs.get(PROPOSED)
        if r is None or r.result is None:
            continue
        res = r.result
        d = StabilityScenario(_v_increase(res), math.nan)
        # Eqs. (17)-(18) bound -s''^2 (k_d e' + k_p e + k_i z_I) by a non-positive number; evaluated with the
        # estimated gains (the ideal ones are undefined) it is positive whenever P_hat < 0 and s'' != 0
        term = -(res["ctrl.s_ddot"] ** 2) * res["ctrl.P_hat"]
        any_increase |= d.explicit.share_increase > 0.0
        d.share_term_positive = float(np.mean(term > 0.0))
        imp = (implicit or {}).get(key)
        if imp is not None:
            d.implicit = _v_increase(imp)
            any_increase |= d.implicit.share_increase > 0.0
        per_scn[key] = d
    literal = {}
    for vmap in variants.values():
        for vname, (vsc, vruns) in vmap.items():
            c = vsc.controllers.get(PROPOSED)
            if c is not None and getattr(c, "singular", "") == "paper":
                rr = vruns[PROPOSED]
                literal[vname] = LiteralRun(**_status(rr), u_max=rr.metrics["u_max"])
                st = (envelopes or {}).get(vname, {}).get(PROPOSED, {}).get("status")
                if st is not None:  # how many rounding-level reruns ended otherwise than this run
                    literal[vname].reruns, literal[vname].reruns_status_changed = st.n, st.lost
    return Claim(
        "stability",
        "Stability proof (Eqs. 9-18)",
        "Lyapunov theory validates the stability; with k3 > k̂_d|μ| the system is globally stable and reaches "
        "the sliding surface in finite time.",
        "not supported" if any_increase else "partly",
        "not supported if the proof's function V increases on any sample of our runs (V' ≤ 0 fails), counted "
        "with the paper's explicit sign term and with the implicit one (no sample-rate switching); partly if V "
        "never increased (the proof is still invalid, reconstruction §2.1.7)",
        {"v_increase_rel_tol": RULES["v_increase_rel_tol"]},
        StabilityEvidence(per_scn, literal),
    )


# -- tracking -------------------------------------------------------------------------------------


def claim_tracking(base: Base) -> Claim:
    """Figs. 2-3, 8-9: APID-TOSMC stabilises / tracks (settles into the band and stays)."""
    verdicts, per_scn = [], {}
    for key, (sc, runs) in base.items():
        ctrl = {}
        for n, r in runs.items():
            tail = math.nan
            if r.result is not None and r.ok:
                t1 = float(r.result.t[-1])
                tail = hm.max_abs(r.result.t, r.result["e"], (max(0.0, t1 - RULES["tail_s"]), t1))
            ctrl[n] = TrackingRun(**_status(r), settling_time=r.metrics["settling_time"], tail_max_abs_e=tail)
        me = runs.get(PROPOSED)
        ok = me is not None and me.ok and math.isfinite(me.metrics["settling_time"])
        verdicts.append("supported" if ok else "not supported")
        per_scn[key] = TrackingScenario(sc.metrics.settle_tol, ctrl)
    return Claim(
        "tracking",
        "Stabilisation and tracking (Figs. 2-3 and 8-9)",
        'APID-TOSMC "can achieve favorable and satisfied trajectory tracking control performance" and '
        '"perfectly control[s] the inverted pendulum".',
        _combine(verdicts),
        "supported if APID-TOSMC stays ok and settles into the band for good in both scenarios",
        {"tail_s": RULES["tail_s"]},
        TrackingEvidence(per_scn),
    )


# -- third order --------------------------------------------------------------------------------------------


def claim_third_order(
    orders: Mapping[str, Sequence[OrderRuns | Mapping[str, Any]]],
    sliding: Mapping[str, SlidingRun | Mapping[str, Any]] | None = None,
) -> Claim:
    """The title's "third order": is APID-TOSMC in a third-order sliding mode on ``s`` (``s = s' = s'' = 0``)?

    ``sliding[scenario]`` is :func:`hosmc.paper.runs.sliding_run` (a long run with a short ``Ts``): a
    third-order sliding mode keeps ``s`` and ``s'`` near 0 with ``s''``; if ``s`` grows over the run, only
    ``s''`` slides (first-order sliding on ``s''``) and the log-log slopes of ``max |s|`` and ``max |s'|``
    against ``Ts`` (``orders[scenario]``, :func:`order_runs`, the explicit law first) are not accuracy orders
    at all. Supported if in every scenario ``s`` does not grow (``|s(T)| <= |s(T/10)|``; not checked without
    ``sliding``) and the slopes are at least 3, 2, 1 minus ``order_tol``; otherwise not supported.
    """
    tol = RULES["order_tol"]
    want = dict(ORDER_SIGNALS)
    verdicts = []
    drift: dict[str, bool] = {}
    recs = {k: [OrderRuns.of(o) for o in per] for k, per in orders.items()}
    long = {k: SlidingRun.of(v) for k, v in (sliding or {}).items()}
    for key, per in recs.items():
        sl = next(o for o in per if o.discretization == "explicit").slopes
        orders_ok = all(sl[n] >= w - tol for n, w in want.items())
        sr = long.get(key)
        if sr is not None and sr.finished:
            drift[key] = bool(abs(sr.s_end) > abs(sr.s_early))
        converges = not drift.get(key, False)
        verdicts.append("supported" if converges and orders_ok else "not supported")
    return Claim(
        "third_order",
        "Third-order sliding mode (the title)",
        "APID-TOSMC is a third-order sliding mode controller (title, abstract, section 2).",
        _combine(verdicts),
        "a third-order sliding mode on s keeps s, s' and s'' at 0 together. Per scenario: not supported if s "
        "grows over a long run (|s(T)| > |s(T/10)|: first-order sliding on s'' only, s and s' do not converge); "
        f"otherwise supported if the log-log slopes of max |s|, |s'|, |s''| against Ts (Ts from {ORDER_PERIODS[0]:g} "
        f"to {ORDER_PERIODS[-1]:g} s, explicit sign) are at least 3, 2, 1 minus {tol:g} (Levant's accuracy orders), "
        "not supported if not",
        {"order_tol": tol},
        ThirdOrderEvidence(recs, list(ORDER_PERIODS), long, drift),
    )


def decide_claims(
    base: Base, nof: Mapping[str, Mapping[str, Run]], variants: Variants,
    orders: Mapping[str, Sequence[OrderRuns]] | None = None, envelopes: Envelopes | None = None,
    implicit: Mapping[str, SimResult] | None = None, sliding: Mapping[str, SlidingRun] | None = None,
) -> list[Claim]:  # fmt: skip
    """Every claim, decided from the runs: rankings, chattering, robustness, gains, stability, tracking and,
    given ``orders``, the accuracy orders of the title's "third order" (with ``sliding``, the long runs of
    :func:`hosmc.paper.runs.sliding_run`). ``envelopes`` (by base key and by variant name,
    :func:`hosmc.paper.envelope.measure`) are the numerical sensitivities of the comparisons; ``implicit`` (by
    base key, :func:`hosmc.paper.runs.implicit_run`) the runs of the implicit law for the stability claim."""
    claims = [claim_ranking(bs, base[bs.key][1], envelopes) for bs in BASE_SCENARIOS if bs.key in base]
    claims.append(claim_chattering(base, variants, envelopes, nof))
    claims.append(claim_robustness(base, nof, variants, envelopes))
    claims.append(claim_gains(base, envelopes))
    claims.append(claim_stability(base, variants, envelopes, implicit))
    claims.append(claim_tracking(base))
    if orders:
        claims.append(claim_third_order(orders, sliding))
    return claims
