"""The main job: the analytic controllers and the learned agents on the same held-out assemblies.

    m2r compare --out out/compare          # or: python baselines/evaluate.py --out out/compare
    m2r compare --env m2r_gym/Locomotion-v0 --out out/locomotion

Runs protocol v2's test set (``configs/protocol.yaml``: test-split assemblies stratified by module count,
never used for development) for every method: PD, computed torque and the adaptive controller
(model-based and model-free) with tuned gains (``configs/tuned.yaml``) and with the paper's
(``*_paper``), pure RL, and residual RL over the tuned adaptive controller; on request (``--methods``) also
with the gains tuned with the hardware effects on (``*_realism``, ``configs/tuned_realism.yaml``) and the oracle bounds
(``adaptive_oracle_gains``: the adaptive law tuned on each evaluated assembly; ``adaptive_informed``: told the
attached modules' true masses at each event; docs/results.md, "Headroom"). Writes
``results.csv`` and
``gains.csv`` (stratified bootstrap CIs over assemblies, rliable), ``results.md``, a bar chart,
performance profiles and an example trajectory.

With ``--env m2r_gym/Locomotion-v0`` it runs the locomotion protocol's test set
(``configs/protocol_locomotion.yaml``) for ``cpg`` (the one-for-all gait), ``cpg_cmaes`` (a gait searched
per test assembly with CMA-ES: an upper reference), ``pure_rl`` and ``residual_rl`` (over ``cpg``), and
writes the same files with the forward speed as the score (higher is better) and speed ratios as gains.

With ``use_ray=True`` (``m2r compare --ray [--address ADDR]``) the episodes run as Ray tasks, one per
method and assembly (and the CMA-ES searches one per assembly), through the same function as the serial
run; every episode is seeded by the protocol, so the results are bit-identical (docs/scaling.md).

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
from m2r_gym.envs import EnvConfig, LocomotionEnv, TrackEnv
from m2r_gym.evaluation.episodes import (
    ANALYTIC,
    ANALYTIC_PAPER,
    ANALYTIC_REALISM,
    LEARNED,
    METHODS,
    ORACLES,
    Episode,
    padding,
    run_method,
)
from m2r_gym.evaluation.locomotion import (
    GAIT_METHODS,
    LOCOMOTION_LEARNED,
    LOCOMOTION_METHODS,
    run_locomotion_method,
)
from m2r_gym.evaluation.protocol import Protocol, default_protocol
from m2r_gym.evaluation.provenance import machine
from m2r_gym.evaluation.report import (
    COLUMNS,
    EVENT_COLUMNS,
    GAIN_COLUMNS,
    LOCOMOTION_COLUMNS,
    headroom_lines,
    locomotion_markdown,
    locomotion_rows,
    plot_bars,
    plot_example,
    plot_profiles,
    result_rows,
    results_markdown,
    write_csv,
)
from m2r_gym.learning.agent import LOCOMOTION_AGENTS, Agent, shipped_agents
from m2r_gym.search.tune import TRIALS, tune_for_assembly
from m2r_gym.util.distributed import map_jobs, workers_session
from m2r_gym.util.extras import require
from m2r_gym.util.resources import checkout

DEFAULT_METHODS = (*ANALYTIC, *ANALYTIC_PAPER, *LEARNED)
OUTPUTS = ("results.csv", "gains.csv", "results.md", "episodes.json", "rms_error.png", "performance_profile.png",
           "example_trajectory.png")  # fmt: skip
LOCOMOTION = "m2r_gym/Locomotion-v0"
LOCOMOTION_OUTPUTS = ("results.csv", "gains.csv", "results.md", "episodes.json", "forward_speed.png")


def best_analytic(methods: tuple[str, ...] = ()) -> str:
    """The tuned analytic method with the lowest tuning-set error: of the gains tuned with the hardware on
    (``configs/tuned_realism.yaml``'s studies, a ``*_realism`` method) when ``methods`` has ``*_realism``
    ones, else of ``configs/tuned.yaml``'s. Chosen before any test episode is run."""
    realism = any(m in ANALYTIC_REALISM for m in methods)
    studies = controller_config("tuned_realism" if realism else "tuned").study
    scored = {name: studies[name]["rms_error"] for name in CONTROLLERS if name in studies}
    if not scored:
        raise ValueError("the tuned gain set has no study summaries: run m2r tune all")
    return min(scored, key=scored.get) + ("_realism" if realism else "")


def gain_pairs(methods: tuple[str, ...], best: str, realism: str | None = None) -> list[tuple[str, str]]:
    """Each learned method over the best analytic controller, the adaptive one and the adaptive one tuned with
    the hardware effects on (``adaptive_realism``); each of those two adaptive controllers over every other
    analytic method (the margins the paper claims); each oracle over the adaptive controller of its gain set
    (``adaptive``, with ``realism`` ``adaptive_realism``): the headroom; each learned method over each oracle."""
    pairs = []
    for m in (m for m in methods if m in LEARNED):
        pairs += [(m, ref) for ref in dict.fromkeys((best, "adaptive", "adaptive_realism")) if ref in methods]
    for adaptive in (a for a in ("adaptive", "adaptive_realism") if a in methods):
        pairs += [(adaptive, ref) for ref in methods
                  if ref not in (*LEARNED, *ORACLES, adaptive) and (ref, adaptive) not in pairs]  # fmt: skip
    base = "adaptive_realism" if realism else "adaptive"
    oracles = [m for m in methods if m in ORACLES]
    pairs += [(o, base) for o in oracles if base in methods]
    pairs += [(m, o) for m in methods if m in LEARNED for o in oracles]
    return pairs


def _load_agents(methods, learned, agents, p: Protocol, reconfigure_prob: float = 0.0, progress: bool = False,
                 reconfigure_kinds: tuple[str, ...] = ("payload",)) -> dict[str, Agent]:  # fmt: skip
    """The agents of the learned ``methods``, checked to have been trained on the protocol's env and to have
    room for its assemblies (any size for a morphology-aware policy; an MLP needs the slots)."""
    names = [m for m in methods if m in learned]
    if progress and names:
        print(f"loading the agents: {', '.join(f'{m} from {agents[m]}' for m in names)} ...", flush=True)
    loaded = {m: Agent.load(agents[m]) for m in names}
    for m, agent in loaded.items():
        if agent.run.get("env", "m2r_gym/Track-v0") != p.env:
            raise ValueError(f"agent: the {m} agent was trained on {agent.run.get('env')}, not {p.env}")
        padding(p.n_modules, reconfigure_prob, agent, p.locked_terminal, reconfigure_kinds)  # a clear error now
    return loaded


def _load_student(path: str | Path):
    """The gait student of ``cpg_distilled`` (:class:`~m2r_gym.learning.gait_student.GaitStudent`)."""
    require("torch", "cpg_distilled")
    from m2r_gym.learning.gait_student import GaitStudent

    return GaitStudent.load(path)


def agent_label(path: str | Path) -> str:
    """An agent's folder as ``episodes.json`` records it: relative to the repository when inside it, so that
    every clone writes the same file."""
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


def locomotion_pairs(methods: tuple[str, ...]) -> list[tuple[str, str]]:
    """The speed ratios a locomotion table reports: every method over the one-for-all ``cpg``; each
    method that gives an unsearched assembly a gait (retrieval, the student, the agents) over the gaits
    searched on that very assembly (``cpg_cmaes``, ``cpg_cmaes_modules``: the fraction of the upper
    reference it reaches); the student over retrieval, and the closed loop over its student."""
    deployable = [m for m in methods if m not in ("cpg", "cpg_cmaes", "cpg_cmaes_modules")]
    pairs = [(m, "cpg") for m in methods if m != "cpg" and "cpg" in methods]
    pairs += [(m, ref) for ref in ("cpg_cmaes", "cpg_cmaes_modules") if ref in methods for m in deployable]
    pairs += [(m, ref) for m, ref in (("cpg_distilled", "cpg_nearest"), ("gait_rl", "cpg_distilled"))
              if m in methods and ref in methods]  # fmt: skip
    return pairs


def compare_locomotion(
    out: str | Path,
    agents: dict[str, str | Path] | None = None,
    methods: tuple[str, ...] = LOCOMOTION_METHODS,
    protocol: Protocol | None = None,
    budget: int | None = None,
    progress: bool = True,
    use_ray: bool = False,
    address: str | None = None,
    realism: str | None = None,
    module_budget: int | None = None,
    library: str | Path | None = None,
    episode_set: str = "test",
) -> list[dict]:
    """Evaluate locomotion ``methods`` on the locomotion protocol's test set (or ``episode_set``: the
    validation set for development); write the results into ``out``.

    ``cpg_cmaes`` first searches a gait for each test assembly (``budget`` evaluations on its own search
    seeds, :mod:`m2r_gym.search.gait`), ``cpg_cmaes_modules`` a per-module gait (``module_budget``
    evaluations), ``cpg_nearest`` takes the gait of the most similar assembly of the expert library
    (``library``, default the shipped one), ``cpg_distilled`` the gait student's (``agents["cpg_distilled"]``);
    then each runs on the test episodes like every other method.
    ``realism`` turns on a hardware preset for every method and the gait searches (the same draws for all).
    ``use_ray``: the searches and episodes as Ray tasks, on a local Ray or the cluster at ``address``, with
    the same results.
    """
    from tqdm import tqdm

    from m2r_gym.evaluation import statistics
    from m2r_gym.search import experts
    from m2r_gym.search.gait import BUDGET, MODULE_BUDGET, search_gait, search_module_gait

    p = default_protocol(LOCOMOTION) if protocol is None else protocol
    unknown = [m for m in methods if m not in LOCOMOTION_METHODS]
    if unknown or not methods:
        raise ValueError(f"methods: unknown {unknown}; expected some of {LOCOMOTION_METHODS}")
    statistics.rliable()  # a missing extra fails now, not after every episode
    for method in {"cpg_cmaes", "cpg_cmaes_modules"} & set(methods):
        require("cma", method)
    agents = {**LOCOMOTION_AGENTS, **(agents or {})}  # the shipped agents where none is given
    student = _load_student(agents["cpg_distilled"]) if "cpg_distilled" in methods else None
    library = experts.EXPERTS if library is None else Path(library)
    shelf = experts.read_library(library) if "cpg_nearest" in methods else None
    if shelf == []:
        raise ValueError(f"library: {library} holds no experts (make one with m2r experts --out PATH)")
    EnvConfig(realism=realism)  # a clear error for a bad preset before any work
    session = workers_session(use_ray, address)  # entered once the inputs are checked
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    loaded = _load_agents(methods, LOCOMOTION_LEARNED, agents, p, progress=progress)
    if progress:
        print(f"drawing locomotion protocol v{p.version}'s {episode_set} assemblies ...", flush=True)
    assemblies, strata = p.assemblies(episode_set), p.strata(episode_set)
    n_eps, seeds = p.episode_set(episode_set).episodes, p.seeds(episode_set)
    budget = BUDGET if budget is None else budget
    module_budget = MODULE_BUDGET if module_budget is None else module_budget
    search_kw = {"episode_seconds": p.episode_seconds, "n_modules": p.n_modules, "realism": realism}
    searches = {"cpg_cmaes": (lambda asm: search_gait(asm, budget, **search_kw)[0], budget),
                "cpg_cmaes_modules": (lambda asm: search_module_gait(asm, module_budget, **search_kw)[0],
                                      module_budget)}  # fmt: skip
    gaits: dict[str, list] = {}  # method → its gait on each test assembly
    if shelf is not None:
        gaits["cpg_nearest"] = [experts.transferred_gait(experts.nearest_expert(a, shelf), a) for a in assemblies]
    if student is not None:
        gaits["cpg_distilled"] = [student.predict_gait(a) for a in assemblies]

    def run(job: tuple[str, int]) -> list:
        method, a = job
        given = [gaits[method][a]] if method in gaits else None  # every other method runs the shipped gait
        return run_locomotion_method(method, assemblies[a : a + 1], seeds[a : a + 1], p.episode_seconds,
                                     p.n_modules, loaded.get(method), given, realism=realism)[0]  # fmt: skip

    if not use_ray:  # Ray's workers compile in their own processes
        one_step = 1.0 / LocomotionEnv.Config.control_hz
        _warm_up(tuple(m for m in methods if m not in GAIT_METHODS), lambda m: run_locomotion_method(
            m, assemblies[:1], [seeds[0][:1]], one_step, p.n_modules, loaded.get(m), realism=realism),
            progress)  # fmt: skip
    with session:
        for method in (m for m in methods if m in searches):
            search, evaluations = searches[method]
            with tqdm(total=len(assemblies), desc=f"{method} gait search ({evaluations} evaluations each)",
                      disable=not progress) as bar:  # fmt: skip
                gaits[method] = map_jobs(search, assemblies, use_ray, on_result=lambda job, gait: bar.update())
        results = _run_methods(methods, seeds, run, progress, use_ray)
    speeds = {m: np.array([[ep.forward_speed for ep in row] for row in eps]) for m, eps in results.items()}
    boot = p.bootstrap
    summary = statistics.summarize(speeds, strata, **boot)
    gains = statistics.gains(speeds, strata, locomotion_pairs(methods), **boot, higher_is_better=True)
    rows = locomotion_rows(results, summary, p.env, p.success_speed)
    write_csv(out / "results.csv", rows, LOCOMOTION_COLUMNS)
    write_csv(out / "gains.csv", [{k: g[k] for k in GAIN_COLUMNS} for g in gains], GAIN_COLUMNS)
    per = statistics.per_stratum(speeds, strata, **boot)
    (out / "results.md").write_text(locomotion_markdown(rows, gains, per, len(assemblies), n_eps, p.success_speed))
    meta = {"protocol": p.version, "env": p.env, "set": episode_set, "assemblies": [a.to_dict() for a in assemblies],
            "seeds": seeds, "episode_seconds": p.episode_seconds,
            "cmaes_budget": {m: searches[m][1] for m in gaits if m in searches} or None,
            "gaits": {m: [dataclasses.asdict(g) for g in gs] for m, gs in gaits.items()} or None,
            "agents": {m: agent_label(agents[m]) for m in [*loaded, *(["cpg_distilled"] if student else [])]},
            "forward_speed": {m: v.tolist() for m, v in speeds.items()},
            "flipped": {m: [[ep.flipped for ep in row] for row in eps] for m, eps in results.items()},
            "machine": machine()}  # fmt: skip
    if realism is not None:  # what differs from the protocol
        meta["realism"] = realism
    (out / "episodes.json").write_text(json.dumps(meta, indent=1))
    plot_bars(rows, out / "forward_speed.png", f"Locomotion-v0, protocol v{p.version} {episode_set} set (mean, "
              "95 % CI)", key="forward_speed_mean", label="forward speed [m/s]", log=False)  # fmt: skip
    return rows


def compare(
    out: str | Path,
    agents: dict[str, str | Path] | None = None,
    methods: tuple[str, ...] = DEFAULT_METHODS,
    protocol: Protocol | None = None,
    progress: bool = True,
    reconfigure_prob: float = 0.0,
    use_ray: bool = False,
    address: str | None = None,
    reconfigure_kinds: tuple[str, ...] = ("payload",),
    realism: str | None = None,
    episode_set: str = "test",
    oracle_trials: int | None = None,
) -> list[dict]:
    """Evaluate ``methods`` on the protocol's test set (or ``episode_set``: the validation set for
    development); write the results into ``out``; return the rows.

    ``adaptive_oracle_gains`` first tunes the adaptive controller's gains on each evaluated assembly
    (:func:`~m2r_gym.search.tune.tune_for_assembly`: ``oracle_trials`` trials, by default ``m2r tune``'s, on the
    assembly's own search episodes under the same events and hardware); ``adaptive_informed`` tells the
    controller the attached modules' true masses at each event. Both are bounds, not deployable methods.

    With ``reconfigure_prob > 0`` every method meets the same attach/detach events of ``reconfigure_kinds``
    (payload modules, actuated ones: the episode seed's schedule), and the results add the events, the error
    in the 1 s after each and the unstable episodes. ``realism`` turns on a hardware preset (``"paper"``:
    delays, encoders, motor limits; the same draws for every method).
    ``use_ray``: the episodes as Ray tasks, on a local Ray or the cluster at ``address``, with the same results.
    """

    from m2r_gym.evaluation import statistics

    p = default_protocol() if protocol is None else protocol
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise ValueError(f"methods: unknown {unknown}; expected some of {METHODS}")
    statistics.rliable()  # a missing extra fails now, not after every episode
    if "adaptive_oracle_gains" in methods:
        require("optuna", "adaptive_oracle_gains")
    trials = TRIALS if oracle_trials is None else oracle_trials
    if trials < 1:
        raise ValueError(f"oracle_trials: expected at least 1, got {trials}")
    session = workers_session(use_ray, address)  # entered once the inputs are checked
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    agents = shipped_agents(realism, reconfigure_prob) if agents is None else agents
    if not 0.0 <= reconfigure_prob <= 1.0:
        raise ValueError(f"reconfigure_prob: expected a probability, got {reconfigure_prob}")
    conditions = {
        "reconfigure_prob": reconfigure_prob,
        "reconfigure_kinds": tuple(reconfigure_kinds),
        "realism": realism,
    }  # what every method meets besides the protocol's randomisation
    EnvConfig(**conditions)  # a clear error for a bad kind or preset before any work
    loaded = _load_agents(methods, LEARNED, agents, p, reconfigure_prob, progress, conditions["reconfigure_kinds"])
    if progress:
        print(f"drawing protocol v{p.version}'s {episode_set} assemblies ...", flush=True)
    assemblies, strata = p.assemblies(episode_set), p.strata(episode_set)
    n_eps, seeds = p.episode_set(episode_set).episodes, p.seeds(episode_set)
    if not use_ray:  # Ray's workers compile in their own processes
        one_step = 1.0 / TrackEnv.Config.control_hz
        warm = tuple(dict.fromkeys("adaptive_informed" if m in ORACLES else m for m in methods))
        _warm_up(warm, lambda m: run_method(m, assemblies[:1], [seeds[0][:1]], one_step, p.n_modules, loaded.get(m),
                                            **conditions), progress)  # fmt: skip
    oracle: list[tuple] = []  # each assembly's (gains, study) for adaptive_oracle_gains

    def run(job: tuple[str, int]) -> list[Episode]:
        method, a = job
        own = [oracle[a][0]] if method == "adaptive_oracle_gains" else None
        return run_method(method, assemblies[a : a + 1], seeds[a : a + 1], p.episode_seconds, p.n_modules,
                          loaded.get(method), oracle_gains=own, **conditions)[0]  # fmt: skip

    def tune_one(asm):
        return tune_for_assembly(asm, p.episode_seconds, p.n_modules, trials, **conditions)

    with session:
        if "adaptive_oracle_gains" in methods:
            from tqdm import tqdm

            with tqdm(total=len(assemblies), desc=f"adaptive_oracle_gains: tuning each assembly ({trials} trials)",
                      disable=not progress) as bar:  # fmt: skip
                oracle = map_jobs(tune_one, assemblies, use_ray, on_result=lambda job, r: bar.update())
        results = _run_methods(methods, seeds, run, progress, use_ray)
    errors = {m: np.array([[ep.rms_error for ep in row] for row in eps]) for m, eps in results.items()}
    boot = p.bootstrap
    summary = statistics.summarize(errors, strata, **boot)
    best = best_analytic(tuple(methods))
    pairs = gain_pairs(tuple(methods), best, realism)
    gains = statistics.gains(errors, strata, pairs, **boot)
    rows = result_rows(results, summary, p.env, p.success_rms)
    columns = (*COLUMNS, *EVENT_COLUMNS) if reconfigure_prob > 0 else COLUMNS
    write_csv(out / "results.csv", rows, columns)
    write_csv(out / "gains.csv", [{k: g[k] for k in GAIN_COLUMNS} for g in gains], GAIN_COLUMNS)
    post_gains = []
    if reconfigure_prob > 0:  # the gains of the methods an event concerns, on the error in the 1 s after each
        post = {m: np.array([[ep.post_event_rms for ep in row] for row in eps]) for m, eps in results.items()}
        if all(np.isfinite(v).all() for v in post.values()):  # every episode met an event
            concerned = [(m, r) for m, r in pairs if m in (*LEARNED, *ORACLES) and r not in ORACLES]
            post_gains = statistics.gains(post, strata, concerned, **boot) if concerned else []
            write_csv(out / "post_event_gains.csv", [{k: g[k] for k in GAIN_COLUMNS} for g in post_gains],
                      GAIN_COLUMNS)  # fmt: skip
    per = statistics.per_stratum(errors, strata, **boot)
    base = "adaptive_realism" if realism else "adaptive"
    oracles = [m for m in methods if m in ORACLES]
    headroom = headroom_lines(gains, oracles, base) + headroom_lines(
        post_gains, oracles, base, " in the 1 s after events"
    )
    text = results_markdown(rows, gains, per, len(assemblies), n_eps, p.success_rms, best, events=reconfigure_prob > 0,
                            headroom=headroom, post_event_gains=post_gains)  # fmt: skip
    (out / "results.md").write_text(text)
    meta = {"protocol": p.version, "set": episode_set, "assemblies": [a.to_dict() for a in assemblies],
            "seeds": seeds, "episode_seconds": p.episode_seconds, "best_analytic": best,
            "agents": {m: agent_label(agents[m]) for m in loaded},
            "rms_error": {m: e.tolist() for m, e in errors.items()}, "machine": machine()}  # fmt: skip
    if oracle:
        meta["oracle_gains"] = [{"adaptive": dataclasses.asdict(g.adaptive), "study": st} for g, st in oracle]
    if reconfigure_prob > 0 or p.module_counts != default_protocol().module_counts:  # what differs from the protocol
        per_episode = {k: {m: [[getattr(ep, k) for ep in row] for row in eps] for m, eps in results.items()}
                       for k in ("events", "post_event_rms", "unstable")}  # fmt: skip
        meta |= {"module_counts": list(p.module_counts), "reconfigure_prob": reconfigure_prob, **per_episode}
    if realism is not None or conditions["reconfigure_kinds"] != ("payload",):
        meta |= {"realism": realism, "reconfigure_kinds": list(conditions["reconfigure_kinds"])}
    (out / "episodes.json").write_text(json.dumps(meta, indent=1))
    lo, hi = p.n_modules
    sizes = "" if p.module_counts == default_protocol().module_counts else f", {lo}–{hi} modules"
    kinds = "" if conditions["reconfigure_kinds"] == ("payload",) else f" ({'+'.join(conditions['reconfigure_kinds'])})"
    events = f", {reconfigure_prob:g} events/step{kinds}" if reconfigure_prob > 0 else ""
    events += f", realism={realism}" if realism else ""
    title = f"Track-v0, protocol v{p.version} {episode_set} set{sizes}{events} (mean, 95 % bootstrap CI)"
    plot_bars(rows, out / "rms_error.png", title)
    taus = np.geomspace(max(min(e.min() for e in errors.values()) * 0.8, 1e-8), 1.0, 200)
    plot_profiles(statistics.performance_profiles(errors, strata, taus, **boot), taus, out / "performance_profile.png")
    dt = 1.0 / 50  # the agents' step: Track-v0 at control_hz = 50
    plot_example(results, dt, out / "example_trajectory.png", ("adaptive", "residual_rl", "pd", "adaptive_paper"))
    return rows
