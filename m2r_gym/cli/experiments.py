"""``m2r`` commands of the experiments: paper, compare, benchmark."""

from __future__ import annotations

import argparse
from pathlib import Path

from m2r_gym.cli.arguments import add_gains_argument, add_ray_arguments
from m2r_gym.control import DEFAULT_GAINS
from m2r_gym.envs.config import RECONFIGURE_KINDS
from m2r_gym.evaluation.tasks import TASKS
from m2r_gym.search.gait import BUDGET, MODULE_BUDGET
from m2r_gym.sim.hardware import REALISM_PRESETS


def cmd_paper(args: argparse.Namespace) -> None:
    from m2r_gym.experiments.paper import run_paper

    rows = run_paper(args.out, per_count=args.per_count, seed=args.seed, duration=args.duration,
                     configs=tuple(args.configs), gains=args.gains)  # fmt: skip
    print((Path(args.out) / "results.md").read_text())
    print(f"wrote {len(rows)} rows to {Path(args.out) / 'results.csv'} with figures")


def cmd_compare(args: argparse.Namespace) -> None:
    from m2r_gym.evaluation.methods import DEFAULT_TRIALS, TRIAL_METHODS
    from m2r_gym.evaluation.protocol import Protocol
    from m2r_gym.evaluation.tasks import LOCOMOTION, TRACK, task
    from m2r_gym.experiments.compare import compare, outputs, shipped, with_module_counts
    from m2r_gym.experiments.preparation import Budgets
    from m2r_gym.learning.agent import REALISM_AGENTS, ZERO_RESIDUAL, condition_name, zero_residual_reason

    t = task(args.env)
    if t.env_id != TRACK and args.reconfigure_prob:
        raise ValueError(f"--reconfigure-prob: {t.name}'s assemblies are not reconfigured (Track-v0 only)")
    overrides = {"realism": args.realism} if args.realism else {}
    if args.gains != DEFAULT_GAINS:  # the analytic methods' own gains (and cpg's controller) from another set or file
        overrides["controller_gains"] = args.gains
    if t.env_id == TRACK and args.reconfigure_prob:
        overrides |= {"reconfigure_prob": args.reconfigure_prob, "reconfigure_kinds": tuple(args.reconfigure_kinds)}
    given = {"residual_rl": args.agent, "pure_rl": args.pure_agent, "cpg_distilled": args.student,
             "gait_rl": args.gait_agent}  # fmt: skip
    agents = {m: path for m, path in given.items() if path}
    protocol = t.protocol() if args.protocol is None else Protocol.from_yaml(args.protocol)
    protocol = with_module_counts(protocol, args.n_modules)
    trials = () if args.trials is None else tuple(args.trials) or DEFAULT_TRIALS
    if trials and t.env_id != LOCOMOTION:
        raise ValueError(f"--trials: trial episodes on the assembly are Locomotion-v0's (not {t.name}'s)")
    trial_default = ("cpg", "cpg_distilled", *TRIAL_METHODS)
    methods = tuple(args.methods) if args.methods else trial_default if trials else t.default_methods
    wrong = [m for m in methods if m not in t.methods]
    if wrong:
        raise ValueError(f"--methods: {', '.join(wrong)} not a method of {args.env} (expected some of {t.methods})")
    default = shipped(t.env_id, overrides)
    if t.env_id == TRACK and "residual_rl" in methods and not args.agent:  # a condition's agent: say which, and why
        if default["residual_rl"] == ZERO_RESIDUAL:
            print(f"residual_rl: {zero_residual_reason(condition_name(args.realism, args.reconfigure_prob))} "
                  "(--agent DIR to evaluate an agent anyway)")  # fmt: skip
        elif args.realism in REALISM_AGENTS:
            print(f"residual_rl: {default['residual_rl']}, the shipped agent trained on the {args.realism!r} "
                  "hardware (--agent DIR for another)")  # fmt: skip
        elif args.reconfigure_prob and not args.realism:
            print(f"residual_rl: {default['residual_rl']}, the shipped agent trained with payload and actuated events "
                  "(it schedules the adaptive law's gains; 2–6 modules; --agent DIR for another, e.g. "
                  "m2r_gym/agents/track_residual_transformer for any size)")  # fmt: skip
    if t.env_id == TRACK and args.realism and "pure_rl" in methods and not args.pure_agent:
        print(f"pure_rl: {default['pure_rl']}, the ideal-plant agent (none was trained on that hardware)")
    budgets = Budgets(args.oracle_trials, args.cmaes_budget, args.module_budget, args.library, trials)
    compare(args.out, t.env_id, agents, methods, protocol, overrides, budgets, use_ray=args.ray, address=args.address,
            episode_set=args.set)  # fmt: skip
    print((Path(args.out) / "results.md").read_text())
    print("wrote:\n" + "\n".join(f"  {Path(args.out) / n}" for n in outputs(t.env_id)))


def cmd_benchmark(args: argparse.Namespace) -> None:
    from m2r_gym.experiments.benchmark import BENCHMARK, CARD_OUTPUTS, benchmark

    benchmark(args.out, args.agent_set, args.quick, tuple(args.conditions or ()), args.benchmark or BENCHMARK,
              args.ray, args.address, render=args.render)  # fmt: skip
    print((Path(args.out) / "card.md").read_text())
    print("wrote:\n" + "\n".join(f"  {Path(args.out) / n}" for n in CARD_OUTPUTS))


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add the paper, compare, benchmark commands to ``sub``."""
    p = sub.add_parser("paper", help="run the paper's tracking experiments for every controller")
    p.add_argument("--out", default="out/paper", help="output folder (results.csv, results.md, figures)")
    p.add_argument("--per-count", type=int, default=4,
                   help="random held-out assemblies per module count 2-6 (distinct dynamics classes)")  # fmt: skip
    add_gains_argument(p, "the gains of every controller")
    p.add_argument("--seed", type=int, default=0, help="random seed (assemblies, mass errors)")
    p.add_argument("--duration", type=float, default=10.0, help="seconds per run")
    p.add_argument("--configs", nargs="*", default=["a", "b", "c", "double_branch"],
                   choices=["a", "b", "c", "double_branch"], help="paper configurations to run")  # fmt: skip
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser(
        "compare",
        help="the main job: analytic controllers and RL agents on the same held-out assemblies",
        description="Evaluate PD, computed torque, the adaptive controller (model-free and model-based; tuned gains, "
        "the paper's as *_paper, and those tuned with the hardware effects on as *_realism), pure RL and residual RL "
        "on the protocol's test set (configs/protocol.yaml, v3); with --env, Reach-v0's analytic controllers (and any "
        "agent given) or Locomotion-v0's gaits and agents on their own protocols. "
        "WARNING: loading an agent unpickles code from its files; pass only --agent/--pure-agent folders you trust. "
        "Without them, only the agents shipped in m2r_gym/agents/ are loaded.",
    )

    p.add_argument("--env", default="m2r_gym/Track-v0", choices=tuple(TASKS), help="the task (default: Track-v0)")
    p.add_argument("--out", default="out/compare", help="output folder")
    p.add_argument("--agent", help="residual agent folder (model.zip, vecnormalize.pkl, run.json; or an RLlib run of "
                   "baselines/train_rllib.py, docs/rllib.md); runs pickled code")  # fmt: skip
    p.add_argument("--pure-agent", help="pure-RL agent folder; runs pickled code")
    p.add_argument("--protocol", help="protocol YAML (default: configs/protocol.yaml)")
    p.add_argument("--methods", nargs="+", metavar="METHOD",
                   help="methods to evaluate; " + "; ".join(f"{t.name}: {', '.join(t.methods)} (default: "
                   f"{'all' if t.default_methods == t.methods else ', '.join(t.default_methods)})"
                   for t in TASKS.values()))  # fmt: skip
    p.add_argument("--n-modules", nargs=2, type=int, metavar=("LO", "HI"),
                   help="test-split assemblies of LO to HI modules instead of the protocol's module counts (same "
                   "seeds per count), e.g. 7 10: zero-shot on sizes no agent trained on")  # fmt: skip
    p.add_argument("--reconfigure-prob", type=float, default=0.0, metavar="P",
                   help="Track-v0: chance per agent step of a reconfiguration event (attaching or detaching a "
                   "module), on the episode seed's schedule (the same events for every method)")  # fmt: skip
    p.add_argument("--reconfigure-kinds", nargs="+", choices=RECONFIGURE_KINDS, default=["payload"], metavar="KIND",
                   help=f"what the events attach and detach: {' or '.join(RECONFIGURE_KINDS)} modules (actuated: "
                   "joints appear and vanish mid-episode)")  # fmt: skip
    add_gains_argument(
        p,
        "the gains of the analytic methods without a suffix (pd, adaptive, ...) and of cpg's "
        "controller; best_analytic is chosen on this set's tuning studies",
    )
    p.add_argument("--realism", choices=tuple(REALISM_PRESETS),
                   help="a hardware preset for every method (paper: control and sensor delays, encoders, "
                   "motor limits, compliant connectors; docs/envs.md)")  # fmt: skip
    p.add_argument("--cmaes-budget", type=int, default=BUDGET,
                   help="Locomotion-v0: CMA-ES evaluations per test assembly for cpg_cmaes")  # fmt: skip
    p.add_argument("--module-budget", type=int, default=MODULE_BUDGET,
                   help="Locomotion-v0: CMA-ES evaluations per test assembly for cpg_cmaes_modules")  # fmt: skip
    p.add_argument("--oracle-trials", type=int, metavar="N",
                   help="Track-v0: trials of adaptive_oracle_gains's per-assembly tuning (default: m2r tune's "
                   "80)")  # fmt: skip
    p.add_argument("--set", choices=("test", "validation"), default="test",
                   help="the protocol's set: test (once per shipped agent) or validation (train-split assemblies, "
                   "for development)")  # fmt: skip
    p.add_argument("--trials", nargs="*", type=int, metavar="K",
                   help="Locomotion-v0: trial budgets (default without numbers: 0 1 2 4 8 16 32): the trial methods "
                   "(trials_random, trials_repertoire, trials_cmaes, trials_cmaes_student, trials_ite; the default "
                   "methods with --trials, beside cpg and cpg_distilled) run K trial episodes on each assembly, then "
                   "commit to the fastest gait; writes trials.csv, trials_summary.csv, trials.png")  # fmt: skip
    p.add_argument("--student", metavar="DIR",
                   help="Locomotion-v0: the gait student of cpg_distilled (default: the shipped one; "
                   "baselines/distill.py)")  # fmt: skip
    p.add_argument("--gait-agent", metavar="DIR",
                   help="Locomotion-v0: the agent of gait_rl (default: the shipped one; baselines/train.py with "
                   "--env-kwargs residual:gait gait_student:DIR)")  # fmt: skip
    p.add_argument("--library", metavar="PATH",
                   help="Locomotion-v0: the expert library of cpg_nearest (default: the shipped one; m2r "
                   "experts)")  # fmt: skip
    add_ray_arguments(p, "spread the episodes over Ray workers (a local Ray unless --address); the same results as "
                      "without (docs/scaling.md; needs pip install \"m2r_gym[ray]\")")  # fmt: skip
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("benchmark", help="the benchmark card: every condition and method, normalised between the "
                       "analytic baseline (0) and the oracle (1)",
                       description="Run every condition of the benchmark file (configs/benchmark.yaml) with m2r "
                       "compare's evaluation into OUT/<condition>/, then write card.md, card.csv and card.png "
                       "(docs/benchmark.md). A finished condition is reused; an OUT of another benchmark version "
                       "is refused. Loading an agent unpickles code: pass only --agent-set folders you "
                       "trust.")  # fmt: skip
    p.add_argument("--out", default="out/benchmark", help="output folder")
    p.add_argument("--agent-set", metavar="DIR",
                   help="your agents beside the shipped ones: DIR with a run.json (baselines/train.py's) or a "
                   "model.zip with agent.yaml (your own SB3/SBX script's; docs/benchmark.md), one agent for every "
                   "condition of its env, or DIR/<condition>/ folders (one per condition)")  # fmt: skip
    p.add_argument("--quick", action="store_true",
                   help="a reduced protocol (the smallest and largest module counts, 1 s episodes, tiny searches): "
                   "a smoke run in minutes, not a result")  # fmt: skip
    p.add_argument("--conditions", nargs="+", metavar="NAME", help="only these conditions (default: all)")
    p.add_argument("--render", action="store_true",
                   help="run nothing: write the card again from the conditions' stored outputs in OUT (each must "
                   "hold its finished run of this benchmark file)")  # fmt: skip
    p.add_argument("--benchmark", metavar="FILE", help="benchmark file (default: configs/benchmark.yaml)")
    add_ray_arguments(p, "spread each condition's episodes over Ray workers")
    p.set_defaults(func=cmd_benchmark)
