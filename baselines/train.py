"""Train a residual (or pure) RL agent on an m2r_gym environment with Stable-Baselines3.

    python baselines/train.py --algo ppo --env m2r_gym/Track-v0 --mode residual --seed 0 --out runs/ppo_residual

Hyperparameters come from ``configs/<algo>.yml`` (RL Baselines3 Zoo format, keyed by env id), so
``rl_zoo3 train --algo ppo --gym-packages m2r_gym --env m2r_gym/Track-v0 --conf-file configs/ppo.yml``
trains the same agent. Training uses the train split of assemblies and never touches the test split.
The env's protocol's validation set (``configs/protocol.yaml`` for Track-v0,
``configs/protocol_locomotion.yaml`` for Locomotion-v0: train-split assemblies of every module count,
fixed seeds) scores the deterministic policy every ``--val-freq`` steps (mean RMS tracking error, or mean
forward speed) and the best checkpoint is kept in ``best/`` (with its own ``run.json``). Residual agents start
from a zero residual (the actor's last layer is zeroed), so step 0 is exactly the analytic baseline.
Each run writes ``model.zip``, ``vecnormalize.pkl``, ``run.json`` (config, seed, steps, wall time, git
commit, package versions) and CSV + TensorBoard logs in ``logs/``.
"""

from __future__ import annotations

import argparse
import ast
import importlib
import json
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import stable_baselines3 as sb3
import torch
import yaml
from sb3_contrib import TQC, CrossQ, RecurrentPPO
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecFrameStack, VecNormalize

from m2r_gym.evaluation.provenance import machine
from m2r_gym.learning.agent import env_kwargs_of_run
from m2r_gym.learning.sb3 import SB3VecEnv

ALGOS = {"ppo": PPO, "recurrentppo": RecurrentPPO, "sac": SAC, "td3": TD3, "tqc": TQC, "crossq": CrossQ}
ROOT = Path(__file__).resolve().parents[1]


def literal(text: str) -> Any:
    """Zoo-style ``"dict(net_arch=[64, 64])"`` strings, parsed without ``eval`` (only literals and dict())."""

    def value(node: ast.AST) -> Any:
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args:
            return {kw.arg: value(kw.value) for kw in node.keywords}
        if isinstance(node, (ast.List, ast.Tuple)):
            return [value(e) for e in node.elts]
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            return -value(node.operand)
        if isinstance(node, ast.Constant):
            return node.value
        raise ValueError(f"unsupported expression in hyperparameters: {ast.dump(node)[:60]}")

    return value(ast.parse(text, mode="eval").body)


def key_values(items: list[str], flag: str) -> dict[str, Any]:
    """rl_zoo3-style ``KEY:VALUE`` strings as a dict (values parsed by :func:`literal`, bare words kept as text)."""
    out = {}
    for item in items:
        key, sep, text = item.partition(":")
        if not sep:
            raise SystemExit(f"{flag}: expected KEY:VALUE, got {item!r}")
        try:
            out[key] = literal(text)
        except (ValueError, SyntaxError):
            out[key] = text  # a bare word such as a noise type
    return out


def load_hyperparams(algo: str, env_id: str, path: Path | None = None) -> dict[str, Any]:
    """The ``env_id`` section of ``configs/<algo>.yml`` (``yaml.safe_load``; strings parsed by :func:`literal`)."""
    path = path or ROOT / "configs" / f"{algo}.yml"
    doc = yaml.safe_load(path.read_text())
    if env_id not in doc:
        raise SystemExit(f"{path}: no hyperparameters for {env_id!r} (have {sorted(doc)})")
    return dict(doc[env_id])


def linear_schedule(initial: float):
    """SB3 schedule from ``initial`` down to 0 (``progress_remaining`` goes from 1 to 0)."""

    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial

    return schedule


def zero_residual(model) -> None:
    """Zero the actor's last layer: the initial policy's mean action is 0, i.e. the analytic baseline."""
    if isinstance(model, (PPO, RecurrentPPO)):
        layer = model.policy.action_net
    elif isinstance(model, (SAC, TQC, CrossQ)):  # a squashed Gaussian actor whose mean is the Linear layer mu
        layer = model.policy.actor.mu
    else:  # TD3: mu is Linear layers ending in Linear, Tanh
        layer = [m for m in model.policy.actor.mu if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        layer.weight.zero_()
        layer.bias.zero_()
    if isinstance(model, TD3):
        model.policy.actor_target.load_state_dict(model.policy.actor.state_dict())


class TrackingLogger(BaseCallback):
    """Logs the mean per-step RMS tracking error of the rollouts (``rollout/rms_error``)."""

    def __init__(self) -> None:
        super().__init__()
        self.errors: list[float] = []

    def _on_step(self) -> bool:
        self.errors += [info["rms_error"] for info in self.locals["infos"] if "rms_error" in info]
        return True

    def _on_rollout_end(self) -> None:
        if self.errors:
            self.logger.record("rollout/rms_error", float(np.sqrt(np.mean(np.square(self.errors)))))
            self.errors = []


class Validation(BaseCallback):
    """The deterministic policy on the env's protocol's validation set; keeps the best checkpoint.

    The validation set has train-split assemblies of every module count with their own seeds and the
    settings of ``m2r compare`` (and, on Track-v0, the training env's reconfiguration events,
    ``reconfigure_prob`` and ``reconfigure_kinds``, and its hardware ``realism``), so selecting on it never looks
    at the test split.
    Step 0 (the zero residual, i.e. the analytic baseline alone) is scored, then each multiple of ``freq``
    steps: the same steps for every algorithm and ``n_envs``, the last one too where ``steps`` is a
    multiple. The score is the mean RMS tracking error (Track-v0, lower is better) or the mean forward
    speed (Locomotion-v0, higher is better).
    ``on_score(step, score)``, if given, receives every score as it is computed (``m2r sweep`` reports them).
    """

    def __init__(self, out: Path, run: dict, freq: int, normalizer,
                 on_score: Callable[[int, float], None] | None = None,
                 protocol: Path | None = None) -> None:  # fmt: skip
        super().__init__()
        from m2r_gym.evaluation.protocol import Protocol, default_protocol
        from m2r_gym.evaluation.tasks import task

        self.out, self.run, self.freq, self.normalizer, self.on_score = out, run, freq, normalizer, on_score
        self.protocol = p = default_protocol(run["env"]) if protocol is None else Protocol.from_yaml(protocol)
        if p.env != run["env"]:
            raise ValueError(f"--protocol: {protocol} is a protocol of {p.env}, not of {run['env']}")
        self.task = task(run["env"])
        self.metric = self.task.metric
        self.assemblies, self.seeds = p.assemblies("validation"), p.seeds("validation")
        self.best, self.best_step, self.history, self._next = None, -1, [], 0

    def _on_training_start(self) -> None:
        from m2r_gym.learning.agent import Agent

        self.agent = Agent(self.model, self.run, self.normalizer)  # the live model and normalisation

    def score(self) -> float:
        from m2r_gym.evaluation.tasks import run_method

        method = "residual_rl" if self.run["mode"] == "residual" else "pure_rl"
        p, options = self.protocol, self.run["env_kwargs"]
        # the events and hardware it trains with (run.json stores tuples as lists)
        condition = {k: tuple(v) if isinstance(v, list) else v for k, v in options.items() if k in self.task.overrides}
        episodes = run_method(self.task, method, self.assemblies, self.seeds, p.episode_seconds, p.n_modules,
                              self.agent, condition)  # fmt: skip
        return float(np.mean([getattr(ep, self.metric) for row in episodes for ep in row]))

    def better(self, value: float) -> bool:
        if self.best is None:
            return True
        return value > self.best if self.task.higher_is_better else value < self.best

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next = (self.num_timesteps // self.freq + 1) * self.freq
            value = self.score()
            self.history.append([self.num_timesteps, value])
            self.logger.record(f"val/{self.metric}", value)
            if self.better(value):
                self.best, self.best_step = value, self.num_timesteps
                best = self.out / "best"
                best.mkdir(parents=True, exist_ok=True)
                self.model.save(best / "model.zip")
                if self.normalizer is not None:
                    self.normalizer.save(str(best / "vecnormalize.pkl"))
            if self.on_score is not None:  # after the checkpoint of a new best is saved
                self.on_score(self.num_timesteps, value)
        return True

    def summary(self) -> dict:
        s = self.protocol.episode_set("validation")
        return {"protocol": self.protocol.version, "set": "validation", "assemblies": len(self.assemblies),
                "split": s.split, "seed": s.seed, "metric": self.metric, "best_step": self.best_step,
                f"best_{self.metric}": self.best, "history": self.history}  # fmt: skip


def training_env_kwargs(env: str, mode: str, n_modules: list[int] | None, options: dict[str, Any]) -> dict[str, Any]:
    """The training env's options: the train split, ``n_modules`` (default: the env's protocol's module counts),
    the base controller of ``mode`` (none for pure RL), then ``options`` over them."""
    from m2r_gym.evaluation.protocol import PROTOCOLS, default_protocol

    if n_modules:
        counts = tuple(n_modules)
    else:
        counts = default_protocol(env).n_modules if env in PROTOCOLS else (2, 6)
    env_kwargs = {"n_modules": counts, "split": "train"} | options
    if mode == "pure":
        env_kwargs["base_controller"] = None
    else:  # the base controller's gains, recorded so that evaluation runs the agent over the same ones
        env_kwargs.setdefault("controller_gains", "tuned")
    return env_kwargs


def save_run(out: Path, run: dict[str, Any], validation: Validation | None) -> None:
    """``run.json`` of the run, and of its validation-selected checkpoint in ``best/`` (its steps that checkpoint's)."""
    if validation is not None:
        run["validation"] = validation.summary()
        (out / "best" / "run.json").write_text(json.dumps({**run, "steps": run["validation"]["best_step"]}, indent=2))
    (out / "run.json").write_text(json.dumps(run, indent=2))


def git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=ROOT, capture_output=True, text=True, timeout=10)
        return out.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def main(argv: list[str] | None = None, on_validation: Callable[[int, float], None] | None = None) -> Path:
    """Train with the command-line arguments ``argv``; return the run folder. ``on_validation(step, score)``
    receives each validation score as training goes (see :class:`Validation`)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--algo", choices=sorted(ALGOS), default="ppo")
    ap.add_argument("--env", default="m2r_gym/Track-v0")
    ap.add_argument("--mode", choices=("residual", "pure"), default="residual", help="adaptive base controller or none")
    ap.add_argument("--steps", type=int, help="override n_timesteps of the config")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--conf-file", type=Path, help="hyperparameter file (default configs/<algo>.yml)")
    ap.add_argument("--hyperparams", nargs="+", default=[], metavar="KEY:VALUE",
                    help="override config entries, as in rl_zoo3 (e.g. frame_stack:4 learning_rate:1e-4)")  # fmt: skip
    ap.add_argument("--env-kwargs", nargs="+", default=[], metavar="KEY:VALUE",
                    help="environment options, as in rl_zoo3 (e.g. friction_feedforward:True)")  # fmt: skip
    ap.add_argument("--val-freq", type=int, default=20_000,
                    help="env steps between validation scores (Track-v0, Locomotion-v0; 0: no validation)")  # fmt: skip
    ap.add_argument("--protocol", type=Path, metavar="FILE",
                    help="the protocol whose validation set scores the checkpoints (default: the env's shipped one, "
                    "configs/protocol.yaml for Track-v0)")  # fmt: skip
    ap.add_argument("--n-modules", nargs=2, type=int, metavar=("LO", "HI"),
                    help="assembly sizes (default: the env's protocol's module counts)")  # fmt: skip
    ap.add_argument("--vec-env", choices=("threads", "dummy", "subproc"), default="threads",
                    help="how the n_envs envs run: threads (m2r_gym's vector env; the same trajectories as dummy), "
                    "dummy (SB3 DummyVecEnv, in turn) or subproc (SB3 SubprocVecEnv, one process each)")  # fmt: skip
    ap.add_argument("--out", type=Path, help="run folder (default runs/<algo>_<mode>_<seed>)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)

    torch.set_num_threads(1)  # small networks: threads only fight the simulation for the 2 cores
    hp = load_hyperparams(args.algo, args.env, args.conf_file) | key_values(args.hyperparams, "--hyperparams")
    config = dict(hp)
    steps = int(args.steps or hp.pop("n_timesteps"))
    hp.pop("n_timesteps", None)
    policy = hp.pop("policy")
    if "." in policy:  # a policy class by its import path, e.g. m2r_gym.policies.ModularPolicy
        module, _, name = policy.rpartition(".")
        policy = getattr(importlib.import_module(module), name)
    normalize = hp.pop("normalize", False)
    norm_kwargs = literal(normalize) if isinstance(normalize, str) else ({} if normalize else None)
    n_envs = int(hp.pop("n_envs", 1))
    if isinstance(hp.get("policy_kwargs"), str):
        hp["policy_kwargs"] = literal(hp["policy_kwargs"])
    noise_type, noise_std = hp.pop("noise_type", None), hp.pop("noise_std", 0.1)
    frame_stack = hp.pop("frame_stack", None)
    wrapper = hp.pop("env_wrapper", None)  # zoo's key: "package.module.Class", applied to each env
    if wrapper is not None:
        module, _, name = str(wrapper).rpartition(".")
        wrapper = getattr(importlib.import_module(module), name)
    for key in ("learning_rate", "clip_range"):  # zoo's "lin_3e-4": decays linearly to 0 over training
        if isinstance(hp.get(key), str) and hp[key].startswith("lin_"):
            hp[key] = linear_schedule(float(hp[key][4:]))

    from m2r_gym.evaluation.protocol import PROTOCOLS

    env_kwargs = training_env_kwargs(args.env, args.mode, args.n_modules, key_values(args.env_kwargs, "--env-kwargs"))
    live = env_kwargs_of_run(env_kwargs)  # what the env takes (a gait_student as its gait); run.json keeps env_kwargs
    if args.vec_env == "threads":  # the same trajectories as DummyVecEnv, the envs stepped in parallel threads
        env = SB3VecEnv.make(args.env, n_envs, seed=args.seed, env_kwargs=live, wrapper_class=wrapper)
    else:
        vec_env_cls = SubprocVecEnv if args.vec_env == "subproc" else DummyVecEnv
        env = make_vec_env(args.env, n_envs=n_envs, seed=args.seed, env_kwargs=live, wrapper_class=wrapper,
                           vec_env_cls=vec_env_cls)  # fmt: skip
    normalizer = None
    if norm_kwargs is not None:
        env = normalizer = VecNormalize(env, gamma=hp.get("gamma", 0.99), **norm_kwargs)
    if frame_stack:  # after normalisation, as in rl_zoo3: vecnormalize.pkl holds single-frame statistics
        env = VecFrameStack(env, int(frame_stack))
    if noise_type == "normal":
        hp["action_noise"] = NormalActionNoise(
            np.zeros(env.action_space.shape), noise_std * np.ones(env.action_space.shape)
        )

    out = args.out or ROOT / "runs" / f"{args.algo}_{args.mode}_{args.seed}"
    out.mkdir(parents=True, exist_ok=True)
    model = ALGOS[args.algo](policy, env, seed=args.seed, verbose=0, **hp)
    if args.mode == "residual":
        zero_residual(model)
    model.set_logger(configure(str(out / "logs"), ["csv", "tensorboard"]))
    run = {"algo": args.algo, "env": args.env, "mode": args.mode, "env_kwargs": env_kwargs, "seed": args.seed,
           "steps": steps, "config": config, "vec_env": args.vec_env}  # fmt: skip
    validation = None
    if args.val_freq > 0 and args.env in PROTOCOLS:
        validation = Validation(out, run, args.val_freq, normalizer, on_validation, args.protocol)
    callbacks = [c for c in (TrackingLogger(), validation) if c is not None]
    commit = git_commit()  # before training: the checkout may move while a long run trains
    start = time.time()
    model.learn(total_timesteps=steps, callback=callbacks, progress_bar=not args.no_progress)
    wall = time.time() - start

    model.save(out / "model.zip")
    if normalizer is not None:
        normalizer.save(str(out / "vecnormalize.pkl"))
    where = machine()
    run.update({
        "wall_time_s": round(wall, 1), "git_commit": commit,
        "versions": {**where["versions"], "stable_baselines3": sb3.__version__, "torch": torch.__version__},
        "cpu": where["cpu"],
        "command": " ".join([Path(sys.argv[0]).name, *(argv if argv is not None else sys.argv[1:])]),
    })  # fmt: skip
    save_run(out, run, validation)
    print(f"saved {out} ({steps} steps in {wall:.0f} s)")
    return out


if __name__ == "__main__":
    main()
