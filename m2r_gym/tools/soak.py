"""Soak test: many env steps over random assemblies, random actions and reconfiguration events.

    m2r soak --steps 200000 --processes 2

Counts crashes (exceptions from ``reset``/``step``; must be 0), non-finite observations (must be 0),
unstable episodes (allowed: they end cleanly), and each worker's RSS growth.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from typing import Any

import numpy as np

from m2r_gym.util.timing import rss_mb


def _worker(args: tuple[int, int]) -> dict[str, Any]:
    steps, seed = args
    from m2r_gym.envs import LocomotionEnv, ReachEnv, TrackEnv

    rng = np.random.default_rng(seed)
    stats = {"steps": 0, "episodes": 0, "crashes": 0, "nonfinite_obs": 0, "unstable": 0, "reconfigurations": 0,
             "errors": []}  # fmt: skip
    envs = [
        TrackEnv(n_modules=(1, 8), split=None, reconfigure_prob=0.02, obs_mode="flat"),
        ReachEnv(n_modules=(1, 8), split=None, base_controller="pd", obs_mode="flat"),
        TrackEnv(n_modules=(2, 6), split=None, base_controller=None, obs_mode="flat"),
        LocomotionEnv(n_modules=(2, 8), split=None, obs_mode="flat"),
        LocomotionEnv(n_modules=(3, 6), split=None, base_controller=None, obs_mode="flat"),
    ]
    env = envs[0]
    env.reset(seed=seed)
    rss0, t0 = None, time.perf_counter()
    while stats["steps"] < steps:
        try:
            action = rng.uniform(-1.5, 1.5, env.action_space.shape)  # some out of range: clipped
            obs, _, terminated, truncated, info = env.step(action)
            stats["steps"] += 1
            stats["nonfinite_obs"] += int(not np.all(np.isfinite(obs)))
            stats["unstable"] += int(info["unstable"])
            stats["reconfigurations"] += int(bool(info.get("reconfigured")))
            if terminated or truncated:
                stats["episodes"] += 1
                env = envs[int(rng.integers(len(envs)))]
                env.reset(seed=int(rng.integers(2**31)))
        except Exception as exc:  # a crash: count it, keep going on a fresh episode
            stats["crashes"] += 1
            stats["errors"].append(f"{type(exc).__name__}: {exc}"[:200])
            env.reset(seed=int(rng.integers(2**31)))
        if rss0 is None and stats["steps"] == 2000:  # after JIT caches and first allocations
            rss0 = rss_mb()
    stats["rss_growth_mb"] = rss_mb() - (rss0 or rss_mb())
    stats["seconds"] = time.perf_counter() - t0
    return stats


def run_soak(steps: int = 200_000, processes: int = 2, seed: int = 0) -> dict[str, Any]:
    """Split ``steps`` over ``processes`` workers; return the summed counts and the worst RSS growth."""
    if steps < 1 or processes < 1:
        raise ValueError(f"steps, processes: expected positive counts, got {steps}, {processes}")
    share = [(steps // processes + (i < steps % processes), seed + 1000 * i) for i in range(processes)]
    with mp.get_context("spawn").Pool(processes) as pool:
        results = pool.map(_worker, share)
    total = {k: sum(r[k] for r in results) for k in ("steps", "episodes", "crashes", "nonfinite_obs", "unstable",
                                                       "reconfigurations")}  # fmt: skip
    total["max_rss_growth_mb"] = max(r["rss_growth_mb"] for r in results)
    total["seconds"] = max(r["seconds"] for r in results)
    total["processes"] = processes
    total["errors"] = [e for r in results for e in r["errors"]][:20]
    return total
