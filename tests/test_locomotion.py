"""Locomotion-v0: resting start, the progress reward against MuJoCo's CoM, flips, the CPG, the gait search
and the locomotion comparison. (Gymnasium/SB3 checkers, determinism and pickling: tests/test_envs.py.)"""

import dataclasses
import json

import mujoco
import numpy as np
import pytest

from m2r_gym.control import cpg
from m2r_gym.control.cpg import CPG, ModuleGait
from m2r_gym.envs import LocomotionEnv
from m2r_gym.evaluation import statistics
from m2r_gym.evaluation.protocol import default_protocol
from m2r_gym.evaluation.tasks import LOCOMOTION, run_episode, run_method
from m2r_gym.robot.params import ConfigError
from m2r_gym.search import experts
from m2r_gym.sim.model import COLLISION_GROUP

STILL = CPG(amplitude=0.0)  # references stay at zero: the controller holds the start pose


def _collision_bottom(model, data) -> float:
    """The lowest point of the collision geometry, computed from MuJoCo's geom poses."""
    low = np.inf
    for g in np.flatnonzero(model.geom_group == COLLISION_GROUP):
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
            low = min(low, data.geom_xpos[g, 2] - model.geom_size[g, 0])
        else:
            R = data.geom_xmat[g].reshape(3, 3)
            corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * model.geom_size[g]
            low = min(low, (data.geom_xpos[g] + corners @ R.T)[:, 2].min())
    return low


def test_assemblies_start_resting_on_the_floor_without_penetration_or_a_fall():
    env = LocomotionEnv(gait=STILL, split=None)
    drops, tilts = [], []
    for seed in range(12):
        env.reset(seed=seed)
        m, d = env.sim.model, env.sim.data
        assert abs(_collision_bottom(m, d)) < 1e-9  # touching the floor ...
        assert all(d.contact[i].dist > -1e-6 for i in range(d.ncon))  # ... without penetrating it
        z0, up0 = d.qpos[2], d.xmat[1].reshape(3, 3)[:, 2].copy()
        for _ in range(25):  # 0.5 s holding the start pose
            env.step(np.zeros(env.action_space.shape))
        drops.append(z0 - d.qpos[2])
        tilts.append(np.degrees(np.arccos(np.clip(d.xmat[1].reshape(3, 3)[:, 2] @ up0, -1, 1))))
    # resting on the most stable face of the hull: the robot settles by millimetres, it does not topple
    assert max(drops) < 0.005 and np.median(tilts) < 1.0 and max(tilts) < 15.0


@pytest.mark.parametrize("command", ["distance", "heading"])
def test_progress_reward_integrates_to_mujocos_centre_of_mass_displacement(command):
    """Σ progress · dt telescopes to the final distance (or displacement along the heading), measured
    independently from MuJoCo's body positions and masses."""
    env = LocomotionEnv(n_modules=5, split=None, command=command, torque_weight=0.0)
    obs, _ = env.reset(seed=3)
    m, d = env.sim.model, env.sim.data

    def com() -> np.ndarray:
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        return (d.xipos[1:, :2] * m.body_mass[1:, None]).sum(axis=0) / m.body_mass[1:].sum()

    start, total = com(), 0.0
    for _ in range(150):
        obs, r, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        assert r == pytest.approx(info["reward_progress"] + info["reward_torque"] + info["reward_flip"])
        total += info["reward_progress"] * env.dt
        if terminated or truncated:
            break
    moved = com() - start
    expected = np.linalg.norm(moved) if command == "distance" else moved @ env.heading
    # subtree_com is read after each step: at most one physics step behind the end state
    assert total == pytest.approx(expected, abs=2e-3)
    assert info["distance"] == pytest.approx(expected, abs=2e-3)
    if command == "heading":
        assert np.linalg.norm(obs["task"][:3]) == pytest.approx(1.0)


def test_base_observation_is_in_the_base_frame():
    """Gravity, velocities and height of the base module, against MuJoCo's own body-frame velocity."""
    env = LocomotionEnv(n_modules=4, split=None)
    env.reset(seed=0)
    m, d = env.sim.model, env.sim.data
    for _ in range(30):
        obs, *_ = env.step(np.zeros(env.action_space.shape))
    mujoco.mj_forward(m, d)  # MuJoCo's body poses and velocities at the observed state
    R = d.xmat[1].reshape(3, 3)
    np.testing.assert_allclose(R @ obs["base"][:3], [0, 0, -1], atol=1e-6)  # gravity direction
    twist = np.zeros(6)  # (ω, v) of the base body in its own frame
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, 1, twist, 1)
    np.testing.assert_allclose(obs["base"][3:6], twist[3:], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(obs["base"][6:9], twist[:3], rtol=1e-5, atol=1e-6)
    assert obs["base"][9] == pytest.approx(d.xpos[1, 2], rel=1e-6)


def test_a_flip_ends_the_episode_and_takes_back_its_progress():
    env = LocomotionEnv(n_modules=4, split=None)
    env.reset(seed=2)
    progress = 0.0
    for _ in range(40):
        progress += env.step(np.zeros(env.action_space.shape))[4]["reward_progress"]
    d = env.sim.data
    turned = np.empty(4)
    mujoco.mju_mulQuat(turned, np.array([0.0, 1.0, 0.0, 0.0]), d.qpos[3:7].copy())  # half a turn about world x
    d.qpos[3:7] = turned  # upside down relative to the start
    mujoco.mj_forward(env.sim.model, d)
    _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
    assert terminated and not truncated and info["flipped"] and not info["unstable"]
    assert progress > 0 and info["reward_flip"] == pytest.approx(-(progress + info["reward_progress"]))


def test_a_base_far_from_the_floor_is_a_blow_up_with_a_bounded_reward():
    env = LocomotionEnv(n_modules=4, split=None, unstable_penalty=7.0)
    env.reset(seed=2)
    env.sim.data.qpos[2] = 50.0  # launched
    obs, r, terminated, _, info = env.step(np.zeros(env.action_space.shape))
    assert terminated and info["unstable"] and r == -7.0
    assert all(np.all(np.isfinite(v)) for v in obs.values())


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"command": "north"}, "command: expected one of"),
        ({"flip_degrees": 0.0}, "flip_degrees"),
        ({"progress_weight": -1.0}, "progress_weight"),
        ({"gait": "fast"}, "gait: expected a CPG"),
        ({"residual": "gait", "amplitude_scale": 1.0}, "amplitude_scale"),
        ({"residual": "gait", "frequency_scale": -0.1}, "frequency_scale"),
        ({"reconfigure_prob": 0.1}, "reconfigure_prob"),
        ({"progres_weight": 1.0}, "unknown option.*valid options: .*progress_weight"),
        ({"n_modules": 2.5}, "n_modules"),
    ],
)
def test_bad_options_are_one_line_value_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LocomotionEnv(**kwargs)


def test_cpg_references_are_consistent_and_start_from_rest():
    gait = CPG(amplitude=0.7, frequency=1.3, phase_lag=0.9, ramp_seconds=0.8, phase_by="dfs")
    asm = default_protocol("m2r_gym/Locomotion-v0").assemblies("tuning")[-1]
    t = np.linspace(0.0, 3.0, 3001)
    q, qd, qdd = gait.for_assembly(asm).references(t, np.arange(asm.n_modules))
    h = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(q, h, axis=0)[5:-5], qd[5:-5], atol=2e-3)
    smooth = (np.abs(t - gait.ramp_seconds) > 0.01)[5:-5]  # q̈_d jumps where the ramp ends (its r̈ does)
    np.testing.assert_allclose(np.gradient(qd, h, axis=0)[5:-5][smooth], qdd[5:-5][smooth], atol=0.2)
    assert np.all(q[0] == 0) and np.all(qd[0] == 0)  # the ramp starts from rest
    assert np.abs(q).max() <= gait.amplitude + 1e-12
    dfs_rank = np.argsort(asm.traversal("dfs"))  # module m's position in the depth-first order
    late = t > gait.ramp_seconds  # past the ramp: the travelling wave itself
    np.testing.assert_allclose(q[late], 0.7 * np.sin(2 * np.pi * 1.3 * t[late, None] - 0.9 * dfs_rank), atol=1e-12)
    by_depth = CPG(phase_lag=0.5).for_assembly(asm)
    np.testing.assert_allclose(by_depth.phases, 0.5 * asm.depth())
    assert by_depth.amplitudes == (0.6,) * asm.n_modules and by_depth.offsets == ()
    with pytest.raises(ValueError, match="amplitude"):
        CPG(amplitude=2.0)


def test_modulated_waves_have_the_derivatives_of_their_moving_parameters():
    """``waves`` with amplitudes, phases and offsets that move at constant rates (an agent's modulation over a
    step): its q̇ and q̈ are the numerical derivatives of its q."""
    t = np.linspace(0.0, 0.5, 5001)
    rates = np.array([0.4, -0.3]), np.array([1.5, 0.2]), np.array([-0.2, 0.6])  # Ȧ, φ̇, ȯ
    start = np.array([0.5, 0.3]), np.array([0.1, -1.0]), np.array([0.05, 0.0])
    A, phi, o = (x0 + t[:, None] * rate for x0, rate in zip(start, rates, strict=True))
    ramp = cpg.ramp_profile(t, 0.3)
    q, qd, qdd = cpg.waves(7.0 * t, 7.0, A, rates[0], phi, rates[1], o, rates[2], ramp)
    np.testing.assert_allclose(q, ramp[0][:, None] * (A * np.sin(7.0 * t[:, None] - phi) + o), atol=1e-15)
    h = t[1] - t[0]
    smooth = (np.abs(t - 0.3) > 0.002)[5:-5]  # away from the ends and from where the ramp ends (r̈ jumps)
    np.testing.assert_allclose(np.gradient(q, h, axis=0)[5:-5][smooth], qd[5:-5][smooth], atol=1e-4)
    np.testing.assert_allclose(np.gradient(qd, h, axis=0)[5:-5][smooth], qdd[5:-5][smooth], atol=2e-2)


def test_a_module_gait_is_checked_and_round_trips_through_json():
    gait = ModuleGait(1.5, (0.3, 0.4, 0.5), (0.0, 1.0, 2.0), (0.0, 0.1, -0.1))
    assert ModuleGait.from_dict(json.loads(json.dumps(gait.to_dict()))) == gait
    for kwargs, match in [({"amplitudes": (0.3, 2.0, 0.1)}, "amplitudes"), ({"phases": (0.0,)}, "one amplitude"),
                          ({"frequency": -1.0}, "frequency"), ({"offsets": (0.0, np.nan, 0.0)}, "finite")]:  # fmt: skip
        with pytest.raises(ValueError, match=match):
            dataclasses.replace(gait, **kwargs)
    with pytest.raises(ConfigError, match="gait: unknown key 'amplitude'"):
        ModuleGait.from_dict({"frequency": 1.0, "amplitude": [0.1], "phases": [0.0]})
    with pytest.raises(ValueError, match="give the assembly"):
        LocomotionEnv(gait=gait)


def test_gait_residual_zero_is_the_gait_and_an_action_modulates_it():
    """``residual="gait"``: the zero action runs the gait as given (the torque mode's zero-action episode); a
    constant action gives the references of the modulated gait, here checked against the :class:`ModuleGait`
    of the scaled amplitudes, shifted phases, offsets and frequency."""
    runs = {}
    for mode in ("torque", "gait"):
        env = LocomotionEnv(n_modules=4, split=None, residual=mode)
        env.reset(seed=6)
        runs[mode] = np.array([env.step(np.zeros(env.action_space.shape))[0]["joints"] for _ in range(40)])
    np.testing.assert_array_equal(runs["gait"], runs["torque"])  # the very same episode
    asm = default_protocol("m2r_gym/Locomotion-v0").assemblies("tuning")[4]
    base = ModuleGait(1.2, tuple(np.linspace(0.3, 0.6, asm.n_modules)), tuple(np.linspace(0, 2, asm.n_modules)))
    env = LocomotionEnv(assembly=asm, split=None, residual="gait", gait=base, max_dof=8)
    env.reset(seed=1)
    n, slots = env.n_dof, env.max_dof
    assert env.action_space.shape == (3 * slots + 1,)
    a = np.zeros(3 * slots + 1)
    a[:n], a[slots : slots + n], a[2 * slots : 2 * slots + n], a[-1] = 1.0, -0.5, 0.5, 1.0
    for _ in range(30):
        obs, *_ = env.step(a)
    modulated = ModuleGait(1.2 * 2**0.5, tuple(1.5 * np.array(base.amplitudes)), tuple(np.array(base.phases) - 0.5),
                           (0.15,) * asm.n_modules)  # fmt: skip
    expected = modulated.references(np.array([env.t - env.dt_physics]), env.sim.dynamics.dof_modules)[0][0]
    np.testing.assert_allclose(obs["joints"][:n, 2], expected, atol=1e-5)  # the last q_d of the step
    with pytest.raises(ValueError, match="needs a base controller"):
        LocomotionEnv(residual="gait", base_controller=None)


def test_a_gait_source_gives_each_assembly_its_gait(tmp_path):
    """``gait=`` a gait source (a gait student): each reset's gait is its gait for the drawn assembly (the
    references of that gait given explicitly); the env reads no file, and the retired ``gait_student`` option
    names the new way."""
    torch = pytest.importorskip("torch")
    from m2r_gym.learning import GaitStudent

    torch.manual_seed(3)
    GaitStudent().save(tmp_path / "student")  # untrained: any gait of the student's will do
    student = GaitStudent.load(tmp_path / "student")
    env = LocomotionEnv(n_modules=(3, 5), split=None, residual="gait", gait=student, max_dof=8)
    for seed in (2, 9):
        env.reset(seed=seed)
        asm = env.sim.assembly
        given = LocomotionEnv(assembly=asm, split=None, residual="gait", gait=student.gait_for(asm), max_dof=8)
        given.reset(seed=seed)
        zero = np.zeros(env.action_space.shape)
        for _ in range(10):
            obs, ref = env.step(zero)[0], given.step(zero)[0]
        np.testing.assert_allclose(obs["joints"][: env.n_dof, 2], ref["joints"][: env.n_dof, 2], atol=1e-12)  # q_d
    with pytest.raises(ValueError, match=r"gait_student: no longer an option: .*gait=GaitStudent.load\(name\)"):
        LocomotionEnv(gait_student=str(tmp_path / "student"))
    with pytest.raises(ValueError, match="GaitSource"):
        LocomotionEnv(gait="locomotion_gait_distilled")


class _WrongGaits:
    """A gait source whose gaits have one module too many."""

    def gait_for(self, asm):
        return ModuleGait(1.0, (0.3,) * (asm.n_modules + 1), (0.0,) * (asm.n_modules + 1))


def test_a_gait_source_must_give_a_gait_of_the_assembly():
    env = LocomotionEnv(n_modules=3, split=None, gait=_WrongGaits())
    with pytest.raises(ValueError, match="_WrongGaits.gait_for gave .* an assembly of 3 modules"):
        env.reset(seed=0)


def test_gait_residual_passes_the_gymnasium_checker():
    from gymnasium.utils.env_checker import check_env

    check_env(LocomotionEnv(n_modules=(3, 4), residual="gait"), skip_render_check=True)


def test_gait_search_is_reproducible_and_never_worse_than_its_start():
    from m2r_gym.search.gait import search_gait

    asm = default_protocol("m2r_gym/Locomotion-v0").assemblies("tuning")[4]
    kw = {"budget": 5, "episode_seconds": 2.0}
    g1, s1 = search_gait(asm, **kw)
    g2, s2 = search_gait(asm, **kw)
    assert g1 == g2 and s1 == s2 and s1["evaluations"] == 5
    assert s1["forward_speed"] >= s1["start_forward_speed"]
    # the reported speed is the gait's own on the search seed
    assert run_episode(
        LOCOMOTION, asm, 900_000, 2.0, (asm.n_modules,) * 2, {"gait": g1}
    ).forward_speed == pytest.approx(s1["forward_speed"])


def test_speed_gains_are_ratios_of_means():
    rng = np.random.default_rng(0)
    strata = np.repeat([3, 4], 5)
    a, b = rng.uniform(0.02, 0.05, (10, 2)), rng.uniform(0.01, 0.03, (10, 2))
    (g,) = statistics.gains({"a": a, "b": b}, strata, [("a", "b")], reps=200, higher_is_better=True)
    assert g["gain_mean"] == pytest.approx(a.mean() / b.mean() - 1)
    assert g["ci_low"] < g["gain_mean"] < g["ci_high"]


def test_compare_locomotion_writes_every_output(tmp_path):
    from m2r_gym.experiments.compare import compare, outputs
    from m2r_gym.experiments.preparation import Budgets

    p = default_protocol("m2r_gym/Locomotion-v0")
    tiny = dataclasses.replace(
        p, module_counts=(3, 4), episode_seconds=1.0,
        sets={**p.sets, "test": dataclasses.replace(p.sets["test"], assemblies_per_count=2, episodes=1)},
    )  # fmt: skip
    library = experts.build_library(tmp_path / "lib.jsonl", 2, 2)  # an expert of 3 and one of 4 modules
    torch = pytest.importorskip("torch")
    from m2r_gym.learning.gait_student import GaitStudent

    torch.manual_seed(0)
    GaitStudent().save(tmp_path / "student")  # untrained: its gaits are what the method must run
    student = GaitStudent.load(tmp_path / "student")
    methods = ("cpg", "cpg_cmaes", "cpg_cmaes_modules", "cpg_nearest", "cpg_distilled")
    budgets = Budgets(cmaes_budget=3, module_budget=3, library=tmp_path / "lib.jsonl")
    rows = compare(tmp_path, LOCOMOTION, {"cpg_distilled": tmp_path / "student"}, methods, tiny, budgets=budgets,
                   progress=False)  # fmt: skip
    assert [r["method"] for r in rows] == list(methods)
    assert all((tmp_path / name).exists() for name in outputs(LOCOMOTION))
    text = (tmp_path / "results.md").read_text()
    # every method over the CPG; what an unsearched assembly gets over the searches on it; student over retrieval
    for pair in ("cpg_cmaes vs cpg:", "cpg_nearest vs cpg_cmaes_modules:", "cpg_distilled vs cpg_cmaes:",
                 "cpg_distilled vs cpg_nearest:"):  # fmt: skip
        assert pair in text
    assert "cpg vs" not in text and "cpg_cmaes vs cpg_cmaes_modules" not in text
    meta = json.loads((tmp_path / "episodes.json").read_text())
    assert meta["cmaes_budget"] == {"cpg_cmaes": 3, "cpg_cmaes_modules": 3}
    assert meta["machine"]["versions"]["mujoco"] == mujoco.__version__  # where the episodes ran
    nearest = [next(e for e in library if e.assembly.n_modules == a.n_modules) for a in tiny.assemblies("test")]
    assert meta["gaits"]["cpg_nearest"] == [experts.transferred_gait(e, a).to_dict()
                                            for e, a in zip(nearest, tiny.assemblies("test"), strict=True)]  # fmt: skip
    assert meta["gaits"]["cpg_distilled"] == [student.gait_for(a).to_dict() for a in tiny.assemblies("test")]
    own = [{"gait": student.gait_for(a)} for a in tiny.assemblies("test")]
    distilled = run_method(LOCOMOTION, "cpg_distilled", tiny.assemblies("test"), tiny.seeds("test"), 1.0,
                           tiny.n_modules, per_assembly=own)  # fmt: skip
    assert rows[-1]["forward_speed_mean"] == pytest.approx(np.mean([e.forward_speed for r in distilled for e in r]))
    assert all(len(g["amplitudes"]) == a.n_modules for g, a in zip(meta["gaits"]["cpg_cmaes_modules"],
                                                                   tiny.assemblies("test"), strict=True))  # fmt: skip
    # the same assemblies and seeds give the same episodes as running the method directly
    eps = run_method(LOCOMOTION, "cpg", tiny.assemblies("test"), tiny.seeds("test"), 1.0, tiny.n_modules)
    assert rows[0]["forward_speed_mean"] == pytest.approx(np.mean([e.forward_speed for row in eps for e in row]))


def test_compare_locomotion_with_the_hardware_on_runs_every_method_on_it(tmp_path):
    """``realism="paper"`` reaches the episodes of every method and the gait search: the results are those
    of running the method on the preset's env directly, and differ from the ideal plant's."""
    import json

    from m2r_gym.experiments.compare import compare
    from m2r_gym.experiments.preparation import Budgets
    from m2r_gym.search.gait import search_gait

    p = default_protocol("m2r_gym/Locomotion-v0")
    tiny = dataclasses.replace(
        p, module_counts=(3, 3), episode_seconds=1.0,
        sets={**p.sets, "test": dataclasses.replace(p.sets["test"], assemblies_per_count=2, episodes=1)},
    )  # fmt: skip
    rows = compare(tmp_path, LOCOMOTION, methods=("cpg", "cpg_cmaes"), protocol=tiny, overrides={"realism": "paper"},
                   budgets=Budgets(cmaes_budget=3), progress=False)  # fmt: skip
    asms, seeds = tiny.assemblies("test"), tiny.seeds("test")
    real = run_method(LOCOMOTION, "cpg", asms, seeds, 1.0, tiny.n_modules, overrides={"realism": "paper"})
    ideal = run_method(LOCOMOTION, "cpg", asms, seeds, 1.0, tiny.n_modules)
    speeds = [e.forward_speed for row in real for e in row]
    assert rows[0]["forward_speed_mean"] == pytest.approx(np.mean(speeds))
    assert speeds != [e.forward_speed for row in ideal for e in row]
    meta = json.loads((tmp_path / "episodes.json").read_text())
    searched = [search_gait(a, 3, episode_seconds=1.0, n_modules=tiny.n_modules, realism="paper")[0] for a in asms]
    assert meta["realism"] == "paper" and meta["gaits"] == {"cpg_cmaes": [dataclasses.asdict(g) for g in searched]}
    kw = {"episode_seconds": 1.0, "n_modules": tiny.n_modules}
    assert search_gait(asms[0], 3, realism="paper", **kw)[1] != search_gait(asms[0], 3, **kw)[1]  # it searched on it
    with pytest.raises(ValueError, match="realism"):
        compare(tmp_path, LOCOMOTION, methods=("cpg",), protocol=tiny, overrides={"realism": "lab"}, progress=False)


def test_reference_residual_moves_the_gait_and_zero_is_the_gait():
    """``residual="reference"``: a zero action is the CPG itself (the same episode as the torque mode's zero
    action); a constant action shifts the tracked references by ``reference_scale · a``."""
    runs = {}
    for mode in ("torque", "reference"):
        env = LocomotionEnv(n_modules=4, split=None, residual=mode)
        env.reset(seed=6)
        runs[mode] = [env.step(np.zeros(env.action_space.shape))[0]["joints"] for _ in range(40)]
    assert all(np.array_equal(a, b) for a, b in zip(runs["torque"], runs["reference"], strict=True))
    env = LocomotionEnv(n_modules=4, split=None, residual="reference", reference_scale=0.2, gait=STILL)
    env.reset(seed=6)
    a = np.linspace(-1, 1, env.action_space.shape[0])
    for _ in range(60):
        obs, *_ = env.step(a)
    n = env.n_dof
    np.testing.assert_allclose(obs["joints"][:n, 2], 0.2 * a[:n], atol=1e-6)  # q_d = CPG (0) + offset
    assert np.abs(obs["joints"][:n, 0] - 0.2 * a[:n]).max() < 0.02  # and the controller tracks it
    with pytest.raises(ValueError, match="needs a base controller"):
        LocomotionEnv(residual="reference", base_controller=None)


def test_gait_tuning_starts_from_the_default_gait_and_is_reproducible():
    from m2r_gym.search.tune import score_gait, tune_gait

    p = default_protocol("m2r_gym/Locomotion-v0")
    tiny = dataclasses.replace(
        p, module_counts=(3, 4), episode_seconds=1.0,
        sets={**p.sets, "tuning": dataclasses.replace(p.sets["tuning"], assemblies_per_count=1)},
    )  # fmt: skip
    g1, s1 = tune_gait(trials=3, protocol=tiny, progress=False)
    g2, s2 = tune_gait(trials=3, protocol=tiny, progress=False)
    assert g1 == g2 and s1["forward_speed"] == s2["forward_speed"]
    assert s1["start_forward_speed"] == pytest.approx(score_gait(CPG(), tiny).forward_speed)  # trial 0
    assert s1["forward_speed"] >= s1["start_forward_speed"]
    assert s1["forward_speed"] == pytest.approx(score_gait(g1, tiny).forward_speed)  # the best trial's gait
