"""Plots used by the reproduction and ``hosmc run``: file names, the commanded and applied control, the limits,
the stacking of the lines and the legends' provenance labels."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import hosmc
from hosmc import plots
from hosmc.realism import Actuator
from hosmc.validation import ParameterError


def test_save_figure_keeps_dots_in_the_stem(tmp_path: Path) -> None:
    fig, _ = plots.new_figure(1)
    a = plots.save_figure(fig, tmp_path / "run_Ts0.001", ("png",))
    b = plots.save_figure(fig, tmp_path / "run_Ts0.002", ("png",))
    assert [p.name for p in a + b] == ["run_Ts0.001.png", "run_Ts0.002.png"]
    assert all(p.is_file() for p in a + b)


def test_control_plot_shows_commanded_or_applied(oscillator, tmp_path: Path) -> None:
    plant = oscillator()
    res = hosmc.simulate(plant, hosmc.SMC(lam=2.0, K=5.0, k_s=1.0), x0=(1.0, 0.0), T=0.5, Ts=1e-3,
                         actuator=Actuator(u_max=0.5))  # fmt: skip
    assert abs(res["u"]).max() > 0.5 >= abs(res["u_applied"]).max()  # the actuator saturates
    fig, (ax1, ax2) = plots.new_figure(2)
    plots.plot_control(ax1, {"smc": res})
    plots.plot_control(ax2, {"smc": res}, signal="u_applied")
    assert ax1.get_ylabel().startswith("commanded control") and ax2.get_ylabel().startswith("applied control")
    (l1,), (l2,) = ax1.get_lines()[:1], ax2.get_lines()[:1]
    assert max(abs(l1.get_ydata())) == abs(res["u"]).max()
    assert max(abs(l2.get_ydata())) == abs(res["u_applied"]).max()
    with pytest.raises(ParameterError, match="signal"):
        plots.plot_control(ax1, {"smc": res}, signal="x")


# -- plots of any plant: names, applied control and limits, stacking, provenance ---------------------------------


def _maglev_like(oscillator) -> hosmc.Plant:
    """The oscillator relabelled as a levitated ball: its output is a gap, its input a current."""
    p = oscillator()
    return hosmc.Plant("gap_demo", p.F, p.G, p.params, nominal=p.nominal, labels=("gap", "gap_dot", "current"),
                       units=("m", "m/s", "A"))  # fmt: skip


def test_run_plots_are_named_by_the_plants_labels(oscillator, tmp_path: Path) -> None:
    from hosmc import cli

    res = hosmc.simulate(_maglev_like(oscillator), hosmc.SMC(lam=2.0, K=5.0, k_s=1.0), x0=(1.0, 0.0), T=0.2,
                         Ts=1e-3)  # fmt: skip
    cli._run_plots(tmp_path, {"smc": res}, ("png",))
    assert {p.name for p in tmp_path.iterdir()} == {"gap.png", "error.png", "control.png"}
    assert plots.file_stem("x [m]") == "x__m_" and plots.file_stem("../") == "___" and plots.file_stem("") == "x"


def test_control_panels_show_commanded_applied_and_limits(oscillator) -> None:
    """A saturated run: its panel has the commanded and the applied control and both limits, applied on top."""
    plant = _maglev_like(oscillator)
    kw = dict(x0=(1.0, 0.0), T=0.5, Ts=1e-3, actuator=Actuator(u_max=0.5))
    results = {"smc": hosmc.simulate(plant, hosmc.SMC(lam=2.0, K=5.0, k_s=1.0), **kw),
               "super_twisting": hosmc.simulate(plant, "super_twisting", **kw)}  # fmt: skip
    fig, axes = plots.control_figure(results)
    assert len(axes) == 2  # one panel per run: the bands of two runs never share one
    for ax, res in zip(axes, results.values(), strict=True):
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        label = plots.controller_label(res)
        cmd, app = lines[f"{label} commanded"], lines[f"{label} applied"]
        assert np.array_equal(cmd.get_ydata(), res["u"]) and np.array_equal(app.get_ydata(), res["u_applied"])
        limit_lines = [ln for ln in ax.get_lines() if ln.get_label() == "actuator limits [-0.5, 0.5] A"]
        (lim,) = limit_lines
        ys = sorted(ln.get_ydata()[0] for ln in ax.get_lines() if ln.get_color() == lim.get_color())
        assert ys == [-0.5, 0.5]
        assert cmd.get_zorder() < lim.get_zorder() < app.get_zorder()  # the applied control runs along the limit
        assert ax.get_ylabel() == "control current [A]"
    # a run the actuator never changes has no applied line
    free = {"smc": hosmc.simulate(plant, hosmc.SMC(lam=2.0, K=5.0, k_s=1.0), x0=(1.0, 0.0), T=0.5, Ts=1e-3)}
    _, (ax,) = plots.control_figure(free)
    assert [ln.get_label() for ln in ax.get_lines()] == ["SMC"]
    assert ax.get_ylabel() == "commanded control current [A]"


def test_envelope_panel_draws_the_applied_band_and_limits(oscillator) -> None:
    plant = _maglev_like(oscillator)
    res = hosmc.simulate(plant, hosmc.SMC(lam=2.0, K=5.0, k_s=1.0), x0=(1.0, 0.0), T=0.5, Ts=1e-3,
                         actuator=Actuator(u_max=0.5))  # fmt: skip
    fig, (ax,) = plots.control_figure({"smc": res}, envelope=0.01)
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert "SMC commanded, min..max per 10 ms" in labels and "SMC applied, min..max per 10 ms" in labels
    (hi,) = [ln for ln in ax.get_lines() if ln.get_label() == "SMC applied, min..max per 10 ms"]
    assert max(hi.get_ydata()) == pytest.approx(0.5)  # the applied band stays inside the limits
    assert "actuator limits [-0.5, 0.5] A" in labels


def test_thin_lines_are_drawn_over_thick_ones_and_the_reference_over_all(oscillator) -> None:
    plant = oscillator()
    kw = dict(x0=(1.0, 0.0), T=0.2, Ts=1e-3, reference=hosmc.signals.sine(0.1, 1.0))
    names = ["apid_tosmc", "smc", "super_twisting", "apid_sosmc"]
    results = {n: hosmc.simulate(plant, n, **kw) for n in names}
    fig, (ax,) = plots.new_figure(1)
    plots.plot_angle(ax, results)
    runs = [ln for ln in ax.get_lines() if not ln.get_label().startswith("reference")]
    (ref,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("reference")]
    assert [ln.get_label() for ln in runs[:4]] == [plots.controller_label(results[n]) for n in names]
    for a in runs[:4]:
        for b in runs[:4]:
            if a.get_linewidth() < b.get_linewidth():
                assert a.get_zorder() > b.get_zorder(), (a.get_label(), b.get_label())
        assert ref.get_zorder() > a.get_zorder()  # the dashed reference is never hidden under a curve
    assert runs[0].get_zorder() == max(r.get_zorder() for r in runs[:4])  # the first run is on top
    assert len({ln.get_color() for ln in runs[:4]}) == 4


def test_paper_figures_put_the_papers_controller_first() -> None:
    from hosmc.paper.figures import paper_order

    assert paper_order(["atosmc", "apid_sosmc", "apid_tosmc"]) == ["apid_tosmc", "atosmc", "apid_sosmc"]
    assert paper_order(["smc", "atosmc"]) == ["smc", "atosmc"]


def test_initial_gain_labels_say_where_the_value_comes_from(oscillator, tmp_path: Path) -> None:
    from hosmc.scenario_io import load

    plant = oscillator()
    kw = dict(x0=(0.1, 0.0), T=0.05, Ts=1e-3)
    default = hosmc.simulate(plant, hosmc.APIDTOSMC(), **kw)
    mine = hosmc.simulate(plant, hosmc.APIDTOSMC(k_p_hat0=12.5), **kw)
    assert plots.initial_value_note(default, "k_p_hat") == "the default k_p_hat0 of APID-TOSMC"
    assert plots.initial_value_note(mine, "k_p_hat") == "k_p_hat0 set by the caller"
    fig, (ax,) = plots.new_figure(1)
    plots.plot_gain(ax, mine, "k_p_hat")
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert "initial value 12.5: k_p_hat0 set by the caller" in labels
    assert not any("GUESS" in x for x in labels)  # a value the user chose is nobody's guess
    # a tuned scenario (as hosmc tune's best.toml writes it) sets the initial gain
    tuned = tmp_path / "best.toml"
    setpoint = Path(__file__).resolve().parents[1] / "scenarios" / "setpoint.toml"
    tuned.write_text(f'base = "{setpoint.as_posix()}"\n[scenario]\nname = "setpoint_tuned"\n'
                     "[controllers.apid_tosmc]\nk_p_hat0 = 14.25\n")  # fmt: skip
    sc = load(tuned, horizon=0.05)
    res = sc.run("apid_tosmc")
    assert plots.initial_value_note(res, "k_p_hat") == "k_p_hat0 set by scenario 'setpoint_tuned'"
    assert plots.initial_value_note(res, "k_i_hat") == "the default k_i_hat0 of APID-TOSMC"
