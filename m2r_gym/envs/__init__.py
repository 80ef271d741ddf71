"""Gymnasium environments, registered on ``import m2r_gym``: ``m2r_gym/Track-v0`` and ``m2r_gym/Reach-v0``."""

from gymnasium.envs.registration import register, registry

from m2r_gym.envs.base import AnalyticBaseline, M2rEnv
from m2r_gym.envs.reach import ReachEnv
from m2r_gym.envs.track import TrackEnv

ENV_IDS = ("m2r_gym/Track-v0", "m2r_gym/Reach-v0")


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent)."""
    for env_id, entry in zip(ENV_IDS, ("m2r_gym.envs.track:TrackEnv", "m2r_gym.envs.reach:ReachEnv"), strict=True):
        if env_id not in registry:
            register(id=env_id, entry_point=entry)  # episodes end by the envs' own episode_seconds


register_envs()

__all__ = ["ENV_IDS", "AnalyticBaseline", "M2rEnv", "ReachEnv", "TrackEnv", "register_envs"]
