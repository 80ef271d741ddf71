"""The observation of every m2r_gym env, laid out once: its keys, their slots and features, and how one
observation is assembled from the loaded assembly (:class:`~m2r_gym.envs.sim.Sim`).

=============== ============================== ============================================================
key             shape                          content
=============== ============================== ============================================================
``joints``      ``(max_dof, JOINT_FEATURES)``  q, q̇, q_d, q̇_d, q_d − q, τ_base/τ_max per joint slot
``mask``        ``(max_dof,)``                 1 for the assembly's joints, 0 for padding
``joint_module`` ``(max_dof,)``                the module slot of each joint (−1 for padding)
``morphology``  ``(max_modules, 17)``          per module slot (:func:`~m2r_gym.envs.sim.encode_morphology`)
``base``        ``(base_dim,)``                a free base's state (:func:`free_base_features`); only when
                                               ``base_dim > 0``
``task``        ``(max(task_dim, 1),)``        the task's features (zeros when it has none)
=============== ============================== ============================================================

``obs_mode="flat"`` concatenates the same arrays, flattened, in this order. Non-finite values (after a
blow-up) are replaced, so that an observation stays finite. :func:`rest_observation` is an assembly's
observation at rest, without an env (what the gait student reads).
"""

from __future__ import annotations

import mujoco
import numpy as np
from gymnasium import spaces
from numba import njit

from m2r_gym.envs.sim import MORPHOLOGY_FEATURES, Sim, build_sim
from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.params import ModuleParams, default_params
from m2r_gym.sim.plant import NO_MISMATCH

JOINT_FEATURES = 6  # q, q̇, q_d, q̇_d, q_d − q, τ_base / τ_max
FREE_BASE_FEATURES = 10  # gravity direction (3), linear (3) and angular (3) velocity, height


def observation_space(max_dof: int, max_modules: int, base_dim: int, task_dim: int, obs_mode: str) -> spaces.Space:
    """The observation space of an env with these slots and ``base``/``task`` sizes: a ``Dict`` of the
    module's table (``obs_mode="dict"``), or one ``Box`` of its arrays concatenated (``"flat"``)."""
    parts = {
        "joints": spaces.Box(-np.inf, np.inf, (max_dof, JOINT_FEATURES), np.float32),
        "mask": spaces.Box(0.0, 1.0, (max_dof,), np.float32),
        "joint_module": spaces.Box(-1.0, max_modules - 1, (max_dof,), np.float32),
        "morphology": spaces.Box(-1.0, 1.0, (max_modules, MORPHOLOGY_FEATURES), np.float32),
    }
    if base_dim:
        parts["base"] = spaces.Box(-np.inf, np.inf, (base_dim,), np.float32)
    parts["task"] = spaces.Box(-np.inf, np.inf, (max(task_dim, 1),), np.float32)
    if obs_mode == "dict":
        return spaces.Dict(parts)
    return spaces.Box(-np.inf, np.inf, (sum(int(np.prod(s.shape)) for s in parts.values()),), np.float32)


def assemble(sim: Sim, joints: np.ndarray, base: np.ndarray | None, task: np.ndarray, obs_mode: str):
    """One observation of :func:`observation_space`'s layout: ``joints`` (from :func:`joint_features`), the
    loaded assembly's ``mask``, ``joint_module`` and ``morphology``, ``base`` (``None``: no such key) and
    ``task`` (empty: the task has no features)."""
    obs = {"joints": joints, "mask": sim.mask.copy(), "joint_module": sim.joint_module.copy(),
           "morphology": sim.morphology.copy()}  # fmt: skip
    if base is not None:
        obs["base"] = finite(base)
    obs["task"] = finite(task) if task.shape[0] else np.zeros(1, np.float32)
    if obs_mode == "dict":
        return obs
    return np.concatenate([x.ravel() for x in obs.values()])


def rest_observation(asm: Assembly, max_dof: int, max_modules: int, base: str = "free", task_dim: int = 0,
                     params: ModuleParams | None = None, obs_mode: str = "dict"):  # fmt: skip
    """``asm``'s observation at rest, built without an env: at zero joint angles (a ``"free"`` base resting on
    the floor, :func:`~m2r_gym.sim.plant.rest_on_floor`), nominal masses, no payload, ideal sensors, zero
    references and base torques, and ``task_dim`` task features at zero.

    It is what an env with these slots returns at reset for ``asm`` with ``payload_range=(0, 0)``,
    ``mass_spread=0`` and no hardware effects, where its task's features start at zero (Locomotion-v0's
    ``command="distance"``): the assembly's own observation, not one episode's random draw."""
    params = default_params() if params is None else params
    sim = build_sim(asm, params, base, NO_MISMATCH, np.random.default_rng(0), {}, max_dof, max_modules)
    d, zero = sim.data, np.zeros(sim.n_dof)
    joints = joint_features(d.qpos, d.qvel, sim.joint_qpos, sim.joint_qvel, zero, zero, zero, params.torque_limit,
                            max_dof)  # fmt: skip
    return assemble(sim, joints, free_base_features(d) if base == "free" else None, np.zeros(task_dim), obs_mode)


@njit(cache=True)
def joint_features(q, qd, iq, iqd, q_d, qd_d, tau_base, tau_max, slots):
    """A new ``(slots, 6)`` float32 array: rows ``q, q̇, q_d, q̇_d, q_d − q, τ_base/τ_max`` of the assembly's
    joints (the first ``len(q_d)`` slots; zero padding), joint ``i``'s angle and velocity read as
    ``q[iq[i]]``, ``qd[iqd[i]]``.

    After a blow-up, NaN becomes 0 and ±inf (or a float32 overflow) ±1e6, so observations stay finite.
    """
    joints = np.zeros((slots, 6), np.float32)
    for i in range(q_d.shape[0]):
        qi, qdi = q[iq[i]], qd[iqd[i]]
        row = (qi, qdi, q_d[i], qd_d[i], q_d[i] - qi, tau_base[i] / tau_max)
        for k in range(6):
            joints[i, k] = row[k]
            x = joints[i, k]
            if not np.isfinite(x):
                joints[i, k] = 0.0 if np.isnan(x) else (1e6 if x > 0 else -1e6)
    return joints


@njit(cache=True)
def finite(x: np.ndarray) -> np.ndarray:
    """``x`` as a new float32 array with NaN → 0 and ±inf (or a float32 overflow) → ±1e6: observations stay
    finite after a blow-up."""
    out = x.astype(np.float32)
    for i in range(out.shape[0]):
        if not np.isfinite(out[i]):
            out[i] = 0.0 if np.isnan(out[i]) else (1e6 if out[i] > 0 else -1e6)
    return out


def base_rotation(qpos: np.ndarray) -> np.ndarray:
    """A free base module's orientation, from the free joint's quaternion ``qpos[3:7]`` (``xmat`` lags a
    physics step)."""
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, qpos[3:7])
    return R.reshape(3, 3)


def free_base_features(data: mujoco.MjData) -> np.ndarray:
    """The ``base`` features of a free base (:data:`FREE_BASE_FEATURES`): the gravity direction, the linear
    velocity [m/s] and the angular velocity [rad/s] of the base module, all in its frame; its height [m]."""
    R = base_rotation(data.qpos)
    gravity = R.T @ np.array([0.0, 0.0, -1.0])
    return np.concatenate([gravity, R.T @ data.qvel[:3], data.qvel[3:6], data.qpos[2:3]])
