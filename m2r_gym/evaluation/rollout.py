"""The rollout: one env stepped from a seeded reset to its end, the same loop for every task.

An episode's metrics are read off the rollout by the task's record (:mod:`m2r_gym.evaluation.episodes`); which
env, with which options, is the task's (:mod:`m2r_gym.evaluation.tasks`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from m2r_gym.envs import EnvConfig


@dataclass
class Rollout:
    """An env stepped to the end: each agent step's ``info``, what was watched after each step, the env at the end."""

    env: Any  #: the :class:`~m2r_gym.envs.base.M2rEnv`, after its last step
    infos: list[dict[str, Any]]
    watched: list[Any]


def rollout(env, seed: int, agent=None, watch: Callable[[Any], Any] | None = None) -> Rollout:
    """Reset ``env`` with ``seed`` and step it until it terminates or truncates: ``agent``'s actions (an
    :class:`~m2r_gym.learning.agent.Agent`), or zero actions (the env's base policy alone). ``watch(env)`` is
    recorded after every step (nothing when ``None``)."""
    obs, _ = env.reset(seed=seed)
    if agent is not None:
        agent.reset()
    zero = np.zeros(env.action_space.shape, np.float32)
    infos, watched = [], []
    while True:
        obs, _, terminated, truncated, info = env.step(zero if agent is None else agent.predict(obs))
        infos.append(info)
        if watch is not None:
            watched.append(watch(env))
        if terminated or truncated:
            return Rollout(env, infos, watched)


def padding(n_modules: tuple[int, int], agent=None, **options: Any) -> tuple[int, int]:
    """``(max_dof, max_modules)`` of an evaluation's spaces: the env's own slots for ``n_modules`` under the env
    ``options`` that change them (``locked_terminal``, ``reconfigure_prob``, ``reconfigure_kinds``:
    :class:`~m2r_gym.envs.config.EnvConfig`); an agent that is not size-agnostic gets the slots it was trained
    with, which must be enough."""
    known = {k: options[k] for k in ("locked_terminal", "reconfigure_prob", "reconfigure_kinds") if k in options}
    cfg = EnvConfig(n_modules=tuple(n_modules), **known)
    need = (cfg.dof_slots, cfg.module_slots)
    if agent is None or agent.any_size:
        return need
    have = agent.slots
    if have[0] < need[0] or have[1] < need[1]:
        events = " with reconfiguration" if cfg.reconfigure_prob > 0 else ""
        raise ValueError(f"agent: trained with {have[0]} joint and {have[1]} module slots; {n_modules[0]}–"
                         f"{n_modules[1]} modules{events} need {need[0]} and {need[1]} (train with --env-kwargs "
                         f"max_dof:{need[0]} max_modules:{need[1]}, or a ModularPolicy)")  # fmt: skip
    return have
