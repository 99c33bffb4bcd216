"""Open loop: a constant input ``u = u0``. The "no controller" baseline, and the way an external agent
(a Gymnasium policy, a python-control system) drives the hosmc loop one sample at a time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .base import ControllerParams

__all__ = ["OpenLoop", "open_loop_step"]


def open_loop_step(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    """``u = u0`` whatever the measurement. See :mod:`hosmc.controllers.base` for the contract."""
    return p.u0


@dataclass(frozen=True)
class OpenLoop(ControllerParams):
    """Parameters of the open-loop input.

    Attributes
    ----------
    u0 : float
        The constant input [input units]. Default 0.
    """

    NAME: ClassVar[str] = "open_loop"
    LABEL: ClassVar[str] = "open loop"
    kernel = staticmethod(open_loop_step)

    u0: float = 0.0

    def initial_state(self) -> np.ndarray:
        """No state."""
        return np.zeros(0)
