"""``m2r bench scaling``: cost per dynamics call and per env step for n = 2 … 16 modules, and its growth order.

Expected order for a tree of ``n`` links and depth ``d`` (``d = n`` for a chain): the composite mass
matrix and the Coriolis matrix are O(n·d), inverse dynamics (RNEA) O(n); an env step is 20 MuJoCo steps
(O(n·d) with MuJoCo's sparse factorisation, plus collision detection) and 20 evaluations of the
adaptive law (O(n): ``passivity_torque``). At these sizes a fixed cost per call hides part of the growth,
so the measured exponents (the slope of log cost vs log n) are below the asymptotic ones.

As in the dynamics suite, ``M + C + G`` is reported both as our fused ``terms()`` (1 call) and as our 3
calls, each against Pinocchio's 3 calls; as in the envs suite, an env step is reported both per env step
and per simulated second against Ant-v5 (whose step simulates 50 ms in 5 physics steps, ours 20 ms in
20), from the same timed runs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from m2r_gym.sim.model import build_model
from m2r_gym.tools.bench.dynamics import dynamics_case, dynamics_timings
from m2r_gym.tools.bench.envs import describe_physics, physics_of
from m2r_gym.util.timing import (
    FUSED,
    LOWER_IS_FASTER,
    PIN_MCG,
    THREE,
    env_steps_per_second,
    median_record,
    record,
    timeit_interleaved,
)

SIZES = (2, 4, 6, 8, 12, 16)


def growth_exponent(sizes: list[int], cost: list[float]) -> float:
    """Least-squares slope of log(cost) against log(n): cost ∝ n^exponent."""
    return float(np.polyfit(np.log(sizes), np.log(cost), 1)[0])


def _env_step_us(ant, n_modules: int, repeats: int, steps: int) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Microseconds per env step, per repeat, of Track-v0 residual and pure RL and of ``ant`` (interleaved, so
    load on the machine hits all alike), and what a Track-v0 step simulates (:func:`physics_of`)."""
    import gymnasium as gym

    import m2r_gym.envs  # noqa: F401  (registers the environments)

    envs = {
        "ant": ant,
        "env_residual": gym.make("m2r_gym/Track-v0", n_modules=n_modules, split=None, base_controller="adaptive"),
        "env_pure": gym.make("m2r_gym/Track-v0", n_modules=n_modules, split=None, base_controller=None),
    }
    us: dict[str, list[float]] = {k: [] for k in envs}
    for r in range(repeats):
        for k, env in envs.items():
            us[k].append(1e6 / env_steps_per_second(env, steps, seed=r))
    return {k: np.array(v) for k, v in us.items()}, physics_of(envs["env_residual"])


def _mj_step_us(asm, repeats: int) -> dict[str, np.ndarray]:
    """One MuJoCo step of the assembly's model from rest, with the contact pair list (``"pairs"``) and with
    MuJoCo's broadphase (``"broadphase"``), interleaved."""
    fns = {}
    for key, contact_pairs in (("pairs", True), ("broadphase", False)):
        model = build_model(asm, contact_pairs=contact_pairs)
        data = mujoco.MjData(model)
        fns[key] = lambda model=model, data=data: mujoco.mj_step(model, data)
    return {k: v * 1e6 for k, v in timeit_interleaved(fns, repeats=repeats, inner=200).items()}


def bench_scaling(
    sizes: tuple[int, ...] = SIZES, repeats: int = 15, env_steps: int = 300, plot: str | Path | None = None
) -> list[dict[str, Any]]:
    """Per-call dynamics cost (vs Pinocchio) and per-env-step cost (vs Ant-v5) for each size; growth exponents."""
    import gymnasium as gym

    ant = gym.make("Ant-v5")  # timed beside the Track-v0 envs at every size
    ant_p = physics_of(ant)
    ant_all: list[np.ndarray] = []
    ant_step = f"Ant-v5 env step ({describe_physics(ant_p)}); {LOWER_IS_FASTER}"
    ant_sim = f"Ant-v5 wall time per simulated second (env dt {ant_p['env_dt']:g} s); {LOWER_IS_FASTER}"
    pin_mcg = f"{PIN_MCG}; {LOWER_IS_FASTER}"
    med: dict[int, dict[str, float]] = {}
    records = []
    for n in sizes:
        case = dynamics_case(n, seed=n)
        t = dynamics_timings(case, repeats, inner=100)
        steps_us, track_p = _env_step_us(ant, n, max(repeats // 3, 2), env_steps)
        ant_us = steps_us.pop("ant")
        ant_all.append(ant_us)
        t.update(steps_us)
        mj = _mj_step_us(case["asm"], repeats)
        t["mj_step_x20"], t["mj_step_broadphase_x20"] = 20 * mj["pairs"], 20 * mj["broadphase"]
        med[n] = {k: float(np.median(v)) for k, v in t.items()}
        tag = f"({n} modules)"
        details = {**track_p, **{f"reference_{k}": v for k, v in ant_p.items()}}
        # the same env-step timings per simulated second: [ms of wall time per simulated s]
        sim_ms = t["env_residual"] / track_p["env_dt"] / 1e3
        ant_sim_ms = ant_us / ant_p["env_dt"] / 1e3
        records += [
            median_record(f"{FUSED} {tag}", t["ours_terms"], "us", pin_mcg, t["pin_mcg"]),
            median_record(f"{THREE} {tag}", t["ours_mcg"], "us", pin_mcg, t["pin_mcg"]),
            median_record(
                f"inverse dynamics {tag}", t["ours_rnea"], "us", f"Pinocchio rnea; {LOWER_IS_FASTER}", t["pin_rnea"]
            ),
            median_record(f"Track-v0 residual env step {tag}", t["env_residual"], "us", ant_step, ant_us, details),
            median_record(
                f"Track-v0 residual, wall time per simulated second {tag}", sim_ms, "ms", ant_sim, ant_sim_ms, details
            ),
            median_record(f"Track-v0 pure RL env step {tag}", t["env_pure"], "us", ant_step, ant_us, details),
            median_record(
                f"mj_step, contact pair list {tag}",
                t["mj_step_x20"] / 20,
                "us",
                f"mj_step, MuJoCo broadphase; {LOWER_IS_FASTER}",
                t["mj_step_broadphase_x20"] / 20,
            ),
        ]
    if len(sizes) >= 2:
        ns = list(sizes)
        slope = {k: growth_exponent(ns, [med[n][k] for n in ns]) for k in med[ns[0]]}
        span = f"n = {ns[0]}…{ns[-1]}"
        for key, label, ref_key, ref_label in [
            ("ours_terms", "terms() M+C+G", "pin_mcg", f"{PIN_MCG} exponent"),
            ("ours_rnea", "inverse dynamics", "pin_rnea", "Pinocchio rnea exponent"),
            ("env_residual", "Track-v0 residual env step", "mj_step_x20", "20 MuJoCo steps exponent"),
        ]:
            records.append(record(f"growth exponent of {label} ({span})", slope[key], "-", ref_label, slope[ref_key],
                                  0.0))  # fmt: skip
    if plot is not None:
        ant_label = f"Ant-v5 env step ({describe_physics(ant_p)})"
        plot_scaling(med, float(np.median(np.concatenate(ant_all))), Path(plot), ant_label=ant_label)
    return records


def plot_scaling(
    med: dict[int, dict[str, float]], ant_us: float, path: Path, ant_label: str = "Ant-v5 env step"
) -> None:
    """Two log-log panels: dynamics cost per call, and env-step cost, against the number of modules."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    ns = sorted(med)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for key, label, style in [
        ("ours_terms", "m2r_gym terms(): M+C+G, 1 call", "o-"),
        ("ours_mcg", "m2r_gym mass_matrix+coriolis_matrix+gravity, 3 calls", "o:"),
        ("pin_mcg", "Pinocchio crba+computeCoriolisMatrix+computeGeneralizedGravity, 3 calls", "s--"),
        ("ours_rnea", "m2r_gym inverse_dynamics", "o-"),
        ("pin_rnea", "Pinocchio rnea", "s--"),
        ("mujoco_fwd_fullm", "MuJoCo mj_forward+mj_fullM", "^:"),
    ]:
        ax1.plot(ns, [med[n][key] for n in ns], style, label=label)
    ax1.set_ylabel("time per call [µs]")
    ax1.set_title("Dynamics per call")
    for key, label, style in [
        ("env_residual", "Track-v0 env step, residual (adaptive base)", "o-"),
        ("env_pure", "Track-v0 env step, pure RL", "o--"),
        ("mj_step_x20", "20 × mj_step (contact pair list)", "^:"),
        ("mj_step_broadphase_x20", "20 × mj_step (MuJoCo broadphase)", "v:"),
    ]:
        ax2.plot(ns, [med[n][key] for n in ns], style, label=label)
    ax2.axhline(ant_us, color="gray", ls="-.", label=ant_label)
    ax2.set_ylabel("time per env step [µs]")
    ax2.set_title("Env step (Track-v0: 20 physics steps of 1 ms)")
    for ax in (ax1, ax2):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(ns, [str(n) for n in ns])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("modules")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle("Cost vs assembly size (medians, one run)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
