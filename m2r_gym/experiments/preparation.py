"""Preparation: what a method does on each evaluated assembly before its episodes run.

``adaptive_oracle_gains`` tunes the adaptive controller's gains on the assembly (:func:`~m2r_gym.search.tune.
tune_for_assembly`, on its own search episodes under the same events and hardware); ``cpg_cmaes`` and
``cpg_cmaes_modules`` search a gait for it (:mod:`m2r_gym.search.gait`); ``cpg_nearest`` takes the gait of the
most similar assembly of the expert library; ``cpg_distilled`` asks the gait student. Each gives the method's
env options on that assembly, and what ``episodes.json`` keeps of it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from m2r_gym.evaluation.protocol import Protocol
from m2r_gym.robot.assembly import Assembly
from m2r_gym.util.extras import require


@dataclass(frozen=True)
class Preparation:
    """One method's work on each assembly: ``make(assembly)`` (a search runs as a job, here or on Ray), its
    result's env ``options``, and the ``record`` of all results that ``episodes.json`` keeps (merged in)."""

    label: str  #: the progress bar's
    make: Callable[[Assembly], Any]
    options: Callable[[Any, int | None], dict[str, Any]]  #: ``(result, trials)``: a trial method's after k trials
    record: Callable[[list[Any]], dict[str, Any]]
    search: bool = True  #: a search (run under the workers' session) rather than a quick look-up


@dataclass(frozen=True)
class Budgets:
    """What the per-assembly searches may spend (``None``: the searches' defaults)."""

    oracle_trials: int | None = None  #: ``adaptive_oracle_gains``' tuning trials
    cmaes_budget: int | None = None  #: ``cpg_cmaes``' evaluations
    module_budget: int | None = None  #: ``cpg_cmaes_modules``' evaluations
    library: str | Path | None = None  #: the expert library of ``cpg_nearest`` and ``trials_repertoire``
    trials: tuple[int, ...] = ()  #: the trial methods' budgets: each is scored after each of these many trials


def _gaits(method: str, extra: dict[str, Any] | None = None) -> Callable[[list[Any]], dict[str, Any]]:
    return lambda gaits: {"gaits": {method: [dataclasses.asdict(g) for g in gaits]}, **(extra or {})}


def _gait(g, trials: int | None = None) -> dict[str, Any]:
    return {"gait": g}


def _trial_gait(run, trials: int | None) -> dict[str, Any]:
    return {"gait": run.choice(trials)}


def preparations(methods: tuple[str, ...], p: Protocol, overrides: Mapping[str, Any], budgets: Budgets,
                 student: Any = None) -> dict[str, Preparation]:  # fmt: skip
    """The preparation of each of ``methods`` that has one, checked (missing extras, bad budgets, an empty
    library) before any work; ``student``: the gait source of ``cpg_distilled``."""
    prep: dict[str, Preparation] = {}
    kw = {"episode_seconds": p.episode_seconds, "n_modules": p.n_modules}
    if "adaptive_oracle_gains" in methods:
        from m2r_gym.search.tune import TRIALS, tune_for_assembly

        require("optuna", "adaptive_oracle_gains")
        trials = TRIALS if budgets.oracle_trials is None else budgets.oracle_trials
        # the events and hardware it tunes under; it starts from the condition's shipped gains, not --gains'
        condition = {k: v for k, v in overrides.items() if k in ("reconfigure_prob", "reconfigure_kinds", "realism")}
        if trials < 1:
            raise ValueError(f"oracle_trials: expected at least 1, got {trials}")
        prep["adaptive_oracle_gains"] = Preparation(
            f"adaptive_oracle_gains: tuning each assembly ({trials} trials)",
            lambda asm: tune_for_assembly(asm, p.episode_seconds, p.n_modules, trials, **condition),
            lambda tuned, _: {"controller_gains": tuned[0]},
            lambda tuned: {"oracle_gains": [{"adaptive": dataclasses.asdict(g.adaptive), "study": st}
                                            for g, st in tuned]},
        )  # fmt: skip
    searches = {"cpg_cmaes": ("search_gait", budgets.cmaes_budget, "BUDGET"),
                "cpg_cmaes_modules": ("search_module_gait", budgets.module_budget, "MODULE_BUDGET")}  # fmt: skip
    for method in (m for m in searches if m in methods):
        from m2r_gym.search import gait

        require("cma", method)
        name, budget, default = searches[method]
        budget = getattr(gait, default) if budget is None else budget
        search = getattr(gait, name)
        prep[method] = Preparation(
            f"{method} gait search ({budget} evaluations each)",
            lambda asm, search=search, budget=budget: search(asm, budget, realism=overrides.get("realism"), **kw)[0],
            _gait, _gaits(method, {"cmaes_budget": {method: budget}}),
        )  # fmt: skip
    shelf = _library(budgets.library) if {"cpg_nearest", "trials_repertoire", "trials_ite"} & set(methods) else None
    if "cpg_nearest" in methods:
        from m2r_gym.search import experts

        prep["cpg_nearest"] = Preparation("cpg_nearest: the library's nearest expert",
                                          lambda asm: experts.transferred_gait(experts.nearest_expert(asm, shelf), asm),
                                          _gait, _gaits("cpg_nearest"), search=False)  # fmt: skip
    if "cpg_distilled" in methods:
        if student is None:
            raise ValueError("cpg_distilled: needs the gait student")
        prep["cpg_distilled"] = Preparation("cpg_distilled: the student's gait", student.gait_for, _gait,
                                            _gaits("cpg_distilled"), search=False)  # fmt: skip
    prep |= _trial_preparations(methods, p, overrides, budgets, shelf, student)
    return prep


def _library(path: str | Path | None) -> list:
    """The expert library at ``path`` (default: the shipped one), which must hold experts."""
    from m2r_gym.search import experts

    library = experts.EXPERTS if path is None else Path(path)
    shelf = experts.read_library(library)
    if not shelf:
        raise ValueError(f"library: {library} holds no experts (make one with m2r experts --out PATH)")
    return shelf


def _trial_preparations(methods: tuple[str, ...], p: Protocol, overrides: Mapping[str, Any], budgets: Budgets,
                        shelf: list | None, student: Any) -> dict[str, Preparation]:  # fmt: skip
    """Each trial method's run of the largest budget's trials on each assembly (:mod:`m2r_gym.search.trials`);
    the gait after k trials is read off it for every budget k."""
    from m2r_gym.search.trials import TRIAL_METHODS, trial_method

    chosen = [m for m in methods if m in TRIAL_METHODS]
    if chosen and not budgets.trials:
        raise ValueError(f"{chosen[0]}: a trial method needs trial budgets (m2r compare --trials K [K ...])")
    if any(k < 0 for k in budgets.trials):
        raise ValueError(f"trials: expected budgets of 0 or more trials, got {list(budgets.trials)}")
    most = max(budgets.trials, default=0)
    prep = {}
    for method in chosen:
        run = trial_method(method, most, p.episode_seconds, p.n_modules, overrides, shelf, student)
        prep[method] = Preparation(f"{method}: {most} trials on each assembly", run, _trial_gait,
                                   lambda runs, m=method: {"trials": {m: [r.to_dict() for r in runs]}})  # fmt: skip
    return prep
