"""Levant's arbitrary-order robust exact differentiator, explicit Euler and homogeneous (Livne-Levant) steps.

For a signal ``f`` whose ``(n+1)``-th derivative is bounded by ``L``, the differentiator of order ``n``
estimates ``f, f', ..., f^(n)`` by ``z_0, ..., z_n`` with the recursive form (Levant 2003, Eq. 5)::

    v_{-1} = f
    v_i    = -lam_{n-i} L^(1/(n-i+1)) |z_i - v_{i-1}|^((n-i)/(n-i+1)) sgn(z_i - v_{i-1}) + z_{i+1},  i < n
    v_n    = -lam_0 L sgn(z_n - v_{n-1})
    z_i'   = v_i

with Levant's coefficients ``lam = (1.1, 1.5, 2, 3, 5, 8)`` for orders up to 5. In continuous time it is exact
after a finite transient. Sampled at period ``tau`` without noise its error is ``|z_i - f^(i)| ~ L tau^(n-i+1)``;
with measurement noise of amplitude ``eps`` it is ``~ L^(i/(n+1)) eps^((n-i+1)/(n+1))``, the best possible
orders for any differentiator (Levant 2003, Theorem 6).

Two discrete steps from ``t_k`` to ``t_k + tau`` are provided, every right-hand side evaluated at ``t_k``:

* ``"euler"``: ``z_i += tau v_i``, the textbook implementation;
* ``"homogeneous"``: ``z_i += tau v_i + sum_{j=2}^{n-i} tau^j / j! z_{i+j}``, the Taylor terms of Livne and
  Levant (2014), which make the discrete system homogeneous so that the sampled accuracy orders above
  hold for the discrete differentiator itself.

Both are compiled kernels over a state array that holds the ``n + 1`` estimates and the ``n + 1`` gains
``lam_m L^(1/(m+1))`` (:func:`levant_gains`, computed once per run); ``differentiate`` runs one over a
sampled signal.

References
----------
A. Levant, "Higher-order sliding modes, differentiation and output-feedback control", International
Journal of Control 76(9-10), 2003, pp. 924-941.
M. Livne, A. Levant, "Proper discretization of homogeneous differentiators", Automatica 50(8), 2014,
pp. 2007-2014.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit
from ..validation import check_choice, check_integer, check_number

__all__ = ["LAMBDA", "MAX_ORDER", "DISCRETIZATIONS", "levant_gains", "levant_step", "differentiate"]

#: Levant's recursive coefficients ``lam_0 .. lam_5`` (Levant 2003), valid for orders up to 5.
LAMBDA = np.array([1.1, 1.5, 2.0, 3.0, 5.0, 8.0])
#: Highest order with published coefficients.
MAX_ORDER = 5
#: Discrete steps by name, as the kernels encode them.
DISCRETIZATIONS = {"euler": 0, "homogeneous": 1}


@njit(inline="always")
def _hom_pow(a: float, m: int) -> float:
    """``a^(m/(m+1))`` for ``a >= 0``, the power of the order-``m`` equation.

    The exponents 1/2 and 3/4 are taken with square roots, which cost a few ns where ``pow`` costs tens
    and are within 2 ulp of it; the others with ``pow``.
    """
    if m == 1:
        return math.sqrt(a)
    if m == 3:
        r = math.sqrt(a)
        return r * math.sqrt(r)
    return a ** (m / (m + 1.0))


@njit(inline="always")  # a call left to LLVM was not inlined into the 3-sliding controllers' kernels (+8 %)
def _sgn_pow(w: float, m: int) -> float:
    """``|w|^(m/(m+1)) sgn(w)`` (0 at ``w = 0``)."""
    if w > 0.0:
        return _hom_pow(w, m)
    if w < 0.0:
        return -_hom_pow(-w, m)
    return 0.0


@njit(inline="always")
def levant_gains(z: np.ndarray, koff: int, n: int, L: float) -> None:
    """Write the gains ``k_m = lam_m L^(1/(m+1))``, ``m = 0 .. n``, of an order-``n`` differentiator to
    ``z[koff : koff + n + 1]`` (``k_0 = lam_0 L``).

    They depend on ``L`` alone, so a run computes them once, at its first sample, rather than ``n``
    powers per sample in :func:`levant_step`.

    Parameters
    ----------
    z : ndarray
        The array that holds the gains (a differentiator's state, after its estimates).
    koff, n : int
        Offset of ``k_0`` in ``z`` and the differentiator order.
    L : float
        Bound of ``|f^(n+1)|`` [f-units / s^(n+1)].
    """
    for m in range(n + 1):
        z[koff + m] = LAMBDA[m] * L ** (1.0 / (m + 1))


@njit
def levant_step(z: np.ndarray, off: int, n: int, f: float, tau: float, koff: int, mode: int) -> None:
    """Advance the differentiator state ``z[off : off + n + 1]`` over one period ``tau`` in place.

    Parameters
    ----------
    z : ndarray
        Holds the estimates ``z_i ~ f^(i)`` at ``t_k`` in ``z[off + i]``, ``i = 0 .. n``; overwritten with
        those at ``t_k + tau``. (An offset, so that a controller can keep a differentiator inside its state.)
        Also holds the gains of :func:`levant_gains` at ``z[koff + m]``, ``m = 0 .. n``.
    off, n : int
        Offset of ``z_0`` in ``z`` and the differentiator order.
    f : float
        The measured signal at ``t_k``.
    tau : float
        Sample period [s].
    koff : int
        Offset of the gain ``k_0`` in ``z``.
    mode : int
        0 explicit Euler, 1 homogeneous with Taylor terms (:data:`DISCRETIZATIONS`).
    """
    # One pass from the lowest index: v_i needs z_i, z_{i+1} and v_{i-1}, and the Taylor terms of z_i read
    # only higher indices, so every right-hand side still sees the values at t_k when it is used.
    prev = f
    for i in range(n + 1):
        w = z[off + i] - prev
        m = n - i  # the i-th equation has the homogeneity of an order-m differentiator
        if m > 0:
            v = -z[koff + m] * _sgn_pow(w, m) + z[off + i + 1]
        else:
            v = -z[koff] * (1.0 if w > 0.0 else (-1.0 if w < 0.0 else 0.0))
        acc = z[off + i] + tau * v
        if mode == 1:
            c = tau
            for j in range(2, m + 1):
                c = c * tau / j  # tau^j / j!
                acc += c * z[off + i + j]
        z[off + i] = acc
        prev = v


def differentiate(
    f: np.ndarray,
    tau: float,
    *,
    order: int,
    L: float,
    discretization: str = "homogeneous",
    z0: np.ndarray | None = None,
) -> np.ndarray:
    """Run the differentiator over samples ``f_k = f(t_0 + k tau)``; return the estimates at every sample.

    Parameters
    ----------
    f : array_like, shape (N,)
        The sampled signal.
    tau : float
        Sample period [s].
    order : int
        Differentiator order ``n`` (1 to :data:`MAX_ORDER`): estimates ``f, ..., f^(n)``.
    L : float
        Bound of ``|f^(n+1)|``, > 0.
    discretization : {"homogeneous", "euler"}
        The discrete step (module docstring).
    z0 : array_like, shape (n + 1,), optional
        Initial estimates; default ``[f_0, 0, ..., 0]``.

    Returns
    -------
    ndarray, shape (N, n + 1)
        Row ``k`` holds ``z_0 .. z_n`` at ``t_k`` (before the sample ``f_k`` is used).

    Examples
    --------
    >>> import numpy as np
    >>> from hosmc.estimators.levant import differentiate
    >>> t = np.arange(0.0, 10.0, 1e-3)
    >>> z = differentiate(np.sin(t), 1e-3, order=2, L=2.0)
    >>> bool(abs(z[-1, 1] - np.cos(t[-1])) < 1e-3)
    True
    """
    owner = "Levant differentiator"
    n = check_integer(owner, "order", order, lo=1, hi=MAX_ORDER)
    tau = check_number(owner, "tau", tau, lo=0.0, lo_open=True)
    L = check_number(owner, "L", L, lo=0.0, lo_open=True)
    mode = DISCRETIZATIONS[check_choice(owner, "discretization", discretization, DISCRETIZATIONS)]
    f = np.ascontiguousarray(f, dtype=np.float64)
    if f.ndim != 1 or len(f) == 0:
        raise ValueError(f"{owner}: 'f' must be a non-empty 1-D array, got shape {f.shape}")
    z = np.zeros(n + 1)
    z[0] = f[0]
    if z0 is not None:
        z = np.array(z0, dtype=np.float64)
        if z.shape != (n + 1,) or not np.all(np.isfinite(z)):
            raise ValueError(f"{owner}: 'z0' must be {n + 1} finite numbers, got {z0!r}")
    return _run(f, tau, L, mode, np.concatenate((z, np.zeros(n + 1))))


@njit
def _run(f: np.ndarray, tau: float, L: float, mode: int, z: np.ndarray) -> np.ndarray:
    """``z`` holds the initial estimates, then room for the gains."""
    n = len(z) // 2 - 1
    levant_gains(z, n + 1, n, L)
    out = np.empty((len(f), n + 1))
    for k in range(len(f)):
        out[k] = z[: n + 1]
        levant_step(z, 0, n, f[k], tau, n + 1, mode)
    return out
