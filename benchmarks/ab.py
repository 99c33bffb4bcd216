"""A/B: the loop of two source trees, side by side in alternating processes, as ratios new / old.

Usage::

    python -m benchmarks.ab OLD_SRC NEW_SRC [--rounds 4] [--reference sine]

Each round runs one child process per tree (their order alternating), each timing the paper's setpoint
run (100,000 steps; default loop and ``specialize=True``, best of 7) and a batch of 1,000 such runs of 1 s
on all cores (best of 2); ``--reference sine`` tracks ``x_d = 0.5 sin 2t`` instead of the set-point 0 (what a
reference of sines costs). The figure is the median over rounds of the per-round ratio. Used to measure what a
change to the loop costs before it lands (a tree is a ``src`` directory, e.g. of a ``git worktree``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

CHILD = r"""
import json, math, os, time
import hosmc
from hosmc.batch import run_batch
from hosmc.simulator import prepare
P, C = hosmc.inverted_pendulum(), hosmc.APIDTOSMC()
kw = dict(x0=(math.pi / 8, 0.0), T=10.0, Ts=1e-4, rho=hosmc.Signal(offset=1.0, sines=(hosmc.Sine(1.0, math.pi / 2),)),
          d_u=hosmc.pulse(1000.0, 2.5))
if os.environ.get("AB_REFERENCE") == "sine":
    kw["reference"] = hosmc.sine(0.5, 2.0)
out = {}
for spec in (False, True):
    hosmc.simulate(P, C, specialize=spec, **kw)
    ts = []
    for _ in range(7):
        t0 = time.perf_counter(); hosmc.simulate(P, C, specialize=spec, **kw); ts.append(time.perf_counter() - t0)
    out["single_specialized" if spec else "single"] = min(ts)
setups = [prepare(P.with_true(mc=0.7 + 0.6 * i / 999), C, **(kw | {"T": 1.0, "Ts": 1e-3})) for i in range(1000)]
run_batch(setups[:10], specialize=True)
ts = []
for _ in range(2):
    t0 = time.perf_counter(); run_batch(setups, specialize=True); ts.append(time.perf_counter() - t0)
out["batch"] = min(ts)
print(json.dumps(out))
"""


def run(src: str, reference: str = "") -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=src, AB_REFERENCE=reference)
    p = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    return json.loads(p.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--reference", choices=("setpoint", "sine"), default="setpoint")
    a = ap.parse_args()
    ref = "" if a.reference == "setpoint" else a.reference
    run(a.old, ref), run(a.new, ref)  # compile and fill both trees' numba caches first
    ratios: dict[str, list[float]] = {}
    for r in range(a.rounds):
        pair = (a.old, a.new) if r % 2 == 0 else (a.new, a.old)
        got = {src: run(src, ref) for src in pair}
        for k in got[a.old]:
            ratios.setdefault(k, []).append(got[a.new][k] / got[a.old][k])
    print(json.dumps({k: {"median_ratio": statistics.median(v), "ratios": v} for k, v in ratios.items()}, indent=1))


if __name__ == "__main__":
    main()
