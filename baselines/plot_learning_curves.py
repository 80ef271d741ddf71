"""Learning curves from the CSV logs of ``baselines/train.py``: return, RMS tracking error (Track-v0) or
episode length (Locomotion-v0: flips end episodes early), and the validation score, vs env steps.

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
    """Steps, mean episode return and the second panel's figure (RMS error, else episode length) of every
    logged rollout of a run; its validation scores (RMS error or forward speed) at the steps they scored,
    from its run.json (the CSV log records them at the next rollout's dump)."""
    out: dict[str, list[float]] = {"steps": [], "return": [], "second": []}
    history = json.loads((run / "run.json").read_text()).get("validation", {}).get("history", [])
    out["val_steps"], out["val"] = [float(h[0]) for h in history], [float(h[1]) for h in history]
    with open(run / "logs" / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    second = "rollout/rms_error" if any(r.get("rollout/rms_error") for r in rows) else "rollout/ep_len_mean"
    for row in rows:
        if row.get(second):
            out["steps"].append(float(row["time/total_timesteps"]))
            out["return"].append(float(row["rollout/ep_rew_mean"] or "nan"))
            out["second"].append(float(row[second]))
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
        kind = meta["env_kwargs"].get("residual")
        mode = f"{meta['mode']} ({kind})" if kind and meta["mode"] == "residual" else meta["mode"]
        label = f"{meta['algo'].upper()} {mode}{reward}, {meta['steps'] // 1000}k steps (seed {meta['seed']})"
        ax_r.plot(c["steps"], c["return"], label=label)
        (line,) = ax_e.plot(c["steps"], c["second"], label=label)
        if c["val"]:
            ax_v.plot(c["val_steps"], c["val"], "o-", color=line.get_color(), label=label)
    locomotion = meta["env"] == "m2r_gym/Locomotion-v0"
    ax_r.set_ylabel("mean episode return")
    if locomotion:
        ax_e.set_ylabel("mean episode length [steps] (train split)")
        ax_v.set_ylabel("validation: mean forward speed [m/s]")
    else:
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
