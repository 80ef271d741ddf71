"""Methods: what each method name of an evaluation runs, as env options, and which gains its table reports.

Track-v0 and Reach-v0: an analytic controller with a gain set (``"adaptive"`` = tuned gains, ``"adaptive_paper"``
= the paper's, ``"adaptive_realism"`` = tuned with the paper's hardware effects on), a learned agent
(``"residual_rl"`` over the adaptive controller with the gains it trained over, ``"pure_rl"``), or (Track-v0) an
oracle bound: ``adaptive_oracle_gains`` (the adaptive law tuned on the evaluated assembly itself) and
``adaptive_informed`` (told the attached modules' true masses at each event; docs/results.md, "Headroom").

Locomotion-v0: ``cpg`` (the one-for-all gait of ``configs/gait.yaml`` tracked by the tuned adaptive controller),
``cpg_cmaes`` and ``cpg_cmaes_modules`` (a gait searched with CMA-ES for the assembly alone, one gait or one per
module: upper references no deployed controller has), ``cpg_nearest`` (the expert library's gait of the most
similar training assembly), ``cpg_distilled`` (the gait student's), ``residual_rl`` (an agent's residual torques
over ``cpg``), ``gait_rl`` (an agent modulating the student's gait in closed loop) and ``pure_rl``.

Every method of an evaluation sees the same assemblies, references, friction, disturbance, payload and mass
errors: they depend only on the episode seed.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from m2r_gym.control import CONTROLLERS, controller_config

GAIN_SUFFIXES = {"_paper": "paper", "_realism": "tuned_realism"}  # method-name suffix → gain set (none: "tuned")
ANALYTIC = ("pd", "computed_torque", "adaptive_model_free", "adaptive")
ANALYTIC_PAPER, ANALYTIC_REALISM = (tuple(m + suffix for m in ANALYTIC) for suffix in GAIN_SUFFIXES)
LEARNED = ("pure_rl", "residual_rl")  #: an agent acts in the episode (Track-v0, Reach-v0)
#: bounds, not deployable methods: the adaptive controller with gains tuned on the evaluated assembly itself, or told
#: the attached modules' true masses at each event (docs/results.md, "Headroom")
ORACLES = ("adaptive_oracle_gains", "adaptive_informed")
TRACK_METHODS = (*ANALYTIC, *ANALYTIC_PAPER, *ANALYTIC_REALISM, *LEARNED, *ORACLES)
REACH_METHODS = (*ANALYTIC, *ANALYTIC_PAPER, *ANALYTIC_REALISM, *LEARNED)

LOCOMOTION_ANALYTIC = ("cpg", "cpg_cmaes", "cpg_cmaes_modules", "cpg_nearest")
LOCOMOTION_LEARNED = ("pure_rl", "residual_rl", "gait_rl")  #: an agent acts in the episode
#: methods that run trial episodes on the evaluated assembly before committing to a gait (m2r compare --trials;
#: :mod:`m2r_gym.search.trials`): random search, the naive repertoire, the per-module CMA-ES cold and warm-started
TRIAL_METHODS = ("trials_random", "trials_repertoire", "trials_cmaes", "trials_cmaes_student", "trials_ite")
DEFAULT_TRIALS = (0, 1, 2, 4, 8, 16, 32)  #: the budgets ``m2r compare --trials`` runs when given no number
SUMMARY_TRIALS = (1, 2, 4, 8, 16, 32)  #: the budgets whose mean speed is a trial method's one number
#: a gait given per assembly
GAIT_METHODS = ("cpg_cmaes", "cpg_cmaes_modules", "cpg_nearest", "cpg_distilled", *TRIAL_METHODS)
LOCOMOTION_DEFAULT = (*LOCOMOTION_ANALYTIC, "cpg_distilled", *LOCOMOTION_LEARNED)
LOCOMOTION_METHODS = (*LOCOMOTION_DEFAULT, *TRIAL_METHODS)


def oracle_gain_set(realism: str | None) -> str:
    """The gain set an oracle starts from: the condition's one-for-all tuned gains (``tuned_realism`` with a
    hardware preset, as ``adaptive_realism``'s; else ``tuned``, as ``adaptive``'s)."""
    return "tuned_realism" if realism else "tuned"


def analytic_controller(method: str) -> tuple[str, str]:
    """``(controller, gain set)`` of an analytic method: ``"pd"`` → ``("pd", "tuned")``, ``"pd_paper"`` →
    ``("pd", "paper")``, ``"pd_realism"`` → ``("pd", "tuned_realism")``."""
    name, gains = method, "tuned"
    for suffix, gain_set in GAIN_SUFFIXES.items():
        if method.endswith(suffix):
            name, gains = method[: -len(suffix)], gain_set
    if name not in CONTROLLERS:
        raise ValueError(f"method: expected one of {TRACK_METHODS}, got {method!r}")
    return name, gains


def tracking_options(method: str, agent, overrides: Mapping[str, Any]) -> dict[str, Any]:
    """The env options of a Track-v0 or Reach-v0 method: its base controller and gains (a learned method's: the
    base it trained over; its action options come with the agent, :func:`~m2r_gym.evaluation.tasks.run_episode`)."""
    if method in LEARNED:
        return {"base_controller": "adaptive" if agent.residual else None,
                "controller_gains": agent.run["env_kwargs"].get("controller_gains", "tuned")}  # fmt: skip
    if method in ORACLES:
        informed = {"informed_events": True} if method == "adaptive_informed" else {}
        gains = oracle_gain_set(overrides.get("realism"))
        return {"base_controller": "adaptive", "controller_gains": gains, **informed}
    controller, gains = analytic_controller(method)
    if gains == "tuned":  # the condition's one-for-all gains: the shipped tuned set, or a file (m2r compare --gains)
        gains = overrides.get("controller_gains", gains)
    return {"base_controller": controller, "controller_gains": gains}


def locomotion_options(method: str, agent, overrides: Mapping[str, Any]) -> dict[str, Any]:
    """The env options of a Locomotion-v0 method: the adaptive controller tracking a gait (the shipped one unless
    the assembly's is given), none for ``pure_rl``."""
    return {"base_controller": None if method == "pure_rl" else "adaptive"}


def best_analytic(methods: tuple[str, ...] = (), gains: str = "tuned") -> str:
    """The tuned analytic method with the lowest tuning-set error: of the gains tuned with the hardware on
    (``configs/tuned_realism.yaml``'s studies, a ``*_realism`` method) when ``methods`` has ``*_realism``
    ones, else of ``gains``' (the shipped tuned set, or a file of ``m2r tune --out``). Chosen before any test
    episode is run."""
    realism = any(m in ANALYTIC_REALISM for m in methods)
    studies = controller_config("tuned_realism" if realism else gains).study
    scored = {name: studies[name]["rms_error"] for name in CONTROLLERS if name in studies}
    if not scored:
        raise ValueError("the tuned gain set has no study summaries: run m2r tune all")
    return min(scored, key=scored.get) + ("_realism" if realism else "")


def tracking_pairs(methods: tuple[str, ...], overrides: Mapping[str, Any]) -> list[tuple[str, str]]:
    """Each learned method over the best analytic controller, the adaptive one and the adaptive one tuned with
    the hardware effects on (``adaptive_realism``); each of those two adaptive controllers over every other
    analytic method (the margins the paper claims); each oracle over the adaptive controller of its gain set
    (``adaptive``, with a hardware preset ``adaptive_realism``): the headroom; each learned method over each oracle."""
    best = best_analytic(methods, overrides.get("controller_gains", "tuned"))
    pairs = []
    for m in (m for m in methods if m in LEARNED):
        pairs += [(m, ref) for ref in dict.fromkeys((best, "adaptive", "adaptive_realism")) if ref in methods]
    for adaptive in (a for a in ("adaptive", "adaptive_realism") if a in methods):
        pairs += [(adaptive, ref) for ref in methods
                  if ref not in (*LEARNED, *ORACLES, adaptive) and (ref, adaptive) not in pairs]  # fmt: skip
    base = headroom_base(overrides)
    oracles = [m for m in methods if m in ORACLES]
    pairs += [(o, base) for o in oracles if base in methods]
    pairs += [(m, o) for m in methods if m in LEARNED for o in oracles]
    return pairs


def headroom_base(overrides: Mapping[str, Any]) -> str:
    """The deployable controller an oracle bounds: the adaptive one of the condition's gain set."""
    return "adaptive_realism" if overrides.get("realism") else "adaptive"


def locomotion_pairs(methods: tuple[str, ...], overrides: Mapping[str, Any] | None = None) -> list[tuple[str, str]]:
    """The speed ratios a locomotion table reports: every method over the one-for-all ``cpg``; each
    method that gives an unsearched assembly a gait (retrieval, the student, the agents) over the gaits
    searched on that very assembly (``cpg_cmaes``, ``cpg_cmaes_modules``: the fraction of the upper
    reference it reaches); the student over retrieval, and the closed loop over its student."""
    deployable = [m for m in methods if m not in ("cpg", "cpg_cmaes", "cpg_cmaes_modules")]
    pairs = [(m, "cpg") for m in methods if m != "cpg" and "cpg" in methods]
    pairs += [(m, ref) for ref in ("cpg_cmaes", "cpg_cmaes_modules") if ref in methods for m in deployable]
    pairs += [(m, ref) for m, ref in (("cpg_distilled", "cpg_nearest"), ("gait_rl", "cpg_distilled"))
              if m in methods and ref in methods]  # fmt: skip
    cold = {trial_label(m)[1]: m for m in methods if trial_label(m)[0] == "trials_cmaes"}
    pairs += [(m, cold[k]) for m in methods if (k := trial_label(m)[1]) in cold and m != cold[k]]
    return pairs


def trial_label(label: str) -> tuple[str, int | None]:
    """``"trials_cmaes@8"`` → ``("trials_cmaes", 8)``: a trial method at a budget of 8 trials (the label of its
    row); any other name → ``(name, None)``."""
    method, at, k = label.partition("@")
    return (method, int(k)) if at and k.isdigit() else (label, None)
