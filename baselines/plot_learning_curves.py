"""Learning curves (return and RMS tracking error vs env steps) from the CSV logs of ``baselines/train.py``.

python baselines/plot_learning_curves.py runs/ppo_residual_0 runs/ppo_pure_0 --out docs/figures/learning_curves.png
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def curves(run: Path) -> dict[str, list[float]]:
    """Steps, mean episode return and RMS error of every logged rollout of a run; its validation scores."""
    out: dict[str, list[float]] = {"steps": [], "return": [], "rms_error": [], "val_steps": [], "val": []}
    with open(run / "logs" / "progress.csv") as f:
        for row in csv.DictReader(f):
            if row.get("val/rms_error"):
                out["val_steps"].append(float(row["time/total_timesteps"]))
                out["val"].append(float(row["val/rms_error"]))
            if row.get("rollout/rms_error"):
                out["steps"].append(float(row["time/total_timesteps"]))
                out["return"].append(float(row["rollout/ep_rew_mean"] or "nan"))
                out["rms_error"].append(float(row["rollout/rms_error"]))
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", type=Path, help="run folders written by baselines/train.py")
    ap.add_argument("--out", type=Path, default=Path("learning_curves.png"))
    args = ap.parse_args(argv)
    fig, (ax_r, ax_e, ax_v) = plt.subplots(1, 3, figsize=(15, 3.8))
    for run in args.runs:
        meta = json.loads((run / "run.json").read_text())
        c = curves(run)
        reward = ", log reward" if "LogTrackingReward" in str(meta["config"].get("env_wrapper", "")) else ""
        label = f"{meta['algo'].upper()} {meta['mode']}{reward}, {meta['steps'] // 1000}k steps (seed {meta['seed']})"
        ax_r.plot(c["steps"], c["return"], label=label)
        (line,) = ax_e.plot(c["steps"], c["rms_error"], label=label)
        if c["val"]:
            ax_v.plot(c["val_steps"], c["val"], "o-", color=line.get_color(), label=label)
    ax_r.set_ylabel("mean episode return")
    ax_r.set_yscale("symlog")  # pure RL starts six orders of magnitude below residual RL
    ax_e.set_ylabel("RMS tracking error [rad] (train split)")
    ax_e.set_yscale("log")
    ax_v.set_ylabel("validation: mean RMS error [rad]")
    ax_v.set_yscale("log")
    for ax in (ax_r, ax_e, ax_v):
        ax.set_xlabel("env steps")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
