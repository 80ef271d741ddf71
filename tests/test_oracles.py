"""Track-v0's oracle bounds in m2r compare: adaptive_oracle_gains (gains tuned per evaluated assembly on its own
search episodes) and adaptive_informed (told the attached modules' true masses at each event)."""

import json

import numpy as np
import pytest

from m2r_gym.experiments.preparation import Budgets

pytest.importorskip("optuna")
pytest.importorskip("rliable")


def tiny_protocol():
    """Protocol v2 on 1 test assembly of 2 and of 4 modules, 1 s episodes."""
    import dataclasses

    from m2r_gym.evaluation.protocol import EpisodeSet, default_protocol

    p = default_protocol()
    sets = {**p.sets, "test": EpisodeSet("test", "test", 5099, 1, 1)}
    return dataclasses.replace(p, module_counts=(2, 4), episode_seconds=1.0, sets=sets,
                               bootstrap={**p.bootstrap, "reps": 200})  # fmt: skip


def test_oracles_run_in_compare_and_report_their_headroom(tmp_path):
    from m2r_gym.experiments.compare import compare

    methods = ("adaptive", "adaptive_informed", "adaptive_oracle_gains")
    compare(tmp_path, methods=methods, protocol=tiny_protocol(), budgets=Budgets(oracle_trials=1), progress=False)
    meta = json.loads((tmp_path / "episodes.json").read_text())
    errors = {m: np.array(meta["rms_error"][m]) for m in methods}
    # one trial is trial 0, the shipped gains; no events: nothing to be told. Both bounds are then the adaptive law
    np.testing.assert_array_equal(errors["adaptive_oracle_gains"], errors["adaptive"])
    np.testing.assert_array_equal(errors["adaptive_informed"], errors["adaptive"])
    assert len(meta["oracle_gains"]) == 2 and meta["oracle_gains"][0]["study"]["trials"] == 1
    assert meta["oracle_gains"][0]["study"]["episodes"] == 4
    pairs = (tmp_path / "gains.csv").read_text()
    assert "adaptive_oracle_gains,adaptive," in pairs and "adaptive_informed,adaptive," in pairs


def test_oracle_gains_are_tuned_on_the_assembly_and_never_worse_there(tmp_path):
    """On the assembly's own search episodes (run again here, independently of the study) the tuned gains do no
    worse than the shipped ones (trial 0), which is what makes them a bound; the study reports that error."""
    from m2r_gym.control import controller_config
    from m2r_gym.evaluation.protocol import SEARCH_SEED
    from m2r_gym.evaluation.tasks import TRACK, run_episode
    from m2r_gym.search.tune import tune_for_assembly

    p = tiny_protocol()
    asm = p.assemblies("test")[1]
    gains, study = tune_for_assembly(asm, p.episode_seconds, p.n_modules, trials=6, episodes=2)

    def error(config) -> float:
        options = {"base_controller": "adaptive", "controller_gains": config}
        return float(np.mean([run_episode(TRACK, asm, SEARCH_SEED + k, p.episode_seconds, p.n_modules,
                                          options).rms_error for k in range(2)]))  # fmt: skip

    tuned, shipped = error(gains), error(controller_config("tuned"))
    assert tuned <= shipped and study["trials"] == 6
    assert tuned == pytest.approx(study["rms_error"], rel=1e-12) and shipped == pytest.approx(study["start_rms_error"])


def test_search_seeds_are_never_evaluated():
    from m2r_gym.evaluation.protocol import PROTOCOLS, SEARCH_SEED, default_protocol
    from m2r_gym.search.tune import ORACLE_EPISODES

    search = set(range(SEARCH_SEED, SEARCH_SEED + ORACLE_EPISODES))
    for env in PROTOCOLS:
        p = default_protocol(env)
        for name in p.sets:
            assert not search & {s for row in p.seeds(name) for s in row}


def test_oracle_input_errors_are_one_line(tmp_path):
    from m2r_gym.evaluation.tasks import TRACK, run_method
    from m2r_gym.experiments.compare import compare

    with pytest.raises(ValueError, match="oracle_trials: expected at least 1"):
        compare(tmp_path, methods=("adaptive_oracle_gains",), protocol=tiny_protocol(),
                budgets=Budgets(oracle_trials=0), progress=False)  # fmt: skip
    with pytest.raises(ValueError, match="adaptive_oracle_gains: needs options of each assembly's own"):
        run_method(TRACK, "adaptive_oracle_gains", tiny_protocol().assemblies("test"), [[1], [2]], 0.1, (2, 4))


def test_with_events_the_informed_bound_and_the_post_event_gains_are_reported(tmp_path):
    from m2r_gym.experiments.compare import compare

    compare(tmp_path, methods=("adaptive", "adaptive_informed"), protocol=tiny_protocol(), progress=False,
            overrides={"reconfigure_prob": 0.2, "reconfigure_kinds": ("payload", "actuated")})  # fmt: skip
    meta = json.loads((tmp_path / "episodes.json").read_text())
    assert min(min(row) for row in meta["events"]["adaptive_informed"]) > 0  # every episode met events
    assert meta["events"]["adaptive_informed"] == meta["events"]["adaptive"]  # the same schedule
    assert meta["rms_error"]["adaptive_informed"] != meta["rms_error"]["adaptive"]  # told the masses: it differs
    post = (tmp_path / "post_event_gains.csv").read_text().splitlines()
    assert post[0] == "method,reference,gain_mean,ci_low,ci_high" and post[1].startswith("adaptive_informed,adaptive,")
    text = (tmp_path / "results.md").read_text()
    assert "The same gains on the RMS error in the 1 s after each event" in text
    assert "- adaptive_informed: " in text.split("Headroom:")[1]


def test_headroom_fractions_divide_the_gains_and_need_a_shown_headroom():
    from m2r_gym.evaluation.report import headroom_lines

    rows = [{"method": "oracle_a", "reference": "base", "gain_mean": 0.20, "ci_low": 0.10, "ci_high": 0.30},
            {"method": "oracle_b", "reference": "base", "gain_mean": 0.01, "ci_low": -0.02, "ci_high": 0.04},
            {"method": "learner", "reference": "base", "gain_mean": 0.05, "ci_low": 0.01, "ci_high": 0.09},
            {"method": "learner", "reference": "other", "gain_mean": 0.50, "ci_low": 0.4, "ci_high": 0.6}]  # fmt: skip
    lines = headroom_lines(rows, ["oracle_a", "oracle_b"], "base")
    assert lines[0].startswith("oracle_a: headroom +20.00 % over base")
    assert lines[1] == "learner: 25 % of oracle_a's headroom (+5.00 % of +20.00 %)"
    assert lines[2].startswith("oracle_b: no headroom shown over base") and len(lines) == 3


def test_the_oracle_starts_from_the_conditions_gains_whatever_gains_the_analytic_methods_are_given(tmp_path):
    """``m2r compare --gains FILE`` changes the tuned analytic methods' gains; the per-assembly oracle still starts
    from the condition's shipped set (trial 0), so with one trial it is ``adaptive`` with those, not with FILE."""
    import dataclasses

    from m2r_gym.control import controller_config
    from m2r_gym.experiments.compare import compare
    from m2r_gym.util.resources import CONFIGS

    other = CONFIGS / "tuned_realism_v1.yaml"  # a gains file of m2r tune's, other than the condition's
    methods = ("adaptive", "adaptive_oracle_gains")
    out = tmp_path / "out"
    compare(out, methods=methods, protocol=tiny_protocol(), overrides={"controller_gains": str(other)},
            budgets=Budgets(oracle_trials=1), progress=False)  # fmt: skip
    meta = json.loads((out / "episodes.json").read_text())
    assert meta["oracle_gains"][0]["adaptive"] == dataclasses.asdict(controller_config("tuned").adaptive)
    assert meta["rms_error"]["adaptive"] != meta["rms_error"]["adaptive_oracle_gains"]  # FILE's, not the oracle's
