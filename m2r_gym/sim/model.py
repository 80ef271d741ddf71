"""MuJoCo models of assemblies, built programmatically with ``mujoco.MjSpec`` (docs/assemblies.md).

Names: bodies ``m{i}_a`` / ``m{i}_b``, joints ``m{i}_joint``, motors ``m{i}_motor``, connector sites
``m{i}_c{k}``; the floating base's free joint is ``root``. Joint order in ``qpos`` is MuJoCo's own
(depth-first over the body tree): map by name with :func:`joint_modules`, never by assumption.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from xml.etree import ElementTree

import mujoco
import numpy as np

from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.blocks import Block, block_tree
from m2r_gym.robot.params import ModuleParams, default_params
from m2r_gym.robot.ways import NORMALS

BASES = ("fixed", "free")

_UA_RGBA = (0.20, 0.40, 0.75, 1.0)
_UB_RGBA = (0.95, 0.55, 0.15, 1.0)
_LOCKED_RGBA = (0.55, 0.55, 0.55, 1.0)
_COLLISION_RGBA = (0.9, 0.1, 0.1, 0.3)
_VISUAL_GROUP, COLLISION_GROUP, _SITE_GROUP = 2, 3, 4  # geom groups; collision geoms are group COLLISION_GROUP


TIMESTEP = 0.001  # [s]: the physics step of every model (1 kHz, the rate of the control laws)


def build_mjspec(
    asm: Assembly,
    params: ModuleParams | None = None,
    base: str = "fixed",
    base_pose: np.ndarray | None = None,
    floor: bool | None = None,
    contact_pairs: bool | None = None,
) -> mujoco.MjSpec:
    """The MuJoCo spec of an assembly.

    Args:
        asm: the assembly.
        params: module parameters (default: ``configs/module.yaml``).
        base: ``"fixed"`` (base module's ``Ua`` welded to the world) or ``"free"`` (a free joint).
        base_pose: 4×4 pose of the base module frame in the world. Default: the origin for a fixed
            base; for a free base, lifted so that the lowest module rests on the floor.
        floor: add a ground plane (default: only for a free base).
        contact_pairs: list the colliding geom pairs explicitly instead of using MuJoCo's broadphase
            (the same contacts, a cheaper ``mj_step``); default: up to ``MAX_PAIRED_BLOCKS`` blocks.
    """
    if not isinstance(asm, Assembly):
        raise TypeError(f"asm: expected an Assembly, got {type(asm).__name__}")
    if base not in BASES:
        raise ValueError(f"base: expected one of {BASES}, got {base!r}")
    p = default_params() if params is None else params
    floor = (base == "free") if floor is None else floor
    if base_pose is None:
        base_pose = np.eye(4)
        if base == "free":
            lowest = asm.module_frames(None, p.d)[:, 2, 3].min()
            base_pose[2, 3] = p.d - lowest + 1e-3
    base_pose = np.asarray(base_pose, dtype=float)
    if base_pose.shape != (4, 4) or not np.all(np.isfinite(base_pose)):
        raise ValueError(f"base_pose: expected a finite 4x4 homogeneous transform, got shape {base_pose.shape}")

    spec = mujoco.MjSpec()
    spec.modelname = f"m2r_{asm.canonical_hash()}"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.visual.headlight.ambient = [0.4, 0.4, 0.4]
    spec.worldbody.add_light(name="sun", pos=[0, 0, 3], dir=[0, 0, -1], diffuse=[0.6, 0.6, 0.6])
    if floor:  # a checker floor (10 cm squares), so that motion shows in pictures and videos
        spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                         rgb1=[0.85, 0.85, 0.85], rgb2=[0.65, 0.65, 0.65], width=64, height=64)  # fmt: skip
        material = spec.add_material(name="floor", texrepeat=[5.0, 5.0])
        material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
        spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], material="floor")

    _add_visual_meshes(spec, p.d)
    blocks = block_tree(asm, p.d)
    bodies: list[mujoco.MjsBody] = []
    for blk in blocks:
        parent = spec.worldbody if blk.parent < 0 else bodies[blk.parent]
        pose = base_pose if blk.parent < 0 else blk.pose
        body = parent.add_body(name=blk.name, pos=pose[:3, 3], quat=_quat(pose[:3, :3]))
        if blk.parent < 0 and base == "free":
            body.add_freejoint(name="root")
        _add_block(body, blk, p, locked=blk.module in asm.locked)
        if blk.joint_sign:
            body.add_joint(
                name=f"m{blk.module}_joint",
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=[0.0, float(blk.joint_sign), 0.0],
                range=[-p.q_limit, p.q_limit],
                limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                armature=p.armature,
                damping=p.damping,
                frictionloss=p.frictionloss,
            )
        bodies.append(body)
        if blk.parent >= 0:
            spec.add_exclude(bodyname1=blocks[blk.parent].name, bodyname2=blk.name)

    if (len(blocks) <= MAX_PAIRED_BLOCKS) if contact_pairs is None else contact_pairs:
        _use_contact_pairs(spec, blocks, base == "free", floor)

    for m in sorted(asm.actuated):
        spec.add_actuator(
            name=f"m{m}_motor",
            target=f"m{m}_joint",
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            gainprm=[1.0] + [0.0] * 9,
            ctrlrange=[-p.torque_limit, p.torque_limit],
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
        )
    return spec


# Up to this many blocks, contacts come from an explicit list of geom pairs instead of MuJoCo's broadphase:
# the same contacts (tests/test_model.py) for a cheaper mj_step, still at 16 modules (~420 pairs; measured by
# `m2r bench scaling`); beyond that the list grows as n² and the broadphase takes over again.
MAX_PAIRED_BLOCKS = 32


def contact_block_pairs(blocks: tuple[Block, ...], free: bool = False) -> list[tuple[int, int]]:
    """Block pairs whose collision geoms MuJoCo's broadphase would hand to the narrowphase.

    MuJoCo skips two bodies welded together (same *weld* body: the nearest ancestor with a joint, the
    world for a fixed base), bodies in adjacent weld groups (its ``filterparent`` rule, not for the world)
    and the parent–child block pairs we exclude explicitly.
    """
    weld: list[int] = []  # index of the nearest block with a joint at or above each block; -1: the world
    for i, blk in enumerate(blocks):
        has_joint = blk.joint_sign != 0 or (blk.parent < 0 and free)
        weld.append(i if has_joint else (weld[blk.parent] if blk.parent >= 0 else -1))
    weld_parent = [weld[blocks[w].parent] if w >= 0 and blocks[w].parent >= 0 else -1 for w in weld]
    pairs = []
    for i in range(len(blocks)):
        for j in range(i + 1, len(blocks)):
            if weld[i] == weld[j] or blocks[j].parent == i or blocks[i].parent == j:
                continue
            if weld[i] >= 0 and weld[j] >= 0 and (weld[i] == weld_parent[j] or weld[j] == weld_parent[i]):
                continue
            pairs.append((i, j))
    return pairs


def _use_contact_pairs(spec: mujoco.MjSpec, blocks: tuple[Block, ...], free: bool, floor: bool) -> None:
    """Replace broadphase collision by the explicit pairs of :func:`contact_block_pairs` (and block–floor)."""
    geoms = [spec.geom(f"{blk.name}_collision") for blk in blocks]
    for g in geoms:
        g.contype = g.conaffinity = 0
    for i, j in contact_block_pairs(blocks, free):
        spec.add_pair(geomname1=geoms[i].name, geomname2=geoms[j].name)
    if floor:
        spec.geom("floor").contype = spec.geom("floor").conaffinity = 0
        for g in geoms:
            spec.add_pair(geomname1="floor", geomname2=g.name)


def build_model(asm: Assembly, params: ModuleParams | None = None, base: str = "fixed", **kwargs) -> mujoco.MjModel:
    """Compile :func:`build_mjspec`."""
    return build_mjspec(asm, params, base, **kwargs).compile()


def export_mjcf(asm: Assembly, path: str | Path, params: ModuleParams | None = None, base: str = "fixed") -> Path:
    """Write the model as an MJCF file that ``python -m mujoco.viewer --mjcf PATH`` opens.

    ``MjSpec.to_xml`` prints six significant digits; the inertials are rewritten at full precision so that
    tools that read the file (Pinocchio, another MuJoCo) get exactly the same dynamics.
    """
    spec = build_mjspec(asm, params, base)
    model = spec.compile()
    root = ElementTree.fromstring(spec.to_xml())
    for body in root.iter("body"):
        inertial, b = body.find("inertial"), model.body(body.get("name"))
        inertial.set("pos", _exact(b.ipos))
        inertial.set("mass", _exact(b.mass))
        inertial.set("diaginertia", _exact(b.inertia))
    path = Path(path)
    path.write_text(ElementTree.tostring(root, encoding="unicode"))
    return path


def _exact(values: np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in np.atleast_1d(values))


def joint_modules(model: mujoco.MjModel) -> np.ndarray:
    """Module index of each hinge coordinate, in MuJoCo's ``qvel`` order (the free joint excluded)."""
    out = []
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            out.append(int(model.joint(j).name[1:].split("_")[0]))
    return np.array(out, dtype=int)


def _add_block(body: mujoco.MjsBody, blk: Block, p: ModuleParams, locked: bool) -> None:
    """Inertia, visual U-shape (one mesh), collision primitive and connector sites of one block.

    Collision: ``Ua`` is a sphere of radius ``collision_half`` about the shaft centre, so a module mated
    at ``C1`` (whose points stay at least ``2d − collision_half`` from the shaft) swings through ±90°;
    ``Ub`` is its ``C1`` plate. One primitive per block keeps ``mj_step`` cheap.
    """
    bp = p.ua if blk.side == "a" else p.ub
    body.mass = bp.mass
    body.ipos = bp.com
    body.inertia = bp.inertia
    body.explicitinertial = True
    d, c, t = p.d, p.collision_half, 0.2 * p.d  # t: plate thickness
    rgba = _LOCKED_RGBA if locked and blk.side == "b" else (_UA_RGBA if blk.side == "a" else _UB_RGBA)
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"{blk.side}_visual", rgba=rgba,
        group=_VISUAL_GROUP, contype=0, conaffinity=0, mass=0,
    )  # fmt: skip
    if blk.side == "a":
        shape, pos, size = mujoco.mjtGeom.mjGEOM_SPHERE, (0.0, 0.0, 0.0), (c, 0.0, 0.0)
    else:
        shape, pos, size = mujoco.mjtGeom.mjGEOM_BOX, (c - t / 2, 0.0, 0.0), (t / 2, 0.9 * c, 0.9 * c)
    body.add_geom(name=f"{blk.name}_collision", type=shape, pos=pos, size=size, rgba=_COLLISION_RGBA,
                  group=COLLISION_GROUP, mass=0)  # fmt: skip
    for k in (1,) if blk.side == "b" else (2, 3, 4):
        body.add_site(
            name=f"m{blk.module}_c{k}", pos=d * NORMALS[k], quat=_quat(connector_rotation(k)),
            size=[0.01, 0.01, 0.01], group=_SITE_GROUP,
        )  # fmt: skip


def _add_visual_meshes(spec: mujoco.MjSpec, d: float) -> None:
    """The two U-blocks as meshes of boxes: ``Ua`` a back plate (C3), two arms (C2, C4) and the shaft;
    ``Ub`` its C1 plate and two arms inside those of ``Ua``."""
    t, w = 0.2 * d, 0.8 * d
    arm = (0.8 * d - t / 2, t / 2, 0.6 * d)
    boxes = {
        "a": [((-d + t / 2, 0, 0), (t / 2, d, d)), ((0, d - t / 2, 0), (d, t / 2, d)),
              ((0, -d + t / 2, 0), (d, t / 2, d)), ((0, 0, 0), (0.2 * d, d - t, 0.2 * d))],
        "b": [((d - t / 2, 0, 0), (t / 2, w, 0.8 * d)), ((0.2 * d, w - t / 2, 0), arm),
              ((0.2 * d, -w + t / 2, 0), arm)],
    }  # fmt: skip
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])  # fmt: skip
    for side, parts in boxes.items():
        verts = np.concatenate([np.asarray(pos) + corners * np.asarray(half) for pos, half in parts])
        tris = np.concatenate([faces + 8 * i for i in range(len(parts))])
        spec.add_mesh(name=f"{side}_visual", uservert=verts.ravel().tolist(), userface=tris.ravel().tolist())


def _quat(R: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q


@cache
def connector_rotation(k: int) -> np.ndarray:
    """Orientation of connector ``C_k``'s site in its block: ``z`` along the outward normal, ``x`` horizontal."""
    z = NORMALS[k]
    x = np.cross([0.0, 0.0, 1.0], z) if abs(z[2]) < 0.9 else np.array([1.0, 0, 0])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])
