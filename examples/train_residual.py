"""Train a residual PPO agent on Track-v0 with Stable-Baselines3 and save it as a run folder.

    python examples/train_residual.py --steps 2048 --out runs/example_residual
    python examples/evaluate_agent.py --agent runs/example_residual

The agent adds a small torque to the tuned adaptive controller's (docs/envs.md). The run folder holds what
``m2r compare --agent DIR`` loads: ``model.zip``, ``vecnormalize.pkl`` and ``run.json``. This is the
short form of ``baselines/train.py`` (hyperparameters from ``configs/ppo.yml``, validation on the
protocol's validation set, the best checkpoint kept; docs/results.md), which trains the shipped agents.
"""

import argparse
import json
from pathlib import Path

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize

import m2r_gym  # noqa: F401  (registers the envs)
from m2r_gym.envs.wrappers import LogTrackingReward
from m2r_gym.learning.sb3 import SB3VecEnv

ENV = "m2r_gym/Track-v0"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=2048, help="env steps in all (the shipped agents: 300 000)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("runs/example_residual"), help="run folder")
    args = ap.parse_args()
    torch.set_num_threads(1)  # small networks: more threads only fight the simulation for the cores

    # Train-split assemblies only (m2r compare evaluates on the test split), residual over the tuned gains.
    env_kwargs = {"n_modules": (2, 6), "split": "train", "base_controller": "adaptive", "controller_gains": "tuned"}
    # Two envs stepped in threads; the agent learns on −log10 of the squared tracking error (configs/ppo.yml).
    venv = SB3VecEnv.make(ENV, n_envs=2, seed=args.seed, env_kwargs=env_kwargs, wrapper_class=LogTrackingReward)
    venv = VecNormalize(venv, gamma=0.98)  # normalised observations and rewards; saved with the model

    hyperparams = {"n_steps": 256, "batch_size": 128, "gamma": 0.98, "learning_rate": 3e-4,
                   "policy_kwargs": {"net_arch": [64, 64], "log_std_init": -1.5}}  # fmt: skip
    model = PPO("MultiInputPolicy", venv, seed=args.seed, verbose=0, **hyperparams)
    # Zero the actor's last layer: the initial mean action is 0, so training starts at the analytic baseline.
    with torch.no_grad():
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.zero_()
    model.learn(total_timesteps=args.steps)

    args.out.mkdir(parents=True, exist_ok=True)
    model.save(args.out / "model.zip")
    venv.save(str(args.out / "vecnormalize.pkl"))
    # What m2r compare reads: the algorithm, the env and its options (the same base controller, gains and
    # observation space at evaluation), the mode (residual: over the base controller) and the hyperparameters.
    run = {"algo": "ppo", "env": ENV, "mode": "residual", "env_kwargs": env_kwargs, "seed": args.seed,
           "steps": args.steps, "config": hyperparams}  # fmt: skip
    (args.out / "run.json").write_text(json.dumps(run, indent=2))
    print(f"saved {args.out} ({model.num_timesteps} steps)")


if __name__ == "__main__":
    main()
