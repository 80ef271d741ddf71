"""The paper's experiments (docs/paper.md): tracking ``q_d = 0.5 sin(πt/2)`` with friction, disturbance and a pulse.

    m2r paper --out out/paper          # or: from m2r_gym.experiments.paper import run_paper

runs configurations (a), (b), (c) and the double branch with and without friction/disturbance, plus
random held-out assemblies (test split, dynamically distinct), for every controller with one parameter set
(tuned by default, or the paper's); writes ``results.csv``,
``results.md`` and one figure per configuration in the style of the paper's Figures 7–10.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from m2r_gym.control import CONTROLLERS, DEFAULT_GAINS, GAIN_SETS, Controller, controller_config, make_controller
from m2r_gym.dynamics import generate
from m2r_gym.evaluation.protocol import held_out_assemblies
from m2r_gym.evaluation.report import markdown_table
from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.params import ModuleParams, default_params
from m2r_gym.sim.model import build_mjspec
from m2r_gym.sim.plant import (
    NO_DISTURBANCES,
    NO_MISMATCH,
    PAPER_DISTURBANCES,
    Disturbances,
    Mismatch,
    actuator_order,
    build_plant,
    set_friction,
)
from m2r_gym.sim.stability import blown_up

COLUMNS = ("config", "controller", "scenario", "rms_error", "max_error_last2s", "recovery_time", "rms_torque")
SCENARIOS = {
    "nominal": (NO_DISTURBANCES, NO_MISMATCH),
    # friction + disturbance from 3 s, a 1 N·m pulse in [6, 6.5) s, a 0.1 kg payload and ±10 % masses
    "disturbed": (Disturbances(), Mismatch(payload=0.1, mass_spread=0.1)),
}
TARGETS = {"max_error_last2s": 0.005, "rms_vs_pd": 3.0, "rms_vs_ct": 2.0, "recovery_time": 0.5, "random": 0.02}
MIN_DURATION = 7.0  # [s]: the recovery metric needs the pulse (6–6.5 s) and some time after it


def reference(t: float, n: int, amplitude: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q_d = a sin(πt/2)`` on every joint, with its first two derivatives."""
    w = np.pi / 2
    return (np.full(n, amplitude * np.sin(w * t)), np.full(n, amplitude * w * np.cos(w * t)),
            np.full(n, -amplitude * w * w * np.sin(w * t)))  # fmt: skip


@dataclass
class Trajectory:
    """A closed-loop run, sampled at every physics step."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_d: np.ndarray
    qd_d: np.ndarray
    tau: np.ndarray
    unstable: bool = False


def simulate(
    asm: Assembly,
    controller: Controller,
    disturbances: Disturbances = NO_DISTURBANCES,
    mismatch: Mismatch = NO_MISMATCH,
    duration: float = 10.0,
    seed: int = 0,
    params: ModuleParams | None = None,
) -> Trajectory:
    """Track :func:`reference` for ``duration`` seconds on the MuJoCo plant; the controller sees the nominal model."""
    p = default_params() if params is None else params
    dyn = generate(asm, p)
    model = build_plant(asm, p, mismatch, np.random.default_rng(seed))
    data = mujoco.MjData(model)
    dt = model.opt.timestep
    controller.reset(dyn, dt)
    ctrl_of = actuator_order(model, dyn.dof_modules)
    steps = round(duration / dt)
    n = dyn.nv
    rec = {k: np.zeros((steps, n)) for k in ("q", "qd", "q_d", "qd_d", "tau")}
    t_rec = np.arange(steps) * dt
    set_friction(model, p, 0.0, 0.0)
    unstable = False
    for k in range(steps):
        t = k * dt
        if t >= disturbances.start and k and t - dt < disturbances.start:
            set_friction(model, p, disturbances.coulomb, disturbances.viscous)
        q_d, qd_d, qdd_d = reference(t, n)
        tau = controller(t, data.qpos, data.qvel, q_d, qd_d, qdd_d)
        data.ctrl[ctrl_of] = tau
        data.qfrc_applied[:] = disturbances.torque(t)
        rec["q"][k], rec["qd"][k], rec["q_d"][k], rec["qd_d"][k], rec["tau"][k] = data.qpos, data.qvel, q_d, qd_d, tau
        mujoco.mj_step(model, data)
        if blown_up(data.qpos, data.qvel, data.qacc, n, p.q_limit):
            unstable = True
            t_rec, rec = t_rec[: k + 1], {key: v[: k + 1] for key, v in rec.items()}
            break
    return Trajectory(t_rec, rec["q"], rec["qd"], rec["q_d"], rec["qd_d"], rec["tau"], unstable)


def metrics(traj: Trajectory, disturbances: Disturbances = PAPER_DISTURBANCES) -> dict[str, float]:
    """RMS error over [1, T] s, max |e| over the last 2 s, recovery time after the pulse, RMS torque (rad, s, N·m).

    Recovery time: from the end of the pulse until the error stays within the band it had in the 2 s
    before the pulse (one period of ``|q_d|``, after the friction and disturbance set in); 0 when the pulse
    never pushes it out of that band.
    """
    if traj.unstable or traj.q.shape[1] == 0:
        nan = float("nan")
        return {"rms_error": nan, "max_error_last2s": nan, "recovery_time": nan, "rms_torque": nan}
    t, err = traj.t, np.abs(traj.q_d - traj.q).max(axis=1)
    e = traj.q_d - traj.q
    T = t[-1]
    out = {
        "rms_error": float(np.sqrt(np.mean(e[t >= 1.0] ** 2))),
        "max_error_last2s": float(err[t >= T - 2.0].max()),
        "rms_torque": float(np.sqrt(np.mean(traj.tau**2))),
    }
    p0, p1 = disturbances.pulse_start, disturbances.pulse_end
    if disturbances.pulse and p1 < T:
        band = float(err[(t >= p0 - 2.0) & (t < p0)].max(initial=0.0))
        outside = t[(t >= p0) & (err > band)]
        out["recovery_time"] = float(max(0.0, outside.max() - p1)) if outside.size else 0.0
    else:
        out["recovery_time"] = float("nan")
    return out


def reference_is_collision_free(asm: Assembly, samples: int = 41) -> bool:
    """Whether the reference motion itself keeps the assembly clear of self-contact (checked kinematically)."""
    model = build_mjspec(asm).compile()
    data = mujoco.MjData(model)
    for t in np.linspace(0.0, 4.0, samples):  # one period of q_d
        data.qpos[:] = reference(t, model.nq)[0]
        mujoco.mj_forward(model, data)
        if data.ncon:
            return False
    return True


def random_test_assemblies(per_count: int, seed: int) -> tuple[list[Assembly], int]:
    """Up to ``per_count`` held-out (test split) assemblies of each of 2–6 modules with a locked terminal
    module, each a different dynamics class (the 2-module test split has one).

    Assemblies whose reference motion folds them into themselves are skipped (and counted): no controller
    can track a trajectory that passes through the robot's own body.
    """
    rejected: set[str] = set()

    def accept(asm: Assembly) -> bool:
        ok = reference_is_collision_free(asm)
        if not ok:
            rejected.add(asm.canonical_hash())
        return ok

    asms = held_out_assemblies("test", seed, (2, 3, 4, 5, 6), per_count, repeat=False, accept=accept)
    return asms, len(rejected)


def run_paper(
    out: str | Path,
    per_count: int = 4,
    seed: int = 0,
    duration: float = 10.0,
    controllers: tuple[str, ...] = CONTROLLERS,
    configs: tuple[str, ...] = ("a", "b", "c", "double_branch"),
    gains: str | Path = DEFAULT_GAINS,
    progress: bool = True,
) -> list[dict]:
    """Run every experiment with the gain set ``gains``; write ``results.csv``, ``results.md`` and figures
    into ``out``; return the rows."""
    from tqdm import tqdm

    if not MIN_DURATION <= duration < np.inf:  # NaN too
        raise ValueError(f"duration: the metrics need a finite duration of at least {MIN_DURATION} s (the pulse "
                         f"ends at 6.5 s), got {duration}")  # fmt: skip
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(name, Assembly.paper_config(name), scen) for name in configs for scen in SCENARIOS]
    randoms, skipped = random_test_assemblies(per_count, seed) if per_count > 0 else ([], 0)
    for i, asm in enumerate(randoms):
        jobs.append((f"random_{i:02d}_{asm.canonical_hash()[:6]}", asm, "disturbed"))
    rows, trajs = [], {}
    config = controller_config(gains)  # a file read once
    bar = tqdm(total=len(jobs) * len(controllers), desc="paper experiments", disable=not progress)
    for j, (name, asm, scen) in enumerate(jobs):
        dist, mismatch = SCENARIOS[scen]
        for ctrl_name in controllers:
            traj = simulate(asm, make_controller(ctrl_name, config), dist, mismatch, duration, seed=seed + j)
            rows.append({"config": name, "controller": ctrl_name, "scenario": scen, **metrics(traj, dist)})
            if not name.startswith("random"):
                trajs[(name, scen, ctrl_name)] = traj
            bar.update()
    bar.close()
    with open(out / "results.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    note = (f"\n{len(randoms)} random test-split assemblies, one per dynamics class; {skipped} sampled ones were "
            "skipped: their reference motion self-collides.\n")  # fmt: skip
    source = f"configs/{GAIN_SETS[gains].name}" if gains in GAIN_SETS else "a file of m2r tune --out"
    header = f"Gain set: {gains} ({source}).\n\n"
    targets = "## Targets (disturbed scenario, model-based adaptive controller)\n\n" + targets_report(rows)
    (out / "results.md").write_text(header + markdown_report(rows) + "\n" + targets + (note if randoms else ""))
    (out / "targets.md").write_text(header + targets_report(rows) + (note if randoms else ""))
    for (name, scen, ctrl_name), traj in trajs.items():
        if ctrl_name == "adaptive":
            plot_tracking(traj, trajs.get((name, scen, "pd")), f"config {name}, {scen}", out / f"{name}_{scen}.png")
    return rows


def markdown_report(rows: list[dict]) -> str:
    """The results table: every configuration, scenario and controller."""
    header = ["config", "scenario", "controller", "RMS error [rad]", "max error last 2 s [rad]", "recovery [s]",
              "RMS torque [N·m]"]  # fmt: skip
    table = [[r["config"], r["scenario"], r["controller"], f"{r['rms_error']:.5f}", f"{r['max_error_last2s']:.5f}",
              f"{r['recovery_time']:.3f}", f"{r['rms_torque']:.3f}"] for r in rows]  # fmt: skip
    return markdown_table(header, table, "lllrrrr")


def targets_report(rows: list[dict]) -> str:
    """The paper's targets (disturbed scenario, model-based adaptive controller), met or not, and the mean
    RMS error of each controller over the random held-out assemblies."""
    lines = []
    by = {(r["config"], r["controller"], r["scenario"]): r for r in rows}
    for cfg in ("a", "b", "c"):
        ad, pd, ct = (by.get((cfg, c, "disturbed")) for c in ("adaptive", "pd", "computed_torque"))
        if ad is None:
            continue
        checks = [f"max error last 2 s {ad['max_error_last2s']:.2e} rad (target ≤ {TARGETS['max_error_last2s']})",
                  f"recovery {ad['recovery_time']:.3f} s (target < {TARGETS['recovery_time']})"]  # fmt: skip
        if pd:
            checks.append(f"RMS PD/adaptive {pd['rms_error'] / ad['rms_error']:.1f}× (target ≥ {TARGETS['rms_vs_pd']})")
        if ct:
            checks.append(f"RMS CT/adaptive {ct['rms_error'] / ad['rms_error']:.1f}× (target ≥ {TARGETS['rms_vs_ct']})")
        lines.append(f"- config ({cfg}): " + "; ".join(checks))
    rand = [r for r in rows if r["config"].startswith("random")]
    adaptive = [r for r in rand if r["controller"] == "adaptive"]
    if adaptive:
        ok = sum(r["max_error_last2s"] <= TARGETS["random"] for r in adaptive)
        lines.append(f"- random held-out assemblies: {ok}/{len(adaptive)} keep max error last 2 s ≤ "
                     f"{TARGETS['random']} rad (target: at least 90 %)")  # fmt: skip
        means = {c: np.mean([r["rms_error"] for r in rand if r["controller"] == c]) for c in dict.fromkeys(
            r["controller"] for r in rand)}  # fmt: skip
        lines.append("- mean RMS error over them: " + ", ".join(f"{c} {v:.2e} rad" for c, v in means.items()))
    return "\n".join(lines) + "\n"


def plot_tracking(traj: Trajectory, other: Trajectory | None, title: str, path: Path) -> None:
    """Desired vs actual, error, velocity and torque (the paper's Figures 7–10), PD dashed for comparison."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j in range(traj.q.shape[1]):
        c = colors[j % len(colors)]
        axes[0].plot(
            traj.t, traj.q_d[:, j], color="k", lw=0.8, ls=":" if j else "-", label="desired" if j == 0 else None
        )
        axes[0].plot(traj.t, traj.q[:, j], color=c, lw=1.2, label=f"joint {j + 1}")
        axes[1].plot(traj.t, traj.q_d[:, j] - traj.q[:, j], color=c, lw=1.0, label=f"adaptive, joint {j + 1}")
        if other is not None and not other.unstable:
            axes[1].plot(other.t, other.q_d[:, j] - other.q[:, j], color=c, lw=0.8, ls="--",
                         label=f"PD, joint {j + 1}" if j == 0 else None)  # fmt: skip
        axes[2].plot(traj.t, traj.qd_d[:, j], color="k", lw=0.8, ls=":")
        axes[2].plot(traj.t, traj.qd[:, j], color=c, lw=1.0)
        axes[3].plot(traj.t, traj.tau[:, j], color=c, lw=1.0)
    for ax, label in zip(axes, ("q [rad]", "error [rad]", "q̇ [rad/s]", "τ [N·m]"), strict=True):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4)
    axes[1].legend(fontsize=7, ncol=3)
    err = np.abs(traj.q_d - traj.q)
    lim = 3 * float(err[traj.t >= 1.0].max(initial=1e-3))
    axes[1].set_ylim(-lim, lim)
    axes[3].set_xlabel("t [s]")
    axes[0].set_title(f"Fuzzy robust adaptive control — {title}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
