"""``m2r`` commands on assemblies: sample, show, export, enumerate, demo, dynamics, video."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from m2r_gym.cli.arguments import add_gains_argument, out_file
from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.params import ModuleParams, default_params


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


def cmd_video(args: argparse.Namespace) -> None:
    import imageio.v2 as imageio

    from m2r_gym.control import controller_config
    from m2r_gym.envs import ENV_IDS, TASKS, VARIANTS, AnalyticBaseline

    if args.env_id not in (*ENV_IDS, *VARIANTS):
        raise ValueError(f"ENV_ID: expected one of {(*ENV_IDS, *VARIANTS)}, got {args.env_id!r}")
    task, options = VARIANTS.get(args.env_id, (args.env_id, {}))
    # the env's class, not gym.make: any --seconds, the env ends the episode itself (no TimeLimit to disagree)
    sizes = {} if args.n_modules is None else {"n_modules": tuple(args.n_modules)}
    env = TASKS[task][0](**{**options, **sizes, "render_mode": "rgb_array", "width": args.width,
                            "height": args.height, "episode_seconds": args.seconds,
                            "controller_gains": controller_config(args.gains)})  # fmt: skip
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


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add the sample, show, export, enumerate, demo, dynamics, video commands to ``sub``."""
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
    add_gains_argument(p, "the analytic baseline's gains")
    p.set_defaults(func=cmd_video)
