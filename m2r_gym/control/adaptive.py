"""The paper's fuzzy robust adaptive controller (SPEC §6).

    e = q_d − q,   s = ė + Λ e,   q̇_r = q̇_d + Λ e,   q̈_r = q̈_d + Λ ė
    τ = M0 q̈_r + C0 q̇_r + G0 + f̂(x | θ) + K_D s + W tanh(s / ϕ)
    f̂_i = θ_iᵀ ξ(x_i),   θ̇_i = Γ ξ(x_i) s_i,   projected onto ‖θ_i‖ ≤ θ_max

``M0, C0, G0`` come from the generated equations of the nominal assembly; the fuzzy term learns what
they miss (friction, disturbance, payload, parameter errors). With ``V = ½ sᵀ M s + ½ Σ θ̃ᵢᵀ Γ⁻¹ θ̃ᵢ``
and ``Ṁ − 2C`` skew-symmetric, ``V̇ ≤ −sᵀ K_D s`` whenever ``W`` bounds the approximation error
(``ϕ = 0``); the boundary layer ``ϕ > 0`` trades that for uniform ultimate boundedness without
chattering. ``model_based=False`` is the model-free variant ``M0 = C0 = G0 = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from m2r_gym.control.base import Controller
from m2r_gym.control.fuzzy import basis, centres
from m2r_gym.dynamics import GeneratedDynamics
from m2r_gym.dynamics import kernels as K


@dataclass(frozen=True)
class AdaptiveGains:
    """Gains of :class:`FuzzyRobustAdaptiveController` (the ``adaptive`` section of ``configs/controller.yaml``)."""

    lam: float
    kd: float
    w: float
    phi: float
    gamma: float
    theta_max: float
    sets: int
    q_range: float
    qd_range: float

    def __post_init__(self) -> None:
        for name in ("lam", "kd", "gamma", "theta_max", "q_range", "qd_range"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be positive, got {getattr(self, name)}")
        for name in ("w", "phi"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: must be non-negative, got {getattr(self, name)}")
        if self.sets < 2:
            raise ValueError(f"sets: need at least 2 fuzzy sets per input, got {self.sets}")


@njit(cache=True, error_model="numpy")
def _law(topo, links, consts, out, ws, q, qd, q_d, qd_d, qdd_d, theta, g, c_q, c_qd, xi, s, tau):
    """One step of the control law and of the adaptation; ``g`` packs the scalar gains (see ``_gains``)."""
    lam, kd, w, phi, gamma, theta_max, dt, w_q, w_qd, model_based, adapt = g
    n = q.shape[0]
    qd_r = np.empty(n)
    qdd_r = np.empty(n)
    for i in range(n):
        e, ed = q_d[i] - q[i], qd_d[i] - qd[i]
        s[i] = ed + lam * e
        qd_r[i] = qd_d[i] + lam * e
        qdd_r[i] = qdd_d[i] + lam * ed
        tau[i] = 0.0
    if model_based > 0.5:
        K.terms(topo, links, consts, q, qd, K.WANT_M | K.WANT_C | K.WANT_G, out, ws)
        M = out[: n * n].reshape((n, n))
        C = out[n * n : 2 * n * n].reshape((n, n))
        for i in range(n):
            acc = out[2 * n * n + i]  # G0
            for j in range(n):
                acc += M[i, j] * qdd_r[j] + C[i, j] * qd_r[j]
            tau[i] = acc
    for i in range(n):
        basis(q[i], qd[i], c_q, c_qd, w_q, w_qd, xi)
        f_hat = 0.0
        for k in range(xi.shape[0]):
            f_hat += theta[i, k] * xi[k]
        robust = w * (np.tanh(s[i] / phi) if phi > 0 else np.sign(s[i]))
        tau[i] += f_hat + kd * s[i] + robust
        if adapt > 0.5 and np.isfinite(s[i]):
            norm2 = 0.0
            for k in range(xi.shape[0]):
                theta[i, k] += dt * gamma * xi[k] * s[i]
                norm2 += theta[i, k] * theta[i, k]
            if norm2 > theta_max * theta_max:  # projection onto the ball ‖θ_i‖ ≤ θ_max
                scale = theta_max / np.sqrt(norm2)
                for k in range(xi.shape[0]):
                    theta[i, k] *= scale


class FuzzyRobustAdaptiveController(Controller):
    """The paper's configuration-adaptive controller; one gain set serves every assembly.

    Args:
        gains: :class:`AdaptiveGains` (default: ``configs/controller.yaml``).
        model_based: use the generated nominal ``M0, C0, G0`` (``False``: the model-free variant).
        adapt: update ``θ`` (``False`` freezes the fuzzy compensator, for ablations).
    """

    def __init__(self, gains: AdaptiveGains | None = None, model_based: bool = True, adapt: bool = True) -> None:
        super().__init__()
        from m2r_gym.control.config import controller_config

        self.gains = controller_config().adaptive if gains is None else gains
        self.model_based, self.adapt = bool(model_based), bool(adapt)
        self.name = "adaptive" if model_based else "adaptive_model_free"
        g = self.gains
        self._c_q, self._w_q = centres(g.q_range, g.sets)
        self._c_qd, self._w_qd = centres(g.qd_range, g.sets)
        self._xi = np.zeros(g.sets * g.sets)

    def reset(self, dyn: GeneratedDynamics, dt: float) -> None:
        """New nominal model; ``θ = 0``, ``s = 0``."""
        super().reset(dyn, dt)
        g = self.gains
        self.theta = np.zeros((dyn.nv, g.sets * g.sets))
        self.s = np.zeros(dyn.nv)
        self._tau = np.zeros(dyn.nv)
        self._g = np.array([g.lam, g.kd, g.w, g.phi, g.gamma, g.theta_max, dt, self._w_q, self._w_qd,
                            float(self.model_based), float(self.adapt)])  # fmt: skip

    def _law(self, t, q, qd, q_d, qd_d, qdd_d):
        topo, links, consts = self.dyn._kernel_model
        d = self.data
        _law(topo, links, consts, d.out, d.ws, q, qd, q_d, qd_d, qdd_d, self.theta, self._g,
             self._c_q, self._c_qd, self._xi, self.s, self._tau)  # fmt: skip
        return self._tau.copy()

    def lyapunov(self, q: np.ndarray, theta_star: np.ndarray | None = None) -> float:
        """``V = ½ sᵀ M(q) s + ½ Σ θ̃ᵢᵀ Γ⁻¹ θ̃ᵢ`` at the last step (``θ̃ = θ* − θ``, ``θ* = 0`` by default)."""
        theta_t = -self.theta if theta_star is None else theta_star - self.theta
        M = self.dyn.mass_matrix(q)
        return float(0.5 * self.s @ M @ self.s + 0.5 * np.sum(theta_t**2) / self.gains.gamma)
