"""Episodes: one method on one assembly with one seed, on Track-v0, and the metrics of the run.

A method is an analytic controller with a gain set (``"adaptive"`` = tuned gains, ``"adaptive_paper"`` =
the paper's, ``"adaptive_realism"`` = tuned with the paper's hardware effects on), or a learned agent
(``"residual_rl"`` over the adaptive controller with the gains it trained over, ``"pure_rl"``).
Every method of an evaluation sees the same assemblies, references, friction, disturbance, payload and
mass errors: they depend only on the episode seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from m2r_gym.control import CONTROLLERS, ControllerConfig
from m2r_gym.envs import EnvConfig
from m2r_gym.robot.assembly import Assembly

GAIN_SUFFIXES = {"_paper": "paper", "_realism": "tuned_realism"}  # method-name suffix → gain set (none: "tuned")
ANALYTIC = ("pd", "computed_torque", "adaptive_model_free", "adaptive")
ANALYTIC_PAPER, ANALYTIC_REALISM = (tuple(m + suffix for m in ANALYTIC) for suffix in GAIN_SUFFIXES)
LEARNED = ("pure_rl", "residual_rl")
#: bounds, not deployable methods: the adaptive controller with gains tuned on the evaluated assembly itself, or told
#: the attached modules' true masses at each event (docs/results.md, "Headroom")
ORACLES = ("adaptive_oracle_gains", "adaptive_informed")
METHODS = (*ANALYTIC, *ANALYTIC_PAPER, *ANALYTIC_REALISM, *LEARNED, *ORACLES)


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
        raise ValueError(f"method: expected one of {METHODS}, got {method!r}")
    return name, gains


@dataclass
class Episode:
    """One episode's metrics and its error trace."""

    rms_error: float  #: [rad] over the joints and the physics steps
    max_error: float  #: [rad] largest |q_d − q| over the joints and the physics steps
    rms_torque: float  #: [N·m]
    rms_torque_rate: float  #: [N·m/s] RMS of (τ_k − τ_{k−1}) / Δt at 1 kHz: the chattering criterion of ``m2r tune``
    unstable: bool
    errors: np.ndarray  #: (steps, joints): q_d − q at the agent steps, as the observation shows it (rows NaN-padded
    #: if the joints changed)
    events: int = 0  #: reconfiguration events (attach or detach) that happened
    post_event_rms: float = float("nan")  #: [rad] RMS error over the 1 s after each event (NaN without events)


def padding(
    n_modules: tuple[int, int], reconfigure_prob: float = 0.0, agent=None, locked_terminal: bool = True,
    reconfigure_kinds: tuple[str, ...] = ("payload",),
) -> tuple[int, int]:  # fmt: skip
    """``(max_dof, max_modules)`` of an evaluation's spaces: the env's own slots for ``n_modules`` and its
    reconfiguration events (:class:`~m2r_gym.envs.config.EnvConfig`); an agent that is not size-agnostic
    gets the slots it was trained with, which must be enough."""
    cfg = EnvConfig(n_modules=tuple(n_modules), locked_terminal=locked_terminal, reconfigure_prob=reconfigure_prob,
                    reconfigure_kinds=reconfigure_kinds)  # fmt: skip
    need = (cfg.dof_slots, cfg.module_slots)
    if agent is None or agent.any_size:
        return need
    have = agent.slots
    if have[0] < need[0] or have[1] < need[1]:
        hi = n_modules[1]
        raise ValueError(f"agent: trained with {have[0]} joint and {have[1]} module slots; {n_modules[0]}–{hi} "
                         f"modules{' with reconfiguration' if reconfigure_prob > 0 else ''} need {need[0]} and "
                         f"{need[1]} (train with --env-kwargs max_dof:{need[0]} max_modules:{need[1]}, or a "
                         "ModularPolicy)")  # fmt: skip
    return have


def run_episode(
    asm: Assembly,
    seed: int,
    episode_seconds: float,
    n_modules: tuple[int, int],
    controller: str | None = "adaptive",
    gains: str | ControllerConfig = "tuned",
    agent=None,
    reconfigure_prob: float = 0.0,
    realism: str | None = None,
    reconfigure_kinds: tuple[str, ...] = ("payload",),
    informed: bool = False,
) -> Episode:
    """One Track-v0 episode on ``asm``: ``controller`` (with ``gains``) as the base, plus ``agent``'s
    actions if given (an :class:`~m2r_gym.learning.agent.Agent`); spaces padded by :func:`padding`.
    ``informed``: the env's ``informed_events`` oracle (the controller told the attached modules' true masses).

    With ``reconfigure_prob > 0`` modules (of ``reconfigure_kinds``: payload, actuated) are attached and
    detached mid-episode on the schedule of the episode seed (the same for every method), and the error over
    the 1 s after each event is kept.
    ``realism`` is the env's hardware preset (``"paper"``: delays, encoders, motor limits; the same draws
    for every method); errors are the true ones, not the sensors' readings.
    """
    from m2r_gym.envs import TrackEnv
    from m2r_gym.envs.base import finite

    max_dof, max_modules = padding(n_modules, reconfigure_prob, agent, reconfigure_kinds=reconfigure_kinds)
    env = TrackEnv(assembly=asm, base_controller=controller, controller_gains=gains, split=None,
                   episode_seconds=episode_seconds, max_dof=max_dof, max_modules=max_modules,
                   reconfigure_prob=reconfigure_prob, reconfigure_kinds=reconfigure_kinds, realism=realism,
                   informed_events=informed, **(agent.env_options() if agent is not None else {}))  # fmt: skip
    obs, _ = env.reset(seed=seed)
    if agent is not None:
        agent.reset()
    zero = np.zeros(env.action_space.shape, np.float32)
    mse, mse_tau, mse_step, errors, events, unstable, max_error = [], [], [], [], [], False, 0.0
    while True:
        action = zero if agent is None else agent.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        unstable |= info["unstable"]
        mse.append(info["mse_error"])
        mse_tau.append(info["mse_torque"])
        mse_step.append(info["mse_torque_step"])
        max_error = max(max_error, info["max_error"])
        errors.append(finite(env.joint_errors))  # as the observation would show the true state
        if info["reconfigured"]:
            events.append(len(mse))  # the first step after the event
        if terminated or truncated:
            break
    width = max(len(e) for e in errors)  # the joints changed mid-episode: shorter rows NaN-padded
    err = np.array([np.pad(e, (0, width - len(e)), constant_values=np.nan) for e in errors])
    rms_torque = float(np.sqrt(np.mean(mse_tau)) * env.tau_max)
    rate = float(np.sqrt(np.mean(mse_step)) / env.dt_physics)
    window = round(1.0 / env.dt)  # agent steps in 1 s
    after = [m for k in events for m in mse[k : k + window]]
    post = float(np.sqrt(np.mean(after))) if after else float("nan")
    return Episode(float(np.sqrt(np.mean(mse))), float(max_error), rms_torque, rate, bool(unstable), err, len(events),
                   post)  # fmt: skip


def run_method(
    method: str, assemblies: list[Assembly], seeds: list[list[int]], episode_seconds: float,
    n_modules: tuple[int, int], agent=None, progress=None, reconfigure_prob: float = 0.0, realism: str | None = None,
    reconfigure_kinds: tuple[str, ...] = ("payload",), oracle_gains: list[ControllerConfig] | None = None,
) -> list[list[Episode]]:  # fmt: skip
    """``method`` on every assembly with its seeds (``seeds[a]``): episodes as ``[assembly][episode]``.

    ``agent`` is required for the learned methods, ``oracle_gains`` (each assembly's own tuned gains,
    :func:`m2r_gym.search.tune.tune_for_assembly`) for ``adaptive_oracle_gains``;
    ``progress`` is called after each episode;
    ``reconfigure_prob`` is the chance of a reconfiguration event per agent step, ``reconfigure_kinds`` what it
    may do and ``realism`` the hardware preset (:func:`run_episode`).
    """
    if method in LEARNED:
        if agent is None:
            raise ValueError(f"method {method!r} needs an agent")
        controller = "adaptive" if agent.residual else None
        gains = agent.run["env_kwargs"].get("controller_gains", "tuned")  # the base it trained over
    elif method in ORACLES:
        controller, gains, agent = "adaptive", oracle_gain_set(realism), None
        if method == "adaptive_oracle_gains" and (oracle_gains is None or len(oracle_gains) != len(assemblies)):
            raise ValueError("adaptive_oracle_gains: needs oracle_gains, each assembly's tuned gains")
    else:
        (controller, gains), agent = analytic_controller(method), None
    out = []
    for a, (asm, asm_seeds) in enumerate(zip(assemblies, seeds, strict=True)):
        row, own = [], oracle_gains[a] if method == "adaptive_oracle_gains" else gains
        for seed in asm_seeds:
            row.append(run_episode(asm, seed, episode_seconds, n_modules, controller, own, agent, reconfigure_prob,
                                   realism, reconfigure_kinds, method == "adaptive_informed"))  # fmt: skip
            if progress is not None:
                progress()
        out.append(row)
    return out
