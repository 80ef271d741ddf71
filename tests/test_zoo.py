"""Shipped agents in RL Baselines3 Zoo's layout (baselines/export_zoo.py, docs/zoo.md): rl_zoo3.enjoy runs them."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest

import m2r_gym  # noqa: F401
from m2r_gym.envs.wrappers import LogTrackingReward
from m2r_gym.learning.agent import AGENTS, Agent

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "baselines"))

import export_zoo  # noqa: E402


def own_episode_return(name: str) -> tuple[float, int]:
    """The first episode (seed 0) of the shipped agent ``name`` in its training env, as m2r_gym runs it:
    the sum of LogTrackingReward's rewards and the episode's length."""
    agent = Agent.load(AGENTS / name)
    env = LogTrackingReward(gym.make("m2r_gym/Track-v0", **agent.run["env_kwargs"]))
    obs, _ = env.reset(seed=0)
    total, steps, done = 0.0, 0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(agent.predict(obs))
        total, steps, done = total + reward, steps + 1, terminated or truncated
    return total, steps


def test_enjoy_runs_an_exported_shipped_agent(tmp_path):
    """The exported agent (symlinks to m2r_gym/agents/track_pure_ppo) loads in rl_zoo3.enjoy and plays one
    episode whose printed return is the one m2r_gym's own loader gets: the same model, normalisation, env
    options, wrapper and seed."""
    export_zoo.main([str(AGENTS / "track_pure_ppo"), "--out", str(tmp_path)])
    folder = tmp_path / "track_pure_ppo"
    model = folder / "ppo" / "m2r_gym-Track-v0_1" / "m2r_gym-Track-v0.zip"
    assert model.resolve() == AGENTS / "track_pure_ppo" / "model.zip"
    total, steps = own_episode_return("track_pure_ppo")
    cmd = [sys.executable, "-m", "rl_zoo3.enjoy", "--algo", "ppo", "--env", "m2r_gym/Track-v0",
           "--gym-packages", "m2r_gym", "-f", str(folder), "-n", str(steps), "--no-render"]  # fmt: skip
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env={**os.environ, "MUJOCO_GL": "egl"})
    assert out.returncode == 0, out.stderr[-3000:]
    assert f"Loading {model}" in out.stdout
    assert f"Episode Length {steps}\n1 Episodes" in out.stdout
    printed = float(re.search(r"Episode Reward: (\S+)", out.stdout).group(1))
    assert printed == pytest.approx(total, abs=0.006)


def test_export_copies_and_refuses_other_folders(tmp_path):
    agent = AGENTS / "track_residual_ppo"
    exp = export_zoo.export(agent, tmp_path / "zoo", copy=True)
    copies = {"model.zip": exp / "m2r_gym-Track-v0.zip", "vecnormalize.pkl": exp / "m2r_gym-Track-v0/vecnormalize.pkl"}
    for own, copied in copies.items():
        assert not copied.is_symlink() and copied.read_bytes() == (agent / own).read_bytes()
    with pytest.raises(ValueError, match="has no model.zip and run.json"):
        export_zoo.export(tmp_path, tmp_path / "zoo")
    (tmp_path / "model.zip").write_bytes(b"")
    (tmp_path / "run.json").write_text(json.dumps({"algo": "rllib_ppo"}))
    with pytest.raises(ValueError, match="'rllib_ppo' is not an SB3 one"):
        export_zoo.export(tmp_path, tmp_path / "zoo")
