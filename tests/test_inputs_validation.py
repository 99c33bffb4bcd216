"""One validation: signals, sensor, actuator and the scenario layer share hosmc.validation's rules and errors."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

import hosmc
from hosmc import scenario as scn
from hosmc.controllers import scalar_controllers
from hosmc.realism import Actuator, Sensor
from hosmc.signals import Pulse, Signal, Sine
from hosmc.validation import MAX_REPR, MAX_SAMPLES, InputError, ParameterError, check_name

ROOT = Path(__file__).resolve().parents[1]
SETPOINT = ROOT / "scenarios" / "setpoint.toml"

NUMPY_SCALARS = [np.float32(0.5), np.float64(0.5), np.int64(2), np.int32(2), np.float16(0.5)]


# -- NumPy scalars are numbers everywhere ---------------------------------------------------------


@pytest.mark.parametrize("v", NUMPY_SCALARS, ids=lambda v: type(v).__name__)
def test_numpy_scalars_are_accepted_and_stored_as_python_numbers(v: object) -> None:
    built = [
        Sine(v, v, v), Pulse(v, v, v), Signal(v), Sensor(v, v, v, v),
        Actuator(u_max=v, u_min=-v, rate_max=v, loe=float(v) / 4, loe_onset=v, bias=v, bias_onset=v, stuck_onset=v,
                 stuck_value=v),
    ]  # fmt: skip
    for obj in built:
        for f in dataclasses.fields(obj):
            got = getattr(obj, f.name)
            if isinstance(got, tuple) or f.name == "delay":
                continue
            assert type(got) is float, (type(obj).__name__, f.name, type(got))
    assert Sensor(delay=np.int64(3)).delay == 3 and type(Sensor(delay=np.int64(3)).delay) is int
    # equal to the same values given as Python floats, so results and metadata do not depend on the type
    assert Sine(v, v, v) == Sine(float(v), float(v), float(v))


def test_numpy_scalars_run_through_simulate() -> None:
    plant = hosmc.inverted_pendulum()
    a = hosmc.simulate(plant, "smc", x0=(0.1, 0.0), T=0.05, Ts=1e-3, rho=hosmc.sine(np.float32(1.0), np.int64(2)),
                       actuator=Actuator(u_max=np.float32(20.0)))  # fmt: skip
    b = hosmc.simulate(plant, "smc", x0=(0.1, 0.0), T=0.05, Ts=1e-3, rho=hosmc.sine(1.0, 2.0),
                       actuator=Actuator(u_max=20.0))  # fmt: skip
    np.testing.assert_array_equal(a["u"], b["u"])


# -- every validator raises ParameterError naming its parameter ----------------------------------

BAD_PARAMS = [
    (Sine, {"amplitude": math.inf, "omega": 1.0}, "amplitude", "be finite"),
    (Sine, {"amplitude": 1.0, "omega": "1"}, "omega", "be a real number"),
    (Sine, {"amplitude": 1.0, "omega": 1.0, "phase": True}, "phase", "be a real number"),
    (Pulse, {"magnitude": math.nan, "start": 0.0}, "magnitude", "be a number (not NaN)"),
    (Pulse, {"magnitude": 1.0, "start": 0.0, "duration": 0.0}, "duration", "be > 0"),
    (Signal, {"offset": -math.inf}, "offset", "be finite"),
    (Signal, {"sines": [Pulse(1.0, 0.0)]}, "sines", "hold only Sine items"),
    (Signal, {"pulses": 3}, "pulses", "be a sequence of Pulse"),
    (Sensor, {"sigma_x": -1.0}, "sigma_x", "be >= 0"),
    (Sensor, {"quant_x_dot": math.inf}, "quant_x_dot", "be finite"),
    (Sensor, {"delay": 1.0}, "delay", "be an integer"),
    (Sensor, {"delay": MAX_SAMPLES + 1}, "delay", f"be an integer <= {MAX_SAMPLES}"),
    (Actuator, {"u_max": 0.0}, "u_max", "be > 0"),
    (Actuator, {"rate_max": math.nan}, "rate_max", "be a number (not NaN)"),
    (Actuator, {"loe": 1.5}, "loe", "be <= 1"),
    (Actuator, {"bias": math.inf}, "bias", "be finite"),
    (Actuator, {"stuck_value": -math.inf}, "stuck_value", "be finite"),
    (Actuator, {"loe_onset": "3"}, "loe_onset", "be a real number"),
    (hosmc.PendulumParams, {"m": 0.0}, "m", "be > 0"),
]


@pytest.mark.parametrize(("cls", "kwargs", "parameter", "problem"), BAD_PARAMS,
                         ids=[f"{c.__name__}.{p}" for c, _, p, _ in BAD_PARAMS])  # fmt: skip
def test_validators_raise_parameter_error(cls: type, kwargs: dict, parameter: str, problem: str) -> None:
    with pytest.raises(ParameterError) as err:
        cls(**kwargs)
    assert err.value.parameter == parameter
    assert err.value.problem == problem
    assert isinstance(err.value, InputError) and isinstance(err.value, ValueError)


def test_inf_switches_actuator_limits_and_faults_off_but_nan_stuck_value_is_the_marker() -> None:
    a = Actuator()
    assert a.u_max == a.rate_max == a.loe_onset == math.inf and math.isnan(a.stuck_value)
    assert Actuator(loe_onset=-math.inf).loe_onset == -math.inf  # a fault present from the start


# -- the scenario layer re-keys by attribute -----------------------------------------------------


class _UnphrasedError(ParameterError):
    """A ParameterError whose message does not follow the usual phrasing (a third-party class may do this)."""

    def __str__(self) -> str:
        return "out of range"


@dataclasses.dataclass(frozen=True)
class _Gadget:
    a: float = 1.0
    b: float = 2.0

    def __post_init__(self) -> None:
        if self.b <= self.a:
            raise _UnphrasedError("Gadget", "b", "be greater than a", self.b)


def test_scenario_layer_keys_a_parameter_error_by_its_attribute_not_its_text() -> None:
    with pytest.raises(scn.ScenarioError) as err:
        scn._dataclass_from("g.toml", "gadget", _Gadget, {"a": 3.0, "b": 2.5})
    e = err.value
    assert (e.source, e.key, e.problem, e.value) == ("g.toml", "gadget.b", "must be greater than a", 2.5)
    assert str(e) == "g.toml: key 'gadget.b': must be greater than a (got 2.5)"


def test_a_plain_value_error_of_a_parameter_class_is_reported_for_its_table() -> None:
    @dataclasses.dataclass(frozen=True)
    class Legacy:
        a: float = 1.0

        def __post_init__(self) -> None:
            if self.a < 0:
                raise ValueError("a must be >= 0")

    with pytest.raises(scn.ScenarioError) as err:
        scn._dataclass_from("l.toml", "plant.true", Legacy, {"a": -1.0})
    assert err.value.key == "plant.true" and err.value.problem == "a must be >= 0"


def test_a_bug_in_a_parameter_class_is_not_turned_into_an_input_error() -> None:
    @dataclasses.dataclass(frozen=True)
    class Buggy:
        a: float = 1.0

        def __post_init__(self) -> None:
            raise TypeError("a bug")

    with pytest.raises(TypeError, match="a bug"):
        scn._dataclass_from("b.toml", "plant.true", Buggy, {"a": 1.0})


@pytest.mark.parametrize(("key", "value", "problem"), [
    ("actuator.loe", 1.5, "must be <= 1"),
    ("actuator.u_max", -2.0, "must be > 0"),
    ("sensor.sigma_x_dot", -1.0, "must be >= 0"),
    ("disturbance.d_u.pulses.0.duration", 0.0, "must be > 0"),
    ("reference.sines", [{"amplitude": 1.0, "omega": "pi/0"}], "division by zero"),
])  # fmt: skip
def test_scenario_errors_from_validators_name_the_dotted_key(key: str, value: object, problem: str) -> None:
    doc = scn.load_document(SETPOINT)
    scn.apply_override(doc, key, value)
    with pytest.raises(scn.ScenarioError) as err:
        scn.parse_scenario(doc, "setpoint.toml")
    assert err.value.key.startswith(key) and err.value.problem == problem


def test_scenario_error_is_an_input_error_and_cuts_what_it_echoes() -> None:
    err = scn.ScenarioError("f.toml", "k" * 500, "must be short", "v" * 10_000)
    assert isinstance(err, InputError)
    text = str(err)
    assert "\n" not in text and len(text) < 2 * MAX_REPR + 60
    assert text.count("[...]") == 2


def test_scenario_setup_of_an_unknown_controller_is_an_input_error() -> None:
    sc = scn.load_scenario(SETPOINT)
    with pytest.raises(scn.ScenarioError, match=r"key 'scenario.controllers': has no controller 'smc'"):
        sc.setup("smc")


def test_an_unresolved_base_is_an_error_not_ignored() -> None:
    doc = scn.load_document(SETPOINT)
    doc["base"] = "other.toml"
    with pytest.raises(scn.ScenarioError, match=r"key 'base': must be resolved"):
        scn.parse_scenario(doc, "x.toml")
    with pytest.raises(scn.ScenarioError, match=r"key 'base': cannot be overridden"):
        scn.apply_override(scn.load_document(SETPOINT), "base", "other.toml")


# -- sizes are estimated before running ----------------------------------------------------------


@pytest.mark.parametrize("controller", sorted(scalar_controllers()))
def test_trace_estimate_is_the_memory_of_the_traces(controller: str) -> None:
    cls = hosmc.CONTROLLERS[controller]
    res = hosmc.simulate(hosmc.inverted_pendulum(), controller, x0=(0.1, 0.0), T=0.02, Ts=1e-3)
    assert res.ok
    actual = res.t.nbytes + sum(v.nbytes for v in res.signals.values())
    assert scn.trace_bytes(20, len(cls.INFO_NAMES)) == actual


def test_base_chain_at_the_limit_is_accepted_one_more_is_refused(tmp_path: Path) -> None:
    def chain(n: int) -> Path:
        d = tmp_path / f"chain{n}"
        d.mkdir()
        (d / f"c{n}.toml").write_text(SETPOINT.read_text())
        for i in range(n):
            (d / f"c{i}.toml").write_text(f'base = "c{i + 1}.toml"\n')
        return d / "c0.toml"

    assert scn.load_scenario(chain(scn.MAX_BASE_CHAIN)).name == "setpoint"
    with pytest.raises(scn.ScenarioError, match=rf"longer than {scn.MAX_BASE_CHAIN} files"):
        scn.load_scenario(chain(scn.MAX_BASE_CHAIN + 1))


def test_merge_is_unchanged_by_the_iterative_loader(tmp_path: Path) -> None:
    """Tables merge key by key, arrays are replaced, nearer files win (the documented rule)."""
    (tmp_path / "a.toml").write_text('x = 1\n[t]\np = 1\nq = [1, 2]\n[t.u]\nv = 1\n')
    (tmp_path / "b.toml").write_text('base = "a.toml"\n[t]\nq = [3]\n[t.u]\nw = 2\n')
    (tmp_path / "c.toml").write_text('base = "b.toml"\nx = 3\n[t.u]\nv = 5\n')
    assert scn.load_document(tmp_path / "c.toml") == {"x": 3, "t": {"p": 1, "q": [3], "u": {"v": 5, "w": 2}}}


# -- names are names ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["", ".", "..", "../../x", "/abs", "a/b", "a\\b", ".hidden", "-rf", "a b", "é",
                                  "x" * 101, None, 3])  # fmt: skip
def test_check_name_refuses_what_is_not_one_path_component(name: object) -> None:
    with pytest.raises(ParameterError) as err:
        check_name("scenario", "name", name)
    assert err.value.parameter == "name" and err.value.value == name


@pytest.mark.parametrize("name", ["setpoint", "path_following", "setpoint_T5", "mc-1.2", "A", "x" * 100])
def test_check_name_accepts_names(name: str) -> None:
    assert check_name("scenario", "name", name) == name


def test_documented_limits_are_the_limits() -> None:
    """docs/scenarios.md states the size limits; they must be those the code applies."""
    from hosmc import validation as v

    text = (ROOT / "docs" / "scenarios.md").read_text()
    sup = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹", "0123456789")

    def power(label: str) -> int:
        m = re.search(rf"at most 10([⁰¹²³⁴⁵⁶⁷⁸⁹]+) {label}", text)
        assert m, label
        return 10 ** int(m.group(1).translate(sup))

    assert power("samples") == v.MAX_SAMPLES
    assert power("RK4 sub-steps") == v.MAX_RK4_STEPS
    assert power("sub-steps per period") == v.MAX_SUBSTEPS
    assert f"at most {v.MAX_TRACE_BYTES // 2**30} GiB of traces" in text
    assert f"A file is at most {scn.MAX_FILE_BYTES // 10**6} MB" in text
    assert f"nested at most {scn.MAX_NESTING} levels" in text
    assert f"at most {scn.MAX_BASE_CHAIN} files long" in text
    assert f"1 to {v.MAX_NAME} ASCII letters" in text


def test_a_sensor_delay_in_seconds_is_the_same_run_as_in_samples() -> None:
    """``delay_s`` (seconds) is converted to whole samples: 3 ms at Ts = 1 ms is ``delay = 3``, bit for bit."""
    root = Path(__file__).resolve().parents[1] / "scenarios" / "setpoint.toml"
    doc = scn.load_document(root)
    doc["scenario"]["T"] = 0.2
    doc["metrics"]["chattering_window"] = [0.1, 0.2]
    runs = []
    for table in ({"delay": 3}, {"delay_s": 0.003}):
        d = {**doc, "sensor": table}
        sc = scn.parse_scenario(d, "f.toml")
        assert sc.sensor.delay == 3
        runs.append(sc.run("apid_tosmc"))
    assert np.array_equal(runs[0]["u"], runs[1]["u"]) and not np.array_equal(runs[0]["x"], runs[0]["x_meas"])
    assert Sensor.samples_of(0.003, 1e-3) == 3 and Sensor.samples_of(0.0, 1e-3) == 0
    with pytest.raises(ParameterError, match=r"'delay_s' must be a whole number of samples of Ts = 0\.001 s"):
        Sensor.samples_of(0.0025, 1e-3)
