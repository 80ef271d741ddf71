"""Learning: loading trained agents, the SB3 and RLlib glue, and the gait student distilled from the experts.

``GaitStudent`` (it needs torch) is imported on first use, so that ``m2r_gym.learning`` loads without it.
"""

from typing import Any

from m2r_gym.learning.agent import Agent, env_kwargs_of_run

__all__ = ["Agent", "GaitStudent", "env_kwargs_of_run"]


def __getattr__(name: str) -> Any:
    if name == "GaitStudent":
        from m2r_gym.learning.gait_student import GaitStudent

        return GaitStudent
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
