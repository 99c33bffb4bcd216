"""Test-only helpers of the underactuated laws: a cart-pole in Lagrangian form and a plain sampled-data loop.

The cart-pole here is the textbook one (Barto, Sutton and Anderson 1983; the pole a uniform rod of half-length
``l``, ``q = (x, theta)``, ``theta = 0`` upright), written for these tests only::

    [[mc + m, m l cos th], [m l cos th, 4/3 m l^2]] q'' + [-m l sin th th'^2 + b_c x', -m g l sin th] = [F, 0]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from hosmc.vector_plant import LagrangianPlant


@dataclass(frozen=True)
class CartPoleParams:
    mc: float = 1.0
    m: float = 0.1
    l: float = 0.5  # noqa: E741 - the half-length's usual name
    g: float = 9.8
    b_c: float = 0.0
    rail: float = 2.0


def cp_M(t, q, p, out):  # noqa: ANN001, ANN201
    c = math.cos(q[1])
    out[0, 0] = p.mc + p.m
    out[0, 1] = p.m * p.l * c
    out[1, 0] = p.m * p.l * c
    out[1, 1] = 4.0 / 3.0 * p.m * p.l * p.l


def cp_h(t, q, qd, p, out):  # noqa: ANN001, ANN201
    out[0] = -p.m * p.l * math.sin(q[1]) * qd[1] * qd[1] + p.b_c * qd[0]
    out[1] = -p.m * p.g * p.l * math.sin(q[1])


def cp_B(t, q, p, out):  # noqa: ANN001, ANN201
    out[0, 0] = 1.0


def cp_valid(t, q, qd, p):  # noqa: ANN001, ANN201
    return abs(q[0]) < p.rail


def cart_pole(**kw: float) -> LagrangianPlant:
    """The test cart-pole (true = nominal parameters unless ``nominal`` differs)."""
    return LagrangianPlant("cart_pole_test", cp_M, cp_h, cp_B, CartPoleParams(**kw), n=2, m=1, valid=cp_valid,
                           labels=("x", "theta"), input_labels=("F",))  # fmt: skip


def cart_pole_linear(p: CartPoleParams) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` at the upright equilibrium, by hand: ``M0 q'' = [F, m g l theta]``."""
    M0 = np.array([[p.mc + p.m, p.m * p.l], [p.m * p.l, 4.0 / 3.0 * p.m * p.l * p.l]])
    Minv = np.linalg.inv(M0)
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2:, 1] = Minv @ np.array([0.0, p.m * p.g * p.l])
    B = np.zeros((4, 1))
    B[2:, 0] = Minv @ np.array([1.0, 0.0])
    return A, B


def run_loop(plant: Any, law: Any, kernel: Any, q0: Any, T: float, dt: float) -> dict[str, np.ndarray]:
    """A plain sampled-data loop: the law at ``t_k`` on the exact state, ``u`` held over one RK4 step of ``dt``.

    Returns the samples ``t``, ``q`` (N, n), ``info`` (N, n_info), ``u`` (N,), cut at the first non-finite
    state."""
    n = plant.n
    q = np.array(q0, dtype=np.float64)
    qd = np.zeros(n)
    cp = law.pack()
    state = law.initial_state().copy()
    if state.size == 0:
        state = np.zeros(1)
    R = np.zeros((n, 3))
    u = np.zeros(1)
    up = np.zeros(1)
    info = np.zeros(len(law.INFO_NAMES))
    N = int(round(T / dt))
    out = {"t": np.arange(N) * dt, "q": np.full((N, n), np.nan), "info": np.full((N, info.size), np.nan),
           "u": np.full(N, np.nan)}  # fmt: skip

    def f(q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        F, G = plant.evaluate(0.0, q, qd)
        return qd, F + G[:, 0] * u[0]

    for k in range(N):
        F, G = plant.evaluate(k * dt, q, qd, nominal=True)
        kernel(cp, state, k * dt, dt, q.copy(), qd.copy(), R, F, G, up, u, info)
        out["q"][k], out["info"][k], out["u"][k] = q, info, u[0]
        up[:] = u
        k1 = f(q, qd)
        k2 = f(q + 0.5 * dt * k1[0], qd + 0.5 * dt * k1[1])
        k3 = f(q + 0.5 * dt * k2[0], qd + 0.5 * dt * k2[1])
        k4 = f(q + dt * k3[0], qd + dt * k3[1])
        q = q + dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        qd = qd + dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            break
    return out


@dataclass(frozen=True)
class CraneParams:
    """Qian and Yi's single-pendulum crane (2015, Table 4.1); ``theta = 0`` hanging."""

    M: float = 37.32
    m: float = 5.0
    l: float = 1.05  # noqa: E741 - the rope length's usual name
    g: float = 9.81


def crane_M(t, q, p, out):  # noqa: ANN001, ANN201
    c = math.cos(q[1])
    out[0, 0] = p.M + p.m
    out[0, 1] = p.m * p.l * c
    out[1, 0] = p.m * p.l * c
    out[1, 1] = p.m * p.l * p.l


def crane_h(t, q, qd, p, out):  # noqa: ANN001, ANN201
    out[0] = -p.m * p.l * math.sin(q[1]) * qd[1] * qd[1]
    out[1] = p.m * p.g * p.l * math.sin(q[1])


def crane(**kw: float) -> LagrangianPlant:
    """The test crane, ``q = (x, theta)``, ``u`` the trolley force [N]."""
    return LagrangianPlant("crane_test", crane_M, crane_h, cp_B, CraneParams(**kw), n=2, m=1,
                           labels=("x", "theta"), input_labels=("F",))  # fmt: skip
