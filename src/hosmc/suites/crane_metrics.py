"""OpenSMC's crane metrics, restated once: the crane benchmark (``benchmarks/crane.py``) and the underactuated
report (:mod:`hosmc.suites.underactuated`) both use them.

OpenSMC (``opensmc`` on PyPI; its MATLAB ``+benchmark/Metrics.m``) scores a crane run by RMSE, settling
time, overshoot, control effort, maximum and residual swing; its paper draft reports them for the three
hierarchical laws on Qian and Yi's crane (:data:`PUBLISHED`). The definitions differ from hosmc's own metrics
(:mod:`hosmc.metrics`) in ways that matter (:func:`matlab_metrics`): they are kept apart and named as
OpenSMC's wherever they are shown.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["METRICS", "METRIC_LABELS", "PUBLISHED", "PUBLISHED_SOURCE", "CONFIGS", "law_gains", "matlab_metrics",
           "opensmc_layout"]

#: OpenSMC's metrics, in the order of its table.
METRICS = ("rmse", "settling_time", "overshoot", "control_effort", "max_swing_deg", "residual_swing_deg")

#: OpenSMC's paper draft (docs/softwarex_paper.tex, table "crane", nominal, T = 15 s): RMSE, settling time [s],
#: overshoot [%], effort [N^2 s], max swing [deg], residual swing [deg].
PUBLISHED = {
    "aggregated_hsmc": dict(zip(METRICS, (0.45, 5.38, 46.5, 2463.0, 8.1, 0.00), strict=True)),
    "incremental_hsmc": dict(zip(METRICS, (0.52, 13.06, 113.0, 219713.0, 17.7, 0.42), strict=True)),
    "combining_hsmc": dict(zip(METRICS, (0.58, 11.31, 18.9, 336.0, 4.1, 2.29), strict=True)),
}

#: The two gain sets of OpenSMC's repository for the crane's three laws: ``gains`` the overrides of hosmc's
#: defaults (:mod:`hosmc.controllers.hierarchical`, whose defaults are the script's gains), ``u_max`` [N] the
#: clip OpenSMC applies inside the law (``inf``: none). "script": examples/example_benchmark_crane.m, no force
#: limit. "paper": examples/run_final_tables.m, the script that made :data:`PUBLISHED`: other gains for the
#: incremental and combining laws and a 500 N clip inside those two laws.
CONFIGS: dict[str, dict[str, Any]] = {
    "script": {"source": "examples/example_benchmark_crane.m",
               "gains": {n: {} for n in PUBLISHED}, "u_max": {n: math.inf for n in PUBLISHED}},
    "paper": {"source": "examples/run_final_tables.m",
              "gains": {"aggregated_hsmc": {}, "incremental_hsmc": {"eta": 0.03},
                        "combining_hsmc": {"c": 0.1, "kappa": 0.5, "eta": 0.05}},
              "u_max": {"aggregated_hsmc": math.inf, "incremental_hsmc": 500.0, "combining_hsmc": 500.0}},
}  # fmt: skip


def law_gains(name: str, config: str) -> dict[str, Any]:
    """Every parameter of hosmc's law ``name`` under the gain set ``config`` of :data:`CONFIGS` (its defaults
    with the set's overrides), by field name."""
    import dataclasses

    from ..controllers import get_controller

    return dataclasses.asdict(get_controller(name)(**CONFIGS[config]["gains"][name]))



def matlab_metrics(t: np.ndarray, x: np.ndarray, u: np.ndarray, xref: np.ndarray) -> dict[str, float]:
    """OpenSMC's MATLAB metrics of one run, restated (samples ``t`` (N,); ``x``, ``xref`` (4, N) in the crane's
    interleaved order ``(x, x', theta, theta')``; ``u`` (N,)).

    * ``e = xref - x``, and every error metric takes the rows ``e(1:n/2)``: for the crane the trolley's
      position AND velocity errors, not the positions of both axes;
    * RMSE ``sqrt(mean(e(1:2, :)(:)^2))``;
    * settling time: the sample after the last one with ``||e(1:2, k)|| / max_k ||xref(1:2, k)|| >= 0.02``
      (``inf`` if that is the last sample, 0 if none);
    * overshoot ``100 max(0, max((x(1:2, :) - xref(1:2, :)) / max|xref(1:2, :)|))``, the velocity row included
      (a trolley speed of 0.9 m/s towards a 2 m target reads as 45 %);
    * effort ``trapz(t, u^2)`` [N^2 s]; chattering index ``sum |u_k+1 - u_k| / (t_N - t_1)`` [N/s];
      maximum swing ``max |theta|``; residual swing the RMS of ``theta`` over the samples ``round(0.8 N) .. N``
      (1-based, so the last 20 % plus one sample), both in degrees.

    Also ``residual_swing_max_deg``: OpenSMC's Python definition (``opensmc.metrics.residual_swing``), the
    maximum of ``|theta|`` over ``x[int(0.8 N):]``; and ``position_overshoot``, the overshoot of the trolley's
    position alone (on the same scale).
    """
    e = (xref - x)[:2]
    rmse = float(np.sqrt(np.mean(e**2)))
    err = np.sqrt(np.sum(e**2, axis=0))
    ref_norm = float(np.max(np.sqrt(np.sum(xref[:2] ** 2, axis=0)))) or 1.0
    not_settled = np.flatnonzero(~(err / ref_norm < 0.02))
    if not_settled.size == 0:
        settling = 0.0
    elif not_settled[-1] >= len(t) - 1:
        settling = math.inf
    else:
        settling = float(t[not_settled[-1] + 1])
    ref_scale = float(np.max(np.abs(xref[:2])))
    overshoot = 0.0 if ref_scale < 1e-10 else max(float(np.max((x[:2] - xref[:2]) / ref_scale)) * 100.0, 0.0)
    n = x.shape[1]
    tail = x[2, int(round(0.8 * n)) - 1:]  # MATLAB's round(0.8 N):N, 1-based
    return {
        "rmse": rmse,
        "settling_time": settling,
        "overshoot": overshoot,
        "control_effort": float(np.trapezoid(u**2, t)),
        "chattering_index": float(np.sum(np.abs(np.diff(u))) / (t[-1] - t[0])),
        "max_swing_deg": math.degrees(float(np.max(np.abs(x[2])))),
        "residual_swing_deg": math.degrees(float(np.sqrt(np.mean(tail**2)))),
        "residual_swing_max_deg": math.degrees(float(np.max(np.abs(x[2, int(0.8 * n):])))),
        "position_overshoot": 0.0 if ref_scale < 1e-10 else max(float(np.max(x[0] - xref[0])) / ref_scale * 100, 0.0),
    }


#: Where :data:`PUBLISHED` comes from.
PUBLISHED_SOURCE = "OpenSMC's paper draft (docs/softwarex_paper.tex, table \"crane\"), nominal, T = 15 s"

#: Column labels of :data:`METRICS` with their units.
METRIC_LABELS = {
    "rmse": "RMSE", "settling_time": "settling (s)", "overshoot": "overshoot (%)", "control_effort": "effort (N²s)",
    "max_swing_deg": "max swing (deg)", "residual_swing_deg": "residual swing (deg)",
}  # fmt: skip


def opensmc_layout(result: Any) -> dict[str, np.ndarray]:
    """A hosmc run of a plant ``q = (x, theta)`` in OpenSMC's layout, the arguments of :func:`matlab_metrics`:
    ``t``, ``x`` and ``xref`` (4, N) as ``(x, x', theta, theta')`` and the applied force ``u`` (OpenSMC
    records the force after its law's clip)."""
    q, qd = np.asarray(result["q"]), np.asarray(result["q_dot"])
    r, rd = np.asarray(result["q_d"]), np.asarray(result["q_d_dot"])
    x = np.stack([q[:, 0], qd[:, 0], q[:, 1], qd[:, 1]])
    xref = np.stack([r[:, 0], rd[:, 0], r[:, 1], rd[:, 1]])
    return {"t": np.asarray(result.t, dtype=float), "x": x, "u": np.asarray(result["u_applied"])[:, 0], "xref": xref}
