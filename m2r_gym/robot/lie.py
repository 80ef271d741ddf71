"""Rigid-body motion on SE(3), in the Lynch & Park (Modern Robotics) convention.

Twists and wrenches are 6-vectors ordered ``[ω; v]`` (angular first). Every function is a plain
function of numpy arrays, named after the symbol it computes; ``skew``, ``inv_T`` and ``adjoint`` also
take stacks (``(..., 3)``, ``(..., 4, 4)``).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "adjoint",
    "box_inertia",
    "exp_twist",
    "inv_T",
    "rot",
    "skew",
    "spatial_inertia",
    "trans",
]


def skew(w: np.ndarray) -> np.ndarray:
    """``[w]``: the 3×3 skew matrix with ``[w] x = w × x``."""
    w = np.asarray(w, float)
    S = np.zeros((*w.shape[:-1], 3, 3))
    S[..., 0, 1], S[..., 0, 2], S[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    S[..., 1, 0], S[..., 2, 0], S[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    return S


def rot(axis: np.ndarray, theta: float) -> np.ndarray:
    """``Rot(ω̂, θ)``: 4×4 rotation about a unit axis through the origin (Rodrigues)."""
    return exp_twist(np.concatenate([axis, np.zeros(3)]), theta)


def trans(p: np.ndarray) -> np.ndarray:
    """``Trans(p)``: 4×4 pure translation."""
    T = np.eye(4)
    T[:3, 3] = p
    return T


def exp_twist(S: np.ndarray, theta: float) -> np.ndarray:
    """``exp([S] θ)`` for any twist ``S = (ω, v)`` (MR eq. 3.88, after scaling ``ω`` to unit length)."""
    w, v = np.asarray(S[:3], float), np.asarray(S[3:], float)
    T = np.eye(4)
    norm = np.linalg.norm(w)
    if norm == 0.0:
        T[:3, 3] = v * theta
        return T
    w, v, theta = w / norm, v / norm, theta * norm
    W = skew(w)
    s, c = np.sin(theta), np.cos(theta)
    W2 = W @ W
    T[:3, :3] = np.eye(3) + s * W + (1.0 - c) * W2
    T[:3, 3] = (theta * np.eye(3) + (1.0 - c) * W + (theta - s) * W2) @ v
    return T


def inv_T(T: np.ndarray) -> np.ndarray:
    """``T⁻¹`` of a homogeneous transform, without a general matrix inverse."""
    Rt, p = np.swapaxes(T[..., :3, :3], -1, -2), T[..., :3, 3:]
    Ti = np.zeros(T.shape)
    Ti[..., :3, :3], Ti[..., :3, 3:], Ti[..., 3, 3] = Rt, -Rt @ p, 1.0
    return Ti


def adjoint(T: np.ndarray) -> np.ndarray:
    """``[Ad_T]``: the 6×6 map of twists from the frame of ``T``'s child to its parent."""
    R, p = T[..., :3, :3], T[..., :3, 3]
    A = np.zeros((*T.shape[:-2], 6, 6))
    A[..., :3, :3] = A[..., 3:, 3:] = R
    A[..., 3:, :3] = skew(p) @ R
    return A


def box_inertia(mass: float, size: np.ndarray) -> np.ndarray:
    """Principal moments of a solid box of full edge lengths ``size = (a, b, c)`` about its centre."""
    a2, b2, c2 = np.square(np.asarray(size, float))
    return mass / 12.0 * np.array([b2 + c2, a2 + c2, a2 + b2])


def spatial_inertia(mass: float, com: np.ndarray, inertia_diag: np.ndarray) -> np.ndarray:
    """``𝒢_b``: 6×6 spatial inertia in a frame where the centre of mass sits at ``com``.

    Built as ``Ad_{T_cb}ᵀ 𝒢_c Ad_{T_cb}`` with ``𝒢_c = diag(I, m·1)`` at the centre of mass
    (MR eq. 8.42), ``T_cb = Trans(-com)``.
    """
    Gc = np.diag(np.concatenate([np.asarray(inertia_diag, float), [mass] * 3]))
    X = adjoint(trans(-np.asarray(com, float)))
    return X.T @ Gc @ X
