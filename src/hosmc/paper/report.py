"""The reproduction report as Markdown, rendered from the tables, the claims and the scenarios.

Nothing here decides anything: verdicts and numbers come from :mod:`hosmc.paper.claims` and
:mod:`hosmc.paper.tables`; this module only formats them. Every metric is named by its signal and span
(:func:`hosmc.paper.fmt.metric_header`). Section numbers "§" refer to docs/reconstruction.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from ..controllers import REGISTRY as CONTROLLERS
from ..plots import GAIN_SYMBOL
from ..results import versions
from ..scenario import Scenario
from ..stats import Verdict
from .assumptions import ASSUMPTION_COLUMNS
from .claims import GAINS, Claim
from .data import CITATION, DOI, FIGURES, HISTORY, PAPER_TABLES, PROPOSED, RULES, BaseScenario
from .evidence import ChatteringRun, VIncrease
from .fmt import (
    footnotes,
    g,
    label,
    md_table,
    metric_header,
    metric_unit,
    metric_where,
    never,
    pct,
    rank_text,
    verdict_text,
)
from .fmt import status_text as _status_text
from .runs import Run

__all__ = [
    "table_markdown",
    "sensitivity_markdown",
    "assumptions_markdown",
    "claim_evidence",
    "claim_summary",
    "history_markdown",
    "envelope_markdown",
    "render_report",
]

_ROLE = {"proposed": "proposed", "compared": "compared in the paper's figure", "not in the figure": "not in the figure"}


def _st(d: Any) -> str:
    """The status of a record with ``status`` and ``t_fail`` (:mod:`hosmc.paper.evidence`)."""
    return _status_text(d.status, d.t_fail)


def _verdict_badge(v: str) -> str:
    return f"**{v}**"


# -- tables ---------------------------------------------------------------------------------------


def table_markdown(bs: BaseScenario, sc: Scenario, rows: Sequence[Mapping[str, Any]]) -> str:
    """Table 1 or 2 as Markdown: ours (integral and sum conventions), the paper's values, chattering, ``max |u|``."""
    ours = ("IAE", "ITAE", "ISE", "IAE_sum", "ITAE_sum", "ISE_sum")
    control = ("TV", "hf_share", "u_max", "u_applied_max")
    head = [
        "controller",
        "status",
        *(metric_header(m, sc) for m in ours),
        "**paper** IAE",
        "**paper** ITAE",
        "**paper** ISE",
        "IAE_sum / paper IAE",
        *(metric_header(m, sc) for m in control),
    ]
    body = []
    for r in rows:
        body.append(
            [label(r["controller"]), _status_text(r["status"], r["t_fail"])]
            + [g(r[m]) for m in ours]
            + [g(r[f"paper_{m}"], 6) for m in ("IAE", "ITAE", "ISE")]
            + [g(r["IAE_sum"] / r["paper_IAE"], 3) if math.isfinite(r["paper_IAE"]) else "–"]
            + [g(r[m]) for m in control]
        )
    same = all(r["u_max"] == r["u_applied_max"] for r in rows)
    u_unit = metric_unit("u_max", sc)
    notes = (
        f"IAE, ITAE, ISE: trapezoid integrals of the error on the {g(sc.Ts)} s grid, over the "
        f"{metric_where('IAE', sc)}. *_sum: plain sums of error samples every {g(sc.metrics.sum_period)} s, over "
        f"the {metric_where('IAE_sum', sc)} (reconstruction §4.3). TV = Σ|u_(k+1) − u_k| and HF share = share of "
        f"the power above {g(sc.metrics.hf_cut)} Hz, both of the commanded control u over "
        f"{metric_where('TV', sc)}. max |u|: the largest commanded control u and the largest applied control "
        f"u_applied [{u_unit}], over the {metric_where('u_max', sc)}"
        + ("; they are equal in every run of this table." if same else ".")
        + f" Paper: Table {bs.table}, units and sampling not stated. "
        + footnotes([r["controller"] for r in rows])
    )
    return f"**Table {bs.table}, {bs.title}** (source `{sc.source}`)\n\n" + md_table(head, body) + "\n" + notes + "\n"


def _paper_ratio(key: str, runs: Mapping[str, Run]) -> str:
    """APID-TOSMC's IAE_sum over the paper's IAE: are the magnitudes of the paper's table reached?"""
    p = PAPER_TABLES.get(key, {}).get(PROPOSED, {}).get("IAE")
    if p is None or PROPOSED not in runs or not runs[PROPOSED].ok:
        return "–"
    return g(runs[PROPOSED].metrics["IAE_sum"] / p, 3)


def sensitivity_markdown(rows: Sequence[Mapping[str, Any]], sc: Scenario) -> str:
    """The sensitivity table: how the ranking and the statuses move under each open reading.

    ``sc`` (a base scenario) gives the units and spans of the metric headers.
    """
    names = list(dict.fromkeys(n for r in rows for n in r["runs"]))
    head = (
        ["scenario", "variant", "what changes"]
        + [f"{label(n)} status" for n in names]
        + [
            f"{metric_header('IAE', sc)}: " + " / ".join(label(n) for n in names),
            "APID-TOSMC IAE_sum / paper IAE",
            "ranking by IAE",
            "ranking by IAE_sum",
            f"ranking by TV ({metric_where('TV', sc)}, chattering)",
            "APID-TOSMC first by IAE?",
        ]
    )
    body = []
    for r in rows:
        runs = r["runs"]
        failed = [n for n, x in runs.items() if not x.ok]
        body.append(
            [
                r["scenario"],
                "base" if r["variant"] == "base" else f"`{r['variant']}`",
                "the base scenario" if r["variant"] == "base" else r["description"],
            ]
            + [_status_text(runs[n].status, runs[n].t_fail) if n in runs else "–" for n in names]
            + [
                " / ".join(g(runs[n].metrics["IAE"]) if n in runs else "–" for n in names),
                _paper_ratio(r["scenario"], runs),
                rank_text(r["rank_IAE"], failed, r.get("rel_IAE")),
                rank_text(r["rank_IAE_sum"], failed, r.get("rel_IAE_sum")),
                rank_text(r["rank_TV"], failed, r.get("rel_TV")),
                r.get("first_IAE", "–"),
            ]
        )
    return (
        md_table(head, body) + "\nA failed run (diverged or left |θ| < π/2) is ranked last and marked; its "
        "metrics cover only the time before it stopped. The windows are scaled with a variant's horizon. "
        "≈ marks a tie: the two values differ by no more than their numerical sensitivities (measured on each "
        "variant, see *Numerical sensitivity*); \"tie\" in the last column: no controller is better than "
        "APID-TOSMC, but at least one ties with it. "
        + footnotes(names)
        + "\n"
    )


def assumptions_markdown(rows: Sequence[Sequence[str]]) -> str:
    """The table of readings (:func:`hosmc.paper.assumptions.assumption_rows`) as Markdown."""
    return md_table(ASSUMPTION_COLUMNS, rows)


# -- claims ---------------------------------------------------------------------------------------


def _ranking_evidence(c: Claim, scs: Mapping[str, Scenario]) -> str:
    n = c.evidence
    rows = []
    for m in ("IAE", "ITAE", "ISE"):
        d = n.metrics[m]
        rows.append(
            [
                m,
                rank_text(d.paper_order),
                rank_text(d.ours_integral, n.failed, d.ours_integral_relations),
                rank_text(d.ours_sum, n.failed, d.ours_sum_relations),
                f"{pct(d.margin_paper_pct)} vs {label(d.best_other_paper)}",
                (
                    f"vs {label(d.best_other_ours)}: {verdict_text(d.verdict_ours)}"
                    if d.best_other_ours
                    else "–"
                ),
            ]
        )
    head = [
        "metric",
        "paper order",
        "our order (integral)",
        "our order (sum)",
        "paper: APID-TOSMC vs best other",
        "ours: APID-TOSMC vs best other",
    ]
    return md_table(head, rows) + (
        f"\nAPID-TOSMC ranks first (better than each other controller) in {n.first_pairs} of {n.pairs} "
        f"(metric, convention) pairs and ties for first in {n.tied_first_pairs}; our order equals the "
        f"paper's, every pair decided, in {n.matching_pairs} of {n.pairs}. ≈ marks a tie; margins are "
        "relative to the other controller's value, sensitivities are the sum of the two runs' envelopes "
        "(*Numerical sensitivity*). " + footnotes(n.controllers)
    )


def _ranking_summary(c: Claim) -> str:
    n = c.evidence
    return (
        f"IAE ours: {rank_text(n.metrics['IAE'].ours_integral, n.failed, n.metrics['IAE'].ours_integral_relations)}; "
        f"paper: {rank_text(n.metrics['IAE'].paper_order)}; APID-TOSMC first in {n.first_pairs} of {n.pairs} "
        f"(metric, convention), tied for first in {n.tied_first_pairs}"
    )


def _sens_pct(s: float | None, value: float) -> str:
    """A sensitivity [value unit] as a share of ``value``, in %; ``–`` when not measured."""
    if s is None or not math.isfinite(value) or value == 0.0:
        return "–"
    if s == math.inf:
        return "∞"
    return f"{g(100 * s / abs(value), 2)} %"


def _threshold_text(v: Verdict | None, threshold: float) -> str:
    """``yes`` / ``no`` / ``tie`` of a value against a threshold (:func:`hosmc.stats.compare_single`)."""
    if v is None:
        return "–"
    return {"better": "yes", "worse": "no", "tie": "tie"}[v.outcome]


def _chattering_evidence(c: Claim, scs: Mapping[str, Scenario]) -> str:
    per = c.evidence.scenarios
    sc0 = next(iter(scs.values()))
    rows = []
    for key, d in per.items():
        for name, x in d.controllers.items():
            rows.append(
                [
                    f"{key} (Fig. {d.figure if d.figure is not None else '–'})",
                    label(name),
                    _ROLE[x.role],
                    g(x.TV),
                    g(x.TV_without_pulse),
                    _in_window_text(x),
                    g(x.hf_share),
                    g(x.mean_jump),
                    g(x.u_max),
                    g(x.u_applied_max),
                ]
            )
    u_unit = metric_unit("TV", sc0)
    head = [
        "scenario",
        "controller",
        "role",
        metric_header("TV", sc0),
        f"TV of the same run without the pulse [{u_unit}]",
        "pulse response in the window?",
        metric_header("hf_share", sc0),
        f"mean |Δu| per sample [{u_unit}] (commanded u, {metric_where('TV', sc0)})",
        metric_header("u_max", sc0),
        metric_header("u_applied_max", sc0),
    ]
    ev = md_table(head, rows)
    vrows = [
        [key, label(n), verdict_text(v["TV"]), verdict_text(v["hf_share"])]
        for key, d in per.items()
        for n, v in d.verdicts.items()
    ]
    if vrows:
        ev += "\nAPID-TOSMC against each controller of the paper's figure:\n\n" + md_table(
            ["scenario", "against", "TV", "HF share"], vrows
        )
    windows = "; ".join(
        f"{k}: {metric_where('TV', scs[k])}"
        + (f", the pulse at {g(d.event_time)} s" if d.event_time is not None else "")
        for k, d in per.items()
        if k in scs
    )
    ev += (
        f"\nChattering windows: {windows}. A window must not hold the response to the pulse: \"pulse response in "
        "the window?\" is yes when the pulse changes the window's TV by more than "
        f"{g(100 * RULES['pulse_tv_share'])} % (against the same run without the pulse); the time at which "
        "|e − e_nf| was back within its recovery band (robustness claim) is shown with it (an explicit sign law's "
        "run and its twin drift apart at the level of their chattering, so that band may be reached late or "
        "never while the TV is unchanged). "
        f"HF share = share of the power of the commanded control "
        f"above {g(sc0.metrics.hf_cut)} Hz. The literal law has k3·sign(s'') directly in r (reconstruction §2.1.7), "
        "so its control switches by about 2·k3/(k̂_d·G) at every sample. Per scenario: "
        + "; ".join(f"{k}: {d.verdict}" for k, d in per.items())
        + "."
    )
    sat = c.evidence.sat_variants
    if sat:
        sat_rows = [
            [
                vname,
                g(d.TV),
                g(d.hf_share),
                ", ".join(
                    f"{label(n)}: {g(x.TV)} / {g(x.hf_share)} (TV {verdict_text(x.verdicts['TV'])}; "
                    f"HF share {verdict_text(x.verdicts['hf_share'])})"
                    if x.verdicts
                    else f"{label(n)}: {g(x.TV)} / {g(x.hf_share)}"
                    for n, x in d.compared.items()
                ),
                "yes" if d.lower_in_both else "no",
            ]
            for vname, d in sat.items()
        ]
        ev += "\n\nWith sign(s'') replaced by sat(s''/φ) in APID-TOSMC only (variants `*_sat`):\n\n" + md_table(
            [
                "variant",
                f"APID-TOSMC TV [{u_unit}]",
                "APID-TOSMC HF share",
                "compared: TV / HF share",
                "APID-TOSMC lower in both?",
            ],
            sat_rows,
        )
    return ev + "\n" + footnotes(CONTROLLERS)


def _in_window_text(x: ChatteringRun) -> str:
    v = x.in_window
    if v is None:
        return "–"
    at = x.recovered_at
    rec = f"|e − e_nf| back in its band at {g(at)} s" if math.isfinite(at) else "|e − e_nf| not back in its band"
    return f"{'yes' if v else 'no'}: the pulse changed TV by {g(100 * x.pulse_tv_share, 2)} %; {rec}"


def _chattering_summary(c: Claim, scs: Mapping[str, Scenario]) -> str:
    return "; ".join(
        f"{k}: TV "
        + " / ".join(f"{label(n)} {g(x.TV, 3)} {metric_unit('TV', scs[k])}" for n, x in d.controllers.items())
        + _against({n: v["TV"] for n, v in d.verdicts.items()})
        for k, d in c.evidence.scenarios.items()
    )


def _robustness_evidence(c: Claim, scs: Mapping[str, Scenario]) -> str:
    per = c.evidence.scenarios
    sc0 = next(iter(scs.values()))
    xu = sc0.plant.units[0] or "x-units"
    rows = [
        [
            key,
            label(n),
            _st(x),
            g(x.abs_e_at_event),
            g(x.peak_after_event),
            g(x.max_deviation),
            _sens_pct(x.max_deviation_sensitivity, x.max_deviation),
            never(x.recovery_time),
            never(x.error_recovery),
            verdict_text(x.verdict_proposed) if x.verdict_proposed is not None else "–",
        ]
        for key, d in per.items()
        for n, x in d.controllers.items()
    ]
    frac = next(iter(per.values())).recovery_fraction if per else sc0.metrics.recovery_fraction
    head = [
        "scenario",
        "controller",
        "status",
        f"|e| at the event [{xu}]",
        metric_header("peak_after_event", sc0),
        f"max |e − e_nf| [{xu}] (t ≥ event)",
        "its numerical sensitivity",
        f"recovery time [s]: |e − e_nf| within {g(100 * frac)} % of its peak",
        f"|e| within {g(100 * frac)} % of its peak after the event [s] (transient included)",
        "APID-TOSMC against it (max |e − e_nf|)",
    ]
    ev = md_table(head, rows)
    ev += (
        "\ne_nf: the same run without the pulse, so e − e_nf is what the force itself caused. Recovery time: from "
        f"the event until |e − e_nf| stays within {g(frac)} times its peak after the event, to the end of the run "
        '("never": it did not; docs/verdicts.md). The last time column applies the same band to |e| itself; it '
        "also counts whatever transient was still decaying at the event, so it is shown for comparison only. "
        "Per scenario: " + "; ".join(f"{k}: {d.verdict}" for k, d in per.items()) + ". "
    )
    pulse = next((d.pulse for d in per.values() if d.pulse is not None), None)
    if pulse is not None:
        ev += (
            f"The force is a GUESS: a {g(pulse.magnitude)} N rectangular pulse of {g(pulse.duration * 1e3)} ms "
            f"(impulse {g(pulse.magnitude * pulse.duration)} N·s), reconstruction §1.3."
        )
    pv = c.evidence.pulse_variants
    if pv:
        pv_rows = [
            [
                f"`{vname}`",
                f"{g(d.pulse.duration * 1e3)} ms ({g(d.pulse.magnitude * d.pulse.duration)} N·s)",
                label(n),
                _st(x),
                g(x.peak_after_event),
                never(x.error_recovery),
            ]
            for vname, d in pv.items()
            for n, x in d.controllers.items()
        ]
        ev += "\n\nUnder a longer pulse (variants):\n\n" + md_table(
            [
                "variant",
                "pulse",
                "controller",
                "status",
                metric_header("peak_after_event", sc0).split(" (")[0],
                f"|e| within {g(100 * sc0.metrics.recovery_fraction)} % of its peak after the event [s] (transient "
                "included: no twin run without the pulse)",
            ],
            pv_rows,
        )
    return ev + "\n" + footnotes(CONTROLLERS)


def _robustness_summary(c: Claim, scs: Mapping[str, Scenario]) -> str:
    return "; ".join(
        f"{k}: max |e − e_nf| "
        + " / ".join(f"{label(n)} {g(x.max_deviation)}" for n, x in d.controllers.items())
        + f" {scs[k].plant.units[0] or 'x-units'}"
        + _against(
            {n: x.verdict_proposed for n, x in d.controllers.items() if x.verdict_proposed is not None}
        )
        for k, d in c.evidence.scenarios.items()
    )


def _against(verdicts: Mapping[str, Verdict | None]) -> str:
    """`` (APID-TOSMC: tie with APID-SOSMC†, better than ATOSMC‡)``: the outcomes of a claim's comparisons."""
    words = {"better": "better than", "worse": "worse than", "tie": "tie with"}
    parts = [f"{words[v.outcome]} {label(n)}" for n, v in verdicts.items() if v is not None]
    return f" (APID-TOSMC: {', '.join(parts)})" if parts else ""


def _gains_evidence(c: Claim, scs: Mapping[str, Scenario]) -> str:
    per = c.evidence.scenarios
    rows = [
        [
            key,
            GAIN_SYMBOL[gn],
            g(x.initial),
            g(x.final, 6),
            g(x.min, 6),
            g(x.max, 6),
            g(100.0 * x.max_rel_excursion, 3) + " %",
            _sens_pct(x.sensitivity, x.max_rel_excursion),
            _threshold_text(x.vs_partly, RULES["gain_partly"]),
            _threshold_text(x.vs_supported, RULES["gain_supported"]),
            g(x.t_share),
        ]
        for key, d in per.items()
        for gn, x in d.gains.items()
    ]
    head = [
        "scenario",
        "gain",
        "initial (GUESS)",
        "final",
        "min",
        "max",
        "max |k − k(0)| / k(0)",
        "its numerical sensitivity",
        f"≥ {g(100 * RULES['gain_partly'])} %?",
        f"≥ {g(100 * RULES['gain_supported'])} %?",
        f"t by which {g(100 * RULES['gain_t_share'])} % of the final change was reached [s]",
    ]
    return md_table(head, rows) + (
        "\nThe expectation of reconstruction §4.3 (reading 4): the gains barely move, because the adaptation "
        "laws of Eq. (16) are proportional to s''², which the switching term keeps near zero. The \"optimal "
        "estimation\" the paper mentions cannot be checked: the ideal gains k_p, k_i, k_d of Eq. (9) are never "
        "defined. The paper's Figs. 4-6 and 10-12 are not in the available text, so their shapes cannot be "
        "compared. Per scenario: " + "; ".join(f"{k}: {d.verdict}" for k, d in per.items()) + "."
    )


def _gains_summary(c: Claim, scs: Mapping[str, Scenario]) -> str:
    return "; ".join(
        f"{k}: "
        + ", ".join(
            f"{GAIN_SYMBOL[gn]} {g(d.gains[gn].initial)} → {g(d.gains[gn].final, 5)}" for gn in GAINS
        )
        for k, d in c.evidence.scenarios.items()
    )


def _stability_evidence(c: Claim, scs: Mapping[str, Scenario]) -> str:
    per = c.evidence.scenarios
    sc0 = next(iter(scs.values()))
    ev = (
        "Reconstruction §2.1.7: Eq. (18) replaces −s''²(k_d e' + k_p e + k_i ∫e) by −s''²(k_d|e'| + k_p|e| + "
        "k_i∫|e|), which is not a valid bound: the first term is not sign-definite (e = −0.1, e' = ∫e = 0 "
        "gives +0.1·k_p·s''²). Even granting V' ≤ 0, it would bound s'', s', s and the gain errors, not make "
        "e converge. The cancellation behind Eq. (17) also needs the singular term k1 s s'/(s'' − ε), which "
        "the regularisation used here (a deviation) does not cancel exactly.\n\n"
    )
    rows = [
        [
            key,
            g(d.explicit.V0),
            g(d.explicit.VT),
            g(d.explicit.Vmax),
            g(100 * d.explicit.share_increase, 3) + " %",
            g(d.explicit.sum_increase),
            g(100 * d.share_term_positive, 3) + " %",
            _implicit_v(d.implicit),
        ]
        for key, d in per.items()
    ]
    ev += md_table(
        [
            "scenario",
            "V(0)",
            "V(T)",
            "max V",
            "samples where V increased",
            "sum of the increases",
            "samples where the Eq. (18) term −s''²·P̂ > 0",
            "implicit sign term: samples where V increased",
        ],
        rows,
    )
    ev += (
        "\nV is Eq. (9), with the undefined ideal gains set to the initial ones (GUESS), as reported by the "
        "controller (`ctrl.V`). An increase counts when V_(k+1) − V_k exceeds "
        f"{g(c.thresholds['v_increase_rel_tol'])}·max V. The last column is the same count on the same scenario "
        "with the implicit sign term (docs/implicit.md), which does not switch at every sample: an increase of V "
        "there is not an artefact of chattering."
    )
    lit = c.evidence.literal_singular
    if lit:
        u_unit = metric_unit("u_max", sc0)
        ev += (
            " With the literal singular term of Eq. (14): "
            + "; ".join(
                f"`{v}`: {_st(d)}, max |u| = {g(d.u_max)} {u_unit} (commanded u, {metric_where('u_max', sc0)})"
                + (
                    f", and {d.reruns_status_changed} of its {d.reruns} reruns perturbed at rounding level "
                    "ended with another status"
                    if d.reruns is not None
                    else ""
                )
                for v, d in lit.items()
            )
            + "."
        )
    return ev


def _implicit_v(d: VIncrease | None) -> str:
    if d is None:
        return "–"
    if d.status != "ok":
        return f"{d.status}; {g(100 * d.share_increase, 3)} % before it stopped"
    return g(100 * d.share_increase, 3) + " %"


def _stability_summary(c: Claim, scs: Mapping[str, Scenario]) -> str:
    return "V increased on " + ", ".join(
        f"{g(100 * d.explicit.share_increase, 3)} % of the samples ({k}"
        + (f"; implicit sign term: {_implicit_v(d.implicit)}" if d.implicit is not None else "")
        + ")"
        for k, d in c.evidence.scenarios.items()
    )


def _tracking_evidence(c: Claim, scs: Mapping[str, Scenario]) -> str:
    per = c.evidence.scenarios
    sc0 = next(iter(scs.values()))
    xu = sc0.plant.units[0] or "x-units"
    tol = next(iter(per.values())).settle_tol if per else sc0.metrics.settle_tol
    rows = [
        [key, label(n), _st(x), g(x.settling_time), g(x.tail_max_abs_e)]
        for key, d in per.items()
        for n, x in d.controllers.items()
    ]
    head = [
        "scenario",
        "controller",
        "status",
        f"settling time into |e| ≤ {g(tol)} {xu} [s] ({metric_where('settling_time', sc0)})",
        f"max |e| over the last {g(c.thresholds['tail_s'])} s [{xu}]",
    ]
    return md_table(head, rows) + "\n" + footnotes(CONTROLLERS)


def _tracking_summary(c: Claim, scs: Mapping[str, Scenario]) -> str:
    per = c.evidence.scenarios
    mine = {k: d.controllers[PROPOSED] for k, d in per.items() if PROPOSED in d.controllers}
    return (
        "APID-TOSMC settles at "
        + ", ".join(f"{g(x.settling_time)} s ({k})" for k, x in mine.items())
        + f"; max |e| over the last {g(c.thresholds['tail_s'])} s "
        + ", ".join(f"{g(x.tail_max_abs_e, 3)} {scs[k].plant.units[0] or 'x-units'}" for k, x in mine.items())
    )


_ORDER_NAMES = {"s": "s", "s_dot": "s'", "s_ddot": "s''"}


def _third_order_evidence(c: Claim, scs: Mapping[str, Scenario]) -> str:
    n = c.evidence
    out = ""
    grows = [k for k, v in n.s_grows.items() if v]
    sl_rows = [
        [
            key,
            d.status,
            f"{g(d.T)} s at Ts = {g(d.Ts)} s",
            f"{g(d.s_early, 3)} → {g(d.s_end, 3)}" if d.finished else "–",
            g(d.s_slope, 3),
            f"{g(d.s_dot_mean, 3)} ({g(d.s_dot_min, 3)} to {g(d.s_dot_max, 3)})" if d.finished else "–",
            g(d.s_ddot_max, 3),
            g(d.e_mean, 3),
            g(d.e_implied, 3),
        ]
        for key, d in n.sliding.items()
    ]
    if sl_rows:
        d0 = next(iter(n.sliding.values()))
        out += (
            md_table(
                [
                    "scenario (without the pulse)", "status", "run",
                    f"s at t = {g(d0.t_early)} s → at the end", "fitted ds/dt, second half",
                    "s' over the second half: mean (range)", "max |s''|, second half",
                    "mean e over the last tenth [rad]", "β1·s'/k̂_i [rad]",
                ],
                sl_rows,
            )  # fmt: skip
            + "\nA long run of APID-TOSMC with the paper's explicit sign term. A third-order sliding mode on s keeps "
            "s, s' and s'' at 0 together. "
            + (
                f"In {' and '.join(grows)}, only s'' stays near 0: s' settles at a non-zero value and s grows, so this "
                "is first-order sliding on s'', and s and s' do not converge. With s'' = 0 and s' constant, Eq. (4) "
                "makes P̂ grow as β1·s'·t, which only the integral term k̂_i·∫e can follow, so the error settles at "
                "e ≈ β1·s'/k̂_i (last two columns, both computed from the run)."
                if grows
                else "s does not grow over the run in any scenario."
            )
            + "\n\n"
        )
    rows = []
    for key, per in n.scenarios.items():
        for o in per:
            sl = o.slopes
            rows.append([key, o.discretization, *(g(sl[m], 3) for m in _ORDER_NAMES)])
    head = ["scenario (without the pulse)", "sign term", *(f"slope of max |{v}|" for v in _ORDER_NAMES.values())]
    per_ts = []
    for key, per in n.scenarios.items():
        for o in per:
            for r in o.rows:
                per_ts.append([key, o.discretization, g(r.Ts), r.status, *(g(getattr(r, m), 4) for m in _ORDER_NAMES)])
    head_ts = ["scenario", "sign term", "Ts [s]", "status", *(f"max |{v}| (t ≥ T/2)" for v in _ORDER_NAMES.values())]
    return (
        out
        + md_table(head, rows)
        + "\nLevant's accuracy orders of a third-order sliding mode on s would be 3, 2, 1. The slopes are fitted to "
        "log max |.| over the second half of each run against log Ts; the runs are the base scenarios without "
        "the 1000 N pulse (rho kept), APID-TOSMC only, with the paper's explicit sign term and with the "
        "implicit one (docs/implicit.md). Where s and s' do not converge (above), their slopes are not accuracy "
        "orders: they describe a drift, not a sliding accuracy.\n\n"
        + md_table(head_ts, per_ts)
    )


def _third_order_summary(c: Claim, scs: Mapping[str, Scenario]) -> str:
    parts = []
    for key, d in c.evidence.sliding.items():
        if not d.finished:
            parts.append(f"{key}: long run {d.status}")
            continue
        parts.append(
            f"{key}: max |s''| {g(d.s_ddot_max, 2)}, s' ≈ {g(d.s_dot_mean, 2)}, s {g(d.s_early, 3)} → "
            f"{g(d.s_end, 3)} over {g(d.t_early)}-{g(d.T)} s at Ts = {g(d.Ts)} s, e ≈ {g(d.e_mean, 2)} "
            f"rad (β1·s'/k̂_i = {g(d.e_implied, 2)})"
        )
    grows = [k for k, v in c.evidence.s_grows.items() if v]
    head = "first-order sliding on s''; s and s' do not converge" if grows else "s does not grow"
    if not parts:
        for key, per in c.evidence.scenarios.items():
            sl = next(o for o in per if o.discretization == "explicit").slopes
            parts.append(f"{key}: " + ", ".join(f"|{v}| ~ Ts^{g(sl[m], 2)}" for m, v in _ORDER_NAMES.items()))
        head = "explicit sign"
    return head + ": " + "; ".join(parts)


_Renderer = Callable[[Claim, Mapping[str, Scenario]], str]

_EVIDENCE: dict[str, _Renderer] = {
    "chattering": _chattering_evidence,
    "robustness": _robustness_evidence,
    "gains": _gains_evidence,
    "stability": _stability_evidence,
    "tracking": _tracking_evidence,
    "third_order": _third_order_evidence,
}
_SUMMARY: dict[str, _Renderer] = {
    "chattering": _chattering_summary,
    "robustness": _robustness_summary,
    "gains": _gains_summary,
    "stability": _stability_summary,
    "tracking": _tracking_summary,
    "third_order": _third_order_summary,
}


def claim_evidence(c: Claim, scenarios: Mapping[str, Scenario]) -> str:
    """The evidence of a claim (tables and text) as Markdown; ``scenarios`` gives units and windows."""
    if c.key.startswith("table"):
        return _ranking_evidence(c, scenarios)
    return _EVIDENCE[c.key](c, scenarios)


def claim_summary(c: Claim, scenarios: Mapping[str, Scenario]) -> str:
    """The key numbers of a claim, one line, for the overview table."""
    if c.key.startswith("table"):
        return _ranking_summary(c)
    return _SUMMARY[c.key](c, scenarios)


# -- the report -----------------------------------------------------------------------------------


def chattering_markdown(rows: Mapping[str, Sequence[Mapping[str, Any]]], scenarios: Mapping[str, Scenario]) -> str:
    """The chattering study (:func:`hosmc.paper.runs.chattering_runs`) of each experiment as Markdown tables."""
    out = []
    for key, rr in rows.items():
        sc = scenarios[key]
        head = [
            "controller", "switching term", "Ts [s]", "actuator lag [s]", "status",
            *(metric_header(m, sc) for m in ("IAE", "TV", "TV_applied", "hf_share")),
        ]  # fmt: skip
        body = [
            [label(r["controller"]), r["option"], g(r["Ts"]), g(r["lag"]) if r["lag"] > 0 else "none",
             _status_text(r["status"], r["t_fail"]), g(r["IAE"]), g(r["TV"]), g(r["TV_applied"]), g(r["hf_share"], 3)]
            for r in rr
        ]  # fmt: skip
        out += [f"**{key}**", "", md_table(head, body)]
    sc0 = next(iter(scenarios.values()))
    u = sc0.plant.units[2] or "input units"
    return "\n".join(out) + (
        "\nEach experiment as in Tables 1 and 2 (the 1000 N pulse included), every controller with the "
        "sampling options of its switching term, at two sample periods and with and without a first-order "
        f"actuator lag (unmodelled fast dynamics, `[actuator] lag`). TV sums |u_(k+1) − u_k| over the chattering "
        f"window [{u}], so a law that switches at every sample has a TV that grows as 1/Ts; the HF share is the "
        "share of the control's power above the cut-off. The implicit laws are derived in docs/implicit.md; the "
        "3-sliding controllers switch the derivative of u and estimate their sliding variables with a Levant "
        "differentiator (output feedback). Failed runs are marked; their window metrics are –. "
        + footnotes(CONTROLLERS)
    )


def output_feedback_markdown(base: Mapping[str, Any], variants: Mapping[str, Mapping[str, Any]]) -> str:
    """Each controller with state feedback (the base run) beside output feedback (the variant of the same
    experiment whose ``[estimator]`` is not none), as Markdown; empty when no such variant ran."""
    out = []
    for key, (sc, runs) in base.items():
        for vname, (vsc, vruns) in variants.get(key, {}).items():
            if vsc.estimator.kind == "none":
                continue
            est = vsc.estimator
            head = [
                "controller", "state feedback: status", metric_header("IAE", sc), metric_header("TV", sc),
                "output feedback: status", metric_header("IAE", vsc), metric_header("TV", vsc),
            ]  # fmt: skip
            body = []
            for n, r in runs.items():
                v = vruns.get(n)
                if v is None:
                    continue
                body.append([label(n), _status_text(r.status, r.t_fail), g(r.metrics["IAE"]), g(r.metrics["TV"]),
                             _status_text(v.status, v.t_fail), g(v.metrics["IAE"]), g(v.metrics["TV"])])  # fmt: skip
            out += [
                f"**{key}** against `{vname}`: the controllers see the measured angle and the estimates of a "
                f"{est.kind} differentiator of order {est.order}, L = {g(est.L)} (GUESS), "
                f"{est.discretization} step, instead of the measured velocity.",
                "",
                md_table(head, body),
            ]
    return "\n".join(out) + ("\n" + footnotes(CONTROLLERS) if out else "")


#: The metrics of the envelope tables: those the base scenarios' claims compare, and those of the variants.
ENVELOPE_BASE_METRICS: tuple[str, ...] = (
    "IAE", "ITAE", "ISE", "IAE_sum", "ITAE_sum", "ISE_sum", "TV", "hf_share", "max_deviation",
    *(f"excursion_{gn}" for gn in GAINS),
)  # fmt: skip
ENVELOPE_VARIANT_METRICS: tuple[str, ...] = ("IAE", "IAE_sum", "TV", "hf_share")


def _envelope_header(m: str, sc: Scenario) -> str:
    if m == "max_deviation":
        return "max |e − e_nf| (t ≥ event)"
    if m.startswith("excursion_"):
        return f"max |k − k(0)| / k(0) of {GAIN_SYMBOL[m.removeprefix('excursion_')]}"
    return metric_header(m, sc).split(" (")[0] + f" ({metric_where(m, sc)})"


def _rel_cell(e: Any) -> str:
    if e is None:
        return ""
    s = e.spread
    if s == math.inf:
        return f"∞ ({e.lost} lost)"
    r = e.relative
    if not math.isfinite(r):
        return "–" if not math.isfinite(s) else f"{g(s, 2)} (abs.)"
    return f"{g(100 * r, 2)} %"


def envelope_markdown(
    envelopes: Mapping[str, Mapping[str, Mapping[str, Any]]], scenarios: Mapping[str, Scenario],
    knobs: Sequence[str], epsilon: float, steps: Sequence[int],
) -> str:  # fmt: skip
    """The numerical sensitivity of every compared metric: one table for the base scenarios (every metric
    their claims compare), one for the variants (the metrics of the sensitivity table and the ``sat`` rows).

    ``envelopes[case][controller][metric]`` are :class:`hosmc.stats.Envelope`; a case is a base key or a
    variant name (:func:`hosmc.paper.envelope.measure`).
    """
    sc0 = next(iter(scenarios.values()))
    ks = ", ".join(f"{k:+d}" for k in steps)
    out = [
        f"Every run that a verdict compares was rerun with one input at a time scaled by 1 + k·ε, ε = "
        f"{g(epsilon)}, k ∈ {{{ks}}}: {', '.join(knobs)} (an input that is zero is not perturbed). These "
        "perturbations are at rounding level: they change no sampling instant, window or modelled quantity. "
        "The numerical sensitivity of a metric is its spread (max − min) over the run and its perturbed "
        "reruns, shown here relative to the run's value; ∞ when a perturbed rerun failed where the run did "
        "not (or the reverse), – for a run that failed.",
        "",
        "*Rule* (hosmc.stats, docs/verdicts.md): two runs compared on a metric tie when |a − b| does not "
        "exceed the sum of their two spreads; otherwise the lower value is better. A value compared with a "
        "threshold ties when it is within its own spread of it. A tie is never \"lower\", \"least\" or "
        "\"first\". The spread is a measured lower bound of the numerical sensitivity: more perturbations can "
        "only widen it.",
        "",
    ]
    base_keys = [k for k in envelopes if k in scenarios]
    if base_keys:
        metrics = [m for m in ENVELOPE_BASE_METRICS if any(m in e for k in base_keys for e in envelopes[k].values())]
        head = ["scenario", "controller", "perturbed runs", *(_envelope_header(m, sc0) for m in metrics)]
        rows = [
            [k, label(n), next(iter(env.values())).n if env else 0, *(_rel_cell(env.get(m)) for m in metrics)]
            for k in base_keys
            for n, env in envelopes[k].items()
        ]
        out += ["**The paper's experiments**", "", md_table(head, rows)]
    var_keys = [k for k in envelopes if k not in scenarios]
    if var_keys:
        metrics = list(ENVELOPE_VARIANT_METRICS)
        head = ["variant", "controller", "perturbed runs", *(_envelope_header(m, sc0) for m in metrics)]
        rows = [
            [f"`{k}`", label(n), next(iter(env.values())).n if env else 0, *(_rel_cell(env.get(m)) for m in metrics)]
            for k in var_keys
            for n, env in envelopes[k].items()
        ]
        out += ["**The variants**", "", md_table(head, rows)]
    largest = [
        (e.relative, k, n, m)
        for k, per in envelopes.items()
        for n, env in per.items()
        for m, e in env.items()
        if math.isfinite(e.relative) and m in (ENVELOPE_BASE_METRICS if k in scenarios else ENVELOPE_VARIANT_METRICS)
    ]
    if largest:
        r, k, n, m = max(largest)
        out += [
            f"Largest finite relative spread: {g(100 * r, 2)} % ({m}, {label(n)}, {k}). " + footnotes(CONTROLLERS),
            "",
        ]
    return "\n".join(out)


def history_markdown() -> str:
    """The "History" section: what changed in the report and why (:data:`hosmc.paper.data.HISTORY`)."""
    return "\n".join(f"{i + 1}. {what} *Why:* {why}" for i, (what, why) in enumerate(HISTORY)) + "\n"


def render_report(
    *,
    scenarios: Mapping[str, Scenario],
    tables: Mapping[str, str],
    claims: Sequence[Claim],
    sensitivity: str,
    assumptions: str,
    horizon: float | None,
    command: str,
    n_runs: int,
    formats: Sequence[str],
    chattering: str = "",
    output_feedback: str = "",
    sensitivity_envelope: str = "",
    fair: str = "",
    fair_headline: str = "",
) -> str:
    """The report as Markdown. Figures are linked by file name (they sit next to the report).

    Parameters
    ----------
    scenarios : mapping of str to Scenario
        The base scenarios that ran, by key.
    tables : mapping of str to str
        Tables 1 and 2 as Markdown (:func:`table_markdown`), by scenario key.
    claims : sequence of Claim
        The decided claims, in report order.
    sensitivity, assumptions : str
        The sensitivity and assumption tables as Markdown.
    horizon : float or None
        The shortened horizon [s], if any: the report then says it is not the paper's experiment.
    command : str
        The command line that wrote the report.
    n_runs : int
        Number of simulation runs.
    formats : sequence of str
        Figure formats written.
    chattering : str
        The chattering study as Markdown (:func:`chattering_markdown`); empty leaves the section out.
    output_feedback : str
        State against output feedback as Markdown (:func:`output_feedback_markdown`); empty leaves it out.
    sensitivity_envelope : str
        The numerical sensitivity of the metrics (:func:`envelope_markdown`); empty leaves it out.
    fair : str
        The paired comparison on held-out draws (:func:`hosmc.paper.fair.fair_markdown`); empty leaves it out.
    fair_headline : str
        One sentence under the claims overview: which paired verdicts change with the tuning budget
        (:func:`hosmc.paper.fair.budget_headline`); empty leaves it out.
    """
    ver = versions()
    lines = [
        '# Reproduction report: Elmogy, Sarhan, Elawady, "An Adaptive Real-Time Third Order Sliding Mode '
        f'Control for Nonlinear Systems" (CMC 72(3), 2022, doi:{DOI})',
        "",
    ]
    if horizon is not None:
        lines += [
            f"> **Not the paper's experiment:** shortened to a horizon of {g(horizon)} s (`--horizon`), with "
            "event times and windows scaled. Use it for smoke tests only.",
            "",
        ]
    lines += [
        f"Paper: {CITATION}, <https://doi.org/{DOI}>. Its reconstruction (every equation with its reading, "
        "every error and ambiguity, each default and why) is `docs/reconstruction.md` in the hosmc "
        "repository; \"reconstruction §x.y\" below refers to its sections.",
        "",
        f"Generated by `{command}` with hosmc {ver['hosmc']} (Python {ver['python']}, numpy {ver['numpy']}, "
        f"numba {ver['numba']}, matplotlib {ver['matplotlib']}); {n_runs} simulation runs. Do not edit this file: "
        "the command regenerates it (and `make reproduce` copies it to the repository's REPRODUCTION.md). "
        "Every number below was computed by that run. The only numbers typed into "
        "the code are the paper's Tables 1 and 2 (columns marked **paper**), the thresholds of the decision "
        "rules, which are printed with each verdict, the sizes of the rounding-level perturbations that measure "
        "the numerical sensitivity, printed with it, and the earlier values quoted in *History*. Every verdict "
        "that compares two values is better, worse or a tie by one rule (*Numerical sensitivity: how verdicts "
        "are decided*).",
        "",
        "Baselines. " + footnotes(CONTROLLERS) + " Their results are shown wherever APID-TOSMC's are, always "
        "with these marks. They are not the paper's implementations, so a ranking against them tests our "
        "reconstructions as much as the paper.",
        "",
        "Guessed settings (details in *Assumptions*): ε, the initial gains, the force pulse (duration, channel), "
        "the horizon, Ts, the path-following reference, and every baseline gain.",
        "",
        "Metrics are named by their signal and span: the error e, the commanded control u (the controller's "
        "output) or the applied control u_applied (what the actuator delivered); over the whole run, the "
        "metric window, the chattering window or after the event.",
        "",
        "## Claims at a glance",
        "",
        md_table(
            ["#", "claim", "verdict", "key numbers (details below)"],
            [[i + 1, c.title, _verdict_badge(c.verdict), claim_summary(c, scenarios)] for i, c in enumerate(claims)],
        ),
        *([f"**Tuned controllers, paired on held-out draws:** {fair_headline} Details in *Paired comparison on "
           "held-out draws*.", ""] if fair_headline else []),
        "## Tables",
        "",
    ]
    for key in scenarios:
        if key in tables:
            lines += [tables[key], ""]
    lines += ["## Figures", ""]
    for f in FIGURES:
        if f.scenario in scenarios:
            what = f.what
            if f.kind == "control":
                what += " (commanded u; a panel of the applied u is added when it differs)"
            link = f"![Fig. {f.number}: {f.what}]({f.stem}.png)"
            lines += [f"**Fig. {f.number}** ({f.scenario}): {what}.", "", link, ""]
    if "pdf" in formats:
        lines += ["Each figure is also written as PDF under the same name.", ""]
    if sensitivity_envelope:
        lines += ["## Numerical sensitivity: how verdicts are decided", "", sensitivity_envelope, ""]
    lines += ["## Claims, one by one", ""]
    for i, c in enumerate(claims):
        lines += [
            f"### {i + 1}. {c.title}: {_verdict_badge(c.verdict)}",
            "",
            f"*The paper:* {c.paper}",
            "",
            f"*Rule:* {c.rule}.",
            "",
            claim_evidence(c, scenarios),
            "",
        ]
    if chattering:
        lines += ["## Chattering: explicit sign, boundary layer, implicit, actuator lag", "", chattering, ""]
    if output_feedback:
        lines += ["## Output feedback beside state feedback", "", output_feedback, ""]
    if fair:
        lines += ["## Paired comparison on held-out draws", "", fair, ""]
    lines += [
        "## Sensitivity to the open readings (reconstruction §5)",
        "",
        "Each variant changes one reading of the base scenario (file in `scenarios/variants/`).",
        "",
        sensitivity,
        "",
        "## Assumptions (reconstruction §5)",
        "",
        assumptions,
        "",
        "## Files",
        "",
        "Written by the command above into its output directory: `REPORT.md` (this report), "
        "`table1_setpoint.csv|md`, `table2_path_following.csv|md` (one row per controller, ours and the paper's), "
        "`sensitivity.csv|md`, `claims.json` (verdicts, rules, thresholds and their numbers), `chattering.json` "
        "(the chattering study), `metrics.json` "
        "(every metric of every run), `runs/<scenario>/<controller>.csv|json` (traces and metadata of the base "
        "runs), and the figures above; with `--tuned`, the tuning runs in `tuned/<code>/<experiment>/<controller>/` "
        "(`<controller>@<trials>/` for a second budget; `<code>` the start of the fingerprint of hosmc's code: a "
        "rerun by the same code resumes them, other code tunes afresh beside them), `paired.json` (the paired "
        "verdicts) and `paired_draws.parquet` (every held-out draw's metrics, from which every interval can be "
        "recomputed). In JSON files a number that does not exist (NaN) is `null`.",
        "",
        "## History",
        "",
        history_markdown(),
    ]
    return "\n".join(lines)
