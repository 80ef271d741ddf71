"""Gymnasium environments, registered on ``import m2r_gym`` (``gym.register_envs(m2r_gym)`` says so to linters).

The main ids, :data:`ENV_IDS`: ``m2r_gym/Track-v0``, ``m2r_gym/Reach-v0`` and ``m2r_gym/Locomotion-v0``; and
two variants of Track-v0 (:data:`VARIANTS`): ``m2r_gym/TrackPureRL-v0`` (no base controller: the action is
the whole torque) and ``m2r_gym/TrackFixedSize-v0`` (4 modules, so always 3 joints and no padded slot).
Every id is registered with ``max_episode_steps`` (its episode length at its default options: Track-v0 and
Locomotion-v0 500 steps, Reach-v0 200) and a vector entry point (``gym.make_vec``: the envs stepped in
threads, :class:`M2rVectorEnv`).
"""

from gymnasium.envs.registration import register, registry

from m2r_gym.envs.base import AnalyticBaseline, M2rEnv
from m2r_gym.envs.config import RECONFIGURE_KINDS, EnvConfig, check_time_limit
from m2r_gym.envs.locomotion import LocomotionConfig, LocomotionEnv
from m2r_gym.envs.reach import ReachConfig, ReachEnv
from m2r_gym.envs.sim import Sim, build_sim
from m2r_gym.envs.track import TrackConfig, TrackEnv
from m2r_gym.envs.vector import LocomotionVectorEnv, M2rVectorEnv, ReachVectorEnv, TrackVectorEnv

TASKS = {  # main id: its env class and vector env class
    "m2r_gym/Track-v0": (TrackEnv, TrackVectorEnv),
    "m2r_gym/Reach-v0": (ReachEnv, ReachVectorEnv),
    "m2r_gym/Locomotion-v0": (LocomotionEnv, LocomotionVectorEnv),
}
VARIANTS = {  # variant id: the main id it is a variant of and the options it registers
    "m2r_gym/TrackPureRL-v0": ("m2r_gym/Track-v0", {"base_controller": None}),
    "m2r_gym/TrackFixedSize-v0": ("m2r_gym/Track-v0", {"n_modules": 4}),
}
ENV_IDS = tuple(TASKS)


def _path(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent)."""
    ids = {env_id: (env_id, {}) for env_id in ENV_IDS} | VARIANTS
    for env_id, (task, kwargs) in ids.items():
        if env_id not in registry:
            env, vector = TASKS[task]
            register(id=env_id, entry_point=_path(env), vector_entry_point=_path(vector), kwargs=kwargs,
                     max_episode_steps=env.Config.from_kwargs(kwargs).episode_steps)  # fmt: skip


register_envs()

__all__ = [
    "ENV_IDS",
    "RECONFIGURE_KINDS",
    "TASKS",
    "VARIANTS",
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
    "check_time_limit",
    "register_envs",
]
