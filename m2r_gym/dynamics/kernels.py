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

The ``*_into`` entry points take ``model``, the state vectors they read and ``data``, and are compiled for
exactly their argument types; each term has its own (``mass_matrix_into``, ``coriolis_matrix_into``,
``gravity_into``), compiled without the others' work. Each array argument costs about 40 ns to pass from
Python, a tenth of a call.

Every kernel compiles at its first use, not at import, and then loads from numba's disk cache; the first
compile in a process prints one line to stderr (docs/install.md: about half a minute for the first Track-v0
step after an install).
"""

from __future__ import annotations

import sys

import numpy as np
from numba import carray, njit, prange, types
from numba.core import event
from numba.core.compiler_lock import global_compiler_lock
from numba.extending import intrinsic

# error_model="numpy": no Python-style zero-division checks in the inner loops (inputs are checked first);
# fastmath "contract" only fuses a·b + c into FMAs (one rounding instead of two; 15 % off an RNEA), nothing
# that assumes finite values or reorders sums
_FLAGS = {"cache": True, "error_model": "numpy", "fastmath": {"contract"}}
_jit = njit(**_FLAGS)
_jit_inline = njit(**_FLAGS, inline="always")

# Compiling is lazy (every kernel at its first use, then loaded from numba's disk cache); numba fires its
# "numba:compile" event only when it has to compile, not when it loads from the cache.
COMPILE_SECONDS = 30  #: the first Track-v0 step with an empty cache, measured (docs/install.md)


class _CompileNotice(event.Listener):
    """One line on stderr when numba first compiles one of the package's kernels in this process."""

    def __init__(self) -> None:
        self.printed = False

    def on_start(self, ev: event.Event) -> None:
        module = ev.data["dispatcher"].py_func.__module__ or ""  # None for a function made by exec()
        if not self.printed and module.startswith("m2r_gym."):
            self.printed = True
            print(f"m2r_gym: compiling the dynamics kernels, once after an install: about {COMPILE_SECONDS} s",
                  file=sys.stderr, flush=True)  # fmt: skip

    def on_end(self, ev: event.Event) -> None:
        pass


event.register("numba:compile", _CompileNotice())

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


@intrinsic
def _pointer_to(typingctx, x, o):
    """Pointer to entry ``o`` of the C-contiguous 1-D array ``x``."""
    if not (isinstance(x, types.Array) and x.ndim == 1 and x.layout == "C" and isinstance(o, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        return builder.gep(context.make_array(signature.args[0])(context, builder, value=args[0]).data, [args[1]])

    return types.CPointer(x.dtype)(x, o), codegen


@_jit_inline
def _view(x, o, shape):
    """The entries of the flat array ``x`` from offset ``o`` as a C-contiguous array of ``shape`` (the caller
    checks that ``x`` is long enough).

    ``carray`` on a pointer into ``x``: a view that the compiler knows is C-contiguous (``as_strided`` gives an
    any-layout view: every index then multiplies by a stride) and that carries no reference count (a view
    of an array from Python does: two calls each), at no runtime cost (``reshape`` calls a runtime helper,
    ≈ 30 ns). It lives as long as ``x``: within the kernel call. Together these halved the kernels' time.
    """
    return carray(_pointer_to(x, o), shape)


@_jit_inline
def _carve(x, o, rows, cols):
    """``rows × cols`` entries of ``x`` from offset ``o`` as a 2-D :func:`_view`, and the offset after them."""
    return _view(x, o, (rows, cols)), o + rows * cols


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


# ---------------------------------------------------------------- small values as tuples
# The kernels keep a link's values in local tuples and store each result into the workspace once: a store
# into the workspace would force the compiler to reload everything read before it (it cannot tell the
# arrays apart). They index the 2-D arrays by (row, column) rather than taking row views (``P[i]``): a
# view of an array that came from Python (``terms``, ``passivity_torque`` called by the control laws)
# costs a reference count increment and decrement, two calls.

_ZERO6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@_jit_inline
def _store(X, i, t):
    """Row ``i`` of the 2-D array ``X`` from the tuple ``t`` (its first ``len(t)`` entries)."""
    for k in range(len(t)):
        X[i, k] = t[k]


@_jit_inline
def _get6(X, i):
    """Entries ``0..5`` of row ``i`` of ``X``, as a tuple."""
    return X[i, 0], X[i, 1], X[i, 2], X[i, 3], X[i, 4], X[i, 5]


@_jit_inline
def _get12(X, i):
    """Entries ``0..11`` of row ``i`` of ``X``, as a tuple (a pose or a Coriolis factor)."""
    return (X[i, 0], X[i, 1], X[i, 2], X[i, 3], X[i, 4], X[i, 5], X[i, 6], X[i, 7], X[i, 8], X[i, 9], X[i, 10],
            X[i, 11])  # fmt: skip


@_jit_inline
def _get13(X, i):
    """Entries ``0..12`` of row ``i`` of ``X``, as a tuple (a spatial inertia ``(m, h, J)``)."""
    return (X[i, 0], X[i, 1], X[i, 2], X[i, 3], X[i, 4], X[i, 5], X[i, 6], X[i, 7], X[i, 8], X[i, 9], X[i, 10],
            X[i, 11], X[i, 12])  # fmt: skip


@_jit_inline
def _axpy(y, x, a):
    """``y + a x`` of 6-vectors, as a tuple."""
    return (y[0] + x[0] * a, y[1] + x[1] * a, y[2] + x[2] * a, y[3] + x[3] * a, y[4] + x[4] * a, y[5] + x[5] * a)


@_jit_inline
def _add6(x, y):
    return x[0] + y[0], x[1] + y[1], x[2] + y[2], x[3] + y[3], x[4] + y[4], x[5] + y[5]


@_jit_inline
def _dot6(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


# ---------------------------------------------------------------- poses and screws
# A pose is 12 numbers: R row-major (9), then p (3). ``links, i`` is link i's row of the model.


@_jit_inline
def _root_pose(links, q, floating):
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


@_jit_inline
def _pose_row(P, p, links, i, r, s, c, d):
    """Row ``r`` of ``P_p · C_i · Z(θ)`` as ``(x_r, y_r, z_r, p_r)`` (``P_p``: row ``p`` of ``P``): columns 0 and 1
    of ``P_p · C_i`` turn by ``wθ`` (``s, c = sin wθ, cos wθ``), the origin slides ``d = uθ`` along z."""
    b0, b1, b2 = P[p, 3 * r], P[p, 3 * r + 1], P[p, 3 * r + 2]
    a0 = b0 * links[i, ROT] + b1 * links[i, ROT + 3] + b2 * links[i, ROT + 6]
    a1 = b0 * links[i, ROT + 1] + b1 * links[i, ROT + 4] + b2 * links[i, ROT + 7]
    a2 = b0 * links[i, ROT + 2] + b1 * links[i, ROT + 5] + b2 * links[i, ROT + 8]
    a3 = b0 * links[i, POS] + b1 * links[i, POS + 1] + b2 * links[i, POS + 2] + P[p, 9 + r]
    return a0 * c + a1 * s, a1 * c - a0 * s, a2, a3 + a2 * d


@_jit_inline
def _child_pose(P, p, links, i, theta):
    """World pose ``T_i = T_p · C_i · Z(θ)`` of link ``i`` from its parent's pose, row ``p`` of ``P``."""
    s, c, d = np.sin(links[i, JOINT] * theta), np.cos(links[i, JOINT] * theta), links[i, JOINT + 1] * theta
    x0, y0, z0, p0 = _pose_row(P, p, links, i, 0, s, c, d)
    x1, y1, z1, p1 = _pose_row(P, p, links, i, 1, s, c, d)
    x2, y2, z2, p2 = _pose_row(P, p, links, i, 2, s, c, d)
    return x0, y0, z0, x1, y1, z1, x2, y2, z2, p0, p1, p2


@_jit_inline
def _poses(topo, links, q, P):
    """World pose of every (joint-aligned) link frame into the rows of ``P`` (``nl × 12``)."""
    floating = topo[2, 0] == 6
    _store(P, 0, _root_pose(links, q, floating))
    for i in range(1, topo.shape[1]):
        _store(P, i, _child_pose(P, topo[0, i], links, i, q[topo[1, i] + (1 if floating else 0)]))


@_jit_inline
def _pose4(p, T):
    """The pose ``p`` (12 numbers) as the 4×4 matrix ``T``."""
    for r in range(3):
        for k in range(3):
            T[r, k] = p[3 * r + k]
        T[r, 3] = p[9 + r]
    T[3, 0] = T[3, 1] = T[3, 2] = 0.0
    T[3, 3] = 1.0


@_jit
def link_poses(topo, links, q, T):
    """World pose of every (joint-aligned) link frame, ``T_i = T_λ(i) · C_i · Z(q_i)``, into ``T`` (``nl × 4 × 4``)."""
    P = np.empty((topo.shape[1], 12))
    _poses(topo, links, q, P)
    for i in range(topo.shape[1]):
        _pose4(_get12(P, i), T[i])


@_jit_inline
def _screw(T, links, i):
    """World screw of link ``i``'s joint at pose ``T``: ``Ad_T (0, 0, w, 0, 0, u) = (w z, u z + p × w z)``, ``z`` =
    T's z axis."""
    w, u = links[i, JOINT], links[i, JOINT + 1]
    s0, s1, s2 = w * T[2], w * T[5], w * T[8]
    c0, c1, c2 = _cross(T[9], T[10], T[11], s0, s1, s2)
    return s0, s1, s2, u * T[2] + c0, u * T[5] + c1, u * T[8] + c2


@_jit_inline
def _root_screw(T, c):
    """World screw of the free joint's column ``c`` (root pose ``T``): ``ṗ`` along the world axes (``c < 3``),
    then ``ω`` about the root's body axes through its origin, ``(R e_k, p × R e_k)``."""
    if c < 3:
        return 0.0, 0.0, 0.0, 1.0 if c == 0 else 0.0, 1.0 if c == 1 else 0.0, 1.0 if c == 2 else 0.0
    k = c - 3
    x0, x1, x2 = _cross(T[9], T[10], T[11], T[k], T[3 + k], T[6 + k])
    return T[k], T[3 + k], T[6 + k], x0, x1, x2


@_jit_inline
def _ad(V, x):
    """``[ad_V] x = (ω × x_ω, v × x_ω + ω × x_v)``."""
    a0, a1, a2 = _cross(V[0], V[1], V[2], x[0], x[1], x[2])
    b0, b1, b2 = _cross(V[3], V[4], V[5], x[0], x[1], x[2])
    c0, c1, c2 = _cross(V[0], V[1], V[2], x[3], x[4], x[5])
    return a0, a1, a2, b0 + c0, b1 + c1, b2 + c2


# ---------------------------------------------------------------- inertias and Coriolis factors


@_jit_inline
def _inertia(Ii, x):
    """``I x = (J ω + h × v, m v − h × ω)`` with ``Ii = (m, h, J row-major)``, as a tuple."""
    m, w0, w1, w2, v0, v1, v2 = Ii[0], x[0], x[1], x[2], x[3], x[4], x[5]
    a0, a1, a2 = _cross(Ii[1], Ii[2], Ii[3], v0, v1, v2)
    b0, b1, b2 = _cross(Ii[1], Ii[2], Ii[3], w0, w1, w2)
    return (Ii[4] * w0 + Ii[5] * w1 + Ii[6] * w2 + a0, Ii[7] * w0 + Ii[8] * w1 + Ii[9] * w2 + a1,
            Ii[10] * w0 + Ii[11] * w1 + Ii[12] * w2 + a2, m * v0 - b0, m * v1 - b1, m * v2 - b2)  # fmt: skip


@_jit_inline
def _rj_row(T, r, links, i):
    """Row ``r`` of ``R J`` (``R`` of the pose ``T``, ``J`` link ``i``'s rotational inertia)."""
    j, t0, t1, t2 = MASS + 4, T[3 * r], T[3 * r + 1], T[3 * r + 2]
    return (t0 * links[i, j] + t1 * links[i, j + 3] + t2 * links[i, j + 6],
            t0 * links[i, j + 1] + t1 * links[i, j + 4] + t2 * links[i, j + 7],
            t0 * links[i, j + 2] + t1 * links[i, j + 5] + t2 * links[i, j + 8])  # fmt: skip


@_jit_inline
def _world_inertia(T, links, i, full):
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


@_jit_inline
def _coriolis_factor(Ii, V):
    """The two non-zero blocks of ``B = ½ (−[ad_V]ᵀ I − I [ad_V] + (I V)×̄)`` as ``(B_ωω (9), u (3))``.

    With ``I = [[J, [h]], [−[h], m]]`` (``J`` symmetric) the right column of blocks vanishes and
    ``B = [[½(X + Xᵀ − h vᵀ − v hᵀ) + (v·h) 1 − ½[J ω + h × v], 0], [−[m v + ω × h], 0]]``, ``X = [ω] J``.
    """
    w0, w1, w2, v0, v1, v2 = V[0], V[1], V[2], V[3], V[4], V[5]
    m, h0, h1, h2 = Ii[0], Ii[1], Ii[2], Ii[3]
    j00, j01, j02, j11, j12, j22 = Ii[4], Ii[5], Ii[6], Ii[8], Ii[9], Ii[12]
    x0, x1, x2 = _cross(h0, h1, h2, v0, v1, v2)
    f0 = j00 * w0 + j01 * w1 + j02 * w2 + x0  # f_ω = J ω + h × v
    f1 = j01 * w0 + j11 * w1 + j12 * w2 + x1
    f2 = j02 * w0 + j12 * w1 + j22 * w2 + x2
    vh = v0 * h0 + v1 * h1 + v2 * h2
    s01 = 0.5 * ((w1 * j12 - w2 * j11) + (w2 * j00 - w0 * j02) - h0 * v1 - v0 * h1)  # ½(X + Xᵀ − h vᵀ − v hᵀ)
    s02 = 0.5 * ((w1 * j22 - w2 * j12) + (w0 * j01 - w1 * j00) - h0 * v2 - v0 * h2)
    s12 = 0.5 * ((w2 * j02 - w0 * j22) + (w0 * j11 - w1 * j01) - h1 * v2 - v1 * h2)
    c0, c1, c2 = _cross(w0, w1, w2, h0, h1, h2)
    return (w1 * j02 - w2 * j01 - h0 * v0 + vh, s01 + 0.5 * f2, s02 - 0.5 * f1,
            s01 - 0.5 * f2, w2 * j01 - w0 * j12 - h1 * v1 + vh, s12 + 0.5 * f0,
            s02 + 0.5 * f1, s12 - 0.5 * f0, w0 * j12 - w1 * j02 - h2 * v2 + vh,
            m * v0 + c0, m * v1 + c1, m * v2 + c2)  # fmt: skip


@_jit_inline
def _factor_mul(B, x):
    """``B x = (B_ωω x_ω, −u × x_ω)``."""
    c0, c1, c2 = _cross(B[9], B[10], B[11], x[0], x[1], x[2])
    return (B[0] * x[0] + B[1] * x[1] + B[2] * x[2], B[3] * x[0] + B[4] * x[1] + B[5] * x[2],
            B[6] * x[0] + B[7] * x[1] + B[8] * x[2], -c0, -c1, -c2)  # fmt: skip


@_jit_inline
def _factor_tmul(B, x):
    """The ω part of ``Bᵀ x = (B_ωωᵀ x_ω + u × x_v, 0)``."""
    c0, c1, c2 = _cross(B[9], B[10], B[11], x[3], x[4], x[5])
    return (B[0] * x[0] + B[3] * x[1] + B[6] * x[2] + c0, B[1] * x[0] + B[4] * x[1] + B[7] * x[2] + c1,
            B[2] * x[0] + B[5] * x[1] + B[8] * x[2] + c2)  # fmt: skip


# ---------------------------------------------------------------- M, C, G


@_jit
def workspace_size(nl, nv):
    """Length of the flat workspace the kernels need for ``nl`` links and ``nv`` columns (``terms`` needs most)."""
    return nl * 43 + nv * 12


@_jit_inline
def _terms_flat(topo, links, q, qd, mode, out, ws):
    """:func:`terms`, inlined into each entry point."""
    status = check_state(topo, q, qd, qd) if (mode & WANT_C) != 0 else check_q(topo, q)
    if status != OK:
        return status
    nl = topo.shape[1]
    nv = topo[2, nl - 1]
    if out.shape[0] != 2 * nv * nv + nv or ws.shape[0] < workspace_size(nl, nv):
        return BAD_DATA
    M, o = _carve(out, 0, nv, nv)
    C, o = _carve(out, o, nv, nv)
    _terms(topo, links, q, qd, mode, M, C, out[o:], ws)
    return OK


@_jit
def terms(topo, links, q, qd, mode, out, ws):
    """Fill ``out = M | C | G`` (flat) as asked by ``mode`` (bit flags); returns a :func:`check_state` code
    (``qd`` is read, and checked, only for ``C``).

    ``ws`` is a flat scratch buffer of :func:`workspace_size`; nothing is allocated here.
    """
    return _terms_flat(topo, links, q, qd, mode, out, ws)


@_jit
def _terms(topo, links, q, qd, mode, M, C, G, ws):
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
    P, o = _carve(ws, 0, nl, 12)
    S, o = _carve(ws, o, nv, 6)
    Sd, o = _carve(ws, o, nv, 6)
    V, o = _carve(ws, o, nl, 6)
    IC, o = _carve(ws, o, nl, 13)
    BC, o = _carve(ws, o, nl, 12)

    # forward pass: poses, world screws and their rates, twists, world inertias, Coriolis factors
    for i in range(nl):
        v = _ZERO6
        if i == 0:
            T = _root_pose(links, q, floating)
            if floating:
                for c in range(6):
                    s = _root_screw(T, c)
                    _store(S, c, s)
                    v = _axpy(v, s, qd[c])
                for c in range(6):  # the ṗ columns are fixed in the world, the ω_b columns turn with the root
                    _store(Sd, c, _ad(v, _get6(S, c)) if c >= 3 else _ZERO6)
        else:
            a = start[i]
            T = _child_pose(P, parent[i], links, i, q[a + (1 if floating else 0)])
            s = _screw(T, links, i)
            _store(S, a, s)
            if want_c:
                v = _axpy(_get6(V, parent[i]), s, qd[a])
                _store(Sd, a, _ad(v, s))
        _store(P, i, T)
        if want_c:
            _store(V, i, v)
        if i > 0 or floating:  # a fixed root has no columns: its inertia is never used
            Ii = _world_inertia(T, links, i, full)
            _store(IC, i, Ii)
            if want_c:
                _store(BC, i, _coriolis_factor(Ii, v))

    # backward pass, children before parents: link i's composite inertia and Coriolis factor are complete
    # when it is reached; its columns' entries of M, C, G then, and its composites added to its parent's
    if want_m:
        M[:, :] = 0.0
    if want_c:
        C[:, :] = 0.0
    gx, gy, gz = links[0, GRAVITY], links[0, GRAVITY + 1], links[0, GRAVITY + 2]
    n = 13 if full else 4  # only m, h for G alone
    for i in range(nl - 1, -1 if floating else 0, -1):
        Ii, Bi = _get13(IC, i), _get12(BC, i)
        for a in range(start[i], end[i]):
            s = _get6(S, a)
            if want_g:  # S_aᵀ I^C_i (0, −g), with I (0, −g) = (−h × g, −m g)
                h0, h1, h2 = _cross(Ii[1], Ii[2], Ii[3], gx, gy, gz)
                G[a] = -(s[0] * h0 + s[1] * h1 + s[2] * h2) - Ii[0] * (s[3] * gx + s[4] * gy + s[5] * gz)
            if not full:
                continue
            F = _inertia(Ii, s)  # F = I^C_i S_a
            H, t0, t1, t2 = _ZERO6, 0.0, 0.0, 0.0
            if want_c:  # H = I^C_i Ṡ_a + B^C_i S_a, (t, 0) = B^C_iᵀ S_a
                H = _add6(_inertia(Ii, _get6(Sd, a)), _factor_mul(Bi, s))
                t0, t1, t2 = _factor_tmul(Bi, s)
            j = i
            while j >= 0:
                for b in range(start[j], end[j]):
                    sb = _get6(S, b)
                    if want_m and (j != i or b <= a):
                        M[a, b] = M[b, a] = _dot6(F, sb)
                    if want_c:
                        C[a, b] = _dot6(F, _get6(Sd, b)) + t0 * sb[0] + t1 * sb[1] + t2 * sb[2]
                        if j != i:
                            C[b, a] = _dot6(sb, H)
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
    P, o = _carve(ws, 0, nl, 12)
    V, o = _carve(ws, o, nl, 6)
    W, o = _carve(ws, o, nl, 6)
    A, o = _carve(ws, o, nl, 6)
    F, o = _carve(ws, o, nl, 6)
    S, o = _carve(ws, o, nv, 6)

    # forward pass, link by link in locals, each result stored once
    for i in range(nl):
        if i == 0:
            T = _root_pose(links, q, floating)
            v, w = _ZERO6, _ZERO6
            acc = (0.0, 0.0, 0.0, -links[0, GRAVITY], -links[0, GRAVITY + 1], -links[0, GRAVITY + 2])  # −g: upward
            if floating:
                for c in range(6):
                    s = _root_screw(T, c)
                    _store(S, c, s)
                    v, w, acc = _axpy(v, s, qd[c]), _axpy(w, s, qd_r[c]), _axpy(acc, s, qdd_r[c])
                for c in range(3, 6):  # the ṗ columns are fixed in the world; the ω_b columns turn with the root
                    acc = _axpy(acc, _ad(v, _get6(S, c)), qd_r[c])
        else:
            a, p = start[i], parent[i]
            T = _child_pose(P, p, links, i, q[a + (1 if floating else 0)])
            s = _screw(T, links, i)
            _store(S, a, s)
            v, w = _axpy(_get6(V, p), s, qd[a]), _axpy(_get6(W, p), s, qd_r[a])
            acc = _axpy(_axpy(_get6(A, p), _ad(v, s), qd_r[a]), s, qdd_r[a])
        _store(P, i, T)
        _store(V, i, v)
        _store(W, i, w)
        _store(A, i, acc)
        if i > 0 or floating:
            Ii = _world_inertia(T, links, i, True)
            _store(F, i, _add6(_inertia(Ii, acc), _factor_mul(_coriolis_factor(Ii, v), w)))
        else:  # a fixed root has no columns: it only collects its children's wrenches
            _store(F, 0, _ZERO6)
    for i in range(nl - 1, 0, -1):
        a = start[i]
        tau[a] = _dot6(_get6(S, a), _get6(F, i)) + links[i, ARMATURE] * qdd_r[a]
        for r in range(6):
            F[parent[i], r] += F[i, r]
    for c in range(end[0]):
        tau[c] = _dot6(_get6(S, c), _get6(F, 0)) + links[0, ARMATURE + c] * qdd_r[c]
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
    L = _root_pose(links, q, floating)  # root pose in the world (R row-major, p)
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
        c0, c1, c2 = _cross(V[0, 0], V[0, 1], V[0, 2], V[0, 3], V[0, 4], V[0, 5])
        Vd[0, 3] -= c0
        Vd[0, 4] -= c1
        Vd[0, 5] -= c2
    inertia = links[:, MASS:]  # (m, h, J) of each link in its frame
    # link by link in locals (v, e), stored once
    for i in range(nl):
        if i == 0:
            v, e = _get6(V, 0), _get6(Vd, 0)
        else:
            a = start[i]
            theta = q[a + (1 if floating else 0)]
            w, u = links[i, JOINT], links[i, JOINT + 1]
            s, c, d = np.sin(w * theta), np.cos(w * theta), u * theta
            v0, v1, v2, v3, v4, v5 = _to_child(links, i, s, c, d, _get6(V, parent[i]))
            e0, e1, e2, e3, e4, e5 = _to_child(links, i, s, c, d, _get6(Vd, parent[i]))
            wd, ud = w * qd[a], u * qd[a]
            v = (v0, v1, v2 + wd, v3, v4, v5 + ud)
            # V̇ = X V̇_λ + [ad_V] S q̇ + S q̈, with [ad_V] S q̇ = (ω × w ẑ, ω × u ẑ + v × w ẑ) q̇
            e = (e0 + v1 * wd, e1 - v0 * wd, e2 + w * qdd[a], e3 + v1 * ud + v4 * wd, e4 - v0 * ud - v3 * wd,
                 e5 + u * qdd[a])  # fmt: skip
            _store(Z, i, (s, c, d))
            _store(V, i, v)
            _store(Vd, i, e)
        Ii = _get13(inertia, i)
        f = _inertia(Ii, e)
        p = _inertia(Ii, v)  # − [ad_V]ᵀ (𝒢 V) = (ω × p_ω + v × p_v, ω × p_v)
        a0, a1, a2 = _cross(v[0], v[1], v[2], p[0], p[1], p[2])
        b0, b1, b2 = _cross(v[3], v[4], v[5], p[3], p[4], p[5])
        c0, c1, c2 = _cross(v[0], v[1], v[2], p[3], p[4], p[5])
        _store(F, i, (f[0] + a0 + b0, f[1] + a1 + b1, f[2] + a2 + b2, f[3] + c0, f[4] + c1, f[5] + c2))
    for i in range(nl - 1, 0, -1):
        a = start[i]
        tau[a] = links[i, JOINT] * F[i, 2] + links[i, JOINT + 1] * F[i, 5] + links[i, ARMATURE] * qdd[a]
        _to_parent(links, i, (Z[i, 0], Z[i, 1], Z[i, 2]), _get6(F, i), F, parent[i])
    if floating:  # ṗ columns see R F_v, ω_b columns see F_ω
        for r in range(3):
            tau[r] = L[3 * r] * F[0, 3] + L[3 * r + 1] * F[0, 4] + L[3 * r + 2] * F[0, 5]
            tau[3 + r] = F[0, r]
    return OK


@_jit_inline
def _to_child(links, i, s, c, d, u):
    """``X u`` for link ``i``'s parent's twist ``u``: ``X = Ad_{Z⁻¹} Ad_{C⁻¹}``, each as ``Ad_{T⁻¹} u = (Rᵀ u_ω,
    Rᵀ (u_v − p × u_ω))``; ``s, c, d = sin wθ, cos wθ, uθ`` of the joint. Returns a tuple.
    """
    R0, R1, R2, R3, R4, R5, R6, R7, R8 = (links[i, ROT], links[i, ROT + 1], links[i, ROT + 2], links[i, ROT + 3],
                                          links[i, ROT + 4], links[i, ROT + 5], links[i, ROT + 6], links[i, ROT + 7],
                                          links[i, ROT + 8])  # fmt: skip
    c0, c1, c2 = _cross(links[i, POS], links[i, POS + 1], links[i, POS + 2], u[0], u[1], u[2])
    d0, d1, d2 = u[3] - c0, u[4] - c1, u[5] - c2
    w0 = R0 * u[0] + R3 * u[1] + R6 * u[2]
    w1 = R1 * u[0] + R4 * u[1] + R7 * u[2]
    w2 = R2 * u[0] + R5 * u[1] + R8 * u[2]
    v0 = R0 * d0 + R3 * d1 + R6 * d2 + d * w1  # − (0, 0, uθ) × ω
    v1 = R1 * d0 + R4 * d1 + R7 * d2 - d * w0
    v2 = R2 * d0 + R5 * d1 + R8 * d2
    return c * w0 + s * w1, c * w1 - s * w0, w2, c * v0 + s * v1, c * v1 - s * v0, v2


@_jit_inline
def _to_parent(links, i, z, f, F, p):
    """``F[p] += Xᵀ f`` for link ``i``'s wrench ``f`` (``X`` as in :func:`_to_child`, ``p`` its parent):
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
    c0, c1, c2 = _cross(links[i, POS], links[i, POS + 1], links[i, POS + 2], r0, r1, r2)
    m0, m1, m2 = R0 * n0 + R1 * n1 + R2 * n2 + c0, R3 * n0 + R4 * n1 + R5 * n2 + c1, R6 * n0 + R7 * n1 + R8 * n2 + c2
    F[p, 0] += m0  # after every read of links: F may alias it, as far as the compiler knows
    F[p, 1] += m1
    F[p, 2] += m2
    F[p, 3] += r0
    F[p, 4] += r1
    F[p, 5] += r2


@_jit
def space_jacobian(topo, links, q, link, J, T_link):
    """Columns ``S_a`` of every DOF on the path from ``link`` to the root (zeros elsewhere) into ``J`` (6×nv).

    Also writes the link's world pose into ``T_link``; returns a :func:`check_state` code.
    """
    status = check_q(topo, q)
    if status != OK:
        return status
    parent, start, end = topo[0], topo[1], topo[2]
    P = np.empty((topo.shape[1], 12))
    _poses(topo, links, q, P)
    J[:, :] = 0.0
    j = link
    while j >= 0:
        for c in range(start[j], end[j]):
            s = _root_screw(_get12(P, 0), c) if j == 0 else _screw(_get12(P, j), links, j)
            for r in range(6):
                J[r, c] = s[r]
        j = parent[j]
    _pose4(_get12(P, link), T_link)
    return OK


@_jit
def data_size(nl, nv):
    """Length of a tree's data buffer: ``M | C | G``, ``τ``, then the :func:`workspace_size` workspace."""
    return 2 * nv * nv + 2 * nv + workspace_size(nl, nv)


@_jit_inline
def _unpack(model):
    """``(topo, links)`` views of a model buffer (:func:`_view`)."""
    nl = model.shape[0] // (LINK_SIZE + 3)
    return _carve(model[nl * LINK_SIZE :].view(np.int64), 0, 3, nl)[0], _carve(model, 0, nl, LINK_SIZE)[0]


@_jit_inline
def _split(topo, data):
    """``(out, τ, workspace)`` views of a data buffer (:func:`_view`; to be used only if it was made for this
    tree), and whether it was."""
    nl = topo.shape[1]
    nv = topo[2, nl - 1]
    o, n = 2 * nv * nv + nv, data_size(nl, nv)
    ok = data.shape[0] == n
    return _view(data, 0, (o,)), _view(data, o, (nv,)), _view(data, o + nv, (n - o - nv,)), ok


def _entry(signature: str, **options: object):
    """Compile for exactly ``signature`` at the first use, not at import: other argument types then raise
    ``TypeError`` instead of compiling a new specialisation, so the Python methods can call an entry point
    without checking types first.

    ``njit(signature)`` would compile at import (a minute with an empty cache). Here numba's dispatcher is
    lazy, and its ``compile`` is replaced by one that, at the first call (from Python or from compiled code),
    compiles (or loads from the disk cache) ``signature``, whatever the arguments, and then disables
    compiling: what ``njit(signature)`` does at import. Threads that reach it together wait for the first
    one's compile, then find it done (tests/test_startup.py)."""

    def decorate(fn):
        dispatcher = njit(**_FLAGS, **options)(fn)
        numba_compile, compiled = dispatcher.compile, []

        def compile_declared(sig):
            with global_compiler_lock:  # numba's (reentrant): the lock a compile from compiled code holds
                if not compiled:
                    numba_compile(signature)
                    dispatcher.disable_compile()
                    compiled.append(signature)
            return dispatcher  # a call from Python re-enters it: the compiled overload, or TypeError

        dispatcher.compile = compile_declared
        return dispatcher

    return decorate


_F1 = "float64[::1]"


@_jit_inline
def _terms_entry(model, q, qd, mode, data):
    topo, links = _unpack(model)
    out, _, ws, ok = _split(topo, data)
    return _terms_flat(topo, links, q, qd, mode, out, ws) if ok else BAD_DATA


@_entry(f"int64({_F1}, {_F1}, {_F1}, {_F1})")
def terms_into(model, q, qd, data):
    """:func:`terms` (``M | C | G``, one pass) into ``data``'s ``M | C | G``."""
    return _terms_entry(model, q, qd, WANT_M | WANT_C | WANT_G, data)


@_entry(f"int64({_F1}, {_F1}, {_F1}, {_F1})")
def coriolis_matrix_into(model, q, qd, data):
    """``C`` alone into ``data``'s ``C``."""
    return _terms_entry(model, q, qd, WANT_C, data)


@_entry(f"int64({_F1}, {_F1}, {_F1})")
def mass_matrix_into(model, q, data):
    """``M`` alone into ``data``'s ``M``."""
    return _terms_entry(model, q, q, WANT_M, data)  # q̇ is not read for M


@_entry(f"int64({_F1}, {_F1}, {_F1})")
def gravity_into(model, q, data):
    """``G`` alone into ``data``'s ``G``."""
    return _terms_entry(model, q, q, WANT_G, data)  # q̇ is not read for G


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


def _batch_entry(signature: str):
    """:func:`_entry` for a batch kernel: its rows split into ``data.shape[0]`` chunks, one workspace (row of
    ``data``) each. One chunk runs in the calling thread; several run in numba's threads (``prange``, at most
    ``numba.get_num_threads()`` at once)."""
    return _entry(signature, parallel=True)


@_jit_inline
def _chunk(model, data, k, rows):
    """Chunk ``k`` of a batch of ``rows``: the tree, the chunk's workspace, its rows ``lo, hi`` and whether
    ``data`` is this tree's."""
    topo, links = _unpack(model)
    _, _, ws, ok = _split(topo, data[k])
    n = data.shape[0]
    return topo, links, ws, k * rows // n, (k + 1) * rows // n, ok


# The chunks are separate compiled functions: the parallel loop only calls them (numba's parfor array
# analysis fails on the kernels inlined into a loop body). Each returns the first non-zero status of its rows.
@_jit
def _terms_chunk(model, q, qd, M, C, G, data, k):
    topo, links, ws, lo, hi, ok = _chunk(model, data, k, q.shape[0])
    if not ok:
        return BAD_DATA
    for b in range(lo, hi):
        status = check_state(topo, q[b], qd[b], qd[b])
        if status != OK:
            return status
        _terms(topo, links, q[b], qd[b], WANT_M | WANT_C | WANT_G, M[b], C[b], G[b], ws)
    return OK


@_jit
def _rnea_chunk(model, q, qd, qdd, tau, data, k):
    topo, links, ws, lo, hi, ok = _chunk(model, data, k, q.shape[0])
    if not ok:
        return BAD_DATA
    for b in range(lo, hi):
        status = rnea(topo, links, q[b], qd[b], qdd[b], tau[b], ws)
        if status != OK:
            return status
    return OK


@_jit
def _passivity_torque_chunk(model, q, qd, qd_r, qdd_r, tau, data, k):
    topo, links, ws, lo, hi, ok = _chunk(model, data, k, q.shape[0])
    if not ok:
        return BAD_DATA
    for b in range(lo, hi):
        status = passivity_torque(topo, links, q[b], qd[b], qd_r[b], qdd_r[b], tau[b], ws)
        if status != OK:
            return status
    return OK


@_batch_entry(f"int64({_F1}, {_F2}, {_F2}, {_F3}, {_F3}, {_F2}, {_F2})")
def terms_batch_into(model, q, qd, M, C, G, data):
    """:func:`terms` (``M | C | G``) of every row of ``q``, ``qd`` into ``M[b], C[b], G[b]``; ``data`` holds one
    workspace per chunk (:func:`_batch_entry`). Returns a non-zero status if any row has one."""
    if data.shape[0] == 1:  # no parallel region: it would wait for every thread of numba's pool
        return _terms_chunk(model, q, qd, M, C, G, data, 0)
    status = np.zeros(data.shape[0], np.int64)
    for k in prange(data.shape[0]):
        status[k] = _terms_chunk(model, q, qd, M, C, G, data, k)
    return status.max()


@_batch_entry(f"int64({_F1}, {_F2}, {_F2}, {_F2}, {_F2}, {_F2})")
def rnea_batch_into(model, q, qd, qdd, tau, data):
    """:func:`rnea` of every row of ``q``, ``qd``, ``qdd`` into ``tau[b]`` (chunks as :func:`terms_batch_into`)."""
    if data.shape[0] == 1:
        return _rnea_chunk(model, q, qd, qdd, tau, data, 0)
    status = np.zeros(data.shape[0], np.int64)
    for k in prange(data.shape[0]):
        status[k] = _rnea_chunk(model, q, qd, qdd, tau, data, k)
    return status.max()


@_batch_entry(f"int64({_F1}, {_F2}, {_F2}, {_F2}, {_F2}, {_F2}, {_F2})")
def passivity_torque_batch_into(model, q, qd, qd_r, qdd_r, tau, data):
    """:func:`passivity_torque` of every row into ``tau[b]`` (chunks as :func:`terms_batch_into`)."""
    if data.shape[0] == 1:
        return _passivity_torque_chunk(model, q, qd, qd_r, qdd_r, tau, data, 0)
    status = np.zeros(data.shape[0], np.int64)
    for k in prange(data.shape[0]):
        status[k] = _passivity_torque_chunk(model, q, qd, qd_r, qdd_r, tau, data, k)
    return status.max()
