"""Gaits searched for one assembly with CMA-ES (the ``cma`` package): Locomotion-v0's upper references.

Where ``configs/gait.yaml`` is one parameter set for every assembly, these searches fit a gait to one
assembly, maximising the mean forward speed over ``episodes`` search episodes, starting from the shipped
gait:

* :func:`search_gait` (``m2r gait``, ``m2r compare``'s ``cpg_cmaes``): the one-for-all gait's three
  parameters (amplitude, frequency, phase lag), both phase orderings with half the budget each;
* :func:`search_module_gait` (``cpg_cmaes_modules``, the expert library of :mod:`m2r_gym.search.experts`): a
  per-module gait (:class:`~m2r_gym.control.cpg.ModuleGait`), an amplitude and a phase per module and the
  frequency: ``2n + 1`` parameters.

The search episodes have their own seeds (``seed_base`` + k, by default :data:`SEARCH_SEED` + k), never
those of an evaluation, so an evaluated episode is not one the gait was fitted to.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from m2r_gym.control.cpg import CPG, GAIT_BOUNDS, PHASE_BY, ModuleGait
from m2r_gym.evaluation.protocol import SEARCH_SEED
from m2r_gym.evaluation.tasks import LOCOMOTION, run_episode
from m2r_gym.robot.assembly import Assembly
from m2r_gym.util.extras import require

G = TypeVar("G", CPG, ModuleGait)

# searched parameters: name → (low, high); CMA-ES works in [0, 1]^d, mapped linearly onto these boxes
BOXES = GAIT_BOUNDS
PHASE_BOX = (-np.pi, np.pi)  # a per-module phase (a phase outside it is the same wave)
BUDGET = 24  # evaluations per assembly (m2r compare's default): the shipped gait, then about 4 generations per ordering
MODULE_BUDGET = 96  # the per-module search's evaluations: about 12 generations of 8
POPSIZE = 3  # CMA-ES population of the 3-parameter search: a small one, for a budget of a few dozen evaluations
MODULE_POPSIZE = 8  # of the per-module search (2n + 1 = 7 to 17 parameters)
SIGMA = 0.25  # CMA-ES's initial step, in the unit box


def _unit(value: float, box: tuple[float, float]) -> float:
    lo, hi = box
    return (value - lo) / (hi - lo)


def _scaled(x: float, box: tuple[float, float]) -> float:
    lo, hi = box
    return lo + float(np.clip(x, 0.0, 1.0)) * (hi - lo)


def _gait_of(x: np.ndarray, base: CPG, phase_by: str) -> CPG:
    values = {k: _scaled(v, box) for v, (k, box) in zip(x, BOXES.items(), strict=True)}
    return dataclasses.replace(base, phase_by=phase_by, **values)


def module_gait_of(x: np.ndarray, ramp_seconds: float) -> ModuleGait:
    """The per-module gait of ``x = [amplitudes (n), phases (n), frequency]`` in the unit box (the per-module
    box: :data:`BOXES` and :data:`PHASE_BOX`)."""
    n = (len(x) - 1) // 2
    return ModuleGait(frequency=_scaled(x[-1], BOXES["frequency"]),
                      amplitudes=tuple(_scaled(v, BOXES["amplitude"]) for v in x[:n]),
                      phases=tuple(_scaled(v, PHASE_BOX) for v in x[n : 2 * n]),
                      ramp_seconds=ramp_seconds)  # fmt: skip


def module_x0(gait: ModuleGait) -> np.ndarray:
    """``gait`` as a point of the unit box (:func:`module_gait_of`'s inverse, phases wrapped, values clipped)."""
    wrapped = np.angle(np.exp(1j * np.asarray(gait.phases)))  # into (−π, π]: the same waves
    return np.clip(np.concatenate([[_unit(a, BOXES["amplitude"]) for a in gait.amplitudes],
                                   [_unit(p, PHASE_BOX) for p in wrapped],
                                   [_unit(gait.frequency, BOXES["frequency"])]]), 0.0, 1.0)  # fmt: skip


def _cmaes(
    speed: Callable[[G], float], decode: Callable[[np.ndarray], G], x0: np.ndarray, budget: int, seed: int,
    popsize: int,
) -> tuple[G | None, float]:  # fmt: skip
    """The fastest gait of ``budget`` CMA-ES evaluations from ``x0`` in the unit box, and its speed."""
    cma = require("cma", "gait search")
    es = cma.CMAEvolutionStrategy(np.clip(x0, 0, 1), SIGMA, {"bounds": [0, 1], "seed": seed, "verbose": -9,
                                                             "popsize": popsize})  # fmt: skip
    best, best_speed, used = None, -np.inf, 0
    while used < budget:
        xs = es.ask()
        values = []
        for x in xs[: budget - used]:  # the last generation may be cut short by the budget
            gait = decode(np.asarray(x))
            v = speed(gait)
            values.append(-v)
            if v > best_speed:
                best, best_speed = gait, v
        used += len(values)
        if len(values) == len(xs):
            es.tell(xs, values)
    return best, best_speed


def _check(budget: int, episodes: int) -> None:
    require("cma", "gait search")
    if budget < 2:
        raise ValueError(f"budget: expected at least 2 evaluations, got {budget}")
    if episodes < 1:
        raise ValueError(f"episodes: expected at least 1, got {episodes}")


def _speed_on(
    asm: Assembly, episodes: int, seed_base: int, episode_seconds: float, n_modules: tuple[int, int] | None,
    realism: str | None,
) -> Callable[[CPG | ModuleGait], float]:  # fmt: skip
    """A gait's mean forward speed on ``asm``'s search episodes."""
    n_modules = (asm.n_modules, asm.n_modules) if n_modules is None else n_modules
    hardware = {"realism": realism} if realism else {}

    def speed(gait: CPG | ModuleGait) -> float:
        runs = [run_episode(LOCOMOTION, asm, seed_base + k, episode_seconds, n_modules, {"gait": gait, **hardware})
                for k in range(episodes)]  # fmt: skip
        return float(np.mean([ep.forward_speed for ep in runs]))

    return speed


def search_gait(
    asm: Assembly,
    budget: int = BUDGET,
    episodes: int = 1,
    start: CPG | None = None,
    seed: int = 0,
    episode_seconds: float = 10.0,
    n_modules: tuple[int, int] | None = None,
    realism: str | None = None,
    seed_base: int = SEARCH_SEED,
) -> tuple[CPG, dict[str, Any]]:
    """The best one-for-all-style gait CMA-ES finds for ``asm`` in ``budget`` evaluations (each ``episodes``
    episodes; with the hardware preset ``realism``, if given), and a summary (best speed, the shipped gait's
    speed, evaluations)."""
    _check(budget, episodes)
    start = CPG.from_yaml() if start is None else start
    speed = _speed_on(asm, episodes, seed_base, episode_seconds, n_modules, realism)
    x0 = np.array([_unit(getattr(start, k), box) for k, box in BOXES.items()])
    best = start
    best_speed = start_speed = speed(start)
    for i, phase_by in enumerate(PHASE_BY):  # the ordering is discrete: an equal share of the budget for each
        share = (budget - 1) // len(PHASE_BY) + (1 if i < (budget - 1) % len(PHASE_BY) else 0)
        gait, v = _cmaes(speed, lambda x, p=phase_by: _gait_of(x, start, p), x0, share, seed + i + 1, POPSIZE)
        if v > best_speed:
            best, best_speed = gait, v
    return best, {"forward_speed": best_speed, "start_forward_speed": start_speed, "evaluations": budget,
                  "episodes": episodes, "seed": seed}  # fmt: skip


def search_module_gait(
    asm: Assembly,
    budget: int = MODULE_BUDGET,
    episodes: int = 1,
    start: CPG | ModuleGait | None = None,
    seed: int = 0,
    episode_seconds: float = 10.0,
    n_modules: tuple[int, int] | None = None,
    realism: str | None = None,
    seed_base: int = SEARCH_SEED,
    record: list[tuple[ModuleGait, float]] | None = None,
) -> tuple[ModuleGait, dict[str, Any]]:
    """The best per-module gait CMA-ES finds for ``asm`` in ``budget`` evaluations, from ``start`` (default:
    the shipped gait on ``asm``, evaluated first), and a summary as :func:`search_gait`'s; every evaluation's
    ``(gait, speed)`` is appended to ``record`` if given."""
    _check(budget, episodes)
    start = CPG.from_yaml() if start is None else start
    start = start if isinstance(start, ModuleGait) else start.for_assembly(asm)
    if start.n_modules != asm.n_modules:
        raise ValueError(f"start: a gait of {start.n_modules} modules for an assembly of {asm.n_modules}")
    measure = _speed_on(asm, episodes, seed_base, episode_seconds, n_modules, realism)

    def speed(g: ModuleGait) -> float:
        v = measure(g)
        if record is not None:
            record.append((g, v))
        return v

    best = start
    best_speed = start_speed = speed(start)
    gait, v = _cmaes(speed, lambda x: module_gait_of(x, start.ramp_seconds), module_x0(start), budget - 1,
                     seed + 1, MODULE_POPSIZE)  # fmt: skip
    if v > best_speed:
        best, best_speed = gait, v
    return best, {"forward_speed": best_speed, "start_forward_speed": start_speed, "evaluations": budget,
                  "episodes": episodes, "seed": seed}  # fmt: skip
