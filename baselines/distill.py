"""Distil the expert library into one gait student (``cpg_distilled``): assembly → per-module gait.

    python baselines/distill.py --library m2r_gym/data/experts.jsonl --out runs/distill_0 --seed 0

The expert library (m2r_gym/search/experts.py) holds, per training assembly, the per-module gait CMA-ES found
for it. This script fits a :class:`~m2r_gym.learning.gait_student.GaitStudent` (module tokens and a Tree
Transformer, docs/policies.md) to those gaits by supervised regression, so that an assembly nobody
searched gets a gait in one forward pass:

1. read the library, drop the experts slower than ``--min-speed`` (default: the locomotion protocol's
   success speed: a gait that does not crawl is no example), and hold out the experts whose assembly hash
   falls in the first ``--val-fraction`` of the hash range (stable as the library grows);
2. each assembly's observation at rest is the input, its expert's gait the target (amplitudes, phases
   relative to the base module's, log-frequency: :func:`~m2r_gym.learning.gait_student.gait_targets`);
3. Adam on minibatches of the loss below; the validation loss every ``--eval-every`` steps; the
   checkpoint of the best validation loss is kept (the last one without a validation part);
4. optionally (``--val-episodes K``) run the student's gait, the one-for-all gait (configs/gait.yaml)
   and the expert's own gait on K held-out assemblies' 10 s episodes, on seeds of no search nor
   evaluation set (:data:`EPISODE_SEED` + k).

The loss, per module, is the squared error of the joint's reference wave ``A sin(2π f t − φ)`` that the
amplitude and the phase each cause: ``(A − A*)² + A*²·|u − u*|²`` with ``u = (cos φ, sin φ)`` (each term
twice the mean squared reference error over a period). So a barely-moving joint's phase hardly counts
— CMA-ES leaves it to chance — and weighting by the target's amplitude, not the prediction's, keeps the
student from shrinking its amplitudes to hedge on uncertain phases. The frequency adds
``(log f − log f*)²``: a 10 % frequency error weighs as a 0.1 rad amplitude error.

The run folder holds ``model.pt``, ``run.json`` (config, seed, library line count and sha256, git commit,
losses, wall time; ``GaitStudent.load`` reads it) and ``learning_curve.csv``.
"""

from __future__ import annotations

import argparse
import copy
import csv
import hashlib
import sys
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm
from train import git_commit

from m2r_gym.control.cpg import CPG
from m2r_gym.evaluation.protocol import default_protocol
from m2r_gym.evaluation.tasks import run_episode
from m2r_gym.learning.gait_student import GaitOutput, GaitStudent, gait_targets, observation_of, stack
from m2r_gym.search.experts import ENV, EXPERTS, Expert

Dataset = tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]  # (observations, targets), batches of tensors
EPISODE_SEED = 700_000  #: --val-episodes' seeds (+ k): those of no library search, gait search nor protocol set


def read_experts(path: Path) -> tuple[list[Expert], dict[str, object]]:
    """The library's experts and what identifies the version read (path, line count, sha256). A library
    being written may end in an unfinished line: only the lines up to the last newline are read."""
    data = path.read_bytes()
    data = data[: data.rfind(b"\n") + 1]
    lines = data.decode().splitlines()
    experts = [Expert.from_line(line, f"{path} line {k}") for k, line in enumerate(lines, start=1)]
    return experts, {"path": str(path), "lines": len(lines), "sha256": hashlib.sha256(data).hexdigest()}


def held_out(expert: Expert, fraction: float) -> bool:
    """Whether ``expert`` is a validation expert: its assembly's hash in the first ``fraction`` of the range."""
    return int(expert.assembly.canonical_hash(), 16) / 16**16 < fraction


def dataset(experts: list[Expert]) -> Dataset:
    """The experts' observations at rest and gait targets, each a batch of tensors."""
    targets = [gait_targets(e.gait, e.assembly) for e in experts]
    return stack([observation_of(e.assembly) for e in experts]), stack(targets)


def distill_loss(out: GaitOutput, target: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, float]]:
    """The loss of the module docstring, averaged over the batch's modules (frequency: its assemblies), and
    its three terms."""
    present, n = target["present"], target["present"].sum()
    amplitude = ((out.amplitude - target["amplitude"]) ** 2 * present).sum() / n
    phase_error = ((out.phase - target["phase"]) ** 2).sum(-1)  # |u − u*|² = 2 − 2 cos(φ − φ*)
    phase = (target["amplitude"] ** 2 * phase_error * present).sum() / n
    frequency = ((out.log_frequency - target["log_frequency"]) ** 2).mean()
    terms = {"amplitude": amplitude.item(), "phase": phase.item(), "frequency": frequency.item()}
    return amplitude + phase + frequency, terms


def scored(student: GaitStudent, data: Dataset) -> tuple[float, dict[str, float]]:
    """The loss and its terms of ``student`` on a whole dataset (no gradients)."""
    with torch.no_grad():
        loss, terms = distill_loss(student(data[0]), data[1])
    return loss.item(), terms


def mean_gait(target: dict[str, torch.Tensor], size: int) -> GaitOutput:
    """The best gait that ignores the morphology, for ``size`` assemblies: the training targets' mean amplitude
    and log-frequency, and for each module slot the phase of the amplitude²-weighted mean of its targets'
    phase vectors (what minimises the phase term), the base's (1, 0). A student's validation loss below this
    one's is what it learned from the assemblies themselves."""
    present = target["present"]
    amplitude = (target["amplitude"] * present).sum() / present.sum()
    weight = (target["amplitude"] ** 2 * present)[..., None]
    phase = torch.nn.functional.normalize((weight * target["phase"]).sum(0), dim=-1)  # (SLOTS, 2)
    return GaitOutput(amplitude.expand(size, present.shape[1]), phase.expand(size, -1, -1),
                      target["log_frequency"].mean().expand(size))  # fmt: skip


def batch(data: dict[str, torch.Tensor], rows: np.ndarray) -> dict[str, torch.Tensor]:
    return {k: v[rows] for k, v in data.items()}


def episode_speeds(student: GaitStudent, experts: list[Expert]) -> dict[str, object]:
    """Forward speeds [m/s] of the student's, the one-for-all and the expert's gait on each expert's
    assembly (episode seed ``EPISODE_SEED + k``), their means and the student's ratios to the others."""
    protocol, cpg = default_protocol(ENV), CPG.from_yaml()
    speeds: dict[str, list[float]] = {"student": [], "cpg": [], "expert": []}
    for k, e in enumerate(tqdm(experts, desc="validation episodes")):
        gaits = {"student": student.gait_for(e.assembly), "cpg": cpg, "expert": e.gait}
        for name, gait in gaits.items():
            ep = run_episode(ENV, e.assembly, EPISODE_SEED + k, protocol.episode_seconds, protocol.n_modules,
                             {"gait": gait})  # fmt: skip
            speeds[name].append(ep.forward_speed)
    mean = {name: float(np.mean(v)) for name, v in speeds.items()}
    ratio = {
        f"student_over_{name}": mean["student"] / mean[name] if mean[name] > 0 else None for name in ("cpg", "expert")
    }
    return {"seeds": [EPISODE_SEED + k for k in range(len(experts))], "speeds": speeds, "mean": mean, **ratio}


def main(argv: list[str] | None = None) -> Path:
    """Train with the command-line arguments ``argv``; return the run folder."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--library", type=Path, default=EXPERTS, help="expert library (JSON Lines)")
    ap.add_argument("--out", type=Path, required=True, help="run folder")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--steps", type=int, default=3000, help="optimiser steps")
    ap.add_argument("--batch-size", type=int, default=32)
    ap.add_argument("--lr", type=float, default=1e-3, help="Adam's learning rate")
    ap.add_argument("--val-fraction", type=float, default=0.1, help="share of the hash range held out (0: none)")
    ap.add_argument("--min-speed", type=float, default=default_protocol(ENV).success_speed,
                    help="drop experts slower than this [m/s] (default: the protocol's success speed)")  # fmt: skip
    ap.add_argument("--eval-every", type=int, default=100, help="steps between validation losses")
    ap.add_argument("--val-episodes", type=int, default=0,
                    help="held-out assemblies whose 10 s episodes the student's, the one-for-all and the "
                    "expert's gaits run after training")  # fmt: skip
    ap.add_argument("--d-model", type=int, default=64)
    ap.add_argument("--layers", type=int, default=2)
    ap.add_argument("--heads", type=int, default=4)
    ap.add_argument("--ff", type=int, default=128)
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)

    commit = git_commit()  # before training: the checkout may move while the run trains
    start = time.perf_counter()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)

    experts, library = read_experts(args.library)
    kept = [e for e in experts if e.speed >= args.min_speed]
    train_experts = [e for e in kept if not held_out(e, args.val_fraction)]
    val_experts = [e for e in kept if held_out(e, args.val_fraction)]
    if not train_experts:
        raise SystemExit(f"{args.library}: no training expert ({len(experts)} experts, {len(kept)} fast enough)")
    print(f"{library['lines']} experts, {len(kept)} at least {args.min_speed} m/s: {len(train_experts)} train, "
          f"{len(val_experts)} validation")  # fmt: skip
    train_obs, train_target = dataset(train_experts)
    val_data = dataset(val_experts) if val_experts else None

    student = GaitStudent(args.d_model, args.layers, args.heads, args.ff)
    student.calibrate(train_obs)
    optimizer = torch.optim.Adam(student.parameters(), lr=args.lr)

    def curve_row(step: int, train_loss: float) -> dict[str, float | None]:
        """The learning curve's row at ``step``: the training loss and the validation loss and terms."""
        val = scored(student, val_data) if val_data is not None else None
        return {"step": step, "train_loss": train_loss, "val_loss": None if val is None else val[0],
                **{f"val_{k}": v for k, v in (val[1] if val else {}).items()}}  # fmt: skip

    curve = [curve_row(0, scored(student, (train_obs, train_target))[0])]  # the untrained student
    best, best_state, recent = curve[0], copy.deepcopy(student.state_dict()), []
    size = min(args.batch_size, len(train_experts))
    bar = tqdm(range(1, args.steps + 1), desc="distill", disable=args.no_progress)
    for step in bar:
        rows = rng.choice(len(train_experts), size=size, replace=False)
        loss, _ = distill_loss(student(batch(train_obs, rows)), batch(train_target, rows))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        recent.append(loss.item())
        if step % args.eval_every == 0 or step == args.steps:
            curve.append(curve_row(step, float(np.mean(recent))))
            recent = []
            if val_data is None or curve[-1]["val_loss"] < best["val_loss"]:
                best, best_state = curve[-1], copy.deepcopy(student.state_dict())
            bar.set_postfix(train=curve[-1]["train_loss"], val=curve[-1]["val_loss"])

    student.load_state_dict(best_state)
    student.eval()
    train_loss, train_terms = scored(student, (train_obs, train_target))
    run = {
        "config": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
        "seed": args.seed, "steps": args.steps, "library": library,
        "experts": {"kept": len(kept), "train": len(train_experts), "validation": len(val_experts)},
        "git_commit": None if commit == "unknown" else commit,
        "best_step": best["step"], "train_loss": train_loss, "train_terms": train_terms,
        "validation_loss": best["val_loss"],
        "validation_terms": {k[4:]: best[k] for k in best if k.startswith("val_") and k != "val_loss"},
        "mean_gait_validation_loss": None if val_data is None else
        distill_loss(mean_gait(train_target, len(val_experts)), val_data[1])[0].item(),
        "torch_threads": torch.get_num_threads(),
        "command": " ".join([Path(sys.argv[0]).name, *(argv if argv is not None else sys.argv[1:])]),
    }  # fmt: skip
    run["training_wall_time_s"] = round(time.perf_counter() - start, 1)
    if args.val_episodes > 0 and val_experts:
        run["episodes"] = episode_speeds(student, val_experts[: args.val_episodes])
    run["wall_time_s"] = round(time.perf_counter() - start, 1)
    student.save(args.out, run)
    with (args.out / "learning_curve.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(curve[-1]))
        writer.writeheader()
        writer.writerows(curve)
    print(f"{args.out}: best step {best['step']}, train loss {run['train_loss']:.4f}, validation loss "
          f"{best['val_loss']} (the mean gait's: {run['mean_gait_validation_loss']}), "
          f"{run['wall_time_s']} s")  # fmt: skip
    if "episodes" in run:
        print(f"held-out episodes, mean speed [m/s]: {run['episodes']['mean']}")
    return args.out


if __name__ == "__main__":
    main()
