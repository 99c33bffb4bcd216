"""Test doubles of the underactuated loop's tests: a cart-pole written for the tests only (the shipped plants
have their own tests) and small laws of the underactuated contract."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from hosmc.controllers.underactuated import UnderactuatedLaw, field_index
from hosmc.vector_plant import LagrangianPlant


@dataclass(frozen=True)
class CartPoleParams:
    M: float = 1.0
    m: float = 0.1
    l: float = 0.5
    g: float = 9.8


def cp_M(t, q, p, out):  # noqa: ANN001, ANN201
    out[0, 0] = p.M + p.m
    out[0, 1] = p.m * p.l * math.cos(q[1])
    out[1, 0] = out[0, 1]
    out[1, 1] = p.m * p.l * p.l


def cp_h(t, q, qd, p, out):  # noqa: ANN001, ANN201
    out[0] = -p.m * p.l * qd[1] * qd[1] * math.sin(q[1])
    out[1] = -p.m * p.g * p.l * math.sin(q[1])


def cp_B(t, q, p, out):  # noqa: ANN001, ANN201
    out[0, 0] = 1.0
    out[1, 0] = 0.0


def test_cart_pole(**kw: float) -> LagrangianPlant:
    """q = (x, theta), theta = 0 upright; the rail |x| <= 2 m is not modelled."""
    return LagrangianPlant("ua_test_cart_pole", cp_M, cp_h, cp_B, CartPoleParams(**kw), n=2, m=1,
                           labels=("x", "theta"), input_labels=("F",))  # fmt: skip


test_cart_pole.__test__ = False  # not a test (pytest collects names starting with "test")


def feedback_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN201
    s = 0.0
    for i in range(q.shape[0]):
        s += cp[i] * (q[i] - R[i, 0]) + cp[2 + i] * (q_dot[i] - R[i, 1])
    u[0] = -s
    info[0] = s
    info[1] = G_n[1, 0]
    return 0.0


@dataclass(frozen=True)
class LinearFeedback(UnderactuatedLaw):
    """``u = -(k1 e1 + k2 e2 + k3 e1' + k4 e2')`` on a plant with two axes and one input."""

    NAME: ClassVar[str] = "ua_test_feedback"
    LABEL: ClassVar[str] = "Test state feedback"
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("s", "b2")
    ua_kernel = staticmethod(feedback_step)

    k1: float = 0.0
    k2: float = 0.0
    k3: float = 0.0
    k4: float = 0.0

    def _validate(self) -> None:
        pass

    def check_plant(self, plant) -> None:  # noqa: ANN001
        self.require_axes(plant, 2, 1)


def failing_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN201
    state[0] = state[0] + 1.0
    if t >= cp[_T_FAIL]:
        if cp[_HOW] == 0.0:
            raise ValueError("the law fails")
        u[0] = math.nan
        return 0.0
    u[0] = 0.0
    return 0.0


@dataclass(frozen=True)
class FailingLaw(UnderactuatedLaw):
    """Zero input until ``t_fail``, then a raise (``how = 0``) or a NaN input (``how = 1``); counts its samples."""

    NAME: ClassVar[str] = "ua_test_failing"
    LABEL: ClassVar[str] = "Test failing law"
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("samples",)
    ua_kernel = staticmethod(failing_step)

    t_fail: float = 1.0
    how: float = 0.0

    def _validate(self) -> None:
        pass


_T_FAIL = field_index(FailingLaw, "t_fail")
_HOW = field_index(FailingLaw, "how")


def overflowing_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN201
    u[0] = 0.0
    u[1] = 0.0  # a plant with one input has no u[1]
    return 0.0


@dataclass(frozen=True)
class OverflowingLaw(UnderactuatedLaw):
    NAME: ClassVar[str] = "ua_test_overflowing"
    LABEL: ClassVar[str] = "Test law writing two inputs"
    ua_kernel = staticmethod(overflowing_step)

    def _validate(self) -> None:
        pass


def half_info_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN201
    u[0] = 0.0
    info[0] = t  # "unwritten" is never written
    return 0.0


@dataclass(frozen=True)
class HalfInfoLaw(UnderactuatedLaw):
    NAME: ClassVar[str] = "ua_test_half_info"
    LABEL: ClassVar[str] = "Test law writing one of its two signals"
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("t", "unwritten")
    ua_kernel = staticmethod(half_info_step)

    def _validate(self) -> None:
        pass
