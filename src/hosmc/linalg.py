"""Small dense linear solves without allocation, for the compiled loops of vector plants.

A vector plant in the Lagrangian form ``M(q) q'' + h(q, q') = B(q) u`` gives ``F = -M^{-1} h`` and
``G = M^{-1} B``, and the per-channel controller needs ``u = G_n^{-1} w``: both are solves with an
``n x n`` matrix of a few rows (2 for an arm, 3 for a ship), once per evaluation. The matrix is never
inverted: it is factored ``P A = L U`` (Doolittle, unit lower ``L``, partial pivoting by rows) and the
right-hand sides are solved by forward and back substitution (Golub and Van Loan, *Matrix Computations*,
4th ed., 2013, Algorithms 3.2.1, 3.2.2 and 3.4.1).

Everything works in place on arrays the caller owns: the factors overwrite ``A``, the pivot rows go to a
float64 vector (so one float work array holds the matrix and its pivots), the solution overwrites the
right-hand side. Nothing is allocated, so the functions can sit in a loop run millions of times. They are
compiled with ``inline="always"`` (numba inlines them into the loop that calls them) and run unchanged as
plain Python under ``HOSMC_DISABLE_JIT=1``.

Cost in multiply-add pairs (one multiplication and one addition each): about ``n^3/3`` for
:func:`lu_factor` and ``n^2`` per right-hand side for :func:`lu_solve` (``n^2 m`` for ``m`` columns with
:func:`lu_solve_columns`), so one solve with ``m`` right-hand sides costs ``n^3/3 + n^2 m``.

Examples
--------
>>> import numpy as np
>>> from hosmc.linalg import SINGULAR_TOL, lu_factor, lu_solve
>>> A = np.array([[2.0, 1.0], [4.0, 3.0]])
>>> piv = np.zeros(2)
>>> b = np.array([3.0, 7.0])
>>> lu_factor(A, piv, SINGULAR_TOL)
True
>>> lu_solve(A, piv, b)
>>> b
array([1., 1.])
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import _jit

__all__ = ["SINGULAR_TOL", "lu_factor", "lu_solve", "lu_solve_columns"]

#: Relative pivot tolerance of the plants and the loop: a pivot with ``|pivot| <= SINGULAR_TOL * max|A|``
#: makes :func:`lu_factor` report the matrix singular (a condition number beyond about 1e12, where a
#: double-precision solution has lost nearly all its digits).
SINGULAR_TOL = 1e-12


@_jit.njit(inline="always")
def lu_factor(A: np.ndarray, piv: np.ndarray, tol: float) -> bool:
    """Factor ``P A = L U`` in place, by Doolittle's elimination with partial pivoting by rows.

    At step ``k`` the pivot is the entry of largest ``|A[i, k]|``, ``i >= k`` (the first such row on ties);
    its row is swapped with row ``k`` (whole rows, so ``L``'s stored multipliers move too), then the rows
    below are reduced. Cost: about ``n^3/3`` multiply-add pairs; no allocation.

    Parameters
    ----------
    A : ndarray of float64, shape (n, n), C-contiguous
        The matrix; overwritten by its factors: ``U`` on and above the diagonal, the multipliers of the unit
        lower ``L`` below it.
    piv : ndarray of float64, shape (n,)
        Receives the pivot row of each step, ``piv[k]`` = the row swapped with row ``k`` (a float, so that
        the caller's one float64 work array can hold it).
    tol : float
        Relative pivot tolerance (:data:`SINGULAR_TOL` for the plants and the loop) [-].

    Returns
    -------
    bool
        True when every pivot is finite and ``|pivot| > tol * max|A|`` (the maximum over the matrix as
        given, computed first); False otherwise (a singular or nearly singular matrix, or an entry that is
        not finite). On False, ``A`` and ``piv`` hold a partial factorization that must not be used.
    """
    n = A.shape[0]
    amax = 0.0
    for i in range(n):
        for j in range(n):
            a = abs(A[i, j])
            if not math.isfinite(a):
                return False
            if a > amax:
                amax = a
    thresh = tol * amax
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            a = abs(A[i, k])
            if a > big:
                big = a
                p = i
        piv[k] = float(p)
        # "not (big > thresh)" is also true for NaN; a zero matrix (thresh = 0) is singular
        if not (big > thresh) or not math.isfinite(big):
            return False
        if p != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = tmp
        akk = A[k, k]
        for i in range(k + 1, n):
            lik = A[i, k] / akk
            A[i, k] = lik
            for j in range(k + 1, n):
                A[i, j] -= lik * A[k, j]
    return True


@_jit.njit(inline="always")
def lu_solve(A: np.ndarray, piv: np.ndarray, b: np.ndarray) -> None:
    """Solve ``A x = b`` in place from the factors of :func:`lu_factor` (which must have returned True).

    Applies the row swaps to ``b``, then solves ``L y = P b`` forward and ``U x = y`` backward. Cost:
    about ``n^2`` multiply-add pairs; no allocation.

    Parameters
    ----------
    A : ndarray of float64, shape (n, n)
        The factors written by :func:`lu_factor`.
    piv : ndarray of float64, shape (n,)
        The pivot rows written by :func:`lu_factor`.
    b : ndarray of float64, shape (n,)
        The right-hand side; overwritten by the solution ``x``.
    """
    n = A.shape[0]
    for k in range(n):
        p = int(piv[k])
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(1, n):
        s = b[i]
        for j in range(i):
            s -= A[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= A[i, j] * b[j]
        b[i] = s / A[i, i]


@_jit.njit(inline="always")
def lu_solve_columns(A: np.ndarray, piv: np.ndarray, B: np.ndarray) -> None:
    """Solve ``A X = B`` in place, column by column, from the factors of :func:`lu_factor`.

    The same substitutions as :func:`lu_solve` for each of the ``m`` columns. Cost: about ``n^2 m``
    multiply-add pairs; no allocation.

    Parameters
    ----------
    A : ndarray of float64, shape (n, n)
        The factors written by :func:`lu_factor`.
    piv : ndarray of float64, shape (n,)
        The pivot rows written by :func:`lu_factor`.
    B : ndarray of float64, shape (n, m)
        The right-hand sides; overwritten by the solution ``X``.
    """
    n = A.shape[0]
    m = B.shape[1]
    for k in range(n):
        p = int(piv[k])
        if p != k:
            for c in range(m):
                tmp = B[k, c]
                B[k, c] = B[p, c]
                B[p, c] = tmp
    for c in range(m):
        for i in range(1, n):
            s = B[i, c]
            for j in range(i):
                s -= A[i, j] * B[j, c]
            B[i, c] = s
        for i in range(n - 1, -1, -1):
            s = B[i, c]
            for j in range(i + 1, n):
                s -= A[i, j] * B[j, c]
            B[i, c] = s / A[i, i]


_UNROLLED: dict[tuple[int, int], Any] = {}

#: The largest ``n`` :func:`unrolled_lu_solver` writes out (its code grows as ``n^3``).
UNROLL_MAX_N = 4


def _unrolled_source(n: int, m: int) -> str:
    """The source of ``solve(A, b, B, tol) -> bool`` for :func:`unrolled_lu_solver`: every entry a local."""
    a = [[f"a{i}_{j}" for j in range(n)] for i in range(n)]
    rhs = [[f"b{i}"] + [f"c{i}_{c}" for c in range(m)] for i in range(n)]  # b, then the columns of B
    ln = ["def solve(A, b, B, tol):"]
    ln += [f"    {a[i][j]} = A[{i}, {j}]" for i in range(n) for j in range(n)]
    ln += [f"    {rhs[i][0]} = b[{i}]" for i in range(n)]
    ln += [f"    {rhs[i][c + 1]} = B[{i}, {c}]" for i in range(n) for c in range(m)]
    ln.append("    amax = 0.0")
    for i in range(n):
        for j in range(n):
            ln += [f"    x = abs({a[i][j]})", "    if not math.isfinite(x):", "        return False",
                   "    if x > amax:", "        amax = x"]  # fmt: skip
    ln.append("    thresh = tol * amax")
    for k in range(n):
        ln += [f"    p = {k}", f"    big = abs({a[k][k]})"]
        for i in range(k + 1, n):
            ln += [f"    x = abs({a[i][k]})", "    if x > big:", "        big = x", f"        p = {i}"]
        ln += ["    if not (big > thresh) or not math.isfinite(big):", "        return False"]
        for i in range(k + 1, n):  # the swap of rows k and p, of A (all columns) and of the right-hand sides
            pairs = [(a[k][j], a[i][j]) for j in range(n)] + [(rhs[k][c], rhs[i][c]) for c in range(m + 1)]
            ln.append(f"    if p == {i}:")
            ln += [f"        {x}, {y} = {y}, {x}" for x, y in pairs]
        for i in range(k + 1, n):
            ln.append(f"    {a[i][k]} = {a[i][k]} / {a[k][k]}")
            ln += [f"    {a[i][j]} -= {a[i][k]} * {a[k][j]}" for j in range(k + 1, n)]
    for c in range(m + 1):
        x = [rhs[i][c] for i in range(n)]
        for i in range(1, n):  # L y = P b, forward
            ln += [f"    {x[i]} -= {a[i][j]} * {x[j]}" for j in range(i)]
        for i in range(n - 1, -1, -1):  # U x = y, backward
            ln += [f"    {x[i]} -= {a[i][j]} * {x[j]}" for j in range(i + 1, n)]
            ln.append(f"    {x[i]} = {x[i]} / {a[i][i]}")
    ln += [f"    b[{i}] = {rhs[i][0]}" for i in range(n)]
    ln += [f"    B[{i}, {c}] = {rhs[i][c + 1]}" for i in range(n) for c in range(m)]
    ln.append("    return True")
    return "\n".join(ln) + "\n"


def unrolled_lu_solver(n: int, m: int) -> Any:
    """``solve(A, b, B, tol) -> bool``: :func:`lu_factor` of the ``n x n`` matrix ``A`` and the solves of ``b``
    (n,) by :func:`lu_solve` and of ``B`` (n, m) by :func:`lu_solve_columns` in place, written out for these
    sizes with every entry in a local variable.

    The same operations in the same order as those three functions (the same pivots, the same singular test,
    the same bits); the row swaps are applied to the right-hand sides as the factorization makes them, the
    order :func:`lu_solve` applies them in. What it saves: the loops, the pivot rows stored as floats and read
    back as indices, and the stores and loads of the factors (the compiler keeps the locals in registers).
    ``A`` is read, not overwritten. On False (singular or not finite) ``b`` and ``B`` are untouched. Built
    once per ``(n, m)``, for ``n <= UNROLL_MAX_N``; compiled with ``inline="always"``.
    """
    key = (n, m)
    hit = _UNROLLED.get(key)
    if hit is None:
        if not 1 <= n <= UNROLL_MAX_N or m < 0:
            raise ValueError(f"unrolled_lu_solver: n must be in 1..{UNROLL_MAX_N} and m >= 0, got n={n}, m={m}")
        ns: dict[str, Any] = {"math": math}
        exec(_unrolled_source(n, m), ns)  # noqa: S102 - generated from the two sizes only
        ns["solve"].__qualname__ = ns["solve"].__name__ = f"lu_solve_{n}x{n}_{m}"
        hit = _UNROLLED[key] = _jit.njit(ns["solve"], cache=False, inline="always")
    return hit
