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
TINY = """version: 1
quick: {assemblies_per_count: 1, episodes: 1, episode_seconds: 1.0, oracle_trials: 1, cmaes_budget: 2, module_budget: 2}
conditions:
  events:
    env: m2r_gym/Track-v0
    reconfigure_prob: 0.2
    reconfigure_kinds: [payload, actuated]
    methods: [adaptive, adaptive_informed, residual_rl]
    baseline: adaptive
    oracle: adaptive_informed
"""


def test_the_shipped_benchmark_reads_and_names_its_version_and_hash():
    bench = Benchmark.from_yaml()
    assert bench.version == BENCHMARK_VERSION and bench.sha256 == hashlib.sha256(BENCHMARK.read_bytes()).hexdigest()
    assert len(bench.conditions) >= 6
    for c in bench.conditions.values():
        assert c.baseline in c.methods and c.oracle in c.methods and c.baseline != c.oracle


@pytest.mark.parametrize(("change", "message"), [
    (("version: 1", "version: 2"), "benchmark version 2; this m2r_gym reads version 1"),
    (("methods: [adaptive,", "methods: [adaptiv,"), "adaptiv not a method of m2r_gym/Track-v0"),
    (("baseline: adaptive", "baseline: pd"), "baseline: 'pd' is not among the condition's methods"),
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
        assert r["benchmark_sha256"] == bench.sha256 and r["benchmark_version"] == "1" and r["m2r_gym_version"]
    assert bench.tag in (out / "card.md").read_text() and (out / "card.png").stat().st_size > 0
    stamp = out / "events" / "episodes.json"
    before = stamp.stat().st_mtime_ns
    benchmark(out, quick=True, path=path, progress=False)  # finished: reused, not rerun
    assert stamp.stat().st_mtime_ns == before
    path.write_text(TINY.replace("oracle: adaptive_informed", "oracle: adaptive_informed  # edited"))
    with pytest.raises(ValueError, match="holds a card of benchmark v1 .* use another --out"):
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
    assert conditions == set(Benchmark.from_yaml().conditions)
    assert "# m2r_gym benchmark card v1" in capsys.readouterr().out
    assert main(["benchmark", "--quick", "--conditions", "nope", "--out", str(tmp_path)]) == 2
    assert "conditions: unknown nope" in capsys.readouterr().err
