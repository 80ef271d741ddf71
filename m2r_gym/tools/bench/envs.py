"""``m2r bench envs``: Track-v0 / Reach-v0 / Locomotion-v0 vs Gymnasium ``Ant-v5`` in the same run; reset time.

An env step is not the same work in both: a Track-v0 / Reach-v0 step is 20 physics steps of 1 ms (0.02 s
simulated, fixed-base arm, with the base controller at every physics step), an Ant-v5 step 5 of 10 ms
(0.05 s simulated, floating quadruped). Locomotion-v0 is the like-for-like one: a floating base with floor
contacts, as Ant-v5, but 20 physics steps of 1 ms with the base controller at each. So each env is
reported three ways, from the same timed runs:

* env steps per second (what an RL algorithm sees per sample), ratio > 1: ours faster;
* simulated seconds per wall-clock second (env steps/s × the env's ``dt``), ratio > 1: ours faster;
* wall time per physics step (wall time per env step ÷ physics steps per env step: ``substeps`` here,
  ``frame_skip`` for Ant-v5), ratio < 1: ours cheaper.

``dt`` and the physics steps per env step are read from the envs (``env.unwrapped.dt``, ``substeps``,
``frame_skip``, the model's timestep) and stored in each record's ``details``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from m2r_gym.util.timing import (
    HIGHER_IS_FASTER,
    compile_ant_ms,
    env_steps_per_second,
    median_record,
    timeit,
)

ENV_KWARGS = {"n_modules": 6, "split": None}  # the benchmark assembly size of every env figure


def make_envs() -> dict[str, Any]:
    """The benchmarked envs (6 modules, 20 physics steps per env step), keyed by figure name."""
    import gymnasium as gym

    import m2r_gym.envs  # noqa: F401  (registers the environments)

    return {
        "Track-v0 residual (adaptive base)": gym.make("m2r_gym/Track-v0", **ENV_KWARGS),
        "Track-v0 pure RL": gym.make("m2r_gym/Track-v0", base_controller=None, **ENV_KWARGS),
        "Reach-v0 residual (adaptive base)": gym.make("m2r_gym/Reach-v0", **ENV_KWARGS),
        "Reach-v0 pure RL": gym.make("m2r_gym/Reach-v0", base_controller=None, **ENV_KWARGS),
        "Locomotion-v0 residual (adaptive base)": gym.make("m2r_gym/Locomotion-v0", **ENV_KWARGS),
    }


def physics_of(env) -> dict[str, Any]:
    """What one env step simulates: ``env_dt`` [s], ``physics_steps`` per env step, ``physics_dt`` [s].

    Read from the env: ``substeps`` (m2r_gym) or ``frame_skip`` (Gymnasium's MuJoCo envs) and ``dt``.
    """
    u = env.unwrapped
    steps = getattr(u, "substeps", None)
    if steps is None:
        steps = u.frame_skip
    return {"env_dt": float(u.dt), "physics_steps": int(steps), "physics_dt": float(u.dt) / int(steps)}


def describe_physics(p: dict[str, Any]) -> str:
    """``"20 × 1 ms physics steps"`` for the :func:`physics_of` of an env."""
    return f"{p['physics_steps']} × {p['physics_dt'] * 1e3:g} ms physics steps"


def bench_envs(repeats: int = 15, steps: int = 400) -> list[dict[str, Any]]:
    """Each env vs ``Ant-v5`` (interleaved, so machine load hits all alike): env steps/s, simulated seconds
    per second and wall time per physics step, from the same timed runs; and reset times.

    Many short interleaved repeats rather than a few long ones: a burst of load on the machine then spoils
    a few repeats of every env, and the medians stay comparable.
    """
    import gymnasium as gym

    ant = gym.make("Ant-v5")
    envs = make_envs()
    rates: dict[str, list[float]] = {name: [] for name in ["Ant-v5", *envs]}
    for r in range(repeats):
        rates["Ant-v5"].append(env_steps_per_second(ant, steps, seed=r))
        for name, env in envs.items():
            rates[name].append(env_steps_per_second(env, steps, seed=r))
    physics = {"Ant-v5": physics_of(ant), **{name: physics_of(env) for name, env in envs.items()}}

    def derived(name: str) -> dict[str, np.ndarray]:
        """Per repeat: env steps/s, simulated s per wall-clock s, µs of wall time per physics step."""
        rate, p = np.asarray(rates[name]), physics[name]
        return {"rate": rate, "sim": rate * p["env_dt"], "per_step": 1e6 / rate / p["physics_steps"]}

    ant_p, ant_d = physics["Ant-v5"], derived("Ant-v5")
    ant_steps = describe_physics(ant_p)
    refs = {
        "rate": f"Ant-v5 env steps/s ({ant_steps}); {HIGHER_IS_FASTER}",
        "sim": f"Ant-v5 simulated s per wall-clock s (env dt {ant_p['env_dt']:g} s); {HIGHER_IS_FASTER}",
        "per_step": f"Ant-v5 wall time per physics step (env step ÷ frame_skip {ant_p['physics_steps']}); "
        "ratio < 1: ours cheaper",
    }
    records = []
    for name in envs:
        d, p = derived(name), physics[name]
        details = {**p, **{f"reference_{k}": v for k, v in ant_p.items()}}
        records += [
            median_record(
                f"{name} (6 modules, {describe_physics(p)}), env steps/s",
                d["rate"],
                "steps/s",
                refs["rate"],
                ant_d["rate"],
                details,
            ),
            median_record(
                f"{name} (6 modules), simulated s per wall-clock s",
                d["sim"],
                "sim s/s",
                refs["sim"],
                ant_d["sim"],
                details,
            ),
            median_record(
                f"{name} (6 modules), wall time per physics step",
                d["per_step"],
                "us",
                refs["per_step"],
                ant_d["per_step"],
                details,
            ),
        ]
    records.append(median_record("Ant-v5 (reference)", rates["Ant-v5"], "steps/s", refs["rate"], rates["Ant-v5"],
                                 ant_p))  # fmt: skip

    # reset = sample + build + compile + generate: compiling one Ant-v5 model is the like-for-like reference
    n = max(repeats, 5) * 4
    t_compile = compile_ant_ms(n)
    for name in ("Track-v0 residual (adaptive base)", "Reach-v0 residual (adaptive base)",
                 "Locomotion-v0 residual (adaptive base)"):  # fmt: skip
        env = envs[name].unwrapped
        t_reset = timeit(lambda env=env: env.reset(), repeats=n) * 1e3
        rest = ", rest on the floor" if name.startswith("Locomotion") else ""
        label = f"{name.split()[0]} reset (6 modules: sample, build, compile, generate{rest})"
        records.append(median_record(label, t_reset, "ms", "compile Ant-v5 XML; ratio < 1: ours faster", t_compile))
    # the training envs draw from the train split: each new assembly's dynamics signature is computed once
    import gymnasium as gym

    env = gym.make("m2r_gym/Track-v0", **{**ENV_KWARGS, "split": "train"}).unwrapped
    env.reset(seed=0)
    t_reset = timeit(env.reset, repeats=n) * 1e3
    records.append(median_record("Track-v0 reset, split='train' (+ the dynamics signature of each draw)", t_reset,
                                 "ms", "compile Ant-v5 XML; ratio < 1: ours faster", t_compile))  # fmt: skip
    return records
