"""Property tests over the public surface, physics faults, and determinism across processes."""

import hashlib
import json
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from m2r_gym import Assembly, AssemblyError, ConfigError, ModuleParams
from m2r_gym.control import ControllerConfig
from m2r_gym.dynamics import generate
from m2r_gym.envs import TrackEnv

FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
ints = st.integers(min_value=-3, max_value=14)


@FAST
@given(
    n=st.integers(-2, 12),
    edges=st.lists(st.tuples(ints, ints, ints), max_size=12),
    base=ints,
    locked=st.lists(ints, max_size=4),
)
def test_random_edge_lists_give_an_assembly_or_an_assembly_error(n, edges, base, locked):
    try:
        asm = Assembly(n, edges, base, locked)
    except AssemblyError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    assert asm.n_modules == n and len(asm.edges) == n - 1
    assert Assembly.from_json(asm.to_json()) == asm


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 20) | st.floats(allow_nan=True) | st.text(max_size=5),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=4),
    max_leaves=12,
)
assembly_docs = st.fixed_dictionaries(
    {"n_modules": st.integers(1, 5) | json_values},
    optional={"base": ints | json_values, "edges": st.lists(st.lists(ints, max_size=4), max_size=5) | json_values,
              "locked": st.lists(ints, max_size=3) | json_values, "extra": json_values},
)  # fmt: skip


@FAST
@given(doc=assembly_docs, cut=st.integers(0, 200), fmt=st.sampled_from(["json", "yaml"]))
def test_random_documents_parse_or_give_a_clear_error(doc, cut, fmt):
    text = json.dumps(doc) if fmt == "json" else yaml.safe_dump(doc)
    for t in (text, text[:cut]):  # whole and truncated
        try:
            asm = Assembly.from_json(t) if fmt == "json" else Assembly.from_yaml(t)
        except AssemblyError as exc:
            msg = str(exc)
            assert msg and "\n" not in msg
            if "extra" in doc and t == text:
                assert "extra" in msg or "n_modules" in msg or ":" in msg
            continue
        assert isinstance(asm, Assembly)


@FAST
@given(doc=st.dictionaries(st.sampled_from(["d", "torque_limit", "ua", "damping", "colour"]), json_values, max_size=3))
def test_module_and_controller_configs_parse_or_name_the_field(doc):
    for loader in (ModuleParams.from_dict, ControllerConfig.from_dict):
        try:
            loader(doc)
        except ConfigError as exc:
            assert str(exc) and "\n" not in str(exc)


def test_yaml_never_executes_code(tmp_path):
    path = tmp_path / "controller.yaml"
    path.write_text("adaptive: !!python/object/apply:os.system ['touch pwned']\n")
    with pytest.raises(ConfigError, match="malformed YAML"):
        ControllerConfig.from_yaml(path)
    assert not (tmp_path / "pwned").exists()


env_kwargs = st.fixed_dictionaries(
    {},
    optional={
        "n_modules": st.tuples(st.integers(-1, 9), st.integers(-1, 9)),
        "max_dof": st.integers(-1, 10),
        "base_controller": st.sampled_from(["adaptive", "pd", "computed_torque", None, "mpc"]),
        "residual_scale": st.floats(-1, 2),
        "control_hz": st.sampled_from([0, 7, 25, 50, 100, 333]),
        "obs_mode": st.sampled_from(["dict", "flat", "pixels"]),
        "split": st.sampled_from(["train", "test", None, "val"]),
        "reconfigure_prob": st.floats(-0.5, 1.5),
        "coulomb_range": st.tuples(st.floats(-1, 1), st.floats(-1, 1)),
        "amplitude_range": st.tuples(st.floats(0, 2), st.floats(0, 2)),
        "episode_seconds": st.floats(-1, 5),
    },
)


@settings(max_examples=60, deadline=None)
@given(kwargs=env_kwargs)
def test_random_env_kwargs_give_an_env_or_a_value_error_naming_the_argument(kwargs):
    try:
        env = TrackEnv(**kwargs)
    except ValueError as exc:
        named = str(exc).split(":")[0]
        assert any(k in named for k in kwargs) or named in {"width, height"}, str(exc)
        return
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)


ENV = TrackEnv(n_modules=(2, 4))
ENV.reset(seed=0)
actions = st.one_of(
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=5),
    st.lists(st.floats(-1e300, 1e300), min_size=3, max_size=3),
    st.just(np.ones(3, dtype=np.int64)),
    st.just(np.ones(3, dtype=np.float16)),
    st.just("abc"),
    st.just(None),
    st.just(np.ones((3, 1))),
)


@settings(max_examples=100, deadline=None)
@given(action=actions)
def test_random_actions_step_or_raise_value_error(action):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            obs, r, te, tr, _info = ENV.step(action)
        except ValueError:
            return
        finally:
            assert len(caught) <= 1  # never a flood of MuJoCo or numpy warnings
    assert np.all(np.isfinite(obs["joints"])) and np.isfinite(r)
    if te or tr:
        ENV.reset()


DYN = generate(Assembly.paper_config("double_branch"))
DYN_FREE = generate(Assembly.paper_config("c"), base="free")


@FAST
@given(
    q=st.lists(st.floats(-50, 50), min_size=6, max_size=6), qd=st.lists(st.floats(-1e3, 1e3), min_size=6, max_size=6)
)
def test_random_states_give_finite_dynamics(q, qd):
    q, qd = np.array(q), np.array(qd)
    M, C, G = DYN.terms(q, qd)
    assert np.all(np.isfinite(M)) and np.all(np.isfinite(C)) and np.all(np.isfinite(G))
    assert np.all(np.linalg.eigvalsh(M) > 0)
    assert np.all(np.isfinite(DYN.inverse_dynamics(q, qd, qd)))
    qf = np.concatenate([q[:3], [1.0, 0.2, -0.3, 0.1], q[3:6]])
    assert np.all(np.isfinite(DYN_FREE.terms(qf, np.concatenate([qd, qd[:3]]))[0]))


def test_huge_timestep_blows_up_cleanly_and_reset_recovers():
    env = TrackEnv(n_modules=(3, 4))
    env.reset(seed=1)
    env.sim.model.opt.timestep = 5.0  # absurd: the simulation must diverge
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(20):
            obs, r, te, _tr, info = env.step(np.ones(env.max_dof))
            if te:
                break
    assert te and info["unstable"] and np.all(np.isfinite(obs["joints"])) and r == -10.0
    obs, _ = env.reset()
    assert env.sim.model.opt.timestep == 0.001 and not env.step(np.zeros(env.max_dof))[4]["unstable"]


def test_vector_env_keeps_running_through_a_blow_up():
    wild = ModuleParams(torque_limit=1e7)
    fns = [lambda: TrackEnv(n_modules=(2, 3), params=wild, base_controller=None, obs_mode="flat") for _ in range(2)]
    vec = gym.vector.SyncVectorEnv(fns)
    vec.reset(seed=0)
    ended = 0
    for _ in range(60):
        obs, _r, te, _tr, _info = vec.step(np.ones((2, *vec.single_action_space.shape)))
        ended += int(te.sum())
        assert np.all(np.isfinite(obs))
    assert ended >= 2
    vec.close()


def _episode_digest(seed: int) -> str:
    env = TrackEnv(n_modules=(2, 6), reconfigure_prob=0.05, obs_mode="flat")
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    h = hashlib.sha256(obs.tobytes())
    for _ in range(150):
        obs, r, te, tr, _ = env.step(rng.uniform(-1, 1, env.max_dof))
        h.update(obs.tobytes())
        h.update(np.float64(r).tobytes())
        if te or tr:
            h.update(env.reset()[0].tobytes())
    return h.hexdigest()


def test_bit_identical_across_two_runs_of_the_program():
    here = str(Path(__file__).parent)
    code = f"import sys; sys.path.insert(0, {here!r}); import test_reliability as t; print(t._episode_digest(11))"
    outs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           timeout=300).stdout.strip() for _ in range(2)}  # fmt: skip
    assert outs == {_episode_digest(11)}


def test_bit_identical_across_subproc_vec_env_workers():
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    fns = [lambda: TrackEnv(n_modules=(2, 5), obs_mode="flat") for _ in range(2)]
    traj = []
    for cls in (DummyVecEnv, SubprocVecEnv):
        vec = cls(fns)
        vec.seed(7)
        obs = [vec.reset()]
        rng = np.random.default_rng(0)
        for _ in range(60):
            o, r, _done, _ = vec.step(rng.uniform(-1, 1, (2, *vec.action_space.shape)).astype(np.float32))
            obs += [o, r]
        vec.close()
        traj.append(np.concatenate([np.ravel(x).astype(np.float32) for x in obs]))  # SB3 stores rewards as float32
    assert np.array_equal(traj[0], traj[1])
