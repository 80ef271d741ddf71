"""The flat buffers the dynamics kernels read and write, and the checks of their inputs.

Array layouts (built by :class:`m2r_gym.dynamics.tree.RigidBodyTree`):

    topo[0] = parent, topo[1] = first column, topo[2] = end column of each link (links parents first)
    links[i] = R_i (9, row-major) | p_i (3) | w_i | u_i | m | h = m·com (3) | J about the link origin (9)
               | armature of the link's columns (6; one for a joint) | gravity (3, row 0 only)
    model    = links (nl × LINK_SIZE) | topo (3 × nl, int64 bits): the whole tree in one buffer
    data     = M | C | G (2 nv² + nv) | τ (nv) | workspace: a tree's whole workspace in one buffer

``(R_i, p_i)`` is link ``i``'s constant placement in its parent's joint-aligned frame and ``(w_i, u_i)`` its
joint's screw along z (:mod:`m2r_gym.dynamics.recursions`). The kernels return a status code, never raise.
"""

from __future__ import annotations

import numpy as np

from m2r_gym.dynamics.jit import carve, jit, jit_inline, view

ROT, POS, JOINT, MASS, ARMATURE, GRAVITY, LINK_SIZE = 0, 9, 12, 14, 27, 33, 36  #: offsets in a row of ``links``
WANT_M, WANT_C, WANT_G = 1, 2, 4  #: the terms asked of :func:`m2r_gym.dynamics.recursions.terms` (bit flags)
OK, NOT_FINITE, BAD_SHAPE, BAD_DATA = 0, 1, 2, 3  #: kernel status codes (BAD_DATA: workspace of another tree)


@jit_inline
def all_finite(x):
    """Whether every entry of the 1-D array ``x`` is finite."""
    acc = 0.0
    for i in range(x.shape[0]):
        acc += x[i] * 0.0  # NaN for NaN or ±inf; no branch per entry
    return acc == 0.0


@jit_inline
def check_q(topo, q):
    """``OK``, ``BAD_SHAPE`` (``q`` must have ``nq`` entries) or ``NOT_FINITE``."""
    nv = topo[2, topo.shape[1] - 1]
    if q.shape[0] != nv + (1 if topo[2, 0] == 6 else 0):
        return BAD_SHAPE
    return OK if all_finite(q) else NOT_FINITE


@jit_inline
def check_state(topo, q, qd, qdd):
    """``OK``, ``BAD_SHAPE`` (``q`` must have ``nq`` entries, ``qd``/``qdd`` ``nv``) or ``NOT_FINITE``."""
    nv = topo[2, topo.shape[1] - 1]
    if qd.shape[0] != nv or qdd.shape[0] != nv:
        return BAD_SHAPE
    status = check_q(topo, q)
    if status != OK:
        return status
    return OK if all_finite(qd) and all_finite(qdd) else NOT_FINITE


@jit
def workspace_size(nl, nv):
    """Length of the flat workspace the kernels need for ``nl`` links and ``nv`` columns (``terms`` needs most)."""
    return nl * 43 + nv * 12


@jit
def data_size(nl, nv):
    """Length of a tree's data buffer: ``M | C | G``, ``τ``, then the :func:`workspace_size` workspace."""
    return 2 * nv * nv + 2 * nv + workspace_size(nl, nv)


@jit_inline
def unpack(model):
    """``(topo, links)`` views of a model buffer (:func:`m2r_gym.dynamics.jit.view`)."""
    nl = model.shape[0] // (LINK_SIZE + 3)
    return carve(model[nl * LINK_SIZE :].view(np.int64), 0, 3, nl)[0], carve(model, 0, nl, LINK_SIZE)[0]


@jit_inline
def split(topo, data):
    """``(out, τ, workspace)`` views of a data buffer (:func:`m2r_gym.dynamics.jit.view`; to be used only if it
    was made for this tree), and whether it was."""
    nl = topo.shape[1]
    nv = topo[2, nl - 1]
    o, n = 2 * nv * nv + nv, data_size(nl, nv)
    ok = data.shape[0] == n
    return view(data, 0, (o,)), view(data, o, (nv,)), view(data, o + nv, (n - o - nv,)), ok
