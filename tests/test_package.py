"""The package stands alone: its data ships inside it, its core needs numpy, numba, rocket-fft only, and a wheel
installed in a fresh environment runs the command line from any directory.

The wheel test builds and installs the package (about a minute or two) and is marked ``slow``: ``make test``
skips it, ``make test-wheel`` / ``make test-all`` (and CI) run it. It runs the whole reproduction (about 1.5
min on 2 cores, most of it installing and compiling).
"""

from __future__ import annotations

import fnmatch
import os
import subprocess
import sys
import textwrap
import tomllib
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

import hosmc
from hosmc import resources

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "src" / "hosmc" / "data"
OPTIONAL = ("matplotlib", "scipy", "pyarrow", "tqdm", "pandas", "control", "gymnasium", "dask", "distributed")


def _package_data_patterns() -> dict[str, list[str]]:
    with open(ROOT / "pyproject.toml", "rb") as fh:
        return tomllib.load(fh)["tool"]["setuptools"]["package-data"]


def _declared(path: Path, patterns: dict[str, list[str]]) -> bool:
    """Whether setuptools ships ``path`` (a file below src/hosmc) by the package-data table."""
    rel = path.relative_to(ROOT / "src")
    package = ".".join(rel.parent.parts)
    return any(fnmatch.fnmatch(rel.name, pat) for pat in patterns.get(package, []))


# -- the shipped data -----------------------------------------------------------------------------


def test_every_data_file_is_declared_as_package_data() -> None:
    files = [p for p in DATA.rglob("*") if p.is_file() and "__pycache__" not in p.parts]
    assert len(files) >= 4
    patterns = _package_data_patterns()
    missing = [str(p.relative_to(ROOT)) for p in files if not _declared(p, patterns)]
    assert not missing, f"not in [tool.setuptools.package-data], so not in the wheel: {missing}"


def test_root_links_point_into_the_package_data() -> None:
    # the repository's own paths (README, docs, tests) keep working: scenarios/ and studies/ are the package data
    for name, target in (("scenarios", resources.scenario_dir()), ("studies", resources.study_dir())):
        link = ROOT / name
        assert link.is_symlink(), f"{name} should be a link to {target}"
        assert link.resolve() == target.resolve()


def test_resources_give_the_paper_scenarios_variants_and_studies() -> None:
    sdir = resources.scenario_dir()
    assert {"setpoint.toml", "path_following.toml"} <= {p.name for p in sdir.glob("*.toml")}
    assert len(list((sdir / "variants").glob("*.toml"))) >= 10
    studies = {p.name for p in resources.study_dir().glob("*.toml")}
    assert studies >= {"fault_tolerance.toml", "monte_carlo_setpoint.toml"}


def test_scenario_dir_falls_back_to_the_shipped_data(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from hosmc.scenario_io import find_scenario_dir

    monkeypatch.chdir(tmp_path)  # no ./scenarios here
    monkeypatch.delenv("HOSMC_SCENARIOS", raising=False)
    assert find_scenario_dir() == resources.scenario_dir()


def test_shipped_studies_load_with_their_base_inside_the_package() -> None:
    from hosmc.study import load_study

    tuning = {"tune_motor.toml": "motor/step.toml", "tune_setpoint.toml": "setpoint.toml",
              "tune_path.toml": "path_following.toml"}  # fmt: skip
    for f in sorted(resources.study_dir().glob("*.toml")):
        if f.name in tuning:
            continue
        # the base is what is checked; every sample of a million-run study would take a quarter of an hour
        st = load_study(f, validate=f.name != "million_setpoint.toml")
        assert st.base == "../scenarios/setpoint.toml", f
    pytest.importorskip("optuna")
    from hosmc.study import load_tune

    for name, base in tuning.items():
        assert load_tune(resources.study_dir() / name).train.base == f"../scenarios/{base}", name


def test_one_version_source() -> None:
    assert metadata.version("hosmc") == hosmc.__version__


def test_licence_is_mit_and_declared() -> None:
    text = (ROOT / "LICENSE").read_text()
    assert "MIT License" in text and "Copyright (c) 2026 the hosmc developers" in text
    with open(ROOT / "pyproject.toml", "rb") as fh:
        project = tomllib.load(fh)["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]


# -- the core without the extras ------------------------------------------------------------------


def _run_blocked(code: str, cwd: Path, blocked: tuple[str, ...] = OPTIONAL) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a fresh interpreter where importing any of ``blocked`` fails (as if not installed)."""
    prelude = f"import sys\nfor _m in {blocked!r}:\n    sys.modules[_m] = None\n"
    return subprocess.run(
        [sys.executable, "-c", prelude + textwrap.dedent(code)], cwd=cwd, capture_output=True, text=True, timeout=300
    )


def test_simulate_and_save_need_only_numpy_and_numba(tmp_path: Path) -> None:
    proc = _run_blocked(
        """
        import json, math
        import hosmc
        res = hosmc.simulate(hosmc.inverted_pendulum(), hosmc.APIDTOSMC(), x0=(math.pi / 8, 0.0), T=0.5, Ts=1e-3)
        print(res.status, len(res.t))
        res.save("run")  # the metadata records package versions: none of the extras may be imported for it
        print(json.load(open("run.json"))["versions"]["numba"] == __import__("numba").__version__)
        """,
        tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["ok", "501", "True"]
    assert (tmp_path / "run.csv").is_file()


def test_cli_names_the_extra_to_install(tmp_path: Path) -> None:
    proc = _run_blocked(
        f"""
        from hosmc.cli import main
        sys.exit(main(["run", {str(ROOT / "scenarios" / "setpoint.toml")!r}, "--horizon", "0.1", "--out", "o"]))
        """,
        tmp_path,
        blocked=("tqdm", "matplotlib"),
    )
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines() == [
        "hosmc: error: tqdm is not installed: pip install 'hosmc[cli]' (needed by 'hosmc run')"
    ]


def test_list_shows_the_shipped_studies(capsys: pytest.CaptureFixture[str]) -> None:
    from hosmc.cli import main

    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "INVALID" not in out  # every shipped scenario and study file reads
    studies = out[out.index("\nstudies:\n") + 1 :].splitlines()[1:]
    assert [line.split()[0].rsplit("/", 1)[-1] for line in studies] == [
        "fault_tolerance.toml",
        "million_setpoint.toml",
        "monte_carlo_setpoint.toml",
        "tune_motor.toml",
        "tune_path.toml",
        "tune_setpoint.toml",
    ]
    assert "Loss of actuator effectiveness" in studies[0]


# -- a wheel in a fresh environment ---------------------------------------------------------------


def _sh(cmd: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "HOSMC_SCENARIOS", "VIRTUAL_ENV")}
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    tail = f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    assert proc.returncode == 0, f"{' '.join(cmd)} exited {proc.returncode}:\n{tail}"
    return proc


@pytest.mark.slow
def test_wheel_in_a_fresh_venv_lists_and_reproduces_from_elsewhere(tmp_path: Path) -> None:
    dist, venv, elsewhere = tmp_path / "dist", tmp_path / "venv", tmp_path / "elsewhere"
    elsewhere.mkdir()
    _sh([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(dist), str(ROOT)], cwd=tmp_path)
    (wheel,) = dist.glob("hosmc-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "hosmc/data/scenarios/setpoint.toml" in names and "hosmc/data/studies/fault_tolerance.toml" in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)

    _sh([sys.executable, "-m", "venv", str(venv)], cwd=tmp_path)  # no --system-site-packages
    py, hosmc_exe = venv / "bin" / "python", venv / "bin" / "hosmc"
    _sh([str(py), "-m", "pip", "install", "--quiet", f"{wheel}[cli]"], cwd=tmp_path)
    where = _sh([str(py), "-c", "import hosmc; print(hosmc.__file__)"], cwd=elsewhere).stdout
    assert where.startswith(str(venv)), where  # the installed copy, not the checkout

    listing = _sh([str(hosmc_exe), "list"], cwd=elsewhere).stdout
    shipped = [p.name for p in sorted(resources.scenario_dir().rglob("*.toml"))]
    shipped += [p.name for p in sorted(resources.study_dir().glob("*.toml"))]
    for name in shipped:
        assert f"/{name} " in listing, f"{name} missing from 'hosmc list':\n{listing}"
    assert "INVALID" not in listing

    out = elsewhere / "X"
    proc = _sh([str(hosmc_exe), "reproduce", "--out", str(out), "-q"], cwd=elsewhere)
    assert "wrote" in proc.stdout
    assert (out / "REPORT.md").is_file() and (out / "fig02_angle_setpoint.png").is_file()
    # every shipped variant ran: one row per variant (and controller) in the sensitivity table
    sensitivity = (out / "sensitivity.csv").read_text()
    for v in sorted((resources.scenario_dir() / "variants").glob("*.toml")):
        assert v.stem in sensitivity, f"variant {v.stem} missing from sensitivity.csv"
    assert sorted(p.name for p in elsewhere.iterdir()) == ["X"]  # nothing written beside the output directory
