"""What each reference kind costs the loop, against a reference of sines (docs/references.md).

Usage::

    python -m benchmarks.references [--quick]      # writes benchmarks/references.json

Two figures per kind, each from interleaved rounds (every kind once per round, so a burst of load on
the shared machine hits all of them alike), as the median over rounds of the per-round ratio to the
reference ``0.5 sin 2t``:

* ``loop``: the paper's setpoint scenario (APID-TOSMC, 100,000 steps at Ts = 1e-4 s, rho(t) and the
  1000 N pulse) in the loop specialised to it (``specialize=True``), whole ``simulate`` call;
* ``eval_ns``: one :func:`hosmc.signals.reference_eval` call [ns], 10^6 calls at spread times in a
  compiled loop (:func:`hosmc.signals.reference_many`).

What the pieces cost a reference of sines (the one extra read of the piece count) is measured by
``python -m benchmarks.ab OLD_SRC NEW_SRC --reference sine`` against the tree before the pieces.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Any

import numpy as np

from .common import BENCH_DIR, interleaved, setpoint_kwargs, summary


def kinds() -> dict[str, Any]:
    """The references compared, by name; ``sine`` is the baseline."""
    import hosmc
    from hosmc import signals
    from hosmc.signals import Ramp, Step

    t = np.linspace(0.0, 10.0, 1001)
    big = np.linspace(0.0, 10.0, 100_001)
    return {
        "sine": hosmc.sine(0.5, 2.0),
        "constant": hosmc.constant(0.0),
        "smooth_step": signals.smooth_step(0.1, at=1.0, rise=0.5),
        "profile_4_moves": signals.profile(
            0.0, Step(1.0, 0.1, 0.5), Ramp(2.0, -0.1, 2.0, 0.25), Step(5.0, 0.05, 0.5, 3), Ramp(7.0, 0.0, 1.0)
        ),
        "table_1001": signals.table(t, 0.1 * np.sin(2.0 * t)),
        "table_100001": signals.table(big, 0.1 * np.sin(2.0 * big)),
        "step_plus_sine": signals.smooth_step(0.1, at=1.0, rise=0.5) + hosmc.sine(0.5, 2.0),
    }


def main(quick: bool) -> dict[str, Any]:
    import hosmc
    from hosmc.signals import reference_many

    rounds = 5 if quick else 15
    refs = kinds()
    P, C = hosmc.inverted_pendulum(), hosmc.APIDTOSMC()
    kw = setpoint_kwargs(T=10.0, Ts=1e-4)
    hosmc.simulate(P, C, specialize=True, **(kw | {"T": 0.01}))  # compile the specialised loop once

    def run(r: Any) -> None:
        hosmc.simulate(P, C, specialize=True, reference=r, **kw)

    loop = interleaved({k: (lambda r=r: run(r)) for k, r in refs.items()}, rounds)
    times = np.random.default_rng(0).uniform(-1.0, 11.0, 1_000_000)
    out_buf = np.empty((times.size, 3))
    packs = {k: r.pack() for k, r in refs.items()}
    reference_many(packs["sine"], times[:10], out_buf[:10])  # compile

    def one(p: np.ndarray) -> float:
        t0 = time.perf_counter()
        reference_many(p, times, out_buf)
        return (time.perf_counter() - t0) / times.size * 1e9

    ev = interleaved({k: (lambda p=p: one(p)) for k, p in packs.items()}, rounds)
    res: dict[str, Any] = {"rounds": rounds, "steps": round(kw["T"] / kw["Ts"]), "kinds": {}}
    for k in refs:
        res["kinds"][k] = {
            "loop_s": summary(loop[k]),
            "loop_ratio_to_sine": statistics.median(a / b for a, b in zip(loop[k], loop["sine"], strict=True)),
            "eval_ns": summary(ev[k]),
            "eval_ratio_to_sine": statistics.median(a / b for a, b in zip(ev[k], ev["sine"], strict=True)),
        }
    return res


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    result = main(ap.parse_args().quick)
    (BENCH_DIR / "references.json").write_text(json.dumps(result, indent=1) + "\n")
    for k, v in result["kinds"].items():
        print(f"{k:<16} loop {v['loop_s']['median'] * 1e3:8.2f} ms  x{v['loop_ratio_to_sine']:.3f}   "
              f"eval {v['eval_ns']['median']:7.1f} ns  x{v['eval_ratio_to_sine']:.2f}")  # fmt: skip
