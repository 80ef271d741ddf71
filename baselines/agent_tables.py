"""Tables of many trained agents for docs/results.md and docs/locomotion.md: every seed, never only the best.

    python baselines/agent_tables.py validation runs/residual_s0 runs/residual_s1 ...  # from each run.json
    python baselines/agent_tables.py test out/seed_residual_s0 ... [--methods M ...]  # from m2r compare outputs

``validation``: each run's validation history (its env's protocol's validation set, train split): the
score of step 0 (for a residual agent: the base policy alone), the best score and its step, and the gain
of the selected checkpoint over step 0 (a speed ratio − 1 on Locomotion-v0). ``test``: each
``m2r compare`` output folder's gains (``gains.csv``, paired bootstrap CIs over the test assemblies) for
the agent it evaluated. ``headroom``: each Track-v0 ``m2r compare`` output's oracle bounds over the adaptive
controller they bound (``adaptive``, or ``adaptive_realism`` with the hardware on), the same on the error in the
1 s after each event where it had events, and every other method's gain and fraction of the larger bound.

    python baselines/agent_tables.py headroom out/headroom/ideal out/headroom/events ... --out docs/figures/headroom.md
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from m2r_gym.envs import LocomotionEnv, TrackEnv
from m2r_gym.evaluation.methods import ORACLES
from m2r_gym.evaluation.report import gain_text, markdown_table
from m2r_gym.learning.agent import SB3_ALGOS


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
        e = r["env_kwargs"]
        scale = str(e.get("residual_scale", default))
        kind = e.get("residual", "torque") if r["mode"] == "residual" else "—"
        config = (LocomotionEnv if r["env"] == "m2r_gym/Locomotion-v0" else TrackEnv).Config

        def option(key: str, e=e, config=config):  # the run's value, else the env's default
            return e.get(key, getattr(config, key))

        if kind == "reference":  # the action scale is reference_scale [rad] (and Track-v0's lead), not residual_scale
            lead = f", lead {option('lead_scale')} s" if config is TrackEnv.Config else ""
            scale = f"{option('reference_scale')} rad{lead}"
        if kind == "gains":  # per-joint multipliers of the adaptive law's gains
            scale = f"×2^±{option('gain_octaves')}"
        if kind == "gait":  # amplitude ×(1 ± a), phase ± rad, frequency ± octaves, offset ± rad
            scale = (f"A ±{option('amplitude_scale')}, φ ±{option('phase_scale')} rad, "
                     f"f ±{option('frequency_scale')} oct")  # fmt: skip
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


def _gain_cell(g: dict | None) -> str:
    if g is None:
        return "—"
    gain, ci = gain_text(*(float(g[k]) for k in ("gain_mean", "ci_low", "ci_high")))
    return f"{gain} ({ci})"


def _read_gains(path: Path) -> dict[tuple[str, str], dict]:
    if not path.exists():
        return {}
    with open(path) as f:
        return {(g["method"], g["reference"]): g for g in csv.DictReader(f)}


def headroom_table(outs: list[Path]) -> str:
    """Each Track-v0 ``m2r compare`` output (a condition, named by its folder): the error of the adaptive
    controller the oracles bound, each oracle's gain over it (overall and in the 1 s after events), and each
    other method's gain with its fraction of the larger overall bound (— where no bound is shown: CI low ≤ 0)."""
    rows = []
    for out in outs:
        meta = json.loads((out / "episodes.json").read_text())
        base = "adaptive_realism" if meta.get("realism") else "adaptive"
        with open(out / "results.csv") as f:
            results = {r["method"]: r for r in csv.DictReader(f)}
        gains, post = _read_gains(out / "gains.csv"), _read_gains(out / "post_event_gains.csv")
        bounds = [gains[(o, base)] for o in ORACLES if (o, base) in gains]
        shown = [b for b in bounds if float(b["ci_low"]) > 0]
        larger = max(shown, key=lambda b: float(b["gain_mean"]), default=None)
        r = results[base]
        cells = [out.name, base, f"{float(r['rms_error_mean']):.3g}"]
        cells += [_gain_cell(gains.get((o, base))) for o in ORACLES]
        cells += [_gain_cell(post.get(("adaptive_informed", base)))]
        for m in (m for m in results if m not in (*ORACLES, base)):
            g = gains.get((m, base))
            if g is None:
                continue
            share = "—" if larger is None else f"{100 * float(g['gain_mean']) / float(larger['gain_mean']):.0f} %"
            rows.append([*cells, m, _gain_cell(g), _gain_cell(post.get((m, base))), share])
        if not any(row[0] == out.name for row in rows):
            rows.append([*cells, "—", "—", "—", "—"])
    header = ["condition", "bounded controller", "its RMS error [rad]", *[f"{o} gain (95 % CI)" for o in ORACLES],
              "adaptive_informed gain, 1 s after events", "method", "gain (95 % CI)", "gain, 1 s after events",
              "fraction of the larger bound"]  # fmt: skip
    return markdown_table(header, rows, "llrrrrlrrr")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("kind", choices=("validation", "test", "headroom"))
    ap.add_argument("folders", nargs="+", type=Path,
                    help="run folders (validation) or m2r compare outputs (test, headroom)")  # fmt: skip
    ap.add_argument("--methods", nargs="+", metavar="METHOD", help="test: only these methods' rows")
    ap.add_argument("--out", type=Path, help="also write the table to this markdown file")
    args = ap.parse_args(argv)
    if args.kind == "validation":
        table = validation_table(args.folders)
    elif args.kind == "headroom":
        table = headroom_table(args.folders)
    else:
        table = test_table(args.folders, args.methods)
    print(table)
    if args.out:
        args.out.write_text(table)


if __name__ == "__main__":
    main()
