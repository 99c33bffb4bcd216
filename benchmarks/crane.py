"""The overhead crane under the three hierarchical sliding-mode laws, in hosmc and in OpenSMC, side by side.

The benchmark of OpenSMC's ``examples/example_benchmark_crane.m``: the single-pendulum crane of Qian and Yi
(M = 37.32 kg, m = 5 kg, l = 1.05 m, g = 9.81 m/s^2) from rest at ``x = 0``, ``theta = 0``, the trolley to
``x_d = 2 m`` with ``theta_d = 0``; ``dt = 1e-4`` (hosmc: ``Ts = 1e-4``, one RK4 step per sample, ideal sensor
and actuator, no force limit); T = 8 s (OpenSMC's script) and 15 s (its paper); the gains of its script
(aggregated c1 = 0.7, c2 = 8.2, alpha = -2.3, kappa = 3, eta = 0.1; incremental c1 = 0.85, c2 = 3.6, c3 = 0.4,
kappa = 0.3, eta = 0.02; combining c = 0.242, alpha = 0.487, kappa = 1, eta = 0.05); nominal, and with its
disturbance ``d(t) = 5 sin(2 pi 0.5 t)``.

* **hosmc**: :func:`hosmc.simulate` on :func:`hosmc.crane.overhead_crane` with the laws of
  :mod:`hosmc.controllers.hierarchical` (their defaults are these gains).
* **OpenSMC** (``opensmc`` on PyPI, 2.0.0): its ``Simulator(dt, T, method="rk4")`` and its Python HSMC classes
  (``opensmc.controllers.hsmc``, ``u_max = inf``: its default clip at 50 N is not in the MATLAB benchmark)
  on a subclass of its ``SinglePendulumCrane`` (:class:`PeerCrane`) that adds two things the peer lacks:
  ``get_fb`` (the HSMC classes call ``plant.get_fb(x)`` and, when the plant has none, silently use a crane
  with M = 1, m = 0.8, l = 0.305; the crane has only ``get_dynamics_components``, which returns
  ``(f1, b1, f2, b2)`` where ``get_fb`` returns ``(f1, f2, b1, b2)``), and a ``dynamics`` that takes the
  shape-(1,) control array the simulator passes (its own calls ``float(u)``, an error under NumPy 2).

The disturbance. OpenSMC's MATLAB simulator adds ``d(t_k)`` (held over the RK4 step) to EVERY state
derivative of ``(x, x', theta, theta')`` (``xdot = f(x, u) + d`` with ``d = 5 sin(pi t) (1, 1, 1, 1)``): the
kinematic rows ``x' = v + d``, ``theta' = omega + d`` too. Its Python crane adds its ``d`` to the force
instead (``u + d``). hosmc's plant is ``q'' = F + G (u + d_u) + rho``: ``d_u`` is the Python semantics exactly
(except that hosmc evaluates a smooth disturbance at the RK4 stages where OpenSMC holds ``d(t_k)``); ``rho =
(d, d)`` is the acceleration half of the MATLAB one; its kinematic half is outside hosmc's plant class (a
velocity that is not the derivative of the position). Cases run: ``nominal``; ``force`` (``d`` on the force,
both tools); ``matlab`` (OpenSMC with MATLAB's every-derivative disturbance, and hosmc with its acceleration
half ``rho``, which is not the same plant: the difference is reported, not asserted).

The table uses OpenSMC's MATLAB metric definitions (``+benchmark/Metrics.m``), restated once in
:func:`hosmc.suites.crane_metrics.matlab_metrics` (the underactuated report uses the same), on both tools'
trajectories.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import time
from typing import Any

import numpy as np

# CONFIGS (the script's and the published table's gain sets), METRICS and PUBLISHED re-exported
from hosmc.suites.crane_metrics import CONFIGS, METRICS, PUBLISHED, matlab_metrics, opensmc_layout  # noqa: F401

from .common import emit, summary

CRANE = {"M": 37.32, "m": 5.0, "l": 1.05, "g": 9.81}  # Qian and Yi's crane [kg, kg, m, m/s^2]
TS = 1e-4
T_SCRIPT, T_PAPER = 8.0, 15.0
X_TARGET = 2.0  # [m]
D_AMP, D_FREQ = 5.0, 0.5  # MATLAB utils.disturbances.sinusoidal(5.0, 0.5, 4): 5 sin(2 pi 0.5 t)
LAWS = ("aggregated_hsmc", "incremental_hsmc", "combining_hsmc")
PEER_CLASS = {"aggregated_hsmc": "AggregatedHSMC", "incremental_hsmc": "IncrementalHSMC",
              "combining_hsmc": "CombiningHSMC"}  # fmt: skip
CASES = ("nominal", "force", "matlab")


def disturbance(t: float) -> float:
    """OpenSMC's sinusoidal disturbance ``5 sin(2 pi 0.5 t)``."""
    return D_AMP * math.sin(2.0 * math.pi * D_FREQ * t)


def window(run: dict[str, np.ndarray], T: float) -> dict[str, np.ndarray]:
    """The samples of ``run`` at ``t <= T`` (a run of 15 s holds the run of 8 s: the same start, the same law)."""
    keep = run["t"] <= T + 0.5 * TS
    return {k: (v[..., keep] if k in ("x", "xref") else v[keep]) for k, v in run.items()}


# -- hosmc ---------------------------------------------------------------------------------------------------
def crane_plant() -> Any:
    """hosmc's overhead crane with the benchmark's parameters."""
    from hosmc.crane import overhead_crane

    return overhead_crane(**CRANE)


def law_of(name: str, config: str = "script") -> Any:
    """hosmc's law ``name`` with the gains of ``config`` (:data:`CONFIGS`; "script": its defaults)."""
    from hosmc.controllers import get_controller

    return get_controller(name)(**CONFIGS[config]["gains"][name])


def hosmc_kwargs(name: str, case: str, T: float, config: str = "script") -> dict[str, Any]:
    """Keyword arguments of :func:`hosmc.simulate` for one law, case and configuration."""
    import hosmc

    d = hosmc.Signal(sines=(hosmc.Sine(D_AMP, 2.0 * math.pi * D_FREQ),))
    kw: dict[str, Any] = {"x0": ((0.0, 0.0), (0.0, 0.0)), "T": T, "Ts": TS, "n_sub": 1,
                          "reference": (hosmc.Signal(offset=X_TARGET), hosmc.Signal())}  # fmt: skip
    if case == "force":
        kw["d_u"] = (d,)
    elif case == "matlab":
        kw["rho"] = (d, d)
    u_max = CONFIGS[config]["u_max"][name]
    if math.isfinite(u_max):  # OpenSMC clips inside its law; an actuator clip applies the same force
        kw["actuator"] = (hosmc.Actuator(u_max=u_max),)
    return kw


def hosmc_run(name: str, case: str, T: float, config: str = "script", specialize: bool = False) -> Any:
    """hosmc's run of law ``name`` on the crane (``specialize``: the loop compiled for this plant and law)."""
    import hosmc

    return hosmc.simulate(crane_plant(), law_of(name, config), specialize=specialize,
                          **hosmc_kwargs(name, case, T, config))  # fmt: skip


def hosmc_arrays(r: Any) -> dict[str, np.ndarray]:
    """A hosmc result in OpenSMC's layout (:func:`hosmc.suites.crane_metrics.opensmc_layout`)."""
    return opensmc_layout(r)


# -- OpenSMC -------------------------------------------------------------------------------------------------
def peer_crane(mode: str = "none") -> Any:
    """OpenSMC's ``SinglePendulumCrane`` with the benchmark's parameters, ``get_fb`` and a ``dynamics`` that
    accepts the simulator's arrays; ``mode`` says where the simulator's disturbance vector ``d`` goes:
    ``"none"``, ``"force"`` (``d[0]`` on the force: OpenSMC's Python crane) or ``"matlab"`` (``d`` added to
    every state derivative: OpenSMC's MATLAB crane)."""
    from opensmc.plants.crane import SinglePendulumCrane

    class PeerCrane(SinglePendulumCrane):
        def get_fb(self, x: np.ndarray) -> tuple[float, float, float, float]:
            f1, b1, f2, b2 = self.get_dynamics_components(x)
            return f1, f2, b1, b2

        def dynamics(self, t: float, x: np.ndarray, u: Any, d: Any = None) -> np.ndarray:
            u0 = float(np.ravel(u)[0])
            if mode == "force":
                return super().dynamics(t, x, u0, float(np.ravel(d)[0]))
            out = super().dynamics(t, x, u0, 0.0)
            return out + np.asarray(d, dtype=float) if mode == "matlab" else out

    return PeerCrane(M=CRANE["M"], m=CRANE["m"], l=CRANE["l"], g=CRANE["g"])


def peer_law(name: str, config: str = "script") -> Any:
    """OpenSMC's Python HSMC class for ``name`` with the gains of ``config`` (the same as hosmc's) and its clip
    (``u_max``; ``inf`` for none)."""
    from opensmc.controllers import hsmc

    gains = {k: v for k, v in dataclasses.asdict(law_of(name, config)).items() if k != "discretization"}
    return getattr(hsmc, PEER_CLASS[name])(**gains, u_max=CONFIGS[config]["u_max"][name])


def opensmc_run(name: str, case: str, T: float, config: str = "script") -> dict[str, np.ndarray]:
    """OpenSMC's run (its ``Simulator``, RK4, ``d(t_k)`` and ``u_k`` held over each step)."""
    from opensmc.simulator import Simulator

    mode = "none" if case == "nominal" else case
    dist = (lambda t: np.zeros(4)) if case == "nominal" else (lambda t: np.full(4, disturbance(t)))
    ref = np.array([X_TARGET, 0.0, 0.0, 0.0])
    res = Simulator(dt=TS, T=T, method="rk4").run(peer_law(name, config), peer_crane(mode), ref_fn=lambda t: ref,
                                                  dist_fn=dist, x0=np.zeros(4))  # fmt: skip
    return {"t": res["t"], "x": res["x"].T.copy(), "u": res["u"][:, 0].copy(), "xref": res["xref"].T.copy()}


# -- comparison ----------------------------------------------------------------------------------------------
def agreement(h: dict[str, np.ndarray], p: dict[str, np.ndarray]) -> dict[str, Any]:
    """Sample by sample: max ``|dx|``, ``|dtheta|`` (and the rates, ``|du|``) over the common samples, where
    the first difference is, and how the position difference grows (max ``|dx|`` up to 1 s, 2 s, 4 s, 8 s)."""
    n = min(len(h["t"]), len(p["t"]))
    dt_max = float(np.max(np.abs(h["t"][:n] - p["t"][:n])))
    dx = np.abs(h["x"][:, :n] - p["x"][:, :n])
    du = np.abs(h["u"][:n] - p["u"][:n])
    diff = np.any(dx > 0.0, axis=0)
    first = int(np.argmax(diff)) if np.any(diff) else None
    t = h["t"][:n]
    growth = {f"{T:g}": float(np.max(dx[0, t <= T])) for T in (0.01, 0.1, 1.0, 2.0, 4.0, 8.0, 15.0) if T <= t[-1] + TS}
    return {
        "samples": n,
        "max_abs_dt": dt_max,
        "bit_identical": first is None,
        "max_abs_dx": float(dx[0].max()),
        "max_abs_dx_dot": float(dx[1].max()),
        "max_abs_dtheta": float(dx[2].max()),
        "max_abs_dtheta_dot": float(dx[3].max()),
        "max_abs_du": float(du.max()),
        "first_differing_sample_t": None if first is None else float(t[first]),
        "max_abs_dx_up_to_t": growth,
    }


def _json(m: dict[str, float]) -> dict[str, float | str]:
    """Metrics for results.json: MATLAB's ``Inf`` (a run that ends unsettled) as the string ``"inf"``."""
    return {k: "inf" if v == math.inf else v for k, v in m.items()}


def _timed(fn: Any) -> tuple[float, Any]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


#: (configuration, case) pairs run: the script's gains in every case, the paper's nominal.
RUNS = (("script", "nominal"), ("script", "force"), ("script", "matlab"), ("paper", "nominal"))


def main(quick: bool) -> dict[str, Any]:
    import opensmc  # noqa: F401 - import costs out of any timing

    import hosmc  # noqa: F401

    T_long = T_SCRIPT if quick else T_PAPER
    horizons = (T_SCRIPT,) if quick else (T_SCRIPT, T_PAPER)
    reps = 1 if quick else 3
    out: dict[str, Any] = {
        "scenario": __doc__.split("\n\n")[1].replace("\n", " "),
        "published": PUBLISHED,
        "configs": CONFIGS,
        "horizons": list(horizons),
        "runs": {},
        "implicit": {},
        "speed": {},
    }
    for config, case in RUNS:
        rows: dict[str, Any] = {}
        for name in LAWS:
            r = hosmc_run(name, case, T_long, config)
            h = hosmc_arrays(r)
            p = opensmc_run(name, case, T_long, config)
            row: dict[str, Any] = {"hosmc_status": str(r.status), "hosmc_t_end": float(r.t[-1]),
                                   "agreement": agreement(h, p), "metrics": {}}  # fmt: skip
            for T in horizons:
                row["metrics"][f"{T:g}"] = {"hosmc": _json(matlab_metrics(**window(h, T))),
                                            "opensmc": _json(matlab_metrics(**window(p, T)))}  # fmt: skip
            rows[name] = row
        out["runs"][f"{config}/{case}"] = rows
    for name in LAWS:  # what OpenSMC has not: the implicit sign law (hosmc only), the script's gains, nominal
        row = {}
        for disc in ("explicit", "implicit"):
            law = law_of(name, "script")
            r = hosmc.simulate(crane_plant(), type(law)(**{**dataclasses.asdict(law), "discretization": disc}),
                               **hosmc_kwargs(name, "nominal", T_long))  # fmt: skip
            S = np.asarray(r[f"ctrl.{type(law).INFO_NAMES[2]}"])
            row[disc] = {"status": str(r.status), **_json(matlab_metrics(**hosmc_arrays(r))),
                         "max_abs_S_last_20pc": float(np.max(np.abs(S[int(0.8 * len(S)):])))}  # fmt: skip
        out["implicit"][name] = row
    for name in LAWS:  # speed: the script's 8 s run, nominal, OpenSMC then hosmc's two loops (paired)
        tp, th, ths, tl = [], [], [], []
        for spec in (False, True):
            _timed(lambda name=name, spec=spec: hosmc_run(name, "nominal", T_SCRIPT, specialize=spec))  # compiles
        for _ in range(reps):
            tp.append(_timed(lambda name=name: opensmc_run(name, "nominal", T_SCRIPT))[0])
            for spec, acc in ((False, th), (True, ths)):
                runs = [_timed(lambda name=name, spec=spec: hosmc_run(name, "nominal", T_SCRIPT, specialize=spec))
                        for _ in range(3)]  # fmt: skip
                acc.append(statistics.median(w for w, _ in runs))
                if not spec:
                    tl.append(statistics.median(r.wall_time_s for _, r in runs))
        out["speed"][name] = {
            "opensmc": summary(tp), "hosmc": summary(th), "hosmc_specialized": summary(ths), "hosmc_loop": summary(tl),
            "steps": round(T_SCRIPT / TS),
            "ratio_hosmc_to_opensmc": statistics.median(a / b for a, b in zip(th, tp, strict=True)),
            "ratio_specialized_to_opensmc": statistics.median(a / b for a, b in zip(ths, tp, strict=True)),
            "speedup_vs_opensmc": statistics.median(b / a for a, b in zip(th, tp, strict=True)),
            "speedup_specialized_vs_opensmc": statistics.median(b / a for a, b in zip(ths, tp, strict=True)),
        }  # fmt: skip
    out["note"] = "quick mode: T = 8 s only, one OpenSMC repeat" if quick else None
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    emit(main(ap.parse_args().quick))
