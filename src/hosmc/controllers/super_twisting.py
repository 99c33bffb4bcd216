"""Super-twisting SMC with equivalent control (Levant); implicit_compensated is hosmc's own, unpublished step.

``s = e' + lam e``; ``u = (x_d'' - F_n - lam e' - alpha |s|^(1/2) sgn(s) + v) / G_n``, ``v' = -beta sgn(s)``.
Closed loop: ``s' = -alpha |s|^(1/2) sgn(s) + v + mu``; with ``|mu'| <= L`` the common choice
``alpha = 1.5 sqrt(L)``, ``beta = 1.1 L`` gives finite-time convergence of ``s, s'``. The defaults take
``L = 5`` [x-units/s^3], generic for the pendulum, not from the paper.

Discretisations: explicit Euler; the implicit step of Brogliato, Polyakov and Efimov (2020); and
``"implicit_compensated"``, that implicit step plus a one-step estimate of the disturbance (time-delay
estimation). The last is **this project's construction, not a published discretisation**: nothing beyond
the measurements of ``docs/implicit.md`` backs it. Its envelope, measured there: it needs the state measured
without delay and without a differentiator's dynamics (a sensor delay of one sample, or the Levant
estimator, makes the pendulum fall, so :meth:`SuperTwisting.measurement_conflict` refuses both), and one
sample after a short pulse it commands about minus the pulse (-1017 N after the 1000 N kick of the
path-following case), because its estimate arrives when the pulse is over.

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

__all__ = ["SuperTwisting", "super_twisting_step", "ST_DISCRETIZATION", "COMPENSATED_LABEL"]

#: Discretisations of super-twisting: those of every sign law, and the implicit step with the disturbance
#: of the last sample compensated (docs/implicit.md).
ST_DISCRETIZATION = {**DISCRETIZATION, "implicit_compensated": 2.0}
#: How tables and reports name ``discretization = "implicit_compensated"``: it is hosmc's own construction,
#: not a published discretisation, and every place that offers it says so.
COMPENSATED_LABEL = "implicit + disturbance compensation (hosmc's construction)"


def super_twisting_step(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    """One super-twisting sample. See :mod:`hosmc.controllers.base` for the contract."""
    v = state[0]
    s_prev = state[1]
    c_prev = state[2]
    primed = state[3]
    e = x - x_d
    e_d = x_dot - x_d_dot
    s = e_d + p.lam * e
    u_eq = (x_d_ddot - F_n - p.lam * e_d) / G_n
    mu_hat = 0.0
    if p.discretization != 0.0:
        # implicit (Brogliato-Polyakov-Efimov): command the s' that lands on the predicted s_{k+1}
        s_next, v_next, xi = implicit_super_twisting(s, v, dt, p.alpha, p.beta)
        c = (s_next - s) / dt
        if p.discretization == 2.0 and primed != 0.0:
            # what moved s over the last sample besides the command: the disturbance, compensated now
            mu_hat = (s - s_prev) / dt - c_prev
        u_s = (c - mu_hat) / G_n
    else:
        v_next = v - dt * p.beta * sgn(s)
        c = -p.alpha * math.sqrt(abs(s)) * sgn(s) + v
        u_s = c / G_n
    info[0] = s
    info[1] = v
    info[2] = u_eq
    info[3] = u_s
    info[4] = mu_hat
    state[0] = v_next
    state[1] = s
    state[2] = c - mu_hat  # the s' commanded over this sample
    state[3] = 1.0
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
    discretization : {"explicit", "implicit", "implicit_compensated"}
        Explicit Euler (default), the implicit discretisation of Brogliato, Polyakov and Efimov (2020), or
        that implicit step with the last sample's disturbance compensated
        (``mu_hat_k = (s_k - s_{k-1}) / Ts - c_{k-1}``, ``c`` the commanded ``s'``), which restores the
        explicit law's ``|s| ~ Ts^2`` under a smooth unknown disturbance at the price of differencing the
        measurement (``docs/implicit.md``). ``"implicit_compensated"`` is hosmc's own construction, not a
        published discretisation; it is refused with a delayed sensor or the Levant estimator
        (:meth:`measurement_conflict`).
    """

    NAME: ClassVar[str] = "super_twisting"
    LABEL: ClassVar[str] = "Super-twisting"
    #: Default search space of hosmc tune {name: (low, high, log)}, wide enough for plants a few decades
    #: from the paper's (docs/tuning.md).
    TUNE_SPACE: ClassVar[dict[str, tuple[float, float, bool]]] = {
        "lam": (1e-1, 1e3, True),  # [1/s]
        "alpha": (1e-2, 1e3, True),
        "beta": (1e-2, 1e4, True),
    }
    #: ``v``; then the last sample's ``s`` and commanded ``s'`` and whether there was one (the compensation)
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("v", "s_prev", "c_prev", "primed")
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("s", "v", "u_eq", "u_s", "mu_hat")
    OPTIONS: ClassVar[dict[str, dict]] = {"discretization": ST_DISCRETIZATION}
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
        """``[v, s_prev, c_prev, primed]`` at ``t0`` (no previous sample yet)."""
        return np.array([self.v0, 0.0, 0.0, 0.0])

    def measurement_conflict(self, delay: int, estimator: str) -> tuple[str, str, str] | None:
        """Why this law cannot run on the loop's measurement: ``("discretization", key, reason)``, or
        ``None`` when it can (:func:`hosmc.simulator.measurement_conflict`).

        ``"implicit_compensated"`` reads all of the change of ``s`` over the last sample that its own last
        command does not explain as disturbance. A measurement that reaches it ``delay >= 1`` samples late,
        or through the dynamics of the Levant differentiator (``estimator = "levant"``), shows the response
        to an older command instead, which the estimate then cancels again: the loop is unstable (the
        pendulum falls within 1.5 s on both paper scenarios with one sample of delay, within 0.1 s with the
        differentiator; ``docs/implicit.md``). ``key`` is the setting that conflicts, as a scenario writes it.
        """
        if self.discretization != "implicit_compensated":
            return None
        why = ("its one-step disturbance estimate would take the {} response to its own earlier command for a "
               "disturbance and the loop goes unstable (hosmc's own construction; docs/implicit.md): use "
               "'implicit' or 'explicit'")  # fmt: skip
        if delay > 0:
            return "discretization", "sensor.delay", why.format(f"{delay}-sample delayed")
        if estimator == "levant":
            return "discretization", "estimator.kind", why.format("differentiator's lagged")
        return None
