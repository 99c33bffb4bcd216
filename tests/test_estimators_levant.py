"""Levant's differentiator: the accuracy orders of its theory, fitted as log-log slopes.

Noise-free, sampled at ``tau``: ``|z_i - f^(i)| ~ tau^(n-i+1)`` (Levant 2003; for the discrete system itself
with the homogeneous step of Livne & Levant 2014). With bounded noise ``eps`` and negligible ``tau``:
``~ eps^((n-i+1)/(n+1))``. Each slope is fitted over at least a decade and printed (``pytest -s``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hosmc.estimators.levant import differentiate
from hosmc.validation import ParameterError


def signal(t: np.ndarray, i: int) -> np.ndarray:
    """``f = sin t + 0.3 sin 1.7 t`` and its ``i``-th derivative."""
    return np.sin(t + i * np.pi / 2) + 0.3 * 1.7**i * np.sin(1.7 * t + i * np.pi / 2)


def lipschitz(n: int) -> float:
    """A bound of ``|f^(n+1)|`` with a factor 2 of margin."""
    return 2.0 * (1.0 + 0.3 * 1.7 ** (n + 1))


def max_errors(f: np.ndarray, t: np.ndarray, tau: float, n: int, disc: str) -> np.ndarray:
    z = differentiate(f, tau, order=n, L=lipschitz(n), discretization=disc)
    late = t > t[-1] / 2  # after the finite-time transient
    return np.array([np.max(np.abs(z[late, i] - signal(t[late], i))) for i in range(n + 1)])


def slopes(xs: np.ndarray, errs: np.ndarray) -> np.ndarray:
    return np.array([np.polyfit(np.log(xs), np.log(errs[:, i]), 1)[0] for i in range(errs.shape[1])])


TAUS = np.logspace(-3.5, -1.5, 5)  # two decades of the sample period


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_homogeneous_step_has_the_sampling_orders_of_the_theory(n):
    # orders 4 and 5 start half a decade higher: their z_0 error L tau^(n+1) would fall below double rounding
    taus = TAUS if n <= 3 else np.logspace(-3.0, -1.5, 5)
    errs = []
    for tau in taus:
        t = np.arange(0.0, 20.0, tau)
        errs.append(max_errors(signal(t, 0), t, tau, n, "homogeneous"))
    got = slopes(taus, np.array(errs))
    want = np.array([n - i + 1 for i in range(n + 1)], dtype=float)
    print(f"order {n}, tau in [{taus[0]:.1e}, {taus[-1]:.1e}]: slopes {np.round(got, 2)}, theory {want}")
    assert np.all(np.abs(got - want) < 0.1), (got, want)


def test_euler_step_loses_the_orders_of_the_middle_derivatives():
    """The reason the homogeneous step is the default: explicit Euler keeps only ``z_0`` and ``z_n``'s orders."""
    n = 3
    errs = []
    for tau in TAUS:
        t = np.arange(0.0, 20.0, tau)
        errs.append(max_errors(signal(t, 0), t, tau, n, "euler"))
    got = slopes(TAUS, np.array(errs))
    print(f"euler, order 3: slopes {np.round(got, 2)}, theory [4, 3, 2, 1]")
    assert abs(got[0] - 4.0) < 0.15 and abs(got[3] - 1.0) < 0.15
    assert got[1] < 1.5  # theory for the homogeneous step: 3


@pytest.mark.parametrize("n", [1, 2, 3])
def test_noise_orders(n):
    tau = 1e-5  # the sampling term L tau^(n-i+1) stays below the noise term over the fitted range
    t = np.arange(0.0, 10.0, tau)
    noise = np.random.default_rng(1).uniform(-1.0, 1.0, len(t))
    epss = np.logspace(-6, -3, 4)
    errs = np.array([max_errors(signal(t, 0) + eps * noise, t, tau, n, "homogeneous") for eps in epss])
    got = slopes(epss, errs)
    want = np.array([(n - i + 1) / (n + 1) for i in range(n + 1)])
    print(f"order {n}, eps in [{epss[0]:.0e}, {epss[-1]:.0e}]: slopes {np.round(got, 3)}, theory {np.round(want, 3)}")
    assert np.all(np.abs(got - want) < 0.1), (got, want)


def test_bad_parameters_name_themselves():
    with pytest.raises(ParameterError, match="'order' must be an integer <= 5"):
        differentiate(np.zeros(3), 1e-3, order=6, L=1.0)
    with pytest.raises(ParameterError, match="'L' must be > 0"):
        differentiate(np.zeros(3), 1e-3, order=2, L=0.0)
    with pytest.raises(ParameterError, match="'discretization' must be one of 'euler', 'homogeneous'"):
        differentiate(np.zeros(3), 1e-3, order=2, L=1.0, discretization="implicit")


def reference_step(z: list[float], f: float, tau: float, L: float, homogeneous: bool) -> list[float]:
    """The recursion of Levant (2003, Eq. 5) in plain Python, powers by ``**``, every right-hand side at t_k."""
    lam = (1.1, 1.5, 2.0, 3.0, 5.0, 8.0)
    n = len(z) - 1
    v, prev = [], f
    for i in range(n + 1):
        m, w = n - i, z[i] - prev
        sgn = (w > 0) - (w < 0)
        if m > 0:
            v.append(-lam[m] * L ** (1 / (m + 1)) * abs(w) ** (m / (m + 1)) * sgn + z[i + 1])
        else:
            v.append(-lam[0] * L * sgn)
        prev = v[-1]
    out = []
    for i in range(n + 1):
        taylor = sum(tau**j / math.factorial(j) * z[i + j] for j in range(2, n - i + 1)) if homogeneous else 0.0
        out.append(z[i] + tau * v[i] + taylor)
    return out


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("disc", ["euler", "homogeneous"])
def test_compiled_step_is_the_recursion(n, disc):
    """The kernel (gains once per run, square roots for the exponents 1/2 and 3/4) against the formula."""
    tau, L = 1e-3, 50.0
    t = np.arange(0.0, 0.2, tau)
    f = signal(t, 0)
    z_ref = [float(f[0])] + [0.0] * n
    rows = []
    for fk in f:
        rows.append(z_ref)
        z_ref = reference_step(z_ref, float(fk), tau, L, disc == "homogeneous")
    got = differentiate(f, tau, order=n, L=L, discretization=disc)
    # a short horizon, before rounding differences of a few ulp can grow through the sign switching
    np.testing.assert_allclose(got, np.array(rows), rtol=1e-11, atol=1e-11)


def test_homogeneity_powers_are_within_two_ulp_of_pow():
    from hosmc.estimators.levant import _hom_pow

    a = np.concatenate([np.logspace(-300, 300, 2001), np.random.default_rng(1).uniform(0, 10, 2000)])
    for m in range(1, 6):
        got = np.array([_hom_pow(x, m) for x in a])
        want = a ** (m / (m + 1.0))
        ulps = np.abs(got - want) / np.spacing(want)
        assert ulps.max() <= 2.0, (m, ulps.max())
