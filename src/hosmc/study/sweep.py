"""Run or resume a study: plan the chunks, execute them, assemble ``runs.parquet``, summarise."""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..batch import max_workers
from ..scenario import (
    ScenarioError,
)
from ..simulator import DEFAULT_SPECIALIZE
from .executors import _run_dask, _run_local, check_backend
from .progress import progress_bar
from .spec import Study
from .store import ChunkStore
from .summary import _plots, summarize


@dataclass
class SweepResult:
    """What :func:`run_sweep` did and where it wrote it."""

    out: Path
    runs: Path
    summary_csv: Path
    summary_md: Path
    n_runs: int
    computed: int
    wall_time_s: float
    plots: list[Path] = dataclasses.field(default_factory=list)

    @property
    def runs_per_s(self) -> float:
        return self.computed / self.wall_time_s if self.wall_time_s > 0 else math.nan


def run_sweep(
    study: Study,
    out: str | os.PathLike[str],
    *,
    backend: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    chunk_size: int | None = None,
    specialize: bool = DEFAULT_SPECIALIZE,
    progress: bool = True,
    plots: bool = True,
    on_chunk: Callable[[int, int], None] | None = None,
    force: bool = False,
) -> SweepResult:
    """Run (or resume) a study and write its results (see the module docstring for the layout).

    Parameters
    ----------
    study : Study
        From :func:`load_study`.
    out : path
        Output directory; a rerun into it computes only the chunks that are missing (or fail their
        checksum). It is locked while the sweep runs: a second sweep into it fails at once.
    backend : {"local", "dask"}
        ``local``: chunks one after another in this process, each a multi-threaded batch. ``dask``: chunks
        as tasks on a dask.distributed cluster (a LocalCluster of ``workers`` single-threaded processes
        unless ``scheduler`` is given).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``); dask backend only.
    workers : int, optional
        Local: threads (default every core). Dask LocalCluster: worker processes (default every core).
    chunk_size : int, optional
        Runs per chunk (default: the study's ``chunk_size``); it does not change the results.
    specialize : bool
        The loop specialised per plant and controller, compiled once and cached on disk (default,
        :data:`hosmc.simulator.DEFAULT_SPECIALIZE`), or the first-class loop. Results are identical.
    progress : bool
        Show a progress bar (runs done, rate, ETA) on stderr.
    plots : bool
        Write the plots.
    on_chunk : callable, optional
        Called as ``on_chunk(start, stop)`` after each chunk file is written (monitoring, tests).
    force : bool
        Write into ``out`` even though it holds files and no ``study.json`` (it is not a study): the
        sweep's own output files are replaced, every other file is kept.

    Returns
    -------
    SweepResult

    Raises
    ------
    hosmc.study.StoreError
        ``out`` is locked by another sweep, is not a study (without ``force``), holds another study, or a
        file in it cannot be recovered (the message names the file).
    """
    t0 = time.perf_counter()
    check_backend(backend, scheduler, workers)
    cs = study.chunk_size if chunk_size is None else chunk_size
    if isinstance(cs, bool) or not isinstance(cs, int) or cs < 1:
        raise ScenarioError("--chunk-size", "chunk_size", "must be an integer >= 1", cs)
    outp = Path(out)
    with ChunkStore(study, outp, cs, force=force) as store:
        todo, done = store.plan(cs)
        bar = _progress(study, done, progress)
        try:
            if todo:

                def finished(a: int, b: int, cols: dict[str, Any]) -> None:
                    store.write_chunk(a, b, cols)
                    bar.update(b - a)
                    if on_chunk is not None:
                        on_chunk(a, b)

                if backend == "local":
                    _run_local(study, todo, max_workers() if workers is None else workers, specialize, finished)
                else:
                    _run_dask(study, todo, scheduler, workers, specialize, finished)
        finally:
            bar.close()
        runs = store.assemble()
        summary_csv, summary_md = summarize(study, runs, outp)
        pl = _plots(study, runs, outp) if plots else []
    wall = time.perf_counter() - t0
    return SweepResult(outp, runs, summary_csv, summary_md, study.n_runs, study.n_runs - done, wall, pl)


def _progress(study: Study, done: int, enabled: bool) -> Any:
    return progress_bar(study.n_runs, study.name, "run", enabled, initial=done)
