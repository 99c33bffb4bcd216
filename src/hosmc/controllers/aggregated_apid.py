"""APID-TOSMC on the aggregated sliding surface of a two-axis, one-input plant: hosmc's extension, NOT the paper's.

The paper (Elmogy, Sarhan and Elawady, 2022) controls a plant with one degree of freedom. This law carries its
controller over to an underactuated plant ``q = (x, theta)``, ``m = 1`` (a crane, a cart-pole), through the
aggregated surface of hierarchical sliding mode control (Wang, Yi, Zhao and Liu, 2004; Qian and Yi, 2015). The
combination is **this project's construction**: neither source proposes it, and no guarantee of either
carries over unproved (the adaptation and the motion on ``S = 0`` are argued below, not proved).

With ``e_1 = x - x_d``, ``e_2 = theta - theta_d`` (hosmc's sign) and the nominal model
``q'' = F_n + G_n u`` (``f_1, f_2 = F_n``; ``b_1, b_2 = G_n[:, 0]``):

* the subsystem surfaces and the aggregated surface, as in the hierarchical law::

      s_1 = c_1 e_1 + e_1',   s_2 = c_2 e_2 + e_2',   S = alpha s_1 + s_2;

* ``S`` has relative degree one, ``S' = F_S + G_S u`` with
  ``F_S = alpha (c_1 e_1' + f_1 - x_d'') + c_2 e_2' + f_2 - theta_d''`` and ``G_S = alpha b_1 + b_2``;
* the paper's adaptive PID surface is built on an error of relative degree two, so the error it is given is
  the integral of the aggregated surface, ``sigma = int_0^t S`` (``sigma' = S``, ``sigma'' = F_S + G_S u``).
  APID-TOSMC then runs unchanged on this scalar channel (``x = sigma``, ``x' = S``, ``x_d = 0``,
  ``F_n = F_S``, ``G_n = G_S``): ``P_hat = k_d_hat S + k_p_hat sigma + k_i_hat int sigma``, the surface filter
  ``s'' + beta2 s' + beta1 s = P_hat`` (Eq. 4), the equivalent control (Eq. 8), the third-order switching law
  (Eq. 14) and the adaptation (Eq. 16) with their options (the reading of ``1/(s'' - eps)``, the implicit
  sign, the projection of ``k_d_hat``, the anti-windup guard) are the scalar law's, executed by its own
  kernel (:func:`hosmc.controllers.apid_tosmc.apid_tosmc_step`), not re-written here.

Why it reaches the aggregated surface: the third-order law drives ``(s, s', s'')`` to 0, so ``P_hat`` goes to
0; with gains that settle (``s''^2`` in the adaptation goes to 0) ``k_d S + k_p sigma + k_i int sigma = 0`` is a
stable linear equation in ``int sigma`` when the gains are positive, and ``S`` goes to 0 with ``sigma``. On
``S = 0`` the motion is that of the aggregated hierarchical law: its stability depends on ``c_1, c_2, alpha``
as there (for the crane, Qian and Yi's conditions); nothing here changes it.

``sigma`` is integrated by explicit Euler over the sample period, like every state of the scalar law (its
right-hand side ``S`` at ``t_k``). ``G_S`` divides the control through the scalar law's ``k_d_hat G_n``:
where it vanishes the control is non-finite and the loop stops the run.

References
----------
A. M. Elmogy, A. Sarhan, W. M. Elawady, "An Adaptive Real-Time Third Order Sliding Mode Control for
Nonlinear Systems", CMC 72(3), 2022 (the scalar law). W. Wang, J. Yi, D. Zhao, D. Liu, "Design of a stable
sliding-mode controller for a class of second-order underactuated systems", IEE Proc. Control Theory Appl.
151(6), 683-690, 2004; D. Qian, J. Yi, *Hierarchical Sliding Mode Control for Under-actuated Cranes*,
Springer, 2015 (the aggregated surface).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .. import _jit
from ..validation import check_number
from .apid_tosmc import APIDTOSMC
from .underactuated import UnderactuatedLaw, field_index, register_underactuated

__all__ = ["AggregatedAPIDTOSMC", "aggregated_apid_step", "EXTENSION_LABEL"]

#: How tables and reports name the law: it is hosmc's construction, not the paper's.
EXTENSION_LABEL = "APID-TOSMC on the aggregated surface (hosmc's extension, not the paper's)"

# the scalar law's packed step (its fields read from cp[0..]): the aggregated law's fields begin with them
_apid_step = _jit.njit(APIDTOSMC.step, cache=False, inline="always") if _jit.JIT_ENABLED else APIDTOSMC.step
_N_APID = len(dataclasses.fields(APIDTOSMC))
_N_APID_STATE = len(APIDTOSMC.STATE_NAMES)
_N_APID_INFO = len(APIDTOSMC.INFO_NAMES)


def aggregated_apid_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN201
    """One sample (:class:`AggregatedAPIDTOSMC`, module docstring): ``S = alpha s_1 + s_2``, then APID-TOSMC's
    kernel on the channel ``(sigma, S)`` with ``F_S``, ``G_S``; ``sigma_k+1 = sigma_k + dt S_k``."""
    c1 = cp[_C1]
    c2 = cp[_C2]
    alpha = cp[_ALPHA]
    e1 = q[0] - R[0, 0]
    e1_d = q_dot[0] - R[0, 1]
    e2 = q[1] - R[1, 0]
    e2_d = q_dot[1] - R[1, 1]
    s1 = c1 * e1 + e1_d
    s2 = c2 * e2 + e2_d
    S = alpha * s1 + s2
    F_S = alpha * (c1 * e1_d + F_n[0] - R[0, 2]) + c2 * e2_d + F_n[1] - R[1, 2]
    G_S = alpha * G_n[0, 0] + G_n[1, 0]
    sigma = state[0]
    u[0] = _apid_step(cp, state[1:], t, dt, sigma, S, 0.0, 0.0, 0.0, F_S, G_S, u_prev[0], info[_N_AGG_INFO:])
    state[0] = sigma + dt * S
    info[0] = S
    info[1] = s1
    info[2] = s2
    info[3] = sigma
    return 0.0


_N_AGG_INFO = 4  # S, s1, s2, sigma; then APID-TOSMC's own signals


@register_underactuated
@dataclass(frozen=True)
class AggregatedAPIDTOSMC(UnderactuatedLaw, APIDTOSMC):
    """APID-TOSMC on the aggregated surface ``S = alpha s_1 + s_2`` (hosmc's extension, module docstring).

    The fields of :class:`~hosmc.controllers.apid_tosmc.APIDTOSMC` come first, in its order and with its
    defaults and checks (the paper's values, tuned for its pendulum: a crane or a cart-pole needs its own), then:

    Attributes
    ----------
    c1 : float
        Slope of the first subsystem's surface ``s_1 = c_1 e_1 + e_1'`` [1/s], > 0. Default 0.7 (GUESS: the
        aggregated gains of OpenSMC's crane benchmark).
    c2 : float
        Slope of ``s_2 = c_2 e_2 + e_2'`` [1/s], > 0. Default 8.2 (same source).
    alpha : float
        Weight of ``s_1`` in ``S`` [rad/m for the crane], non-zero. Default -2.3 (same source).
    """

    NAME: ClassVar[str] = "aggregated_apid_tosmc"
    LABEL: ClassVar[str] = "Aggregated APID-TOSMC (hosmc's extension)"
    DESCRIPTION: ClassVar[str] = EXTENSION_LABEL
    RECONSTRUCTION: ClassVar[str | None] = (
        "hosmc's extension, not the paper's: APID-TOSMC run on the integral of the aggregated surface of "
        "hierarchical SMC (docs/lqr_surface.md)"
    )
    #: ``sigma = int S``, then APID-TOSMC's state
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("sigma", *APIDTOSMC.STATE_NAMES)
    #: the aggregated surface and its parts, ``sigma``, then APID-TOSMC's signals on the channel ``(sigma, S)``
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("S", "s1", "s2", "sigma", *APIDTOSMC.INFO_NAMES)
    TUNE_SPACE: ClassVar[dict[str, tuple[float, float, bool]]] = {}
    ua_kernel = staticmethod(aggregated_apid_step)

    c1: float = 0.7
    c2: float = 8.2
    alpha: float = -2.3

    def _validate(self) -> None:
        super()._validate()
        self._require("c1", self.c1 > 0.0, "> 0")
        self._require("c2", self.c2 > 0.0, "> 0")
        self._require("alpha", self.alpha != 0.0, "non-zero (S = alpha s1 + s2 must involve both axes)")

    def check_plant(self, plant: Any) -> None:
        """Raise :class:`~hosmc.validation.InputError` unless ``plant`` has two axes and one input."""
        self.require_axes(plant, 2, 1)

    def time_scaled(self, c: float) -> AggregatedAPIDTOSMC:
        """The same law for a plant ``c`` times faster: APID-TOSMC's rule
        (:meth:`~hosmc.controllers.apid_tosmc.APIDTOSMC.time_scaled`) on its fields, and ``c1, c2`` times ``c``.

        With ``c1, c2`` times ``c``, ``S`` scales as ``c`` and ``sigma = int S`` not at all: the channel is the
        scalar law's ``x``, so its rule applies unchanged. ``alpha`` does not change.
        """
        c = check_number("Aggregated APID-TOSMC.time_scaled", "c", c, lo=0.0, lo_open=True)
        scaled = super().time_scaled(c)
        return dataclasses.replace(scaled, c1=self.c1 * c, c2=self.c2 * c)

    def initial_state(self) -> np.ndarray:
        """``[sigma, z_I, s, s', k_p_hat, k_i_hat, k_d_hat, u_cmd]`` at ``t0`` (``sigma(0) = 0``)."""
        return np.concatenate([[0.0], super().initial_state()])


_C1 = field_index(AggregatedAPIDTOSMC, "c1")
_C2 = field_index(AggregatedAPIDTOSMC, "c2")
_ALPHA = field_index(AggregatedAPIDTOSMC, "alpha")
assert [f.name for f in dataclasses.fields(AggregatedAPIDTOSMC)][:_N_APID] == [  # noqa: S101
    f.name for f in dataclasses.fields(APIDTOSMC)
]  # the scalar step reads its fields at the same positions
