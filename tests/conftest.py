"""Shared fixtures of the core tests: a user-defined linear plant on which the control can be made exactly zero."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

import hosmc


@dataclass(frozen=True)
class OscParams:
    """``x'' = -w2 x + A sin(Om t) + b (u + d_u) + rho``."""

    w2: float = 4.0
    A: float = 0.0
    Om: float = 3.0
    b: float = 1.0


def osc_F(t, x, xd, p):
    return -p.w2 * x + p.A * math.sin(p.Om * t)


def osc_G(t, x, xd, p):
    return p.b


def make_oscillator(**true_params: float) -> hosmc.Plant:
    """An oscillator whose nominal model has ``F_n = 0`` (w2 = A = 0), so ``SMC(lam=0, K=0, k_s=0)`` gives u = 0."""
    params = OscParams(**true_params)
    nominal = OscParams(w2=0.0, A=0.0, Om=params.Om, b=params.b)
    return hosmc.Plant("oscillator", osc_F, osc_G, params, nominal=nominal)


@pytest.fixture(scope="session")
def oscillator():
    """Factory ``oscillator(**true_params) -> Plant`` (see :func:`make_oscillator`)."""
    return make_oscillator


@pytest.fixture(scope="session")
def zero_control():
    """SMC that outputs exactly 0 on the oscillator: u = (x_d'' - F_n - lam e' - K sgn s - k_s s)/G_n, all terms 0."""
    return hosmc.SMC(lam=0.0, K=0.0, k_s=0.0)
