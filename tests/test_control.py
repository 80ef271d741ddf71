"""Controllers: saturation, bounded adaptation, the Lyapunov function, reproducible experiments."""

from dataclasses import replace

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from m2r_gym import Assembly
from m2r_gym.control import (
    CONTROLLERS,
    ControllerConfig,
    FuzzyRobustAdaptiveController,
    controller_config,
    make_controller,
)
from m2r_gym.control.fuzzy import basis, centres
from m2r_gym.dynamics import generate
from m2r_gym.experiments.paper import metrics, reference, run_paper, simulate
from m2r_gym.robot.params import ConfigError, ModuleParams
from m2r_gym.sim.plant import Disturbances, Mismatch, actuator_order, build_plant

DYN = generate(Assembly.paper_config("c"))
finite = st.floats(min_value=-1e300, max_value=1e300, allow_nan=False, allow_infinity=False)


@pytest.mark.parametrize("name", CONTROLLERS)
@settings(max_examples=40, deadline=None)
@given(x=st.lists(finite, min_size=15, max_size=15), t=st.floats(0, 1e6))
def test_output_is_finite_and_saturated_for_any_finite_input(name, x, t):
    ctrl = make_controller(name)
    ctrl.reset(DYN, 1e-3)
    q, qd, q_d, qd_d, qdd_d = np.array(x).reshape(5, 3)
    for _ in range(3):
        tau = ctrl(t, q, qd, q_d, qd_d, qdd_d)
        assert tau.shape == (3,) and np.all(np.isfinite(tau))
        assert np.all(np.abs(tau) <= DYN.torque_limit)
    if isinstance(ctrl, FuzzyRobustAdaptiveController):
        assert np.all(np.linalg.norm(ctrl.theta, axis=1) <= ctrl.gains.theta_max + 1e-9)


def test_fuzzy_basis_is_a_partition_of_unity():
    c, w = centres(np.pi / 2, 5)
    c_qd, w_qd = centres(3.0, 5)
    xi, mu = np.zeros(25), np.zeros(10)
    for q, qd in [(0.0, 0.0), (1.2, -2.5), (50.0, -1e9), (-np.pi / 2, 3.0)]:
        basis(q, qd, c, c_qd, w, w_qd, xi, mu)
        assert xi.sum() == pytest.approx(1.0) and np.all(xi >= 0)
    basis(c[2], c_qd[4], c, c_qd, w, w_qd, xi, mu)
    assert np.argmax(xi) == 2 * 5 + 4  # the rule centred on the input dominates
    # the product form: ξ_ab ∝ exp(-((q-c_a)/w)²) exp(-((q̇-c_b)/w_qd)²)
    q, qd = 0.3, -0.7
    basis(q, qd, c, c_qd, w, w_qd, xi, mu)
    direct = np.exp(-(((q - c[:, None]) / w) ** 2) - ((qd - c_qd[None, :]) / w_qd) ** 2).ravel()
    np.testing.assert_allclose(xi, direct / direct.sum(), rtol=1e-12)


def test_adaptation_stays_bounded_over_a_long_run():
    """60 s of tracking under friction, disturbance and mismatch: ‖θ_i‖ ≤ θ_max throughout, error bounded."""
    gains = replace(
        controller_config("paper").adaptive, gamma=500.0, theta_max=2.0
    )  # fast adaptation pushes θ against the projection
    ctrl = FuzzyRobustAdaptiveController(gains)
    dist = Disturbances(start=0.0, pulse=0.0, amplitude=0.5)
    traj = simulate(Assembly.paper_config("c"), ctrl, dist, Mismatch(payload=0.2, mass_spread=0.1), duration=60.0)
    assert not traj.unstable
    assert np.linalg.norm(ctrl.theta, axis=1).max() <= gains.theta_max + 1e-9
    assert np.linalg.norm(ctrl.theta, axis=1).max() > 0.5 * gains.theta_max  # the projection was exercised
    assert np.abs(traj.q_d - traj.q)[traj.t > 50].max() < 0.05


def _lyapunov_run(asm, params, ctrl, q_d_of_t, steps, theta_star=None, gravity=True):
    dyn = generate(asm, params, gravity=np.array([0, 0, -9.81]) if gravity else np.zeros(3))
    model = build_plant(asm, params)
    if not gravity:
        model.opt.gravity[:] = 0.0
    data = mujoco.MjData(model)
    ctrl.reset(dyn, model.opt.timestep)
    ctrl_of = actuator_order(model, dyn.dof_modules)
    V = []
    for k in range(steps):
        t = k * model.opt.timestep
        tau = ctrl(t, data.qpos, data.qvel, *q_d_of_t(t, dyn.nv))
        V.append(ctrl.lyapunov(data.qpos, theta_star))
        data.ctrl[ctrl_of] = tau
        mujoco.mj_step(model, data)
    return np.array(V), data


def test_lyapunov_function_decreases_model_free_without_boundary_layer():
    """Model-free variant, ϕ = 0 (sign), no disturbance: ``V = ½ sᵀ M s + ½ ‖θ* − θ‖² / Γ`` never increases.

    Regulation of one joint in zero gravity with no damping makes the unknown function exactly
    ``f = −M Λ q̇``, so ``θ*`` (its least-squares fuzzy approximation) and the approximation error ``ε`` are
    known, and ``W ≥ max |ε|`` gives ``V̇ ≤ −K_D s²`` (docs/paper.md).
    """
    asm = Assembly(2, [(0, 1, 4)], locked=[1])
    params = ModuleParams(damping=0.0)
    M = generate(asm, params).mass_matrix(np.zeros(1))[0, 0]
    gains = replace(controller_config("paper").adaptive, lam=20.0)  # keeps K_D·s(0) below the torque limit
    c_q, w_q = centres(gains.q_range, gains.sets)
    c_qd, w_qd = centres(gains.qd_range, gains.sets)
    grid = [(a, b) for a in np.linspace(-0.2, 0.4, 31) for b in np.linspace(-3, 3, 121)]
    X, xi, mu = np.zeros((len(grid), 25)), np.zeros(25), np.zeros(10)
    for k, (a, b) in enumerate(grid):
        basis(a, b, c_q, c_qd, w_q, w_qd, xi, mu)
        X[k] = xi
    f = np.array([-M * gains.lam * b for _, b in grid])
    theta_star, *_ = np.linalg.lstsq(X, f, rcond=None)
    eps = np.abs(X @ theta_star - f).max()
    ctrl = FuzzyRobustAdaptiveController(replace(gains, phi=0.0, w=1.5 * eps), model_based=False)
    target = lambda t, n: (np.full(n, 0.2), np.zeros(n), np.zeros(n))  # noqa: E731
    V, data = _lyapunov_run(asm, params, ctrl, target, 4000, theta_star[None, :], gravity=False)
    assert V[-1] < 0.6 * V[0]
    assert np.diff(V).max() < 1e-5 * V[0]  # non-increasing up to the time discretisation
    assert abs(data.qpos[0] - 0.2) < 1e-3


def test_lyapunov_function_decreases_model_based_on_an_exact_model():
    """Model-based variant on a plant equal to its nominal model (``f = 0``, so ``θ* = 0``): V never increases."""
    gains = replace(controller_config("paper").adaptive, phi=0.0, w=0.05)
    ctrl = FuzzyRobustAdaptiveController(gains, model_based=True)
    V, _ = _lyapunov_run(Assembly.paper_config("c"), ModuleParams(damping=0.0), ctrl, reference, 3000)
    assert V[-1] < 0.05 * V[0]
    assert np.diff(V).max() < 1e-5 * V[0]


@pytest.mark.parametrize("gains", ["paper", "tuned"])
def test_adaptive_controller_meets_the_papers_error_target_on_config_a(gains):
    """The paper's absolute target (max error ≤ 5 mrad over the last 2 s, disturbed); margins over the
    baselines are reported by ``m2r paper`` / ``m2r compare``, whatever they are, not asserted."""
    from m2r_gym.experiments.paper import SCENARIOS

    dist, mismatch = SCENARIOS["disturbed"]
    traj = simulate(Assembly.paper_config("a"), make_controller("adaptive", gains), dist, mismatch)
    assert metrics(traj, dist)["max_error_last2s"] < 0.005


def test_gain_sets_differ_and_make_controller_uses_the_named_one():
    paper, tuned = controller_config("paper"), controller_config("tuned")
    assert make_controller("pd", "paper").gains == paper.pd and make_controller("pd").gains == tuned.pd
    assert make_controller("adaptive_model_free", tuned).gains == tuned.adaptive_model_free
    assert tuned.pd != paper.pd
    with pytest.raises(ValueError, match="gains"):
        controller_config("best")


def test_experiment_runner_is_reproducible_and_refuses_too_short_runs(tmp_path):
    kw = {"per_count": 0, "seed": 3, "duration": 7.0, "controllers": ("adaptive", "pd"), "configs": ("b",)}
    rows1 = run_paper(tmp_path / "one", progress=False, **kw)
    rows2 = run_paper(tmp_path / "two", progress=False, **kw)
    assert str(rows1) == str(rows2) and len(rows1) == 4  # str: NaN == NaN
    with pytest.raises(ValueError, match="duration"):
        run_paper(tmp_path / "short", progress=False, **{**kw, "duration": 2.0})
    assert (tmp_path / "one" / "results.csv").read_text() == (tmp_path / "two" / "results.csv").read_text()
    header = (tmp_path / "one" / "results.csv").read_text().splitlines()[0]
    assert header == "config,controller,scenario,rms_error,max_error_last2s,recovery_time,rms_torque"
    assert (tmp_path / "one" / "b_disturbed.png").stat().st_size > 10_000


def test_payload_and_mass_spread_change_only_the_plant():
    asm = Assembly.paper_config("a")
    nominal = build_plant(asm)
    heavy = build_plant(asm, mismatch=Mismatch(payload=0.3, mass_spread=0.1), rng=np.random.default_rng(0))
    assert heavy.body("payload").mass[0] == pytest.approx(0.3)
    assert heavy.body_mass.sum() != pytest.approx(nominal.body_mass.sum() + 0.3)  # the spread changed the rest
    assert 0.9 * nominal.body_mass.sum() + 0.3 <= heavy.body_mass.sum() <= 1.1 * nominal.body_mass.sum() + 0.3


def test_disturbance_schedule():
    d = Disturbances()
    assert d.torque(2.9) == 0.0 and d.torque(6.2) == pytest.approx(1.0 + 0.2 * np.sin(2 * np.pi * 6.2))
    assert d.torque(3.25) == pytest.approx(0.2)


@pytest.mark.parametrize("name", ["computed_torque", "adaptive"])
def test_floating_base_laws_are_the_joint_rows_of_mujocos_inverse_dynamics(name):
    """On a free base the model terms are MuJoCo's ``qfrc_inverse`` joint rows at base acceleration 0:
    computed torque's ``M v + C q̇ + G``, and the adaptive law's ``M q̈_r + C q̇_r + G`` at ``q̇_r = q̇``
    (zero error, so ``s = 0`` and only the model term remains; θ starts at 0)."""
    asm = Assembly.paper_config("double_branch")
    params = ModuleParams(damping=0.0, frictionloss=0.0)
    dyn = generate(asm, params, base="free")
    model = build_plant(asm, params, base="free")
    data = mujoco.MjData(model)
    rng = np.random.default_rng(4)
    n = dyn.n_joints
    quat = rng.normal(size=4)
    data.qpos[:] = np.concatenate([[0.1, -0.2, 0.5], quat / np.linalg.norm(quat), rng.uniform(-1, 1, n)])
    data.qvel[:] = rng.normal(size=dyn.nv)
    ctrl = make_controller(name, "paper")
    ctrl.reset(dyn, 1e-3)
    qdd = rng.normal(size=n)
    tau = ctrl.law(0.0, data.qpos, data.qvel, data.qpos[7:], data.qvel[6:], qdd)  # on the reference: e = ė = 0
    data.qacc[:] = np.concatenate([np.zeros(6), qdd])
    mujoco.mj_inverse(model, data)
    np.testing.assert_allclose(tau, data.qfrc_inverse[6:], rtol=1e-9, atol=1e-9)


def test_interface_errors():
    ctrl = make_controller("pd")
    with pytest.raises(RuntimeError, match="reset"):
        ctrl(0.0, *np.zeros((5, 3)))
    ctrl.reset(generate(Assembly.paper_config("a"), base="free"), 1e-3)
    with pytest.raises(ValueError, match=r"q: expected shape \(9,\)"):  # a free base: 7 + 2 coordinates
        ctrl(0.0, np.zeros(2), np.zeros(8), np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="dt: expected a positive"):
        ctrl.reset(DYN, 0.0)
    ctrl.reset(DYN, 1e-3)
    with pytest.raises(ValueError, match=r"qd_d: expected shape \(3,\)"):
        ctrl(0.0, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(2), np.zeros(3))
    with pytest.raises(ValueError, match="expected one of"):
        make_controller("lqr")


@pytest.mark.parametrize(
    ("section", "change", "pattern"),
    [
        ("adaptive", {"lam": "fast"}, r"controller\.adaptive\.lam: expected a number"),
        ("adaptive", {"lamda": 3}, r"unknown key 'lamda'"),
        ("pd", {"gravity_compensation": 1}, r"pd\.gravity_compensation: expected true or false"),
        ("adaptive", {"gamma": -1.0}, r"adaptive\.gamma: must be positive"),
        ("adaptive", {"lam": None}, r"adaptive: missing required key 'lam'"),
        ("pd", {"kp": -5.0}, r"kp: must be a finite non-negative gain"),
        ("computed_torque", {"kd": float("nan")}, r"computed_torque\.kd: expected a finite number"),
        ("computed_torque", {"kp": -1.0}, r"computed_torque\.kp: must be a finite non-negative gain"),
    ],
)
def test_controller_config_errors(section, change, pattern):
    import dataclasses

    doc = dataclasses.asdict(controller_config())
    for key, value in change.items():
        if value is None:
            del doc[section][key]
        else:
            doc[section][key] = value
    with pytest.raises(ConfigError, match=pattern):
        ControllerConfig.from_dict(doc)


def test_controller_config_rejects_unknown_sections():
    with pytest.raises(ConfigError, match="missing required key|unknown key 'mpc'"):
        ControllerConfig.from_dict({"mpc": {}})


def test_random_paper_assemblies_are_test_split_and_dynamically_distinct():
    from m2r_gym.dynamics.classes import dynamics_signature, split_of
    from m2r_gym.experiments.paper import random_test_assemblies

    asms, _ = random_test_assemblies(2, seed=0)
    assert all(split_of(a) == "test" for a in asms)
    assert len({dynamics_signature(a) for a in asms}) == len(asms)
    assert {a.n_modules for a in asms} == {2, 3, 4, 5, 6}


def test_recovery_is_measured_against_the_episodes_own_error_band():
    """No floor: an error band of 1 mrad before the pulse, 3 mrad until 0.2 s after it → recovery 0.2 s."""
    from m2r_gym.experiments.paper import Trajectory

    d = Disturbances()
    t = np.arange(0, 10, 0.001)
    e = np.where(t < d.pulse_start, 0.001, np.where(t < d.pulse_end + 0.2, 0.003, 0.0005))
    z = np.zeros((t.size, 1))
    traj = Trajectory(t, -e[:, None], z, z, z, z)
    assert metrics(traj, d)["recovery_time"] == pytest.approx(0.2, abs=2e-3)
