"""Study files: names that cannot leave the output tree, grid levels listed once, exact integer draws,
bounded sizes, and progress while a large study is validated."""

from __future__ import annotations

import io
import re
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from hosmc.cli import main
from hosmc.scenario import ScenarioError
from hosmc.study import load_study

ROOT = Path(__file__).resolve().parents[1]
SETPOINT = ROOT / "scenarios" / "setpoint.toml"

HEAD = f"""
[study]
name = "spec"
base = "{SETPOINT}"
mode = "grid"
"""


def write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def error_of(path: Path) -> str:
    with pytest.raises(ScenarioError) as err:
        load_study(path)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(str(path)), msg
    return msg


@pytest.mark.parametrize("name", ["..", ".", "", "../../x", "/abs", "a/b", "a\\\\b", ".hidden", "-rf", "x y", "a+b"])
def test_study_names_are_names(tmp_path, name):
    """``study.name`` becomes results/<name>: '..' once sent summary.csv into the working directory."""
    p = write(
        tmp_path, HEAD.replace('name = "spec"', f'name = "{name}"') + "[[vary]]\nkey='actuator.loe'\nvalues=[0.1]\n"
    )
    msg = error_of(p)
    assert "key 'study.name': must be a name" in msg


def test_a_valid_name_is_accepted(tmp_path):
    p = write(
        tmp_path,
        HEAD.replace('name = "spec"', 'name = "loe-sweep_2.v1"') + "[[vary]]\nkey='actuator.loe'\nvalues=[0.1]\n",
    )
    assert load_study(p).name == "loe-sweep_2.v1"


@pytest.mark.parametrize(
    ("entry", "key", "value"),
    [("values = [0.1, 0.5, 0.1]", "vary.0.values", "0.1"), ("values = [0, 0.0]", "vary.0.values", "0.0"),
     ("values = [0.0, -0.0]", "vary.0.values", "-0.0"), ("linspace = [0.2, 0.2, 3]", "vary.0.linspace", "0.2")],
)  # fmt: skip
def test_duplicate_grid_levels_are_rejected(tmp_path, entry, key, value):
    """A level listed twice would run twice and count twice in levels.csv."""
    p = write(tmp_path, HEAD + f"[[vary]]\nkey = 'actuator.loe'\n{entry}\n")
    msg = error_of(p)
    assert f"key '{key}': lists a value twice" in msg and f"(got {value})" in msg


def test_duplicate_string_and_bool_levels_are_rejected(tmp_path):
    p = write(tmp_path, HEAD + "[[vary]]\nkey = 'controllers.apid_tosmc.singular'\nvalues = ['paper', 'paper']\n")
    assert "lists a value twice" in error_of(p)


def test_integers_beyond_2_53_are_drawn_exactly(tmp_path):
    """Bounds 2^60 .. 2^60 + 10: every draw is an exact integer in range (as floats they all collapsed
    onto 2^60), and it is numpy's own int64 draw for the entry's stream."""
    lo = 2**60
    text = HEAD.replace('mode = "grid"', 'mode = "monte_carlo"\nsamples = 40\nseed = 5') + (
        f"[[vary]]\nkey = 'scenario.seed'\ndist = 'integers'\nlow = {lo}\nhigh = {lo + 10}\n"
    )
    st = load_study(write(tmp_path, text))
    draws = [st.sample_values(j)["scenario.seed"] for j in range(40)]
    assert all(isinstance(d, int) and lo <= d <= lo + 10 for d in draws)
    assert len(set(draws)) > 5
    g = np.random.default_rng(np.random.SeedSequence(5, spawn_key=(7, 0)))
    assert draws[7] == int(g.integers(lo, lo + 10, endpoint=True, dtype=np.int64))
    assert st.scenario(7).seed == draws[7]


@pytest.mark.parametrize(
    ("text", "match"),
    [("mode = 'monte_carlo'\nsamples = 2\n[[vary]]\nkey = 'scenario.seed'\ndist = 'integers'\nlow = 0\n"
      f"high = {2**63}\n", r"key 'vary.0.high': must be <= 9223372036854775807"),
     ("[[vary]]\nkey = 'actuator.loe'\nvalues = [0.5, 9007199254740993]\n",
      r"key 'vary.0.values': mixes floats with an integer beyond 2\^53"),
     ("mode = 'monte_carlo'\nsamples = 2\n[[vary]]\nkey = 'initial.x'\ndist = 'uniform'\nlow = -1e308\n"
      "high = 1e308\n", "key 'vary.0.high': high - low must be a finite number"),
     ("mode = 'monte_carlo'\nsamples = 1000000000\n[[vary]]\nkey = 'plant.true.l'\ndist = 'relative'\npct = 1.0\n",
      r"key 'study.samples': the study has 1000000000 samples .* at most 100000000"),
     ("[[vary]]\nkey = 'actuator.loe'\nlinspace = [0.0, 0.5, 100000000]\n", r"key 'vary.0.linspace': must be <= "),
     ("[set.scenario]\ncontrollers = ['atosmc']\n[[vary]]\nkey = 'actuator.loe'\nvalues = [0.1]\n",
      "key 'set.scenario.controllers': is not allowed here; use study.controllers"),
     ("[set]\nscenario = 'x'\n[[vary]]\nkey = 'actuator.loe'\nvalues = [0.1]\n",
      "key 'set.scenario': expected a table .*got 'x'"),
     ("[[vary]]\nkey = '" + "a." * 3000 + "b'\nvalues = [1.0]\n", r"key 'vary.0.key': expected a dotted scenario key"),
    ],
    ids=["int64", "float-exact", "uniform-range", "samples", "linspace-count", "set-controllers", "set-not-a-table",
         "deep-key"],
)  # fmt: skip
def test_out_of_range_study_values(tmp_path, text, match):
    """Bounds a study must keep; each one an immediate one-line error (no hang, no silent override)."""
    head = HEAD.replace('mode = "grid"\n', "") if "mode =" in text else HEAD
    msg = error_of(write(tmp_path, head + text))
    assert re.search(match, msg) and len(msg) < 400, msg


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_validation_shows_progress_on_a_terminal(tmp_path, monkeypatch):
    """A large study validates every sample first: on a terminal a bar counts them (quiet: nothing)."""
    text = HEAD + "[[vary]]\nkey = 'initial.x'\nlinspace = [-0.1, 0.1, 300]\n"
    p = write(tmp_path, text)
    err = _Tty()
    monkeypatch.setattr(sys, "stderr", err)
    load_study(p, progress=True)
    out = err.getvalue()
    assert "spec: validating" in out and "300/300" in out
    quiet = _Tty()
    monkeypatch.setattr(sys, "stderr", quiet)
    load_study(p, progress=False)
    assert quiet.getvalue() == ""


def test_cli_sweep_reports_bad_study_values_with_exit_2(tmp_path, capsys):
    p = write(tmp_path, HEAD.replace('name = "spec"', 'name = ".."') + "[[vary]]\nkey='actuator.loe'\nvalues=[0.1]\n")
    assert main(["sweep", str(p), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "key 'study.name'" in err and "'..'" in err
    assert not (tmp_path / "summary.csv").exists()
