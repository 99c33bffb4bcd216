"""The readings of the paper the reproduction rests on: the table of reconstruction §5, with the values used.

Each row names an entry of the table of ambiguities in docs/reconstruction.md §5, its confidence tag
(EXACT, RECON, INFERRED, GUESS, deviation, finding), what the paper leaves open, the reading used here
with the values read from the scenario files (never typed here), and the variant files that try another
reading.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

from ..controllers import REGISTRY as CONTROLLERS
from ..scenario import Scenario
from .data import PROPOSED
from .fmt import g

__all__ = ["ASSUMPTION_COLUMNS", "assumption_rows"]

#: Columns of :func:`assumption_rows`.
ASSUMPTION_COLUMNS: tuple[str, ...] = (
    "reconstruction §5 #", "tag", "issue", "reading used here (values from the scenario files)", "variant files",
)  # fmt: skip

_SINGULAR_TEXT = {
    "smooth": "1/(s'' − ε) replaced by s''/(s''² + ε²), bounded by 1/(2ε) "
    "(deviation, recommended in reconstruction §5 #9)",
    "bounded": "1/(s'' − ε) replaced by 1/(s'' + ε·sgn⁺ s'') (deviation)",
    "paper": "the literal 1/(s'' − ε) (unbounded)",
}

def assumption_rows(base: Mapping[str, Scenario], variant_files: Mapping[str, Sequence[str]]) -> list[tuple[str, ...]]:
    """Every entry of reconstruction §5, with the values actually used (read from the scenario files).

    Parameters
    ----------
    base : mapping of str to Scenario
        The base scenarios by key (``"setpoint"``, ``"path_following"``).
    variant_files : mapping of str to sequence of str
        The variant names by base key; a reading lists the variants that change it.

    Returns
    -------
    list of tuple of str
        One row per entry, with the columns of :data:`ASSUMPTION_COLUMNS`.
    """
    sp = base.get("setpoint") or next(iter(base.values()))
    pf = base.get("path_following") or sp
    tos = sp.controllers.get(PROPOSED) or CONTROLLERS[PROPOSED]()
    sos = sp.controllers.get("apid_sosmc")
    ato = sp.controllers.get("atosmc")
    p = sp.plant.params

    def vf(*stems: str) -> str:
        got = [f"`{s}`" for stems_ in variant_files.values() for s in stems_ if any(k in s for k in stems)]
        return ", ".join(got) if got else "–"

    def pulse_text(sc: Scenario) -> str:
        ps = [*sc.d_u.pulses]
        return (
            "; ".join(f"{g(q.magnitude)} N at t = {g(q.start)} s for {g(q.duration * 1e3)} ms" for q in ps) or "none"
        )

    def sig_text(sig: Any) -> str:
        parts = [g(sig.offset)] if sig.offset else []
        parts += [
            f"{g(s.amplitude)}·sin({g(s.omega)}·t{'' if s.phase == 0 else f' + {g(s.phase)}'})" for s in sig.sines
        ]
        return " + ".join(parts) or "0"

    def params(c: Any) -> str:
        if c is None:
            return "–"
        skip = {"k_p_star", "k_i_star", "k_d_star"}
        return ", ".join(f"{f.name} = {getattr(c, f.name)}" for f in dataclasses.fields(c) if f.name not in skip)

    cw = sp.metrics.chattering_window
    rows: list[tuple[str, ...]] = [
        ("1", "RECON", "Eq. (1) lost", "x'' = F(z,t) + G(z,t)·r + γ(t), z = [x, x']ᵀ", "–"),
        ("2", "RECON", '"B ≤ |γ(t)|"', "read as |γ(t)| ≤ B", "–"),
        ("3", "RECON", "Eq. (2) printed with ẋ", "ẍ = F_n + G_n·r + μ", "–"),
        ("4", "RECON", "Eq. (4) garbled", "s'' + β2 s' + β1 s = P̂: s is a filter state, s''(0) = k̂_p(0)·e(0)", "–"),
        (
            "5",
            "RECON",
            "Eq. (6) left side",
            "s'''; the k̂' terms the paper ignores do not affect the implementation",
            "–",
        ),
        ("6", "RECON", "Eq. (7) X_d", "θd''", "–"),
        ("7", "RECON", "Eq. (9) unreadable", "V = s''²/2 + k2 s'²/2 + k1 s²/2 + Σ k̃²/(2γ)", "–"),
        ("8", "RECON", "Eq. (11) 1/n factors", "1/γ", "–"),
        (
            "9",
            "deviation",
            "singular k1 s s'/(s'' − ε) of Eq. (14)",
            f'singular = "{tos.singular}": {_SINGULAR_TEXT.get(tos.singular, tos.singular)}',
            vf("singular"),
        ),
        ("10", "GUESS", "ε not given", f"ε = {g(tos.eps)}", "–"),
        ("11", "RECON", "Eq. (15) garbled terms", "−k2 s' s''; s''²·P̂", "–"),
        ("12", "RECON", "Eq. (16) dots ambiguous", "k̂' = γ·(e, ∫e, e')·s''²", "–"),
        (
            "13",
            "finding",
            "Eq. (18) false; ideal gains undefined",
            f"implemented as published; V uses ideal gains = initial gains ({g(tos.k_p_star)}, {g(tos.k_i_star)}, "
            f"{g(tos.k_d_star)}), GUESS; see the stability claim",
            "–",
        ),
        (
            "14",
            "paper",
            "sign in r (chattering)",
            f"switching = \"{tos.switching}\"; variant sat(s''/φ), φ = {g(tos.phi)} (GUESS)",
            vf("_sat"),
        ),
        (
            "15",
            "INFERRED",
            "plant not given",
            f"Liu's cart-pole: mc = {g(p.mc)} kg, m = {g(p.m)} kg, l = {g(p.l)} m, g = {g(p.g)} m/s²",
            "–",
        ),
        (
            "16",
            "INFERRED",
            "where ρ(t) enters",
            f"added to θ'' (rad/s²): setpoint ρ = {sig_text(sp.rho)}, path ρ = {sig_text(pf.rho)}",
            vf("rho_force"),
        ),
        (
            "17",
            "GUESS",
            "1000 N force: duration, channel",
            f"cart-force channel; setpoint: {pulse_text(sp)}; path: {pulse_text(pf)}",
            vf("pulse10ms", "torque_pulse"),
        ),
        (
            "18",
            "GUESS",
            "initial adaptive gains",
            f"k̂_p(0), k̂_i(0), k̂_d(0) = {g(tos.k_p_hat0)}, {g(tos.k_i_hat0)}, {g(tos.k_d_hat0)}",
            "–",
        ),
        ("19", "GUESS", "filter initial state", f"s(0) = {g(tos.s0)}, s'(0) = {g(tos.s_dot0)}, ∫e(0) = 0", "–"),
        ("20", "GUESS", "path reference not given", f"θd(t) = {sig_text(pf.reference)} rad", vf("ref_")),
        (
            "21",
            "EXACT / variant",
            "path θ(0) = π/6 contradicts Table 2",
            f"θ(0) = {g(pf.x0[0])} rad as printed; variant π/60",
            vf("theta0"),
        ),
        (
            "22",
            "GUESS",
            "horizon, step, solver",
            f"T = {g(sp.T)} s (setpoint), {g(pf.T)} s (path); Ts = {g(sp.Ts)} s; RK4 with {sp.n_sub} sub-step(s) "
            "per period, zero-order hold",
            vf("_T5"),
        ),
        (
            "23",
            "GUESS",
            "metric convention",
            f"both: trapezoid integrals, and sums every {g(sp.metrics.sum_period)} s "
            f"(setpoint) / {g(pf.metrics.sum_period)} s (path); chattering over t ∈ "
            f"[{g(cw[0]) if cw else 0}, {g(cw[1]) if cw else sp.T}] s, HF cut {g(sp.metrics.hf_cut)} Hz, "
            f"band {g(sp.metrics.settle_tol)} rad",
            "–",
        ),
        ("24", "GUESS", "baseline gains not given", f"APID-SOSMC†: {params(sos)}. ATOSMC‡: {params(ato)}", "–"),
        (
            "25",
            "flag",
            "ATOSMC rows share fractional digits",
            "the paper's ATOSMC values are shown but not trusted",
            "–",
        ),
        ("26", "EXACT", "β2 listed twice", f"β1 = {g(tos.beta1)}, β2 = {g(tos.beta2)}", "–"),
        ("27", "GUESS", "ΔF, ΔG not quantified", "nominal model = true model", "–"),
        (
            "28",
            "deviation",
            "k̂_d → 0 divides r; G → 0 at |θ| = π/2",
            f"projection k̂_d ≥ {g(tos.k_d_min)} ({'on' if tos.projection else 'off'}); runs stop when "
            "|θ| ≥ π/2 (status left_valid_region)",
            "–",
        ),
    ]
    return rows


