"""Run the whole benchmark suite and write ``benchmarks/results.json`` and ``BENCHMARKS.md``.

Usage::

    python -m benchmarks.run            # full suite (what `make bench` runs), about 45 minutes on 2 cores
    python -m benchmarks.run --quick    # `make bench-quick`, about 10 minutes; scaled figures say so
    python -m benchmarks.run --only single,latency   # a subset, merged into the existing results.json

Each section runs in a fresh process (see :func:`benchmarks.common.run_section`), one after the other,
so that no section's compilation, memory or threads disturb another's figures.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys
import time
from pathlib import Path
from typing import Any

from .common import BENCH_DIR, ROOT, machine_info, package_versions, run_section
from .report import evaluate_targets, write_markdown

SECTIONS = {
    "single": "single_run",
    "peers": "peers",
    "arm": "arm",
    "crane": "crane",
    "latency": "step_latency_us",
    "startup": "startup_s",
    "batch": "batch",
    "study": "million_study",
    "implicit": "implicit_laws",
    "tune": "tune",
    "hil": "hil_loop",
    "export_c": "export_c",
}
RESULTS = BENCH_DIR / "results.json"
MARKDOWN = ROOT / "BENCHMARKS.md"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="hosmc benchmark suite")
    ap.add_argument("--quick", action="store_true", help="short horizons for the slow baselines (about 10 min)")
    ap.add_argument("--only", default="", help=f"comma-separated subset of {','.join(SECTIONS)}")
    ap.add_argument("--out", type=Path, default=RESULTS, help="results file (default benchmarks/results.json)")
    ap.add_argument("--markdown", type=Path, default=MARKDOWN, help="report file (default BENCHMARKS.md)")
    a = ap.parse_args(argv)
    only = [s for s in a.only.split(",") if s] or list(SECTIONS)
    unknown = set(only) - set(SECTIONS)
    if unknown:
        ap.error(f"unknown sections: {', '.join(sorted(unknown))}")

    results: dict[str, Any] = {}
    if a.only and a.out.exists():
        results = json.loads(a.out.read_text())  # a partial run updates the sections it ran
    t_suite = time.perf_counter()
    now = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    if not a.only:  # the date and wall time of the whole suite, which a partial run keeps
        results.update({"full_date": now, "full_wall_s": None})
    results.update(
        {
            "suite": "hosmc benchmark suite",
            # a partial run keeps the suite's mode (each section records its own): the other sections' figures
            # are still the earlier run's
            "mode": results.get("mode", "quick" if a.quick else "full") if a.only else ("quick" if a.quick else "full"),
            "date": now,
            "rerun_sections": only if a.only else [],
            "machine": machine_info(),
            "versions": package_versions(),
        }
    )
    timings = results.setdefault("section_wall_s", {})
    dates = results.setdefault("section_dates", {})  # when each section was last run (a partial run keeps the rest)
    for sec in only:
        dates[sec] = now
        key = SECTIONS[sec]
        print(f"[bench] {sec} ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        results[key] = run_section(sec, ["--quick"] if a.quick else [])
        results[key]["mode"] = "quick" if a.quick else "full"
        timings[sec] = time.perf_counter() - t0
        print(f"[bench] {sec} done in {timings[sec]:.1f} s", file=sys.stderr, flush=True)
    results["suite_wall_s"] = time.perf_counter() - t_suite
    if not a.only:
        results["full_wall_s"] = results["suite_wall_s"]
    results["machine"]["load_average_at_end"] = machine_info()["load_average_at_start"]
    results["targets"] = evaluate_targets(results)
    a.out.write_text(json.dumps(results, indent=1, sort_keys=False) + "\n")
    write_markdown(results, a.markdown)
    out = a.out.resolve()
    shown = out.relative_to(ROOT) if out.is_relative_to(ROOT) else out  # --out may be outside the repository
    print(f"[bench] wrote {shown} and {a.markdown.name} in {results['suite_wall_s']:.0f} s")
    for t in results["targets"]:
        verdict = {True: "met   ", False: "MISSED", None: "n/a   "}[t["met"]]
        print(f"  {verdict} {t['name']}: {t['value_text']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
