"""The expert library (m2r experts): its draw, resumable JSON Lines file, strict reading and the per-module
gait search behind it."""

import json

import numpy as np
import pytest

from m2r_gym.cli import main
from m2r_gym.control.cpg import CPG, ModuleGait
from m2r_gym.dynamics.classes import dynamics_signature, split_of
from m2r_gym.evaluation.protocol import default_protocol
from m2r_gym.evaluation.tasks import LOCOMOTION, run_episode
from m2r_gym.robot.params import ConfigError
from m2r_gym.search import experts
from m2r_gym.search.gait import module_gait_of, module_x0, search_module_gait

BUDGET = 2  # the shipped gait and one CMA-ES sample per assembly: the file's mechanics, not the search's quality


def test_the_draw_is_stratified_unseen_and_grows_by_prefix():
    drawn = experts.library_assemblies(14)
    counts = default_protocol(experts.ENV).module_counts
    assert [a.n_modules for a in drawn] == [counts[k % len(counts)] for k in range(14)]  # the counts take turns
    assert all(split_of(a) == "train" for a in drawn)
    classes = [dynamics_signature(a) for a in drawn]
    assert len(set(classes)) == len(classes)  # distinct dynamics classes
    protocol = default_protocol(experts.ENV)
    held = {dynamics_signature(a) for name in ("validation", "tuning") for a in protocol.assemblies(name)}
    assert held and not held & set(classes)  # no class of the validation or tuning sets
    assert experts.library_assemblies(5) == drawn[:5]


def test_a_library_is_appended_to_resumed_and_read_back(tmp_path, monkeypatch):
    path = tmp_path / "lib.jsonl"
    built = experts.build_library(path, 2, BUDGET)
    assert len(path.read_text().splitlines()) == 2
    first = path.read_text()
    searched = []
    search = experts._search
    monkeypatch.setattr(experts, "_search", lambda job: searched.append(job) or search(job))
    grown = experts.build_library(path, 3, BUDGET)  # a rerun searches only the assembly it lacks
    assert len(searched) == 1 and path.read_text().startswith(first)
    assert [e.assembly for e in grown] == experts.library_assemblies(3)
    assert grown[:2] == built
    # each line is the assembly's search: the gait's speed on the library's search episode is the line's
    e = grown[2]
    episode = run_episode(LOCOMOTION, e.assembly, experts.LIBRARY_SEED, 10.0,
                          default_protocol(experts.ENV).n_modules, {"gait": e.gait})  # fmt: skip
    assert episode.forward_speed == pytest.approx(e.speed, abs=1e-12)
    assert e.speed >= e.cpg_speed  # the search starts from the one-for-all gait
    # every evaluation of the search is kept: the start, then CMA-ES's; the best one is the expert's gait
    assert len(e.evaluations) == BUDGET and e.evaluations[0][1] == e.cpg_speed
    assert max(v for _, v in e.evaluations) == e.speed
    best = max(e.evaluations, key=lambda xv: xv[1])[0]
    assert np.allclose(module_x0(e.gait), best, atol=1e-6)
    again = run_episode(LOCOMOTION, e.assembly, experts.LIBRARY_SEED, 10.0, default_protocol(experts.ENV).n_modules,
                        {"gait": module_gait_of(np.array(e.evaluations[1][0]), e.gait.ramp_seconds)})  # fmt: skip
    assert again.forward_speed == pytest.approx(e.evaluations[1][1], abs=1e-6)  # a stored point is its gait
    doc = json.loads(path.read_text().splitlines()[2])
    assert doc["dynamics_class"] == dynamics_signature(e.assembly) and doc["budget"] == BUDGET
    # a crash mid-write leaves an unfinished last line: the rerun drops it and searches that assembly again
    path.write_text(path.read_text() + path.read_text().splitlines()[0][:40])
    searched.clear()
    assert experts.build_library(path, 3, BUDGET) == grown and not searched


def test_a_corrupt_or_foreign_line_is_an_error_naming_it(tmp_path, capsys):
    path = tmp_path / "lib.jsonl"
    experts.build_library(path, 1, BUDGET)
    line = path.read_text()
    for bad, match in [("{not json\n", "line 2: malformed JSON"),
                       (line.replace('"speed"', '"sped"'), "line 2: unknown key 'sped'"),
                       (line.replace(experts.FORMAT, "other/1"), "line 2: format 'other/1'"),
                       (line.replace('"amplitudes": [', '"amplitudes": [9.0, '), "line 2.gait")]:  # fmt: skip
        path.write_text(line + bad)
        with pytest.raises(ConfigError, match=match):
            experts.read_library(path)
    path.write_text(line)
    with pytest.raises(ConfigError, match=r"line 1: a library of other settings \({'budget': 2}"):
        experts.build_library(path, 2, BUDGET + 1)
    assert main(["experts", "--assemblies", "2", "--budget", "3", "--out", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "line 1: a library of other settings" in err
    assert main(["experts", "--env", "m2r_gym/Track-v0", "--out", str(path)]) == 2
    assert "--env" in capsys.readouterr().err


def test_module_gait_search_is_reproducible_and_never_worse_than_its_start():
    asm = default_protocol(experts.ENV).assemblies("tuning")[4]
    kw = {"budget": 6, "episode_seconds": 2.0}
    gait, summary = search_module_gait(asm, **kw)
    assert isinstance(gait, ModuleGait) and gait.n_modules == asm.n_modules
    assert summary["forward_speed"] >= summary["start_forward_speed"] and summary["evaluations"] == 6
    assert search_module_gait(asm, **kw) == (gait, summary)
    start = CPG.from_yaml().for_assembly(asm)
    episode = run_episode(LOCOMOTION, asm, 900_000, 2.0, (asm.n_modules,) * 2, {"gait": start})
    assert summary["start_forward_speed"] == pytest.approx(episode.forward_speed, abs=1e-12)
    with pytest.raises(ValueError, match="start: a gait of 2 modules"):
        search_module_gait(asm, start=ModuleGait(1.0, (0.1, 0.1), (0.0, 0.0)), **kw)
    assert np.all(np.abs(gait.phases) <= np.pi)


def test_the_nearest_expert_is_the_assembly_itself_when_the_library_holds_it():
    drawn = experts.library_assemblies(12)
    settings = dict.fromkeys(experts.SETTINGS, 0)
    library = [experts.Expert(a, CPG(phase_lag=0.3 + k).for_assembly(a), 0.1, 0.0, 1.0, settings)
               for k, a in enumerate(drawn)]  # fmt: skip
    for e in library:
        assert experts.nearest_expert(e.assembly, library) is e
        assert experts.transferred_gait(e, e.assembly) == e.gait
    # another assembly of a module count gets that count's closest expert, its module values in BFS order
    other = default_protocol(experts.ENV).assemblies("validation")[0]
    near = experts.nearest_expert(other, library)
    assert near.assembly.n_modules == other.n_modules
    moved = experts.transferred_gait(near, other)
    bfs_theirs, bfs_mine = near.assembly.traversal("bfs"), other.traversal("bfs")
    for mine, theirs in zip(bfs_mine, bfs_theirs, strict=True):
        assert moved.phases[mine] == near.gait.phases[theirs]
    with pytest.raises(ValueError, match="no expert of"):
        experts.nearest_expert(other, [e for e in library if e.assembly.n_modules != other.n_modules])


def test_the_library_bound_runs_each_candidate_on_both_episodes(tmp_path):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "baselines"))
    import library_bound

    protocol = default_protocol(experts.ENV)
    asm = protocol.assemblies("validation")[0]
    settings = {**dict.fromkeys(experts.SETTINGS, 0), "format": experts.FORMAT}
    candidates = [experts.Expert(a, CPG(phase_lag=k).for_assembly(a), 0.1, 0.0, 1.0, settings)
                  for k, a in enumerate(experts.library_assemblies(12)) if a.n_modules == asm.n_modules]  # fmt: skip
    row = library_bound.bound_of((0, asm.to_json(), [e.to_line() for e in candidates]))
    seed, kw = protocol.seeds("validation")[0][0], {"episode_seconds": 10.0, "n_modules": protocol.n_modules}
    assert row["cpg"] == run_episode(LOCOMOTION, asm, seed, options={"gait": CPG.from_yaml()}, **kw).forward_speed
    moved = [experts.transferred_gait(e, asm) for e in candidates]
    assert row["validation"] == [
        run_episode(LOCOMOTION, asm, seed, options={"gait": g}, **kw).forward_speed for g in moved
    ]
    selection = library_bound.SELECTION_SEED
    assert row["selection"] == [
        run_episode(LOCOMOTION, asm, selection, options={"gait": g}, **kw).forward_speed for g in moved
    ]
