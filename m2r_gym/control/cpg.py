"""Central pattern generators for any assembly: each joint follows a sine wave of one common frequency.

    q_d,m(t) = r(t) · (A_m · sin(2π f t − φ_m) + o_m),   r(t) = smoothstep(t / T_ramp)

:class:`ModuleGait` is the general gait of one assembly: an amplitude ``A_m``, a phase ``φ_m`` and an
offset ``o_m`` per module (the joint of module ``m``), one frequency ``f``. :class:`CPG` is the one-for-all
special case that serves every assembly (``configs/gait.yaml``, tuned by ``m2r tune cpg``): one amplitude,
no offset, and a travelling wave over the tree, ``φ_m = Δφ · k_m``, where ``k_m`` is module ``m``'s
position along the tree: its depth from the base (``phase_by = "depth"``: modules at the same depth move
together, branches in step) or its rank in the depth-first order (``"dfs"``: a wave that runs down one
branch after the other). :meth:`CPG.for_assembly` gives its :class:`ModuleGait`. The ramp starts the gait
from rest without a jump in the reference. A controller tracks the references (Locomotion-v0's analytic
gait). Locomotion-v0 takes either, or any :class:`GaitSource` (a learned gait student, say), which gives a
:class:`ModuleGait` for each assembly.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from m2r_gym.robot import schema
from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.params import ConfigError
from m2r_gym.util.resources import CONFIGS

PHASE_BY = ("depth", "dfs")
GAIT_CONFIG = CONFIGS / "gait.yaml"
MAX_AMPLITUDE = np.pi / 2  #: [rad] the joint limit: a gait's amplitudes stay below it
#: the searched range of each gait parameter, ``(low, high)``: the gait searches' boxes
#: (:mod:`m2r_gym.search.gait`, ``m2r tune cpg``), and where the gait student's outputs stay
GAIT_BOUNDS = {"amplitude": (0.1, 1.4), "frequency": (0.2, 3.0), "phase_lag": (-np.pi, np.pi)}


def _check_ramp(ramp_seconds: float) -> None:
    if not 0.0 <= ramp_seconds < np.inf:
        raise ValueError(f"ramp_seconds: expected a non-negative duration, got {ramp_seconds}")


def _check_frequency(frequency: float) -> None:
    if not 0.0 < frequency < np.inf:
        raise ValueError(f"frequency: expected a positive frequency, got {frequency}")


@dataclass(frozen=True)
class ModuleGait:
    """A gait for one assembly: module ``m``'s joint follows ``r(t) · (A_m sin(2π f t − φ_m) + o_m)``.

    ``amplitudes``, ``phases`` and ``offsets`` have one entry per module of the assembly, in module order;
    ``offsets`` may be left empty (no offsets). The per-module gait search (:mod:`m2r_gym.search.gait`) and
    the expert library (:mod:`m2r_gym.search.experts`) find these; :meth:`CPG.for_assembly` gives the one-for-all
    gait's."""

    frequency: float  #: ``f`` [Hz], common to every joint
    amplitudes: tuple[float, ...]  #: ``A_m`` [rad], in [0, π/2)
    phases: tuple[float, ...]  #: ``φ_m`` [rad]
    offsets: tuple[float, ...] = ()  #: ``o_m`` [rad]; empty: none
    ramp_seconds: float = 1.0  #: ``T_ramp`` [s]

    def __post_init__(self) -> None:
        _check_frequency(self.frequency)
        _check_ramp(self.ramp_seconds)
        for name in ("amplitudes", "phases", "offsets"):
            values = getattr(self, name)
            try:
                values = tuple(float(v) for v in values)
            except (TypeError, ValueError):
                raise ValueError(f"{name}: expected a sequence of numbers, got {values!r}") from None
            if not all(np.isfinite(values)):
                raise ValueError(f"{name}: expected finite values, got {values}")
            object.__setattr__(self, name, values)
        n = len(self.amplitudes)
        if n == 0 or len(self.phases) != n or len(self.offsets) not in (0, n):
            raise ValueError(f"gait: expected one amplitude, phase (and offset) per module, got "
                             f"{n}, {len(self.phases)} and {len(self.offsets)}")  # fmt: skip
        if not all(0.0 <= a < MAX_AMPLITUDE for a in self.amplitudes):
            raise ValueError(f"amplitudes: expected values in [0, π/2), got {self.amplitudes}")

    @property
    def n_modules(self) -> int:
        return len(self.amplitudes)

    def joint_waves(self, dof_modules: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, φ, o)`` of each joint (modules ``dof_modules``, in the dynamics' joint order)."""
        m = np.asarray(dof_modules, dtype=int)
        offsets = np.asarray(self.offsets) if self.offsets else np.zeros(self.n_modules)
        return np.asarray(self.amplitudes)[m], np.asarray(self.phases)[m], offsets[m]

    def references(self, times: np.ndarray, dof_modules: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``q_d, q̇_d, q̈_d`` at ``times``, each ``(len(times), len(dof_modules))``."""
        t = np.asarray(times, float)
        amplitude, phase, offset = self.joint_waves(dof_modules)
        zero = np.zeros_like(amplitude)
        w = 2 * np.pi * self.frequency
        return waves(w * t, w, amplitude, zero, phase, zero, offset, zero, ramp_profile(t, self.ramp_seconds))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types (the expert library's format)."""
        return {"frequency": self.frequency, "amplitudes": list(self.amplitudes), "phases": list(self.phases),
                "offsets": list(self.offsets), "ramp_seconds": self.ramp_seconds}  # fmt: skip

    @classmethod
    def from_dict(cls, doc: Any, where: str = "gait") -> ModuleGait:
        """Strict about keys and types: a :class:`ConfigError` naming the field."""
        doc = schema.check_keys(doc, {"frequency", "amplitudes", "phases"}, {"offsets", "ramp_seconds"}, where,
                                ConfigError)  # fmt: skip
        try:
            return cls(**doc)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{where}: {exc}") from None


@runtime_checkable
class GaitSource(Protocol):
    """Anything that gives each assembly a gait: Locomotion-v0's ``gait`` option takes one (a
    :class:`~m2r_gym.learning.gait_student.GaitStudent`, say) besides a :class:`CPG` or a :class:`ModuleGait`."""

    def gait_for(self, asm: Assembly) -> ModuleGait:
        """The gait of ``asm``."""
        ...


@dataclass(frozen=True)
class CPG:
    """The one-for-all gait: one parameter set for every assembly (see the module's docstring)."""

    amplitude: float = 0.6  #: ``A`` [rad], below the joint limit
    frequency: float = 1.0  #: ``f`` [Hz]
    phase_lag: float = 1.0  #: ``Δφ`` [rad] between consecutive tree positions
    ramp_seconds: float = 1.0  #: ``T_ramp`` [s]
    phase_by: str = "depth"  #: ``"depth"`` or ``"dfs"``

    def __post_init__(self) -> None:
        if not 0.0 <= self.amplitude < MAX_AMPLITUDE:
            raise ValueError(f"amplitude: expected a value in [0, π/2), got {self.amplitude}")
        _check_frequency(self.frequency)
        if not np.isfinite(self.phase_lag):
            raise ValueError(f"phase_lag: expected a finite value, got {self.phase_lag}")
        _check_ramp(self.ramp_seconds)
        if self.phase_by not in PHASE_BY:
            raise ValueError(f"phase_by: expected one of {PHASE_BY}, got {self.phase_by!r}")

    def module_phases(self, asm: Assembly) -> np.ndarray:
        """``φ_m = Δφ · k_m`` of each module of ``asm``."""
        if self.phase_by == "depth":
            position = asm.depth().astype(float)
        else:
            position = np.empty(asm.n_modules)
            position[list(asm.traversal("dfs"))] = np.arange(asm.n_modules)
        return self.phase_lag * position

    def for_assembly(self, asm: Assembly) -> ModuleGait:
        """This gait on ``asm``, as the general :class:`ModuleGait`: the same amplitude for every module, the
        travelling wave's phases, no offsets."""
        n = asm.n_modules
        return ModuleGait(self.frequency, (self.amplitude,) * n, tuple(self.module_phases(asm)),
                          ramp_seconds=self.ramp_seconds)  # fmt: skip

    @classmethod
    def from_yaml(cls, path: str | Path = GAIT_CONFIG) -> CPG:
        """The shipped gait (``configs/gait.yaml``, key ``cpg``); strict about keys and types."""
        doc = schema.load_file(path, ConfigError, "yaml")
        doc = schema.check_keys(doc, {"cpg"}, {"study"}, Path(path).name, ConfigError)
        return schema.flat_dataclass(cls, doc["cpg"], f"{Path(path).name}.cpg", ConfigError)


def waves(
    psi: np.ndarray,
    psi_rate: float,
    amplitude: np.ndarray,
    amplitude_rate: np.ndarray,
    phase: np.ndarray,
    phase_rate: np.ndarray,
    offset: np.ndarray,
    offset_rate: np.ndarray,
    ramp: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q = r · (A sin(ψ − φ) + o)`` and its first two time derivatives, every joint at once.

    ``psi`` is the oscillator's phase at each time (``2π f t`` for a fixed gait), ``psi_rate`` its rate
    ``2π f``; ``amplitude``, ``phase``, ``offset`` are per joint, constant (rates 0) or, where an agent
    modulates the gait (Locomotion-v0's ``residual="gait"``), ``(len(psi), n)`` arrays that change at the
    constant per-joint ``*_rate`` over an agent step. ``ramp`` is ``(r, ṙ, r̈)`` at each time."""
    r, rd, rdd = (x[:, None] for x in ramp)
    u = psi[:, None] - phase
    w = psi_rate - phase_rate
    s, c = np.sin(u), np.cos(u)
    moving = amplitude_rate * s + offset_rate  # (the terms are grouped so that a fixed gait adds exact zeros)
    q = r * amplitude * s + r * offset
    qd = amplitude * (rd * s + r * w * c) + rd * offset + r * moving
    qdd = amplitude * (rdd * s + 2 * rd * w * c - r * w * w * s) + rdd * offset + 2 * rd * moving
    return q, qd, qdd + 2 * r * amplitude_rate * c * w


def ramp_profile(t: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ramp ``r = 3x² − 2x³`` of ``x = t/T`` clipped to [0, 1], with its first two time derivatives."""
    if T <= 0:
        one = np.ones_like(t)
        return one, 0 * one, 0 * one
    x = np.clip(t / T, 0.0, 1.0)
    inside = (t > 0) & (t < T)
    return 3 * x**2 - 2 * x**3, np.where(inside, 6 * x * (1 - x) / T, 0.0), np.where(inside, (6 - 12 * x) / T**2, 0.0)
