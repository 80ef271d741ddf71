"""``bench headline`` and ``bench targets``: the headline statements, each naming the work compared, and the
headline figures against their targets (6 modules; env record names carry their physics steps: a glob)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

from m2r_gym.tools.bench import fmt_ratio, fmt_value
from m2r_gym.tools.docsync.records import Records, bold_ratio, steps_text
from m2r_gym.util.timing import FUSED, PIN_ALL, THREE

DYN = "dynamics"
FUSED6, THREE6, ALL6 = f"{FUSED} (6 modules)", f"{THREE} (6 modules)", f"{PIN_ALL} (6 modules)"
RNEA6, GEN6 = "inverse dynamics (6 modules)", "generate() (6 modules)"
BATCH6 = "M+C+G, terms_batch per state (B = 1000, 1 thread) (6 modules)"
BATCH6_2 = "M+C+G, terms_batch per state (B = 1000, 2 threads) (6 modules)"
TRACK = "Track-v0 residual (adaptive base)"
TRACK_RATE = f"{TRACK} (6 modules, *), env steps/s"
TRACK_SIM = f"{TRACK} (6 modules), simulated s per wall-clock s"
TRACK_PHYS = f"{TRACK} (6 modules), wall time per physics step"
TRACK_RESET = "Track-v0 reset (6 modules: sample, build, compile, generate)"
LOCO = "Locomotion-v0 residual (adaptive base)"
LOCO_RATE = f"{LOCO} (6 modules, *), env steps/s"
LOCO_SIM = f"{LOCO} (6 modules), simulated s per wall-clock s"
LOCO_PHYS = f"{LOCO} (6 modules), wall time per physics step"
LOCO_RESET = "Locomotion-v0 reset (6 modules: sample, build, compile, generate, rest on the floor)"
RSS_GROWTH = "RSS growth over * Track-v0 resets"
INFERENCE10 = "inference per step (10 modules, batch 1)"
VEC_CORES = "Track-v0 residual, M2rVectorEnv, 8 envs, one thread per core"
VEC_SUBPROC = "Track-v0 residual, M2rVectorEnv, 8 envs (one thread per core) vs SB3 SubprocVecEnv, 2 processes"
ONE_ENV_LIMIT = "Track-v0 residual, one env vs its physics limit"


def _dynamics_lines(recs: Records) -> list[str]:
    fused, three, alt = recs.get(DYN, FUSED6), recs.get(DYN, THREE6), recs.get(DYN, ALL6)
    rnea, batch, batch2 = recs.get(DYN, RNEA6), recs.get(DYN, BATCH6), recs.get(DYN, BATCH6_2)
    x = bold_ratio
    return [
        f"- **M + C + G, fused** (6 modules): our `terms()` (1 call) vs Pinocchio `crba` + `computeCoriolisMatrix` + "
        f"`computeGeneralizedGravity` (3 calls, Pinocchio's cheapest way to the three terms): {x(fused)} the time "
        f"({fmt_value(fused['value'], 'us')} vs {fmt_value(fused['reference_value'], 'us')}; ratio < 1: ours "
        f"faster). Pinocchio has no single call that returns C; its fused `computeAllTerms` (M, nonlinear "
        f"effects, g, plus Jacobians and centroidal terms) + `computeCoriolisMatrix` takes {x(alt)} its 3 calls.",
        f"- **M + C + G, 3 calls vs 3 calls** (6 modules): our `mass_matrix` + `coriolis_matrix` + `gravity` vs "
        f"the same 3 Pinocchio calls: {x(three)} the time ({fmt_value(three['value'], 'us')} vs "
        f"{fmt_value(three['reference_value'], 'us')}; ratio < 1: ours faster). Each of our calls computes its "
        "own term alone, but each repeats the poses and screws that `terms()` computes once.",
        f"- **Inverse dynamics** (6 modules): `inverse_dynamics` vs `pin.rnea`, 1 call each: {x(rnea)} the time.",
        f"- **M + C + G, batched** (6 modules): `terms_batch` over 1000 states vs Pinocchio's 3 calls state by "
        f"state, per state: {x(batch)} the time in one thread, {x(batch2)} shared between two threads.",
    ]


def _env_lines(recs: Records) -> list[str]:
    rate, sim, phys = recs.get("envs", TRACK_RATE), recs.get("envs", TRACK_SIM), recs.get("envs", TRACK_PHYS)
    loco = [recs.get("envs", n) for n in (LOCO_RATE, LOCO_SIM, LOCO_PHYS)]
    d, x = rate["details"], bold_ratio
    but = "but" if (rate["ratio"] - 1) * (sim["ratio"] - 1) < 0 else "and"
    return [
        f"- **Track-v0 vs Ant-v5** (residual mode, adaptive base, 6 modules): env steps/s {x(rate)} Ant-v5's, "
        f"{but} simulated seconds per wall-clock second {x(sim)} (ratio > 1: ours faster): a Track-v0 step "
        f"simulates {steps_text(d)}, an Ant-v5 step {steps_text(d, 'reference_')}. Per physics step (wall time per "
        f"env step ÷ physics steps per env step) Track-v0 costs {x(phys)} Ant-v5's (ratio < 1: ours cheaper), "
        f"controller and env overhead included.",
        f"- **Locomotion-v0 vs Ant-v5** (the like-for-like pair: both floating with floor contacts; residual "
        f"mode, 6 modules): env steps/s {x(loco[0])} Ant-v5's, simulated seconds per wall-clock second "
        f"{x(loco[1])}, wall time per physics step {x(loco[2])} (ratio < 1: ours cheaper); a Locomotion-v0 "
        f"step simulates {steps_text(loco[0]['details'])}.",
    ]


def headline(argument: str, recs: Records) -> str:
    """``bench headline``: the dynamics and env headline statements, each naming the work compared."""
    return "\n".join(_dynamics_lines(recs) + _env_lines(recs)) + "\n"


def _physics_steps(r: dict[str, Any]) -> str:
    d = r["details"]
    return (
        f"{d['physics_steps']} × {d['physics_dt'] * 1e3:g} ms vs {d['reference_physics_steps']} × "
        f"{d['reference_physics_dt'] * 1e3:g} ms physics steps"
    )


class Target(NamedTuple):
    """A row of ``bench targets``: a record, its label, the field compared and the target (None: reported)."""

    suite: str
    name: str
    label: str | Callable[[dict[str, Any]], str] | None  # a callable: made from the record; None: its name
    field: str
    op: str
    target: float | None


TARGETS = [
    Target(DYN, FUSED6, "M + C + G: fused `terms()` (1 call) ÷ Pinocchio's 3 calls, 6 modules", "ratio", "≤", 1.0),
    Target(DYN, THREE6, "M + C + G: our 3 calls ÷ Pinocchio's 3 calls, 6 modules", "ratio", "≤", 1.0),
    Target(DYN, RNEA6, "inverse dynamics ÷ `pin.rnea`, 6 modules", "ratio", "≤", 1.0),
    Target(DYN, GEN6, "`generate()`, 6 modules", "value", "≤", 2.0),
    Target(
        DYN,
        BATCH6,
        "M + C + G batched: `terms_batch` per state (B = 1000, 1 thread) ÷ Pinocchio's 3 calls "
        "state by state, 6 modules (3× faster)",
        "ratio",
        "≤",
        1 / 3,
    ),
    Target(
        "envs",
        TRACK_RATE,
        lambda r: f"Track-v0 env steps/s ÷ Ant-v5 env steps/s, residual mode ({_physics_steps(r)})",
        "ratio",
        "≥",
        1.0,
    ),
    Target("envs", TRACK_SIM, "Track-v0 simulated s per wall-clock s ÷ Ant-v5's, residual mode", "ratio", "≥", None),
    Target("envs", TRACK_RESET, "Track-v0 reset, 6 modules (sample, build, compile, generate)", "value", "≤", 5.0),
    Target(
        "envs",
        LOCO_RATE,
        lambda r: f"Locomotion-v0 env steps/s ÷ Ant-v5 env steps/s, residual mode ({_physics_steps(r)}; both floating)",
        "ratio",
        "≥",
        1.0,
    ),
    Target("envs", LOCO_SIM, "Locomotion-v0 simulated s per wall-clock s ÷ Ant-v5's", "ratio", "≥", 1.0),
    Target(
        "envs",
        LOCO_RESET,
        "Locomotion-v0 reset, 6 modules (sample, build, compile, generate, rest on the floor)",
        "value",
        "≤",
        5.0,
    ),
    Target("memory", RSS_GROWTH, None, "value", "<", 50.0),
    Target("policies", f"Transformer ModularPolicy {INFERENCE10}", None, "value", "≤", 1.0),
    Target("policies", f"GNN ModularPolicy {INFERENCE10}", None, "value", "≤", 1.0),
    Target("vec", VEC_CORES, lambda r: f"{VEC_CORES} ({r['details']['threads']} threads) ÷ one env", "ratio", "≥", 2.0),
    Target("vec", VEC_SUBPROC, None, "ratio", "≥", 3.0),
    Target("vec", ONE_ENV_LIMIT, "Track-v0 residual, one env ÷ its physics limit", "ratio", "≥", 0.85),
]
MET = {"≤": lambda x, t: x <= t, "≥": lambda x, t: x >= t, "<": lambda x, t: x < t}


def _target_row(t: Target, recs: Records) -> str:
    r = recs.get(t.suite, t.name)
    x = r[t.field]
    shown = fmt_ratio(x) if t.field == "ratio" else fmt_value(x, r["unit"])
    label = t.label(r) if callable(t.label) else t.label or r["name"]
    if t.target is None:
        return f"| {label} | none (the like-for-like figure) | {shown} | — |"
    digits = 1 if round(t.target, 1) == t.target else 2  # 1.0, 0.85
    target = f"{t.op} {t.target:.{digits}f}" if t.field == "ratio" else f"{t.op} {fmt_value(t.target, r['unit'])}"
    return f"| {label} | {target} | {shown} | {'yes' if MET[t.op](x, t.target) else 'no'} |"


def targets(argument: str, recs: Records) -> str:
    """``bench targets``: the headline figures of :data:`TARGETS` against their targets."""
    rows = [_target_row(t, recs) for t in TARGETS]
    return "\n".join(["| figure (work compared) | target | stored run | met? |", "|---|---|---:|---|", *rows]) + "\n"
