"""The trial budget on Locomotion-v0 (m2r compare --trials): K trial episodes on the evaluated assembly, then one
gait, scored by the evaluation episodes. Checked against episodes run here directly."""

import dataclasses
import json

import numpy as np
import pytest

from m2r_gym.control.cpg import CPG
from m2r_gym.dynamics.classes import dynamics_signature
from m2r_gym.evaluation.protocol import PROTOCOLS, SEARCH_SEED, Protocol
from m2r_gym.evaluation.tasks import LOCOMOTION, run_episode
from m2r_gym.search import experts, trials
from m2r_gym.util.resources import CONFIGS

pytest.importorskip("cma")


def small(p: Protocol, per_count: int = 1):
    s = dataclasses.replace(p.sets["validation"], assemblies_per_count=per_count, episodes=1)
    return dataclasses.replace(p, module_counts=(3, 4), episode_seconds=1.0, sets={**p.sets, "validation": s},
                               bootstrap={**p.bootstrap, "reps": 100})  # fmt: skip


def test_trial_seeds_are_no_evaluations_nor_any_searchs():
    used = set(range(trials.TRIAL_SEED, trials.TRIAL_SEED + trials.MAX_TRIALS))
    for path in [*PROTOCOLS.values(), CONFIGS / "protocol_locomotion_v1.yaml"]:
        p = Protocol.from_yaml(path)
        for name in p.sets:
            assert not used & {s for row in p.seeds(name) for s in row}
    assert max(SEARCH_SEED + 1000, experts.LIBRARY_SEED + 10_000) < trials.TRIAL_SEED


def test_a_run_commits_to_the_fastest_of_its_first_k_trials_and_its_trials_are_real_episodes():
    asm = Protocol.from_yaml(PROTOCOLS[LOCOMOTION]).assemblies("tuning")[3]
    run = trials.trial_method("trials_random", 4, 1.0, (3, 8))(asm)
    assert len(run.gaits) == len(run.speeds) == 4 and run.choice(0) == run.start == CPG.from_yaml().for_assembly(asm)
    for k in range(1, 5):
        assert run.choice(k) == run.gaits[int(np.argmax(run.speeds[:k]))]
    again = [run_episode(LOCOMOTION, asm, trials.TRIAL_SEED + k, 1.0, (3, 8), {"gait": g}).forward_speed
             for k, g in enumerate(run.gaits)]  # fmt: skip
    assert again == list(run.speeds)
    with pytest.raises(ValueError, match="5 asked, 4 run"):
        run.choice(5)
    cold = trials.trial_method("trials_cmaes", 3, 1.0, (3, 8))(asm)
    assert cold.gaits[0] == cold.start  # the CMA-ES's mean is its first trial


def test_the_repertoire_is_the_librarys_order_without_the_assemblys_own_class():
    library = experts.read_library(experts.EXPERTS)
    asm = next(e.assembly for e in library if e.assembly.n_modules == 4)  # an assembly whose expert is there
    gaits = trials.repertoire_for(asm, library)
    others = [e for e in library if e.assembly.n_modules == 4 and dynamics_signature(e.assembly) !=
              dynamics_signature(asm)]  # fmt: skip
    assert gaits == [experts.transferred_gait(e, asm) for e in others] and len(gaits) == len(others) > 10


def test_compare_with_trial_budgets_writes_the_curve_and_its_k0_is_the_start_gait(tmp_path):
    pytest.importorskip("rliable")
    from m2r_gym.experiments.compare import compare
    from m2r_gym.experiments.preparation import Budgets

    p = small(Protocol.from_yaml(PROTOCOLS[LOCOMOTION]))
    methods = ("cpg", "trials_random", "trials_repertoire", "trials_cmaes")
    compare(tmp_path, LOCOMOTION, methods=methods, protocol=p, budgets=Budgets(trials=(0, 1, 3)),
            episode_set="validation", progress=False)  # fmt: skip
    meta = json.loads((tmp_path / "episodes.json").read_text())
    speeds = meta["forward_speed"]
    assert set(speeds) == {"cpg", *(f"{m}@{k}" for m in methods[1:] for k in (0, 1, 3))}
    for m in methods[1:]:  # no trial: the one-for-all gait
        assert speeds[f"{m}@0"] == speeds["cpg"]
    runs = meta["trials"]["trials_random"]
    assert meta["trial_budgets"] == [0, 1, 3] and all(len(r["speeds"]) == 3 for r in runs)
    assert (tmp_path / "trials.png").exists() and "## Trials on the evaluated assembly" in (
        tmp_path / "results.md").read_text()  # fmt: skip
    rows = (tmp_path / "trials.csv").read_text().splitlines()
    assert rows[0].startswith("method,trials,forward_speed_mean") and len(rows) == 1 + 3 * 3
    summary = (tmp_path / "trials_summary.csv").read_text().splitlines()
    assert len(summary) == 1 + 3 and summary[1].split(",")[1] == "1"  # the summary budgets that were run


def test_trial_methods_need_budgets_and_budgets_need_locomotion(capsys):
    from m2r_gym.cli import main
    from m2r_gym.experiments.compare import compare

    with pytest.raises(ValueError, match="trials_random: a trial method needs trial budgets"):
        compare("unused", LOCOMOTION, methods=("trials_random",), progress=False)
    assert main(["compare", "--trials", "4"]) == 2
    assert "--trials: trial episodes on the assembly are Locomotion-v0's" in capsys.readouterr().err


def test_the_gp_posterior_is_the_closed_form_one_with_one_observation():
    from m2r_gym.search import ite

    rng = np.random.default_rng(0)
    x, x1, y1 = rng.uniform(0, 1, (5, 3)), rng.uniform(0, 1, (1, 3)), np.array([0.07])
    r = np.linalg.norm(x - x1, axis=1) / 0.4  # Matérn 5/2 by hand
    k = 0.1**2 * (1 + np.sqrt(5) * r + 5 * r**2 / 3) * np.exp(-np.sqrt(5) * r)
    mean, sd = ite.posterior(x, x1, y1, length=0.4, signal=0.1, noise=0.03)
    np.testing.assert_allclose(mean, k / (0.1**2 + 0.03**2) * y1[0], rtol=1e-12)
    np.testing.assert_allclose(sd**2, 0.1**2 - k**2 / (0.1**2 + 0.03**2), rtol=1e-12)
    far, _ = ite.posterior(x + 100.0, x1, y1, 0.4)
    assert np.allclose(far, 0.0)  # far from every observation: the prior


def test_ite_tries_the_best_prior_first_never_twice_and_learns_from_a_trial():
    from m2r_gym.search import ite

    points = np.array([[0.0, 0.0], [0.05, 0.0], [1.0, 1.0]])
    gaits = ["a", "a_twin", "b"]  # stand-ins: the proposer only passes them through
    proposer = ite.ite(gaits, [0.3, 0.29, 0.2], points)
    assert next(proposer) == "a"  # the largest prior, nothing observed yet
    assert proposer.send(0.0) == "b"  # "a" was slow: its twin next to it is now expected slow too
    assert proposer.send(0.2) == "a_twin"
    with pytest.raises(StopIteration):
        proposer.send(0.1)


def test_ite_commits_zero_shot_to_its_priors_pick_and_tries_it_first():
    library = experts.read_library(experts.EXPERTS)
    asm = Protocol.from_yaml(PROTOCOLS[LOCOMOTION]).assemblies("tuning")[12]
    run = trials.trial_method("trials_ite", 2, 1.0, (3, 8), library=library)(asm)
    others = [e for e in library if e.assembly.n_modules == asm.n_modules and dynamics_signature(e.assembly) !=
              dynamics_signature(asm)]  # fmt: skip
    best = max(others, key=lambda e: e.speed)
    assert run.choice(0) == run.gaits[0] == experts.transferred_gait(best, asm)
