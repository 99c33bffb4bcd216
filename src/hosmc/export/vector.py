"""The exported C module of per-channel laws on a plant with several degrees of freedom.

For a :class:`hosmc.vector_plant.VectorPlant` (general form ``F, G`` or Lagrangian form ``M, h, B``) the
module holds one sample of :func:`hosmc.vector_loop.control_channels`, the controller side of the vector
loop, in its order:

1. the nominal model ``F_n`` (n), ``G_n`` (n x m) at what the controller sees: the plant's own functions,
   translated (:mod:`hosmc.export.translate`, 2-D ``out[i, j]`` included), and for the Lagrangian form
   ``F_n = -M^-1 h``, ``G_n = M^-1 B`` by the LU solves of :mod:`hosmc.linalg`, translated from that source;
2. channel ``i``'s scalar law (parameters ``law[i]``, state ``x[i]``) on ``q_i'' = F_n,i + w_i`` with the
   unit input gain and its previous control in channel coordinates (:func:`hosmc.decoupling.previous_virtual`:
   its own previous ``w_i`` when no input was limited, else ``(G_n u_prev)_i`` with the previous sample's
   ``G_n``, both kept in the state), giving the virtual input ``w_i``;
3. ``u = G_n^-1 w`` by :func:`hosmc.linalg.lu_factor` and :func:`hosmc.linalg.lu_solve` (translated), NaN
   and the code ``NAME_SINGULAR_INPUT_MAP`` when ``G_n`` is singular.

An underactuated law (one law on the whole state, ``m <= n``) gets the module of
:mod:`hosmc.export.underactuated`, which shares this module's plant side, header, manifest and harness
(:class:`PlantModule`, :func:`header_head`, :func:`model_code`, ...).

The C API (``docs/export_c.md``)::

    void NAME_init(NAME_params *p, NAME_state *s);
    void NAME_reset(NAME_state *s);
    void NAME_model(const NAME_params *p, t, const q[N], const q_dot[N], F_n[N], G_n[N * M]);
    int  NAME_step(const NAME_params *p, NAME_state *s, t, dt, const q[N], const q_dot[N], const q_d[N],
                   const q_d_dot[N], const q_d_ddot[N], const F_n[N], const G_n[N * M], const u_prev[M],
                   u[M], info[N * N_INFO]);
    int  NAME_step_model(const NAME_params *p, NAME_state *s, t, dt, const q[N], const q_dot[N],
                   const q_d[N], const q_d_dot[N], const q_d_ddot[N], const u_prev[M], u[M], info[N * N_INFO]);
"""

from __future__ import annotations

import dataclasses
import inspect
import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._version import __version__
from ..controllers import ControllerParams
from ..controllers.base import trial_step
from ..controllers.multivariable import trial_mv_step
from ..controllers.supervisor import packed_names
from ..controllers.underactuated import is_underactuated
from ..linalg import SINGULAR_TOL, lu_factor, lu_solve, lu_solve_columns
from ..loop_rules import check_measurement
from ..realism import ESTIMATOR_STATE, Estimator, Sensor, estimate
from ..validation import InputError
from ..vector_loop import channel_laws
from ..vector_plant import VectorPlant
from .common import (
    CFLAGS,
    check_float_range,
    check_ident,
    kernel_arguments,
    kernel_fn,
    law_identity,
    makefile,
    param_fields,
)
from .translate import C_KEYWORDS, ExportError, OpCount, Translator, array1, array2, real_literal

__all__ = ["generate_vector_sources", "STEP_CODES"]

#: The return codes of ``NAME_step`` and ``NAME_step_model`` of every module of a plant with several axes (one
#: numbering; each module defines the codes it returns).
STEP_CODES = {"OK": 0, "SINGULAR_INPUT_MAP": 1, "CONTROLLER_RAISED": 2}

#: What channel ``i`` of the step passes for each argument a scalar kernel may take (C expressions).
_CHANNEL_ARGS = {
    "t": "t", "dt": "dt", "x": "q[i]", "x_dot": "q_dot[i]", "x_d": "q_d[i]", "x_d_dot": "q_d_dot[i]",
    "x_d_ddot": "q_d_ddot[i]", "F_n": "F_n[i]", "G_n": None, "u_prev": "wp",
}  # fmt: skip
#: The step's input arrays of n entries.
_INPUTS = ("q", "q_dot", "q_d", "q_d_dot", "q_d_ddot")


def _times(ops: OpCount, k: int) -> OpCount:
    out = OpCount()
    for _ in range(k):
        out += ops
    return out


def _sum(*parts: OpCount) -> OpCount:
    out = OpCount()
    for p in parts:
        out += p
    return out


@dataclass(frozen=True)
class ModuleNames:
    """The C names of a module of a plant with several axes (every one starts with the module name ``N``)."""

    N: str
    P: str  # N upper-cased: the macros
    R: str  # the real type
    L: str  # the real-literal macro
    NA: str  # the number of axes n
    NU: str  # the number of inputs m
    law: str  # the law's parameter struct
    plant: str  # the plant's nominal parameter struct
    params: str  # both

    @classmethod
    def of(cls, name: str) -> ModuleNames:
        N = check_ident(name)
        P = N.upper()
        return cls(N, P, f"{N}_real", f"{P}_R", f"{P}_N_AXES", f"{P}_N_INPUTS", f"{N}_law", f"{N}_plant",
                   f"{N}_params")  # fmt: skip

    def signatures(self) -> tuple[str, str, str]:
        """The parameter lists of ``NAME_model``, ``NAME_step`` and ``NAME_step_model``."""
        R, NA, NU, ps = self.R, self.NA, self.NU, self.params
        arr_in = ", ".join(f"const {R} {a}[{NA}]" for a in _INPUTS)
        model = f"const {ps} *p, {R} t, const {R} q[{NA}], const {R} q_dot[{NA}], {R} F_n[{NA}], {R} G_n[{NA} * {NU}]"
        step = (f"const {ps} *p, {self.N}_state *s, {R} t, {R} dt, {arr_in}, const {R} F_n[{NA}], "
                f"const {R} G_n[{NA} * {NU}], const {R} u_prev[{NU}], {R} u[{NU}], {R} *info")  # fmt: skip
        step_model = (f"const {ps} *p, {self.N}_state *s, {R} t, {R} dt, {arr_in}, const {R} u_prev[{NU}], "
                      f"{R} u[{NU}], {R} *info")  # fmt: skip
        return model, step, step_model


@dataclass
class PlantModule:
    """The plant side of a module of a plant with several axes: its nominal parameters and its model
    ``F_n, G_n`` translated (``NAME_model``), shared by the per-channel and the underactuated exports."""

    plant: VectorPlant
    names: ModuleNames
    fields: list[tuple[str, float]]  # the nominal parameters
    model: list[tuple[str, Any]]  # (which, translated function)
    lu: tuple[Any, Any] | None  # lu_factor, lu_solve on n x n (the Lagrangian model's solves), else None
    cols: Any  # lu_solve_columns (the Lagrangian form), else None

    @property
    def ops(self) -> OpCount:
        """The operations of one ``NAME_model``."""
        out = _sum(*(f.ops for _, f in self.model))
        if self.cols is not None:
            out += _sum(self.lu[0].ops, self.lu[1].ops, self.cols.ops)
        return out


def check_fields(owner_fields: Sequence[tuple[str, Sequence[str]]]) -> None:
    """Refuse a parameter named as a C keyword (it becomes a struct field)."""
    for owner, names in owner_fields:
        for f in names:
            if f in C_KEYWORDS:
                raise ExportError(f"{owner}: a parameter named '{f}' cannot be a C struct field; rename it")


def translate_plant(tr: Translator, plant: VectorPlant, nm: ModuleNames) -> PlantModule:
    """Translate ``plant``'s model functions (and for the Lagrangian form the LU solves of hosmc.linalg)."""
    n, m, N = int(plant.n), int(plant.m), nm.N
    pt = "params:" + nm.plant
    q_types = ["real", "carr"]
    if plant.form == "lagrangian":
        model = [
            ("M", tr.function(plant.M, [*q_types, pt, array2(n, n)], name=f"{N}_M_n")),
            ("h", tr.function(plant.h, [*q_types, "carr", pt, "arr"], name=f"{N}_h_n")),
            ("B", tr.function(plant.B, [*q_types, pt, array2(n, m)], name=f"{N}_B_n")),
        ]
    else:
        model = [
            ("F", tr.function(plant.F, [*q_types, "carr", pt, "arr"], name=f"{N}_F_n")),
            ("G", tr.function(plant.G, [*q_types, "carr", pt, array2(n, m)], name=f"{N}_G_n")),
        ]
    for which, f in model:
        if f.returns != "void":
            raise ExportError(f"plant '{plant.name}': {which} must fill its out array and return nothing")
    lu = cols = None
    if plant.form == "lagrangian":
        lu = lu_functions(tr, nm, n)
        cols = tr.function(lu_solve_columns, [array2(n, n), "arr", array2(n, m)], name=f"{N}_lu_solve_columns")
    return PlantModule(plant, nm, param_fields(plant.nominal), model, lu, cols)


def lu_functions(tr: Translator, nm: ModuleNames, n: int) -> tuple[Any, Any]:
    """hosmc.linalg's ``lu_factor`` and ``lu_solve`` on an n x n matrix, translated (once per module)."""
    fac = tr.function(lu_factor, [array2(n, n), "arr", "real"], consts={"tol": SINGULAR_TOL}, name=f"{nm.N}_lu_factor")
    sol = tr.function(lu_solve, [array2(n, n), "arr", "arr"], name=f"{nm.N}_lu_solve")
    return fac, sol


#: The module's own C names (no translated function takes them).
OWN_NAMES = ("init", "reset", "model", "step", "step_model", "kernel", "lu_factor", "lu_solve", "lu_solve_columns",
             "F_n", "G_n", "M_n", "h_n", "B_n")  # fmt: skip


def header_head(pm: PlantModule, cls: type, what: str, n_state: int, n_info: int, codes: Sequence[str],
                real: str) -> list[str]:  # fmt: skip
    """The header up to the law's own structs: the real type, the sizes, the law's names and options, the
    return codes ``codes`` and the plant's struct; ``what`` says what the module is (first lines)."""
    nm, plant = pm.names, pm.plant
    N, P, R = nm.N, nm.P, nm.R
    float_default = f"#define {P}_USE_FLOAT 1\n" if real == "float" else ""
    h: list[str] = [
        f"/* {N}.h: {cls.LABEL} ({cls.__module__}.{cls.__qualname__})",
        f"   {what}; exported by hosmc {__version__}.",
        "   Generated from the Python kernel and the plant's functions the simulator runs; do not edit",
        "   (re-export instead). */",
        f"#ifndef {P}_H", f"#define {P}_H", "",
        float_default + f"#ifdef {P}_USE_FLOAT", f"typedef float {R};", "#else", f"typedef double {R};", "#endif", "",
        f"#define {nm.NA} {plant.n} /* degrees of freedom: entries of q ({', '.join(plant.labels)}) */",
        f"#define {nm.NU} {plant.m} /* inputs: entries of u ({', '.join(plant.input_labels)}) */",
        f"#define {P}_N_PARAMS {len(packed_names(cls))}", f"#define {P}_N_STATE {n_state}",
        f"#define {P}_N_INFO {n_info}",
    ]  # fmt: skip
    h += [f"#define {P}_STATE_{s} {i}" for i, s in enumerate(cls.STATE_NAMES)]
    h += [f"#define {P}_INFO_{s} {i}" for i, s in enumerate(cls.INFO_NAMES)]
    for opt, table in cls.OPTIONS.items():
        for label, num in table.items():
            h.append(f"#define {P}_{opt.upper()}_{str(label).upper()} {float(num)!r}  /* {opt} = {label!r} */")
    h.append("/* the return codes of the steps */")
    h += [f"#define {P}_{k} {STEP_CODES[k]}" for k in codes]
    h.append("")
    h += [f"/* the nominal parameters of plant '{plant.name}' (the controller's model F_n, G_n) */"]
    h += ["typedef struct {"] + [f"    {R} {f};" for f, _ in pm.fields] + [f"}} {nm.plant};", ""]
    h += ["/* the law's parameters, in the declaration order of the Python class (options as numbers) */"]
    h += ["typedef struct {"] + [f"    {R} {f};" for f in packed_names(cls)] + [f"}} {nm.law};", ""]
    return h


def header_functions(nm: ModuleNames, step_doc: list[str]) -> list[str]:
    """The header's function declarations (``step_doc``: the comment lines of ``NAME_step``) and its end."""
    N = nm.N
    model_sig, step_sig, step_model_sig = nm.signatures()
    return [
        "/* the exported parameter values into p, the initial state into s */",
        f"void {N}_init({nm.params} *p, {N}_state *s);",
        "/* the initial states of the exported parameters into s */",
        f"void {N}_reset({N}_state *s);",
        "/* the nominal model at (t, q, q_dot): F_n (N_AXES), G_n (N_AXES x N_INPUTS, row-major), NaN if M is",
        "   singular */",
        f"void {N}_model({model_sig});",
        *step_doc,
        f"int {N}_step({step_sig});",
        "/* the same sample with F_n, G_n from the compiled-in nominal model at (t, q, q_dot) */",
        f"int {N}_step_model({step_model_sig});",
        "", f"#endif /* {nm.P}_H */", "",
    ]  # fmt: skip


def source_head(pm: PlantModule, tr: Translator, first: list[str]) -> list[str]:
    """The source up to the module's own functions: ``first`` (the comment), the includes, the real-type
    macros, the translated functions."""
    nm = pm.names
    P, L = nm.P, nm.L
    c = [
        *first, f'#include "{nm.N}.h"', "#include <math.h>", "",
        f"#ifdef {P}_USE_FLOAT", f"#define {L}(v) ((float)(v))", f"#define {P}_M(fn) fn##f", f"#define {P}_POW powf",
        "#else", f"#define {L}(v) (v)", f"#define {P}_M(fn) fn", f"#define {P}_POW pow", "#endif", "",
    ]  # fmt: skip
    c.append(tr.emit_support())
    c.append(tr.emit_functions())
    return c


def model_code(pm: PlantModule) -> list[str]:
    """``NAME_model``: hosmc.vector_plant's kernels (out arrays zeroed, then the user's functions; for the
    Lagrangian form ``F_n = -M^-1 h``, ``G_n = M^-1 B`` by LU solves)."""
    nm, plant = pm.names, pm.plant
    N, R, L, NA, NU = nm.N, nm.R, nm.L, nm.NA, nm.NU
    c = [f"void {N}_model({nm.signatures()[0]})", "{", "    int i;"]
    if plant.form == "lagrangian":
        c += [f"    {R} Mw[{NA} * {NA}];", f"    {R} piv[{NA}];",
              f"    for (i = 0; i < {NA} * {NA}; ++i) {{", f"        Mw[i] = {L}(0.0);", "    }"]  # fmt: skip
    c += [f"    for (i = 0; i < {NA}; ++i) {{", f"        F_n[i] = {L}(0.0);", "    }",
          f"    for (i = 0; i < {NA} * {NU}; ++i) {{", f"        G_n[i] = {L}(0.0);", "    }"]  # fmt: skip
    if plant.form == "lagrangian":
        c += [f"    {N}_M_n(t, q, &p->plant, Mw);", f"    {N}_h_n(t, q, q_dot, &p->plant, F_n);",
              f"    {N}_B_n(t, q, &p->plant, G_n);",
              f"    if (!{N}_lu_factor(Mw, piv)) {{ /* M singular: the model is undefined */",
              f"        for (i = 0; i < {NA}; ++i) {{", "            F_n[i] = NAN;", "        }",
              f"        for (i = 0; i < {NA} * {NU}; ++i) {{", "            G_n[i] = NAN;", "        }",
              "        return;", "    }",
              f"    {N}_lu_solve(Mw, piv, F_n);",
              f"    for (i = 0; i < {NA}; ++i) {{", "        F_n[i] = -F_n[i];", "    }",
              f"    {N}_lu_solve_columns(Mw, piv, G_n);"]  # fmt: skip
    else:
        c += [f"    {N}_F_n(t, q, q_dot, &p->plant, F_n);", f"    {N}_G_n(t, q, q_dot, &p->plant, G_n);"]
    return c + ["}\n"]


def step_model_code(nm: ModuleNames) -> list[str]:
    """``NAME_step_model``: the model at (t, q, q_dot), then ``NAME_step``."""
    N, R, NA, NU = nm.N, nm.R, nm.NA, nm.NU
    return [f"int {N}_step_model({nm.signatures()[2]})", "{", f"    {R} F_n[{NA}];", f"    {R} G_n[{NA} * {NU}];",
            f"    {N}_model(p, t, q, q_dot, F_n, G_n);",
            f"    return {N}_step(p, s, t, dt, q, q_dot, q_d, q_d_dot, q_d_ddot, F_n, G_n, u_prev, u, info);",
            "}\n"]  # fmt: skip


def module_files(pm: PlantModule, h: list[str], c: list[str], manifest: dict[str, Any],
                 info_rows: int) -> dict[str, str]:  # fmt: skip
    """The files of a module: header, source, the harness (``info_rows`` rows of ``N_INFO`` signals), the
    Makefile fragment and the manifest."""
    nm = pm.names
    n, m = int(pm.plant.n), int(pm.plant.m)
    n_info = len(manifest["info_names"])
    return {f"{nm.N}.h": "\n".join(h), f"{nm.N}.c": "\n".join(c),
            f"{nm.N}_harness.c": _harness(nm.N, nm.P, nm.R, n, m, n_info, info_rows),
            f"{nm.N}.mk": makefile(nm.N, nm.P), f"{nm.N}.json": json.dumps(manifest, indent=2) + "\n"}  # fmt: skip


def base_manifest(pm: PlantModule, cls: type, real: str, codes: Sequence[str]) -> dict[str, Any]:
    """The manifest entries every module of a plant with several axes has."""
    plant = pm.plant
    return {
        "hosmc_version": __version__, "name": pm.names.N, "controller": cls.NAME, "law": law_identity(cls),
        "label": cls.LABEL,
        "vector": {"n": int(plant.n), "m": int(plant.m), "form": plant.form, "labels": list(plant.labels),
                   "input_labels": list(plant.input_labels)},
        "params": list(packed_names(cls)),
        "options": {k: {str(a): float(b) for a, b in t.items()} for k, t in cls.OPTIONS.items()},
        "state_names": list(cls.STATE_NAMES), "info_names": list(cls.INFO_NAMES),
        "plant": {"name": plant.name, "params": [f for f, _ in pm.fields], "values": [v for _, v in pm.fields]},
        "estimator": None, "real": real, "cflags": list(CFLAGS), "step_codes": {k: STEP_CODES[k] for k in codes},
    }  # fmt: skip


def check_module_args(plant: VectorPlant, estimator: Any, real: str) -> tuple[Estimator, ...] | None:
    """What every module of a plant with several axes checks: the real type, and the estimator stage, one
    :class:`~hosmc.realism.Estimator` for every channel or a sequence of ``n`` (one per channel), as
    :func:`hosmc.simulate` takes it; returns the ``n`` estimators, or None when every one is of kind "none"."""
    if real not in ("double", "float"):
        raise ExportError(f"real type must be 'double' or 'float', got {real!r}")
    if estimator is None:
        return None
    n = int(plant.n)
    ests = (estimator,) * n if isinstance(estimator, Estimator) else estimator
    if not (isinstance(ests, Sequence) and len(ests) == n and all(isinstance(e, Estimator) for e in ests)):
        raise ExportError(f"'estimator' must be one Estimator or {n} (one per channel of plant '{plant.name}'), "
                          f"got {estimator!r}")  # fmt: skip
    return None if all(e.kind == "none" for e in ests) else tuple(ests)


def generate_vector_sources(
    ctrl: ControllerParams | Sequence[ControllerParams], plant: VectorPlant, *, name: str | None = None,
    estimator: Estimator | None = None, real: str = "double",
) -> tuple[dict[str, str], dict[str, Any], OpCount]:  # fmt: skip
    """The files of the C module of the laws of a vector plant, without writing them.

    Parameters
    ----------
    ctrl : ControllerParams or sequence of ControllerParams
        One law for every channel, or ``n`` laws of one class (one per channel), as :func:`hosmc.simulate`
        takes them (:func:`hosmc.vector_loop.channel_laws`); or one underactuated law for the whole plant
        (:mod:`hosmc.export.underactuated`).
    plant : VectorPlant
        The plant; its nominal parameters and model functions are compiled in. Fully actuated (``m = n``)
        for per-channel laws.
    name : str, optional
        Module name and prefix of every C identifier (default: the law's ``NAME``).
    estimator : Estimator or sequence of Estimator, optional
        The estimator stage, one for every channel or ``n`` (one per channel), as :func:`hosmc.simulate` takes
        it: ``NAME_step_model`` then estimates each channel from its measurements (:func:`hosmc.realism.estimate`)
        before the model and the laws. Refused for an underactuated law.
    real : {"double", "float"}
        The default real type of the module.

    Returns
    -------
    files : dict
        File name -> text (``NAME.h``, ``NAME.c``, ``NAME_harness.c``, ``NAME.mk``, ``NAME.json``).
    manifest : dict
        The contents of ``NAME.json``.
    ops : OpCount
        The operations of one ``NAME_step`` (the model's are in the manifest's ``ops_step_model``).

    Raises
    ------
    ExportError
        A law or plant function outside the translatable subset (naming the file and the line), laws the loop
        refuses (an estimator whose output a law cannot run on included), a parameter ``float`` cannot hold
        (``real="float"``), an estimator with an underactuated law.
    """
    ests = check_module_args(plant, estimator, real)
    try:
        laws = channel_laws(plant, ctrl)
    except InputError as err:  # laws the loop refuses, a plant an underactuated law does not fit (check_plant)
        raise ExportError(f"export of plant '{plant.name}': {err}") from None
    if is_underactuated(laws[0]):
        from .underactuated import generate_underactuated_sources

        if ests is not None:
            raise ExportError(f"{laws[0].LABEL} is one law on the whole state of plant '{plant.name}': its estimator "
                              "stage is not exported (estimate the states on the target before the step)")  # fmt: skip

        return generate_underactuated_sources(laws[0], plant, name=name, real=real)
    n, m = int(plant.n), int(plant.m)
    cls = type(laws[0])
    mv = bool(getattr(cls, "MULTIVARIABLE", False))  # one law on the sliding vector (hosmc.joint_loop)
    if mv:
        try:
            cls.check_channels(laws)  # its joint gains are one number for every channel, as the loop requires
        except InputError as err:
            raise ExportError(f"export of plant '{plant.name}': {err}") from None
    if ests is not None:
        try:  # the loop's rule: a law that cannot run on its estimator's output (the target's sensor its own)
            for law, est in zip(laws, ests, strict=True):
                check_measurement(law, Sensor(), est)
        except InputError as err:
            raise ExportError(f"export of plant '{plant.name}': {err}") from None
    nm = ModuleNames.of(name or cls.NAME)
    N, P, R, L, NA, NU = nm.N, nm.P, nm.R, nm.L, nm.NA, nm.NU
    cvals = [param_fields(law) for law in laws]
    cnames = [f for f, _ in cvals[0]]
    check_fields([(f"controller {cls.__name__}", cnames),
                  (f"plant '{plant.name}'", [f.name for f in dataclasses.fields(plant.nominal)])])  # fmt: skip
    args = [] if mv else kernel_arguments(cls)
    unknown = [a for a in args if a not in _CHANNEL_ARGS]
    if unknown:
        raise ExportError(f"controller {cls.__name__}: kernel argument '{unknown[0]}' is not one of the loop's "
                          f"({', '.join(_CHANNEL_ARGS)})")  # fmt: skip
    tr = Translator(N, {nm.law: tuple(cnames), nm.plant: tuple(f.name for f in dataclasses.fields(plant.nominal))})
    tr.reserve(*(f"{N}_{s}" for s in OWN_NAMES))
    n_state = len(cls.STATE_NAMES)
    n_info = len(cls.INFO_NAMES)
    if mv:
        kernel = _mv_kernel(tr, cls, nm, n, len(cnames), n_state, n_info)
    else:
        kernel = tr.function(kernel_fn(cls), ["params:" + nm.law, "arr", *["real"] * len(args), "arr"],
                             name=f"{N}_kernel")  # fmt: skip
        if kernel.returns not in ("real", "int", "bool"):
            raise ExportError(f"controller {cls.__name__}: its kernel must return the control u as one number")
        for law in dict.fromkeys(laws):  # each distinct parameter set once
            trial_step(cls, law)
    pm = translate_plant(tr, plant, nm)
    # the decoupling's solve (n x n: m == n), the Lagrangian model's own
    fac, sol = lu_functions(tr, nm, n)
    # the estimator stage, channel by channel: hosmc.realism.estimate, as the loop and the scalar module run it
    fE = None if ests is None else tr.function(estimate, ["carr", "arr", "bool", "real", "real", "real"],
                                               name=f"{N}_estimate")  # fmt: skip
    states0 = []
    for law in laws:
        s0 = np.asarray(law.initial_state(), dtype=np.float64)
        if s0.shape != (n_state,):
            raise ExportError(f"controller {cls.__name__}: initial_state() has shape {s0.shape}, not ({n_state},)")
        states0.append(s0)
    if real == "float":
        for i, (law_vals, s0) in enumerate(zip(cvals, states0, strict=True)):
            owner = f"controller {cls.__name__} (channel {i + 1})"
            check_float_range(owner, law_vals)
            check_float_range(owner, [(f"initial {s}", float(v)) for s, v in zip(cls.STATE_NAMES, s0, strict=True)])
        check_float_range(f"plant '{plant.name}'", pm.fields)
        if ests is not None:
            check_float_range("estimator", [(f"L (channel {i + 1})", float(e.L)) for i, e in enumerate(ests)
                                            if e.kind != "none"])  # fmt: skip
    uses_u_prev = mv or "u_prev" in args  # a multivariable law always gets G_n u_prev
    ops_step = _sum(kernel.ops if mv else _times(kernel.ops, n), fac.ops, sol.ops)
    if uses_u_prev:
        ops_step += OpCount(add=n * m, mul=n * m)
    ns1 = max(n_state, 1)
    codes = ("OK", "SINGULAR_INPUT_MAP", "CONTROLLER_RAISED") if mv else ("OK", "SINGULAR_INPUT_MAP")
    _, step_sig, _ = nm.signatures()

    # -- header ------------------------------------------------------------------------------------
    what = (f"one law on the sliding vector of the {n} axes of plant '{plant.name}'" if mv
            else f"on each of the {n} axes of plant '{plant.name}'")  # fmt: skip
    h = header_head(pm, cls, f"{what}, decoupled by its nominal model", n_state, n_info, codes, real)
    h += ["typedef struct {", f"    {nm.law} law[{NA}]; /* channel i's law */", f"    {nm.plant} plant;"]
    if ests is not None:
        h.append(f"    {R} estimator[{NA}][4]; /* per channel: kind, order, L, discretization (Estimator.pack) */")
    h += [f"}} {nm.params};", ""]
    h += ["typedef struct {", f"    {R} x[{NA}][{ns1}]; /* per channel: {', '.join(cls.STATE_NAMES) or 'no state'} */",
          f"    {R} w_prev[{NA}]; /* the previous sample's virtual inputs w */",
          f"    {R} u_cmd[{NU}]; /* the previous sample's commanded inputs u */",
          f"    {R} G_prev[{NA} * {NU}]; /* the nominal input map the previous sample used (row-major) */"]
    if ests is not None:
        h += [f"    {R} est[{NA}][{ESTIMATOR_STATE}]; /* per channel: the estimator's state */",
              "    int started; /* a sample was seen */"]  # fmt: skip
    h += [f"}} {N}_state;", ""]
    h += header_functions(nm, [
        "/* one sample at t = t_k with the model values given: "
        + ("the law on every channel's virtual input, then" if mv else "each channel's law on its virtual input, then"),
        f"   u = G_n^-1 w; returns {P}_OK, or {P}_SINGULAR_INPUT_MAP with u NaN"
        + (f" ({P}_CONTROLLER_RAISED: the law raised)" if mv else "") + ". Advances s to t_k + dt, writes",
        f"   {P}_N_INFO signals per channel to info[i * {P}_N_INFO + j] (info may be NULL). u_prev: the inputs",
        "   the actuators applied over the previous sample (0 at the first). */",
    ])  # fmt: skip

    # -- source ------------------------------------------------------------------------------------
    kf = _mv_kernel_function(cls) if mv else kernel_fn(cls)
    c = source_head(pm, tr, [
        f"/* {N}.c: {cls.LABEL}{'' if mv else ' per channel'} on plant '{plant.name}', exported by hosmc "
        f"{__version__}; the",
        f"   control law is translated from the Python kernel {kf.__module__}.{kf.__qualname__}, the model from",
        "   the plant's functions, the solves from hosmc.linalg; the glue follows",
        f"   hosmc.{'joint_loop.control_joint' if mv else 'vector_loop.control_channels'}. Compile with "
        f"{' '.join(CFLAGS)}:",
        "   bit-identical to hosmc in double. */",
    ])  # fmt: skip
    c.append(f"void {N}_reset({N}_state *s)\n{{\n    int i;" + ("\n    int j;" if ests is not None else ""))
    for i, s0 in enumerate(states0):
        c += [f"    s->x[{i}][{j}] = {real_literal(v, L)};" for j, v in enumerate(s0)]
        if n_state == 0:
            c.append(f"    s->x[{i}][0] = {L}(0.0);")
    c += [f"    for (i = 0; i < {NA}; ++i) {{", f"        s->w_prev[i] = {L}(0.0);", "    }",
          f"    for (i = 0; i < {NU}; ++i) {{", f"        s->u_cmd[i] = {L}(0.0);", "    }",
          f"    for (i = 0; i < {NA} * {NU}; ++i) {{", f"        s->G_prev[i] = {L}(0.0);", "    }"]
    if ests is not None:
        c += [f"    for (i = 0; i < {NA}; ++i) {{", f"        for (j = 0; j < {ESTIMATOR_STATE}; ++j) {{",
              f"            s->est[i][j] = {L}(0.0);", "        }", "    }", "    s->started = 0;"]  # fmt: skip
    c.append("}\n")
    c.append(f"void {N}_init({nm.params} *p, {N}_state *s)\n{{")
    for i, (law, vals) in enumerate(zip(laws, cvals, strict=True)):
        c += [f"    p->law[{i}].{f} = {real_literal(v, L)}; /* {getattr(law, f)!r} */" for f, v in vals]
    c += [f"    p->plant.{f} = {real_literal(v, L)};" for f, v in pm.fields]
    for i, est in enumerate(ests or ()):
        c += [f"    p->estimator[{i}][{j}] = {real_literal(v, L)};" for j, v in enumerate(est.pack())]
    c += [f"    {N}_reset(s);", "}\n"]
    c += model_code(pm)
    c += _mv_step_code(nm, cnames, n_info) if mv else _channels_step_code(nm, args, n_info, uses_u_prev)
    c += step_model_code(nm) if ests is None else _estimating_step_model(nm)

    ops_model = _sum(ops_step, pm.ops)
    if fE is not None:
        ops_model += _times(fE.ops, sum(e.kind != "none" for e in ests))
    manifest = {
        **base_manifest(pm, cls, real, codes),
        "estimator": None if ests is None else [dataclasses.asdict(e) for e in ests],
        "estimator_state": ESTIMATOR_STATE,
        "values": [[v for _, v in vals] for vals in cvals],
        "initial_state": [[float(v) for v in s0] for s0 in states0], "step_args": args,
        "ops_step": ops_step.as_dict(), "ops_step_model": ops_model.as_dict(),
    }  # fmt: skip
    return module_files(pm, h, c, manifest, n), manifest, ops_step


def _mv_kernel_function(cls: type) -> Any:
    """The Python function named by a multivariable law's ``mv_kernel`` (a staticmethod unwrapped)."""
    return getattr(cls.__dict__.get("mv_kernel"), "__func__", None) or cls.mv_kernel


def _mv_kernel(tr: Translator, cls: type, nm: ModuleNames, n: int, n_p: int, n_state: int, n_info: int) -> Any:
    """A multivariable law's ``mv_kernel`` translated on ``n`` channels (:data:`hosmc.controllers.multivariable.
    MV_STEP_SIG`): the 2-D tables as the loop passes them, ``cp`` with the error counter after each row's
    fields (a ``raise`` sets row 0's), then the trial step of registration on these sizes."""
    kf = _mv_kernel_function(cls)
    names = list(inspect.signature(kf).parameters)
    if len(names) != 11:
        raise ExportError(f"controller {cls.__name__}: its mv_kernel must take the 11 arguments "
                          "(cp, state, t, dt, q, q_dot, R, F_n, w_prev, w, info)")  # fmt: skip
    types = [array2(n, n_p + 1), array2(n, max(n_state, 1)), "real", "real", array1(n, True), array1(n, True),
             array2(n, 3, True), array1(n, True), array1(n, True), array1(n), array2(n, max(n_info, 1))]  # fmt: skip
    kernel = tr.function(kf, types, name=f"{nm.N}_kernel", on_raise=(names[0], n_p))
    trial_mv_step(cls, n)  # what registration refuses (an index outside the tables), on this plant's size
    return kernel


def _step_head(nm: ModuleNames, n_info: int, extra: list[str]) -> list[str]:
    """The start of ``NAME_step``: its declarations (``extra`` after the common ones) and the scratch info."""
    R, NA = nm.R, nm.NA
    return [f"int {nm.N}_step({nm.signatures()[1]})", "{",
            f"    {R} scratch[{NA} * {max(n_info, 1)}];", f"    {R} w[{NA}];", f"    {R} A[{NA} * {NA}];",
            f"    {R} piv[{NA}];", "    int i;", "    int j;", "    int code;", *extra]  # fmt: skip


def _info_scratch() -> list[str]:
    return ["    if (info == 0) { /* no info wanted: a scratch array (only <math.h> is included: no NULL) */",
            "        info = scratch;", "    }"]  # fmt: skip


def _previous_virtual(nm: ModuleNames, target: str, ind: str) -> list[str]:
    """hosmc.decoupling.any_limited and previous_virtual: the previous control in channel i's coordinates into
    ``target`` (inside the loop over the channels; ``limited`` computed before it)."""
    L, NU = nm.L, nm.NU
    return [f"{ind}{target} = s->w_prev[i]; /* nothing limited: the channel's own previous w, exactly */",
            f"{ind}if (limited) {{ /* (G_n u_prev)_i with the G_n of the previous sample */",
            f"{ind}    {target} = {L}(0x0.0p+0);",
            f"{ind}    for (j = 0; j < {NU}; ++j) {{",
            f"{ind}        {target} = {target} + (s->G_prev[i * {NU} + j] * u_prev[j]);",
            f"{ind}    }}", f"{ind}}}"]  # fmt: skip


def _any_limited(nm: ModuleNames) -> list[str]:
    """hosmc.decoupling.any_limited: did the limiter change an input at the previous sample?"""
    return [f"    for (j = 0; j < {nm.NU}; ++j) {{", "        if (u_prev[j] != s->u_cmd[j]) {",
            "            limited = 1;", "        }", "    }"]  # fmt: skip


def _decoupling_tail(nm: ModuleNames, raised: bool) -> list[str]:
    """hosmc.decoupling.solve_decoupled after the laws: ``u = G_n^-1 w`` unless the code is already an error
    (``raised``: the step may have set NAME_CONTROLLER_RAISED), then what the next sample reads."""
    N, P, NA, NU = nm.N, nm.P, nm.NA, nm.NU
    c = ["    /* the decoupling u = G_n^-1 w (an LU solve, never an inverse) */"]
    ind = "    "
    if raised:
        c.append(f"    if (code == {P}_OK) {{")
        ind = "        "
    c += [f"{ind}for (i = 0; i < {NA}; ++i) {{", f"{ind}    for (j = 0; j < {NA}; ++j) {{",
          f"{ind}        A[i * {NA} + j] = G_n[i * {NU} + j];", f"{ind}    }}", f"{ind}}}",
          f"{ind}code = {P}_SINGULAR_INPUT_MAP;",
          f"{ind}if ({N}_lu_factor(A, piv)) {{", f"{ind}    for (i = 0; i < {NA}; ++i) {{",
          f"{ind}        u[i] = w[i];", f"{ind}    }}", f"{ind}    {N}_lu_solve(A, piv, u);",
          f"{ind}    code = {P}_OK;", f"{ind}}}"]  # fmt: skip
    if raised:
        c.append("    }")
    c += [f"    if (code != {P}_OK) {{", f"        for (j = 0; j < {NU}; ++j) {{", "            u[j] = NAN;",
          "        }", "    }",
          "    /* what the next sample's previous control is made of */",
          f"    for (i = 0; i < {NA} * {NU}; ++i) {{", "        s->G_prev[i] = G_n[i];", "    }",
          f"    for (i = 0; i < {NA}; ++i) {{", "        s->w_prev[i] = w[i];", "    }",
          f"    for (j = 0; j < {NU}; ++j) {{", "        s->u_cmd[j] = u[j];", "    }",
          "    return code;", "}\n"]  # fmt: skip
    return c


def _channels_step_code(nm: ModuleNames, args: list[str], n_info: int, uses_u_prev: bool) -> list[str]:
    """``NAME_step`` of per-channel laws: hosmc.vector_loop.control_channels after its model call."""
    N, P, R, L, NA = nm.N, nm.P, nm.R, nm.L, nm.NA
    kargs = ", ".join(["&p->law[i]", "s->x[i]", *[_CHANNEL_ARGS[a] or f"{L}(0x1.0000000000000p+0)" for a in args],
                       f"info + i * {P}_N_INFO"])  # fmt: skip
    c = _step_head(nm, n_info, [f"    {R} wp;", "    int limited = 0;"] if uses_u_prev else [])
    used = {a for a in args if _CHANNEL_ARGS[a] is not None}
    c += [f"    (void){v};" for v, k in (("dt", "dt"), ("q", "x"), ("q_dot", "x_dot"), ("q_d", "x_d"),
                                         ("q_d_dot", "x_d_dot"), ("q_d_ddot", "x_d_ddot"), ("F_n", "F_n"),
                                         ("u_prev", "u_prev"), ("t", "t")) if k not in used]  # fmt: skip
    c += _info_scratch()
    if uses_u_prev:
        c += _any_limited(nm)
    c += [f"    for (i = 0; i < {NA}; ++i) {{"]
    if uses_u_prev:
        c += _previous_virtual(nm, "wp", "        ")
    c += [f"        w[i] = {N}_kernel({kargs});", "    }"]
    return c + _decoupling_tail(nm, raised=False)


def _mv_step_code(nm: ModuleNames, cnames: list[str], n_info: int) -> list[str]:
    """``NAME_step`` of a multivariable law: hosmc.joint_loop.control_joint after its model call (the law's
    parameters packed as the loop packs them, one row per channel with the error counter after its fields)."""
    N, P, R, L, NA = nm.N, nm.P, nm.R, nm.L, nm.NA
    n_p = len(cnames)
    row = n_p + 1
    c = _step_head(nm, n_info, [f"    {R} wp[{NA}]; /* the previous control in channel coordinates */",
                                f"    {R} cp[{NA} * {row}]; /* the parameters as the loop packs them */",
                                f"    {R} Rq[{NA} * 3]; /* the reference rows (q_d, q_d', q_d'') */",
                                "    int limited = 0;"])  # fmt: skip
    c += _info_scratch()
    c += _any_limited(nm)
    c += [f"    for (i = 0; i < {NA}; ++i) {{", *_previous_virtual(nm, "wp[i]", "        ")]
    c += [f"        cp[i * {row} + {k}] = p->law[i].{f};" for k, f in enumerate(cnames)]
    c += [f"        cp[i * {row} + {n_p}] = {L}(0x0.0p+0);", "        Rq[i * 3] = q_d[i];",
          "        Rq[i * 3 + 1] = q_d_dot[i];", "        Rq[i * 3 + 2] = q_d_ddot[i];", "    }",
          f"    {N}_kernel(cp, &s->x[0][0], t, dt, q, q_dot, Rq, F_n, wp, w, info);",
          f"    code = {P}_OK;",
          f"    if (cp[{n_p}] != {L}(0x0.0p+0)) {{ /* the law raised: its inputs and signals are undefined */",
          f"        code = {P}_CONTROLLER_RAISED;",
          f"        for (i = 0; i < {NA}; ++i) {{", "            w[i] = NAN;", "        }",
          f"        for (i = 0; i < {NA} * {P}_N_INFO; ++i) {{", "            info[i] = NAN;", "        }", "    }"]
    return c + _decoupling_tail(nm, raised=True)


def _estimating_step_model(nm: ModuleNames) -> list[str]:
    """``NAME_step_model`` with the estimator stage: channel by channel the estimates at t_k from the
    measurements ``q``, ``q_dot`` (hosmc.realism.estimate, as the loop's sense stage), then the model at the
    estimates and ``NAME_step`` on them."""
    N, R, NA, NU, L = nm.N, nm.R, nm.NA, nm.NU, nm.L
    return [f"int {N}_step_model({nm.signatures()[2]})", "{", f"    {R} qh[{NA}];", f"    {R} qdh[{NA}];",
            f"    {R} F_n[{NA}];", f"    {R} G_n[{NA} * {NU}];", "    int i;",
            f"    for (i = 0; i < {NA}; ++i) {{", "        qh[i] = q[i];", "        qdh[i] = q_dot[i];",
            f"        if (p->estimator[i][0] != {L}(0.0)) {{",
            f"            {N}_estimate(p->estimator[i], s->est[i], s->started == 0, q[i], q_dot[i], dt, &qh[i], "
            "&qdh[i]);", "        }", "    }", "    s->started = 1;",
            f"    {N}_model(p, t, qh, qdh, F_n, G_n);",
            f"    return {N}_step(p, s, t, dt, qh, qdh, q_d, q_d_dot, q_d_ddot, F_n, G_n, u_prev, u, info);",
            "}\n"]  # fmt: skip


def _harness(N: str, P: str, R: str, n: int, m: int, n_info: int, rows: int) -> str:
    """A stdin/stdout driver of ``NAME_step_model``: one sample per input line, the code, ``u`` and the
    ``rows`` x ``n_info`` info signals out in ``%a``."""
    k = 2 + 5 * n + m
    NA, NU = f"{P}_N_AXES", f"{P}_N_INPUTS"
    rc = NA if rows == n else str(rows)  # the rows of info as a C expression
    lines = [
        f"/* {N}_harness.c: reads one sample per line from stdin, writes the step's code, u ({m} numbers) and the",
        f"   info signals ({rows} x {n_info}{', channel by channel' if rows > 1 else ''}) as exact hexadecimal floats "
        "(%a) to stdout, one line",
        f"   per sample. Input columns (any strtod number): t dt q[{n}] q_dot[{n}] q_d[{n}] q_d_dot[{n}]",
        f"   q_d_ddot[{n}] u_prev[{m}] */",
        "#include <stdio.h>", "#include <stdlib.h>", f'#include "{N}.h"', "",
        "int main(int argc, char **argv)", "{",
        f"    {N}_params p;", f"    {N}_state s;", f"    {R} info[{rc} * {max(n_info, 1)}];",
        f"    {R} in[{k}];", f"    {R} u[{NU}];", "    char line[8192];", "    (void)argc;",
        f"    {N}_init(&p, &s);",
        "    while (fgets(line, sizeof line, stdin) != NULL) {",
        "        char *cur = line;", "        char *end;", "        int i;", "        int code;",
        f"        for (i = 0; i < {k}; ++i) {{", f"            in[i] = ({R})strtod(cur, &end);",
        "            if (end == cur) {", "                break;", "            }",
        "            cur = end;", "        }",
        "        if (i == 0) {", "            continue; /* blank line */", "        }",
        f"        if (i < {k}) {{",
        f'            fprintf(stderr, "%s: need {k} numbers per line, got %d\\n", argv[0], i);',
        "            return 2;", "        }",
        f"        code = {N}_step_model(&p, &s, in[0], in[1], in + 2, in + 2 + {n}, in + 2 + {2 * n}, "
        f"in + 2 + {3 * n}, in + 2 + {4 * n}, in + 2 + {5 * n}, u, info);",
        '        printf("%d", code);',
        f"        for (i = 0; i < {NU}; ++i) {{", '            printf(" %a", (double)u[i]);', "        }",
        f"        for (i = 0; i < {rc} * {P}_N_INFO; ++i) {{", '            printf(" %a", (double)info[i]);',
        "        }",
        '        printf("\\n");', "    }", "    return 0;", "}", "",
    ]  # fmt: skip
    return "\n".join(lines)

