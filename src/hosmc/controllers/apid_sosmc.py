"""APID-SOSMC: second-order sliding mode on an adaptive PID surface, ref. [28] of the paper.

RECONSTRUCTION: ref. [28] (Moawad, Elawady, Sarhan, ICCES 2017) could not be obtained. This is the
second-order analogue to which the paper's own derivation reduces (SPEC 2.2, INFERRED structure); every
gain is a GUESS. Results that use it must say so, and every output of hosmc does.

With ``P_hat = k_d_hat e' + k_p_hat e + k_i_hat z_I``:

* surface: ``s' + beta s = P_hat`` (``s`` is a first-order filter state, ``s'`` algebraic);
* ``r_eq = (beta s' - k_d_hat F_n + k_d_hat x_d'' - k_p_hat e' - k_i_hat e) / (k_d_hat G_n)``;
* ``r_s = -(k1 s + k2 sw(s') + s' P_hat) / (k_d_hat G_n)``;
* ``k_p_hat' = gamma_p e s'^2``, ``k_i_hat' = gamma_i z_I s'^2``, ``k_d_hat' = gamma_d e' s'^2``;
* ``V = s'^2/2 + k1 s^2/2 + sum (k_hat - k_star)^2/(2 gamma)``.

Closed loop with ``r = r_eq + r_s``: ``s'' = -k1 s - k2 sw(s') - s' P_hat + k_d_hat mu``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .base import ONOFF, SWITCHING, ControllerParams, check_layout, switch_fn

__all__ = ["APIDSOSMC", "apid_sosmc_step"]


def apid_sosmc_step(cp, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, info):
    """One APID-SOSMC sample. See :mod:`hosmc.controllers.base` for the contract."""
    beta = cp[0]
    k1 = cp[1]
    k2 = cp[2]
    gamma_p = cp[3]
    gamma_i = cp[4]
    gamma_d = cp[5]
    phi = cp[6]
    switching = cp[7]
    k_d_min = cp[11]
    projection = cp[12]
    k_p_star = cp[14]
    k_i_star = cp[15]
    k_d_star = cp[16]

    z_I = state[0]
    s = state[1]
    k_p_hat = state[2]
    k_i_hat = state[3]
    k_d_hat = state[4]

    e = x - x_d
    e_d = x_dot - x_d_dot
    P_hat = k_d_hat * e_d + k_p_hat * e + k_i_hat * z_I
    s_d = P_hat - beta * s
    den = k_d_hat * G_n
    r_eq = (beta * s_d - k_d_hat * F_n + k_d_hat * x_d_ddot - k_p_hat * e_d - k_i_hat * e) / den
    r_s = -(k1 * s + k2 * switch_fn(s_d, switching, phi) + s_d * P_hat) / den
    u = r_eq + r_s

    V_s = 0.5 * s_d * s_d + 0.5 * k1 * s * s
    V = (
        V_s
        + (k_p_hat - k_p_star) ** 2 / (2.0 * gamma_p)
        + (k_i_hat - k_i_star) ** 2 / (2.0 * gamma_i)
        + (k_d_hat - k_d_star) ** 2 / (2.0 * gamma_d)
    )
    info[0] = s
    info[1] = s_d
    info[2] = P_hat
    info[3] = r_eq
    info[4] = r_s
    info[5] = k_p_hat
    info[6] = k_i_hat
    info[7] = k_d_hat
    info[8] = V
    info[9] = V_s
    info[10] = z_I

    w = s_d * s_d
    state[0] = z_I + dt * e
    state[1] = s + dt * s_d
    state[2] = k_p_hat + dt * gamma_p * e * w
    state[3] = k_i_hat + dt * gamma_i * z_I * w
    k_d_new = k_d_hat + dt * gamma_d * e_d * w
    if projection != 0.0 and k_d_new < k_d_min:
        k_d_new = k_d_min
    state[4] = k_d_new
    return u


@dataclass(frozen=True)
class APIDSOSMC(ControllerParams):
    """Parameters of the reconstructed APID-SOSMC (SPEC 2.2). Every value is a GUESS.

    Attributes
    ----------
    beta : float
        Surface filter coefficient [1/s]. GUESS: 0.005.
    k1, k2 : float
        Surface feedback and switching gain. GUESS: 1, 50.
    gamma_p, gamma_i, gamma_d : float
        Adaptation rates. GUESS: those of APID-TOSMC (1.1, 0.06, 0.036).
    phi : float
        Boundary-layer half-width for ``switching="sat"``. GUESS: 0.1.
    switching : {"sign", "sat"}
        Switching function.
    k_p_hat0, k_i_hat0, k_d_hat0 : float
        Initial adaptive gains. GUESS: 10, 5, 1.
    k_d_min, projection : float, bool
        Projection ``k_d_hat >= k_d_min`` as for APID-TOSMC.
    s0 : float
        Initial filter state. GUESS: 0.
    k_p_star, k_i_star, k_d_star : float or None
        "Ideal" gains in ``V``; ``None`` means the initial gains.
    """

    NAME: ClassVar[str] = "apid_sosmc"
    LABEL: ClassVar[str] = "APID-SOSMC"
    RECONSTRUCTION: ClassVar[str | None] = (
        "reconstruction of ref. [28] (unavailable): structure inferred from the paper, every gain guessed"
    )
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("z_I", "s", "k_p_hat", "k_i_hat", "k_d_hat")
    INFO_NAMES: ClassVar[tuple[str, ...]] = (
        "s", "s_dot", "P_hat", "r_eq", "r_s", "k_p_hat", "k_i_hat", "k_d_hat", "V", "V_s", "z_I",
    )  # fmt: skip
    OPTIONS: ClassVar[dict[str, dict]] = {"switching": SWITCHING, "projection": ONOFF}
    step = staticmethod(apid_sosmc_step)

    beta: float = 0.005
    k1: float = 1.0
    k2: float = 50.0
    gamma_p: float = 1.1
    gamma_i: float = 0.06
    gamma_d: float = 0.036
    phi: float = 0.1
    switching: str = "sign"
    k_p_hat0: float = 10.0
    k_i_hat0: float = 5.0
    k_d_hat0: float = 1.0
    k_d_min: float = 0.1
    projection: bool = True
    s0: float = 0.0
    k_p_star: float | None = None
    k_i_star: float | None = None
    k_d_star: float | None = None

    def __post_init__(self) -> None:
        for name, init in (("k_p_star", "k_p_hat0"), ("k_i_star", "k_i_hat0"), ("k_d_star", "k_d_hat0")):
            if getattr(self, name) is None:
                object.__setattr__(self, name, getattr(self, init))
        super().__post_init__()

    def _validate(self) -> None:
        self._require("k_d_hat0", self.k_d_hat0 > 0.0, "> 0 (k_d_hat divides the control)")
        for n in ("gamma_p", "gamma_i", "gamma_d"):
            self._require(n, getattr(self, n) > 0.0, "> 0")
        for n in ("beta", "k1", "k2"):
            self._require(n, getattr(self, n) >= 0.0, ">= 0")
        self._require("phi", self.phi > 0.0, "> 0")
        self._require("k_d_min", self.k_d_min > 0.0, "> 0")
        if self.projection:
            self._require("k_d_hat0", self.k_d_hat0 >= self.k_d_min, ">= k_d_min when projection is on")

    def initial_state(self) -> np.ndarray:
        """``[z_I, s, k_p_hat, k_i_hat, k_d_hat]`` at ``t0``."""
        return np.array([0.0, self.s0, self.k_p_hat0, self.k_i_hat0, self.k_d_hat0])


check_layout(APIDSOSMC, apid_sosmc_step)
