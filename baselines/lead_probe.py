"""A constant reference lead on the paper's hardware: what Track-v0's ``residual="reference"`` can give at least.

    python baselines/lead_probe.py [--leads 0 1 1.5 2 3] [--every 2]

Runs the adaptive controller over the gains tuned with the hardware on (``adaptive_realism``'s) with
``realism="paper"`` on every ``--every``-th assembly of the protocol's validation set, every joint's reference led
by a fixed time (the action's lead block held constant, no shift), and prints the mean RMS tracking error for
each lead [ms]. A hand probe of the headroom that no learned policy is needed for (docs/results.md, "Headroom").
"""

from __future__ import annotations

import argparse

import numpy as np

from m2r_gym.envs import TrackEnv
from m2r_gym.evaluation.protocol import default_protocol
from m2r_gym.evaluation.rollout import padding


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--leads", nargs="+", type=float, default=[0.0, 1.0, 1.5, 2.0, 3.0], help="leads [ms]")
    ap.add_argument("--every", type=int, default=2, help="every N-th validation assembly")
    args = ap.parse_args(argv)
    p = default_protocol()
    assemblies, seeds = p.assemblies("validation")[:: args.every], p.seeds("validation")[:: args.every]
    max_dof, max_modules = padding(p.n_modules)
    for lead_ms in args.leads:
        errors = []
        for asm, asm_seeds in zip(assemblies, seeds, strict=True):
            env = TrackEnv(assembly=asm, split=None, max_dof=max_dof, max_modules=max_modules, realism="paper",
                           controller_gains="tuned_realism", residual="reference")  # fmt: skip
            lead = lead_ms / 1000 / env.config.lead_scale
            if not 0 <= lead <= 1:
                raise SystemExit(f"--leads: {lead_ms} ms is outside the action's 0 … {1000 * env.config.lead_scale} ms")
            action = np.zeros(env.action_space.shape)
            action[max_dof:] = lead
            for seed in asm_seeds:
                env.reset(seed=seed)
                mse, done = [], False
                while not done:
                    _, _, terminated, truncated, info = env.step(action)
                    mse.append(info["mse_error"])
                    done = terminated or truncated
                errors.append(np.sqrt(np.mean(mse)))
        print(f"lead {lead_ms:g} ms: mean RMS error {np.mean(errors) * 1000:.3f} mrad over {len(errors)} episodes")


if __name__ == "__main__":
    main()
