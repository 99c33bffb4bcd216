"""The reproduction suites of ``hosmc reproduce --suite NAME``: each runs its experiments and writes its own
report, only under ``--out``.

* ``paper``: the reproduction of Elmogy, Sarhan and Elawady (CMC 2022), :func:`hosmc.paper.reproduce`;
* ``underactuated``: the crane, the cart-pole with its cart, the double pendulum on a cart, under the laws for
  fewer inputs than axes, :func:`hosmc.suites.underactuated.reproduce`.

Modules, each importing only those below it::

    underactuated   the pipeline of the underactuated suite: runs, tables, figures, REPORT.md
    ua_report       its Markdown: tables, verdicts, figures' captions
    ua_figures      its figures (hosmc.plots)
    ua_runs         runs with traces, their metrics and envelopes (batches)
    perturb         the rounding-level reruns of a run with several axes
    crane_metrics   OpenSMC's crane metrics and published table, restated once
"""

from __future__ import annotations

from ..validation import InputError

__all__ = ["SUITES", "DEFAULT_SUITE", "check_suite"]

#: The suites by name, each with a one-line description.
SUITES: dict[str, str] = {
    "paper": "the paper's reproduction (Elmogy et al., CMC 2022)",
    "underactuated": "crane, cart-pole with its cart, double pendulum on a cart: laws for fewer inputs than axes",
}
#: The suite ``hosmc reproduce`` runs without ``--suite``.
DEFAULT_SUITE = "paper"


def check_suite(name: str) -> str:
    """``name`` if it is a suite of :data:`SUITES`; otherwise :class:`hosmc.validation.InputError`."""
    if name not in SUITES:
        raise InputError(f"unknown suite '{name}'; valid: {', '.join(SUITES)}")
    return name
