"""``hosmc tune --backend dask``: the rounds on a two-worker Dask LocalCluster give the trials, values and
best of the local run bit for bit, also when a worker is lost in the middle of a round; the options are
checked like those of ``hosmc sweep``."""

from __future__ import annotations

import json
import os
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("optuna")
pytest.importorskip("dask.distributed")

from test_tune_spec import STUDY  # noqa: E402

from hosmc import cli  # noqa: E402
from hosmc.scenario import ScenarioError  # noqa: E402
from hosmc.study import executors, tune_cost  # noqa: E402
from hosmc.study import tune as tm  # noqa: E402
from hosmc.study.tune_spec import parse_tune  # noqa: E402

OUTPUTS = ("trials.csv", "trials.jsonl", "best.toml", "summary.json", "summary.md")


def _spec(tmp_path: Path, **tune: object):
    doc = tomllib.loads(STUDY)
    doc["tune"].update(tune)
    return parse_tune(doc, str(tmp_path / "study.toml"), tmp_path)


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The reference: the tiny motor study tuned locally (12 trials in rounds of 4)."""
    d = tmp_path_factory.mktemp("local")
    spec = _spec(d, budget=12, batch=4)
    return spec, tm.tune(spec, d / "out", plots=False)


@pytest.fixture
def cluster():
    """Two single-threaded workers in this process (they start in a fraction of a second)."""
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as c:
        yield c


def _same(a: tm.TuneResult, b: tm.TuneResult) -> None:
    assert a.trial_values == b.trial_values  # every trial's value, bit for bit
    assert a.best_params == b.best_params
    assert (a.train_cost, a.test_cost, a.start_train_cost, a.start_test_cost) == (
        b.train_cost, b.test_cost, b.start_train_cost, b.start_test_cost)  # fmt: skip
    for name in OUTPUTS:
        assert (a.out / name).read_bytes() == (b.out / name).read_bytes(), name


def test_a_dask_round_equals_the_local_batch(local, cluster, tmp_path, monkeypatch) -> None:
    """Chunks of 3 runs (blocks that cut both the candidates and the draws), then the default chunks (a
    round split over the two workers): the local run's trials and files."""
    spec, ref = local
    res = tm.tune(spec, tmp_path / "dask", plots=False, backend="dask", scheduler=cluster.scheduler_address,
                  chunk_size=3)  # fmt: skip
    _same(res, ref)
    assert len(set(ref.trial_values)) > 5  # the sampler moved: equal trials are not a constant
    log = tmp_path / "calls"
    real = tune_cost.candidates_chunk

    def counted(*a):  # a task is pickled (a copy of this closure runs): the calls go to a file
        with open(log, "a") as f:
            f.write(f"{len(a[4])} {a[2]} {a[3]}\n")
        return real(*a)

    monkeypatch.setattr(tune_cost, "candidates_chunk", counted)
    _same(tm.tune(spec, tmp_path / "dask2", plots=False, backend="dask", scheduler=cluster.scheduler_address), ref)
    # 4 candidates x 4 draws over 2 threads: 2 blocks of draws a round (3 rounds), then start and best on
    # the training and the held-out draws
    assert sorted(log.read_text().splitlines()) == sorted(["4 0 2", "4 2 4"] * 3 + ["2 0 2", "2 2 4"] * 2)


def test_refused_candidates_are_refused_on_the_cluster_too(local, cluster, tmp_path) -> None:
    """A candidate the controller refuses costs the penalty on every draw, with the local message."""
    spec, _ = local
    runs = tm._RunSet.of(spec.train, spec.controller)
    good = dict(spec.start)
    bad = {k: -abs(v) - 1.0 for k, v in good.items()}  # negative gains: refused by the controller
    cands = [good, bad, good | {next(iter(good)): 2.0 * good[next(iter(good))]}]
    loc = tm.evaluate_candidates(spec, runs, cands)
    assert loc[1].refused and not loc[0].refused
    with executors.DaskPool(cluster.scheduler_address) as pool:
        for cs in (1, 5, 100):
            got = tm.evaluate_candidates(spec, runs, cands, dask=tune_cost.DaskCandidates(pool, cs))
            for a, b in zip(loc, got, strict=True):
                assert (a.cost, a.refused, a.params) == (b.cost, b.refused, b.params)
                assert np.array_equal(a.status, b.status) and np.array_equal(a.run_costs, b.run_costs)
                for m in a.metrics:
                    assert np.array_equal(a.metrics[m], b.metrics[m], equal_nan=True), m


def test_evaluations_on_one_cluster_never_share_results(local, cluster) -> None:
    """Fresh evaluations of other candidates, one after another on one client (as a rerun, or another tuning
    run of the same study on the same scheduler, asks them in its round 1): each gets its own results."""
    spec, _ = local
    runs = tm._RunSet.of(spec.train, spec.controller)
    first = next(iter(spec.start))
    scaled = [spec.start | {first: f * spec.start[first]} for f in (1.0, 2.0, 3.0)]
    sets = [scaled[:2], scaled[2:]]
    want = [[ev.cost for ev in tm.evaluate_candidates(spec, runs, c)] for c in sets]
    with executors.DaskPool(cluster.scheduler_address) as pool:
        for _ in range(4):
            for c, w in zip(sets, want, strict=True):
                got = tm.evaluate_candidates(spec, runs, c, dask=tune_cost.DaskCandidates(pool, 4))
                assert [ev.cost for ev in got] == w


def test_a_worker_lost_mid_round_changes_nothing(local, cluster, tmp_path, monkeypatch) -> None:
    """The first chunk closes the worker running it, mid-round: its chunk is run again on the other worker,
    and the tuning run equals the local one."""
    spec, ref = local
    marker = tmp_path / "closed"
    log = tmp_path / "calls"
    real = tune_cost.candidates_chunk

    def closing(*a):
        with open(log, "a") as f:
            f.write("call\n")
        try:
            fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return real(*a)
        os.close(fd)
        from distributed import get_worker

        w = get_worker()
        w.loop.add_callback(w.close)  # the worker leaves while this task runs: the scheduler reschedules it
        time.sleep(1.0)
        return real(*a)

    monkeypatch.setattr(tune_cost, "candidates_chunk", closing)
    res = tm.tune(spec, tmp_path / "lost", plots=False, backend="dask", scheduler=cluster.scheduler_address,
                  chunk_size=4)  # fmt: skip
    assert marker.exists()
    assert len(cluster.scheduler.workers) == 1  # one worker really left
    n_chunks = 3 * 4 + 2 * 2  # rounds: 4 candidates x 4 draws in chunks of 4; held-out: 2 candidates x 2 sets
    assert len(log.read_text().splitlines()) > n_chunks  # the lost chunk ran twice
    _same(res, ref)


# slow: worker processes start (and import hosmc) in a few seconds each, and one is killed and restarted
@pytest.mark.slow
def test_a_killed_worker_process_changes_nothing(local, tmp_path, monkeypatch) -> None:
    """Two worker processes; the first chunk kills the process running it (``os._exit``): the nanny
    restarts it, the scheduler reruns the chunk, and the result equals the local run."""
    from dask.distributed import LocalCluster

    spec, ref = local
    marker = tmp_path / "killed"
    real = tune_cost.candidates_chunk

    def killing(*a):
        try:
            fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return real(*a)
        os.close(fd)
        os._exit(1)

    monkeypatch.setattr(tune_cost, "candidates_chunk", killing)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        res = tm.tune(spec, tmp_path / "killed", plots=False, backend="dask", scheduler=c.scheduler_address)
    assert marker.exists()
    _same(res, ref)


@pytest.mark.slow
def test_the_local_cluster_of_the_command(local, tmp_path) -> None:
    """``hosmc tune --backend dask --workers 2`` (no scheduler: a LocalCluster of two processes)."""
    _, ref = local
    study = tmp_path / "study.toml"
    study.write_text(STUDY.replace("budget = 8", "budget = 12"))
    out = tmp_path / "cli"
    argv = ["tune", str(study), "--out", str(out), "--backend", "dask", "--workers", "2", "--no-plots",
            "--no-progress"]  # fmt: skip
    assert cli.main(argv) == 0
    assert (out / "trials.csv").read_bytes() == (ref.out / "trials.csv").read_bytes()
    got = json.loads((out / "summary.json").read_text())
    assert (got["best_params"], got["cost"]) == (ref.best_params, {
        "train": {"start": ref.start_train_cost, "best": ref.train_cost},
        "test": {"start": ref.start_test_cost, "best": ref.test_cost}})  # fmt: skip


# -- options ---------------------------------------------------------------------------------------


def _study_file(tmp_path: Path, with_tune: bool) -> Path:
    p = tmp_path / ("tune.toml" if with_tune else "sweep.toml")
    p.write_text(STUDY if with_tune else STUDY[: STUDY.index("[tune]")])
    return p


@pytest.mark.parametrize("command", ["tune", "sweep"])
def test_bad_backend_options_are_one_line_errors(tmp_path, capsys, monkeypatch, command) -> None:
    """The same messages for ``hosmc tune`` and ``hosmc sweep``, exit code 2, nothing written."""
    study = str(_study_file(tmp_path, command == "tune"))
    monkeypatch.setattr(executors, "CONNECT_TIMEOUT_S", 0.5)
    cases = [
        (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler: key 'scheduler': needs --backend dask"),
        (["--backend", "dask", "--scheduler", "tcp://127.0.0.1:1"],
         "--scheduler: key 'scheduler': cannot reach the Dask scheduler ("),
        (["--backend", "dask", "--scheduler", "nonsense"], "--scheduler: key 'scheduler': cannot reach"),
    ]  # fmt: skip
    for i, (extra, msg) in enumerate(cases):
        out = tmp_path / f"o{i}"
        argv = [command, study, "--out", str(out), "--no-plots", *extra]
        argv += ["--quiet"] if command == "sweep" else ["--no-progress"]
        assert cli.main(argv) == 2, extra
        err = capsys.readouterr().err.strip()
        assert err.startswith("hosmc: error: " + msg) and "\n" not in err, err
        assert command == "sweep" or not out.exists()
    # dask missing: the install hint
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    argv = [command, study, "--out", str(tmp_path / "m"), "--no-plots", "--backend", "dask"]
    assert cli.main(argv + (["--quiet"] if command == "sweep" else ["--no-progress"])) == 2
    err = capsys.readouterr().err.strip()
    assert err == "hosmc: error: --backend: key 'backend': 'dask' needs the optional extra: pip install " \
        "'hosmc[dask]' (got 'dask')", err


def test_tune_chunk_size_is_checked(tmp_path) -> None:
    spec = _spec(tmp_path, budget=4)
    with pytest.raises(ScenarioError, match="'chunk_size': must be an integer >= 1"):
        tm.tune(spec, tmp_path / "a", backend="dask", chunk_size=0)
    with pytest.raises(ScenarioError, match="'chunk_size': needs --backend dask"):
        tm.tune(spec, tmp_path / "a", chunk_size=4)
    with pytest.raises(ScenarioError, match="'backend': must be 'local' or 'dask'"):
        tm.tune(spec, tmp_path / "a", backend="ray")
    assert not (tmp_path / "a").exists()
