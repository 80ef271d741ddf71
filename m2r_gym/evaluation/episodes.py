"""Episode records: what one episode of each task measured, read off its rollout (:mod:`m2r_gym.evaluation.rollout`).

Every record has ``from_rollout`` (the record of a finished rollout), ``watch`` (what the rollout reads off the env
after each agent step besides its ``info``; ``None``: nothing) and ``success(threshold)`` (the protocol's success
criterion, :attr:`~m2r_gym.evaluation.protocol.Protocol.success`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from m2r_gym.envs.observation import finite
from m2r_gym.evaluation.rollout import Rollout

GRAVITY = 9.81  # [m/s²], for the cost of transport


@dataclass
class TrackEpisode:
    """One Track-v0 episode's metrics and its error trace."""

    rms_error: float  #: [rad] over the joints and the physics steps
    max_error: float  #: [rad] largest |q_d − q| over the joints and the physics steps
    rms_torque: float  #: [N·m]
    rms_torque_rate: float  #: [N·m/s] RMS of (τ_k − τ_{k−1}) / Δt at 1 kHz: the chattering criterion of ``m2r tune``
    unstable: bool
    errors: np.ndarray  #: (steps, joints): q_d − q at the agent steps, as the observation shows it (rows NaN-padded
    #: if the joints changed)
    events: int = 0  #: reconfiguration events (attach or detach) that happened
    post_event_rms: float = float("nan")  #: [rad] RMS error over the 1 s after each event (NaN without events)
    events_skipped: int = 0  #: attachments skipped: no free connector kept the new module clear

    @staticmethod
    def watch(env) -> np.ndarray:
        """The joint errors after a step, as the observation would show the true state."""
        return finite(env.joint_errors)

    @classmethod
    def from_rollout(cls, run: Rollout) -> TrackEpisode:
        env, infos = run.env, run.infos
        mse = [i["mse_error"] for i in infos]
        events = [k + 1 for k, i in enumerate(infos) if i["reconfigured"]]  # the first step after each event
        width = max(len(e) for e in run.watched)  # the joints changed mid-episode: shorter rows NaN-padded
        err = np.array([np.pad(e, (0, width - len(e)), constant_values=np.nan) for e in run.watched])
        rms_torque = float(np.sqrt(np.mean([i["mse_torque"] for i in infos])) * env.tau_max)
        rate = float(np.sqrt(np.mean([i["mse_torque_step"] for i in infos])) / env.dt_physics)
        window = round(1.0 / env.dt)  # agent steps in 1 s
        after = [m for k in events for m in mse[k : k + window]]
        post = float(np.sqrt(np.mean(after))) if after else float("nan")
        return cls(float(np.sqrt(np.mean(mse))), float(max([0.0, *(i["max_error"] for i in infos)])), rms_torque, rate,
                   any(i["unstable"] for i in infos), err, len(events), post, infos[-1]["events_skipped"])  # fmt: skip

    def success(self, threshold: float) -> bool:
        """Stable, with an RMS error below ``threshold`` [rad]."""
        return not self.unstable and self.rms_error < threshold


@dataclass
class ReachEpisode:
    """One Reach-v0 episode's metrics."""

    final_distance: float  #: [m] tip–target distance at the end (at the last stable step of an unstable episode)
    mean_distance: float  #: [m] over the agent steps
    rms_error: float  #: [rad] tracking error of the IK reference
    rms_torque: float  #: [N·m]
    unstable: bool

    watch = None

    @classmethod
    def from_rollout(cls, run: Rollout) -> ReachEpisode:
        distances = [i["distance"] for i in run.infos if "distance" in i] or [float("nan")]
        return cls(float(distances[-1]), float(np.mean(distances)),
                   float(np.sqrt(np.mean([i["mse_error"] for i in run.infos]))),
                   float(np.sqrt(np.mean([i["mse_torque"] for i in run.infos])) * run.env.tau_max),
                   any(i["unstable"] for i in run.infos))  # fmt: skip

    def success(self, threshold: float) -> bool:
        """Stable, with the tip closer than ``threshold`` [m] to the target at the end."""
        return not self.unstable and self.final_distance < threshold


@dataclass
class LocomotionEpisode:
    """One Locomotion-v0 episode's metrics. A flipped or blown-up episode travels nothing: its ``forward_speed`` is 0,
    whatever it covered before."""

    forward_speed: float  #: [m/s] horizontal CoM displacement from the start ÷ episode time; 0 if flipped or unstable
    distance: float  #: [m] horizontal CoM displacement at the end (at the flip for a flipped episode)
    flipped: bool
    unstable: bool
    energy: float  #: [J] Σ |τ q̇| Δt of the motors
    mass: float  #: [kg] of the robot (payload included)
    rms_torque: float  #: [N·m]

    watch = None

    @classmethod
    def from_rollout(cls, run: Rollout) -> LocomotionEpisode:
        env, last = run.env, run.infos[-1]
        energy = sum((i["energy"] for i in run.infos if not i["unstable"]), 0.0)  # a blown-up step's is garbage
        flipped, unstable = bool(last.get("flipped", False)), bool(last["unstable"])
        distance = float(last.get("distance", 0.0))
        speed = 0.0 if flipped or unstable else distance / env.config.episode_seconds
        mass = float(env.sim.model.body_subtreemass[0])
        return cls(speed, distance, flipped, unstable, energy, mass,
                   float(np.sqrt(np.mean([i["mse_torque"] for i in run.infos])) * env.tau_max))  # fmt: skip

    @property
    def cost_of_transport(self) -> float:
        """``E / (m g d)``: energy per weight and distance (``inf`` without progress)."""
        return self.energy / (self.mass * GRAVITY * self.distance) if self.forward_speed > 0 else np.inf

    def success(self, threshold: float) -> bool:
        """Faster than ``threshold`` [m/s] (a flipped or blown-up episode has speed 0)."""
        return self.forward_speed > threshold
