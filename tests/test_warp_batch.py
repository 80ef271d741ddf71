"""MuJoCo Warp batch (m2r_gym/experimental/warp/, docs/warp.md): W worlds on Warp's CPU device against CPU MuJoCo.

The batching layer is checked without Warp; everything else is skipped unless ``mujoco_warp`` is installed
(``pip install mujoco-warp``); ``M2R_WARP_DEVICE=cuda:0`` runs the same checks on a GPU.

Tolerances: MuJoCo Warp computes in float32, CPU MuJoCo in float64, so a joint angle of ~0.5 rad is held
to ~3e-8 rad (2⁻²⁴ relative) on the device and a trajectory drifts from the CPU one by rounding alone. The
bounds are 10–25× the deviations measured here (docs/warp.md), and each test also checks that the worlds
differ by over 100× the bound, so a world stepped with another world's friction or masses would fail.
"""

from __future__ import annotations

import os
import sys

import mujoco
import numpy as np
import pytest

from m2r_gym import Assembly, sample_assembly
from m2r_gym.control import make_controller
from m2r_gym.dynamics import generate, layout, recursions
from m2r_gym.envs.physics import MJ_STEP, run_substeps
from m2r_gym.experimental.warp import (
    INSTALL,
    World,
    actuator_permutation,
    apply_world,
    batched_fields,
    needed_per_world,
    require_warp,
    structure_key,
    world_plants,
)
from m2r_gym.robot.params import default_params
from m2r_gym.sim.hardware import Hardware, hardware_buffers
from m2r_gym.sim.plant import actuator_order

CHAIN = Assembly(n_modules=3, edges=[(1, 0, 5), (2, 1, 9)], base=0)
BRANCHED = sample_assembly(np.random.default_rng(3), n_modules=(5, 5), branching=True)
WORLDS = [
    World(coulomb=0.1 * k, viscous=0.05 * k, payload=0.02 + 0.02 * k, mass_spread=0.1, seed=k,
          disturbance=(0.1 * k, 1.0 + 0.3 * k, 0.5 * k))
    for k in range(4)
]  # fmt: skip
STEPS = 200  # physics steps (0.2 s): 10 env steps of 20
OPEN_LOOP_TOL = 2e-6  # [rad]; measured 2.1e-7 (chain), see docs/warp.md
CLOSED_LOOP_TOL = 2e-7  # [rad]; measured ≤ 1.8e-8 for every law


def _one_structure(n_modules: int, count: int) -> list[Assembly]:
    """``count`` different assemblies of ``n_modules`` with one :func:`structure_key` (the commonest in 300 draws)."""
    rng, groups = np.random.default_rng(7), {}
    for _ in range(300):
        asm = sample_assembly(rng, n_modules=(n_modules, n_modules), branching=True)
        groups.setdefault(structure_key(asm), {})[asm.canonical_hash()] = asm
    return list(max(groups.values(), key=len).values())[:count]


GROUP = _one_structure(3, len(WORLDS))  # four assemblies, one compiled structure


def _open_loop_ctrl(nu: int) -> np.ndarray:
    """``(STEPS, W, nu)`` smooth motor torques, different in every world [N·m]."""
    t = np.arange(STEPS)[:, None, None] * 1e-3
    w = np.arange(len(WORLDS))[None, :, None]
    j = np.arange(nu)[None, None, :]
    return 0.3 * np.sin(2 * np.pi * (1 + 0.5 * w) * t + j)


def _references(e: int, n: int, S: int = 20) -> tuple[np.ndarray, ...]:
    """Times and ``q_d, q̇_d, q̈_d`` ``(S, n)`` of env step ``e``: a sinusoid per joint from rest at 0."""
    t = (e * S + np.arange(S)) * 1e-3
    om, ph = 2 * np.pi * 0.5, np.arange(n)[None, :]
    arg = om * t[:, None] + ph
    return t, 0.4 * (np.sin(arg) - np.sin(ph)), 0.4 * om * np.cos(arg), -0.4 * om**2 * np.sin(arg)


# ---------------------------------------------------------------------------------------------- no Warp needed


def test_batched_fields_carry_every_world():
    models = world_plants(CHAIN, WORLDS)
    fields = batched_fields(models)
    assert {"body_mass", "body_inertia", "dof_frictionloss", "dof_damping"} <= set(fields)
    assert all(v.shape[0] == len(WORLDS) for v in fields.values())
    for w, m in enumerate(models):
        copy = world_plants(CHAIN, WORLDS[:1])[0]  # world 0's model, then world w's fields written into it
        apply_world(copy, fields, w)
        for name in dir(m):
            a = getattr(m, name)
            if not name.startswith("_") and isinstance(a, np.ndarray) and needed_per_world(name):
                np.testing.assert_array_equal(getattr(copy, name), a, err_msg=f"world {w}: {name}")
        d, dc = mujoco.MjData(m), mujoco.MjData(copy)
        for _ in range(50):
            d.ctrl[:] = dc.ctrl[:] = 0.2
            mujoco.mj_step(m, d)
            mujoco.mj_step(copy, dc)
        np.testing.assert_array_equal(dc.qpos, d.qpos)


def test_assemblies_of_one_structure_batch():
    models = [world_plants(a, [w])[0] for a, w in zip(GROUP, WORLDS, strict=True)]
    assert len({a.canonical_hash() for a in GROUP}) == len(GROUP)
    fields = batched_fields(models)
    assert {"body_pos", "body_quat"} <= set(fields)  # the ways, as per-world placements
    perm = actuator_permutation(models)
    for w, m in enumerate(models):
        copy = world_plants(GROUP[0], WORLDS[:1])[0]
        apply_world(copy, fields, w)
        d, dc = mujoco.MjData(m), mujoco.MjData(copy)
        for s in range(50):
            d.ctrl[:] = 0.2 * np.sin(0.1 * s + np.arange(m.nu))
            dc.ctrl[:] = d.ctrl[perm[w]]  # world 0's actuator order
            mujoco.mj_step(m, d)
            mujoco.mj_step(copy, dc)
        np.testing.assert_array_equal(dc.qpos, d.qpos)


def test_batched_fields_reject_another_structure():
    with pytest.raises(ValueError, match="structure"):
        batched_fields(world_plants(CHAIN, [World(payload=0.05), World(payload=0.0)]))


def test_missing_warp_names_the_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco_warp", None)  # import fails as if it were not installed
    with pytest.raises(ImportError, match=INSTALL):
        require_warp()


# ---------------------------------------------------------------------------------------------- with Warp


@pytest.fixture(scope="module")
def warp_cpu():
    """The Warp device: Warp's CPU device, or ``M2R_WARP_DEVICE`` (e.g. ``cuda:0`` for the check on a GPU)."""
    pytest.importorskip("mujoco_warp")
    pytest.importorskip("warp")
    import warp as wp

    wp.config.quiet = True
    return os.environ.get("M2R_WARP_DEVICE", "cpu")


@pytest.mark.parametrize("asm", [CHAIN, BRANCHED], ids=["chain3", "branched5"])
def test_worlds_match_cpu_mujoco(warp_cpu, asm):
    from m2r_gym.experimental.warp import WarpBatch

    models = world_plants(asm, WORLDS)
    ctrl = _open_loop_ctrl(models[0].nu)

    def cpu_run(model: mujoco.MjModel, w: int) -> np.ndarray:
        d, out = mujoco.MjData(model), np.zeros((STEPS, model.nq))
        for s in range(STEPS):
            d.ctrl[:] = ctrl[s, w]
            mujoco.mj_step(model, d)
            out[s] = d.qpos
        return out

    cpu = np.stack([cpu_run(m, w) for w, m in enumerate(models)], axis=1)
    batch = WarpBatch(models, device=warp_cpu)
    for name in ("body_mass", "dof_frictionloss", "dof_damping"):  # the per-world fields are on the device
        np.testing.assert_allclose(getattr(batch.model, name).numpy(), batch.fields[name], rtol=1e-6)
    dev = np.zeros_like(cpu)
    for s in range(STEPS):
        batch.step(ctrl[s])
        dev[s] = batch.state()[0]
    deviation = np.abs(dev - cpu).max()
    # world w's controls on world 0's model: how far a world would be with the wrong friction and masses
    wrong = max(np.abs(cpu_run(models[0], w) - dev[:, w]).max() for w in range(1, len(WORLDS)))
    print(f"{asm.n_modules} modules, {len(WORLDS)} worlds, {STEPS} steps: max |q_warp - q_cpu| = {deviation:.3g} rad; "
          f"on world 0's model instead: {wrong:.3g} rad")  # fmt: skip
    assert deviation < OPEN_LOOP_TOL
    assert wrong > 100 * OPEN_LOOP_TOL


def test_device_passivity_matches_kernels(warp_cpu):
    from m2r_gym.experimental.warp import device_passivity_torque

    dyn = generate(BRANCHED, default_params(), "fixed")
    rng = np.random.default_rng(0)
    q, qd, qd_r, qdd_r = (rng.uniform(-1.5, 1.5, (8, dyn.nv)) for _ in range(4))
    ref = np.zeros_like(q)
    ws = np.zeros(layout.workspace_size(dyn.n_links, dyn.nv))
    for b in range(len(q)):
        recursions.passivity_torque(*dyn.kernel_model, q[b], qd[b], qd_r[b], qdd_r[b], ref[b], ws)
    out = device_passivity_torque(dyn, q, qd, qd_r, qdd_r, device=warp_cpu)
    np.testing.assert_allclose(out, ref, rtol=1e-10, atol=1e-12)  # both float64


@pytest.mark.parametrize("law", ["pd", "computed_torque", "adaptive"])
def test_device_law_matches_run_substeps(warp_cpu, law):
    from m2r_gym.experimental.warp import DeviceLaw, WarpBatch

    p = default_params()
    models = world_plants(CHAIN, WORLDS)
    dyn = generate(CHAIN, p, "fixed")
    ctrl_of = actuator_order(models[0], dyn.dof_modules)
    n, W, E = dyn.n_joints, len(WORLDS), STEPS // 20
    residual = 0.01 * np.arange(W)[:, None] * np.ones((W, n))
    feedforward = np.full((W, n), 0.02)
    cpu, cpu_sums, cpu_theta = np.zeros((E, W, n)), np.zeros((E, W, 6)), []
    for w, m in enumerate(models):  # the env's compiled physics loop, world by world
        c = make_controller(law)
        c.reset(dyn, m.opt.timestep)
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        joints = np.arange(n)  # a fixed base, rigid mates: the joints are qpos itself
        hw = hardware_buffers(Hardware(), d.qpos, d.qvel, joints, joints, 0, m.opt.timestep)  # ideal hardware
        for e in range(E):
            t, q_d, qd_d, qdd_d = _references(e, n)
            sums = np.zeros(6)
            run_substeps(MJ_STEP, m._address, d._address, True, *c.kernel_args(), d.qpos, d.qvel, d.qacc, d.ctrl,
                         d.qfrc_applied, q_d, qd_d, qdd_d, q_d, qd_d, WORLDS[w].torque(t), residual[w], feedforward[w],
                         c.tau_max, p.q_limit, ctrl_of, c.tau, np.zeros(n), np.array([e == 0]), sums, hw,
                         np.zeros((len(t), n)))  # fmt: skip
            cpu[e, w], cpu_sums[e, w] = d.qpos, sums
        cpu_theta.append(c.theta.copy())
    batch = WarpBatch(models, device=warp_cpu)
    c = make_controller(law)
    c.reset(dyn, models[0].opt.timestep)
    device = DeviceLaw(batch, c, ctrl_of, p.q_limit)
    dev, dev_sums = np.zeros_like(cpu), np.zeros((E, W, 5))  # the device keeps the first five
    for e in range(E):
        t, q_d, qd_d, qdd_d = _references(e, n)
        disturbance = np.stack([world.torque(t) for world in WORLDS])
        sums, unstable = device.substeps(q_d, qd_d, qdd_d, disturbance, residual, feedforward, first=e == 0)
        dev[e], dev_sums[e] = batch.state()[0], sums
        assert not unstable.any()
    deviation = np.abs(dev - cpu).max()
    print(f"{law}: {W} worlds, {STEPS} physics steps: max |q_warp - q_cpu| = {deviation:.3g} rad")
    assert deviation < CLOSED_LOOP_TOL
    assert np.abs(cpu[:, 1:] - cpu[:, :1]).max() > 100 * CLOSED_LOOP_TOL
    # Σe², Σė², Στ², Σ|τq̇| to 1 %; Σ(Δτ)² is a sum of squared differences of float32 commands (not compared)
    np.testing.assert_allclose(dev_sums[..., [0, 1, 2, 4]], cpu_sums[..., [0, 1, 2, 4]], rtol=1e-2)
    if law == "adaptive":  # θ integrates Γ·ξ·s with s = ė + Λe (Λ ≈ 600/s): it amplifies the float32 state error
        theta, ref = device.theta, np.stack(cpu_theta)
        print(f"  max |θ_warp - θ_cpu| = {np.abs(theta - ref).max():.3g} (max |θ| = {np.abs(ref).max():.3g})")
        np.testing.assert_allclose(theta, ref, rtol=0, atol=1e-4 * np.abs(ref).max())


def test_device_law_on_several_assemblies(warp_cpu):
    """Four different assemblies of one structure in one batch, each world's adaptive law on its own equations."""
    from m2r_gym.experimental.warp import DeviceLaw, batch_for_assemblies

    p = default_params()
    batch, ctrl_of, dyns = batch_for_assemblies(GROUP, WORLDS, p, device=warp_cpu)
    n, W, E = dyns[0].n_joints, len(WORLDS), STEPS // 20
    cpu, cpu_tau, ctrls = np.zeros((E, W, n)), np.zeros((W, n)), []
    models = [world_plants(a, [w], p)[0] for a, w in zip(GROUP, WORLDS, strict=True)]
    for w, m in enumerate(models):
        c = make_controller("adaptive")
        c.reset(dyns[w], m.opt.timestep)
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        joints = np.arange(n)  # a fixed base, rigid mates: the joints are qpos itself
        hw = hardware_buffers(Hardware(), d.qpos, d.qvel, joints, joints, 0, m.opt.timestep)  # ideal hardware
        for e in range(E):
            t, q_d, qd_d, qdd_d = _references(e, n)
            run_substeps(MJ_STEP, m._address, d._address, True, *c.kernel_args(), d.qpos, d.qvel, d.qacc, d.ctrl,
                         d.qfrc_applied, q_d, qd_d, qdd_d, q_d, qd_d, WORLDS[w].torque(t), np.zeros(n), np.zeros(n),
                         c.tau_max, p.q_limit, ctrl_of[w], c.tau, cpu_tau[w], np.array([e == 0]), np.zeros(6), hw,
                         np.zeros((len(t), n)))  # fmt: skip
            cpu[e, w] = d.qpos
        c.reset(dyns[w], m.opt.timestep)
        ctrls.append(c)
    device = DeviceLaw(batch, ctrls, ctrl_of, p.q_limit)
    dev = np.zeros_like(cpu)
    for e in range(E):
        t, q_d, qd_d, qdd_d = _references(e, n)
        disturbance = np.stack([world.torque(t) for world in WORLDS])
        device.substeps(q_d, qd_d, qdd_d, disturbance, first=e == 0)
        dev[e] = batch.state()[0]
    deviation = np.abs(dev - cpu).max()
    tau_dev = np.abs(device.tau_base - cpu_tau).max()
    tau_spread = np.abs(cpu_tau[1:] - cpu_tau[:1]).max()  # the assemblies need other torques
    print(f"{W} assemblies of one structure, adaptive: max |q_warp - q_cpu| = {deviation:.3g} rad, "
          f"last base torques within {tau_dev:.3g} N·m (worlds apart by {tau_spread:.3g} N·m)")  # fmt: skip
    assert deviation < CLOSED_LOOP_TOL
    assert tau_dev < 1e-3 * tau_spread


# ---------------------------------------------------------------------------------------------- m2r bench warp


def test_bench_warp_is_a_suite_that_all_leaves_out():
    from m2r_gym.tools.bench import NEEDS, NOT_IN_ALL, SUITES

    assert SUITES["warp"][:2] == ("warp", "bench_warp") and NEEDS["warp"] == ("mujoco_warp",)
    assert NOT_IN_ALL == {"warp"}


def test_bench_warp_runs_the_device_law_beside_one_cpu_core(warp_cpu, tmp_path):
    """``m2r bench warp`` on a few worlds: one record per world count, world 0 on the device following world 0
    on the CPU to the float32 bound of the closed-loop checks above."""
    import json

    from m2r_gym.cli import main

    js = tmp_path / "warp.json"
    assert main(["bench", "warp", "--quick", "--device", warp_cpu, "--worlds", "1", "3", "--json", str(js)]) == 0
    records = json.loads(js.read_text())
    assert [r["details"]["worlds"] for r in records] == [1, 3] and {r["suite"] for r in records} == {"warp"}
    for r in records:
        assert r["value"] > 0 and r["reference_value"] > 0 and r["details"]["env_steps"] == 5
        assert r["details"]["max_q_deviation_world0_rad"] < CLOSED_LOOP_TOL  # measured 2.7e-8 rad
