"""The worlds of a MuJoCo Warp batch, without Warp: each world's plant and the model arrays that differ.

Each world's plant is built exactly as an env builds it (:func:`m2r_gym.sim.plant.build_plant`,
:func:`m2r_gym.sim.plant.set_friction`); worlds of one assembly, or of several assemblies with one
:func:`structure_key`, share the model's structure, and the MjModel arrays that differ between them (masses,
inertias, friction, the placements of the ways and the constants MuJoCo derives from them) are stacked
``(W, ...)``, MuJoCo Warp's batched model fields.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.blocks import block_tree
from m2r_gym.robot.params import ModuleParams, default_params
from m2r_gym.sim.plant import Mismatch, build_plant, set_friction

# MjModel arrays that may differ between worlds and need not be per world on the device: MuJoCo Warp's Model
# has no dof_M0 (M's diagonal at qpos0) and no names; its dof_length (unbatched) weights velocities for
# sleeping only, which our models leave off (mjENBL_SLEEP is not set).
NOT_PER_WORLD = frozenset({"dof_M0", "dof_length", "names", "names_map"})


def needed_per_world(name: str) -> bool:
    """Whether the MjModel array ``name`` must be a per-world field when it differs between worlds (names,
    ``dof_M0`` and ``dof_length`` need not: :data:`NOT_PER_WORLD`)."""
    return not (name in NOT_PER_WORLD or name.startswith("name_"))


@dataclass(frozen=True)
class World:
    """One world's randomisation: what Track-v0 draws per episode (docs/envs.md), fixed for the batch."""

    coulomb: float = 0.0  #: Coulomb friction on top of the module's own (``frictionloss``) [N·m]
    viscous: float = 0.0  #: viscous friction on top of the module's own (``damping``) [N·m·s/rad]
    payload: float = 0.0  #: mass on the terminal module [kg]
    mass_spread: float = 0.0  #: block masses and inertias scaled by U(1 ± spread), drawn with ``seed``
    seed: int = 0  #: draws the mass factors
    mass_factors: Mapping[str, float] = field(default_factory=dict)  #: block → factor; overrides the draws
    disturbance: tuple[float, float, float] = (0.0, 1.0, 0.0)  #: joint torque ``a·sin(2π f t + φ)``: a, f, φ

    def torque(self, times: np.ndarray) -> np.ndarray:
        """The disturbance on every joint at ``times`` [N·m] (the env's formula, m2r_gym/envs/base.py)."""
        a, f, phase = self.disturbance
        return a * np.sin(2 * np.pi * f * np.asarray(times, float) + phase)


def world_plants(
    asm: Assembly, worlds: Sequence[World], params: ModuleParams | None = None, base: str = "fixed"
) -> list[mujoco.MjModel]:
    """Each world's MuJoCo plant, built exactly as an env builds it (mismatch compiled in, friction set)."""
    p = default_params() if params is None else params
    models = []
    for w in worlds:
        factors = dict(w.mass_factors)
        rng = np.random.default_rng(w.seed)
        model = build_plant(asm, p, Mismatch(payload=w.payload, mass_spread=w.mass_spread), rng, factors, base)
        set_friction(model, p, w.coulomb, w.viscous)
        models.append(model)
    return models


def _arrays(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    return {k: v for k in dir(model) if not k.startswith("_") and isinstance(v := getattr(model, k), np.ndarray)}


def actuator_permutation(models: Sequence[mujoco.MjModel]) -> np.ndarray:
    """``perm (W, nu)``: world ``w``'s actuator ``perm[w, k]`` drives the joint that world 0's actuator ``k`` drives.

    Worlds of different assemblies with one structure (docs/warp.md) number their motors by module, their
    joints by MuJoCo's body order, so the same joint slot can have another actuator index; our motors are
    identical but for their joint, so a world's controls are ``ctrl[perm[w]]`` in world 0's order.
    """
    ref = models[0].actuator_trnid[:, 0]
    out = np.zeros((len(models), len(ref)), dtype=int)
    for w, m in enumerate(models):
        where = {int(j): k for k, j in enumerate(m.actuator_trnid[:, 0])}
        if sorted(where) != sorted(int(j) for j in ref):
            raise ValueError(f"world {w}: its motors drive other joints than world 0's")
        out[w] = [where[int(j)] for j in ref]
    return out


def batched_fields(models: Sequence[mujoco.MjModel]) -> dict[str, np.ndarray]:
    """The MjModel arrays that differ between the worlds, stacked ``(W, ...)`` (world ``w`` is ``models[w]``).

    Every other array (and every option) must be the same in every world: one compiled structure. The
    worlds may be different assemblies of one block tree (their ways then differ in ``body_pos``,
    ``body_quat`` and what MuJoCo derives from them); actuator arrays are taken in world 0's actuator order
    (:func:`actuator_permutation`), and names are left out. A world with ``payload == 0`` has no payload
    body (:func:`m2r_gym.sim.plant.build_plant`), so it cannot share a batch with worlds that carry one:
    ``ValueError``, as for any difference in structure.
    """
    if not models:
        raise ValueError("models: expected at least one world")
    perm = actuator_permutation(models)
    nu = models[0].nu
    per_world = []
    for m, pw in zip(models, perm, strict=True):
        arrays = {k: v for k, v in _arrays(m).items() if needed_per_world(k)}
        for k, v in arrays.items():
            if k.startswith("actuator_") and not k.endswith(("adr", "num")) and v.shape[:1] == (nu,):
                arrays[k] = v[pw]  # a motor's properties move with it; addresses (ctrl, act, output) stay
        per_world.append(arrays)
    first = per_world[0]
    varying: set[str] = set()
    for w, (m, arrays) in enumerate(zip(models, per_world, strict=True)):
        if arrays.keys() != first.keys() or any(arrays[k].shape != first[k].shape for k in first):
            bad = sorted(k for k in first if k not in arrays or arrays[k].shape != first[k].shape)
            raise ValueError(f"world {w} has another model structure than world 0 ({bad[:5]} ...): one batch "
                             "holds one compiled structure (a payload in every world or in none)")  # fmt: skip
        varying.update(k for k in first if not np.array_equal(arrays[k], first[k], equal_nan=True))
        for name in ("timestep", "integrator", "solver", "cone", "iterations", "tolerance", "gravity"):
            if not np.array_equal(getattr(m.opt, name), getattr(models[0].opt, name)):
                raise ValueError(f"world {w}: option {name} differs from world 0's")
    return {k: np.stack([arrays[k] for arrays in per_world]) for k in sorted(varying)}


def apply_world(model: mujoco.MjModel, fields: Mapping[str, np.ndarray], w: int) -> None:
    """Write world ``w`` of :func:`batched_fields` into a CPU ``model`` of the same structure (in place)."""
    for name, values in fields.items():
        getattr(model, name)[...] = values[w]


def structure_key(asm: Assembly, params: ModuleParams | None = None) -> tuple:
    """What one compiled model structure holds: per block (MuJoCo's body order) its parent, side and whether
    it carries a joint. Assemblies with one key differ only in per-world fields (docs/warp.md)."""
    p = default_params() if params is None else params
    return tuple((b.parent, b.side, b.joint_sign != 0) for b in block_tree(asm, p.d))
