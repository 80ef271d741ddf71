"""How good could a gait taken from the expert library be? The bound behind cpg_nearest and cpg_distilled.

    python baselines/library_bound.py --per-count 20 --out docs/figures/library_bound.md [--ray]

Any method that hands an unseen assembly one of the library's gaits (retrieval, or a student that learned
to reproduce them) can do at best as well as the library's best gait for that assembly. For each
validation-set assembly of the locomotion protocol, this runs every expert gait of the same module count
(at most ``--per-count`` of them, in library order), moved over in breadth-first order as ``cpg_nearest``
does (:func:`m2r_gym.search.experts.transferred_gait`), on two episodes: a *selection* episode of its own seed
and the protocol's validation episode. Reported, as mean forward speeds over the assemblies:

- ``cpg``: the one-for-all gait on the validation episodes (the baseline);
- ``chosen``: the gait that did best on the selection episode, run on the validation episode: a perfect
  retrieval judged by one trial on the assembly (a trial no zero-shot method gets);
- ``oracle``: the gait that did best on the validation episode itself: an upper bound of any choice
  among the library's gaits (it selects on the episode it scores);
- ``median``: a gait of the library at random, as a median over the candidates.

Every episode is of the validation set or of seeds of no other set (:data:`SELECTION_SEED`): no test
assembly, no test episode.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from tqdm import tqdm

from m2r_gym.control.cpg import CPG
from m2r_gym.evaluation.protocol import default_protocol
from m2r_gym.evaluation.tasks import run_episode
from m2r_gym.search.experts import ENV, EXPERTS, read_library, transferred_gait
from m2r_gym.util.distributed import map_jobs, workers_session

SELECTION_SEED = 600_000  #: + the assembly's index: the selection episodes' seeds (of no other set)


def bound_of(job: tuple[int, str, list[str]]) -> dict[str, object]:
    """One validation assembly's speeds: the one-for-all gait's and every candidate's on both episodes."""
    from m2r_gym import Assembly
    from m2r_gym.search.experts import Expert

    a, asm_json, lines = job
    protocol = default_protocol(ENV)
    asm, validation_seed = Assembly.from_json(asm_json), protocol.seeds("validation")[a][0]
    kw = {"episode_seconds": protocol.episode_seconds, "n_modules": protocol.n_modules}
    gaits = [transferred_gait(Expert.from_line(line, "library"), asm) for line in lines]

    def run(seed: int, gait) -> float:
        return run_episode(ENV, asm, seed, options={"gait": gait}, **kw).forward_speed

    return {"n_modules": asm.n_modules, "cpg": run(validation_seed, CPG.from_yaml()),
            "selection": [run(SELECTION_SEED + a, g) for g in gaits],
            "validation": [run(validation_seed, g) for g in gaits]}  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--library", type=Path, default=EXPERTS)
    ap.add_argument("--per-count", type=int, default=20, help="candidate gaits per module count (library order)")
    ap.add_argument("--out", type=Path, help="markdown table to write")
    ap.add_argument("--ray", action="store_true", help="one Ray task per validation assembly")
    args = ap.parse_args(argv)

    library = read_library(args.library)
    protocol = default_protocol(ENV)
    jobs = []
    for a, asm in enumerate(protocol.assemblies("validation")):
        same = [e.to_line() for e in library if e.assembly.n_modules == asm.n_modules][: args.per_count]
        jobs.append((a, asm.to_json(), same))
    with workers_session(args.ray), tqdm(total=len(jobs), desc="validation assemblies") as bar:
        rows = map_jobs(bound_of, jobs, args.ray, on_result=lambda job, row: bar.update())
    chosen = [r["validation"][int(np.argmax(r["selection"]))] for r in rows]
    oracle = [max(r["validation"]) for r in rows]
    median = [float(np.median(r["validation"])) for r in rows]
    cpg = [r["cpg"] for r in rows]
    means = {"cpg": np.mean(cpg), "chosen": np.mean(chosen), "oracle": np.mean(oracle), "median": np.mean(median)}
    lines = [f"Library gaits on the locomotion protocol's validation set ({len(rows)} assemblies, "
             f"{len(library)} experts, at most {args.per_count} candidates per module count; "
             "`python baselines/library_bound.py`):", "",
             "| gait | mean forward speed [m/s] | ÷ cpg |", "|---|---:|---:|"]  # fmt: skip
    for name, value in means.items():
        lines.append(f"| {name} | {value:.4f} | {value / means['cpg']:.2f} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out is not None:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
