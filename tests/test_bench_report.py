"""The benchmark report's words and verdicts for the scalar loops: the default (specialised, cached on disk)
against the first-class loop (``specialize=False``), from results alone (nothing is timed here)."""

from __future__ import annotations

import pytest

from benchmarks import peers, report


def _s(median: float) -> dict[str, float]:
    return {"median": median, "min": median, "max": median, "q1": median, "q3": median, "n": 3}


def _single(default: float, first_class: float) -> dict:
    """A single-run section as ``benchmarks/single.py`` stores it: run ratios to C of ``default`` and
    ``first_class``; the loops alone 90 % of the run."""
    c, steps = 0.02, 100_000
    times = {"c_run": c, "c_loop": 0.9 * c, "c_iae_only_loop": 0.8 * c, "h_run": default * c,
             "h_loop": 0.9 * default * c, "hf_run": first_class * c, "hf_loop": 0.9 * first_class * c}  # fmt: skip
    ratios = {"run": default, "run_first_class": first_class, "loop": default, "loop_first_class": first_class}
    iae = 0.123
    return {
        "scenario": "setpoint", "steps": steps, "hosmc_s": times["h_run"], "hosmc_loop_s": times["h_loop"],
        "hosmc_first_class_s": times["hf_run"], "hosmc_first_class_loop_s": times["hf_loop"],
        "c_reference_s": c, "c_reference_loop_s": 0.9 * c, "c_reference_iae_only_loop_s": 0.8 * c,
        "plain_python_s": 4.0, "ratio_to_c": default, "ratio_to_c_first_class": first_class,
        "ratio_loop_to_c_loop": default, "ratio_loop_to_c_loop_first_class": first_class,
        "ratio_of_medians": ratios, "ratio_of_minima": ratios, "speedup_vs_plain_python": 4.0 / times["h_run"],
        "ns_per_step": {k: 1e9 * v / steps for k, v in times.items()},
        "plain_python": {"note": "measured on the full 10 s horizon", "iae_equal_to_compiled": True},
        "iae": {"default": iae, "first_class": iae}, "iae_hex": {"default": iae.hex(), "first_class": iae.hex()},
        "iae_match": True, "iae_max_abs_diff": 0.0, "c_compile_command": "cc -O3", "rounds": 3,
        "first_call_default_s": 0.01, "first_call_first_class_s": 0.01,
        "timings": {**{k: _s(v) for k, v in times.items()}, "plain_python_run_scaled": _s(4.0)},
    }  # fmt: skip


def _verdicts(results: dict) -> dict[str, bool | None]:
    return {t["path"]: t["met"] for t in report.evaluate_targets(results)}


def test_the_single_run_section_names_the_default_and_the_first_class_loop() -> None:
    text = "\n".join(report._section_single({"single_run": _single(1.05, 1.4)}))
    assert "hosmc, default (specialised, cached on disk)" in text
    assert "hosmc, first-class loop (`specialize=False`)" in text
    assert "specialize=True" not in text and "compiled per process" not in text
    assert "| 1.05x |" in text and "| 1.40x |" in text  # each loop's own ratio in its own row


def test_the_single_run_target_judges_the_default_loop_at_the_current_goal() -> None:
    v = _verdicts({"single_run": _single(1.05, 1.4)})
    assert v["single_run.ratio_to_c"] is True and v["single_run.ratio_to_c_first_class"] is True
    v = _verdicts({"single_run": _single(1.15, 1.4)})  # within the former 1.5x, above the 1.1x goal
    assert v["single_run.ratio_to_c"] is False


def test_a_section_stored_under_the_former_names_gets_no_verdict() -> None:
    """Before the renaming ``ratio_to_c`` was the first-class loop's and ``ratio_to_c_specialized`` the
    specialised one's: judged as the default's, the old figure would be the wrong loop's."""
    old = {"ratio_to_c": 1.05, "ratio_to_c_specialized": 0.98, "timings": {"hs_run": _s(0.02)}}
    got = {t["path"]: t for t in report.evaluate_targets({"single_run": old})}
    assert got["single_run.ratio_to_c"]["met"] is None
    assert "former names" in got["single_run.ratio_to_c"]["value_text"]
    assert "Not available" in "\n".join(report._section_single({"single_run": old}))
    # a section that failed keeps its own status, not the renaming's
    assert _verdicts({"single_run": {"status": "failed: no timing"}})["single_run.ratio_to_c"] is None


def test_the_peers_share_of_the_c_ceiling_is_the_worse_peer_of_each_loop() -> None:
    sp = {"opensmc": {"default": 90.0, "first_class": 60.0, "c_reference": 100.0},
          "python_control": {"default": 76.0, "first_class": 56.0, "c_reference": 80.0},
          "python_control_continuous": {"default": 1.0, "first_class": 1.0, "c_reference": 1.0}}  # fmt: skip
    got = peers.ceiling_shares(sp)
    assert got["share_of_c_ceiling_by_peer"] == pytest.approx({"opensmc": 0.9, "python_control": 0.95})
    assert got["share_of_c_ceiling"] == pytest.approx(0.9)
    assert got["share_of_c_ceiling_first_class"] == pytest.approx(0.6)  # not the continuous loop's 1.0
    v = _verdicts({"peers": {"share_of_c_ceiling": got["share_of_c_ceiling"]}})
    assert v["peers.share_of_c_ceiling"] is True
    assert _verdicts({"peers": {"share_of_c_ceiling": 0.89}})["peers.share_of_c_ceiling"] is False


def test_the_peers_share_measured_directly_is_the_share_and_the_per_peer_figures_stay_beside_it() -> None:
    sp = {"opensmc": {"default": 101.0, "first_class": 60.0, "c_reference": 100.0},
          "python_control": {"default": 51.2, "first_class": 40.0, "c_reference": 80.0}}  # fmt: skip
    got = peers.ceiling_shares(sp, {"default": 0.93, "first_class": 0.61, "rounds": 9})
    assert got["share_of_c_ceiling"] == 0.93  # not the worse peer's 0.64
    assert got["share_of_c_ceiling_first_class"] == 0.61
    assert got["share_of_c_ceiling_by_peer"] == pytest.approx({"opensmc": 1.01, "python_control": 0.64})
