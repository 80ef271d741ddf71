"""The thread-stepped vector env against Gymnasium's SyncVectorEnv and SB3's DummyVecEnv: same trajectories,
same infos, same autoreset conventions."""

import gc
import threading
import time

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.env_util import make_vec_env

import m2r_gym  # noqa: F401
from m2r_gym.envs.vector import M2rVectorEnv, batch_infos
from m2r_gym.envs.wrappers import LogTrackingReward
from m2r_gym.learning.sb3 import SB3VecEnv

SHORT = {"n_modules": (2, 4), "split": None, "episode_seconds": 0.2}  # episodes end every 10 steps


def assert_same(a, b, where="") -> None:
    """Equal values, types and dtypes, recursively (dicts, object arrays of observations)."""
    if isinstance(b, dict):
        assert isinstance(a, dict) and a.keys() == b.keys(), f"{where}: keys {set(a) ^ set(b)}"
        for k in b:
            assert_same(a[k], b[k], f"{where}/{k}")
    elif isinstance(b, (tuple, list)):
        assert type(a) is type(b) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{where}[{i}]")
    elif isinstance(b, np.ndarray) and b.dtype == object:
        assert isinstance(a, np.ndarray) and a.dtype == object and a.shape == b.shape, where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{where}[{i}]")
    elif isinstance(b, np.ndarray):
        assert isinstance(a, np.ndarray) and a.dtype == b.dtype, f"{where}: {type(a)} vs {b.dtype}"
        np.testing.assert_array_equal(a, b, err_msg=where)
    else:
        assert type(a) is type(b) and a == b, f"{where}: {a!r} vs {b!r}"


def make_pair(env_id: str, mode: AutoresetMode, n: int = 3, threads: int = 2, **kwargs):
    ours = gym.make_vec(env_id, n, vectorization_mode="vector_entry_point", autoreset_mode=mode,
                        num_threads=threads, **kwargs)  # fmt: skip
    sync = gym.make_vec(env_id, n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, **kwargs)
    return ours, sync


@pytest.mark.parametrize("threads", [1, 2])  # 2: shares of 2 envs and 1 env, stepped in one compiled call each
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize(
    "env_id, kwargs",
    [
        ("m2r_gym/Track-v0", {"reconfigure_prob": 0.3}),  # model rebuilt inside steps, in the threads
        ("m2r_gym/Reach-v0", {}),
        ("m2r_gym/Locomotion-v0", {"residual_scale": 1.0}),  # large random actions: some episodes terminate
    ],
)
def test_same_trajectories_as_sync_vector_env(env_id, kwargs, mode, threads):
    ours, sync = make_pair(env_id, mode, threads=threads, **SHORT, **kwargs)
    assert isinstance(ours.unwrapped, M2rVectorEnv) and ours.metadata["autoreset_mode"] == mode
    assert ours.observation_space == sync.observation_space and ours.action_space == sync.action_space
    assert_same(ours.reset(seed=5), sync.reset(seed=5), "reset")
    rng = np.random.default_rng(0)
    ends = 0
    for t in range(25):
        action = rng.uniform(-1, 1, ours.action_space.shape).astype(np.float32)
        got, want = ours.step(action), sync.step(action)
        assert_same(got, want, f"step {t}")
        ends += int(np.sum(want[2] | want[3]))
    assert ends >= 3  # the autoreset path was taken
    ours.close()
    sync.close()


def _physics_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "m2r-physics" and t.is_alive()]


def _wait_until(condition, seconds: float = 60.0) -> bool:
    """Whether ``condition()`` holds within ``seconds``: a hang guard (the worker's WAIT_LIMIT_S), not a speed
    bound; it returns as soon as the condition holds, about 20 ms of idling on an idle machine."""
    deadline = time.monotonic() + seconds
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.01)
    return condition()


def test_physics_worker_wakes_from_its_idle_wait_and_stops_with_the_env():
    """A worker thread idle long enough to leave its compiled loop (it waits on an event, using no CPU) steps
    again on the next order, with the trajectories of SyncVectorEnv; ``close()`` stops it, and so does
    dropping the env without closing it (Gymnasium's ``VectorEnv.__del__`` closes it)."""
    before = len(_physics_threads())
    ours, sync = make_pair("m2r_gym/Track-v0", AutoresetMode.NEXT_STEP, **SHORT)
    worker = ours.unwrapped.workers[0]
    assert_same(ours.reset(seed=2), sync.reset(seed=2), "reset")
    action = np.zeros(ours.action_space.shape, np.float32)
    for t in range(3):
        assert_same(ours.step(action), sync.step(action), f"step {t}")
        assert _wait_until(lambda: worker.asleep), "the idle worker never left its compiled loop"
    assert len(_physics_threads()) == before + 1
    ours.close()
    sync.close()
    assert len(_physics_threads()) == before
    forgotten = gym.make_vec("m2r_gym/Track-v0", 3, vectorization_mode="vector_entry_point", num_threads=2, **SHORT)
    forgotten.reset(seed=0)
    forgotten.step(action)
    assert len(_physics_threads()) == before + 1
    del forgotten
    gc.collect()
    assert _wait_until(lambda: len(_physics_threads()) == before), "a dropped vector env left its worker running"


def test_wrapped_envs_step_whole_and_match_sync():
    """With env wrappers each env's step() runs (the wrapper's reward), not the compiled shares."""
    ours = gym.make_vec("m2r_gym/Track-v0", 3, vectorization_mode="vector_entry_point",
                        env_wrappers=[LogTrackingReward], **SHORT)  # fmt: skip
    sync = gym.vector.SyncVectorEnv([lambda: LogTrackingReward(gym.make("m2r_gym/Track-v0", **SHORT))] * 3)
    assert_same(ours.reset(seed=2), sync.reset(seed=2))
    rng = np.random.default_rng(1)
    for t in range(12):
        action = rng.uniform(-1, 1, ours.action_space.shape).astype(np.float32)
        assert_same(ours.step(action), sync.step(action), f"step {t}")


def test_non_finite_action_leaves_no_env_half_stepped():
    ours, sync = make_pair("m2r_gym/Track-v0", AutoresetMode.NEXT_STEP, **SHORT)
    assert_same(ours.reset(seed=4), sync.reset(seed=4))
    bad = np.zeros(ours.action_space.shape, np.float32)
    bad[2, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        ours.step(bad)
    zero = np.zeros_like(bad)
    assert_same(ours.step(zero), sync.step(zero))  # the failed step changed nothing


def test_an_error_in_the_calling_thread_leaves_no_worker_running():
    """If this thread's share fails after the worker was ordered, the error waits for the worker's step: no
    physics runs on after the error, on buffers the next step rewrites."""
    ours = gym.make_vec("m2r_gym/Track-v0", 4, vectorization_mode="vector_entry_point", num_threads=2,
                        n_modules=6, split=None)  # fmt: skip
    ours.reset(seed=0)
    envs = ours.unwrapped.envs  # shares: envs 0 and 2 in this thread, 1 and 3 in the worker

    def fail(action):
        raise RuntimeError("broken env")

    envs[0].begin_step = fail
    with pytest.raises(RuntimeError, match="broken env"):
        ours.step(np.zeros(ours.action_space.shape, np.float32))
    right_after = envs[3].sim.data.qpos.copy()
    time.sleep(0.05)
    np.testing.assert_array_equal(envs[3].sim.data.qpos, right_after)
    assert envs[3].sim.data.time > 0  # the worker's share did step
    ours.close()


def test_reset_mask_and_seed_list():
    ours, sync = make_pair("m2r_gym/Track-v0", AutoresetMode.DISABLED, **SHORT)
    assert_same(ours.reset(seed=[3, 1, 4]), sync.reset(seed=[3, 1, 4]))
    zero = np.zeros(ours.action_space.shape, np.float32)
    for _ in range(10):  # every episode ends at step 10
        got, want = ours.step(zero), sync.step(zero)
    assert_same(got, want)
    assert want[3].all()
    with pytest.raises(RuntimeError, match="autoreset disabled"):
        ours.step(zero)
    mask = np.array([True, False, True])
    assert_same(ours.reset(seed=9, options={"reset_mask": mask}), sync.reset(seed=9, options={"reset_mask": mask}))


def test_batch_infos_equals_gymnasium_add_info():
    sync = gym.make_vec("m2r_gym/Track-v0", 4, vectorization_mode="sync", **SHORT)
    infos = [{"a": 1, "b": np.ones(2, np.float32), "c": "x", "d": {"e": True}, "final_obs": {"o": np.zeros(1)}},
             None, {"a": 2.5, "c": None}, {"d": {"e": False, "f": 1.0}}]  # fmt: skip
    want: dict = {}
    for i, info in enumerate(infos):
        if info is not None:
            want = sync._add_info(want, info, i)
    assert_same(batch_infos(infos, 4), want)


def test_sb3_adapter_equals_dummy_vec_env():
    kwargs = {**SHORT, "reconfigure_prob": 0.2}
    wrap = LogTrackingReward  # the training configs' env wrapper
    ours = SB3VecEnv.make("m2r_gym/Track-v0", n_envs=3, seed=7, env_kwargs=kwargs, wrapper_class=wrap)
    dummy = make_vec_env("m2r_gym/Track-v0", n_envs=3, seed=7, env_kwargs=kwargs, wrapper_class=wrap)  # + Monitor
    assert ours.env_is_wrapped(wrap) == [True] * 3 and ours.get_attr("max_dof") == dummy.get_attr("max_dof")
    strip = ("episode",)  # Monitor's episode statistics carry wall-clock time

    def same_infos(got, want, where):
        assert_same(*([{k: v for k, v in info.items() if k not in strip} for info in x] for x in (got, want)), where)
        for a, b in zip(got, want, strict=True):  # the return Monitor logs: the env's own, under the wrapper's
            ea, eb = a.get("episode", {}), b.get("episode", {})
            assert (ea.get("r"), ea.get("l")) == (eb.get("r"), eb.get("l")), where

    assert_same(ours.reset(), dummy.reset())
    assert_same(ours.reset_infos, dummy.reset_infos)
    rng = np.random.default_rng(1)
    episodes = 0
    for t in range(22):
        action = rng.uniform(-1, 1, (3, *ours.action_space.shape)).astype(np.float32)
        got, want = ours.step(action), dummy.step(action)
        assert_same(got[:3], want[:3], f"step {t}")
        same_infos(got[3], want[3], f"infos {t}")
        assert_same(ours.reset_infos, dummy.reset_infos, f"reset infos {t}")
        episodes += sum("episode" in info for info in want[3])
    assert episodes >= 3


def test_bad_arguments_are_clear_errors():
    with pytest.raises(ValueError, match="num_envs"):
        gym.make_vec("m2r_gym/Track-v0", 0, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="autoreset_mode"):
        gym.make_vec("m2r_gym/Track-v0", 2, vectorization_mode="vector_entry_point", autoreset_mode="later")
    with pytest.raises(ValueError, match="num_threads"):
        gym.make_vec("m2r_gym/Track-v0", 2, vectorization_mode="vector_entry_point", num_threads=0)
    venv = gym.make_vec("m2r_gym/Track-v0", 2, vectorization_mode="vector_entry_point", **SHORT)
    with pytest.raises(gym.error.ResetNeeded):
        venv.step(np.zeros(venv.action_space.shape))
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="actions: expected shape"):
        venv.step(np.zeros(3))
    with pytest.raises(ValueError, match="seed"):
        venv.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="SameStep"):
        SB3VecEnv(venv.unwrapped)


def test_bench_physics_replay_steps_through_the_envs_own_states():
    """``m2r bench vec``'s physics limit replays the env's own steps: afterwards the plant and the controller
    are where the same number of ``env.step`` calls leave them (so the limit times the same work)."""
    from m2r_gym.tools.bench.vec import replay_physics

    kwargs = {"n_modules": 4, "split": None, "disturbance_range": (0.1, 0.2)}
    stepped, replayed = gym.make("m2r_gym/Track-v0", **kwargs), gym.make("m2r_gym/Track-v0", **kwargs)
    stepped.reset(seed=3)
    replayed.reset(seed=3)
    start = stepped.unwrapped.sim.data.qpos.copy()
    zero = np.zeros(stepped.action_space.shape, np.float32)
    for _ in range(15):
        stepped.step(zero)
    assert replay_physics(replayed, 15) > 0
    a, b = stepped.unwrapped, replayed.unwrapped
    np.testing.assert_array_equal(b.sim.data.qpos, a.sim.data.qpos)
    np.testing.assert_array_equal(b.sim.data.qvel, a.sim.data.qvel)
    np.testing.assert_array_equal(b.controller.theta, a.controller.theta)
    assert b.t == a.t and not np.array_equal(a.sim.data.qpos, start)  # the plant moved
