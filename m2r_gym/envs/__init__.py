"""Gymnasium environments, registered on ``import m2r_gym``: ``m2r_gym/Track-v0``, ``m2r_gym/Reach-v0`` and
``m2r_gym/Locomotion-v0``."""

from gymnasium.envs.registration import register, registry

from m2r_gym.envs.base import AnalyticBaseline, M2rEnv
from m2r_gym.envs.config import EnvConfig
from m2r_gym.envs.locomotion import LocomotionConfig, LocomotionEnv
from m2r_gym.envs.reach import ReachConfig, ReachEnv
from m2r_gym.envs.sim import Sim, build_sim
from m2r_gym.envs.track import TrackConfig, TrackEnv
from m2r_gym.envs.vector import M2rVectorEnv

ENTRY_POINTS = {
    "m2r_gym/Track-v0": "m2r_gym.envs.track:TrackEnv",
    "m2r_gym/Reach-v0": "m2r_gym.envs.reach:ReachEnv",
    "m2r_gym/Locomotion-v0": "m2r_gym.envs.locomotion:LocomotionEnv",
}
VECTOR_ENTRY_POINTS = {  # gym.make_vec(..., vectorization_mode="vector_entry_point"): envs stepped in threads
    "m2r_gym/Track-v0": "m2r_gym.envs.vector:TrackVectorEnv",
    "m2r_gym/Reach-v0": "m2r_gym.envs.vector:ReachVectorEnv",
    "m2r_gym/Locomotion-v0": "m2r_gym.envs.vector:LocomotionVectorEnv",
}
ENV_IDS = tuple(ENTRY_POINTS)


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent)."""
    for env_id, entry in ENTRY_POINTS.items():
        if env_id not in registry:
            # episodes end by the envs' own episode_seconds: no max_episode_steps
            register(id=env_id, entry_point=entry, vector_entry_point=VECTOR_ENTRY_POINTS[env_id])


register_envs()

__all__ = [
    "ENV_IDS",
    "AnalyticBaseline",
    "EnvConfig",
    "LocomotionConfig",
    "LocomotionEnv",
    "M2rEnv",
    "M2rVectorEnv",
    "ReachConfig",
    "ReachEnv",
    "Sim",
    "TrackConfig",
    "TrackEnv",
    "build_sim",
    "register_envs",
]
