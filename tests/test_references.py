"""References beyond sines: smooth steps, ramps, piecewise polynomials, spline tables, their sums.

Each kind is checked against its own definition: analytic derivatives against finite differences of the
value, continuity at the breakpoints, exact end values of a smooth step, a spline through its points, the
loop's recorded reference equal to the Python evaluation bit for bit (compiled and plain Python), a closed
loop that tracks a smooth step, and the scenario-file keys with their one-line errors.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hosmc
from hosmc import cli, signals
from hosmc.batch import run_batch
from hosmc.scenario_io import load
from hosmc.signals import Piecewise, Profile, Ramp, Signal, Step, Table
from hosmc.simulator import prepare
from hosmc.validation import InputError, ParameterError

scipy_interp = pytest.importorskip("scipy.interpolate")

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "scenarios" / "examples" / "setpoint_profile.toml"

# One signal of every kind (and a sum): the breakpoints where x, x', x'' are continuous, and the ends of a
# held table where x' or x'' may jump (the hold has zero derivatives).
KINDS: dict[str, tuple[Signal, list[float], list[float]]] = {
    "step_quintic": (signals.smooth_step(0.3, at=0.5, rise=0.4, offset=-0.1), [0.5, 0.9], []),
    "step_septic": (signals.smooth_step(-1.0, at=1.0, rise=0.25, smoothness=3), [1.0, 1.25], []),
    "ramp_blended": (signals.ramp(2.0, at=1.0, duration=2.0, blend=0.4, offset=0.5), [1.0, 1.4, 2.6, 3.0], []),
    "ramp_half_blend": (signals.ramp(-1.0, at=0.2, duration=1.0, blend=0.5), [0.2, 0.7, 1.2], []),
    "profile": (
        signals.profile(0.1, Step(0.5, 0.4, 0.3), Ramp(1.0, -0.2, 1.5, 0.3, smoothness=3), Step(3.0, 0.0, 0.5, 3)),
        [0.5, 0.8, 1.0, 1.3, 2.2, 2.5, 3.0, 3.5], [],
    ),
    # a C2 piecewise cubic: t^3 on [0, 1], continued on [1, 3] with the same value, slope and curvature
    "piecewise": (signals.piecewise([0.0, 1.0, 3.0], [[0.0, 0.0, 0.0, 1.0], [1.0, 3.0, 3.0, -0.5]], 2, "extend"),
                  [1.0], []),  # fmt: skip
    "table": (signals.table([0.0, 0.4, 1.0, 1.5, 2.5], [0.0, 0.3, -0.2, 0.1, 0.5]), [0.4, 1.0, 1.5], [0.0, 2.5]),
    "table_natural": (signals.table([0.0, 1.0, 2.0, 4.0], [1.0, 0.0, 2.0, 1.0], bc="natural", outside="extend"),
                      [1.0, 2.0], []),  # fmt: skip
    "sum": (signals.smooth_step(0.2, at=0.3, rise=0.5) + hosmc.sine(0.05, 3.0, 0.4, offset=0.01)
            + signals.table([0.0, 1.0, 2.0], [0.0, 0.1, 0.0], bc="clamped"), [0.3, 0.8, 1.0], [0.0, 2.0]),  # fmt: skip
}


@pytest.mark.parametrize("kind", KINDS)
def test_derivatives_are_those_of_the_value(kind: str) -> None:
    """x' and x'' against central differences of x and x' (h = 1e-5 s), away from the breakpoints."""
    sig, breaks, ends = KINDS[kind]
    t = np.linspace(-0.5, 4.5, 2001)
    h = 1e-5
    far = np.all(np.abs(t[:, None] - np.array(breaks + ends)[None, :]) > 10 * h, axis=1)
    t = t[far]
    v, vp, vm = sig.evaluate(t), sig.evaluate(t + h), sig.evaluate(t - h)
    for k in (1, 2):
        fd = (vp[:, k - 1] - vm[:, k - 1]) / (2 * h)
        scale = max(1.0, float(np.abs(v[:, k]).max()))
        np.testing.assert_allclose(v[:, k], fd, atol=1e-5 * scale, err_msg=f"{kind}: derivative {k}")
    assert np.ptp(v[:, 0]) > 0.1  # the signal moves: the comparison is not between zeros


@pytest.mark.parametrize("kind", KINDS)
def test_continuous_up_to_the_second_derivative_at_the_breakpoints(kind: str) -> None:
    """x, x', x'' just left of each breakpoint meet the values at it (to what the next derivative allows)."""
    sig, breaks, _ = KINDS[kind]
    d = 1e-9
    for b in breaks:
        left, at = sig.evaluate(b - d), sig.evaluate(b)
        bound = 1e-6 * (1.0 + np.abs(at))  # |x^(k+1)| d with derivatives far below 1e3 per unit
        assert np.all(np.abs(left - at) <= bound), (kind, b, left, at)


def test_a_sharp_ramp_has_the_documented_jumps() -> None:
    """blend = 0: x continuous, x' jumps by the slope at the corners, x'' is 0 (the interval to the right)."""
    sig = signals.ramp(1.0, at=1.0, duration=2.0)
    left, at, mid, end = sig.evaluate([1.0 - 1e-9, 1.0, 2.0, 3.0])
    assert abs(left[0] - at[0]) < 1e-12
    assert left[1] == 0.0 and at[1] == 0.5 and mid.tolist() == [0.5, 0.5, 0.0]
    assert end.tolist() == [1.0, 0.0, 0.0]
    # the same check as above fails here: the continuity test can tell a corner
    assert abs(left[1] - at[1]) > 1e-6


@pytest.mark.parametrize("smoothness", [2, 3])
def test_smooth_step_ends_exactly(smoothness: int) -> None:
    """From ``start`` with zero derivatives at ``at``; exactly ``to`` with zero derivatives from ``at + rise``."""
    at, rise, a, b = 0.3, 0.7, 0.25, 1.1
    sig = signals.smooth_step(b, at=at, rise=rise, offset=a, smoothness=smoothness)
    before, start, end, after = sig.evaluate([0.0, at, at + rise, 5.0])
    assert before.tolist() == start.tolist() == [a, 0.0, 0.0]
    assert end.tolist() == after.tolist() == [b, 0.0, 0.0]
    mid = sig.evaluate(at + rise / 2)
    assert mid[0] == pytest.approx((a + b) / 2, abs=1e-14)  # symmetric about the middle
    # the derivatives vanish at the ends smoothly: x'' near the ends is O(tau^(smoothness - 1))
    near = sig.evaluate([at + 1e-4 * rise, at + rise - 1e-4 * rise])[:, 2]
    assert np.all(np.abs(near) < 1e-2 * abs(b - a) / rise**2)
    peak = np.abs(sig.evaluate(np.linspace(at, at + rise, 1001))[:, 1]).max()
    expected = {2: 15 / 8, 3: 35 / 16}[smoothness] * abs(b - a) / rise  # S'(1/2) of the quintic, septic
    assert peak == pytest.approx(expected, rel=1e-6)


def test_profile_reaches_every_level_exactly() -> None:
    moves = (Step(0.5, 0.4, 0.3), Ramp(1.0, -0.2, 1.5, 0.3), Ramp(3.0, 0.7, 1.0), Step(4.5, 0.0, 0.5))
    sig = signals.profile(0.1, *moves)
    got = sig.evaluate([m.end for m in moves])[:, 0]
    assert got.tolist() == [m.to for m in moves]
    # the blended ramp's straight part has the stated slope (to - from) / (duration - blend)
    assert sig.evaluate(1.75)[1] == pytest.approx((-0.2 - 0.4) / (1.5 - 0.3), rel=1e-12)


def test_spline_passes_through_the_points_and_is_scipys() -> None:
    t = np.array([0.0, 0.3, 0.5, 1.2, 2.0, 2.1])
    x = np.array([0.0, 0.2, -0.1, 0.4, 0.4, 0.0])
    for bc in signals.SPLINE_BC:
        sig = signals.table(t, x, bc=bc)
        np.testing.assert_allclose(sig.evaluate(t)[:, 0], x, rtol=0, atol=1e-14)
        cs = scipy_interp.CubicSpline(t, x, bc_type=bc)
        tt = np.linspace(0.0, 2.1, 777, endpoint=False)
        got = sig.evaluate(tt)
        for k in range(3):
            np.testing.assert_allclose(got[:, k], cs(tt, k), rtol=1e-12, atol=1e-12 * np.abs(cs(tt, k)).max())
    assert signals.table(t, x, bc="clamped").evaluate(0.0)[1] == pytest.approx(0.0, abs=1e-12)
    assert signals.table(t, x, bc="natural").evaluate(0.0)[2] == pytest.approx(0.0, abs=1e-12)
    held = signals.table(t, x).evaluate([-1.0, 3.0])
    assert held.tolist() == [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]


def test_piecewise_outside_hold_and_extend() -> None:
    rows = [[1.0, 2.0], [3.0, 2.0, 1.0]]  # continuous value and slope at t = 1
    hold = signals.piecewise([0.0, 1.0, 2.0], rows, continuity=1)
    ext = signals.piecewise([0.0, 1.0, 2.0], rows, continuity=1, outside="extend")
    assert hold.evaluate([-1.0, 5.0]).tolist() == [[1.0, 0.0, 0.0], [6.0, 0.0, 0.0]]
    assert ext.evaluate(-1.0).tolist() == [-1.0, 2.0, 0.0]
    assert ext.evaluate(3.0).tolist() == [3.0 + 2.0 * 2 + 4.0, 2.0 + 2.0 * 2, 2.0]


def test_a_sum_is_the_sum_of_its_parts() -> None:
    parts = [signals.smooth_step(0.2, at=0.3, rise=0.5), hosmc.sine(0.05, 3.0, 0.4, offset=0.01),
             signals.table([0.0, 1.0, 2.0], [0.0, 0.1, 0.0])]  # fmt: skip
    t = np.linspace(0.0, 3.0, 301)
    total = parts[0] + parts[1] + parts[2]
    np.testing.assert_allclose(total.evaluate(t), sum(p.evaluate(t) for p in parts), rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(total(t), total.evaluate(t)[:, 0])


@pytest.mark.parametrize("kind", KINDS)
def test_describe_round_trips_through_json(kind: str) -> None:
    sig = KINDS[kind][0]
    back = signals.from_description(json.loads(json.dumps(sig.describe())))
    assert back == sig
    np.testing.assert_array_equal(back.pack(), sig.pack())


def _closed_loop(reference: Signal, T: float = 3.0) -> hosmc.SimResult:
    return hosmc.simulate(hosmc.inverted_pendulum(), "super_twisting", x0=(0.0, 0.0), T=T, Ts=1e-3, reference=reference)


def test_closed_loop_tracks_a_smooth_step() -> None:
    """Super-twisting on the pendulum, a 0.3 rad smooth step over 0.5 s: |e| < 1e-3 rad from the step's end."""
    ref = signals.smooth_step(0.3, at=0.5, rise=0.5)
    res = _closed_loop(ref)
    assert res.status == "ok"
    e = res["x"] - res["x_d"]
    assert np.abs(e[res.t >= 1.0]).max() < 1e-3
    assert res["x"][-1] == pytest.approx(0.3, abs=1e-3)
    # what the controller saw is the Python evaluation, bit for bit
    np.testing.assert_array_equal(np.column_stack([res["x_d"], res["x_d_dot"], res["x_d_ddot"]]), ref.evaluate(res.t))
    meta = json.loads(json.dumps(res.meta()["reference"]))  # as written to the run's JSON file
    assert signals.from_description(meta) == ref


def test_the_batch_engine_evaluates_every_kind_as_a_single_run() -> None:
    """Rows of different kinds are zero-padded to one width in a batch; each run equals its single run."""
    P = hosmc.inverted_pendulum()
    refs = [KINDS[k][0] for k in ("step_quintic", "profile", "table", "sum")] + [hosmc.sine(0.1, 2.0), Signal()]
    setups = [prepare(P, "super_twisting", x0=(0.0, 0.0), T=1.0, Ts=1e-3, reference=r) for r in refs]
    got = run_batch(setups, keep_traces=True, workers=1)
    for s, tr in zip(setups, got.traces, strict=True):
        single = hosmc.simulate(P, "super_twisting", x0=(0.0, 0.0), T=1.0, Ts=1e-3, reference=s.reference)
        np.testing.assert_array_equal(tr["x_d_ddot"], single["x_d_ddot"])
        np.testing.assert_array_equal(tr["x"], single["x"])


JIT_SRC = """
import sys
import numpy as np
import hosmc._jit
from hosmc import signals
from hosmc.signals import Ramp, Step
sigs = [
    signals.smooth_step(0.3, at=0.5, rise=0.4, offset=-0.1),
    signals.profile(0.1, Step(0.5, 0.4, 0.3), Ramp(1.0, -0.2, 1.5, 0.3, smoothness=3), Step(3.0, 0.0, 0.5, 3)),
    signals.piecewise([0.0, 1.0, 3.0], [[0.0, 0.0, 0.0, 1.0], [1.0, 3.0, 3.0, -0.5]], 2, "extend"),
    signals.table([0.0, 0.4, 1.0, 1.5, 2.5], [0.0, 0.3, -0.2, 0.1, 0.5]),
    signals.smooth_step(0.2, at=0.3, rise=0.5) + signals.sine(0.05, 3.0, 0.4, offset=0.01),
]
t = np.linspace(-0.5, 4.5, 5001)
np.save(sys.argv[1], np.stack([s.evaluate(t) for s in sigs]))
print(hosmc._jit.JIT_ENABLED)
"""


@pytest.mark.skipif(not hosmc._jit.JIT_ENABLED, reason="this process must run compiled")
def test_compiled_and_plain_python_evaluations_are_bit_identical(tmp_path: Path) -> None:
    out = {}
    for flag in ("0", "1"):
        f = tmp_path / f"jit{flag}.npy"
        env = dict(os.environ, HOSMC_DISABLE_JIT=flag)
        p = subprocess.run([sys.executable, "-c", JIT_SRC, str(f)], env=env, capture_output=True, text=True,
                           timeout=300)  # fmt: skip
        assert p.returncode == 0, p.stderr[-2000:]
        assert p.stdout.strip() == ("False" if flag == "1" else "True")
        out[flag] = np.load(f)
    np.testing.assert_array_equal(out["0"], out["1"])


# -- validation --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "parameter"),
    [
        (lambda: Step(0.0, 1.0, 0.0), "rise"),
        (lambda: Step(0.0, 1.0, -1.0), "rise"),
        (lambda: Step(math.nan, 1.0, 1.0), "at"),
        (lambda: Step(0.0, math.inf, 1.0), "to"),
        (lambda: Step(0.0, 1.0, 1.0, smoothness=1), "smoothness"),
        (lambda: Ramp(0.0, 1.0, 1.0, blend=0.6), "blend"),
        (lambda: Ramp(0.0, 1.0, 0.0), "duration"),
        (lambda: Profile(0.0, (Step(0.0, 1.0, 1.0), Step(0.5, 0.0, 1.0))), "moves.1.at"),
        (lambda: Profile(0.0, (Step(2.0, 1.0, 1.0), Step(0.0, 0.0, 1.0))), "moves.1.at"),
        (lambda: Piecewise((0.0, 1.0, 1.0), ((0.0,), (0.0,))), "breaks[2]"),
        (lambda: Piecewise((0.0,), ()), "breaks"),
        (lambda: Piecewise((0.0, 1.0), ((0.0,), (1.0,))), "coefficients"),
        (lambda: Piecewise((0.0, 1.0, 2.0), ((0.0, 1.0), (1.0, 0.0))), "coefficients[1]"),  # x' jumps
        (lambda: Piecewise((0.0, 1.0), ((0.0, math.nan),)), "coefficients[0][1]"),
        (lambda: Piecewise((0.0, 1.0), ((0.0,),), outside="clip"), "outside"),
        (lambda: Table((0.0,), (1.0,)), "times"),
        (lambda: Table((0.0, 1.0, 0.5), (1.0, 2.0, 3.0)), "times[2]"),
        (lambda: Table((0.0, 1.0), (1.0, math.inf)), "values[1]"),
        (lambda: Table((0.0, 1.0), (1.0, 2.0, 3.0)), "values"),
        (lambda: Table((0.0, 1.0), (1.0, 2.0), bc="periodic"), "bc"),
        (lambda: Signal(pieces=(Step(0.0, 1.0, 1.0),)), "pieces"),
    ],
)
def test_construction_refuses_bad_values(make, parameter: str) -> None:
    with pytest.raises(ParameterError) as info:
        make()
    assert info.value.parameter == parameter


def test_piecewise_with_lower_continuity_accepts_a_kink() -> None:
    pw = Piecewise((0.0, 1.0, 2.0), ((0.0, 1.0), (1.0, 0.0)), continuity=0)
    assert signals.Signal(pieces=(pw,)).evaluate(1.0).tolist() == [1.0, 0.0, 0.0]


def test_simulator_refuses_pulses_in_a_reference_and_pieces_in_a_disturbance() -> None:
    P = hosmc.inverted_pendulum()
    with pytest.raises(ParameterError, match="no derivatives") as info:
        hosmc.simulate(P, "smc", x0=(0.0, 0.0), T=0.1, Ts=1e-3, reference=hosmc.pulse(1.0, 0.05))
    assert info.value.parameter == "reference" and "smooth step" in str(info.value)
    with pytest.raises(ParameterError) as info:
        hosmc.simulate(P, "smc", x0=(0.0, 0.0), T=0.1, Ts=1e-3, rho=signals.smooth_step(1.0, rise=0.1))
    assert info.value.parameter == "rho"


def test_csv_table(tmp_path: Path) -> None:
    f = tmp_path / "ref.csv"
    f.write_text("time, angle\n0, 0\n0.5, 0.1  # a comment\n\n1.0, 0.05\n2.0, 0.0\n")
    tab = Table.from_csv(f)
    assert tab.times == (0.0, 0.5, 1.0, 2.0) and tab.values == (0.0, 0.1, 0.05, 0.0)
    assert tab == Table((0.0, 0.5, 1.0, 2.0), (0.0, 0.1, 0.05, 0.0))
    f.write_text("0, 0\n1, 2, 3\n")
    with pytest.raises(InputError, match=r"line 2: expected two numbers"):
        Table.from_csv(f)


# -- scenario files ----------------------------------------------------------------------------------

GOOD = """
base = "{base}"
[scenario]
name = "refs"
T = 4.0
controllers = ["super_twisting"]
[metrics]
chattering_window = [1.0, 4.0]
[initial]
x = 0.0
[disturbance.rho]
sines = []
[disturbance.d_u]
pulses = []
[reference]
offset = 0.1
ramps = [{{at = 1.5, to = -0.1, duration = 1.0, blend = 0.2}}]
steps = [{{at = 0.5, to = 0.2, rise = 0.3}}]
sines = [{{amplitude = 0.01, omega = 3.0}}]
tables = [{{file = "data/ref.csv", bc = "natural"}}, {{times = [0.0, 1.0, 2.0], values = [0.0, 0.02, 0.0]}}]
piecewise = [{{breaks = [0, 1, 2], coefficients = [[0, 0, 0.01], [0.01, 0.02, -0.01]], continuity = 1}}]
"""


@pytest.fixture
def good(tmp_path: Path) -> Path:
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "ref.csv").write_text("t,x\n0,0\n1,0.05\n2,0\n3,0.02\n")
    f = tmp_path / "refs.toml"
    f.write_text(GOOD.format(base=(ROOT / "scenarios" / "setpoint.toml").as_posix()))
    return f


def test_scenario_reference_keys(good: Path) -> None:
    sc = load(good)
    ref = sc.reference
    assert ref.offset == 0.0 and len(ref.sines) == 1 and len(ref.pieces) == 4
    prof = ref.pieces[0]
    assert prof == Profile(0.1, (Step(0.5, 0.2, 0.3), Ramp(1.5, -0.1, 1.0, 0.2)))  # moves in time order
    tables = [p for p in ref.pieces if isinstance(p, Table)]
    assert tables[0].values == (0.0, 0.05, 0.0, 0.02) and tables[0].bc == "natural"
    assert tables[0].source == str(good.parent / "data" / "ref.csv")
    assert [type(p) for p in ref.pieces].count(Piecewise) == 1
    x = ref.evaluate([0.0, 0.8, 2.5, 10.0])[:, 0]
    extra = hosmc.sine(0.01, 3.0).evaluate([0.0, 0.8, 2.5, 10.0])[:, 0]
    tabs = sum(Signal(pieces=(p,)).evaluate([0.0, 0.8, 2.5, 10.0])[:, 0] for p in ref.pieces[1:])
    np.testing.assert_allclose(x - extra - tabs, [0.1, 0.2, -0.1, -0.1], atol=1e-15)
    res = sc.run("super_twisting")
    assert res.status == "ok" and np.abs(res["x"] - res["x_d"])[res.t > 1.0].max() < 0.05


def test_a_table_file_is_relative_to_the_file_that_names_it(good: Path, tmp_path: Path) -> None:
    sub = tmp_path / "elsewhere"
    sub.mkdir()
    v = sub / "variant.toml"
    v.write_text('base = "../refs.toml"\n[scenario]\nname = "variant"\n')
    assert load(v).reference == load(good).reference


BAD = [
    ("reference.steps.0.rise=0", "reference.steps.0.rise", "must be > 0"),
    ("reference.steps.0.at=1.3", "reference.ramps.0.at", "the previous move is reference.steps.0"),
    ("reference.steps.0.smoothness=4", "reference.steps.0.smoothness", "<= 3"),
    ("reference.ramps.0.blend=0.6", "reference.ramps.0.blend", "be in [0, duration / 2 = 0.5] s"),
    ("reference.ramps.0.kind=\"x\"", "reference.ramps.0.kind", "unknown key"),
    ("reference.pulses=[{magnitude=1.0,start=0.1}]", "reference.pulses", "no derivatives"),
    ("reference.piecewise.0.breaks=[0,2,1]", "reference.piecewise.0.breaks.2", "strictly increasing"),
    ("reference.piecewise.0.coefficients.1=[0.02,0.02,0]", "reference.piecewise.0.coefficients.1", "the value"),
    ("reference.piecewise.0.continuity=3", "reference.piecewise.0.continuity", "<= 2"),
    ("reference.tables.0.file=\"nope.csv\"", "reference.tables.0.file", "file not found"),
    ("reference.tables.0.bc=\"periodic\"", "reference.tables.0.bc", "one of"),
    ("reference.tables.1.times=[0,1,1]", "reference.tables.1.times.2", "strictly increasing"),
    ("reference.tables.1.times=[0]", "reference.tables.1.times", "2 to"),
    ("reference.tables.1.values=[0,\"x\",0]", "reference.tables.1.values.1", "expected a number"),
    ("reference.tables.1.file=\"data/ref.csv\"", "reference.tables.1", "either 'file'"),
    ("reference.steps.0.to=nan", "reference.steps.0.to", "not NaN"),
    ("disturbance.rho.steps=[{at=0.0,to=1.0,rise=0.1}]", "disturbance.rho.steps", "unknown key"),
]


@pytest.mark.parametrize(("override", "key", "problem"), BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_reference_is_one_line_exit_2(good: Path, override: str, key: str, problem: str,
                                          capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    assert cli.main(["check", str(good), "--set", override]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert f"refs.toml: key '{key}'" in err and problem in err, err
    assert "(got " in err or problem in ("unknown key", "either 'file'"), err  # the value, where there is one


def test_bad_csv_line_names_file_key_and_line(good: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (good.parent / "data" / "ref.csv").write_text("t,x\n0,0\n1,abc\n")
    assert cli.main(["check", str(good)]) == 2
    err = capsys.readouterr().err.strip()
    assert "key 'reference.tables.0.file'" in err and "ref.csv: line 3" in err and "'1,abc'" in err


def test_shipped_example_uses_the_new_references(capsys: pytest.CaptureFixture[str]) -> None:
    sc = load(EXAMPLE)
    assert sc.reference.pieces and isinstance(sc.reference.pieces[0], Profile)
    assert cli.main(["check", str(EXAMPLE)]) == 0
    assert cli.main(["list"]) == 0
    assert "examples/setpoint_profile.toml" in capsys.readouterr().out


def test_horizon_scales_steps_and_ramps_whole() -> None:
    """``--horizon``: the same profile, faster; each level is reached at the scaled time."""
    full, short = load(EXAMPLE), load(EXAMPLE, horizon=2.0)
    k = 2.0 / full.T
    a, b = full.reference.pieces[0], short.reference.pieces[0]
    assert [m.to for m in a.moves] == [m.to for m in b.moves]
    t = np.linspace(0.0, full.T, 501)
    np.testing.assert_allclose(short.reference.evaluate(k * t)[:, 0], full.reference.evaluate(t)[:, 0], atol=1e-12)


def test_the_python_examples_of_the_docs_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    text = (ROOT / "docs" / "references.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks
    monkeypatch.chdir(tmp_path)
    (tmp_path / "theta_d.csv").write_text("t,theta\n0,0\n1,0.1\n2,0\n")
    ns: dict = {}
    for code in blocks:
        exec(compile(code, "docs/references.md", "exec"), ns)  # noqa: S102 - the documentation's own example
    assert ns["xs"].shape == (201, 3)
    np.testing.assert_allclose(ns["xs"][:, 0], ns["r"].evaluate(np.linspace(0.0, 2.0, 201))[:, 0])


def test_a_study_varies_a_step_relative_to_the_file(tmp_path: Path) -> None:
    """``relative`` on ``reference.steps.0.to`` and ``reference.offset`` reads the values the file states."""
    from hosmc.study.spec import load_study

    (tmp_path / "s.toml").write_text(
        f'[study]\nname = "s"\nbase = "{EXAMPLE.as_posix()}"\ncontrollers = ["apid_tosmc"]\nmode = "monte_carlo"\n'
        'samples = 8\nseed = 1\n[[vary]]\nkey = "reference.steps.0.to"\ndist = "relative"\npct = 10.0\n'
    )
    study = load_study(tmp_path / "s.toml")
    tos = [study.scenario(j).reference.pieces[0].moves[0].to for j in range(study.n_samples)]
    assert len(set(tos)) == 8 and all(0.09 <= v <= 0.11 for v in tos)


@pytest.mark.parametrize("make", [
    lambda **kw: signals.smooth_step(0.3, at=0.5, rise=0.4, **kw),
    lambda **kw: signals.ramp(2.0, at=1.0, duration=2.0, blend=0.4, **kw),
    lambda **kw: signals.profile(**kw),
])  # fmt: skip
def test_the_level_before_a_move_is_offset_and_start_is_deprecated(make) -> None:
    """``start`` is a time in ``pulse`` and was a level here: the level is ``offset`` now, ``start`` still works."""
    new = make(offset=-0.1)
    with pytest.warns(DeprecationWarning, match=r"start=\.\.\.\) is deprecated.*'offset'"):
        old = make(start=-0.1)
    assert old == new and new.evaluate(0.0)[0] == -0.1
    with pytest.raises(InputError, match="as 'offset' only"):
        make(offset=0.2, start=-0.1)


def test_the_packed_layout_has_one_decoder() -> None:
    """What :meth:`Signal.pack` writes, the accessors every kernel reads through give back, piece count included."""
    sig = Signal(0.25, (hosmc.Sine(1.0, 2.0, 0.3), hosmc.Sine(-0.5, 7.0)),
                 (hosmc.Pulse(10.0, 1.0, 0.01), hosmc.Pulse(-3.0, 2.0, 0.5), hosmc.Pulse(1.0, 4.0, 1e-3)))  # fmt: skip
    with_piece = signals.smooth_step(0.3, at=0.5, rise=0.4) + sig
    for s in (sig, with_piece):
        p = s.pack()
        assert [signals._sine(p, i) for i in range(int(p[1]))] == [(x.amplitude, x.omega, x.phase) for x in s.sines]
        j0 = signals._pulse_count_at(p)
        assert int(p[j0]) == len(s.pulses)
        assert [signals._pulse(p, j0, i) for i in range(int(p[j0]))] == [
            (x.magnitude, x.start, x.duration) for x in s.pulses
        ]
        assert int(p[signals._piece_count_at(p)]) == len(s.pieces)
    # and the kernels that read through them agree with the definitions
    p = sig.pack()
    t = 2.3
    assert signals.signal_point(p, t) == pytest.approx(0.25 + math.sin(2.0 * t + 0.3) - 0.5 * math.sin(7.0 * t) - 3.0)
    assert signals.signal_pulse_average(p, 1.0, 1.02) == pytest.approx(10.0 * 0.01 / 0.02)
