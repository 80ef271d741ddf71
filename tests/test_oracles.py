"""Track-v0's oracle bounds in m2r compare: adaptive_oracle_gains (gains tuned per evaluated assembly on its own
search episodes) and adaptive_informed (told the attached modules' true masses at each event)."""

import json

import numpy as np
import pytest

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
    from m2r_gym.compare import compare

    methods = ("adaptive", "adaptive_informed", "adaptive_oracle_gains")
    compare(tmp_path, methods=methods, protocol=tiny_protocol(), progress=False, oracle_trials=1)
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
    """More trials move the gains; on the assembly's own search episodes the tuned gains do no worse than the
    shipped ones (trial 0), which is what makes them a bound."""
    from m2r_gym.control import controller_config
    from m2r_gym.tune import tune_for_assembly

    p = tiny_protocol()
    asm = p.assemblies("test")[1]
    gains, study = tune_for_assembly(asm, p.episode_seconds, p.n_modules, trials=6, episodes=2)
    assert study["rms_error"] <= study["start_rms_error"] and study["trials"] == 6
    shipped = controller_config("tuned").adaptive
    if study["best_trial"] > 0:
        assert gains.adaptive != shipped
    else:
        assert gains.adaptive == shipped


def test_search_seeds_are_never_evaluated():
    from m2r_gym.evaluation.protocol import PROTOCOLS, SEARCH_SEED, default_protocol
    from m2r_gym.tune import ORACLE_EPISODES

    search = set(range(SEARCH_SEED, SEARCH_SEED + ORACLE_EPISODES))
    for env in PROTOCOLS:
        p = default_protocol(env)
        for name in p.sets:
            assert not search & {s for row in p.seeds(name) for s in row}


def test_oracle_input_errors_are_one_line(tmp_path):
    from m2r_gym.compare import compare
    from m2r_gym.evaluation.episodes import run_method

    with pytest.raises(ValueError, match="oracle_trials: expected at least 1"):
        compare(tmp_path, methods=("adaptive_oracle_gains",), protocol=tiny_protocol(), progress=False,
                oracle_trials=0)  # fmt: skip
    with pytest.raises(ValueError, match="adaptive_oracle_gains: needs oracle_gains"):
        run_method("adaptive_oracle_gains", tiny_protocol().assemblies("test"), [[1], [2]], 0.1, (2, 4))
