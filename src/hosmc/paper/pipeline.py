"""Reproduce the paper with one call: run the scenarios, write the figures, tables, data files and the report.

:func:`reproduce` (``hosmc reproduce --out DIR``) runs the paper's two experiments (``setpoint.toml``,
``path_following.toml``) with APID-TOSMC and its two baselines, each also without its force pulse (the
counterfactual of the robustness claim), and every variant in ``variants/`` (the readings reconstruction
§5 leaves open). It writes, only under ``DIR``:

* ``fig02_angle_setpoint.png`` ... ``fig13_control_path.png`` (and PDF), one per figure of the paper;
* ``table1_setpoint.csv|md``, ``table2_path_following.csv|md``: our metrics and the paper's values;
* ``sensitivity.csv|md``: the ranking and status of each controller under every variant;
* ``claims.json``, ``metrics.json``: the verdicts and every metric, as data (NaN written as ``null``);
* ``envelope.json``: the numerical sensitivity of every metric of every compared run (perturbed reruns,
  :mod:`hosmc.paper.envelope`), which the verdicts' tie rule uses (:mod:`hosmc.stats`);
* ``runs/<scenario>/<controller>.csv|json``: the traces and metadata of the base runs;
* ``REPORT.md``: all of the above with a claim-by-claim account; figures are linked by file name.

``make reproduce`` then copies ``REPORT.md`` to the repository's ``REPRODUCTION.md`` and the PNG figures
to ``docs/reproduction/``, rewriting the figure links.
"""

from __future__ import annotations

import json
import os
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..metrics import MetricSpec
from ..outdir import claim
from ..results import atomic_write_text, to_jsonable
from ..scenario import Scenario
from ..scenario_io import find_scenario_dir, load
from . import envelope as env
from . import report as rep
from .assumptions import assumption_rows
from .claims import Claim, decide_claims
from .data import BASE_SCENARIOS, FIGURES
from .fair import PairedSpec, budget_headline, fair_markdown, run_paired, write_draws
from .figures import make_figures
from .runs import (
    CHATTERING_CONFIGS,
    CHATTERING_LAGS,
    CHATTERING_PERIODS,
    ORDER_PERIODS,
    Run,
    base_of,
    chattering_runs,
    implicit_run,
    order_runs,
    run_scenario,
    sliding_run,
    without_force,
)  # fmt: skip
from .tables import sensitivity_rows, table_rows, write_sensitivity_csv, write_table_csv

__all__ = ["ReproduceResult", "broken_plugins", "check_inputs", "reproduce", "write_json"]


@dataclass
class ReproduceResult:
    """What :func:`reproduce` wrote and decided.

    Attributes
    ----------
    out : Path
        The output directory.
    files : list of Path
        Every file written (all under ``out``).
    claims : list of Claim
        The decided claims.
    report : str
        The report (``out/REPORT.md``).
    wall_time_s : float
        Wall time of the whole reproduction [s].
    """

    out: Path
    files: list[Path]
    claims: list[Claim]
    report: str
    wall_time_s: float


def write_json(path: Path, data: Any) -> Path:
    """Write ``data`` as JSON through :func:`hosmc.results.to_jsonable`; a bare NaN token is an error."""
    atomic_write_text(path, json.dumps(to_jsonable(data), indent=1, allow_nan=False) + "\n")
    return path


def _progress(total: int, enabled: bool) -> tuple[Any, Callable[[str], None]]:
    """The reproduction's bar (shown in logs too, not only on a terminal) and its ``tick(what)``."""
    from ..study.progress import progress_bar

    bar = progress_bar(total, "hosmc reproduce", "step", enabled, terminal_only=False)

    def tick(what: str) -> None:
        bar.set_postfix_str(what, refresh=False)
        bar.update(1)

    return bar, tick


def broken_plugins() -> list[str]:
    """One warning per installed plug-in (an entry point of ``hosmc.controllers`` or ``hosmc.plants``) that cannot
    be used. The reproduction needs none: its controllers and plants are hosmc's own, and a scenario that names
    a plug-in fails when it is loaded (:func:`check_inputs`), before anything is written."""
    from ..controllers import REGISTRY
    from ..registry import PLANTS

    return [f"{err} (not used by the reproduction, which goes on without it)"
            for reg in (REGISTRY, PLANTS) for err in reg.load_all()]  # fmt: skip


def check_inputs(
    scenario_dir: str | os.PathLike[str] | None = None, horizon: float | None = None, variants: bool = True
) -> None:
    """Load and validate every scenario file :func:`reproduce` would run; the first bad one is the error.

    For a caller with work to do before the reproduction (the tunings of ``hosmc reproduce --tuned``), so that
    a bad file is reported before anything is written.
    """
    sdir = find_scenario_dir(scenario_dir, required=tuple(b.file for b in BASE_SCENARIOS))
    _load_all(sdir, horizon, variants)


def _steps(
    base_sc: Mapping[str, Scenario], var_of_base: Mapping[str, Mapping[str, Scenario]], n_other: int, n_paired: int
) -> dict[str, int]:
    """The reproduction's steps by stage, each one call of the bar's ``tick``: the bar ends at 100 %."""
    n_ctrl = sum(len(sc.controllers) for sc in base_sc.values())
    n_var = sum(len(sc.controllers) for m in var_of_base.values() for sc in m.values())
    return {
        "runs": 2 * n_ctrl + n_var + n_other,  # base, without the pulses, variants (and variants of no base)
        "envelopes": n_ctrl + n_var,  # one batch of perturbed reruns per compared controller
        "figures": sum(1 for f in FIGURES if f.scenario in base_sc),
        "orders": 2 * len(ORDER_PERIODS) * len(base_sc),  # explicit and implicit
        "long": 2 * len(base_sc),  # the implicit law for the stability claim, the long sliding run
        "chattering": len(base_sc) * len(CHATTERING_CONFIGS) * len(CHATTERING_PERIODS) * len(CHATTERING_LAGS),
        "paired": len(base_sc) * n_paired,  # one experiment of one spec at a time
        "report": 1,
    }


def _load_all(
    sdir: Path, horizon: float | None, variants: bool
) -> tuple[dict[str, Scenario], dict[str, dict[str, Scenario]]]:
    """The base scenarios by key and the variants by base key and name; a bad file fails here, before any run."""
    base_sc = {b.key: load(sdir / b.file, horizon=horizon) for b in BASE_SCENARIOS}
    base_paths = {(sdir / b.file).resolve(): b.key for b in BASE_SCENARIOS}
    var_sc: dict[str, dict[str, Scenario]] = {}
    for vf in sorted((sdir / "variants").glob("*.toml")) if variants else []:
        sc = load(vf, horizon=horizon)
        var_sc.setdefault(base_of(vf, base_paths) or "other", {})[sc.name] = sc
    return base_sc, var_sc


def reproduce(
    out: str | os.PathLike[str],
    *,
    scenario_dir: str | os.PathLike[str] | None = None,
    horizon: float | None = None,
    formats: Sequence[str] = ("png", "pdf"),
    variants: bool = True,
    traces: bool = True,
    progress: bool = True,
    command: str | None = None,
    paired: PairedSpec | Sequence[PairedSpec] | None = None,
    on_warning: Callable[[str], None] | None = None,
) -> ReproduceResult:
    """Run the whole reproduction and write figures, tables, data files and the report into ``out``.

    Nothing is written outside ``out``.

    Parameters
    ----------
    out : path
        Output directory (created).
    scenario_dir : path, optional
        Directory of ``setpoint.toml``, ``path_following.toml`` and ``variants/``
        (:func:`hosmc.scenario_io.find_scenario_dir`).
    horizon : float, optional
        Shorten every scenario to this horizon [s], scaling event times and windows (smoke tests). The
        report then says it is not the paper's experiment.
    formats : sequence of str
        Figure formats (``"png"``, ``"pdf"``).
    variants : bool
        Run the variant files (the sensitivity table).
    traces : bool
        Write the traces of the base runs under ``out/runs/``.
    progress : bool
        Show a progress bar on stderr.
    command : str, optional
        The command line quoted in the report; default ``hosmc reproduce --out <out>``.
    paired : PairedSpec or sequence of PairedSpec, optional
        Also compare the controllers, each with its parameters (tuned ones, :class:`hosmc.paper.fair.
        PairedSpec`; several: one comparison per spec, e.g. per tuning budget), on each experiment's held-out
        draws (``studies/heldout/``, full horizon whatever ``horizon``): paired verdicts with bootstrap
        intervals, written to ``paired.json``, every draw's metrics to ``paired_draws.parquet``, and a report
        section. Default: not run.
    on_warning : callable, optional
        Called with one line per installed plug-in that cannot be imported (:func:`broken_plugins`), before
        anything is written; the reproduction does not use plug-ins and goes on. Default:
        :func:`warnings.warn`.

    Returns
    -------
    ReproduceResult
    """
    t_start = time.perf_counter()
    out = Path(out)
    sdir = find_scenario_dir(scenario_dir, required=tuple(b.file for b in BASE_SCENARIOS))
    base_sc, var_sc = _load_all(sdir, horizon, variants)
    nof_sc = {k: without_force(sc) for k, sc in base_sc.items()}
    warn = on_warning if on_warning is not None else (lambda m: warnings.warn(m, stacklevel=3))
    for msg in broken_plugins():
        warn(msg)
    claim(out, "reproduce", ())  # the rule of every command (hosmc.outdir); cli records the files at the end

    var_of_base_sc = {k: m for k, m in var_sc.items() if k in base_sc}
    n_other = sum(len(sc.controllers) for k, m in var_sc.items() if k not in base_sc for sc in m.values())
    specs = [] if paired is None else [paired] if isinstance(paired, PairedSpec) else list(paired)
    steps = _steps(base_sc, var_of_base_sc, n_other, len(specs))
    n_runs = steps["runs"] + steps["orders"] + steps["long"] + steps["chattering"]
    bar, tick = _progress(sum(steps.values()), progress)
    try:
        base: dict[str, tuple[Scenario, Mapping[str, Run]]] = {
            k: (sc, run_scenario(sc, keep=True, tick=tick)) for k, sc in base_sc.items()
        }
        nof = {k: run_scenario(sc, keep=True, tick=tick) for k, sc in nof_sc.items()}
        var = {k: {n: (sc, run_scenario(sc, keep=False, tick=tick)) for n, sc in m.items()} for k, m in var_sc.items()}
        # a variant that derives from no base experiment is run and recorded, but compared with nothing
        var_of_base = {k: v for k, v in var.items() if k in base}
        # the numerical sensitivity of every compared metric: perturbed reruns, one batch per controller
        t_env = time.perf_counter()
        envelopes: dict[str, Any] = {
            k: env.measure(sc, runs, nof=nof[k], traces=True, tick=tick) for k, (sc, runs) in base.items()
        }
        for m in var_of_base.values():
            for vname, (vsc, vruns) in m.items():
                envelopes[vname] = env.measure(vsc, vruns, tick=tick)
        env_runs = sum(len(env.perturbed_setups(sc.setup(n))) for k, (sc, rr) in base.items() for n in rr)
        env_runs += sum(
            len(env.perturbed_setups(vsc.setup(n))) for m in var_of_base.values() for vsc, rr in m.values() for n in rr
        )
        env_wall = time.perf_counter() - t_env
        files = make_figures(out, base, formats, tick)

        tables_md = {}
        for bs in BASE_SCENARIOS:
            sc, runs = base[bs.key]
            rows = table_rows(bs.key, runs)
            write_table_csv(out / f"{bs.table_stem}.csv", rows)
            tables_md[bs.key] = rep.table_markdown(bs, sc, rows)
            atomic_write_text(out / f"{bs.table_stem}.md", tables_md[bs.key])
            files += [out / f"{bs.table_stem}.csv", out / f"{bs.table_stem}.md"]

        # the title's "third order": accuracy orders of s, s', s'' against Ts, without the pulse
        orders = {k: [order_runs(sc, d, tick) for d in ("explicit", "implicit")] for k, sc in nof_sc.items()}
        sliding, implicit = {}, {}
        for k, sc in nof_sc.items():
            sliding[k] = sliding_run(sc)
            tick(f"{sc.name}: the long sliding run")
        for k, sc in base_sc.items():
            implicit[k] = implicit_run(sc)
            tick(f"{sc.name}: the implicit law's Lyapunov function")
        claims = decide_claims(base, nof, var_of_base, orders, envelopes, implicit, sliding)
        # the chattering study on both experiments, and the output-feedback variants beside the base runs
        chat_rows = {k: chattering_runs(sc, tick) for k, sc in base_sc.items()}
        chat_md = rep.chattering_markdown(chat_rows, base_sc)
        of_md = rep.output_feedback_markdown(base, var_of_base)
        srows = sensitivity_rows(base, var_of_base, envelopes)
        sens_md = rep.sensitivity_markdown(srows, next(iter(base_sc.values())))
        write_sensitivity_csv(out / "sensitivity.csv", srows)
        atomic_write_text(out / "sensitivity.md", sens_md)
        files += [out / "sensitivity.csv", out / "sensitivity.md"]

        if traces:
            for key, (_sc, runs) in base.items():
                for n, r in runs.items():
                    if r.result is not None:
                        files += list(r.result.save(out / "runs" / key / n))
        all_runs = [r.as_dict() for _, rr in base.values() for r in rr.values()]
        all_runs += [
            dict(r.as_dict(), scenario=f"{r.scenario} (without pulses)") for rr in nof.values() for r in rr.values()
        ]
        all_runs += [r.as_dict() for m in var.values() for _, rr in m.values() for r in rr.values()]
        files.append(write_json(out / "metrics.json", all_runs))
        files.append(write_json(out / "claims.json", [c.as_dict() for c in claims]))
        files.append(write_json(out / "chattering.json", chat_rows))
        files.append(
            write_json(
                out / "envelope.json",
                {
                    "epsilon": env.EPSILON, "steps": list(env.STEPS), "knobs": list(env.KNOBS), "runs": env_runs,
                    "wall_time_s": env_wall,
                    "rows": env.envelope_rows(envelopes, (*MetricSpec.NAMES, *env.DERIVED, "status")),
                },
            )
        )  # fmt: skip

        fair_md, fair_head, paired_runs = "", "", 0
        if paired is not None:
            comps = []
            for spec in specs:
                for k in base_sc:  # one experiment at a time, for the bar
                    comps += run_paired([k], spec)
                    tick(f"paired comparison on {k}")
            files.append(write_draws(out / "paired_draws.parquet", comps))
            paired_runs = sum(c.runs for c in comps)
            files.append(write_json(out / "paired.json", [c.as_dict() for c in comps]))
            fair_md, fair_head = fair_markdown(comps), budget_headline(comps)
        report = rep.render_report(
            scenarios=base_sc,
            tables=tables_md,
            claims=claims,
            sensitivity=sens_md,
            assumptions=rep.assumptions_markdown(assumption_rows(base_sc, {k: list(m) for k, m in var_sc.items()})),
            horizon=horizon,
            command=command or f"hosmc reproduce --out {out}",
            n_runs=n_runs + env_runs + paired_runs,
            formats=formats,
            chattering=chat_md,
            output_feedback=of_md,
            sensitivity_envelope=rep.envelope_markdown(envelopes, base_sc, list(env.KNOBS), env.EPSILON, env.STEPS),
            fair=fair_md,
            fair_headline=fair_head,
        )
        atomic_write_text(out / "REPORT.md", report)
        files.append(out / "REPORT.md")
        tick("report")
    finally:
        bar.close()
    return ReproduceResult(out, files, claims, report, time.perf_counter() - t_start)
