"""The multivariable laws on the sliding vector (hosmc.controllers.multivariable, run by hosmc.joint_loop).

The step's arithmetic against a plain-NumPy version at random states, compiled and as plain Python; the
convention 0/0 = 0 at s = 0 and a unit vector down to the smallest s; the scalar super-twisting law for one
channel; then closed loops on the two-link arm whose nominal model leaves out a 0.5 kg payload: tracking,
the accuracy order of the sampled law (|s| ~ Ts^2 for super-twisting, ~ Ts for the unit vector), the
per-channel surface slopes, the state kept at the end, a law that raises, a singular nominal input map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

import hosmc
from hosmc import vector_loop
from hosmc.arm import two_link_arm
from hosmc.controllers import njit_step_of
from hosmc.controllers.multivariable import (
    MVSuperTwisting,
    UnitVectorSMC,
    mv_njit_step_of,
    mv_super_twisting_step,
    unit_vector_step,
)  # fmt: skip
from hosmc.joint_loop import joint_loop_for
from hosmc.results import Reason
from hosmc.validation import ParameterError
from hosmc.vector_loop import per_channel, prepare_vector

REF = [hosmc.sine(1.0, 1.0), hosmc.sine(1.0, 1.0, phase=math.pi / 2)]  # q_d = (sin t, cos t)
RUN = dict(x0=([0.2, 0.8], [0.0, 0.0]), T=5.0, Ts=1e-3, reference=REF)
ARM = two_link_arm(m_p=0.5)  # the nominal model has m_p = 0: the payload error
EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def st_run():
    return hosmc.simulate(ARM, MVSuperTwisting(), **RUN)


# -- one step ----------------------------------------------------------------------------------------------
def _table(laws):
    """The loop's parameter table: one packed row per channel, the error counter after the fields."""
    return np.array([np.append(law.pack(), 0.0) for law in laws])


def _random_sample(rng, n):
    scale = 10.0 ** rng.uniform(-3.0, 1.0)
    q = scale * rng.standard_normal(n)
    qd = scale * rng.standard_normal(n)
    R = np.ascontiguousarray(rng.standard_normal((n, 3)) * [1.0, 2.0, 5.0])
    Fn = 50.0 * rng.standard_normal(n)
    return q, qd, R, Fn


def _np_super_twisting(lam, k1, k2, v, dt, q, qd, R, Fn):
    """The law as the paper writes it, in NumPy: w = q_d'' - F_n - Lambda e' - k1 s/||s||^(1/2) + v,
    v+ = v - dt k2 s/||s||."""
    e, e_d = q - R[:, 0], qd - R[:, 1]
    s = e_d + lam * e
    norm = np.linalg.norm(s)
    half = s / np.sqrt(norm) if norm > 0 else np.zeros_like(s)
    unit = s / norm if norm > 0 else np.zeros_like(s)
    w_eq = R[:, 2] - Fn - lam * e_d
    return w_eq - k1 * half + v, v - dt * k2 * unit, s, np.abs(w_eq) + k1 * np.abs(half) + np.abs(v)


@pytest.mark.parametrize("n", [1, 2, 3, 6])
def test_super_twisting_step_is_the_papers_law_at_random_states(n):
    rng = np.random.default_rng(n)
    compiled = mv_njit_step_of(MVSuperTwisting)
    for _ in range(100):
        lam = rng.uniform(0.1, 50.0, n)
        k1, k2 = rng.uniform(0.1, 200.0, 2)
        laws = per_channel(MVSuperTwisting(k1=k1, k2=k2), n, lam=tuple(lam))
        v = 10.0 * rng.standard_normal(n)
        q, qd, R, Fn = _random_sample(rng, n)
        dt = 1e-3
        w_ref, v_ref, s_ref, scale = _np_super_twisting(lam, k1, k2, v, dt, q, qd, R, Fn)
        out = []
        for step in (compiled, mv_super_twisting_step):
            cp, state = _table(laws), v.reshape(n, 1).copy()
            w, info = np.full(n, np.nan), np.full((n, 5), np.nan)
            step(cp, state, 0.0, dt, q, qd, R, Fn, np.zeros(n), w, info)
            out.append((w, state[:, 0], info))
            assert cp[0, -1] == 0.0  # the error counter is back where it was
        np.testing.assert_array_equal(out[0][0], out[1][0])  # compiled and plain Python: the same bits
        np.testing.assert_array_equal(out[0][2], out[1][2])
        w, v_next, info = out[0]
        assert np.all(np.abs(w - w_ref) <= 1e-15 * scale), (w, w_ref)
        assert np.all(np.abs(v_next - v_ref) <= 1e-15 * (np.abs(v) + dt * k2))
        np.testing.assert_array_equal(info[:, 0], s_ref)  # s_i = e_i' + lam_i e_i, each with its own lam
        np.testing.assert_array_equal(info[:, 1], v)
        assert abs(info[0, 4] - np.linalg.norm(s_ref)) <= 4 * EPS * np.linalg.norm(s_ref)


def test_unit_vector_step_is_the_law_at_random_states():
    rng = np.random.default_rng(7)
    compiled = mv_njit_step_of(UnitVectorSMC)
    for n in (1, 2, 3):
        for _ in range(50):
            lam, K = rng.uniform(0.1, 50.0, n), rng.uniform(0.1, 200.0)
            laws = per_channel(UnitVectorSMC(K=K), n, lam=tuple(lam))
            q, qd, R, Fn = _random_sample(rng, n)
            s = qd - R[:, 1] + lam * (q - R[:, 0])
            w_eq = R[:, 2] - Fn - lam * (qd - R[:, 1])
            w_ref = w_eq - K * s / np.linalg.norm(s)
            for step in (compiled, unit_vector_step):
                w, info = np.full(n, np.nan), np.full((n, 4), np.nan)
                step(_table(laws), np.zeros((n, 1)), 0.0, 1e-3, q, qd, R, Fn, np.zeros(n), w, info)
                assert np.all(np.abs(w - w_ref) <= 1e-15 * (np.abs(w_eq) + K))


@pytest.mark.parametrize("law", [MVSuperTwisting(k1=7.0, k2=30.0, v0=0.5), UnitVectorSMC(K=9.0)])
def test_no_correction_at_s_zero_and_a_unit_vector_down_to_the_smallest_s(law):
    """0/0 = 0 on the surface; off it, s/||s|| stays a unit vector where the squares of s underflow."""
    n = 3
    step = mv_njit_step_of(type(law))
    k = law.k2 if isinstance(law, MVSuperTwisting) else law.K
    R = np.array([[0.0, -1.0, 2.0], [0.0, 0.4, -3.0], [0.0, 0.0, 0.5]])  # q_d = 0: e = q holds a tiny s exactly
    Fn = np.array([4.0, -2.0, 1.0])
    width = len(type(law).STATE_NAMES)
    for s_scale in (0.0, 1e-200):
        q = s_scale * np.array([1.0, -2.0, 0.5]) / law.lam  # e' = 0, so s = lam e
        state = np.full((n, width), law.initial_state()[0] if width else 0.0)
        v = state[:, 0].copy() if width else np.zeros(n)
        w, info = np.full(n, np.nan), np.full((n, len(type(law).INFO_NAMES)), np.nan)
        step(_table([law] * n), state, 0.0, 1e-3, q, R[:, 1].copy(), R, Fn, np.zeros(n), w, info)
        w_eq = R[:, 2] - Fn  # - lam e' with e' = 0
        if s_scale == 0.0:
            np.testing.assert_array_equal(w, w_eq + v)  # neither term: v alone on the surface
            assert np.all(info[:, -1] == 0.0) and np.all(np.isfinite(info))
            if width:
                np.testing.assert_array_equal(state[:, 0], v)  # v' = 0 at s = 0
        elif width:  # super-twisting: v moved by dt k2 along the unit vector
            unit = (v - state[:, 0]) / (1e-3 * k)
            assert abs(np.linalg.norm(unit) - 1.0) < 1e-14 and np.all(np.isfinite(w))
        else:  # unit vector: the whole gain K along s
            assert abs(np.linalg.norm(w - w_eq) - k) < 1e-13


def test_one_channel_is_the_scalar_super_twisting_law():
    """For n = 1, s/|s|^(1/2) = |s|^(1/2) sgn(s) and s/|s| = sgn(s): alpha = k1, beta = k2."""
    rng = np.random.default_rng(3)
    scalar = njit_step_of(hosmc.SuperTwisting)
    joint = mv_njit_step_of(MVSuperTwisting)
    for _ in range(200):
        lam, k1, k2 = rng.uniform(0.1, 50.0), *rng.uniform(0.1, 200.0, 2)
        v = 10.0 * rng.standard_normal()
        q, qd, R, Fn = _random_sample(rng, 1)
        cp = hosmc.SuperTwisting(lam=lam, alpha=k1, beta=k2).pack()
        st = np.array([v, 0.0, 0.0, 0.0])
        u = scalar(cp, st, 0.0, 1e-3, q[0], qd[0], R[0, 0], R[0, 1], R[0, 2], Fn[0], 1.0, 0.0, np.zeros(5))
        state, w = np.array([[v]]), np.zeros(1)
        joint(_table([MVSuperTwisting(lam=lam, k1=k1, k2=k2)]), state, 0.0, 1e-3, q, qd, R, Fn, np.zeros(1), w,
              np.zeros((1, 5)))  # fmt: skip
        assert state[0, 0] == st[0]  # v - dt k2 sgn(s): s/|s| is exactly +-1
        e_d = qd[0] - R[0, 1]
        s, u_eq = e_d + lam * (q[0] - R[0, 0]), R[0, 2] - Fn[0] - lam * e_d
        assert abs(w[0] - u) <= 8 * EPS * (abs(u_eq) + abs(v) + k1 * math.sqrt(abs(s)))


def test_joint_gains_are_one_number_lam_one_per_channel():
    laws = per_channel(MVSuperTwisting(), 2, lam=(8.0, 12.0))
    MVSuperTwisting.check_channels(laws)
    for key in ("k1", "k2"):
        bad = per_channel(MVSuperTwisting(), 2, **{key: (10.0, 20.0)})
        with pytest.raises(ParameterError, match=f"'{key}'.*one number for every channel"):
            MVSuperTwisting.check_channels(bad)
        with pytest.raises(ParameterError, match=key):
            joint_loop_for(prepare_vector(ARM, bad, x0=RUN["x0"], T=0.1, Ts=1e-3), False)
    with pytest.raises(ParameterError, match="'K'"):
        UnitVectorSMC.check_channels(per_channel(UnitVectorSMC(), 2, K=(1.0, 2.0)))
    with pytest.raises(ParameterError, match="k2"):
        MVSuperTwisting(k2=-1.0)


# -- closed loops on the arm -------------------------------------------------------------------------------
def test_tracks_the_arm_despite_the_payload_error(st_run):
    """Sampled second-order sliding keeps |s| = O(Ts^2) (Levant 1993); the scale is k2 Ts^2 = 1.1e-4 here and
    e' + lam e = s gives |e| <= sup|s| / lam once the transient (e^(-lam t) = 2e-9 at t = 2 s) is gone. The
    bounds take ten times those scales (the O(Ts^2) constant is not known beforehand): sup||s|| < 10 k2 Ts^2
    and |e| < 10 k2 Ts^2 / lam ~ 1e-4, four decades below the error of the same loop without the sliding
    correction (k1 = k2 = 0: the nominal computed torque alone drifts by about 2 rad)."""
    law = MVSuperTwisting()
    assert st_run.ok, st_run.status_line()
    late = st_run.t >= 2.0
    scale = law.k2 * RUN["Ts"] ** 2
    assert np.max(st_run["ctrl.s_norm"][late]) < 10.0 * scale
    err = np.max(np.abs(st_run["e"][late]), axis=0)
    assert err.shape == (2,) and np.all(err < 10.0 * scale / law.lam), err
    bare = hosmc.simulate(ARM, MVSuperTwisting(k1=0.0, k2=0.0), **RUN)
    assert np.max(bare["e_norm"][late]) > 1e4 * np.max(err)
    # the state reported at the end is v at t_N: the last sample (never applied) stepped a copy
    assert st_run.controller_state["v.q2"] == st_run["ctrl.v"][-1, 1]


@pytest.mark.parametrize(("law", "lo", "hi"), [(MVSuperTwisting(), 3.0, 5.0), (UnitVectorSMC(), 1.7, 2.3)])
def test_sampling_accuracy_order(law, lo, hi, st_run):
    """Halving Ts divides sup||s|| by about 4 under super-twisting (second-order sliding, |s| ~ Ts^2) and by
    about 2 under the unit vector (first order, |s| ~ Ts). Measured: 4.27 and 1.95."""
    fine = st_run if isinstance(law, MVSuperTwisting) else hosmc.simulate(ARM, law, **RUN)
    coarse = hosmc.simulate(ARM, law, **{**RUN, "Ts": 2e-3})
    assert fine.ok and coarse.ok
    ratio = np.max(coarse["ctrl.s_norm"][coarse.t >= 2.0]) / np.max(fine["ctrl.s_norm"][fine.t >= 2.0])
    assert lo < ratio < hi, ratio
    if isinstance(law, UnitVectorSMC):  # |e| <= sup|s| / lam with sup||s|| ~ a few K Ts
        assert np.max(fine["e_norm"][fine.t >= 2.0]) < 5.0 * law.K * RUN["Ts"] / law.lam


def test_surface_slopes_per_channel():
    res = hosmc.simulate(ARM, per_channel(MVSuperTwisting(), 2, lam=(6.0, 14.0)), **{**RUN, "T": 0.5})
    assert res.ok
    for i, lam in enumerate((6.0, 14.0)):
        s = (res["q_dot"][:, i] - res["q_d_dot"][:, i]) + lam * (res["q"][:, i] - res["q_d"][:, i])
        np.testing.assert_array_equal(res["ctrl.s"][:, i], s)


@pytest.mark.slow  # the per-channel twin in test_vector_loop keeps the rule in make test
def test_specialised_loop_gives_the_cached_loops_bits(st_run):
    spec = hosmc.simulate(ARM, MVSuperTwisting(), specialize=True, **RUN)
    for name in ("q", "q_dot", "u", "w", "ctrl.s", "ctrl.v"):
        np.testing.assert_array_equal(spec[name], st_run[name], err_msg=name)


def _raising_step(cp, state, t, dt, q, q_dot, R, F_n, w_prev, w, info):  # noqa: ANN001, ANN202
    if t >= 0.0495:
        raise ValueError("joint law gave up")
    for i in range(q.shape[0]):
        w[i] = 0.0
        for j in range(info.shape[1]):
            info[i, j] = 0.0
    return 0.0


@dataclass(frozen=True)
class _Raising(MVSuperTwisting):
    NAME = "raising_mv"
    mv_kernel = staticmethod(_raising_step)


def test_a_law_that_raises_stops_the_run_as_a_user_error():
    res = hosmc.simulate(ARM, _Raising(), **{**RUN, "T": 0.2})
    assert res.status == "user_error" and res.reason == Reason.CONTROLLER_RAISED, res.status_line()
    assert res.t_fail == pytest.approx(0.05) and len(res.t) == 51
    assert np.all(np.isnan(res["u"][-1])) and np.all(np.isnan(res["w"][-1])) and np.all(np.isfinite(res["q"]))
    assert "raised" in res.fail_reason and "joint law gave up" in res.fail_reason


def test_a_singular_nominal_input_map_stops_the_run():
    dead = ARM.replace(nominal=ARM.nominal.__class__(l1=1.0, lc2=0.0, I2=0.0, m2=1.0))  # joint 2 has no inertia
    res = hosmc.simulate(dead, MVSuperTwisting(), **RUN)
    assert res.status == "diverged" and res.t_fail == 0.0 and res.reason == Reason.SINGULAR_INPUT_MAP


def test_a_batch_gives_the_single_runs_bits():
    from hosmc.batch import run_batch
    from hosmc.realism import Sensor

    kw = dict(T=0.4, Ts=1e-3, reference=REF, sensor=Sensor(sigma_x=1e-4))
    setups = [prepare_vector(ARM, MVSuperTwisting(k2=k2), x0=([x, 0.8], [0.0, 0.0]), seed=s, **kw)
              for x, s, k2 in ((0.2, 1, 110.0), (-0.1, 2, 50.0), (0.4, 3, 200.0))]  # fmt: skip
    batch = run_batch(setups, keep_traces=True, workers=1)
    assert batch.status.tolist() == [0, 0, 0]
    for i, s in enumerate(setups):
        single = vector_loop.run_vector(s)
        for name in ("q", "u", "ctrl.s", "ctrl.v"):
            np.testing.assert_array_equal(batch.traces[i][name], single[name], err_msg=name)
        assert batch.traces[i].controller_state == single.controller_state


def test_a_scalar_plant_refuses_a_multivariable_law_in_one_line():
    from hosmc.pendulum import inverted_pendulum

    msg = "is a law for a plant with several axes; plant .inverted_pendulum. has one"
    with pytest.raises(hosmc.validation.InputError, match=msg) as err:
        hosmc.simulate(inverted_pendulum(), MVSuperTwisting(), x0=(0.1, 0.0), T=0.1, Ts=1e-3)
    assert "\n" not in str(err.value)
