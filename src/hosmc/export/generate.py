"""The exported C module of one controller: header, source, test harness, Makefile fragment, manifest.

:func:`export_c` writes, for controller parameters ``ctrl`` (and optionally a plant's nominal model and
the estimator stage), the files ``NAME.h``, ``NAME.c``, ``NAME_harness.c``, ``NAME.mk`` and ``NAME.json``
into a directory. Every line of control law in ``NAME.c`` is translated from the Python kernel the
simulator runs (:mod:`hosmc.export.translate`); what is written here is only the glue of the simulator's
sample (estimator stage, nominal model at what the controller sees, then the kernel), the structs and the
initial values, which come from the parameter object itself.

The C API (``docs/export_c.md``)::

    void NAME_init(NAME_params *p, NAME_state *s);      exported parameters and the initial state
    void NAME_reset(NAME_state *s);                      initial state only
    NAME_real NAME_step(const NAME_params *p, NAME_state *s, t, dt, x, x_dot, x_d, x_d_dot, x_d_ddot,
                        F_n, G_n, [u_prev,] NAME_real *info);   the kernel, argument for argument
    NAME_real NAME_step_model(const NAME_params *p, NAME_state *s, t, dt, x, x_dot, x_d, x_d_dot,
                        x_d_ddot, [u_prev,] NAME_real *info);   with the plant's nominal model (--plant)

A plant with several degrees of freedom (:class:`hosmc.vector_plant.VectorPlant`) gets the module of
:mod:`hosmc.export.vector` instead, whose step takes and returns arrays, or, for an underactuated law, that of
:mod:`hosmc.export.underactuated`.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Sequence
from typing import Any

from .._version import __version__
from ..controllers import ControllerParams
from ..controllers.base import trial_step
from ..controllers.underactuated import is_underactuated
from ..plant import Plant
from ..realism import ESTIMATOR_STATE, Estimator, estimate
from ..vector_plant import VectorPlant
from .common import (
    CFLAGS,
    ExportResult,
    check_float_range,
    check_ident,
    kernel_arguments,
    kernel_fn,
    law_identity,
    makefile,
    param_fields,
    write_module,
)  # fmt: skip
from .translate import C_KEYWORDS, ExportError, OpCount, Translator, real_literal
from .vector import generate_vector_sources

__all__ = ["export_c", "ExportResult", "kernel_arguments", "CFLAGS", "generate_sources"]


def generate_sources(
    ctrl: ControllerParams | Sequence[ControllerParams], *, name: str | None = None,
    plant: Plant | VectorPlant | None = None, estimator: Estimator | None = None, real: str = "double",
) -> tuple[dict[str, str], dict[str, Any], OpCount]:  # fmt: skip
    """The file texts (by file name), the manifest and the step's operation count, without writing."""
    if isinstance(plant, VectorPlant):
        return generate_vector_sources(ctrl, plant, name=name, estimator=estimator, real=real)
    if is_underactuated(ctrl):
        raise ExportError(f"{ctrl.LABEL} ('{ctrl.NAME}') is a law for a plant with several axes: export it with its "
                          "plant (--plant NAME, or plant= a VectorPlant)")  # fmt: skip
    if not isinstance(ctrl, ControllerParams):
        raise ExportError(f"'ctrl' must be controller parameters, got {type(ctrl).__name__}")
    if real not in ("double", "float"):
        raise ExportError(f"real type must be 'double' or 'float', got {real!r}")
    est = Estimator() if estimator is None else estimator
    if est.kind != "none" and plant is None:
        raise ExportError("exporting the estimator stage needs the plant's nominal model (F_n, G_n at the estimates)")
    cls = type(ctrl)
    N = check_ident(name or cls.NAME)
    P = N.upper()
    cfields = param_fields(ctrl)
    args = kernel_arguments(cls)
    pstruct, plstruct = f"{N}_params", f"{N}_plant"
    plfields = param_fields(plant.nominal) if plant is not None else []
    for owner, fields in ((f"controller {cls.__name__}", cfields), (f"plant '{getattr(plant, 'name', '')}'", plfields)):
        for f, _ in fields:
            if f in C_KEYWORDS or (fields is cfields and f in ("plant", "estimator")):
                raise ExportError(f"{owner}: a parameter named '{f}' cannot be a C struct field; rename it")
    tr = Translator(N, {pstruct: tuple(f for f, _ in cfields), plstruct: tuple(f for f, _ in plfields)})
    kernel = tr.function(kernel_fn(cls), ["params:" + pstruct, "arr", *["real"] * len(args), "arr"],
                         name=f"{N}_kernel")  # fmt: skip
    if kernel.returns not in ("real", "int", "bool"):
        raise ExportError(f"controller {cls.__name__}: its kernel must return the control u as one number")
    # after the translation (its errors name the file and the line): what the loop would refuse too, an
    # index outside state or info (C would write over other memory), a raise on the trial sample
    trial_step(cls, ctrl)
    ops = OpCount()
    ops += kernel.ops
    if plant is not None:
        pt = ["real", "real", "real", "params:" + plstruct]
        fF = tr.function(plant.F, pt, name=f"{N}_F_n")
        fG = tr.function(plant.G, pt, name=f"{N}_G_n")
        for f in (fF, fG):
            if f.returns not in ("real", "int", "bool"):
                raise ExportError(f"plant '{plant.name}': {f.name} must return a number")
        ops_model = OpCount()
        ops_model += kernel.ops
        ops_model += fF.ops
        ops_model += fG.ops
        if est.kind != "none":
            fE = tr.function(estimate, ["carr", "arr", "bool", "real", "real", "real"], name=f"{N}_estimate")
            ops_model += fE.ops
    n_state = len(cls.STATE_NAMES)
    n_info = len(cls.INFO_NAMES)
    state0 = ctrl.initial_state()  # a float64 array of n_state entries: trial_step refused anything else
    if real == "float":
        check_float_range(f"controller {cls.__name__}", cfields)
        check_float_range(f"controller {cls.__name__}", [(f"initial {n}", float(v))
                                                          for n, v in zip(cls.STATE_NAMES, state0, strict=True)])
        check_float_range(f"plant '{getattr(plant, 'name', '')}'", plfields)
        if est.kind != "none":
            check_float_range("estimator", [("L", float(est.L))])
    R = f"{N}_real"
    L = f"{P}_R"
    step_args = ", ".join(f"{R} {a}" for a in args)
    model_args = [a for a in args if a not in ("F_n", "G_n")]
    missing = {"t", "dt", "x", "x_dot", "F_n", "G_n"} - set(args)
    if plant is not None and missing:
        raise ExportError(f"controller {cls.__name__}: kernel lacks {', '.join(sorted(missing))}; cannot add the model")
    float_default = f"#define {P}_USE_FLOAT 1\n" if real == "float" else ""

    # -- header ------------------------------------------------------------------------------------
    h: list[str] = [
        f"/* {N}.h: {cls.LABEL} ({cls.__module__}.{cls.__qualname__}) exported by hosmc {__version__}.",
        "   Generated from the Python kernel the simulator runs; do not edit (re-export instead). */",
        f"#ifndef {P}_H", f"#define {P}_H", "",
        float_default + f"#ifdef {P}_USE_FLOAT", f"typedef float {R};", "#else", f"typedef double {R};", "#endif", "",
        f"#define {P}_N_PARAMS {len(cfields)}", f"#define {P}_N_STATE {n_state}", f"#define {P}_N_INFO {n_info}",
    ]  # fmt: skip
    h += [f"#define {P}_STATE_{s} {i}" for i, s in enumerate(cls.STATE_NAMES)]
    h += [f"#define {P}_INFO_{s} {i}" for i, s in enumerate(cls.INFO_NAMES)]
    for opt, table in cls.OPTIONS.items():
        for label, num in table.items():
            h.append(f"#define {P}_{opt.upper()}_{str(label).upper()} {float(num)!r}  /* {opt} = {label!r} */")
    h.append("")
    if plant is not None:
        h += [f"/* the nominal parameters of plant '{plant.name}' (the controller's model F_n, G_n) */"]
        h += ["typedef struct {"] + [f"    {R} {f};" for f, _ in plfields] + [f"}} {plstruct};", ""]
    h += ["/* controller parameters, in the declaration order of the Python class (options as numbers) */"]
    h += ["typedef struct {"] + [f"    {R} {f};" for f, _ in cfields]
    if plant is not None:
        h.append(f"    {plstruct} plant;")
    if est.kind != "none":
        h.append(f"    {R} estimator[4]; /* kind, order, L, discretization (hosmc.realism.Estimator.pack) */")
    h += [f"}} {pstruct};", ""]
    h += ["typedef struct {", f"    {R} x[{max(n_state, 1)}]; /* {', '.join(cls.STATE_NAMES) or 'no state'} */"]
    if est.kind != "none":
        h += [
            f"    {R} est[{ESTIMATOR_STATE}]; /* the estimator's state */",
            "    int started; /* a sample was seen */",
        ]
    h += [f"}} {N}_state;", ""]
    h += [
        "/* the exported parameter values into p, the initial state into s */",
        f"void {N}_init({pstruct} *p, {N}_state *s);",
        "/* the initial state of the exported parameters into s */",
        f"void {N}_reset({N}_state *s);",
        f"/* one sample at t = t_k: returns u(t_k), advances s to t_k + dt, writes {N.upper()}_N_INFO signals to info",
        "   (info may be NULL); the arguments are those of the Python kernel */",
        f"{R} {N}_step(const {pstruct} *p, {N}_state *s, {step_args}, {R} *info);",
    ]
    if plant is not None:
        h.append("/* the same sample with F_n, G_n from the compiled-in nominal model at what the controller sees */")
        h.append(f"{R} {N}_step_model(const {pstruct} *p, {N}_state *s, "
                 f"{', '.join(f'{R} {a}' for a in model_args)}, {R} *info);")  # fmt: skip
    h += ["", f"#endif /* {P}_H */", ""]

    # -- source ------------------------------------------------------------------------------------
    c: list[str] = [
        f"/* {N}.c: {cls.LABEL} exported by hosmc {__version__}; every control-law line is translated from",
        f"   the Python kernel {kernel_fn(cls).__module__}.{kernel_fn(cls).__qualname__}. Compile with",
        f"   {' '.join(CFLAGS)}: bit-identical to hosmc in double. */",
        f'#include "{N}.h"', "#include <math.h>", "",
        f"#ifdef {P}_USE_FLOAT", f"#define {L}(v) ((float)(v))", f"#define {P}_M(fn) fn##f", f"#define {P}_POW powf",
        "#else", f"#define {L}(v) (v)", f"#define {P}_M(fn) fn", f"#define {P}_POW pow", "#endif", "",
    ]  # fmt: skip
    c.append(tr.emit_support())
    c.append(tr.emit_functions())
    c.append(f"void {N}_reset({N}_state *s)\n{{")
    c += [f"    s->x[{i}] = {real_literal(v, L)};" for i, v in enumerate(state0)]
    if n_state == 0:
        c.append(f"    s->x[0] = {L}(0.0);")
    if est.kind != "none":
        c += [f"    s->est[{i}] = {L}(0.0);" for i in range(ESTIMATOR_STATE)] + ["    s->started = 0;"]
    c.append("}\n")
    c.append(f"void {N}_init({pstruct} *p, {N}_state *s)\n{{")
    c += [f"    p->{f} = {real_literal(v, L)}; /* {getattr(ctrl, f)!r} */" for f, v in cfields]
    c += [f"    p->plant.{f} = {real_literal(v, L)};" for f, v in plfields]
    if est.kind != "none":
        c += [f"    p->estimator[{i}] = {real_literal(v, L)};" for i, v in enumerate(est.pack())]
    c += [f"    {N}_reset(s);", "}\n"]
    call = ", ".join(["p", "s->x", *args, "info"])
    c += [
        f"{R} {N}_step(const {pstruct} *p, {N}_state *s, {step_args}, {R} *info)", "{",
        f"    {R} scratch[{max(n_info, 1)}];",
        "    if (info == 0) { /* no info wanted: a scratch array (only <math.h> is included: no NULL) */",
        "        info = scratch;", "    }",
        f"    return {N}_kernel({call});", "}\n",
    ]  # fmt: skip
    if plant is not None:
        mcall = ", ".join(["p", "s", *[{"x": "xh", "x_dot": "xdh"}.get(a, a) for a in args], "info"])
        c += [f"{R} {N}_step_model(const {pstruct} *p, {N}_state *s, "
              f"{', '.join(f'{R} {a}' for a in model_args)}, {R} *info)", "{",
              f"    {R} xh = x;", f"    {R} xdh = x_dot;", f"    {R} F_n;", f"    {R} G_n;"]  # fmt: skip
        if est.kind != "none":
            # the simulator's estimator stage: the estimates at t_k, then the update (hosmc.realism.estimate)
            c += [f"    if (p->estimator[0] != {L}(0.0)) {{",
                  f"        {N}_estimate(p->estimator, s->est, s->started == 0, x, x_dot, dt, &xh, &xdh);",
                  "    }", "    s->started = 1;"]  # fmt: skip
        c += [f"    F_n = {fF.name}(t, xh, xdh, &p->plant);", f"    G_n = {fG.name}(t, xh, xdh, &p->plant);",
              f"    return {N}_step({mcall});", "}\n"]  # fmt: skip
    src = "\n".join(c)

    # -- harness -----------------------------------------------------------------------------------
    harness = _harness(N, P, R, args, model_args if plant is not None else None, n_info)
    mk = makefile(N, P)
    manifest = {
        "hosmc_version": __version__, "name": N, "controller": cls.NAME, "law": law_identity(cls), "label": cls.LABEL,
        "params": [f for f, _ in cfields], "values": [v for _, v in cfields],
        "options": {k: {str(a): float(b) for a, b in t.items()} for k, t in cls.OPTIONS.items()},
        "state_names": list(cls.STATE_NAMES), "info_names": list(cls.INFO_NAMES),
        "initial_state": [float(v) for v in state0], "step_args": args,
        "plant": None if plant is None else {"name": plant.name, "params": [f for f, _ in plfields],
                                              "values": [v for _, v in plfields]},
        "estimator": None if est.kind == "none" else dataclasses.asdict(est),
        "estimator_state": ESTIMATOR_STATE, "real": real, "cflags": list(CFLAGS),
        "ops_step": kernel.ops.as_dict(), "ops_step_model": ops_model.as_dict() if plant is not None else None,
    }  # fmt: skip
    files = {f"{N}.h": "\n".join(h), f"{N}.c": src, f"{N}_harness.c": harness, f"{N}.mk": mk,
             f"{N}.json": json.dumps(manifest, indent=2) + "\n"}  # fmt: skip
    return files, manifest, ops


def _harness(N: str, P: str, R: str, args: list[str], model_args: list[str] | None, n_info: int) -> str:
    """A stdin/stdout driver: one sample per input line, ``u`` and the info signals out in ``%a``."""
    k = len(args)
    lines = [
        f"/* {N}_harness.c: reads one sample per line from stdin, writes u and the info signals as exact",
        "   hexadecimal floats (%a) to stdout, one line per sample. Input columns (any strtod number):",
        f"     {' '.join(args)}"
        + (f"\n   or, with the argument 'model', the nominal model compiled in:\n     {' '.join(model_args)}"
           if model_args is not None else "") + " */",  # fmt: skip
        "#include <stdio.h>", "#include <stdlib.h>", "#include <string.h>", f'#include "{N}.h"', "",
        "int main(int argc, char **argv)", "{",
        f"    {N}_params p;", f"    {N}_state s;", f"    {R} info[{max(n_info, 1)}];", f"    double in[{k}];",
        "    char line[4096];", "    int model = argc > 1 && strcmp(argv[1], \"model\") == 0;",
        f"    int need = model ? {len(model_args) if model_args is not None else k} : {k};",
        f"    {N}_init(&p, &s);",
        "    while (fgets(line, sizeof line, stdin) != NULL) {",
        "        char *cur = line;", "        char *end;", "        int i;", f"        {R} u;", "        int j;",
        "        for (i = 0; i < need; ++i) {", "            in[i] = strtod(cur, &end);",
        "            if (end == cur) {", "                break;", "            }",
        "            cur = end;", "        }",
        "        if (i == 0) {", "            continue; /* blank line */", "        }",
        "        if (i < need) {",
        '            fprintf(stderr, "%s: need %d numbers per line, got %d\\n", argv[0], need, i);',
        "            return 2;", "        }",
    ]  # fmt: skip
    call = ", ".join(f"({R})in[{i}]" for i in range(k))
    if model_args is not None:
        mcall = ", ".join(f"({R})in[{i}]" for i in range(len(model_args)))
        lines += ["        if (model) {", f"            u = {N}_step_model(&p, &s, {mcall}, info);",
                  "        } else {", f"            u = {N}_step(&p, &s, {call}, info);", "        }"]  # fmt: skip
    else:
        lines += ["        if (model) {", '            fprintf(stderr, "exported without a plant model\\n");',
                  "            return 2;", "        }", f"        u = {N}_step(&p, &s, {call}, info);"]  # fmt: skip
    lines += [
        '        printf("%a", (double)u);',
        f"        for (j = 0; j < {n_info}; ++j) {{", '            printf(" %a", (double)info[j]);', "        }",
        '        printf("\\n");', "    }", "    return 0;", "}", "",
    ]  # fmt: skip
    return "\n".join(lines)


def export_c(
    ctrl: ControllerParams | Sequence[ControllerParams], out: str | os.PathLike[str], *, name: str | None = None,
    plant: Plant | VectorPlant | None = None, estimator: Estimator | None = None, real: str = "double",
) -> ExportResult:  # fmt: skip
    """Write the C99 module of controller ``ctrl`` into directory ``out`` (created; files replaced).

    Parameters
    ----------
    ctrl : ControllerParams or sequence of ControllerParams
        The controller parameters; their values become ``NAME_init``'s and the initial state ``NAME_reset``'s.
        With a vector plant: one law for every channel, or ``n`` laws of one class (one per channel, as
        :func:`hosmc.simulate` takes them).
    out : path
        Output directory.
    name : str, optional
        Module name and prefix of every C identifier (default: the controller's ``NAME``).
    plant : Plant or VectorPlant, optional
        Compile the plant's nominal model in (``NAME_step_model``). A :class:`~hosmc.vector_plant.VectorPlant`
        gives the module of :mod:`hosmc.export.vector`: per-channel laws and the nominal decoupling.
    estimator : Estimator, optional
        Compile the estimator stage in (output feedback); needs ``plant``.
    real : {"double", "float"}
        The default real type of the module (``-DNAME_USE_FLOAT`` selects float in any case).

    Returns
    -------
    ExportResult
    """
    files, manifest, ops = generate_sources(ctrl, name=name, plant=plant, estimator=estimator, real=real)
    return write_module(files, out, manifest, ops.as_dict())
