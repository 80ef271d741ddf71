"""The M2rBot front end: an assembly's blocks merged into link assemblies, as a rigid-body tree (docs/assemblies.md).

Mate edges and locked joints merge blocks into one rigid link assembly; each actuated joint starts a
child link whose frame is the block it reaches (``Ub_i`` from ``Ua_i`` with screw ``+S``, or ``Ua_i``
from ``Ub_i`` with ``−S``). Links are numbered in MuJoCo's depth-first body order, so the coordinates
are exactly MuJoCo's ``qpos``/``qvel``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from m2r_gym.dynamics.tree import GRAVITY, RigidBodyTree
from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.blocks import Block, block_tree
from m2r_gym.robot.lie import adjoint, inv_T, trans
from m2r_gym.robot.params import ModuleParams, default_params
from m2r_gym.robot.ways import NORMALS
from m2r_gym.sim.model import BASES, connector_rotation


@dataclass(frozen=True)
class Link:
    """One link assembly: its blocks, its parent link and the joint that drives it."""

    blocks: tuple[str, ...]
    parent: int
    module: int | None  #: the module whose joint drives this link (``None`` for the root)
    sign: int  #: ``+1`` (crossed ``Ua → Ub``), ``-1`` (``Ub → Ua``), ``0`` for the root


@dataclass(frozen=True, eq=False)
class GeneratedDynamics(RigidBodyTree):
    """The equations of motion of one assembly, generated from its SCM (``m2r_gym.dynamics.generate``).

    Coordinates are MuJoCo's: ``q`` has one angle per actuated module in ``dof_modules`` order (after
    ``(p, quat)`` for a floating base), and ``q̇`` likewise (after ``(ṗ_world, ω_body)``).
    """

    assembly: Assembly | None = None
    links: tuple[Link, ...] = ()
    dof_modules: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    torque_limit: float = np.inf  #: motor torque limit [N·m], the same for every joint

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """Module frames ``{m_i}`` (frames of the ``Ua`` blocks), ``(n_modules, 4, 4)``, in the world frame.

        For a fixed base at the default pose the world frame is the base module's frame.
        """
        T = self.link_poses(q)
        return np.stack([T[self.frames[f"m{m}_a"][0]] @ self.frames[f"m{m}_a"][1]
                         for m in range(self.assembly.n_modules)])  # fmt: skip

    def describe(self) -> str:
        """The SCM and the generated link-assembly structure, as text."""
        asm = self.assembly
        lines = [f"assembly: {asm.n_modules} modules, base {asm.base}, locked {sorted(asm.locked)}",
                 "spatial connection matrix (last row: q, last column: ports, corner: base):",
                 np.array2string(asm.scm(), precision=0, suppress_small=True),
                 f"BFS traversal: {list(asm.traversal('bfs'))}   paths: {asm.paths()}",
                 f"link assemblies ({self.n_links}), coordinates in MuJoCo order:"]  # fmt: skip
        for i, link in enumerate(self.links):
            mass = self.inertia[i][3, 3]
            joint = (
                "root (" + ("free joint" if self.floating else "welded") + ")"
                if i == 0
                else (f"joint m{link.module}_joint, screw {'+' if link.sign > 0 else '-'}S, parent link {link.parent}")
            )
            lines.append(f"  link {i}: blocks {', '.join(link.blocks):32s} mass {mass:.3f} kg  {joint}")  # fmt: skip
        lines.append(f"dof_modules: {self.dof_modules.tolist()}")
        return "\n".join(lines)


def generate(
    asm: Assembly,
    params: ModuleParams | None = None,
    base: str = "fixed",
    base_pose: np.ndarray | None = None,
    gravity: np.ndarray = GRAVITY,
    mass_factors: Mapping[str, float] | None = None,
) -> GeneratedDynamics:
    """Generate the equations of motion of an assembly (the same model :func:`m2r_gym.build_mjspec` builds).

    ``base_pose`` is the base module's pose in the world for a fixed base (default identity); a floating
    base takes its pose from ``q``. ``mass_factors`` (block name → factor, as
    :func:`~m2r_gym.sim.plant.build_plant` draws them) scales those blocks' mass and inertia: the equations of a
    plant whose masses are known.
    """
    if not isinstance(asm, Assembly):
        raise TypeError(f"asm: expected an Assembly, got {type(asm).__name__}")
    if base not in BASES:
        raise ValueError(f"base: expected one of {BASES}, got {base!r}")
    p = default_params() if params is None else params
    blocks = block_tree(asm, p.d)
    factors = {} if mass_factors is None else dict(mass_factors)
    unknown = sorted(set(factors) - {blk.name for blk in blocks})
    if unknown:
        raise ValueError(f"mass_factors: the assembly has no block {unknown[0]!r}")
    if not all(np.isfinite(k) and k > 0 for k in factors.values()):
        raise ValueError(f"mass_factors: expected positive factors, got {factors}")
    order = _depth_first(blocks)

    link_of = np.empty(len(blocks), dtype=int)
    offset = np.empty((len(blocks), 4, 4))  # block frame in its link's frame
    links: list[dict] = []
    homes, screws = [], []
    for b in order:
        blk = blocks[b]
        if blk.parent < 0 or blk.joint_sign:
            parent_link = -1 if blk.parent < 0 else int(link_of[blk.parent])
            link_of[b] = len(links)
            offset[b] = np.eye(4)
            links.append({"blocks": [blk.name], "parent": parent_link, "module": None if blk.parent < 0 else blk.module,
                          "sign": blk.joint_sign})  # fmt: skip
            home = np.eye(4) if blk.parent >= 0 else (np.eye(4) if base_pose is None else np.asarray(base_pose, float))
            homes.append(offset[blk.parent] @ blk.pose if blk.parent >= 0 else home)
            screws.append(np.array([0.0, blk.joint_sign, 0.0, 0.0, 0.0, 0.0]))
        else:
            link_of[b] = link_of[blk.parent]
            offset[b] = offset[blk.parent] @ blk.pose
            links[link_of[b]]["blocks"].append(blk.name)

    inertia = np.zeros((len(links), 6, 6))
    frames: dict[str, tuple[int, np.ndarray]] = {}
    X = adjoint(inv_T(offset))  # twists of each block's link, seen in the block frame
    for b, blk in enumerate(blocks):
        bp = p.ua if blk.side == "a" else p.ub
        inertia[link_of[b]] += factors.get(blk.name, 1.0) * (X[b].T @ bp.spatial_inertia @ X[b])
        frames[blk.name] = (int(link_of[b]), offset[b])
        for k in (1,) if blk.side == "b" else (2, 3, 4):
            frames[f"m{blk.module}_c{k}"] = (int(link_of[b]), offset[b] @ _connector_pose(k, p.d))

    dof_modules = np.array([lk["module"] for lk in links[1:]], dtype=int)
    floating = base == "free"
    return GeneratedDynamics(
        parent=np.array([lk["parent"] for lk in links]),
        home=np.stack(homes),
        screw=np.stack(screws),
        inertia=inertia,
        armature=np.concatenate([np.zeros(6 if floating else 0), np.full(len(dof_modules), p.armature)]),
        floating=floating,
        gravity_vector=np.asarray(gravity, float),
        frames=frames,
        assembly=asm,
        links=tuple(Link(tuple(lk["blocks"]), lk["parent"], lk["module"], lk["sign"]) for lk in links),
        dof_modules=dof_modules,
        torque_limit=p.torque_limit,
    )


def _depth_first(blocks: tuple[Block, ...]) -> list[int]:
    """Pre-order over the block tree, children in the order they were added: MuJoCo's body order."""
    children: list[list[int]] = [[] for _ in blocks]
    for b, blk in enumerate(blocks):
        if blk.parent >= 0:
            children[blk.parent].append(b)
    out, stack = [], [0]
    while stack:
        b = stack.pop()
        out.append(b)
        stack.extend(reversed(children[b]))
    return out


@cache
def _connector_pose(k: int, d: float) -> np.ndarray:
    """Pose of connector ``C_k``'s site in its block: at ``d·n_k``, ``z`` along the outward normal."""
    T = trans(d * NORMALS[k])
    T[:3, :3] = connector_rotation(k)
    return T
