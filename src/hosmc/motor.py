"""A DC motor position loop: a plant a user brings to the controllers (``docs/tuning_guide.md``).

State ``x = [theta, theta']`` (rad, rad/s), input ``u`` = armature current [A] (a current-controlled
drive: the electrical time constant is neglected). Newton's law for the rotor, ``J theta'' = K_t u -
b theta' - tau_c tanh(theta' / omega_c)``, in the control-affine form of :mod:`hosmc.plant`::

    F = -(b / J) theta' - (tau_c / J) tanh(theta' / omega_c)      [rad/s^2]
    G = K_t / J                                                  [rad/s^2 per A]

Coulomb friction is the smooth ``tanh`` form, not ``sign``: the loop integrates ``F`` with RK4, and a
discontinuous right-hand side at ``theta' = 0`` would make the sub-steps chatter without changing what the
controller sees. ``omega_c`` is the width of the transition (GUESS 0.01 rad/s, far below the speeds of a
move). The friction level ``tau_c`` = 0.005 N m (0.1 A of current) is a GUESS, as is its width; J, b and
K_t are the values of the worked example. The current limit ``|u| <= 2 A`` is not part of the plant: it is
the scenario's actuator clip (``[actuator] u_max = 2.0``), so that ``u`` (commanded) and ``u_applied``
(after the clip) are both recorded and ``saturated_share`` measures the limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .plant import Plant
from .validation import check_number

__all__ = ["MotorParams", "motor_F", "motor_G", "dc_motor"]


@dataclass(frozen=True)
class MotorParams:
    """Parameters of the DC motor.

    Attributes
    ----------
    J : float
        Rotor and load inertia [kg m^2]. 0.01.
    b : float
        Viscous friction [N m s/rad]. 0.1.
    K_t : float
        Torque constant [N m/A]. 0.05.
    tau_c : float
        Coulomb friction torque [N m], >= 0. GUESS: 0.005.
    omega_c : float
        Speed width of the smooth Coulomb term ``tanh(theta'/omega_c)`` [rad/s], > 0. GUESS: 0.01.
    """

    J: float = 0.01
    b: float = 0.1
    K_t: float = 0.05
    tau_c: float = 0.005
    omega_c: float = 0.01

    def __post_init__(self) -> None:
        for name in ("J", "K_t", "omega_c"):
            check_number("dc_motor", name, getattr(self, name), lo=0.0, lo_open=True)
        for name in ("b", "tau_c"):
            check_number("dc_motor", name, getattr(self, name), lo=0.0)


def motor_F(t: float, x: float, xd: float, p: MotorParams) -> float:
    """Drift ``F(theta')`` [rad/s^2]: viscous and smooth Coulomb friction over the inertia."""
    return -(p.b / p.J) * xd - (p.tau_c / p.J) * math.tanh(xd / p.omega_c)


def motor_G(t: float, x: float, xd: float, p: MotorParams) -> float:
    """Input gain ``K_t / J`` [rad/s^2 per A]."""
    return p.K_t / p.J


def dc_motor(params: MotorParams | None = None, nominal: MotorParams | None = None) -> Plant:
    """The DC motor with true ``params`` and the controller's ``nominal`` model (default: equal)."""
    params = MotorParams() if params is None else params
    return Plant(
        "dc_motor",
        motor_F,
        motor_G,
        params,
        nominal=nominal,
        labels=("theta", "theta_dot", "current"),
        units=("rad", "rad/s", "A"),
    )
