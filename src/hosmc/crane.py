"""The single-pendulum overhead crane of Qian and Yi: an underactuated plant (two coordinates, one force).

A trolley of mass ``M`` runs on a horizontal rail; a load, a point mass ``m``, hangs from it on a rigid
massless rope of length ``l``. Coordinates ``q = (x, theta)``: the trolley position ``x`` [m] in the direction
of the force and the swing angle ``theta`` [rad] from the vertical (``theta = 0`` hanging), positive when the
load is displaced towards ``+x``: the load is at ``(x + l sin(theta), -l cos(theta))``. The input ``u`` is the
horizontal force on the trolley [N]. The Euler-Lagrange equations, in the form of
:class:`hosmc.vector_plant.LagrangianPlant`, ``M(q) q'' + h(q, q') = B u``::

    M = [[M + m,             m l cos(theta)],
         [m l cos(theta),    m l^2         ]]                                    [kg, kg m, kg m^2]
    h = (-m l sin(theta) theta'^2 + b_x x',  m g l sin(theta))                   [N, N m]
    B = (1, 0)

and solved for the accelerations, with ``D = M + m sin^2(theta)``::

    x''     = (u - b_x x' + m l theta'^2 sin(theta) + m g sin(theta) cos(theta)) / D
    theta'' = -((u - b_x x' + m l theta'^2 sin(theta)) cos(theta) + (M + m) g sin(theta)) / (l D)

This is the model of D. Qian and J. Yi, *Hierarchical Sliding Mode Control for Under-actuated Cranes*,
Springer, 2015 (the single-pendulum crane, eq. 2.16 as OpenSMC cites it), with the parameters of their
Table 4.1 as defaults (``M = 37.32`` kg, ``m = 5`` kg, ``l = 1.05`` m, ``g = 9.81``) and an optional viscous
trolley friction ``b_x`` (theirs has none; default 0). With ``b_x = 0`` it is the same model as OpenSMC's
``SinglePendulumCrane`` (its state ordered ``(x, x', theta, theta')``).

Valid region (hosmc's choice, not the book's): the trolley on its rail, ``|x| <= x_max`` with ``x_max = 5`` m
by default (room for the 2 m transport step with an overshoot of 50 %), and the load below the trolley,
``|theta| < pi/2``: at ``pi/2`` the input no longer reaches the swing (``G[1] = 0``) and the hierarchical laws
divide by it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .validation import check_number
from .vector_plant import LagrangianPlant

__all__ = ["CraneParams", "crane_M", "crane_h", "crane_B", "crane_valid", "crane_energy", "overhead_crane"]

_LABELS = {"labels": ("x", "theta"), "units": ("m", "rad"), "input_labels": ("F",), "input_units": ("N",)}


@dataclass(frozen=True)
class CraneParams:
    """Parameters of the single-pendulum overhead crane (defaults: Qian and Yi 2015, Table 4.1).

    Attributes
    ----------
    M : float
        Trolley mass [kg], > 0. 37.32.
    m : float
        Load mass (a point mass) [kg], > 0. 5.0.
    l : float
        Rope length [m], > 0. 1.05.
    g : float
        Gravitational acceleration [m/s^2], >= 0. 9.81.
    b_x : float
        Viscous friction of the trolley on the rail [N s/m], >= 0. 0.0 (off, as in the book).
    x_max : float
        Half-length of the rail: the valid region is ``|x| <= x_max`` (and ``|theta| < pi/2``) [m], > 0. 5.0
        (a choice).
    """

    M: float = 37.32
    m: float = 5.0
    l: float = 1.05
    g: float = 9.81
    b_x: float = 0.0
    x_max: float = 5.0

    def __post_init__(self) -> None:
        for name in ("M", "m", "l", "x_max"):
            check_number("overhead_crane", name, getattr(self, name), lo=0.0, lo_open=True)
        for name in ("g", "b_x"):
            check_number("overhead_crane", name, getattr(self, name), lo=0.0)


def crane_M(t: float, q: np.ndarray, p: Any, out: np.ndarray) -> None:
    """Mass matrix ``M(q)`` [kg, kg m, kg m^2] (symmetric positive definite) into ``out`` (2, 2)."""
    k = p.m * p.l * math.cos(q[1])
    out[0, 0] = p.M + p.m
    out[0, 1] = k
    out[1, 0] = k
    out[1, 1] = p.m * p.l * p.l


def crane_h(t: float, q: np.ndarray, qd: np.ndarray, p: Any, out: np.ndarray) -> None:
    """``h = C(q, q') q' + g(q) + f(q')`` [N, N m] into ``out`` (2,): centrifugal, gravity, trolley friction."""
    s = math.sin(q[1])
    out[0] = -p.m * p.l * s * qd[1] * qd[1] + p.b_x * qd[0]
    out[1] = p.m * p.g * p.l * s


def crane_B(t: float, q: np.ndarray, p: Any, out: np.ndarray) -> None:
    """Input map ``B = (1, 0)``: the force acts on the trolley only, into ``out`` (2, 1)."""
    out[0, 0] = 1.0


def crane_valid(t: float, q: np.ndarray, qd: np.ndarray, p: Any) -> bool:
    """Valid region: the trolley on its rail, ``|x| <= x_max``, and the load below it, ``|theta| < pi/2``."""
    return abs(q[0]) <= p.x_max and abs(q[1]) < 0.5 * math.pi


def crane_energy(params: CraneParams, q: Any, qd: Any) -> float:
    """Mechanical energy ``q'^T M(q) q' / 2 + V(q)`` [J], ``V = m g l (1 - cos(theta))`` (zero with the load
    hanging: the crane at rest has ``E = 0``).

    Without friction and force it is conserved (a test of the model and of the integration).
    """
    q = np.asarray(q, dtype=np.float64)
    qd = np.asarray(qd, dtype=np.float64)
    M = np.zeros((2, 2))
    crane_M(0.0, q, params, M)
    return float(0.5 * qd @ M @ qd + params.m * params.g * params.l * (1.0 - math.cos(q[1])))


def overhead_crane(
    params: CraneParams | None = None, nominal: CraneParams | None = None, **overrides: float
) -> LagrangianPlant:
    """The crane as a :class:`~hosmc.vector_plant.LagrangianPlant` named ``"overhead_crane"`` (n = 2, m = 1).

    Parameters
    ----------
    params : CraneParams, optional
        True parameters (default :class:`CraneParams`()).
    nominal : CraneParams, optional
        The controller's model; default: the true parameters.
    **overrides : float
        Fields of :class:`CraneParams` changed in the true parameters (and so in the default nominal one),
        e.g. ``overhead_crane(m=7.0, b_x=2.0)``.

    Examples
    --------
    >>> plant = overhead_crane()
    >>> plant.n, plant.m, plant.labels, plant.params.M
    (2, 1, ('x', 'theta'), 37.32)
    >>> plant.is_valid(0.0, [2.0, 1.6], [0.0, 0.0])
    False
    """
    params = CraneParams() if params is None else params
    if overrides:
        params = dataclasses.replace(params, **overrides)
    return LagrangianPlant(
        "overhead_crane", crane_M, crane_h, crane_B, params, n=2, m=1, nominal=nominal, valid=crane_valid,
        **_LABELS,
    )  # fmt: skip
