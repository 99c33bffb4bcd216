"""A study's ``[set]`` on a plant with several axes takes what the scenario takes for a part given per channel: one
``[set.estimator]`` table for every channel or an array ``[[set.estimator]]`` of one per channel, checked by the
scenario's rules with one-line errors naming the study file, the key and the value. ``hosmc sweep`` and
``hosmc tune`` of such a study give the numbers of the study whose base scenario holds the same array.

The two-link arm's payload scenario with output feedback, shortened as in tests/test_tune_vector_estimator.py.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from test_tune_vector_estimator import EACH, HEAD, L_1, PAYLOAD
from test_tune_vector_estimator import write_study as _write

from hosmc import cli
from hosmc.scenario import ScenarioError
from hosmc.study.spec import parse_study

#: the study of HEAD without its [tune] table: a sweep
SWEEP = HEAD.split("\n[tune]\n")[0] + "\n"
#: EACH (L = 40 on joint 1, 80 on joint 2) as the study's [[set.estimator]]
SET_EACH = EACH.replace("[[estimator]]", "[[set.estimator]]")
SETPOINT = Path(__file__).resolve().parents[1] / "scenarios" / "setpoint.toml"


def _study(path: Path):  # noqa: ANN202
    return parse_study(tomllib.loads(path.read_text()), str(path), path.parent)


def test_an_array_of_estimators_in_set_is_the_scenarios(tmp_path: Path) -> None:
    st = _study(_write(tmp_path / "set", "", SWEEP + SET_EACH))
    ref = _study(_write(tmp_path / "base", EACH, SWEEP))
    assert st.document["estimator"] == ref.document["estimator"]
    for j in range(st.n_samples):
        got, want = st.scenario(j), ref.scenario(j)
        assert [(e.kind, e.order, e.L) for e in got.estimator] == [("levant", 2, 40.0), ("levant", 2, 80.0)]
        assert got.estimator == want.estimator
    # one table in [set] over the base's array: every channel's (the array is replaced, as in a base chain)
    one = _study(_write(tmp_path / "one", EACH, SWEEP + '[set.estimator]\nkind = "levant"\norder = 2\nL = 60.0\n'))
    assert [e.L for e in one.scenario(0).estimator] == [60.0, 60.0]


THREE = SET_EACH + SET_EACH.split("L = 40.0\n")[1]


@pytest.mark.parametrize(
    ("base", "extra", "key", "problem", "value"),
    [
        (PAYLOAD, THREE, "set.estimator", "expected one table (every channel) or an array of 2 tables (one per "
         "channel)", "[{"),
        (PAYLOAD, SET_EACH.replace("L = 80.0", "L = -1.0"), "set.estimator.1.L", "", "-1.0"),
        (PAYLOAD, SET_EACH.replace("order = 2\nL = 80.0", "order = 2\nL = 80.0\ngain = 1.0"), "set.estimator.1.gain",
         "unknown key", None),
        (PAYLOAD, "[set]\nestimator = 3\n", "set.estimator", "expected a table (a part of a scenario, e.g. "
         "[set.scenario]) or an array of tables", "3"),
        (SETPOINT, SET_EACH, "set.estimator", "expected a table", "[{"),  # a plant with one axis
    ],
)  # fmt: skip
def test_a_bad_estimator_array_in_set_is_one_line(
    tmp_path: Path, capsys, base: Path, extra: str, key: str, problem: str, value: str | None
) -> None:
    vary = 'key = "plant.true.m_p"' if base == PAYLOAD else 'key = "plant.true.mc"'
    study = SWEEP.replace('key = "plant.true.m_p"', vary).replace("[set.plant]\ntrue = { t_p = 0.05 }\n", "")
    path = tmp_path / "study.toml"
    (tmp_path / "base.toml").write_text(f'base = "{base}"\n')
    path.write_text(study + extra)
    with pytest.raises(ScenarioError) as e:
        _study(path)
    msg = str(e.value)
    assert e.value.key == key and e.value.source == str(path) and problem in msg and "\n" not in msg, msg
    if value is not None:
        assert f"(got {value}" in msg, msg
    # through the command line: the same line, exit code 2, nothing written
    out = tmp_path / "out"
    assert cli.main(["sweep", str(path), "--out", str(out), "--no-plots", "--quiet"]) == cli.EXIT_USAGE
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err and f"'{key}'" in err, err
    assert not out.exists()


def _runs(out: Path) -> dict[str, np.ndarray]:
    import pyarrow.parquet as pq

    return {k: np.asarray(v) for k, v in pq.read_table(out / "runs.parquet").to_pydict().items()}


def test_sweep_and_tune_with_the_array_in_set_give_the_base_scenarios_numbers(tmp_path: Path, capsys) -> None:
    """``hosmc sweep``: every column of runs.parquet of the study with [[set.estimator]] equals that of the study
    whose base holds the array, bit for bit; ``hosmc tune`` (tuning joint 2's L): the same trials and best.toml."""
    pytest.importorskip("pyarrow")
    pytest.importorskip("optuna")
    runs = []
    for name, base, study in (("set", "", SWEEP + SET_EACH), ("base", EACH, SWEEP)):
        path = _write(tmp_path / name, base, study)
        out = tmp_path / name / "sweep"
        assert cli.main(["sweep", str(path), "--out", str(out), "--workers", "1", "--no-plots", "--quiet"]) == 0
        runs.append(_runs(out))
    assert list(runs[0]) == list(runs[1]) and "IAE.q2" in runs[0]
    for col, a in runs[0].items():
        b = runs[1][col]
        same = np.array_equal(a.view(np.int64), b.view(np.int64)) if a.dtype == np.float64 else a.tolist() == b.tolist()
        assert same, col
    assert set(runs[0]["status"].tolist()) == {"ok"}
    outs = []
    for name, base, study in (("tset", "", HEAD + L_1 + SET_EACH), ("tbase", EACH, HEAD + L_1)):
        path = _write(tmp_path / name, base, study)
        out = tmp_path / name / "t"
        assert cli.main(["tune", str(path), "--out", str(out), "--workers", "1", "--no-plots", "--no-progress"]) == 0
        outs.append(out)
    assert (outs[0] / "trials.csv").read_bytes() == (outs[1] / "trials.csv").read_bytes()
    best = [tomllib.loads((o / "best.toml").read_text()) for o in outs]
    assert best[0] == best[1] and [e["L"] for e in best[0]["estimator"]][0] == 40.0
    capsys.readouterr()


#: one array per part given per channel, two channels (the arm), and a bad entry of channel 1 with its key
PARTS = {
    "sensor": ("sigma_x = 1e-3\n", "sigma_x = 2e-3\n", "sigma_x = -1.0\n", "sigma_x", "-1.0"),
    "actuator": ("u_max = 100.0\n", "u_max = 50.0\n", "u_max = nan\n", "u_max", "nan"),
    "reference": ('offset = "pi/4"\n', "offset = 0.1\n", 'offset = "pie"\n', "offset", "'pie'"),
}


def _array(part: str, *bodies: str) -> str:
    return "".join(f"[[{part}]]\n{b}" for b in bodies)


@pytest.mark.parametrize("part", sorted(PARTS))
def test_every_part_given_per_channel_takes_an_array_in_set(tmp_path: Path, part: str) -> None:
    """[[set.sensor]], [[set.actuator]], [[set.reference]]: the scenario of every draw has the per-channel parts
    of the study whose base holds the same array, and a bad entry of channel 1 is refused under its own key."""
    first, second, bad, key, value = PARTS[part]
    st = _study(_write(tmp_path / "set", "", SWEEP + _array(f"set.{part}", first, second)))
    ref = _study(_write(tmp_path / "base", _array(part, first, second), SWEEP))
    for j in range(st.n_samples):
        got, want = getattr(st.scenario(j), part), getattr(ref.scenario(j), part)
        assert len(got) == 2 and got == want and got[0] != got[1]
    path = _write(tmp_path / "bad", "", SWEEP + _array(f"set.{part}", first, bad))
    with pytest.raises(ScenarioError) as e:
        _study(path)
    assert e.value.key == f"set.{part}.1.{key}" and e.value.source == str(path), str(e.value)
    assert f"(got {value}" in str(e.value) and "\n" not in str(e.value)
