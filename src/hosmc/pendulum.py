"""The single inverted pendulum on a cart used by the paper (Liu's benchmark model), SPEC section 1.

State ``x = [theta, theta']`` (rad, rad/s), ``theta = 0`` upright; input ``u`` = horizontal force on the
cart [N]. With ``S = l (4/3 - m cos^2(theta) / (mc + m))``::

    F = (g sin(theta) - m l theta'^2 cos(theta) sin(theta) / (mc + m)) / S      [rad/s^2]
    G = (cos(theta) / (mc + m)) / S                                              [rad/s^2 per N]

The paper names the plant but gives neither equations nor parameters: this model and its values are
INFERRED (J. Liu, *Sliding Mode Control Using MATLAB*, 2017). ``G -> 0`` at ``|theta| = pi/2``, where
every controller divides by ``G_n``; that is the edge of the valid region.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .plant import Plant
from .validation import check_number

__all__ = ["PendulumParams", "pendulum_F", "pendulum_G", "pendulum_valid", "inverted_pendulum"]


@dataclass(frozen=True)
class PendulumParams:
    """Primary parameters of the cart-pendulum (INFERRED from Liu's model).

    Attributes
    ----------
    mc : float
        Cart mass [kg].
    m : float
        Pole mass [kg].
    l : float
        Pole half-length [m].
    g : float
        Gravitational acceleration [m/s^2] (Liu uses 9.8).
    """

    mc: float = 1.0
    m: float = 0.1
    l: float = 0.5
    g: float = 9.8

    def __post_init__(self) -> None:
        for name in ("mc", "m", "l", "g"):
            check_number("pendulum", name, getattr(self, name), lo=0.0, lo_open=True)


def pendulum_F(t: float, x: float, xd: float, p: PendulumParams) -> float:
    """Drift term ``F(theta, theta')`` [rad/s^2], SPEC 1.1."""
    c = math.cos(x)
    s = math.sin(x)
    mt = p.mc + p.m
    S = p.l * (4.0 / 3.0 - p.m * c * c / mt)
    return (p.g * s - p.m * p.l * xd * xd * c * s / mt) / S


def pendulum_G(t: float, x: float, xd: float, p: PendulumParams) -> float:
    """Input gain ``G(theta)`` [rad/s^2 per N], SPEC 1.1."""
    c = math.cos(x)
    mt = p.mc + p.m
    S = p.l * (4.0 / 3.0 - p.m * c * c / mt)
    return c / mt / S


def pendulum_valid(t: float, x: float, xd: float, p: PendulumParams) -> bool:
    """Valid region ``|theta| < pi/2`` (the pole above the cart; ``G`` vanishes at the edge)."""
    return abs(x) < 0.5 * math.pi


def inverted_pendulum(params: PendulumParams | None = None, nominal: PendulumParams | None = None) -> Plant:
    """The paper's plant with true ``params`` and the controller's ``nominal`` model (default: equal)."""
    params = PendulumParams() if params is None else params
    return Plant(
        "inverted_pendulum",
        pendulum_F,
        pendulum_G,
        params,
        nominal=nominal,
        valid=pendulum_valid,
        labels=("theta", "theta_dot", "force"),
        units=("rad", "rad/s", "N"),
    )
