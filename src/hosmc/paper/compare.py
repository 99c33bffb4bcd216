"""Comparisons of the reproduction's runs, every one through :mod:`hosmc.stats` with the measured envelopes.

One run per controller and case (the paper's tables): a comparison is :func:`hosmc.stats.compare_single`
with each value's numerical sensitivity (:func:`hosmc.paper.envelope.spread`), so a margin inside the
envelope is a tie. A run that failed (or a metric it did not record) is never compared by value: a run
that reached its horizon beats one that did not, and two failed runs tie.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from ..stats import Verdict, compare_single, ordering
from .envelope import Envelopes, spread
from .runs import Run

__all__ = ["comparable", "versus", "outcome", "beats", "ranked", "relations_text"]


def comparable(r: Run | None, metric: str) -> bool:
    """True when ``r`` reached its horizon and recorded ``metric``."""
    return r is not None and r.ok and math.isfinite(r.metrics.get(metric, math.nan))


def versus(
    runs: Mapping[str, Run], case: str, a: str, b: str, metric: str, envelopes: Envelopes | None,
    *, lower_is_better: bool = True, values: Mapping[str, float] | None = None,
) -> Verdict | None:  # fmt: skip
    """``a`` against ``b`` on ``metric`` of ``case``; None unless both are :func:`comparable`.

    ``values`` replaces the runs' metrics (a derived quantity such as ``max_deviation``, whose envelope
    is measured under the same name).
    """
    if values is not None:
        va, vb = values.get(a, math.nan), values.get(b, math.nan)
        if not (runs[a].ok and runs[b].ok and math.isfinite(va) and math.isfinite(vb)):
            return None
    else:
        if not (comparable(runs.get(a), metric) and comparable(runs.get(b), metric)):
            return None
        va, vb = runs[a].metrics[metric], runs[b].metrics[metric]
    return compare_single(
        va, vb, spread(envelopes, case, a, metric), spread(envelopes, case, b, metric), lower_is_better=lower_is_better
    )


def outcome(
    runs: Mapping[str, Run], case: str, a: str, b: str, metric: str, envelopes: Envelopes | None,
    *, lower_is_better: bool = True, values: Mapping[str, float] | None = None,
) -> str:  # fmt: skip
    """``"better"``, ``"worse"`` or ``"tie"`` for ``a`` against ``b``, failed runs included (see the module)."""
    v = versus(runs, case, a, b, metric, envelopes, lower_is_better=lower_is_better, values=values)
    if v is not None:
        return v.outcome

    def has(n: str) -> bool:
        if values is not None:
            return runs[n].ok and math.isfinite(values.get(n, math.nan))
        return comparable(runs.get(n), metric)

    ha, hb = has(a), has(b)
    return "better" if ha and not hb else "worse" if hb and not ha else "tie"


def beats(
    runs: Mapping[str, Run], case: str, a: str, others: list[str], metric: str, envelopes: Envelopes | None,
    *, lower_is_better: bool = True, values: Mapping[str, float] | None = None,
) -> bool:  # fmt: skip
    """True when ``a`` is better than every one of ``others`` (a tie is not better)."""
    return all(
        outcome(runs, case, a, o, metric, envelopes, lower_is_better=lower_is_better, values=values) == "better"
        for o in others
    )


def ranked(runs: Mapping[str, Run], case: str, metric: str, envelopes: Envelopes | None) -> list[tuple[str, str]]:
    """The controllers best first, each with ``"<"`` or ``"≈"`` to the one before (:func:`hosmc.stats.ordering`);
    runs that are not :func:`comparable` come last, in run order."""
    ok = {n: r.metrics[metric] for n, r in runs.items() if comparable(r, metric)}
    sens = {n: spread(envelopes, case, n, metric) for n in ok}
    order = ordering(ok, sens)
    bad = [n for n in runs if n not in ok]
    # a failed run comes after every one that finished; two failed runs are not ordered
    return order + [(n, ("<" if order else "") if i == 0 else "≈") for i, n in enumerate(bad)]


def relations_text(order: list[tuple[str, str]]) -> list[str]:
    """The relations of a :func:`ranked` list without the names (``["", "≈", "<"]``)."""
    return [rel for _, rel in order]
