"""The real-time loop over UDP (hosmc.hil): wire format, statistics, and the loop on loopback.

The loop tests run the plant and the controller in two threads of this process on 127.0.0.1. Timing is
never asserted (the machine is shared); what is asserted holds whatever the timing: with no packet lost the
trajectory is ``hosmc.simulate``'s bit for bit (the plant waits for the control of each sample), and with
injected loss exactly the injected samples take the fallback.
"""

from __future__ import annotations

import math
import socket
import struct
import threading
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hosmc import cli
from hosmc.hil import ControlClient, Impairment, PlantServer
from hosmc.hil.protocol import SIZE, Kind, Packet, ProtocolError, decode, encode, key_of, session_of
from hosmc.hil.stats import deadline_misses, spread, timing_stats
from hosmc.realtime import RealtimeController
from hosmc.scenario import ScenarioError
from hosmc.scenario_io import load

ROOT = Path(__file__).resolve().parents[1]
SETPOINT = ROOT / "scenarios" / "setpoint.toml"
COMPARED = ("x", "x_dot", "u", "u_applied", "x_d", "x_d_dot", "x_d_ddot", "e", "rho", "d_u")
KEY = bytes(range(16))


# -- wire format ----------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", list(Kind))
def test_packet_round_trip_is_exact(kind: Kind) -> None:
    p = Packet(kind, 0xDEADBEEF, 2**32 - 1, 123456, 1.2345678901234567, -0.0, math.pi, -1e-300, 1)
    data = encode(p, KEY)
    assert len(data) == SIZE == 72
    q = decode(data, KEY)
    assert q == p and math.copysign(1.0, q.a) == -1.0  # every field, the sign of zero included
    assert isinstance(q.kind, Kind)


def test_every_single_byte_corruption_is_rejected_by_the_checksum() -> None:
    data = encode(Packet(Kind.MEASUREMENT, 7, 3, 4, 0.004, 0.1, 0.2, 0.3), KEY)
    for i in range(SIZE):
        for flip in (0x01, 0x80, 0xFF):
            bad = data[:i] + bytes([data[i] ^ flip]) + data[i + 1 :]
            with pytest.raises(ProtocolError) as err:
                decode(bad, KEY)
            assert err.value.reason == "checksum", (i, flip)


def _with_crc(body: bytes) -> bytes:
    """A datagram of ``body`` with a valid checksum (its tag: 16 zero bytes)."""
    signed = body + bytes(16)
    return signed + struct.pack("<I", zlib.crc32(signed))


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (b"", "size"),
        (encode(Packet(Kind.HELLO, 1, 0, 0, 0.0), KEY) + b"\x00", "size"),
        (_with_crc(struct.pack("<2sBBIIIddddI", b"XX", 2, 2, 0, 0, 0, 0, 0, 0, 0, 0)), "magic"),
        (_with_crc(struct.pack("<2sBBIIIddddI", b"HM", 1, 2, 0, 0, 0, 0, 0, 0, 0, 0)), "version"),
        (_with_crc(struct.pack("<2sBBIIIddddI", b"HM", 2, 9, 0, 0, 0, 0, 0, 0, 0, 0)), "kind"),
        (_with_crc(struct.pack("<2sBBIIIddddI", b"HM", 2, 2, 0, 0, 0, 0, 0, 0, 0, 0)), "unauthenticated"),
        (encode(Packet(Kind.HELLO, 1, 0, 0, 0.0), bytes(16)), "unauthenticated"),  # another run's token
    ],
)
def test_malformed_datagrams_name_their_reason(data: bytes, reason: str) -> None:
    with pytest.raises(ProtocolError) as err:
        decode(data, KEY)
    assert err.value.reason == reason


def test_session_digest_separates_runs() -> None:
    base = session_of("setpoint", "smc", 0.0, 1e-3, 1000)
    assert base == session_of("setpoint", "smc", 0.0, 1e-3, 1000)
    others = {session_of("path", "smc", 0.0, 1e-3, 1000), session_of("setpoint", "smc", 0.0, 1e-4, 1000),
              session_of("setpoint", "smc", 0.0, 1e-3, 999), session_of("setpoint", "smc", 1.0, 1e-3, 1000),
              session_of("setpoint", "atosmc", 0.0, 1e-3, 1000)}  # fmt: skip
    assert base not in others and len(others) == 5


# -- statistics -----------------------------------------------------------------------------------


def test_stats_on_known_inputs() -> None:
    d = np.array([0, 10, 20, 30, 40], dtype=np.int64)  # deadlines [ns]
    sent = np.array([1, 10, 25, 30, 41], dtype=np.int64)
    done = np.array([5, 21, 28, 45], dtype=np.int64)  # sample 1 ends after d_2, sample 3 after d_4
    assert deadline_misses(d, done).tolist() == [False, True, False, True]
    st = timing_stats(
        Ts=1e-8, deadlines_ns=d, sent_ns=sent, done_ns=done, rtt_ns=np.array([2.0, 4.0, 6.0]),
        compute_s=np.array([1e-6]), lost=2, late=1, rejected={"checksum": 3}, load_before=(1.0, 2.0, 3.0),
        load_after=(1.5, 2.0, 3.0), fallback="zero", timeout=0.5, work_ns=np.array([3, 1, 2, 4]),
    )  # fmt: skip
    assert (st.samples, st.integrated, st.deadline_misses, st.miss_share) == (5, 4, 2, 0.5)
    # lateness of the instants: 1, 0, 5, 0, 1 ns
    assert st.jitter["p50"] == pytest.approx(1e-9) and st.jitter["max"] == pytest.approx(5e-9)
    assert st.jitter["p99"] == pytest.approx((1 + 0.96 * 4) * 1e-9)  # linear interpolation between 1 and 5
    assert st.latency["p50"] == pytest.approx(4e-9) and st.latency["n"] == 3
    assert st.wall_s == pytest.approx(45e-9)
    assert st.plant["p50"] == pytest.approx(2.5e-9) and st.plant["max"] == pytest.approx(4e-9)
    assert (st.lost, st.late, st.rejected) == (2, 1, {"checksum": 3})
    assert any("2 of 4 (50.00 %)" in line for line in st.lines())


def test_spread_percentiles_and_empty() -> None:
    s = spread(np.arange(1.0, 101.0))
    assert (s["p50"], s["max"], s["n"]) == (50.5, 100.0, 100)
    assert s["p99"] == pytest.approx(99.01)
    e = spread([])
    assert math.isnan(e["p50"]) and e["n"] == 0


# -- the loop on loopback -------------------------------------------------------------------------


@pytest.fixture(scope="module", autouse=True)
def _compiled_once() -> None:
    """Build one plant side before the loop tests: its one-period call is compiled once per process (a few
    seconds), which would otherwise be charged to whichever test comes first."""
    PlantServer(load(SETPOINT, horizon=0.1)).close()


def run_loop(
    sc: Any, name: str = "apid_tosmc", *, plant_kw: dict | None = None, ctrl_kw: dict | None = None,
    controller: Any = None, before_controller: Any = None, servers: dict[str, Any] | None = None,
) -> tuple[Any, Any]:  # fmt: skip
    """Run a plant server and a control client in two threads; return (HilRun, ControlReport)."""
    server = PlantServer(sc, name, **({"timeout": 5.0} | (plant_kw or {})))
    if servers is not None:
        servers["server"] = server
    client = ControlClient(sc, name if controller is None else controller, plant=server.address,
                           **({"token": server.token} | (ctrl_kw or {})))  # fmt: skip
    if servers is not None:
        servers["client"] = client
    out: dict[str, Any] = {}

    def side(key: str, fn: Any) -> None:
        try:
            out[key] = fn()
        except BaseException as err:  # noqa: BLE001  (re-raised in the test's thread)
            out[key + "_error"] = err

    tp = threading.Thread(target=side, args=("plant", server.run))
    tp.start()
    if before_controller is not None:
        before_controller(server.address)
    tc = threading.Thread(target=side, args=("control", client.run))
    tc.start()
    tp.join(120)
    tc.join(120)
    server.close()
    client.close()
    for k in ("plant_error", "control_error"):
        if k in out:
            raise out[k]
    return out["plant"], out["control"]


def assert_equal_to_simulate(run: Any, sc: Any, name: str = "apid_tosmc") -> None:
    ref = sc.run(name)
    res = run.result
    assert res.status == ref.status and len(res.t) == len(ref.t)
    assert np.array_equal(res.t, ref.t)
    for s in COMPARED:
        assert np.array_equal(res[s], ref[s]), s
    assert res.final_state == ref.final_state


def test_one_second_at_1khz_equals_simulate_bit_for_bit() -> None:
    sc = load(SETPOINT, horizon=1.0)  # the 1000 N pulse moves to t = 0.25 s: it is inside the run
    run, rep = run_loop(sc)
    assert_equal_to_simulate(run, sc)
    st = run.stats
    assert (st.samples, st.integrated, st.lost, st.late) == (1001, 1000, 0, 0)
    assert st.latency["n"] == 1001 and rep.measurements == 1001 and rep.gaps == 0 and rep.stopped
    assert st.plant["n"] == 1000 and st.plant["p50"] > 0.0
    assert np.all(run.result["hil.fallback"] == 0.0)
    assert np.all(run.result["hil.jitter"] >= 0.0)  # the pacing never sends early
    assert 0 <= st.deadline_misses <= st.integrated


def test_late_controls_miss_deadlines_but_keep_the_trajectory() -> None:
    """Lock-step with a deadline: every reply is 2 ms late at Ts = 1 ms, each sample misses its deadline,
    and the trajectory is still simulate()'s because the plant waits for the control of each sample."""
    sc = load(SETPOINT, horizon=0.2)
    run, _ = run_loop(sc, ctrl_kw={"impairment": Impairment(delay=2e-3)})
    assert_equal_to_simulate(run, sc)
    assert run.stats.deadline_misses == run.stats.integrated == 200
    assert run.stats.latency["p50"] >= 2e-3


@pytest.mark.parametrize("fallback", ["hold", "zero"])
def test_injected_loss_takes_the_fallback_at_exactly_those_samples(fallback: str) -> None:
    sc = load(SETPOINT, horizon=0.3)
    imp = Impairment(loss=0.01, seed=3)
    run, rep = run_loop(sc, plant_kw={"timeout": 0.3, "fallback": fallback}, ctrl_kw={"impairment": imp})
    lost = rep.dropped
    assert 1 <= len(lost) <= 10  # the seeded draws, whatever they are, as long as some are lost
    assert run.fallback_samples == lost and run.stats.lost == len(lost)
    res, ref = run.result, sc.run("apid_tosmc")
    first = lost[0]
    u = res["u"]
    for k in lost:
        assert u[k] == (0.0 if fallback == "zero" else u[k - 1] if k > 0 else 0.0)
    # up to the first lost sample the run is simulate()'s; from the sample after it the state differs
    assert np.array_equal(res["u"][:first], ref["u"][:first])
    assert np.array_equal(res["x"][: first + 1], ref["x"][: first + 1])
    assert res["x"][first + 1] != ref["x"][first + 1]
    assert np.flatnonzero(res["hil.fallback"]).tolist() == lost
    assert np.all(np.isnan(res["hil.latency"][lost]))


def test_corrupted_and_stray_datagrams_are_counted_and_dropped() -> None:
    """A corrupted control is rejected by its checksum (its sample takes the fallback); junk from elsewhere
    is counted by reason and changes nothing."""
    sc = load(SETPOINT, horizon=0.3)
    seen: dict[str, Any] = {}

    def junk(addr: tuple[str, int]) -> None:
        key = key_of(seen["server"].token)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(b"short", addr)
            s.sendto(_with_crc(struct.pack("<2sBBIIIddddI", b"HM", 7, 2, 0, 0, 0, 0, 0, 0, 0, 0)), addr)
            s.sendto(encode(Packet(Kind.HELLO, 12345, 0, 0, 0.0), key), addr)  # another session

    run, rep = run_loop(sc, before_controller=junk, plant_kw={"timeout": 0.3}, servers=seen,
                        ctrl_kw={"impairment": Impairment(corrupt=0.01, seed=5)})  # fmt: skip
    rej = run.stats.rejected
    assert (rej["size"], rej["version"], rej["foreign"]) == (1, 1, 1)
    assert rej["checksum"] == len(rep.corrupted) >= 1
    assert run.fallback_samples == rep.corrupted


class Recording:
    """A controller object with the step interface, recording the ``u_prev`` it is given."""

    def __init__(self, sc: Any) -> None:
        self.rt = RealtimeController(sc.plant, sc.controllers["apid_tosmc"], sc.Ts)
        self.u_prev: list[float] = []

    def step(self, t, x, x_dot, x_d=0.0, x_d_dot=0.0, x_d_ddot=0.0, u_prev=None):
        self.u_prev.append(u_prev)
        return self.rt.step(t, x, x_dot, x_d, x_d_dot, x_d_ddot, u_prev=u_prev)


def test_plant_sends_back_the_limited_control_as_u_prev() -> None:
    """A controller object with the step interface plugs in; u_prev is the saturated control applied over
    the previous period (0 at the first sample), or the fallback after a lost sample."""
    sc = load(SETPOINT, horizon=0.3, overrides={"actuator.u_max": 20.0})
    ctl = Recording(sc)
    run, _ = run_loop(sc, controller=ctl)
    ua = run.result["u_applied"]
    assert np.max(np.abs(run.result["u"])) > 20.0  # the saturation is active
    assert ctl.u_prev[0] == 0.0 and ctl.u_prev[1:] == ua[:-1].tolist()
    assert_equal_to_simulate(run, sc)  # the anti-windup (on by default) saw what simulate()'s loop passes
    # and it matters: the same measurements without u_prev give other controls
    blind = RealtimeController(sc.plant, sc.controllers["apid_tosmc"], sc.Ts)
    res = run.result
    u_blind = [blind.step(t, x, xd, r, rd, rdd) for t, x, xd, r, rd, rdd in zip(
        res.t, res["x"], res["x_dot"], res["x_d"], res["x_d_dot"], res["x_d_ddot"], strict=True)]  # fmt: skip
    assert not np.array_equal(u_blind, res["u"])


def test_unsupported_scenario_features_are_refused_by_key() -> None:
    sc = load(SETPOINT, horizon=0.1, overrides={"sensor.sigma_x": 1e-3})
    with pytest.raises(ScenarioError, match=r"sensor\.sigma_x"):
        PlantServer(sc)
    sc = load(SETPOINT, horizon=0.1, overrides={"sensor.delay": 2})
    with pytest.raises(ScenarioError, match=r"sensor\.delay"):
        ControlClient(sc, plant=("127.0.0.1", 9), token="00" * 16)


def test_the_whole_actuator_chain_runs_on_the_plant_side() -> None:
    """Rate limit, lag and faults keep their memory from period to period: the run is simulate()'s bit for
    bit, and the u_prev sent back is the limiter's output (clip, then rate limit), recomputed here."""
    act = {"actuator.u_max": 25.0, "actuator.rate_max": 1e4, "actuator.lag": 0.003, "actuator.bias": 2.0,
           "actuator.bias_onset": 0.1, "actuator.stuck_onset": 0.25}  # fmt: skip
    sc = load(SETPOINT, horizon=0.3, overrides=act)
    ctl = Recording(sc)
    run, _ = run_loop(sc, controller=ctl)
    assert_equal_to_simulate(run, sc)
    u = run.result["u"]
    limited, prev = [], 0.0
    for v in u[:-1]:
        c = min(max(v, -25.0), 25.0)
        prev = min(max(c, prev - 1e4 * sc.Ts), prev + 1e4 * sc.Ts)
        limited.append(prev)
    assert ctl.u_prev == [0.0, *limited]
    assert any(abs(a - min(max(v, -25.0), 25.0)) > 0 for a, v in zip(limited, u, strict=False))  # the rate binds


# -- command line ---------------------------------------------------------------------------------


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_file(path: Path, seconds: float = 120.0) -> None:
    """Wait until the plant has published its token file (it compiles its side first)."""
    import time

    end = time.monotonic() + seconds
    while not path.exists():
        assert time.monotonic() < end, f"{path} did not appear"
        time.sleep(0.02)


def test_cli_pair_writes_the_trace_in_the_run_layout(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    port = _free_port()
    out = tmp_path / "hil"
    tok = tmp_path / "token"
    common = [str(SETPOINT), "--horizon", "0.2"]
    codes: dict[str, int] = {}
    tp = threading.Thread(target=lambda: codes.setdefault("plant", cli.main(
        ["hil", "plant", *common, "--listen", f"127.0.0.1:{port}", "--timeout", "5", "--out", str(out),
         "--token-file", str(tok)])))  # fmt: skip
    tp.start()
    wait_for_file(tok)
    assert tok.stat().st_mode & 0o777 == 0o600  # only its user can read it
    ctrl = ["hil", "control", *common, "--controller", "apid_tosmc", "--plant", f"127.0.0.1:{port}",
            "--token-file", str(tok)]  # fmt: skip
    codes["control"] = cli.main(ctrl)
    tp.join(60)
    assert codes == {"plant": 0, "control": 0}
    assert not tok.exists()  # removed at the end of the run
    text = capsys.readouterr().out
    assert "deadline misses:" in text and "round-trip latency:" in text and "load average" in text
    assert f"--token-file {tok}" in text  # the controller's command line, printed by the plant
    data = np.loadtxt(out / "apid_tosmc.csv", delimiter=",", skiprows=1)
    header = (out / "apid_tosmc.csv").read_text().splitlines()[0].split(",")
    ref = load(SETPOINT, horizon=0.2).run("apid_tosmc")
    assert np.array_equal(data[:, header.index("x")], ref["x"])
    assert np.array_equal(data[:, header.index("u")], ref["u"])
    import json

    meta = json.loads((out / "apid_tosmc.json").read_text())
    stats = json.loads((out / "hil.json").read_text())
    assert meta["hil"]["samples"] == stats["samples"] == 201 and meta["status"] == "ok"
    # the ownership rule of every command: the directory is hil's, with the files it wrote, and another
    # command does not write into it (hosmc run --force replaces only its own output)
    from hosmc import outdir

    assert outdir.owner(out) == ("hil", {"apid_tosmc.csv", "apid_tosmc.json", "hil.json"})
    capsys.readouterr()
    before = (out / "hil.json").read_bytes()
    assert cli.main(["run", str(SETPOINT), "--horizon", "0.2", "--out", str(out), "--force", "--no-plots"]) == 2
    assert "'hosmc hil'" in capsys.readouterr().err and (out / "hil.json").read_bytes() == before


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["hil"], "name a side"),
        (["hil", "plant", str(SETPOINT), "--listen", "nowhere"], "--listen"),
        (["hil", "plant", str(SETPOINT), "--fallback", "keep"], "invalid choice"),
        (["hil", "plant", str(SETPOINT), "--loss", "1.5"], "loss"),
        (["hil", "plant", str(SETPOINT), "--set", "x=1"], "unrecognized"),
        (["hil", "control", str(SETPOINT), "--controller", "smc", "--token", "0" * 32], "--controller"),
        (["hil", "control", str(SETPOINT), "--controller", "apid_tosmc", "--token", "0" * 32,
          "--factory", "nosuchmodule:f"], "--factory"),  # fmt: skip
    ],
)
def test_cli_bad_input_is_one_line_exit_2(argv: list[str], match: str, capsys: pytest.CaptureFixture) -> None:
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith("hosmc: error: ") and match in err, err


def test_cli_refuses_a_non_empty_out(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    (tmp_path / "keep.txt").write_text("earlier result")
    assert cli.main(["hil", "plant", str(SETPOINT), "--out", str(tmp_path)]) == 2
    assert "--out" in capsys.readouterr().err
    assert (tmp_path / "keep.txt").read_text() == "earlier result"


def test_compiled_period_equals_the_python_call_through_a_failure() -> None:
    """The plant side's one-period call (SampleStepper(specialize=True)) gives what the call from Python gives,
    up to and including the period where the plant leaves its valid region."""
    from hosmc.adapters._stepper import SampleStepper

    sc = load(SETPOINT, horizon=1.0)
    a = SampleStepper(sc.plant, sc.Ts, sc.n_sub, sc.rho, sc.d_u, sc.actuator)
    b = SampleStepper(sc.plant, sc.Ts, sc.n_sub, sc.rho, sc.d_u, sc.actuator, specialize=True)
    xa = xb = (0.3, 0.0)
    for k in range(1000):
        u = 40.0 * math.sin(0.01 * k)  # pushes the pole over within the horizon
        ra, rb = a.advance(k * sc.Ts, *xa, u), b.advance(k * sc.Ts, *xb, u)
        assert ra[:4] == rb[:4] and np.array_equal(ra[4], rb[4], equal_nan=True), k
        assert np.array_equal(a.recorded()[:8], b.recorded()[:8]) and a.reason is b.reason
        if ra[0] != "ok":
            break
        xa, xb = ra[1:3], rb[1:3]
    assert ra[0] == "left_valid_region" and math.isfinite(ra[4])


def test_lost_measurements_are_gaps_on_the_controller_side() -> None:
    """A measurement the plant's link drops never reaches the controller (a gap there); its sample times out
    on the plant side and takes the fallback."""
    sc = load(SETPOINT, horizon=0.3)
    seen: dict[str, Any] = {}
    run, rep = run_loop(
        sc, plant_kw={"timeout": 0.3, "impairment": Impairment(loss=0.01, seed=11)}, ctrl_kw={"idle_timeout": 2.0},
        servers=seen,
    )  # fmt: skip
    n = len(run.result.t) - 1
    dropped = seen["server"].endpoint.dropped
    assert 1 <= len(dropped) <= 10
    assert run.fallback_samples == dropped and run.stats.lost == len(dropped)
    assert rep.gaps == len([k for k in dropped if k < n])  # a gap is seen when a later measurement arrives
    assert rep.measurements == n + 1 - len(dropped)


@pytest.mark.slow
def test_the_two_commands_in_two_processes(tmp_path: Path) -> None:
    """``hosmc hil plant`` and ``hosmc hil control`` as two processes (each compiles its side: slow)."""
    import subprocess
    import sys

    port = _free_port()
    out = tmp_path / "hil"
    run = [sys.executable, "-c", "import sys; from hosmc.cli import main; sys.exit(main(sys.argv[1:]))"]
    common = [str(SETPOINT), "--horizon", "0.5"]
    tok = tmp_path / "token"
    plant = subprocess.Popen(
        [*run, "hil", "plant", *common, "--listen", f"127.0.0.1:{port}", "--timeout", "5", "--out", str(out),
         "--token-file", str(tok)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    wait_for_file(tok, 300.0)
    ctrl = subprocess.run(
        [*run, "hil", "control", *common, "--controller", "apid_tosmc", "--plant", f"127.0.0.1:{port}",
         "--token-file", str(tok)],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    p_out, p_err = plant.communicate(timeout=300)
    assert plant.returncode == 0 and ctrl.returncode == 0, (p_err, ctrl.stderr)
    assert "answered 501 measurements" in ctrl.stdout and "deadline misses:" in p_out
    data = np.loadtxt(out / "apid_tosmc.csv", delimiter=",", skiprows=1)
    header = (out / "apid_tosmc.csv").read_text().splitlines()[0].split(",")
    ref = load(SETPOINT, horizon=0.5).run("apid_tosmc")
    for s in ("x", "x_dot", "u", "u_applied"):
        assert np.array_equal(data[:, header.index(s)], ref[s]), s


def test_plant_drops_replayed_stale_and_future_controls() -> None:
    """On the plant side: a sequence number not above the last is out of order, a control of an earlier
    sample is late, one of a later sample is out of order; only the control of the awaited sample acts."""
    import time

    sc = load(SETPOINT, horizon=0.1)
    server = PlantServer(sc)
    sess, key = server.session, key_of(server.token)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as ctl:
        ctl.bind(("127.0.0.1", 0))
        me = ctl.getsockname()

        def send(kind: Kind, seq: int, k: int, u: float = 0.0) -> None:
            ctl.sendto(encode(Packet(kind, sess, seq, k, k * sc.Ts, u), key), server.address)

        send(Kind.HELLO, 5, 0)
        assert server._await_hello() == me
        send(Kind.CONTROL, 4, 0, 1.0)  # replayed: seq not above the hello's
        send(Kind.CONTROL, 6, 3, 2.0)  # a later sample's
        send(Kind.CONTROL, 7, 0, 3.0)  # the awaited one
        end = time.perf_counter_ns() + 2_000_000_000
        p, _ = server._await_control(0, end)
        assert p is not None and (p.k, p.a) == (0, 3.0)
        send(Kind.CONTROL, 8, 0, 4.0)  # sample 0 again, while sample 1 is awaited: late
        send(Kind.CONTROL, 9, 1, 5.0)
        p, _ = server._await_control(1, time.perf_counter_ns() + 2_000_000_000)
        assert p is not None and (p.k, p.a) == (1, 5.0)
        assert server.rejected["out_of_order"] == 2 and server.late == 1
        p, _ = server._await_control(2, time.perf_counter_ns() + 50_000_000)  # nothing comes: None
        assert p is None
    server.close()


def test_a_controller_of_another_name_is_not_answered() -> None:
    """The session names the controller: a plant for APID-TOSMC ignores a client running ATOSMC and says so."""
    sc = load(SETPOINT, horizon=0.1)
    with pytest.raises(TimeoutError, match=r"no controller said hello .* packets of another scenario or controller"):
        run_loop(sc, plant_kw={"startup_timeout": 1.0}, ctrl_kw={"startup_timeout": 1.5}, controller="atosmc")


def test_impairment_draws_depend_on_the_seed_and_the_samples_only() -> None:
    """The same seed drops and corrupts the same samples, however many hellos went before; another seed
    others. Loss and corruption rates come out near their probabilities."""
    from hosmc.hil.link import Endpoint

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sink:
        sink.bind(("127.0.0.1", 0))
        to = sink.getsockname()

        def draws(seed: int, hellos: int) -> tuple[list[int], list[int]]:
            ep = Endpoint(impairment=Impairment(loss=0.05, corrupt=0.05, seed=seed), key=KEY)
            for _ in range(hellos):
                ep.send(Packet(Kind.HELLO, 1, 0, 0, 0.0), to)
            for k in range(2000):
                ep.send(Packet(Kind.CONTROL, 1, 0, k, 0.0, 1.0), to)
            ep.close()
            return ep.dropped, ep.corrupted

        a, b, c = draws(7, 0), draws(7, 5), draws(8, 0)
    assert a == b and a != c
    assert 50 <= len(a[0]) <= 150 and 50 <= len(a[1]) <= 150  # 2000 x 0.05 = 100 expected of each
    assert not set(a[0]) & set(a[1])  # a dropped packet is not also counted as corrupted


def test_a_run_that_leaves_the_valid_region_ends_as_simulate_ends_it() -> None:
    """A kick no controller can reject: the real-time run stops at the same sample, with the same status,
    time and state as simulate(), and the controller side gets the stop with that status."""
    kick = [{"magnitude": 2e5, "start": 0.1, "duration": 1e-3}]
    sc = load(SETPOINT, horizon=0.5, overrides={"disturbance.d_u.pulses": kick})
    ref = sc.run("apid_tosmc")
    assert ref.status == "left_valid_region"
    run, rep = run_loop(sc)
    assert_equal_to_simulate(run, sc)
    res = run.result
    assert (res.t_fail, res.state_fail, res.fail_reason) == (ref.t_fail, ref.state_fail, ref.fail_reason)
    assert rep.stopped and rep.status_code == ref.reason.status_code != 0
    assert run.stats.integrated == len(res.t) - 1
