"""Batches of runs under a multivariable law: :mod:`hosmc.vector_batch`'s kernel with the joint loop in each run.

:mod:`hosmc.vector_batch` builds its parallel and serial kernels from one body whose loop is the global
``_LOOP``. Here that body reads :data:`hosmc.joint_loop.joint_loop` (the cached, first-class joint loop) and
:data:`hosmc.joint_loop.joint_loop_specialized` (the disk-cached specialised loop's) where it reads the vector
loop, so a batch of multivariable runs packs, runs and measures every run
exactly as the vector batch does, and a run in a batch gives the bits of the same run alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from . import vector_batch as _vb
from .controllers.multivariable import mv_kernel_of
from .joint_loop import joint_loop, joint_loop_specialized

__all__ = ["joint_batch_kernels", "batch_parallel_specialized", "batch_serial_specialized"]

# the vector batch's body, reading the joint loop where it reads the vector loop (first-class and specialised:
# the latter for the disk-cached modules of hosmc.specialize_cache)
_batch_parallel, _batch_serial, batch_parallel_specialized, batch_serial_specialized = _vb.batch_kernels_with_loop(
    joint_loop, joint_loop_specialized, "_joint_batch"
)


def joint_batch_kernels(setups: Sequence[Any]) -> tuple[Any, Any, Any]:
    """``(parallel kernel, serial kernel, step)`` for :func:`hosmc.vector_batch.run_vector_batch` when the
    setups' law is multivariable: the batch kernels around the joint loop and the law's first-class step.

    Raises
    ------
    ParameterError
        A setup whose joint gains differ between channels
        (:meth:`hosmc.controllers.multivariable.MultivariableLaw.check_channels`).
    """
    cls = type(setups[0].laws[0])
    for s in setups:
        cls.check_channels(s.laws)
    return _batch_parallel, _batch_serial, mv_kernel_of(cls)


_vb.BATCH_KERNELS["multivariable"] = joint_batch_kernels
