"""Generated equations of motion against independent references: MuJoCo, Pinocchio, Modern Robotics."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from conftest import random_assemblies

from m2r_gym import Assembly, build_model, export_mjcf, joint_modules
from m2r_gym.dynamics import RigidBodyTree, generate
from m2r_gym.robot.sampling import sample_assembly

TOL = 1e-9


def _plant(asm, base):
    """The MuJoCo model with what the rigid-body equations leave out switched off."""
    model = build_model(asm, base=base)
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    model.dof_damping[:] = 0.0
    return model


def _random_state(rng, dyn):
    q = rng.uniform(-1.5, 1.5, dyn.nq)
    if dyn.floating:
        q[:3] = rng.normal(size=3)
        q[3:7] = rng.normal(size=4)
        q[3:7] /= np.linalg.norm(q[3:7])
    return q, rng.normal(size=dyn.nv), rng.normal(size=dyn.nv)


@pytest.fixture(scope="module")
def cases():
    """200 assemblies (chains, branches, reverse edges, locked modules, random bases) × fixed and free base."""
    return [(asm, base) for asm in random_assemblies(200, seed=77, n_modules=(1, 8)) for base in ("fixed", "free")]


def test_modern_robotics_inverse_dynamics_example():
    """The 3-link ``InverseDynamics`` example of the Modern Robotics library (its printed output)."""
    M01 = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.089159], [0, 0, 0, 1]]
    M12 = [[0, 0, 1, 0.28], [0, 1, 0, 0.13585], [-1, 0, 0, 0], [0, 0, 0, 1]]
    M23 = [[1, 0, 0, 0], [0, 1, 0, -0.1197], [0, 0, 1, 0.395], [0, 0, 0, 1]]
    M34 = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.14225], [0, 0, 0, 1]]
    G1 = np.diag([0.010267, 0.010267, 0.00666, 3.7, 3.7, 3.7])
    G2 = np.diag([0.22689, 0.22689, 0.0151074, 8.393, 8.393, 8.393])
    G3 = np.diag([0.0494433, 0.0494433, 0.004095, 2.275, 2.275, 2.275])
    S = np.array([[1, 0, 1, 0, 1, 0], [0, 1, 0, -0.089, 0, 0], [0, 1, 0, -0.089, 0, 0.425]]).T
    tree = RigidBodyTree.from_space_screws([M01, M12, M23, M34], S, [G1, G2, G3], gravity=[0, 0, -9.8])
    q, qd, qdd = np.array([0.1, 0.1, 0.1]), np.array([0.1, 0.2, 0.3]), np.array([2.0, 1.5, 1.0])
    f_tip = np.ones(6)  # applied by the end effector, in frame {4}
    tau = tree.inverse_dynamics(q, qd, qdd) + tree.jacobian(q, "ee", kind="body").T @ f_tip
    np.testing.assert_allclose(tau, [74.69616155, -33.06766016, -3.23057314], atol=5e-8)
    M, C, G = tree.terms(q, qd)
    np.testing.assert_allclose(M @ qdd + C @ qd + G, tree.inverse_dynamics(q, qd, qdd), atol=1e-12)


def test_coordinates_follow_mujoco_joint_order(cases):
    for asm, base in cases:
        dyn = generate(asm, base=base)
        model = build_model(asm, base=base)
        assert (dyn.dof_modules == joint_modules(model)).all()
        assert (dyn.nq, dyn.nv) == (model.nq, model.nv)


def test_against_mujoco(cases):
    """M = mj_fullM, C q̇ + G = qfrc_bias (gravity on), C q̇ = qfrc_bias (gravity off), τ = mj_inverse."""
    rng = np.random.default_rng(0)
    for asm, base in cases:
        dyn = generate(asm, base=base)
        dyn0 = generate(asm, base=base, gravity=np.zeros(3))
        model = _plant(asm, base)
        data = mujoco.MjData(model)
        q, qd, qdd = _random_state(rng, dyn)
        data.qpos[:], data.qvel[:] = q, qd
        mujoco.mj_forward(model, data)
        M_ref = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, M_ref)
        M, C, G = dyn.terms(q, qd)
        np.testing.assert_allclose(M, M_ref, atol=TOL)
        np.testing.assert_allclose(C @ qd + G, data.qfrc_bias, atol=TOL)
        np.testing.assert_allclose(G, dyn.gravity(q), atol=1e-14)
        data.qacc[:] = qdd
        mujoco.mj_inverse(model, data)
        np.testing.assert_allclose(dyn.inverse_dynamics(q, qd, qdd), data.qfrc_inverse, atol=TOL)
        model.opt.gravity[:] = 0.0
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(dyn0.coriolis_matrix(q, qd) @ qd, data.qfrc_bias, atol=TOL)
        np.testing.assert_allclose(dyn0.gravity(q), 0.0, atol=1e-15)


def _pinocchio_case(asm, base, path, rng, dyn):
    """Pinocchio on the exported MJCF, joints mapped by name; its free-flyer velocity is (v_local, ω_local)."""
    export_mjcf(asm, path, base=base)
    pm = pin.buildModelFromMJCF(str(path))
    pd = pm.createData()
    off = 6 if dyn.floating else 0
    ids = [pm.getJointId(f"m{m}_joint") for m in dyn.dof_modules]
    q, qd, qdd = _random_state(rng, dyn)
    qp = np.zeros(pm.nq)
    if dyn.floating:
        w, x, y, z = q[3:7]
        qp[:7] = [*q[:3], x, y, z, w]
    qp[[pm.joints[j].idx_q for j in ids]] = q[dyn.nq - len(ids) :]
    # ours → Pinocchio velocity map P(q) and its rate Ṗ (only the free-flyer's linear block turns)
    P, Pd = np.zeros((pm.nv, dyn.nv)), np.zeros((pm.nv, dyn.nv))
    P[[pm.joints[j].idx_v for j in ids], np.arange(off, dyn.nv)] = 1.0
    if dyn.floating:
        R = dyn.link_poses(q)[0][:3, :3]
        w = qd[3:6]
        P[:3, :3], P[3:6, 3:6] = R.T, np.eye(3)
        Pd[:3, :3] = -np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]) @ R.T
    return pm, pd, qp, q, qd, qdd, P, Pd


def test_against_pinocchio(cases, tmp_path):
    """crba, computeCoriolisMatrix (the whole matrix), computeGeneralizedGravity and rnea, mapped to our coordinates."""
    rng = np.random.default_rng(1)
    for n, (asm, base) in enumerate(cases):
        dyn = generate(asm, base=base)
        pm, pd, qp, q, qd, qdd, P, Pd = _pinocchio_case(asm, base, tmp_path / f"m{n}.xml", rng, dyn)
        vp = P @ qd
        M_p = pin.crba(pm, pd, qp)
        M_p = np.triu(M_p) + np.triu(M_p, 1).T
        C_p = pin.computeCoriolisMatrix(pm, pd, qp, vp)
        G_p = pin.computeGeneralizedGravity(pm, pd, qp)
        tau_p = pin.rnea(pm, pd, qp, vp, P @ qdd + Pd @ qd)
        M, C, G = dyn.terms(q, qd)
        np.testing.assert_allclose(M, P.T @ M_p @ P, atol=TOL)
        np.testing.assert_allclose(C, P.T @ C_p @ P + P.T @ M_p @ Pd, atol=TOL)
        np.testing.assert_allclose(G, P.T @ G_p, atol=TOL)
        np.testing.assert_allclose(dyn.inverse_dynamics(q, qd, qdd), P.T @ tau_p, atol=TOL)
        # Slotine–Li's O(n) M q̈_r + C q̇_r + G against Pinocchio's matrices, for a reference q̇_r ≠ q̇
        qd_r, qdd_r = rng.normal(size=(2, dyn.nv))
        expected = P.T @ (M_p @ P @ qdd_r + (C_p @ P + M_p @ Pd) @ qd_r + G_p)
        np.testing.assert_allclose(dyn.passivity_torque(q, qd, qd_r, qdd_r), expected, atol=TOL)


def test_mdot_minus_2c_is_skew_symmetric(cases):
    """Central finite differences of M along q̇ (through MuJoCo's mj_integratePos for the free joint)."""
    rng = np.random.default_rng(2)
    h = 1e-6
    nontrivial = 0
    for asm, base in cases[::3]:
        dyn = generate(asm, base=base)
        model = build_model(asm, base=base)
        q, qd, _ = _random_state(rng, dyn)
        q_plus, q_minus = q.copy(), q.copy()
        mujoco.mj_integratePos(model, q_plus, qd, h)
        mujoco.mj_integratePos(model, q_minus, qd, -h)
        M_dot = (dyn.mass_matrix(q_plus) - dyn.mass_matrix(q_minus)) / (2 * h)
        N = M_dot - 2 * dyn.coriolis_matrix(q, qd)
        assert np.abs(N + N.T).max(initial=0.0) < 1e-6
        nontrivial += dyn.nv > 0 and np.abs(N).max() > 1e-2 * np.abs(M_dot).max()
    assert nontrivial > len(cases[::3]) // 2  # most cases test a non-zero matrix


def test_forward_dynamics_inverts_inverse_dynamics_and_matches_mujoco(cases):
    rng = np.random.default_rng(3)
    for asm, base in cases[::2]:
        dyn = generate(asm, base=base)
        q, qd, qdd = _random_state(rng, dyn)
        tau = dyn.inverse_dynamics(q, qd, qdd)
        np.testing.assert_allclose(dyn.forward_dynamics(q, qd, tau), qdd, atol=1e-8)
        model = _plant(asm, base)
        data = mujoco.MjData(model)
        data.qpos[:], data.qvel[:], data.qfrc_applied[:] = q, qd, tau
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(data.qacc, qdd, atol=1e-7)


def test_forward_kinematics_and_jacobians_match_mujoco(cases):
    """Block frames, connector sites, and space/body Jacobians against mj_jacBody / mj_jacSite."""
    rng = np.random.default_rng(4)
    for asm, base in cases[::3]:
        dyn = generate(asm, base=base)
        model = build_model(asm, base=base)
        data = mujoco.MjData(model)
        q, qd, _ = _random_state(rng, dyn)
        data.qpos[:], data.qvel[:] = q, qd
        mujoco.mj_forward(model, data)
        frames = dyn.forward_kinematics(q)
        for m in range(asm.n_modules):
            b = model.body(f"m{m}_a").id
            np.testing.assert_allclose(frames[m][:3, 3], data.xpos[b], atol=1e-12)
            np.testing.assert_allclose(frames[m][:3, :3], data.xmat[b].reshape(3, 3), atol=1e-12)
        for name in [f"m{m}_{s}" for m in range(asm.n_modules) for s in "ab"] + [f"m{asm.n_modules - 1}_c1"]:
            T = dyn.frame_pose(q, name)
            is_site = "_c" in name
            obj = model.site(name) if is_site else model.body(name)
            pos = data.site_xpos[obj.id] if is_site else data.xpos[obj.id]
            np.testing.assert_allclose(T[:3, 3], pos, atol=1e-12)
            jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
            (mujoco.mj_jacSite if is_site else mujoco.mj_jacBody)(model, data, jacp, jacr, obj.id)
            Jb = dyn.jacobian(q, name, kind="body")
            R = T[:3, :3]
            np.testing.assert_allclose(R @ Jb[:3], jacr, atol=1e-12)  # ω in world axes
            np.testing.assert_allclose(R @ Jb[3:], jacp, atol=1e-12)  # velocity of the frame origin
            Js = dyn.jacobian(q, name, kind="space")
            V_s = Js @ qd  # spatial twist: v_s = ṗ − ω × p
            np.testing.assert_allclose(V_s[3:], jacp @ qd - np.cross(jacr @ qd, T[:3, 3]), atol=1e-12)


def test_every_base_of_the_double_branch():
    rng = np.random.default_rng(5)
    db = Assembly.paper_config("double_branch")
    for b in range(db.n_modules):
        asm = Assembly(db.n_modules, db.edges, base=b)
        dyn = generate(asm)
        model = _plant(asm, "fixed")
        data = mujoco.MjData(model)
        q, qd, _ = _random_state(rng, dyn)
        data.qpos[:], data.qvel[:] = q, qd
        mujoco.mj_forward(model, data)
        M, C, G = dyn.terms(q, qd)
        np.testing.assert_allclose(C @ qd + G, data.qfrc_bias, atol=TOL)
        M_ref = np.zeros_like(M)
        mujoco.mj_fullM(model, data, M_ref)
        np.testing.assert_allclose(M, M_ref, atol=TOL)


def test_link_assemblies_of_the_double_branch():
    dyn = generate(Assembly.paper_config("double_branch"))
    assert dyn.n_links == 7 and dyn.links[0].blocks == ("m0_a",)
    # module 0's Ub carries module 1's Ua (a mate merges them), and module 2's Ub is mated to module 1's Ua
    blocks = {b: i for i, link in enumerate(dyn.links) for b in link.blocks}
    assert blocks["m0_b"] == blocks["m1_a"] == blocks["m2_b"] == blocks["m4_b"]
    assert {lk.sign for lk in dyn.links[1:]} == {1, -1}
    text = dyn.describe()
    assert "spatial connection matrix" in text and "link 6" in text


def test_locked_modules_merge_into_one_link():
    dyn = generate(Assembly.paper_config("a"))
    assert dyn.nv == 2 and dyn.n_links == 3
    assert dyn.links[2].blocks == ("m1_b", "m2_a", "m2_b")
    mass = sum(dyn.inertia[i][3, 3] for i in range(dyn.n_links))
    assert mass == pytest.approx(3 * 0.5)


@pytest.mark.parametrize(
    ("call", "pattern"),
    [
        (lambda d: d.mass_matrix(np.zeros(5)), r"q: expected shape \(6,\), got \(5,\)"),
        (lambda d: d.gravity(np.full(6, np.nan)), r"q: expected finite values of shape \(6,\)"),
        (lambda d: d.coriolis_matrix(np.zeros(6), np.zeros(3)), r"qd: expected shape \(6,\)"),
        (lambda d: d.inverse_dynamics(np.zeros(6), np.zeros(6), [np.inf] * 6), r"qdd: expected finite values"),
        (lambda d: d.forward_dynamics(np.zeros(6), np.zeros(6), np.zeros(7)), r"tau: expected shape \(6,\)"),
        (lambda d: d.passivity_torque(*np.zeros((3, 6)), np.zeros(4)), r"qdd_r: expected shape \(6,\)"),
        (lambda d: d.passivity_torque(*np.zeros((3, 6)), [np.nan] * 6), r"qdd_r: expected finite values"),
        (lambda d: d.terms(np.zeros((6, 1)), np.zeros(6)), r"q: expected a 1-D array"),
        (lambda d: d.mass_matrix("abc"), r"q: expected a 1-D float array"),
        (lambda d: d.jacobian(np.zeros(6), "m9_a"), r"frame: unknown frame 'm9_a'"),
        (lambda d: d.jacobian(np.zeros(6), "m1_a", kind="world"), r"kind: expected 'space' or 'body'"),
        (lambda d: d.forward_kinematics(np.zeros(2)), r"q: expected shape \(6,\)"),
        (lambda d: d.terms(*np.zeros((2, 6)), generate(Assembly.paper_config("c")).create_data()), r"another tree"),
        (lambda d: d.inverse_dynamics(*np.zeros((3, 6)), data=np.zeros(500)), r"data: expected a DynamicsData"),
    ],
)
def test_bad_input_raises_value_error_with_expected_shape(call, pattern):
    dyn = generate(Assembly.paper_config("double_branch"))
    with pytest.raises(ValueError, match=pattern):
        call(dyn)


@pytest.mark.parametrize("base", ["fixed", "free"])
def test_a_non_finite_entry_anywhere_is_refused(base):
    """Every single NaN or inf entry of q, q̇, q̈ is caught, fixed or floating base."""
    dyn = generate(Assembly.paper_config("double_branch"), base=base)
    rng = np.random.default_rng(1)
    state = {"q": rng.normal(size=dyn.nq), "qd": rng.normal(size=dyn.nv), "qdd": rng.normal(size=dyn.nv)}
    if base == "free":
        state["q"][3:7] /= np.linalg.norm(state["q"][3:7])
    dyn.inverse_dynamics(**state)
    for name, x in state.items():
        for k in range(x.shape[0]):
            for bad in (np.nan, np.inf, -np.inf):
                args = {n: v.copy() for n, v in state.items()}
                args[name][k] = bad
                with pytest.raises(ValueError, match=f"{name}: expected finite values"):
                    dyn.inverse_dynamics(**args)


def test_integer_list_float32_strided_and_read_only_inputs_are_accepted():
    """The compiled entry points take only C-contiguous writeable float64 vectors; anything else is converted."""
    dyn = generate(Assembly.paper_config("double_branch"))
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.normal(size=(3, 6))
    tau = dyn.inverse_dynamics(q, qd, qdd)
    frozen = q.copy()
    frozen.flags.writeable = False
    strided = np.repeat(qd, 2)[::2]
    for args in ((frozen, qd, qdd), (q, strided, qdd), (q.tolist(), qd, tuple(qdd))):
        np.testing.assert_array_equal(dyn.inverse_dynamics(*args), tau)
    np.testing.assert_allclose(dyn.inverse_dynamics(q, qd, qdd.astype(np.float32)), tau, rtol=1e-5, atol=1e-5)
    np.testing.assert_array_equal(dyn.mass_matrix([0, 0, 0, 0, 0, 0]), dyn.mass_matrix(np.zeros(6)))
    np.testing.assert_array_equal(dyn.passivity_torque(frozen, strided, qd, qdd), dyn.passivity_torque(q, qd, qd, qdd))


def test_data_workspace_returns_views_and_defaults_return_copies():
    dyn = generate(Assembly.paper_config("b"))
    data = dyn.create_data()
    M1 = dyn.mass_matrix(np.zeros(2), data)
    M_copy = dyn.mass_matrix(np.zeros(2))
    dyn.mass_matrix(np.array([0.5, -0.5]), data)
    assert M1 is data.M and not np.allclose(M1, M_copy)
    # one buffer holds M | C | G | τ | workspace: no result overwrites another
    M, C, G = (x.copy() for x in dyn.terms(np.array([0.3, 0.1]), np.array([1.0, -2.0]), data))
    dyn.inverse_dynamics(np.zeros(2), np.ones(2), np.ones(2), data)
    for before, after in zip((M, C, G), (data.M, data.C, data.G), strict=True):
        np.testing.assert_array_equal(before, after)


@pytest.mark.parametrize("base", ["fixed", "free"])
@pytest.mark.parametrize("threads", [1, 3])
def test_batched_terms_inverse_dynamics_and_passivity_equal_the_per_state_calls(base, threads):
    """``terms_batch``, ``inverse_dynamics_batch``, ``passivity_torque_batch`` over (B, n) states equal the
    per-state calls (themselves checked against MuJoCo and Pinocchio above), in one thread or shared between
    threads; bad batches are ValueErrors."""

    rng = np.random.default_rng(3)
    dyn = generate(sample_assembly(rng, (5, 5), True, True), base=base)
    b = 7
    q = rng.normal(size=(b, dyn.nq))
    if base == "free":
        q[:, 3:7] /= np.linalg.norm(q[:, 3:7], axis=1, keepdims=True)
    qd, qdd, qd_r = rng.normal(size=(3, b, dyn.nv))
    M, C, G = dyn.terms_batch(q, qd, threads=threads)
    tau = dyn.inverse_dynamics_batch(q, qd, qdd, threads=threads)
    passive = dyn.passivity_torque_batch(q, qd, qd_r, qdd, threads=threads)
    for k in range(b):
        for batched, single in zip((M[k], C[k], G[k]), dyn.terms(q[k], qd[k]), strict=True):
            np.testing.assert_allclose(batched, single, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(tau[k], dyn.inverse_dynamics(q[k], qd[k], qdd[k]), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(passive[k], dyn.passivity_torque(q[k], qd[k], qd_r[k], qdd[k]), rtol=1e-12,
                                   atol=1e-12)  # fmt: skip
    with pytest.raises(ValueError, match=r"qd: expected shape \(7,"):
        dyn.terms_batch(q, qd[:3])
    with pytest.raises(ValueError, match="finite"):
        dyn.inverse_dynamics_batch(q, qd, np.full_like(qdd, np.nan))
    with pytest.raises(ValueError, match="q: expected shape"):
        dyn.terms_batch(q[0], qd[0])
    with pytest.raises(ValueError, match="threads: expected an integer >= 1"):
        dyn.terms_batch(q, qd, threads=0)


def test_mass_factors_give_the_plants_mass_matrix():
    """``generate(mass_factors=...)`` with the factors a plant drew is that plant's M(q) (MuJoCo's mj_fullM); the
    nominal equations are not; a factor of a block the assembly lacks is an error."""
    from m2r_gym.sim.plant import Mismatch, build_plant

    rng = np.random.default_rng(3)
    asm = sample_assembly(rng, (4, 4), True, True)
    factors: dict[str, float] = {}
    model = build_plant(asm, None, Mismatch(mass_spread=0.3), rng, factors)
    data = mujoco.MjData(model)
    data.qpos[:] = rng.uniform(-1, 1, model.nq)
    mujoco.mj_forward(model, data)
    reference = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, reference)
    np.testing.assert_allclose(generate(asm, mass_factors=factors).mass_matrix(data.qpos), reference, atol=1e-12)
    assert np.abs(generate(asm).mass_matrix(data.qpos) - reference).max() > 1e-5
    with pytest.raises(ValueError, match="mass_factors: the assembly has no block 'm9_a'"):
        generate(asm, mass_factors={"m9_a": 1.1})
    with pytest.raises(ValueError, match="mass_factors: expected positive factors"):
        generate(asm, mass_factors={"m0_a": -1.0})
