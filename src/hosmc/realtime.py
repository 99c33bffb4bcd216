"""A controller to call from a real-time loop: measurement in, control out, state kept.

:class:`RealtimeController` is a thin stateful wrapper with no control logic of its own. Each
:meth:`~RealtimeController.step` makes one compiled call that evaluates the nominal model ``F_n, G_n`` at
the measurement (the plant's *nominal* parameters, as the simulator does) and runs the controller's step
kernel, the very function the simulator's loop calls (:func:`hosmc.controllers.njit_step_of`). Driving it
sample by sample with a plant integrated elsewhere therefore reproduces :func:`hosmc.simulate` of the
same scenario bit for bit (``tests/test_realtime.py`` checks this for every controller).

Why one call: the per-call cost from Python is dominated by argument dispatch, which grows with the number
of arguments and of array arguments. The controller parameters, its state, the nominal plant parameters
and the info signals therefore live in one float64 buffer, and the compiled kernel slices its views out of
it; a step passes one array and seven floats. The kernel is compiled when the controller is built, so the
first real step does not pay for compilation.

Example
-------
>>> import hosmc
>>> from hosmc.realtime import RealtimeController
>>> rt = RealtimeController(hosmc.inverted_pendulum(), hosmc.APIDTOSMC(), Ts=1e-3)
>>> u = rt.step(0.0, 0.39, 0.0)        # t [s], theta [rad], theta' [rad/s]  ->  force [N]
>>> rt.info["s_ddot"], rt.state["k_d_hat"]  # doctest: +SKIP
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numba
import numpy as np

from . import _jit, specialize_cache
from .controllers import ControllerParams, get_controller, njit_step_of
from .loop_rules import check_measurement, is_float_error
from .plant import Plant
from .realism import ESTIMATOR_STATE, Estimator, Sensor
from .results import Reason, Status
from .stages import observe
from .validation import check_number

__all__ = ["RealtimeController"]

#: Compiled step kernels by (controller class, plant F, plant G, buffer layout); one per process.
_KERNELS: dict[tuple[Any, ...], Callable[..., float]] = {}
#: The signature of the compiled step: ``(buf, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, u_prev) -> u``.
RT_SIG = numba.types.float64(numba.types.float64[::1], *([numba.types.float64] * 8))


def rt_body(step, F, G, o1, o2, o3, o4, o5, o6, buf, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, u_prev):
    """The simulator's sample as one call: its stage :func:`hosmc.stages.observe` (estimator, ``F_n, G_n`` at
    what the controller sees), then ``u = step(cp, state, ..., F_n, G_n, u_prev, info)``. ``o1 .. o6`` are the
    ends of cp, state, p_nom, info, estimator parameters and estimator state in ``buf``."""
    cp = buf[:o1]
    state = buf[o1:o2]
    p_nom = buf[o2:o3]
    info = buf[o3:o4]
    est = buf[o4:o5]
    if buf[o6 + 2] != 0.0:  # stopped: the controller's state is undefined after its step raised
        return math.nan
    first = buf[o6] == 0.0  # the estimator starts at the first measurement
    buf[o6] += 1.0  # samples seen
    if math.isnan(u_prev):  # not given: the previous command was applied as computed
        u_prev = buf[o6 + 1]
    # the simulator's stage, the same function: estimator -> F_n, G_n at what the controller sees
    xh, xdh, F_n, G_n = observe(F, G, p_nom, est, buf[o5:o6], first, t, dt, x, x_dot)
    u = math.nan
    try:  # a real call (the step is not inlined), so the try catches what the step raises
        u = step(cp, state, t, dt, xh, xdh, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info)
    except Exception:  # noqa: BLE001 - the user's step: recorded in the flag, reported by the wrapper
        buf[o6 + 2] = 1.0
    buf[o6 + 1] = u
    return u


#: :func:`rt_body` inlined (numba IR) into its callers, which pass the step and the plant functions as globals
#: or constants (a function passed as a value would be a dynamic global, which numba cannot cache)
rt_body_inline = _jit.njit(rt_body, cache=False, inline="always")


def _build_kernel(step: Callable[..., float], F: Callable, G: Callable, layout: tuple[int, ...]) -> Any:
    """:func:`rt_body` of one controller, plant and buffer layout, compiled in this process (the fallback of a
    plant or controller whose specialisation cannot be cached, :mod:`hosmc.specialize_cache`)."""
    o1, o2, o3, o4, o5, o6 = layout

    if not _jit.JIT_ENABLED:
        py_step = step

        def safe_step(*args):  # noqa: ANN002, ANN202 - float errors give NaN, as compiled IEEE arithmetic does
            try:
                return py_step(*args)
            except Exception as err:
                if is_float_error(err):
                    return math.nan
                raise

        def rt_py(buf, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, u_prev):
            return rt_body(safe_step, F, G, o1, o2, o3, o4, o5, o6, buf, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot,
                           u_prev)  # fmt: skip

        return rt_py

    def rt_step(buf, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, u_prev):
        return rt_body_inline(step, F, G, o1, o2, o3, o4, o5, o6, buf, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot,
                              u_prev)  # fmt: skip

    # eager compilation with an explicit signature: the first step is not slowed by compilation, and
    # integer arguments (x = 0) are converted instead of triggering a second specialisation
    return numba.njit(RT_SIG, cache=False, error_model=_jit.ERROR_MODEL)(rt_step)


class RealtimeController:
    """Stateful controller for real-time use: one compiled call per sample.

    Parameters
    ----------
    plant : Plant
        The plant whose *nominal* parameters give the controller's model ``F_n, G_n`` (paper Eq. 2).
    controller : ControllerParams or str
        Controller parameters (e.g. ``hosmc.APIDTOSMC()``) or a registered controller name (its defaults).
    Ts : float
        Sample period [s]: the controller's internal states advance by explicit Euler over ``Ts`` at every
        :meth:`step`, as in the simulator.
    estimator : Estimator, optional
        The estimator stage of the simulator (:class:`hosmc.realism.Estimator`), run on the measurements
        given to :meth:`step` before the controller: with ``Estimator("levant", ...)`` only ``x`` is used
        (output feedback). Default none: the controller sees ``x, x_dot`` as given.

    Attributes
    ----------
    controller : ControllerParams
        The controller parameters.
    plant : Plant
        The plant (only its nominal model is used).
    Ts : float
        Sample period [s].

    Notes
    -----
    Call :meth:`step` exactly once per sample period: the state update assumes a period of ``Ts``. The
    wrapper adds no saturation, filtering or timing of its own; the control is returned as computed.
    """

    __slots__ = (
        "controller", "plant", "Ts", "estimator", "_kernel", "_buf", "_state", "_info", "_state0", "_est", "status",
        "fail_reason", "t_fail",
    )  # fmt: skip

    def __init__(
        self, plant: Plant, controller: ControllerParams | str, Ts: float, *, estimator: Estimator | None = None
    ) -> None:
        if isinstance(controller, str):
            controller = get_controller(controller)()
        if not isinstance(controller, ControllerParams):
            raise TypeError(f"'controller' must be controller parameters or a name, got {type(controller).__name__}")
        controller_params = controller
        if not isinstance(plant, Plant):
            raise TypeError(f"'plant' must be a hosmc Plant, got {type(plant).__name__}")
        Ts = check_number("RealtimeController", "Ts", Ts, lo=0.0, lo_open=True)
        estimator = Estimator() if estimator is None else estimator
        if not isinstance(estimator, Estimator):
            raise TypeError(f"'estimator' must be a hosmc Estimator, got {type(estimator).__name__}")
        # the loop's own rule: a law that cannot run on this estimator's output is refused here too (the
        # sensor is the caller's, undelayed as far as this wrapper knows)
        check_measurement(controller_params, Sensor(), estimator)
        self.estimator = estimator
        self.controller = controller_params
        self.plant = plant
        self.Ts = float(Ts)
        cls = type(controller_params)
        cp = controller_params.pack()
        state0 = controller_params.initial_state().astype(np.float64)
        p_nom = plant.p_nominal
        n_info = len(cls.INFO_NAMES)
        est = estimator.pack()
        ends = np.cumsum([len(cp), len(state0), len(p_nom), n_info, len(est), ESTIMATOR_STATE])
        layout = tuple(int(v) for v in ends)
        # the last three slots: the samples seen (the estimator starts at the first measurement), the
        # last control returned (u_prev of the next step when the caller does not give it) and the flag of
        # a step that raised
        self._buf = np.concatenate(
            [cp, state0, p_nom, np.full(n_info, np.nan), est, np.zeros(ESTIMATOR_STATE), np.zeros(3)]
        )
        #: how the controller stands: ``ok``, or ``user_error`` once its step raised (the simulator's rule);
        #: then :attr:`fail_reason` says why, :attr:`t_fail` when, and every later step returns NaN
        self.status = Status.OK
        self.fail_reason = ""
        self.t_fail: float | None = None
        # views into the buffer: the kernel writes the state and info in place, these read them
        self._state = self._buf[layout[0] : layout[1]]
        self._info = self._buf[layout[2] : layout[3]]
        self._state0 = state0.copy()
        self._est = self._buf[layout[4] :]  # the estimator's state and the sample count
        key = (cls, plant.F, plant.G, type(plant.params), layout)
        kernel = _KERNELS.get(key)
        if kernel is None:
            # compiled once per plant, controller, layout and version of the code, then loaded from disk
            kernel = specialize_cache.realtime_step(plant, cls, layout)
            if kernel is None:  # a specialisation that cannot be cached: compiled in this process
                kern = plant.kernels
                kernel = _build_kernel(njit_step_of(cls), kern.F_inline, kern.G_inline, layout)
            _KERNELS[key] = kernel
        self._kernel = kernel

    def step(
        self, t: float, x: float, x_dot: float, x_d: float = 0.0, x_d_dot: float = 0.0, x_d_ddot: float = 0.0,
        u_prev: float | None = None,
    ) -> float:
        """Compute the control for one sample and advance the controller state by ``Ts``.

        Parameters
        ----------
        t : float
            Sample time ``t_k`` [s].
        x, x_dot : float
            Measured plant state at ``t_k`` [x-units, x-units/s] (for the pendulum: rad, rad/s).
        x_d, x_d_dot, x_d_ddot : float, optional
            Reference and its first two derivatives at ``t_k`` [x-units, /s, /s^2]; default 0 (regulation).
        u_prev : float, optional
            The control the actuator actually applied over the previous sample (after its saturation and
            rate limit) [input units]. Default: the control this method returned last (0 at the first
            step), i.e. an actuator that never limits. Saturation-aware controllers (``anti_windup``)
            freeze their integrators when it differs from their last command.

        Returns
        -------
        float
            The control ``u(t_k)`` [input units; N for the pendulum], to be held until the next sample. NaN
            once the controller's step raised: :attr:`status` is then ``user_error`` (the simulator's rule),
            with :attr:`t_fail` and :attr:`fail_reason`, until :meth:`reset`.
        """
        u = self._kernel(self._buf, t, self.Ts, x, x_dot, x_d, x_d_dot, x_d_ddot,
                         math.nan if u_prev is None else u_prev)  # fmt: skip
        if u != u and self._buf[-1] != 0.0:  # NaN and the flag up: the step raised (a NaN alone is numerics)
            return self._stop(t)
        return u

    def _stop(self, t: float) -> float:
        """Record the step that raised at ``t`` (once) and return NaN."""
        if self.status is Status.OK:
            self.status = Status.USER_ERROR
            self.t_fail = float(t)
            self.fail_reason = Reason.CONTROLLER_RAISED.describe(controller=self.controller.NAME)
        return math.nan

    def reset(self) -> None:
        """Restore the controller state of ``t0`` and clear the info signals (NaN until the next step)."""
        self._state[:] = self._state0
        self._info[:] = np.nan
        self._est[:] = 0.0  # the estimator starts again at the next measurement; no previous control; no error
        self.status, self.fail_reason, self.t_fail = Status.OK, "", None

    @property
    def state(self) -> dict[str, float]:
        """The controller state that the next :meth:`step` will use, by ``STATE_NAMES`` (a copy)."""
        return dict(zip(self.controller.STATE_NAMES, self._state.tolist(), strict=True))

    @property
    def info(self) -> dict[str, float]:
        """Internal signals of the last step, by ``INFO_NAMES`` (NaN before the first step; a copy)."""
        return dict(zip(self.controller.INFO_NAMES, self._info.tolist(), strict=True))

    def __repr__(self) -> str:
        return f"RealtimeController({self.controller.LABEL}, plant={self.plant.name!r}, Ts={self.Ts!r})"
