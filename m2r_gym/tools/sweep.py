"""Ray Tune sweeps of ``baselines/train.py``: seeds × variants, each trial reporting its validation scores
as it trains, and a table of the results (docs/scaling.md).

    m2r sweep configs/sweep.yaml [--address HEAD:6379] [--max-concurrent 2] [--out runs/sweep]

A sweep config (YAML, read with ``yaml.safe_load``; unknown keys are errors)::

    train:            # baselines/train.py options of every trial (not seed or out: the sweep sets those)
      algo: ppo
      env: m2r_gym/Track-v0
      steps: 4096
      val_freq: 1024
      hyperparams: {n_steps: 256}      # --hyperparams n_steps:256
    seeds: [0, 1]
    variants:         # name → options over train's; hyperparams and env_kwargs are merged key by key
      default: {}
      scale_0.01: {env_kwargs: {residual_scale: 0.01}}

Every (variant, seed) is one Tune trial, ``<variant>_s<seed>``, which runs ``baselines/train.py`` in its
Ray worker with the run folder ``OUT/<variant>_s<seed>`` (an absolute path: Tune changes the trial's
working directory). The trial reports each score of train.py's validation (the env's protocol's
validation set, never the test split: docs/results.md) with ``ray.tune.report``. At the end the sweep
writes ``OUT/sweep.csv``, ``OUT/sweep.md`` (the table it prints) and ``OUT/sweep.json`` (every score).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import re
import time
from collections.abc import Mapping
from pathlib import Path
from types import ModuleType
from typing import Any

from m2r_gym.evaluation.report import write_csv
from m2r_gym.evaluation.tasks import TASKS
from m2r_gym.robot import schema
from m2r_gym.robot.params import ConfigError
from m2r_gym.util.distributed import ray_session
from m2r_gym.util.errors import UserError
from m2r_gym.util.resources import checkout

#: baselines/train.py's options a sweep may set (YAML key → its type); ``seed`` and ``out`` come from the sweep
OPTIONS: dict[str, type | tuple[type, ...]] = {"algo": str, "env": str, "mode": str, "steps": int, "val_freq": int,
                                               "conf_file": str, "n_modules": list, "vec_env": str,
                                               "hyperparams": Mapping, "env_kwargs": Mapping}  # fmt: skip
MERGED = ("hyperparams", "env_kwargs")  # a variant's entries are added to (or replace) the base's
DEFAULT_ENV = "m2r_gym/Track-v0"  # baselines/train.py's default --env
COLUMNS = ("trial", "variant", "seed", "metric", "best_score", "best_step", "last_score", "scores", "wall_time_s",
           "status", "node", "run")  # fmt: skip
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


@dataclasses.dataclass(frozen=True)
class Trial:
    """One (variant, seed) of a sweep: its train.py arguments and its run folder."""

    name: str
    variant: str
    seed: int
    metric: str
    lower_is_better: bool
    argv: tuple[str, ...]
    run: str  #: absolute path of the run folder


def _option_text(value: Any, top: bool = True) -> str:
    """A YAML value as the ``VALUE`` of train.py's ``KEY:VALUE`` (which parses literals and ``dict(...)``):
    mappings as ``dict(k=v)``, a top-level string as typed (``lin_3e-4``, ``dict(...)``)."""
    if isinstance(value, Mapping):
        return "dict(" + ", ".join(f"{k}={_option_text(v, False)}" for k, v in value.items()) + ")"
    if isinstance(value, list):
        return "[" + ", ".join(_option_text(v, False) for v in value) + "]"
    return value if isinstance(value, str) and top else repr(value)


def _check_options(doc: Any, where: str) -> dict[str, Any]:
    """A mapping of train.py options, checked: known keys, types, positive step counts."""
    for key in ("seed", "out"):  # a clearer message than "unknown key"
        if isinstance(doc, Mapping) and key in doc:
            raise ConfigError(f"{where}.{key}: set by the sweep (seeds: [...] and --out)")
    doc = dict(schema.check_keys(doc if doc is not None else {}, set(), set(OPTIONS), where, ConfigError))
    for key, value in doc.items():
        kind = OPTIONS[key]
        if isinstance(value, bool) or not isinstance(value, kind):
            raise ConfigError(f"{where}.{key}: expected {getattr(kind, '__name__', kind)}, got {value!r}")
    for key in ("steps", "val_freq"):
        if key in doc and doc[key] < 1:
            raise ConfigError(f"{where}.{key}: expected a positive number of env steps, got {doc[key]}")
    n = doc.get("n_modules")
    if n is not None and (len(n) != 2 or any(isinstance(v, bool) or not isinstance(v, int) for v in n)):
        raise ConfigError(f"{where}.n_modules: expected [LO, HI], got {n!r}")
    for key in MERGED:
        if key in doc and not all(isinstance(k, str) and k for k in doc[key]):
            raise ConfigError(f"{where}.{key}: expected KEY: VALUE entries with text keys")
    if "env" in doc and doc["env"] not in TASKS:  # train.py validates on the env's protocol, if it has one
        raise ConfigError(f"{where}.env: a sweep scores trials on the env protocol's validation set; expected one "
                          f"of {tuple(TASKS)}, got {doc['env']!r}")  # fmt: skip
    if "conf_file" in doc:  # relative to the working directory of the command, as on train.py's command line
        path = Path(doc["conf_file"]).resolve()
        if not path.is_file():
            raise ConfigError(f"{where}.conf_file: no such file {path}")
        doc["conf_file"] = str(path)
    return doc


def _argv(options: Mapping[str, Any], seed: int, run: Path) -> tuple[str, ...]:
    """train.py's command line for ``options`` (YAML keys → ``--flags``), ``seed`` and run folder ``run``."""
    argv: list[str] = []
    for key, value in options.items():
        flag = "--" + key.replace("_", "-")
        if key in MERGED:
            argv += [flag, *(f"{k}:{_option_text(v)}" for k, v in value.items())] if value else []
        elif key == "n_modules":
            argv += [flag, *map(str, value)]
        else:
            argv += [flag, str(value)]
    return (*argv, "--seed", str(seed), "--out", str(run), "--no-progress")


def sweep_trials(config: Mapping[str, Any] | str | Path, out: str | Path, where: str = "sweep") -> list[Trial]:
    """The trials of a sweep config (a mapping, or a YAML file), variants in order, then seeds; their run
    folders under ``out`` (made absolute). Bad keys, types or names raise :class:`ConfigError`."""
    if not isinstance(config, Mapping):
        where = Path(config).name
        config = schema.load_file(config, ConfigError, "yaml")
    doc = schema.check_keys(config, {"train", "seeds"}, {"variants"}, where, ConfigError)
    base = _check_options(doc["train"], f"{where}.train")
    seeds = doc["seeds"]
    if not isinstance(seeds, list) or not seeds or any(isinstance(s, bool) or not isinstance(s, int) for s in seeds):
        raise ConfigError(f"{where}.seeds: expected a list of integer seeds, got {seeds!r}")
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"{where}.seeds: repeated seeds in {seeds}")
    variants = doc.get("variants") or {"default": {}}
    if not isinstance(variants, Mapping):
        raise ConfigError(f"{where}.variants: expected a mapping of variant names to train options")
    out = Path(out).resolve()
    trials = []
    for name, overrides in variants.items():
        if not isinstance(name, str) or not NAME.fullmatch(name):
            raise ConfigError(f"{where}.variants: {name!r} is not a folder name (letters, digits, _ . -)")
        overrides = _check_options(overrides, f"{where}.variants.{name}")
        options = base | overrides | {k: {**base.get(k, {}), **overrides[k]} for k in MERGED if k in overrides}
        t = TASKS[options.get("env", DEFAULT_ENV)]  # the metric baselines/train.py validates on
        metric, lower = t.metric, not t.higher_is_better
        for seed in seeds:
            trial = f"{name}_s{seed}"
            trials.append(Trial(trial, name, seed, metric, lower, _argv(options, seed, out / trial), str(out / trial)))
    return trials


def train_script() -> Path:
    """``baselines/train.py``, a script of the source tree that no wheel holds: in the checkout the package runs
    from (:func:`~m2r_gym.util.resources.checkout`), else in the working directory (an unpacked sdist); where
    neither has it (a wheel install), a one-line :class:`UserError` saying where to get it."""
    root = checkout() or Path.cwd()
    script = root / "baselines" / "train.py"
    if not script.is_file():
        raise UserError(f"m2r sweep trains with baselines/train.py, a script of the m2r_gym repository that an "
                        f"installed wheel does not hold (not in {root}): run it in a clone of the repository or in "
                        "its unpacked source distribution (pip download --no-deps --no-binary :all: m2r_gym), "
                        "installed there with pip install -e . (on every node of a cluster)")  # fmt: skip
    return script


def _load(script: str) -> ModuleType:
    """The training script at ``script`` as a module."""
    spec = importlib.util.spec_from_file_location("m2r_gym_train_script", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def train_trial(config: dict) -> None:
    """Tune's trainable: the trial ``config["trial"]`` (a :class:`Trial` as a dict) trained by the ``main`` of
    ``config["script"]`` (:func:`train_script`, found by the driver: Tune changes the trial's working directory),
    each validation score reported as ``{"step", "score"}`` with ``ray.tune.report``."""
    from ray import tune

    train = _load(config["script"])
    try:
        train.main(list(config["trial"]["argv"]),
                   on_validation=lambda step, score: tune.report({"step": step, "score": score}))  # fmt: skip
    except SystemExit as exc:  # train.py's argument errors: argparse prints its message, then exits with 2
        why = exc.code if isinstance(exc.code, str) else f"exit status {exc.code} (its message is in the log above)"
        raise RuntimeError(f"baselines/train.py {' '.join(config['trial']['argv'])}: {why}") from None


def _recorder(tune: ModuleType) -> Any:
    """A Tune callback, on the driver, that keeps every trial's scores, node, status and wall time (the
    results of remote trials, whatever the storage of the cluster)."""

    class Recorder(tune.Callback):
        def __init__(self) -> None:
            self.scores: dict[str, list[list[float]]] = {}
            self.info: dict[str, dict[str, Any]] = {}

        def on_trial_start(self, iteration, trials, trial, **info) -> None:
            self.info[_trial_name(trial)] = {"start": time.monotonic(), "status": "RUNNING", "node": ""}

        def on_trial_result(self, iteration, trials, trial, result, **info) -> None:
            name = _trial_name(trial)
            self.info[name]["node"] = result.get("node_ip", "")
            if "score" in result:
                self.scores.setdefault(name, []).append([int(result["step"]), float(result["score"])])

        def _end(self, trial, status: str) -> None:
            entry = self.info.setdefault(_trial_name(trial), {"start": time.monotonic(), "node": ""})
            entry |= {"status": status, "wall_time_s": round(time.monotonic() - entry["start"], 1)}

        def on_trial_complete(self, iteration, trials, trial, **info) -> None:
            self._end(trial, "TERMINATED")

        def on_trial_error(self, iteration, trials, trial, **info) -> None:
            self._end(trial, "ERROR")

    return Recorder()


def _trial_name(trial) -> str:
    return trial.config["trial"]["name"]


def _row(trial: Trial, scores: list[list[float]], info: dict[str, Any]) -> dict[str, Any]:
    """The results-table row of one trial."""
    pick = min if trial.lower_is_better else max
    best = pick(scores, key=lambda s: s[1]) if scores else (None, None)
    return {"trial": trial.name, "variant": trial.variant, "seed": trial.seed, "metric": trial.metric,
            "best_score": best[1], "best_step": best[0], "last_score": scores[-1][1] if scores else None,
            "scores": len(scores), "wall_time_s": info.get("wall_time_s"), "status": info.get("status", "NOT RUN"),
            "node": info.get("node", ""), "run": trial.run}  # fmt: skip


def sweep_markdown(rows: list[dict]) -> str:
    """The results table as markdown (scores to 4 significant digits)."""

    def cell(v: Any) -> str:
        return "" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    return "\n".join([*lines, *("| " + " | ".join(cell(r[c]) for c in COLUMNS) + " |" for r in rows)]) + "\n"


def run_sweep(
    config: Mapping[str, Any] | str | Path,
    out: str | Path = "runs/sweep",
    address: str | None = None,
    max_concurrent: int = 2,
    progress: bool = True,
) -> list[dict]:
    """Run the sweep ``config`` (a YAML file or its mapping) with Ray Tune, ``max_concurrent`` trials at a
    time, on a local Ray (``max_concurrent`` CPUs, started and stopped here) or the cluster at ``address``;
    write ``sweep.csv``, ``sweep.md`` and ``sweep.json`` into ``out``; return the table's rows.

    A trial that fails is in the table with its ``status``, ``ERROR`` (its error in ``out/tune/TRIAL/error.txt``).
    On a cluster, ``out`` should be on a filesystem every node shares: each run folder is written by the
    node that runs the trial (docs/scaling.md).
    """
    if isinstance(max_concurrent, bool) or not isinstance(max_concurrent, int) or max_concurrent < 1:
        raise ValueError(f"max_concurrent: expected a positive number of trials, got {max_concurrent!r}")
    trials = sweep_trials(config, out)
    out = Path(out).resolve()
    taken = [t.name for t in trials if Path(t.run).exists() and any(Path(t.run).iterdir())]
    if taken:
        raise ValueError(f"out: {out} already has the run folders of {', '.join(taken)}; choose another --out")
    script = train_script()  # here, not in every trial
    out.mkdir(parents=True, exist_ok=True)
    with ray_session(address, num_cpus=max_concurrent):
        from ray import tune

        recorder = _recorder(tune)
        names = {"trial_name_creator": _trial_name, "trial_dirname_creator": _trial_name}
        tuner = tune.Tuner(
            tune.with_resources(train_trial, {"cpu": 1}),
            param_space={"trial": tune.grid_search([dataclasses.asdict(t) for t in trials]), "script": str(script)},
            tune_config=tune.TuneConfig(max_concurrent_trials=max_concurrent, **names),
            run_config=tune.RunConfig(name="tune", storage_path=str(out), callbacks=[recorder], verbose=int(progress)),
        )
        tuner.fit()
    rows = [_row(t, recorder.scores.get(t.name, []), recorder.info.get(t.name, {})) for t in trials]
    write_csv(out / "sweep.csv", rows, COLUMNS)
    (out / "sweep.md").write_text(sweep_markdown(rows))
    (out / "sweep.json").write_text(json.dumps({t.name: recorder.scores.get(t.name, []) for t in trials}, indent=1))
    return rows
