"""Train a residual (or pure) RL agent on an m2r_gym environment with RLlib PPO (new API stack).

    python baselines/train_rllib.py --mode residual --seed 0 --num-env-runners 1 --out runs/rllib_residual

The hyperparameters are ``configs/ppo.yml``'s (the SB3 PPO agents', keyed by env id) mapped to RLlib's
names by :func:`rllib_settings` (docs/rllib.md lists the mapping and what differs); ``--hyperparams`` overrides
entries as in ``baselines/train.py``. The env is RLlib's registration of the Gymnasium id
(:func:`m2r_gym.learning.rllib.register_envs`)
with the train split of assemblies and the env's protocol's module counts;
the Dict observation is flattened in the env and normalised by an env-to-module connector
(:func:`m2r_gym.learning.rllib.observation_connectors`). Residual agents start from a zero residual (the policy
head's last layer zeroed after the build, so step 0 is exactly the analytic baseline). As in
``baselines/train.py``, the deterministic policy is scored on the protocol's validation set every
``--val-freq`` env steps (and at step 0) and the best checkpoint is kept in ``best/``. Each run folder holds
``checkpoint/`` (``Algorithm.save_to_path``), ``run.json`` (algo ``"rllib_ppo"``, config, seed, steps, wall
time, git commit, versions, command) and ``logs/progress.csv``; ``m2r compare --agent FOLDER`` evaluates it.
Ray: a local instance with ``--num-cpus`` CPUs, or the cluster at ``--address``.
"""

from __future__ import annotations

import argparse
import csv
import platform
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import ray
import torch
from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core import DEFAULT_MODULE_ID
from ray.rllib.core.learner import Learner
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
from train import Validation, git_commit, key_values, literal, load_hyperparams, save_run, training_env_kwargs

import m2r_gym
from m2r_gym.envs import ENV_IDS
from m2r_gym.evaluation.protocol import PROTOCOLS
from m2r_gym.learning.agent import RLLIB_ALGO
from m2r_gym.learning.rllib import CHECKPOINT, RLlibAgent, make_env, observation_connectors, register_envs
from m2r_gym.util.distributed import ray_session

ROOT = Path(__file__).resolve().parents[1]
# SB3 PPO defaults that configs/ppo.yml relies on, as RLlib settings: vf_coef, max_grad_norm (global norm),
# clip_range_vf=None (the value loss unclipped) and no KL penalty (SB3 has none)
SB3_DEFAULTS = {"vf_loss_coeff": 0.5, "grad_clip": 0.5, "grad_clip_by": "global_norm", "vf_clip_param": None,
                "use_kl_loss": False}  # fmt: skip
POLICIES = ("MultiInputPolicy", "MlpPolicy")  # SB3's MLP policies: RLlib's default MLP over the flattened obs
LOG_COLUMNS = ("iteration", "env_steps", "wall_s", "env_steps_per_s", "episode_return_mean", "policy_loss",
               "vf_loss", "entropy", "val_score")  # fmt: skip


def rllib_settings(hp: dict[str, Any]) -> dict[str, Any]:
    """``configs/ppo.yml``'s entries (SB3 / RL Zoo names, ``n_timesteps`` removed) as RLlib PPO settings:
    ``training`` (PPOConfig.training's arguments), ``model`` (DefaultModelConfig's), ``n_envs`` (envs per
    env runner), ``log_std_init``, ``env_wrapper`` and ``normalize_reward`` (a discount, or ``None``).
    An entry without an RLlib counterpart here is a ``ValueError``."""
    hp = dict(hp)
    if hp.pop("policy", "MultiInputPolicy") not in POLICIES:
        raise ValueError(f"policy: RLlib's default MLP stands for {POLICIES} only")
    normalize = hp.pop("normalize", False)  # VecNormalize's keyword arguments, parsed as baselines/train.py does
    norm = literal(normalize) if isinstance(normalize, str) else ({} if normalize else None)
    if norm is None or not norm.get("norm_obs", True):
        raise ValueError("normalize: the RLlib agents always normalise observations (MeanStdFilter); set norm_obs")
    policy_kwargs = hp.pop("policy_kwargs", {})
    policy_kwargs = dict(literal(policy_kwargs) if isinstance(policy_kwargs, str) else policy_kwargs)
    net = policy_kwargs.pop("net_arch", [64, 64])  # SB3's default
    pi, vf = (net["pi"], net["vf"]) if isinstance(net, dict) else (net, net)
    if pi != vf:
        raise ValueError(f"net_arch: RLlib's default PPO module has one size for the actor and critic, got {net}")
    log_std_init = float(policy_kwargs.pop("log_std_init", 0.0))
    if policy_kwargs:
        raise ValueError(f"policy_kwargs: no RLlib mapping for {sorted(policy_kwargs)}")
    n_envs, n_steps = int(hp.pop("n_envs", 1)), int(hp.pop("n_steps", 2048))
    gamma = float(hp.pop("gamma", 0.99))
    training = {**SB3_DEFAULTS, "train_batch_size_per_learner": n_envs * n_steps, "gamma": gamma,
                "minibatch_size": int(hp.pop("batch_size", 64)), "num_epochs": int(hp.pop("n_epochs", 10)),
                "lambda_": float(hp.pop("gae_lambda", 0.95)), "clip_param": float(hp.pop("clip_range", 0.2)),
                "entropy_coeff": float(hp.pop("ent_coef", 0.0))}  # fmt: skip
    lr = hp.pop("learning_rate", 3e-4)
    if isinstance(lr, str):
        raise ValueError(f"learning_rate: a constant only, got {lr!r}")
    training["lr"] = float(lr)
    out = {"training": training, "n_envs": n_envs, "log_std_init": log_std_init,
           "model": {"fcnet_hiddens": list(pi), "fcnet_activation": "tanh", "vf_share_layers": False,
                     "free_log_std": True},
           "env_wrapper": hp.pop("env_wrapper", None),
           "normalize_reward": gamma if norm.get("norm_reward", True) else None}  # fmt: skip
    if hp:
        raise ValueError(f"hyperparameters: no RLlib mapping for {sorted(hp)}")
    return out


def build_config(env_id: str, env_kwargs: dict, rl: dict[str, Any], seed: int, num_env_runners: int) -> PPOConfig:
    """The PPO config of a run: ``rl`` from :func:`rllib_settings`, the env registered for RLlib with
    ``env_kwargs`` and the training wrappers, ``num_env_runners`` env runners (0: sample in this process)."""
    register_envs()
    wrappers = {k: rl[k] for k in ("env_wrapper", "normalize_reward") if rl[k] is not None}
    return (
        PPOConfig()
        .environment(env_id, env_config={**env_kwargs, **wrappers, "flatten_observation": True})
        .env_runners(
            num_env_runners=num_env_runners,
            num_envs_per_env_runner=rl["n_envs"],
            env_to_module_connector=observation_connectors,
        )
        .training(**rl["training"])
        .rl_module(model_config=DefaultModelConfig(**rl["model"]))
        .debugging(seed=seed)
    )


def init_policy(algo: Algorithm, log_std_init: float, zero_residual: bool) -> None:
    """The policy head's state-independent log std set to ``log_std_init`` (SB3's option of that name) and, for
    a residual agent, its last layer zeroed (the mean action 0: the analytic baseline), on every learner's
    module; the env runners get the weights."""

    def init(learner: Learner) -> None:
        head = learner.module[DEFAULT_MODULE_ID].pi
        with torch.no_grad():
            head.log_std.fill_(log_std_init)
            if zero_residual:
                head.net.mlp[-1].weight.zero_()
                head.net.mlp[-1].bias.zero_()

    algo.learner_group.foreach_learner(init)
    algo.env_runner_group.sync_weights(from_worker_or_learner_group=algo.learner_group, inference_only=True)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The command-line arguments (``argv``, default ``sys.argv[1:]``)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", choices=ENV_IDS, default="m2r_gym/Track-v0")
    ap.add_argument("--mode", choices=("residual", "pure"), default="residual", help="adaptive base controller or none")
    ap.add_argument("--steps", type=int, help="env steps (default: n_timesteps of the config)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--num-env-runners", type=int, default=1,
                    help="RLlib env runner actors (0: sample in this process)")  # fmt: skip
    ap.add_argument("--conf-file", type=Path, help="hyperparameter file (default configs/ppo.yml)")
    ap.add_argument("--hyperparams", nargs="+", default=[], metavar="KEY:VALUE",
                    help="override config entries, SB3 names as in baselines/train.py (e.g. n_steps:512)")  # fmt: skip
    ap.add_argument("--env-kwargs", nargs="+", default=[], metavar="KEY:VALUE", help="environment options")
    ap.add_argument("--val-freq", type=int, default=20_000,
                    help="env steps between validation scores (0: no validation)")  # fmt: skip
    ap.add_argument("--out", type=Path, help="run folder (default runs/rllib_ppo_<mode>_<seed>)")
    ap.add_argument("--address", help="Ray cluster address (default: start a local Ray)")
    ap.add_argument("--num-cpus", type=int, default=2, help="CPUs of the local Ray")
    args = ap.parse_args(argv)
    if args.num_env_runners < 0 or (args.steps is not None and args.steps <= 0) or args.val_freq < 0:
        ap.error("--num-env-runners and --val-freq must be ≥ 0, --steps > 0")
    return args


def train(args: argparse.Namespace, argv: list[str] | None = None) -> tuple[Algorithm, Path]:
    """Train as ``args`` say, in the Ray session already running; save the run folder. Returns the live
    algorithm (its final state is the saved ``checkpoint/``; the caller stops it) and the folder."""
    torch.set_num_threads(1)  # small networks: threads only fight the simulation for the cores
    try:
        hp = load_hyperparams("ppo", args.env, args.conf_file) | key_values(args.hyperparams, "--hyperparams")
        config = dict(hp)
        steps = int(args.steps or hp.pop("n_timesteps"))
        hp.pop("n_timesteps", None)
        rl = rllib_settings(hp)
    except ValueError as exc:
        raise SystemExit(f"{args.conf_file or 'configs/ppo.yml'}: {exc}") from None
    env_kwargs = training_env_kwargs(args.env, args.mode, None, key_values(args.env_kwargs, "--env-kwargs"))
    out = args.out or ROOT / "runs" / f"{RLLIB_ALGO}_{args.mode}_{args.seed}"
    (out / "logs").mkdir(parents=True, exist_ok=True)
    keys = list(make_env(args.env, env_kwargs).observation_space.spaces)  # what RLlibAgent flattens
    run = {"algo": RLLIB_ALGO, "env": args.env, "mode": args.mode, "env_kwargs": env_kwargs, "seed": args.seed,
           "steps": steps, "config": config, "rllib": {**rl, "num_env_runners": args.num_env_runners},
           "obs_keys": keys}  # fmt: skip

    algo = build_config(args.env, env_kwargs, rl, args.seed, args.num_env_runners).build_algo()
    init_policy(algo, rl["log_std_init"], zero_residual=args.mode == "residual")
    validation = Validation(out, run, args.val_freq, None) if args.val_freq > 0 and args.env in PROTOCOLS else None

    def validate(step: int) -> float:
        validation.agent = RLlibAgent.from_algorithm(algo, run)  # the live module and observation statistics
        value = validation.score()
        validation.history.append([step, value])
        if validation.better(value):
            validation.best, validation.best_step = value, step
            algo.save_to_path(out / "best" / CHECKPOINT)
        return value

    commit = git_commit()  # before training: the checkout may move while a long run trains
    done, next_val, train_wall, begin = 0, 0, 0.0, time.time()
    with (out / "logs" / "progress.csv").open("w", newline="") as log:
        writer = csv.DictWriter(log, LOG_COLUMNS)
        writer.writeheader()
        if validation is not None:
            writer.writerow({"iteration": 0, "env_steps": 0, "val_score": validate(0)})
            next_val = args.val_freq
        while done < steps:
            start = time.time()
            result = algo.train()
            wall = time.time() - start
            train_wall += wall
            sampled = int(result["env_runners"]["num_env_steps_sampled_lifetime"])
            learner = result["learners"][DEFAULT_MODULE_ID]
            row = {"iteration": result["training_iteration"], "env_steps": sampled, "wall_s": round(train_wall, 2),
                   "env_steps_per_s": round((sampled - done) / wall, 1),
                   "episode_return_mean": result["env_runners"].get("episode_return_mean"),
                   **{k: learner.get(k) for k in ("policy_loss", "vf_loss", "entropy")}}  # fmt: skip
            done = sampled
            if validation is not None and (done >= next_val or done >= steps):
                row["val_score"] = validate(done)
                next_val = done + args.val_freq
            writer.writerow(row)
            log.flush()
    algo.save_to_path(out / CHECKPOINT)
    wall = time.time() - begin
    run.update({  # wall time with the validation, as baselines/train.py's; steps/s of the training iterations alone
        "steps": done, "wall_time_s": round(wall, 1), "env_steps_per_s": round(done / train_wall, 1),
        "git_commit": commit,
        "versions": {"m2r_gym": m2r_gym.__version__, "ray": ray.__version__, "torch": torch.__version__,
                     "gymnasium": gymnasium.__version__, "numpy": np.__version__, "python": platform.python_version()},
        "command": " ".join([Path(__file__).name, *(argv if argv is not None else sys.argv[1:])]),
    })  # fmt: skip
    save_run(out, run, validation)
    print(f"saved {out} ({done} env steps in {wall:.0f} s; {done / train_wall:.0f} steps/s while training)")
    return algo, out


def main(argv: list[str] | None = None) -> Path:
    """Train with the command-line arguments ``argv`` in a Ray session of its own; return the run folder."""
    args = parse_args(argv)
    with ray_session(args.address, num_cpus=args.num_cpus):
        algo, out = train(args, argv)
        algo.stop()
    return out


if __name__ == "__main__":
    main()
