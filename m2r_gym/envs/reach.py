"""``m2r_gym/Reach-v0``: bring the tip of a leaf module to a target point, on a new assembly every episode."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from m2r_gym.envs.base import M2rEnv, stored
from m2r_gym.envs.config import EnvConfig, check_weights
from m2r_gym.sim.plant import terminal_block


@dataclass(frozen=True)
class ReachConfig(EnvConfig):
    """Reach-v0's options: the shared ones (4 s episodes) and the task's (see :class:`ReachEnv`)."""

    episode_seconds: float = 4.0
    distance_weight: float = 1.0
    torque_weight: float = 0.01
    target_range: float = 1.0
    ik_damping: float = 0.05
    max_ik_step: float = 0.05
    success_radius: float = 0.01

    def __post_init__(self) -> None:
        super().__post_init__()
        check_weights(distance_weight=self.distance_weight, torque_weight=self.torque_weight)
        if not 0 < self.target_range < np.pi / 2:
            raise ValueError(f"target_range: expected a value in (0, π/2), got {self.target_range}")
        for name in ("ik_damping", "max_ik_step", "success_radius"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: expected a positive value, got {getattr(self, name)}")


class ReachEnv(M2rEnv):
    """Move the tip of a randomly chosen leaf module to a random reachable target (fixed base).

    The tip is the centre of the leaf's free face opposite its mate (``C1`` when the leaf hangs by a
    passive face, ``C3`` when it hangs by its ``C1``); leaves whose tip no joint can move are skipped.

    The base policy is damped-least-squares IK: each agent step moves the joint reference
    ``q_ref ← q_ref + clip(J⁺_λ (x* − x(q_ref)), ±max_ik_step)`` with ``J⁺_λ = Jᵀ (J Jᵀ + λ² 1)⁻¹`` the
    damped pseudo-inverse of the tip's position Jacobian, and the base controller tracks ``q_ref``
    (interpolated over the physics steps). The agent's residual adds to the base torque, as in Track-v0.

    **Action** — as Track-v0: ``Box(-1, 1, (max_dof,))``, ``τ = τ_base + residual_scale · τ_max · a``;
    out-of-range values clipped, NaN/inf/wrong shape a ``ValueError``.

    **Observation** — as Track-v0 (``joints``, ``mask``, ``joint_module``, ``morphology``), with ``task`` of
    shape ``(9,)``: target position, tip position and their difference, in metres, in the base frame.

    **Reward** — ``−(w_dist · ‖x − x*‖ / 0.1 m + w_torque · mean((τ/τ_max)²))`` at the end of the agent step;
    the terms are in ``info`` with ``distance`` and ``success`` (``distance < success_radius``).
    A target is drawn by putting the joints at random angles within ``±target_range`` and taking the
    tip's position there, so it is always reachable.

    **Arguments** (besides those of :class:`~m2r_gym.envs.base.M2rEnv`; ``episode_seconds`` defaults to 4):

    ==================== ========== ===================================================================
    argument             default    meaning
    ==================== ========== ===================================================================
    ``distance_weight``  ``1.0``    weight of the distance term
    ``torque_weight``    ``0.01``   weight of the torque term
    ``target_range``     ``1.0``    joint angles that define a target lie in ``±target_range`` [rad]
    ``ik_damping``       ``0.05``   ``λ`` of the damped pseudo-inverse [m]
    ``max_ik_step``      ``0.05``   largest reference change per agent step and joint [rad]
    ``success_radius``   ``0.01``   ``success`` when the tip is this close to the target [m]
    ==================== ========== ===================================================================
    """

    Config = ReachConfig
    task_dim = 9
    reward_terms = ("distance", "torque")

    def _start_task(self) -> None:
        rng = self.np_random
        # the tip: the face centre opposite the leaf's mate (C1 on its outer Ub, C3 on its outer Ua)
        tips = [f"m{m}_c1" if terminal_block(self.sim.assembly, self.params.d, m).endswith("_b") else f"m{m}_c3"
                for m in self.sim.assembly.leaves]  # fmt: skip
        zero = np.zeros(self.n_dof)
        movable = [t for t in tips if np.abs(self.sim.dynamics.jacobian(zero, t, kind="body")[3:]).max() > 1e-9]
        self._tip = tips[int(rng.integers(len(tips)))] if not movable else movable[int(rng.integers(len(movable)))]
        q_star = rng.uniform(-self.config.target_range, self.config.target_range, self.n_dof)
        self._target = self.sim.dynamics.frame_pose(q_star, self._tip)[:3, 3]
        self._tip_cache = (None, None)
        self._q_ref = np.zeros(self.n_dof)
        self._q_prev = self._q_ref.copy()
        self._q_d, self._qd_d = self._q_ref.copy(), np.zeros(self.n_dof)

    def _tip_now(self) -> np.ndarray:
        """The tip's position at the current state, computed once per agent step (reward and observation).

        It is the plant's own: MuJoCo's kinematics of the whole state, its connector site, so with compliant
        mates (whose hidden hinges deflect) the reward and the observation see where the tip really is. On
        rigid mates it equals the nominal kinematics at the joint angles (tested)."""
        if self._tip_cache[0] != self.t:
            sim = self.sim
            mujoco.mj_kinematics(sim.model, sim.data)  # mj_step recomputes the kinematics it overwrites
            self._tip_cache = (self.t, sim.data.site(self._tip).xpos.copy())
        return self._tip_cache[1]

    def _ik_step(self) -> None:
        """One damped-least-squares step of the reference towards the target."""
        q = self._q_ref
        T = self.sim.dynamics.frame_pose(q, self._tip)
        J = T[:3, :3] @ self.sim.dynamics.jacobian(q, self._tip, kind="body")[3:]  # tip velocity, world axes
        err = self._target - T[:3, 3]
        cfg = self.config
        dq = J.T @ np.linalg.solve(J @ J.T + cfg.ik_damping**2 * np.eye(3), err)
        dq = np.clip(dq, -cfg.max_ik_step, cfg.max_ik_step)
        self._q_prev = q
        self._q_ref = np.clip(q + dq, -0.95 * self.params.q_limit, 0.95 * self.params.q_limit)

    def _references(self, times: np.ndarray, out: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """``q_ref`` after an IK step, reached linearly over the agent step."""
        self._ik_step()
        frac = (np.arange(1, times.shape[0] + 1) / times.shape[0])[:, None]
        q = self._q_prev[None] + frac * (self._q_ref - self._q_prev)[None]
        qd = np.repeat(((self._q_ref - self._q_prev) / self.dt)[None], times.shape[0], axis=0)
        return stored(out, q, qd, np.zeros_like(q))

    def _reward(self, stats: dict[str, float]) -> tuple[float, dict[str, float]]:
        distance = float(np.linalg.norm(self._tip_now() - self._target))
        cfg = self.config
        terms = {"reward_distance": -cfg.distance_weight * distance / 0.1,
                 "reward_torque": -cfg.torque_weight * stats["mse_torque"]}  # fmt: skip
        return sum(terms.values()), {**terms, "distance": distance, "success": distance < cfg.success_radius,
                                     "rms_error": float(np.sqrt(stats["mse_error"]))}  # fmt: skip

    def _render_markers(self) -> tuple[np.ndarray, ...]:
        """The target, drawn as a translucent magenta sphere (the small green one is the payload)."""
        return (self._target,)

    def _task_observation(self) -> np.ndarray:
        tip = self._tip_now()
        return np.concatenate([self._target, tip, self._target - tip])
