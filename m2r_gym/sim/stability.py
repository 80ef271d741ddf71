"""When a simulation has blown up: one criterion for every environment and the paper's experiments."""

from __future__ import annotations

import numpy as np
from numba import njit

MAX_SPEED = 100.0  # [rad/s, m/s]: any coordinate faster than this has blown up (the motors reach ~10 rad/s)
MAX_JOINT_EXCESS = 0.5  # [rad]: a joint this far past its (soft) limit has broken through it
BASE_HEIGHT_RANGE = (-1.0, 10.0)  # [m]: a free base outside fell through the floor or was launched


@njit(cache=True)
def blown_up(qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray, n_joints: int, q_limit: float) -> bool:
    """Whether the state is no longer a simulation of the robot.

    Non-finite positions, velocities or accelerations; a coordinate faster than ``MAX_SPEED``; one of the
    ``n_joints`` joints (the last coordinates) more than ``MAX_JOINT_EXCESS`` past ``±q_limit``; for a
    free base (7 position coordinates before the joints), a base height outside ``BASE_HEIGHT_RANGE``.
    """
    for v in qacc:
        if not np.isfinite(v):
            return True
    for v in qvel:
        if not abs(v) <= MAX_SPEED:
            return True
    for v in qpos:
        if not np.isfinite(v):
            return True
    first = qpos.shape[0] - n_joints
    for j in range(first, qpos.shape[0]):
        if abs(qpos[j]) > q_limit + MAX_JOINT_EXCESS:
            return True
    return first == 7 and not BASE_HEIGHT_RANGE[0] <= qpos[2] <= BASE_HEIGHT_RANGE[1]
