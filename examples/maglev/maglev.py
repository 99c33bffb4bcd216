"""A magnetic levitation plant for hosmc, defined in a file next to the scenario that uses it.

A steel ball of mass ``m`` hangs below an electromagnet; ``x`` is the air gap [m] (positive downwards, the
ball falls as it grows). With the coil current ``i`` and the magnet's constant ``k``, the force is
``k i^2 / x^2`` upwards, so the model is control-affine in ``u = i^2`` [A^2]:

    x'' = g - (b / m) x' - (k / m) u / x^2

The scenario names it with ``[plant] source = "maglev.py:MAGLEV"`` (the path is relative to the scenario
file); no package and no installation are needed. The same file works with ``--plugin maglev.py`` on every
command, after which scenarios may write ``[plant] model = "maglev"``.
"""

from dataclasses import dataclass

from hosmc import Plant
from hosmc.registry import PlantEntry


@dataclass(frozen=True)
class MaglevParams:
    m: float = 0.05  # ball mass [kg]
    k: float = 1e-4  # magnet constant [N m^2 / A^2]
    b: float = 0.02  # air and eddy-current damping [N s/m] (GUESS)
    g: float = 9.81  # gravity [m/s^2]
    gap_min: float = 0.002  # the ball touches the magnet below this gap [m]
    gap_max: float = 0.03  # the ball has fallen off the magnet's reach beyond this gap [m]


def F(t, x, xd, p):
    return p.g - p.b / p.m * xd


def G(t, x, xd, p):
    return -p.k / (p.m * x * x)


def valid(t, x, xd, p):
    return p.gap_min < x < p.gap_max


def maglev(params, nominal):
    return Plant("maglev", F, G, params, nominal=nominal, valid=valid, labels=("gap", "gap_dot", "i^2"),
                 units=("m", "m/s", "A^2"))


MAGLEV = PlantEntry("maglev", MaglevParams, maglev, "steel ball under an electromagnet, input coil current squared")
