"""The cart-pole with the cart as a degree of freedom: an underactuated plant (two coordinates, one force).

A cart of mass ``mc`` on a horizontal rail carries a pole, a uniform rod of mass ``m`` and half-length ``l``
(its centre of mass at ``l`` from the pivot, its moment of inertia about the centre ``m l^2 / 3``), hinged at
the cart. Coordinates ``q = (x, theta)``: the cart position ``x`` [m] along the rail, in the direction of the
force, and the pole angle ``theta`` [rad] from upright (``theta = 0`` up, ``theta = pi`` hanging), positive
when the pole leans towards ``-x`` (counterclockwise, ``x`` pointing right). The input ``u`` is the horizontal
force on the cart [N]. The pole's centre of mass is at ``(x - l sin(theta), l cos(theta))``.

The Euler-Lagrange equations, in the form of :class:`hosmc.vector_plant.LagrangianPlant`,
``M(q) q'' + h(q, q') = B u``::

    M = [[mc + m,            -m l cos(theta)],
         [-m l cos(theta),   (4/3) m l^2    ]]                                   [kg, kg m, kg m^2]
    h = (m l sin(theta) theta'^2 + b_c x',  -m g l sin(theta) + b_p theta')      [N, N m]
    B = (1, 0)

with viscous friction of the cart on the rail (``b_c``) and of the pole's joint (``b_p``). The kinetic
energy is ``T = (mc + m) x'^2 / 2 - m l cos(theta) x' theta' + (2/3) m l^2 theta'^2`` and the potential
``V = m g l cos(theta)``. This is the classic cart-pole benchmark (Barto, Sutton and Anderson, *Neuronlike
adaptive elements that can solve difficult learning control problems*, IEEE Trans. SMC 13(5), 1983), with
viscous instead of Coulomb friction and ``theta`` counted the other way round (theirs grows towards ``+x``).

Eliminating ``x''`` from the two rows gives, with ``S = l (4/3 - m cos^2(theta) / (mc + m))``::

    theta'' = (g sin(theta) - m l theta'^2 cos(theta) sin(theta) / (mc + m)
               + cos(theta) (u - b_c x') / (mc + m) - b_p theta' / (m l)) / S

which, for ``b_c = b_p = 0``, is the paper's scalar pendulum of :mod:`hosmc.pendulum` (Liu's model) at every
state: that model is this plant's pole row with the cart's motion left out of the state. The default
parameters are Liu's (``mc = 1``, ``m = 0.1``, ``l = 0.5``, ``g = 9.8``), which are also the values of
Barto, Sutton and Anderson's benchmark. With cart friction the pole sees the force ``u - b_c x'``. (OpenSMC's
``InvertedPendulum`` is another model: a point-mass pole at ``l``, without the rod's ``4/3``.)

Valid region: the cart on its rail, ``|x| <= x_max``. The default ``x_max = 2.4`` m is the track of Barto,
Sutton and Anderson's benchmark (a choice: Liu's model has no rail). The pole angle is free (swing-up goes
through ``|theta| = pi/2``, where the input no longer reaches the pole, ``G[1] = 0``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .validation import check_number
from .vector_plant import LagrangianPlant

__all__ = [
    "CartPoleParams", "cart_pole_M", "cart_pole_h", "cart_pole_B", "cart_pole_valid", "cart_pole_energy",
    "pole_energy", "cart_pole",
]  # fmt: skip

_LABELS = {"labels": ("x", "theta"), "units": ("m", "rad"), "input_labels": ("F",), "input_units": ("N",)}


@dataclass(frozen=True)
class CartPoleParams:
    """Parameters of the cart-pole (defaults: Liu's pendulum, :class:`hosmc.pendulum.PendulumParams`).

    Attributes
    ----------
    mc : float
        Cart mass [kg], > 0. 1.0.
    m : float
        Pole mass [kg], > 0. 0.1.
    l : float
        Pole half-length: distance of its centre of mass from the pivot [m], > 0. 0.5. The pole is a uniform
        rod (moment of inertia ``m l^2 / 3`` about its centre).
    g : float
        Gravitational acceleration [m/s^2], >= 0. 9.8 (Liu's value).
    b_c : float
        Viscous friction of the cart on the rail [N s/m], >= 0. 0.0 (off: the scalar pendulum's model).
    b_p : float
        Viscous friction of the pole's joint [N m s/rad], >= 0. 0.0 (off).
    x_max : float
        Half-length of the rail: the valid region is ``|x| <= x_max`` [m], > 0. 2.4 (the track of Barto,
        Sutton and Anderson's cart-pole; a choice).
    """

    mc: float = 1.0
    m: float = 0.1
    l: float = 0.5
    g: float = 9.8
    b_c: float = 0.0
    b_p: float = 0.0
    x_max: float = 2.4

    def __post_init__(self) -> None:
        for name in ("mc", "m", "l", "x_max"):
            check_number("cart_pole", name, getattr(self, name), lo=0.0, lo_open=True)
        for name in ("g", "b_c", "b_p"):
            check_number("cart_pole", name, getattr(self, name), lo=0.0)


def cart_pole_M(t: float, q: np.ndarray, p: Any, out: np.ndarray) -> None:
    """Mass matrix ``M(q)`` [kg, kg m, kg m^2] (symmetric positive definite) into ``out`` (2, 2)."""
    k = -p.m * p.l * math.cos(q[1])
    out[0, 0] = p.mc + p.m
    out[0, 1] = k
    out[1, 0] = k
    out[1, 1] = (4.0 / 3.0) * p.m * p.l * p.l


def cart_pole_h(t: float, q: np.ndarray, qd: np.ndarray, p: Any, out: np.ndarray) -> None:
    """``h = C(q, q') q' + g(q) + f(q')`` [N, N m] into ``out`` (2,): centrifugal, gravity, friction."""
    s = math.sin(q[1])
    out[0] = p.m * p.l * s * qd[1] * qd[1] + p.b_c * qd[0]
    out[1] = -p.m * p.g * p.l * s + p.b_p * qd[1]


def cart_pole_B(t: float, q: np.ndarray, p: Any, out: np.ndarray) -> None:
    """Input map ``B = (1, 0)``: the force acts on the cart only, into ``out`` (2, 1)."""
    out[0, 0] = 1.0


def cart_pole_valid(t: float, q: np.ndarray, qd: np.ndarray, p: Any) -> bool:
    """Valid region: the cart on its rail, ``|x| <= x_max``."""
    return abs(q[0]) <= p.x_max


def cart_pole_energy(params: CartPoleParams, q: Any, qd: Any) -> float:
    """Mechanical energy ``q'^T M(q) q' / 2 + V(q)`` [J] of cart and pole, ``V = m g l (cos(theta) - 1)``
    (zero with the pole upright: the upright pole at rest has ``E = 0``, the hanging one ``-2 m g l``).

    Without friction and force it is conserved (a test of the model and of the integration).
    """
    q = np.asarray(q, dtype=np.float64)
    qd = np.asarray(qd, dtype=np.float64)
    M = np.zeros((2, 2))
    cart_pole_M(0.0, q, params, M)
    return float(0.5 * qd @ M @ qd + params.m * params.g * params.l * (math.cos(q[1]) - 1.0))


def pole_energy(params: CartPoleParams, theta: float, theta_dot: float) -> float:
    """The pole's own energy about its pivot [J], ``(2/3) m l^2 theta'^2 + m g l (cos(theta) - 1)``: zero for
    the pole upright at rest, ``-2 m g l`` hanging at rest; the cart's motion does not count.

    This is the energy of Astrom and Furuta's swing-up (*Swinging up a pendulum by energy control*,
    Automatica 36, 2000), who drive it to zero. Unlike :func:`cart_pole_energy` it is not conserved while
    the cart moves: ``d/dt pole_energy = m l cos(theta) theta' x'' - b_p theta'^2``.
    """
    return float(
        (2.0 / 3.0) * params.m * params.l * params.l * theta_dot * theta_dot
        + params.m * params.g * params.l * (math.cos(theta) - 1.0)
    )


def cart_pole(
    params: CartPoleParams | None = None, nominal: CartPoleParams | None = None, **overrides: float
) -> LagrangianPlant:
    """The cart-pole as a :class:`~hosmc.vector_plant.LagrangianPlant` named ``"cart_pole"`` (n = 2, m = 1).

    Parameters
    ----------
    params : CartPoleParams, optional
        True parameters (default :class:`CartPoleParams`()).
    nominal : CartPoleParams, optional
        The controller's model; default: the true parameters.
    **overrides : float
        Fields of :class:`CartPoleParams` changed in the true parameters (and so in the default nominal one),
        e.g. ``cart_pole(b_c=0.1, x_max=1.0)``.

    Examples
    --------
    >>> plant = cart_pole(b_c=0.1)
    >>> plant.n, plant.m, plant.labels, plant.input_labels
    (2, 1, ('x', 'theta'), ('F',))
    >>> plant.is_valid(0.0, [2.5, 0.0], [0.0, 0.0])
    False
    """
    params = CartPoleParams() if params is None else params
    if overrides:
        params = dataclasses.replace(params, **overrides)
    return LagrangianPlant(
        "cart_pole", cart_pole_M, cart_pole_h, cart_pole_B, params, n=2, m=1, nominal=nominal,
        valid=cart_pole_valid, **_LABELS,
    )  # fmt: skip
