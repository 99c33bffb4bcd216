"""``hosmc hil plant`` and ``hosmc hil control``: their options and the commands (called by :mod:`hosmc.cli`).

::

    hosmc hil plant SCENARIO [--controller NAME] [--listen HOST:PORT] [--timeout S] [--fallback hold|zero]
                             [--out DIR] [--horizon T] [--loss P] [--corrupt P] [--delay S] [--jitter S] [--seed N]
    hosmc hil control SCENARIO --controller NAME [--plant HOST:PORT] [--factory MODULE:FUNCTION] [--horizon T]
                             [--loss P] [--corrupt P] [--delay S] [--jitter S] [--seed N]

The plant writes its trace as ``hosmc run`` writes one (``DIR/<controller>.csv`` and ``.json``, the
statistics in the JSON's ``hil`` entry) and the statistics alone as ``DIR/hil.json``, into a new or
empty ``--out`` (default ``results/hil_<scenario>``), and prints them.
"""

from __future__ import annotations

import argparse
import importlib
import json
import tempfile
from pathlib import Path
from typing import Any

from ..results import atomic_write_text, to_jsonable
from ..scenario_io import load
from ..validation import InputError, ParameterError, check_number
from .link import Impairment, parse_address
from .plant import FALLBACKS, PlantServer

__all__ = ["add_hil_arguments", "hil_command", "DEFAULT_PORT"]

#: The plant's default UDP port.
DEFAULT_PORT = 47011


def _impairment_arguments(p: argparse.ArgumentParser, what: str) -> None:
    g = p.add_argument_group(f"injected impairments of the {what} sent (testing)")
    g.add_argument("--loss", type=float, default=0.0, metavar="P", help="probability of dropping each (default 0)")
    g.add_argument("--corrupt", type=float, default=0.0, metavar="P", help="probability of flipping a byte of each")
    g.add_argument("--delay", type=float, default=0.0, metavar="S", help="wait before each send [s]")
    g.add_argument("--jitter", type=float, default=0.0, metavar="S", help="uniform extra wait in [0, S] [s]")
    g.add_argument("--seed", type=int, default=0, help="seed of the impairments (default 0)")


def add_hil_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``plant`` and ``control`` to the ``hosmc hil`` parser."""
    sub = parser.add_subparsers(dest="hil_side", metavar="SIDE", parser_class=type(parser))
    pl = sub.add_parser(
        "plant",
        help="run a scenario's plant in real time behind a UDP socket",
        description="Wait for a controller, step the scenario's plant in real time at Ts (the simulator's RK4 "
        "sub-steps), write the trace and the timing statistics (docs/hil.md).",
    )
    pl.add_argument("scenario", help="scenario TOML file (docs/scenarios.md)")
    pl.add_argument("--controller", help="the scenario's controller the trace names (default: its first)")
    pl.add_argument(
        "--listen", default=f"127.0.0.1:{DEFAULT_PORT}", metavar="HOST:PORT",
        help=f"UDP address to listen on (default 127.0.0.1:{DEFAULT_PORT})",
    )  # fmt: skip
    pl.add_argument("--timeout", type=float, metavar="S", help="wait for a control before the fallback [s] (10 Ts)")
    pl.add_argument("--fallback", choices=FALLBACKS, default="hold", help="hold the last command, or zero")
    pl.add_argument("--startup-timeout", type=float, default=60.0, metavar="S", help="wait for a hello [s] (60)")
    pl.add_argument("--spin", type=float, default=2e-4, metavar="S", help="spin before each deadline [s] (2e-4)")
    pl.add_argument("--out", help="output directory, new or empty (default results/hil_<scenario name>)")
    pl.add_argument("--horizon", type=float, metavar="T", help="shorten the run to T seconds")
    _impairment_arguments(pl, "measurements")
    ct = sub.add_parser(
        "control",
        help="answer a 'hosmc hil plant' with a scenario's controller",
        description="Answer each measurement of a 'hosmc hil plant' with the control of its sample.",
    )
    ct.add_argument("scenario", help="the same scenario file as the plant's")
    ct.add_argument("--controller", required=True, help="one of the scenario's controllers")
    ct.add_argument(
        "--plant", default=f"127.0.0.1:{DEFAULT_PORT}", metavar="HOST:PORT",
        help=f"the plant's address (default 127.0.0.1:{DEFAULT_PORT})",
    )  # fmt: skip
    ct.add_argument(
        "--factory",
        metavar="MODULE:FUNCTION",
        help="build the controller with FUNCTION(scenario, name), an object with a step method (e.g. a compiled "
        "controller's wrapper); default a hosmc.realtime.RealtimeController",
    )
    ct.add_argument("--startup-timeout", type=float, default=60.0, metavar="S", help="wait for the plant [s] (60)")
    ct.add_argument("--idle-timeout", type=float, default=10.0, metavar="S", help="wait for a packet [s] (10)")
    ct.add_argument("--horizon", type=float, metavar="T", help="as for the plant (both sides must agree)")
    _impairment_arguments(ct, "controls")


def _impairment(args: argparse.Namespace) -> Impairment:
    return Impairment(loss=args.loss, corrupt=args.corrupt, delay=args.delay, jitter=args.jitter, seed=args.seed)


def _out_dir(text: str | None, name: str) -> Path:
    out = Path(text) if text else Path("results") / f"hil_{name}"
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ParameterError("hil plant", "--out", "be a new or empty directory", str(out))
    return out


def _factory(text: str) -> Any:
    mod, sep, fn = text.partition(":")
    if not sep or not mod or not fn:
        raise ParameterError("hil control", "--factory", "be MODULE:FUNCTION", text)
    try:
        obj = getattr(importlib.import_module(mod), fn)
    except (ImportError, AttributeError) as err:
        raise ParameterError("hil control", "--factory", f"name an importable function ({err})", text) from None
    if not callable(obj):
        raise ParameterError("hil control", "--factory", "name a callable", text)
    return obj


def _plant(args: argparse.Namespace) -> int:
    sc = load(args.scenario, horizon=args.horizon)
    out = _out_dir(args.out, sc.name)
    host, port = parse_address(args.listen, "--listen")
    if args.timeout is not None:
        check_number("hil plant", "--timeout", args.timeout, lo=0.0, lo_open=True)
    server = PlantServer(
        sc, args.controller, host=host, port=port, timeout=args.timeout, fallback=args.fallback,
        startup_timeout=args.startup_timeout, spin=args.spin, impairment=_impairment(args),
    )  # fmt: skip
    try:
        h, p = server.address
        print(f"hil plant: scenario '{sc.name}', {server.setup.n_steps + 1} samples at Ts = {sc.Ts:g} s; "
              f"waiting for a controller on {h}:{p}", flush=True)  # fmt: skip
        run = server.run()
    finally:
        server.close()
    res, name = run.result, server.controller_name
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    res.save(staging / name)
    atomic_write_text(staging / "hil.json", json.dumps(to_jsonable(run.stats.as_dict()), indent=2) + "\n")
    if out.exists():
        out.rmdir()  # checked empty above
    staging.rename(out)
    for line in run.stats.lines():
        print(line)
    print(f"run: {res.status_line()}")
    print(f"wrote {out}/")
    return 0 if res.ok else 3


def _control(args: argparse.Namespace) -> int:
    from .control import ControlClient

    sc = load(args.scenario, horizon=args.horizon)
    if args.controller not in sc.controllers:
        raise ParameterError("hil control", "--controller", f"be one of {', '.join(sc.controllers)}", args.controller)
    ctrl: Any = args.controller
    if args.factory:
        ctrl = _factory(args.factory)(sc, args.controller)
    for opt in ("startup_timeout", "idle_timeout"):
        check_number("hil control", f"--{opt.replace('_', '-')}", getattr(args, opt), lo=0.0, lo_open=True)
    client = ControlClient(
        sc, ctrl, plant=parse_address(args.plant, "--plant"), name=args.controller, impairment=_impairment(args),
        startup_timeout=args.startup_timeout, idle_timeout=args.idle_timeout,
    )  # fmt: skip
    try:
        print(f"hil control: '{args.controller}' of scenario '{sc.name}' against {args.plant}", flush=True)
        rep = client.run()
    finally:
        client.close()
    c = rep.compute
    print(f"answered {rep.measurements} measurements ({rep.gaps} never received); injected: {len(rep.dropped)} "
          f"dropped, {len(rep.corrupted)} corrupted replies")  # fmt: skip
    print(f"step compute time: p50 {c['p50'] * 1e6:.1f} us, p99 {c['p99'] * 1e6:.1f} us, max {c['max'] * 1e6:.1f} us")
    if not rep.stopped:
        print(f"hil control: the plant's stop did not arrive (idle for {args.idle_timeout:g} s)")
        return 1
    return 0 if rep.status_code == 0 else 3


def hil_command(args: argparse.Namespace) -> int:
    """``hosmc hil plant|control``; bad input raises :class:`~hosmc.validation.InputError` (exit 2)."""
    if args.hil_side is None:
        raise InputError("hosmc hil: name a side, 'plant' or 'control' (see 'hosmc hil --help')")
    return _plant(args) if args.hil_side == "plant" else _control(args)
