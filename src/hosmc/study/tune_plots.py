"""The plots of a tuning run: convergence, parameter importances and parallel coordinates."""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .tune_spec import TuneSpec

__all__: list[str] = []


def _plots(optuna: Any, spec: TuneSpec, study: Any, out: Path) -> list[Path]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    pdir = out / "plots"
    pdir.mkdir(exist_ok=True)
    trials = sorted((t for t in study.get_trials(deepcopy=False) if t.value is not None), key=lambda t: t.number)
    vals = np.array([t.value for t in trials])
    best = np.minimum.accumulate(vals)
    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.plot(np.arange(len(vals)), vals, ".", color="0.6", label="trial")
    ax.step(np.arange(len(vals)), best, where="post", color="C0", label="best so far")
    if len(vals) and vals.min() > 0 and vals.max() / vals.min() > 30:
        ax.set_yscale("log")
    ax.set_xlabel("evaluation (trial)")
    ax.set_ylabel("training cost")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(f"{spec.controller} on {spec.train.name}: convergence")
    p1 = pdir / "convergence.png"
    fig.savefig(p1, dpi=110)

    names = [p.name for p in spec.params]
    importances: dict[str, float] = {}
    if len(trials) >= 4 and len(names) > 1:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                importances = optuna.importance.get_param_importances(
                    study, evaluator=optuna.importance.PedAnovaImportanceEvaluator()
                )
        except (ValueError, RuntimeError, ImportError, ZeroDivisionError):
            importances = {}
    fig = Figure(figsize=(11.0, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(1, 2, width_ratios=(1, 2.2))
    if importances:
        ax1.barh(list(importances), list(importances.values()))
        ax1.invert_yaxis()
        ax1.set_xlabel("importance (PED-ANOVA)")
    else:
        ax1.text(0.5, 0.5, "too few trials for importances", ha="center", va="center", transform=ax1.transAxes)
    order = np.argsort(-vals)  # the best drawn last, on top
    ranks = np.empty(len(vals))
    ranks[np.argsort(vals)] = np.arange(len(vals))
    for i in order:
        t = trials[i]
        ys = []
        for p in spec.params:
            v = t.params[p.name]
            ys.append((math.log(v / p.low) / math.log(p.high / p.low)) if p.log else (v - p.low) / (p.high - p.low))
        ax2.plot(range(len(names)), ys, color=_color(ranks[i] / max(1, len(vals) - 1)), alpha=0.6, lw=1)
    ax2.set_xticks(range(len(names)), names, rotation=30)
    ax2.set_ylabel("position within the bounds (log scale where log)")
    ax2.set_title("parallel coordinates: dark = low cost")
    ax2.grid(alpha=0.3)
    p2 = pdir / "parameters.png"
    fig.savefig(p2, dpi=110)
    return [p1, p2]


def _color(x: float) -> tuple[float, float, float]:
    """Dark blue for the best (x = 0) to pale grey for the worst (x = 1)."""
    x = min(1.0, max(0.0, float(x)))
    return (0.1 + 0.75 * x, 0.2 + 0.65 * x, 0.5 + 0.35 * x)
