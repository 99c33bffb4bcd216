"""``hosmc sweep``: its options and the command (called by :mod:`hosmc.cli`)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..simulator import DEFAULT_SPECIALIZE
from .spec import _validate_samples, load_study
from .store import validated_before
from .summary import _fmt, summary_rows
from .sweep import run_sweep


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``hosmc sweep`` to ``parser``."""
    parser.add_argument("study", help="study file (TOML; see docs/studies.md)")
    parser.add_argument("--out", metavar="DIR", default=None, help="output directory (default: results/<study name>)")
    parser.add_argument(
        "--backend",
        choices=("local", "dask"),
        default="local",
        help="local: this process, all cores (default); dask: a dask.distributed cluster",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="address of a running Dask scheduler (default: start a LocalCluster)",
    )
    parser.add_argument(
        "--workers",
        metavar="N",
        type=int,
        default=None,
        help="local: threads; Dask LocalCluster: worker processes (default: every core)",
    )
    parser.add_argument(
        "--chunk-size",
        metavar="RUNS",
        type=int,
        default=None,
        help="runs per result chunk (default: the study's chunk_size); results do not depend on it",
    )
    parser.add_argument(
        "--specialize",
        action=argparse.BooleanOptionalAction,
        default=DEFAULT_SPECIALIZE,
        help="the loop specialised per plant and controller, compiled once and cached on disk (default); "
        "--no-specialize: the first-class loop (same results)",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="write into --out even though it holds files no hosmc command wrote (kept; refused if one bears the "
        "name of an output of the sweep)",
    )
    parser.add_argument("--no-plots", action="store_true", help="do not write plots")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def sweep_command(args: argparse.Namespace) -> int:
    """Run ``hosmc sweep``: validate the study, run or resume it, write the results; return the exit code."""
    study = load_study(args.study, validate=False)
    out = Path(args.out) if args.out else Path("results") / study.name
    if not validated_before(study, out):  # a resumed sweep was validated when it began
        _validate_samples(study, progress=not args.quiet)
    t0 = time.perf_counter()
    try:
        res = run_sweep(
            study,
            out,
            backend=args.backend,
            scheduler=args.scheduler,
            workers=args.workers,
            chunk_size=args.chunk_size,
            specialize=args.specialize,
            progress=not args.quiet,
            plots=not args.no_plots,
            force=args.force,
        )
    except KeyboardInterrupt:
        print(
            f"hosmc sweep: interrupted after {time.perf_counter() - t0:.1f} s; the finished chunks are kept in "
            f"{out / 'chunks'}; rerun the same command to resume",
            file=sys.stderr,
        )
        raise
    rate = f", {res.runs_per_s:.0f} runs/s" if res.computed else ""
    print(f"{study.name}: {res.n_runs} runs ({res.computed} computed) in {res.wall_time_s:.1f} s{rate}")
    for r in summary_rows(study, res.runs):
        name = f"{r['label']} {r['channel']}" if "channel" in r else r["label"]  # a row per channel: several axes
        print(
            f"  {name:<30} stable {100 * r['stable_share']:5.1f}%  IAE median {_fmt(r['IAE_median'])}  "
            f"p90 {_fmt(r['IAE_p90'])}  worst {_fmt(r['IAE_worst'])}"
        )
    print(
        f"wrote {res.runs}, {res.summary_csv}, {res.summary_md}" + (f", {len(res.plots)} plot(s)" if res.plots else "")
    )
    return 0
