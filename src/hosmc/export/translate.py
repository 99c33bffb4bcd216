"""Translation of the restricted Python subset of hosmc's kernels to C99, via their syntax tree.

The kernels the simulator compiles with numba (controller steps, the helpers they call, plant functions,
the estimator stage) are plain Python over floats, integers and float64 arrays. :class:`Translator`
turns such a function, and every function it calls (looked up in the caller's module globals, numba
dispatchers unwrapped to their Python source), into C functions over a real type ``R`` that is
``double`` or ``float``.

Rules that keep the C bit-identical to the compiled Python in ``double``:

* every operation is emitted fully parenthesised in the order of the syntax tree (left to right, as
  Python and numba evaluate it); the C must be compiled without contraction (``-ffp-contract=off``) or
  fast-math;
* ``x ** n`` with an integer literal ``n`` is the product sequence numba unrolls (binary powering:
  ``x**2 = x*x``, ``x**3 = x*(x*x)``), any other power is ``pow``;
* ``abs``, ``math.sqrt`` and the other ``math`` functions map to their ``<math.h>`` namesakes, which
  numba calls too (LLVM intrinsics lowered to the same instructions or libm);
* every constant is written as a hexadecimal float literal (exact).

Anything outside the subset raises :class:`ExportError` naming the construct, the file and the line.
"""

from __future__ import annotations

import ast
import inspect
import math
import textwrap
import types
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..validation import InputError

__all__ = ["ExportError", "Translator", "CType", "OpCount", "array1", "array2", "real_literal"]


class ExportError(InputError):
    """A kernel uses a construct the C translator does not support (or the export is misconfigured)."""


#: Passes of the local type inference before it gives up with an error (None: one per local, plus one).
MAX_TYPE_PASSES: int | None = None

# -- types ---------------------------------------------------------------------------------------------
# "real", "int", "bool", "arr" (R *), "carr" (const R *), "params:<struct>" (const struct *), and tuples
# of reals as return types only. A 1-D array of a known length is "arr1:<n>" ("carr1:<n>" read-only): its
# shape[0] is a constant and a constant index is checked against it. A 2-D array of a known shape is
# "arr2:<rows>:<cols>" ("carr2:..." read-only; R *, row-major): its entry out[i, j] is element i * cols + j,
# and its shape is a constant. A column ``a[:, j]`` of a 2-D array is "arrs:<rows>:<cols>" ("carrs:..."): the
# pointer ``a + j`` whose entry i is element ``i * cols`` (the strided view NumPy gives, writes included).
CType = str


def array1(length: int, const: bool = False) -> CType:
    """The type of a 1-D float64 array of ``length`` entries (``R *``; ``const R *`` when ``const``)."""
    return f"{'c' if const else ''}arr1:{int(length)}"


def array2(rows: int, cols: int, const: bool = False) -> CType:
    """The type of a 2-D float64 array of shape ``(rows, cols)``, C-contiguous (``R *``, row-major; ``const R *``
    when ``const``)."""
    return f"{'c' if const else ''}arr2:{int(rows)}:{int(cols)}"


def _shape1(t: CType) -> int | None:
    """The length of a 1-D array type of a known length (a column of a 2-D array too), None for any other type."""
    return int(t.split(":")[1]) if t.startswith(("arr1:", "carr1:", "arrs:", "carrs:")) else None


def _stride(t: CType) -> int:
    """The distance in entries between consecutive entries of a 1-D array type: the row length of a column
    of a 2-D array, else 1."""
    return int(t.split(":")[2]) if t.startswith(("arrs:", "carrs:")) else 1


def _shape2(t: CType) -> tuple[int, int] | None:
    """``(rows, cols)`` of a 2-D array type, None for any other type."""
    if not t.startswith(("arr2:", "carr2:")):
        return None
    _, r, c = t.split(":")
    return int(r), int(c)


def _is_array1(t: CType) -> bool:
    return t in ("arr", "carr") or _shape1(t) is not None


def _mutable(t: CType) -> bool:
    """Whether an array type may be written (``R *``, not ``const R *``)."""
    return t == "arr" or t.startswith(("arr1:", "arr2:", "arrs:"))

#: The keywords of C99.
C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int long "
    "register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while "
    "_Bool _Complex _Imaginary".split()
)
#: C keywords and <math.h> names a Python local must not take (such a local is renamed with a trailing _).
_RESERVED = C_KEYWORDS | frozenset(
    "sin cos tan asin acos atan atan2 sinh cosh tanh exp log log10 log2 sqrt pow fabs "
    "floor ceil fmod hypot cbrt y0 y1 yn j0 j1 jn gamma main errno".split()
)

#: ``math.<name>`` -> (C double name, arity). The float variant appends ``f`` (``sqrtf``).
MATH_FUNCS = {
    "sqrt": 1, "sin": 1, "cos": 1, "tan": 1, "asin": 1, "acos": 1, "atan": 1, "atan2": 2, "sinh": 1,
    "cosh": 1, "tanh": 1, "exp": 1, "log": 1, "log10": 1, "log2": 1, "floor": 1, "ceil": 1, "fabs": 1,
    "pow": 2, "hypot": 2, "cbrt": 1, "expm1": 1, "log1p": 1, "copysign": 2,
}  # fmt: skip
#: ``np.<name>`` of one number -> its <math.h> name: the NumPy functions whose numba implementation for a float64
#: is the ``math`` function's (numba.np.npyfuncs.np_real_<name>_impl calls mathimpl's); NumPy on arrays is refused.
NUMPY_SCALAR_FUNCS = {"sin": "sin", "cos": "cos", "tan": "tan", "exp": "exp", "log": "log", "sqrt": "sqrt",
                      "tanh": "tanh"}  # fmt: skip
MATH_CONSTS = {"pi": math.pi, "e": math.e, "tau": math.tau, "inf": math.inf, "nan": math.nan}
#: ``math.<name>`` tests of a real -> their C99 <math.h> macro (an int, 0 or 1, for either real type).
MATH_PREDICATES = {"isfinite": "isfinite", "isnan": "isnan", "isinf": "isinf"}


def real_literal(v: float, macro: str) -> str:
    """Exact C literal of the double ``v`` (hexadecimal, C99), wrapped in the real-type macro ``macro``."""
    v = float(v)
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "INFINITY" if v > 0 else "(-INFINITY)"
    h = v.hex()
    return f"{macro}({h})" if not h.startswith("-") else f"(-{macro}({h[1:]}))"


@dataclass
class OpCount:
    """Floating-point operations of one call, counted on the translated syntax tree (static, every branch
    counted once, loops counted once per iteration when their bounds are constants, else once)."""

    add: int = 0  # + and -
    mul: int = 0
    div: int = 0
    calls: int = 0  # math functions and pow
    compare: int = 0

    def __iadd__(self, other: OpCount) -> OpCount:
        for k in ("add", "mul", "div", "calls", "compare"):
            setattr(self, k, getattr(self, k) + getattr(other, k))
        return self

    def as_dict(self) -> dict[str, int]:
        return {"add_sub": self.add, "mul": self.mul, "div": self.div, "calls": self.calls, "compare": self.compare}


@dataclass
class CFunction:
    """One emitted C function."""

    name: str
    code: str
    ops: OpCount
    returns: CType
    n_out: int = 0  # outputs of a tuple-valued function (pointers after its arguments)


@dataclass
class _Scope:
    fn: Callable[..., Any]
    where: str  # "file" for messages
    line0: int
    globals: dict[str, Any]
    args: dict[str, CType]
    consts: dict[str, Any]  # arguments bound to Python constants (literals at the call site)
    locals: dict[str, CType] = field(default_factory=dict)
    returns: CType | None = None
    n_out: int = 0  # > 0: returns a tuple through out-pointers
    ops: OpCount = field(default_factory=OpCount)
    values: dict[str, Any] = field(default_factory=dict)  # locals whose value is known when translating
    tmp: int = 0
    loop_depth: int = 0
    on_raise: tuple[str, int] | None = None  # a raise sets entry [1] of array argument [0] to 1 and returns
    # a name bound to a parameter view: the C local of that binding (one per view type) and its type; a
    # name rebound to another view type in another branch is another C local, as numba types each version
    aliases: dict[str, tuple[str, CType]] = field(default_factory=dict)


#: Where a ``raise`` returns from its function; replaced by the return statement of the function's type.
_RAISE_RETURN = "@raise-return@"


def _unwrap(obj: Any) -> Any:
    """The Python function behind a numba dispatcher (or ``obj`` itself)."""
    py = getattr(obj, "py_func", None)
    return py if callable(py) else obj


class Translator:
    """Collects the C functions reachable from one or more entry functions.

    Parameters
    ----------
    prefix : str
        Prefix of every emitted name (the module name), e.g. ``"apid_tosmc"``.
    struct_fields : dict
        For each parameter struct type name (``"apid_tosmc_params"``), the field names a kernel may read
        as ``p.name``.
    """

    def __init__(self, prefix: str, struct_fields: dict[str, tuple[str, ...]]) -> None:
        self.prefix = prefix
        self.R = f"{prefix}_real"
        self.lit = f"{prefix.upper()}_R"
        self.struct_fields = struct_fields
        self.functions: dict[tuple[Any, ...], CFunction] = {}
        self.order: list[tuple[Any, ...]] = []
        self.tables: dict[int, tuple[str, np.ndarray]] = {}
        self.powi: set[int] = set()
        self.pow_half = False
        self.powi_runtime = False
        self.views: dict[type, str] = {}  # namedtuples of numbers (a law's parameter view) -> their C struct
        # the module's public functions and helpers: a translated function never takes their names
        public = ("init", "reset", "step", "step_model", "kernel", "F_n", "G_n", "estimate")
        self._names: set[str] = {f"{prefix}_{n}" for n in public}
        self._in_progress: set[tuple[Any, ...]] = set()

    # -- entry points --------------------------------------------------------------------------------
    def reserve(self, *names: str) -> None:
        """Keep the C names ``names`` (the module's own functions) from any translated function."""
        self._names.update(names)

    def function(self, fn: Callable[..., Any], arg_types: list[CType], consts: dict[str, Any] | None = None,
                 name: str | None = None, on_raise: tuple[str, int] | None = None) -> CFunction:  # fmt: skip
        """Translate ``fn`` specialised to ``arg_types`` (and constant arguments ``consts``); cached.

        ``on_raise = (arg, k)``: a ``raise`` statement in ``fn`` itself (not in the functions it calls) sets
        ``arg[k] = 1`` and returns (0 of its return type) - the error counter of a law's step, which the loop
        leaves up when the step raises; without it, a ``raise`` is refused."""
        fn = _unwrap(fn)
        consts = consts or {}
        key = (fn, tuple(arg_types), tuple(sorted((k, repr(v)) for k, v in consts.items())), on_raise)
        if key in self.functions:
            return self.functions[key]
        if key in self._in_progress:
            raise self._error_at(fn, None, "recursion", "a recursive call")
        self._in_progress.add(key)
        try:
            cf = self._translate(fn, arg_types, consts, name, on_raise)
        finally:
            self._in_progress.discard(key)
        self.functions[key] = cf
        self.order.append(key)
        return cf

    def emit_support(self) -> str:
        """Static tables and integer-power helpers used by the translated functions."""
        out = []
        for cls, name in self.views.items():
            out.append("typedef struct {\n" + "".join(f"    {self.R} {f};\n" for f in cls._fields)
                       + f"}} {name}; /* the fields of {cls.__qualname__} */")  # fmt: skip
        for name, arr in self.tables.values():
            vals = ", ".join(real_literal(v, self.lit) for v in arr)
            out.append(f"static const {self.R} {name}[{len(arr)}] = {{{vals}}};")
        for n in sorted(self.powi):
            out.append(self._powi_code(n))
        if self.powi_runtime:
            P, R = self.prefix.upper(), self.R
            out.append(
                f"/* a ** n for an integer n known at run time, by numba's loop (binary powering from r = 1) */\n"
                f"static {R} {self.prefix}_powi_rt({R} a, long b)\n{{\n"
                f"    {R} r = {self.lit}(1.0);\n    long e = b < 0 ? -b : b;\n"
                f"    if (e > 65536L) {{\n        return {P}_POW(a, ({R})b);\n    }}\n"
                f"    while (e != 0) {{\n        if (e & 1L) {{\n            r = r * a;\n        }}\n"
                f"        e >>= 1;\n        a = a * a;\n    }}\n"
                f"    return b < 0 ? {self.lit}(1.0) / r : r;\n}}"
            )
        if self.pow_half:
            P = self.prefix.upper()
            out.append(
                f"/* pow(v, 0.5) as LLVM simplifies it: sqrt, +0 for -0, +inf for -inf */\n"
                f"static {self.R} {self.prefix}_pow_half({self.R} v)\n{{\n"
                f"    return (v == -INFINITY) ? INFINITY : {P}_M(fabs)({P}_M(sqrt)(v));\n}}"
            )
        return "\n".join(out) + ("\n" if out else "")

    def emit_functions(self) -> str:
        return "\n".join(self.functions[k].code for k in self.order)

    # -- helpers -------------------------------------------------------------------------------------
    def _powi_code(self, n: int) -> str:
        """``v ** n`` as numba unrolls it: binary powering from ``res = 1`` (the first ``1 * v`` is exact)."""
        body = []
        exp = abs(n)
        body.append(f"    {self.R} b = v;")
        body.append(f"    {self.R} r = {self.lit}(1.0);")
        first = True
        while exp:
            if exp & 1:
                if first:
                    body.append("    r = b;")
                    first = False
                else:
                    body.append("    r = (r * b);")
            exp >>= 1
            if exp:
                body.append("    b = (b * b);")
        if n < 0:
            body.append(f"    r = ({self.lit}(1.0) / r);")
        body.append("    return r;")
        name = f"{self.prefix}_powi_{'m' if n < 0 else ''}{abs(n)}"
        return f"static {self.R} {name}({self.R} v)\n{{\n" + "\n".join(body) + "\n}"

    def _error_at(self, fn: Any, node: ast.AST | None, construct: str, what: str) -> ExportError:
        try:
            file = inspect.getsourcefile(fn) or "<unknown>"
            _, line0 = inspect.getsourcelines(fn)
        except (TypeError, OSError):
            file, line0 = "<unknown>", 1
        line = line0 + (getattr(node, "lineno", 1) - 1) if node is not None else line0
        return ExportError(f"{file}:{line}: cannot translate to C: {what} ({construct}) in {fn.__qualname__}")

    def _cname(self, base: str) -> str:
        # "pow..." helpers are the translator's own (NAME_powi_2, NAME_pow_half): a kernel's function so named
        # gets another prefix
        stem = base.lstrip("_")
        name = f"{self.prefix}_fn_{stem}" if stem.startswith("pow") else f"{self.prefix}_{stem}"
        out, i = name, 2
        while out in self._names:
            out, i = f"{name}_{i}", i + 1
        self._names.add(out)
        return out

    def _ctype(self, t: CType) -> str:
        if t == "real":
            return self.R
        if t in ("int",):
            return "long"
        if t == "bool":
            return "int"
        if _is_array1(t) or _shape2(t) is not None:
            return f"{self.R} *" if _mutable(t) else f"const {self.R} *"
        if t.startswith("params:"):
            return f"const {t[7:]} *"
        if t.startswith("view:"):
            return t[5:]
        raise AssertionError(t)

    # -- the function ---------------------------------------------------------------------------------
    def _translate(self, fn: Callable[..., Any], arg_types: list[CType], consts: dict[str, Any],
                   name: str | None, on_raise: tuple[str, int] | None = None) -> CFunction:  # fmt: skip
        if not isinstance(fn, types.FunctionType):
            raise ExportError(f"cannot translate {fn!r} to C: not a Python function")
        # a function generated from source text (a law's packed step) carries that text: inspect would read
        # the lines of the file it is attributed to instead
        src = getattr(fn, "__hosmc_source__", None)
        try:
            src = textwrap.dedent(src if src is not None else inspect.getsource(fn))
        except (OSError, TypeError):
            raise ExportError(f"cannot translate {fn.__qualname__} to C: its source is not available") from None
        tree = ast.parse(src)
        fdef = tree.body[0]
        if not isinstance(fdef, ast.FunctionDef):
            raise self._error_at(fn, fdef, type(fdef).__name__, "not a function definition")
        if fdef.name != fn.__name__:  # generated code attributed to a file: those lines are not its source
            raise ExportError(f"cannot translate {fn.__qualname__} to C: its source is not available")
        a = fdef.args
        if a.vararg or a.kwarg or a.kwonlyargs or a.posonlyargs or a.defaults:
            raise self._error_at(fn, fdef, "arguments", "only plain positional arguments without defaults")
        names = [x.arg for x in a.args]
        if len(names) != len(arg_types):
            raise self._error_at(fn, fdef, "call", f"{len(arg_types)} arguments given, {len(names)} expected")
        if fn.__closure__:
            raise self._error_at(fn, fdef, "closure", "a function reading variables of an enclosing function")
        file = inspect.getsourcefile(fn) or "<unknown>"
        _, line0 = inspect.getsourcelines(fn)
        argmap = dict(zip(names, arg_types, strict=True))
        if on_raise is not None and not _mutable(argmap.get(on_raise[0], "")):
            raise ExportError(f"{fn.__qualname__}: the error flag of a raise, '{on_raise[0]}', is not a mutable array")
        # a fixed point over the local variables' types: a variable first bound to an int and later to
        # a real is a real from its first assignment on, so translate again until no type changes
        known: dict[str, CType] = {}
        # a pass that does not settle widens at least one local, so one pass per local (and a last to
        # confirm) always suffices for code in the subset; past that, the types are never guessed
        n_locals = len({n.id for n in ast.walk(fdef) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)})
        for _ in range(n_locals + 2 if MAX_TYPE_PASSES is None else MAX_TYPE_PASSES):
            sc = _Scope(fn, file, line0, fn.__globals__, argmap, consts, dict(known), on_raise=on_raise)
            body = self._block(sc, fdef.body, 1)
            if sc.locals == known:
                break
            known = dict(sc.locals)
        else:
            changed = sorted(n for n in sc.locals if known.get(n) != sc.locals[n])
            raise self._error_at(
                fn, fdef, "types", f"the types of the locals {', '.join(changed)} do not settle; give each one type"
            )
        ret = sc.returns or "void"
        if any(_RAISE_RETURN in ln for ln in body):
            if sc.n_out:
                raise self._error_at(fn, fdef, "Raise", "a raise in a function returning a tuple")
            raised = {"void": "return;", "real": f"return {self.lit}(0x0.0p+0);", "int": "return 0L;",
                      "bool": "return 0;"}[ret]  # fmt: skip
            body = [ln.replace(_RAISE_RETURN, raised) for ln in body]
        cname = name or self._cname(fn.__name__)
        params = []
        for n, t in argmap.items():
            if n in consts:
                continue
            ct = self._ctype(t)
            params.append(f"{ct}{'' if ct.endswith('*') else ' '}{self._var(n)}")
        if sc.n_out:
            params += [f"{self.R} *out_{i}" for i in range(sc.n_out)]
            cret = "void"
        else:
            cret = "void" if ret == "void" else self._ctype(ret)
        decl_lines = [f"    {self._ctype(t)} {self._var(n)};" for n, t in sc.locals.items() if n not in argmap]
        sig = ", ".join(params) if params else "void"
        # arguments and locals the folded code may no longer read (a constant propagated in their place)
        unused = [f"    (void){self._var(n)};" for n in argmap if n not in consts and not _uses(fdef, n)]
        unused += [f"    (void){self._var(n)};" for n in sc.locals if n not in argmap]
        code = (
            f"/* translated from {fn.__module__}.{fn.__qualname__} ({_short(file)}:{line0}) */\n"
            f"static {cret} {cname}({sig})\n{{\n" + "\n".join(decl_lines + unused + body) + "\n}\n"
        )
        return CFunction(cname, code, sc.ops, "tuple" if sc.n_out else ret, sc.n_out)

    @staticmethod
    def _var(n: str) -> str:
        return f"{n}_" if n in _RESERVED else n

    # -- statements -----------------------------------------------------------------------------------
    def _block(self, sc: _Scope, stmts: list[ast.stmt], depth: int) -> list[str]:
        out: list[str] = []
        for st in stmts:
            ends = self._always_returns(sc, st)  # judged before the statement, as _stmt folds its test
            out += self._stmt(sc, st, depth)
            if ends:
                break  # the rest cannot run (numba's compiler drops it too): no dead code, no counted ops
        return out

    def _always_returns(self, sc: _Scope, st: ast.stmt) -> bool:
        """Whether ``st`` returns on every path: a ``return``, or an ``if`` whose test the constants fix and
        whose branch taken is a single statement that always returns."""
        if isinstance(st, ast.Return | ast.Raise):
            return True
        if isinstance(st, ast.If):
            known = self._const(sc, st.test)
            if known is not _NC:
                body = st.body if known else st.orelse
                return len(body) == 1 and self._always_returns(sc, body[0])
        return False

    def _stmt(self, sc: _Scope, st: ast.stmt, depth: int) -> list[str]:
        ind = "    " * depth
        if isinstance(st, ast.Expr):
            if isinstance(st.value, ast.Constant) and isinstance(st.value.value, str):
                return []  # docstring
            if isinstance(st.value, ast.Call):
                code, t = self._call(sc, st.value, statement=True)
                return [f"{ind}{code};"]
            raise self._error_at(sc.fn, st, "expression statement", "an expression whose value is unused")
        if isinstance(st, ast.Pass):
            return []
        if isinstance(st, ast.Assign):
            if len(st.targets) != 1:
                raise self._error_at(sc.fn, st, "chained assignment", "a = b = ...")
            return self._assign(sc, st.targets[0], st.value, st, ind)
        if isinstance(st, ast.AnnAssign) and st.value is not None:
            return self._assign(sc, st.target, st.value, st, ind)
        if isinstance(st, ast.AugAssign):
            opname = type(st.op).__name__
            binop = ast.BinOp(left=_load(st.target), op=st.op, right=st.value)
            ast.copy_location(binop, st)
            if not isinstance(st.op, (ast.Add, ast.Sub, ast.Mult, ast.Div)):
                raise self._error_at(sc.fn, st, f"augmented assignment {opname}", "only +=, -=, *=, /=")
            return self._assign(sc, st.target, binop, st, ind)
        if isinstance(st, ast.If):
            known = self._const(sc, st.test)
            if known is not _NC:
                # a condition fixed by constants: only the branch taken exists (as after numba's inlining)
                return self._block(sc, st.body if known else st.orelse, depth)
            cond, _ = self._expr(sc, st.test)
            before = dict(sc.values)
            views = dict(sc.aliases)
            out = [f"{ind}if ({_strip(cond)}) {{"] + self._block(sc, st.body, depth + 1)
            sc.values = dict(before)
            sc.aliases = dict(views)
            if st.orelse:
                out += [f"{ind}}} else {{"] + self._block(sc, st.orelse, depth + 1)
            gone = _assigned(st)
            sc.values = {k: v for k, v in before.items() if k not in gone}
            # a view bound in a branch is not known after it (its binding depends on the branch taken)
            sc.aliases = {k: v for k, v in views.items() if k not in gone}
            return out + [f"{ind}}}"]
        if isinstance(st, ast.For):
            return self._for(sc, st, depth)
        if isinstance(st, ast.Return):
            return self._return(sc, st, ind)
        if isinstance(st, ast.Raise):
            return self._raise(sc, st, ind)
        raise self._error_at(sc.fn, st, type(st).__name__, "a statement outside the supported subset")

    def _for(self, sc: _Scope, st: ast.For, depth: int) -> list[str]:
        ind = "    " * depth
        it = st.iter
        is_range = isinstance(it, ast.Call) and isinstance(it.func, ast.Name) and it.func.id == "range"
        if not (isinstance(st.target, ast.Name) and is_range and not st.orelse and not it.keywords
                and 1 <= len(it.args) <= 3):  # fmt: skip
            raise self._error_at(sc.fn, st, "for", "only 'for i in range(...)' without else")
        args = [self._expr(sc, a) for a in it.args]
        for (_, t), a in zip(args, it.args, strict=True):
            if t != "int":
                raise self._error_at(sc.fn, a, "range", "range() of a non-integer")
        start, stop = ("0", args[0][0]) if len(args) == 1 else (args[0][0], args[1][0])
        step = 1
        if len(args) == 3:
            s = it.args[2]
            neg = isinstance(s, ast.UnaryOp) and isinstance(s.op, ast.USub)
            lit = s.operand if neg else s
            if not (isinstance(lit, ast.Constant) and type(lit.value) is int and lit.value != 0):
                raise self._error_at(sc.fn, s, "range", "a range step that is not a non-zero integer literal")
            step = -lit.value if neg else lit.value
        var = st.target.id
        self._bind(sc, var, "int", st)
        v = self._var(var)
        bounds = [self._const(sc, a) for a in it.args]
        for node in ast.walk(st):
            if isinstance(node, (ast.Break, ast.Continue)):
                raise self._error_at(sc.fn, node, type(node).__name__.lower(), "break/continue")
        if all(type(b) is int for b in bounds):
            rng = range(bounds[0]) if len(bounds) == 1 else range(bounds[0], bounds[1], step)
            if len(rng) <= 32:
                # constant bounds: unrolled with the index known, as LLVM unrolls numba's loop, so that
                # powers whose exponents follow from the index fold as they do there
                out = []
                for i in rng:
                    sc.values[var] = i
                    out += [f"{ind}{{"] + self._block(sc, st.body, depth + 1) + [f"{ind}}}"]
                sc.values.pop(var, None)
                return out
        gone = _assigned(st)
        sc.values = {k: val for k, val in sc.values.items() if k not in gone}
        sc.tmp += 1
        end = f"end_{sc.tmp}"
        cmp = "<" if step > 0 else ">"
        sc.loop_depth += 1
        body = self._block(sc, st.body, depth + 2)
        sc.loop_depth -= 1
        sc.values = {k: val for k, val in sc.values.items() if k not in gone}
        return (
            [f"{ind}{{", f"{ind}    const long {end} = {_strip(stop)};",
             f"{ind}    for ({v} = {_strip(start)}; {v} {cmp} {end}; {v} += {step}) {{"]
            + body + [f"{ind}    }}", f"{ind}}}"]
        )  # fmt: skip

    def _return(self, sc: _Scope, st: ast.Return, ind: str) -> list[str]:
        val = st.value
        if val is None:
            self._set_return(sc, "void", st)
            return [f"{ind}return;"]
        if isinstance(val, ast.Tuple):
            n = len(val.elts)
            self._set_tuple(sc, n, st)
            out = []
            codes = []
            for e in val.elts:
                c, t = self._expr(sc, e)
                if t not in ("real", "int", "bool"):
                    raise self._error_at(sc.fn, e, "tuple", "a tuple element that is not a number")
                codes.append(c)
            for i, c in enumerate(codes):
                out.append(f"{ind}*out_{i} = {_strip(c)};")
            return out + [f"{ind}return;"]
        if isinstance(val, ast.Call):
            callee = self._resolve_callee(sc, val)
            if callee is not None:
                cf, argcodes = self._user_call(sc, val, callee)
                if cf.returns == "tuple":
                    n = self._n_out_of(cf)
                    self._set_tuple(sc, n, st)
                    outs = ", ".join(f"out_{i}" for i in range(n))
                    return [f"{ind}{cf.name}({', '.join([*argcodes, outs])});", f"{ind}return;"]
        code, t = self._expr(sc, val)
        if t not in ("real", "int", "bool"):
            raise self._error_at(sc.fn, val, "return", "returning something that is not a number")
        self._set_return(sc, t, st)
        return [f"{ind}return {_strip(code)};"]

    def _raise(self, sc: _Scope, st: ast.Raise, ind: str) -> list[str]:
        """``raise ...`` as the loop sees it from a law's step: its error flag up, the step left (the exception
        itself is not translated: C has none)."""
        if sc.on_raise is None:
            raise self._error_at(sc.fn, st, "Raise", "a raise (C has no exceptions; only the step of an underactuated "
                                 "law may raise, which sets its error code)")  # fmt: skip
        arr, k = sc.on_raise
        return [f"{ind}{self._var(arr)}[{k}L] = {self.lit}(0x1.0000000000000p+0); /* raised: the error flag */",
                f"{ind}{_RAISE_RETURN}"]  # fmt: skip

    def _set_return(self, sc: _Scope, t: CType, node: ast.AST) -> None:
        if sc.n_out:
            raise self._error_at(sc.fn, node, "return", "a function returning a tuple on one path and not on another")
        nums = ("real", "int", "bool")
        if sc.returns is not None and sc.returns != t:
            if sc.returns in nums and t in nums:
                t = "real"  # numba unifies the return types of the paths to float64
            else:
                raise self._error_at(sc.fn, node, "return", "a function returning a value on one path and not another")
        sc.returns = t

    def _set_tuple(self, sc: _Scope, n: int, node: ast.AST) -> None:
        if sc.returns not in (None, "tuple") or (sc.n_out and sc.n_out != n):
            raise self._error_at(sc.fn, node, "return", "tuples of different lengths or mixed returns")
        sc.returns = "tuple"
        sc.n_out = n

    def _n_out_of(self, cf: CFunction) -> int:
        return cf.n_out

    def _bind(self, sc: _Scope, name: str, t: CType, node: ast.AST) -> None:
        if name in sc.args:
            if sc.args[name] != t and not (sc.args[name] == "real" and t in ("int", "bool")):
                raise self._error_at(sc.fn, node, "assignment", f"assigning a {t} to the argument '{name}'")
            if name in sc.consts:
                raise self._error_at(sc.fn, node, "assignment", f"assigning to the constant argument '{name}'")
            return
        if t not in ("real", "int", "bool"):
            if not t.startswith("view:"):
                raise self._error_at(sc.fn, node, "assignment", f"binding '{name}' to an array or parameter view")
        old = sc.locals.get(name)
        if old is None or old == t:
            sc.locals[name] = t
        elif {old, t} <= {"real", "int", "bool"}:
            sc.locals[name] = "real"  # numba unifies int and float to float64
        else:
            raise self._error_at(sc.fn, node, "assignment", f"'{name}' takes types {old} and {t}")

    def _assign(self, sc: _Scope, target: ast.expr, value: ast.expr, st: ast.stmt, ind: str) -> list[str]:
        if isinstance(target, ast.Tuple):
            names = []
            for e in target.elts:
                if not isinstance(e, ast.Name):
                    raise self._error_at(sc.fn, e, "tuple assignment", "unpacking into something other than names")
                names.append(e.id)
            if isinstance(value, ast.Call):
                callee = self._resolve_callee(sc, value)
                if callee is None:
                    raise self._error_at(sc.fn, value, "tuple assignment", "unpacking a call that is not a kernel")
                cf, argcodes = self._user_call(sc, value, callee)
                if cf.returns != "tuple" or self._n_out_of(cf) != len(names):
                    raise self._error_at(
                        sc.fn, value, "tuple assignment", "the callee returns another number of values"
                    )
                for n in names:
                    self._bind(sc, n, "real", st)
                    sc.values.pop(n, None)
                outs = [f"&{self._var(n)}" for n in names]
                return [f"{ind}{cf.name}({', '.join(argcodes + outs)});"]
            if isinstance(value, ast.Tuple) and len(value.elts) == len(names):
                vals = [self._expr(sc, e) for e in value.elts]
                out = []
                tmps = []
                for c, t in vals:
                    sc.tmp += 1
                    tn = f"tmp_{sc.tmp}"
                    sc.locals[tn] = "real" if t == "real" else t
                    tmps.append((tn, t))
                    out.append(f"{ind}{tn} = {_strip(c)};")
                for n, (tn, t) in zip(names, tmps, strict=True):
                    self._bind(sc, n, t, st)
                    sc.values.pop(n, None)
                    out.append(f"{ind}{self._var(n)} = {tn};")
                return out
            raise self._error_at(sc.fn, st, "tuple assignment", "unpacking something other than a call or a tuple")
        if isinstance(value, ast.Subscript) and isinstance(value.slice, ast.Slice):
            raise self._error_at(sc.fn, value, "slice", "array slicing bound to a name (pass a[lo:hi] to a function)")
        code, t = self._expr(sc, value)
        if t.startswith("view:") and isinstance(target, ast.Name):
            cvar = f"{target.id}_{t[5:]}"
            self._bind(sc, cvar, t, st)
            sc.aliases[target.id] = (cvar, t)
            return [f"{ind}{self._var(cvar)} = {_strip(code)};"]
        if t not in ("real", "int", "bool"):
            raise self._error_at(sc.fn, value, "assignment", "assigning something that is not a number")
        if isinstance(target, ast.Name):
            sc.aliases.pop(target.id, None)
            self._bind(sc, target.id, t, st)
            known = self._const(sc, value)
            if known is _NC:
                sc.values.pop(target.id, None)
            else:
                sc.values[target.id] = known
            return [f"{ind}{self._var(target.id)} = {_strip(code)};"]
        if isinstance(target, ast.Subscript):
            base, bt = self._expr(sc, target.value)
            if not _mutable(bt):
                raise self._error_at(
                    sc.fn, target, "item assignment", "writing into something that is not a mutable array"
                )
            idx = self._index(sc, target, base, bt)
            return [f"{ind}{base}[{idx}] = {_strip(code)};"]
        raise self._error_at(sc.fn, target, type(target).__name__, "an assignment target outside the subset")

    # -- expressions ----------------------------------------------------------------------------------
    def _expr(self, sc: _Scope, e: ast.expr) -> tuple[str, CType]:
        if not isinstance(e, ast.Constant):
            known = self._const(sc, e)
            if known is not _NC:
                return self._expr(sc, ast.copy_location(ast.Constant(known), e))
        if isinstance(e, ast.Constant):
            v = e.value
            if isinstance(v, bool):
                return ("1" if v else "0"), "bool"
            if isinstance(v, int):
                return (f"{v}L" if v >= 0 else f"({v}L)"), "int"
            if isinstance(v, float):
                return real_literal(v, self.lit), "real"
            raise self._error_at(sc.fn, e, f"constant {type(v).__name__}", "a constant that is not a number")
        if isinstance(e, ast.Name):
            return self._name(sc, e)
        if isinstance(e, ast.Attribute):
            return self._attribute(sc, e)
        if isinstance(e, ast.BinOp):
            return self._binop(sc, e)
        if isinstance(e, ast.UnaryOp):
            c, t = self._expr(sc, e.operand)
            if isinstance(e.op, ast.USub):
                self._num(sc, e.operand, t)
                return f"(-{c})", t if t != "bool" else "int"
            if isinstance(e.op, ast.UAdd):
                return c, t
            if isinstance(e.op, ast.Not):
                return f"(!{c})", "bool"
            raise self._error_at(sc.fn, e, type(e.op).__name__, "a unary operator outside the subset")
        if isinstance(e, ast.Compare):
            parts = []
            left = e.left
            for op, right in zip(e.ops, e.comparators, strict=True):
                cmap = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}
                cop = cmap.get(type(op))
                if cop is None:
                    raise self._error_at(sc.fn, e, type(op).__name__, "a comparison outside <, <=, >, >=, ==, !=")
                lc, lt = self._expr(sc, left)
                rc, rt = self._expr(sc, right)
                self._num(sc, left, lt)
                self._num(sc, right, rt)
                sc.ops.compare += 1
                parts.append(f"({lc} {cop} {rc})")
                left = right
            return (parts[0] if len(parts) == 1 else "(" + " && ".join(parts) + ")"), "bool"
        if isinstance(e, ast.BoolOp):
            op = " && " if isinstance(e.op, ast.And) else " || "
            cs = [self._expr(sc, v)[0] for v in e.values]
            return "(" + op.join(cs) + ")", "bool"
        if isinstance(e, ast.IfExp):
            c, _ = self._expr(sc, e.test)
            a, at = self._expr(sc, e.body)
            b, bt = self._expr(sc, e.orelse)
            self._num(sc, e.body, at)
            self._num(sc, e.orelse, bt)
            t = at if at == bt else "real"
            return f"({c} ? {a} : {b})", t
        if isinstance(e, ast.Call):
            return self._call(sc, e)
        if isinstance(e, ast.Subscript):
            base, bt = self._expr(sc, e.value)
            if not _is_array1(bt) and _shape2(bt) is None:
                raise self._error_at(sc.fn, e, "subscript", "indexing something that is not a float64 array")
            if isinstance(e.slice, ast.Slice):
                return self._slice(sc, e, base, bt)
            if isinstance(e.slice, ast.Tuple) and any(isinstance(x, ast.Slice) for x in e.slice.elts):
                return self._column(sc, e, base, bt)
            return f"{base}[{self._index(sc, e, base, bt)}]", "real"
        raise self._error_at(sc.fn, e, type(e).__name__, "an expression outside the supported subset")

    def _slice(self, sc: _Scope, e: ast.Subscript, base: str, bt: CType) -> tuple[str, CType]:
        """``a[lo:hi]`` of a 1-D array with constant bounds: the view NumPy gives, a pointer ``a + lo`` in C
        (of ``hi - lo`` entries, or of the rest of an array of a known length); it is passed to a function,
        never copied."""
        sl = e.slice
        assert isinstance(sl, ast.Slice)
        if _shape2(bt) is not None or _stride(bt) != 1 or sl.step is not None:
            raise self._error_at(sc.fn, e, "slice", "array slicing other than a[lo:hi] of a 1-D array or a[:, j]")
        lo = 0 if sl.lower is None else self._const(sc, sl.lower)
        hi = None if sl.upper is None else self._const(sc, sl.upper)
        length = _shape1(bt)
        ok = type(lo) is int and lo >= 0 and (hi is None or (type(hi) is int and hi >= lo))
        if ok and length is not None:
            ok = lo <= length and (hi is None or hi <= length)
        if not ok:
            known = f"length {length}" if length is not None else "length not known"
            raise self._error_at(sc.fn, e, "slice", f"slice bounds that are not constants within the array ({known})")
        if hi is None:
            hi = length
        const = "" if _mutable(bt) else "c"
        t = f"{const}arr" if hi is None else f"{const}arr1:{hi - lo}"
        return (base if lo == 0 else f"({base} + {lo}L)"), t

    def _column(self, sc: _Scope, e: ast.Subscript, base: str, bt: CType) -> tuple[str, CType]:
        """``a[:, j]`` of a 2-D array with a constant ``j``: the strided view NumPy gives, the pointer ``a + j``
        whose entry ``i`` is ``a[i * cols]`` in C; it is passed to a function, never copied."""
        shape = _shape2(bt)
        assert isinstance(e.slice, ast.Tuple)
        elts = e.slice.elts
        full = len(elts) == 2 and isinstance(elts[0], ast.Slice) and all(
            x is None for x in (elts[0].lower, elts[0].upper, elts[0].step))  # fmt: skip
        if shape is None or not full or isinstance(elts[1], ast.Slice):
            raise self._error_at(sc.fn, e, "slice", "array slicing other than a[lo:hi] of a 1-D array or a[:, j]")
        j = self._const(sc, elts[1])
        if type(j) is not int or not -shape[1] <= j < shape[1]:
            raise self._error_at(sc.fn, e, "slice", f"a column index that is not a constant within {shape[1]} columns")
        j %= shape[1]
        const = "" if _mutable(bt) else "c"
        return (base if j == 0 else f"({base} + {j}L)"), f"{const}arrs:{shape[0]}:{shape[1]}"

    def _index(self, sc: _Scope, e: ast.Subscript, base: str, bt: CType = "arr") -> str:
        """The C index of ``base[...]``. Python counts a negative index from the end, C reads before the
        array: a constant negative index becomes ``length + index`` on a table or an array of a known length
        and is refused anywhere else (an argument's length is not known here); a constant index past a known
        length is refused."""
        shape = _shape2(bt)
        if shape is not None:
            return self._index2(sc, e, shape)
        if isinstance(e.slice, ast.Tuple):
            raise self._error_at(sc.fn, e, "subscript", "two indices into a 1-D array")
        idx, it = self._expr(sc, e.slice)
        if it != "int":
            raise self._error_at(sc.fn, e, "subscript", "an index that is not an integer")
        k = self._const(sc, e.slice)
        length = _shape1(bt)
        if length is None:
            length = next((len(arr) for name, arr in self.tables.values() if name == base), None)
        if isinstance(k, int) and not isinstance(k, bool) and length is not None and k >= length:
            raise self._error_at(sc.fn, e, "index out of range", f"index {k} of an array of {length} entries")
        if isinstance(k, int) and not isinstance(k, bool) and k < 0:
            if length is None or k < -length:
                raise self._error_at(
                    sc.fn, e, "negative index",
                    f"index {k} counts from the end of an array whose length is not known here; "
                    "write it from the start (state[n - 1] for the last of n)",
                )  # fmt: skip
            k = length + k
        stride = _stride(bt)
        if isinstance(k, int) and not isinstance(k, bool):
            return f"{k * stride}L"
        return _strip(idx) if stride == 1 else f"({_strip(idx)}) * {stride}L"

    def _index2(self, sc: _Scope, e: ast.Subscript, shape: tuple[int, int]) -> str:
        """The C index of ``a[i, j]`` into a 2-D array of ``shape``, row-major: ``i * cols + j``. A constant
        index is checked against the shape (negative ones count from the end, as in Python) and folded."""
        idx = e.slice
        if not (isinstance(idx, ast.Tuple) and len(idx.elts) == 2):
            raise self._error_at(sc.fn, e, "subscript", "a row of a 2-D array (write a[i, j], one entry)")
        parts = []
        for axis, (node, size) in enumerate(zip(idx.elts, shape, strict=True)):
            if isinstance(node, ast.Slice):
                raise self._error_at(sc.fn, e, "slice", "array slicing")
            k = self._const(sc, node)
            if isinstance(k, bool) or (k is not _NC and not isinstance(k, int)):
                raise self._error_at(sc.fn, e, "subscript", "an index that is not an integer")
            if isinstance(k, int):
                if not -size <= k < size:
                    raise self._error_at(
                        sc.fn, e, "index out of range",
                        f"index {k} on axis {axis} of an array of shape ({shape[0]}, {shape[1]})",
                    )  # fmt: skip
                parts.append(k % size)
                continue
            c, t = self._expr(sc, node)
            if t != "int":
                raise self._error_at(sc.fn, e, "subscript", "an index that is not an integer")
            parts.append(_strip(c))
        i, j = parts
        cols = shape[1]
        if isinstance(i, int) and isinstance(j, int):
            return f"{i * cols + j}L"
        row = f"{i * cols}L" if isinstance(i, int) else f"({i}) * {cols}L"
        col = f"{j}L" if isinstance(j, int) else f"({j})"
        return f"{row} + {col}"

    def _const(self, sc: _Scope, e: ast.expr) -> Any:
        """The Python value of ``e`` when it is fixed by constants here (``_NC`` otherwise)."""
        if (
            isinstance(e, ast.Subscript) and isinstance(e.value, ast.Attribute) and e.value.attr == "shape"
            and isinstance(e.value.value, ast.Name) and e.value.value.id in sc.args
        ):  # fmt: skip
            # the shape of a 2-D array, or the length of a 1-D array, is part of its type
            at = sc.args[e.value.value.id]
            shape = _shape2(at) or ((_shape1(at),) if _shape1(at) is not None else None)
            axis = self._const(sc, e.slice) if shape is not None else _NC
            if type(axis) is int and -len(shape) <= axis < len(shape):
                return shape[axis]
            return _NC
        if isinstance(e, ast.Constant):
            return e.value if isinstance(e.value, (bool, int, float)) else _NC
        if isinstance(e, ast.Name):
            n = e.id
            if n in sc.consts:
                return sc.consts[n]
            if n in sc.values:
                return sc.values[n]
            if n in sc.args or n in sc.locals:
                return _NC
            g = sc.globals.get(n, _NC)
            return g if isinstance(g, (bool, int, float)) else _NC
        if isinstance(e, ast.Attribute) and isinstance(e.value, ast.Name):
            if sc.globals.get(e.value.id) is math and e.value.id not in sc.args and e.attr in MATH_CONSTS:
                return MATH_CONSTS[e.attr]
            return _NC
        if isinstance(e, ast.UnaryOp):
            v = self._const(sc, e.operand)
            if v is _NC:
                return _NC
            if isinstance(e.op, ast.USub):
                return -v
            if isinstance(e.op, ast.UAdd):
                return v
            if isinstance(e.op, ast.Not):
                return not v
            return _NC
        if isinstance(e, ast.BinOp) and isinstance(e.op, (ast.Add, ast.Sub, ast.Mult, ast.Div)):
            a, b = self._const(sc, e.left), self._const(sc, e.right)
            if a is _NC or b is _NC:
                return _NC
            try:
                v = (
                    {ast.Add: a + b, ast.Sub: a - b, ast.Mult: a * b}.get(type(e.op))
                    if not isinstance(e.op, ast.Div)
                    else a / b
                )
            except ZeroDivisionError:
                return _NC
            return v
        if isinstance(e, ast.Compare) and len(e.ops) == 1:
            a, b = self._const(sc, e.left), self._const(sc, e.comparators[0])
            if a is _NC or b is _NC:
                return _NC
            ops = {ast.Lt: a < b, ast.LtE: a <= b, ast.Gt: a > b, ast.GtE: a >= b, ast.Eq: a == b, ast.NotEq: a != b}
            return ops.get(type(e.ops[0]), _NC)
        return _NC

    def _num(self, sc: _Scope, node: ast.AST, t: CType) -> None:
        if t not in ("real", "int", "bool"):
            raise self._error_at(sc.fn, node, "arithmetic", f"arithmetic on a {t.split(':')[0]}")

    def _name(self, sc: _Scope, e: ast.Name) -> tuple[str, CType]:
        n = e.id
        if n in sc.aliases:
            cvar, t = sc.aliases[n]
            return self._var(cvar), t
        if n in sc.consts:
            v = sc.consts[n]
            return self._expr(sc, ast.copy_location(ast.Constant(v), e))
        if n in sc.args:
            return self._var(n), sc.args[n]
        if n in sc.locals:
            return self._var(n), sc.locals[n]
        if n in sc.globals:
            return self._global(sc, e, sc.globals[n], n)
        if n in ("True", "False"):
            return ("1" if n == "True" else "0"), "bool"
        raise self._error_at(sc.fn, e, f"name '{n}'", "a name that is neither a local, an argument nor a global")

    def _global(self, sc: _Scope, e: ast.AST, v: Any, n: str) -> tuple[str, CType]:
        if isinstance(v, bool):
            return ("1" if v else "0"), "bool"
        if isinstance(v, int):
            return f"{v}L", "int"
        if isinstance(v, float):
            return real_literal(v, self.lit), "real"
        if isinstance(v, np.ndarray) and v.ndim == 1 and v.dtype == np.float64:
            key = id(v)
            if key not in self.tables:
                self.tables[key] = (self._cname(n.lower()), v.copy())
            return self.tables[key][0], "carr"
        raise self._error_at(sc.fn, e, f"global '{n}'", f"a global of type {type(v).__name__} used as a value")

    def _attribute(self, sc: _Scope, e: ast.Attribute) -> tuple[str, CType]:
        if isinstance(e.value, ast.Name):
            base = e.value.id
            if base in sc.args and sc.args[base].startswith("params:"):
                struct = sc.args[base][7:]
                if e.attr not in self.struct_fields[struct]:
                    raise self._error_at(sc.fn, e, f"p.{e.attr}", f"a parameter that {struct} does not have")
                return f"{self._var(base)}->{e.attr}", "real"
            mod = sc.globals.get(base) if base not in sc.args and base not in sc.locals else None
            if mod is math:
                if e.attr in MATH_CONSTS:
                    return real_literal(MATH_CONSTS[e.attr], self.lit), "real"
                raise self._error_at(sc.fn, e, f"math.{e.attr}", "a math attribute used as a value")
        raise self._error_at(sc.fn, e, "attribute", "an attribute other than p.<parameter> or math.<constant>")

    def _binop(self, sc: _Scope, e: ast.BinOp) -> tuple[str, CType]:
        if isinstance(e.op, ast.Pow):
            return self._pow(sc, e)
        lc, lt = self._expr(sc, e.left)
        rc, rt = self._expr(sc, e.right)
        self._num(sc, e.left, lt)
        self._num(sc, e.right, rt)
        both_int = lt in ("int", "bool") and rt in ("int", "bool")
        ops = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
        cop = ops.get(type(e.op))
        if cop is None:
            raise self._error_at(sc.fn, e, type(e.op).__name__, "an operator outside +, -, *, /, **")
        if isinstance(e.op, ast.Div):
            if both_int:  # Python's true division of integers gives a float
                lc, rc = f"(({self.R}){lc})", f"(({self.R}){rc})"
            sc.ops.div += 1
            return f"({lc} / {rc})", "real"
        if not both_int:
            if cop in "+-":
                sc.ops.add += 1
            else:
                sc.ops.mul += 1
        return f"({lc} {cop} {rc})", "int" if both_int else "real"

    def _pow(self, sc: _Scope, e: ast.BinOp) -> tuple[str, CType]:
        lc, lt = self._expr(sc, e.left)
        self._num(sc, e.left, lt)
        r = e.right
        neg = isinstance(r, ast.UnaryOp) and isinstance(r.op, ast.USub)
        lit = r.operand if neg else r
        if isinstance(lit, ast.Constant) and type(lit.value) is int:
            n = -lit.value if neg else lit.value
            if lt != "real":
                raise self._error_at(sc.fn, e, "**", "an integer power of an integer")
            if n == 0:
                return f"{self.lit}(1.0)", "real"
            if abs(n) > 64:
                raise self._error_at(sc.fn, e, "**", "an integer power above 64")
            self.powi.add(n)
            k = abs(n)
            sc.ops.mul += (k.bit_length() - 1) + bin(k).count("1") - 1
            sc.ops.div += 1 if n < 0 else 0
            return f"{self.prefix}_powi_{'m' if n < 0 else ''}{abs(n)}({_strip(lc)})", "real"
        y = self._const(sc, r)
        if y is not _NC and type(y) is int:
            return self._pow(sc, ast.copy_location(ast.BinOp(e.left, ast.Pow(), ast.Constant(y)), e))
        if isinstance(y, float):
            # LLVM's simplification of pow with a constant exponent (exact identities, and pow(x, 0.5) as
            # sqrt with its -0 and -inf cases): numba's code has them, so the C spells them out
            if y == 2.0:
                self.powi.add(2)
                sc.ops.mul += 1
                return f"{self.prefix}_powi_2({_strip(lc)})", "real"
            if y == 1.0:
                return lc, "real"
            if y == 0.5:
                self.pow_half = True
                sc.ops.calls += 1
                return f"{self.prefix}_pow_half({_strip(lc)})", "real"
            if y == -1.0:
                sc.ops.div += 1
                return f"({self.lit}(1.0) / {lc})", "real"
        rc, rt = self._expr(sc, r)
        self._num(sc, r, rt)
        sc.ops.calls += 1
        if rt in ("int", "bool"):
            # a real to an integer known only at run time: numba's binary powering loop, not pow
            self.powi_runtime = True
            return f"{self.prefix}_powi_rt({_strip(lc)}, {_strip(rc)})", "real"
        return f"{self.prefix.upper()}_POW({_strip(lc)}, {_strip(rc)})", "real"

    def _resolve_callee(self, sc: _Scope, call: ast.Call) -> Callable[..., Any] | None:
        f = call.func
        if isinstance(f, ast.Name) and f.id in sc.globals and f.id not in sc.locals and f.id not in sc.args:
            obj = _unwrap(sc.globals[f.id])
            if isinstance(obj, types.FunctionType):
                return obj
        return None

    def _view_class(self, sc: _Scope, call: ast.Call) -> type | None:
        """The namedtuple class ``call`` constructs (a law's parameter view), or None."""
        f = call.func
        if isinstance(f, ast.Name) and f.id in sc.globals and f.id not in sc.locals and f.id not in sc.args:
            obj = sc.globals[f.id]
            if isinstance(obj, type) and issubclass(obj, tuple) and hasattr(obj, "_fields"):
                return obj
        return None

    def _view(self, sc: _Scope, call: ast.Call, cls: type) -> tuple[str, CType]:
        """A namedtuple of numbers (``fields_view(SMC)(...)``) as a C99 compound literal of its struct; a
        kernel reads its fields as ``p.name`` (``p->name``)."""
        if call.keywords or len(call.args) != len(cls._fields):
            raise self._error_at(sc.fn, call, f"{cls.__name__}(...)", f"a view of {len(cls._fields)} numbers given "
                                 "by position")  # fmt: skip
        vals = []
        for a in call.args:
            c, t = self._expr(sc, a)
            self._num(sc, a, t)
            vals.append(_strip(self._as_real(c, t)))
        if cls not in self.views:
            self.views[cls] = self._cname(cls.__name__)
            self.struct_fields[self.views[cls]] = tuple(cls._fields)
        name = self.views[cls]
        return f"(({name}){{{', '.join(vals)}}})", f"view:{name}"

    def _arg_type_and_const(self, sc: _Scope, a: ast.expr) -> tuple[str, CType, Any]:
        known = self._const(sc, a)
        if known is not _NC:
            # a number known here is a constant in the callee too (numba inlines it there)
            t = "bool" if isinstance(known, bool) else ("int" if isinstance(known, int) else "real")
            return "", t, known
        c, t = self._expr(sc, a)
        return c, t, None

    def _user_call(self, sc: _Scope, call: ast.Call, callee: Callable[..., Any]) -> tuple[CFunction, list[str]]:
        if call.keywords or any(isinstance(a, ast.Starred) for a in call.args):
            raise self._error_at(sc.fn, call, "call", "keyword or starred arguments")
        codes, typs, consts = [], [], {}
        pnames = list(inspect.signature(callee).parameters)
        if len(pnames) != len(call.args):
            raise self._error_at(sc.fn, call, "call", f"{callee.__name__} takes {len(pnames)} arguments")
        for pn, a in zip(pnames, call.args, strict=True):
            c, t, k = self._arg_type_and_const(sc, a)
            if t.startswith("view:"):  # a parameter view is passed as a pointer to its struct
                t, c = "params:" + t[5:], f"&{c}"
            typs.append(t)
            if k is not None:
                consts[pn] = k
            else:
                codes.append(_strip(c))
        cf = self.function(callee, typs, consts)
        sc.ops += cf.ops
        return cf, codes

    def _call(self, sc: _Scope, call: ast.Call, statement: bool = False) -> tuple[str, CType]:
        f = call.func
        if call.keywords:
            raise self._error_at(sc.fn, call, "call", "keyword arguments")
        view = self._view_class(sc, call)
        if view is not None:
            return self._view(sc, call, view)
        callee = self._resolve_callee(sc, call)
        if callee is not None:
            cf, codes = self._user_call(sc, call, callee)
            if cf.returns == "tuple":
                raise self._error_at(sc.fn, call, "tuple", "a tuple-valued call used inside an expression")
            if cf.returns == "void" and not statement:
                raise self._error_at(sc.fn, call, "call", f"the value of {callee.__name__}, which returns nothing")
            return f"{cf.name}({', '.join(codes)})", cf.returns
        args = [self._expr(sc, a) for a in call.args]
        for (_, t), a in zip(args, call.args, strict=True):
            self._num(sc, a, t)
        P = self.prefix.upper()
        if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and sc.globals.get(f.value.id) is math:
            name = f.attr
            if name in MATH_PREDICATES and len(args) == 1:
                sc.ops.compare += 1
                return f"{MATH_PREDICATES[name]}({_strip(self._as_real(*args[0]))})", "bool"
            if name not in MATH_FUNCS or MATH_FUNCS[name] != len(args):
                raise self._error_at(sc.fn, call, f"math.{name}", "a math function the translator does not map")
            sc.ops.calls += 1
            cargs = ", ".join(_strip(self._as_real(c, t)) for c, t in args)
            return f"{P}_M({name})({cargs})", "real"
        if (isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and sc.globals.get(f.value.id) is np
                and f.attr in NUMPY_SCALAR_FUNCS and len(args) == 1):  # fmt: skip
            sc.ops.calls += 1
            return f"{P}_M({NUMPY_SCALAR_FUNCS[f.attr]})({_strip(self._as_real(*args[0]))})", "real"
        if isinstance(f, ast.Name):
            n = f.id
            if n == "abs" and len(args) == 1:
                c, t = args[0]
                if t == "real":
                    return f"{P}_M(fabs)({_strip(c)})", "real"
                return f"labs({_strip(c)})", "int"
            if n in ("min", "max") and len(args) == 2:
                (a, at), (b, bt) = args
                sc.ops.compare += 1
                t = at if at == bt else "real"
                # Python: min(a, b) is b if b < a else a (the first of equals); max likewise with >
                cmp = "<" if n == "min" else ">"
                return f"(({b} {cmp} {a}) ? {b} : {a})", t
            if n == "float" and len(args) == 1:
                return self._as_real(*args[0]), "real"
            if n == "int" and len(args) == 1:
                return f"((long){args[0][0]})", "int"
        what = ast.unparse(f)
        raise self._error_at(
            sc.fn, call, f"call of {what}", "a call of something that is not a kernel function or math"
        )

    def _as_real(self, c: str, t: CType) -> str:
        return c if t == "real" else f"(({self.R}){c})"


_NC = object()  # "not a constant"


def _assigned(st: ast.AST) -> set[str]:
    """Names bound anywhere inside ``st``."""
    return {n.id for n in ast.walk(st) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}


def _load(target: ast.expr) -> ast.expr:
    node = ast.parse(ast.unparse(target), mode="eval").body
    return ast.copy_location(node, target)


def _strip(c: str) -> str:
    """Drop one pair of outer parentheses when they enclose the whole expression."""
    if c.startswith("(") and c.endswith(")"):
        depth = 0
        for i, ch in enumerate(c):
            depth += ch == "("
            depth -= ch == ")"
            if depth == 0 and i < len(c) - 1:
                return c
        return c[1:-1]
    return c


def _uses(fdef: ast.FunctionDef, name: str) -> bool:
    return any(isinstance(n, ast.Name) and n.id == name for n in ast.walk(fdef))


def _short(path: str) -> str:
    parts = path.replace("\\", "/").split("/")
    return "/".join(parts[parts.index("hosmc") :]) if "hosmc" in parts else parts[-1]
