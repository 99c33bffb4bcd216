"""Timing statistics of a real-time run: deadline misses, jitter, round-trip latency, packets, load.

Definitions (``d_k = d_0 + k Ts`` are the absolute deadlines of the plant's clock, :func:`time.perf_counter_ns`):

* **jitter** of sample ``k``: ``s_k - d_k``, how late the measurement of sample ``k`` left (``s_k`` is
  taken just before the send; the pacing never sends early, so it is ``>= 0``);
* **deadline miss** of sample ``k < N``: the plant had not finished sample ``k`` (control received, or the
  fallback taken, and the plant integrated over ``[t_k, t_{k+1}]``) by the next deadline ``d_{k+1}``, so
  the next measurement leaves late. The share is over the ``N`` integrated samples;
* **round-trip latency** of sample ``k``: from ``s_k`` to the receipt of the control of sample ``k``,
  over the samples whose control arrived before the timeout.

Percentiles are numpy's linear interpolation (``numpy.percentile``); an empty set gives NaN.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

__all__ = ["spread", "deadline_misses", "HilStats", "timing_stats", "load_average"]


def spread(values_s: Sequence[float] | np.ndarray) -> dict[str, float]:
    """``{"p50", "p99", "max", "n"}`` of ``values_s`` [s] (NaN for an empty input)."""
    v = np.asarray(values_s, dtype=np.float64)
    if v.size == 0:
        return {"p50": math.nan, "p99": math.nan, "max": math.nan, "n": 0}
    return {
        "p50": float(np.percentile(v, 50)),
        "p99": float(np.percentile(v, 99)),
        "max": float(v.max()),
        "n": int(v.size),
    }


def deadline_misses(deadlines_ns: np.ndarray, done_ns: np.ndarray) -> np.ndarray:
    """Boolean per integrated sample ``k`` (``k < N``): ``done_k > d_{k+1}`` (see the module docstring).

    Parameters
    ----------
    deadlines_ns : ndarray of int64, shape (N + 1,)
        ``d_0 .. d_N`` [ns].
    done_ns : ndarray of int64, shape (N,) or longer
        When sample ``k`` was finished [ns]; only the first ``N`` entries are read.
    """
    d = np.asarray(deadlines_ns, dtype=np.int64)
    n = len(d) - 1
    return np.asarray(done_ns, dtype=np.int64)[:n] > d[1:]


def load_average() -> tuple[float, float, float]:
    """``os.getloadavg()`` (1, 5, 15 min), or NaNs where the platform has none."""
    try:
        return tuple(float(v) for v in os.getloadavg())  # type: ignore[return-value]
    except (OSError, AttributeError):
        return (math.nan, math.nan, math.nan)


@dataclass(frozen=True)
class HilStats:
    """The statistics of one real-time run (times in seconds).

    Attributes
    ----------
    Ts : float
        Sample period [s].
    samples : int
        Measurements sent (``N + 1`` for a complete run).
    integrated : int
        Samples the plant integrated (``N`` for a complete run): the denominator of ``miss_share``.
    deadline_misses, miss_share : int, float
        Samples finished after the next deadline, and their share of ``integrated``.
    jitter : dict
        ``p50, p99, max, n`` of the lateness of the sample instants [s].
    latency : dict
        ``p50, p99, max, n`` of the round-trip latency [s].
    compute : dict
        ``p50, p99, max, n`` of the controller's compute time, as the controller reports it [s].
    plant : dict
        ``p50, p99, max, n`` of the plant side's own work per integrated sample, from the receipt of the
        control (or the timeout) to the end of the period's integration and recording [s].
    lost : int
        Samples whose control did not arrive before the timeout (the fallback was applied).
    late : int
        Controls that arrived after their sample's timeout (dropped).
    rejected : dict
        Datagrams dropped, by reason (:data:`hosmc.hil.protocol.REJECT_REASONS`, ``docs/hil.md`` says what each
        means): ``size``, ``checksum``, ``magic``, ``version``, ``kind``, ``unauthenticated`` (not this run's
        token), ``foreign`` (another session or sender), ``non_finite``, ``out_of_range``, ``out_of_order``.
    load_before, load_after : tuple of float
        ``os.getloadavg()`` at the start and at the end of the run.
    wall_s : float
        Wall time of the paced part of the run [s].
    fallback : str
        The fallback policy (``hold`` or ``zero``); ``timeout`` [s] after which it applies.
    """

    Ts: float
    samples: int
    integrated: int
    deadline_misses: int
    miss_share: float
    jitter: dict[str, float]
    latency: dict[str, float]
    compute: dict[str, float]
    plant: dict[str, float]
    lost: int
    late: int
    rejected: dict[str, int] = field(default_factory=dict)
    load_before: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    load_after: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    wall_s: float = math.nan
    fallback: str = "hold"
    timeout: float = math.nan

    def as_dict(self) -> dict[str, Any]:
        """Plain data (for JSON)."""
        return asdict(self)

    def lines(self) -> list[str]:
        """A short human-readable summary, one fact per line (microseconds for the times)."""

        def us(s: dict[str, float]) -> str:
            return f"p50 {s['p50'] * 1e6:.1f} us, p99 {s['p99'] * 1e6:.1f} us, max {s['max'] * 1e6:.1f} us"

        rej = ", ".join(f"{k} {v}" for k, v in self.rejected.items() if v) or "none"
        return [
            f"samples: {self.samples} at Ts = {self.Ts:g} s in {self.wall_s:.3f} s",
            f"deadline misses: {self.deadline_misses} of {self.integrated} ({100 * self.miss_share:.2f} %)",
            f"jitter of the sample instants: {us(self.jitter)}",
            f"round-trip latency: {us(self.latency)}",
            f"controller compute time: {us(self.compute)}",
            f"plant work per sample: {us(self.plant)}",
            f"packets: {self.lost} lost (fallback '{self.fallback}' after {self.timeout:g} s), {self.late} late, "
            f"rejected: {rej}",
            f"load average (1, 5, 15 min): before {self.load_before}, after {self.load_after}",
        ]


def timing_stats(
    *, Ts: float, deadlines_ns: np.ndarray, sent_ns: np.ndarray, done_ns: np.ndarray, rtt_ns: np.ndarray,
    compute_s: np.ndarray, lost: int, late: int, rejected: dict[str, int], load_before: tuple[float, float, float],
    load_after: tuple[float, float, float], fallback: str, timeout: float, work_ns: np.ndarray | None = None,
) -> HilStats:  # fmt: skip
    """The :class:`HilStats` of a run from its raw timestamps.

    ``deadlines_ns`` holds ``d_0 .. d_N`` of the samples sent (``n`` of them), ``sent_ns`` the ``n`` send
    instants, ``done_ns`` when each integrated sample was finished (``n - 1`` for a complete run, where the
    last sample is not integrated), ``rtt_ns`` the round trips of the controls received (NaN-free) and
    ``compute_s`` the controller's reported compute times, ``work_ns`` the plant side's own work per
    integrated sample (optional).
    """
    d = np.asarray(deadlines_ns, dtype=np.int64)
    s = np.asarray(sent_ns, dtype=np.int64)
    done = np.asarray(done_ns, dtype=np.int64)
    n_int = min(len(done), len(d) - 1)
    miss = deadline_misses(d[: n_int + 1], done) if n_int > 0 else np.zeros(0, dtype=bool)
    wall = (max(int(done[-1]) if len(done) else 0, int(s[-1]) if len(s) else 0) - int(d[0])) * 1e-9 if len(d) else 0.0
    return HilStats(
        Ts=float(Ts),
        samples=int(len(s)),
        integrated=int(n_int),
        deadline_misses=int(miss.sum()),
        miss_share=float(miss.mean()) if n_int else math.nan,
        jitter=spread((s - d[: len(s)]) * 1e-9),
        latency=spread(np.asarray(rtt_ns, dtype=np.float64) * 1e-9),
        compute=spread(compute_s),
        plant=spread(np.zeros(0) if work_ns is None else np.asarray(work_ns, dtype=np.float64) * 1e-9),
        lost=int(lost),
        late=int(late),
        rejected=dict(rejected),
        load_before=load_before,
        load_after=load_after,
        wall_s=float(wall),
        fallback=fallback,
        timeout=float(timeout),
    )
