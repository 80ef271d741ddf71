"""Where a result was computed: the library versions and the CPU, stored beside stored results.

An episode is bit-reproducible on one machine, not across machines: numba compiles the dynamics kernels
for the host CPU, and numpy picks its ``sin``/``exp`` kernels by the CPU's instruction set, so the last
bits of a reference or a torque can differ; on a robot that makes and breaks contacts (Locomotion-v0) a
flip decided one physics step earlier or later then changes the episode. ``m2r compare``'s
``episodes.json`` and ``baselines/train.py``'s ``run.json`` record :func:`machine` so that a moved
number can be traced to its machine.
"""

from __future__ import annotations

import importlib.metadata
import platform
from pathlib import Path

#: the libraries whose version can change a trajectory (the physics, the kernels, the math, the env API)
LIBRARIES = ("mujoco", "numpy", "numba", "llvmlite", "scipy", "gymnasium")
#: the CPU features that decide numpy's and numba's instruction choices on x86 (others: the model name)
CPU_FEATURES = ("avx2", "fma", "avx512f")


def _cpu() -> dict[str, object]:
    """The CPU's model name and which of :data:`CPU_FEATURES` it has (Linux's /proc/cpuinfo; else the
    platform's processor string and no features)."""
    try:
        info = Path("/proc/cpuinfo").read_text()
    except OSError:
        return {"model": platform.processor() or platform.machine(), "features": []}
    fields = dict(line.split(":", 1) for line in info.splitlines() if ":" in line)
    fields = {k.strip(): v.strip() for k, v in fields.items()}
    flags = set(fields.get("flags", "").split())
    return {"model": fields.get("model name", platform.machine()), "features": [f for f in CPU_FEATURES if f in flags]}


def machine() -> dict[str, object]:
    """The Python, m2r_gym and :data:`LIBRARIES` versions (``None`` for one not installed) and the CPU."""
    from m2r_gym.util.version import __version__

    versions: dict[str, str | None] = {"python": platform.python_version(), "m2r_gym": __version__}
    for name in LIBRARIES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return {"versions": versions, "cpu": _cpu()}
