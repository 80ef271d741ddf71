"""Tables of many trained agents for docs/results.md and docs/locomotion.md: every seed, never only the best.

    python baselines/agent_tables.py validation runs/residual_s0 runs/residual_s1 ...  # from each run.json
    python baselines/agent_tables.py test out/seed_residual_s0 ... [--methods M ...]  # from m2r compare outputs

``validation``: each run's validation history (its env's protocol's validation set, train split): the
score of step 0 (for a residual agent: the base policy alone), the best score and its step, and the gain
of the selected checkpoint over step 0 (a speed ratio − 1 on Locomotion-v0). ``test``: each
``m2r compare`` output folder's gains (``gains.csv``, paired bootstrap CIs over the test assemblies) for
the agent it evaluated.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from m2r_gym.evaluation.agent import SB3_ALGOS
from m2r_gym.evaluation.report import gain_text, markdown_table


def _algorithm(run: dict) -> str:
    """How a run learned: its SB3 algorithm in capitals (PPO, TQC), else its own name (gait_student)."""
    algo = run.get("algo", "ppo")
    return algo.upper() if algo in SB3_ALGOS else algo


def validation_table(runs: list[Path]) -> str:
    """Every run's validation history: its env's score (Track-v0: RMS error [rad], lower is better;
    Locomotion-v0: forward speed [m/s], higher is better) at step 0, at the end and at its best."""
    rows = []
    for run in runs:
        r = json.loads((run / "run.json").read_text())
        v = r["validation"]
        metric = v.get("metric", "rms_error")
        start, best = v["history"][0][1], v[f"best_{metric}"]
        gain = best / start - 1 if metric == "forward_speed" else 1 - best / start
        default = "0.1 (default)" if r["mode"] == "residual" else "1 (default)"
        scale = str(r["env_kwargs"].get("residual_scale", default))
        kind = r["env_kwargs"].get("residual", "torque") if r["mode"] == "residual" else "—"
        if kind == "reference":  # the action scale is reference_scale [rad], not residual_scale
            scale = f"{r['env_kwargs'].get('reference_scale', 0.3)} rad"
        if kind == "gait":  # amplitude ×(1 ± a), phase ± rad, frequency ± octaves, offset ± rad
            e = r["env_kwargs"]
            scale = (f"A ±{e.get('amplitude_scale', 0.5)}, φ ±{e.get('phase_scale', 1.0)} rad, "
                     f"f ±{e.get('frequency_scale', 0.5)} oct")  # fmt: skip
        rows.append([run.name, r["env"].removeprefix("m2r_gym/"), _algorithm(r), r["mode"], kind,
                     r["seed"], r["steps"], scale,
                     f"{start:.3g}", f"{v['history'][-1][1]:.3g}", f"{best:.3g}", v["best_step"],
                     f"{100 * gain:+.1f} %"])  # fmt: skip
    header = ["run", "env", "algorithm", "mode", "residual", "seed", "steps", "action scale", "step 0", "final",
              "best", "best step", "gain over step 0"]  # fmt: skip
    return markdown_table(header, rows, "lllllrrlrrrrr")


def test_table(outs: list[Path], methods: list[str] | None = None) -> str:
    """Each ``m2r compare`` output's agents on the test set (those of ``methods`` only, if given), with
    their gains (Track-v0: error reduction; Locomotion-v0: speed ratio) and CIs."""
    rows = []
    for out in outs:
        meta = json.loads((out / "episodes.json").read_text())
        agents = meta["agents"]
        with open(out / "results.csv") as f:
            results = {r["method"]: r for r in csv.DictReader(f)}
        speed = "forward_speed_mean" in next(iter(results.values()))
        score = "forward_speed_mean" if speed else "rms_error_mean"
        with open(out / "gains.csv") as f:
            for g in csv.DictReader(f):
                if g["method"] in agents and (methods is None or g["method"] in methods):
                    run = json.loads((Path(agents[g["method"]]) / "run.json").read_text())
                    gain, low, high = (float(g[k]) for k in ("gain_mean", "ci_low", "ci_high"))
                    if speed:
                        shown, ci = f"{1 + gain:.2f}×", f"{1 + low:.2f}× … {1 + high:.2f}×"
                    else:
                        shown, ci = gain_text(gain, low, high)
                    r = results[g["method"]]
                    step = run.get("best_step", run["steps"])  # a gait student's: its best of the steps trained
                    rows.append([out.name, g["method"], _algorithm(run), run["seed"], step,
                                 f"{float(r[score]):.3g} ({float(r['ci_low']):.3g} … {float(r['ci_high']):.3g})",
                                 g["reference"], shown, ci])  # fmt: skip
    header = ["evaluation", "method", "algorithm", "seed", "checkpoint step", "score, mean (95 % CI)", "reference",
              "gain (speed: ratio)", "95 % CI of the gain"]  # fmt: skip
    return markdown_table(header, rows, "lllrrrlrr")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("kind", choices=("validation", "test"))
    ap.add_argument("folders", nargs="+", type=Path, help="run folders (validation) or m2r compare outputs (test)")
    ap.add_argument("--methods", nargs="+", metavar="METHOD", help="test: only these methods' rows")
    ap.add_argument("--out", type=Path, help="also write the table to this markdown file")
    args = ap.parse_args(argv)
    if args.kind == "validation":
        table = validation_table(args.folders)
    else:
        table = test_table(args.folders, args.methods)
    print(table)
    if args.out:
        args.out.write_text(table)


if __name__ == "__main__":
    main()
