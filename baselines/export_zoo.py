"""Write trained agents (``baselines/train.py`` run folders) in RL Baselines3 Zoo's folder layout.

    python baselines/export_zoo.py m2r_gym/agents/track_pure_ppo --out out/zoo
    python -m rl_zoo3.enjoy --algo ppo --env m2r_gym/Track-v0 --gym-packages m2r_gym -f out/zoo/track_pure_ppo

Each agent ``NAME`` becomes ``OUT/NAME/<algo>/<env>_1/``, the env id's ``/`` written ``-`` as rl_zoo3 does
(``m2r_gym-Track-v0``): ``<env>.zip`` (the model) and ``<env>/`` with ``vecnormalize.pkl``, ``config.yml``
(run.json's config: the env wrappers, the normalisation, the frame stack; the wrappers end with a filter to
the observation keys the model reads) and ``args.yml`` (the env id and
the training env's ``env_kwargs``, which ``enjoy`` passes to the env). The model and the statistics are
symlinks to the agent's own files (``--copy``: copies, for a folder that stands alone). docs/zoo.md
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
ZOO_ALGOS = {"ppo": "ppo", "recurrentppo": "ppo_lstm", "sac": "sac", "td3": "td3"}  # train.py's name: rl_zoo3's


def zoo_config(agent: Path, config: dict) -> dict:
    """run.json's ``config`` with the env wrappers extended by a filter to the observation keys the model
    reads: the envs have gained keys since some agents were trained (``Agent.predict`` drops them too)."""
    from stable_baselines3.common.save_util import load_from_zip_file

    space = load_from_zip_file(agent / "model.zip", device="cpu")[0]["observation_space"]
    if not hasattr(space, "spaces"):
        return config
    wrappers = config.get("env_wrapper") or []
    wrappers = [wrappers] if isinstance(wrappers, str) else list(wrappers)
    wrappers.append({"gymnasium.wrappers.FilterObservation": {"filter_keys": list(space.spaces)}})
    return {**config, "env_wrapper": wrappers}


def export(agent: Path, out: Path, copy: bool = False) -> Path:
    """Write the zoo layout of the agent in run folder ``agent`` under ``out``; return its experiment folder."""
    if not (agent / "model.zip").is_file() or not (agent / "run.json").is_file():
        raise ValueError(f"export_zoo: {agent} has no model.zip and run.json (a baselines/train.py run folder)")
    run = json.loads((agent / "run.json").read_text())
    if run["algo"] not in ZOO_ALGOS:
        raise ValueError(f"export_zoo: {agent}: algo {run['algo']!r} is not an SB3 one ({', '.join(ZOO_ALGOS)})")
    if run["config"].get("normalize") and not (agent / "vecnormalize.pkl").is_file():
        raise ValueError(f"export_zoo: {agent} was trained with normalize but has no vecnormalize.pkl")
    env = run["env"].replace("/", "-")
    exp = out / ZOO_ALGOS[run["algo"]] / f"{env}_1"
    params = exp / env
    params.mkdir(parents=True, exist_ok=True)
    files = {"model.zip": exp / f"{env}.zip", "vecnormalize.pkl": params / "vecnormalize.pkl"}
    for name, target in files.items():
        source = agent / name
        target.unlink(missing_ok=True)
        if not source.is_file():
            continue
        if copy:
            shutil.copyfile(source, target)
        else:
            target.symlink_to(source.resolve())
    (params / "config.yml").write_text(yaml.safe_dump(zoo_config(agent, run["config"])))
    args = {"algo": ZOO_ALGOS[run["algo"]], "env": run["env"], "env_kwargs": run["env_kwargs"], "seed": run["seed"]}
    (params / "args.yml").write_text(yaml.safe_dump(args))
    return exp


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("agents", nargs="+", type=Path, metavar="AGENT", help="run folders (e.g. m2r_gym/agents/*)")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "zoo", help="zoo folder (one subfolder per agent)")
    ap.add_argument("--copy", action="store_true", help="copy the model and statistics instead of linking them")
    args = ap.parse_args(argv)
    for agent in args.agents:
        print(export(agent, args.out / agent.resolve().name, copy=args.copy))


if __name__ == "__main__":
    main()
