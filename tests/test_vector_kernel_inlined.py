"""The dynamics kernel of a plant with several axes is inlined by LLVM into a loop that calls it directly.

A specialised loop evaluates the kernel five times a sample; a real call passes its seven arrays field by field
and cost about 40 % of the crane's kernel. The inlining must be LLVM's (``forceinline``), not numba's IR inlining,
whose compile time grows with every call site.
"""

from __future__ import annotations

import numpy as np
import pytest

from hosmc import _jit
from hosmc.crane import overhead_crane
from hosmc.simulator import with_error_counters

pytestmark = pytest.mark.skipif(not _jit.JIT_ENABLED, reason="numba's JIT is disabled")


def test_the_dynamics_kernel_leaves_no_call_in_a_loop_that_calls_it_directly():
    plant = overhead_crane()
    dyn = plant.kernels.dynamics

    @_jit.njit(cache=False)
    def twice(q, qd, p, F, G, W):  # the loop's pattern: the kernel as a global, called at several stages
        dyn(0.0, q, qd, p, F, G, W)
        dyn(1e-4, q, qd, p, F, G, W)
        return F[0] + G[0, 0]

    n, m = plant.n, plant.m
    q, qd = np.array([0.1, 0.05]), np.array([0.0, 0.0])
    p = with_error_counters(plant.p_true)
    F, G, W = np.empty(n), np.empty((n, m)), np.zeros(max(int(plant.n_work), 1))
    value = twice(q, qd, p, F, G, W)
    assert np.isfinite(value) and value != 0.0  # the kernel ran: the crane's G[0, 0] is 1 / M > 0
    (sig,) = dyn.signatures
    callee = dyn.overloads[sig].fndesc.mangled_name
    (caller_sig,) = twice.signatures
    ir = twice.inspect_llvm(caller_sig)
    calls = [line for line in ir.splitlines() if "call " in line and f"@{callee}(" in line]
    assert not calls, calls[:1]
