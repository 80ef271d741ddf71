"""Evaluate every method on the same held-out Track-v0 episodes (the same job as ``m2r compare``).

    python baselines/evaluate.py --out out/compare [--agent runs/ppo_residual_0] [--pure-agent runs/ppo_pure_0]

Loading an agent unpickles code from its files: pass only agent folders you trust.
"""

from m2r_gym.cli import main

if __name__ == "__main__":
    import sys

    sys.exit(main(["compare", *sys.argv[1:]]))
