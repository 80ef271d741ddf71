"""The recursive algorithms of rigid-body-tree dynamics over flat arrays: ``M``, ``C``, ``G`` by composite rigid
bodies, the passivity torque and inverse dynamics by Newton–Euler, poses and the space Jacobian.

Everything but :func:`rnea` is computed in the world (space) frame, so the recursions need no change of frame:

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

The arrays are those of :mod:`m2r_gym.dynamics.layout`; the kernels here take ``(topo, links)`` views and a
workspace, and :mod:`m2r_gym.dynamics.kernels` calls them on whole buffers from Python.
"""

from __future__ import annotations

import numpy as np

from m2r_gym.dynamics.jit import carve, jit, jit_inline
from m2r_gym.dynamics.layout import (
    ARMATURE,
    BAD_DATA,
    BAD_SHAPE,
    GRAVITY,
    JOINT,
    MASS,
    NOT_FINITE,
    OK,
    WANT_C,
    WANT_G,
    WANT_M,
    all_finite,
    check_q,
    check_state,
    workspace_size,
)
from m2r_gym.dynamics.spatial import (
    ZERO6,
    ad,
    add6,
    axpy,
    child_pose,
    coriolis_factor,
    cross,
    dot6,
    factor_mul,
    factor_tmul,
    get6,
    get12,
    get13,
    inertia_mul,
    pose4,
    poses,
    root_pose,
    root_screw,
    screw,
    store,
    to_child,
    to_parent,
    world_inertia,
)


@jit
def link_poses(topo, links, q, T):
    """World pose of every (joint-aligned) link frame, ``T_i = T_λ(i) · C_i · Z(q_i)``, into ``T`` (``nl × 4 × 4``)."""
    P = np.empty((topo.shape[1], 12))
    poses(topo, links, q, P)
    for i in range(topo.shape[1]):
        pose4(get12(P, i), T[i])


@jit_inline
def terms_inline(topo, links, q, qd, mode, out, ws):
    """:func:`terms`, inlined into each entry point."""
    status = check_state(topo, q, qd, qd) if (mode & WANT_C) != 0 else check_q(topo, q)
    if status != OK:
        return status
    nl = topo.shape[1]
    nv = topo[2, nl - 1]
    if out.shape[0] != 2 * nv * nv + nv or ws.shape[0] < workspace_size(nl, nv):
        return BAD_DATA
    M, o = carve(out, 0, nv, nv)
    C, o = carve(out, o, nv, nv)
    fill_terms(topo, links, q, qd, mode, M, C, out[o:], ws)
    return OK


@jit
def terms(topo, links, q, qd, mode, out, ws):
    """Fill ``out = M | C | G`` (flat) as asked by ``mode`` (bit flags); returns a :func:`check_state` code
    (``qd`` is read, and checked, only for ``C``).

    ``ws`` is a flat scratch buffer of :func:`workspace_size`; nothing is allocated here.
    """
    return terms_inline(topo, links, q, qd, mode, out, ws)


@jit
def fill_terms(topo, links, q, qd, mode, M, C, G, ws):
    """:func:`terms` into ``M``, ``C`` (``nv × nv``) and ``G`` (``nv``), inputs checked.

    Each term costs only what it needs: ``G`` alone takes poses, screws and the links' ``(m, h)``; ``M``
    adds the rotational inertias; ``C`` the twists, ``Ṡ`` and the Coriolis factors. An entry point that
    passes a constant ``mode`` gets a kernel compiled for that value alone (numba specialises a call on a
    literal argument), without the branches of the other terms: 15-25 % faster than the generic one.
    Inlining it into the entry points instead would gain another 10-25 % but multiply the compile time by
    three (two minutes).
    """
    nl, nv = topo.shape[1], G.shape[0]
    parent, start, end = topo[0], topo[1], topo[2]
    floating = end[0] == 6
    want_m, want_c, want_g = (mode & WANT_M) != 0, (mode & WANT_C) != 0, (mode & WANT_G) != 0
    full = want_m or want_c  # rotational inertias needed
    P, o = carve(ws, 0, nl, 12)
    S, o = carve(ws, o, nv, 6)
    Sd, o = carve(ws, o, nv, 6)
    V, o = carve(ws, o, nl, 6)
    IC, o = carve(ws, o, nl, 13)
    BC, o = carve(ws, o, nl, 12)

    # forward pass: poses, world screws and their rates, twists, world inertias, Coriolis factors
    for i in range(nl):
        v = ZERO6
        if i == 0:
            T = root_pose(links, q, floating)
            if floating:
                for c in range(6):
                    s = root_screw(T, c)
                    store(S, c, s)
                    v = axpy(v, s, qd[c])
                for c in range(6):  # the ṗ columns are fixed in the world, the ω_b columns turn with the root
                    store(Sd, c, ad(v, get6(S, c)) if c >= 3 else ZERO6)
        else:
            a = start[i]
            T = child_pose(P, parent[i], links, i, q[a + (1 if floating else 0)])
            s = screw(T, links, i)
            store(S, a, s)
            if want_c:
                v = axpy(get6(V, parent[i]), s, qd[a])
                store(Sd, a, ad(v, s))
        store(P, i, T)
        if want_c:
            store(V, i, v)
        if i > 0 or floating:  # a fixed root has no columns: its inertia is never used
            Ii = world_inertia(T, links, i, full)
            store(IC, i, Ii)
            if want_c:
                store(BC, i, coriolis_factor(Ii, v))

    # backward pass, children before parents: link i's composite inertia and Coriolis factor are complete
    # when it is reached; its columns' entries of M, C, G then, and its composites added to its parent's
    if want_m:
        M[:, :] = 0.0
    if want_c:
        C[:, :] = 0.0
    gx, gy, gz = links[0, GRAVITY], links[0, GRAVITY + 1], links[0, GRAVITY + 2]
    n = 13 if full else 4  # only m, h for G alone
    for i in range(nl - 1, -1 if floating else 0, -1):
        Ii, Bi = get13(IC, i), get12(BC, i)
        for a in range(start[i], end[i]):
            s = get6(S, a)
            if want_g:  # S_aᵀ I^C_i (0, −g), with I (0, −g) = (−h × g, −m g)
                h0, h1, h2 = cross(Ii[1], Ii[2], Ii[3], gx, gy, gz)
                G[a] = -(s[0] * h0 + s[1] * h1 + s[2] * h2) - Ii[0] * (s[3] * gx + s[4] * gy + s[5] * gz)
            if not full:
                continue
            F = inertia_mul(Ii, s)  # F = I^C_i S_a
            H, t0, t1, t2 = ZERO6, 0.0, 0.0, 0.0
            if want_c:  # H = I^C_i Ṡ_a + B^C_i S_a, (t, 0) = B^C_iᵀ S_a
                H = add6(inertia_mul(Ii, get6(Sd, a)), factor_mul(Bi, s))
                t0, t1, t2 = factor_tmul(Bi, s)
            j = i
            while j >= 0:
                for b in range(start[j], end[j]):
                    sb = get6(S, b)
                    if want_m and (j != i or b <= a):
                        M[a, b] = M[b, a] = dot6(F, sb)
                    if want_c:
                        C[a, b] = dot6(F, get6(Sd, b)) + t0 * sb[0] + t1 * sb[1] + t2 * sb[2]
                        if j != i:
                            C[b, a] = dot6(sb, H)
                j = parent[j]
            if want_m:
                M[a, a] += links[i, ARMATURE + a - start[i]]
        p = parent[i]
        if p > 0 or (p == 0 and floating):
            for r in range(n):
                IC[p, r] += IC[i, r]
            if want_c:
                for r in range(12):
                    BC[p, r] += BC[i, r]


@jit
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
    if not all_finite(qdd_r):
        return NOT_FINITE
    nl = topo.shape[1]
    nv = qd.shape[0]
    if tau.shape[0] != nv or ws.shape[0] < workspace_size(nl, nv):
        return BAD_DATA
    parent, start, end = topo[0], topo[1], topo[2]
    floating = end[0] == 6
    P, o = carve(ws, 0, nl, 12)
    V, o = carve(ws, o, nl, 6)
    W, o = carve(ws, o, nl, 6)
    A, o = carve(ws, o, nl, 6)
    F, o = carve(ws, o, nl, 6)
    S, o = carve(ws, o, nv, 6)

    # forward pass, link by link in locals, each result stored once
    for i in range(nl):
        if i == 0:
            T = root_pose(links, q, floating)
            v, w = ZERO6, ZERO6
            acc = (0.0, 0.0, 0.0, -links[0, GRAVITY], -links[0, GRAVITY + 1], -links[0, GRAVITY + 2])  # −g: upward
            if floating:
                for c in range(6):
                    s = root_screw(T, c)
                    store(S, c, s)
                    v, w, acc = axpy(v, s, qd[c]), axpy(w, s, qd_r[c]), axpy(acc, s, qdd_r[c])
                for c in range(3, 6):  # the ṗ columns are fixed in the world; the ω_b columns turn with the root
                    acc = axpy(acc, ad(v, get6(S, c)), qd_r[c])
        else:
            a, p = start[i], parent[i]
            T = child_pose(P, p, links, i, q[a + (1 if floating else 0)])
            s = screw(T, links, i)
            store(S, a, s)
            v, w = axpy(get6(V, p), s, qd[a]), axpy(get6(W, p), s, qd_r[a])
            acc = axpy(axpy(get6(A, p), ad(v, s), qd_r[a]), s, qdd_r[a])
        store(P, i, T)
        store(V, i, v)
        store(W, i, w)
        store(A, i, acc)
        if i > 0 or floating:
            Ii = world_inertia(T, links, i, True)
            store(F, i, add6(inertia_mul(Ii, acc), factor_mul(coriolis_factor(Ii, v), w)))
        else:  # a fixed root has no columns: it only collects its children's wrenches
            store(F, 0, ZERO6)
    for i in range(nl - 1, 0, -1):
        a = start[i]
        tau[a] = dot6(get6(S, a), get6(F, i)) + links[i, ARMATURE] * qdd_r[a]
        for r in range(6):
            F[parent[i], r] += F[i, r]
    for c in range(end[0]):
        tau[c] = dot6(get6(S, c), get6(F, 0)) + links[0, ARMATURE + c] * qdd_r[c]
    return OK


@jit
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
    V, o = carve(ws, 0, nl, 6)
    Vd, o = carve(ws, o, nl, 6)
    F, o = carve(ws, o, nl, 6)
    Z, o = carve(ws, o, nl, 3)  # sin wθ, cos wθ, uθ of each joint
    L = root_pose(links, q, floating)  # root pose in the world (R row-major, p)
    gx, gy, gz = links[0, GRAVITY], links[0, GRAVITY + 1], links[0, GRAVITY + 2]
    # root twist and acceleration in the root frame: ω_b, Rᵀ ṗ, and gravity as an upward acceleration
    for r in range(3):
        g_r = -(L[r] * gx + L[3 + r] * gy + L[6 + r] * gz)
        if floating:
            V[0, r] = qd[3 + r]
            V[0, 3 + r] = L[r] * qd[0] + L[3 + r] * qd[1] + L[6 + r] * qd[2]
            Vd[0, r] = qdd[3 + r]
            Vd[0, 3 + r] = L[r] * qdd[0] + L[3 + r] * qdd[1] + L[6 + r] * qdd[2] + g_r
        else:
            V[0, r] = V[0, 3 + r] = Vd[0, r] = 0.0
            Vd[0, 3 + r] = g_r
    if floating:
        c0, c1, c2 = cross(V[0, 0], V[0, 1], V[0, 2], V[0, 3], V[0, 4], V[0, 5])
        Vd[0, 3] -= c0
        Vd[0, 4] -= c1
        Vd[0, 5] -= c2
    inertia = links[:, MASS:]  # (m, h, J) of each link in its frame
    # link by link in locals (v, e), stored once
    for i in range(nl):
        if i == 0:
            v, e = get6(V, 0), get6(Vd, 0)
        else:
            a = start[i]
            theta = q[a + (1 if floating else 0)]
            w, u = links[i, JOINT], links[i, JOINT + 1]
            s, c, d = np.sin(w * theta), np.cos(w * theta), u * theta
            v0, v1, v2, v3, v4, v5 = to_child(links, i, s, c, d, get6(V, parent[i]))
            e0, e1, e2, e3, e4, e5 = to_child(links, i, s, c, d, get6(Vd, parent[i]))
            wd, ud = w * qd[a], u * qd[a]
            v = (v0, v1, v2 + wd, v3, v4, v5 + ud)
            # V̇ = X V̇_λ + [ad_V] S q̇ + S q̈, with [ad_V] S q̇ = (ω × w ẑ, ω × u ẑ + v × w ẑ) q̇
            e = (e0 + v1 * wd, e1 - v0 * wd, e2 + w * qdd[a], e3 + v1 * ud + v4 * wd, e4 - v0 * ud - v3 * wd,
                 e5 + u * qdd[a])  # fmt: skip
            store(Z, i, (s, c, d))
            store(V, i, v)
            store(Vd, i, e)
        Ii = get13(inertia, i)
        f = inertia_mul(Ii, e)
        p = inertia_mul(Ii, v)  # − [ad_V]ᵀ (𝒢 V) = (ω × p_ω + v × p_v, ω × p_v)
        a0, a1, a2 = cross(v[0], v[1], v[2], p[0], p[1], p[2])
        b0, b1, b2 = cross(v[3], v[4], v[5], p[3], p[4], p[5])
        c0, c1, c2 = cross(v[0], v[1], v[2], p[3], p[4], p[5])
        store(F, i, (f[0] + a0 + b0, f[1] + a1 + b1, f[2] + a2 + b2, f[3] + c0, f[4] + c1, f[5] + c2))
    for i in range(nl - 1, 0, -1):
        a = start[i]
        tau[a] = links[i, JOINT] * F[i, 2] + links[i, JOINT + 1] * F[i, 5] + links[i, ARMATURE] * qdd[a]
        to_parent(links, i, (Z[i, 0], Z[i, 1], Z[i, 2]), get6(F, i), F, parent[i])
    if floating:  # ṗ columns see R F_v, ω_b columns see F_ω
        for r in range(3):
            tau[r] = L[3 * r] * F[0, 3] + L[3 * r + 1] * F[0, 4] + L[3 * r + 2] * F[0, 5]
            tau[3 + r] = F[0, r]
    return OK


@jit
def space_jacobian(topo, links, q, link, J, T_link):
    """Columns ``S_a`` of every DOF on the path from ``link`` to the root (zeros elsewhere) into ``J`` (6×nv).

    Also writes the link's world pose into ``T_link``; returns a :func:`check_state` code.
    """
    status = check_q(topo, q)
    if status != OK:
        return status
    parent, start, end = topo[0], topo[1], topo[2]
    P = np.empty((topo.shape[1], 12))
    poses(topo, links, q, P)
    J[:, :] = 0.0
    j = link
    while j >= 0:
        for c in range(start[j], end[j]):
            s = root_screw(get12(P, 0), c) if j == 0 else screw(get12(P, j), links, j)
            for r in range(6):
                J[r, c] = s[r]
        j = parent[j]
    pose4(get12(P, link), T_link)
    return OK
