"""The numba plumbing of the dynamics kernels: compile options, compiling at first use, the compile notice and
views into flat buffers. The math is in :mod:`m2r_gym.dynamics.spatial` and :mod:`m2r_gym.dynamics.recursions`.

Every kernel compiles at its first use, not at import, and then loads from numba's disk cache; the first
compile in a process prints one line to stderr (docs/install.md: about half a minute for the first Track-v0
step after an install).
"""

from __future__ import annotations

import sys

from numba import carray, njit, types
from numba.core import event
from numba.core.compiler_lock import global_compiler_lock
from numba.extending import intrinsic

# error_model="numpy": no Python-style zero-division checks in the inner loops (inputs are checked first);
# fastmath "contract" only fuses a·b + c into FMAs (one rounding instead of two; 15 % off an RNEA), nothing
# that assumes finite values or reorders sums
FLAGS = {"cache": True, "error_model": "numpy", "fastmath": {"contract"}}
jit = njit(**FLAGS)  #: a kernel compiled on its own
jit_inline = njit(**FLAGS, inline="always")  #: a helper inlined into the kernels that call it

# Compiling is lazy (every kernel at its first use, then loaded from numba's disk cache); numba fires its
# "numba:compile" event only when it has to compile, not when it loads from the cache.
COMPILE_SECONDS = 30  #: the first Track-v0 step with an empty cache, measured (docs/install.md)


class _CompileNotice(event.Listener):
    """One line on stderr when numba first compiles one of the package's kernels in this process."""

    def __init__(self) -> None:
        self.printed = False

    def on_start(self, ev: event.Event) -> None:
        module = ev.data["dispatcher"].py_func.__module__ or ""  # None for a function made by exec()
        if not self.printed and module.startswith("m2r_gym."):
            self.printed = True
            print(f"m2r_gym: compiling the dynamics kernels, once after an install: about {COMPILE_SECONDS} s",
                  file=sys.stderr, flush=True)  # fmt: skip

    def on_end(self, ev: event.Event) -> None:
        pass


event.register("numba:compile", _CompileNotice())


def entry(signature: str, **options: object):
    """Compile for exactly ``signature`` at the first use, not at import: other argument types then raise
    ``TypeError`` instead of compiling a new specialisation, so the Python methods can call an entry point
    without checking types first.

    ``njit(signature)`` would compile at import (a minute with an empty cache). Here numba's dispatcher is
    lazy, and its ``compile`` is replaced by one that, at the first call (from Python or from compiled code),
    compiles (or loads from the disk cache) ``signature``, whatever the arguments, and then disables
    compiling: what ``njit(signature)`` does at import. Threads that reach it together wait for the first
    one's compile, then find it done (tests/test_startup.py)."""

    def decorate(fn):
        dispatcher = njit(**FLAGS, **options)(fn)
        numba_compile, compiled = dispatcher.compile, []

        def compile_declared(sig):
            with global_compiler_lock:  # numba's (reentrant): the lock a compile from compiled code holds
                if not compiled:
                    numba_compile(signature)
                    dispatcher.disable_compile()
                    compiled.append(signature)
            return dispatcher  # a call from Python re-enters it: the compiled overload, or TypeError

        dispatcher.compile = compile_declared
        return dispatcher

    return decorate


def batch_entry(signature: str):
    """:func:`entry` for a batch kernel: its rows split into ``data.shape[0]`` chunks, one workspace (row of
    ``data``) each. One chunk runs in the calling thread; several run in numba's threads (``prange``, at most
    ``numba.get_num_threads()`` at once)."""
    return entry(signature, parallel=True)


@intrinsic
def _pointer_to(typingctx, x, o):
    """Pointer to entry ``o`` of the C-contiguous 1-D array ``x``."""
    if not (isinstance(x, types.Array) and x.ndim == 1 and x.layout == "C" and isinstance(o, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        return builder.gep(context.make_array(signature.args[0])(context, builder, value=args[0]).data, [args[1]])

    return types.CPointer(x.dtype)(x, o), codegen


@jit_inline
def view(x, o, shape):
    """The entries of the flat array ``x`` from offset ``o`` as a C-contiguous array of ``shape`` (the caller
    checks that ``x`` is long enough).

    ``carray`` on a pointer into ``x``: a view that the compiler knows is C-contiguous (``as_strided`` gives an
    any-layout view: every index then multiplies by a stride) and that carries no reference count (a view
    of an array from Python does: two calls each), at no runtime cost (``reshape`` calls a runtime helper,
    ≈ 30 ns). It lives as long as ``x``: within the kernel call. Together these halved the kernels' time.
    """
    return carray(_pointer_to(x, o), shape)


@jit_inline
def carve(x, o, rows, cols):
    """``rows × cols`` entries of ``x`` from offset ``o`` as a 2-D :func:`view`, and the offset after them."""
    return view(x, o, (rows, cols)), o + rows * cols
