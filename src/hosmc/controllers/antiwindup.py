"""Saturation-aware integration: anti-windup of the integral action and of the adaptation laws.

An actuator that saturates (or hits its rate limit) applies less than the controller asked for. The
tracking error then stays large, and every integrator driven by it keeps growing: the integral of the
error ``z_I``, the adaptive gains of Eq. (16) (driven by ``e s''^2``), ATOSMC's super-twisting integral
``v`` and its gain ``alpha``. When the actuator comes out of saturation, the wound-up states make the
response overshoot (or, for the adaptive gains, stay wrong for good). The paper's laws are unguarded.

The loop passes each controller ``u_prev``, what the actuator's limiter let through at the previous
sample (:mod:`hosmc.simulator`); a controller with this option keeps its own last command ``u_cmd`` in its
state and calls the previous sample *limited* when the two differ. With no limiter they are equal to the
bit, so the guarded laws give exactly the unguarded results on an actuator that never limits.

``anti_windup`` (an option of APID-TOSMC, APID-SOSMC and ATOSMC):

* ``"none"``: the paper's unguarded laws.
* ``"conditional"`` (default): conditional integration. While the previous sample was limited, an
  integrator of the error (``z_I``; ATOSMC's ``v``) takes its Euler step only if the step moves it toward
  zero: it may unwind, never wind up further. The adaptation laws run on.
* ``"freeze_adaptation"``: conditional integration, and the adaptive gains (``k_*_hat``; ATOSMC's
  ``alpha``) hold their values while limited.

Which guard helps depends on the plant and the gains, and the laws' own adaptation can be what gets
them out of a saturated start: on a DC motor with a 2 A current limit and the paper's APID-TOSMC gains,
``"conditional"`` cuts the overshoot of a 1 rad step from 0.96 rad to 0.02 rad, while freezing the
adaptation lets the loop run away (docs/antiwindup.md gives the numbers and how to reproduce them).

Back-calculation (feeding ``u_prev - u_cmd`` back into ``z_I`` through a tracking gain) is not offered:
it needs the sign of ``du/dz_I``, which for these laws changes with the state (``z_I`` enters APID-TOSMC's
control through ``s''``, ``s'' P_hat`` and the singular term), so a fixed tracking gain can wind the
integrator the wrong way.

References
----------
K. J. Astrom, T. Hagglund, *Advanced PID Control*, ISA, 2006, section 3.5 (integrator windup,
conditional integration).
"""

from __future__ import annotations

from .._jit import njit

__all__ = ["ANTI_WINDUP", "limited", "guarded_step", "freeze_adaptation"]

#: Anti-windup modes as kernel numbers.
ANTI_WINDUP = {"none": 0.0, "conditional": 1.0, "freeze_adaptation": 2.0}


@njit(inline="always")
def limited(mode: float, u_prev: float, u_cmd: float) -> bool:
    """True when anti-windup is on and the previous command ``u_cmd`` was not applied as computed."""
    return mode != 0.0 and abs(u_prev - u_cmd) > 0.0


@njit(inline="always")
def guarded_step(mode: float, lim: bool, z: float, rate: float, dt: float) -> float:
    """One Euler step ``z + dt rate`` of an error integrator; while limited, taken only toward zero.

    A limited step with ``rate z >= 0`` would wind ``z`` up (or move it off zero) and is not taken.
    Unlimited (or with ``mode`` 0), it is exactly ``z + dt * rate``.
    """
    if lim and rate * z >= 0.0:
        return z
    return z + dt * rate


@njit(inline="always")
def freeze_adaptation(mode: float, lim: bool) -> bool:
    """True when the adaptive gains must hold this sample (mode ``"freeze_adaptation"`` and limited)."""
    return lim and mode == 2.0
