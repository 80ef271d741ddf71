"""``m2r bench memory``: resident memory per Track-v0 env (vs Ant-v5) and its growth over many resets."""

from __future__ import annotations

import gc
from typing import Any

from m2r_gym.tools.bench.envs import ENV_KWARGS
from m2r_gym.util.timing import record, rss_mb


def _rss_per_env(make, count: int) -> float:
    """RSS added per env [MB] when ``count`` more envs are created and reset in this process."""
    gc.collect()
    before = rss_mb()
    envs = [make() for _ in range(count)]
    for i, env in enumerate(envs):
        env.reset(seed=i)
    gc.collect()
    per_env = (rss_mb() - before) / count
    for env in envs:
        env.close()
    return per_env


def bench_memory(count: int = 10, resets: int = 10_000) -> list[dict[str, Any]]:
    """MB per env for Track-v0 and Ant-v5 (created the same way), and RSS growth over ``resets`` resets."""
    import gymnasium as gym

    import m2r_gym.envs  # noqa: F401  (registers the environments)

    def make_track():
        return gym.make("m2r_gym/Track-v0", **ENV_KWARGS)

    for make in (make_track, lambda: gym.make("Ant-v5")):  # warm-up: imports, JIT caches, first arenas
        _rss_per_env(make, 1)
    track = _rss_per_env(make_track, count)
    ant = _rss_per_env(lambda: gym.make("Ant-v5"), count)
    env = make_track().unwrapped
    env.reset(seed=0)
    gc.collect()
    before = rss_mb()
    for _ in range(resets):
        env.reset()
    gc.collect()
    grown = rss_mb() - before
    return [
        record(
            f"RSS per Track-v0 env (6 modules, {count} envs)",
            track,
            "MB",
            "RSS per Ant-v5 env; ratio < 1: ours smaller",
            ant,
            0.0,
        ),
        record(
            f"RSS growth over {resets} Track-v0 resets", grown, "MB", "the target; ratio < 1: target met", 50.0, 0.0
        ),
    ]
