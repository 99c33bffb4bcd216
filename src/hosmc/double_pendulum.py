"""A double inverted pendulum on a cart: an underactuated plant (three coordinates, one force).

A cart of mass ``mc`` on a horizontal rail carries link 1, hinged at the cart; link 2 is hinged at the end of
link 1. The links are rigid bodies: masses ``m1``, ``m2``, lengths ``L1``, ``L2``, centres of mass at ``lc1``,
``lc2`` from their lower joints, moments of inertia ``I1``, ``I2`` about their centres of mass. Coordinates
``q = (x, theta1, theta2)``: the cart position ``x`` [m] in the direction of the force, and the **absolute**
angles of the links from upright [rad] (``theta2`` is link 2's angle to the vertical, not to link 1), both
positive when the link leans towards ``-x`` (counterclockwise, ``x`` pointing right), as the pole of
:mod:`hosmc.cart_pole`. The input ``u`` is the horizontal force on the cart [N]. The centres of mass are at::

    p1 = (x - lc1 sin(theta1),                    lc1 cos(theta1))
    p2 = (x - L1 sin(theta1) - lc2 sin(theta2),   L1 cos(theta1) + lc2 cos(theta2))

With ``a1 = m1 lc1 + m2 L1``, ``a2 = m2 lc2``, ``b = m2 L1 lc2``, ``s_i = sin(theta_i)``, ``c_i = cos(theta_i)``,
``s12 = sin(theta1 - theta2)``, the kinetic energy ``T = sum_i (m_i |p_i'|^2 + I_i theta_i'^2) / 2 + mc x'^2 / 2``
and the potential ``V = g (a1 c1 + a2 c2)`` give by Lagrange's equations, in the form of
:class:`hosmc.vector_plant.LagrangianPlant`, ``M(q) q'' + C(q, q') q' + g(q) + f(q') = B u``::

    M = [[mc + m1 + m2,   -a1 c1,                     -a2 c2                    ],
         [-a1 c1,         m1 lc1^2 + m2 L1^2 + I1,    b cos(theta1 - theta2)    ],
         [-a2 c2,         b cos(theta1 - theta2),     m2 lc2^2 + I2             ]]

    C(q, q') q' = (a1 s1 theta1'^2 + a2 s2 theta2'^2,   b s12 theta2'^2,   -b s12 theta1'^2)
    g(q)        = (0,   -g a1 s1,   -g a2 s2)
    f(q')       = (b_c x',   b1 theta1' - b2 (theta2' - theta1'),   b2 (theta2' - theta1'))
    B           = (1, 0, 0)

(``C`` from the Christoffel symbols of ``M``; ``h = C q' + g + f`` is what :func:`double_pendulum_h` fills).
The friction is viscous: ``b_c`` of the cart on the rail, ``b1`` at joint 1 (cart - link 1, on
``theta1'``), ``b2`` at joint 2 (link 1 - link 2, on the relative rate ``theta2' - theta1'``), so the
friction dissipates ``b_c x'^2 + b1 theta1'^2 + b2 (theta2' - theta1')^2``.

The default parameters are the physical parameters of the configuration of the dip-smc-pso project
(github.com/theSadeQ/dip-smc-pso, ``config.yaml``, section ``physics``): ``mc = 1.5`` kg, ``m1 = 0.2``,
``m2 = 0.15`` kg, ``L1 = 0.4``, ``L2 = 0.3`` m, ``lc1 = 0.2``, ``lc2 = 0.15`` m, ``I1 = 0.0081``,
``I2 = 0.0034`` kg m^2, ``g = 9.81``, cart friction 0.2, joint frictions 0.005 and 0.004, with its force
limit of 150 N (:data:`FORCE_LIMIT`, for the actuator: the plant itself does not limit ``u``). The inertias
are those of its later configurations (earlier ones had ``I1 = 0.00265``, ``I2 = 0.00115``). The equations
are derived here, not taken from that project. Two differences of convention from it: its angles grow
towards ``+x`` (``theta`` there is ``-theta`` here), and its joint-2 friction acts on ``theta2'`` rather
than on the joint's relative rate.

Valid region: the cart on its rail, ``|x| <= x_max`` with ``x_max = 5`` m by default (the cart-position
limits of that project's full-model configuration; a choice). The angles are free.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .validation import ParameterError, check_number
from .vector_plant import LagrangianPlant

__all__ = [
    "FORCE_LIMIT", "DoublePendulumParams", "double_pendulum_M", "double_pendulum_h", "double_pendulum_B",
    "double_pendulum_valid", "double_pendulum_energy", "double_pendulum_cart",
]  # fmt: skip

#: The force limit of the dip-smc-pso configuration [N] (``max_force``), for an actuator's clip.
FORCE_LIMIT = 150.0

_LABELS = {
    "labels": ("x", "theta1", "theta2"), "units": ("m", "rad", "rad"), "input_labels": ("F",), "input_units": ("N",),
}  # fmt: skip


@dataclass(frozen=True)
class DoublePendulumParams:
    """Parameters of the double inverted pendulum on a cart (defaults: the dip-smc-pso project's configuration).

    Attributes
    ----------
    mc : float
        Cart mass [kg], > 0. 1.5.
    m1, m2 : float
        Link masses [kg], > 0. 0.2, 0.15.
    L1, L2 : float
        Link lengths [m], > 0. 0.4, 0.3. ``L1`` is the distance between the joints; ``L2`` enters only as the
        bound of ``lc2`` (and the tip position).
    lc1, lc2 : float
        Distance of each link's centre of mass from its lower joint [m], in ``[0, L_i]``. 0.2, 0.15.
    I1, I2 : float
        Moment of inertia of each link about its centre of mass [kg m^2], > 0. 0.0081, 0.0034.
    g : float
        Gravitational acceleration [m/s^2], >= 0. 9.81.
    b_c : float
        Viscous friction of the cart on the rail [N s/m], >= 0. 0.2.
    b1, b2 : float
        Viscous friction of joint 1 (cart - link 1) and joint 2 (link 1 - link 2, on the relative rate)
        [N m s/rad], >= 0. 0.005, 0.004.
    x_max : float
        Half-length of the rail: the valid region is ``|x| <= x_max`` [m], > 0. 5.0 (a choice).
    """

    mc: float = 1.5
    m1: float = 0.2
    m2: float = 0.15
    L1: float = 0.4
    L2: float = 0.3
    lc1: float = 0.2
    lc2: float = 0.15
    I1: float = 0.0081
    I2: float = 0.0034
    g: float = 9.81
    b_c: float = 0.2
    b1: float = 0.005
    b2: float = 0.004
    x_max: float = 5.0

    def __post_init__(self) -> None:
        for name in ("mc", "m1", "m2", "L1", "L2", "I1", "I2", "x_max"):
            check_number("double_pendulum_cart", name, getattr(self, name), lo=0.0, lo_open=True)
        for name in ("g", "b_c", "b1", "b2"):
            check_number("double_pendulum_cart", name, getattr(self, name), lo=0.0)
        for lc, length in (("lc1", "L1"), ("lc2", "L2")):
            check_number("double_pendulum_cart", lc, getattr(self, lc), lo=0.0)
            if getattr(self, lc) > getattr(self, length):
                raise ParameterError(
                    "double_pendulum_cart", lc, f"be <= {length} = {getattr(self, length)!r}", getattr(self, lc)
                )


def double_pendulum_M(t: float, q: np.ndarray, p: Any, out: np.ndarray) -> None:
    """Mass matrix ``M(q)`` [kg, kg m, kg m^2] (symmetric positive definite) into ``out`` (3, 3)."""
    a1 = p.m1 * p.lc1 + p.m2 * p.L1
    a2 = p.m2 * p.lc2
    m01 = -a1 * math.cos(q[1])
    m02 = -a2 * math.cos(q[2])
    m12 = p.m2 * p.L1 * p.lc2 * math.cos(q[1] - q[2])
    out[0, 0] = p.mc + p.m1 + p.m2
    out[0, 1] = m01
    out[1, 0] = m01
    out[0, 2] = m02
    out[2, 0] = m02
    out[1, 1] = p.m1 * p.lc1 * p.lc1 + p.m2 * p.L1 * p.L1 + p.I1
    out[1, 2] = m12
    out[2, 1] = m12
    out[2, 2] = p.m2 * p.lc2 * p.lc2 + p.I2


def double_pendulum_h(t: float, q: np.ndarray, qd: np.ndarray, p: Any, out: np.ndarray) -> None:
    """``h = C(q, q') q' + g(q) + f(q')`` [N, N m, N m] into ``out`` (3,): Coriolis/centrifugal, gravity,
    friction."""
    a1 = p.m1 * p.lc1 + p.m2 * p.L1
    a2 = p.m2 * p.lc2
    b = p.m2 * p.L1 * p.lc2
    s1 = math.sin(q[1])
    s2 = math.sin(q[2])
    s12 = math.sin(q[1] - q[2])
    w1 = qd[1]
    w2 = qd[2]
    joint2 = p.b2 * (w2 - w1)
    out[0] = a1 * s1 * w1 * w1 + a2 * s2 * w2 * w2 + p.b_c * qd[0]
    out[1] = b * s12 * w2 * w2 - p.g * a1 * s1 + p.b1 * w1 - joint2
    out[2] = -b * s12 * w1 * w1 - p.g * a2 * s2 + joint2


def double_pendulum_B(t: float, q: np.ndarray, p: Any, out: np.ndarray) -> None:
    """Input map ``B = (1, 0, 0)``: the force acts on the cart only, into ``out`` (3, 1)."""
    out[0, 0] = 1.0


def double_pendulum_valid(t: float, q: np.ndarray, qd: np.ndarray, p: Any) -> bool:
    """Valid region: the cart on its rail, ``|x| <= x_max``."""
    return abs(q[0]) <= p.x_max


def double_pendulum_energy(params: DoublePendulumParams, q: Any, qd: Any) -> float:
    """Mechanical energy ``q'^T M(q) q' / 2 + V(q)`` [J], ``V = g (a1 (cos(theta1) - 1) + a2 (cos(theta2) - 1))``
    with ``a1 = m1 lc1 + m2 L1``, ``a2 = m2 lc2`` (zero with both links upright: upright at rest ``E = 0``,
    both hanging at rest ``-2 g (a1 + a2)``).

    Without friction and force it is conserved (a test of the model and of the integration).
    """
    q = np.asarray(q, dtype=np.float64)
    qd = np.asarray(qd, dtype=np.float64)
    M = np.zeros((3, 3))
    double_pendulum_M(0.0, q, params, M)
    P = params
    V = P.g * ((P.m1 * P.lc1 + P.m2 * P.L1) * (math.cos(q[1]) - 1.0) + P.m2 * P.lc2 * (math.cos(q[2]) - 1.0))
    return float(0.5 * qd @ M @ qd + V)


def double_pendulum_cart(
    params: DoublePendulumParams | None = None, nominal: DoublePendulumParams | None = None, **overrides: float
) -> LagrangianPlant:
    """The double inverted pendulum on a cart as a :class:`~hosmc.vector_plant.LagrangianPlant` named
    ``"double_pendulum_cart"`` (n = 3, m = 1).

    Parameters
    ----------
    params : DoublePendulumParams, optional
        True parameters (default :class:`DoublePendulumParams`()).
    nominal : DoublePendulumParams, optional
        The controller's model; default: the true parameters.
    **overrides : float
        Fields of :class:`DoublePendulumParams` changed in the true parameters (and so in the default nominal
        one), e.g. ``double_pendulum_cart(b_c=0.0, b1=0.0, b2=0.0)``.

    Examples
    --------
    >>> plant = double_pendulum_cart()
    >>> plant.n, plant.m, plant.labels, plant.input_labels
    (3, 1, ('x', 'theta1', 'theta2'), ('F',))
    """
    params = DoublePendulumParams() if params is None else params
    if overrides:
        params = dataclasses.replace(params, **overrides)
    return LagrangianPlant(
        "double_pendulum_cart", double_pendulum_M, double_pendulum_h, double_pendulum_B, params, n=3, m=1,
        nominal=nominal, valid=double_pendulum_valid, **_LABELS,
    )  # fmt: skip
