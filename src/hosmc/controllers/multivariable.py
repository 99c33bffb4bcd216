"""Multivariable sliding-mode laws: one law on the whole sliding vector of a plant with several axes.

The per-channel laws of :mod:`hosmc.vector_loop` run a scalar law on each channel of the nominally decoupled
plant ``q'' = F_n + w``. A multivariable law acts on the sliding vector ``s = e' + Lambda e`` (``e = q - q_d``,
``Lambda = diag(lam_1, ..., lam_n)``) as a whole, through its Euclidean norm ``||s||``, so the correction
keeps the direction of ``s`` when the channels are coupled; its virtual input ``w`` then goes through the same
decoupling ``u = G_n^-1 w`` (:func:`hosmc.decoupling.solve_decoupled`). Both laws below write

    w = q_d'' - F_n - Lambda e' + w_s,

``w_eq = q_d'' - F_n - Lambda e'`` the nominal equivalent control and ``w_s`` the sliding correction. With the
true plant ``q'' = F + G u`` the loop gives ``s' = w_s + Delta``, ``Delta = F - F_n + (G G_n^-1 - I) w``.

* :class:`MVSuperTwisting`, the multivariable super-twisting algorithm of Nagesh and Edwards (2014):
  ``w_s = -k1 s / ||s||^(1/2) + v``, ``v' = -k2 s / ||s||``.
* :class:`UnitVectorSMC`, the unit-vector law (Ryan and Corless 1984; Utkin 1992): ``w_s = -K s / ||s||``.

Both take ``s / ||s||^p = 0`` at ``s = 0`` (the convention ``0/0 = 0``: no correction on the surface), and
``v`` is advanced by explicit Euler over the sample period like the scalar laws' states. For ``n = 1``,
``s / |s|^(1/2) = |s|^(1/2) sgn(s)`` and ``s / |s| = sgn(s)``: the laws are the scalar super-twisting law
(:mod:`hosmc.controllers.super_twisting`, ``alpha = k1``, ``beta = k2``) and the scalar first-order SMC.

Contract of a multivariable law (it differs from the scalar contract of :mod:`hosmc.controllers.base` in the
step only):

1. A frozen dataclass subclassing :class:`MultivariableLaw` (``MULTIVARIABLE = True``); the loop holds one
   instance per channel (:func:`hosmc.vector_loop.per_channel`), so a per-channel parameter (``lam``) may
   differ between channels; the parameters in ``JOINT`` are the law's own and must be equal on every
   channel (:meth:`MultivariableLaw.check_channels`).
2. ``STATE_NAMES`` / ``INFO_NAMES`` per channel: the loop keeps a state row and an info row per channel.
3. ``mv_kernel(cp, state, t, dt, q, q_dot, R, F_n, w_prev, w, info) -> 0.0``, signature
   :data:`MV_STEP_SIG`: ``cp`` (n x fields, one row per channel, the loop's error counter after the fields
   of row 0), ``state`` and ``info`` (n x names), ``R[i] = (q_d,i, q_d,i', q_d,i'')``, ``F_n`` the nominal
   drift, ``w_prev = G_n u_prev`` (the previous limited input in channel coordinates); it reads ``state`` at
   ``t_k``, overwrites it with the state at ``t_k + dt`` and writes the virtual input ``w`` and ``info``.
   Fields are read by their positions in the dataclass (module constants built from the field names).

References
----------
I. Nagesh, C. Edwards, "A multivariable super-twisting sliding mode approach", Automatica 50(3), 984-988,
2014. M. J. Ryan, M. Corless, "Ultimate boundedness and asymptotic stability of a class of uncertain dynamical
systems via continuous and discontinuous feedback control", IMA J. Math. Control Inf. 1(3), 223-242, 1984.
V. I. Utkin, *Sliding Modes in Control and Optimization*, Springer, 1992. J. A. Moreno, M. Osorio, "Strict
Lyapunov functions for the super-twisting algorithm", IEEE TAC 57(4), 2012.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .. import _jit
from ..plugins import PluginError
from ..validation import ParameterError
from .base import (
    _FLOAT_ERROR,
    ControllerParams,
    _Bounded,
    _plain,
    _where,
    behind_counter,
    check_initial_state,
    field_index,
    run_trial,
)  # fmt: skip

__all__ = [
    "MultivariableLaw", "MVSuperTwisting", "UnitVectorSMC", "MV_STEP_SIG", "mv_super_twisting_step",
    "unit_vector_step", "vector_norm", "counted_mv_step", "mv_kernel_of", "mv_njit_step_of", "trial_mv_step",
]  # fmt: skip

#: Signature of a multivariable law's step: ``(cp, state, t, dt, q, q_dot, R, F_n, w_prev, w, info) -> 0.0``.
MV_STEP_SIG = _jit.types.float64(
    _jit.types.float64[:, ::1],  # parameters, one row per channel (+ the error counter of row 0)
    _jit.types.float64[:, ::1],  # state, one row per channel, updated in place
    _jit.types.float64,  # t [s]
    _jit.types.float64,  # dt = Ts [s]
    _jit.types.float64[::1],  # q as the controller sees it
    _jit.types.float64[::1],  # q'
    _jit.types.float64[:, ::1],  # reference rows (q_d, q_d', q_d'')
    _jit.types.float64[::1],  # F_n at the controller's view of the state
    _jit.types.float64[::1],  # G_n u_prev
    _jit.types.float64[::1],  # w, written
    _jit.types.float64[:, ::1],  # info, one row per channel, written
)


class _NoScalarStep:
    """``cls.step`` of a multivariable law: there is none, and the scalar loop's trial step says why."""

    def __get__(self, obj: object, owner: type) -> Any:
        raise AttributeError(
            f"{owner.LABEL} ('{owner.NAME}') is a multivariable law: it acts on the sliding vector of a plant "
            "with several axes and has no scalar step"
        )


class MultivariableLaw(ControllerParams):
    """Base of the multivariable laws (contract in the module docstring)."""

    #: the marker the loop's dispatch reads: a joint law on the sliding vector, not a per-channel one
    MULTIVARIABLE: ClassVar[bool] = True
    #: fields shared by every channel (the law's own gains)
    JOINT: ClassVar[tuple[str, ...]] = ()
    #: the step over arrays (contract point 3)
    mv_kernel: ClassVar[Callable[..., float]]
    #: no scalar step: the scalar loop refuses the law with a message saying so
    step: ClassVar[Callable[..., float]] = _NoScalarStep()  # type: ignore[assignment]

    @classmethod
    def check_channels(cls, laws: Sequence[ControllerParams]) -> None:
        """Raise :class:`ParameterError` unless ``laws`` are one per channel of this class with the
        ``JOINT`` parameters equal on every channel (``lam`` may differ)."""
        for name in cls.JOINT:
            values = [getattr(law, name) for law in laws]
            if any(v != values[0] for v in values):
                raise ParameterError(cls.LABEL, name, "be one number for every channel (a gain of the whole law)",
                                     tuple(values))  # fmt: skip


@_jit.njit(inline="always")
def vector_norm(v: np.ndarray) -> float:
    """Euclidean norm ``||v||_2``, scaled by ``max |v_i|`` so the squares neither overflow nor underflow.

    Scaling keeps ``v / ||v||`` a unit vector down to the smallest ``|v_i|`` (an unscaled sum of squares is 0
    below ``|v_i| ~ 1e-154``, which would switch the correction off before ``v = 0``). NaN in, NaN out.
    """
    n = v.shape[0]
    big = 0.0
    for i in range(n):
        a = abs(v[i])
        if a != a:
            return a
        if a > big:
            big = a
    if big == 0.0 or big == math.inf:
        return big
    acc = 0.0
    for i in range(n):
        r = v[i] / big
        acc += r * r
    return big * math.sqrt(acc)


# -- multivariable super-twisting ---------------------------------------------------------------------------
def mv_super_twisting_step(cp, state, t, dt, q, q_dot, R, F_n, w_prev, w, info):  # noqa: ANN001, ANN201
    """One sample of the multivariable super-twisting law (:class:`MVSuperTwisting`, contract in the module
    docstring): ``w = q_d'' - F_n - Lambda e' - k1 s / ||s||^(1/2) + v``, ``v_k+1 = v_k - dt k2 s_k / ||s_k||``,
    both unit-vector terms 0 at ``s = 0``."""
    n = q.shape[0]
    k1 = cp[0, _ST_K1]
    k2 = cp[0, _ST_K2]
    for i in range(n):
        lam = cp[i, _ST_LAM]
        e_d = q_dot[i] - R[i, 1]
        info[i, 0] = e_d + lam * (q[i] - R[i, 0])  # s_i
        info[i, 2] = R[i, 2] - F_n[i] - lam * e_d  # w_eq,i
    s_norm = vector_norm(info[:, 0])
    half = math.sqrt(s_norm)
    for i in range(n):
        s = info[i, 0]
        if s_norm == 0.0:  # 0/0 = 0: on the surface the correction is the integral alone
            a = 0.0
            b = 0.0
        else:
            a = s / half
            b = s / s_norm
        v = state[i, 0]
        w_s = v - k1 * a
        w[i] = info[i, 2] + w_s
        state[i, 0] = v - dt * k2 * b
        info[i, 1] = v
        info[i, 3] = w_s
        info[i, 4] = s_norm
    return 0.0


@dataclass(frozen=True)
class MVSuperTwisting(MultivariableLaw):
    """Parameters of the multivariable super-twisting law of Nagesh and Edwards (2014).

    On ``s = e' + Lambda e`` the virtual input is ``w = q_d'' - F_n - Lambda e' - k1 s / ||s||^(1/2) + v``,
    ``v' = -k2 s / ||s||`` (0 at ``s = 0``), so that with the perturbation ``Delta`` (module docstring)
    ``s' = -k1 s / ||s||^(1/2) + z``, ``z' = -k2 s / ||s|| + Delta'`` with ``z = v + Delta``: the
    super-twisting algorithm in vector form, finite-time stable at ``(s, z) = 0`` when ``||Delta'|| <= L``
    and ``k1, k2`` are large enough relative to ``L``.

    Stability conditions:

    * Necessary (checked by the argument here, not taken from the paper): if ``s(0)``, ``z(0)`` and
      ``Delta'(t)`` lie on one line through the origin, the closed loop stays on it and is the scalar
      super-twisting algorithm in the coordinate along the line, with ``alpha = k1`` and ``beta = k2``. So
      gains with which the scalar algorithm fails against ``|Delta'| <= L`` fail here too; in particular
      ``k2 > L`` is needed.
    * Sufficient: Nagesh and Edwards prove finite-time convergence of ``(s, z)`` to 0 with a Lyapunov
      function of the Moreno-Osorio kind, for ``k1 > 0`` and ``k2`` above a bound growing with ``L`` and
      with ``1 / k1``. The exact inequalities are NOT restated here: the paper's text was not at hand when
      this module was written, and a half-remembered inequality is worse than none. Check the paper's
      theorem before relying on a guarantee.
    * Not covered by the scalar argument nor claimed here: an error in the input map (``G != G_n``, e.g. the
      arm's payload) puts ``(G G_n^-1 - I) w`` into ``Delta``, a perturbation that grows with the control.

    Attributes
    ----------
    lam : float
        Slope of channel ``i``'s surface ``s_i = e_i' + lam e_i`` [1/s]; one number, or one per channel with
        :func:`hosmc.vector_loop.per_channel`. Default 10 (GUESS: the scalar laws' default).
    k1 : float
        Gain of the ``s / ||s||^(1/2)`` term [q-units^(1/2) / s^(3/2)]; one for the whole law. Default 15
        (GUESS: Levant's rule ``1.5 sqrt(L)`` with ``L = 100 rad/s^3``, the per-joint super-twisting gains of
        the two-link arm's tests; not from the paper).
    k2 : float
        Gain of the integral of ``s / ||s||`` [q-units / s^3]; one for the whole law. Default 110 (GUESS:
        ``1.1 L``, same ``L``).
    v0 : float
        Initial integral state ``v(t0)`` of every channel [q-units / s^2]. Default 0.
    """

    NAME: ClassVar[str] = "mv_super_twisting"
    LABEL: ClassVar[str] = "Multivariable super-twisting"
    DESCRIPTION: ClassVar[str] = "multivariable super-twisting on the sliding vector (Nagesh and Edwards 2014)"
    JOINT: ClassVar[tuple[str, ...]] = ("k1", "k2")
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("v",)
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("s", "v", "w_eq", "w_s", "s_norm")
    mv_kernel = staticmethod(mv_super_twisting_step)

    lam: float = 10.0
    k1: float = 15.0
    k2: float = 110.0
    v0: float = 0.0

    def _validate(self) -> None:
        for n in ("lam", "k1", "k2"):
            self._require(n, getattr(self, n) >= 0.0, ">= 0")

    def initial_state(self) -> np.ndarray:
        """``[v]`` of the channel at ``t0``."""
        return np.array([self.v0])


_ST_LAM = field_index(MVSuperTwisting, "lam")
_ST_K1 = field_index(MVSuperTwisting, "k1")
_ST_K2 = field_index(MVSuperTwisting, "k2")


# -- unit-vector SMC ----------------------------------------------------------------------------------------
def unit_vector_step(cp, state, t, dt, q, q_dot, R, F_n, w_prev, w, info):  # noqa: ANN001, ANN201
    """One sample of the unit-vector law (:class:`UnitVectorSMC`): ``w = q_d'' - F_n - Lambda e' - K s / ||s||``,
    the correction 0 at ``s = 0``; no state."""
    n = q.shape[0]
    K = cp[0, _UV_K]
    for i in range(n):
        lam = cp[i, _UV_LAM]
        e_d = q_dot[i] - R[i, 1]
        info[i, 0] = e_d + lam * (q[i] - R[i, 0])
        info[i, 1] = R[i, 2] - F_n[i] - lam * e_d
    s_norm = vector_norm(info[:, 0])
    for i in range(n):
        w_s = 0.0 if s_norm == 0.0 else -K * (info[i, 0] / s_norm)
        w[i] = info[i, 1] + w_s
        info[i, 2] = w_s
        info[i, 3] = s_norm
    return 0.0


@dataclass(frozen=True)
class UnitVectorSMC(MultivariableLaw):
    """Parameters of the unit-vector sliding-mode law (Ryan and Corless 1984; Utkin 1992, ch. 3).

    ``w = q_d'' - F_n - Lambda e' - K s / ||s||`` (0 at ``s = 0``), so ``s' = -K s / ||s|| + Delta``. With
    ``V = ||s||``, ``V' = -K + s^T Delta / ||s|| <= -(K - D)`` wherever ``s != 0`` and ``||Delta|| <= D``: for
    ``K > D`` the surface is reached within ``||s(0)|| / (K - D)`` and kept (the whole vector reaches it at
    once, unlike per-channel relays). Sampled, ``s`` chatters in a band of order ``K Ts``.

    Attributes
    ----------
    lam : float
        Slope of channel ``i``'s surface [1/s]; one number or one per channel. Default 10 (GUESS).
    K : float
        Gain of the unit vector [q-units / s^2]; one for the whole law. Default 30 (GUESS: the per-joint SMC
        gain of the two-link arm's tests).
    """

    NAME: ClassVar[str] = "unit_vector_smc"
    LABEL: ClassVar[str] = "Unit-vector SMC"
    DESCRIPTION: ClassVar[str] = "unit-vector sliding-mode control on the sliding vector (Ryan and Corless 1984)"
    JOINT: ClassVar[tuple[str, ...]] = ("K",)
    STATE_NAMES: ClassVar[tuple[str, ...]] = ()
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("s", "w_eq", "w_s", "s_norm")
    mv_kernel = staticmethod(unit_vector_step)

    lam: float = 10.0
    K: float = 30.0

    def _validate(self) -> None:
        for n in ("lam", "K"):
            self._require(n, getattr(self, n) >= 0.0, ">= 0")

    def initial_state(self) -> np.ndarray:
        """No state."""
        return np.zeros(0)


_UV_LAM = field_index(UnitVectorSMC, "lam")
_UV_K = field_index(UnitVectorSMC, "K")


# -- the step behind the loop's error counter ---------------------------------------------------------------
@functools.cache
def counted_mv_step(cls: type[MultivariableLaw]) -> Callable[..., float]:
    """``cls.mv_kernel`` behind the loop's error counter after the fields of row 0
    (:func:`hosmc.controllers.base.behind_counter`; plain Python, compiled or first-class alike)."""
    kernel = cls.__dict__.get("mv_kernel", None) or getattr(cls, "mv_kernel", None)
    if isinstance(kernel, staticmethod):
        kernel = kernel.__func__
    if not callable(kernel):
        raise AttributeError(f"multivariable law {cls.__name__} has no mv_kernel")
    args = "cp, state, t, dt, q, q_dot, R, F_n, w_prev, w, info"
    return behind_counter(cls, kernel, "counted_mv_step", args, len(dataclasses.fields(cls)), rows=True)


@functools.cache
def mv_kernel_of(cls: type[MultivariableLaw]) -> Any:
    """The counted step as a numba first-class function of :data:`MV_STEP_SIG` (cached on disk)."""
    return _jit.cfunc(MV_STEP_SIG, counted_mv_step(cls), cache=True)


@functools.cache
def mv_njit_step_of(cls: type[MultivariableLaw]) -> Any:
    """The counted step as an ordinary jitted function (the specialised loop inlines it)."""
    return _jit.njit(counted_mv_step(cls), cache=False)


# -- the trial step of registration ---------------------------------------------------------------------
def trial_mv_step(cls: type[MultivariableLaw], n: int = 2) -> None:
    """Run one step of ``cls`` with its defaults on ``n`` channels in plain Python with bounds-checked tables;
    refuse what breaks the contract with a :class:`~hosmc.plugins.PluginError` naming the law (the rule of
    :func:`hosmc.controllers.base.trial_step` for the multivariable signature: an initial state that is not
    ``len(STATE_NAMES)`` float64 entries, an index of ``cp``, ``state``, ``info`` or ``w`` outside its
    declared size, a step that raises other than a float error, a return value that is not a number)."""
    if not all(f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
               for f in dataclasses.fields(cls)):  # fmt: skip
        return
    law = cls()
    where = _where(cls)
    state0 = law.initial_state()
    check_initial_state(cls, state0)
    cp = _Bounded.of(np.array([law.pack()] * n), "p")
    state = _Bounded.of(np.array([state0] * n).reshape(n, len(state0)), "state")
    info = _Bounded.of(np.zeros((n, len(cls.INFO_NAMES))), "info")
    w = _Bounded.of(np.zeros(n), "w")
    q = np.array([0.1 * (-1) ** i for i in range(n)])
    args = (q, np.full(n, 0.02), np.zeros((n, 3)), np.full(n, 0.1), np.zeros(n))
    kernel = getattr(cls.__dict__.get("mv_kernel"), "__func__", None) or cls.mv_kernel
    r = run_trial(cls, lambda: _plain(kernel, {})(cp, state, 0.0, 1e-3, *args, w, info),
                  {"w": ("channels", tuple(f"w{i + 1}" for i in range(n)))}, " at the trial step")  # fmt: skip
    if r is _FLOAT_ERROR:
        return
    if not isinstance(r, numbers.Real) or isinstance(r, np.ndarray):
        raise PluginError(f"{where}: its kernel must return 0.0 (it writes w), got {type(r).__name__}")
