"""One control period of the simulator's own loop, driven from outside with a given input.

The adapters must not integrate the plant differently from :func:`hosmc.simulate`, so they call the same
compiled loop (:func:`hosmc.simulator.closed_loop`) for one sample with the :class:`OpenLoop` input
``u0 = u``: zero-order hold, RK4 sub-steps, pulses integrated exactly, the same validity checks.
"""

from __future__ import annotations

import math

import numpy as np

from .. import rng
from ..controllers import OpenLoop, kernel_of
from ..plant import Plant
from ..realism import Actuator, Sensor
from ..results import STATUS_NAMES
from ..signals import Signal
from ..simulator import closed_loop


class SampleStepper:
    """Advance ``plant`` over ``[t, t + Ts]`` with the input ``u`` held; states in, states out.

    Parameters
    ----------
    plant : Plant
        Simulated with its true parameters.
    Ts : float
        Control period [s].
    n_sub : int
        RK4 sub-steps per period.
    rho, d_u : Signal
        Disturbances in the acceleration and input channels (absolute time).
    actuator : Actuator
        Only its memoryless parts (saturation, loss of effectiveness, bias) are allowed: a rate limit or a
        stuck actuator needs the input history, which a single-period call does not carry.
    blowup : float
        Divergence threshold on ``|x|`` and ``|x'|``.
    """

    def __init__(
        self, plant: Plant, Ts: float, n_sub: int = 1, rho: Signal | None = None, d_u: Signal | None = None,
        actuator: Actuator | None = None, blowup: float = 1e8,
    ) -> None:  # fmt: skip
        actuator = Actuator() if actuator is None else actuator
        if math.isfinite(actuator.rate_max) or math.isfinite(actuator.stuck_onset):
            raise ValueError("adapter actuator: 'rate_max' and 'stuck_onset' need the input history; not supported")
        if not (isinstance(Ts, int | float) and math.isfinite(Ts) and Ts > 0.0):
            raise ValueError(f"adapter parameter 'Ts' must be a positive number of seconds, got {Ts!r}")
        if isinstance(n_sub, bool) or not isinstance(n_sub, int) or n_sub < 1:
            raise ValueError(f"adapter parameter 'n_sub' must be an integer >= 1, got {n_sub!r}")
        self.plant, self.Ts, self.n_sub, self.blowup = plant, float(Ts), int(n_sub), float(blowup)
        k = plant.kernels
        self._fns = (k.F, k.G, k.valid, kernel_of(OpenLoop))
        self._p_true, self._p_nom = plant.p_true, plant.p_nominal
        self._ref = Signal().pack()
        self._rho = (Signal() if rho is None else rho).pack()
        self._du = (Signal() if d_u is None else d_u).pack()
        self._act = actuator.pack()
        self._sens = Sensor().pack()
        self._rng = rng.seed_state(0)  # unused: the sensor is ideal
        self._cp = np.zeros(1)
        self._cstate = np.zeros(0)
        self._T = [np.empty(2) for _ in range(8)]
        self._T_ref = np.empty((2, 3))
        self._T_info = np.empty((2, 0))

    def advance(self, t: float, x: float, x_dot: float, u: float) -> tuple[str, float, float, float, float]:
        """Return ``(status, x(t+Ts), x'(t+Ts), u_applied, t_fail)``; on failure the state where it stopped."""
        self._cp[0] = u
        T = self._T
        status, n_rec, t_fail, x_f, xd_f = closed_loop(
            *self._fns, self._p_true, self._p_nom, self._cp, self._cstate, float(x), float(x_dot), float(t),
            self.Ts, 1, self.n_sub, self.blowup, self._ref, self._rho, self._du, self._act, self._sens, self._rng,
            T[0], T[1], T[2], T[3], self._T_ref, T[4], T[5], T[6], T[7], self._T_info,
        )  # fmt: skip
        name = STATUS_NAMES[int(status)]
        u_applied = float(T[5][0])
        if name != "ok":
            return name, float(x_f), float(xd_f), u_applied, float(t_fail)
        return name, float(T[0][1]), float(T[1][1]), u_applied, math.nan
