"""How much of the error with reconfiguration events comes from attached modules touching the robot.

    python baselines/event_contacts.py [--set test] [--reconfigure-prob 0.02] [--kinds payload actuated]

Runs the tuned adaptive controller (with ``--realism``: on that hardware, with the gains tuned with it) on the
protocol's episodes with events (the schedule of ``m2r compare --reconfigure-prob``), records whether any
self-contact happened in each episode and whether an attached module was in it (the env places an attached
module only where it stays clear along the reference, so those should be none; a reference is drawn free of
self-contact at reset, up to ``reference_tries`` draws, and the tracking error may still bring blocks
together), and prints the mean RMS error with and without those episodes and their share of the total. A hand
measurement for docs/results.md ("Headroom").
"""

from __future__ import annotations

import argparse

import numpy as np

from m2r_gym.envs import TrackEnv
from m2r_gym.envs.config import RECONFIGURE_KINDS
from m2r_gym.evaluation.methods import oracle_gain_set
from m2r_gym.evaluation.protocol import default_protocol
from m2r_gym.evaluation.rollout import padding
from m2r_gym.sim.hardware import REALISM_PRESETS


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", default="test", choices=("test", "validation", "tuning"))
    ap.add_argument("--reconfigure-prob", type=float, default=0.02)
    ap.add_argument("--kinds", nargs="+", choices=RECONFIGURE_KINDS, default=list(RECONFIGURE_KINDS))
    ap.add_argument("--realism", choices=tuple(REALISM_PRESETS),
                    help="a hardware preset (then the gains tuned with it, adaptive_realism's)")  # fmt: skip
    args = ap.parse_args(argv)
    p, kinds = default_protocol(), tuple(args.kinds)
    max_dof, max_modules = padding(p.n_modules, reconfigure_prob=args.reconfigure_prob, reconfigure_kinds=kinds)
    errors, touched, by_attached = [], [], []
    for asm, seeds in zip(p.assemblies(args.set), p.seeds(args.set), strict=True):
        for seed in seeds:
            env = TrackEnv(assembly=asm, split=None, max_dof=max_dof, max_modules=max_modules,
                           reconfigure_prob=args.reconfigure_prob, reconfigure_kinds=kinds, realism=args.realism,
                           controller_gains=oracle_gain_set(args.realism))  # fmt: skip
            env.reset(seed=seed)
            zero, mse, contact, attached, done = np.zeros(env.action_space.shape), [], False, False, False
            while not done:
                _, _, terminated, truncated, info = env.step(zero)
                mse.append(info["mse_error"])
                contact |= env.sim.data.ncon > 0
                attached |= any(env.sim.contacts_of(m) for m in env.attached_modules)
                done = terminated or truncated
            errors.append(float(np.sqrt(np.mean(mse))))
            touched.append(contact)
            by_attached.append(attached)
    e, c = np.array(errors), np.array(touched)
    hardware = f", realism={args.realism}" if args.realism else ""
    print(f"{args.set} set, events {args.reconfigure_prob:g}/step ({'+'.join(kinds)}){hardware}: {len(e)} episodes, "
          f"{c.sum()} with self-contact, {sum(by_attached)} of them with an attached module in it")  # fmt: skip
    print(f"mean RMS error {e.mean():.3g} rad; without those episodes {e[~c].mean():.3g} rad; "
          f"their share of the total error {e[c].sum() / e.sum():.1%}")  # fmt: skip


if __name__ == "__main__":
    main()
