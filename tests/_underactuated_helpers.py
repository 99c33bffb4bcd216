"""Test-only helper of the underactuated laws: a plain sampled-data loop (the kernel called directly, RK4 with the
input held), to check the loop's runs against."""

from __future__ import annotations

from typing import Any

import numpy as np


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

