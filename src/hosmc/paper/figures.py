"""The paper's figures (:data:`hosmc.paper.data.FIGURES`), drawn from the base runs with :mod:`hosmc.plots`.

A control figure shows the commanded control ``u``. When the applied control ``u_applied`` differs from
it in a run (an actuator limit or fault), the figure gets a third panel with the applied control, so a
saturated actuator is never hidden behind the commanded signal.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from ..scenario import Scenario
from .data import BASE_SCENARIOS, FIGURES, PROPOSED, FigureSpec
from .runs import Run

__all__ = ["make_figures", "applied_differs"]

#: Bin width of the min..max envelope of a control that switches at every sample [s].
ENVELOPE_S = 0.01


def applied_differs(runs: Mapping[str, Run], names: Sequence[str]) -> bool:
    """True when the applied control differs from the commanded one in a run in ``names``: the limiter acted
    (``saturated_share``), or a lag or a fault changed the applied control's peak or total variation."""
    def apart(a: float, b: float) -> bool:  # NaN (a window a failed run did not reach) says nothing
        return a == a and b == b and a != b

    m = [runs[n].metrics for n in names]
    return any(r["saturated_share"] > 0.0 or apart(r["u_applied_max"], r["u_max"]) or apart(r["TV_applied"], r["TV"])
               for r in m)  # fmt: skip


def _title(f: FigureSpec) -> str:
    titles = {b.key: b.title for b in BASE_SCENARIOS}
    return f"Paper Fig. {f.number}, {titles[f.scenario]}: {f.what}"


def make_figures(
    out: Path,
    base: Mapping[str, tuple[Scenario, Mapping[str, Run]]],
    formats: Sequence[str],
    tick: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write every figure of :data:`FIGURES` whose scenario ran into ``out``; return the paths written."""
    from .. import plots  # matplotlib only when figures are drawn

    written = []
    for f in FIGURES:
        if f.scenario not in base:
            continue
        sc, runs = base[f.scenario]
        names = [n for n in (f.controllers or sc.controllers) if n in runs and runs[n].result is not None]
        results = {n: runs[n].result for n in names}
        if f.kind == "control":
            applied = applied_differs(runs, names)
            fig, axes = plots.new_figure(3 if applied else 2, height=3.4)
            ax, axz = axes[0], axes[1]
            # draw the smooth ATOSMC last so the switching bands do not hide it
            order = {n: results[n] for n in sorted(results, key=lambda n: -runs[n].metrics["TV"])}
            plots.plot_control(ax, order, envelope=ENVELOPE_S)
            ev = sc.metrics.event_time if sc.metrics.event_time is not None else 0.5 * sc.T
            w = (max(0.0, ev - 0.025 * sc.T / 10.0), min(sc.T, ev + 0.075 * sc.T / 10.0))
            plots.plot_control(axz, order, window=w)
            axz.set_title(f"zoom on t ∈ [{w[0]:.3g}, {w[1]:.3g}] s: the samples as held by the ZOH", fontsize=9)
            if applied:
                plots.plot_control(axes[2], order, envelope=ENVELOPE_S, signal="u_applied")
                axes[2].set_title("applied control (after the actuator)", fontsize=9)
            ax.legend(fontsize=7, loc="best")
        else:
            if f.kind == "gain" and PROPOSED not in results:
                continue
            fig, (ax,) = plots.new_figure(1)
            if f.kind == "angle":
                plots.plot_angle(ax, results)
            elif f.kind == "error":
                plots.plot_error(ax, results)
            elif f.kind == "gain":
                plots.plot_gain(ax, results[PROPOSED], f.gain or "k_p_hat")
            ax.legend(fontsize=8, loc="best")
        ax.set_title(_title(f), fontsize=10)
        written += plots.save_figure(fig, out / f.stem, formats)
        if tick is not None:
            tick(f.stem)
    return written
