"""Item 6: the step cost of the implicit sign laws and of the estimator stage, in the compiled loop.

Each sign law runs the paper's setpoint scenario (10 s at Ts = 1e-4, 100,000 steps) in the loop specialised
to it (``specialize=True``: the controller inlined, as in batches), explicit and implicit in alternation
within every round, so both see the same load. The figure is the median over rounds of the per-round ratio
implicit / explicit of the whole run (validation, traces, loop), and the extra cost per step in ns.

The estimator stage is measured the same way: super-twisting with a third-order Levant differentiator of
the measured angle against state feedback, and the paper's setpoint scenario under APID-TOSMC with the
output-feedback variant's estimator (second order, L = 5000) against state feedback.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

from .common import emit, setpoint_kwargs, summary

LAWS = ("apid_tosmc", "apid_sosmc", "smc", "super_twisting")


def main(quick: bool) -> dict[str, Any]:
    import hosmc

    rounds = 5 if quick else 15
    P = hosmc.inverted_pendulum()
    kw = setpoint_kwargs(T=10.0, Ts=1e-4)
    out: dict[str, Any] = {"rounds": rounds, "steps": round(kw["T"] / kw["Ts"]), "laws": {}}
    for name in LAWS:
        ctrls = {d: hosmc.make_controller(name, discretization=d) for d in ("explicit", "implicit")}
        for c in ctrls.values():  # compile both loops before timing
            hosmc.simulate(P, c, specialize=True, **setpoint_kwargs(T=0.01, Ts=1e-4))
        times: dict[str, list[float]] = {"explicit": [], "implicit": []}
        ratios = []
        for r in range(rounds):
            order = ("explicit", "implicit") if r % 2 == 0 else ("implicit", "explicit")
            got = {}
            for d in order:
                t0 = time.perf_counter()
                hosmc.simulate(P, ctrls[d], specialize=True, **kw)
                got[d] = time.perf_counter() - t0
                times[d].append(got[d])
            ratios.append(got["implicit"] / got["explicit"])
        ex, im = statistics.median(times["explicit"]), statistics.median(times["implicit"])
        out["laws"][name] = {
            "explicit_s": summary(times["explicit"]),
            "implicit_s": summary(times["implicit"]),
            "ratio": statistics.median(ratios),
            "extra_ns_per_step": (im - ex) / out["steps"] * 1e9,
        }
    out["worst_ratio"] = max(v["ratio"] for v in out["laws"].values())

    from hosmc.realism import Estimator

    cases = {
        "levant_order3_super_twisting": (hosmc.SuperTwisting(), Estimator("levant", order=3, L=2000.0)),
        "output_feedback_setpoint_apid_tosmc": (hosmc.APIDTOSMC(), Estimator("levant", order=2, L=5000.0)),
    }
    kw3 = setpoint_kwargs(T=10.0, Ts=1e-3)  # the paper's sample period
    out["estimator"] = {}
    for case, (ctrl, est) in cases.items():
        for e in (None, est):
            res = hosmc.simulate(P, ctrl, specialize=True, estimator=e, **kw3)
            if not res.ok:
                out["estimator"][case] = {"status": f"failed: {res.status_line()}"}
                break
        else:
            times: dict[str, list[float]] = {"state": [], "estimated": []}
            ratios = []
            for r in range(rounds):
                got = {}
                for d in (("state", "estimated") if r % 2 == 0 else ("estimated", "state")):
                    t0 = time.perf_counter()
                    hosmc.simulate(P, ctrl, specialize=True, estimator=None if d == "state" else est, **kw3)
                    got[d] = time.perf_counter() - t0
                    times[d].append(got[d])
                ratios.append(got["estimated"] / got["state"])
            st, es = statistics.median(times["state"]), statistics.median(times["estimated"])
            out["estimator"][case] = {
                "order": est.order,
                "state_s": summary(times["state"]),
                "estimated_s": summary(times["estimated"]),
                "ratio": statistics.median(ratios),
                "extra_ns_per_sample": (es - st) / round(kw3["T"] / kw3["Ts"]) * 1e9,
            }
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    emit(main(ap.parse_args().quick))
