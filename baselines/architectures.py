"""The architecture study: Transformer, message-passing (GNN) and MLP residual agents, trained alike.

    python baselines/architectures.py train --out runs/arch              # 3 architectures × 3 seeds (+ locomotion)
    python baselines/architectures.py report --runs runs/arch --out docs/figures/architectures

Every agent is a PPO residual agent over the tuned adaptive controller on Track-v0 with the same
hyperparameters (``configs/ppo.yml``; the modular ones only swap the policy, ``configs/ppo_<arch>.yml``),
the same steps and seeds, trained on 2–6-module train-split assemblies with reconfiguration events on
(``reconfigure_prob`` 0.02: payload modules attached and detached mid-episode), and selected on the
protocol's validation set with the same events. The envs have slots for 10 modules, so that the MLP can
run on 7–10-module assemblies at all (its extra slots are zero in training); the modular policies do not
need them. ``report`` evaluates every seed's selected agent with ``m2r compare`` on (a) the protocol's
test set, (b) 7–10-module test-split assemblies and (c) the test set with ``--reconfigure-prob 0.02``,
and writes the tables and a plot.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARCHITECTURES = {"transformer": "configs/ppo_transformer.yml", "gnn": "configs/ppo_gnn.yml", "mlp": "configs/ppo.yml"}
SEEDS = (0, 1, 2)
STEPS = 200_000
VAL_FREQ = 40_000
EVENTS = 0.02  # reconfiguration events per agent step, in training, validation and evaluation (c)
ENV_KWARGS = (f"reconfigure_prob:{EVENTS}", "max_dof:9", "max_modules:10")
LOCOMOTION = "m2r_gym/Locomotion-v0"


def train_jobs(out: Path, seeds: tuple[int, ...], locomotion: bool) -> list[tuple[Path, list[str]]]:
    """``(run folder, command)`` of every training run of the study."""
    jobs = []
    for arch, conf in ARCHITECTURES.items():
        for seed in seeds:
            run = out / f"{arch}_s{seed}"
            jobs.append((run, ["--conf-file", conf, "--seed", str(seed), "--env-kwargs", *ENV_KWARGS]))
    if locomotion:  # the Transformer residual agent over the CPG gait: trained on 3–6 modules, run on 7–10
        args = ["--conf-file", ARCHITECTURES["transformer"], "--env", LOCOMOTION, "--seed", "0", "--n-modules", "3",
                "6", "--env-kwargs", "residual:reference"]  # fmt: skip
        jobs.append((out / "locomotion_transformer_s0", args))
    common = ["--algo", "ppo", "--mode", "residual", "--steps", str(STEPS), "--val-freq", str(VAL_FREQ),
              "--no-progress"]  # fmt: skip
    return [(run, [sys.executable, str(ROOT / "baselines" / "train.py"), *common, *args, "--out", str(run)])
            for run, args in jobs]  # fmt: skip


def cmd_train(args: argparse.Namespace) -> None:
    jobs = train_jobs(args.out, tuple(args.seeds), args.locomotion)
    args.out.mkdir(parents=True, exist_ok=True)

    def run(job: tuple[Path, list[str]]) -> str:
        folder, command = job
        if (folder / "best" / "run.json").exists():
            return f"{folder.name}: done before"
        with open(args.out / f"{folder.name}.log", "w") as log:
            rc = subprocess.run(command, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT).returncode
        return f"{folder.name}: {'ok' if rc == 0 else f'failed ({rc}), see {folder.name}.log'}"

    with ThreadPoolExecutor(args.jobs) as pool:
        for line in pool.map(run, jobs):
            print(line, flush=True)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("train", help="train every agent of the study (skips runs already finished)")
    p.add_argument("--out", type=Path, default=ROOT / "runs" / "arch", help="runs folder")
    p.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    p.add_argument("--jobs", type=int, default=2, help="runs at once (each takes one core)")
    p.add_argument("--locomotion", action="store_true", help="also the Transformer agent on Locomotion-v0 (seed 0)")
    p.set_defaults(func=cmd_train)
    args = ap.parse_args(argv)
    args.func(args)


if __name__ == "__main__":
    main()
