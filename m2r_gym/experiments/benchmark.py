"""``m2r benchmark``: one card, every condition and method on one scale between the analytic baseline and the oracle.

    m2r benchmark --out out/benchmark                      # every condition of configs/benchmark.yaml
    m2r benchmark --quick --out out/benchmark_quick        # a smoke run on a reduced protocol (minutes)
    m2r benchmark --agent-set DIR --out out/mine           # your agents beside the shipped ones

Each condition of the benchmark file (``configs/benchmark.yaml``: its env, hardware, events, module counts,
methods, baseline and oracle) is run by ``m2r compare``'s evaluation
(:func:`m2r_gym.experiments.compare.compare`, on the condition's protocol's test set) into ``out/<condition>/``;
the card is then read off those outputs. The **normalised score** puts the condition's one-for-all analytic
baseline at 0 and its oracle (a bound: gains tuned on the evaluated assembly, the controller told an event's
truth, the gait searched on the assembly) at 1:

* Track-v0 on the log10 of the RMS error (mean over assemblies of each assembly's log10 mean error): errors span
  micro- to milliradians between conditions and assemblies, and on a log scale halving the error counts the same
  at every level (a raw-error scale would be set by the few worst assemblies);
* Locomotion-v0 on the forward speed (mean over assemblies).

CIs are paired stratified bootstraps over assemblies (:func:`~m2r_gym.evaluation.statistics.normalised_scores`).
Where the oracle is not better than the baseline beyond its CI, or by less than 1 % (:data:`MIN_HEADROOM`: a
scale whose unit is a tiny difference would blow noise up into scores), there is no headroom: the card says so
and gives raw numbers only. The aggregate is rliable's IQM over the conditions with headroom
(:func:`~m2r_gym.evaluation.statistics.aggregate_iqm`).

Every output carries the benchmark file's version and SHA-256 and the package version; an output folder that
holds another benchmark's results is refused, and a condition's finished output is reused (a long card
resumes where it stopped).
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from m2r_gym.control.config import CONFIGS
from m2r_gym.envs.config import RECONFIGURE_KINDS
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
BENCHMARK_VERSION = 1  #: the benchmark file version this package reads
CARD_OUTPUTS = ("card.md", "card.csv", "card.png")
CARD_COLUMNS = ("benchmark_version", "benchmark_sha256", "m2r_gym_version", "quick", "condition", "method", "agent",
                "score", "score_ci_low", "score_ci_high", "headroom", "headroom_ci_low", "headroom_ci_high",
                "raw_metric", "raw_value")  # fmt: skip
MIN_HEADROOM = 0.01  #: an oracle less than 1 % better than the baseline leaves no headroom (scores would amplify noise)
QUICK_KEYS = ("assemblies_per_count", "episodes", "episode_seconds", "oracle_trials", "cmaes_budget", "module_budget")


@dataclass(frozen=True)
class Condition:
    """One column of the card: an env and what every method meets there, the methods, and the two anchors."""

    name: str
    env: str
    methods: tuple[str, ...]
    baseline: str
    oracle: str
    realism: str | None = None
    reconfigure_prob: float = 0.0
    reconfigure_kinds: tuple[str, ...] = ("payload",)
    n_modules: tuple[int, int] | None = None
    agents: dict[str, str] = field(default_factory=dict)  #: method → a shipped agent's name, instead of the default

    @property
    def task(self) -> Task:
        return TASKS[self.env]

    @property
    def metric(self) -> str:
        """What the card scores: the task's metric (``forward_speed`` [m/s], higher is better; ``rms_error`` [rad])."""
        return self.task.metric

    @property
    def overrides(self) -> dict[str, Any]:
        """The env options every method of the condition meets (``m2r compare``'s ``overrides``)."""
        events = {"reconfigure_prob": self.reconfigure_prob, "reconfigure_kinds": self.reconfigure_kinds}
        return ({"realism": self.realism} if self.realism else {}) | (events if self.reconfigure_prob > 0 else {})


@dataclass(frozen=True)
class Benchmark:
    """A benchmark file: its version and hash, the quick protocol's settings, the conditions."""

    version: int
    sha256: str
    conditions: dict[str, Condition]
    quick: dict[str, float]

    @property
    def tag(self) -> str:
        """``v1 (sha256 0123456789ab)``: what every output says it belongs to."""
        return f"v{self.version} (sha256 {self.sha256[:12]})"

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
    keys = {"realism", "reconfigure_prob", "reconfigure_kinds", "n_modules", "agents"}
    d = schema.check_keys(doc, {"env", "methods", "baseline", "oracle"}, keys, where, ConfigError)
    env, methods = d["env"], tuple(d["methods"])
    if env not in (TRACK, LOCOMOTION):
        raise ConfigError(f"{where}.env: expected {TRACK} or {LOCOMOTION}, got {env!r}")
    valid = TASKS[env].methods
    wrong = [m for m in methods if m not in valid]
    if wrong:
        raise ConfigError(f"{where}.methods: {', '.join(wrong)} not a method of {env}")
    for key in ("baseline", "oracle"):
        if d[key] not in methods:
            raise ConfigError(f"{where}.{key}: {d[key]!r} is not among the condition's methods")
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
    return Condition(name, env, methods, d["baseline"], d["oracle"], realism, float(d.get("reconfigure_prob", 0.0)),
                     kinds, None if n is None else (int(n[0]), int(n[1])), agents)  # fmt: skip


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


def agent_set_folders(agent_set: str | Path, bench: Benchmark) -> dict[str, Path]:
    """``--agent-set DIR``: one agent for every condition of its env (DIR holds ``run.json``), or one per
    condition (``DIR/<condition>/run.json``). An unknown condition folder, or none at all, is an error."""
    root = Path(agent_set)
    if (root / "run.json").exists():
        env = json.loads((root / "run.json").read_text()).get("env", "m2r_gym/Track-v0")
        return {name: root for name, c in bench.conditions.items() if c.env == env}
    if not root.is_dir():
        raise ValueError(f"agent-set: {root} is not a folder")
    folders = {p.name: p for p in sorted(root.iterdir()) if p.is_dir()}
    unknown = [n for n in folders if n not in bench.conditions]
    if unknown:
        raise ValueError(f"agent-set: {root / unknown[0]} is not a condition of the benchmark "
                         f"({', '.join(bench.conditions)})")  # fmt: skip
    missing = [p for p in folders.values() if not (p / "run.json").exists()]
    if missing or not folders:
        raise ValueError(f"agent-set: {missing[0] if missing else root} holds no agent (run.json)")
    return folders


def agent_method(folder: Path) -> str:
    """The method an agent is evaluated as: ``pure_rl``, ``gait_rl`` (a Locomotion-v0 gait modulation) or
    ``residual_rl``."""
    run = json.loads((folder / "run.json").read_text())
    if run.get("mode") == "pure":
        return "pure_rl"
    return "gait_rl" if run.get("env_kwargs", {}).get("residual") == "gait" else "residual_rl"


def _stamp(bench: Benchmark, c: Condition, quick: bool, agent: str | None) -> dict[str, Any]:
    return {"benchmark_version": bench.version, "benchmark_sha256": bench.sha256, "m2r_gym_version": __version__,
            "quick": quick, "condition": c.name, "agent": agent}  # fmt: skip


def run_condition(bench: Benchmark, c: Condition, out: Path, quick: bool = False, methods: tuple[str, ...] = (),
                  agents: dict[str, Path] | None = None, agent: str | None = None, use_ray: bool = False,
                  address: str | None = None, progress: bool = True) -> Path:  # fmt: skip
    """``m2r compare`` of one condition into ``out`` (its methods, or ``methods``; its shipped agents, or
    ``agents``), stamped with the benchmark; an ``out`` that already holds this very run is kept as it is."""
    from m2r_gym.experiments.compare import compare
    from m2r_gym.experiments.preparation import Budgets

    stamp = {**_stamp(bench, c, quick, agent), "methods": list(methods or c.methods)}
    mark = out / "benchmark.json"
    if mark.exists():
        found = json.loads(mark.read_text())
        if found == stamp and (out / "episodes.json").exists():
            if progress:
                print(f"{c.name}: reusing {out} (the same benchmark run, finished)")
            return out
        if found.get("benchmark_sha256") != bench.sha256:
            other = f"v{found.get('benchmark_version')} (sha256 {str(found.get('benchmark_sha256'))[:12]})"
            raise ValueError(f"out: {out} holds results of benchmark {other}, not {bench.tag}: use another --out")
    q = bench.quick if quick else None
    p = condition_protocol(c, q)
    agents = {**condition_agents(c), **(agents or {})}
    budgets = Budgets() if q is None else Budgets(int(q["oracle_trials"]), int(q["cmaes_budget"]),
                                                  int(q["module_budget"]))  # fmt: skip
    if progress:
        print(f"benchmark {bench.tag}, condition {c.name}{' (quick)' if quick else ''} → {out}", flush=True)
    compare(out, c.env, agents, tuple(methods or c.methods), p, c.overrides, budgets, progress, use_ray, address)
    mark.write_text(json.dumps(stamp, indent=1))
    return out


def _scores(out: Path, metric: str) -> tuple[dict[str, np.ndarray], np.ndarray]:
    meta = json.loads((out / "episodes.json").read_text())
    strata = np.array([a["n_modules"] for a in meta["assemblies"]])
    return {m: np.array(v, float) for m, v in meta[metric].items()}, strata


def benchmark(
    out: str | Path,
    agent_set: str | Path | None = None,
    quick: bool = False,
    conditions: tuple[str, ...] | None = None,
    path: str | Path = BENCHMARK,
    use_ray: bool = False,
    address: str | None = None,
    progress: bool = True,
) -> list[dict]:
    """Run the benchmark's ``conditions`` (default: all) into ``out/<condition>/`` (and a user's ``agent_set``
    into ``out/<condition>/agent_set/``), then write the card (``card.md``, ``card.csv``, ``card.png``); return
    the card's rows."""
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
    rows, anchored = [], []
    for name in names:
        c = bench.conditions[name]
        main = run_condition(bench, c, out / name, quick, use_ray=use_ray, address=address, progress=progress)
        scores, strata = _scores(main, c.metric)
        labels = {m: m for m in c.methods}
        if name in user:  # the user's agent, evaluated by the same command beside the condition's baseline
            method = agent_method(user[name])
            extra = run_condition(bench, c, main / "agent_set", quick, (c.baseline, method), {method: user[name]},
                                  str(user[name]), use_ray, address, progress)  # fmt: skip
            theirs, _ = _scores(extra, c.metric)
            if not np.array_equal(theirs[c.baseline], scores[c.baseline]):
                raise UserError(f"{name}: the agent set's run in {extra} met other episodes than the condition's "
                                "(a folder left by another run? use another --out)")  # fmt: skip
            label = f"agent_set:{user[name].name}"
            scores[label], labels[label] = theirs[method], label
        boot = condition_protocol(c).bootstrap
        higher = c.task.higher_is_better
        headroom, normalised = statistics.normalised_scores(scores, strata, c.baseline, c.oracle, log=not higher,
                                                            higher_is_better=higher, **boot)  # fmt: skip
        floor = MIN_HEADROOM * abs(scores[c.baseline].mean()) if higher else -np.log10(1 - MIN_HEADROOM)
        shown = headroom.ci_low > 0 and headroom.value >= floor
        if shown:
            anchored.append((name, scores, strata, c))
        for label in labels:
            s = normalised[label]
            rows.append({**_stamp(bench, c, quick, str(user[name]) if label.startswith("agent_set:") else None),
                         "method": label, "score": s.value if shown else float("nan"),
                         "score_ci_low": s.ci_low if shown else float("nan"),
                         "score_ci_high": s.ci_high if shown else float("nan"), "headroom": headroom.value,
                         "headroom_ci_low": headroom.ci_low, "headroom_ci_high": headroom.ci_high,
                         "raw_metric": c.metric, "raw_value": float(scores[label].mean())})  # fmt: skip
    aggregate = {}
    for method in dict.fromkeys(r["method"] for r in rows):
        have = [(s, st, c.baseline, c.oracle, not c.task.higher_is_better, c.task.higher_is_better)
                for _, s, st, c in anchored if method in s]  # fmt: skip
        if have and len(have) == len(anchored):
            aggregate[method] = statistics.aggregate_iqm(have, method, **default_protocol().bootstrap)
    _write_card(out, bench, rows, aggregate, quick, names)
    return rows


def _cell(r: dict) -> str:
    raw = f"{r['raw_value']:.3g} {'m/s' if r['raw_metric'] == 'forward_speed' else 'rad'}"
    if np.isnan(r["score"]):
        return f"— ({raw})"
    score, low, high = (_two(r[k]) for k in ("score", "score_ci_low", "score_ci_high"))
    return f"{score} ({low} … {high}); {raw}"


def _two(x: float) -> str:
    """Two decimals, without a "-0.00"."""
    return f"{x:.2f}".replace("-0.00", "0.00")


def _write_card(out: Path, bench: Benchmark, rows: list[dict], aggregate: dict, quick: bool,
                names: tuple[str, ...]) -> None:  # fmt: skip
    with open(out / "card.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(CARD_COLUMNS))
        writer.writeheader()
        writer.writerows(rows)
    methods = list(dict.fromkeys(r["method"] for r in rows))
    by = {(r["condition"], r["method"]): r for r in rows}
    table = [[m, *[_cell(by[(n, m)]) if (n, m) in by else "" for n in names],
              (f"{_two(aggregate[m].value)} ({_two(aggregate[m].ci_low)} … {_two(aggregate[m].ci_high)})"
               if m in aggregate else "")] for m in methods]  # fmt: skip
    first = {n: next(r for r in rows if r["condition"] == n) for n in names}
    flat = [n for n in names if np.isnan(first[n]["score"])]
    headroom = "; ".join(f"{n} {first[n]['headroom']:.3g} ({first[n]['headroom_ci_low']:.3g} … "
                         f"{first[n]['headroom_ci_high']:.3g})" for n in names)  # fmt: skip
    lines = [
        f"# m2r_gym benchmark card {bench.tag}{', quick (a smoke run, not a result)' if quick else ''}",
        "",
        f"m2r_gym {__version__}. Normalised score: 0 = the condition's analytic baseline, 1 = its oracle (a bound); "
        "Track-v0 on log10 of the RMS error, Locomotion-v0 on the forward speed; mean (95 % CI, paired stratified "
        "bootstrap over assemblies), then the raw mean. IQM: rliable's interquartile mean over the conditions with "
        "headroom (docs/benchmark.md).",
        "",
        markdown_table(["method", *names, "IQM over conditions"], table),
        f"Headroom (the oracle over the baseline: decades of RMS error, or m/s): {headroom}.",
    ]
    if flat:
        lines += ["", f"No headroom shown (the oracle's CI includes the baseline, or it is less than "
                  f"{100 * MIN_HEADROOM:g} % better) in: {', '.join(flat)}; those columns give raw numbers only, and "
                  "the IQM leaves them out."]  # fmt: skip
    (out / "card.md").write_text("\n".join(lines) + "\n")
    _plot_card(out / "card.png", bench, rows, methods, names, quick)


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
