"""m2r benchmark: the card over every condition, normalised between the analytic baseline and the oracle."""

import csv
import hashlib
import json
import shutil

import numpy as np
import pytest

from m2r_gym.evaluation.statistics import normalised_scores
from m2r_gym.experiments.benchmark import BENCHMARK, BENCHMARK_VERSION, Benchmark, benchmark, condition_protocol
from m2r_gym.robot.params import ConfigError

pytest.importorskip("rliable")
TINY = """version: 2
quick: {assemblies_per_count: 1, episodes: 1, episode_seconds: 1.0, oracle_trials: 1, cmaes_budget: 2, module_budget: 2}
conditions:
  events:
    env: m2r_gym/Track-v0
    reconfigure_prob: 0.2
    reconfigure_kinds: [payload, actuated]
    baseline: adaptive
    learned: [residual_rl]
    oracle: adaptive_informed
"""


def test_the_shipped_benchmark_reads_and_names_its_version_and_hash():
    bench = Benchmark.from_yaml()
    assert bench.version == BENCHMARK_VERSION and bench.sha256 == hashlib.sha256(BENCHMARK.read_bytes()).hexdigest()
    assert len(bench.conditions) >= 6
    for c in bench.conditions.values():
        assert c.baseline in c.methods and c.oracle in c.methods and c.baseline != c.oracle


@pytest.mark.parametrize(("change", "message"), [
    (("version: 2", "version: 1"), "benchmark version 1; this m2r_gym reads version 2"),
    (("baseline: adaptive", "baseline: adaptiv"), "adaptiv not a method of m2r_gym/Track-v0"),
    (("learned: [residual_rl]", "learned: [adaptive]"), "adaptive named in more than one role"),
    (("learned: [residual_rl]", "learned: [residual_rl]\n    trials: [-1]"), "trials: expected distinct budgets"),
    (("    oracle:", "    agents: {residual_rl: nobody}\n    oracle:"), "no shipped agent 'nobody'"),
])  # fmt: skip
def test_bad_benchmark_files_name_the_field(tmp_path, change, message):
    path = tmp_path / "benchmark.yaml"
    path.write_text(TINY.replace(*change))
    with pytest.raises(ConfigError, match=message):
        Benchmark.from_yaml(path)


def test_normalised_scores_put_the_baseline_at_0_and_the_oracle_at_1():
    rng = np.random.default_rng(0)
    strata = np.repeat([2, 3], 6)
    base = np.exp(rng.normal(-8, 1.0, (12, 2)))  # errors over orders of magnitude
    errors = {"base": base, "oracle": base / 100, "half": base / 10, "worse": base * 10}
    headroom, s = normalised_scores(errors, strata, "base", "oracle", log=True, reps=200)
    assert headroom.value == pytest.approx(2.0)  # two decades
    assert s["base"].value == 0 and s["oracle"].value == 1
    assert s["half"].value == pytest.approx(0.5) and s["worse"].value == pytest.approx(-0.5)
    speed = {"cpg": np.full((12, 1), 0.1), "search": np.full((12, 1), 0.3), "mid": np.full((12, 1), 0.25)}
    _, s = normalised_scores(speed, strata, "cpg", "search", higher_is_better=True, reps=200)
    assert s["mid"].value == pytest.approx(0.75)


def test_the_card_is_the_compare_runs_numbers_and_refuses_another_benchmark(tmp_path):
    from m2r_gym.experiments.compare import compare

    path = tmp_path / "tiny.yaml"
    path.write_text(TINY)
    out = tmp_path / "card"
    rows = benchmark(out, quick=True, path=path, progress=False)
    bench = Benchmark.from_yaml(path)
    c = bench.conditions["events"]
    compare(tmp_path / "single", methods=c.methods, protocol=condition_protocol(c, bench.quick), overrides=c.overrides,
            progress=False)  # fmt: skip
    single = json.loads((tmp_path / "single" / "episodes.json").read_text())["rms_error"]
    with open(out / "card.csv") as f:
        card = list(csv.DictReader(f))
    assert [r["method"] for r in card] == list(c.methods) and len(rows) == 3
    for r in card:
        assert float(r["raw_value"]) == pytest.approx(np.mean(single[r["method"]]), rel=1e-12)
        assert r["benchmark_sha256"] == bench.sha256 and r["benchmark_version"] == "2" and r["m2r_gym_version"]
    assert bench.tag in (out / "card.md").read_text() and (out / "card.png").stat().st_size > 0
    stamp = out / "events" / "episodes.json"
    before = stamp.stat().st_mtime_ns
    benchmark(out, quick=True, path=path, progress=False)  # finished: reused, not rerun
    assert stamp.stat().st_mtime_ns == before
    path.write_text(TINY.replace("oracle: adaptive_informed", "oracle: adaptive_informed  # edited"))
    with pytest.raises(ValueError, match="holds a card of benchmark v2 .* use another --out"):
        benchmark(out, quick=True, path=path, progress=False)


def test_an_agent_set_is_evaluated_beside_the_shipped_agents(tmp_path, candidates_ship):
    from m2r_gym.experiments.benchmark import condition_agents

    path = tmp_path / "tiny.yaml"
    path.write_text(TINY)
    mine = tmp_path / "agents" / "events"
    shipped = condition_agents(Benchmark.from_yaml(path).conditions["events"])["residual_rl"]
    shutil.copytree(shipped, mine)  # the shipped agent itself: its row must equal residual_rl's
    rows = benchmark(tmp_path / "card", agent_set=tmp_path / "agents", quick=True, path=path, progress=False)
    by = {r["method"]: r for r in rows}
    assert by["agent_set:events"]["raw_value"] == by["residual_rl"]["raw_value"]
    (tmp_path / "agents" / "nope").mkdir()
    with pytest.raises(ValueError, match="nope is not a condition of the benchmark"):
        benchmark(tmp_path / "card2", agent_set=tmp_path / "agents", quick=True, path=path, progress=False)


def test_the_quick_card_runs_every_condition_from_the_command_line(tmp_path, capsys):
    from m2r_gym.cli import main

    assert main(["benchmark", "--quick", "--out", str(tmp_path)]) == 0
    with open(tmp_path / "card.csv") as f:
        conditions = {r["condition"] for r in csv.DictReader(f)}
    assert conditions == set(Benchmark.from_yaml().columns)
    assert "# m2r_gym benchmark card v2" in capsys.readouterr().out
    assert main(["benchmark", "--quick", "--conditions", "nope", "--out", str(tmp_path)]) == 2
    assert "conditions: unknown nope" in capsys.readouterr().err


TINY_LOCOMOTION = """version: 2
quick: {assemblies_per_count: 1, episodes: 1, episode_seconds: 1.0, oracle_trials: 1, cmaes_budget: 2, module_budget: 2}
conditions:
  walk:
    env: m2r_gym/Locomotion-v0
    trials: [0, 2]
    baseline: cpg
    analytic: [trials_random]
    learned: [cpg_distilled]
    oracle: cpg_cmaes_modules
"""


def test_a_trial_condition_is_one_run_scored_at_each_budget(tmp_path):
    path = tmp_path / "walk.yaml"
    path.write_text(TINY_LOCOMOTION)
    rows = benchmark(tmp_path / "card", quick=True, path=path, progress=False)
    columns = {}
    for r in rows:
        columns.setdefault(r["condition"], []).append(r["method"])
    # the method that uses no trial only at K = 0; the trial method at each budget; the anchors everywhere
    assert columns == {"walk_k0": ["cpg", "trials_random", "cpg_distilled", "cpg_cmaes_modules"],
                       "walk_k2": ["cpg", "trials_random", "cpg_cmaes_modules"]}  # fmt: skip
    speeds = json.loads((tmp_path / "card" / "walk" / "episodes.json").read_text())["forward_speed"]
    by = {(r["condition"], r["method"]): r for r in rows}
    assert by[("walk_k2", "trials_random")]["raw_value"] == pytest.approx(np.mean(speeds["trials_random@2"]))
    assert by[("walk_k0", "trials_random")]["raw_value"] == pytest.approx(np.mean(speeds["trials_random@0"]))
    assert by[("walk_k0", "cpg_distilled")]["role"] == "learned" and by[("walk_k2", "cpg")]["role"] == "baseline"
    assert by[("walk_k0", "cpg_distilled")]["agent_sha256"] and not by[("walk_k0", "cpg")]["agent_sha256"]


def test_render_rebuilds_the_card_from_stored_outputs_and_runs_nothing(tmp_path):
    from m2r_gym.util.errors import UserError

    path = tmp_path / "tiny.yaml"
    path.write_text(TINY)
    out = tmp_path / "card"
    benchmark(out, quick=True, path=path, progress=False)
    before = (out / "card.csv").read_text()
    for name in ("card.csv", "card.md", "summary.md"):
        (out / name).unlink()
    (out / "events" / "results.csv").unlink()  # a run would write it again
    benchmark(out, quick=True, path=path, progress=False, render=True)
    assert (out / "card.csv").read_text() == before and not (out / "events" / "results.csv").exists()
    assert "wall time" in (out / "card.md").read_text().lower()
    with pytest.raises(UserError, match="holds no finished run of condition events"):
        benchmark(tmp_path / "empty", quick=True, path=path, progress=False, render=True)


SHIPPED_CARDS = ["docs/figures/benchmark_quick", "docs/figures/benchmark"]


@pytest.mark.parametrize("card", SHIPPED_CARDS)
def test_the_shipped_cards_match_the_benchmark_file_and_the_default_agents(card):
    from m2r_gym.experiments.benchmark import stale_card
    from m2r_gym.util.resources import checkout

    assert stale_card(checkout() / card) == []


def test_a_stale_card_fails_on_a_changed_benchmark_file_or_default_agent(tmp_path, monkeypatch):
    from m2r_gym.experiments.benchmark import stale_card
    from m2r_gym.learning import agent
    from m2r_gym.util.resources import checkout

    card = tmp_path / "card"
    card.mkdir()
    shutil.copy(checkout() / SHIPPED_CARDS[0] / "card.csv", card)
    edited = tmp_path / "benchmark.yaml"
    edited.write_text(BENCHMARK.read_text() + "# an edit\n")
    assert any("the card is of benchmark v2" in p for p in stale_card(card, edited))
    retrained = tmp_path / "locomotion_residual_ppo"
    shutil.copytree(agent.LOCOMOTION_AGENTS["residual_rl"], retrained)
    (retrained / "run.json").write_text((retrained / "run.json").read_text() + "\n")  # any changed byte
    monkeypatch.setitem(agent.LOCOMOTION_AGENTS, "residual_rl", retrained)
    problems = stale_card(card)
    assert problems and all("/residual_rl: the card evaluated agent" in p for p in problems)
    assert {p.split(": ")[1].split("/")[0] for p in problems} == {"locomotion_k0", "locomotion_realism_k0"}


def test_a_condition_rerun_into_a_fresh_folder_gives_the_shipped_cards_rows(tmp_path):
    """Bit for bit where the shipped run's machine record (versions, CPU) is this one's; elsewhere within the
    shipped results' 95 % CI of each method's mean, or 0.1 % of it where that CI is a point (the reduced protocol
    has one assembly per stratum)."""
    from m2r_gym.evaluation.provenance import machine
    from m2r_gym.util.resources import checkout

    shipped = checkout() / SHIPPED_CARDS[0]
    benchmark(tmp_path, quick=True, conditions=("track_payload_events",), progress=False)
    with open(shipped / "card.csv") as f:
        theirs = {r["method"]: r for r in csv.DictReader(f) if r["condition"] == "track_payload_events"}
    with open(tmp_path / "card.csv") as f:
        mine = {r["method"]: r for r in csv.DictReader(f)}
    assert mine.keys() == theirs.keys()
    same = json.loads((shipped / "track_payload_events" / "episodes.json").read_text())["machine"] == machine()
    with open(shipped / "track_payload_events" / "results.csv") as f:
        ci = {r["method"]: (float(r["ci_low"]), float(r["ci_high"])) for r in csv.DictReader(f)}
    for method, r in mine.items():
        if same:
            assert r == theirs[method]
        else:
            low, high = ci[method]
            slack = 1e-3 * float(theirs[method]["raw_value"]) if high == low else 0.0
            assert low - slack <= float(r["raw_value"]) <= high + slack, method


def test_a_users_own_sb3_model_zip_is_submitted_with_its_agent_file(tmp_path):
    import subprocess
    import sys

    from stable_baselines3 import PPO

    from m2r_gym.learning.agent import Agent
    from m2r_gym.util.resources import checkout

    mine = tmp_path / "mine"  # baselines/submit_agent.py: a user's own SB3 script (the one docs/benchmark.md shows)
    script = checkout() / "baselines" / "submit_agent.py"
    subprocess.run([sys.executable, str(script), str(mine), "32"], check=True, cwd=tmp_path, timeout=600)
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY.replace("events:", "ideal:").replace("reconfigure_prob: 0.2", "reconfigure_prob: 0.0"))
    rows = benchmark(tmp_path / "card", agent_set=mine, quick=True, path=path, progress=False)
    row = next(r for r in rows if r["method"] == "agent_set:mine")
    assert np.isfinite(row["raw_value"]) and row["role"] == "learned" and len(row["agent_sha256"]) == 64
    loaded, direct = Agent.load(mine), PPO.load(mine / "model.zip", device="cpu")
    obs = direct.observation_space.sample()
    np.testing.assert_array_equal(loaded.predict(obs), direct.predict(obs, deterministic=True)[0])
    (mine / "agent.yaml").write_text((mine / "agent.yaml").read_text().replace("method: residual_rl",
                                                                               "method: pure_rl"))  # fmt: skip
    with pytest.raises(ValueError, match="method pure_rl does not match env_kwargs"):
        Agent.load(mine)


def test_the_time_left_follows_a_start_up_plus_rate_line_through_the_runs_so_far():
    from m2r_gym.experiments.benchmark import time_left

    assert time_left([], [1.0]) is None
    assert time_left([(10.0, 20.0)], [5.0, 5.0]) == pytest.approx(20.0)  # one run: its rate
    runs = [(10.0, 60.0 + 2 * 10.0), (100.0, 60.0 + 2 * 100.0), (50.0, 60.0 + 2 * 50.0)]  # 60 s start-up, 2 s a unit
    assert time_left(runs, [30.0, 70.0]) == pytest.approx(2 * 60.0 + 2 * 100.0)


def test_an_sbx_model_zip_loads_as_the_user_saved_it(tmp_path):
    """SBX (sbx-rl, in no extra: skipped where it is not installed) on the flat observation it supports."""
    import gymnasium as gym
    import yaml

    sbx = pytest.importorskip("sbx")
    from m2r_gym.learning.agent import Agent

    env_kwargs = {"obs_mode": "flat", "episode_seconds": 1.0}
    model = sbx.SAC("MlpPolicy", gym.make("m2r_gym/Track-v0", **env_kwargs), learning_starts=8, batch_size=8, seed=0)
    model.learn(16)
    model.save(tmp_path / "model.zip")
    about = {
        "library": "sbx",
        "algo": "SAC",
        "method": "residual_rl",
        "env": "m2r_gym/Track-v0",
        "env_kwargs": env_kwargs,
    }
    (tmp_path / "agent.yaml").write_text(yaml.safe_dump(about))
    loaded, direct = Agent.load(tmp_path), sbx.SAC.load(tmp_path / "model.zip")
    obs = direct.observation_space.sample()
    np.testing.assert_array_equal(loaded.predict(obs), direct.predict(obs, deterministic=True)[0])
    assert loaded.slots == (5, 6)  # the Dict space's that the flat one flattens: 2–6 modules


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"library": "keras"}, "library: expected one of"),
        ({"algo": "PPO2"}, "algo: expected one of"),
        ({"method": "pure_rl"}, "method pure_rl does not match env_kwargs"),
        ({"vecnormalize": "norm.pkl"}, "vecnormalize: no file"),
        ({"extra": 1}, "extra"),
    ],
)
def test_a_bad_agent_file_names_its_field(tmp_path, change, message):
    import yaml

    from m2r_gym.learning.agent import agent_run

    about = {"library": "stable_baselines3", "algo": "PPO", "method": "residual_rl", "env": "m2r_gym/Track-v0"}
    (tmp_path / "agent.yaml").write_text(yaml.safe_dump({**about, **change}))
    (tmp_path / "model.zip").write_bytes(b"")
    with pytest.raises(ValueError, match=message):
        agent_run(tmp_path)
    (tmp_path / "agent.yaml").write_text(yaml.safe_dump(about))
    (tmp_path / "model.zip").unlink()
    with pytest.raises(ValueError, match="has agent.yaml but no model.zip"):
        agent_run(tmp_path)
