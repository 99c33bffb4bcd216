"""Arrays without reference counting, for the hot loops of plants with several axes.

numba counts the references of every array it holds: a row view (``table[i]``), a slice, an array argument of an
inlined function or of a function called through a pointer each cost an atomic increment and decrement of the
array's ``meminfo``, which the compiler does not remove across branches. In a loop that runs a few hundred
floating-point operations a sample, a few hundred of those atomics cost more than the arithmetic.

:func:`borrowed` returns the same array (the same data, shape and strides) without a ``meminfo``: every view
taken of it has none either, and numba's increment and decrement of a missing ``meminfo`` is a test of a null
pointer, no atomic operation. The array is *borrowed*: something else must own the memory (keep a reference)
for as long as the borrowed array or any view of it is used. The loops borrow only arrays their caller passes
in (which the caller holds for the whole call) or that they allocate themselves and keep until they return.
Plain Python (``HOSMC_DISABLE_JIT=1``) gets the array itself. The arithmetic is untouched: bits stay the same.
"""

from __future__ import annotations

import numpy as np
from numba.core import types as nb_types
from numba.core.imputils import impl_ret_untracked
from numba.extending import intrinsic, overload
from numba.np.arrayobj import make_array, populate_array

__all__ = ["borrowed", "borrowed_as", "kept"]


def borrowed(a: np.ndarray) -> np.ndarray:
    """``a`` as an array that counts no references (compiled); ``a`` itself in plain Python.

    The caller must keep the owner of ``a``'s memory alive while the result is used (see the module docstring).
    """
    return a


@intrinsic
def _borrowed(typingctx, a):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN202, ARG001 - numba API
    """:func:`borrowed` in compiled code: the array struct of ``a`` with a null ``meminfo`` and ``parent``."""
    if not isinstance(a, nb_types.Array):
        return None
    sig = a(a)

    def codegen(context, builder, sig, args):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN202
        ary = make_array(sig.args[0])(context, builder, args[0])
        out = make_array(sig.return_type)(context, builder)
        nd = sig.args[0].ndim
        shape = [builder.extract_value(ary.shape, i) for i in range(nd)]
        strides = [builder.extract_value(ary.strides, i) for i in range(nd)]
        populate_array(out, data=ary.data, shape=shape, strides=strides, itemsize=ary.itemsize, meminfo=None)
        return impl_ret_untracked(context, builder, sig.return_type, out._getvalue())

    return sig, codegen


@overload(borrowed, inline="always")
def _borrowed_overload(a):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN202
    return lambda a: _borrowed(a)


def borrowed_as(a: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """The first ``prod(shape)`` items of the C-contiguous ``a`` as a borrowed C-contiguous array of ``shape``.

    A kernel that knows its sizes (constants of its closure) gives them here: the compiler then sees the shape
    as constants, unrolls the loops over it and drops the bounds checks it proves. Compiled, ``a`` must hold
    at least ``prod(shape)`` items (not checked); plain Python reshapes (and checks).
    """
    return a.reshape(-1)[: int(np.prod(shape))].reshape(shape)


@intrinsic
def _borrowed_as(typingctx, a, shape):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN202, ARG001 - numba API
    """:func:`borrowed_as` in compiled code: the data of ``a``, the given shape, C strides, no ``meminfo``."""
    if not (isinstance(a, nb_types.Array) and a.layout == "C" and isinstance(shape, nb_types.UniTuple)
            and isinstance(shape.dtype, nb_types.Integer)):  # fmt: skip
        return None
    sig = a.copy(ndim=shape.count, layout="C")(a, shape)

    def codegen(context, builder, sig, args):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN202
        ary = make_array(sig.args[0])(context, builder, args[0])
        out = make_array(sig.return_type)(context, builder)
        dims = [context.cast(builder, builder.extract_value(args[1], i), shape.dtype, nb_types.intp)
                for i in range(shape.count)]  # fmt: skip
        strides = []
        step = context.get_constant(nb_types.intp, context.get_abi_sizeof(context.get_data_type(a.dtype)))
        for d in reversed(dims):
            strides.insert(0, step)
            step = builder.mul(step, d)
        populate_array(out, data=ary.data, shape=dims, strides=strides, itemsize=ary.itemsize, meminfo=None)
        return impl_ret_untracked(context, builder, sig.return_type, out._getvalue())

    return sig, codegen


@overload(borrowed_as, inline="always")
def _borrowed_as_overload(a, shape):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN202
    return lambda a, shape: _borrowed_as(a, shape)


def kept(owners: object) -> None:
    """Mark ``owners`` (an array or a tuple of arrays) as used here: numba releases a variable after its last
    use, so a loop that borrows arrays it allocated calls this before each of its returns, which keeps the memory
    its borrowed arrays point into alive up to there. Emits no code."""


@intrinsic
def _kept(typingctx, owners):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN202, ARG001 - numba API
    sig = nb_types.none(owners)

    def codegen(context, builder, sig, args):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN202, ARG001
        return context.get_dummy_value()

    return sig, codegen


@overload(kept, inline="always")
def _kept_overload(owners):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN202
    return lambda owners: _kept(owners)
