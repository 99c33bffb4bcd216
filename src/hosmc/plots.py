"""Plots of simulation results: every function draws on an ``ax`` it is given and returns the artists.

Nothing here opens a window or touches pyplot's global state: figures are built with
:class:`matplotlib.figure.Figure` on an Agg canvas, so the CLI and the reproduction write PNG/PDF files
from any process (headless CI included) and never call ``show()``.

Conventions: time on the x-axis in seconds; the plant's labels and units (``Plant.labels``,
``Plant.units``) on the y-axis; a controller whose ``RECONSTRUCTION`` is set is labelled
"(reconstruction)" in every legend; disturbance events are dotted vertical lines.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .results import SimResult
from .validation import ParameterError

__all__ = [
    "Event",
    "controller_label",
    "events_of",
    "axis_names",
    "mark_events",
    "plot_signal",
    "plot_angle",
    "plot_error",
    "plot_control",
    "plot_gain",
    "new_figure",
    "save_figure",
    "GAIN_UNITS",
    "GAIN_SYMBOL",
    "GREEK",
]

#: Display names of the plant quantities that have a conventional symbol.
GREEK = {"theta": "θ", "theta_dot": "θ'", "force": "force r"}

#: Units of the adaptive gains of the PID surface ``P = k_d e' + k_p e + k_i z_I``, taking ``k_d``
#: dimensionless (the paper does not say; any common scale factor would do).
GAIN_UNITS = {"k_p_hat": "1/s", "k_i_hat": "1/s²", "k_d_hat": "dimensionless"}
#: Symbols of the adaptive gains in labels, tables and captions.
GAIN_SYMBOL = {"k_p_hat": "k̂_p", "k_i_hat": "k̂_i", "k_d_hat": "k̂_d"}
#: The control signals :func:`plot_control` draws, and how the axis names them.
_CONTROL_SIGNALS = {"u": "commanded", "u_applied": "applied"}

# One colour per controller, stable across figures (the paper's three, then the classics).
_COLOURS = {
    "apid_tosmc": "tab:red",
    "apid_sosmc": "tab:blue",
    "atosmc": "tab:green",
    "smc": "tab:purple",
    "super_twisting": "tab:orange",
}


@dataclass(frozen=True)
class Event:
    """A disturbance event to mark on time plots: its time [s] and a legend text."""

    t: float
    text: str


def controller_label(result_or_params: Any) -> str:
    """Legend label of a controller: its ``LABEL``, plus "(reconstruction)" when it is one.

    Parameters
    ----------
    result_or_params : SimResult or ControllerParams
        A run (its ``setup.controller`` is used) or controller parameters.
    """
    c = result_or_params.setup.controller if isinstance(result_or_params, SimResult) else result_or_params
    return f"{c.LABEL} (reconstruction)" if c.RECONSTRUCTION else c.LABEL


def _name_of(res: SimResult) -> str:
    return res.setup.controller.NAME if res.setup is not None else ""


def events_of(res: SimResult) -> list[Event]:
    """The pulses of a run's disturbances (input channel and acceleration channel) as :class:`Event` s."""
    s = res.setup
    if s is None:
        return []
    u_unit = s.plant.units[2] or "input units"
    x_unit = s.plant.units[0]
    acc_unit = f"{x_unit}/s²" if x_unit else "x-units/s²"
    out = []
    for sig, unit, where in ((s.d_u, u_unit, "input"), (s.rho, acc_unit, "x''")):
        for p in sig.pulses:
            out.append(
                Event(p.start, f"{p.magnitude:g} {unit} pulse on {where}, t = {p.start:g} s ({p.duration * 1e3:g} ms)")
            )
    return out


def axis_names(res: SimResult) -> tuple[str, str, str, str, str]:
    """``(x name, x unit, u name, u unit, x_dot unit)`` of a run's plant, for axis labels."""
    pl = res.setup.plant if res.setup is not None else None
    labels = pl.labels if pl is not None else ("x", "x_dot", "u")
    units = pl.units if pl is not None else ("", "", "")
    return (
        GREEK.get(labels[0], labels[0]),
        units[0] or "x-units",
        GREEK.get(labels[2], labels[2]),
        units[2] or "input units",
        units[1] or "x-units/s",
    )


def mark_events(ax: Axes, events: Iterable[Event], *, label: bool = True) -> list[Line2D]:
    """Dotted vertical lines at the events; the first one carries the legend text when ``label``."""
    out = []
    for i, ev in enumerate(events):
        out.append(
            ax.axvline(ev.t, color="0.3", linestyle=":", linewidth=1.2, label=ev.text if (label and i == 0) else None)
        )
    return out


def plot_signal(
    ax: Axes,
    results: Mapping[str, SimResult],
    signal: str,
    *,
    window: tuple[float, float] | None = None,
    drawstyle: str = "default",
    linewidth: float = 1.2,
) -> list[Line2D]:
    """One line per run of ``signal`` against time.

    Parameters
    ----------
    ax : Axes
        Where to draw.
    results : mapping of str to SimResult
        Runs by controller name. The first one is drawn on top with the given width and the others below
        it twice as wide, so that runs which nearly coincide (APID-TOSMC and APID-SOSMC) stay visible as a
        thin line inside a wider one.
    signal : str
        A signal name of :class:`SimResult` (``"x"``, ``"e"``, ``"u"``, ``"ctrl.k_p_hat"`` ...).
    window : (float, float), optional
        Time window [s] to draw; default the whole run.
    drawstyle : str
        ``"steps-post"`` for zero-order-hold signals such as the control.
    linewidth : float
        Line width [pt].

    Returns
    -------
    list of Line2D
    """
    lines = []
    for i, (name, res) in enumerate(results.items()):
        t = res.t
        y = res[signal]
        if window is not None:
            k = (t >= window[0]) & (t <= window[1])
            t, y = t[k], y[k]
        label = controller_label(res)
        if not res.ok:
            label += f" [{res.status} at {res.t_fail:.3g} s]"
        (line,) = ax.plot(
            t,
            y,
            label=label,
            color=_COLOURS.get(name),
            drawstyle=drawstyle,
            linewidth=linewidth if i == 0 else 2.0 * linewidth,
            zorder=3.0 - 0.01 * i,
        )
        lines.append(line)
    ax.set_xlabel("time t [s]")
    ax.grid(True, alpha=0.3)
    return lines


def plot_angle(ax: Axes, results: Mapping[str, SimResult], *, reference: bool = True) -> list[Artist]:
    """Plant output ``x(t)`` of each run, the reference ``x_d(t)`` dashed, and the disturbance events."""
    first = next(iter(results.values()))
    xn, xu, *_ = axis_names(first)
    arts: list[Artist] = list(plot_signal(ax, results, "x"))
    if reference:
        (ref,) = ax.plot(first.t, first["x_d"], color="black", linestyle="--", linewidth=1.0, label=f"reference {xn}_d")
        arts.append(ref)
    arts += mark_events(ax, events_of(first))
    ax.set_ylabel(f"{xn} [{xu}]")
    return arts


def plot_error(ax: Axes, results: Mapping[str, SimResult]) -> list[Artist]:
    """Tracking error ``e = x - x_d`` of each run, and the disturbance events."""
    first = next(iter(results.values()))
    xn, xu, *_ = axis_names(first)
    arts: list[Artist] = list(plot_signal(ax, results, "e"))
    arts.append(ax.axhline(0.0, color="black", linewidth=0.6))
    arts += mark_events(ax, events_of(first))
    ax.set_ylabel(f"error e = {xn} − {xn}_d [{xu}]")
    return arts


def plot_control(
    ax: Axes,
    results: Mapping[str, SimResult],
    *,
    window: tuple[float, float] | None = None,
    envelope: float | None = None,
    signal: str = "u",
) -> list[Artist]:
    """The control of each run, commanded ``u(t)`` or applied ``u_applied(t)``, and the events.

    Parameters
    ----------
    ax : Axes
        Where to draw.
    results : mapping of str to SimResult
        Runs by controller name.
    window : (float, float), optional
        Time window [s]; default the whole run.
    envelope : float, optional
        Bin width [s]. When given, each run is drawn as the band between the minimum and maximum of ``u``
        over consecutive bins of this width (edges drawn as lines). A control that switches at every
        sample (the sign term) is otherwise a solid block of ink that hides the other runs. When None the
        samples are drawn as held steps (zero-order hold), which is what the plant receives.
    signal : {"u", "u_applied"}
        The controller's output (commanded) or what the actuator delivered (applied: after saturation,
        rate limit and faults). The y-axis label says which.

    Returns
    -------
    list of Artist
    """
    if signal not in _CONTROL_SIGNALS:
        raise ParameterError("plot_control", "signal", f"be one of {', '.join(map(repr, _CONTROL_SIGNALS))}", signal)
    first = next(iter(results.values()))
    _, _, un, uu, _ = axis_names(first)
    arts: list[Artist] = []
    if envelope is None:
        arts += plot_signal(ax, results, signal, window=window, drawstyle="steps-post", linewidth=0.8)
    else:
        for name, res in results.items():
            t, u = res.t, res[signal]
            if window is not None:
                k = (t >= window[0]) & (t <= window[1])
                t, u = t[k], u[k]
            n = max(1, round(envelope / float(res.setup.Ts))) if res.setup is not None else 10
            m = len(u) // n
            if m == 0:
                continue
            tb = t[: m * n].reshape(m, n)[:, 0]
            ub = u[: m * n].reshape(m, n)
            colour = _COLOURS.get(name)
            label = controller_label(res)
            if not res.ok:
                label += f" [{res.status} at {res.t_fail:.3g} s]"
            lo, hi = ub.min(axis=1), ub.max(axis=1)
            arts.append(ax.fill_between(tb, lo, hi, step="post", color=colour, alpha=0.2, linewidth=0))
            (line,) = ax.plot(
                tb,
                hi,
                drawstyle="steps-post",
                color=colour,
                linewidth=0.9,
                label=f"{label}: min..max per {envelope * 1e3:g} ms",
            )
            arts.append(line)
            arts += ax.plot(tb, lo, drawstyle="steps-post", color=colour, linewidth=0.9)
        ax.set_xlabel("time t [s]")
        ax.grid(True, alpha=0.3)
    evs = [ev for ev in events_of(first) if window is None or window[0] <= ev.t <= window[1]]
    arts += mark_events(ax, evs)
    ax.set_ylabel(f"{_CONTROL_SIGNALS[signal]} control {un} [{uu}]")
    return arts


def plot_gain(ax: Axes, res: SimResult, gain: str) -> list[Artist]:
    """An adaptive gain ``ctrl.<gain>`` of one run over time, with its initial value dotted.

    Parameters
    ----------
    ax : Axes
        Where to draw.
    res : SimResult
        A run of a controller that reports the gain (APID-TOSMC, APID-SOSMC).
    gain : str
        ``"k_p_hat"``, ``"k_i_hat"`` or ``"k_d_hat"``.
    """
    y = res[f"ctrl.{gain}"]
    sym = GAIN_SYMBOL.get(gain, gain)
    arts: list[Artist] = list(plot_signal(ax, {_name_of(res): res}, f"ctrl.{gain}"))
    arts.append(ax.axhline(y[0], color="0.5", linestyle="--", linewidth=0.8, label=f"initial value {y[0]:g} (GUESS)"))
    arts += mark_events(ax, events_of(res))
    # the gains move by a few percent: an offset axis ("+1e1") would hide the actual values
    ax.ticklabel_format(axis="y", useOffset=False)
    ax.set_ylabel(f"{sym} [{GAIN_UNITS.get(gain, '')}]")
    return arts


def new_figure(nrows: int = 1, *, height: float = 3.8, width: float = 7.5) -> tuple[Figure, list[Axes]]:
    """A figure on an Agg canvas (no pyplot) with ``nrows`` stacked axes."""
    fig = Figure(figsize=(width, height * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, 1, squeeze=False)[:, 0]
    return fig, list(axes)


def save_figure(
    fig: Figure, stem: str | os.PathLike[str], formats: Sequence[str] = ("png", "pdf"), dpi: int = 130
) -> list[Path]:
    """Write ``stem.<fmt>`` for each format; return the paths written.

    The format is appended to the whole stem, so a stem with a dot (``out/run_Ts0.001``) keeps it.
    """
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for fmt in formats:
        p = stem.with_name(f"{stem.name}.{fmt}")
        fig.savefig(p, dpi=dpi)
        out.append(p)
    return out
