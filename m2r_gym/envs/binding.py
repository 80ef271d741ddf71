"""An env's binding to the compiled physics loop (:func:`~m2r_gym.envs.physics.run_substeps`): the buffers of
one agent step's inputs and statistics (:class:`StepBuffers`), and the loop's argument tuple over them and
the plant's, the controller's and the hardware's arrays (:func:`loop_arguments`).

An env writes a step's inputs into the buffers in place, so the tuple stays the same at every step of an
assembly; it makes new buffers where those arrays are replaced (a reset, a reconfiguration) and binds the
tuple again after unpickling (its views and the plant's addresses belong to one process's objects).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from m2r_gym.control import Controller
from m2r_gym.envs.physics import MJ_STEP
from m2r_gym.envs.sim import Sim
from m2r_gym.sim.hardware import Hardware

# a placeholder law for pure RL (never called): kind, gains, kernel model, data, theta, scratch
NO_LAW = (0, np.zeros(1), np.zeros((3, 1), np.int64), np.zeros((1, 1)), np.zeros(1), np.zeros(1), np.zeros((1, 1)),
          np.zeros(1))  # fmt: skip


@dataclass(eq=False)
class StepBuffers:
    """One agent step's inputs of the physics loop, rewritten in place at each step, and its statistics."""

    refs: np.ndarray  #: ``(3, substeps, n)``: ``q_d, q̇_d, q̈_d`` at each physics step, as the law tracks them
    #: ``(2, substeps, n)``: the task's ``q_d, q̇_d``, the errors' reference, where the action moves the law's
    #: (``None``: the law's, :attr:`task`)
    moved_task_refs: np.ndarray | None
    disturbance: np.ndarray  #: ``(substeps,)`` [N·m]
    torques: np.ndarray  #: ``(2, n)``: the residual and the friction feed-forward torques
    first: np.ndarray  #: ``(1,)`` bool: the episode's first step
    sums: np.ndarray  #: ``(6,)``: Σ e², Σ ė², Σ τ², Σ Δτ², Σ |τ q̇|, max |e| over the substeps

    @classmethod
    def new(cls, n_dof: int, substeps: int, moves_references: bool) -> StepBuffers:
        """Zeroed buffers for ``n_dof`` joints and ``substeps`` physics steps; their own task references where
        the action moves the law's (``moves_references``)."""
        return cls(np.zeros((3, substeps, n_dof)), np.zeros((2, substeps, n_dof)) if moves_references else None,
                   np.zeros(substeps), np.zeros((2, n_dof)), np.ones(1, np.bool_), np.zeros(6))  # fmt: skip

    @property
    def task(self) -> np.ndarray:
        """``(2, substeps, n)``: the task's ``q_d, q̇_d`` (a view of :attr:`refs` unless the action moves those)."""
        return self.refs[:2] if self.moved_task_refs is None else self.moved_task_refs

    @property
    def samples(self) -> int:
        """The joints' samples in :attr:`sums` (at least one joint's, for an assembly without joints)."""
        return max(self.refs.shape[2], 1) * self.refs.shape[1]


def loop_arguments(buffers: StepBuffers, sim: Sim, controller: Controller | None, tau_base: np.ndarray,
                   tau_max: float, q_limit: float, hw: tuple, noise: np.ndarray) -> tuple[tuple, tuple]:  # fmt: skip
    """The argument tuple of :func:`~m2r_gym.envs.physics.run_substeps` for the loaded ``sim`` (its plant, the
    ``controller``'s law (``None``: pure RL, the torques ``tau_base`` stay zero), the buffers, the hardware's
    state ``hw`` and the encoder ``noise``), and those of its arrays that a step rewrites (``q_d, q̇_d, q̈_d``,
    the task's ``q_d, q̇_d`` where moved, the disturbance, the residual and feed-forward torques, the first-step
    flag, the noise): the very objects of the tuple, so that a copy of them keeps one step's inputs."""
    m, d, *plant = sim.physics_buffers
    law = controller.kernel_args() if controller is not None else NO_LAW
    tau = controller.tau if controller is not None else tau_base
    refs = q_d, qd_d, qdd_d = tuple(buffers.refs)
    moved = () if buffers.moved_task_refs is None else tuple(buffers.moved_task_refs)
    q_task, qd_task = moved or refs[:2]
    residual, feedforward = buffers.torques
    inputs = (*refs, *moved, buffers.disturbance, residual, feedforward, buffers.first, noise)
    arguments = (MJ_STEP, m, d, controller is not None, *law, *plant, q_d, qd_d, qdd_d, q_task, qd_task,
                 buffers.disturbance, residual, feedforward, tau_max, q_limit, sim.ctrl_of, tau, tau_base,
                 buffers.first, buffers.sums, hw, noise)  # fmt: skip
    return arguments, inputs


def sensor_readings(sim: Sim, hardware: Hardware, hw: tuple) -> tuple[np.ndarray, ...]:
    """Where the observation and the controller read the joints: ``(q, q̇, index of q, index of q̇)``, the
    plant's state on ideal hardware, else the sensors' last readings (views, current at every step)."""
    if hardware.ideal:
        return sim.data.qpos, sim.data.qvel, sim.joint_qpos, sim.joint_qvel
    reading, joints = hw[4], np.arange(sim.n_dof)
    return reading[0], reading[2], joints, joints
