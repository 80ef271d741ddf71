"""Hardware effects (m2r_gym.sim.hardware) against MuJoCo stepped by hand with the effect written out: delays,
encoder readings, motor limits; reproducibility per seed, the realism preset, stability with it on."""

import dataclasses
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from m2r_gym import Assembly
from m2r_gym.envs import LocomotionEnv, ReachEnv, TrackEnv
from m2r_gym.sim.hardware import RANGE_OPTIONS, REALISM_PRESETS, RIPPLE_CYCLES, Hardware

CHAIN = Assembly(3, [(0, 1, 4), (1, 2, 4)], locked=[2])  # two joints
QUIET = {"assembly": CHAIN, "coulomb_range": (0.0, 0.0), "viscous_range": (0.0, 0.0),
         "disturbance_range": (0.0, 0.0), "payload_range": (0.0, 0.0), "mass_spread": 0.0}  # fmt: skip
PURE = {**QUIET, "base_controller": None, "residual_scale": 0.5}  # the command is the action: u = 0.5 τ_max a
SPRING = {"mate_frequency_range": (60.0, 60.0)}
EFFECTS = {
    "control_delay_range": {"control_delay_range": (2, 2)},
    "sensor_delay_range": {"sensor_delay_range": (1, 1)},
    "encoder_resolution_range": {"encoder_resolution_range": (0.01, 0.01)},
    "encoder_noise_range": {"encoder_noise_range": (0.002, 0.002)},
    "torque_ripple_range": {"torque_ripple_range": (0.2, 0.2)},
    "torque_speed_range": {"torque_speed_range": (0.2, 0.2)},
    "mate_frequency_range": SPRING,
    "mate_damping_range": {**SPRING, "mate_damping_range": (0.5, 0.5)},
}  # damping: of a spring


def actions(env, steps: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (steps, *env.action_space.shape))


def true_states(env, acts: np.ndarray, torque) -> tuple[np.ndarray, np.ndarray]:
    """``(qpos, qvel)`` after each physics step of a copy of the env's plant driven by ``torque(k, u, qpos,
    qvel)`` (``u``: the commands of physics steps 0..k), and the state before step 0 first."""
    sim = env.unwrapped.sim
    d = mujoco.MjData(sim.model)
    d.qpos[:], d.qvel[:] = sim.data.qpos, sim.data.qvel
    tau_max, scale, S = env.unwrapped.tau_max, 0.5 * env.unwrapped.tau_max, env.unwrapped.substeps
    commands, qpos, qvel = [], [d.qpos.copy()], [d.qvel.copy()]
    for a in acts:
        for _ in range(S):
            commands.append(np.clip(scale * a[: len(sim.ctrl_of)], -tau_max, tau_max))
            d.ctrl[sim.ctrl_of] = torque(len(commands) - 1, commands, d.qpos.copy(), d.qvel.copy())
            mujoco.mj_step(sim.model, d)
            qpos.append(d.qpos.copy())
            qvel.append(d.qvel.copy())
    return np.array(qpos), np.array(qvel)


def run(env, acts: np.ndarray) -> np.ndarray:
    return np.array([env.step(a)[0]["joints"][:, 0] for a in acts])


def test_ideal_hardware_by_default_and_its_options_listed():
    env = TrackEnv(**QUIET)
    env.reset(seed=0)
    assert env.hardware.ideal and env.hardware == Hardware(ripple_phase=(0.0, 0.0))
    assert set(RANGE_OPTIONS.values()) == set(EFFECTS)


def test_control_delay_applies_the_command_d_physics_steps_late():
    env = TrackEnv(**PURE, control_delay_range=(3, 3))
    env.reset(seed=1)
    acts = actions(env, 4)
    want, _ = true_states(env, acts, lambda k, u, q, qd: u[k - 3] if k >= 3 else 0.0 * u[k])
    run(env, acts)
    np.testing.assert_array_equal(env.unwrapped.sim.data.qpos, want[-1])


def test_torque_ripple_and_torque_speed_limit_shape_the_applied_torque():
    env = TrackEnv(**PURE, torque_ripple_range=(0.3, 0.3), torque_speed_range=(0.25, 0.25))
    env.reset(seed=2)
    hw = env.hardware
    phase, tau_max = np.array(hw.ripple_phase), env.tau_max
    assert len(set(phase)) == 2 and hw.torque_ripple == 0.3

    def motor(k, u, q, qd):
        a = u[k] * (1 + 0.3 * np.sin(RIPPLE_CYCLES * q + phase))
        limit = tau_max * np.maximum(0.0, 1 - 0.25 * np.abs(qd))
        return np.clip(a, -limit, limit)

    acts = actions(env, 5, seed=3)
    want, _ = true_states(env, acts, motor)
    run(env, acts)
    np.testing.assert_allclose(env.unwrapped.sim.data.qpos, want[-1], rtol=0, atol=1e-12)


def test_delayed_quantised_readings_are_what_the_agent_sees():
    env = TrackEnv(**PURE, sensor_delay_range=(4, 4), encoder_resolution_range=(0.01, 0.01))
    env.reset(seed=4)
    acts = actions(env, 3, seed=5)
    qpos, _ = true_states(env, acts, lambda k, u, q, qd: u[k])
    seen = run(env, acts)
    S = env.substeps
    for k in range(len(acts)):  # the last reading of agent step k: the state before physics step S(k+1) − 1, 4 late
        truth = qpos[S * (k + 1) - 1 - 4]
        np.testing.assert_allclose(seen[k, :2], np.round(truth / 0.01) * 0.01, rtol=0, atol=1e-6)  # float32 obs


def test_derived_velocity_follows_the_true_one():
    """Quantised angles (16 bits), differentiated and low-passed as a driver does: close to MuJoCo's velocity,
    never its exact value, and the adaptive controller still tracks on them."""
    count = 2 * np.pi / 2**16
    env = TrackEnv(**QUIET, encoder_resolution_range=(count, count))
    env.reset(seed=6)
    errors, speeds = [], []
    for _ in range(100):
        env.step(np.zeros(env.action_space.shape))
        q, qd = env.joint_readings
        errors.append(np.abs(qd - env.sim.qd))
        # half a count, plus the motion since the last reading (at the last physics step's start, 1 ms ago)
        assert np.all(np.abs(q - env.sim.q) <= count / 2 + 1.5e-3 * np.abs(env.sim.qd) + 1e-9)
        speeds.append(np.abs(env.sim.qd))
    assert 0 < np.mean(errors) < 0.25 * np.mean(speeds)  # quantisation: ±0.1 rad/s per count and physics step


@pytest.mark.parametrize("option", sorted(EFFECTS))
def test_each_effect_changes_the_trajectory_and_is_reproducible_per_seed(option):
    base = SPRING if option == "mate_damping_range" else {}  # its effect: on a spring's
    ideal, on, again = (TrackEnv(**QUIET, **kw) for kw in (base, EFFECTS[option], EFFECTS[option]))
    for env in (ideal, on, again):
        env.reset(seed=7)
    acts = actions(ideal, 15, seed=8)
    a, b, c = run(ideal, acts), run(on, acts), run(again, acts)
    assert not np.array_equal(a, b)
    np.testing.assert_array_equal(b, c)


def test_compliant_mates_are_hidden_springs_that_ring():
    """Each mate between two modules becomes three hinges with the spring −k·θ (MuJoCo's qfrc_spring) that the
    controller's model lacks; under gravity and the tracking motion they deflect, and the deflection moves."""
    env = TrackEnv(**QUIET, mate_frequency_range=(60.0, 60.0), mate_damping_range=(0.2, 0.2))
    env.reset(seed=9)
    m, d = env.sim.model, env.sim.data
    mates = [j for j in range(m.njnt) if "_mate_" in m.joint(j).name]
    assert len(mates) == 3 * (CHAIN.n_modules - 1) and env.sim.dynamics.nq == env.n_dof == 2
    qpos, dofs = m.jnt_qposadr[mates], m.jnt_dofadr[mates]
    np.testing.assert_array_equal(m.dof_frictionloss[dofs], 0.0)  # the episode's joint friction is not theirs
    angles, probe = [], mujoco.MjData(m)
    for _ in range(50):
        env.step(np.zeros(env.action_space.shape))
        probe.qpos[:], probe.qvel[:] = d.qpos, d.qvel
        mujoco.mj_forward(m, probe)  # the passive forces of the state now
        np.testing.assert_allclose(probe.qfrc_spring[dofs], -m.jnt_stiffness[mates] * d.qpos[qpos], rtol=1e-12)
        angles.append(d.qpos[qpos].copy())
    angles = np.array(angles)
    assert np.abs(angles).max() > 1e-4 and np.ptp(angles, axis=0).max() > 1e-4
    assert np.abs(angles).max() < 0.05  # stiff: at most milliradians


def test_reach_sees_where_the_compliant_plant_puts_its_tip():
    """Reach-v0's tip (reward and observation) is the plant's: with compliant mates it is the deflected one,
    an independent MuJoCo forward pass of the same state, millimetres from the nominal kinematics at the
    joint angles; with rigid mates the two agree."""
    for mates, far in (({}, False), ({"mate_frequency_range": (40.0, 40.0), "mate_damping_range": (0.3, 0.3)}, True)):
        env = ReachEnv(n_modules=4, split=None, **mates)
        env.reset(seed=2)
        for _ in range(10):
            obs, *_ = env.step(0.5 * np.ones(env.action_space.shape, np.float32))
        probe = mujoco.MjData(env.sim.model)
        probe.qpos[:], probe.qvel[:] = env.sim.data.qpos, env.sim.data.qvel
        mujoco.mj_forward(env.sim.model, probe)
        tip = obs["task"][3:6]
        np.testing.assert_allclose(tip, probe.site(env._tip).xpos, atol=1e-6)  # float32 observation
        nominal = env.sim.dynamics.frame_pose(env.sim.q, env._tip)[:3, 3]
        assert (np.abs(tip - nominal).max() > 1e-4) == far


def test_a_mate_rings_at_its_frequency_when_the_rest_is_held():
    """Free vibration of one mate hinge, every other coordinate held (a huge armature), no gravity: the period
    of its swing is that of ``mate_frequency`` (damped: ``f √(1 − ζ²)``)."""
    from m2r_gym.sim.plant import Mismatch, build_plant

    f, zeta = 50.0, 0.05
    m = build_plant(CHAIN, mismatch=Mismatch(mate_frequency=f, mate_damping=zeta))
    mate = next(j for j in range(m.njnt) if m.joint(j).name == "m2_mate_y")
    v = m.jnt_dofadr[mate]
    m.dof_armature[np.arange(m.nv) != v] = 1e6
    m.opt.gravity[:] = 0.0
    d = mujoco.MjData(m)
    d.qvel[v] = 0.1
    angle = []
    for _ in range(400):  # 0.4 s: 20 periods
        mujoco.mj_step(m, d)
        angle.append(d.qpos[m.jnt_qposadr[mate]])
    ups = np.flatnonzero((np.array(angle[:-1]) < 0) & (np.array(angle[1:]) >= 0))  # upward zero crossings
    period = np.diff(ups).mean() * m.opt.timestep
    assert 1 / period == pytest.approx(f * np.sqrt(1 - zeta**2), rel=0.03)


def test_the_paper_preset_fills_the_ranges_left_at_zero_and_draws_inside_them():
    preset = REALISM_PRESETS["paper"]
    env = TrackEnv(**QUIET, realism="paper", control_delay_range=(5, 5))
    assert env.config.hardware_ranges == {**preset, "control_delay_range": (5, 5)}
    env = TrackEnv(**QUIET, realism="paper")
    for seed in range(30):
        env.reset(seed=seed)
        for name, option in RANGE_OPTIONS.items():
            lo, hi = preset[option]
            assert lo <= getattr(env.hardware, name) <= hi, (name, seed)


def test_the_preset_is_documented_with_its_values():
    doc = (Path(__file__).parents[1] / "docs" / "envs.md").read_text()
    section = doc[doc.index("## Hardware effects") :]
    for option, (lo, hi) in REALISM_PRESETS["paper"].items():
        row = re.search(rf"^\| `{option}` \|.*$", section, re.M)
        assert row, option
        shown = [float(x) for x in re.findall(r"`\(([-\de.]+), ([-\de.]+)\)`", row.group(0))[-1]]
        np.testing.assert_allclose(shown, [lo, hi], rtol=1e-3)


@pytest.mark.parametrize("cls", [TrackEnv, ReachEnv, LocomotionEnv])
def test_check_env_passes_with_every_effect(cls):
    check_env(cls(realism="paper", n_modules=3, split=None), skip_render_check=True)


@pytest.mark.parametrize("cls", [TrackEnv, LocomotionEnv])
def test_physics_stays_stable_with_the_preset(cls):
    env = cls(realism="paper", n_modules=(4, 6), split=None)
    for seed in range(3):
        env.reset(seed=seed)
        for _ in range(100):
            _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
            assert not info["unstable"], (seed, env.hardware)
            if terminated or truncated:
                break


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("control_delay_range", (0.5, 1)),
        ("sensor_delay_range", (0, 60)),
        ("torque_ripple_range", (0.0, 1.5)),
        ("encoder_noise_range", (-1, 0)),
    ],
)
def test_bad_ranges_are_refused(option, value):
    with pytest.raises(ValueError, match=option):
        TrackEnv(**{option: value})


def test_unknown_preset_is_refused():
    with pytest.raises(ValueError, match="realism: expected None or one of"):
        TrackEnv(realism="lab")


def test_hardware_draws_leave_the_rest_of_the_episode_and_each_other_alone():
    """The same seed gives the same assembly, references and plant randomisation with and without hardware
    effects, and switching one effect off leaves every other effect's draw as it was."""
    preset = REALISM_PRESETS["paper"]
    ideal, real = TrackEnv(n_modules=(2, 6), split=None), TrackEnv(n_modules=(2, 6), split=None, **preset)
    fewer = TrackEnv(n_modules=(2, 6), split=None, **{**preset, "sensor_delay_range": (0, 0)})
    for seed in range(5):
        (o1, i1), (o2, i2), _ = ideal.reset(seed=seed), real.reset(seed=seed), fewer.reset(seed=seed)
        assert i1["assembly"] == i2["assembly"]
        np.testing.assert_array_equal(o1["joints"][:, 2:4], o2["joints"][:, 2:4])  # the references
        assert ideal.sim.model.dof_frictionloss[ideal.sim.joint_qvel].tolist() == real.sim.model.dof_frictionloss[
            real.sim.joint_qvel].tolist()  # fmt: skip
        a, b = real.hardware, fewer.hardware
        assert b.sensor_delay == 0 and a == dataclasses.replace(b, sensor_delay=a.sensor_delay)
