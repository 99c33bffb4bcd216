"""Item 4c: the real-time loop over UDP on loopback (``hosmc hil``), at 1 kHz and 10 kHz.

The plant side (:class:`hosmc.hil.PlantServer`) runs in this process; the controller side
(:class:`hosmc.hil.ControlClient` with a :class:`hosmc.realtime.RealtimeController`, APID-TOSMC) runs in a
child process, as ``hosmc hil control`` would, so the two sides do not share an interpreter. The scenario
is the paper's setpoint case at ``Ts = 1e-3`` and ``1e-4`` s for ``--duration`` seconds (default 10).

Two timeouts per rate:

* ``lock-step``: a timeout of 1 s, which only a lost packet reaches; every sample waits for its control, so
  the trajectory is checked to equal :func:`hosmc.simulate`'s bit for bit, and the timing shows as
  deadline misses and jitter;
* ``deadline``: a timeout of one period ``Ts``; a control later than that is replaced by the fallback
  (``hold``), so the lost share is what a target with a hard deadline would see here.

The machine's load average is recorded before and after each run: the machine is shared, and the figures
depend on what else runs.

Usage::

    python -m benchmarks.hil [--duration 10]     # prints the JSON result as its last line
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from typing import Any

import numpy as np

from .common import ROOT, emit

SCENARIO = ROOT / "scenarios" / "setpoint.toml"
RATES_HZ = (1000, 10000)

_CHILD = """
import json, os, sys
from hosmc.hil import ControlClient
from hosmc.scenario_io import load
path, horizon, Ts, port = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
sc = load(path, horizon=horizon, overrides={"scenario.Ts": Ts})
client = ControlClient(sc, "apid_tosmc", plant=("127.0.0.1", port), token=os.environ["HOSMC_HIL_BENCH_TOKEN"],
                       startup_timeout=300.0, idle_timeout=30.0)
print(json.dumps(client.run().as_dict()))
"""


def _us(s: dict[str, float]) -> dict[str, float]:
    return {k: (v * 1e6 if k != "n" else v) for k, v in s.items()}


def one_run(Ts: float, duration: float, timeout: float, mode: str) -> dict[str, Any]:
    """One loopback run; the plant here, the controller in a child process."""
    from hosmc.hil import PlantServer
    from hosmc.scenario_io import load

    sc = load(SCENARIO, horizon=duration, overrides={"scenario.Ts": Ts})
    server = PlantServer(sc, "apid_tosmc", timeout=timeout, startup_timeout=300.0)
    port = server.address[1]
    child = subprocess.Popen(
        [sys.executable, "-c", _CHILD, str(SCENARIO), repr(duration), repr(Ts), str(port)],
        stdout=subprocess.PIPE, text=True, cwd=ROOT,
        env={**os.environ, "HOSMC_HIL_BENCH_TOKEN": server.token},  # not on the command line, which others can read
    )  # fmt: skip
    try:
        run = server.run()
    finally:
        server.close()
    out, _ = child.communicate(timeout=120)
    rep = json.loads(out.strip().splitlines()[-1])
    st = run.stats
    row: dict[str, Any] = {
        "rate_hz": round(1.0 / Ts),
        "Ts": Ts,
        "mode": mode,
        "timeout_s": timeout,
        "samples": st.samples,
        "deadline_misses": st.deadline_misses,
        "miss_share": st.miss_share,
        "jitter_us": _us(st.jitter),
        "latency_us": _us(st.latency),
        "compute_us": _us(st.compute),
        "plant_work_us": _us(st.plant),
        "lost": st.lost,
        "lost_share": st.lost / st.samples,
        "late": st.late,
        "rejected": {k: v for k, v in st.rejected.items() if v},
        "load_before": list(st.load_before),
        "load_after": list(st.load_after),
        "wall_s": st.wall_s,
        "status": str(run.result.status),
        "controller_measurements": rep["measurements"],
    }
    if st.lost == 0:
        ref = sc.run("apid_tosmc")
        row["equals_simulate"] = bool(
            all(np.array_equal(run.result[s], ref[s]) for s in ("x", "x_dot", "u", "u_applied"))
        )
    return row


def main(duration: float) -> dict[str, Any]:
    runs = []
    for hz in RATES_HZ:
        Ts = 1.0 / hz
        for mode, timeout in (("lock-step", 1.0), ("deadline", Ts)):
            print(f"[hil] {hz} Hz, {mode}, {duration:g} s ...", file=sys.stderr, flush=True)
            runs.append(one_run(Ts, duration, timeout, mode))
    return {
        "duration_s": duration,
        "controller": "APID-TOSMC",
        "scenario": "setpoint",
        "cores": os.cpu_count(),
        "runs": runs,
        "note": "plant in the parent process, controller in a child; loopback UDP; GC off in the plant's paced loop",
    }


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 s runs instead of --duration")
    ap.add_argument("--duration", type=float, default=10.0, help="length of each run [s] (at most 10)")
    a = ap.parse_args()
    emit(main(2.0 if a.quick else a.duration))
