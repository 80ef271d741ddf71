"""``m2r bench startup``: ``import m2r_gym`` and the first Track-v0 step in fresh processes, cold (an empty
numba cache: the first use after an install) and warm, vs ``import mujoco`` in a fresh process.

numba compiles the package's kernels at their first use, not at import, and keeps them in its disk cache
(docs/install.md). A cold run gets an empty ``NUMBA_CACHE_DIR`` of its own; a warm run uses this process's
cache (``NUMBA_CACHE_DIR`` if set, else the package's ``__pycache__`` folders), filled by an untimed run first.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import tempfile
from typing import Any

from m2r_gym.util.timing import LOWER_IS_FASTER, median_record

# one fresh process: the seconds of `import m2r_gym`, then of the first Track-v0 step (make, reset, step)
_PROBE = """
import json, time
t0 = time.perf_counter()
import m2r_gym
t1 = time.perf_counter()
import gymnasium as gym
import numpy as np
env = gym.make("m2r_gym/Track-v0")
env.reset(seed=0)
env.step(np.zeros(env.action_space.shape, env.action_space.dtype))
t2 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "first_step": t2 - t1}))
"""
_REFERENCE = "import json, time; t0 = time.perf_counter(); import mujoco; print(json.dumps(time.perf_counter() - t0))"
FIRST_STEP = "first Track-v0 step after the import (make, reset, step)"
NOTICE = "compiling the dynamics kernels"  # in the line the package prints when numba compiles (kernels.py)
TIMEOUT_S = 900


def _fresh_process(code: str, cache_dir: str | None = None) -> tuple[Any, bool]:
    """What ``code`` prints (JSON, its last line) in a fresh Python process, and whether the process printed
    the compile notice; ``cache_dir``: its ``NUMBA_CACHE_DIR`` (default: this process's)."""
    env = dict(os.environ, **({"NUMBA_CACHE_DIR": cache_dir} if cache_dir else {}))
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          timeout=TIMEOUT_S, check=False)  # fmt: skip
    if done.returncode != 0:
        raise RuntimeError(f"a startup probe failed (exit {done.returncode}):\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1]), NOTICE in done.stderr


def _runs(repeats: int, cold: bool) -> tuple[dict[str, list[float]], list[float], int]:
    """``repeats`` probes (each cold one in an empty cache), each followed by an ``import mujoco``: the probes'
    seconds by phase, the references' seconds, and how many probes printed the compile notice."""
    times: dict[str, list[float]] = {"import": [], "first_step": []}
    reference, notices = [], []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory(prefix="m2r-numba-") if cold else contextlib.nullcontext() as cache:
            probe, notice = _fresh_process(_PROBE, cache)
        for phase, seconds in probe.items():
            times[phase].append(seconds)
        notices.append(notice)
        reference.append(_fresh_process(_REFERENCE)[0])
    return times, reference, sum(notices)


def bench_startup(repeats: int = 5, cold_repeats: int = 3) -> list[dict[str, Any]]:
    """Median seconds of ``import m2r_gym`` and of the first Track-v0 step after it, ``cold_repeats`` times
    cold and ``repeats`` times warm (``cold_repeats=0``: warm only), against ``import mujoco`` in a fresh
    process, measured between them. ``details["compile_notices"]``: how many of the ``details["processes"]``
    printed the compile notice (cold: all; warm: none)."""
    ref = f"import mujoco (fresh process); {LOWER_IS_FASTER}"
    if repeats:
        _fresh_process(_PROBE)  # fills this process's cache if it is empty: warm runs load, never compile
    records, all_refs = [], []
    for state, count in (("cold", cold_repeats), ("warm", repeats)):
        if count == 0:
            continue
        times, reference, notices = _runs(count, cold=state == "cold")
        all_refs += reference
        details = {"compile_notices": notices, "processes": count}
        what = "empty numba cache" if state == "cold" else "numba cache filled"
        records += [
            median_record(f"{figure}, {state} ({what})", times[phase], "s", ref, reference, details)
            for phase, figure in (("import", "import m2r_gym"), ("first_step", FIRST_STEP))
        ]
    return [*records, median_record("import mujoco (reference)", all_refs, "s", ref, all_refs)]
