"""The output directory of a sweep: the columns of ``runs.parquet``, chunk files, ``study.json`` and the
assembly of the chunks into ``runs.parquet``."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..metrics import MetricSpec
from ..results import atomic_write_text
from ..scenario import (
    ScenarioError,
)
from .spec import Study, _vary_types

_META_HASH = b"hosmc.study_hash"


def columns_of(study: Study) -> list[tuple[str, str]]:
    """``(name, type)`` of every column of ``runs.parquet``, in order."""
    cols = [("run_id", "int64"), ("sample", "int64"), ("point", "int64"), ("repeat", "int64"), ("controller", "string")]
    cols += list(_vary_types(study).items())
    cols += [("status", "string"), ("status_code", "int8"), ("t_fail", "float64")]
    cols += [(m, "float64") for m in MetricSpec.NAMES]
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


def _write_parquet(table: Any, path: Path) -> None:
    """Write atomically (temporary file + rename) with fixed settings, so equal tables give equal bytes."""
    import pyarrow.parquet as pq

    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    pq.write_table(table.combine_chunks(), tmp, compression="zstd", row_group_size=1 << 20)
    os.replace(tmp, path)


def _chunk_name(a: int, b: int) -> str:
    return f"chunk-{a:010d}-{b:010d}.parquet"


def _read_chunk(study: Study, path: Path) -> tuple[int, int] | None:
    """``(start, stop)`` of a chunk file that is complete and belongs to this study, else None."""
    import pyarrow.parquet as pq

    try:
        a_s, b_s = path.stem.split("-")[1:3]
        a, b = int(a_s), int(b_s)
        pf = pq.ParquetFile(path)
        meta = pf.schema_arrow.metadata or {}
        if meta.get(_META_HASH) != study.hash.encode() or pf.metadata.num_rows != b - a:
            return None
        if [f.name for f in pf.schema_arrow] != [n for n, _ in columns_of(study)]:
            return None
        rid = pf.read(columns=["run_id"]).column(0).to_numpy()
        if not np.array_equal(rid, np.arange(a, b)):
            return None
        return a, b
    except Exception:  # noqa: BLE001 - a half-written or foreign file is simply recomputed
        return None


def _plan(study: Study, chunk_dir: Path, chunk_size: int) -> tuple[list[tuple[int, int]], int]:
    """Chunks still to run, and the number of runs already done (valid chunk files are kept)."""
    for tmp in chunk_dir.glob(".chunk-*.tmp*"):
        tmp.unlink(missing_ok=True)  # left by a killed process
    done: list[tuple[int, int]] = []
    for f in sorted(chunk_dir.glob("chunk-*.parquet")):
        rng_ = _read_chunk(study, f)
        if rng_ is None or rng_[1] > study.n_runs or any(rng_[0] < b and a < rng_[1] for a, b in done):
            f.unlink(missing_ok=True)  # invalid, foreign or overlapping: recompute that range
            continue
        done.append(rng_)
    done.sort()
    todo = []
    cur = 0
    for a, b in [*done, (study.n_runs, study.n_runs)]:
        while cur < a:  # split the gap at multiples of the chunk size
            nxt = min(a, (cur // chunk_size + 1) * chunk_size)
            todo.append((cur, nxt))
            cur = nxt
        cur = max(cur, b)
    return todo, sum(b - a for a, b in done)


def _study_json(study: Study, chunk_size: int) -> str:
    d = {
        "hash": study.hash,
        "source": study.source,
        "description": study.description,
        "n_runs": study.n_runs,
        "n_samples": study.n_samples,
        "chunk_size": chunk_size,
        "study": study.describe(),
    }
    return json.dumps(d, indent=2, sort_keys=True, default=str) + "\n"


def _check_out(study: Study, out: Path, chunk_size: int) -> None:
    sj = out / "study.json"
    if sj.exists():
        try:
            old = json.loads(sj.read_text()).get("hash")
        except (OSError, ValueError):
            old = None
        if old != study.hash:
            raise ScenarioError(
                str(sj),
                "hash",
                f"the output directory holds a different study ({old!r:.20}); use another --out or delete it",
                study.hash[:16],
            )
    out.mkdir(parents=True, exist_ok=True)
    (out / "chunks").mkdir(exist_ok=True)
    atomic_write_text(sj, _study_json(study, chunk_size))


def _assemble(study: Study, out: Path, chunk_dir: Path) -> Path:
    """Concatenate the chunk files in run-id order into ``runs.parquet`` (atomically); check completeness."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted(chunk_dir.glob("chunk-*.parquet"))
    tables = [pq.read_table(f) for f in files]
    table = pa.concat_tables(tables) if tables else _table(study, {n: [] for n, _ in columns_of(study)})
    rid = table.column("run_id").to_numpy()
    if not np.array_equal(rid, np.arange(study.n_runs)):
        raise RuntimeError(f"{out}: chunks do not cover runs 0..{study.n_runs - 1} exactly once; rerun the sweep")
    table = table.replace_schema_metadata({_META_HASH: study.hash.encode()})
    path = out / "runs.parquet"
    _write_parquet(table, path)
    return path
