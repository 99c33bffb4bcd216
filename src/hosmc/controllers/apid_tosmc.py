"""APID-TOSMC: third-order sliding mode on an adaptive PID sliding surface (the paper's controller).

Equations as read in docs/reconstruction.md §2.1 (the paper's PDF text is garbled; equation numbers are
the paper's). With ``e = x - x_d``, ``z_I = int e dt`` and ``P_hat = k_d_hat e' + k_p_hat e + k_i_hat z_I``:

* surface, Eq. (4):  ``s'' + beta2 s' + beta1 s = P_hat``, so ``s`` is the state of a second-order filter
  driven by ``P_hat`` and ``s''`` is algebraic (no numerical differentiation);
* equivalent control, Eq. (8):
  ``r_eq = (beta1 s' + beta2 s'' - k_d_hat F_n + k_d_hat x_d'' - k_p_hat e' - k_i_hat e) / (k_d_hat G_n)``;
* switching control, Eq. (14):
  ``r_s = -(k2 s' + k3 sw(s'') + s'' P_hat + k1 s s' R(s'')) / (k_d_hat G_n)``;
* adaptation, Eq. (16): ``k_p_hat' = gamma_p e s''^2``, ``k_i_hat' = gamma_i z_I s''^2``,
  ``k_d_hat' = gamma_d e' s''^2`` (shared with APID-SOSMC: :mod:`hosmc.controllers.adaptive_pid`);
* Lyapunov function, Eq. (9):
  ``V = s''^2/2 + k2 s'^2/2 + k1 s^2/2 + sum (k_hat - k_star)^2 / (2 gamma)``.

With ``r = r_eq + r_s`` the surface obeys
``s''' = -k2 s' - k3 sw(s'') - s'' P_hat - k1 s s' R(s'') + k_d_hat mu`` (reconstruction §2.1.5; ``mu``
the lumped uncertainty of Eq. 3), which the test suite checks.

Choices where the paper is silent or wrong (all selectable):

* ``singular``: the term ``k1 s s' / (s'' - eps)`` of Eq. (14) is unbounded at ``s'' = eps``.
  ``"paper"`` keeps it literally (expected to blow up, reconstruction §2.1.5); ``"bounded"`` uses
  ``1/(s'' + eps sgn+(s''))`` (``sgn+(0) = +1``); ``"smooth"`` (default, recommended by the
  reconstruction) uses ``R = s''/(s''^2 + eps^2)``, bounded by ``1/(2 eps)``. Both regularisations are
  deviations from the paper.
* ``switching``: ``"sign"`` (paper) or ``"sat"``, a boundary layer ``sat(s''/phi)``.
* ``eps = 0.01``, ``phi = 0.1`` and the initial gains ``(10, 5, 1)`` are GUESSES (not in the paper).
* ``k_d_hat`` divides the control; it is projected onto ``k_d_hat >= k_d_min`` (deviation, on by default).
* The "ideal" gains ``k_star`` of Eq. (9) are never defined by the paper; ``V`` uses ``k_*_star``, by
  default equal to the initial gains (GUESS). ``V_s`` is the part of ``V`` that does not depend on them.

References
----------
A. M. Elmogy, A. Sarhan, W. M. Elawady, "An Adaptive Real-Time Third Order Sliding Mode Control for
Nonlinear Systems", CMC 72(3), 2022, Eqs. (4)-(16). DOI 10.32604/cmc.2022.025247.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .._jit import njit
from ..validation import check_number
from .adaptive_pid import ADAPTIVE_OPTIONS, AdaptivePIDParams, adapt_gains, lyapunov, pid_drive
from .antiwindup import freeze_adaptation, guarded_step, limited
from .base import DISCRETIZATION, SWITCHING, switch_fn
from .implicit import implicit_sgn

__all__ = ["APIDTOSMC", "SINGULAR", "TIME_EXPONENTS", "singular_term", "apid_tosmc_step"]

#: Exponent ``n`` of each parameter that scales as ``c**n`` when the plant runs ``c`` times faster
#: (:meth:`APIDTOSMC.time_scaled`; derived in docs/tuning_guide.md, "Time scaling"). Parameters not listed
#: (``k_d_hat0``, ``k_d_min``, ``gamma_p``, ``s_dot0``, the options) do not change.
TIME_EXPONENTS: dict[str, int] = {
    "k_p_hat0": 1, "k_i_hat0": 2, "k_p_star": 1, "k_i_star": 2,
    "beta1": 2, "beta2": 1, "k1": 4, "k2": 2, "k3": 2, "eps": 1, "phi": 1,
    "gamma_i": 2, "gamma_d": -2, "s0": -1,
}  # fmt: skip

#: Readings of ``1/(s'' - eps)`` in Eq. (14).
SINGULAR = {"paper": 0.0, "bounded": 1.0, "smooth": 2.0}


@njit
def singular_term(s_dd: float, eps: float, mode: float) -> float:
    """``R(s'')``, the factor multiplying ``k1 s s'`` in Eq. (14), under the chosen reading."""
    if mode == 0.0:
        return 1.0 / (s_dd - eps)
    if mode == 1.0:
        return 1.0 / (s_dd + eps) if s_dd >= 0.0 else 1.0 / (s_dd - eps)
    return s_dd / (s_dd * s_dd + eps * eps)


def apid_tosmc_step(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    """One APID-TOSMC sample (reconstruction §2.1.10). See :mod:`hosmc.controllers.base` for the contract."""
    z_I = state[0]
    s = state[1]
    s_d = state[2]
    k_p_hat = state[3]
    k_i_hat = state[4]
    k_d_hat = state[5]
    lim = limited(p.anti_windup, u_prev, state[6])  # the last command was clipped or rate-limited

    e = x - x_d
    e_d = x_dot - x_d_dot
    P_hat = pid_drive(e, e_d, z_I, k_p_hat, k_i_hat, k_d_hat)  # right-hand side of Eq. (4)
    s_dd = P_hat - p.beta2 * s_d - p.beta1 * s  # Eq. (4) solved for s''
    den = k_d_hat * G_n
    r_eq = (p.beta1 * s_d + p.beta2 * s_dd - k_d_hat * F_n + k_d_hat * x_d_ddot - k_p_hat * e_d - k_i_hat * e) / den
    R = singular_term(s_dd, p.eps, p.singular)
    if p.discretization == 1.0:
        # implicit: the element of Sgn(s''_{k+1}) consistent with the nominal closed loop's prediction
        # s''_{k+1} = s''_k + dt (-k2 s' - s'' P_hat - k1 s s' R - k3 xi) (docs/implicit.md)
        xi = implicit_sgn(s_dd + dt * (-p.k2 * s_d - s_dd * P_hat - p.k1 * s * s_d * R), dt * p.k3)
    else:
        xi = switch_fn(s_dd, p.switching, p.phi)
    r_s = -(p.k2 * s_d + p.k3 * xi + s_dd * P_hat + p.k1 * s * s_d * R) / den
    u = r_eq + r_s

    V_s = 0.5 * s_dd * s_dd + 0.5 * p.k2 * s_d * s_d + 0.5 * p.k1 * s * s
    V = lyapunov(p, V_s, k_p_hat, k_i_hat, k_d_hat)
    info[0] = s
    info[1] = s_d
    info[2] = s_dd
    info[3] = P_hat
    info[4] = r_eq
    info[5] = r_s
    info[6] = k_p_hat
    info[7] = k_i_hat
    info[8] = k_d_hat
    info[9] = V
    info[10] = V_s
    info[11] = z_I

    # explicit Euler on every state, all right-hand sides at t_k (reconstruction §2.1.10 step 9); while the
    # actuator limits, z_I is guarded and, if so chosen, the gains hold (w = 0 makes their steps exactly zero)
    state[0] = guarded_step(p.anti_windup, lim, z_I, e, dt)
    state[1] = s + dt * s_d
    state[2] = s_d + dt * s_dd
    adapt_gains(p, state, 3, dt, 0.0 if freeze_adaptation(p.anti_windup, lim) else s_dd * s_dd, e, e_d, z_I,
                k_p_hat, k_i_hat, k_d_hat)  # fmt: skip
    state[6] = u
    return u


@dataclass(frozen=True)
class APIDTOSMC(AdaptivePIDParams):
    """Parameters of APID-TOSMC (paper section 3, reconstruction §2.1.8). Defaults are the paper's values.

    The adaptive gains (``gamma_*``, ``k_*_hat0``, ``k_d_min``, ``projection``, ``k_*_star``) are those of
    :class:`~hosmc.controllers.adaptive_pid.AdaptivePIDParams`; APID-TOSMC's rates are EXACT (1.1, 0.06,
    0.036), its initial gains a GUESS (10, 5, 1).

    Attributes
    ----------
    beta1, beta2 : float
        Surface filter coefficients of Eq. (4) [1/s^2, 1/s]. EXACT: 0.008, 0.005.
    k1, k2, k3 : float
        Lyapunov weights (k1, k2) and switching gain k3 of Eq. (14). EXACT: 1, 1, 50.
    eps : float
        The paper's "very small positive number" of Eq. (14). GUESS: 0.01.
    phi : float
        Boundary-layer half-width for ``switching="sat"`` (units of s''). GUESS: 0.1.
    singular : {"smooth", "bounded", "paper"}
        Reading of ``1/(s'' - eps)``; ``"smooth"`` is the default (deviation, see module docstring).
    switching : {"sign", "sat"}
        Switching function of Eq. (14); ``"sign"`` is the paper's.
    discretization : {"explicit", "implicit"}
        How the sign term ``k3 sgn(s'')`` is sampled: ``"explicit"`` (the paper's ``sgn(s''_k)``) or
        ``"implicit"`` (the Acary-Brogliato selection, ``docs/implicit.md``; needs ``switching = "sign"``).
    s0, s_dot0 : float
        Initial surface filter state ``s(0), s'(0)``. GUESS: 0, 0.
    """

    NAME: ClassVar[str] = "apid_tosmc"
    LABEL: ClassVar[str] = "APID-TOSMC"
    #: Default search space of hosmc tune {name: (low, high, log)}, wide enough for plants a few decades
    #: from the paper's (docs/tuning.md).
    TUNE_SPACE: ClassVar[dict[str, tuple[float, float, bool]]] = {
        "beta1": (1e-3, 1e3, True),  # surface filter s'' + beta2 s' + beta1 s = P_hat [1/s^2]
        "beta2": (1e-3, 1e2, True),  # [1/s]
        "k1": (1e-2, 1e2, True),  # Lyapunov weight of s
        "k2": (1e-2, 1e2, True),  # Lyapunov weight of s'
        "k3": (1e-1, 1e3, True),  # switching gain
        "k_p_hat0": (1e-1, 1e3, True),  # initial adaptive gains [1/s], [1/s^2], [1]
        "k_i_hat0": (1e-2, 1e3, True),
        "k_d_hat0": (1e-1, 1e2, True),
    }
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("z_I", "s", "s_dot", "k_p_hat", "k_i_hat", "k_d_hat", "u_cmd")
    INFO_NAMES: ClassVar[tuple[str, ...]] = (
        "s", "s_dot", "s_ddot", "P_hat", "r_eq", "r_s", "k_p_hat", "k_i_hat", "k_d_hat", "V", "V_s", "z_I",
    )  # fmt: skip
    OPTIONS: ClassVar[dict[str, dict]] = {
        "singular": SINGULAR, "switching": SWITCHING, "discretization": DISCRETIZATION, **ADAPTIVE_OPTIONS,
    }  # fmt: skip
    kernel = staticmethod(apid_tosmc_step)

    beta1: float = 0.008
    beta2: float = 0.005
    k1: float = 1.0
    k2: float = 1.0
    k3: float = 50.0
    eps: float = 0.01
    phi: float = 0.1
    singular: str = "smooth"
    switching: str = "sign"
    discretization: str = "explicit"
    s0: float = 0.0
    s_dot0: float = 0.0

    def _validate(self) -> None:
        super()._validate()
        for n in ("k1", "k2", "k3", "beta1", "beta2"):
            self._require(n, getattr(self, n) >= 0.0, ">= 0")
        self._require("eps", self.eps > 0.0, "> 0")
        self._require("phi", self.phi > 0.0, "> 0")
        self._require(
            "discretization", self.discretization == "explicit" or self.switching == "sign",
            "be 'explicit' with switching = 'sat' (the implicit law discretises the sign)",
        )  # fmt: skip

    def time_scaled(self, c: float) -> APIDTOSMC:
        """The same law for a plant ``c`` times faster: each parameter times ``c**n`` (:data:`TIME_EXPONENTS`).

        If the plant's ``x(t)`` becomes ``x(c t)`` (``F`` and ``G`` times ``c**2`` at the scaled speeds, the
        reference ``x_d(c t)``), the closed loop with these parameters and the sample period ``Ts / c`` is the
        original one at ``c`` times the speed, sample for sample: ``P_hat`` and ``s''`` scale as ``c``, ``s'``
        not at all, ``s`` as ``1/c``, the control not at all. The input gain needs no rule: ``G_n`` divides
        the whole control (Eqs. 8, 14). docs/tuning_guide.md derives it; the tests check it on the motor.

        Parameters
        ----------
        c : float
            Time-scale factor [-], > 0: the new closed-loop bandwidth over the old one.

        Returns
        -------
        APIDTOSMC
            A copy with the scaled parameters (options unchanged).
        """
        c = check_number("APID-TOSMC.time_scaled", "c", c, lo=0.0, lo_open=True)
        return dataclasses.replace(self, **{n: getattr(self, n) * c**k for n, k in TIME_EXPONENTS.items()})

    def initial_state(self) -> np.ndarray:
        """``[z_I, s, s', k_p_hat, k_i_hat, k_d_hat, u_cmd]`` at ``t0`` (``u_cmd``: the last command, 0 at rest)."""
        return np.array([0.0, self.s0, self.s_dot0, *self.initial_gains, 0.0])
