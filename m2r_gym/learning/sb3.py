"""Stable-Baselines3's ``VecEnv`` over an :class:`~m2r_gym.envs.vector.M2rVectorEnv`: SB3 trains on envs
stepped in threads, with the conventions of SB3's ``DummyVecEnv`` (tested: the same trajectories).

    venv = SB3VecEnv.make("m2r_gym/Track-v0", n_envs=8, seed=0, env_kwargs={"split": "train"})
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.env_util import is_wrapped
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvObs, VecEnvStepReturn

from m2r_gym.envs.vector import M2rVectorEnv


class SB3VecEnv(VecEnv):
    """SB3's VecEnv API on a thread-stepped vector env.

    As ``DummyVecEnv``: an env whose episode ends is reset at once, its last observation in
    ``info["terminal_observation"]`` and ``info["TimeLimit.truncated"] = truncated and not terminated``;
    ``seed(s)`` seeds env ``i`` with ``s + i`` at the next ``reset()``. Wrap it in SB3's ``VecMonitor`` for
    episode statistics (``make`` does).
    """

    def __init__(self, venv: M2rVectorEnv) -> None:
        if not isinstance(venv, M2rVectorEnv):
            raise ValueError(f"venv: expected an M2rVectorEnv, got {type(venv).__name__}")
        if venv.autoreset_mode != AutoresetMode.SAME_STEP:
            raise ValueError("venv: SB3 resets finished envs in the same step: make it with autoreset_mode='SameStep'")
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self.render_mode = venv.render_mode
        self._actions: np.ndarray | None = None

    @classmethod
    def make(
        cls,
        env_id: str,
        n_envs: int,
        seed: int | None = None,
        env_kwargs: dict[str, Any] | None = None,
        wrapper_class: Callable[[gym.Env], gym.Env] | None = None,
        num_threads: int | None = None,
    ) -> VecEnv:
        """``n_envs`` envs of ``env_id`` in one vector env, seeded, monitored and wrapped as SB3's
        ``make_vec_env(env_id, n_envs, seed, env_kwargs=env_kwargs, wrapper_class=wrapper_class)``: each env's
        ``Monitor`` (episode return and length in the info at each episode's end) sees the env's own reward,
        under ``wrapper_class``. Without a wrapper one ``VecMonitor`` records the same, and the envs step in
        the vector env's compiled shares."""
        from stable_baselines3.common.monitor import Monitor
        from stable_baselines3.common.vec_env import VecMonitor

        wrappers = [Monitor, wrapper_class] if wrapper_class else []
        venv = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point",
                            autoreset_mode=AutoresetMode.SAME_STEP, num_threads=num_threads, env_wrappers=wrappers,
                            **(env_kwargs or {}))  # fmt: skip
        out: VecEnv = cls(venv.unwrapped)
        out.seed(seed)
        return out if wrapper_class else VecMonitor(out)

    def reset(self) -> VecEnvObs:
        seeds = [s if s is None else int(s) for s in self._seeds]
        options = self._options if any(self._options) else None
        if options is not None and any(o != options[0] for o in options):
            raise ValueError("SB3VecEnv: the same reset options for every env (one vector reset)")
        obs, self.reset_infos = self.venv.reset_envs(seed=seeds, options=options[0] if options else None)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, terminated, truncated, infos = self.venv.step_envs(self._actions)
        for i, info in enumerate(infos):
            if "final_obs" in info:  # the episode ended: info holds its last step and the reset's info
                self.reset_infos[i] = {k: v for k, v in info.items() if k not in ("final_obs", "final_info")}
                info = infos[i] = {**info["final_info"], "terminal_observation": info["final_obs"]}
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, rewards.astype(np.float32), terminated | truncated, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [self.venv.envs[i].get_wrapper_attr(attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for i in self._get_indices(indices):
            self.venv.envs[i].set_wrapper_attr(attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        envs = [self.venv.envs[i] for i in self._get_indices(indices)]
        return [env.get_wrapper_attr(method_name)(*method_args, **method_kwargs) for env in envs]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices=None) -> list[bool]:
        return [is_wrapped(self.venv.envs[i], wrapper_class) for i in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return list(self.venv.render())
