"""``m2r bench vec``: many Track-v0 envs in one process (threads) or in worker processes, vs one env.

Every row steps the same kind of work: Track-v0 residual mode, 6-module assemblies, zero actions, resets
outside the timed window. The thread-stepped :class:`~m2r_gym.envs.vector.M2rVectorEnv` with ``n_envs``
envs (seeds ``r … r + n_envs − 1``) is timed against one in-process env stepping the same ``n_envs``
assemblies in turn, the same number of steps each. The worker-process vector envs (SB3 ``SubprocVecEnv``,
Gymnasium ``AsyncVectorEnv``: one process per env) step the first 1 or 2 of those assemblies.

The physics limit of one env is the physics of the very steps it takes: each step's compiled loop (its
20 ``mj_step`` and 20 control-law evaluations, :func:`~m2r_gym.envs.physics.run_substeps`), all of an
episode's steps replayed in one compiled call through the same states (:func:`replay_physics`): what the
env's steps would cost with no Python around them.

CartPole-v1 in one worker process against CartPole in-process gives the pipe's round-trip cost on this
machine, which a worker's env step must outweigh for multiprocessing to pay.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numba import njit

from m2r_gym.envs.physics import run_many
from m2r_gym.envs.worker import typed_calls
from m2r_gym.tools.bench.envs import ENV_KWARGS
from m2r_gym.util.timing import env_steps_per_second, median_record

IN_PROCESS = "one in-process env steps/s (the same assemblies in turn); ratio > 1: the vector env faster"
TRACK = "m2r_gym/Track-v0"


def _make_track():
    import gymnasium as gym

    import m2r_gym.envs  # noqa: F401  (registers the environments in the worker)

    return gym.make(TRACK, **ENV_KWARGS)


def _processes(label: str, k: int) -> str:
    return f"{label}, {k} process{'es' if k > 1 else ''}"


def _make_cartpole():
    import gymnasium as gym

    return gym.make("CartPole-v1")


def replay_physics(env, steps: int) -> float:
    """Wall seconds of the physics of ``env``'s next ``steps`` zero-action steps, without the Python around it.

    Each step's arguments come from :meth:`~m2r_gym.envs.base.M2rEnv.begin_step` (and
    :meth:`~m2r_gym.envs.base.M2rEnv.finish_step`, run with the physics held back), with a copy of its
    :attr:`~m2r_gym.envs.base.M2rEnv.step_inputs`; with zero actions they do not depend on the state, so
    running them afterwards in one compiled call (:func:`~m2r_gym.envs.physics.run_many` over a numba typed
    list of them) steps the plant through exactly the states ``env.step`` would (tested) and leaves the env
    where ``steps`` calls of ``env.step`` would."""
    u = env.unwrapped
    zero = np.zeros(env.action_space.shape)
    calls = []
    for _ in range(steps):
        call = u.begin_step(zero)
        inputs = {id(x) for x in u.step_inputs}  # rewritten by the next begin_step: this step's are copied
        calls.append(tuple(x.copy() if id(x) in inputs else x for x in call))
        u.finish_step(False)
    calls, unstable = typed_calls(calls), np.zeros(steps, bool)  # a typed list: one compile for any length
    t0 = time.perf_counter()
    run_many(calls, unstable)
    return time.perf_counter() - t0


def _single_and_limit(env, seeds: range, steps: int) -> tuple[float, float]:
    """Steps/s of one env through the assemblies of ``seeds`` (``steps`` zero-action steps each, resets
    untimed), and of its physics limit: :func:`replay_physics` of the same steps, timed right after each
    assembly's run so that the machine's load drifts little between the two."""
    action = np.zeros(env.action_space.shape, np.float32)
    wall = limit = 0.0
    for seed in seeds:
        env.reset(seed=seed)
        t0 = time.perf_counter()
        for _ in range(steps):
            env.step(action)
        wall += time.perf_counter() - t0
        env.reset(seed=seed)
        limit += replay_physics(env, steps)
    return len(seeds) * steps / wall, len(seeds) * steps / limit


@njit(nogil=True)
def _repeat_share(repeats: int, calls, unstable) -> None:
    for _ in range(repeats):
        run_many(calls, unstable)


def _physics_in_threads(envs: list, steps: int, seed: int, threads: int) -> tuple[float, float]:
    """Steps/s of the compiled physics of ``len(envs)`` envs' first steps split into ``threads`` shares as
    :class:`~m2r_gym.envs.vector.M2rVectorEnv` splits them (:func:`~m2r_gym.envs.physics.run_many`, each
    repeated ``steps`` times in compiled code): the shares one after the other, and in one thread each. The
    vector env's physics with no Python around it: how far the physics alone scales over threads here."""
    import threading

    calls = []
    for k, env in enumerate(envs):
        env.reset(seed=seed + k)
        calls.append(env.unwrapped.begin_step(np.zeros(env.action_space.shape)))
    shares = [(typed_calls(tuple(calls[k::threads])), np.zeros(len(calls[k::threads]), bool)) for k in range(threads)]
    for share in shares:
        _repeat_share(1, *share)  # compiled on the first call
    t0 = time.perf_counter()
    for share in shares:
        _repeat_share(steps, *share)
    serial = len(calls) * steps / (time.perf_counter() - t0)
    workers = [threading.Thread(target=_repeat_share, args=(steps, *share)) for share in shares]
    t0 = time.perf_counter()
    for t in workers:
        t.start()
    for t in workers:
        t.join()
    return serial, len(calls) * steps / (time.perf_counter() - t0)


def _vec_steps_per_second(venv, n_envs: int, steps: int, seed: int, sb3: bool) -> float:
    """Total env steps per second (all envs) with zero actions; resets before the timed window."""
    shape = venv.action_space.shape
    action = np.zeros((n_envs, *shape[-1:]), np.float32) if shape else np.zeros(n_envs, np.int64)
    if sb3:
        venv.seed(seed)
        venv.reset()
    else:
        venv.reset(seed=seed)
    venv.step(action)  # first step out of the window (first allocations)
    t0 = time.perf_counter()
    for _ in range(steps):
        venv.step(action)
    return n_envs * steps / (time.perf_counter() - t0)


def bench_vec(repeats: int = 5, steps: int = 160, n_envs: int = 8, workers: tuple[int, ...] = (1, 2)):
    """The thread-stepped vector env (``n_envs`` envs; all cores, and 1 thread), SB3 ``SubprocVecEnv`` and
    Gymnasium ``AsyncVectorEnv`` with 1 and 2 worker processes, and one env's physics limit, each against
    one in-process env; all interleaved repeat by repeat, so load on the machine hits every row alike.
    ``steps``: env steps per env (per assembly for the single env) in each repeat."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from m2r_gym.envs.vector import default_threads

    single = _make_track()
    threads = default_threads(n_envs)
    ours = {k: gym.make_vec(TRACK, n_envs, vectorization_mode="vector_entry_point", num_threads=k, **ENV_KWARGS)
            for k in sorted({threads, 1})}  # fmt: skip
    procs = {}
    for k in workers:
        procs[_processes("SB3 SubprocVecEnv", k)] = (SubprocVecEnv([_make_track] * k), k, True)
        procs[_processes("Gymnasium AsyncVectorEnv", k)] = (gym.vector.AsyncVectorEnv([_make_track] * k), k, False)
    physics = [_make_track() for _ in range(n_envs)]
    rates: dict[str, list[float]] = {
        "single": [],
        "limit": [],
        "physics serial": [],
        "physics threads": [],
        **{f"ours{k}": [] for k in ours},
        **{p: [] for p in procs},
    }
    single.reset(seed=0)
    replay_physics(single, steps)  # compiled on the first call
    try:
        for r in range(repeats):
            seeds = range(r * n_envs, (r + 1) * n_envs)
            for key, rate in zip(("single", "limit"), _single_and_limit(single, seeds, steps), strict=True):
                rates[key].append(rate)
            serial, parallel = _physics_in_threads(physics, steps, seeds[0], threads)
            rates["physics serial"].append(serial)
            rates["physics threads"].append(parallel)
            for k, venv in ours.items():
                rates[f"ours{k}"].append(_vec_steps_per_second(venv, n_envs, steps, seeds[0], False))
            for name, (venv, k, sb3) in procs.items():
                rates[name].append(_vec_steps_per_second(venv, k, steps * n_envs // k, seeds[0], sb3))
    finally:
        for venv, _, _ in procs.values():
            venv.close()
        for venv in ours.values():
            venv.close()
    details = {"n_envs": n_envs, "threads": threads, "cores": default_threads(1 << 16), **ENV_KWARGS}
    name = f"Track-v0 residual, M2rVectorEnv, {n_envs} envs"
    label = {1: "1 thread", threads: "one thread per core"}  # one row when there is one core
    records = [median_record(f"{name}, {label[k]}", rates[f"ours{k}"], "steps/s", IN_PROCESS, rates["single"],
                             {**details, "threads": k}) for k in sorted(ours, reverse=True)]  # fmt: skip
    p = _processes("SB3 SubprocVecEnv", max(workers))
    records.append(median_record(f"{name} (one thread per core) vs {p}", rates[f"ours{threads}"], "steps/s",
                                 f"{p} steps/s; ratio > 1: ours faster", rates[p], details))  # fmt: skip
    for p in procs:
        records.append(median_record(f"Track-v0 residual, {p}", rates[p], "steps/s", IN_PROCESS, rates["single"]))
    records.append(median_record("Track-v0 residual, one env (reference)", rates["single"], "steps/s", IN_PROCESS,
                                 rates["single"]))  # fmt: skip
    records.append(median_record("Track-v0 residual, one env vs its physics limit", rates["single"], "steps/s",
                                 "the physics limit steps/s (the same steps' compiled physics loops alone, "
                                 "replayed in one compiled call); ratio ≤ 1, 1: no Python overhead", rates["limit"],
                                 details))  # fmt: skip
    records.append(median_record(f"{name}, its compiled physics alone, {threads} shares in one thread each",
                                 rates["physics threads"], "steps/s", "the same shares one after the other; "
                                 "ratio > 1: the threads faster", rates["physics serial"], details))  # fmt: skip
    records.append(_cartpole_pipe(repeats, steps * n_envs))
    return records


def _cartpole_pipe(repeats: int, steps: int) -> dict[str, Any]:
    """The per-message cost of the pipe, on an env that costs nothing: what a worker process must amortise."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    cartpole = _make_cartpole()
    ref = [env_steps_per_second(cartpole, steps, seed=r) for r in range(repeats)]
    venv = SubprocVecEnv([_make_cartpole])
    try:
        rates = [_vec_steps_per_second(venv, 1, steps, r, True) for r in range(repeats)]
    finally:
        venv.close()
    label = "CartPole-v1 in-process steps/s; ratio > 1: the worker process faster"
    return median_record("CartPole-v1, SB3 SubprocVecEnv, 1 process", rates, "steps/s", label, ref)
