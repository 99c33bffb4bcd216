"""The paper's data: its citation, Tables 1 and 2, its two experiments and its figures, and the rules' thresholds.

These are the only numbers of the reproduction typed by hand. Everything else in the report is computed
by the run that writes it. The reconstruction of the paper (equations, readings, guesses) is
docs/reconstruction.md; section numbers below refer to it.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..controllers.super_twisting import COMPENSATED_LABEL

__all__ = [
    "CITATION",
    "DOI",
    "PAPER_TABLES",
    "RULES",
    "PROPOSED",
    "BaseScenario",
    "BASE_SCENARIOS",
    "FigureSpec",
    "FIGURES",
    "base_scenario",
    "HISTORY",
]

#: The paper's DOI.
DOI = "10.32604/cmc.2022.025247"

#: The paper, as the report cites it.
CITATION = (
    'Elmogy, Sarhan, Elawady, "An Adaptive Real-Time Third Order Sliding Mode Control for Nonlinear '
    f'Systems", Computers, Materials & Continua 72(3), 2022, doi:{DOI}'
)

#: The paper's Tables 1 and 2 (section 3; reconstruction §4.2, EXACT). Units and sampling are not stated;
#: reconstruction §4.3 shows they fit plain sums of samples better than integrals.
PAPER_TABLES: dict[str, dict[str, dict[str, float]]] = {
    # Table 1: "Performance comparison for set point control problem"
    "setpoint": {
        "apid_sosmc": {"IAE": 20.8461, "ITAE": 47.0039, "ISE": 1.2669},
        "apid_tosmc": {"IAE": 15.1146, "ITAE": 20.6926, "ISE": 1.1023},
        "atosmc": {"IAE": 15.9854, "ITAE": 21.3514, "ISE": 1.2016},
    },
    # Table 2: "Performance comparison for path following control problem"
    "path_following": {
        "apid_sosmc": {"IAE": 24.0608, "ITAE": 128.4390, "ISE": 0.1741},
        "apid_tosmc": {"IAE": 17.7851, "ITAE": 93.4210, "ISE": 0.1012},
        "atosmc": {"IAE": 19.9854, "ITAE": 95.3514, "ISE": 0.1416},
    },
}

#: Thresholds of the decision rules. They are choices, not results, and the report prints each one
#: with its verdict.
RULES: dict[str, float] = {
    # a gain that moved by at least this share of its initial value "visibly adapts" (Figs. 4-6, 10-12)
    "gain_supported": 0.05,
    # ... and one that moved by less than this share did not adapt at all
    "gain_partly": 0.01,
    # a V increase counts only above this share of max V (float rounding in V is ~1e-16 relative)
    "v_increase_rel_tol": 1e-12,
    # share of the total change of a gain used for "time by which the gain had moved"
    "gain_t_share": 0.9,
    # tail [T - tail, T] of the run over which the final tracking error is measured [s]
    "tail_s": 1.0,
    # a fitted accuracy order within this of Levant's (3, 2, 1 for s, s', s'') counts as that order
    "order_tol": 0.3,
    # a chattering window holds the pulse response when the pulse changes its TV by more than this share (the
    # same run without the pulse is the reference; sign-switching runs differ by ~0.1 % from rounding alone)
    "pulse_tv_share": 0.01,
}

#: The paper's proposed controller; the others are its baselines.
PROPOSED = "apid_tosmc"


@dataclass(frozen=True)
class BaseScenario:
    """One of the paper's experiments: its key, scenario file, table number, table file stem and title."""

    key: str
    file: str
    table: int
    table_stem: str
    title: str


BASE_SCENARIOS: tuple[BaseScenario, ...] = (
    BaseScenario("setpoint", "setpoint.toml", 1, "table1_setpoint", "setpoint control (paper section 3.1)"),
    BaseScenario(
        "path_following", "path_following.toml", 2, "table2_path_following", "path following (paper section 3.2)"
    ),
)


def base_scenario(key: str) -> BaseScenario:
    """The :class:`BaseScenario` of ``key`` (``"setpoint"``, ``"path_following"``)."""
    for b in BASE_SCENARIOS:
        if b.key == key:
            return b
    raise KeyError(f"no base scenario '{key}'; known: {', '.join(b.key for b in BASE_SCENARIOS)}")


@dataclass(frozen=True)
class FigureSpec:
    """One figure of the paper: number, file stem, scenario, kind and (for gains) the gain.

    ``kind`` is ``"angle"``, ``"error"``, ``"gain"`` or ``"control"``; ``controllers`` None means every
    controller of the scenario.
    """

    number: int
    stem: str
    scenario: str
    kind: str
    what: str
    gain: str | None = None
    controllers: tuple[str, ...] | None = None


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec(2, "fig02_angle_setpoint", "setpoint", "angle", "angular position θ"),
    FigureSpec(3, "fig03_error_setpoint", "setpoint", "error", "angular position error"),
    FigureSpec(4, "fig04_kp_setpoint", "setpoint", "gain", "adaptive k̂_p of APID-TOSMC", "k_p_hat"),
    FigureSpec(5, "fig05_ki_setpoint", "setpoint", "gain", "adaptive k̂_i of APID-TOSMC", "k_i_hat"),
    FigureSpec(6, "fig06_kd_setpoint", "setpoint", "gain", "adaptive k̂_d of APID-TOSMC", "k_d_hat"),
    FigureSpec(7, "fig07_control_setpoint", "setpoint", "control", "total control signal"),
    FigureSpec(8, "fig08_angle_path", "path_following", "angle", "angular position θ"),
    FigureSpec(9, "fig09_error_path", "path_following", "error", "angular position error"),
    FigureSpec(10, "fig10_kp_path", "path_following", "gain", "adaptive k̂_p of APID-TOSMC", "k_p_hat"),
    FigureSpec(11, "fig11_ki_path", "path_following", "gain", "adaptive k̂_i of APID-TOSMC", "k_i_hat"),
    FigureSpec(12, "fig12_kd_path", "path_following", "gain", "adaptive k̂_d of APID-TOSMC", "k_d_hat"),
    # the paper's Fig. 13 shows only APID-SOSMC and APID-TOSMC
    FigureSpec(
        13,
        "fig13_control_path",
        "path_following",
        "control",
        "control signal",
        controllers=("apid_sosmc", "apid_tosmc"),
    ),
)


#: What changed in the report, and why (its "History" section), oldest first. Each entry is
#: ``(what changed, why)``. Earlier values quoted here are a record, not results of the current run.
HISTORY: tuple[tuple[str, str], ...] = (
    (
        "The column \"max |u|\" of Tables 1 and 2 is now the largest commanded control over the whole run. It was "
        "taken over the chattering window t ∈ [5, 10] s only, while its header did not say so (APID-TOSMC on "
        "the setpoint scenario: 39.27 N over [5, 10] s, 54.82 N over the run).",
        "A metric must be what its name says; in most of these runs the largest control comes at t = 0, "
        "before the chattering window.",
    ),
    (
        "Every table header and caption names each metric by its signal (error e, commanded u, applied u), "
        "where it is taken (whole run, metric window, chattering window, after the event) and its unit, "
        "from one description of the metrics (hosmc.metrics.METRIC_INFO).",
        "The same word (\"max |u|\", \"TV\") meant different spans in different places.",
    ),
    (
        "The applied control (after the actuator) is reported beside the commanded one: max |u_applied| over "
        "the whole run in Tables 1 and 2 and in the chattering claim, and a panel of the applied control in "
        "Figs. 7 and 13 whenever it differs from the commanded control.",
        "With a saturating actuator the commanded control can be far larger than what the plant receives.",
    ),
    (
        "The stability claim quotes the max |u| of the literal singular term's runs over the whole run, as "
        "everywhere else (it was over the chattering window).",
        "One metric, one definition.",
    ),
    (
        "Every metric of a run comes from hosmc.metrics.evaluate, the one metric entry of hosmc, and the "
        "derived quantities (the deviation e − e_nf caused by the force, the error over the last second) "
        "from the functions of hosmc.metrics; the report has no metric rule of its own. JSON files are "
        "written by one encoder, which writes a non-finite number as null (never a bare NaN).",
        "The report had its own rule for runs that stopped early, and two JSON encoders used opposite "
        "conventions.",
    ),
    (
        "Recovery time after the force is measured from the event until |e| stays within a tenth of its peak "
        "after the event (hosmc.metrics, recovery_fraction = 0.1). It was the time until |e| stayed within "
        "the absolute settling band of 0.01 rad, which the setpoint runs never left (recovery 0 s for "
        "APID-TOSMC, now 5.364 s).",
        "A recovery time of 0 s measured nothing: the band was already met at the event.",
    ),
    (
        "A metric whose window a failed run did not record is NaN (printed –), never a value over the part "
        "it did record; so the literal singular term's failed path-following run has no max |u| over the "
        "whole run any more (it was 7.688e+04 N over the 5.66 s it ran).",
        "One written rule for runs that stopped early, the same in single runs, batches, sweeps and the "
        "report; a partial value under a whole-run header misstates what it covers.",
    ),
    (
        "hosmc reproduce writes only under its --out directory; make reproduce copies the report to "
        "REPRODUCTION.md and its figures to docs/reproduction/.",
        "A command must not write outside the directory it is given.",
    ),
    (
        "References to the paper's reconstruction point to docs/reconstruction.md (\"reconstruction §x.y\"), "
        "and the paper is cited with its DOI.",
        "The report must be readable without files outside the repository.",
    ),
    (
        "Every comparison of two runs (rankings, \"lowest\", \"moves least\", \"first by IAE\") and every "
        "comparison of a value with a threshold is decided by hosmc.stats against the numerical sensitivity of "
        "the values, measured by rerunning each compared run with its inputs perturbed at rounding level "
        "(section *Numerical sensitivity*); a margin inside it is a tie. Rankings were decided by the sign of "
        "the difference alone. The verdicts this changed: in the sensitivity table, \"APID-TOSMC first by "
        "IAE?\" of the 10 ms pulse variants (was yes) and of the setpoint output-feedback variant (was no) "
        "are now tie, and rankings there show ties (≈); in the robustness claim, APID-TOSMC against "
        "APID-SOSMC on the path-following force deviation (was a smaller value for APID-SOSMC, the claim "
        "already partly) is a tie. The claims' overall verdicts did not change.",
        "With sign switching a change of an input in the 13th digit moves some metrics by percents; a "
        "ranking that turns on a smaller margin says nothing about the controllers.",
    ),
    (
        "The loop passes every controller the control its actuator's limiter let through at the previous "
        "sample, and APID-TOSMC, APID-SOSMC and ATOSMC guard their integrators while it differs from their "
        "command (anti_windup, default conditional integration; docs/antiwindup.md). No run of the "
        "reproduction has a limiting actuator, so its numbers are unchanged to the bit.",
        "A controller that does not know its actuator saturates winds up its integrators.",
    ),
    (
        "The chattering study also runs super-twisting with the implicit step and the last sample's "
        "disturbance compensated (discretization = \"implicit_compensated\", labelled "
        f"\"{COMPENSATED_LABEL}\": hosmc's own construction, not a published discretisation), which keeps "
        "|s| ~ Ts^2.",
        "The plain implicit super-twisting loses one order of accuracy under an unknown disturbance.",
    ),
    (
        "hosmc reproduce --tuned (run by make reproduce) tunes every compared controller with the same budget "
        "on the same training draws and compares them on held-out draws with paired bootstrap statistics "
        "(section *Paired comparison on held-out draws*).",
        "The paper's gains were tuned for its controller only; a ranking of unequally tuned controllers "
        "compares the tuning effort as much as the laws.",
    ),
    (
        "The HF share removes the window's least-squares line and applies a Hann window before the FFT "
        "(ATOSMC on the setpoint scenario: 3.2e-4 before, 5.4e-7 now).",
        "Without them, the jump between the ends of the window leaked a smooth control's power into every bin: "
        "a control with no high frequency at all scored 1e-4 to 1e-3, the values the smooth laws were reported "
        "with.",
    ),
    (
        "The chattering window of the path-following case is [7, 10] s; it was [5, 10] s, starting at the 1000 N "
        "pulse (ATOSMC's TV: 30.1 N with the pulse, 4.1 N in the same window without it). The chattering claim "
        "now says for each run whether its window holds the pulse response.",
        "A chattering window that starts at the pulse measures the response to the pulse, not chattering: "
        "57-96 % of the smooth laws' TV was the pulse response.",
    ),
    (
        "The recovery time of the robustness claim is measured on |e − e_nf|, against the same run without the "
        "pulse; the recovery of |e| itself (APID-TOSMC on the setpoint scenario: 5.364 s) is shown beside it.",
        "|e| after the kick also holds the transient still decaying from the initial state, so its recovery "
        "time measured that transient, not the kick.",
    ),
    (
        "The paired comparison uses hosmc.stats' default of 9999 bootstrap resamples (it used 4999), states "
        "them and the seed, writes every draw's metrics to paired_draws.parquet, shows the median and a "
        "trimmed mean of TV beside the mean, and runs again with every controller tuned with 32 trials per parameter.",
        "A reader must be able to recompute every interval; a mean of TV can be one draw's; and equal trials "
        "are not equal effort for controllers with 3 and 8 parameters.",
    ),
    (
        "The title's claim is decided on a 100 s run at Ts = 1e-4 s: only s'' slides, s' settles at a non-zero "
        "value and s grows linearly. The stability claim also counts the increases of V with the implicit sign "
        "term.",
        "The log-log slopes of max |s| and |s'| were read as accuracy orders, but s and s' do not converge; and "
        "an increase of V with the explicit law alone could be an artefact of its sample-rate switching.",
    ),
)
