"""Hostile input to the real-time loop (hosmc.hil): other senders, counters at their limits, numbers that are
not finite, options beyond what a socket can wait, addresses that do not resolve.

Every loop here runs on loopback (127.0.0.1 or ::1) for a tenth of a second or less; the fake plant and the
forger are sockets of this process. Each case is one a hostile or broken sender can produce, and each asserts
what the receive rule (:class:`hosmc.hil.protocol.Receiver`) does with it: drop it, count it by reason, and go
on with the run as if it had not come.
"""

from __future__ import annotations

import math
import socket
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_hil import SETPOINT, assert_equal_to_simulate, run_loop

from hosmc import cli
from hosmc.hil import ControlClient, PlantServer
from hosmc.hil import protocol as wire
from hosmc.hil.command import listen_warning
from hosmc.hil.control import controller_of
from hosmc.hil.link import Endpoint, parse_address
from hosmc.hil.plant import scenario_session
from hosmc.hil.protocol import Kind, Packet, Receiver, encode, key_of, new_token, seq_after, session_of
from hosmc.results import Reason
from hosmc.scenario_io import load
from hosmc.signals import reference_eval
from hosmc.validation import ParameterError

WRAP = 2**32


# -- the token: a sender without it never becomes the plant's peer ------------------------------------------------


def test_a_hello_without_the_token_does_not_take_the_plant_over() -> None:
    """A local process knows every public name of the run (so the session digest) and says hello first, with
    a guessed token; the real controller, which has the plant's token, is the one answered, and the forgery
    is counted as unauthenticated."""
    sc = load(SETPOINT, horizon=0.1)
    seen: dict[str, Any] = {}

    def forger(addr: tuple[str, int]) -> None:
        setup = sc.setup("apid_tosmc")
        sess = session_of(sc.name, "apid_tosmc", setup.t0, setup.Ts, setup.n_steps)  # public names
        assert sess == seen["server"].session
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for guess in (bytes(16), b"\xff" * 16, key_of(new_token())):
                s.sendto(encode(Packet(Kind.HELLO, sess, 7, 0, 0.0), guess), addr)
                s.sendto(encode(Packet(Kind.CONTROL, sess, 8, 0, 0.0, 1e3), guess), addr)
        time.sleep(0.2)  # the plant has read them before the real controller starts

    run, rep = run_loop(sc, before_controller=forger, servers=seen)
    assert_equal_to_simulate(run, sc)  # the forged control of sample 0 never acted
    assert run.stats.rejected["unauthenticated"] == 6 and run.stats.lost == 0
    assert rep.measurements == len(run.result.t) and rep.stopped


def test_a_flood_during_the_run_changes_nothing_but_the_counts() -> None:
    """While the loop runs, another local process sends junk of every kind at the plant: short and long
    datagrams, random bytes, well-formed ones without the token, the right token from another address. The
    trajectory is still simulate()'s, and what the plant counts is only ever the reason the junk has."""
    sc = load(SETPOINT, horizon=0.2)
    seen: dict[str, Any] = {}
    sent: dict[str, int] = {}
    rng = np.random.default_rng(1)

    def flood(addr: tuple[str, int]) -> None:
        server = seen["server"]
        key, sess = key_of(server.token), server.session

        def run() -> None:
            junk = {
                "size": lambda i: bytes(rng.integers(0, 256, int(rng.integers(0, 200)), dtype=np.uint8)),
                "unauthenticated": lambda i: encode(Packet(Kind.CONTROL, sess, i, i % 200, 0.0, 1e3), bytes(16)),
                "foreign": lambda i: encode(Packet(Kind.CONTROL, sess, 10**6 + i, i % 200, 0.0, 1e3), key),
            }
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                for i in range(300):
                    reason = ("size", "unauthenticated", "foreign")[i % 3]
                    data = junk[reason](i)
                    if reason == "size" and len(data) == 72:
                        continue
                    s.sendto(data, addr)
                    sent[reason] = sent.get(reason, 0) + 1
                    time.sleep(5e-4)

        seen["flood"] = threading.Thread(target=run)
        seen["flood"].start()

    run, rep = run_loop(sc, before_controller=flood, servers=seen)
    seen["flood"].join(30)
    assert_equal_to_simulate(run, sc)
    assert run.stats.lost == 0 and rep.measurements == len(run.result.t)
    rej = {k: v for k, v in run.stats.rejected.items() if v}
    assert set(rej) <= set(sent) and all(rej[k] <= sent[k] for k in rej), (rej, sent)
    assert sum(rej.values()) >= 50  # most of it arrived while the plant listened (the rest after its stop)


def test_a_controller_with_another_token_is_told_so() -> None:
    sc = load(SETPOINT, horizon=0.1)
    with pytest.raises(TimeoutError, match=r"no controller said hello .* packets with another token"):
        run_loop(sc, plant_kw={"startup_timeout": 1.0}, ctrl_kw={"startup_timeout": 1.5, "token": "ab" * 16})


def test_each_run_draws_its_own_token() -> None:
    tokens = {new_token() for _ in range(100)}
    assert len(tokens) == 100 and all(len(t) == 32 and key_of(t) == bytes.fromhex(t) for t in tokens)
    sc = load(SETPOINT, horizon=0.1)
    a, b = PlantServer(sc), PlantServer(sc)
    try:
        assert a.session == b.session and a.token != b.token  # the same public names, another key
    finally:
        a.close()
        b.close()


@pytest.mark.parametrize("token", ["", "00" * 15, "00" * 17, "zz" * 16, " " * 32])
def test_a_malformed_token_is_a_one_line_error(token: str) -> None:
    with pytest.raises(ParameterError, match=r"'--token' must be the 32 hexadecimal digits"):
        key_of(token, "--token")


def test_listening_beyond_loopback_is_warned_about() -> None:
    assert listen_warning("127.0.0.1", 47011) is None and listen_warning("::1", 1) is None
    for host in ("0.0.0.0", "::", "192.168.1.10"):
        w = listen_warning(host, 47011)
        assert w is not None and "not a loopback address" in w and "token" in w and host in w


def test_the_plant_command_prints_the_warning_before_it_listens(monkeypatch, tmp_path, capsys) -> None:
    """``--listen 0.0.0.0`` is warned about on stderr (the server is replaced here, so nothing listens)."""
    import hosmc.hil.command as command

    class NoServer:
        def __init__(self, *a: Any, **kw: Any) -> None:
            raise ParameterError("test", "server", "not be started here")

    monkeypatch.setattr(command, "PlantServer", NoServer)
    argv = ["hil", "plant", str(SETPOINT), "--listen", "0.0.0.0:47011", "--out", str(tmp_path / "o")]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("hil plant: warning: listening on 0.0.0.0:47011, not a loopback address")
    assert err[1].startswith("hosmc: error: test parameter 'server'")


# -- sequence numbers wrap around -------------------------------------------------------------------------------


def test_seq_after_is_serial_number_arithmetic() -> None:
    assert seq_after(6, 5) and not seq_after(5, 5) and not seq_after(4, 5)
    assert seq_after(0, WRAP - 1) and seq_after(3, WRAP - 2)  # across the wrap
    assert not seq_after(WRAP - 1, 5)  # one datagram at the top of the counter is behind, not far ahead
    assert seq_after(5 + WRAP // 2 - 1, 5) and not seq_after(5 + WRAP // 2, 5)
    assert wire.SEQ_MODULUS == WRAP


def test_a_datagram_at_the_top_of_the_counter_does_not_stop_the_plant() -> None:
    """From the controller's own address and with the token: seq = 2^32 - 1 right after the hello is refused
    as out of order, and the controls that follow in order are still accepted."""
    key = key_of(new_token())
    r = Receiver(key, session=9, k_max=10)
    me = ("127.0.0.1", 5555)
    hello = r.accept(encode(Packet(Kind.HELLO, 9, 5, 0, 0.0), key), me)
    assert hello is not None
    r.bind(me, hello.seq)
    assert r.accept(encode(Packet(Kind.CONTROL, 9, WRAP - 1, 0, 0.0, 1.0), key), me) is None
    for seq in range(6, 12):
        assert r.accept(encode(Packet(Kind.CONTROL, 9, seq, 0, 0.0, 1.0), key), me) is not None, seq
    assert r.rejected["out_of_order"] == 1


@pytest.mark.parametrize("side", ["controller", "plant"])
def test_a_counter_that_wraps_during_the_run_loses_nothing(side: str) -> None:
    """A side whose packet counter starts 20 short of 2^32 wraps to 0 within the run; every sample still gets
    its control, so the run is simulate()'s bit for bit."""
    sc = load(SETPOINT, horizon=0.1)
    seen: dict[str, Any] = {}

    def near_the_top(addr: tuple[str, int]) -> None:
        ep = seen["server" if side == "plant" else "client"].endpoint
        ep.seq = WRAP - 20

    run, rep = run_loop(sc, before_controller=near_the_top, servers=seen)
    assert seen["server" if side == "plant" else "client"].endpoint.seq > WRAP  # it did wrap on the wire
    assert_equal_to_simulate(run, sc)
    assert run.stats.lost == 0 and run.stats.rejected["out_of_order"] == 0
    assert rep.measurements == len(run.result.t) and rep.rejected["out_of_order"] == 0


# -- the controller side against a plant that sends what it must not ---------------------------------------------


def _fake_plant(sc: Any, packets: list[Packet], name: str = "apid_tosmc") -> tuple[Any, dict[int, float]]:
    """Play the plant (it holds the token): wait for the controller's hello, send ``packets`` in order (the
    session, and a sequence number each, filled in), return the controller's report and its controls by k."""
    token = new_token()
    setup = sc.setup(name)
    sess = scenario_session(sc, name, setup)
    ep = Endpoint("127.0.0.1", 0, key=key_of(token))
    client = ControlClient(sc, name, plant=ep.address, token=token, startup_timeout=30.0, idle_timeout=2.0)
    out: dict[str, Any] = {}
    th = threading.Thread(target=lambda: out.setdefault("rep", client.run()))
    th.start()
    try:
        got = ep.recv(30.0)
        assert got is not None
        for p in packets:
            ep.send(p._replace(session=sess), got[1])
            time.sleep(0.002)
        th.join(30)
        controls: dict[int, float] = {}
        decoder = Receiver(key_of(token), sess, setup.n_steps + 1)  # the same rule reads what the controller sent
        while (got := ep.recv(0.0)) is not None:
            r = decoder.accept(*got)
            if r is not None and r.kind is Kind.CONTROL:
                controls[r.k] = r.a
    finally:
        client.close()
        ep.close()
    return out["rep"], controls


def _measurement(sc: Any, k: int, x: float = 0.1, xd: float = 0.0) -> Packet:
    setup = sc.setup("apid_tosmc")
    return Packet(Kind.MEASUREMENT, 0, 0, k, setup.t0 + k * setup.Ts, x, xd, 0.0)


def test_the_controller_ignores_indices_beyond_the_run_and_non_finite_numbers() -> None:
    """One measurement with k = 2^32 - 1, one with a NaN state, one with an infinite time, then a STOP with a
    NaN status and one with status 1.5: each is dropped and counted; the valid measurements around them are
    answered with what a fresh controller answers for them alone, and the valid STOP ends the run."""
    sc = load(SETPOINT, horizon=0.1)
    nan, inf = math.nan, math.inf
    good = [_measurement(sc, k, 0.1 - 0.01 * k, 0.2) for k in range(4)]
    packets = [
        good[0],
        _measurement(sc, WRAP - 1),  # would push the last index past every later one
        good[1],
        _measurement(sc, 2, nan, 0.0),  # would poison the controller's state
        good[2],
        good[3]._replace(k=3, t=inf),
        good[3],
        Packet(Kind.STOP, 0, 0, 4, 0.004, nan),
        Packet(Kind.STOP, 0, 0, 4, 0.004, 1.5),
        Packet(Kind.STOP, 0, 0, 4, 0.004, 0.0),
    ]
    rep, controls = _fake_plant(sc, packets)
    assert rep.stopped and rep.status_code == 0
    assert rep.measurements == 4 and rep.gaps == 0
    rej = rep.rejected
    assert (rej["out_of_range"], rej["non_finite"], rej["out_of_order"]) == (2, 3, 0), rej
    fresh = controller_of(sc, "apid_tosmc")
    ref = sc.reference.pack()
    want = []
    for p in good:
        want.append(fresh.step(p.t, p.a, p.b, *reference_eval(ref, p.t), u_prev=p.c))
    assert [controls[k] for k in range(4)] == want
    assert all(math.isfinite(u) for u in want)


def test_a_replayed_measurement_is_not_answered_twice() -> None:
    sc = load(SETPOINT, horizon=0.1)
    m0, m1 = _measurement(sc, 0), _measurement(sc, 1)
    rep, controls = _fake_plant(sc, [m0, m1, m1, m0, Packet(Kind.STOP, 0, 0, 2, 0.002, 0.0)])
    # the endpoint numbers each send, so a replay here is a repeated sample index: out of order
    assert rep.measurements == 2 and rep.rejected["out_of_order"] == 2 and sorted(controls) == [0, 1]


def test_the_plant_drops_controls_with_a_non_finite_compute_time_or_an_index_beyond_the_run() -> None:
    """The plant side, with the controller's address and token: a control whose compute time is NaN, or whose
    sample index is beyond the run, is dropped and counted; the awaited control then acts."""
    sc = load(SETPOINT, horizon=0.1)
    server = PlantServer(sc)
    key = key_of(server.token)
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as ctl:
            ctl.bind(("127.0.0.1", 0))

            def send(kind: Kind, seq: int, k: int, u: float = 0.0, b: float = 0.0) -> None:
                ctl.sendto(encode(Packet(kind, server.session, seq, k, k * sc.Ts, u, b), key), server.address)

            send(Kind.HELLO, 1, 0)
            assert server._await_hello() == ctl.getsockname()
            send(Kind.CONTROL, 2, 0, 1.0, math.nan)
            send(Kind.CONTROL, 3, WRAP - 1, 2.0)
            send(Kind.CONTROL, 4, 0, 3.0, 1e-6)
            p, _ = server._await_control(0, time.perf_counter_ns() + 2_000_000_000)
            assert p is not None and p.a == 3.0
            assert (server.rejected["non_finite"], server.rejected["out_of_range"]) == (1, 1)
    finally:
        server.close()


def test_a_nan_control_stops_the_run_as_simulate_stops_it() -> None:
    """A NaN control is the controller's own result, not a malformed datagram: the plant applies it at its
    sample and the run ends as a non-finite control, at that sample's time, as simulate() ends it."""
    sc = load(SETPOINT, horizon=0.1)

    class FailsAt5:
        def __init__(self) -> None:
            self.rt, self.k = controller_of(sc, "apid_tosmc"), 0

        def step(self, t, x, x_dot, x_d=0.0, x_d_dot=0.0, x_d_ddot=0.0, u_prev=None):
            u = self.rt.step(t, x, x_dot, x_d, x_d_dot, x_d_ddot, u_prev=u_prev)
            self.k += 1
            return math.nan if self.k == 6 else u

    run, rep = run_loop(sc, controller=FailsAt5(), ctrl_kw={"name": "apid_tosmc"})
    res = run.result
    assert res.reason is Reason.NON_FINITE_CONTROL and res.t_fail == pytest.approx(5 * sc.Ts)
    assert rep.stopped and rep.status_code == res.reason.status_code != 0
    assert np.array_equal(res["u"][:5], sc.run("apid_tosmc")["u"][:5])


# -- options and addresses -----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("side", "option", "value"),
    [
        ("plant", "--timeout", "1e300"),
        ("plant", "--timeout", "nan"),
        ("plant", "--timeout", "0"),
        ("plant", "--startup-timeout", "1e300"),
        ("plant", "--startup-timeout", "inf"),
        ("plant", "--spin", "inf"),
        ("plant", "--spin", "2"),
        ("plant", "--spin", "-0.001"),
        ("control", "--idle-timeout", "1e10"),
        ("control", "--startup-timeout", "1e300"),
        ("control", "--idle-timeout", "soon"),
    ],
)
def test_a_wait_no_socket_can_take_is_refused_while_reading_the_command_line(
    side: str, option: str, value: str, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """One line naming the option and the value, exit 2, before anything listens or waits."""
    fast = ["--startup-timeout", "0.2"] if option != "--startup-timeout" else []
    if side == "plant":
        argv = ["hil", "plant", str(SETPOINT), "--listen", "127.0.0.1:0", "--out", str(tmp_path / "o"), *fast]
    else:
        argv = ["hil", "control", str(SETPOINT), "--controller", "apid_tosmc", "--plant", "127.0.0.1:9",
                "--token", "0" * 32, *fast]  # fmt: skip
    assert cli.main([*argv, option, value]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith("hosmc: error: ") and option in err, err
    shown = value if value in err else format(float(value), "g")
    assert shown in err, err
    assert "argument " + option in err  # refused by the parser, before anything is built, bound or awaited


@pytest.mark.parametrize(
    ("option", "value", "problem"),
    [
        ("--listen", "nohost.invalid:47011", "resolves"),
        ("--listen", "::1:47011", "brackets"),
        ("--listen", "[::1]", "HOST:PORT"),
        ("--listen", "[::1]:", "HOST:PORT"),
        ("--plant", "bad host!:47011", "resolves"),
        ("--plant", "127.0.0.1:70000", "HOST:PORT"),
    ],
)
def test_an_address_that_does_not_resolve_names_the_option(
    option: str, value: str, problem: str, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    if option == "--listen":
        argv = ["hil", "plant", str(SETPOINT), "--out", str(tmp_path / "o"), "--startup-timeout", "0.2"]
    else:
        argv = ["hil", "control", str(SETPOINT), "--controller", "apid_tosmc", "--token", "0" * 32,
                "--startup-timeout", "0.2"]  # fmt: skip
    assert cli.main([*argv, option, value]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and option in err and value in err and problem in err, err


def test_a_port_in_use_names_the_option(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        addr = f"127.0.0.1:{taken.getsockname()[1]}"
        argv = ["hil", "plant", str(SETPOINT), "--listen", addr, "--out", str(tmp_path / "o")]
        assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "--listen" in err and addr in err and "in use" in err, err


def test_addresses_resolve_to_what_the_datagrams_come_from() -> None:
    assert parse_address("[::1]:47011", "--plant") == ("::1", 47011)
    assert parse_address("127.0.0.1:0", "--plant") == ("127.0.0.1", 0)
    host, _ = parse_address("localhost:1", "--plant")
    assert host in ("127.0.0.1", "::1")


def _ipv6_loopback() -> bool:
    try:
        with socket.socket(socket.AF_INET6, socket.SOCK_DGRAM) as s:
            s.bind(("::1", 0))
        return True
    except OSError:
        return False


@pytest.mark.skipif(not _ipv6_loopback(), reason="this host has no IPv6 loopback (::1)")
def test_the_loop_runs_over_ipv6_loopback() -> None:
    sc = load(SETPOINT, horizon=0.05)
    run, rep = run_loop(sc, plant_kw={"host": "::1"})
    assert_equal_to_simulate(run, sc)
    assert rep.stopped and rep.measurements == len(run.result.t)


def test_the_token_file_is_new_private_and_read_back(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The controller's --token-file must hold a token; the plant's must not exist yet (never overwritten)."""
    monkeypatch.chdir(tmp_path)  # short relative names: a long path is shortened in the message
    Path("junk").write_bytes(b"\x00\xff" * 1000)
    base = ["hil", "control", str(SETPOINT), "--controller", "apid_tosmc", "--startup-timeout", "0.2"]
    for path in ("junk", "missing"):
        assert cli.main([*base, "--token-file", path]) == 2
        err = capsys.readouterr().err
        assert len(err.splitlines()) == 1 and "--token-file" in err and f"'{path}'" in err, err
    assert cli.main(base) == 2
    assert "--token" in capsys.readouterr().err
    keep = tmp_path / "keep"
    keep.write_text("a user's file")
    plant = ["hil", "plant", str(SETPOINT), "--listen", "127.0.0.1:0", "--out", str(tmp_path / "o"),
             "--startup-timeout", "0.2", "--token-file", str(keep)]  # fmt: skip
    assert cli.main(plant) == 2
    assert "--token-file" in capsys.readouterr().err and keep.read_text() == "a user's file"
