"""hosmc.stats: the tie rule, the envelope, paired bootstrap verdicts on known distributions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hosmc import stats

pytest.importorskip("scipy")


# -- envelope -------------------------------------------------------------------------------------


def test_envelope_is_the_spread_over_nominal_and_perturbed_values() -> None:
    e = stats.envelope(2.0, [2.1, 1.9, 2.05])
    assert e.low == 1.9 and e.high == 2.1 and e.n == 3 and e.lost == 0
    assert e.spread == pytest.approx(0.2) and e.relative == pytest.approx(0.1)
    # the nominal counts: perturbed values all above it still span down to it
    assert stats.envelope(1.0, [1.5, 1.25]).spread == pytest.approx(0.5)
    # no perturbation moved it: zero, not NaN
    assert stats.envelope(3.0, [3.0, 3.0]).spread == 0.0


def test_envelope_is_infinite_when_a_perturbation_loses_the_value() -> None:
    assert stats.envelope(1.0, [1.0, math.nan]).spread == math.inf
    assert stats.envelope(math.nan, [1.0]).spread == math.inf
    both = stats.envelope(math.nan, [math.nan])
    assert math.isnan(both.spread) and both.lost == 0
    assert math.isnan(stats.envelope(0.0, [0.1]).relative)


# -- the tie rule ---------------------------------------------------------------------------------


def test_single_run_rule_turns_on_the_sensitivity() -> None:
    # 0.1 % apart: a tie under a 0.3 % sensitivity, decided under none
    a, b = 1.001, 1.000
    assert stats.compare_single(a, b, 0.002, 0.001).outcome == "tie"
    assert stats.compare_single(a, b, 0.002, 0.001).reason == "below sensitivity"
    assert stats.compare_single(a, b).outcome == "worse"
    assert stats.compare_single(b, a).outcome == "better"
    # the two spreads add: each alone is too small
    assert stats.compare_single(a, b, 0.0006, 0.0).outcome == "worse"
    assert stats.compare_single(a, b, 0.0006, 0.0006).outcome == "tie"
    # direction of the metric
    assert stats.compare_single(a, b, lower_is_better=False).outcome == "better"
    # an infinite sensitivity decides nothing
    assert stats.compare_single(0.0, 100.0, math.inf).outcome == "tie"
    v = stats.compare_single(1.1, 1.0, 0.01)
    assert v.margin == pytest.approx(0.1) and v.relative_sensitivity == pytest.approx(0.01)


def test_bad_inputs_are_errors() -> None:
    with pytest.raises(ValueError, match="finite"):
        stats.compare_single(math.nan, 1.0)
    with pytest.raises(ValueError, match=">= 0"):
        stats.compare_single(1.0, 2.0, -1.0)
    with pytest.raises(ValueError, match="same length"):
        stats.compare_paired([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="at least 2"):
        stats.compare_paired([1.0], [2.0])
    with pytest.raises(ValueError, match="finite"):
        stats.compare_paired([1.0, math.nan], [1.0, 2.0])
    with pytest.raises(ValueError, match="confidence"):
        stats.paired_difference([1.0, 2.0], [0.0, 0.0], confidence=1.5)


# -- paired bootstrap -----------------------------------------------------------------------------


def _draws(n: int, shift: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Two controllers on the same draws: a common per-draw level (large) plus independent noise (small)."""
    g = np.random.default_rng(seed)
    level = g.lognormal(0.0, 1.0, n)  # what the draw does to both: cancels in the pairs
    return level + shift + g.normal(0.0, 0.1, n), level + g.normal(0.0, 0.1, n)


def test_a_clear_shift_is_better_or_worse_and_the_pairing_matters() -> None:
    a, b = _draws(60, -0.2, seed=1)
    v = stats.compare_paired(a, b, n_resamples=2000, seed=3)
    assert v.outcome == "better" and v.reason == "" and v.ci is not None
    assert v.ci[0] < -0.2 < v.ci[1] and v.ci[1] < 0.0
    assert stats.compare_paired(b, a, n_resamples=2000, seed=3).outcome == "worse"
    # unpaired, the common level (std ~2) would swamp a 0.2 shift: the paired interval is much narrower
    unpaired = stats.paired_difference(a, np.random.default_rng(9).permutation(b), n_resamples=2000)[1]
    assert (v.ci[1] - v.ci[0]) < 0.2 * (unpaired[1] - unpaired[0])
    # ... and a sensitivity floor above the shift makes it a tie even though the interval excludes 0
    floor = stats.compare_paired(a, b, sensitivity=0.5, n_resamples=2000, seed=3)
    assert floor.outcome == "tie" and floor.reason == "below sensitivity"


def test_a_zero_mean_difference_is_a_tie() -> None:
    ties = 0
    for seed in range(20):
        a, b = _draws(40, 0.0, seed)
        v = stats.compare_paired(a, b, n_resamples=1000, seed=seed)
        ties += v.outcome == "tie"
        if v.outcome == "tie":
            assert v.reason == "interval covers 0"
    assert ties >= 16  # 95 % intervals: about 19 of 20


def test_interval_coverage_is_roughly_the_confidence_level() -> None:
    true = 0.3
    hits, trials = 0, 200
    g = np.random.default_rng(11)
    for i in range(trials):
        d = g.normal(true, 1.0, 30)
        _, (lo, hi) = stats.paired_difference(d, np.zeros_like(d), n_resamples=999, seed=i)
        hits += lo <= true <= hi
    # 95 % nominal; the binomial standard error over 200 trials is 1.5 %, BCa at n = 30 is slightly liberal
    assert 0.88 <= hits / trials <= 0.99, hits / trials
    hits90 = 0
    for i in range(trials):
        d = g.normal(true, 1.0, 30)
        _, (lo, hi) = stats.paired_difference(d, np.zeros_like(d), n_resamples=999, seed=i, confidence=0.5)
        hits90 += lo <= true <= hi
    assert 0.38 <= hits90 / trials <= 0.62, hits90 / trials  # a 50 % interval covers about half the time


def test_seeded_bootstrap_is_deterministic_and_the_seed_matters() -> None:
    a, b = _draws(25, 0.05, seed=4)
    one = stats.compare_paired(a, b, n_resamples=500, seed=7)
    two = stats.compare_paired(a, b, n_resamples=500, seed=7)
    other = stats.compare_paired(a, b, n_resamples=500, seed=8)
    assert one == two
    assert one.ci != other.ci


def test_identical_differences_give_a_point_interval() -> None:
    a = np.array([1.0, 2.0, 3.0])
    mean, ci = stats.paired_difference(a + 0.5, a)
    assert mean == 0.5 and ci == (0.5, 0.5)
    assert stats.compare_paired(a + 0.5, a).outcome == "worse"
    assert stats.compare_paired(a, a).outcome == "tie"


def test_ordering_marks_ties_between_neighbours() -> None:
    vals = {"x": 0.1242, "y": 0.1284, "z": 0.3096}
    assert stats.ordering(vals) == [("x", ""), ("y", "<"), ("z", "<")]
    # a 3.4 % gap inside a 5 % spread of x: x ≈ y
    assert stats.ordering(vals, {"x": 0.05 * 0.1242}) == [("x", ""), ("y", "≈"), ("z", "<")]
    assert [n for n, _ in stats.ordering(vals, lower_is_better=False)] == ["z", "y", "x"]
    assert [n for n, _ in stats.ordering({"x": math.nan, "y": 1.0})] == ["y"]
