"""The unit module's connectors and the 12 connection ways (DMSPT, docs/assemblies.md).

A connection mates the active ``C1`` of module ``i`` with passive face ``C_k`` (``k ∈ {2, 3, 4}``) of
module ``j`` at port ``p ∈ {0..3}``; ``way = 4·(k-2) + p``. The double-module space pose
transformation from ``{m_i}`` to ``{m_j}`` is

    T_ij(q_i) = exp([S] q_i) · M_k · P_kp,    M_k = Trans_x(2d)·Rot_z(φ_k),   P_kp = exp([(n_k, 0)] p·π/2)
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np

from m2r_gym.robot.lie import exp_twist, rot, trans

N_WAYS = 12
PASSIVE = (2, 3, 4)

#: ``S = (ω, v) = (e_y, 0)``: Ub turns about the shaft (+y) through the module origin.
JOINT_SCREW = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0])

#: Outward unit normal of each connector face in its block's frame; the face centre is ``d·n``.
NORMALS = {
    1: np.array([1.0, 0.0, 0.0]),  # on Ub
    2: np.array([0.0, 1.0, 0.0]),  # on Ua
    3: np.array([-1.0, 0.0, 0.0]),  # on Ua
    4: np.array([0.0, -1.0, 0.0]),  # on Ua
}

#: ``φ_k`` of the initial matrix ``M_k``: turns face ``C_k``'s normal onto ``-x`` of the Ub frame.
PHI = {2: np.pi / 2, 3: 0.0, 4: -np.pi / 2}


class Way(NamedTuple):
    """A decoded way index: passive face ``k`` and port ``p``."""

    face: int
    port: int


def decode(way: int) -> Way:
    """``way = 4·(k-2) + p``  →  ``(k, p)``."""
    if not 0 <= way < N_WAYS:
        raise ValueError(f"way {way} is outside 0..{N_WAYS - 1}")
    return Way(2 + way // 4, way % 4)


def encode(face: int, port: int) -> int:
    """``(k, p)``  →  ``way = 4·(k-2) + p``."""
    if face not in PASSIVE or not 0 <= port < 4:
        raise ValueError(f"no way has face C{face} and port {port}")
    return 4 * (face - 2) + port


def initial_matrix(face: int, d: float) -> np.ndarray:
    """``M_k = Trans_x(2d) · Rot_z(φ_k)``."""
    return trans(np.array([2.0 * d, 0.0, 0.0])) @ rot(np.array([0.0, 0.0, 1.0]), PHI[face])


def port_matrix(face: int, port: int) -> np.ndarray:
    """``P_kp = exp([(n_k, 0)] · p·π/2)``: turn module ``j`` about its mated face's normal."""
    return rot(NORMALS[face], port * np.pi / 2)


@lru_cache(maxsize=1024)
def mate_transform(way: int, d: float) -> np.ndarray:
    """``M_k · P_kp``: pose of ``{m_j}`` in the frame of ``Ub_i`` (constant, no joint angle; read-only)."""
    k, p = decode(way)
    T = initial_matrix(k, d) @ port_matrix(k, p)
    T.flags.writeable = False
    return T


def dmspt(way: int, q_i: float, d: float) -> np.ndarray:
    """``T_ij(q_i) = exp([S] q_i) · M_k · P_kp``: pose of ``{m_j}`` in ``{m_i}``."""
    return exp_twist(JOINT_SCREW, q_i) @ mate_transform(way, d)
