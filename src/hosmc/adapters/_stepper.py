"""One control period of the simulator's own loop, driven from outside with a given input.

The adapters must not integrate the plant differently from :func:`hosmc.simulate`, so they call the same
compiled loop (:func:`hosmc.simulator.closed_loop`) for one sample with the :class:`OpenLoop` input
``u0 = u``: zero-order hold, RK4 sub-steps, pulses integrated exactly, the same validity checks.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import capture_cfunc_errors
from ..controllers import OpenLoop, kernel_of
from ..plant import N_ERROR_SLOTS, Plant
from ..realism import Actuator, Sensor
from ..results import Reason, Status
from ..signals import Signal
from ..simulator import LoopSetup, closed_loop, loop_inputs, new_traces
from ..validation import ParameterError, check_integer, check_number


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
        Only its memoryless parts (saturation, loss of effectiveness, bias) are allowed: a rate limit, a lag
        or a stuck actuator needs the input history (or the lag's state), which a single-period call does not
        carry.
    blowup : float
        Divergence threshold on ``|x|`` and ``|x'|``.
    """

    def __init__(
        self, plant: Plant, Ts: float, n_sub: int = 1, rho: Signal | None = None, d_u: Signal | None = None,
        actuator: Actuator | None = None, blowup: float = 1e8,
    ) -> None:  # fmt: skip
        actuator = Actuator() if actuator is None else actuator
        for name in ("rate_max", "stuck_onset"):
            if math.isfinite(getattr(actuator, name)):
                raise ParameterError(
                    "adapter actuator", name, "be inf: it needs the input history, which one period does not carry",
                    getattr(actuator, name),
                )  # fmt: skip
        if actuator.lag > 0.0:
            raise ParameterError(
                "adapter actuator", "lag", "be 0: the lag's state does not carry from one period to the next",
                actuator.lag,
            )  # fmt: skip
        Ts = check_number("adapter", "Ts", Ts, lo=0.0, lo_open=True)
        n_sub = check_integer("adapter", "n_sub", n_sub, lo=1)
        self.plant, self.Ts, self.n_sub, self.blowup = plant, Ts, n_sub, float(blowup)
        k = plant.kernels
        self._fns = (k.F, k.G, k.valid, kernel_of(OpenLoop))
        self._setup = LoopSetup(
            plant, OpenLoop(), (0.0, 0.0), Ts, Ts, n_sub, 1, 0.0, Signal(), Signal() if rho is None else rho,
            Signal() if d_u is None else d_u, actuator, Sensor(), 0, float(blowup),
        )  # fmt: skip
        self._inp = loop_inputs(self._setup)
        self._tr = new_traces(2, 0)
        #: The :class:`~hosmc.results.Reason` of the last :meth:`advance`.
        self.reason = Reason.OK

    def recorded(self) -> np.ndarray:
        """The signals the loop recorded at the start of the last :meth:`advance` (rows
        :data:`hosmc.simulator.SIGNAL_ROWS`: ``x, x_dot, x_meas, x_dot_meas, u, u_applied, rho, d_u, ...``)."""
        return self._tr.sig[:, 0].copy()

    def advance(self, t: float, x: float, x_dot: float, u: float) -> tuple[Status, float, float, float, float]:
        """Return ``(status, x(t+Ts), x'(t+Ts), u_applied, t_fail)``; on failure the state where it stopped."""
        inp = self._inp._replace(t0=float(t))
        inp.cp[0] = u
        inp.x0[0] = x
        inp.x0[1] = x_dot
        inp.p_true[-N_ERROR_SLOTS:] = 0.0  # clear the plant wrappers' error counters of an earlier period
        inp.p_nom[-N_ERROR_SLOTS:] = 0.0
        tr = self._tr
        with capture_cfunc_errors():  # plant errors are counted by the loop; OpenLoop cannot raise
            reason, _, t_end = closed_loop(*self._fns, inp, tr)
        self.reason = Reason(int(reason))
        status = self.reason.status
        u_applied = float(tr.sig[5, 0])
        return status, float(tr.final[0]), float(tr.final[1]), u_applied, float(t_end)
