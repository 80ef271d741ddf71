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
import csv
import json
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path

import numpy as np

from m2r_gym.evaluation.tasks import LOCOMOTION, TRACK

ROOT = Path(__file__).resolve().parents[1]
ARCHITECTURES = {"transformer": "configs/ppo_transformer.yml", "gnn": "configs/ppo_gnn.yml", "mlp": "configs/ppo.yml"}
SEEDS = (0, 1, 2)
STEPS = 200_000
VAL_FREQ = 40_000
EVENTS = 0.02  # reconfiguration events per agent step, in training, validation and evaluation (c)
ENV_KWARGS = (f"reconfigure_prob:{EVENTS}", "max_dof:9", "max_modules:10")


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


# (a), (b), (c): evaluation name → (module counts, events per step, title)
CONDITIONS = {
    "test": (None, 0.0, "(a) protocol v2 test set, 2–6 modules"),
    "sizes": ((7, 10), 0.0, "(b) zero-shot on 7–10 modules (test split)"),
    "events": (None, EVENTS, f"(c) test set with reconfiguration events ({EVENTS} per step)"),
}


def agents(runs: Path, final: bool = False) -> dict[str, Path]:
    """``"<arch>_s<seed>"`` → the run's validation-selected agent (``final``: its last checkpoint), for every
    finished Track-v0 run of the study."""
    folders = {f"{a}_s{s}": runs / f"{a}_s{s}" for a in ARCHITECTURES for s in SEEDS}
    finished = {name: run for name, run in folders.items() if (run / "best" / "run.json").exists()}
    return {name: run if final else run / "best" for name, run in finished.items()}


def evaluate(job: tuple[str, Path, Path]) -> Path:
    """``m2r compare --methods adaptive residual_rl --agent AGENT`` under one condition."""
    from m2r_gym.evaluation.protocol import default_protocol
    from m2r_gym.experiments.compare import compare, with_module_counts

    condition, agent, out = job
    n_modules, events, _ = CONDITIONS[condition]
    if not (out / "episodes.json").exists():
        compare(out, TRACK, {"residual_rl": agent}, ("adaptive", "residual_rl"),
                with_module_counts(default_protocol(), n_modules), {"reconfigure_prob": events} if events else {},
                progress=False)  # fmt: skip
    return out


def evaluate_locomotion(job: tuple[Path, Path, tuple[int, int] | None]) -> Path:
    """``m2r compare --env m2r_gym/Locomotion-v0 --methods cpg residual_rl --agent AGENT [--n-modules ...]``."""
    from m2r_gym.evaluation.protocol import default_protocol
    from m2r_gym.experiments.compare import compare, with_module_counts

    agent, out, n_modules = job
    if not (out / "episodes.json").exists():
        p = with_module_counts(default_protocol(LOCOMOTION), n_modules)
        compare(out, LOCOMOTION, {"residual_rl": agent}, ("cpg", "residual_rl"), p, progress=False)
    return out


def pooled_errors(evals: dict[str, Path]) -> tuple[dict[str, np.ndarray], np.ndarray, dict[str, dict]]:
    """The per-episode errors of every evaluated agent, the adaptive controller's (the same episodes in every
    evaluation: checked), each architecture's seed average, the strata, and each agent's episodes.json."""
    metas = {name: json.loads((out / "episodes.json").read_text()) for name, out in evals.items()}
    first = next(iter(metas.values()))
    adaptive = np.array(first["rms_error"]["adaptive"])
    errors = {"adaptive": adaptive}
    for name, meta in metas.items():
        if not np.array_equal(np.array(meta["rms_error"]["adaptive"]), adaptive):
            raise ValueError(f"{name}: its evaluation ran other episodes than the others")
        errors[name] = np.array(meta["rms_error"]["residual_rl"])
    for arch in ARCHITECTURES:
        seeds = [errors[n] for n in metas if n.startswith(f"{arch}_s")]
        if seeds:  # the architecture, seeds averaged episode by episode: its expected error over seeds
            errors[arch] = np.mean(seeds, axis=0)
    strata = np.array([a["n_modules"] for a in first["assemblies"]])
    return errors, strata, metas


def study_tables(runs: Path, evaluations: Path, final: bool = False) -> tuple[str, list[dict]]:
    """The study's markdown (one table per condition, training throughput) and its gain rows (``final``:
    of the runs' last checkpoints)."""
    from m2r_gym.evaluation import statistics
    from m2r_gym.evaluation.protocol import default_protocol
    from m2r_gym.evaluation.report import gain_text, markdown_table

    boot = default_protocol().bootstrap
    found = agents(runs, final)
    text, all_gains = [], []
    for condition, (_, events, title) in CONDITIONS.items():
        evals = {n: evaluations / condition / n for n in found}
        evals = {n: out for n, out in evals.items() if (out / "episodes.json").exists()}
        if not evals:
            continue
        errors, strata, metas = pooled_errors(evals)
        archs = [a for a in ARCHITECTURES if a in errors]
        pairs = [(n, "adaptive") for n in (*evals, *archs)]
        pairs += [(a, "mlp") for a in archs if a != "mlp" and "mlp" in errors]
        gains = {(g["method"], g["reference"]): g for g in statistics.gains(errors, strata, pairs, **boot)}
        summary = statistics.summarize(errors, strata, **boot)
        header = ["agent", "checkpoint step", "mean RMS error [rad] (95 % CI)", "gain vs adaptive (95 % CI)"]
        if events:
            header += ["RMS error 1 s after an event [rad]", "unstable episodes"]
        rows = []
        for name in ("adaptive", *evals, *archs):
            mean = summary[name]["mean"]
            g = gains.get((name, "adaptive"))
            gain = "—" if g is None else "{} ({})".format(*gain_text(g["gain_mean"], g["ci_low"], g["ci_high"]))
            cells = [name if name in evals or name == "adaptive" else f"**{name}** (seeds averaged)",
                     json.loads((found[name] / "run.json").read_text())["steps"] if name in found else "—",
                     f"{mean.value:.3g} ({mean.ci_low:.3g} … {mean.ci_high:.3g})", gain]  # fmt: skip
            if events:
                cells += _event_cells(name, metas)
            rows.append(cells)
        text += [f"### {title}", "", markdown_table(header, rows), ""]
        versus = [g for (m, r), g in gains.items() if r == "mlp"]
        text += [f"- {g['method']} vs mlp: " + "{} (95 % CI {})".format(*gain_text(g["gain_mean"], g["ci_low"],
                 g["ci_high"])) for g in versus]  # fmt: skip
        text.append("")
        all_gains += [{"condition": condition, **g} for g in gains.values()]
    text += ["### Training throughput (env steps per wall-clock second over the whole run, validation included)",
             "", markdown_table(["run", "steps", "wall time [s]", "steps/s"], _throughput(runs)), ""]  # fmt: skip
    return "\n".join(text), all_gains


def _event_cells(name: str, metas: dict[str, dict]) -> list[str]:
    """Post-event error and unstable count of an agent, of the adaptive controller, or of an architecture's seeds."""
    sources = ([(next(iter(metas.values())), "adaptive")] if name == "adaptive" else
               [(metas[name], "residual_rl")] if name in metas else
               [(m, "residual_rl") for n, m in metas.items() if n.startswith(f"{name}_s")])  # fmt: skip
    post = [v for meta, key in sources for row in meta["post_event_rms"][key] for v in row if v == v]  # not NaN
    unstable = sum(u for meta, key in sources for row in meta["unstable"][key] for u in row)
    return [f"{np.mean(post):.3g}" if post else "—", str(unstable)]


def _throughput(runs: Path) -> list[list]:
    rows = []
    for run in sorted(p for p in runs.glob("*_s*") if (p / "run.json").exists()):
        r = json.loads((run / "run.json").read_text())
        rows.append([run.name, r["steps"], r["wall_time_s"], f"{r['steps'] / r['wall_time_s']:.0f}"])
    return rows


def plot_gains(gains: list[dict], path: Path) -> None:
    """Gain over the adaptive controller per condition: each architecture (seeds averaged, 95 % CI) and its seeds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = [c for c in CONDITIONS if any(g["condition"] == c for g in gains)]
    fig, axes = plt.subplots(1, len(shown), figsize=(3.8 * len(shown), 3.6), squeeze=False)
    axes = axes[0]
    for ax, condition in zip(axes, shown, strict=True):
        title = CONDITIONS[condition][2]
        rows = {g["method"]: g for g in gains if g["condition"] == condition and g["reference"] == "adaptive"}
        for x, arch in enumerate(a for a in ARCHITECTURES if a in rows):
            g = rows[arch]
            ax.errorbar(x, 100 * g["gain_mean"], yerr=[[100 * (g["gain_mean"] - g["ci_low"])],
                        [100 * (g["ci_high"] - g["gain_mean"])]], fmt="o", capsize=5, color=f"C{x}")  # fmt: skip
            seeds = [100 * v["gain_mean"] for n, v in rows.items() if n.startswith(f"{arch}_s")]
            ax.scatter([x + 0.15] * len(seeds), seeds, marker="x", color=f"C{x}", alpha=0.6)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xticks(range(len([a for a in ARCHITECTURES if a in rows])), [a for a in ARCHITECTURES if a in rows])
        ax.set_title(title.replace(" (", "\n("), fontsize=9)
    axes[0].set_ylabel("gain over tuned adaptive [%]")
    fig.suptitle("Residual agents by architecture: seeds averaged (o, 95 % CI) and each seed (x)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cmd_report(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    suffix = "_final" if args.final else ""
    evaluations = args.runs / f"evaluations{suffix}"
    found = agents(args.runs, args.final)
    jobs = [(c, agent, evaluations / c / name) for c in args.conditions for name, agent in found.items()]
    locomotion = args.runs / "locomotion_transformer_s0"
    loco_jobs = []
    if (locomotion / "best" / "run.json").exists():
        agent = locomotion if args.final else locomotion / "best"
        loco_jobs = [(agent, evaluations / f"locomotion_{k}", n) for k, n in (("test", None), ("sizes", (7, 10)))]
    with ProcessPoolExecutor(args.jobs) as pool:
        list(tqdm(pool.map(evaluate, jobs), total=len(jobs), desc="m2r compare per agent and condition"))
        list(tqdm(pool.map(evaluate_locomotion, loco_jobs), total=len(loco_jobs), desc="locomotion"))
    text, gains = study_tables(args.runs, evaluations, args.final)
    for _, out, _ in loco_jobs:
        text += f"\n### Locomotion-v0, Transformer residual agent (seed 0) over the CPG gait, {out.name}\n\n"
        text += (out / "results.md").read_text()
    args.out.mkdir(parents=True, exist_ok=True)
    study, table, plot = (args.out / f"{name}{suffix}.{ext}" for name, ext in (("study", "md"), ("gains", "csv"),
                                                                               ("gains", "png")))  # fmt: skip
    study.write_text(text)
    with open(table, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["condition", "method", "reference", "gain_mean", "ci_low", "ci_high"],
                                extrasaction="ignore")  # fmt: skip
        writer.writeheader()
        writer.writerows(gains)
    plot_gains(gains, plot)
    print(text)
    print(f"wrote {study}, {table}, {plot}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("train", help="train every agent of the study (skips runs already finished)")
    p.add_argument("--out", type=Path, default=ROOT / "runs" / "arch", help="runs folder")
    p.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    p.add_argument("--jobs", type=int, default=2, help="runs at once (each takes one core)")
    p.add_argument("--locomotion", action="store_true", help="also the Transformer agent on Locomotion-v0 (seed 0)")
    p.set_defaults(func=cmd_train)
    p = sub.add_parser("report", help="evaluate every selected agent under (a), (b), (c); write the study tables")
    p.add_argument("--runs", type=Path, default=ROOT / "runs" / "arch", help="runs folder of `train`")
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "architectures", help="output folder")
    p.add_argument("--jobs", type=int, default=2, help="evaluations at once")
    p.add_argument("--conditions", nargs="+", choices=tuple(CONDITIONS), default=list(CONDITIONS),
                   help="which of (a) test, (b) sizes, (c) events to evaluate")  # fmt: skip
    p.add_argument("--final", action="store_true",
                   help="the runs' last checkpoints, not the validation-selected ones (what training did)")  # fmt: skip
    p.set_defaults(func=cmd_report)
    args = ap.parse_args(argv)
    args.func(args)


if __name__ == "__main__":
    main()
