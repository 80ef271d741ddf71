"""``m2r tune``: every analytic controller's gains, tuned with the same budget and procedure (Optuna).

    m2r tune all            # PD, computed torque, adaptive (model-based and model-free) → ./tuned.yaml
    m2r tune all --realism paper            # the same with the hardware effects on → ./tuned_realism.yaml
    m2r tune pd --evaluate kp=270 kd=4.5    # one gain set on the tuning set, no tuning
    m2r tune cpg            # Locomotion-v0's one-for-all gait → ./gait.yaml

Each writes into the working directory unless given ``--out FILE`` (:data:`DEFAULT_OUT`), never into the
installed package; ``--gains FILE`` reads such a file back wherever a command takes a gain set. The shipped
sets (``m2r_gym/configs/tuned.yaml``, ...) are those files, written with ``--out`` into a checkout.

Each controller gets the same number of trials of Optuna's TPE sampler with the same seed, starting from
its paper gains (``configs/controller.yaml``) as trial 0. A trial runs the protocol's **tuning set**
(train-split assemblies, ``configs/protocol.yaml``); the objective is the mean RMS tracking error over its
episodes. A trial is infeasible when any episode blows up or chatters: the command's RMS rate of change
at 1 kHz, ``sqrt(mean((Δτ/Δt)²))``, above ``max_torque_rate`` in any episode (docs/tuning.md has the
measurements behind the 50 N·m/s default). The best feasible trial is the tuned gain set.

Locomotion-v0's gait (:class:`~m2r_gym.control.cpg.CPG`) is tuned the same way (:func:`run_study`: the
same sampler, trials, seed and start-up trials, the CPG's default parameters as trial 0) on the locomotion
protocol's tuning set: the objective is the mean forward speed (flips count as no progress), and a trial
with a blow-up is infeasible.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from m2r_gym.control import CONTROLLERS, DEFAULT_GAINS, ControllerConfig, controller_config
from m2r_gym.control.cpg import CPG, GAIT_BOUNDS, GAIT_CONFIG, PHASE_BY
from m2r_gym.evaluation.episodes import TrackEpisode
from m2r_gym.evaluation.methods import oracle_gain_set
from m2r_gym.evaluation.protocol import SEARCH_SEED, Protocol, default_protocol
from m2r_gym.evaluation.report import markdown_table
from m2r_gym.evaluation.tasks import LOCOMOTION, TRACK, run_episode, run_method
from m2r_gym.robot.assembly import Assembly
from m2r_gym.util.errors import UserError
from m2r_gym.util.extras import require

MAX_TORQUE_RATE = 50.0  # [N·m/s]
TRIALS = 80
#: where m2r tune writes without --out: the working directory (the controllers' gains, with --realism, the gait)
DEFAULT_OUT = {"controllers": "tuned.yaml", "realism": "tuned_realism.yaml", "cpg": "gait.yaml"}
STARTUP_TRIALS = 15  # random trials before TPE models the objective
# searched gains: name → (low, high, log scale); every other gain keeps its paper value
# (wide enough that the chattering constraint, not the box, bounds the gains: a first run with boxes 10× narrower
# ended on the upper bound of PD's kp and the adaptive Λ; docs/tuning.md)
_ADAPTIVE = {"lam": (5.0, 3000.0, True), "kd": (0.01, 20.0, True), "w": (0.0, 5.0, False), "phi": (0.01, 3.0, True),
             "gamma": (1.0, 1e4, True)}  # fmt: skip
SPACES: dict[str, dict[str, tuple[float, float, bool]]] = {
    "pd": {"kp": (10.0, 1e5, True), "kd": (0.1, 100.0, True)},
    "computed_torque": {"kp": (100.0, 1e7, True), "kd": (1.0, 1e4, True)},
    "adaptive_model_free": _ADAPTIVE,
    "adaptive": _ADAPTIVE,
}
#: with a hardware preset the adaptive laws also tune their reference lead [s] (AdaptiveGains.lead): the hardware's
#: control and sensor delays are 2–5 ms together, and a constant 1.5–2 ms lead cut the error 13 % (docs/results.md)
LEAD_SPACE = {"lead": (0.0, 0.005, False)}
LED = ("adaptive", "adaptive_model_free")  #: the laws with a lead gain


def search_space(controller: str, realism: str | None = None) -> dict[str, tuple[float, float, bool]]:
    """The gains a per-assembly tuning searches for ``controller``: :data:`SPACES`', and with ``realism`` an
    adaptive law's lead too (from the shipped set, which has its tuned lead)."""
    return {**SPACES[controller], **(LEAD_SPACE if realism and controller in LED else {})}


@dataclasses.dataclass(frozen=True)
class Score:
    """A gain set on the tuning set: mean RMS error [rad], worst RMS torque rate [N·m/s], blow-ups."""

    rms_error: float
    max_torque_rate: float
    unstable: int

    def feasible(self, max_torque_rate: float = MAX_TORQUE_RATE) -> bool:
        return self.unstable == 0 and self.max_torque_rate <= max_torque_rate


def with_gains(config: ControllerConfig, controller: str, values: dict[str, float]) -> ControllerConfig:
    """``config`` with ``controller``'s gains replaced by ``values`` (unknown names are a ``ValueError``)."""
    gains = config.gains(controller)
    names = {f.name for f in dataclasses.fields(gains)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(f"gains: {controller} has no gain {unknown[0]!r} (has {', '.join(sorted(names))})")
    return dataclasses.replace(config, **{controller: dataclasses.replace(gains, **values)})


def score(controller: str, config: ControllerConfig, protocol: Protocol | None = None,
          realism: str | None = None) -> Score:  # fmt: skip
    """Run ``controller`` with ``config``'s gains on every episode of the protocol's tuning set (with the
    hardware preset ``realism``, if given)."""
    p = default_protocol() if protocol is None else protocol
    pairs = zip(p.assemblies("tuning"), p.seeds("tuning"), strict=True)
    options = {"base_controller": controller, "controller_gains": config, "realism": realism}
    return _score([run_episode(TRACK, asm, seed, p.episode_seconds, p.n_modules, options)
                   for asm, s in pairs for seed in s])  # fmt: skip


def _score(eps: list[TrackEpisode]) -> Score:
    errors, rates = [ep.rms_error for ep in eps], [ep.rms_torque_rate for ep in eps]
    return Score(float(np.mean(errors)), float(np.max(rates)), sum(ep.unstable for ep in eps))


Space = dict[str, tuple[float, float, bool] | tuple[str, ...]]  # a float box (low, high, log) or choices


def run_study(
    name: str,
    space: Space,
    evaluate: Callable[[dict[str, Any]], tuple[float, dict[str, float]]],
    start: dict[str, Any],
    infeasible: str,
    trials: int = TRIALS,
    seed: int = 0,
    progress: bool = True,
) -> tuple[Any, dict[str, Any]]:
    """Minimise ``evaluate(values) → (objective, constraints)`` over ``space`` with Optuna's TPE sampler:
    ``trials`` trials, ``seed``, :data:`STARTUP_TRIALS` random ones, ``start`` as trial 0. A trial is
    feasible when every constraint is ≤ 0 (``infeasible`` says what it means when none is). Returns the
    best feasible trial (an Optuna ``FrozenTrial``) and the summary every study shares: budget, sampler,
    feasible trials, best trial, searched space, wall time."""
    optuna = require("optuna", "tune")
    from tqdm import tqdm

    if trials < 1:
        raise ValueError(f"trials: expected at least 1, got {trials}")

    def suggest(trial: optuna.Trial, key: str, box) -> Any:
        if isinstance(box[0], str):
            return trial.suggest_categorical(key, list(box))
        lo, hi, log = box
        return trial.suggest_float(key, lo, hi, log=log)

    def objective(trial: optuna.Trial) -> float:
        value, constraints = evaluate({k: suggest(trial, k, box) for k, box in space.items()})
        for key, c in constraints.items():  # Optuna's convention: feasible when every value is ≤ 0
            trial.set_constraint(key, c)
        trial.set_user_attr("constraints", constraints)
        return value

    began = time.time()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=STARTUP_TRIALS)
    study = optuna.create_study(direction="minimize", sampler=sampler)
    study.enqueue_trial(start)
    with tqdm(total=trials, desc=f"tune {name}", disable=not progress) as bar:
        study.optimize(objective, n_trials=trials, callbacks=[lambda *_: bar.update()])
    feasible = [t for t in study.trials if all(c <= 0 for c in t.user_attrs["constraints"].values())]
    if not feasible:
        raise UserError(f"tune {name}: no feasible trial in {trials} ({infeasible})")
    best = min(feasible, key=lambda t: t.value)
    searched = {k: list(box) if isinstance(box[0], str) else [box[0], box[1], "log" if box[2] else "linear"]
                for k, box in space.items()}  # fmt: skip
    summary = {"trials": trials, "feasible": len(feasible), "sampler": "optuna TPESampler", "seed": seed,
               "startup_trials": STARTUP_TRIALS, "best_trial": best.number, "searched": searched,
               "wall_time_s": round(time.time() - began, 1)}  # fmt: skip
    return best, summary


def tune(
    controller: str,
    trials: int = TRIALS,
    seed: int = 0,
    max_torque_rate: float | None = MAX_TORQUE_RATE,
    protocol: Protocol | None = None,
    progress: bool = True,
    realism: str | None = None,
) -> tuple[ControllerConfig, dict[str, Any]]:
    """Tune ``controller``: the paper config with its best feasible gains, and the study's summary. With
    ``realism`` (a hardware preset, ``"paper"``) every tuning episode runs with those effects on.

    ``max_torque_rate=None``: the chattering limit is the paper gains' own worst RMS torque rate on the same
    episodes (no tuned gain set may chatter more than the paper's): with the encoders' quantisation and noise
    every gain set's command changes at 1 kHz far beyond the ideal plant's 50 N·m/s (docs/tuning.md)."""
    if controller not in CONTROLLERS:
        raise ValueError(f"controller: expected one of {CONTROLLERS}, got {controller!r}")
    require("optuna", "tune")  # before the paper gains' episodes, not after them
    paper = controller_config("paper")
    space = SPACES[controller]
    start_gains = paper.gains(controller)
    start = {k: float(np.clip(getattr(start_gains, k), lo, hi)) for k, (lo, hi, _) in space.items()}
    paper_score = score(controller, with_gains(paper, controller, start), protocol, realism)  # trial 0's
    if max_torque_rate is None:
        max_torque_rate = paper_score.max_torque_rate
    scores: list[Score] = []  # one per trial

    def evaluate(values: dict[str, float]) -> tuple[float, dict[str, float]]:
        first = not scores and values == start
        s = paper_score if first else score(controller, with_gains(paper, controller, values), protocol, realism)
        scores.append(s)
        return s.rms_error, {"torque_rate": s.max_torque_rate - max_torque_rate, "unstable": float(s.unstable)}

    best, summary = run_study(controller, space, evaluate, start, "all chattered or blew up", trials, seed,
                              progress)  # fmt: skip
    b, first = scores[best.number], scores[0]
    config = with_gains(paper, controller, best.params)
    if realism and controller in LED:  # then the lead alone over those gains
        config, lead = _tune_lead(controller, config, b, protocol, realism, max_torque_rate, trials, seed, progress)
        b = lead.pop("score")
        summary["lead_study"] = lead
    summary |= {"max_torque_rate": max_torque_rate, "rms_error": b.rms_error, "torque_rate": b.max_torque_rate,
                "paper_rms_error": first.rms_error, "paper_torque_rate": first.max_torque_rate,
                "realism": realism}  # fmt: skip
    return config, summary


def _tune_lead(controller: str, config: ControllerConfig, no_lead: Score, protocol: Protocol | None, realism: str,
               limit: float, trials: int, seed: int,
               progress: bool) -> tuple[ControllerConfig, dict[str, Any]]:  # fmt: skip
    """The second study of :func:`tune` with a hardware preset: an adaptive law's lead alone (:data:`LEAD_SPACE`)
    over its tuned gains, with the same sampler, trials, seed and chattering limit, trial 0 without a lead (a
    joint search of the six gains with the same 80 trials ended worse than the five alone: 1.94 against 1.67 mrad
    on the tuning set). ``no_lead``: the first study's best score, trial 0's. The config with the best lead, and the
    study's summary with its best ``score``."""
    scores: list[Score] = []

    def evaluate(values: dict[str, float]) -> tuple[float, dict[str, float]]:
        first = not scores and values == {"lead": 0.0}
        s = no_lead if first else score(controller, with_gains(config, controller, values), protocol, realism)
        scores.append(s)
        return s.rms_error, {"torque_rate": s.max_torque_rate - limit, "unstable": float(s.unstable)}

    best, summary = run_study(f"{controller} lead", LEAD_SPACE, evaluate, {"lead": 0.0}, "all chattered or blew up",
                              trials, seed, progress)  # fmt: skip
    summary |= {"score": scores[best.number], "rms_error": scores[best.number].rms_error,
                "no_lead_rms_error": scores[0].rms_error}  # fmt: skip
    return with_gains(config, controller, best.params), summary


ORACLE_EPISODES = 4  # search episodes of a per-assembly tuning (its own seeds, SEARCH_SEED + k)


def tune_for_assembly(
    asm: Assembly,
    episode_seconds: float,
    n_modules: tuple[int, int],
    trials: int = TRIALS,
    episodes: int = ORACLE_EPISODES,
    reconfigure_prob: float = 0.0,
    reconfigure_kinds: tuple[str, ...] = ("payload",),
    realism: str | None = None,
    seed: int = 0,
) -> tuple[ControllerConfig, dict[str, Any]]:
    """The adaptive controller's gains tuned for one assembly (``m2r compare``'s ``adaptive_oracle_gains``): the
    study of :func:`tune` (the same sampler, box, trials, seed and chattering limit) on ``episodes`` search
    episodes of ``asm`` alone (seeds ``SEARCH_SEED + k``, never an evaluated one), under the condition's events
    and hardware. Trial 0 is the one-for-all gain set the condition ships (``tuned``, with ``realism``
    ``tuned_realism``). The chattering limit is that set's own (its study's) or its worst torque rate on these
    episodes, whichever is higher: no trial may chatter more than the shipped gains do here, and those stay
    feasible unless they blow up, so the oracle does no worse than them on its search episodes. Returns the
    gains and the study's summary."""
    require("optuna", "adaptive_oracle_gains")
    shipped = controller_config(oracle_gain_set(realism))
    space = search_space("adaptive", realism)
    start = {k: float(np.clip(getattr(shipped.adaptive, k), lo, hi)) for k, (lo, hi, _) in space.items()}
    conditions = {"reconfigure_prob": reconfigure_prob, "realism": realism, "reconfigure_kinds": reconfigure_kinds}

    def run(values: dict[str, float]) -> Score:
        config = with_gains(shipped, "adaptive", values)
        options = {"base_controller": "adaptive", "controller_gains": config, **conditions}
        return _score([run_episode(TRACK, asm, SEARCH_SEED + k, episode_seconds, n_modules, options)
                       for k in range(episodes)])  # fmt: skip

    first = run(start)  # trial 0's, run first: its torque rate is part of the limit
    limit = max(shipped.study.get("adaptive", {}).get("max_torque_rate", MAX_TORQUE_RATE), first.max_torque_rate)
    scores: list[Score] = []  # one per trial

    def evaluate(values: dict[str, float]) -> tuple[float, dict[str, float]]:
        s = first if not scores and values == start else run(values)
        scores.append(s)
        return s.rms_error, {"torque_rate": s.max_torque_rate - limit, "unstable": float(s.unstable)}

    best, summary = run_study("adaptive (one assembly)", space, evaluate, start, "all chattered or blew up", trials,
                              seed, progress=False)  # fmt: skip
    summary |= {"episodes": episodes, "max_torque_rate": limit, "rms_error": scores[best.number].rms_error,
                "start_rms_error": scores[0].rms_error}  # fmt: skip
    return with_gains(shipped, "adaptive", best.params), summary


# Locomotion-v0's gait: the searched CPG parameters (ramp_seconds keeps its default)
GAIT_SPACE: Space = {**{k: (*box, k == "frequency") for k, box in GAIT_BOUNDS.items()},  # the frequency log-scaled
                     "phase_by": PHASE_BY}  # fmt: skip


@dataclasses.dataclass(frozen=True)
class GaitScore:
    """A gait on a set of episodes: mean forward speed [m/s] (flips and blow-ups count 0), success rate,
    flips and blow-ups."""

    forward_speed: float
    success_rate: float
    flips: int
    unstable: int


def score_gait(gait: CPG, protocol: Protocol | None = None, name: str = "tuning") -> GaitScore:
    """``gait`` tracked by the tuned adaptive controller on set ``name`` of the locomotion protocol."""
    p = default_protocol(LOCOMOTION) if protocol is None else protocol
    assemblies = p.assemblies(name)
    runs = run_method(LOCOMOTION, "cpg", assemblies, p.seeds(name), p.episode_seconds, p.n_modules,
                      overrides={"gait": gait})  # fmt: skip
    eps = [ep for row in runs for ep in row]
    return GaitScore(float(np.mean([ep.forward_speed for ep in eps])),
                     float(np.mean([ep.success(p.success_speed) for ep in eps])), sum(ep.flipped for ep in eps),
                     sum(ep.unstable for ep in eps))  # fmt: skip


def tune_gait(
    trials: int = TRIALS, seed: int = 0, protocol: Protocol | None = None, progress: bool = True
) -> tuple[CPG, dict[str, Any]]:
    """Tune the one-for-all gait on the locomotion protocol's tuning set; the gait and the study's summary."""
    default = CPG()  # trial 0, whatever configs/gait.yaml holds: a rerun reproduces the study
    scores: list[GaitScore] = []

    def evaluate(values: dict[str, Any]) -> tuple[float, dict[str, float]]:
        s = score_gait(dataclasses.replace(default, **values), protocol)
        scores.append(s)
        return -s.forward_speed, {"unstable": float(s.unstable)}

    start = {k: getattr(default, k) for k in GAIT_SPACE}
    best, summary = run_study("cpg", GAIT_SPACE, evaluate, start, "all blew up", trials, seed, progress)
    b, first = scores[best.number], scores[0]
    summary |= {"forward_speed": b.forward_speed, "success_rate": b.success_rate, "flips": b.flips,
                "start_forward_speed": first.forward_speed, "start_success_rate": first.success_rate,
                "start": start}  # fmt: skip
    return dataclasses.replace(default, **best.params), summary


def write_gait(gait: CPG, study: dict[str, Any], path: str | Path = DEFAULT_OUT["cpg"]) -> Path:
    """Write the gait and its study as YAML (``configs/gait.yaml``'s format)."""
    header = (
        "# Locomotion-v0's analytic gait: one CPG parameter set for every assembly (m2r_gym/control/cpg.py),\n"
        "# written by `m2r tune cpg` (docs/locomotion.md): Optuna TPE on the locomotion protocol's tuning set.\n"
    )
    path = Path(path)
    path.write_text(header + yaml.safe_dump({"cpg": dataclasses.asdict(gait), "study": study}, sort_keys=False))
    return path


def write_tuned(config: ControllerConfig, studies: dict[str, dict[str, Any]], path: str | Path,
                realism: str | None = None) -> Path:  # fmt: skip
    """Write the tuned gains and each controller's study summary as YAML (``configs/tuned.yaml``'s format)."""
    doc: dict[str, Any] = {}
    for name in CONTROLLERS:
        doc[name] = dataclasses.asdict(config.gains(name))
    doc["study"] = studies
    command = "m2r tune all" + (f" --realism {realism}" if realism else "")
    header = (
        f"# Tuned gains of every analytic controller, written by `{command}` (docs/tuning.md).\n"
        "# The same budget for each: Optuna TPE, the same trials and seed, on the protocol's tuning set.\n"
    )
    path = Path(path)
    path.write_text(header + yaml.safe_dump(doc, sort_keys=False))
    return path


def tune_controllers(
    controllers: tuple[str, ...] = CONTROLLERS,
    out: str | Path = DEFAULT_OUT["controllers"],
    trials: int = TRIALS,
    seed: int = 0,
    max_torque_rate: float | None = MAX_TORQUE_RATE,
    protocol: Protocol | None = None,
    progress: bool = True,
    realism: str | None = None,
    gains: str | Path = DEFAULT_GAINS,
) -> dict[str, dict[str, Any]]:
    """Tune ``controllers`` (with the hardware preset ``realism``, if given) and write them into ``out``; the
    others keep their gains (and studies) from ``out`` if it exists, else from the gain set ``gains``."""
    out = Path(out)
    config = ControllerConfig.from_yaml(out) if out.exists() else controller_config(gains)
    studies = dict(config.study)
    for name in controllers:
        tuned, studies[name] = tune(name, trials, seed, max_torque_rate, protocol, progress, realism)
        config = dataclasses.replace(config, **{name: tuned.gains(name)})
    studies = {name: studies[name] for name in CONTROLLERS if name in studies}
    write_tuned(config, studies, out, realism)
    return studies


def tuning_table(config: ControllerConfig) -> str:
    """The studies of a tuned gain set as a markdown table: budget, feasible trials, tuning-set error and
    torque rate of the tuned and of the paper gains, and the tuned gains."""
    header = ["controller", "trials (feasible)", "RMS error, tuned [rad]", "RMS error, paper gains [rad]",
              "torque rate, tuned [N·m/s]", "torque rate, paper gains [N·m/s]", "tuned gains"]  # fmt: skip
    rows = []
    for name in CONTROLLERS:
        st = config.study.get(name)
        if st is None:
            continue
        searched = [*st["searched"], *st.get("lead_study", {}).get("searched", {})]  # the lead's second study
        gains = ", ".join(f"{k} {getattr(config.gains(name), k):.4g}" for k in searched)
        rows.append([name, f"{st['trials']} ({st['feasible']})", f"{st['rms_error']:.3g}",
                     f"{st['paper_rms_error']:.3g}", f"{st['torque_rate']:.1f}", f"{st['paper_torque_rate']:.1f}",
                     gains])  # fmt: skip
    return markdown_table(header, rows, "lrrrrrl")


def render_tuned(argument: str, root: Path) -> str:
    """``m2r docs`` source ``tuned table`` (``tuned realism-table``): :func:`tuning_table` of
    ``root / configs/tuned.yaml`` (``tuned_realism.yaml``)."""
    files = {"table": "tuned.yaml", "realism-table": "tuned_realism.yaml"}
    if argument not in files:
        raise ValueError(f"tuned: expected one of the arguments {tuple(files)}, got {argument!r}")
    return tuning_table(ControllerConfig.from_yaml(root / "configs" / files[argument]))


def gait_table(path: str | Path = GAIT_CONFIG) -> str:
    """The gait's study as a markdown table: budget, tuning-set speed and success of the tuned and of the
    starting gait, and the tuned parameters."""
    doc = yaml.safe_load(Path(path).read_text())
    st, gait = doc["study"], CPG.from_yaml(path)
    values = {k: getattr(gait, k) for k in st["searched"]}
    params = ", ".join(f"{k} {v}" if isinstance(v, str) else f"{k} {v:.4g}" for k, v in values.items())
    header = ["trials (feasible)", "forward speed, tuned [m/s]", "success, tuned", "flips, tuned",
              "forward speed, start [m/s]", "success, start", "tuned gait"]  # fmt: skip
    row = [f"{st['trials']} ({st['feasible']})", f"{st['forward_speed']:.4f}", f"{st['success_rate']:.2f}",
           str(st["flips"]), f"{st['start_forward_speed']:.4f}", f"{st['start_success_rate']:.2f}", params]  # fmt: skip
    return markdown_table(header, [row], "rrrrrrl")


def render_gait(argument: str, root: Path) -> str:
    """``m2r docs`` source ``gait table``: :func:`gait_table` of ``root / configs/gait.yaml``."""
    if argument != "table":
        raise ValueError(f"gait: expected the argument 'table', got {argument!r}")
    return gait_table(root / "configs" / "gait.yaml")
