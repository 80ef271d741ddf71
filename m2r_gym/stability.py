"""When a simulation has blown up: one criterion for the environments and the paper's experiments."""

from __future__ import annotations

import numpy as np
from numba import njit

MAX_SPEED = 100.0  # [rad/s]: a joint faster than this means the simulation has blown up (the motors reach ~10)


@njit(cache=True)
def blown_up(qacc: np.ndarray, qvel: np.ndarray) -> bool:
    """NaN/inf accelerations or a joint faster than ``MAX_SPEED`` (NaN velocities included)."""
    for v in qacc:
        if not np.isfinite(v):
            return True
    for v in qvel:
        if not abs(v) <= MAX_SPEED:
            return True
    return False
