"""Scenario file I/O (hosmc.scenario_io): the shipped directory, overrides, shortened horizons."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hosmc.scenario import load_document
from hosmc.scenario_io import MARKER_FILES, display_path, find_scenario_dir, horizon_overrides, load
from hosmc.validation import InputError, ParameterError

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "hosmc"


def test_horizon_overrides_scale_events_and_windows() -> None:
    doc = load_document(ROOT / "scenarios" / "setpoint.toml")
    ov = horizon_overrides(doc, 2.0)
    assert ov["scenario.T"] == 2.0
    assert ov["disturbance.d_u.pulses.0.start"] == pytest.approx(0.5)
    assert ov["metrics.chattering_window"] == pytest.approx([1.0, 2.0])
    sc = load(ROOT / "scenarios" / "setpoint.toml", horizon=2.0)
    assert sc.T == 2.0 and sc.metrics.event_time == pytest.approx(0.5)
    assert np.isclose(sc.d_u.pulses[0].duration, 1e-3)  # durations are not scaled: the impulse is the paper's


def test_overrides_apply_before_the_horizon() -> None:
    sc = load(ROOT / "scenarios" / "setpoint.toml", overrides={"disturbance.d_u.pulses.0.start": 5.0}, horizon=2.0)
    assert sc.T == 2.0 and sc.d_u.pulses[0].start == pytest.approx(5.0 * 2.0 / 10.0)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("inf"), float("nan"), "1", True])
def test_bad_horizon_is_a_parameter_error_without_flag_names(bad: object) -> None:
    with pytest.raises(ParameterError) as err:
        load(ROOT / "scenarios" / "setpoint.toml", horizon=bad)  # type: ignore[arg-type]
    assert err.value.parameter == "horizon" and "--" not in str(err.value)


def test_find_scenario_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert find_scenario_dir(ROOT / "scenarios") == ROOT / "scenarios"
    with pytest.raises(InputError, match="cannot find the scenario directory"):
        find_scenario_dir(tmp_path)
    for f in MARKER_FILES:
        (tmp_path / f).write_text("")
    monkeypatch.setenv("HOSMC_SCENARIOS", str(tmp_path))
    assert find_scenario_dir() == tmp_path
    (tmp_path / "x.toml").write_text("")
    assert find_scenario_dir(required=("x.toml",)) == tmp_path
    monkeypatch.delenv("HOSMC_SCENARIOS")
    monkeypatch.chdir(tmp_path)  # no ./scenarios here: the installed or the repository's directory is found
    assert (find_scenario_dir() / "setpoint.toml").is_file()


def test_display_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert display_path(tmp_path / "a" / "b.toml") == str(Path("a") / "b.toml")
    assert display_path("/elsewhere/b.toml") == "/elsewhere/b.toml"


def test_display_path_of_a_symlink_loop(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a.toml").symlink_to(tmp_path / "b.toml")
    (tmp_path / "b.toml").symlink_to(tmp_path / "a.toml")
    assert display_path(tmp_path / "a.toml") == "a.toml"
