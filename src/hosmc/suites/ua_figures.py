"""The underactuated suite's figures: the runs of each plant (:func:`hosmc.plots.vector_figure`: a panel per
axis, the error norm, the force of each law), the supervisor's switch times marked."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..plots import save_figure, vector_figure
from .ua_runs import Outcome

__all__ = ["FIGURES", "make_figures"]

#: Figure stem -> (scenario, outcome keys' controllers or None for all, title).
FIGURES: dict[str, tuple[str, Sequence[str] | None, str]] = {
    "ua_crane_nominal": ("crane_step", None, "Crane, step to 2 m (OpenSMC's gains)"),
    "ua_crane_disturbance": ("crane_step_disturbance", None, "Crane, step to 2 m, 5 sin(πt) N on the force"),
    "ua_cart_pole_offset": ("cart_pole_offset", None, "Cart-pole from x = 0.5 m, θ = 0.2 rad"),
    "ua_swing_up": ("cart_pole_swing_up", ("supervisor",), "Cart-pole: energy swing-up, then the LQR-surface law"),
    "ua_double_pendulum": ("double_pendulum_offset", None, "Double pendulum on a cart from 0.05 rad"),
}


def make_figures(out: Path, scs: Mapping[str, Any], res: Mapping[str, Outcome], formats: Sequence[str]) -> list[Path]:
    """Write every figure of :data:`FIGURES` whose runs were kept; the paths written."""
    from ..controllers.supervisor import switch_times

    files: list[Path] = []
    for stem, (sc, names, title) in FIGURES.items():
        names = list(scs[sc].controllers) if names is None else list(names)
        runs = {n: res[f"{sc}/{n}"].result for n in names if res[f"{sc}/{n}"].result is not None}
        if not runs:
            continue
        fig, axes = vector_figure(runs)
        fig.suptitle(title)
        for r in runs.values():
            if "ctrl.mode" in r.signals:
                for s in switch_times(r):
                    for ax in axes:
                        ax.axvline(s.t, color="k", linestyle=":", linewidth=1.0)
                axes[0].annotate("switch", (switch_times(r)[0].t, 0.0), xytext=(3, 3), textcoords="offset points",
                                 fontsize=8) if switch_times(r) else None  # fmt: skip
        files += save_figure(fig, out / stem, formats)
    return files
