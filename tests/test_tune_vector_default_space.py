"""The default search space on a plant with several axes (no ``[tune.params]``): each field of the controller's
``TUNE_SPACE`` is one dimension for every channel where the channels start from one value, else one per channel,
each from its own start, through the checks of the explicit names (``hosmc.study.tune_spec._Group``); never one
channel's start taken for every channel. A study that writes the same names and bounds is the same tuning run.

The two-link arm's payload scenario, state feedback, shortened as in tests/test_tune_vector_estimator.py.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest
from test_tune_vector_estimator import HEAD
from test_tune_vector_estimator import write_study as _write

from hosmc import cli
from hosmc.controllers import SMC
from hosmc.study.tune_spec import default_space, parse_tune

#: HEAD without its [tune.params]: the controller's default space
NO_PARAMS = HEAD.replace("\n[tune.params.K]\nlow = 10.0\nhigh = 60.0\n", "\n")
#: the payload scenario with a different lam per joint (K agrees: 30 on both)
LAM_EACH = "[controllers.smc]\nlam = [10.0, 20.0]\n"


def _spec(path: Path):  # noqa: ANN202
    return parse_tune(tomllib.loads(path.read_text()), str(path), path.parent)


def _explicit(names: list[str]) -> str:
    """``[tune.params]`` with the default space's bounds of ``smc`` under ``names`` (``lam.0`` takes lam's)."""
    space = default_space("smc")
    out = []
    for n in names:
        lo, hi, log = space[n.split(".")[0]]
        out.append(f'[tune.params."{n}"]\nlow = {float(lo)!r}\nhigh = {float(hi)!r}\nlog = {str(log).lower()}\n')
    return "\n".join(out)


def test_a_field_is_tuned_per_channel_where_the_channels_start_apart(tmp_path: Path) -> None:
    space = default_space("smc")
    assert list(space) == ["lam", "K", "k_s"]
    spec = _spec(_write(tmp_path / "each", LAM_EACH, NO_PARAMS))
    assert [p.name for p in spec.params] == ["lam.0", "lam.1", "K", "k_s"]
    assert spec.start == {"lam.0": 10.0, "lam.1": 20.0, "K": 30.0, "k_s": SMC().k_s}
    for p in spec.params:
        assert (p.low, p.high, p.log) == space[p.name.split(".")[0]]
    # where the joints agree (the payload scenario's lam = 10 on both), one dimension from that value
    spec = _spec(_write(tmp_path / "one", "", NO_PARAMS))
    assert [p.name for p in spec.params] == ["lam", "K", "k_s"]
    assert spec.start == {"lam": 10.0, "K": 30.0, "k_s": SMC().k_s}


def test_the_default_space_is_the_tuning_run_of_the_same_explicit_names(tmp_path: Path, capsys) -> None:
    """The default space and a [tune.params] of the same names and bounds: the same parameters, starts and hash,
    and ``hosmc tune`` gives the same trials and best.toml, bit for bit; best.toml writes lam per joint."""
    pytest.importorskip("optuna")
    by_default = _write(tmp_path / "a", LAM_EACH, NO_PARAMS)
    explicit = _write(tmp_path / "b", LAM_EACH, NO_PARAMS + _explicit(["lam.0", "lam.1", "K", "k_s"]))
    a, b = _spec(by_default), _spec(explicit)
    assert a.params == b.params and a.start == b.start and a.hash == b.hash
    outs = []
    for path in (by_default, explicit):
        out = path.parent / "t"
        assert cli.main(["tune", str(path), "--out", str(out), "--workers", "1", "--no-plots", "--no-progress"]) == 0
        outs.append(out)
    assert (outs[0] / "trials.csv").read_bytes() == (outs[1] / "trials.csv").read_bytes()
    best = [tomllib.loads((o / "best.toml").read_text()) for o in outs]
    assert best[0] == best[1]
    params = json.loads((outs[0] / "summary.json").read_text())["best_params"]
    assert set(params) == {"lam.0", "lam.1", "K", "k_s"}
    assert best[0]["controllers"]["smc"]["lam"] == [params["lam.0"], params["lam.1"]]
    capsys.readouterr()
