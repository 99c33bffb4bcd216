"""Compile an exported C module and call it from Python through ``ctypes``.

:class:`CController` is the exported C controller with the step interface of
:class:`hosmc.realtime.RealtimeController` (``step(t, x, x_dot, x_d, x_d_dot, x_d_ddot, u_prev=None)``,
``state``, ``info``, ``reset``), so a loop written for one runs the other. It is how the tests prove the C
is the same controller (bit for bit in ``double``) and how a hardware-in-the-loop runner drives it.
:class:`CVectorController` is the same for the laws of a plant with several axes (arrays in and out): the
per-channel laws of :mod:`hosmc.export.vector` and the underactuated laws of :mod:`hosmc.export.underactuated`
(one law on the whole state, one row of signals).
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import math
import os
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..controllers import ControllerParams, get_controller
from ..plant import Plant
from ..realism import Estimator
from ..vector_plant import VectorPlant
from .common import check_same_law
from .generate import CFLAGS, export_c
from .translate import ExportError

__all__ = ["CController", "CVectorController", "compile_shared", "find_cc", "scenario_controller"]


def find_cc() -> str | None:
    """The C compiler to use: ``$CC`` or ``cc`` on the PATH, or None."""
    cc = os.environ.get("CC", "cc")
    return shutil.which(cc)


def compile_shared(directory: str | os.PathLike[str], name: str, *, real: str = "double",
                   cflags: tuple[str, ...] = CFLAGS) -> Path:  # fmt: skip
    """Compile ``directory/name.c`` into a shared library (beside it; reused while the source is unchanged).

    Raises :class:`ExportError` with the compiler's first lines of output when it fails (warnings are
    errors under the export's flags).
    """
    cc = find_cc()
    if cc is None:
        raise ExportError("no C compiler found (set CC or install cc)")
    d = Path(directory)
    src = d / f"{name}.c"
    digest = hashlib.sha256(src.read_bytes() + (d / f"{name}.h").read_bytes() + real.encode()
                            + " ".join(cflags).encode()).hexdigest()[:16]  # fmt: skip
    lib = d / f"lib{name}_{real}_{digest}.so"
    if lib.exists():
        return lib
    extra = [f"-D{name.upper()}_USE_FLOAT"] if real == "float" else []
    tmp = d / f".{lib.name}.tmp"
    proc = subprocess.run(  # noqa: S603 - the compiler found above, on files this package wrote
        [cc, *cflags, *extra, "-fPIC", "-shared", "-o", str(tmp), str(src), "-lm"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    if proc.returncode != 0:
        msg = " | ".join((proc.stderr or proc.stdout).strip().splitlines()[:4])
        raise ExportError(f"{src}: the C compiler failed: {msg}")
    tmp.replace(lib)
    return lib


class CController:
    """The exported C controller, compiled and loaded, with :class:`~hosmc.realtime.RealtimeController`'s step.

    Parameters
    ----------
    source : ControllerParams or path
        Controller parameters (exported now into ``workdir``) or the directory (or ``NAME.json``) of an
        earlier export.
    Ts : float
        Sample period [s] passed as ``dt`` at every step.
    plant : Plant, optional
        With ``source`` parameters: the plant whose nominal model is compiled in.
    estimator : Estimator, optional
        With ``source`` parameters: the estimator stage compiled in (needs ``plant``).
    real : {"double", "float"}
        The real type the library is compiled with.
    workdir : path, optional
        Where to export parameters (default: a fresh temporary directory).

    Notes
    -----
    :meth:`step` needs the nominal model compiled in; :meth:`step_kernel` is the bare kernel with
    ``F_n, G_n`` given. ``u_prev=None`` means the previous returned control was applied (0 at the first
    sample), as in :class:`~hosmc.realtime.RealtimeController`.
    """

    def __init__(
        self, source: ControllerParams | str | os.PathLike[str], Ts: float, *, plant: Plant | None = None,
        estimator: Estimator | None = None, real: str = "double", workdir: str | os.PathLike[str] | None = None,
    ) -> None:  # fmt: skip
        if isinstance(source, ControllerParams):
            d = Path(workdir) if workdir is not None else Path(tempfile.mkdtemp(prefix="hosmc_export_"))
            res = export_c(source, d, plant=plant, estimator=estimator)
            manifest_path = d / f"{res.name}.json"
        else:
            if plant is not None or estimator is not None:
                raise ExportError("plant and estimator are fixed by the export; give them with parameters only")
            manifest_path = _existing_manifest(source)
        if not (isinstance(Ts, float | int) and math.isfinite(Ts) and Ts > 0):
            raise ExportError(f"'Ts' must be a positive number of seconds, got {Ts!r}")
        m = json.loads(Path(manifest_path).read_text())
        if m.get("vector") is not None:
            raise ExportError(
                f"{manifest_path}: the export of a plant with several axes; load it with CVectorController"
            )
        self.manifest: dict[str, Any] = m
        self.name: str = m["name"]
        self.Ts = float(Ts)
        self.real = real
        self.directory = Path(manifest_path).parent
        lib = compile_shared(self.directory, self.name, real=real)
        self._lib = ctypes.CDLL(str(lib))
        cr = ctypes.c_float if real == "float" else ctypes.c_double
        self._cr = cr
        plant_fields = (m["plant"] or {}).get("params", [])

        class PlantStruct(ctypes.Structure):
            _fields_ = [(f, cr) for f in plant_fields]

        fields: list[tuple[str, Any]] = [(f, cr) for f in m["params"]]
        if m["plant"] is not None:
            fields.append(("plant", PlantStruct))
        if m["estimator"] is not None:
            fields.append(("estimator", cr * 4))

        class Params(ctypes.Structure):
            _fields_ = fields

        sfields: list[tuple[str, Any]] = [("x", cr * max(len(m["state_names"]), 1))]
        if m["estimator"] is not None:
            sfields += [("est", cr * m["estimator_state"]), ("started", ctypes.c_int)]

        class State(ctypes.Structure):
            _fields_ = sfields

        self.params = Params()
        self._state = State()
        n_info = len(m["info_names"])
        self._info = (cr * max(n_info, 1))()
        self._n_info = n_info
        args = m["step_args"]
        self._args = args
        self._has_u_prev = "u_prev" in args
        self._model_args = [a for a in args if a not in ("F_n", "G_n")]
        lib_ = self._lib
        lib_[f"{self.name}_init"].argtypes = [ctypes.POINTER(Params), ctypes.POINTER(State)]
        lib_[f"{self.name}_init"].restype = None
        lib_[f"{self.name}_reset"].argtypes = [ctypes.POINTER(State)]
        lib_[f"{self.name}_reset"].restype = None
        self._step = lib_[f"{self.name}_step"]
        self._step.argtypes = [ctypes.POINTER(Params), ctypes.POINTER(State), *[cr] * len(args), ctypes.POINTER(cr)]
        self._step.restype = cr
        self._step_model = None
        if m["plant"] is not None:
            self._step_model = lib_[f"{self.name}_step_model"]
            self._step_model.argtypes = [ctypes.POINTER(Params), ctypes.POINTER(State), *[cr] * len(self._model_args),
                                         ctypes.POINTER(cr)]  # fmt: skip
            self._step_model.restype = cr
        self._pp = ctypes.byref(self.params)
        self._sp = ctypes.byref(self._state)
        lib_[f"{self.name}_init"](self._pp, self._sp)
        self.reset()

    def set_params(self, ctrl: ControllerParams) -> None:
        """Load other parameters of the same controller into the struct and restart from their initial state
        (options are numbers in the struct, so one compiled module serves every option value)."""
        check_same_law(self.name, self.manifest, ctrl)
        for f, v in zip(self.manifest["params"], ctrl.pack().tolist(), strict=True):
            setattr(self.params, f, v)
        self.reset()
        for i, v in enumerate(ctrl.initial_state().tolist()):
            self._state.x[i] = v

    @property
    def controller(self) -> ControllerParams:
        """The controller parameters the compiled module holds now (options decoded from their numbers)."""
        cls = get_controller(self.manifest["controller"])
        kw: dict[str, Any] = {}
        for f in self.manifest["params"]:
            v = float(getattr(self.params, f))
            if f in cls.OPTIONS:
                kw[f] = next(k for k, num in cls.OPTIONS[f].items() if float(num) == v)
            else:
                kw[f] = v
        return cls(**kw)

    # -- stepping --------------------------------------------------------------------------------------
    def step(self, t: float, x: float, x_dot: float, x_d: float = 0.0, x_d_dot: float = 0.0, x_d_ddot: float = 0.0,
             u_prev: float | None = None) -> float:  # fmt: skip
        """One sample through ``NAME_step_model`` (nominal model compiled in); returns ``u(t_k)``.

        Parameters are those of :meth:`hosmc.realtime.RealtimeController.step`.
        """
        if self._step_model is None:
            raise ExportError(f"{self.name}: exported without a plant model; use step_kernel(..., F_n, G_n)")
        vals = {"t": t, "dt": self.Ts, "x": x, "x_dot": x_dot, "x_d": x_d, "x_d_dot": x_d_dot, "x_d_ddot": x_d_ddot,
                "u_prev": self._u_last if u_prev is None else u_prev}  # fmt: skip
        u = self._step_model(self._pp, self._sp, *[vals[a] for a in self._model_args], self._info)
        self._u_last = u
        return float(u)

    def step_kernel(self, t: float, x: float, x_dot: float, x_d: float, x_d_dot: float, x_d_ddot: float,
                    F_n: float, G_n: float, u_prev: float | None = None) -> float:  # fmt: skip
        """One sample through ``NAME_step``, the bare kernel with the model values given."""
        vals = {"t": t, "dt": self.Ts, "x": x, "x_dot": x_dot, "x_d": x_d, "x_d_dot": x_d_dot, "x_d_ddot": x_d_ddot,
                "F_n": F_n, "G_n": G_n, "u_prev": self._u_last if u_prev is None else u_prev}  # fmt: skip
        u = self._step(self._pp, self._sp, *[vals[a] for a in self._args], self._info)
        self._u_last = u
        return float(u)

    def reset(self) -> None:
        """The initial state again (``NAME_reset``); the info signals read NaN until the next step."""
        self._lib[f"{self.name}_reset"](self._sp)
        for i in range(self._n_info):
            self._info[i] = math.nan
        self._u_last = 0.0

    @property
    def state(self) -> dict[str, float]:
        """The controller state the next step will use, by name (a copy)."""
        return {n: float(self._state.x[i]) for i, n in enumerate(self.manifest["state_names"])}

    @property
    def info(self) -> dict[str, float]:
        """The info signals of the last step, by name (a copy)."""
        return {n: float(self._info[i]) for i, n in enumerate(self.manifest["info_names"])}

    def info_array(self) -> list[float]:
        """The info signals of the last step in ``INFO_NAMES`` order."""
        return [float(self._info[i]) for i in range(self._n_info)]

    def __repr__(self) -> str:
        return f"CController({self.manifest['label']}, {self.real}, Ts={self.Ts!r}, dir={str(self.directory)!r})"


def scenario_controller(scenario: Any, name: str | None = None, *, real: str = "double",
                        workdir: str | os.PathLike[str] | None = None) -> CController | CVectorController:  # fmt: skip
    """The exported C controller of one of a scenario's controllers (default its first): its parameters, the
    plant's nominal model and the scenario's estimator compiled in, the scenario's ``Ts``; for a plant with
    several axes the :class:`CVectorController` of its laws (one per channel, or its one law on the whole
    state) and its estimators.

    Its signature is that of a ``hosmc hil control --factory`` function, so the real-time loop runs the C:
    ``hosmc hil control SCENARIO --controller NAME --token TOKEN --factory hosmc.export:scenario_controller``.
    """
    name = next(iter(scenario.controllers)) if name is None else name
    setup = scenario.setup(name)
    if isinstance(setup.plant, VectorPlant):
        ests = setup.estimators if any(e.kind != "none" for e in setup.estimators) else None
        return CVectorController(setup.laws, setup.Ts, plant=setup.plant, estimator=ests, real=real,
                                 workdir=workdir)  # fmt: skip
    est = setup.estimator if setup.estimator.kind != "none" else None
    return CController(setup.controller, setup.Ts, plant=setup.plant, estimator=est, real=real, workdir=workdir)


def _manifest_of(source: Any, plant: Any, workdir: Any, real: str, estimator: Any = None) -> Path:
    """The manifest of an export: of ``source`` laws exported now with ``plant`` (and ``estimator``) into
    ``workdir`` (default a fresh temporary directory), or the ``NAME.json`` (or its directory) ``source``
    names."""
    if isinstance(source, ControllerParams) or (
        isinstance(source, Sequence) and not isinstance(source, str) and source
        and all(isinstance(c, ControllerParams) for c in source)
    ):  # fmt: skip
        if not isinstance(plant, VectorPlant):
            raise ExportError(f"CVectorController: 'plant' must be a VectorPlant, got {type(plant).__name__}")
        d = Path(workdir) if workdir is not None else Path(tempfile.mkdtemp(prefix="hosmc_export_"))
        res = export_c(source, d, plant=plant, estimator=estimator, real=real)
        return d / f"{res.name}.json"
    if plant is not None or estimator is not None:
        raise ExportError("the plant and the estimator are fixed by the export; give them with parameters only")
    return _existing_manifest(source)


def _existing_manifest(source: Any) -> Path:
    """The manifest ``source`` names: a ``NAME.json`` of an export, or the directory holding exactly one."""
    p = Path(source)
    if p.is_dir():
        found = sorted(p.glob("*.json"))
        if len(found) != 1:
            raise ExportError(f"{p}: expected one NAME.json of an export, found {len(found)}")
        p = found[0]
    return p


class CVectorController:
    """The exported C controller of a plant with several axes, compiled and loaded (:mod:`hosmc.export.vector`,
    :mod:`hosmc.export.underactuated`).

    Parameters
    ----------
    source : ControllerParams, sequence of ControllerParams or path
        The laws (one for every channel or one per channel, or one underactuated law; exported now into
        ``workdir`` with ``plant``) or the directory (or ``NAME.json``) of an earlier export.
    Ts : float
        Sample period [s] passed as ``dt`` at every step.
    plant : VectorPlant, optional
        With laws: the plant whose nominal model is compiled in.
    real : {"double", "float"}
        The real type the library is compiled with.
    workdir : path, optional
        Where to export laws (default: a fresh temporary directory).
    estimator : Estimator or sequence of Estimator, optional
        With laws: the estimator stage compiled in (one for every channel or one per channel); :meth:`step`
        then takes the measurements and estimates the states channel by channel before the model and the laws.

    Notes
    -----
    :meth:`step` is ``NAME_step_model`` (the nominal model compiled in), :meth:`step_kernel` is ``NAME_step``
    with ``F_n``, ``G_n`` given, :meth:`nominal` is ``NAME_model``. ``u_prev=None`` means the previous
    returned control was applied (0 at the first sample). :attr:`code` is the last step's return code.
    :attr:`underactuated`: the export of one law on the whole state (:attr:`state` is then that law's, and
    :meth:`info_array` one row).
    """

    def __init__(
        self, source: ControllerParams | Sequence[ControllerParams] | str | os.PathLike[str], Ts: float, *,
        plant: VectorPlant | None = None, real: str = "double", workdir: str | os.PathLike[str] | None = None,
        estimator: Any = None,
    ) -> None:  # fmt: skip
        if real not in ("double", "float"):
            raise ExportError(f"real type must be 'double' or 'float', got {real!r}")
        manifest_path = _manifest_of(source, plant, workdir, real, estimator)
        if not (isinstance(Ts, float | int) and math.isfinite(Ts) and Ts > 0):
            raise ExportError(f"'Ts' must be a positive number of seconds, got {Ts!r}")
        m = json.loads(Path(manifest_path).read_text())
        if m.get("vector") is None:
            raise ExportError(f"{manifest_path}: the export of a plant with one axis; load it with CController")
        self.manifest: dict[str, Any] = m
        self.name: str = m["name"]
        self.n: int = m["vector"]["n"]
        self.m: int = m["vector"]["m"]
        self.underactuated: bool = bool(m.get("underactuated", False))
        rows = 1 if self.underactuated else self.n  # the laws: one per channel, or one on the whole state
        self.Ts = float(Ts)
        self.real = real
        self.directory = Path(manifest_path).parent
        self._lib = ctypes.CDLL(str(compile_shared(self.directory, self.name, real=real)))
        cr = ctypes.c_float if real == "float" else ctypes.c_double
        self._dtype = np.float32 if real == "float" else np.float64
        n, n_state, n_info = self.n, len(m["state_names"]), len(m["info_names"])

        class Law(ctypes.Structure):
            _fields_ = [(f, cr) for f in m["params"]]

        class PlantStruct(ctypes.Structure):
            _fields_ = [(f, cr) for f in m["plant"]["params"]]

        # the estimator stage, when exported: its packed fields per channel, its states and the started flag
        est = [("estimator", (cr * 4) * n)] if m.get("estimator") else []
        est_state = [("est", (cr * m["estimator_state"]) * n), ("started", ctypes.c_int)] if est else []

        class Params(ctypes.Structure):
            _fields_ = [("law", Law if self.underactuated else Law * n), ("plant", PlantStruct), *est]

        class State(ctypes.Structure):  # NAME_state: the laws' states (and the decoupling's memory)
            _fields_ = [("x", cr * max(n_state, 1))] if self.underactuated else [
                ("x", (cr * max(n_state, 1)) * n), ("w_prev", cr * n), ("u_cmd", cr * self.m),
                ("G_prev", cr * (n * self.m)), *est_state]  # fmt: skip

        self.params = Params()
        self._state = State()
        self._n_state = n_state
        self._n_info = n_info
        self._rows = rows
        self._info = np.full(rows * max(n_info, 1), np.nan, dtype=self._dtype)
        self._u = np.full(self.m, np.nan, dtype=self._dtype)  # kept between steps, as the loop's
        self.code = 0
        ptr = ctypes.POINTER(cr)
        self._ptr = ptr
        lib = self._lib
        lib[f"{self.name}_init"].argtypes = [ctypes.POINTER(Params), ctypes.POINTER(State)]
        lib[f"{self.name}_init"].restype = None
        lib[f"{self.name}_reset"].argtypes = [ctypes.POINTER(State)]
        lib[f"{self.name}_reset"].restype = None
        self._model = lib[f"{self.name}_model"]
        self._model.argtypes = [ctypes.POINTER(Params), cr, ptr, ptr, ptr, ptr]
        self._model.restype = None
        self._step = lib[f"{self.name}_step"]
        self._step.argtypes = [ctypes.POINTER(Params), ctypes.POINTER(State), cr, cr, *[ptr] * 10]
        self._step.restype = ctypes.c_int
        self._step_model = lib[f"{self.name}_step_model"]
        self._step_model.argtypes = [ctypes.POINTER(Params), ctypes.POINTER(State), cr, cr, *[ptr] * 8]
        self._step_model.restype = ctypes.c_int
        self._pp = ctypes.byref(self.params)
        self._sp = ctypes.byref(self._state)
        lib[f"{self.name}_init"](self._pp, self._sp)
        self.reset()

    def _arr(self, v: Any, size: int, what: str) -> Any:
        a = np.ascontiguousarray(v, dtype=self._dtype).reshape(-1)
        if a.shape != (size,):
            raise ExportError(f"{self.name}: {what} must have {size} entries, got {a.shape[0]}")
        return a

    def _inputs(self, q: Any, q_dot: Any, q_d: Any, q_d_dot: Any, q_d_ddot: Any) -> list[Any]:
        n = self.n
        z = np.zeros(n)
        vals = (q, q_dot, z if q_d is None else q_d, z if q_d_dot is None else q_d_dot,
                z if q_d_ddot is None else q_d_ddot)  # fmt: skip
        names = ("q", "q_dot", "q_d", "q_d_dot", "q_d_ddot")
        return [self._arr(v, n, k) for v, k in zip(vals, names, strict=True)]

    def _call(self, fn: Any, head: list[Any], arrays: list[Any], u_prev: Any) -> np.ndarray:
        up = self._u_last if u_prev is None else self._arr(u_prev, self.m, "u_prev")
        ptrs = [a.ctypes.data_as(self._ptr) for a in (*arrays, up, self._u, self._info)]
        self.code = int(fn(self._pp, self._sp, *head, *ptrs))
        self._u_last = self._u.copy()
        return self._u.astype(np.float64)

    def step(self, t: float, q: Any, q_dot: Any, q_d: Any = None, q_d_dot: Any = None, q_d_ddot: Any = None,
             u_prev: Any = None) -> np.ndarray:  # fmt: skip
        """One sample through ``NAME_step_model``; returns ``u(t_k)`` (m,) [input units]. References default
        to 0; ``u_prev`` (m,) is the input applied over the previous sample (None: the last returned ``u``)."""
        return self._call(self._step_model, [t, self.Ts], self._inputs(q, q_dot, q_d, q_d_dot, q_d_ddot), u_prev)

    def step_kernel(self, t: float, q: Any, q_dot: Any, q_d: Any, q_d_dot: Any, q_d_ddot: Any, F_n: Any, G_n: Any,
                    u_prev: Any = None) -> np.ndarray:  # fmt: skip
        """One sample through ``NAME_step``, with the model values ``F_n`` (n,) and ``G_n`` (n, m) given."""
        arrays = [*self._inputs(q, q_dot, q_d, q_d_dot, q_d_ddot), self._arr(F_n, self.n, "F_n"),
                  self._arr(G_n, self.n * self.m, "G_n")]  # fmt: skip
        return self._call(self._step, [t, self.Ts], arrays, u_prev)

    def nominal(self, t: float, q: Any, q_dot: Any) -> tuple[np.ndarray, np.ndarray]:
        """``(F_n (n,), G_n (n, m))`` of the compiled-in nominal model (``NAME_model``)."""
        qv, qdv = self._arr(q, self.n, "q"), self._arr(q_dot, self.n, "q_dot")
        F = np.empty(self.n, dtype=self._dtype)
        G = np.empty(self.n * self.m, dtype=self._dtype)
        self._model(self._pp, t, *[a.ctypes.data_as(self._ptr) for a in (qv, qdv, F, G)])
        return F.astype(np.float64), G.reshape(self.n, self.m).astype(np.float64)

    def set_params(self, laws: ControllerParams | Sequence[ControllerParams]) -> None:
        """Load other parameters of the same law (one for every channel or one per channel; the one law of an
        underactuated export) into the struct and restart from their initial states."""
        one = laws if isinstance(laws, ControllerParams) else None
        rows = self._rows
        seq = [one] * rows if one is not None else list(laws) if isinstance(laws, Sequence) else [laws]
        if len(seq) != rows:
            raise ExportError(f"{self.name}: {rows} law{'s' if rows > 1 else ''} of "
                              f"'{self.manifest.get('law', self.manifest['controller'])}' expected, got {len(seq)}")
        for c in seq:  # every law before any is written: a refusal leaves the struct as it was
            check_same_law(self.name, self.manifest, c)
        structs = [self.params.law] if self.underactuated else [self.params.law[i] for i in range(rows)]
        states = [self._state.x] if self.underactuated else [self._state.x[i] for i in range(rows)]
        for st, c in zip(structs, seq, strict=True):
            for f, v in zip(self.manifest["params"], c.pack().tolist(), strict=True):
                setattr(st, f, v)
        self.reset()
        for x, c in zip(states, seq, strict=True):
            for j, v in enumerate(c.initial_state().tolist()):
                x[j] = v

    def reset(self) -> None:
        """The initial states again (``NAME_reset``); the info signals read NaN until the next step."""
        self._lib[f"{self.name}_reset"](self._sp)
        self._info[:] = np.nan
        self._u_last = np.zeros(self.m, dtype=self._dtype)

    @property
    def state(self) -> np.ndarray:
        """The controller states the next step will use, (n, n_state); (n_state,) for an underactuated law (a
        copy)."""
        if self.underactuated:
            return np.array([float(self._state.x[j]) for j in range(self._n_state)])
        return np.array([[float(self._state.x[i][j]) for j in range(self._n_state)] for i in range(self.n)])

    def info_array(self) -> np.ndarray:
        """The info signals of the last step, (n, n_info) in ``INFO_NAMES`` order; (n_info,) for an
        underactuated law (a copy)."""
        a = self._info[: self._rows * self._n_info].astype(np.float64)
        return a if self.underactuated else a.reshape(self.n, self._n_info)

    @property
    def info(self) -> dict[str, np.ndarray]:
        """The info signals of the last step by name, each (n,) (one number for an underactuated law; a copy)."""
        a = self.info_array()
        return {name: a[..., j].copy() for j, name in enumerate(self.manifest["info_names"])}

    def __repr__(self) -> str:
        laws = self.manifest["label"] if self.underactuated else f"{self.manifest['label']} x {self.n}"
        return f"CVectorController({laws}, {self.real}, Ts={self.Ts!r}, dir={str(self.directory)!r})"
