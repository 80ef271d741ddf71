"""Training and evaluation: a tiny run saves a loadable agent; the comparison is well-formed and deterministic."""

import csv
import json
import pickle
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


def _train(out: Path, mode: str, *extra: str) -> Path:
    """A 256-step run, its checkpoints scored on a small validation set of its env's protocol (1 assembly of each
    size, 1 episode)."""
    from m2r_gym.evaluation.protocol import PROTOCOLS

    env = extra[extra.index("--env") + 1] if "--env" in extra else "m2r_gym/Track-v0"
    doc = yaml.safe_load(Path(PROTOCOLS[env]).read_text())
    doc["sets"]["validation"].update(assemblies_per_count=1, episodes=1)
    protocol = out.parent / f"{out.name}_protocol.yaml"
    protocol.write_text(yaml.safe_dump(doc))
    cmd = [sys.executable, str(ROOT / "baselines" / "train.py"), "--steps", "256", "--val-freq", "10000",
           "--protocol", str(protocol), "--mode", mode, "--no-progress", "--out", str(out), *extra]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=600)
    return out


@pytest.fixture(scope="module")
def agents(tmp_path_factory):
    root = tmp_path_factory.mktemp("agents")
    return {"residual_rl": _train(root / "residual", "residual"), "pure_rl": _train(root / "pure", "pure")}


def small_protocol(**changes):
    """Protocol v2's settings on a tiny test set (1 assembly of 2 and of 6 modules, 1 s episodes)."""
    import dataclasses

    from m2r_gym.evaluation.protocol import EpisodeSet, default_protocol

    p = default_protocol()
    sets = {**p.sets, "test": EpisodeSet("test", "test", 5099, 1, 1)}
    kw = {"module_counts": (2, 6), "episode_seconds": 1.0, "sets": sets, "bootstrap": {**p.bootstrap, "reps": 200}}
    return dataclasses.replace(p, **{**kw, **changes})


def test_tiny_training_run_saves_a_loadable_agent(agents):
    from m2r_gym.learning.agent import Agent

    for method, path in agents.items():
        for name in ("model.zip", "vecnormalize.pkl", "run.json"):
            assert (path / name).stat().st_size > 0
        run = json.loads((path / "run.json").read_text())
        assert run["seed"] == 0 and run["algo"] == "ppo" and run["steps"] == 256 and len(run["git_commit"]) >= 7
        assert {"stable_baselines3", "torch", "m2r_gym"} <= set(run["versions"])
        assert run["versions"]["mujoco"] == mujoco.__version__ and run["cpu"]["model"]  # the machine it ran on
        assert run["mode"] == ("residual" if method == "residual_rl" else "pure")
        agent = Agent.load(path)
        from m2r_gym.envs import TrackEnv

        obs, _ = TrackEnv(n_modules=(2, 6)).reset(seed=0)
        action = agent.predict(obs)
        assert action.shape == (5,) and np.all(np.abs(action) <= 1)
        assert (path / "logs" / "progress.csv").exists()


def test_thread_vector_env_trains_the_same_agent_as_dummy_vec_env(agents, tmp_path):
    import torch
    from stable_baselines3 import PPO

    dummy = _train(tmp_path / "dummy", "residual", "--vec-env", "dummy")  # the agents fixture: --vec-env threads
    assert json.loads((agents["residual_rl"] / "run.json").read_text())["vec_env"] == "threads"
    ours, theirs = (
        PPO.load(run / "model.zip", device="cpu").policy.state_dict() for run in (agents["residual_rl"], dummy)
    )
    assert ours.keys() == theirs.keys()
    assert all(torch.equal(ours[k], theirs[k]) for k in ours)
    assert any(not torch.equal(ours[k], torch.zeros_like(ours[k])) for k in ours if "action_net" in k)  # it trained


def test_validation_keeps_a_checkpoint_scored_on_train_split_assemblies_only(agents):
    from m2r_gym.dynamics.classes import split_of
    from m2r_gym.evaluation.protocol import Protocol
    from m2r_gym.evaluation.tasks import TRACK, run_episode
    from m2r_gym.learning.agent import Agent

    path = agents["residual_rl"]
    run = json.loads((path / "best" / "run.json").read_text())
    best = run["validation"]
    p = Protocol.from_yaml(path.parent / "residual_protocol.yaml")  # _train's --protocol
    # scored from the first step (the zero residual) on, on that protocol's validation set
    assert best["split"] == "train" and best["set"] == "validation" and best["assemblies"] == 5
    assert best["history"][0][0] == run["config"]["n_envs"]
    assert all(split_of(a) == "train" for a in p.assemblies("validation"))
    assert not {a.canonical_hash() for a in p.assemblies("validation")} & {a.canonical_hash() for a in
                                                                            p.assemblies("test")}  # fmt: skip
    # the stored score is what m2r compare's episode runner gives the saved checkpoint on those episodes
    agent = Agent.load(path / "best")
    options = {"base_controller": "adaptive", "controller_gains": "tuned"}
    errors = [run_episode(TRACK, a, p.episode_seed("validation", i, 0), p.episode_seconds, p.n_modules, options,
                          agent).rms_error for i, a in enumerate(p.assemblies("validation"))]  # fmt: skip
    assert np.mean(errors) == pytest.approx(best["best_rms_error"], rel=1e-12)


def test_residual_agents_start_from_a_zero_residual():
    sys.path.insert(0, str(ROOT / "baselines"))
    import train
    from sb3_contrib import TQC, CrossQ
    from stable_baselines3 import PPO, SAC

    from m2r_gym.envs import TrackEnv

    for algo in (PPO, SAC, TQC, CrossQ):
        flat = algo is CrossQ  # CrossQ's policy reads flat observations only
        env = TrackEnv(n_modules=(2, 4), obs_mode="flat" if flat else "dict")
        obs, _ = env.reset(seed=0)
        model = algo("MlpPolicy" if flat else "MultiInputPolicy", env, seed=0)
        assert np.abs(model.predict(obs, deterministic=True)[0]).max() > 0
        train.zero_residual(model)
        assert np.all(model.predict(obs, deterministic=True)[0] == 0)


@pytest.mark.parametrize(("algo", "extra"), [("tqc", ()), ("crossq", ("obs_mode:flat",))])
def test_off_policy_gait_agents_train_and_are_evaluated_in_their_action_space(tmp_path, algo, extra):
    """TQC and CrossQ (sb3-contrib) on Locomotion-v0's gait modulation: a tiny run loads as an agent whose
    episodes run in the action space (and observation mode) it trained with, starting from the gait itself."""
    from m2r_gym.evaluation.protocol import default_protocol
    from m2r_gym.evaluation.tasks import LOCOMOTION, run_method
    from m2r_gym.learning.agent import Agent

    out = _train(tmp_path / algo, "residual", "--algo", algo, "--env", "m2r_gym/Locomotion-v0", "--steps", "120",
                 "--hyperparams", "learning_starts:100", "--env-kwargs", "residual:gait", *extra)  # fmt: skip
    agent = Agent.load(out)
    assert agent.run["algo"] == algo and agent.run["env_kwargs"]["residual"] == "gait"
    # small enough to send to Ray workers: the saved weights, without the run's empty replay buffer of
    # 200 000 observations (hundreds of MB)
    assert agent.model.buffer_size == 1
    assert len(pickle.dumps(agent)) < 2 * (out / "model.zip").stat().st_size + 1e6
    p = default_protocol("m2r_gym/Locomotion-v0")
    asm = p.assemblies("validation")[0]
    [[ep]] = run_method(LOCOMOTION, "residual_rl", [asm], [[5]], 0.2, p.n_modules, agent=agent)
    assert np.isfinite(ep.distance) and not ep.unstable


def test_gait_rl_starts_from_the_gait_students_gait(tmp_path):
    """``gait_rl``: an agent trained on ``residual="gait"`` over a gait student, with its zero-residual start kept
    (learning rate 0), runs exactly the student's gait: its episodes in ``m2r compare`` are cpg_distilled's."""
    import dataclasses

    import torch

    from m2r_gym.evaluation.protocol import default_protocol
    from m2r_gym.evaluation.tasks import LOCOMOTION
    from m2r_gym.experiments.compare import compare
    from m2r_gym.learning.gait_student import GaitStudent

    torch.manual_seed(1)
    GaitStudent().save(tmp_path / "student")  # untrained: any gait of the student's will do
    out = _train(tmp_path / "gait_rl", "residual", "--env", "m2r_gym/Locomotion-v0", "--steps", "16", "--val-freq", "0",
                 "--hyperparams", "n_steps:8", "batch_size:8", "n_epochs:1", "learning_rate:0.0",
                 "--env-kwargs", "residual:gait", f"gait_student:{tmp_path / 'student'}")  # fmt: skip
    p = default_protocol("m2r_gym/Locomotion-v0")
    tiny = dataclasses.replace(
        p, module_counts=(3, 5), episode_seconds=1.0,
        sets={**p.sets, "test": dataclasses.replace(p.sets["test"], assemblies_per_count=1, episodes=1)},
    )  # fmt: skip
    agents = {"cpg_distilled": tmp_path / "student", "gait_rl": out}
    compare(tmp_path / "cmp", LOCOMOTION, agents, ("cpg", "cpg_distilled", "gait_rl"), tiny, progress=False)
    speeds = json.loads((tmp_path / "cmp" / "episodes.json").read_text())["forward_speed"]
    assert speeds["gait_rl"] == speeds["cpg_distilled"] != speeds["cpg"]


def test_compare_writes_well_formed_results_and_gains_and_is_deterministic(agents, tmp_path):
    from m2r_gym.evaluation.report import COLUMNS, GAIN_COLUMNS
    from m2r_gym.evaluation.tasks import TASKS, TRACK
    from m2r_gym.experiments.compare import compare, outputs

    kw = {"agents": agents, "protocol": small_protocol(), "progress": False}
    compare(tmp_path / "a", **kw)
    compare(tmp_path / "b", **kw)
    for name in ("results.csv", "gains.csv", "results.md"):
        assert (tmp_path / "a" / name).read_text() == (tmp_path / "b" / name).read_text()
    rows = list(csv.DictReader((tmp_path / "a" / "results.csv").read_text().splitlines()))
    assert tuple(rows[0]) == COLUMNS and [r["method"] for r in rows] == list(TASKS[TRACK].default_methods)
    for r in rows:
        assert int(r["n_episodes"]) == 2 and 0 <= float(r["success_rate"]) <= 1 and float(r["rms_error_mean"]) > 0
        assert float(r["ci_low"]) <= float(r["rms_error_mean"]) <= float(r["ci_high"])
    gains = list(csv.DictReader((tmp_path / "a" / "gains.csv").read_text().splitlines()))
    assert tuple(gains[0]) == GAIN_COLUMNS
    assert {("residual_rl", "adaptive"), ("pure_rl", "adaptive"), ("adaptive", "pd")} <= {
        (g["method"], g["reference"]) for g in gains}  # fmt: skip
    # the gain is 1 − err/err_ref of the means in results.csv
    mean = {r["method"]: float(r["rms_error_mean"]) for r in rows}
    g = next(g for g in gains if (g["method"], g["reference"]) == ("residual_rl", "adaptive"))
    assert float(g["gain_mean"]) == pytest.approx(1 - mean["residual_rl"] / mean["adaptive"], rel=1e-9)
    assert all((tmp_path / "a" / name).exists() for name in outputs(TRACK))


def test_compare_cli_loads_only_what_it_is_told(agents, tmp_path, capsys, candidates_ship):
    from m2r_gym.cli import main

    out = tmp_path / "cli"
    p = small_protocol()
    doc = yaml.safe_load((ROOT / "configs" / "protocol.yaml").read_text())
    doc.update(module_counts=list(p.module_counts), episode_seconds=0.5)
    doc["sets"]["test"]["assemblies_per_count"] = doc["sets"]["test"]["episodes"] = 1
    (tmp_path / "protocol.yaml").write_text(yaml.safe_dump(doc))
    args = ["compare", "--out", str(out), "--protocol", str(tmp_path / "protocol.yaml"), "--methods", "pd",
            "residual_rl", "pure_rl", "--agent", str(agents["residual_rl"]),
            "--pure-agent", str(agents["pure_rl"])]  # fmt: skip
    assert main(args) == 0
    meta = json.loads((out / "episodes.json").read_text())
    assert meta["agents"] == {"pure_rl": str(agents["pure_rl"]), "residual_rl": str(agents["residual_rl"])}
    assert main(["compare", "--out", str(out), "--agent", str(tmp_path / "nothing")]) == 2
    assert "nothing is not a folder" in capsys.readouterr().err
    # on the paper's hardware, residual_rl is by default the agent trained on it (over its gains), and it says so
    args = ["compare", "--out", str(out), "--protocol", str(tmp_path / "protocol.yaml"), "--realism", "paper",
            "--methods", "adaptive_realism", "residual_rl"]  # fmt: skip
    assert main(args) == 0
    meta = json.loads((out / "episodes.json").read_text())
    assert meta["agents"] == {"residual_rl": "m2r_gym/agents/track_residual_realism_tuned_ppo"}
    run = json.loads((ROOT / meta["agents"]["residual_rl"] / "run.json").read_text())
    assert run["env_kwargs"]["realism"] == "paper" and run["env_kwargs"]["controller_gains"] == "tuned_realism"
    assert "the shipped agent trained on the 'paper' hardware" in capsys.readouterr().out
    # with events, the agent trained with them: joints that join do not exceed its slots
    args = ["compare", "--out", str(out), "--protocol", str(tmp_path / "protocol.yaml"), "--reconfigure-prob",
            "0.05", "--reconfigure-kinds", "payload", "actuated", "--methods", "adaptive", "residual_rl"]  # fmt: skip
    assert main(args) == 0
    assert json.loads((out / "episodes.json").read_text())["agents"] == {
        "residual_rl": "m2r_gym/agents/track_events_gains_ppo"}  # fmt: skip
    assert "the shipped agent trained with payload and actuated events" in capsys.readouterr().out


def test_frame_stacked_agent_sees_what_vec_frame_stack_gave_it_in_training(tmp_path):
    """``--hyperparams frame_stack:2`` trains on VecFrameStack'ed observations; ``Agent`` stacks them the same way."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack, VecNormalize

    from m2r_gym.envs import TrackEnv
    from m2r_gym.learning.agent import Agent

    path = tmp_path / "stacked"
    cmd = [sys.executable, str(ROOT / "baselines" / "train.py"), "--steps", "256", "--val-freq", "0",
           "--hyperparams", "frame_stack:2", "learning_rate:lin_1e-3",
           "policy_kwargs:dict(net_arch=[32, 32])", "--no-progress", "--out", str(path)]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=600)
    run = json.loads((path / "run.json").read_text())
    assert run["config"]["frame_stack"] == 2 and run["config"]["learning_rate"] == "lin_1e-3"
    assert run["config"]["policy_kwargs"] == {"net_arch": [32, 32]}
    agent = Agent.load(path)
    venv = VecNormalize.load(str(path / "vecnormalize.pkl"), DummyVecEnv([lambda: TrackEnv(n_modules=(2, 6))]))
    venv.training = False
    venv = VecFrameStack(venv, 2)
    venv.seed(3)
    ref_obs = venv.reset()
    env = TrackEnv(n_modules=(2, 6))
    obs, _ = env.reset(seed=3)
    agent.reset()
    for _ in range(5):
        expected = agent.model.predict(ref_obs, deterministic=True)[0][0]
        action = agent.predict(obs)
        np.testing.assert_array_equal(action, expected)
        ref_obs, *_ = venv.step(expected[None])
        obs, *_ = env.step(action)
    assert np.abs(expected).max() > 0  # a trained (not zero) residual, so the comparison can fail


def test_recurrent_agent_carries_its_lstm_state_and_resets_it_per_episode(tmp_path):
    from m2r_gym.envs import TrackEnv
    from m2r_gym.learning.agent import Agent

    # pure mode: its actions are not zeroed at the start, so they depend on the LSTM state
    path = _train(tmp_path / "lstm", "pure", "--algo", "recurrentppo", "--hyperparams",
                  "policy_kwargs:dict(net_arch=[16], lstm_hidden_size=8)")  # fmt: skip
    agent = Agent.load(path)
    env = TrackEnv(n_modules=(2, 6))
    episodes = []
    for _ in range(2):
        obs, _ = env.reset(seed=5)
        agent.reset()
        actions = []
        for _ in range(6):
            actions.append(agent.predict(obs))
            obs, *_ = env.step(actions[-1])
        episodes.append(np.array(actions))
    np.testing.assert_array_equal(episodes[0], episodes[1])  # reset() clears the LSTM state
    # the same steps with the policy's state passed by hand, as SB3 documents it
    obs, _ = env.reset(seed=5)
    state, start = None, np.array([True])
    for expected in episodes[0]:
        obs_n = agent.norm.normalize_obs(obs)
        action, state = agent.model.predict(obs_n, state=state, episode_start=start, deterministic=True)
        start = np.array([False])
        np.testing.assert_array_equal(action, expected)
        obs, *_ = env.step(action)


def test_error_budget_switches_effects_off_and_feeds_the_hidden_friction_forward():
    """The budget's two tools: without the randomised effects the error falls; the oracle residual is the
    plant's own friction along the reference velocity, in action units."""
    sys.path.insert(0, str(ROOT / "baselines"))
    import dataclasses

    import error_budget

    from m2r_gym.envs import TrackEnv
    from m2r_gym.evaluation.protocol import EpisodeSet

    class Bar:
        def update(self):
            pass

    p = small_protocol(episode_seconds=10.0)
    p = dataclasses.replace(p, sets={**p.sets, "validation": EpisodeSet("validation", "train", 7, 1, 1)})
    kw = {"protocol": p, "bar": Bar()}
    alone = error_budget.mean_rms(error_budget.zero, {}, **kw)
    clean = error_budget.mean_rms(error_budget.zero, error_budget.SETTINGS["without any of them"], **kw)
    assert clean < alone
    env = TrackEnv(assembly=p.assemblies("validation")[-1], split=None, coulomb_range=(0.2, 0.2),
                   viscous_range=(0.1, 0.1))  # fmt: skip
    obs, _ = env.reset(seed=1)
    obs, *_ = env.step(np.zeros(env.action_space.shape))
    n, qd_d = env.n_dof, obs["joints"][: env.n_dof, 3]
    friction = env.sim.model.dof_frictionloss[:n] * np.sign(qd_d) + env.sim.model.dof_damping[:n] * qd_d
    assert np.all(env.sim.model.dof_frictionloss[:n] == pytest.approx(0.2))
    np.testing.assert_allclose(error_budget.oracle_friction(0.5)(env, obs)[:n], 0.5 * friction / (0.1 * 10.0),
                               rtol=1e-6)  # fmt: skip


def test_the_lead_probe_leads_the_controller_and_measures_against_the_reference_now():
    """On the ideal plant the tuned controller tracks what it is given: with a 20 ms lead the joints run
    ``lead · q̇_d`` ahead of the reference now, which the probe's error sees and the env's own does not."""
    sys.path.insert(0, str(ROOT / "baselines"))
    import error_budget

    from m2r_gym.evaluation.protocol import default_protocol

    asm = default_protocol().assemblies("validation")[0]
    lead = 0.02
    env = error_budget.lead_env(1e3 * lead)(assembly=asm, split=None, coulomb_range=(0.0, 0.0),
                                            viscous_range=(0.0, 0.0), disturbance_range=(0.0, 0.0))  # fmt: skip
    env.reset(seed=3)
    for _ in range(50):
        obs, _, _, _, info = env.step(np.zeros(env.action_space.shape))
    n = env.n_dof
    expected = np.mean((lead * obs["joints"][:n, 3]) ** 2)  # q_d(t) − q_d(t + lead) ≈ −lead · q̇_d
    assert info["mse_error"] < 1e-3 * expected
    assert error_budget.sampled_error(env, info) == pytest.approx(expected, rel=0.1)


def test_an_agent_is_evaluated_in_the_action_space_it_trained_with():
    """``--env-kwargs residual_scale:0.01`` changes what an action means: evaluation must use it too."""
    from m2r_gym.evaluation.protocol import default_protocol
    from m2r_gym.evaluation.tasks import TRACK, run_episode
    from m2r_gym.learning.agent import Agent

    class Ones(Agent):  # a stand-in agent: always the largest residual; the run's options read by Agent
        any_size = True  # evaluated in the spaces of the protocol's sizes (5 joint slots)

        def __init__(self, env_kwargs):
            self.run = {"mode": "residual", "env_kwargs": env_kwargs}

        def reset(self):
            pass

        def predict(self, obs):
            return np.ones(5, np.float32)

    asm = default_protocol().assemblies("validation")[-1]
    small, large = Ones({"residual_scale": 0.001}), Ones({})
    assert small.env_options() == {"residual_scale": 0.001} and large.env_options() == {}
    errors = [run_episode(TRACK, asm, 0, 1.0, (2, 6), agent=agent).rms_error for agent in (small, large)]
    assert errors[0] < errors[1] / 2  # a 0.01 N·m push moves the joints less than a 1 N·m one


def test_a_reach_agent_trains_selects_on_its_protocol_and_is_compared(tmp_path):
    """Reach-v0 goes through the same pipeline as the other tasks: baselines/train.py scores checkpoints on its
    protocol's validation set by the task's metric (the final tip–target distance, lower is better), and
    ``m2r compare --env m2r_gym/Reach-v0 --agent`` evaluates the agent beside the analytic controllers."""
    pytest.importorskip("rliable")
    import dataclasses

    from m2r_gym.evaluation.protocol import default_protocol
    from m2r_gym.evaluation.tasks import REACH
    from m2r_gym.experiments.compare import compare

    out = _train(tmp_path / "reach", "residual", "--env", REACH, "--steps", "32", "--hyperparams", "n_steps:32",
                 "batch_size:32", "n_epochs:1")  # scored once, at the first step  # fmt: skip
    validation = json.loads((out / "best" / "run.json").read_text())["validation"]
    assert validation["metric"] == "final_distance" and validation["set"] == "validation"
    p = default_protocol(REACH)
    test = dataclasses.replace(p.sets["test"], assemblies_per_count=1, episodes=1)
    small = dataclasses.replace(p, module_counts=(2, 3), episode_seconds=1.0, sets={**p.sets, "test": test},
                                bootstrap={**p.bootstrap, "reps": 100})  # fmt: skip
    rows = compare(tmp_path / "cmp", REACH, {"residual_rl": out / "best"}, ("adaptive", "residual_rl"), small,
                   progress=False)  # fmt: skip
    assert [r["method"] for r in rows] == ["adaptive", "residual_rl"]
    assert "residual_rl vs adaptive:" in (tmp_path / "cmp" / "results.md").read_text()
