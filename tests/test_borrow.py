"""hosmc.borrow: arrays that count no references, and the compiled kernels of plants with several axes that use
them (no atomic reference-count operation left in a plant's dynamics, few in the vector loop)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from hosmc import _jit

pytestmark = pytest.mark.skipif(not _jit.JIT_ENABLED, reason="reference counts exist in compiled code only")


def nrt_calls(ir: str, name_part: str) -> tuple[int, int]:
    """``(increments, decrements)`` of numba's reference counts called in the body of the compiled function whose
    symbol contains ``name_part`` (its Python wrapper and cfunc wrapper left out)."""
    inc = dec = 0
    for fn in re.split(r"\n(?=define )", ir):
        symbol = re.search(r"@([\w.$]+)\(", fn.split("\n", 1)[0]) if fn.startswith("define") else None
        name = symbol.group(1) if symbol else ""
        if name_part not in name or "cpython" in name or name.startswith(("cfunc", "NRT_")):
            continue
        body = fn[: fn.find("\n}\n")]
        inc += body.count("@NRT_incref(")
        dec += body.count("@NRT_decref(")
    return inc, dec


def test_borrowed_as_is_a_c_contiguous_view_with_the_given_shape():
    from hosmc.borrow import borrowed_as

    @_jit.njit(cache=False)
    def write(W, n):
        M = borrowed_as(W, (n, n))
        for i in range(n):
            for j in range(n):
                M[i, j] = 10.0 * i + j
        return M.shape[0], M.shape[1], M.strides[0], M.strides[1]

    for fn in (write, write.py_func):
        W = np.full(3 * 3 + 3, -1.0)
        assert fn(W, 3) == (3, 3, 24, 8)
        np.testing.assert_array_equal(W, [0.0, 1.0, 2.0, 10.0, 11.0, 12.0, 20.0, 21.0, 22.0, -1.0, -1.0, -1.0])


def test_a_borrowed_table_reads_and_writes_the_same_memory():
    from hosmc.borrow import borrowed

    @_jit.njit(cache=False)
    def bump(row):
        row[0] += 1.0
        return row[0] + row[-1]

    @_jit.njit(cache=False)
    def rows(tab):
        tab = borrowed(tab)
        acc = 0.0
        for i in range(tab.shape[0]):
            acc += bump(tab[i])
        return acc

    tab = np.arange(12.0).reshape(4, 3)
    want = tab.copy()
    want[:, 0] += 1.0
    assert rows(tab) == sum(r[0] + r[-1] for r in want)
    np.testing.assert_array_equal(tab, want)


@pytest.mark.parametrize("which", ["arm", "crane", "general"])
def test_the_dynamics_kernels_count_no_references(which):
    # an evaluation of the arm's kernel made 19 increments and 34 decrements of reference counts (atomics), as
    # many as its arithmetic cost; the kernels borrow their arrays
    from dataclasses import dataclass

    from hosmc.arm import two_link_arm
    from hosmc.crane import overhead_crane
    from hosmc.vector_plant import VectorPlant

    @dataclass(frozen=True)
    class P:
        a: float = 2.0

    def F(t, q, qd, p, out):
        out[0] = -p.a * q[1]
        out[1] = -qd[0]

    def G(t, q, qd, p, out):
        out[0, 0] = 1.0
        out[1, 1] = p.a

    plant = {"arm": two_link_arm, "crane": overhead_crane,
             "general": lambda: VectorPlant("puck", F, G, P(), n=2, m=2)}[which]()  # fmt: skip
    dyn = plant.kernels.dynamics
    assert nrt_calls(dyn.inspect_llvm(dyn.signatures[0]), "dynamics") == (0, 0)


@pytest.mark.slow  # compiles the loop afresh (about 20 s); the kernels' test above covers the same rule fast
def test_the_vector_loop_counts_few_references():
    # the loop made 81 increments in its body (row views of its tables, array arguments of its stages, each an
    # atomic pair in the sample loop); what is left is its setup (the tables it unpacks, its own arrays)
    from hosmc import vector_loop as vl
    from hosmc.arm import two_link_arm

    setup = vl.prepare_vector(two_link_arm(), vl.per_channel("smc", 2), x0=((0.0, 0.0), (0.0, 0.0)), T=0.01,
                              Ts=1e-3, reference=hosmc_sines())  # fmt: skip
    loop, dyn, valid, ctrl = vl._loop_for(setup, False)
    fresh = _jit.njit(vl._vector_loop, cache=False)
    inp = vl.vector_inputs(setup)
    tr = vl.new_vector_traces(setup.n_steps + 1, 2, 2, len(type(setup.laws[0]).INFO_NAMES))
    fresh(dyn, valid, ctrl, inp, tr)
    inc, _ = nrt_calls(fresh.inspect_llvm(fresh.signatures[0]), "_vector_loop")
    assert inc <= 20


def hosmc_sines():
    import hosmc

    return (hosmc.Signal(sines=(hosmc.Sine(1.0, 1.0),)), hosmc.Signal(sines=(hosmc.Sine(1.0, 1.0, np.pi / 2),)))
