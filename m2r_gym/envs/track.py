"""``m2r_gym/Track-v0``: joint-trajectory tracking on a new random assembly every episode."""

from __future__ import annotations

import numpy as np
from numba import njit

from m2r_gym.envs.base import M2rEnv, check_range


class TrackEnv(M2rEnv):
    """Track sums of sinusoids on every joint of a random fixed-base assembly, under unknown friction,
    disturbance and payload, with the analytic controller as base policy (residual RL) or alone (pure RL).

    **Action** — ``Box(-1, 1, (max_dof,))``: joint ``i`` gets ``τ_base,i + residual_scale · τ_max · a_i``
    (pure RL: ``base_controller=None``, ``residual_scale`` 1 by default). With ``friction_feedforward=True``
    it is ``Box(-1, 1, (2·max_dof,))`` and the second half ``f`` adds ``residual_scale · τ_max · f_i ·
    sign(q̇_d,i(t))`` at every physics step: a learned friction feed-forward that switches with the
    reference velocity at 1 kHz, not at the agent's rate (``baselines/error_budget.py``). Padding slots are ignored;
    values outside [-1, 1] are clipped; NaN, inf or a wrong shape raise ``ValueError``. ``a = 0`` is the
    analytic baseline (:class:`~m2r_gym.envs.base.AnalyticBaseline`).

    **Observation** (``obs_mode="dict"``; ``"flat"`` concatenates the same arrays in this order):

    ============== ============================ ==========================================================
    key            shape                        content
    ============== ============================ ==========================================================
    ``joints``     ``(max_dof, 6)``             q, q̇, q_d, q̇_d, q_d − q, τ_base/τ_max per joint slot
    ``mask``       ``(max_dof,)``               1 for the assembly's joints, 0 for padding
    ``morphology`` ``(max_modules, 17)``        per module: parent-edge way one-hot (12), reversed, parent
                                                slot, depth (both / (max_modules − 1)), locked, present
    ``task``       ``(3,)``                     episode time / duration, sin and cos of 2π·0.25·t
    ============== ============================ ==========================================================

    **Reward** — ``−(w_track·c_track + w_vel·c_vel + w_torque·c_torque)``, costs averaged over the
    physics steps of the agent step: ``c_track = mean(e²)/(0.01 rad)²``, ``c_vel = mean(ė²)/(0.1 rad/s)²``,
    ``c_torque = mean((τ/τ_max)²)``. Each weighted term is in ``info`` (``reward_tracking``, ...), with
    ``rms_error``. Unstable physics (NaN, ``|q̇| > 100 rad/s``) ends the episode with
    ``info["unstable"] = True`` and reward −10.

    **Episode** — ``episode_seconds`` (default 10 s, 500 agent steps at 50 Hz), then truncated.

    References are redrawn (up to ``reference_tries`` times) until they keep the assembly out of
    self-contact at 41 sampled times: a reference through the robot's own body is no tracking task.

    Randomised per episode (uniform over the given ranges): reference amplitude and frequencies,
    Coulomb and viscous friction, sinusoidal disturbance, payload on the terminal module; module masses
    scaled by U(1 ± mass_spread). With ``reconfigure_prob > 0`` a locked payload module is attached to
    or detached from a free connector mid-episode (at most ``max_attached``), the model is recompiled
    keeping the state, and the controller and morphology observation follow.
    """

    task_dim = 3
    reward_terms = ("tracking", "velocity", "torque")

    def __init__(
        self,
        tracking_weight: float = 1.0,
        velocity_weight: float = 0.1,
        torque_weight: float = 0.01,
        amplitude_range: tuple[float, float] = (0.2, 0.6),
        frequency_range: tuple[float, float] = (0.1, 0.5),
        n_sines: int = 2,
        reference_tries: int = 20,
        **kwargs,
    ) -> None:
        for name, r in (("amplitude_range", amplitude_range), ("frequency_range", frequency_range)):
            check_range(name, r)
        if amplitude_range[1] >= np.pi / 2:
            raise ValueError(f"amplitude_range: references must stay inside the joint limits, got {amplitude_range}")
        if n_sines < 1:
            raise ValueError(f"n_sines: expected at least 1, got {n_sines}")
        if reference_tries < 1:
            raise ValueError(f"reference_tries: expected at least 1, got {reference_tries}")
        self.reference_tries = int(reference_tries)
        for name, w in (("tracking_weight", tracking_weight), ("velocity_weight", velocity_weight),
                        ("torque_weight", torque_weight)):  # fmt: skip
            if not w >= 0:
                raise ValueError(f"{name}: expected a non-negative weight, got {w}")
        self.weights = {"tracking": tracking_weight, "velocity": velocity_weight, "torque": torque_weight}
        self.amplitude_range, self.frequency_range, self.n_sines = amplitude_range, frequency_range, int(n_sines)
        super().__init__(**kwargs)

    def _start_task(self) -> None:
        rng = self.np_random
        shape = (self.n_dof, self.n_sines)
        for _ in range(self.reference_tries):
            split = rng.dirichlet(np.ones(self.n_sines), size=self.n_dof)  # amplitudes sum to the joint's budget
            self._amp = split * rng.uniform(*self.amplitude_range, size=(self.n_dof, 1))
            self._omega = 2 * np.pi * rng.uniform(*self.frequency_range, size=shape)
            self._phase = rng.uniform(0, 2 * np.pi, size=shape)
            if self._reference_is_collision_free():
                break
        # start on the reference, at rest on the reference's initial angle
        q0, qd0, _ = self._references(np.zeros(1))
        self.data.qpos[: self.n_dof] = q0[0]
        self._q_d, self._qd_d = q0[0], qd0[0]

    def _reference_is_collision_free(self, samples: int = 41) -> bool:
        """Whether the reference keeps the assembly out of self-contact (kinematically, at ``samples`` times)."""
        import mujoco

        data = self.data  # at rest before the episode: its positions are set again right after
        for q in self._references(np.linspace(0.0, self.episode_seconds, samples))[0]:
            data.qpos[: self.n_dof] = q
            mujoco.mj_fwdPosition(self.model, data)
            if data.ncon:
                return False
        return True

    def _references(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``q_d,i(t) = Σ_k a_ik sin(ω_ik t + φ_ik)`` and its derivatives, for each time in ``times``."""
        out = np.empty((3, times.shape[0], self.n_dof))
        _sum_of_sines(self._amp, self._omega, self._phase, times, out)
        return out[0], out[1], out[2]

    def _reward(self, stats: dict[str, float]) -> tuple[float, dict[str, float]]:
        costs = {"tracking": stats["mse_error"] / 0.01**2, "velocity": stats["mse_velocity_error"] / 0.1**2,
                 "torque": stats["mse_torque"]}  # fmt: skip
        terms = {f"reward_{k}": -self.weights[k] * v for k, v in costs.items()}
        return sum(terms.values()), {**terms, "rms_error": float(np.sqrt(stats["mse_error"]))}

    def _task_observation(self) -> np.ndarray:
        w = 2 * np.pi * 0.25 * self.t
        return np.array([self.t / self.episode_seconds, np.sin(w), np.cos(w)])


@njit(cache=True)
def _sum_of_sines(amp, omega, phase, times, out):
    for t in range(times.shape[0]):
        for i in range(amp.shape[0]):
            q = qd = qdd = 0.0
            for k in range(amp.shape[1]):
                arg = omega[i, k] * times[t] + phase[i, k]
                s, c = np.sin(arg), np.cos(arg)
                q += amp[i, k] * s
                qd += amp[i, k] * omega[i, k] * c
                qdd -= amp[i, k] * omega[i, k] ** 2 * s
            out[0, t, i], out[1, t, i], out[2, t, i] = q, qd, qdd
