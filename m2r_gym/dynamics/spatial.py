"""Spatial algebra of the dynamics kernels in tuples of floats (Modern Robotics' notation; spatial vectors are
``[ω; v]``): poses, joint screws, ``[ad_V]``, spatial inertias, the Coriolis factor ``B`` and the changes of frame
of the link-frame Newton–Euler pass. :mod:`m2r_gym.dynamics.recursions` runs the recursions over a tree with them.

A pose is 12 numbers: ``R`` row-major (9), then ``p`` (3). ``links, i`` is link ``i``'s row of the model
(:mod:`m2r_gym.dynamics.layout`). Every function here is inlined into the kernel that calls it.
"""

from __future__ import annotations

import numpy as np

from m2r_gym.dynamics.jit import jit_inline
from m2r_gym.dynamics.layout import JOINT, MASS, POS, ROT


@jit_inline
def cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


# ---------------------------------------------------------------- small values as tuples
# The kernels keep a link's values in local tuples and store each result into the workspace once: a store
# into the workspace would force the compiler to reload everything read before it (it cannot tell the
# arrays apart). They index the 2-D arrays by (row, column) rather than taking row views (``P[i]``): a
# view of an array that came from Python (``terms``, ``passivity_torque`` called by the control laws)
# costs a reference count increment and decrement, two calls.

ZERO6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@jit_inline
def store(X, i, t):
    """Row ``i`` of the 2-D array ``X`` from the tuple ``t`` (its first ``len(t)`` entries)."""
    for k in range(len(t)):
        X[i, k] = t[k]


@jit_inline
def get6(X, i):
    """Entries ``0..5`` of row ``i`` of ``X``, as a tuple."""
    return X[i, 0], X[i, 1], X[i, 2], X[i, 3], X[i, 4], X[i, 5]


@jit_inline
def get12(X, i):
    """Entries ``0..11`` of row ``i`` of ``X``, as a tuple (a pose or a Coriolis factor)."""
    return (X[i, 0], X[i, 1], X[i, 2], X[i, 3], X[i, 4], X[i, 5], X[i, 6], X[i, 7], X[i, 8], X[i, 9], X[i, 10],
            X[i, 11])  # fmt: skip


@jit_inline
def get13(X, i):
    """Entries ``0..12`` of row ``i`` of ``X``, as a tuple (a spatial inertia ``(m, h, J)``)."""
    return (X[i, 0], X[i, 1], X[i, 2], X[i, 3], X[i, 4], X[i, 5], X[i, 6], X[i, 7], X[i, 8], X[i, 9], X[i, 10],
            X[i, 11], X[i, 12])  # fmt: skip


@jit_inline
def axpy(y, x, a):
    """``y + a x`` of 6-vectors, as a tuple."""
    return (y[0] + x[0] * a, y[1] + x[1] * a, y[2] + x[2] * a, y[3] + x[3] * a, y[4] + x[4] * a, y[5] + x[5] * a)


@jit_inline
def add6(x, y):
    return x[0] + y[0], x[1] + y[1], x[2] + y[2], x[3] + y[3], x[4] + y[4], x[5] + y[5]


@jit_inline
def dot6(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


# ---------------------------------------------------------------- poses and screws
# A pose is 12 numbers: R row-major (9), then p (3). ``links, i`` is link i's row of the model.


@jit_inline
def root_pose(links, q, floating):
    """The root's world pose: the free joint's ``qpos = (x, y, z, qw, qx, qy, qz)`` (quaternion normalised
    here) or the fixed placement of ``links[0]``."""
    if not floating:
        return (links[0, ROT], links[0, ROT + 1], links[0, ROT + 2], links[0, ROT + 3], links[0, ROT + 4],
                links[0, ROT + 5], links[0, ROT + 6], links[0, ROT + 7], links[0, ROT + 8], links[0, POS],
                links[0, POS + 1], links[0, POS + 2])  # fmt: skip
    w, x, y, z = q[3], q[4], q[5], q[6]
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y), q[0], q[1], q[2])  # fmt: skip


@jit_inline
def _pose_row(P, p, links, i, r, s, c, d):
    """Row ``r`` of ``P_p · C_i · Z(θ)`` as ``(x_r, y_r, z_r, p_r)`` (``P_p``: row ``p`` of ``P``): columns 0 and 1
    of ``P_p · C_i`` turn by ``wθ`` (``s, c = sin wθ, cos wθ``), the origin slides ``d = uθ`` along z."""
    b0, b1, b2 = P[p, 3 * r], P[p, 3 * r + 1], P[p, 3 * r + 2]
    a0 = b0 * links[i, ROT] + b1 * links[i, ROT + 3] + b2 * links[i, ROT + 6]
    a1 = b0 * links[i, ROT + 1] + b1 * links[i, ROT + 4] + b2 * links[i, ROT + 7]
    a2 = b0 * links[i, ROT + 2] + b1 * links[i, ROT + 5] + b2 * links[i, ROT + 8]
    a3 = b0 * links[i, POS] + b1 * links[i, POS + 1] + b2 * links[i, POS + 2] + P[p, 9 + r]
    return a0 * c + a1 * s, a1 * c - a0 * s, a2, a3 + a2 * d


@jit_inline
def child_pose(P, p, links, i, theta):
    """World pose ``T_i = T_p · C_i · Z(θ)`` of link ``i`` from its parent's pose, row ``p`` of ``P``."""
    s, c, d = np.sin(links[i, JOINT] * theta), np.cos(links[i, JOINT] * theta), links[i, JOINT + 1] * theta
    x0, y0, z0, p0 = _pose_row(P, p, links, i, 0, s, c, d)
    x1, y1, z1, p1 = _pose_row(P, p, links, i, 1, s, c, d)
    x2, y2, z2, p2 = _pose_row(P, p, links, i, 2, s, c, d)
    return x0, y0, z0, x1, y1, z1, x2, y2, z2, p0, p1, p2


@jit_inline
def poses(topo, links, q, P):
    """World pose of every (joint-aligned) link frame into the rows of ``P`` (``nl × 12``)."""
    floating = topo[2, 0] == 6
    store(P, 0, root_pose(links, q, floating))
    for i in range(1, topo.shape[1]):
        store(P, i, child_pose(P, topo[0, i], links, i, q[topo[1, i] + (1 if floating else 0)]))


@jit_inline
def pose4(p, T):
    """The pose ``p`` (12 numbers) as the 4×4 matrix ``T``."""
    for r in range(3):
        for k in range(3):
            T[r, k] = p[3 * r + k]
        T[r, 3] = p[9 + r]
    T[3, 0] = T[3, 1] = T[3, 2] = 0.0
    T[3, 3] = 1.0


@jit_inline
def screw(T, links, i):
    """World screw of link ``i``'s joint at pose ``T``: ``Ad_T (0, 0, w, 0, 0, u) = (w z, u z + p × w z)``, ``z`` =
    T's z axis."""
    w, u = links[i, JOINT], links[i, JOINT + 1]
    s0, s1, s2 = w * T[2], w * T[5], w * T[8]
    c0, c1, c2 = cross(T[9], T[10], T[11], s0, s1, s2)
    return s0, s1, s2, u * T[2] + c0, u * T[5] + c1, u * T[8] + c2


@jit_inline
def root_screw(T, c):
    """World screw of the free joint's column ``c`` (root pose ``T``): ``ṗ`` along the world axes (``c < 3``),
    then ``ω`` about the root's body axes through its origin, ``(R e_k, p × R e_k)``."""
    if c < 3:
        return 0.0, 0.0, 0.0, 1.0 if c == 0 else 0.0, 1.0 if c == 1 else 0.0, 1.0 if c == 2 else 0.0
    k = c - 3
    x0, x1, x2 = cross(T[9], T[10], T[11], T[k], T[3 + k], T[6 + k])
    return T[k], T[3 + k], T[6 + k], x0, x1, x2


@jit_inline
def ad(V, x):
    """``[ad_V] x = (ω × x_ω, v × x_ω + ω × x_v)``."""
    a0, a1, a2 = cross(V[0], V[1], V[2], x[0], x[1], x[2])
    b0, b1, b2 = cross(V[3], V[4], V[5], x[0], x[1], x[2])
    c0, c1, c2 = cross(V[0], V[1], V[2], x[3], x[4], x[5])
    return a0, a1, a2, b0 + c0, b1 + c1, b2 + c2


# ---------------------------------------------------------------- inertias and Coriolis factors


@jit_inline
def inertia_mul(Ii, x):
    """``I x = (J ω + h × v, m v − h × ω)`` with ``Ii = (m, h, J row-major)``, as a tuple."""
    m, w0, w1, w2, v0, v1, v2 = Ii[0], x[0], x[1], x[2], x[3], x[4], x[5]
    a0, a1, a2 = cross(Ii[1], Ii[2], Ii[3], v0, v1, v2)
    b0, b1, b2 = cross(Ii[1], Ii[2], Ii[3], w0, w1, w2)
    return (Ii[4] * w0 + Ii[5] * w1 + Ii[6] * w2 + a0, Ii[7] * w0 + Ii[8] * w1 + Ii[9] * w2 + a1,
            Ii[10] * w0 + Ii[11] * w1 + Ii[12] * w2 + a2, m * v0 - b0, m * v1 - b1, m * v2 - b2)  # fmt: skip


@jit_inline
def _rj_row(T, r, links, i):
    """Row ``r`` of ``R J`` (``R`` of the pose ``T``, ``J`` link ``i``'s rotational inertia)."""
    j, t0, t1, t2 = MASS + 4, T[3 * r], T[3 * r + 1], T[3 * r + 2]
    return (t0 * links[i, j] + t1 * links[i, j + 3] + t2 * links[i, j + 6],
            t0 * links[i, j + 1] + t1 * links[i, j + 4] + t2 * links[i, j + 7],
            t0 * links[i, j + 2] + t1 * links[i, j + 5] + t2 * links[i, j + 8])  # fmt: skip


@jit_inline
def world_inertia(T, links, i, full):
    """World ``(m, h_w, J_w)`` of link ``i`` at pose ``T`` from its ``(m, h, J)``: ``h_w = R h + m p``,
    ``J_w = R J Rᵀ − m[p][p] − [p][R h] − [R h][p]``, formed as the symmetric
    ``R J Rᵀ + (m p·p + 2 p·Rh) 1 − h_w pᵀ − p (Rh)ᵀ``. ``full = False``: only ``(m, h_w)``, ``J_w = 0``."""
    m, hx, hy, hz = links[i, MASS], links[i, MASS + 1], links[i, MASS + 2], links[i, MASS + 3]
    p0, p1, p2 = T[9], T[10], T[11]
    r0, r1, r2 = T[0] * hx + T[1] * hy + T[2] * hz, T[3] * hx + T[4] * hy + T[5] * hz, T[6] * hx + T[7] * hy + T[8] * hz
    h0, h1, h2 = r0 + m * p0, r1 + m * p1, r2 + m * p2
    if not full:
        return m, h0, h1, h2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    a0, a1, a2 = _rj_row(T, 0, links, i)
    b0, b1, b2 = _rj_row(T, 1, links, i)
    c0, c1, c2 = _rj_row(T, 2, links, i)
    e = m * (p0 * p0 + p1 * p1 + p2 * p2) + 2.0 * (p0 * r0 + p1 * r1 + p2 * r2)
    j00 = a0 * T[0] + a1 * T[1] + a2 * T[2] + e - (h0 * p0 + p0 * r0)
    j01 = a0 * T[3] + a1 * T[4] + a2 * T[5] - (h0 * p1 + p0 * r1)
    j02 = a0 * T[6] + a1 * T[7] + a2 * T[8] - (h0 * p2 + p0 * r2)
    j11 = b0 * T[3] + b1 * T[4] + b2 * T[5] + e - (h1 * p1 + p1 * r1)
    j12 = b0 * T[6] + b1 * T[7] + b2 * T[8] - (h1 * p2 + p1 * r2)
    j22 = c0 * T[6] + c1 * T[7] + c2 * T[8] + e - (h2 * p2 + p2 * r2)
    return m, h0, h1, h2, j00, j01, j02, j01, j11, j12, j02, j12, j22


@jit_inline
def coriolis_factor(Ii, V):
    """The two non-zero blocks of ``B = ½ (−[ad_V]ᵀ I − I [ad_V] + (I V)×̄)`` as ``(B_ωω (9), u (3))``.

    With ``I = [[J, [h]], [−[h], m]]`` (``J`` symmetric) the right column of blocks vanishes and
    ``B = [[½(X + Xᵀ − h vᵀ − v hᵀ) + (v·h) 1 − ½[J ω + h × v], 0], [−[m v + ω × h], 0]]``, ``X = [ω] J``.
    """
    w0, w1, w2, v0, v1, v2 = V[0], V[1], V[2], V[3], V[4], V[5]
    m, h0, h1, h2 = Ii[0], Ii[1], Ii[2], Ii[3]
    j00, j01, j02, j11, j12, j22 = Ii[4], Ii[5], Ii[6], Ii[8], Ii[9], Ii[12]
    x0, x1, x2 = cross(h0, h1, h2, v0, v1, v2)
    f0 = j00 * w0 + j01 * w1 + j02 * w2 + x0  # f_ω = J ω + h × v
    f1 = j01 * w0 + j11 * w1 + j12 * w2 + x1
    f2 = j02 * w0 + j12 * w1 + j22 * w2 + x2
    vh = v0 * h0 + v1 * h1 + v2 * h2
    s01 = 0.5 * ((w1 * j12 - w2 * j11) + (w2 * j00 - w0 * j02) - h0 * v1 - v0 * h1)  # ½(X + Xᵀ − h vᵀ − v hᵀ)
    s02 = 0.5 * ((w1 * j22 - w2 * j12) + (w0 * j01 - w1 * j00) - h0 * v2 - v0 * h2)
    s12 = 0.5 * ((w2 * j02 - w0 * j22) + (w0 * j11 - w1 * j01) - h1 * v2 - v1 * h2)
    c0, c1, c2 = cross(w0, w1, w2, h0, h1, h2)
    return (w1 * j02 - w2 * j01 - h0 * v0 + vh, s01 + 0.5 * f2, s02 - 0.5 * f1,
            s01 - 0.5 * f2, w2 * j01 - w0 * j12 - h1 * v1 + vh, s12 + 0.5 * f0,
            s02 + 0.5 * f1, s12 - 0.5 * f0, w0 * j12 - w1 * j02 - h2 * v2 + vh,
            m * v0 + c0, m * v1 + c1, m * v2 + c2)  # fmt: skip


@jit_inline
def factor_mul(B, x):
    """``B x = (B_ωω x_ω, −u × x_ω)``."""
    c0, c1, c2 = cross(B[9], B[10], B[11], x[0], x[1], x[2])
    return (B[0] * x[0] + B[1] * x[1] + B[2] * x[2], B[3] * x[0] + B[4] * x[1] + B[5] * x[2],
            B[6] * x[0] + B[7] * x[1] + B[8] * x[2], -c0, -c1, -c2)  # fmt: skip


@jit_inline
def factor_tmul(B, x):
    """The ω part of ``Bᵀ x = (B_ωωᵀ x_ω + u × x_v, 0)``."""
    c0, c1, c2 = cross(B[9], B[10], B[11], x[3], x[4], x[5])
    return (B[0] * x[0] + B[3] * x[1] + B[6] * x[2] + c0, B[1] * x[0] + B[4] * x[1] + B[7] * x[2] + c1,
            B[2] * x[0] + B[5] * x[1] + B[8] * x[2] + c2)  # fmt: skip


@jit_inline
def to_child(links, i, s, c, d, u):
    """``X u`` for link ``i``'s parent's twist ``u``: ``X = Ad_{Z⁻¹} Ad_{C⁻¹}``, each as ``Ad_{T⁻¹} u = (Rᵀ u_ω,
    Rᵀ (u_v − p × u_ω))``; ``s, c, d = sin wθ, cos wθ, uθ`` of the joint. Returns a tuple.
    """
    R0, R1, R2, R3, R4, R5, R6, R7, R8 = (links[i, ROT], links[i, ROT + 1], links[i, ROT + 2], links[i, ROT + 3],
                                          links[i, ROT + 4], links[i, ROT + 5], links[i, ROT + 6], links[i, ROT + 7],
                                          links[i, ROT + 8])  # fmt: skip
    c0, c1, c2 = cross(links[i, POS], links[i, POS + 1], links[i, POS + 2], u[0], u[1], u[2])
    d0, d1, d2 = u[3] - c0, u[4] - c1, u[5] - c2
    w0 = R0 * u[0] + R3 * u[1] + R6 * u[2]
    w1 = R1 * u[0] + R4 * u[1] + R7 * u[2]
    w2 = R2 * u[0] + R5 * u[1] + R8 * u[2]
    v0 = R0 * d0 + R3 * d1 + R6 * d2 + d * w1  # − (0, 0, uθ) × ω
    v1 = R1 * d0 + R4 * d1 + R7 * d2 - d * w0
    v2 = R2 * d0 + R5 * d1 + R8 * d2
    return c * w0 + s * w1, c * w1 - s * w0, w2, c * v0 + s * v1, c * v1 - s * v0, v2


@jit_inline
def to_parent(links, i, z, f, F, p):
    """``F[p] += Xᵀ f`` for link ``i``'s wrench ``f`` (``X`` as in :func:`to_child`, ``p`` its parent):
    ``Ad_{T⁻¹}ᵀ f = (R f_ω + p × R f_v, R f_v)``, first for ``Z(θ)``, then for ``C``."""
    s, c, d = z[0], z[1], z[2]
    g0, g1, g2 = c * f[3] - s * f[4], s * f[3] + c * f[4], f[5]  # Rz f_v
    n0 = c * f[0] - s * f[1] - d * g1  # Rz f_ω + (0, 0, uθ) × Rz f_v
    n1 = s * f[0] + c * f[1] + d * g0
    n2 = f[2]
    R0, R1, R2, R3, R4, R5, R6, R7, R8 = (links[i, ROT], links[i, ROT + 1], links[i, ROT + 2], links[i, ROT + 3],
                                          links[i, ROT + 4], links[i, ROT + 5], links[i, ROT + 6], links[i, ROT + 7],
                                          links[i, ROT + 8])  # fmt: skip
    r0, r1, r2 = R0 * g0 + R1 * g1 + R2 * g2, R3 * g0 + R4 * g1 + R5 * g2, R6 * g0 + R7 * g1 + R8 * g2
    c0, c1, c2 = cross(links[i, POS], links[i, POS + 1], links[i, POS + 2], r0, r1, r2)
    m0, m1, m2 = R0 * n0 + R1 * n1 + R2 * n2 + c0, R3 * n0 + R4 * n1 + R5 * n2 + c1, R6 * n0 + R7 * n1 + R8 * n2 + c2
    F[p, 0] += m0  # after every read of links: F may alias it, as far as the compiler knows
    F[p, 1] += m1
    F[p, 2] += m2
    F[p, 3] += r0
    F[p, 4] += r1
    F[p, 5] += r2
