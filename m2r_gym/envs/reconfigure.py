"""Reconfiguration events: what one event does to the loaded assembly, drawn from the step's own random numbers.

An event attaches a module to a free connector (a locked ``"payload"`` module, or an ``"actuated"`` one: a
joint appears) or detaches the newest module attached (a leaf, so no other module changes its index). An
attachment is physical: the new module is placed only where it stays clear of the robot, the floor and a
table (the env's check), and the event is skipped when no free connector gives that.
:func:`reconfigure` draws one and builds its :class:`~m2r_gym.envs.sim.Sim`; the env loads it and makes its
per-joint state follow by module (:func:`joint_map`).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator, Sequence
from typing import NamedTuple

import numpy as np

from m2r_gym.envs.config import EnvConfig
from m2r_gym.envs.sim import Sim
from m2r_gym.robot.assembly import Assembly, AssemblyError, Edge
from m2r_gym.robot.ways import N_WAYS

ATTACH_TRIES = 20  #: candidate connectors built per attaching event before it is skipped


class Event(NamedTuple):
    """What one event did: the new Sim, the modules that events attached after it (oldest first) and what
    happened; ``sim=None``: an attachment skipped, no candidate connector keeping the new module clear."""

    sim: Sim | None
    attached: list[int]
    what: str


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
    clear: Callable[[Sim, int], bool],
) -> Event | None:
    """One event of ``config.reconfigure_kinds`` on the loaded ``sim``, whose modules ``attached`` events
    attached (oldest first); ``None`` when the assembly fills its ``slots`` (``(joint slots, module slots)``).

    A detachment removes the newest attached module (a leaf: removing it cannot bring two blocks into contact).
    An attachment tries the free connectors in a random order (:func:`attachments`), building up to
    ``ATTACH_TRIES`` of them (``build``), and takes the first whose new module stays ``clear(new_sim, module)``;
    when none does it is skipped (``Event(None, ...)``) and the loaded Sim stays as it was."""
    asm, attached = sim.assembly, list(attached)
    kinds = config.reconfigure_kinds
    kind = kinds[int(rng.integers(len(kinds)))] if len(kinds) > 1 else kinds[0]
    if attached and (len(attached) >= config.max_attached or rng.random() < 0.5):
        m = attached.pop()
        return Event(build(detached(asm, m)), attached, f"detached module {m}")
    actuated = kind == "actuated"
    max_dof, max_modules = slots
    if asm.n_modules >= max_modules or (actuated and sim.n_dof >= max_dof):
        return None
    m = asm.n_modules
    for new in itertools.islice(attachments(asm, rng, locked=not actuated), ATTACH_TRIES):
        rebuilt = build(new)
        if clear(rebuilt, m):
            return Event(rebuilt, [*attached, m], f"attached {'actuated ' if actuated else ''}module {m}")
    return Event(None, attached, "skipped: no free connector keeps the new module clear")


def detached(asm: Assembly, module: int) -> Assembly:
    """``asm`` without ``module``, a leaf that is its last module (the others keep their indices)."""
    edges = [e for e in asm.edges if module not in (e.src, e.dst)]
    return Assembly(asm.n_modules - 1, edges, asm.base, [x for x in asm.locked if x != module])


def attachments(asm: Assembly, rng: np.random.Generator, locked: bool) -> Iterator[Assembly]:
    """``asm`` with a new module (``locked``: a payload) on each free connector and way, in a random order: the
    new module's ``C1`` on a free face of a module, or a module's free ``C1`` on a face of the new one; those
    that would overlap the lattice are left out."""
    new = asm.n_modules
    c1_used = {e.src for e in asm.edges}
    faces_used = {(e.dst, e.face) for e in asm.edges}
    edges = [Edge(new, host, way) for host in range(new) for way in range(N_WAYS)
             if (host, Edge(0, 0, way).face) not in faces_used]  # fmt: skip
    edges += [Edge(host, new, way) for host in range(new) if host not in c1_used for way in range(N_WAYS)]
    for k in rng.permutation(len(edges)):
        try:
            yield Assembly(new + 1, [*asm.edges, edges[k]], asm.base, [*asm.locked, new] if locked else asm.locked)
        except AssemblyError:  # a lattice overlap
            continue


def joint_map(before: Sequence[int], after: Sequence[int]) -> list[int | None]:
    """Each joint's index before the event (``None``: a joint that appeared), the joints given by their modules
    (``dof_modules``) before and after it."""
    before = list(before)
    return [before.index(m) if m in before else None for m in after]
