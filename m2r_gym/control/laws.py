"""The control laws as compiled kernels with one signature, so the environments can run them inside a
compiled physics loop (``m2r_gym.envs.physics``) and the controller classes can call them one at a time.

    control_law(kind, gains, topo, links, out, ws, theta, scratch, q, qd, q_d, qd_d, qdd_d, tau)

``gains`` packs the scalar gains of the law, ``theta`` is its adaptive state (unused by PD and computed
torque), ``scratch`` its workspace; ``topo, links, out, ws`` are the generated dynamics' kernel
model and data. The law writes the unsaturated torque into ``tau``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from m2r_gym.control.fuzzy import basis
from m2r_gym.dynamics import kernels as K

ADAPTIVE, COMPUTED_TORQUE, PD = 0, 1, 2
# adaptive gains: lam, kd, w, phi, gamma, theta_max, dt, w_q, w_qd, model_based, adapt, n_sets, c_q…, c_qd…
ADAPTIVE_HEADER = 12


@njit(cache=True, error_model="numpy")
def _model_terms(topo, links, q, qd, out, ws, mode):
    n = q.shape[0]
    K.terms(topo, links, q, qd, mode, out, ws)
    return out[: n * n].reshape((n, n)), out[n * n : 2 * n * n].reshape((n, n)), out[2 * n * n : 2 * n * n + n]


@njit(cache=True, error_model="numpy")
def _adaptive(g, topo, links, out, ws, theta, scratch, q, qd, q_d, qd_d, qdd_d, tau):
    """``τ = M0 q̈_r + C0 q̇_r + G0 + θᵀξ + K_D s + W tanh(s/ϕ)``, then ``θ̇_i = Γ ξ_i s_i`` projected."""
    lam, kd, w, phi, gamma, theta_max, dt, w_q, w_qd = g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], g[8]
    model_based, adapt, n_sets = g[9] > 0.5, g[10] > 0.5, int(g[11])
    c_q = g[ADAPTIVE_HEADER : ADAPTIVE_HEADER + n_sets]
    c_qd = g[ADAPTIVE_HEADER + n_sets : ADAPTIVE_HEADER + 2 * n_sets]
    n, rules = q.shape[0], n_sets * n_sets
    s, qd_r, qdd_r = scratch[:n], scratch[n : 2 * n], scratch[2 * n : 3 * n]
    xi, mu = scratch[3 * n : 3 * n + rules], scratch[3 * n + rules : 3 * n + rules + 2 * n_sets]
    for i in range(n):
        e, ed = q_d[i] - q[i], qd_d[i] - qd[i]
        s[i] = ed + lam * e
        qd_r[i] = qd_d[i] + lam * e
        qdd_r[i] = qdd_d[i] + lam * ed
        tau[i] = 0.0
    if model_based:
        K.passivity_torque(topo, links, q, qd, qd_r, qdd_r, tau, ws)  # M0 q̈_r + C0 q̇_r + G0, O(n)
    for i in range(n):
        basis(q[i], qd[i], c_q, c_qd, w_q, w_qd, xi, mu)
        f_hat = 0.0
        for k in range(rules):
            f_hat += theta[i, k] * xi[k]
        robust = w * (np.tanh(s[i] / phi) if phi > 0 else np.sign(s[i]))
        tau[i] += f_hat + kd * s[i] + robust
        if adapt and np.isfinite(s[i]):
            norm2 = 0.0
            for k in range(rules):
                theta[i, k] += dt * gamma * xi[k] * s[i]
                norm2 += theta[i, k] * theta[i, k]
            if norm2 > theta_max * theta_max:  # projection onto the ball ‖θ_i‖ ≤ θ_max
                scale = theta_max / np.sqrt(norm2)
                for k in range(rules):
                    theta[i, k] *= scale


@njit(cache=True, error_model="numpy")
def _computed_torque(g, topo, links, out, ws, q, qd, q_d, qd_d, qdd_d, tau, v):
    """``τ = M0 (q̈_d + K_p e + K_d ė) + C0 q̇ + G0``."""
    kp, kd = g[0], g[1]
    n = q.shape[0]
    for i in range(n):
        v[i] = qdd_d[i] + kp * (q_d[i] - q[i]) + kd * (qd_d[i] - qd[i])
    K.passivity_torque(topo, links, q, qd, qd, v, tau, ws)  # M0 v + C0 q̇ + G0


@njit(cache=True, error_model="numpy")
def _pd(g, topo, links, out, ws, q, qd, q_d, qd_d, tau):
    """``τ = K_p e + K_d ė (+ G0(q))``."""
    kp, kd = g[0], g[1]
    n = q.shape[0]
    for i in range(n):
        tau[i] = kp * (q_d[i] - q[i]) + kd * (qd_d[i] - qd[i])
    if g[2] > 0.5:  # gravity compensation
        G = _model_terms(topo, links, q, qd, out, ws, K.WANT_G)[2]
        for i in range(n):
            tau[i] += G[i]


@njit(cache=True, error_model="numpy")
def control_law(kind, gains, topo, links, out, ws, theta, scratch, q, qd, q_d, qd_d, qdd_d, tau):
    """Dispatch to the law ``kind`` (``ADAPTIVE``, ``COMPUTED_TORQUE`` or ``PD``)."""
    if kind == ADAPTIVE:
        _adaptive(gains, topo, links, out, ws, theta, scratch, q, qd, q_d, qd_d, qdd_d, tau)
    elif kind == COMPUTED_TORQUE:
        _computed_torque(gains, topo, links, out, ws, q, qd, q_d, qd_d, qdd_d, tau, scratch)
    else:
        _pd(gains, topo, links, out, ws, q, qd, q_d, qd_d, tau)
