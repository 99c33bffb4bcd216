"""``hosmc tune`` of the estimator on a plant with several axes: ``estimator.L`` tunes the Levant differentiator's
``L`` of every channel, ``estimator.L.I`` of channel ``I`` only, with the rules of the controller's per-channel
names checked when the study is loaded; a candidate's values reach each channel's estimator, and the best is
written back into ``best.toml``.

The two-link arm's payload scenario with output feedback, shortened to 0.2 s at Ts = 2 ms (as
tests/test_vector_studies.py), two draws: the arm's kernels are the only real cost.
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest

from hosmc import cli
from hosmc.metrics import NORM_ROW, evaluate_channels
from hosmc.realism import Estimator
from hosmc.scenario import ScenarioError
from hosmc.study.tune_cost import _RunSet, evaluate_candidates
from hosmc.study.tune_spec import parse_tune

ROOT = Path(__file__).resolve().parents[1]
PAYLOAD = ROOT / "scenarios" / "arm" / "payload.toml"

HEAD = """
[study]
name = "arm_est"
base = "base.toml"
mode = "monte_carlo"
samples = 2

[set.scenario]
T = 0.2
Ts = 0.002
[set.plant]
true = { t_p = 0.05 }
[set.metrics]
event_time = 0.1
chattering_window = [0.1, 0.2]

[[vary]]
key = "plant.true.m_p"
dist = "uniform"
low = 0.2
high = 0.8

[tune]
controller = "smc"
budget = 4
batch = 2
seed = 1
penalty = 10.0

[tune.cost]
IAE = 1.0

[tune.params.K]
low = 10.0
high = 60.0
"""

#: the base scenario's estimator (the payload scenario with output feedback): one table for every channel (L = 40
#: on both joints) ...
ONE = """
[estimator]
kind = "levant"
order = 2
L = 40.0
"""

#: ... or one per channel: L = 40 on joint 1, L = 80 on joint 2
EACH = """
[[estimator]]
kind = "levant"
order = 2
L = 40.0
[[estimator]]
kind = "levant"
order = 2
L = 80.0
"""

L_ALL = """
[tune.params.estimator.L]
low = 5.0
high = 500.0
log = true
"""

L_1 = """
[tune.params.estimator.L.1]
low = 5.0
high = 500.0
log = true
"""


def write_study(d: Path, base: str, study: str) -> Path:
    """``d/study.toml`` holding ``study``, over ``d/base.toml``: ``base`` over the payload scenario (``d`` made)."""
    d.mkdir(parents=True, exist_ok=True)
    (d / "base.toml").write_text(f'base = "{PAYLOAD}"\n{base}')
    (d / "study.toml").write_text(study)
    return d / "study.toml"


def _write(tmp_path: Path, est: str, params: str, head: str = HEAD) -> Path:
    """The study file (and its base scenario, ``est`` over the payload scenario) in ``tmp_path``."""
    return write_study(tmp_path, est, head + params)


def _spec(tmp_path: Path, est: str, params: str, head: str = HEAD):
    path = _write(tmp_path, est, params, head)
    return parse_tune(tomllib.loads(path.read_text()), str(path), tmp_path)


def test_estimator_names_tune_every_channel_or_one(tmp_path: Path) -> None:
    spec = _spec(tmp_path, ONE, L_ALL)
    assert [p.name for p in spec.params] == ["K", "estimator.L"] and spec.start == {"K": 30.0, "estimator.L": 40.0}
    spec = _spec(tmp_path, EACH, L_1 + L_1.replace(".L.1]", ".L.0]"))
    assert [p.name for p in spec.params] == ["K", "estimator.L.1", "estimator.L.0"]
    assert spec.start == {"K": 30.0, "estimator.L.1": 80.0, "estimator.L.0": 40.0}
    # the quoted form names the same parameter
    assert [p.name for p in _spec(tmp_path, EACH, L_1.replace("L.1]", '"L.1"]')).params] == ["K", "estimator.L.1"]


KIND_NONE_1 = EACH.replace('kind = "levant"\norder = 2\nL = 80.0', 'kind = "none"')


@pytest.mark.parametrize(
    ("est", "params", "key", "problem", "value"),
    [
        # a channel the plant does not have
        (ONE, L_1.replace(".L.1]", ".L.2]"), "tune.params.estimator.L.2", "channel must be an integer below 2", "'2'"),
        # a field that is not tunable (an integer), and one the estimator does not have
        (ONE, L_1.replace(".L.1]", ".order.1]"), "tune.params.estimator.order.1", "cannot be tuned", None),
        (ONE, L_1.replace(".L.1]", ".gain.1]"), "tune.params.estimator.gain.1", "is not a field of the estimator",
         None),
        # a channel whose estimator has no L
        (KIND_NONE_1, L_1, "tune.params.estimator.L.1", "the scenario's estimator of channel 1 is 'none', which has "
         "no L", "'none'"),
        (KIND_NONE_1, L_ALL, "tune.params.estimator.L", "the scenario's estimator of channel 1 is 'none'", "'none'"),
        # the same field for every channel and per channel, in either order (a quoted name comes first)
        (ONE, L_ALL + L_1, "tune.params.estimator.L.1", "is tuned both for every channel ('estimator.L') and per "
         "channel", None),
        (ONE, L_1.replace("estimator.L.1]", '"estimator.L.1"]') + L_ALL, "tune.params.estimator.L",
         "is tuned both for every channel ('estimator.L') and per channel", None),
        # one value for channels that start from different ones
        (EACH, L_ALL, "tune.params.estimator.L", "tunes one value for every channel, but the channels start from "
         "different values [40.0, 80.0]; tune estimator.L.0, estimator.L.1 instead", None),
        # a bound the estimator refuses, on the channel it tunes
        (ONE, L_1.replace("low = 5.0", "low = -5.0").replace("log = true", ""), "tune.params.estimator.L.1.low",
         "is refused by the estimator: L must be > 0", "-5.0"),
    ],
)  # fmt: skip
def test_a_bad_estimator_name_on_several_axes_is_one_line(
    tmp_path: Path, est: str, params: str, key: str, problem: str, value: str | None
) -> None:
    with pytest.raises(ScenarioError) as e:
        _spec(tmp_path, est, params)
    msg = str(e.value)
    assert e.value.key == key and f"key '{key}': " in msg and problem in msg and "\n" not in msg, msg
    if value is not None:
        assert f"(got {value})" in msg, msg


def test_the_controller_names_keep_their_rules(tmp_path: Path) -> None:
    """The controller's per-channel names go through the same checks (channel, start values, both)."""
    each_lam = "[controllers.smc]\nlam = [10.0, 20.0]\nK = 30.0\n"
    lam = "[tune.params.lam]\nlow = 1.0\nhigh = 50.0\n"
    with pytest.raises(ScenarioError, match=r"key 'tune.params.lam': tunes one value for every channel, but the "
                       r"channels start from different values \[10.0, 20.0\]; tune lam.0, lam.1 instead"):
        _spec(tmp_path, ONE + each_lam, lam)
    with pytest.raises(ScenarioError, match=r"key 'tune.params.lam.5': channel must be an integer below 2"):
        _spec(tmp_path, ONE, lam.replace("lam]", "lam.5]"))
    with pytest.raises(ScenarioError, match=r"key 'tune.params.K.0': is tuned both for every channel \('K'\)"):
        _spec(tmp_path, ONE, "[tune.params.K.0]\nlow = 1.0\nhigh = 50.0\n")


def test_a_study_may_not_vary_a_tuned_estimator_field(tmp_path: Path) -> None:
    vary = '\n[[vary]]\nkey = "estimator.L"\ndist = "uniform"\nlow = 30.0\nhigh = 50.0\n'
    head = HEAD.replace("\n[tune]\n", vary + "\n[tune]\n")
    with pytest.raises(ScenarioError) as e:
        _spec(tmp_path, ONE, L_1, head)
    assert e.value.key == "vary.1.key" and "varies a parameter that is tuned" in str(e.value), str(e.value)


def test_a_channel_name_on_a_plant_with_one_axis_is_one_line(tmp_path: Path) -> None:
    from test_tune_spec import EST

    doc = tomllib.loads(EST)
    doc["tune"]["params"] = {"estimator": {"L": {"0": {"low": 10.0, "high": 1e4}}}}
    with pytest.raises(ScenarioError) as e:
        parse_tune(doc, "study.toml", tmp_path)
    assert e.value.key == "tune.params.estimator.L.0" and "the scenario's plant has one axis (tune 'estimator.L' " \
        "itself)" in str(e.value), str(e.value)  # fmt: skip


def test_the_command_refuses_a_bad_channel_in_one_line_with_exit_2(tmp_path: Path, capsys) -> None:
    path = _write(tmp_path, ONE, L_1.replace(".L.1]", ".L.7]"))
    assert cli.main(["tune", str(path), "--out", str(tmp_path / "t")]) == cli.EXIT_USAGE
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err and "'tune.params.estimator.L.7'" in err, err
    assert "(got '7')" in err and not (tmp_path / "t").exists(), err


def _direct(sc, controller: str, estimators: tuple[Estimator, ...], **law) -> dict:
    """The metrics of one scenario run with the given estimators (and law fields on every channel)."""
    from hosmc.vector_loop import run_vector

    setup = sc.setup(controller)
    laws = tuple(dataclasses.replace(x, **law) for x in setup.laws)
    return evaluate_channels(run_vector(dataclasses.replace(setup, laws=laws, estimators=estimators)), sc.metrics)


def test_a_candidates_estimator_values_reach_each_channel(tmp_path: Path) -> None:
    """A candidate's L of channel 1 (and one of every channel) is the L of that channel's differentiator in
    its runs: the metrics of a direct run with those estimators, bit for bit."""
    spec = _spec(tmp_path, EACH, L_1)
    runs = _RunSet.of(spec.train, "smc")
    one, start = evaluate_candidates(spec, runs, [{"K": 25.0, "estimator.L.1": 300.0}, dict(spec.start)], workers=1,
                                     hf_share=True)  # fmt: skip
    assert not np.array_equal(one.metrics["IAE.q2"], start.metrics["IAE.q2"])  # L changes the runs
    spec_all = _spec(tmp_path, ONE, L_ALL)
    every, = evaluate_candidates(spec_all, _RunSet.of(spec_all.train, "smc"), [{"K": 25.0, "estimator.L": 300.0}],
                                 workers=1, hf_share=True)  # fmt: skip
    for j in range(spec.train.n_samples):
        sc = spec.train.scenario(j)
        assert [e.L for e in sc.estimator] == [40.0, 80.0]
        want = _direct(sc, "smc", (sc.estimator[0], dataclasses.replace(sc.estimator[1], L=300.0)), K=25.0)
        sc_all = spec_all.train.scenario(j)
        want_all = _direct(sc_all, "smc", (dataclasses.replace(sc_all.estimator[0], L=300.0),) * 2, K=25.0)
        for got, ref in ((one, want), (every, want_all)):
            assert got.status[j] == 0
            for row, metrics in ref.items():
                for m, v in metrics.items():
                    col = m if row == NORM_ROW else f"{m}.{row}"
                    g = got.metrics[col][j]
                    assert (np.isnan(v) and np.isnan(g)) or g == v, (j, col, g, v)


@pytest.mark.parametrize(("est", "params"), [(EACH, L_1), (ONE, L_ALL)], ids=["per_channel", "every_channel"])
def test_tune_writes_the_best_estimator_back(tmp_path: Path, capsys, est: str, params: str) -> None:
    """``hosmc tune`` end to end: the trials name the estimator's parameter, best.toml carries the best values
    on the channels they tune (the others keep theirs) and loads as a scenario that runs them."""
    pytest.importorskip("optuna")
    from hosmc.scenario_io import load

    path = _write(tmp_path, est, params)
    out = tmp_path / "t"
    assert cli.main(["tune", str(path), "--out", str(out), "--workers", "1", "--no-plots", "--no-progress"]) == 0
    summary = __import__("json").loads((out / "summary.json").read_text())
    best = summary["best_params"]
    name = "estimator.L.1" if est is EACH else "estimator.L"
    assert set(best) == {"K", name} and name in (out / "trials.csv").read_text().splitlines()[0]
    assert name in (out / "summary.md").read_text()
    doc = tomllib.loads((out / "best.toml").read_text())
    sc = load(out / "best.toml")
    if est is EACH:  # an array of one complete table per channel: channel 0 keeps its L
        assert doc["estimator"] == [{"kind": "levant", "order": 2, "L": 40.0},
                                    {"kind": "levant", "order": 2, "L": best[name]}]  # fmt: skip
        assert [e.L for e in sc.estimator] == [40.0, best[name]]
    else:  # the one table, merged over the base's
        assert doc["estimator"] == {"L": best[name]} and [e.L for e in sc.estimator] == [best[name]] * 2
    assert all(e.kind == "levant" for e in sc.estimator) and [law.K for law in sc.laws["smc"]] == [best["K"]] * 2
    assert cli.main(["run", str(out / "best.toml"), "--out", str(tmp_path / "run"), "--no-plots", "-q"]) == 0
    assert capsys.readouterr().err == ""


def test_a_dask_tuning_run_of_estimator_candidates_equals_the_local_one(tmp_path: Path) -> None:
    """Per-channel estimator candidates on a two-worker cluster: the local evaluation, bit for bit, in chunks
    that cut the candidates; and a whole tuning run gives the local run's trials and files."""
    pytest.importorskip("optuna")
    pytest.importorskip("dask.distributed")
    from dask.distributed import LocalCluster

    from hosmc.study import executors, tune_cost
    from hosmc.study import tune as tm

    spec = _spec(tmp_path, EACH, L_1)
    runs = _RunSet.of(spec.train, "smc")
    cands = [{"K": 25.0, "estimator.L.1": 300.0}, {"K": 40.0, "estimator.L.1": 8.0}, dict(spec.start)]
    loc = evaluate_candidates(spec, runs, cands, workers=1)
    ref = tm.tune(spec, tmp_path / "local", plots=False, workers=1)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as c:
        with executors.DaskPool(c.scheduler_address) as pool:
            got = evaluate_candidates(spec, runs, cands, dask=tune_cost.DaskCandidates(pool, 2))
        res = tm.tune(spec, tmp_path / "dask", plots=False, backend="dask", scheduler=c.scheduler_address)
    for a, b in zip(loc, got, strict=True):
        assert a.cost == b.cost and np.array_equal(a.run_costs, b.run_costs)
        for m in a.metrics:
            assert np.array_equal(a.metrics[m], b.metrics[m], equal_nan=True), m
    assert res.trial_values == ref.trial_values and res.best_params == ref.best_params
    assert len(set(ref.trial_values)) > 1  # the sampler moved
    for name in ("trials.csv", "best.toml", "summary.json"):
        assert (res.out / name).read_bytes() == (ref.out / name).read_bytes(), name
