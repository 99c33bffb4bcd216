"""hosmc.linalg: the in-place LU factorization and solves against numpy.linalg.solve, compiled and as plain
Python, and the cases it must refuse (singular, nearly singular, not finite)."""

from __future__ import annotations

import numpy as np
import pytest

from hosmc import _jit
from hosmc.linalg import SINGULAR_TOL, lu_factor, lu_solve, lu_solve_columns

# the same functions compiled and as plain Python (py_func: the source numba compiled)
PATHS = {"compiled": (lu_factor, lu_solve, lu_solve_columns)}
if _jit.JIT_ENABLED:
    PATHS["python"] = (lu_factor.py_func, lu_solve.py_func, lu_solve_columns.py_func)


def well_conditioned(rng: np.random.Generator, n: int) -> np.ndarray:
    """A random matrix with condition number below 1e3 (rows shuffled so that pivoting matters)."""
    while True:
        A = rng.standard_normal((n, n))
        if np.linalg.cond(A) < 1e3:
            return A


@pytest.mark.parametrize("path", sorted(PATHS))
@pytest.mark.parametrize("n", range(1, 7))
def test_solves_agree_with_numpy(path, n):
    factor, solve, solve_cols = PATHS[path]
    rng = np.random.default_rng(100 + n)
    for _ in range(20):
        A = well_conditioned(rng, n)
        b = rng.standard_normal(n)
        B = rng.standard_normal((n, 3))
        LU, piv = A.copy(), np.full(n, -1.0)
        assert factor(LU, piv, SINGULAR_TOL) is True
        x = b.copy()
        solve(LU, piv, x)
        X = B.copy()
        solve_cols(LU, piv, X)
        cond = np.linalg.cond(A)
        np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=0, atol=1e-13 * cond * max(1.0, abs(x).max()))
        np.testing.assert_allclose(X, np.linalg.solve(A, B), rtol=0, atol=1e-13 * cond * max(1.0, abs(X).max()))
        # the factors themselves: P A = L U with the recorded row swaps
        L = np.tril(LU, -1) + np.eye(n)
        U = np.triu(LU)
        PA = A.copy()
        for k in range(n):
            p = int(piv[k])
            assert k <= p < n
            PA[[k, p]] = PA[[p, k]]
        np.testing.assert_allclose(L @ U, PA, rtol=0, atol=1e-14 * abs(A).max() * n)
        assert np.all(abs(np.tril(LU, -1)) <= 1.0)  # partial pivoting: multipliers at most 1 in magnitude


@pytest.mark.parametrize("path", sorted(PATHS))
def test_pivot_is_the_largest_entry_first_on_ties(path):
    factor = PATHS[path][0]
    piv = np.zeros(3)
    A = np.array([[1.0, 2.0, 0.0], [-3.0, 1.0, 1.0], [3.0, 0.0, 2.0]])
    assert factor(A, piv, SINGULAR_TOL)
    assert piv[0] == 1.0  # |-3| = |3|: the first of the two rows
    A = np.array([[2.0, 0.0], [-2.0, 1.0]])
    assert factor(A, piv[:2], SINGULAR_TOL)
    assert piv[0] == 0.0  # a tie with the diagonal keeps the row in place


@pytest.mark.parametrize("path", sorted(PATHS))
@pytest.mark.parametrize(
    "A",
    [
        np.zeros((2, 2)),
        np.array([[1.0, 2.0], [2.0, 4.0]]),  # rank 1
        np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]),  # rank 2 (the pivot is rounding noise)
        np.array([[1.0, 1.0], [1.0, 1.0 + 1e-14]]),  # nearly singular: pivot 1e-14 <= 1e-12 * max|A|
        np.diag([1e6, 1e-7]),  # pivot 1e-7 <= 1e-12 * 1e6: the scale is the matrix's own
    ],
    ids=["zero", "rank1", "rank2", "near", "scaled"],
)
def test_singular_and_nearly_singular_are_refused(path, A):
    factor = PATHS[path][0]
    assert factor(A.copy(), np.zeros(A.shape[0]), SINGULAR_TOL) is False


@pytest.mark.parametrize("path", sorted(PATHS))
def test_the_tolerance_is_relative_to_the_matrix(path):
    factor = PATHS[path][0]
    # the same nearly-singular shape at any scale: refused at every scale, accepted with a looser test
    for scale in (1e-200, 1.0, 1e200):
        A = scale * np.array([[1.0, 1.0], [1.0, 1.0 + 1e-14]])
        assert factor(A.copy(), np.zeros(2), SINGULAR_TOL) is False
        assert factor(A.copy(), np.zeros(2), 1e-15) is True
    # a well-scaled tiny matrix is fine (no absolute threshold)
    assert factor(1e-300 * np.eye(3), np.zeros(3), SINGULAR_TOL) is True


@pytest.mark.parametrize("path", sorted(PATHS))
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("where", [(0, 0), (1, 0), (2, 2), (0, 2)])
def test_non_finite_entries_are_refused(path, bad, where):
    factor = PATHS[path][0]
    A = np.eye(3) + 0.1
    A[where] = bad
    assert factor(A, np.zeros(3), SINGULAR_TOL) is False
