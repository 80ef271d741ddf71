"""Train an agent with your own SB3 script and submit it to the benchmark card (docs/benchmark.md).

python baselines/submit_agent.py out/my_agent 100000
m2r benchmark --agent-set out/my_agent --out out/mine
"""

import sys
from pathlib import Path

import gymnasium as gym
import yaml
from stable_baselines3 import PPO

import m2r_gym  # noqa: F401  (registers the environments)

out, steps = Path(sys.argv[1]), int(sys.argv[2]) if len(sys.argv) > 2 else 100_000
env_kwargs = {"episode_seconds": 10.0}  # any gymnasium.make options; the default is a residual over the adaptive law
env = gym.make("m2r_gym/Track-v0", **env_kwargs)
model = PPO("MultiInputPolicy", env, n_steps=min(2048, steps), batch_size=32, seed=0, device="cpu")
model.learn(steps)
out.mkdir(parents=True, exist_ok=True)
model.save(out / "model.zip")
about = {"library": "stable_baselines3", "algo": "PPO", "method": "residual_rl", "env": "m2r_gym/Track-v0",
         "env_kwargs": env_kwargs}  # fmt: skip
(out / "agent.yaml").write_text(yaml.safe_dump(about))
