"""The implicit sign and super-twisting steps solve their set-valued one-step equations (random draws)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hosmc.controllers.implicit import implicit_sgn, implicit_super_twisting


def in_Sgn(xi: float, s: float) -> bool:
    """``xi`` belongs to the set-valued sign of ``s``."""
    if s > 0.0:
        return xi == 1.0
    if s < 0.0:
        return xi == -1.0
    return -1.0 <= xi <= 1.0


@pytest.mark.parametrize("seed", range(3))
def test_implicit_sgn_is_the_consistent_selection(seed):
    rng = np.random.default_rng(seed)
    hits_band = 0
    for _ in range(2000):
        tau_K = 10.0 ** rng.uniform(-5, 0)
        a = rng.choice([-1.0, 1.0]) * tau_K * 10.0 ** rng.uniform(-2, 1)
        xi = implicit_sgn(a, tau_K)
        s_next = a - tau_K * xi
        if abs(a) <= tau_K:
            hits_band += 1
            assert abs(s_next) <= 1e-15 * max(1.0, abs(a)), (a, tau_K, xi)  # lands on sigma = 0
        else:
            assert in_Sgn(xi, s_next), (a, tau_K, xi, s_next)
            assert abs(s_next) == pytest.approx(abs(a) - tau_K)  # the explicit law outside the band
    assert 0 < hits_band < 2000  # both branches were exercised


def test_implicit_sgn_without_switching_authority_is_the_sign():
    assert implicit_sgn(0.3, 0.0) == 1.0 and implicit_sgn(-0.3, 0.0) == -1.0 and implicit_sgn(0.0, 0.0) == 0.0


@pytest.mark.parametrize("seed", range(3))
def test_implicit_super_twisting_solves_its_step(seed):
    rng = np.random.default_rng(seed)
    n_zero = 0
    for _ in range(2000):
        tau = 10.0 ** rng.uniform(-5, -1)
        alpha, beta = 10.0 ** rng.uniform(-1, 2), 10.0 ** rng.uniform(-1, 2)
        s = rng.normal() * 10.0 ** rng.uniform(-8, 0)
        v = rng.normal() * 10.0 ** rng.uniform(-4, 1)
        s1, v1, xi = implicit_super_twisting(s, v, tau, alpha, beta)
        # the implicit Euler equations, Brogliato-Polyakov-Efimov (2020)
        scale = abs(s) + tau * abs(v) + tau * tau * beta + 1e-300
        assert s1 == pytest.approx(s + tau * (-alpha * math.sqrt(abs(s1)) * xi + v1), abs=1e-12 * scale)
        assert v1 == pytest.approx(v - tau * beta * xi, abs=1e-12 * (abs(v) + tau * beta))
        assert in_Sgn(xi, s1)
        n_zero += s1 == 0.0
    assert 0 < n_zero < 2000
