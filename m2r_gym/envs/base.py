"""Shared machinery of the m2r_gym environments: a new assembly at every reset, fixed padded spaces,
physics at 1 kHz with the base controller inside ``step()``, residual actions, reconfiguration events.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numba import njit

from m2r_gym.control import Controller, make_controller
from m2r_gym.dynamics import GeneratedDynamics, generate
from m2r_gym.dynamics.classes import split_of
from m2r_gym.envs.binding import StepBuffers, loop_arguments, sensor_readings
from m2r_gym.envs.config import TIME_TOLERANCE, EnvConfig, check_time_limit
from m2r_gym.envs.observation import assemble, joint_features, observation_space
from m2r_gym.envs.physics import run_substeps
from m2r_gym.envs.reconfigure import event_rng, joint_map, reconfigure
from m2r_gym.envs.sim import Sim, build_sim
from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.blocks import block_tree
from m2r_gym.robot.sampling import sample_assembly
from m2r_gym.sim.hardware import (
    Hardware,
    draw_hardware,
    hardware_buffers,
    hardware_streams,
    remap_hardware,
    with_ripple_phases,
)
from m2r_gym.sim.model import TIMESTEP
from m2r_gym.sim.plant import Mismatch, set_friction
from m2r_gym.sim.render import FrameRenderer, HumanViewer


@njit(cache=True)
def _sinusoid(amp, freq, phase, times, out):
    """``amp · sin(2π · freq · t + phase)`` at each of ``times``, into ``out``."""
    for i in range(times.shape[0]):
        out[i] = amp * np.sin(2 * np.pi * freq * times[i] + phase)


@njit(cache=True)
def _scaled(a, scale, n, start, out) -> bool:
    """With ``c = clip(a, −1, 1)``: ``scale · c[:n]`` into ``out[0]``, ``scale · c[start : start + n]`` into
    ``out[1]`` (zeros if ``start < 0``). ``False``, with nothing written, if ``a`` holds NaN or ±inf."""
    for x in a:
        if not np.isfinite(x):
            return False
    for j in range(n):
        out[0, j] = scale * min(max(a[j], -1.0), 1.0)
        out[1, j] = scale * min(max(a[start + j], -1.0), 1.0) if start >= 0 else 0.0
    return True


def stored(out: np.ndarray | None, *refs: np.ndarray) -> tuple[np.ndarray, ...]:
    """``refs`` (``q_d, q̇_d, q̈_d``), written into ``out`` and returned as its views when ``out`` is given: what a
    task's ``_references`` returns."""
    if out is None:
        return refs
    for k, r in enumerate(refs):
        out[k] = r
    return tuple(out)


class M2rEnv(gym.Env):
    """Base class: subclasses define the task (references, reward, task observation).

    The assembly, its MuJoCo plant and its generated equations (one :class:`~m2r_gym.envs.sim.Sim`)
    change at every reset; the spaces do not: joints are padded to ``max_dof`` slots with a mask,
    modules to ``max_modules`` slots. Options are one frozen :class:`~m2r_gym.envs.config.EnvConfig`
    (``env.config``), built from ``gym.make``'s keyword arguments.

    **Arguments** shared by every env (the task's own are in its class docstring):

    ============================= ================ =====================================================================
    argument                      default          meaning
    ============================= ================ =====================================================================
    ``n_modules``                 ``(2, 6)``       assembly size drawn at reset (an int or a range)
    ``branching``                 ``True``         allow tree assemblies, not only chains
    ``locked_terminal``           ``True``         the last module's joint is locked (a passive link)
    ``split``                     ``"train"``      draw ``"train"`` or ``"test"`` dynamics classes only, or any
                                                   (``None``)
    ``assembly``                  ``None``         a fixed :class:`~m2r_gym.Assembly` instead of random ones
    ``max_dof``                   ``None``         joint slots of the spaces (default: the largest DOF drawn)
    ``max_modules``               ``None``         module slots of ``morphology`` (default: the largest assembly)
    ``base_controller``           ``"adaptive"``   analytic controller under the agent (``None``: pure RL)
    ``controller_gains``          ``"tuned"``      ``"tuned"``, ``"paper"``, ``"tuned_realism"``, a gains file
                                                   (``m2r tune --out``) or a ControllerConfig
    ``residual``                  ``"torque"``     what the action changes: the torque (every env), or the env's own
                                                   kinds (``EnvConfig.residuals``: a reference, gains, a gait)
    ``residual_scale``            ``None``         action scale in units of ``τ_max`` (default 0.1 residual, 1 pure RL)
    ``reference_scale``           ``0.005``        [rad]: the largest reference shift of an action that moves references
                                                   (Locomotion-v0's default: 0.3)
    ``friction_feedforward``      ``False``        add a learned friction feed-forward half to the action
    ``control_hz``                ``50``           agent rate; a divisor of the 1000 Hz physics rate
    ``episode_seconds``           ``10.0``         episode length [s], then truncated
    ``obs_mode``                  ``"dict"``       ``"dict"`` or ``"flat"`` (one Box: the keys concatenated)
    ``coulomb_range``             ``(0.0, 0.3)``   Coulomb friction per episode [N·m]
    ``viscous_range``             ``(0.0, 0.2)``   viscous friction per episode [N·m·s/rad]
    ``disturbance_range``         ``(0.0, 0.2)``   amplitude of a sinusoidal joint disturbance [N·m]
    ``payload_range``             ``(0.0, 0.1)``   payload on a terminal module [kg]
    ``mass_spread``               ``0.1``          block masses scaled by U(1 ± spread)
    ``reconfigure_prob``          ``0.0``          chance per agent step of a reconfiguration event
    ``reconfigure_kinds``         ``("payload",)`` what an event may attach or detach: a locked ``"payload"`` module,
                                                   an ``"actuated"`` one (a joint appears or vanishes)
    ``max_attached``              ``2``            most modules attached at once
    ``informed_events``           ``False``        an oracle: the base controller's model has the attached modules' true
                                                   block masses (the plant's draws), as if told them at each event
    ``unstable_penalty``          ``10.0``         the reward of a step whose physics blew up is ``−unstable_penalty``
    ``realism``                   ``None``         ``"paper"``: plausible hardware effects for each range left at zero
                                                   (below)
    ``control_delay_range``       ``(0, 0)``       physics steps from computing a torque to applying it
    ``sensor_delay_range``        ``(0, 0)``       physics steps from a joint state to its reading
    ``encoder_resolution_range``  ``(0.0, 0.0)``   one encoder count [rad]; q̇ then derived from the readings
    ``encoder_noise_range``       ``(0.0, 0.0)``   standard deviation of the angle readings' noise [rad]
    ``torque_ripple_range``       ``(0.0, 0.0)``   ripple ``r``: the motor makes ``τ (1 + r sin(36 q + φ))``
    ``torque_speed_range``        ``(0.0, 0.0)``   ``k_ω`` [s/rad]: ``|τ| ≤ τ_max (1 − k_ω |q̇|)``
    ``mate_frequency_range``      ``(0.0, 0.0)``   each mate 3 hidden hinges that ring at this [Hz] (0: rigid; ≤ 80)
    ``mate_damping_range``        ``(0.0, 0.0)``   ... with this damping ratio
    ``params``                    ``None``         ``ModuleParams`` (default ``configs/module.yaml``)
    ``render_mode``               ``None``         ``None``, ``"rgb_array"`` (frames) or ``"human"`` (MuJoCo's viewer)
    ``width``, ``height``         ``480``, ``360`` frame size [px]
    ============================= ================ =====================================================================

    Hardware effects (:mod:`m2r_gym.sim.hardware`, docs/envs.md) are drawn per episode from their ranges and
    hidden from the controller, which (like the observation) sees the sensors' readings; rewards and
    ``info`` errors use the true state. All zero (the default): the ideal plant.

    Blow-up (:func:`m2r_gym.sim.stability.blown_up`): non-finite state, a coordinate faster than 100 rad/s
    (or m/s), a joint 0.5 rad past its limit, a free base outside 1 m below to 10 m above the floor. The
    step ends the episode with ``info["unstable"] = True`` and reward ``−unstable_penalty``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}  # noqa: RUF012  (Gymnasium's convention)
    Config: ClassVar[type[EnvConfig]] = EnvConfig
    base: ClassVar[str] = "fixed"  #: the assembly's base: welded to the world, or ``"free"`` on a floor
    task_dim: ClassVar[int] = 0
    base_dim: ClassVar[int] = 0  #: size of the ``base`` observation (free-base envs)
    reward_terms: ClassVar[Sequence[str]] = ()
    joint_events: ClassVar[bool] = False  #: whether reconfiguration events may change the joints (``_remap_task``)
    leads_references: ClassVar[bool] = False  #: whether the law may track ahead of the task's reference (a lead gain)

    def __init__(self, config: EnvConfig | None = None, **kwargs: Any) -> None:
        if config is not None and kwargs:
            raise ValueError("pass either a config or keyword arguments, not both")
        if config is not None and not isinstance(config, self.Config):
            raise ValueError(f"config: expected a {self.Config.__name__}, got {type(config).__name__}")
        self.config = self.Config.from_kwargs(kwargs) if config is None else config
        cfg = self.config
        if cfg.reconfigure_prob > 0 and "actuated" in cfg.reconfigure_kinds and not self.joint_events:
            raise ValueError(f"reconfigure_kinds: {type(self).__name__} has no events that change the joints "
                             "('actuated'); Track-v0 has")  # fmt: skip
        self.params = cfg.module_params
        self.max_dof, self.max_modules = cfg.dof_slots, cfg.module_slots
        self.render_mode = cfg.render_mode
        self.dt_physics = TIMESTEP  # every model's physics step (m2r_gym.sim.model)
        self.substeps = cfg.substeps
        self.dt = self.substeps * self.dt_physics
        self._substep_offsets = np.arange(self.substeps) * self.dt_physics  # the physics steps' times in a step
        self.tau_max = self.params.torque_limit

        n_actions = self._n_actions = self._action_size()
        self._torque_scale = cfg.action_scale * self.tau_max  # [N·m] per unit of action
        self._feedforward_start = self.max_dof if cfg.friction_feedforward else -1  # the action's second half
        self.action_space = spaces.Box(-1.0, 1.0, (n_actions,), np.float32)
        self.observation_space = observation_space(self.max_dof, self.max_modules, self.base_dim, self.task_dim,
                                                   cfg.obs_mode)  # fmt: skip
        self._controller: Controller | None = (
            make_controller(cfg.base_controller, cfg.controller_gains) if cfg.base_controller else None
        )
        self._law_lead = 0.0 if self._controller is None else self._controller.reference_lead  # [s] its gain's
        if self._law_lead and not self.leads_references:
            raise ValueError(f"controller_gains: the {cfg.base_controller} gains have a reference lead ("
                             f"{self._law_lead} s); {type(self).__name__}'s references cannot be led (Track-v0's "
                             "can)")  # fmt: skip
        self._renderer: FrameRenderer | None = None
        self._viewer = HumanViewer() if cfg.render_mode == "human" else None  # no display: a one-line error now
        self.sim: Sim | None = None
        self._pending: tuple | None = None

    @property
    def controller(self) -> Controller | None:
        """The base controller (``None`` in pure-RL mode)."""
        return self._controller

    @property
    def n_dof(self) -> int:
        """Joints of the loaded assembly."""
        return self.sim.n_dof

    @property
    def hardware(self) -> Hardware:
        """This episode's hardware effects (:mod:`m2r_gym.sim.hardware`; hidden from the controller)."""
        return self._hardware

    @property
    def joint_errors(self) -> np.ndarray:
        """``q_d − q`` of the joints as the observation shows it, on the true state (a new array): the reference
        of the step's last physics step against the state after it, so it includes ``q̇ · dt_physics``; the
        tracking error at the physics steps is in ``info`` (``rms_error``, ``max_error``)."""
        return self._q_d - self.sim.q

    @property
    def joint_readings(self) -> tuple[np.ndarray, np.ndarray]:
        """``(q, q̇)`` of the joints as the sensors last read them (what the controller and the observation
        see: the true state on ideal hardware)."""
        q, qd, iq, iqd = self._readings
        return q[iq], qd[iqd]

    # ------------------------------------------------------------------ assemblies and models
    def _draw_assembly(self) -> Assembly:
        cfg = self.config
        if cfg.assembly is not None:
            return cfg.assembly
        for _ in range(10_000):
            asm = sample_assembly(self.np_random, cfg.n_range, cfg.branching, cfg.locked_terminal)
            if asm.actuated and (cfg.split is None or split_of(asm) == cfg.split):
                return asm
        raise RuntimeError(f"no assembly of {cfg.n_range} modules in the {cfg.split!r} split after 10000 draws")

    def _build(self, asm: Assembly, previous: Sim | None = None, rng: np.random.Generator | None = None) -> Sim:
        """The Sim of ``asm`` with this episode's mismatch (masses of known blocks kept; new ones drawn by
        ``rng``, by default the env's)."""
        factors = {} if previous is None else previous.mass_factors
        rng = self.np_random if rng is None else rng
        return build_sim(asm, self.params, self.base, self._mismatch, rng, factors, self.max_dof, self.max_modules,
                         previous)  # fmt: skip

    def _use(self, sim: Sim) -> None:
        """Make ``sim`` the loaded assembly, with the episode's friction (and a new renderer on the next frame)."""
        self.sim = sim
        set_friction(sim.model, self.params, self._coulomb, self._viscous)
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ the Gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        check_time_limit(self.config, self.spec)
        self._attached: list[int] = []
        self.events_skipped = 0  #: attachments skipped this episode: no free connector kept the new module clear
        self._sample_episode()
        asm = self._draw_assembly()
        self._mismatch = replace(self._mismatch, payload_module=asm.leaves[-1])  # stays there on reconfiguration
        self._use(self._build(asm))
        self.t = 0.0
        self.steps = 0
        self._tau_base = np.zeros(self.n_dof)
        self._pending = None  # begin_step's times, last references and statistics, until finish_step
        if self._controller is not None:
            self._controller.reset(self.sim.dynamics, self.dt_physics)
        self._start_task()
        self._start_hardware()
        self._start_call()
        if self.config.reconfigure_prob > 0:  # drawn last: the rest of the episode does not depend on it
            self._event_seed = int(self.np_random.integers(2**32))
        if self._viewer is not None:
            self.render()
        return self._observation(), self._info({})

    def step(self, action):
        return self.finish_step(run_substeps(*self.begin_step(action)))

    def begin_step(self, action) -> tuple:
        """The first half of :meth:`step`: check the action, write this step's inputs (references,
        disturbance, action torques, encoder noise) into the env's buffers and return the arguments of the
        compiled physics loop (:func:`~m2r_gym.envs.physics.run_substeps`), without running it.

        ``step(a)`` is ``finish_step(run_substeps(*begin_step(a)))``. The halves let a vector env run many
        envs' physics loops in one compiled call (:func:`~m2r_gym.envs.physics.run_many`) and ``m2r bench vec``
        time one loop alone. The arguments are the same tuple at every step of an assembly (its arrays
        refreshed in place: :attr:`step_inputs`), so run it before the env's next ``begin_step``."""
        buf = self._buffers
        if not self._action_torques(self._check_action(action), buf.torques):
            raise ValueError("action: expected finite values, got NaN or inf")
        times = self.t + self._substep_offsets
        refs = buf.refs
        self._references(times, refs)
        if self._moves_references:  # the task's reference kept for the errors, the law's moved by the action
            buf.task[:] = refs[:2]
            self._move_references(times, refs)
        self._disturbance(times, buf.disturbance)
        buf.first[0] = self.steps == 0
        buf.sums.fill(0.0)
        if self._noise_rng is not None:
            self._noise[:] = self._noise_rng.normal(0.0, self._hardware.encoder_noise, self._noise.shape)
        self._pending = (times, *buf.task[:, -1].copy())  # the last q_d, q̇_d: the next observation's
        return self._call

    @property
    def step_inputs(self) -> tuple[np.ndarray, ...]:
        """The arrays of :meth:`begin_step`'s arguments that it rewrites at every step (``q_d, q̇_d, q̈_d``, the
        task's ``q_d, q̇_d`` where the action moves the law's, the disturbance, the residual and feed-forward
        torques, the first-step flag, the encoder noise): a copy of them keeps one step's inputs (``m2r bench
        vec`` replays steps so)."""
        return self._inputs

    def _start_call(self) -> None:
        """New buffers of the per-step inputs for the loaded assembly (:class:`~m2r_gym.envs.binding.StepBuffers`),
        and the physics loop's arguments over them (:meth:`_bind_call`). Made at reset and after a
        reconfiguration, the two places that replace the plant's, the controller's or the hardware's arrays in
        them."""
        self._buffers = StepBuffers.new(self.n_dof, self.substeps, self._moves_references)
        self._bind_call()

    def _bind_call(self) -> None:
        """The argument tuple itself, of the buffers as they are now (also after unpickling: its views and the
        plant's addresses belong to one process's objects), and where the observation reads the joints."""
        self._readings = sensor_readings(self.sim, self._hardware, self._hw)
        self._call, self._inputs = loop_arguments(self._buffers, self.sim, self._controller, self._tau_base,
                                                  self.tau_max, self.params.q_limit, self._hw, self._noise)  # fmt: skip

    def finish_step(self, unstable: bool) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """The second half of :meth:`step`, after the physics loop of :meth:`begin_step` ran (``unstable``: it
        blew up): statistics, reward, reconfiguration event, observation; what ``step`` returns."""
        if self._pending is None:
            raise RuntimeError("finish_step() without begin_step(): run the physics loop of a begin_step() first")
        cfg = self.config
        times, self._q_d, self._qd_d = self._pending
        self._pending = None
        self.t = float(times[-1]) + self.dt_physics
        self.steps += 1
        unstable = bool(unstable)
        n = self._buffers.samples
        e2, ed2, u2, du2, power, e_max = self._buffers.sums.tolist()
        stats = {"mse_error": e2 / n, "mse_velocity_error": ed2 / n, "mse_torque": u2 / n / self.tau_max**2,
                 "mse_torque_step": du2 / n, "power": power / self.substeps, "max_error": e_max}  # fmt: skip
        if unstable:  # the state is garbage: no task term is computed from it
            reward = -cfg.unstable_penalty
            terms = {f"reward_{k}": 0.0 for k in self.reward_terms}
        else:
            reward, terms = self._reward(stats)
        reconfigured = None
        if not unstable and cfg.reconfigure_prob > 0:
            events = event_rng(self._event_seed, self.steps)
            if events.random() < cfg.reconfigure_prob:
                reconfigured = self._reconfigure(events)
        terminated = unstable or self._task_failed()
        truncated = bool(not terminated and self.t >= cfg.episode_seconds - TIME_TOLERANCE)
        info = self._info({**terms, **stats, "unstable": unstable, "reconfigured": reconfigured,
                           "events_skipped": self.events_skipped})  # fmt: skip
        if self._viewer is not None:
            self.render()
        return self._observation(), float(reward), terminated, truncated, info

    def _action_size(self) -> int:
        """The action's length: a residual per joint slot, and as many friction feed-forward magnitudes when
        ``friction_feedforward`` is on."""
        return self.max_dof * (2 if self.config.friction_feedforward else 1)

    def _action_torques(self, a: np.ndarray, out: np.ndarray) -> bool:
        """The torques of action ``a``, clipped to [-1, 1], into ``out``: ``residual_scale · τ_max · a`` on the
        joints (``out[0]``), and the friction feed-forward magnitudes applied along ``sign(q̇_d)`` at every
        physics step (``out[1]``; zero when off). An env whose ``residual`` option is not ``"torque"`` takes the
        action otherwise (:meth:`_take_action`) and adds no torque. ``False`` if ``a`` holds NaN or ±inf."""
        if not _scaled(a, self._torque_scale, self.n_dof, self._feedforward_start, out):
            return False
        if getattr(self.config, "residual", "torque") != "torque":
            out[:] = 0.0  # the action moves the references (or the gains) instead
            self._take_action(np.clip(a, -1.0, 1.0))
        return True

    def _take_action(self, c: np.ndarray) -> None:
        """Take the clipped action ``c`` of a ``residual`` that is not a torque (the task's references, the gait,
        the gains): the envs with such options define it."""
        raise NotImplementedError

    def _check_action(self, action) -> np.ndarray:
        """The action as a float array of the action space's shape (a wrong one is a ``ValueError``)."""
        n = self._n_actions
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action: expected {n} numbers, got {type(action).__name__}") from None
        if a.shape != (n,):
            raise ValueError(f"action: expected shape ({n},), got {a.shape}")
        return a

    def _observation(self):
        """The observation now (:mod:`m2r_gym.envs.observation`'s layout), as the sensors read the joints."""
        joints = joint_features(*self._readings, self._q_d, self._qd_d, self._tau_base, self.tau_max, self.max_dof)
        base = self._base_observation() if self.base_dim else None
        task = self._task_observation() if self.task_dim else np.zeros(0)
        return assemble(self.sim, joints, base, task, self.config.obs_mode)

    def _info(self, extra: dict[str, Any]) -> dict[str, Any]:
        return {"assembly": self.sim.assembly_json, "n_dof": self.n_dof, "time": self.t, **extra}

    # ------------------------------------------------------------------ reconfiguration
    def _reconfigure(self, rng: np.random.Generator) -> str | None:
        """One event of the ``reconfigure_kinds`` (:func:`~m2r_gym.envs.reconfigure.reconfigure`), its new
        plant built with this episode's mismatch and loaded; what happened, or ``None``."""
        old = self.sim
        event = reconfigure(old, self._attached, self.config, (self.max_dof, self.max_modules), rng,
                            lambda asm: self._build(asm, old, rng), self._stays_clear)  # fmt: skip
        if event is None:
            return None
        if event.sim is None:
            self.events_skipped += 1
            return None
        self._attached = event.attached
        self._after_reconfiguration(event.sim, rng)
        return event.what

    @property
    def attached_modules(self) -> tuple[int, ...]:
        """The modules that this episode's events attached and that are still there, oldest first."""
        return tuple(self._attached)

    def _stays_clear(self, sim: Sim, module: int) -> bool:
        """Whether ``module``, just attached in ``sim`` (its state carried over), touches nothing: the robot, the
        floor or a table. Here at the state now; a task whose joints follow a known reference checks the rest
        of the episode along it."""
        return sim.contacts_of(module) == 0

    def _after_reconfiguration(self, sim: Sim, rng: np.random.Generator) -> None:
        """Load ``sim``; when its joints differ (an actuated module came or went), every per-joint state follows
        by module: the controller's adaptive state, the hardware's, the task's references (a new joint's
        start at its current angle, drawn from ``rng``). The hardware's state follows at every rebuild, joints
        changed or not: it reads them by plant coordinate, which a compliant mate's hidden hinges move. Then the
        physics loop's arguments are rebuilt."""
        before = list(self.sim.dynamics.dof_modules)
        self._use(sim)
        if self._controller is not None:
            self._controller.set_model(self._controller_model(sim))
        after = list(sim.dynamics.dof_modules)
        keep = joint_map(before, after)  # each joint's old index, or None
        # the hardware reads the joints by plant coordinate, which any rebuild may move (a compliant mate's hinges)
        d = sim.data
        self._hardware, self._hw = remap_hardware(self._hardware, self._hw, keep, d.qpos, d.qvel, sim.joint_qpos,
                                                  sim.joint_qvel, self._base_coordinates, rng)  # fmt: skip
        if after != before:
            self._remap_joints(keep, rng)
        self._start_call()

    def _controller_model(self, sim: Sim) -> GeneratedDynamics:
        """The equations the base controller is given for ``sim``: its nominal ones or, with ``informed_events``
        (an oracle), those with the true block masses of the modules that events attached."""
        if not self.config.informed_events or not self._attached:
            return sim.dynamics
        blocks = block_tree(sim.assembly, self.params.d)
        known = {b.name: sim.mass_factors[b.name] for b in blocks if b.module in self._attached}
        return generate(sim.assembly, self.params, self.base, mass_factors=known)

    def _remap_joints(self, keep: list[int | None], rng: np.random.Generator) -> None:
        """Every per-joint state but the hardware's after the joints changed (``keep[i]``: new joint ``i``'s old
        index, or ``None``)."""
        self._tau_base = np.array([self._tau_base[k] if k is not None else 0.0 for k in keep])
        q = self.sim.q
        self._q_d = np.array([self._q_d[k] if k is not None else q[i] for i, k in enumerate(keep)])
        self._qd_d = np.array([self._qd_d[k] if k is not None else 0.0 for k in keep])
        self._noise = np.zeros((self.substeps, self.n_dof))
        self._remap_task(keep, rng)

    def _remap_task(self, keep: list[int | None], rng: np.random.Generator) -> None:
        """The task's per-joint state after the joints changed (``keep[i]``: new joint ``i``'s old index, or
        ``None`` for a joint that appeared). Tasks without reconfiguration events need none."""
        raise NotImplementedError(f"{type(self).__name__}: no reconfiguration events that change the joints")

    # ------------------------------------------------------------------ rendering
    def render(self):
        """``"rgb_array"``: the current frame, an ``(height, width, 3)`` uint8 array drawn as ``m2r show`` draws
        (:mod:`m2r_gym.sim.render`: module labels, base box, connector discs, floor; Reach-v0's target in magenta);
        ``"human"``: sync the viewer window (done at every reset and step too) and return ``None``."""
        sim = self.sim
        if self._viewer is not None:
            self._viewer.show(sim.model, sim.data)
            return None
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:  # one per assembly (_use closes it): a steady view
            cfg = self.config
            self._renderer = FrameRenderer(sim.model, sim.data, cfg.width, cfg.height, track=self.base == "free")
        return self._renderer.render(sim.data, self._render_markers())

    def _render_markers(self) -> tuple[np.ndarray, ...]:
        """Task points drawn in frames, in world coordinates (none; Reach-v0: its target)."""
        return ()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None  # GL contexts do not pickle; a new one is made on the next render
        # (a HumanViewer pickles without its window: a copy opens its own)
        state.pop("_call", None)  # views of the buffers and the plant's addresses: bound again on loading
        state.pop("_inputs", None)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        if "_buffers" in state:  # reset at least once
            self._bind_call()

    # ------------------------------------------------------------------ the task (subclasses)
    def _sample_episode(self) -> None:
        """Draw the episode's randomisation (friction, disturbance, mismatch) before the assembly."""
        rng, cfg = self.np_random, self.config
        self._coulomb = rng.uniform(*cfg.coulomb_range)
        self._viscous = rng.uniform(*cfg.viscous_range)
        self._dist = (rng.uniform(*cfg.disturbance_range), rng.uniform(0.5, 2.0), rng.uniform(0, 2 * np.pi))
        self._mismatch = Mismatch(payload=rng.uniform(*cfg.payload_range), mass_spread=cfg.mass_spread)
        ranges = cfg.hardware_ranges
        self._streams = None if all(r == (0, 0) for r in ranges.values()) else hardware_streams(rng)
        self._hardware = hw = Hardware() if self._streams is None else draw_hardware(self._streams, ranges)
        self._mismatch = replace(self._mismatch, mate_frequency=hw.mate_frequency,
                                 mate_damping=hw.mate_damping)  # fmt: skip

    @property
    def _base_coordinates(self) -> int:
        return 7 if self.base == "free" else 0

    def _start_hardware(self) -> None:
        """The hardware's state at the episode's start (the task has set the initial state): delay lines,
        readings, ripple phases, and the generator of the encoders' noise."""
        streams = self._streams or {}
        hw = self._hardware = with_ripple_phases(self._hardware, self.n_dof, streams.get("ripple_phase"))
        d = self.sim.data
        self._hw = hardware_buffers(hw, d.qpos, d.qvel, self.sim.joint_qpos, self.sim.joint_qvel,
                                    self._base_coordinates, self.dt_physics)  # fmt: skip
        self._noise = np.zeros((self.substeps, self.n_dof))
        self._noise_rng = streams["noise"] if hw.encoder_noise > 0 else None

    def _start_task(self) -> None:
        raise NotImplementedError

    def _references(self, times: np.ndarray, out: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """``(q_d, q̇_d, q̈_d)`` at each of ``times``, each ``(len(times), n_dof)``: views of ``out`` (shape
        ``(3, len(times), n_dof)``) when given, new arrays otherwise."""
        raise NotImplementedError

    @property
    def _moves_references(self) -> bool:
        """Whether the action moves the reference the law tracks away from the task's (then the errors stay on
        the task's: :meth:`_move_references`)."""
        return False

    def _move_references(self, times: np.ndarray, refs: np.ndarray) -> None:
        """Turn the task's references in ``refs`` (``(3, len(times), n_dof)``) into those the law tracks, in place."""
        raise NotImplementedError

    def _disturbance(self, times: np.ndarray, out: np.ndarray) -> None:
        """The joint disturbance [N·m] at each of ``times``, into ``out``."""
        _sinusoid(*self._dist, times, out)

    def _reward(self, stats: dict[str, float]) -> tuple[float, dict[str, float]]:
        raise NotImplementedError

    def _task_failed(self) -> bool:
        """Whether the task ends the episode early (besides a blow-up)."""
        return False

    def _task_observation(self) -> np.ndarray:
        return np.zeros(0)

    def _base_observation(self) -> np.ndarray:
        return np.zeros(0)


class AnalyticBaseline:
    """The analytic baseline as a policy: residual mode with zero action (SB3's ``predict`` signature)."""

    def __init__(self, env: gym.Env) -> None:
        self.action_space = env.action_space

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        batch = np.shape(observation["mask"] if isinstance(observation, dict) else observation)[:-1]
        return np.zeros((*batch, *self.action_space.shape), np.float32), state
