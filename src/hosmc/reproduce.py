"""Reproduce the paper with one command: scenarios, figures, tables, and a report that checks each claim.

``hosmc reproduce --out results/paper`` (or :func:`reproduce`) runs the paper's two experiments
(``scenarios/setpoint.toml``, ``scenarios/path_following.toml``) with APID-TOSMC and its two baselines.
It then runs every variant in ``scenarios/variants/`` (the readings SPEC section 5 leaves open), and writes:

* ``fig02_angle_setpoint.png`` ... ``fig13_control_path.png`` (and PDF), one per figure of the paper;
* ``table1_setpoint.csv|md``, ``table2_path_following.csv|md``: our IAE, ITAE and ISE in both conventions
  (trapezoid integrals, and the plain sums of SPEC 4.3), the chattering figures, and the paper's values;
* ``sensitivity.csv|md``: the ranking and status of each controller under every variant;
* ``claims.json``, ``metrics.json``: the verdicts and every metric, as data;
* ``runs/<scenario>/<controller>.csv|json``: the traces and metadata of the base runs;
* ``REPORT.md``: all of the above with a claim-by-claim account. At the default settings it is also
  copied to ``REPRODUCTION.md`` at the repository root.

Nothing in the report is typed by hand. Every number is computed by the run that writes it. The only
numbers written into this module are the paper's Tables 1 and 2 (:data:`PAPER_TABLES`) and the
thresholds of the decision rules (:data:`RULES`), which the report prints next to each verdict.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import io
import json
import math
import os
import re
import shutil
import sys
import time
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import metrics as hm
from . import resources
from .controllers import REGISTRY as CONTROLLERS
from .results import SimResult, atomic_write_text, versions
from .scenario import Scenario, ScenarioError, apply_override, load_document, parse_scenario

__all__ = [
    "PAPER_TABLES",
    "RULES",
    "BASE_SCENARIOS",
    "FIGURES",
    "Run",
    "Claim",
    "ReproduceResult",
    "find_scenario_dir",
    "load",
    "horizon_overrides",
    "run_scenario",
    "table_rows",
    "TABLE_COLUMNS",
    "write_table_csv",
    "ranking",
    "decide_claims",
    "sensitivity_rows",
    "reproduce",
    "regen_test_data",
    "main",
]

# -- the paper's numbers: the only hand-typed values of the report -----------------------------------

#: The paper's Tables 1 and 2 (Elmogy et al. 2022, section 3; SPEC 4.2, EXACT). Units and sampling are
#: not stated; SPEC 4.3 shows they fit plain sums of samples better than integrals.
PAPER_TABLES: dict[str, dict[str, dict[str, float]]] = {
    # Table 1: "Performance comparison for set point control problem"
    "setpoint": {
        "apid_sosmc": {"IAE": 20.8461, "ITAE": 47.0039, "ISE": 1.2669},
        "apid_tosmc": {"IAE": 15.1146, "ITAE": 20.6926, "ISE": 1.1023},
        "atosmc": {"IAE": 15.9854, "ITAE": 21.3514, "ISE": 1.2016},
    },
    # Table 2: "Performance comparison for path following control problem"
    "path_following": {
        "apid_sosmc": {"IAE": 24.0608, "ITAE": 128.4390, "ISE": 0.1741},
        "apid_tosmc": {"IAE": 17.7851, "ITAE": 93.4210, "ISE": 0.1012},
        "atosmc": {"IAE": 19.9854, "ITAE": 95.3514, "ISE": 0.1416},
    },
}

#: Thresholds of the decision rules. They are choices, not results, and the report prints each one
#: with its verdict.
RULES: dict[str, float] = {
    # a gain that moved by at least this share of its initial value "visibly adapts" (Figs. 4-6, 10-12)
    "gain_supported": 0.05,
    # ... and one that moved by less than this share did not adapt at all
    "gain_partly": 0.01,
    # a V increase counts only above this share of max V (float rounding in V is ~1e-16 relative)
    "v_increase_rel_tol": 1e-12,
    # share of the total change of a gain used for "time by which the gain had moved"
    "gain_t_share": 0.9,
    # tail [T - tail, T] of the run over which the final tracking error is measured [s]
    "tail_s": 1.0,
}

PROPOSED = "apid_tosmc"


@dataclass(frozen=True)
class BaseScenario:
    """One of the paper's experiments: its file, table and figure numbers."""

    key: str
    file: str
    table: int
    table_stem: str
    title: str


BASE_SCENARIOS: tuple[BaseScenario, ...] = (
    BaseScenario("setpoint", "setpoint.toml", 1, "table1_setpoint", "setpoint control (paper section 3.1)"),
    BaseScenario(
        "path_following", "path_following.toml", 2, "table2_path_following", "path following (paper section 3.2)"
    ),
)


@dataclass(frozen=True)
class FigureSpec:
    """One figure of the paper: number, file stem, scenario, kind and (for gains) the gain."""

    number: int
    stem: str
    scenario: str
    kind: str  # "angle", "error", "gain", "control"
    what: str
    gain: str | None = None
    controllers: tuple[str, ...] | None = None  # None = every controller of the scenario


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec(2, "fig02_angle_setpoint", "setpoint", "angle", "angular position θ"),
    FigureSpec(3, "fig03_error_setpoint", "setpoint", "error", "angular position error"),
    FigureSpec(4, "fig04_kp_setpoint", "setpoint", "gain", "adaptive k̂_p of APID-TOSMC", "k_p_hat"),
    FigureSpec(5, "fig05_ki_setpoint", "setpoint", "gain", "adaptive k̂_i of APID-TOSMC", "k_i_hat"),
    FigureSpec(6, "fig06_kd_setpoint", "setpoint", "gain", "adaptive k̂_d of APID-TOSMC", "k_d_hat"),
    FigureSpec(7, "fig07_control_setpoint", "setpoint", "control", "total control signal"),
    FigureSpec(8, "fig08_angle_path", "path_following", "angle", "angular position θ"),
    FigureSpec(9, "fig09_error_path", "path_following", "error", "angular position error"),
    FigureSpec(10, "fig10_kp_path", "path_following", "gain", "adaptive k̂_p of APID-TOSMC", "k_p_hat"),
    FigureSpec(11, "fig11_ki_path", "path_following", "gain", "adaptive k̂_i of APID-TOSMC", "k_i_hat"),
    FigureSpec(12, "fig12_kd_path", "path_following", "gain", "adaptive k̂_d of APID-TOSMC", "k_d_hat"),
    # the paper's Fig. 13 shows only APID-SOSMC and APID-TOSMC
    FigureSpec(
        13,
        "fig13_control_path",
        "path_following",
        "control",
        "control signal",
        controllers=("apid_sosmc", "apid_tosmc"),
    ),
)

# -- labels ---------------------------------------------------------------------------------------

_MARKS = ("†", "‡", "§", "¶")


def _marks() -> dict[str, str]:
    """A footnote mark for each registered controller that is a reconstruction, in registry order."""
    names = [n for n, c in CONTROLLERS.items() if c.RECONSTRUCTION]
    return {n: _MARKS[i % len(_MARKS)] * (1 + i // len(_MARKS)) for i, n in enumerate(names)}


def label(name: str) -> str:
    """A controller's label with its reconstruction mark (``APID-SOSMC†``)."""
    return CONTROLLERS[name].LABEL + _marks().get(name, "")


def _g(v: float | None, digits: int = 4) -> str:
    """A number for the report: ``digits`` significant digits; NaN/None as a dash."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{v:.{digits}g}"


def _never(v: float | None) -> str:
    """A recovery time; NaN means the signal never stayed inside the band until the end of the run."""
    return "never" if v is None or not math.isfinite(v) else _g(v)


def _pct(v: float) -> str:
    return "–" if not math.isfinite(v) else f"{v:+.1f} %"


# -- scenarios ------------------------------------------------------------------------------------


def find_scenario_dir(explicit: str | os.PathLike[str] | None = None) -> Path:
    """The directory holding ``setpoint.toml`` and ``path_following.toml``.

    Order: ``explicit``; ``$HOSMC_SCENARIOS``; ``./scenarios``; the scenarios shipped in the package
    (:func:`hosmc.resources.scenario_dir`). Raises ValueError naming the places it looked.
    """
    cands: list[Path] = []
    if explicit is not None:
        cands.append(Path(explicit))
    elif os.environ.get("HOSMC_SCENARIOS"):
        cands.append(Path(os.environ["HOSMC_SCENARIOS"]))
    else:
        cands += [Path.cwd() / "scenarios", resources.scenario_dir()]
    for c in cands:
        if all((c / b.file).is_file() for b in BASE_SCENARIOS):
            return c
    where = ", ".join(str(c) for c in cands)
    files = " and ".join(b.file for b in BASE_SCENARIOS)
    raise ValueError(f"cannot find the scenario directory (looked for {files} in {where}); pass --scenarios DIR")


def display_path(path: Path) -> str:
    """A path relative to the working directory when it is below it (shorter, stable messages)."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def horizon_overrides(doc: dict[str, Any], horizon: float, source: str = "<scenario>") -> dict[str, Any]:
    """Dotted overrides that shorten a scenario to ``horizon`` seconds (smoke tests, quick looks).

    The horizon is replaced, and every event time and window is scaled by ``horizon / T``, so the force
    still happens inside the run and the windows stay valid. Frequencies are unchanged. The result is not
    the paper's experiment: the report of such a run says so in its first line.
    """
    sc = parse_scenario(doc, source)
    scale = horizon / sc.T
    ov: dict[str, Any] = {"scenario.T": horizon}
    for ch, sig in (("rho", sc.rho), ("d_u", sc.d_u)):
        for i, p in enumerate(sig.pulses):
            ov[f"disturbance.{ch}.pulses.{i}.start"] = p.start * scale
    mt = doc.get("metrics", {})
    spec = sc.metrics
    for key in ("window", "chattering_window"):
        if key in mt:
            a, b = getattr(spec, key)
            ov[f"metrics.{key}"] = [a * scale, b * scale]
    if "event_time" in mt and spec.event_time is not None:
        ov["metrics.event_time"] = spec.event_time * scale
    return ov


def load(
    path: str | os.PathLike[str], *, horizon: float | None = None, overrides: Mapping[str, Any] | None = None
) -> Scenario:
    """Read, merge, override and validate a scenario file; ``horizon`` shortens it (see above)."""
    p = Path(path)
    src = display_path(p)
    doc = load_document(p)
    for k, v in (overrides or {}).items():
        apply_override(doc, k, v, src)
    if horizon is not None:
        if not (isinstance(horizon, int | float) and math.isfinite(horizon) and horizon > 0):
            raise ValueError(f"--horizon must be a positive number of seconds, got {horizon!r}")
        for k, v in horizon_overrides(doc, float(horizon), src).items():
            apply_override(doc, k, v, src)
    return parse_scenario(doc, src)


def without_force(sc: Scenario) -> Scenario:
    """The same scenario with every disturbance pulse removed: the counterfactual of the 1000 N force."""
    doc = copy.deepcopy(sc.document)
    for ch in ("rho", "d_u"):
        tab = doc.get("disturbance", {}).get(ch)
        if isinstance(tab, dict) and "pulses" in tab:
            tab["pulses"] = []
    return parse_scenario(doc, f"{sc.source} (without pulses)")


def _base_of(path: Path, bases: Mapping[Path, str]) -> str | None:
    """The base experiment (key of :data:`BASE_SCENARIOS`) a variant file derives from, via ``base``."""
    seen: set[Path] = set()
    p = path.resolve()
    while p not in seen:
        seen.add(p)
        if p in bases:
            return bases[p]
        try:
            b = tomllib.loads(p.read_text()).get("base")
        except (OSError, tomllib.TOMLDecodeError):
            return None
        if not isinstance(b, str):
            return None
        p = (p.parent / b).resolve()
    return None


# -- runs -----------------------------------------------------------------------------------------


@dataclass
class Run:
    """One controller on one scenario: status, metrics and (when kept) the traces."""

    scenario: str
    controller: str
    status: str
    t_fail: float | None
    metrics: dict[str, float]
    result: SimResult | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def status_text(self) -> str:
        return "ok" if self.ok else f"{self.status} at t = {_g(self.t_fail)} s"

    def as_dict(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "controller": self.controller,
            "status": self.status,
            "t_fail": self.t_fail,
            "metrics": self.metrics,
        }


def run_scenario(sc: Scenario, *, keep: bool = True, tick: Callable[[str], None] | None = None) -> dict[str, Run]:
    """Run every controller of ``sc`` and evaluate the standard metric set (SPEC 4.1).

    Parameters
    ----------
    sc : Scenario
        The validated scenario.
    keep : bool
        Keep the traces (``Run.result``); variants need only the metrics.
    tick : callable, optional
        Called with a short text after each run (progress).
    """
    out = {}
    for name in sc.controllers:
        res = sc.run(name)
        mt = run_metrics(res, sc.metrics)
        out[name] = Run(sc.name, name, res.status, res.t_fail, mt, res if keep else None)
        if tick is not None:
            tick(f"{sc.name}/{name}")
    return out


def clip_spec(spec: hm.MetricSpec, res: SimResult) -> hm.MetricSpec:
    """The metric spec restricted to the samples a run has.

    A run that stopped early has no samples after its failure, so its windows are clipped to its last
    sample. An event after the last sample (a failed run, or a horizon shortened by an override) has no
    "peak after the event": it is dropped.
    """
    t_end = float(res.t[-1])

    def clip(w: tuple[float, float] | None) -> tuple[float, float] | None:
        if w is None or res.ok:
            return w
        return (min(w[0], t_end), min(w[1], t_end))

    ev = spec.event_time if spec.event_time is not None and spec.event_time <= t_end else None
    return dataclasses.replace(
        spec, window=clip(spec.window), chattering_window=clip(spec.chattering_window), event_time=ev
    )


#: metrics of the control over ``chattering_window``
_CONTROL_METRICS = ("effort", "u_max", "TV", "hf_share")


def run_metrics(res: SimResult, spec: hm.MetricSpec) -> dict[str, float]:
    """The standard metric set of a run (:func:`hosmc.metrics.evaluate`), also for runs that stopped early.

    Metrics that need samples the run does not have are NaN: the control metrics when fewer than four
    samples fall in the chattering window (the HF share needs four), everything when the run has fewer
    than four samples.
    """
    if len(res.t) < 4:
        return dict.fromkeys(hm.MetricSpec.NAMES, math.nan)
    spec = clip_spec(spec, res)
    cw = spec.chattering_window
    short = cw is not None and len(res.t[hm.window_slice(res.t, cw)]) < 4
    out = hm.evaluate(res.t, res["e"], res["u"], dataclasses.replace(spec, chattering_window=None) if short else spec)
    if short:
        out.update(dict.fromkeys(_CONTROL_METRICS, math.nan))
    return out


# -- tables ---------------------------------------------------------------------------------------

#: Columns of ``table1_setpoint.csv`` / ``table2_path_following.csv``; units in :data:`COLUMN_UNITS`.
TABLE_COLUMNS: tuple[str, ...] = (
    "controller",
    "label",
    "reconstruction",
    "status",
    "t_fail",
    "IAE",
    "ITAE",
    "ISE",
    "IAE_sum",
    "ITAE_sum",
    "ISE_sum",
    "TV",
    "hf_share",
    "u_max",
    "paper_IAE",
    "paper_ITAE",
    "paper_ISE",
)

COLUMN_UNITS: dict[str, str] = {
    "IAE": "rad·s",
    "ITAE": "rad·s²",
    "ISE": "rad²·s",
    "IAE_sum": "rad",
    "ITAE_sum": "rad·s",
    "ISE_sum": "rad²",
    "TV": "N",
    "hf_share": "–",
    "u_max": "N",
    "t_fail": "s",
}


def table_rows(scenario_key: str, runs: Mapping[str, Run]) -> list[dict[str, Any]]:
    """The rows of the paper's table for ``scenario_key``, one per controller, ours and the paper's."""
    paper = PAPER_TABLES.get(scenario_key, {})
    rows = []
    for name, r in runs.items():
        cls = CONTROLLERS[name]
        p = paper.get(name, {})
        row: dict[str, Any] = {
            "controller": name,
            "label": cls.LABEL,
            "reconstruction": cls.RECONSTRUCTION or "",
            "status": r.status,
            "t_fail": r.t_fail if r.t_fail is not None else math.nan,
        }
        for k in ("IAE", "ITAE", "ISE", "IAE_sum", "ITAE_sum", "ISE_sum", "TV", "hf_share", "u_max"):
            row[k] = r.metrics[k]
        for k in ("IAE", "ITAE", "ISE"):
            row[f"paper_{k}"] = p.get(k, math.nan)
        rows.append(row)
    return rows


def write_table_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Write table rows as CSV with full float precision (``repr``), so a regression test can be tight."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(TABLE_COLUMNS)
    for row in rows:
        w.writerow([repr(float(row[c])) if isinstance(row[c], float) else row[c] for c in TABLE_COLUMNS])
    atomic_write_text(path, buf.getvalue())


_PIPE = re.compile(r"(?<!\\)\|")


def _md_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        # a cell's "|" would split the cell; escape it unless the text already did
        lines.append("| " + " | ".join(_PIPE.sub(r"\\|", str(c)) for c in r) + " |")
    return "\n".join(lines) + "\n"


def table_markdown(bs: BaseScenario, sc: Scenario, rows: Sequence[Mapping[str, Any]]) -> str:
    """The table as Markdown: ours (integral and sum conventions), chattering, and the paper's values."""
    head = [
        "controller",
        "status",
        "IAE [rad·s]",
        "ITAE [rad·s²]",
        "ISE [rad²·s]",
        f"IAE_sum [rad] (every {_g(sc.metrics.sum_period)} s)",
        "ITAE_sum [rad·s]",
        "ISE_sum [rad²]",
        "**paper** IAE",
        "**paper** ITAE",
        "**paper** ISE",
        "IAE_sum / paper",
        "TV [N]",
        "HF share",
        "max \\|u\\| [N]",
    ]
    body = []
    for r in rows:
        body.append(
            [
                label(r["controller"]),
                r["status"] if r["status"] == "ok" else f"{r['status']} at {_g(r['t_fail'])} s",
                _g(r["IAE"]),
                _g(r["ITAE"]),
                _g(r["ISE"]),
                _g(r["IAE_sum"]),
                _g(r["ITAE_sum"]),
                _g(r["ISE_sum"]),
                _g(r["paper_IAE"], 6),
                _g(r["paper_ITAE"], 6),
                _g(r["paper_ISE"], 6),
                _g(r["IAE_sum"] / r["paper_IAE"], 3) if math.isfinite(r["paper_IAE"]) else "–",
                _g(r["TV"]),
                _g(r["hf_share"]),
                _g(r["u_max"]),
            ]
        )
    cw = sc.metrics.chattering_window
    cws = "the whole run" if cw is None else f"t ∈ [{_g(cw[0])}, {_g(cw[1])}] s"
    notes = (
        f"IAE, ITAE, ISE: trapezoid integrals on the {_g(sc.Ts)} s grid. *_sum: plain sums of samples every "
        f"{_g(sc.metrics.sum_period)} s (SPEC 4.3). TV = Σ\\|u_(k+1) − u_k\\| and HF share = share of the power "
        f"of u above {_g(sc.metrics.hf_cut)} Hz, both over {cws}. Paper: Table {bs.table}, units and sampling "
        "not stated. " + _footnotes([r["controller"] for r in rows])
    )
    return f"**Table {bs.table}, {bs.title}** (source `{sc.source}`)\n\n" + _md_table(head, body) + "\n" + notes + "\n"


def _footnotes(names: Iterable[str]) -> str:
    marks = _marks()
    return " ".join(
        f"{marks[n]} {CONTROLLERS[n].LABEL}: {CONTROLLERS[n].RECONSTRUCTION}."
        for n in dict.fromkeys(names)
        if n in marks
    )


# -- claims ---------------------------------------------------------------------------------------


@dataclass
class Claim:
    """One claim of the paper, our verdict and the evidence (Markdown), decided by code from the numbers."""

    key: str
    title: str
    paper: str
    verdict: str  # "supported", "partly", "not supported"
    rule: str
    evidence: str
    numbers: dict[str, Any] = field(default_factory=dict)
    summary: str = ""  # the key numbers, one line, for the overview table


def ranking(runs: Mapping[str, Run], metric: str) -> list[str]:
    """Controllers sorted by ``metric`` (ascending, best first); failed runs last, in run order."""
    ok = [n for n, r in runs.items() if r.ok and math.isfinite(r.metrics[metric])]
    bad = [n for n in runs if n not in ok]
    return sorted(ok, key=lambda n: runs[n].metrics[metric]) + bad


def _rank_text(order: Sequence[str], runs: Mapping[str, Run] | None = None) -> str:
    parts = []
    for n in order:
        s = label(n)
        if runs is not None and not runs[n].ok:
            s += " (failed)"
        parts.append(s)
    return " < ".join(parts)


def _verdict(all_ok: bool, some_ok: bool) -> str:
    return "supported" if all_ok else "partly" if some_ok else "not supported"


def _combine(verdicts: Sequence[str]) -> str:
    if all(v == "supported" for v in verdicts):
        return "supported"
    if all(v == "not supported" for v in verdicts):
        return "not supported"
    return "partly"


def _rel_pct(a: float, b: float) -> float:
    """``100 (a - b) / b`` [%]; NaN when ``b`` is zero."""
    return 100.0 * (a - b) / b if b != 0.0 else math.nan


def claim_ranking(bs: BaseScenario, runs: Mapping[str, Run]) -> Claim:
    """Table 1/2: APID-TOSMC < ATOSMC < APID-SOSMC on IAE, ITAE, ISE (the paper's order)."""
    paper = PAPER_TABLES[bs.key]
    rows, matches, firsts, nums = [], [], [], {}
    for m in ("IAE", "ITAE", "ISE"):
        p_order = sorted(paper, key=lambda n: paper[n][m])
        ours_i = ranking(runs, m)
        ours_s = ranking(runs, f"{m}_sum")
        matches += [ours_i == p_order, ours_s == p_order]
        firsts += [ours_i[0] == PROPOSED and runs[PROPOSED].ok, ours_s[0] == PROPOSED and runs[PROPOSED].ok]
        others = [n for n in paper if n != PROPOSED]
        best_p = min(others, key=lambda n: paper[n][m])
        margin_p = _rel_pct(paper[PROPOSED][m], paper[best_p][m])
        ok_others = [n for n in others if n in runs and runs[n].ok]
        if ok_others and runs[PROPOSED].ok:
            best_o = min(ok_others, key=lambda n: runs[n].metrics[m])
            margin_o = _rel_pct(runs[PROPOSED].metrics[m], runs[best_o].metrics[m])
        else:
            best_o, margin_o = None, math.nan
        rows.append(
            [
                m,
                _rank_text(p_order),
                _rank_text(ours_i, runs),
                _rank_text(ours_s, runs),
                f"{_pct(margin_p)} vs {label(best_p)}",
                f"{_pct(margin_o)} vs {label(best_o)}" if best_o else "–",
            ]
        )
        nums[m] = {
            "paper_order": p_order,
            "ours_integral": ours_i,
            "ours_sum": ours_s,
            "margin_paper_pct": margin_p,
            "margin_ours_pct": margin_o,
        }
    verdict = _verdict(all(matches), any(firsts))
    ev = _md_table(
        [
            "metric",
            "paper order",
            "our order (integral)",
            "our order (sum)",
            "paper: APID-TOSMC vs best other",
            "ours: APID-TOSMC vs best other",
        ],
        rows,
    )
    n_first = sum(firsts)
    ev += (
        f"\nAPID-TOSMC ranks first in {n_first} of {len(firsts)} (metric, convention) pairs; our order "
        f"equals the paper's in {sum(matches)} of {len(matches)}. " + _footnotes(runs)
    )
    return Claim(
        f"table{bs.table}",
        f"Ranking of Table {bs.table} ({bs.title})",
        f"APID-TOSMC has the lowest IAE, ITAE and ISE, then ATOSMC, then APID-SOSMC (Table {bs.table}).",
        verdict,
        "supported if our order equals the paper's for all three metrics in both conventions; partly if "
        "APID-TOSMC is first in at least one (metric, convention); otherwise not supported",
        ev,
        nums,
        f"IAE ours: {_rank_text(nums['IAE']['ours_integral'], runs)}; paper: {_rank_text(nums['IAE']['paper_order'])}"
        f"; APID-TOSMC first in {n_first} of {len(firsts)} (metric, convention)",
    )


def _mean_jump(res: SimResult, window: tuple[float, float] | None) -> float:
    u = res["u"][hm.window_slice(res.t, window)]
    return float(np.mean(np.abs(np.diff(u)))) if len(u) > 1 else math.nan


def claim_chattering(
    base: Mapping[str, tuple[Scenario, dict[str, Run]]],
    variants: Mapping[str, Mapping[str, tuple[Scenario, dict[str, Run]]]],
) -> Claim:
    """Figs. 7 and 13: the control of APID-TOSMC chatters less than the others'."""
    compared = {"setpoint": ("apid_sosmc", "atosmc"), "path_following": ("apid_sosmc",)}
    verdicts, rows, nums = [], [], {}
    for key, (sc, runs) in base.items():
        if PROPOSED not in runs:
            continue
        others = [n for n in compared.get(key, ()) if n in runs]
        me = runs[PROPOSED]
        lower_tv = all(me.metrics["TV"] < runs[n].metrics["TV"] for n in others)
        lower_hf = all(me.metrics["hf_share"] < runs[n].metrics["hf_share"] for n in others)
        v = "supported" if (lower_tv and lower_hf) else "partly" if (lower_tv or lower_hf) else "not supported"
        verdicts.append(v)
        fig = {"setpoint": 7, "path_following": 13}.get(key, "–")
        for n, r in runs.items():
            jump = _mean_jump(r.result, sc.metrics.chattering_window) if r.result is not None else math.nan
            role = (
                "proposed"
                if n == PROPOSED
                else "compared in the paper's figure"
                if n in others
                else "not in the figure"
            )
            rows.append(
                [
                    f"{key} (Fig. {fig})",
                    label(n),
                    role,
                    _g(r.metrics["TV"]),
                    _g(r.metrics["hf_share"]),
                    _g(jump),
                    _g(r.metrics["u_max"]),
                ]
            )
        nums[key] = {
            "verdict": v,
            "lower_TV": lower_tv,
            "lower_hf_share": lower_hf,
            **{n: {"TV": r.metrics["TV"], "hf_share": r.metrics["hf_share"]} for n, r in runs.items()},
        }
    verdict = _combine(verdicts) if verdicts else "not supported"
    sc0 = next(iter(base.values()))[0]
    cw = sc0.metrics.chattering_window
    ev = _md_table(
        ["scenario", "controller", "role", "TV [N]", "HF share", "mean \\|Δu\\| per sample [N]", "max \\|u\\| [N]"],
        rows,
    )
    ev += (
        f"\nWindow: t ∈ [{_g(cw[0]) if cw else 0}, {_g(cw[1]) if cw else 'T'}] s; HF share = power above "
        f"{_g(sc0.metrics.hf_cut)} Hz. The literal law has k3·sign(s'') directly in r (SPEC 2.1.7), so its "
        "control switches by about 2·k3/(k̂_d·G) at every sample. Per scenario: "
        + "; ".join(f"{k}: {d['verdict']}" for k, d in nums.items())
        + "."
    )
    summ = "; ".join(
        f"{k}: TV " + " / ".join(f"{label(n)} {_g(d[n]['TV'], 3)} N" for n in base[k][1] if n in d)
        for k, d in nums.items()
    )
    # the variant that smooths APID-TOSMC's switching: does the claim hold then?
    sat_rows = []
    for key, vmap in variants.items():
        for vname, (vsc, vruns) in vmap.items():
            c = vsc.controllers.get(PROPOSED)
            if c is None or getattr(c, "switching", "sign") != "sat" or not vruns[PROPOSED].ok:
                continue
            others = [n for n in compared.get(key, ()) if n in vruns]
            me = vruns[PROPOSED].metrics
            sat_rows.append(
                [
                    vname,
                    _g(me["TV"]),
                    _g(me["hf_share"]),
                    ", ".join(
                        f"{label(n)}: {_g(vruns[n].metrics['TV'])} / {_g(vruns[n].metrics['hf_share'])}" for n in others
                    ),
                    "yes"
                    if all(
                        me["TV"] < vruns[n].metrics["TV"] and me["hf_share"] < vruns[n].metrics["hf_share"]
                        for n in others
                    )
                    else "no",
                ]
            )
            nums.setdefault("sat_variants", {})[vname] = {"TV": me["TV"], "hf_share": me["hf_share"]}
    if sat_rows:
        ev += "\n\nWith sign(s'') replaced by sat(s''/φ) in APID-TOSMC only (variants `*_sat`):\n\n" + _md_table(
            [
                "variant",
                "APID-TOSMC TV [N]",
                "APID-TOSMC HF share",
                "compared: TV / HF share",
                "APID-TOSMC lower in both?",
            ],
            sat_rows,
        )
    ev += "\n" + _footnotes(CONTROLLERS)
    return Claim(
        "chattering",
        "Less chattering (Figs. 7 and 13)",
        "The control signal of APID-TOSMC has less chattering than APID-SOSMC and ATOSMC (Fig. 7, setpoint) "
        "and than APID-SOSMC (Fig. 13, path following).",
        verdict,
        "per scenario: supported if APID-TOSMC has both the lowest total variation and the lowest HF share "
        "among the controllers of the paper's figure, partly if one of the two, otherwise not supported; "
        "overall: supported only if both scenarios are",
        ev,
        nums,
        summ,
    )


def _deviation(res: SimResult, ref: SimResult, t_event: float, tol: float) -> tuple[float, float]:
    """Max ``|e - e_nf|`` after the event and the time until it stays within ``tol`` [rad, s]."""
    n = min(len(res.t), len(ref.t))
    t = res.t[:n]
    d = res["e"][:n] - ref["e"][:n]
    if t[-1] < t_event:
        return math.nan, math.nan
    return hm.peak_after(t, d, t_event), hm.recovery_time(t, d, t_event, tol)


def claim_robustness(
    base: Mapping[str, tuple[Scenario, dict[str, Run]]],
    nof: Mapping[str, dict[str, Run]],
    variants: Mapping[str, Mapping[str, tuple[Scenario, dict[str, Run]]]],
) -> Claim:
    """Robustness to the 1000 N force: the run stays ok and recovers; APID-TOSMC deviates least."""
    rows, verdicts, nums = [], [], {}
    for key, (sc, runs) in base.items():
        t_ev = sc.metrics.event_time
        if t_ev is None or PROPOSED not in runs:
            continue
        tol = sc.metrics.settle_tol
        devs = {}
        for n, r in runs.items():
            ref = nof[key][n]
            if r.result is not None and ref.result is not None:
                devs[n] = _deviation(r.result, ref.result, t_ev, tol)
            else:
                devs[n] = (math.nan, math.nan)
            e_ev = float(np.interp(t_ev, r.result.t, np.abs(r.result["e"]))) if r.result is not None else math.nan
            rows.append(
                [
                    key,
                    label(n),
                    r.status_text(),
                    _g(e_ev),
                    _g(r.metrics["peak_after_event"]),
                    _never(r.metrics["recovery_time"]),
                    _g(devs[n][0]),
                    _never(devs[n][1]),
                ]
            )
        me = runs[PROPOSED]
        recovered = me.ok and math.isfinite(me.metrics["recovery_time"])
        finite = {n: d[0] for n, d in devs.items() if math.isfinite(d[0]) and runs[n].ok}
        smallest = bool(finite) and PROPOSED in finite and finite[PROPOSED] <= min(finite.values())
        v = "supported" if (recovered and smallest) else "partly" if recovered else "not supported"
        verdicts.append(v)
        nums[key] = {
            "verdict": v,
            "recovered": recovered,
            "smallest_deviation": smallest,
            **{
                n: {
                    "status": runs[n].status,
                    "peak_after_event": runs[n].metrics["peak_after_event"],
                    "recovery_time": runs[n].metrics["recovery_time"],
                    "max_deviation": devs[n][0],
                    "deviation_recovery": devs[n][1],
                }
                for n in runs
            },
        }
    verdict = _combine(verdicts) if verdicts else "not supported"
    sc0 = next(iter(base.values()))[0]
    pulse = next(iter((*sc0.d_u.pulses, *sc0.rho.pulses)), None)
    ev = _md_table(
        [
            "scenario",
            "controller",
            "status",
            "\\|e\\| at the event [rad]",
            "peak \\|e\\| after [rad]",
            "recovery time [s]",
            "max \\|e − e_nf\\| [rad]",
            "deviation back within band [s]",
        ],
        rows,
    )
    ev += (
        f"\ne_nf: the same run without the pulse, so e − e_nf is what the force itself caused. Recovery: time "
        f"from the event until \\|e\\| (or \\|e − e_nf\\|) stays within {_g(sc0.metrics.settle_tol)} rad until the "
        'end of the run ("never": it did not). Per scenario: '
        + "; ".join(f"{k}: {d['verdict']}" for k, d in nums.items())
        + ". "
    )
    summ = "; ".join(
        f"{k}: max \\|e − e_nf\\| " + " / ".join(f"{label(n)} {_g(d[n]['max_deviation'])}" for n in base[k][1]) + " rad"
        for k, d in nums.items()
        if isinstance(d, dict) and "verdict" in d
    )
    if pulse is not None:
        ev += (
            f"The force is a GUESS: a {_g(pulse.magnitude)} N rectangular pulse of {_g(pulse.duration * 1e3)} ms "
            f"(impulse {_g(pulse.magnitude * pulse.duration)} N·s), SPEC 1.3."
        )
    pv_rows = []
    for key, vmap in variants.items():
        for vname, (vsc, vruns) in vmap.items():
            base_p = base[key][0].d_u.pulses if key in base else ()
            if not vsc.d_u.pulses or not base_p or vsc.d_u.pulses == base_p:
                continue
            if vsc.d_u.pulses[0].duration == base_p[0].duration:
                continue
            p = vsc.d_u.pulses[0]
            for n, r in vruns.items():
                pv_rows.append(
                    [
                        f"`{vname}`",
                        f"{_g(p.duration * 1e3)} ms ({_g(p.magnitude * p.duration)} N·s)",
                        label(n),
                        r.status_text(),
                        _g(r.metrics["peak_after_event"]),
                        _never(r.metrics["recovery_time"]),
                    ]
                )
            nums.setdefault("pulse_variants", {})[vname] = {
                n: {
                    "status": r.status,
                    "peak_after_event": r.metrics["peak_after_event"],
                    "recovery_time": r.metrics["recovery_time"],
                }
                for n, r in vruns.items()
            }
    if pv_rows:
        ev += "\n\nUnder a longer pulse (variants):\n\n" + _md_table(
            ["variant", "pulse", "controller", "status", "peak \\|e\\| after [rad]", "recovery time [s]"], pv_rows
        )
    ev += "\n" + _footnotes(CONTROLLERS)
    return Claim(
        "robustness",
        "Robustness to the abrupt 1000 N force (Figs. 2-3, 8-9)",
        'APID-TOSMC is "very robust even in the existence of external perturbations and uncertainties '
        'compared to other approaches".',
        verdict,
        "per scenario: supported if APID-TOSMC stays ok, recovers into the band, and the force moves its error "
        "least (max \\|e − e_nf\\|) of the three; partly if it stays ok and recovers; otherwise not supported",
        ev,
        nums,
        summ,
    )


_GAIN_SYM = {"k_p_hat": "k̂_p", "k_i_hat": "k̂_i", "k_d_hat": "k̂_d"}


def claim_gains(base: Mapping[str, tuple[Scenario, dict[str, Run]]]) -> Claim:
    """Figs. 4-6, 10-12: the PID gains of APID-TOSMC adapt online."""
    rows, verdicts, nums = [], [], {}
    for key, (_sc, runs) in base.items():
        r = runs.get(PROPOSED)
        if r is None or r.result is None:
            continue
        res = r.result
        moved = []
        for g in ("k_p_hat", "k_i_hat", "k_d_hat"):
            y = res[f"ctrl.{g}"]
            k0, kT = float(y[0]), float(y[-1])
            exc = float(np.max(np.abs(y - k0)) / abs(k0)) if k0 != 0.0 else math.nan
            change = abs(kT - k0)
            hit = np.nonzero(np.abs(y - k0) >= RULES["gain_t_share"] * change)[0] if change > 0 else []
            t_share = float(res.t[hit[0]]) if len(hit) else math.nan
            moved.append(exc)
            rows.append(
                [
                    key,
                    _GAIN_SYM[g],
                    _g(k0),
                    _g(kT, 6),
                    _g(float(y.min()), 6),
                    _g(float(y.max()), 6),
                    _g(100.0 * exc, 3) + " %",
                    _g(t_share),
                ]
            )
            nums.setdefault(key, {})[g] = {
                "initial": k0,
                "final": kT,
                "min": float(y.min()),
                "max": float(y.max()),
                "max_rel_excursion": exc,
                "t_share": t_share,
            }
        all_big = all(m >= RULES["gain_supported"] for m in moved)
        some = any(m >= RULES["gain_partly"] for m in moved)
        v = _verdict(all_big, some)
        verdicts.append(v)
        nums[key]["verdict"] = v
    verdict = _combine(verdicts) if verdicts else "not supported"
    ev = _md_table(
        [
            "scenario",
            "gain",
            "initial (GUESS)",
            "final",
            "min",
            "max",
            "max \\|k − k(0)\\| / k(0)",
            f"t by which {_g(100 * RULES['gain_t_share'])} % of the final change was reached [s]",
        ],
        rows,
    )
    ev += (
        "\nSPEC's expectation (4.3, reading 4): the gains barely move, because the adaptation laws of Eq. (16) "
        "are proportional to s''², which the switching term keeps near zero. The \"optimal estimation\" the "
        "paper mentions cannot be checked: the ideal gains k_p, k_i, k_d of Eq. (9) are never defined. The "
        "paper's Figs. 4-6 and 10-12 are not in the available text, so their shapes cannot be compared. Per "
        "scenario: " + "; ".join(f"{k}: {d['verdict']}" for k, d in nums.items()) + "."
    )
    summ = "; ".join(
        f"{k}: " + ", ".join(f"{_GAIN_SYM[g]} {_g(d[g]['initial'])} → {_g(d[g]['final'], 5)}" for g in _GAIN_SYM)
        for k, d in nums.items()
    )
    return Claim(
        "gains",
        "Adaptive PID gains (Figs. 4-6 and 10-12)",
        'The PID sliding-surface gains are "adaptively changing over time", tuned online towards an optimal estimate.',
        verdict,
        f"per scenario: supported if every gain moves by at least {_g(100 * RULES['gain_supported'])} % of its "
        f"initial value, partly if at least one moves by {_g(100 * RULES['gain_partly'])} % or more, otherwise "
        "not supported",
        ev,
        nums,
        summ,
    )


def claim_stability(
    base: Mapping[str, tuple[Scenario, dict[str, Run]]],
    variants: Mapping[str, Mapping[str, tuple[Scenario, dict[str, Run]]]],
) -> Claim:
    """Eq. (18) / "global stability": SPEC 2.1.7 shows the inequality is false; test V numerically."""
    rows, nums, any_increase = [], {}, False
    for key, (_sc, runs) in base.items():
        r = runs.get(PROPOSED)
        if r is None or r.result is None:
            continue
        res = r.result
        V = res["ctrl.V"]
        V = V[np.isfinite(V)]
        dV = np.diff(V)
        tol = RULES["v_increase_rel_tol"] * float(np.max(np.abs(V))) if len(V) else 0.0
        inc = dV > tol
        share_inc = float(np.mean(inc)) if len(dV) else math.nan
        sum_inc = float(np.sum(dV[inc]))
        sdd = res["ctrl.s_ddot"]
        P = res["ctrl.P_hat"]
        # Eq. (17)-(18) bound -s''^2 (k_d e' + k_p e + k_i z_I) by a non-positive number; evaluated with the
        # estimated gains (the ideal ones are undefined) it is positive whenever P_hat < 0 and s'' != 0
        term = -(sdd**2) * P
        share_pos = float(np.mean(term > 0.0))
        any_increase |= bool(np.any(inc))
        rows.append(
            [
                key,
                _g(float(V[0])),
                _g(float(V[-1])),
                _g(float(V.max())),
                _g(100 * share_inc, 3) + " %",
                _g(sum_inc),
                _g(100 * share_pos, 3) + " %",
            ]
        )
        nums[key] = {
            "V0": float(V[0]),
            "VT": float(V[-1]),
            "Vmax": float(V.max()),
            "share_increase": share_inc,
            "sum_increase": sum_inc,
            "share_term_positive": share_pos,
        }
    lit = []
    for vmap in variants.values():
        for vname, (vsc, vruns) in vmap.items():
            c = vsc.controllers.get(PROPOSED)
            if c is not None and getattr(c, "singular", "") == "paper":
                rr = vruns[PROPOSED]
                lit.append(
                    f"`{vname}`: {rr.status_text()}, max \\|u\\| = {_g(rr.metrics['u_max'])} N over the "
                    "chattering window"
                )
                nums.setdefault("literal_singular", {})[vname] = {"status": rr.status, "t_fail": rr.t_fail}
    verdict = "not supported" if any_increase else "partly"
    ev = (
        "SPEC 2.1.7: Eq. (18) replaces −s''²(k_d e' + k_p e + k_i ∫e) by −s''²(k_d\\|e'\\| + k_p\\|e\\| + "
        "k_i∫\\|e\\|), which is not a valid bound: the first term is not sign-definite (e = −0.1, e' = ∫e = 0 "
        "gives +0.1·k_p·s''²). Even granting V' ≤ 0, it would bound s'', s', s and the gain errors, not make "
        "e converge. The cancellation behind Eq. (17) also needs the singular term k1 s s'/(s'' − ε), which "
        "the regularisation used here (a deviation) does not cancel exactly.\n\n"
    )
    ev += _md_table(
        [
            "scenario",
            "V(0)",
            "V(T)",
            "max V",
            "samples where V increased",
            "sum of the increases",
            "samples where the Eq. (18) term −s''²·P̂ > 0",
        ],
        rows,
    )
    ev += (
        "\nV is Eq. (9), with the undefined ideal gains set to the initial ones (GUESS), as reported by the "
        "controller (`ctrl.V`). An increase counts when V_(k+1) − V_k exceeds "
        f"{_g(RULES['v_increase_rel_tol'])}·max V."
    )
    if lit:
        ev += " With the literal singular term of Eq. (14): " + "; ".join(lit) + "."
    summ = "V increased on " + ", ".join(
        f"{_g(100 * d['share_increase'], 3)} % of the samples ({k})" for k, d in nums.items() if "V0" in d
    )
    return Claim(
        "stability",
        "Stability proof (Eqs. 9-18)",
        "Lyapunov theory validates the stability; with k3 > k̂_d\\|μ\\| the system is globally stable and reaches "
        "the sliding surface in finite time.",
        verdict,
        "not supported if the proof's function V increases on any sample of our runs (V' ≤ 0 fails); "
        "partly if V never increased (the proof is still invalid, SPEC 2.1.7)",
        ev,
        nums,
        summ,
    )


def claim_tracking(base: Mapping[str, tuple[Scenario, dict[str, Run]]]) -> Claim:
    """Figs. 2-3, 8-9: APID-TOSMC stabilises / tracks (settles into the band and stays)."""
    rows, verdicts, nums = [], [], {}
    for key, (_sc, runs) in base.items():
        for n, r in runs.items():
            tail = math.nan
            if r.result is not None and r.ok:
                t1 = float(r.result.t[-1])
                tail = hm.max_abs(r.result.t, r.result["e"], (max(0.0, t1 - RULES["tail_s"]), t1))
            rows.append([key, label(n), r.status_text(), _g(r.metrics["settling_time"]), _g(tail)])
            nums.setdefault(key, {})[n] = {"settling_time": r.metrics["settling_time"], "tail_max_abs_e": tail}
        me = runs.get(PROPOSED)
        ok = me is not None and me.ok and math.isfinite(me.metrics["settling_time"])
        verdicts.append("supported" if ok else "not supported")
    verdict = _combine(verdicts) if verdicts else "not supported"
    sc0 = next(iter(base.values()))[0]
    ev = _md_table(
        [
            "scenario",
            "controller",
            "status",
            f"settling time into \\|e\\| ≤ {_g(sc0.metrics.settle_tol)} rad [s]",
            f"max \\|e\\| over the last {_g(RULES['tail_s'])} s [rad]",
        ],
        rows,
    )
    ev += "\n" + _footnotes(CONTROLLERS)
    return Claim(
        "tracking",
        "Stabilisation and tracking (Figs. 2-3 and 8-9)",
        'APID-TOSMC "can achieve favorable and satisfied trajectory tracking control performance" and '
        '"perfectly control[s] the inverted pendulum".',
        verdict,
        "supported if APID-TOSMC stays ok and settles into the band for good in both scenarios",
        ev,
        nums,
        "APID-TOSMC settles at "
        + ", ".join(f"{_g(d[PROPOSED]['settling_time'])} s ({k})" for k, d in nums.items() if PROPOSED in d)
        + "; max |e| over the last second "
        + ", ".join(f"{_g(d[PROPOSED]['tail_max_abs_e'], 3)} rad" for d in nums.values() if PROPOSED in d),
    )


def decide_claims(
    base: Mapping[str, tuple[Scenario, dict[str, Run]]],
    nof: Mapping[str, dict[str, Run]],
    variants: Mapping[str, Mapping[str, tuple[Scenario, dict[str, Run]]]],
) -> list[Claim]:
    """Every claim, decided from the runs: rankings, chattering, robustness, gains, stability, tracking."""
    claims = [claim_ranking(bs, base[bs.key][1]) for bs in BASE_SCENARIOS if bs.key in base]
    claims.append(claim_chattering(base, variants))
    claims.append(claim_robustness(base, nof, variants))
    claims.append(claim_gains(base))
    claims.append(claim_stability(base, variants))
    claims.append(claim_tracking(base))
    return claims


# -- sensitivity ----------------------------------------------------------------------------------


def sensitivity_rows(
    base: Mapping[str, tuple[Scenario, dict[str, Run]]],
    variants: Mapping[str, Mapping[str, tuple[Scenario, dict[str, Run]]]],
) -> list[dict[str, Any]]:
    """One row per (scenario, variant): statuses, IAE values and the rankings by IAE, IAE_sum and TV."""
    out = []
    for key, (sc, runs) in base.items():
        items = [("base", sc, runs)] + [(v, vsc, vr) for v, (vsc, vr) in variants.get(key, {}).items()]
        for vname, vsc, vr in items:
            row: dict[str, Any] = {
                "scenario": key,
                "variant": vname,
                "source": vsc.source,
                "description": vsc.description,
            }
            for n, r in vr.items():
                row[f"status_{n}"] = r.status
                row[f"t_fail_{n}"] = r.t_fail if r.t_fail is not None else math.nan
                row[f"IAE_{n}"] = r.metrics["IAE"]
                row[f"IAE_sum_{n}"] = r.metrics["IAE_sum"]
                row[f"TV_{n}"] = r.metrics["TV"]
            row["rank_IAE"] = ranking(vr, "IAE")
            row["rank_IAE_sum"] = ranking(vr, "IAE_sum")
            row["rank_TV"] = ranking(vr, "TV")
            row["runs"] = vr
            out.append(row)
    return out


def _paper_ratio(key: str, runs: Mapping[str, Run]) -> str:
    """APID-TOSMC's IAE_sum over the paper's IAE: are the magnitudes of the paper's table reached?"""
    p = PAPER_TABLES.get(key, {}).get(PROPOSED, {}).get("IAE")
    if p is None or PROPOSED not in runs or not runs[PROPOSED].ok:
        return "–"
    return _g(runs[PROPOSED].metrics["IAE_sum"] / p, 3)


def sensitivity_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """The sensitivity table: how the ranking and the statuses move under each open reading."""
    names = list(dict.fromkeys(n for r in rows for n in r["runs"]))
    head = (
        ["scenario", "variant", "what changes"]
        + [f"{label(n)} status" for n in names]
        + [
            "IAE [rad·s] " + " / ".join(label(n) for n in names),
            "APID-TOSMC IAE_sum / paper IAE",
            "ranking by IAE",
            "ranking by IAE_sum",
            "ranking by TV (chattering)",
            "APID-TOSMC first by IAE?",
        ]
    )
    body = []
    for r in rows:
        runs = r["runs"]
        first = r["rank_IAE"][0] == PROPOSED and runs[PROPOSED].ok if PROPOSED in runs else False
        body.append(
            [
                r["scenario"],
                "base" if r["variant"] == "base" else f"`{r['variant']}`",
                "the base scenario" if r["variant"] == "base" else r["description"],
            ]
            + [runs[n].status_text() if n in runs else "–" for n in names]
            + [
                " / ".join(_g(runs[n].metrics["IAE"]) if n in runs else "–" for n in names),
                _paper_ratio(r["scenario"], runs),
                _rank_text(r["rank_IAE"], runs),
                _rank_text(r["rank_IAE_sum"], runs),
                _rank_text(r["rank_TV"], runs),
                "yes" if first else "no",
            ]
        )
    return (
        _md_table(head, body) + "\nA failed run (diverged or left |θ| < π/2) is ranked last and marked; its "
        "metrics cover only the time before it stopped. " + _footnotes(names) + "\n"
    )


def sensitivity_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    names = list(dict.fromkeys(n for r in rows for n in r["runs"]))
    cols = ["scenario", "variant", "source"]
    for n in names:
        cols += [f"status_{n}", f"t_fail_{n}", f"IAE_{n}", f"IAE_sum_{n}", f"TV_{n}"]
    cols += ["rank_IAE", "rank_IAE_sum", "rank_TV"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        vals = []
        for c in cols:
            v = r.get(c, "")
            vals.append(" < ".join(v) if isinstance(v, list) else repr(v) if isinstance(v, float) else v)
        w.writerow(vals)
    atomic_write_text(path, buf.getvalue())


_SINGULAR_TEXT = {
    "smooth": "1/(s'' − ε) replaced by s''/(s''² + ε²), bounded by 1/(2ε) (deviation, SPEC's recommendation)",
    "bounded": "1/(s'' − ε) replaced by 1/(s'' + ε·sgn⁺ s'') (deviation)",
    "paper": "the literal 1/(s'' − ε) (unbounded)",
}

# -- assumptions (SPEC section 5) -----------------------------------------------------------------


def assumptions_markdown(base: Mapping[str, Scenario], variant_files: Mapping[str, Sequence[str]]) -> str:
    """Every reading of SPEC section 5, with the values actually used (read from the scenarios)."""
    sp = base.get("setpoint") or next(iter(base.values()))
    pf = base.get("path_following") or sp
    tos = sp.controllers.get(PROPOSED) or CONTROLLERS[PROPOSED]()
    sos = sp.controllers.get("apid_sosmc")
    ato = sp.controllers.get("atosmc")
    p = sp.plant.params

    def vf(*stems: str) -> str:
        got = [f"`{s}`" for stems_ in variant_files.values() for s in stems_ if any(k in s for k in stems)]
        return ", ".join(got) if got else "–"

    def pulse_text(sc: Scenario) -> str:
        ps = [*sc.d_u.pulses]
        return (
            "; ".join(f"{_g(q.magnitude)} N at t = {_g(q.start)} s for {_g(q.duration * 1e3)} ms" for q in ps) or "none"
        )

    def sig_text(sig: Any) -> str:
        parts = [_g(sig.offset)] if sig.offset else []
        parts += [
            f"{_g(s.amplitude)}·sin({_g(s.omega)}·t{'' if s.phase == 0 else f' + {_g(s.phase)}'})" for s in sig.sines
        ]
        return " + ".join(parts) or "0"

    def params(c: Any) -> str:
        if c is None:
            return "–"
        skip = {"k_p_star", "k_i_star", "k_d_star"}
        return ", ".join(f"{f.name} = {getattr(c, f.name)}" for f in dataclasses.fields(c) if f.name not in skip)

    cw = sp.metrics.chattering_window
    rows = [
        ("1", "RECON", "Eq. (1) lost", "x'' = F(z,t) + G(z,t)·r + γ(t), z = [x, x']ᵀ", "–"),
        ("2", "RECON", '"B ≤ \\|γ(t)\\|"', "read as \\|γ(t)\\| ≤ B", "–"),
        ("3", "RECON", "Eq. (2) printed with ẋ", "ẍ = F_n + G_n·r + μ", "–"),
        ("4", "RECON", "Eq. (4) garbled", "s'' + β2 s' + β1 s = P̂: s is a filter state, s''(0) = k̂_p(0)·e(0)", "–"),
        (
            "5",
            "RECON",
            "Eq. (6) left side",
            "s'''; the k̂' terms the paper ignores do not affect the implementation",
            "–",
        ),
        ("6", "RECON", "Eq. (7) X_d", "θd''", "–"),
        ("7", "RECON", "Eq. (9) unreadable", "V = s''²/2 + k2 s'²/2 + k1 s²/2 + Σ k̃²/(2γ)", "–"),
        ("8", "RECON", "Eq. (11) 1/n factors", "1/γ", "–"),
        (
            "9",
            "deviation",
            "singular k1 s s'/(s'' − ε) of Eq. (14)",
            f'singular = "{tos.singular}": {_SINGULAR_TEXT.get(tos.singular, tos.singular)}',
            vf("singular"),
        ),
        ("10", "GUESS", "ε not given", f"ε = {_g(tos.eps)}", "–"),
        ("11", "RECON", "Eq. (15) garbled terms", "−k2 s' s''; s''²·P̂", "–"),
        ("12", "RECON", "Eq. (16) dots ambiguous", "k̂' = γ·(e, ∫e, e')·s''²", "–"),
        (
            "13",
            "finding",
            "Eq. (18) false; ideal gains undefined",
            f"implemented as published; V uses ideal gains = initial gains ({_g(tos.k_p_star)}, {_g(tos.k_i_star)}, "
            f"{_g(tos.k_d_star)}), GUESS; see the stability claim",
            "–",
        ),
        (
            "14",
            "paper",
            "sign in r (chattering)",
            f"switching = \"{tos.switching}\"; variant sat(s''/φ), φ = {_g(tos.phi)} (GUESS)",
            vf("_sat"),
        ),
        (
            "15",
            "INFERRED",
            "plant not given",
            f"Liu's cart-pole: mc = {_g(p.mc)} kg, m = {_g(p.m)} kg, l = {_g(p.l)} m, g = {_g(p.g)} m/s²",
            "–",
        ),
        (
            "16",
            "INFERRED",
            "where ρ(t) enters",
            f"added to θ'' (rad/s²): setpoint ρ = {sig_text(sp.rho)}, path ρ = {sig_text(pf.rho)}",
            vf("rho_force"),
        ),
        (
            "17",
            "GUESS",
            "1000 N force: duration, channel",
            f"cart-force channel; setpoint: {pulse_text(sp)}; path: {pulse_text(pf)}",
            vf("pulse10ms", "torque_pulse"),
        ),
        (
            "18",
            "GUESS",
            "initial adaptive gains",
            f"k̂_p(0), k̂_i(0), k̂_d(0) = {_g(tos.k_p_hat0)}, {_g(tos.k_i_hat0)}, {_g(tos.k_d_hat0)}",
            "–",
        ),
        ("19", "GUESS", "filter initial state", f"s(0) = {_g(tos.s0)}, s'(0) = {_g(tos.s_dot0)}, ∫e(0) = 0", "–"),
        ("20", "GUESS", "path reference not given", f"θd(t) = {sig_text(pf.reference)} rad", vf("ref_")),
        (
            "21",
            "EXACT / variant",
            "path θ(0) = π/6 contradicts Table 2",
            f"θ(0) = {_g(pf.x0[0])} rad as printed; variant π/60",
            vf("theta0"),
        ),
        (
            "22",
            "GUESS",
            "horizon, step, solver",
            f"T = {_g(sp.T)} s (setpoint), {_g(pf.T)} s (path); Ts = {_g(sp.Ts)} s; RK4 with {sp.n_sub} sub-step(s) "
            "per period, zero-order hold",
            vf("_T5"),
        ),
        (
            "23",
            "GUESS",
            "metric convention",
            f"both: trapezoid integrals, and sums every {_g(sp.metrics.sum_period)} s "
            f"(setpoint) / {_g(pf.metrics.sum_period)} s (path); chattering over t ∈ "
            f"[{_g(cw[0]) if cw else 0}, {_g(cw[1]) if cw else sp.T}] s, HF cut {_g(sp.metrics.hf_cut)} Hz, "
            f"band {_g(sp.metrics.settle_tol)} rad",
            "–",
        ),
        ("24", "GUESS", "baseline gains not given", f"APID-SOSMC†: {params(sos)}. ATOSMC‡: {params(ato)}", "–"),
        (
            "25",
            "flag",
            "ATOSMC rows share fractional digits",
            "the paper's ATOSMC values are shown but not trusted",
            "–",
        ),
        ("26", "EXACT", "β2 listed twice", f"β1 = {_g(tos.beta1)}, β2 = {_g(tos.beta2)}", "–"),
        ("27", "GUESS", "ΔF, ΔG not quantified", "nominal model = true model", "–"),
        (
            "28",
            "deviation",
            "k̂_d → 0 divides r; G → 0 at \\|θ\\| = π/2",
            f"projection k̂_d ≥ {_g(tos.k_d_min)} ({'on' if tos.projection else 'off'}); runs stop when "
            "\\|θ\\| ≥ π/2 (status left_valid_region)",
            "–",
        ),
    ]
    return _md_table(
        ["SPEC 5 #", "tag", "issue", "reading used here (values from the scenario files)", "variant files"], rows
    )


# -- figures --------------------------------------------------------------------------------------


def make_figures(
    out: Path,
    base: Mapping[str, tuple[Scenario, dict[str, Run]]],
    formats: Sequence[str],
    tick: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write every figure of :data:`FIGURES` whose scenario ran; return the paths."""
    from . import plots

    written = []
    for f in FIGURES:
        if f.scenario not in base:
            continue
        sc, runs = base[f.scenario]
        names = [n for n in (f.controllers or sc.controllers) if n in runs and runs[n].result is not None]
        results = {n: runs[n].result for n in names}
        title = f"Paper Fig. {f.number}, {dict((b.key, b.title) for b in BASE_SCENARIOS)[f.scenario]}: {f.what}"
        if f.kind == "control":
            fig, (ax, axz) = plots.new_figure(2, height=3.4)
            # draw the smooth ATOSMC last so the switching bands do not hide it
            order = sorted(results, key=lambda n: -runs[n].metrics["TV"])
            plots.plot_control(ax, {n: results[n] for n in order}, envelope=0.01)
            ev = sc.metrics.event_time if sc.metrics.event_time is not None else 0.5 * sc.T
            w = (max(0.0, ev - 0.025 * sc.T / 10.0), min(sc.T, ev + 0.075 * sc.T / 10.0))
            plots.plot_control(axz, {n: results[n] for n in order}, window=w)
            axz.set_title(f"zoom on t ∈ [{w[0]:.3g}, {w[1]:.3g}] s: the samples as held by the ZOH", fontsize=9)
            ax.legend(fontsize=7, loc="best")
        else:
            fig, (ax,) = plots.new_figure(1)
            if f.kind == "angle":
                plots.plot_angle(ax, results)
            elif f.kind == "error":
                plots.plot_error(ax, results)
            elif f.kind == "gain":
                if PROPOSED not in results:
                    continue
                plots.plot_gain(ax, results[PROPOSED], f.gain or "k_p_hat")
            ax.legend(fontsize=8, loc="best")
        ax.set_title(title, fontsize=10)
        written += plots.save_figure(fig, out / f.stem, formats)
        if tick is not None:
            tick(f.stem)
    return written


# -- the report -----------------------------------------------------------------------------------


@dataclass
class ReproduceResult:
    """What :func:`reproduce` wrote and decided."""

    out: Path
    files: list[Path]
    claims: list[Claim]
    report: str
    wall_time_s: float
    report_copy: Path | None = None


def _verdict_badge(v: str) -> str:
    return {"supported": "**supported**", "partly": "**partly**", "not supported": "**not supported**"}[v]


def render_report(
    *,
    base: Mapping[str, tuple[Scenario, dict[str, Run]]],
    tables: Mapping[str, str],
    claims: Sequence[Claim],
    sens_md: str,
    assumptions_md: str,
    fig_prefix: str,
    horizon: float | None,
    command: str,
    n_runs: int,
    formats: Sequence[str],
) -> str:
    """The report as Markdown. ``fig_prefix`` is prepended to figure file names (relative links)."""
    ver = versions()
    lines = [
        '# Reproduction report: Elmogy, Sarhan, Elawady, "An Adaptive Real-Time Third Order Sliding Mode '
        'Control for Nonlinear Systems" (CMC 72(3), 2022)',
        "",
    ]
    if horizon is not None:
        lines += [
            f"> **Not the paper's experiment:** shortened to a horizon of {_g(horizon)} s (`--horizon`), with "
            "event times and windows scaled. Use it for smoke tests only.",
            "",
        ]
    lines += [
        f"Generated by `{command}` with hosmc {ver['hosmc']} (Python {ver['python']}, numpy {ver['numpy']}, "
        f"numba {ver['numba']}, matplotlib {ver['matplotlib']}); {n_runs} simulation runs. Do not edit this file: "
        "the command regenerates it. Every number below was computed by that run. The only numbers typed into "
        "the code are the paper's Tables 1 and 2 (columns marked **paper**) and the thresholds of the decision "
        "rules, which are printed with each verdict.",
        "",
        "Baselines. " + _footnotes(CONTROLLERS) + " Their results are shown wherever APID-TOSMC's are, always "
        "with these marks. They are not the paper's implementations, so a ranking against them tests our "
        "reconstructions as much as the paper.",
        "",
        "Guessed settings (details in *Assumptions*): ε, the initial gains, the force pulse (duration, channel), "
        "the horizon, Ts, the path-following reference, and every baseline gain.",
        "",
        "## Claims at a glance",
        "",
    ]
    lines.append(
        _md_table(
            ["#", "claim", "verdict", "key numbers (details below)"],
            [[i + 1, c.title, _verdict_badge(c.verdict), c.summary] for i, c in enumerate(claims)],
        )
    )
    lines += ["## Tables", ""]
    for bs in BASE_SCENARIOS:
        if bs.key in tables:
            lines += [tables[bs.key], ""]
    lines += ["## Figures", ""]
    for f in FIGURES:
        if f.scenario in base:
            lines += [
                f"**Fig. {f.number}** ({f.scenario}): {f.what}.",
                "",
                f"![Fig. {f.number}: {f.what}]({fig_prefix}{f.stem}.png)",
                "",
            ]
    if "pdf" in formats:
        lines += ["Each figure is also written as PDF under the same name.", ""]
    lines += ["## Claims, one by one", ""]
    for i, c in enumerate(claims):
        lines += [
            f"### {i + 1}. {c.title}: {_verdict_badge(c.verdict)}",
            "",
            f"*The paper:* {c.paper}",
            "",
            f"*Rule:* {c.rule}.",
            "",
            c.evidence,
            "",
        ]
    lines += [
        "## Sensitivity to the open readings (SPEC section 5)",
        "",
        "Each variant changes one reading of the base scenario (file in `scenarios/variants/`).",
        "",
        sens_md,
        "",
        "## Assumptions (SPEC section 5)",
        "",
        assumptions_md,
        "",
        "## Files",
        "",
        "`table1_setpoint.csv|md`, `table2_path_following.csv|md` (one row per controller, ours and the paper's), "
        "`sensitivity.csv|md`, `claims.json` (verdicts and their numbers), `metrics.json` (every metric of "
        "every run), `runs/<scenario>/<controller>.csv|json` (traces and metadata of the base runs), and "
        "the figures above.",
        "",
    ]
    return "\n".join(lines)


def to_jsonable(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, np.generic):
        return to_jsonable(v.item())
    if isinstance(v, dict):
        return {str(k): to_jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [to_jsonable(x) for x in v]
    return v


def reproduce(
    out: str | os.PathLike[str] = "results/paper",
    *,
    scenario_dir: str | os.PathLike[str] | None = None,
    horizon: float | None = None,
    formats: Sequence[str] = ("png", "pdf"),
    variants: bool = True,
    traces: bool = True,
    report_copy: str | os.PathLike[str] | None | bool = True,
    progress: bool = True,
    command: str = "hosmc reproduce",
) -> ReproduceResult:
    """Run the whole reproduction and write figures, tables, data files and the report into ``out``.

    Parameters
    ----------
    out : path
        Output directory (created).
    scenario_dir : path, optional
        Directory of ``setpoint.toml``, ``path_following.toml`` and ``variants/`` (see
        :func:`find_scenario_dir`).
    horizon : float, optional
        Shorten every scenario to this horizon [s], scaling event times and windows (smoke tests). The
        report then says it is not the paper's experiment, and no root copy is written.
    formats : sequence of str
        Figure formats (``"png"``, ``"pdf"``).
    variants : bool
        Run the variant files (the sensitivity table).
    traces : bool
        Write the traces of the base runs under ``out/runs/``.
    report_copy : path, bool or None
        ``True`` (default): copy the report to ``REPRODUCTION.md`` at the repository root when ``out`` is
        the repository's ``results/paper`` and no horizon is set. A path: copy it there. ``False``/None: no copy.
    progress : bool
        Show a progress bar on stderr.
    command : str
        The command line quoted in the report.

    Returns
    -------
    ReproduceResult
    """
    from tqdm import tqdm

    t_start = time.perf_counter()
    out = Path(out)
    sdir = find_scenario_dir(scenario_dir)
    out.mkdir(parents=True, exist_ok=True)
    base_paths = {(sdir / b.file).resolve(): b.key for b in BASE_SCENARIOS}
    vfiles = sorted((sdir / "variants").glob("*.toml")) if variants else []

    # load everything first: a bad file fails before any simulation time is spent
    base_sc = {b.key: load(sdir / b.file, horizon=horizon) for b in BASE_SCENARIOS}
    var_sc: dict[str, dict[str, Scenario]] = {}
    for vf in vfiles:
        key = _base_of(vf, base_paths)
        sc = load(vf, horizon=horizon)
        var_sc.setdefault(key or "other", {})[sc.name] = sc
    nof_sc = {k: without_force(sc) for k, sc in base_sc.items()}

    n_runs = sum(len(sc.controllers) for sc in base_sc.values()) * 2 + sum(
        len(sc.controllers) for m in var_sc.values() for sc in m.values()
    )
    n_figs = sum(1 for f in FIGURES if f.scenario in base_sc)
    bar = tqdm(
        total=n_runs + n_figs + 1,
        desc="hosmc reproduce",
        unit="step",
        file=sys.stderr,
        disable=not progress,
        dynamic_ncols=True,
        leave=True,
    )

    def tick(what: str) -> None:
        bar.set_postfix_str(what, refresh=False)
        bar.update(1)

    try:
        base = {k: (sc, run_scenario(sc, keep=True, tick=tick)) for k, sc in base_sc.items()}
        nof = {k: run_scenario(sc, keep=True, tick=tick) for k, sc in nof_sc.items()}
        var = {k: {n: (sc, run_scenario(sc, keep=False, tick=tick)) for n, sc in m.items()} for k, m in var_sc.items()}
        files: list[Path] = []
        files += make_figures(out, base, formats, tick)

        tables_md = {}
        for bs in BASE_SCENARIOS:
            sc, runs = base[bs.key]
            rows = table_rows(bs.key, runs)
            write_table_csv(out / f"{bs.table_stem}.csv", rows)
            tables_md[bs.key] = table_markdown(bs, sc, rows)
            atomic_write_text(out / f"{bs.table_stem}.md", tables_md[bs.key])
            files += [out / f"{bs.table_stem}.csv", out / f"{bs.table_stem}.md"]
        claims = decide_claims(base, nof, {k: v for k, v in var.items() if k in base})
        srows = sensitivity_rows(base, {k: v for k, v in var.items() if k in base})
        sens_md = sensitivity_markdown(srows)
        sensitivity_csv(out / "sensitivity.csv", srows)
        atomic_write_text(out / "sensitivity.md", sens_md)
        files += [out / "sensitivity.csv", out / "sensitivity.md"]
        vnames = {k: list(m) for k, m in var_sc.items()}
        amd = assumptions_markdown(base_sc, vnames)

        if traces:
            for key, (_sc, runs) in base.items():
                for n, r in runs.items():
                    if r.result is not None:
                        files += list(r.result.save(out / "runs" / key / n))
        all_runs = [r.as_dict() for _, rr in base.values() for r in rr.values()]
        all_runs += [
            dict(r.as_dict(), scenario=f"{r.scenario} (without pulses)") for rr in nof.values() for r in rr.values()
        ]
        all_runs += [r.as_dict() for m in var.values() for _, rr in m.values() for r in rr.values()]
        atomic_write_text(out / "metrics.json", json.dumps(to_jsonable(all_runs), indent=1) + "\n")
        atomic_write_text(
            out / "claims.json",
            json.dumps(
                to_jsonable(
                    [
                        {"key": c.key, "title": c.title, "verdict": c.verdict, "rule": c.rule, "numbers": c.numbers}
                        for c in claims
                    ]
                ),
                indent=1,
            )
            + "\n",
        )
        files += [out / "metrics.json", out / "claims.json"]

        render = dict(
            base=base,
            tables=tables_md,
            claims=claims,
            sens_md=sens_md,
            assumptions_md=amd,
            horizon=horizon,
            command=command,
            n_runs=n_runs,
            formats=formats,
        )
        report = render_report(fig_prefix="", **render)
        atomic_write_text(out / "REPORT.md", report)
        files.append(out / "REPORT.md")
        copy_to = _report_copy_target(report_copy, out, sdir, horizon)
        if copy_to is not None:
            rel = os.path.relpath(out.resolve(), copy_to.parent.resolve()).replace(os.sep, "/")
            # the PNG figures go next to the committed report, so that it shows them where it is read
            fig_dir = copy_to.parent / "docs" / "reproduction"
            fig_dir.mkdir(parents=True, exist_ok=True)
            for png in sorted(out.glob("fig*.png")):
                shutil.copyfile(png, fig_dir / png.name)
            fig_rel = os.path.relpath(fig_dir.resolve(), copy_to.parent.resolve()).replace(os.sep, "/")
            root_report = render_report(fig_prefix=f"{fig_rel}/", **render)
            root_report = root_report.replace(
                "\n## Claims at a glance",
                f"\nThe figures are copied to `{fig_rel}/`; the data files (tables, metrics, traces) are in "
                f"`{rel}/`, written by the command above.\n"
                "\n## Claims at a glance",
                1,
            )
            atomic_write_text(copy_to, root_report)
        tick("report")
    finally:
        bar.close()
    return ReproduceResult(out, files, claims, report, time.perf_counter() - t_start, copy_to)


def _report_copy_target(report_copy: Any, out: Path, sdir: Path, horizon: float | None) -> Path | None:
    if report_copy is None or report_copy is False:
        return None
    if report_copy is True:
        root = sdir.absolute().parent  # not resolve(): ./scenarios links into src/hosmc/data
        if horizon is not None or not (root / "pyproject.toml").is_file():
            return None
        # only the default output makes the committed copy: its links point into results/paper
        if out.resolve() != (root / "results" / "paper").resolve():
            return None
        return root / "REPRODUCTION.md"
    return Path(report_copy)


# -- regression data ------------------------------------------------------------------------------


def regen_test_data(
    data_dir: str | os.PathLike[str] | None = None, scenario_dir: str | os.PathLike[str] | None = None
) -> list[Path]:
    """Rewrite ``tests/data/table1_setpoint.csv`` and ``table2_path_following.csv`` at the default settings.

    They are the same tables :func:`reproduce` writes, computed by the same functions.
    """
    sdir = find_scenario_dir(scenario_dir)
    ddir = Path(data_dir) if data_dir is not None else sdir.resolve().parent / "tests" / "data"
    ddir.mkdir(parents=True, exist_ok=True)
    out = []
    for bs in BASE_SCENARIOS:
        runs = run_scenario(load(sdir / bs.file), keep=False)
        p = ddir / f"{bs.table_stem}.csv"
        write_table_csv(p, table_rows(bs.key, runs))
        out.append(p)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m hosmc.reproduce [--regen-test-data [DIR]]``; otherwise the same as ``hosmc reproduce``."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] == "--regen-test-data":
        try:
            for p in regen_test_data(args[1] if len(args) > 1 else None):
                print(f"wrote {p}")
        except (ScenarioError, ValueError) as err:
            print(f"hosmc: error: {err}", file=sys.stderr)
            return 2
        return 0
    from .cli import main as cli_main

    return cli_main(["reproduce", *args])


if __name__ == "__main__":
    sys.exit(main())
