"""``m2r bench vec``: throughput of Track-v0 in 1 and 2 worker processes vs one in-process env.

CartPole-v1 in one worker process against CartPole in-process gives the pipe's round-trip cost on this
machine, which a worker's env step must outweigh for multiprocessing to pay.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from m2r_gym.bench.envs import ENV_KWARGS
from m2r_gym.bench.timing import env_steps_per_second, median_record

IN_PROCESS = "one in-process env steps/s; ratio > 1: the vector env faster"


def _make_track():
    import gymnasium as gym

    import m2r_gym  # noqa: F401  (registers the environments in the worker)

    return gym.make("m2r_gym/Track-v0", **ENV_KWARGS)


def _make_cartpole():
    import gymnasium as gym

    return gym.make("CartPole-v1")


def _vec_steps_per_second(venv, n_envs: int, steps: int, sb3: bool) -> float:
    """Total env steps per second (all workers) with zero actions; both APIs reset finished envs themselves."""
    shape = venv.action_space.shape
    action = np.zeros((n_envs, *shape[-1:]), np.float32) if shape else np.zeros(n_envs, np.int64)
    if sb3:
        venv.reset()
    else:
        venv.reset(seed=0)
    for _ in range(20):
        venv.step(action)
    t0 = time.perf_counter()
    for _ in range(steps):
        venv.step(action)
    return n_envs * steps / (time.perf_counter() - t0)


def bench_vec(repeats: int = 3, steps: int = 1000, workers: tuple[int, ...] = (1, 2)) -> list[dict[str, Any]]:
    """SB3 ``SubprocVecEnv`` and Gymnasium ``AsyncVectorEnv`` with 1 and 2 workers vs one in-process env."""
    import gymnasium as gym

    single = _make_track()
    ref = [env_steps_per_second(single, steps, seed=r) for r in range(repeats)]
    records = []
    for k in workers:
        for label, sb3 in (("SB3 SubprocVecEnv", True), ("Gymnasium AsyncVectorEnv", False)):
            if sb3:
                from stable_baselines3.common.vec_env import SubprocVecEnv

                venv = SubprocVecEnv([_make_track] * k)
            else:
                venv = gym.vector.AsyncVectorEnv([_make_track] * k)
            try:
                rates = [_vec_steps_per_second(venv, k, steps // k, sb3) for _ in range(repeats)]
            finally:
                venv.close()
            name = f"Track-v0 residual, {label}, {k} process{'es' if k > 1 else ''}"
            records.append(median_record(name, rates, "steps/s", IN_PROCESS, ref))
    records.append(median_record("Track-v0 residual, in-process (reference)", ref, "steps/s", IN_PROCESS, ref))
    # the per-message cost of the pipe, on an env that costs nothing: what a worker process must amortise
    from stable_baselines3.common.vec_env import SubprocVecEnv

    cartpole = _make_cartpole()
    ref = [env_steps_per_second(cartpole, steps, seed=r) for r in range(repeats)]
    venv = SubprocVecEnv([_make_cartpole])
    try:
        rates = [_vec_steps_per_second(venv, 1, steps, True) for _ in range(repeats)]
    finally:
        venv.close()
    cartpole_ref = "CartPole-v1 in-process steps/s; ratio > 1: the worker process faster"
    records.append(median_record("CartPole-v1, SB3 SubprocVecEnv, 1 process", rates, "steps/s", cartpole_ref, ref))
    return records
