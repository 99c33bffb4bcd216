"""The loop's interface: one signature for simulate and prepare, one result builder, reason codes that say why.

Single runs, kept batch traces (first-class and specialised builds, serial and parallel) and the adapters
all go through :func:`hosmc.simulator.result_of`; their results must agree on every field.
"""

from __future__ import annotations

import dataclasses
import inspect
import math

import numpy as np
import pytest

import hosmc
from hosmc import batch
from hosmc.results import STATUS_NAMES, Reason, Status
from hosmc.scenario import Scenario
from hosmc.simulator import DEFAULT_SPECIALIZE, prepare, run_setup, simulate

RHO = hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),))
DEAD = hosmc.Actuator(loe=1.0, loe_onset=0.0)


def test_simulate_has_prepares_explicit_keyword_only_signature():
    sim = inspect.signature(simulate).parameters
    prep = inspect.signature(prepare).parameters
    assert list(sim)[:2] == ["plant", "controller"]
    assert not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in sim.values())
    assert [(n, p.kind, p.default) for n, p in prep.items()] == [
        (n, p.kind, p.default) for n, p in sim.items() if n != "specialize"
    ]
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for n, p in sim.items() if n not in ("plant", "controller"))


def test_one_default_for_specialize():
    # simulate and Scenario.run dispatch to the loops of plants with several axes too: None stands for
    # DEFAULT_SPECIALIZE on a plant with one axis and for the first-class loop on one with several
    assert inspect.signature(simulate).parameters["specialize"].default is None
    assert inspect.signature(Scenario.run).parameters["specialize"].default is None
    assert inspect.signature(run_setup).parameters["specialize"].default is DEFAULT_SPECIALIZE
    assert inspect.signature(batch.run_batch).parameters["specialize"].default is DEFAULT_SPECIALIZE


def test_the_defaults_of_a_run_are_built_once_not_per_call():
    """The frozen defaults (reference 0, no disturbance, ideal actuator and sensor, no estimator) are shared by
    every prepared run: building them anew was a tenth of a short run's Python time."""
    a, b = (prepare(hosmc.inverted_pendulum(), "smc", x0=(0.1, 0.0), T=0.01, Ts=1e-3) for _ in range(2))
    for name in ("reference", "rho", "d_u", "actuator", "sensor", "estimator"):
        assert getattr(a, name) is getattr(b, name), name
    assert a.reference == hosmc.constant(0.0) and a.rho == hosmc.Signal() and a.actuator == hosmc.Actuator()


def test_the_defaults_are_packed_once_and_each_run_gets_its_own_copy(monkeypatch):
    """The packs of the frozen defaults are made once: a run with only defaults packs none of them again, and
    gets the same values as a fresh pack in arrays of its own (a change to one run's array reaches no other)."""
    setup = prepare(hosmc.inverted_pendulum(), "smc", x0=(0.1, 0.0), T=0.01, Ts=1e-3)
    fresh = {"ref": setup.reference.pack(), "rho": setup.rho.pack(), "du": setup.d_u.pack(),
             "act": setup.actuator.pack(), "sens": setup.sensor.pack(), "est": setup.estimator.pack()}  # fmt: skip

    def no_pack(self):
        raise AssertionError(f"{type(self).__name__} packed again")

    for cls in (hosmc.Signal, hosmc.Actuator, hosmc.Sensor, hosmc.realism.Estimator):
        monkeypatch.setattr(cls, "pack", no_pack)
    a, b = setup.arrays(), setup.arrays()
    for name, want in fresh.items():
        assert a[name].tobytes() == want.tobytes() and a[name].dtype == want.dtype, name
        assert a[name] is not b[name], name
        a[name][:] = np.nan
        assert b[name].tobytes() == want.tobytes(), name
    monkeypatch.undo()
    # a signal of the user's own is packed as before
    own = prepare(hosmc.inverted_pendulum(), "smc", x0=(0.1, 0.0), T=0.01, Ts=1e-3, rho=hosmc.constant(2.0))
    assert own.arrays()["rho"].tobytes() == hosmc.constant(2.0).pack().tobytes()


@pytest.mark.parametrize("specialize", [True, False])
def test_derived_signals_are_numpys_expressions_bit_for_bit(specialize):
    """``t``, ``e``, ``e_dot`` and the estimate errors (computed in one compiled pass) are the NumPy expressions
    of the traces bit for bit: a start time that is not 0, an estimator, and a run that stops early."""
    est = hosmc.realism.Estimator("levant", order=2, L=2000.0)
    for kw in (dict(t0=0.37, reference=hosmc.sine(0.5, 2.0), estimator=est, sensor=hosmc.Sensor(sigma_x=1e-3)),
               dict(t0=0.1, blowup=0.25)):  # fmt: skip
        r = simulate(hosmc.inverted_pendulum(), "super_twisting", x0=(0.2, 0.1), T=0.5, Ts=1e-3, specialize=specialize,
                     **kw)  # fmt: skip
        s = r.signals
        want = {
            "t": r.setup.t0 + np.arange(len(s["x"])) * r.setup.Ts, "e": s["x"] - s["x_d"],
            "e_dot": s["x_dot"] - s["x_d_dot"], "x_hat_error": s["x_hat"] - s["x"],
            "x_dot_hat_error": s["x_dot_hat"] - s["x_dot"],
        }  # fmt: skip
        assert r.ok == ("estimator" in kw), r.status
        for name, v in want.items():
            got = r.t if name == "t" else s[name]
            assert got.shape == v.shape and got.tobytes() == v.tobytes(), name
        assert np.any(s["x_hat_error"] != 0.0) == ("estimator" in kw)


def test_unknown_keyword_is_a_type_error_not_swallowed():
    with pytest.raises(TypeError, match="x_0"):
        simulate(hosmc.inverted_pendulum(), "smc", x_0=(0.1, 0.0), T=0.1, Ts=1e-3)


def _setups():
    P = hosmc.inverted_pendulum()
    kw = dict(x0=(math.pi / 8, 0.0), T=1.0, Ts=1e-3, rho=RHO)
    return [
        prepare(P, "apid_tosmc", **kw),  # ok
        prepare(P, "apid_tosmc", **kw, actuator=DEAD),  # gains escape: non-finite control
        prepare(P, "smc", **kw, actuator=DEAD),  # falls: left the valid region
        prepare(P, "smc", **kw, blowup=0.3),  # beyond blowup at the first sub-step
        prepare(P, "smc", **(kw | {"x0": (0.3, 0.0)}), sensor=hosmc.Sensor(sigma_x=1e-3), seed=4),
    ]


EXPECTED = [Reason.OK, Reason.NON_FINITE_CONTROL, Reason.LEFT_VALID_REGION, Reason.STATE_DIVERGED, Reason.OK]


def test_reason_codes_and_texts_of_single_runs():
    res = [run_setup(s) for s in _setups()]
    assert [r.reason for r in res] == EXPECTED
    assert [r.status for r in res] == [Status.OK, Status.DIVERGED, Status.LEFT_VALID_REGION, Status.DIVERGED, "ok"]
    assert [r.fail_reason for r in res] == [
        "", "non-finite control", "outside the valid region of plant 'inverted_pendulum'",
        "state non-finite or beyond blowup", "",
    ]  # fmt: skip
    assert res[3].t_fail == 1e-3 and res[3].state_fail[0] > 0.3


def _fields(r):
    return {f.name: getattr(r, f.name) for f in dataclasses.fields(r) if f.name not in ("wall_time_s", "signals", "t")}


@pytest.mark.parametrize("specialize", [False, True])
@pytest.mark.parametrize("workers", [1, None])
def test_batch_results_equal_single_runs_on_every_field(specialize, workers):
    setups = _setups()
    res = batch.run_batch(setups, keep_traces=True, specialize=specialize, workers=workers, hf_share=False)
    for i, s in enumerate(setups):
        single = run_setup(s, specialize=not specialize)  # the other build: bits must not depend on it
        kept = res.traces[i]
        assert _fields(kept) == _fields(single), i
        assert np.array_equal(kept.t, single.t) and kept.signals.keys() == single.signals.keys()
        for k in single.signals:
            assert np.array_equal(kept[k], single[k], equal_nan=True), (i, k)
        assert res.status_name[i] == single.status and STATUS_NAMES[res.status[i]] == single.status
        assert res.reason[i] == single.reason
        assert res.fail_reason[i] == single.fail_reason  # it used to be empty in batch results
        assert (res.t_fail[i] == single.t_fail) or (single.t_fail is None and np.isnan(res.t_fail[i]))
        assert (res.final_x[i], res.final_x_dot[i]) == single.final_state


def test_adapter_step_is_the_loop_one_period():
    from hosmc.adapters._stepper import SampleStepper

    P = hosmc.inverted_pendulum()
    ref = simulate(P, hosmc.OpenLoop(u0=3.0), x0=(0.2, 0.1), T=0.01, Ts=1e-3, rho=RHO)
    st = SampleStepper(P, 1e-3, rho=RHO)
    x, xd = 0.2, 0.1
    for k in range(10):
        status, x, xd, ua, t_fail = st.advance(k * 1e-3, x, xd, 3.0)
        assert status == "ok" and ua == 3.0 and math.isnan(t_fail)
        assert (x, xd) == (ref["x"][k + 1], ref["x_dot"][k + 1])
