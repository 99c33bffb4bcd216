"""Studies of the 3-DOF surface vessel (``scenarios/vessel/move.toml``): ``hosmc sweep`` and ``hosmc tune``.

The vessel is a plant of another structure than the arm (general form, an input map that is not symmetric,
three channels, forces limited). A sweep's run is the single run of its draw, metric for metric and channel by
channel; the tune's best is the cost of single runs with its parameters, and it is written as a scenario
override that gives those laws. Tiny studies (T = 0.2 s at Ts = 2 ms).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from hosmc.metrics import NORM_ROW, evaluate_channels
from hosmc.study import load_study, run_sweep
from hosmc.vector_loop import run_vector

ROOT = Path(__file__).resolve().parents[1]
MOVE = ROOT / "scenarios" / "vessel" / "move.toml"

SHORT = """
[set.scenario]
T = 0.2
Ts = 0.002
[set.metrics]
chattering_window = [0.1, 0.2]
"""


def _doc(body: str, mode: str = "grid", extra: str = "") -> str:
    return f'[study]\nname = "vessel_study"\nbase = "{MOVE}"\nmode = "{mode}"\n{extra}{SHORT}{body}'


GRID = """
[[vary]]
key = "controllers.smc.K.2"
values = [0.5, 2.0]
[[vary]]
key = "plant.true.m"
values = [23.8, 30.0]
"""


def test_a_vessel_sweep_run_is_the_single_run_of_its_draw(tmp_path: Path) -> None:
    """Every run of a grid over the heading channel's gain and the true mass: the sweep's metrics (each
    channel's and the norm row's) are those of the scenario of its draw run alone; the heading's gain changes
    the heading's error, the mass every channel's."""
    p = tmp_path / "study.toml"
    p.write_text(_doc(GRID, extra='controllers = ["smc"]\n'))
    study = load_study(p)
    assert study.channels == ("x", "y", "psi") and study.n_runs == 4
    res = run_sweep(study, tmp_path / "out", progress=False, plots=False, workers=1)
    t = pq.read_table(res.runs).to_pydict()
    for r in range(study.n_runs):
        sc = study.scenario(r)
        assert sc.laws["smc"][2].K == t["controllers.smc.K.2"][r] and sc.laws["smc"][0].K == 0.2
        assert float(sc.plant.params.m) == t["plant.true.m"][r]
        want = evaluate_channels(sc.run("smc"), sc.metrics)
        for row, metrics in want.items():
            for m, v in metrics.items():
                got = t[m if row == NORM_ROW else f"{m}.{row}"][r]
                assert (math.isnan(v) and math.isnan(got)) or got == v, (r, row, m, got, v)
    by = {(t["controllers.smc.K.2"][r], t["plant.true.m"][r]): r for r in range(study.n_runs)}
    assert t["IAE.psi"][by[0.5, 23.8]] != t["IAE.psi"][by[2.0, 23.8]]
    assert t["IAE.x"][by[0.5, 23.8]] != t["IAE.x"][by[0.5, 30.0]]


TUNE = """
[[vary]]
key = "plant.true.m"
dist = "uniform"
low = 22.0
high = 28.0

[tune]
controller = "super_twisting"
budget = 4
batch = 2
sampler = "tpe"
seed = 3
penalty = 10.0

[tune.cost]
IAE.psi = 1.0
IAE.x = 0.5

[tune.params."lam.2"]
low = 1.0
high = 10.0

[tune.params.alpha]
low = 0.5
high = 4.0
"""


def test_a_vessel_tune_best_is_the_cost_of_single_runs_with_its_params(tmp_path: Path) -> None:
    """The tune over the heading's surface slope and every channel's alpha: its best train cost is the cost
    (heading's IAE + half the surge position's, aggregated as the spec says) of the single runs of its draws with the
    best parameters, no worse than the start's; best.toml gives those laws."""
    pytest.importorskip("optuna")
    import tomllib

    from hosmc.scenario_io import load
    from hosmc.study import tune as tm
    from hosmc.study.tune_cost import candidate_cost
    from hosmc.study.tune_spec import parse_tune

    doc = tomllib.loads(_doc(TUNE, mode="monte_carlo", extra="samples = 2\n"))
    spec = parse_tune(doc, str(tmp_path / "study.toml"), tmp_path)
    res = tm.tune(spec, tmp_path / "t", plots=False)
    assert res.n_trials == 4 and set(res.best_params) == {"lam.2", "alpha"}
    best = res.best_params
    status, metrics = [], {"IAE.psi": [], "IAE.x": []}
    for j in range(spec.train.n_samples):
        sc = spec.train.scenario(j)
        laws = sc.laws["super_twisting"]
        laws = tuple(dataclasses.replace(law, alpha=best["alpha"], **({"lam": best["lam.2"]} if i == 2 else {}))
                     for i, law in enumerate(laws))  # fmt: skip
        run = run_vector(dataclasses.replace(sc.setup("super_twisting"), laws=laws))
        want = evaluate_channels(run, sc.metrics)
        status.append(0 if run.ok else 1)
        metrics["IAE.psi"].append(want["psi"]["IAE"])
        metrics["IAE.x"].append(want["x"]["IAE"])
    cost, _ = candidate_cost(spec, np.array(status), {k: np.array(v) for k, v in metrics.items()})
    assert res.train_cost == cost
    assert res.train_cost <= res.start_train_cost
    sc = load(res.best_toml)
    assert [law.lam for law in sc.laws["super_twisting"]] == [2.0, 2.0, best["lam.2"]]
    assert {law.alpha for law in sc.laws["super_twisting"]} == {best["alpha"]}
