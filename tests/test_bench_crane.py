"""The crane benchmark's peer comparison, short: hosmc's loop and OpenSMC's simulator, the same crane, laws and
gains, sample by sample (``benchmarks/crane.py`` runs the full 8 s and 15 s)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks import crane

T = 0.5


@pytest.mark.parametrize("name", crane.LAWS)
def test_nominal_trajectories_agree_sample_by_sample(name: str) -> None:
    """Same method (ZOH force, one RK4 step per sample), not the same operations (hosmc's crane solves its mass
    matrix by LU, OpenSMC's writes the accelerations in closed form; hosmc's law forms its numerator without
    dividing by b1, b2): the trajectories differ at rounding level, and over the reaching phase they stay there."""
    pytest.importorskip("opensmc")
    r = crane.hosmc_run(name, "nominal", T)
    assert r.ok, r.status
    h = crane.hosmc_arrays(r)
    p = crane.opensmc_run(name, "nominal", T)
    g = crane.agreement(h, p)
    assert g["samples"] == round(T / crane.TS) + 1
    assert g["max_abs_dt"] == 0.0
    assert g["max_abs_dx"] < 1e-12 and g["max_abs_dtheta"] < 1e-12
    assert g["max_abs_dx_dot"] < 1e-12 and g["max_abs_dtheta_dot"] < 1e-12
    assert g["max_abs_du"] < 1e-9
    assert abs(h["x"][0, -1]) > 1e-3  # the trolley has moved: the comparison is not of two resting cranes


def test_force_disturbance_agrees_to_its_sampling() -> None:
    """d on the force: OpenSMC holds d(t_k) over the step, hosmc evaluates the sine at the RK4 stages; the
    difference is of the order of what a held sine loses over a step, not of rounding."""
    pytest.importorskip("opensmc")
    r = crane.hosmc_run("aggregated_hsmc", "force", T)
    assert r.ok, r.status
    g = crane.agreement(crane.hosmc_arrays(r), crane.opensmc_run("aggregated_hsmc", "force", T))
    # a held 5 sin(pi t) N differs from the sine by at most 5 pi Ts / 2 N within a step: over T, on a crane of
    # ~42 kg, that moves the trolley by well under (5 pi Ts / 2 / 37) T^2 / 2 m
    bound = 5.0 * math.pi * crane.TS / 2.0 / crane.CRANE["M"] * T**2 / 2.0
    assert 1e-13 < g["max_abs_dx"] < bound


def test_matlab_metrics_restated() -> None:
    """The restated MATLAB metrics on a hand-made run: RMSE over the trolley's position AND velocity errors,
    settling on their norm, overshoot including the velocity row, RMS residual over round(0.8 N):N."""
    t = np.linspace(0.0, 0.9, 10)
    x = np.zeros((4, 10))
    x[0] = np.linspace(0.0, 2.0, 10)  # position 0 -> 2 m
    x[1, 3] = 1.0  # a speed of 1 m/s at one sample: 50 % "overshoot" against the 2 m reference
    x[2] = np.deg2rad(np.arange(10.0))
    xref = np.zeros((4, 10))
    xref[0] = 2.0
    u = np.ones(10)
    m = crane.matlab_metrics(t, x, u, xref)
    e = (xref - x)[:2]
    assert m["rmse"] == pytest.approx(math.sqrt(np.mean(e**2)))
    assert m["overshoot"] == pytest.approx(50.0)
    assert m["control_effort"] == pytest.approx(0.9)
    assert m["max_swing_deg"] == pytest.approx(9.0)
    # N = 10: MATLAB's round(0.8 N):N = samples 8, 9, 10 (1-based): 7, 8, 9 degrees, RMS
    assert m["residual_swing_deg"] == pytest.approx(math.sqrt((49 + 64 + 81) / 3))
    # Python's x[int(0.8 N):] = samples 8, 9 (0-based): max 9 degrees
    assert m["residual_swing_max_deg"] == pytest.approx(9.0)
    # settling: ||e(1:2)|| / 2 < 0.02 only at the last sample -> t(last unsettled + 1) = t[9]
    assert m["settling_time"] == pytest.approx(0.9)


@pytest.mark.parametrize("name", crane.LAWS)
def test_hosmc_gives_the_published_table(name: str) -> None:
    """With the gains and the 500 N clip of the script that made OpenSMC's published table
    (examples/run_final_tables.m), T = 15 s and its MATLAB metrics, hosmc's run gives every published figure to
    its printed digits."""
    r = crane.hosmc_run(name, "nominal", crane.T_PAPER, "paper")
    assert r.ok, r.status
    m = crane.matlab_metrics(**crane.hosmc_arrays(r))
    digits = {"rmse": 2, "settling_time": 2, "overshoot": 1, "control_effort": 0, "max_swing_deg": 1,
              "residual_swing_deg": 2}  # fmt: skip
    for key, nd in digits.items():
        assert round(m[key], nd) == pytest.approx(crane.PUBLISHED[name][key], abs=1e-9), key
