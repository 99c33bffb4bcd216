"""Energy-based swing-up of a pendulum on a cart (Astrom and Furuta 2000), with a weak cart-centring term.

The plant is a pendulum on a cart, ``q = (x, theta)`` (cart position [m], pole angle [rad], ``theta = 0``
upright), one input, the force on the cart ``u`` [N], nominally ``q'' = F_n + G_n u``. Seen from the pole,
the cart's acceleration ``a = x''`` is the input: for a pole of mass ``m`` whose centre of mass is ``l`` from
the pivot and whose moment of inertia about the pivot is ``J``, the pole's equation is

    J theta'' = m g l sin(theta) - sigma m l a cos(theta),

``sigma = +1`` when a positive ``theta`` tilts the pole towards positive ``x`` (its centre of mass at
``(x + l sin(theta), l cos(theta))``), ``sigma = -1`` for the opposite orientation of ``theta``. The pole's
energy relative to upright is

    E - E0 = J theta'^2 / 2 + m g l (cos(theta) - 1)          [J]

(``E0 = m g l`` with the pivot as the zero of height, ``E - E0 = -2 m g l`` hanging at rest), and along the
motion ``d(E - E0)/dt = -sigma m l a theta' cos(theta)``. Astrom and Furuta's law (their eq. for the pivot
acceleration, with their ``sigma = +1``), ``a = sat_{n g}(k (E - E0) sgn(theta' cos(theta)))``, makes
``V = (E - E0)^2 / 2`` decrease, ``V' = -k sigma^2 m l (E - E0)^2 |theta' cos(theta)| <= 0`` while unsaturated.
With either orientation it reads

    a_E = sat_{n g}( -k (E - E0) sgn(theta' c_a) ),     c_a = d theta'' / d a = -sigma m l cos(theta) / J,

and ``c_a`` is what the nominal model gives: with ``u = (a - F_n[0]) / G_n[0, 0]`` the pole row is
``theta'' = F_n[1] + (G_n[1, 0] / G_n[0, 0]) (a - F_n[0])``, so ``sgn(c_a) = sgn(G_n[1, 0] G_n[0, 0])``. The
kernel reads the sign of the coupling from ``G_n`` and so needs no convention flag; for ``sigma = +1`` it is
Astrom and Furuta's formula term for term. ``sgn(0) = 0``: at ``theta' = 0`` or ``cos(theta) = 0`` the law
pushes nothing (the energy cannot be changed there).

The swing-up law alone lets the cart drift (nothing in it sees ``x``). A weak PD on the cart,
``a_x = -kx (x - x_d) - kv (x' - x_d')`` (``R[0]`` the cart's reference), is added after the saturation:
``a = a_E + a_x``, and ``u = (a - F_n[0]) / G_n[0, 0]`` makes the nominal cart acceleration ``a``. The PD
takes energy in or out of the pole as well; with gains well below the swing's own bandwidth the energy
loop still dominates (measured in the tests, not proved). The pole's reference ``R[1]`` is not used: the
target is the upright energy.

A vanishing ``G_n[0, 0]`` gives a non-finite ``u`` (IEEE division), which stops the run; on a cart-pole
``G_n[0, 0] = J / det(M) > 0`` everywhere.

References
----------
K. J. Astrom, K. Furuta, "Swinging up a pendulum by energy control", Automatica 36(2), 287-295, 2000.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .. import _jit
from .base import sgn
from .underactuated import UnderactuatedLaw, field_index, register_underactuated

__all__ = ["EnergySwingUp", "energy_swing_up_step", "pendulum_energy"]


@_jit.njit(inline="always")
def pendulum_energy(theta: Any, theta_dot: Any, m: float, l: float, g: float, J: float) -> Any:  # noqa: E741
    """The pole's energy relative to upright, ``E - E0 = J theta'^2 / 2 + m g l (cos(theta) - 1)`` [J]
    (``theta = 0`` upright [rad], ``theta'`` [rad/s]; ``J`` about the pivot [kg m^2], ``l`` pivot to centre of
    mass [m]). Compiled for numbers; its ``py_func`` takes arrays too."""
    return 0.5 * J * theta_dot * theta_dot + m * g * l * (np.cos(theta) - 1.0)


def energy_swing_up_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN201
    """One sample of :class:`EnergySwingUp` (equations in the module docstring); no state.

    ``info = (E - E0, a_E, a_x, a)``: the energy error [J], the saturated energy term, the centring term and
    the commanded cart acceleration [m/s^2].
    """
    g = cp[_G]
    e_err = pendulum_energy(q[1], q_dot[1], cp[_M], cp[_L], g, cp[_J])
    # sgn(d theta''/d a) from the nominal model: G_n[1, 0] / G_n[0, 0] without the division
    a_e = -cp[_K] * e_err * sgn(q_dot[1] * G_n[1, 0] * G_n[0, 0])
    lim = cp[_NG] * g
    if a_e > lim:
        a_e = lim
    elif a_e < -lim:
        a_e = -lim
    a_x = -cp[_KX] * (q[0] - R[0, 0]) - cp[_KV] * (q_dot[0] - R[0, 1])
    a = a_e + a_x
    u[0] = (a - F_n[0]) / G_n[0, 0]
    info[0] = e_err
    info[1] = a_e
    info[2] = a_x
    info[3] = a
    return 0.0


@register_underactuated
@dataclass(frozen=True)
class EnergySwingUp(UnderactuatedLaw):
    """Parameters of the energy-based swing-up of Astrom and Furuta (2000) with a cart-centring PD.

    Attributes
    ----------
    m : float
        Pole mass [kg]. Default 0.1 (Liu's pendulum, :mod:`hosmc.pendulum`).
    l : float
        Distance from the pivot to the pole's centre of mass [m]. Default 0.5 (Liu's half-length).
    g : float
        Gravitational acceleration [m/s^2]. Default 9.8 (Liu's).
    J : float
        Pole's moment of inertia about the pivot [kg m^2]. Default ``4/3 m l^2`` of a uniform rod with the
        default ``m`` and ``l`` (1/30).
    k : float
        Energy gain [(m/s^2) / J]. Default 20 (GUESS: ``k |E - E0|`` at hanging is 4 ``n_g g`` with the default
        pole, so the law is saturated, Astrom and Furuta's bang-bang regime, until the energy is near ``E0``).
    n_g : float
        Bound of the energy term's acceleration in units of ``g`` (``n`` of the paper) [-]. Default 0.5 (GUESS:
        on Liu's cart-pole from hanging the energy comes within 5 % of ``E0`` in about 3 s with the cart
        within 0.9 m of its start; ``n_g = 1`` takes 2 s and 1.7 m, ``n_g = 2`` 1.1 s and 2.3 m).
    kx : float
        Cart-centring stiffness [1/s^2]. Default 1 (GUESS, a choice: weak against the pole's
        ``sqrt(m g l / J) ~ 4.3 rad/s``).
    kv : float
        Cart-centring damping [1/s]. Default 2 (GUESS: ``2 sqrt(kx)``, a critically damped cart).
    """

    NAME: ClassVar[str] = "energy_swing_up"
    LABEL: ClassVar[str] = "Energy swing-up"
    DESCRIPTION: ClassVar[str] = "energy-based swing-up of a pendulum on a cart (Astrom and Furuta 2000)"
    STATE_NAMES: ClassVar[tuple[str, ...]] = ()
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("E_err", "a_E", "a_x", "a")
    ua_kernel = staticmethod(energy_swing_up_step)

    m: float = 0.1
    l: float = 0.5  # noqa: E741 - the paper's name
    g: float = 9.8
    J: float = 4.0 / 3.0 * 0.1 * 0.5**2
    k: float = 20.0
    n_g: float = 0.5
    kx: float = 1.0
    kv: float = 2.0

    def _validate(self) -> None:
        for n in ("m", "l", "g", "J", "n_g"):
            self._require(n, getattr(self, n) > 0.0, "> 0")
        for n in ("k", "kx", "kv"):
            self._require(n, getattr(self, n) >= 0.0, ">= 0")

    def initial_state(self) -> np.ndarray:
        """No state."""
        return np.zeros(0)

    def check_plant(self, plant: Any) -> None:
        """A pendulum on a cart: ``q = (x, theta)`` and one input (the force on the cart)."""
        self.require_axes(plant, 2, 1)

    def energy(self, theta: Any, theta_dot: Any) -> Any:
        """``E - E0`` [J] of the pole at ``(theta, theta')`` (arrays allowed), with this law's ``m, l, g, J``."""
        energy = getattr(pendulum_energy, "py_func", pendulum_energy)
        return energy(np.asarray(theta, float), np.asarray(theta_dot, float), self.m, self.l, self.g, self.J)


_M = field_index(EnergySwingUp, "m")
_L = field_index(EnergySwingUp, "l")
_G = field_index(EnergySwingUp, "g")
_J = field_index(EnergySwingUp, "J")
_K = field_index(EnergySwingUp, "k")
_NG = field_index(EnergySwingUp, "n_g")
_KX = field_index(EnergySwingUp, "kx")
_KV = field_index(EnergySwingUp, "kv")
