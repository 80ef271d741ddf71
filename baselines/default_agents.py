"""The default-agent rule: which Track-v0 condition ships its learned residual (``configs/default_agents.yaml``).

    python baselines/default_agents.py [--ray] [--out docs/figures/default_agents] [--conditions track ...]

The rule, written before these runs (docs/results.md, "Defaults that never lose"): a condition's candidate (the
agent trained for it) is ``residual_rl``'s default only if its gain over the condition's baseline, paired
stratified bootstrap over protocol v3's validation set (60 train-split assemblies × 2 episodes), has a 95 % CI
above 0; otherwise the default is the zero residual, the baseline itself, and ``m2r compare`` says so. Each
condition runs the baseline and the candidate with m2r compare's evaluation into ``OUT/<condition>/`` (a finished
one is reused), then the YAML file is written with every condition's gain, CI and decision (those of conditions
not run this time kept).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import yaml

from m2r_gym.evaluation.protocol import default_protocol
from m2r_gym.experiments.compare import compare, with_module_counts
from m2r_gym.learning.agent import (
    DEFAULT_AGENTS,
    DEFAULT_RULE,
    EVENTS_AGENT,
    MODULAR_AGENT,
    REALISM_AGENTS,
    condition_name,
)

EVENTS = {"reconfigure_prob": 0.02, "reconfigure_kinds": ("payload", "actuated")}  # the headroom study's events
#: condition → (its env options, its module counts (None: the protocol's), its baseline, its candidate: the agent
#: trained for it); the names are m2r compare's (condition_name) and the benchmark's (track_7_10_modules)
CONDITIONS = {
    condition_name(): ({}, None, "adaptive", DEFAULT_AGENTS["residual_rl"]),
    condition_name("paper"): ({"realism": "paper"}, None, "adaptive_realism", REALISM_AGENTS["paper"]["residual_rl"]),
    condition_name(None, 0.02): (EVENTS, None, "adaptive", EVENTS_AGENT),
    "track_7_10_modules": ({}, (7, 10), "adaptive", MODULAR_AGENT),
}
HEADER = """\
# Each Track-v0 condition's default learned agent for residual_rl (m2r compare, m2r benchmark), decided by the
# rule of docs/results.md ("Defaults that never lose"), written before the runs: the candidate ships only if its
# gain over the baseline (1 - its mean RMS error / the baseline's; paired stratified bootstrap over protocol v3's
# 60 validation assemblies x 2 episodes) has a 95 % CI above 0; otherwise residual_rl is the zero residual, the
# baseline itself. A condition not listed has no validated candidate: the zero residual too.
# Written by baselines/default_agents.py (its outputs: docs/figures/default_agents/<condition>/); do not edit by hand.
"""


def decide(out: Path, condition: str, use_ray: bool) -> dict:
    """Run the condition's baseline and candidate on the validation set into ``out`` (reused if there) and
    apply the rule to the candidate's gain."""
    overrides, n_modules, baseline, candidate = CONDITIONS[condition]
    if not (out / "gains.csv").exists():
        protocol = with_module_counts(default_protocol(), n_modules)
        compare(out, "m2r_gym/Track-v0", {"residual_rl": candidate}, (baseline, "residual_rl"), protocol, overrides,
                use_ray=use_ray, episode_set="validation")  # fmt: skip
    with open(out / "gains.csv") as f:
        row = next(r for r in csv.DictReader(f) if r["method"] == "residual_rl" and r["reference"] == baseline)
    gain, low, high = (float(row[k]) for k in ("gain_mean", "ci_low", "ci_high"))
    return {"agent": Path(candidate).name, "baseline": baseline, "gain": round(gain, 5),
            "ci": [round(low, 5), round(high, 5)], "ships": low > 0}  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("docs/figures/default_agents"), help="the validation runs' folder")
    ap.add_argument("--conditions", nargs="+", choices=tuple(CONDITIONS), default=list(CONDITIONS))
    ap.add_argument("--ray", action="store_true", help="spread the episodes over a local Ray")
    ap.add_argument("--write", type=Path, default=DEFAULT_RULE, help="the rule's file to write")
    args = ap.parse_args(argv)
    p = default_protocol()
    decisions = {c: decide(args.out / c, c, args.ray) for c in args.conditions}
    for c, d in decisions.items():
        verdict = "ships" if d["ships"] else "does not ship: residual_rl is the zero residual"
        print(f"{c}: {d['agent']} vs {d['baseline']}: gain {d['gain']:+.2%} (95 % CI {d['ci'][0]:+.2%} … "
              f"{d['ci'][1]:+.2%}): {verdict}")  # fmt: skip
    kept = yaml.safe_load(args.write.read_text())["conditions"] if args.write.exists() else {}
    doc = {"version": 1, "protocol": p.version, "set": "validation", "conditions": {**kept, **decisions}}
    args.write.write_text(HEADER + yaml.safe_dump(doc, sort_keys=False, allow_unicode=True))
    print(f"wrote {args.write}")


if __name__ == "__main__":
    main()
