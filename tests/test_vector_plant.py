"""hosmc.vector_plant: the checks at construction, evaluate() in the general and the Lagrangian form, the error
counters of the compiled dynamics kernel, and the same kernels as plain Python (HOSMC_DISABLE_JIT=1)."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import hosmc
from hosmc.plant import N_ERROR_SLOTS, PlantFunctionError, error_slots
from hosmc.validation import InputError
from hosmc.vector_plant import LagrangianPlant, VectorPlant

SRC = Path(__file__).resolve().parents[1] / "src"


@dataclass(frozen=True)
class Params:
    a: float = 2.0
    b: float = 3.0
    c: float = 0.5


# One plant of each form for every compiled test (a compilation costs seconds). Each also fails in its own
# time window far after the states evaluated: G writes outside its array in (101, 102), valid raises in
# (103, 104); h raises in (101, 102), B in (103, 104), M is singular in (105, 106).

# -- a general-form plant: F = (-a q1 - c q2', -b q2'), G = [[1, c], [0, a]] ---------------------------------
def F_ok(t, q, qd, p, out):
    out[0] = -p.a * q[0] - p.c * qd[1]
    out[1] = -p.b * qd[1]


def G_ok(t, q, qd, p, out):
    out[0, 0] = 1.0
    out[0, 1] = p.c
    out[1, 1] = p.a
    if 101.0 < t < 102.0:
        k = 2
        out[k, 0] = 1.0  # outside (2, 2): bounds-checked, an IndexError


def valid_ok(t, q, qd, p):
    if 103.0 < t < 104.0:
        raise RuntimeError("valid fails in (103, 104)")
    return abs(q[0]) < 10.0


# -- a Lagrangian plant: M = [[a, c], [c, b]] (SPD), h = (a q1 + qd1^2, sin q2), B = [[1, 0], [cos q1, 1]] ----
def M_ok(t, q, p, out):
    out[0, 0] = p.a
    if not 105.0 < t < 106.0:
        out[0, 1] = p.c
        out[1, 0] = p.c
        out[1, 1] = p.b


def h_ok(t, q, qd, p, out):
    if 101.0 < t < 102.0:
        raise ValueError("h fails in (101, 102)")
    out[0] = p.a * q[0] + qd[0] * qd[0]
    out[1] = math.sin(q[1])


def B_ok(t, q, p, out):
    if 103.0 < t < 104.0:
        raise RuntimeError("B fails in (103, 104)")
    out[0, 0] = 1.0
    out[1, 0] = math.cos(q[0])
    out[1, 1] = 1.0


def expected_general(q, qd, p):
    F = np.array([-p.a * q[0] - p.c * qd[1], -p.b * qd[1]])
    G = np.array([[1.0, p.c], [0.0, p.a]])
    return F, G


def expected_lagrangian(q, qd, p):
    M = np.array([[p.a, p.c], [p.c, p.b]])
    h = np.array([p.a * q[0] + qd[0] ** 2, math.sin(q[1])])
    B = np.array([[1.0, 0.0], [math.cos(q[0]), 1.0]])
    return -np.linalg.solve(M, h), np.linalg.solve(M, B)


# -- construction checks ------------------------------------------------------------------------------------
def G_reads_missing_field(t, q, qd, p, out):
    out[0, 0] = p.mass


def F_returns_array(t, q, qd, p, out):
    return np.array([0.0, 0.0])


def h_name_error(t, q, qd, p, out):
    out[0] = undefined_name * q[0]  # noqa: F821 - the mistake under test


def F_writes_past_end(t, q, qd, p, out):
    out[2] = 1.0


def G_wrong_shape(t, q, qd, p, out):
    out[:, :] = np.ones((2, 3))


def F_writes_text(t, q, qd, p, out):
    out[0] = "fast"


def B_raises_type_error(t, q, p, out):
    raise TypeError("B is not written yet")


def valid_returns_text(t, q, qd, p):
    return "yes"


@pytest.mark.parametrize(
    ("build", "function", "text"),
    [
        (lambda: VectorPlant("g", F_ok, G_reads_missing_field, Params(), n=2, m=2), "G",
         "reads 'p.mass', which is not a field of Params; fields: a, b, c"),
        (lambda: VectorPlant("g", F_returns_array, G_ok, Params(), n=2, m=2), "F",
         "must fill its out array (shape (2,)) and return nothing, got ndarray"),
        (lambda: LagrangianPlant("l", M_ok, h_name_error, B_ok, Params(), n=2, m=2), "h",
         "raises NameError at t=0.0, q=[0.0, 0.0], q_dot=[0.0, 0.0]"),
        (lambda: VectorPlant("g", F_writes_past_end, G_ok, Params(), n=2, m=2), "F", "raises IndexError"),
        (lambda: VectorPlant("g", F_ok, G_wrong_shape, Params(), n=2, m=2), "G", "raises ValueError"),
        (lambda: VectorPlant("g", F_writes_text, G_ok, Params(), n=2, m=2), "F", "raises ValueError"),
        (lambda: LagrangianPlant("l", M_ok, h_ok, B_raises_type_error, Params(), n=2, m=2), "B",
         "raises TypeError at t=0.0, q=[0.0, 0.0], q_dot=[0.0, 0.0]: B is not written yet"),
        (lambda: VectorPlant("g", F_ok, G_ok, Params(), n=2, m=2, valid=valid_returns_text), "valid",
         "must return a bool, got str"),
    ],
    ids=["missing-field", "returns-array", "name-error", "index", "shape", "text", "raises", "valid-text"],
)  # fmt: skip
def test_a_function_that_cannot_work_is_named_at_construction(build, function, text):
    with pytest.raises(PlantFunctionError) as info:
        build()
    err = info.value
    assert err.function == function
    assert text in str(err), str(err)
    assert str(err).startswith(f"plant '{err.plant}': {function} ")


def test_labels_and_sizes_are_checked():
    with pytest.raises(InputError, match="labels must be 2 strings"):
        VectorPlant("g", F_ok, G_ok, Params(), n=2, m=2, labels=("x",))
    with pytest.raises(InputError, match="input_units must be 2 strings"):
        VectorPlant("g", F_ok, G_ok, Params(), n=2, m=2, input_units=("N", "N", "N"))
    with pytest.raises(InputError, match="'n' must be an integer >= 1"):
        VectorPlant("g", F_ok, G_ok, Params(), n=0, m=2)
    @dataclass(frozen=True)
    class Other:
        a: float = 1.0

    with pytest.raises(TypeError, match="nominal parameters must be a Params, got Other"):
        VectorPlant("g", F_ok, G_ok, Params(), n=2, m=2, nominal=Other())


# -- evaluation ---------------------------------------------------------------------------------------------
STATES = [(0.0, [0.3, -1.2], [0.7, 2.0]), (1.5, [-2.0, 0.4], [-0.1, 0.0]), (3.0, [0.0, 0.0], [0.0, 0.0])]


@pytest.fixture(scope="module")
def general():
    return VectorPlant("g", F_ok, G_ok, Params(), n=2, m=2, valid=valid_ok, nominal=Params(a=4.0))


@pytest.fixture(scope="module")
def lagrangian():
    return LagrangianPlant("l", M_ok, h_ok, B_ok, Params(), n=2, m=2, nominal=Params(b=5.0, c=-0.25))


@pytest.mark.parametrize(("t", "q", "qd"), STATES)
def test_evaluate_general(general, t, q, qd):
    for nominal, p in ((False, general.params), (True, general.nominal)):
        F, G = general.evaluate(t, q, qd, nominal=nominal)
        Fe, Ge = expected_general(q, qd, p)
        assert F.shape == (2,) and G.shape == (2, 2)
        np.testing.assert_array_equal(F, Fe)
        np.testing.assert_array_equal(G, Ge)


@pytest.mark.parametrize(("t", "q", "qd"), STATES)
def test_evaluate_lagrangian(lagrangian, t, q, qd):
    assert lagrangian.n_work == 2 * 2 + 2
    for nominal, p in ((False, lagrangian.params), (True, lagrangian.nominal)):
        F, G = lagrangian.evaluate(t, q, qd, nominal=nominal)
        Fe, Ge = expected_lagrangian(q, qd, p)
        np.testing.assert_allclose(F, Fe, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(G, Ge, rtol=1e-14, atol=1e-15)


def test_kernel_overwrites_stale_outputs(lagrangian):
    # the loop's arrays hold the previous step's values: every entry is rewritten (zero where B is zero)
    p = lagrangian.p_true
    F = np.full(2, 7.0)
    G = np.full((2, 2), 7.0)
    W = np.full(lagrangian.n_work, 7.0)
    q, qd = np.array([0.3, -1.2]), np.array([0.7, 2.0])
    lagrangian.kernels.dynamics(0.0, q, qd, p, F, G, W)
    Fe, Ge = expected_lagrangian(q, qd, lagrangian.params)
    np.testing.assert_allclose(F, Fe, rtol=1e-14)
    np.testing.assert_allclose(G, Ge, rtol=1e-14, atol=1e-15)


def test_valid_region(general):
    assert general.is_valid(0.0, [9.9, 0.0], [0.0, 0.0])
    assert not general.is_valid(0.0, [10.0, 0.0], [0.0, 0.0])


def test_copies_and_description(general, lagrangian):
    moved = general.with_true(a=1.0)
    assert moved.params.a == 1.0 and moved.nominal == general.nominal
    assert moved.kernels is general.kernels  # same functions and dataclass: compiled once
    nom = lagrangian.with_nominal(a=9.0)
    assert isinstance(nom, LagrangianPlant) and nom.nominal.a == 9.0 and nom.params == lagrangian.params
    np.testing.assert_array_equal(nom.p_nominal, [9.0, 5.0, -0.25])
    d = lagrangian.describe()
    assert d == {
        "name": "l", "form": "lagrangian", "n": 2, "m": 2, "params": {"a": 2.0, "b": 3.0, "c": 0.5},
        "nominal": {"a": 2.0, "b": 5.0, "c": -0.25}, "labels": ["q1", "q2"], "units": ["", ""],
        "input_labels": ["u1", "u2"], "input_units": ["", ""],
    }  # fmt: skip
    assert json.loads(json.dumps(d)) == d
    assert general.kernels.slot_names == ("F", "G", "valid")
    assert lagrangian.kernels.slot_names == ("M or h", "B", "valid")


# -- errors inside the compiled kernel ----------------------------------------------------------------------
def with_counters(plant):
    return np.concatenate([plant.p_true, np.zeros(N_ERROR_SLOTS)])


def run_kernel(plant, t, p):
    F = np.zeros(plant.n)
    G = np.zeros((plant.n, plant.m))
    W = np.zeros(max(plant.n_work, 1))
    q = np.array([0.5, -0.5])
    plant.kernels.dynamics(t, q, q.copy(), p, F, G, W)
    return F, G


@pytest.mark.parametrize(("which", "t", "slot"), [("lagrangian", 101.5, 0), ("lagrangian", 103.5, 1),
                                                  ("general", 101.5, 1)], ids=["h", "B", "G-index"])  # fmt: skip
def test_a_function_raising_in_the_kernel_leaves_its_counter_up(lagrangian, general, which, t, slot):
    """Compiled, the kernel has no try block (it would cost a quarter of a small plant's evaluation): the
    counter goes up before each user call and down after it, so a call that raised leaves it up. The loop
    compiled once reads it (numba stops the exception at the first-class function's boundary) and stops the
    run as user_error, naming the function."""
    plant = lagrangian if which == "lagrangian" else general
    slots = error_slots(3)
    p = with_counters(plant)
    F, G = run_kernel(plant, 0.5, p)  # outside the window: fine
    assert np.all(np.isfinite(F)) and np.all(np.isfinite(G))
    assert not p[3:].any()
    for k in (1, 2):
        with pytest.raises(Exception, match="fails|out of bounds"):
            run_kernel(plant, t, p)
        assert p[slots[slot]] == k and p[3:].sum() == k  # only the function's own counter
    np.testing.assert_array_equal(p[:3], plant.p_true)
    bare = plant.p_true  # no counters: nothing written
    with pytest.raises(Exception, match="fails|out of bounds"):
        run_kernel(plant, t, bare)
    np.testing.assert_array_equal(bare, plant.p_true)
    res = hosmc.simulate(plant, "smc", x0=([0.5, -0.5], [0.0, 0.0]), t0=t - 0.2, T=0.4, Ts=1e-2)
    assert res.status == "user_error" and res.t_fail is not None and abs(res.t_fail - t) <= 0.3, res.status_line()
    want = plant.kernels.slot_names[slot]
    assert want.split()[0] in res.fail_reason, res.fail_reason


def test_valid_raising_counts_in_slot_2(general):
    p = with_counters(general)
    q = np.zeros(2)
    assert general.kernels.valid(0.0, q, q, p) == 1.0 and not p[3:].any()
    assert general.kernels.valid(103.5, q, q, p) == 0.0
    np.testing.assert_array_equal(p[3:], [0.0, 0.0, 1.0])


def test_singular_mass_matrix_gives_nan_without_a_count(lagrangian):
    p = with_counters(lagrangian)
    F, G = run_kernel(lagrangian, 105.5, p)
    assert np.all(np.isnan(F)) and np.all(np.isnan(G))
    assert not p[3:].any()


# -- the plain-Python kernels -------------------------------------------------------------------------------
PLAIN = textwrap.dedent(
    """
    import json, sys
    import numpy as np
    sys.path.insert(0, {tests!r})
    from hosmc import _jit
    import test_vector_plant as T
    assert not _jit.JIT_ENABLED
    out = {{}}
    g = T.VectorPlant("g", T.F_ok, T.G_ok, T.Params(), n=2, m=2)
    l = T.LagrangianPlant("l", T.M_ok, T.h_ok, T.B_ok, T.Params(), n=2, m=2)
    for name, plant in (("g", g), ("l", l)):
        F, G = plant.evaluate(0.0, [0.3, -1.2], [0.7, 2.0])
        out[name] = [F.tolist(), G.tolist()]
    bad = l
    p = T.with_counters(bad)
    F, G = T.run_kernel(bad, 101.5, p)
    out["bad"] = [F.tolist(), p[3:].tolist(), bad.kernels.last_error("M or h")]
    print(json.dumps(out))
    """
)


def test_plain_python_kernels_match_the_compiled_ones(general, lagrangian):
    env = {**os.environ, "HOSMC_DISABLE_JIT": "1", "PYTHONPATH": str(SRC)}
    code = PLAIN.format(tests=str(Path(__file__).parent))
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout.strip().splitlines()[-1])
    for name, plant in (("g", general), ("l", lagrangian)):
        F, G = plant.evaluate(0.0, [0.3, -1.2], [0.7, 2.0])
        # the same operations in the same order: equal to the last bit
        assert out[name] == [F.tolist(), G.tolist()]
    F_bad, counters, text = out["bad"]
    assert all(np.isnan(F_bad))
    assert counters == [1.0, 0.0, 0.0]
    assert text == "ValueError: h fails in (101, 102)"


# -- no allocation per call ---------------------------------------------------------------------------------
def test_the_kernel_allocates_nothing_per_call(lagrangian):
    numba = pytest.importorskip("numba")
    from hosmc import _jit

    if not _jit.JIT_ENABLED:
        pytest.skip("plain-Python kernels")
    from numba.core.runtime import _nrt_python, rtsys

    if not hasattr(_nrt_python, "memsys_enable_stats"):
        pytest.skip("this numba cannot count its allocations")
    was = _nrt_python.memsys_stats_enabled()
    _nrt_python.memsys_enable_stats()
    dyn = lagrangian.kernels.dynamics

    @numba.njit
    def loop(n_calls, q, qd, p, F, G, W):
        s = 0.0
        for k in range(n_calls):
            dyn(k * 1e-3, q, qd, p, F, G, W)
            s += F[0] + G[1, 1]
        return s

    args = (np.array([0.3, -1.2]), np.array([0.7, 2.0]), with_counters(lagrangian), np.zeros(2), np.zeros((2, 2)),
            np.zeros(lagrangian.n_work))  # fmt: skip
    try:
        loop(1, *args)
        counts = []
        for n_calls in (1, 500):
            before = rtsys.get_allocation_stats().alloc
            loop(n_calls, *args)
            counts.append(rtsys.get_allocation_stats().alloc - before)
    finally:
        if not was:
            _nrt_python.memsys_disable_stats()
    assert counts[0] == counts[1], counts  # only the arguments' boxing, whatever the number of calls


def _python_helper(x):
    return 2.0 * x


def F_not_compilable(t, q, qd, p, out):
    out[0] = _python_helper(p.a)  # plain Python runs it; numba cannot call a function it has not compiled


def test_a_function_numba_cannot_compile_is_named_when_compiled():
    plant = VectorPlant("g", F_not_compilable, G_ok, Params(), n=2, m=2)  # plain Python: fine
    from hosmc import _jit

    if not _jit.JIT_ENABLED:
        pytest.skip("plain-Python kernels compile nothing")
    with pytest.raises(PlantFunctionError) as info:
        plant.kernels  # noqa: B018 - the compilation is the test
    assert info.value.function == "F" and "cannot be compiled by numba" in str(info.value)


# -- the work array's matrix view ---------------------------------------------------------------------------
def test_the_lagrangian_kernel_builds_its_matrix_view_without_a_runtime_reshape(lagrangian):
    # numba's reshape calls a C helper at each use (a fifth of the arm's kernel); the kernel's view is built inline
    from hosmc import _jit

    if not _jit.JIT_ENABLED:
        pytest.skip("plain-Python kernels")
    ir = "".join(lagrangian.kernels.dynamics.inspect_llvm().values())
    assert "numba_attempt_nocopy_reshape" not in ir


def test_one_view_class_per_parameter_class(lagrangian):
    # the attribute view of the parameters is built once per dataclass, not on every construction of a plant
    other = lagrangian.with_true(b=1.5)
    assert other._view_type() is lagrangian._view_type()
    assert other._view_type()._fields == tuple(f.name for f in dataclasses.fields(Params))


def test_a_plant_built_again_from_the_same_functions_and_parameters_is_not_checked_again():
    """The construction check calls the user's functions once per functions, sizes and true parameters; new
    parameters are checked again (a function that cannot work with them is still named at construction)."""
    calls = []

    def F_counted(t, q, qd, p, out):
        calls.append(p.a)
        if p.a > 100.0:
            raise ValueError("a > 100")
        F_ok(t, q, qd, p, out)

    for _ in range(3):
        VectorPlant("counted", F_counted, G_ok, Params(), n=2, m=2, nominal=Params(a=1.0))
    assert calls == [2.0]
    VectorPlant("counted", F_counted, G_ok, Params(a=5.0), n=2, m=2)
    assert calls == [2.0, 5.0]
    for _ in range(2):  # a failed check is not remembered
        with pytest.raises(PlantFunctionError, match="a > 100"):
            VectorPlant("counted", F_counted, G_ok, Params(a=101.0), n=2, m=2)
    assert calls == [2.0, 5.0, 101.0, 101.0]
    calls.clear()
    VectorPlant("counted", F_counted, G_ok, Params(), n=2, m=2).check(q=(1.0, 0.0))  # another state: checked
    assert calls == [2.0]
