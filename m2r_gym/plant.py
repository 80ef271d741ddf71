"""The MuJoCo plant: what the controllers do not know (friction, disturbance, payload, parameter errors).

The plant is always MuJoCo, never the analytic model. Friction goes through the model (``frictionloss``
for Coulomb friction, added ``damping`` for viscous friction), disturbances through ``qfrc_applied``,
and the model mismatch (a payload on a terminal module, scaled module masses) into the compiled model
only — the controller keeps the nominal generated equations.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from m2r_gym.assembly import Assembly
from m2r_gym.blocks import block_tree
from m2r_gym.model import build_mjspec
from m2r_gym.params import ModuleParams, default_params


@dataclass(frozen=True)
class Disturbances:
    """Friction and external torques switched on during a run (the paper's defaults, docs/paper.md)."""

    start: float = 3.0  #: friction and the sinusoidal disturbance act from this time [s]
    coulomb: float = 0.3  #: Coulomb friction ``c·sign(q̇)`` [N·m]
    viscous: float = 0.2  #: viscous friction ``b·q̇`` [N·m·s/rad]
    amplitude: float = 0.2  #: disturbance ``a·sin(2π f t)`` [N·m]
    frequency: float = 1.0  #: [Hz]
    pulse: float = 1.0  #: a sudden torque on every joint [N·m] ...
    pulse_start: float = 6.0  #: ... from this time [s]
    pulse_end: float = 6.5  #: ... until this one [s]

    def torque(self, t: float) -> float:
        """The external torque on every joint at time ``t`` (friction excluded: it lives in the model)."""
        tau = self.amplitude * np.sin(2 * np.pi * self.frequency * t) if t >= self.start else 0.0
        return tau + (self.pulse if self.pulse_start <= t < self.pulse_end else 0.0)


NO_DISTURBANCES = Disturbances(start=np.inf, pulse=0.0)
PAPER_DISTURBANCES = Disturbances()


@dataclass(frozen=True)
class Mismatch:
    """How the real robot differs from the nominal model the controller was given."""

    payload: float = 0.0  #: extra mass on the terminal module [kg]
    mass_spread: float = 0.0  #: every block's mass and inertia scaled by U(1 − spread, 1 + spread)
    payload_module: int | None = None  #: the module that carries the payload (default: the last leaf)


NO_MISMATCH = Mismatch()


def terminal_block(asm: Assembly, d: float, module: int | None = None) -> str:
    """The outer block (the one farther from the base) of ``module``, by default the last leaf in BFS
    order: where a payload goes, and the tip that Reach-v0 moves."""
    m = asm.leaves[-1] if module is None else module
    blocks = block_tree(asm, d)
    outer = [b for b in blocks if b.module == m and b.parent >= 0 and blocks[b.parent].module == m]
    return outer[0].name if outer else f"m{m}_a"


def build_plant(
    asm: Assembly,
    params: ModuleParams | None = None,
    mismatch: Mismatch = NO_MISMATCH,
    rng: np.random.Generator | None = None,
    mass_factors: dict[str, float] | None = None,
) -> mujoco.MjModel:
    """The real robot: the assembly's MuJoCo model with the mismatch applied (fixed base).

    Each block's mass factor is taken from ``mass_factors`` (block name → factor) or, if missing, drawn
    from ``rng`` and stored there, so a plant rebuilt after a reconfiguration keeps its modules' masses.
    """
    p = default_params() if params is None else params
    spec = build_mjspec(asm, p)
    if mismatch.mass_spread > 0:
        rng = np.random.default_rng() if rng is None else rng
        mass_factors = {} if mass_factors is None else mass_factors
        for body in spec.bodies[1:]:
            if body.name not in mass_factors:
                mass_factors[body.name] = rng.uniform(1 - mismatch.mass_spread, 1 + mismatch.mass_spread)
            k = mass_factors[body.name]
            body.mass = body.mass * k
            body.inertia = np.asarray(body.inertia) * k
    if mismatch.payload > 0:
        holder = spec.body(terminal_block(asm, p.d, mismatch.payload_module))
        r = 0.02  # a small solid sphere at the block's origin
        holder.add_body(name="payload", mass=mismatch.payload, inertia=[0.4 * mismatch.payload * r * r] * 3,
                        explicitinertial=True).add_geom(
            type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0, 0], rgba=[0.2, 0.7, 0.3, 1], contype=0, conaffinity=0,
            group=2, mass=0)  # fmt: skip
    return spec.compile()


def actuator_order(model: mujoco.MjModel, dof_modules: np.ndarray) -> np.ndarray:
    """``ctrl`` index of each joint coordinate (motors are found by name)."""
    return np.array([model.actuator(f"m{m}_motor").id for m in dof_modules], dtype=int)


def set_friction(model: mujoco.MjModel, params: ModuleParams, coulomb: float, viscous: float) -> None:
    """Joint friction of the plant: ``frictionloss`` and ``damping`` on top of the module's own."""
    model.dof_frictionloss[:] = params.frictionloss + coulomb
    model.dof_damping[:] = params.damping + viscous
