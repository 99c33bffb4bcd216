"""``hosmc tune``: resuming equals an uninterrupted run, the held-out set is never seen by the optimiser,
best.toml runs with ``hosmc run``, tuning improves the motor study, failed runs are penalised, and the
output directory is guarded."""

from __future__ import annotations

import dataclasses
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("optuna")

from test_tune_spec import STUDY  # noqa: E402

from hosmc import cli  # noqa: E402
from hosmc._version import code_fingerprint  # noqa: E402
from hosmc.outdir import OutputDirError  # noqa: E402
from hosmc.resources import study_dir  # noqa: E402
from hosmc.scenario import ScenarioError  # noqa: E402
from hosmc.study import tune as tm  # noqa: E402
from hosmc.study import tune_cost, tune_optuna  # noqa: E402
from hosmc.study.store import StoreError  # noqa: E402
from hosmc.study.tune_spec import load_tune, parse_tune  # noqa: E402


def _spec(tmp_path: Path, sampler: str = "cmaes", **tune: object):
    doc = tomllib.loads(STUDY)
    doc["tune"]["sampler"] = sampler
    doc["tune"].update(tune)
    return parse_tune(doc, str(tmp_path / "study.toml"), tmp_path)


class _KilledError(Exception):
    pass


@pytest.mark.parametrize("sampler", ["cmaes", "tpe"])
def test_resumed_after_a_kill_equals_an_uninterrupted_run(tmp_path: Path, monkeypatch, sampler: str) -> None:
    spec = _spec(tmp_path, sampler, budget=14, batch=4)
    full = tm.tune(spec, tmp_path / "full", plots=False)

    # a kill in the middle of round 2 (trials 8..11 asked, not told): the evaluation raises
    real = tm.evaluate_candidates
    calls = {"n": 0}

    def dying(*a, **k):
        calls["n"] += 1
        if calls["n"] == 3:
            raise _KilledError
        return real(*a, **k)

    monkeypatch.setattr(tune_optuna, "evaluate_candidates", dying)  # the optimiser's rounds
    with pytest.raises(_KilledError):
        tm.tune(spec, tmp_path / "resumed", plots=False)
    monkeypatch.setattr(tune_optuna, "evaluate_candidates", real)
    import optuna

    left = optuna.load_study(study_name=tm.STUDY_NAME, storage=f"sqlite:///{tmp_path / 'resumed' / tm.STORAGE}")
    states = [t.state.name for t in sorted(left.get_trials(), key=lambda t: t.number)]
    assert states == ["COMPLETE"] * 8 + ["RUNNING"] * 4  # really interrupted mid-round
    # a partial run (whole rounds), then the rest: the same command resumes
    part = tm.tune(spec, tmp_path / "resumed", budget=12, plots=False)
    assert part.computed == 4 and part.n_trials == 12
    res = tm.tune(spec, tmp_path / "resumed", plots=False)
    assert res.computed == 2 and res.n_trials == full.n_trials == 14
    assert res.trial_values == full.trial_values  # every trial, bit for bit
    assert res.best_params == full.best_params
    assert (tmp_path / "resumed" / "trials.csv").read_bytes() == (tmp_path / "full" / "trials.csv").read_bytes()
    assert res.test_cost == full.test_cost
    # and the trials are not all alike: the sampler moved
    assert len(set(full.trial_values)) > 5


def test_held_out_runs_are_never_evaluated_by_the_optimiser(tmp_path: Path, monkeypatch) -> None:
    import optuna

    spec = _spec(tmp_path, budget=8)
    told = {"n": 0}
    real_tell = optuna.Study.tell

    def tell(self, *a, **k):
        told["n"] += 1
        return real_tell(self, *a, **k)

    calls: list[tuple[int, set]] = []
    real_batch = tune_cost.run_batch

    def batch(setups, **k):
        calls.append((told["n"], {s.plant.params for s in setups}))
        return real_batch(setups, **k)

    monkeypatch.setattr(optuna.Study, "tell", tell)
    monkeypatch.setattr(tune_cost, "run_batch", batch)
    tm.tune(spec, tmp_path / "out", plots=False)
    train = {spec.train.scenario(j).plant.params for j in range(spec.train.n_samples)}
    test = {spec.test.scenario(j).plant.params for j in range(spec.test.n_samples)}
    assert train.isdisjoint(test)
    during = [p for n, p in calls if n < spec.budget]
    after = [p for n, p in calls if n >= spec.budget]
    assert len(during) == spec.budget // spec.batch  # one batch call per round
    assert all(p == train for p in during)  # every candidate on the whole training set, nothing else
    assert test in after  # the held-out set ran, after the last trial was told


def test_best_toml_runs_the_tuned_gains_with_hosmc_run(tmp_path: Path, capsys) -> None:
    spec = _spec(tmp_path, budget=8)
    res = tm.tune(spec, tmp_path / "t", plots=False)
    doc = tomllib.loads(res.best_toml.read_text())
    assert doc["controllers"]["smc"] == res.best_params
    assert "controllers" not in doc["scenario"]  # smc is one of the base's: its list is kept
    assert cli.main(["run", str(res.best_toml), "--out", str(tmp_path / "run"), "--no-plots", "-q"]) == 0
    meta = json.loads((tmp_path / "run" / "smc.json").read_text())
    params = meta["controller"]["params"]
    for k, v in res.best_params.items():
        assert params[k] == v
    assert res.best_params != res.start_params
    # the run uses the study's [set] (T = 2 s) on the base scenario
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["T"] == 2.0
    # the base's other controllers keep their parameters
    assert json.loads((tmp_path / "run" / "super_twisting.json").read_text())["controller"]["params"]["lam"] == 10.0


def test_best_toml_adds_a_controller_the_base_does_not_list(tmp_path: Path) -> None:
    from hosmc.resources import scenario_dir
    from hosmc.scenario_io import load

    base = (scenario_dir() / "setpoint.toml").resolve().as_posix()
    spec = parse_tune(tomllib.loads(PENDULUM.format(base=base)), "pendulum.toml", tmp_path)
    text = tm.best_toml(spec, {"K": 7.0, "lam": 3.0}, tmp_path / "o", spec.set_table)
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "best.toml").write_text(text)
    sc = load(tmp_path / "o" / "best.toml")
    assert list(sc.controllers) == ["apid_tosmc", "apid_sosmc", "atosmc", "smc"]
    assert (sc.controllers["smc"].K, sc.controllers["smc"].lam, sc.T) == (7.0, 3.0, 3.0)


def test_tuning_improves_the_cost_over_the_starting_gains(tmp_path: Path) -> None:
    # SMC on the current-limited motor (4 draws, 2 s), 16 candidates: a fast, real check
    spec = _spec(tmp_path, budget=16)
    res = tm.tune(spec, tmp_path / "smc", plots=True)
    print(
        f"\nsmc on the motor, {res.n_trials} trials: train cost (mean + 0.5 worst IAE) {res.start_train_cost:.4g} -> "
        f"{res.train_cost:.4g}, held-out {res.start_test_cost:.4g} -> {res.test_cost:.4g}"
    )
    assert res.train_cost < 0.7 * res.start_train_cost
    assert res.test_cost < 0.7 * res.start_test_cost  # the gain holds on draws the optimiser never saw
    assert [p.name for p in res.plots] == ["convergence.png", "parameters.png"]
    assert all(p.stat().st_size > 10_000 for p in res.plots)


@pytest.mark.slow
def test_tuning_improves_the_motor_study(tmp_path: Path) -> None:
    spec = load_tune(study_dir() / "tune_motor.toml")
    res = tm.tune(spec, tmp_path / "motor", plots=True)
    tr, te = res.tables["train"], res.tables["test"]

    def mean(t: dict, m: str) -> float:
        return t["metrics"][m]["mean"]

    print(
        f"\nmotor, {res.n_trials} trials: train cost {res.start_train_cost:.4g} -> {res.train_cost:.4g}, "
        f"held-out {res.start_test_cost:.4g} -> {res.test_cost:.4g}; held-out means: IAE "
        f"{mean(te['start'], 'IAE'):.4g} -> {mean(te['best'], 'IAE'):.4g} rad s, max |e| after the move "
        f"{mean(te['start'], 'peak_after_event'):.4g} -> {mean(te['best'], 'peak_after_event'):.4g} rad, saturated "
        f"share {mean(te['start'], 'saturated_share'):.3g} -> {mean(te['best'], 'saturated_share'):.3g}, TV "
        f"{mean(te['start'], 'TV'):.4g} -> {mean(te['best'], 'TV'):.4g} A"
    )
    assert res.train_cost < 0.85 * res.start_train_cost
    assert res.test_cost < 0.9 * res.start_test_cost
    assert te["best"]["failed"] == 0 and tr["best"]["failed"] == 0

    # the cost's terms, recomputed from the per-metric means, fall with it on the held-out set
    def weighted(which: str) -> float:
        return sum(w * mean(te[which], m) for m, w in spec.cost.items())

    assert weighted("best") < weighted("start")
    assert {p.name for p in res.plots} == {"convergence.png", "parameters.png"}
    summary = json.loads(res.summary_json.read_text())
    assert summary["cost"]["test"]["best"] == res.test_cost and summary["best_params"] == res.best_params


def test_a_failed_run_costs_more_than_any_completed_one(tmp_path: Path) -> None:
    spec = _spec(tmp_path, budget=8, penalty=100.0)
    mets = {"IAE": np.array([1.0, 1e9, np.nan, 2.0])}
    status = np.array([0, 0, 1, 0], dtype=np.int8)
    agg, c = tm.candidate_cost(spec, status, mets)
    assert c.tolist() == [1.0, 100.0, 100.0, 2.0]  # capped at the penalty; the diverged run costs it
    assert agg == pytest.approx(np.mean(c) + 0.5 * 100.0)
    cvar = dataclasses.replace(spec, aggregate="cvar", cvar_level=0.5)
    assert tm.candidate_cost(cvar, status, mets)[0] == pytest.approx(100.0)  # the worst half


PENDULUM = """
[study]
name = "tiny_pendulum"
base = "{base}"
mode = "monte_carlo"
samples = 4
seed = 3

[set.scenario]
T = 3.0

[set.metrics]
chattering_window = [1.5, 3.0]

[[vary]]
key = "plant.true.mc"
dist = "relative"
pct = 10.0

[tune]
controller = "smc"
sampler = "tpe"
budget = 12
seed = 2
penalty = 100.0

[tune.params.K]     # a switching gain below the disturbance's bound lets the pendulum fall
low = 1e-3
high = 1e3
log = true

[tune.params.lam]
low = 1e-3
high = 1e2
log = true
"""


def test_a_diverging_candidate_is_never_the_best(tmp_path: Path) -> None:
    from hosmc.resources import scenario_dir

    base = (scenario_dir() / "setpoint.toml").resolve().as_posix()
    spec = parse_tune(tomllib.loads(PENDULUM.format(base=base)), "pendulum.toml", tmp_path)
    res = tm.tune(spec, tmp_path / "out", plots=False)
    runs = tm._RunSet.of(spec.train, "smc")
    import optuna

    st = optuna.load_study(study_name=tm.STUDY_NAME, storage=f"sqlite:///{tmp_path / 'out' / tm.STORAGE}")
    evs = tm.evaluate_candidates(spec, runs, [dict(t.params) for t in st.trials])
    failed = [ev for ev in evs if (ev.status != 0).any()]
    assert failed, "no candidate failed: the test shows nothing"
    assert all(ev.cost >= spec.penalty for ev in failed)  # mean + 0.5 worst, the worst a penalty
    assert res.tables["train"]["best"]["failed"] == 0
    assert res.train_cost < min(ev.cost for ev in failed)


def test_the_output_directory_is_guarded(tmp_path: Path) -> None:
    spec = _spec(tmp_path, budget=4)
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(OutputDirError, match="that 'hosmc tune' did not write"):
        tm.tune(spec, foreign, plots=False)
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]
    tm.tune(spec, foreign, plots=False, force=True)
    assert (foreign / "notes.txt").read_text() == "mine" and (foreign / "best.toml").exists()
    # a file of the user's under a name the tuning run writes: refused even with --force, and kept
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "best.toml").write_text("# my gains\n")
    with pytest.raises(OutputDirError, match="holds best.toml, which 'hosmc tune' would overwrite"):
        tm.tune(spec, mine, plots=False, force=True)
    assert (mine / "best.toml").read_text() == "# my gains\n"
    assert sorted(p.name for p in mine.iterdir()) == ["best.toml"]
    other = _spec(tmp_path, budget=4, seed=9)
    with pytest.raises(StoreError, match="different tuning run"):
        tm.tune(other, foreign, plots=False)
    # the same study begun by other code (another fingerprint, so another hash): refused, and the error says so
    tj = foreign / tm.TUNE_JSON
    rec = json.loads(tj.read_text())
    assert rec["code"] == code_fingerprint()
    tj.write_text(json.dumps(rec | {"code": "1" * 64, "hash": "e" * 64}))
    with pytest.raises(StoreError, match="tuning run computed by other hosmc code"):
        tm.tune(spec, foreign, plots=False)
    tj.write_text(json.dumps(rec))
    # a second tuning run while the first holds the lock
    with tm._TuneDir(spec, foreign, False), pytest.raises(StoreError, match="another tuning run"):
        tm.tune(spec, foreign, plots=False)


def test_workers_are_checked(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="workers"):
        tm.tune(_spec(tmp_path, budget=4), tmp_path / "o", workers=0)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["tune_setpoint", "tune_path", "tune_motor"])
def test_shipped_tuning_study_from_the_command_line(tmp_path: Path, capsys, name: str) -> None:
    out = tmp_path / name
    assert cli.main(["tune", str(study_dir() / f"{name}.toml"), "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    print(f"\n{name}: {printed}")
    cost = summary["cost"]
    assert cost["train"]["best"] < cost["train"]["start"] and cost["test"]["best"] < cost["test"]["start"]
    assert summary["tables"]["test"]["best"]["failed"] == 0
    assert cli.main(["run", str(out / "best.toml"), "--out", str(tmp_path / "run"), "--no-plots", "-q"]) == 0


def test_estimator_L_reaches_every_run_and_best_toml(tmp_path: Path) -> None:
    """estimator.L tuned beside a gain: each candidate's L is the one its runs use, best.toml carries it."""
    from test_tune_spec import EST

    doc = tomllib.loads(EST)
    doc["tune"]["params"] = {"K": {"low": 0.5, "high": 50.0, "log": True},
                             "estimator": {"L": {"low": 1.0, "high": 1e5, "log": True}}}  # fmt: skip
    spec = parse_tune(doc, str(tmp_path / "study.toml"), tmp_path)
    runs = tm._RunSet.of(spec.train, spec.controller)
    evs = tm.evaluate_candidates(spec, runs, [{"K": 5.0, "estimator.L": 1.0}, {"K": 5.0, "estimator.L": 1000.0}])
    assert evs[0].cost != evs[1].cost  # the differentiator's L changes the runs
    # the same as running the scenario with that L directly
    import dataclasses as dc

    from hosmc.batch import run_batch

    direct = run_batch([dc.replace(s, estimator=dc.replace(s.estimator, L=1.0)) for s in runs.setups],
                       metrics=runs.specs)  # fmt: skip
    assert np.array_equal(evs[0].metrics["IAE"], direct.metrics["IAE"])
    res = tm.tune(spec, tmp_path / "t", plots=False)
    best = tomllib.loads(res.best_toml.read_text())
    assert best["estimator"]["L"] == res.best_params["estimator.L"] and best["estimator"]["kind"] == "levant"
    assert best["controllers"]["smc"] == {"K": res.best_params["K"]}
    assert "estimator.L" in (tmp_path / "t" / "trials.csv").read_text().splitlines()[0]
