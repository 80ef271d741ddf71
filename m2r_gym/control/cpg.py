"""A central pattern generator for any assembly: a travelling wave of joint references over its tree.

    q_d,i(t) = r(t) · A · sin(2π f t − φ_i),   φ_i = Δφ · k_i,   r(t) = smoothstep(t / T_ramp)

``k_i`` is the position of joint ``i``'s module along the tree: its depth from the base (``phase_by =
"depth"``: modules at the same depth move together, branches in step) or its rank in the depth-first
order (``"dfs"``: a wave that runs down one branch after the other). The ramp starts the gait from rest
without a jump in the reference. A controller tracks the references (Locomotion-v0's analytic gait); one
parameter set serves every assembly (``configs/gait.yaml``, tuned by ``m2r tune cpg``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from m2r_gym import schema
from m2r_gym.assembly import Assembly
from m2r_gym.params import ConfigError

PHASE_BY = ("depth", "dfs")
GAIT_CONFIG = Path(__file__).resolve().parents[1] / "configs" / "gait.yaml"


@dataclass(frozen=True)
class CPG:
    """The gait's parameters (one set for every assembly)."""

    amplitude: float = 0.6  #: ``A`` [rad], below the joint limit
    frequency: float = 1.0  #: ``f`` [Hz]
    phase_lag: float = 1.0  #: ``Δφ`` [rad] between consecutive tree positions
    ramp_seconds: float = 1.0  #: ``T_ramp`` [s]
    phase_by: str = "depth"  #: ``"depth"`` or ``"dfs"``

    def __post_init__(self) -> None:
        if not 0.0 <= self.amplitude < np.pi / 2:
            raise ValueError(f"amplitude: expected a value in [0, π/2), got {self.amplitude}")
        if not 0.0 < self.frequency < np.inf:
            raise ValueError(f"frequency: expected a positive frequency, got {self.frequency}")
        if not np.isfinite(self.phase_lag):
            raise ValueError(f"phase_lag: expected a finite value, got {self.phase_lag}")
        if not 0.0 <= self.ramp_seconds < np.inf:
            raise ValueError(f"ramp_seconds: expected a non-negative duration, got {self.ramp_seconds}")
        if self.phase_by not in PHASE_BY:
            raise ValueError(f"phase_by: expected one of {PHASE_BY}, got {self.phase_by!r}")

    def phases(self, asm: Assembly, dof_modules: np.ndarray) -> np.ndarray:
        """``φ_i`` of each joint (modules ``dof_modules``, in the dynamics' joint order)."""
        if self.phase_by == "depth":
            position = asm.depth()
        else:
            position = np.empty(asm.n_modules)
            position[list(asm.traversal("dfs"))] = np.arange(asm.n_modules)
        return self.phase_lag * position[np.asarray(dof_modules, dtype=int)].astype(float)

    def references(self, times: np.ndarray, phases: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``q_d, q̇_d, q̈_d`` at ``times``, each ``(len(times), len(phases))``."""
        t = np.asarray(times, float)[:, None]
        w = 2 * np.pi * self.frequency
        arg = w * t - phases[None, :]
        s, c = np.sin(arg), np.cos(arg)
        r, rd, rdd = _smoothstep(t, self.ramp_seconds)
        A = self.amplitude
        q = r * A * s
        qd = A * (rd * s + r * w * c)
        qdd = A * (rdd * s + 2 * rd * w * c - r * w * w * s)
        return q, qd, qdd

    @classmethod
    def from_yaml(cls, path: str | Path = GAIT_CONFIG) -> CPG:
        """The shipped gait (``configs/gait.yaml``, key ``cpg``); strict about keys and types."""
        doc = schema.load_file(path, ConfigError, "yaml")
        doc = schema.check_keys(doc, {"cpg"}, {"study"}, Path(path).name, ConfigError)
        return schema.flat_dataclass(cls, doc["cpg"], f"{Path(path).name}.cpg", ConfigError)


def _smoothstep(t: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``r = 3x² − 2x³`` of ``x = t/T`` clipped to [0, 1], with its first two time derivatives."""
    if T <= 0:
        one = np.ones_like(t)
        return one, 0 * one, 0 * one
    x = np.clip(t / T, 0.0, 1.0)
    inside = (t > 0) & (t < T)
    return 3 * x**2 - 2 * x**3, np.where(inside, 6 * x * (1 - x) / T, 0.0), np.where(inside, (6 - 12 * x) / T**2, 0.0)
