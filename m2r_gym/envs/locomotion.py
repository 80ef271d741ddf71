"""``m2r_gym/Locomotion-v0``: a new free-floating random assembly every episode, crawling on a flat floor."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from m2r_gym.control.cpg import CPG, GaitSource, ModuleGait, ramp_profile, waves
from m2r_gym.envs.base import M2rEnv, stored
from m2r_gym.envs.config import EnvConfig, check_weights, option
from m2r_gym.envs.observation import FREE_BASE_FEATURES, base_rotation, free_base_features
from m2r_gym.robot.assembly import Assembly

COMMANDS = ("distance", "heading")


@dataclass(frozen=True)
class LocomotionConfig(EnvConfig):
    """Locomotion-v0's options: the shared ones (3–8 modules, every joint actuated) and the task's
    (see :class:`LocomotionEnv`)."""

    n_modules: int | tuple[int, int] = (3, 8)
    locked_terminal: bool = False
    command: str = "distance"
    progress_weight: float = 1.0
    torque_weight: float = 0.01
    flip_weight: float = 1.0
    flip_degrees: float = 90.0
    gait: CPG | ModuleGait | GaitSource | None = option(None, "action")  # noqa: RUF009  (a field; default None)
    reference_scale: float = option(0.3, "action")  # the gait's offsets move by tenths of radians, not mrad
    amplitude_scale: float = option(0.5, "action")
    phase_scale: float = option(1.0, "action")
    frequency_scale: float = option(0.5, "action")

    residuals: ClassVar[tuple[str, ...]] = ("torque", "reference", "gait")
    retired_options: ClassVar[dict[str, str]] = {
        "gait_student": "pass the student as the gait: gait=GaitStudent.load(name) (from m2r_gym.learning); a run's "
        "stored env_kwargs with gait_student go through m2r_gym.learning.env_kwargs_of_run(...)",
    }

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.command not in COMMANDS:
            raise ValueError(f"command: expected one of {COMMANDS}, got {self.command!r}")
        check_weights(progress_weight=self.progress_weight, torque_weight=self.torque_weight,
                      flip_weight=self.flip_weight)  # fmt: skip
        if not 0.0 < self.flip_degrees <= 180.0:
            raise ValueError(f"flip_degrees: expected an angle in (0, 180], got {self.flip_degrees}")
        if self.gait is not None and not isinstance(self.gait, (CPG, ModuleGait, GaitSource)):
            raise ValueError(f"gait: expected a CPG, a ModuleGait, a GaitSource (an object with gait_for(assembly): "
                             f"GaitStudent.load(name) from m2r_gym.learning, say) or None, got "
                             f"{type(self.gait).__name__}")  # fmt: skip
        if isinstance(self.gait, ModuleGait) and self.assembly is None:
            raise ValueError("gait: a ModuleGait is one assembly's gait: give the assembly too")
        if isinstance(self.gait, ModuleGait) and self.gait.n_modules != self.assembly.n_modules:
            raise ValueError(f"gait: a ModuleGait of {self.gait.n_modules} modules for an assembly of "
                             f"{self.assembly.n_modules}")  # fmt: skip
        if not 0.0 <= self.amplitude_scale < 1.0:
            raise ValueError(f"amplitude_scale: expected a value in [0, 1), got {self.amplitude_scale}")
        if not 0.0 <= self.phase_scale <= np.pi:
            raise ValueError(f"phase_scale: expected an angle in [0, π], got {self.phase_scale}")
        if not 0.0 <= self.frequency_scale <= 2.0:
            raise ValueError(f"frequency_scale: expected octaves in [0, 2], got {self.frequency_scale}")
        if self.reconfigure_prob > 0:
            raise ValueError("reconfigure_prob: reconfiguration events are not supported on a free base yet")

    def gait_for(self, asm: Assembly) -> ModuleGait:
        """The gait of ``asm``: ``gait`` (a :class:`ModuleGait` as it is, a :class:`CPG` on ``asm``, a
        :class:`GaitSource`'s gait for ``asm``), or the shipped one-for-all parameter set (``configs/gait.yaml``)
        on ``asm``."""
        gait = CPG.from_yaml() if self.gait is None else self.gait
        if isinstance(gait, ModuleGait):
            return gait
        if isinstance(gait, CPG):
            return gait.for_assembly(asm)
        given = gait.gait_for(asm)
        if not isinstance(given, ModuleGait) or given.n_modules != asm.n_modules:
            raise ValueError(f"gait: {type(gait).__name__}.gait_for gave {given!r} for an assembly of {asm.n_modules} "
                             "modules; expected a ModuleGait of as many")  # fmt: skip
        return given


class LocomotionEnv(M2rEnv):
    """Crawl as far as possible on a flat floor with a random free-floating assembly.

    Every reset samples an assembly (3–8 modules, branching allowed, every joint actuated unless
    ``locked_terminal``), places it at zero joint angles resting on the floor (its lowest collision
    geometry at height 0) and starts a central pattern generator (:class:`~m2r_gym.control.cpg.CPG`): a
    travelling wave over the assembly's tree, ramped up from rest, whose joint references the base
    controller (the paper's adaptive controller on the generated floating-base equations) tracks at
    1 kHz. The agent adds residual torques, as in Track-v0, or commands the torques alone
    (``base_controller=None``).

    **Task** — ``command="distance"`` (default): a random assembly has no front, so the task is to get
    as far as possible from the start in the plane. ``command="heading"``: a heading drawn per episode;
    progress is the centre of mass's velocity along it.

    **Action** — ``Box(-1, 1, (max_dof,))``. ``residual="torque"`` (default), as Track-v0:
    ``τ = τ_base + residual_scale · τ_max · a``. ``residual="reference"``: the action moves the gait's joint
    references instead, ``q_d ← q_d,CPG + reference_scale · a`` (reached linearly over the agent step, so
    the references stay continuous; clipped to 95 % of the joint limits), and the base controller tracks
    them — the agent modulates the pattern generator rather than fighting its controller.
    ``residual="gait"``: ``Box(-1, 1, (3 · max_dof + 1,))`` modulates the gait itself
    (:class:`~m2r_gym.control.cpg.ModuleGait`) every agent step: per joint slot an amplitude scale
    ``A ← A · (1 + amplitude_scale · a)``, a phase shift ``φ ← φ + phase_scale · a`` and an offset
    ``o ← o + reference_scale · a`` (the three blocks of ``max_dof``), and the frequency
    ``f ← f · 2^(frequency_scale · a)`` (the last entry). The oscillator integrates the frequency, and the
    per-joint values move linearly over the agent step, so the references stay continuous (clipped to
    95 % of the joint limits). The zero action runs the gait as given.

    **Observation** — Track-v0's ``joints``, ``mask``, ``joint_module``, ``morphology`` (references from the
    CPG), and

    ========== ========= =================================================================================
    key        shape     content
    ========== ========= =================================================================================
    ``base``   ``(10,)`` gravity direction, linear velocity [m/s], angular velocity [rad/s] of the base
                         module, all in its frame; its height [m]
    ``task``   ``(4,)``  the commanded heading as a unit vector in the base frame (zeros for
                         ``"distance"``), episode time / duration
    ========== ========= =================================================================================

    **Reward** — ``w_progress · progress − w_torque · mean((τ/τ_max)²)`` per agent step; ``progress`` [m/s]
    is the growth of the CoM's horizontal distance from its start per second (``"distance"``) or the
    CoM's velocity along the heading (``"heading"``). The step that flips adds
    ``−w_flip · Σ (progress terms so far)``: with ``w_flip = 1`` a flip takes back the episode's progress,
    so the return counts no flip as progress, as the evaluation does. ``info`` has the three terms
    (``reward_progress``, ``reward_torque``, ``reward_flip``), ``distance`` [m], ``forward_speed`` [m/s]
    (displacement ÷ time so far, along the heading for ``"heading"``), ``energy`` [J] of the step
    (``Σ |τ q̇| Δt``) and ``flipped``.

    **Episode** — 10 s (500 agent steps at 50 Hz), truncated; terminated when the physics blows up
    (reward ``−unstable_penalty``) or the base module turns more than ``flip_degrees`` away from its
    starting orientation (a flip: evaluation counts no progress for it).

    **Arguments** (besides those of :class:`~m2r_gym.envs.base.M2rEnv`; ``n_modules`` defaults to
    ``(3, 8)`` and ``locked_terminal`` to ``False``):

    =================== =========== =================================================================
    argument            default     meaning
    =================== =========== =================================================================
    ``command``         ``"distance"`` ``"distance"`` or ``"heading"``
    ``progress_weight`` ``1.0``     weight of the progress term [per m/s]
    ``torque_weight``   ``0.01``    weight of the torque term
    ``flip_weight``     ``1.0``     share of the episode's progress reward a flip takes back
    ``flip_degrees``    ``90.0``    a base turned this far from its start has flipped
    ``gait``            ``None``    a :class:`~m2r_gym.control.cpg.CPG` (default ``configs/gait.yaml``), a
                                    :class:`~m2r_gym.control.cpg.ModuleGait` of the given ``assembly``, or a
                                    :class:`~m2r_gym.control.cpg.GaitSource`, a gait for each assembly (a
                                    gait student: ``GaitStudent.load("locomotion_gait_distilled")``)
    ``residual``        ``"torque"`` ``"torque"``, ``"reference"`` or ``"gait"``: what the action changes
                                    (the torques, the gait's references, or the gait's parameters)
    ``reference_scale`` ``0.3``     [rad]: the largest reference offset (``"reference"``, ``"gait"``)
    ``amplitude_scale`` ``0.5``     the largest relative amplitude change of ``residual="gait"``
    ``phase_scale``     ``1.0``     [rad]: the largest phase shift of ``residual="gait"``
    ``frequency_scale`` ``0.5``     [octaves]: the largest frequency change of ``residual="gait"``
    =================== =========== =================================================================
    """

    Config = LocomotionConfig
    base = "free"
    base_dim = FREE_BASE_FEATURES
    task_dim = 4
    reward_terms = ("progress", "torque", "flip")

    def _action_size(self) -> int:
        if self.config.residual == "gait":  # amplitude, phase and offset per joint slot, and the frequency
            return 3 * self.max_dof + 1
        return super()._action_size()

    def _start_task(self) -> None:
        sim = self.sim
        self._gait = self.config.gait_for(sim.assembly)
        self._waves = self._gait.joint_waves(sim.dynamics.dof_modules)  # (A, φ, o) of each joint
        self._omega = self._omega_gait = 2 * np.pi * self._gait.frequency
        self._modulated = self._modulated_prev = self._waves  # this and the last agent step's (A, φ, o)
        # the oscillator's phase is ω₀t + δ (ω₀ the gait's own rate): δ after and at the start of this step,
        # exactly 0 under the zero action, so that it runs the very references of the gait as given
        self._delta = self._delta_step = 0.0
        self._q_d, self._qd_d = np.zeros(self.n_dof), np.zeros(self.n_dof)
        self._offset = self._offset_prev = np.zeros(self.n_dof)
        theta = self.np_random.uniform(0, 2 * np.pi) if self.config.command == "heading" else 0.0
        self._heading = np.array([np.cos(theta), np.sin(theta), 0.0])
        self._com_start = self._com().copy()
        self._credited = 0.0  # the distance (or displacement along the heading) credited so far [m]
        self._up_start = base_rotation(sim.data.qpos)[:, 2].copy()  # the base module's z axis in the world
        self._flip = False

    @property
    def heading(self) -> np.ndarray:
        """The episode's commanded heading, a unit vector in the floor's plane (world frame; ``command="heading"``)."""
        return self._heading[:2].copy()

    def _com(self) -> np.ndarray:
        """The robot's centre of mass in the plane (MuJoCo's ``subtree_com`` of the world)."""
        return self.sim.data.subtree_com[0, :2]

    def _take_action(self, c: np.ndarray) -> None:
        cfg, n, slots = self.config, self.n_dof, self.max_dof
        if cfg.residual == "reference":
            self._offset_prev, self._offset = self._offset, cfg.reference_scale * c[:n]
            return
        A, phi, o = self._waves
        self._modulated_prev = self._modulated
        self._modulated = (A * (1.0 + cfg.amplitude_scale * c[:n]), phi + cfg.phase_scale * c[slots : slots + n],
                           o + cfg.reference_scale * c[2 * slots : 2 * slots + n])  # fmt: skip
        self._omega = self._omega_gait * 2.0 ** (cfg.frequency_scale * c[-1])
        self._delta_step, self._delta = self._delta, self._delta + (self._omega - self._omega_gait) * self.dt

    def _references(self, times: np.ndarray, out: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """The gait's references at ``times`` (those of one agent step), with the agent's modulation
        (``residual="gait"``) or offset (``"reference"``) moved linearly over the step."""
        cfg, ramp = self.config, ramp_profile(times, self._gait.ramp_seconds)
        frac = (np.arange(1, times.shape[0] + 1) / times.shape[0])[:, None]  # the step's progress at each time
        limit = 0.95 * self.params.q_limit
        if cfg.residual == "gait":
            pairs = tuple(zip(self._modulated_prev, self._modulated, strict=True))
            A, phi, o = (p + frac * (c - p) for p, c in pairs)
            A_rate, phi_rate, o_rate = ((c - p) / self.dt for p, c in pairs)
            psi = self._omega_gait * times + (self._delta_step + (self._omega - self._omega_gait) * (times - times[0]))
            q, qd, qdd = waves(psi, self._omega, A, A_rate, phi, phi_rate, o, o_rate, ramp)
            return stored(out, np.clip(q, -limit, limit), qd, qdd)
        A, phi, o = self._waves
        zero = np.zeros_like(A)
        q, qd, qdd = waves(self._omega * times, self._omega, A, zero, phi, zero, o, zero, ramp)
        if cfg.residual == "reference":
            step = self._offset - self._offset_prev
            q = np.clip(q + self._offset_prev + frac * step, -limit, limit)
            qd = qd + step / self.dt
        return stored(out, q, qd, qdd)

    def _displacement(self, com: np.ndarray) -> float:
        """How far the CoM got from its start [m]: its distance, or its displacement along the heading."""
        moved = com - self._com_start
        return float(moved @ self._heading[:2]) if self.config.command == "heading" else float(np.linalg.norm(moved))

    def _flipped(self) -> bool:
        up = base_rotation(self.sim.data.qpos)[:, 2]
        return bool(up @ self._up_start < np.cos(np.radians(self.config.flip_degrees)))

    def _reward(self, stats: dict[str, float]) -> tuple[float, dict[str, float]]:
        cfg = self.config
        distance = self._displacement(self._com())
        progress = (distance - self._credited) / self.dt
        self._credited = distance
        self._flip = self._flipped()
        taken_back = cfg.progress_weight * distance / self.dt  # what the progress terms so far sum to
        terms = {"reward_progress": cfg.progress_weight * progress,
                 "reward_torque": -cfg.torque_weight * stats["mse_torque"],
                 "reward_flip": -cfg.flip_weight * taken_back if self._flip else 0.0}  # fmt: skip
        info = {"distance": distance, "forward_speed": distance / max(self.t, self.dt),
                "energy": stats["power"] * self.dt, "flipped": self._flip}  # fmt: skip
        return sum(terms.values()), {**terms, **info}

    def _task_failed(self) -> bool:
        return self._flip  # decided once per step, by _reward

    def _base_observation(self) -> np.ndarray:
        return free_base_features(self.sim.data)

    def _task_observation(self) -> np.ndarray:
        R = base_rotation(self.sim.data.qpos)
        heading = R.T @ self._heading if self.config.command == "heading" else np.zeros(3)
        return np.concatenate([heading, [self.t / self.config.episode_seconds]])
