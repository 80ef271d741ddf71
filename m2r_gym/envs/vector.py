"""Many environments in one process: a Gymnasium ``VectorEnv`` whose envs step in parallel threads.

``gym.make_vec("m2r_gym/Track-v0", num_envs=N, vectorization_mode="vector_entry_point")`` returns a
:class:`M2rVectorEnv`. Each of its N envs draws its own assembly at every reset. An env step spends most of
its time in the compiled physics loop (:func:`m2r_gym.envs.physics.run_substeps`), which releases the GIL,
so the envs' physics runs in threads: the calling thread runs the envs' Python and one share of their
physics, and a :class:`~m2r_gym.envs.worker.PhysicsWorker` per other thread simulates its share meanwhile.
No process boundary, no pipe, no pickling.

The envs are the single-env classes themselves, stepped exactly as :class:`gymnasium.vector.SyncVectorEnv`
steps them (seeds ``seed + i``, the same autoreset conventions), so a vector env's trajectories equal N
single envs' (tested against ``SyncVectorEnv``); only the infos are batched by a faster equivalent of
Gymnasium's ``VectorEnv._add_info``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from m2r_gym.envs.base import M2rEnv
from m2r_gym.envs.config import check_time_limit
from m2r_gym.envs.locomotion import LocomotionEnv
from m2r_gym.envs.physics import run_many
from m2r_gym.envs.reach import ReachEnv
from m2r_gym.envs.track import TrackEnv
from m2r_gym.envs.worker import WAITS, PhysicsWorker, Share

Step = tuple[Any, float, bool, bool, dict[str, Any]]


def default_threads(num_envs: int) -> int:
    """One thread per core this process may run on, at most one per env (one where worker threads are not
    available: :data:`m2r_gym.envs.worker.WAITS`)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return max(1, min(num_envs, cores)) if WAITS is not None else 1


class M2rVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` envs of one task stepped by ``num_threads`` threads; Gymnasium's ``VectorEnv`` API.

    **Arguments**

    ===================== =================== =================================================================
    argument              default             meaning
    ===================== =================== =================================================================
    ``num_envs``          (required)          number of envs, each with its own random assembly
    ``num_threads``       cores, ≤ num_envs   threads stepping them: this one and ``num_threads − 1`` physics
                                              workers (1: in order, in the calling thread; 1 by default where
                                              workers are not available, off POSIX)
    ``autoreset_mode``    ``"NextStep"``      Gymnasium's ``AutoresetMode``: ``NEXT_STEP`` (Gymnasium's
                                              default: the step after an episode's end resets that env),
                                              ``SAME_STEP`` (reset at once; the last observation and info in
                                              ``info["final_obs"]``, ``info["final_info"]``) or ``DISABLED``
    ``env_wrappers``      ``()``              Gymnasium wrappers applied to each env, innermost first
    ``max_episode_steps`` ``None``            an upper bound on the envs' episodes (``gym.make_vec`` passes the
                                              id's registered one); a longer episode is a ``ValueError``
    ``**kwargs``                              the env's own arguments (its class docstring), the same for all
    ===================== =================== =================================================================

    ``reset(seed=s)`` seeds env ``i`` with ``s + i`` (or takes a list of seeds), as ``SyncVectorEnv`` does;
    ``options={"reset_mask": mask}`` resets only the envs of ``mask``. :meth:`step_envs` is the step with
    per-env infos (one dict per env), which the SB3 adapter (:class:`m2r_gym.learning.sb3.SB3VecEnv`) uses.
    """

    env_class: ClassVar[type[M2rEnv]] = M2rEnv

    def __init__(
        self,
        num_envs: int,
        num_threads: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        env_wrappers: Sequence[Callable[[gym.Env], gym.Env]] = (),
        max_episode_steps: int | None = None,
        **kwargs: Any,
    ) -> None:
        self.envs: list[gym.Env] = []
        self._pool: ThreadPoolExecutor | None = None  # set before any check: close() must work on a failed init
        self._workers: list[PhysicsWorker] = []
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs: expected a positive integer, got {num_envs!r}")
        threads = default_threads(num_envs) if num_threads is None else num_threads
        if not isinstance(threads, (int, np.integer)) or threads < 1:
            raise ValueError(f"num_threads: expected a positive integer, got {num_threads!r}")
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            modes = [m.value for m in AutoresetMode]
            raise ValueError(f"autoreset_mode: expected one of {modes}, got {autoreset_mode!r}") from None
        for _ in range(num_envs):
            env: gym.Env = self.env_class(**kwargs)
            for wrapper in env_wrappers:
                env = wrapper(env)
            self.envs.append(env)
        first = self.envs[0]
        check_time_limit(first.unwrapped.config, max_episode_steps=max_episode_steps)
        self.num_envs = int(num_envs)
        self.num_threads = int(min(threads, num_envs))
        self.render_mode = first.render_mode
        self.metadata = {**first.metadata, "autoreset_mode": self.autoreset_mode}
        self.single_observation_space, self.single_action_space = first.observation_space, first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._pool = ThreadPoolExecutor(self.num_threads - 1) if self.num_threads > 1 else None
        self._compiled_steps = not env_wrappers  # a wrapper's step() must run: then each env steps whole
        self._workers = [PhysicsWorker() for _ in range(self.num_threads - 1)] if self._compiled_steps else []
        self._own_share = Share()  # this thread's share
        self._needs_reset = np.zeros(self.num_envs, bool)  # NEXT_STEP: these envs reset at the next step
        self._last_obs: list[Any] = [None] * self.num_envs  # None: never reset

    @property
    def workers(self) -> tuple[PhysicsWorker, ...]:
        """The threads that step the shares of the envs after the first (``num_threads − 1``; none for wrapped
        envs, which step whole in a pool)."""
        return tuple(self._workers)

    @property
    def config(self):
        """The envs' shared options (one frozen config)."""
        return self.envs[0].unwrapped.config

    # ------------------------------------------------------------------ the Gymnasium API
    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset all envs (or those of ``options["reset_mask"]``); ``seed`` as in ``SyncVectorEnv``."""
        obs, infos = self.reset_envs(seed=seed, options=options)
        return obs, batch_infos(infos, self.num_envs)

    def reset_envs(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        """:meth:`reset` with the infos as a list, one dict per env (``None`` for an env not reset)."""
        seeds = self._seeds(seed)
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, bool)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (self.num_envs,)):
            raise ValueError(f"options['reset_mask']: expected a bool array of shape ({self.num_envs},)")
        todo = np.flatnonzero(mask)
        kwargs = {"options": options} if options else {}
        results = self._run([lambda i=i: self.envs[i].reset(seed=seeds[i], **kwargs) for i in todo])
        self._needs_reset[todo] = False
        infos: list[dict[str, Any] | None] = [None] * self.num_envs
        for i, (obs, info) in zip(todo, results, strict=True):
            self._last_obs[i], infos[i] = obs, info
        if any(obs is None for obs in self._last_obs):
            raise gym.error.ResetNeeded("the first reset() resets every env: no reset_mask")
        return self._batch_obs(self._last_obs), infos

    def step(self, actions):
        """One step of every env (autoreset by ``autoreset_mode``); infos batched as Gymnasium's."""
        obs, rewards, terminated, truncated, infos = self.step_envs(actions)
        return obs, rewards, terminated, truncated, batch_infos(infos, self.num_envs)

    def step_envs(self, actions):
        """:meth:`step` with the infos as a list, one dict per env (``final_obs``/``final_info`` inside)."""
        if any(obs is None for obs in self._last_obs):
            raise gym.error.ResetNeeded("call reset() on every env before step()")
        actions = self._check_actions(actions)
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and self._needs_reset.any():
            raise RuntimeError(f"autoreset disabled: reset envs {np.flatnonzero(self._needs_reset).tolist()} "
                               "(options={'reset_mask': ...}) before stepping them again")  # fmt: skip
        resetting = self._needs_reset.copy() if mode == AutoresetMode.NEXT_STEP else np.zeros(self.num_envs, bool)
        same_step = mode == AutoresetMode.SAME_STEP

        if self._compiled_steps:
            results = self._step_compiled(actions, resetting, same_step)
        else:
            results = self._run([self._step_task(i, actions[i], resetting[i], same_step) for i in range(self.num_envs)])
        rewards = np.zeros(self.num_envs)
        terminated, truncated = np.zeros(self.num_envs, bool), np.zeros(self.num_envs, bool)
        infos = []
        for i, r in enumerate(results):
            if resetting[i]:
                obs, info, rewards[i], terminated[i], truncated[i] = r
            else:
                obs, rewards[i], terminated[i], truncated[i], info = r
            self._last_obs[i] = obs
            infos.append(info)
        self._needs_reset = terminated | truncated
        return self._batch_obs(self._last_obs), rewards, terminated, truncated, infos

    def _step_task(self, i: int, action, reset: bool, same_step: bool) -> Callable[[], Any]:
        """Env ``i``'s step (or NEXT_STEP reset) as one task for :meth:`_run`."""
        env = self.envs[i]
        if reset:
            return lambda: (*env.reset(), 0.0, False, False)
        if same_step:
            return lambda: _autoreset(env, env.step(action))
        return lambda: env.step(action)

    def _step_compiled(self, actions: np.ndarray, resetting: np.ndarray, same_step: bool) -> list[Any]:
        """:meth:`_step_task`'s results for unwrapped envs: each env's :meth:`~m2r_gym.envs.base.M2rEnv.begin_step`
        in this thread, then its physics loop in one compiled call per thread over that thread's envs
        (:func:`~m2r_gym.envs.physics.run_many`, the GIL released throughout), then each
        :meth:`~m2r_gym.envs.base.M2rEnv.finish_step` here.

        The other threads are :class:`~m2r_gym.envs.worker.PhysicsWorker` s, ordered first, so they simulate
        while this thread prepares and simulates its own share; it then finishes its own envs while they may
        still run.
        """
        stepping = np.flatnonzero(~resetting)
        if not np.isfinite(actions[stepping]).all():  # checked before any physics runs: no env is left half-stepped
            raise ValueError("actions: expected finite values, got NaN or inf")
        shares = [stepping[k :: self.num_threads] for k in range(self.num_threads)]
        results: list[Any] = [None] * self.num_envs

        def begin(share) -> tuple:
            return tuple(self.envs[i].begin_step(actions[i]) for i in share)

        def finish(share, unstable) -> None:
            for i, blew_up in zip(share, unstable, strict=True):
                step = self.envs[i].finish_step(blew_up)
                results[i] = _autoreset(self.envs[i], step) if same_step else step

        ordered = [(worker, share) for worker, share in zip(self._workers, shares[1:], strict=True) if len(share)]
        running = []
        try:
            for worker, share in ordered:
                worker.start(begin(share))
                running.append(worker)
            if len(shares[0]):
                finish(shares[0], self._run_own_share(begin(shares[0])))
        finally:  # no worker is left running on inputs that the next step rewrites
            flags = [worker.wait() for worker in running]
        for (_, share), unstable in zip(ordered, flags, strict=True):
            finish(share, unstable)
        for i in np.flatnonzero(resetting):
            results[i] = self._step_task(i, None, True, False)()
        return results

    def _run_own_share(self, calls: tuple) -> np.ndarray:
        """Run this thread's share (argument tuples ``calls``) in one compiled call; which envs blew up."""
        self._own_share.take(calls)
        unstable = np.zeros(len(calls), bool)
        run_many(self._own_share.typed, unstable)
        return unstable

    def render(self) -> tuple[Any, ...] | None:
        """Each env's frame (``render_mode="rgb_array"``), as ``SyncVectorEnv`` does."""
        return tuple(env.render() for env in self.envs)

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Call (or read, if not callable) attribute ``name`` of every env."""
        values = [env.get_wrapper_attr(name) for env in self.envs]
        return tuple(v(*args, **kwargs) if callable(v) else v for v in values)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Attribute ``name`` of every env."""
        return tuple(env.get_wrapper_attr(name) for env in self.envs)

    def set_attr(self, name: str, values: Any) -> None:
        """Set attribute ``name`` of every env (one value for all, or a list of ``num_envs`` values)."""
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"set_attr: expected {self.num_envs} values, got {len(values)}")
        for env, v in zip(self.envs, values, strict=True):
            env.set_wrapper_attr(name, v)

    def close_extras(self, **kwargs: Any) -> None:
        if self._pool is not None:
            self._pool.shutdown()
        for worker in self._workers:
            worker.close()
        for env in self.envs:
            env.close()

    # ------------------------------------------------------------------ helpers
    def _seeds(self, seed: int | Sequence[int | None] | None) -> list[int | None]:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)):
            return [int(seed) + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed: expected an int or {self.num_envs} seeds, got {len(seeds)}")
        return seeds

    def _check_actions(self, actions) -> np.ndarray:
        shape = self.action_space.shape
        try:
            a = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"actions: expected an array of shape {shape}, got {type(actions).__name__}") from None
        if a.shape != shape:
            raise ValueError(f"actions: expected shape {shape}, got {a.shape}")
        return a  # each env checks (and clips) its own row

    def _run(self, tasks: Sequence[Callable[[], Any]]) -> list[Any]:
        """Each task's result, in order; the tasks run in the pool's threads and this one, each thread
        taking the next task when done with its last (assemblies differ in cost)."""
        results: list[Any] = [None] * len(tasks)
        todo = iter(range(len(tasks)))  # next() on a range iterator is atomic under the GIL

        def work() -> None:
            for k in todo:
                results[k] = tasks[k]()

        helpers = [self._pool.submit(work) for _ in range(self.num_threads - 1)] if self._pool is not None else []
        work()
        for f in helpers:
            f.result()  # re-raises a task's exception
        return results

    def _batch_obs(self, observations: Sequence[Any]):
        space = self.single_observation_space
        if isinstance(space, gym.spaces.Dict):
            return {k: _rows([o[k] for o in observations], space[k]) for k in space}
        return _rows(observations, space)


def _rows(arrays: Sequence[np.ndarray], space: gym.spaces.Box) -> np.ndarray:
    """``np.stack(arrays)`` in the space's dtype, filled row by row (twice as fast for a few small arrays)."""
    out = np.empty((len(arrays), *space.shape), space.dtype)
    for i, a in enumerate(arrays):
        out[i] = a
    return out


def _autoreset(env: gym.Env, step: Step) -> Step:
    """SAME_STEP autoreset of an env's step: at an episode's end reset at once, the last observation and info
    in the info."""
    obs, reward, terminated, truncated, info = step
    if terminated or truncated:
        final = {"final_obs": obs, "final_info": info}
        obs, info = env.reset()
        info = {**final, **info}
    return obs, reward, terminated, truncated, info


def batch_infos(infos: Sequence[dict[str, Any] | None], num_envs: int) -> dict[str, Any]:
    """Per-env infos (``None``: none) in Gymnasium's vector layout: per key an array over envs and a mask
    ``_key``, arrays typed by the first env's value, dicts recursively, ``final_obs`` an object array.

    The same result as folding ``gymnasium.vector.VectorEnv._add_info`` over the envs, built key by key
    rather than env by env (several times cheaper).
    """
    out: dict[str, Any] = {}
    first_info = infos[0] if len(infos) == num_envs else None
    if first_info and all(info and info.keys() == first_info.keys() for info in infos):  # the usual case
        keys, everyone, present = first_info.keys(), list(range(num_envs)), np.ones(num_envs, bool)
    else:
        keys, everyone, present = dict.fromkeys(k for info in infos if info for k in info), None, None
    for key in keys:
        idx = everyone or [i for i, info in enumerate(infos) if info and key in info]
        values = [infos[i][key] for i in idx]
        first = values[0]
        if key != "final_obs" and isinstance(first, dict):
            array: Any = batch_infos([info.get(key) if info else None for info in infos], num_envs)
        elif key != "final_obs" and (type(first) in (int, float, bool) or isinstance(first, np.number)):
            array = _spread(np.array(values, dtype=type(first)), idx, num_envs)
        elif key != "final_obs" and isinstance(first, np.ndarray):
            array = _spread(np.stack(values).astype(first.dtype, copy=False), idx, num_envs)
        else:
            array = np.full(num_envs, None, dtype=object)
            for i, v in zip(idx, values, strict=True):
                array[i] = v
        mask = present.copy() if present is not None else _spread(np.ones(len(idx), bool), idx, num_envs)
        out[key], out[f"_{key}"] = array, mask
    return out


def _spread(rows: np.ndarray, idx: list[int], num_envs: int) -> np.ndarray:
    """``rows`` (one per env of ``idx``) as an array over all ``num_envs`` envs, zeros for the others; ``rows``
    itself when every env has one (the usual case: no copy)."""
    if len(idx) == num_envs:
        return rows
    out = np.zeros((num_envs, *rows.shape[1:]), rows.dtype)
    out[idx] = rows
    return out


class TrackVectorEnv(M2rVectorEnv):
    """Vector ``m2r_gym/Track-v0`` (:class:`~m2r_gym.envs.track.TrackEnv`)."""

    env_class = TrackEnv


class ReachVectorEnv(M2rVectorEnv):
    """Vector ``m2r_gym/Reach-v0`` (:class:`~m2r_gym.envs.reach.ReachEnv`)."""

    env_class = ReachEnv


class LocomotionVectorEnv(M2rVectorEnv):
    """Vector ``m2r_gym/Locomotion-v0`` (:class:`~m2r_gym.envs.locomotion.LocomotionEnv`)."""

    env_class = LocomotionEnv
