"""The fair comparison's tuning: every controller gets the same training draws, cost and budget, and the
held-out draws it is judged on are never among them."""

from __future__ import annotations

import pytest

pytest.importorskip("optuna")

from hosmc._version import code_fingerprint  # noqa: E402
from hosmc.cli import main  # noqa: E402
from hosmc.paper import fair  # noqa: E402
from hosmc.paper.tuned import TRAIN_SEEDS, comparison_tuning, tune_all  # noqa: E402


@pytest.mark.parametrize("key", ["setpoint", "path_following"])
def test_every_controller_is_tuned_alike(key):
    specs = {n: comparison_tuning(key, n, budget=16) for n in fair.FAIR_CONTROLLERS}
    first = specs["apid_tosmc"]
    for name, s in specs.items():
        assert s.controller == name and s.budget == 16
        assert (s.cost, s.aggregate, s.worst_weight, s.penalty, s.sampler, s.batch, s.seed) == (
            first.cost, first.aggregate, first.worst_weight, first.penalty, first.sampler, first.batch, first.seed,
        )  # fmt: skip
        assert s.train.seed == TRAIN_SEEDS[key] and s.train.n_samples == first.train.n_samples
        assert s.train.vary == first.train.vary  # the same distributions, hence the same draws
    held = fair.heldout_study(key)
    assert held.seed != TRAIN_SEEDS[key]
    assert specs["smc"].train.vary == held.vary  # the held-out study's distribution, other draws


def test_training_draws_are_not_held_out_draws():
    """No training draw of the comparison's tuning repeats a held-out draw, in any drawn coordinate."""
    tr = comparison_tuning("setpoint", "smc", budget=4).train
    held = fair.heldout_study("setpoint")
    train_vals = [tr.sample_values(j) for j in range(tr.n_samples)]
    held_vals = [held.sample_values(j) for j in range(held.n_samples)]
    assert set(train_vals[0]) == set(held_vals[0]) and len(train_vals[0]) == 6
    for key in train_vals[0]:
        a = {v[key] for v in train_vals}
        b = {v[key] for v in held_vals}
        assert len(a) == len(train_vals) and not (a & b), key


def test_tune_all_gives_the_comparison_its_parameters(tmp_path):
    spec = tune_all(tmp_path, keys=("setpoint",), budget=2, controllers=("smc", "super_twisting"))
    assert set(spec.params["setpoint"]) == {"smc", "super_twisting"}
    assert spec.training_seeds == {"setpoint": TRAIN_SEEDS["setpoint"]}
    # keyed by the code: another version of the laws tunes afresh beside it, never resumes it
    assert (tmp_path / code_fingerprint()[:12] / "setpoint" / "smc" / "best.toml").is_file()
    # the held-out comparison refuses the training draws
    with pytest.raises(Exception, match="seed"):
        fair.compare_on_heldout(
            fair.with_draws(fair.heldout_study("setpoint"), seed=TRAIN_SEEDS["setpoint"], samples=2),
            spec.params["setpoint"], training_seed=TRAIN_SEEDS["setpoint"],
        )  # fmt: skip


def test_tuned_budget_needs_tuned(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path / "x"), "--tuned-budget", "4"]) == 2
    assert "--tuned-budget needs --tuned" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_second_budget_retunes_only_its_controllers(tmp_path):
    """The second budget tunes the named controller again in its own directory with its trials; the others
    keep the tuning of the first budget (the same best.toml, resumed, not repeated)."""
    from hosmc.paper.tuned import budget_text, tune_budgets

    specs = tune_budgets(
        tmp_path, keys=("setpoint",), budget=2, second={"smc": 3}, controllers=("smc", "super_twisting")
    )
    assert len(specs) == 2
    first, second = specs
    assert first.budget == "equal" and second.budget == budget_text({"smc": 3}) + " trials, the others 2"
    assert second.budget == "smc 3 (1 per parameter) trials, the others 2" and "smc 3" in second.label
    root = tmp_path / code_fingerprint()[:12] / "setpoint"
    assert (root / "smc@3" / "best.toml").is_file() and (root / "smc" / "best.toml").is_file()
    assert second.params["setpoint"]["super_twisting"] == first.params["setpoint"]["super_twisting"]
    # a second budget equal to the first is the same comparison: one spec
    assert len(tune_budgets(tmp_path, keys=("setpoint",), budget=2, second={"smc": 2}, controllers=("smc",))) == 1
