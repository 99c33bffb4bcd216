"""The loop's inputs are declared once (hosmc.loop_table): every copy of them must agree with the tables.

LoopInputs, LoopSetup, LoopSetup.arrays(), loop_inputs(), the batch's packed group and its key, the adapters'
stepper buffer and the run's metadata are all derived from (or checked against) the same two tables.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math
import textwrap

import numpy as np
import pytest

import hosmc
from hosmc import batch, loop_table
from hosmc.adapters import _stepper
from hosmc.loop_table import GROUP, INPUTS, RUN, SETUP, LoopInputs
from hosmc.results import dumps_json
from hosmc.simulator import LoopSetup, loop_inputs, prepare, run_setup


@pytest.fixture(scope="module")
def setup() -> LoopSetup:
    return prepare(
        hosmc.inverted_pendulum(), "apid_tosmc", x0=(0.1, 0.0), T=0.01, Ts=1e-3, blowup=50.0,
        estimator=hosmc.realism.Estimator("levant", order=2, L=200.0), sensor=hosmc.Sensor(sigma_x=1e-4), seed=3,
    )  # fmt: skip


def test_loop_inputs_fields_are_the_table_rows_in_order():
    assert LoopInputs._fields == tuple(r.name for r in INPUTS)
    assert hosmc.simulator.LoopInputs is LoopInputs


def test_loop_setup_fields_are_the_setup_table_and_every_input_comes_from_one():
    names = tuple(f.name for f in dataclasses.fields(LoopSetup))
    assert names == tuple(f.name for f in SETUP)
    assert {r.source for r in INPUTS} <= set(names)
    assert all(r.batch in (RUN, GROUP) for r in INPUTS)


def test_arrays_are_the_param_rows_packed_from_their_source(setup):
    a = setup.arrays()
    assert tuple(a) == loop_table.PARAMS
    for r in INPUTS:
        if r.param:
            np.testing.assert_array_equal(a[r.name], r.pack(getattr(setup, r.source)))


def test_loop_inputs_have_the_table_types_and_packs(setup):
    inp = loop_inputs(setup)
    for r in INPUTS:
        v = getattr(inp, r.name)
        if r.is_array:
            assert isinstance(v, np.ndarray) and v.dtype == r.dtype and v.ndim == 1, r.name
        else:
            assert type(v) is r.dtype, r.name
        want = r.pack(getattr(setup, r.source))
        if r.load is not None:
            want = r.load(want)
        np.testing.assert_array_equal(v, want, err_msg=r.name)
    with pytest.raises(TypeError, match="no loop input named x_0"):
        loop_inputs(setup, x_0=(0.0, 0.0))


def test_meta_records_every_setup_field(setup):
    """The metadata names every input of the run: estimator and blowup included (they were left out)."""
    res = run_setup(setup)
    meta = res.meta()
    for f in dataclasses.fields(LoopSetup):
        assert f.name in meta, f.name
    assert meta["blowup"] == 50.0 and meta["n_steps"] == 10
    est = setup.estimator
    assert meta["estimator"] == {"kind": "levant", "order": 2, "L": 200.0, "discretization": est.discretization}
    assert meta["sensor"]["sigma_x"] == 1e-4 and meta["seed"] == 3
    dumps_json(meta)  # plain data


def test_stepper_buffer_is_the_tables_float_arrays_in_order():
    assert _stepper._BUFFERED == tuple(r.name for r in INPUTS if r.dtype is np.float64)
    assert "rng" not in _stepper._BUFFERED and "rng" in _stepper._PASSED
    st = _stepper.SampleStepper(hosmc.inverted_pendulum(), 1e-3)
    # every float array of the stepper's inputs is a view of one buffer, consecutive in table order
    off = 0
    for n in _stepper._BUFFERED:
        v = getattr(st._inp, n)
        assert v.base is st._buf, n
        if len(v):  # (an empty view's address says nothing)
            assert v.ctypes.data == st._buf.ctypes.data + 8 * off, n
        off += len(v)
    assert off == len(st._buf)
    # the compiled period's LoopInputs: every row of the table, by name
    src = _stepper._period_source(tuple(range(1, len(_stepper._BUFFERED) + 1)))
    for r in INPUTS:
        assert f"{r.name}=" in src, r.name


def test_a_row_without_an_expression_is_refused():
    expr = {r.name: "0" for r in INPUTS[1:]}
    with pytest.raises(KeyError, match=INPUTS[0].name):
        loop_table.inputs_source("f", ("g",), expr)


def test_batch_group_is_the_table(setup):
    assert batch._Group._fields == (*(r.name for r in INPUTS), "MIP", "MFP")
    arrays = [batch._arrays(setup, {})]
    packed = batch._pack_group([setup], [0], arrays)
    for r in INPUTS:
        v = packed[r.name]
        if r.batch == GROUP:
            assert not isinstance(v, np.ndarray) and v == getattr(setup, r.source), r.name
        else:
            assert isinstance(v, np.ndarray) and v.shape[0] == 1 and v.dtype == r.dtype, r.name
    # shared inputs split groups, per-run inputs do not
    P = setup.plant
    kw = dict(x0=(0.1, 0.0), T=0.01, Ts=1e-3)
    base = batch._group_key(prepare(P, "smc", **kw))
    assert batch._group_key(prepare(P, "smc", **kw, seed=5, blowup=3.0, t0=1.0)) == base
    assert batch._group_key(prepare(P, "smc", **(kw | {"Ts": 2e-3, "T": 0.02}))) != base
    assert batch._group_key(prepare(P, "smc", **kw, n_sub=2)) != base


def test_batch_runs_agree_with_single_runs_on_every_per_run_input(setup):
    """Runs of one group that differ in every per-run input give what each gives alone (bit for bit)."""
    P = hosmc.inverted_pendulum()
    kw = dict(x0=(0.1, 0.0), T=0.01, Ts=1e-3)
    setups = [
        setup,
        prepare(P.with_true(mc=1.2), hosmc.APIDTOSMC(k3=40.0), **kw, t0=0.5, blowup=1e3, seed=9,
                rho=hosmc.Signal(offset=0.5), d_u=hosmc.pulse(10.0, 0.003), sensor=hosmc.Sensor(sigma_x=1e-3),
                actuator=hosmc.Actuator(u_max=20.0, lag=1e-3), reference=hosmc.sine(0.1, 2.0)),
    ]  # fmt: skip
    got = batch.run_batch(setups, keep_traces=True, workers=1)
    for s, tr in zip(setups, got.traces, strict=True):
        alone = run_setup(s)
        for k, v in alone.signals.items():
            np.testing.assert_array_equal(tr.signals[k], v, err_msg=k)
        assert tr.controller_state == alone.controller_state and not math.isnan(alone.signals["u"][-1])


# -- the order of operations in a sample: one Python function, the C glue checked against it ---------------------


def _calls(fn) -> list[ast.Call]:
    """The calls of plain names in the source of ``fn``, in source order."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(getattr(fn, "py_func", fn))))
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)]
    return sorted(calls, key=lambda c: (c.lineno, c.col_offset))


def _python_order() -> tuple[str, ...]:
    """The stages of a sample's control in Python: the calls of :func:`hosmc.stages.observe`, then the step."""
    from hosmc import stages

    return (*(c.func.id for c in _calls(stages.observe) if c.func.id in stages.CONTROL_ORDER), "ctrl")


def _c_order(c_src: str, N: str) -> tuple[str, ...]:
    """The calls of the exported ``N_step_model`` among the same stages, in source order."""
    import re

    body = c_src[c_src.index(f" {N}_step_model(") :]
    body = body[: body.index("\n}")]
    names = {f"{N}_estimate": "estimate", f"{N}_F_n": "F", f"{N}_G_n": "G", f"{N}_step": "ctrl"}
    return tuple(names[m] for m in re.findall(rf"\b({N}_estimate|{N}_F_n|{N}_G_n|{N}_step)\(", body))


def test_the_loop_and_the_realtime_step_share_the_observe_stage():
    """Both run hosmc.stages.observe (estimator, then the nominal model at its output) and then the step; neither
    runs an estimator or the nominal model of its own."""
    from hosmc import realtime, simulator, stages

    assert _python_order() == stages.CONTROL_ORDER == ("estimate", "F", "G", "ctrl")
    for fn, step in ((simulator._closed_loop, "ctrl"), (realtime.rt_body, "step")):
        calls = _calls(fn)
        names = [c.func.id for c in calls]
        assert "estimate" not in names, fn.__name__
        assert names.count("observe") == 1, fn.__name__
        i = names.index("observe")
        assert step in names[i + 1 :] and step not in names[:i], fn.__name__
        # the nominal parameters reach F and G through the stage only
        for c in calls:
            if c.func.id in ("F", "G"):
                assert "p_nom" not in [a.id for a in c.args if isinstance(a, ast.Name)], (fn.__name__, c.lineno)


def test_exported_c_sample_runs_the_python_stage_order():
    from hosmc.export import generate_sources

    est = hosmc.realism.Estimator("levant", order=2, L=200.0)
    files, _, _ = generate_sources(hosmc.APIDTOSMC(), plant=hosmc.inverted_pendulum(), estimator=est)
    c = files["apid_tosmc.c"]
    assert _c_order(c, "apid_tosmc") == _python_order()
    # and the check sees a reordering: the estimator moved after the nominal model
    lines = c.splitlines()
    start = next(i for i, s in enumerate(lines) if " apid_tosmc_step_model(" in s)
    i_est = next(i for i in range(start, len(lines)) if "apid_tosmc_estimate(" in lines[i])
    i_g = next(i for i in range(start, len(lines)) if "G_n = apid_tosmc_G_n(" in lines[i])
    moved = lines[:i_est] + lines[i_est + 1 : i_g + 1] + [lines[i_est]] + lines[i_g + 1 :]
    assert _c_order("\n".join(moved), "apid_tosmc") == ("F", "G", "estimate", "ctrl")
