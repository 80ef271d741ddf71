"""The control laws as compiled kernels with one signature, so the environments can run them inside a
compiled physics loop (``m2r_gym.envs.physics``) and the controller classes can call them one at a time.

    control_law(kind, gains, topo, links, out, ws, theta, scratch, q, qd, q_d, qd_d, qdd_d, tau)

``gains`` packs the scalar gains of the law, ``theta`` is its adaptive state (unused by PD and computed
torque), ``scratch`` its workspace; ``topo, links, out, ws`` are the generated dynamics' kernel
model and data. ``q, qd`` are the whole state of the model (for a floating base: the free joint's 7
positions and 6 velocities first), the references are those of the ``n`` joints only. The law writes
the unsaturated joint torques into ``tau[:n]`` (``tau`` has room for all ``nv`` coordinates).

On a floating base the model-based terms are the joint rows of the floating-base equations evaluated
with the measured base velocity and a zero base acceleration in the reference motion: the base is
not actuated, so its acceleration is what contacts make it; the fuzzy term learns the rest.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from m2r_gym.control.fuzzy import basis
from m2r_gym.dynamics.layout import WANT_G  # a global, typed as a literal: layout.WANT_G would be an int64
from m2r_gym.dynamics.recursions import passivity_torque, terms

ADAPTIVE, COMPUTED_TORQUE, PD = 0, 1, 2
# adaptive gains: lam, kd, w, phi, gamma, theta_max, dt, w_q, w_qd, model_based, adapt, n_sets, c_q…, c_qd…, then
# per joint the multipliers of Λ, K_D, W, Γ (JOINT_SCALES each; 1: the shared gains)
ADAPTIVE_HEADER = 12
JOINT_SCALES = 4


@njit(cache=True, error_model="numpy")
def _offsets(q, qd, n):
    """``(nqb, nvb)``: the base's position and velocity coordinates before the joints (0 or 7 and 6)."""
    return q.shape[0] - n, qd.shape[0] - n


@njit(cache=True, error_model="numpy")
def _reference_motion(qd, nvb, qd_r, qdd_r):
    """The base's part of the reference motion: its measured velocity, zero acceleration."""
    for c in range(nvb):
        qd_r[c] = qd[c]
        qdd_r[c] = 0.0


@njit(cache=True, error_model="numpy")
def _shift_joint_torques(tau, n, nvb):
    """Move the joint rows ``tau[nvb:nvb + n]`` of a whole-model torque to ``tau[:n]``."""
    for i in range(n):
        tau[i] = tau[nvb + i]


@njit(cache=True, error_model="numpy")
def _model_terms(topo, links, q, qd, out, ws, mode):
    n = qd.shape[0]
    terms(topo, links, q, qd, mode, out, ws)
    return out[: n * n].reshape((n, n)), out[n * n : 2 * n * n].reshape((n, n)), out[2 * n * n : 2 * n * n + n]


@njit(cache=True, error_model="numpy")
def _adaptive(g, topo, links, out, ws, theta, scratch, q, qd, q_d, qd_d, qdd_d, tau):
    """``τ = M0 q̈_r + C0 q̇_r + G0 + θᵀξ + K_D s + W tanh(s/ϕ)``, then ``θ̇_i = Γ ξ_i s_i`` projected."""
    lam, kd, w, phi, gamma, theta_max, dt, w_q, w_qd = g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], g[8]
    model_based, adapt, n_sets = g[9] > 0.5, g[10] > 0.5, int(g[11])
    c_q = g[ADAPTIVE_HEADER : ADAPTIVE_HEADER + n_sets]
    c_qd = g[ADAPTIVE_HEADER + n_sets : ADAPTIVE_HEADER + 2 * n_sets]
    n, nv, rules = q_d.shape[0], qd.shape[0], n_sets * n_sets
    scales = ADAPTIVE_HEADER + 2 * n_sets  # where the per-joint multipliers start
    nqb, nvb = _offsets(q, qd, n)
    s, qd_r, qdd_r = scratch[:n], scratch[nv : 2 * nv], scratch[2 * nv : 3 * nv]
    xi, mu = scratch[3 * nv : 3 * nv + rules], scratch[3 * nv + rules : 3 * nv + rules + 2 * n_sets]
    _reference_motion(qd, nvb, qd_r, qdd_r)
    for i in range(n):
        lam_i = lam * g[scales + JOINT_SCALES * i]
        e, ed = q_d[i] - q[nqb + i], qd_d[i] - qd[nvb + i]
        s[i] = ed + lam_i * e
        qd_r[nvb + i] = qd_d[i] + lam_i * e
        qdd_r[nvb + i] = qdd_d[i] + lam_i * ed
        tau[i] = 0.0
    if model_based:
        passivity_torque(topo, links, q, qd, qd_r, qdd_r, tau, ws)  # M0 q̈_r + C0 q̇_r + G0, O(n)
        _shift_joint_torques(tau, n, nvb)
    for i in range(n):
        j = scales + JOINT_SCALES * i
        kd_i, w_i, gamma_i = kd * g[j + 1], w * g[j + 2], gamma * g[j + 3]
        basis(q[nqb + i], qd[nvb + i], c_q, c_qd, w_q, w_qd, xi, mu)
        f_hat = 0.0
        for k in range(rules):
            f_hat += theta[i, k] * xi[k]
        robust = w_i * (np.tanh(s[i] / phi) if phi > 0 else np.sign(s[i]))
        tau[i] += f_hat + kd_i * s[i] + robust
        if adapt and np.isfinite(s[i]):
            norm2 = 0.0
            for k in range(rules):
                theta[i, k] += dt * gamma_i * xi[k] * s[i]
                norm2 += theta[i, k] * theta[i, k]
            if norm2 > theta_max * theta_max:  # projection onto the ball ‖θ_i‖ ≤ θ_max
                scale = theta_max / np.sqrt(norm2)
                for k in range(rules):
                    theta[i, k] *= scale


@njit(cache=True, error_model="numpy")
def _computed_torque(g, topo, links, out, ws, q, qd, q_d, qd_d, qdd_d, tau, v):
    """``τ = M0 (q̈_d + K_p e + K_d ė) + C0 q̇ + G0``."""
    kp, kd = g[0], g[1]
    n = q_d.shape[0]
    nqb, nvb = _offsets(q, qd, n)
    for c in range(nvb):
        v[c] = 0.0
    for i in range(n):
        v[nvb + i] = qdd_d[i] + kp * (q_d[i] - q[nqb + i]) + kd * (qd_d[i] - qd[nvb + i])
    passivity_torque(topo, links, q, qd, qd, v, tau, ws)  # M0 v + C0 q̇ + G0
    _shift_joint_torques(tau, n, nvb)


@njit(cache=True, error_model="numpy")
def _pd(g, topo, links, out, ws, q, qd, q_d, qd_d, tau):
    """``τ = K_p e + K_d ė (+ G0(q))``."""
    kp, kd = g[0], g[1]
    n = q_d.shape[0]
    nqb, nvb = _offsets(q, qd, n)
    for i in range(n):
        tau[i] = kp * (q_d[i] - q[nqb + i]) + kd * (qd_d[i] - qd[nvb + i])
    if g[2] > 0.5:  # gravity compensation
        # the literal compiles G alone, the same kernel as gravity_into's (one compile less at first use)
        G = _model_terms(topo, links, q, qd, out, ws, WANT_G)[2]
        for i in range(n):
            tau[i] += G[nvb + i]


@njit(cache=True, error_model="numpy")
def control_law(kind, gains, topo, links, out, ws, theta, scratch, q, qd, q_d, qd_d, qdd_d, tau):
    """Dispatch to the law ``kind`` (``ADAPTIVE``, ``COMPUTED_TORQUE`` or ``PD``)."""
    if kind == ADAPTIVE:
        _adaptive(gains, topo, links, out, ws, theta, scratch, q, qd, q_d, qd_d, qdd_d, tau)
    elif kind == COMPUTED_TORQUE:
        _computed_torque(gains, topo, links, out, ws, q, qd, q_d, qd_d, qdd_d, tau, scratch)
    else:
        _pd(gains, topo, links, out, ws, q, qd, q_d, qd_d, tau)
