"""ATOSMC: adaptive super-twisting control on a PID surface, a placeholder for ref. [29] of the paper.

RECONSTRUCTION: ref. [29] (Van, Ge, Ren, IEEE TSMC:Systems 47(2), 2017) could not be obtained and the
paper gives none of its parameters. This is the plausible structure of reconstruction §2.3 (a GUESS): a fixed PID
surface, a super-twisting reaching law and the Shtessel-type adaptive gain. Every result that uses it says
"reconstructed guess of [29]".

* ``s = k_d e' + k_p e + k_i z_I``;
* ``r = (k_d (x_d'' - F_n) - k_p e' - k_i e - alpha |s|^(1/2) sgn(s) + v) / (k_d G_n)``;
* ``v' = -beta_st sgn(s)``, ``beta_st = 2 eps_st alpha``;
* ``alpha' = omega sqrt(gamma_st / 2) sgn(|s| - mu_st)`` while ``alpha > alpha_min``, else ``eta``;
  after each Euler step ``alpha`` is kept ``>= 0`` (guard).

Closed loop: ``s' = -alpha |s|^(1/2) sgn(s) + v + k_d mu``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .antiwindup import ANTI_WINDUP, freeze_adaptation, guarded_step, limited
from .base import ControllerParams, sgn

__all__ = ["ATOSMC", "atosmc_step"]


def atosmc_step(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    """One ATOSMC sample. See :mod:`hosmc.controllers.base` for the contract."""
    z_I = state[0]
    v = state[1]
    alpha = state[2]
    lim = limited(p.anti_windup, u_prev, state[3])  # the last command was clipped or rate-limited

    e = x - x_d
    e_d = x_dot - x_d_dot
    s = p.k_d * e_d + p.k_p * e + p.k_i * z_I
    den = p.k_d * G_n
    r_eq = (p.k_d * (x_d_ddot - F_n) - p.k_p * e_d - p.k_i * e) / den
    r_s = (-alpha * math.sqrt(abs(s)) * sgn(s) + v) / den
    u = r_eq + r_s
    beta_st = 2.0 * p.eps_st * alpha

    info[0] = s
    info[1] = v
    info[2] = alpha
    info[3] = beta_st
    info[4] = r_eq
    info[5] = r_s
    info[6] = z_I

    state[0] = guarded_step(p.anti_windup, lim, z_I, e, dt)  # antiwindup: guarded while limited
    state[1] = guarded_step(p.anti_windup, lim, v, -(beta_st * sgn(s)), dt)
    state[3] = u
    if freeze_adaptation(p.anti_windup, lim):
        state[2] = alpha  # the gain adaptation holds while the actuator limits
        return u
    if alpha > p.alpha_min:
        alpha_new = alpha + dt * p.omega * math.sqrt(0.5 * p.gamma_st) * sgn(abs(s) - p.mu_st)
    else:
        alpha_new = alpha + dt * p.eta
    # one Euler step from just above alpha_min can overshoot below it; a negative alpha would flip the
    # sign of the square-root term, so alpha is kept >= 0 (guard, not in the continuous-time law)
    state[2] = alpha_new if alpha_new > 0.0 else 0.0
    return u


@dataclass(frozen=True)
class ATOSMC(ControllerParams):
    """Parameters of the ATOSMC placeholder (reconstruction §2.3). Every value is a GUESS.

    Attributes
    ----------
    k_p, k_i, k_d : float
        Fixed PID surface gains. GUESS: 10, 5, 1 (``k_d > 0``).
    alpha0 : float
        Initial super-twisting gain. GUESS: 5.
    omega, gamma_st, mu_st : float
        Gain adaptation rate, its scaling and the dead band on ``|s|``. GUESS: 20, 2, 0.01.
    eps_st : float
        ``beta_st = 2 eps_st alpha``. GUESS: 0.5.
    alpha_min, eta : float
        Floor of ``alpha`` and the rate at which it is pushed back above it. GUESS: 0.1, 1.
    anti_windup : {"conditional", "freeze_adaptation", "none"}
        Guard of ``z_I`` and ``v`` (and with ``"freeze_adaptation"`` of ``alpha``) while the actuator limits
        the control (:mod:`hosmc.controllers.antiwindup`); ``"none"`` is the unguarded law.
    """

    NAME: ClassVar[str] = "atosmc"
    LABEL: ClassVar[str] = "ATOSMC"
    #: Default search space of hosmc tune {name: (low, high, log)}, wide enough for plants a few decades
    #: from the paper's (docs/tuning.md).
    TUNE_SPACE: ClassVar[dict[str, tuple[float, float, bool]]] = {
        "k_p": (1e-1, 1e3, True),
        "k_i": (1e-2, 1e3, True),
        "k_d": (1e-1, 1e2, True),
        "alpha0": (1e-1, 1e3, True),
        "omega": (1e-1, 1e3, True),
        "gamma_st": (1e-2, 1e2, True),
    }
    RECONSTRUCTION: ClassVar[str | None] = "reconstructed guess of ref. [29] (unavailable): structure and gains"
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("z_I", "v", "alpha", "u_cmd")
    OPTIONS: ClassVar[dict[str, dict]] = {"anti_windup": ANTI_WINDUP}
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("s", "v", "alpha", "beta_st", "r_eq", "r_s", "z_I")
    kernel = staticmethod(atosmc_step)

    k_p: float = 10.0
    k_i: float = 5.0
    k_d: float = 1.0
    alpha0: float = 5.0
    omega: float = 20.0
    gamma_st: float = 2.0
    mu_st: float = 0.01
    eps_st: float = 0.5
    alpha_min: float = 0.1
    eta: float = 1.0
    anti_windup: str = "conditional"

    def _validate(self) -> None:
        self._require("k_d", self.k_d > 0.0, "> 0 (it divides the control)")
        for n in ("k_p", "k_i", "omega", "gamma_st", "mu_st", "eps_st", "eta"):
            self._require(n, getattr(self, n) >= 0.0, ">= 0")
        self._require("alpha_min", self.alpha_min > 0.0, "> 0")
        self._require("alpha0", self.alpha0 > 0.0, "> 0")

    def initial_state(self) -> np.ndarray:
        """``[z_I, v, alpha, u_cmd]`` at ``t0`` (``u_cmd``: the last command, 0 at rest)."""
        return np.array([0.0, 0.0, self.alpha0, 0.0])
