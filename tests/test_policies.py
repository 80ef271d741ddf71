"""The morphology-aware policies: tokens match the assembly, actions follow module relabelling, one set
of weights acts on any assembly size, and a tiny training run gives a loadable agent."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from m2r_gym.envs import TrackEnv
from m2r_gym.robot.assembly import Assembly

ROOT = Path(__file__).resolve().parents[1]
TREE = Assembly(6, [(0, 1, 10), (2, 0, 1), (3, 2, 4), (4, 0, 5), (5, 3, 4)], locked=[5])  # a branching tree, depth 3


def _policy(architecture: str, n_modules=(2, 6), seed: int = 0):
    """A ModularPolicy with random (not zeroed) heads, in evaluation mode."""
    from stable_baselines3 import PPO

    from m2r_gym.policies import ModularPolicy

    torch.manual_seed(seed)
    model = PPO(ModularPolicy, TrackEnv(n_modules=n_modules), policy_kwargs={"architecture": architecture},
                n_steps=64, batch_size=32, device="cpu", seed=seed)  # fmt: skip
    torch.nn.init.normal_(model.policy.action_net.weight, std=0.05)
    model.policy.set_training_mode(False)
    return model.policy


def _obs(asm: Assembly, **kwargs):
    return TrackEnv(assembly=asm, split=None, **kwargs).reset(seed=3)[0]


def test_tokens_follow_the_tree():
    """Tree distances against the assembly's own base-to-module paths; each joint's token is its module's."""
    from m2r_gym.policies.tokens import ModuleTokens, tree_distance

    env = TrackEnv(assembly=TREE, split=None)
    obs = env.reset(seed=0)[0]
    tokens = ModuleTokens(env.observation_space).eval()({k: torch.as_tensor(v)[None] for k, v in obs.items()})

    def path(m: int) -> tuple[int, ...]:  # base to m
        return (m,) if TREE.parent(m) is None else (*path(TREE.parent(m)), m)

    paths = {m: path(m) for m in range(6)}
    distance = tree_distance(tokens.children, tokens.present)[0]
    for i in range(6):
        for j in range(6):
            common = len([1 for a, b in zip(paths[i], paths[j], strict=False) if a == b])
            assert distance[i, j] == len(paths[i]) + len(paths[j]) - 2 * common, (i, j)
    assert tokens.joint_module[0].tolist() == env.unwrapped.sim.dynamics.dof_modules.tolist()
    assert sorted(env.unwrapped.sim.dynamics.dof_modules.tolist()) == list(TREE.actuated)
    assert tokens.present[0].tolist() == [True] * 6 and tokens.depth[0].tolist() == TREE.depth().tolist()


@pytest.mark.parametrize("architecture", ["transformer", "gnn"])
def test_relabelling_the_modules_permutes_the_actions_the_same_way(architecture):
    policy = _policy(architecture)
    perm = [3, 5, 0, 1, 4, 2]  # module m of TREE is module perm[m] of the relabelled assembly
    other = TREE.relabel(perm)
    a, b = _obs(TREE), _obs(other)
    rng = np.random.default_rng(0)
    state = {m: rng.normal(size=6).astype(np.float32) for m in TREE.actuated}  # each module's joint features
    for obs, to in ((a, lambda m: m), (b, lambda m: perm[m])):
        for j, m in enumerate(obs["joint_module"]):
            if m >= 0:
                obs["joints"][j] = state[next(k for k in TREE.actuated if to(k) == m)]
    act_a, act_b = policy.predict(a, deterministic=True)[0], policy.predict(b, deterministic=True)[0]
    by_module_a = {int(m): act_a[j] for j, m in enumerate(a["joint_module"]) if m >= 0}
    by_module_b = {int(m): act_b[j] for j, m in enumerate(b["joint_module"]) if m >= 0}
    assert np.ptp(list(by_module_a.values())) > 1e-3  # the joints do get different actions
    for m in TREE.actuated:
        assert by_module_a[m] == pytest.approx(by_module_b[perm[m]], abs=1e-5)


@pytest.mark.parametrize("architecture", ["transformer", "gnn"])
def test_the_same_weights_act_on_2_and_10_module_assemblies(architecture):
    policy = _policy(architecture)  # trained spaces: 5 joint slots
    small = Assembly(2, [(0, 1, 3)], locked=[1])
    for n_slots in (5, 9):  # padding does not change the assembly's actions
        obs = _obs(small, max_dof=n_slots, max_modules=n_slots + 1)
        action = policy.predict(obs, deterministic=True)[0]
        assert action.shape == (n_slots,)
        if n_slots == 5:
            first = action[:1]
        assert action[:1] == pytest.approx(first, abs=1e-6)
    big = TrackEnv(n_modules=10, split=None).reset(seed=1)[0]
    assert policy.predict(big, deterministic=True)[0].shape == (9,)
    batch = {k: np.stack([v, v]) for k, v in big.items()}
    assert policy.predict(batch, deterministic=True)[0].shape == (2, 9)


def test_policy_rejects_flat_observations():
    from stable_baselines3 import PPO

    from m2r_gym.policies import ModularPolicy

    with pytest.raises(ValueError, match="obs_mode='dict'"):
        PPO(ModularPolicy, TrackEnv(n_modules=(2, 3), obs_mode="flat"))
    with pytest.raises(ValueError, match="architecture"):
        PPO(ModularPolicy, TrackEnv(n_modules=(2, 3)), policy_kwargs={"architecture": "lstm"})


def test_running_norm_ignores_padding_and_standardises():
    from m2r_gym.policies.tokens import RunningNorm

    norm = RunningNorm(2).train()
    rng = np.random.default_rng(1)
    x = torch.as_tensor(rng.normal([3.0, -1.0], [2.0, 0.5], size=(2000, 2)), dtype=torch.float32)
    weight = torch.ones(2000)
    weight[:500] = 0
    x[:500] = 1e3  # padding rows: must not enter the statistics
    for chunk in range(4):
        norm(x[chunk * 500 : (chunk + 1) * 500], weight[chunk * 500 : (chunk + 1) * 500])
    np.testing.assert_allclose(norm.mean, x[500:].mean(0), rtol=1e-4)
    np.testing.assert_allclose(norm.var, x[500:].var(0, unbiased=False), rtol=1e-3)


@pytest.fixture(scope="module")
def modular_agent(tmp_path_factory):
    """A tiny run of baselines/train.py with configs/ppo_transformer.yml and reconfiguration events."""
    out = tmp_path_factory.mktemp("agents") / "transformer"
    cmd = [sys.executable, str(ROOT / "baselines" / "train.py"), "--conf-file", "configs/ppo_transformer.yml",
           "--steps", "256", "--hyperparams", "n_steps:128", "batch_size:64", "n_epochs:2", "--val-freq", "0",
           "--no-progress", "--out", str(out), "--env-kwargs", "reconfigure_prob:0.02"]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=600, cwd=ROOT)
    return out


def test_tiny_training_run_with_modular_policy(modular_agent):
    """A loadable agent that acts on a 10-module assembly and is evaluated on any size."""
    from m2r_gym.evaluation.rollout import padding
    from m2r_gym.evaluation.tasks import TRACK, run_episode
    from m2r_gym.learning.agent import Agent

    agent = Agent.load(modular_agent)
    assert agent.any_size and agent.model.policy.architecture == "transformer"
    assert padding((7, 10), agent, reconfigure_prob=0.02) == (9, 12)
    big = TrackEnv(n_modules=10, split=None).reset(seed=0)[0]
    assert agent.predict(big).shape == (9,)
    asm = Assembly.from_json(TrackEnv(n_modules=8, split=None).reset(seed=2)[1]["assembly"])
    ep = run_episode(TRACK, asm, 0, 1.0, (7, 8), agent=agent)
    assert np.isfinite(ep.rms_error) and not ep.unstable


def test_compare_on_other_sizes_with_reconfiguration_events(modular_agent, tmp_path):
    """``m2r compare --n-modules 7 8 --reconfigure-prob P``: every method meets the same events; the MLP agent
    padded for 6 modules is refused with the fix in the message."""
    import csv
    import json

    from test_baselines import small_protocol

    from m2r_gym.evaluation.tasks import TRACK
    from m2r_gym.experiments.compare import compare, with_module_counts

    p = with_module_counts(small_protocol(), (7, 8))
    rows = compare(tmp_path, TRACK, {"residual_rl": modular_agent}, ("adaptive", "residual_rl"), p,
                   {"reconfigure_prob": 0.1}, progress=False)  # fmt: skip
    with open(tmp_path / "results.csv") as f:
        table = {r["method"]: r for r in csv.DictReader(f)}
    assert set(table) == {"adaptive", "residual_rl"} and {r["n_episodes"] for r in rows} == {2}
    assert int(table["adaptive"]["events"]) > 0 and float(table["adaptive"]["post_event_rms_mean"]) > 0
    meta = json.loads((tmp_path / "episodes.json").read_text())
    assert meta["module_counts"] == [7, 8] and meta["events"]["adaptive"] == meta["events"]["residual_rl"]
    assert [a["n_modules"] for a in meta["assemblies"]] == [7, 8]
    assert "RMS error 1 s after an event" in (tmp_path / "results.md").read_text()
    shipped = ROOT / "m2r_gym" / "agents" / "track_residual_ppo"
    with pytest.raises(ValueError, match="max_dof:7 max_modules:10"):
        compare(tmp_path, TRACK, {"residual_rl": shipped}, ("residual_rl",), p, {"reconfigure_prob": 0.1},
                progress=False)  # fmt: skip


def test_the_shipped_transformer_agent_acts_on_any_size():
    import json

    from m2r_gym.learning.agent import MODULAR_AGENT, Agent

    agent = Agent.load(MODULAR_AGENT)
    run = json.loads((MODULAR_AGENT / "run.json").read_text())
    assert run["config"]["policy"] == "m2r_gym.policies.ModularPolicy" and run["seed"] == 0
    assert run["env_kwargs"]["reconfigure_prob"] > 0 and len(run["git_commit"]) >= 7  # trained with events
    for n in (2, 10):
        obs = TrackEnv(n_modules=n, split=None).reset(seed=n)[0]
        assert agent.predict(obs).shape == (n - 1,)


def test_compare_cli_refuses_reconfiguring_free_base_assemblies_and_bad_sizes(capsys):
    from m2r_gym.cli import main

    assert main(["compare", "--env", "m2r_gym/Locomotion-v0", "--reconfigure-prob", "0.1"]) == 2
    assert "not reconfigured" in capsys.readouterr().err
    assert main(["compare", "--n-modules", "6", "3"]) == 2
    assert "2 <= LO <= HI" in capsys.readouterr().err


def test_compare_with_the_paper_hardware_and_joint_events(tmp_path):
    """``m2r compare --realism paper --reconfigure-kinds actuated``: every method meets the same hardware draws
    and events; the hardware costs the adaptive controller accuracy; a size-agnostic agent gets joint slots."""
    import json

    from test_baselines import small_protocol

    from m2r_gym.evaluation.tasks import TRACK
    from m2r_gym.experiments.compare import compare
    from m2r_gym.learning.agent import MODULAR_AGENT

    p, methods = small_protocol(), ("adaptive", "residual_rl")
    agents = {"residual_rl": MODULAR_AGENT}
    ideal = compare(tmp_path / "ideal", TRACK, agents, methods, p, progress=False)
    condition = {"realism": "paper", "reconfigure_prob": 0.1, "reconfigure_kinds": ("payload", "actuated")}
    real = compare(tmp_path / "real", TRACK, agents, methods, p, condition, progress=False)
    rms = {r["method"]: r["rms_error_mean"] for r in ideal}, {r["method"]: r["rms_error_mean"] for r in real}
    assert rms[1]["adaptive"] > rms[0]["adaptive"]
    meta = json.loads((tmp_path / "real" / "episodes.json").read_text())
    assert meta["realism"] == "paper" and meta["reconfigure_kinds"] == ["payload", "actuated"]
    assert meta["events"]["adaptive"] == meta["events"]["residual_rl"] and sum(map(sum, meta["events"]["adaptive"]))
    assert not any(map(any, meta["unstable"]["adaptive"]))
    with pytest.raises(ValueError, match="realism: expected None or one of"):
        compare(tmp_path / "bad", TRACK, agents, methods, p, {"realism": "lab"}, progress=False)


def test_compare_cli_takes_realism_and_kinds_only_where_they_exist(capsys):
    from m2r_gym.cli import main, parser

    args = parser().parse_args(["compare", "--realism", "paper", "--reconfigure-kinds", "payload", "actuated"])
    assert args.realism == "paper" and args.reconfigure_kinds == ["payload", "actuated"]
    # Locomotion-v0 takes the hardware (tests/test_locomotion.py runs it) but no reconfiguration events
    assert main(["compare", "--env", "m2r_gym/Locomotion-v0", "--realism", "paper", "--methods", "pd"]) == 2
    assert "--methods: pd not a method of m2r_gym/Locomotion-v0" in capsys.readouterr().err
    assert main(["compare", "--env", "m2r_gym/Locomotion-v0", "--reconfigure-prob", "0.1"]) == 2
    assert "are not reconfigured" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        parser().parse_args(["compare", "--reconfigure-kinds", "joints"])
