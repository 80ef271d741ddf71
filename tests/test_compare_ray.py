"""m2r compare --ray: the episodes as Ray tasks give files bit-identical to the serial run (docs/scaling.md)."""

import dataclasses

import pytest

ray = pytest.importorskip("ray")

OUTPUTS = ("results.csv", "gains.csv", "episodes.json")


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False)
    yield
    ray.shutdown()


@pytest.fixture
def remote_calls(monkeypatch):
    """The ``ray.remote`` calls of the run: proof that its jobs went to Ray workers."""
    calls, remote = [], ray.remote
    monkeypatch.setattr(ray, "remote", lambda *args, **kw: calls.append(kw) or remote(*args, **kw))
    return calls


def tiny(env: str, module_counts: tuple[int, ...]):
    """The env's shipped protocol on 1 test assembly per module count, 2 episodes of 1 s each."""
    from m2r_gym.evaluation.protocol import default_protocol

    p = default_protocol(env)
    test = dataclasses.replace(p.sets["test"], assemblies_per_count=1, episodes=2)
    return dataclasses.replace(p, module_counts=module_counts, episode_seconds=1.0, sets={**p.sets, "test": test},
                               bootstrap={**p.bootstrap, "reps": 200})  # fmt: skip


def same_files(a, b) -> None:
    for name in OUTPUTS:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_compare_on_ray_is_bit_identical_to_the_serial_run(local_ray, remote_calls, tmp_path):
    from m2r_gym.experiments.compare import compare

    # every method, the shipped agents included: 20 (method, assembly) tasks on 2 workers, in another order
    kw = {"protocol": tiny("m2r_gym/Track-v0", (2, 4)), "progress": False}
    compare(tmp_path / "serial", **kw)
    assert not remote_calls
    compare(tmp_path / "ray", **kw, use_ray=True)
    assert remote_calls == [{"num_cpus": 1}]
    same_files(tmp_path / "serial", tmp_path / "ray")


def test_locomotion_compare_on_ray_is_bit_identical_to_the_serial_run(local_ray, remote_calls, tmp_path):
    from m2r_gym.experiments.compare import compare
    from m2r_gym.experiments.preparation import Budgets

    # the CMA-ES searches are Ray tasks too (one per assembly), then the episodes
    kw = {"env": "m2r_gym/Locomotion-v0", "methods": ("cpg", "cpg_cmaes", "residual_rl"),
          "protocol": tiny("m2r_gym/Locomotion-v0", (3, 4)), "budgets": Budgets(cmaes_budget=4),
          "progress": False}  # fmt: skip
    compare(tmp_path / "serial", **kw)
    compare(tmp_path / "ray", **kw, use_ray=True)
    assert len(remote_calls) == 2
    same_files(tmp_path / "serial", tmp_path / "ray")


def test_ray_addresses_are_checked_before_any_episode(local_ray, tmp_path):
    from m2r_gym.cli import main
    from m2r_gym.experiments.compare import compare
    from m2r_gym.util.distributed import check_reachable

    with pytest.raises(RuntimeError, match="no Ray head node reachable"):
        check_reachable("127.0.0.1:9")  # the discard port: nothing listens
    for bad in ("head-node", "head:port"):
        with pytest.raises(ValueError, match="--address"):
            check_reachable(bad)
    with pytest.raises(ValueError, match="needs Ray"):
        compare(tmp_path, methods=("pd",), address="127.0.0.1:6379")
    with pytest.raises(ValueError, match="already running in this process"):
        compare(tmp_path, methods=("pd",), protocol=tiny("m2r_gym/Track-v0", (2,)), progress=False, use_ray=True,
                address="127.0.0.1:6379")  # fmt: skip
    assert main(["compare", "--methods", "pd", "--address", "127.0.0.1:6379", "--out", str(tmp_path)]) == 2


def test_the_expert_library_on_ray_workers_is_the_serial_one(tmp_path, local_ray, remote_calls):
    from m2r_gym.search import experts

    libraries = [experts.build_library(tmp_path / f"{ray_}.jsonl", 3, 2, use_ray=ray_) for ray_ in (False, True)]
    assert len(remote_calls) == 1  # one remote function, a task per assembly
    # the same experts; the file holds them in the order the searches finished
    same = [sorted((e.assembly.canonical_hash(), e.gait, e.speed, e.cpg_speed, str(e.settings)) for e in lib)
            for lib in libraries]  # fmt: skip
    assert same[0] == same[1] and len(same[0]) == 3
