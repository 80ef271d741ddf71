"""Locomotion-v0 episodes: one method on one assembly with one seed, and the metrics of the run.

Methods: ``cpg`` (the one-for-all gait of ``configs/gait.yaml`` tracked by the tuned adaptive controller),
``cpg_cmaes`` (a gait searched for that assembly alone with CMA-ES, :mod:`m2r_gym.search.gait`: an
upper reference no deployed controller has), ``cpg_cmaes_modules`` (the same with a per-module gait: the
searches of the expert library, :mod:`m2r_gym.search.experts`), ``cpg_nearest`` (the expert library's gait of the
most similar training assembly, :func:`m2r_gym.search.experts.nearest_expert`: retrieval, no search on the
assembly), ``cpg_distilled`` (the gait a morphology-conditioned network distilled from the expert library
gives the assembly, :class:`m2r_gym.learning.gait_student.GaitStudent`), ``residual_rl`` (an agent's
residual torques over ``cpg``), ``gait_rl`` (an agent modulating the gait student's gait in closed loop:
Locomotion-v0's ``residual="gait"`` with ``gait_student``) and ``pure_rl`` (an agent's torques alone).
Every method of an evaluation sees the same assemblies, friction, disturbance, payload and mass errors:
they depend only on the episode seed.

A flipped or blown-up episode travels nothing: its ``forward_speed`` is 0, whatever it covered before.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from m2r_gym.control.cpg import CPG, ModuleGait
from m2r_gym.evaluation.episodes import padding
from m2r_gym.robot.assembly import Assembly

GRAVITY = 9.81  # [m/s²], for the cost of transport
LOCOMOTION_ANALYTIC = ("cpg", "cpg_cmaes", "cpg_cmaes_modules", "cpg_nearest")
LOCOMOTION_LEARNED = ("pure_rl", "residual_rl", "gait_rl")  #: an agent acts in the episode
GAIT_METHODS = ("cpg_cmaes", "cpg_cmaes_modules", "cpg_nearest", "cpg_distilled")  #: a gait given per assembly
LOCOMOTION_METHODS = (*LOCOMOTION_ANALYTIC, "cpg_distilled", *LOCOMOTION_LEARNED)


@dataclass
class LocomotionEpisode:
    """One episode's metrics."""

    forward_speed: float  #: [m/s] horizontal CoM displacement from the start ÷ episode time; 0 if flipped or unstable
    distance: float  #: [m] horizontal CoM displacement at the end (at the flip for a flipped episode)
    flipped: bool
    unstable: bool
    energy: float  #: [J] Σ |τ q̇| Δt of the motors
    mass: float  #: [kg] of the robot (payload included)
    rms_torque: float  #: [N·m]

    @property
    def cost_of_transport(self) -> float:
        """``E / (m g d)``: energy per weight and distance (``inf`` without progress)."""
        return self.energy / (self.mass * GRAVITY * self.distance) if self.forward_speed > 0 else np.inf

    def success(self, threshold: float) -> bool:
        return self.forward_speed > threshold


def run_locomotion_episode(
    asm: Assembly,
    seed: int,
    episode_seconds: float,
    n_modules: tuple[int, int],
    gait: CPG | ModuleGait | None = None,
    controller: str | None = "adaptive",
    agent=None,
    env_kwargs: dict | None = None,
) -> LocomotionEpisode:
    """One Locomotion-v0 episode on ``asm``: ``gait`` (default ``configs/gait.yaml``) tracked by
    ``controller`` (``None``: pure RL), plus ``agent``'s actions if given; spaces padded by
    :func:`~m2r_gym.evaluation.episodes.padding`."""
    from m2r_gym.envs import LocomotionEnv

    max_dof, max_modules = padding(n_modules, agent=agent, locked_terminal=False)
    env = LocomotionEnv(assembly=asm, base_controller=controller, split=None, episode_seconds=episode_seconds,
                        max_dof=max_dof, max_modules=max_modules, gait=gait, **(env_kwargs or {}))  # fmt: skip
    obs, _ = env.reset(seed=seed)
    if agent is not None:
        agent.reset()
    zero = np.zeros(env.action_space.shape, np.float32)
    energy, mse_tau = 0.0, []
    while True:
        action = zero if agent is None else agent.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        mse_tau.append(info["mse_torque"])
        if info["unstable"]:
            break
        energy += info["energy"]
        if terminated or truncated:
            break
    flipped, unstable = bool(info.get("flipped", False)), bool(info["unstable"])
    distance = float(info.get("distance", 0.0))
    speed = 0.0 if flipped or unstable else distance / episode_seconds
    mass = float(env.sim.model.body_subtreemass[0])
    return LocomotionEpisode(speed, distance, flipped, unstable, energy, mass,
                             float(np.sqrt(np.mean(mse_tau)) * env.tau_max))  # fmt: skip


def run_locomotion_method(
    method: str,
    assemblies: list[Assembly],
    seeds: list[list[int]],
    episode_seconds: float,
    n_modules: tuple[int, int],
    agent=None,
    gaits: list[CPG | ModuleGait] | None = None,
    progress: Callable[[], None] | None = None,
    realism: str | None = None,
) -> list[list[LocomotionEpisode]]:
    """``method`` on every assembly with its seeds: episodes as ``[assembly][episode]``.

    ``agent`` is required for the learned methods, ``gaits`` (one per assembly) for :data:`GAIT_METHODS`; for
    the other methods ``gaits`` replaces the shipped gait (``m2r tune cpg`` scores candidates this way).
    ``realism``: the env's hardware preset (the same draws for every method).
    """
    if method not in LOCOMOTION_METHODS:
        raise ValueError(f"method: expected one of {LOCOMOTION_METHODS}, got {method!r}")
    if method in LOCOMOTION_LEARNED and agent is None:
        raise ValueError(f"method {method!r} needs an agent")
    if method in GAIT_METHODS and (gaits is None or len(gaits) != len(assemblies)):
        raise ValueError(f"method {method!r} needs one gait per assembly")
    controller = None if method == "pure_rl" else "adaptive"
    env_kwargs = (agent.env_options() if agent is not None else {}) | ({"realism": realism} if realism else {})
    out = []
    for a, (asm, asm_seeds) in enumerate(zip(assemblies, seeds, strict=True)):
        gait = gaits[a] if gaits is not None else None
        row = []
        for seed in asm_seeds:
            row.append(run_locomotion_episode(asm, seed, episode_seconds, n_modules, gait, controller,
                                              agent if method in LOCOMOTION_LEARNED else None, env_kwargs))  # fmt: skip
            if progress is not None:
                progress()
        out.append(row)
    return out
