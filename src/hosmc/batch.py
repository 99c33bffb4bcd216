"""The batch engine: many closed-loop runs in one compiled, multi-core call, one row of metrics per run.

:func:`run_batch` takes prepared runs (:class:`hosmc.simulator.LoopSetup`, e.g. from
:meth:`hosmc.scenario.Scenario.setup`) that may differ in every parameter array: true and nominal plant
parameters, controller gains, reference, disturbances, actuator and sensor settings, noise seed, initial
state. Runs that share the plant model, the controller type, ``Ts``, the horizon and ``n_sub`` form a
group; each group is packed into 2-D arrays (one row per run, padded) and simulated by a numba ``prange``
over runs, every thread calling the very same ``_closed_loop`` body as :func:`hosmc.simulator.run_setup`.

Memory does not grow with runs x steps: each thread owns one set of trace and work buffers, reused run
after run, so the working set is ``threads x steps``. Full traces are kept only with ``keep_traces=True``.

Metrics are those of :func:`hosmc.metrics.evaluate`: each thread calls the very same compiled
:func:`hosmc.metrics.metrics_row` on its buffers, with the window indices of
:func:`hosmc.metrics.metric_params`, inside the parallel loop, the FFT of the high-frequency share
included (``hf_share=False`` skips it and reports NaN). A run alone and the same run inside a batch give
bit-identical metrics, and runs that stopped early follow the one rule of :mod:`hosmc.metrics`: a metric
whose window the run did not record is NaN.
"""

from __future__ import annotations

import contextlib
import math
import time
import types
import warnings
from collections import namedtuple
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np
from numba import prange
from numba.core.errors import NumbaExperimentalFeatureWarning

from . import _jit
from ._jit import njit
from .loop_table import GROUP, INPUTS, inputs_source
from .metrics import MetricParams, MetricSpec, metric_params, metrics_row
from .plant import N_ERROR_SLOTS
from .results import Reason, SimResult, Status
from .simulator import (
    DEFAULT_SPECIALIZE,
    SIGNAL_ROWS,
    LoopInputs,
    LoopSetup,
    LoopTraces,
    closed_loop,
    closed_loop_specialized,
    loop_functions,
    result_of,
    specialized,
)  # fmt: skip
from .vector_batch import run_vector_batch
from .vector_loop import VectorSetup

__all__ = ["BatchResult", "run_batch", "KERNEL_METRICS", "max_workers"]

#: Metrics computed inside the compiled call, in the order of the kernel's output columns: all of them.
KERNEL_METRICS: tuple[str, ...] = MetricSpec.NAMES

# the kernel's per-run float outputs besides the metrics
_TFAIL, _XEND, _XDEND = range(3)
# the trace rows the metrics read: commanded, applied and limited control
_U, _UA, _UL = (SIGNAL_ROWS.index(r) for r in ("u", "u_applied", "u_limited"))

#: Status code (index into STATUS_NAMES) of every Reason code.
_REASON_STATUS = np.array([r.status_code for r in Reason], dtype=np.int8)


#: A group's packed inputs (see :class:`hosmc.simulator.LoopInputs`), one field per row of
#: :data:`hosmc.loop_table.INPUTS`: a 2-D array (one row per run, padded) or a 1-D array (a scalar per run)
#: for a per-run input, the value itself for one the group shares; then the runs' metric parameters.
_Group = namedtuple("_Group", [*(r.name for r in INPUTS), "MIP", "MFP"])  # noqa: PYI024 - from the table

# the LoopInputs of run i of a group g, generated from the table (compiled inline into the batch body)
_RUN_INPUTS_SRC = inputs_source(
    "run_inputs", ("g", "i"), {r.name: f"g.{r.name}" if r.batch == GROUP else f"g.{r.name}[i]" for r in INPUTS}
)
_ns: dict[str, Any] = {"LoopInputs": LoopInputs}
exec(compile(_RUN_INPUTS_SRC, __file__, "exec"), _ns)  # noqa: S102 - generated from the table's names only
_run_inputs = njit(_ns["run_inputs"], inline="always", cache=False)


def max_workers() -> int:
    """The number of threads a batch can use (numba's thread pool size, by default the core count)."""
    return int(numba.config.NUMBA_NUM_THREADS) if _jit.JIT_ENABLED else 1


# -- the compiled kernels ------------------------------------------------------------------------


def _batch_body(F, G, valid, ctrl, g, keep, TR, TREF, TINFO, TFIN, WT, WE, WORK, out_status, out_nrec, out_f, out_m):
    """Simulate runs ``0 .. len(g.MIP)-1`` of a packed group ``g`` (:class:`_Group`) in parallel; one row of
    outputs per run (``out_status`` holds the kernel's :class:`hosmc.results.Reason` codes).

    ``TR`` (slots x ``len(SIGNAL_ROWS)`` x n: one row per :data:`hosmc.simulator.SIGNAL_ROWS`), ``TREF``
    (slots x n x 3) and ``TINFO`` (slots x n x n_info) are the traces: one slot per thread (``keep`` False)
    or per run (``keep`` True); ``TFIN`` (runs x 2) the final states.
    ``WT, WE`` (threads x n) are the time and error rows, ``WORK`` (threads x L) the metrics' scratch;
    ``g.MIP, g.MFP`` the runs' metric parameters (:func:`hosmc.metrics.metric_params`).
    """
    N = g.MIP.shape[0]
    Ts = g.Ts
    for i in prange(N):
        tid = np.int64(_THREAD_ID())
        s = np.int64(i) if keep else tid
        tr = TR[s]
        inp = _run_inputs(g, i)
        reason, m, t_end = _LOOP(F, G, valid, ctrl, inp, LoopTraces(tr, TREF[s], TINFO[s], TFIN[i]))
        out_status[i] = reason
        out_nrec[i] = m
        out_f[i, _TFAIL] = t_end
        out_f[i, _XEND] = TFIN[i, 0]
        out_f[i, _XDEND] = TFIN[i, 1]
        t = WT[tid]
        e = WE[tid]
        x = tr[0]
        ref = TREF[s]
        t0 = g.t0[i]
        for k in range(m):
            t[k] = t0 + k * Ts  # the time grid of run_setup: t0 + arange(m) * Ts
            e[k] = x[k] - ref[k, 0]
        metrics_row(t, e, tr[_U], tr[_UA], tr[_UL], m, g.MIP[i], g.MFP[i], WORK[tid], out_m[i])


# Builds of one body. The parallel ones use several threads; the serial ones serve workers=1, so that a
# caller that is itself multi-threaded (a Dask worker) never enters numba's thread pool twice.
# First-class builds: ``_LOOP`` is the disk-cached loop and F, G, valid, ctrl are numba first-class
# functions, so one kernel, compiled once and cached on disk, serves every plant and controller.
# Specialised builds: the loop that inlines the plant's and controller's jitted functions. They are inlined
# (numba IR) into the entry points of the modules generated by hosmc.specialize_cache, which pass those
# functions as globals and are cached on disk (a function value passed as an argument is a dynamic global
# to numba, which cannot cache it); there the parallel entry point is compiled with ``parallel=True``.
# Each build is its own copy of the code object, under its own name: numba's disk cache is keyed by the
# function's name and line, not by the parallel flag, so two builds of one function would overwrite each
# other's cache entries. The specialised copies bind ``_LOOP`` to the inlinable loop.


@njit
def _thread_zero() -> int:
    return 0


def _build(name: str, loop: Any, *, threads: bool = False, **flags: Any) -> Any:
    # a serial build has one thread, slot 0; numba.get_thread_id compiled into a serial function that is
    # then loaded from the disk cache crashes (it is meant for parallel regions), so it is not used there
    tid = numba.get_thread_id if threads or flags.get("parallel") else _thread_zero
    fn = types.FunctionType(_batch_body.__code__, {**globals(), "_LOOP": loop, "_THREAD_ID": tid}, name)
    fn.__qualname__ = name
    fn.__doc__ = _batch_body.__doc__
    return _jit.njit(fn, nogil=True, **flags)


_LOOP = closed_loop
_THREAD_ID = numba.get_thread_id
_batch_parallel_fc = _build("_batch_parallel_fc", closed_loop, parallel=True)
_batch_serial_fc = _build("_batch_serial_fc", closed_loop)
_batch_parallel = _build("_batch_parallel", closed_loop_specialized, threads=True, cache=False, inline="always")
_batch_serial = _build("_batch_serial", closed_loop_specialized, cache=False, inline="always")


# -- results ------------------------------------------------------------------------------------


@dataclass
class BatchResult:
    """One row per run, in the order of the setups given to :func:`run_batch`.

    Attributes
    ----------
    status : ndarray of int8, shape (N,)
        Status code: index into :data:`hosmc.results.STATUS_NAMES` (0 ok, 1 diverged, 2 left_valid_region,
        3 user_error), i.e. of the members of :class:`hosmc.results.Status` in order.
    reason : ndarray of int8, shape (N,)
        Why each run ended, a :class:`hosmc.results.Reason` code (:attr:`fail_reason` in words).
    t_fail : ndarray of float64
        Time [s] at which a failed run stopped; NaN for ``ok`` runs.
    n_samples : ndarray of int64
        Samples recorded (``n_steps + 1`` for a complete run).
    final_x, final_x_dot : ndarray of float64
        State at the end of the run (or where it stopped).
    metrics : dict of str to ndarray of float64
        Every metric of :attr:`hosmc.metrics.MetricSpec.NAMES` (``hf_share`` NaN when skipped).
    traces : list of SimResult or None
        The full traces of every run (``keep_traces=True``), laid out as :func:`hosmc.simulator.run_setup`
        returns them (``wall_time_s`` is NaN: runs are not timed one by one).
    wall_time_s : float
        Wall time of the whole batch [s], packing and metrics included.
    workers : int
        Threads used.
    """

    status: np.ndarray
    reason: np.ndarray
    t_fail: np.ndarray
    n_samples: np.ndarray
    final_x: np.ndarray
    final_x_dot: np.ndarray
    metrics: dict[str, np.ndarray]
    traces: list[SimResult] | None = None
    wall_time_s: float = math.nan
    workers: int = 1
    extra: dict[str, Any] = field(default_factory=dict)
    #: plant name of each run (for :attr:`fail_reason`)
    plants: list[str] = field(default_factory=list)
    #: controller name of each run (for :attr:`fail_reason`)
    controllers: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.status)

    @property
    def status_name(self) -> np.ndarray:
        """Statuses as :class:`hosmc.results.Status` members (equal to ``"ok"``, ``"diverged"`` ...), an
        object array."""
        return np.array(list(Status), dtype=object)[self.status]

    @property
    def fail_reason(self) -> list[str]:
        """Why each run ended, in the words of :attr:`hosmc.results.SimResult.fail_reason` ("" for ok)."""
        names = self.controllers or [""] * len(self.plants)
        return [
            Reason(int(r)).describe(self.plants[i], controller=names[i]) for i, r in enumerate(self.reason.tolist())
        ]

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask of the runs that reached their horizon."""
        return self.status == 0

    def columns(self) -> dict[str, np.ndarray]:
        """The per-run table: ``status``, ``status_code``, ``t_fail``, then every metric (a batch of a plant with
        several axes: the norm row's, then each channel's, :func:`hosmc.vector_batch.channel_metric_names`)."""
        out: dict[str, np.ndarray] = {
            "status": self.status_name,
            "status_code": self.status,
            "t_fail": self.t_fail,
        }
        out.update({k: self.metrics[k] for k in MetricSpec.NAMES})
        out.update({k: v for k, v in self.metrics.items() if k not in out})
        return out

    def row(self, i: int) -> dict[str, Any]:
        """One run as plain Python values."""
        return {k: (v[i].item() if isinstance(v[i], np.generic) else v[i]) for k, v in self.columns().items()}


# -- packing ------------------------------------------------------------------------------------


def _pad_rows(rows: list[np.ndarray], dtype: Any = np.float64, *, written: bool = False) -> np.ndarray:
    """Stack 1-D arrays into a C-contiguous 2-D array, zero-padded to the longest (kernels read counts).

    ``written``: rows the kernel updates at every step (controller and noise states). Their rows are then
    padded by at least one 64-byte cache line, so that two threads simulating neighbouring runs never
    write into the same line (false sharing would serialise them).
    """
    width = max((len(r) for r in rows), default=0)
    width = max(width, 1)
    if written:
        width = (width + 8 + 7) // 8 * 8
    out = np.zeros((len(rows), width), dtype=dtype)
    for i, r in enumerate(rows):
        out[i, : len(r)] = r
    return out


def _metric_params(setup: LoopSetup, spec: MetricSpec, hf: bool, cache: dict[Any, Any]) -> MetricParams:
    """:func:`hosmc.metrics.metric_params` of one run, once per distinct grid and spec."""
    key = (setup.t0, setup.Ts, setup.n_steps, spec, hf)
    hit = cache.get(key)
    if hit is None:
        hit = cache[key] = metric_params(spec, setup.t0, setup.Ts, setup.n_steps, hf_share=hf)
    return hit


def _arrays(s: LoopSetup, memo: dict[Any, Any]) -> dict[str, np.ndarray]:
    """``LoopSetup.arrays()``, packing each plant, controller, signal, actuator and sensor object once.

    Runs of a study share these objects (a sample's plant and disturbances serve every controller);
    packing is pure, so a packed array can be reused for the same object (the setups keep them alive).
    """
    out = {}
    for r in INPUTS:
        if r.param:
            obj = getattr(s, r.source)
            key = (id(obj), r.name)
            hit = memo.get(key)
            if hit is None:
                hit = memo[key] = r.pack(obj)
            out[r.name] = hit
    return out


def _group_key(s: LoopSetup) -> tuple[Any, ...]:
    """Runs with equal keys are simulated together: one plant model, one controller type and the values
    every run of a group shares (the table's :data:`~hosmc.loop_table.GROUP` inputs: Ts, horizon, n_sub)."""
    p = s.plant
    shared = tuple(getattr(s, r.source) for r in INPUTS if r.batch == GROUP)
    return (p.F, p.G, p.valid, type(p.params), type(s.controller), *shared)


def _pack_group(setups: list[LoopSetup], idx: list[int], arrays: list[dict[str, np.ndarray]]) -> dict[str, Any]:
    """The group's inputs by the table: padded rows of every per-run array, a column of every per-run scalar,
    the shared values of the first run."""
    first = setups[idx[0]]
    out: dict[str, Any] = {}
    for r in INPUTS:
        if r.batch == GROUP:
            out[r.name] = r.dtype(getattr(first, r.source))
        elif not r.is_array:
            out[r.name] = np.array([r.pack(getattr(setups[i], r.source)) for i in idx], dtype=np.dtype(r.dtype))
        else:
            if r.param:
                rows = [a[r.name] if r.load is None else r.load(a[r.name]) for a in arrays]
            else:
                rows = [r.pack(getattr(setups[i], r.source)) for i in idx]
            out[r.name] = _pad_rows(rows, r.dtype, written=r.written)
    return out


# -- the engine ---------------------------------------------------------------------------------


def _resolve_workers(workers: int | None) -> int:
    cap = max_workers()
    if workers is None:
        return cap
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise ValueError(f"batch parameter 'workers' must be an integer >= 1, got {workers!r}")
    if workers > cap:
        raise ValueError(
            f"batch parameter 'workers' = {workers} exceeds numba's thread pool ({cap}); set NUMBA_NUM_THREADS"
        )
    return int(workers)


def run_batch(
    setups: Sequence[LoopSetup],
    *,
    metrics: MetricSpec | Sequence[MetricSpec] | None = None,
    workers: int | None = None,
    keep_traces: bool = False,
    specialize: bool = DEFAULT_SPECIALIZE,
    hf_share: bool = True,
) -> BatchResult:
    """Simulate many prepared runs in one compiled multi-core call per group; one row of metrics each.

    Parameters
    ----------
    setups : sequence of LoopSetup
        Prepared runs (:func:`hosmc.simulator.prepare`, :meth:`hosmc.scenario.Scenario.setup`). They may
        differ in every parameter; runs sharing plant model, controller type, ``Ts``, horizon and ``n_sub``
        are simulated together.
    metrics : MetricSpec or sequence of MetricSpec, optional
        Metric windows and tolerances, one for all runs or one per run. Default ``MetricSpec()``.
    workers : int, optional
        Threads (default: all of numba's thread pool, i.e. every core). ``1`` runs a serial build of the
        same kernel, which is safe to call from several threads at once.
    keep_traces : bool, optional
        Also return every run's full traces (memory then grows with runs x steps). Default False.
    specialize : bool, optional
        True (default, :data:`hosmc.simulator.DEFAULT_SPECIALIZE`): the loop specialised to each group's plant
        and controller, compiled once per plant, controller and version of the code and loaded from disk
        afterwards (:mod:`hosmc.specialize_cache`), or the first-class loop where a specialisation cannot be
        cached (a plant function of an interactive session, a lambda). False: the first-class loop, compiled
        once for all plants and controllers and cached on disk. Results are identical. The same for plants
        with several axes (:func:`hosmc.vector_batch.run_vector_batch`).
    hf_share : bool, optional
        Compute the FFT-based high-frequency share (default True); False reports NaN and saves its cost.

    Returns
    -------
    BatchResult
        Status, failure time, final state and every metric per run, in input order.

    Notes
    -----
    A run alone (:func:`~hosmc.simulator.run_setup` then :func:`~hosmc.metrics.evaluate`) and the same run
    in a batch give bit-identical traces and metrics, whatever ``workers`` and however runs are grouped.
    """
    wall0 = time.perf_counter()
    setups = list(setups)
    if setups and isinstance(setups[0], VectorSetup):  # a plant with several axes: hosmc.vector_batch
        return BatchResult(**run_vector_batch(
            setups, metrics=metrics, workers=_resolve_workers(workers), keep_traces=keep_traces, hf_share=hf_share,
            specialize=specialize,
        ))  # fmt: skip
    for i, s in enumerate(setups):
        if not isinstance(s, LoopSetup):
            raise TypeError(f"batch: setups[{i}] must be a LoopSetup, got {type(s).__name__}")
    N = len(setups)
    if metrics is None:
        specs: list[MetricSpec] = [MetricSpec()] * N
    elif isinstance(metrics, MetricSpec):
        specs = [metrics] * N
    else:
        specs = list(metrics)
        if len(specs) != N or not all(isinstance(m, MetricSpec) for m in specs):
            raise ValueError(f"batch parameter 'metrics' must be one MetricSpec or {N} of them")
    nw = _resolve_workers(workers)

    status = np.zeros(N, dtype=np.int8)
    reason = np.zeros(N, dtype=np.int8)
    nrec = np.zeros(N, dtype=np.int64)
    fout = np.full((N, 3), np.nan)
    mout = {k: np.full(N, np.nan) for k in MetricSpec.NAMES}
    traces: list[SimResult | None] | None = [None] * N if keep_traces else None

    groups: dict[tuple[Any, ...], list[int]] = {}
    for i, s in enumerate(setups):
        groups.setdefault(_group_key(s), []).append(i)
    prev = numba.get_num_threads() if (_jit.JIT_ENABLED and nw > 1) else None
    try:
        if prev is not None:
            numba.set_num_threads(nw)
        for idx in groups.values():
            _run_group(
                setups, specs, idx, nw, keep_traces, specialize, hf_share, status, reason, nrec, fout, mout, traces
            )
    finally:
        if prev is not None:
            numba.set_num_threads(prev)
    return BatchResult(
        status=status,
        reason=reason,
        t_fail=np.where(status == 0, np.nan, fout[:, _TFAIL]),
        n_samples=nrec,
        final_x=fout[:, _XEND].copy(),
        final_x_dot=fout[:, _XDEND].copy(),
        metrics=mout,
        traces=traces,  # type: ignore[arg-type]
        wall_time_s=time.perf_counter() - wall0,
        workers=nw,
        plants=[s.plant.name for s in setups],
        controllers=[s.controller.NAME for s in setups],
    )


def _run_group(
    setups: list[LoopSetup], specs: list[MetricSpec], idx: list[int], nw: int, keep: bool, specialize: bool,
    hf: bool,
    status: np.ndarray, reason: np.ndarray, nrec: np.ndarray, fout: np.ndarray, mout: dict[str, np.ndarray],
    traces: list[SimResult | None] | None,
) -> None:  # fmt: skip
    """Pack one group (same plant model, controller type, Ts, horizon, n_sub) and simulate it in one compiled call."""
    first = setups[idx[0]]
    spec = specialized(first) if specialize else None
    if spec is None:
        _, F, G, valid, ctrl = loop_functions(first, False)
    n = first.n_steps + 1
    n_info = len(first.controller.INFO_NAMES)
    cache: dict[Any, Any] = {}
    memo: dict[Any, Any] = {}
    arrays = [_arrays(setups[i], memo) for i in idx]
    params = [_metric_params(setups[i], specs[i], hf, cache) for i in idx]
    MIP = np.array([p.ip for p in params], dtype=np.int64)
    MFP = np.array([p.fp for p in params], dtype=np.float64)
    packed = _pack_group(setups, idx, arrays)
    # the plant wrappers' error counters are the last slots of each row: rows of one group have one width
    PT, PN = packed["p_true"], packed["p_nom"]
    assert PT.shape[1] == len(arrays[0]["p_true"]) + N_ERROR_SLOTS and PN.shape[1] == PT.shape[1]
    group = _Group(**packed, MIP=MIP, MFP=MFP)
    if spec is not None:
        kern = spec.batch_parallel if nw > 1 else spec.batch_serial
    else:
        kern = _batch_parallel_fc if nw > 1 else _batch_serial_fc
    n_runs = len(idx)
    # the whole group is one compiled call: per-thread buffers bound the memory whatever the number of runs
    # (with keep, the traces of every run are kept, as the caller asked)
    if keep:
        TR = np.full((n_runs, len(SIGNAL_ROWS), n), np.nan)
        TREF = np.full((n_runs, n, 3), np.nan)
        TINFO = np.full((n_runs, n, n_info), np.nan)
    else:
        TR = np.empty((nw, len(SIGNAL_ROWS), n))
        TREF = np.empty((nw, n, 3))
        TINFO = np.empty((nw, n, n_info))
    WT, WE = (np.empty((nw, n)) for _ in range(2))
    WORK = np.empty((nw, max(p.n_work for p in params)))  # the metrics' scratch (the FFT's input)
    st = np.empty(n_runs, dtype=np.int64)
    nr = np.empty(n_runs, dtype=np.int64)
    fo = np.empty((n_runs, 3))
    mo = np.empty((n_runs, len(KERNEL_METRICS)))
    TFIN = np.full((n_runs, 2), np.nan)
    sched = numba.parallel_chunksize(1) if (_jit.JIT_ENABLED and nw > 1) else contextlib.nullcontext()
    # chunks of one run handed out dynamically: runs that stop early do not leave a thread idle; the kernel
    # advances the group's own (freshly packed) controller, noise, estimator and actuator states in place
    with sched, warnings.catch_warnings(), _jit.capture_cfunc_errors():
        # numba notes at compile time that first-class functions are "experimental": nothing to act on
        warnings.simplefilter("ignore", NumbaExperimentalFeatureWarning)
        if spec is None:
            kern(F, G, valid, ctrl, group, keep, TR, TREF, TINFO, TFIN, WT, WE, WORK, st, nr, fo, mo)
        else:
            try:
                kern(group, keep, TR, TREF, TINFO, TFIN, WT, WE, WORK, st, nr, fo, mo)
            except Exception:
                # a controller step raised out of the specialised loop (hosmc.simulator.run_setup): the
                # first-class loop gives the same results and stops that run as user_error
                _run_group(setups, specs, idx, nw, keep, False, hf, status, reason, nrec, fout, mout, traces)
                return
    status[idx] = _REASON_STATUS[st]
    reason[idx] = st
    nrec[idx] = nr
    fout[idx] = fo
    for j, name in enumerate(KERNEL_METRICS):
        mout[name][idx] = mo[:, j]
    if keep:
        for j, i in enumerate(idx):
            tr = LoopTraces(TR[j], TREF[j], TINFO[j], TFIN[j])
            traces[i] = result_of(setups[i], tr, int(st[j]), int(nr[j]), float(fo[j, _TFAIL]), group.cstate[j])  # type: ignore[index]
