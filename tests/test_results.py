"""Result files: the CSV holds every signal losslessly, the JSON says what was run and how it ended."""

import json
import math

import numpy as np

import hosmc


def _run(**kw):
    plant = hosmc.inverted_pendulum()
    return hosmc.simulate(plant, hosmc.APIDTOSMC(), x0=(math.pi / 8, 0.0), T=0.5, Ts=1e-3, **kw)


def test_csv_round_trip_is_lossless(tmp_path):
    res = _run(rho=hosmc.sine(1.0, 2.0))
    csv, js = res.save(tmp_path / "run")
    header = csv.read_text().splitlines()[0].split(",")
    assert header == ["t", *res.signals]
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert np.array_equal(data[:, 0], res.t)
    for i, name in enumerate(res.signals, start=1):
        assert np.array_equal(data[:, i], res[name]), name


def test_json_metadata_names_scenario_parameters_and_versions(tmp_path):
    res = _run(d_u=hosmc.pulse(1000.0, 0.25))
    _, js = res.save(tmp_path / "run")
    meta = json.loads(js.read_text())
    assert meta["status"] == "ok"
    assert meta["controller"]["name"] == "apid_tosmc"
    assert meta["controller"]["params"]["k3"] == 50.0
    assert meta["plant"]["params"] == {"mc": 1.0, "m": 0.1, "l": 0.5, "g": 9.8}
    assert meta["d_u"]["pulses"] == [{"magnitude": 1000.0, "start": 0.25, "duration": 1e-3}]
    assert meta["Ts"] == 1e-3 and meta["samples"] == 501
    assert set(meta["versions"]) >= {"hosmc", "numpy", "numba", "python"}


def test_failed_run_metadata_has_status_time_and_state(tmp_path):
    plant = hosmc.inverted_pendulum()
    dead = hosmc.Actuator(loe=1.0, loe_onset=0.0)  # no control reaches the cart: the pole falls
    res = hosmc.simulate(plant, hosmc.SMC(), x0=(math.pi / 8, 0.0), T=2.0, Ts=1e-3, actuator=dead)
    assert res.status == "left_valid_region"
    _, js = res.save(tmp_path / "fell")
    meta = json.loads(js.read_text())
    assert meta["status"] == "left_valid_region"
    assert meta["t_fail"] == res.t_fail and abs(meta["state_fail"][0]) >= math.pi / 2
    assert "pi/2" in meta["fail_reason"] or "valid region" in meta["fail_reason"]


def test_controller_blow_up_is_diverged_with_reason():
    # APID-TOSMC keeps adapting while its output has no effect: its states overflow and u is not finite
    res = _run(actuator=hosmc.Actuator(loe=1.0, loe_onset=0.0))
    assert res.status == "diverged"
    assert res.fail_reason == "non-finite control"
    assert not np.isfinite(res["u"][-1]) and np.isfinite(res["u"][-2])
    assert res.t_fail == res.t[-1]


def test_unknown_signal_lists_available():
    res = _run()
    try:
        res["nope"]
    except KeyError as err:
        assert "ctrl.k_d_hat" in str(err)
    else:  # pragma: no cover
        raise AssertionError("no KeyError")


def test_lambda_valid_region_compiles_and_stops_the_run():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class P:
        a: float = 1.0

    plant = hosmc.Plant("runaway", lambda t, x, xd, p: p.a * x, lambda t, x, xd, p: 1.0, P(),
                        valid=lambda t, x, xd, p: abs(x) < 2.0)  # fmt: skip
    dead = hosmc.Actuator(loe=1.0, loe_onset=0.0)
    res = hosmc.simulate(plant, hosmc.SMC(), x0=(1.0, 0.0), T=5.0, Ts=1e-3, actuator=dead)
    # x'' = x from (1, 0): x = cosh t reaches 2 at t = acosh 2 = 1.3170 s
    assert res.status == "left_valid_region"
    assert abs(res.t_fail - math.acosh(2.0)) <= 1e-3


def test_division_by_zero_in_a_plant_is_diverged_not_swallowed():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class P:
        a: float = 1.0

    # G = 0: every controller divides by G_n, so u is not finite at the first sample
    plant = hosmc.Plant("no_input", lambda t, x, xd, p: -p.a * x, lambda t, x, xd, p: 0.0, P())
    res = hosmc.simulate(plant, hosmc.SMC(), x0=(1.0, 0.0), T=1.0, Ts=1e-3)
    assert res.status == "diverged" and res.fail_reason == "non-finite control" and res.t_fail == 0.0


# -- a frozen result with a status enum ------------------------------------------------------------


def test_result_is_frozen_and_with_meta_copies():
    import dataclasses

    import pytest

    res = _run()
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.status = "diverged"
    tagged = res.with_meta(scenario={"name": "x"})
    assert tagged.meta()["scenario"] == {"name": "x"} and "scenario" not in res.meta()
    assert tagged.t is res.t and tagged.signals is res.signals  # no copy of the traces


def test_status_is_a_str_enum_shared_with_batches():
    from hosmc.results import STATUS_NAMES, Status

    res = _run()
    assert res.status is Status.OK and res.status == "ok" and res.success and res.ok
    assert STATUS_NAMES == ("ok", "diverged", "left_valid_region", "user_error")
    assert [s.value for s in Status] == list(STATUS_NAMES)
    assert res.message == f"ok (501 samples to t = {res.t[-1]:.6g} s)"
    dead = _run(actuator=hosmc.Actuator(loe=1.0, loe_onset=0.0))
    assert not dead.success and dead.status is Status.DIVERGED
    assert dead.message.startswith("diverged (non-finite control) at t = ") and "\n" not in dead.message


def test_to_pandas_has_time_and_every_signal():
    pd = __import__("pytest").importorskip("pandas")
    res = _run()
    df = res.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == ["t", *res.signals]
    assert np.array_equal(df["t"].to_numpy(), res.t) and np.array_equal(df["ctrl.V"].to_numpy(), res["ctrl.V"])


def test_to_pandas_without_pandas_names_the_extra(monkeypatch):
    import builtins

    import pytest

    real = builtins.__import__

    def no_pandas(name, *a, **k):
        if name == "pandas":
            raise ImportError("no pandas")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    with pytest.raises(ImportError, match=r"pip install pandas.*hosmc\[control\]"):
        _run().to_pandas()


def test_save_appends_suffixes_to_dotted_prefixes(tmp_path):
    a = _run()
    b = _run(rho=hosmc.sine(1.0, 2.0))
    ca, ja = a.save(tmp_path / "run_Ts0.001")
    cb, jb = b.save(tmp_path / "run_Ts0.002")
    assert (ca.name, ja.name, cb.name, jb.name) == (
        "run_Ts0.001.csv", "run_Ts0.001.json", "run_Ts0.002.csv", "run_Ts0.002.json",
    )  # fmt: skip
    assert np.array_equal(np.loadtxt(ca, delimiter=",", skiprows=1)[:, 0], a.t)
    assert json.loads(jb.read_text())["rho"]["sines"] == [{"amplitude": 1.0, "omega": 2.0, "phase": 0.0}]


def test_json_metadata_has_no_bare_nan_or_infinity(tmp_path):
    from hosmc.results import dumps_json, to_jsonable

    res = _run(actuator=hosmc.Actuator(loe=1.0, loe_onset=0.0)).with_meta(metrics={"IAE": math.nan, "x": -math.inf})
    _, js = res.save(tmp_path / "dead")
    text = js.read_text()
    for token in ("NaN", "Infinity"):
        assert token not in text
    meta = json.loads(text)
    assert meta["actuator"]["u_max"] is None and meta["actuator"]["stuck_value"] is None  # inf and NaN: null
    assert meta["metrics"] == {"IAE": None, "x": None}
    assert to_jsonable({"a": (np.float32(1.5), np.int64(2)), 3: [math.nan]}) == {"a": [1.5, 2], "3": [None]}
    assert dumps_json({"v": np.inf}) == '{"v": null}'
