"""Shared machinery of the m2r_gym environments: a new assembly at every reset, fixed padded spaces,
physics at 1 kHz with the base controller inside ``step()``, residual actions, reconfiguration events.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from numba import njit

from m2r_gym.assembly import Assembly, AssemblyError, Edge
from m2r_gym.control import CONTROLLERS, GAIN_SETS, Controller, ControllerConfig, make_controller
from m2r_gym.dynamics import GeneratedDynamics, generate
from m2r_gym.envs.physics import MJ_STEP, run_substeps
from m2r_gym.model import TIMESTEP
from m2r_gym.params import ModuleParams, default_params
from m2r_gym.plant import Mismatch, actuator_order, build_plant, set_friction
from m2r_gym.sampling import sample_assembly
from m2r_gym.split import split_of
from m2r_gym.ways import N_WAYS

BASE_CONTROLLERS = (*CONTROLLERS, None)
JOINT_FEATURES = 6  # q, q̇, q_d, q̇_d, q_d − q, τ_base / τ_max
MORPHOLOGY_FEATURES = N_WAYS + 5  # way one-hot, reversed, parent slot, depth, locked, present
# a placeholder law for pure RL (never called): kind, gains, kernel model, data, theta, scratch
_NO_LAW = (0, np.zeros(1), np.zeros((3, 1), np.int64), np.zeros((1, 1)), np.zeros(1), np.zeros(1),
           np.zeros((1, 1)), np.zeros(1))  # fmt: skip


# what _load sets: the state a rejected reconfiguration restores
_LOADED = ("asm", "dyn", "model", "data", "n_dof", "ctrl_of", "mask", "_morphology", "_asm_json")


@njit(cache=True)
def _joint_features(joints, qpos, qvel, q_d, qd_d, tau_base, tau_max) -> None:
    """Rows ``q, q̇, q_d, q̇_d, q_d − q, τ_base/τ_max`` of the assembly's joints (the first ``len(q_d)`` slots).

    After a blow-up, NaN becomes 0 and ±inf (or a float32 overflow) ±1e6, so observations stay finite.
    """
    for i in range(q_d.shape[0]):
        row = (qpos[i], qvel[i], q_d[i], qd_d[i], q_d[i] - qpos[i], tau_base[i] / tau_max)
        for k in range(6):
            joints[i, k] = row[k]
            x = joints[i, k]
            if not np.isfinite(x):
                joints[i, k] = 0.0 if np.isnan(x) else (1e6 if x > 0 else -1e6)


def check_range(name: str, r: Sequence[float]) -> None:
    """``r`` must be a finite range ``0 <= lo <= hi``; a ``ValueError`` naming the argument otherwise."""
    if len(r) != 2 or not np.all(np.isfinite(r)) or not 0.0 <= r[0] <= r[1]:
        raise ValueError(f"{name}: expected a range 0 <= lo <= hi, got {r}")


class M2rEnv(gym.Env):
    """Base class: subclasses define the task (references, reward, task observation).

    The assembly, its MuJoCo plant and its generated equations change at every reset; the spaces do not:
    joints are padded to ``max_dof`` slots with a mask, modules to ``max_modules`` slots.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}  # noqa: RUF012  (Gymnasium's convention)
    task_dim = 0

    def __init__(
        self,
        n_modules: int | tuple[int, int] = (2, 6),
        branching: bool = True,
        locked_terminal: bool = True,
        split: str | None = "train",
        assembly: Assembly | None = None,
        max_dof: int | None = None,
        max_modules: int | None = None,
        base_controller: str | None = "adaptive",
        controller_gains: str | ControllerConfig = "tuned",
        residual_scale: float | None = None,
        friction_feedforward: bool = False,
        control_hz: int = 50,
        episode_seconds: float = 10.0,
        obs_mode: str = "dict",
        coulomb_range: tuple[float, float] = (0.0, 0.3),
        viscous_range: tuple[float, float] = (0.0, 0.2),
        disturbance_range: tuple[float, float] = (0.0, 0.2),
        payload_range: tuple[float, float] = (0.0, 0.1),
        mass_spread: float = 0.1,
        reconfigure_prob: float = 0.0,
        max_attached: int = 2,
        params: ModuleParams | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
    ) -> None:
        self.params = default_params() if params is None else params
        if assembly is not None:
            if not isinstance(assembly, Assembly):
                raise ValueError(f"assembly: expected an Assembly, got {type(assembly).__name__}")
            lo = hi = assembly.n_modules
            largest_dof = len(assembly.actuated)
        else:
            if isinstance(n_modules, (int, np.integer)):
                n_modules = (int(n_modules), int(n_modules))
            if len(n_modules) != 2 or not 1 <= n_modules[0] <= n_modules[1]:
                raise ValueError(f"n_modules: expected a non-empty range 1 <= lo <= hi, got {n_modules}")
            lo, hi = int(n_modules[0]), int(n_modules[1])
            largest_dof = hi - (1 if locked_terminal and hi > 1 else 0)
        if split not in ("train", "test", None):
            raise ValueError(f"split: expected 'train', 'test' or None, got {split!r}")
        self.max_dof = largest_dof if max_dof is None else int(max_dof)
        if self.max_dof < max(largest_dof, 1):
            raise ValueError(f"max_dof: {max_dof} is below the largest sampled DOF ({largest_dof})")
        if base_controller not in BASE_CONTROLLERS:
            raise ValueError(f"base_controller: expected one of {BASE_CONTROLLERS}, got {base_controller!r}")
        if not isinstance(controller_gains, ControllerConfig) and controller_gains not in GAIN_SETS:
            raise ValueError(f"controller_gains: expected one of {tuple(GAIN_SETS)} or a ControllerConfig, "
                             f"got {controller_gains!r}")  # fmt: skip
        if residual_scale is None:
            residual_scale = 0.1 if base_controller else 1.0
        if not 0.0 <= residual_scale <= 1.0:
            raise ValueError(f"residual_scale: expected a value in [0, 1], got {residual_scale}")
        if not isinstance(control_hz, (int, np.integer)) or control_hz <= 0 or 1000 % control_hz:
            raise ValueError(f"control_hz: expected a divisor of the 1000 Hz physics rate, got {control_hz}")
        if not episode_seconds > 0:
            raise ValueError(f"episode_seconds: expected a positive duration, got {episode_seconds}")
        if obs_mode not in ("dict", "flat"):
            raise ValueError(f"obs_mode: expected 'dict' or 'flat', got {obs_mode!r}")
        for name, r in (("coulomb_range", coulomb_range), ("viscous_range", viscous_range),
                        ("disturbance_range", disturbance_range), ("payload_range", payload_range)):  # fmt: skip
            check_range(name, r)
        if not 0.0 <= mass_spread < 1.0:
            raise ValueError(f"mass_spread: expected a value in [0, 1), got {mass_spread}")
        self.coulomb_range, self.viscous_range = coulomb_range, viscous_range
        self.disturbance_range, self.payload_range, self.mass_spread = disturbance_range, payload_range, mass_spread
        if not 0.0 <= reconfigure_prob <= 1.0:
            raise ValueError(f"reconfigure_prob: expected a probability, got {reconfigure_prob}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        if width < 1 or height < 1:
            raise ValueError(f"width, height: expected positive sizes, got {width}x{height}")
        self.n_range, self.branching, self.locked_terminal, self.split = (lo, hi), branching, locked_terminal, split
        self.fixed_assembly = assembly
        self.base_controller, self.residual_scale = base_controller, float(residual_scale)
        self.friction_feedforward = bool(friction_feedforward)
        self.control_hz, self.episode_seconds, self.obs_mode = int(control_hz), float(episode_seconds), obs_mode
        self.reconfigure_prob, self.max_attached = float(reconfigure_prob), int(max_attached)
        needed = hi + (self.max_attached if reconfigure_prob > 0 else 0)
        self.max_modules = needed if max_modules is None else int(max_modules)
        if self.max_modules < needed:
            raise ValueError(f"max_modules: {max_modules} is below the largest assembly ({needed} modules)")
        self.render_mode, self.width, self.height = render_mode, int(width), int(height)
        self.dt_physics = TIMESTEP  # the models' timestep (m2r_gym.model), checked at every load
        self.substeps = 1000 // self.control_hz
        self.dt = self.substeps * self.dt_physics
        self.tau_max = self.params.torque_limit

        n_actions = self.max_dof * (2 if self.friction_feedforward else 1)
        self.action_space = spaces.Box(-1.0, 1.0, (n_actions,), np.float32)
        parts = {
            "joints": spaces.Box(-np.inf, np.inf, (self.max_dof, JOINT_FEATURES), np.float32),
            "mask": spaces.Box(0.0, 1.0, (self.max_dof,), np.float32),
            "morphology": spaces.Box(-1.0, 1.0, (self.max_modules, MORPHOLOGY_FEATURES), np.float32),
            "task": spaces.Box(-np.inf, np.inf, (max(self.task_dim, 1),), np.float32),
        }
        self._dict_space = spaces.Dict(parts)
        flat = sum(int(np.prod(s.shape)) for s in parts.values())
        self.observation_space = (
            self._dict_space if obs_mode == "dict" else spaces.Box(-np.inf, np.inf, (flat,), np.float32)
        )
        self.controller_gains = controller_gains
        self._controller: Controller | None = (
            make_controller(base_controller, controller_gains) if base_controller else None
        )
        self._renderer = None
        self.asm: Assembly | None = None

    @property
    def controller(self) -> Controller | None:
        """The base controller (``None`` in pure-RL mode)."""
        return self._controller

    # ------------------------------------------------------------------ assemblies and models
    def _draw_assembly(self) -> Assembly:
        if self.fixed_assembly is not None:
            return self.fixed_assembly
        for _ in range(10_000):
            asm = sample_assembly(self.np_random, self.n_range, self.branching, self.locked_terminal)
            if asm.actuated and (self.split is None or split_of(asm) == self.split):
                return asm
        raise RuntimeError(f"no assembly of {self.n_range} modules in the {self.split!r} split after 10000 draws")

    def _load(self, asm: Assembly, mismatch: Mismatch, keep_state: bool = False) -> None:
        """Build the plant and the nominal equations of ``asm``; optionally carry the joint state over."""
        old = (self.model, self.data) if keep_state else None
        self.asm = asm
        self.dyn: GeneratedDynamics = generate(asm, self.params)
        self.model = build_plant(asm, self.params, mismatch, self.np_random, self._mass_factors)
        self.data = mujoco.MjData(self.model)
        if self.model.opt.timestep != self.dt_physics:
            raise RuntimeError(f"model timestep {self.model.opt.timestep} differs from the env's {self.dt_physics}")
        self.n_dof = self.dyn.nv
        self.ctrl_of = actuator_order(self.model, self.dyn.dof_modules)
        self.mask = np.zeros(self.max_dof, np.float32)
        self.mask[: self.n_dof] = 1.0
        if old is not None:
            for m in self.dyn.dof_modules:
                j_new, j_old = self.model.joint(f"m{m}_joint"), old[0].joint(f"m{m}_joint")
                self.data.qpos[j_new.qposadr[0]] = old[1].qpos[j_old.qposadr[0]]
                self.data.qvel[j_new.dofadr[0]] = old[1].qvel[j_old.dofadr[0]]
            self.data.time = old[1].time
        mujoco.mj_forward(self.model, self.data)
        self._morphology = self._encode_morphology(asm)
        self._asm_json = asm.to_json()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _encode_morphology(self, asm: Assembly) -> np.ndarray:
        """Per module slot: way one-hot of its parent edge, reversed flag, parent slot, depth, locked, present."""
        out = np.zeros((self.max_modules, MORPHOLOGY_FEATURES), np.float32)
        depth = asm.depth()
        scale = max(self.max_modules - 1, 1)
        for m in range(asm.n_modules):
            e = asm.parent_edge(m)
            if e is not None:
                out[m, e.way] = 1.0
                out[m, N_WAYS] = 1.0 if e.src == m else 0.0
                out[m, N_WAYS + 1] = asm.parent(m) / scale
            out[m, N_WAYS + 2] = depth[m] / scale
            out[m, N_WAYS + 3] = 1.0 if m in asm.locked else 0.0
            out[m, N_WAYS + 4] = 1.0
        return out

    # ------------------------------------------------------------------ the Gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._attached: list[int] = []
        self._sample_episode()
        asm = self._draw_assembly()
        self._mismatch = replace(self._mismatch, payload_module=asm.leaves[-1])  # stays there on reconfiguration
        self._load(asm, self._mismatch)
        self.t = 0.0
        self.steps = 0
        self._tau_base = np.zeros(self.n_dof)
        if self._controller is not None:
            self._controller.reset(self.dyn, self.dt_physics)
        self._start_task()
        set_friction(self.model, self.params, self._coulomb, self._viscous)
        return self._observation(), self._info({})

    def step(self, action):
        a = self._check_action(action)
        scale = self.residual_scale * self.tau_max
        residual = scale * a[: self.n_dof]
        # friction feed-forward: magnitudes applied along sign(q̇_d) at every physics step (zero when off)
        feedforward = scale * a[self.max_dof : self.max_dof + self.n_dof] if self.friction_feedforward else 0 * residual
        stats = self._simulate(residual, feedforward)
        self.steps += 1
        terms = {}
        unstable = stats.pop("unstable")
        if unstable:
            reward = -10.0
            terms = {f"reward_{k}": 0.0 for k in self.reward_terms}
        else:
            reward, terms = self._reward(stats)
        reconfigured = None
        if not unstable and self.reconfigure_prob > 0 and self.np_random.random() < self.reconfigure_prob:
            reconfigured = self._reconfigure()
        terminated = bool(unstable)
        truncated = bool(not terminated and self.t >= self.episode_seconds - 1e-9)
        info = self._info({**terms, **stats, "unstable": unstable, "reconfigured": reconfigured})
        return self._observation(), float(reward), terminated, truncated, info

    def _check_action(self, action) -> np.ndarray:
        """Actions outside [-1, 1] are clipped; NaN, inf or a wrong shape is a ``ValueError``."""
        n = self.action_space.shape[0]
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action: expected {n} numbers, got {type(action).__name__}") from None
        if a.shape != (n,):
            raise ValueError(f"action: expected shape ({n},), got {a.shape}")
        lo, hi = a.min(initial=0.0), a.max(initial=0.0)
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise ValueError("action: expected finite values, got NaN or inf")
        return a if -1.0 <= lo and hi <= 1.0 else np.clip(a, -1.0, 1.0)

    def _simulate(self, residual: np.ndarray, feedforward: np.ndarray) -> dict[str, Any]:
        """``substeps`` physics steps at 1 kHz with the base controller at each; tracking statistics."""
        times = self.t + np.arange(self.substeps) * self.dt_physics
        q_d, qd_d, qdd_d = self._references(times)
        ctrl, m, d = self._controller, self.model, self.data
        law = ctrl.kernel_args() if ctrl is not None else _NO_LAW
        sums = np.zeros(4)  # Σ e², Σ ė², Σ τ², Σ Δτ² over the substeps
        tau = ctrl.tau if ctrl is not None else self._tau_base
        unstable = run_substeps(MJ_STEP, m._address, d._address, ctrl is not None, *law, d.qpos, d.qvel, d.qacc,
                                d.ctrl, d.qfrc_applied, q_d, qd_d, qdd_d, self._disturbance(times), residual,
                                feedforward, self.tau_max, self.ctrl_of, tau, self._tau_base, self.steps == 0,
                                sums)  # fmt: skip
        self.t = float(times[-1] + self.dt_physics)
        self._q_d, self._qd_d = q_d[-1], qd_d[-1]
        n = max(self.n_dof, 1) * self.substeps
        return {"mse_error": sums[0] / n, "mse_velocity_error": sums[1] / n,
                "mse_torque": sums[2] / n / self.tau_max**2, "mse_torque_step": sums[3] / n,
                "unstable": bool(unstable)}  # fmt: skip

    def _observation(self):
        joints = np.zeros((self.max_dof, JOINT_FEATURES), np.float32)
        _joint_features(joints, self.data.qpos, self.data.qvel, self._q_d, self._qd_d, self._tau_base, self.tau_max)
        task = self._task_observation().astype(np.float32) if self.task_dim else np.zeros(1, np.float32)
        if not np.isfinite(task).all():  # only after a blow-up
            task = np.nan_to_num(task, nan=0.0, posinf=1e6, neginf=-1e6)
        obs = {"joints": joints, "mask": self.mask.copy(), "morphology": self._morphology.copy(), "task": task}
        if self.obs_mode == "dict":
            return obs
        return np.concatenate([obs[k].ravel() for k in ("joints", "mask", "morphology", "task")])

    def _info(self, extra: dict[str, Any]) -> dict[str, Any]:
        return {"assembly": self._asm_json, "n_dof": self.n_dof, "time": self.t, **extra}

    # ------------------------------------------------------------------ reconfiguration
    def _reconfigure(self) -> str | None:
        """Attach a locked payload module to a free connector, or detach the last one attached."""
        detach = self._attached and (len(self._attached) >= self.max_attached or self.np_random.random() < 0.5)
        asm = self.asm
        if detach:
            m = self._attached.pop()
            edges = [e for e in asm.edges if m not in (e.src, e.dst)]
            new = Assembly(asm.n_modules - 1, edges, asm.base, [x for x in asm.locked if x != m])
            self._load(new, self._mismatch, keep_state=True)
            self._after_reconfiguration()
            return f"detached module {m}"
        if asm.n_modules >= self.max_modules:
            return None
        for _ in range(20):
            new = self._try_attach(asm)
            if new is None:
                continue
            before = {k: getattr(self, k) for k in _LOADED}
            self._load(new, self._mismatch, keep_state=True)
            if self.data.ncon:  # the new module would appear inside another one at the current pose
                for k, v in before.items():  # put the previous plant back as it was, without rebuilding it
                    setattr(self, k, v)
                continue
            self._attached.append(new.n_modules - 1)
            self._after_reconfiguration()
            return f"attached module {new.n_modules - 1}"
        return None

    def _try_attach(self, asm: Assembly) -> Assembly | None:
        rng = self.np_random
        host = int(rng.integers(asm.n_modules))
        way = int(rng.integers(N_WAYS))
        new = asm.n_modules
        c1_used = {e.src for e in asm.edges}
        faces_used = {(e.dst, e.face) for e in asm.edges}
        if rng.random() < 0.5 and host not in c1_used:
            edge = Edge(host, new, way)
        elif (host, Edge(0, 0, way).face) not in faces_used:
            edge = Edge(new, host, way)
        else:
            return None
        try:
            return Assembly(new + 1, [*asm.edges, edge], asm.base, [*asm.locked, new])
        except AssemblyError:  # a lattice overlap
            return None

    def _after_reconfiguration(self) -> None:
        if self._controller is not None:
            self._controller.set_model(self.dyn)
        set_friction(self.model, self.params, self._coulomb, self._viscous)

    # ------------------------------------------------------------------ rendering
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from m2r_gym.render import frame_camera

        if self._renderer is None:
            self.model.vis.global_.offwidth = max(self.width, self.model.vis.global_.offwidth)
            self.model.vis.global_.offheight = max(self.height, self.model.vis.global_.offheight)
            self._renderer = mujoco.Renderer(self.model, height=self.height, width=self.width)
            self._camera = mujoco.MjvCamera()
            frame_camera(self.model, self.data, self._camera)  # once per assembly: a steady view
        self._renderer.update_scene(self.data, camera=self._camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None  # GL contexts do not pickle; a new one is made on the next render
        return state

    # ------------------------------------------------------------------ the task (subclasses)
    reward_terms: Sequence[str] = ()

    def _sample_episode(self) -> None:
        """Draw the episode's randomisation (friction, disturbance, mismatch) before the assembly."""
        rng = self.np_random
        self._coulomb = rng.uniform(*self.coulomb_range)
        self._viscous = rng.uniform(*self.viscous_range)
        self._dist = (rng.uniform(*self.disturbance_range), rng.uniform(0.5, 2.0), rng.uniform(0, 2 * np.pi))
        self._mismatch = Mismatch(payload=rng.uniform(*self.payload_range), mass_spread=self.mass_spread)
        self._mass_factors: dict[str, float] = {}  # per block, drawn once per episode (kept on reconfiguration)

    def _start_task(self) -> None:
        raise NotImplementedError

    def _references(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def _disturbance(self, times: np.ndarray) -> np.ndarray:
        amp, freq, phase = self._dist
        return amp * np.sin(2 * np.pi * freq * times + phase)

    def _reward(self, stats: dict[str, float]) -> tuple[float, dict[str, float]]:
        raise NotImplementedError

    def _task_observation(self) -> np.ndarray:
        return np.zeros(0)


class AnalyticBaseline:
    """The analytic baseline as a policy: residual mode with zero action (SB3's ``predict`` signature)."""

    def __init__(self, env: gym.Env) -> None:
        self.action_space = env.action_space

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        batch = np.shape(observation["mask"] if isinstance(observation, dict) else observation)[:-1]
        return np.zeros((*batch, *self.action_space.shape), np.float32), state
