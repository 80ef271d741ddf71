"""MuJoCo models built with MjSpec, checked against the transforms of docs/assemblies.md and conventions."""

import mujoco
import numpy as np
import pytest
from conftest import random_assemblies, ref_dmspt, ref_module_frames, se3
from scipy.linalg import expm

from m2r_gym import Assembly, build_mjspec, build_model, default_params, export_mjcf, joint_modules, sample_assembly

D = default_params().d


def _pose_check(asm, model, data, q_module):
    ref = ref_module_frames(asm, q_module, D)
    for m in range(asm.n_modules):
        a, b = model.body(f"m{m}_a").id, model.body(f"m{m}_b").id
        np.testing.assert_allclose(data.xpos[a], ref[m][:3, 3], atol=1e-12)
        np.testing.assert_allclose(data.xmat[a].reshape(3, 3), ref[m][:3, :3], atol=1e-12)
        Tb = ref[m] @ expm(se3((0, 1, 0)) * (0.0 if m in asm.locked else q_module[m]))
        np.testing.assert_allclose(data.xpos[b], Tb[:3, 3], atol=1e-12)
        np.testing.assert_allclose(data.xmat[b].reshape(3, 3), Tb[:3, :3], atol=1e-12)


def test_body_frames_equal_composed_dmspt(assemblies):
    """≥ 200 random assemblies, random q: MuJoCo's xpos/xmat equal products of docs/assemblies.md (1e-12)."""
    rng = np.random.default_rng(7)
    for asm in assemblies:
        model = build_model(asm)
        data = mujoco.MjData(model)
        q_module = rng.uniform(-np.pi / 2, np.pi / 2, asm.n_modules)
        data.qpos[:] = q_module[joint_modules(model)]
        mujoco.mj_forward(model, data)
        _pose_check(asm, model, data, q_module)


def test_free_base_follows_root_pose():
    asm = Assembly.paper_config("c")
    model = build_model(asm, base="free")
    assert model.nq == 7 + 3 and model.nv == 6 + 3 and model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    lowest = min(data.xpos[model.body(f"m{m}_a").id][2] for m in range(4))
    assert lowest == pytest.approx(D + 1e-3)  # resting on the floor
    assert model.geom("floor").id >= 0


@pytest.mark.parametrize("n", range(1, 17))
def test_models_of_1_to_16_modules_compile(n):
    from m2r_gym import sample_assembly

    asm = sample_assembly(np.random.default_rng(n), n_modules=n, locked_terminal=True)
    model = build_model(asm)
    dof = n - len(asm.locked)
    assert (model.nbody, model.njnt, model.nu, model.nsite) == (1 + 2 * n, dof, dof, 4 * n)
    assert sorted(joint_modules(model).tolist()) == list(asm.actuated)
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data)
    assert data.ncon == 0  # shrunk collision geometry: nothing touches at q = 0
    assert np.all(np.isfinite(data.qacc))


def test_joint_actuator_and_option_conventions():
    p = default_params()
    asm = Assembly.paper_config("double_branch")
    model = build_model(asm)
    assert model.opt.timestep == 0.001
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for m in range(6):
        j = model.joint(f"m{m}_joint")
        np.testing.assert_allclose(j.range, [-p.q_limit, p.q_limit])
        assert model.jnt_limited[j.id] == 1
        assert j.armature[0] == p.armature and j.damping[0] == p.damping
        act = model.actuator(f"m{m}_motor")
        assert model.actuator_trnid[act.id, 0] == j.id
        np.testing.assert_allclose(act.ctrlrange, [-p.torque_limit, p.torque_limit])
        for k in (1, 2, 3, 4):
            assert model.site(f"m{m}_c{k}").id >= 0
    body_a = model.body("m0_a")
    assert body_a.mass[0] == p.ua.mass
    np.testing.assert_allclose(body_a.ipos, p.ua.com)
    np.testing.assert_allclose(body_a.inertia, p.ua.inertia)


def test_reversed_joint_keeps_the_meaning_of_q():
    """Module 2 of the double branch is reached Ub→Ua: its MuJoCo axis is −y, yet q turns Ub about +y of Ua."""
    asm = Assembly.paper_config("double_branch")
    model = build_model(asm)
    np.testing.assert_allclose(model.joint("m2_joint").axis, [0, -1, 0])
    np.testing.assert_allclose(model.joint("m1_joint").axis, [0, 1, 0])
    data = mujoco.MjData(model)
    data.qpos[model.joint("m2_joint").qposadr[0]] = 0.4
    mujoco.mj_forward(model, data)
    Ra = data.xmat[model.body("m2_a").id].reshape(3, 3)
    Rb = data.xmat[model.body("m2_b").id].reshape(3, 3)
    np.testing.assert_allclose(Ra.T @ Rb, expm(se3((0, 1, 0)) * 0.4)[:3, :3], atol=1e-12)


def test_connector_sites_meet_their_mates():
    """Mated connectors coincide in space for any q: C1 of i sits on C_k of j (docs/assemblies.md)."""
    rng = np.random.default_rng(3)
    for asm in random_assemblies(30, seed=11):
        model = build_model(asm)
        data = mujoco.MjData(model)
        data.qpos[:] = rng.uniform(-1.5, 1.5, model.nq)
        mujoco.mj_forward(model, data)
        for e in asm.edges:
            np.testing.assert_allclose(
                data.site(f"m{e.src}_c1").xpos, data.site(f"m{e.dst}_c{e.face}").xpos, atol=1e-12
            )


def test_adjacent_blocks_are_excluded_and_others_collide():
    asm = Assembly(4, [(0, 1, 0), (1, 2, 0), (2, 3, 0)])  # a 2x2 square of modules
    spec = build_mjspec(asm)
    excluded = {frozenset((e.bodyname1, e.bodyname2)) for e in spec.excludes}
    assert frozenset(("m0_a", "m0_b")) in excluded and frozenset(("m0_b", "m1_a")) in excluded
    assert frozenset(("m0_a", "m3_a")) not in excluded
    # Module 3's C1 faces module 0 (a lattice neighbour it is not mated with): turning its Ub by 45°
    # swings the corners of the collision plate into module 0's cube, and that contact is reported.
    model = spec.compile()
    data = mujoco.MjData(model)
    for q3, expect_contact in ((0.0, False), (np.pi / 4, True)):
        data.qpos[model.joint("m3_joint").qposadr[0]] = q3
        mujoco.mj_forward(model, data)
        pairs = {frozenset(model.body(model.geom_bodyid[g]).name for g in c.geom) for c in data.contact[: data.ncon]}
        assert (frozenset(("m3_b", "m0_a")) in pairs) == expect_contact
        assert not pairs & excluded


def _contacts(model, data):
    """The contacts as sorted (geom name, geom name, distance) triples."""

    def name(g):
        return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)

    return sorted((*sorted((name(c.geom1), name(c.geom2))), round(c.dist, 12)) for c in data.contact[: data.ncon])


def _paired_bodies(model):
    return {
        frozenset(int(model.geom_bodyid[g]) for g in pair)
        for pair in zip(model.pair_geom1, model.pair_geom2, strict=True)
    }


def _broadphase_body_pairs(model):
    """Body pairs with collision geoms that MuJoCo's filters (same weld, filterparent, exclude) let through."""
    weld, parent = model.body_weldid, model.body_parentid
    excluded = {frozenset(((s >> 16) & 0xFFFF, s & 0xFFFF)) for s in model.exclude_signature}
    colliding = model.geom_contype | model.geom_conaffinity
    bodies = sorted({int(model.geom_bodyid[g]) for g in range(model.ngeom) if colliding[g]})
    out = set()
    for i, a in enumerate(bodies):
        for b in bodies[i + 1 :]:
            wa, wb = weld[a], weld[b]
            if wa == wb or frozenset((a, b)) in excluded:
                continue
            if wa and wb and (wa == weld[parent[wb]] or wb == weld[parent[wa]]):
                continue
            out.add(frozenset((a, b)))
    return out


def test_explicit_contact_pairs_give_the_broadphase_contacts():
    """The pair list (fast path) yields exactly the contacts and accelerations of MuJoCo's own broadphase."""
    rng = np.random.default_rng(1)
    n_contacts = 0
    for trial in range(60):
        base = "free" if trial % 3 == 0 else "fixed"
        asm = sample_assembly(rng, n_modules=int(rng.integers(2, 9)), locked_terminal=bool(trial % 2))
        fast = build_model(asm, base=base)  # the default up to 16 modules
        ref = build_model(asm, base=base, contact_pairs=False)
        assert fast.npair > 0 and ref.npair == 0 and np.all(fast.geom_contype == 0)
        assert _paired_bodies(fast) == _broadphase_body_pairs(ref)
        d_fast, d_ref = mujoco.MjData(fast), mujoco.MjData(ref)
        hinges = [ref.jnt_qposadr[j] for j in range(ref.njnt) if ref.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
        for _ in range(10):  # joints over ±1.6 rad: many self-contacts (and floor contacts for a free base)
            q = ref.qpos0.copy()
            q[hinges] = rng.uniform(-1.6, 1.6, len(hinges))
            if base == "free":
                q[2] = rng.uniform(-0.05, 0.1)
            d_fast.qpos[:] = d_ref.qpos[:] = q
            mujoco.mj_forward(fast, d_fast)
            mujoco.mj_forward(ref, d_ref)
            assert _contacts(fast, d_fast) == _contacts(ref, d_ref)
            np.testing.assert_allclose(d_fast.qacc, d_ref.qacc, rtol=1e-9, atol=1e-9)
            n_contacts += d_ref.ncon
    assert n_contacts > 500


def test_exported_mjcf_reloads_with_the_same_kinematics(tmp_path):
    asm = random_assemblies(1, seed=99, n_modules=7)[0]
    path = export_mjcf(asm, tmp_path / "m.xml")
    model = mujoco.MjModel.from_xml_path(str(path))
    ref = build_model(asm)
    assert (model.nbody, model.njnt, model.nu, model.ngeom) == (ref.nbody, ref.njnt, ref.nu, ref.ngeom)
    data = mujoco.MjData(model)
    q_module = np.linspace(-1, 1, asm.n_modules)
    data.qpos[:] = q_module[joint_modules(model)]
    mujoco.mj_forward(model, data)
    _pose_check(asm, model, data, q_module)


def test_bad_arguments():
    asm = Assembly.paper_config("a")
    with pytest.raises(ValueError, match="base: expected one of"):
        build_mjspec(asm, base="floating")
    with pytest.raises(ValueError, match="base_pose: expected a finite 4x4"):
        build_mjspec(asm, base_pose=np.eye(3))
    with pytest.raises(TypeError, match="asm: expected an Assembly"):
        build_mjspec({"n_modules": 1})


def test_reference_dmspt_is_not_trivially_identity():
    assert not np.allclose(ref_dmspt(5, 0.3, D), np.eye(4))
