"""The one evaluation pipeline: every task's description is consistent, and its episode runner measures what a
plain Gymnasium loop over the same env measures."""

import dataclasses

import numpy as np
import pytest

from m2r_gym.envs import LocomotionEnv, ReachEnv, TrackEnv
from m2r_gym.evaluation.protocol import default_protocol
from m2r_gym.evaluation.tasks import LOCOMOTION, REACH, TASKS, TRACK, run_episode, run_method, task


def small(env: str):
    p = default_protocol(env)
    test = dataclasses.replace(p.sets["test"], assemblies_per_count=1, episodes=1)
    lo = min(p.module_counts)
    return dataclasses.replace(p, module_counts=(lo, lo + 1), episode_seconds=1.0, sets={**p.sets, "test": test},
                               bootstrap={**p.bootstrap, "reps": 100})  # fmt: skip


@pytest.mark.parametrize("env", tuple(TASKS))
def test_each_task_is_described_once_and_consistently(env):
    t = TASKS[env]
    assert t.protocol().env == env and gym_id(t.env) == env
    fields = {f.name for f in dataclasses.fields(t.episode)}
    assert t.metric in fields and f"{t.metric}_mean" in t.report.columns
    assert set(t.default_methods) <= set(t.methods) and set(t.learned) <= set(t.methods)
    assert set(t.per_assembly) <= set(t.methods) and set(t.report.per_episode) <= fields
    assert set(t.overrides) <= {f.name for f in dataclasses.fields(t.env.Config)}


def gym_id(env_class) -> str:
    import gymnasium as gym

    return next(
        k
        for k, spec in gym.registry.items()
        if spec.entry_point in (env_class, f"{env_class.__module__}:{env_class.__name__}")
    )


def plain_loop(env) -> list[dict]:
    """The episode as any Gymnasium user would run it: zero actions until terminated or truncated."""
    env.reset(seed=3)
    infos, done = [], False
    while not done:
        _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape, np.float32))
        infos.append(info)
        done = terminated or truncated
    return infos


def test_track_and_reach_records_are_the_plain_loops_numbers():
    asm = default_protocol().assemblies("tuning")[4]
    kw = {"assembly": asm, "split": None, "episode_seconds": 1.0, "max_dof": 5, "max_modules": 6}
    infos = plain_loop(TrackEnv(base_controller="pd", **kw))
    ep = run_episode(TRACK, asm, 3, 1.0, (2, 6), {"base_controller": "pd"})
    assert ep.rms_error == pytest.approx(np.sqrt(np.mean([i["mse_error"] for i in infos])), rel=1e-12)
    assert ep.max_error == max(i["max_error"] for i in infos) and len(ep.errors) == len(infos)
    infos = plain_loop(ReachEnv(**kw))
    ep = run_episode(REACH, asm, 3, 1.0, (2, 6))
    assert ep.final_distance == infos[-1]["distance"] and ep.mean_distance == pytest.approx(
        np.mean([i["distance"] for i in infos]), rel=1e-12)  # fmt: skip


def test_a_locomotion_record_is_the_plain_loops_distance_over_time():
    asm = default_protocol(LOCOMOTION).assemblies("tuning")[2]
    infos = plain_loop(LocomotionEnv(assembly=asm, split=None, episode_seconds=1.0, max_dof=8, max_modules=8))
    ep = run_episode(LOCOMOTION, asm, 3, 1.0, (3, 8))
    assert not ep.flipped and ep.forward_speed == pytest.approx(infos[-1]["distance"] / 1.0, rel=1e-12)
    assert ep.energy == pytest.approx(sum(i["energy"] for i in infos), rel=1e-12)


def test_bad_methods_agents_and_conditions_are_clear_errors():
    asms = default_protocol().assemblies("tuning")[:1]
    with pytest.raises(ValueError, match="method: expected one of .* for m2r_gym/Track-v0, got 'cpg'"):
        run_method(TRACK, "cpg", asms, [[0]], 0.1, (2, 6))
    with pytest.raises(ValueError, match="method 'residual_rl' needs an agent"):
        run_method(TRACK, "residual_rl", asms, [[0]], 0.1, (2, 6))
    with pytest.raises(ValueError, match="cpg_cmaes: needs options of each assembly's own"):
        run_method(LOCOMOTION, "cpg_cmaes", asms, [[0]], 0.1, (2, 6))
    with pytest.raises(ValueError, match="Locomotion-v0: reconfigure_prob cannot be set for every method"):
        TASKS[LOCOMOTION].check_overrides({"reconfigure_prob": 0.1})
    with pytest.raises(ValueError, match="realism"):
        TASKS[TRACK].check_overrides({"realism": "lab"})
    with pytest.raises(ValueError, match="env: expected one of"):
        task("m2r_gym/Walk-v0")


def test_compare_runs_reach_like_every_task(tmp_path):
    pytest.importorskip("rliable")
    import json

    from m2r_gym.experiments.compare import compare, outputs

    p = small(REACH)
    rows = compare(tmp_path, REACH, methods=("pd", "adaptive"), protocol=p, progress=False)
    assert all((tmp_path / name).exists() for name in outputs(REACH))
    direct = run_method(REACH, "pd", p.assemblies("test"), p.seeds("test"), 1.0, p.n_modules)
    assert rows[0]["final_distance_mean"] == pytest.approx(np.mean([e.final_distance for r in direct for e in r]))
    meta = json.loads((tmp_path / "episodes.json").read_text())
    assert meta["env"] == REACH and meta["final_distance"]["pd"] == [[e.final_distance for e in r] for r in direct]
    assert "adaptive vs pd:" in (tmp_path / "results.md").read_text()


def test_a_gains_file_replaces_the_tuned_set_of_the_unsuffixed_methods(tmp_path):
    """``m2r compare --gains FILE`` (``overrides["controller_gains"]``): the methods without a suffix run that
    file's gains: a copy of the shipped tuned set gives the same episodes as the name, the paper's set the
    ``*_paper`` methods' episodes; suffixed methods keep their own sets."""
    import shutil

    from m2r_gym.util.resources import CONFIGS

    copy = tmp_path / "mine.yaml"
    shutil.copy(CONFIGS / "tuned.yaml", copy)
    asms, seeds = default_protocol().assemblies("tuning")[:2], [[1], [2]]

    def errors(method, gains=None):
        overrides = {} if gains is None else {"controller_gains": gains}
        return [
            e.rms_error for r in run_method(TRACK, method, asms, seeds, 0.5, (2, 6), overrides=overrides) for e in r
        ]

    assert errors("pd", str(copy)) == errors("pd") != errors("pd", "paper") == errors("pd_paper")
    assert errors("pd_paper", str(copy)) == errors("pd_paper")
    with pytest.raises(ValueError, match="controller_gains: .*expected one of"):
        TASKS[TRACK].check_overrides({"controller_gains": "mine"})
