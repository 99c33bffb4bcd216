"""The claims of docs/tuning_guide.md, checked by simulation on the DC motor: the time-scaling rule of
APID-TOSMC's parameters (``APIDTOSMC.time_scaled``), the invariance to the input gain, the switching gain
against the bound of the uncertainty, and which motor references the 2 A limit allows."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import hosmc
from hosmc.motor import MotorParams, motor_F, motor_G
from hosmc.resources import scenario_dir
from hosmc.scenario_io import load
from hosmc.signals import smooth_step
from hosmc.validation import ParameterError

MOTOR = scenario_dir() / "motor"
GUIDE = load(MOTOR / "step_guide.toml").controllers["apid_tosmc"]  # the guide's gains


def _motor_run(ctrl: hosmc.APIDTOSMC, c: float = 1.0, g: float = 1.0) -> hosmc.SimResult:
    """The guide's step on a motor ``c`` times faster (``J/c^2, b/c, omega_c c``) with ``K_t`` times ``g``
    and the limit over ``g``; the true J and b 30 % above the controller's model."""
    nom = MotorParams()
    nom = dataclasses.replace(nom, J=nom.J / c**2, b=nom.b / c, K_t=nom.K_t * g, omega_c=nom.omega_c * c)
    true = dataclasses.replace(nom, J=nom.J * 1.3, b=nom.b * 1.3)
    return hosmc.simulate(
        hosmc.dc_motor(true, nominal=nom), ctrl, x0=(0.0, 0.0), T=6.0 / c, Ts=1e-3 / c,
        reference=smooth_step(1.0, rise=3.0 / c), actuator=hosmc.Actuator(u_max=2.0 / g),
    )  # fmt: skip


@pytest.mark.parametrize("c", [3.0, 0.5])
def test_time_scaled_gains_give_the_same_loop_on_a_faster_or_slower_plant(c: float) -> None:
    for ctrl in (hosmc.APIDTOSMC(), GUIDE):  # the paper's (sign switching, saturated) and the guide's
        ref = _motor_run(ctrl)
        scaled = _motor_run(ctrl.time_scaled(c), c=c)
        assert ref.ok and scaled.ok and len(ref.t) == len(scaled.t)
        scale = np.abs(ref["e"]).max()
        plain = _motor_run(ctrl, c=c)
        d_scaled, d_plain = np.abs(scaled["e"] - ref["e"]).max(), np.abs(plain["e"] - ref["e"]).max()
        print(f"\nc = {c}: max |e difference| / max |e| = {d_scaled / scale:.3g} scaled, {d_plain / scale:.3g} not")
        assert np.abs(scaled["e"] - ref["e"]).max() <= 1e-8 * scale  # sample for sample, to rounding
        assert np.abs(scaled["u"] - ref["u"]).max() <= 1e-8 * np.abs(ref["u"]).max()
        # ... and the rule is needed: the unscaled gains on the scaled plant give another loop
        assert np.abs(plain["e"] - ref["e"]).max() > 0.1 * scale


def test_the_input_gain_scales_only_the_control() -> None:
    ref = _motor_run(GUIDE)
    other = _motor_run(GUIDE, g=4.0)  # K_t x 4, limit / 4: the same gains
    assert np.abs(other["e"] - ref["e"]).max() <= 1e-12 * np.abs(ref["e"]).max()
    assert np.abs(4.0 * other["u"] - ref["u"]).max() <= 1e-12 * np.abs(ref["u"]).max()


def test_time_scaled_checks_its_factor() -> None:
    with pytest.raises(ParameterError, match="'c' must be > 0"):
        hosmc.APIDTOSMC().time_scaled(0.0)


def _run(overrides: dict) -> tuple:
    sc = load(MOTOR / "step_guide.toml", overrides=overrides)
    res = sc.run("apid_tosmc")
    return sc, res, hosmc.metrics.evaluate(res, sc.metrics)


def test_switching_gain_must_exceed_the_bound_of_the_uncertainty() -> None:
    # J 30 % below, b and tau_c 30 % above the controller's model; mu = (F - F_n) + (G - G_n) u [rad/s^2]
    off = {"plant.true.J": 0.007, "plant.true.b": 0.13, "plant.true.tau_c": 0.0065}
    sc, res, m = _run(off)
    pt, pn = sc.plant.params, sc.plant.nominal
    v, u = res["x_dot"], res["u_applied"]
    mu = [motor_F(0, 0, a, pt) - motor_F(0, 0, a, pn) + (motor_G(0, 0, a, pt) - motor_G(0, 0, a, pn)) * b
          for a, b in zip(v, u, strict=True)]  # fmt: skip
    sup_mu = max(abs(x) for x in mu)
    k_d_hat = res["ctrl.k_d_hat"]
    s_dd = np.abs(res["ctrl.s_ddot"]).max()
    print(f"\nsup|mu| = {sup_mu:.3g} rad/s^2, max k_d_hat = {k_d_hat.max():.4g}, max |s''| = {s_dd:.3g}; "
          f"k3 = 2.5: max |e| after the move {m['peak_after_event']:.3g} rad")  # fmt: skip
    assert 1.0 < k_d_hat.max() * sup_mu < 2.5  # the bound lies between the two k3 below
    assert m["peak_after_event"] < 1e-4 and m["saturated_share"] == 0.0  # k3 = 2.5 > k_d_hat sup|mu|
    _, _, low = _run(off | {"controllers.apid_tosmc.k3": 1.0})  # k3 = 1 < k_d_hat sup|mu|
    print(f"k3 = 1: max |e| after the move {low['peak_after_event']:.3g} rad, saturated {low['saturated_share']:.3g}, "
          f"max |u| {low['u_max']:.3g} A")  # fmt: skip
    assert low["peak_after_event"] > 0.1 and low["saturated_share"] > 0.1


def _feedforward_current(path: str, **true: float) -> float:
    """max |u_ff| [A] over the run, ``u_ff = (x_d'' - F(x_d')) / G`` on the file's true motor (scaled)."""
    sc = load(MOTOR / path)
    p = dataclasses.replace(sc.plant.params, **{k: getattr(sc.plant.params, k) * f for k, f in true.items()})
    ref = sc.reference.evaluate(np.arange(0.0, sc.T, 1e-3))
    return max(abs((a - motor_F(0, x, v, p)) / motor_G(0, x, v, p)) for x, v, a in ref)


def test_which_references_the_current_limit_allows() -> None:
    # the numbers of the files' comments and of the guide
    print("\nmax |u_ff| [A]: step", *(round(_feedforward_current(f), 3) for f in ("step.toml", "sine.toml")),
          "sine_feasible", round(_feedforward_current("sine_feasible.toml"), 3))  # fmt: skip
    assert _feedforward_current("step.toml") == pytest.approx(1.36, abs=0.005)
    assert _feedforward_current("step.toml", J=1.3, b=1.3, tau_c=1.3) == pytest.approx(1.77, abs=0.005)
    assert _feedforward_current("sine.toml") == pytest.approx(2.14, abs=0.005)  # beyond the 2 A limit
    assert _feedforward_current("sine_feasible.toml") == pytest.approx(1.62, abs=0.005)
