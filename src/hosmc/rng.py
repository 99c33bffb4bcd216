"""A small counter-free random stream for the kernels: L'Ecuyer's MRG32k3a with Box-Muller normals.

Written with 64-bit integer arithmetic whose products stay below 2^53, so the compiled and the plain-Python
paths produce the same bits, and every run of a batch owns an independent, seeded stream (no global
state, no dependence on threads).

References
----------
P. L'Ecuyer, "Good parameters and implementations for combined multiple recursive random number
generators", Operations Research 47(1), 1999.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ._jit import njit

__all__ = ["seed_state", "uniform", "normal"]

_M1 = 4294967087
_M2 = 4294944443
_A12 = 1403580
_A13N = 810728
_A21 = 527612
_A23N = 1370589


def seed_state(seed: int) -> np.ndarray:
    """Six-word MRG32k3a state from an integer seed (through NumPy's SeedSequence); a new array every call."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return np.array(_seeded(int(seed)), dtype=np.int64)


@functools.lru_cache(maxsize=1024)
def _seeded(seed: int) -> tuple[int, ...]:
    # a pure function of the seed, and SeedSequence costs ~10 us: a single run asks for it twice (validation,
    # packing) and a study of short runs once per run, mostly with few distinct seeds
    raw = np.random.SeedSequence(seed).generate_state(6, dtype=np.uint32).astype(np.int64)
    st = np.empty(6, dtype=np.int64)
    st[:3] = raw[:3] % _M1
    st[3:] = raw[3:] % _M2
    if not st[:3].any():
        st[0] = 1
    if not st[3:].any():
        st[3] = 1
    return tuple(int(v) for v in st)


@njit
def uniform(st: np.ndarray) -> float:
    """Next uniform variate in (0, 1); advances ``st`` in place."""
    p1 = (_A12 * st[1] - _A13N * st[0]) % _M1
    st[0] = st[1]
    st[1] = st[2]
    st[2] = p1
    p2 = (_A21 * st[5] - _A23N * st[3]) % _M2
    st[3] = st[4]
    st[4] = st[5]
    st[5] = p2
    z = (p1 - p2) % _M1
    return (z + 1.0) / (_M1 + 1.0)


@njit
def normal(st: np.ndarray) -> float:
    """Next standard normal variate (Box-Muller, one value per two uniforms)."""
    u1 = uniform(st)
    u2 = uniform(st)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
