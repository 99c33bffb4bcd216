"""The ``hosmc`` command line: run scenarios, reproduce the paper, list what is registered, sweep.

Subcommands::

    hosmc run SCENARIO.toml [--out DIR] [--force] [--set KEY=VALUE ...] [--horizon T] [--no-plots]
    hosmc check SCENARIO.toml ... [--set KEY=VALUE ...] [--horizon T]
    hosmc reproduce [--suite paper|underactuated] [--out DIR] [--horizon T] [--no-pdf] [--no-variants]
    hosmc list
    hosmc sweep ...            (robustness studies, see hosmc.study)
    hosmc tune STUDY.toml --out DIR [--backend local|dask [--scheduler ADDRESS]] [--workers N] [--force]
                               (gain tuning, see hosmc.study.tune)
    hosmc hil plant|control    (a real-time loop over UDP, see hosmc.hil)
    hosmc export-c NAME --out DIR ...   (the controller as C99 code, see hosmc.export)

Every command takes ``--plugin FILE`` (repeatable): a Python file whose plant entries and controller classes
are registered first (:func:`hosmc.sources.load_plugin`), so scenarios can name them.

``hosmc run`` validates everything (the file, the overrides, ``--controllers``, the output directory)
before it simulates or writes anything. It writes into a fresh directory: an ``--out`` that exists and is
not empty is refused, unless ``--force`` is given and it holds the output of an earlier ``hosmc run``
and nothing else (its ownership marker, :mod:`hosmc.outdir`), which is then replaced as a whole once the
new run has finished. The results are assembled in a hidden directory next to ``--out`` and moved into
place at the end, so an interrupted or failed run never leaves a mix of old and new files.

Exit codes:

* 0: done, every run ended ``ok``;
* 2: bad input (a scenario file, an option, a value): one line on stderr, ``hosmc: error: ...``, naming
  the file, the key and the value; nothing is written;
* 3: ``hosmc run`` ran, but at least one run failed (diverged or left the plant's valid region); the
  results are written, and the failed runs are named (stdout and stderr);
* 1: a file could not be read or written (one line);
* 130: interrupted (Ctrl-C).

Only bad input (:class:`hosmc.validation.InputError`) is reported as one line; any other exception is a
bug of hosmc and keeps its traceback. ``HOSMC_DEBUG=1`` re-raises bad input too, for debugging.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import tempfile
import time
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from . import outdir
from .validation import InputError, short_repr

__all__ = ["main", "build_parser", "parse_set", "EXIT_OK", "EXIT_USAGE", "EXIT_RUN_FAILED", "UsageError"]

EXIT_OK = 0
EXIT_IO = 1
EXIT_USAGE = 2
#: ``hosmc run`` ran, but at least one run diverged or left the valid region.
EXIT_RUN_FAILED = 3
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE


class UsageError(InputError):
    """A command-line mistake; reported like every other bad input (one line, exit code 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage mistake as one line (the shared error format) instead of exiting."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{message} (see '{self.prog} --help')")


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def parse_set(items: Sequence[str] | None) -> dict[str, Any]:
    """``["scenario.T=2", "controllers.apid_tosmc.singular=paper"]`` -> dotted overrides.

    The value is read as a TOML value (``2``, ``1e-3``, ``"pi/8"``, ``true``, ``[5.0, 10.0]``). A value that is
    not valid TOML is taken as a bare string, so ``singular=paper`` needs no quotes.
    """
    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UsageError(f"--set expects KEY=VALUE, got {short_repr(item)}")
        try:
            value = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw.strip()
        except RecursionError:  # tomllib recurses into nested arrays
            raise UsageError(f"--set {key}: the value is nested too deeply, got {short_repr(raw)}") from None
        out[key] = value
    return out


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, got {text!r}")
    return v


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 1 <= v <= 100_000:
        raise argparse.ArgumentTypeError(f"must be a whole number in [1, 100000], got {text!r}")
    return v


def build_parser(
    with_sweep: bool = False, with_hil: bool = False, with_export: bool = False
) -> argparse.ArgumentParser:
    """The argument parser; ``with_sweep`` imports :mod:`hosmc.study` to add the sweep options, ``with_hil``
    :mod:`hosmc.hil.command` for the real-time loop's, ``with_export`` :mod:`hosmc.export.command`."""
    from ._version import __version__

    p = _Parser(
        prog="hosmc",
        description="Adaptive higher-order sliding mode control: simulate scenarios, "
        "reproduce Elmogy et al. (CMC 2022), run robustness studies.",
    )
    p.add_argument("--version", action="version", version=f"hosmc {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    r = sub.add_parser(
        "run",
        help="simulate a scenario file; write traces (CSV), metrics (JSON) and plots",
        description="Simulate every controller of a scenario file and write DIR/<controller>.csv|json "
        "(traces, metadata), DIR/metrics.json and the plots (PNG and PDF).",
    )
    r.add_argument("scenario", help="scenario TOML file (docs/scenarios.md)")
    r.add_argument("--out", help="output directory, new or empty (default results/<scenario name>)")
    r.add_argument(
        "--force",
        action="store_true",
        help="replace --out if it holds the output of an earlier 'hosmc run' (the whole directory)",
    )
    r.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        dest="overrides",
        help="override a dotted key before validation, e.g. --set controllers.apid_tosmc.eps=0.001 (repeatable)",
    )
    r.add_argument(
        "--horizon",
        type=_positive_float,
        metavar="T",
        help="shorten the run to T seconds, scaling event times and windows (quick looks)",
    )
    r.add_argument("--controllers", help="comma-separated subset of the scenario's controllers")
    r.add_argument("--no-plots", action="store_true", help="write traces and metrics only")
    r.add_argument("--no-pdf", action="store_true", help="write PNG plots only")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar")

    c = sub.add_parser("check", help="validate scenario files without simulating")
    c.add_argument("scenarios", nargs="+", help="scenario TOML files")
    c.add_argument("--set", action="append", metavar="KEY=VALUE", dest="overrides", help="as for 'run'")
    c.add_argument("--horizon", type=_positive_float, metavar="T", help="as for 'run'")

    rp = sub.add_parser(
        "reproduce",
        help="reproduce the paper (or --suite underactuated): figures, tables, sensitivity, REPORT.md",
        description="Run the paper's two experiments and every variant in scenarios/variants/ (--suite paper, the "
        "default), or the crane, cart-pole and double-pendulum experiments of scenarios/underactuated/ (--suite "
        "underactuated), and write figures, tables and a report (REPORT.md) into DIR, and nowhere else "
        "('make reproduce' copies the reports into the repository).",
    )
    from .suites import DEFAULT_SUITE, SUITES

    rp.add_argument("--suite", choices=tuple(SUITES), default=DEFAULT_SUITE,
                    help="what to reproduce: " + "; ".join(f"{k}: {v}" for k, v in SUITES.items())
                    + f" (default {DEFAULT_SUITE})")  # fmt: skip
    rp.add_argument("--out", default=None, help="output directory (default results/paper, results/underactuated)")
    rp.add_argument("--scenarios", metavar="DIR", help="directory of setpoint.toml, path_following.toml, variants/")
    rp.add_argument(
        "--horizon",
        type=_positive_float,
        metavar="T",
        help="shorten every scenario to T seconds (smoke tests; the report says so)",
    )
    rp.add_argument("--no-pdf", action="store_true", help="write PNG figures only")
    rp.add_argument("--no-variants", action="store_true", help="skip the sensitivity variants")
    rp.add_argument("--no-traces", action="store_true", help="do not write the traces of the base runs")
    rp.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    rp.add_argument(
        "--tuned", action="store_true",
        help="also tune every controller with the same budget on the same training draws (under DIR/tuned) and "
        "compare them on held-out draws with paired statistics, then again with the same trials per tuned "
        "parameter for every controller (needs the 'tune' extra; minutes)",
    )  # fmt: skip
    rp.add_argument("--draws", type=_positive_int, default=None, metavar="N",
                    help="--suite underactuated: draws of each paired study (default: the suite's, see its report)")
    rp.add_argument("--tuned-budget", type=_positive_int, default=None, metavar="N",
                    help="trials per controller and experiment for --tuned (default 64; APID-TOSMC's second "
                         "budget is 4x)")  # fmt: skip

    sub.add_parser("list", help="the registered controllers, plants and scenarios, one line each")

    sw = sub.add_parser("sweep", help="robustness studies: parameter sweeps and Monte Carlo (hosmc.study)")
    if with_sweep:
        from . import study

        study.add_sweep_arguments(sw)
    tu = sub.add_parser("tune", help="tune a controller's parameters over a study's draws (hosmc.study.tune)")
    if with_sweep:
        from .study import tune

        tune.add_tune_arguments(tu)
    hl = sub.add_parser("hil", help="a real-time loop over UDP: 'hosmc hil plant' and 'hosmc hil control'")
    if with_hil:
        from .hil.command import add_hil_arguments

        add_hil_arguments(hl)
    ex = sub.add_parser("export-c", help="write a controller as a C99 module, bit-identical to hosmc (hosmc.export)")
    if with_export:
        from .export.command import add_export_arguments

        add_export_arguments(ex)
    # every command takes --plugin FILE; it is taken out of argv before parsing (_take_plugins), so it is
    # declared here for --help only
    for parser in (p, *sub.choices.values()):
        parser.add_argument(
            "--plugin", action="append", metavar="FILE",
            help="a Python file whose plant entries and controller classes are registered before the command "
            "runs (repeatable; docs/extending.md)",
        )  # fmt: skip
    return p


def _command_of(argv: Sequence[str]) -> str | None:
    """The subcommand named in ``argv`` (the first token that is not an option)."""
    for a in argv:
        if not a.startswith("-"):
            return a
    return None


def _progress(total: int, desc: str, quiet: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="run", file=sys.stderr, disable=quiet, dynamic_ncols=True)


# -- subcommands ----------------------------------------------------------------------------------


def _controller_subset(text: str | None, sc: Any) -> list[str]:
    """The controllers ``--controllers`` selects (all of the scenario's when not given)."""
    names = list(sc.controllers)
    if text is None:
        return names
    wanted = [n.strip() for n in text.split(",")]
    if not all(wanted):
        raise UsageError(f"--controllers expects names separated by commas, got {short_repr(text)}")
    for n in wanted:
        if n not in sc.controllers:
            has = ", ".join(names)
            raise UsageError(f"--controllers: {short_repr(n)} is not in scenario '{sc.name}' (it has {has})")
    if len(set(wanted)) != len(wanted):
        raise UsageError(f"--controllers names a controller twice, got {short_repr(text)}")
    return wanted


def _check_out(out: Path, force: bool) -> Path:
    """The resolved output directory, if ``hosmc run`` may write it; otherwise a UsageError.

    A new or empty directory is fine; an existing one only with ``--force`` and only if it holds an
    earlier run's output. The working directory and its parents are never replaced.
    """
    try:
        real = out.resolve()
    except (OSError, RuntimeError) as err:  # a symlink loop
        raise UsageError(f"--out {out}: cannot be resolved ({_one_line(str(err))})") from None
    if real.exists() and not real.is_dir():
        raise UsageError(f"--out {out}: exists and is not a directory")
    if not real.exists() or not any(real.iterdir()):
        return real
    if not force:
        raise UsageError(
            f"--out {out}: the directory exists and is not empty; choose a new one, or pass --force to replace "
            "an earlier run's output"
        )
    cwd = Path.cwd().resolve()
    if real == cwd or real in cwd.parents:
        raise UsageError(f"--out {out}: is the working directory or one of its parents; refusing to replace it")
    outdir.check_replaceable(real, "run")  # the rule of every command: only its own files, never a mix
    return real


def _publish(staging: Path, out: Path, out_arg: Path, force: bool) -> None:
    """Move the finished ``staging`` directory to ``out``, replacing what ``_check_out`` allows."""
    _check_out(out_arg, force)  # again: the directory may have changed while the runs ran
    old, keep = None, set()
    if out.exists() and any(out.iterdir()):
        keep = outdir.check_replaceable(out, "run", [p.name for p in staging.iterdir()])  # files not the run's
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))  # a unique name
        old.rmdir()
        os.rename(out, old)
    try:
        for name in keep:
            os.rename(old / name, staging / name)  # type: ignore[operator]
        os.rename(staging, out)
    except OSError:
        if old is not None:
            for name in keep:
                if (staging / name).exists():
                    os.rename(staging / name, old / name)
            os.rename(old, out)  # put the earlier result back
        raise
    if old is not None:
        shutil.rmtree(old)


def cmd_run(args: argparse.Namespace) -> int:
    """``hosmc run``: validate everything, simulate, then write traces, metrics and plots into a fresh directory."""
    from . import metrics as hm
    from .metrics import evaluate
    from .results import atomic_write_text, to_jsonable
    from .scenario_io import load

    sc = load(args.scenario, horizon=args.horizon, overrides=parse_set(args.overrides))
    names = _controller_subset(args.controllers, sc)
    out_arg = Path(args.out) if args.out else Path("results") / sc.name  # sc.name is checked to be a name
    out = _check_out(out_arg, args.force)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    results, summary = {}, {}
    try:
        bar = _progress(len(names), f"hosmc run {sc.name}", args.quiet)
        try:
            for n in names:
                bar.set_postfix_str(n, refresh=False)
                res = sc.run(n)
                m = hm.evaluate_channels(res, sc.metrics) if sc.is_vector else evaluate(res, sc.metrics)
                res.extra_meta["metrics"] = m
                res.save(staging / n)
                # written: keep only what the plots and the table below read, so that memory holds one run's
                # traces at a time (the others' plotted signals are copies, free of the run's trace block)
                results[n] = res = _kept_for_plots(res, plots=not args.no_plots)
                cls = type(sc.controllers[n])
                summary[n] = {
                    "label": cls.LABEL,
                    "reconstruction": cls.RECONSTRUCTION,
                    "status": res.status,
                    "t_fail": res.t_fail,
                    "metrics": m,
                    "saturation_warning": _saturation_warning(m, sc),
                }
                bar.update(1)
        finally:
            bar.close()
        doc = {
            "scenario": sc.name,
            "source": sc.source,
            "T": sc.T,
            "Ts": sc.Ts,
            "metric_spec": {k: getattr(sc.metrics, k) for k in hm.MetricSpec.__dataclass_fields__},
            "controllers": summary,
        }
        atomic_write_text(staging / "metrics.json", json.dumps(to_jsonable(doc), indent=2) + "\n")
        if not args.no_plots:
            _run_plots(staging, results, ("png",) if args.no_pdf else ("png", "pdf"))
        outdir.write_marker(staging, "run", [p.name for p in staging.iterdir()])
        _publish(staging, out, out_arg, args.force)
    finally:
        shutil.rmtree(staging, ignore_errors=True)  # gone already once published
    _print_table(names, results, summary, sc)
    failed = [n for n in names if not results[n].ok]
    for n in failed:
        # a failed run is never a success: its metrics cover only the time before it stopped
        print(f"note: {n} stopped early: {results[n].status_line()}; metrics cover t <= {results[n].t[-1]:.4g} s")
    for n in names:
        if summary[n]["saturation_warning"]:
            print(f"warning: {n}: {summary[n]['saturation_warning']}")
    for n in names:
        if summary[n]["reconstruction"]:
            print(f"note: {summary[n]['label']}: {summary[n]['reconstruction']}")
    print(f"wrote {out_arg}/")
    if failed:
        print(f"hosmc: {len(failed)} of {len(names)} runs failed: {', '.join(failed)}", file=sys.stderr)
        return EXIT_RUN_FAILED
    return EXIT_OK


def _saturation_warning(m: dict[str, Any], sc: Any) -> str | None:
    """The saturation flag of a run's metrics: of its actuator, or of each input of a plant with several axes
    (one line naming the inputs that were limited too often)."""
    from . import metrics as hm

    if not sc.is_vector:
        return hm.saturation_warning(m, sc.metrics)
    inputs, labels = sc.plant.input_labels, sc.plant.labels
    hits = {}  # each input once, from the row whose input metrics are that input's (hosmc.metrics.channel_input)
    for i, label in enumerate(labels):
        j = hm.channel_input(i, len(labels), len(inputs))
        if j >= 0 and inputs[j] not in hits:
            hits[inputs[j]] = hm.saturation_warning(m[label], sc.metrics)
    return "; ".join(f"input {name}: {w}" for name, w in hits.items() if w) or None


def _fmt_share(v: float) -> str:
    return f"{100.0 * v:.0f}%"


def _print_table(names: list[str], results: dict[str, Any], summary: dict[str, Any], sc: Any) -> None:
    """The metric table of ``hosmc run``: a row per controller, or per controller and channel (and the error
    norm) for a plant with several axes."""
    from .metrics import NORM_ROW, NORM_ROW_NAN, channel_input

    def status(n: str) -> str:
        res = results[n]
        st = "ok" if res.ok else f"{res.status} at t = {res.t_fail:.4g} s"
        return st + (" (saturated)" if summary[n]["saturation_warning"] else "")

    cols = f"{'IAE':>10} {'ISE':>10} {'IAE_sum':>10} {'TV':>10} {'sat.':>6}"

    def row(m: dict[str, float], blank: tuple[str, ...] = ()) -> str:
        nums = " ".join(f"{'-':>10}" if k in blank else f"{m[k]:>10.4g}" for k in ("IAE", "ISE", "IAE_sum", "TV"))
        return f"{nums} {'-' if 'saturated_share' in blank else _fmt_share(m['saturated_share']):>6}"

    w = max(len(n) for n in names)
    if not sc.is_vector:
        print(f"{'controller':<{w}}  {'status':<32} {cols}")
        for n in names:
            print(f"{n:<{w}}  {status(n):<32} {row(summary[n]['metrics'])}")
        return
    labels, inputs = sc.plant.labels, sc.plant.input_labels
    pairs = {}  # each axis with the input whose metrics its row holds (hosmc.metrics.channel_input)
    for i, lab in enumerate(labels):
        j = channel_input(i, len(labels), len(inputs))
        pairs[lab] = f"{lab}/{inputs[j] if j >= 0 else '|u|_2'}"
    pairs[NORM_ROW] = "|e|_2"
    wc = max(len(v) for v in pairs.values())
    print(f"{'controller':<{w}}  {'status':<32} {'channel':<{wc}} {cols}")
    for n in names:
        for i, (key, shown) in enumerate(pairs.items()):
            lead = f"{n:<{w}}  {status(n):<32}" if i == 0 else f"{'':<{w}}  {'':<32}"
            print(f"{lead} {shown:<{wc}} {row(summary[n]['metrics'][key], NORM_ROW_NAN if key == NORM_ROW else ())}")


#: The signals ``_run_plots`` draws; everything else of a run is released once the run is written.
_PLOT_SIGNALS = ("x", "x_d", "e", "u", "u_applied", "ctrl.k_p_hat", "ctrl.k_i_hat", "ctrl.k_d_hat", "q", "q_d",
                 "e_norm")  # fmt: skip


def _kept_for_plots(res: Any, plots: bool) -> Any:
    """``res`` with copies of the signals the plots draw (none without plots) and no metadata.

    The signals of a run are views of one block of traces; copying the few that are drawn lets the block go.
    Status, failure time and state, and the setup (labels, units, events) are kept for the summary lines.
    """
    import dataclasses

    import numpy as np

    keep = {k: np.array(v) for k, v in res.signals.items() if plots and k in _PLOT_SIGNALS}
    return dataclasses.replace(res, t=np.array(res.t), signals=keep, extra_meta={})


def _run_plots(out: Path, results: dict[str, Any], formats: Sequence[str]) -> None:
    """The plots of ``hosmc run``: the output (named by the plant's label), the error, the control, the gains."""
    from . import plots
    from .registry import is_vector_plant

    first = next(iter(results.values()))
    if is_vector_plant(first.setup.plant):  # a panel per channel and per input, and the error norm
        fig, _ = plots.vector_figure(results, envelope=0.01 if len(first.t) > 2000 else None)
        plots.save_figure(fig, out / "channels", formats)
        return
    fig, (ax,) = plots.new_figure(1)
    plots.plot_angle(ax, results)
    ax.legend(fontsize=8)
    plots.save_figure(fig, out / plots.file_stem(first.setup.plant.labels[0]), formats)
    fig, (ax,) = plots.new_figure(1)
    plots.plot_error(ax, results)
    ax.legend(fontsize=8)
    plots.save_figure(fig, out / "error", formats)
    fig, _ = plots.control_figure(results, envelope=0.01 if len(first.t) > 2000 else None)
    plots.save_figure(fig, out / "control", formats)
    for n, res in results.items():
        gains = [g for g in ("k_p_hat", "k_i_hat", "k_d_hat") if f"ctrl.{g}" in res.signals]
        if not gains:
            continue
        fig, axes = plots.new_figure(len(gains), height=2.6)
        for ax, g in zip(axes, gains, strict=True):
            plots.plot_gain(ax, res, g)
            ax.legend(fontsize=7)
        plots.save_figure(fig, out / f"gains_{n}", formats)


def cmd_check(args: argparse.Namespace) -> int:
    """``hosmc check``: validate each file; the first bad one is the error."""
    from .scenario_io import load

    ov = parse_set(args.overrides)
    for f in args.scenarios:
        sc = load(f, horizon=args.horizon, overrides=ov)
        axes = f", plant '{sc.plant.name}' with {sc.plant.n} axes" if sc.is_vector else ""
        print(
            f"ok: {sc.source}: scenario '{sc.name}'{axes}, T = {sc.T:g} s, Ts = {sc.Ts:g} s, "
            f"controllers {', '.join(sc.controllers)}"
        )
    return 0


def _reproduce_underactuated(args: argparse.Namespace) -> int:
    """``hosmc reproduce --suite underactuated``: written only under ``--out`` (:mod:`hosmc.suites.underactuated`)."""
    from .study.progress import format_duration
    from .suites import underactuated as ua

    for flag, given in (("--tuned", args.tuned), ("--tuned-budget", args.tuned_budget is not None),
                        ("--no-variants", args.no_variants)):  # fmt: skip
        if given:
            raise InputError(f"{flag} is an option of --suite paper")
    cmd = f"hosmc reproduce --suite underactuated --out {args.out}"
    cmd += "" if args.horizon is None else f" --horizon {args.horizon:g}"
    cmd += "" if args.draws is None else f" --draws {args.draws}"
    if args.draws is not None and args.draws < 2:
        raise InputError(f"--draws must be at least 2 (a paired comparison needs two pairs), got {args.draws}")
    res = ua.reproduce(args.out, scenario_dir=args.scenarios, horizon=args.horizon,
                       formats=("png",) if args.no_pdf else ("png", "pdf"), traces=not args.no_traces,
                       progress=not args.quiet, command=cmd, draws=args.draws)  # fmt: skip
    names = {Path(os.path.relpath(f, res.out)).parts[0] for f in res.files}
    outdir.record(Path(args.out), ua.COMMAND, names)
    print(f"wrote {len(res.files)} files to {res.out}/ in {format_duration(res.wall_time_s)} ({res.runs} runs)")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``hosmc reproduce``: the whole paper, written only under ``--out``."""
    from .paper import reproduce
    from .paper.pipeline import broken_plugins, check_inputs
    from .study.progress import format_duration

    if args.out is None:
        args.out = f"results/{args.suite}"
    if args.suite == "underactuated":
        return _reproduce_underactuated(args)
    if args.draws is not None:
        raise InputError("--draws is an option of --suite underactuated")
    t0 = time.perf_counter()
    shown: set[str] = set()

    def warn(msg: str) -> None:
        if msg not in shown:  # the check runs before the tunings and again in the reproduction
            shown.add(msg)
            print(f"hosmc: warning: {_one_line(msg)}", file=sys.stderr)

    cmd = f"hosmc reproduce --out {args.out}"
    if args.horizon is not None:
        cmd += f" --horizon {args.horizon:g}"
    paired = None
    if args.tuned_budget is not None and not args.tuned:
        raise InputError("--tuned-budget needs --tuned")
    if args.tuned:
        from .paper.tuned import TUNED_BUDGET, tune_budgets

        budget = TUNED_BUDGET if args.tuned_budget is None else args.tuned_budget
        cmd += " --tuned" + ("" if args.tuned_budget is None else f" --tuned-budget {budget}")
        # before the tunings write anything: the scenario files, then the plug-ins
        check_inputs(args.scenarios, args.horizon, not args.no_variants)
        for m in broken_plugins():
            warn(m)
        outdir.claim(args.out, "reproduce", ("tuned",))  # before the tunings write into it (hosmc.outdir)
        say = None if args.quiet else (lambda m: print(f"hosmc reproduce: {m}", file=sys.stderr))
        paired = tune_budgets(Path(args.out) / "tuned", budget=budget, progress=say, bars=not args.quiet)
    t_tune = time.perf_counter() - t0
    res = reproduce(
        args.out,
        scenario_dir=args.scenarios,
        horizon=args.horizon,
        formats=("png",) if args.no_pdf else ("png", "pdf"),
        variants=not args.no_variants,
        traces=not args.no_traces,
        progress=not args.quiet,
        command=cmd,
        paired=paired,
        on_warning=warn,
    )
    names = {Path(os.path.relpath(f, res.out)).parts[0] for f in res.files} | ({"tuned"} if args.tuned else set())
    outdir.record(Path(args.out), "reproduce", names)
    for c in res.claims:
        print(f"{c.verdict:>13}  {c.title}")
    total = time.perf_counter() - t0
    parts = f" (tunings {format_duration(t_tune)}, reproduction {format_duration(res.wall_time_s)})"
    parts = parts if args.tuned else ""
    print(f"wrote {len(res.files)} files to {res.out}/ in {format_duration(total)}{parts}")
    return 0


def cmd_list(args: argparse.Namespace) -> int:
    """``hosmc list``: controllers, plants and scenario files, one line each (an invalid file says why)."""
    from .controllers import REGISTRY
    from .registry import PLANTS
    from .scenario_io import display_path, find_scenario_dir, load

    print("controllers:")
    w = max(len(n) for n in REGISTRY)
    for n, cls in REGISTRY.items():
        doc = cls.summary()
        mark = " [reconstruction]" if cls.RECONSTRUCTION else ""
        print(f"  {n:<{w}}  {doc}{mark}")
    print("plants:")
    for n, e in PLANTS.items():
        print(f"  {n:<{w}}  {e.description}")
    print("scenarios:")
    try:
        sdir = find_scenario_dir()
    except InputError as err:
        print(f"  (none found: {_one_line(str(err))})")
        return EXIT_OK
    files = sorted(sdir.glob("*.toml")) + sorted(sdir.glob("*/*.toml"))  # variants/, motor/
    shown = [display_path(f) for f in files]
    w = max((len(s) for s in shown), default=0)
    from .scenario import read_toml

    for f, s in zip(files, shown, strict=True):
        try:
            study = read_toml(f, "scenario file").get("study")
            if isinstance(study, dict):  # a study kept beside its scenarios (the underactuated suite's tuning)
                desc = "study (hosmc tune/sweep): " + _one_line(str(study.get("description") or "(no description)"))
            else:
                desc = _one_line(load(f).description) or "(no description)"
        except InputError as err:
            desc = f"INVALID: {_one_line(str(err))}"
        print(f"  {s:<{w}}  {desc}")
    _list_studies()
    return EXIT_OK


def _list_studies() -> None:
    """The study files shipped with hosmc (``hosmc sweep``), one line each: path and the study's description."""
    from . import scenario_io as rp
    from .resources import study_dir
    from .scenario import read_toml

    print("studies:")
    files = sorted(study_dir().glob("*.toml"))
    w = max((len(rp.display_path(f)) for f in files), default=0)
    for f in files:
        try:
            table = read_toml(f, "study file").get("study")
            desc = str(table.get("description") or "(no description)") if isinstance(table, dict) else "(no [study])"
        except InputError as err:
            desc = f"INVALID: {_one_line(str(err))}"
        print(f"  {rp.display_path(f):<{w}}  {_one_line(desc)}")


def cmd_sweep(args: argparse.Namespace) -> int:
    """``hosmc sweep``: delegated to :func:`hosmc.study.sweep_command`."""
    from . import study

    return int(study.sweep_command(args))


def cmd_export_c(args: argparse.Namespace) -> int:
    """``hosmc export-c``: delegated to :func:`hosmc.export.command.export_command`."""
    from .export.command import export_command

    args.set = parse_set(args.set)
    return export_command(args)


def cmd_tune(args: argparse.Namespace) -> int:
    """``hosmc tune``: delegated to :func:`hosmc.study.tune.tune_command`."""
    from .study import tune

    return int(tune.tune_command(args))


def cmd_hil(args: argparse.Namespace) -> int:
    """``hosmc hil plant|control``: delegated to :func:`hosmc.hil.command.hil_command`."""
    from .hil.command import hil_command

    return hil_command(args)


_COMMANDS = {
    "run": cmd_run, "check": cmd_check, "reproduce": cmd_reproduce, "list": cmd_list, "sweep": cmd_sweep,
    "tune": cmd_tune, "hil": cmd_hil, "export-c": cmd_export_c,
}  # fmt: skip


def _take_plugins(argv: list[str]) -> tuple[list[str], list[str]]:
    """``argv`` without its ``--plugin FILE`` / ``--plugin=FILE`` options, and those files in order.

    Taken out before parsing so that every command (and ``hil``'s two) accepts the option anywhere, and so
    that the files' plants and controllers are registered before any name is looked up. Tokens after
    ``--`` are left alone.
    """
    rest: list[str] = []
    files: list[str] = []
    it = iter(range(len(argv)))
    for i in it:
        a = argv[i]
        if a == "--":
            rest.extend(argv[i:])
            break
        if a == "--plugin":
            if i + 1 >= len(argv) or argv[i + 1].startswith("-"):
                raise UsageError("--plugin expects a Python file, e.g. --plugin maglev.py")
            files.append(argv[i + 1])
            next(it)
        elif a.startswith("--plugin="):
            files.append(a.partition("=")[2])
        else:
            rest.append(a)
    return rest, files


def _load_plugins(files: Sequence[str]) -> None:
    """Import each ``--plugin`` file once and register what it defines (:func:`hosmc.sources.load_plugin`)."""
    from .sources import load_plugin

    for f in files:
        if not f:
            raise UsageError("--plugin expects a Python file, e.g. --plugin maglev.py")
        try:
            load_plugin(f)
        except InputError as err:
            raise UsageError(f"--plugin {err}") from None


def _dispatch(argv: list[str]) -> int:
    argv, plugins = _take_plugins(argv)
    _load_plugins(plugins)
    with_sweep = _command_of(argv) in ("sweep", "tune")
    if with_sweep:
        try:
            import hosmc.study  # noqa: F401  (imported only for this subcommand: it may not exist yet)
        except ImportError as err:
            print(f"hosmc: error: 'sweep' is not available: {_one_line(str(err))}", file=sys.stderr)
            return EXIT_USAGE
    parser = build_parser(with_sweep=with_sweep, with_hil=_command_of(argv) == "hil",
                          with_export=_command_of(argv) == "export-c")
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    return _COMMANDS[args.command](args)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``hosmc``; returns the exit code (see the module docstring).

    Bad input (:class:`hosmc.validation.InputError`: a scenario or study file, a parameter, a usage
    mistake) is reported as one line on stderr, ``hosmc: error: <message>``, with exit code 2; Ctrl-C as
    one line with exit code 130; a file that cannot be read or written as one line with exit code 1. Any
    other exception is a bug and propagates with its traceback.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    debug = os.environ.get("HOSMC_DEBUG", "").strip() not in ("", "0")
    try:
        return _dispatch(args)
    except KeyboardInterrupt:
        print("hosmc: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except InputError as err:  # ScenarioError, ParameterError, UsageError; never a bug's ValueError
        if debug:
            raise
        print(f"hosmc: error: {_one_line(str(err))}", file=sys.stderr)
        return EXIT_USAGE
    except ModuleNotFoundError as err:
        from ._optional import install_hint

        hint = install_hint(err)
        if hint is None or debug:
            raise  # not an optional dependency: a bug or a broken installation, keep the traceback
        print(f"hosmc: error: {hint} (needed by 'hosmc {_command_of(args) or ''}')", file=sys.stderr)
        return 1
    except BrokenPipeError:
        # the reader went away (``hosmc list | head``): stop quietly, as a tool killed by SIGPIPE would
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_BROKEN_PIPE
    except OSError as err:
        if debug:
            raise
        print(f"hosmc: error: {_one_line(str(err))}", file=sys.stderr)
        return EXIT_IO


if __name__ == "__main__":
    sys.exit(main())
