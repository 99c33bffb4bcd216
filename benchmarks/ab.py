"""A/B: the loop of two source trees, side by side in alternating processes, as ratios new / old.

Usage::

    python -m benchmarks.ab OLD_SRC NEW_SRC [--rounds 4] [--reference sine] [--same-process]
                            [--controller NAME] [--estimator-order N]

Each round runs one child process per tree (their order alternating), each timing the paper's setpoint
run (100,000 steps, best of 7) in the default loop (``single``: specialised to the plant and controller and
cached on disk; asked for as ``specialize=True``, which older trees also take to mean the specialised loop) and
in the first-class loop (``single_first_class``: ``specialize=False``), and a batch of 1,000 such runs of 1 s on
all cores (best of 2); ``--reference sine`` tracks ``x_d = 0.5 sin 2t`` instead of the set-point 0 (what a
reference of sines costs). ``--controller`` runs another registered controller than APID-TOSMC, and
``--estimator-order N`` puts a Levant differentiator of order ``N`` (L = 2000) in the estimator stage. The
figure is the median over rounds of the per-round ratio. Used to measure what a change to the loop costs
before it lands (a tree is a ``src`` directory, e.g. of a ``git worktree``).

``--same-process`` (for a loaded machine, where load moves between processes by more than the change):
one child imports both trees, each copied under another package name (the package imports itself
relatively; both copies compile afresh, since code loaded from numba's disk cache is not inlined into the
specialised loop), and times the two single runs alternately, ``--rounds`` times each (default 20). The tree
compiled second runs a few % slower even against the same code, so this is done in both orders and the figure
is the geometric mean of the two median per-round ratios. The batch is not timed in this mode.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys

#: The timed run, for both child scripts: ``case(h)`` gives plant, controller and ``simulate`` keywords of the
#: hosmc package ``h`` (a tree), as the environment chooses them.
CASE = r"""
import math, os
def case(h):
    kw = dict(x0=(math.pi / 8, 0.0), T=10.0, Ts=1e-4, rho=h.Signal(offset=1.0, sines=(h.Sine(1.0, math.pi / 2),)),
              d_u=h.pulse(1000.0, 2.5))
    if os.environ.get("AB_REFERENCE") == "sine":
        kw["reference"] = h.sine(0.5, 2.0)
    if int(os.environ["AB_EST_ORDER"]):
        kw["estimator"] = h.realism.Estimator("levant", order=int(os.environ["AB_EST_ORDER"]), L=2000.0)
    return h.inverted_pendulum(), h.make_controller(os.environ["AB_CONTROLLER"]), kw
"""

CHILD = CASE + r"""
import json, math, os, time
import hosmc
from hosmc.batch import run_batch
from hosmc.simulator import prepare
P, C, kw = case(hosmc)
out = {}
for spec in (True, False):
    hosmc.simulate(P, C, specialize=spec, **kw)
    ts = []
    for _ in range(7):
        t0 = time.perf_counter(); hosmc.simulate(P, C, specialize=spec, **kw); ts.append(time.perf_counter() - t0)
    out["single" if spec else "single_first_class"] = min(ts)
setups = [prepare(P.with_true(mc=0.7 + 0.6 * i / 999), C, **(kw | {"T": 1.0, "Ts": 1e-3})) for i in range(1000)]
run_batch(setups[:10], specialize=True)
ts = []
for _ in range(2):
    t0 = time.perf_counter(); run_batch(setups, specialize=True); ts.append(time.perf_counter() - t0)
out["batch"] = min(ts)
print(json.dumps(out))
"""


def run(src: str, reference: str = "", controller: str = "apid_tosmc", est_order: int = 0) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=src, AB_REFERENCE=reference, AB_CONTROLLER=controller,
               AB_EST_ORDER=str(est_order))
    p = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    return json.loads(p.stdout.strip().splitlines()[-1])


SAME_PROCESS_CHILD = CASE + r"""
import json, math, os, shutil, statistics, sys, tempfile, time
old, new, rounds, first = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
tmp = tempfile.mkdtemp(prefix="hosmc_ab_")
for name, src in (("old", old), ("new", new)):  # both copied: both compile afresh (a disk cache changes inlining)
    shutil.copytree(os.path.join(src, "hosmc"), os.path.join(tmp, f"hosmc_ab_{name}"),
                    ignore=shutil.ignore_patterns("__pycache__"))
sys.path.insert(0, tmp)
import importlib
order = (first, "new" if first == "old" else "old")  # which tree is imported and compiled first
trees = {n: importlib.import_module(f"hosmc_ab_{n}") for n in order}
out = {}
for spec in (True, False):
    kws = {}
    for name in order:
        kws[name] = case(trees[name])
        trees[name].simulate(kws[name][0], kws[name][1], specialize=spec, **kws[name][2])
    ts = {"old": [], "new": []}
    for r in range(rounds):
        for name in (("old", "new") if r % 2 == 0 else ("new", "old")):
            P, C, kw = kws[name]
            t0 = time.perf_counter(); trees[name].simulate(P, C, specialize=spec, **kw)
            ts[name].append(time.perf_counter() - t0)
    key = "single" if spec else "single_first_class"
    out[key] = {"median_ratio": statistics.median(a / b for a, b in zip(ts["new"], ts["old"])),
                "ratio_of_minima": min(ts["new"]) / min(ts["old"]), "old_min_s": min(ts["old"]),
                "new_min_s": min(ts["new"])}
shutil.rmtree(tmp)
print(json.dumps(out))
"""


def same_process(old: str, new: str, rounds: int, reference: str, controller: str = "apid_tosmc",
                 est_order: int = 0) -> dict:
    """Both orders of import and compilation (the tree compiled second runs a few % slower even when the two
    are the same code): the figure is the geometric mean of the two orders' median ratios."""
    env = dict(os.environ, AB_REFERENCE=reference, AB_CONTROLLER=controller, AB_EST_ORDER=str(est_order))
    env.pop("PYTHONPATH", None)
    got = {}
    for first in ("old", "new"):
        cmd = [sys.executable, "-c", SAME_PROCESS_CHILD, os.path.abspath(old), os.path.abspath(new), str(rounds), first]
        p = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
        got[first] = json.loads(p.stdout.strip().splitlines()[-1])
    return {
        k: {"median_ratio": math.sqrt(got["old"][k]["median_ratio"] * got["new"][k]["median_ratio"]),
            "old_compiled_first": got["old"][k], "new_compiled_first": got["new"][k]}
        for k in got["old"]
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--rounds", type=int)
    ap.add_argument("--reference", choices=("setpoint", "sine"), default="setpoint")
    ap.add_argument("--same-process", action="store_true")
    ap.add_argument("--controller", default="apid_tosmc", help="a registered controller name")
    ap.add_argument("--estimator-order", type=int, default=0, choices=range(6), help="0: state feedback")
    a = ap.parse_args()
    ref = "" if a.reference == "setpoint" else a.reference
    case = (a.controller, a.estimator_order)
    if a.same_process:
        print(json.dumps(same_process(a.old, a.new, a.rounds or 20, ref, *case), indent=1))
        return
    a.rounds = a.rounds or 4
    run(a.old, ref, *case), run(a.new, ref, *case)  # compile and fill both trees' numba caches first
    ratios: dict[str, list[float]] = {}
    for r in range(a.rounds):
        pair = (a.old, a.new) if r % 2 == 0 else (a.new, a.old)
        got = {src: run(src, ref, *case) for src in pair}
        for k in got[a.old]:
            ratios.setdefault(k, []).append(got[a.new][k] / got[a.old][k])
    print(json.dumps({k: {"median_ratio": statistics.median(v), "ratios": v} for k, v in ratios.items()}, indent=1))


if __name__ == "__main__":
    main()
