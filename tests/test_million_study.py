"""The million-run study (studies/million_setpoint.toml): it parses, a slice of it runs and resumes, and the
result files of a sweep are written and summarised in memory that does not grow with the number of runs."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from hosmc.study import run_sweep
from hosmc.study import store as store_mod
from hosmc.study import summary as summary_mod
from hosmc.study.spec import parse_study, read_toml
from hosmc.study.store import ChunkStore, columns_of

ROOT = Path(__file__).resolve().parents[1]
MILLION = ROOT / "studies" / "million_setpoint.toml"


def million(samples: int | None = None, chunk_size: int | None = None, validate: bool = True):
    """The shipped study, or a slice of it: its first ``samples`` draws (the same draws: a draw depends on the
    seed, the repeat and the entry only)."""
    doc = read_toml(MILLION, "study file")
    if samples is not None:
        doc["study"]["samples"] = samples
    if chunk_size is not None:
        doc["study"]["chunk_size"] = chunk_size
    return parse_study(doc, str(MILLION), MILLION.parent, validate=validate)


def test_the_million_run_study_parses_and_its_first_draws_validate():
    full = million(validate=False)  # validating all 10^6 samples takes a quarter of an hour
    assert full.n_runs == 10**6 and full.n_samples == 10**6 and full.controllers == ("apid_tosmc",)
    keys = {v.key for v in full.vary}
    assert {"plant.true.mc", "plant.true.m", "plant.true.l", "disturbance.rho.sines.0.amplitude"} <= keys
    assert {"sensor.sigma_x", "sensor.sigma_x_dot", "scenario.seed", "actuator.loe", "actuator.loe_onset"} <= keys
    part = million(samples=300)  # every one of its samples parsed by the scenario
    for j in (0, 299):
        sc, vals = full.scenario(j), full.sample_values(j)
        assert vals == part.sample_values(j)  # a slice is the first draws of the whole study
        assert sc.plant.nominal.mc == 1.0 and sc.plant.params.mc == vals["plant.true.mc"]
        assert sc.sensor.sigma_x == vals["sensor.sigma_x"] > 0.0
        assert sc.actuator.loe == vals["actuator.loe"] and 1.0 <= sc.actuator.loe_onset <= 9.0
    seeds = [full.sample_values(j)["scenario.seed"] for j in range(50)]
    assert len(set(seeds)) == 50  # each run its own noise sequence


def test_a_slice_runs_and_resumes_to_the_same_file(tmp_path):
    """120 draws in chunks of 40, interrupted after the first chunk: the rerun computes only the other 80 and
    gives the bytes of an uninterrupted sweep in chunks of 60."""
    study = million(samples=120, chunk_size=40, validate=False)
    ref = run_sweep(study, tmp_path / "ref", chunk_size=60, progress=False, plots=False)
    status = pq.read_table(ref.runs, columns=["status"]).column("status").to_pylist()
    assert len(status) == 120 and status.count("ok") > 60  # the scenario under its faults mostly holds

    def stop(a, b):
        raise KeyboardInterrupt

    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(study, out, progress=False, plots=False, on_chunk=stop)
    res = run_sweep(study, out, progress=False, plots=False)
    assert res.computed == 80
    assert res.runs.read_bytes() == ref.runs.read_bytes()


def _synthetic_columns(study, a: int, b: int) -> dict:
    """Columns of runs ``a .. b-1`` with made-up results that depend on the run only (the store and the
    summary do not simulate)."""
    n = b - a
    rid = np.arange(a, b)
    cols: dict = {}
    for i, (name, typ) in enumerate(columns_of(study)):
        if name == "run_id":
            cols[name] = np.arange(a, b)
        elif name == "controller":
            cols[name] = [study.controllers[0]] * n
        elif name == "status":
            cols[name] = ["ok"] * n
        elif typ == "int8":
            cols[name] = np.zeros(n, dtype=np.int8)
        elif typ == "int64":
            cols[name] = (rid * 7919 + i) % 1000
        else:
            cols[name] = np.exp(3.0 * np.sin(rid * 12.9898 + i))
    return cols


def _store(study, out: Path, chunk: int) -> ChunkStore:
    store = ChunkStore(study, out, chunk)
    store.__enter__()
    for a, b in store.plan(chunk)[0]:
        store.write_chunk(a, b, _synthetic_columns(study, a, b))
    return store


def test_runs_parquet_does_not_depend_on_the_chunking(tmp_path, monkeypatch):
    """Streamed into row groups cut at multiples of ROW_GROUP: the same bytes for chunks of 700 and 1024."""
    monkeypatch.setattr(store_mod, "ROW_GROUP", 512, raising=False)
    study = million(samples=5000, validate=False)
    files = []
    for chunk in (700, 1024):
        s = _store(study, tmp_path / str(chunk), chunk)
        try:
            files.append(s.assemble().read_bytes())
        finally:
            s.__exit__(None, None, None)
    assert files[0] == files[1]
    f = pq.ParquetFile(tmp_path / "700" / "runs.parquet")
    assert f.metadata.num_rows == 5000 and f.metadata.num_row_groups == math.ceil(5000 / 512)
    assert np.array_equal(f.read(columns=["run_id"]).column("run_id").to_numpy(), np.arange(5000))


MEASURE = """
import json, sys, tracemalloc
from pathlib import Path
import pyarrow as pa
sys.path.insert(0, sys.argv[2])
import test_million_study as t
from hosmc.study import store as store_mod, summary as summary_mod
store_mod.ROW_GROUP = 1024
pool = pa.default_memory_pool()
tracemalloc.start()
peaks = []
for n in (4096, 16384):  # the smaller first: Arrow's peak only rises, so the larger must not raise it much
    study = t.million(samples=n, validate=False)
    s = t._store(study, Path(sys.argv[1]) / str(n), 512)
    tracemalloc.reset_peak()
    runs = s.assemble()
    summary_mod.summarize(study, runs, runs.parent)
    summary_mod._binned_cdfs(study, runs)  # what the plots read (drawing them is slow under tracemalloc)
    peaks.append({"python": tracemalloc.get_traced_memory()[1], "arrow": pool.max_memory()})
    s.__exit__(None, None, None)
print(json.dumps(peaks))
"""


def test_assembling_and_summarising_take_memory_independent_of_the_runs(tmp_path):
    """runs.parquet and the summary of 4096 and of 16,384 runs (chunks of 512, row groups of 1024), in a fresh
    process: the peak of the Python heap (tracemalloc, numpy included) and of Arrow's memory pool while
    assembling, summarising and reading the plotted distributions does not grow with the runs. Holding every
    run's columns would take 4x more."""
    p = subprocess.run([sys.executable, "-c", MEASURE, str(tmp_path), str(Path(__file__).parent)],
                       capture_output=True, text=True, timeout=600)  # fmt: skip
    assert p.returncode == 0, p.stderr[-2000:]
    small, large = json.loads(p.stdout.splitlines()[-1])
    for kind in ("python", "arrow"):
        assert large[kind] < 1.5 * small[kind], (kind, small, large)


def test_order_statistics_are_numpy_s_median_and_percentile(tmp_path):
    """The summary's exact median, 90th percentile and worst, read in row groups, equal numpy's on the whole
    column, for sizes odd and even, ties, signed zeros, infinities excluded."""
    import pyarrow as pa

    rng = np.random.default_rng(7)
    for n in (1, 2, 3, 10, 11, 1001, 20_000):
        x = np.concatenate([rng.normal(size=n // 2), np.round(rng.lognormal(size=n - n // 2), 1)])
        if n > 5:
            x[:4] = [-0.0, 0.0, np.inf, np.nan]
        g = rng.integers(0, 3, n)
        path = tmp_path / f"r{n}.parquet"
        pq.write_table(pa.table({"x": x, "g": g}), path, row_group_size=999)
        stats = summary_mod.order_statistics(
            path, ["x", "g"], lambda d: {k: d["x"][(d["g"] == k) & np.isfinite(d["x"])] for k in range(3)},
            summary_mod._stat_ranks,
        )
        for k in range(3):
            v = x[(g == k) & np.isfinite(x)]
            got = summary_mod._stats_of(*stats[k])
            want = (np.median(v), np.percentile(v, 90.0), np.max(v)) if len(v) else (math.nan,) * 3
            np.testing.assert_array_equal(got, want)


SMALL = f"""
[study]
name = "resume_small"
base = "{ROOT / 'scenarios' / 'setpoint.toml'}"
controllers = ["apid_tosmc"]
mode = "monte_carlo"
samples = 4
seed = SEED
chunk_size = 2

[set.scenario]
T = 1.0
[set.metrics]
chattering_window = [0.5, 1.0]
[set.disturbance.d_u]
pulses = [{{ magnitude = 1000.0, start = 0.5, duration = 1e-3 }}]

[[vary]]
key = "plant.true.mc"
dist = "relative"
pct = 30.0
"""


def test_a_resumed_sweep_does_not_validate_every_sample_again(tmp_path, monkeypatch, capsys):
    """hosmc sweep parses every sample before it begins (a quarter of an hour for the million-run study), not
    again when it resumes the same study; another study in the directory is validated, then refused."""
    from hosmc.cli import main
    from hosmc.study import command, spec

    calls = []
    real = spec._validate_samples

    def counted(study, progress=False):
        calls.append(study.n_samples)
        return real(study, progress)

    monkeypatch.setattr(spec, "_validate_samples", counted)
    monkeypatch.setattr(command, "_validate_samples", counted, raising=False)
    f, out = tmp_path / "s.toml", tmp_path / "out"
    f.write_text(SMALL.replace("SEED", "1"))
    argv = ["sweep", str(f), "--out", str(out), "--quiet", "--no-plots"]
    assert main(argv) == 0 and calls == [4]
    (out / "runs.parquet").unlink()
    assert main(argv) == 0 and calls == [4]  # resumed: nothing validated, nothing computed
    assert "(0 computed)" in capsys.readouterr().out
    f.write_text(SMALL.replace("SEED", "2"))
    assert main(argv) == 2 and calls == [4, 4]
    assert "holds a different study" in capsys.readouterr().err


def test_preparing_a_chunk_draws_and_copies_each_sample_once(monkeypatch):
    """The coordinator prepares the next chunk while the workers simulate, and on every core in use its work
    is taken from theirs: a sample's draws are made once (for its scenario and its columns) and its document
    is copied once (the copy the overrides go into is the one the scenario keeps)."""
    import copy

    from hosmc.study import executors
    from hosmc.study.spec import Vary

    study = million(samples=12, validate=False)
    want = executors._prepare_chunk(study, 0, 12)
    draws, copies = [], []
    real_draw, real_copy = Vary.draw, copy.deepcopy
    monkeypatch.setattr(Vary, "draw", lambda self, *a: draws.append(self.key) or real_draw(self, *a))
    monkeypatch.setattr(copy, "deepcopy", lambda *a, **k: copies.append(1) or real_copy(*a, **k))
    got = executors._prepare_chunk(study, 0, 12)
    assert len(draws) == 12 * len(study.vary)
    assert len(copies) == 12
    assert got.cols.keys() == want.cols.keys()  # the same values, in the same columns
    assert all(np.array_equal(got.cols[k], want.cols[k]) for k in want.cols)
    assert [s.controller for s in got.setups] == [s.controller for s in want.setups]
    assert study.sample(5)[0] == study.sample_values(5) and study.sample(5)[1].document == study.scenario(5).document


def test_the_next_chunk_simulates_while_a_chunk_file_is_written(tmp_path, monkeypatch):
    """The local pipeline queues a prepared chunk before it awaits the one ahead: when a chunk's results come
    back, the helper goes on to the next chunk at once, and writing the chunk file (Parquet, checksum, fsync)
    happens meanwhile instead of holding every core idle between two chunks."""
    import threading

    from hosmc.study import executors

    study = million(samples=120, chunk_size=40, validate=False)
    ref = run_sweep(study, tmp_path / "ref", workers=1, progress=False, plots=False)
    started = {a: threading.Event() for a in (0, 40, 80)}
    real = executors._compute_chunk
    monkeypatch.setattr(executors, "_compute_chunk", lambda ch, *a: started[ch.start].set() or real(ch, *a))
    seen = []

    def on_chunk(a, b):  # called once chunk [a, b) is on disk, in the coordinator's thread
        if b < 120:
            seen.append((a, started[b].wait(timeout=20.0)))

    res = run_sweep(study, tmp_path / "run", workers=1, progress=False, plots=False, on_chunk=on_chunk)
    assert seen == [(0, True), (40, True)]
    assert res.runs.read_bytes() == ref.runs.read_bytes()
