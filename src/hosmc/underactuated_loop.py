"""The loop of a plant with fewer inputs than axes: the vector loop with a control stage for one law on the
whole state.

:mod:`hosmc.vector_loop` runs the per-channel laws through the nominal decoupling, which needs ``m = n``. An
underactuated law (:mod:`hosmc.controllers.underactuated`) reads every axis and gives the ``m`` inputs itself,
so its stage, :func:`control_underactuated`, takes the same arguments as
:func:`hosmc.vector_loop.control_channels` and hands the whole sample to the law's step. The loop body is not
copied: :func:`hosmc.vector_loop._vector_loop`'s code object is rebound to globals in which
``control_channels`` names :func:`control_underactuated` (as :mod:`hosmc.joint_loop` does for the
multivariable laws), and compiled twice: with first-class plant and law functions, cached on disk
(:data:`underactuated_loop`), and specialised to the plant and the law (:data:`underactuated_loop_specialized`,
the default, cached on disk per plant and law by :mod:`hosmc.specialize_cache`).
Sensing, references, actuators, integration and the stopping rules are the vector loop's, operation for
operation.

What the loop records for such a law: ``w`` is ``G_n u``, the input seen in the axes' coordinates through the
nominal input map; the law's signals are one row (``ctrl.NAME`` is a 1-D signal).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import _jit
from . import vector_batch as _vb
from . import vector_loop as _vl
from .controllers.underactuated import counted_ua_step, ua_kernel_of, ua_njit_step_of
from .loop_rules import is_float_error
from .plant import N_ERROR_SLOTS
from .results import Reason

__all__ = [
    "control_underactuated", "underactuated_loop", "underactuated_loop_specialized", "underactuated_loop_for",
    "py_safe_underactuated", "underactuated_batch_kernels", "batch_parallel_specialized", "batch_serial_specialized",
]  # fmt: skip

_OK = int(Reason.OK)
_CTRL_RAISED = int(Reason.CONTROLLER_RAISED)
_USER0 = int(Reason.F_RAISED)


@_jit.njit(inline="always")
def control_underactuated(
    dyn: Any, ctrl: Any, t: float, Ts: float, qh: np.ndarray, qdh: np.ndarray, R: np.ndarray, p_nom: np.ndarray,
    cp: np.ndarray, cstate: np.ndarray, u_prev: np.ndarray, last: bool, Fn: np.ndarray, Gn: np.ndarray,
    Gp: np.ndarray, W: np.ndarray, A: np.ndarray, piv: np.ndarray, w: np.ndarray, u: np.ndarray,
    infos: np.ndarray,
) -> int:  # fmt: skip
    """One sample of an underactuated law; the arguments and the result are those of
    :func:`hosmc.vector_loop.control_channels` (``Gp, A, piv`` unused: there is no decoupling).

    ``F_n, G_n`` at the controller's view ``qh, qdh``; the law's step ``ctrl``
    (:data:`hosmc.controllers.underactuated.UA_STEP_SIG`) gets its parameters ``cp[0]``, its state
    ``cstate[0]`` (advanced in place unless ``last``: the sample whose control is recorded but never applied
    steps a copy), the reference ``R``, ``F_n``, ``G_n`` and the previous limited input ``u_prev``, and writes
    ``u`` and ``infos[0]`` (the other rows are NaN). ``w = G_n u``. A step that raised leaves its error counter
    up: ``u``, ``w`` and the info are NaN and the code ``Reason.CONTROLLER_RAISED``; a nominal model that raised
    gives ``Reason.F_RAISED`` / ``Reason.G_RAISED`` with NaN inputs.
    """
    n = qh.shape[0]
    m = u.shape[0]
    n_info = infos.shape[1]
    e_ctrl = cp.shape[1] - 1  # the controller error counter (hosmc.controllers.underactuated.counted_ua_step)
    dyn(t, qh, qdh, p_nom, Fn, Gn, W)
    info = infos[0]
    if last:
        ctrl(cp[0], cstate[0].copy(), t, Ts, qh, qdh, R, Fn, Gn, u_prev, u, info)
    else:
        ctrl(cp[0], cstate[0], t, Ts, qh, qdh, R, Fn, Gn, u_prev, u, info)
    for i in range(1, n):
        for j in range(n_info):
            infos[i, j] = math.nan
    code = _OK
    e_nom = p_nom.shape[0] - N_ERROR_SLOTS
    if p_nom[e_nom] != 0.0:  # the nominal model raised: the inputs are undefined
        code = _USER0
    elif p_nom[e_nom + 1] != 0.0:
        code = _USER0 + 1
    elif cp[0, e_ctrl] != 0.0:  # the law raised
        code = _CTRL_RAISED
    if code != _OK:
        for j in range(m):
            u[j] = math.nan
        for j in range(n_info):
            info[j] = math.nan
    for i in range(n):
        a = 0.0
        for j in range(m):
            a += Gn[i, j] * u[j]
        w[i] = a
    return code


_underactuated_loop_py = _vl.loop_with_stage(control_underactuated, "_underactuated_loop")
#: The loop compiled once for every plant and underactuated law (first-class function arguments), cached on disk.
underactuated_loop = _jit.njit(_underactuated_loop_py)
#: The same loop specialised per plant and law (callees inlined): called by the generated modules of
#: :mod:`hosmc.specialize_cache`, which cache it on disk.
underactuated_loop_specialized = _jit.njit(_underactuated_loop_py, cache=False, inline="always")


def py_safe_underactuated(step: Any) -> Any:
    """Plain-Python mode only: an underactuated step whose float errors give NaN (as compiled IEEE arithmetic
    does), any other exception the law's error (the counter stays up; its text in ``safe.errors``); the rule
    of :func:`hosmc.loop_rules.py_safe` for this signature."""
    errors: list[str] = []

    def safe(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN202 - the step's arguments
        e = cp.shape[0] - 1
        count = cp[e]
        try:
            return step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info)
        except Exception as err:  # noqa: BLE001 - a law's step: any failure becomes the run's status
            if is_float_error(err):
                cp[e] = count
                u[:] = math.nan
            else:
                errors.append(f"{type(err).__name__}: {err}")
            return math.nan

    safe.errors = errors  # type: ignore[attr-defined]
    return safe


def underactuated_loop_for(setup: Any, specialize: bool) -> tuple[Any, Any, Any, Any]:
    """``(loop, dynamics, valid, step)`` of a :class:`hosmc.vector_loop.VectorSetup` whose law is underactuated:
    the cached loop with first-class functions, or the loop specialised to the plant's kernels and the law."""
    cls = type(setup.laws[0])
    kern = setup.plant.kernels
    if not _jit.JIT_ENABLED:
        return _underactuated_loop_py, kern.dynamics, kern.valid, py_safe_underactuated(counted_ua_step(cls))
    if specialize:
        return underactuated_loop_specialized, kern.dynamics, kern.valid, ua_njit_step_of(cls)
    return (underactuated_loop, *_vl._first_class(kern), ua_kernel_of(cls))


# -- batches: the vector batch's kernels around this loop ----------------------------------------------------
_batch_parallel, _batch_serial, batch_parallel_specialized, batch_serial_specialized = _vb.batch_kernels_with_loop(
    underactuated_loop, underactuated_loop_specialized, "_underactuated_batch"
)


def underactuated_batch_kernels(setups: Any) -> tuple[Any, Any, Any]:
    """``(parallel kernel, serial kernel, step)`` for :func:`hosmc.vector_batch.run_vector_batch` when the
    setups' law is underactuated: the batch kernels around :data:`underactuated_loop` and the law's
    first-class step (a run in a batch gives the bits of the same run alone)."""
    return _batch_parallel, _batch_serial, ua_kernel_of(type(setups[0].laws[0]))


_vl.LAW_LOOPS["underactuated"] = underactuated_loop_for
_vb.BATCH_KERNELS["underactuated"] = underactuated_batch_kernels
