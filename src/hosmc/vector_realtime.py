"""A controller for a plant with several axes, to call from a real-time loop: measurements in, inputs out.

:class:`VectorRealtimeController` is the real-time face of :mod:`hosmc.vector_loop` for a
:class:`hosmc.vector_plant.VectorPlant`: each :meth:`~VectorRealtimeController.step` makes one compiled call
that runs, per channel, the estimator stage (:func:`hosmc.realism.estimate`) and then
:func:`hosmc.vector_loop.control_channels`, the very function the loop calls (the nominal model
``F_n, G_n`` at the estimated state, each channel's law on its virtual input ``w_i``, ``u = G_n^-1 w``).
A multivariable law (:mod:`hosmc.controllers.multivariable`) and an underactuated law
(:mod:`hosmc.controllers.underactuated`, one law on the whole state of a plant with ``m <= n`` inputs) run
through the loop's stage for them instead, :func:`hosmc.joint_loop.control_joint` and
:func:`hosmc.underactuated_loop.control_underactuated` (the choice the loop makes, by the law's kind).
Driving it sample by sample with the plant advanced one period by the loop itself
(:class:`hosmc.adapters.vector_stepper.VectorStepper`) reproduces :func:`hosmc.simulate` of the same
scenario bit for bit (``tests/test_vector_adapters.py``).

As for the scalar :class:`hosmc.realtime.RealtimeController`, the laws' parameters and states, the nominal
parameters, the estimators and every scratch array live in one float64 buffer that the compiled kernel cuts
its views from, so a step passes one buffer, two floats and the measurement arrays.

Example
-------
>>> import hosmc
>>> from hosmc.arm import two_link_arm
>>> from hosmc.vector_realtime import VectorRealtimeController
>>> rt = VectorRealtimeController(two_link_arm(), hosmc.SMC(K=30.0), Ts=1e-3)
>>> u = rt.step(0.0, [0.2, 0.8], [0.0, 0.0], q_d=[0.0, 1.0])  # t [s], q [rad], q' [rad/s] -> tau [N m]
>>> rt.info[1]["s"], rt.state[0]  # doctest: +SKIP
"""

from __future__ import annotations

import functools
import math
import types
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from . import _jit, specialize_cache
from .controllers import ControllerParams
from .controllers.base import counted_step
from .controllers.multivariable import mv_njit_step_of
from .controllers.underactuated import ua_njit_step_of
from .joint_loop import control_joint
from .plant import N_ERROR_SLOTS
from .realism import Estimator, estimate
from .results import Reason, Status
from .underactuated_loop import control_underactuated
from .validation import InputError, check_number
from .vector_loop import _loop_for, control_channels, law_kind, prepare_vector, vector_inputs

__all__ = ["VectorRealtimeController", "rt_body", "rt_body_of", "step_of", "layout", "RT_SIG"]

_OK = int(Reason.OK)
_CTRL_RAISED = int(Reason.CONTROLLER_RAISED)
_USER0 = int(Reason.F_RAISED)  # + 0 the F side (F, or M or h), + 1 the G side (G, or B)
_ARR = _jit.types.float64[::1]
#: Compiled step kernels by (law class, plant functions, buffer layout); one per process.
_KERNELS: dict[tuple[Any, ...], Callable[..., float]] = {}


class _AnyState:
    """A plant seen by :func:`hosmc.vector_loop.prepare_vector` with every state valid: a controller has no
    initial state to check, only its laws, estimators and the plant's sizes (the loop's rules, reused)."""

    def __init__(self, plant: Any) -> None:
        self._plant = plant

    def __getattr__(self, name: str) -> Any:
        return getattr(self._plant, name)

    def is_valid(self, t: float, q: Any, q_dot: Any) -> bool:
        return True


def validated_setup(plant: Any, **kw: Any) -> Any:
    """:func:`hosmc.vector_loop.prepare_vector` for one sample from an unchecked state (the adapters give
    the state at each call), with the real plant in the setup."""
    import dataclasses

    n = int(plant.n)
    setup = prepare_vector(_AnyState(plant), x0=np.zeros((2, n)), **kw)
    return dataclasses.replace(setup, plant=plant)


@functools.cache
def _counted_njit(cls: type[ControllerParams]) -> Any:
    """The law's step behind its error counter (:func:`hosmc.controllers.base.counted_step`) as an ordinary
    compiled function, once per class: raising, it leaves the counter up and its exception propagates."""
    return _jit.njit(counted_step(cls), cache=False)


def _layout(sizes: Sequence[int]) -> tuple[int, ...]:
    return tuple(int(v) for v in np.cumsum(sizes))


def _stage_of(kind: str) -> Callable:
    """The loop's control stage of a law kind (:func:`hosmc.vector_loop.law_kind`): the per-channel laws'
    :func:`control_channels`, a multivariable law's :func:`control_joint` or an underactuated law's
    :func:`control_underactuated` (the same arguments)."""
    return {"channels": control_channels, "multivariable": control_joint, "underactuated": control_underactuated}[kind]


def step_of(cls: type) -> Callable:
    """The law's step as the real-time kernel calls it: behind its error counter, compiled as an ordinary function
    (raising, it leaves the counter up and its exception leaves the kernel)."""
    kind = law_kind(cls)
    if kind == "underactuated":
        return ua_njit_step_of(cls)
    if kind == "multivariable":
        return mv_njit_step_of(cls)
    return _counted_njit(cls)


def rt_body(dyn, ctrl, L, buf, t, dt, q, qd, r0, r1, r2, u_prev):  # noqa: ANN001, ANN201 - numba types
    """One sample: the estimators, then the control stage ``_STAGE`` (:func:`rt_body_of` binds it), on views of
    one buffer. ``L`` (:func:`layout`, a tuple: a call of more than 30 arguments is one numba cannot inline):
    ``rows`` laws (n per channel, or 1) of row widths ``kc`` (parameters), ``ks`` (state), ``ki`` (info),
    ``ke``, ``kz`` (estimator, its state), then the ends ``e_*`` of the buffer's parts."""
    (n, m, rows, kc, ks, ki, ke, kz, e_cp, e_st, e_p, e_in, e_es, e_z, e_fn, e_gn, e_w, e_a, e_pv, e_ww, e_u, e_r,
     e_qh, e_qdh, e_gp, e_ul) = L  # fmt: skip
    cp = buf[:e_cp].reshape((rows, kc))
    state = buf[e_cp:e_st].reshape((rows, ks))
    p_nom = buf[e_st:e_p]
    infos = buf[e_p:e_in].reshape((n, ki))
    est = buf[e_in:e_es].reshape((n, ke))
    z = buf[e_es:e_z].reshape((n, kz))
    Fn = buf[e_z:e_fn]
    Gn = buf[e_fn:e_gn].reshape((n, m))
    W = buf[e_gn:e_w]
    A = buf[e_w:e_a].reshape((n, n))
    piv = buf[e_a:e_pv]
    w = buf[e_pv:e_ww]
    u = buf[e_ww:e_u]
    R = buf[e_u:e_r].reshape((n, 3))
    qh = buf[e_r:e_qh]
    qdh = buf[e_qh:e_qdh]
    Gp = buf[e_qdh:e_gp].reshape((n, m))  # the previous sample's G_n (control_channels' memory, with w and u)
    u_last = buf[e_gp:e_ul]
    slots = buf[e_ul:]  # samples seen, the reason that stopped the controller, spare
    if slots[1] != 0.0:  # stopped: the laws' states are undefined after the sample that failed
        for j in range(m):
            u[j] = math.nan
        return slots[1]
    first = slots[0] == 0.0
    for i in range(n):
        x = q[i]
        xd = qd[i]
        if est[i, 0] != 0.0:  # the estimator stage of the loop, the same function
            x, xd = estimate(est[i], z[i], first, x, xd, dt)
        qh[i] = x
        qdh[i] = xd
        R[i, 0] = r0[i]
        R[i, 1] = r1[i]
        R[i, 2] = r2[i]
    slots[0] += 1.0
    up = u_prev
    if u_prev[0] != u_prev[0]:  # not given (NaN): the previous inputs were applied as computed
        up = u_last
    # a law that raises leaves the compiled call with its exception (caught by the wrapper: no try here,
    # which would cost seconds of compilation per law)
    code = _STAGE(dyn, ctrl, t, dt, qh, qdh, R, p_nom, cp, state, up, False, Fn, Gn, Gp, W, A, piv, w, u, infos)
    if code != _OK:
        for j in range(m):
            u[j] = math.nan
        slots[1] = code
    for j in range(m):
        u_last[j] = u[j]
    return float(code)


_STAGE = control_channels


@functools.cache
def _body_of_kind(kind: str) -> Any:
    fn = types.FunctionType(rt_body.__code__, {**globals(), "_STAGE": _stage_of(kind)}, f"_rt_body_{kind}")
    fn.__qualname__ = f"_rt_body_{kind}"
    # inlined (numba IR) into its callers, which pass the plant's and the law's functions as globals (a function
    # passed as a value would be a dynamic global, which numba cannot cache)
    return _jit.njit(fn, cache=False, inline="always") if _jit.JIT_ENABLED else fn


def rt_body_of(cls: type) -> tuple[Any, Callable]:
    """``(body, step)``: :func:`rt_body` with the control stage of the law class ``cls`` (inlinable), and the
    law's step (:func:`step_of`); the generated real-time modules of :mod:`hosmc.specialize_cache` call them."""
    return _body_of_kind(law_kind(cls)), step_of(cls)


#: The kernel's signature: ``(buf, t, dt, q, q_dot, q_d, q_d_dot, q_d_ddot, u_prev) -> reason``.
RT_SIG = _jit.types.float64(_ARR, _jit.types.float64, _jit.types.float64, _ARR, _ARR, _ARR, _ARR, _ARR, _ARR)


def layout(n: int, m: int, rows: int, widths: tuple[int, ...]) -> tuple[int, ...]:
    """The layout argument ``L`` of :func:`rt_body`: the sizes, then the ends of the buffer's parts (the laws'
    parameters, states, the nominal parameters, infos, estimators, their states, then scratch)."""
    kc, ks, kp, ki, ke, kz, kw = widths  # row widths of cp, state, info, estimator, its state; p_nom, work
    sizes = (rows * kc, rows * ks, kp, n * ki, n * ke, n * kz, n, n * m, kw, n * n, n, n, m, n * 3, n, n, n * m, m, 3)
    return (n, m, rows, kc, ks, ki, ke, kz, *_layout(sizes)[:-1])


def _build_kernel(dyn: Callable, cls: type, consts: tuple[int, ...], py_step: Callable | None = None) -> Any:
    """Compile one sample (:func:`rt_body` with the law's stage and step) in this process: the fallback of a plant
    or law whose specialisation cannot be cached (:mod:`hosmc.specialize_cache`); in plain Python with the step
    ``py_step`` as the loop runs it there (float errors give NaN, others are counted)."""
    body, ctrl = rt_body_of(cls)
    if py_step is not None:
        ctrl = py_step

    def rt_step(buf, t, dt, q, qd, r0, r1, r2, u_prev):  # noqa: ANN001, ANN202 - numba types
        return body(dyn, ctrl, consts, buf, t, dt, q, qd, r0, r1, r2, u_prev)

    if not _jit.JIT_ENABLED:
        return rt_step
    # compiled now, for its one signature: the first step is not slowed by compilation, and a law numba
    # cannot compile fails here, not as a step that "raised"
    kernel = _jit.njit(rt_step, cache=False)
    kernel.compile(RT_SIG)
    return kernel


def _vector(name: str, v: Any, size: int, default: np.ndarray | None) -> np.ndarray:
    """``v`` as a float64 array of ``size`` (``default`` when None); a one-line error naming ``name``."""
    if v is None and default is not None:
        return default
    if type(v) is np.ndarray and v.dtype == np.float64 and v.shape == (size,) and v.flags.c_contiguous:
        return v  # the common case, without a copy
    try:
        a = np.ascontiguousarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        a = None
    if a is None or a.shape != (size,):
        raise InputError(f"VectorRealtimeController.step: '{name}' must be {size} numbers, got {v!r}")
    return a


class VectorRealtimeController:
    """Stateful controller of a plant with several axes (per-channel laws or one underactuated law): one
    compiled call per sample.

    Parameters
    ----------
    plant : VectorPlant
        The plant whose *nominal* parameters give the controller's model ``F_n, G_n`` (n axes, m = n inputs).
    controller : ControllerParams, str or sequence of n ControllerParams
        One law for every channel, a registered law's name (its defaults) or n laws of one class
        (:func:`hosmc.vector_loop.per_channel`), as :func:`hosmc.simulate` takes them; or one underactuated
        law for the whole plant (then :attr:`laws`, :attr:`state` and :attr:`info` have one entry).
    Ts : float
        Sample period [s]: each law's internal states advance by explicit Euler over ``Ts`` at every
        :meth:`step`, as in the loop.
    estimator : Estimator or sequence of n Estimator, optional
        The estimator stage of the loop, per channel (:class:`hosmc.realism.Estimator`), on the measurements
        given to :meth:`step`. Default none: the laws see ``q, q'`` as given.

    Attributes
    ----------
    laws : tuple of ControllerParams
        The law of each channel.
    plant : VectorPlant
        The plant (only its nominal model is used).
    Ts : float
        Sample period [s].
    status, fail_reason, t_fail
        ``ok``, or how the sample that stopped the controller failed (a law or the nominal model raised:
        ``user_error``; a singular ``G_n``: ``diverged``), with the phrase and the time; every later step
        returns NaN until :meth:`reset`.

    Notes
    -----
    Call :meth:`step` exactly once per sample period. No saturation, filtering or timing is added: the
    inputs are returned as computed.
    """

    def __init__(
        self, plant: Any, controller: Any, Ts: float, *, estimator: Estimator | Sequence[Estimator] | None = None
    ) -> None:
        from .vector_plant import VectorPlant

        if not isinstance(plant, VectorPlant):
            raise TypeError(f"'plant' must be a hosmc VectorPlant, got {type(plant).__name__}")
        Ts = check_number("VectorRealtimeController", "Ts", Ts, lo=0.0, lo_open=True)
        setup = validated_setup(plant, controller=controller, T=Ts, Ts=Ts, estimator=estimator)
        inp = vector_inputs(setup)
        self.plant, self.laws, self.Ts, self.estimators = plant, setup.laws, float(Ts), setup.estimators
        n, m = int(plant.n), int(plant.m)
        cls = type(setup.laws[0])
        n_info = len(cls.INFO_NAMES)
        n_state = len(cls.STATE_NAMES)
        self._n, self._m = n, m
        rows = len(setup.laws)  # n per-channel laws, or the one underactuated law
        # the laws' states: the loop packs a stateless law as one zero per law (never read)
        widths = (inp.cp.shape[1], inp.cstate.shape[1], len(inp.p_nom), n_info, inp.est.shape[1],
                  inp.est_state.shape[1], len(inp.work))  # fmt: skip
        kc, ks, kp, ki, ke, kz, kw = widths
        parts = [inp.cp.ravel(), inp.cstate.ravel(), inp.p_nom, np.full(n * ki, np.nan), inp.est.ravel(),
                 inp.est_state.ravel(), np.zeros(n + n * m + kw + n * n + n + n + m + 3 * n + n + n + n * m),
                 np.zeros(m), np.zeros(3)]  # fmt: skip
        self._buf = np.concatenate(parts)
        ends = _layout([len(p) for p in parts])
        b = self._buf
        self._cp = b[: ends[0]].reshape((rows, kc))
        self._state = b[ends[0] : ends[1]].reshape((rows, ks))
        self._info = b[ends[2] : ends[3]].reshape((n, ki))[:rows]  # one row of signals per law
        off = ends[5] + n + n * m + kw + n * n + n + n  # scratch: Fn, Gn, W, A, piv, w, then u
        self._w = b[off - n : off]
        self._u = b[off : off + m]
        self._p_nom = b[ends[1] : ends[2]]
        self._u_last = b[ends[6] : ends[7]]
        self._slots = b[ends[7] :]
        self._init = b.copy()
        self._n_state = n_state
        self._zeros = np.zeros(n)
        self._nan_m = np.full(m, np.nan)
        self.status = Status.OK
        self.fail_reason = ""
        self.t_fail: float | None = None
        consts = layout(n, m, rows, widths)
        if _jit.JIT_ENABLED:
            key = (cls, plant._kernel_key(), consts)
            kernel = _KERNELS.get(key)
            if kernel is None:
                # compiled once per plant, law, layout and version of the code, then loaded from disk
                kernel = specialize_cache.vector_realtime_step(plant, cls, law_kind(cls), consts)
                if kernel is None:  # a specialisation that cannot be cached: compiled in this process
                    kernel = _build_kernel(plant.kernels.dynamics, cls, consts)
                _KERNELS[key] = kernel
        else:
            kernel = _build_kernel(plant.kernels.dynamics, cls, consts, _loop_for(setup, False)[3])
        self._kernel = kernel

    def step(
        self, t: float, q: Any, q_dot: Any, q_d: Any = None, q_d_dot: Any = None, q_d_ddot: Any = None,
        u_prev: Any = None,
    ) -> np.ndarray:
        """Compute the inputs for one sample and advance every law's state by ``Ts``.

        Parameters
        ----------
        t : float
            Sample time ``t_k`` [s].
        q, q_dot : sequence of n floats
            Measured joint coordinates and velocities at ``t_k`` [q-units, q-units/s].
        q_d, q_d_dot, q_d_ddot : sequence of n floats, optional
            The reference per channel and its first two derivatives at ``t_k``; default 0 (regulation).
        u_prev : sequence of m floats, optional
            The inputs the actuators applied over the previous sample after their limits (what the loop's
            laws see, mapped into each channel by :func:`hosmc.decoupling.previous_virtual`). Default: the
            inputs this method returned last (0 at the first step).

        Returns
        -------
        ndarray of m floats
            The inputs ``u(t_k)`` [input units], to be held until the next sample (a new array). NaN once a
            sample failed (:attr:`status`, :attr:`fail_reason`, :attr:`t_fail`), until :meth:`reset`.
        """
        n = self._n
        zeros = self._zeros
        qv = _vector("q", q, n, None)
        qdv = _vector("q_dot", q_dot, n, None)
        r0 = _vector("q_d", q_d, n, zeros)
        r1 = _vector("q_d_dot", q_d_dot, n, zeros)
        r2 = _vector("q_d_ddot", q_d_ddot, n, zeros)
        up = self._nan_m if u_prev is None else _vector("u_prev", u_prev, self._m, None)
        try:
            code = self._kernel(self._buf, float(t), self.Ts, qv, qdv, r0, r1, r2, up)
        except Exception:  # noqa: BLE001 - a law's step or the nominal model raised (their counters say which)
            pn = self._p_nom
            e = len(pn) - N_ERROR_SLOTS
            code = float(_CTRL_RAISED if pn[e] == 0.0 and pn[e + 1] == 0.0 else _USER0 + (pn[e] == 0.0))
            self._u[:] = np.nan
            self._u_last[:] = np.nan
            self._slots[1] = code
        if code != 0.0 and self.status is Status.OK:
            reason = Reason(int(code))
            self.status, self.t_fail = reason.status, float(t)
            self.fail_reason = reason.describe(self.plant.name, None, self.laws[0].NAME)
        return self._u.copy()

    def reset(self) -> None:
        """Restore the laws' states of ``t0``, clear the estimators, the info signals and a failure."""
        self._buf[:] = self._init
        self.status, self.fail_reason, self.t_fail = Status.OK, "", None

    @property
    def state(self) -> list[dict[str, float]]:
        """Each channel's law state that the next :meth:`step` will use, by ``STATE_NAMES`` (copies; one entry
        for an underactuated law)."""
        names = self.laws[0].STATE_NAMES
        return [dict(zip(names, row[: self._n_state].tolist(), strict=True)) for row in self._state]

    @property
    def info(self) -> list[dict[str, float]]:
        """Each channel's internal signals of the last step, by ``INFO_NAMES`` (NaN before the first step; one
        entry for an underactuated law)."""
        names = self.laws[0].INFO_NAMES
        return [dict(zip(names, row.tolist(), strict=True)) for row in self._info]

    @property
    def state_array(self) -> np.ndarray:
        """The laws' states as an (n, n_state) array, channel by channel ((1, n_state) for an underactuated
        law; a copy)."""
        return self._state[:, : self._n_state].copy()

    def load_state(self, state: Any) -> None:
        """Set the laws' states that the next :meth:`step` uses: an (n, n_state) array (see
        :attr:`state_array`); a discrete-time system (:mod:`hosmc.adapters.control`) carries them itself."""
        a = np.asarray(state, dtype=np.float64)
        rows = self._state.shape[0]
        if a.shape != (rows, self._n_state):
            raise InputError(f"VectorRealtimeController: the state must be {rows} x {self._n_state}, got {a.shape}")
        self._state[:, : self._n_state] = a

    @property
    def w(self) -> np.ndarray:
        """The virtual inputs ``w`` of the last step, one per channel (a copy)."""
        return self._w.copy()

    def __repr__(self) -> str:
        return f"VectorRealtimeController({self.laws[0].LABEL}, plant={self.plant.name!r}, Ts={self.Ts!r})"
