"""``best.toml``: the best parameters of a tuning run as a scenario for ``hosmc run`` (written with tomli-w)."""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any

from ..scenario import load_document
from .tune_spec import ESTIMATOR_PREFIX, TuneSpec, channel_values, with_values

__all__ = ["best_toml"]


def best_toml(spec: TuneSpec, best: dict[str, float], out: Path, set_table: dict[str, Any]) -> str:
    """The text of ``best.toml``: the study's base scenario, its ``[set]`` table, the tuned parameters."""
    base = Path(spec.root) / spec.train.base
    try:
        rel = os.path.relpath(base.resolve(), out.resolve())
    except ValueError:  # another drive (Windows)
        rel = str(base.resolve())
    doc = copy.deepcopy(set_table)
    doc.setdefault("scenario", {})
    doc["scenario"]["name"] = f"{spec.train.name}_tuned"
    doc["scenario"]["description"] = (
        f"{spec.train.name}: {spec.controller} with the parameters tuned by hosmc tune (budget {spec.budget}, "
        f"seed {spec.seed})"
    )
    # the base scenario's controllers, with the tuned one (a [controllers.NAME] table needs NAME listed)
    listed = list(load_document(base).get("scenario", {}).get("controllers", []))
    if spec.controller not in listed:
        doc["scenario"]["controllers"] = [*listed, spec.controller]
    sc = spec.train.scenario(0)
    vector = sc.is_vector
    laws = tuple(sc.laws[spec.controller]) if vector else (sc.controllers[spec.controller],)
    tuned = with_values(laws, best)
    # each tuned field as one value, or (a plant with several axes) an array of one per channel where they differ
    fields = dict.fromkeys(k.split(".")[0] for k in best if not k.startswith(ESTIMATOR_PREFIX))
    own: dict[str, Any] = {}
    for f in fields:
        vals = [float(getattr(law, f)) for law in tuned]
        own[f] = vals[0] if len(set(vals)) == 1 else vals
    doc.setdefault("controllers", {}).setdefault(spec.controller, {}).update(own)
    _write_estimator(doc, spec, best, len(sc.estimator) if vector else 1)
    import tomli_w

    head = [
        f"# The best parameters of {spec.controller} found by 'hosmc tune {spec.source}' (hash {spec.hash[:16]}).",
        '# Run it: hosmc run best.toml; or start a scenario of your own from it with base = "<path to this file>".',
    ]
    return "\n".join(head) + "\n" + tomli_w.dumps({"base": rel, **doc})


def _write_estimator(doc: dict[str, Any], spec: TuneSpec, best: dict[str, float], n: int) -> None:
    """The tuned estimator fields of ``best`` into ``doc`` (``best.toml``), which every controller of the scenario
    then runs with: into its ``[estimator]`` table where the study's scenario has one table for every channel and
    the channels' values agree, else as an array of ``n`` complete tables (an array replaces the base's), each
    the study's (base and ``[set]``) with its channel's values."""
    ests = channel_values(best, n, ESTIMATOR_PREFIX)
    if not any(ests):
        return
    given = spec.train.document.get("estimator", {})
    if isinstance(given, dict) and all(e == ests[0] for e in ests):
        table = doc.get("estimator")
        if not isinstance(table, dict):
            table = doc["estimator"] = {}
        table.update({k: float(v) for k, v in ests[0].items()})
        return
    rows = [copy.deepcopy(given) for _ in range(n)] if isinstance(given, dict) else copy.deepcopy(list(given))
    doc["estimator"] = [{**row, **{k: float(v) for k, v in e.items()}} for row, e in zip(rows, ests, strict=True)]
