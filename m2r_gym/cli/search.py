"""``m2r`` commands that search: gait, experts, tune."""

from __future__ import annotations

import argparse

from m2r_gym.cli.arguments import add_gains_argument, add_ray_arguments, out_file
from m2r_gym.control import CONTROLLERS
from m2r_gym.robot.assembly import Assembly
from m2r_gym.search.experts import DRAW_SEED, ENV
from m2r_gym.search.gait import BUDGET, MODULE_BUDGET
from m2r_gym.search.tune import DEFAULT_OUT, MAX_TORQUE_RATE, TRIALS
from m2r_gym.sim.hardware import REALISM_PRESETS


def cmd_gait(args: argparse.Namespace) -> None:
    import dataclasses

    from m2r_gym.search.gait import search_gait

    asm = Assembly.load(args.assembly)
    gait, summary = search_gait(asm, args.budget, args.episodes, seed=args.seed)
    print(f"gait for {args.assembly}: {dataclasses.asdict(gait)}")
    speed, start = summary["forward_speed"], summary["start_forward_speed"]
    print(f"mean forward speed {speed:.4f} m/s over {args.episodes} search episode(s) (the shipped gait: "
          f"{start:.4f}) after {summary['evaluations']} evaluations")  # fmt: skip


def cmd_experts(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    from m2r_gym.search.experts import build_library, speed_table

    if args.env != ENV:
        raise ValueError(f"--env: the expert library is of {ENV}'s gaits, got {args.env!r}")
    bars = []

    def progress(done: int, total: int):
        bars.append(tqdm(total=total, initial=done, desc=f"per-module gait searches ({args.budget} evaluations)"))
        return bars[0].update

    experts = build_library(args.out, args.assemblies, args.budget, args.episodes, args.seed, use_ray=args.ray,
                            address=args.address, progress=progress)  # fmt: skip
    for bar in bars:
        bar.close()
    print(speed_table(experts))
    print(f"wrote {args.out} ({len(experts)} experts)")


def cmd_tune(args: argparse.Namespace) -> None:
    import dataclasses

    from m2r_gym.control import ControllerConfig, controller_config
    from m2r_gym.search.tune import score, tune_controllers, tuning_table, with_gains

    if args.controller == "cpg":
        from m2r_gym.search.tune import tune_gait, write_gait

        if args.evaluate is not None:
            raise ValueError("--evaluate: scores controller gains; for a gait use m2r gait ASM.json")
        if args.realism is not None:
            raise ValueError("--realism: m2r tune cpg tunes the gait on the ideal plant only (the controllers' "
                             "gains can be tuned with the hardware on)")  # fmt: skip
        gait, study = tune_gait(args.trials, args.seed)
        out = write_gait(gait, study, args.out or DEFAULT_OUT["cpg"])
        print(f"gait {gait}: mean forward speed {study['forward_speed']:.4f} m/s on the tuning set (the default start: "
              f"{study['start_forward_speed']:.4f}), success rate {study['success_rate']:.2f}")  # fmt: skip
        print(f"wrote {out}")
        return
    if args.evaluate is not None:
        if args.controller == "all":
            raise ValueError("--evaluate: name one controller, not 'all'")
        values = {}
        for item in args.evaluate:
            key, sep, text = item.partition("=")
            try:
                values[key] = float(text) if sep else None
            except ValueError:
                raise ValueError(f"--evaluate: expected NAME=NUMBER, got {item!r}") from None
            if values[key] is None:
                raise ValueError(f"--evaluate: expected NAME=NUMBER, got {item!r}")
        config = with_gains(controller_config(args.gains), args.controller, values)
        s = score(args.controller, config, realism=args.realism)
        gains = dataclasses.asdict(config.gains(args.controller))
        print(f"- {args.controller} {gains}: mean RMS error {s.rms_error:.6f} rad on the tuning set, worst RMS torque "
              f"rate {s.max_torque_rate:.1f} N·m/s, {s.unstable} unstable episodes")  # fmt: skip
        return
    names = CONTROLLERS if args.controller == "all" else (args.controller,)
    out = args.out or DEFAULT_OUT["realism" if args.realism else "controllers"]
    limit = args.max_torque_rate
    if limit is None and args.realism is None:
        limit = MAX_TORQUE_RATE
    tune_controllers(names, out, args.trials, args.seed, limit, realism=args.realism, gains=args.gains)
    print("\n" + tuning_table(ControllerConfig.from_yaml(out)))
    print(f"wrote {out}")


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add the gait, experts, tune commands to ``sub``."""
    p = sub.add_parser("gait", help="search a gait for one assembly with CMA-ES (Locomotion-v0's upper reference)")
    p.add_argument("assembly", help="assembly file (.json or .yaml)")
    p.add_argument("--budget", type=int, default=BUDGET, help="evaluations (each --episodes 10 s episodes)")
    p.add_argument("--episodes", type=int, default=1, help="search episodes per evaluation")
    p.add_argument("--seed", type=int, default=0, help="CMA-ES seed")
    p.set_defaults(func=cmd_gait)

    p = sub.add_parser("experts", help="the expert library: a per-module gait searched for each of N training "
                       "assemblies (JSON Lines; resumable)", description="Search a per-module gait (an amplitude "
                       "and a phase per module, the frequency; CMA-ES) for each of N training-split assemblies of "
                       "3-8 modules, appending each to --out as it finishes: a rerun skips the finished ones "
                       "(docs/experts.md).")  # fmt: skip
    p.add_argument("--env", default=ENV, help="the env whose gaits are searched (Locomotion-v0 only)")
    p.add_argument("--assemblies", type=int, default=300, help="how many assemblies (the module counts take turns)")
    p.add_argument("--budget", type=int, default=MODULE_BUDGET, help="CMA-ES evaluations per assembly")
    p.add_argument("--episodes", type=int, default=1, help="search episodes per evaluation")
    p.add_argument("--seed", type=int, default=DRAW_SEED, help="seed of the assembly draw")
    p.add_argument("--out", required=True, help="the library file (.jsonl); appended to, never overwritten")
    add_ray_arguments(p, "one Ray task per assembly (a local Ray unless --address)")
    p.set_defaults(func=cmd_experts)

    p = sub.add_parser("tune", help="tune the analytic controllers' gains, the same Optuna budget for each",
                       description="Tune gains on the protocol's tuning set (train split): objective the mean RMS "
                       "error, trials that chatter or blow up are infeasible (docs/tuning.md).")  # fmt: skip
    p.add_argument("controller", choices=(*CONTROLLERS, "all", "cpg"),
                   help="which controller (all: every one; cpg: Locomotion-v0's gait)")  # fmt: skip
    p.add_argument("--trials", type=int, default=TRIALS, help="Optuna trials per controller")
    p.add_argument("--seed", type=int, default=0, help="sampler seed (the same for every controller)")
    p.add_argument("--max-torque-rate", type=float,
                   help=f"chattering limit: RMS rate of change of the 1 kHz command [N·m/s] (default "
                   f"{MAX_TORQUE_RATE}; with --realism the paper gains' own rate on the same episodes)")  # fmt: skip
    p.add_argument("--out", type=out_file(".yaml", ".yml"),
                   help=f"YAML file to write, any command's --gains FILE (default in the working directory: "
                   f"{DEFAULT_OUT['controllers']}, with --realism {DEFAULT_OUT['realism']}, cpg: "
                   f"{DEFAULT_OUT['cpg']}); an existing one keeps its other controllers")  # fmt: skip
    p.add_argument("--evaluate", nargs="+", metavar="NAME=VALUE",
                   help="score these gains on the tuning set instead of tuning (others from --gains)")  # fmt: skip
    add_gains_argument(p, "the gains --evaluate starts from, and those a new --out file gets for the controllers "
                       "not tuned")  # fmt: skip
    p.add_argument("--realism", choices=tuple(REALISM_PRESETS),
                   help=f"tune (or --evaluate) with this hardware preset on (default out: "
                   f"{DEFAULT_OUT['realism']})")  # fmt: skip
    p.set_defaults(func=cmd_tune)
