"""Compiled kernels of rigid-body-tree dynamics over flat arrays (numba; spatial vectors are ``[ω; v]``).

Everything is computed in the world (space) frame, so the recursions need no change of frame:

    S_a   world screw of DOF column a;  Ṡ_a = [ad_{V_i}] S_a  (link i owns a; body-fixed screws)
    V_i   = V_λ(i) + Σ_{a ∈ i} S_a q̇_a                         spatial twist of link i
    I_i   = (m, h = m·c, J)  world spatial inertia: I (ω, v) = (J ω + h × v, m v − h × ω)
    B_i   = ½ (−[ad_V]ᵀ I − I [ad_V] + (I V)×̄)                  Coriolis factor (Echeandia & Wensing 2021)
    I^C_i, B^C_i  summed over the subtree of link i (composite rigid bodies)
    M_ab  = S_aᵀ I^C_i S_b                                      for b on the path from link i to the root
    C_ab  = S_aᵀ (I^C_i Ṡ_b + B^C_i S_b),   C_ba = S_bᵀ (I^C_i Ṡ_a + B^C_i S_a)
    G_a   = S_aᵀ I^C_i V̇_0,   V̇_0 = (0, −g)                     gravity as an upward base acceleration
    τ     : Newton–Euler, f_i = I_i A_i + V_i ×* I_i V_i,  A_i = A_λ + Σ (Ṡ_a q̇_a + S_a q̈_a)

This C is the Christoffel-consistent factorisation (``Ṁ − 2C`` skew-symmetric). A floating root owns
six columns with MuJoCo's free-joint velocity ``(ṗ_world, ω_body)``; its translation columns are fixed
in the world (``Ṡ = 0``).

Link frames are joint-aligned (as in Pinocchio): link ``i``'s frame has its origin on the joint axis and
its z axis along it, so ``T_λ(i),i(q_i) = C_i · Z(q_i)`` with a constant placement ``C_i = (R_i, p_i)``
and a screw motion ``Z(θ)`` of ``w_i θ`` about z and ``u_i θ`` along z (joint screw ``(0, 0, w, 0, 0, u)``:
``w = 1, u = 0`` for a revolute joint). :class:`~m2r_gym.dynamics.tree.RigidBodyTree` moves its links'
frames there once; a pose then costs one sin/cos and no matrix exponential.

Array layouts (built by :class:`m2r_gym.dynamics.tree.RigidBodyTree`):

    topo[0] = parent, topo[1] = first column, topo[2] = end column of each link (links parents first)
    links[i] = R_i (9, row-major) | p_i (3) | w_i | u_i | m | h = m·com (3) | J about the link origin (9)
               | armature of the link's columns (6; one for a joint) | gravity (3, row 0 only)
    model    = links (nl × LINK_SIZE) | topo (3 × nl, int64 bits): the whole tree in one buffer
    data     = M | C | G (2 nv² + nv) | τ (nv) | workspace: a tree's whole workspace in one buffer

The ``*_into`` entry points take ``model`` and ``data`` and are compiled for exactly their argument
types: each array argument costs about 50 ns to pass from Python, a tenth of an RNEA at 6 modules.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.lib.stride_tricks import as_strided

# error_model="numpy": no Python-style zero-division checks in the inner loops (inputs are checked first);
# fastmath "contract" only fuses a·b + c into FMAs (one rounding instead of two; 15 % off an RNEA), nothing
# that assumes finite values or reorders sums
_FLAGS = {"cache": True, "error_model": "numpy", "fastmath": {"contract"}}
_jit = njit(**_FLAGS)
_jit_inline = njit(**_FLAGS, inline="always")

ROT, POS, JOINT, MASS, ARMATURE, GRAVITY, LINK_SIZE = 0, 9, 12, 14, 27, 33, 36
WANT_M, WANT_C, WANT_G = 1, 2, 4
OK, NOT_FINITE, BAD_SHAPE, BAD_DATA = 0, 1, 2, 3  # BAD_DATA: workspace of another tree


@_jit_inline
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@_jit_inline
def _all_finite(x):
    acc = 0.0
    for i in range(x.shape[0]):
        acc += x[i] * 0.0  # NaN for NaN or ±inf; no branch per entry
    return acc == 0.0


@_jit_inline
def _carve(ws, o, rows, cols):
    """``rows × cols`` entries of the flat workspace from offset ``o`` as a 2-D view, and the offset after them.

    ``as_strided`` rather than ``reshape``, which calls a runtime helper (≈ 30 ns a view, a tenth of an RNEA).
    """
    return as_strided(ws[o:], shape=(rows, cols), strides=(8 * cols, 8)), o + rows * cols


@_jit_inline
def _carve_poses(ws, o, n):
    """``n`` 4×4 poses from offset ``o`` of the flat workspace (as :func:`_carve`), and the offset after them."""
    return as_strided(ws[o:], shape=(n, 4, 4), strides=(128, 32, 8)), o + 16 * n


@_jit_inline
def check_q(topo, q):
    """``OK``, ``BAD_SHAPE`` (``q`` must have ``nq`` entries) or ``NOT_FINITE``."""
    nv = topo[2, topo.shape[1] - 1]
    if q.shape[0] != nv + (1 if topo[2, 0] == 6 else 0):
        return BAD_SHAPE
    return OK if _all_finite(q) else NOT_FINITE


@_jit_inline
def check_state(topo, q, qd, qdd):
    """``OK``, ``BAD_SHAPE`` (``q`` must have ``nq`` entries, ``qd``/``qdd`` ``nv``) or ``NOT_FINITE``."""
    nv = topo[2, topo.shape[1] - 1]
    if qd.shape[0] != nv or qdd.shape[0] != nv:
        return BAD_SHAPE
    status = check_q(topo, q)
    if status != OK:
        return status
    return OK if _all_finite(qd) and _all_finite(qdd) else NOT_FINITE


@_jit
def _quat_pose(q, out):
    """Pose from MuJoCo's free-joint ``qpos = (x, y, z, qw, qx, qy, qz)`` (quaternion normalised here)."""
    w, x, y, z = q[3], q[4], q[5], q[6]
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    out[0, 0], out[0, 1], out[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    out[1, 0], out[1, 1], out[1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    out[2, 0], out[2, 1], out[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    out[0, 3], out[1, 3], out[2, 3] = q[0], q[1], q[2]
    out[3, 0] = out[3, 1] = out[3, 2] = 0.0
    out[3, 3] = 1.0


@_jit
def link_poses(topo, links, q, T):
    """World pose ``T_i = T_λ(i) · C_i · Z(q_i)`` of every (joint-aligned) link frame, into ``T``."""
    nl = topo.shape[1]
    floating = topo[2, 0] == 6
    if floating:
        _quat_pose(q, T[0])
    else:
        for r in range(3):
            for k in range(3):
                T[0, r, k] = links[0, ROT + 3 * r + k]
            T[0, r, 3] = links[0, POS + r]
        T[0, 3, 0] = T[0, 3, 1] = T[0, 3, 2] = 0.0
        T[0, 3, 3] = 1.0
    for i in range(1, nl):
        link, P = links[i], T[topo[0, i]]
        theta = q[topo[1, i] + (1 if floating else 0)]
        s, c, d = np.sin(link[JOINT] * theta), np.cos(link[JOINT] * theta), link[JOINT + 1] * theta
        for r in range(3):  # row r of P · C_i, then Z: columns 0 and 1 turn by wθ, the origin slides dθ along z
            a0 = P[r, 0] * link[ROT] + P[r, 1] * link[ROT + 3] + P[r, 2] * link[ROT + 6]
            a1 = P[r, 0] * link[ROT + 1] + P[r, 1] * link[ROT + 4] + P[r, 2] * link[ROT + 7]
            a2 = P[r, 0] * link[ROT + 2] + P[r, 1] * link[ROT + 5] + P[r, 2] * link[ROT + 8]
            a3 = P[r, 0] * link[POS] + P[r, 1] * link[POS + 1] + P[r, 2] * link[POS + 2] + P[r, 3]
            T[i, r, 0], T[i, r, 1], T[i, r, 2], T[i, r, 3] = a0 * c + a1 * s, a1 * c - a0 * s, a2, a3 + a2 * d
        T[i, 3, 0] = T[i, 3, 1] = T[i, 3, 2] = 0.0
        T[i, 3, 3] = 1.0


@_jit_inline
def _joint_screw(T, link, out):
    """World screw of a link's joint, ``Ad_T (0, 0, w, 0, 0, u) = (w z, u z + p × w z)`` with ``z`` = T's z axis."""
    w, u = link[JOINT], link[JOINT + 1]
    out[0], out[1], out[2] = w * T[0, 2], w * T[1, 2], w * T[2, 2]
    c0, c1, c2 = _cross(T[0, 3], T[1, 3], T[2, 3], out[0], out[1], out[2])
    out[3], out[4], out[5] = u * T[0, 2] + c0, u * T[1, 2] + c1, u * T[2, 2] + c2


@_jit_inline
def _ad_mul(V, x, out):
    """``[ad_V] x = (ω × x_ω, v × x_ω + ω × x_v)``."""
    a0, a1, a2 = _cross(V[0], V[1], V[2], x[0], x[1], x[2])
    b0, b1, b2 = _cross(V[3], V[4], V[5], x[0], x[1], x[2])
    c0, c1, c2 = _cross(V[0], V[1], V[2], x[3], x[4], x[5])
    out[0], out[1], out[2], out[3], out[4], out[5] = a0, a1, a2, b0 + c0, b1 + c1, b2 + c2


@_jit_inline
def _inertia(Ii, x):
    """``I x = (J ω + h × v, m v − h × ω)`` with ``Ii = (m, h, J row-major)``, as a tuple (``x``: array or tuple)."""
    m, w0, w1, w2, v0, v1, v2 = Ii[0], x[0], x[1], x[2], x[3], x[4], x[5]
    a0, a1, a2 = _cross(Ii[1], Ii[2], Ii[3], v0, v1, v2)
    b0, b1, b2 = _cross(Ii[1], Ii[2], Ii[3], w0, w1, w2)
    return (Ii[4] * w0 + Ii[5] * w1 + Ii[6] * w2 + a0, Ii[7] * w0 + Ii[8] * w1 + Ii[9] * w2 + a1,
            Ii[10] * w0 + Ii[11] * w1 + Ii[12] * w2 + a2, m * v0 - b0, m * v1 - b1, m * v2 - b2)  # fmt: skip


@_jit_inline
def _put(out, x):
    out[0], out[1], out[2], out[3], out[4], out[5] = x


@_jit_inline
def _inertia_mul(Ii, x, out):
    """``out = I x`` (:func:`_inertia`)."""
    _put(out, _inertia(Ii, x))


@_jit_inline
def _dot6(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@_jit
def _world_inertia(T, link, out):
    """World ``(m, h_w, J_w)`` from the link's ``(m, h, J)``: ``h_w = R h + m p``,
    ``J_w = R J Rᵀ − m[p][p] − [p][R h] − [R h][p]``."""
    m = link[MASS]
    p = (T[0, 3], T[1, 3], T[2, 3])
    hx, hy, hz = link[MASS + 1], link[MASS + 2], link[MASS + 3]
    Rh = (T[0, 0] * hx + T[0, 1] * hy + T[0, 2] * hz,
          T[1, 0] * hx + T[1, 1] * hy + T[1, 2] * hz,
          T[2, 0] * hx + T[2, 1] * hy + T[2, 2] * hz)  # fmt: skip
    out[0] = m
    for r in range(3):
        out[1 + r] = Rh[r] + m * p[r]
    pp = p[0] * p[0] + p[1] * p[1] + p[2] * p[2]
    pRh = p[0] * Rh[0] + p[1] * Rh[1] + p[2] * Rh[2]
    J = MASS + 4
    for r in range(3):
        RJ0 = T[r, 0] * link[J] + T[r, 1] * link[J + 3] + T[r, 2] * link[J + 6]
        RJ1 = T[r, 0] * link[J + 1] + T[r, 1] * link[J + 4] + T[r, 2] * link[J + 7]
        RJ2 = T[r, 0] * link[J + 2] + T[r, 1] * link[J + 5] + T[r, 2] * link[J + 8]
        for k in range(3):
            e = 1.0 if r == k else 0.0
            # −[a][b] = a·b 1 − b aᵀ, so −m[p][p] = m(p·p 1 − p pᵀ) and −[p][Rh] − [Rh][p] = 2 p·Rh 1 − Rh pᵀ − p Rhᵀ
            out[4 + 3 * r + k] = (RJ0 * T[k, 0] + RJ1 * T[k, 1] + RJ2 * T[k, 2] + m * (pp * e - p[r] * p[k])
                                  + 2.0 * pRh * e - Rh[r] * p[k] - p[r] * Rh[k])  # fmt: skip


@_jit
def _coriolis_factor(Ii, V, B):
    """The two non-zero blocks of ``B = ½ (−[ad_V]ᵀ I − I [ad_V] + (I V)×̄)``, into ``B = (B_ωω (9), u (3))``.

    With ``I = [[J, [h]], [−[h], m]]`` the right column of blocks vanishes and
    ``B = [[½([ω]J − J[ω] − [v][h] − [h][v] − [Jω + h × v]), 0], [−[m v + ω × h], 0]]``.
    """
    w0, w1, w2, v0, v1, v2 = V[0], V[1], V[2], V[3], V[4], V[5]
    m, h0, h1, h2 = Ii[0], Ii[1], Ii[2], Ii[3]
    v = (v0, v1, v2)
    h = (h0, h1, h2)
    W = ((0.0, -w2, w1), (w2, 0.0, -w0), (-w1, w0, 0.0))
    x0, x1, x2 = _cross(h0, h1, h2, v0, v1, v2)
    f0 = Ii[4] * w0 + Ii[5] * w1 + Ii[6] * w2 + x0  # f_ω = J ω + h × v
    f1 = Ii[7] * w0 + Ii[8] * w1 + Ii[9] * w2 + x1
    f2 = Ii[10] * w0 + Ii[11] * w1 + Ii[12] * w2 + x2
    F = ((0.0, -f2, f1), (f2, 0.0, -f0), (-f1, f0, 0.0))
    vh = v0 * h0 + v1 * h1 + v2 * h2
    for r in range(3):
        for k in range(3):
            wj = W[r][0] * Ii[4 + k] + W[r][1] * Ii[7 + k] + W[r][2] * Ii[10 + k]  # ([ω] J)_rk
            jw = Ii[4 + 3 * r] * W[0][k] + Ii[5 + 3 * r] * W[1][k] + Ii[6 + 3 * r] * W[2][k]  # (J [ω])_rk
            vhhv = h[r] * v[k] + v[r] * h[k] - (2.0 * vh if r == k else 0.0)  # [v][h] + [h][v]
            B[3 * r + k] = 0.5 * (wj - jw - vhhv - F[r][k])
    c0, c1, c2 = _cross(w0, w1, w2, h0, h1, h2)
    B[9], B[10], B[11] = m * v0 + c0, m * v1 + c1, m * v2 + c2


@_jit_inline
def _factor_mul(B, x, out):
    """``B x = (B_ωω x_ω, −u × x_ω)``."""
    for r in range(3):
        out[r] = B[3 * r] * x[0] + B[3 * r + 1] * x[1] + B[3 * r + 2] * x[2]
    c0, c1, c2 = _cross(B[9], B[10], B[11], x[0], x[1], x[2])
    out[3], out[4], out[5] = -c0, -c1, -c2


@_jit_inline
def _factor_tmul(B, x, out):
    """``Bᵀ x = (B_ωωᵀ x_ω + u × x_v, 0)``."""
    c0, c1, c2 = _cross(B[9], B[10], B[11], x[3], x[4], x[5])
    for r in range(3):
        out[r] = B[r] * x[0] + B[3 + r] * x[1] + B[6 + r] * x[2]
    out[0] += c0
    out[1] += c1
    out[2] += c2
    out[3] = out[4] = out[5] = 0.0


@_jit
def _root_screws(T0, S):
    """World screws of the free joint's six columns into rows ``S[0:6]``: ``ṗ`` along the world axes, then
    ``ω`` about the root's body axes through its origin, ``(R e_c, p × R e_c)``."""
    for c in range(3):
        S[c, :] = 0.0
        S[c, 3 + c] = 1.0
        for r in range(3):
            S[3 + c, r] = T0[r, c]
        x0, x1, x2 = _cross(T0[0, 3], T0[1, 3], T0[2, 3], T0[0, c], T0[1, c], T0[2, c])
        S[3 + c, 3], S[3 + c, 4], S[3 + c, 5] = x0, x1, x2


@_jit
def workspace_size(nl, nv):
    """Length of the flat workspace the kernels need for ``nl`` links and ``nv`` columns (``terms`` needs most)."""
    return nl * 16 + 2 * nv * 6 + nl * 6 + 2 * nl * 13 + nl * 12 + 24


@_jit
def terms(topo, links, q, qd, mode, out, ws):
    """Fill ``out = M | C | G`` (flat) as asked by ``mode`` (bit flags); returns a :func:`check_state` code.

    ``ws`` is a flat scratch buffer of :func:`workspace_size`; nothing is allocated here.
    """
    status = check_state(topo, q, qd, qd)
    if status != OK:
        return status
    nl = topo.shape[1]
    nv = qd.shape[0]
    if out.shape[0] != 2 * nv * nv + nv or ws.shape[0] < workspace_size(nl, nv):
        return BAD_DATA
    parent, start, end = topo[0], topo[1], topo[2]
    floating = end[0] == 6
    want_m, want_c = (mode & WANT_M) != 0, (mode & WANT_C) != 0
    want_g = (mode & WANT_G) != 0
    M = out[: nv * nv].reshape((nv, nv))
    C = out[nv * nv : 2 * nv * nv].reshape((nv, nv))
    G = out[2 * nv * nv : 2 * nv * nv + nv]
    T, o = _carve_poses(ws, 0, nl)
    S, o = _carve(ws, o, nv, 6)
    Sd, o = _carve(ws, o, nv, 6)
    V, o = _carve(ws, o, nl, 6)
    Iw, o = _carve(ws, o, nl, 13)
    IC, o = _carve(ws, o, nl, 13)
    BC, o = _carve(ws, o, nl, 12)
    F, H, Bt, BS = ws[o : o + 6], ws[o + 6 : o + 12], ws[o + 12 : o + 18], ws[o + 18 : o + 24]

    # forward pass: poses, world screws and their rates, twists, world inertias
    link_poses(topo, links, q, T)
    V[0, :] = 0.0
    if floating:
        _root_screws(T[0], S)
        for c in range(6):
            for r in range(6):
                V[0, r] += S[c, r] * qd[c]
        for c in range(3):
            Sd[c, :] = 0.0
            _ad_mul(V[0], S[3 + c], Sd[3 + c])
    for i in range(1, nl):
        a = start[i]
        _joint_screw(T[i], links[i], S[a])
        for r in range(6):
            V[i, r] = V[parent[i], r] + S[a, r] * qd[a]
        _ad_mul(V[i], S[a], Sd[a])
    for i in range(nl):
        _world_inertia(T[i], links[i], Iw[i])

    # backward pass: composite inertias and Coriolis factors
    IC[:, :] = Iw
    if want_c:
        for i in range(nl):
            _coriolis_factor(Iw[i], V[i], BC[i])
    for i in range(nl - 1, 0, -1):
        for r in range(13):
            IC[parent[i], r] += IC[i, r]
        if want_c:
            for r in range(12):
                BC[parent[i], r] += BC[i, r]

    if want_m:
        M[:, :] = 0.0
    if want_c:
        C[:, :] = 0.0
    gx, gy, gz = links[0, GRAVITY], links[0, GRAVITY + 1], links[0, GRAVITY + 2]
    if want_m or want_c or want_g:
        for i in range(nl):
            for a in range(start[i], end[i]):
                _inertia_mul(IC[i], S[a], F)  # F = I^C_i S_a
                if want_g:  # S_aᵀ I^C_i (0, −g), with I (0, −g) = (−h × g, −m g)
                    h0, h1, h2 = _cross(IC[i, 1], IC[i, 2], IC[i, 3], gx, gy, gz)
                    G[a] = -(S[a, 0] * h0 + S[a, 1] * h1 + S[a, 2] * h2) - IC[i, 0] * (
                        S[a, 3] * gx + S[a, 4] * gy + S[a, 5] * gz
                    )
                if want_c:  # H = I^C_i Ṡ_a + B^C_i S_a,  Bt = B^C_iᵀ S_a
                    _inertia_mul(IC[i], Sd[a], H)
                    _factor_mul(BC[i], S[a], BS)
                    for r in range(6):
                        H[r] += BS[r]
                    _factor_tmul(BC[i], S[a], Bt)
                j = i
                while j >= 0:
                    for b in range(start[j], end[j]):
                        if want_m and (j != i or b <= a):
                            M[a, b] = _dot6(F, S[b])
                            M[b, a] = M[a, b]
                        if want_c:
                            C[a, b] = _dot6(F, Sd[b]) + _dot6(Bt, S[b])
                            if j != i:
                                C[b, a] = _dot6(S[b], H)
                    j = parent[j]
                if want_m:
                    M[a, a] += links[i, ARMATURE + a - start[i]]

    return OK


@_jit
def rnea(topo, links, q, qd, qdd, tau, ws):
    """``τ = M q̈ + C q̇ + G`` by Newton–Euler in the joint-aligned link frames (MR §8.3.2), where inertias
    stay constant and each joint's screw is ``S = (0, 0, w, 0, 0, u)``:

        V_i = X_i V_λ + S q̇_i,   V̇_i = X_i V̇_λ + [ad_{V_i}] S q̇_i + S q̈_i,   X_i = Ad_{(C_i Z(q_i))⁻¹}
        F_i = 𝒢_i V̇_i − [ad_{V_i}]ᵀ 𝒢_i V_i + Σ_c X_cᵀ F_c,   τ_i = Sᵀ F_i (+ armature q̈_i)

    Gravity enters as the root acceleration ``(0, −Rᵀg)``. Returns a :func:`check_state` code.
    """
    status = check_state(topo, q, qd, qdd)
    if status != OK:
        return status
    nl = topo.shape[1]
    if tau.shape[0] != qd.shape[0] or ws.shape[0] < workspace_size(nl, qd.shape[0]):
        return BAD_DATA
    parent, start, end = topo[0], topo[1], topo[2]
    floating = end[0] == 6
    V, o = _carve(ws, 0, nl, 6)
    Vd, o = _carve(ws, o, nl, 6)
    F, o = _carve(ws, o, nl, 6)
    Z, o = _carve(ws, o, nl, 3)  # sin wθ, cos wθ, uθ of each joint
    L, o = _carve(ws, o, 4, 4)  # root pose in the world
    gx, gy, gz = links[0, GRAVITY], links[0, GRAVITY + 1], links[0, GRAVITY + 2]
    if floating:
        _quat_pose(q, L)
    else:
        for r in range(3):
            for k in range(3):
                L[r, k] = links[0, ROT + 3 * r + k]
    # root twist and acceleration in the root frame: ω_b, Rᵀ ṗ, and gravity as an upward acceleration
    for r in range(3):
        g_r = -(L[0, r] * gx + L[1, r] * gy + L[2, r] * gz)
        if floating:
            V[0, r] = qd[3 + r]
            V[0, 3 + r] = L[0, r] * qd[0] + L[1, r] * qd[1] + L[2, r] * qd[2]
            Vd[0, r] = qdd[3 + r]
            Vd[0, 3 + r] = L[0, r] * qdd[0] + L[1, r] * qdd[1] + L[2, r] * qdd[2] + g_r
        else:
            V[0, r] = V[0, 3 + r] = Vd[0, r] = 0.0
            Vd[0, 3 + r] = g_r
    if floating:
        c0, c1, c2 = _cross(V[0, 0], V[0, 1], V[0, 2], V[0, 3], V[0, 4], V[0, 5])
        Vd[0, 3] -= c0
        Vd[0, 4] -= c1
        Vd[0, 5] -= c2
    # link by link in locals (v, e), stored once: stores into the workspace would force the compiler to
    # reload everything it read before them
    for i in range(nl):
        if i == 0:
            v = (V[0, 0], V[0, 1], V[0, 2], V[0, 3], V[0, 4], V[0, 5])
            e = (Vd[0, 0], Vd[0, 1], Vd[0, 2], Vd[0, 3], Vd[0, 4], Vd[0, 5])
        else:
            a, link = start[i], links[i]
            theta = q[a + (1 if floating else 0)]
            w, u = link[JOINT], link[JOINT + 1]
            s, c, d = np.sin(w * theta), np.cos(w * theta), u * theta
            v0, v1, v2, v3, v4, v5 = _to_child(link, s, c, d, V[parent[i]])
            e0, e1, e2, e3, e4, e5 = _to_child(link, s, c, d, Vd[parent[i]])
            wd, ud = w * qd[a], u * qd[a]
            v = (v0, v1, v2 + wd, v3, v4, v5 + ud)
            # V̇ = X V̇_λ + [ad_V] S q̇ + S q̈, with [ad_V] S q̇ = (ω × w ẑ, ω × u ẑ + v × w ẑ) q̇
            e = (e0 + v1 * wd, e1 - v0 * wd, e2 + w * qdd[a], e3 + v1 * ud + v4 * wd, e4 - v0 * ud - v3 * wd,
                 e5 + u * qdd[a])  # fmt: skip
            Z[i, 0], Z[i, 1], Z[i, 2] = s, c, d
            _put(V[i], v)
            _put(Vd[i], e)
        Ii = links[i, MASS:]
        f = _inertia(Ii, e)
        p = _inertia(Ii, v)  # − [ad_V]ᵀ (𝒢 V) = (ω × p_ω + v × p_v, ω × p_v)
        a0, a1, a2 = _cross(v[0], v[1], v[2], p[0], p[1], p[2])
        b0, b1, b2 = _cross(v[3], v[4], v[5], p[3], p[4], p[5])
        c0, c1, c2 = _cross(v[0], v[1], v[2], p[3], p[4], p[5])
        _put(F[i], (f[0] + a0 + b0, f[1] + a1 + b1, f[2] + a2 + b2, f[3] + c0, f[4] + c1, f[5] + c2))
    for i in range(nl - 1, 0, -1):
        a, link = start[i], links[i]
        tau[a] = link[JOINT] * F[i, 2] + link[JOINT + 1] * F[i, 5] + link[ARMATURE] * qdd[a]
        _to_parent(link, Z[i], F[i], F[parent[i]])
    if floating:  # ṗ columns see R F_v, ω_b columns see F_ω
        for r in range(3):
            tau[r] = L[r, 0] * F[0, 3] + L[r, 1] * F[0, 4] + L[r, 2] * F[0, 5]
            tau[3 + r] = F[0, r]
    return OK


@_jit
def passivity_torque(topo, links, q, qd, qd_r, qdd_r, tau, ws):
    """``τ = M(q) q̈_r + C(q, q̇) q̇_r + G(q)`` in O(n), without forming ``M`` or ``C`` (Slotine–Li's RNEA).

    The model term of passivity-based controllers, with the same Christoffel-consistent ``C`` as
    :func:`terms`: a world-frame Newton–Euler pass that carries the actual twist ``V`` (for ``Ṡ`` and
    ``B``) beside the reference twist ``W``:

        V_i = V_λ + S_i q̇_i,   W_i = W_λ + S_i q̇_r,i,   Ȧ_i = Ȧ_λ + Ṡ_i q̇_r,i + S_i q̈_r,i,   Ṡ_i = [ad_{V_i}] S_i
        F_i = I_i Ȧ_i + B_i(V_i) W_i,   τ_i = S_iᵀ Σ_{subtree} F  (+ armature · q̈_r,i),   Ȧ_0 = (0, −g)

    With ``q̇_r = q̇`` and ``q̈_r = q̈`` it is inverse dynamics. Returns a :func:`check_state` code.
    """
    status = check_state(topo, q, qd, qd_r)
    if status != OK:
        return status
    if qdd_r.shape[0] != qd.shape[0]:
        return BAD_SHAPE
    if not _all_finite(qdd_r):
        return NOT_FINITE
    nl = topo.shape[1]
    nv = qd.shape[0]
    if tau.shape[0] != nv or ws.shape[0] < workspace_size(nl, nv):
        return BAD_DATA
    parent, start, end = topo[0], topo[1], topo[2]
    floating = end[0] == 6
    T, o = _carve_poses(ws, 0, nl)
    V, o = _carve(ws, o, nl, 6)
    W, o = _carve(ws, o, nl, 6)
    A, o = _carve(ws, o, nl, 6)
    F, o = _carve(ws, o, nl, 6)
    S, o = _carve(ws, o, nv, 6)
    Iw, B, Sd, x = ws[o : o + 13], ws[o + 13 : o + 25], ws[o + 25 : o + 31], ws[o + 31 : o + 37]

    link_poses(topo, links, q, T)
    for r in range(6):
        V[0, r] = W[0, r] = A[0, r] = 0.0
    for r in range(3):
        A[0, 3 + r] = -links[0, GRAVITY + r]  # gravity as an upward acceleration
    if floating:
        _root_screws(T[0], S)
        for c in range(6):
            for r in range(6):
                V[0, r] += S[c, r] * qd[c]
                W[0, r] += S[c, r] * qd_r[c]
                A[0, r] += S[c, r] * qdd_r[c]
        for c in range(3, 6):  # the ṗ columns are fixed in the world; the ω_b columns turn with the root
            _ad_mul(V[0], S[c], Sd)
            for r in range(6):
                A[0, r] += Sd[r] * qd_r[c]
    for i in range(1, nl):
        a, p = start[i], parent[i]
        _joint_screw(T[i], links[i], S[a])
        for r in range(6):
            V[i, r] = V[p, r] + S[a, r] * qd[a]
            W[i, r] = W[p, r] + S[a, r] * qd_r[a]
        _ad_mul(V[i], S[a], Sd)
        for r in range(6):
            A[i, r] = A[p, r] + Sd[r] * qd_r[a] + S[a, r] * qdd_r[a]
    for i in range(nl):
        _world_inertia(T[i], links[i], Iw)
        _coriolis_factor(Iw, V[i], B)
        _inertia_mul(Iw, A[i], F[i])
        _factor_mul(B, W[i], x)
        for r in range(6):
            F[i, r] += x[r]
    for i in range(nl - 1, 0, -1):
        a = start[i]
        tau[a] = _dot6(S[a], F[i]) + links[i, ARMATURE] * qdd_r[a]
        for r in range(6):
            F[parent[i], r] += F[i, r]
    for c in range(end[0]):
        tau[c] = _dot6(S[c], F[0]) + links[0, ARMATURE + c] * qdd_r[c]
    return OK


@_jit_inline
def _to_child(link, s, c, d, u):
    """``X u`` for a parent's twist ``u``: ``X = Ad_{Z⁻¹} Ad_{C⁻¹}``, each as ``Ad_{T⁻¹} u = (Rᵀ u_ω,
    Rᵀ (u_v − p × u_ω))``; ``s, c, d = sin wθ, cos wθ, uθ`` of the joint. Returns a tuple.
    """
    c0, c1, c2 = _cross(link[POS], link[POS + 1], link[POS + 2], u[0], u[1], u[2])
    d0, d1, d2 = u[3] - c0, u[4] - c1, u[5] - c2
    w0 = link[ROT] * u[0] + link[ROT + 3] * u[1] + link[ROT + 6] * u[2]
    w1 = link[ROT + 1] * u[0] + link[ROT + 4] * u[1] + link[ROT + 7] * u[2]
    w2 = link[ROT + 2] * u[0] + link[ROT + 5] * u[1] + link[ROT + 8] * u[2]
    v0 = link[ROT] * d0 + link[ROT + 3] * d1 + link[ROT + 6] * d2 + d * w1  # − (0, 0, uθ) × ω
    v1 = link[ROT + 1] * d0 + link[ROT + 4] * d1 + link[ROT + 7] * d2 - d * w0
    v2 = link[ROT + 2] * d0 + link[ROT + 5] * d1 + link[ROT + 8] * d2
    return c * w0 + s * w1, c * w1 - s * w0, w2, c * v0 + s * v1, c * v1 - s * v0, v2


@_jit_inline
def _to_parent(link, z, f, out):
    """``out += Xᵀ f`` for a child's wrench ``f`` (``X`` as in :func:`_to_child`):
    ``Ad_{T⁻¹}ᵀ f = (R f_ω + p × R f_v, R f_v)``, first for ``Z(θ)``, then for ``C``."""
    s, c, d = z[0], z[1], z[2]
    g0, g1, g2 = c * f[3] - s * f[4], s * f[3] + c * f[4], f[5]  # Rz f_v
    n0 = c * f[0] - s * f[1] - d * g1  # Rz f_ω + (0, 0, uθ) × Rz f_v
    n1 = s * f[0] + c * f[1] + d * g0
    n2 = f[2]
    R = link[ROT : ROT + 9]
    r0, r1, r2 = R[0] * g0 + R[1] * g1 + R[2] * g2, R[3] * g0 + R[4] * g1 + R[5] * g2, R[6] * g0 + R[7] * g1 + R[8] * g2
    c0, c1, c2 = _cross(link[POS], link[POS + 1], link[POS + 2], r0, r1, r2)
    m0, m1, m2 = (
        R[0] * n0 + R[1] * n1 + R[2] * n2 + c0,
        R[3] * n0 + R[4] * n1 + R[5] * n2 + c1,
        R[6] * n0 + R[7] * n1 + R[8] * n2 + c2,
    )
    out[0] += m0  # after every read of link: out may alias it, as far as the compiler knows
    out[1] += m1
    out[2] += m2
    out[3] += r0
    out[4] += r1
    out[5] += r2


@_jit
def space_jacobian(topo, links, q, link, J, T_link):
    """Columns ``S_a`` of every DOF on the path from ``link`` to the root (zeros elsewhere) into ``J`` (6×nv).

    Also writes the link's world pose into ``T_link``; returns a :func:`check_state` code.
    """
    status = check_q(topo, q)
    if status != OK:
        return status
    nl = topo.shape[1]
    parent, start, end = topo[0], topo[1], topo[2]
    T = np.empty((nl, 4, 4))
    link_poses(topo, links, q, T)
    J[:, :] = 0.0
    col = np.empty(6)
    j = link
    while j >= 0:
        if j == 0 and end[0] == 6:
            _root_screws(T[0], J.T)
        elif j > 0:
            _joint_screw(T[j], links[j], col)
            J[:, start[j]] = col
        j = parent[j]
    T_link[:, :] = T[link]
    return OK


@_jit
def data_size(nl, nv):
    """Length of a tree's data buffer: ``M | C | G``, ``τ``, then the :func:`workspace_size` workspace."""
    return 2 * nv * nv + 2 * nv + workspace_size(nl, nv)


@_jit_inline
def _unpack(model):
    """``(topo, links)`` views of a model buffer."""
    nl = model.shape[0] // (LINK_SIZE + 3)
    links = as_strided(model, shape=(nl, LINK_SIZE), strides=(8 * LINK_SIZE, 8))
    topo = as_strided(model[nl * LINK_SIZE :].view(np.int64), shape=(3, nl), strides=(8 * nl, 8))
    return topo, links


@_jit_inline
def _split(topo, data):
    """``(out, τ, workspace)`` views of a data buffer, and whether it was made for this tree."""
    nl = topo.shape[1]
    nv = topo[2, nl - 1]
    o = 2 * nv * nv + nv
    return data[:o], data[o : o + nv], data[o + nv :], data.shape[0] == data_size(nl, nv)


def _entry(signature: str):
    """Compile for exactly ``signature``: other argument types raise ``TypeError`` instead of compiling a new
    specialisation, so the Python methods can call an entry point without checking types first."""
    return njit(signature, **_FLAGS)


_F1 = "float64[::1]"


@_entry(f"int64({_F1}, {_F1}, {_F1}, int64, {_F1})")
def terms_into(model, q, qd, mode, data):
    """:func:`terms` into ``data``'s ``M | C | G``."""
    topo, links = _unpack(model)
    out, _, ws, ok = _split(topo, data)
    return terms(topo, links, q, qd, mode, out, ws) if ok else BAD_DATA


@_entry(f"int64({_F1}, {_F1}, {_F1}, {_F1}, {_F1})")
def rnea_into(model, q, qd, qdd, data):
    """:func:`rnea` into ``data``'s ``τ``."""
    topo, links = _unpack(model)
    _, tau, ws, ok = _split(topo, data)
    return rnea(topo, links, q, qd, qdd, tau, ws) if ok else BAD_DATA


@_entry(f"int64({_F1}, {_F1}, {_F1}, {_F1}, {_F1}, {_F1})")
def passivity_torque_into(model, q, qd, qd_r, qdd_r, data):
    """:func:`passivity_torque` into ``data``'s ``τ``."""
    topo, links = _unpack(model)
    _, tau, ws, ok = _split(topo, data)
    return passivity_torque(topo, links, q, qd, qd_r, qdd_r, tau, ws) if ok else BAD_DATA


_F2, _F3 = "float64[:, ::1]", "float64[:, :, ::1]"


@_entry(f"int64({_F1}, {_F2}, {_F2}, {_F3}, {_F3}, {_F2}, {_F1})")
def terms_batch_into(model, q, qd, M, C, G, data):
    """:func:`terms` (``M | C | G``) of every row of ``q``, ``qd`` into ``M[b], C[b], G[b]``; ``data`` is the
    workspace. Returns the first non-zero status."""
    topo, links = _unpack(model)
    out, _, ws, ok = _split(topo, data)
    if not ok:
        return BAD_DATA
    nv = G.shape[1]
    for b in range(q.shape[0]):
        status = terms(topo, links, q[b], qd[b], WANT_M | WANT_C | WANT_G, out, ws)
        if status != OK:
            return status
        for i in range(nv):
            for j in range(nv):
                M[b, i, j] = out[i * nv + j]
                C[b, i, j] = out[nv * nv + i * nv + j]
            G[b, i] = out[2 * nv * nv + i]
    return OK


@_entry(f"int64({_F1}, {_F2}, {_F2}, {_F2}, {_F2}, {_F1})")
def rnea_batch_into(model, q, qd, qdd, tau, data):
    """:func:`rnea` of every row of ``q``, ``qd``, ``qdd`` into ``tau[b]``."""
    topo, links = _unpack(model)
    _, _, ws, ok = _split(topo, data)
    if not ok:
        return BAD_DATA
    for b in range(q.shape[0]):
        status = rnea(topo, links, q[b], qd[b], qdd[b], tau[b], ws)
        if status != OK:
            return status
    return OK


@_entry(f"int64({_F1}, {_F2}, {_F2}, {_F2}, {_F2}, {_F2}, {_F1})")
def passivity_torque_batch_into(model, q, qd, qd_r, qdd_r, tau, data):
    """:func:`passivity_torque` of every row into ``tau[b]``."""
    topo, links = _unpack(model)
    _, _, ws, ok = _split(topo, data)
    if not ok:
        return BAD_DATA
    for b in range(q.shape[0]):
        status = passivity_torque(topo, links, q[b], qd[b], qd_r[b], qdd_r[b], tau[b], ws)
        if status != OK:
            return status
    return OK
