"""Many worlds on MuJoCo Warp, the base controller on the device (a prototype: docs/warp.md).

Four modules, one layer each:

* :mod:`.worlds` (no Warp needed): :func:`world_plants` builds each world's plant exactly as an env builds
  it, and :func:`batched_fields` stacks the MjModel arrays that differ between worlds of one
  :func:`structure_key` into MuJoCo Warp's batched model fields.
* :mod:`.batch`: :class:`WarpBatch`, one ``mujoco_warp`` model with those fields batched and one data of ``W``
  worlds; :meth:`WarpBatch.step` steps all worlds with per-world ``ctrl`` and ``qfrc_applied``.
* :mod:`.law`: :class:`DeviceLaw`, the env's physics loop (:func:`m2r_gym.envs.physics.run_substeps`) as one
  Warp kernel per physics step, one thread per world: the control law (PD with gravity compensation,
  computed torque or the fuzzy robust adaptive law), saturation, the residual and friction feed-forward,
  the disturbance and the episode statistics; ``mujoco_warp.step`` in between. Fixed base only.
* :mod:`.kernels`: those Warp kernels, with the O(n) model term of
  :func:`m2r_gym.dynamics.recursions.passivity_torque` ported to Warp.

``warp`` and ``mujoco_warp`` are imported on first use (``pip install mujoco-warp``, which brings
``warp-lang``). MuJoCo Warp computes in float32; the CPU plant in float64 (tests/test_warp_batch.py measures
what that costs). Everything here runs on Warp's CPU device as well as on a CUDA GPU; on the CPU it is a
correctness tool, not a fast path. ``m2r bench warp`` measures it (:mod:`m2r_gym.tools.bench.warp`).
"""

from m2r_gym.experimental.warp.batch import INSTALL, WarpBatch, batch_for_assemblies, require_warp
from m2r_gym.experimental.warp.law import DeviceLaw, device_passivity_torque
from m2r_gym.experimental.warp.worlds import (
    NOT_PER_WORLD,
    World,
    actuator_permutation,
    apply_world,
    batched_fields,
    needed_per_world,
    structure_key,
    world_plants,
)

__all__ = [
    "INSTALL",
    "NOT_PER_WORLD",
    "DeviceLaw",
    "WarpBatch",
    "World",
    "actuator_permutation",
    "apply_world",
    "batch_for_assemblies",
    "batched_fields",
    "device_passivity_torque",
    "needed_per_world",
    "require_warp",
    "structure_key",
    "world_plants",
]
