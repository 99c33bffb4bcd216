"""The underactuated suite's tables (rows for CSV and Markdown, from the runs' outcomes) and its ``REPORT.md``.

Every number shown is read from the outcomes of :func:`hosmc.suites.ua_runs.run_cases`; the CSV files and the
Markdown tables are made from the same rows. Verdicts are :mod:`hosmc.stats`'s: single runs within the sum of
their measured spreads (:func:`hosmc.stats.compare_single`, :func:`hosmc.stats.ordering`), paired draws with a
bootstrap interval and the tie rule (:func:`hosmc.stats.compare_paired`).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..paper.fmt import g, label, md_table, status_text, verdict_text
from ..results import atomic_write_text, to_jsonable
from ..stats import Verdict, ordering
from .crane_metrics import CONFIGS, METRIC_LABELS, METRICS, PUBLISHED, PUBLISHED_SOURCE
from .ua_runs import Outcome

__all__ = ["PUBLISHED_DECIMALS", "PUBLISHED_RUNS", "CRANE_PUBLISHED", "HOSMC_METRICS", "GAINS", "Tables",
           "write_csv", "render"]

#: The scenario file of the incremental and combining laws with the gains of OpenSMC's published table.
CRANE_PUBLISHED = "crane_published"
#: The run of each law with the gains that made OpenSMC's published table (``CONFIGS["paper"]``): the
#: aggregated law's are the script's, so its row is ``crane_step``'s.
PUBLISHED_RUNS = {"aggregated_hsmc": "crane_step", "incremental_hsmc": CRANE_PUBLISHED,
                  "combining_hsmc": CRANE_PUBLISHED}  # fmt: skip

#: Decimals of each published number: a value agrees with it within half a unit of its last digit.
PUBLISHED_DECIMALS = {"rmse": 2, "settling_time": 2, "overshoot": 1, "control_effort": 0, "max_swing_deg": 1,
                      "residual_swing_deg": 2}  # fmt: skip
#: hosmc's metrics shown for every run, with their headers.
HOSMC_METRICS = {
    "IAE.x": "IAE x (m·s)", "IAE.theta": "IAE θ (rad·s)", "effort": "effort ∫F² commanded (N²s, chattering window)",
    "TV": "TV of F commanded (N, chattering window)",
    "residual_swing_deg": "residual swing max|θ| (deg, chattering window)",
    "u_max": "max |F| commanded (N)",
}  # fmt: skip


#: Where each law's gains come from, shown beside its name wherever its results are: EXACT (OpenSMC's benchmark),
#: DESIGN (computed, not tuned), GUESS (chosen here).
GAINS = {
    "crane": {"aggregated_hsmc": "EXACT", "incremental_hsmc": "EXACT", "combining_hsmc": "EXACT"},
    "cart_pole_offset": {"lqr_smc": "surface DESIGN, reaching GUESS", "aggregated_hsmc": "GUESS",
                         "aggregated_apid_tosmc": "GUESS"},
    "double_pendulum_offset": {"lqr_smc": "surface DESIGN, reaching GUESS"},
}  # fmt: skip


#: The name of the tuned aggregated law in the tuned-against-published comparison (``crane_spread/<TUNED>/<j>``).
TUNED = "aggregated_hsmc_tuned"
GAINS["crane"][TUNED] = "TUNED under the spread"


def _label(c: str) -> str:
    """A law's label; the tuned aggregated law's is the aggregated law's, marked tuned."""
    return f"{label('aggregated_hsmc')} (tuned)" if c == TUNED else label(c)


def _law(c: str, where: str) -> str:
    """A law's label with the origin of its gains (:data:`GAINS`)."""
    return f"{_label(c)} [{GAINS[where][c]}]"


def write_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> Path:
    """Rows as CSV, the union of their keys as columns in order of appearance, floats at full precision."""
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([repr(v) if isinstance(v, float) else v for v in (r.get(c, "") for c in cols)])
    atomic_write_text(path, buf.getvalue())
    return path


def _pm(o: Outcome, m: str, digits: int = 4) -> str:
    v = o.metrics.get(m, math.nan)
    s = o.spread(m)
    if v == math.inf:
        return "∞"
    if not math.isfinite(v):
        return "–"
    return g(v, digits) + (f" ± {g(s, 2)}" if s > 0 else "")


class Tables:
    """The suite's tables from the outcomes; ``single`` is :func:`hosmc.suites.underactuated.single_verdict`."""

    def __init__(
        self, scs: Mapping[str, Any], res: Mapping[str, Outcome], crane_spread: dict[str, Any],
        cart_spread: dict[str, Any], single: Callable[[Outcome, Outcome, str], Verdict | None],
        crane_tuned: dict[str, Any],
    ) -> None:  # fmt: skip
        self.scs, self.res, self.single = scs, res, single
        self.crane_spread, self.cart_spread = crane_spread, cart_spread
        #: the tuned aggregated law against OpenSMC's gains on the spread draws, with its "tuning" record
        self.crane_tuned = crane_tuned

    def of(self, scenario: str) -> dict[str, Outcome]:
        """The outcomes of a scenario's controllers, by controller."""
        return {c: self.res[f"{scenario}/{c}"] for c in self.scs[scenario].controllers}

    # -- the crane -----------------------------------------------------------------------------------
    def crane_opensmc_rows(self) -> list[dict[str, Any]]:
        """OpenSMC's metrics of hosmc's runs, beside the published ones (nominal runs) and whether they agree:
        first the runs with the gains that made the published table (``gains = "paper"``, :data:`PUBLISHED_RUNS`),
        then those with the gains of OpenSMC's example script (``"script"``, nominal and disturbance)."""
        runs = [("paper", PUBLISHED_RUNS[c], c) for c in PUBLISHED]
        runs += [("script", sc, c) for sc in ("crane_step", "crane_step_disturbance") for c in self.scs[sc].controllers]
        rows = []
        for gains, sc, c in runs:
            o = self.res[f"{sc}/{c}"]
            row: dict[str, Any] = {"gains": gains, "scenario": sc, "controller": c, "status": o.status}
            for m in METRICS:
                v = o.metrics[f"opensmc.{m}"]
                row[m] = v
                row[f"{m}_spread"] = o.spread(f"opensmc.{m}")
                if sc != "crane_step_disturbance":
                    p = PUBLISHED[c][m]
                    row[f"{m}_published"] = p
                    tol = 0.5 * 10.0 ** -PUBLISHED_DECIMALS[m] + row[f"{m}_spread"]
                    row[f"{m}_agrees"] = bool(math.isfinite(v) and abs(v - p) <= tol)
            rows.append(row)
        return rows

    def published_agreement(self, gains: str) -> dict[str, int]:
        """How many of each law's published numbers its nominal run with ``gains`` reproduces."""
        return {r["controller"]: sum(r[f"{m}_agrees"] for m in METRICS) for r in self.crane_opensmc_rows()
                if r["gains"] == gains and r["scenario"] != "crane_step_disturbance"}  # fmt: skip

    def crane_hosmc_rows(self, scenarios: Sequence[str]) -> list[dict[str, Any]]:
        """hosmc's metrics of each law in each scenario (with envelopes), and, beyond the nominal, the verdict of
        each scenario's run against the nominal run of the same law on IAE x and the residual swing."""
        rows = []
        nominal = self.of("crane_step")
        for sc in scenarios:
            for c, o in self.of(sc).items():
                row: dict[str, Any] = {"scenario": sc, "controller": c, "status": o.status, "t_fail": o.t_fail}
                for m in HOSMC_METRICS:
                    row[m] = o.metrics[m]
                    row[f"{m}_spread"] = o.spread(m)
                if sc != "crane_step":
                    for m in ("IAE.x", "residual_swing_deg", "TV"):
                        v = self.single(o, nominal[c], m)
                        row[f"{m}_vs_nominal"] = "–" if v is None else v.outcome
                rows.append(row)
        return rows

    def ranking(self, scenario: str, metric: str) -> str:
        """The laws of ``scenario`` best first on ``metric``, ``<`` decided, ``≈`` a tie (failed runs last)."""
        runs = self.of(scenario)
        vals = {c: o.metrics[metric] for c, o in runs.items() if o.ok}
        order = ordering(vals, {c: runs[c].spread(metric) for c in vals})
        text = ""
        for i, (c, rel) in enumerate(order):
            text += (f" {rel} " if i else "") + label(c)
        failed = [label(c) for c, o in runs.items() if not o.ok]
        return text + (f" (failed: {', '.join(failed)})" if failed else "")

    # -- the paired studies --------------------------------------------------------------------------
    @staticmethod
    def paired_rows(study: Mapping[str, Any]) -> list[dict[str, Any]]:
        """One row per pair of laws and metric."""
        rows = []
        for p in study["pairs"]:
            for m, v in p["verdicts"].items():
                d = v.as_dict() if isinstance(v, Verdict) else None
                rows.append({"a": p["a"], "b": p["b"], "pairs": p["pairs"], "metric": m,
                             "outcome": d["outcome"] if d else "–", "reason": d["reason"] if d else "too few pairs",
                             "mean_a": d["a"] if d else math.nan, "mean_b": d["b"] if d else math.nan,
                             "mean_difference": d["difference"] if d else math.nan,
                             "ci_low": d["ci"][0] if d else math.nan, "ci_high": d["ci"][1] if d else math.nan,
                             "sensitivity": d["sensitivity"] if d else math.nan})  # fmt: skip
        return rows

    # -- cart-pole, swing-up, double pendulum --------------------------------------------------------
    def plain_rows(self, keys: Sequence[str]) -> list[dict[str, Any]]:
        """Status, metrics and envelopes of the outcomes ``keys``."""
        rows = []
        for k in keys:
            o = self.res[k]
            row: dict[str, Any] = {"case": k, "status": o.status, "t_fail": o.t_fail}
            for m, v in o.metrics.items():
                if not m.startswith("opensmc."):
                    row[m] = v
                    if o.envelopes:
                        row[f"{m}_spread"] = o.spread(m)
            rows.append(row)
        return rows

    def tolerance_keys(self, prefix: str) -> list[str]:
        return [k for k in self.res if k.startswith(prefix)]

    def csv_tables(self) -> dict[str, list[dict[str, Any]]]:
        """Every table by file stem."""
        return {
            "crane_opensmc_metrics": self.crane_opensmc_rows(),
            "crane_hosmc_metrics": self.crane_hosmc_rows(("crane_step", "crane_step_disturbance", CRANE_PUBLISHED,
                                                          *self._beyond())),
            "crane_spread_paired": self.paired_rows(self.crane_spread),
            "crane_tuned_paired": self.paired_rows(self.crane_tuned),
            "cart_pole": self.plain_rows([f"cart_pole_offset/{c}" for c in self.scs["cart_pole_offset"].controllers]),
            "cart_pole_spread_paired": self.paired_rows(self.cart_spread),
            "swing_up": self.plain_rows(["cart_pole_swing_up/supervisor"]),
            "double_pendulum": self.plain_rows(["double_pendulum_offset/lqr_smc", *self.tolerance_keys("dp_")]),
        }  # fmt: skip

    def _beyond(self) -> list[str]:
        return [k for k in self.scs if k.startswith("crane_")
                and k not in ("crane_step", "crane_step_disturbance", CRANE_PUBLISHED)]  # fmt: skip

    def verdicts_data(self) -> dict[str, Any]:
        """The verdicts as data (``verdicts.json``)."""
        return to_jsonable({
            "crane_published": [{k: v for k, v in r.items() if k.endswith("_agrees") or k in ("gains", "controller")}
                                for r in self.crane_opensmc_rows() if r["scenario"] != "crane_step_disturbance"],
            "crane_rankings": {sc: {m: self.ranking(sc, m) for m in HOSMC_METRICS}
                               for sc in ("crane_step", "crane_step_disturbance", *self._beyond())},
            "crane_spread": self.paired_rows(self.crane_spread),
            "crane_tuned": {"tuning": self.crane_tuned["tuning"], "pairs": self.paired_rows(self.crane_tuned)},
            "cart_pole_spread": self.paired_rows(self.cart_spread),
            "cart_pole_rankings": {m: self.ranking("cart_pole_offset", m) for m in ("IAE.x", "IAE.theta", "TV")},
        })  # fmt: skip


# -- Markdown ------------------------------------------------------------------------------------------
def _fig(stem: str, caption: str) -> str:
    return f"![{caption}]({stem}.png)\n\n*{caption}*\n"


def _opensmc_table(t: Tables, rows: Sequence[Mapping[str, Any]]) -> str:
    """OpenSMC's metrics of ``rows`` (of :meth:`Tables.crane_opensmc_rows`), the published number beside each
    nominal one."""
    header = ["law", "case", *(METRIC_LABELS[m] for m in METRICS)]
    body = []
    for r in rows:
        where = {"crane_step": "nominal", "crane_step_disturbance": "disturbance"}.get(r["scenario"], "nominal")
        cells = [_law(r["controller"], "crane"), f"{where} (`{r['scenario']}`)"]
        for m in METRICS:
            v, s = r[m], r[f"{m}_spread"]
            txt = "∞ (not settled)" if v == math.inf else "–" if not math.isfinite(v) else g(v, 4) + (
                f" ± {g(s, 2)}" if s > 0 else "")
            if f"{m}_published" in r:
                p = r[f"{m}_published"]
                diff = "differs)" if not math.isfinite(v) else f"differs by {g(v - p, 3)})"
                txt += f" (pub. {g(p, 6)}: " + ("agrees)" if r[f"{m}_agrees"] else diff)
            cells.append(txt)
        body.append(cells)
    return md_table(header, body)


def _gains_text(config: str, laws: Sequence[str]) -> str:
    """The overrides of hosmc's defaults and the force limit of gain set ``config`` for ``laws``."""
    parts = []
    for c in laws:
        over = ", ".join(f"{k} = {g(v)}" for k, v in CONFIGS[config]["gains"][c].items()) or "hosmc's defaults"
        u = CONFIGS[config]["u_max"][c]
        parts.append(f"{label(c)}: {over}" + (f", force clipped at {g(u)} N" if math.isfinite(u) else ", no clip"))
    return "; ".join(parts)


def _crane_section(t: Tables) -> str:
    rows = t.crane_opensmc_rows()
    paper = [r for r in rows if r["gains"] == "paper"]
    script = [r for r in rows if r["gains"] == "script"]
    n_paper, n_script = sum(t.published_agreement("paper").values()), sum(t.published_agreement("script").values())
    n_pub = len(PUBLISHED) * len(METRICS)
    md = ["## 1. The overhead crane: OpenSMC's benchmark\n",
          "Qian and Yi's crane (M = 37.32 kg, m = 5 kg, l = 1.05 m), the trolley from rest to 2 m with zero swing, "
          "Ts = 1e-4 s, T = 15 s (`crane_step.toml`); the three hierarchical laws with the gains of OpenSMC's "
          f"example script ({CONFIGS['script']['source']}; hosmc's defaults: EXACT, not tuned here). The "
          "disturbance case (`crane_step_disturbance.toml`) adds OpenSMC's 5 sin(πt) N to the force. OpenSMC's "
          f"published table was made by another of its scripts, {CONFIGS['paper']['source']}, with other gains "
          f"for two of the laws ({_gains_text('paper', PUBLISHED)}): `crane_published.toml` runs those two with "
          "them. Both gain sets are written once, in `hosmc.suites.crane_metrics.CONFIGS`, and the suite refuses "
          "a scenario file whose copy differs.\n",
          f"### 1.1 OpenSMC's metrics, recomputed by hosmc, beside the published numbers ({PUBLISHED_SOURCE})\n",
          "The metrics are OpenSMC's own definitions (its MATLAB `+benchmark/Metrics.m`, restated once in "
          "`hosmc.suites.crane_metrics`): RMSE over the trolley's position AND velocity errors, the overshoot over "
          "the same two rows (a trolley speed counts), the residual swing the RMS of θ over the last 20 % of the "
          "samples; the effort ∫u² dt of the force the trolley received (after the clip: OpenSMC's u is its "
          "clipped force; hosmc clips in the actuator and records the commanded force too). Each hosmc value is "
          "shown ± its numerical sensitivity (spread over rounding-level reruns, `hosmc.stats.envelope`); "
          "**agrees** means within half a unit of the published number's last digit plus that spread, otherwise "
          "the difference is given.\n",
          f"**With the gains that made the published table** ({CONFIGS['paper']['source']}): the aggregated law's "
          "row is the run of `crane_step.toml` (that script gives it the example's gains, no clip), the other two "
          "are `crane_published.toml`'s.\n",
          _opensmc_table(t, paper),
          f"\n{n_paper} of {n_pub} published numbers are reproduced with these gains. No gain was changed to "
          "approach a published number: they are OpenSMC's, read from its script.\n",
          f"**With the gains of OpenSMC's example script** ({CONFIGS['script']['source']}, hosmc's defaults), the "
          "benchmark as its example runs it: these are not the runs of the published table, so for the incremental "
          "and combining laws the published numbers are shown only to say how far the example's gains are from "
          "them (another gain, a different run, not an error of either tool). The disturbance case has no published "
          "numbers.\n",
          _opensmc_table(t, script),
          f"\n{n_script} of {n_pub} published numbers are reproduced with the example script's gains (per law: "
          + ", ".join(f"{label(c)} {k}" for c, k in t.published_agreement("script").items()) + "). "
          "`benchmarks/crane.py` runs OpenSMC itself on the same plant with both gain sets, sample by sample.\n"]
    md.append(_fig("ua_crane_nominal", "Crane, nominal: trolley position, swing angle, error norm, force of each law"))
    md.append(_fig("ua_crane_disturbance", "Crane with the 5 N sinusoidal force disturbance"))
    md.append("### 1.2 hosmc's metrics, and what OpenSMC cannot run\n")
    md.append("hosmc's own metrics (`hosmc.metrics`; chattering window 12–15 s). Beyond OpenSMC's benchmark: "
              "`crane_noise` (Gaussian sensor noise, 1 mm / 1 mrad, GUESS), `crane_force_limit` (the force limited "
              "to 50 N in the actuator), `crane_implicit` (the implicit sign of every law), `crane_output_feedback` "
              "(rates from a Levant differentiator, order 2, L = 50, GUESS); `crane_published` is the published "
              "table's gains and 500 N clip (its max |F| is the commanded force, before the clip). The columns *vs "
              "nominal* compare each run with the nominal run (`crane_step`) of the same law "
              "(`hosmc.stats.compare_single`, within both envelopes): better / worse / tie.\n")
    hrows = t.crane_hosmc_rows(("crane_step", "crane_step_disturbance", CRANE_PUBLISHED, *t._beyond()))
    header = ["case", "law", "status", *HOSMC_METRICS.values(), "IAE x vs nominal", "residual swing vs nominal",
              "TV vs nominal"]
    body = []
    for r in hrows:
        o = t.res[f"{r['scenario']}/{r['controller']}"]
        body.append([r["scenario"], _law(r["controller"], "crane"), status_text(o.status, o.t_fail),
                     *(_pm(o, m) for m in HOSMC_METRICS),
                     *(r.get(f"{m}_vs_nominal", "") for m in ("IAE.x", "residual_swing_deg", "TV"))])  # fmt: skip
    md.append(md_table(header, body))
    md.append("\nRankings of the three laws (best first; `≈` a tie within the measured sensitivity, "
              "`hosmc.stats.ordering`):\n")
    body = [[sc, HOSMC_METRICS[m], t.ranking(sc, m)] for sc in ("crane_step", "crane_step_disturbance", *t._beyond())
            for m in ("IAE.x", "IAE.theta", "residual_swing_deg", "TV")]  # fmt: skip
    md.append(md_table(["case", "metric", "ranking"], body))
    md.append(_paired_section(t.crane_spread, "### 1.3 Parameter spread: payload mass and cable length",
                              "true payload mass m ~ U(2.5, 7.5) kg and cable length l ~ U(0.8, 1.3) m (GUESS ranges); "
                              "the laws keep the nominal model (m = 5 kg, l = 1.05 m)", "crane"))  # fmt: skip
    md.append(_tuning_section(t.crane_tuned))
    return "\n".join(md)


def _vary_text(v: Mapping[str, Any]) -> str:
    if v.get("dist") == "uniform":
        return f"`{v['key']}` ~ U({g(v['low'])}, {g(v['high'])})"
    return f"`{v['key']}` ({', '.join(f'{k} = {x}' for k, x in v.items() if k not in ('key', 'label'))})"


def _tuning_section(study: Mapping[str, Any]) -> str:
    """The aggregated law tuned under the spread (hosmc tune), then paired with OpenSMC's gains on held-out
    draws."""
    tu = study["tuning"]
    law = tu["controller"]
    cost = " + ".join(f"{g(w)} × {HOSMC_METRICS.get(m, HOSMC_METRICS.get(m.split('.')[0], m))}"
                      for m, w in tu["cost"].items() if w > 0.0)  # fmt: skip
    agg = (f"the mean plus {g(tu['worst_weight'])} × the worst over the draws" if tu["aggregate"] == "mean_worst"
           else f"the CVaR at level {g(tu['cvar_level'])} over the draws")  # fmt: skip
    md = ["### 1.4 Tuning under parameter spread: the aggregated law\n",
          f"{label(law)}'s gains tuned by `hosmc tune` (`{Path(tu['source']).name}`, the suite's scenario files; "
          f"its trials, `best.toml` and summary under `{tu['directory']}/`) on {tu['train_draws']} training draws "
          f"(seed {tu['train_seed']}) of " + ", ".join(_vary_text(v) for v in tu["vary"])
          + " (the spread of section 1.3; the law keeps the nominal model). Choices (GUESS, stated in the study "
          f"file): cost per run {cost} (a failed run costs {g(tu['penalty'])}), per candidate {agg}; "
          f"{tu['sampler']} (seed {tu['seed']}), {tu['trials']} of a budget of {tu['budget']} candidates in rounds "
          f"of {tu['batch']}, the first being OpenSMC's gains; {g(tu['wall_time_s'], 3)} s of tuning. Training "
          f"cost: {g(tu['train_cost']['start'], 4)} (OpenSMC's gains) → {g(tu['train_cost']['best'], 4)} (tuned); "
          f"on the tuner's own {tu['test_draws']} held-out draws (seed {tu['test_seed']}): "
          f"{g(tu['test_cost']['start'], 4)} → {g(tu['test_cost']['best'], 4)}.\n"]
    body = [[p, g(tu["start"][p], 4), g(tu["best"][p], 4), f"[{g(lo)}, {g(hi)}]{' (log)' if log else ''}"]
            for p, (lo, hi, log) in tu["bounds"].items()]  # fmt: skip
    md.append(md_table(["gain", "OpenSMC's", "tuned", "search range"], body))
    md.append("")
    md.append(_paired_section(study, "#### Tuned against OpenSMC's gains on held-out draws",
                              "spread study of section 1.3 (its seed, none of them seen by the tuning)", "crane"))
    return "\n".join(md)


def _paired_section(study: Mapping[str, Any], title: str, what: str, where: str) -> str:
    n = study["draws"]
    md = [f"{title}\n",
          f"{n} draws of the {what}, the same draws for every law (common random numbers); every pair of laws "
          "compared on each metric over the draws both finished: the mean of the per-draw differences `a − b` with "
          "a 95 % BCa bootstrap interval (seeded), a **tie** when the interval covers 0 or the mean is within the "
          "numerical sensitivity (each law's largest relative spread over rounding-level reruns of the first "
          f"draws, times its mean; `hosmc.stats.compare_paired`). Failed runs (of {n}): "
          + ", ".join(f"{_label(c)} {k}" for c, k in study["failed"].items()) + ".\n"]
    body = []
    for p in study["pairs"]:
        for m, v in p["verdicts"].items():
            body.append([f"{_law(p['a'], where)} vs {_law(p['b'], where)}", HOSMC_METRICS.get(m, m), p["pairs"],
                         "–" if v is None else g(v.a, 4), "–" if v is None else g(v.b, 4), verdict_text(v)])
    md.append(md_table(["pair a vs b", "metric", "pairs", "mean a", "mean b", "verdict for a"], body))
    return "\n".join(md)


def _cart_section(t: Tables) -> str:
    runs = t.of("cart_pole_offset")
    md = ["## 2. The cart-pole with its cart\n",
          "Liu's cart-pole (mc = 1 kg, m = 0.1 kg, l = 0.5 m) with the cart as a state and a 2.4 m half-rail "
          "(`cart_pole_offset.toml`), from x = 0.5 m, θ = 0.2 rad at rest, Ts = 1 ms, T = 10 s; cart AND pole to "
          "rest at 0. Laws: the LQR-surface law (`lqr_smc`, surface from the LQR gain with Q = diag(1, 10, 1, 1), "
          "R = 0.1: a design, not tuned; super-twisting reaching law with its default gains, GUESS), the "
          "aggregated HSMC (hand-picked gains c1 = 1, c2 = 10, α = −0.2, GUESS) and APID-TOSMC on the aggregated "
          "surface (hosmc's extension, not the paper's; the paper's APID-TOSMC gains, the same aggregated gains, "
          "GUESS).\n"]
    body = []
    for c, o in runs.items():
        body.append([_law(c, "cart_pole_offset"), status_text(o.status, o.t_fail), _pm(o, "IAE.x"), _pm(o, "IAE.theta"),
                     g(o.metrics["max_abs_x"], 3), g(o.metrics["final_abs_e.x"], 3),
                     g(o.metrics["final_abs_e.theta"], 3), _pm(o, "u_max"), _pm(o, "TV")])  # fmt: skip
    md.append(md_table(["law", "status", "IAE x (m·s)", "IAE θ (rad·s)", "max |x| (m)", "|x(T)| (m)", "|θ(T)| (rad)",
                        "max |F| (N)", "TV of F (N, 8–10 s)"], body))  # fmt: skip
    bad = [c for c, o in runs.items() if not o.ok]
    drift = [c for c, o in runs.items() if o.ok and o.metrics["final_abs_e.x"] > 0.05]
    notes = []
    for c in bad:
        o = runs[c]
        notes.append(f"**{label(c)} does not work here**: the run stops ({status_text(o.status, o.t_fail)}).")
    for c in drift:
        notes.append(f"**{label(c)} keeps the pole up but does not bring the cart back**: |x(T)| = "
                     f"{g(runs[c].metrics['final_abs_e.x'], 3)} m after {g(t.scs['cart_pole_offset'].T, 3)} s.")
    if notes:
        md.append("\n" + " ".join(notes) + "\n")
    md.append(_fig("ua_cart_pole_offset", "Cart-pole from x = 0.5 m, θ = 0.2 rad: cart, pole, error norm, force"))
    md.append(_paired_section(t.cart_spread, "### 2.1 Robustness: pole mass, cart friction, a force pulse",
                              "true pole mass m ~ U(0.05, 0.2) kg, cart friction b_c ~ U(0, 0.5) N s/m and a force "
                              "pulse on the cart of U(−10, 10) N for 0.1 s at T/2 (GUESS ranges); the laws keep the "
                              "nominal model", "cart_pole_offset"))  # fmt: skip
    o = t.res["cart_pole_swing_up/supervisor"]
    md.append("\n### 2.2 Swing-up and catch from hanging\n")
    md.append("The energy swing-up of Astrom and Furuta with a cart-centring PD (`cart_pole_swing_up.toml`, the "
              "law's defaults, GUESS) from θ = π − 0.01 rad, under the supervisor (`hosmc.controllers.supervisor`, "
              "θ_on = 0.3 rad, θ_off = 0.6 rad, GUESS) that hands over to the LQR-surface law of section 2 near "
              "upright. The suite builds the supervisor from the two files; `cart_pole_supervised.toml` states the "
              "same supervisor in one file (its two laws as sub-tables).\n")
    body = [["switch times (s)", "; ".join(f"{g(x['t'], 5)} ({x['kind']})" for x in o.extra.get("switches", []))
             or "none"],
            ["first catch (s), ± its numerical sensitivity", _pm(o, "first_catch_t")],
            ["status", status_text(o.status, o.t_fail)], ["|x(T)| (m)", g(o.metrics["final_abs_e.x"], 3)],
            ["|θ(T)| (rad)", g(o.metrics["final_abs_e.theta"], 3)], ["max |x| (m)", g(o.metrics["max_abs_x"], 3)],
            ["max |F| (N)", _pm(o, "u_max")]]  # fmt: skip
    md.append(md_table(["quantity", "value"], body))
    md.append(_fig("ua_swing_up", "Swing-up and catch: cart, pole, error norm, force; switch times dotted"))
    return "\n".join(md)


def _dp_section(t: Tables) -> str:
    o = t.res["double_pendulum_offset/lqr_smc"]
    md = ["## 3. The double inverted pendulum on a cart\n",
          "dip-smc-pso's parameters (`double_pendulum_offset.toml`), force limited to 150 N, both links from "
          "0.05 rad at rest, Ts = 1 ms, T = 10 s; the LQR-surface law (n = 3) with Q = diag(1, 10, 10, 1, 1, 1), "
          "R = 0.1 (a design) and super-twisting with its default gains (GUESS).\n"]
    md.append(f"Law: {_law('lqr_smc', 'double_pendulum_offset')}.\n")
    body = [["0.05 rad (base)", "1", status_text(o.status, o.t_fail), _pm(o, "IAE.theta1"), _pm(o, "IAE.theta2"),
             g(o.metrics["max_abs_x"], 3), g(o.metrics["final_abs_e.theta1"], 3), _pm(o, "u_max")]]
    for k in t.tolerance_keys("dp_"):
        r = t.res[k]
        off, scale = (k.split("/")[1] + " rad", "1") if k.startswith("dp_offset") else ("0.05 rad", k.split("/")[1])
        body.append([off, scale, status_text(r.status, r.t_fail), _pm(r, "IAE.theta1"), _pm(r, "IAE.theta2"),
                     g(r.metrics["max_abs_x"], 3), g(r.metrics["final_abs_e.theta1"], 3), _pm(r, "u_max")])
    md.append(md_table(["initial offset", "true m2 / nominal", "status", "IAE θ1 (rad·s)", "IAE θ2 (rad·s)",
                        "max |x| (m)", "|θ1(T)| (rad)", "max |F| (N)"], body))  # fmt: skip
    caught = [float(k.split("/")[1]) for k in t.tolerance_keys("dp_offset") if t.res[k].ok
              and t.res[k].metrics["final_abs_e.theta1"] < 0.01]  # fmt: skip
    lost = [float(k.split("/")[1]) for k in t.tolerance_keys("dp_offset") if float(k.split("/")[1]) not in caught]
    kept = [k.split("/")[1] for k in t.tolerance_keys("dp_mass") if t.res[k].ok
            and t.res[k].metrics["final_abs_e.theta1"] < 0.01]  # fmt: skip
    dropped = [k.split("/")[1] for k in t.tolerance_keys("dp_mass") if k.split("/")[1] not in kept]
    md.append(f"\nCaught (|θ1(T)| < 0.01 rad at the end) from the offsets {', '.join(g(x, 3) for x in caught) or '–'} "
              f"rad; lost from {', '.join(g(x, 3) for x in lost) or 'none of those tried'}"
              f"{' rad' if lost else ''} (a run that leaves its valid region has the cart at the end of its 5 m "
              "half-rail). With the true upper-link mass m2 scaled against the model's: caught at "
              f"{', '.join(kept) or 'none'}, lost at {', '.join(dropped) or 'none'} (the law has no robustness "
              "margin beyond its super-twisting gains, GUESS).\n")
    md.append(_fig("ua_double_pendulum", "Double pendulum on a cart from 0.05 rad: cart, links, error norm, force"))
    return "\n".join(md)


def render(
    t: Tables, *, horizon: float | None, command: str, n_runs: int, formats: Sequence[str], wall_s: float
) -> str:
    """The whole ``REPORT.md``."""
    head = ["# Underactuated systems: the crane, the cart-pole with its cart, the double pendulum\n",
            f"Generated by `{command}` ({n_runs} simulated runs, the rounding-level reruns included; "
            f"{wall_s / 60:.1f} min until the report). Every file is under the output directory; figures are "
            f"{', '.join(formats).upper()}.\n"]
    if horizon is not None:
        head.append(f"**Smoke run: every scenario shortened to T = {g(horizon)} s.** The numbers below are NOT "
                    "those of the experiments described.\n")
    head.append("Verdict rules, as in the paper's report (docs/verdicts.md): a single run against another is a "
                "tie when the difference is within the sum of their numerical sensitivities (spreads over reruns "
                "with inputs scaled by 1 ± k·1e-13); paired draws are compared with a bootstrap interval of the mean "
                "difference and the same tie rule. GUESS marks every gain or range chosen here; nothing was tuned "
                "to reach a published number. Data: `metrics.json` (every run, its metrics and envelopes), "
                "`verdicts.json`, the tables as CSV; traces of the cart-pole and double-pendulum runs under "
                "`runs/` (the crane's 150,001-sample runs are not written: `hosmc run` of their scenario files "
                "writes them).\n")
    return "\n".join([*head, _summary(t), _crane_section(t), _cart_section(t), _dp_section(t)]) + "\n"


def _summary(t: Tables) -> str:
    """The main results in a few lines, each read from the tables below."""
    paper, script = t.published_agreement("paper"), t.published_agreement("script")
    lines = ["## Main results\n",
             "* Crane, OpenSMC's metrics, published numbers reproduced (of " + str(len(METRICS)) + " per law) with "
             f"the gains that made OpenSMC's published table ({CONFIGS['paper']['source']}): "
             + ", ".join(f"{label(c)} {k}" for c, k in paper.items()) + "; with the gains of its example script "
             f"({CONFIGS['script']['source']}, hosmc's defaults): "
             + ", ".join(f"{label(c)} {k}" for c, k in script.items()) + " (section 1.1)."]
    nom, imp = t.of("crane_step"), t.of("crane_implicit")
    for c in nom:
        a, b = nom[c].metrics["TV"], imp[c].metrics["TV"]
        if nom[c].ok and imp[c].ok and math.isfinite(a) and math.isfinite(b) and b > 0 and a / b > 10:
            lines.append(f"* Crane, {label(c)}: the implicit sign cuts the chattering (TV of F over 12–15 s) from "
                         f"{g(a, 3)} N to {g(b, 3)} N, IAE x {_pm(nom[c], 'IAE.x')} against "
                         f"{_pm(imp[c], 'IAE.x')} m·s).")
    for sc in t._beyond():
        for c, o in t.of(sc).items():
            if not o.ok:
                lines.append(f"* {sc}: {label(c)} fails ({status_text(o.status, o.t_fail)}).")
    tu = t.crane_tuned
    pair = tu["pairs"][0] if tu["pairs"] else None
    if pair is not None:
        said = ", ".join(f"{HOSMC_METRICS.get(m, m)} {v.outcome if v is not None else '–'}"
                         for m, v in pair["verdicts"].items())  # fmt: skip
        lines.append(f"* Crane, {label(tu['tuning']['controller'])} tuned under the payload and cable spread "
                     f"({tu['tuning']['trials']} candidates on {tu['tuning']['train_draws']} draws), against "
                     f"OpenSMC's gains on {pair['pairs']} held-out draws, verdict for the tuned gains: {said} "
                     "(section 1.4).")  # fmt: skip
    cart = t.of("cart_pole_offset")
    for c, o in cart.items():
        state = status_text(o.status, o.t_fail) if not o.ok else (
            f"after {g(t.scs['cart_pole_offset'].T, 3)} s |θ| = {g(o.metrics['final_abs_e.theta'], 2)} rad and the "
            f"cart {g(o.metrics['final_abs_e.x'], 2)} m from centre, TV of F {_pm(o, 'TV', 3)} N over the last 2 s"
        )  # fmt: skip
        lines.append(f"* Cart-pole from x = 0.5 m, θ = 0.2 rad, {_law(c, 'cart_pole_offset')}: {state}.")
    sw = t.res["cart_pole_swing_up/supervisor"]
    lines.append(f"* Swing-up from hanging: caught at {_pm(sw, 'first_catch_t')} s, "
                 f"{len(sw.extra.get('switches', []))} switch(es), "
                 f"|θ(T)| = {g(sw.metrics['final_abs_e.theta'], 2)} rad, "
                 f"max |x| = {g(sw.metrics['max_abs_x'], 3)} m.")  # fmt: skip
    caught = [k.split("/")[1] for k in t.tolerance_keys("dp_offset") if t.res[k].ok
              and t.res[k].metrics["final_abs_e.theta1"] < 0.01]  # fmt: skip
    top = f"{max(float(x) for x in caught):g} rad" if caught else "none of the offsets"
    lines.append(f"* Double pendulum on a cart, LQR-surface law: caught from both links at up to {top} of those "
                 "tried (section 3).")
    return "\n".join(lines) + "\n"
