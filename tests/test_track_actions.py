"""Track-v0's actions that reach the 1 kHz loop (residual="reference", residual="gains") and its event features."""

import dataclasses

import numpy as np
import pytest

from m2r_gym.envs import TrackEnv

EVENTS = {"n_modules": (3, 4), "split": None, "reconfigure_prob": 0.05, "reconfigure_kinds": ("payload", "actuated")}


def run(env, action, steps, seed=1):
    env.reset(seed=seed)
    return [env.step(action) for _ in range(steps)]


@pytest.mark.parametrize("residual", ["reference", "gains"])
def test_the_zero_action_is_the_base_controller_bit_for_bit(residual):
    base, env = TrackEnv(**EVENTS), TrackEnv(**EVENTS, residual=residual)
    assert env.action_space.shape == (base.max_dof * {"reference": 2, "gains": 4}[residual],)
    a, b = run(base, np.zeros(base.action_space.shape), 200), run(env, np.zeros(env.action_space.shape), 200)
    assert sum(bool(x[4]["reconfigured"]) for x in a) > 2  # through events, joints that come and go
    for x, y in zip(a, b, strict=True):
        assert x[1] == y[1] and np.array_equal(x[0]["joints"], y[0]["joints"])


def test_a_reference_shift_is_an_error_against_the_tasks_reference():
    """The law tracks the shifted reference, so the task's error is the shift (not the tiny error against the
    shifted reference), and the observation's q_d stays the task's."""
    env = TrackEnv(n_modules=3, split=None, residual="reference")
    slots = env.max_dof
    action = np.zeros(env.action_space.shape)
    action[:slots] = 1.0
    steps = run(env, action, 100)
    n = env.n_dof
    late = [s[4]["rms_error"] for s in steps[50:]]
    assert np.mean(late) == pytest.approx(env.config.reference_scale, rel=0.05)
    base = run(TrackEnv(n_modules=3, split=None), np.zeros(slots), 100)
    for x, y in zip(steps, base, strict=True):  # the same task reference in the observation
        np.testing.assert_array_equal(x[0]["joints"][:n, 2], y[0]["joints"][:n, 2])


def test_a_reference_lead_is_the_reference_velocity_times_the_lead():
    """A constant lead L: the law tracks q_d(t + L), so the task's error is q_d(t) − q_d(t + L) ≈ −q̇_d L."""
    env = TrackEnv(n_modules=3, split=None, residual="reference")
    action = np.zeros(env.action_space.shape)
    action[env.max_dof :] = 1.0
    steps = run(env, action, 300)
    n, lead = env.n_dof, env.config.lead_scale
    speed = np.sqrt(np.mean([np.mean(s[0]["joints"][:n, 3] ** 2) for s in steps[50:]]))  # rms of q̇_d
    error = np.sqrt(np.mean([s[4]["mse_error"] for s in steps[50:]]))
    assert error == pytest.approx(speed * lead, rel=0.1)


def test_gain_multipliers_are_the_gains_they_scale():
    """Every multiplier at 2 (the action +1, one octave) is the adaptive law with Λ, K_D, W, Γ doubled, bit for bit."""
    from m2r_gym.control import controller_config

    tuned = controller_config("tuned")
    g = tuned.adaptive
    doubled = dataclasses.replace(tuned, adaptive=dataclasses.replace(g, lam=2 * g.lam, kd=2 * g.kd, w=2 * g.w,
                                                                      gamma=2 * g.gamma))  # fmt: skip
    env = TrackEnv(**EVENTS, residual="gains")
    ref = TrackEnv(**EVENTS, controller_gains=doubled)
    a, b = run(env, np.ones(env.action_space.shape), 150), run(ref, np.zeros(ref.action_space.shape), 150)
    for x, y in zip(a, b, strict=True):
        assert x[4]["mse_error"] == y[4]["mse_error"]
    assert a[-1][4]["mse_error"] != run(TrackEnv(**EVENTS), np.zeros(ref.action_space.shape), 150)[-1][4]["mse_error"]
    np.testing.assert_array_equal(env.controller.joint_gain_scales, 2.0)


def test_event_features_say_when_an_event_happened_and_what_it_did():
    env = TrackEnv(**EVENTS, event_features=True)
    obs, _ = env.reset(seed=1)
    assert obs["task"].shape == (5,) and obs["task"][3] == 0.0 and obs["task"][4] == 0.0
    zero, seen = np.zeros(env.action_space.shape), set()
    for _ in range(300):
        obs, _, _, _, info = env.step(zero)
        if info["reconfigured"]:
            sign = 1.0 if info["reconfigured"].startswith("attached") else -1.0
            assert obs["task"][3] == 1.0 and obs["task"][4] == sign
            seen.add(sign)
            obs, _, _, _, info = env.step(zero)
            if not info["reconfigured"]:
                assert obs["task"][3] == pytest.approx(np.exp(-env.dt / 0.2), rel=1e-6)
    assert seen == {1.0, -1.0}


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"residual": "torques"}, "residual: expected one of"),
    ({"residual": "gains", "base_controller": "pd"}, "residual='gains': schedules the adaptive law's gains"),
    ({"residual": "reference", "base_controller": None}, "needs a base controller"),
    ({"residual": "reference", "lead_scale": 0.5}, "lead_scale: expected a time in"),
    ({"residual": "reference", "reference_scale": 0.0}, "reference_scale: expected an angle in"),
    ({"residual": "gains", "gain_octaves": 9.0}, "gain_octaves: expected octaves in"),
    ({"event_features": 1}, "event_features: expected True or False"),
])  # fmt: skip
def test_bad_options_name_the_argument(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TrackEnv(**kwargs)


def test_an_agent_with_event_features_gets_its_observation_space_back():
    """``Agent.load`` rebuilds the training env's spaces from run.json: the event features and the slots that
    actuated events need are part of them."""
    from m2r_gym.learning.agent import spaces_env

    run = {"env": "m2r_gym/Track-v0", "env_kwargs": {"n_modules": [2, 6], "event_features": True,
           "reconfigure_prob": 0.02, "reconfigure_kinds": ["payload", "actuated"], "residual": "gains"}}  # fmt: skip
    env = spaces_env(run)
    made = TrackEnv(n_modules=(2, 6), event_features=True, reconfigure_prob=0.02,
                    reconfigure_kinds=("payload", "actuated"))  # fmt: skip
    assert env.observation_space == made.observation_space and env.observation_space["task"].shape == (5,)
