"""Where chunks run: this process (pipelined threads) or a dask.distributed cluster."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..batch import max_workers, run_batch
from ..metrics import MetricSpec
from ..results import STATUS_NAMES
from ..scenario import (
    Scenario,
    ScenarioError,
)
from ..simulator import DEFAULT_SPECIALIZE
from ..vector_loop import VectorSetup
from .spec import Study


@dataclass
class _Chunk:
    """The prepared runs of one chunk and its columns other than the results."""

    start: int
    stop: int
    setups: list[Any]
    specs: list[MetricSpec]
    cols: dict[str, Any]


def _prepare_chunk(study: Study, start: int, stop: int) -> _Chunk:
    """Parse the samples of runs ``start .. stop-1`` and prepare their setups (pure Python, holds the GIL)."""
    nc = len(study.controllers)
    rids = np.arange(start, stop, dtype=np.int64)
    samples = rids // nc
    cidx = rids % nc
    setups = []
    specs = []
    values: dict[str, list[Any]] = {v.key: [] for v in study.vary}
    cache: dict[int, tuple[dict[str, Any], Scenario]] = {}
    for j, c in zip(samples.tolist(), cidx.tolist(), strict=True):
        if j not in cache:
            cache = {j: study.sample(j)}  # runs are sample-major: keep one
        vals, sc = cache[j]
        setups.append(sc.setup(study.controllers[c]))
        specs.append(sc.metrics)
        for k, v in vals.items():
            values[k].append(v)
    cols: dict[str, Any] = {
        "run_id": rids,
        "sample": samples,
        "point": samples // study.repeats,
        "repeat": samples % study.repeats,
        "controller": [study.controllers[c] for c in cidx.tolist()],
    }
    return _Chunk(start, stop, setups, specs, cols | values)


def run_grouped(
    setups: list[Any], specs: list[MetricSpec], *, workers: int | None, specialize: bool, hf_share: bool = True
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """``(status, t_fail, metrics)`` of prepared runs, in input order, by :func:`hosmc.batch.run_batch`.

    A batch of vector runs (:class:`hosmc.vector_loop.VectorSetup`) is one group (law class, ``Ts``, horizon,
    ``n_sub``); a study mixes controllers and may vary ``Ts``, so its vector runs go in one call per group.
    Runs of a plant with one axis go in one call (the batch groups them itself).
    """
    if not setups or not isinstance(setups[0], VectorSetup):
        res = run_batch(setups, metrics=specs, workers=workers, specialize=specialize, hf_share=hf_share)
        return res.status, res.t_fail, res.metrics
    groups: dict[Any, list[int]] = {}
    for i, s in enumerate(setups):
        groups.setdefault((id(s.plant.kernels), type(s.laws[0]), s.Ts, s.n_steps, s.n_sub), []).append(i)
    n = len(setups)
    status = np.empty(n, dtype=np.int8)
    t_fail = np.empty(n)
    mets: dict[str, np.ndarray] = {}
    for idx in groups.values():
        res = run_batch([setups[i] for i in idx], metrics=[specs[i] for i in idx], workers=workers,
                        specialize=specialize, hf_share=hf_share)  # fmt: skip
        status[idx] = res.status
        t_fail[idx] = res.t_fail
        for k, v in res.metrics.items():
            mets.setdefault(k, np.full(n, np.nan))[idx] = v
    return status, t_fail, mets


def _compute_chunk(ch: _Chunk, workers: int, specialize: bool, names: tuple[str, ...]) -> dict[str, Any]:
    """Simulate a prepared chunk (the compiled kernel releases the GIL) and add the result columns
    (``names``: the study's metric columns)."""
    status, t_fail, mets = run_grouped(ch.setups, ch.specs, workers=workers, specialize=specialize)
    cols = dict(ch.cols)
    cols["status"] = [STATUS_NAMES[s] for s in status.tolist()]
    cols["status_code"] = status
    cols["t_fail"] = t_fail
    for m in names:
        cols[m] = mets[m]
    return cols


def run_chunk(
    study: Study, start: int, stop: int, workers: int = 1, specialize: bool = DEFAULT_SPECIALIZE
) -> dict[str, Any]:
    """Simulate runs ``start .. stop-1`` of ``study``; return their columns (see :func:`columns_of`).

    Module-level and deterministic, so a Dask worker can run it: the result depends only on the study and
    the run ids. ``workers`` threads (1: the serial kernel, safe inside a multi-threaded worker).
    """
    return _compute_chunk(_prepare_chunk(study, start, stop), workers, specialize, study.metric_columns)


def _run_local(
    study: Study,
    todo: list[tuple[int, int]],
    workers: int,
    specialize: bool,
    finished: Callable[[int, int, dict[str, Any]], None],
) -> None:
    """Chunks in order, pipelined: the next chunk's scenarios are parsed (Python) while the current one is
    simulated (compiled, in a helper thread, without the GIL); results are written in order.

    A prepared chunk is queued before the one ahead of it is awaited, so the helper goes on to it the moment
    that one is simulated: the chunk file is written while the next chunk runs, not between them. At most
    two chunks are prepared at a time (one simulating, one queued or being parsed)."""
    with ThreadPoolExecutor(1, thread_name_prefix="hosmc-sweep") as pool:
        running: tuple[int, int, Any] | None = None
        submitted: list[Any] = []
        try:
            for a, b in todo:
                ch = _prepare_chunk(study, a, b)
                queued = (a, b, pool.submit(_compute_chunk, ch, workers, specialize, study.metric_columns))
                submitted = [queued[2]] + ([running[2]] if running is not None else [])
                del ch
                if running is not None:
                    finished(running[0], running[1], running[2].result())
                running = queued
            if running is not None:
                finished(running[0], running[1], running[2].result())
        except BaseException:
            for fut in submitted:
                fut.cancel()  # an interrupted sweep starts no queued chunk (the one simulating runs to its end)
            raise


def check_backend(backend: str, scheduler: str | None, workers: int | None) -> None:
    """The options of a command that runs on this process or on Dask (``hosmc sweep``, ``hosmc tune``).

    ``workers``: threads of the local batch (at most :func:`hosmc.batch.max_workers`), or worker processes
    of the LocalCluster the dask backend starts when no ``scheduler`` is given.

    Raises
    ------
    ScenarioError
        One line naming the option and the value.
    """
    if backend not in ("local", "dask"):
        raise ScenarioError("--backend", "backend", "must be 'local' or 'dask'", backend)
    if scheduler is not None and backend != "dask":
        raise ScenarioError("--scheduler", "scheduler", "needs --backend dask", scheduler)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ScenarioError("--workers", "workers", "must be an integer >= 1", workers)
    if backend == "local" and workers is not None and workers > max_workers():
        raise ScenarioError(
            "--workers", "workers", f"at most {max_workers()} threads here (NUMBA_NUM_THREADS)", workers
        )


#: Seconds to wait for a Dask scheduler given by address before reporting it unreachable.
CONNECT_TIMEOUT_S = 10.0


class DaskPool:
    """A dask.distributed client for chunks of runs, and the LocalCluster it started when no scheduler was given.

    Used as a context manager (the client, and the cluster it started, are closed on exit). A chunk is a
    module-level, deterministic function of a shared object (scattered once to every worker) and a few
    small arguments, so a chunk whose worker died is simply run again elsewhere: the scheduler reschedules
    the tasks of a lost worker, and ``retries`` reruns a task that raised.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``); default a LocalCluster on this host.
    workers : int, optional
        Worker processes of that LocalCluster (default every core), each single-threaded: a chunk runs the
        serial kernel, numba's threads never nest.

    Raises
    ------
    ScenarioError
        dask.distributed is not installed, or the scheduler cannot be reached (one line).
    """

    def __init__(self, scheduler: str | None = None, workers: int | None = None) -> None:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise ScenarioError(
                "--backend", "backend", "'dask' needs the optional extra: pip install 'hosmc[dask]'", "dask"
            ) from None
        self.cluster = None
        self._shared: dict[str, Any] = {}
        if scheduler is None:
            n = workers or os.cpu_count() or 1
            self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
            self.client = Client(self.cluster)
            return
        try:
            self.client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, ValueError, TypeError) as err:  # refused, timed out, not an address
            reason = " ".join(str(err).split())[:160]
            raise ScenarioError("--scheduler", "scheduler", f"cannot reach the Dask scheduler ({reason})",
                                scheduler) from None  # fmt: skip

    def __enter__(self) -> DaskPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the client, and the LocalCluster if this pool started it."""
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def threads(self) -> int:
        """Worker threads of the cluster now (at least 1)."""
        return max(1, sum(self.client.nthreads().values()))

    def shared(self, key: str, obj: Any) -> Any:
        """``obj`` scattered to every worker once per pool (``key`` names it, e.g. a study's hash)."""
        if key not in self._shared:
            self._shared[key] = self.client.scatter(obj, broadcast=True)
        return self._shared[key]

    def run(
        self, fn: Callable[..., Any], shared: Any, calls: Sequence[tuple[Any, ...]], keys: Sequence[str]
    ) -> Iterator[tuple[int, Any]]:
        """``fn(shared, *calls[i])`` for every ``i`` as tasks named ``keys[i]``; yield ``(i, result)`` as
        they complete (in any order). A task that raised is retried three times, then its error propagates."""
        from dask.distributed import as_completed

        index: dict[str, int] = {}
        pending = []
        for i, (args, key) in enumerate(zip(calls, keys, strict=True)):
            f = self.client.submit(fn, shared, *args, key=key, retries=3, pure=False)
            index[f.key] = i
            pending.append(f)
        for fut, res in as_completed(pending, with_results=True):
            yield index[fut.key], res
            fut.release()


def _run_dask(
    study: Study,
    todo: list[tuple[int, int]],
    scheduler: str | None,
    workers: int | None,
    specialize: bool,
    finished: Callable[[int, int, dict[str, Any]], None],
) -> None:
    """The chunks of a sweep as tasks of a :class:`DaskPool`; each result is written as it arrives."""
    with DaskPool(scheduler, workers) as pool:
        st = pool.shared(study.hash, study)
        keys = [f"hosmc-{study.hash[:12]}-{a}-{b}" for a, b in todo]
        for i, cols in pool.run(run_chunk, st, [(a, b, 1, specialize) for a, b in todo], keys):
            finished(*todo[i], cols)
