"""Hierarchical sliding-mode control of two-degree-of-freedom plants with one input: aggregated, incremental and
combining surfaces.

The plant is split into two second-order subsystems driven by the same input ``u`` (q = (q1, q2), m = 1)::

    q1'' = f1 + b1 u,    q2'' = f2 + b2 u,    f_i = F_n[i], b_i = G_n[i, 0]

(for the overhead crane ``q = (x, theta)``: the trolley and the swing). With hosmc's error sign
``e_i = q_i - q_d,i`` (``e_i' = q_i' - q_d,i'``) each law builds one sliding variable ``S`` from both subsystems
and chooses ``u`` so that, on the nominal model, ::

    S' = -kappa S - eta sgn(S)                                                  (the reaching law)

* :class:`AggregatedHSMC` (Qian and Yi 2015, sec. 4.2): ``s1 = c1 e1 + e1'``, ``s2 = c2 e2 + e2'``,
  ``S = alpha s1 + s2``; with the subsystems' equivalent controls ``u_eq,i`` (``s_i' = 0``)::

      u_eq1 = (q_d,1'' - f1 - c1 e1') / b1,   u_eq2 = (q_d,2'' - f2 - c2 e2') / b2
      u = (alpha b1 u_eq1 + b2 u_eq2 - kappa S - eta sgn S) / (alpha b1 + b2)

* :class:`IncrementalHSMC` (sec. 4.3; Wang, Yi, Zhao and Liu 2004): three layers
  ``s1 = c1 e1 + e1'``, ``s2 = c2 e2 + s1``, ``s3 = c3 e2' + s2`` with the sign of ``c2`` switched by the
  rule ``c2 = +|c2|`` if ``e2 s1 >= 0``, else ``-|c2|``::

      u = (q_d,1'' + c3 q_d,2'' - f1 - c3 f2 - c1 e1' - c2 e2' - kappa s3 - eta sgn s3) / (b1 + c3 b2)

* :class:`CombiningHSMC` (sec. 4.4): ``z = e1 + c e2`` with ``c = +|c|`` if ``e1 e2 >= 0``, else ``-|c|``,
  ``S = alpha z + z'``::

      u = (q_d,1'' + c q_d,2'' - f1 - c f2 - alpha z' - kappa S - eta sgn S) / (b1 + c b2)

The switched coefficients are piecewise constant; as in the published designs, ``S'`` is taken between their
switches. For a constant reference (``q_d' = q_d'' = 0``, ``e' = q'``) these are the regulation forms. The
derivations, the sign conventions against OpenSMC's ``e = q_d - q`` and the published gains are in
``docs/hierarchical_smc.md``.

Discretisation (option ``discretization``): ``"explicit"`` samples ``sgn(S_k)``; ``"implicit"`` selects
``xi_k`` in ``Sgn(S_{k+1})`` consistent with the explicit-Euler prediction of the reaching law over one sample,
``S_{k+1} = S_k - Ts (kappa S_k + eta xi_k)``, i.e. ``xi_k = implicit_sgn((1 - Ts kappa) S_k, Ts eta)``
(:func:`hosmc.controllers.implicit.implicit_sgn`, as :mod:`hosmc.controllers.smc` does).

A vanishing denominator (``alpha b1 + b2``, ``b1 + c3 b2``, ``b1 + c b2``) is not guarded: near zero the law
asks for a large force, and at exactly zero ``u`` is NaN, so the loop stops the run with its status, time and
state. (OpenSMC's Python combining law clamps ``|den|`` to ``1e-10`` instead; its MATLAB one and its other
two laws divide unguarded.) The info signals ``u_eq1``, ``u_eq2`` of the aggregated law are NaN where ``b1`` or
``b2`` is 0; ``u`` itself is computed without dividing by them.

References
----------
W. Wang, J. Yi, D. Zhao, D. Liu, "Design of a stable sliding-mode controller for a class of second-order
underactuated systems", IEE Proc. Control Theory Appl. 151(6), 2004, pp. 683-690.
D. Qian, J. Yi, *Hierarchical Sliding Mode Control for Under-actuated Cranes*, Springer, 2015, sections 4.2-4.4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .._jit import njit
from .base import DISCRETIZATION, sgn
from .implicit import implicit_sgn
from .underactuated import UnderactuatedLaw, field_index, register_underactuated

__all__ = [
    "AggregatedHSMC", "IncrementalHSMC", "CombiningHSMC", "aggregated_hsmc_step", "incremental_hsmc_step",
    "combining_hsmc_step",
]  # fmt: skip


class _TwoByOne(UnderactuatedLaw):
    """What the three laws share: a plant with two degrees of freedom and one input."""

    def check_plant(self, plant: Any) -> None:
        """Refuse a plant that is not ``n = 2``, ``m = 1`` (the laws split it into two subsystems on one input)."""
        self.require_axes(plant, 2, 1)

    def _validate(self) -> None:
        for n in ("kappa", "eta"):
            self._require(n, getattr(self, n) >= 0.0, ">= 0")

    def initial_state(self) -> np.ndarray:
        """The hierarchical laws have no state."""
        return np.zeros(0)


@njit(inline="always")
def _reach(S: float, dt: float, kappa: float, eta: float, implicit: bool) -> float:
    """The element ``xi`` of the sign law: ``sgn(S_k)`` or the implicit selection of ``Sgn(S_{k+1})`` for the
    prediction ``S_{k+1} = S_k - dt (kappa S_k + eta xi)``."""
    if implicit:
        return implicit_sgn(S - dt * kappa * S, dt * eta)
    return sgn(S)


@njit(inline="always")
def _quotient(num: float, den: float) -> float:
    """``num / den``, NaN at ``den == 0`` in compiled and plain-Python code alike (plain Python would raise)."""
    if den == 0.0:
        return math.nan
    return num / den


# -- aggregated ---------------------------------------------------------------------------------------------
def aggregated_hsmc_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN201
    """One sample of the aggregated hierarchical law (:class:`AggregatedHSMC`; the module docstring)."""
    c1 = cp[_AG_C1]
    c2 = cp[_AG_C2]
    alpha = cp[_AG_ALPHA]
    kappa = cp[_AG_KAPPA]
    eta = cp[_AG_ETA]
    e1 = q[0] - R[0, 0]
    e1_d = q_dot[0] - R[0, 1]
    e2 = q[1] - R[1, 0]
    e2_d = q_dot[1] - R[1, 1]
    b1 = G_n[0, 0]
    b2 = G_n[1, 0]
    s1 = c1 * e1 + e1_d
    s2 = c2 * e2 + e2_d
    S = alpha * s1 + s2
    a1 = R[0, 2] - F_n[0] - c1 * e1_d  # b1 u_eq1
    a2 = R[1, 2] - F_n[1] - c2 * e2_d  # b2 u_eq2
    den = alpha * b1 + b2
    xi = _reach(S, dt, kappa, eta, cp[_AG_DISC] == 1.0)
    u[0] = _quotient(alpha * a1 + a2 - kappa * S - eta * xi, den)
    info[0] = s1
    info[1] = s2
    info[2] = S
    info[3] = _quotient(a1, b1)
    info[4] = _quotient(a2, b2)
    info[5] = den
    info[6] = xi
    return 0.0


@register_underactuated
@dataclass(frozen=True)
class AggregatedHSMC(_TwoByOne):
    """Parameters of the aggregated hierarchical sliding-mode law (Qian and Yi 2015, sec. 4.2).

    ``S = alpha (c1 e1 + e1') + (c2 e2 + e2')``; ``u = (alpha b1 u_eq1 + b2 u_eq2 - kappa S - eta sgn S) /
    (alpha b1 + b2)`` (module docstring). Defaults: the gains of OpenSMC's crane benchmark. In OpenSMC's sign
    (``e = q_d - q``) its ``S`` is ``-S`` here and the same gains give the same ``u``.

    Attributes
    ----------
    c1 : float
        Slope of the first subsystem's surface [1/s], > 0. 0.7.
    c2 : float
        Slope of the second subsystem's surface [1/s], > 0. 8.2.
    alpha : float
        Weight of ``s1`` in ``S`` [(q2-units) / (q1-units)]; may be negative (the crane needs it so). -2.3.
    kappa : float
        Proportional reaching gain [1/s], >= 0. 3.0.
    eta : float
        Switching gain [q2-units/s^2], >= 0. 0.1.
    discretization : {"explicit", "implicit"}
        Sampling of ``sgn(S)`` (module docstring). ``"explicit"``.
    """

    NAME: ClassVar[str] = "aggregated_hsmc"
    LABEL: ClassVar[str] = "aggregated HSMC"
    DESCRIPTION: ClassVar[str] = "Aggregated hierarchical SMC: S = alpha s1 + s2 (Qian and Yi 2015, sec. 4.2)"
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("s1", "s2", "S", "u_eq1", "u_eq2", "den", "xi")
    OPTIONS: ClassVar[dict[str, dict]] = {"discretization": DISCRETIZATION}
    ua_kernel = staticmethod(aggregated_hsmc_step)

    c1: float = 0.7
    c2: float = 8.2
    alpha: float = -2.3
    kappa: float = 3.0
    eta: float = 0.1
    discretization: str = "explicit"

    def _validate(self) -> None:
        super()._validate()
        for n in ("c1", "c2"):
            self._require(n, getattr(self, n) > 0.0, "> 0")


_AG_C1 = field_index(AggregatedHSMC, "c1")
_AG_C2 = field_index(AggregatedHSMC, "c2")
_AG_ALPHA = field_index(AggregatedHSMC, "alpha")
_AG_KAPPA = field_index(AggregatedHSMC, "kappa")
_AG_ETA = field_index(AggregatedHSMC, "eta")
_AG_DISC = field_index(AggregatedHSMC, "discretization")


# -- incremental --------------------------------------------------------------------------------------------
def incremental_hsmc_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN201
    """One sample of the incremental hierarchical law (:class:`IncrementalHSMC`; the module docstring)."""
    c1 = cp[_IN_C1]
    c2 = abs(cp[_IN_C2])
    c3 = cp[_IN_C3]
    kappa = cp[_IN_KAPPA]
    eta = cp[_IN_ETA]
    e1 = q[0] - R[0, 0]
    e1_d = q_dot[0] - R[0, 1]
    e2 = q[1] - R[1, 0]
    e2_d = q_dot[1] - R[1, 1]
    s1 = c1 * e1 + e1_d
    if e2 * s1 < 0.0:  # the sign rule: +|c2| when e2 s1 >= 0
        c2 = -c2
    s2 = c2 * e2 + s1
    s3 = c3 * e2_d + s2
    den = G_n[0, 0] + c3 * G_n[1, 0]
    a = R[0, 2] + c3 * R[1, 2] - F_n[0] - c3 * F_n[1] - c2 * e2_d - c1 * e1_d  # den u_eq
    xi = _reach(s3, dt, kappa, eta, cp[_IN_DISC] == 1.0)
    u[0] = _quotient(a - kappa * s3 - eta * xi, den)
    info[0] = s1
    info[1] = s2
    info[2] = s3
    info[3] = c2
    info[4] = _quotient(a, den)
    info[5] = den
    info[6] = xi
    return 0.0


@register_underactuated
@dataclass(frozen=True)
class IncrementalHSMC(_TwoByOne):
    """Parameters of the incremental hierarchical sliding-mode law (Qian and Yi 2015, sec. 4.3; Wang et al. 2004).

    ``s1 = c1 e1 + e1'``, ``s2 = c2 e2 + s1`` with ``c2 = +|c2|`` if ``e2 s1 >= 0`` else ``-|c2|``,
    ``s3 = c3 e2' + s2``; ``u`` makes ``s3' = -kappa s3 - eta sgn s3`` (module docstring). Defaults: the gains
    of OpenSMC's crane benchmark.

    Attributes
    ----------
    c1 : float
        First layer's slope [1/s], > 0. 0.85.
    c2 : float
        Magnitude of the second layer's coefficient [(q1-units/s) / (q2-units)], >= 0; its sign is switched
        by the rule above. 3.6.
    c3 : float
        Third layer's coefficient [(q1-units/s) / (q2-units/s)], > 0. 0.4.
    kappa : float
        Proportional reaching gain [1/s], >= 0. 0.3.
    eta : float
        Switching gain [q1-units/s^2], >= 0. 0.02.
    discretization : {"explicit", "implicit"}
        Sampling of ``sgn(s3)`` (module docstring). ``"explicit"``.
    """

    NAME: ClassVar[str] = "incremental_hsmc"
    LABEL: ClassVar[str] = "incremental HSMC"
    DESCRIPTION: ClassVar[str] = ("Incremental hierarchical SMC: s3 = c3 e2' + c2 e2 + s1 with a switched c2 "
                                  "(Qian and Yi 2015, sec. 4.3)")  # fmt: skip
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("s1", "s2", "s3", "c2", "u_eq", "den", "xi")
    OPTIONS: ClassVar[dict[str, dict]] = {"discretization": DISCRETIZATION}
    ua_kernel = staticmethod(incremental_hsmc_step)

    c1: float = 0.85
    c2: float = 3.6
    c3: float = 0.4
    kappa: float = 0.3
    eta: float = 0.02
    discretization: str = "explicit"

    def _validate(self) -> None:
        super()._validate()
        self._require("c1", self.c1 > 0.0, "> 0")
        self._require("c2", self.c2 >= 0.0, ">= 0 (its magnitude: the law switches its sign)")
        self._require("c3", self.c3 > 0.0, "> 0")


_IN_C1 = field_index(IncrementalHSMC, "c1")
_IN_C2 = field_index(IncrementalHSMC, "c2")
_IN_C3 = field_index(IncrementalHSMC, "c3")
_IN_KAPPA = field_index(IncrementalHSMC, "kappa")
_IN_ETA = field_index(IncrementalHSMC, "eta")
_IN_DISC = field_index(IncrementalHSMC, "discretization")


# -- combining ----------------------------------------------------------------------------------------------
def combining_hsmc_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN201
    """One sample of the combining hierarchical law (:class:`CombiningHSMC`; the module docstring)."""
    c = abs(cp[_CO_C])
    alpha = cp[_CO_ALPHA]
    kappa = cp[_CO_KAPPA]
    eta = cp[_CO_ETA]
    e1 = q[0] - R[0, 0]
    e1_d = q_dot[0] - R[0, 1]
    e2 = q[1] - R[1, 0]
    e2_d = q_dot[1] - R[1, 1]
    if e1 * e2 < 0.0:  # the sign rule: +|c| when e1 e2 >= 0
        c = -c
    z = e1 + c * e2
    z_d = e1_d + c * e2_d
    S = alpha * z + z_d
    den = G_n[0, 0] + c * G_n[1, 0]
    a = R[0, 2] + c * R[1, 2] - F_n[0] - c * F_n[1] - alpha * z_d  # den u_eq
    xi = _reach(S, dt, kappa, eta, cp[_CO_DISC] == 1.0)
    u[0] = _quotient(a - kappa * S - eta * xi, den)
    info[0] = z
    info[1] = z_d
    info[2] = S
    info[3] = c
    info[4] = _quotient(a, den)
    info[5] = den
    info[6] = xi
    return 0.0


@register_underactuated
@dataclass(frozen=True)
class CombiningHSMC(_TwoByOne):
    """Parameters of the combining hierarchical sliding-mode law (Qian and Yi 2015, sec. 4.4).

    ``z = e1 + c e2`` with ``c = +|c|`` if ``e1 e2 >= 0`` else ``-|c|``, ``S = alpha z + z'``; ``u`` makes
    ``S' = -kappa S - eta sgn S`` (module docstring). Defaults: the gains of OpenSMC's crane benchmark.

    Attributes
    ----------
    c : float
        Magnitude of the combining coefficient [(q1-units) / (q2-units)], >= 0; its sign is switched by the
        rule above. 0.242.
    alpha : float
        Slope of ``S = alpha z + z'`` [1/s], > 0. 0.487.
    kappa : float
        Proportional reaching gain [1/s], >= 0. 1.0.
    eta : float
        Switching gain [q1-units/s^2], >= 0. 0.05.
    discretization : {"explicit", "implicit"}
        Sampling of ``sgn(S)`` (module docstring). ``"explicit"``.
    """

    NAME: ClassVar[str] = "combining_hsmc"
    LABEL: ClassVar[str] = "combining HSMC"
    DESCRIPTION: ClassVar[str] = ("Combining hierarchical SMC: z = e1 + c e2 with a switched c, S = alpha z + z' "
                                  "(Qian and Yi 2015, sec. 4.4)")  # fmt: skip
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("z", "z_dot", "S", "c", "u_eq", "den", "xi")
    OPTIONS: ClassVar[dict[str, dict]] = {"discretization": DISCRETIZATION}
    ua_kernel = staticmethod(combining_hsmc_step)

    c: float = 0.242
    alpha: float = 0.487
    kappa: float = 1.0
    eta: float = 0.05
    discretization: str = "explicit"

    def _validate(self) -> None:
        super()._validate()
        self._require("c", self.c >= 0.0, ">= 0 (its magnitude: the law switches its sign)")
        self._require("alpha", self.alpha > 0.0, "> 0")


_CO_C = field_index(CombiningHSMC, "c")
_CO_ALPHA = field_index(CombiningHSMC, "alpha")
_CO_KAPPA = field_index(CombiningHSMC, "kappa")
_CO_ETA = field_index(CombiningHSMC, "eta")
_CO_DISC = field_index(CombiningHSMC, "discretization")
