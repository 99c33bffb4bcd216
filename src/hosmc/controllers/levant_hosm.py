"""Levant's nested and quasi-continuous 3-sliding controllers: true third-order sliding modes.

A third-order sliding mode on ``sigma`` keeps ``sigma = sigma' = sigma'' = 0`` in finite time. For the
second-order plant ``x'' = F + G u + mu`` the tracking error ``sigma = e = x - x_d`` has relative degree 2;
the standard way to use a 3-sliding controller on it (artificial increase of the relative degree, Levant
2003, section 6) is to make the control's *derivative* the discontinuous input: ``u' = v``, so that
``sigma''' = d/dt (F + mu - x_d'') + (dG/dt) u + G v`` has relative degree 3 in ``v``. The control ``u`` itself
is then continuous (the integral of a bounded ``v``), which is the chattering attenuation higher-order
sliding modes are used for.

The controller is output feedback, as in Levant (2003, section 6): it measures only ``sigma = e`` and
estimates ``sigma, sigma', sigma''`` with a second-order robust exact differentiator
(:mod:`hosmc.estimators.levant`, Lipschitz constant ``L`` bounding ``|sigma'''|``) kept in its own state.
Its accuracy orders then carry over to the closed loop.

Laws (Levant 2003, Eq. 11, and Levant 2005, Eq. 9), ``N = (|sigma'|^3 + |sigma|^2)^(1/6)``:

* nested: ``v = -alpha sgn(sigma'' + 2 N sgn(sigma' + |sigma|^(2/3) sgn(sigma)))``;
* quasi-continuous: ``v = -alpha (sigma'' + 2 (|sigma'| + |sigma|^(2/3))^(-1/2) (sigma' + |sigma|^(2/3) sgn sigma))
  / (|sigma''| + 2 (|sigma'| + |sigma|^(2/3))^(1/2))``, continuous except at the origin.

``v`` is divided by the nominal ``G_n`` so that ``alpha`` is in units of ``sigma'''`` [x-units/s^3]; it must
exceed the bound of the drift of ``sigma'''`` divided by the lower bound of ``G/G_n``. Under sampling with
period ``tau`` the accuracy is ``|sigma| ~ tau^3``, ``|sigma'| ~ tau^2``, ``|sigma''| ~ tau`` (Levant 2003,
Theorem 3). The gains are generic defaults for the inverted pendulum, not from the paper.

References
----------
A. Levant, "Higher-order sliding modes, differentiation and output-feedback control", International Journal
of Control 76(9-10), 2003, pp. 924-941.
A. Levant, "Quasi-continuous high-order sliding-mode controllers", IEEE Transactions on Automatic Control
50(11), 2005, pp. 1812-1816.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .._jit import njit
from ..estimators.levant import levant_gains, levant_step
from .base import ControllerParams, sgn

#: Discretisations of the internal differentiator (:data:`hosmc.estimators.levant.DISCRETIZATIONS`).
DIFF_DISCRETIZATION = {"euler": 0.0, "homogeneous": 1.0}

__all__ = ["NestedHOSM3", "QuasiContinuousHOSM3", "nested3_step", "quasi_continuous3_step", "nested3_law", "qc3_law"]


@njit
def _spow(w: float, p: float) -> float:
    """``|w|^p sgn(w)``."""
    return sgn(w) * abs(w) ** p


@njit
def nested3_law(s0: float, s1: float, s2: float, beta1: float, beta2: float) -> float:
    """``-sgn(sigma'' + beta2 N sgn(sigma' + beta1 |sigma|^(2/3) sgn sigma))`` (Levant 2003, r = 3)."""
    N = (abs(s1) ** 3 + abs(s0) ** 2) ** (1.0 / 6.0)
    return -sgn(s2 + beta2 * N * sgn(s1 + beta1 * _spow(s0, 2.0 / 3.0)))


@njit
def qc3_law(s0: float, s1: float, s2: float, beta1: float, beta2: float) -> float:
    """The quasi-continuous 3-sliding law (Levant 2005) with ``alpha = 1``; 0 at the origin."""
    a = abs(s1) + beta1 * abs(s0) ** (2.0 / 3.0)
    if a == 0.0:
        return -sgn(s2)  # on sigma = sigma' = 0 the law reduces to -sigma''/|sigma''|
    r = math.sqrt(a)
    num = s2 + beta2 * (s1 + beta1 * _spow(s0, 2.0 / 3.0)) / r
    den = abs(s2) + beta2 * r
    return -num / den


@njit(inline="always")
def _hosm3_step(nested, p, state, dt, x, x_d, G_n, info):
    """The step shared by both laws: differentiator estimates at ``t_k``, the law, then the updates."""
    u = state[0]
    if state[4] == 0.0:
        # the differentiator starts from the first measured sigma (its derivatives from the initial estimates),
        # so the finite-time transient does not begin with an error of the size of e(0)
        state[1] = x - x_d
        state[4] = 1.0
        levant_gains(state, 5, 2, p.L)
    s0 = state[1]
    s1 = state[2]
    s2 = state[3]
    if nested:
        v = p.alpha * nested3_law(s0, s1, s2, p.beta1, p.beta2) / G_n
    else:
        v = p.alpha * qc3_law(s0, s1, s2, p.beta1, p.beta2) / G_n
    info[0] = s0
    info[1] = s1
    info[2] = s2
    info[3] = v
    info[4] = x - x_d - s0
    state[0] = u + dt * v
    levant_step(state, 1, 2, x - x_d, dt, 5, p.discretization)  # sigma = e, measured; estimates for t_k+1
    return u


def nested3_step(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    """One sample of the nested 3-sliding controller. See :mod:`hosmc.controllers.base` for the contract."""
    return _hosm3_step(True, p, state, dt, x, x_d, G_n, info)


def quasi_continuous3_step(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    """One sample of the quasi-continuous 3-sliding controller (contract in :mod:`hosmc.controllers.base`)."""
    return _hosm3_step(False, p, state, dt, x, x_d, G_n, info)


@dataclass(frozen=True)
class _HOSM3(ControllerParams):
    """Parameters shared by both 3-sliding controllers.

    Attributes
    ----------
    alpha : float
        Gain on ``sigma'''`` [x-units/s^3]; must dominate the drift of ``sigma'''``. Default 100.
    beta1, beta2 : float
        Levant's coefficients of the law (1 and 2 in both papers).
    L : float
        The differentiator's bound of ``|sigma'''|`` [x-units/s^3]. Default 200.
    discretization : {"homogeneous", "euler"}
        The differentiator's discrete step. Default ``"homogeneous"``.
    u0 : float
        Control at ``t0`` [input units] (the integrator's initial state). Default 0.
    sigma_dot0, sigma_ddot0 : float
        The differentiator's initial estimates of ``sigma'`` and ``sigma''``; its ``sigma`` estimate starts
        at the first measurement. Default 0.
    """

    STATE_NAMES: ClassVar[tuple[str, ...]] = ("u", "z0", "z1", "z2", "started", "k0", "k1", "k2")
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("sigma_hat", "sigma_dot_hat", "sigma_ddot_hat", "u_dot", "sigma_err")
    OPTIONS: ClassVar[dict[str, dict]] = {"discretization": DIFF_DISCRETIZATION}
    #: Default search space of hosmc tune {name: (low, high, log)}, wide enough for plants a few decades
    #: from the paper's (docs/tuning.md).
    TUNE_SPACE: ClassVar[dict[str, tuple[float, float, bool]]] = {
        "alpha": (1e-1, 1e5, True),
        "beta1": (1e-1, 1e2, True),
        "beta2": (1e-1, 1e2, True),
    }

    alpha: float = 100.0
    beta1: float = 1.0
    beta2: float = 2.0
    L: float = 200.0
    discretization: str = "homogeneous"
    u0: float = 0.0
    sigma_dot0: float = 0.0
    sigma_ddot0: float = 0.0

    def _validate(self) -> None:
        for n in ("alpha", "beta1", "beta2", "L"):
            self._require(n, getattr(self, n) > 0.0, "> 0")

    def initial_state(self) -> np.ndarray:
        """``[u, z0, z1, z2, started, k0, k1, k2]`` at ``t0``: ``z0`` and the differentiator's gains
        ``k_m = lam_m L^(1/(m+1))`` are set at the first sample."""
        return np.array([self.u0, 0.0, self.sigma_dot0, self.sigma_ddot0, 0.0, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class NestedHOSM3(_HOSM3):
    """Levant's nested 3-sliding controller on ``sigma = e`` with ``u' = v`` (module docstring)."""

    NAME: ClassVar[str] = "nested_hosm3"
    LABEL: ClassVar[str] = "nested 3-SM"
    DESCRIPTION: ClassVar[str] = (
        "Levant's nested 3-sliding controller: third-order sliding mode on e with u' = v, discontinuous v"
    )
    kernel = staticmethod(nested3_step)


@dataclass(frozen=True)
class QuasiContinuousHOSM3(_HOSM3):
    """Levant's quasi-continuous 3-sliding controller on ``sigma = e`` with ``u' = v`` (module docstring)."""

    NAME: ClassVar[str] = "qc_hosm3"
    LABEL: ClassVar[str] = "quasi-continuous 3-SM"
    DESCRIPTION: ClassVar[str] = (
        "Levant's quasi-continuous 3-sliding controller: third-order sliding mode on e with u' = v, v continuous "
        "except at the origin"
    )
    kernel = staticmethod(quasi_continuous3_step)
