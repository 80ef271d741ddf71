"""Tasks: one description per env of what an evaluation runs and reports, and the one episode runner.

A :class:`Task` names its env, its episode record (:mod:`m2r_gym.evaluation.episodes`), its methods and what
each runs (:mod:`m2r_gym.evaluation.methods`), the gains its table reports, how its results are written
(:class:`~m2r_gym.evaluation.report.Report`: the metric and its direction among them) and its protocol.
:func:`run_episode` and :func:`run_method` run any method of any task; ``m2r compare``, ``m2r benchmark``,
``m2r sweep``, the tuning and the gait searches all go through them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from m2r_gym.envs import LocomotionEnv, ReachEnv, TrackEnv
from m2r_gym.evaluation import methods as M
from m2r_gym.evaluation.episodes import LocomotionEpisode, ReachEpisode, TrackEpisode
from m2r_gym.evaluation.protocol import Protocol, default_protocol
from m2r_gym.evaluation.report import LOCOMOTION_REPORT, REACH_REPORT, TRACK_REPORT, Report
from m2r_gym.evaluation.rollout import padding, rollout
from m2r_gym.robot.assembly import Assembly

TRACK, REACH, LOCOMOTION = "m2r_gym/Track-v0", "m2r_gym/Reach-v0", "m2r_gym/Locomotion-v0"
Options = Callable[[str, Any, Mapping[str, Any]], dict[str, Any]]  #: ``(method, agent, overrides)`` → env options


@dataclass(frozen=True)
class Task:
    """What an evaluation of one env runs and reports."""

    env_id: str
    env: type  #: the env class (:class:`~m2r_gym.envs.base.M2rEnv`)
    episode: type  #: the episode record, read off a rollout
    methods: tuple[str, ...]  #: every method it knows
    default_methods: tuple[str, ...]  #: what ``m2r compare`` runs without ``--methods``
    learned: tuple[str, ...]  #: the methods whose agent acts in the episode
    per_assembly: tuple[str, ...]  #: the methods that need options of their own for each assembly (a gait, gains)
    options: Options  #: a method's env options
    pairs: Callable[[tuple[str, ...], Mapping[str, Any]], list[tuple[str, str]]]  #: the gains the table reports
    report: Report
    overrides: tuple[str, ...]  #: the env options an evaluation may set for every method (its condition)

    @property
    def metric(self) -> str:
        """The score every method is ranked by: a field of the episode record."""
        return self.report.metric

    @property
    def higher_is_better(self) -> bool:
        return self.report.higher_is_better

    @property
    def name(self) -> str:
        """``Track-v0``: the env id without the namespace."""
        return self.env_id.split("/")[-1]

    def protocol(self) -> Protocol:
        """The shipped protocol of the task's env."""
        return default_protocol(self.env_id)

    def method_options(self, method: str, agent=None, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """The env options ``method`` runs with (a clear error for an unknown method or a missing agent)."""
        if method not in self.methods:
            raise ValueError(f"method: expected one of {self.methods} for {self.env_id}, got {method!r}")
        if method in self.learned and agent is None:
            raise ValueError(f"method {method!r} needs an agent")
        return self.options(method, agent, overrides or {})

    def check_overrides(self, overrides: Mapping[str, Any]) -> dict[str, Any]:
        """``overrides`` checked: options of the task's condition only, with valid values (the env's own errors)."""
        wrong = sorted(set(overrides) - set(self.overrides))
        if wrong:
            raise ValueError(f"{self.name}: {', '.join(wrong)} cannot be set for every method (expected some of "
                             f"{self.overrides})")  # fmt: skip
        self.env.Config(**overrides)
        return dict(overrides)

    def scores(self, results: Mapping[str, list[list[Any]]]) -> dict[str, np.ndarray]:
        """``{method: (assemblies, episodes)}`` of the task's metric."""
        return {m: np.array([[getattr(ep, self.metric) for ep in row] for row in eps]) for m, eps in results.items()}


TASKS = {
    TRACK: Task(TRACK, TrackEnv, TrackEpisode, M.TRACK_METHODS, (*M.ANALYTIC, *M.ANALYTIC_PAPER, *M.LEARNED),
                M.LEARNED, ("adaptive_oracle_gains",), M.tracking_options, M.tracking_pairs, TRACK_REPORT,
                ("reconfigure_prob", "reconfigure_kinds", "realism", "controller_gains")),
    REACH: Task(REACH, ReachEnv, ReachEpisode, M.REACH_METHODS, (*M.ANALYTIC, *M.ANALYTIC_PAPER),  # no agent shipped
                M.LEARNED, (), M.tracking_options, M.tracking_pairs, REACH_REPORT, ("realism", "controller_gains")),
    LOCOMOTION: Task(LOCOMOTION, LocomotionEnv, LocomotionEpisode, M.LOCOMOTION_METHODS, M.LOCOMOTION_DEFAULT,
                     M.LOCOMOTION_LEARNED, M.GAIT_METHODS, M.locomotion_options, M.locomotion_pairs,
                     LOCOMOTION_REPORT, ("realism", "controller_gains")),
}  # fmt: skip


def task(env_id: str | Task) -> Task:
    """The task of ``env_id`` (a task is returned as it is)."""
    if isinstance(env_id, Task):
        return env_id
    if env_id not in TASKS:
        raise ValueError(f"env: expected one of {tuple(TASKS)}, got {env_id!r}")
    return TASKS[env_id]


def run_episode(
    env_id: str | Task,
    asm: Assembly,
    seed: int,
    episode_seconds: float,
    n_modules: tuple[int, int],
    options: Mapping[str, Any] | None = None,
    agent=None,
):
    """One episode of ``env_id``'s env on ``asm`` with env ``options`` (e.g. ``base_controller``,
    ``controller_gains``, ``gait``, ``realism``), plus ``agent``'s actions if given (an
    :class:`~m2r_gym.learning.agent.Agent`, in the action and observation spaces it trained with: its
    :meth:`~m2r_gym.learning.agent.Agent.env_options` under ``options``); spaces padded by
    :func:`~m2r_gym.evaluation.rollout.padding`. Returns the task's episode record."""
    t = task(env_id)
    options = {**(agent.env_options() if agent is not None else {}), **(options or {})}
    max_dof, max_modules = padding(n_modules, agent, **{"locked_terminal": t.env.Config.locked_terminal, **options})
    env = t.env(assembly=asm, split=None, episode_seconds=episode_seconds, max_dof=max_dof, max_modules=max_modules,
                **options)  # fmt: skip
    return t.episode.from_rollout(rollout(env, seed, agent, t.episode.watch))


def run_method(
    env_id: str | Task,
    method: str,
    assemblies: Sequence[Assembly],
    seeds: Sequence[Sequence[int]],
    episode_seconds: float,
    n_modules: tuple[int, int],
    agent=None,
    overrides: Mapping[str, Any] | None = None,
    per_assembly: Sequence[Mapping[str, Any]] | None = None,
    progress: Callable[[], None] | None = None,
) -> list[list[Any]]:
    """``method`` on every assembly with its seeds (``seeds[a]``): episode records as ``[assembly][episode]``.

    ``agent`` is required for the learned methods; ``overrides`` are env options every method meets (the
    condition: events, a hardware preset; or a candidate gait being scored); ``per_assembly[a]`` adds options of
    assembly ``a``'s own, required by the task's ``per_assembly`` methods (an oracle's tuned gains, a searched or
    retrieved gait); ``progress`` is called after each episode."""
    t = task(env_id)
    base = t.method_options(method, agent, overrides)
    if method in t.per_assembly and (per_assembly is None or len(per_assembly) != len(assemblies)):
        raise ValueError(f"{method}: needs options of each assembly's own (per_assembly, one per assembly)")
    agent = agent if method in t.learned else None
    out = []
    for a, (asm, asm_seeds) in enumerate(zip(assemblies, seeds, strict=True)):
        options = {**(overrides or {}), **base, **(per_assembly[a] if per_assembly is not None else {})}
        row = []
        for seed in asm_seeds:
            row.append(run_episode(t, asm, seed, episode_seconds, n_modules, options, agent))
            if progress is not None:
                progress()
        out.append(row)
    return out
