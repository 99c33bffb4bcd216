"""The reproduction's tables as data: the paper's Tables 1 and 2 with our values, and the sensitivity table.

Rows are plain dicts; CSV files keep every float at full precision (``repr``) so that the regression test
of ``tests/data`` can be tight. What each metric column measures (signal, window, unit) is
:data:`hosmc.metrics.METRIC_INFO`'s; :mod:`hosmc.paper.report` renders the Markdown.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..controllers import REGISTRY as CONTROLLERS
from ..results import atomic_write_text
from ..scenario import Scenario
from .compare import outcome, ranked, relations_text
from .data import PAPER_TABLES, PROPOSED
from .envelope import Envelopes
from .runs import Run

__all__ = [
    "TABLE_METRICS",
    "TABLE_COLUMNS",
    "SENSITIVITY_METRICS",
    "table_rows",
    "write_table_csv",
    "sensitivity_rows",
    "sensitivity_columns",
    "write_sensitivity_csv",
    "first_text",
]

#: Our metrics in Tables 1 and 2 (names of :func:`hosmc.metrics.evaluate`), in column order: the error
#: integrals, the paper's sum convention, chattering of the commanded control, and the largest commanded
#: and applied control over the whole run.
TABLE_METRICS: tuple[str, ...] = (
    "IAE", "ITAE", "ISE", "IAE_sum", "ITAE_sum", "ISE_sum", "TV", "hf_share", "u_max", "u_applied_max",
)  # fmt: skip

#: Columns of ``table1_setpoint.csv`` / ``table2_path_following.csv``.
TABLE_COLUMNS: tuple[str, ...] = (
    "controller", "label", "reconstruction", "status", "t_fail", *TABLE_METRICS,
    "paper_IAE", "paper_ITAE", "paper_ISE",
)  # fmt: skip

#: Metrics of each controller in the sensitivity table.
SENSITIVITY_METRICS: tuple[str, ...] = ("IAE", "IAE_sum", "TV")


def table_rows(scenario_key: str, runs: Mapping[str, Run]) -> list[dict[str, Any]]:
    """The rows of the paper's table for ``scenario_key``, one per controller, ours and the paper's.

    ``t_fail`` is NaN for a run that reached its horizon; ``paper_*`` NaN for a controller the paper's
    table does not have.
    """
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
        row |= {k: r.metrics[k] for k in TABLE_METRICS}
        row |= {f"paper_{k}": p.get(k, math.nan) for k in ("IAE", "ITAE", "ISE")}
        rows.append(row)
    return rows


def _cell(v: Any) -> Any:
    if isinstance(v, list):
        return " < ".join(v)
    if isinstance(v, tuple):  # (names, relations): a ranking with ties
        names, rels = v
        return "".join((f" {r} " if i else "") + n for i, (n, r) in enumerate(zip(names, rels, strict=True)))
    return repr(float(v)) if isinstance(v, float) else v


def _write_csv(path: Path, columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        w.writerow([_cell(row.get(c, "")) for c in columns])
    atomic_write_text(path, buf.getvalue())


def write_table_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Write table rows as CSV (:data:`TABLE_COLUMNS`) with full float precision (``repr``)."""
    _write_csv(path, TABLE_COLUMNS, rows)


def first_text(runs: Mapping[str, Run], case: str, metric: str, envelopes: Envelopes | None) -> str:
    """Is APID-TOSMC first by ``metric``? ``"yes"`` (better than each other), ``"tie"`` (no other is better,
    one at least ties) or ``"no"``, through :mod:`hosmc.stats` (:mod:`hosmc.paper.compare`)."""
    if PROPOSED not in runs or not runs[PROPOSED].ok:
        return "no"
    res = [outcome(runs, case, PROPOSED, o, metric, envelopes) for o in runs if o != PROPOSED]
    return "yes" if all(r == "better" for r in res) else "no" if "worse" in res else "tie"


def sensitivity_rows(
    base: Mapping[str, tuple[Scenario, Mapping[str, Run]]],
    variants: Mapping[str, Mapping[str, tuple[Scenario, Mapping[str, Run]]]],
    envelopes: Envelopes | None = None,
) -> list[dict[str, Any]]:
    """One row per (scenario, variant): statuses, :data:`SENSITIVITY_METRICS` and the rankings.

    Rankings go through :mod:`hosmc.stats` with ``envelopes[case]`` (``case`` the base key or the variant's
    name): ``rank_<m>`` the names best first, ``rel_<m>`` their relations (``"<"`` or ``"≈"``, a tie),
    ``first_IAE`` whether APID-TOSMC is first by IAE (:func:`first_text`). Each row also holds its runs under
    ``"runs"`` (for the report; not written to CSV).
    """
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
                row |= {f"{m}_{n}": r.metrics[m] for m in SENSITIVITY_METRICS}
            case = key if vname == "base" else vname
            for m in SENSITIVITY_METRICS:
                order = ranked(vr, case, m, envelopes)
                row[f"rank_{m}"] = [n for n, _ in order]
                row[f"rel_{m}"] = relations_text(order)
            row["first_IAE"] = first_text(vr, case, "IAE", envelopes)
            row["runs"] = vr
            out.append(row)
    return out


def sensitivity_columns(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The CSV columns of the sensitivity table (per controller: status, t_fail, each metric)."""
    names = list(dict.fromkeys(n for r in rows for n in r["runs"]))
    cols = ["scenario", "variant", "source"]
    for n in names:
        cols += [f"status_{n}", f"t_fail_{n}", *(f"{m}_{n}" for m in SENSITIVITY_METRICS)]
    return cols + [f"rank_{m}" for m in SENSITIVITY_METRICS] + ["first_IAE"]


def write_sensitivity_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Write the sensitivity rows as CSV; a ranking is written ``a < b ≈ c`` (``≈`` a tie)."""
    rows = [
        {**r, **{f"rank_{m}": (r[f"rank_{m}"], r[f"rel_{m}"]) for m in SENSITIVITY_METRICS if f"rel_{m}" in r}}
        for r in rows
    ]
    _write_csv(path, sensitivity_columns(rows), rows)
