"""The one rule for runs that stopped early: a metric whose window the run did not record is NaN (never 0,
never a partial value), the same in a single run (metrics.evaluate) and in a batch (runs.parquet)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hosmc
from hosmc import metrics
from hosmc.batch import run_batch
from hosmc.metrics import METRIC_INFO, MetricSpec
from hosmc.simulator import prepare, run_setup

MSPEC = MetricSpec(window=(0.0, 0.4), chattering_window=(0.5, 1.0), event_time=0.6)


def falling_setup(onset: float, x0: float, controller: str = "apid_tosmc"):
    """The actuator dies at ``onset`` (loss of effectiveness 1): the pendulum falls some time later."""
    return prepare(hosmc.inverted_pendulum(), controller, x0=(x0, 0.0), T=1.0, Ts=1e-3,
                   actuator=hosmc.Actuator(loe=1.0, loe_onset=onset))  # fmt: skip


def window_end(spec: MetricSpec, over: str, T_end: float) -> float:
    return {"metric window": spec.window[1], "chattering window": spec.chattering_window[1]}.get(over, T_end)


def test_a_pendulum_that_fell_before_the_chattering_window_has_no_chattering():
    """It falls before 0.5 s: TV, effort and HF share are NaN in the batch row and in the single run (they were
    0 in runs.parquet); the metric window [0, 0.4] s, which it recorded, keeps its numbers."""
    s = falling_setup(0.0, 0.3)
    r = run_setup(s)
    assert not r.ok and 0.4 < r.t_fail < 0.5
    single = metrics.evaluate(r, MSPEC)
    row = run_batch([s], metrics=MSPEC, workers=1).row(0)
    for k in ("TV", "TV_applied", "effort", "hf_share", "u_max", "u_applied_max", "saturated_share",
              "peak_after_event", "recovery_time"):  # fmt: skip
        assert math.isnan(single[k]) and math.isnan(row[k]), k
    w = r.t <= 0.4 + 1e-9
    assert single["IAE"] == row["IAE"] == pytest.approx(np.trapezoid(np.abs(r["e"][w]), r.t[w]), rel=1e-12)
    assert single["IAE"] > 0.0
    assert row["status"] == r.status != "ok"


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    onsets=st.lists(st.floats(0.0, 0.95), min_size=3, max_size=3),
    x0=st.floats(-0.6, 0.6),
    controller=st.sampled_from(["apid_tosmc", "atosmc", "smc"]),
)
def test_run_and_batch_agree_on_failed_runs(onsets, x0, controller):
    """Runs that fail anywhere (or not at all): batch rows equal metrics.evaluate bit for bit, and a metric is
    NaN exactly when the recorded samples do not reach its window's end."""
    setups = [falling_setup(o, x0, controller) for o in onsets]
    res = run_batch(setups, metrics=MSPEC, workers=min(2, hosmc.batch.max_workers()))
    for i, s in enumerate(setups):
        r = run_setup(s)
        single = metrics.evaluate(r, MSPEC)
        assert res.status_name[i] == r.status
        for k in MetricSpec.NAMES:
            assert np.array_equal(res.metrics[k][i], single[k], equal_nan=True), (k, res.metrics[k][i], single[k])
            covered = r.t[-1] >= window_end(MSPEC, METRIC_INFO[k].over, 1.0) - 1e-9
            if not covered:
                assert math.isnan(single[k]), k
            elif k in ("IAE", "ISE", "effort", "TV", "TV_applied", "u_max", "u_applied_max", "saturated_share"):
                assert np.isfinite(single[k]), k  # a covered window has its number
