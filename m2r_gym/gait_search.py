"""``m2r gait ASM.json --budget N``: a gait searched for one assembly with CMA-ES (the ``cma`` package).

The upper reference of Locomotion-v0's analytic gait: where ``configs/gait.yaml`` is one parameter set
for every assembly, this search tunes the CPG's amplitude, frequency and phase lag to one assembly, from
the shipped gait (both phase orderings, half the budget each), maximising the mean forward speed over
``episodes`` search episodes. The search episodes have their own seeds (:data:`SEARCH_SEED` + k), never
those of an evaluation, so an evaluated episode is not one the gait was fitted to.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from m2r_gym.assembly import Assembly
from m2r_gym.control.cpg import CPG, PHASE_BY
from m2r_gym.evaluation.locomotion import run_locomotion_episode

SEARCH_SEED = 900_000
# searched parameters: name → (low, high); CMA-ES works in [0, 1]^3, mapped linearly onto these boxes
BOXES = {"amplitude": (0.1, 1.4), "frequency": (0.2, 3.0), "phase_lag": (-np.pi, np.pi)}
BUDGET = 24  # evaluations per assembly (m2r compare's default): the shipped gait, then about 4 generations per ordering
POPSIZE = 3  # CMA-ES population: a small one, for a budget of a few dozen evaluations


def _gait_of(x: np.ndarray, base: CPG, phase_by: str) -> CPG:
    pairs = zip(x, BOXES.items(), strict=True)
    values = {k: lo + float(np.clip(v, 0.0, 1.0)) * (hi - lo) for v, (k, (lo, hi)) in pairs}
    return dataclasses.replace(base, phase_by=phase_by, **values)


def search_gait(
    asm: Assembly,
    budget: int = BUDGET,
    episodes: int = 1,
    start: CPG | None = None,
    seed: int = 0,
    episode_seconds: float = 10.0,
    n_modules: tuple[int, int] | None = None,
    realism: str | None = None,
) -> tuple[CPG, dict[str, Any]]:
    """The best gait CMA-ES finds for ``asm`` in ``budget`` evaluations (each ``episodes`` episodes; with the
    hardware preset ``realism``, if given), and a summary (best speed, the shipped gait's speed, evaluations)."""
    try:
        import cma
    except ImportError:
        raise ValueError("gait search: needs cma: pip install 'm2r_gym[eval]'") from None
    if budget < 2:
        raise ValueError(f"budget: expected at least 2 evaluations, got {budget}")
    if episodes < 1:
        raise ValueError(f"episodes: expected at least 1, got {episodes}")
    start = CPG.from_yaml() if start is None else start
    n_modules = (asm.n_modules, asm.n_modules) if n_modules is None else n_modules

    def speed(gait: CPG) -> float:
        hardware = {"realism": realism} if realism else {}
        runs = [run_locomotion_episode(asm, SEARCH_SEED + k, episode_seconds, n_modules, gait, env_kwargs=hardware)
                for k in range(episodes)]  # fmt: skip
        return float(np.mean([ep.forward_speed for ep in runs]))

    x0 = np.array([(getattr(start, k) - lo) / (hi - lo) for k, (lo, hi) in BOXES.items()])
    best, best_speed, evaluations = start, speed(start), 1
    start_speed = best_speed
    for i, phase_by in enumerate(PHASE_BY):  # the ordering is discrete: an equal share of the budget for each
        share = (budget - 1) // len(PHASE_BY) + (1 if i < (budget - 1) % len(PHASE_BY) else 0)
        es = cma.CMAEvolutionStrategy(np.clip(x0, 0, 1), 0.25, {"bounds": [0, 1], "seed": seed + i + 1,
                                                                "verbose": -9, "popsize": POPSIZE})  # fmt: skip
        used = 0
        while used < share:
            xs = es.ask()
            values = []
            for x in xs[: share - used]:  # the last generation may be cut short by the budget
                gait = _gait_of(np.asarray(x), start, phase_by)
                v = speed(gait)
                values.append(-v)
                if v > best_speed:
                    best, best_speed = gait, v
            used += len(values)
            evaluations += len(values)
            if len(values) == len(xs):
                es.tell(xs, values)
    return best, {"forward_speed": best_speed, "start_forward_speed": start_speed, "evaluations": evaluations,
                  "episodes": episodes, "seed": seed}  # fmt: skip
