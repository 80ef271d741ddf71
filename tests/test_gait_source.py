"""Gaits from a source: Locomotion-v0 takes any :class:`~m2r_gym.control.cpg.GaitSource`, the gait student is
one, and a run's stored ``gait_student`` option becomes one (``m2r_gym.learning.env_kwargs_of_run``). The
student reads an assembly's observation at rest without an env; its outputs stay in the bounds defined once."""

from __future__ import annotations

import numpy as np
import pytest

from m2r_gym.control.cpg import CPG, GAIT_BOUNDS, GaitSource, ModuleGait
from m2r_gym.envs import LocomotionEnv
from m2r_gym.robot.sampling import sample_assembly

torch = pytest.importorskip("torch")

from m2r_gym.learning import GaitStudent, env_kwargs_of_run  # noqa: E402  (after the torch check)
from m2r_gym.learning import gait_student as gs  # noqa: E402
from m2r_gym.util.resources import AGENTS  # noqa: E402


def random_assemblies(count: int, seed: int) -> list:
    rng = np.random.default_rng(seed)
    return [sample_assembly(rng, (3, gs.SLOTS), branching=True) for _ in range(count)]


@pytest.fixture(scope="module")
def student() -> GaitStudent:
    torch.manual_seed(1)
    return GaitStudent().eval()  # untrained: the structure alone is tested


def test_the_student_reads_the_observation_an_env_returns_at_rest():
    """``observation_of`` builds no env, yet equals (bit for bit) a real Locomotion-v0's first observation of
    each assembly with nominal masses and no payload."""
    for k, asm in enumerate(random_assemblies(6, seed=7)):
        env = LocomotionEnv(assembly=asm, split=None, max_dof=gs.SLOTS, max_modules=gs.SLOTS,
                            payload_range=(0.0, 0.0), mass_spread=0.0)  # fmt: skip
        obs, _ = env.reset(seed=100 + k)
        ours = gs.observation_of(asm)
        assert list(ours) == list(obs)
        for key in obs:
            assert np.array_equal(ours[key], obs[key]), key


def test_the_student_is_a_gait_source_within_the_gait_bounds(student):
    assert isinstance(student, GaitSource) and not isinstance(object(), GaitSource)
    (lo_a, hi_a), (lo_f, hi_f) = GAIT_BOUNDS["amplitude"], GAIT_BOUNDS["frequency"]
    for asm in random_assemblies(4, seed=2):
        gait = student.gait_for(asm)
        assert isinstance(gait, ModuleGait) and gait.n_modules == asm.n_modules
        assert all(lo_a <= a <= hi_a for a in gait.amplitudes) and lo_f <= gait.frequency <= hi_f
        assert gait.phases[asm.base] == pytest.approx(0.0, abs=1e-12)


def test_the_env_runs_a_gait_sources_gait(student):
    """``gait=source``: the episode is the one of ``gait=source.gait_for(asm)`` given as a fixed gait."""
    (asm,) = random_assemblies(1, seed=5)
    envs = [LocomotionEnv(assembly=asm, split=None, gait=g, max_dof=gs.SLOTS) for g in (student, student.gait_for(asm))]
    for env in envs:
        env.reset(seed=4)
    zero = np.zeros(envs[0].action_space.shape)
    for _ in range(5):
        a, b = (env.step(zero)[0] for env in envs)
        assert all(np.array_equal(a[k], b[k]) for k in a)


def test_a_runs_stored_gait_student_becomes_the_gait(tmp_path, student):
    student.save(tmp_path / "s")
    stored = {"n_modules": [3, 8], "residual": "gait", "gait_student": str(tmp_path / "s")}
    kwargs = env_kwargs_of_run(stored)
    assert set(kwargs) == {"n_modules", "residual", "gait"} and "gait_student" in stored  # the run's copy is kept
    assert isinstance(kwargs["gait"], GaitStudent) and env_kwargs_of_run(stored)["gait"] is kwargs["gait"]  # cached
    (asm,) = random_assemblies(1, seed=9)
    assert kwargs["gait"].gait_for(asm) == student.gait_for(asm)
    assert env_kwargs_of_run({"residual": "torque"}) == {"residual": "torque"}
    with pytest.raises(ValueError, match="gait or gait_student"):
        env_kwargs_of_run({**stored, "gait": CPG()})
    with pytest.raises(FileNotFoundError, match="no gait student"):
        env_kwargs_of_run({"gait_student": str(tmp_path / "nothing")})


def test_the_shipped_gait_agent_is_evaluated_over_the_shipped_student():
    """The shipped ``gait_rl`` agent's run.json names its student by name; its env options carry the student."""
    import json

    from m2r_gym.learning.agent import Agent

    run = json.loads((AGENTS / "locomotion_gait_rl" / "run.json").read_text())
    agent = Agent.__new__(Agent)  # env_options reads the run alone: no SB3 model needed
    agent.run = run
    options = agent.env_options()
    assert isinstance(options["gait"], GaitStudent) and options["residual"] == "gait" and "gait_student" not in options
    shipped = GaitStudent.load("locomotion_gait_distilled")
    (asm,) = random_assemblies(1, seed=1)
    assert options["gait"].gait_for(asm) == shipped.gait_for(asm)
