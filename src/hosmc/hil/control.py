"""The controller side of the real-time loop: answer each measurement with the control of its sample.

Any object with the :class:`SampleController` interface can answer: :class:`hosmc.realtime.RealtimeController`
(what ``hosmc hil control --controller NAME`` builds from the scenario), or a compiled controller behind a
wrapper with the same ``step``. The reference is evaluated here, from the scenario, with the simulator's own
evaluator (:func:`hosmc.signals.reference_eval`) at the sample time the measurement carries, as a
controller on a target generates its own reference; the plant sends only what it measures.

When the controller's ``step`` takes ``u_prev`` it gets the plant's actuator limiter output (clip, rate
limit) of the previous sample, or the fallback, as the measurement carries it: an adaptive law with
anti-windup then sees what really acted, lost samples included.

The controller steps once per measurement received, in the order of the sample indices; a measurement
older than one already answered is dropped (counted as out of order), and missing indices are counted as
gaps (the controller's state then skips those samples, as a target's would). What the receive rule drops
(:class:`hosmc.hil.protocol.Receiver`: another token, a number that is not finite, a sample index beyond the
run, ...) never reaches the controller's state.

For a plant with several axes the datagrams are vector datagrams (:class:`hosmc.hil.protocol.VectorPacket`),
the controller built from the scenario is a :class:`hosmc.vector_realtime.VectorRealtimeController`, and an
object's ``step(t, q, q_dot, q_d, q_d_dot, q_d_ddot[, u_prev=])`` takes arrays (n numbers; ``u_prev`` m) and
returns the m inputs.
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..realtime import RealtimeController
from ..scenario import Scenario
from ..signals import reference_eval
from ..validation import InputError, check_number
from ..vector_realtime import VectorRealtimeController
from .link import MAX_WAIT_S, Endpoint, Impairment, format_address, local_for
from .plant import check_scenario, scenario_session, scenario_shape
from .protocol import Kind, Packet, Receiver, VectorPacket, key_of
from .stats import spread

__all__ = ["SampleController", "ControlClient", "ControlReport", "accepts_u_prev", "controller_of"]


@runtime_checkable
class SampleController(Protocol):
    """What the controller side calls once per sample (the shape of :meth:`RealtimeController.step`).

    ``step(t, x, x_dot, x_d, x_d_dot, x_d_ddot)`` returns the control ``u(t_k)`` [input units] and advances
    the controller's own state by one period; it may also take ``u_prev`` [input units] by keyword, the
    actuator limiter's output at the previous sample.
    """

    def step(
        self, t: float, x: float, x_dot: float, x_d: float = 0.0, x_d_dot: float = 0.0, x_d_ddot: float = 0.0
    ) -> float: ...


def accepts_u_prev(step: Callable[..., float]) -> bool:
    """Whether ``step`` takes a ``u_prev`` keyword (read from its signature, so either form works)."""
    try:
        params = inspect.signature(step).parameters
    except (TypeError, ValueError):
        return False
    return "u_prev" in params or any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())


def controller_of(scenario: Scenario, name: str | None) -> RealtimeController | VectorRealtimeController:
    """The :class:`RealtimeController` of one of the scenario's controllers (default its first), with the
    scenario's plant (nominal model), period and estimator; for a plant with several axes the
    :class:`~hosmc.vector_realtime.VectorRealtimeController` of its per-channel laws and estimators."""
    setup = scenario.setup(next(iter(scenario.controllers)) if name is None else name)
    if scenario.is_vector:
        return VectorRealtimeController(setup.plant, list(setup.laws), setup.Ts, estimator=list(setup.estimators))
    return RealtimeController(setup.plant, setup.controller, setup.Ts, estimator=setup.estimator)


@dataclass(frozen=True)
class ControlReport:
    """What the controller side saw.

    Attributes
    ----------
    measurements : int
        Measurements answered.
    gaps : int
        Sample indices never received (lost measurements).
    dropped, corrupted : list of int
        Samples whose reply the injected impairment dropped or corrupted.
    rejected : dict
        Datagrams dropped as not valid, by reason (as :attr:`hosmc.hil.stats.HilStats.rejected`).
    stopped : bool
        Whether the plant's stop arrived (False: the idle timeout ended the run).
    status_code : int
        The plant's status code in its stop (0: ok), -1 when no stop arrived.
    compute : dict
        ``p50, p99, max, n`` of the step's compute time [s].
    """

    measurements: int
    gaps: int
    dropped: list[int] = field(default_factory=list)
    corrupted: list[int] = field(default_factory=list)
    rejected: dict[str, int] = field(default_factory=dict)
    stopped: bool = False
    status_code: int = -1
    compute: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """Plain data (for JSON)."""
        return asdict(self)


def _check_inputs(u: Any, shape: tuple[int, int], name: str) -> None:
    """Refuse a controller whose step does not return the plant's ``m`` inputs (one line, exit 2)."""
    m = shape[1]
    try:
        size = len(u)
    except TypeError:
        size = None
    if size != m:
        got = f"{size} numbers" if size is not None else type(u).__name__
        raise InputError(f"hil control: controller '{name}' returned {got} at its first sample; the scenario's plant "
                         f"has {shape[0]} axes and {m} inputs (a controller of another plant?)")  # fmt: skip


class ControlClient:
    """The controller side: say hello to the plant, then answer every measurement until the plant stops.

    Parameters
    ----------
    scenario : Scenario
        The same scenario as the plant's (it gives the reference, the period and the session).
    controller : str or SampleController, optional
        One of the scenario's controllers by name (a :class:`RealtimeController` is built), or an object
        with the :class:`SampleController` interface. Default: the scenario's first controller.
    name : str, optional
        With an object as ``controller``: which of the scenario's controllers it stands for (the plant side
        must name the same one); default the scenario's first.
    plant : (str, int)
        The plant's address (numeric, :func:`hosmc.hil.link.parse_address`).
    token : str
        The plant's token for this run (:attr:`PlantServer.token`, printed by ``hosmc hil plant``).
    host, port : str, int
        Where this side binds (port 0: any); default the loopback address of the plant's family when the
        plant is on loopback, else the wildcard address (:func:`hosmc.hil.link.local_for`).
    impairment : Impairment, optional
        Injected loss, corruption and delay of the controls sent (testing).
    startup_timeout, idle_timeout : float
        How long to wait for the first measurement, and for any packet once running [s] (at most
        :data:`~hosmc.hil.link.MAX_WAIT_S`, a day).
    hello_interval : float
        Period of the hello until the first measurement arrives [s].
    """

    def __init__(
        self, scenario: Scenario, controller: str | SampleController | None = None, *,
        plant: tuple[str, int], token: str, name: str | None = None, host: str | None = None, port: int = 0,
        impairment: Impairment | None = None, startup_timeout: float = 30.0, idle_timeout: float = 10.0,
        hello_interval: float = 0.1,
    ) -> None:  # fmt: skip
        check_scenario(scenario)
        is_object = not (isinstance(controller, str) or controller is None)
        if not is_object:
            name = controller
        name = next(iter(scenario.controllers)) if name is None else name
        setup = scenario.setup(name)
        self.controller = controller if is_object else controller_of(scenario, name)
        if not callable(getattr(self.controller, "step", None)):
            raise TypeError(f"'controller' must have a step method, got {type(self.controller).__name__}")
        self.scenario = scenario
        self._name = name
        self.session = scenario_session(scenario, name, setup)
        self.plant = plant
        self.startup_timeout, self.idle_timeout, self.hello_interval = (
            check_number("hil control", n, v, lo=0.0, lo_open=True, hi=MAX_WAIT_S)
            for n, v in (("startup_timeout", startup_timeout), ("idle_timeout", idle_timeout),
                         ("hello_interval", hello_interval))
        )  # fmt: skip
        key = key_of(token)
        self.shape = scenario_shape(scenario)
        self.endpoint = Endpoint(local_for(plant[0]) if host is None else host, port, impairment, key=key,
                                 shape=self.shape)  # fmt: skip
        self.receiver = Receiver(key, self.session, setup.n_steps + 1, peer=plant, shape=self.shape)
        self._references = setup.references if self.shape is not None else (scenario.reference,)
        self.rejected = self.receiver.rejected

    def close(self) -> None:
        """Close the socket."""
        self.endpoint.close()

    def _next(self, timeout: float) -> Packet | None:
        """The next valid packet of this session from the plant within ``timeout`` [s], or None."""
        end = time.perf_counter() + timeout
        accept = self.receiver.accept
        while True:
            got = self.endpoint.recv(end - time.perf_counter())
            if got is None:
                return None
            p = accept(*got)
            if p is not None:
                return p

    def run(self) -> ControlReport:
        """Answer measurements until the plant's stop (or the idle timeout).

        Raises
        ------
        TimeoutError
            No measurement arrived within ``startup_timeout``.
        """
        ep, sess, plant = self.endpoint, self.session, self.plant
        step = self.controller.step
        with_u_prev = accepts_u_prev(step)
        vector = self.shape is not None
        refs = [r.pack() for r in self._references]
        ref = refs[0]
        hello = VectorPacket(Kind.HELLO, sess, 0, 0, 0.0) if vector else Packet(Kind.HELLO, sess, 0, 0, 0.0)
        end = time.perf_counter() + self.startup_timeout
        p = None
        while p is None or p.kind is not Kind.MEASUREMENT:
            if time.perf_counter() > end:
                raise TimeoutError(
                    f"hil control: no measurement from {format_address(*plant)} within {self.startup_timeout:g} s "
                    "(is the plant running, for this scenario and controller, and is the token the one it printed?)"
                )
            ep.send(hello, plant)
            p = self._next(self.hello_interval)
            if p is not None and p.kind is Kind.STOP:
                break
        last_k, gaps, count, stopped, code = -1, 0, 0, False, -1
        compute: list[float] = []
        clock = time.perf_counter_ns
        control = Kind.CONTROL
        while p is not None:
            if p.kind is Kind.STOP:
                stopped, code = True, int(p.value if vector else p.a)
                break
            if p.kind is Kind.MEASUREMENT:
                if p.k <= last_k:
                    self.rejected["out_of_order"] += 1
                else:
                    gaps += p.k - last_k - 1
                    last_k = p.k
                    if vector:  # all axes in one datagram: q, q', u_prev as arrays, the reference per axis
                        R = np.array([reference_eval(r, p.t) for r in refs])
                        c0 = clock()
                        args = (p.t, np.array(p.q), np.array(p.q_dot), R[:, 0], R[:, 1], R[:, 2])
                        u = step(*args, u_prev=np.array(p.u)) if with_u_prev else step(*args)
                        c = (clock() - c0) * 1e-9
                        if count == 0:  # a controller of another plant: say so once, before any datagram
                            _check_inputs(u, self.shape, self._name)
                        ep.send(VectorPacket(control, sess, 0, p.k, p.t, u=tuple(map(float, u)), value=c), plant)
                        compute.append(c)
                        count += 1
                        p = self._next(self.idle_timeout)
                        continue
                    r0, r1, r2 = reference_eval(ref, p.t)
                    c0 = clock()
                    if with_u_prev:
                        u = step(p.t, p.a, p.b, r0, r1, r2, u_prev=p.c)
                    else:
                        u = step(p.t, p.a, p.b, r0, r1, r2)
                    c = (clock() - c0) * 1e-9
                    ep.send(Packet(control, sess, 0, p.k, p.t, float(u), c), plant)
                    compute.append(c)
                    count += 1
            p = self._next(self.idle_timeout)
        return ControlReport(
            measurements=count, gaps=gaps, dropped=list(ep.dropped), corrupted=list(ep.corrupted),
            rejected=dict(self.rejected), stopped=stopped, status_code=code, compute=spread(np.asarray(compute)),
        )  # fmt: skip
