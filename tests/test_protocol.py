"""Protocol v2: the test, validation and tuning sets, their splits and strata."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml

from m2r_gym.dynamics.classes import dynamics_signature, split_of
from m2r_gym.evaluation.protocol import DEFAULT_PROTOCOL, Protocol, default_protocol, held_out_assemblies
from m2r_gym.robot.params import ConfigError


@pytest.fixture(scope="module")
def protocol() -> Protocol:
    return default_protocol()


def test_sets_are_stratified_and_on_their_split(protocol):
    for name, s in protocol.sets.items():
        asms = protocol.assemblies(name)
        assert len(asms) == s.assemblies_per_count * len(protocol.module_counts)
        counts = protocol.strata(name)
        assert all(np.sum(counts == n) == s.assemblies_per_count for n in protocol.module_counts)
        assert all(split_of(a) == s.split and a.actuated and len(a.locked) == 1 for a in asms)
    test = protocol.assemblies("test")
    assert len(test) >= 60 and protocol.episode_set("test").episodes >= 2


def test_no_development_set_shares_a_dynamics_class_with_the_test_set(protocol):
    test = {dynamics_signature(a) for a in protocol.assemblies("test")}
    for name in ("validation", "tuning"):
        assert not test & {dynamics_signature(a) for a in protocol.assemblies(name)}


def test_strata_hold_distinct_dynamics_classes_while_the_split_has_them(protocol):
    asms = protocol.assemblies("test")
    for n in protocol.module_counts:
        stratum = [a for a in asms if a.n_modules == n]
        classes = {dynamics_signature(a) for a in stratum}
        if len(classes) < len(stratum):  # the split ran out of classes: only the small strata (2, 3 modules)
            assert n <= 3
            found = held_out_assemblies("test", protocol.episode_set("test").seed, (n,), len(stratum), repeat=False)
            assert {dynamics_signature(a) for a in found} == classes
        else:
            assert len(classes) == len(stratum)


def test_draws_are_deterministic_and_seeds_follow_the_documented_rule(protocol):
    s = protocol.episode_set("test")
    again = held_out_assemblies("test", s.seed, protocol.module_counts, s.assemblies_per_count)
    assert [a.to_json() for a in again] == [a.to_json() for a in protocol.assemblies("test")]
    assert protocol.episode_seed("test", 3, 1) == s.seed + 3001


def test_bad_protocol_files_name_the_field(tmp_path):
    doc = yaml.safe_load(DEFAULT_PROTOCOL.read_text())
    cases = [
        (lambda d: d["sets"]["test"].update(split="train"), "test must use the test split"),
        (lambda d: d["sets"]["validation"].update(episodes=0), "at least 1"),
        (lambda d: d.update(module_counts=[1, 2]), "module_counts"),
        (lambda d: d["sets"].pop("tuning"), "missing required key 'tuning'"),
        (lambda d: d.update(colour="red"), "unknown key 'colour'"),
    ]
    for change, pattern in cases:
        d = yaml.safe_load(yaml.safe_dump(doc))
        change(d)
        with pytest.raises(ConfigError, match=pattern):
            Protocol.from_dict(d)
    with pytest.raises(ValueError, match="set"):
        default_protocol().assemblies("holdout")
    assert dataclasses.replace(default_protocol(), module_counts=(2,)).n_modules == (2, 2)
