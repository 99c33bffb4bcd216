"""The reproduction of Elmogy, Sarhan, Elawady (CMC 72(3), 2022, doi:10.32604/cmc.2022.025247).

One concept per module, in layers: a module imports only modules listed below it, and none imports
:mod:`hosmc.cli` (the command line imports this package, never the reverse)::

    pipeline      reproduce(out, ...): runs everything, writes only under ``out``
    regen         ``python -m hosmc.paper.regen``: the regression data of tests/data
    report        Markdown of the tables, claims, sensitivity, envelope, assumptions and history
    tuned         every controller tuned alike (hosmc.study.tune) for the fair comparison
    fair          every controller with its own (tuned) parameters on held-out draws: paired verdicts
    figures       the paper's Figs. 2-13 (hosmc.plots)
    assumptions   the readings of reconstruction §5, with the values used
    tables        Tables 1-2 and the sensitivity table as rows and CSV
    claims        each claim's verdict, rule and thresholds, decided from the runs, with its evidence
    compare       two runs compared through hosmc.stats with their envelopes; rankings with ties
    envelope      the numerical sensitivity of every metric: reruns perturbed at rounding level (batch)
    fmt           numbers, labels, metric names (from hosmc.metrics.METRIC_INFO), verdicts, Markdown tables
    runs          runs of a scenario with hosmc.metrics.evaluate; rankings; the no-force counterfactual
    evidence      typed records of what each claim measures (dataclasses), and their plain data for JSON
    data          the paper's citation, tables, experiments and figures; rule thresholds; history

Scenario files are read through :mod:`hosmc.scenario_io`.
"""

from __future__ import annotations

from .claims import Claim, decide_claims
from .data import BASE_SCENARIOS, CITATION, DOI, FIGURES, PAPER_TABLES, RULES, BaseScenario, FigureSpec
from .envelope import measure as measure_envelope
from .fair import PairedComparison, PairedSpec, compare_on_heldout, heldout_study, read_parameters, with_draws
from .pipeline import ReproduceResult, reproduce
from .runs import Run, ranking, run_scenario
from .tables import TABLE_COLUMNS, table_rows

__all__ = [
    "measure_envelope",
    "PairedComparison",
    "PairedSpec",
    "compare_on_heldout",
    "heldout_study",
    "read_parameters",
    "with_draws",
    "BASE_SCENARIOS",
    "CITATION",
    "DOI",
    "FIGURES",
    "PAPER_TABLES",
    "RULES",
    "BaseScenario",
    "FigureSpec",
    "Claim",
    "decide_claims",
    "ReproduceResult",
    "reproduce",
    "Run",
    "ranking",
    "run_scenario",
    "TABLE_COLUMNS",
    "table_rows",
]
