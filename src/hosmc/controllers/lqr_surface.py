"""A linear sliding surface designed by LQR on the linearisation, with a super-twisting or first-order reaching law.

For an underactuated plant ``q'' = F(q, q') + G(q, q') u`` (``n`` degrees of freedom, one input) and the error
``x = (e, e')``, ``e = q - q_d`` (hosmc's sign), the law keeps the scalar sliding variable

    s = c^T x = sum_i (c_i e_i + d_i e_i')

at zero. The coefficients come from the linear-quadratic regulator of the linearisation at an equilibrium
``(q*, 0)`` with ``u* = 0`` (:func:`lqr_design`):

    A = [[0, I], [dF/dq, dF/dq']],   B = [[0], [G(q*, 0)]],
    A^T P + P A - P B R^-1 B^T P + Q = 0,   K = R^-1 B^T P,   c = K^T.

The surface is the hyperplane of the LQR gain, ``s = K x = B^T P x / R`` (for one input the planes ``K x`` and
``B^T P x`` coincide). Why this one (derived here, not quoted): on ``s = 0`` the equivalent-control motion is
``x' = (I - B (K B)^-1 K) A x`` (Edwards and Spurgeon, 1998, ch. 4) and, with ``V = x^T P x``,
``V' = x^T (P A + A^T P) x = R s^2 - x^T Q x = -x^T Q x`` (``x^T P B = R s = 0`` on the surface): the
motion on the surface is asymptotically stable for every ``Q > 0``, without a second design, and
``c^T [0; G] = K B = B^T P B / R > 0``, so the input always enters ``s'`` at the equilibrium. (Utkin and Young's
optimal surface, which minimises ``int x^T Q x`` over the sliding motion itself, needs the regular form and a
reduced Riccati equation; it is not what is built here.) :func:`lqr_design` returns both pole sets (of
``A - B K`` and of the motion on the surface), which the tests check.

With the nominal model ``e_i'' = F_n,i + G_n,i u - q_d,i''`` the sliding variable obeys ``s' = a + b u``:

    a = sum_i (c_i e_i' + d_i (F_n,i - q_d,i'')),   b = sum_i d_i G_n,i = c^T [0; G_n],

and the control is ``u = (nu - a) / b``: the equivalent control ``-a / b`` plus the reaching term ``nu / b``.
``F_n`` and ``G_n`` are the nonlinear nominal model at the measured state, so ``s' = nu`` holds exactly
for the nominal plant everywhere; only the stability of the motion on ``s = 0`` is local (a linear
design). The reaching term is one of the scalar laws, run on the virtual relative-degree-one channel whose
"velocity" is ``s`` (``x = 0``, ``x' = s``, ``lam = 0``, drift ``a``, input gain ``b``), so that the very same
kernel, explicit or implicit, acts:

* ``reaching = "super_twisting"`` (:func:`hosmc.controllers.super_twisting.super_twisting_step`):
  ``nu = -alpha |s|^(1/2) sgn(s) + v``, ``v' = -beta sgn(s)``; implicit: Brogliato, Polyakov and Efimov (2020);
* ``reaching = "smc"`` (:func:`hosmc.controllers.smc.smc_step`): ``nu = -K sw(s) - k_s s`` with ``sw`` the
  signum or ``sat(s / phi)``; implicit: Acary and Brogliato (2010).

``b`` divides the control: where it vanishes (far from the equilibrium, e.g. a pole at 90 degrees) the
control is non-finite and the loop stops the run (status, time and state); nothing clips it silently.

Parameter layout: one law for plants with ``n <= 3`` (the cart-pole, the crane, the double pendulum on a
cart): the fixed fields ``c1, c2, c3`` (coefficients of ``e_1..e_3``) and ``d1, d2, d3`` (of ``e_1'..e_3'``),
those of absent axes 0 (:meth:`LQRSurfaceSMC.check_plant` refuses a non-zero one).

References
----------
C. Edwards, S. K. Spurgeon, *Sliding Mode Control: Theory and Applications*, Taylor & Francis, 1998, ch. 4
(hyperplane design, the equivalent-control motion). K. D. Young, V. I. Utkin, U. Ozguner, "A control engineer's
guide to sliding mode control", IEEE Trans. Control Systems Technology 7(3), 328-342, 1999 (LQ design of
sliding surfaces). V. I. Utkin, K. D. Young, "Methods for constructing discontinuity planes in
multidimensional variable structure systems", Automation and Remote Control 39(10), 1466-1470, 1978.
B. D. O. Anderson, J. B. Moore, *Optimal Control: Linear Quadratic Methods*, Prentice Hall, 1990 (the CARE).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .. import _jit
from ..validation import InputError, ParameterError, check_number
from .base import DISCRETIZATION, SWITCHING, fields_view
from .smc import SMC, smc_step
from .super_twisting import SuperTwisting, super_twisting_step
from .underactuated import UnderactuatedLaw, field_index, register_underactuated

__all__ = ["LQRSurfaceSMC", "LQRDesign", "REACHING", "MAX_DOF", "DESIGN_KEYS", "lqr_design", "lqr_surface",
           "lqr_smc_step", "lqr_weights", "linearize", "design_fields", "surface_fields", "uncontrollable_modes"]

#: Reaching laws of the surface, as kernel numbers.
REACHING = {"super_twisting": 0.0, "smc": 1.0}
#: Largest number of degrees of freedom the fixed coefficient fields cover.
MAX_DOF = 3


# the reaching laws' kernels, inlined into this one (as the loop's counted step inlines a scalar kernel)
_st_step = _jit.njit(super_twisting_step, cache=False, inline="always") if _jit.JIT_ENABLED else super_twisting_step
_smc_step = _jit.njit(smc_step, cache=False, inline="always") if _jit.JIT_ENABLED else smc_step
_ST_VIEW = fields_view(SuperTwisting)
_SMC_VIEW = fields_view(SMC)


def lqr_smc_step(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info):  # noqa: ANN001, ANN201
    """One sample of the LQR-surface law (:class:`LQRSurfaceSMC`, module docstring): ``s = sum c_i e_i + d_i e_i'``,
    ``s' = a + b u``, ``u = (nu - a) / b`` with ``nu`` the reaching law's, run as the scalar kernel on the
    virtual channel ``(x, x') = (0, s)``."""
    n = q.shape[0]
    s = 0.0
    a = 0.0
    b = 0.0
    for i in range(n):
        c = cp[_C1 + i]
        d = cp[_D1 + i]
        e = q[i] - R[i, 0]
        e_d = q_dot[i] - R[i, 1]
        s += c * e + d * e_d
        a += c * e_d + d * (F_n[i] - R[i, 2])
        b += d * G_n[i, 0]
    if cp[_REACHING] == 0.0:
        view = _ST_VIEW(0.0, cp[_ALPHA], cp[_BETA], cp[_V0], cp[_DISC])
        # info in super-twisting's own order: s, v, u_eq, u_s, mu_hat
        u[0] = _st_step(view, state, t, dt, 0.0, s, 0.0, 0.0, 0.0, a, b, u_prev[0], info)
    else:
        view = _SMC_VIEW(0.0, cp[_K], cp[_K_S], cp[_PHI], cp[_SWITCHING], cp[_DISC])
        u[0] = _smc_step(view, state, t, dt, 0.0, s, 0.0, 0.0, 0.0, a, b, u_prev[0], info)
        # SMC writes (s, u_eq, u_s): moved into the law's order; no integral, no estimate
        u_eq = info[1]
        info[3] = info[2]
        info[2] = u_eq
        info[1] = 0.0
        info[4] = 0.0
    info[5] = b
    return 0.0


@register_underactuated
@dataclass(frozen=True)
class LQRSurfaceSMC(UnderactuatedLaw):
    """Parameters of the LQR-surface sliding-mode law (module docstring); :func:`lqr_surface` designs them.

    Attributes
    ----------
    c1, c2, c3 : float
        Coefficients of the position errors ``e_1, e_2, e_3`` in ``s`` [s-units per q-unit]; 0 for an axis the
        plant does not have. From the design: ``c_i = K_i``. No defaults: a surface is designed for a plant.
    d1, d2, d3 : float
        Coefficients of the velocity errors ``e_1', e_2', e_3'`` [s-units per q-unit/s]; ``d_i = K_(n+i)``.
    reaching : {"super_twisting", "smc"}
        Reaching law on ``s``. Default ``"super_twisting"``.
    alpha, beta : float
        Super-twisting gains [s-units^(1/2)/s, s-units/s^2]: ``alpha = 1.5 sqrt(L)``, ``beta = 1.1 L`` for
        ``|mu'| <= L`` with ``mu`` the perturbation of ``s'``. Default ``L = 5`` (GUESS, as the scalar law's).
    v0 : float
        Initial integral state of super-twisting [s-units/s]. Default 0.
    K, k_s : float
        Switching gain [s-units/s] and proportional gain [1/s] of ``reaching = "smc"``. Default 5, 0 (GUESS).
    phi : float
        Boundary-layer half-width of ``switching = "sat"`` [s-units]. Default 0.05.
    switching : {"sign", "sat"}
        Switching function of ``reaching = "smc"``. Default ``"sign"``.
    discretization : {"explicit", "implicit"}
        Sampling of the reaching law's sign (as the scalar laws): explicit ``sgn(s_k)`` or the implicit
        selection (``docs/implicit.md``).
    """

    NAME: ClassVar[str] = "lqr_smc"
    LABEL: ClassVar[str] = "LQR-surface SMC"
    DESCRIPTION: ClassVar[str] = "sliding mode on the LQR-gain surface s = K x of the linearisation (m = 1, n <= 3)"
    #: super-twisting's state (unused by ``reaching = "smc"``)
    STATE_NAMES: ClassVar[tuple[str, ...]] = ("v", "s_prev", "c_prev", "primed")
    #: ``s``; the super-twisting integral ``v``; ``-a / b``; ``nu / b``; super-twisting's estimate (0 here);
    #: ``b = c^T [0; G_n]``, the input gain of ``s'``
    INFO_NAMES: ClassVar[tuple[str, ...]] = ("s", "v", "u_eq", "u_s", "mu_hat", "b")
    OPTIONS: ClassVar[dict[str, dict]] = {
        "reaching": REACHING, "switching": SWITCHING, "discretization": DISCRETIZATION,
    }  # fmt: skip
    ua_kernel = staticmethod(lqr_smc_step)
    #: the keys of a scenario file's table that design c1..d3 on the scenario's plant (:meth:`design_fields`)
    DESIGN_KEYS: ClassVar[tuple[str, ...]] = ("lqr_Q", "lqr_R", "lqr_q_eq")

    c1: float
    c2: float
    c3: float
    d1: float
    d2: float
    d3: float
    reaching: str = "super_twisting"
    alpha: float = 1.5 * math.sqrt(5.0)
    beta: float = 5.5
    v0: float = 0.0
    K: float = 5.0
    k_s: float = 0.0
    phi: float = 0.05
    switching: str = "sign"
    discretization: str = "explicit"

    def _validate(self) -> None:
        for n in ("alpha", "beta", "K", "k_s"):
            self._require(n, getattr(self, n) >= 0.0, ">= 0")
        self._require("phi", self.phi > 0.0, "> 0")
        self._require(
            "discretization", self.discretization == "explicit" or self.switching == "sign",
            "be 'explicit' with switching = 'sat' (the implicit law discretises the sign)",
        )  # fmt: skip

    @property
    def coefficients(self) -> np.ndarray:
        """``c = (c1, c2, c3, d1, d2, d3)``: position then velocity coefficients of the three axes."""
        return np.array([self.c1, self.c2, self.c3, self.d1, self.d2, self.d3])

    def surface(self, n: int) -> np.ndarray:
        """``c^T`` for a plant with ``n`` axes: ``(c_1..c_n, d_1..d_n)``, so that ``s = c^T (e, e')``."""
        c = self.coefficients
        return np.concatenate([c[:n], c[MAX_DOF:MAX_DOF + n]])

    def check_plant(self, plant: Any) -> None:
        """Raise :class:`~hosmc.validation.InputError` unless ``plant`` has one input, at most three axes, no
        coefficient on an axis it lacks, and a velocity coefficient (without one ``u`` does not enter ``s'``)."""
        n, m = int(plant.n), int(plant.m)
        if m != 1 or not 1 <= n <= MAX_DOF:
            raise InputError(f"{self.LABEL} is written for a plant with 1 to {MAX_DOF} axes and one input; plant "
                             f"'{plant.name}' has {n} axes and {m} input{'s' if m > 1 else ''}")  # fmt: skip
        for i in range(n, MAX_DOF):
            for name in (f"c{i + 1}", f"d{i + 1}"):
                if getattr(self, name) != 0.0:
                    raise ParameterError(self.LABEL, name, f"be 0 (the plant has {n} axes)", getattr(self, name))
        if not any(getattr(self, f"d{i + 1}") != 0.0 for i in range(n)):
            raise InputError(f"{self.LABEL}: every velocity coefficient d1..d{n} is 0, so the input does not "
                             "enter s' (design the surface with lqr_surface)")  # fmt: skip

    @staticmethod
    def design_fields(plant: Any, given: dict[str, Any]) -> dict[str, float]:
        """The fields c1..d3 a scenario file's ``lqr_Q``, ``lqr_R`` (``lqr_q_eq``) design (:func:`design_fields`)."""
        return design_fields(plant, given)

    def initial_state(self) -> np.ndarray:
        """``[v, s_prev, c_prev, primed]`` at ``t0`` (super-twisting's; no previous sample yet)."""
        return np.array([self.v0, 0.0, 0.0, 0.0])


_C1 = field_index(LQRSurfaceSMC, "c1")
_D1 = field_index(LQRSurfaceSMC, "d1")
_REACHING = field_index(LQRSurfaceSMC, "reaching")
_ALPHA = field_index(LQRSurfaceSMC, "alpha")
_BETA = field_index(LQRSurfaceSMC, "beta")
_V0 = field_index(LQRSurfaceSMC, "v0")
_K = field_index(LQRSurfaceSMC, "K")
_K_S = field_index(LQRSurfaceSMC, "k_s")
_PHI = field_index(LQRSurfaceSMC, "phi")
_SWITCHING = field_index(LQRSurfaceSMC, "switching")
_DISC = field_index(LQRSurfaceSMC, "discretization")
assert _D1 == _C1 + MAX_DOF  # the kernel reads c_i at _C1 + i and d_i at _D1 + i  # noqa: S101


# -- design ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LQRDesign:
    """The LQR design of a sliding surface (:func:`lqr_design`).

    Attributes
    ----------
    q_eq : ndarray (n,)
        The equilibrium ``q*`` [q-units] (``q' = 0``, ``u = 0``).
    A, B : ndarray (2n, 2n), (2n, 1)
        The linearisation of ``x' = (e', F + G u)`` at ``(q*, 0)``.
    Q, R : ndarray (2n, 2n), float
        The LQR weights.
    P : ndarray (2n, 2n)
        The stabilising solution of the CARE ``A^T P + P A - P B R^-1 B^T P + Q = 0``.
    K : ndarray (2n,)
        The LQR gain ``R^-1 B^T P`` (``u = -K x`` is the LQR); the surface is ``s = K x``.
    closed_loop_poles : ndarray (2n,)
        Eigenvalues of ``A - B K`` [1/s].
    sliding_poles : ndarray (2n - 1,)
        Eigenvalues of the equivalent-control motion on ``s = 0``,
        ``x' = (I - B (K B)^-1 K) A x`` restricted to the null space of ``K`` [1/s].
    """

    q_eq: np.ndarray
    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: float
    P: np.ndarray
    K: np.ndarray
    closed_loop_poles: np.ndarray
    sliding_poles: np.ndarray


def linearize(plant: Any, q_eq: Any = None, *, step: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of the nominal model at the equilibrium ``(q*, 0)`` by central differences.

    ``A = [[0, I], [dF/dq, dF/dq']]`` with the derivatives of the nominal drift ``F_n`` taken by central
    differences of step ``h_j = step * max(1, |q*_j|)`` (error ``O(h^2)``); ``B = [[0], [G_n(q*, 0)]]``. The
    term ``(dG/dx) u*`` vanishes since ``u* = 0``.

    Parameters
    ----------
    plant : VectorPlant
        The plant (its nominal parameters are used), ``m = 1``.
    q_eq : array_like (n,), optional
        The equilibrium [q-units]; default 0. It must be one with ``u = 0``: ``F_n(q*, 0) = 0``.
    step : float
        Relative difference step [-]. Default 1e-6.

    Raises
    ------
    InputError
        When ``q_eq`` has the wrong length or is not an equilibrium (``|F_n(q*, 0)| > 1e-9`` in any axis).
    """
    n = int(plant.n)
    q0 = _q_eq(plant, q_eq)
    zero = np.zeros(n)
    F0, G0 = plant.evaluate(0.0, q0, zero, nominal=True)
    if not np.all(np.abs(F0) <= 1e-9):
        raise InputError(f"lqr_surface: q_eq = {q0.tolist()} is not an equilibrium of '{plant.name}' with u = 0 "
                         f"(F_n = {F0.tolist()})")  # fmt: skip
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    for j in range(2 * n):
        h = step * max(1.0, abs(q0[j])) if j < n else step
        dq = np.zeros(2 * n)
        dq[j] = h
        Fp, _ = plant.evaluate(0.0, q0 + dq[:n], dq[n:], nominal=True)
        Fm, _ = plant.evaluate(0.0, q0 - dq[:n], -dq[n:], nominal=True)
        A[n:, j] = (Fp - Fm) / (2.0 * h)
    B = np.zeros((2 * n, 1))
    B[n:, 0] = G0[:, 0]
    return A, B


def _q_eq(plant: Any, q_eq: Any) -> np.ndarray:
    n = int(plant.n)
    q0 = np.zeros(n) if q_eq is None else np.asarray(q_eq, dtype=np.float64).reshape(-1)
    if q0.shape != (n,) or not np.all(np.isfinite(q0)):
        raise InputError(f"lqr_surface: q_eq must be {n} finite numbers (one per axis of '{plant.name}'), got {q_eq!r}")
    return q0


def _solve_care(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: float) -> np.ndarray:
    try:
        from scipy.linalg import solve_continuous_are  # SciPy (extras cli, stats): needed at design time only
    except ImportError as err:
        raise ModuleNotFoundError("lqr_surface solves the Riccati equation with SciPy, which is not installed: "
                                  "pip install 'hosmc[stats]'", name="scipy") from err  # fmt: skip
    try:
        P = solve_continuous_are(A, B, Q, np.array([[R]]))
    except (np.linalg.LinAlgError, ValueError) as err:
        raise InputError(f"lqr_surface: the Riccati equation has no stabilising solution ({err}); is (A, B) "
                         "stabilisable and (A, Q) detectable at q_eq?") from None  # fmt: skip
    return 0.5 * (P + P.T)


def lqr_design(
    plant: Any, Q: Any = None, R: float = 1.0, q_eq: Any = None, *, A: Any = None, B: Any = None,
) -> LQRDesign:  # fmt: skip
    """The LQR design of the surface ``s = K x`` at ``(q*, 0)`` (module docstring).

    Parameters
    ----------
    plant : VectorPlant
        The plant (nominal model), one input.
    Q : array_like (2n, 2n) or (2n,), optional
        State weight, symmetric positive semi-definite (a vector: its diagonal); default the identity.
        ``Q > 0`` makes the motion on the surface asymptotically stable (module docstring).
    R : float
        Input weight, > 0. Default 1.
    q_eq : array_like (n,), optional
        The equilibrium [q-units], default 0 (the cart-pole upright, the crane at rest).
    A, B : array_like, optional
        The linearisation, given analytically; default: :func:`linearize` (central differences).

    Returns
    -------
    LQRDesign

    Raises
    ------
    InputError
        Bad weights, a plant without one input, no stabilising CARE solution, or a gain whose closed loop
        ``A - B K`` or surface motion is not Hurwitz (not expected for ``Q > 0``; checked, not assumed).
    """
    n, m = int(plant.n), int(plant.m)
    if m != 1:
        raise InputError(f"lqr_surface: the plant '{plant.name}' must have one input (m = 1), got m = {m}")
    q0 = _q_eq(plant, q_eq)
    if A is None and B is None:
        A, B = linearize(plant, q0)
    elif A is None or B is None:
        raise InputError("lqr_surface: give both A and B (the analytic linearisation) or neither")
    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64).reshape(-1, 1)
    if A.shape != (2 * n, 2 * n) or B.shape != (2 * n, 1) or not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise InputError(f"lqr_surface: A must be {2 * n} x {2 * n} and B {2 * n} x 1 finite numbers, got shapes "
                         f"{A.shape}, {B.shape}")  # fmt: skip
    Qm, R = lqr_weights(n, Q, R)
    P = _solve_care(A, B, Qm, R)
    K = (B.T @ P).reshape(-1) / R
    closed = np.linalg.eigvals(A - B @ K.reshape(1, -1))
    sliding = sliding_poles(A, B, K)
    if not (np.all(closed.real < 0.0) and np.all(sliding.real < 0.0)):
        raise InputError(f"lqr_surface: the design is not stable (poles of A - B K {closed}, on the surface "
                         f"{sliding}); choose Q > 0")  # fmt: skip
    return LQRDesign(q0, A, B, Qm, R, P, K, closed, sliding)


def lqr_weights(n: int, Q: Any, R: Any, names: tuple[str, str] = ("Q", "R")) -> tuple[np.ndarray, float]:
    """The LQR weights of a plant with ``n`` axes, checked: ``Q`` a symmetric positive semi-definite
    ``2n x 2n`` matrix (a vector: its diagonal; None: the identity), ``R > 0``.

    Raises :class:`~hosmc.validation.ParameterError` naming ``names[0]`` or ``names[1]`` (a scenario file's keys
    are ``lqr_Q``, ``lqr_R``)."""
    qn, rn = names
    try:
        Qm = np.eye(2 * n) if Q is None else np.asarray(Q, dtype=np.float64)
    except (TypeError, ValueError):
        Qm = np.full((0,), np.nan)  # not an array of numbers (ragged rows, text): refused below
    if Qm.ndim == 1 and Qm.shape[0] == 2 * n:
        Qm = np.diag(Qm)
    if Qm.shape != (2 * n, 2 * n) or not np.all(np.isfinite(Qm)) or not np.allclose(Qm, Qm.T):
        raise ParameterError("lqr_surface", qn, f"be a symmetric {2 * n} x {2 * n} matrix of finite numbers or its "
                             f"diagonal ({2 * n} numbers: the plant has {n} axes)", Q)  # fmt: skip
    lo = float(np.min(np.linalg.eigvalsh(Qm)))
    if lo < -1e-12 * max(1.0, float(np.max(np.abs(Qm)))):
        raise ParameterError("lqr_surface", qn, f"be positive semi-definite (its smallest eigenvalue is {lo:.6g})", Q)
    if isinstance(R, bool) or not isinstance(R, (int, float, np.floating, np.integer)):
        raise ParameterError("lqr_surface", rn, "be a number > 0", R)
    return Qm, check_number("lqr_surface", rn, float(R), lo=0.0, lo_open=True)


def uncontrollable_modes(A: np.ndarray, B: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """The eigenvalues ``lam`` of ``A`` with ``Re lam >= 0`` that ``B`` does not reach (the PBH test: the rank of
    ``[A - lam I, B]`` below ``2n``); empty when ``(A, B)`` is stabilisable."""
    k = A.shape[0]
    bad = []
    for lam in np.linalg.eigvals(A):
        if lam.real < -tol:
            continue
        sv = np.linalg.svd(np.hstack([A - lam * np.eye(k), B]), compute_uv=False)
        if sv[-1] <= tol * max(1.0, float(sv[0])):
            bad.append(lam)
    return np.array(bad)


def sliding_poles(A: np.ndarray, B: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Eigenvalues of the equivalent-control motion on ``c^T x = 0``: ``(I - B (c^T B)^-1 c^T) A`` restricted to
    the null space of ``c^T`` (an orthonormal basis from the SVD) [1/s]."""
    c = np.asarray(c, dtype=np.float64).reshape(1, -1)
    proj = np.eye(A.shape[0]) - B @ c / float((c @ B)[0, 0])
    _, _, vt = np.linalg.svd(c)
    N = vt[1:].T  # orthonormal basis of {x : c x = 0}
    return np.linalg.eigvals(N.T @ proj @ A @ N)


def lqr_surface(
    plant: Any, Q: Any = None, R: float = 1.0, q_eq: Any = None, reaching: str = "super_twisting", *,
    A: Any = None, B: Any = None, **gains: Any,
) -> LQRSurfaceSMC:  # fmt: skip
    """The LQR-surface law designed for ``plant``: ``c = K`` of :func:`lqr_design`, and the reaching law.

    Parameters
    ----------
    plant : VectorPlant
        The plant (nominal model), one input, at most three axes.
    Q, R, q_eq, A, B
        As for :func:`lqr_design`.
    reaching : {"super_twisting", "smc"}
        The reaching law.
    **gains
        Other fields of :class:`LQRSurfaceSMC` (``alpha``, ``beta``, ``K``, ``discretization``, ...).

    Returns
    -------
    LQRSurfaceSMC
        Plain numbers only: running it needs no SciPy.

    Examples
    --------
    >>> law = lqr_surface(plant, Q=[10, 100, 1, 1], R=0.1, reaching="smc", K=2.0)  # doctest: +SKIP
    """
    n = int(plant.n)
    if n > MAX_DOF:
        raise InputError(f"lqr_surface: the law covers plants with up to {MAX_DOF} axes, '{plant.name}' has {n}")
    taken = {f"c{i + 1}" for i in range(MAX_DOF)} | {f"d{i + 1}" for i in range(MAX_DOF)}
    bad = sorted(taken & set(gains))
    if bad:
        raise InputError(f"lqr_surface: {', '.join(bad)} come from the design; give Q and R instead")
    coeffs = surface_fields(lqr_design(plant, Q, R, q_eq, A=A, B=B).K, n)
    law = LQRSurfaceSMC(reaching=reaching, **coeffs, **gains)
    law.check_plant(plant)
    return law


def surface_fields(K: np.ndarray, n: int) -> dict[str, float]:
    """The fields ``c1..c3, d1..d3`` of the surface ``s = K x`` of a plant with ``n`` axes (0 on absent axes)."""
    coeffs = {f"c{i + 1}": float(K[i]) if i < n else 0.0 for i in range(MAX_DOF)}
    return coeffs | {f"d{i + 1}": float(K[n + i]) if i < n else 0.0 for i in range(MAX_DOF)}


#: The keys of a scenario file's controller table that design the surface instead of giving c1..d3
#: (:func:`design_fields`): the weights and, optionally, the equilibrium.
DESIGN_KEYS = LQRSurfaceSMC.DESIGN_KEYS


def design_fields(plant: Any, given: dict[str, Any]) -> dict[str, float]:
    """The coefficient fields of the LQR design that a scenario file's ``lqr_Q``, ``lqr_R`` (and ``lqr_q_eq``)
    state for ``plant``: :func:`lqr_design`'s ``K`` as :func:`lqr_surface` sets it.

    Raises :class:`~hosmc.validation.ParameterError` naming the key (``lqr_Q``: not a symmetric ``2n x 2n``
    matrix or its diagonal, not positive semi-definite, or ``(A, Q)`` not detectable; ``lqr_R``: not > 0;
    ``lqr_q_eq``: not ``n`` numbers or not an equilibrium), or naming ``plant`` (its linearisation is not
    stabilisable: the uncontrollable modes in the problem)."""
    n = int(plant.n)
    if "lqr_Q" not in given or "lqr_R" not in given:
        missing = "lqr_R" if "lqr_Q" in given else "lqr_Q"
        raise ParameterError("lqr_surface", missing, "be given with " + ("lqr_Q" if missing == "lqr_R" else "lqr_R")
                             + " (the LQR weights design the surface together)")  # fmt: skip
    if int(plant.m) != 1 or not 1 <= n <= MAX_DOF:
        raise ParameterError("lqr_surface", "plant", f"have one input and 1 to {MAX_DOF} axes for an LQR surface, "
                             f"it has {n} axes and {plant.m} inputs", plant.name)  # fmt: skip
    Qm, R = lqr_weights(n, given["lqr_Q"], given["lqr_R"], ("lqr_Q", "lqr_R"))
    q_eq = given.get("lqr_q_eq")
    try:
        q0 = _q_eq(plant, q_eq)
        A, B = linearize(plant, q0)
    except InputError as err:
        raise ParameterError("lqr_surface", "lqr_q_eq", f"be an equilibrium of the plant ({err})", q_eq) from None
    bad = uncontrollable_modes(A, B)
    if bad.size:
        modes = ", ".join(f"{complex(x).real:.6g}" + (f"{complex(x).imag:+.6g}j" if abs(complex(x).imag) > 0 else "")
                          for x in bad)  # fmt: skip
        raise ParameterError("lqr_surface", "plant", "have a stabilisable linearisation at q_eq = "
                             f"{q0.tolist()} for an LQR surface; the input does not reach its modes {modes} "
                             "(Re >= 0)", plant.name)  # fmt: skip
    try:
        design = lqr_design(plant, Qm, R, q0, A=A, B=B)
    except ParameterError:
        raise
    except InputError as err:
        raise ParameterError("lqr_surface", "lqr_Q", f"give a stabilising design ({err})", given["lqr_Q"]) from None
    return surface_fields(design.K, n)

