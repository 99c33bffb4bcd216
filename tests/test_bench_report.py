"""The benchmark report's words and verdicts: the scalar loops' default (specialised, cached on disk)
against the first-class loop (``specialize=False``) and the arm's share of the C ceiling, from results alone
(nothing is timed here; the share's method runs on a fake clock)."""

from __future__ import annotations

from typing import Any

import pytest

from benchmarks import arm, common, peers, report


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


def _arm_case(share: float, share_fc: float, by_opensmc: float = 0.7) -> dict:
    """One law of the arm's OpenSMC comparison as ``benchmarks/arm.py`` stores it (the fields the share needs)."""
    cp = {"rounds": 7, "repeats": 3, "default": share, "first_class": share_fc,
          "ratios": {"default": [share] * 7, "first_class": [share_fc] * 7}}  # fmt: skip
    return {"speedup_vs_opensmc": 100.0 * by_opensmc, "speedup_first_class_vs_opensmc": 50.0,
            "ceiling_vs_opensmc": 100.0, "c_share_paired": cp, "share_of_c_ceiling": share,
            "share_of_c_ceiling_first_class": share_fc, "share_of_c_ceiling_by_opensmc": by_opensmc,
            "share_of_c_ceiling_first_class_by_opensmc": 0.5}  # fmt: skip


def test_the_arm_share_of_the_c_ceiling_is_the_worst_law_measured_directly_against_its_target() -> None:
    cases = {"apid_tosmc": _arm_case(0.86, 0.55), "smc": _arm_case(0.79, 0.6), "smc_sat": _arm_case(0.9, 0.52)}
    worst = arm.worst_share(cases)
    assert worst == {"share_of_c_ceiling": 0.79, "share_of_c_ceiling_law": "smc",
                     "share_of_c_ceiling_first_class": 0.52, "share_of_c_ceiling_first_class_law": "smc_sat"}
    a = {"opensmc": cases, **worst}
    text = "\n".join(report._arm_share(a))
    assert "apid_tosmc **0.86** default, 0.55 first-class (from the speed-ups over OpenSMC: 0.70, 0.50)" in text
    assert "7 interleaved rounds" in text and "fastest of 3 back-to-back runs" in text
    assert "Worst law: smc, **0.79** (target >= 0.8: missed by 0.01)" in text
    assert _verdicts({"arm": {"ratio_to_c_first_class": 1.3, **worst}})["arm.share_of_c_ceiling"] is False
    a["opensmc"]["smc"] = _arm_case(0.84, 0.6)
    a.update(arm.worst_share(a["opensmc"]))
    assert "Worst law: smc, **0.84** (target >= 0.8: met)" in "\n".join(report._arm_share(a))
    assert _verdicts({"arm": {"ratio_to_c_first_class": 1.3, **a}})["arm.share_of_c_ceiling"] is True


def test_an_arm_section_stored_before_the_direct_share_says_so_and_gets_no_verdict() -> None:
    old = {k: {kk: v for kk, v in _arm_case(0.9, 0.6).items() if kk == "c_share_paired" or "share" not in kk}
           for k in ("apid_tosmc", "smc")}  # fmt: skip
    for c in old.values():
        del c["c_share_paired"]
    text = "\n".join(report._arm_share({"opensmc": old}))
    assert "from the speed-ups over OpenSMC only" in text and "apid_tosmc 0.70 default, 0.50 first-class" in text
    assert _verdicts({"arm": {"ratio_to_c_first_class": 1.3}})["arm.share_of_c_ceiling"] is None


def test_the_c_share_is_c_over_each_loop_per_round_fastest_of_the_repeats_median_over_rounds(monkeypatch) -> None:
    """:func:`benchmarks.common.c_share_paired` on a clock that each call advances by a known time: C's fastest
    repeat (its first dropped) over each loop's fastest of ``SHARE_REPEATS`` runs, the order alternating."""
    clock = [0.0]
    monkeypatch.setattr(common.time, "perf_counter", lambda: clock[0])
    calls: list[str] = []
    c_rounds = iter([[9.0, 2.0, 1.0, 3.0], [9.0, 1.5, 2.0, 2.5], [9.0, 4.0, 4.0, 4.0]])

    def c_program(repeats: int) -> list[float]:
        assert repeats == common.SHARE_REPEATS + 1
        calls.append("c")
        return next(c_rounds)

    def loop(name: str, times: list[float]) -> Any:
        it = iter(times)

        def run() -> None:
            calls.append(name)
            clock[0] += next(it)

        return run

    got = common.c_share_paired(c_program, {"a": loop("a", [2.0, 1.0, 4.0] * 3), "b": loop("b", [0.5, 2.0, 2.0] * 3)},
                                3)  # fmt: skip
    assert calls == ["c", *"aaabbb", "c", *"bbbaaa", "c", *"aaabbb"]
    # per round: C's fastest of its repeats 2..4 over the loop's fastest of its 3 runs
    assert got["ratios"] == {"a": [1.0, 1.5, 4.0], "b": [2.0, 3.0, 8.0]}
    assert got["a"] == 1.5 and got["b"] == 3.0 and got["rounds"] == 3 and got["repeats"] == common.SHARE_REPEATS
