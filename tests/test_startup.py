"""Startup: ``import m2r_gym`` compiles nothing, the kernels compile at first use with one notice, and
``m2r bench startup``'s records (warm only here: a cold run compiles every kernel, about a minute)."""

from __future__ import annotations

import os
import re
import subprocess
import sys

from m2r_gym.tools.bench import SUITES
from m2r_gym.tools.bench.startup import FIRST_STEP, NOTICE, bench_startup


def _python(code: str, **env: str) -> subprocess.CompletedProcess:
    """``code`` in a fresh Python process (with ``env`` added to this one's)."""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**os.environ, **env},
                          timeout=600, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr
    return done


def test_import_compiles_nothing_and_an_entry_point_compiles_its_signature_only():
    _python("""
import sys
import numpy as np
import m2r_gym
from numba.core.dispatcher import Dispatcher
found = [(name, k, v) for name, mod in list(sys.modules.items()) if name.startswith("m2r_gym")
         for k, v in vars(mod).items() if isinstance(v, Dispatcher)]
assert len(found) > 40, len(found)
compiled = [f"{name}.{k}" for name, k, v in found if v.signatures]
assert not compiled, f"compiled at import: {compiled}"
from numba import float64
from m2r_gym import Assembly
from m2r_gym.dynamics import generate, kernels as K, layout
dyn = generate(Assembly.paper_config("a"))
model, data = dyn.model_buffer, dyn.create_data().buffer
assert K.gravity_into.signatures == []
try:  # the first call, with arguments of another type: TypeError, no specialisation for them
    K.gravity_into(model, np.zeros(dyn.nq, np.float32), data)
    raise SystemExit("no TypeError")
except TypeError:
    pass
assert K.gravity_into(model, np.zeros(dyn.nq), data) == layout.OK
assert K.gravity_into.signatures == [(float64[::1],) * 3], K.gravity_into.signatures
from numba import njit
from numba.core.errors import TypingError
@njit
def mass_matrix_of(model, q, data):
    return K.mass_matrix_into(model, q, data)
try:  # the first use from compiled code, with arguments of another type
    mass_matrix_of(model, np.zeros(dyn.nq, np.float32), data)
    raise SystemExit("no TypingError")
except TypingError:
    pass
assert K.mass_matrix_into.signatures == [(float64[::1],) * 3], K.mass_matrix_into.signatures
""")


def test_the_compile_notice_is_printed_once_and_only_when_numba_compiles(tmp_path):
    code = """
import numpy as np
import m2r_gym
from m2r_gym.sim.stability import blown_up  # the package's cheapest kernel to compile (under a second)
z = np.zeros(3)
assert not blown_up(z, z, z, 3, 1.0) and blown_up(z, z + np.inf, z, 3, 1.0)
"""
    cold = _python(code, NUMBA_CACHE_DIR=str(tmp_path)).stderr
    line = re.compile(rf"m2r_gym: {NOTICE}, once after an install: about \d+ s")
    assert cold.count(NOTICE) == 1 and any(line.fullmatch(x) for x in cold.splitlines()), cold
    assert NOTICE not in _python(code, NUMBA_CACHE_DIR=str(tmp_path)).stderr  # loaded from the cache


def test_threads_that_first_call_a_kernel_together_all_get_its_result(tmp_path):
    """A vector env's or a training run's threads may reach an uncompiled kernel at once: one compiles, the
    others wait for it (they used to find compiling disabled and raise)."""
    _python(
        """
import threading
import numpy as np
from m2r_gym import Assembly
from m2r_gym.dynamics import generate
dyn = generate(Assembly.paper_config("a"))
barrier, results = threading.Barrier(4), []
def call():
    barrier.wait()
    try:
        results.append(dyn.gravity(np.zeros(dyn.nq), dyn.create_data()))  # a workspace per thread
    except Exception as exc:
        results.append(exc)
threads = [threading.Thread(target=call) for _ in range(4)]
[t.start() for t in threads]
[t.join() for t in threads]
assert all(isinstance(r, np.ndarray) for r in results), results
assert all(np.array_equal(r, results[0]) for r in results)
""",
        NUMBA_CACHE_DIR=str(tmp_path),
    )


def test_bench_startup_records():
    assert SUITES["startup"][:2] == ("startup", "bench_startup")
    records = bench_startup(repeats=1, cold_repeats=0)
    names = [r["name"] for r in records]
    assert names == [
        "import m2r_gym, warm (numba cache filled)",
        f"{FIRST_STEP}, warm (numba cache filled)",
        "import mujoco (reference)",
    ]
    for r in records:
        assert r["unit"] == "s" and r["value"] > 0 and r["reference_value"] > 0
        assert r["reference"] == "import mujoco (fresh process); ratio < 1: ours faster"
        assert r["ratio"] == r["value"] / r["reference_value"]
    assert records[0]["details"] == {"compile_notices": 0, "processes": 1}  # warm: loaded, not compiled
