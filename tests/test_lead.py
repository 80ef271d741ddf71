"""The adaptive law's reference lead (AdaptiveGains.lead): the law tracks q_d(t + lead) while the task's error stays
on q_d(t); tuned with the hardware on (m2r tune --realism), refused where a task's references cannot be led."""

import dataclasses

import numpy as np
import pytest

from m2r_gym.control import AdaptiveGains, controller_config
from m2r_gym.envs import LocomotionEnv, TrackEnv
from m2r_gym.search.tune import LEAD_SPACE, SPACES, search_space


def with_lead(lead: float):
    config = controller_config("tuned")
    return dataclasses.replace(config, adaptive=dataclasses.replace(config.adaptive, lead=lead))


def test_a_led_law_tracks_the_reference_one_lead_ahead():
    """On the ideal plant the law tracks to µrad; with a lead of one agent step (20 ms) the joints follow the task's
    reference one step ahead: the error the observation shows at step k, q_d(t_k) − q(t_k), is
    q_d(t_k) − q_d(t_{k+1}), read off the next observation's reference."""
    step = TrackEnv().dt  # [s] one agent step
    env = TrackEnv(n_modules=(3, 3), controller_gains=with_lead(step), episode_seconds=2.0)
    obs, _ = env.reset(seed=4)
    n = env.n_dof
    rows = [obs["joints"][:n]]
    for _ in range(99):
        rows.append(env.step(np.zeros(env.action_space.shape))[0]["joints"][:n])
    q_d, error = np.array([r[:, 2] for r in rows]), np.array([r[:, 4] for r in rows])
    ahead = q_d[:-1] - q_d[1:]  # q_d(t_k) − q_d(t_{k+1})
    assert np.sqrt(np.mean(ahead[10:] ** 2)) > 1e-3  # the reference moves: the lead is visible
    assert np.abs(error[10:-1] - ahead[10:]).max() < 0.05 * np.abs(ahead[10:]).max()
    plain = TrackEnv(n_modules=(3, 3), episode_seconds=2.0)
    plain.reset(seed=4)
    for _ in range(99):
        last = plain.step(np.zeros(plain.action_space.shape))[0]["joints"][:n, 4]
    assert np.abs(last).max() < 0.05 * np.abs(ahead[10:]).max()  # without the lead: on the reference itself


def test_the_lead_is_checked_and_refused_where_references_cannot_be_led():
    with pytest.raises(ValueError, match=r"lead: expected a time in \[0, 0.1\] s"):
        dataclasses.replace(controller_config("tuned").adaptive, lead=-0.001)
    with pytest.raises(ValueError, match="references cannot be led"):
        LocomotionEnv(controller_gains=with_lead(0.002))
    assert AdaptiveGains.__dataclass_fields__["lead"].default == 0.0  # gain files without it: no lead


def test_the_lead_is_tuned_only_with_the_hardware_on():
    assert search_space("adaptive") == SPACES["adaptive"]
    assert search_space("adaptive", "paper") == {**SPACES["adaptive"], **LEAD_SPACE}
    assert search_space("pd", "paper") == SPACES["pd"]
