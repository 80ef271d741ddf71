"""Evaluate a trained residual agent with ``m2r compare`` on a tiny protocol, beside the analytic controller.

    python examples/evaluate_agent.py --agent runs/example_residual --out out/example_compare

The same as ``m2r compare --agent DIR --protocol PROTOCOL.yaml --methods adaptive residual_rl --out OUT``
with a protocol made here from ``configs/protocol.yaml``: one test-split assembly of 2 and of 3 modules,
one 2 s episode each, a seconds-long smoke test. The real evaluation, protocol v2's 60 held-out
assemblies, is ``m2r compare --agent DIR --out OUT`` (docs/results.md).
"""

import argparse
import csv
from pathlib import Path

import yaml

from m2r_gym.cli import main as m2r
from m2r_gym.evaluation.protocol import DEFAULT_PROTOCOL


def tiny_protocol(path: Path) -> Path:
    """Protocol v2 with a small test set and short episodes, written to ``path``."""
    doc = yaml.safe_load(DEFAULT_PROTOCOL.read_text())
    doc.update(module_counts=[2, 3], episode_seconds=2.0)
    doc["sets"]["test"].update(assemblies_per_count=1, episodes=1)
    doc["bootstrap"]["reps"] = 200  # bootstrap resamples of the confidence intervals (2000 in v2)
    path.write_text(yaml.safe_dump(doc))
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--agent", type=Path, required=True, help="run folder (examples/train_residual.py)")
    ap.add_argument("--out", type=Path, default=Path("out/example_compare"), help="output folder")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    protocol = tiny_protocol(args.out / "protocol.yaml")
    # the m2r command's entry point: prints results.md and the files it wrote; 2 on a user error
    status = m2r(["compare", "--agent", str(args.agent), "--protocol", str(protocol),
                  "--methods", "adaptive", "residual_rl", "--out", str(args.out)])  # fmt: skip
    if status:
        raise SystemExit(status)
    for row in csv.DictReader((args.out / "results.csv").open()):  # one row per method
        error, episodes = float(row["rms_error_mean"]), row["n_episodes"]
        print(f"{row['method']}: mean RMS error {error:.3g} rad over {episodes} episodes")


if __name__ == "__main__":
    main()
