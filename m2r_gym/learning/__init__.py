"""Learning: loading trained agents, the SB3 and RLlib glue, and the gait student distilled from the experts.

``from m2r_gym.learning import GaitStudent`` imports the student (it needs torch) on first use, so that
``m2r_gym.learning`` loads without it; ``gait=GaitStudent.load(name)`` gives Locomotion-v0 its gaits.
"""

from typing import Any

from m2r_gym.learning.agent import Agent, env_kwargs_of_run

__all__ = ["Agent", "env_kwargs_of_run"]  # and GaitStudent, on first use (__getattr__)


def __getattr__(name: str) -> Any:
    if name == "GaitStudent":
        from m2r_gym.learning.gait_student import GaitStudent

        return GaitStudent
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
