"""Simulation results: time-major arrays of named signals, a status, and files anyone can open.

Layout: ``t`` (shape ``(n,)``, seconds) and ``signals[name]`` (shape ``(n,)`` each). Names:

``x, x_dot``            plant state at the samples (true)
``x_d, x_d_dot, x_d_ddot``  reference and its derivatives
``e, e_dot``            tracking error ``x - x_d`` and its derivative
``u``                   controller output; ``u_applied`` what the actuator delivered
``rho, d_u``            disturbances at the sample instants (acceleration channel, input channel)
``x_meas, x_dot_meas``  what the controller saw (after noise, quantisation, delay)
``ctrl.<name>``         the controller's internal signals (surfaces, gains, ``r_eq``, ``r_s``, ``V`` ...)

``save(prefix)`` writes ``prefix.csv`` (one column per signal) and ``prefix.json`` (scenario, parameters,
status, package versions).
"""

from __future__ import annotations

import json
import os
import platform
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["SimResult", "STATUS_NAMES", "versions", "atomic_write_text"]

STATUS_NAMES = ("ok", "diverged", "left_valid_region")


def versions() -> dict[str, str]:
    """Versions of hosmc, Python and the numerical packages (for metadata); ``"not installed"`` for an
    optional one that is absent (the core needs numpy and numba only)."""
    from importlib import metadata

    from . import __version__

    def dist(name: str) -> str:
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return "not installed"

    return {
        "hosmc": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": dist("scipy"),
        "numba": dist("numba"),
        "matplotlib": dist("matplotlib"),
    }


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename (never a half-written file)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


@dataclass
class SimResult:
    """One run: traces, status and metadata. See the module docstring for the signal names."""

    t: np.ndarray
    signals: dict[str, np.ndarray]
    status: str
    t_fail: float | None
    state_fail: tuple[float, float] | None
    final_state: tuple[float, float]
    controller_state: dict[str, float]
    setup: Any = None
    wall_time_s: float = float("nan")
    fail_reason: str = ""
    extra_meta: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the run reached its horizon inside the valid region with finite values."""
        return self.status == "ok"

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal '{name}'; available: {', '.join(self.signals)}") from None

    def __repr__(self) -> str:
        where = "" if self.ok else f" at t={self.t_fail:.6g} s, state={self.state_fail}"
        return f"SimResult(status={self.status!r}{where}, samples={len(self.t)})"

    def status_line(self) -> str:
        """One line: the status, and the time and state where a failed run stopped."""
        if self.ok:
            return f"ok ({len(self.t)} samples to t = {self.t[-1]:.6g} s)"
        x, xd = self.state_fail or (float("nan"), float("nan"))
        why = f" ({self.fail_reason})" if self.fail_reason else ""
        return f"{self.status}{why} at t = {self.t_fail:.6g} s, state = ({x:.6g}, {xd:.6g})"

    def meta(self) -> dict[str, Any]:
        """Plain-data metadata: what was run, with which parameters, and how it ended."""
        s = self.setup
        out: dict[str, Any] = {
            "status": self.status,
            "t_fail": self.t_fail,
            "fail_reason": self.fail_reason,
            "state_fail": self.state_fail,
            "samples": len(self.t),
            "wall_time_s": self.wall_time_s,
            "versions": versions(),
        }
        if s is not None:
            out |= {
                "plant": s.plant.describe(),
                "controller": s.controller.describe(),
                "x0": list(s.x0),
                "T": s.T,
                "Ts": s.Ts,
                "n_sub": s.n_sub,
                "t0": s.t0,
                "reference": s.reference.describe(),
                "rho": s.rho.describe(),
                "d_u": s.d_u.describe(),
                "actuator": {k: _jsonable(v) for k, v in vars(s.actuator).items()},
                "sensor": dict(vars(s.sensor)),
                "seed": s.seed,
            }
        out |= self.extra_meta
        return out

    def save(self, prefix: str | os.PathLike[str]) -> tuple[Path, Path]:
        """Write ``prefix.csv`` (traces) and ``prefix.json`` (metadata); return both paths."""
        prefix = Path(prefix)
        prefix.parent.mkdir(parents=True, exist_ok=True)
        names = ["t", *self.signals]
        data = np.column_stack([self.t, *self.signals.values()])
        csv = prefix.with_suffix(".csv")
        tmp = csv.with_name(f".{csv.name}.tmp{os.getpid()}")
        np.savetxt(tmp, data, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
        os.replace(tmp, csv)
        js = prefix.with_suffix(".json")
        atomic_write_text(js, json.dumps(self.meta(), indent=2, default=_jsonable) + "\n")
        return csv, js


def _jsonable(v: Any) -> Any:
    if isinstance(v, float) and not np.isfinite(v):
        return str(v)
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, tuple):
        return list(v)
    return v
