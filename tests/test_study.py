"""Studies: strict study files, the run id -> values mapping, determinism across backends and chunk sizes,
resuming after an interruption or a killed process, a Dask worker lost mid-sweep, and the summary."""

from __future__ import annotations

import argparse
import json
import math
import os
import runpy
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import hosmc
from hosmc import metrics
from hosmc._version import code_fingerprint
from hosmc.batch import max_workers
from hosmc.scenario import ScenarioError
from hosmc.simulator import run_setup
from hosmc.study import (
    add_sweep_arguments,
    load_study,
    run_sweep,
    summary_rows,
    sweep_command,
)

ROOT = Path(__file__).resolve().parents[1]
SETPOINT = ROOT / "scenarios" / "setpoint.toml"

# the setpoint experiment shortened to 1 s, its kick and chattering window moved inside the horizon
SHORT = """
[set.scenario]
T = 1.0
[set.metrics]
chattering_window = [0.5, 1.0]
[set.disturbance.d_u]
pulses = [{ magnitude = 1000.0, start = 0.5, duration = 1e-3 }]
"""

MC = f"""
[study]
name = "mc_small"
base = "{SETPOINT}"
mode = "monte_carlo"
samples = 12
seed = 7
chunk_size = 5
{SHORT}
[[vary]]
key = "plant.true.mc"
dist = "relative"
pct = 30.0

[[vary]]
key = "disturbance.rho.sines.0.amplitude"
dist = "uniform"
low = 0.0
high = 2.0

[[vary]]
key = "sensor.sigma_x"
dist = "uniform"
low = 0.0
high = 1e-3

[[vary]]
key = "scenario.seed"
dist = "integers"
low = 0
high = 1000
"""


def write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def sweep(study, out, **kw):
    kw = {"progress": False, "plots": False, "workers": 1} | kw
    return run_sweep(study, out, **kw)


@pytest.fixture(scope="module")
def mc(tmp_path_factory):
    """The small Monte Carlo study and its reference runs.parquet (serial, uninterrupted)."""
    d = tmp_path_factory.mktemp("mc")
    study = load_study(write(d, MC))
    ref = sweep(study, d / "ref")
    return study, ref.runs.read_bytes(), d


# -- the study file -------------------------------------------------------------------------------


def test_shipped_studies_are_valid():
    """Both shipped studies validate (every sample parsed) and have the sizes the issue asks for."""
    mcs = load_study(ROOT / "studies" / "monte_carlo_setpoint.toml")
    assert mcs.n_runs == 3000 and mcs.n_samples == 1000 and mcs.controllers == ("apid_tosmc", "apid_sosmc", "atosmc")
    assert {v.key for v in mcs.vary} >= {"plant.true.mc", "plant.true.m", "plant.true.l"}
    sc = mcs.scenario(3)
    assert sc.plant.nominal.mc == 1.0 and sc.plant.nominal.m == 0.1 and sc.plant.nominal.l == 0.5
    assert sc.plant.params.mc != 1.0  # the true plant varies, the controller's model does not
    ft = load_study(ROOT / "studies" / "fault_tolerance.toml")
    loe = ft.grid[0]
    assert loe.key == "actuator.loe" and loe.values[0] == 0.0 and loe.values[-1] == pytest.approx(0.8)
    assert ft.scenario(0).actuator.loe_onset == 3.0


def test_values_depend_only_on_seed_and_sample(tmp_path, mc):
    """Sample j's draws come from SeedSequence(seed, spawn_key=(repeat, entry)): not from chunking or order."""
    study = mc[0]
    for j in (0, 5, 11):
        vals = study.sample_values(j)
        g = np.random.default_rng(np.random.SeedSequence(7, spawn_key=(j, 1)))
        assert vals["disturbance.rho.sines.0.amplitude"] == g.uniform(0.0, 2.0)
        assert abs(vals["plant.true.mc"] - 1.0) <= 0.3
        assert isinstance(vals["scenario.seed"], int) and 0 <= vals["scenario.seed"] <= 1000
        assert study.scenario(j).seed == vals["scenario.seed"]
    # one more entry does not change the others' draws; another seed does
    more = load_study(write(tmp_path, MC + '\n[[vary]]\nkey = "plant.true.l"\ndist = "relative"\npct = 5.0\n'))
    other = load_study(write(tmp_path, MC.replace("seed = 7", "seed = 8"), "other.toml"))
    for j in range(12):
        a, b = study.sample_values(j), more.sample_values(j)
        assert all(a[k] == b[k] for k in a)
        assert other.sample_values(j)["plant.true.mc"] != a["plant.true.mc"]
    assert more.hash != study.hash != other.hash


def test_grid_points_share_their_draws(tmp_path):
    """Grid x repeats: sample j = point * samples + repeat, and every grid point sees the same plants."""
    text = f"""
    [study]
    name = "g"
    base = "{SETPOINT}"
    mode = "grid"
    samples = 3
    {SHORT}
    [[vary]]
    key = "actuator.loe"
    values = [0.0, 0.5]
    [[vary]]
    key = "initial.x"
    linspace = ["-pi/16", "pi/16", 3]
    [[vary]]
    key = "plant.true.m"
    dist = "normal"
    mean = 0.1
    std = 0.01
    """
    st = load_study(write(tmp_path, text))
    assert st.grid_shape == (2, 3) and st.n_samples == 18 and st.n_runs == 54
    assert st.sample_values(0)["initial.x"] == pytest.approx(-math.pi / 16)
    # sample j is grid point j // 3, repeat j % 3; points in C order (the first entry varies slowest)
    assert st.sample_values(2 * 3 + 1) | {"plant.true.m": 0} == {"actuator.loe": 0.0, "initial.x": math.pi / 16,
                                                                 "plant.true.m": 0}  # fmt: skip
    assert st.sample_values(3 * 3 + 1)["actuator.loe"] == 0.5
    assert st.sample_values(3 * 3 + 1)["initial.x"] == st.sample_values(1)["initial.x"] == -math.pi / 16
    m = [st.sample_values(p * 3 + 2)["plant.true.m"] for p in range(6)]
    assert len(set(m)) == 1  # the same third plant at every grid point


BAD = [
    ("[sweep]\nx = 1\n", "key 'sweep': unknown key"),
    ("[study]\nname='x'\nmode='grid'\n", "key 'study.base': is required"),
    ("[study]\nname='x'\nmode='grid'\nbase='nope.toml'\n", "key 'study.base': base scenario not found"),
    ("[study]\nname='x'\nmode='random'\nbase='{b}'\n", "key 'study.mode': must be one of"),
    ("[study]\nname='x'\nmode='grid'\nbase='{b}'\nsample=3\n", "key 'study.sample': unknown key"),
    ("[study]\nname='x'\nmode='grid'\nbase='{b}'\ncontrollers=['pid']\n[[vary]]\nkey='actuator.loe'\nvalues=[0.1]\n",
     "key 'study.controllers': unknown controller"),
    ("{mc}[[vary]]\nkey='actuator.loe'\ndst='uniform'\n", "key 'vary.4.dst': unknown key"),
    ("{mc}[[vary]]\nkey='actuator.loe'\n", "key 'vary.4': needs exactly one of 'values', 'linspace' or 'dist'"),
    ("{mc}[[vary]]\nkey='actuator.loe'\ndist='gauss'\n", "key 'vary.4.dist': must be one of"),
    ("{mc}[[vary]]\nkey='actuator.loe'\ndist='uniform'\nlow=0.0\n", "key 'vary.4.high': is required by dist"),
    ("{mc}[[vary]]\nkey='actuator.loe'\ndist='uniform'\nlow=0.5\nhigh=0.1\n", "key 'vary.4.high': must be >= low"),
    ("{mc}[[vary]]\nkey='plant.true.l'\ndist='relative'\npct=-5.0\n", "key 'vary.4.pct': must be > 0"),
    ("{mc}[[vary]]\nkey='plant.true.mass'\ndist='relative'\npct=5.0\n", "key 'vary.4.key': 'relative' needs"),
    ("{mc}[[vary]]\nkey='plant.true.l'\ndist='normal'\nmean=0.5\nstd=0.1\npct=3.0\n",
     "key 'vary.4.pct': is not a parameter of dist 'normal'"),
    ("{mc}[[vary]]\nkey='plant.true.mc'\ndist='normal'\nmean=1.0\nstd=0.1\n", "key 'vary.4.key': is already varied"),
    ("{mc}[[vary]]\nkey='plant.true.m'\ndist='normal'\nmean=0.1\nstd=1.0\n",
     r"key 'vary.4': 'plant.true.m' = -[0-9.]+ \(sample \d+\) is rejected by the scenario: .*must be > 0"),
    ("{mc}[[vary]]\nkey='plant.true.mcc'\ndist='uniform'\nlow=1.0\nhigh=2.0\n",
     r"key 'vary.4': 'plant.true.mcc' = .* is rejected by the scenario: unknown key"),
    ("{mc}[[vary]]\nkey='actuator.loe'\nvalues=[0.1]\n", "key 'vary.4': mode 'monte_carlo' needs a 'dist'"),
    ("{mc}[set.actuator]\nfoo = 1.0\n", "key 'set.actuator.foo': unknown key"),
    ("{mc}[set.sensor]\nsigma_x = -1.0\n", "key 'set.sensor.sigma_x': must be >= 0 \\(got -1.0\\)"),
    ("[study]\nname='x'\nmode='monte_carlo'\nbase='{b}'\n[[vary]]\nkey='plant.true.l'\ndist='relative'\npct=5.0\n",
     "key 'study.samples': is required in mode 'monte_carlo'"),
    ("[study]\nname='x'\nmode='grid'\nbase='{b}'\n[[vary]]\nkey='actuator.loe'\nvalues=[0.1]\n"
     "[[vary]]\nkey='plant.true.l'\ndist='relative'\npct=5.0\n", "key 'study.samples': is required when a grid"),
    ("[study]\nname='x'\nmode='grid'\nbase='{b}'\n[[vary]]\nkey='actuator.loe'\nlinspace=[0.0, 0.5]\n",
     r"key 'vary.0.linspace': expected \[start, stop, count\]"),
    ("[study]\nname='x'\nmode='grid'\nbase='{b}'\n[[vary]]\nkey='actuator.loe'\nvalues=[0.1, 'a']\n",
     "key 'vary.0.values': values must be all numbers"),
    ("[study]\nname='x'\nmode='grid'\nbase='{b}'\n", "key 'vary': at least one"),
    ("[study]\nname='x'\nmode='grid'\nbase='{b}'\nsamples=0\n[[vary]]\nkey='actuator.loe'\nvalues=[0.1]\n",
     "key 'study.samples': must be >= 1"),
    ("[study\n", "TOML syntax error"),
]


@pytest.mark.parametrize(("text", "match"), BAD, ids=[f"bad{i}" for i in range(len(BAD))])
def test_bad_study_files_give_one_line_errors(tmp_path, text, match):
    p = write(tmp_path, text.format(b=SETPOINT, mc=MC))
    with pytest.raises(ScenarioError, match=match) as err:
        load_study(p)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(str(p)), msg


def test_sweep_options_are_checked(mc, tmp_path):
    study = mc[0]
    with pytest.raises(ScenarioError, match="needs --backend dask"):
        sweep(study, tmp_path / "a", scheduler="tcp://127.0.0.1:1")
    with pytest.raises(ScenarioError, match="'workers': must be an integer >= 1"):
        sweep(study, tmp_path / "a", workers=0)
    with pytest.raises(ScenarioError, match="'chunk_size': must be an integer >= 1"):
        sweep(study, tmp_path / "a", chunk_size=0)


# -- determinism and resuming ----------------------------------------------------------------------


def test_rows_are_the_single_runs(mc):
    """A row of runs.parquet holds the sampled values and the metrics of that run simulated alone."""
    study, ref, d = mc
    t = pq.read_table(d / "ref" / "runs.parquet")
    assert t.column("run_id").to_pylist() == list(range(36))
    assert t.column_names[:5] == ["run_id", "sample", "point", "repeat", "controller"]
    row = t.slice(3 * 4 + 2, 1).to_pylist()[0]  # sample 4, the third controller
    assert (row["sample"], row["controller"]) == (4, study.controllers[2])
    sc = study.scenario(4)
    assert row["plant.true.mc"] == sc.plant.params.mc and row["scenario.seed"] == sc.seed
    r = run_setup(sc.setup(study.controllers[2]))
    m = metrics.evaluate(r, sc.metrics)
    assert row["status"] == r.status == "ok"
    for k, v in m.items():
        assert np.array_equal(row[k], v, equal_nan=True), k


def test_same_runs_parquet_whatever_workers_or_chunks(mc, tmp_path):
    """Serial (the reference, chunks of 5), two threads in chunks of 7, one chunk: byte-identical runs.parquet."""
    study, ref, _ = mc
    workers = min(2, max_workers())
    assert sweep(study, tmp_path / "w2", workers=workers, chunk_size=7).runs.read_bytes() == ref
    assert sweep(study, tmp_path / "one", workers=workers, chunk_size=1000).runs.read_bytes() == ref


def test_same_runs_parquet_on_a_dask_local_cluster(mc, tmp_path):
    """A Dask LocalCluster of two worker processes, chunks of 13: the serial file, byte for byte."""
    pytest.importorskip("dask.distributed")
    study, ref, _ = mc
    res = sweep(study, tmp_path / "dask", backend="dask", workers=2, chunk_size=13)
    assert res.runs.read_bytes() == ref
    assert len(list((tmp_path / "dask" / "chunks").glob("chunk-*.parquet"))) == 3


def test_interrupted_sweep_computes_only_the_missing_chunks(mc, tmp_path, capsys):
    """Ctrl-C after two chunks, then one of them truncated: the rerun recomputes it and the rest, and the
    final runs.parquet is byte-identical to the uninterrupted one; files it did not write are kept."""
    study, ref, _ = mc
    out = tmp_path / "run"
    seen = []

    def stop_after_two(a, b):
        seen.append((a, b))
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sweep(study, out, on_chunk=stop_after_two)
    chunks = out / "chunks"
    assert sorted(p.name for p in chunks.iterdir()) == ["chunk-0000000000-0000000005.parquet",
                                                        "chunk-0000000005-0000000010.parquet",
                                                        "manifest.jsonl"]  # fmt: skip
    assert not (out / "runs.parquet").exists()
    torn = chunks / "chunk-0000000005-0000000010.parquet"
    torn.write_bytes(torn.read_bytes()[:100])
    foreign = [chunks / "notes.txt", chunks / ".chunk-0000000015-0000000020.parquet.tmp123"]
    for f in foreign:
        f.write_bytes(b"not the sweep's")
    capsys.readouterr()
    done = []
    res = sweep(study, out, on_chunk=lambda a, b: done.append((a, b)))
    assert done[0] == (5, 10) and res.computed == 36 - 5
    assert res.runs.read_bytes() == ref
    err = capsys.readouterr().err.splitlines()
    assert any(str(torn) in line and "checksum" in line for line in err), err
    assert all(f.read_bytes() == b"not the sweep's" for f in foreign)
    # a complete directory: nothing to compute, same file
    again = sweep(study, out, chunk_size=4)
    assert again.computed == 0 and again.runs.read_bytes() == ref


KILL = """
import os, signal, sys
from hosmc.study import load_study, run_sweep
n = []
def cb(a, b):
    n.append(a)
    if len(n) == 3:
        os.kill(os.getpid(), signal.SIGKILL)
run_sweep(load_study(sys.argv[1]), sys.argv[2], workers=1, chunk_size=4, progress=False, plots=False, on_chunk=cb)
"""


def test_killed_process_resumes_to_the_same_file(mc, tmp_path):
    """SIGKILL after three chunks (a real kill, no clean-up); rerunning gives the uninterrupted file."""
    study, ref, d = mc
    out = tmp_path / "killed"
    script = tmp_path / "kill.py"
    script.write_text(KILL)
    p = subprocess.run([sys.executable, str(script), str(d / "study.toml"), str(out)], capture_output=True,
                       text=True, timeout=300)  # fmt: skip
    assert p.returncode == -signal.SIGKILL, p.stderr
    assert len(list((out / "chunks").glob("chunk-*.parquet"))) == 3 and not (out / "runs.parquet").exists()
    res = sweep(study, out, chunk_size=6)  # another chunk size for the rest: same result
    assert res.computed == 36 - 12
    assert res.runs.read_bytes() == ref


def test_refuses_to_resume_another_study(mc, tmp_path):
    study, _, d = mc
    other = load_study(write(tmp_path, MC.replace("samples = 12", "samples = 3")))
    with pytest.raises(ScenarioError, match=r"study\.json: key .hash.: the output directory holds a different") as e:
        sweep(other, d / "ref")
    # both hashes whole to 16 digits (the message once cut the old one inside its quotes)
    msg = str(e.value)
    assert f"hash {study.hash[:16]}..." in msg and f"this study has hash {other.hash[:16]}..." in msg, msg
    assert msg.count("'") % 2 == 0 and "\n" not in msg


def test_refuses_to_resume_a_sweep_of_other_code(mc, tmp_path):
    """A directory as another version of hosmc leaves it: the same study, another code fingerprint (so
    another hash). The rerun is refused, and the error says why; nothing in the directory changes."""
    study, _, d = mc
    out = tmp_path / "old_code"
    sweep(study, out)
    sj = out / "study.json"
    rec = json.loads(sj.read_text())
    assert rec["code"] == code_fingerprint() == rec["study"]["code"]
    rec["code"] = rec["study"]["code"] = "0" * 64
    rec["hash"] = "f" * 64
    sj.write_text(json.dumps(rec))
    before = {p.name: p.read_bytes() for p in out.rglob("*") if p.is_file() and p.name != "sweep.lock"}
    with pytest.raises(ScenarioError, match=r"study\.json: key .code.: .* computed by other hosmc code") as e:
        sweep(study, out)
    assert f"this code {code_fingerprint()[:12]}..." in str(e.value) and "000000000000..." in str(e.value)
    assert {p.name: p.read_bytes() for p in out.rglob("*") if p.is_file() and p.name != "sweep.lock"} == before
    # as a hosmc from before the fingerprint left it: no code recorded
    del rec["code"], rec["study"]["code"]
    sj.write_text(json.dumps(rec))
    with pytest.raises(ScenarioError, match=r"other hosmc code \(an earlier hosmc, no fingerprint; this code"):
        sweep(study, out)


def test_the_code_fingerprint_follows_the_sources(tmp_path):
    """Equal sources give the installed fingerprint; any edited, added or renamed file another."""
    src = Path(hosmc.__file__).parent
    copy = tmp_path / "hosmc"
    shutil.copytree(src, copy, ignore=shutil.ignore_patterns("__pycache__", "*.so", "*.nb*"))
    fp = lambda: runpy.run_path(str(copy / "_version.py"))["code_fingerprint"]()  # noqa: E731 - a fresh cache each call
    assert fp() == code_fingerprint()
    law = copy / "controllers" / "smc.py"
    law.write_text(law.read_text() + "\n")
    edited = fp()
    assert edited != code_fingerprint()
    law.rename(copy / "controllers" / "smc2.py")
    assert fp() not in (edited, code_fingerprint())


# slow: it kills a worker process and waits for Dask to reschedule; in two full-suite runs out of about ten it
# waited for more than ten minutes (the replacement worker never took the task), so it runs in `make test-all`
@pytest.mark.slow
def test_dask_worker_lost_mid_sweep(mc, tmp_path):
    """Kill a busy worker process of a 2-worker LocalCluster after the first chunk: every run still
    appears exactly once and the file equals the serial one."""
    pytest.importorskip("dask.distributed")
    from dask.distributed import Client, LocalCluster

    study, ref, _ = mc
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            killed = []
            done = []

            def kill_busy_worker(a, b):
                done.append(a)
                if killed:
                    return
                busy = [(w, keys) for w, keys in client.processing().items() if keys]
                if busy:
                    w, keys = busy[0]
                    pid = client.run(os.getpid, workers=[w])[w]
                    os.kill(pid, signal.SIGKILL)
                    killed.append((w, len(keys), len(done)))

            res = sweep(study, tmp_path / "lost", backend="dask", scheduler=cluster.scheduler_address,
                        chunk_size=1, on_chunk=kill_busy_worker)  # fmt: skip
    assert killed, "no worker was busy after the first chunk"
    assert killed[0][2] < 36  # killed with chunks outstanding, while it was running one
    assert sorted(done) == list(range(36))  # every chunk written once
    t = pq.read_table(res.runs)
    assert sorted(t.column("run_id").to_pylist()) == list(range(36))
    assert res.runs.read_bytes() == ref


# -- summary, plots and the command line -----------------------------------------------------------


def test_summary_stable_share_and_levels(tmp_path):
    """A grid over total loss of effectiveness: stable share 1 at loe = 0, 0 at loe = 1; the statistics
    are those of the stable runs."""
    text = f"""
    [study]
    name = "loe"
    base = "{SETPOINT}"
    controllers = ["apid_tosmc", "atosmc"]
    mode = "grid"
    samples = 2
    seed = 1
    {SHORT}
    [set.actuator]
    loe_onset = 0.0
    [[vary]]
    key = "actuator.loe"
    values = [0.0, 1.0]
    label = "loss of effectiveness"
    [[vary]]
    key = "plant.true.l"
    dist = "relative"
    pct = 10.0
    """
    study = load_study(write(tmp_path, text))
    res = sweep(study, tmp_path / "out", plots=True)
    rows = {r["controller"]: r for r in summary_rows(study, res.runs)}
    t = pq.read_table(res.runs).to_pydict()
    for c in ("apid_tosmc", "atosmc"):
        assert rows[c]["runs"] == 4 and rows[c]["stable_share"] == 0.5
        ok_iae = [v for v, cc, lv in zip(t["IAE"], t["controller"], t["actuator.loe"], strict=True)
                  if cc == c and lv == 0.0]  # fmt: skip
        assert rows[c]["IAE_median"] == np.median(ok_iae) and rows[c]["IAE_worst"] == max(ok_iae)
    assert set(t["status"]) >= {"ok"} and len(set(t["status"])) > 1
    levels = (tmp_path / "out" / "levels.csv").read_text().splitlines()
    assert levels[0] == "key,value,controller,runs,stable_share,settled_share,IAE_median,TV_median"
    assert "actuator.loe,0.0,apid_tosmc,2,1.0," in levels[1] and "actuator.loe,1.0,atosmc,2,0.0," in levels[4]
    md = res.summary_md.read_text()
    assert "| APID-TOSMC | 4 | 50.0% |" in md and "Against `actuator.loe` (loss of effectiveness)" in md
    assert "| 1 | 0.0% / - | 0.0% / - |" in md
    assert (tmp_path / "out" / "summary.csv").read_text().startswith("controller,label,runs,stable,stable_share")
    assert {p.name for p in res.plots} == {"distributions.png", "stable_share.png"}
    assert all(p.stat().st_size > 10_000 for p in res.plots)


def test_cli_sweep_command(mc, tmp_path, capsys):
    parser = argparse.ArgumentParser()
    add_sweep_arguments(parser)
    argv = ["s.toml", "--out", "d", "--backend", "dask", "--scheduler", "tcp://h:8786", "--workers", "3",
            "--chunk-size", "10", "--specialize", "--no-plots", "--quiet"]  # fmt: skip
    a = parser.parse_args(argv)
    got = (a.study, a.out, a.backend, a.scheduler, a.workers, a.chunk_size)
    assert got == ("s.toml", "d", "dask", "tcp://h:8786", 3, 10)
    assert a.specialize and a.no_plots and a.quiet
    study, ref, d = mc
    args = parser.parse_args([str(d / "study.toml"), "--out", str(tmp_path / "cli"), "--workers", "1", "--quiet"])
    assert sweep_command(args) == 0
    assert (tmp_path / "cli" / "runs.parquet").read_bytes() == ref
    out = capsys.readouterr().out
    assert "mc_small: 36 runs (36 computed)" in out and "APID-TOSMC" in out
    with pytest.raises(ScenarioError, match="study file not found"):
        sweep_command(parser.parse_args([str(tmp_path / "missing.toml")]))
