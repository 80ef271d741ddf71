"""What one loaded assembly is inside an environment: a :class:`Sim` value, built by :func:`build_sim`.

A reset builds a Sim; a reconfiguration builds the next one from the previous (carrying the state
over) and keeps the previous one if the new one is rejected. Nothing else in an env describes the
loaded assembly.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property

import mujoco
import numpy as np

from m2r_gym.dynamics import GeneratedDynamics, generate
from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.params import ModuleParams
from m2r_gym.robot.ways import N_WAYS
from m2r_gym.sim.model import TIMESTEP
from m2r_gym.sim.plant import Mismatch, actuator_order, build_plant, rest_on_floor

MORPHOLOGY_FEATURES = N_WAYS + 5  # way one-hot, reversed, parent slot, depth, locked, present
_VIEWS = ("_q_view", "_qd_view", "physics_buffers")  # Sim's cached views of its MjData


@dataclass(frozen=True, eq=False)
class Sim:
    """One loaded assembly: its plant (MuJoCo model and data), its nominal generated equations, how the
    controller's joints map onto the plant, and its part of the observation."""

    assembly: Assembly
    base: str  #: ``"fixed"`` or ``"free"``
    model: mujoco.MjModel  #: the plant (with the episode's mismatch)
    data: mujoco.MjData
    dynamics: GeneratedDynamics  #: the nominal equations the controller is given
    ctrl_of: np.ndarray  #: ``ctrl`` index of each joint, in the dynamics' joint order
    mask: np.ndarray  #: ``(max_dof,)``: 1 for the assembly's joints, 0 for padding
    joint_module: np.ndarray  #: ``(max_dof,)``: the module slot of each joint, −1 for padding
    morphology: np.ndarray  #: ``(max_modules, MORPHOLOGY_FEATURES)``, see :func:`encode_morphology`
    assembly_json: str
    mass_factors: Mapping[str, float]  #: block name → mass factor of the plant

    @cached_property  # read several times per env step
    def n_dof(self) -> int:
        """Number of actuated joints."""
        return self.dynamics.n_joints

    @cached_property
    def joint_qpos(self) -> np.ndarray:
        """``qpos`` index of each joint, in the dynamics' joint order (the last coordinates, unless hidden
        connector hinges of a compliant plant sit between them)."""
        return np.array([self.model.joint(f"m{m}_joint").qposadr[0] for m in self.dynamics.dof_modules], np.int64)

    @cached_property
    def joint_qvel(self) -> np.ndarray:
        """``qvel`` index of each joint, in the dynamics' joint order."""
        return np.array([self.model.joint(f"m{m}_joint").dofadr[0] for m in self.dynamics.dof_modules], np.int64)

    @cached_property
    def _q_view(self) -> np.ndarray | None:
        return _tail_view(self.data.qpos, self.joint_qpos)

    @cached_property
    def _qd_view(self) -> np.ndarray | None:
        return _tail_view(self.data.qvel, self.joint_qvel)

    @property
    def q(self) -> np.ndarray:
        """The joint angles: a view of ``data.qpos`` (past a free base's 7 coordinates), or a copy where hidden
        connector hinges sit between the joints; write them with :meth:`set_q`."""
        return self.data.qpos[self.joint_qpos] if self._q_view is None else self._q_view

    @property
    def qd(self) -> np.ndarray:
        """The joint velocities (a view of ``data.qvel``, or a copy as for :attr:`q`)."""
        return self.data.qvel[self.joint_qvel] if self._qd_view is None else self._qd_view

    def set_q(self, q: np.ndarray) -> None:
        """Set the joint angles (positions only; run ``mj_forward`` or a step after)."""
        self.data.qpos[self.joint_qpos] = q

    @cached_property
    def geom_module(self) -> np.ndarray:
        """The module of each geom's block (``-1``: the world's, the floor or a table)."""
        names = [re.match(r"m(\d+)_", self.model.body(int(b)).name) for b in self.model.geom_bodyid]
        return np.array([int(m.group(1)) if m else -1 for m in names], np.int64)

    def contacts_of(self, module: int) -> int:
        """How many of MuJoCo's contacts now (``data.contact``, as the last forward pass found them) touch a block
        of ``module``: with the robot, the floor or a table."""
        c = self.data.contact
        n = self.data.ncon
        owners = self.geom_module
        return int(np.count_nonzero((owners[c.geom1[:n]] == module) | (owners[c.geom2[:n]] == module)))

    @cached_property
    def physics_buffers(self) -> tuple:
        """``(model address, data address, qpos, qvel, qacc, ctrl, qfrc_applied)``: what the compiled physics
        loop (:func:`m2r_gym.envs.physics.run_substeps`) reads and writes of the plant."""
        d = self.data
        return self.model._address, d._address, d.qpos, d.qvel, d.qacc, d.ctrl, d.qfrc_applied

    def __getstate__(self) -> dict:
        # the cached views belong to this MjData: a copy (pickle, deepcopy) makes its own from its own data
        return {k: v for k, v in self.__dict__.items() if k not in _VIEWS}

    @property
    def timestep(self) -> float:
        """The plant's physics step [s]."""
        return float(self.model.opt.timestep)


def _tail_view(array: np.ndarray, index: np.ndarray) -> np.ndarray | None:
    """``array[index]`` as a view when ``index`` is ``array``'s last coordinates in order (MuJoCo's arrays stay
    where they are for the life of the MjData), else ``None``."""
    start = array.shape[0] - len(index)
    return array[start:] if np.array_equal(index, np.arange(start, array.shape[0])) else None


def build_sim(
    asm: Assembly,
    params: ModuleParams,
    base: str,
    mismatch: Mismatch,
    rng: np.random.Generator,
    mass_factors: Mapping[str, float],
    max_dof: int,
    max_modules: int,
    previous: Sim | None = None,
) -> Sim:
    """The Sim of ``asm``; ``rng`` draws the mass factors of blocks not in ``mass_factors``.

    Without ``previous`` the assembly starts at rest at zero joint angles (a free base resting on the
    floor); with it, the joint angles and velocities of the modules they share, the base's state and the
    time are carried over (a reconfiguration).
    """
    dyn = generate(asm, params, base)
    factors = dict(mass_factors)
    model = build_plant(asm, params, mismatch, rng, factors, base)
    if model.opt.timestep != TIMESTEP:
        raise RuntimeError(f"model timestep {model.opt.timestep} differs from m2r_gym.sim.model.TIMESTEP ({TIMESTEP})")
    data = mujoco.MjData(model)
    if previous is not None:
        _carry_state(previous, model, data, dyn)
    elif base == "free":
        rest_on_floor(model, data)
    mujoco.mj_forward(model, data)
    mask = np.zeros(max_dof, np.float32)
    mask[: dyn.n_joints] = 1.0
    joint_module = np.full(max_dof, -1.0, np.float32)
    joint_module[: dyn.n_joints] = dyn.dof_modules
    return Sim(asm, base, model, data, dyn, actuator_order(model, dyn.dof_modules), mask, joint_module,
               encode_morphology(asm, max_modules), asm.to_json(), factors)  # fmt: skip


def _carry_state(old: Sim, model: mujoco.MjModel, data: mujoco.MjData, dyn: GeneratedDynamics) -> None:
    """The joint state of the modules both assemblies have, the free base's state and the time (a joint that
    appears starts at rest at zero)."""
    for m in set(dyn.dof_modules) & set(old.dynamics.dof_modules):
        j_new, j_old = model.joint(f"m{m}_joint"), old.model.joint(f"m{m}_joint")
        data.qpos[j_new.qposadr[0]] = old.data.qpos[j_old.qposadr[0]]
        data.qvel[j_new.dofadr[0]] = old.data.qvel[j_old.dofadr[0]]
    if old.base == "free":
        data.qpos[:7], data.qvel[:6] = old.data.qpos[:7], old.data.qvel[:6]
    data.time = old.data.time


def encode_morphology(asm: Assembly, max_modules: int) -> np.ndarray:
    """Per module slot: way one-hot of its parent edge, reversed flag, parent slot, depth, locked, present
    (slots and depths divided by ``max_modules − 1``)."""
    out = np.zeros((max_modules, MORPHOLOGY_FEATURES), np.float32)
    depth = asm.depth()
    scale = max(max_modules - 1, 1)
    for m in range(asm.n_modules):
        e = asm.parent_edge(m)
        if e is not None:
            out[m, e.way] = 1.0
            out[m, N_WAYS] = 1.0 if e.src == m else 0.0
            out[m, N_WAYS + 1] = asm.parent(m) / scale
        out[m, N_WAYS + 2] = depth[m] / scale
        out[m, N_WAYS + 3] = 1.0 if m in asm.locked else 0.0
        out[m, N_WAYS + 4] = 1.0
    return out
