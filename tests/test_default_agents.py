"""Defaults that never lose: a Track-v0 condition's learned residual is the default only if it passed the rule on a
validation set that can rank it; otherwise residual_rl is the zero residual, whose episodes are the baseline's."""

import csv
import json

import pytest
import yaml
from conftest import use_rule

import m2r_gym.learning.agent as agent_module
from m2r_gym.evaluation.protocol import default_protocol
from m2r_gym.learning.agent import (
    DEFAULT_RULE,
    EVENTS_AGENT,
    ZERO_RESIDUAL,
    condition_name,
    default_rule,
    shipped_agents,
)


def small_protocol():
    import dataclasses

    from m2r_gym.evaluation.protocol import EpisodeSet

    p = default_protocol()
    sets = {**p.sets, "test": EpisodeSet("test", "test", 5099, 1, 1)}
    return dataclasses.replace(p, module_counts=(2, 4), episode_seconds=0.5, sets=sets,
                               bootstrap={**p.bootstrap, "reps": 100})  # fmt: skip


def test_the_validation_set_can_rank_what_it_selects():
    p, doc = default_protocol(), yaml.safe_load(DEFAULT_RULE.read_text())
    s = p.episode_set("validation")
    assert len(p.assemblies("validation")) >= 60 and s.episodes >= 2
    assert doc["protocol"] == p.version and doc["set"] == "validation"
    for name, d in doc["conditions"].items():  # each decision is the rule applied to its own numbers
        assert d["ships"] == (d["ci"][0] > 0), name
        assert d["ci"][0] <= d["gain"] <= d["ci"][1], name


def test_a_candidate_ships_only_if_the_rule_says_so(tmp_path, monkeypatch):
    events = condition_name(None, 0.02)
    use_rule(tmp_path, monkeypatch, {events: {"agent": EVENTS_AGENT.name, "baseline": "adaptive", "gain": 0.03,
                                               "ci": [0.01, 0.05], "ships": True},
                                      "track": {"agent": "track_residual_ppo", "baseline": "adaptive", "gain": 0.01,
                                                "ci": [-0.01, 0.02], "ships": False}})  # fmt: skip
    assert shipped_agents(reconfigure_prob=0.02)["residual_rl"] == EVENTS_AGENT
    assert shipped_agents()["residual_rl"] == ZERO_RESIDUAL  # its CI includes 0
    assert shipped_agents("paper")["residual_rl"] == ZERO_RESIDUAL  # not listed: no validated candidate
    assert default_rule("track_realism") == {}
    assert "+1.0% (95 % CI -1.0% … +2.0%), not above 0" in agent_module.zero_residual_reason("track")


@pytest.mark.parametrize("realism", [None, "paper"])
def test_the_zero_residual_is_the_baseline_itself(tmp_path, monkeypatch, capsys, realism):
    """m2r compare without --agent, where no candidate passed: residual_rl's episodes are the baseline's, bit for
    bit (``adaptive``, or ``adaptive_realism`` on the hardware), and the command says why."""
    from m2r_gym.cli import main

    use_rule(tmp_path, monkeypatch, {})
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(protocol_doc(small_protocol())))
    baseline = "adaptive_realism" if realism else "adaptive"
    out = tmp_path / "out"
    args = ["compare", "--out", str(out), "--protocol", str(tmp_path / "p.yaml"), "--methods", baseline, "residual_rl"]
    main([*args, *(["--realism", realism] if realism else [])])
    said = capsys.readouterr().out
    assert "residual_rl: the zero residual, the baseline itself" in said and "no candidate agent was validated" in said
    with open(out / "results.csv") as f:
        rows = {r["method"]: r for r in csv.DictReader(f)}
    assert rows["residual_rl"]["rms_error_mean"] == rows[baseline]["rms_error_mean"]
    assert json.loads((out / "episodes.json").read_text())["agents"]["residual_rl"] == ZERO_RESIDUAL


def protocol_doc(p) -> dict:
    """A protocol as its YAML file writes it."""
    sets = {name: {"split": s.split, "seed": s.seed, "assemblies_per_count": s.assemblies_per_count,
                   "episodes": s.episodes} for name, s in p.sets.items()}  # fmt: skip
    return {"version": p.version, "env": p.env, "episode_seconds": p.episode_seconds,
            "module_counts": list(p.module_counts), "locked_terminal": p.locked_terminal, "success_rms": p.success_rms,
            "sets": sets, "bootstrap": p.bootstrap}  # fmt: skip


def test_the_benchmark_applies_the_rule_to_the_agents_its_conditions_name(tmp_path, monkeypatch):
    from m2r_gym.experiments.benchmark import Benchmark, condition_agents
    from m2r_gym.learning.agent import MODULAR_AGENT

    big = Benchmark.from_yaml().conditions["track_7_10_modules"]  # names the Transformer, of any size
    use_rule(tmp_path, monkeypatch, {})
    assert condition_agents(big)["residual_rl"] == ZERO_RESIDUAL
    use_rule(tmp_path, monkeypatch, {big.name: {"agent": MODULAR_AGENT.name, "baseline": "adaptive", "gain": 0.02,
                                                 "ci": [0.01, 0.03], "ships": True}})  # fmt: skip
    assert condition_agents(big)["residual_rl"] == MODULAR_AGENT
