"""The sweep's output directory: checksummed chunks (corruption is recomputed, never accepted), the lock,
directories that are not studies, corrupt study.json, and files the sweep did not write."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from hosmc import outdir
from hosmc.cli import main
from hosmc.scenario import ScenarioError
from hosmc.study import load_study, run_sweep
from hosmc.study.store import MANIFEST, OUTPUTS, StoreError

ROOT = Path(__file__).resolve().parents[1]
SETPOINT = ROOT / "scenarios" / "setpoint.toml"

STUDY = f"""
[study]
name = "store_small"
base = "{SETPOINT}"
mode = "monte_carlo"
samples = 6
seed = 3
chunk_size = 1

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

[[vary]]
key = "disturbance.rho.sines.0.amplitude"
dist = "uniform"
low = 0.0
high = 2.0
"""


def sweep(study, out, **kw):
    kw = {"progress": False, "plots": False, "workers": 1} | kw
    return run_sweep(study, out, **kw)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    d = tmp_path_factory.mktemp("store")
    p = d / "study.toml"
    p.write_text(textwrap.dedent(STUDY))
    study = load_study(p)
    ref = sweep(study, d / "ref")
    return study, ref.runs.read_bytes(), p


def chunk_files(out: Path) -> list[Path]:
    return sorted((out / "chunks").glob("chunk-*.parquet"))


def test_flipped_bytes_anywhere_in_a_chunk_are_recomputed(small, tmp_path, capsys):
    """One flipped byte in every chunk file, at positions spread over the whole file (header, pages,
    footer), round after round: every resume names each corrupted file once and gives the uninterrupted
    runs.parquet, byte for byte."""
    study, ref, _ = small
    out = tmp_path / "flip"
    sweep(study, out)
    files = chunk_files(out)
    assert len(files) == study.n_runs == 18
    original = {f.name: f.read_bytes() for f in files}
    rounds = 17
    total = rounds * len(files)
    for r in range(rounds):
        for i, f in enumerate(files):
            k = r * len(files) + i
            data = bytearray(original[f.name])
            pos = k * len(data) // total  # 306 positions from the first byte to the last
            data[pos] ^= 0xFF if k % 2 else 1 << (k % 8)
            f.write_bytes(bytes(data))
        capsys.readouterr()
        res = sweep(study, out)
        assert res.computed == study.n_runs, f"round {r}"
        assert res.runs.read_bytes() == ref, f"round {r}"
        err = capsys.readouterr().err.splitlines()
        for f in files:
            assert sum(str(f) in line and "checksum" in line for line in err) == 1, (r, f.name, err)
        assert {f.name: f.read_bytes() for f in chunk_files(out)} == original


def test_damaged_manifest_lines_are_recomputed(small, tmp_path, capsys):
    """A flipped byte in the manifest makes its entry untrustworthy: that chunk is recomputed (the sweep
    still knows the file is its own), the result is unchanged."""
    study, ref, _ = small
    out = tmp_path / "manifest"
    sweep(study, out)
    mf = out / "chunks" / MANIFEST
    original = mf.read_bytes()
    lines = original.split(b"\n")
    for pos in range(0, len(lines[0]), 7):  # every 7th byte of the first line
        data = bytearray(original)
        data[pos] ^= 0x55
        mf.write_bytes(bytes(data))
        res = sweep(study, out)
        assert res.runs.read_bytes() == ref, pos
        assert 0 <= res.computed <= 1, pos  # at most the chunk of the damaged line
    assert "warning" in capsys.readouterr().err


def test_torn_manifest_tail_and_temporary_file_of_a_kill(small, tmp_path, monkeypatch):
    """A sweep killed between recording a chunk and renaming its file leaves the temporary file and a
    torn manifest line: the rerun removes its own temporary file and recomputes the chunk."""
    study, ref, _ = small
    out = tmp_path / "kill"
    import hosmc.study.store as store

    calls: list = []
    real_replace = store.os.replace

    def replace_then_die(a, b):
        calls.extend([b] if Path(b).parent.name == "chunks" else [])
        if len(calls) == 4:
            # a kill: the temporary file is written, the rename never happens (and, unlike after this
            # exception, nothing removes the temporary file: keep a copy under a name of the same form)
            Path(a).with_name(Path(a).name[: -len(".tmp")] + ".killed.tmp").write_bytes(Path(a).read_bytes())
            raise KeyboardInterrupt
        return real_replace(a, b)

    monkeypatch.setattr(store.os, "replace", replace_then_die)
    with pytest.raises(KeyboardInterrupt):
        sweep(study, out)
    monkeypatch.undo()
    tmp = list((out / "chunks").glob(".chunk-*.tmp"))
    assert len(tmp) == 1
    with open(out / "chunks" / MANIFEST, "ab") as f:
        f.write(b'{"file":"chunk-00000')  # a torn last line
    res = sweep(study, out)
    assert res.computed == study.n_runs - 3 and res.runs.read_bytes() == ref
    assert not tmp[0].exists()


def test_files_the_sweep_did_not_write_are_never_deleted(small, tmp_path, capsys):
    study, ref, _ = small
    out = tmp_path / "foreign"
    chunks = out / "chunks"
    sweep(study, out)
    notes = chunks / "notes.txt"
    notes.write_text("mine")
    stale = chunks / ".chunk-0000000099-0000000100.parquet.tmp77"
    stale.write_text("not the sweep's")
    res = sweep(study, out)
    assert res.computed == 0 and res.runs.read_bytes() == ref
    assert notes.read_text() == "mine" and stale.read_text() == "not the sweep's"
    assert "2 file(s) not written by this sweep kept" in capsys.readouterr().err
    # a file the sweep did not write, under a name the sweep needs: refused, named, left as it is
    first = chunk_files(out)[0]
    first.unlink()
    lines = (chunks / MANIFEST).read_text().splitlines(keepends=True)
    (chunks / MANIFEST).write_text("".join(x for x in lines if first.name not in x))
    first.write_bytes(b"someone else's file")
    with pytest.raises(StoreError, match=f"{first}: was not written by this sweep"):
        sweep(study, out)
    assert first.read_bytes() == b"someone else's file"


def test_a_second_sweep_into_the_same_directory_fails_at_once(small, tmp_path):
    """While a sweep runs, another one into the same --out (here started from inside the first, so it
    certainly overlaps) fails with a one-line error; the first one finishes with the right file."""
    study, ref, _ = small
    out = tmp_path / "locked"
    errors = []

    def second(a, b):
        if a == 2:
            with pytest.raises(StoreError) as err:
                sweep(study, out)
            errors.append(str(err.value))

    res = sweep(study, out, on_chunk=second)
    assert res.runs.read_bytes() == ref
    assert len(errors) == 1 and "another sweep is writing into this directory" in errors[0]
    assert errors[0].startswith(str(out)) and "\n" not in errors[0]


LOCKER = """
import sys, time
from hosmc.study import load_study, run_sweep
def wait(a, b):
    if a == 0:
        print("started", flush=True)
        time.sleep(30)
run_sweep(load_study(sys.argv[1]), sys.argv[2], workers=1, progress=False, plots=False, on_chunk=wait)
"""


def test_cli_second_sweep_exits_2(small, tmp_path, capsys):
    """``hosmc sweep`` against a directory another process is sweeping into: exit 2, one line."""
    study, _, path = small
    out = tmp_path / "busy"
    script = tmp_path / "locker.py"
    script.write_text(LOCKER)
    p = subprocess.Popen([sys.executable, str(script), str(path), str(out)], stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "started"
        capsys.readouterr()
        assert main(["sweep", str(path), "--out", str(out), "--quiet", "--workers", "1", "--no-plots"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "another sweep is writing into this directory" in err
    finally:
        p.kill()
        p.wait()


def test_out_that_is_not_a_study_is_refused_without_force(small, tmp_path, capsys):
    """A directory with files the sweep did not write is refused; with --force the sweep writes beside them,
    only if none of its outputs would overwrite one (hosmc.outdir: never a mix)."""
    study, ref, path = small
    out = tmp_path / "mine"
    out.mkdir()
    (out / "summary.csv").write_text("my own table\n")
    (out / "thesis.tex").write_text("precious")
    argv = ["sweep", str(path), "--out", str(out), "--quiet", "--workers", "1", "--no-plots"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "that 'hosmc sweep' did not write" in err and "--force" in err
    assert main([*argv, "--force"]) == 2  # summary.csv is the user's and a name the sweep writes
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds summary.csv, which 'hosmc sweep' would overwrite" in err, err
    assert (out / "summary.csv").read_text() == "my own table\n" and not (out / "study.json").exists()
    (out / "summary.csv").rename(out / "my_summary.csv")
    assert main([*argv, "--force"]) == 0
    assert (out / "runs.parquet").read_bytes() == ref and (out / "thesis.tex").read_text() == "precious"
    assert (out / "my_summary.csv").read_text() == "my own table\n"
    # an empty directory needs no --force
    (tmp_path / "empty").mkdir()
    assert sweep(study, tmp_path / "empty").runs.read_bytes() == ref


@pytest.mark.parametrize(
    ("content", "problem"),
    [(b'{"hash": "abc', "is corrupt (not valid JSON"), (b"\xff\xfe", "is corrupt (not valid JSON"),
     (b'{"n_runs": 3}', "is corrupt (no study hash in it)"), (b"[1, 2]", "is corrupt (no study hash in it)")],
)  # fmt: skip
def test_corrupt_study_json_is_named_as_corrupt(small, tmp_path, content, problem):
    study, _, _ = small
    out = tmp_path / "bad"
    out.mkdir()
    outdir.write_marker(out, "sweep", OUTPUTS)  # a sweep's directory whose study.json was damaged
    (out / "study.json").write_bytes(content)
    with pytest.raises(ScenarioError) as err:
        sweep(study, out)
    msg = str(err.value)
    assert msg.startswith(str(out / "study.json")) and problem in msg and "\n" not in msg, msg
    assert "different study" not in msg


def test_study_json_is_strict_json(small, tmp_path):
    """A study may hold ``inf`` (no actuator rate limit): study.json is written by hosmc's one JSON encoder
    (:func:`hosmc.results.to_jsonable`), which writes a non-finite number as null, never the bare token
    ``Infinity`` that strict JSON readers reject."""
    _, _, path = small
    p = tmp_path / "inf.toml"
    p.write_text(path.read_text().replace("[set.scenario]", "[set.actuator]\nrate_max = inf\n\n[set.scenario]"))
    study = load_study(p)
    out = tmp_path / "inf"
    sweep(study, out)

    def reject(token):
        raise AssertionError(f"bare {token} in study.json")

    rec = json.loads((out / "study.json").read_text(), parse_constant=reject)
    assert rec["study"]["document"]["actuator"]["rate_max"] is None and rec["hash"] == study.hash
