"""The paper's figures (:data:`hosmc.paper.data.FIGURES`), drawn from the base runs with :mod:`hosmc.plots`.

The paper's controller (APID-TOSMC) comes first in every figure: on top of the others in the time plots
and in the zoom of a control figure. A control figure has one panel per controller, each with its
commanded control as a min..max band, its applied control where an actuator changed it and the actuator's
limits (:func:`hosmc.plots.control_figure`), so that the bands of two switching laws never merge, and a zoom
on the event with every controller's samples.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from ..scenario import Scenario
from .data import BASE_SCENARIOS, FIGURES, PROPOSED, FigureSpec
from .runs import Run

__all__ = ["make_figures", "paper_order", "GAIN_GUESS"]

#: Bin width of the min..max envelope of a control that switches at every sample [s].
ENVELOPE_S = 0.01
#: What the initial adaptive gains are (the paper gives none), added to the legend when a run uses the defaults.
GAIN_GUESS = "a GUESS (reconstruction §2.1.8)"


def paper_order(names: Sequence[str]) -> list[str]:
    """``names`` with the paper's controller first, the others in their order."""
    return sorted(names, key=lambda n: n != PROPOSED)


def _title(f: FigureSpec) -> str:
    titles = {b.key: b.title for b in BASE_SCENARIOS}
    return f"Paper Fig. {f.number}, {titles[f.scenario]}: {f.what}"


def make_figures(
    out: Path,
    base: Mapping[str, tuple[Scenario, Mapping[str, Run]]],
    formats: Sequence[str],
    tick: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write every figure of :data:`FIGURES` whose scenario ran into ``out``; return the paths written.

    ``tick(text)`` is called once per figure of a scenario that ran, also for one skipped (a gain figure
    without an APID-TOSMC run).
    """
    from .. import plots  # matplotlib only when figures are drawn

    written = []
    for f in FIGURES:
        if f.scenario not in base:
            continue
        sc, runs = base[f.scenario]
        names = paper_order([n for n in (f.controllers or sc.controllers) if n in runs and runs[n].result is not None])
        results = {n: runs[n].result for n in names}
        if f.kind == "control":
            ev = sc.metrics.event_time if sc.metrics.event_time is not None else 0.5 * sc.T
            w = (max(0.0, ev - 0.025 * sc.T / 10.0), min(sc.T, ev + 0.075 * sc.T / 10.0))
            fig, axes = plots.control_figure(results, envelope=ENVELOPE_S, zoom=w, height=2.9)
            ax = axes[0]
        else:
            if f.kind == "gain" and PROPOSED not in results:
                if tick is not None:
                    tick(f"{f.stem} (no {PROPOSED} run)")
                continue
            fig, (ax,) = plots.new_figure(1)
            if f.kind == "angle":
                plots.plot_angle(ax, results)
            elif f.kind == "error":
                plots.plot_error(ax, results)
            elif f.kind == "gain":
                res, gain = results[PROPOSED], f.gain or "k_p_hat"
                note = plots.initial_value_note(res, gain)
                plots.plot_gain(ax, res, gain, note=f"{note}, {GAIN_GUESS}" if note.startswith("the default") else note)
            ax.legend(fontsize=8, loc="best")
        ax.set_title(_title(f), fontsize=10)
        written += plots.save_figure(fig, out / f.stem, formats)
        if tick is not None:
            tick(f.stem)
    return written
