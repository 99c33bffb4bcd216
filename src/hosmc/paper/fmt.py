"""Text of the report: numbers, controller labels with their reconstruction marks, metric names, Markdown tables.

Every metric is named by what it measures and where, from :data:`hosmc.metrics.METRIC_INFO`: the signal
(error, commanded control ``u``, applied control ``u_applied``), the span (the metric window, the
chattering window, the whole run, after the event) and the unit, with the plant's units filled in.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from ..controllers import REGISTRY as CONTROLLERS
from ..metrics import METRIC_INFO
from ..metrics import metric_unit as hm_metric_unit
from ..scenario import Scenario
from ..stats import Verdict

__all__ = [
    "g",
    "never",
    "pct",
    "label",
    "marks",
    "footnotes",
    "rank_text",
    "verdict_text",
    "status_text",
    "span",
    "metric_where",
    "metric_unit",
    "metric_header",
    "md_table",
]

_MARKS = ("†", "‡", "§", "¶")

#: How a metric's signal is named in headers.
SIGNAL_TEXT = {"e": "error e", "u": "commanded u", "u_applied": "applied u"}


def g(v: float | None, digits: int = 4) -> str:
    """A number for the report: ``digits`` significant digits; NaN/None as a dash."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{v:.{digits}g}"


def never(v: float | None) -> str:
    """A recovery time; NaN means the signal never stayed inside the band until the end of the run."""
    return "never" if v is None or not math.isfinite(v) else g(v)


def pct(v: float) -> str:
    """A signed percentage with one decimal."""
    return "–" if not math.isfinite(v) else f"{v:+.1f} %"


def marks() -> dict[str, str]:
    """A footnote mark for each registered controller that is a reconstruction, in registry order.

    A plug-in that cannot be imported has no mark (it is reported by the command, and ran nowhere).
    """
    names = [n for n, c in CONTROLLERS.usable().items() if c.RECONSTRUCTION]
    return {n: _MARKS[i % len(_MARKS)] * (1 + i // len(_MARKS)) for i, n in enumerate(names)}


def label(name: str) -> str:
    """A controller's label with its reconstruction mark (``APID-SOSMC†``)."""
    return CONTROLLERS[name].LABEL + marks().get(name, "")


def footnotes(names: Iterable[str]) -> str:
    """The footnotes of the reconstruction marks of ``names`` (one sentence each)."""
    m = marks()
    return " ".join(
        f"{m[n]} {CONTROLLERS[n].LABEL}: {CONTROLLERS[n].RECONSTRUCTION}." for n in dict.fromkeys(names) if n in m
    )


def status_text(status: str, t_fail: float | None) -> str:
    """``"ok"`` or ``"diverged at t = 5.66 s"``."""
    return "ok" if status == "ok" else f"{status} at t = {g(t_fail)} s"


def rank_text(order: Sequence[str], failed: Iterable[str] = (), relations: Sequence[str] | None = None) -> str:
    """``"A < B ≈ C (failed)"``: a ranking, best first, with failed runs marked.

    ``relations[i]`` is ``"<"`` or ``"≈"`` (a tie, :mod:`hosmc.stats`) between ``order[i-1]`` and
    ``order[i]``; without it every relation is ``"<"``.
    """
    bad = set(failed)
    out = ""
    for i, n in enumerate(order):
        if i:
            out += f" {relations[i] if relations is not None else '<'} "
        out += label(n) + (" (failed)" if n in bad else "")
    return out


def verdict_text(v: Verdict | Mapping[str, Any] | None, digits: int = 2) -> str:
    """A verdict of :mod:`hosmc.stats` in words, with its margin and the sensitivity it was judged against.

    Single runs: ``"tie (margin +0.1 %, |margin| ≤ sensitivity 0.3 %)"``, ``"worse (margin +2.6 %, |margin| >
    sensitivity 3e-10 %)"``; paired: ``"better (mean −3.1 %, 95 % CI [−4.2, −2.0] %, sensitivity 0.1 %)"``. Margins are
    relative to the second value; ``"–"`` for no verdict.
    """
    if v is None:
        return "–"
    if isinstance(v, Verdict):
        v = v.as_dict()
    b = abs(v["b"]) if v["b"] else math.nan

    def rel(x: float) -> str:
        return f"{100 * x / b:+.{digits}g} %" if math.isfinite(b) and math.isfinite(x) else g(x)

    def sens(x: float) -> str:
        if x == math.inf:
            return "∞ (a perturbation lost the value)"
        return f"{100 * x / b:.{digits}g} %" if math.isfinite(b) else g(x)

    s = v["sensitivity"]
    if v.get("ci") is not None:
        lo, hi = v["ci"]
        conf = g(100 * v["confidence"], 3)
        ci = f"{conf} % CI [{rel(lo)}, {rel(hi)}]"
        return f"{v['outcome']} (mean {rel(v['difference'])}, {ci}, sensitivity {sens(s)})"
    op = "≤" if v["outcome"] == "tie" else ">"
    return f"{v['outcome']} (margin {rel(v['difference'])}, |margin| {op} sensitivity {sens(s)})"


def span(window: tuple[float, float] | None) -> str:
    """A time window in words: ``"t ∈ [5, 10] s"``, or ``"whole run"`` for None."""
    return "whole run" if window is None else f"t ∈ [{g(window[0])}, {g(window[1])}] s"


def metric_where(name: str, sc: Scenario) -> str:
    """Where metric ``name`` is taken in scenario ``sc``.

    ``"whole run"``, ``"t ∈ [5, 10] s"`` (a window), or ``"t ≥ 2.5 s"`` (after the event).
    """
    over = METRIC_INFO[name].over
    spec = sc.metrics
    if over == "metric window":
        return span(spec.window)
    if over == "chattering window":
        return span(spec.chattering_window)
    if over == "after the event":
        return "after the event" if spec.event_time is None else f"t ≥ {g(spec.event_time)} s"
    return over


def metric_unit(name: str, sc: Scenario) -> str:
    """The unit of metric ``name`` with the plant's units filled in (``"rad·s"``, ``"N"``); ``""`` if none."""
    units = sc.plant.units
    return hm_metric_unit(name, x=units[0] or "x-units", u=units[2] or "input units")


def metric_header(name: str, sc: Scenario) -> str:
    """A column header that says what a metric is, of which signal, where, in which unit.

    ``"max |u| [N] (commanded u, whole run)"``, ``"TV [N] (commanded u, t ∈ [5, 10] s)"``.
    """
    info = METRIC_INFO[name]
    lab, sig = info.label, info.signal
    unit = metric_unit(name, sc)
    return f"{lab}{f' [{unit}]' if unit else ''} ({SIGNAL_TEXT.get(sig, sig)}, {metric_where(name, sc)})"


_PIPE = re.compile(r"(?<!\\)\|")


def md_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A Markdown table; a ``|`` inside a cell is escaped (unless it already is)."""

    def cells(r: Sequence[Any]) -> str:
        return "| " + " | ".join(_PIPE.sub(r"\\|", str(c)) for c in r) + " |"

    lines = [cells(header), "|" + "|".join("---" for _ in header) + "|"]
    lines += [cells(r) for r in rows]
    return "\n".join(lines) + "\n"
