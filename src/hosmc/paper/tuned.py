"""Every controller tuned alike: the training half of the reproduction's fair comparison.

The paper's gains were chosen for APID-TOSMC on one pendulum. Its baselines are reconstructed with guessed
gains, and classic SMC and super-twisting with textbook ones. A ranking of such sets compares the tuning
effort as much as the laws. Here each controller of :data:`hosmc.paper.fair.FAIR_CONTROLLERS` is tuned by
:func:`hosmc.study.tune.tune` on each paper experiment, and every tuning gets the same things:

* the same training draws: the held-out study's distribution (``studies/heldout/<key>.toml``) with its own
  seed (:data:`TRAIN_SEEDS`) and :data:`TRAIN_SAMPLES` draws, so the held-out draws of the comparison are
  never seen by the optimiser;
* the same ``[tune]`` table: the cost, robust aggregate, penalty, sampler and rounds of the experiment's
  shipped tuning study (``studies/tune_setpoint.toml``, ``studies/tune_path.toml``), with only the
  controller changed;
* the same budget (trials), and each controller's default search space
  (:data:`hosmc.study.tune_spec.DEFAULT_SPACES`), started at the experiment's parameters; then, since equal
  trials are not equal effort, the same trials per tuned parameter (:func:`second_budget`).

The result is a :class:`hosmc.paper.fair.PairedSpec` of the ``best.toml`` files, which
:func:`hosmc.paper.reproduce` compares on the held-out draws (``hosmc reproduce --tuned``).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .._version import code_fingerprint
from ..resources import study_dir
from ..scenario import read_toml
from .fair import FAIR_CONTROLLERS, HELDOUT_STUDIES, PairedSpec

__all__ = [
    "TRAIN_SEEDS", "TRAIN_SAMPLES", "TUNED_BUDGET", "TRIALS_PER_PARAMETER", "second_budget", "TUNE_STUDIES",
    "comparison_tuning", "tune_all",
    "tune_budgets", "budget_text",
]  # fmt: skip

#: Seeds of the training draws per experiment (the held-out studies use 90001 and 90002).
TRAIN_SEEDS = {"setpoint": 91001, "path_following": 91002}
#: Training draws per tuning (every candidate runs all of them).
TRAIN_SAMPLES = 16
#: Trials per controller and experiment (the same for every controller).
TUNED_BUDGET = 64
#: The second budget of the comparison: equal trials are not equal effort (APID-TOSMC tunes 8 parameters, SMC
#: 3), so every controller is tuned again with the same trials per tuned parameter (APID-TOSMC 256, APID-SOSMC
#: and ATOSMC 192, SMC and super-twisting 96), each in a directory of its own beside its equal-budget tuning.
TRIALS_PER_PARAMETER = 32
#: The shipped tuning study whose ``[tune]`` table (cost, aggregate, penalty, sampler) each experiment uses.
TUNE_STUDIES = {"setpoint": "tune_setpoint.toml", "path_following": "tune_path.toml"}


def comparison_tuning(key: str, controller: str, *, budget: int = TUNED_BUDGET) -> Any:
    """The tuning study of ``controller`` on experiment ``key`` for the fair comparison (a ``TuneSpec``).

    Built from two shipped files, so that nothing here restates a distribution or a cost: the draws and base
    of ``studies/heldout/<key>.toml`` with the training seed, and the ``[tune]`` table of
    ``studies/<TUNE_STUDIES[key]>`` with ``controller`` and ``budget`` set and the default search space.
    """
    from ..study.tune_spec import parse_tune

    held_path = study_dir() / HELDOUT_STUDIES[key]
    doc = copy.deepcopy(read_toml(held_path, "study file"))
    tune_doc = read_toml(study_dir() / TUNE_STUDIES[key], "study file")
    seed = TRAIN_SEEDS[key]
    doc["study"].update(
        name=f"fair_{key}_{controller}",
        description=f"{controller} tuned for the fair comparison on the {key} experiment",
        controllers=[controller],
        samples=TRAIN_SAMPLES,
        seed=seed,
    )
    doc["study"].pop("chunk_size", None)
    tt = {k: copy.deepcopy(v) for k, v in tune_doc["tune"].items() if k != "params"}
    tt.update(controller=controller, budget=int(budget), test_seed=seed + 100, test_samples=TRAIN_SAMPLES)
    doc["tune"] = tt
    return parse_tune(doc, f"{held_path} (training draws, seed {seed}) + [tune] of {TUNE_STUDIES[key]}",
                      held_path.parent)  # fmt: skip


def budget_text(budgets: Mapping[str, int]) -> str:
    """``"apid_tosmc 256 (32 per parameter), ..."``: the trials of each controller and per tuned parameter."""
    from ..study.tune_spec import default_space

    parts = []
    for name, b in budgets.items():
        dim = len(default_space(name))
        parts.append(f"{name} {b}" + (f" ({b / dim:.3g} per parameter)" if dim else ""))
    return ", ".join(parts)


def second_budget(controllers: Sequence[str] = FAIR_CONTROLLERS, budget: int = TUNED_BUDGET) -> dict[str, int]:
    """Trials per controller at the second budget: :data:`TRIALS_PER_PARAMETER` for each parameter of its
    tuning space, scaled as ``budget`` is against :data:`TUNED_BUDGET` (a smaller study, a smaller second one)."""
    from ..study.tune_spec import default_space

    return {c: max(1, TRIALS_PER_PARAMETER * len(default_space(c)) * budget // TUNED_BUDGET) for c in controllers}


def tune_all(
    out: str | os.PathLike[str], *, keys: Sequence[str] = tuple(HELDOUT_STUDIES), budget: int = TUNED_BUDGET,
    controllers: Sequence[str] = FAIR_CONTROLLERS, progress: Callable[[str], None] | None = None,
    bars: bool = False,
    budgets: Mapping[str, int] | None = None,
) -> PairedSpec:  # fmt: skip
    """Tune every controller on every experiment into ``out/<code>/<key>/<controller>/``; the comparison's spec.

    ``<code>`` is the first 12 digits of :func:`hosmc._version.code_fingerprint`: a rerun by the same code
    resumes the tunings it finds (:func:`hosmc.study.tune.tune`), other code tunes afresh beside them (a
    tuning is never resumed with another version of the laws, nor deleted). Nothing outside ``out`` is
    written. ``progress(message)`` is called before each tuning and after it (whether its trials were computed
    or resumed from an earlier run, and its wall time); ``bars`` shows each tuning's bar of trials (on a
    terminal). ``budgets[controller]`` replaces ``budget`` for that controller; its tuning goes to
    ``<controller>@<trials>/`` so that it never mixes with the tuning at ``budget``.
    """
    from ..study.progress import format_duration
    from ..study.tune import tune

    out = Path(out) / code_fingerprint()[:12]
    per = {name: int((budgets or {}).get(name, budget)) for name in controllers}
    files: dict[str, list[Path]] = {}
    n_all, i = len(keys) * len(controllers), 0
    for key in keys:
        files[key] = []
        for name in controllers:
            i += 1
            b = per[name]
            where = out / key / (name if b == budget else f"{name}@{b}")
            if progress is not None:
                progress(f"[{i}/{n_all}] tuning {name} on {key} ({b} trials) in {where}")
            res = tune(comparison_tuning(key, name, budget=b), where, plots=False, progress=bars)
            if progress is not None:
                resumed = res.n_trials - res.computed
                how = (f"resumed: all {res.n_trials} trials were stored" if res.computed == 0 else
                       f"{res.computed} trials computed" + (f", {resumed} resumed" if resumed else ""))  # fmt: skip
                progress(f"[{i}/{n_all}] {name} on {key}: {how}, {format_duration(res.wall_time_s)}")
            files[key].append(Path(res.best_toml))
    more = {name: b for name, b in per.items() if b != budget}
    rest = [name for name in per if name not in more]
    which = "equal" if not more else f"{budget_text(more)} trials" + (f", the others {budget}" if rest else "")
    label = (
        f"each tuned with {budget} trials" if not more else f"tuned with {which}"
    ) + f" on the same {TRAIN_SAMPLES} training draws"
    return PairedSpec.from_files(
        files, label=label, training_seeds={k: TRAIN_SEEDS[k] for k in keys}, budget=which,
    )  # fmt: skip


def tune_budgets(
    out: str | os.PathLike[str], *, keys: Sequence[str] = tuple(HELDOUT_STUDIES), budget: int = TUNED_BUDGET,
    second: Mapping[str, int] | None = None, controllers: Sequence[str] = FAIR_CONTROLLERS,
    progress: Callable[[str], None] | None = None, bars: bool = False,
) -> list[PairedSpec]:  # fmt: skip
    """The fair comparison at two budgets: every controller with ``budget`` trials, then the controllers of
    ``second`` (default :func:`second_budget`: the same trials per parameter for every controller) with theirs
    and the others unchanged (their tunings are resumed, not repeated). A ``second`` equal to the first budget
    gives one spec."""
    if second is None:
        second = second_budget(controllers, budget)
    specs = [tune_all(out, keys=keys, budget=budget, controllers=controllers, progress=progress, bars=bars)]
    if any(b != budget for b in second.values()):
        specs.append(
            tune_all(
                out, keys=keys, budget=budget, controllers=controllers, progress=progress, bars=bars, budgets=second
            )
        )
    return specs
