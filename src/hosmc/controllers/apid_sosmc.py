"""APID-SOSMC: second-order sliding mode on an adaptive PID surface, ref. [28] of the paper.

RECONSTRUCTION: ref. [28] (Moawad, Elawady, Sarhan, ICCES 2017) could not be obtained. This is the
second-order analogue to which the paper's own derivation reduces (reconstruction §2.2, INFERRED
structure); every gain is a GUESS. Results that use it must say so, and every output of hosmc does.

With ``P_hat = k_d_hat e' + k_p_hat e + k_i_hat z_I``:

* surface: ``s' + beta s = P_hat`` (``s`` is a first-order filter state, ``s'`` algebraic);
* ``r_eq = (beta s' - k_d_hat F_n + k_d_hat x_d'' - k_p_hat e' - k_i_hat e) / (k_d_hat G_n)``;
* ``r_s = -(k1 s + k2 sw(s') + s' P_hat) / (k_d_hat G_n)``;
* ``k_p_hat' = gamma_p e s'^2``, ``k_i_hat' = gamma_i z_I s'^2``, ``k_d_hat' = gamma_d e' s'^2``, with the
  projection ``k_d_hat >= k_d_min`` (shared with APID-TOSMC: :mod:`hosmc.controllers.adaptive_pid`);
* ``V = s'^2/2 + k1 s^2/2 + sum (k_hat - k_star)^2/(2 gamma)``.

Closed loop with ``r = r_eq + r_s``: ``s'' = -k1 s - k2 sw(s') - s' P_hat + k_d_hat mu``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .adaptive_pid import ADAPTIVE_OPTIONS, AdaptivePIDParams, adapt_gains, lyapunov, pid_drive
from .antiwindup import freeze_adaptation, guarded_step, limited
from .base import DISCRETIZATION, SWITCHING, switch_fn
from .implicit import implicit_sgn

__all__ = ["APIDSOSMC", "apid_sosmc_step"]


def apid_sosmc_step(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    """One APID-SOSMC sample. See :mod:`hosmc.controllers.base` for the contract."""
    z_I = state[0]
    s = state[1]
    k_p_hat = state[2]
    k_i_hat = state[3]
    k_d_hat = state[4]
    lim = limited(p.anti_windup, u_prev, state[5])  # the last command was clipped or rate-limited

    e = x - x_d
    e_d = x_dot - x_d_dot
    P_hat = pid_drive(e, e_d, z_I, k_p_hat, k_i_hat, k_d_hat)
    s_d = P_hat - p.beta * s
    den = k_d_hat * G_n
    r_eq = (p.beta * s_d - k_d_hat * F_n + k_d_hat * x_d_ddot - k_p_hat * e_d - k_i_hat * e) / den
    if p.discretization == 1.0:
        # implicit: s'_{k+1} = s'_k + dt (-k1 s - s' P_hat - k2 xi) with xi in Sgn(s'_{k+1}) (docs/implicit.md)
        xi = implicit_sgn(s_d + dt * (-p.k1 * s - s_d * P_hat), dt * p.k2)
    else:
        xi = switch_fn(s_d, p.switching, p.phi)
    r_s = -(p.k1 * s + p.k2 * xi + s_d * P_hat) / den
    u = r_eq + r_s

    V_s = 0.5 * s_d * s_d + 0.5 * p.k1 * s * s
    V = lyapunov(p, V_s, k_p_hat, k_i_hat, k_d_hat)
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

    state[0] = guarded_step(p.anti_windup, lim, z_I, e, dt)  # antiwindup: guarded while limited
    state[1] = s + dt * s_d
    adapt_gains(p, state, 2, dt, 0.0 if freeze_adaptation(p.anti_windup, lim) else s_d * s_d, e, e_d, z_I,
                k_p_hat, k_i_hat, k_d_hat)  # fmt: skip
    state[5] = u
    return u


@dataclass(frozen=True)
class APIDSOSMC(AdaptivePIDParams):
    """Parameters of the reconstructed APID-SOSMC (reconstruction §2.2). Every value is a GUESS.

    The adaptive gains (``gamma_*``, ``k_*_hat0``, ``k_d_min``, ``projection``, ``k_*_star``) are those of
    :class:`~hosmc.controllers.adaptive_pid.AdaptivePIDParams`, with APID-TOSMC's values (rates 1.1,
    0.06, 0.036; initial gains 10, 5, 1), all GUESSES here.

    Attributes
    ----------
    beta : float
        Surface filter coefficient [1/s]. GUESS: 0.005.
    k1, k2 : float
        Surface feedback and switching gain. GUESS: 1, 50.
    phi : float
        Boundary-layer half-width for ``switching="sat"``. GUESS: 0.1.
    switching : {"sign", "sat"}
        Switching function.
    discretization : {"explicit", "implicit"}
        Sampling of the sign term ``k2 sgn(s')``: explicit, or the implicit selection of ``docs/implicit.md``
        (needs ``switching = "sign"``).
    s0 : float
        Initial filter state. GUESS: 0.
    """

    NAME: ClassVar[str] = "apid_sosmc"
    LABEL: ClassVar[str] = "APID-SOSMC"
    #: Default search space of hosmc tune {name: (low, high, log)}, wide enough for plants a few decades
    #: from the paper's (docs/tuning.md).
    TUNE_SPACE: ClassVar[dict[str, tuple[float, float, bool]]] = {
        "beta": (1e-3, 1e2, True),
        "k1": (1e-2, 1e3, True),
        "k2": (1e-1, 1e3, True),
        "k_p_hat0": (1e-1, 1e3, True),
        "k_i_hat0": (1e-2, 1e3, True),
        "k_d_hat0": (1e-1, 1e2, True),
    }
    RECONSTRUCTION: ClassVar[str | None] = (
        "reconstruction of ref. [28] (unavailable): structure inferred from the paper, every gain guessed"
    )
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("z_I", "s", "k_p_hat", "k_i_hat", "k_d_hat", "u_cmd")
    INFO_NAMES: ClassVar[tuple[str, ...]] = (
        "s", "s_dot", "P_hat", "r_eq", "r_s", "k_p_hat", "k_i_hat", "k_d_hat", "V", "V_s", "z_I",
    )  # fmt: skip
    OPTIONS: ClassVar[dict[str, dict]] = {"switching": SWITCHING, "discretization": DISCRETIZATION, **ADAPTIVE_OPTIONS}
    kernel = staticmethod(apid_sosmc_step)

    beta: float = 0.005
    k1: float = 1.0
    k2: float = 50.0
    phi: float = 0.1
    switching: str = "sign"
    discretization: str = "explicit"
    s0: float = 0.0

    def _validate(self) -> None:
        super()._validate()
        for n in ("beta", "k1", "k2"):
            self._require(n, getattr(self, n) >= 0.0, ">= 0")
        self._require("phi", self.phi > 0.0, "> 0")
        self._require(
            "discretization", self.discretization == "explicit" or self.switching == "sign",
            "be 'explicit' with switching = 'sat' (the implicit law discretises the sign)",
        )  # fmt: skip

    def initial_state(self) -> np.ndarray:
        """``[z_I, s, k_p_hat, k_i_hat, k_d_hat, u_cmd]`` at ``t0`` (``u_cmd``: the last command, 0 at rest)."""
        return np.array([0.0, self.s0, *self.initial_gains, 0.0])
