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
