"""The exported C controller against hosmc: bit-identical in double over the paper's scenarios, bounded in float.

Each controller is exported once (with the pendulum's nominal model compiled in), compiled with the export's
warning-free flags (``-Werror``) and loaded through ctypes (:class:`hosmc.export.CController`). The C step then
closes the loop around hosmc's own plant stepping (:class:`hosmc.adapters._stepper.SampleStepper`, the
simulator's loop for one period), and every control and info signal must equal :func:`hosmc.simulate`'s to the
bit. Options are numbers in the parameter struct, so one compiled module serves all their values.
"""

from __future__ import annotations

import dataclasses
import inspect
import itertools
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import hosmc
from hosmc import scenario_io
from hosmc.adapters._stepper import SampleStepper
from hosmc.controllers import ControllerParams, scalar_controllers
from hosmc.export import CFLAGS, CController, ExportError, export_c, generate_sources
from hosmc.metrics import integral_metrics
from hosmc.realism import Estimator
from hosmc.signals import reference_eval
from hosmc.validation import InputError, ParameterError

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc)")

NAMES = sorted(scalar_controllers())


@pytest.fixture(scope="module")
def paper() -> dict[str, hosmc.Scenario]:
    d = scenario_io.find_scenario_dir()
    return {n: scenario_io.load(d / f"{n}.toml") for n in ("setpoint", "path_following")}


@pytest.fixture(scope="module")
def compiled(tmp_path_factory: pytest.TempPathFactory, paper: dict) -> dict:
    """One export and compilation per controller (and real type), shared by the tests of this module."""
    cache: dict = {}
    plant = paper["setpoint"].plant
    root = tmp_path_factory.mktemp("export")

    def get(name: str, real: str = "double", estimator: Estimator | None = None) -> CController:
        key = (name, real, estimator)
        if key not in cache:
            d = root / f"{name}_{real}_{'est' if estimator else 'state'}"
            cache[key] = CController(hosmc.get_controller(name)(), 1e-3, plant=plant, estimator=estimator, real=real,
                                     workdir=d)  # fmt: skip
        return cache[key]

    return get  # type: ignore[return-value]


def closed_loop(cc: CController, sc: hosmc.Scenario, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(u, info, x)`` of ``n`` samples of the C controller in the loop with hosmc's plant stepping."""
    st = SampleStepper(sc.plant, sc.Ts, sc.n_sub, sc.rho, sc.d_u, sc.actuator)
    x, xd = sc.x0
    rp = sc.reference.pack()
    u_applied = 0.0  # the limiter's output at the previous sample: the kernel's u_prev (0 at the first)
    U = np.empty(n)
    X = np.empty(n)
    I = np.empty((n, len(cc.manifest["info_names"])))  # noqa: E741
    for k in range(n):
        t = 0.0 + k * sc.Ts
        r0, r1, r2 = reference_eval(rp, t)
        X[k] = x
        U[k] = cc.step(t, x, xd, r0, r1, r2, u_prev=u_applied)
        I[k] = cc.info_array()
        if k + 1 < n:
            _, x, xd, u_applied, _ = st.advance(t, x, xd, U[k])
    return U, I, X


def simulate(sc: hosmc.Scenario, ctrl: ControllerParams, estimator: Estimator | None = None,
             T: float | None = None) -> hosmc.SimResult:  # fmt: skip
    return hosmc.simulate(
        sc.plant, ctrl, x0=sc.x0, T=sc.T if T is None else T, Ts=sc.Ts, n_sub=sc.n_sub, reference=sc.reference,
        rho=sc.rho, d_u=sc.d_u, actuator=sc.actuator, estimator=sc.estimator if estimator is None else estimator,
    )  # fmt: skip


def assert_bit_identical(cc: CController, sc: hosmc.Scenario, ctrl: ControllerParams,
                         estimator: Estimator | None = None, T: float | None = None) -> None:  # fmt: skip
    ref = simulate(sc, ctrl, estimator, T)
    cc.set_params(ctrl)
    n = len(ref["u"])  # a run that diverges stops early: compare what it recorded
    u, info, x = closed_loop(cc, sc, n)
    assert u.view(np.int64).tolist() == ref["u"].view(np.int64).tolist() or np.array_equal(u, ref["u"], equal_nan=True)
    assert np.array_equal(x, ref["x"][:n])
    for i, sig in enumerate(ctrl.INFO_NAMES):
        assert np.array_equal(info[:, i], ref[f"ctrl.{sig}"], equal_nan=True), sig


def option_values(name: str) -> list[ControllerParams]:
    """The defaults, then each option value on its own (the others at their defaults), valid ones only."""
    cls = hosmc.get_controller(name)
    out = [cls()]
    for opt, table in cls.OPTIONS.items():
        for v in table:
            if v == getattr(cls(), opt):
                continue
            try:
                out.append(cls(**{opt: v}))
            except ParameterError:  # e.g. implicit with sat: a combination the class refuses
                out.append(cls(**{opt: v, "switching": "sign"}))
    return out


def option_matrix(name: str) -> list[ControllerParams]:
    cls = hosmc.get_controller(name)
    out = []
    for combo in itertools.product(*[list(t) for t in cls.OPTIONS.values()]):
        try:
            out.append(cls(**dict(zip(cls.OPTIONS, combo, strict=True))))
        except ParameterError:
            pass
    return out


#: Horizons of the fast tests [s]: each paper scenario up to its 1000 N pulse (2.5 s, 5 s) and the response
#: to it; the slow tests run the scenarios in full.
FAST_T = {"setpoint": 3.0, "path_following": 6.0}
#: ``full`` parameter of a test that runs fast to FAST_T and slow over the whole scenario
FULL = pytest.mark.parametrize("full", [False, pytest.param(True, marks=pytest.mark.slow)], ids=["fast", "full"])


# -- double: bit for bit ---------------------------------------------------------------------------------
@FULL
@pytest.mark.parametrize("scenario", ["setpoint", "path_following"])
@pytest.mark.parametrize("name", NAMES)
def test_double_bit_identical_paper_scenario(name: str, scenario: str, full: bool, paper: dict, compiled) -> None:
    T = None if full else FAST_T[scenario]
    assert_bit_identical(compiled(name), paper[scenario], hosmc.get_controller(name)(), T=T)


@pytest.mark.parametrize("name", NAMES)
def test_double_bit_identical_every_option_value(name: str, paper: dict, compiled) -> None:
    """Every option value once, over the setpoint scenario's first 3 s (the 1000 N kick at 2.5 s included)."""
    for ctrl in option_values(name)[1:] or [hosmc.get_controller(name)()]:
        assert_bit_identical(compiled(name), paper["setpoint"], ctrl, T=3.0)


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_double_bit_identical_option_matrix(name: str, paper: dict, compiled) -> None:
    """Every valid combination of option values, both paper scenarios in full."""
    for ctrl in option_matrix(name):
        for sc in paper.values():
            assert_bit_identical(compiled(name), sc, ctrl)


@FULL
@pytest.mark.parametrize("kind", ["levant", "finite_difference"])
@pytest.mark.parametrize("name", ["apid_tosmc", "super_twisting"])
def test_output_feedback_bit_identical(name: str, kind: str, full: bool, paper: dict, compiled) -> None:
    """The estimator stage compiled in: the controller sees x_hat, x_hat' from the measured x only."""
    est = Estimator(kind, order=2, L=5000.0)
    T = None if full else FAST_T["path_following"]
    assert_bit_identical(compiled(name, estimator=est), paper["path_following"], hosmc.get_controller(name)(), est,
                         T=T)  # fmt: skip


@pytest.mark.parametrize("name", [n for n in NAMES if "anti_windup" in hosmc.get_controller(n).OPTIONS])
def test_anti_windup_bit_identical_under_saturation(name: str, compiled) -> None:
    """With a force limit the kernel's u_prev differs from its command, and every anti-windup mode acts."""
    sc = scenario_io.load(scenario_io.find_scenario_dir() / "setpoint.toml", overrides={"actuator.u_max": 10.0})
    cls = hosmc.get_controller(name)
    traces = {}
    for mode in cls.OPTIONS["anti_windup"]:
        ctrl = cls(anti_windup=mode)
        assert_bit_identical(compiled(name), sc, ctrl, T=3.0)
        traces[mode] = simulate(sc, ctrl, T=3.0)["u"]
    # the limit is active: the modes give different controls, so the comparison covers their branches
    assert len({tuple(v.tolist()) for v in traces.values()}) == len(traces)


def test_kernel_entry_equals_model_entry(paper: dict, compiled) -> None:
    """``NAME_step`` with F_n, G_n computed by hosmc gives what ``NAME_step_model`` computes inside."""
    sc = paper["setpoint"]
    a = compiled("apid_tosmc")
    a.set_params(hosmc.APIDTOSMC())
    ua = [a.step(k * 1e-3, 0.3 - 1e-4 * k, 0.1) for k in range(50)]
    a.set_params(hosmc.APIDTOSMC())
    ub = []
    for k in range(50):
        F, G = sc.plant.evaluate(k * 1e-3, 0.3 - 1e-4 * k, 0.1, nominal=True)
        ub.append(a.step_kernel(k * 1e-3, 0.3 - 1e-4 * k, 0.1, 0.0, 0.0, 0.0, F, G))
    assert ua == ub


# -- float: bounded deviation ----------------------------------------------------------------------------
#: Bounds of the float variant against double over the setpoint scenario: the trajectory within the
#: scenario's own settling band (``settle_tol``, 0.01 rad: what the study calls "the same place"), and
#: IAE / ITAE / ISE within 2 % (the metric tables print three significant digits).
FLOAT_REL_METRIC = 0.02


@FULL
@pytest.mark.parametrize("name", NAMES)
def test_float_variant_deviation_bounded(name: str, full: bool, paper: dict, compiled) -> None:
    sc = paper["setpoint"]
    ctrl = hosmc.get_controller(name)()
    ref = simulate(sc, ctrl, T=None if full else FAST_T["setpoint"])
    cc = compiled(name, "float")
    cc.set_params(ctrl)
    n = len(ref["u"])
    u, _, x = closed_loop(cc, sc, n)
    assert np.all(np.isfinite(u))
    t = ref.t
    dev = np.max(np.abs(x - ref["x"]))
    assert dev <= sc.metrics.settle_tol
    assert dev > 0.0  # float arithmetic does change the trajectory: the comparison is not vacuous
    m_f = integral_metrics(t, x - ref["x_d"])
    m_d = integral_metrics(t, ref["e"])
    for k in ("IAE", "ITAE", "ISE"):
        assert abs(m_f[k] - m_d[k]) <= FLOAT_REL_METRIC * abs(m_d[k]), k


# -- the generated files ---------------------------------------------------------------------------------
def test_harness_and_makefile(tmp_path, paper: dict) -> None:
    """The Makefile fragment builds the harness; its output (exact %a) equals the library's step."""
    if shutil.which("make") is None:
        pytest.skip("no make")
    res = export_c(hosmc.SuperTwisting(), tmp_path, plant=paper["setpoint"].plant)
    assert {p.name for p in res.files} >= {"super_twisting.h", "super_twisting.c", "super_twisting_harness.c",
                                           "super_twisting.mk"}  # fmt: skip
    subprocess.run(["make", "-s", "-f", "super_twisting.mk", "super_twisting_harness"], cwd=tmp_path, check=True)
    # the columns are the kernel's arguments without F_n, G_n (u_prev too, where the kernel takes it)
    cols = [a for a in res.manifest["step_args"] if a not in ("F_n", "G_n")]
    vals = [{"t": k * 1e-3, "dt": 1e-3, "x": 0.2 - 1e-3 * k, "x_dot": -0.1, "x_d": 0.0, "x_d_dot": 0.0,
             "x_d_ddot": 0.0, "u_prev": 0.5 * k} for k in range(20)]  # fmt: skip
    text = "\n".join(" ".join(v[c].hex() for c in cols) for v in vals) + "\n"
    out = subprocess.run([str(tmp_path / "super_twisting_harness"), "model"], input=text, capture_output=True,
                         text=True, check=True).stdout.split("\n")  # fmt: skip
    cc = CController(tmp_path, 1e-3)
    for v, line in zip(vals, out, strict=False):
        u = cc.step(v["t"], v["x"], v["x_dot"], u_prev=v["u_prev"])
        got = [float.fromhex(x) for x in line.split()]
        assert got == [u, *cc.info_array()]


def test_initial_state_and_params_exact(tmp_path) -> None:
    """Non-default parameters and initial state survive the export to the last bit (hex literals)."""
    ctrl = hosmc.APIDTOSMC(k3=0.1 + 0.2, s0=1 / 3, k_p_hat0=math.pi, eps=1e-300)
    cc = CController(ctrl, 1e-3, workdir=tmp_path)
    assert [getattr(cc.params, f.name) for f in dataclasses.fields(ctrl)] == ctrl.pack().tolist()
    assert list(cc.state.values()) == ctrl.initial_state().tolist()
    # the parameters read back from the struct, options decoded, are the exported ones
    other = CController(tmp_path, 1e-3)
    assert other.controller == ctrl
    other.set_params(hosmc.APIDTOSMC(singular="paper", anti_windup="freeze_adaptation"))
    assert other.controller == hosmc.APIDTOSMC(singular="paper", anti_windup="freeze_adaptation")


def test_generated_c_only_math_no_allocation() -> None:
    files, manifest, _ = generate_sources(hosmc.NestedHOSM3(), plant=hosmc.inverted_pendulum(),
                                          estimator=Estimator("levant", L=5000.0))  # fmt: skip
    src = files["nested_hosm3.c"] + files["nested_hosm3.h"]
    includes = {line.split()[1] for line in src.splitlines() if line.startswith("#include")}
    assert includes == {'"nested_hosm3.h"', "<math.h>"}
    for banned in ("malloc", "calloc", "free(", "static double", "static float"):
        assert banned not in src.replace("static const", ""), banned
    # the exported step takes the kernel's own numeric arguments, in the kernel's order
    kernel_args = list(inspect.signature(hosmc.NestedHOSM3.kernel).parameters)
    assert manifest["step_args"] == kernel_args[2:-1]
    proto = next(
        ln for ln in files["nested_hosm3.h"].splitlines() if ln.startswith("nested_hosm3_real nested_hosm3_step(")
    )
    assert [a.split()[-1] for a in proto.split("(", 1)[1].rstrip(");").split(", ")] == ["*p", "*s", *kernel_args[2:-1],
                                                                                      "*info"]  # fmt: skip


@pytest.mark.parametrize("name", NAMES)
def test_generated_c_has_no_statement_after_a_return(name: str) -> None:
    """A branch the constants fix (a helper specialised for its argument) leaves no unreachable code, whose
    operations the manifest would also count."""
    files, _, _ = generate_sources(hosmc.get_controller(name)(), plant=hosmc.inverted_pendulum(),
                                   estimator=Estimator("levant", order=5, L=5000.0))  # fmt: skip
    lines = files[f"{name}.c"].splitlines()
    for a, b in zip(lines, lines[1:], strict=False):
        if a.strip().startswith("return"):
            indent = len(a) - len(a.lstrip())
            assert len(b) - len(b.lstrip()) < indent or not b.strip(), (name, a, b)


def _module(path, text: str):
    """Import ``text`` as a module from the file ``path`` (a kernel needs a source file to be translated)."""
    import importlib.util

    path.write_text(text)
    spec = importlib.util.spec_from_file_location(path.stem, path)
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m


@pytest.mark.parametrize(
    ("line", "construct"),
    [
        ("    while e > 1.0:\n        e = e - 1.0", r"\(While\)"),
        ("    e = np.sin(e)", r"\(call of np\.sin\)"),
        ("    e = state[0:2]", r"\(slice\)"),
        ("    e = e % 2.0", r"\(Mod\)"),
        ("    e = p.missing", r"\(p\.missing\)"),
        ("    e = state[-1]", r"\(negative index\)"),
        ("    info[-1] = e", r"\(negative index\)"),
        ("    e = state[2 - 3]", r"index -1 .*\(negative index\)"),
    ],
)
def test_unsupported_construct_names_file_and_line(tmp_path, line: str, construct: str) -> None:
    """A kernel outside the subset is refused with the construct, the file and the line."""
    m = _module(
        tmp_path / "bad_kernel.py",
        "import numpy as np\n\n\n"
        "def bad_step(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, info):\n"
        "    e = x - x_d\n"
        f"{line}\n"
        "    return e\n",
    )

    @dataclasses.dataclass(frozen=True)
    class Bad(ControllerParams):
        NAME = "bad"
        LABEL = "bad"
        kernel = staticmethod(m.bad_step)

    with pytest.raises(ExportError, match=rf"bad_kernel\.py:6: .*{construct}"):
        generate_sources(Bad())


def _one_kernel_controller(tmp_path, body: str, prelude: str = "") -> ControllerParams:
    m = _module(
        tmp_path / "one_kernel.py",
        f"import numpy as np\n{prelude}\n\n"
        "def one_step(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):\n" + body,
    )

    @dataclasses.dataclass(frozen=True)
    class One(ControllerParams):
        NAME = "one"
        LABEL = "one"
        STATE_NAMES = ("a", "b")
        kernel = staticmethod(m.one_step)

        def initial_state(self) -> np.ndarray:
            return np.zeros(2)

    return One()


@pytest.mark.parametrize(
    ("body", "error", "message"),
    [
        ("    return x, 0.0\n", ExportError, r"controller One: its kernel must return the control u as one number"),
        ("    info[0] = x\n    return x\n", InputError, r"its kernel writes info\[0\], outside the 0 entries"),
        ("    if x > 0.0:\n        return state[2]\n    return x\n", InputError, r"reads state\[2\], outside the 2"),
    ],
)
def test_export_refuses_a_kernel_the_loop_would_refuse(tmp_path, body: str, error: type, message: str) -> None:
    """An unregistered controller is checked as registration checks one (the C did not compile, or wrote
    outside its arrays)."""
    with pytest.raises(error, match=message):
        generate_sources(_one_kernel_controller(tmp_path, body))


def test_negative_index_into_a_table_counts_from_its_end(tmp_path) -> None:
    """``TABLE[-1]`` reads the last entry, as in Python (C would read before the array)."""
    ctrl = _one_kernel_controller(tmp_path, "    return TABLE[-1] + TABLE[-3]\n", "TABLE = np.array([1.0, 2.0, 4.0])")
    files, _, _ = generate_sources(ctrl)
    code = files["one.c"]
    assert "[2L]" in code and "[0L]" in code and "-1L" not in code and "-3L" not in code
    with pytest.raises(ExportError, match=r"one_kernel\.py:5: .*index -4 .*\(negative index\)"):
        generate_sources(_one_kernel_controller(tmp_path, "    return TABLE[-4]\n", "TABLE = np.array([1.0])"))


# each local becomes a real one pass after the next one: the types settle only after six passes
_CHAIN = (
    "    a = int(x)\n    b = int(x)\n    c = int(x)\n    d = int(x)\n    e = int(x)\n    f = int(x)\n"
    "    f = e\n    e = d\n    d = c\n    c = b\n    b = a\n    a = x\n"
    "    return f\n"
)


def test_local_types_settle_or_the_export_is_refused(tmp_path, monkeypatch) -> None:
    """Type inference runs until the types settle; it never stops early with a guess (``f`` an integer)."""
    import hosmc.export.translate as translate

    files, _, _ = generate_sources(_one_kernel_controller(tmp_path, _CHAIN))
    assert "    one_real f;" in files["one.c"] and "    long f;" not in files["one.c"]
    monkeypatch.setattr(translate, "MAX_TYPE_PASSES", 3)
    with pytest.raises(ExportError, match=r"one_kernel\.py:4: .*do not settle.*\(types\)"):
        generate_sources(_one_kernel_controller(tmp_path, _CHAIN))


def test_float_export_refuses_what_float_cannot_hold() -> None:
    """``--real float`` turns 1e39 into inf and 1e-50 into 0: refused, naming the parameter; double keeps them."""
    for bad, name in ((hosmc.SMC(K=1e39), "K"), (hosmc.SMC(phi=1e-50, switching="sat"), "phi"),
                      (hosmc.SMC(lam=5e38), "lam")):  # fmt: skip
        with pytest.raises(ExportError, match=rf"controller SMC: {name} = .* outside the range of float"):
            generate_sources(bad, real="float")
        generate_sources(bad, real="double")
    plant = hosmc.inverted_pendulum().with_nominal(m=1e-40)
    with pytest.raises(ExportError, match=r"plant 'inverted_pendulum': m = 1e-40 is outside the range of float"):
        generate_sources(hosmc.SMC(), plant=plant, real="float")
    generate_sources(hosmc.SMC(K=3e38, phi=2e-38), real="float")  # inside: exported


_FLAGS_PROBE = r"""
#include <stdio.h>
int main(int argc, char **argv)
{
    (void)argv;
    /* from argc, so the compiler cannot fold them: a = b = 1 + 2^-30, c = -(1 + 2^-29) */
    volatile double one = (double)argc, zero = (double)(argc - 1);
    double a = one + 0x1p-30, c = -(one + 0x1p-29);
    double r = a * a + c;       /* rounded product: 0; fused (FMA): 2^-60 */
    double q = zero / zero;     /* NaN; fast-math would assume there is none */
    printf("%a %d\n", r, q != q);
    return 0;
}
"""


def test_compile_flags_give_ieee_arithmetic_and_refuse_warnings(tmp_path) -> None:
    """What the flags the exported C is compiled with must do: round every product (no fused multiply-add,
    even on a target that has one), keep NaN (no fast-math), and turn a warning or a construct outside C99
    into an error. numba rounds every product, so a contracted ``a * b + c`` would end bit identity."""
    cc = shutil.which("cc")
    cpuinfo = Path("/proc/cpuinfo")
    extra = ["-mfma"] if cpuinfo.exists() and "fma" in cpuinfo.read_text().split() else []
    (tmp_path / "probe.c").write_text(_FLAGS_PROBE)
    subprocess.run([cc, *CFLAGS, *extra, "-o", str(tmp_path / "probe"), str(tmp_path / "probe.c")], check=True)
    r, nan_kept = subprocess.run([str(tmp_path / "probe")], capture_output=True, text=True, check=True).stdout.split()
    a, c = 1.0 + 2.0**-30, -(1.0 + 2.0**-29)
    assert float.fromhex(r) == a * a + c == 0.0  # as Python (and numba) compute it
    assert nan_kept == "1"
    unused_variable = "int main(void) { int unused; return 0; }\n"
    c11_only = "_Static_assert(1, \"c11\");\nint main(void) { return 0; }\n"
    for bad in (unused_variable, c11_only):
        (tmp_path / "bad.c").write_text(bad)
        proc = subprocess.run([cc, *CFLAGS, "-c", "-o", str(tmp_path / "bad.o"), str(tmp_path / "bad.c")],
                              capture_output=True, text=True)  # fmt: skip
        assert proc.returncode != 0, bad


# -- the command line ------------------------------------------------------------------------------------
def test_cli_export_writes_compilable_module(tmp_path, capsys) -> None:
    from hosmc.cli import main

    out = tmp_path / "out"
    assert main(["export-c", "smc", "--set", "K=7.5", "--set", "switching=sat", "--plant", "--out", str(out)]) == 0
    cc = CController(out, 1e-3)
    assert cc.params.K == 7.5 and cc.params.switching == hosmc.SMC.OPTIONS["switching"]["sat"]
    # the same step as the library's, with these parameters
    rt = hosmc.RealtimeController(hosmc.inverted_pendulum(), hosmc.SMC(K=7.5, switching="sat"), 1e-3)
    assert [cc.step(k * 1e-3, 0.2, -0.05 * k) for k in range(5)] == [
        rt.step(k * 1e-3, 0.2, -0.05 * k) for k in range(5)
    ]
    # a second export into the same directory is refused (no earlier result lost) unless --force
    before = (out / "smc.c").read_text()
    assert main(["export-c", "smc", "--set", "K=9", "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "smc.c").read_text() == before


def test_cli_export_from_override_table(tmp_path) -> None:
    from hosmc.cli import main

    f = tmp_path / "best.toml"
    f.write_text('[controllers.apid_tosmc]\nk3 = 42.0\nsingular = "bounded"\n')
    assert main(["export-c", "apid_tosmc", "--from", str(f), "--set", "eps=0.02", "--out", str(tmp_path / "o")]) == 0
    m = CController(tmp_path / "o", 1e-3).params
    assert (m.k3, m.eps, m.singular) == (42.0, 0.02, hosmc.APIDTOSMC.OPTIONS["singular"]["bounded"])


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["export-c", "nope", "--out", "X"], "unknown controller"),
        (["export-c", "smc", "--set", "K=-1", "--out", "X"], "K"),
        (["export-c", "smc", "--set", "Q=1", "--out", "X"], "unknown parameter 'Q'"),
        (["export-c", "smc", "--estimator", "--out", "X"], "--plant"),
        (["export-c", "smc", "--set", "plant.zz=1", "--plant", "--out", "X"], "plant.zz"),
        (["export-c", "smc", "--from", "missing.toml", "--out", "X"], "missing.toml"),
        (["export-c", "smc", "--name", "9bad", "--out", "X"], "identifier"),
        (["export-c", "smc", "--name", "_", "--out", "X"], "starts with a letter"),
        (["export-c", "smc", "--name", "_smc", "--out", "X"], "starts with a letter"),
        (["export-c", "smc", "--real", "float", "--set", "K=1e39", "--out", "X"], "K = 1e+39 is outside the range"),
        (["export-c", "smc", "--real", "float", "--set", "phi=1e-50", "--out", "X"], "phi = 1e-50 is outside"),
    ],
)
def test_cli_export_bad_input_one_line(argv, match, tmp_path, capsys, monkeypatch) -> None:
    from hosmc.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and match in err
    assert not (tmp_path / "X").exists()


def test_cli_export_from_a_binary_file_is_one_line(tmp_path, capsys) -> None:
    from hosmc.cli import main

    f = tmp_path / "best.toml"
    f.write_bytes(bytes(range(256)))
    assert main(["export-c", "smc", "--from", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{f}: not valid TOML: not UTF-8 text" in err
    assert not (tmp_path / "o").exists()


def test_a_full_disk_leaves_the_earlier_export_whole_and_no_temporary_file(tmp_path, monkeypatch) -> None:
    """Every file goes to the disk before any replaces its earlier version; a failure removes the temporaries."""
    import errno
    import os

    import hosmc.outdir

    out = tmp_path / "o"
    export_c(hosmc.SMC(K=1.0), out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real_fsync, calls = os.fsync, []

    def fsync(fd: int) -> None:
        calls.append(fd)
        if len(calls) == 2:  # the second file: the first is already written in full
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_fsync(fd)

    monkeypatch.setattr(hosmc.outdir.os, "fsync", fsync)
    with pytest.raises(ExportError, match=rf"{out}: cannot write the exported module: No space left on device"):
        export_c(hosmc.SMC(K=2.0), out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # nothing of the failed export, no .tmp
    monkeypatch.setattr(hosmc.outdir.os, "fsync", real_fsync)
    export_c(hosmc.SMC(K=2.0), out)
    assert "0x1.0000000000000p+1" in (out / "smc.c").read_text()


_SUBSET_KERNEL = '''
import math

from numba import njit

TABLE_SIZE = 3


@njit
def helper(a, b):
    if a > b:
        return a - b, 1.0
    elif a < b:
        return b - a, -1.0
    return 0.0, 0.0


@njit
def powers(w, n):
    acc = 0.0
    for j in range(1, n + 1):
        acc += abs(w) ** j / j
    return acc + abs(w) ** 0.5 + abs(w) ** (1.0 / 3.0) + w ** -2 + abs(w) ** 2.0


def subset_step(p, state, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot, F_n, G_n, u_prev, info):
    d, sg = helper(x, x_d)
    m = min(x, x_dot)
    M = max(x, x_dot)
    total = 0.0
    for i in range(TABLE_SIZE):
        total = total + state[i] * (i + 1) / TABLE_SIZE
    k = int(p.n)
    q = powers(x - x_d + 0.25, k) if k > 0 else -1.0
    r = math.atan2(x_dot, 1.0 + x * x) + math.exp(-abs(x)) - math.log1p(abs(x_dot))
    flag = (x > 0.0 and x_dot < 0.0) or not (m < M)
    info[0] = d * sg
    info[1] = q
    info[2] = total
    info[3] = 1.0 if flag else 0.0
    for i in range(TABLE_SIZE - 1, 0, -1):
        state[i] = state[i - 1]
    state[0] = r + p.gain * (m - M) + u_prev
    if state[0] > 10.0:
        return 10.0
    return state[0] + d
'''


def test_translated_subset_equals_numba_bit_for_bit(tmp_path) -> None:
    """Constructs beyond the built-in kernels (tuples, elif, min/max, int(), loops with a negative step,
    integer and float powers, math functions, boolean logic, early return) against the numba-compiled step."""
    from hosmc.controllers import njit_step_of

    m = _module(tmp_path / "subset_kernel.py", _SUBSET_KERNEL)

    @dataclasses.dataclass(frozen=True)
    class Subset(ControllerParams):
        NAME = "subset"
        LABEL = "subset"
        STATE_NAMES = ("a", "b", "c")
        INFO_NAMES = ("d", "q", "total", "flag")
        kernel = staticmethod(m.subset_step)
        gain: float = 0.7
        n: float = 4.0

        def initial_state(self) -> np.ndarray:
            return np.array([0.1, -0.2, 0.3])

    ctrl = Subset()
    cc = CController(ctrl, 1e-3, workdir=tmp_path / "out")
    step = njit_step_of(Subset)
    cp, st, info = ctrl.pack(), ctrl.initial_state(), np.zeros(4)
    rng = np.random.default_rng(1)
    for k in range(300):
        x, xd, xref = rng.normal(size=3)
        u_prev = float(rng.normal())
        want = step(cp, st, k * 1e-3, 1e-3, x, xd, xref, 0.0, 0.0, 1.0, 2.0, u_prev, info)
        got = cc.step_kernel(k * 1e-3, x, xd, xref, 0.0, 0.0, 1.0, 2.0, u_prev=u_prev)
        assert got == want
        assert cc.info_array() == info.tolist()
        assert list(cc.state.values()) == st.tolist()


# -- the real-time loop over UDP (hosmc.hil) with the C controller -----------------------------------------
def test_hil_loop_with_the_exported_controller_equals_simulate(tmp_path) -> None:
    """``hosmc hil``'s plant server and control client on loopback, the client running the exported C (the
    ``--factory`` function :func:`hosmc.export.scenario_controller`): 1 s at 1 kHz equals ``simulate()``."""
    from test_hil import assert_equal_to_simulate, run_loop

    from hosmc.export import scenario_controller

    sc = scenario_io.load(scenario_io.find_scenario_dir() / "setpoint.toml", horizon=1.0)
    cc = scenario_controller(sc, "apid_tosmc", workdir=tmp_path)
    run, _ = run_loop(sc, controller=cc, ctrl_kw={"name": "apid_tosmc"})
    assert run.stats.lost == 0
    assert_equal_to_simulate(run, sc)
