"""Where the adaptive controller's tracking error comes from, and how much a residual could remove.

    python baselines/error_budget.py --out out/error_budget.md

On the protocol's validation set (train split: a development tool never runs the test split), the tuned
adaptive controller alone is run with
each randomised effect switched off in turn (Coulomb and viscous friction, disturbance, payload, mass
errors), and with an *oracle* residual that knows the episode's hidden joint friction and feeds it
forward at the agents' 50 Hz, ``τ_res = c·sign(q̇_d) + b·q̇_d`` held over each agent step. The oracle is
not a method (it reads hidden parameters); it bounds what a learned residual can gain from friction alone.

Then the same with the paper's hardware effects on (``realism="paper"``: delays, encoders, motor limits,
compliant connectors, docs/envs.md), each switched off in turn, against the error with all of them: first
with the gains tuned on the ideal plant, then with those tuned with the hardware on
(``controller_gains="tuned_realism"``, docs/tuning.md), where the randomised plant effects and the oracle
friction feed-forward are measured again: what a residual over that controller could remove.

Last, a probe of delay compensation over that controller: it tracks the reference a fixed lead ahead
(``LeadTrack``), with and without the randomised plant effects. A torque residual can express such a lead
(about ``K·lead·q̇_d``, smooth at the agents' 50 Hz); the probe says what it is worth. Its errors are
sampled at the agents' 50 Hz against the reference *now* (the env's own ``mse_error`` would use the led
reference), and so are those of the zero-lead row it is compared with.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from tqdm import tqdm

from m2r_gym.envs import TrackEnv
from m2r_gym.evaluation.protocol import Protocol, default_protocol
from m2r_gym.sim.hardware import REALISM_PRESETS

OFF = (0.0, 0.0)
SETTINGS = {
    "adaptive (all effects)": {},
    "without Coulomb friction": {"coulomb_range": OFF},
    "without viscous friction": {"viscous_range": OFF},
    "without disturbance": {"disturbance_range": OFF},
    "without payload": {"payload_range": OFF},
    "without mass errors": {"mass_spread": 0.0},
    "without any of them": {
        "coulomb_range": OFF,
        "viscous_range": OFF,
        "disturbance_range": OFF,
        "payload_range": OFF,
        "mass_spread": 0.0,
    },
}

PAPER_HARDWARE = REALISM_PRESETS["paper"]  # as explicit ranges, so that one of them can be switched off
HARDWARE_LABELS = {
    "control_delay_range": "control delay",
    "sensor_delay_range": "sensor delay",
    "encoder_resolution_range": "encoder quantisation",
    "encoder_noise_range": "encoder noise",
    "torque_ripple_range": "torque ripple",
    "torque_speed_range": "torque-speed limit",
    "mate_frequency_range": "connector compliance",  # rigid mates (their damping then acts on nothing)
}
HARDWARE = "adaptive, paper hardware (all effects)"
HARDWARE_SETTINGS = {
    HARDWARE: PAPER_HARDWARE,
    **{f"paper hardware without {name}": {**PAPER_HARDWARE, o: (0, 0)} for o, name in HARDWARE_LABELS.items()},
}
TUNED_HARDWARE = {**PAPER_HARDWARE, "controller_gains": "tuned_realism"}
REALISM = "adaptive_realism, paper hardware (all effects)"  # the gains tuned with the hardware on
TUNED_HARDWARE_NO_PLANT = {**TUNED_HARDWARE, **SETTINGS["without any of them"]}  # no randomised plant effects
REALISM_SETTINGS = {
    REALISM: TUNED_HARDWARE,
    **{f"adaptive_realism without {name}": {**TUNED_HARDWARE, o: (0, 0)} for o, name in HARDWARE_LABELS.items()},
    "adaptive_realism without friction, disturbance, payload, mass errors": TUNED_HARDWARE_NO_PLANT,
}


LEADS_MS = (1.0, 1.5, 2.0, 3.0)
SAMPLED = "adaptive_realism, errors at 50 Hz"
SAMPLED_OFF = "adaptive_realism without the plant effects, errors at 50 Hz"  # friction, disturbance, payload, mass


class LeadTrack(TrackEnv):
    """Track-v0 whose controller tracks the reference ``lead`` seconds ahead (a probe, not a method)."""

    lead = 0.0

    def _references(self, times: np.ndarray, out: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        return super()._references(times + self.lead, out)

    def reference_now(self) -> np.ndarray:
        """``q_d(t)`` without the lead: what the tracking error is measured against."""
        return super()._references(np.array([self.t]))[0][0]


def lead_env(lead_ms: float):
    """A :class:`LeadTrack` maker with a ``lead_ms`` lead."""

    def make(**kwargs) -> LeadTrack:
        env = LeadTrack(**kwargs)
        env.lead = lead_ms * 1e-3
        return env

    return make


def sampled_error(env: LeadTrack, info: dict) -> float:
    """Mean squared error of the joints now, against the reference without the lead."""
    return float(np.mean((env.reference_now() - env.sim.q) ** 2))


def oracle_friction(scale: float):
    """Residual action feeding forward ``scale`` × the plant's joint friction along the reference velocity."""

    def act(env: TrackEnv, obs: dict) -> np.ndarray:
        n = env.n_dof
        qd_d = obs["joints"][:n, 3]
        tau = scale * (env.sim.model.dof_frictionloss[:n] * np.sign(qd_d) + env.sim.model.dof_damping[:n] * qd_d)
        a = np.zeros(env.action_space.shape, np.float32)
        a[:n] = tau / (env.config.action_scale * env.tau_max)
        return np.clip(a, -1.0, 1.0)

    return act


def zero(env: TrackEnv, obs: dict) -> np.ndarray:
    return np.zeros(env.action_space.shape, np.float32)


def mean_rms(policy, env_kwargs: dict, protocol: Protocol, bar, make=TrackEnv, error=None) -> float:
    """Mean over the validation set's episodes of the RMS tracking error: of each step's ``mse_error`` (every
    physics step's error), or of ``error(env, info)`` at each agent step."""
    rms = []
    hi = protocol.n_modules[1]
    for asm, seeds in zip(protocol.assemblies("validation"), protocol.seeds("validation"), strict=True):
        for seed in seeds:
            env = make(assembly=asm, split=None, max_dof=hi - 1, max_modules=hi, **env_kwargs)
            obs, _ = env.reset(seed=seed)
            mse, done = [], False
            while not done:
                obs, _, terminated, truncated, info = env.step(policy(env, obs))
                mse.append(info["mse_error"] if error is None else error(env, info))
                done = terminated or truncated
            rms.append(np.sqrt(np.mean(mse)))
            bar.update()
    return float(np.mean(rms))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, help="also write the table here (markdown)")
    args = ap.parse_args(argv)

    p = default_protocol()
    oracle = "oracle friction feed-forward × {:g} (50 Hz)"
    # (setting, policy, env options, the setting it is compared with, env maker, error at 50 Hz or None)
    runs = [(name, zero, kw, "adaptive (all effects)") for name, kw in SETTINGS.items()]
    runs += [(oracle.format(s), oracle_friction(s), {}, "adaptive (all effects)") for s in (0.5, 1.0)]
    runs += [(name, zero, kw, HARDWARE) for name, kw in HARDWARE_SETTINGS.items()]
    runs += [(name, zero, kw, REALISM) for name, kw in REALISM_SETTINGS.items()]
    runs += [(f"adaptive_realism, {oracle.format(1.0)}", oracle_friction(1.0), TUNED_HARDWARE, REALISM)]
    runs = [(*run, TrackEnv, None) for run in runs]
    for label, kw in ((SAMPLED, TUNED_HARDWARE), (SAMPLED_OFF, TUNED_HARDWARE_NO_PLANT)):
        runs += [(label, zero, kw, SAMPLED, lead_env(0.0), sampled_error)]
        runs += [(f"{label}, reference lead {ms:g} ms", zero, kw, SAMPLED, lead_env(ms), sampled_error)
                 for ms in LEADS_MS]  # fmt: skip
    n = len(p.assemblies("validation")) * p.episode_set("validation").episodes
    bar = tqdm(total=len(runs) * n, desc="error budget (validation set)")
    results = {name: mean_rms(policy, kw, p, bar, make, error) for name, policy, kw, _, make, error in runs}
    bar.close()
    lines = ["| setting | mean RMS error [rad] | vs its reference (all effects) |", "|---|---:|---:|"]
    for name, _, _, reference, _, _ in runs:
        v, base = results[name], results[reference]
        lines.append(f"| {name} | {v:.3g} | {100 * (1 - v / base):+.1f} % |")
    table = "\n".join(lines) + "\n"
    print(table)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(table)


if __name__ == "__main__":
    main()
