"""The main job: the analytic controllers and the learned agents on the same held-out assemblies, for every task.

    m2r compare --out out/compare          # or: python baselines/evaluate.py --out out/compare
    m2r compare --env m2r_gym/Locomotion-v0 --out out/locomotion
    m2r compare --env m2r_gym/Reach-v0 --out out/reach

One skeleton for Track-v0, Reach-v0 and Locomotion-v0 (:func:`compare`): check the inputs, load the agents,
draw the protocol's assemblies, warm up, prepare the methods that need each assembly's own work (an oracle's
tuning, a gait search: :mod:`m2r_gym.experiments.preparation`), run every method's episodes, bootstrap, write.
What differs between the tasks is their :class:`~m2r_gym.evaluation.tasks.Task`: methods, metric, columns, report.

Track-v0 runs its protocol's test set (``configs/protocol.yaml``: test-split assemblies stratified by module count,
never used for development) for PD, computed torque and the adaptive controller (model-based and model-free) with
tuned gains (``configs/tuned.yaml``) and with the paper's (``*_paper``), pure RL, and residual RL over the tuned
adaptive controller; on request (``--methods``) also with the gains tuned with the hardware effects on
(``*_realism``) and the oracle bounds (``adaptive_oracle_gains``, ``adaptive_informed``; docs/results.md,
"Headroom"). Locomotion-v0 runs the locomotion protocol (``configs/protocol_locomotion.yaml``) with the forward
speed as the score (higher is better) and speed ratios as gains; Reach-v0 its own (``configs/protocol_reach.yaml``,
the final tip–target distance). Writes ``results.csv`` and ``gains.csv`` (stratified bootstrap CIs over
assemblies, rliable), ``results.md``, ``episodes.json`` and figures.

With ``use_ray=True`` (``m2r compare --ray [--address ADDR]``) the episodes (and the searches) run as Ray tasks,
one per method and assembly, through the same function as the serial run; every episode is seeded by the
protocol, so the results are bit-identical (docs/scaling.md).

Loading an agent unpickles code: only load agent files you trust. By default the agents shipped in
``m2r_gym/agents/`` are loaded, and nothing else.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from m2r_gym.evaluation.methods import (
    LEARNED,
    ORACLES,
    SUMMARY_TRIALS,
    TRIAL_METHODS,
    best_analytic,
    headroom_base,
    tracking_options,
    trial_label,
)
from m2r_gym.evaluation.protocol import Protocol
from m2r_gym.evaluation.provenance import machine
from m2r_gym.evaluation.report import (
    EVENT_COLUMNS,
    GAIN_COLUMNS,
    TRIAL_COLUMNS,
    TRIAL_SUMMARY_COLUMNS,
    headroom_lines,
    plot_bars,
    plot_example,
    plot_profiles,
    plot_trials,
    result_rows,
    results_markdown,
    trial_means,
    trial_rows,
    trial_summary_rows,
    trials_markdown,
    write_csv,
)
from m2r_gym.evaluation.rollout import padding
from m2r_gym.evaluation.tasks import LOCOMOTION, REACH, TRACK, Task, run_method, task
from m2r_gym.experiments.preparation import Budgets, preparations
from m2r_gym.learning.agent import LOCOMOTION_AGENTS, ZERO_RESIDUAL, Agent, ZeroResidual, shipped_agents
from m2r_gym.util.distributed import map_jobs, workers_session
from m2r_gym.util.extras import require
from m2r_gym.util.resources import checkout

FIGURES = {TRACK: ("rms_error.png", "performance_profile.png", "example_trajectory.png"),
           REACH: ("final_distance.png",), LOCOMOTION: ("forward_speed.png",)}  # fmt: skip


def outputs(env: str = TRACK) -> tuple[str, ...]:
    """The files :func:`compare` writes for ``env`` (with events, Track-v0 adds ``post_event_gains.csv``)."""
    return ("results.csv", "gains.csv", "results.md", "episodes.json", *FIGURES[task(env).env_id])


def shipped(env: str, overrides: Mapping[str, Any]) -> dict[str, Path | str]:
    """The shipped agent of each learned method of ``env`` under a condition (Track-v0: those trained for its
    hardware or events, :func:`~m2r_gym.learning.agent.shipped_agents`; Reach-v0 ships none)."""
    if env == TRACK:
        return shipped_agents(overrides.get("realism"), overrides.get("reconfigure_prob", 0.0))
    return dict(LOCOMOTION_AGENTS) if env == LOCOMOTION else {}


def _load_agents(t: Task, methods: tuple[str, ...], agents: Mapping[str, str | Path], p: Protocol,
                 overrides: Mapping[str, Any], progress: bool) -> dict[str, Agent]:  # fmt: skip
    """The agents of the learned ``methods``, checked to have been trained on the protocol's env and to have
    room for its assemblies (any size for a morphology-aware policy; an MLP needs the slots)."""
    names = [m for m in methods if m in t.learned]
    missing = [m for m in names if m not in agents]
    if missing:
        raise ValueError(f"agents: {', '.join(missing)} needs an agent (none is shipped for {t.name})")
    if progress and names:
        print(f"loading the agents: {', '.join(f'{m} from {agents[m]}' for m in names)} ...", flush=True)
    loaded = {m: zero_residual(overrides) if agents[m] == ZERO_RESIDUAL else Agent.load(agents[m]) for m in names}
    for m, agent in loaded.items():
        if agent.run.get("env", TRACK) != p.env:
            raise ValueError(f"agent: the {m} agent was trained on {agent.run.get('env')}, not {p.env}")
        padding(p.n_modules, agent, locked_terminal=p.locked_terminal, **overrides)  # a clear error now
    return loaded


def zero_residual(overrides: Mapping[str, Any]) -> ZeroResidual:
    """``residual_rl`` as the zero residual over the condition's baseline, with that baseline's gains
    (``adaptive_realism``'s with a hardware preset, else ``adaptive``'s: ``m2r compare --gains``' if given)."""
    baseline = "adaptive_realism" if overrides.get("realism") else "adaptive"
    return ZeroResidual(tracking_options(baseline, None, overrides)["controller_gains"])


def _load_student(path: str | Path):
    """The gait student of ``cpg_distilled`` (:class:`~m2r_gym.learning.gait_student.GaitStudent`)."""
    require("torch", "cpg_distilled")
    from m2r_gym.learning.gait_student import GaitStudent

    return GaitStudent.load(path)


def agent_label(path: str | Path) -> str:
    """An agent's folder as ``episodes.json`` records it: relative to the repository when inside it, so that
    every clone writes the same file."""
    if path == ZERO_RESIDUAL:
        return ZERO_RESIDUAL
    p, repo = Path(path).resolve(), checkout()
    return str(p.relative_to(repo)) if repo is not None and p.is_relative_to(repo) else str(path)


def with_module_counts(p: Protocol, n_modules: tuple[int, int] | None) -> Protocol:
    """``p`` on the assemblies of ``n_modules[0]`` to ``n_modules[1]`` modules (same seeds and split per
    module count; ``None``: ``p`` itself)."""
    if n_modules is None:
        return p
    lo, hi = n_modules
    if not 2 <= lo <= hi:
        raise ValueError(f"n_modules: expected 2 <= LO <= HI, got {lo} {hi}")
    return dataclasses.replace(p, module_counts=tuple(range(lo, hi + 1)))


def _warm_up(methods: tuple[str, ...], step: Callable[[str], object], progress: bool) -> None:
    """``step(method)`` (one agent step of ``method``'s episode) for every method, before the evaluation's
    progress bar: numba compiles the simulation and control kernels at their first call, which takes a minute
    or two on the first run after an install (later runs read its cache), and says so."""
    import time

    if progress:
        print("warming up: one agent step of each method (numba compiles the simulation and control kernels at "
              "their first call: a minute or two on the first run after an install, then read from its cache) ...",
              end=" ", flush=True)  # fmt: skip
    start = time.perf_counter()
    for method in methods:
        step(method)
    if progress:
        print(f"ready in {time.perf_counter() - start:.1f} s", flush=True)


def _run_methods(methods: tuple[str, ...], episodes: list[list[int]], run: Callable[[tuple[str, int]], list],
                 progress: bool, remote: bool) -> dict[str, list]:  # fmt: skip
    """``run((method, a))``, the episodes of ``method`` on assembly ``a`` (with seeds ``episodes[a]``), for every
    method and assembly, here or as Ray tasks (:func:`~m2r_gym.util.distributed.map_jobs`), under one progress bar;
    results as ``{method: [assembly][episode]}``."""
    from tqdm import tqdm

    jobs = [(m, a) for m in methods for a in range(len(episodes))]
    total = len(methods) * sum(map(len, episodes))
    with tqdm(total=total, desc="compare", disable=not progress) as bar:
        rows = iter(map_jobs(run, jobs, remote, on_result=lambda job, row: bar.update(len(row))))
    return {m: [next(rows) for _ in episodes] for m in methods}


def compare(
    out: str | Path,
    env: str | Task = TRACK,
    agents: Mapping[str, str | Path] | None = None,
    methods: tuple[str, ...] | None = None,
    protocol: Protocol | None = None,
    overrides: Mapping[str, Any] | None = None,
    budgets: Budgets | None = None,
    progress: bool = True,
    use_ray: bool = False,
    address: str | None = None,
    episode_set: str = "test",
) -> list[dict]:
    """Evaluate ``methods`` (default: the task's) of ``env`` on the protocol's test set (or ``episode_set``: the
    validation set for development); write the results into ``out``; return the rows.

    ``agents``: method → agent folder, in place of the shipped agents (``cpg_distilled``: the gait student's
    folder). ``overrides``: env options every method meets, the condition (Track-v0: ``reconfigure_prob`` and
    ``reconfigure_kinds``, attach/detach events on the episode seed's schedule; every task: ``realism``, a
    hardware preset with the same draws for every method); with events the results add the events, the error in
    the 1 s after each and the unstable episodes. ``budgets``: what the per-assembly searches of the oracles and
    gait methods may spend (:mod:`m2r_gym.experiments.preparation`). ``use_ray``: the searches and episodes as
    Ray tasks, on a local Ray or the cluster at ``address``, with the same results.
    """
    from tqdm import tqdm

    from m2r_gym.evaluation import statistics

    t = task(env)
    p = t.protocol() if protocol is None else protocol
    if p.env != t.env_id:
        raise ValueError(f"protocol: {p.env}'s, not {t.env_id}'s")
    methods = t.default_methods if methods is None else tuple(methods)
    unknown = [m for m in methods if m not in t.methods]
    if unknown or not methods:
        raise ValueError(f"methods: unknown {unknown}; expected some of {t.methods}")
    overrides = t.check_overrides(overrides or {})  # a clear error for a bad kind or preset before any work
    statistics.rliable()  # a missing extra fails now, not after every episode
    agents = {**shipped(t.env_id, overrides), **(agents or {})}
    budgets = budgets or Budgets()
    wants_student = {"cpg_distilled", "trials_cmaes_student"} & set(methods)
    student = _load_student(agents["cpg_distilled"]) if wants_student else None
    prep = preparations(methods, p, overrides, budgets, student)
    # the rows: every method, a trial method once per trial budget ("trials_cmaes@8")
    labels = {
        label: trial_label(label)
        for m in methods
        for label in ([f"{m}@{k}" for k in sorted(set(budgets.trials))] if m in TRIAL_METHODS else [m])
    }
    session = workers_session(use_ray, address)  # entered once the inputs are checked
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    loaded = _load_agents(t, methods, agents, p, overrides, progress)
    if progress:
        print(f"drawing {t.name} protocol v{p.version}'s {episode_set} assemblies ...", flush=True)
    assemblies, strata = p.assemblies(episode_set), p.strata(episode_set)
    n_eps, seeds = p.episode_set(episode_set).episodes, p.seeds(episode_set)
    prepared: dict[str, list] = {m: [pr.make(a) for a in assemblies] for m, pr in prep.items() if not pr.search}

    def run(job: tuple[str, int]) -> list:
        label, a = job
        method, trials = labels[label]
        own = [prep[method].options(prepared[method][a], trials)] if method in prep else None
        return run_method(t, method, assemblies[a : a + 1], seeds[a : a + 1], p.episode_seconds, p.n_modules,
                          loaded.get(method), overrides, own)[0]  # fmt: skip

    if not use_ray:  # Ray's workers compile in their own processes
        one_step = 1.0 / t.env.Config.control_hz
        warm = tuple(m for m in methods if m not in t.per_assembly)
        _warm_up(warm, lambda m: run_method(t, m, assemblies[:1], [seeds[0][:1]], one_step, p.n_modules, loaded.get(m),
                                            overrides), progress)  # fmt: skip
    with session:
        for method, pr in ((m, pr) for m, pr in prep.items() if pr.search):
            with tqdm(total=len(assemblies), desc=pr.label, disable=not progress) as bar:
                prepared[method] = map_jobs(pr.make, assemblies, use_ray, on_result=lambda job, r: bar.update())
        results = _run_methods(tuple(labels), seeds, run, progress, use_ray)
    scores, boot = t.scores(results), p.bootstrap
    summary = statistics.summarize(scores, strata, **boot)
    pairs = t.pairs(tuple(labels), overrides)
    gains = statistics.gains(scores, strata, pairs, **boot, higher_is_better=t.higher_is_better)
    rows = result_rows(t.report, results, summary, p.env, p.success)
    events = overrides.get("reconfigure_prob", 0.0) > 0
    write_csv(out / "results.csv", rows, (*t.report.columns, *(EVENT_COLUMNS if events else ())))
    write_csv(out / "gains.csv", [{k: g[k] for k in GAIN_COLUMNS} for g in gains], GAIN_COLUMNS)
    post_gains = _post_event_gains(results, pairs, strata, boot, out) if events else []
    oracles, base = [m for m in methods if m in ORACLES], headroom_base(overrides)
    headroom = headroom_lines(gains, oracles, base) + headroom_lines(post_gains, oracles, base,
                                                                     " in the 1 s after events")  # fmt: skip
    best = best_analytic(methods, overrides.get("controller_gains", "tuned")) if t.env_id != LOCOMOTION else None
    per = statistics.per_stratum(scores, strata, **boot)
    (out / "results.md").write_text(results_markdown(t.report, rows, gains, per, len(assemblies), n_eps, p.success,
                                                     best, events, headroom, post_gains))  # fmt: skip
    meta = {"protocol": p.version, "env": p.env, "set": episode_set, "module_counts": list(p.module_counts),
            "assemblies": [a.to_dict() for a in assemblies], "seeds": seeds, "episode_seconds": p.episode_seconds,
            **({"best_analytic": best} if best else {}), **overrides,
            "agents": {m: agent_label(agents[m]) for m in [*loaded, *(["cpg_distilled"] if student else [])]},
            t.metric: {m: v.tolist() for m, v in scores.items()},
            **{k: {m: [[getattr(ep, k) for ep in row] for row in eps] for m, eps in results.items()}
               for k in t.report.per_episode},
            "machine": machine()}  # fmt: skip
    for method, pr in prep.items():
        for key, value in pr.record(prepared[method]).items():
            meta[key] = {**meta[key], **value} if isinstance(value, dict) and key in meta else value
    if budgets.trials:
        meta["trial_budgets"] = sorted(set(budgets.trials))
    (out / "episodes.json").write_text(json.dumps(meta, indent=1))
    _figures(t, p, episode_set, overrides, rows, results, scores, strata, out)
    if budgets.trials and any(k is not None for _, k in labels.values()):
        _trial_outputs(labels, scores, strata, summary, gains, boot, out)
    return rows


def _trial_outputs(labels: dict[str, tuple[str, int | None]], scores: dict[str, np.ndarray], strata: np.ndarray,
                   summary: dict, gains: list[dict], boot: dict, out: Path) -> None:  # fmt: skip
    """The trial budget's outputs: ``trials.csv`` (speed against trials, each method, with CIs and its ratios to
    the one-for-all gait and to the cold search at the same budget), each method's mean over
    :data:`~m2r_gym.evaluation.methods.SUMMARY_TRIALS` (``trials_summary.csv``), a plot (log trials) and a
    section of ``results.md``."""
    from m2r_gym.evaluation import statistics

    rows = trial_rows(labels, summary, gains)
    write_csv(out / "trials.csv", rows, TRIAL_COLUMNS)
    means = trial_means(labels, scores)
    mean_pairs = [(m, "trials_cmaes") for m in means if m != "trials_cmaes"] if "trials_cmaes" in means else []
    mean_summary = statistics.summarize(means, strata, **boot) if means else {}
    mean_gains = statistics.gains(means, strata, mean_pairs, **boot, higher_is_better=True) if mean_pairs else []
    used = sorted({k for _, k in labels.values() if k in SUMMARY_TRIALS})
    summary_rows = trial_summary_rows(mean_summary, mean_gains, used)
    write_csv(out / "trials_summary.csv", summary_rows, TRIAL_SUMMARY_COLUMNS)
    plot_trials(rows, out / "trials.png")
    with open(out / "results.md", "a") as f:
        f.write("\n" + trials_markdown(rows, summary_rows))


def _post_event_gains(results: dict, pairs: list, strata: np.ndarray, boot: dict, out: Path) -> list[dict]:
    """The gains of the methods an event concerns (learned ones and oracles) on the error in the 1 s after each
    event, written to ``post_event_gains.csv`` (none unless every episode met an event)."""
    from m2r_gym.evaluation import statistics

    post = {m: np.array([[ep.post_event_rms for ep in row] for row in eps]) for m, eps in results.items()}
    concerned = [(m, r) for m, r in pairs if m in (*LEARNED, *ORACLES) and r not in ORACLES]
    if not concerned or not all(np.isfinite(v).all() for v in post.values()):
        return []
    gains = statistics.gains(post, strata, concerned, **boot)
    write_csv(out / "post_event_gains.csv", [{k: g[k] for k in GAIN_COLUMNS} for g in gains], GAIN_COLUMNS)
    return gains


def _figures(t: Task, p: Protocol, episode_set: str, overrides: Mapping[str, Any], rows: list[dict], results: dict,
             scores: dict[str, np.ndarray], strata: np.ndarray, out: Path) -> None:  # fmt: skip
    """The bar chart of every task; for Track-v0 also the performance profiles and an example trajectory."""
    from m2r_gym.evaluation import statistics

    lo, hi = p.n_modules
    sizes = "" if p.module_counts == t.protocol().module_counts else f", {lo}–{hi} modules"
    kinds = tuple(overrides.get("reconfigure_kinds", ("payload",)))
    kinds = "" if kinds == ("payload",) else f" ({'+'.join(kinds)})"
    events = f", {overrides['reconfigure_prob']:g} events/step{kinds}" if overrides.get("reconfigure_prob") else ""
    events += f", realism={overrides['realism']}" if overrides.get("realism") else ""
    title = f"{t.name}, protocol v{p.version} {episode_set} set{sizes}{events} (mean, 95 % bootstrap CI)"
    bars, *others = FIGURES[t.env_id]
    plot_bars(rows, out / bars, title, key=f"{t.metric}_mean", label=t.report.label, log=not t.higher_is_better)
    if others:
        taus = np.geomspace(max(min(e.min() for e in scores.values()) * 0.8, 1e-8), 1.0, 200)
        plot_profiles(statistics.performance_profiles(scores, strata, taus, **p.bootstrap), taus, out / others[0])
        dt = 1.0 / t.env.Config.control_hz  # the agents' step
        plot_example(results, dt, out / others[1], ("adaptive", "residual_rl", "pd", "adaptive_paper"))
