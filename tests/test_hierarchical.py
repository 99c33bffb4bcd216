"""The hierarchical sliding-mode laws (aggregated, incremental, combining): the published equations, the
reaching law they impose, their discretisations, OpenSMC's implementation, and the closed loop on the crane."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hosmc._jit import njit
from hosmc.controllers.hierarchical import AggregatedHSMC, CombiningHSMC, IncrementalHSMC
from hosmc.validation import InputError, ParameterError

LAWS = (AggregatedHSMC, IncrementalHSMC, CombiningHSMC)
DT = 1e-4


def sgn(v: float) -> float:
    return 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)


# -- plain-Python re-statements of the published laws (hosmc's sign: e = q - q_d) ---------------------------
def aggregated_ref(p: AggregatedHSMC, q, qd, R, F, G) -> dict:
    e1, e1d, e2, e2d = q[0] - R[0][0], qd[0] - R[0][1], q[1] - R[1][0], qd[1] - R[1][1]
    f1, f2, b1, b2 = F[0], F[1], G[0][0], G[1][0]
    s1 = p.c1 * e1 + e1d
    s2 = p.c2 * e2 + e2d
    S = p.alpha * s1 + s2
    u_eq1 = (R[0][2] - f1 - p.c1 * e1d) / b1
    u_eq2 = (R[1][2] - f2 - p.c2 * e2d) / b2
    u = (p.alpha * b1 * u_eq1 + b2 * u_eq2 - p.kappa * S - p.eta * sgn(S)) / (p.alpha * b1 + b2)
    return {"u": u, "S": S, "s1": s1, "s2": s2, "u_eq1": u_eq1, "u_eq2": u_eq2}


def incremental_ref(p: IncrementalHSMC, q, qd, R, F, G) -> dict:
    e1, e1d, e2, e2d = q[0] - R[0][0], qd[0] - R[0][1], q[1] - R[1][0], qd[1] - R[1][1]
    f1, f2, b1, b2 = F[0], F[1], G[0][0], G[1][0]
    s1 = p.c1 * e1 + e1d
    c2 = abs(p.c2) if e2 * s1 >= 0 else -abs(p.c2)
    s2 = c2 * e2 + s1
    s3 = p.c3 * e2d + s2
    den = b1 + p.c3 * b2
    u_eq = (R[0][2] + p.c3 * R[1][2] - f1 - p.c3 * f2 - c2 * e2d - p.c1 * e1d) / den
    u = u_eq - (p.kappa * s3 + p.eta * sgn(s3)) / den
    return {"u": u, "s3": s3, "s1": s1, "s2": s2, "c2": c2, "u_eq": u_eq}


def combining_ref(p: CombiningHSMC, q, qd, R, F, G) -> dict:
    e1, e1d, e2, e2d = q[0] - R[0][0], qd[0] - R[0][1], q[1] - R[1][0], qd[1] - R[1][1]
    f1, f2, b1, b2 = F[0], F[1], G[0][0], G[1][0]
    c = abs(p.c) if e1 * e2 >= 0 else -abs(p.c)
    z = e1 + c * e2
    zd = e1d + c * e2d
    S = p.alpha * z + zd
    den = b1 + c * b2
    u_eq = (R[0][2] + c * R[1][2] - f1 - c * f2 - p.alpha * zd) / den
    u = u_eq - (p.kappa * S + p.eta * sgn(S)) / den
    return {"u": u, "S": S, "z": z, "z_dot": zd, "c": c, "u_eq": u_eq}


REFS = {AggregatedHSMC: aggregated_ref, IncrementalHSMC: incremental_ref, CombiningHSMC: combining_ref}


def S_dot(law, q, qd, R, F, G, u: float, info: np.ndarray) -> float:
    """The sliding variable's derivative on the nominal model ``q'' = F + G u``, from its definition (the
    switched coefficient held): what the law's ``u`` must make ``-kappa S - eta xi``."""
    e1d, e2d = qd[0] - R[0][1], qd[1] - R[1][1]
    e1dd = F[0] + G[0][0] * u - R[0][2]
    e2dd = F[1] + G[1][0] * u - R[1][2]
    if isinstance(law, AggregatedHSMC):
        return law.alpha * (law.c1 * e1d + e1dd) + law.c2 * e2d + e2dd
    if isinstance(law, IncrementalHSMC):
        c2 = info[3]
        return law.c3 * e2dd + c2 * e2d + law.c1 * e1d + e1dd
    c = info[3]
    return law.alpha * (e1d + c * e2d) + e1dd + c * e2dd


def random_sample(rng: np.random.Generator):
    q = rng.uniform(-1.0, 1.0, 2)
    qd = rng.uniform(-1.0, 1.0, 2)
    R = rng.uniform(-1.0, 1.0, (2, 3))
    F = rng.uniform(-2.0, 2.0, 2)
    G = np.array([[rng.uniform(0.01, 0.1)], [rng.uniform(-0.1, -0.01)]])  # the crane's signs of b1, b2
    return q, qd, R, F, G


def call(kernel, law, q, qd, R, F, G, dt: float = DT) -> tuple[float, np.ndarray]:
    u = np.zeros(1)
    info = np.full(len(law.INFO_NAMES), np.nan)
    ret = kernel(law.pack(), np.zeros(1), 0.0, dt, np.ascontiguousarray(q), np.ascontiguousarray(qd),
                 np.ascontiguousarray(R), np.ascontiguousarray(F), np.ascontiguousarray(G), np.zeros(1), u, info)
    assert ret == 0.0
    return float(u[0]), info


@pytest.fixture(scope="module")
def compiled() -> dict:
    return {cls: njit(cls.ua_kernel) for cls in LAWS}


@pytest.mark.parametrize("cls", LAWS, ids=lambda c: c.NAME)
def test_kernel_is_the_published_law(cls, compiled) -> None:
    rng = np.random.default_rng(7)
    law = cls()
    ref = REFS[cls]
    for _ in range(200):
        sample = random_sample(rng)
        want = ref(law, *sample)
        for kernel in (cls.ua_kernel, compiled[cls]):
            u, info = call(kernel, law, *sample)
            assert u == pytest.approx(want["u"], rel=1e-11, abs=1e-11)
            names = dict(zip(cls.INFO_NAMES, info, strict=True))
            for k, v in want.items():
                if k != "u":
                    assert names[k] == pytest.approx(v, rel=1e-12, abs=1e-12), k


@pytest.mark.parametrize("cls", LAWS, ids=lambda c: c.NAME)
def test_u_imposes_the_reaching_law_on_the_nominal_model(cls) -> None:
    """From the definition of S alone (not the restated u): S' = -kappa S - eta sgn S, tracking references."""
    rng = np.random.default_rng(11)
    law = cls()
    for _ in range(200):
        sample = random_sample(rng)
        u, info = call(cls.ua_kernel, law, *sample)
        S = info[2]
        assert S_dot(law, *sample, u, info) == pytest.approx(-law.kappa * S - law.eta * sgn(S), abs=1e-10)


@pytest.mark.parametrize("cls", LAWS, ids=lambda c: c.NAME)
def test_implicit_prediction_lands_on_the_manifold_inside_the_band(cls) -> None:
    """Implicit: xi = proj((1 - Ts kappa) S / (Ts eta)); inside the band S_k + Ts S' = 0, outside xi = sgn S."""
    rng = np.random.default_rng(3)
    law = cls(discretization="implicit")
    inside = outside = 0
    for _ in range(400):
        q, qd, R, F, G = random_sample(rng)
        scale = float(rng.choice([1.0, 1e-3, 1e-6]))  # errors near the manifold too
        q, qd = R[:, 0] + scale * (q - R[:, 0]), R[:, 1] + scale * (qd - R[:, 1])
        dt = float(rng.choice([1e-4, 1e-2, 0.5]))
        u, info = call(cls.ua_kernel, law, q, qd, R, F, G, dt)
        S, xi = info[2], info[6]
        a = (1.0 - dt * law.kappa) * S
        if abs(a) <= dt * law.eta:
            inside += 1
            assert abs(xi) <= 1.0
            assert S + dt * S_dot(law, q, qd, R, F, G, u, info) == pytest.approx(0.0, abs=1e-9)
        else:
            outside += 1
            assert xi == sgn(a)
            assert S_dot(law, q, qd, R, F, G, u, info) == pytest.approx(-law.kappa * S - law.eta * xi, abs=1e-10)
    assert inside > 10 and outside > 10  # both branches seen


def test_sign_rules_switch_the_coefficients() -> None:
    R = np.zeros((2, 3))
    F = np.zeros(2)
    G = np.array([[0.03], [-0.02]])
    inc = IncrementalHSMC()
    # s1 = c1 e1 + e1' > 0 with e2 > 0: +|c2|; with e2 < 0: -|c2|
    assert call(IncrementalHSMC.ua_kernel, inc, [1.0, 0.1], [0.0, 0.0], R, F, G)[1][3] == 3.6
    assert call(IncrementalHSMC.ua_kernel, inc, [1.0, -0.1], [0.0, 0.0], R, F, G)[1][3] == -3.6
    com = CombiningHSMC()
    assert call(CombiningHSMC.ua_kernel, com, [1.0, 0.1], [0.0, 0.0], R, F, G)[1][3] == 0.242
    assert call(CombiningHSMC.ua_kernel, com, [-1.0, 0.1], [0.0, 0.0], R, F, G)[1][3] == -0.242
    assert call(CombiningHSMC.ua_kernel, com, [0.0, 0.1], [0.0, 0.0], R, F, G)[1][3] == 0.242  # e1 e2 = 0: +|c|


@pytest.mark.parametrize("cls", LAWS, ids=lambda c: c.NAME)
def test_zero_denominator_gives_a_non_finite_input(cls, compiled) -> None:
    law = cls()
    q, qd, R, F = np.array([0.3, 0.2]), np.array([0.1, 0.1]), np.zeros((2, 3)), np.array([0.1, 0.2])
    # den = alpha b1 + b2, b1 + c3 b2, b1 + c b2 (c = +|c| here: e1 e2 > 0): chosen to vanish exactly
    b1 = 0.5
    if cls is AggregatedHSMC:
        b2 = -law.alpha * b1
    elif cls is IncrementalHSMC:
        b2 = -b1 / law.c3
    else:
        b2 = -b1 / law.c
    G = np.array([[b1], [b2]])
    for kernel in (cls.ua_kernel, compiled[cls]):
        u, info = call(kernel, law, q, qd, R, F, G)
        assert info[5] == 0.0
        assert not math.isfinite(u)


@pytest.mark.parametrize(("cls", "name", "value"), [
    (AggregatedHSMC, "c1", 0.0), (AggregatedHSMC, "c2", -1.0), (AggregatedHSMC, "kappa", -0.1),
    (IncrementalHSMC, "c2", -3.6), (IncrementalHSMC, "c3", 0.0), (IncrementalHSMC, "eta", -1.0),
    (CombiningHSMC, "alpha", 0.0), (CombiningHSMC, "c", -0.1), (CombiningHSMC, "discretization", "euler"),
])  # fmt: skip
def test_bad_parameters_are_refused(cls, name, value) -> None:
    with pytest.raises(ParameterError, match=name):
        cls(**{name: value})


@pytest.mark.parametrize("cls", LAWS, ids=lambda c: c.NAME)
def test_check_plant_needs_two_axes_and_one_input(cls) -> None:
    class P:
        name = "p"

        def __init__(self, n: int, m: int) -> None:
            self.n, self.m = n, m

    cls().check_plant(P(2, 1))
    for n, m in ((3, 1), (2, 2), (1, 1)):
        with pytest.raises(InputError, match=f"has {n} axes and {m} input"):
            cls().check_plant(P(n, m))


# -- OpenSMC's Python classes (a peer; not in CI) ----------------------------------------------------------
class _FB:
    """A plant for OpenSMC's HSMC classes: ``get_fb(x) -> (f1, f2, b1, b2)`` (the order they unpack)."""

    def __init__(self, f1: float, f2: float, b1: float, b2: float) -> None:
        self.fb = (f1, f2, b1, b2)

    def get_fb(self, x):  # noqa: ANN001, ANN201
        return self.fb


def _opensmc(cls):  # noqa: ANN001, ANN202
    hsmc = pytest.importorskip("opensmc.controllers.hsmc")
    law = cls()
    if cls is AggregatedHSMC:
        return hsmc.AggregatedHSMC(c1=law.c1, c2=law.c2, alpha=law.alpha, kappa=law.kappa, eta=law.eta, u_max=np.inf)
    if cls is IncrementalHSMC:
        return hsmc.IncrementalHSMC(c1=law.c1, c2=law.c2, c3=law.c3, kappa=law.kappa, eta=law.eta, u_max=np.inf)
    return hsmc.CombiningHSMC(c=law.c, alpha=law.alpha, kappa=law.kappa, eta=law.eta, u_max=np.inf)


@pytest.mark.parametrize("cls", LAWS, ids=lambda c: c.NAME)
def test_against_opensmc_compute(cls) -> None:
    """OpenSMC writes the regulation forms with e = x_ref - x on the state (x, x', theta, theta'): the same u,
    and its sliding variable is -S."""
    peer = _opensmc(cls)
    rng = np.random.default_rng(5)
    law = cls()
    for _ in range(200):
        q, qd, _, F, G = random_sample(rng)
        R = np.zeros((2, 3))
        R[0, 0] = rng.uniform(-3.0, 3.0)  # a constant set point for the trolley, theta_d = 0
        u, info = call(cls.ua_kernel, law, q, qd, R, F, G)
        x = np.array([q[0], qd[0], q[1], qd[1]])
        u_o, info_o = peer.compute(0.0, x, np.array([R[0, 0], 0.0, 0.0, 0.0]), _FB(F[0], F[1], G[0, 0], G[1, 0]))
        assert float(u_o) == pytest.approx(u, rel=1e-10, abs=1e-10)
        assert float(info_o["s"]) == pytest.approx(-info[2], rel=1e-12, abs=1e-12)
        if cls is IncrementalHSMC:
            assert info_o["c2_eff"] == info[3]
        if cls is CombiningHSMC:
            assert info_o["c_eff"] == info[3]


def test_opensmc_falls_back_to_its_default_crane_without_get_fb() -> None:
    """A defect of the peer, the reason the benchmark supplies get_fb: OpenSMC's SinglePendulumCrane has
    get_dynamics_components (f1, b1, f2, b2) but no get_fb, and its HSMC classes then silently use a crane
    with M = 1, m = 0.8, l = 0.305 whatever the plant's parameters."""
    plants = pytest.importorskip("opensmc.plants.crane")
    peer = _opensmc(AggregatedHSMC)
    x = np.array([0.3, 0.2, 0.1, -0.2])
    xref = np.array([2.0, 0.0, 0.0, 0.0])
    big = plants.SinglePendulumCrane(M=37.32, m=5.0, l=1.05)
    small = plants.SinglePendulumCrane()
    f1, b1, f2, b2 = small.get_dynamics_components(x)
    u_big, _ = peer.compute(0.0, x, xref, big)
    u_small, _ = peer.compute(0.0, x, xref, _FB(f1, f2, b1, b2))
    assert not hasattr(big, "get_fb")
    assert u_big == u_small  # the 37 kg crane is controlled with the model of the 1 kg one
    F1, B1, F2, B2 = big.get_dynamics_components(x)
    u_right, _ = peer.compute(0.0, x, xref, _FB(F1, F2, B1, B2))
    assert abs(u_right - u_big) > 1.0


# -- closed loop on the overhead crane (hosmc's loop, hosmc.crane: Qian and Yi's M = 37.32 kg, m = 5 kg, l = 1.05 m)
def crane_run(law, T: float, Ts: float = 1e-4, **kw):  # noqa: ANN001, ANN201
    import hosmc
    from hosmc.crane import overhead_crane

    r = hosmc.simulate(overhead_crane(), law, x0=((0.0, 0.0), (0.0, 0.0)), T=T, Ts=Ts,
                       reference=(hosmc.Signal(offset=2.0), hosmc.Signal()), **kw)  # fmt: skip
    assert r.ok, r.status
    return r


def reaching_law_residual(law, r) -> float:  # noqa: ANN001
    """max |(S_k+1 - S_k) / Ts - (-kappa S_k - eta xi_k)| over the steps in which nothing switched (the
    coefficient, the sign of S) and the force was not clipped: the closed loop's reaching law, which the law's
    u imposes at each sample on the true (= nominal) crane, up to the drift of S' over the held step."""
    S = np.asarray(r[f"ctrl.{type(law).INFO_NAMES[2]}"])
    xi = np.asarray(r["ctrl.xi"])
    Ts = r.t[1] - r.t[0]
    res = (S[1:] - S[:-1]) / Ts + law.kappa * S[:-1] + law.eta * xi[:-1]
    keep = (np.sign(S[1:]) == np.sign(S[:-1])) & (r["u_applied"][:-1, 0] == r["u"][:-1, 0])
    if not isinstance(law, AggregatedHSMC):
        c = np.asarray(r[f"ctrl.{type(law).INFO_NAMES[3]}"])
        keep &= c[1:] == c[:-1]
    assert keep.sum() >= 1000  # enough steps to judge
    return float(np.max(np.abs(res[keep])))


@pytest.mark.parametrize("disc", ["explicit", "implicit"])
def test_aggregated_reaches_its_manifold_and_stays_on_it(disc: str) -> None:
    law = AggregatedHSMC(discretization=disc)
    r = crane_run(law, 10.0)
    S = np.asarray(r["ctrl.S"])
    # the reaching law from S(0) = alpha c1 (0 - 2) gives S = 0 at t_r = ln(1 + kappa S0 / eta) / kappa
    S0 = law.alpha * law.c1 * -2.0
    assert S[0] == pytest.approx(S0)
    t_r = math.log(1.0 + law.kappa * S0 / law.eta) / law.kappa
    reached = r.t[np.argmax(np.abs(S) < 1e-6)]
    assert abs(reached - t_r) < 0.01
    after = np.abs(S[r.t > t_r + 0.1]).max()
    if disc == "explicit":
        assert after < 2.0 * 1e-4 * law.eta  # the sampled sign overshoots S = 0 by about Ts eta a sample
    else:
        assert after < 1e-2 * 1e-4 * law.eta  # no switching: the prediction lands on S = 0
    q = r["q"]
    assert abs(q[-1, 0] - 2.0) < 1e-3  # the trolley at 2 m
    tail = np.abs(q[int(0.8 * len(r.t)):, 1]).max()  # residual swing over the last 20 %
    assert tail < 1e-2 * np.abs(q[:, 1]).max()


@pytest.mark.parametrize("cls", LAWS, ids=lambda c: c.NAME)
def test_closed_loop_obeys_the_reaching_law_to_first_order_in_Ts(cls) -> None:
    """Between switches, (S_k+1 - S_k)/Ts = -kappa S_k - eta xi_k + O(Ts) on the crane: the residual falls
    tenfold with Ts."""
    law = cls()
    res = [reaching_law_residual(law, crane_run(law, 4.0, Ts)) for Ts in (1e-3, 1e-4)]
    assert 5.0 < res[0] / res[1] < 20.0
    assert res[1] < 0.2 * law.eta


@pytest.mark.parametrize(("cls", "gains"), [
    (IncrementalHSMC, {"eta": 0.03}), (CombiningHSMC, {"c": 0.1, "kappa": 0.5, "eta": 0.05}),
])  # fmt: skip
def test_switched_laws_bring_the_trolley_to_2_m(cls, gains) -> None:
    """The gains of OpenSMC's published table (with its 500 N clip): the trolley within 4 cm of 2 m by 15 s (its
    2 % settling criterion), the residual swing measured and below the maximum swing; the switched coefficient
    changes sign again and again (each change is a jump of S: the reason S does not stay on its manifold)."""
    import hosmc

    law = cls(**gains)
    r = crane_run(law, 15.0, actuator=(hosmc.Actuator(u_max=500.0),))
    q = r["q"]
    assert abs(q[-1, 0] - 2.0) < 0.04
    tail = np.abs(q[int(0.8 * len(r.t)):, 1]).max()
    assert 0.0 < tail < np.abs(q[:, 1]).max()
    c = np.asarray(r[f"ctrl.{cls.INFO_NAMES[3]}"])
    assert np.count_nonzero(np.diff(c)) > 10


def test_a_vanishing_denominator_stops_the_run() -> None:
    """alpha = -b2 / b1 at rest makes alpha b1 + b2 = 0 at the first sample: u is NaN and the loop stops there
    as a non-finite control (OpenSMC's aggregated law would divide by zero too; its combining law clamps)."""
    import hosmc
    from hosmc.crane import overhead_crane
    from hosmc.results import Reason

    plant = overhead_crane()
    _, G = plant.evaluate(0.0, [0.0, 0.0], [0.0, 0.0])
    law = AggregatedHSMC(alpha=float(-G[1, 0] / G[0, 0]))
    assert law.alpha * G[0, 0] + G[1, 0] == 0.0
    r = hosmc.simulate(plant, law, x0=((0.0, 0.0), (0.0, 0.0)), T=1.0, Ts=1e-4,
                       reference=(hosmc.Signal(offset=2.0), hosmc.Signal()))  # fmt: skip
    assert not r.ok
    assert r.reason == Reason.NON_FINITE_CONTROL
    assert r.t[-1] == 0.0
