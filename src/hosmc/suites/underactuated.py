"""The underactuated suite: ``hosmc reproduce --suite underactuated --out DIR``.

Plants with fewer inputs than axes under the laws for them, with the verdict rules of the paper's report
(:mod:`hosmc.stats`: single runs compared within their measured numerical sensitivity, paired draws with a
bootstrap interval and the tie rule). It reads the scenario files of ``scenarios/underactuated/`` and writes,
only under ``DIR``:

* the crane (``crane_step*.toml``): the three hierarchical laws with the gains of OpenSMC's example script on
  Qian and Yi's crane, nominal and with OpenSMC's disturbance, and (``crane_published.toml``) the incremental
  and combining laws with the gains and the 500 N clip of the script that made OpenSMC's published table,
  scored by OpenSMC's metrics (:mod:`hosmc.suites.crane_metrics`) beside its published numbers and by hosmc's;
  the same benchmark with sensor noise, a force limit, the implicit laws and output feedback (``crane_noise``,
  ``crane_force_limit``, ``crane_implicit``, ``crane_output_feedback``); a parameter-spread study (payload
  mass and cable length drawn, the laws paired); the aggregated law's gains tuned under that spread
  (``tune_crane.toml``, :func:`hosmc.study.tune.tune`, written under ``DIR/tune_crane/``) and the tuned gains
  paired with OpenSMC's on the spread study's draws, which the tuning never saw;
* the cart-pole with its cart (``cart_pole_offset.toml``): cart and pole from an offset, robustness to the pole
  mass, cart friction and a force pulse (paired draws), and the swing-up and catch from hanging
  (``cart_pole_swing_up.toml``'s swing-up under :class:`hosmc.controllers.supervisor.Supervisor` with the
  offset file's ``lqr_smc``, built from the two files; ``cart_pole_supervised.toml`` is the same in one file);
* the double pendulum on a cart (``double_pendulum_offset.toml``): the LQR-surface law (n = 3) from a small
  offset, and the offsets and mass mismatches it tolerates;
* ``REPORT.md``, the tables as CSV, ``metrics.json`` (every run's metrics and envelopes), ``verdicts.json``,
  figures ``ua_*.png`` (and PDF), traces of the cart-pole and double-pendulum runs under ``runs/``.

``make reproduce`` copies ``REPORT.md`` to the repository's ``UNDERACTUATED.md`` and the PNG figures to
``docs/underactuated/``.

The LQR-surface coefficients in the scenario files are the design of :data:`DESIGNS` (``Q``, ``R``), copied
there so that ``hosmc run`` runs the files; the suite recomputes the design and refuses a file whose
coefficients differ from it (:func:`check_designs`). Likewise the crane files' gains and force limit are
copies of OpenSMC's gain sets (:data:`hosmc.suites.crane_metrics.CONFIGS`): :func:`check_gains` refuses a copy
that differs.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..outdir import claim
from ..results import atomic_write_text, to_jsonable
from ..scenario import Scenario, ScenarioError
from ..scenario_io import find_scenario_dir, load
from ..signals import Pulse, Signal
from ..stats import Verdict, compare_paired, compare_single
from . import ua_report as rep
from .ua_runs import Case, Outcome, run_cases

__all__ = [
    "COMMAND", "FILES", "DESIGNS", "CRANE_CASES", "CRANE_BEYOND", "CRANE_SPREAD", "CART_SPREAD", "DP_OFFSETS",
    "DP_MASS_SCALES", "SENSITIVITY_DRAWS", "GAIN_SETS", "TUNING", "TUNED", "UAResult", "check_designs", "check_gains",
    "load_scenarios", "load_tuning", "tune_crane", "reproduce",
]  # fmt: skip

#: The command that owns an output directory of this suite (:mod:`hosmc.outdir`): not the paper's, so neither
#: suite writes into the other's directory.
COMMAND = "reproduce --suite underactuated"
SUBDIR = "underactuated"
CRANE_CASES = ("crane_step", "crane_step_disturbance", rep.CRANE_PUBLISHED)
CRANE_BEYOND = ("crane_noise", "crane_force_limit", "crane_implicit", "crane_output_feedback")
FILES = (*CRANE_CASES, *CRANE_BEYOND, "cart_pole_offset", "cart_pole_swing_up", "double_pendulum_offset")
#: The tuning study of the crane (a study file with a [tune] table, beside the scenario files): its base is
#: ``crane_step.toml``, its draws those of :data:`CRANE_SPREAD`'s ranges with another seed.
TUNING = "tune_crane"
TUNED = rep.TUNED
#: The gain set of :data:`hosmc.suites.crane_metrics.CONFIGS` each crane file's laws copy (gains and force limit).
GAIN_SETS = {"crane_step": "script", "crane_step_disturbance": "script", rep.CRANE_PUBLISHED: "paper"}

#: The LQR-surface designs (:func:`hosmc.controllers.lqr_surface.lqr_surface`) whose coefficients the scenario
#: files hold: ``{file: {controller: (Q diagonal, R)}}``.  GUESS weights (not tuned to any result).
DESIGNS: dict[str, dict[str, tuple[tuple[float, ...], float]]] = {
    "cart_pole_offset": {"lqr_smc": ((1.0, 10.0, 1.0, 1.0), 0.1)},
    "double_pendulum_offset": {"lqr_smc": ((1.0, 10.0, 10.0, 1.0, 1.0, 1.0), 0.1)},
}
#: Relative tolerance of a scenario file's copy of a designed coefficient (the design is a numerical
#: linearisation and a Riccati solve: its last digits may differ between machines).
DESIGN_RTOL = 1e-6

#: The crane's parameter-spread study: ``n`` draws of the true payload mass and cable length, uniform in the
#: ranges (the controller's model stays Qian and Yi's crane). GUESS ranges, sized for minutes on 2 cores.
CRANE_SPREAD = {"n": 24, "seed": 20261220, "m": (2.5, 7.5), "l": (0.8, 1.3)}
#: The cart-pole's robustness study: the true pole mass and cart friction drawn, a force pulse on the cart at
#: mid-horizon (magnitude drawn, 0.1 s). GUESS ranges.
CART_SPREAD = {"n": 48, "seed": 20261221, "m": (0.05, 0.2), "b_c": (0.0, 0.5), "pulse": (-10.0, 10.0),
               "pulse_duration": 0.1}  # fmt: skip
#: Draws whose rounding-level reruns measure the numerical sensitivity of a paired study (as hosmc.paper.fair).
SENSITIVITY_DRAWS = 2
#: Double pendulum: initial offsets of both links [rad] and scales of the true upper-link mass m2 tried.
DP_OFFSETS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
DP_MASS_SCALES = (0.5, 1.5, 2.0, 3.0)
#: Metrics of the paired comparisons (lower is better).
PAIRED_METRICS = ("IAE.x", "IAE.theta", "TV", "residual_swing_deg")


@dataclass
class UAResult:
    """What :func:`reproduce` wrote: the output directory, the files, the report and the wall time [s]."""

    out: Path
    files: list[Path]
    report: str
    wall_time_s: float
    runs: int


def write_json(path: Path, data: Any) -> Path:
    """``data`` as JSON (NaN as ``null``, :func:`hosmc.results.to_jsonable`)."""
    atomic_write_text(path, json.dumps(to_jsonable(data), indent=1, allow_nan=False) + "\n")
    return path


def check_designs(scenarios: Mapping[str, Scenario]) -> None:
    """Refuse a scenario file whose LQR-surface coefficients are not the design of :data:`DESIGNS`."""
    from ..controllers.lqr_surface import lqr_surface

    for key, laws in DESIGNS.items():
        sc = scenarios[key]
        for name, (Q, R) in laws.items():
            want = lqr_surface(sc.plant, Q=list(Q), R=R)
            have = sc.controllers[name]
            for f in ("c1", "c2", "c3", "d1", "d2", "d3"):
                a, b = getattr(have, f), getattr(want, f)
                if not math.isclose(a, b, rel_tol=DESIGN_RTOL, abs_tol=1e-12):
                    raise ScenarioError(sc.source, f"controllers.{name}.{f}", f"must be the LQR design with Q = "
                                        f"diag{Q}, R = {R}, which gives {b!r}", a)  # fmt: skip


def _check_law(sc: Scenario, name: str, config: str) -> None:
    """Refuse ``sc`` unless its law ``name`` has every parameter and the force limit of gain set ``config``."""
    from .crane_metrics import CONFIGS, law_gains

    where = f"OpenSMC's {config} gain set ({CONFIGS[config]['source']}, hosmc.suites.crane_metrics.CONFIGS)"
    if name not in sc.controllers:
        raise ScenarioError(sc.source, "scenario.controllers", f"must hold {name} (its row of {where})",
                            list(sc.controllers))  # fmt: skip
    have = dataclasses.asdict(sc.controllers[name])
    for k, want in law_gains(name, config).items():
        if have[k] != want:
            raise ScenarioError(sc.source, f"controllers.{name}.{k}", f"must be {want!r}, the value of {where}",
                                have[k])  # fmt: skip
    want_u = CONFIGS[config]["u_max"][name]
    acts = sc.actuator if isinstance(sc.actuator, tuple) else (sc.actuator,)
    if acts[0].u_max != want_u:
        raise ScenarioError(sc.source, "actuator.u_max", f"must be {want_u!r} N for {name}, the force limit of "
                            f"{where}", acts[0].u_max)  # fmt: skip


def check_gains(scenarios: Mapping[str, Scenario]) -> None:
    """Refuse a crane file whose gains or force limit are not the gain set of :data:`GAIN_SETS`, and a file of
    :data:`hosmc.suites.ua_report.PUBLISHED_RUNS` whose law is not the published table's (``"paper"``)."""
    for key, config in GAIN_SETS.items():
        for name in scenarios[key].controllers:
            _check_law(scenarios[key], name, config)
    for name, key in rep.PUBLISHED_RUNS.items():
        _check_law(scenarios[key], name, "paper")


def load_scenarios(
    scenario_dir: str | os.PathLike[str] | None = None, horizon: float | None = None
) -> dict[str, Scenario]:
    """Every scenario file of the suite, validated (the first bad one is the error, before anything runs)."""
    sdir = find_scenario_dir(scenario_dir, required=tuple(f"{SUBDIR}/{f}.toml" for f in FILES))
    scs = {f: load(sdir / SUBDIR / f"{f}.toml", horizon=horizon) for f in FILES}
    check_designs(scs)
    check_gains(scs)
    return scs


def _cases(sc: Scenario, *, opensmc: bool = False, envelope: bool = True, keep: bool = True) -> list[Case]:
    return [Case(f"{sc.name}/{c}", sc.setup(c), sc.metrics, opensmc, envelope, keep) for c in sc.controllers]


def _draws(spec: Mapping[str, Any], n: int | None) -> tuple[int, np.random.Generator]:
    return (int(spec["n"]) if n is None else int(n)), np.random.default_rng(int(spec["seed"]))


def crane_spread_cases(
    sc: Scenario, n: int | None = None, laws: Mapping[str, Any] | None = None
) -> tuple[list[Case], list[dict[str, float]]]:
    """The crane's spread study: ``n`` draws (default :data:`CRANE_SPREAD`) of the true ``m`` and ``l``, every law
    on every draw; the first :data:`SENSITIVITY_DRAWS` draws with their rounding-level reruns.

    ``laws``: the setups by name (default every controller of ``sc``); the same draws for any laws."""
    n, rng = _draws(CRANE_SPREAD, n)
    draws = [{"m": float(rng.uniform(*CRANE_SPREAD["m"])), "l": float(rng.uniform(*CRANE_SPREAD["l"]))}
             for _ in range(n)]  # fmt: skip
    bases = {c: sc.setup(c) for c in sc.controllers} if laws is None else laws
    cases = []
    for c, base in bases.items():
        for j, d in enumerate(draws):
            s = dataclasses.replace(base, plant=base.plant.with_true(**d))
            cases.append(Case(f"crane_spread/{c}/{j}", s, sc.metrics, False, j < SENSITIVITY_DRAWS, False))
    return cases, draws


def load_tuning(scenario_dir: str | os.PathLike[str] | None = None, horizon: float | None = None,
                draws: int | None = None) -> Any:  # fmt: skip
    """The crane's tuning study (:data:`TUNING`), validated; ``horizon`` shortens its runs as
    :func:`hosmc.scenario_io.load` does (a ``[set]`` of :func:`~hosmc.scenario_io.horizon_overrides`), ``draws``
    caps its training and held-out draws (smoke runs)."""
    from ..scenario import read_toml
    from ..scenario_io import horizon_overrides
    from ..study.tune_spec import parse_tune

    sdir = find_scenario_dir(scenario_dir, required=(f"{SUBDIR}/{TUNING}.toml",))
    path = sdir / SUBDIR / f"{TUNING}.toml"
    doc = read_toml(path, "study file")
    if horizon is not None:
        base = path.parent / doc["study"]["base"]
        nested: dict[str, Any] = {}
        for key, v in horizon_overrides(read_toml(base, "scenario file"), horizon, str(base)).items():
            *head, last = key.split(".")
            node = nested
            for h in head:
                node = node.setdefault(h, {})
            node[last] = v
        doc["set"] = nested
    if draws is not None:
        doc["study"]["samples"] = min(int(doc["study"]["samples"]), int(draws))
        doc["tune"]["test_samples"] = min(int(doc["tune"].get("test_samples", draws)), int(draws))
    return parse_tune(doc, str(path), path.parent)


def tune_crane(spec: Any, out: Path) -> Any:
    """Run the tuning study ``spec`` into ``out`` (:func:`hosmc.study.tune.tune`; a rerun of the same study
    resumes it). A tuning directory of another study (an earlier run of the suite with another horizon or draws)
    is the suite's own earlier output and is replaced."""
    import shutil

    from ..outdir import owner
    from ..study.tune import tune
    from ..study.tune_dir import TUNE_JSON

    tj = out / TUNE_JSON
    if tj.exists() and owner(out) == "tune" and json.loads(tj.read_text()).get("hash") != spec.hash:
        shutil.rmtree(out)
    return tune(spec, out, plots=False)


def cart_spread_cases(sc: Scenario, n: int | None = None) -> tuple[list[Case], list[dict[str, float]]]:
    """The cart-pole's robustness study (:data:`CART_SPREAD`): pole mass, cart friction, a force pulse at T/2."""
    n, rng = _draws(CART_SPREAD, n)
    draws = [{"m": float(rng.uniform(*CART_SPREAD["m"])), "b_c": float(rng.uniform(*CART_SPREAD["b_c"])),
              "pulse": float(rng.uniform(*CART_SPREAD["pulse"]))} for _ in range(n)]  # fmt: skip
    t_pulse = sc.T / 2.0
    dur = min(CART_SPREAD["pulse_duration"], sc.T / 100.0)
    cases = []
    for c in sc.controllers:
        base = sc.setup(c)
        for j, d in enumerate(draws):
            du = (Signal(pulses=(Pulse(d["pulse"], t_pulse, dur),)),)
            s = dataclasses.replace(base, plant=base.plant.with_true(m=d["m"], b_c=d["b_c"]), d_u=du)
            cases.append(Case(f"cart_spread/{c}/{j}", s, sc.metrics, False, j < SENSITIVITY_DRAWS, False))
    return cases, draws


def tuning_record(spec: Any, tuned: Any, where: Path) -> dict[str, Any]:
    """What the report says of a tuning run: the study's choices (spread, cost, budget) and what it found."""
    train, test = spec.train, spec.test
    return {
        "source": spec.source, "directory": where.name, "controller": spec.controller, "budget": spec.budget,
        "batch": spec.batch, "sampler": spec.sampler, "seed": spec.seed,
        "train_draws": train.n_samples, "train_seed": train.seed, "test_draws": test.n_samples,
        "test_seed": test.seed, "vary": [v.describe() if hasattr(v, "describe") else str(v) for v in train.vary],
        "cost": dict(spec.cost), "aggregate": spec.aggregate, "worst_weight": spec.worst_weight,
        "cvar_level": spec.cvar_level, "penalty": spec.penalty,
        "bounds": {p.name: [p.low, p.high, p.log] for p in spec.params},
        "start": dict(tuned.start_params), "best": dict(tuned.best_params),
        "train_cost": {"start": tuned.start_train_cost, "best": tuned.train_cost},
        "test_cost": {"start": tuned.start_test_cost, "best": tuned.test_cost},
        "trials": tuned.n_trials, "wall_time_s": tuned.wall_time_s,
    }  # fmt: skip


def paired_verdicts(
    outcomes: Mapping[str, Outcome], study: str, laws: Sequence[str], n: int, metrics: Sequence[str] = PAIRED_METRICS
) -> dict[str, Any]:
    """Every pair of ``laws`` on ``metrics`` over the draws both ran to the end: :func:`hosmc.stats.compare_paired`
    with the sensitivity floor of :mod:`hosmc.paper.fair` (each law's largest relative spread over the reruns of
    the first draws, times its mean)."""
    vals = {c: {m: np.array([outcomes[f"{study}/{c}/{j}"].metrics[m] for j in range(n)]) for m in metrics}
            for c in laws}  # fmt: skip
    ok = {c: np.array([outcomes[f"{study}/{c}/{j}"].ok for j in range(n)]) for c in laws}
    rel: dict[str, dict[str, float]] = {}
    for c in laws:
        rel[c] = {}
        for m in metrics:
            r = 0.0
            for j in range(min(SENSITIVITY_DRAWS, n)):
                e = outcomes[f"{study}/{c}/{j}"].envelopes.get(m)
                if e is None:
                    continue
                x = e.relative if e.lost == 0 else math.inf
                if not math.isnan(x):
                    r = max(r, x)
            rel[c][m] = r
    pairs: list[dict[str, Any]] = []
    for i, a in enumerate(laws):
        for b in laws[i + 1:]:
            both = ok[a] & ok[b]
            row: dict[str, Any] = {"a": a, "b": b, "pairs": int(both.sum()), "verdicts": {}}
            for m in metrics:
                x, y = vals[a][m][both], vals[b][m][both]
                fin = np.isfinite(x) & np.isfinite(y)
                x, y = x[fin], y[fin]
                if x.size < 2:
                    row["verdicts"][m] = None
                    continue
                floor = rel[a][m] * abs(float(np.mean(x))) + rel[b][m] * abs(float(np.mean(y)))
                floor = floor if math.isfinite(floor) else math.inf
                row["verdicts"][m] = compare_paired(x, y, floor)
            pairs.append(row)
    return {"draws": n, "failed": {c: int(n - ok[c].sum()) for c in laws}, "relative_sensitivity": rel,
            "means": {c: {m: float(np.mean(vals[c][m][ok[c]])) if ok[c].any() else math.nan for m in metrics}
                      for c in laws},
            "pairs": pairs}  # fmt: skip


def single_verdict(a: Outcome, b: Outcome, metric: str) -> Verdict | None:
    """``a`` against ``b`` on ``metric`` (single runs, within their envelopes); None when either is not finite."""
    x, y = a.metrics.get(metric, math.nan), b.metrics.get(metric, math.nan)
    if not (math.isfinite(x) and math.isfinite(y)):
        return None
    return compare_single(x, y, a.spread(metric), b.spread(metric))


def swing_up_case(swing: Scenario, offset: Scenario, catch: str = "lqr_smc") -> Case:
    """The swing-up file's law under a supervisor that hands over to ``offset``'s ``catch`` law near upright."""
    from ..controllers.supervisor import Supervisor

    base = swing.setup(next(iter(swing.controllers)))
    sup = Supervisor(base.laws[0], offset.controllers[catch])
    return Case(f"{swing.name}/supervisor", dataclasses.replace(base, laws=(sup,)), swing.metrics, False, True, True)


def dp_tolerance_cases(sc: Scenario) -> list[Case]:
    """The double pendulum's law from larger offsets (both links) and with a heavier or lighter true upper link."""
    base = sc.setup("lqr_smc")
    n = base.plant.n
    cases = []
    for a in DP_OFFSETS:
        x0 = ((0.0, a, a), (0.0,) * n)
        cases.append(Case(f"dp_offset/{a:g}", dataclasses.replace(base, x0=x0), sc.metrics, False, False, False))
    for f in DP_MASS_SCALES:
        s = dataclasses.replace(base, plant=base.plant.with_true(m2=base.plant.params.m2 * f))
        cases.append(Case(f"dp_mass/{f:g}", s, sc.metrics, False, False, False))
    return cases


def _progress(total: int, enabled: bool) -> tuple[Any, Callable[[str], None]]:
    from ..study.progress import progress_bar

    bar = progress_bar(total, "hosmc reproduce --suite underactuated", "run", enabled, terminal_only=False)

    def tick(what: str) -> None:
        bar.set_postfix_str(what, refresh=False)
        bar.update(1)

    return bar, tick


def reproduce(
    out: str | os.PathLike[str],
    *,
    scenario_dir: str | os.PathLike[str] | None = None,
    horizon: float | None = None,
    formats: Sequence[str] = ("png", "pdf"),
    traces: bool = True,
    progress: bool = True,
    command: str | None = None,
    draws: int | None = None,
) -> UAResult:
    """Run the underactuated suite and write its tables, figures, data and ``REPORT.md`` into ``out`` only.

    Parameters
    ----------
    out : path
        Output directory (created; :func:`hosmc.outdir.claim` under :data:`COMMAND`).
    scenario_dir : path, optional
        The directory holding ``underactuated/`` (:func:`hosmc.scenario_io.find_scenario_dir`).
    horizon : float, optional
        Shorten every scenario to this horizon [s] (smoke tests; the report says so).
    formats : sequence of str
        Figure formats.
    traces : bool
        Write the traces of the cart-pole and double-pendulum runs under ``out/runs/``.
    progress : bool
        A progress bar on stderr.
    command : str, optional
        The command line quoted in the report.
    draws : int, optional
        Draws of each paired study (default :data:`CRANE_SPREAD` and :data:`CART_SPREAD`'s ``n``); at least 2.

    Returns
    -------
    UAResult
    """
    t_start = time.perf_counter()
    out = Path(out)
    scs = load_scenarios(scenario_dir, horizon)  # every file validated before anything is written
    tspec = load_tuning(scenario_dir, horizon, draws)
    claim(out, COMMAND, ())
    crane = [c for f in CRANE_CASES for c in _cases(scs[f], opensmc=True, keep=f != rep.CRANE_PUBLISHED)]
    beyond = [c for f in CRANE_BEYOND for c in _cases(scs[f], opensmc=True, keep=False)]
    spread, crane_draws = crane_spread_cases(scs["crane_step"], draws)
    cart = _cases(scs["cart_pole_offset"])
    cart_sp, cart_draws = cart_spread_cases(scs["cart_pole_offset"], draws)
    swing = swing_up_case(scs["cart_pole_swing_up"], scs["cart_pole_offset"])
    dp = _cases(scs["double_pendulum_offset"])
    dp_tol = dp_tolerance_cases(scs["double_pendulum_offset"])
    bar, tick = _progress(len(crane) + len(beyond) + 2 * len(spread) // 3 + len(cart) + len(cart_sp) + 1
                          + len(dp) + len(dp_tol) + 3, progress)  # fmt: skip
    try:
        # the aggregated law tuned under the spread, then run with the tuned gains on the spread study's draws
        tuned = tune_crane(tspec, out / TUNING)
        tick("tuning")
        agg = scs["crane_step"].setup(tspec.controller)
        law = dataclasses.replace(agg.laws[0], **tuned.best_params)
        tuned_cases, _ = crane_spread_cases(scs["crane_step"], draws, {TUNED: dataclasses.replace(agg, laws=(law,))})
        everything = [*crane, *beyond, *spread, *tuned_cases, *cart, *cart_sp, swing, *dp, *dp_tol]
        res = run_cases(everything, tick)
        from ..controllers.supervisor import switch_times

        sw = res[swing.key]
        if sw.result is not None:
            sw.extra["switches"] = [{"t": x.t, "k": x.k, "kind": "catch" if x.after > x.before else "release"}
                                    for x in switch_times(sw.result)]  # fmt: skip
        n_runs = sum(1 + o.reruns for o in res.values())
        files: list[Path] = [tuned.best_toml, tuned.summary_json, tuned.summary_md]
        from .ua_figures import make_figures

        files += make_figures(out, scs, res, formats)
        tick("figures")
        laws = list(scs["crane_step"].controllers)
        sp = paired_verdicts(res, "crane_spread", laws, len(crane_draws))
        sp["draws_values"] = crane_draws
        cart_laws = list(scs["cart_pole_offset"].controllers)
        csp = paired_verdicts(res, "cart_spread", cart_laws, len(cart_draws))
        csp["draws_values"] = cart_draws
        tsp = paired_verdicts(res, "crane_spread", [TUNED, tspec.controller], len(crane_draws))  # a: the tuned
        tsp["tuning"] = tuning_record(tspec, tuned, out / TUNING)
        tables = rep.Tables(scs, res, sp, csp, single_verdict, tsp)
        for stem, rows in tables.csv_tables().items():
            files.append(rep.write_csv(out / f"{stem}.csv", rows))
        if traces:
            for o in res.values():
                if o.result is not None and not o.key.startswith("crane"):
                    files += list(o.result.save(out / "runs" / o.key))
        files.append(write_json(out / "metrics.json", [o.as_dict() for o in res.values()]))
        files.append(write_json(out / "verdicts.json", tables.verdicts_data()))
        report = rep.render(tables, horizon=horizon, command=command or f"hosmc {COMMAND} --out {out}",
                            n_runs=n_runs, formats=formats, wall_s=time.perf_counter() - t_start)  # fmt: skip
        atomic_write_text(out / "REPORT.md", report)
        files.append(out / "REPORT.md")
        tick("report")
    finally:
        bar.close()
    return UAResult(out, files, report, time.perf_counter() - t_start, n_runs)

