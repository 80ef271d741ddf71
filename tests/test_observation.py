"""The observation layout (``m2r_gym.envs.observation``): an env's space and observations are the layout's,
and an assembly's observation at rest, built without an env, is exactly the one an env returns at reset."""

from __future__ import annotations

import numpy as np
import pytest

from m2r_gym.envs import LocomotionEnv, TrackEnv
from m2r_gym.envs.observation import FREE_BASE_FEATURES, JOINT_FEATURES, observation_space, rest_observation
from m2r_gym.robot.sampling import sample_assembly

SLOTS = 8


def random_assemblies(count: int, seed: int) -> list:
    rng = np.random.default_rng(seed)
    return [sample_assembly(rng, (3, SLOTS), branching=True) for _ in range(count)]


@pytest.mark.parametrize("obs_mode", ["dict", "flat"])
def test_the_rest_observation_is_the_one_an_env_returns_at_rest(obs_mode):
    """Nominal masses, no payload: for random assemblies the env's first observation equals the one built
    without an env, bit for bit, whatever the episode's other draws (friction, disturbance)."""
    for k, asm in enumerate(random_assemblies(5, seed=11)):
        env = LocomotionEnv(assembly=asm, split=None, max_dof=SLOTS, max_modules=SLOTS, payload_range=(0.0, 0.0),
                            mass_spread=0.0, obs_mode=obs_mode)  # fmt: skip
        obs, _ = env.reset(seed=k)
        rest = rest_observation(asm, SLOTS, SLOTS, "free", LocomotionEnv.task_dim, obs_mode=obs_mode)
        if obs_mode == "flat":
            assert rest.dtype == obs.dtype and np.array_equal(rest, obs)
            continue
        assert list(rest) == list(obs)
        for key in obs:
            assert rest[key].dtype == obs[key].dtype and np.array_equal(rest[key], obs[key]), key
        # at rest, independently: no joint moves or is driven, gravity points down a unit vector, the base
        # module's centre sits above the floor, the task has not started
        n = env.n_dof
        assert not rest["joints"].any() and rest["mask"].sum() == n
        assert np.linalg.norm(rest["base"][:3]) == pytest.approx(1.0) and not rest["base"][3:9].any()
        assert rest["base"][9] > 0 and not rest["task"].any()


def test_a_fixed_base_rest_observation_has_no_base_key():
    (asm,) = random_assemblies(1, seed=3)
    rest = rest_observation(asm, SLOTS, SLOTS, "fixed", task_dim=2)
    assert list(rest) == ["joints", "mask", "joint_module", "morphology", "task"]
    assert rest["task"].shape == (2,) and not rest["joints"].any()


def test_an_envs_observation_space_is_the_layouts():
    for env, base_dim in ((LocomotionEnv(split=None, max_dof=SLOTS, max_modules=SLOTS), FREE_BASE_FEATURES),
                          (TrackEnv(split=None, max_dof=SLOTS, max_modules=SLOTS), 0)):  # fmt: skip
        space = observation_space(SLOTS, SLOTS, base_dim, env.task_dim, "dict")
        assert env.observation_space == space
        assert space["joints"].shape == (SLOTS, JOINT_FEATURES)
        obs, _ = env.reset(seed=0)
        assert space.contains(obs)
    flat = TrackEnv(split=None, max_dof=SLOTS, max_modules=SLOTS, obs_mode="flat")
    assert flat.observation_space == observation_space(SLOTS, SLOTS, 0, flat.task_dim, "flat")
