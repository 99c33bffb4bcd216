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
import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._version import __version__
from ..controllers import ControllerParams
from ..controllers.base import trial_step
from ..controllers.supervisor import packed_names
from ..controllers.underactuated import is_underactuated
from ..linalg import SINGULAR_TOL, lu_factor, lu_solve, lu_solve_columns
from ..realism import Estimator
from ..validation import InputError
from ..vector_loop import channel_laws
from ..vector_plant import VectorPlant
from .common import CFLAGS, check_float_range, check_ident, kernel_arguments, kernel_fn, makefile, param_fields
from .translate import C_KEYWORDS, ExportError, OpCount, Translator, array2, real_literal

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
        "hosmc_version": __version__, "name": pm.names.N, "controller": cls.NAME, "label": cls.LABEL,
        "vector": {"n": int(plant.n), "m": int(plant.m), "form": plant.form, "labels": list(plant.labels),
                   "input_labels": list(plant.input_labels)},
        "params": list(packed_names(cls)),
        "options": {k: {str(a): float(b) for a, b in t.items()} for k, t in cls.OPTIONS.items()},
        "state_names": list(cls.STATE_NAMES), "info_names": list(cls.INFO_NAMES),
        "plant": {"name": plant.name, "params": [f for f, _ in pm.fields], "values": [v for _, v in pm.fields]},
        "estimator": None, "real": real, "cflags": list(CFLAGS), "step_codes": {k: STEP_CODES[k] for k in codes},
    }  # fmt: skip


def check_module_args(plant: VectorPlant, estimator: Estimator | None, real: str) -> None:
    """What every module of a plant with several axes refuses: another real type, an estimator."""
    if real not in ("double", "float"):
        raise ExportError(f"real type must be 'double' or 'float', got {real!r}")
    if estimator is not None and estimator.kind != "none":
        raise ExportError(
            f"plant '{plant.name}' has {plant.n} axes: the estimator stage is exported for plants with one only"
        )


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
    estimator : Estimator, optional
        Refused unless of kind ``"none"``: the estimator stage is exported for plants with one axis only.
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
        refuses, a parameter ``float`` cannot hold (``real="float"``), an estimator.
    """
    check_module_args(plant, estimator, real)
    try:
        laws = channel_laws(plant, ctrl)
    except InputError as err:  # laws the loop refuses, a plant an underactuated law does not fit (check_plant)
        raise ExportError(f"export of plant '{plant.name}': {err}") from None
    if is_underactuated(laws[0]):
        from .underactuated import generate_underactuated_sources

        return generate_underactuated_sources(laws[0], plant, name=name, real=real)
    n, m = int(plant.n), int(plant.m)
    cls = type(laws[0])
    if getattr(cls, "MULTIVARIABLE", False):
        raise ExportError(f"controller {cls.__name__} is a multivariable law (one law on the sliding vector): the C "
                          "export has per-channel and underactuated laws only")  # fmt: skip
    nm = ModuleNames.of(name or cls.NAME)
    N, P, R, L, NA, NU = nm.N, nm.P, nm.R, nm.L, nm.NA, nm.NU
    cvals = [param_fields(law) for law in laws]
    cnames = [f for f, _ in cvals[0]]
    check_fields([(f"controller {cls.__name__}", cnames),
                  (f"plant '{plant.name}'", [f.name for f in dataclasses.fields(plant.nominal)])])  # fmt: skip
    args = kernel_arguments(cls)
    unknown = [a for a in args if a not in _CHANNEL_ARGS]
    if unknown:
        raise ExportError(f"controller {cls.__name__}: kernel argument '{unknown[0]}' is not one of the loop's "
                          f"({', '.join(_CHANNEL_ARGS)})")  # fmt: skip
    tr = Translator(N, {nm.law: tuple(cnames), nm.plant: tuple(f.name for f in dataclasses.fields(plant.nominal))})
    tr.reserve(*(f"{N}_{s}" for s in OWN_NAMES))
    kernel = tr.function(kernel_fn(cls), ["params:" + nm.law, "arr", *["real"] * len(args), "arr"],
                         name=f"{N}_kernel")  # fmt: skip
    if kernel.returns not in ("real", "int", "bool"):
        raise ExportError(f"controller {cls.__name__}: its kernel must return the control u as one number")
    for law in dict.fromkeys(laws):  # each distinct parameter set once
        trial_step(cls, law)
    pm = translate_plant(tr, plant, nm)
    # the decoupling's solve (n x n: m == n), the Lagrangian model's own
    fac, sol = lu_functions(tr, nm, n)
    n_state = len(cls.STATE_NAMES)
    n_info = len(cls.INFO_NAMES)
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
    uses_u_prev = "u_prev" in args
    ops_step = _sum(_times(kernel.ops, n), fac.ops, sol.ops)
    if uses_u_prev:
        ops_step += OpCount(add=n * m, mul=n * m)
    ns1 = max(n_state, 1)
    codes = ("OK", "SINGULAR_INPUT_MAP")
    _, step_sig, _ = nm.signatures()

    # -- header ------------------------------------------------------------------------------------
    h = header_head(pm, cls, f"on each of the {n} axes of plant '{plant.name}', decoupled by its nominal model",
                    n_state, n_info, codes, real)  # fmt: skip
    h += ["typedef struct {", f"    {nm.law} law[{NA}]; /* channel i's law */", f"    {nm.plant} plant;",
          f"}} {nm.params};", ""]  # fmt: skip
    h += ["typedef struct {", f"    {R} x[{NA}][{ns1}]; /* per channel: {', '.join(cls.STATE_NAMES) or 'no state'} */",
          f"    {R} w_prev[{NA}]; /* the previous sample's virtual inputs w */",
          f"    {R} u_cmd[{NU}]; /* the previous sample's commanded inputs u */",
          f"    {R} G_prev[{NA} * {NU}]; /* the nominal input map the previous sample used (row-major) */",
          f"}} {N}_state;", ""]  # fmt: skip
    h += header_functions(nm, [
        "/* one sample at t = t_k with the model values given: each channel's law on its virtual input, then",
        f"   u = G_n^-1 w; returns {P}_OK, or {P}_SINGULAR_INPUT_MAP with u NaN. Advances s to t_k + dt, writes",
        f"   {P}_N_INFO signals per channel to info[i * {P}_N_INFO + j] (info may be NULL). u_prev: the inputs",
        "   the actuators applied over the previous sample (0 at the first). */",
    ])  # fmt: skip

    # -- source ------------------------------------------------------------------------------------
    kf = kernel_fn(cls)
    c = source_head(pm, tr, [
        f"/* {N}.c: {cls.LABEL} per channel on plant '{plant.name}', exported by hosmc {__version__}; the",
        f"   control law is translated from the Python kernel {kf.__module__}.{kf.__qualname__}, the model from",
        "   the plant's functions, the solves from hosmc.linalg; the glue follows",
        f"   hosmc.vector_loop.control_channels. Compile with {' '.join(CFLAGS)}:",
        "   bit-identical to hosmc in double. */",
    ])  # fmt: skip
    c.append(f"void {N}_reset({N}_state *s)\n{{\n    int i;")
    for i, s0 in enumerate(states0):
        c += [f"    s->x[{i}][{j}] = {real_literal(v, L)};" for j, v in enumerate(s0)]
        if n_state == 0:
            c.append(f"    s->x[{i}][0] = {L}(0.0);")
    c += [f"    for (i = 0; i < {NA}; ++i) {{", f"        s->w_prev[i] = {L}(0.0);", "    }",
          f"    for (i = 0; i < {NU}; ++i) {{", f"        s->u_cmd[i] = {L}(0.0);", "    }",
          f"    for (i = 0; i < {NA} * {NU}; ++i) {{", f"        s->G_prev[i] = {L}(0.0);", "    }", "}\n"]
    c.append(f"void {N}_init({nm.params} *p, {N}_state *s)\n{{")
    for i, (law, vals) in enumerate(zip(laws, cvals, strict=True)):
        c += [f"    p->law[{i}].{f} = {real_literal(v, L)}; /* {getattr(law, f)!r} */" for f, v in vals]
    c += [f"    p->plant.{f} = {real_literal(v, L)};" for f, v in pm.fields]
    c += [f"    {N}_reset(s);", "}\n"]
    c += model_code(pm)
    # the sample: hosmc.vector_loop.control_channels after its model call
    kargs = ", ".join(["&p->law[i]", "s->x[i]", *[_CHANNEL_ARGS[a] or f"{L}(0x1.0000000000000p+0)" for a in args],
                       f"info + i * {P}_N_INFO"])  # fmt: skip
    c += [f"int {N}_step({step_sig})", "{",
          f"    {R} scratch[{NA} * {max(n_info, 1)}];", f"    {R} w[{NA}];", f"    {R} A[{NA} * {NA}];",
          f"    {R} piv[{NA}];", "    int i;", "    int j;", "    int code;"]  # fmt: skip
    if uses_u_prev:
        c += [f"    {R} wp;", "    int limited = 0;"]
    used = {a for a in args if _CHANNEL_ARGS[a] is not None}
    c += [f"    (void){v};" for v, k in (("dt", "dt"), ("q", "x"), ("q_dot", "x_dot"), ("q_d", "x_d"),
                                         ("q_d_dot", "x_d_dot"), ("q_d_ddot", "x_d_ddot"), ("F_n", "F_n"),
                                         ("u_prev", "u_prev"), ("t", "t")) if k not in used]  # fmt: skip
    c += ["    if (info == 0) { /* no info wanted: a scratch array (only <math.h> is included: no NULL) */",
          "        info = scratch;", "    }"]  # fmt: skip
    if uses_u_prev:  # hosmc.decoupling.any_limited: did the limiter change an input at the previous sample?
        c += [f"    for (j = 0; j < {NU}; ++j) {{", "        if (u_prev[j] != s->u_cmd[j]) {",
              "            limited = 1;", "        }", "    }"]  # fmt: skip
    c += [f"    for (i = 0; i < {NA}; ++i) {{"]
    if uses_u_prev:  # hosmc.decoupling.previous_virtual: the previous control in channel i's coordinates
        c += ["        wp = s->w_prev[i]; /* nothing limited: the channel's own previous w, exactly */",
              "        if (limited) { /* (G_n u_prev)_i with the G_n of the previous sample */",
              f"            wp = {L}(0x0.0p+0);",
              f"            for (j = 0; j < {NU}; ++j) {{",
              f"                wp = wp + (s->G_prev[i * {NU} + j] * u_prev[j]);",
              "            }", "        }"]  # fmt: skip
    c += [f"        w[i] = {N}_kernel({kargs});", "    }",
          "    /* the decoupling u = G_n^-1 w (an LU solve, never an inverse) */",
          f"    for (i = 0; i < {NA}; ++i) {{", f"        for (j = 0; j < {NA}; ++j) {{",
          f"            A[i * {NA} + j] = G_n[i * {NU} + j];", "        }", "    }",
          f"    code = {P}_SINGULAR_INPUT_MAP;",
          f"    if ({N}_lu_factor(A, piv)) {{", f"        for (i = 0; i < {NA}; ++i) {{", "            u[i] = w[i];",
          "        }", f"        {N}_lu_solve(A, piv, u);", f"        code = {P}_OK;", "    } else {",
          f"        for (j = 0; j < {NU}; ++j) {{", "            u[j] = NAN;", "        }", "    }",
          "    /* what the next sample's previous control is made of */",
          f"    for (i = 0; i < {NA} * {NU}; ++i) {{", "        s->G_prev[i] = G_n[i];", "    }",
          f"    for (i = 0; i < {NA}; ++i) {{", "        s->w_prev[i] = w[i];", "    }",
          f"    for (j = 0; j < {NU}; ++j) {{", "        s->u_cmd[j] = u[j];", "    }",
          "    return code;", "}\n"]  # fmt: skip
    c += step_model_code(nm)

    manifest = {
        **base_manifest(pm, cls, real, codes),
        "values": [[v for _, v in vals] for vals in cvals],
        "initial_state": [[float(v) for v in s0] for s0 in states0], "step_args": args,
        "ops_step": ops_step.as_dict(), "ops_step_model": _sum(ops_step, pm.ops).as_dict(),
    }  # fmt: skip
    return module_files(pm, h, c, manifest, n), manifest, ops_step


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

