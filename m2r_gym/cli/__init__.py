"""The ``m2r`` command line: ``m2r COMMAND --help`` for each command."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from m2r_gym import __version__
from m2r_gym.envs.config import RECONFIGURE_KINDS
from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.params import ModuleParams, default_params
from m2r_gym.sim.hardware import REALISM_PRESETS
from m2r_gym.tools.bench import SUITES


class _HelpFormatter(argparse.HelpFormatter):
    """Help that ends each option's line with its default (not where it is ``None``, which the help text
    explains, nor a flag's ``False``); list defaults as they are typed (``2 6``, not ``(2, 6)``)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text, default = action.help or "", action.default
        if default is None or default is False or default == argparse.SUPPRESS or "%(default)" in text:
            return text
        if not action.option_strings and action.nargs not in ("?", "*"):
            return text  # a required positional argument has no default
        shown = " ".join(map(str, default)) if isinstance(default, (list, tuple)) else str(default)
        return f"{text} (default: {shown.replace('%', '%%')})"


class _Parser(argparse.ArgumentParser):
    """An argument parser (and, through ``add_subparsers``, every subcommand's) with :class:`_HelpFormatter`."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)


def out_file(*suffixes: str) -> Callable[[str], str]:
    """An argparse ``type`` for an output file of one of ``suffixes`` (``".png"``): another is a usage error
    before any work is done, naming the suffixes."""

    def check(path: str) -> str:
        if not path.lower().endswith(suffixes):
            raise argparse.ArgumentTypeError(f"expected a {' or '.join(suffixes)} file, got {path!r}")
        return path

    return check


def _load_params(path: str | None) -> ModuleParams:
    return default_params() if path is None else ModuleParams.from_yaml(path)


def cmd_sample(args: argparse.Namespace) -> None:
    from m2r_gym.robot.sampling import sample_assembly

    asm = sample_assembly(
        np.random.default_rng(args.seed),
        n_modules=tuple(args.n_modules),
        branching=not args.chain,
        locked_terminal=args.locked_terminal,
    )
    if args.out:
        asm.save(args.out)
        print(f"wrote {args.out}  ({asm.n_modules} modules, hash {asm.canonical_hash()})")
    else:
        print(asm.to_json(indent=2))


def cmd_show(args: argparse.Namespace) -> None:
    from m2r_gym.sim.render import display_pose, save_figure

    asm = Assembly.load(args.assembly)
    params = _load_params(args.params)
    if args.q is None:
        q, pose = display_pose(asm, params)
    else:
        q = np.asarray(args.q, dtype=float)
        pose = "q = [" + ", ".join(f"{v:g}" for v in q) + "] rad (--q)"
    title = f"{Path(args.assembly).name}: {asm.n_modules} modules, hash {asm.canonical_hash()}"
    path = save_figure(asm, q, pose, args.out, args.width, args.height, params, title)
    print(f"wrote {path}")


def cmd_export(args: argparse.Namespace) -> None:
    from m2r_gym.sim.model import export_mjcf

    path = export_mjcf(Assembly.load(args.assembly), args.out, _load_params(args.params), base=args.base)
    print(f"wrote {path}  (open with: python -m mujoco.viewer --mjcf {path})")


def cmd_enumerate(args: argparse.Namespace) -> None:
    from m2r_gym.robot.sampling import count_assemblies

    if not args.classes:
        print("| modules | distinct assemblies |\n|---:|---:|")
        for n in range(1, args.max_n + 1):
            print(f"| {n} | {count_assemblies(n)} |", flush=True)
        return
    from m2r_gym.dynamics.classes import class_counts

    print("| modules | joints | assemblies | dynamics classes | of them test |\n|---:|---|---:|---:|---:|")
    for n in range(2, args.max_n + 1):
        for locked in (False, True):
            c = class_counts(n, locked_leaf=locked)
            joints = f"{n - 1} (a leaf locked)" if locked else f"{n}"
            print(f"| {n} | {joints} | {c['assemblies']} | {c['classes']} | {c['test_classes']} |", flush=True)


def cmd_demo(args: argparse.Namespace) -> None:
    import mujoco
    from tqdm import tqdm

    from m2r_gym.robot.sampling import sample_assembly
    from m2r_gym.sim.model import build_model
    from m2r_gym.sim.render import contact_sheet, display_pose, render_assembly, save_figure, save_png

    rng = np.random.default_rng(args.seed)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    images = []
    for i in tqdm(range(args.count), desc="sample, build, render"):
        asm = sample_assembly(rng, n_modules=(2, 8))
        model = build_model(asm)
        mujoco.mj_step(model, mujoco.MjData(model))
        asm.save(out / f"assembly_{i}.json")
        q, pose = display_pose(asm)
        title = f"assembly_{i}.json: {asm.n_modules} modules, hash {asm.canonical_hash()}"
        save_figure(asm, q, pose, out / f"assembly_{i}.png", title=title)
        images.append(render_assembly(asm, q=q, width=400, height=300))
        tqdm.write(f"assembly {i}: {asm.n_modules} modules, {model.nv} DOF, hash {asm.canonical_hash()}")
    sheet = save_png(contact_sheet(images), out / "assemblies.png")
    print(f"wrote {sheet} (the {args.count} assemblies in order) and assembly_I.json, assembly_I.png (each explained)")


def cmd_dynamics(args: argparse.Namespace) -> None:
    from m2r_gym.dynamics import generate

    dyn = generate(Assembly.load(args.assembly), _load_params(args.params), base=args.base)
    print(dyn.describe())


def cmd_paper(args: argparse.Namespace) -> None:
    from m2r_gym.experiments.paper import run_paper

    rows = run_paper(args.out, per_count=args.per_count, seed=args.seed, duration=args.duration,
                     configs=tuple(args.configs), gains=args.gains)  # fmt: skip
    print((Path(args.out) / "results.md").read_text())
    print(f"wrote {len(rows)} rows to {Path(args.out) / 'results.csv'} with figures")


def cmd_video(args: argparse.Namespace) -> None:
    import imageio.v2 as imageio

    from m2r_gym.envs import ENV_IDS, TASKS, VARIANTS, AnalyticBaseline

    if args.env_id not in (*ENV_IDS, *VARIANTS):
        raise ValueError(f"ENV_ID: expected one of {(*ENV_IDS, *VARIANTS)}, got {args.env_id!r}")
    task, options = VARIANTS.get(args.env_id, (args.env_id, {}))
    # the env's class, not gym.make: any --seconds, the env ends the episode itself (no TimeLimit to disagree)
    sizes = {} if args.n_modules is None else {"n_modules": tuple(args.n_modules)}
    env = TASKS[task][0](**{**options, **sizes, "render_mode": "rgb_array", "width": args.width,
                            "height": args.height, "episode_seconds": args.seconds})  # fmt: skip
    policy = AnalyticBaseline(env)
    obs, info = env.reset(seed=args.seed)
    frames = [env.render()]
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        frames.append(env.render())
        done = terminated or truncated
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    imageio.mimwrite(out, frames, fps=env.config.control_hz)
    print(f"wrote {out}: {len(frames)} frames of the analytic baseline on {info['assembly']}")


def cmd_soak(args: argparse.Namespace) -> None:
    import json

    from m2r_gym.tools.soak import run_soak

    result = run_soak(args.steps, args.processes, args.seed)
    print(json.dumps(result, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    if result["crashes"] or result["nonfinite_obs"]:
        raise RuntimeError(
            f"soak failed: {result['crashes']} crashes, {result['nonfinite_obs']} non-finite observations"
        )


def cmd_compare(args: argparse.Namespace) -> None:
    from m2r_gym.evaluation.episodes import METHODS
    from m2r_gym.evaluation.locomotion import LOCOMOTION_METHODS
    from m2r_gym.evaluation.protocol import PROTOCOLS, Protocol, default_protocol
    from m2r_gym.experiments.compare import (
        DEFAULT_METHODS,
        LOCOMOTION,
        LOCOMOTION_OUTPUTS,
        OUTPUTS,
        compare,
        compare_locomotion,
        with_module_counts,
    )
    from m2r_gym.learning.agent import LOCOMOTION_AGENTS, REALISM_AGENTS, shipped_agents

    if args.env not in PROTOCOLS:
        raise ValueError(f"--env: expected one of {tuple(PROTOCOLS)}, got {args.env!r}")
    locomotion = args.env == LOCOMOTION
    shipped = LOCOMOTION_AGENTS if locomotion else shipped_agents(args.realism, args.reconfigure_prob)
    agents = {"residual_rl": args.agent or shipped["residual_rl"], "pure_rl": args.pure_agent or shipped["pure_rl"]}
    if locomotion:
        agents["cpg_distilled"] = args.student or shipped["cpg_distilled"]
        agents["gait_rl"] = args.gait_agent or shipped["gait_rl"]
    protocol = default_protocol(args.env) if args.protocol is None else Protocol.from_yaml(args.protocol)
    protocol = with_module_counts(protocol, args.n_modules)
    if locomotion and args.reconfigure_prob:
        raise ValueError("--reconfigure-prob: Locomotion-v0's free-base assemblies are not reconfigured")
    valid = LOCOMOTION_METHODS if locomotion else METHODS
    methods = tuple(args.methods) if args.methods else (LOCOMOTION_METHODS if locomotion else DEFAULT_METHODS)
    wrong = [m for m in methods if m not in valid]
    if wrong:
        raise ValueError(f"--methods: {', '.join(wrong)} not a method of {args.env} (expected some of {valid})")
    workers = {"use_ray": args.ray, "address": args.address, "episode_set": args.set}
    if not locomotion and "residual_rl" in methods and not args.agent:  # a condition's agent: say which, and why
        if args.realism in REALISM_AGENTS:
            print(f"residual_rl: {agents['residual_rl']}, the shipped agent trained on the {args.realism!r} "
                  "hardware (--agent DIR for another)")  # fmt: skip
        elif args.reconfigure_prob and not args.realism:
            print(f"residual_rl: {agents['residual_rl']}, the shipped agent trained with payload and actuated events "
                  "(it schedules the adaptive law's gains; 2–6 modules; --agent DIR for another, e.g. "
                  "m2r_gym/agents/track_residual_transformer for any size)")  # fmt: skip
    if not locomotion and args.realism and "pure_rl" in methods and not args.pure_agent:
        print(f"pure_rl: {agents['pure_rl']}, the ideal-plant agent (none was trained on that hardware)")
    if locomotion:
        compare_locomotion(args.out, agents, methods, protocol, budget=args.cmaes_budget, realism=args.realism,
                           module_budget=args.module_budget, library=args.library, **workers)  # fmt: skip
    else:
        compare(args.out, agents, methods=methods, protocol=protocol, reconfigure_prob=args.reconfigure_prob,
                reconfigure_kinds=tuple(args.reconfigure_kinds), realism=args.realism, oracle_trials=args.oracle_trials,
                **workers)  # fmt: skip
    print((Path(args.out) / "results.md").read_text())
    print("wrote:\n" + "\n".join(f"  {Path(args.out) / n}" for n in (LOCOMOTION_OUTPUTS if locomotion else OUTPUTS)))


def cmd_benchmark(args: argparse.Namespace) -> None:
    from m2r_gym.experiments.benchmark import BENCHMARK, CARD_OUTPUTS, benchmark

    benchmark(args.out, args.agent_set, args.quick, tuple(args.conditions or ()), args.benchmark or BENCHMARK,
              args.ray, args.address)  # fmt: skip
    print((Path(args.out) / "card.md").read_text())
    print("wrote:\n" + "\n".join(f"  {Path(args.out) / n}" for n in CARD_OUTPUTS))


def cmd_sweep(args: argparse.Namespace) -> None:
    from m2r_gym.tools.sweep import run_sweep, sweep_markdown

    rows = run_sweep(args.config, args.out, args.address, args.max_concurrent)
    print(sweep_markdown(rows))
    print(f"wrote {', '.join(str(Path(args.out) / n) for n in ('sweep.csv', 'sweep.md', 'sweep.json'))}")
    failed = [r["trial"] for r in rows if r["status"] != "TERMINATED"]
    if failed:
        raise RuntimeError(f"{len(failed)} of {len(rows)} trials did not finish: {', '.join(failed)} (their errors: "
                           f"{Path(args.out) / 'tune' / 'TRIAL' / 'error.txt'})")  # fmt: skip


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

    from m2r_gym.search.experts import ENV, build_library, speed_table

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

    from m2r_gym.control import CONTROLLERS, ControllerConfig, controller_config
    from m2r_gym.control.config import GAIN_SETS
    from m2r_gym.search.tune import MAX_TORQUE_RATE, score, tune_controllers, tuning_table, with_gains

    if args.controller == "cpg":
        from m2r_gym.control.cpg import GAIT_CONFIG
        from m2r_gym.search.tune import tune_gait, write_gait

        if args.evaluate is not None:
            raise ValueError("--evaluate: scores controller gains; for a gait use m2r gait ASM.json")
        if args.realism is not None:
            raise ValueError("--realism: m2r tune cpg tunes the gait on the ideal plant only (the controllers' "
                             "gains can be tuned with the hardware on)")  # fmt: skip
        gait, study = tune_gait(args.trials, args.seed)
        out = write_gait(gait, study, GAIT_CONFIG if args.out is None else args.out)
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
    if args.out is None:
        args.out = GAIN_SETS["tuned_realism" if args.realism else "tuned"]
    limit = args.max_torque_rate
    if limit is None and args.realism is None:
        limit = MAX_TORQUE_RATE
    tune_controllers(names, args.out, args.trials, args.seed, limit, realism=args.realism)
    print("\n" + tuning_table(ControllerConfig.from_yaml(args.out)))
    print(f"wrote {args.out}")


def cmd_bench(args: argparse.Namespace) -> None:
    from m2r_gym.tools.bench import run

    run(args.suite, quick=args.quick, json_path=args.json, plot=args.plot, sizes=args.sizes,
        markdown_path=args.markdown, baseline=args.baseline, update=args.update)  # fmt: skip


def cmd_docs(args: argparse.Namespace) -> None:
    from m2r_gym.tools import docsync

    paths = args.paths or None
    if args.write:
        changed = docsync.write(paths)
        print("\n".join(f"wrote {p}" for p in changed) or "generated blocks already up to date")
    mismatches = docsync.check(paths)
    for m in mismatches:
        print(m)
    if mismatches:
        raise RuntimeError(f"generated blocks out of date: {len(mismatches)} (run m2r docs --write)")
    print("generated blocks match their sources (docs/benchmarks.json, ...)")


def add_ray_arguments(p: argparse.ArgumentParser, what: str) -> None:
    """``--ray`` (``what`` it does) and ``--address``, as every command that can use Ray workers has them."""
    p.add_argument("--ray", action="store_true", help=what)
    p.add_argument("--address", metavar="ADDR", help="with --ray: a running Ray cluster's HEAD:PORT")


def parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="m2r", description="M2rBot modular robot toolkit.")
    ap.add_argument("--version", action="version", version=f"m2r_gym {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("sample", help="draw a random assembly and print or save it as JSON/YAML")
    p.add_argument("--n-modules", nargs=2, type=int, default=(2, 6), metavar=("LO", "HI"), help="module count range")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--chain", action="store_true", help="draw chains only (no branching)")
    p.add_argument("--locked-terminal", action="store_true", help="lock one leaf module's joint")
    p.add_argument("--out", type=out_file(".json", ".yaml", ".yml"),
                   help="file to write (.json or .yaml); default: print JSON")  # fmt: skip
    p.set_defaults(func=cmd_sample)

    p = sub.add_parser("show", help="save a PNG that explains an assembly: labelled picture, SCM, JSON")
    p.add_argument("assembly", help="assembly file (.json or .yaml)")
    p.add_argument("--out", default="assembly.png", type=out_file(".png"), help="PNG file to write")
    p.add_argument("--q", nargs="+", type=float,
                   help="one joint angle per module [rad] (default: every joint at 0.5 rad, or the first "
                        "collision-free pose of m2r_gym.sim.render.display_pose)")  # fmt: skip
    p.add_argument("--width", type=int, default=640, help="width of the picture [px] (the figure is twice as wide)")
    p.add_argument("--height", type=int, default=480, help="height of the picture and the figure [px]")
    p.add_argument("--params", help="module parameter YAML (default: configs/module.yaml)")
    p.set_defaults(func=cmd_show)

    p = sub.add_parser("export", help="write the MuJoCo model of an assembly as MJCF")
    p.add_argument("assembly", help="assembly file (.json or .yaml)")
    p.add_argument("--out", default="assembly.xml", type=out_file(".xml"), help="MJCF file to write")
    p.add_argument("--base", choices=("fixed", "free"), default="fixed", help="fixed or floating base")
    p.add_argument("--params", help="module parameter YAML (default: configs/module.yaml)")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("enumerate", help="count the distinct valid assemblies of 1..N modules")
    p.add_argument("--max-n", type=int, default=4, help="largest module count (5 takes about 10 s)")
    p.add_argument("--classes", action="store_true",
                   help="count dynamics classes (same M, G up to joint order and sign), test ones")  # fmt: skip
    p.set_defaults(func=cmd_enumerate)

    p = sub.add_parser("demo", help="sample assemblies, build and step their models, save explained pictures")
    p.add_argument("--out", default="out/demo", help="output folder")
    p.add_argument("--count", type=int, default=6, help="number of assemblies")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("dynamics", help="print the SCM and the generated link assemblies of an assembly")
    p.add_argument("assembly", help="assembly file (.json or .yaml)")
    p.add_argument("--base", choices=("fixed", "free"), default="fixed", help="fixed or floating base")
    p.add_argument("--params", help="module parameter YAML (default: configs/module.yaml)")
    p.set_defaults(func=cmd_dynamics)

    p = sub.add_parser("paper", help="run the paper's tracking experiments for every controller")
    p.add_argument("--out", default="out/paper", help="output folder (results.csv, results.md, figures)")
    p.add_argument("--per-count", type=int, default=4,
                   help="random held-out assemblies per module count 2-6 (distinct dynamics classes)")  # fmt: skip
    p.add_argument("--gains", choices=("tuned", "paper"), default="tuned", help="gain set of every controller")
    p.add_argument("--seed", type=int, default=0, help="random seed (assemblies, mass errors)")
    p.add_argument("--duration", type=float, default=10.0, help="seconds per run")
    p.add_argument("--configs", nargs="*", default=["a", "b", "c", "double_branch"],
                   choices=["a", "b", "c", "double_branch"], help="paper configurations to run")  # fmt: skip
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser("video", help="record an episode of the analytic baseline (residual mode, zero action)")
    p.add_argument("env_id", metavar="ENV_ID", help="m2r_gym/Track-v0, m2r_gym/Reach-v0, m2r_gym/Locomotion-v0 or a "
                   "variant (m2r_gym.envs.VARIANTS)")  # fmt: skip
    p.add_argument("--out", default="clip.mp4", type=out_file(".mp4", ".gif"), help="video file (.mp4 or .gif)")
    p.add_argument("--seed", type=int, default=0, help="episode seed")
    p.add_argument("--n-modules", nargs=2, type=int, metavar=("LO", "HI"),
                   help="module count range (default: the env's own)")  # fmt: skip
    p.add_argument("--seconds", type=float, default=4.0, help="episode length")
    p.add_argument("--width", type=int, default=640, help="frame width (a multiple of 16 for mp4)")
    p.add_argument("--height", type=int, default=480, help="frame height (a multiple of 16 for mp4)")
    p.set_defaults(func=cmd_video)

    p = sub.add_parser(
        "compare",
        help="the main job: analytic controllers and RL agents on the same held-out assemblies",
        description="Evaluate PD, computed torque, the adaptive controller (model-free and model-based; tuned gains, "
        "the paper's as *_paper, and those tuned with the hardware effects on as *_realism), pure RL and residual RL "
        "on protocol v2's test set (configs/protocol.yaml). "
        "WARNING: loading an agent unpickles code from its files; pass only --agent/--pure-agent folders you trust. "
        "Without them, only the agents shipped in m2r_gym/agents/ are loaded.",
    )
    from m2r_gym.evaluation.episodes import METHODS
    from m2r_gym.evaluation.locomotion import LOCOMOTION_METHODS
    from m2r_gym.search.gait import BUDGET, MODULE_BUDGET

    p.add_argument("--env", default="m2r_gym/Track-v0", help="m2r_gym/Track-v0 or m2r_gym/Locomotion-v0")
    p.add_argument("--out", default="out/compare", help="output folder")
    p.add_argument("--agent", help="residual agent folder (model.zip, vecnormalize.pkl, run.json; or an RLlib run of "
                   "baselines/train_rllib.py, docs/rllib.md); runs pickled code")  # fmt: skip
    p.add_argument("--pure-agent", help="pure-RL agent folder; runs pickled code")
    p.add_argument("--protocol", help="protocol YAML (default: configs/protocol.yaml)")
    p.add_argument("--methods", nargs="+", metavar="METHOD",
                   help=f"methods to evaluate (Track-v0: {', '.join(METHODS)}; default: all but the *_realism "
                   f"ones; Locomotion-v0: {', '.join(LOCOMOTION_METHODS)}, default: all)")  # fmt: skip
    p.add_argument("--n-modules", nargs=2, type=int, metavar=("LO", "HI"),
                   help="test-split assemblies of LO to HI modules instead of the protocol's module counts (same "
                   "seeds per count), e.g. 7 10: zero-shot on sizes no agent trained on")  # fmt: skip
    p.add_argument("--reconfigure-prob", type=float, default=0.0, metavar="P",
                   help="Track-v0: chance per agent step of a reconfiguration event (attaching or detaching a "
                   "module), on the episode seed's schedule (the same events for every method)")  # fmt: skip
    p.add_argument("--reconfigure-kinds", nargs="+", choices=RECONFIGURE_KINDS, default=["payload"], metavar="KIND",
                   help=f"what the events attach and detach: {' or '.join(RECONFIGURE_KINDS)} modules (actuated: "
                   "joints appear and vanish mid-episode)")  # fmt: skip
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
                   help="your agents beside the shipped ones: DIR with a run.json (one agent for every condition of "
                   "its env) or DIR/<condition>/ folders (one per condition)")  # fmt: skip
    p.add_argument("--quick", action="store_true",
                   help="a reduced protocol (the smallest and largest module counts, 1 s episodes, tiny searches): "
                   "a smoke run in minutes, not a result")  # fmt: skip
    p.add_argument("--conditions", nargs="+", metavar="NAME", help="only these conditions (default: all)")
    p.add_argument("--benchmark", metavar="FILE", help="benchmark file (default: configs/benchmark.yaml)")
    add_ray_arguments(p, "spread each condition's episodes over Ray workers")
    p.set_defaults(func=cmd_benchmark)

    p = sub.add_parser("sweep", help="Ray Tune: baselines/train.py over seeds × variants, with validation scores",
                       description="Run every (variant, seed) of a sweep config as a Ray Tune trial of "
                       "baselines/train.py; each reports its validation scores as it trains; a table at the end "
                       "(docs/scaling.md). Needs pip install \"m2r_gym[ray]\".")  # fmt: skip
    p.add_argument("config", metavar="CONFIG.yaml", help="sweep config (e.g. configs/sweep.yaml)")
    p.add_argument("--address", metavar="ADDR", help="a running Ray cluster's HEAD:PORT (default: a local Ray)")
    p.add_argument("--max-concurrent", type=int, default=2, help="trials at a time (one CPU each)")
    p.add_argument("--out", default="runs/sweep", help="folder of the trials' run folders and the table")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("gait", help="search a gait for one assembly with CMA-ES (Locomotion-v0's upper reference)")
    p.add_argument("assembly", help="assembly file (.json or .yaml)")
    p.add_argument("--budget", type=int, default=BUDGET, help="evaluations (each --episodes 10 s episodes)")
    p.add_argument("--episodes", type=int, default=1, help="search episodes per evaluation")
    p.add_argument("--seed", type=int, default=0, help="CMA-ES seed")
    p.set_defaults(func=cmd_gait)

    from m2r_gym.search.experts import DRAW_SEED, ENV
    from m2r_gym.search.gait import MODULE_BUDGET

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

    from m2r_gym.control import CONTROLLERS
    from m2r_gym.control.config import GAIN_SETS
    from m2r_gym.search.tune import MAX_TORQUE_RATE, TRIALS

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
                   help="YAML file to write (default configs/tuned.yaml, with --realism configs/tuned_realism.yaml; "
                   "other controllers kept; "
                   "cpg: configs/gait.yaml)")  # fmt: skip
    p.add_argument("--evaluate", nargs="+", metavar="NAME=VALUE",
                   help="score these gains on the tuning set instead of tuning (others from --gains)")  # fmt: skip
    p.add_argument("--gains", choices=tuple(GAIN_SETS), default="paper", help="gain set that --evaluate starts from")
    p.add_argument("--realism", choices=tuple(REALISM_PRESETS),
                   help="tune (or --evaluate) with this hardware preset on (default out: "
                   "configs/tuned_realism.yaml)")  # fmt: skip
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser("soak", help="long run over random assemblies, actions and reconfigurations; counts failures")
    p.add_argument("--steps", type=int, default=200_000, help="env steps in all")
    p.add_argument("--processes", type=int, default=2, help="worker processes")
    p.add_argument("--seed", type=int, default=0, help="random seed (assemblies, actions, events)")
    p.add_argument("--json", type=out_file(".json"), help="write the counts to this JSON file")
    p.set_defaults(func=cmd_soak)

    p = sub.add_parser("bench", help="benchmarks, each against a reference measured in the same run")
    p.add_argument("suite", nargs="?", default="all", choices=(*SUITES, "all"),
                   help="which benchmark")  # fmt: skip
    p.add_argument("--quick", action="store_true", help="fewer repeats and sizes (all suites in under 3 min)")
    p.add_argument("--json", type=out_file(".json"),
                   help="write the records (name, value, unit, reference, ratio, ...) to this JSON file")  # fmt: skip
    p.add_argument("--markdown", type=out_file(".md"), help="write the records as a markdown table to this file")
    p.add_argument("--baseline", help="a JSON file of an earlier run (docs/benchmarks.json): print its ratios beside")
    p.add_argument("--update", type=out_file(".json"),
                   help="a stored run (docs/benchmarks.json): replace its records of this suite")  # fmt: skip
    p.add_argument("--plot", type=out_file(".png"), help="scaling: write the cost-vs-modules plot to this PNG")
    p.add_argument("--sizes", nargs="+", type=int, help="scaling: module counts (default 2 4 6 8 12 16)")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("docs", help="check or rewrite the docs' generated blocks (benchmark figures) from the sources")
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="list the blocks that differ; exit 2 if any")
    mode.add_argument("--write", action="store_true", help="re-render every block in place")
    p.add_argument("paths", nargs="*", help="markdown files (default: README.md, BENCHMARKS.md, docs/*.md)")
    p.set_defaults(func=cmd_docs)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``m2r``; user errors print one line and exit with status 2, never a traceback."""
    args = parser().parse_args(argv)
    try:
        args.func(args)
    except (ValueError, TypeError, OSError, RuntimeError) as exc:  # AssemblyError, ConfigError are ValueErrors
        print(f"m2r {args.command}: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
