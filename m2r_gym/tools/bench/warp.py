"""``m2r bench warp``: Track-v0's physics for W worlds on a Warp device (MuJoCo Warp, the base law on the device:
:mod:`m2r_gym.experimental.warp`), beside one CPU core running the same assembly's world 0 (docs/warp.md).

The figure is simulated seconds per wall-clock second: W × simulated time ÷ wall time over ``env_steps`` env
steps (20 physics steps of 1 ms each, the base law at each) per repeat, the references copied to the device
and the state back every env step; the setup (plant compiles, kernel compile or load, graph capture) is
reported on its own as ``details["setup_s"]``. The reference is world 0 through
:func:`m2r_gym.envs.physics.run_substeps` (CPU MuJoCo and the compiled law) over the same episode; ratio > 1:
the device simulates faster. ``details["max_q_deviation_world0_rad"]`` is world 0's largest joint-angle
difference between the two over the run.

Not part of ``m2r bench all``: it needs ``mujoco-warp`` and is meant for a GPU (Warp's default device, or
``--device``); on Warp's CPU device it takes minutes and measures kernel launches, not physics.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from types import ModuleType
from typing import Any

import mujoco
import numpy as np

from m2r_gym.control import make_controller
from m2r_gym.dynamics import GeneratedDynamics
from m2r_gym.envs.physics import MJ_STEP, run_substeps
from m2r_gym.experimental.warp import DeviceLaw, World, batch_for_assemblies, require_warp, world_plants
from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.params import ModuleParams, default_params
from m2r_gym.robot.sampling import sample_assembly
from m2r_gym.sim.hardware import Hardware, hardware_buffers
from m2r_gym.util.timing import median_record

SUBSTEPS, DT = 20, 1e-3  # Track-v0's physics steps per env step and physics step [s]


def references(step: int, n: int) -> tuple[np.ndarray, ...]:
    """``(t (S,), q_d, q̇_d, q̈_d (S, n))`` of env step ``step``: a 0.5 Hz sine of 0.3 rad per joint, phases apart."""
    t = (step * SUBSTEPS + np.arange(SUBSTEPS)) * DT
    arg = 2 * np.pi * 0.5 * t[:, None] + np.arange(n)[None, :]
    return t, 0.3 * np.sin(arg), 0.3 * np.pi * np.cos(arg), -0.3 * np.pi**2 * np.sin(arg)


def random_worlds(rng: np.random.Generator, count: int) -> list[World]:
    """``count`` worlds with Track-v0-like friction, payload, mass spread and disturbance drawn from ``rng``."""
    return [World(coulomb=float(rng.uniform(0, 0.3)), viscous=float(rng.uniform(0, 0.2)),
                  payload=float(rng.uniform(0.01, 0.1)), mass_spread=0.1, seed=k,
                  disturbance=(float(rng.uniform(0, 0.2)), float(rng.uniform(0.5, 2)), 0.0))
            for k in range(count)]  # fmt: skip


class CpuWorld:
    """One world through the env's compiled physics loop (CPU MuJoCo, the compiled law, ideal hardware)."""

    def __init__(
        self, asm: Assembly, world: World, params: ModuleParams, law: str, dyn: GeneratedDynamics, ctrl_of: np.ndarray
    ) -> None:
        self.world, self.q_limit, self.ctrl_of, n = world, params.q_limit, ctrl_of, dyn.n_joints
        self.model = world_plants(asm, [world], params)[0]
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        self.controller = make_controller(law)
        self.controller.reset(dyn, DT)
        joints = np.arange(n)  # a fixed base, rigid mates: the joints are qpos itself
        self.hw = hardware_buffers(Hardware(), self.data.qpos, self.data.qvel, joints, joints, 0, DT)
        self.noise, self.tau_base, self.zeros = np.zeros((SUBSTEPS, n)), np.zeros(n), np.zeros(n)

    def start_from(self, qpos: np.ndarray, qvel: np.ndarray, theta: np.ndarray) -> None:
        """Continue from another simulation's state and adaptive ``θ`` (so both run the same episode)."""
        self.data.qpos[:], self.data.qvel[:], self.controller.theta[:] = qpos, qvel, theta

    def substeps(self, t: np.ndarray, q_d: np.ndarray, qd_d: np.ndarray, qdd_d: np.ndarray) -> None:
        """One env step's physics steps, at times ``t``, tracking ``q_d, q̇_d, q̈_d``."""
        c, d = self.controller, self.data
        args = (*c.kernel_args(), d.qpos, d.qvel, d.qacc, d.ctrl, d.qfrc_applied, q_d, qd_d, qdd_d, q_d, qd_d)
        run_substeps(MJ_STEP, self.model._address, d._address, True, *args, self.world.torque(t), self.zeros,
                     self.zeros, c.tau_max, self.q_limit, self.ctrl_of, c.tau, self.tau_base, np.zeros(1, bool),
                     np.zeros(6), self.hw, self.noise)  # fmt: skip


def bench_worlds(
    wp: ModuleType, asm: Assembly, worlds: list[World], env_steps: int, repeats: int, device: str | None, law: str
) -> dict[str, Any]:
    """The record of ``worlds`` on ``device`` against world 0 on one CPU core (see the module doc)."""
    p, W = default_params(), len(worlds)
    tic = time.perf_counter()
    batch, ctrl_of, dyns = batch_for_assemblies(asm, worlds, p, device)
    controller = make_controller(law)
    controller.reset(dyns[0], DT)
    dev_law, n = DeviceLaw(batch, controller, ctrl_of, p.q_limit), dyns[0].n_joints
    t, *refs = references(0, n)
    dev_law.substeps(*refs, np.stack([w.torque(t) for w in worlds]), first=True)  # compiles, captures a graph
    wp.synchronize_device(batch.device)
    setup = time.perf_counter() - tic
    CpuWorld(asm, worlds[0], p, law, dyns[0], ctrl_of[0]).substeps(*references(0, n))  # compiles or loads the loop
    cpu = CpuWorld(asm, worlds[0], p, law, dyns[0], ctrl_of[0])
    qpos, qvel = batch.state()
    cpu.start_from(qpos[0], qvel[0], dev_law.theta[0])
    dev_rates, cpu_rates, deviation = [], [], 0.0
    for r in range(repeats):
        t_dev = t_cpu = 0.0
        for e in range(env_steps):
            t, q_d, qd_d, qdd_d = references(1 + r * env_steps + e, n)
            tic = time.perf_counter()
            dev_law.substeps(q_d, qd_d, qdd_d, np.stack([w.torque(t) for w in worlds]))
            wp.synchronize_device(batch.device)
            t_dev, tic = t_dev + time.perf_counter() - tic, time.perf_counter()
            cpu.substeps(t, q_d, qd_d, qdd_d)
            t_cpu += time.perf_counter() - tic
            deviation = max(deviation, float(np.abs(batch.state()[0][0] - cpu.data.qpos).max()))
        dev_rates.append(env_steps * SUBSTEPS * DT * W / t_dev)
        cpu_rates.append(env_steps * SUBSTEPS * DT / t_cpu)
    name = f"MuJoCo Warp Track physics ({law} law on the device, {asm.n_modules} modules, {W} worlds, {batch.device})"
    return median_record(f"{name}, simulated s/s", dev_rates, "sim s/s",
                         "CPU MuJoCo run_substeps, same assembly, one core; ratio > 1: device faster", cpu_rates,
                         {"worlds": W, "env_steps": env_steps * repeats, "substeps": SUBSTEPS, "setup_s": setup,
                          "max_q_deviation_world0_rad": deviation})  # fmt: skip


def bench_warp(
    n_modules: int = 6,
    worlds: Sequence[int] = (1, 64, 1024),
    env_steps: int = 25,
    repeats: int = 3,
    device: str | None = None,
    law: str = "adaptive",
    seed: int = 0,
) -> list[dict[str, Any]]:
    """:func:`bench_worlds` of one ``n_modules`` assembly (a locked leaf) for each count of ``worlds``, each a
    new draw of :func:`random_worlds`."""
    wp, _ = require_warp()
    rng = np.random.default_rng(seed)
    asm = sample_assembly(rng, n_modules=(n_modules, n_modules), locked_terminal=True)
    return [bench_worlds(wp, asm, random_worlds(rng, W), env_steps, repeats, device, law) for W in worlds]
