"""What every exported C module shares: the compiler flags, the result record, the checks of names and of
the float range, the parameter fields read from a parameter object, the controller's kernel and its
arguments, the Makefile fragment and the all-or-nothing write of the files."""

from __future__ import annotations

import dataclasses
import inspect
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..controllers import ControllerParams
from ..controllers.base import kernel_function
from ..controllers.supervisor import packed_names
from ..outdir import atomic_write_all
from .translate import ExportError

__all__ = [
    "CFLAGS", "ExportResult", "kernel_arguments", "kernel_fn", "param_fields", "check_ident", "check_float_range",
    "makefile", "write_module", "law_identity", "check_same_law",
]  # fmt: skip

#: The compiler flags the export is verified with (no contraction into FMA, no fast-math).
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off", "-O2")

#: The kernel arguments that are numbers (the rest: ``p`` first, then ``state``, and ``info`` last).
_FIXED_HEAD = ("p", "state")


@dataclasses.dataclass(frozen=True)
class ExportResult:
    """What :func:`export_c` wrote and what the step costs in operations."""

    name: str
    directory: Path
    files: tuple[Path, ...]
    manifest: dict[str, Any]
    ops: dict[str, int]


def kernel_fn(cls: type[ControllerParams]) -> Any:
    k = kernel_function(cls)
    if k is None:
        raise ExportError(f"controller {cls.__name__}: has no kernel function to translate (a 'step' of its own)")
    return k


def kernel_arguments(cls: type[ControllerParams]) -> list[str]:
    """The numeric arguments of ``cls``'s kernel, in order, read from the function (``t`` .. ``G_n``, and
    ``u_prev`` where the kernel takes it): the exported step takes the same."""
    names = list(inspect.signature(kernel_fn(cls)).parameters)
    if names[:2] != list(_FIXED_HEAD) or names[-1] != "info":
        raise ExportError(
            f"controller {cls.__name__}: kernel arguments must be (p, state, ..., info), got ({', '.join(names)})"
        )
    return names[2:-1]


def param_fields(obj: Any) -> list[tuple[str, float]]:
    """(name, number) of every field of a packed parameter object, in declaration order."""
    names = [f.name for f in dataclasses.fields(obj)]
    vals = obj.pack() if hasattr(obj, "pack") else np.array([float(getattr(obj, n)) for n in names])
    return list(zip(names, (float(v) for v in vals), strict=True))


def law_identity(cls: type) -> str:
    """What a module is exported for: the controller's registered name, and for a law composed of a pair of law
    classes (a supervisor's ``PAIR``, at any depth) that pair, e.g. ``supervisor(energy_swing_up, lqr_smc)``.
    The compiled step is generated per pair, so two supervisors of different pairs are different modules."""
    pair = getattr(cls, "PAIR", None)
    name = str(getattr(cls, "NAME", cls.__name__))
    return name if pair is None else f"{name}({law_identity(pair[0])}, {law_identity(pair[1])})"


def check_same_law(module: str, manifest: dict[str, Any], given: Any) -> None:
    """Refuse parameters ``given`` for the exported ``module`` (its ``manifest``) unless they are of the law it was
    exported for: the same :func:`law_identity` (a supervisor: the same pair of law classes) and the same packed
    layout (the manifest's ``params``, one struct field per number), so nothing is written into the struct of
    another law. Raises a one-line :class:`ExportError` naming what was exported and what was given."""
    exported = manifest.get("law", manifest["controller"])
    if not isinstance(given, ControllerParams):
        raise ExportError(f"{module}: exported for '{exported}', got {type(given).__name__} (not controller "
                          "parameters)")  # fmt: skip
    got = law_identity(type(given))
    if got != exported:
        raise ExportError(f"{module}: exported for '{exported}', got parameters of '{got}'")
    layout = list(packed_names(type(given)))
    if layout != list(manifest["params"]):
        raise ExportError(f"{module}: exported for '{exported}' with the parameters ({', '.join(manifest['params'])}), "
                          f"got {type(given).__name__} with ({', '.join(layout)})")  # fmt: skip


def check_ident(name: str) -> str:
    # every emitted name starts with it (NAME_step, NAME_R): a leading underscore gives names C reserves
    # ("_" makes __R and __params) that the compiler's own headers may define
    if not (name.isidentifier() and name.isascii() and name[0].isalpha()):
        raise ExportError(f"export name must be a C identifier that starts with a letter, got {name!r}")
    return name


#: The magnitudes a C float holds as a normal number: below the smallest, a parameter loses its precision or
#: becomes 0; above the largest, it becomes inf.
_FLOAT_RANGE = (float(np.finfo(np.float32).tiny), float(np.finfo(np.float32).max))


def check_float_range(owner: str, values: list[tuple[str, float]]) -> None:
    """Refuse a nonzero value a C float cannot hold (``--real float``), naming the parameter."""
    lo, hi = _FLOAT_RANGE
    for name, v in values:
        if v != 0.0 and not lo <= abs(v) <= hi:
            raise ExportError(
                f"{owner}: {name} = {v!r} is outside the range of float (magnitude {lo:.6g} to {hi:.6g}, or 0); "
                "export it in double"
            )


def makefile(N: str, P: str) -> str:
    flags = " ".join(CFLAGS)
    return (
        f"# {N}.mk: include from your Makefile, or run `make -f {N}.mk`. The flags are the ones the export is\n"
        "# verified with: keep -ffp-contract=off and never add -ffast-math, or the results are no longer\n"
        "# bit-identical to hosmc.\n"
        f"{P}_CC ?= cc\n{P}_CFLAGS ?= {flags}\n\n"
        f"all: {N}_harness {N}_harness_float lib{N}.so\n\n"
        f"{N}.o: {N}.c {N}.h\n\t$({P}_CC) $({P}_CFLAGS) -c -o $@ {N}.c\n\n"
        f"{N}_harness: {N}_harness.c {N}.c {N}.h\n\t$({P}_CC) $({P}_CFLAGS) -o $@ {N}_harness.c {N}.c -lm\n\n"
        f"{N}_harness_float: {N}_harness.c {N}.c {N}.h\n"
        f"\t$({P}_CC) $({P}_CFLAGS) -D{P}_USE_FLOAT -o $@ {N}_harness.c {N}.c -lm\n\n"
        f"lib{N}.so: {N}.c {N}.h\n\t$({P}_CC) $({P}_CFLAGS) -fPIC -shared -o $@ {N}.c -lm\n\n"
        f".PHONY: all\n"
    )


def write_module(files: dict[str, str], out: str | os.PathLike[str], manifest: dict[str, Any],
                 ops: dict[str, int]) -> ExportResult:  # fmt: skip
    """Write the files of one export into directory ``out`` (created), all or none."""
    d = Path(out)
    written = [d / fname for fname in files]
    try:
        d.mkdir(parents=True, exist_ok=True)
        # all files or none: a header of this export next to a source of an earlier one would not compile
        atomic_write_all({d / fname: text for fname, text in files.items()})
    except OSError as err:
        raise ExportError(f"{d}: cannot write the exported module: {err.strerror or err}") from None
    return ExportResult(manifest["name"], d, tuple(written), manifest, ops)
