"""The estimator stage between the sensor and the controller: none, Levant's differentiator, finite difference."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import hosmc
from hosmc import scenario as scn
from hosmc.batch import run_batch
from hosmc.estimators.levant import differentiate
from hosmc.realism import Estimator
from hosmc.simulator import prepare, run_setup
from hosmc.validation import ParameterError


@dataclass(frozen=True)
class MassParams:
    m: float = 2.0


def free_mass() -> hosmc.Plant:
    return hosmc.Plant("free_mass", lambda t, x, xd, p: 0.0, lambda t, x, xd, p: 1.0 / p.m, MassParams())


PEND = hosmc.inverted_pendulum()
SETPOINT = {
    "x0": (math.pi / 8, 0.0), "T": 10.0, "Ts": 1e-3,
    "rho": hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),)), "d_u": hosmc.pulse(1000.0, 2.5),
}  # fmt: skip


def test_no_estimator_passes_the_measurement():
    r = hosmc.simulate(PEND, hosmc.SMC(), sensor=hosmc.Sensor(sigma_x=1e-3, delay=2), seed=3, **SETPOINT)
    assert np.array_equal(r["x_hat"], r["x_meas"]) and np.array_equal(r["x_dot_hat"], r["x_dot_meas"])


def test_levant_stage_is_the_differentiator_of_the_measured_x():
    """The stage gives at t_k the differentiator's estimates from the samples before t_k, started at the first
    measurement: exactly :func:`hosmc.estimators.levant.differentiate` of the recorded x_meas."""
    est = Estimator("levant", order=2, L=50.0)
    r = hosmc.simulate(free_mass(), hosmc.OpenLoop(u0=3.0), x0=(0.2, 0.0), T=2.0, Ts=1e-3, estimator=est)
    z = differentiate(r["x_meas"], 1e-3, order=2, L=50.0)
    assert np.array_equal(r["x_hat"], z[:, 0]) and np.array_equal(r["x_dot_hat"], z[:, 1])
    late = r.t > 1.0  # after the finite-time transient, x' = 1.5 t is tracked closely
    assert np.max(np.abs(r["x_dot_hat"][late] - r["x_dot"][late])) < 1e-3


def test_finite_difference_stage():
    r = hosmc.simulate(
        free_mass(), hosmc.OpenLoop(u0=3.0), x0=(0.2, 0.1), T=0.5, Ts=1e-3, estimator=Estimator("finite_difference")
    )
    assert r["x_dot_hat"][0] == 0.0
    np.testing.assert_array_equal(r["x_dot_hat"][1:], (r["x_meas"][1:] - r["x_meas"][:-1]) / 1e-3)


def test_the_controller_sees_the_estimates():
    """With output feedback the control differs from state feedback, and the closed loop still works: the
    super-twisting controller on the paper's setpoint case, its velocity from the differentiator alone."""
    full = hosmc.simulate(PEND, hosmc.SuperTwisting(), **SETPOINT)
    out = hosmc.simulate(PEND, hosmc.SuperTwisting(), estimator=Estimator("levant", order=2, L=1000.0), **SETPOINT)
    assert out.ok and not np.array_equal(full["u"], out["u"])
    assert hosmc.metrics.iae(out.t, out["e"]) == pytest.approx(hosmc.metrics.iae(full.t, full["e"]), rel=0.05)


def test_batch_runs_the_same_estimator_bit_for_bit():
    est = Estimator("levant", order=3, L=2000.0)
    setups = [prepare(PEND, c, estimator=est, **SETPOINT) for c in (hosmc.SuperTwisting(), hosmc.SMC())]
    setups.append(prepare(PEND, hosmc.SMC(), **SETPOINT))  # and one without, in the same batch
    batch = run_batch(setups, keep_traces=True, workers=1)
    for s, tr in zip(setups, batch.traces, strict=True):
        single = run_setup(s)
        for name in ("x", "x_hat", "x_dot_hat", "u"):
            assert np.array_equal(single[name], tr[name]), name


def test_the_levant_bound_has_no_default_in_python_or_export(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    """One rule (the Estimator's own) for the Python API, scenario files and export-c: L is plant-dependent."""
    from hosmc import cli

    with pytest.raises(ParameterError, match=r"Estimator parameter 'L' must be given with kind = 'levant'.*"
                       r"\|x\^\(3\)\|.*docs/estimators.md"):  # fmt: skip
        Estimator("levant")
    assert Estimator("levant", L=5000.0).L == 5000.0 and Estimator("finite_difference").L is None
    out = tmp_path / "c"
    args = ["export-c", "smc", "--out", str(out), "--plant", "--estimator", "--set", "estimator.kind=levant"]
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert "Estimator parameter 'L' must be given" in err and len(err.splitlines()) == 1
    assert not out.exists()
    assert cli.main([*args, "--set", "estimator.L=5000"]) == 0 and (out / "smc.c").is_file()


def test_bad_estimators_name_the_parameter():
    with pytest.raises(ParameterError, match="'kind' must be one of"):
        Estimator("kalman")
    with pytest.raises(ParameterError, match="'order' must be an integer <= 5"):
        Estimator("levant", order=6)
    doc = {"scenario": {"name": "x", "T": 1.0, "Ts": 1e-3, "controllers": ["smc"]}, "estimator": {"kind": "kalman"}}
    with pytest.raises(scn.ScenarioError, match=r"key 'estimator\.kind'.*kalman"):
        scn.parse_scenario(doc, "f.toml")


def test_a_scenario_must_state_L_for_the_levant_differentiator(capsys: pytest.CaptureFixture[str]) -> None:
    """No plant-independent default: without ``estimator.L`` the file is refused, naming the key; with it, it runs."""
    from hosmc import cli

    doc = {"scenario": {"name": "x", "T": 1.0, "Ts": 1e-3, "controllers": ["smc"]},
           "estimator": {"kind": "levant", "order": 3}}  # fmt: skip
    with pytest.raises(scn.ScenarioError, match=r"key 'estimator\.L': must be given with kind = 'levant'.*"
                       r"\|x\^\(4\)\| \[x-units/s\^4\]"):  # fmt: skip
        scn.parse_scenario(doc, "f.toml")
    doc["estimator"]["L"] = 50.0
    assert scn.parse_scenario(doc, "f.toml").estimator.L == 50.0
    # the case that made the default fail: the paper's setpoint with the differentiator switched on
    setpoint = str(Path(__file__).resolve().parents[1] / "scenarios" / "setpoint.toml")
    assert cli.main(["check", setpoint, "--set", "estimator.kind=levant"]) == 2
    assert "key 'estimator.L'" in capsys.readouterr().err
    assert cli.main(["check", setpoint, "--set", "estimator.kind=levant", "--set", "estimator.L=5000"]) == 0
