"""Targets and the ``BENCHMARKS.md`` report, both computed from ``results.json`` alone.

``python -m benchmarks.report`` rewrites ``BENCHMARKS.md`` from the stored results without measuring.
"""

from __future__ import annotations

import json
import math
import re
import statistics
from pathlib import Path
from typing import Any

from .common import BENCH_DIR, ROOT, fmt_s


def _get(d: dict[str, Any], path: str) -> Any:
    for part in path.split("."):
        if not isinstance(d, dict) or part not in d:
            return None
        d = d[part]
    return d


def _num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


#: (name, results path, comparison, goal, unit) of every performance target the suite checks.
TARGETS = (
    ("single run: hosmc / C (default: specialised, cached on disk)", "single_run.ratio_to_c", "<=", 1.1, "x"),
    ("single run: hosmc / C (first-class loop, specialize=False)", "single_run.ratio_to_c_first_class", "<=", 1.5,
     "x"),
    ("peers: hosmc's share of the C ceiling (worst configuration, default loop)", "peers.share_of_c_ceiling", ">=",
     0.9, ""),
    ("arm: hosmc / C (APID-TOSMC, default loop)", "arm.ratio_to_c", "<=", 1.2, "x"),
    ("arm: hosmc's share of the C ceiling (worst law, default loop)", "arm.share_of_c_ceiling", ">=", 0.8, ""),
    ("arm batch: parallel efficiency", "arm.batch.parallel_efficiency", ">=", 0.8, ""),
    ("crane: hosmc's share of the C ceiling (worst law, default loop)", "crane.share_of_c_ceiling", ">=", 0.8, ""),
    ("crane batch: parallel efficiency", "crane.batch.parallel_efficiency", ">=", 0.8, ""),
    ("batch: parallel efficiency", "batch.parallel_efficiency", ">=", 0.9, ""),
    ("batch: 10,000 runs wall time", "batch.wall_s", "<", 15.0, "s"),
    ("step latency: median", "step_latency_us.median", "<=", 2.0, "us"),
    ("step latency: p99.9", "step_latency_us.p999", "<=", 20.0, "us"),
    ("start-up with a warm cache: first simulate() in a new process (default loop)",
     "startup_s.default.cached_breakdown_median.first_run_s", "<=", 0.3, "s"),
    ("start-up with a warm cache: first simulate() in a new process, core install (no SciPy)",
     "startup_s.core_install.cached_breakdown_median.first_run_s", "<=", 0.3, "s"),
    ("start-up with a warm cache: the whole process to its first result", "startup_s.cached", "<", 2.0, "s"),
    ("implicit / explicit sign law, worst of four", "implicit_laws.worst_ratio", "<=", 1.5, "x"),
    ("3rd-order differentiator: extra ns per sample",
     "implicit_laws.estimator.levant_order3_super_twisting.extra_ns_per_sample", "<=", 100.0, "ns"),
    ("tune: a round / the batch engine on the same runs", "tune.round_over_batch", "<=", 1.2, "x"),
)


#: A key each section has had since its figures were renamed for the default loop's specialisation (``default``
#: = specialised and cached, ``first_class`` = ``specialize=False``): a section stored before has the same keys
#: with other meanings (``ratio_to_c`` was the first-class loop's), so its targets get no verdict.
LAYOUT_MARKERS = {"single_run": "ratio_to_c_first_class", "peers": "share_of_c_ceiling", "startup_s": "first_class",
                  "arm": "ratio_to_c_first_class", "crane": "share_of_c_ceiling_first_class"}


def goal_of(path: str) -> float:
    """The goal of the target on ``path`` (:data:`TARGETS`), for the text that explains it."""
    return next(g for _, p, _, g, _ in TARGETS if p == path)


def evaluate_targets(results: dict[str, Any]) -> list[dict[str, Any]]:
    """Each target with its measured value and whether it is met (``None``: not measured)."""
    out = []
    for name, path, op, goal, unit in TARGETS:
        sec = results.get(path.split(".")[0])
        marker = LAYOUT_MARKERS.get(path.split(".")[0])
        # a section that ran (no failure status) but lacks its marker was stored under the old meanings
        stale = bool(marker and isinstance(sec, dict) and sec.get("status", "ok") == "ok" and marker not in sec)
        v = None if stale else _get(results, path)
        met: bool | None = None
        if _num(v):
            met = {"<=": v <= goal, ">=": v >= goal, "<": v < goal}[op]
        if path == "batch.wall_s" and _num(v) and _get(results, "batch.runs") != 10_000:
            met = None  # quick mode runs fewer: no verdict on the 10,000-run target
        text = "not measured" if v is None else (f"{v:.3g} {unit}".strip() if _num(v) else str(v))
        if stale:
            text = "stored under the loops' former names: rerun the section"
        out.append(
            {"name": name, "path": path, "goal": f"{op} {goal:g} {unit}".strip(), "value": v, "value_text": text,
             "met": met}
        )  # fmt: skip
    return out


def _load(v: Any) -> str:
    return ", ".join(f"{x:.2f}" for x in v) if isinstance(v, list) else "n/a"


def _row(cells: list[Any]) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _table(header: list[str], rows: list[list[Any]]) -> list[str]:
    return [_row(header), _row(["---"] * len(header)), *(_row(r) for r in rows), ""]


def _spread(s: dict[str, Any] | None, scale: float = 1.0) -> str:
    if not s or not _num(s.get("median")):
        return "n/a"
    return f"{fmt_s(s['min'] * scale)} - {fmt_s(s['max'] * scale)} (IQR {fmt_s(s['q1'] * scale)} - {fmt_s(s['q3'] * scale)}, n={s['n']})"  # noqa: E501


def _x(v: Any, nd: int = 1) -> str:
    return f"{v:.{nd}f}x" if _num(v) else "n/a"


def _section_single(r: dict[str, Any]) -> list[str]:
    s = r.get("single_run") or {}
    if "timings" not in s:
        return ["## 1. Single run against the limit", "", f"Not available: {s.get('status', 'not run')}", ""]
    if "hf_run" not in s["timings"]:  # stored by the benchmark before its loops were renamed
        return ["## 1. Single run against the limit", "", "Not available: the stored results predate the default "
                "loop's specialisation; rerun `python -m benchmarks.run --only single`.", ""]  # fmt: skip
    t = s["timings"]
    steps = s["steps"]
    ns = s["ns_per_step"]
    L = [
        "## 1. Single run against the limit",
        "",
        f"Scenario: {s['scenario']} ({steps:,} steps). Median of {t['h_run']['n']} interleaved rounds "
        "(hosmc and C alternate, so a burst of load hits both). *Run* = what a caller waits for: "
        "`simulate()` end to end (validation, trace allocation, loop, result) against C's trace allocation + "
        "loop; *loop* = the compiled loop alone on both sides.",
        "",
    ]
    rows = [
        ["C reference (`" + s["c_compile_command"] + "`), 25 traces", fmt_s(s["c_reference_s"]),
         _spread(t["c_run"]), fmt_s(s["c_reference_loop_s"]), f"{ns['c_loop']:.0f}", "1.00x"],
        ["C reference, IAE only (no traces: the floor)", "", "", fmt_s(s["c_reference_iae_only_loop_s"]),
         f"{ns['c_iae_only_loop']:.0f}", _x(s["c_reference_iae_only_loop_s"] / s["c_reference_loop_s"], 2) + " (loop)"],
        ["hosmc, default (specialised, cached on disk)", fmt_s(s["hosmc_s"]), _spread(t["h_run"]),
         fmt_s(s["hosmc_loop_s"]), f"{ns['h_loop']:.0f}", _x(s["ratio_to_c"], 2)],
        ["hosmc, first-class loop (`specialize=False`)", fmt_s(s["hosmc_first_class_s"]),
         _spread(t["hf_run"]), fmt_s(s["hosmc_first_class_loop_s"]), f"{ns['hf_loop']:.0f}",
         _x(s["ratio_to_c_first_class"], 2)],
        ["hosmc, plain Python (`HOSMC_DISABLE_JIT=1`)", fmt_s(s["plain_python_s"]),
         _spread(t["plain_python_run_scaled"]), "", "", _x(s["plain_python_s"] / s["c_reference_s"], 0)],
    ]  # fmt: skip
    L += _table(["implementation", "run (median)", "run spread (min - max)", "loop (median)", "ns/step (loop)",
                 "run ratio to C"], rows)  # fmt: skip
    pp = s["plain_python"]
    L += [
        "* Ratios are medians over the rounds of hosmc / C within a round (the load on this shared machine "
        "drifts between rounds); ratios of the medians: run "
        f"{_x(s['ratio_of_medians']['run'], 2)} default, {_x(s['ratio_of_medians']['run_first_class'], 2)} "
        f"first-class; of the fastest repeats: {_x(s['ratio_of_minima']['run'], 2)} and "
        f"{_x(s['ratio_of_minima']['run_first_class'], 2)}. Loop-only ratios: default "
        f"{_x(s['ratio_loop_to_c_loop'], 2)}, first-class {_x(s['ratio_loop_to_c_loop_first_class'], 2)} of the "
        "C loop.",
        f"* Compiled hosmc is {_x(s['speedup_vs_plain_python'], 0)} faster than the same code as plain Python. "
        f"Plain Python: {pp['note']}; its IAE on that horizon equals the compiled one bit for bit: "
        f"{pp['iae_equal_to_compiled']}.",
        f"* Same work: IAE of every implementation = `{s['iae']['default']!r}` (hex `{s['iae_hex']['default']}`); "
        f"max |difference| = {s['iae_max_abs_diff']:.3g} (required <= 1e-9): "
        f"{'OK' if s['iae_match'] else 'MISMATCH'}.",
        f"* First call in this process: default {fmt_s(s['first_call_default_s'])} (its specialisation for this "
        f"plant and controller), first-class loop {fmt_s(s['first_call_first_class_s'])} (its cfunc kernels): "
        "each loads its machine code from the disk cache when the cache is warm and compiles it when it is not "
        "(after an edit of hosmc's code, for one); section 5 times a new process with a warm cache.",
        "",
    ]
    return L


_PEER_SHORT = {"opensmc": "against OpenSMC", "python_control": "against python-control (discrete)"}


def _section_peers(r: dict[str, Any]) -> list[str]:
    p = r.get("peers") or {}
    if "cases" not in p:
        return ["## 2. Against the peers", "", f"Not available: {p.get('status', 'not run')}", ""]
    if "share_of_c_ceiling" not in p:  # stored by the benchmark before its loops were renamed
        return ["## 2. Against the peers", "", "Not available: the stored results predate the default loop's "
                "specialisation; rerun `python -m benchmarks.run --only peers`.", ""]  # fmt: skip
    L = ["## 2. Against the peers", "", p["scenario"], ""]
    names = {
        "c_reference": "C reference (the same loop, `cc -O3`)",
        "hosmc": "hosmc, default (specialised, cached on disk)",
        "hosmc_first_class": "hosmc, first-class loop (`specialize=False`)",
        "opensmc": "OpenSMC `Simulator` (rk4)",
        "python_control": "python-control, discrete `nlsys` + RK4 inside",
        "python_control_continuous": "python-control, continuous `nlsys`, `input_output_response` (RK45)",
    }
    for c in p["cases"].values():
        L += [f"### {c['controller']}, Ts = {c['Ts']:g} s, {c['steps']:,} steps", ""]
        rows = []
        h = c["times"]["hosmc"]["median"]
        for impl, tt in c["times"].items():
            note = "" if tt["scale"] == 1.0 else f"measured on {tt['horizon_s']:g} s, scaled x{tt['scale']:g}"
            if impl == "python_control_continuous" and tt["scale"] != 1.0:
                note += " (a lower bound: its cost grows faster than the horizon once sliding starts)"
            sp = c["paired_speedups"].get(impl)
            speed = (
                f"{statistics.median(sp['default']):.0f}x / {statistics.median(sp['first_class']):.0f}x" if sp else ""
            )
            rows.append([names[impl], fmt_s(tt["median"]), _spread(tt), f"{c['steps_per_s'][impl]:,.0f}",
                         _x(tt["median"] / h, 1), speed, note])  # fmt: skip
        L += _table(["implementation", "10 s run (median)", "spread", "steps/s", "time / hosmc default",
                     "speed-up of hosmc default / first-class (paired)", "note"], rows)  # fmt: skip
        arows = []
        for impl, a in [("hosmc_first_class", c["agreement_first_class"]), *c["agreement"].items()]:
            arows.append([names[impl], "yes" if a["bit_identical"] else "no", f"{a['max_abs_dtheta']:.3g}",
                          f"{a['max_abs_dtheta_dot']:.3g}", f"{a['iae_rel_diff']:.3g}",
                          a.get("first_differing_sample_t") if a.get("first_differing_sample_t") is not None else "-",
                          a["samples"]])  # fmt: skip
        by_peer = "; ".join(f"{_PEER_SHORT[k]} {v:.2f} default, {c['share_of_c_ceiling_first_class_by_peer'][k]:.2f} "
                            "first-class" for k, v in c["share_of_c_ceiling_by_peer"].items())  # fmt: skip
        cp = c.get("c_share_paired")
        if cp is None:  # stored before the share was measured directly
            share = f"(speed-up / ceiling, i.e. C's time over hosmc's): {by_peer}."
        else:
            share = (f"(C's time over hosmc's, measured directly: the median over {cp['rounds']} interleaved rounds "
                     f"of C's run / hosmc's run in the same round, each the fastest of {cp.get('repeats', 2)} "
                     f"back-to-back runs): **{cp['default']:.2f}** default, "
                     f"{cp['first_class']:.2f} first-class. The same ratio from the speed-ups, (peer / hosmc) / "
                     f"(peer / C), where the peer's few runs enter twice: {by_peer}.")  # fmt: skip
        L += [f"The C reference gives hosmc's IAE bit for bit: {c['c_reference_iae_equal']}. Ceiling (the C loop's "
              f"paired speed-up): {_x(c['ceiling_vs_opensmc'], 0)} over OpenSMC, "
              f"{_x(c['ceiling_vs_python_control'], 0)} over python-control. hosmc's share of that ceiling "
              + share, ""]  # fmt: skip
        L += ["Trajectory against hosmc's (default loop), sample by sample:", ""]
        L += _table(["implementation", "bit-identical", "max abs d theta [rad]", "max abs d theta' [rad/s]",
                     "IAE rel. diff.", "first differing t [s]", "samples"], arows)  # fmt: skip
    L += [
        f"Headline ({p['headline_case']}): hosmc {fmt_s(p['hosmc_s'])}, OpenSMC {fmt_s(p['opensmc_s'])} "
        f"(**{_x(p['speedup_vs_opensmc'], 0)}**), python-control discrete {fmt_s(p['python_control_s'])} "
        f"(**{_x(p['speedup_vs_python_control'], 0)}**), python-control continuous "
        f"{fmt_s(p['python_control_continuous_s'])} ({_x(p['speedup_vs_python_control_continuous'], 0)}); "
        f"with the first-class loop (`specialize=False`, hosmc {fmt_s(p['hosmc_first_class_s'])}): "
        f"{_x(p['speedup_first_class_vs_opensmc'], 0)} and {_x(p['speedup_first_class_vs_python_control'], 0)}. "
        f"Speed-ups are the {p['speedup_note']}; the time columns are medians of separate blocks. The same loop "
        f"in C ({fmt_s(p['c_reference_s'])}) would be {_x(p['ceiling_vs_opensmc'], 0)} faster than OpenSMC and "
        f"{_x(p['ceiling_vs_python_control'], 0)} faster than python-control: the ceiling of any implementation. "
        f"hosmc's share of the ceiling in the worst configuration ({p['share_of_c_ceiling_case']}): "
        f"**{p['share_of_c_ceiling']:.2f}** (default); the first-class loop's worst "
        f"{p['share_of_c_ceiling_first_class']:.2f} ({p['share_of_c_ceiling_first_class_case']}).",
        "* Where the methods are the same (hosmc, OpenSMC, python-control discrete: zero-order hold, one RK4 "
        "step per sample, explicit-Euler controller state, the same operations) the trajectories are equal bit "
        "for bit, with one exception: OpenSMC's super-twisting law computes `abs(s) ** 0.5` (a `pow`) where "
        "hosmc computes `sqrt(abs(s))`; the two differ in the last bit for about 1 argument in 1,000, which "
        "shows as differences of about 1e-16 (a sign law can grow such a bit into a chattering-sized "
        "difference over a long run).",
        "* The continuous python-control loop is a different method: the control is not sampled (no "
        "zero-order hold) and RK45 chooses its own steps (`solve_ivp` defaults, rtol 1e-3); the table shows "
        "how far that moves the trajectory. With a sign law its cost grows with the chattering: the 10 s "
        "classic-SMC run took 340 s in a one-off trial on a 2-core machine (2026-12-13), which is why the suite "
        "runs it on a shorter horizon.",
        "",
    ]
    return L


def _arm_share(a: dict[str, Any]) -> list[str]:
    """The arm's share of the C ceiling per law and the worst law's against its target (measured directly where
    the results hold it, else from the speed-ups over OpenSMC)."""
    goal = goal_of("arm.share_of_c_ceiling")
    cases = a["opensmc"]
    if not all("c_share_paired" in c for c in cases.values()):  # stored before the share was measured directly
        per = "; ".join(f"{k} {c['speedup_vs_opensmc'] / c['ceiling_vs_opensmc']:.2f} default, "
                        f"{c['speedup_first_class_vs_opensmc'] / c['ceiling_vs_opensmc']:.2f} first-class"
                        for k, c in cases.items())  # fmt: skip
        return [f"hosmc's share of the C ceiling (target >= {goal:g}), from the speed-ups over OpenSMC only (these "
                f"results predate its direct measurement; OpenSMC's few runs enter it twice): {per}.", ""]
    cp = next(iter(cases.values()))["c_share_paired"]
    per = "; ".join(f"{k} **{c['share_of_c_ceiling']:.2f}** default, {c['share_of_c_ceiling_first_class']:.2f} "
                    f"first-class (from the speed-ups over OpenSMC: {c['share_of_c_ceiling_by_opensmc']:.2f}, "
                    f"{c['share_of_c_ceiling_first_class_by_opensmc']:.2f})" for k, c in cases.items())  # fmt: skip
    worst = a.get("share_of_c_ceiling")
    verdict = "" if not _num(worst) else (
        f" Worst law: {a['share_of_c_ceiling_law']}, **{worst:.2f}** (target >= {goal:g}: "
        f"{'met' if worst >= goal else f'missed by {goal - worst:.2f}'}); the first-class loop's worst "
        f"{a['share_of_c_ceiling_first_class']:.2f} ({a['share_of_c_ceiling_first_class_law']}).")  # fmt: skip
    return [f"hosmc's share of the C ceiling, per law: C's run time over hosmc's (1 = as fast as C), measured "
            f"directly as the median over {cp['rounds']} interleaved rounds of C's run / hosmc's run in the same "
            f"round, each side the fastest of {cp['repeats']} back-to-back runs (the method of the peers' section; "
            f"no OpenSMC run enters it): {per}.{verdict}", ""]


def _section_arm(r: dict[str, Any]) -> list[str]:
    a = r.get("arm") or {}
    title = "## 2b. The two-link arm: the vector loop against the limit and OpenSMC"
    if "laws" not in a:
        return [title, "", f"Not available: {a.get('status', 'not run')}", ""]
    if "ratio_to_c_first_class" not in a:  # stored by the benchmark before its loops were renamed
        return [title, "", "Not available: the stored results predate the default loop's specialisation on plants "
                "with several axes; rerun `python -m benchmarks.run --only arm`.", ""]  # fmt: skip
    text = re.sub(r":\w+:`([^`]+)`", r"`\1`", a["scenario"]).replace("``", "`")  # the docstring's reST roles
    L = [title, "", text + (f" **{a['note']}.**" if a.get("note") else ""), ""]
    rows = []
    for name, c in a["laws"].items():
        t, ns = c["timings"], c["ns_per_step"]
        rows += [
            [f"{name}: C reference (`{a['c_compile_command']}`)", fmt_s(t["c_run"]["median"]), _spread(t["c_run"]),
             fmt_s(t["c_loop"]["median"]), f"{ns['c_loop']:.0f}", "1.00x"],
            [f"{name}: C reference, IAE only (no traces)", "", "", fmt_s(t["c_iae_only_loop"]["median"]),
             f"{ns['c_iae_only_loop']:.0f}", ""],
            [f"{name}: hosmc, default loop", fmt_s(t["h_run"]["median"]), _spread(t["h_run"]),
             fmt_s(t["h_loop"]["median"]), f"{ns['h_loop']:.0f}", _x(c["ratio_to_c"], 2)],
            [f"{name}: hosmc, first-class loop (`specialize=False`)", fmt_s(t["hf_run"]["median"]),
             _spread(t["hf_run"]), fmt_s(t["hf_loop"]["median"]), f"{ns['hf_loop']:.0f}",
             _x(c["ratio_to_c_first_class"], 2)],
        ]  # fmt: skip
    L += _table(["implementation", "run (median)", "run spread", "loop (median)", "ns/step (loop)",
                 "run ratio to C (paired)"], rows)  # fmt: skip
    for name, c in a["laws"].items():
        L += [
            f"* {name}: {c['rounds']} interleaved rounds; loop-only ratios {_x(c['ratio_loop_to_c_loop'], 2)} "
            f"(default) and {_x(c['ratio_loop_to_c_loop_first_class'], 2)} (first-class). Same work: per-joint "
            f"IAE `{c['iae']['default']}` in every implementation to {c['iae_max_abs_diff']:.3g} (required <= "
            f"1e-9: {'OK' if c['iae_match'] else 'MISMATCH'}); bit-identical IAE: {c['iae_bit_identical']}, "
            f"final state: {c['q_final_bit_identical']}. First call in the process: default loop "
            f"{fmt_s(c['first_call_s']['default'])}, first-class {fmt_s(c['first_call_s']['first_class'])}.",
        ]
    L += [""]
    rows, arows = [], []
    for name, c in a["opensmc"].items():
        tt = c["times"]
        rows += [[name, fmt_s(tt["opensmc"]["median"]), fmt_s(tt["hosmc"]["median"]),
                  fmt_s(tt["hosmc_first_class"]["median"]), fmt_s(tt["c_reference"]["median"]),
                  f"{c['speedup_vs_opensmc']:.0f}x / {c['speedup_first_class_vs_opensmc']:.0f}x",
                  f"{c['ceiling_vs_opensmc']:.0f}x", f"{100 * c['opensmc_fraction_of_c']:.2f} %"]]  # fmt: skip
        g = c["agreement"]
        arows += [[name, "yes" if g["bit_identical"] else "no", ", ".join(f"{v:.3g}" for v in g["max_abs_dq"]),
                   ", ".join(f"{v:.3g}" for v in g["max_abs_dq_dot"]),
                   ", ".join(f"{v:.3g}" for v in g["iae_rel_diff"]),
                   g["first_differing_sample_t"] if g["first_differing_sample_t"] is not None else "-",
                   g["samples"]]]  # fmt: skip
    L += ["OpenSMC's `Simulator` (rk4) on its `TwoLinkArm` with per-joint laws (classic SMC from its surface and "
          "reaching laws; APID-TOSMC, which OpenSMC lacks, as hosmc's compiled step inside an OpenSMC `Controller`), "
          "against hosmc and the C loop (speed-ups: median over OpenSMC's repeats of its run / the runs right "
          "after it):", ""]  # fmt: skip
    L += _table(["law", "OpenSMC", "hosmc default", "hosmc first-class", "C reference",
                 "speed-up default / first-class", "C ceiling over OpenSMC", "OpenSMC's speed / C's"], rows)
    L += _arm_share(a)
    same = a["same_arm_as_opensmc"]
    L += [f"Trajectories against hosmc's (default loop), per joint (q1, q2); arm parameters equal to OpenSMC's "
          f"field by field: {same['equal']}.", ""]  # fmt: skip
    L += _table(["law", "bit-identical", "max abs dq [rad]", "max abs dq' [rad/s]", "IAE rel. diff.",
                 "first differing t [s]", "samples"], arows)  # fmt: skip
    L += [
        "* The same numerical method (zero-order hold, one RK4 step per sample, the same surface and reaching "
        "laws) but not the same operations: OpenSMC's plant solves `M q'' = tau - C q' - g` with LAPACK "
        "(`numpy.linalg.solve`) and its control multiplies `M v`, hosmc forms `F = -M^-1 h`, `G = M^-1` by its "
        "own LU and solves `G_n u = w`. The two differ in the last bits from the first step on; how far they "
        "drift apart over the run is how strongly the closed loop amplifies such a difference: "
        + "; ".join(f"{k} {'stays at rounding level' if max(g['agreement']['max_abs_dq']) <= 1e-12 else 'grows it'} "
                    f"(max {max(g['agreement']['max_abs_dq']):.2g} rad)" for k, g in a["opensmc"].items())
        + ".",
        "",
    ]
    b = a.get("batch") or {}
    if b.get("status") == "ok":
        one, many = b["configs"]["single_core"], b["configs"]["all_cores"]
        L += [f"Batch: {b['runs']:,} Monte Carlo runs of the arm under per-joint APID-TOSMC (true link masses within "
              "+-20 %, initial angles within +-0.1 rad) through `hosmc.batch.run_batch(setups, workers=N)`, each "
              "configuration in a fresh process, timed after a warm-up batch that compiles the kernels"
              + (f" (**{b['note']}**)" if b.get("note") else "") + ":", ""]  # fmt: skip
        L += _table(["workers", "wall (median)", "steps/s", "warm-up (compile)", "building setups", "runs ok"], [
            ["1", fmt_s(one["wall"]["median"]), f"{b['single_core_steps_per_s']:,.0f}", fmt_s(one["warmup_compile_s"]),
             fmt_s(one["setups_build_s"]), one["runs_ok"]],
            [str(b["cores"]), fmt_s(many["wall"]["median"]), f"{b['steps_per_s']:,.0f}",
             fmt_s(many["warmup_compile_s"]), fmt_s(many["setups_build_s"]), many["runs_ok"]],
        ])  # fmt: skip
        L += [f"Parallel efficiency: **{b['parallel_efficiency']:.2f}**.", ""]
    else:
        L += [f"Batch: {b.get('status', 'not run')}.", ""]
    d = a.get("dynamics")
    if d:
        L += [f"The plant's share of a sample: one evaluation of the arm's dynamics (`M, h, B`, LU of `M`, `F` and "
              f"`G`; {d['per_sample']} a sample: the nominal model and four RK4 stages) costs "
              f"{d['hosmc_ns']['median']:.0f} ns in hosmc's kernel and {d['c_ns']['median']:.0f} ns in C "
              f"({_x(d['ratio'], 1)}; {d['calls']:,} calls, medians of {d['hosmc_ns']['n']}).", ""]  # fmt: skip
    return L


def _section_crane(r: dict[str, Any]) -> list[str]:
    c = r.get("crane") or {}
    title = "## 2c. The overhead crane: hierarchical sliding modes against OpenSMC"
    if "runs" not in c:
        return [title, "", f"Not available: {c.get('status', 'not run')}", ""]
    text = re.sub(r":\w+:`([^`]+)`", r"`\1`", c["scenario"]).replace("``", "`")
    L = [title, "", text + (f" **{c['note']}.**" if c.get("note") else ""), ""]
    names = {"aggregated_hsmc": "aggregated", "incremental_hsmc": "incremental", "combining_hsmc": "combining"}
    keys = ("rmse", "settling_time", "overshoot", "position_overshoot", "control_effort", "max_swing_deg",
            "residual_swing_deg", "residual_swing_max_deg")  # fmt: skip
    fmts = ("{:.2f}", "{:.2f}", "{:.1f}", "{:.1f}", "{:.0f}", "{:.1f}", "{:.2f}", "{:.2f}")

    def cells(m: dict[str, float]) -> list[str]:
        return [f.format(m[k]) if k in m and _num(m[k]) else ("inf" if m.get(k) in (math.inf, "inf") else "-")
                for k, f in zip(keys, fmts, strict=True)]  # fmt: skip

    header = ["controller", "source", "RMSE", "settling [s]", "overshoot [%]", "position overshoot [%]",
              "effort [N^2 s]", "max swing [deg]",
              "residual swing, RMS [deg]", "residual swing, max [deg]"]  # fmt: skip
    T_long = f"{max(c['horizons']):g}"
    for run, what in (("paper/nominal", f"the published table's gains (`{c['configs']['paper']['source']}`), nominal"),
                      ("script/nominal", f"the script's gains (`{c['configs']['script']['source']}`), nominal"),
                      ("script/force", "the script's gains, d on the force (OpenSMC's Python semantics)"),
                      ("script/matlab", "the script's gains, OpenSMC: d on every state derivative (its MATLAB "
                                        "semantics); hosmc: d on both accelerations only")):  # fmt: skip
        if run not in c["runs"]:
            continue
        rows = []
        for law, row in c["runs"][run].items():
            if run == "paper/nominal" and T_long == "15":
                rows.append([names[law], "published (OpenSMC, MATLAB)", *cells(c["published"][law])])
            for T in sorted(row["metrics"], key=float, reverse=True):
                m = row["metrics"][T]
                rows.append([names[law], f"OpenSMC (Python), T = {T} s", *cells(m["opensmc"])])
                rows.append([names[law], f"hosmc, T = {T} s", *cells(m["hosmc"])])
        L += [f"**{what}**:", ""] + _table(header, rows)
    arows = []
    for run, laws in c["runs"].items():
        for law, row in laws.items():
            g = row["agreement"]
            growth = ", ".join(f"{v:.1e} ({k} s)" for k, v in g["max_abs_dx_up_to_t"].items())
            status = row["hosmc_status"]
            if status != "ok":
                status += f" at t = {row['hosmc_t_end']:.3f} s"
            arows.append([run, names[law], status, "yes" if g["bit_identical"] else "no",
                          f"{g['max_abs_dx']:.2e}", f"{g['max_abs_dtheta']:.2e}", f"{g['max_abs_du']:.2e}",
                          "-" if g["first_differing_sample_t"] is None else f"{g['first_differing_sample_t']:g}",
                          growth])  # fmt: skip
    L += ["Trajectories, hosmc against OpenSMC sample by sample (max over the run of the absolute differences; the "
          "position difference's growth as max |dx| up to the time given):", ""]  # fmt: skip
    L += _table(["run", "law", "hosmc status", "bit-identical", "max abs dx [m]", "max abs dtheta [rad]",
                 "max abs du [N]", "first differing t [s]", "max abs dx up to t"], arows)  # fmt: skip
    if c.get("implicit"):
        irows = []
        for law, row in c["implicit"].items():
            for disc in ("explicit", "implicit"):
                m = row[disc]
                irows.append([names[law], disc, m["status"], *cells(m)[:2], f"{m['chattering_index']:.3g}",
                              f"{m['max_abs_S_last_20pc']:.2e}"])  # fmt: skip
        L += [f"What OpenSMC has not: the implicit discretisation of the sign law (`discretization = \"implicit\"`, "
              f"`docs/hierarchical_smc.md`), hosmc alone, the script's gains, nominal, T = {T_long} s; chattering "
              "index: MATLAB's `sum |du| / T` [N/s]:", ""]  # fmt: skip
        L += _table(["law", "sign law", "status", "RMSE", "settling [s]", "chattering index [N/s]",
                     "max abs S over the last 20 %"], irows)  # fmt: skip
    L += _crane_speed(c, names)
    L += CRANE_NOTES
    return L


def _section_batch(r: dict[str, Any]) -> list[str]:
    b = r.get("batch") or {}
    L = ["## 3. Batch throughput", ""]
    if b.get("status") != "ok":
        return [*L, f"Not measured: {b.get('status', 'not run')}.", ""]
    one, many = b["configs"]["single_core"], b["configs"]["all_cores"]
    L += [
        f"{b['runs']:,} Monte Carlo runs of the setpoint scenario (10 s at Ts = 1e-3, {b['steps_per_run']:,} steps "
        "each; true cart mass, pole mass and length within +-20 %, initial angle in [pi/16, 3 pi/16]) through "
        "`hosmc.batch.run_batch(setups, workers=N)`; each configuration in a fresh process, timed after a "
        "warm-up batch that compiles the kernels. The wall time is the `run_batch` call alone (packing, simulation, "
        "metrics); building the setups (`prepare`) and the warm-up are listed separately."
        + (f" **{b['note']}.**" if b.get("note") else ""),
        "",
    ]
    rows = [
        ["1 core", fmt_s(one["wall"]["median"]), _spread(one["wall"]), f"{b['single_core_steps_per_s']:,.0f}",
         fmt_s(one["warmup_compile_s"]), fmt_s(one["setups_build_s"]), one["runs_ok"]],
        [f"{b['cores']} cores", fmt_s(many["wall"]["median"]), _spread(many["wall"]), f"{b['steps_per_s']:,.0f}",
         fmt_s(many["warmup_compile_s"]), fmt_s(many["setups_build_s"]), many["runs_ok"]],
    ]  # fmt: skip
    L += _table(["workers", "wall (median)", "spread", "steps/s", "warm-up (compile)", "building setups", "runs ok"],
                rows)  # fmt: skip
    L += [f"Parallel efficiency: **{b['parallel_efficiency']:.2f}** (steps/s on {b['cores']} cores / "
          f"({b['cores']} x steps/s on 1 core)).", ""]  # fmt: skip
    return L


def _section_study(r: dict[str, Any]) -> list[str]:
    s = r.get("million_study") or {}
    L = ["## 3a. A study at a million runs", ""]
    if s.get("status") != "ok":
        return [*L, f"Not measured: {s.get('status', 'not run')}.", ""]
    c = s["configs"]
    L += [
        f"`{s['study']}` (10^6 draws of the setpoint scenario under parameter spread, sensor noise and an actuator "
        "fault, one controller) swept by `hosmc.study.run_sweep` on its first draws (local backend, no plots, "
        f"chunks of {c['all_cores']['chunk_size']:,} runs), each "
        "configuration in a fresh process after a warm-up sweep; the wall time covers the simulation, the chunk "
        f"files, the streamed `runs.parquet` and the summary. **{s['note']}.**",
        "",
    ]
    rows = [[f"{v['draws']:,}", v["workers"], fmt_s(v["wall_s"]), f"{v['runs_per_s']:,.0f}",
             f"{v['runs_per_s'] / v['workers']:,.0f}", f"{v['peak_rss_mb']:.0f}", f"{v['output_mb']:.1f}"]
            for v in (c["one_worker"], c["all_cores_small"], c["all_cores"])]  # fmt: skip
    L += _table(["draws", "workers", "wall", "runs/s", "runs/s/core", "peak RSS [MB]", "output [MB]"], rows)
    L += [
        f"Runs per second per core on {s['cores']} cores: **{s['runs_per_s_per_core']:,.0f}** (parallel efficiency "
        f"{s['parallel_efficiency']:.2f}); peak RSS {s['peak_rss_mb']:.0f} MB for {c['all_cores']['draws']:,} draws "
        f"and {s['peak_rss_mb_small']:.0f} MB for {c['all_cores_small']['draws']:,} "
        f"(ratio {s['peak_rss_ratio_large_to_small']:.2f}). Validating each sample before the sweep: "
        f"{1e3 * s['validation_s_per_sample']:.2f} ms. At this rate the whole study takes "
        f"{s['projected_full_study_s'] / 3600:.1f} h here (validation included); 10^8 runs in one hour need "
        f"**{s['cores_for_1e8_in_1h']:,.0f} such cores**, 10^6 runs in one minute {s['cores_for_1e6_in_1min']:,.0f}.",
        "",
    ]
    return L


def _section_latency(r: dict[str, Any]) -> list[str]:
    s = r.get("step_latency_us") or {}
    if "all_us" not in s:
        return ["## 4. Real-time step latency", "", f"Not available: {s.get('status', 'not run')}", ""]
    a, k, tm = s["all_us"], s["kernel_direct_us"], s["timer_overhead_us"]
    sh = s["share_of_period"]
    L = [
        "## 4. Real-time step latency",
        "",
        f"`hosmc.realtime.RealtimeController` ({s['controller']}, Ts = {s['Ts']:g} s), one `step(t, x, x_dot)` per "
        f"sample over {s['calls']:,} calls, fed the measurements of the paper's run; each call timed with "
        f"`perf_counter_ns` (timer pair itself: median {tm['median']:.3f} us, included). Controls equal "
        f"`simulate()`'s bit for bit: {s['controls_match_simulate']}.",
        "",
    ]
    rows = [
        ["`RealtimeController.step`", f"{a['median']:.3f}", f"{a['p90']:.3f}", f"{a['p99']:.3f}", f"{a['p999']:.3f}",
         f"{a['max']:.1f}"],
        ["compiled kernel called directly", f"{k['median']:.3f}", f"{k['p90']:.3f}", f"{k['p99']:.3f}",
         f"{k['p999']:.3f}", f"{k['max']:.1f}"],
    ]  # fmt: skip
    L += _table(["call", "median [us]", "p90", "p99", "p99.9", "max"], rows)
    L += [
        f"Uninstrumented mean: {s['mean_uninstrumented_us']:.3f} us per step. Share of the period: 1 kHz "
        f"{100 * sh['1kHz_median']:.3f} % (median), {100 * sh['1kHz_p999']:.3f} % (p99.9); 10 kHz "
        f"{100 * sh['10kHz_median']:.2f} % (median), {100 * sh['10kHz_p999']:.2f} % (p99.9). Building the "
        f"controller (compiling its kernel) took {fmt_s(s['build_s'])}.",
        "",
    ]
    return L


def _section_export_c(r: dict[str, Any]) -> list[str]:
    s = r.get("export_c") or {}
    head = "## 4e. The exported C step (`hosmc export-c`)"
    if "controllers" not in s:
        return [head, "", f"Not available: {s.get('status', 'not run')}", ""]
    L = [
        head,
        "",
        "Each controller's step over the inputs it saw in a `hosmc.simulate` run (10,000 samples of the setpoint "
        f"scenario at Ts = 1e-3 s); median ns per call of {s['rounds']} interleaved rounds, each the fastest of "
        "several passes over the samples (`benchmarks/export_c.py`). C: `NAME_step` compiled with "
        f"`{' '.join(s['cflags'])}` and timed by a C loop; *model*: `NAME_step_model` (pendulum model compiled in); "
        "numba in the loop: the njit step inlined into a compiled loop (as `specialize=True`) and the cfunc kernel "
        "through its pointer (as the default loop); from Python: one call per sample from a Python loop (njit "
        "dispatch, and the exported library through ctypes). Ratios are medians over rounds of each / C `NAME_step`."
        + (f" Run on {s['date']}; load average (1, 5, 15 min) at start {_load(s['load_average_at_start'])}, at end "
           f"{_load(s['load_average_at_end'])} on the shared 2-core machine." if "load_average_at_start" in s else ""),
        "",
    ]
    rows = []
    for n, v in s["controllers"].items():
        t, q = v["ns_per_call"], v["ratio_to_c_step"]
        o = v["ops_step"]
        rows.append([
            f"`{n}`", f"{t['c_step']['median']:.1f}", f"{t['c_step_model']['median']:.1f}",
            f"{t['c_step_float']['median']:.1f}",
            f"{t['numba_inlined_loop']['median']:.1f} ({q['numba_inlined_loop']:.2f}x)",
            f"{t['numba_pointer_loop']['median']:.1f} ({q['numba_pointer_loop']:.2f}x)",
            f"{t['numba_from_python']['median']:.0f} ({q['numba_from_python']:.0f}x)",
            f"{t['ctypes_from_python']['median']:.0f} ({q['ctypes_from_python']:.0f}x)",
            f"{o['add_sub']} / {o['mul']} / {o['div']} / {o['calls']} / {o['compare']}",
        ])  # fmt: skip
    L += _table(["controller", "C step", "C step + model", "C float", "numba, inlined loop", "numba, pointer loop",
                 "numba from Python", "ctypes from Python", "ops: +- / * / div / calls / cmp"], rows)  # fmt: skip
    L += [
        "The float variant (`-DNAME_USE_FLOAT`) in the closed loop of the full setpoint scenario against hosmc's "
        "double run (the bound the test suite checks: |d theta| <= the scenario's settle_tol 0.01 rad, metrics "
        "within 2 %):",
        "",
    ]
    frows = [
        [f"`{n}`", f"{v['float_deviation']['max_abs_dtheta_rad']:.3g}",
         *[f"{v['float_deviation'][f'{k}_rel_diff']:.3g}" for k in ("IAE", "ITAE", "ISE")]]
        for n, v in s["controllers"].items()
    ]  # fmt: skip
    L += _table(["controller", "max abs d theta [rad]", "IAE rel. diff.", "ITAE rel. diff.", "ISE rel. diff."], frows)
    return L


def _section_hil(r: dict[str, Any]) -> list[str]:
    s = r.get("hil_loop") or {}
    title = "## 4d. Real-time loop over UDP (loopback)"
    if "runs" not in s:
        return [title, "", f"Not available: {s.get('status', 'not run')}", ""]
    L = [
        title,
        "",
        f"`hosmc hil`: the plant (`PlantServer`) in one process, the controller (`ControlClient` with a "
        f"`RealtimeController`, {s['controller']}) in another, on 127.0.0.1; the paper's {s['scenario']} case for "
        f"{s['duration_s']:g} s per run (`python -m benchmarks.run --only hil`). *lock-step*: "
        "a 1 s timeout that only a lost packet reaches, so every sample waits for its control and the trajectory "
        "is checked against `simulate()`; *deadline*: a timeout of one period, after which the plant holds the "
        "last command (the lost share is what a hard deadline would drop). Jitter is the lateness of the sample "
        "instants; a deadline miss is a sample finished after the next sample instant (docs/hil.md). The load "
        f"average (1 min) before and after each run is the machine's ({s['cores']} cores, shared with other work).",
        "",
    ]
    def trio(d: dict[str, float]) -> str:
        return f"{d['p50']:.0f} / {d['p99']:.0f} / {d['max']:.0f}"

    rows = []
    for x in s["runs"]:
        eq = {True: "yes", False: "**no**", None: "-"}[x.get("equals_simulate")]
        rows.append([
            f"{x['rate_hz']:,} Hz", x["mode"], f"{x['samples']:,}", f"{100 * x['miss_share']:.1f} %",
            trio(x["jitter_us"]), trio(x["latency_us"]), trio(x["plant_work_us"]) if "plant_work_us" in x else "-",
            f"{x['lost']} ({100 * x['lost_share']:.2f} %)", f"{x['wall_s']:.2f}", eq,
            f"{x['load_before'][0]:.2f} / {x['load_after'][0]:.2f}",
        ])  # fmt: skip
    L += _table(
        ["rate", "timeout", "samples", "deadline misses", "jitter p50 / p99 / max [us]",
         "round trip p50 / p99 / max [us]", "plant work p50 / p99 / max [us]", "lost", "wall [s]", "= simulate()",
         "load before / after"],
        rows,
    )  # fmt: skip
    L += [
        "Reading the table: a sample costs the plant's own work plus the round trip; compare their sum with the "
        "period (1,000 us at 1 kHz, 100 us at 10 kHz). Every sample needs both processes to run in turn, so with "
        "a load above the core count they queue behind other work and the tails of the round trip are the "
        "scheduler's. In lock-step a slow round trip delays the samples after it until the schedule catches up; "
        "a run whose mean cost per sample exceeds the period never catches up (its wall time exceeds its "
        "duration). With a one-period deadline the late samples take the fallback instead.",
        "",
    ]
    return L


def _section_implicit(r: dict[str, Any]) -> list[str]:
    s = r.get("implicit_laws") or {}
    if "laws" not in s:
        return ["## 4b. Implicit against explicit sign laws", "", f"Not available: {s.get('status', 'not run')}", ""]
    L = [
        "## 4b. Implicit against explicit sign laws",
        "",
        f"Each sign law on the setpoint scenario ({s['steps']:,} steps, `specialize=True`), explicit and implicit "
        f"alternating in each of {s['rounds']} rounds; ratio = median over rounds of implicit / explicit run time "
        "(`benchmarks/implicit.py`; the laws in docs/implicit.md).",
        "",
    ]
    rows = [
        [f"`{n}`", fmt_s(v["explicit_s"]["median"]), fmt_s(v["implicit_s"]["median"]), f"{v['ratio']:.3f}",
         f"{v['extra_ns_per_step']:+.1f}"]
        for n, v in s["laws"].items()
    ]  # fmt: skip
    L += _table(["law", "explicit", "implicit", "implicit / explicit", "extra ns per step"], rows)
    est = s.get("estimator") or {}
    if est:
        L += [
            "The estimator stage (`[estimator]`, a Levant differentiator of the measured angle instead of the "
            "measured velocity), 10,000 samples at Ts = 1e-3 s, state feedback and output feedback alternating:",
            "",
        ]
        erows = []
        for n, v in est.items():
            if "ratio" in v:
                erows.append([f"`{n}`", fmt_s(v["state_s"]["median"]), fmt_s(v["estimated_s"]["median"]),
                              f"{v['ratio']:.3f}", f"{v['extra_ns_per_sample']:+.1f}"])  # fmt: skip
            else:
                erows.append([f"`{n}`", v.get("status", "?"), "", "", ""])
        L += _table(["case", "state feedback", "output feedback", "ratio", "extra ns per sample"], erows)
    return L


def _section_tune(r: dict[str, Any]) -> list[str]:
    t = r.get("tune") or {}
    L = ["## 4c. Tuning throughput", ""]
    if t.get("status") != "ok":
        return [*L, f"Not measured: {t.get('status', 'not run')}.", ""]
    w = t["wall"]
    L += [
        f"`hosmc tune` on the shipped motor study (`studies/tune_motor.toml`): a round of "
        f"{t['candidates_per_round']} candidates x {t['draws']} training draws = {t['runs_per_round']} runs "
        f"({t['steps_per_round']:,} steps), {t['rounds']} interleaved rounds, {t['cores']} threads unless stated "
        "(`benchmarks/tune.py`; `python -m benchmarks.run --only tune`). Every way of doing the work gives the "
        f"same cost for every candidate, bit for bit: **{t['same_costs']}**."
        + (f" Measured on {t['date']}, load average {_load(t['load_average_at_start_end'][0])} at the start."
           if t.get("date") else "")
        + (f" **{t['note']}.**" if t.get("note") else ""),
        "",
    ]
    names = {
        "round": "a round of `hosmc tune`: one batch call of all candidates",
        "round_1_core": "the same on one thread",
        "per_candidate": "one batch call per candidate",
        "batch": "`run_batch` alone on the same prepared runs (the floor)",
        "simulate_loop": "a Python loop of `hosmc.simulate` + `metrics.evaluate`",
    }
    rows = [[n, fmt_s(w[k]["median"]), _spread(w[k]), f"{t[k + '_evals_per_s']:.1f}", f"{t[k + '_runs_per_s']:,.0f}"]
            for k, n in names.items()]  # fmt: skip
    L += _table(["the same 64 runs as", "wall (median)", "spread", "candidates/s", "runs/s"], rows)
    L += [
        f"* Ratios (medians of the per-round ratios): a round is **{t['speedup_round_vs_simulate_loop']:.2f}x** "
        f"faster than the loop of `simulate` calls and costs **{t['round_over_batch']:.3f}x** the batch engine "
        f"alone; one call per candidate costs {t['per_candidate_over_round']:.3f}x one call per round; "
        f"{t['cores']} threads are {t['parallel_speedup_round']:.2f}x one thread (the two cores are shared with "
        "other work).",
        f"* `tune()` end to end with a budget of {t['tune_budget']} (Optuna's CMA-ES sampler and SQLite storage, "
        f"the held-out evaluation, the summary files): {fmt_s(w['tune']['median'])}, "
        f"{t['tune_trials_per_s']:.1f} trials/s; one trial costs {t['tune_trial_over_round_candidate']:.2f}x one "
        "candidate of a round (the sampler, the storage, parsing the draws and the final evaluations are the rest).",
    ]
    if "dask_over_round" in t:
        d = t["dask_start"]
        L += [
            f"* The same round on a Dask LocalCluster of {t['dask_workers']} single-threaded worker processes "
            f"(`hosmc tune --backend dask`, one chunk of draws x candidates per worker): "
            f"{fmt_s(w['dask_round']['median'])}, **{t['dask_over_round']:.2f}x** the local batch on the same runs "
            f"({t['dask_round_runs_per_s']:,.0f} runs/s); the cluster started in {d['cluster_start_s']:.1f} s and "
            f"its first round (imports and preparing the draws on the workers) took {d['first_round_s']:.1f} s.",
        ]
    return [*L, ""]


def _section_startup(r: dict[str, Any]) -> list[str]:
    s = r.get("startup_s") or {}
    if "default" not in s:
        return ["## 5. Start-up", "", f"Not available: {s.get('status', 'not run')}", ""]
    L = [
        "## 5. Start-up",
        "",
        f"Fresh `python` process to the first finished run of the paper's scenario (10 s at Ts = 1e-4). {s['note']}.",
        "",
        "`arm_default`, `arm_first_class`: the two-link arm of section 2b (APID-TOSMC per joint, 10 s at Ts = 1e-3), "
        "a plant with several axes. `core_install`: the default case in a fresh venv holding only the core "
        "dependencies (numpy, numba, rocket-fft at this environment's versions), without SciPy."
        + (f" The core install did not run: {s['core_install']['status']}." if "status" in s.get("core_install", {})
           else ""),
        "",
    ]
    rows = []
    for name in ("default", "first_class", "specialized", "arm_default", "arm_first_class", "core_install"):
        if name not in s:
            continue
        d = s[name]
        if "cached_breakdown_median" not in d:  # a case that did not run (the core install needs pip)
            continue
        b = d["cached_breakdown_median"]
        rows.append([name, fmt_s(d["cold_s"]), fmt_s(d["cached_s"]), _spread(d["cached"]), fmt_s(b["import_s"]),
                     fmt_s(b["first_run_s"]), fmt_s(b["loop_s"])])  # fmt: skip
    L += _table(["loop", "cold (empty cache)", "cached (median)", "cached spread", "import hosmc (cached)",
                 "first simulate() (cached)", "of which loop"], rows)  # fmt: skip
    d = s["default"]
    L += ["", f"hosmc keys numba's disk cache by a fingerprint of its own sources, so the cold start is also what "
              f"the first process after any edit of the package pays: {fmt_s(d['cold_s'])} for the default loop "
              f"against {fmt_s(d['cached_s'])} once cached. An edit never runs machine code compiled from the "
              "code before it.", ""]  # fmt: skip
    pc = s.get("plant_change")
    if pc:
        L += [f"A user plant in its own file, edited between two processes: the first process after the edit takes "
              f"{fmt_s(pc['after_edit_s'])} ({fmt_s(pc['compile_after_edit_s'])} more than with its loop cached, "
              f"{fmt_s(pc['cached_s'])}: the compilation of the new plant's specialised loop); the next one "
              f"{fmt_s(pc['cached_after_edit_s'])}.", ""]  # fmt: skip
    fl = s.get("numba_floor_s")
    if fl:
        L += [f"Any process pays {fmt_s(fl['median'])} before its first cached numba function returns (numba's "
              "import, compiler and extension start-up, one trivial function loaded from disk)."]
        if "after_import_s" in fl:
            first, loop = d["cached_breakdown_median"]["first_run_s"], d["cached_breakdown_median"]["loop_s"]
            L[-1] += (f" Of it, `import numba` takes {fmt_s(fl['import_numba_s'])}; the rest, "
                      f"{fmt_s(fl['after_import_s'])}, comes after the import: the `numba_extensions` entry points of "
                      f"the installed packages ({fmt_s(fl['extensions_s'])}; rocket-fft, which imports `scipy.fft` "
                      f"when SciPy is installed) and numba's typing and target set-up at its first call "
                      f"({fmt_s(fl['first_cached_call_s'])}). A first `simulate()` after `import hosmc` pays that "
                      f"part too: of its {fmt_s(first)}, {fmt_s(fl['after_import_s'])} is numba's and "
                      f"{fmt_s(loop)} the loop, which leaves {fmt_s(max(first - fl['after_import_s'] - loop, 0.0))} "
                      "for hosmc's own work (validation, loading its cached loop, the result).")  # fmt: skip
        L.append("")
    return L


def _section_memory(r: dict[str, Any]) -> list[str]:
    b = r.get("batch") or {}
    L = ["## 6. Memory", ""]
    if b.get("status") != "ok":
        return [*L, f"Not measured (needs the batch engine): {b.get('status', 'not run')}.", ""]
    many = b["configs"]["all_cores"]
    small = b["configs"]["all_cores_small"]
    rows = [
        [f"{c['runs']:,}", f"{c['steps']:,}", f"{c['peak_rss_mb']:.0f}", f"{c['rss_mb_after_compile']:.0f}",
         f"{c['batch_rss_increase_mb']:.0f}", f"{c['peak_rss_mb_incl_compile']:.0f}", f"{c['rss_mb_after_setups']:.0f}"]
        for c in (small, many)
    ]  # fmt: skip
    L += _table(["runs", "steps", "peak RSS during the batch [MB]", "RSS before it [MB]", "added by the batch [MB]",
                 "peak incl. compilation [MB]", "RSS after building the setups [MB]"], rows)  # fmt: skip
    traces_mb = many["steps"] * 25 * 8 / 2**20
    only = (
        "" if many.get("peak_rss_is_batch_only") else " (the peak mark could not be reset: peaks include compilation)"
    )
    L += [
        f"{many['runs'] // small['runs']}x the runs x steps, {b['peak_rss_ratio_large_to_small']:.2f}x the peak RSS"
        f"{only}. The full traces of all {many['runs']:,} runs would take {traces_mb:,.0f} MB. Peak RSS of the "
        f"1-core batch: {b['peak_rss_mb_single_core']:.0f} MB. The peak is measured from `VmHWM` after resetting "
        "it once the kernels are compiled, so it is the batch's own.",
        "",
    ]
    return L


def _section_targets(r: dict[str, Any]) -> list[str]:
    rows = []
    for t in r.get("targets", []):
        verdict = {True: "met", False: "**missed**", None: "n/a"}[t["met"]]
        rows.append([t["name"], t["goal"], t["value_text"], verdict])
    return ["## Targets", "", *_table(["target", "goal", "measured", "verdict"], rows)]


def _section_limits(r: dict[str, Any]) -> list[str]:
    """Why each missed target is missed: what the limit is, from the figures above."""
    s, p, b = r.get("single_run") or {}, r.get("peers") or {}, r.get("batch") or {}
    missed = {t["path"] for t in r.get("targets", []) if t["met"] is False}
    L = ["## Where a target is missed: the limit and why", ""]
    if not missed:
        L += ["Every measured target is met.", ""]
    L += [
        "Every target verdict uses the figure named in the table; where another estimator of the same "
        "figure (ratio of medians, of minima) disagrees, it is said below.",
        "",
    ]
    single_missed = "single_run.ratio_to_c" in missed or "single_run.ratio_to_c_first_class" in missed
    # "borderline": met by the paired median, but not by every estimator of the ratio
    borderline = bool(s.get("ratio_of_minima")) and bool(s.get("ratio_of_medians")) and max(
        s["ratio_of_minima"]["run"], s["ratio_of_medians"]["run"]) > goal_of("single_run.ratio_to_c")
    if (single_missed or borderline) and "ratio_to_c_first_class" in s:
        mins = s["ratio_of_minima"]
        head = "" if single_missed else "Met, but borderline: "
        L += [
            f"* **{head}Single run: hosmc / C = {s['ratio_to_c']:.2f} (default: specialised, cached on disk), "
            f"{s['ratio_to_c_first_class']:.2f} (first-class loop), paired medians; ratio of the medians "
            f"{s['ratio_of_medians']['run']:.2f} and {s['ratio_of_medians']['run_first_class']:.2f}.** The loops "
            f"alone: {s['ratio_loop_to_c_loop']:.2f}x and {s['ratio_loop_to_c_loop_first_class']:.2f}x the C loop "
            f"(fastest repeats: {mins['loop']:.2f}x and {mins['loop_first_class']:.2f}x; end to end "
            f"{mins['run']:.2f}x and {mins['run_first_class']:.2f}x). "
            f"Outside the loop `simulate()` spends {fmt_s(s['hosmc_s'] - s['hosmc_loop_s'])} (validation, "
            "allocating 25 trace arrays of 100,001 samples, assembling the result) where C spends "
            f"{fmt_s(s['c_reference_s'] - s['c_reference_loop_s'])} allocating the same traces (neither fills "
            "them: each loop writes every row it reports). "
            "The first-class loop's extra cost is its plant interface: it calls F and G through function pointers "
            "(which is what lets it compile once and serve every plant), so G cannot share F's sine and cosine "
            "and every RK4 stage computes one more `cos`, five a step; the default loop inlines both and computes "
            "one `sincos` per stage. The rest of the spread is the load on this shared machine.",
        ]
    if "peers.share_of_c_ceiling" in missed:
        case = p["cases"][p["share_of_c_ceiling_case"]]
        osps = case["steps_per_s"]["opensmc"]
        L += [
            f"* **Peers: hosmc's share of the C ceiling is {p['share_of_c_ceiling']:.2f} in the worst configuration "
            f"({p['share_of_c_ceiling_case']}; required >= {goal_of('peers.share_of_c_ceiling'):g}).** There hosmc "
            f"runs the loop in {fmt_s(case['times']['hosmc']['median'])} against C's "
            f"{fmt_s(case['times']['c_reference']['median'])} (medians of separate blocks); the share is "
            + ("the paired speed-up over each peer divided by C's, measured right after the same peer runs ("
               if "c_share_paired" not in case else
               "C's time over hosmc's in interleaved rounds (from the speed-ups over each peer: ")
            + "; ".join(f"{_PEER_SHORT[k]} {v:.2f}" for k, v in case["share_of_c_ceiling_by_peer"].items())
            + "). The ceiling itself is set by the arithmetic every implementation must do: five evaluations of "
            "the pendulum (a `sincos` each) per RK4 step, plus writing the traces; the peers are at their best "
            f"here (the user plant and laws written for them use `math` on floats; OpenSMC runs {osps:,.0f} "
            "steps/s), so a share below 1 is hosmc's own cost over the C loop, as in section 1; the fixed cost of a "
            "`simulate()` call (validation, result assembly) is the same at Ts = 1e-3 (10,000 steps) as at 1e-4 "
            "(100,000), so its share of the run is ten times larger there.",
        ]
    if ("arm.ratio_to_c" in missed or "arm.ratio_to_c_first_class" in missed) and "ratio_to_c_first_class" in r["arm"]:
        a = r["arm"]
        c, d = a["laws"]["apid_tosmc"], a.get("dynamics") or {}
        ns = c["ns_per_step"]
        gap = d["per_sample"] * (d["hosmc_ns"]["median"] - d["c_ns"]["median"]) if d else math.nan
        L += [
            f"* **Arm: hosmc / C = {a['ratio_to_c']:.2f} (default loop: specialised, cached on disk; "
            f"required <= {goal_of('arm.ratio_to_c'):g}), {a['ratio_to_c_first_class']:.2f} (first-class loop).** "
            f"The loops alone take {ns['h_loop']:.0f} and {ns['hf_loop']:.0f} ns a sample against "
            f"C's {ns['c_loop']:.0f}."
            + (f" The plant's dynamics kernel accounts for {d['per_sample']} x ({d['hosmc_ns']['median']:.0f} - "
               f"{d['c_ns']['median']:.0f}) = {gap:.0f} ns of that gap "
               f"({100 * gap / (ns['h_loop'] - ns['c_loop']):.0f} % of the default loop's): the evaluation "
               "of `F` and `G` (`M`, `h`, `B` and the LU), five times a sample. The C program fixes n = m = 2 at "
               "compile time, as C written for one arm would; hosmc's kernel and loop are written for any n."
               if d else ""),
        ]
    if "batch.parallel_efficiency" in missed or "batch.wall_s" in missed:
        L += [
            f"* **Batch: {b.get('wall_s', math.nan):.1f} s for {b.get('runs', 0):,} runs, efficiency "
            f"{b.get('parallel_efficiency', math.nan):.2f}.** 1e8 steps in 15 s need 6.7M steps/s, i.e. "
            f"3.3M steps/s per core with perfect scaling; one core gives "
            f"{b.get('single_core_steps_per_s', math.nan) / 1e6:.2f}M steps/s, "
            f"{1e9 / b.get('single_core_steps_per_s', math.nan):.0f} ns a step, against "
            f"{s.get('ns_per_step', {}).get('h_loop', math.nan):.0f} ns a step of the single run's "
            "loop (section 1). The difference (packing, each run's metrics and result row, over 10,000 steps a run "
            "where section 1 has 100,000) is not broken down here.",
        ]
    if "step_latency_us.median" in missed or "step_latency_us.p999" in missed:
        L += ["* **Step latency.** See the table above: the cost is Python's call dispatch, not the arithmetic."]
    dpath = "implicit_laws.estimator.levant_order3_super_twisting.extra_ns_per_sample"
    if dpath in missed:
        d = ((r.get("implicit_laws") or {}).get("estimator") or {}).get("levant_order3_super_twisting") or {}
        n = 10_000  # samples of the run the section times (10 s at Ts = 1e-3)
        lo = (d["estimated_s"]["min"] - d["state_s"]["min"]) / n * 1e9 if d else math.nan
        L += [
            f"* **3rd-order differentiator: {d.get('extra_ns_per_sample', math.nan):.0f} ns per sample "
            f"(difference of the medians; {lo:.0f} ns between the fastest runs).** Its step takes one real power "
            "per sample, `|w|^(2/3)`, two square roots for `|w|^(1/2)` and `|w|^(3/4)`, and a sign per equation; "
            "the figure is a difference of two loop times of 10,000 samples, which a loaded machine moves by "
            "tens of ns per sample.",
        ]
    L += [""]
    return L


def _crane_speed(c: dict[str, Any], names: dict[str, str]) -> list[str]:
    """The crane section's speed: C, hosmc's two loops and OpenSMC side by side, the plant kernel, the batch."""
    sp = c.get("speed") or {}
    if not sp or "c_reference" not in next(iter(sp.values())):
        return []
    first = next(iter(sp.values()))
    if "hosmc_first_class" not in first:  # stored by the benchmark before its loops were renamed
        return ["Speed: not available, the stored results predate the default loop's specialisation on plants with "
                "several axes; rerun `python -m benchmarks.run --only crane`.", ""]  # fmt: skip
    L = [f"Speed: the script's nominal 8 s run ({first['steps']:,} steps) in C (`benchmarks/crane_ref.c`, the same "
         f"loop written in C from the equations, `{c.get('c_compile_command', 'cc -O3 -ffp-contract=off')}`), "
         "hosmc's two loops (`simulate()` end to end: the default loop, specialised and cached on disk, and the "
         "first-class loop, `specialize=False`) and OpenSMC, in "
         f"{first['rounds']} interleaved rounds after a warm-up round; medians, and per-round ratios' medians. The "
         "ceiling is OpenSMC's time over C's (the speed-up of the C loop); hosmc's share of it is C's time over "
         + ("hosmc's, target >= 0.8, measured directly (the method of the peers' and the arm's sections: "
            f"{first['c_share_paired']['rounds']} rounds of the C program and hosmc's two loops alone, each side the "
            f"fastest of {first['c_share_paired']['repeats']} back-to-back runs, the median of C / hosmc over the "
            "rounds); in parentheses the same ratio from the interleaved rounds above, `(OpenSMC / hosmc) / "
            "(OpenSMC / C)`:" if "c_share_paired" in first else
            "hosmc's (`(OpenSMC / hosmc) / (OpenSMC / C)`, target >= 0.8):"), ""]  # fmt: skip
    rows = [[names[law], fmt_s(v["opensmc"]["median"]), fmt_s(v["c_reference"]["median"]),
             fmt_s(v["hosmc"]["median"]), fmt_s(v["hosmc_first_class"]["median"]),
             f"{v['ns_per_step']['c_reference_loop']:.0f} / {v['ns_per_step']['hosmc_loop']:.0f} / "
             f"{v['ns_per_step']['hosmc_first_class_loop']:.0f}",
             _x(v["ratio_hosmc_to_opensmc"], 4),
             f"{v['speedup_vs_opensmc']:.0f}x / {v['speedup_first_class_vs_opensmc']:.0f}x",
             f"{v['ceiling_vs_opensmc']:.0f}x",
             f"**{v['share_of_c_ceiling']:.2f}** / {v['share_of_c_ceiling_first_class']:.2f}"
             + (f" ({v['share_of_c_ceiling_interleaved']:.2f} / {v['share_of_c_ceiling_first_class_interleaved']:.2f})"
                if "c_share_paired" in v else ""),
             f"{v['share_of_c_loop']:.2f} / {v['share_of_c_loop_first_class']:.2f}"]
            for law, v in sp.items()]  # fmt: skip
    L += _table(["law", "OpenSMC", "C", "hosmc default", "hosmc first-class",
                 "ns/step, loops (C / default / first-class)", "hosmc / OpenSMC", "speed-up default / first-class",
                 "C ceiling over OpenSMC", "share of the ceiling (default / first-class)", "share, loops alone"],
                rows)  # fmt: skip
    ag = [(law, v["c_agreement"]) for law, v in sp.items()]
    if all(g["bit_identical"] for _, g in ag):
        L += ["Same work: the C program's trajectory (`x, theta`, their rates and the force, all "
              f"{ag[0][1]['samples_c']:,} samples) is hosmc's bit for bit for the three laws (max |dq| = 0), and "
              "so is each axis' IAE (`tests/test_bench_crane.py` checks it on the benchmark's run, on one with "
              "friction, model error, disturbances and a pulse, and on one that leaves the rail).", ""]  # fmt: skip
    else:
        L += ["**The C program's trajectory differs from hosmc's** (so the ratios do not compare the same work): "
              + "; ".join(f"{names[law]}: max |dq| {max(g['max_abs_dq']):.2e}, max |du| {g['max_abs_du']:.2e}, "
                          f"samples {g['samples_c']} / {g['samples_hosmc']}" for law, g in ag) + ".", ""]  # fmt: skip
    d = c.get("dynamics")
    if d:
        ns_h = first["ns_per_step"]["hosmc_loop"]
        L += [f"Where hosmc's time goes: one evaluation of the crane's dynamics (`M, h, B`, the 2x2 solve, `F` and "
              f"`G`; {d['per_sample']} a sample: the nominal model and four RK4 stages) costs "
              f"{d['hosmc_ns']['median']:.0f} ns in hosmc's kernel (inlined by LLVM into the measuring loop, as "
              f"into the specialised loop) and {d['c_ns']['median']:.0f} ns in C "
              f"({_x(d['ratio'], 1)}; {d['calls']:,} calls, medians of {d['hosmc_ns']['n']}): "
              f"{d['per_sample'] * d['hosmc_ns']['median']:.0f} of the {ns_h:.0f} ns of a sample of hosmc's default "
              f"loop ({names[next(iter(sp))]}), the rest the loop's stages (sensing, references, actuation, "
              "integration), its traces and the law.", ""]  # fmt: skip
    b = c.get("batch") or {}
    if b.get("status") == "ok":
        one, many = b["configs"]["single_core"], b["configs"]["all_cores"]
        spread = ", ".join(f"{k} in [{lo:g}, {hi:g}] N s/m" if k == "b_x" else f"{k} = [{lo:g}, {hi:g}] x nominal"
                           for k, (lo, hi) in b["spread"].items())  # fmt: skip
        L += [f"Batch: a {b['runs']:,}-draw study of the crane's step under the {names[b['law']]} law (T = "
              f"{b['T']:g} s at Ts = {b['Ts']:g} s; the true crane's {spread}, uniform, seeded; the "
              "law's model is the nominal crane) through `hosmc.batch.run_batch(setups, workers=N)`, each "
              "configuration in a fresh process, timed after a warm-up batch that compiles the kernels"
              + (f" (**{b['note']}**)" if b.get("note") else "") + ":", ""]  # fmt: skip
        L += _table(["workers", "wall (median)", "runs/s", "steps/s", "warm-up (compile)", "building setups",
                     "runs ok"], [
            ["1", fmt_s(one["wall"]["median"]), f"{b['single_core_runs_per_s']:,.0f}",
             f"{b['single_core_steps_per_s']:,.0f}", fmt_s(one["warmup_compile_s"]), fmt_s(one["setups_build_s"]),
             f"{one['runs_ok']:,}"],
            [str(b["cores"]), fmt_s(many["wall"]["median"]), f"{b['runs_per_s']:,.0f}", f"{b['steps_per_s']:,.0f}",
             fmt_s(many["warmup_compile_s"]), fmt_s(many["setups_build_s"]), f"{many['runs_ok']:,}"],
        ])  # fmt: skip
        L += [f"Parallel efficiency: **{b['parallel_efficiency']:.2f}**.", ""]
    elif b:
        L += [f"Batch: {b.get('status', 'not run')}.", ""]
    return L


#: The crane section's explanations: every difference between the published table, OpenSMC and hosmc.
CRANE_NOTES = [
    "Where the numbers differ, and why:",
    "",
    "* **The published table is not the script's run.** It was made by OpenSMC's `examples/run_final_tables.m` "
    "(the commit that filled the table added it), whose incremental and combining gains differ from "
    "`example_benchmark_crane.m` and from the paper's own listing (incremental `eta = 0.03` instead of 0.02, "
    "combining `c = 0.1`, `kappa = 0.5` instead of 0.242 and 1.0) and which clips both laws' force at 500 N. "
    "With those gains both tools give every published figure to its printed digits (first table). With the "
    "script's gains (second table) the incremental law takes longer and swings more, and the combining law has "
    "not settled after 15 s.",
    "* **T = 8 s or 15 s.** The paper says 15 s, the script runs 8 s; the 8 s run is the first 8 s of the 15 s "
    "one. RMSE is a mean over the run, so the same transient gives a larger RMSE over 8 s; the settling time is "
    "`inf` when the run ends unsettled; the residual swing is taken over a different last 20 %.",
    "* **What the metrics measure** (OpenSMC's MATLAB `Metrics.m`, restated in `benchmarks/crane.py`): every error "
    "metric takes the rows `e(1:n/2)` of the interleaved state `(x, x', theta, theta')`, i.e. the trolley's "
    "position and velocity errors, not the two positions; the overshoot includes the velocity row, so the "
    "aggregated law's 46.5 % is its peak trolley speed (0.93 m/s) over the 2 m reference, while its position "
    "never passes 2 m (`position overshoot` 0); the residual swing is the RMS over the last 20 % in MATLAB and the "
    "maximum in OpenSMC's Python `metrics.residual_swing` (both columns); the effort is `trapz(t, u^2)` in MATLAB "
    "(OpenSMC's Python sums `u^2 dt`, which differs by about `u(0)^2 dt / 2`).",
    "* **hosmc against OpenSMC, nominal:** the same method (force held over the sample, one RK4 step) on the same "
    "model, but not the same operations, so not bit-identical from the first step: hosmc's crane solves its mass "
    "matrix (`M q'' = B u - h`, LU) where OpenSMC writes the accelerations as closed-form fractions, and hosmc's "
    "laws form their numerator without dividing by `b1`, `b2` (OpenSMC computes `alpha b1 (-(c1 x' + f1) / b1)`). "
    "The differences stay at rounding level over the whole run (max |dx| of order 1e-13 m or below), also for "
    "the incremental law whose `c2` switches tens of thousands of times: a last-bit difference changes a switch "
    "only where its condition is within rounding of 0, and none did.",
    "* **Disturbance, `force`:** OpenSMC holds `d(t_k)` over the step; hosmc evaluates the sine at the RK4 "
    "stages (a smooth disturbance is a function of time in hosmc's plant). The held sine lags the true one by "
    "half a step on average, about `5 pi Ts / 2 = 8e-4 N`, which moves the trolley by about 1e-6 m over the "
    "first half second (asserted in `tests/test_bench_crane.py`). Once the laws switch (the sign of `S`, and "
    "`c2` or `c`), two trajectories that far apart meet the switching conditions at different samples, and "
    "each such sample differs by a whole switch of the force (up to `2 eta / |den|` for the sign, "
    "`2 |c2 e2'| / |den|` for the incremental law's `c2`): the max |du| column. The position differences stay "
    "small (see the table) and the metrics agree to three or four digits.",
    "* **Disturbance, `matlab`:** OpenSMC's MATLAB crane adds `d` to all four state derivatives, the kinematic "
    "rows `x' = v + d`, `theta' = omega + d` included (its Python crane adds `d` to the force instead, and its "
    "Python simulator passes a vector the crane cannot take). hosmc's plant class has no term for a velocity "
    "that is not the derivative of the position; its closest case, `rho = (d, d)` on the accelerations, is "
    "another plant, and the table shows how far apart the two are. OpenSMC's case drives the swing angle "
    "itself at 5 rad/s: its load swings over the top (max swings of thousands of degrees); in hosmc's the "
    "incremental and combining laws let the load reach the horizontal, where the run stops (`left_valid_region`: "
    "the crane's valid region is `|theta| < pi/2`) and the metrics cover the run up to there.",
    "* **The implicit sign law** (hosmc only): it removes the aggregated law's chattering (the sliding variable "
    "stays at rounding level instead of overshooting by about `Ts eta` each sample; the chattering index falls by "
    "three orders of magnitude) and leaves its trajectory metrics unchanged. The incremental and combining runs are "
    "the same to the last digit with either law: their `S` never enters the band `|(1 - Ts kappa) S| <= Ts eta` "
    "at a sample (the switched coefficient keeps moving it), where alone the implicit selection differs from "
    "`sgn(S)`; the incremental law's large chattering index is the switching of `c2`, not of the sign.",
    "* **What OpenSMC 2.0.0's Python package needed to run this at all** (supplied by the benchmark's subclass of "
    "its crane, `benchmarks/crane.py`): its HSMC classes call `plant.get_fb(x)`, which its `SinglePendulumCrane` "
    "does not have, and then silently control a different crane (M = 1 kg, m = 0.8 kg, l = 0.305 m); its "
    "`get_dynamics_components` returns `(f1, b1, f2, b2)` where `get_fb` is unpacked as `(f1, f2, b1, b2)`; its "
    "crane's `dynamics` calls `float()` on the simulator's shape-(1,) control and shape-(4,) disturbance arrays, "
    "an error under NumPy 2; its Python laws clip at `u_max = 50 N` by default (MATLAB: no clip).",
    "",
]


SRC_CHANGES = [
    "## What the shared stages and the loop table cost the scalar loop",
    "",
    "The sensor and actuator rules of the loop became inlined per-channel functions (`hosmc.stages`) that the "
    "scalar loop and the loop of plants with several axes both call, the estimator and the nominal model one "
    "stage (`stages.observe`) that the loop and the real-time step both call, and the loop's inputs are declared "
    "once (`hosmc.loop_table`). Every scalar result is bit-identical to before. Measured with "
    "`python -m benchmarks.ab OLD_SRC NEW_SRC --same-process --rounds 20` (the setpoint run, 100,000 steps; "
    "OLD = the tree before this round, NEW = after it; two runs on a quiet machine, load average below 2): the "
    "default loop 1.034x and 1.028x (1.017x-1.051x by compilation order), the specialised loop 1.020x and "
    "1.036x (0.974x-1.070x by compilation order). That misses the 1.02x this round allowed by up to 2 %, and "
    "the compilation order moves the figure by as much; it is the price of one source for the rules that both "
    "loops, the real-time step and the C export must apply alike.",
    "",
    "## What one-sided limits, the limiter's trace and the other fixes of this round cost the loop",
    "",
    "The actuator gained a lower limit `u_min` (default `-u_max`), the loop records the limiter's output "
    "(`u_limited`, an eleventh trace row, so that `saturated_share` is the limiter's doing and not a lag's or a "
    "fault's), the reference kernels read their packed layout through one decoder, and the controllers' "
    "registration runs a plain-Python trial step. With `u_min` not given every result is bit-identical to "
    "before. Measured with `python -m benchmarks.ab OLD_SRC NEW_SRC --same-process --rounds 20` (the setpoint "
    "run, 100,000 steps; both trees in one process, timed alternately in both compilation orders; OLD = the "
    "tree before this round, NEW = after it, two runs at load average 1-3): the default loop 1.028x and 0.988x, "
    "the specialised loop 1.034x and 1.037x (the second run includes the controller-error counter below). "
    "The trace row is the one addition inside the loop (one store per sample); the "
    "cost is within the 1.05x this kind of change is allowed, and a `saturated_share` that does not count a "
    "lag as saturation is what tuning costs that use it need.",
    "",
    "A controller step that raises during a run now stops it as `user_error` with the time and the state, "
    "as a plant function that raises does: the default loop's step wrapper counts errors in one slot after "
    "the controller's parameters and the loop tests it after each call (one compare per sample). The "
    "specialised loop is unchanged (numba cannot catch a raise in an inlined step, and a `try` around a "
    "real call would keep the step from being inlined); if a step raises there, the run is repeated "
    "with the default loop, which gives the same bits.",
    "",
    "## What authenticating the HIL datagrams costs",
    "",
    "Every HIL datagram now carries a 16-byte keyed BLAKE2b tag under a token the plant draws for each run "
    "(72-byte datagrams instead of 56), so that no other local process can take over the plant or feed the "
    "controller, and both sides keep wrap-around sequence windows. Measured with `python -m benchmarks.hil "
    "--quick` on the tree before and after (two runs each, at load average 8-10, so noisy): on the 10 kHz "
    "lock-step loopback run the round-trip latency p50 went from 55-57 to 83-85 us and the plant's work p50 "
    "from 22-24 to 37-39 us; the 1 kHz rows are within noise. Section 4d above is the current tree's run.",
    "",
    "## What the differentiator's powers cost",
    "",
    "Levant's differentiator of order n evaluates `lam_m L^(1/(m+1)) |w|^(m/(m+1))` in each of its equations "
    "m = 1 .. n. Its first version took both powers with `pow` at every sample: six calls for order 3. The "
    "gains `lam_m L^(1/(m+1))` depend on L alone and are now computed once, at a run's first sample, and kept "
    "after the estimates in the state (the estimator's, and the 3-sliding controllers' as `k0 k1 k2`); "
    "`|w|^(1/2)` is a square root and `|w|^(3/4)` the square root of a square root times it (within 2 ulp of "
    "`pow`, tested), which leaves one `pow` for order 3. The signed power is inlined by numba: left as a call, "
    "LLVM did not inline it into the 3-sliding controllers' kernels, which then ran 8-10 % slower in the "
    "default loop.",
    "",
    "Measured before and after:",
    "",
    "* the extra time per sample of a third-order differentiator over state feedback (the paper's setpoint "
    "run under super-twisting, 10,000 samples at Ts = 1e-3 s, alternating processes, 40 rounds, medians): "
    "109 and 110 ns before, 45 and 50 ns after;",
    "* `differentiate` alone (1e6 samples, best of 5): order 3 from 103 to 44 ns per sample, order 2 from 69 "
    "to 41, order 1 from 38 to 18;",
    "* whole runs, `python -m benchmarks.ab OLD_SRC NEW_SRC --same-process --rounds 20 --controller NAME "
    "[--estimator-order 3]` (the setpoint run, 100,000 steps; geometric mean of both compilation orders, new / "
    "old): super-twisting with a third-order differentiator 0.865x (default loop) and 0.805x (specialised); "
    "`qc_hosm3` 0.985x and 0.961x; `nested_hosm3` 0.965x and 0.958x.",
    "",
    "The C library's `pow(x, 0.5)` differs from the correctly rounded square root in the last bit for about 1 "
    "argument in 1,000 (176 of 200,000 drawn over 24 decades), and `|w|^(3/4)` by up to 2 ulp, so runs may "
    "differ from before from the last bits on: the paper's output-feedback runs and the 3-sliding controllers "
    "gave the same bits, and of the reproduction report only the numerical-sensitivity row of the "
    "output-feedback setpoint run under APID-TOSMC moved (TV 1.1 % to 1 %, high-frequency share 1.4 % to "
    "1.6 %). The exported C follows, bit for bit (tested).",
    "",
    "## What carrying the actuator's memory costs the loop",
    "",
    "The loop reads the actuator chain's memory (the limiter's last output, the rate limiter's, the lag's "
    "state, the stuck actuator's) from its inputs instead of starting from rest, and writes it back once, at "
    "the last sample, so that the Gymnasium environment and the HIL plant, which advance the loop one period "
    "at a time, run rate limits, lags and faults as `hosmc.simulate` does. Results are bit-identical. "
    "Measured with `python -m benchmarks.ab OLD_SRC NEW_SRC --same-process --rounds 20` (the setpoint run, "
    "100,000 steps), twice: the default loop 1.010x and 0.996x, the specialised loop 1.014x and 0.996x; in "
    "alternating processes (`--rounds 4`) a batch of 1,000 runs 1.02x (per-round 0.96 - 1.12, noise). No "
    "measurable cost.",
    "",
    "## What the estimator stage and the actuator lag cost the loop",
    "",
    "The loop gained an estimator stage (the controller sees the measured state, a Levant differentiator's "
    "estimates or a finite difference) and a first-order actuator lag; with both off (the default) it gives "
    "the same bits as before. Measured side by side with `python -m benchmarks.ab OLD_SRC NEW_SRC` (the tree "
    "before both against the tree with both, alternating processes, 4 rounds, median of per-round ratios): "
    "the default loop 1.001x (0.967 - 1.033), the specialised loop 1.021x (1.010 - 1.028), a batch of 1,000 "
    "runs 0.96x (0.76 - 1.08, noise). The estimates are written to the traces only when an estimator is on; "
    "without one the first version of the stage, which always wrote them, cost the specialised loop 1.107x.",
    "",
    "## What saturation-aware control and the richer references cost the loop",
    "",
    "The loop passes each controller `u_prev` (the limiter's output at the previous sample) and the adaptive "
    "controllers keep their last command and test it against `u_prev` (anti-windup); references gained "
    "piecewise-polynomial pieces (smooth steps, ramps, splines) evaluated by the same `reference_eval`. Both "
    "give the same bits as before on the paper's runs. Measured with `python -m benchmarks.ab OLD_SRC NEW_SRC "
    "--same-process --rounds 20` on the setpoint run (100,000 steps; both trees in one process, timed "
    "alternately in both compilation orders, median of per-pair ratios): `u_prev` and anti-windup alone "
    "1.031x (default loop) and 1.005x (specialised); with the references too 1.043x and 1.053x. The "
    "references' share, measured on its own, is about 1.03x (`benchmarks/references_ab.json`). Both are "
    "features the loop must have (a controller that does not know its actuator saturates winds up; a step "
    "reference could not be written), and a few percent is what they cost.",
    "",
    "## Changes made in `src/` for speed (results bit-identical)",
    "",
    "`src/hosmc/simulator.py`, `_closed_loop` body only (signatures of `closed_loop`, `run_setup`, `simulate` "
    "unchanged):",
    "",
    "* the four RK4 stage accelerations are `_accel` written out in the loop (same operations, same order). "
    "Passing the plant's first-class functions on to a second jitted function kept it from being inlined and "
    "made every stage a slow generic call: the cached default loop ran about 2.5x slower than now;",
    "* the controller writes its info signals into one scratch row that is copied into the trace, instead of "
    "a fresh view `T_info[k]` per sample (a view costs a reference-count increment and decrement, two atomic "
    "operations, every step).",
    "",
    "Checked against the loop of commit 7611b9c on 78 runs (all five controllers; with and without "
    "disturbances; Ts = 1e-3 and 1e-4; n_sub = 1 and 3; sensor noise, quantisation, delay and actuator "
    "limits/faults; runs that diverge or leave the valid region; both loops): every signal `np.array_equal`, "
    "statuses, failure times and final states equal.",
    "",
]


def write_markdown(results: dict[str, Any], path: Path) -> None:
    """Write the report for ``results`` to ``path``."""
    m, v = results.get("machine", {}), results.get("versions", {})
    mode = results.get("mode", "?")
    rerun = results.get("rerun_sections") or []
    if rerun:  # a partial run: say which sections are newer than the rest
        made = (
            f"Generated by `make bench{'-quick' if mode == 'quick' else ''}` on "
            f"{results.get('full_date', '?')} (mode: **{mode}**; suite wall time "
            f"{results.get('full_wall_s') or math.nan:.0f} s); section{'s' if len(rerun) > 1 else ''} "
            f"{', '.join(f'`{x}`' for x in rerun)} rerun on {results.get('date', '?')} by "
            f"`python -m benchmarks.run --only {','.join(rerun)}` ({results.get('suite_wall_s', math.nan):.0f} s; "
            "the machine table below is that rerun's)."
        )
        earlier = {sec: d for sec, d in (results.get("section_dates") or {}).items()
                   if sec not in rerun and d != results.get("full_date")}  # fmt: skip
        if earlier:  # sections of partial runs before this one
            made += " Rerun earlier: " + ", ".join(f"`{sec}` on {d}" for sec, d in sorted(earlier.items())) + "."
    else:
        made = (
            f"Generated by `make bench{'-quick' if mode == 'quick' else ''}` on {results.get('date', '?')} "
            f"(mode: **{mode}**; suite wall time {results.get('suite_wall_s', math.nan):.0f} s)."
        )
    L = [
        "# Benchmarks",
        "",
        f"{made} Figures from "
        "`benchmarks/results.json`; `python -m benchmarks.report` regenerates this file from it. Run "
        "`make bench` (full: about 45 min on the machine below, most of it the 10,000-run arm and crane batches, "
        "their peer baselines and the 100,000-draw slice of the million-run study) or `make bench-quick` (about "
        "10 min: the slow baselines on shorter horizons, scaled, and said so where it applies).",
        "",
    ]
    if mode == "quick":
        L += ["**These figures come from the quick run.** Scaled figures are marked; the batch runs 1,000 runs "
              "instead of 10,000, so the 10,000-run target is not judged.", ""]  # fmt: skip
    L += [
        "Every timing is the median of several repeats after a warm-up; the spread is min - max with the "
        "interquartile range. The machine is a shared 2-core VM with other work running: expect noise of "
        "tens of percent between runs; comparisons within a section are interleaved so that both sides see "
        "the same load.",
        "",
        "## Machine and versions",
        "",
    ]
    rows = [
        ["CPU", f"{m.get('cpu')} ({m.get('cores')} cores, {m.get('cores_usable')} usable)"],
        ["memory", f"{m.get('memory_gb')} GB"],
        ["OS", m.get("os")],
        ["C compiler", m.get("cc")],
        [
            "load average at start / end (1, 5, 15 min)",
            f"{_load(m.get('load_average_at_start'))} / {_load(m.get('load_average_at_end'))}",
        ],
        *[[k, val if val is not None else "not installed"] for k, val in v.items()],
    ]
    L += _table(["", ""], rows)
    L += _section_targets(results)
    L += _section_single(results)
    L += _section_peers(results)
    L += _section_arm(results)
    L += _section_crane(results)
    L += _section_batch(results)
    L += _section_study(results)
    L += _section_latency(results)
    L += _section_implicit(results)
    L += _section_tune(results)
    L += _section_hil(results)
    L += _section_export_c(results)
    L += _section_startup(results)
    L += _section_memory(results)
    L += _section_limits(results)
    L += SRC_CHANGES
    path.write_text("\n".join(L).rstrip() + "\n")


if __name__ == "__main__":
    res = json.loads((BENCH_DIR / "results.json").read_text())
    res["targets"] = evaluate_targets(res)
    write_markdown(res, ROOT / "BENCHMARKS.md")
    print("wrote BENCHMARKS.md")
