"""Reporting of m2r compare: how gains read, which gains are reported, which gain set each method runs with."""

import json

import numpy as np


def test_gain_text_switches_to_an_error_ratio_past_minus_100_percent():
    from m2r_gym.evaluation.report import gain_text

    assert gain_text(0.123, 0.05, 0.2) == ("+12.3 %", "+5.0 … +20.0 %")
    assert gain_text(-0.5, -0.7, -0.3) == ("-50.0 %", "-70.0 … -30.0 %")
    # error ratio = 1 − gain: a gain of −99 is 100× the reference's error
    assert gain_text(-99.0, -199.0, -49.0) == ("100× the error", "50× … 200×")


def test_gain_pairs_compare_learned_methods_with_the_best_and_the_adaptive_controller():
    from m2r_gym.evaluation.methods import best_analytic, tracking_pairs

    best = best_analytic()  # the tuning set's best analytic controller, the first reference of a learned method
    methods = tuple(dict.fromkeys((best, "pd", "adaptive", "pd_paper", "residual_rl")))
    pairs = tracking_pairs(methods, {})
    assert pairs[0] == ("residual_rl", best) and ("residual_rl", "adaptive") in pairs
    assert ("adaptive", "pd") in pairs and ("adaptive", "pd_paper") in pairs and ("pd", "adaptive") not in pairs
    # the adaptive controller tuned with the hardware on is a reference of every learned method when compared
    realism = ("adaptive", "adaptive_realism", "residual_rl")
    assert tracking_pairs(realism, {})[-3:] == [("residual_rl", "adaptive"), ("residual_rl", "adaptive_realism"),
                                                ("adaptive", "adaptive_realism")]  # fmt: skip
    assert tracking_pairs(("pd_realism", "adaptive_realism"), {}) == [("adaptive_realism", "pd_realism")]


def test_the_best_analytic_method_comes_from_the_gain_set_being_compared():
    from m2r_gym.control import CONTROLLERS, controller_config
    from m2r_gym.evaluation.methods import best_analytic

    cases = (("tuned", ("pd", "adaptive"), ""), ("tuned_realism", ("pd_realism",), "_realism"))
    for gain_set, methods, suffix in cases:
        studies = controller_config(gain_set).study
        want = min(CONTROLLERS, key=lambda c: studies[c]["rms_error"])
        assert best_analytic(methods) == want + suffix


def test_a_method_name_says_its_gain_set():
    from m2r_gym.evaluation.methods import TRACK_METHODS as METHODS
    from m2r_gym.evaluation.methods import analytic_controller

    assert analytic_controller("pd") == ("pd", "tuned")
    assert analytic_controller("adaptive_model_free_paper") == ("adaptive_model_free", "paper")
    assert analytic_controller("computed_torque_realism") == ("computed_torque", "tuned_realism")
    assert {"adaptive_realism", "pd_paper", "residual_rl"} <= set(METHODS)


def test_episodes_json_names_the_shipped_agents_relative_to_the_repository(tmp_path):
    """Every clone writes the same episodes.json for the shipped agents; other folders stay as given."""
    from m2r_gym.experiments.compare import agent_label
    from m2r_gym.learning.agent import DEFAULT_AGENTS
    from m2r_gym.util.resources import checkout

    REPO = checkout()

    assert agent_label(DEFAULT_AGENTS["residual_rl"]) == "m2r_gym/agents/track_residual_ppo"
    assert agent_label(REPO / "m2r_gym" / "agents" / "x") == "m2r_gym/agents/x"
    assert agent_label(tmp_path / "run") == str(tmp_path / "run")


class _ZeroResidual:
    """A residual agent that always acts 0, with a shipped agent's run (so its base's gain set)."""

    residual, any_size = True, True

    def __init__(self, run: dict) -> None:
        self.run = run

    def reset(self) -> None:
        pass

    def env_options(self) -> dict:
        return {}

    def predict(self, obs):
        return np.zeros_like(obs["mask"])


def test_a_residual_agent_runs_over_the_gains_it_trained_over():
    """The shipped realism agent trained over the adaptive controller tuned with the hardware on: compare's
    residual_rl runs it over those gains (a zero residual is adaptive_realism, not the ideal plant's adaptive)."""
    from m2r_gym.evaluation.protocol import default_protocol
    from m2r_gym.evaluation.tasks import TRACK, run_method
    from m2r_gym.util.resources import checkout

    REPO = checkout()

    run = json.loads((REPO / "m2r_gym" / "agents" / "track_residual_realism_tuned_ppo" / "run.json").read_text())
    assert run["env_kwargs"]["controller_gains"] == "tuned_realism" and run["env_kwargs"]["realism"] == "paper"
    p = default_protocol()
    asm = p.assemblies("tuning")[-1:]
    args = (asm, [[3]], 1.0, p.n_modules)

    def error(method, agent=None):
        return run_method(TRACK, method, *args, agent, {"realism": "paper"})[0][0].rms_error

    zero = error("residual_rl", _ZeroResidual(run))
    assert zero == error("adaptive_realism") != error("adaptive")
