"""Implicit (Acary-Brogliato) discretisation of set-valued sign laws: the one-step solutions.

A sliding variable driven by ``sigma' = f - K sgn(sigma)`` and sampled with period ``tau`` chatters under
the explicit law ``sgn(sigma_k)``: the discrete closed loop overshoots ``sigma = 0`` at every sample by up to
``tau K``. The implicit law instead picks the element ``xi`` of the set-valued ``Sgn(sigma_{k+1})`` that is
consistent with a one-step prediction of the loop::

    sigma_{k+1} = a_k - tau K xi_k,   xi_k in Sgn(sigma_{k+1}),   a_k = sigma_k + tau f_k (the free motion)

whose unique solution is the projection ``xi_k = proj_[-1,1](a_k / (tau K))``: inside the band
``|a_k| <= tau K`` the prediction lands exactly on ``sigma_{k+1} = 0`` with ``|xi_k| <= 1``; outside it the
law is the explicit one. No switching remains once the band is reached, while the set ``sigma = 0`` is still
reached in finite time and kept against disturbances smaller than ``K`` (Acary & Brogliato 2010).

The super-twisting algorithm ``sigma' = -alpha |sigma|^(1/2) sgn(sigma) + v``, ``v' = -beta sgn(sigma)``
discretised implicitly (Brogliato, Polyakov & Efimov 2020) is, with ``w_k = sigma_k + tau v_k``::

    sigma_{k+1} = w_k - tau alpha |sigma_{k+1}|^(1/2) xi_k - tau^2 beta xi_k,   v_{k+1} = v_k - tau beta xi_k

solved in closed form: ``|w_k| <= tau^2 beta`` gives ``sigma_{k+1} = 0``, ``xi_k = w_k / (tau^2 beta)``; otherwise
``xi_k = sgn(w_k)`` and ``y = |sigma_{k+1}|^(1/2)`` is the positive root of
``y^2 + tau alpha y + tau^2 beta - |w_k| = 0``.

What is predicted with which model, and what happens under model error, is derived for each of hosmc's
controllers in ``docs/implicit.md``.

References
----------
V. Acary, B. Brogliato, "Implicit Euler numerical scheme and chattering-free implementation of sliding mode
systems", Systems & Control Letters 59(5), 2010, pp. 284-293.
B. Brogliato, A. Polyakov, D. Efimov, "The implicit discretization of the super-twisting sliding-mode control
algorithm", IEEE Transactions on Automatic Control 65(8), 2020, pp. 3707-3713.
"""

from __future__ import annotations

import math

from .._jit import njit
from .base import sgn, switch_fn

__all__ = ["implicit_sgn", "implicit_super_twisting"]


@njit
def implicit_sgn(a: float, tau_K: float) -> float:
    """The element ``xi`` of ``Sgn(a - tau_K xi)`` (the implicit sign; ``tau_K = tau K >= 0``).

    Parameters
    ----------
    a : float
        The predicted free motion ``sigma_k + tau f_k`` of the sliding variable at ``t_k + tau``.
    tau_K : float
        The sample period times the switching gain; ``0`` (no switching authority) gives ``sgn(a)``.

    Returns
    -------
    float
        ``proj_[-1,1](a / tau_K)``, in ``[-1, 1]``.
    """
    if tau_K <= 0.0:
        return sgn(a)
    return switch_fn(a, 1.0, tau_K)  # the projection onto [-1, 1] is the boundary layer sat(a / (tau K))


@njit
def implicit_super_twisting(s: float, v: float, tau: float, alpha: float, beta: float) -> tuple[float, float, float]:
    """One implicit super-twisting step: ``(s_next, v_next, xi)`` from ``(s_k, v_k)``.

    ``s_next`` is the predicted ``sigma_{k+1}``; the commanded ``sigma'`` over the step is
    ``(s_next - s) / tau = -alpha |s_next|^(1/2) xi + v_next``.
    """
    w = s + tau * v
    band = tau * tau * beta
    if abs(w) <= band:
        xi = w / band if band > 0.0 else 0.0
        return 0.0, v - tau * beta * xi, xi
    xi = 1.0 if w > 0.0 else -1.0
    b = tau * alpha
    c = abs(w) - band
    # the positive root of y^2 + b y - c, in the form without cancellation when b^2 >> c
    y = 2.0 * c / (b + math.sqrt(b * b + 4.0 * c))
    return xi * y * y, v - tau * beta * xi, xi
