"""Gymnasium registration: every id's max_episode_steps is the episode its env truncates itself at, a longer
episode than the TimeLimit is refused, the variants' options, the vector entry points, option checks."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import registry

import m2r_gym
from m2r_gym.envs import ENV_IDS, TASKS, VARIANTS, TrackConfig, TrackEnv, check_time_limit

gym.register_envs(m2r_gym)
ALL_IDS = (*ENV_IDS, *VARIANTS)
SMALL = {"n_modules": 2, "split": None}


def steps_to_truncation(env: gym.Env, limit: int = 10_000) -> int:
    env.reset(seed=0)
    for k in range(1, limit + 1):
        _, _, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape))
        assert not terminated
        if truncated:
            return k
    raise AssertionError(f"no truncation in {limit} steps")


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_every_id_is_registered_with_the_episode_length_of_its_default_options(env_id):
    env = gym.make(env_id)
    steps = env.unwrapped.config.episode_steps
    assert gym.spec(env_id).max_episode_steps == env.spec.max_episode_steps == steps
    assert steps == (200 if env_id == "m2r_gym/Reach-v0" else 500)


@pytest.mark.parametrize(("seconds", "steps"), [(0.2, 10), (0.25, 13), (0.001, 1)])
def test_episode_steps_is_the_step_the_env_truncates_at(seconds, steps):
    env = TrackEnv(episode_seconds=seconds, **SMALL)
    assert env.config.episode_steps == steps == steps_to_truncation(env)


def test_a_shorter_episode_through_gym_make_ends_by_the_env_itself():
    env = gym.make("m2r_gym/Track-v0", episode_seconds=0.2, **SMALL)  # the TimeLimit's 500 steps: an upper bound
    assert steps_to_truncation(env) == 10


def test_an_id_registered_with_its_episode_ends_on_the_env_and_the_time_limit_together():
    gym.register("test/TrackShort-v0", "m2r_gym.envs.track:TrackEnv", kwargs={"episode_seconds": 0.2, **SMALL},
                 max_episode_steps=10)  # fmt: skip
    try:
        env = gym.make("test/TrackShort-v0")
        assert steps_to_truncation(env) == 10 and env.unwrapped.t == pytest.approx(0.2)
    finally:
        del registry["test/TrackShort-v0"]


@pytest.mark.parametrize("kwargs", [{"episode_seconds": 20.0}, {"control_hz": 100}])
def test_a_longer_episode_than_the_time_limit_is_refused_at_reset(kwargs):
    """gym.make would cut these 1000-step episodes at the registered 500 steps (needs M2rEnv.reset's check)."""
    env = gym.make("m2r_gym/Track-v0", **kwargs, **SMALL)
    with pytest.raises(ValueError, match=r"^episode_seconds: .* 1000 agent steps, more than the 500 of "
                       r"m2r_gym/Track-v0's registered max_episode_steps.*register an id"):  # fmt: skip
        env.reset(seed=0)


def test_check_time_limit():
    spec, long = gym.spec("m2r_gym/Track-v0"), TrackConfig(episode_seconds=20.0)
    check_time_limit(TrackConfig(episode_seconds=2.0), spec)  # shorter: the env ends it first
    check_time_limit(long)  # no spec: an env built from its class has no TimeLimit
    check_time_limit(long, max_episode_steps=1000)
    with pytest.raises(ValueError, match="registered max_episode_steps"):
        check_time_limit(long, spec)
    with pytest.raises(ValueError, match=r"more than max_episode_steps=999; pass max_episode_steps=1000$"):
        check_time_limit(long, spec, max_episode_steps=999)  # a known limit wins over the registered one
    with pytest.raises(ValueError, match="inf agent steps"):
        check_time_limit(TrackConfig(episode_seconds=float("inf")), spec)


def test_the_variants_options():
    pure = gym.make("m2r_gym/TrackPureRL-v0").unwrapped
    assert pure.controller is None and pure.config.action_scale == 1.0
    fixed = gym.make("m2r_gym/TrackFixedSize-v0").unwrapped
    for seed in range(3):
        obs, _ = fixed.reset(seed=seed)
        assert fixed.sim.assembly.n_modules == 4 and obs["mask"].tolist() == [1.0] * 3  # no padded joint slot


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_every_id_has_its_vector_entry_point(env_id):
    """make_vec passes the registered max_episode_steps to the vector env (needs M2rVectorEnv to take it)."""
    task, kwargs = VARIANTS.get(env_id, (env_id, {}))
    venv = gym.make_vec(env_id, 2, vectorization_mode="vector_entry_point", num_threads=1)
    assert type(venv) is TASKS[task][1]
    assert all(getattr(venv.config, k) == v for k, v in kwargs.items())
    venv.reset(seed=0)
    venv.close()


def test_a_vector_env_takes_a_longer_episode_with_its_max_episode_steps():
    kw = {"vectorization_mode": "vector_entry_point", "num_threads": 1, "episode_seconds": 20.0, **SMALL}
    gym.make_vec("m2r_gym/Track-v0", 2, max_episode_steps=1000, **kw).close()
    with pytest.raises(ValueError, match="more than max_episode_steps=500; pass max_episode_steps=1000$"):
        gym.make_vec("m2r_gym/Track-v0", 2, **kw)


@pytest.mark.parametrize("n_modules", [3.5, (2.5, 4), 3.0, (2, 4.0), "4", True])
def test_a_non_integer_n_modules_is_refused_not_truncated(n_modules):
    with pytest.raises(ValueError, match=r"^n_modules: expected an integer or a range"):
        gym.make("m2r_gym/Track-v0", n_modules=n_modules)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_misspelled_option_names_the_valid_ones(env_id):
    with pytest.raises(ValueError, match=r"^unknown option\(s\) n_module; valid options: .*\bn_modules\b"):
        gym.make(env_id, n_module=3)
