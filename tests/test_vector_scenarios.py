"""Scenario files, ``hosmc run`` / ``hosmc check``, metrics and plots of plants with several axes.

The plant is ``tests/data/two_axis.py`` (two pendulums whose inputs are coupled by ``G = [[g, c], [c, g]]``),
named by ``source`` as a user's plant would be. Each per-channel key is given once (every channel) or as an
array of one per channel; each bad value is one line naming the file, the key with its channel index, and the
value, exit code 2.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from hosmc import cli, metrics
from hosmc.realism import Actuator, Sensor
from hosmc.registry import PLANTS
from hosmc.scenario import ScenarioError
from hosmc.scenario_io import load
from hosmc.signals import Signal, Sine

PLANT = Path(__file__).resolve().parent / "data" / "two_axis.py"

BASE = f"""
[scenario]
name = "two_axes"
T = 0.5
Ts = 1e-3
controllers = ["smc", "super_twisting"]

[plant]
source = "{PLANT}:TWO_AXIS"
nominal = {{ a1 = 1.8 }}

[initial]
q = [0.2, -0.1]
q_dot = [0.0, 0.5]

[[reference]]
sines = [{{ amplitude = 0.3, omega = 2.0 }}]
[[reference]]
offset = 0.1

[[actuator]]
u_max = 2.0
[[actuator]]

[disturbance.rho]
sines = [{{ amplitude = 0.5, omega = 7.0 }}]

[controllers.smc]
lam = [5.0, 8.0]
K = 6.0
"""

@pytest.fixture(scope="module", autouse=True)
def _forget_the_test_plant() -> Iterator[None]:
    """The plant the files name by ``source`` is registered while this module runs, and forgotten after it (the
    other modules' registry, e.g. the documented plants, stays as it was)."""
    before = set(PLANTS._items)
    yield
    for name in set(PLANTS._items) - before:
        del PLANTS._items[name]


RHO = "[disturbance.rho]\nsines = [{ amplitude = 0.5, omega = 7.0 }]"
assert RHO in BASE


def _write(tmp_path: Path, text: str = BASE, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("hosmc: error: "), err
    assert "Traceback" not in err
    return lines[0]


# -- scenario files ---------------------------------------------------------------------------------------


def test_per_channel_keys_are_read_channel_by_channel(tmp_path: Path) -> None:
    sc = load(_write(tmp_path))
    assert sc.is_vector and sc.x0 == ((0.2, -0.1), (0.0, 0.5))
    assert sc.reference == (Signal(sines=(Sine(0.3, 2.0),)), Signal(0.1))
    assert sc.actuator == (Actuator(u_max=2.0), Actuator())
    assert sc.rho == (Signal(sines=(Sine(0.5, 7.0),)),) * 2  # one table: every channel
    assert sc.sensor == (Sensor(),) * 2 and len(sc.d_u) == 2
    assert [law.lam for law in sc.laws["smc"]] == [5.0, 8.0] and {law.K for law in sc.laws["smc"]} == {6.0}
    assert sc.controllers["smc"] == sc.laws["smc"][0]
    setup = sc.setup("smc")
    assert setup.laws == sc.laws["smc"] and setup.actuators == sc.actuator and setup.x0 == sc.x0


def test_per_channel_parameters_through_set(tmp_path: Path) -> None:
    sc = load(_write(tmp_path), overrides={**cli.parse_set(["controllers.smc.lam=[3, 4]", "reference.1.offset=0.2"])})
    assert [law.lam for law in sc.laws["smc"]] == [3.0, 4.0] and sc.reference[1] == Signal(0.2)


def test_horizon_scales_each_channels_pulses(tmp_path: Path) -> None:
    pulse = "[[disturbance.rho]]\npulses = [{{ start = {}, magnitude = 1.0, duration = 0.01 }}]\n"
    text = BASE.replace(RHO, pulse.format(0.4) + pulse.format(0.2))
    sc = load(_write(tmp_path, text), horizon=0.25)
    assert sc.T == 0.25 and [r.pulses[0].start for r in sc.rho] == pytest.approx([0.2, 0.1])
    assert sc.metrics.event_time == pytest.approx(0.1)  # the first pulse of any channel


def test_per_channel_sensors_reach_their_channel_only(tmp_path: Path) -> None:
    text = BASE.replace("[[actuator]]\nu_max", "[[sensor]]\n[[sensor]]\nsigma_x = 1e-3\n\n[[actuator]]\nu_max", 1)
    res = load(_write(tmp_path, text)).run("smc")
    assert res.ok
    np.testing.assert_array_equal(res["q_meas"][:, 0], res["q"][:, 0])  # channel 0: a perfect sensor
    noise = res["q_meas"][:, 1] - res["q"][:, 1]
    assert 0.5e-3 < np.std(noise) < 2e-3  # channel 1: sigma_x = 1e-3 rad


BAD = {
    # (replaced, by): the key named in the one-line error and the value it shows
    "lam too short": (("lam = [5.0, 8.0]", "lam = [5.0]"), "key 'controllers.smc.lam'", "[5.0]"),
    "lam element not a number": (("lam = [5.0, 8.0]", 'lam = [5.0, "fast"]'), "key 'controllers.smc.lam.1'", "fast"),
    "lam element refused": (("lam = [5.0, 8.0]", "lam = [5.0, -1.0]"), "key 'controllers.smc.lam.1'", "-1.0"),
    "q too long": (("q = [0.2, -0.1]", "q = [0.2, -0.1, 0.0]"), "key 'initial.q'", "[0.2, -0.1, 0.0]"),
    "q_dot element": (("q_dot = [0.0, 0.5]", 'q_dot = [0.0, "x"]'), "key 'initial.q_dot.1'", "x"),
    "scalar initial key": (("q_dot = [0.0, 0.5]", "x = 0.1"), "key 'initial.x'", "valid keys here: q, q_dot"),
    "outside the valid region": (("q = [0.2, -0.1]", "q = [0.2, 3.5]"), "key 'initial.q'", "[0.2, 3.5]"),
    "actuator element refused": (("[[actuator]]\n\n", "[[actuator]]\nu_max = -1.0\n"), "key 'actuator.1.u_max'",
                                 "-1.0"),
    "three actuators": (("[[actuator]]\n\n", "[[actuator]]\n[[actuator]]\n"), "key 'actuator'", "one per input"),
    "reference element": (("offset = 0.1", "offset = 0.1\npulses = []"), "key 'reference.1.pulses'", "pulses"),
    "sensor delay per channel": (("[[actuator]]\nu_max", "[[sensor]]\n[[sensor]]\ndelay = 900\n[[actuator]]\nu_max"),
                                 "key 'sensor.1.delay'", "900"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_per_channel_value_is_one_line_naming_key_and_value(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (old, new), key, shown = BAD[case]
    assert old in BASE, case
    path = _write(tmp_path, BASE.replace(old, new, 1))
    assert cli.main(["check", str(path)]) == cli.EXIT_USAGE
    line = _error_line(capsys)
    assert str(path) in line and key in line and shown in line, line
    with pytest.raises(ScenarioError):
        load(path)


def test_a_bad_override_of_a_channel_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path)
    assert cli.main(["check", str(path), "--set", "controllers.smc.lam=[1, 2, 3]"]) == cli.EXIT_USAGE
    line = _error_line(capsys)
    assert "key 'controllers.smc.lam'" in line and "[1, 2, 3]" in line and "array of 2" in line


# -- hosmc run end to end, metrics per channel -------------------------------------------------------------


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    tmp = tmp_path_factory.mktemp("vector_run")
    out = tmp / "out"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = cli.main(["run", str(_write(tmp)), "--out", str(out), "-q"])
    assert code == cli.EXIT_OK, buf.getvalue()
    return out, buf.getvalue()


def _read_trace(path: Path) -> dict[str, np.ndarray]:
    with path.open() as f:
        header = next(csv.reader(f))
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return {name: data[:, i] for i, name in enumerate(header)}


def test_run_prints_a_metric_row_per_channel_and_the_error_norm(run_dir: tuple[Path, str]) -> None:
    out, stdout = run_dir
    doc = json.loads((out / "metrics.json").read_text())
    for n in ("smc", "super_twisting"):
        rows = doc["controllers"][n]["metrics"]
        assert list(rows) == ["q1", "q2", "e_norm"]
        lines = [ln for ln in stdout.splitlines() if "q1/u1" in ln or "q2/u2" in ln or "|e|_2" in ln]
        assert any(f"{rows['q2']['IAE']:.4g}" in ln and "q2/u2" in ln for ln in lines), stdout
    assert (out / "channels.png").stat().st_size > 1000 and (out / "channels.pdf").stat().st_size > 1000


def test_run_metrics_are_those_of_the_written_traces(run_dir: tuple[Path, str]) -> None:
    out, _ = run_dir
    doc = json.loads((out / "metrics.json").read_text())
    tr = _read_trace(out / "smc.csv")
    rows = doc["controllers"]["smc"]["metrics"]
    t = tr["t"]
    for lab, inp in (("q1", "u1"), ("q2", "u2")):
        e = tr[lab] - tr[f"{lab}_d"]
        np.testing.assert_allclose(tr[f"e_{lab}"], e, atol=1e-15)
        assert rows[lab]["IAE"] == pytest.approx(metrics.iae(t, e), rel=1e-12)
        assert rows[lab]["TV"] == pytest.approx(metrics.total_variation(t, tr[inp]), rel=1e-12)
        assert rows[lab]["u_max"] == pytest.approx(np.max(np.abs(tr[inp])), rel=1e-15)
    e_norm = np.hypot(tr["e_q1"], tr["e_q2"])
    np.testing.assert_allclose(tr["e_norm"], e_norm, rtol=1e-15)
    norm = rows["e_norm"]
    assert norm["IAE"] == pytest.approx(metrics.iae(t, e_norm), rel=1e-12)
    assert norm["ISE"] == pytest.approx(rows["q1"]["ISE"] + rows["q2"]["ISE"], rel=1e-9)
    assert norm["effort"] == pytest.approx(rows["q1"]["effort"] + rows["q2"]["effort"], rel=1e-9)
    assert all(norm[k] is None for k in metrics.NORM_ROW_NAN)  # NaN, written as null
    # the first input is limited to 2 N m, the second is not
    assert rows["q1"]["u_applied_max"] <= 2.0 < rows["q1"]["u_max"] and rows["q2"]["saturated_share"] == 0.0
    meta = json.loads((out / "smc.json").read_text())
    assert meta["status"] == "ok" and [c["params"]["lam"] for c in meta["controller"]] == [5.0, 8.0]
    assert meta["scenario"]["name"] == "two_axes"


def test_metrics_of_a_run_that_stopped_early_are_nan_where_uncovered(tmp_path: Path) -> None:
    # the second axis is pushed out of the valid region |q| < 3 by a large rho: the run stops at t_fail
    sc = load(_write(tmp_path, BASE.replace(RHO, "[[disturbance.rho]]\n[[disturbance.rho]]\noffset = 400.0")))
    res = sc.run("super_twisting")
    assert res.status == "left_valid_region" and res.t_fail < sc.T
    rows = metrics.evaluate_channels(res, sc.metrics)
    assert all(math.isnan(r["IAE"]) and math.isnan(r["u_max"]) for r in rows.values())
    spec = metrics.MetricSpec(window=(0.0, 0.5 * res.t_fail))  # a window the run covered: numbers
    rows = metrics.evaluate_channels(res, spec)
    k = res.t <= 0.5 * res.t_fail + 1e-12
    assert rows["q2"]["IAE"] == pytest.approx(metrics.iae(res.t[k], res["e_q2"][k]), rel=1e-12)
    with pytest.raises(metrics.InputError, match="evaluate_channels"):
        metrics.evaluate(res, spec)


# -- the figure ---------------------------------------------------------------------------------------------


def test_vector_figure_has_a_panel_per_channel_and_input_with_finite_limits_only(tmp_path: Path) -> None:
    from hosmc import plots

    sc = load(_write(tmp_path))
    runs = {"smc": sc.run("smc")}
    fig, axes = plots.vector_figure(runs)
    assert len(axes) == 2 + 1 + 2
    assert [ax.get_ylabel() for ax in axes] == ["q1 [rad]", "q2 [rad]", "error norm |e|₂", "u1 [N m]", "u2 [N m]"]
    two = {**runs, "super_twisting": sc.run("super_twisting")}
    _, axes2 = plots.vector_figure(two)  # each input a panel per run: a switching control hides no other run
    assert len(axes2) == 2 + 1 + 2 * 2
    assert [ln.get_label() for ln in axes2[4].get_lines()][0].startswith("Super-twisting")  # u1 of the second run
    q1_lines = {ln.get_label(): ln for ln in axes[0].get_lines()}
    np.testing.assert_array_equal(q1_lines["reference q1_d"].get_ydata(), runs["smc"]["q1_d"])
    np.testing.assert_array_equal(q1_lines["SMC"].get_ydata(), runs["smc"]["q1"])

    def limits(ax) -> list[float]:  # noqa: ANN001
        return sorted(float(ln.get_ydata()[0]) for ln in ax.get_lines() if ln.get_linewidth() == 2.5)

    assert limits(axes[3]) == [-2.0, 2.0] and limits(axes[4]) == []  # input 2 has no finite limit
    labels = [ln.get_label() for ln in axes[3].get_lines()]
    assert "SMC commanded" in labels and "SMC applied" in labels  # the limiter changed u1


# -- the shipped scenarios of the arm and the vessel --------------------------------------------------------

SHIPPED = Path(__file__).resolve().parents[1] / "scenarios"


def _run_shipped(name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[dict, str]:
    out = tmp_path / "out"
    code = cli.main(["run", str(SHIPPED / name), "--out", str(out), "-q", "--no-pdf"])
    stdout = capsys.readouterr().out
    assert code == cli.EXIT_OK, stdout
    assert (out / "channels.png").stat().st_size > 1000
    return json.loads((out / "metrics.json").read_text())["controllers"], stdout


def test_shipped_arm_tracking_follows_sin_and_cos(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ctrl, stdout = _run_shipped("arm/tracking.toml", tmp_path, capsys)
    assert "q1/tau1" in stdout and "q2/tau2" in stdout
    for n, doc in ctrl.items():
        # the path's amplitude is 1 rad: a law that follows it stays within 1 % of it, on each joint
        assert doc["metrics"]["e_norm"]["peak_after_event"] is None  # no event in this scenario
        tr = _read_trace(tmp_path / "out" / f"{n}.csv")
        np.testing.assert_allclose(tr["q1_d"], np.sin(tr["t"]), atol=1e-12)
        np.testing.assert_allclose(tr["q2_d"], np.cos(tr["t"]), atol=1e-12)
        assert np.max(np.abs(tr["e_norm"])) < 0.01, n


def test_shipped_arm_payload_is_an_event_each_law_rejects(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ctrl, _ = _run_shipped("arm/payload.toml", tmp_path, capsys)
    for n in ctrl:
        tr = _read_trace(tmp_path / "out" / f"{n}.csv")
        before, after = tr["t"] < 1.0, tr["t"] >= 1.0
        peak_before = np.max(tr["e_norm"][before])
        peak_after = np.max(tr["e_norm"][after])
        assert peak_after > 2.0 * peak_before, n  # the payload at t = 1 s is what moves the arm
        assert peak_after < 0.2 and tr["e_norm"][-1] < 0.01, n  # and the law brings the arm back within 0.01 rad


def test_shipped_vector_scenarios_are_valid(capsys: pytest.CaptureFixture[str]) -> None:
    files = sorted(SHIPPED.glob("arm/*.toml")) + sorted(SHIPPED.glob("vessel/*.toml"))
    assert [f"{f.parent.name}/{f.name}" for f in files] == ["arm/payload.toml", "arm/tracking.toml", "vessel/move.toml"]
    assert cli.main(["check", *map(str, files)]) == cli.EXIT_OK
    out = capsys.readouterr().out
    assert "plant 'two_link_arm' with 2 axes" in out and "plant 'surface_vessel' with 3 axes" in out
    for f in files:
        sc = load(f)
        assert sc.description and sc.T <= 6.0, f  # short enough for a test to run


@pytest.mark.slow  # compiles the vessel's kernel (~15 s); test_shipped_vector_scenarios_are_valid checks the file
def test_shipped_vessel_move_reaches_its_pose(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ctrl, stdout = _run_shipped("vessel/move.toml", tmp_path, capsys)
    assert "psi/N" in stdout
    for n in ctrl:
        tr = _read_trace(tmp_path / "out" / f"{n}.csv")
        final = np.array([tr["x"][-1], tr["y"][-1], tr["psi"][-1]])
        np.testing.assert_allclose(final, [1.0, 0.5, math.pi / 8], atol=0.01, err_msg=n)
        assert np.max(np.abs(tr["X_applied"])) <= 15.0 and np.max(np.abs(tr["N_applied"])) <= 5.0
