"""``m2r`` commands of the developer tools: sweep, soak, bench, docs."""

from __future__ import annotations

import argparse
from pathlib import Path

from m2r_gym.cli.arguments import out_file
from m2r_gym.tools.bench import SUITES
from m2r_gym.util.errors import UserError


def cmd_sweep(args: argparse.Namespace) -> None:
    from m2r_gym.tools.sweep import run_sweep, sweep_markdown

    rows = run_sweep(args.config, args.out, args.address, args.max_concurrent)
    print(sweep_markdown(rows))
    print(f"wrote {', '.join(str(Path(args.out) / n) for n in ('sweep.csv', 'sweep.md', 'sweep.json'))}")
    failed = [r["trial"] for r in rows if r["status"] != "TERMINATED"]
    if failed:
        raise UserError(f"{len(failed)} of {len(rows)} trials did not finish: {', '.join(failed)} (their errors: "
                        f"{Path(args.out) / 'tune' / 'TRIAL' / 'error.txt'})")  # fmt: skip


def cmd_soak(args: argparse.Namespace) -> None:
    import json

    from m2r_gym.tools.soak import run_soak

    result = run_soak(args.steps, args.processes, args.seed)
    print(json.dumps(result, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    if result["crashes"] or result["nonfinite_obs"]:
        raise UserError(f"soak failed: {result['crashes']} crashes, {result['nonfinite_obs']} non-finite observations")


def cmd_bench(args: argparse.Namespace) -> None:
    from m2r_gym.tools.bench import run

    run(args.suite, quick=args.quick, json_path=args.json, plot=args.plot, sizes=args.sizes,
        markdown_path=args.markdown, baseline=args.baseline, update=args.update, device=args.device,
        worlds=args.worlds)  # fmt: skip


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
        raise UserError(f"generated blocks out of date: {len(mismatches)} (run m2r docs --write)")
    print("generated blocks match their sources (docs/benchmarks.json, ...)")


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add the sweep, soak, bench, docs commands to ``sub``."""
    p = sub.add_parser("sweep", help="Ray Tune: baselines/train.py over seeds × variants, with validation scores",
                       description="Run every (variant, seed) of a sweep config as a Ray Tune trial of "
                       "baselines/train.py; each reports its validation scores as it trains; a table at the end "
                       "(docs/scaling.md). Needs pip install \"m2r_gym[ray]\".")  # fmt: skip
    p.add_argument("config", metavar="CONFIG.yaml", help="sweep config (e.g. configs/sweep.yaml)")
    p.add_argument("--address", metavar="ADDR", help="a running Ray cluster's HEAD:PORT (default: a local Ray)")
    p.add_argument("--max-concurrent", type=int, default=2, help="trials at a time (one CPU each)")
    p.add_argument("--out", default="runs/sweep", help="folder of the trials' run folders and the table")
    p.set_defaults(func=cmd_sweep)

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
    p.add_argument("--device", help="warp: the Warp device, e.g. cuda:0 or cpu (default: Warp's, a GPU if any)")
    p.add_argument("--worlds", nargs="+", type=int, help="warp: world counts (default 1 64 1024)")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("docs", help="check or rewrite the docs' generated blocks (benchmark figures) from the sources")
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="list the blocks that differ; exit 2 if any")
    mode.add_argument("--write", action="store_true", help="re-render every block in place")
    p.add_argument("paths", nargs="*", help="markdown files (default: README.md, BENCHMARKS.md, docs/*.md)")
    p.set_defaults(func=cmd_docs)
