"""``m2r benchmark``: one card, every condition and method on one scale between the analytic baseline and the oracle.

    m2r benchmark --ray --out out/benchmark                # every condition of configs/benchmark.yaml
    m2r benchmark --quick --out out/benchmark_quick        # a smoke run on a reduced protocol (minutes)
    m2r benchmark --agent-set DIR --out out/mine           # your agents beside the shipped ones
    m2r benchmark --render --out docs/figures/benchmark    # the card again from stored outputs, nothing run

Each condition of the benchmark file (``configs/benchmark.yaml``: its env, hardware, events, module counts, trial
budgets, its methods by role, baseline and oracle) is run by ``m2r compare``'s evaluation
(:func:`m2r_gym.experiments.compare.compare`, on the condition's protocol's test set) into ``out/<condition>/``;
the card is then read off those outputs. A condition with trial budgets is one run, scored at each budget: a card
column ``<condition>_k<K>`` each. The **normalised score** puts the condition's one-for-all analytic baseline at 0
and its oracle (a bound: gains tuned on the evaluated assembly, the controller told an event's truth, the gait
searched on the assembly) at 1:

* Track-v0 on the log10 of the RMS error (mean over assemblies of each assembly's log10 mean error): errors span
  micro- to milliradians between conditions and assemblies, and on a log scale halving the error counts the same
  at every level (a raw-error scale would be set by the few worst assemblies);
* Locomotion-v0 on the forward speed (mean over assemblies).

CIs are paired stratified bootstraps over assemblies (:func:`~m2r_gym.evaluation.statistics.normalised_scores`).
Where the oracle is not better than the baseline beyond its CI, or by less than 1 % (:data:`MIN_HEADROOM`: a
scale whose unit is a tiny difference would blow noise up into scores), there is no headroom: the card says so
and gives raw numbers only. The aggregate is rliable's IQM over the columns with headroom
(:func:`~m2r_gym.evaluation.statistics.aggregate_iqm`), for every method in all of them and for every role (the
best analytic and the best learned method of each column).

Every output carries the benchmark file's version and SHA-256 and the package version, and each learned row the
SHA-256 of the agent it evaluated (:func:`artefact_sha256`); an output folder that holds another benchmark's
results is refused, a condition's finished output is reused (a long card resumes where it stopped), and
:func:`stale_card` says what a shipped card no longer matches.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from m2r_gym.control.config import CONFIGS
from m2r_gym.envs.config import RECONFIGURE_KINDS
from m2r_gym.evaluation.methods import TRIAL_METHODS
from m2r_gym.evaluation.protocol import EpisodeSet, Protocol, default_protocol
from m2r_gym.evaluation.report import markdown_table
from m2r_gym.evaluation.tasks import LOCOMOTION, TASKS, TRACK, Task
from m2r_gym.learning.agent import AGENTS, ZERO_RESIDUAL, default_rule
from m2r_gym.robot import schema
from m2r_gym.robot.params import ConfigError
from m2r_gym.sim.hardware import REALISM_PRESETS
from m2r_gym.util.errors import UserError
from m2r_gym.util.version import __version__

BENCHMARK = CONFIGS / "benchmark.yaml"
BENCHMARK_VERSION = 2  #: the benchmark file version this package reads
CARD_OUTPUTS = ("card.md", "card.csv", "card.png", "summary.md")
CARD_COLUMNS = ("benchmark_version", "benchmark_sha256", "m2r_gym_version", "quick", "condition", "method", "role",
                "agent", "agent_sha256", "score", "score_ci_low", "score_ci_high", "headroom", "headroom_ci_low",
                "headroom_ci_high", "raw_metric", "raw_value")  # fmt: skip
MIN_HEADROOM = 0.01  #: an oracle less than 1 % better than the baseline leaves no headroom (scores would amplify noise)
QUICK_KEYS = ("assemblies_per_count", "episodes", "episode_seconds", "oracle_trials", "cmaes_budget", "module_budget")
STUDENT_METHODS = ("cpg_distilled", "trials_cmaes_student")  #: their gait comes from the gait student
LIBRARY_METHODS = ("cpg_nearest", "trials_repertoire", "trials_ite")  #: theirs from the expert library


@dataclass(frozen=True)
class Condition:
    """One run of the card: an env and what every method meets there, the methods by role, the two anchors, and
    (Locomotion-v0) the trial budgets it is scored at, a card column each."""

    name: str
    env: str
    baseline: str
    oracle: str
    analytic: tuple[str, ...] = ()
    learned: tuple[str, ...] = ()
    realism: str | None = None
    reconfigure_prob: float = 0.0
    reconfigure_kinds: tuple[str, ...] = ("payload",)
    n_modules: tuple[int, int] | None = None
    agents: dict[str, str] = field(default_factory=dict)  #: method → a shipped agent's name, instead of the default
    trials: tuple[int, ...] = ()  #: the trial budgets (``m2r compare --trials``)

    @property
    def task(self) -> Task:
        return TASKS[self.env]

    @property
    def metric(self) -> str:
        """What the card scores: the task's metric (``forward_speed`` [m/s], higher is better; ``rms_error`` [rad])."""
        return self.task.metric

    @property
    def methods(self) -> tuple[str, ...]:
        """Every method of the condition: the baseline, the analytic ones, the learned ones, the oracle."""
        return (self.baseline, *self.analytic, *self.learned, self.oracle)

    @property
    def overrides(self) -> dict[str, Any]:
        """The env options every method of the condition meets (``m2r compare``'s ``overrides``)."""
        events = {"reconfigure_prob": self.reconfigure_prob, "reconfigure_kinds": self.reconfigure_kinds}
        return ({"realism": self.realism} if self.realism else {}) | (events if self.reconfigure_prob > 0 else {})

    @property
    def columns(self) -> dict[str, int | None]:
        """The card's columns of this condition: its name, or ``<name>_k<K>`` for each trial budget ``K``."""
        return {f"{self.name}_k{k}": k for k in self.trials} if self.trials else {self.name: None}

    def column_labels(self, k: int | None) -> dict[str, str]:
        """The results' label → method of each method in the column of trial budget ``k``: a trial method's row
        at that budget (``trials_ite@8``); a method that uses no trial only at ``k`` = 0 (and where there is no
        budget); the anchors in every column."""
        if k is None:
            return {m: m for m in self.methods}
        return {(f"{m}@{k}" if m in TRIAL_METHODS else m): m for m in self.methods
                if m in TRIAL_METHODS or k == 0 or m in (self.baseline, self.oracle)}  # fmt: skip

    def role(self, method: str) -> str:
        """``baseline``, ``analytic``, ``learned`` or ``oracle``."""
        if method in (self.baseline, self.oracle):
            return "baseline" if method == self.baseline else "oracle"
        return "analytic" if method in self.analytic else "learned"


@dataclass(frozen=True)
class Benchmark:
    """A benchmark file: its version and hash, the quick protocol's settings, the conditions."""

    version: int
    sha256: str
    conditions: dict[str, Condition]
    quick: dict[str, float]

    @property
    def tag(self) -> str:
        """``v2 (sha256 0123456789ab)``: what every output says it belongs to."""
        return f"v{self.version} (sha256 {self.sha256[:12]})"

    @property
    def columns(self) -> dict[str, tuple[Condition, int | None]]:
        """Every column of the card, in the file's order: its condition and trial budget."""
        return {col: (c, k) for c in self.conditions.values() for col, k in c.columns.items()}

    @classmethod
    def from_yaml(cls, path: str | Path = BENCHMARK) -> Benchmark:
        """Read and check a benchmark file; a file of another version is refused (its results would be mixed)."""
        text = schema.read_text(path, ConfigError)
        doc = schema.check_keys(schema.load_document(text, "yaml", ConfigError), {"version", "conditions", "quick"},
                                set(), str(path), ConfigError)  # fmt: skip
        version = schema.as_int(doc["version"], f"{path}: version", ConfigError)
        if version != BENCHMARK_VERSION:
            raise ConfigError(f"{path}: benchmark version {version}; this m2r_gym reads version {BENCHMARK_VERSION} "
                              "(cards of different versions are never mixed)")  # fmt: skip
        quick = schema.check_keys(doc["quick"], set(QUICK_KEYS), set(), f"{path}: quick", ConfigError)
        quick = {k: schema.as_float(quick[k], f"{path}: quick.{k}", ConfigError) for k in QUICK_KEYS}
        if not isinstance(doc["conditions"], dict) or not doc["conditions"]:
            raise ConfigError(f"{path}: conditions: expected a mapping of conditions")
        conditions = {name: _condition(name, c, f"{path}: conditions.{name}") for name, c in doc["conditions"].items()}
        return cls(version, hashlib.sha256(text.encode()).hexdigest(), conditions, quick)


def _condition(name: str, doc: Any, where: str) -> Condition:
    keys = {"analytic", "learned", "realism", "reconfigure_prob", "reconfigure_kinds", "n_modules", "agents", "trials"}
    d = schema.check_keys(doc, {"env", "baseline", "oracle"}, keys, where, ConfigError)
    env = d["env"]
    if env not in (TRACK, LOCOMOTION):
        raise ConfigError(f"{where}.env: expected {TRACK} or {LOCOMOTION}, got {env!r}")
    analytic, learned = tuple(d.get("analytic") or ()), tuple(d.get("learned") or ())
    methods = (d["baseline"], *analytic, *learned, d["oracle"])
    wrong = [m for m in methods if m not in TASKS[env].methods]
    if wrong:
        raise ConfigError(f"{where}: {', '.join(wrong)} not a method of {env}")
    twice = sorted({m for m in methods if methods.count(m) > 1})
    if twice:
        raise ConfigError(f"{where}: {', '.join(twice)} named in more than one role")
    trials = tuple(int(k) for k in d.get("trials") or ())
    if any(k < 0 for k in trials) or len(set(trials)) != len(trials):
        raise ConfigError(f"{where}.trials: expected distinct budgets of 0 or more trials, got {list(trials)}")
    needs = [m for m in methods if m in TRIAL_METHODS]
    if needs and not trials:
        raise ConfigError(f"{where}: {needs[0]} is a trial method: give the condition trial budgets (trials: [K, ...])")
    if {d["baseline"], d["oracle"]} & set(TRIAL_METHODS):
        raise ConfigError(f"{where}: the baseline and the oracle use no trials (got a trial method)")
    realism = d.get("realism")
    if realism is not None and realism not in REALISM_PRESETS:
        raise ConfigError(f"{where}.realism: expected one of {tuple(REALISM_PRESETS)}, got {realism!r}")
    kinds = tuple(d.get("reconfigure_kinds", ("payload",)))
    if not set(kinds) <= set(RECONFIGURE_KINDS):
        raise ConfigError(f"{where}.reconfigure_kinds: expected some of {RECONFIGURE_KINDS}, got {list(kinds)}")
    agents = dict(d.get("agents") or {})
    for method, agent in agents.items():
        if not (AGENTS / agent / "run.json").exists():
            raise ConfigError(f"{where}.agents.{method}: no shipped agent {agent!r} in {AGENTS}")
    n = d.get("n_modules")
    return Condition(name, env, d["baseline"], d["oracle"], analytic, learned, realism,
                     float(d.get("reconfigure_prob", 0.0)), kinds, None if n is None else (int(n[0]), int(n[1])),
                     agents, trials)  # fmt: skip


def condition_protocol(c: Condition, quick: dict[str, float] | None = None) -> Protocol:
    """The protocol a condition runs on: its env's, on its module counts; ``quick``: one (or
    ``assemblies_per_count``) test assembly of the smallest and the largest module count, shorter episodes."""
    from m2r_gym.experiments.compare import with_module_counts

    p = with_module_counts(default_protocol(c.env), c.n_modules)
    if quick is None:
        return p
    test = p.sets["test"]
    small = EpisodeSet(test.name, test.split, test.seed, int(quick["assemblies_per_count"]), int(quick["episodes"]))
    counts = tuple(dict.fromkeys((min(p.module_counts), max(p.module_counts))))
    return dataclasses.replace(p, module_counts=counts, episode_seconds=float(quick["episode_seconds"]),
                               sets={**p.sets, "test": small})  # fmt: skip


def condition_budgets(c: Condition, quick: dict[str, float] | None = None):
    """What the condition's per-assembly searches may spend (the searches' defaults; ``quick``'s), and its trial
    budgets (:class:`~m2r_gym.experiments.preparation.Budgets`)."""
    from m2r_gym.experiments.preparation import Budgets

    if quick is None:
        return Budgets(trials=c.trials)
    return Budgets(int(quick["oracle_trials"]), int(quick["cmaes_budget"]), int(quick["module_budget"]),
                   trials=c.trials)  # fmt: skip


def condition_agents(c: Condition) -> dict[str, Path | str]:
    """The shipped agent of each learned method of a condition (``m2r compare``'s defaults for it, with the
    condition's ``agents`` in their place; a Track-v0 ``residual_rl`` named there is its candidate under the
    default rule, :func:`~m2r_gym.learning.agent.default_rule` of the condition's name, and the zero residual
    unless it passed)."""
    from m2r_gym.experiments.compare import shipped

    own: dict[str, Path | str] = {m: AGENTS / a for m, a in c.agents.items()}
    if c.env == TRACK and "residual_rl" in own and not default_rule(c.name).get("ships", False):
        own["residual_rl"] = ZERO_RESIDUAL
    return {**shipped(c.env, c.overrides), **own}


def method_artefact(c: Condition, method: str, agents: dict[str, Path | str] | None = None) -> Path | str | None:
    """What a learned method of ``c`` acts with: its agent (``agents``, default :func:`condition_agents`), the
    gait student, or the expert library; ``None`` for a method that learned nothing."""
    from m2r_gym.search.experts import EXPERTS

    agents = condition_agents(c) if agents is None else agents
    if method in STUDENT_METHODS:
        return agents["cpg_distilled"]
    if method in LIBRARY_METHODS:
        return EXPERTS
    return agents.get(method) if method in c.task.learned else None


def artefact_sha256(artefact: Path | str | None) -> str:
    """The SHA-256 of an agent folder's files (their names and bytes), of a file, or of a name such as the zero
    residual's; ``""`` for none."""
    if artefact is None:
        return ""
    h = hashlib.sha256()
    path = Path(artefact)
    if artefact == ZERO_RESIDUAL or not path.exists():
        h.update(str(artefact).encode())
        return h.hexdigest()
    for f in sorted(p for p in ([path] if path.is_file() else path.rglob("*")) if p.is_file()):
        h.update(f.name.encode() if path.is_file() else str(f.relative_to(path)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def agent_set_folders(agent_set: str | Path, bench: Benchmark) -> dict[str, Path]:
    """``--agent-set DIR``: one agent for every condition of its env (DIR holds ``run.json`` or ``agent.yaml``),
    or one per condition (``DIR/<condition>/``). An unknown condition folder, or none at all, is an error."""
    from m2r_gym.learning.agent import agent_run

    root = Path(agent_set)
    if any((root / f).exists() for f in ("run.json", "agent.yaml")):
        env = agent_run(root).get("env", TRACK)
        return {name: root for name, c in bench.conditions.items() if c.env == env}
    if not root.is_dir():
        raise ValueError(f"agent-set: {root} is not a folder")
    folders = {p.name: p for p in sorted(root.iterdir()) if p.is_dir()}
    unknown = [n for n in folders if n not in bench.conditions]
    if unknown:
        raise ValueError(f"agent-set: {root / unknown[0]} is not a condition of the benchmark "
                         f"({', '.join(bench.conditions)})")  # fmt: skip
    missing = [p for p in folders.values() if not any((p / f).exists() for f in ("run.json", "agent.yaml"))]
    if missing or not folders:
        raise ValueError(f"agent-set: {missing[0] if missing else root} holds no agent (run.json or agent.yaml)")
    return folders


def agent_method(folder: Path) -> str:
    """The method an agent is evaluated as: ``pure_rl``, ``gait_rl`` (a Locomotion-v0 gait modulation) or
    ``residual_rl``."""
    from m2r_gym.learning.agent import agent_run

    run = agent_run(folder)
    if run.get("mode") == "pure":
        return "pure_rl"
    return "gait_rl" if run.get("env_kwargs", {}).get("residual") == "gait" else "residual_rl"


def _stamp(bench: Benchmark, c: Condition, quick: bool, agent: str | None) -> dict[str, Any]:
    return {"benchmark_version": bench.version, "benchmark_sha256": bench.sha256, "m2r_gym_version": __version__,
            "quick": quick, "condition": c.name, "agent": agent}  # fmt: skip


def _run_stamp(bench: Benchmark, c: Condition, quick: bool, agent: str | None = None,
               methods: tuple[str, ...] = ()) -> dict[str, Any]:  # fmt: skip
    """What a condition's ``benchmark.json`` says of its run (and its wall time, ``wall_s``, beside)."""
    return {**_stamp(bench, c, quick, agent), "methods": list(methods or c.methods), "trials": list(c.trials)}


def _finished(out: Path, stamp: dict[str, Any], bench: Benchmark) -> bool:
    """Whether ``out`` holds this very run, finished; an ``out`` of another benchmark file is an error."""
    mark = out / "benchmark.json"
    if not mark.exists():
        return False
    found = json.loads(mark.read_text())
    if found.get("benchmark_sha256") != bench.sha256:
        other = f"v{found.get('benchmark_version')} (sha256 {str(found.get('benchmark_sha256'))[:12]})"
        raise ValueError(f"out: {out} holds results of benchmark {other}, not {bench.tag}: use another --out")
    return {k: v for k, v in found.items() if k != "wall_s"} == stamp and (out / "episodes.json").exists()


def run_condition(bench: Benchmark, c: Condition, out: Path, quick: bool = False, methods: tuple[str, ...] = (),
                  agents: dict[str, Path] | None = None, agent: str | None = None, use_ray: bool = False,
                  address: str | None = None, progress: bool = True, render: bool = False) -> Path:  # fmt: skip
    """``m2r compare`` of one condition into ``out`` (its methods, or ``methods``; its shipped agents, or
    ``agents``), stamped with the benchmark; an ``out`` that already holds this very run is kept as it is
    (``render``: it must)."""
    from m2r_gym.experiments.compare import compare

    stamp = _run_stamp(bench, c, quick, agent, methods)
    if _finished(out, stamp, bench):
        if progress:
            print(f"{c.name}: reusing {out} (the same benchmark run, finished)", flush=True)
        return out
    if render:
        raise UserError(f"render: {out} holds no finished run of condition {c.name} of benchmark {bench.tag}"
                        f"{' (quick)' if quick else ''}: run it without --render")  # fmt: skip
    q = bench.quick if quick else None
    agents = {**condition_agents(c), **(agents or {})}
    if progress:
        print(f"benchmark {bench.tag}, condition {c.name}{' (quick)' if quick else ''} → {out}", flush=True)
    start = time.perf_counter()
    compare(out, c.env, agents, tuple(methods or c.methods), condition_protocol(c, q), c.overrides,
            condition_budgets(c, q), progress, use_ray, address)  # fmt: skip
    (out / "benchmark.json").write_text(
        json.dumps({**stamp, "wall_s": round(time.perf_counter() - start, 1)}, indent=1)
    )
    return out


def condition_work(c: Condition, quick: dict[str, float] | None = None) -> float:
    """An estimate of a condition's cost, in simulated module-seconds: its episodes (every method, every trial
    budget's row) and its searches (the oracle's tuning, a gait search, the trials), each an episode of the
    protocol's length on an assembly of its mean size. Only its ratio to another condition's is meant."""
    from m2r_gym.search.gait import BUDGET, MODULE_BUDGET
    from m2r_gym.search.tune import ORACLE_EPISODES, TRIALS

    p, b = condition_protocol(c, quick), condition_budgets(c, quick)
    test = p.sets["test"]
    rows = sum(len(c.trials) if m in TRIAL_METHODS else 1 for m in c.methods) * test.episodes
    search = {"adaptive_oracle_gains": (b.oracle_trials or TRIALS) * ORACLE_EPISODES,
              "cpg_cmaes": b.cmaes_budget or BUDGET, "cpg_cmaes_modules": b.module_budget or MODULE_BUDGET}  # fmt: skip
    searches = sum(search.get(m, max(c.trials, default=0) if m in TRIAL_METHODS else 0) for m in c.methods)
    assemblies = test.assemblies_per_count * len(p.module_counts)
    return float(assemblies * (rows + searches) * p.episode_seconds * np.mean(p.module_counts))


def _scores(out: Path, metric: str) -> tuple[dict[str, np.ndarray], np.ndarray]:
    meta = json.loads((out / "episodes.json").read_text())
    strata = np.array([a["n_modules"] for a in meta["assemblies"]])
    return {m: np.array(v, float) for m, v in meta[metric].items()}, strata


def time_left(runs: list[tuple[float, float]], work_left: list[float]) -> float | None:
    """Seconds the conditions of estimated work ``work_left`` should take, from the ``(work, wall seconds)`` of the
    conditions run so far: a line ``wall = a + b · work`` (a: a condition's start-up: workers, compilation) once
    two runs of different work are in, else their rate; ``None`` before any."""
    if not runs:
        return None
    work, wall = np.array(runs).T
    if len(runs) >= 2 and np.ptp(work) > 0:
        b, a = np.polyfit(work, wall, 1)
        if a >= 0 and b > 0:
            return float(a * len(work_left) + b * sum(work_left))
    return float(sum(work_left) * wall.sum() / work.sum())


def _run_all(bench: Benchmark, names: tuple[str, ...], out: Path, quick: bool, use_ray: bool, address: str | None,
             progress: bool, render: bool) -> None:  # fmt: skip
    """Run the conditions, the cheapest first (a cut-off card has the most columns), printing before each how far
    the card is and, from the conditions run so far, about how long it has left (:func:`time_left`)."""
    q = bench.quick if quick else None
    todo = sorted(names, key=lambda n: condition_work(bench.conditions[n], q))
    work = {n: condition_work(bench.conditions[n], q) for n in todo}
    runs: list[tuple[float, float]] = []
    for i, name in enumerate(todo):
        if progress:
            done = sum(work[n] for n in todo[:i]) / sum(work.values())
            left = time_left(runs, [work[n] for n in todo[i:]])
            eta = "time left: after the first run" if left is None else f"about {left / 60:.0f} min left"
            print(f"[{i + 1}/{len(todo)}] {name}: {100 * done:.0f} % of the card's estimated work done; {eta}",
                  flush=True)  # fmt: skip
        start = time.perf_counter()
        c = bench.conditions[name]
        reused = _finished(out / name, _run_stamp(bench, c, quick), bench)
        run_condition(bench, c, out / name, quick, use_ray=use_ray, address=address, progress=progress,
                      render=render)  # fmt: skip
        if not reused:
            runs.append((work[name], time.perf_counter() - start))


def benchmark(
    out: str | Path,
    agent_set: str | Path | None = None,
    quick: bool = False,
    conditions: tuple[str, ...] | None = None,
    path: str | Path = BENCHMARK,
    use_ray: bool = False,
    address: str | None = None,
    progress: bool = True,
    render: bool = False,
) -> list[dict]:
    """Run the benchmark's ``conditions`` (default: all) into ``out/<condition>/`` (and a user's ``agent_set``
    into ``out/<condition>/agent_set/``), then write the card (``card.md``, ``card.csv``, ``card.png``,
    ``summary.md``); return the card's rows. ``render``: run nothing, build the card from the stored outputs."""
    from m2r_gym.evaluation import statistics

    bench = Benchmark.from_yaml(path)
    names = tuple(bench.conditions) if not conditions else tuple(conditions)
    unknown = [n for n in names if n not in bench.conditions]
    if unknown:
        raise ValueError(f"conditions: unknown {', '.join(unknown)} (the benchmark has {', '.join(bench.conditions)})")
    user = agent_set_folders(agent_set, bench) if agent_set is not None else {}
    statistics.rliable()  # a missing extra fails before any episode
    out = Path(out)
    card = out / "card.csv"
    if card.exists():
        with open(card) as f:
            first = next(csv.DictReader(f), None)
        if first is not None and first["benchmark_sha256"] != bench.sha256:
            raise ValueError(f"out: {out} holds a card of benchmark v{first['benchmark_version']} (sha256 "
                             f"{first['benchmark_sha256'][:12]}), not {bench.tag}: use another --out")  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    _run_all(bench, names, out, quick, use_ray, address, progress, render)
    rows, anchored = [], []
    for name in names:
        c = bench.conditions[name]
        scores, strata = _scores(out / name, c.metric)
        agents = condition_agents(c)
        artefacts = {m: method_artefact(c, m, agents) for m in c.methods}
        extra: dict[str, np.ndarray] = {}
        if name in user:  # the user's agent, evaluated by the same command beside the condition's baseline
            method = agent_method(user[name])
            theirs_out = run_condition(bench, c, out / name / "agent_set", quick, (c.baseline, method),
                                       {method: user[name]}, str(user[name]), use_ray, address, progress,
                                       render)  # fmt: skip
            theirs, _ = _scores(theirs_out, c.metric)
            if not np.array_equal(theirs[c.baseline], scores[c.baseline]):
                raise UserError(f"{name}: the agent set's run in {theirs_out} met other episodes than the "
                                "condition's (a folder left by another run? use another --out)")  # fmt: skip
            extra[f"agent_set:{user[name].name}"] = theirs[method]
            artefacts[f"agent_set:{user[name].name}"] = user[name]
        for column, k in c.columns.items():
            labels = c.column_labels(k)
            shown = {method: scores[label] for label, method in labels.items()}
            if k in (None, 0):
                shown |= extra
            rows += _column_rows(bench, c, column, shown, strata, artefacts, quick, anchored)
    aggregate = _aggregate(rows, anchored)
    walls = {n: json.loads((out / n / "benchmark.json").read_text()).get("wall_s") for n in names}
    _write_card(out, bench, rows, aggregate, quick, tuple(col for n in names for col in bench.conditions[n].columns),
                {n: w for n, w in walls.items() if w is not None})  # fmt: skip
    return rows


def _column_rows(bench: Benchmark, c: Condition, column: str, scores: dict[str, np.ndarray], strata: np.ndarray,
                 artefacts: dict[str, Any], quick: bool, anchored: list) -> list[dict]:  # fmt: skip
    """The card's rows of one column: every method's normalised score (where there is headroom) and raw mean;
    a column with headroom is added to ``anchored`` for the aggregate."""
    from m2r_gym.evaluation import statistics
    from m2r_gym.experiments.compare import agent_label

    boot, higher = condition_protocol(c).bootstrap, c.task.higher_is_better
    headroom, normalised = statistics.normalised_scores(scores, strata, c.baseline, c.oracle, log=not higher,
                                                        higher_is_better=higher, **boot)  # fmt: skip
    floor = MIN_HEADROOM * abs(scores[c.baseline].mean()) if higher else -np.log10(1 - MIN_HEADROOM)
    shown = headroom.ci_low > 0 and headroom.value >= floor
    if shown:
        anchored.append((column, scores, strata, c))
    rows = []
    for method in scores:
        s, user = normalised[method], method.startswith("agent_set:")
        artefact = artefacts.get(method)
        rows.append({**_stamp(bench, c, quick, None), "condition": column, "method": method,
                     "role": "learned" if user else c.role(method),
                     "agent": "" if artefact is None else str(artefact) if user else agent_label(artefact),
                     "agent_sha256": artefact_sha256(artefact), "score": s.value if shown else float("nan"),
                     "score_ci_low": s.ci_low if shown else float("nan"),
                     "score_ci_high": s.ci_high if shown else float("nan"), "headroom": headroom.value,
                     "headroom_ci_low": headroom.ci_low, "headroom_ci_high": headroom.ci_high,
                     "raw_metric": c.metric, "raw_value": float(scores[method].mean())})  # fmt: skip
    return rows


def _aggregate(rows: list[dict], anchored: list) -> dict[str, Any]:
    """rliable's IQM over the columns with headroom: of every method present in all of them, and of each role's
    best method per column (``best analytic``, ``best learned``: the best normalised score of the column's
    methods of that role on this card)."""
    from m2r_gym.evaluation import statistics

    boot = default_protocol().bootstrap
    aggregate = {}
    for method in dict.fromkeys(r["method"] for r in rows):
        have = [(s, st, c.baseline, c.oracle, not c.task.higher_is_better, c.task.higher_is_better)
                for _, s, st, c in anchored if method in s]  # fmt: skip
        if have and len(have) == len(anchored):
            aggregate[method] = statistics.aggregate_iqm(have, method, **boot)
    for role in ("analytic", "learned"):
        have = []
        for column, s, st, c in anchored:
            best = best_of_role(rows, column, role)
            if best is None:
                break
            have.append(({**s, f"best {role}": s[best["method"]]}, st, c.baseline, c.oracle,
                         not c.task.higher_is_better, c.task.higher_is_better))  # fmt: skip
        if anchored and len(have) == len(anchored):
            aggregate[f"best {role}"] = statistics.aggregate_iqm(have, f"best {role}", **boot)
    return aggregate


def best_of_role(rows: list[dict], column: str, role: str) -> dict | None:
    """The row of ``column``'s best method of ``role`` on the card (by normalised score; where the column has no
    headroom, by the raw metric), ``None`` if it has none."""
    mine = [r for r in rows if r["condition"] == column and r["role"] == role]
    if not mine:
        return None
    higher = mine[0]["raw_metric"] == "forward_speed"
    if not np.isnan(float(mine[0]["score"])):
        return max(mine, key=lambda r: float(r["score"]))
    return max(mine, key=lambda r: float(r["raw_value"]) * (1 if higher else -1))


def _raw(r: dict) -> str:
    return f"{float(r['raw_value']):.3g} {'m/s' if r['raw_metric'] == 'forward_speed' else 'rad'}"


def _cell(r: dict) -> str:
    if np.isnan(float(r["score"])):
        return f"— ({_raw(r)})"
    score, low, high = (_two(float(r[k])) for k in ("score", "score_ci_low", "score_ci_high"))
    return f"{score} ({low} … {high}); {_raw(r)}"


def _two(x: float) -> str:
    """Two decimals, without a "-0.00"."""
    return f"{x:.2f}".replace("-0.00", "0.00")


def _estimate(e) -> str:
    return f"{_two(e.value)} ({_two(e.ci_low)} … {_two(e.ci_high)})"


def summary_markdown(rows: list[dict], aggregate: dict, columns: tuple[str, ...], tag: str, quick: bool) -> str:
    """The card's short table (the README's and the docs home's): per column the baseline's and the oracle's raw
    metric, the best analytic and the best learned method on the card with their normalised scores and CIs."""
    table = []
    for col in columns:
        mine = {r["role"]: r for r in rows if r["condition"] == col and r["role"] in ("baseline", "oracle")}
        cells = []
        for role in ("analytic", "learned"):
            best = best_of_role(rows, col, role)
            cells.append("" if best is None else f"{best['method']}: {_cell(best)}")
        table.append(
            [
                col,
                f"{mine['baseline']['method']}: {_raw(mine['baseline'])}",
                *cells,
                f"{mine['oracle']['method']}: {_raw(mine['oracle'])}",
            ]
        )
    iqm = "; ".join(f"{k} {_estimate(aggregate[k])}" for k in ("best analytic", "best learned") if k in aggregate)
    lines = [f"Benchmark card {tag}{', quick (a smoke run, not a result)' if quick else ''}, m2r_gym {__version__}: "
             "normalised score 0 = the analytic baseline, 1 = the oracle (a bound), mean (95 % CI over assemblies); "
             "— = no headroom (raw metric only). Best = best on this card among the condition's methods of that role.",
             "", markdown_table(["condition", "baseline", "best analytic", "best learned", "oracle"], table).rstrip(),
             "", f"IQM over the conditions with headroom: {iqm or 'none has headroom'}."]  # fmt: skip
    return "\n".join(lines) + "\n"


def _write_card(out: Path, bench: Benchmark, rows: list[dict], aggregate: dict, quick: bool,
                names: tuple[str, ...], walls: dict[str, float]) -> None:  # fmt: skip
    with open(out / "card.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(CARD_COLUMNS))
        writer.writeheader()
        writer.writerows(rows)
    methods = list(dict.fromkeys(r["method"] for r in rows))
    by = {(r["condition"], r["method"]): r for r in rows}
    table = [[m, *[_cell(by[(n, m)]) if (n, m) in by else "" for n in names],
              _estimate(aggregate[m]) if m in aggregate else ""] for m in methods]  # fmt: skip
    first = {n: next(r for r in rows if r["condition"] == n) for n in names}
    flat = [n for n in names if np.isnan(first[n]["score"])]
    headroom = "; ".join(f"{n} {first[n]['headroom']:.3g} ({first[n]['headroom_ci_low']:.3g} … "
                         f"{first[n]['headroom_ci_high']:.3g})" for n in names)  # fmt: skip
    roles = "; ".join(f"{k} {_estimate(aggregate[k])}" for k in ("best analytic", "best learned") if k in aggregate)
    lines = [
        f"# m2r_gym benchmark card {bench.tag}{', quick (a smoke run, not a result)' if quick else ''}",
        "",
        f"m2r_gym {__version__}. Normalised score: 0 = the condition's analytic baseline, 1 = its oracle (a bound); "
        "Track-v0 on log10 of the RMS error, Locomotion-v0 on the forward speed; mean (95 % CI, paired stratified "
        "bootstrap over assemblies), then the raw mean. `_k<K>`: scored after K trials on the assembly. IQM: "
        "rliable's interquartile mean over the conditions with headroom (docs/benchmark.md).",
        "",
        markdown_table(["method", *names, "IQM over conditions"], table),
        f"Headroom (the oracle over the baseline: decades of RMS error, or m/s): {headroom}.",
        "",
        f"IQM of each column's best method of a role (chosen on this card): {roles or 'no column has headroom'}.",
    ]
    if flat:
        lines += ["", f"No headroom shown (the oracle's CI includes the baseline, or it is less than "
                  f"{100 * MIN_HEADROOM:g} % better) in: {', '.join(flat)}; those columns give raw numbers only, and "
                  "the IQM leaves them out."]  # fmt: skip
    if walls:
        lines += ["", "Wall time of each condition's run (its benchmark.json): "
                  + ", ".join(f"{n} {w / 60:.1f} min" for n, w in walls.items()) + "."]  # fmt: skip
    (out / "card.md").write_text("\n".join(lines) + "\n")
    (out / "summary.md").write_text(summary_markdown(rows, aggregate, names, bench.tag, quick))
    _plot_card(out / "card.png", bench, rows, methods, names, quick)


def stale_card(folder: str | Path, path: str | Path = BENCHMARK) -> list[str]:
    """What a stored card in ``folder`` no longer matches, one line each (none: it is current): the benchmark
    file's version or SHA-256, a column it lacks, or a learned row whose agent (student, library) has changed
    since (:func:`artefact_sha256` of what the condition evaluates now)."""
    from m2r_gym.experiments.compare import agent_label

    bench = Benchmark.from_yaml(path)
    with open(Path(folder) / "card.csv") as f:
        rows = list(csv.DictReader(f))
    problems = sorted(
        {
            f"{folder}: the card is of benchmark v{r['benchmark_version']} (sha256 "
            f"{r['benchmark_sha256'][:12]}), the file is {bench.tag}"
            for r in rows
            if r["benchmark_sha256"] != bench.sha256 or int(r["benchmark_version"]) != bench.version
        }
    )
    if problems:
        return problems
    have = {r["condition"] for r in rows}
    problems += [f"{folder}: no column {col}" for col in bench.columns if col not in have]
    for col, (c, _) in bench.columns.items():
        agents = condition_agents(c)
        for r in (r for r in rows if r["condition"] == col and not r["method"].startswith("agent_set:")):
            artefact = method_artefact(c, r["method"], agents)
            now = artefact_sha256(artefact)
            if now != r["agent_sha256"]:
                problems.append(f"{folder}: {col}/{r['method']}: the card evaluated agent {r['agent'] or 'none'} "
                                f"(sha256 {r['agent_sha256'][:12] or '-'}); the condition's is now "
                                f"{agent_label(artefact) if now else 'none'} "
                                f"(sha256 {now[:12] or '-'}): run the card again")  # fmt: skip
    return problems


def _plot_card(path: Path, bench: Benchmark, rows: list[dict], methods: list[str], names: tuple[str, ...],
               quick: bool) -> None:  # fmt: skip
    """Methods × conditions, coloured by the normalised score (clipped to [−1, 1]; 0 the baseline, 1 the oracle)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = np.full((len(methods), len(names)), np.nan)
    ran = np.zeros(grid.shape, bool)
    for r in rows:
        i, j = methods.index(r["method"]), names.index(r["condition"])
        grid[i, j], ran[i, j] = r["score"], True
    fig, ax = plt.subplots(figsize=(1.6 * len(names) + 2.5, 0.5 * len(methods) + 1.8))
    im = ax.imshow(np.clip(grid, -1.0, 1.0), cmap="RdYlGn", vmin=-1.0, vmax=1.0, aspect="auto")
    for (i, j), v in np.ndenumerate(grid):
        text = _two(v) if not np.isnan(v) else "no headroom" if ran[i, j] else ""
        ax.text(j, i, text, ha="center", va="center", fontsize=8, color="0.4" if np.isnan(v) else "k")
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right")
    ax.set_yticks(range(len(methods)), methods)
    fig.colorbar(im, ax=ax, label="normalised score (0 baseline, 1 oracle)")
    ax.set_title(f"m2r_gym benchmark {bench.tag}, m2r_gym {__version__}{' (quick)' if quick else ''}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
