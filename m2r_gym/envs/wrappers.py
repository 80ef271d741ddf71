"""Training-side wrappers for the environments (rl_zoo3's ``env_wrapper`` hyperparameter can name them)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np


class LogTrackingReward(gym.Wrapper):
    """Reward ``−log10(mean squared tracking error of the step)`` instead of the env's weighted costs.

    A squared-error reward lets the few episodes with the largest errors dominate the return, so an agent
    can raise its return while tracking the typical assembly worse; on a log scale every assembly's
    relative improvement counts the same. Unstable steps keep the env's −10; ``info["reward_env"]`` keeps
    the env's own reward. Only the training signal changes: evaluations read the RMS error from ``info``.
    """

    floor = 1e-12  # [rad²]: an error this small is as good as none

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info = {**info, "reward_env": reward}
        if not info.get("unstable", False):
            reward = -float(np.log10(info["mse_error"] + self.floor))
        return obs, reward, terminated, truncated, info
