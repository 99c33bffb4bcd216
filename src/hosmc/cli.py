"""The ``hosmc`` command line: run scenarios, reproduce the paper, list what is registered, sweep.

Subcommands::

    hosmc run SCENARIO.toml [--out DIR] [--set KEY=VALUE ...] [--horizon T] [--no-plots]
    hosmc check SCENARIO.toml ...
    hosmc reproduce [--out DIR] [--horizon T] [--no-pdf] [--no-variants]
    hosmc list
    hosmc sweep ...            (robustness studies, see hosmc.study)

Errors in what the user gave (a scenario file, an option) are one line on stderr, ``hosmc: error: ...``,
and exit code 2, never a traceback. Ctrl-C exits with 130. ``HOSMC_DEBUG=1`` re-raises instead, for
debugging hosmc itself.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

__all__ = ["main", "build_parser", "parse_set"]

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE


class UsageError(ValueError):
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
            raise UsageError(f"--set expects KEY=VALUE, got {item!r}")
        try:
            value = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw.strip()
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


def build_parser(with_sweep: bool = False) -> argparse.ArgumentParser:
    """The argument parser; ``with_sweep`` imports :mod:`hosmc.study` to add the sweep options."""
    from . import __version__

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
    r.add_argument("--out", help="output directory (default results/<scenario name>)")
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

    rp = sub.add_parser(
        "reproduce",
        help="reproduce the paper: figures, tables, sensitivity, REPORT.md",
        description="Run the paper's two experiments and every variant in scenarios/variants/, "
        "and write figures, tables and a claim-by-claim report (REPORT.md) into DIR, and nowhere else "
        "('make reproduce' copies the report into the repository).",
    )
    rp.add_argument("--out", default="results/paper", help="output directory (default results/paper)")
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

    sub.add_parser("list", help="the registered controllers, plants and scenarios, one line each")

    sw = sub.add_parser("sweep", help="robustness studies: parameter sweeps and Monte Carlo (hosmc.study)")
    if with_sweep:
        from . import study

        study.add_sweep_arguments(sw)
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


def cmd_run(args: argparse.Namespace) -> int:
    """``hosmc run``: simulate, then write traces, metrics and plots."""
    from . import metrics as hm
    from . import scenario_io as rp
    from .paper._contract import evaluate, to_jsonable  # TEMPORARY: hosmc.metrics / hosmc.results once merged
    from .results import atomic_write_text

    sc = rp.load(args.scenario, horizon=args.horizon, overrides=parse_set(args.overrides))
    names = list(sc.controllers)
    if args.controllers:
        wanted = [n.strip() for n in args.controllers.split(",") if n.strip()]
        for n in wanted:
            if n not in sc.controllers:
                raise UsageError(f"--controllers: '{n}' is not in scenario '{sc.name}' (it has {', '.join(names)})")
        names = wanted
    out = Path(args.out) if args.out else Path("results") / sc.name
    out.mkdir(parents=True, exist_ok=True)
    results, summary = {}, {}
    bar = _progress(len(names), f"hosmc run {sc.name}", args.quiet)
    try:
        for n in names:
            bar.set_postfix_str(n, refresh=False)
            res = sc.run(n)
            m = evaluate(res, sc.metrics)
            res.extra_meta["metrics"] = m
            res.save(out / n)
            results[n] = res
            cls = type(sc.controllers[n])
            summary[n] = {
                "label": cls.LABEL,
                "reconstruction": cls.RECONSTRUCTION,
                "status": res.status,
                "t_fail": res.t_fail,
                "metrics": m,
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
    atomic_write_text(out / "metrics.json", json.dumps(to_jsonable(doc), indent=2) + "\n")
    if not args.no_plots:
        _run_plots(out, results, ("png",) if args.no_pdf else ("png", "pdf"))
    w = max(len(n) for n in names)
    print(f"{'controller':<{w}}  {'status':<32} {'IAE':>10} {'ISE':>10} {'IAE_sum':>10} {'TV':>10}")
    for n in names:
        m = summary[n]["metrics"]
        res = results[n]
        st = "ok" if res.ok else f"{res.status} at t = {res.t_fail:.4g} s"
        print(f"{n:<{w}}  {st:<32} {m['IAE']:>10.4g} {m['ISE']:>10.4g} {m['IAE_sum']:>10.4g} {m['TV']:>10.4g}")
    for n in names:
        if not results[n].ok:
            # a failed run is never a success: its metrics cover only the time before it stopped
            print(f"note: {n} stopped early: {results[n].status_line()}; metrics cover t <= {results[n].t[-1]:.4g} s")
    for n in names:
        if summary[n]["reconstruction"]:
            print(f"note: {summary[n]['label']}: {summary[n]['reconstruction']}")
    print(f"wrote {out}/")
    return 0


def _run_plots(out: Path, results: dict[str, Any], formats: Sequence[str]) -> None:
    from . import plots

    fig, (ax,) = plots.new_figure(1)
    plots.plot_angle(ax, results)
    ax.legend(fontsize=8)
    plots.save_figure(fig, out / "angle", formats)
    fig, (ax,) = plots.new_figure(1)
    plots.plot_error(ax, results)
    ax.legend(fontsize=8)
    plots.save_figure(fig, out / "error", formats)
    fig, (ax,) = plots.new_figure(1)
    plots.plot_control(ax, results, envelope=0.01 if len(next(iter(results.values())).t) > 2000 else None)
    ax.legend(fontsize=7)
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
    from . import scenario_io as rp

    ov = parse_set(args.overrides)
    for f in args.scenarios:
        sc = rp.load(f, overrides=ov)
        print(
            f"ok: {sc.source}: scenario '{sc.name}', T = {sc.T:g} s, Ts = {sc.Ts:g} s, "
            f"controllers {', '.join(sc.controllers)}"
        )
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``hosmc reproduce``: the whole paper, written only under ``--out``."""
    from .paper import reproduce

    cmd = f"hosmc reproduce --out {args.out}"
    if args.horizon is not None:
        cmd += f" --horizon {args.horizon:g}"
    res = reproduce(
        args.out,
        scenario_dir=args.scenarios,
        horizon=args.horizon,
        formats=("png",) if args.no_pdf else ("png", "pdf"),
        variants=not args.no_variants,
        traces=not args.no_traces,
        progress=not args.quiet,
        command=cmd,
    )
    for c in res.claims:
        print(f"{c.verdict:>13}  {c.title}")
    print(f"wrote {len(res.files)} files to {res.out}/ in {res.wall_time_s:.1f} s")
    return 0


def cmd_list(args: argparse.Namespace) -> int:
    """``hosmc list``: controllers, plants and scenario files, one line each."""
    from . import scenario_io as rp
    from .controllers import REGISTRY
    from .registry import PLANTS
    from .scenario import ScenarioError

    print("controllers:")
    w = max(len(n) for n in REGISTRY)
    for n, cls in REGISTRY.items():
        doc = (sys.modules[cls.__module__].__doc__ or cls.LABEL).strip().splitlines()[0]
        mark = " [reconstruction]" if cls.RECONSTRUCTION else ""
        print(f"  {n:<{w}}  {doc}{mark}")
    print("plants:")
    for n, e in PLANTS.items():
        print(f"  {n:<{w}}  {e.description}")
    print("scenarios:")
    try:
        sdir = rp.find_scenario_dir()
    except ValueError as err:
        print(f"  (none found: {err})")
        return 0
    files = sorted(sdir.glob("*.toml")) + sorted((sdir / "variants").glob("*.toml"))
    shown = [rp.display_path(f) for f in files]
    w = max((len(s) for s in shown), default=0)
    for f, s in zip(files, shown, strict=True):
        try:
            desc = rp.load(f).description or "(no description)"
        except (ScenarioError, ValueError) as err:
            desc = f"INVALID: {_one_line(str(err))}"
        print(f"  {s:<{w}}  {desc}")
    _list_studies()
    return 0


def _list_studies() -> None:
    """The study files shipped with hosmc (``hosmc sweep``), one line each: path and the study's description."""
    from . import scenario_io as rp
    from .resources import study_dir

    print("studies:")
    files = sorted(study_dir().glob("*.toml"))
    w = max((len(rp.display_path(f)) for f in files), default=0)
    for f in files:
        try:
            with open(f, "rb") as fh:
                table = tomllib.load(fh).get("study")
            desc = str(table.get("description") or "(no description)") if isinstance(table, dict) else "(no [study])"
        except (OSError, tomllib.TOMLDecodeError) as err:
            desc = f"INVALID: {_one_line(str(err))}"
        print(f"  {rp.display_path(f):<{w}}  {_one_line(desc)}")


def cmd_sweep(args: argparse.Namespace) -> int:
    """``hosmc sweep``: delegated to :func:`hosmc.study.sweep_command`."""
    from . import study

    return int(study.sweep_command(args))


_COMMANDS = {"run": cmd_run, "check": cmd_check, "reproduce": cmd_reproduce, "list": cmd_list, "sweep": cmd_sweep}


def _dispatch(argv: list[str]) -> int:
    with_sweep = _command_of(argv) == "sweep"
    if with_sweep:
        try:
            import hosmc.study  # noqa: F401  (imported only for this subcommand: it may not exist yet)
        except ImportError as err:
            print(f"hosmc: error: 'sweep' is not available: {_one_line(str(err))}", file=sys.stderr)
            return EXIT_USAGE
    parser = build_parser(with_sweep=with_sweep)
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    return _COMMANDS[args.command](args)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``hosmc``; returns the exit code.

    Bad input (:class:`hosmc.scenario.ScenarioError`, ValueError, a usage mistake) is reported as one line
    on stderr, ``hosmc: error: <message>``, with exit code 2; Ctrl-C as one line with exit code 130; a
    file that cannot be written as one line with exit code 1.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    debug = os.environ.get("HOSMC_DEBUG", "").strip() not in ("", "0")
    try:
        return _dispatch(args)
    except KeyboardInterrupt:
        print("hosmc: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ValueError as err:  # ScenarioError and UsageError are ValueErrors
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
        return 1


if __name__ == "__main__":
    sys.exit(main())
