"""The adaptive PID gains shared by APID-TOSMC and APID-SOSMC: parameters, adaptation law, projection, V.

Both controllers drive their sliding surface with ``P_hat = k_d_hat e' + k_p_hat e + k_i_hat z_I`` and
adapt the three gains by the law of the paper's Eq. (16) (reconstruction §2.1.6), with ``w`` the square
of the surface's highest derivative (``s''`` for APID-TOSMC, ``s'`` for APID-SOSMC):

* ``k_p_hat' = gamma_p e w``, ``k_i_hat' = gamma_i z_I w``, ``k_d_hat' = gamma_d e' w``;
* ``k_d_hat`` divides the control, so after each Euler step it is projected onto ``k_d_hat >= k_d_min``
  (a deviation from the paper, on by default; ``projection=False`` gives the paper's unguarded law);
* the Lyapunov function adds ``sum (k_hat - k_star)^2 / (2 gamma)`` to the surface's part ``V_s``
  (Eq. 9). The "ideal" gains ``k_star`` are never defined by the paper; by default they are the initial
  gains (GUESS), so only the reported ``V`` depends on them.

:class:`AdaptivePIDParams` holds these parameters and their checks; the kernels call
:func:`pid_drive`, :func:`lyapunov` and :func:`adapt_gains`. Each helper keeps the order of the floating
point operations the controllers had when they wrote them out, so results are identical to the bit, and
is inlined into the kernel when compiled (a call would pass the parameter view and count references to
``state``, which made the step twice as slow). The disk cache of the kernels follows the code of the whole
package (:func:`hosmc._jit.cache_dir`), so an edit here reaches every kernel that inlines these helpers.

References
----------
A. M. Elmogy, A. Sarhan, W. M. Elawady, "An Adaptive Real-Time Third Order Sliding Mode Control for
Nonlinear Systems", CMC 72(3), 2022, Eqs. (4), (9), (16). DOI 10.32604/cmc.2022.025247.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .._jit import njit
from .antiwindup import ANTI_WINDUP
from .base import ONOFF, ControllerParams

__all__ = ["AdaptivePIDParams", "ADAPTIVE_OPTIONS", "pid_drive", "lyapunov", "adapt_gains"]

#: Options of the shared part, to merge into a controller's ``OPTIONS``.
ADAPTIVE_OPTIONS: dict[str, dict[Any, float]] = {"projection": ONOFF, "anti_windup": ANTI_WINDUP}


@dataclass(frozen=True)
class AdaptivePIDParams(ControllerParams):
    """Adaptive PID gains of a sliding surface: rates, initial values, projection and ideal values.

    Attributes
    ----------
    gamma_p, gamma_i, gamma_d : float
        Adaptation rates of Eq. (16). EXACT for APID-TOSMC: 1.1, 0.06, 0.036 (GUESS for APID-SOSMC).
        They divide ``V`` (Eq. 9), so each must be > 0.
    k_p_hat0, k_i_hat0, k_d_hat0 : float
        Initial adaptive gains [1/s, 1/s^2, 1]. GUESS: 10, 5, 1 (``k_d_hat0 > 0``: it divides the control).
    k_d_min : float
        Projection floor for ``k_d_hat`` (deviation, reconstruction §2.1.6). GUESS: 0.1.
    projection : bool
        Apply the projection ``k_d_hat >= k_d_min`` (True) or the paper's unguarded law (False).
    k_p_star, k_i_star, k_d_star : float or None
        "Ideal" gains in ``V`` (Eq. 9, undefined by the paper); ``None`` means the initial gains.
    anti_windup : {"conditional", "freeze_adaptation", "none"}
        Guard of ``z_I`` (and with ``"freeze_adaptation"`` of the adaptation) while the actuator limits the
        control (:mod:`hosmc.controllers.antiwindup`). ``"conditional"`` is the default, a deviation that
        changes nothing when the actuator never limits; ``"none"`` is the paper's unguarded law.
    """

    gamma_p: float = 1.1
    gamma_i: float = 0.06
    gamma_d: float = 0.036
    k_p_hat0: float = 10.0
    k_i_hat0: float = 5.0
    k_d_hat0: float = 1.0
    k_d_min: float = 0.1
    projection: bool = True
    k_p_star: float | None = None
    k_i_star: float | None = None
    k_d_star: float | None = None
    anti_windup: str = "conditional"

    def __post_init__(self) -> None:
        for name, init in (("k_p_star", "k_p_hat0"), ("k_i_star", "k_i_hat0"), ("k_d_star", "k_d_hat0")):
            if getattr(self, name) is None:
                object.__setattr__(self, name, getattr(self, init))
        super().__post_init__()

    def _validate(self) -> None:
        self._require("k_d_hat0", self.k_d_hat0 > 0.0, "> 0 (k_d_hat divides the control, Eq. 8)")
        for n in ("gamma_p", "gamma_i", "gamma_d"):
            self._require(n, getattr(self, n) > 0.0, "> 0 (it divides V, Eq. 9)")
        self._require("k_d_min", self.k_d_min > 0.0, "> 0")
        if self.projection:
            self._require("k_d_hat0", self.k_d_hat0 >= self.k_d_min, ">= k_d_min when projection is on")

    @property
    def initial_gains(self) -> tuple[float, float, float]:
        """``(k_p_hat, k_i_hat, k_d_hat)`` at ``t0``."""
        return (self.k_p_hat0, self.k_i_hat0, self.k_d_hat0)


@njit(inline="always")
def pid_drive(e: float, e_d: float, z_I: float, k_p_hat: float, k_i_hat: float, k_d_hat: float) -> float:
    """``P_hat = k_d_hat e' + k_p_hat e + k_i_hat z_I``, the input of the surface filter (Eq. 4)."""
    return k_d_hat * e_d + k_p_hat * e + k_i_hat * z_I


@njit(inline="always")
def lyapunov(p: Any, V_s: float, k_p_hat: float, k_i_hat: float, k_d_hat: float) -> float:
    """``V = V_s + sum (k_hat - k_star)^2 / (2 gamma)`` (Eq. 9), summed left to right from ``V_s``."""
    return (
        V_s
        + (k_p_hat - p.k_p_star) ** 2 / (2.0 * p.gamma_p)
        + (k_i_hat - p.k_i_star) ** 2 / (2.0 * p.gamma_i)
        + (k_d_hat - p.k_d_star) ** 2 / (2.0 * p.gamma_d)
    )


@njit(inline="always")
def adapt_gains(
    p: Any, state: Any, i: int, dt: float, w: float, e: float, e_d: float, z_I: float,
    k_p_hat: float, k_i_hat: float, k_d_hat: float,
) -> None:  # fmt: skip
    """One explicit Euler step of Eq. (16) with projection, written to ``state[i], state[i+1], state[i+2]``.

    ``w`` is the squared highest surface derivative; all right-hand sides are taken at ``t_k``.
    """
    state[i] = k_p_hat + dt * p.gamma_p * e * w
    state[i + 1] = k_i_hat + dt * p.gamma_i * z_I * w
    k_d_new = k_d_hat + dt * p.gamma_d * e_d * w
    if p.projection != 0.0 and k_d_new < p.k_d_min:
        k_d_new = p.k_d_min  # keeps the divisor k_d_hat G_n away from zero (deviation, reconstruction §2.1.6)
    state[i + 2] = k_d_new
