"""The main job: the analytic controllers and the learned agents on the same held-out assemblies.

    m2r compare --out out/compare          # or: python baselines/evaluate.py --out out/compare
    m2r compare --env m2r_gym/Locomotion-v0 --out out/locomotion

Runs protocol v2's test set (``configs/protocol.yaml``: test-split assemblies stratified by module count,
never used for development) for every method: PD, computed torque and the adaptive controller
(model-based and model-free) with tuned gains (``configs/tuned.yaml``) and with the paper's
(``*_paper``), pure RL, and residual RL over the tuned adaptive controller. Writes ``results.csv`` and
``gains.csv`` (stratified bootstrap CIs over assemblies, rliable), ``results.md``, a bar chart,
performance profiles and an example trajectory.

With ``--env m2r_gym/Locomotion-v0`` it runs the locomotion protocol's test set
(``configs/protocol_locomotion.yaml``) for ``cpg`` (the one-for-all gait), ``cpg_cmaes`` (a gait searched
per test assembly with CMA-ES: an upper reference), ``pure_rl`` and ``residual_rl`` (over ``cpg``), and
writes the same files with the forward speed as the score (higher is better) and speed ratios as gains.

Loading an agent unpickles code: only load agent files you trust. By default the agents shipped in
``m2r_gym/agents/`` are loaded, and nothing else.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from m2r_gym.control import CONTROLLERS, controller_config
from m2r_gym.evaluation.agent import DEFAULT_AGENTS, LOCOMOTION_AGENTS, Agent
from m2r_gym.evaluation.episodes import ANALYTIC, ANALYTIC_PAPER, LEARNED, METHODS, Episode, padding, run_method
from m2r_gym.evaluation.locomotion import LOCOMOTION_LEARNED, LOCOMOTION_METHODS, run_locomotion_method
from m2r_gym.evaluation.protocol import Protocol, default_protocol
from m2r_gym.evaluation.report import (
    COLUMNS,
    EVENT_COLUMNS,
    GAIN_COLUMNS,
    LOCOMOTION_COLUMNS,
    locomotion_markdown,
    locomotion_rows,
    plot_bars,
    plot_example,
    plot_profiles,
    result_rows,
    results_markdown,
    write_csv,
)

DEFAULT_METHODS = (*ANALYTIC, *ANALYTIC_PAPER, *LEARNED)
OUTPUTS = ("results.csv", "gains.csv", "results.md", "episodes.json", "rms_error.png", "performance_profile.png",
           "example_trajectory.png")  # fmt: skip
LOCOMOTION = "m2r_gym/Locomotion-v0"
LOCOMOTION_OUTPUTS = ("results.csv", "gains.csv", "results.md", "episodes.json", "forward_speed.png")


def best_analytic() -> str:
    """The tuned analytic controller with the lowest tuning-set error (``configs/tuned.yaml``'s studies):
    chosen before any test episode is run."""
    studies = controller_config("tuned").study
    scored = {name: studies[name]["rms_error"] for name in CONTROLLERS if name in studies}
    if not scored:
        raise ValueError("configs/tuned.yaml has no study summaries: run m2r tune all")
    return min(scored, key=scored.get)


def gain_pairs(methods: tuple[str, ...], best: str) -> list[tuple[str, str]]:
    """Each learned method over the best analytic controller and over the adaptive one; the adaptive
    controller over every other analytic method (the margins the paper claims)."""
    pairs = []
    for m in (m for m in methods if m in LEARNED):
        pairs += [(m, ref) for ref in dict.fromkeys((best, "adaptive")) if ref in methods]
    if "adaptive" in methods:
        pairs += [("adaptive", ref) for ref in methods if ref not in (*LEARNED, "adaptive")]
    return pairs


def _load_agents(methods, learned, agents, p: Protocol, reconfigure_prob: float = 0.0) -> dict[str, Agent]:
    """The agents of the learned ``methods``, checked to have been trained on the protocol's env and to have
    room for its assemblies (any size for a morphology-aware policy; an MLP needs the slots)."""
    loaded = {m: Agent.load(agents[m]) for m in methods if m in learned}
    for m, agent in loaded.items():
        if agent.run.get("env", "m2r_gym/Track-v0") != p.env:
            raise ValueError(f"agent: the {m} agent was trained on {agent.run.get('env')}, not {p.env}")
        padding(p.n_modules, reconfigure_prob, agent, p.locked_terminal)  # a clear error before any episode
    return loaded


def with_module_counts(p: Protocol, n_modules: tuple[int, int] | None) -> Protocol:
    """``p`` on the assemblies of ``n_modules[0]`` to ``n_modules[1]`` modules (same seeds and split per
    module count; ``None``: ``p`` itself)."""
    if n_modules is None:
        return p
    lo, hi = n_modules
    if not 2 <= lo <= hi:
        raise ValueError(f"n_modules: expected 2 <= LO <= HI, got {lo} {hi}")
    return dataclasses.replace(p, module_counts=tuple(range(lo, hi + 1)))


def _run_methods(methods: tuple[str, ...], episodes: int, run: Callable[[str, Callable[[], None]], list],
                 progress: bool) -> dict[str, list]:  # fmt: skip
    """``run(method, on_episode)`` for every method (``episodes`` each), under one progress bar."""
    from tqdm import tqdm

    results = {}
    with tqdm(total=len(methods) * episodes, desc="compare", disable=not progress) as bar:
        for method in methods:
            bar.set_postfix_str(method)
            results[method] = run(method, bar.update)
    return results


def compare_locomotion(
    out: str | Path,
    agents: dict[str, str | Path] | None = None,
    methods: tuple[str, ...] = LOCOMOTION_METHODS,
    protocol: Protocol | None = None,
    budget: int | None = None,
    progress: bool = True,
) -> list[dict]:
    """Evaluate locomotion ``methods`` on the locomotion protocol's test set; write the results into ``out``.

    ``cpg_cmaes`` first searches a gait for each test assembly (``budget`` evaluations on its own search
    seeds, :mod:`m2r_gym.gait_search`), then runs it on the test episodes like every other method.
    """
    from tqdm import tqdm

    from m2r_gym.evaluation import statistics
    from m2r_gym.gait_search import BUDGET, search_gait

    p = default_protocol(LOCOMOTION) if protocol is None else protocol
    unknown = [m for m in methods if m not in LOCOMOTION_METHODS]
    if unknown or not methods:
        raise ValueError(f"methods: unknown {unknown}; expected some of {LOCOMOTION_METHODS}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    loaded = _load_agents(methods, LOCOMOTION_LEARNED, LOCOMOTION_AGENTS if agents is None else agents, p)
    if progress:
        print(f"drawing locomotion protocol v{p.version}'s test assemblies ...", flush=True)
    assemblies, strata = p.assemblies("test"), p.strata("test")
    n_eps, seeds = p.episode_set("test").episodes, p.seeds("test")
    gaits, budget = None, BUDGET if budget is None else budget
    if "cpg_cmaes" in methods:
        gaits = [search_gait(asm, budget, episode_seconds=p.episode_seconds, n_modules=p.n_modules)[0]
                 for asm in tqdm(assemblies, desc=f"CMA-ES gait search ({budget} evaluations each)",
                                 disable=not progress)]  # fmt: skip

    def run(method: str, on_episode: Callable[[], None]) -> list:
        searched = gaits if method == "cpg_cmaes" else None  # every other method runs the shipped gait
        return run_locomotion_method(method, assemblies, seeds, p.episode_seconds, p.n_modules, loaded.get(method),
                                     searched, on_episode)  # fmt: skip

    results = _run_methods(methods, len(assemblies) * n_eps, run, progress)
    speeds = {m: np.array([[ep.forward_speed for ep in row] for row in eps]) for m, eps in results.items()}
    boot = p.bootstrap
    summary = statistics.summarize(speeds, strata, **boot)
    pairs = [(m, "cpg") for m in methods if m != "cpg"] if "cpg" in methods else []
    gains = statistics.gains(speeds, strata, pairs, **boot, higher_is_better=True)
    rows = locomotion_rows(results, summary, p.env, p.success_speed)
    write_csv(out / "results.csv", rows, LOCOMOTION_COLUMNS)
    write_csv(out / "gains.csv", [{k: g[k] for k in GAIN_COLUMNS} for g in gains], GAIN_COLUMNS)
    per = statistics.per_stratum(speeds, strata, **boot)
    (out / "results.md").write_text(locomotion_markdown(rows, gains, per, len(assemblies), n_eps, p.success_speed))
    meta = {"protocol": p.version, "env": p.env, "set": "test", "assemblies": [a.to_dict() for a in assemblies],
            "seeds": seeds, "episode_seconds": p.episode_seconds, "cmaes_budget": budget if gaits else None,
            "gaits": [dataclasses.asdict(g) for g in gaits] if gaits else None,
            "agents": {m: str((LOCOMOTION_AGENTS if agents is None else agents)[m]) for m in loaded},
            "forward_speed": {m: v.tolist() for m, v in speeds.items()},
            "flipped": {m: [[ep.flipped for ep in row] for row in eps] for m, eps in results.items()}}  # fmt: skip
    (out / "episodes.json").write_text(json.dumps(meta, indent=1))
    plot_bars(rows, out / "forward_speed.png", f"Locomotion-v0, protocol v{p.version} test set (mean, 95 % CI)",
              key="forward_speed_mean", label="forward speed [m/s]", log=False)  # fmt: skip
    return rows


def compare(
    out: str | Path,
    agents: dict[str, str | Path] | None = None,
    methods: tuple[str, ...] = DEFAULT_METHODS,
    protocol: Protocol | None = None,
    progress: bool = True,
    reconfigure_prob: float = 0.0,
) -> list[dict]:
    """Evaluate ``methods`` on the protocol's test set; write the results into ``out``; return the rows.

    With ``reconfigure_prob > 0`` every method meets the same attach/detach events (the episode seed's
    schedule), and the results add the events, the error in the 1 s after each and the unstable episodes.
    """

    from m2r_gym.evaluation import statistics

    p = default_protocol() if protocol is None else protocol
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise ValueError(f"methods: unknown {unknown}; expected some of {METHODS}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    agents = DEFAULT_AGENTS if agents is None else agents
    if not 0.0 <= reconfigure_prob <= 1.0:
        raise ValueError(f"reconfigure_prob: expected a probability, got {reconfigure_prob}")
    loaded = _load_agents(methods, LEARNED, agents, p, reconfigure_prob)
    if progress:
        print(f"drawing protocol v{p.version}'s test assemblies ...", flush=True)
    assemblies, strata = p.assemblies("test"), p.strata("test")
    n_eps, seeds = p.episode_set("test").episodes, p.seeds("test")

    def run(method: str, on_episode: Callable[[], None]) -> list[list[Episode]]:
        return run_method(method, assemblies, seeds, p.episode_seconds, p.n_modules, loaded.get(method), on_episode,
                          reconfigure_prob)  # fmt: skip

    results = _run_methods(methods, len(assemblies) * n_eps, run, progress)
    errors = {m: np.array([[ep.rms_error for ep in row] for row in eps]) for m, eps in results.items()}
    boot = p.bootstrap
    summary = statistics.summarize(errors, strata, **boot)
    best = best_analytic()
    gains = statistics.gains(errors, strata, gain_pairs(tuple(methods), best), **boot)
    rows = result_rows(results, summary, p.env, p.success_rms)
    columns = (*COLUMNS, *EVENT_COLUMNS) if reconfigure_prob > 0 else COLUMNS
    write_csv(out / "results.csv", rows, columns)
    write_csv(out / "gains.csv", [{k: g[k] for k in GAIN_COLUMNS} for g in gains], GAIN_COLUMNS)
    per = statistics.per_stratum(errors, strata, **boot)
    text = results_markdown(rows, gains, per, len(assemblies), n_eps, p.success_rms, best, events=reconfigure_prob > 0)
    (out / "results.md").write_text(text)
    meta = {"protocol": p.version, "set": "test", "assemblies": [a.to_dict() for a in assemblies],
            "seeds": seeds, "episode_seconds": p.episode_seconds, "best_analytic": best,
            "agents": {m: str(agents[m]) for m in loaded},
            "rms_error": {m: e.tolist() for m, e in errors.items()}}  # fmt: skip
    if reconfigure_prob > 0 or p.module_counts != default_protocol().module_counts:  # what differs from the protocol
        per_episode = {k: {m: [[getattr(ep, k) for ep in row] for row in eps] for m, eps in results.items()}
                       for k in ("events", "post_event_rms", "unstable")}  # fmt: skip
        meta |= {"module_counts": list(p.module_counts), "reconfigure_prob": reconfigure_prob, **per_episode}
    (out / "episodes.json").write_text(json.dumps(meta, indent=1))
    lo, hi = p.n_modules
    sizes = "" if p.module_counts == default_protocol().module_counts else f", {lo}–{hi} modules"
    events = f", {reconfigure_prob:g} events/step" if reconfigure_prob > 0 else ""
    title = f"Track-v0, protocol v{p.version} test set{sizes}{events} (mean, 95 % bootstrap CI)"
    plot_bars(rows, out / "rms_error.png", title)
    taus = np.geomspace(max(min(e.min() for e in errors.values()) * 0.8, 1e-8), 1.0, 200)
    plot_profiles(statistics.performance_profiles(errors, strata, taus, **boot), taus, out / "performance_profile.png")
    dt = 1.0 / 50  # the agents' step: Track-v0 at control_hz = 50
    plot_example(results, dt, out / "example_trajectory.png", ("adaptive", "residual_rl", "pd", "adaptive_paper"))
    return rows
