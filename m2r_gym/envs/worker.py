"""A thread that steps a share of a vector env's envs whenever it is told to, without the GIL in between.

:class:`~m2r_gym.envs.vector.M2rVectorEnv` gives each extra thread a share of its envs. Each env's physics
loop has one argument tuple per assembly, refreshed in place at every step
(:meth:`~m2r_gym.envs.base.M2rEnv.begin_step`). So a share's tuples can be handed over once, as a numba
typed list, to a compiled loop (:func:`serve`) that waits for orders and runs the share's physics
(:func:`~m2r_gym.envs.physics.run_many`). Orders and completions are counters in a shared array, read and
written with memory fences.

The worker never returns to Python between steps: an order costs no thread wake-up, no queue and no GIL
handoff. A pool thread (``ThreadPoolExecutor``) needs the GIL to start each call and to report its end, so
it waits for the calling thread's Python at both ends (docs/scaling.md measures the difference). While idle
the worker yields its core (``sched_yield``), then naps for 50 µs; after about 20 ms it leaves the compiled
loop to wait on an event, so an idle vector env costs no CPU.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import threading

import numpy as np
from llvmlite import ir
from numba import njit, typeof, types
from numba.extending import intrinsic
from numba.typed import List

from m2r_gym.envs.physics import run_many


def _libc_waits() -> tuple[int, int] | None:
    """Addresses of ``sched_yield`` and ``usleep`` in the C library (POSIX), or ``None`` elsewhere."""
    if os.name != "posix":
        return None
    libc = ctypes.CDLL(ctypes.util.find_library("c"))
    return tuple(ctypes.cast(getattr(libc, f), ctypes.c_void_p).value for f in ("sched_yield", "usleep"))


WAITS = _libc_waits()  #: ``(sched_yield, usleep)`` addresses; ``None``: no worker threads on this platform
SPINS = 500  # a worker's idle rounds of sched_yield before its naps (a few hundred µs)
NAPS = 300  # then this many naps of NAP_US, then it leaves the compiled loop
NAP_US = 50
WAIT_SPINS = 20_000  # the ordering thread's rounds of sched_yield waiting for a step (milliseconds), then naps
WAIT_LIMIT_S = 60.0  # a step not done by then is an error, not a hang


@intrinsic
def _fence(typingctx):
    """A sequentially consistent memory fence: the orders and completions are seen after the data they cover."""

    def codegen(context, builder, signature, args):
        builder.fence("seq_cst")
        return context.get_dummy_value()

    return types.void(), codegen


@intrinsic
def _call_c(typingctx, fn, arg):
    """``fn(arg)`` for a C function ``int fn(unsigned)`` at address ``fn`` (``sched_yield`` ignores ``arg``)."""

    def codegen(context, builder, signature, args):
        i32 = ir.IntType(32)
        f = builder.inttoptr(args[0], ir.FunctionType(i32, [i32]).as_pointer())
        builder.call(f, [builder.trunc(args[1], i32)])
        return context.get_dummy_value()

    return types.void(types.intp, types.intp), codegen


@njit(cache=True, nogil=True)
def _idle(rounds, spins, yield_fn, sleep_fn) -> None:
    """One idle round of a waiting thread: yield the core, or nap once the wait has lasted ``spins`` rounds."""
    if rounds < spins:
        _call_c(yield_fn, 0)
    else:
        _call_c(sleep_fn, NAP_US)


@njit(cache=True, nogil=True)
def serve(calls, unstable, counters, yield_fn, sleep_fn) -> bool:
    """Run ``run_many(calls, unstable)`` once per order; return ``True`` when told to stop, ``False`` after
    ``SPINS + NAPS`` idle rounds.

    ``counters[0]`` is the last order (an increasing step number; −1: stop), ``counters[1]`` the last step
    done. Only the ordering thread writes the first and only this one the second."""
    done, rounds = counters[1], 0
    while True:
        _fence()
        order = counters[0]
        if order < 0:
            return True
        if order == done:
            if rounds >= SPINS + NAPS:
                return False
            _idle(rounds, SPINS, yield_fn, sleep_fn)
            rounds += 1
            continue
        run_many(calls, unstable)
        done, rounds = order, 0
        _fence()
        counters[1] = done


@njit(cache=True, nogil=True)
def _order(counters, step) -> None:
    _fence()
    counters[0] = step


@njit(cache=True, nogil=True)
def _wait_done(counters, step, yield_fn, sleep_fn, limit) -> bool:
    """Whether step ``step`` was done within ``limit`` idle rounds."""
    for rounds in range(limit):
        _fence()
        if counters[1] == step:
            return True
        _idle(rounds, WAIT_SPINS, yield_fn, sleep_fn)
    return False


def _work(calls, unstable, counters, wake: threading.Event) -> None:
    """A worker thread: :func:`serve` until told to stop, waiting on ``wake`` whenever it has been idle long."""
    while not serve(calls, unstable, counters, *WAITS):
        counters[2] = 1
        wake.wait()
        wake.clear()
        counters[2] = 0


def typed_calls(calls: tuple) -> List:
    """``calls`` (physics-loop argument tuples of one type) as a numba typed list: compiled code takes it as
    one object, where a tuple of tuples is typed argument by argument at every call."""
    typed = List.empty_list(typeof(calls[0]))
    for call in calls:
        typed.append(call)
    return typed


class Share:
    """One share's argument tuples and their typed list, built again only when the tuples change (an env of
    the share reset or reconfigured: it has a new tuple)."""

    def __init__(self) -> None:
        self.calls: tuple = ()
        self.typed: List | None = None

    def take(self, calls: tuple) -> bool:
        """Hold ``calls``; whether they are new tuples (then :attr:`typed` is a new list)."""
        if len(calls) == len(self.calls) and all(a is b for a, b in zip(calls, self.calls, strict=True)):
            return False
        self.calls, self.typed = calls, typed_calls(calls)
        return True


class PhysicsWorker:
    """A thread running :func:`serve` on one share of envs' argument tuples: :meth:`start` a step, then
    :meth:`wait` for it. New tuples (an env reset or reconfigured) start a new thread on them."""

    def __init__(self) -> None:
        if WAITS is None:
            raise RuntimeError("worker threads need the POSIX sched_yield and usleep; use num_threads=1")
        self._share = Share()
        self._counters = np.zeros(3, np.int64)
        self._thread: threading.Thread | None = None
        self._step = 0

    def start(self, calls: tuple) -> None:
        """Order one step of the envs whose argument tuples are ``calls`` (their inputs already written)."""
        if self._share.take(calls):
            self.close()
            self._unstable = np.zeros(len(calls), bool)
            self._counters = counters = np.zeros(3, np.int64)  # order, done, waiting on the event
            self._step = 0
            self._wake = wake = threading.Event()
            args = (self._share.typed, self._unstable, counters, wake)
            self._thread = threading.Thread(target=_work, args=args, name="m2r-physics", daemon=True)
            self._thread.start()
        self._step += 1
        _order(self._counters, self._step)
        self._wake.set()  # in case it waits on the event (a no-op while it runs the compiled loop)

    def wait(self) -> np.ndarray:
        """Wait for the step :meth:`start` ordered; which of its envs blew up (a new array)."""
        if not _wait_done(self._counters, self._step, *WAITS, WAIT_SPINS + int(WAIT_LIMIT_S * 1e6 / NAP_US)):
            raise RuntimeError(f"a physics worker thread did not finish its step within {WAIT_LIMIT_S:g} s")
        return self._unstable.copy()

    @property
    def asleep(self) -> bool:
        """Whether the thread, idle for a while, has left its compiled loop to wait on an event (no CPU)."""
        return bool(self._counters[2])

    def close(self) -> None:
        """Stop the thread (after the step it is running)."""
        if self._thread is not None:
            _order(self._counters, -1)
            self._wake.set()
            self._thread.join()
            self._thread = None
