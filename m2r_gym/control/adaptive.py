"""The paper's fuzzy robust adaptive controller (docs/paper.md).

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

import numpy as np

from m2r_gym.control.base import Controller
from m2r_gym.control.config import controller_config
from m2r_gym.control.fuzzy import centres
from m2r_gym.control.gains import AdaptiveGains
from m2r_gym.control.laws import ADAPTIVE, ADAPTIVE_HEADER, JOINT_SCALES


class FuzzyRobustAdaptiveController(Controller):
    """The paper's configuration-adaptive controller; one gain set serves every assembly.

    Args:
        gains: :class:`AdaptiveGains` (default: those of :data:`~m2r_gym.control.config.DEFAULT_GAINS`).
        model_based: use the generated nominal ``M0, C0, G0`` (``False``: the model-free variant).
        adapt: update ``θ`` (``False`` freezes the fuzzy compensator, for ablations).
    """

    def __init__(self, gains: AdaptiveGains | None = None, model_based: bool = True, adapt: bool = True) -> None:
        super().__init__()
        self.gains = controller_config().adaptive if gains is None else gains
        self.model_based, self.adapt = bool(model_based), bool(adapt)
        self.name = "adaptive" if model_based else "adaptive_model_free"
        g = self.gains
        self._c_q, self._w_q = centres(g.q_range, g.sets)
        self._c_qd, self._w_qd = centres(g.qd_range, g.sets)

    kind = ADAPTIVE

    @property
    def reference_lead(self) -> float:
        """[s] The gain set's reference lead (:attr:`AdaptiveGains.lead`)."""
        return self.gains.lead

    def _gains_vector(self) -> np.ndarray:
        g = self.gains
        header = [g.lam, g.kd, g.w, g.phi, g.gamma, g.theta_max, self.dt, self._w_q, self._w_qd,
                  float(self.model_based), float(self.adapt), float(g.sets)]  # fmt: skip
        assert len(header) == ADAPTIVE_HEADER
        return np.concatenate([header, self._c_q, self._c_qd, np.ones(JOINT_SCALES * self.dyn.n_joints)])

    @property
    def joint_gain_scales(self) -> np.ndarray:
        """``(n_joints, 4)``: each joint's multipliers of ``Λ, K_D, W, Γ`` (1: the shared gains), a view the law
        reads at every physics step: Track-v0's ``residual="gains"`` schedules them within an episode."""
        n = self.dyn.n_joints
        return self.gains_vector[len(self.gains_vector) - JOINT_SCALES * n :].reshape(n, JOINT_SCALES)

    def _state(self, n: int, nv: int) -> tuple[np.ndarray, np.ndarray]:
        """``θ = 0`` (one row of rule consequents per joint); scratch holds ``s, q̇_r, q̈_r`` (``nv`` each),
        ``ξ, μ``."""
        rules = self.gains.sets**2
        return np.zeros((n, rules)), np.zeros(3 * nv + rules + 2 * self.gains.sets)

    @property
    def s(self) -> np.ndarray:
        """The sliding variable ``s = ė + Λ e`` of the last step."""
        return self.scratch[: self.dyn.n_joints]

    def lyapunov(self, q: np.ndarray, theta_star: np.ndarray | None = None) -> float:
        """``V = ½ sᵀ M(q) s + ½ Σ θ̃ᵢᵀ Γ⁻¹ θ̃ᵢ`` at the last step (``θ̃ = θ* − θ``, ``θ* = 0`` by default)."""
        theta_t = -self.theta if theta_star is None else theta_star - self.theta
        M = self.dyn.mass_matrix(q)
        return float(0.5 * self.s @ M @ self.s + 0.5 * np.sum(theta_t**2) / self.gains.gamma)
