"""The Warp functions and kernels of :class:`~m2r_gym.experimental.warp.law.DeviceLaw`: the control laws of
:mod:`m2r_gym.control.laws` and the O(n) model term of :func:`m2r_gym.dynamics.recursions.passivity_torque`,
ported to Warp line for line, in float64, one thread per world.

(No ``from __future__ import annotations`` here: Warp reads the kernels' annotations as objects.)
"""

from functools import cache
from types import ModuleType, SimpleNamespace

from m2r_gym.control.laws import ADAPTIVE_HEADER, COMPUTED_TORQUE, PD
from m2r_gym.dynamics import layout


@cache
def warp_kernels(wp: ModuleType) -> SimpleNamespace:
    """``physics_law`` and ``passivity_rows``, the kernels of :class:`~m2r_gym.experimental.warp.law.DeviceLaw`
    (built once, with the ``warp`` module given, after it is imported)."""
    f64, vec3d, mat33d = wp.float64, wp.vec3d, wp.mat33d
    # the link layout of m2r_gym.dynamics.layout: R (9, row-major) | p (3) | w, u | m | h (3) | J (9) | armature | g
    offsets = (layout.ROT, layout.POS, layout.JOINT, layout.MASS, layout.ARMATURE, layout.GRAVITY)
    ROT, POS, JOINT, MASS, ARMATURE, GRAVITY = (wp.constant(c) for c in offsets)
    PD_, COMPUTED_TORQUE_, HEADER_ = wp.constant(PD), wp.constant(COMPUTED_TORQUE), wp.constant(ADAPTIVE_HEADER)
    A1, A2, A3 = wp.array(dtype=f64), wp.array2d(dtype=f64), wp.array3d(dtype=f64)
    AV, AM = wp.array2d(dtype=vec3d), wp.array2d(dtype=mat33d)

    @wp.func
    def vec_at(links: A3, w: int, i: int, o: int) -> vec3d:
        return vec3d(links[w, i, o], links[w, i, o + 1], links[w, i, o + 2])

    @wp.func
    def mat_at(links: A3, w: int, i: int, o: int) -> mat33d:
        return mat33d(links[w, i, o], links[w, i, o + 1], links[w, i, o + 2], links[w, i, o + 3], links[w, i, o + 4],
                      links[w, i, o + 5], links[w, i, o + 6], links[w, i, o + 7], links[w, i, o + 8])  # fmt: skip

    @wp.func
    def passivity(w: int, topo: wp.array2d(dtype=wp.int32), links: A3, q: A2, qd: A2, qd_r: A2, qdd_r: A2,
                  tau: A2, R: AM, P: AV, Vw: AV, Vv: AV, Ww: AV, Wv: AV, Aw: AV, Av: AV, Fw: AV, Fv: AV,
                  Sw: AV, Sv: AV):  # fmt: skip
        """``τ = M q̈_r + C q̇_r + G`` of world ``w`` (fixed base): recursions.passivity_torque, line for line."""
        nl = topo.shape[1]
        zero = vec3d(f64(0.0), f64(0.0), f64(0.0))
        R[w, 0] = mat_at(links, w, 0, ROT)
        P[w, 0] = vec_at(links, w, 0, POS)
        Vw[w, 0] = zero
        Vv[w, 0] = zero
        Ww[w, 0] = zero
        Wv[w, 0] = zero
        Aw[w, 0] = zero
        Av[w, 0] = -vec_at(links, w, 0, GRAVITY)  # gravity as an upward acceleration of the base
        for i in range(1, nl):
            a = int(topo[1, i])
            p = int(topo[0, i])
            theta = q[w, a]
            jw, ju = links[w, i, JOINT], links[w, i, JOINT + 1]
            s, c = wp.sin(jw * theta), wp.cos(jw * theta)
            Rp = R[w, p]
            Ri = Rp * mat_at(links, w, i, ROT) * mat33d(c, -s, f64(0.0), s, c, f64(0.0), f64(0.0), f64(0.0), f64(1.0))
            z = vec3d(Ri[0, 2], Ri[1, 2], Ri[2, 2])
            pi = Rp * vec_at(links, w, i, POS) + P[w, p] + z * (ju * theta)
            R[w, i] = Ri
            P[w, i] = pi
            sw = z * jw
            sv = z * ju + wp.cross(pi, sw)
            Sw[w, a] = sw
            Sv[w, a] = sv
            vw = Vw[w, p] + sw * qd[w, a]
            vv = Vv[w, p] + sv * qd[w, a]
            Vw[w, i] = vw
            Vv[w, i] = vv
            Ww[w, i] = Ww[w, p] + sw * qd_r[w, a]
            Wv[w, i] = Wv[w, p] + sv * qd_r[w, a]
            sdw = wp.cross(vw, sw)
            sdv = wp.cross(vv, sw) + wp.cross(vw, sv)
            Aw[w, i] = Aw[w, p] + sdw * qd_r[w, a] + sw * qdd_r[w, a]
            Av[w, i] = Av[w, p] + sdv * qd_r[w, a] + sv * qdd_r[w, a]
        eye = wp.identity(n=3, dtype=f64)
        for i in range(nl):
            Rk, pk = R[w, i], P[w, i]
            m = links[w, i, MASS]
            Rh = Rk * vec_at(links, w, i, MASS + 1)
            h = Rh + pk * m
            J = (Rk * mat_at(links, w, i, MASS + 4) * wp.transpose(Rk) + (eye * wp.dot(pk, pk) - wp.outer(pk, pk)) * m
                 + eye * (f64(2.0) * wp.dot(pk, Rh)) - wp.outer(Rh, pk) - wp.outer(pk, Rh))  # fmt: skip
            tw, tv = Vw[w, i], Vv[w, i]
            fw = J * tw + wp.cross(h, tv)  # Coriolis factor B(V) = (B_ωω, u) (Echeandia & Wensing 2021)
            Bww = (wp.skew(tw) * J - J * wp.skew(tw) - (wp.outer(h, tv) + wp.outer(tv, h) - eye * (f64(2.0) *
                   wp.dot(tv, h))) - wp.skew(fw)) * f64(0.5)  # fmt: skip
            u = tv * m + wp.cross(tw, h)
            aw, av, ww = Aw[w, i], Av[w, i], Ww[w, i]
            Fw[w, i] = J * aw + wp.cross(h, av) + Bww * ww
            Fv[w, i] = av * m - wp.cross(h, aw) - wp.cross(u, ww)
        for i in range(nl - 1, 0, -1):
            col = int(topo[1, i])
            up = int(topo[0, i])
            tau[w, col] = (
                wp.dot(Sw[w, col], Fw[w, i]) + wp.dot(Sv[w, col], Fv[w, i]) + links[w, i, ARMATURE] * qdd_r[w, col]
            )
            Fw[w, up] = Fw[w, up] + Fw[w, i]
            Fv[w, up] = Fv[w, up] + Fv[w, i]

    @wp.func
    def clamp(x: f64, lo: f64, hi: f64) -> f64:
        return wp.min(wp.max(x, lo), hi)

    @wp.func
    def sign(x: f64) -> f64:
        if x > f64(0.0):
            return f64(1.0)
        if x < f64(0.0):
            return f64(-1.0)
        return f64(0.0)

    @wp.kernel
    def physics_law(
        i: int, first: wp.array(dtype=wp.int32), kind: int, g: A1, topo: wp.array2d(dtype=wp.int32), links: A3,
        ctrl_of: wp.array2d(dtype=wp.int32), q_d: A3, qd_d: A3, qdd_d: A3, dist: A2, residual: A2, feedforward: A2,
        tau_max: f64, qpos: wp.array2d(dtype=float), qvel: wp.array2d(dtype=float), theta: A3,
        R: AM, P: AV, Vw: AV, Vv: AV, Ww: AV, Wv: AV, Aw: AV, Av: AV, Fw: AV, Fv: AV, Sw: AV, Sv: AV,
        q: A2, qd: A2, qd_r: A2, qdd_r: A2, tau: A2, zero: A2, s: A2, xi: A2, mu: A2,
        tau_base: A2, ctrl: wp.array2d(dtype=float), qfrc_applied: wp.array2d(dtype=float), sums: A2,
    ):  # fmt: skip
        """Physics step ``i`` of world ``w``: the law, saturation, ``ctrl``, the disturbance, the statistics."""
        w = wp.tid()
        n = q.shape[1]
        for j in range(n):
            q[w, j] = f64(qpos[w, j])
            qd[w, j] = f64(qvel[w, j])
            zero[w, j] = f64(0.0)
        if kind == PD_:
            for j in range(n):
                tau[w, j] = f64(0.0)
            if g[2] > f64(0.5):  # gravity compensation G0(q): the model term at rest
                passivity(w, topo, links, q, zero, zero, zero, tau, R, P, Vw, Vv, Ww, Wv, Aw, Av, Fw, Fv, Sw, Sv)
            for j in range(n):
                tau[w, j] = tau[w, j] + g[0] * (q_d[w, i, j] - q[w, j]) + g[1] * (qd_d[w, i, j] - qd[w, j])
        elif kind == COMPUTED_TORQUE_:
            for j in range(n):
                qdd_r[w, j] = qdd_d[w, i, j] + g[0] * (q_d[w, i, j] - q[w, j]) + g[1] * (qd_d[w, i, j] - qd[w, j])
            passivity(w, topo, links, q, qd, qd, qdd_r, tau, R, P, Vw, Vv, Ww, Wv, Aw, Av, Fw, Fv, Sw, Sv)
        else:  # the fuzzy robust adaptive law (m2r_gym/control/laws.py _adaptive)
            lam, kd, ww_, phi, gamma, theta_max, dt = g[0], g[1], g[2], g[3], g[4], g[5], g[6]
            w_q, w_qd, n_sets = g[7], g[8], int(g[11])
            rules = n_sets * n_sets
            for j in range(n):
                e = q_d[w, i, j] - q[w, j]
                ed = qd_d[w, i, j] - qd[w, j]
                s[w, j] = ed + lam * e
                qd_r[w, j] = qd_d[w, i, j] + lam * e
                qdd_r[w, j] = qdd_d[w, i, j] + lam * ed
                tau[w, j] = f64(0.0)
            if g[9] > f64(0.5):  # model based: M0 q̈_r + C0 q̇_r + G0
                passivity(w, topo, links, q, qd, qd_r, qdd_r, tau, R, P, Vw, Vv, Ww, Wv, Aw, Av, Fw, Fv, Sw, Sv)
            for j in range(n):  # fuzzy basis ξ(q_j, q̇_j), m2r_gym/control/fuzzy.py basis
                x = clamp(q[w, j], g[HEADER_], g[HEADER_ + n_sets - 1])
                xd = clamp(qd[w, j], g[HEADER_ + n_sets], g[HEADER_ + 2 * n_sets - 1])
                sum_a = f64(0.0)
                sum_b = f64(0.0)
                for a in range(n_sets):
                    r = (x - g[HEADER_ + a]) / w_q
                    mu[w, a] = wp.exp(-(r * r))
                    sum_a += mu[w, a]
                for b in range(n_sets):
                    r = (xd - g[HEADER_ + n_sets + b]) / w_qd
                    mu[w, n_sets + b] = wp.exp(-(r * r))
                    sum_b += mu[w, n_sets + b]
                norm = f64(1.0) / (sum_a * sum_b)
                f_hat = f64(0.0)
                for a in range(n_sets):
                    for b in range(n_sets):
                        xi[w, a * n_sets + b] = mu[w, a] * mu[w, n_sets + b] * norm
                        f_hat += theta[w, j, a * n_sets + b] * xi[w, a * n_sets + b]
                sj = s[w, j]
                robust = ww_ * sign(sj)
                if phi > f64(0.0):
                    robust = ww_ * wp.tanh(sj / phi)
                tau[w, j] = tau[w, j] + f_hat + kd * sj + robust
                if g[10] > f64(0.5) and wp.isfinite(sj):
                    norm2 = f64(0.0)
                    for k in range(rules):
                        theta[w, j, k] = theta[w, j, k] + dt * gamma * xi[w, k] * sj
                        norm2 += theta[w, j, k] * theta[w, j, k]
                    if norm2 > theta_max * theta_max:  # projection onto the ball ‖θ_j‖ ≤ θ_max
                        scale = theta_max / wp.sqrt(norm2)
                        for k in range(rules):
                            theta[w, j, k] = theta[w, j, k] * scale
        for j in range(n):  # saturation, residual, feed-forward, statistics (envs/physics.py run_substeps)
            base = clamp(tau[w, j], -tau_max, tau_max)
            tau_base[w, j] = base
            u = clamp(base + residual[w, j] + feedforward[w, j] * sign(qd_d[w, i, j]), -tau_max, tau_max)
            c = ctrl_of[w, j]
            if first[0] == 0 or i > 0:
                du = u - f64(ctrl[w, c])
                sums[w, 3] = sums[w, 3] + du * du
            ctrl[w, c] = float(u)
            e = q_d[w, i, j] - q[w, j]
            ed = qd_d[w, i, j] - qd[w, j]
            sums[w, 0] = sums[w, 0] + e * e
            sums[w, 1] = sums[w, 1] + ed * ed
            sums[w, 2] = sums[w, 2] + u * u
            sums[w, 4] = sums[w, 4] + wp.abs(u * qd[w, j])
            qfrc_applied[w, j] = float(dist[w, i])

    @wp.kernel
    def passivity_rows(topo: wp.array2d(dtype=wp.int32), links: A3, q: A2, qd: A2, qd_r: A2, qdd_r: A2,
                       tau: A2, R: AM, P: AV, Vw: AV, Vv: AV, Ww: AV, Wv: AV, Aw: AV, Av: AV, Fw: AV, Fv: AV,
                       Sw: AV, Sv: AV):  # fmt: skip
        """:func:`passivity` of every row (one thread each)."""
        w = wp.tid()
        passivity(w, topo, links, q, qd, qd_r, qdd_r, tau, R, P, Vw, Vv, Ww, Wv, Aw, Av, Fw, Fv, Sw, Sv)

    return SimpleNamespace(physics_law=physics_law, passivity_rows=passivity_rows)
