"""``m2r bench policies``: a policy's inference time per agent step at batch 1, on a 10-module assembly.

The Transformer and message-passing :class:`~m2r_gym.policies.ModularPolicy` (built on 2–6-module
spaces, acting on a 10-module observation, as in ``m2r compare --n-modules 7 10``) and SB3's MLP
``MultiInputPolicy`` (128×128, padded for 10 modules as the study's MLP agents are) take the same
deterministic ``predict`` call on the same observation, timed interleaved, one torch thread (as
``Agent.load`` sets). The reference is the 1 ms target; each record's details hold the MLP's time.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from m2r_gym.util.timing import iqr, record, timeit_interleaved

TARGET_MS = 1.0  # inference per agent step at 10 modules, batch 1 (issue target)
MODULES = 10


def bench_policies(repeats: int = 20, inner: int = 50) -> list[dict[str, Any]]:
    """Median milliseconds per ``predict`` of each architecture, against the 1 ms target."""
    import torch
    from stable_baselines3 import PPO

    from m2r_gym.envs import TrackEnv
    from m2r_gym.policies import ModularPolicy

    torch.set_num_threads(1)
    obs = TrackEnv(n_modules=MODULES, split=None, max_dof=MODULES - 1, max_modules=MODULES).reset(seed=0)[0]
    small = TrackEnv(n_modules=(2, 6))
    policies = {arch: PPO(ModularPolicy, small, policy_kwargs={"architecture": arch}, device="cpu").policy
                for arch in ("transformer", "gnn")}  # fmt: skip
    mlp_kwargs = {"net_arch": {"pi": [128, 128], "vf": [128, 128]}}  # configs/ppo.yml's
    wide = TrackEnv(n_modules=(2, 6), max_dof=MODULES - 1, max_modules=MODULES)
    policies["mlp"] = PPO("MultiInputPolicy", wide, policy_kwargs=mlp_kwargs, device="cpu").policy
    times = timeit_interleaved({k: (lambda p=p: p.predict(obs, deterministic=True)) for k, p in policies.items()},
                               repeats, inner=inner)  # fmt: skip
    ms = {k: 1e3 * v for k, v in times.items()}
    mlp = float(np.median(ms["mlp"]))
    names = {"transformer": "Transformer ModularPolicy", "gnn": "GNN ModularPolicy", "mlp": "MLP MultiInputPolicy"}
    out = []
    for k, name in names.items():
        details = {"mlp_ms": mlp, "parameters": sum(p.numel() for p in policies[k].parameters())}
        out.append(record(f"{name} inference per step ({MODULES} modules, batch 1)", float(np.median(ms[k])), "ms",
                          "the 1 ms target; ratio < 1: target met", TARGET_MS, iqr(ms[k]), details))  # fmt: skip
    return out
