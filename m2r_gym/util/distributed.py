"""Independent jobs run in this process or as Ray tasks, and the Ray session they run in (docs/scaling.md).

Ray is optional (``pip install "m2r_gym[ray]"``) and imported only inside these functions
(:func:`m2r_gym.util.extras.require`), so the core package never needs it. :func:`map_jobs` is the one
implementation of "run these jobs" for both paths: the same function runs every job, and the results come
back in the order of the jobs either way.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager, contextmanager, nullcontext
from types import ModuleType
from typing import TypeVar

from m2r_gym.util.errors import UserError
from m2r_gym.util.extras import require

J = TypeVar("J")
R = TypeVar("R")
CONNECT_TIMEOUT_S = 5.0


def check_reachable(address: str) -> None:
    """Fail fast, with one line, when nothing listens at a ``HOST:PORT`` (or ``ray://HOST:PORT``) address;
    other forms (``auto``) are left to Ray."""
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host:
        if address != "auto":
            raise ValueError(f"--address: expected HOST:PORT (e.g. 10.0.0.1:6379) or auto, got {address!r}")
        return
    if not port.isdigit():
        raise ValueError(f"--address: expected HOST:PORT with a numeric port, got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise UserError(f"--address {address}: no Ray head node reachable ({exc.strerror or exc}); start one "
                        "with `ray start --head --port 6379` (docs/scaling.md)") from None  # fmt: skip


def local_cpus() -> int:
    """The CPUs this process may run on (its affinity mask, not the host's count)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


@contextmanager
def ray_session(address: str | None = None, num_cpus: int | None = None) -> Iterator[ModuleType]:
    """Ray, connected for the duration of the block; yields the ``ray`` module.

    A session already running in this process (a test's, a notebook's) is used as it is and left running
    (then ``address`` must be ``None``). Otherwise ``address`` connects to a running cluster (``ray start
    --head``), and without it a local Ray with ``num_cpus`` CPUs (default: :func:`local_cpus`) is started;
    either is shut down at the end.
    """
    ray = require("ray", "Ray workers")
    if ray.is_initialized():
        if address is not None:
            raise ValueError(f"--address {address}: Ray is already running in this process; leave the address out "
                             "to use that session")  # fmt: skip
        yield ray
        return
    if address is not None:
        check_reachable(address)
    try:
        if address is None:
            ray.init(num_cpus=num_cpus or local_cpus(), include_dashboard=False)
        else:
            ray.init(address=address)
    except ConnectionError as exc:  # also Ray's authentication errors, whose message says what to do
        raise UserError(f"--address {address}: cannot connect to Ray: {exc}") from None
    try:
        yield ray
    finally:
        ray.shutdown()


def workers_session(use_ray: bool, address: str | None = None) -> AbstractContextManager:
    """The Ray session of a ``use_ray`` command (:func:`ray_session`); nothing otherwise."""
    if address is not None and not use_ray:
        raise ValueError("address: a Ray cluster address needs Ray (--ray --address ADDR)")
    return ray_session(address) if use_ray else nullcontext()


def map_jobs(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    remote: bool = False,
    on_result: Callable[[J, R], None] | None = None,
) -> list[R]:
    """``[fn(job) for job in jobs]``, in this process or with ``remote=True`` as one Ray task per job (one
    CPU each, inside a :func:`ray_session`).

    ``fn`` and what it closes over are sent to each Ray worker once; a job should be small (indices,
    names). ``on_result(job, result)`` is called as each job finishes (in completion order on Ray).
    """
    if not remote:
        results = []
        for job in jobs:
            results.append(fn(job))
            if on_result is not None:
                on_result(job, results[-1])
        return results
    ray = require("ray", "Ray workers")
    if not ray.is_initialized():
        raise RuntimeError("map_jobs(remote=True): no Ray session (run inside ray_session())")
    task = ray.remote(num_cpus=1)(fn)
    index = {task.remote(job): k for k, job in enumerate(jobs)}
    results, pending = [None] * len(jobs), list(index)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        k = index[done[0]]
        results[k] = ray.get(done[0])
        if on_result is not None:
            on_result(jobs[k], results[k])
    return results
