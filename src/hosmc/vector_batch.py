"""Many runs of a plant with several axes in one compiled multi-core call (:func:`hosmc.batch.run_batch`).

The batch runs the loop of :mod:`hosmc.vector_loop` itself, once per run, in parallel over runs, and the one
metric kernel of :mod:`hosmc.metrics` (:func:`~hosmc.metrics.metrics_row`) on every channel and on the
error norm. A run alone and the same run in a batch give the same bits.

Metrics of a vector run, per run: ``NAME.LABEL`` for each metric of :attr:`hosmc.metrics.MetricSpec.NAMES`
and each axis label (channel ``i``: its error ``e_i`` and its input ``u_i``; the plant is fully actuated) and
``NAME`` for the norm row, :func:`hosmc.metrics.evaluate_channels`' row :data:`hosmc.metrics.NORM_ROW`: the
error metrics of ``|e|_2``, the effort and peaks of ``|u|_2``, NaN for :data:`hosmc.metrics.NORM_ROW_NAN`.
"""

from __future__ import annotations

import contextlib
import math
import time
import types
import warnings
from collections.abc import Sequence
from typing import Any

import numba
import numpy as np
from numba import prange
from numba.core.errors import NumbaExperimentalFeatureWarning

from . import _jit
from .controllers import kernel_of
from .loop_rules import DEFAULT_SPECIALIZE
from .metrics import NORM_ROW_NAN, MetricSpec, channel_input, metric_params, metrics_row
from .results import Reason, SimResult
from .vector_loop import (
    SIG_M_ROWS,
    SIG_N_ROWS,
    VectorInputs,
    VectorSetup,
    VectorTraces,
    _first_class,
    law_kind,
    specialized,
    vector_inputs,
    vector_loop,
    vector_loop_specialized,
    vector_result,
)  # fmt: skip

__all__ = ["run_vector_batch", "channel_metric_names"]

_Q = SIG_N_ROWS.index("q")
_U, _UA, _UL = (SIG_M_ROWS.index(r) for r in ("u", "u_applied", "u_limited"))
_PAD = 8  # 64 bytes after each run's written rows: threads on neighbouring runs never share a cache line
_NM = len(MetricSpec.NAMES)
_REASON_STATUS = np.array([r.status_code for r in Reason], dtype=np.int8)


def channel_metric_names(labels: Sequence[str]) -> list[str]:
    """The metric columns of a vector batch: ``NAME.LABEL`` per channel, then ``NAME`` (the norm row)."""
    return [f"{k}.{lab}" for lab in labels for k in MetricSpec.NAMES] + list(MetricSpec.NAMES)


def _body(dyn, valid, ctrl, args):  # noqa: ANN001, ANN202 - numba types
    """Runs ``0 .. N-1`` in parallel; one row of outputs each (see :func:`run_vector_batch`). ``args`` is one
    tuple (a call of more than 30 arguments is one numba cannot inline into the generated entry points)."""
    (PT, PN, CP, CS, X0, FP, REF, RHO, DU, ACT, SENS, RNG, EST, ESTS, AM, WRK, Ts, n_steps, n_sub, MIP, MFP, keep, TN,
     TM, TREF, TINFO, TFIN, WT, WE, WU, WUA, WUL, WORK, st, nr, tf, mo) = args  # fmt: skip
    N = PT.shape[0]
    n = X0.shape[2]
    m = ACT.shape[1]
    nm = mo.shape[2]
    for i in prange(N):
        tid = np.int64(_THREAD_ID())
        s = np.int64(i) if keep else tid
        inp = VectorInputs(
            PT[i], PN[i], CP[i], CS[i], X0[i], FP[i, 0], Ts, n_steps, n_sub, FP[i, 1], REF[i], RHO[i], DU[i],
            ACT[i], SENS[i], RNG[i], EST[i], ESTS[i], AM[i], WRK[i],
        )  # fmt: skip
        tr = VectorTraces(TN[s], TM[s], TREF[s], TINFO[s], TFIN[i])
        reason, k, t_end = _LOOP(dyn, valid, ctrl, inp, tr)
        st[i] = reason
        nr[i] = k
        tf[i] = t_end
        t = WT[tid]
        e = WE[tid]
        u = WU[tid]
        ua = WUA[tid]
        ul = WUL[tid]
        t0 = FP[i, 0]
        for j in range(k):
            t[j] = t0 + j * Ts
        for c in range(n + 1):  # every channel, then the norm row
            ci = channel_input(c, n, m) if c < n else -1  # the input of channel c's row (-1: the norm)
            for j in range(k):
                if c < n:
                    e[j] = TN[s, _Q, j, c] - TREF[s, j, c, 0]
                if ci >= 0:
                    u[j] = TM[s, _U, j, ci]
                    ua[j] = TM[s, _UA, j, ci]
                    ul[j] = TM[s, _UL, j, ci]
                else:
                    if c == n:
                        a = 0.0
                        for r in range(n):
                            d = TN[s, _Q, j, r] - TREF[s, j, r, 0]
                            a += d * d
                        e[j] = math.sqrt(a)
                    b0 = 0.0
                    b1 = 0.0
                    b2 = 0.0
                    for r in range(m):
                        b0 += TM[s, _U, j, r] * TM[s, _U, j, r]
                        b1 += TM[s, _UA, j, r] * TM[s, _UA, j, r]
                        b2 += TM[s, _UL, j, r] * TM[s, _UL, j, r]
                    u[j] = math.sqrt(b0)
                    ua[j] = math.sqrt(b1)
                    ul[j] = math.sqrt(b2)
            row = mo[i, c]
            metrics_row(t, e, u, ua, ul, k, MIP[i], MFP[i], WORK[tid], row[:nm])


@_jit.njit
def _thread_zero() -> int:
    return 0


def _build(name: str, loop: Any, *, threads: bool = False, **flags: Any) -> Any:
    # each build its own code object and name: numba's disk cache is keyed by name and line (hosmc.batch); a
    # serial build reads thread slot 0 (numba.get_thread_id is meant for parallel regions)
    tid = numba.get_thread_id if threads or flags.get("parallel") else _thread_zero
    fn = types.FunctionType(_body.__code__, {**globals(), "_LOOP": loop, "_THREAD_ID": tid}, name)
    fn.__qualname__ = name
    return _jit.njit(fn, nogil=True, **flags)


def batch_kernels_with_loop(loop: Any, specialized_loop: Any, prefix: str) -> tuple[Any, Any, Any, Any]:
    """The batch kernels of this module around another loop of the vector loop's signature
    (:mod:`hosmc.joint_batch`, :mod:`hosmc.underactuated_loop`): the body rebound, not copied, so every run is
    packed, run and measured as here; ``prefix`` names the kernels (numba's cache keys).

    Returns the parallel and serial kernels around the first-class ``loop`` (compiled once, cached on disk),
    then those around ``specialized_loop``, inlined (numba IR) into the entry points of the modules generated
    by :mod:`hosmc.specialize_cache`, which pass the plant's and the law's functions as globals and are cached
    on disk (there the parallel entry point is compiled with ``parallel=True``)."""
    return (
        _build(f"{prefix}_parallel", loop, parallel=True), _build(f"{prefix}_serial", loop),
        _build(f"{prefix}_parallel_sp", specialized_loop, threads=True, cache=False, inline="always"),
        _build(f"{prefix}_serial_sp", specialized_loop, cache=False, inline="always"),
    )  # fmt: skip


_LOOP = vector_loop
_THREAD_ID = numba.get_thread_id
_batch_parallel, _batch_serial, batch_parallel_specialized, batch_serial_specialized = batch_kernels_with_loop(
    vector_loop, vector_loop_specialized, "_vector_batch"
)
#: First-class batch kernels of laws that are not per channel, by kind: ``"multivariable"`` is filled by
#: :mod:`hosmc.joint_batch`, ``"underactuated"`` by :mod:`hosmc.underactuated_loop`, which rebuild this module's
#: kernels around their loops (they import this module).
BATCH_KERNELS: dict[str, Any] = {}


def _stack(blocks: list[np.ndarray], written: bool = False, dtype: Any = np.float64) -> np.ndarray:
    """Per-run 2-D blocks (rows x width, widths may differ) as one runs x rows x width array, zero-padded
    (which the kernels read the same); ``written`` rows get :data:`_PAD` more entries."""
    rows = max(b.shape[0] for b in blocks)
    width = max(b.shape[1] for b in blocks) + (_PAD if written else 0)
    out = np.zeros((len(blocks), rows, width), dtype=dtype)
    for i, b in enumerate(blocks):
        out[i, : b.shape[0], : b.shape[1]] = b
    return out


def _model_key(plant: Any) -> Any:
    """What a batch's runs must share of their plant: its functions (not its kernels: the specialised path never
    compiles them in this process); for an object with the vector loop's interface that is not a
    :class:`~hosmc.vector_plant.VectorPlant`, its compiled kernels themselves."""
    key = getattr(plant, "_kernel_key", None)
    if key is not None:
        return key()
    return type(plant), plant.kernels.dynamics, plant.kernels.valid


def run_vector_batch(
    setups: Sequence[VectorSetup], *, metrics: MetricSpec | Sequence[MetricSpec] | None = None,
    workers: int, keep_traces: bool = False, hf_share: bool = True, specialize: bool = DEFAULT_SPECIALIZE,
) -> dict[str, Any]:  # fmt: skip
    """Simulate runs of one plant with several axes (same plant functions, law class, ``Ts``, horizon and
    ``n_sub``) in one compiled call; called by :func:`hosmc.batch.run_batch`, whose parameters these are.
    ``specialize``: the batch kernels of the disk-cached specialised loop (:func:`hosmc.vector_loop.specialized`)
    where there is one, else those of the first-class loop; the same bits.

    Returns the fields of a :class:`hosmc.batch.BatchResult` (which ``run_batch`` builds): ``final_x``,
    ``final_x_dot`` are runs x n, ``metrics`` has the columns of :func:`channel_metric_names`.
    """
    wall0 = time.perf_counter()
    setups = list(setups)
    first = setups[0]
    plant = first.plant
    key = (_model_key(plant), type(first.laws[0]), first.Ts, first.n_steps, first.n_sub, plant.n, plant.m)
    for j, s in enumerate(setups):
        if (_model_key(s.plant), type(s.laws[0]), s.Ts, s.n_steps, s.n_sub, s.plant.n, s.plant.m) != key:
            raise ValueError(
                f"batch: setups[{j}] differs from setups[0] in its plant model, law class, Ts, horizon or n_sub "
                "(a batch of plants with several axes runs one group)"
            )
    N = len(setups)
    specs = [metrics or MetricSpec()] * N if metrics is None or isinstance(metrics, MetricSpec) else list(metrics)
    if len(specs) != N or not all(isinstance(m, MetricSpec) for m in specs):
        raise ValueError(f"batch parameter 'metrics' must be one MetricSpec or {N} of them")
    n, m, n_steps = plant.n, plant.m, first.n_steps
    cls = type(first.laws[0])
    n_info = len(cls.INFO_NAMES)
    params = [metric_params(sp, s.t0, s.Ts, s.n_steps, hf_share=hf_share) for sp, s in zip(specs, setups, strict=True)]
    MIP = np.array([p.ip for p in params], dtype=np.int64)
    MFP = np.array([p.fp for p in params], dtype=np.float64)
    # every run packed by the one packer of the loop (vector_inputs), then stacked run by run
    inps = [vector_inputs(s) for s in setups]

    def stack(name: str, written: bool = False) -> np.ndarray:
        blocks = [getattr(x, name) for x in inps]
        if blocks[0].ndim == 1:
            return _stack([b[None, :] for b in blocks], written, blocks[0].dtype)[:, 0]
        return _stack(blocks, written, blocks[0].dtype)

    PT, PN, X0, REF, RHO, DU, ACT, SENS, EST = (
        stack(k) for k in ("p_true", "p_nom", "x0", "ref", "rho", "du", "act", "sens", "est")
    )
    CP = stack("cp")  # its error counter is the entry after the fields: no padding
    CS, RNG, ESTS, AM, WRK = (stack(k, True) for k in ("cstate", "rng", "est_state", "act_mem", "work"))
    FP = np.array([(s.t0, s.blowup) for s in setups], dtype=np.float64)
    nw = workers
    k_all = n_steps + 1
    slots = N if keep_traces else nw
    TN = np.full((slots, len(SIG_N_ROWS), k_all, n), np.nan)
    TM = np.full((slots, len(SIG_M_ROWS), k_all, m), np.nan)
    TREF = np.full((slots, k_all, n, 3), np.nan)
    TINFO = np.full((slots, k_all, n, n_info), np.nan)
    TFIN = np.full((N, 2, n), np.nan)
    WT, WE, WU, WUA, WUL = (np.empty((nw, k_all)) for _ in range(5))
    WORK = np.empty((nw, max(p.n_work for p in params)))
    st = np.empty(N, dtype=np.int64)
    nr = np.empty(N, dtype=np.int64)
    tf = np.empty(N)
    mo = np.full((N, n + 1, _NM + _PAD), np.nan)
    kind = law_kind(cls)
    if kind == "multivariable":  # its joint gains one number for every channel (hosmc.joint_batch)
        for s in setups:
            cls.check_channels(s.laws)
    spec = specialized(first) if specialize else None
    if spec is not None:
        kern, fns = (spec.batch_parallel if nw > 1 else spec.batch_serial), ()
    else:
        if kind != "channels":  # the joint loop or the underactuated law's control stage in each run
            par, ser, ctrl = BATCH_KERNELS[kind](setups)
        else:
            par, ser, ctrl = _batch_parallel, _batch_serial, kernel_of(cls)
        kern, fns = (par if nw > 1 else ser), (*_first_class(plant.kernels), ctrl)
    sched = numba.parallel_chunksize(1) if (_jit.JIT_ENABLED and nw > 1) else contextlib.nullcontext()
    prev = numba.get_num_threads() if (_jit.JIT_ENABLED and nw > 1) else None
    try:
        if prev is not None:
            numba.set_num_threads(nw)
        with sched, warnings.catch_warnings(), _jit.capture_cfunc_errors():
            warnings.simplefilter("ignore", NumbaExperimentalFeatureWarning)
            kern(*fns, (PT, PN, CP, CS, X0, FP, REF, RHO, DU, ACT, SENS, RNG, EST, ESTS, AM, WRK, float(first.Ts),
                        int(n_steps), int(first.n_sub), MIP, MFP, keep_traces, TN, TM, TREF, TINFO, TFIN, WT, WE, WU,
                        WUA, WUL, WORK, st, nr, tf, mo))  # fmt: skip
    except Exception:
        if spec is None:
            raise
        # a law or a plant function raised out of the specialised loop (hosmc.vector_loop.run_vector): the
        # first-class loop gives the same results and stops that run as user_error
        return run_vector_batch(setups, metrics=metrics, workers=workers, keep_traces=keep_traces, hf_share=hf_share,
                                specialize=False)  # fmt: skip
    finally:
        if prev is not None:
            numba.set_num_threads(prev)
    status = _REASON_STATUS[st]
    mout: dict[str, np.ndarray] = {}
    for c, lab in enumerate(plant.labels):
        on_norm = channel_input(c, n, m) < 0  # the row's input is |u|_2: the norm row's rule for its NaN metrics
        for j, name in enumerate(MetricSpec.NAMES):
            mout[f"{name}.{lab}"] = np.full(N, np.nan) if on_norm and name in NORM_ROW_NAN else mo[:, c, j].copy()
    for j, name in enumerate(MetricSpec.NAMES):
        # the norm row: hosmc.metrics.evaluate_channels' rule (the chattering of |u|_2 is not the inputs')
        mout[name] = np.full(N, np.nan) if name in NORM_ROW_NAN else mo[:, n, j].copy()
    traces: list[SimResult] | None = None
    if keep_traces:
        traces = [
            vector_result(s, VectorTraces(TN[i], TM[i], TREF[i], TINFO[i], TFIN[i]), int(st[i]), int(nr[i]),
                          float(tf[i]), CS[i])  # fmt: skip
            for i, s in enumerate(setups)
        ]
    return dict(
        status=status, reason=st.astype(np.int8), t_fail=np.where(status == 0, np.nan, tf), n_samples=nr,
        final_x=TFIN[:, 0].copy(), final_x_dot=TFIN[:, 1].copy(), metrics=mout, traces=traces,
        wall_time_s=time.perf_counter() - wall0, workers=nw, plants=[s.plant.name for s in setups],
        controllers=[cls.NAME] * N,
    )  # fmt: skip

