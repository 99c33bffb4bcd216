"""Plots used by the reproduction and ``hosmc run``: file names and the commanded/applied control."""

from __future__ import annotations

from pathlib import Path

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
