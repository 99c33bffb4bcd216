"""Summaries of ``runs.parquet``: per-controller rows, grid levels, Markdown and CSV, plots."""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Hashable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..controllers import REGISTRY as CONTROLLERS
from ..metrics import NORM_ROW, MetricSpec
from ..results import atomic_write_text
from .spec import Study, _value_type

#: Metrics the summary reports (TV is the chattering: total variation over the chattering window).
SUMMARY_METRICS: tuple[str, ...] = ("IAE", "ISE", "TV")


def _batches(runs: Path, columns: Sequence[str]) -> Iterator[dict[str, np.ndarray]]:
    """The columns of ``runs.parquet``, a row group at a time (:data:`~hosmc.study.store.ROW_GROUP` runs, as
    :meth:`hosmc.study.store.ChunkStore.assemble` writes it): every summary reads the file this way, so its
    memory does not grow with the number of runs."""
    import pyarrow.parquet as pq

    with pq.ParquetFile(runs) as pf:
        # read_row_group, not iter_batches: the latter reads ahead and grows with the file
        for i in range(pf.num_row_groups):
            t = pf.read_row_group(i, columns=list(columns))
            yield {c: t.column(c).to_numpy(zero_copy_only=False) for c in columns}


#: A selection of values by group in one batch of columns: ``{group: finite values of the batch}``.
Select = Callable[[dict[str, np.ndarray]], dict[Hashable, np.ndarray]]
_SIGN = np.uint64(1 << 63)
_DIGIT = 8  # bits resolved per pass over the file: 8 passes, 256 counters per group and order statistic


def _ordered(x: np.ndarray) -> np.ndarray:
    """Unsigned integers that sort as the floats ``x`` do (the sign bit flipped, negatives complemented)."""
    u = np.ascontiguousarray(x, dtype=np.float64).view(np.uint64)
    return np.where(u >> np.uint64(63), ~u, u | _SIGN)


def _unordered(k: int) -> float:
    """The float whose :func:`_ordered` key is ``k``."""
    u = np.uint64(k)
    return float(np.array(u ^ _SIGN if u >> np.uint64(63) else ~u, dtype=np.uint64).view(np.float64))


def order_statistics(
    runs: Path, columns: Sequence[str], select: Select, ranks: Callable[[int], Sequence[int]]
) -> dict[Hashable, tuple[int, dict[int, float]]]:
    """Exact order statistics of groups of values of ``runs.parquet``, in memory independent of its length.

    ``select`` picks each group's finite values from a batch of ``columns``; ``ranks(n)`` are the 0-based
    ranks wanted in a group of ``n`` values. Each value's bits are found a digit at a time, most significant
    first, with one pass over the file per digit counting the values that share the digits found so far
    (a radix selection): the result is the element a full sort would put at that rank, bit for bit.

    Returns ``{group: (n, {rank: value})}`` for every group seen (``n`` may be 0).
    """
    passes = 64 // _DIGIT
    counts: dict[Hashable, int] = {}
    want: dict[tuple[Hashable, int], list[int]] = {}  # (group, rank) -> [key prefix found, rank left in it]
    for p in range(passes):
        shift = np.uint64(64 - _DIGIT * (p + 1))
        hist: dict[tuple[Hashable, int], np.ndarray] = {}
        need: dict[Hashable, set[int]] = {}
        for (g, _), (prefix, _) in want.items():
            need.setdefault(g, set()).add(prefix)
        for batch in _batches(runs, columns):
            for g, x in select(batch).items():
                if p == 0:
                    counts[g] = counts.get(g, 0) + len(x)
                    prefixes: set[int] = {0}
                else:
                    prefixes = need.get(g, set())
                    if not prefixes:
                        continue
                k = _ordered(x)
                digit = ((k >> shift) & np.uint64((1 << _DIGIT) - 1)).astype(np.intp)
                high = k >> np.uint64(64 - _DIGIT * p) if p else None
                for pre in prefixes:
                    d = digit if high is None else digit[high == np.uint64(pre)]
                    h = hist.setdefault((g, pre), np.zeros(1 << _DIGIT, dtype=np.int64))
                    h += np.bincount(d, minlength=1 << _DIGIT)
        if p == 0:
            want = {(g, r): [0, r] for g, n in counts.items() for r in set(ranks(n)) if 0 <= r < n}
        for (g, _), state in want.items():
            prefix, left = state
            c = np.cumsum(hist[(g, prefix)])
            d = int(np.searchsorted(c, left, side="right"))
            state[0] = (prefix << _DIGIT) | d
            state[1] = left - (int(c[d - 1]) if d else 0)
    out: dict[Hashable, tuple[int, dict[int, float]]] = {g: (n, {}) for g, n in counts.items()}
    for (g, r), (key, _) in want.items():
        out[g][1][r] = _unordered(key)
    return out


def _p90_ranks(n: int) -> tuple[int, int]:
    """The ranks numpy's linear 90th percentile interpolates between (``numpy.percentile``)."""
    v = (n - 1) * 0.9
    lo = math.floor(v)
    return (n - 1, n - 1) if v >= n - 1 else (lo, lo + 1)


def _stat_ranks(n: int) -> tuple[int, ...]:
    """Ranks of the median, the 90th percentile and the worst of ``n`` values."""
    return ((n - 1) // 2, n // 2, *_p90_ranks(n), n - 1) if n else ()


def _median_ranks(n: int) -> tuple[int, ...]:
    """Ranks of the median of ``n`` values (one or the two middle ones)."""
    return ((n - 1) // 2, n // 2) if n else ()


def _median_of(n: int, x: dict[int, float]) -> float:
    """The median of ``n`` values from their order statistics (as ``numpy.median``); NaN if none."""
    if n == 0:
        return math.nan
    return float(x[(n - 1) // 2] if n % 2 else (x[n // 2 - 1] + x[n // 2]) / 2.0)


def _stats_of(n: int, x: dict[int, float]) -> tuple[float, float, float]:
    """Median, 90th percentile (linear interpolation, as ``numpy.percentile``) and worst (max) of ``n``
    values from their order statistics ``x`` (:func:`order_statistics` of :func:`_stat_ranks`); NaN if none."""
    if n == 0:
        return math.nan, math.nan, math.nan
    med = _median_of(n, x)
    lo, hi = _p90_ranks(n)
    a, b = np.float64(x[lo]), np.float64(x[hi])
    t = np.float64((n - 1) * 0.9) - np.float64(math.floor((n - 1) * 0.9))
    # numpy's _lerp: from the nearer end, so that t = 0 and t = 1 give a and b exactly
    p90 = b - (b - a) * (1.0 - t) if t >= 0.5 else a + (b - a) * t
    return float(med), float(p90), float(x[n - 1])


def _label(name: str) -> str:
    cls = CONTROLLERS[name]
    return f"{cls.LABEL} (reconstruction)" if cls.RECONSTRUCTION else cls.LABEL


def summary_rows(study: Study, runs: Path) -> list[dict[str, Any]]:
    """Per controller: runs, stable share, settled share, and median / p90 / worst of IAE, ISE and TV.

    *Stable* = status ``ok`` (reached the horizon inside the valid region, finite). *Settled* = stable and
    ``|e|`` inside the scenario's settling band until the end (finite ``settling_time``). The metric
    statistics are over the stable runs: a run that fell has no meaningful IAE over the horizon.

    For a plant with several axes each controller has a row per channel (``channel`` = its label: that
    channel's settling time and metrics) and one for the norm row (``channel`` = ``e_norm``: the metrics
    of ``|e|_2``; TV is NaN there, see :data:`hosmc.metrics.NORM_ROW_NAN`).

    ``runs.parquet`` is read a row group at a time (exact statistics by :func:`order_statistics`), so the
    memory does not grow with the number of runs.
    """
    chans = _channels(study)
    ctrls = list(study.controllers)
    cols = ["controller", "status_code", *(_col(m, ch) for ch in chans for m in ("settling_time", *SUMMARY_METRICS))]
    nc = len(ctrls)
    n, stable = np.zeros(nc, dtype=np.int64), np.zeros(nc, dtype=np.int64)
    settled = {ch: np.zeros(nc, dtype=np.int64) for ch in chans}
    for d in _batches(runs, cols):
        ci, ok = _controller_index(d["controller"], ctrls), d["status_code"] == 0
        n += np.bincount(ci, minlength=nc)
        stable += np.bincount(ci[ok], minlength=nc)
        for ch in chans:
            settled[ch] += np.bincount(ci[ok & np.isfinite(d[_col("settling_time", ch)])], minlength=nc)

    def select(d: dict[str, np.ndarray]) -> dict[Hashable, np.ndarray]:
        ci, ok = _controller_index(d["controller"], ctrls), d["status_code"] == 0
        out: dict[Hashable, np.ndarray] = {}
        for i, c in enumerate(ctrls):
            sel = ok & (ci == i)
            for ch in chans:
                for m in SUMMARY_METRICS:
                    x = d[_col(m, ch)][sel]
                    out[(c, ch, m)] = x[np.isfinite(x)]
        return out

    stats = order_statistics(runs, cols, select, _stat_ranks)
    rows = []
    for i, c in enumerate(ctrls):
        for ch in chans:
            k = int(n[i])
            row: dict[str, Any] = {"controller": c, "label": _label(c)}
            if study.is_vector:
                row["channel"] = ch
            row |= {
                "runs": k,
                "stable": int(stable[i]),
                "stable_share": int(stable[i]) / k if k else math.nan,
                "settled_share": int(settled[ch][i]) / k if k else math.nan,
            }
            for m in SUMMARY_METRICS:
                med, p90, worst = _stats_of(*stats.get((c, ch, m), (0, {})))
                row[f"{m}_median"], row[f"{m}_p90"], row[f"{m}_worst"] = med, p90, worst
            rows.append(row)
    return rows


def _controller_index(names: np.ndarray, controllers: Sequence[str]) -> np.ndarray:
    """The index in ``controllers`` of each run's controller name (-1: none of them)."""
    ci = np.full(len(names), -1, dtype=np.intp)
    for i, c in enumerate(controllers):
        ci[names == c] = i
    return ci


def _channels(study: Study) -> tuple[str, ...]:
    """Rows of the summary of each controller: ``("",)`` for one axis; each channel, then the norm row."""
    return (*study.channels, NORM_ROW) if study.is_vector else ("",)


def _col(metric: str, channel: str) -> str:
    """The ``runs.parquet`` column of a metric of a channel (:attr:`Study.metric_columns`)."""
    return f"{metric}.{channel}" if channel and channel != NORM_ROW else metric


def level_rows(study: Study, runs: Path) -> list[dict[str, Any]]:
    """Grid studies, per grid entry, level and controller: stable and settled share, and the median IAE
    and TV of the stable runs (a level can keep every run stable and still degrade it). Read a row group at
    a time, as :func:`summary_rows`."""
    keys = [v.key for v in study.grid]
    ctrls = list(study.controllers)
    cols = ["controller", "status_code", "settling_time", "IAE", "TV", *keys]
    groups = [(v.key, li, level) for v in study.grid for li, level in enumerate(v.values)]  # type: ignore[arg-type]
    n = {g[:2]: np.zeros(len(ctrls), dtype=np.int64) for g in groups}
    stable = {g[:2]: np.zeros(len(ctrls), dtype=np.int64) for g in groups}
    settled = {g[:2]: np.zeros(len(ctrls), dtype=np.int64) for g in groups}
    for d in _batches(runs, cols):
        ci, ok = _controller_index(d["controller"], ctrls), d["status_code"] == 0
        fin = np.isfinite(d["settling_time"])
        for key, li, level in groups:
            at = d[key] == level
            n[(key, li)] += np.bincount(ci[at], minlength=len(ctrls))
            stable[(key, li)] += np.bincount(ci[at & ok], minlength=len(ctrls))
            settled[(key, li)] += np.bincount(ci[at & ok & fin], minlength=len(ctrls))

    def select(d: dict[str, np.ndarray]) -> dict[Hashable, np.ndarray]:
        ci, ok = _controller_index(d["controller"], ctrls), d["status_code"] == 0
        out: dict[Hashable, np.ndarray] = {}
        for key, li, level in groups:
            at = ok & (d[key] == level)
            for i, c in enumerate(ctrls):
                sel = at & (ci == i)
                for m in ("IAE", "TV"):
                    x = d[m][sel]
                    out[(key, li, c, m)] = x[np.isfinite(x)]
        return out

    stats = order_statistics(runs, cols, select, _median_ranks)
    rows = []
    for key, li, level in groups:
        for i, c in enumerate(ctrls):
            k = int(n[(key, li)][i])
            rows.append(
                {
                    "key": key,
                    "value": level,
                    "controller": c,
                    "runs": k,
                    "stable_share": int(stable[(key, li)][i]) / k if k else math.nan,
                    "settled_share": int(settled[(key, li)][i]) / k if k else math.nan,
                    "IAE_median": _median_of(*stats.get((key, li, c, "IAE"), (0, {}))),
                    "TV_median": _median_of(*stats.get((key, li, c, "TV"), (0, {}))),
                }
            )
    return rows


def _csv(rows: list[dict[str, Any]]) -> str:
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(rows[0]) if rows else [])
    for r in rows:
        w.writerow([repr(float(v)) if isinstance(v, float | np.floating) else v for v in r.values()])
    return buf.getvalue()


def _fmt(v: Any) -> str:
    if isinstance(v, float | np.floating):
        return "-" if not math.isfinite(v) else f"{v:.4g}"
    return str(v)


def summarize(study: Study, runs: str | os.PathLike[str], out: str | os.PathLike[str]) -> tuple[Path, Path]:
    """Write ``summary.csv`` and ``summary.md`` (and ``levels.csv`` for a grid) from ``runs.parquet``."""
    runs, out = Path(runs), Path(out)
    rows = summary_rows(study, runs)
    csv_path, md_path = out / "summary.csv", out / "summary.md"
    atomic_write_text(csv_path, _csv(rows))
    lines = [
        f"# Study `{study.name}`",
        "",
        study.description or "",
        "",
        f"{study.n_runs} runs: {len(study.controllers)} controllers x {study.n_samples} samples "
        f"({study.mode}, seed {study.seed}); base scenario `{study.base}`; study hash `{study.hash[:16]}`.",
        "Stable = the run reached its horizon inside the valid region (status ok); settled = stable and the error "
        "inside the settling band until the end. IAE, ISE and TV (chattering: total variation of u over the "
        "chattering window) are over the stable runs: median / 90th percentile / worst.",
        "",
        "| controller |" + (" channel |" if study.is_vector else "") + " runs | stable | settled | IAE med | IAE p90 "
        "| IAE worst | ISE med | ISE p90 | ISE worst | TV med | TV p90 | TV worst |",
        "|---|" + ("---|" if study.is_vector else "") + "---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        cells = [r["label"], *([r["channel"]] if study.is_vector else [])]
        cells += [str(r["runs"]), f"{100 * r['stable_share']:.1f}%", f"{100 * r['settled_share']:.1f}%"]
        cells += [_fmt(r[f"{m}_{s}"]) for m in SUMMARY_METRICS for s in ("median", "p90", "worst")]
        lines.append("| " + " | ".join(cells) + " |")
    if study.grid:
        lv = level_rows(study, runs)
        atomic_write_text(out / "levels.csv", _csv(lv))
        for v in study.grid:
            lines += [
                "",
                f"Against `{v.key}` ({v.label}): stable share / median IAE of the stable runs",
                "",
                "| " + v.label + " | " + " | ".join(_label(c) for c in study.controllers) + " |",
                "|---:|" + "---:|" * len(study.controllers),
            ]
            for level in v.values:  # type: ignore[union-attr]
                at = {r["controller"]: r for r in lv if r["key"] == v.key and r["value"] == level}
                cells = [f"{100 * at[c]['stable_share']:.1f}% / {_fmt(at[c]['IAE_median'])}" for c in study.controllers]
                lines.append(f"| {_fmt(level)} | " + " | ".join(cells) + " |")
    atomic_write_text(md_path, "\n".join(lines) + "\n")
    return csv_path, md_path


#: Points of each plotted distribution: the empirical CDF is drawn at this many evenly spaced values of the
#: metric (log-spaced on a log axis), so a plot of a million runs costs what one of a thousand does.
CDF_POINTS = 1024


def _binned_cdfs(
    study: Study, runs: Path
) -> tuple[dict[tuple[str, str], tuple[np.ndarray, np.ndarray]], dict[str, bool]]:
    """The empirical CDF of every metric per controller over the stable runs, exact at :data:`CDF_POINTS` + 1
    values between its smallest and largest (two passes over ``runs.parquet``, a row group at a time).

    Returns ``({(metric, controller): (x, share <= x)}, {metric: log axis})`` for the metrics with a finite
    value in some run (a log axis when every finite value is positive and they span more than 100x)."""
    ctrls = list(study.controllers)
    cols = ["controller", "status_code", *MetricSpec.NAMES]
    lo: dict[Any, float] = {}
    hi: dict[Any, float] = {}

    def widen(k: Any, x: np.ndarray) -> None:
        if len(x):
            lo[k], hi[k] = min(lo.get(k, math.inf), float(x.min())), max(hi.get(k, -math.inf), float(x.max()))

    for d in _batches(runs, cols):
        ci, ok = _controller_index(d["controller"], ctrls), d["status_code"] == 0
        for m in MetricSpec.NAMES:
            fin = np.isfinite(d[m])
            widen(m, d[m][fin])
            for i, c in enumerate(ctrls):
                widen((m, c), d[m][fin & ok & (ci == i)])
    log_x = {m: lo[m] > 0 and hi[m] / lo[m] > 100 for m in MetricSpec.NAMES if m in lo}
    edges = {
        (m, c): (np.geomspace if log_x[m] else np.linspace)(lo[(m, c)], hi[(m, c)], CDF_POINTS + 1)
        for m in log_x
        for c in ctrls
        if (m, c) in lo
    }
    counts = {k: np.zeros(CDF_POINTS + 1, dtype=np.int64) for k in edges}
    for d in _batches(runs, cols):
        ci, ok = _controller_index(d["controller"], ctrls), d["status_code"] == 0
        for (m, c), e in edges.items():
            x = d[m][ok & (ci == ctrls.index(c)) & np.isfinite(d[m])]
            # values <= each edge (the largest edge is the largest value: the last share is 1)
            counts[(m, c)] += np.bincount(np.searchsorted(e, x, side="left"), minlength=CDF_POINTS + 1)
    return {k: (edges[k], np.cumsum(v) / v.sum()) for k, v in counts.items()}, log_x


def _plots(study: Study, runs: Path, out: Path) -> list[Path]:
    """Metric distributions (empirical CDFs) per controller; stable share against each grid level."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    pdir = out / "plots"
    pdir.mkdir(exist_ok=True)
    cdfs, log_x = _binned_cdfs(study, runs)
    written = []
    names = [m for m in MetricSpec.NAMES if m in log_x]
    ncol = 3
    nrow = math.ceil(len(names) / ncol)
    fig = Figure(figsize=(4.2 * ncol, 3.2 * nrow), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    for ax, m in zip(axes, names, strict=False):
        for c in study.controllers:
            if (m, c) in cdfs:
                x, y = cdfs[(m, c)]
                ax.step(x, y, where="pre", label=_label(c))
        if log_x[m]:
            ax.set_xscale("log")
        ax.set_xlabel(m)
        ax.set_ylabel("share of stable runs <= x")
        ax.grid(alpha=0.3)
    for ax in axes[len(names) :]:
        ax.set_visible(False)
    axes[0].legend(fontsize="small")
    fig.suptitle(f"{study.name}: distribution of each metric over the stable runs")
    p = pdir / "distributions.png"
    fig.savefig(p, dpi=110)
    written.append(p)
    if study.grid:
        lv = level_rows(study, runs)
        fig = Figure(figsize=(11.0, 3.6 * len(study.grid)), layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(len(study.grid), 2, squeeze=False)
        for (ax, ax2), v in zip(axes, study.grid, strict=True):
            levels = list(v.values)  # type: ignore[arg-type]
            xs = levels if _value_type(levels) in ("int64", "float64") else list(range(len(levels)))
            for c in study.controllers:
                rows = [
                    next(r for r in lv if r["key"] == v.key and r["value"] == x and r["controller"] == c)
                    for x in levels
                ]
                ax.plot(xs, [r["stable_share"] for r in rows], marker="o", label=_label(c))
                ax2.plot(xs, [r["IAE_median"] for r in rows], marker="o", label=_label(c))
            for a_ in (ax, ax2):
                if xs is not levels:
                    a_.set_xticks(xs, [str(x) for x in levels])
                a_.set_xlabel(v.label)
                a_.grid(alpha=0.3)
            ax.set_ylabel("stable share")
            ax.set_ylim(-0.03, 1.03)
            ax2.set_ylabel("median IAE of the stable runs")
            ax2.set_yscale("log")
            ax.legend(fontsize="small")
        fig.suptitle(f"{study.name}: share of runs that stayed stable, and how well they did")
        p = pdir / "stable_share.png"
        fig.savefig(p, dpi=110)
        written.append(p)
    return written
