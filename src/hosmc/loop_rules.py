"""Rules every loop shares: the horizon's sample count, which controller can run on what the sensor and the
estimator give it, and how plain-Python mode maps float errors (the scalar loop, the loop of plants with several
axes, the real-time controllers and the adapters ask here)."""

from __future__ import annotations

import math
import numbers
from typing import Any

from .controllers import ControllerParams
from .realism import Actuator, Estimator, Sensor
from .signals import Signal, constant
from .validation import MAX_SAMPLES, TIME_GRID_RTOL, InputError, ParameterError

#: The defaults of a run's inputs (the scalar loop's :func:`hosmc.simulator.prepare` and the per-channel ones of
#: :func:`hosmc.vector_loop.prepare_vector`): frozen, so one object of each serves every run (building them anew
#: cost about a tenth of a short run's Python time).
ZERO_REFERENCE = constant(0.0)
NO_SIGNAL = Signal()
IDEAL_ACTUATOR = Actuator()
IDEAL_SENSOR = Sensor()
NO_ESTIMATOR = Estimator()

#: The default of ``specialize`` for :func:`hosmc.simulate`, :func:`hosmc.simulator.run_setup`,
#: :func:`hosmc.batch.run_batch`, :meth:`hosmc.scenario.Scenario.run`, :func:`hosmc.vector_loop.run_vector`
#: and the studies' sweeps and tuning (which take it from here), on plants with one axis and with several
#: alike: the loop specialised to the plant and the controller (their functions inlined), compiled once per
#: plant, controller and version of the code and then loaded from disk by every process
#: (:mod:`hosmc.specialize_cache`; for several axes the per-channel, multivariable and underactuated laws'
#: loops, their batches and the real-time step of :class:`hosmc.vector_realtime.VectorRealtimeController`).
#: Where the plant's functions or the controller cannot be imported again by another process (a lambda, a
#: closure, a function of an interactive session), the first-class loop runs instead: compiled once for every
#: plant and controller, cached on disk, with dearer steps. ``False`` always runs the first-class loop.
#: Results are identical.
DEFAULT_SPECIALIZE = True

__all__ = [
    "n_samples", "is_float_error", "py_safe", "measurement_conflict", "check_measurement", "DEFAULT_SPECIALIZE",
]  # fmt: skip


def n_samples(T: float, Ts: float) -> int:
    """Number of control periods in ``T``; ``T`` must be a whole multiple of ``Ts`` (at most ``MAX_SAMPLES``)."""
    for name, v in (("Ts", Ts), ("T", T)):
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v) or not v > 0.0:
            raise ParameterError("simulation", name, "be a positive finite number of seconds", v)
    ratio = T / Ts
    if not ratio <= MAX_SAMPLES + 0.5:
        # what the traces alone would take: 12 float64 signals per sample plus the controller's (~10)
        est = f"T / Ts = {ratio:.3g} samples, about {ratio * 22 * 8 / 1e9:.3g} GB of traces"
        raise ParameterError("simulation", "T", f"be at most {MAX_SAMPLES:.0e} control periods long ({est})", T)
    n = round(ratio)
    if n < 1 or abs(n * Ts - T) > TIME_GRID_RTOL * max(T, 1.0):
        raise InputError(f"simulation parameter 'T' = {T!r} s is not a whole multiple of Ts = {Ts!r} s")
    return int(n)


def is_float_error(err: BaseException) -> bool:
    """An exception plain Python raises where compiled IEEE arithmetic gives inf or NaN."""
    return isinstance(err, ArithmeticError) or (isinstance(err, ValueError) and str(err) == "math domain error")


def py_safe(step: Any) -> Any:
    """Plain-Python mode only: a controller step whose float errors give NaN, as IEEE arithmetic compiled does.

    Compiled, ``x / 0`` is inf or NaN and the loop reports a non-finite control as ``diverged``; plain
    Python raises ZeroDivisionError (or OverflowError, or "math domain error"). Mapping those to NaN (and
    the error counter back to where it was) gives both paths the same status instead of a traceback in
    one of them. Any other exception is the controller's error: the counter stays up, so the loop stops
    the run as ``user_error``, and its text is kept in ``safe.errors``.
    """
    errors: list[str] = []

    def safe(cp, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
        count = cp[cp.shape[0] - 1]
        try:
            return step(cp, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info)
        except Exception as err:  # noqa: BLE001 - a user's step: any failure becomes the run's status
            if is_float_error(err):
                cp[cp.shape[0] - 1] = count
            else:
                errors.append(f"{type(err).__name__}: {err}")
            return math.nan

    safe.errors = errors  # type: ignore[attr-defined]
    return safe


def measurement_conflict(
    controller: ControllerParams, sensor: Sensor, estimator: Estimator
) -> tuple[str, str, str] | None:
    """``(parameter, key, reason)`` when ``controller`` cannot run on what the sensor and the estimator give
    it (its ``parameter`` conflicts with the loop setting ``key``, e.g. ``"sensor.delay"``), else ``None``.

    A controller declares this with a method ``measurement_conflict(delay, estimator_kind)``
    (super-twisting's ``"implicit_compensated"`` step does); the loop, the scenario files and the real-time
    wrapper all ask here.
    """
    ask = getattr(controller, "measurement_conflict", None)
    return None if ask is None else ask(int(sensor.delay), estimator.kind)


def check_measurement(controller: ControllerParams, sensor: Sensor, estimator: Estimator) -> None:
    """Raise :class:`ParameterError`, naming the controller's parameter, on a :func:`measurement_conflict`."""
    hit = measurement_conflict(controller, sensor, estimator)
    if hit is not None:
        param, key, why = hit
        value = getattr(controller, param)
        setting = sensor.delay if key == "sensor.delay" else estimator.kind
        raise ParameterError(controller.LABEL, param, f"not be {value!r} with {key} = {setting!r}: {why}", value)
