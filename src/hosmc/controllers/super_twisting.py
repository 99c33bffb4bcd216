"""Super-twisting sliding mode control with equivalent control (Levant's continuous second-order SMC).

``s = e' + lam e``; ``u = (x_d'' - F_n - lam e' - alpha |s|^(1/2) sgn(s) + v) / G_n``, ``v' = -beta sgn(s)``.
Closed loop: ``s' = -alpha |s|^(1/2) sgn(s) + v + mu``; with ``|mu'| <= L`` the common choice
``alpha = 1.5 sqrt(L)``, ``beta = 1.1 L`` gives finite-time convergence of ``s, s'``. The defaults take
``L = 5`` [x-units/s^3], generic for the pendulum, not from the paper.

References
----------
A. Levant, "Sliding order and sliding accuracy in sliding mode control", Int. J. Control 58(6), 1993;
J. A. Moreno, M. Osorio, "Strict Lyapunov functions for the super-twisting algorithm", IEEE TAC 57(4), 2012.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .base import DISCRETIZATION, ControllerParams, sgn
from .implicit import implicit_super_twisting

__all__ = ["SuperTwisting", "super_twisting_step"]


def super_twisting_step(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    """One super-twisting sample. See :mod:`hosmc.controllers.base` for the contract."""
    v = state[0]
    e = x - x_d
    e_d = x_dot - x_d_dot
    s = e_d + p.lam * e
    u_eq = (x_d_ddot - F_n - p.lam * e_d) / G_n
    if p.discretization == 1.0:
        # implicit (Brogliato-Polyakov-Efimov): command the s' that lands on the predicted s_{k+1}
        s_next, v_next, xi = implicit_super_twisting(s, v, dt, p.alpha, p.beta)
        u_s = ((s_next - s) / dt) / G_n
    else:
        v_next = v - dt * p.beta * sgn(s)
        u_s = (-p.alpha * math.sqrt(abs(s)) * sgn(s) + v) / G_n
    info[0] = s
    info[1] = v
    info[2] = u_eq
    info[3] = u_s
    state[0] = v_next
    return u_eq + u_s


@dataclass(frozen=True)
class SuperTwisting(ControllerParams):
    """Parameters of the super-twisting controller.

    Attributes
    ----------
    lam : float
        Surface slope [1/s]. Default 10.
    alpha : float
        Gain of the square-root term. Default ``1.5 sqrt(5) = 3.354``.
    beta : float
        Gain of the integral (twisting) term. Default ``1.1 * 5 = 5.5``.
    v0 : float
        Initial integral state. Default 0.
    discretization : {"explicit", "implicit"}
        Explicit Euler (default) or the implicit discretisation of Brogliato, Polyakov and Efimov (2020),
        ``docs/implicit.md``.
    """

    NAME: ClassVar[str] = "super_twisting"
    LABEL: ClassVar[str] = "Super-twisting"
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("v",)
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("s", "v", "u_eq", "u_s")
    OPTIONS: ClassVar[dict[str, dict]] = {"discretization": DISCRETIZATION}
    kernel = staticmethod(super_twisting_step)

    lam: float = 10.0
    alpha: float = 1.5 * math.sqrt(5.0)
    beta: float = 5.5
    v0: float = 0.0
    discretization: str = "explicit"

    def _validate(self) -> None:
        for n in ("lam", "alpha", "beta"):
            self._require(n, getattr(self, n) >= 0.0, ">= 0")

    def initial_state(self) -> np.ndarray:
        """``[v]`` at ``t0``."""
        return np.array([self.v0])
