"""Learned agents as evaluation methods: an SB3 model with its observation normalisation and frame stack.

:meth:`Agent.load` is the one way to load an agent folder: by its ``run.json``'s ``algo``, an SB3 run of
``baselines/train.py`` here, or another kind through the class that :data:`LOADERS` names (an RLlib run:
:class:`m2r_gym.learning.rllib.RLlibAgent`, docs/rllib.md). Such a class builds on :class:`Agent`, and this module
imports it only to load such a run, so the dependency goes one way.

Loading an agent unpickles code: only load agent files you trust. ``m2r compare`` loads the agents shipped
in ``m2r_gym/agents/`` unless told otherwise.
"""

from __future__ import annotations

import functools
import importlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from m2r_gym.robot import schema
from m2r_gym.util.extras import require
from m2r_gym.util.resources import AGENTS, CONFIGS

DEFAULT_AGENTS = {"residual_rl": AGENTS / "track_residual_ppo", "pure_rl": AGENTS / "track_pure_ppo"}
#: Track-v0 with a hardware preset: the residual trained on that hardware over the gains tuned with it
#: (``configs/tuned_realism.yaml``, the gains of ``adaptive_realism``); no pure agent was trained there
REALISM_AGENTS = {"paper": {"residual_rl": AGENTS / "track_residual_realism_tuned_ppo"}}
MODULAR_AGENT = AGENTS / "track_residual_transformer"  #: the architecture study's shipped agent (docs/policies.md)
#: Track-v0 with events: the agent trained with payload and actuated events, scheduling the adaptive law's gains
#: (``residual="gains"``, the event features; docs/results.md, "Headroom"); slots for 2–6 modules and 2 attached
EVENTS_AGENT = AGENTS / "track_events_gains_ppo"
#: each Track-v0 condition's candidate for residual_rl, its validation gain over the baseline and whether it ships
#: (the rule: a CI above 0 on protocol v3's 60 × 2 validation episodes; ``baselines/default_agents.py`` writes it)
DEFAULT_RULE = CONFIGS / "default_agents.yaml"
ZERO_RESIDUAL = "zero_residual"  #: residual_rl's agent where none passed the rule: the baseline itself
LOCOMOTION_AGENTS = {
    "residual_rl": AGENTS / "locomotion_residual_ppo",
    "pure_rl": AGENTS / "locomotion_pure_ppo",
    "cpg_distilled": AGENTS / "locomotion_gait_distilled",
    "gait_rl": AGENTS / "locomotion_gait_rl",
}  # cpg_distilled: a GaitStudent (m2r_gym.learning.gait_student), not an SB3 agent
RLLIB_ALGO = "rllib_ppo"  #: run.json's algo of an RLlib PPO agent (baselines/train_rllib.py, m2r_gym/learning/rllib.py)
#: run.json's algo → ``"module:Class"`` of the :class:`Agent` subclass whose ``load(path)`` reads such a run,
#: imported when one is loaded; every other algo is an SB3 one (:data:`SB3_ALGOS`)
LOADERS = {RLLIB_ALGO: "m2r_gym.learning.rllib:RLlibAgent"}
#: run.json's algo of a ``baselines/train.py`` run → ``(module, class)`` of its SB3 algorithm
SB3_ALGOS = {
    "ppo": ("stable_baselines3", "PPO"),
    "recurrentppo": ("sb3_contrib", "RecurrentPPO"),
    "sac": ("stable_baselines3", "SAC"),
    "td3": ("stable_baselines3", "TD3"),
    "tqc": ("sb3_contrib", "TQC"),
    "crossq": ("sb3_contrib", "CrossQ"),
}


SUBMISSION = "agent.yaml"  #: the file beside a user's own ``model.zip`` that says what it is (:func:`agent_run`)
#: an agent file's library → its algorithms (the classes :meth:`Agent.load` may load from a ``model.zip``)
SUBMISSION_LIBRARIES = {"stable_baselines3": ("A2C", "DDPG", "DQN", "PPO", "SAC", "TD3"),
                        "sb3_contrib": ("ARS", "CrossQ", "RecurrentPPO", "TQC", "TRPO"),
                        "sbx": ("CrossQ", "DDPG", "DQN", "PPO", "SAC", "TD3", "TQC")}  # fmt: skip
#: method → what its env options must say: (a base controller under it, ``residual="gait"``)
SUBMISSION_METHODS = {"residual_rl": (True, False), "pure_rl": (False, False), "gait_rl": (True, True)}


def agent_run(folder: str | Path) -> dict[str, Any]:
    """An agent folder's run record: its ``run.json`` (``baselines/train.py``'s), or one made from its
    :data:`SUBMISSION` file, which a user writes beside the ``model.zip`` of their own SB3 or SBX script::

        library: stable_baselines3        # stable_baselines3, sb3_contrib or sbx (m2r_gym[sbx])
        algo: PPO                         # the class that saved model.zip
        method: residual_rl               # residual_rl (over the adaptive controller), pure_rl, gait_rl
        env: m2r_gym/Track-v0             # the env id it was trained on
        env_kwargs: {}                    # the gymnasium.make options it was trained with
        frame_stack: 0                    # optional: VecFrameStack's n_stack, if it used one
        vecnormalize: vecnormalize.pkl    # optional: a VecNormalize saved with .save(), beside model.zip

    A wrong or missing field is a one-line error naming it."""
    folder = Path(folder)
    if (folder / "run.json").exists():
        return json.loads((folder / "run.json").read_text())
    path = folder / SUBMISSION
    if not path.exists():
        raise ValueError(f"agent: {folder} has neither run.json (baselines/train.py) nor {SUBMISSION} (your own "
                         "model.zip's: docs/benchmark.md, 'Submitting an agent')")  # fmt: skip
    where = str(path)
    d = schema.check_keys(schema.load_file(path, ValueError, "yaml"), {"library", "algo", "method", "env"},
                          {"env_kwargs", "frame_stack", "vecnormalize"}, where, ValueError)  # fmt: skip
    library, algo, method = d["library"], d["algo"], d["method"]
    if library not in SUBMISSION_LIBRARIES:
        raise ValueError(f"{where}: library: expected one of {tuple(SUBMISSION_LIBRARIES)}, got {library!r}")
    if algo not in SUBMISSION_LIBRARIES[library]:
        raise ValueError(f"{where}: algo: expected one of {SUBMISSION_LIBRARIES[library]} for {library}, got {algo!r}")
    if method not in SUBMISSION_METHODS:
        raise ValueError(f"{where}: method: expected one of {tuple(SUBMISSION_METHODS)}, got {method!r}")
    kwargs = dict(d.get("env_kwargs") or {})
    residual = kwargs.get("base_controller", "adaptive") is not None
    if (residual, kwargs.get("residual") == "gait") != SUBMISSION_METHODS[method]:
        raise ValueError(
            f"{where}: method {method} does not match env_kwargs {kwargs} (residual_rl: a base "
            "controller, the default; pure_rl: base_controller: null; gait_rl: residual: gait)"
        )
    if not (folder / "model.zip").exists():
        raise ValueError(f"agent: {folder} has {SUBMISSION} but no model.zip")
    norm = d.get("vecnormalize")
    if norm is not None and not (folder / str(norm)).exists():
        raise ValueError(f"{where}: vecnormalize: no file {folder / str(norm)}")
    return {
        "env": d["env"],
        "algo": f"{library}:{algo}",
        "mode": "residual" if residual else "pure",
        "env_kwargs": kwargs,
        "config": {"frame_stack": int(d.get("frame_stack") or 0)},
        "vecnormalize": norm,
        "submitted": True,
    }


class Agent:
    """A trained SB3 agent with its observation normalisation and frame stack, acting on single observations.

    ``Agent.load(path)`` reads a run saved by ``baselines/train.py``; the constructor wraps a model in
    memory (``baselines/train.py`` validates its checkpoints this way, with the live normalisation).
    """

    def __init__(self, model, run: dict, norm=None) -> None:
        self.model, self.run, self.norm = model, run, norm
        self.keys = _keys(model.observation_space)
        self.stack = None
        n_stack = run["config"].get("frame_stack")
        if n_stack:  # the model saw the last n_stack (normalised) observations, as VecFrameStack gave them
            from stable_baselines3.common.vec_env.stacked_observations import StackedObservations

            space = norm.observation_space if norm is not None else spaces_env(run, self.keys).observation_space
            self.stack = StackedObservations(1, int(n_stack), space)
        self.reset()

    @classmethod
    def load(cls, path: str | Path) -> Agent:
        """The agent saved in run folder ``path``: an SB3 run (``model.zip``, ``run.json``,
        ``vecnormalize.pkl``), a user's own SB3 or SBX ``model.zip`` beside its :data:`SUBMISSION` file
        (:func:`agent_run`), or one whose ``run.json``'s algo is in :data:`LOADERS` (``"rllib_ppo"``: a
        :class:`~m2r_gym.learning.rllib.RLlibAgent`), loaded by that class.

        Sets torch to one intra-op thread for the process (the fastest for these small policies).
        """
        path = Path(path)
        if not path.is_dir():
            raise ValueError(f"agent: {path} is not a folder")
        run = agent_run(path)
        if run.get("algo") in LOADERS:
            module, _, name = LOADERS[run["algo"]].partition(":")
            return getattr(importlib.import_module(module), name).load(path)
        if not (path / "model.zip").exists():
            raise ValueError(f"agent: {path} has no model.zip (train one with baselines/train.py)")
        if run.get("submitted"):
            module, _, name = run["algo"].partition(":")
        elif run.get("algo") in SB3_ALGOS:
            module, name = SB3_ALGOS[run["algo"]]
        else:
            raise ValueError(f"agent: {path}'s run.json has algo {run.get('algo')!r}; expected one of "
                             f"{(*SB3_ALGOS, *LOADERS)}")  # fmt: skip
        algo = getattr(require(module, "agent"), name)
        torch = require("torch", "agent")
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

        # small networks, one observation at a time: intra-op threads only add synchronisation, which on a
        # loaded 2-core machine dominates each prediction; train.py does the same
        torch.set_num_threads(1)
        # an agent only acts: an off-policy run's replay buffer (buffer_size observations, hundreds of MB,
        # allocated empty at load) is left out, so the agent stays small enough to send to Ray workers
        model = algo.load(path / "model.zip", device="cpu", custom_objects={"buffer_size": 1})
        norm = None
        norm_file = run.get("vecnormalize", "vecnormalize.pkl")  # a submitted agent's: its file's, or none
        if norm_file and (path / norm_file).exists():
            env = spaces_env(run, _keys(model.observation_space))
            norm = VecNormalize.load(str(path / norm_file), DummyVecEnv([lambda: env]))
            norm.training = False
        return cls(model, run, norm)

    def reset(self) -> None:
        """Call at the start of every episode (clears the frame stack and a recurrent policy's state)."""
        self._first, self._state = True, None

    @property
    def residual(self) -> bool:
        return self.run["mode"] == "residual"

    def env_options(self) -> dict[str, Any]:
        """The env options the agent's actions were trained with (its run's ``env_kwargs`` of the options
        marked ``"action"``, :meth:`~m2r_gym.envs.config.EnvConfig.space_options`), for evaluating it in the
        same action space."""
        from m2r_gym.envs import EnvConfig

        kwargs = env_kwargs_of_run(self.run["env_kwargs"])
        return {k: kwargs[k] for k in EnvConfig.space_options("action") if k in kwargs}

    @property
    def any_size(self) -> bool:
        """Whether the policy acts on any number of joint and module slots (a morphology-aware policy)."""
        return bool(getattr(self.model.policy, "any_size", False))

    @property
    def slots(self) -> tuple[int, int]:
        """``(joint slots, module slots)`` of the spaces the agent was trained on."""
        space = self.norm.observation_space if self.norm is not None else self.model.observation_space
        if self.keys is None:  # a flat observation: the slots of the Dict one it flattens
            space = spaces_env({**self.run, "env_kwargs": {**self.run["env_kwargs"], "obs_mode": "dict"}})
            space = space.observation_space
        return space["mask"].shape[0], space["morphology"].shape[0]

    def predict(self, obs):
        if self.keys is not None and isinstance(obs, dict):  # keys added to the envs since it was trained
            obs = {k: obs[k] for k in self.keys}
        if self.norm is not None:
            obs = self.norm.normalize_obs(obs)
        if self.stack is not None:
            batch = {k: v[None] for k, v in obs.items()}
            if self._first:
                obs = self.stack.reset(batch)
            else:
                obs, _ = self.stack.update(batch, np.zeros(1, bool), [{}])
            obs = {k: v[0] for k, v in obs.items()}
        action, self._state = self.model.predict(obs, state=self._state, episode_start=np.array([self._first]),
                                                 deterministic=True)  # fmt: skip
        self._first = False
        return action


@functools.lru_cache(maxsize=4)
def _student(folder: str):
    """The gait student saved in ``folder`` (or a shipped one's name), loaded once per process."""
    require("torch", "gait_student")
    from m2r_gym.learning.gait_student import GaitStudent

    return GaitStudent.load(folder)


def env_kwargs_of_run(stored: Mapping[str, Any]) -> dict[str, Any]:
    """A run's stored env options (run.json's or a zoo file's ``env_kwargs``, ``baselines/train.py
    --env-kwargs``) as an env takes them: a ``gait_student`` (a student's folder, or a shipped one's name such
    as ``"locomotion_gait_distilled"``, which Locomotion-v0 took before it took any gait source) becomes
    ``gait=GaitStudent.load(it)``, loaded once per process."""
    kwargs = dict(stored)
    folder = kwargs.pop("gait_student", None)
    if folder is not None:
        if kwargs.get("gait") is not None:
            raise ValueError("gait_student: the gait comes from the student; give gait or gait_student, not both")
        kwargs["gait"] = _student(str(folder))
    return kwargs


def _keys(space) -> tuple[str, ...] | None:
    """The keys of a Dict observation space (``None`` for a flat one): what a model reads."""
    return tuple(space.spaces) if hasattr(space, "spaces") else None


def spaces_env(run: dict, keys: tuple[str, ...] | None = None):
    """An env of the agent's env id with the observation space of the agent of ``run`` (single frame), with
    only the observation ``keys`` the agent reads (all by default)."""
    import gymnasium as gym

    from m2r_gym.envs import EnvConfig  # (registers the environments)

    kwargs = {k: run["env_kwargs"][k] for k in EnvConfig.space_options("observation") if k in run["env_kwargs"]}
    kwargs["n_modules"] = tuple(kwargs.get("n_modules", (2, 6)))
    env = gym.make(run.get("env", "m2r_gym/Track-v0"), split=None, **kwargs)
    return gym.wrappers.FilterObservation(env, list(keys)) if keys is not None else env.unwrapped


def condition_name(realism: str | None = None, reconfigure_prob: float = 0.0) -> str:
    """The Track-v0 condition of :data:`DEFAULT_RULE` (``track``, ``track_realism``, ``track_events``,
    ``track_realism_events``) that a hardware preset and an event rate make."""
    return "track" + ("_realism" if realism else "") + ("_events" if reconfigure_prob > 0 else "")


def default_rule(condition: str) -> dict[str, Any]:
    """The default-agent rule's record for a Track-v0 condition (:data:`DEFAULT_RULE`): the candidate agent, its
    baseline, the validation gain with its CI and whether it ships; ``{}`` for a condition it does not list."""
    doc = schema.load_file(DEFAULT_RULE, ValueError, "yaml")
    return dict(doc["conditions"].get(condition, {}))


def zero_residual_reason(condition: str) -> str:
    """Why ``residual_rl`` is the zero residual in ``condition``, in one sentence (``m2r compare`` prints it)."""
    rule = default_rule(condition)
    if not rule:
        why = "no candidate agent was validated for it"
    else:
        low, high = rule["ci"]
        why = (f"{rule['agent']}'s validation gain over {rule['baseline']} is {rule['gain']:+.1%} (95 % CI "
               f"{low:+.1%} … {high:+.1%}), not above 0")  # fmt: skip
    return (f"the zero residual, the baseline itself: no learned agent passed the default rule in the {condition} "
            f"condition ({why}; configs/default_agents.yaml)")  # fmt: skip


def shipped_agents(realism: str | None = None, reconfigure_prob: float = 0.0) -> dict[str, Path | str]:
    """Track-v0's shipped agent of each learned method for a condition: those of :data:`DEFAULT_AGENTS`, with
    the ones trained on the hardware of ``realism`` (:data:`REALISM_AGENTS`) in their place, and with events
    (``reconfigure_prob > 0``) the agent trained with payload and actuated events, :data:`EVENTS_AGENT` (for
    assemblies beyond its slots: :data:`MODULAR_AGENT`, of any size). ``residual_rl``'s is :data:`ZERO_RESIDUAL`
    (the condition's baseline itself) unless the candidate passed the default rule on validation
    (:func:`default_rule`: a gain over the baseline whose CI is above 0)."""
    agents: dict[str, Path | str] = {**DEFAULT_AGENTS, **REALISM_AGENTS.get(realism, {})}
    if reconfigure_prob > 0 and realism is None:
        agents["residual_rl"] = EVENTS_AGENT
    if not default_rule(condition_name(realism, reconfigure_prob)).get("ships", False):
        agents["residual_rl"] = ZERO_RESIDUAL
    return agents


class ZeroResidual:
    """``residual_rl``'s agent where no trained one passed the default rule: a torque residual of zeros over the
    adaptive law with ``gains`` (the condition's baseline's), so its episodes are the baseline's own."""

    residual = True
    any_size = True

    def __init__(self, gains: str = "tuned") -> None:
        self.run = {"env": "m2r_gym/Track-v0", "algo": ZERO_RESIDUAL, "mode": "residual",
                    "env_kwargs": {"controller_gains": gains}, "config": {}}  # fmt: skip

    def reset(self) -> None:
        """Nothing to reset."""

    def env_options(self) -> dict[str, Any]:
        """No action options: the env's default torque residual."""
        return {}

    def predict(self, obs) -> np.ndarray:
        """Zeros, one per joint slot (the ``mask`` of the Dict observation)."""
        return np.zeros(np.shape(obs["mask"]), np.float32)
