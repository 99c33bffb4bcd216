"""The energy-based swing-up of Astrom and Furuta: the kernel against a re-statement of the paper's law for
either orientation of theta, the energy it pumps into the pole from hanging (measured through the loop on two
cart-poles), the cart-centring term, its parameter checks."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from hosmc import _jit
from hosmc.controllers.swing_up import EnergySwingUp, energy_swing_up_step, pendulum_energy
from hosmc.results import Reason
from hosmc.validation import InputError, ParameterError

# Liu's cart-pole (hosmc.pendulum's parameters) with the cart as a coordinate: a uniform pole
MC, M, L, G = 1.0, 0.1, 0.5, 9.8
J = 4.0 / 3.0 * M * L * L


def cart_pole_FG(q, q_dot, sigma=1.0, mc=MC, m=M, l=L, g=G, J=J):  # noqa: ANN001, ANN201, E741
    """``q'' = F + G u`` of a cart with a pole, ``q = (x, theta)``, ``theta = 0`` upright, from the Lagrangian
    (``M(q) q'' = [u + sigma m l sin(theta) theta'^2, m g l sin(theta)]``, ``M = [[mc + m, sigma m l cos],
    [sigma m l cos, J]]``); ``sigma = +1``: a positive ``theta`` tilts the pole towards positive ``x``."""
    c, s = math.cos(q[1]), math.sin(q[1])
    A, B = mc + m, sigma * m * l * c
    det = A * J - B * B
    r1, r2 = sigma * m * l * s * q_dot[1] ** 2, m * g * l * s
    F = np.array([(J * r1 - B * r2) / det, (-B * r1 + A * r2) / det])
    Gm = np.array([[J / det], [-B / det]])
    return F, Gm


def restated(law, q, q_dot, R, sigma):  # noqa: ANN001, ANN201
    """Astrom and Furuta's law as they write it, for the pivot acceleration of a pole whose ``theta``
    points along ``sigma x``: ``a = sat_{n g}(k (E - E0) sigma sgn(theta' cos(theta)))``, plus the PD on the
    cart, then the force that gives this cart acceleration in the model."""
    E = 0.5 * law.J * q_dot[1] ** 2 + law.m * law.g * law.l * math.cos(q[1])
    E0 = law.m * law.g * law.l
    a = law.k * (E - E0) * sigma * np.sign(q_dot[1] * math.cos(q[1]))
    a = min(max(a, -law.n_g * law.g), law.n_g * law.g)
    a += -law.kx * (q[0] - R[0, 0]) - law.kv * (q_dot[0] - R[0, 1])
    F, Gm = cart_pole_FG(q, q_dot, sigma)
    return (a - F[0]) / Gm[0, 0], E - E0


@pytest.fixture(scope="module")
def compiled_step():
    return _jit.njit(energy_swing_up_step)


@pytest.mark.parametrize("sigma", [1.0, -1.0])
@pytest.mark.parametrize("compiled", [False, True])
def test_kernel_is_astrom_furuta_law(sigma, compiled, compiled_step):
    """Either orientation of theta: the kernel (reading the coupling's sign from G_n) is the paper's law."""
    step = compiled_step if compiled else energy_swing_up_step
    law = EnergySwingUp(k=12.0, n_g=0.7, kx=0.8, kv=1.1)
    cp = law.pack()
    rng = np.random.default_rng(7)
    saturated = unsaturated = 0
    for _ in range(200):
        q = np.array([rng.uniform(-1, 1), rng.uniform(-math.pi, math.pi)])
        qd = np.array([rng.uniform(-2, 2), rng.uniform(-8, 8)])
        R = np.zeros((2, 3))
        R[0, :2] = rng.uniform(-0.5, 0.5, 2)
        F, Gm = cart_pole_FG(q, qd, sigma)
        u = np.zeros(1)
        info = np.zeros(4)
        assert step(cp, np.zeros(1), 0.0, 1e-3, q, qd, R, F, Gm, np.zeros(1), u, info) == 0.0
        want, e_err = restated(law, q, qd, R, sigma)
        assert u[0] == pytest.approx(want, rel=1e-12, abs=1e-12)
        assert info[0] == pytest.approx(e_err, rel=1e-12, abs=1e-14)
        assert info[3] == pytest.approx(info[1] + info[2], rel=1e-15, abs=1e-15)
        if abs(info[1]) == law.n_g * law.g:
            saturated += 1
        else:
            unsaturated += 1
    assert saturated > 20 and unsaturated > 20  # both branches of the saturation were exercised


def test_energy_is_the_poles_energy():
    """``E - E0`` is 0 upright at rest, ``-2 m g l`` hanging at rest, and its rate along the free motion of the
    model's pole is what the derivation says: ``d(E - E0)/dt = -sigma m l a theta' cos(theta)``."""
    law = EnergySwingUp()
    assert law.energy(0.0, 0.0) == 0.0
    assert law.energy(math.pi, 0.0) == pytest.approx(-2 * M * G * L, rel=1e-15)
    assert pendulum_energy(0.3, -1.2, M, L, G, J) == law.energy(0.3, -1.2)
    q, qd = np.array([0.0, 0.4]), np.array([0.0, -1.5])
    for sigma in (1.0, -1.0):
        F, Gm = cart_pole_FG(q, qd, sigma)
        u = 2.0
        acc = F + Gm[:, 0] * u
        dE = J * qd[1] * acc[1] - M * G * L * math.sin(q[1]) * qd[1]
        assert dE == pytest.approx(-sigma * M * L * acc[0] * qd[1] * math.cos(q[1]), rel=1e-12)


def _plants():
    """hosmc's cart-pole (``theta`` positive towards ``-x``, a uniform pole, the 2.4 m rail) and the loop tests'
    cart-pole (``theta`` positive towards ``+x``, a point-mass pole, no rail), each with the swing-up of its pole."""
    from hosmc.cart_pole import cart_pole

    sys.path.insert(0, str(Path(__file__).parent))
    from _ua_models import test_cart_pole

    return {"cart_pole": (cart_pole(), EnergySwingUp()),
            "point_mass": (test_cart_pole(), EnergySwingUp(J=M * L * L))}  # fmt: skip


HANGING = ((0.0, math.pi - 0.01), (0.0, 0.0))


@pytest.mark.parametrize("which", ["cart_pole", "point_mass"])
def test_energy_rises_to_upright_from_hanging(which):
    """From hanging (0.01 rad off) the law brings ``E - E0`` from ``-2 m g l`` to within 2 % of it and keeps it
    there, the cart within 1 m; both orientations of theta (measured: 3.2 s and 2.8 s, 0.85 m and 0.72 m)."""
    import hosmc

    plant, law = _plants()[which]
    res = hosmc.simulate(plant, law, x0=HANGING, T=6.0, Ts=2e-3)
    assert res.ok, res.message
    t, e = res.t, res["ctrl.E_err"]
    assert e[0] == pytest.approx(-2 * M * G * L, rel=1e-3)
    band = 0.02 * 2 * M * G * L
    reached = np.flatnonzero(np.abs(e) < band)
    assert reached.size and t[reached[0]] < 4.0, "the energy did not reach E0"
    assert np.all(np.abs(e[reached[0] :]) < band)  # and stays near it
    assert np.abs(res["x"]).max() < 1.0
    # the energy error shrinks all the way: |E - E0| never rises by more than a sample's worth
    assert np.all(np.diff(np.abs(e[: reached[0]])) < 1e-5 * 2 * M * G * L)


def test_without_centring_the_cart_leaves_the_rail():
    """The centring PD is what keeps the cart on hosmc's cart-pole's rail: without it the same swing-up
    drives the cart off it (the run stops, status and time; measured at 1.07 s)."""
    import hosmc

    plant, law = _plants()["cart_pole"]
    assert hosmc.simulate(plant, law, x0=HANGING, T=6.0, Ts=2e-3).ok
    drift = hosmc.simulate(plant, dataclasses.replace(law, kx=0.0, kv=0.0), x0=HANGING, T=6.0, Ts=2e-3)
    assert drift.reason is Reason.LEFT_VALID_REGION and drift.t_fail < 2.0


def test_vanishing_input_gain_gives_non_finite_force(compiled_step):
    u = np.zeros(1)
    compiled_step(EnergySwingUp().pack(), np.zeros(1), 0.0, 1e-3, np.array([0.0, 1.0]), np.array([0.0, 1.0]),
                  np.zeros((2, 3)), np.zeros(2), np.zeros((2, 1)), np.zeros(1), u, np.zeros(4))  # fmt: skip
    assert not math.isfinite(u[0])


@pytest.mark.parametrize(("field", "value"), [("m", 0.0), ("l", -1.0), ("J", 0.0), ("n_g", 0.0), ("k", -1.0),
                                              ("kx", -0.1), ("kv", math.nan), ("g", math.inf)])  # fmt: skip
def test_bad_parameters_are_refused(field, value):
    with pytest.raises(ParameterError, match=field):
        EnergySwingUp(**{field: value})


def test_plant_must_be_a_cart_with_a_pole():
    class P:
        name, n, m = "double", 3, 1

    with pytest.raises(InputError, match="3 axes"):
        EnergySwingUp().check_plant(P())
    P.n = 2
    EnergySwingUp().check_plant(P())


def test_the_energy_is_the_plants_pole_energy():
    """Through the loop on :func:`hosmc.cart_pole.cart_pole`: the energy the law reports is the plant's own
    statement of the pole energy at every sample of a swing-up."""
    import hosmc
    from hosmc.cart_pole import CartPoleParams, cart_pole, pole_energy

    law = EnergySwingUp()
    res = hosmc.simulate(cart_pole(), law, x0=HANGING, T=6.0, Ts=2e-3)
    assert res.ok, res.message
    p = CartPoleParams()
    plant_e = [pole_energy(p, th, w) for th, w in zip(res["theta"], res["theta_dot"], strict=True)]
    np.testing.assert_allclose(res["ctrl.E_err"], plant_e, rtol=1e-12, atol=1e-15)
