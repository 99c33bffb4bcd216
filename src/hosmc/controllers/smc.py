"""Classic first-order sliding mode control with equivalent control (the textbook baseline).

``s = e' + lam e``; ``u = (x_d'' - F_n - lam e' - K sw(s) - k_s s) / G_n`` with ``sw`` the signum or a
boundary layer ``sat(s/phi)``. Closed loop: ``s' = -K sw(s) - k_s s + mu``; sliding needs
``K > |mu|``. Gains are generic defaults chosen for the pendulum, not from the paper.

References
----------
V. Utkin, J. Guldner, J. Shi, *Sliding Mode Control in Electro-Mechanical Systems*, 2nd ed., 2009;
J.-J. Slotine, W. Li, *Applied Nonlinear Control*, 1991, ch. 7 (boundary layer).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .base import DISCRETIZATION, SWITCHING, ControllerParams, switch_fn
from .implicit import implicit_sgn

__all__ = ["SMC", "smc_step"]


def smc_step(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    """One classic SMC sample (stateless). See :mod:`hosmc.controllers.base` for the contract."""
    e = x - x_d
    e_d = x_dot - x_d_dot
    s = e_d + p.lam * e
    u_eq = (x_d_ddot - F_n - p.lam * e_d) / G_n
    if p.discretization == 1.0:
        # implicit: s_{k+1} = s_k - dt (k_s s_k + K xi) with xi in Sgn(s_{k+1}) (docs/implicit.md)
        xi = implicit_sgn(s - dt * p.k_s * s, dt * p.K)
    else:
        xi = switch_fn(s, p.switching, p.phi)
    u_s = -(p.K * xi + p.k_s * s) / G_n
    info[0] = s
    info[1] = u_eq
    info[2] = u_s
    return u_eq + u_s


@dataclass(frozen=True)
class SMC(ControllerParams):
    """Parameters of classic SMC.

    Attributes
    ----------
    lam : float
        Surface slope [1/s]; the error decays as ``exp(-lam t)`` on ``s = 0``. Default 10.
    K : float
        Switching gain [x-units/s^2], must exceed the lumped disturbance. Default 5.
    k_s : float
        Proportional reaching gain [1/s]. Default 0.
    phi : float
        Boundary-layer half-width for ``switching="sat"`` [x-units/s]. Default 0.05.
    switching : {"sign", "sat"}
        Switching function. Default ``"sign"``.
    discretization : {"explicit", "implicit"}
        Sampling of the sign law: explicit ``sgn(s_k)`` (default) or the implicit selection of
        ``Sgn(s_{k+1})`` (``docs/implicit.md``; needs ``switching = "sign"``).
    """

    NAME: ClassVar[str] = "smc"
    LABEL: ClassVar[str] = "SMC"
    #: Default search space of hosmc tune {name: (low, high, log)}, wide enough for plants a few decades
    #: from the paper's (docs/tuning.md).
    TUNE_SPACE: ClassVar[dict[str, tuple[float, float, bool]]] = {
        "lam": (1e-1, 1e3, True),  # surface slope [1/s]
        "K": (1e-2, 1e4, True),  # switching gain [x/s^2]
        "k_s": (0.0, 1e2, False),  # proportional reaching gain [1/s] (0 allowed: linear scale)
    }
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("s", "u_eq", "u_s")
    OPTIONS: ClassVar[dict[str, dict]] = {"switching": SWITCHING, "discretization": DISCRETIZATION}
    kernel = staticmethod(smc_step)

    lam: float = 10.0
    K: float = 5.0
    k_s: float = 0.0
    phi: float = 0.05
    switching: str = "sign"
    discretization: str = "explicit"

    def _validate(self) -> None:
        for n in ("lam", "K", "k_s"):
            self._require(n, getattr(self, n) >= 0.0, ">= 0")
        self._require("phi", self.phi > 0.0, "> 0")
        self._require(
            "discretization", self.discretization == "explicit" or self.switching == "sign",
            "be 'explicit' with switching = 'sat' (the implicit law discretises the sign)",
        )  # fmt: skip

    def initial_state(self) -> np.ndarray:
        """Classic SMC has no state."""
        return np.zeros(0)
