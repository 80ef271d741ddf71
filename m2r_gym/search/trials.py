"""Trials on the evaluated assembly: a gait found in the few episodes a rebuilt robot can afford.

A trial method runs up to ``K`` trial episodes on the assembly itself, each one episode of the protocol's length
with a seed of its own (:data:`TRIAL_SEED` + k: no evaluation's, no search's, no library's), then commits to one
gait, which the evaluation episodes score. Each method here is *anytime*: one run of ``K_max`` trials records
every trial, and the gait it commits to after ``k ≤ K_max`` trials is the fastest of the first ``k`` (the method's
start gait at ``k = 0``). Every trial counts, whether its gait is kept or not.

* ``trials_random``: uniform random per-module gaits in the per-module box (:mod:`m2r_gym.search.gait`);
* ``trials_repertoire``: the expert library's gaits of the assembly's module count, in library order, one trial
  each (the naive repertoire), never the evaluated assembly's own dynamics class;
* ``trials_cmaes``: the per-module CMA-ES from the one-for-all gait, one trial per evaluation (the expert
  library's search, cut at ``K``; ``cpg_cmaes_modules`` is its 96-evaluation point on fixed search seeds);
* ``trials_cmaes_student``: the same CMA-ES started from the gait student's gait (a warm start: the prior's
  gait is the mean, and its first trial);
* ``trials_ite``: Intelligent Trial and Error over the repertoire (:mod:`m2r_gym.search.ite`): a GP whose prior
  mean is each expert's own searched speed, UCB, one trial per step; at K = 0 the prior's own pick (the gait of
  the largest prior).
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from m2r_gym.control.cpg import CPG, ModuleGait
from m2r_gym.dynamics.classes import dynamics_signature
from m2r_gym.evaluation.methods import TRIAL_METHODS
from m2r_gym.evaluation.tasks import LOCOMOTION, run_episode
from m2r_gym.robot.assembly import Assembly
from m2r_gym.search import gait as G
from m2r_gym.util.extras import require

#: trial k's episode seed: TRIAL_SEED + k, above the protocols' (< 200 000), the library's (800 000 + k) and the
#: per-assembly searches' (900 000 + k) seeds
TRIAL_SEED = 950_000
MAX_TRIALS = 40_000  #: trial seeds stay below 990 000

Proposer = Generator[ModuleGait, float, None]  #: yields a gait to try, is sent its trial's speed


@dataclass(frozen=True)
class TrialRun:
    """One method's trials on one assembly: the gait it starts from, every gait it tried and its trial speed."""

    start: ModuleGait
    gaits: tuple[ModuleGait, ...]
    speeds: tuple[float, ...]

    def choice(self, k: int) -> ModuleGait:
        """The gait committed to after ``k`` trials: the fastest of the first ``k`` (the start gait at 0)."""
        if not 0 <= k <= len(self.gaits):
            raise ValueError(f"trials: {k} asked, {len(self.gaits)} run")
        return self.start if k == 0 else self.gaits[int(np.argmax(self.speeds[:k]))]

    def to_dict(self) -> dict[str, Any]:
        return {"start": self.start.to_dict(), "speeds": list(self.speeds)}


def _random(asm: Assembly, ramp_seconds: float, seed: int) -> Proposer:
    rng = np.random.default_rng([seed, asm.n_modules])
    while True:
        yield G.module_gait_of(rng.uniform(0.0, 1.0, 2 * asm.n_modules + 1), ramp_seconds)


def _in_order(gaits: Sequence[ModuleGait]) -> Proposer:
    for gait in gaits:  # noqa: UP028  (yield from a list would refuse the trial speed sent back: the order is fixed)
        yield gait


def _cmaes(start: ModuleGait, seed: int) -> Proposer:
    """The per-module CMA-ES of :func:`~m2r_gym.search.gait.search_module_gait`, its start gait the first trial."""
    cma = require("cma", "trials_cmaes")
    yield start
    es = cma.CMAEvolutionStrategy(G.module_x0(start), G.SIGMA, {"bounds": [0, 1], "seed": seed + 1, "verbose": -9,
                                                                "popsize": G.MODULE_POPSIZE})  # fmt: skip
    while True:
        xs = es.ask()
        values = []
        for x in xs:
            values.append(-(yield G.module_gait_of(np.asarray(x), start.ramp_seconds)))
        es.tell(xs, values)


def run_trials(
    asm: Assembly, proposer: Proposer, start: ModuleGait, trials: int, episode_seconds: float,
    n_modules: tuple[int, int], overrides: Mapping[str, Any] | None = None,
) -> TrialRun:  # fmt: skip
    """``trials`` trial episodes of the gaits ``proposer`` proposes (fewer if it runs out), under the condition
    ``overrides`` (a hardware preset)."""
    if not 0 <= trials <= MAX_TRIALS:
        raise ValueError(f"trials: expected 0 to {MAX_TRIALS}, got {trials}")
    gaits, speeds = [], []
    gait = next(proposer, None) if trials else None
    while gait is not None:
        options = {**(overrides or {}), "gait": gait}
        speed = run_episode(LOCOMOTION, asm, TRIAL_SEED + len(gaits), episode_seconds, n_modules, options).forward_speed
        gaits.append(gait)
        speeds.append(speed)
        if len(gaits) == trials:
            break
        try:
            gait = proposer.send(speed)
        except StopIteration:
            gait = None
    return TrialRun(start, tuple(gaits), tuple(speeds))


def repertoire_for(asm: Assembly, library: Sequence) -> list[ModuleGait]:
    """The library's gaits of ``asm``'s module count in library order, on ``asm``, leaving out ``asm``'s own
    dynamics class (an assembly never finds its own expert in the library)."""
    return [gait for _, gait in _repertoire(asm, library)]


def _repertoire(asm: Assembly, library: Sequence) -> list[tuple[Any, ModuleGait]]:
    """``(expert, its gait on asm)`` of :func:`repertoire_for`."""
    from m2r_gym.search.experts import transferred_gait

    own = dynamics_signature(asm)
    return [(e, transferred_gait(e, asm)) for e in library
            if e.assembly.n_modules == asm.n_modules and dynamics_signature(e.assembly) != own]  # fmt: skip


def _ite(asm: Assembly, library: Sequence) -> Proposer:
    """IT&E over the repertoire (:mod:`m2r_gym.search.ite`): each gait's prior its expert's own searched speed."""
    from m2r_gym.search.ite import ite

    entries = _repertoire(asm, library)
    points = np.array([G.module_x0(g) for _, g in entries]).reshape(len(entries), -1)
    return ite([g for _, g in entries], [e.speed for e, _ in entries], points)


def trial_method(
    method: str, trials: int, episode_seconds: float, n_modules: tuple[int, int],
    overrides: Mapping[str, Any] | None = None, library: Sequence | None = None, student=None, seed: int = 0,
) -> Callable[[Assembly], TrialRun]:  # fmt: skip
    """``method``'s run of ``trials`` trials on an assembly (``library`` for the repertoire, ``student`` (a
    gait source) for the warm start)."""
    if method not in TRIAL_METHODS:
        raise ValueError(f"method: expected one of {TRIAL_METHODS}, got {method!r}")
    if method in ("trials_repertoire", "trials_ite") and library is None:
        raise ValueError(f"{method}: needs the expert library")
    if method == "trials_cmaes_student" and student is None:
        raise ValueError("trials_cmaes_student: needs the gait student")
    if method in ("trials_cmaes", "trials_cmaes_student"):
        require("cma", method)

    def run(asm: Assembly) -> TrialRun:
        cpg = CPG.from_yaml().for_assembly(asm)
        start = student.gait_for(asm) if method == "trials_cmaes_student" else cpg
        if method == "trials_ite":  # zero-shot, the prior's own pick: the repertoire's gait of the largest prior
            entries = _repertoire(asm, library)
            start = max(entries, key=lambda eg: eg[0].speed)[1] if entries else cpg
        proposer = {"trials_random": lambda: _random(asm, cpg.ramp_seconds, seed),
                    "trials_repertoire": lambda: _in_order(repertoire_for(asm, library)),
                    "trials_ite": lambda: _ite(asm, library),
                    "trials_cmaes": lambda: _cmaes(start, seed),
                    "trials_cmaes_student": lambda: _cmaes(start, seed)}[method]()  # fmt: skip
        return run_trials(asm, proposer, start, trials, episode_seconds, n_modules, overrides)

    return run
