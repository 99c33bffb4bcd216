"""The loop of a plant with several axes under a multivariable law: the vector loop with a joint control stage.

:mod:`hosmc.vector_loop` runs the per-channel laws in its control stage ``control_channels``. A multivariable
law (:mod:`hosmc.controllers.multivariable`) needs every channel at once, so its stage,
:func:`control_joint`, takes the same arguments and hands the whole sample to the law's step. The loop body is
not copied: :func:`hosmc.vector_loop._vector_loop`'s code object is rebound to globals in which
``control_channels`` names :func:`control_joint` (as :mod:`hosmc.batch` rebinds its loop), and compiled twice
like the vector loop: once with first-class plant and law functions, cached on disk (:data:`joint_loop`), and
once specialised to the plant and the law (:data:`joint_loop_specialized`, the default, cached on disk per plant
and law by :mod:`hosmc.specialize_cache`). Sensing, references, actuators,
integration and the stopping rules are therefore the vector loop's, operation for operation.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import _jit
from . import vector_loop as _vl
from .controllers.multivariable import counted_mv_step, mv_kernel_of, mv_njit_step_of
from .decoupling import any_limited, previous_virtual, solve_decoupled
from .loop_rules import is_float_error
from .results import Reason

__all__ = ["control_joint", "joint_loop", "joint_loop_specialized", "joint_loop_for", "py_safe_joint"]

_OK = int(Reason.OK)
_CTRL_RAISED = int(Reason.CONTROLLER_RAISED)


@_jit.njit(inline="always")
def control_joint(
    dyn: Any, ctrl: Any, t: float, Ts: float, qh: np.ndarray, qdh: np.ndarray, R: np.ndarray, p_nom: np.ndarray,
    cp: np.ndarray, cstate: np.ndarray, u_prev: np.ndarray, last: bool, Fn: np.ndarray, Gn: np.ndarray,
    Gp: np.ndarray, W: np.ndarray, A: np.ndarray, piv: np.ndarray, w: np.ndarray, u: np.ndarray,
    infos: np.ndarray,
) -> int:  # fmt: skip
    """One sample of a multivariable law through the nominal decoupling; the arguments and the result are those
    of :func:`hosmc.vector_loop.control_channels`.

    ``F_n, G_n`` at the controller's view ``qh, qdh``; the law's step ``ctrl`` (:data:`hosmc.controllers.
    multivariable.MV_STEP_SIG`) gets every channel's parameters ``cp``, state ``cstate`` (advanced in place
    unless ``last``: the sample whose control is recorded but never applied steps a copy), reference ``R``,
    ``F_n`` and the previous control in channel coordinates
    (:func:`hosmc.decoupling.previous_virtual`), and writes ``w`` and ``infos``; then ``u = G_n^-1 w``
    (:func:`hosmc.decoupling.solve_decoupled`). A step that raised leaves the error counter after row 0's
    fields up: ``w``, ``infos`` and ``u`` are NaN and the code ``Reason.CONTROLLER_RAISED``.
    """
    n = qh.shape[0]
    n_info = infos.shape[1]
    e_ctrl = cp.shape[1] - 1  # the controller error counter (hosmc.controllers.multivariable.counted_mv_step)
    limited = any_limited(u_prev, u)  # u holds the previous command until the solve
    dyn(t, qh, qdh, p_nom, Fn, Gn, W)
    # the previous control in channel coordinates (hosmc.decoupling.previous_virtual), in u (free until the solve)
    for i in range(n):
        u[i] = previous_virtual(i, limited, Gp, u_prev, w)
    if last:
        ctrl(cp, cstate.copy(), t, Ts, qh, qdh, R, Fn, u, w, infos)
    else:
        ctrl(cp, cstate, t, Ts, qh, qdh, R, Fn, u, w, infos)
    code = _OK
    if cp[0, e_ctrl] != 0.0:  # the law raised
        code = _CTRL_RAISED
        for i in range(n):
            w[i] = math.nan
            for j in range(n_info):
                infos[i, j] = math.nan
    return solve_decoupled(code, p_nom, Gn, Gp, w, A, piv, u)


_joint_loop_py = _vl.loop_with_stage(control_joint, "_joint_loop")
#: The joint loop compiled once for every plant and multivariable law (first-class function arguments),
#: cached on disk.
joint_loop = _jit.njit(_joint_loop_py)
#: The same loop specialised per plant and law (callees inlined): called by the generated modules of
#: :mod:`hosmc.specialize_cache`, which cache it on disk.
joint_loop_specialized = _jit.njit(_joint_loop_py, cache=False, inline="always")


def py_safe_joint(step: Any) -> Any:
    """Plain-Python mode only: a multivariable step whose float errors give NaN (as compiled IEEE arithmetic
    does), any other exception the law's error (the counter stays up; its text in ``safe.errors``); the rule
    of :func:`hosmc.loop_rules.py_safe` for the multivariable signature."""
    errors: list[str] = []

    def safe(cp, state, t, dt, q, q_dot, R, F_n, w_prev, w, info):  # noqa: ANN001, ANN202 - the step's arguments
        e = cp.shape[1] - 1
        count = cp[0, e]
        try:
            return step(cp, state, t, dt, q, q_dot, R, F_n, w_prev, w, info)
        except Exception as err:  # noqa: BLE001 - a law's step: any failure becomes the run's status
            if is_float_error(err):
                cp[0, e] = count
                w[:] = math.nan
            else:
                errors.append(f"{type(err).__name__}: {err}")
            return math.nan

    safe.errors = errors  # type: ignore[attr-defined]
    return safe


def joint_loop_for(setup: Any, specialize: bool) -> tuple[Any, Any, Any, Any]:
    """``(loop, dynamics, valid, step)`` of a :class:`hosmc.vector_loop.VectorSetup` whose laws are
    multivariable (what :func:`hosmc.vector_loop._loop_for` returns for a per-channel law): the cached loop with
    first-class functions, or the loop specialised to the plant's kernels and the law.

    Raises
    ------
    ParameterError
        The law's joint gains differ between channels (:meth:`~hosmc.controllers.multivariable.
        MultivariableLaw.check_channels`; a setup from :func:`hosmc.vector_loop.prepare_vector` was refused
        there already).
    """
    cls = type(setup.laws[0])
    cls.check_channels(setup.laws)
    kern = setup.plant.kernels
    if not _jit.JIT_ENABLED:
        return _joint_loop_py, kern.dynamics, kern.valid, py_safe_joint(counted_mv_step(cls))
    if specialize:
        return joint_loop_specialized, kern.dynamics, kern.valid, mv_njit_step_of(cls)
    return (joint_loop, *_vl._first_class(kern), mv_kernel_of(cls))


_vl.LAW_LOOPS["multivariable"] = joint_loop_for
