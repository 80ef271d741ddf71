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

from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.blocks import block_tree
from m2r_gym.robot.params import ModuleParams, default_params
from m2r_gym.sim.model import COLLISION_GROUP, build_mjspec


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
    mate_frequency: float = 0.0  #: compliant mates: hidden 3-axis springs that ring at this [Hz]; 0: rigid
    mate_damping: float = 0.0  #: ... with this damping ratio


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
    base: str = "fixed",
) -> mujoco.MjModel:
    """The real robot: the assembly's MuJoCo model with the mismatch applied (``base`` as in
    :func:`~m2r_gym.sim.model.build_mjspec`; a free base starts at the origin, see :func:`rest_on_floor`).

    Each block's mass factor is taken from ``mass_factors`` (block name → factor) or, if missing, drawn
    from ``rng`` and stored there, so a plant rebuilt after a reconfiguration keeps its modules' masses.
    """
    p = default_params() if params is None else params
    spec = build_mjspec(asm, p, base, base_pose=np.eye(4))
    if mismatch.mass_spread > 0:
        rng = np.random.default_rng() if rng is None else rng
        mass_factors = {} if mass_factors is None else mass_factors
        for body in spec.bodies[1:]:
            if body.name not in mass_factors:
                mass_factors[body.name] = rng.uniform(1 - mismatch.mass_spread, 1 + mismatch.mass_spread)
            k = mass_factors[body.name]
            body.mass = body.mass * k
            body.inertia = np.asarray(body.inertia) * k
    if mismatch.mate_frequency > 0:
        _add_mate_joints(spec, asm, p.d)
    if mismatch.payload > 0:
        holder = spec.body(terminal_block(asm, p.d, mismatch.payload_module))
        r = 0.02  # a small solid sphere at the block's origin
        holder.add_body(name="payload", mass=mismatch.payload, inertia=[0.4 * mismatch.payload * r * r] * 3,
                        explicitinertial=True).add_geom(
            type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0, 0], rgba=[0.2, 0.7, 0.3, 1], contype=0, conaffinity=0,
            group=2, mass=0)  # fmt: skip
    model = spec.compile()
    if mismatch.mate_frequency > 0:
        _tune_mates(model, mismatch.mate_frequency, mismatch.mate_damping)
    return model


MATE_AXES = "xyz"


def _add_mate_joints(spec: mujoco.MjSpec, asm: Assembly, d: float) -> None:
    """Make every mate between two modules compliant: three hidden hinges (``m{i}_mate_x/y/z``, about the
    child block's axes, at the middle of the two mated faces), their springs and dampers set by
    :func:`_tune_mates`. No motor drives them and no controller knows them: "the vibration caused by the two
    adjacent modules to be unstably locked"."""
    blocks = block_tree(asm, d)
    for blk in blocks:
        if blk.parent < 0 or blocks[blk.parent].module == blk.module:
            continue
        R, t = blk.pose[:3, :3], blk.pose[:3, 3]
        body = spec.body(blk.name)
        for k, axis in enumerate(MATE_AXES):
            body.add_joint(name=f"m{blk.module}_mate_{axis}", type=mujoco.mjtJoint.mjJNT_HINGE, pos=-0.5 * R.T @ t,
                           axis=np.eye(3)[k])  # fmt: skip


def _tune_mates(model: mujoco.MjModel, frequency: float, damping_ratio: float) -> None:
    """Each mate hinge's spring ``k = I ω²`` and damper ``c = 2 ζ I ω`` (``ω = 2π·frequency``), ``I`` the inertia
    it moves at the rest pose (its diagonal entry of the plant's mass matrix): every mate rings at
    ``frequency`` when the rest of the robot is held. A frequency rather than a stiffness keeps the explicit
    spring stable at the 1 kHz physics step for any module's inertia (``ω·Δt ≤ 0.5`` up to 80 Hz)."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    w = 2 * np.pi * frequency
    for j in range(model.njnt):
        if is_mate_joint(model.joint(j).name):
            v = model.jnt_dofadr[j]
            model.jnt_stiffness[j] = M[v, v] * w * w
            model.dof_damping[v] = 2 * damping_ratio * M[v, v] * w


def is_mate_joint(name: str) -> bool:
    """Whether a plant joint is a hidden connector hinge (:func:`build_plant` with compliant mates)."""
    return "_mate_" in name


_SPHERE_DIRECTIONS = np.array([[x, y, z] for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)
                               if (x, y, z) != (0, 0, 0)], float)  # fmt: skip
_SPHERE_DIRECTIONS /= np.linalg.norm(_SPHERE_DIRECTIONS, axis=1)[:, None]


def rest_on_floor(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Put a free base at rest on the floor at the current joint angles; returns the stability margin [m].

    A rigid body rests on a face of the convex hull of its collision geometry: among the hull's faces
    that the centre of mass projects onto, take the one where it projects deepest inside (the most stable
    rest), turn the robot so that face points down, and lower it until its lowest collision geometry
    touches the floor (``z = 0``): no fall at the start, no penetration. (Spheres enter the hull as 26
    points on their surface; the lowering uses the exact shapes.) Only the free joint's ``qpos`` changes:
    run ``mj_forward`` after (``build_sim`` does).
    """
    from scipy.spatial import ConvexHull

    mujoco.mj_kinematics(model, data)
    pts = _collision_points(model, data, sphere_points=True)
    mass = model.body_mass[1:]
    com = (data.xipos[1:] * mass[:, None]).sum(axis=0) / mass.sum()
    hull = ConvexHull(pts)
    best, best_margin = _most_stable_face(pts, hull.simplices, hull.equations, com)
    R = _rotation_onto(best, np.array([0.0, 0.0, -1.0]))  # the face's outward normal points down
    R0 = data.xmat[1].reshape(3, 3)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, (R @ R0).ravel())
    data.qpos[3:7] = quat
    mujoco.mj_kinematics(model, data)
    data.qpos[2] -= _collision_points(model, data)[:, 2].min()
    return best_margin


_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)


def _collision_points(model: mujoco.MjModel, data: mujoco.MjData, sphere_points: bool = False) -> np.ndarray:
    """The corners of every collision box and the lowest point of every collision sphere (with
    ``sphere_points``: 26 points on its surface), in the world."""
    geoms = np.flatnonzero(model.geom_group == COLLISION_GROUP)  # not the visual meshes or the floor
    sphere = model.geom_type[geoms] == mujoco.mjtGeom.mjGEOM_SPHERE
    s, b = geoms[sphere], geoms[~sphere]
    dirs = _SPHERE_DIRECTIONS if sphere_points else np.array([[0.0, 0.0, -1.0]])
    on_spheres = data.geom_xpos[s, None, :] + model.geom_size[s, 0, None, None] * dirs[None]
    R = data.geom_xmat[b].reshape(-1, 3, 3)
    corners = data.geom_xpos[b, None, :] + np.einsum("gij,gkj->gki", R, _CORNERS[None] * model.geom_size[b, None, :])
    return np.concatenate([on_spheres.reshape(-1, 3), corners.reshape(-1, 3)])


def _most_stable_face(
    pts: np.ndarray, simplices: np.ndarray, equations: np.ndarray, com: np.ndarray
) -> tuple[np.ndarray, float]:
    """``(outward normal, margin)`` of the hull face on which the centre of mass projects deepest inside.

    A face is the set of hull triangles with one plane (qhull's ``n·x + b``, coplanar triangles share it);
    the centre of mass rests on it when its projection falls inside one of them, and the margin is the
    projection's distance to the face's boundary (the edges that only one of its triangles has).
    """
    n = equations[:, :3]
    keys = np.round(n, 9)
    p = com - (n @ com + equations[:, 3])[:, None] * n  # the projection onto each triangle's plane
    a, b, c = (pts[simplices[:, k]] for k in range(3))
    sides = [np.einsum("ij,ij->i", np.cross(v - u, p - u), n) for u, v in ((a, b), (b, c), (c, a))]
    under = (sides[0] >= -1e-12) & (sides[1] >= -1e-12) & (sides[2] >= -1e-12)
    best, best_margin = np.array([0.0, 0.0, -1.0]), -np.inf
    candidates = np.flatnonzero(under)
    _, first = np.unique(keys[candidates], axis=0, return_index=True)
    for k in candidates[first]:  # one triangle of each face under the centre of mass
        tri = simplices[np.all(keys == keys[k], axis=1)]  # the face's triangles
        edges, counts = np.unique(np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1),
                                  axis=0, return_counts=True)  # fmt: skip
        A, B = pts[edges[counts == 1, 0]], pts[edges[counts == 1, 1]]
        margin = float(np.min(np.linalg.norm(np.cross(B - A, p[k] - A), axis=1) / np.linalg.norm(B - A, axis=1)))
        if margin > best_margin:
            best, best_margin = n[k], margin
    return best, best_margin


def _rotation_onto(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation that turns unit vector ``a`` onto unit vector ``b``."""
    v, c = np.cross(a, b), float(a @ b)
    if c < -1 + 1e-12:  # opposite: half a turn about any axis normal to a
        axis = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    V = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + V + V @ V / (1 + c)


def actuator_order(model: mujoco.MjModel, dof_modules: np.ndarray) -> np.ndarray:
    """``ctrl`` index of each joint coordinate (motors are found by name)."""
    return np.array([model.actuator(f"m{m}_motor").id for m in dof_modules], dtype=int)


def set_friction(model: mujoco.MjModel, params: ModuleParams, coulomb: float, viscous: float) -> None:
    """Joint friction of the plant: ``frictionloss`` and ``damping`` on top of the module's own (the hidden
    connector hinges keep their own damping, no friction)."""
    dofs = [i for i in range(model.nv) if not is_mate_joint(model.joint(model.dof_jntid[i]).name)]
    model.dof_frictionloss[dofs] = params.frictionloss + coulomb
    model.dof_damping[dofs] = params.damping + viscous
