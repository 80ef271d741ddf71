"""The entry points of the dynamics kernels: what Python calls, on a tree's whole model and data buffers.

The ``*_into`` entry points take ``model``, the state vectors they read and ``data``
(:mod:`m2r_gym.dynamics.layout`), and are compiled for exactly their argument types
(:func:`m2r_gym.dynamics.jit.entry`); each term has its own (``mass_matrix_into``, ``coriolis_matrix_into``,
``gravity_into``), compiled without the others' work. Each array argument costs about 40 ns to pass from
Python, a tenth of a call. The ``*_batch_into`` entry points run a kernel over the rows of ``(B, n)`` arrays,
in chunks shared between numba's threads. The math is in :mod:`m2r_gym.dynamics.recursions`.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from m2r_gym.dynamics.jit import batch_entry, entry, jit, jit_inline
from m2r_gym.dynamics.layout import BAD_DATA, OK, WANT_C, WANT_G, WANT_M, check_state, split, unpack
from m2r_gym.dynamics.recursions import fill_terms, passivity_torque, rnea, terms_inline

_F1 = "float64[::1]"


@jit_inline
def _terms_entry(model, q, qd, mode, data):
    topo, links = unpack(model)
    out, _, ws, ok = split(topo, data)
    return terms_inline(topo, links, q, qd, mode, out, ws) if ok else BAD_DATA


@entry(f"int64({_F1}, {_F1}, {_F1}, {_F1})")
def terms_into(model, q, qd, data):
    """:func:`terms` (``M | C | G``, one pass) into ``data``'s ``M | C | G``."""
    return _terms_entry(model, q, qd, WANT_M | WANT_C | WANT_G, data)


@entry(f"int64({_F1}, {_F1}, {_F1}, {_F1})")
def coriolis_matrix_into(model, q, qd, data):
    """``C`` alone into ``data``'s ``C``."""
    return _terms_entry(model, q, qd, WANT_C, data)


@entry(f"int64({_F1}, {_F1}, {_F1})")
def mass_matrix_into(model, q, data):
    """``M`` alone into ``data``'s ``M``."""
    return _terms_entry(model, q, q, WANT_M, data)  # q̇ is not read for M


@entry(f"int64({_F1}, {_F1}, {_F1})")
def gravity_into(model, q, data):
    """``G`` alone into ``data``'s ``G``."""
    return _terms_entry(model, q, q, WANT_G, data)  # q̇ is not read for G


@entry(f"int64({_F1}, {_F1}, {_F1}, {_F1}, {_F1})")
def rnea_into(model, q, qd, qdd, data):
    """:func:`rnea` into ``data``'s ``τ``."""
    topo, links = unpack(model)
    _, tau, ws, ok = split(topo, data)
    return rnea(topo, links, q, qd, qdd, tau, ws) if ok else BAD_DATA


@entry(f"int64({_F1}, {_F1}, {_F1}, {_F1}, {_F1}, {_F1})")
def passivity_torque_into(model, q, qd, qd_r, qdd_r, data):
    """:func:`passivity_torque` into ``data``'s ``τ``."""
    topo, links = unpack(model)
    _, tau, ws, ok = split(topo, data)
    return passivity_torque(topo, links, q, qd, qd_r, qdd_r, tau, ws) if ok else BAD_DATA


_F2, _F3 = "float64[:, ::1]", "float64[:, :, ::1]"


@jit_inline
def _chunk(model, data, k, rows):
    """Chunk ``k`` of a batch of ``rows``: the tree, the chunk's workspace, its rows ``lo, hi`` and whether
    ``data`` is this tree's."""
    topo, links = unpack(model)
    _, _, ws, ok = split(topo, data[k])
    n = data.shape[0]
    return topo, links, ws, k * rows // n, (k + 1) * rows // n, ok


# The chunks are separate compiled functions: the parallel loop only calls them (numba's parfor array
# analysis fails on the kernels inlined into a loop body). Each returns the first non-zero status of its rows.
@jit
def _terms_chunk(model, q, qd, M, C, G, data, k):
    topo, links, ws, lo, hi, ok = _chunk(model, data, k, q.shape[0])
    if not ok:
        return BAD_DATA
    for b in range(lo, hi):
        status = check_state(topo, q[b], qd[b], qd[b])
        if status != OK:
            return status
        fill_terms(topo, links, q[b], qd[b], WANT_M | WANT_C | WANT_G, M[b], C[b], G[b], ws)
    return OK


@jit
def _rnea_chunk(model, q, qd, qdd, tau, data, k):
    topo, links, ws, lo, hi, ok = _chunk(model, data, k, q.shape[0])
    if not ok:
        return BAD_DATA
    for b in range(lo, hi):
        status = rnea(topo, links, q[b], qd[b], qdd[b], tau[b], ws)
        if status != OK:
            return status
    return OK


@jit
def _passivity_torque_chunk(model, q, qd, qd_r, qdd_r, tau, data, k):
    topo, links, ws, lo, hi, ok = _chunk(model, data, k, q.shape[0])
    if not ok:
        return BAD_DATA
    for b in range(lo, hi):
        status = passivity_torque(topo, links, q[b], qd[b], qd_r[b], qdd_r[b], tau[b], ws)
        if status != OK:
            return status
    return OK


@batch_entry(f"int64({_F1}, {_F2}, {_F2}, {_F3}, {_F3}, {_F2}, {_F2})")
def terms_batch_into(model, q, qd, M, C, G, data):
    """:func:`terms` (``M | C | G``) of every row of ``q``, ``qd`` into ``M[b], C[b], G[b]``; ``data`` holds one
    workspace per chunk (:func:`m2r_gym.dynamics.jit.batch_entry`). Returns a non-zero status if any row has one."""
    if data.shape[0] == 1:  # no parallel region: it would wait for every thread of numba's pool
        return _terms_chunk(model, q, qd, M, C, G, data, 0)
    status = np.zeros(data.shape[0], np.int64)
    for k in prange(data.shape[0]):
        status[k] = _terms_chunk(model, q, qd, M, C, G, data, k)
    return status.max()


@batch_entry(f"int64({_F1}, {_F2}, {_F2}, {_F2}, {_F2}, {_F2})")
def rnea_batch_into(model, q, qd, qdd, tau, data):
    """:func:`rnea` of every row of ``q``, ``qd``, ``qdd`` into ``tau[b]`` (chunks as :func:`terms_batch_into`)."""
    if data.shape[0] == 1:
        return _rnea_chunk(model, q, qd, qdd, tau, data, 0)
    status = np.zeros(data.shape[0], np.int64)
    for k in prange(data.shape[0]):
        status[k] = _rnea_chunk(model, q, qd, qdd, tau, data, k)
    return status.max()


@batch_entry(f"int64({_F1}, {_F2}, {_F2}, {_F2}, {_F2}, {_F2}, {_F2})")
def passivity_torque_batch_into(model, q, qd, qd_r, qdd_r, tau, data):
    """:func:`passivity_torque` of every row into ``tau[b]`` (chunks as :func:`terms_batch_into`)."""
    if data.shape[0] == 1:
        return _passivity_torque_chunk(model, q, qd, qd_r, qdd_r, tau, data, 0)
    status = np.zeros(data.shape[0], np.int64)
    for k in prange(data.shape[0]):
        status[k] = _passivity_torque_chunk(model, q, qd, qd_r, qdd_r, tau, data, k)
    return status.max()
