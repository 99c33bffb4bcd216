"""The exported C module of an underactuated law: one law on the whole state of a plant with m <= n inputs.

For an :class:`hosmc.controllers.underactuated.UnderactuatedLaw` on a :class:`hosmc.vector_plant.VectorPlant`
the module holds one sample of :func:`hosmc.underactuated_loop.control_underactuated`, in its order:

1. the nominal model ``F_n`` (n), ``G_n`` (n x m) at what the controller sees (``NAME_model``, the plant side
   of :mod:`hosmc.export.vector`, shared);
2. the law's ``ua_kernel`` translated (:mod:`hosmc.export.translate`: ``cp``, ``state``, ``q``, ``F_n``,
   ``u_prev``, ``u``, ``info`` 1-D arrays of their known lengths, ``R`` (n x 3) and ``G_n`` (n x m) 2-D), called
   with the law's parameters packed as the loop packs them (fields in order, then the error counter), its
   state, the reference rows ``R[i] = (q_d,i, q_d,i', q_d,i'')``, ``F_n``, ``G_n`` and the previous limited
   input ``u_prev``;
3. the loop's error rule: a ``raise`` in the kernel sets its error counter and leaves the step (C has no
   exceptions: the translated ``raise`` does what the loop sees of one), and then ``u`` and ``info`` are NaN
   and the step returns ``NAME_CONTROLLER_RAISED``.

The C API is that of the per-channel module (``docs/export_c.md``) with one law (``p->law``, one state
``s->x``) and one row of signals, ``info[N_INFO]``::

    int NAME_step(const NAME_params *p, NAME_state *s, t, dt, const q[N], const q_dot[N], const q_d[N],
                  const q_d_dot[N], const q_d_ddot[N], const F_n[N], const G_n[N * M], const u_prev[M],
                  u[M], info[N_INFO]);
"""

from __future__ import annotations

import dataclasses
import inspect
from typing import Any

import numpy as np

from .._version import __version__
from ..controllers.supervisor import Supervisor, laws_view_into, packed_names
from ..controllers.underactuated import UnderactuatedLaw, trial_ua_step, ua_kernel_function
from ..vector_plant import VectorPlant
from .common import CFLAGS, check_float_range, param_fields
from .translate import ExportError, OpCount, Translator, array1, array2, real_literal
from .vector import (
    OWN_NAMES,
    ModuleNames,
    _sum,
    base_manifest,
    check_fields,
    header_functions,
    header_head,
    model_code,
    module_files,
    source_head,
    step_model_code,
    translate_plant,
)  # fmt: skip

__all__ = ["generate_underactuated_sources"]

#: The arguments of an underactuated law's step (:data:`hosmc.controllers.underactuated.UA_STEP_SIG`).
_UA_ARGS = 12


def generate_underactuated_sources(
    law: UnderactuatedLaw, plant: VectorPlant, *, name: str | None = None, real: str = "double",
) -> tuple[dict[str, str], dict[str, Any], OpCount]:  # fmt: skip
    """The files of the C module of ``law`` on ``plant``, without writing them (the law fits the plant:
    :func:`hosmc.export.vector.generate_vector_sources` checked it as the loop does).

    Returns the files (name -> text), the manifest and the operations of one ``NAME_step``; raises
    :class:`ExportError` for a kernel or plant function outside the translatable subset (naming the file and
    the line) or a parameter ``float`` cannot hold (``real="float"``).
    """
    cls = type(law)
    n, m = int(plant.n), int(plant.m)
    nm = ModuleNames.of(name or cls.NAME)
    N, P, R, L, NA, NU = nm.N, nm.P, nm.R, nm.L, nm.NA, nm.NU
    composite = isinstance(law, Supervisor)
    n_packed = len(law.pack())
    if not composite and n_packed != len(dataclasses.fields(cls)):  # a law made of laws of another kind
        raise ExportError(f"controller {cls.__name__}: packs {n_packed} numbers for its "
                          f"{len(dataclasses.fields(cls))} fields (the laws it is made of); the C module holds one "
                          "number per field, so a law composed of laws other than a supervisor is not "
                          "exported")  # fmt: skip
    # a supervisor: one struct field per packed number, named by its layout (its own fields, then each law's)
    cvals = list(zip(packed_names(cls), law.pack().tolist(), strict=True)) if composite else param_fields(law)
    cnames = [f for f, _ in cvals]
    plnames = [f.name for f in dataclasses.fields(plant.nominal)]
    check_fields([(f"controller {cls.__name__}", cnames), (f"plant '{plant.name}'", plnames)])
    # a supervisor's step is its core on the q its laws see (the core's last argument, which the C writes)
    kf = cls.CORE if composite else ua_kernel_function(cls)
    if len(inspect.signature(kf).parameters) != _UA_ARGS + composite:
        raise ExportError(f"controller {cls.__name__}: its ua_kernel must take the {_UA_ARGS} arguments "
                          "(cp, state, t, dt, q, q_dot, R, F_n, G_n, u_prev, u, info)")  # fmt: skip
    n_p, n_state, n_info = len(cnames), len(cls.STATE_NAMES), len(cls.INFO_NAMES)
    ns1 = max(n_state, 1)  # the loop's state row of a stateless law: one entry, never read
    cp_name = next(iter(inspect.signature(kf).parameters))
    tr = Translator(N, {nm.law: tuple(cnames), nm.plant: tuple(plnames)})
    tr.reserve(*(f"{N}_{s}" for s in OWN_NAMES))
    # the arrays as the loop passes them: cp with its error counter, n-vectors of the controller's view,
    # the reference rows, the model, the inputs and the one row of signals; a raise sets the counter
    types = [array1(n_p + 1), array1(ns1), "real", "real", array1(n, True), array1(n, True), array2(n, 3, True),
             array1(n, True), array2(n, m, True), array1(m, True), array1(m), array1(n_info)]  # fmt: skip
    if composite:
        types.append(array1(n, True))
    kernel = tr.function(kf, types, name=f"{N}_kernel", on_raise=(cp_name, n_p))
    ops = kernel.ops
    if composite:
        view = tr.function(laws_view_into, [array1(n_p + 1), array1(n, True), array2(n, 3, True), array1(n)])
        ops = _sum(kernel.ops, view.ops)
    # after the translation (its errors name the file and the line): what registration refuses, on this
    # plant's sizes (an index outside the arrays would write over other memory in C)
    trial_ua_step(cls, law, n=n, m=m)
    pm = translate_plant(tr, plant, nm)
    s0 = np.asarray(law.initial_state(), dtype=np.float64)
    if real == "float":
        owner = f"controller {cls.__name__}"
        check_float_range(owner, cvals)
        check_float_range(owner, [(f"initial {s}", float(v)) for s, v in zip(cls.STATE_NAMES, s0, strict=True)])
        check_float_range(f"plant '{plant.name}'", pm.fields)
    codes = ("OK", "CONTROLLER_RAISED")
    _, step_sig, _ = nm.signatures()

    # -- header ------------------------------------------------------------------------------------
    h = header_head(pm, cls, f"on plant '{plant.name}' ({n} axes, {m} input{'s' if m > 1 else ''}), one law "
                    "on the whole state", n_state, n_info, codes, real)  # fmt: skip
    h += ["typedef struct {", f"    {nm.law} law; /* the law of the whole plant */", f"    {nm.plant} plant;",
          f"}} {nm.params};", ""]  # fmt: skip
    h += ["typedef struct {", f"    {R} x[{ns1}]; /* {', '.join(cls.STATE_NAMES) or 'no state'} */",
          f"}} {N}_state;", ""]  # fmt: skip
    h += header_functions(nm, [
        "/* one sample at t = t_k with the model values given: the law on the whole state; returns",
        f"   {P}_OK, or {P}_CONTROLLER_RAISED (the law's kernel raised) with u and info NaN. Advances s to",
        f"   t_k + dt, writes {P}_N_INFO signals to info (info may be NULL). u_prev: the inputs the actuators",
        "   applied over the previous sample (0 at the first). */",
    ])  # fmt: skip

    # -- source ------------------------------------------------------------------------------------
    c = source_head(pm, tr, [
        f"/* {N}.c: {cls.LABEL} on plant '{plant.name}', exported by hosmc {__version__}; the control law is",
        f"   translated from the Python kernel {kf.__module__}.{kf.__qualname__}, the model from the plant's",
        "   functions (and hosmc.linalg's solves); the glue follows",
        f"   hosmc.underactuated_loop.control_underactuated. Compile with {' '.join(CFLAGS)}:",
        "   bit-identical to hosmc in double. */",
    ])  # fmt: skip
    c.append(f"void {N}_reset({N}_state *s)\n{{")
    c += [f"    s->x[{j}] = {real_literal(v, L)};" for j, v in enumerate(s0)]
    if n_state == 0:
        c.append(f"    s->x[0] = {L}(0.0);")
    c.append("}\n")
    c.append(f"void {N}_init({nm.params} *p, {N}_state *s)\n{{")
    c += [f"    p->law.{f} = {real_literal(v, L)}; /* {getattr(law, f, v)!r} */" for f, v in cvals]
    c += [f"    p->plant.{f} = {real_literal(v, L)};" for f, v in pm.fields]
    c += [f"    {N}_reset(s);", "}\n"]
    c += model_code(pm)
    # the sample: hosmc.underactuated_loop.control_underactuated after its model call
    c += [f"int {N}_step({step_sig})", "{",
          f"    {R} scratch[{max(n_info, 1)}];",
          f"    {R} cp[{P}_N_PARAMS + 1]; /* the parameters as the loop packs them, then the error counter */",
          f"    {R} Rq[{NA} * 3]; /* the reference rows (q_d, q_d', q_d'') */",
          *([f"    {R} qw[{NA}]; /* the q the supervisor's laws see (wrapped angles) */"] if composite else []),
          "    int i;", "    int j;", "    int code;",
          "    if (info == 0) { /* no info wanted: a scratch array (only <math.h> is included: no NULL) */",
          "        info = scratch;", "    }"]  # fmt: skip
    c += [f"    cp[{k}] = p->law.{f};" for k, f in enumerate(cnames)]
    c += [f"    cp[{n_p}] = {L}(0x0.0p+0);",
          f"    for (i = 0; i < {NA}; ++i) {{", "        Rq[i * 3] = q_d[i];", "        Rq[i * 3 + 1] = q_d_dot[i];",
          "        Rq[i * 3 + 2] = q_d_ddot[i];", "    }",
          *([f"    {view.name}(cp, q, Rq, qw);",
             f"    {N}_kernel(cp, s->x, t, dt, q, q_dot, Rq, F_n, G_n, u_prev, u, info, qw);"] if composite else
            [f"    {N}_kernel(cp, s->x, t, dt, q, q_dot, Rq, F_n, G_n, u_prev, u, info);"]),
          f"    code = {P}_OK;",
          f"    if (cp[{n_p}] != {L}(0x0.0p+0)) {{ /* the law raised: its inputs and signals are undefined */",
          f"        code = {P}_CONTROLLER_RAISED;",
          f"        for (j = 0; j < {NU}; ++j) {{", "            u[j] = NAN;", "        }",
          f"        for (j = 0; j < {P}_N_INFO; ++j) {{", "            info[j] = NAN;", "        }", "    }",
          "    return code;", "}\n"]  # fmt: skip
    c += step_model_code(nm)

    manifest = {
        **base_manifest(pm, cls, real, codes), "underactuated": True,
        "values": [[v for _, v in cvals]], "initial_state": [[float(v) for v in s0]],
        "step_args": ["cp", "state", "t", "dt", "q", "q_dot", "R", "F_n", "G_n", "u_prev", "u", "info"],
        "ops_step": ops.as_dict(), "ops_step_model": _sum(ops, pm.ops).as_dict(),
    }  # fmt: skip
    return module_files(pm, h, c, manifest, 1), manifest, ops
