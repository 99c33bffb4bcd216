"""References and disturbances as data: an offset, sines, pulses and piecewise-polynomial parts.

A :class:`Signal` is ``offset + sum_i A_i sin(w_i t + phi_i) + sum_j pulse_j(t) + sum_k piece_k(t)``.
References use the smooth part (everything but the pulses) and get ``x_d, x_d', x_d''`` analytically from
:func:`reference_eval`, the one evaluator of the compiled loop, the batch engine, the adapters and of
:meth:`Signal.evaluate` in Python. Disturbances (offset, sines, pulses) enter the plant in two places
(see :mod:`hosmc.plant`): ``rho`` adds to ``x''`` (the paper's gamma(t), rad/s^2 for the pendulum) and
``d_u`` adds to the input (a force, N).

The pieces, all packed as one piecewise polynomial each (docs/references.md lists them with units):

* :class:`Profile`: a level that moves by smooth steps (:class:`Step`, a polynomial transition of a given
  rise time whose first ``smoothness`` derivatives vanish at both ends) and ramps (:class:`Ramp`, linear,
  with corners rounded over ``blend`` seconds, or sharp);
* :class:`Piecewise`: breakpoints and polynomial coefficients, continuity checked at the breakpoints;
* :class:`Table`: times and values, interpolated by a cubic spline (SciPy's ``CubicSpline``).

Pulses are defined by start and duration in seconds, never by "one step". Inside the simulator the smooth
part is evaluated at every RK4 stage, while a pulse is integrated exactly over each sub-step (its average
over the sub-step is held), so the impulse a pulse delivers is the same for any ``Ts``. A pulse has no
derivatives, so a reference may not contain one (:data:`NO_PULSES`); pieces are for references only.
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ._jit import njit
from .validation import (
    FileInputError,
    InputError,
    ParameterError,
    check_choice,
    check_integer,
    check_number,
    read_input_file,
    short_repr,
)

__all__ = [
    "Sine", "Pulse", "Step", "Ramp", "Profile", "Piecewise", "Table", "PPoly", "Signal", "constant", "sine", "pulse",
    "zero", "smooth_step", "ramp", "profile", "piecewise", "table", "from_description", "reference_eval",
    "reference_many", "NO_PULSES", "PIECES", "OUTSIDE", "SPLINE_BC", "CONTINUITY_RTOL", "MAX_POINTS", "MAX_DEGREE",
    "MAX_CSV_BYTES",
]  # fmt: skip


def _finite_fields(obj: object, positive: tuple[str, ...] = ()) -> None:
    """Check every field of a frozen signal dataclass as a finite number and store it as a float.

    Any real number is accepted (NumPy scalars included); storing plain floats keeps equality, hashing
    and the JSON metadata independent of the type the caller used.
    """
    owner = type(obj).__name__
    for f in fields(obj):  # type: ignore[arg-type]
        v = check_number(owner, f.name, getattr(obj, f.name), lo=0.0 if f.name in positive else None,
                         lo_open=True)  # fmt: skip
        object.__setattr__(obj, f.name, v)


@dataclass(frozen=True)
class Sine:
    """``amplitude * sin(omega t + phase)``; omega [rad/s], phase [rad], amplitude in the signal's unit."""

    amplitude: float
    omega: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        _finite_fields(self)


@dataclass(frozen=True)
class Pulse:
    """Rectangular pulse of ``magnitude`` on ``[start, start + duration)``; times in seconds."""

    magnitude: float
    start: float
    duration: float = 1e-3

    def __post_init__(self) -> None:
        _finite_fields(self, positive=("duration",))


#: Why a reference refuses pulses, phrased to follow "must" (one text for every place that checks it).
NO_PULSES = (
    "contain no pulses: a rectangular pulse has no derivatives, and the controllers need x_d' and x_d''; "
    "write a smooth step (signals.smooth_step, scenario key reference.steps) instead"
)
#: Relative tolerance of the continuity check of a :class:`Piecewise` at its breakpoints.
CONTINUITY_RTOL = 1e-9
#: Largest number of points of a :class:`Table` (and of breakpoints of a :class:`Piecewise`).
MAX_POINTS = 10**6
#: Highest polynomial degree of a :class:`Piecewise` interval.
MAX_DEGREE = 15
#: What a piece is outside its breakpoints: ``"hold"`` the end value (derivatives 0), ``"extend"`` the end
#: polynomials continued.
OUTSIDE = ("hold", "extend")
#: Boundary conditions of a :class:`Table`'s cubic spline (SciPy's ``CubicSpline`` ``bc_type``).
SPLINE_BC = ("not-a-knot", "natural", "clamped")

# S_n(u) on [0, 1] in increasing powers: S(0) = 0, S(1) = 1, derivatives 1..n zero at both ends (degree 2n+1).
# n = 1 blends a ramp's corners at smoothness 2; n = 2 is the quintic ("minimum jerk"), n = 3 the septic.
_SMOOTHSTEP = {
    1: (0.0, 0.0, 3.0, -2.0),
    2: (0.0, 0.0, 0.0, 10.0, -15.0, 6.0),
    3: (0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0),
}


class PPoly(NamedTuple):
    """A piecewise polynomial as packed: coefficients in increasing powers of ``t - breaks[i]``, one row each.

    ``extend``: outside ``[breaks[0], breaks[-1]]`` the end polynomials continue; otherwise the value is held
    at ``left`` (before) and ``right`` (after), derivatives 0.
    """

    breaks: np.ndarray
    coefs: np.ndarray
    extend: bool
    left: float
    right: float


def _floats(owner: str, name: str, values: Any, *, min_len: int = 1) -> tuple[float, ...]:
    """A sequence of finite numbers as a tuple of floats (``min_len`` to :data:`MAX_POINTS` of them)."""
    if isinstance(values, str | bytes) or not hasattr(values, "__len__"):
        raise ParameterError(owner, name, "be a sequence of numbers", values)
    if not min_len <= len(values) <= MAX_POINTS:
        raise ParameterError(owner, name, f"hold {min_len} to {MAX_POINTS} numbers (it has {len(values)})", values)
    return tuple(check_number(owner, f"{name}[{i}]", v) for i, v in enumerate(values))


def _increasing(owner: str, name: str, t: tuple[float, ...]) -> None:
    for i in range(1, len(t)):
        if not t[i] > t[i - 1]:
            raise ParameterError(owner, f"{name}[{i}]", f"be > {name}[{i - 1}] = {t[i - 1]!r} (strictly increasing)",
                                 t[i])  # fmt: skip


def _poly_derivs(c: np.ndarray, tau: float, n: int) -> list[float]:
    """Value and the first ``n`` derivatives at ``tau`` of a polynomial in increasing powers (for checks)."""
    P = np.polynomial.polynomial
    out = []
    for _ in range(n + 1):
        out.append(float(P.polyval(tau, c)))
        c = P.polyder(c) if len(c) > 1 else np.zeros(1)
    return out


def _items(owner: str, name: str, items: Any, classes: tuple[type, ...]) -> tuple:
    if type(items) is tuple and not items:  # the default of every field: nothing to check (most signals)
        return items
    what = " or ".join(c.__name__ for c in classes)
    if isinstance(items, str | bytes) or not hasattr(items, "__iter__"):
        raise ParameterError(owner, name, f"be a sequence of {what}", items)
    items = tuple(items)
    for item in items:
        if not isinstance(item, classes):
            raise ParameterError(owner, name, f"hold only {what} items", item)
    return items


def _pp_pack(breaks: list[float], coefs: list[np.ndarray], extend: bool, left: float, right: float) -> PPoly:
    nc = max(len(c) for c in coefs)
    C = np.zeros((len(coefs), nc))
    for i, c in enumerate(coefs):
        C[i, : len(c)] = c
    return PPoly(np.array(breaks, dtype=np.float64), C, bool(extend), float(left), float(right))


@dataclass(frozen=True)
class Step:
    """A smooth move of a :class:`Profile` to level ``to`` [x-units] over ``[at, at + rise]`` [s].

    ``x(t) = a + (to - a) S_n((t - at) / rise)``, ``a`` the level before the move, ``S_n`` the polynomial of
    degree ``2n + 1`` whose derivatives 1..n vanish at both ends, ``n = smoothness``: 2 is the quintic
    ``10u^3 - 15u^4 + 6u^5`` ("minimum jerk": ``x, x', x''`` continuous), 3 the septic (``x'''`` also).
    ``rise`` is the whole transition (0 to 100 %), > 0; the 10-90 % rise time of the quintic is 0.51 rise.
    """

    at: float
    to: float
    rise: float
    smoothness: int = 2

    def __post_init__(self) -> None:
        for name, lo in (("at", None), ("to", None), ("rise", 0.0)):
            object.__setattr__(self, name, check_number("Step", name, getattr(self, name), lo=lo, lo_open=True))
        object.__setattr__(self, "smoothness", check_integer("Step", "smoothness", self.smoothness, lo=2, hi=3))

    @property
    def end(self) -> float:
        """Time the move reaches ``to`` [s]."""
        return self.at + self.rise

    def intervals(self, a: float) -> list[tuple[float, np.ndarray]]:
        """``[(start [s], coefficients)]`` of the move from level ``a`` (increasing powers of local time)."""
        c = np.array(_SMOOTHSTEP[self.smoothness]) * (self.to - a) / self.rise ** np.arange(2 * self.smoothness + 2)
        c[0] = a
        return [(self.at, c)]

    def describe(self) -> dict:
        """Plain data (``kind`` ``"step"``)."""
        return {"kind": "step"} | vars(self)


@dataclass(frozen=True)
class Ramp:
    """A linear move of a :class:`Profile` to level ``to`` [x-units] over ``[at, at + duration]`` [s].

    ``blend = 0`` (the default): sharp corners; ``x'`` jumps at ``at`` and ``at + duration`` and ``x''`` is
    taken as 0 everywhere (at a corner, the interval that starts there gives the value), so a controller sees
    a bounded ``x''`` where the true one is an impulse. ``0 < blend <= duration / 2`` [s]: each corner is
    rounded inside the move, ``x'`` rising from 0 to the slope ``(to - a) / (duration - blend)`` over
    ``[at, at + blend]`` as ``S_{n-1}`` (see :class:`Step`, ``n = smoothness``) and falling back over the
    last ``blend`` seconds, so that ``x, x', x''`` are continuous.
    """

    at: float
    to: float
    duration: float
    blend: float = 0.0
    smoothness: int = 2

    def __post_init__(self) -> None:
        for name, lo in (("at", None), ("to", None), ("duration", 0.0)):
            object.__setattr__(self, name, check_number("Ramp", name, getattr(self, name), lo=lo, lo_open=True))
        blend = check_number("Ramp", "blend", self.blend)
        if not 0.0 <= blend <= 0.5 * self.duration:
            raise ParameterError("Ramp", "blend", f"be in [0, duration / 2 = {0.5 * self.duration:g}] s", self.blend)
        object.__setattr__(self, "blend", blend)
        object.__setattr__(self, "smoothness", check_integer("Ramp", "smoothness", self.smoothness, lo=2, hi=3))

    @property
    def end(self) -> float:
        """Time the move reaches ``to`` [s]."""
        return self.at + self.duration

    def intervals(self, a: float) -> list[tuple[float, np.ndarray]]:
        """``[(start [s], coefficients)]`` of the move from level ``a`` (increasing powers of local time)."""
        d, w = self.duration, self.blend
        if w == 0.0:
            return [(self.at, np.array([a, (self.to - a) / d]))]
        s = (self.to - a) / (d - w)
        # first corner: x' = s S(tau / w), so x = a + s w Pi(tau / w), Pi the integral of S from 0 (Pi(1) = 1/2);
        # the second corner mirrors it: x = x2 + s tau - s w Pi(tau / w)
        pi_ = np.polynomial.polynomial.polyint(np.array(_SMOOTHSTEP[self.smoothness - 1]))
        scaled = s * w * pi_ / w ** np.arange(len(pi_), dtype=float)
        first = scaled.copy()
        first[0] = a
        last = -scaled
        last[0] = a + s * (d - 1.5 * w)
        last[1] += s
        out = [(self.at, first)]
        if d > 2.0 * w:
            out.append((self.at + w, np.array([a + 0.5 * s * w, s])))
        out.append((self.at + d - w, last))
        return out

    def describe(self) -> dict:
        """Plain data (``kind`` ``"ramp"``)."""
        return {"kind": "ramp"} | vars(self)


@dataclass(frozen=True)
class Profile:
    """A level [x-units] that starts at ``start`` and moves by smooth steps and ramps, in time order.

    Each move goes from the level the previous one reached to its ``to``. A move starts at or after the end
    of the previous one, so every ``to`` is reached exactly at its move's end. Before the first move the
    level is ``start`` and after the last one the last ``to``, both with zero derivatives.
    """

    start: float = 0.0
    moves: tuple[Step | Ramp, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", check_number("Profile", "start", self.start))
        moves = _items("Profile", "moves", self.moves, (Step, Ramp))
        for i in range(1, len(moves)):
            prev = moves[i - 1].end
            if not moves[i].at >= prev:
                raise ParameterError(
                    "Profile", f"moves.{i}.at", f"be >= {prev!r} s, the end of the previous move (moves are in time "
                    "order and do not overlap)", moves[i].at,
                )  # fmt: skip
        object.__setattr__(self, "moves", moves)

    def ppoly(self) -> PPoly:
        """The profile as one piecewise polynomial, held at ``start`` before and at the last level after."""
        if not self.moves:
            return _pp_pack([0.0, 1.0], [np.array([self.start])], False, self.start, self.start)
        starts: list[float] = []
        coefs: list[np.ndarray] = []
        level, end = self.start, -math.inf
        for mv in self.moves:
            if starts and mv.at > end:
                starts.append(end)
                coefs.append(np.array([level]))  # the level held between two moves
            for t, c in mv.intervals(level):
                starts.append(t)
                coefs.append(c)
            level, end = mv.to, mv.end
        return _pp_pack([*starts, end], coefs, False, self.start, level)

    def describe(self) -> dict:
        """Plain data (``kind`` ``"profile"``)."""
        return {"kind": "profile", "start": self.start, "moves": [m.describe() for m in self.moves]}


@dataclass(frozen=True)
class Piecewise:
    """A piecewise polynomial: on ``[breaks[i], breaks[i+1])`` the value is ``sum_k c[i][k] (t - breaks[i])^k``.

    ``breaks`` [s]: strictly increasing, at least 2. ``coefficients``: one row per interval in increasing
    powers (value [x-units], slope [x-units/s], half the second derivative [x-units/s^2], ...), at most
    degree :data:`MAX_DEGREE`. ``continuity`` (0, 1 or 2): the value and the derivatives up to this order
    must agree at every interior breakpoint, to :data:`CONTINUITY_RTOL` relative; a higher derivative may
    jump there, and the interval that starts at a breakpoint gives its value. ``outside``: ``"hold"`` the
    end values with zero derivatives, or ``"extend"`` the end polynomials (:data:`OUTSIDE`).
    """

    breaks: tuple[float, ...]
    coefficients: tuple[tuple[float, ...], ...]
    continuity: int = 2
    outside: str = "hold"

    def __post_init__(self) -> None:
        own = "Piecewise"
        br = _floats(own, "breaks", self.breaks, min_len=2)
        _increasing(own, "breaks", br)
        rows = self.coefficients
        if isinstance(rows, str | bytes) or not hasattr(rows, "__len__") or len(rows) != len(br) - 1:
            raise ParameterError(own, "coefficients", f"hold one row per interval ({len(br) - 1})", rows)
        rows = tuple(_floats(own, f"coefficients[{i}]", r) for i, r in enumerate(rows))
        for i, r in enumerate(rows):
            if len(r) > MAX_DEGREE + 1:
                raise ParameterError(own, f"coefficients[{i}]", f"have at most {MAX_DEGREE + 1} coefficients", r)
        object.__setattr__(self, "breaks", br)
        object.__setattr__(self, "coefficients", rows)
        object.__setattr__(self, "continuity", check_integer(own, "continuity", self.continuity, lo=0, hi=2))
        object.__setattr__(self, "outside", check_choice(own, "outside", self.outside, OUTSIDE))
        for i in range(1, len(rows)):
            left = _poly_derivs(np.array(rows[i - 1]), br[i] - br[i - 1], self.continuity)
            right = _poly_derivs(np.array(rows[i]), 0.0, self.continuity)
            for k, (a, b) in enumerate(zip(left, right, strict=True)):
                if abs(a - b) > CONTINUITY_RTOL * max(1.0, abs(a), abs(b)):
                    what = ("value", "first derivative", "second derivative")[k]
                    raise ParameterError(
                        own, f"coefficients[{i}]", f"continue the {what} at breaks[{i}] = {br[i]!r} s ({a!r} on the "
                        f"left, {b!r} on the right; continuity = {self.continuity})", list(rows[i]),
                    )  # fmt: skip

    def ppoly(self) -> PPoly:
        """The packed form."""
        rows = [np.array(r) for r in self.coefficients]
        right = float(np.polynomial.polynomial.polyval(self.breaks[-1] - self.breaks[-2], rows[-1]))
        return _pp_pack(list(self.breaks), rows, self.outside == "extend", rows[0][0], right)

    def describe(self) -> dict:
        """Plain data (``kind`` ``"piecewise"``)."""
        return {"kind": "piecewise", "breaks": list(self.breaks), "coefficients": [list(r) for r in self.coefficients],
                "continuity": self.continuity, "outside": self.outside}  # fmt: skip


@dataclass(frozen=True)
class Table:
    """Tabulated ``times`` [s] and ``values`` [x-units], interpolated by a cubic spline (``x, x', x''`` continuous).

    At least 2 points, times strictly increasing, values finite. The spline is SciPy's
    ``CubicSpline(times, values, bc_type=bc)``, ``bc`` one of :data:`SPLINE_BC` (``"natural"``: ``x'' = 0``
    at the ends; ``"clamped"``: ``x' = 0`` at the ends); it passes through every point, and its coefficients
    are what the loop evaluates. ``outside``: ``"hold"`` the first and last values (derivatives 0) or
    ``"extend"`` the end cubics. ``source``: where the points were read from (metadata only).
    """

    times: tuple[float, ...]
    values: tuple[float, ...]
    bc: str = "not-a-knot"
    outside: str = "hold"
    source: str = field(default="", compare=False)
    _pp: PPoly | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        t = _floats("Table", "times", self.times, min_len=2)
        _increasing("Table", "times", t)
        x = _floats("Table", "values", self.values, min_len=2)
        if len(x) != len(t):
            raise ParameterError("Table", "values", f"hold one value per time ({len(t)})", f"{len(x)} values")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "values", x)
        object.__setattr__(self, "bc", check_choice("Table", "bc", self.bc, SPLINE_BC))
        object.__setattr__(self, "outside", check_choice("Table", "outside", self.outside, OUTSIDE))
        if not isinstance(self.source, str):
            raise ParameterError("Table", "source", "be a string", self.source)
        from scipy.interpolate import CubicSpline  # SciPy (extras cli, stats), imported where it is used

        ta, xa = np.array(t), np.array(x)
        with np.errstate(all="ignore"):  # an overflow is reported below, naming the point, not as a warning
            dx, dt = np.diff(xa), np.diff(ta)
            slope = dx / dt
        bad = np.flatnonzero(~np.isfinite(slope))
        if bad.size:
            i = int(bad[0])
            if not np.isfinite(dx[i]):
                raise ParameterError("Table", f"values[{i + 1}]", f"differ from values[{i}] by a finite number "
                                     f"(values[{i}] = {x[i]!r})", x[i + 1])  # fmt: skip
            raise ParameterError("Table", f"times[{i + 1}]", f"be far enough from times[{i}] = {t[i]!r} for a finite "
                                 f"slope ({x[i + 1] - x[i]!r} over {float(dt[i])!r} s)", t[i + 1])  # fmt: skip
        with np.errstate(all="ignore"):
            try:
                cs = CubicSpline(ta, xa, bc_type=self.bc)
            except ValueError:  # SciPy refuses what overflows in its own steps (values near the float range)
                cs = None
        if cs is None:
            big = max(range(len(x)), key=lambda j: abs(x[j]))
            raise ParameterError("Table", f"values[{big}]", "be small enough for a spline of finite coefficients "
                                 "(SciPy's CubicSpline overflows)", x[big])  # fmt: skip
        if not np.all(np.isfinite(cs.c)):
            i = int(np.flatnonzero(~np.all(np.isfinite(cs.c), axis=0))[0])
            raise ParameterError("Table", f"times[{i + 1}]", f"give a spline with finite coefficients on [times[{i}], "
                                 f"times[{i + 1}]] (points too close for their values)", t[i + 1])  # fmt: skip
        coefs = [cs.c[::-1, i].copy() for i in range(cs.c.shape[1])]  # SciPy stores decreasing powers
        object.__setattr__(self, "_pp", _pp_pack(list(t), coefs, self.outside == "extend", x[0], x[-1]))

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str], *, bc: str = "not-a-knot", outside: str = "hold") -> Table:
        """Read two comma-separated columns, time [s] and value; a first line that is not numbers is a header.

        ``#`` starts a comment. A file that cannot be read or a malformed line raises
        :class:`hosmc.validation.InputError` naming the file and the line.
        """
        p = Path(path)
        try:
            lines = read_input_file(p, limit=MAX_CSV_BYTES, what="file").decode("utf-8").splitlines()
        except FileInputError as err:
            raise InputError(f"reference table {p}: {err.problem}") from None
        except UnicodeDecodeError:
            raise InputError(f"reference table {p}: not a UTF-8 text file") from None
        t: list[float] = []
        x: list[float] = []
        header_ok = True
        for n, line in enumerate(lines, 1):
            text = line.split("#", 1)[0].strip()
            if not text:
                continue
            cells = text.split(",")
            try:
                if len(cells) != 2:
                    raise ValueError(text)
                tv, xv = float(cells[0]), float(cells[1])
            except ValueError:
                if header_ok:
                    header_ok = False
                    continue  # the header
                raise InputError(
                    f"reference table {p}: line {n}: expected two numbers 'time, value' (got {short_repr(line)})"
                ) from None
            header_ok = False
            t.append(tv)
            x.append(xv)
        try:
            return cls(tuple(t), tuple(x), bc, outside, str(p))
        except ParameterError as err:
            raise InputError(f"reference table {p}: {err}") from None

    def ppoly(self) -> PPoly:
        """The spline's packed form."""
        assert self._pp is not None
        return self._pp

    def describe(self) -> dict:
        """Plain data (``kind`` ``"table"``)."""
        return {"kind": "table", "times": list(self.times), "values": list(self.values), "bc": self.bc,
                "outside": self.outside, "source": self.source}  # fmt: skip


#: Largest CSV file of a :class:`Table`, in bytes.
MAX_CSV_BYTES = 64 * 2**20
#: The kinds of piece a signal may hold, by the ``kind`` of their :meth:`describe`.
PIECES: dict[str, type] = {"profile": Profile, "piecewise": Piecewise, "table": Table}


@dataclass(frozen=True)
class Signal:
    """``offset + sines + pulses + pieces``. ``Signal()`` is identically zero.

    ``pieces`` (:class:`Profile`, :class:`Piecewise`, :class:`Table`) are for references: the simulator
    refuses them in a disturbance.
    """

    offset: float = 0.0
    sines: tuple[Sine, ...] = field(default_factory=tuple)
    pulses: tuple[Pulse, ...] = field(default_factory=tuple)
    pieces: tuple[Profile | Piecewise | Table, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        object.__setattr__(self, "offset", check_number("Signal", "offset", self.offset))
        for name, cls in (("sines", (Sine,)), ("pulses", (Pulse,)), ("pieces", tuple(PIECES.values()))):
            object.__setattr__(self, name, _items("Signal", name, getattr(self, name), cls))

    def __add__(self, other: Signal) -> Signal:
        return Signal(
            self.offset + other.offset, self.sines + other.sines, self.pulses + other.pulses, self.pieces + other.pieces
        )

    def pack(self) -> np.ndarray:
        """Layout ``[offset, n_s, (A, w, phi) * n_s, n_p, (M, start, duration) * n_p, n_pc, piece * n_pc]``.

        A piece is ``[m, n_c, extend, left, right, breaks (m + 1), coefficients (m x n_c, row-major)]``
        (:class:`PPoly`), float64. A row zero-padded at its end (as the batch engine pads) reads the same.
        """
        out = [self.offset, float(len(self.sines))]  # read back by _sine, _pulse and the count accessors
        for s in self.sines:
            out += [s.amplitude, s.omega, s.phase]
        out.append(float(len(self.pulses)))
        for p in self.pulses:
            out += [p.magnitude, p.start, p.duration]
        out.append(float(len(self.pieces)))
        parts = [np.array(out, dtype=np.float64)]
        for pc in self.pieces:
            pp = pc.ppoly()
            m, nc = pp.coefs.shape
            parts += [np.array([m, nc, float(pp.extend), pp.left, pp.right]), pp.breaks, pp.coefs.ravel()]
        return np.concatenate(parts)

    @property
    def is_smooth(self) -> bool:
        """True when the signal has no pulses (so it can be a reference)."""
        return not self.pulses

    def evaluate(self, t: np.ndarray | float) -> np.ndarray:
        """``x, x', x''`` of the smooth part (all but the pulses) at times ``t`` [s], shape ``t.shape + (3,)``.

        The numbers are the simulation loop's, bit for bit: the same :func:`reference_eval` computes them.
        """
        t = np.asarray(t, dtype=np.float64)
        out = np.empty((t.size, 3))
        reference_many(self.pack(), np.ascontiguousarray(t.ravel()), out)
        return out.reshape(*t.shape, 3)

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        """Point values at times ``t`` (pulses included; for plots and checks)."""
        t = np.asarray(t, dtype=float)
        y = self.evaluate(t)[..., 0]
        for p in self.pulses:
            y = y + np.where((t >= p.start) & (t < p.start + p.duration), p.magnitude, 0.0)
        return y

    def describe(self) -> dict:
        """Plain-data description for metadata; :func:`from_description` rebuilds the signal from it."""
        out = {
            "offset": self.offset,
            "sines": [vars(s) | {} for s in self.sines],
            "pulses": [vars(p) | {} for p in self.pulses],
        }
        if self.pieces:
            out["pieces"] = [pc.describe() for pc in self.pieces]
        return out


def from_description(d: dict) -> Signal:
    """The :class:`Signal` of a :meth:`Signal.describe` dictionary (as read back from run metadata)."""

    def move(m: dict) -> Step | Ramp:
        m = dict(m)
        return (Step if m.pop("kind") == "step" else Ramp)(**m)

    pieces: list[Profile | Piecewise | Table] = []
    for pc in d.get("pieces", []):
        if pc["kind"] == "profile":
            pieces.append(Profile(pc["start"], tuple(move(m) for m in pc["moves"])))
        elif pc["kind"] == "piecewise":
            rows = tuple(tuple(r) for r in pc["coefficients"])
            pieces.append(Piecewise(tuple(pc["breaks"]), rows, pc["continuity"], pc["outside"]))
        else:
            pieces.append(Table(tuple(pc["times"]), tuple(pc["values"]), pc["bc"], pc["outside"], pc["source"]))
    sines = tuple(Sine(**s) for s in d["sines"])
    return Signal(d["offset"], sines, tuple(Pulse(**p) for p in d["pulses"]), tuple(pieces))


def zero() -> Signal:
    """The zero signal."""
    return Signal()


def constant(value: float) -> Signal:
    """A constant signal (a set-point reference)."""
    return Signal(offset=value)


def sine(amplitude: float, omega: float, phase: float = 0.0, offset: float = 0.0) -> Signal:
    """``offset + amplitude sin(omega t + phase)``."""
    return Signal(offset=offset, sines=(Sine(amplitude, omega, phase),))


def pulse(magnitude: float, start: float, duration: float = 1e-3) -> Signal:
    """A single rectangular pulse (default 1 ms, reconstruction §1.3)."""
    return Signal(pulses=(Pulse(magnitude, start, duration),))


_UNSET: Any = object()


def _offset(func: str, offset: float, start: Any) -> float:
    """``offset``, or the deprecated ``start`` keyword of the same meaning (with a DeprecationWarning)."""
    if start is _UNSET:
        return offset
    if offset != 0.0:
        raise InputError(f"{func}: give the level before the move as 'offset' only ('start' is its old name)")
    warnings.warn(
        f"{func}(start=...) is deprecated: the level before the move is 'offset' (as reference.offset in "
        "scenario files); 'start' reads as a time, as in pulse() and Pulse", DeprecationWarning, stacklevel=3,
    )  # fmt: skip
    return start


def smooth_step(
    to: float, *, rise: float, at: float = 0.0, offset: float = 0.0, smoothness: int = 2, start: Any = _UNSET
) -> Signal:
    """A smooth step from level ``offset`` to ``to`` [x-units] over ``[at, at + rise]`` [s] (:class:`Step`).

    ``start`` is the deprecated name of ``offset`` (a level, where :func:`pulse`'s ``start`` is a time).

    Examples
    --------
    >>> r = smooth_step(1.0, at=0.5, rise=0.2)
    >>> r.evaluate([0.5, 0.6, 0.7]).round(6).tolist()
    [[0.0, 0.0, 0.0], [0.5, 9.375, 0.0], [1.0, 0.0, 0.0]]
    """
    level = _offset("smooth_step", offset, start)
    return Signal(pieces=(Profile(level, (Step(at, to, rise, smoothness),)),))


def ramp(
    to: float, *, duration: float, at: float = 0.0, blend: float = 0.0, offset: float = 0.0, smoothness: int = 2,
    start: Any = _UNSET,
) -> Signal:
    """A ramp from level ``offset`` to ``to`` [x-units] over ``[at, at + duration]`` [s], corners rounded over
    ``blend``.

    See :class:`Ramp` for the corners (sharp with ``blend = 0``: ``x''`` taken as 0). ``start`` is the
    deprecated name of ``offset``.
    """
    level = _offset("ramp", offset, start)
    return Signal(pieces=(Profile(level, (Ramp(at, to, duration, blend, smoothness),)),))


def profile(offset: float = 0.0, *moves: Step | Ramp, start: Any = _UNSET) -> Signal:
    """A sequence of smooth steps and ramps from level ``offset`` (:class:`Profile`); ``start`` is its
    deprecated name."""
    return Signal(pieces=(Profile(_offset("profile", offset, start), moves),))


def piecewise(breaks: Any, coefficients: Any, continuity: int = 2, outside: str = "hold") -> Signal:
    """A piecewise polynomial (:class:`Piecewise`; coefficients in increasing powers of ``t - breaks[i]``)."""
    return Signal(pieces=(Piecewise(tuple(breaks), tuple(tuple(r) for r in coefficients), continuity, outside),))


def table(times: Any, values: Any, bc: str = "not-a-knot", outside: str = "hold") -> Signal:
    """A cubic spline through ``(times [s], values)`` (:class:`Table`)."""
    return Signal(pieces=(Table(tuple(times), tuple(values), bc, outside),))


# -- kernels --------------------------------------------------------------------------------------
# The layout of Signal.pack is read by the four accessors below and nowhere else: a new field changes them
# and pack, and every kernel follows.

#: Floats per sine (amplitude, omega, phase) and per pulse (magnitude, start, duration) in :meth:`Signal.pack`.
_SINE_WIDTH = 3
_PULSE_WIDTH = 3


@njit(inline="always")
def _sine(sig: np.ndarray, i: int) -> tuple[float, float, float]:
    """``(amplitude, omega, phase)`` of sine ``i`` of a packed signal (``0 <= i < int(sig[1])``)."""
    j = 2 + _SINE_WIDTH * i
    return sig[j], sig[j + 1], sig[j + 2]


@njit(inline="always")
def _pulse_count_at(sig: np.ndarray) -> int:
    """Index of the pulse count in a packed signal (the pulses follow it)."""
    return 2 + _SINE_WIDTH * int(sig[1])


@njit(inline="always")
def _pulse(sig: np.ndarray, j0: int, i: int) -> tuple[float, float, float]:
    """``(magnitude, start, duration)`` of pulse ``i``; ``j0`` from :func:`_pulse_count_at`."""
    j = j0 + 1 + _PULSE_WIDTH * i
    return sig[j], sig[j + 1], sig[j + 2]


@njit(inline="always")
def _piece_count_at(sig: np.ndarray) -> int:
    """Index of the piece count in a packed signal (the pieces follow it, see :func:`_pieces_eval`)."""
    j0 = _pulse_count_at(sig)
    return j0 + 1 + _PULSE_WIDTH * int(sig[j0])


@njit
def signal_smooth(sig: np.ndarray, t: float) -> float:
    """Smooth part (offset + sines) of a packed signal at time ``t``."""
    y = sig[0]
    for i in range(int(sig[1])):
        a, w, ph = _sine(sig, i)
        y += a * math.sin(w * t + ph)
    return y


@njit
def signal_pulse_average(sig: np.ndarray, ta: float, tb: float) -> float:
    """Average of the signal's pulses over ``[ta, tb]`` (exact impulse over a sub-step)."""
    j0 = _pulse_count_at(sig)
    acc = 0.0
    for i in range(int(sig[j0])):
        mag, start, dur = _pulse(sig, j0, i)
        lo = max(ta, start)
        hi = min(tb, start + dur)
        if hi > lo:
            acc += mag * (hi - lo)
    return acc / (tb - ta)


@njit
def signal_pulses_onto(sig: np.ndarray, t: float, y: float) -> float:
    """``y`` plus, in order, the magnitude of each pulse of a packed signal that is on at ``t``: the point value
    of a signal whose smooth part at ``t`` is ``y`` (a loop that has that part already need not compute it
    again)."""
    j0 = _pulse_count_at(sig)
    for i in range(int(sig[j0])):
        mag, start, dur = _pulse(sig, j0, i)
        if start <= t < start + dur:
            y += mag
    return y


@njit
def signal_point(sig: np.ndarray, t: float) -> float:
    """Point value, pulses included (recorded in traces)."""
    return signal_pulses_onto(sig, t, signal_smooth(sig, t))


#: :func:`signal_smooth`, :func:`signal_pulse_average`, :func:`signal_point` and :func:`signal_pulses_onto`, the same
#: functions compiled to be inlined (numba ``inline="always"``) for the compiled loops (the scalar loop, and the loop
#: of plants with several axes, which evaluates them (n + m) times at each RK4 stage): one implementation, compiled
#: two ways. Called, each cost a call with an array struct (seven words) and kept the compiler from merging or
#: hoisting anything across it: the scalar loops ran measurably slower so (benchmarks/ab.py).
signal_smooth_inline = njit(getattr(signal_smooth, "py_func", signal_smooth), cache=False, inline="always")
signal_pulse_average_inline = njit(
    getattr(signal_pulse_average, "py_func", signal_pulse_average), cache=False, inline="always"
)
signal_point_inline = njit(getattr(signal_point, "py_func", signal_point), cache=False, inline="always")
signal_pulses_onto_inline = njit(getattr(signal_pulses_onto, "py_func", signal_pulses_onto), cache=False,
                                 inline="always")


@njit
def _pieces_eval(sig: np.ndarray, j: int, t: float) -> tuple[float, float, float]:
    """Sum of ``(x, x', x'')`` at ``t`` of the packed pieces whose count is at ``sig[j]`` (layout of
    :meth:`Signal.pack`): the interval by bisection, then Horner's scheme for the value and two derivatives."""
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    n_pc = int(sig[j])
    j += 1
    for _ in range(n_pc):
        m = int(sig[j])
        nc = int(sig[j + 1])
        extend = sig[j + 2] != 0.0
        tb = j + 5
        cb = tb + m + 1
        j = cb + m * nc
        if t < sig[tb]:
            if not extend:
                r0 += sig[tb - 2]
                continue
            i = 0
        elif t >= sig[tb + m]:
            if not extend:
                r0 += sig[tb - 1]
                continue
            i = m - 1
        else:
            lo = 0
            hi = m  # invariant: breaks[lo] <= t < breaks[hi]
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if t >= sig[tb + mid]:
                    lo = mid
                else:
                    hi = mid
            i = lo
        tau = t - sig[tb + i]
        c = cb + i * nc
        p = 0.0
        d1 = 0.0
        d2 = 0.0
        for k in range(nc - 1, -1, -1):
            d2 = d2 * tau + d1
            d1 = d1 * tau + p
            p = p * tau + sig[c + k]
        r0 += p
        r1 += d1
        r2 += 2.0 * d2
    return r0, r1, r2


@njit(inline="always")  # numba inlines it into the loop, where LLVM would not (it calls _pieces_eval)
def reference_eval(sig: np.ndarray, t: float) -> tuple[float, float, float]:
    """``(x_d, x_d', x_d'')`` of the smooth part (offset, sines, pieces) of a packed signal, analytically.

    The one evaluator of references: the simulation loop, the batch engine, the adapters and
    :meth:`Signal.evaluate` call it. A signal without pieces costs one more read than offset and sines.
    """
    r0 = sig[0]
    r1 = 0.0
    r2 = 0.0
    for i in range(int(sig[1])):
        a, w, phase = _sine(sig, i)
        ph = w * t + phase
        s = math.sin(ph)
        r0 += a * s
        r1 += a * w * math.cos(ph)
        r2 -= a * w * w * s
    j = _piece_count_at(sig)
    if sig[j] != 0.0:
        p0, p1, p2 = _pieces_eval(sig, j, t)
        r0 += p0
        r1 += p1
        r2 += p2
    return r0, r1, r2


@njit
def reference_many(sig: np.ndarray, t: np.ndarray, out: np.ndarray) -> None:
    """:func:`reference_eval` at every time of ``t``, into the rows of ``out`` (shape ``(len(t), 3)``)."""
    for k in range(t.shape[0]):
        r0, r1, r2 = reference_eval(sig, t[k])
        out[k, 0] = r0
        out[k, 1] = r1
        out[k, 2] = r2
