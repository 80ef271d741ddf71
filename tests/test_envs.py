"""Every env (Track-v0, Reach-v0, Locomotion-v0): Gymnasium and SB3 conformance, determinism, pickling, bad
input; Track-v0 and Reach-v0: vector envs, reconfiguration."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import m2r_gym
from m2r_gym import Assembly, ModuleParams
from m2r_gym.envs import ENV_IDS, AnalyticBaseline, ReachEnv, TrackEnv

SMALL = {"n_modules": (2, 4)}


def make(env_id, **kw):
    return gym.make(env_id, **{**SMALL, **kw})


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("obs_mode", ["dict", "flat"])
def test_gymnasium_and_sb3_checkers(env_id, obs_mode):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = make(env_id, obs_mode=obs_mode)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(make(env_id, obs_mode=obs_mode).unwrapped, warn=False)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_same_episode(env_id):
    runs = []
    for _ in range(2):
        env = make(env_id, obs_mode="flat")
        obs, _ = env.reset(seed=123)
        rng = np.random.default_rng(0)
        traj = [obs]
        for _ in range(100):
            obs, r, te, tr, _ = env.step(rng.uniform(-1, 1, env.action_space.shape))
            traj += [obs, np.array([r])]
            if te or tr:
                obs, _ = env.reset()
                traj.append(obs)
        runs.append(np.concatenate([np.ravel(x) for x in traj]))
    assert np.array_equal(runs[0], runs[1])
    other = make(env_id, obs_mode="flat").reset(seed=124)[0]
    assert not np.array_equal(other, runs[0][: other.size])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pickle_round_trip_continues_identically(env_id):
    env = make(env_id, obs_mode="flat").unwrapped
    env.reset(seed=5)
    for _ in range(3):
        env.step(np.zeros(env.max_dof))
    clone = pickle.loads(pickle.dumps(env))
    a = np.full(env.max_dof, 0.3)
    for _ in range(5):
        o1, r1, *_ = env.step(a)
        o2, r2, *_ = clone.step(a)
        assert np.array_equal(o1, o2) and r1 == r2


def test_mask_matches_the_assembly_and_padding_is_ignored():
    env = TrackEnv(n_modules=(2, 6))
    for seed in range(10):
        obs, info = env.reset(seed=seed)
        n = info["n_dof"]
        assert n == len(Assembly.from_json(info["assembly"]).actuated) == env.sim.dynamics.nv
        assert obs["mask"].tolist() == [1.0] * n + [0.0] * (env.max_dof - n)
        assert np.all(obs["joints"][n:] == 0)
        asm = Assembly.from_json(info["assembly"])
        assert obs["morphology"][: asm.n_modules, -1].sum() == asm.n_modules  # "present" flags
    # actions in padding slots do nothing
    env.reset(seed=3)
    n = env.n_dof
    a = np.zeros(env.max_dof)
    if n < env.max_dof:
        b = a.copy()
        b[n:] = 1.0
        e2 = pickle.loads(pickle.dumps(env))
        assert np.array_equal(env.step(a)[0]["joints"], e2.step(b)[0]["joints"])


def test_out_of_range_actions_are_clipped():
    env = TrackEnv(**SMALL)
    env.reset(seed=1)
    clone = pickle.loads(pickle.dumps(env))
    big = np.linspace(-5, 5, env.max_dof)
    assert np.array_equal(env.step(big)[0]["joints"], clone.step(np.clip(big, -1, 1))[0]["joints"])


def test_friction_feedforward_switches_with_the_reference_velocity_at_every_physics_step():
    """The second half of the action adds f·sign(q̇_d(t)) at 1 kHz; a zero action is still the baseline."""
    asm = Assembly.paper_config("double_branch")
    env = TrackEnv(assembly=asm, split=None, base_controller=None, residual_scale=0.5, friction_feedforward=True)
    plain = TrackEnv(assembly=asm, split=None, base_controller=None, residual_scale=0.5)
    assert env.action_space.shape == (2 * env.max_dof,)
    f = np.linspace(-0.9, 0.9, env.max_dof)
    env.reset(seed=3)
    plain.reset(seed=3)
    for _ in range(20):
        env.step(np.concatenate([np.zeros(env.max_dof), f]))
        # ctrl holds the last physics step's command: f at the sign of that step's reference velocity
        expected = 0.5 * env.tau_max * f[: env.n_dof] * np.sign(env._qd_d)
        np.testing.assert_allclose(env.sim.data.ctrl[env.sim.ctrl_of], np.clip(expected, -env.tau_max, env.tau_max))
    env.reset(seed=3)
    for _ in range(5):
        a = env.step(np.zeros(2 * env.max_dof))[0]["joints"]
        np.testing.assert_array_equal(a, plain.step(np.zeros(plain.max_dof))[0]["joints"])


@pytest.mark.parametrize(
    ("action", "pattern"),
    [([np.nan, 0, 0], "finite"), ([np.inf, 0, 0], "finite"), ([0.0], r"expected shape \(3,\)"), ("go", "expected")],
)
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_bad_actions_raise(env_id, action, pattern):
    env = gym.make(env_id, n_modules=4, locked_terminal=True).unwrapped  # 3 joints
    env.reset(seed=0)
    with pytest.raises(ValueError, match=pattern):
        env.step(action)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"n_modules": (5, 3)}, "n_modules"),
        ({"n_modules": (0, 3)}, "n_modules"),
        ({"n_modules": (2, 6), "max_dof": 3}, "max_dof"),
        ({"base_controller": "lqr"}, "base_controller"),
        ({"control_hz": 33}, "control_hz"),
        ({"obs_mode": "image"}, "obs_mode"),
        ({"split": "validation"}, "split"),
        ({"residual_scale": -1.0}, "residual_scale"),
        ({"reconfigure_prob": 2.0}, "reconfigure_prob"),
        ({"coulomb_range": (0.5, 0.1)}, "coulomb_range"),
        ({"amplitude_range": (0.1, 2.0)}, "amplitude_range"),
        ({"render_mode": "rgb"}, "render_mode"),
        ({"assembly": "a.json"}, "assembly"),
        ({"tracking_weight": -1.0}, "tracking_weight"),
        ({"controller_gains": "best"}, "controller_gains"),
    ],
)
def test_inconsistent_kwargs_name_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=f"^{name}"):
        TrackEnv(**kwargs)


def test_reach_kwargs_and_success():
    with pytest.raises(ValueError, match="^target_range"):
        ReachEnv(target_range=3.0)
    env = ReachEnv(n_modules=3)
    policy = AnalyticBaseline(env)
    obs, _ = env.reset(seed=2)
    for _ in range(200):
        obs, _r, te, tr, info = env.step(policy.predict(obs)[0])
        if te or tr:
            break
    assert info["distance"] < 0.01 and info["success"]
    assert {"reward_distance", "reward_torque"} <= set(info)


def test_track_reward_terms_and_analytic_baseline_quality():
    env = TrackEnv(n_modules=(3, 5), split="test")
    obs, _ = env.reset(seed=0)
    policy = AnalyticBaseline(env)
    errs = []
    for _ in range(100):
        obs, r, _te, _tr, info = env.step(policy.predict(obs)[0])
        errs.append(info["rms_error"])
        assert r == pytest.approx(info["reward_tracking"] + info["reward_velocity"] + info["reward_torque"])
    assert np.sqrt(np.mean(np.square(errs))) < 0.01  # the adaptive base controller tracks to a few mrad


def test_controller_gains_choose_the_base_controllers_gain_set():
    from m2r_gym.control import controller_config

    tuned, paper = TrackEnv(n_modules=3), TrackEnv(n_modules=3, controller_gains="paper")
    custom = TrackEnv(n_modules=3, controller_gains=controller_config("paper"))
    assert tuned.controller.gains == controller_config("tuned").adaptive
    assert paper.controller.gains == custom.controller.gains == controller_config("paper").adaptive
    traces = []
    for env in (tuned, paper, custom):
        env.reset(seed=4)
        traces.append([env.step(np.zeros(env.action_space.shape))[4]["mse_error"] for _ in range(20)])
    assert traces[1] == traces[2] and traces[0] != traces[1]


def test_torque_step_statistic_is_the_change_of_the_motor_command():
    """At control_hz=1000 each env step is one physics step: ``mse_torque_step`` must equal the mean squared
    change of ``data.ctrl`` seen from outside (the first step of the episode has none)."""
    env = TrackEnv(n_modules=4, control_hz=1000)
    env.reset(seed=2)
    m, d = env.unwrapped.sim.model, env.unwrapped.sim.data
    previous, stats = None, []
    for _ in range(60):
        info = env.step(np.zeros(env.action_space.shape))[4]
        ctrl = d.ctrl.copy()
        if previous is not None:
            stats.append((info["mse_torque_step"], np.mean((ctrl - previous) ** 2)))
        else:
            assert info["mse_torque_step"] == 0.0
        previous = ctrl
    got, want = np.array(stats).T
    np.testing.assert_allclose(got, want * m.nu / env.unwrapped.n_dof, rtol=1e-10, atol=1e-18)
    assert want.max() > 0


def test_max_error_is_the_tracking_error_at_the_physics_steps():
    """At control_hz=1000 a step is one physics step: ``info["max_error"]`` is the largest |q_d − q| of the state
    before it against the reference it tracked (the observation's ``q_d`` after the step); not the observation's
    ``q_d − q`` against the state after the step, which carries q̇ · 1 ms."""
    env = TrackEnv(n_modules=4, control_hz=1000)
    obs, _ = env.reset(seed=2)
    n, lagged = env.n_dof, []
    for _ in range(300):
        q_before = env.sim.q.copy()
        obs, _, _, _, info = env.step(np.zeros(env.action_space.shape))
        error = obs["joints"][:n, 2] - q_before
        assert info["max_error"] == pytest.approx(np.abs(error).max(), rel=1e-4, abs=2e-7)  # a float32 observation
        lagged.append(np.abs(obs["joints"][:n, 4]).max())
    assert max(lagged) > 3 * info["max_error"]


def test_fixed_assembly_and_split():
    asm = Assembly.paper_config("c")
    env = TrackEnv(assembly=asm)
    for seed in range(3):
        assert env.reset(seed=seed)[1]["assembly"] == asm.to_json()
    from m2r_gym.dynamics.classes import split_of

    env = TrackEnv(n_modules=(3, 5), split="test")
    assert all(split_of(Assembly.from_json(env.reset(seed=s)[1]["assembly"])) == "test" for s in range(10))


def test_reconfiguration_events_keep_the_episode_running():
    env = TrackEnv(n_modules=(3, 4), reconfigure_prob=0.5, max_attached=2)
    obs, info = env.reset(seed=7)
    events, sizes = [], set()
    for _ in range(200):
        obs, r, te, tr, info = env.step(np.zeros(env.max_dof))
        assert not te and np.isfinite(r)
        if info["reconfigured"]:
            events.append(info["reconfigured"])
            sizes.add(Assembly.from_json(info["assembly"]).n_modules)
            asm = Assembly.from_json(info["assembly"])
            assert obs["morphology"][: asm.n_modules, -1].sum() == asm.n_modules
            assert env.controller.dyn is env.sim.dynamics  # the controller follows the new model
        if tr:
            break
    assert any(e.startswith("attached") for e in events) and any(e.startswith("detached") for e in events)
    assert len(sizes) >= 2
    assert info["rms_error"] < 0.05  # tracking survives the payload changes


def test_reconfiguration_events_follow_the_episode_seed_whatever_the_policy_does():
    """Every method evaluated on a seed meets the same event schedule (m2r compare --reconfigure-prob): other
    draws from the env's generator during the episode (as rejected attachments make) do not shift it."""

    def events(base_controller, actions, other_draws: bool) -> list:
        env = TrackEnv(n_modules=(3, 5), reconfigure_prob=0.2, base_controller=base_controller)
        env.reset(seed=11)
        rng, out = np.random.default_rng(0), []
        for k in range(60):
            out.append((k, env.step(actions(rng, env))[4]["reconfigured"]))
            if other_draws:
                env.np_random.random()
        return out

    zero = events("adaptive", lambda rng, env: np.zeros(env.max_dof), False)
    assert zero == events("adaptive", lambda rng, env: np.zeros(env.max_dof), True)
    assert zero == events("pd", lambda rng, env: rng.uniform(-1, 1, env.max_dof), False)
    assert sum(e is not None for _, e in zero) >= 5


def test_reconfiguration_keeps_the_hidden_masses_and_the_payload_in_place():
    """A rebuilt plant keeps each existing block's (randomly scaled) mass and the payload's module."""
    env = TrackEnv(n_modules=(3, 4), reconfigure_prob=1.0, max_attached=2, mass_spread=0.1, payload_range=(0.1, 0.1))
    env.reset(seed=3)

    def masses(model):
        return {model.body(i).name: model.body_mass[i] for i in range(1, model.nbody)}

    def payload_parent(model):
        return model.body(int(model.body_parentid[model.body("payload").id])).name

    first, holder, changes = masses(env.sim.model), payload_parent(env.sim.model), 0
    for _ in range(6):
        before = masses(env.sim.model)
        _, _, te, _, info = env.step(np.zeros(env.max_dof))
        assert not te
        after = masses(env.sim.model)
        if info["reconfigured"]:
            changes += 1
            assert after.keys() != before.keys()
        assert {k: after[k] for k in first if k in after} == {k: first[k] for k in first if k in after}
        assert payload_parent(env.sim.model) == holder
    assert changes >= 3 and len({v for k, v in first.items() if k != "payload"}) > 1  # masses really are scaled


def test_unstable_physics_ends_the_episode_and_reset_recovers():
    wild = ModuleParams(torque_limit=1e7)  # lets the residual inject absurd torques
    env = TrackEnv(n_modules=(2, 3), params=wild, base_controller=None)
    env.reset(seed=0)
    for _ in range(50):
        obs, _r, te, _tr, info = env.step(np.ones(env.max_dof))
        if te:
            break
    assert te and info["unstable"] and np.all(np.isfinite(obs["joints"]))
    obs, _ = env.reset()
    obs, _r, te, *_ = env.step(np.zeros(env.max_dof))
    assert np.all(np.isfinite(obs["joints"]))


def test_one_blow_up_criterion_for_the_envs_and_the_paper(monkeypatch):
    """Both stop where ``m2r_gym.sim.stability.blown_up`` says so: non-finite state, a coordinate above
    ``MAX_SPEED``, a joint far past its limit, a free base far from the floor."""
    import m2r_gym.experiments.paper as paper
    from m2r_gym.control import make_controller
    from m2r_gym.sim.stability import BASE_HEIGHT_RANGE, MAX_JOINT_EXCESS, MAX_SPEED, blown_up

    z, lim = np.zeros(3), np.pi / 2
    assert not blown_up(z, np.full(3, MAX_SPEED), z, 3, lim)
    assert blown_up(z, np.array([0.0, -1.01 * MAX_SPEED, 0.0]), z, 3, lim)
    assert blown_up(z, z, np.array([0.0, np.nan, 0.0]), 3, lim) and blown_up(z, np.array([np.nan, 0, 0]), z, 3, lim)
    assert blown_up(np.array([0.0, np.inf, 0.0]), z, z, 3, lim)
    assert not blown_up(np.array([0.0, lim + 0.9 * MAX_JOINT_EXCESS, 0.0]), z, z, 3, lim)
    assert blown_up(np.array([0.0, -lim - 1.1 * MAX_JOINT_EXCESS, 0.0]), z, z, 3, lim)
    free = np.array([0.0, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0, 0.2, -0.3])  # a free base, then 2 joints
    v, a = np.zeros(8), np.zeros(8)
    assert not blown_up(free, v, a, 2, lim)
    for height in (BASE_HEIGHT_RANGE[0] - 0.1, BASE_HEIGHT_RANGE[1] + 0.1):
        assert blown_up(np.concatenate([free[:2], [height], free[3:]]), v, a, 2, lim)
    assert not blown_up(np.array([0.0, 0.0, 50.0, 0.0, 0.0]), z[:2], z[:2], 2, lim)  # no free base: no height test
    calls = []
    monkeypatch.setattr(paper, "blown_up", lambda qpos, qvel, qacc, n, q_limit: calls.append(1) or len(calls) == 3)
    traj = paper.simulate(Assembly.paper_config("c"), make_controller("pd"), duration=1.0)
    assert traj.unstable and len(traj.t) == 3  # the experiments stop at the shared criterion's first "yes"


def test_env_timing_comes_from_the_model_and_the_controller_buffer_is_public():
    from m2r_gym.sim.model import TIMESTEP

    env = TrackEnv(n_modules=3, control_hz=50)
    env.reset(seed=0)
    assert env.unwrapped.sim.timestep == env.unwrapped.dt_physics == TIMESTEP
    assert env.unwrapped.dt == pytest.approx(20 * TIMESTEP)
    env.step(np.zeros(env.action_space.shape))
    assert env.controller.tau is env.controller.tau and np.abs(env.controller.tau).max() > 0


def test_render_returns_an_image_of_the_requested_size():
    env = TrackEnv(**SMALL, render_mode="rgb_array", width=96, height=64)
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (64, 96, 3) and img.dtype == np.uint8 and img.std() > 5
    env.step(np.zeros(env.max_dof))
    assert env.render().shape == (64, 96, 3)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_vector_envs(env_id):
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    fns = [lambda: make(env_id, obs_mode="flat") for _ in range(2)]
    for vec in (gym.vector.SyncVectorEnv(fns), gym.vector.AsyncVectorEnv(fns)):
        obs, _ = vec.reset(seed=0)
        for _ in range(3):
            obs, _r, _te, _tr, _ = vec.step(vec.action_space.sample())
        assert obs.shape[0] == 2 and np.all(np.isfinite(obs))
        vec.close()
    for cls in (DummyVecEnv, SubprocVecEnv):
        vec = cls(fns)
        vec.seed(0)
        obs = vec.reset()
        for _ in range(3):
            obs, _r, _done, _ = vec.step(np.zeros((2, *vec.action_space.shape), np.float32))
        assert obs.shape[0] == 2
        vec.close()


def test_log_tracking_reward_is_minus_log10_of_the_step_error_and_keeps_the_env_reward():
    from m2r_gym.envs.wrappers import LogTrackingReward

    env, raw = LogTrackingReward(TrackEnv(**SMALL)), TrackEnv(**SMALL)
    env.reset(seed=2)
    raw.reset(seed=2)
    for _ in range(5):
        a = np.full(raw.max_dof, 0.3)
        _, reward, *_, info = env.step(a)
        _, raw_reward, *_, raw_info = raw.step(a)
        assert info["reward_env"] == raw_reward and info["mse_error"] == raw_info["mse_error"]
        assert reward == pytest.approx(-np.log10(raw_info["mse_error"] + 1e-12))


@pytest.mark.parametrize("env_cls", [TrackEnv, ReachEnv, m2r_gym.envs.LocomotionEnv])
def test_every_option_is_in_an_arguments_table(env_cls):
    """Gymnasium v5's convention: each env documents its arguments in its class docstring (the shared ones
    in M2rEnv's)."""
    import dataclasses

    from m2r_gym.envs import M2rEnv

    documented = (env_cls.__doc__ or "") + (M2rEnv.__doc__ or "")
    missing = [f.name for f in dataclasses.fields(env_cls.Config) if f"``{f.name}``" not in documented]
    assert not missing, f"{env_cls.__name__}: options without a row in an Arguments table: {missing}"
