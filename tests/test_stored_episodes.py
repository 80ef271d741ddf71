"""The evaluation reproduces the stored figures bit for bit: a sample of the episodes in
``docs/figures/compare/episodes.json`` (Track-v0), ``docs/figures/locomotion/episodes.json`` (Locomotion-v0)
and the figures of the conditions (events, the hardware), re-run through today's evaluation with the shipped
agents, must give the stored
numbers exactly. The stored files are the reference: they were written by earlier versions of the
code, so a refactor that changes any episode fails here."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from m2r_gym import Assembly
from m2r_gym.control.cpg import ModuleGait
from m2r_gym.evaluation import tasks
from m2r_gym.evaluation.tasks import run_method
from m2r_gym.experiments.compare import zero_residual
from m2r_gym.learning.agent import ZERO_RESIDUAL, Agent, ZeroResidual

FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"
ROOT = FIGURES.parents[1]


def stored(name: str) -> dict:
    return json.loads((FIGURES / name / "episodes.json").read_text())


def agent(doc: dict, method: str) -> Agent | ZeroResidual | None:
    """The stored agent of a learned method (``cpg_distilled``'s entry is the gait student, not an agent; the zero
    residual, where no agent passed the default rule, over the condition's baseline)."""
    learned = tasks.task(doc.get("env", tasks.TRACK)).learned
    if method not in learned:
        return None
    if doc["agents"][method] == ZERO_RESIDUAL:
        return zero_residual({"realism": doc["realism"]} if doc.get("realism") else {})
    return Agent.load(ROOT / doc["agents"][method])


def rerun(doc: dict, env: str, method: str, a: int, own: dict | None = None, overrides: dict | None = None):
    """The first stored episode of ``method`` on assembly ``a``, run again (``own``: the assembly's own options;
    ``overrides``: the condition)."""
    sizes = [x["n_modules"] for x in doc["assemblies"]]
    asm, seed = Assembly.from_dict(doc["assemblies"][a]), doc["seeds"][a][0]
    return run_method(env, method, [asm], [[seed]], doc["episode_seconds"], (min(sizes), max(sizes)),
                      agent(doc, method), overrides, None if own is None else [own])[0][0]  # fmt: skip


# (method, assembly index): the analytic controllers with both gain sets and both agents, small and large assemblies
TRACK = [("adaptive", 0), ("pd_paper", 59), ("residual_rl", 1), ("pure_rl", 58)]


@pytest.mark.parametrize(("method", "a"), TRACK)
def test_track_episodes_match_the_stored_figure(method, a):
    doc = stored("compare")
    episode = rerun(doc, tasks.TRACK, method, a)
    assert episode.rms_error == doc["rms_error"][method][a][0]


# the one-for-all gait, a searched per-module gait (stored), the student's gait, and the agents over the gait
LOCOMOTION = [("cpg", 0), ("cpg_cmaes_modules", 35), ("cpg_distilled", 7), ("residual_rl", 12), ("gait_rl", 20)]


@pytest.mark.parametrize(("method", "a"), LOCOMOTION)
def test_locomotion_episodes_match_the_stored_figure(method, a):
    doc = stored("locomotion")
    own = {"gait": ModuleGait.from_dict(doc["gaits"][method][a])} if method in doc["gaits"] else None
    episode = rerun(doc, tasks.LOCOMOTION, method, a, own)
    assert episode.forward_speed == doc["forward_speed"][method][a][0]
    assert episode.flipped == doc["flipped"][method][a][0]


def test_the_gait_student_predicts_the_stored_gaits():
    from m2r_gym.learning.gait_student import GaitStudent

    doc = stored("locomotion")
    student = GaitStudent.load(ROOT / doc["agents"]["cpg_distilled"])
    for a in (0, 17, 35):
        gait = student.gait_for(Assembly.from_dict(doc["assemblies"][a]))
        assert gait == ModuleGait.from_dict(doc["gaits"]["cpg_distilled"][a])


# the conditions: joint events (the Transformer agent), the paper's hardware (with the ideal-plant agents, the
# gains tuned on it and the agent trained over those), the hardware under Locomotion-v0, payload and actuated
# events with the events agent: every shipped agent whose episodes are stored (track_residual_realism_ppo's are
# not: its figure kept only the tables)
CONDITIONS = [("compare_joint_events", "adaptive", 3), ("compare_joint_events", "residual_rl", 40),
              ("compare_realism", "adaptive", 5), ("compare_realism", "residual_rl", 30),
              ("compare_realism_tuned", "adaptive_realism", 50), ("locomotion_realism", "cpg", 9),
              ("locomotion_realism", "residual_rl", 25), ("headroom/realism", "residual_rl", 44),
              ("headroom/events_agent", "residual_rl", 12)]  # fmt: skip


@pytest.mark.parametrize(("figure", "method", "a"), CONDITIONS)
def test_episodes_under_a_condition_match_the_stored_figure(figure, method, a):
    doc = stored(figure)
    env = doc.get("env", tasks.TRACK)
    overrides = {"realism": doc["realism"]} if doc.get("realism") else {}
    if doc.get("reconfigure_prob"):
        overrides |= {"reconfigure_prob": doc["reconfigure_prob"], "reconfigure_kinds": tuple(doc["reconfigure_kinds"])}
    episode = rerun(doc, env, method, a, overrides=overrides)
    metric = tasks.task(env).metric
    assert getattr(episode, metric) == doc[metric][method][a][0]
