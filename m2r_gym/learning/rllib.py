"""RLlib: the m2r_gym envs registered for RLlib, and RLlib PPO agents as evaluation methods (docs/rllib.md).

``register_envs()`` registers every env with ``ray.tune.registry.register_env`` under its Gymnasium id
(``"m2r_gym/Track-v0"``, ...), so ``PPOConfig().environment("m2r_gym/Track-v0", env_config={...})`` builds
it in any env runner. :class:`RLlibAgent` acts with the RLModule of a run saved by
``baselines/train_rllib.py``; :meth:`m2r_gym.learning.agent.Agent.load` returns one for such a folder, so
``m2r compare --agent FOLDER`` evaluates it. Ray is imported only inside the functions that need it
(``pip install "m2r_gym[ray]"``); loading an agent unpickles code (RLlib's checkpoint files).
"""

from __future__ import annotations

import functools
import importlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from m2r_gym.envs import ENV_IDS
from m2r_gym.learning.agent import Agent, env_kwargs_of_run, spaces_env
from m2r_gym.util.extras import require

CHECKPOINT = "checkpoint"  #: the RLlib algorithm checkpoint inside an agent folder (``Algorithm.save_to_path``)
OBS_FILTER = "MeanStdFilter"  #: the env-to-module connector piece whose statistics normalise the observations
REWARD_CLIP = 10.0  #: SB3 VecNormalize's clip_reward, applied after the reward normalisation

if TYPE_CHECKING:
    from ray.rllib.algorithms.algorithm import Algorithm
    from ray.rllib.core.rl_module.rl_module import RLModule


def observation_connectors(env: Any = None, spaces: Any = None, device: Any = None, update_stats: bool = True) -> list:
    """The env-to-module connector pieces of the RLlib PPO agents (``config.env_runners(env_to_module_connector=
    observation_connectors)``; RLlib's signature, ``env``, ``spaces`` and ``device`` unused): the flattened
    observation normalised by its running mean and standard deviation (RLlib's ``MeanStdFilter``, as SB3's
    ``VecNormalize(norm_obs=True)``: clipped to ±10); ``update_stats=False`` freezes the statistics.

    The Dict observation is flattened in the env (:func:`make_env`'s ``flatten_observation``), not by RLlib's
    ``FlattenObservations`` connector: RLlib 2.61's ``ConnectorPipelineV2.merge_states`` pairs the stateful
    pieces' states with the pipeline's pieces by position, so a filter behind that stateless piece is never
    merged from remote env runners and a checkpoint holds no statistics, and its ``MeanStdFilter`` fails on a
    Dict space (docs/rllib.md).
    """
    from ray.rllib.connectors.env_to_module import MeanStdFilter

    return [MeanStdFilter(update_stats=update_stats)]


def make_env(env_id: str, config: Mapping[str, Any] | None = None) -> gym.Env:
    """The env ``env_id`` as RLlib's env creator builds it: ``gym.make(env_id, **config)`` with three training
    options that are not env options (the first two named as in the configs/*.yml files):

    * ``env_wrapper``: the import path of a wrapper class applied to the env (e.g.
      ``"m2r_gym.envs.wrappers.LogTrackingReward"``);
    * ``normalize_reward``: a discount ``γ``; the reward is divided by the running standard deviation of
      the discounted return (Gymnasium's ``NormalizeReward``, what SB3's ``VecNormalize(norm_reward=True)``
      does) and clipped to ±10;
    * ``flatten_observation``: the Dict observation as one vector, ``gymnasium.spaces.flatten`` of it (the
      keys in the Dict space's order), for RLlib's default MLP.

    ``config`` may be RLlib's ``EnvContext`` (a dict); its other keys are a run's stored env options
    (:func:`~m2r_gym.learning.agent.env_kwargs_of_run`), validated by the env (a misspelled option is a
    ``ValueError`` listing the valid ones, docs/envs.md).
    """
    import m2r_gym.envs  # noqa: F401  (registers the envs: RLlib's env runners are fresh processes)

    kwargs = dict(config or {})
    wrapper, gamma = kwargs.pop("env_wrapper", None), kwargs.pop("normalize_reward", None)
    flatten = kwargs.pop("flatten_observation", False)
    if env_id not in ENV_IDS:
        raise ValueError(f"env_id: expected one of {ENV_IDS}, got {env_id!r}")
    env = gym.make(env_id, **env_kwargs_of_run(kwargs))  # a run's gait_student as the env's gait
    if wrapper is not None:
        module, _, name = str(wrapper).rpartition(".")
        env = getattr(importlib.import_module(module), name)(env)
    if flatten:
        env = gym.wrappers.FlattenObservation(env)
    if gamma is not None:
        env = gym.wrappers.ClipReward(gym.wrappers.NormalizeReward(env, gamma=float(gamma)), -REWARD_CLIP, REWARD_CLIP)
    return env


def register_envs() -> tuple[str, ...]:
    """Register every m2r_gym env with RLlib (``ray.tune.registry.register_env``) under its Gymnasium id, with
    :func:`make_env` as the creator; returns the ids. Call before building an algorithm (idempotent)."""
    require("ray.rllib", "RLlib")
    from ray.tune.registry import register_env

    for env_id in ENV_IDS:
        register_env(env_id, functools.partial(make_env, env_id))
    return ENV_IDS


class RLlibAgent(Agent):
    """An RLlib PPO agent acting deterministically, with the interface of :class:`~m2r_gym.learning.agent.Agent`.

    It reproduces the training env runner's inference path with exploration off: the Dict observation
    flattened as the training env's ``FlattenObservation`` does (``gymnasium.spaces.flatten``: the keys the
    agent was trained on, ``run["obs_keys"]``, in the Dict space's order), normalised with the env runner's
    ``MeanStdFilter`` statistics (``(x − mean) / (std + 1e-8)``, clipped: :func:`observation_connectors`),
    ``forward_inference`` of the RLModule, the deterministic sample of its action distribution (the
    Gaussian's mean) and RLlib's ``unsquash_action`` into the action space (``normalize_actions=True``,
    RLlib's default: for the envs' ``[-1, 1]`` box it clips). ``RLlibAgent.load(path)`` reads a run of
    ``baselines/train_rllib.py``; the constructor wraps a module and filter state in memory (the script
    validates with the live ones).
    """

    def __init__(self, module: RLModule, connector_state: Mapping[str, Any], run: dict) -> None:
        from ray.rllib.utils.filter import RunningStat
        from ray.rllib.utils.numpy import SMALL_NUMBER

        if OBS_FILTER not in connector_state:
            raise ValueError(f"agent: no {OBS_FILTER} among the env-to-module connectors {sorted(connector_state)}")
        self.model, self.run = module, run
        self.observation_space = spaces_env(run, tuple(run["obs_keys"])).observation_space
        self.keys = tuple(self.observation_space.spaces)
        size, inputs = gym.spaces.flatdim(self.observation_space), module.observation_space
        f = connector_state[OBS_FILTER][None]  # the single agent's filter, over the flat observation
        stats = RunningStat.from_state(f["running_stats"][0])
        if len(f["running_stats"]) != 1 or (size,) != inputs.shape or stats.shape != inputs.shape:
            raise ValueError(f"agent: a module of input {inputs.shape} and filter statistics of shape {stats.shape} "
                             f"for the {size} numbers of {self.keys}")  # fmt: skip
        self._mean = stats.mean if f["de_mean_to_zero"] else 0.0
        self._scale = stats.std + SMALL_NUMBER if f["de_std_to_one"] else 1.0
        self._clip = f["clip_by_value"]
        self._dist = module.get_inference_action_dist_cls()
        self.reset()

    @classmethod
    def load(cls, path: str | Path) -> RLlibAgent:
        """The agent saved in run folder ``path`` by ``baselines/train_rllib.py`` (``checkpoint/``, ``run.json``).

        Sets torch to one intra-op thread for the process, as :meth:`Agent.load` does.
        """
        require("ray.rllib", "RLlib agents")
        import torch
        from ray.rllib.connectors.env_to_module import EnvToModulePipeline
        from ray.rllib.core import (
            COMPONENT_ENV_RUNNER,
            COMPONENT_ENV_TO_MODULE_CONNECTOR,
            COMPONENT_LEARNER,
            COMPONENT_LEARNER_GROUP,
            COMPONENT_RL_MODULE,
            DEFAULT_MODULE_ID,
        )
        from ray.rllib.core.rl_module.rl_module import RLModule

        path = Path(path)
        ckpt = path / CHECKPOINT
        if not ckpt.is_dir() or not (path / "run.json").exists():
            raise ValueError(f"agent: {path} has no {CHECKPOINT}/ and run.json (train with baselines/train_rllib.py)")
        run = json.loads((path / "run.json").read_text())
        torch.set_num_threads(1)
        module = RLModule.from_checkpoint(
            ckpt / COMPONENT_LEARNER_GROUP / COMPONENT_LEARNER / COMPONENT_RL_MODULE / DEFAULT_MODULE_ID
        )
        connectors = EnvToModulePipeline.from_checkpoint(
            ckpt / COMPONENT_ENV_RUNNER / COMPONENT_ENV_TO_MODULE_CONNECTOR
        )
        return cls(module, connectors.get_state(), run)

    @classmethod
    def from_algorithm(cls, algo: Algorithm, run: dict) -> RLlibAgent:
        """The live policy of a PPO ``algo`` trained on ``run``: its local env runner's module and observation
        filter (a snapshot of the filter's statistics: build a new agent after training further)."""
        from ray.rllib.core import COMPONENT_ENV_TO_MODULE_CONNECTOR

        state = algo.env_runner.get_state(components=COMPONENT_ENV_TO_MODULE_CONNECTOR)
        return cls(algo.get_module(), state[COMPONENT_ENV_TO_MODULE_CONNECTOR], run)

    @property
    def any_size(self) -> bool:
        """``False``: an MLP over the flattened, padded observation."""
        return False

    @property
    def slots(self) -> tuple[int, int]:
        """``(joint slots, module slots)`` of the spaces the agent was trained on."""
        return self.observation_space["mask"].shape[0], self.observation_space["morphology"].shape[0]

    def predict(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        """The deterministic action for one Dict observation, or ``(B, n)`` actions for a batch (every key with
        a leading axis of size ``B``). Keys the agent was not trained on are ignored."""
        import torch
        from ray.rllib.core.columns import Columns
        from ray.rllib.utils.spaces.space_utils import unsquash_action

        missing = [k for k in self.keys if k not in obs]
        if missing:
            raise ValueError(f"agent: observation lacks {missing} (has {sorted(obs)})")
        first = self.keys[0]
        batched = np.ndim(obs[first]) == len(self.observation_space[first].shape) + 1
        n = len(obs[first]) if batched else 1
        # gymnasium.spaces.flatten of each observation: every Box key raveled, in the Dict space's order
        x = np.concatenate([np.asarray(obs[k], np.float32).reshape(n, -1) for k in self.keys], axis=1)
        x = (x - self._mean) / self._scale  # as RLlib's MeanStdFilter: in float64, then back to float32
        if self._clip:
            x = np.clip(x, -self._clip, self._clip)
        with torch.no_grad():
            out = self.model.forward_inference({Columns.OBS: torch.from_numpy(x.astype(np.float32))})
            dist = self._dist.from_logits(out[Columns.ACTION_DIST_INPUTS]).to_deterministic()
            actions = unsquash_action(dist.sample().numpy(), self.model.action_space)
        return actions if batched else actions[0]
