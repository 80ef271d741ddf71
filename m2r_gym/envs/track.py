"""``m2r_gym/Track-v0``: joint-trajectory tracking on a new random assembly every episode."""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import ClassVar

import mujoco
import numpy as np
from numba import njit

from m2r_gym.envs.base import M2rEnv
from m2r_gym.envs.config import TIME_TOLERANCE, EnvConfig, check_range, check_weights, option
from m2r_gym.envs.reconfigure import joint_map
from m2r_gym.envs.sim import Sim

ADAPTIVE_BASES = ("adaptive", "adaptive_model_free")  # the laws with gains residual="gains" can schedule
EVENT_SECONDS = 0.2  # [s] decay time of the event feature of the observation
CLEARANCE_STEP = 0.05  # [s] between the reference's samples at which an attached module is checked for contact
SWING_SAMPLES = 5  # angles at which a joint that appears with an attached module is checked, per sample


@dataclass(frozen=True)
class TrackConfig(EnvConfig):
    """Track-v0's options: the shared ones and the task's (see :class:`TrackEnv`)."""

    tracking_weight: float = 1.0
    velocity_weight: float = 0.1
    torque_weight: float = 0.01
    amplitude_range: tuple[float, float] = (0.2, 0.6)
    frequency_range: tuple[float, float] = (0.1, 0.5)
    n_sines: int = 2
    reference_tries: int = 20
    lead_scale: float = option(0.005, "action")
    gain_octaves: float = option(1.0, "action")
    event_features: bool = option(False, "action", "observation")

    residuals: ClassVar[tuple[str, ...]] = ("torque", "reference", "gains")

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.residual == "gains" and self.base_controller not in ADAPTIVE_BASES:
            raise ValueError(f"residual='gains': schedules the adaptive law's gains; base_controller must be one of "
                             f"{ADAPTIVE_BASES}, got {self.base_controller!r}")  # fmt: skip
        if not 0.0 < self.lead_scale <= 0.1:
            raise ValueError(f"lead_scale: expected a time in (0, 0.1] s, got {self.lead_scale}")
        if not 0.0 < self.gain_octaves <= 4.0:
            raise ValueError(f"gain_octaves: expected octaves in (0, 4], got {self.gain_octaves}")
        if not isinstance(self.event_features, (bool, np.bool_)):
            raise ValueError(f"event_features: expected True or False, got {self.event_features!r}")
        check_weights(tracking_weight=self.tracking_weight, velocity_weight=self.velocity_weight,
                      torque_weight=self.torque_weight)  # fmt: skip
        for name in ("amplitude_range", "frequency_range"):
            check_range(name, getattr(self, name))
        if self.amplitude_range[1] >= np.pi / 2:
            raise ValueError(f"amplitude_range: references must stay inside the joint limits (π/2), "
                             f"got {self.amplitude_range}")  # fmt: skip
        if not isinstance(self.n_sines, (int, np.integer)) or self.n_sines < 1:
            raise ValueError(f"n_sines: expected an integer of at least 1, got {self.n_sines!r}")
        if not isinstance(self.reference_tries, (int, np.integer)) or self.reference_tries < 1:
            raise ValueError(f"reference_tries: expected an integer of at least 1, got {self.reference_tries!r}")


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

    Actions that reach the 1 kHz loop, where the error is made (``residual``, over a base controller):

    * ``"reference"`` — ``Box(-1, 1, (2·max_dof,))``: per joint a shift ``reference_scale · a_i`` [rad] and a lead
      ``lead_scale · b_i`` [s] of the reference the base controller tracks, ``q_d,i(t + lead_i) + shift_i``
      (derivatives included), both moving linearly over the agent step's physics steps. The error, the reward
      and the observation stay on the task's reference ``q_d(t)``.
    * ``"gains"`` — ``Box(-1, 1, (4·max_dof,))``: per joint the multipliers ``2^(gain_octaves · a)`` of the
      adaptive law's ``Λ, K_D, W, Γ`` (four blocks of ``max_dof``), held through the agent step: gain scheduling
      within the episode, around an event say.

    Both are the base controller under the zero action, bit for bit; the torque stays the base controller's.

    **Observation** (``obs_mode="dict"``; ``"flat"`` concatenates the same arrays in this order):

    ================ ============================ ==========================================================
    key              shape                        content
    ================ ============================ ==========================================================
    ``joints``       ``(max_dof, 6)``             q, q̇, q_d, q̇_d, q_d − q, τ_base/τ_max per joint slot
    ``mask``         ``(max_dof,)``               1 for the assembly's joints, 0 for padding
    ``joint_module`` ``(max_dof,)``               the module slot of each joint (−1 for padding): which
                                                  ``morphology`` row a ``joints`` row belongs to
    ``morphology``   ``(max_modules, 17)``        per module: parent-edge way one-hot (12), reversed, parent
                                                  slot, depth (both / (max_modules − 1)), locked, present
    ``task``         ``(3,)``                     episode time / duration, sin and cos of 2π·0.25·t; with
                     (``(5,)``)                   ``event_features``: ``exp(−Δt / 0.2 s)`` since the last
                                                  reconfiguration event and its sign (+1 attach, −1 detach;
                                                  both 0 before any)
    ================ ============================ ==========================================================

    **Reward** — ``−(w_track·c_track + w_vel·c_vel + w_torque·c_torque)``, costs averaged over the
    physics steps of the agent step: ``c_track = mean(e²)/(0.01 rad)²``, ``c_vel = mean(ė²)/(0.1 rad/s)²``,
    ``c_torque = mean((τ/τ_max)²)``. Each weighted term is in ``info`` (``reward_tracking``, ...), with
    ``rms_error``. Unstable physics (see :class:`~m2r_gym.envs.base.M2rEnv`) ends the episode with
    ``info["unstable"] = True`` and reward ``−unstable_penalty``.

    **Episode** — ``episode_seconds`` (default 10 s, 500 agent steps at 50 Hz), then truncated.

    **Arguments** (besides those of :class:`~m2r_gym.envs.base.M2rEnv`):

    ==================== ================ ==============================================================
    argument             default          meaning
    ==================== ================ ==============================================================
    ``tracking_weight``  ``1.0``          weight of ``c_track``
    ``velocity_weight``  ``0.1``          weight of ``c_vel``
    ``torque_weight``    ``0.01``         weight of ``c_torque``
    ``amplitude_range``  ``(0.2, 0.6)``   each joint's total reference amplitude [rad] (below π/2)
    ``frequency_range``  ``(0.1, 0.5)``   frequency of each sinusoid [Hz]
    ``n_sines``          ``2``            sinusoids per joint
    ``reference_tries``  ``20``           draws of a collision-free reference before taking the last
    ``residual``         ``"torque"``     ``"torque"``, ``"reference"`` or ``"gains"``: what the action changes
    ``reference_scale``  ``0.005``        [rad]: the largest reference shift of ``residual="reference"``
    ``lead_scale``       ``0.005``        [s]: the largest reference lead (or lag) of ``residual="reference"``
    ``gain_octaves``     ``1.0``          [octaves]: the largest gain change of ``residual="gains"``
    ``event_features``   ``False``        add the last event's recency and sign to ``task``
    ==================== ================ ==============================================================

    References are redrawn (up to ``reference_tries`` times) until they keep the assembly out of
    self-contact at 41 sampled times: a reference through the robot's own body is no tracking task.

    Randomised per episode (uniform over the given ranges): reference amplitude and frequencies,
    Coulomb and viscous friction, sinusoidal disturbance, payload on the terminal module; module masses
    scaled by U(1 ± mass_spread). With ``reconfigure_prob > 0`` a locked payload module is attached to
    or detached from a free connector mid-episode (at most ``max_attached``), the model is recompiled
    keeping the state, and the controller and morphology observation follow.
    """

    Config = TrackConfig
    joint_events = True
    leads_references = True
    reward_terms = ("tracking", "velocity", "torque")

    @property
    def task_dim(self) -> int:
        """The ``task`` observation's size: the clock's 3, and the event features' 2 with ``event_features``."""
        return 5 if self.config.event_features else 3

    def _action_size(self) -> int:
        blocks = {"reference": 2, "gains": 4}  # per joint slot: shift and lead; the multipliers of Λ, K_D, W, Γ
        return self.max_dof * blocks[self.config.residual] if self.config.residual in blocks else super()._action_size()

    def _take_action(self, c: np.ndarray) -> None:
        cfg, n, slots = self.config, self.n_dof, self.max_dof
        if cfg.residual == "reference":
            self._shift_prev, self._shift = self._shift, cfg.reference_scale * c[:n]
            self._lead_prev, self._lead = self._lead, cfg.lead_scale * c[slots : slots + n]
            return
        scales = self.controller.joint_gain_scales
        for k in range(scales.shape[1]):
            scales[:, k] = 2.0 ** (cfg.gain_octaves * c[k * slots : k * slots + n])

    @property
    def _moves_references(self) -> bool:
        return self.config.residual == "reference" or self._law_lead != 0.0

    def _move_references(self, times: np.ndarray, refs: np.ndarray) -> None:
        """``q_d(t + lead) + shift`` and its derivatives, the action's lead and shift moving linearly over the
        step; the law's own lead gain (:attr:`~m2r_gym.control.AdaptiveGains.lead`) added to the lead."""
        frac = (np.arange(1, times.shape[0] + 1) / times.shape[0])[:, None]
        lead = self._law_lead + self._lead_prev + frac * (self._lead - self._lead_prev)
        lead_rate, shift_rate = (self._lead - self._lead_prev) / self.dt, (self._shift - self._shift_prev) / self.dt
        _sum_of_sines(self._amp, self._omega, self._phase, self._offset, times[:, None] + lead, refs)
        refs[0] += self._shift_prev + frac * (self._shift - self._shift_prev)
        refs[1] = refs[1] * (1.0 + lead_rate) + shift_rate
        refs[2] *= (1.0 + lead_rate) ** 2

    def _start_task(self) -> None:
        rng, cfg = self.np_random, self.config
        shape = (self.n_dof, cfg.n_sines)
        self._shift = self._shift_prev = self._lead = self._lead_prev = np.zeros(self.n_dof)
        self._event = (-np.inf, 0.0)  # the last reconfiguration event's time and sign
        self._offset = np.zeros(self.n_dof)
        for _ in range(cfg.reference_tries):
            split = rng.dirichlet(np.ones(cfg.n_sines), size=self.n_dof)  # amplitudes sum to the joint's budget
            self._amp = split * rng.uniform(*cfg.amplitude_range, size=(self.n_dof, 1))
            self._omega = 2 * np.pi * rng.uniform(*cfg.frequency_range, size=shape)
            self._phase = rng.uniform(0, 2 * np.pi, size=shape)
            if self._reference_is_collision_free():
                break
        # start on the reference, at rest on the reference's initial angle
        q0, qd0, _ = self._references(np.zeros(1))
        self.sim.set_q(q0[0])
        self._q_d, self._qd_d = q0[0], qd0[0]

    def _reference_is_collision_free(self, samples: int = 41) -> bool:
        """Whether the reference keeps the assembly out of self-contact (kinematically, at ``samples`` times)."""
        sim = self.sim  # at rest before the episode: its positions are set again right after
        for q in self._references(np.linspace(0.0, self.config.episode_seconds, samples))[0]:
            sim.set_q(q)
            mujoco.mj_fwdPosition(sim.model, sim.data)
            if sim.data.ncon:
                return False
        return True

    def _references(self, times: np.ndarray, out: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """``q_d,i(t) = c_i + Σ_k a_ik sin(ω_ik t + φ_ik)`` and its derivatives, for each time in ``times``
        (``c_i = 0`` but for a joint that appeared mid-episode)."""
        if out is None:
            out = np.empty((3, times.shape[0], self.n_dof))
        _sum_of_sines(self._amp, self._omega, self._phase, self._offset, np.repeat(times[:, None], self.n_dof, 1), out)
        return out[0], out[1], out[2]

    def _remap_task(self, keep: list[int | None], rng: np.random.Generator) -> None:
        """A kept joint keeps its reference; a joint that appeared at time ``t_e`` at angle ``q_e`` follows
        ``q_e ± Σ_k a_k (1 − cos(ω_k (t − t_e)))``: from its current angle at rest, as smooth as the others,
        inside the joint limits."""
        cfg, t_e, q = self.config, self.t, self.sim.q
        rows = [None if k is None else (self._amp[k], self._omega[k], self._phase[k], self._offset[k]) for k in keep]
        for i, k in enumerate(keep):
            if k is None:
                a = rng.dirichlet(np.ones(cfg.n_sines)) * min(rng.uniform(*cfg.amplitude_range), self._room(q[i]))
                a *= -1.0 if q[i] > 0 else 1.0  # swing towards the middle of the range
                omega = 2 * np.pi * rng.uniform(*cfg.frequency_range, size=cfg.n_sines)
                rows[i] = (a, omega, -omega * t_e - np.pi / 2, q[i] + a.sum())
        self._amp, self._omega, self._phase = (np.array([r[j] for r in rows]) for j in range(3))
        self._offset = np.array([r[3] for r in rows])
        # the reference's shift and lead follow their joints; a new joint's start at 0
        self._shift, self._shift_prev, self._lead, self._lead_prev = (
            np.array([x[k] if k is not None else 0.0 for k in keep])
            for x in (self._shift, self._shift_prev, self._lead, self._lead_prev))  # fmt: skip

    def _room(self, q: float) -> float:
        """[rad] the largest ``Σ_k a_k`` of a joint that appeared at angle ``q``: its reference's full swing
        ``2Σa``, towards the middle of the range, stays inside 95 % of the joint limits."""
        return max(0.0, (0.95 * self.params.q_limit - abs(q)) / 2)

    def _stays_clear(self, sim: Sim, module: int) -> bool:
        """Whether ``module``, just attached in ``sim``, stays out of contact with the robot, the floor and a
        table along the rest of the episode's reference (kinematically, every ``CLEARANCE_STEP``), as the reset
        checks self-contact; a joint that appears with it is checked at every angle its reference can reach
        (``SWING_SAMPLES`` of them, from its angle now to its full swing)."""
        d = sim.data
        saved = d.qpos.copy()
        try:
            return not any(sim.contacts_of(module) for _ in self._reference_poses(sim))
        finally:
            d.qpos[:] = saved
            mujoco.mj_forward(sim.model, d)

    def _reference_poses(self, sim: Sim) -> Iterator[None]:
        """Put ``sim`` (kinematically: ``mj_fwdPosition``) at each pose of :meth:`_stays_clear`'s check in turn:
        the kept joints on the rest of the reference, a new joint at each of its ``SWING_SAMPLES`` angles."""
        times = np.arange(self.t, self.config.episode_seconds + TIME_TOLERANCE, CLEARANCE_STEP)
        keep = joint_map(self.sim.dynamics.dof_modules, sim.dynamics.dof_modules)
        q = sim.q.copy()
        old = [i for i, k in enumerate(keep) if k is not None]
        new = [i for i, k in enumerate(keep) if k is None]
        swings = [q[i] + (-1.0 if q[i] > 0 else 1.0) * 2 * min(self.config.amplitude_range[1], self._room(q[i]))
                  * np.linspace(0.0, 1.0, SWING_SAMPLES) for i in new]  # fmt: skip
        for row in self._references(times)[0]:
            q[old] = row[[keep[i] for i in old]]
            for angles in itertools.product(*swings):
                q[new] = angles
                sim.set_q(q)
                mujoco.mj_fwdPosition(sim.model, sim.data)
                yield

    def _after_reconfiguration(self, sim: Sim, rng: np.random.Generator) -> None:
        attached = sim.assembly.n_modules > self.sim.assembly.n_modules
        super()._after_reconfiguration(sim, rng)
        self._event = (self.t, 1.0 if attached else -1.0)

    def _reward(self, stats: dict[str, float]) -> tuple[float, dict[str, float]]:
        cfg = self.config
        terms = {"reward_tracking": -cfg.tracking_weight * (stats["mse_error"] / 0.01**2),
                 "reward_velocity": -cfg.velocity_weight * (stats["mse_velocity_error"] / 0.1**2),
                 "reward_torque": -cfg.torque_weight * stats["mse_torque"]}  # fmt: skip
        return sum(terms.values()), {**terms, "rms_error": math.sqrt(stats["mse_error"])}

    def _task_observation(self) -> np.ndarray:
        w = 2 * math.pi * 0.25 * self.t
        clock = [self.t / self.config.episode_seconds, math.sin(w), math.cos(w)]
        if not self.config.event_features:
            return np.array(clock)
        t_event, sign = self._event
        return np.array([*clock, math.exp(-(self.t - t_event) / EVENT_SECONDS), sign])


@njit(cache=True)
def _sum_of_sines(amp, omega, phase, offset, times, out):
    """Joint ``i``'s sum of sines and its derivatives at ``times[t, i]`` (a time per step and joint), into
    ``out[:, t, i]``."""
    for t in range(times.shape[0]):
        for i in range(amp.shape[0]):
            q, qd, qdd = offset[i], 0.0, 0.0
            for k in range(amp.shape[1]):
                arg = omega[i, k] * times[t, i] + phase[i, k]
                s, c = np.sin(arg), np.cos(arg)
                q += amp[i, k] * s
                qd += amp[i, k] * omega[i, k] * c
                qdd -= amp[i, k] * omega[i, k] ** 2 * s
            out[0, t, i], out[1, t, i], out[2, t, i] = q, qd, qdd
