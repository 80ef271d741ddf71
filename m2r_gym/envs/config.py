"""The options every m2r_gym environment shares, as one frozen value validated once (:class:`EnvConfig`).

Each environment extends it with its task's options (``TrackConfig``, ``ReachConfig``,
``LocomotionConfig``); ``gym.make(env_id, **kwargs)`` builds the env's config from the keyword arguments,
and a misspelled one is a ``ValueError`` that lists the valid names.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

import numpy as np

from m2r_gym.control import CONTROLLERS, DEFAULT_GAINS, ControllerConfig, controller_config
from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.params import ModuleParams, default_params
from m2r_gym.sim.hardware import INTEGER_EFFECTS, RANGE_OPTIONS, REALISM_PRESETS
from m2r_gym.sim.model import TIMESTEP

if TYPE_CHECKING:
    from gymnasium.envs.registration import EnvSpec

BASE_CONTROLLERS = (*CONTROLLERS, None)
PHYSICS_HZ = round(1.0 / TIMESTEP)  # the models' physics rate (m2r_gym.sim.model.TIMESTEP)
#: what a reconfiguration event may do: attach or detach a locked payload module ("payload"), an actuated one
#: ("actuated": a joint appears or vanishes)
RECONFIGURE_KINDS = ("payload", "actuated")
MAX_DELAY = 50  # the longest control or sensor delay [physics steps]
MAX_MATE_HZ = 80.0  # the stiffest connector mode that the 1 kHz explicit spring integrates stably (ω·Δt ≈ 0.5)
TIME_TOLERANCE = 1e-9  # [s] an episode ends at the first agent step with t >= episode_seconds - TIME_TOLERANCE

C = TypeVar("C", bound="EnvConfig")
#: what a marked option shapes (:func:`option`): ``"action"``, what an agent's actions mean or what it acts on
#: (an agent is evaluated with its training run's values); ``"observation"``, the observation space's shape
SPACES = ("action", "observation")


def option(default: Any, *spaces: str) -> Any:
    """A config field whose value shapes an agent's ``spaces`` (:data:`SPACES`): the mark that
    :meth:`EnvConfig.space_options` reads, so that no list of option names is kept by hand."""
    unknown = set(spaces) - set(SPACES)
    if unknown:
        raise ValueError(f"spaces: expected some of {SPACES}, got {sorted(unknown)}")
    return dataclasses.field(default=default, metadata={"spaces": frozenset(spaces)})


def check_range(name: str, r: Sequence[float]) -> None:
    """``r`` must be a finite range ``0 <= lo <= hi``; a ``ValueError`` naming the argument otherwise."""
    if len(r) != 2 or not np.all(np.isfinite(r)) or not 0.0 <= r[0] <= r[1]:
        raise ValueError(f"{name}: expected a range 0 <= lo <= hi, got {r}")


def check_weights(**weights: float) -> None:
    """Reward weights must be non-negative numbers."""
    for name, w in weights.items():
        if not w >= 0:
            raise ValueError(f"{name}: expected a non-negative weight, got {w}")


def _is_int(x: Any) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, bool)


@dataclass(frozen=True)
class EnvConfig:
    """The shared options (the Arguments table of :class:`~m2r_gym.envs.base.M2rEnv` documents each)."""

    n_modules: int | tuple[int, int] = option((2, 6), "observation")
    branching: bool = True
    locked_terminal: bool = True
    split: str | None = "train"
    assembly: Assembly | None = None
    max_dof: int | None = option(None, "observation")
    max_modules: int | None = option(None, "observation")
    base_controller: str | None = "adaptive"
    controller_gains: str | ControllerConfig = DEFAULT_GAINS
    residual: str = option("torque", "action")
    residual_scale: float | None = option(None, "action")
    reference_scale: float = option(0.005, "action")
    friction_feedforward: bool = option(False, "action")
    control_hz: int = 50
    episode_seconds: float = 10.0
    obs_mode: str = option("dict", "action", "observation")
    coulomb_range: tuple[float, float] = (0.0, 0.3)
    viscous_range: tuple[float, float] = (0.0, 0.2)
    disturbance_range: tuple[float, float] = (0.0, 0.2)
    payload_range: tuple[float, float] = (0.0, 0.1)
    mass_spread: float = 0.1
    reconfigure_prob: float = option(0.0, "observation")
    reconfigure_kinds: tuple[str, ...] = option(("payload",), "observation")
    max_attached: int = option(2, "observation")
    informed_events: bool = False
    unstable_penalty: float = 10.0
    realism: str | None = None
    control_delay_range: tuple[int, int] = (0, 0)
    sensor_delay_range: tuple[int, int] = (0, 0)
    encoder_resolution_range: tuple[float, float] = (0.0, 0.0)
    encoder_noise_range: tuple[float, float] = (0.0, 0.0)
    torque_ripple_range: tuple[float, float] = (0.0, 0.0)
    torque_speed_range: tuple[float, float] = (0.0, 0.0)
    mate_frequency_range: tuple[float, float] = (0.0, 0.0)
    mate_damping_range: tuple[float, float] = (0.0, 0.0)
    params: ModuleParams | None = None
    render_mode: str | None = None
    width: int = 480
    height: int = 360
    #: options the env no longer takes → what to do instead (the error that a caller passing one gets)
    retired_options: ClassVar[Mapping[str, str]] = {}
    #: what an action may change (``residual``): the torque everywhere; each env adds its own kinds
    residuals: ClassVar[tuple[str, ...]] = ("torque",)

    @classmethod
    def space_options(cls, space: str) -> tuple[str, ...]:
        """The options of this config and of every config that extends it that are marked as shaping
        ``space`` (:func:`option`): ``"action"`` (what an agent's actions mean, the options its evaluation
        copies from its training run) or ``"observation"`` (the observation space's shape)."""
        if space not in SPACES:
            raise ValueError(f"space: expected one of {SPACES}, got {space!r}")
        names: dict[str, None] = {}
        todo = [cls]
        while todo:
            config = todo.pop(0)
            todo += config.__subclasses__()
            names |= {f.name: None for f in dataclasses.fields(config) if space in f.metadata.get("spaces", ())}
        return tuple(names)

    @classmethod
    def from_kwargs(cls: type[C], kwargs: Mapping[str, Any]) -> C:
        """The config of ``gym.make``'s keyword arguments; unknown names are a ``ValueError`` listing the valid ones
        (a retired one's, :attr:`retired_options`, says what to do instead)."""
        retired = sorted(set(kwargs) & set(cls.retired_options))
        if retired:
            raise ValueError("; ".join(f"{k}: no longer an option: {cls.retired_options[k]}" for k in retired))
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(kwargs) - set(names))
        if unknown:
            raise ValueError(f"unknown option(s) {', '.join(unknown)}; valid options: {', '.join(names)}")
        return cls(**kwargs)

    def __post_init__(self) -> None:
        if self.assembly is not None and not isinstance(self.assembly, Assembly):
            raise ValueError(f"assembly: expected an Assembly, got {type(self.assembly).__name__}")
        n = self.n_modules
        pair = (n, n) if _is_int(n) else tuple(n) if isinstance(n, (tuple, list)) else ()
        if len(pair) != 2 or not all(_is_int(x) for x in pair) or not 1 <= pair[0] <= pair[1]:
            raise ValueError(f"n_modules: expected an integer or a range 1 <= lo <= hi of integers, got {n!r}")
        if self.split not in ("train", "test", None):
            raise ValueError(f"split: expected 'train', 'test' or None, got {self.split!r}")
        for name in ("max_dof", "max_modules"):
            v = getattr(self, name)
            if v is not None and not _is_int(v):
                raise ValueError(f"{name}: expected an integer or None, got {v!r}")
        kinds = self.reconfigure_kinds
        if not (isinstance(kinds, (tuple, list)) and kinds and set(kinds) <= set(RECONFIGURE_KINDS)):
            raise ValueError(f"reconfigure_kinds: expected a non-empty subset of {RECONFIGURE_KINDS}, got {kinds!r}")
        object.__setattr__(self, "reconfigure_kinds", tuple(dict.fromkeys(kinds)))  # hashable, duplicates dropped
        if self.max_dof is not None and self.max_dof < max(self.largest_joints, 1):
            raise ValueError(f"max_dof: {self.max_dof} is below the largest DOF ({self.largest_joints}; "
                             f"{self.largest_dof} sampled)")  # fmt: skip
        if self.max_modules is not None and self.max_modules < self.largest_assembly:
            raise ValueError(f"max_modules: {self.max_modules} is below the largest assembly "
                             f"({self.largest_assembly} modules)")  # fmt: skip
        if self.base_controller not in BASE_CONTROLLERS:
            raise ValueError(f"base_controller: expected one of {BASE_CONTROLLERS}, got {self.base_controller!r}")
        if not isinstance(self.controller_gains, ControllerConfig):
            try:  # a shipped name or a gains file (m2r tune --out), read now: a bad one fails here
                controller_config(self.controller_gains)
            except ValueError as exc:
                raise ValueError(f"controller_gains: {exc}; or a ControllerConfig") from None
        if not 0.0 <= self.action_scale <= 1.0:
            raise ValueError(f"residual_scale: expected a value in [0, 1], got {self.residual_scale}")
        if self.residual not in self.residuals:
            raise ValueError(f"residual: expected one of {self.residuals}, got {self.residual!r}")
        if self.residual != "torque" and (self.base_controller is None or self.friction_feedforward):
            raise ValueError(f"residual={self.residual!r}: needs a base controller to track the references, and no "
                             "friction_feedforward")  # fmt: skip
        if not 0.0 < self.reference_scale < np.pi / 2:
            raise ValueError(f"reference_scale: expected an angle in (0, π/2) rad, got {self.reference_scale}")
        if not _is_int(self.control_hz) or self.control_hz <= 0 or PHYSICS_HZ % self.control_hz:
            raise ValueError(f"control_hz: expected a divisor of the {PHYSICS_HZ} Hz physics rate, "
                             f"got {self.control_hz}")  # fmt: skip
        if not self.episode_seconds > 0:
            raise ValueError(f"episode_seconds: expected a positive duration, got {self.episode_seconds}")
        if self.obs_mode not in ("dict", "flat"):
            raise ValueError(f"obs_mode: expected 'dict' or 'flat', got {self.obs_mode!r}")
        for name in ("coulomb_range", "viscous_range", "disturbance_range", "payload_range"):
            check_range(name, getattr(self, name))
        if not 0.0 <= self.mass_spread < 1.0:
            raise ValueError(f"mass_spread: expected a value in [0, 1), got {self.mass_spread}")
        if not 0.0 <= self.reconfigure_prob <= 1.0:
            raise ValueError(f"reconfigure_prob: expected a probability, got {self.reconfigure_prob}")
        if not _is_int(self.max_attached) or self.max_attached < 0:
            raise ValueError(f"max_attached: expected a non-negative integer, got {self.max_attached!r}")
        if not isinstance(self.informed_events, (bool, np.bool_)):
            raise ValueError(f"informed_events: expected True or False, got {self.informed_events!r}")
        if not 0.0 <= self.unstable_penalty < np.inf:
            raise ValueError(f"unstable_penalty: expected a finite non-negative value, got {self.unstable_penalty}")
        if self.realism is not None and self.realism not in REALISM_PRESETS:
            raise ValueError(f"realism: expected None or one of {tuple(REALISM_PRESETS)}, got {self.realism!r}")
        for name, option in RANGE_OPTIONS.items():
            r = getattr(self, option)
            check_range(option, r)
            if name in INTEGER_EFFECTS and not (all(_is_int(x) for x in r) and r[1] <= MAX_DELAY):
                raise ValueError(f"{option}: expected whole physics steps, at most {MAX_DELAY}, got {r}")
        for option, top in (("encoder_resolution_range", 0.1), ("torque_ripple_range", 1.0),
                            ("torque_speed_range", 1.0), ("encoder_noise_range", 0.1),
                            ("mate_damping_range", 10.0)):  # fmt: skip
            if getattr(self, option)[1] >= top:
                raise ValueError(f"{option}: expected values below {top}, got {getattr(self, option)}")
        if self.mate_frequency_range[1] > MAX_MATE_HZ:
            raise ValueError(f"mate_frequency_range: at most {MAX_MATE_HZ} Hz (the 1 kHz physics step's explicit "
                             f"springs), got {self.mate_frequency_range}")  # fmt: skip
        if self.render_mode not in (None, "rgb_array", "human"):
            raise ValueError(f"render_mode: expected None, 'rgb_array' or 'human', got {self.render_mode!r}")
        if not (_is_int(self.width) and _is_int(self.height)) or self.width < 1 or self.height < 1:
            raise ValueError(f"width, height: expected positive sizes, got {self.width}x{self.height}")

    # derived values: properties, so that dataclasses.replace never carries a stale one
    @property
    def n_range(self) -> tuple[int, int]:
        """The range of assembly sizes drawn at reset (a fixed assembly's own size)."""
        if self.assembly is not None:
            return self.assembly.n_modules, self.assembly.n_modules
        n = self.n_modules
        return (int(n), int(n)) if _is_int(n) else (int(n[0]), int(n[1]))

    @property
    def largest_dof(self) -> int:
        """The most joints an assembly drawn by this config has."""
        if self.assembly is not None:
            return len(self.assembly.actuated)
        hi = self.n_range[1]
        return hi - (1 if self.locked_terminal and hi > 1 else 0)

    @property
    def largest_joints(self) -> int:
        """The most joints an assembly has, actuated modules attached by reconfiguration included."""
        attached = self.reconfigure_prob > 0 and "actuated" in self.reconfigure_kinds
        return self.largest_dof + (self.max_attached if attached else 0)

    @property
    def largest_assembly(self) -> int:
        """The most modules an assembly has, payload modules attached by reconfiguration included."""
        return self.n_range[1] + (self.max_attached if self.reconfigure_prob > 0 else 0)

    @property
    def dof_slots(self) -> int:
        """Joint slots of the padded spaces (``max_dof``, by default the largest DOF an episode can reach)."""
        return self.largest_joints if self.max_dof is None else int(self.max_dof)

    @property
    def module_slots(self) -> int:
        """Module slots of the morphology observation (``max_modules``, by default the largest assembly)."""
        return self.largest_assembly if self.max_modules is None else int(self.max_modules)

    @property
    def action_scale(self) -> float:
        """``residual_scale``, resolved: 0.1 over a base controller, 1 for pure RL."""
        if self.residual_scale is not None:
            return float(self.residual_scale)
        return 0.1 if self.base_controller else 1.0

    @property
    def module_params(self) -> ModuleParams:
        """The module parameters (``configs/module.yaml`` unless ``params`` is given)."""
        return default_params() if self.params is None else self.params

    @property
    def hardware_ranges(self) -> dict[str, tuple[float, float]]:
        """Each hardware effect's range (:mod:`m2r_gym.sim.hardware`): the option's own, or the ``realism``
        preset's where the option was left at its default (off)."""
        preset = REALISM_PRESETS.get(self.realism, {})
        return {o: preset.get(o, getattr(self, o)) if getattr(self, o) == (0, 0) else getattr(self, o)
                for o in RANGE_OPTIONS.values()}  # fmt: skip

    @property
    def substeps(self) -> int:
        """Physics steps per agent step."""
        return PHYSICS_HZ // self.control_hz

    @property
    def episode_steps(self) -> int | float:
        """Agent steps per episode: ``step()`` truncates at the first step that reaches ``episode_seconds``
        (``inf`` for an endless episode)."""
        if math.isinf(self.episode_seconds):
            return math.inf
        return max(1, math.ceil((self.episode_seconds - TIME_TOLERANCE) * self.control_hz))


def check_time_limit(config: EnvConfig, spec: EnvSpec | None = None, max_episode_steps: int | None = None) -> None:
    """Refuse a ``TimeLimit`` that would end an episode before the env does (``ValueError``).

    The env truncates its episodes itself, after ``config.episode_steps``; a TimeLimit of fewer steps
    would cut them short, silently. ``max_episode_steps`` is the limit where the caller knows it
    (``gym.make_vec`` passes it to a vector entry point). Otherwise ``spec`` is the env's own
    (``env.unwrapped.spec``, ``None`` for an env built from its class): ``gym.make`` wraps the env in a
    TimeLimit of the id's registered ``max_episode_steps`` and never tells the env about a
    ``max_episode_steps`` argument of its own, so the registered value is the one checked, and episodes
    longer than it need an id registered with them (or the class, which has no TimeLimit). Shorter
    episodes are fine: the env ends them first, and ``max_episode_steps`` stays an upper bound.
    """
    from gymnasium.envs.registration import registry

    limit, what, fix = max_episode_steps, f"max_episode_steps={max_episode_steps}", "pass max_episode_steps={n}"
    if limit is None and spec is not None and spec.id in registry:
        limit = registry[spec.id].max_episode_steps
        what = (f"the {limit} of {spec.id}'s registered max_episode_steps, at which gym.make's TimeLimit would "
                f"cut every episode short")  # fmt: skip
        fix = ("for longer episodes register an id with these options and max_episode_steps={n} "
               "(gymnasium.register), or build the env from its class, which has no TimeLimit")  # fmt: skip
    n = config.episode_steps
    if limit is not None and n > limit:
        raise ValueError(f"episode_seconds: {config.episode_seconds} s at control_hz={config.control_hz} is "
                         f"{n} agent steps, more than {what}; {fix.format(n=n)}")  # fmt: skip
