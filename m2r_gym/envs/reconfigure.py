"""Reconfiguration events: what one event does to the loaded assembly, drawn from the step's own random numbers.

An event attaches a module to a free connector (a locked ``"payload"`` module, or an ``"actuated"`` one: a
joint appears) or detaches the newest module attached (a leaf, so no other module changes its index).
:func:`reconfigure` draws one and builds its :class:`~m2r_gym.envs.sim.Sim` (a new one, or ``None``: nothing
changed); the env loads it and makes its per-joint state follow by module (:func:`joint_map`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from m2r_gym.envs.config import EnvConfig
from m2r_gym.envs.sim import Sim
from m2r_gym.robot.assembly import Assembly, AssemblyError, Edge
from m2r_gym.robot.ways import N_WAYS

ATTACH_TRIES = 20  #: connectors tried per attaching event before it does nothing


def event_rng(event_seed: int, step: int) -> np.random.Generator:
    """The random numbers of step ``step``'s event, from the episode's event seed and the step alone: every
    policy run on an episode seed meets the same event schedule (times, attach or detach, host and way),
    whatever it did before."""
    return np.random.default_rng([event_seed, step])


def reconfigure(
    sim: Sim,
    attached: Sequence[int],
    config: EnvConfig,
    slots: tuple[int, int],
    rng: np.random.Generator,
    build: Callable[[Assembly], Sim],
) -> tuple[Sim, list[int], str] | None:
    """One event of ``config.reconfigure_kinds`` on the loaded ``sim``, whose modules ``attached`` events
    attached (oldest first): the new Sim (``build`` of its assembly), the modules attached after it and what
    happened; ``None`` when nothing did (the assembly fills its ``slots``, ``(joint slots, module slots)``, or
    no connector took a module without it appearing inside another one or the floor)."""
    asm, attached = sim.assembly, list(attached)
    kinds = config.reconfigure_kinds
    kind = kinds[int(rng.integers(len(kinds)))] if len(kinds) > 1 else kinds[0]
    if attached and (len(attached) >= config.max_attached or rng.random() < 0.5):
        m = attached.pop()
        return build(detached(asm, m)), attached, f"detached module {m}"
    actuated = kind == "actuated"
    max_dof, max_modules = slots
    if asm.n_modules >= max_modules or (actuated and sim.n_dof >= max_dof):
        return None
    for _ in range(ATTACH_TRIES):
        new = attachment(asm, rng, locked=not actuated)
        if new is None:
            continue
        rebuilt = build(new)
        if rebuilt.data.ncon > sim.data.ncon:  # the new module would appear inside another one (or the floor)
            continue  # the loaded Sim stays as it was
        m = new.n_modules - 1
        return rebuilt, [*attached, m], f"attached {'actuated ' if actuated else ''}module {m}"
    return None


def detached(asm: Assembly, module: int) -> Assembly:
    """``asm`` without ``module``, a leaf that is its last module (the others keep their indices)."""
    edges = [e for e in asm.edges if module not in (e.src, e.dst)]
    return Assembly(asm.n_modules - 1, edges, asm.base, [x for x in asm.locked if x != module])


def attachment(asm: Assembly, rng: np.random.Generator, locked: bool) -> Assembly | None:
    """``asm`` with a new module (``locked``: a payload) on a random module's random connector and way, or
    ``None`` if that connector is taken or the new module would overlap the lattice."""
    host = int(rng.integers(asm.n_modules))
    way = int(rng.integers(N_WAYS))
    new = asm.n_modules
    c1_used = {e.src for e in asm.edges}
    faces_used = {(e.dst, e.face) for e in asm.edges}
    if rng.random() < 0.5 and host not in c1_used:
        edge = Edge(host, new, way)
    elif (host, Edge(0, 0, way).face) not in faces_used:
        edge = Edge(new, host, way)
    else:
        return None
    try:
        return Assembly(new + 1, [*asm.edges, edge], asm.base, [*asm.locked, new] if locked else asm.locked)
    except AssemblyError:  # a lattice overlap
        return None


def joint_map(before: Sequence[int], after: Sequence[int]) -> list[int | None]:
    """Each joint's index before the event (``None``: a joint that appeared), the joints given by their modules
    (``dof_modules``) before and after it."""
    before = list(before)
    return [before.index(m) if m in before else None for m in after]
