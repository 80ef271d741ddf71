"""RLlib: PPO on the new API stack trains in-process, saves an agent folder that ``m2r compare --agent``
evaluates, and the loaded agent acts exactly as RLlib's own inference path with the trained module (docs/rllib.md)."""

import functools
import json
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ray.rllib")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "baselines"))
TINY = ["--num-env-runners", "0", "--hyperparams", "n_steps:500", "batch_size:250", "n_epochs:2"]  # 1000 steps/iter


@pytest.fixture(scope="module")
def ray_local():
    """A local Ray of 2 CPUs for this module's tests, started and stopped here."""
    import ray

    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def trained(ray_local, tmp_path_factory):
    """2 PPO iterations (2000 env steps) of a residual agent on Track-v0; the live algorithm and its folder."""
    import train_rllib

    argv = ["--steps", "2000", "--val-freq", "0", "--out", str(tmp_path_factory.mktemp("rllib") / "residual"), *TINY]
    algo, out = train_rllib.train(train_rllib.parse_args(argv), argv)
    yield algo, out
    algo.stop()


def observations(agent, seeds=(0, 1, 2), steps=15):
    """Track-v0 observations on a few train-split assemblies, stepping with ``agent``'s actions."""
    from m2r_gym.envs import TrackEnv

    env, out = TrackEnv(n_modules=(2, 6)), []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        for _ in range(steps):
            out.append(obs)
            obs, *_ = env.step(agent.predict(obs))
    return out


def rllib_actions(algo, obs_list) -> np.ndarray:
    """RLlib's inference path with exploration off, as the env runner runs it: the observation flattened by
    Gymnasium, the training config's env-to-module pipeline (its MeanStdFilter frozen at the live statistics),
    the live module's ``forward_inference``, the module-to-env pipeline (deterministic sample, unsquash/clip);
    one observation at a time."""
    import gymnasium as gym
    from ray.rllib.core import COMPONENT_ENV_TO_MODULE_CONNECTOR
    from ray.rllib.core.columns import Columns
    from ray.rllib.env.single_agent_episode import SingleAgentEpisode

    from m2r_gym.envs import TrackEnv
    from m2r_gym.learning.rllib import observation_connectors

    frozen = functools.partial(observation_connectors, update_stats=False)
    config = algo.config.copy(copy_frozen=False).env_runners(env_to_module_connector=frozen)
    spaces = algo.env_runner_group.get_spaces()
    to_module = config.build_env_to_module_connector(env=algo.env_runner.env, spaces=spaces)
    state = algo.env_runner.get_state(components=COMPONENT_ENV_TO_MODULE_CONNECTOR)
    to_module.set_state(state[COMPONENT_ENV_TO_MODULE_CONNECTOR])
    to_env = config.build_module_to_env_connector(env=algo.env_runner.env, spaces=spaces)
    module, (obs_space, action_space) = algo.get_module(), spaces["__env_single__"]
    dict_space = TrackEnv(n_modules=(2, 6)).observation_space
    actions = []
    for obs in obs_list:  # flattened as the training env's FlattenObservation wrapper does
        flat = gym.spaces.flatten(dict_space, obs)
        episodes, shared = [SingleAgentEpisode(observations=[flat], observation_space=obs_space,
                                               action_space=action_space)], {}  # fmt: skip
        batch = to_module(rl_module=module, batch={}, episodes=episodes, explore=False, shared_data=shared)
        batch = to_env(rl_module=module, batch=module.forward_inference(batch), episodes=episodes, explore=False,
                       shared_data=shared)  # fmt: skip
        actions.append(batch[Columns.ACTIONS_FOR_ENV][0])
    return np.array(actions)


def test_training_saves_an_agent_folder_that_m2r_compare_evaluates(trained, tmp_path):
    import yaml

    from m2r_gym.cli import main
    from m2r_gym.learning.agent import Agent
    from m2r_gym.learning.rllib import RLlibAgent

    _, out = trained
    run = json.loads((out / "run.json").read_text())
    assert run["algo"] == "rllib_ppo" and run["env"] == "m2r_gym/Track-v0" and run["mode"] == "residual"
    assert run["env_kwargs"] == {"n_modules": [2, 6], "split": "train", "controller_gains": "tuned"}
    assert run["seed"] == 0 and run["steps"] == 2000 and run["wall_time_s"] > 0 and len(run["git_commit"]) >= 7
    assert {"ray", "torch", "gymnasium", "m2r_gym"} <= set(run["versions"]) and "train_rllib" in run["command"]
    assert run["config"]["n_steps"] == 500 and run["rllib"]["training"]["train_batch_size_per_learner"] == 1000
    assert len((out / "logs" / "progress.csv").read_text().splitlines()) == 3  # header and 2 iterations

    agent = Agent.load(out)
    assert isinstance(agent, RLlibAgent) and agent.residual and agent.slots == (5, 6) and not agent.any_size
    obs = observations(agent, seeds=(0,), steps=3)
    actions = np.array([agent.predict(o) for o in obs])
    assert actions.shape == (3, 5) and np.all(np.isfinite(actions)) and np.all(np.abs(actions) <= 1)
    batch = {k: np.stack([o[k] for o in obs]) for k in obs[0]}  # a batch of observations at once
    np.testing.assert_allclose(agent.predict(batch), actions, rtol=0, atol=1e-6)

    doc = yaml.safe_load((ROOT / "configs" / "protocol.yaml").read_text())
    doc.update(module_counts=[2, 6], episode_seconds=0.5)
    doc["sets"]["test"]["assemblies_per_count"] = doc["sets"]["test"]["episodes"] = 1
    (tmp_path / "protocol.yaml").write_text(yaml.safe_dump(doc))
    res = tmp_path / "compare"
    args = ["compare", "--out", str(res), "--protocol", str(tmp_path / "protocol.yaml"), "--methods", "adaptive",
            "residual_rl", "--agent", str(out)]  # fmt: skip
    assert main(args) == 0
    meta = json.loads((res / "episodes.json").read_text())
    assert meta["agents"] == {"residual_rl": str(out)}
    errors = np.array(meta["rms_error"]["residual_rl"])
    assert errors.shape == (2, 1) and np.all(np.isfinite(errors)) and np.all(errors > 0)


def test_loaded_agent_acts_as_rllib_does_with_the_trained_module(trained):
    from m2r_gym.learning.agent import Agent

    algo, out = trained
    agent = Agent.load(out)
    obs = observations(agent)
    expected = rllib_actions(algo, obs)
    actions = np.array([agent.predict(o) for o in obs])
    assert np.abs(expected).max() > 1e-4  # trained off the zero residual: the comparison is not 0 == 0
    np.testing.assert_array_equal(actions, expected)


def test_residual_policy_starts_at_the_analytic_baseline(ray_local):
    import train_rllib

    from m2r_gym.evaluation.tasks import TRACK, run_episode
    from m2r_gym.learning.rllib import RLlibAgent

    args = train_rllib.parse_args(TINY)
    hp = train_rllib.load_hyperparams("ppo", args.env) | train_rllib.key_values(args.hyperparams, "--hyperparams")
    hp.pop("n_timesteps")
    rl = train_rllib.rllib_settings(hp)
    env_kwargs = {"n_modules": (2, 6), "split": "train", "controller_gains": "tuned"}
    algo = train_rllib.build_config(args.env, env_kwargs, rl, 0, 0).build_algo()
    run = {"mode": "residual", "env_kwargs": env_kwargs, "obs_keys": ["joint_module", "joints", "mask", "morphology",
                                                                         "task"]}  # fmt: skip
    try:
        train_rllib.init_policy(algo, rl["log_std_init"], zero_residual=False)  # pure RL: a random initial mean
        obs = observations(RLlibAgent.from_algorithm(algo, run), seeds=(3,), steps=2)
        assert np.abs(RLlibAgent.from_algorithm(algo, run).predict(obs[0])).max() > 0
        train_rllib.init_policy(algo, rl["log_std_init"], zero_residual=True)
        agent = RLlibAgent.from_algorithm(algo, run)  # the env runner's module: the weights were synced to it
        assert all(np.all(agent.predict(o) == 0) for o in obs)
        assert np.all(agent.model.pi.log_std.detach().numpy() == np.float32(-1.5))  # configs/ppo.yml's log_std_init
    finally:
        algo.stop()
    asm = __import__("m2r_gym").sample_assembly(np.random.default_rng(4), (3, 4))
    with_agent, baseline = (run_episode(TRACK, asm, 0, 0.5, (2, 6), agent=a) for a in (agent, None))
    assert with_agent.rms_error == baseline.rms_error


def test_bad_settings_and_folders_are_clear_errors(tmp_path):
    import train_rllib

    from m2r_gym.learning.agent import Agent
    from m2r_gym.learning.rllib import make_env

    with pytest.raises(ValueError, match="no RLlib mapping for \\['frame_stack'\\]"):
        train_rllib.rllib_settings({"normalize": True, "frame_stack": 4})
    with pytest.raises(ValueError, match="one size for the actor and critic"):
        train_rllib.rllib_settings({"normalize": True, "policy_kwargs": "dict(net_arch=dict(pi=[64], vf=[32]))"})
    with pytest.raises(ValueError, match="always normalise observations"):
        train_rllib.rllib_settings({"normalize": "dict(norm_obs=False)"})
    with pytest.raises(ValueError, match="env_id: expected one of"):
        make_env("m2r_gym/Nothing-v0")
    (tmp_path / "run.json").write_text(json.dumps({"algo": "rllib_ppo"}))
    with pytest.raises(ValueError, match="no checkpoint/"):
        Agent.load(tmp_path)


def test_env_creator_applies_the_training_wrappers():
    import gymnasium as gym

    from m2r_gym.envs.wrappers import LogTrackingReward
    from m2r_gym.learning.rllib import make_env

    env = make_env("m2r_gym/Track-v0", {"n_modules": (2, 3), "env_wrapper": "m2r_gym.envs.wrappers.LogTrackingReward",
                                        "normalize_reward": 0.98, "flatten_observation": True})  # fmt: skip
    assert isinstance(env, gym.wrappers.ClipReward) and isinstance(env.env, gym.wrappers.NormalizeReward)
    assert isinstance(env.env.env, gym.wrappers.FlattenObservation) and isinstance(env.env.env.env, LogTrackingReward)
    assert env.unwrapped.config.n_range == (2, 3)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (gym.spaces.flatdim(env.unwrapped.observation_space),)
    _, reward, *_ = env.step(np.zeros(env.action_space.shape, np.float32))
    assert np.isfinite(reward) and abs(reward) <= 10
