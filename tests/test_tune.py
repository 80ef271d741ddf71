"""m2r tune: the same budget and procedure for every controller, the chattering constraint, the output file."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from m2r_gym.control import CONTROLLERS, ControllerConfig, controller_config
from m2r_gym.evaluation.protocol import EpisodeSet, default_protocol
from m2r_gym.evaluation.tasks import TRACK, run_episode
from m2r_gym.search.tune import SPACES, score, tune, tune_controllers, with_gains


@pytest.fixture(scope="module")
def tiny():
    """The protocol with a tuning set of one 2-module and one 3-module assembly, 2 s episodes."""
    p = default_protocol()
    sets = {**p.sets, "tuning": EpisodeSet("tuning", "train", 1717, 1, 1)}
    return dataclasses.replace(p, module_counts=(2, 3), episode_seconds=2.0, sets=sets)


def test_with_gains_changes_only_the_named_controller():
    paper = controller_config("paper")
    cfg = with_gains(paper, "computed_torque", {"kp": 40000.0})
    assert cfg.computed_torque.kp == 40000.0 and cfg.computed_torque.kd == paper.computed_torque.kd
    assert cfg.pd == paper.pd and cfg.adaptive == paper.adaptive
    with pytest.raises(ValueError, match="no gain 'kq'"):
        with_gains(paper, "pd", {"kq": 1.0})


def test_score_is_the_mean_over_the_tuning_episodes_and_flags_chattering(tiny):
    paper = controller_config("paper")
    s = score("pd", paper, tiny)
    options = {"base_controller": "pd", "controller_gains": paper}
    episodes = [run_episode(TRACK, a, tiny.episode_seed("tuning", i, 0), 2.0, tiny.n_modules, options)
                for i, a in enumerate(tiny.assemblies("tuning"))]  # fmt: skip
    assert s.rms_error == pytest.approx(np.mean([ep.rms_error for ep in episodes]), rel=1e-12)
    assert s.feasible()
    # K_D far above M_min/dt makes the 1 kHz loop chatter: the torque rate jumps by orders of magnitude
    loud = score("adaptive", with_gains(paper, "adaptive", {"kd": 10.0}), tiny)
    assert loud.max_torque_rate > 20 * score("adaptive", paper, tiny).max_torque_rate
    assert not loud.feasible()


def test_tune_starts_from_the_paper_gains_keeps_the_best_feasible_trial_and_is_deterministic(tiny, tmp_path):
    cfg, study = tune("pd", trials=4, seed=3, protocol=tiny, progress=False)
    again, study2 = tune("pd", trials=4, seed=3, protocol=tiny, progress=False)
    assert cfg == again and study["rms_error"] == study2["rms_error"]
    assert study["paper_rms_error"] == pytest.approx(score("pd", controller_config("paper"), tiny).rms_error)
    assert study["rms_error"] <= study["paper_rms_error"]  # trial 0 is the paper gain set, and it is feasible
    assert study["rms_error"] == pytest.approx(score("pd", cfg, tiny).rms_error, rel=1e-12)
    for name, (lo, hi, _) in SPACES["pd"].items():
        assert lo <= getattr(cfg.pd, name) <= hi
    with pytest.raises(RuntimeError, match="no feasible trial"):
        tune("pd", trials=2, seed=0, max_torque_rate=0.0, protocol=tiny, progress=False)


def test_tuning_with_the_hardware_on_scores_realism_episodes_and_bounds_chattering_by_the_paper_gains(tiny):
    paper = controller_config("paper")
    ideal, real = score("pd", paper, tiny), score("pd", paper, tiny, realism="paper")
    # the encoders' steps and noise reach the 1 kHz command: the ideal plant's chattering limit would reject all
    assert real.rms_error != ideal.rms_error and real.max_torque_rate > 10 * ideal.max_torque_rate > 0
    cfg, study = tune("pd", trials=3, seed=1, max_torque_rate=None, protocol=tiny, progress=False, realism="paper")
    assert study["realism"] == "paper" and study["paper_rms_error"] == real.rms_error
    assert study["max_torque_rate"] == study["paper_torque_rate"] == real.max_torque_rate
    assert study["torque_rate"] <= study["max_torque_rate"]
    assert score("pd", cfg, tiny, realism="paper").rms_error == study["rms_error"] <= real.rms_error


def test_with_the_hardware_on_an_adaptive_law_tunes_its_lead_over_its_tuned_gains(tiny):
    """Two studies with the same budget: the five gains, then the lead alone over them (trial 0: no lead); the
    study's error is the lead's, what the returned gains score, never worse than without the lead."""
    cfg, study = tune("adaptive", trials=3, seed=1, max_torque_rate=None, protocol=tiny, progress=False,
                      realism="paper")  # fmt: skip
    lead = study["lead_study"]
    assert lead["trials"] == study["trials"] == 3 and set(lead["searched"]) == {"lead"}
    no_lead = dataclasses.replace(cfg, adaptive=dataclasses.replace(cfg.adaptive, lead=0.0))
    assert score("adaptive", no_lead, tiny, realism="paper").rms_error == lead["no_lead_rms_error"]
    assert score("adaptive", cfg, tiny, realism="paper").rms_error == study["rms_error"] == lead["rms_error"]
    assert study["rms_error"] <= lead["no_lead_rms_error"] and 0.0 <= cfg.adaptive.lead <= 0.005
    _, ideal = tune("adaptive", trials=2, seed=1, protocol=tiny, progress=False)
    assert "lead_study" not in ideal  # the ideal plant has no delay to lead


def test_every_controller_gets_the_same_budget_and_the_file_loads(tiny, tmp_path):
    out = tmp_path / "tuned.yaml"
    studies = tune_controllers(CONTROLLERS, out, trials=2, seed=5, protocol=tiny, progress=False)
    assert {(s["trials"], s["seed"], s["sampler"], s["max_torque_rate"]) for s in studies.values()} == {
        (2, 5, "optuna TPESampler", 50.0)}  # fmt: skip
    cfg = ControllerConfig.from_yaml(out)
    assert set(cfg.study) == set(CONTROLLERS)
    for name in CONTROLLERS:  # the file holds each study's best gains
        assert score(name, cfg, tiny).rms_error == pytest.approx(studies[name]["rms_error"], rel=1e-12)
    # tuning one controller again keeps the others
    tune_controllers(("pd",), out, trials=1, seed=6, protocol=tiny, progress=False)
    kept = ControllerConfig.from_yaml(out)
    assert kept.adaptive == cfg.adaptive and kept.study["pd"]["seed"] == 6 and kept.study["adaptive"]["seed"] == 5


def test_the_shipped_tuned_gains_came_from_one_budget_for_all():
    tuned = controller_config("tuned")
    studies = [tuned.study[name] for name in CONTROLLERS]
    assert len({(s["trials"], s["seed"], s["startup_trials"], s["max_torque_rate"]) for s in studies}) == 1
    for name in CONTROLLERS:
        s = tuned.study[name]
        assert s["feasible"] >= 1 and s["torque_rate"] <= s["max_torque_rate"]
        for gain, (lo, hi, _) in SPACES[name].items():
            assert lo <= getattr(tuned.gains(name), gain) <= hi


def test_the_shipped_realism_gains_came_from_one_budget_for_all_with_the_preset_on():
    tuned, ideal = controller_config("tuned_realism"), controller_config("tuned")
    budgets = {(s["trials"], s["seed"], s["startup_trials"]) for s in (*tuned.study.values(), *ideal.study.values())}
    assert len(budgets) == 1 and set(tuned.study) == set(CONTROLLERS)  # the same budget as the ideal plant's
    for name in CONTROLLERS:
        s = tuned.study[name]
        assert s["realism"] == "paper" and s["max_torque_rate"] == s["paper_torque_rate"]  # the paper gains' rate
        assert s["feasible"] >= 1 and s["torque_rate"] <= s["max_torque_rate"]
        assert s["rms_error"] <= s["paper_rms_error"]
        for gain, (lo, hi, _) in SPACES[name].items():
            assert lo <= getattr(tuned.gains(name), gain) <= hi
