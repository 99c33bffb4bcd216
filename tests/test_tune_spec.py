"""The ``[tune]`` table: strict validation (one line naming file, key and value), default search spaces,
and the held-out draws."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import pytest

from hosmc import cli
from hosmc.controllers import REGISTRY
from hosmc.resources import scenario_dir
from hosmc.scenario import ScenarioError
from hosmc.study.tune_spec import DEFAULT_SPACES, default_space, load_tune, parse_tune

MOTOR = (scenario_dir() / "motor" / "step.toml").resolve()

STUDY = f"""
[study]
name = "tiny_motor"
base = "{MOTOR.as_posix()}"
mode = "monte_carlo"
samples = 4
seed = 3

[set.scenario]
T = 2.0

[set.metrics]
chattering_window = [1.0, 2.0]
event_time = 2.0   # the base's 3 s lies beyond this horizon

[[vary]]
key = "plant.true.J"
dist = "relative"
pct = 30.0

[tune]
controller = "smc"
budget = 8
batch = 4
seed = 5
"""


def _write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _doc() -> dict:
    return tomllib.loads(STUDY)


def test_valid_study_takes_the_default_space(tmp_path: Path) -> None:
    spec = load_tune(_write(tmp_path, STUDY))
    assert spec.controller == "smc" and [p.name for p in spec.params] == list(DEFAULT_SPACES["smc"])
    assert spec.start == {"lam": 10.0, "K": 5.0, "k_s": 0.0}  # SMC's defaults: the base sets no gains
    assert spec.train.controllers == ("smc",) and spec.test.seed == 4 and spec.test.n_samples == 4
    assert spec.cost == {"IAE": 1.0} and spec.sampler == "cmaes"


BAD = [
    ({"tune": {"colour": 1}}, "tune.colour", "unknown key"),
    ({"tune": {"controller": "pid"}}, "tune.controller", "unknown controller"),
    ({"tune": {"budget": 0}}, "tune.budget", ">= 1"),
    ({"tune": {"batch": 1.5}}, "tune.batch", "integer"),
    ({"tune": {"sampler": "grid"}}, "tune.sampler", "'cmaes'"),
    ({"tune": {"aggregate": "median"}}, "tune.aggregate", "'mean_worst'"),
    ({"tune": {"aggregate": "cvar", "cvar_level": 1.0}}, "tune.cvar_level", "[0, 1)"),
    ({"tune": {"aggregate": "cvar", "worst_weight": 1.0}}, "tune.worst_weight", "belongs to"),
    ({"tune": {"worst_weight": -1.0}}, "tune.worst_weight", ">= 0"),
    ({"tune": {"penalty": 0.0}}, "tune.penalty", "> 0"),
    ({"tune": {"test_seed": 3}}, "tune.test_seed", "must differ"),
    ({"tune": {"cost": {"IAE": 1.0, "IAEE": 1.0}}}, "tune.cost.IAEE", "unknown metric"),
    ({"tune": {"cost": {"IAE": -1.0}}}, "tune.cost.IAE", ">= 0"),
    ({"tune": {"cost": {"IAE": 0.0}}}, "tune.cost", "at least one"),
    ({"tune": {"params": {"gain": {"low": 1.0, "high": 2.0}}}}, "tune.params.gain", "not a parameter"),
    ({"tune": {"params": {"switching": {"low": 1.0, "high": 2.0}}}}, "tune.params.switching", "an option"),
    ({"tune": {"params": {"K": {"low": 2.0, "high": 1.0}}}}, "tune.params.K.high", "> low"),
    ({"tune": {"params": {"K": {"low": 0.0, "high": 1.0, "log": True}}}}, "tune.params.K.low", "log scale"),
    ({"tune": {"params": {"K": {"low": 1.0}}}}, "tune.params.K.high", "required"),
    ({"tune": {"params": {"K": {"low": 1.0, "high": 2.0, "log": 1}}}}, "tune.params.K.log", "true or false"),
    ({"tune": {"params": {"K": {"low": -1.0, "high": 2.0}}}}, "tune.params.K.low", "refused by the controller"),
    ({"tune": {"params": {}}}, "tune.params", "names no parameter"),
    ({"tune": {"controller": "super_twisting", "params": {"v0": {"low": -1e308, "high": 1e308}}}},
     "tune.params.v0.high", "high - low must be a finite number"),
    ({"set": {"scenario": "x"}}, "set.scenario", "expected a table"),
    ({"set": {"plant": 1.0}}, "set.plant", "expected a table"),
    ({"study": {"controllers": ["apid_tosmc"]}}, "study.controllers", "must include"),
]


def _merge(doc: dict, over: dict) -> dict:
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(doc.get(k), dict) and k != "params":
            _merge(doc[k], v)
        else:
            doc[k] = v
    return doc


@pytest.mark.parametrize(("over", "key", "problem"), BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_tune_table_is_one_line_naming_the_key(tmp_path: Path, over: dict, key: str, problem: str) -> None:
    doc = _merge(_doc(), over)
    with pytest.raises(ScenarioError) as ei:
        parse_tune(doc, "study.toml", tmp_path)
    err = ei.value
    assert err.key == key and problem in err.problem, str(err)
    assert "\n" not in str(err) and str(err).startswith("study.toml: key ")


def test_a_grid_alone_has_no_held_out_set(tmp_path: Path) -> None:
    doc = _doc()
    doc["study"]["mode"] = "grid"
    doc["study"].pop("samples")
    doc["vary"] = [{"key": "plant.true.J", "values": [0.008, 0.012]}]
    with pytest.raises(ScenarioError, match="held-out") as ei:
        parse_tune(doc, "study.toml", tmp_path)
    assert ei.value.key == "vary"


def test_a_study_without_tune_table_is_refused(tmp_path: Path) -> None:
    doc = _doc()
    del doc["tune"]
    with pytest.raises(ScenarioError, match=r"\[tune\] table is required"):
        parse_tune(doc, "study.toml", tmp_path)


def test_cli_reports_a_bad_tune_table_in_one_line_with_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bad = _write(tmp_path, STUDY.replace('controller = "smc"', 'controller = "smc"\nsampler = "random"'))
    code = cli.main(["tune", str(bad), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.count("\n") == 0
    assert err.startswith("hosmc: error: ") and "tune.sampler" in err and "random" in err and str(bad) in err
    assert not (tmp_path / "out").exists()  # nothing written


@pytest.mark.parametrize("name", sorted(DEFAULT_SPACES))
def test_default_spaces_name_numeric_fields_and_bounds_the_controller_accepts(name: str) -> None:
    cls = REGISTRY[name]
    fields = {f.name for f in dataclasses.fields(cls)} - set(cls.OPTIONS)
    space = default_space(name)
    assert space and set(space) <= fields
    for p, (lo, hi, log) in space.items():
        assert lo < hi and (lo > 0.0 or not log), p
        for v in (lo, hi):
            dataclasses.replace(cls(), **{p: v})  # raises if the controller refuses a bound


def test_held_out_draws_are_disjoint_from_the_training_draws(tmp_path: Path) -> None:
    doc = _doc()
    doc["study"]["samples"] = 50
    doc["vary"].append({"key": "initial.x", "dist": "uniform", "low": -0.5, "high": 0.5})
    spec = parse_tune(doc, "study.toml", tmp_path, validate=False)
    train = {tuple(spec.train.sample_values(j).values()) for j in range(spec.train.n_samples)}
    test = {tuple(spec.test.sample_values(j).values()) for j in range(spec.test.n_samples)}
    assert len(train) == 50 and len(test) == 50
    assert train.isdisjoint(test)
    # not even one coordinate of a held-out draw equals a training one
    for i in range(2):
        assert {t[i] for t in train}.isdisjoint({t[i] for t in test})


def test_the_tune_extra_is_declared_and_named_when_missing(tmp_path: Path, monkeypatch, capsys) -> None:
    from hosmc._optional import EXTRA_OF

    with open(Path(__file__).parents[1] / "pyproject.toml", "rb") as fh:
        extras = tomllib.load(fh)["project"]["optional-dependencies"]
    assert {d.split(">=")[0] for d in extras["tune"]} == {"optuna", "cmaes", "tomli-w"}
    assert all(">=" in d for d in extras["tune"])  # lower bounds
    assert EXTRA_OF["optuna"] == EXTRA_OF["cmaes"] == EXTRA_OF["tomli_w"] == "tune"
    assert any(d.startswith("filelock>=") for d in extras["cli"]) and EXTRA_OF["filelock"] == "cli"
    monkeypatch.setitem(__import__("sys").modules, "optuna", None)  # as if it were not installed
    code = cli.main(["tune", str(_write(tmp_path, STUDY)), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 1
    assert err == "hosmc: error: optuna is not installed: pip install 'hosmc[tune]' (needed by 'hosmc tune')"
    assert not (tmp_path / "out").exists()


def test_huge_work_is_refused_with_its_estimate_before_any_draw_is_validated(tmp_path: Path, monkeypatch) -> None:
    """test_samples = 1e8 was accepted, then spent a day preparing and running the held-out draws."""
    from hosmc.study import spec as spec_mod
    from hosmc.study import tune_spec

    doc = _doc()
    doc["tune"]["test_samples"] = 10**8
    calls = {"n": 0}
    real = spec_mod.parse_scenario

    def counting(*a, **k):
        calls["n"] += 1
        return real(*a, **k)

    monkeypatch.setattr(spec_mod, "parse_scenario", counting)
    with pytest.raises(ScenarioError) as ei:
        parse_tune(doc, "study.toml", tmp_path)
    err = ei.value
    assert err.key == "tune.test_samples" and "\n" not in str(err), str(err)
    assert "2e+08 runs" in err.problem and "GiB" in err.problem and "--allow-large" in err.problem
    assert calls["n"] < 10  # refused before the 1e8 draws are parsed
    # the limits are the module's: a study above a lowered one is refused, and runs with allow_large
    small = _doc()
    work = tune_spec.TuneWork.of(8, 4, parse_tune(small, "study.toml", tmp_path).train,
                                 parse_tune(small, "study.toml", tmp_path).test)  # fmt: skip
    assert work.runs == 8 * 4 + 2 * (4 + 4) and work.prepared == 5 * 4 + 4
    monkeypatch.setattr(tune_spec, "MAX_TUNE_SAMPLES", work.samples - 1)
    with pytest.raises(ScenarioError, match="tune.budget.*above the limit"):
        parse_tune(_doc(), "study.toml", tmp_path)
    assert parse_tune(_doc(), "study.toml", tmp_path, allow_large=True).budget == 8


def test_cli_allow_large(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    big = _write(tmp_path, STUDY.replace("seed = 5", "seed = 5\ntest_samples = 100000000"))
    assert cli.main(["tune", str(big), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "simulated samples" in err and "--allow-large" in err
    assert not (tmp_path / "out").exists()


EST = STUDY + """
[set.estimator]
kind = "levant"
order = 2
L = 1000.0
"""


def _est_doc(params: dict) -> dict:
    doc = tomllib.loads(EST)
    doc["tune"]["params"] = params
    return doc


def test_estimator_L_is_tuned_with_the_controller(tmp_path: Path) -> None:
    spec = load_tune(_write(tmp_path, EST + """
[tune.params.K]
low = 0.1
high = 100.0
log = true

[tune.params.estimator.L]
low = 10.0
high = 1e5
log = true
"""))
    assert [(p.name, p.log) for p in spec.params] == [("K", True), ("estimator.L", True)]
    assert spec.start == {"K": 5.0, "estimator.L": 1000.0}  # the scenario's L, with the study's [set]


@pytest.mark.parametrize(
    ("params", "key", "problem"),
    [({"estimator": {"order": {"low": 1.0, "high": 3.0}}}, "tune.params.estimator.order", "cannot be tuned"),
     ({"estimator": {"gain": {"low": 1.0, "high": 3.0}}}, "tune.params.estimator.gain", "is not a field"),
     ({"estimator": {"L": {"low": 0.0, "high": 3.0}}}, "tune.params.estimator.L.low", "refused"),
     ({"estimator": {"L": 5.0}}, "tune.params.estimator", "one table per tuned field")],
)  # fmt: skip
def test_bad_estimator_params_name_the_key(tmp_path: Path, params: dict, key: str, problem: str) -> None:
    with pytest.raises(ScenarioError) as ei:
        parse_tune(_est_doc(params), "study.toml", tmp_path)
    assert ei.value.key == key and problem in ei.value.problem, str(ei.value)


def test_tuning_L_needs_a_levant_estimator(tmp_path: Path) -> None:
    doc = _doc()
    doc["tune"]["params"] = {"estimator": {"L": {"low": 10.0, "high": 1e4, "log": True}}}
    with pytest.raises(ScenarioError, match="the scenario's estimator is 'none'.*kind = 'levant'") as ei:
        parse_tune(doc, "study.toml", tmp_path)
    assert ei.value.key == "tune.params.estimator.L"


def test_a_controller_declares_its_space_where_it_is_defined(tmp_path: Path, monkeypatch) -> None:
    """Each built-in controller's space is its class's TUNE_SPACE; a new controller is one class and one
    registration, with nothing to add to the tuning code."""
    from hosmc.controllers import SMC

    assert set(DEFAULT_SPACES) >= {"apid_tosmc", "apid_sosmc", "atosmc", "smc", "super_twisting", "nested_hosm3",
                                   "qc_hosm3"}  # fmt: skip
    for name in DEFAULT_SPACES:
        assert default_space(name) == REGISTRY[name].TUNE_SPACE  # read from the class, no second table

    class NarrowSMC(SMC):
        NAME = "narrow_smc_for_tuning"
        TUNE_SPACE = {"K": (1.0, 20.0, True)}

    monkeypatch.setitem(REGISTRY, NarrowSMC.NAME, NarrowSMC)
    doc = _doc()
    doc["tune"]["controller"] = NarrowSMC.NAME
    spec = parse_tune(doc, "study.toml", tmp_path)
    assert [(p.name, p.low, p.high, p.log) for p in spec.params] == [("K", 1.0, 20.0, True)]
    assert NarrowSMC.NAME in DEFAULT_SPACES
