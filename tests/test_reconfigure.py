"""Reconfiguration events that change the joints (Track-v0, reconfigure_kinds=("actuated",)): fixed spaces,
the new joint controlled at once and starting on its reference, adaptive state kept by module."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from m2r_gym.envs import RECONFIGURE_KINDS, ReachEnv, TrackEnv

JOINTS = {"n_modules": (3, 4), "split": None, "reconfigure_kinds": ("actuated",), "max_attached": 2}


def until_event(env, prefix: str, steps: int = 400):
    """Step with zero actions until an event whose description starts with ``prefix``; its step's output."""
    zero = np.zeros(env.action_space.shape)
    for _ in range(steps):
        out = env.step(zero)
        if (out[4]["reconfigured"] or "").startswith(prefix):
            return out
        assert not (out[2] or out[3])
    raise AssertionError(f"no {prefix!r} event in {steps} steps")


def test_kinds_are_exported_and_checked():
    assert RECONFIGURE_KINDS == ("payload", "actuated")
    with pytest.raises(ValueError, match="reconfigure_kinds: expected a non-empty subset"):
        TrackEnv(reconfigure_kinds=("joints",))
    with pytest.raises(ValueError, match="no events that change the joints"):
        ReachEnv(reconfigure_prob=0.1, reconfigure_kinds=("actuated",))


def test_slots_leave_room_for_attached_joints():
    env = TrackEnv(**JOINTS, reconfigure_prob=0.1)
    assert env.max_dof == 3 + 2 and env.max_modules == 4 + 2  # locked leaf: 4 modules have 3 joints


def test_a_joint_that_appears_is_controlled_from_the_next_step_and_starts_on_its_reference():
    env = TrackEnv(**JOINTS, reconfigure_prob=0.2)
    obs, _ = env.reset(seed=3)
    shapes = {k: v.shape for k, v in obs.items()}
    n = env.n_dof
    obs, _, _, _, info = until_event(env, "attached actuated")
    new = int(info["reconfigured"].split()[-1])
    assert env.n_dof == n + 1 and obs["mask"].sum() == n + 1 and new in obs["joint_module"]
    assert {k: v.shape for k, v in obs.items()} == shapes
    i = list(env.sim.dynamics.dof_modules).index(new)
    assert obs["joints"][i, 4] == 0.0 and obs["joints"][i, 3] == 0.0  # on its reference, at rest: e = 0, q̇_d = 0
    motor = env.sim.ctrl_of[i]
    obs, _, _, _, info = env.step(np.zeros(env.action_space.shape))
    assert env.sim.data.ctrl[motor] != 0.0 and obs["joints"][i, 5] != 0.0  # its motor, and τ_base, are on
    errors = []
    for _ in range(50):  # one second: the new joint tracks its (moving) reference
        obs, _, _, _, info = env.step(np.zeros(env.action_space.shape))
        assert not info["unstable"]
        errors.append(abs(obs["joints"][i, 4]))
    assert max(errors) < 0.05 and np.ptp(obs["joints"][:, 2]) > 0


def test_surviving_joints_keep_their_adaptive_state_and_new_ones_start_fresh():
    with_events = TrackEnv(**JOINTS, reconfigure_prob=0.2)
    without = TrackEnv(**{**JOINTS, "max_dof": with_events.max_dof, "max_modules": with_events.max_modules})
    with_events.reset(seed=5)
    without.reset(seed=5)  # the same episode up to the event: events have their own random numbers
    zero = np.zeros(with_events.action_space.shape)
    for _ in range(400):
        info = with_events.step(zero)[4]
        without.step(zero)
        if info["reconfigured"]:
            break
    assert info["reconfigured"].startswith("attached actuated")
    before, after = list(without.sim.dynamics.dof_modules), list(with_events.sim.dynamics.dof_modules)
    theta_before, theta_after = without.controller.theta, with_events.controller.theta
    for i, m in enumerate(after):
        if m in before:
            np.testing.assert_array_equal(theta_after[i], theta_before[before.index(m)])
        else:
            assert not theta_after[i].any()
    assert theta_before.any()  # the test means something: the adaptation had moved


def test_detaching_an_actuated_module_removes_its_joint():
    env = TrackEnv(**JOINTS, reconfigure_prob=0.3)
    env.reset(seed=1)
    until_event(env, "attached actuated")
    zero = np.zeros(env.action_space.shape)
    for _ in range(400):
        n, modules = env.n_dof, list(env.sim.dynamics.dof_modules)
        obs, _, _, _, info = env.step(zero)
        if (info["reconfigured"] or "").startswith("detached"):
            break
    gone = int(info["reconfigured"].split()[-1])
    assert gone in modules and env.n_dof == n - 1 and obs["mask"].sum() == n - 1
    assert gone not in env.sim.dynamics.dof_modules


def test_joint_events_are_reproducible_per_seed_and_stable():
    def episode(seed):
        env = TrackEnv(**{**JOINTS, "reconfigure_kinds": RECONFIGURE_KINDS}, reconfigure_prob=0.05, realism="paper")
        env.reset(seed=seed)
        rng, trace, events = np.random.default_rng(seed), [], 0
        while True:
            obs, r, terminated, truncated, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
            assert not info["unstable"], info
            trace.append(np.concatenate([obs["joints"].ravel(), obs["mask"], [r]]))
            events += bool(info["reconfigured"])
            if terminated or truncated:
                return np.array(trace), events

    for seed in range(2):
        (a, events), (b, _) = episode(seed), episode(seed)
        np.testing.assert_array_equal(a, b)
        assert events >= 3


def test_check_env_with_joint_events():
    env = TrackEnv(**{**JOINTS, "reconfigure_kinds": RECONFIGURE_KINDS}, reconfigure_prob=0.5)
    check_env(env, skip_render_check=True)


def test_informed_events_give_the_controller_the_attached_modules_true_masses():
    """``informed_events``: after an attach, the controller's M(q) is MuJoCo's for a robot whose attached module
    has the plant's block masses and every other module the nominal ones (no payload, no friction)."""
    import mujoco

    from m2r_gym.robot.blocks import block_tree
    from m2r_gym.sim.plant import Mismatch, build_plant

    kw = {**JOINTS, "reconfigure_prob": 0.2, "payload_range": (0.0, 0.0), "mass_spread": 0.3}
    informed, nominal = TrackEnv(**kw, informed_events=True), TrackEnv(**kw)
    for env in (informed, nominal):
        env.reset(seed=3)
        _, _, _, _, info = until_event(env, "attached")
    new = int(info["reconfigured"].split()[-1])
    sim = informed.sim
    known = {b.name: sim.mass_factors[b.name] for b in block_tree(sim.assembly, informed.params.d) if b.module == new}
    factors = {**dict.fromkeys(sim.mass_factors, 1.0), **known}  # every block of the reference plant given
    model = build_plant(sim.assembly, informed.params, Mismatch(mass_spread=0.3), None, factors)
    data = mujoco.MjData(model)
    data.qpos[:] = np.random.default_rng(0).uniform(-1, 1, model.nq)
    mujoco.mj_forward(model, data)
    reference = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, reference)
    np.testing.assert_allclose(informed.controller.dyn.mass_matrix(data.qpos), reference, atol=1e-12)
    assert np.abs(nominal.controller.dyn.mass_matrix(data.qpos) - reference).max() > 1e-6  # the nominal one differs
    with pytest.raises(ValueError, match="informed_events: expected True or False"):
        TrackEnv(informed_events="yes")


def test_payload_events_on_compliant_hardware_keep_tracking():
    """With ``realism="paper"`` every mate is compliant: an attached payload module adds hidden hinges and moves
    the joints' plant coordinates without changing the joints. The hardware's buffers must follow (they read the
    joints by coordinate); they did not, and the error grew from 1.6 to 85 mrad on the validation set."""
    env = TrackEnv(n_modules=(4, 6), split=None, realism="paper", controller_gains="tuned_realism",
                   reconfigure_prob=0.2, reconfigure_kinds=("payload",))  # fmt: skip
    env.reset(seed=0)  # before the fix: 218 mrad; after: 1.6
    zero, errors, attached = np.zeros(env.action_space.shape), [], 0
    for _ in range(300):
        _, _, terminated, truncated, info = env.step(zero)
        errors.append(info["rms_error"])
        attached += str(info["reconfigured"]).startswith("attached")
        assert not (terminated or truncated)
    assert attached >= 3 and np.sqrt(np.mean(np.square(errors))) < 0.01


def contacts_with(sim, module: int) -> int:
    """MuJoCo's contact list now, read independently of ``Sim.contacts_of``: contacts with a geom of a body of
    ``module`` (MuJoCo body names ``m{module}_a`` / ``m{module}_b``)."""
    d, names = sim.data, [sim.model.body(int(b)).name for b in sim.model.geom_bodyid]
    own = {f"m{module}_a", f"m{module}_b"}
    return sum(names[d.contact.geom1[i]] in own or names[d.contact.geom2[i]] in own for i in range(d.ncon))


def test_attached_modules_never_touch_the_robot_or_the_floor(monkeypatch):
    """Many random event episodes, both kinds: at no agent step is an attached module in MuJoCo's contact list,
    and the clearance check did reject candidates on the way (the old check, contacts at the event's instant
    only, let 7 of 6 000 steps touch on 12 such episodes)."""
    import m2r_gym.envs.base as base

    rejected = []

    def spy(*args):
        *rest, clear = args

        def counted(sim, module):
            ok = clear(sim, module)
            rejected.append(not ok)
            return ok

        return reconfigure(*rest, counted)

    reconfigure = base.reconfigure
    monkeypatch.setattr(base, "reconfigure", spy)
    env = TrackEnv(n_modules=(3, 6), reconfigure_prob=0.1, reconfigure_kinds=("payload", "actuated"),
                   episode_seconds=4.0)  # fmt: skip
    zero = np.zeros(env.action_space.shape)
    attached = touching = 0
    for seed in range(16):
        env.reset(seed=seed)
        done = False
        while not done:
            _, _, term, trunc, info = env.step(zero)
            done = term or trunc
            assert not info["unstable"]
            attached += len(env.attached_modules)
            touching += sum(contacts_with(env.sim, m) for m in env.attached_modules)
        assert info["events_skipped"] == env.events_skipped
    assert attached > 1000 and touching == 0
    assert any(rejected) and not all(rejected)


def test_an_attachment_with_no_clear_connector_is_skipped_and_counted():
    from m2r_gym.envs.reconfigure import event_rng, reconfigure

    env = TrackEnv(**JOINTS, reconfigure_prob=0.1)
    env.reset(seed=0)
    before = env.sim
    slots = (env.max_dof, env.max_modules)
    builds = []
    event = reconfigure(before, [], env.config, slots, event_rng(1, 1), lambda a: builds.append(a) or env.sim,
                        lambda sim, m: False)  # fmt: skip
    assert event.sim is None and event.attached == [] and event.what.startswith("skipped")
    assert len(builds) == 20 and len({a.to_json() for a in builds}) == 20  # 20 different connectors tried
