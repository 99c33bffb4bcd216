"""TEMPORARY adapters: the one metric entry and the one JSON encoder, as the paper pipeline uses them.

The paper pipeline uses exactly three things from other modules:

* ``hosmc.metrics.evaluate(res, spec)``: the one metric entry for a run (also for runs that stopped early);
* ``hosmc.metrics.METRIC_INFO[name]``: what each metric measures (``label``, ``unit``, ``signal``, ``over``);
* ``hosmc.results.to_jsonable``: the one JSON encoder (no bare ``NaN`` tokens).

Each is taken from its module when that module provides it. The fallbacks below have the same
definitions and exist only while those modules do not yet provide them; then this file goes, and the
paper modules import from :mod:`hosmc.metrics` and :mod:`hosmc.results` directly.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .. import metrics as _hm
from .. import results as _hr

__all__ = ["evaluate", "METRIC_INFO", "metric_info", "to_jsonable"]

# -- METRIC_INFO ---------------------------------------------------------------------------------

_FALLBACK_INFO: dict[str, dict[str, str]] = {  # TEMPORARY (contract: hosmc.metrics.METRIC_INFO)
    "IAE": {"label": "IAE", "unit": "{x}·s", "signal": "e", "over": "metric window"},
    "ITAE": {"label": "ITAE", "unit": "{x}·s²", "signal": "e", "over": "metric window"},
    "ISE": {"label": "ISE", "unit": "{x}²·s", "signal": "e", "over": "metric window"},
    "IAE_sum": {"label": "IAE_sum", "unit": "{x}", "signal": "e", "over": "metric window"},
    "ITAE_sum": {"label": "ITAE_sum", "unit": "{x}·s", "signal": "e", "over": "metric window"},
    "ISE_sum": {"label": "ISE_sum", "unit": "{x}²", "signal": "e", "over": "metric window"},
    "effort": {"label": "effort ∫u² dt", "unit": "{u}²·s", "signal": "u", "over": "chattering window"},
    "TV": {"label": "TV", "unit": "{u}", "signal": "u", "over": "chattering window"},
    "hf_share": {"label": "HF share", "unit": "", "signal": "u", "over": "chattering window"},
    "TV_applied": {"label": "TV", "unit": "{u}", "signal": "u_applied", "over": "chattering window"},
    "u_max": {"label": "max |u|", "unit": "{u}", "signal": "u", "over": "whole run"},
    "u_applied_max": {"label": "max |u|", "unit": "{u}", "signal": "u_applied", "over": "whole run"},
    "saturated_share": {"label": "saturated share", "unit": "", "signal": "u_applied", "over": "whole run"},
    "settling_time": {"label": "settling time", "unit": "s", "signal": "e", "over": "metric window"},
    "peak_after_event": {"label": "peak |e| after the event", "unit": "{x}", "signal": "e", "over": "after the event"},
    "recovery_time": {"label": "recovery time", "unit": "s", "signal": "e", "over": "after the event"},
}

METRIC_INFO: Mapping[str, Any] = getattr(_hm, "METRIC_INFO", _FALLBACK_INFO)


def metric_info(name: str) -> tuple[str, str, str, str]:
    """``(label, unit template, signal, over)`` of a metric, from :data:`METRIC_INFO`."""
    info = METRIC_INFO[name]
    get = info.get if isinstance(info, Mapping) else lambda k: getattr(info, k)
    return str(get("label")), str(get("unit")), str(get("signal")), str(get("over"))


# -- evaluate(res, spec) -------------------------------------------------------------------------

#: metrics of the control over the chattering window (NaN when it holds fewer than four samples)
_WINDOW_CONTROL = ("effort", "TV", "hf_share", "TV_applied")


def _fallback_evaluate(res: _hr.SimResult, spec: _hm.MetricSpec) -> dict[str, float]:  # TEMPORARY
    """The contract's ``evaluate(res, spec)`` on top of the current ``evaluate(t, e, u, spec)``.

    Early stop: windows are clipped to the last sample, an event after it is dropped, and the control
    metrics of a chattering window with fewer than four samples (the HF share needs four) are NaN; a run
    of fewer than four samples has NaN everywhere. ``u_max``/``u_applied_max``/``saturated_share`` cover
    the whole run.
    """
    names = (*_hm.MetricSpec.NAMES, "TV_applied", "u_applied_max", "saturated_share")
    t = res.t
    if len(t) < 4:
        return dict.fromkeys(names, math.nan)
    t_end = float(t[-1])

    def clip(w: tuple[float, float] | None) -> tuple[float, float] | None:
        return w if w is None or res.ok else (min(w[0], t_end), min(w[1], t_end))

    ev = spec.event_time if spec.event_time is not None and spec.event_time <= t_end else None
    spec = dataclasses.replace(spec, window=clip(spec.window), chattering_window=clip(spec.chattering_window),
                               event_time=ev)  # fmt: skip
    cw = spec.chattering_window
    short = cw is not None and len(t[_hm.window_slice(t, cw)]) < 4
    u, ua = res["u"], res["u_applied"]
    out = _hm.evaluate(t, res["e"], u, dataclasses.replace(spec, chattering_window=None) if short else spec)
    out["TV_applied"] = _hm.total_variation(t, ua, cw)
    if short:
        out.update(dict.fromkeys(_WINDOW_CONTROL, math.nan))
    out["u_max"] = float(np.max(np.abs(u)))
    out["u_applied_max"] = float(np.max(np.abs(ua)))
    out["saturated_share"] = float(np.mean(ua != u))
    return {k: float(out[k]) for k in names}


evaluate = _hm.evaluate if len(inspect.signature(_hm.evaluate).parameters) == 2 else _fallback_evaluate


# -- to_jsonable ---------------------------------------------------------------------------------


def _fallback_to_jsonable(v: Any) -> Any:  # TEMPORARY (contract: hosmc.results.to_jsonable)
    """Plain JSON data: non-finite floats become ``null``, NumPy scalars and tuples plain values."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, np.generic):
        return _fallback_to_jsonable(v.item())
    if isinstance(v, dict):
        return {str(k): _fallback_to_jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_fallback_to_jsonable(x) for x in v]
    return v


to_jsonable = getattr(_hr, "to_jsonable", _fallback_to_jsonable)
