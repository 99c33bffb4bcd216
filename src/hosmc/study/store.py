"""The output directory of a sweep: ``study.json``, a lock, checksummed chunk files, ``runs.parquet``.

Layout of ``OUT``::

    sweep.lock               held (``flock``) by the sweep writing into OUT; a second sweep fails at once
    study.json               the resolved study and its hash: a sweep resumes only the same study, same code
    chunks/manifest.jsonl    one line per chunk file the sweep wrote: file, run range, size, SHA-256
    chunks/chunk-A-B.parquet runs A .. B-1, written through a temporary file and a rename
    runs.parquet             the chunks in run-id order, written with fixed settings (no timestamps)

Writing a chunk: its Parquet bytes are made in memory, their SHA-256 is appended to the manifest (flushed
to disk), then the bytes go to the temporary file, which is renamed into place. On resume a chunk is
reused only if its manifest entry is intact and its bytes have that size and checksum; anything else
(a flipped byte, a truncated or missing file, a temporary file left by a killed process) is recomputed,
with a one-line warning naming the file. The manifest is also the record of what the sweep owns: a file
in ``chunks/`` that no entry names was not written by the sweep and is never deleted or overwritten (if
the sweep needs its name, it stops and names the file).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import sys
from collections.abc import Collection
from pathlib import Path
from typing import IO, Any

import numpy as np

from .._version import code_fingerprint
from ..outdir import atomic_write, claim
from ..results import atomic_write_text, dumps_json
from ..scenario import ScenarioError
from ..validation import InputError
from .spec import Study, _vary_types

__all__ = ["StoreError", "ChunkStore", "columns_of", "STUDY_JSON", "LOCK_FILE", "MANIFEST"]

_META_HASH = b"hosmc.study_hash"
#: Names inside the output directory (and ``chunks/``) that the sweep writes.
STUDY_JSON, LOCK_FILE, MANIFEST = "study.json", "sweep.lock", "manifest.jsonl"
#: Files the sweep writes directly into the output directory (replaced on every sweep).
OUTPUTS = (STUDY_JSON, LOCK_FILE, "runs.parquet", "summary.csv", "summary.md", "levels.csv", "chunks", "plots")
#: Runs per row group of ``runs.parquet`` (and per batch its readers take): the memory of assembling and of
#: summarising is bounded by it, not by the number of runs.
ROW_GROUP = 1 << 16
_SHA_RE = re.compile(r"^[0-9a-f]{64}$")
_NAME_IN_LINE = re.compile(r"chunk-\d{10}-\d{10}\.parquet")
_RANGE_IN_LINE = re.compile(r'"start":(\d+),"stop":(\d+)')


class StoreError(ScenarioError, InputError):
    """The output directory cannot be used as it is (locked, not a study, corrupt). One line, exit 2."""

    def __init__(self, path: str | os.PathLike[str], problem: str, key: str = "") -> None:
        super().__init__(str(path), key, problem)


def _warn(message: str) -> None:
    """One line on stderr: the sweep carries on (it recomputes what it could not trust)."""
    print(f"hosmc sweep: warning: {message}", file=sys.stderr, flush=True)


def columns_of(study: Study) -> list[tuple[str, str]]:
    """``(name, type)`` of every column of ``runs.parquet``, in order (metrics: :attr:`Study.metric_columns`)."""
    cols = [("run_id", "int64"), ("sample", "int64"), ("point", "int64"), ("repeat", "int64"), ("controller", "string")]
    cols += list(_vary_types(study).items())
    cols += [("status", "string"), ("status_code", "int8"), ("t_fail", "float64")]
    cols += [(m, "float64") for m in study.metric_columns]
    return cols


def _table(study: Study, cols: dict[str, Any]) -> Any:
    import pyarrow as pa

    types = {"int64": pa.int64(), "int8": pa.int8(), "float64": pa.float64(), "string": pa.string(), "bool": pa.bool_()}
    spec = columns_of(study)
    arrays = [
        pa.array(np.asarray(cols[n]) if t != "string" else [str(x) for x in cols[n]], type=types[t]) for n, t in spec
    ]
    schema = pa.schema([pa.field(n, types[t]) for n, t in spec], metadata={_META_HASH: study.hash.encode()})
    return pa.Table.from_arrays(arrays, schema=schema)


def _parquet_bytes(table: Any) -> bytes:
    """The Parquet file of ``table`` with fixed settings (no timestamps), so equal tables give equal bytes."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    sink = pa.BufferOutputStream()
    pq.write_table(table.combine_chunks(), sink, compression="zstd", row_group_size=1 << 20)
    return sink.getvalue().to_pybytes()


def _chunk_name(a: int, b: int) -> str:
    return f"chunk-{a:010d}-{b:010d}.parquet"


def _is_tmp_of(fname: str, name: str) -> bool:
    """Whether ``fname`` is a temporary file of ``name`` (:func:`hosmc.outdir.tmp_name`), left by a kill."""
    return fname.startswith(f".{name}.") and fname.endswith(".tmp")


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@dataclasses.dataclass(frozen=True)
class _Entry:
    """One manifest line: a chunk file the sweep wrote."""

    file: str
    start: int
    stop: int
    size: int
    sha256: str

    def line(self, study_hash: str) -> str:
        d = {"file": self.file, "start": self.start, "stop": self.stop, "size": self.size, "sha256": self.sha256}
        return json.dumps(d | {"study": study_hash}, sort_keys=True, separators=(",", ":")) + "\n"


def _parse_line(line: str, study_hash: str) -> _Entry | None:
    """The entry of a manifest line if it is complete and consistent (its name is its range), else None."""
    try:
        d = json.loads(line)
        e = _Entry(d["file"], d["start"], d["stop"], d["size"], d["sha256"])
        ok = (
            d.get("study") == study_hash
            and all(isinstance(x, int) and not isinstance(x, bool) for x in (e.start, e.stop, e.size))
            and isinstance(e.sha256, str)
            and _SHA_RE.match(e.sha256) is not None
            and 0 <= e.start < e.stop
            and e.file == _chunk_name(e.start, e.stop)
        )
        return e if ok else None
    except (ValueError, KeyError, TypeError):
        return None


def _ends_with_newline(path: Path) -> bool:
    with open(path, "rb") as f:
        f.seek(-1, os.SEEK_END)
        return f.read(1) == b"\n"


def _study_json(study: Study, chunk_size: int) -> str:
    d = {
        "hash": study.hash,
        "code": code_fingerprint(),  # also inside the hashed study; here for the error of a mismatch
        "source": study.source,
        "description": study.description,
        "n_runs": study.n_runs,
        "n_samples": study.n_samples,
        "chunk_size": chunk_size,
        "study": study.describe(),
    }
    # the project's one JSON encoder: strict JSON, a non-finite number (a TOML inf, no actuator limit) as null
    return dumps_json(d, indent=2, sort_keys=True) + "\n"


def _recorded(sj: Path) -> tuple[str, dict[str, Any]]:
    """The hash recorded in an identity file (``study.json``, ``tune.json``) and the file's content; a
    StoreError naming the file if it cannot be read as one."""
    try:
        rec = json.loads(sj.read_bytes())
    except OSError as err:
        raise StoreError(sj, f"cannot be read ({err.strerror or err})") from None
    except ValueError as err:  # JSON syntax or encoding
        reason = " ".join(str(err).split())[:80]
        raise StoreError(
            sj, f"is corrupt (not valid JSON: {reason}); delete it or the directory to start over, or use another --out"
        ) from None
    digest = rec.get("hash") if isinstance(rec, dict) else None
    if not isinstance(digest, str) or _SHA_RE.match(digest) is None:
        raise StoreError(
            sj,
            "is corrupt (no study hash in it); delete it or the directory to start over, or use another --out",
            key="hash",
        )
    return digest, rec


def validated_before(study: Study, out: str | os.PathLike[str]) -> bool:
    """Whether ``out`` holds a sweep of this very study (its hash, which covers hosmc's code, in ``study.json``).

    ``hosmc sweep`` validates every sample before it begins a sweep; resuming the same study into the same
    directory need not parse them all again (a quarter of an hour for 10^6 samples)."""
    sj = Path(out) / STUDY_JSON
    if not sj.is_file():
        return False
    try:
        return _recorded(sj)[0] == study.hash
    except StoreError:
        return False  # corrupt: the sweep itself reports it, after the validation


def lock_output_dir(
    out: Path, lock_name: str, command: str, outputs: Collection[str], force: bool, writer: str
) -> Any:
    """Check that ``hosmc command`` (a sweep, a tuning run) may write ``outputs`` into ``out`` and take its lock.

    The rule is that of every command (:func:`hosmc.outdir.claim`): ``out`` is new or empty, or was made by
    the same command (its identity file is then checked by the caller under the lock with
    :func:`check_recorded_hash`); with ``force``, a directory of other files none of which it would
    overwrite. Returns the open lock file, held until the caller closes it.

    Raises
    ------
    OutputDirError
        ``out`` is not a directory, belongs to another command, or holds files this one did not write.
    StoreError
        Another ``writer`` holds the lock.
    """
    from filelock import FileLock, Timeout

    claim(out, command, outputs, force=force)
    lock = FileLock(out / lock_name, timeout=0)  # flock on POSIX, LockFileEx on Windows
    try:
        lock.acquire()
    except Timeout:
        raise StoreError(
            out,
            f"another {writer} is writing into this directory (it holds {out / lock_name}); wait for it to finish "
            "or use another --out",
        ) from None
    return lock


def check_recorded_hash(path: Path, expected: str, noun: str) -> None:
    """A StoreError unless the identity file ``path`` records the hash ``expected`` (the same run).

    The hash covers the code (:func:`hosmc._version.code_fingerprint`); when the recorded run was computed
    by other code, the error says so."""
    old, rec = _recorded(path)
    if old == expected:
        return
    code = rec.get("code")
    if code != code_fingerprint():
        # identity files written before the fingerprint existed record no code: an earlier hosmc
        was = f"code fingerprint {code[:12]}..." if isinstance(code, str) else "an earlier hosmc, no fingerprint"
        raise StoreError(
            path,
            f"the output directory holds a {noun} computed by other hosmc code ({was}; this code "
            f"{code_fingerprint()[:12]}...), whose results this code would not reproduce; use another --out or "
            "delete the directory",
            key="code",
        )
    raise StoreError(
        path,
        f"the output directory holds a different {noun} (hash {old[:16]}...; this {noun} has hash "
        f"{expected[:16]}...); use another --out or delete the directory",
        key="hash",
    )


class ChunkStore:
    """The output directory of one sweep, locked while it is open (use as a context manager).

    Parameters
    ----------
    study : Study
        The study whose runs are stored.
    out : path
        Output directory. It must not exist, be empty, or hold this study (``study.json`` with the same
        hash); a directory with other files is refused unless ``force``.
    chunk_size : int
        Recorded in ``study.json`` (informative: chunks of any size are reused).
    force : bool
        Write into a directory of other files that none of the sweep's outputs (:data:`OUTPUTS`) would
        overwrite (:func:`hosmc.outdir.claim`); they are kept.

    Raises
    ------
    StoreError
        The directory is locked by another sweep, holds another study, or its ``study.json`` is corrupt.
    hosmc.outdir.OutputDirError
        The directory is not a directory, belongs to another command, or holds files the sweep did not
        write (without ``force``, or among its outputs).
    """

    def __init__(self, study: Study, out: str | os.PathLike[str], chunk_size: int, *, force: bool = False) -> None:
        self.study, self.out, self.force = study, Path(out), force
        self.chunks = self.out / "chunks"
        self.manifest = self.chunks / MANIFEST
        self._chunk_size = chunk_size
        self._lock: Any = None
        self._mf: IO[str] | None = None
        #: chunk files of this study that the sweep wrote (every name a manifest entry has held)
        self._owned: set[str] = set()
        #: verified chunks: (start, stop) -> entry
        self.done: dict[tuple[int, int], _Entry] = {}

    # -- opening: checks, lock, study.json ---------------------------------------------------------

    def __enter__(self) -> ChunkStore:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def open(self) -> None:
        out, sj = self.out, self.out / STUDY_JSON
        self._lock = lock_output_dir(out, LOCK_FILE, "sweep", OUTPUTS, self.force, "sweep")
        try:
            if sj.exists():  # checked again under the lock: another sweep may just have finished
                check_recorded_hash(sj, self.study.hash, "study")
            self.chunks.mkdir(exist_ok=True)
            atomic_write_text(sj, _study_json(self.study, self._chunk_size))
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        if self._mf is not None:
            self._mf.close()
            self._mf = None
        if self._lock is not None:
            self._lock.release()  # the lock file stays (removing it would race)
            self._lock = None

    # -- resuming ----------------------------------------------------------------------------------

    def _read_manifest(self) -> dict[str, _Entry]:
        entries: dict[str, _Entry] = {}
        if not self.manifest.exists():
            return entries
        bad = 0
        with open(self.manifest, "rb") as f:
            raw = f.read()
        lines = raw.split(b"\n")
        torn_tail = lines[-1] != b""  # the last append did not finish (a kill or a power cut)
        for i, line in enumerate(lines):
            if not line:
                continue
            text = line.decode("utf-8", "replace")
            e = _parse_line(text, self.study.hash)
            if e is None:
                bad += not (torn_tail and i == len(lines) - 1)
                # a damaged line still says which file the sweep wrote (its name, or its range): that file
                # is recomputed, and may be replaced, since it is the sweep's own
                self._owned.update(_NAME_IN_LINE.findall(text))
                self._owned.update(_chunk_name(int(a), int(b)) for a, b in _RANGE_IN_LINE.findall(text))
                continue
            entries[e.file] = e  # the last entry of a file is the one written last
            self._owned.add(e.file)
        if bad:
            _warn(f"{self.manifest}: {bad} unreadable line(s) skipped; their chunks are recomputed")
        return entries

    def _verify(self, e: _Entry) -> bool:
        path = self.chunks / e.file
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            return False  # killed before the rename: nothing to warn about
        except OSError as err:
            _warn(f"{path}: cannot be read ({err.strerror or err}); recomputing runs {e.start}..{e.stop - 1}")
            return False
        if len(data) != e.size or _sha256(data) != e.sha256:
            _warn(
                f"{path}: content does not match its checksum in {MANIFEST} (corrupted); recomputing runs "
                f"{e.start}..{e.stop - 1}"
            )
            path.unlink(missing_ok=True)  # ours (the manifest names it), and wrong
            return False
        return True

    def plan(self, chunk_size: int) -> tuple[list[tuple[int, int]], int]:
        """Chunks still to run (gaps split at multiples of ``chunk_size``) and the runs already done."""
        entries = self._read_manifest()
        for p in list(self.chunks.iterdir()):
            if any(_is_tmp_of(p.name, name) for name in self._owned):
                p.unlink(missing_ok=True)  # left by a killed process
        self.done = {}
        taken: list[tuple[int, int]] = []
        for e in sorted(entries.values(), key=lambda e: (e.start, e.stop)):
            if e.stop > self.study.n_runs or any(e.start < b and a < e.stop for a, b in taken):
                (self.chunks / e.file).unlink(missing_ok=True)  # ours, but not part of this plan
                continue
            if self._verify(e):
                self.done[(e.start, e.stop)] = e
                taken.append((e.start, e.stop))
        foreign = sorted(
            p.name
            for p in self.chunks.iterdir()
            if p.name != MANIFEST and p.name not in self._owned
        )
        if foreign:
            shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
            _warn(f"{self.chunks}: {len(foreign)} file(s) not written by this sweep kept and not used ({shown})")
        todo = []
        cur = 0
        for a, b in [*sorted(taken), (self.study.n_runs, self.study.n_runs)]:
            while cur < a:
                nxt = min(a, (cur // chunk_size + 1) * chunk_size)
                todo.append((cur, nxt))
                cur = nxt
            cur = max(cur, b)
        return todo, sum(b - a for a, b in taken)

    # -- writing -----------------------------------------------------------------------------------

    def write_chunk(self, start: int, stop: int, cols: dict[str, Any]) -> Path:
        """Record the checksum of runs ``start .. stop-1`` in the manifest, then write the chunk file."""
        name = _chunk_name(start, stop)
        path = self.chunks / name
        if name not in self._owned and path.exists():
            raise StoreError(
                path,
                f"was not written by this sweep (not in {MANIFEST}) and the sweep needs its name; move it away and "
                "rerun",
            )
        data = _parquet_bytes(_table(self.study, cols))
        e = _Entry(name, start, stop, len(data), _sha256(data))
        if self._mf is None:
            torn = self.manifest.exists() and self.manifest.stat().st_size > 0 and not _ends_with_newline(self.manifest)
            self._mf = open(self.manifest, "a", encoding="utf-8")  # noqa: SIM115 - kept open while writing
            if torn:
                self._mf.write("\n")  # end a line torn by a kill, so that the next entry stands on its own
        self._mf.write(e.line(self.study.hash))
        self._mf.flush()
        os.fsync(self._mf.fileno())
        self._owned.add(name)
        atomic_write(path, data)
        self.done[(start, stop)] = e
        return path

    def assemble(self) -> Path:
        """Stream the verified chunks in run-id order into ``runs.parquet`` (atomically).

        One chunk is in memory at a time, plus one row group of :data:`ROW_GROUP` runs: the row groups of
        ``runs.parquet`` are cut at multiples of it whatever the chunk size, so the file is the same bytes for
        any chunking (and its memory does not grow with the number of runs)."""
        import pyarrow.parquet as pq

        entries = [e for _, e in sorted(self.done.items())]
        cur = 0
        for e in entries:  # the manifest must tile the runs before any byte is read
            if e.start != cur:
                break
            cur = e.stop
        if cur != self.study.n_runs or not entries:
            raise StoreError(
                self.chunks, f"the chunks do not cover runs 0..{self.study.n_runs - 1} exactly once; rerun the sweep"
            )
        schema = _table(self.study, {n: [] for n, _ in columns_of(self.study)}).schema  # carries the study hash

        def write(f: IO[bytes]) -> None:
            import pyarrow as pa

            with pq.ParquetWriter(f, schema, compression="zstd") as w:
                pending = None
                for e in entries:
                    t = self._read_chunk(e)
                    pending = t if pending is None else pa.concat_tables([pending, t])
                    while pending.num_rows >= ROW_GROUP:
                        w.write_table(pending.slice(0, ROW_GROUP).combine_chunks(), row_group_size=ROW_GROUP)
                        pending = pending.slice(ROW_GROUP)
                if pending is not None and pending.num_rows:
                    w.write_table(pending.combine_chunks(), row_group_size=ROW_GROUP)

        path = self.out / "runs.parquet"
        atomic_write(path, write)
        return path

    def _read_chunk(self, e: _Entry) -> Any:
        """The table of a chunk file, checked again against its manifest entry and its run ids."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = self.chunks / e.file
        try:
            data = path.read_bytes()
        except OSError as err:
            raise StoreError(path, f"cannot be read ({err.strerror or err}); rerun the sweep") from None
        if len(data) != e.size or _sha256(data) != e.sha256:
            raise StoreError(path, "changed while the sweep ran (checksum mismatch); rerun the sweep")
        table = pq.read_table(pa.BufferReader(data)).replace_schema_metadata({_META_HASH: self.study.hash.encode()})
        if not np.array_equal(table.column("run_id").to_numpy(), np.arange(e.start, e.stop)):
            raise StoreError(path, f"does not hold runs {e.start}..{e.stop - 1}; rerun the sweep")
        return table

    def n_chunk_files(self) -> int:
        """Chunk files the sweep has written and verified (for messages)."""
        return len(self.done)
