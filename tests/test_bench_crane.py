"""The crane benchmark's peer comparison, short: hosmc's loop and OpenSMC's simulator, the same crane, laws and
gains, sample by sample (``benchmarks/crane.py`` runs the full 8 s and 15 s)."""

from __future__ import annotations

import dataclasses
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from benchmarks import crane
from hosmc.metrics import iae as crane_iae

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


# -- the C reference ----------------------------------------------------------------------------------------
needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc)")


@pytest.fixture(scope="module")
def crane_exe(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return crane.compile_reference(tmp_path_factory.mktemp("crane_ref"))[0]


def _disturbed(name: str) -> object:
    """The step with every term of the C loop in use: a true crane with friction, a heavier load and a longer
    rope than the law's nominal model, a smooth d_u with a pulse on the force and a smooth rho on both axes."""
    import hosmc
    from hosmc.crane import CraneParams, overhead_crane
    from hosmc.vector_loop import prepare_vector

    base = CraneParams(**crane.CRANE)
    plant = overhead_crane(params=dataclasses.replace(base, m=6.0, l=1.2, b_x=2.0), nominal=base)
    kw = {**crane.hosmc_kwargs(name, "nominal", T),
          "d_u": (hosmc.Signal(offset=0.5, sines=(hosmc.Sine(3.0, 4.0, 0.2),),
                               pulses=(hosmc.Pulse(50.0, 0.2, 1e-3),)),),
          "rho": (hosmc.Signal(sines=(hosmc.Sine(0.1, 2.0),)), hosmc.Signal(offset=0.01))}  # fmt: skip
    return prepare_vector(plant, crane.law_of(name), **kw)


def _off_the_rail(name: str) -> object:
    """A step to 6 m from 4.99 m: the trolley leaves its 5 m rail and both loops stop at the same sample."""
    import hosmc
    from hosmc.vector_loop import prepare_vector

    kw = {**crane.hosmc_kwargs(name, "nominal", T), "x0": ((4.99, 0.0), (0.0, 0.0)),
          "reference": (hosmc.Signal(offset=6.0), hosmc.Signal())}  # fmt: skip
    return prepare_vector(crane.crane_plant(), crane.law_of(name), **kw)


@needs_cc
@pytest.mark.parametrize("case", ["benchmark", "disturbed", "off_the_rail"])
@pytest.mark.parametrize("name", crane.LAWS)
def test_c_reference_gives_hosmcs_trajectory_bit_for_bit(crane_exe: Path, name: str, case: str) -> None:
    """crane_ref.c, written from the equations, and hosmc's loop do the same arithmetic in the same order: the
    trajectory (q, q', u) is equal sample by sample to the bit, the runs stop at the same sample with the same
    status, and the IAE of both axes agrees to 1e-9 (what makes the benchmark's ratio hosmc / C mean something)."""
    from hosmc.vector_loop import run_vector

    setup = {"benchmark": lambda: crane.setup_of(name, T=T), "disturbed": lambda: _disturbed(name),
             "off_the_rail": lambda: _off_the_rail(name)}[case]()  # fmt: skip
    r = run_vector(setup)
    out, tr = crane.c_traces(crane_exe, setup)
    g = crane.c_agreement(r, out, tr)
    assert g["samples_c"] == g["samples_hosmc"]
    assert (g["status_hosmc"], g["status_c"]) == (("left_valid_region", 2) if case == "off_the_rail" else ("ok", 0))
    if case != "off_the_rail":
        assert g["samples_c"] == round(T / crane.TS) + 1
    assert g["bit_identical"], g
    assert g["iae_max_abs_diff"] <= 1e-9
    assert abs(tr["q"][-1, 0] - tr["q"][0, 0]) > 1e-3  # the trolley has moved


@needs_cc
def test_c_reference_refuses_what_it_does_not_implement() -> None:
    """A run the C program would not reproduce (the implicit sign law, a force limit) is refused, not timed."""
    import hosmc
    from hosmc.vector_loop import prepare_vector

    law = dataclasses.replace(crane.law_of("aggregated_hsmc"), discretization="implicit")
    implicit = prepare_vector(crane.crane_plant(), law, **crane.hosmc_kwargs("aggregated_hsmc", "nominal", T))
    with pytest.raises(ValueError, match="explicit sign law"):
        crane.c_input(implicit, "traces", 1)
    limited = prepare_vector(crane.crane_plant(), crane.law_of("aggregated_hsmc"),
                             **{**crane.hosmc_kwargs("aggregated_hsmc", "nominal", T),
                                "actuator": (hosmc.Actuator(u_max=100.0),)})  # fmt: skip
    with pytest.raises(ValueError, match="ideal sensor and actuator"):
        crane.c_input(limited, "traces", 1)


def test_batch_draws_stay_within_the_stated_spread() -> None:
    """The batch study's draws: the true crane's load mass, rope length and friction within BATCH_SPREAD (each
    drawn, not constant), the law's nominal model the benchmark's crane, the batch sample time and horizon."""
    setups = crane.make_batch_setups(40)
    base = crane.crane_plant().params
    for key, (lo, hi) in crane.BATCH_SPREAD.items():
        vals = np.array([getattr(s.plant.params, key) for s in setups])
        ref = 1.0 if key == "b_x" else getattr(base, key)
        assert np.all(vals >= lo * ref) and np.all(vals <= hi * ref), key
        assert np.ptp(vals) > 0.25 * (hi - lo) * ref, key
    assert all(s.plant.nominal == base for s in setups)
    assert {(s.Ts, s.n_steps) for s in setups} == {(crane.BATCH_TS, round(crane.BATCH_T / crane.BATCH_TS))}


def test_c_agreement_sees_a_one_ulp_difference() -> None:
    """The same-work check itself: a trajectory that differs from hosmc's in one bit of one sample's force is not
    bit-identical, and the difference is reported where it is; the same trajectory is."""
    from hosmc.vector_loop import run_vector

    r = run_vector(crane.setup_of("aggregated_hsmc", T=0.05))
    tr = {"q": np.asarray(r["q"]).copy(), "q_dot": np.asarray(r["q_dot"]).copy(), "u": np.asarray(r["u"])[:, 0].copy()}
    e = np.asarray(r["e"])
    iae = [float(crane_iae(r.t, e[:, i])) for i in range(2)]
    out = {"status": 0, "iae": iae}
    assert crane.c_agreement(r, out, tr)["bit_identical"]
    tr["u"][100] = np.nextafter(tr["u"][100], np.inf)
    g = crane.c_agreement(r, out, tr)
    assert not g["bit_identical"]
    assert g["max_abs_du"] == abs(tr["u"][100] - np.asarray(r["u"])[100, 0]) > 0.0
    assert g["max_abs_dq"] == [0.0, 0.0]
