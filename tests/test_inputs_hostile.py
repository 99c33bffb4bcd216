"""Absurd and hostile inputs through the real command line: one line naming file, key and value, exit 2.

Every case is refused by ``hosmc check`` (so before anything runs) and by ``hosmc run`` (before anything is
written). None may end in a traceback, a hang or a MemoryError.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from hosmc import cli
from hosmc.scenario import MAX_BASE_CHAIN, MAX_NESTING
from hosmc.validation import MAX_REPR

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "scenarios"
GOOD = (SCEN / "setpoint.toml").read_text()


def _sub(*pairs: str) -> Callable[[Path], Path]:
    """The setpoint experiment with ``pairs[0]`` replaced by ``pairs[1]``, ``pairs[2]`` by ``pairs[3]`` ..."""

    def make(d: Path) -> Path:
        text = GOOD
        for old, new in zip(pairs[::2], pairs[1::2], strict=True):
            assert old in text, old
            text = text.replace(old, new, 1)
        p = d / "bad.toml"
        p.write_text(text)
        return p

    return make


_good = _sub()  # the file is fine; the command-line options are not


def _append(text: str) -> Callable[[Path], Path]:
    def make(d: Path) -> Path:
        p = d / "bad.toml"
        p.write_text(GOOD + "\n" + text + "\n")
        return p

    return make


def _chain(n: int) -> Callable[[Path], Path]:
    """``bad.toml`` -> chain/c0001.toml -> ... -> chain/c{n}.toml -> setpoint: a chain of n base files."""

    def make(d: Path) -> Path:
        (d / "chain").mkdir()
        (d / "chain" / f"c{n:04d}.toml").write_text(GOOD)
        for i in range(1, n):
            (d / "chain" / f"c{i:04d}.toml").write_text(f'base = "c{i + 1:04d}.toml"\n')
        p = d / "bad.toml"
        p.write_text('base = "chain/c0001.toml"\n')
        return p

    return make


def _symlink_loop_base(d: Path) -> Path:
    os.symlink(d / "loop_b.toml", d / "loop_a.toml")
    os.symlink(d / "loop_a.toml", d / "loop_b.toml")
    p = d / "bad.toml"
    p.write_text('base = "loop_a.toml"\n[scenario]\nT = 2.0\n')
    return p


def _symlink_loop_file(d: Path) -> Path:
    os.symlink(d / "bad2.toml", d / "bad.toml")
    os.symlink(d / "bad.toml", d / "bad2.toml")
    return d / "bad.toml"


def _circular(d: Path) -> Path:
    (d / "other.toml").write_text('base = "bad.toml"\n')
    p = d / "bad.toml"
    p.write_text('base = "other.toml"\n')
    return p


def _deep(d: Path) -> Path:
    p = d / "bad.toml"
    p.write_text(GOOD + "\n[plant.true]\nmc = " + "[" * 2000 + "]" * 2000 + "\n")
    return p


def _deep_dotted(d: Path) -> Path:
    p = d / "bad.toml"
    p.write_text(GOOD + "\n" + ".".join(["x"] * 3000) + " = 1\n")
    return p


def _fifo_table(d: Path) -> Path:
    os.mkfifo(d / "table.csv")  # nobody writes: reading it would block for ever
    p = d / "bad.toml"
    p.write_text(GOOD + '\n[[reference.tables]]\nfile = "table.csv"\n')
    return p


def _fifo_scenario(d: Path) -> Path:
    os.mkfifo(d / "bad.toml")
    return d / "bad.toml"


def _table(text: str) -> Callable[[Path], Path]:
    return _append(f"[[reference.tables]]\n{text}")


@dataclass(frozen=True)
class Case:
    make: Callable[[Path], Path]
    key: str | None  # the dotted key the message must name (None: an error of the file as a whole)
    value: str | None  # how the offending value is echoed
    argv: tuple[str, ...] = ()  # extra options
    words: tuple[str, ...] = ()  # further substrings of the message


CASES = {
    "T_1e308": Case(_sub("T = 10.0 ", "T = 1e308 "), "scenario.T", "1e+308", words=("samples",)),
    "T_1e5_at_Ts_1e-5": Case(_sub("T = 10.0 ", "T = 1e5 ", "Ts = 1e-3", "Ts = 1e-5"), "scenario.T", "100000.0",
                             words=("1e+10 samples", "GiB of traces", "at most 1e+08")),  # fmt: skip
    "traces_beyond_memory": Case(_sub("T = 10.0 ", "T = 1e5 "), "scenario.T", "100000.0",
                                 words=("100000000 samples", "GiB of traces per run", "at most 8 GiB")),  # fmt: skip
    "T_integer_beyond_float": Case(_sub("T = 10.0 ", "T = " + "9" * 400 + " "), "scenario.T", "9999",
                                   words=("float range",)),  # fmt: skip
    "horizon_1e308": Case(_good, "scenario.T", "1e+308", argv=("--horizon", "1e308")),
    "sum_period_inf": Case(_sub("sum_period = 0.01 ", "sum_period = inf "), "metrics.sum_period", "inf"),
    "sum_period_beyond_T": Case(_sub("sum_period = 0.01 ", "sum_period = 1e300 "), "metrics.sum_period", "1e+300"),
    "hf_cut_inf": Case(_sub("hf_cut = 50.0", "hf_cut = inf"), "metrics.hf_cut", "inf"),
    "n_sub_2^63-1": Case(_sub("n_sub = 1 ", f"n_sub = {2**63 - 1} "), "scenario.n_sub", str(2**63 - 1)),
    "n_sub_work": Case(_sub("n_sub = 1 ", "n_sub = 10000 "), "scenario.n_sub", "10000",
                       argv=("--set", "scenario.T=1e4"), words=("RK4 steps",)),  # fmt: skip
    "sensor_delay_1e9": Case(_append("[sensor]\ndelay = 1000000000"), "sensor.delay", "1000000000"),
    "sensor_delay_longer_than_run": Case(_append("[sensor]\ndelay = 10000"), "sensor.delay", "10000",
                                         words=("shorter than the run",)),  # fmt: skip
    "sensor_delay_float": Case(_append("[sensor]\ndelay = 1e9"), "sensor.delay", "1000000000.0"),
    "sensor_delay_s_not_whole": Case(_append("[sensor]\ndelay_s = 0.0015"), "sensor.delay_s", "0.0015",
                                     words=("whole number of samples of Ts = 0.001 s",)),  # fmt: skip
    "sensor_delay_s_and_delay": Case(_append("[sensor]\ndelay_s = 0.002\ndelay = 2"), "sensor.delay_s", "0.002",
                                     words=("write one of them",)),  # fmt: skip
    "sensor_delay_s_longer_than_run": Case(_append("[sensor]\ndelay_s = 10.0"), "sensor.delay_s", "10.0",
                                           words=("shorter than the run",)),  # fmt: skip
    "sensor_delay_s_inf": Case(_append("[sensor]\ndelay_s = inf"), "sensor.delay_s", "inf"),
    "x_dot_inf": Case(_sub("x_dot = 0.0", "x_dot = inf"), "initial.x_dot", "inf", words=("finite",)),
    "x_pi_overflow": Case(_sub('x = "pi/8"', 'x = "1e400*pi"'), "initial.x", "'1e400*pi'", words=("finite",)),
    "set_into_a_string": Case(_good, "scenario.controllers.0", "'apid_tosmc'",
                              argv=("--set", "scenario.controllers.0.x=1")),  # fmt: skip
    "set_base": Case(_good, "base", "'other.toml'", argv=("--set", "base=other.toml"),
                     words=("cannot be overridden",)),  # fmt: skip
    "set_deep_key": Case(_good, None, "1", argv=("--set", ".".join(["x"] * 3000) + "=1"),
                         words=("key 'x.x.x.x.x.x", "[...]'", f"deeper than {MAX_NESTING}")),  # fmt: skip
    "set_deep_value": Case(_good, "scenario.T", "[[[[", argv=("--set", "scenario.T=" + "[" * 100 + "]" * 100),
                           words=(f"deeper than {MAX_NESTING}",)),  # fmt: skip
    "set_empty_key_part": Case(_good, None, "'scenario..T'", argv=("--set", "scenario..T=1")),
    "name_parent": Case(_sub('name = "setpoint"', 'name = "../../x"'), "scenario.name", "'../../x'"),
    "name_absolute": Case(_sub('name = "setpoint"', 'name = "/tmp/x"'), "scenario.name", "'/tmp/x'"),
    "name_empty": Case(_sub('name = "setpoint"', 'name = ""'), "scenario.name", "''"),
    "base_chain_1500": Case(_chain(1500), "base", "'chain/c0001.toml'", words=(f"longer than {MAX_BASE_CHAIN}",)),
    "base_symlink_loop": Case(_symlink_loop_base, "base", "'loop_a.toml'", words=("symlink loop",)),
    "file_symlink_loop": Case(_symlink_loop_file, None, None, words=("symlink loop",)),
    "base_circular": Case(_circular, "base", "'other.toml'", words=("circular",)),
    "nested_arrays": Case(_deep, None, None, words=(f"deeper than {MAX_NESTING}",)),
    "nested_tables": Case(_deep_dotted, None, None, words=(f"deeper than {MAX_NESTING}",)),
    # files that are not regular files: refused before a byte is read (no endless read, no hang)
    "table_file_dev_zero": Case(_table('file = "/dev/zero"'), "reference.tables.0.file", "'/dev/zero'",
                                words=("not a regular file",)),  # fmt: skip
    "table_file_dev_urandom": Case(_table('file = "/dev/urandom"'), "reference.tables.0.file", "'/dev/urandom'",
                                   words=("not a regular file",)),  # fmt: skip
    "table_file_fifo": Case(_fifo_table, "reference.tables.0.file", "table.csv", words=("not a regular file",)),
    "scenario_file_fifo": Case(_fifo_scenario, None, None, words=("not a regular file",)),
    # a required key missing in an array element
    "sine_without_amplitude": Case(
        _sub("offset = 0.0\n", "offset = 0.0\nsines = [{ omega = 1.0 }]\n"), "reference.sines.0.amplitude",
        "{'omega': 1.0}", words=("is required",),
    ),  # fmt: skip
    "pulse_without_start": Case(
        _sub("magnitude = 1000.0, start = 2.5, ", "magnitude = 1000.0, "), "disturbance.d_u.pulses.0.start",
        "'magnitude': 1000.0", words=("is required",),
    ),  # fmt: skip
    # tables SciPy cannot fit
    "table_times_denormal": Case(_table("times = [0.0, 5e-324, 1.0]\nvalues = [0.0, 0.1, 0.2]"),
                                 "reference.tables.0.times.1", "5e-324", words=("finite slope",)),  # fmt: skip
    "table_values_1e308": Case(_table("times = [0.0, 1.0, 2.0]\nvalues = [0.0, 1e308, -1e308]"),
                               "reference.tables.0.values.2", "-1e+308", words=("finite",)),  # fmt: skip
    "table_values_1e308_flat": Case(
        _table("times = [0.0, 1.0, 2.0]\nvalues = [0.0, 1e308, 1e308]"), "reference.tables.0.values.1", "1e+308",
        words=("finite coefficients",),
    ),  # fmt: skip
    # sizes that pass the sample count but not the arithmetic, and a default that does not fit the grid
    "T_1e308_Ts_1e301": Case(_sub("T = 10.0 ", "T = 1e308 ", "Ts = 1e-3", "Ts = 1e301"), "scenario.T", "1e+308",
                             words=("T² must be finite",)),  # fmt: skip
    "default_sum_period_off_grid": Case(_sub("sum_period = 0.01 ", "# ", "Ts = 1e-3", "Ts = 4e-3"),
                                        "metrics.sum_period", "0.01", words=("the default 0.01 s",)),  # fmt: skip
    "long_value_is_cut": Case(_sub('x = "pi/8"', 'x = "' + "a" * 5000 + '"'), "initial.x", "'aaaa"),
}


def _one_line(err: str, path: Path) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("hosmc: error: ") and "Traceback" not in err, err
    assert path.name in lines[0], err
    return lines[0]


def _check_message(line: str, case: Case) -> None:
    if case.key is not None:
        assert f"key '{case.key}'" in line, line
    if case.value is not None:
        assert case.value in line, line
    for w in case.words:
        assert w in line, line
    assert len(line) < 400 + len(str(ROOT)), line  # echoed values are cut


@pytest.mark.parametrize("command", ["check", "run"])
@pytest.mark.parametrize("name", sorted(CASES))
def test_hostile_input_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str,
                                          command: str) -> None:  # fmt: skip
    case = CASES[name]
    path = case.make(tmp_path)
    out = tmp_path / "out"
    argv = [command, str(path), *case.argv]
    if command == "run":
        argv += ["--out", str(out), "-q", "--no-plots"]
    code = cli.main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    _check_message(_one_line(err, path), case)
    if command == "run":
        assert not out.exists()  # refused before anything is written
        assert not any(p.name.startswith(".out.") for p in tmp_path.iterdir())


def test_a_set_value_too_deep_for_the_toml_parser(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["check", str(SCEN / "setpoint.toml"), "--set", "scenario.T=" + "[" * 5000 + "]" * 5000]) == 2
    line = capsys.readouterr().err.strip()
    assert line.startswith("hosmc: error: --set scenario.T: the value is nested too deeply, got '[[[")
    assert len(line) < 200


def test_long_values_are_cut_to_max_repr(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = CASES["long_value_is_cut"].make(tmp_path)
    assert cli.main(["check", str(path)]) == 2
    line = _one_line(capsys.readouterr().err, path)
    echoed = line[line.index("(got ") + 5 : -1]
    assert len(echoed) == MAX_REPR and echoed.endswith("[...]")


@pytest.mark.parametrize("name", ["n_sub_2^63-1", "sensor_delay_1e9", "T_1e5_at_Ts_1e-5", "table_file_dev_zero",
                                  "table_file_fifo", "table_values_1e308", "T_1e308_Ts_1e301"])  # fmt: skip
def test_hostile_run_through_the_installed_command(tmp_path: Path, name: str) -> None:
    """The real entry point, in a process of its own: refused at once, not a hang or a MemoryError.

    Its whole stderr is the one line: no NumPy or SciPy warning leaks next to it.
    """
    case = CASES[name]
    path = case.make(tmp_path)
    exe = Path(sys.executable).with_name("hosmc")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "hosmc.cli"]
    proc = subprocess.run([*cmd, "run", str(path), *case.argv, "--out", str(tmp_path / "o"), "-q"],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    _check_message(_one_line(proc.stderr, path), case)
    assert not (tmp_path / "o").exists()


def test_a_reference_table_larger_than_the_limit_is_refused_unread(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from hosmc import signals

    (tmp_path / "t.csv").write_text("t,x\n0,0\n1,1\n2,0\n")
    path = _table('file = "t.csv"')(tmp_path)
    assert cli.main(["check", str(path)]) == 0
    monkeypatch.setattr(signals, "MAX_CSV_BYTES", 10)
    assert cli.main(["check", str(path)]) == 2
    line = _one_line(capsys.readouterr().err, path)
    assert "key 'reference.tables.0.file'" in line and "more than 10" in line, line


def test_list_survives_bad_files_in_the_scenario_directory(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                           capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    """``hosmc list`` shows one INVALID line per bad file in ./scenarios and lists the good ones."""
    sdir = tmp_path / "scenarios"
    sdir.mkdir()
    for f in ("setpoint.toml", "path_following.toml"):
        shutil.copy(SCEN / f, sdir / f)
    bad = {}
    for name in ("base_chain_1500", "base_symlink_loop", "file_symlink_loop", "T_1e308", "nested_arrays"):
        d = sdir / name
        d.mkdir()
        p = CASES[name].make(d)
        link = sdir / f"{name}.toml"
        if p.is_symlink():  # keep the loop a loop: move both links up, pointing at each other
            os.symlink(sdir / f"{name}_2.toml", link)
            os.symlink(link, sdir / f"{name}_2.toml")
        else:
            p.rename(d / "head.toml")
            text = (d / "head.toml").read_text().replace('base = "', f'base = "{name}/')
            link.write_text(text)
        bad[name] = link
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("HOSMC_SCENARIOS", raising=False)
    assert cli.main(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    for f in ("scenarios/setpoint.toml", "scenarios/path_following.toml"):
        (line,) = [x for x in lines if f in x]
        assert "INVALID" not in line
    for name, p in bad.items():
        (line,) = [x for x in lines if x.split()[:1] == [f"scenarios/{p.name}"]]
        assert "INVALID:" in line, line
        key = CASES[name].key
        if key is not None:
            assert f"key '{key}'" in line, line
