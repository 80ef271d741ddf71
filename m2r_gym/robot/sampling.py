"""Random and exhaustive assemblies over the 12 connection ways."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from m2r_gym.robot.assembly import DEFAULT_MAX_MODULES, Assembly, AssemblyError
from m2r_gym.robot.lie import inv_T
from m2r_gym.robot.ways import N_WAYS, decode, encode, mate_transform

# Constant mates on the integer lattice (d = 1/2, so neighbouring origins are 1 apart); exact after rounding.
_MATE = np.rint([mate_transform(w, 0.5) for w in range(N_WAYS)]).astype(np.int64)
_MATE_INV = np.rint([inv_T(mate_transform(w, 0.5)) for w in range(N_WAYS)]).astype(np.int64)


def _n_range(n_modules: int | tuple[int, int]) -> tuple[int, int]:
    lo, hi = (n_modules, n_modules) if isinstance(n_modules, (int, np.integer)) else tuple(n_modules)
    if not (1 <= lo <= hi):
        raise ValueError(f"n_modules: expected 1 <= lo <= hi, got ({lo}, {hi})")
    if hi > DEFAULT_MAX_MODULES:
        raise ValueError(f"n_modules: {hi} is more than the maximum of {DEFAULT_MAX_MODULES} modules")
    return int(lo), int(hi)


def sample_assembly(
    rng: np.random.Generator,
    n_modules: int | tuple[int, int] = (2, 6),
    branching: bool = True,
    locked_terminal: bool = False,
    random_base: bool = False,
    max_tries: int = 1000,
) -> Assembly:
    """Draw a random valid assembly, growing it one module at a time.

    Each new module's way is drawn uniformly from the 12, then its host and direction (its own C1 into a
    free face of the host, or the host's free C1 into its face) uniformly among those that do not
    overlap the lattice; a way with no such place is drawn again. Modules are numbered in growth order.

    Args:
        rng: the random generator (all randomness comes from it).
        n_modules: a count, or an inclusive range ``(lo, hi)`` drawn uniformly.
        branching: allow modules with three or more neighbours; ``False`` draws chains.
        locked_terminal: lock the joint of one random leaf module (a payload, the paper's terminal module).
        random_base: pick the base uniformly among the modules instead of module 0.
        max_tries: redraws allowed before giving up (only crowded chains ever need many).
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng: expected numpy.random.Generator, got {type(rng).__name__}")
    lo, hi = _n_range(n_modules)
    n = int(rng.integers(lo, hi + 1))
    frames = [np.eye(4, dtype=np.int64)]
    occupied = {(0, 0, 0)}
    c1_free = [True]
    faces_free = [{2, 3, 4}]
    degree = [0]
    edges: list[tuple[int, int, int]] = []
    tries = 0
    while len(frames) < n:
        way = int(rng.integers(N_WAYS))
        face = decode(way).face
        new = len(frames)
        options = []
        for host in range(new):
            if not branching and degree[host] >= (2 if host else 1) and new > 1:
                continue
            if c1_free[host]:  # host's C1 → new module's face
                options.append((host, "out", frames[host] @ _MATE[way]))
            if face in faces_free[host]:  # new module's C1 → host's face
                options.append((host, "in", frames[host] @ _MATE_INV[way]))
        options = [o for o in options if tuple(o[2][:3, 3]) not in occupied]
        if not options:
            tries += 1
            if tries > max_tries:
                raise AssemblyError(f"sample_assembly: no room for module {new} after {max_tries} tries")
            continue
        host, direction, frame = options[int(rng.integers(len(options)))]
        frames.append(frame)
        occupied.add(tuple(frame[:3, 3]))
        degree[host] += 1
        degree.append(1)
        if direction == "out":
            c1_free[host] = False
            edges.append((host, new, way))
            c1_free.append(True)
            faces_free.append({2, 3, 4} - {face})
        else:
            faces_free[host].discard(face)
            edges.append((new, host, way))
            c1_free.append(False)
            faces_free.append({2, 3, 4})
    base = int(rng.integers(n)) if random_base else 0
    locked: list[int] = []
    if locked_terminal and n > 1:
        leaves = [m for m in range(n) if degree[m] == 1 and m != base]
        locked = [int(leaves[int(rng.integers(len(leaves)))])]
    return Assembly(n, edges, base=base, locked=locked)


def _structures(n: int) -> Iterator[list[tuple[int, int, int]]]:
    """Every valid rooted assembly of ``n`` modules exactly once, as edge lists (base 0, nothing locked).

    A canonical assembly is a rooted tree whose children are keyed by the parent's connector, so filling
    each module's free connectors in breadth-first order produces each one once: no deduplication needed.
    """
    frames = [np.eye(4, dtype=np.int64)]
    used = [0]  # the connector each module uses towards its parent (0 for the base)
    occupied = {(0, 0, 0)}
    edges: list[tuple[int, int, int]] = []

    def options(u: int, connector: int) -> list[tuple[tuple[int, int, int], np.ndarray, int]]:
        """(edge with the child as -1, child frame, child's own connector) for one connector of ``u``."""
        if connector == 1:
            return [((u, -1, w), frames[u] @ _MATE[w], decode(w).face) for w in range(N_WAYS)]
        return [((-1, u, encode(connector, p)), frames[u] @ _MATE_INV[encode(connector, p)], 1) for p in range(4)]

    def fill(u: int, slots: list[int], remaining: int) -> Iterator[None]:
        """Choose what hangs from each of ``u``'s free connectors, then move on to module ``u + 1``."""
        if not slots:
            yield from visit(u + 1, remaining)
            return
        yield from fill(u, slots[1:], remaining)  # this connector stays free
        if remaining == 0:
            return
        for edge, frame, child_connector in options(u, slots[0]):
            cell = tuple(frame[:3, 3])
            if cell in occupied:
                continue
            c = len(frames)
            frames.append(frame)
            used.append(child_connector)
            occupied.add(cell)
            edges.append(tuple(c if x == -1 else x for x in edge))
            yield from fill(u, slots[1:], remaining - 1)
            edges.pop()
            occupied.discard(cell)
            used.pop()
            frames.pop()

    def visit(u: int, remaining: int) -> Iterator[None]:
        if u == len(frames):
            if remaining == 0:
                yield None
            return
        yield from fill(u, [k for k in (1, 2, 3, 4) if k != used[u]], remaining)

    for _ in visit(0, n - 1):
        yield list(edges)


def enumerate_assemblies(n: int) -> Iterator[Assembly]:
    """The distinct valid assemblies of ``n`` modules (base 0, no locked joints), one per canonical hash.

    Lazy: the count grows roughly 40-fold per module (see ``docs/assemblies.md``).
    """
    _n_range(n)
    for edges in _structures(n):
        yield Assembly(n, edges, base=0)


def count_assemblies(n: int) -> int:
    """``len(list(enumerate_assemblies(n)))`` without building the assemblies."""
    _n_range(n)
    return sum(1 for _ in _structures(n))
