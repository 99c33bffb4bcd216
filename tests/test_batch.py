"""The batch engine: a run alone and the same run in a batch agree bit for bit (traces and every metric),
whatever the threads, the grouping and the blocking; failed runs; memory; errors; the plain-Python path."""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest

import hosmc
from hosmc import batch, metrics
from hosmc.batch import run_batch
from hosmc.metrics import MetricSpec
from hosmc.simulator import prepare, run_setup
from hosmc.validation import ParameterError

MSPEC = MetricSpec(window=(0.0, 1.0), chattering_window=(0.5, 1.0), event_time=0.5, settle_tol=0.01)
RHO = hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),))


def varied_setups(name: str = "apid_tosmc", T: float = 1.0, Ts: float = 1e-3):
    """Runs that differ in every parameter array, padded lengths included, some of which fail."""
    base = hosmc.inverted_pendulum()
    cls = hosmc.get_controller(name)
    ctrl = cls()
    gains = [f.name for f in dataclasses.fields(cls) if f.name not in cls.OPTIONS][:2]
    P = hosmc.PendulumParams
    cases = [
        dict(),
        dict(plant=base.with_true(mc=1.3, m=0.08), x0=(0.2, -0.5)),
        dict(plant=hosmc.inverted_pendulum(P(l=0.6), nominal=P(l=0.45, g=9.81)), t0=0.25),
        dict(controller=dataclasses.replace(ctrl, **{g: 1.2 * getattr(ctrl, g) for g in gains})),
        dict(reference=hosmc.Signal(0.05, (hosmc.Sine(0.1, 2.0), hosmc.Sine(0.02, 7.0, 0.3)))),
        dict(rho=RHO + hosmc.sine(0.5, 3.0), d_u=hosmc.pulse(1000.0, 0.5) + hosmc.pulse(-300.0, 0.7, 2e-3)),
        dict(sensor=hosmc.Sensor(sigma_x=1e-3, sigma_x_dot=1e-2), seed=4),
        dict(sensor=hosmc.Sensor(sigma_x=1e-3, sigma_x_dot=1e-2, quant_x=1e-3, delay=3), seed=5),
        dict(actuator=hosmc.Actuator(u_max=40.0, rate_max=5e4, bias=2.0, bias_onset=0.3)),
        dict(actuator=hosmc.Actuator(loe=0.4, loe_onset=0.6, stuck_onset=0.9)),
        dict(actuator=hosmc.Actuator(loe=1.0, loe_onset=0.2)),  # some controllers fall after the event
        dict(x0=(0.6, 0.0), actuator=hosmc.Actuator(u_max=1.0)),  # falls before the event (t < 0.5 s)
        dict(x0=(1.2, 3.0), actuator=hosmc.Actuator(loe=1.0, loe_onset=0.0)),  # falls within a few samples
    ]
    out = []
    for c in cases:
        c = dict(c)
        plant = c.pop("plant", base)
        controller = c.pop("controller", ctrl)
        kw = dict(x0=(math.pi / 8, 0.0), T=T, Ts=Ts, rho=RHO, d_u=hosmc.pulse(1000.0, 0.5)) | c
        out.append(prepare(plant, controller, **kw))
    return out


def numpy_hf_share(t: np.ndarray, u: np.ndarray, f_cut: float) -> float:
    """The high-frequency share with NumPy: line removed, periodic Hann window, DC and Nyquist bins halved."""
    k = np.arange(len(u))
    y = (u - np.polyval(np.polyfit(k, u, 1), k)) * np.sin(np.pi * k / len(u)) ** 2
    P = np.abs(np.fft.rfft(y)) ** 2
    P[0] *= 0.5
    if len(u) % 2 == 0:
        P[-1] *= 0.5
    f = np.fft.rfftfreq(len(u), d=float(t[1] - t[0]))
    return float(P[f > f_cut].sum() / P.sum())


def reference_metrics(r, spec: MetricSpec) -> dict[str, float]:
    """The single run's metrics (metrics.evaluate), checked against NumPy on the windows the run covers."""
    out = metrics.evaluate(r, spec)
    t, e, u = r.t, r["e"], r["u"]
    w = (t >= spec.window[0] - 1e-9) & (t <= spec.window[1] + 1e-9)
    cw = (t >= spec.chattering_window[0] - 1e-9) & (t <= spec.chattering_window[1] + 1e-9)
    if t[-1] >= spec.window[1] - 1e-9:
        assert out["IAE"] == pytest.approx(np.trapezoid(np.abs(e[w]), t[w]), rel=1e-12)
    else:
        assert math.isnan(out["IAE"])
    if t[-1] >= spec.chattering_window[1] - 1e-9:
        assert out["TV"] == pytest.approx(np.abs(np.diff(u[cw])).sum(), rel=1e-12, nan_ok=True)
        assert out["hf_share"] == pytest.approx(numpy_hf_share(t[cw], u[cw], spec.hf_cut), rel=1e-12, abs=1e-14)
    else:
        assert math.isnan(out["TV"]) and math.isnan(out["effort"]) and math.isnan(out["hf_share"])
    if r.ok:
        assert out["u_max"] == np.max(np.abs(u))
    else:
        assert math.isnan(out["u_max"]) and math.isnan(out["peak_after_event"])
    return out


def assert_matches_single_runs(setups, res, spec=MSPEC):
    assert len(res) == len(setups)
    for i, s in enumerate(setups):
        r = run_setup(s)
        ref = reference_metrics(r, spec)
        assert res.status_name[i] == r.status, i
        assert res.n_samples[i] == len(r.t), i
        assert np.array_equal(res.t_fail[i], math.nan if r.t_fail is None else r.t_fail, equal_nan=True), i
        assert (res.final_x[i], res.final_x_dot[i]) == r.final_state, i
        for k in MetricSpec.NAMES:
            assert np.array_equal(res.metrics[k][i], ref[k], equal_nan=True), (i, k, res.metrics[k][i], ref[k])


def test_varied_setups_cover_every_status():
    res = run_batch(varied_setups(), metrics=MSPEC, workers=1, specialize=False)
    names = set(res.status_name)
    assert "ok" in names and len(names) >= 2
    assert not res.ok[-2:].any()
    assert res.n_samples[-1] < 100 and res.t_fail[-2] < 0.5  # stopped before the event at 0.5 s


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("name", ["apid_tosmc", "atosmc", "super_twisting"])
def test_batch_equals_single_runs_bit_for_bit(name, workers):
    """Every metric (hf_share included) and the status of each run, np.array_equal with the single run."""
    if workers > batch.max_workers():
        pytest.skip("needs two threads")
    setups = varied_setups(name)
    assert_matches_single_runs(setups, run_batch(setups, metrics=MSPEC, workers=workers, specialize=False))


def test_specialized_batch_equals_single_runs():
    """The specialised build (all threads) gives the same bits as the cached loop."""
    setups = varied_setups("apid_tosmc")
    res = run_batch(setups, metrics=MSPEC, specialize=True)
    assert_matches_single_runs(setups, res)
    fc = run_batch(setups, metrics=MSPEC, specialize=False)
    for k in MetricSpec.NAMES:
        assert np.array_equal(res.metrics[k], fc.metrics[k], equal_nan=True), k


def test_kept_traces_equal_run_setup():
    setups = varied_setups("apid_sosmc")
    res = run_batch(setups, metrics=MSPEC, workers=batch.max_workers(), keep_traces=True, specialize=False)
    for s, tr in zip(setups, res.traces, strict=True):
        r = run_setup(s)
        for attr in ("status", "t_fail", "state_fail", "final_state", "controller_state"):
            assert getattr(tr, attr) == getattr(r, attr), attr
        assert np.array_equal(tr.t, r.t)
        assert list(tr.signals) == list(r.signals)
        for k in r.signals:
            assert np.array_equal(tr[k], r[k], equal_nan=True), k
    assert run_batch(setups, metrics=MSPEC, specialize=False).traces is None


def test_mixed_groups_keep_input_order():
    """Controllers, Ts and horizons interleaved: each row equals that run's batch of one."""
    a = varied_setups("apid_tosmc")[:4]
    b = varied_setups("smc", T=0.6)[:3]
    c = varied_setups("apid_tosmc", Ts=2e-3)[:3]
    mixed = [a[0], b[0], c[0], a[1], b[1], c[1], a[2], b[2], c[2], a[3]]
    specs = [MSPEC if s.T == 1.0 else MetricSpec(window=(0.0, 0.6), chattering_window=(0.3, 0.6)) for s in mixed]
    res = run_batch(mixed, metrics=specs, specialize=False)
    for i, s in enumerate(mixed):
        one = run_batch([s], metrics=specs[i], workers=1, specialize=False)
        assert one.status[0] == res.status[i]
        for k in MetricSpec.NAMES:
            assert np.array_equal(one.metrics[k][0], res.metrics[k][i], equal_nan=True), (i, k)


def test_memory_does_not_grow_with_runs_times_steps():
    """Peak traced memory of 300 runs stays near that of 30: per-thread trace buffers, no per-run traces."""
    s = varied_setups("smc", T=2.0)[0]
    run_batch([s], workers=1, specialize=False, hf_share=False)  # compile / load outside the measurement

    def peak(n: int) -> int:
        tracemalloc.start()
        run_batch([s] * n, workers=1, specialize=False, hf_share=False)
        p = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return p

    p30, p300 = peak(30), peak(300)
    one_trace = 23 * 8 * (s.n_steps + 1)  # bytes of one run's full traces
    per_run = (p300 - p30) / 270
    assert per_run < 4000  # packed parameters and their Python objects: a few kB per run
    assert per_run < one_trace / 50  # traces (368 kB a run here) are not kept
    assert p300 < 10 * one_trace
    with_hf = run_batch([s] * 300, workers=1, specialize=False)  # its scratch is per thread, not per run
    assert np.isfinite(with_hf.metrics["hf_share"]).all()


def test_result_table():
    res = run_batch(varied_setups("smc")[-3:], metrics=MSPEC, workers=1, specialize=False)
    cols = res.columns()
    assert list(cols) == ["status", "status_code", "t_fail", *MetricSpec.NAMES]
    row = res.row(0)
    assert row["status"] in ("left_valid_region", "diverged") and isinstance(row["IAE"], float)
    assert res.wall_time_s > 0 and res.workers == 1


def test_bad_arguments_name_the_parameter():
    s = varied_setups("smc")[:2]
    with pytest.raises(ValueError, match="'workers' must be an integer >= 1"):
        run_batch(s, workers=0)
    with pytest.raises(ValueError, match="'workers' must be an integer >= 1"):
        run_batch(s, workers="2")
    with pytest.raises(ValueError, match="exceeds numba's thread pool"):
        run_batch(s, workers=batch.max_workers() + 1)
    with pytest.raises(ValueError, match="'metrics' must be one MetricSpec or 2 of them"):
        run_batch(s, metrics=[MSPEC])
    with pytest.raises(TypeError, match=r"setups\[1\] must be a LoopSetup"):
        run_batch([s[0], "run"])
    with pytest.raises(ParameterError, match="'sum_period' must be a whole multiple of Ts = 0.001 s, got 0.0015"):
        run_batch(s, metrics=MetricSpec(sum_period=0.0015))
    assert len(run_batch([])) == 0


SUB = """
import math, sys
import numpy as np
import hosmc, hosmc._jit
from hosmc.batch import run_batch
from hosmc.metrics import MetricSpec
assert not hosmc._jit.JIT_ENABLED
rho = hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),))
setups = [hosmc.simulator.prepare(hosmc.inverted_pendulum(), c, x0=(math.pi / 8, 0.0), T=0.3, Ts=1e-3, rho=rho,
          d_u=hosmc.pulse(1000.0, 0.1), sensor=hosmc.Sensor(sigma_x=1e-3), seed=2) for c in ("apid_tosmc", "atosmc")]
setups.append(hosmc.simulator.prepare(hosmc.inverted_pendulum(), "smc", x0=(1.2, 3.0), T=0.3, Ts=1e-3,
              actuator=hosmc.Actuator(loe=1.0, loe_onset=0.0)))
res = run_batch(setups, metrics=MetricSpec(chattering_window=(0.1, 0.3), event_time=0.1), specialize=False)
print(repr({k: [float(x).hex() for x in v] for k, v in res.metrics.items()} | {"status": res.status.tolist()}))
"""


def test_plain_python_batch_equals_compiled(tmp_path):
    """HOSMC_DISABLE_JIT=1 runs the very same batch body as Python: the same bits, except the high-frequency
    share, whose FFT is then NumPy's instead of the compiled one (they agree to rounding)."""
    script = tmp_path / "sub.py"
    script.write_text(SUB)
    env = dict(os.environ, HOSMC_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    ns: dict = {}
    exec(SUB.replace("assert not hosmc._jit.JIT_ENABLED", "").replace("print(repr(", "RESULT = (("), ns)  # noqa: S102
    compiled = ns["RESULT"]
    plain = eval(out.stdout.strip())  # noqa: S307 - the repr of a dict of str lists, written by SUB
    hf_c, hf_p = ([float.fromhex(x) for x in d.pop("hf_share")] for d in (compiled, plain))
    assert compiled == plain  # every other metric's bits, as hex floats
    assert np.isfinite(hf_c).sum() == 2  # two complete runs, one that fell
    np.testing.assert_allclose(hf_c, hf_p, rtol=1e-12, atol=1e-14)
