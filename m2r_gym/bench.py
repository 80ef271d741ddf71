"""Benchmarks: each figure is printed beside a reference measured in the same run (machines are noisy)."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from m2r_gym.model import build_mjspec
from m2r_gym.sampling import sample_assembly


def timeit(fn: Callable[[], Any], repeats: int, warmup: int = 3, inner: int = 1) -> np.ndarray:
    """Seconds per call, for each of ``repeats`` batches of ``inner`` calls (batches hide the timer's cost)."""
    for _ in range(warmup):
        fn()
    out = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        out[i] = (time.perf_counter() - t0) / inner
    return out


def record(name: str, value: float, unit: str, reference: str, ref_value: float, spread: float) -> dict[str, Any]:
    """One benchmark figure: ``name, value, unit, reference, ratio`` (value ÷ reference) and its spread."""
    return {
        "name": name,
        "value": value,
        "unit": unit,
        "reference": reference,
        "ratio": value / ref_value if ref_value else float("nan"),
        "spread": spread,
    }


def _iqr(x: np.ndarray) -> float:
    q1, q3 = np.percentile(x, [25, 75])
    return float(q3 - q1)


def bench_build(n_modules: int = 6, repeats: int = 200, seed: int = 0) -> list[dict[str, Any]]:
    """Median time of sample + ``build_mjspec`` + compile, against compiling Gymnasium's ``Ant-v5`` XML."""
    from gymnasium.envs.mujoco import ant_v5

    ant_xml = Path(ant_v5.__file__).parent / "assets" / "ant.xml"
    rng = np.random.default_rng(seed)

    def ours() -> None:
        build_mjspec(sample_assembly(rng, n_modules=n_modules)).compile()

    t_ours = timeit(ours, repeats)
    t_sample = timeit(lambda: sample_assembly(rng, n_modules=n_modules), repeats)
    t_ant = timeit(lambda: mujoco.MjModel.from_xml_path(str(ant_xml)), repeats)
    ref = float(np.median(t_ant)) * 1e3
    return [
        record(f"sample+build+compile ({n_modules} modules)", float(np.median(t_ours)) * 1e3, "ms",
               "compile Ant-v5 XML", ref, _iqr(t_ours) * 1e3),
        record(f"sample only ({n_modules} modules)", float(np.median(t_sample)) * 1e3, "ms",
               "compile Ant-v5 XML", ref, _iqr(t_sample) * 1e3),
        record("compile Ant-v5 XML (reference)", ref, "ms", "compile Ant-v5 XML", ref, _iqr(t_ant) * 1e3),
    ]  # fmt: skip


def _dynamics_case(n_modules: int, seed: int) -> dict[str, Any]:
    """One fixed-base assembly of ``n_modules`` as our generated model, Pinocchio's and MuJoCo's."""
    import tempfile

    import pinocchio as pin

    from m2r_gym.dynamics import generate
    from m2r_gym.model import build_model, export_mjcf

    rng = np.random.default_rng(seed)
    asm = sample_assembly(rng, n_modules=n_modules)
    dyn = generate(asm)
    with tempfile.TemporaryDirectory() as tmp:
        pm = pin.buildModelFromMJCF(str(export_mjcf(asm, Path(tmp) / "m.xml")))
    model = build_model(asm)
    q, qd, qdd = rng.uniform(-1, 1, dyn.nq), rng.normal(size=dyn.nv), rng.normal(size=dyn.nv)
    # Pinocchio's joint order may differ from MuJoCo's: feed it the same state, permuted by joint name
    idx_q = [pm.joints[pm.getJointId(f"m{m}_joint")].idx_q for m in dyn.dof_modules]
    qp, vp, ap = np.zeros(pm.nq), np.zeros(pm.nv), np.zeros(pm.nv)
    qp[idx_q], vp[idx_q], ap[idx_q] = q, qd, qdd
    return {"asm": asm, "dyn": dyn, "data": dyn.create_data(), "pm": pm, "pd": pm.createData(), "model": model,
            "mjdata": mujoco.MjData(model), "q": q, "qd": qd, "qdd": qdd, "qp": qp, "vp": vp, "ap": ap}  # fmt: skip


def _dynamics_timings(c: dict[str, Any], repeats: int) -> dict[str, np.ndarray]:
    """Seconds per call of each dynamics computation on one case, all measured in this run."""
    import pinocchio as pin

    from m2r_gym.dynamics import generate

    dyn, data, pm, pd, q, qd, qdd = c["dyn"], c["data"], c["pm"], c["pd"], c["q"], c["qd"], c["qdd"]
    qp, vp, ap, model, mjd = c["qp"], c["vp"], c["ap"], c["model"], c["mjdata"]
    M = np.zeros((model.nv, model.nv))
    mjd.qpos[:], mjd.qvel[:] = q, qd

    def pin_mcg() -> None:
        pin.crba(pm, pd, qp)
        pin.computeCoriolisMatrix(pm, pd, qp, vp)
        pin.computeGeneralizedGravity(pm, pd, qp)

    def ours_mcg() -> None:
        dyn.mass_matrix(q, data)
        dyn.coriolis_matrix(q, qd, data)
        dyn.gravity(q, data)

    def mujoco_m() -> None:
        mujoco.mj_forward(model, mjd)
        mujoco.mj_fullM(model, mjd, M)

    kw = {"repeats": repeats, "inner": 200}
    return {
        "pin_mcg": timeit(pin_mcg, **kw),
        "ours_mcg": timeit(ours_mcg, **kw),
        "ours_terms": timeit(lambda: dyn.terms(q, qd, data), **kw),
        "pin_rnea": timeit(lambda: pin.rnea(pm, pd, qp, vp, ap), **kw),
        "ours_rnea": timeit(lambda: dyn.inverse_dynamics(q, qd, qdd, data), **kw),
        "mujoco_fwd_fullm": timeit(mujoco_m, **kw),
        "generate": timeit(lambda: generate(c["asm"]), repeats=repeats, inner=5),
        "build_compile": timeit(lambda: build_mjspec(c["asm"]).compile(), repeats=repeats, inner=5),
    }


def bench_dynamics(
    repeats: int = 30, sizes: tuple[int, ...] = (2, 4, 6, 8, 12, 16), plot: str | Path | None = None
) -> list[dict[str, Any]]:
    """Generated ``M + C + G`` and inverse dynamics against Pinocchio and MuJoCo, on the same models, same run."""
    us = 1e6
    records: list[dict[str, Any]] = []
    scaling: dict[int, dict[str, float]] = {}
    for n in sizes:
        t = _dynamics_timings(_dynamics_case(n, seed=n), repeats)
        med = {k: float(np.median(v)) for k, v in t.items()}
        scaling[n] = med
        tag = f"{n} modules"
        pin_mcg = "Pinocchio crba+computeCoriolisMatrix+computeGeneralizedGravity"
        for name, key, ref_name, ref in [
            (f"M+C+G, 3 calls ({tag})", "ours_mcg", pin_mcg, "pin_mcg"),
            (f"M+C+G, fused terms() ({tag})", "ours_terms", pin_mcg, "pin_mcg"),
            (f"inverse dynamics ({tag})", "ours_rnea", "Pinocchio rnea", "pin_rnea"),
            (f"M+C+G, fused terms() vs MuJoCo ({tag})", "ours_terms", "MuJoCo mj_forward+mj_fullM", "mujoco_fwd_fullm"),
        ]:
            records.append(record(name, med[key] * us, "us", ref_name, med[ref] * us, _iqr(t[key]) * us))
        records.append(record(f"generate() ({tag})", med["generate"] * 1e3, "ms", "MjSpec build+compile",
                              med["build_compile"] * 1e3, _iqr(t["generate"]) * 1e3))  # fmt: skip
    if plot is not None:
        _plot_dynamics_scaling(scaling, Path(plot))
    return records


def _plot_dynamics_scaling(scaling: dict[int, dict[str, float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ns = sorted(scaling)
    fig, ax = plt.subplots(figsize=(6, 4))
    for key, label, style in [
        ("ours_terms", "m2r_gym terms(): M+C+G", "o-"),
        ("pin_mcg", "Pinocchio crba+Coriolis+gravity", "s--"),
        ("ours_rnea", "m2r_gym inverse_dynamics", "o-"),
        ("pin_rnea", "Pinocchio rnea", "s--"),
        ("mujoco_fwd_fullm", "MuJoCo mj_forward+mj_fullM", "^:"),
    ]:
        ax.plot(ns, [scaling[n][key] * 1e6 for n in ns], style, label=label)
    ax.set_xlabel("modules")
    ax.set_ylabel("time per call [µs]")
    ax.set_title("Dynamics cost vs assembly size (median, same run)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _env_steps_per_second(env, steps: int, seed: int = 0) -> float:
    """Env steps per second of ``env`` with zero actions (resets included when episodes end)."""
    env.reset(seed=seed)
    action = np.zeros(env.action_space.shape, env.action_space.dtype)
    for _ in range(20):  # warm up (JIT caches, first allocations)
        env.step(action)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - t0)


def rss_mb() -> float:
    """Resident set size of this process [MB] (Linux ``/proc``; NaN elsewhere)."""
    if not Path("/proc/self/status").exists():
        return float("nan")
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def bench_envs(repeats: int = 5, steps: int = 1000, resets: int = 10_000) -> list[dict[str, Any]]:
    """Track-v0 and Reach-v0 env steps/s vs Gymnasium ``Ant-v5`` (interleaved, same run); reset time; RSS growth."""
    import gymnasium as gym

    import m2r_gym  # noqa: F401  (registers the environments)

    ant = gym.make("Ant-v5")
    kw = {"n_modules": 6, "split": None}
    envs = {
        "Track-v0 residual (adaptive base)": gym.make("m2r_gym/Track-v0", **kw),
        "Track-v0 pure RL": gym.make("m2r_gym/Track-v0", base_controller=None, **kw),
        "Reach-v0 residual (adaptive base)": gym.make("m2r_gym/Reach-v0", **kw),
        "Reach-v0 pure RL": gym.make("m2r_gym/Reach-v0", base_controller=None, **kw),
    }
    rates: dict[str, list[float]] = {name: [] for name in ["Ant-v5", *envs]}
    for r in range(repeats):  # interleave, so load on the machine hits every env alike
        rates["Ant-v5"].append(_env_steps_per_second(ant, steps, seed=r))
        for name, env in envs.items():
            rates[name].append(_env_steps_per_second(env, steps, seed=r))
    ref = float(np.median(rates["Ant-v5"]))
    records = [record(f"{name} (6 modules, 20 physics steps/step)", float(np.median(v)), "steps/s", "Ant-v5 steps/s",
                      ref, _iqr(np.array(v))) for name, v in rates.items() if name != "Ant-v5"]  # fmt: skip
    records.append(record("Ant-v5 (reference)", ref, "steps/s", "Ant-v5 steps/s", ref, _iqr(np.array(rates["Ant-v5"]))))

    track = envs["Track-v0 residual (adaptive base)"].unwrapped
    t_reset = timeit(lambda: track.reset(), repeats=max(repeats, 5) * 10)
    t_ant = timeit(lambda: ant.reset(), repeats=max(repeats, 5) * 10)
    name = "Track-v0 reset (6 modules: sample, build, compile, generate)"
    records.append(record(name, float(np.median(t_reset)) * 1e3, "ms", "Ant-v5 reset", float(np.median(t_ant)) * 1e3,
                          _iqr(t_reset) * 1e3))  # fmt: skip
    import gc

    gc.collect()
    before = rss_mb()
    for _ in range(resets):
        track.reset()
    gc.collect()
    grown = rss_mb() - before
    records.append(record(f"RSS growth over {resets} Track-v0 resets", grown, "MB", "target 50 MB", 50.0, 0.0))
    return records


SUITES: dict[str, Callable[..., list[dict[str, Any]]]] = {
    "build": bench_build,
    "dynamics": bench_dynamics,
    "envs": bench_envs,
}


def run(
    suite: str, quick: bool = False, json_path: str | Path | None = None, plot: str | Path | None = None
) -> list[dict[str, Any]]:
    """Run one suite, print a table, and optionally write the JSON records (and the suite's plot)."""
    if suite not in SUITES:
        raise ValueError(f"suite: expected one of {sorted(SUITES)}, got {suite!r}")
    if suite == "dynamics":
        records = bench_dynamics(repeats=5 if quick else 30, sizes=(2, 6) if quick else (2, 4, 6, 8, 12, 16), plot=plot)
    elif suite == "envs":
        records = bench_envs(repeats=2, steps=200, resets=300) if quick else bench_envs()
    else:
        records = bench_build(repeats=20 if quick else 200)
    print(f"{'figure':48s} {'median':>10s} {'IQR':>8s}  {'ratio':>7s}  reference")
    for r in records:
        print(
            f"{r['name']:48s} {r['value']:8.3f} {r['unit']:2s} {r['spread']:8.3f}  {r['ratio']:7.2f}  {r['reference']}"
        )
    if json_path is not None:
        Path(json_path).write_text(json.dumps(records, indent=2))
    return records
