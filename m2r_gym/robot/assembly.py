"""Assemblies of M2rBot modules: a tree of dyads, its spatial connection matrix and traversals (docs/assemblies.md)."""

from __future__ import annotations

import hashlib
import json
from collections import deque
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import yaml

from m2r_gym.robot import schema
from m2r_gym.robot.lie import inv_T
from m2r_gym.robot.ways import N_WAYS, decode, dmspt

DEFAULT_MAX_MODULES = 32


class AssemblyError(ValueError):
    """An assembly breaks a validity rule; the message names the modules and the rule."""


class Edge(NamedTuple):
    """A dyad: the active ``C1`` of module ``src`` mates passive face ``C_k`` of ``dst`` (``way`` encodes k, p)."""

    src: int
    dst: int
    way: int

    @property
    def face(self) -> int:
        """``k``: the passive face of ``dst`` that is mated."""
        return decode(self.way).face

    @property
    def port(self) -> int:
        """``p``: the port of the connection."""
        return decode(self.way).port


class Assembly:
    """An immutable, validated tree of modules with a base and optional locked (rigid) joints.

    ``edges`` are ``(i, j, way)`` triples: ``C1`` of ``i`` mates face ``C_k`` of ``j`` at port ``p``,
    ``way = 4·(k-2) + p``. Every rule of docs/assemblies.md is checked at construction and raises
    :class:`AssemblyError` naming the modules and the rule.
    """

    __slots__ = ("_children", "_parent", "base", "edges", "locked", "n_modules")

    def __init__(
        self,
        n_modules: int,
        edges: Iterable[Sequence[int]] = (),
        base: int = 0,
        locked: Iterable[int] = (),
        max_modules: int = DEFAULT_MAX_MODULES,
    ) -> None:
        n_modules = _int(n_modules, "n_modules")
        if n_modules < 1:
            raise AssemblyError(f"n_modules: an assembly needs at least 1 module, got {n_modules}")
        if n_modules > max_modules:
            raise AssemblyError(f"n_modules: {n_modules} modules is more than the maximum of {max_modules}")
        edge_list = []
        for e in edges:
            if isinstance(e, (str, bytes)) or len(e) != 3:
                raise AssemblyError(f"edge {e!r}: expected a triple (i, j, way)")
            edge_list.append(Edge(*(_int(v, f"edge {tuple(e)!r}") for v in e)))
        self.n_modules = n_modules
        self.edges: tuple[Edge, ...] = tuple(edge_list)
        self.base = _int(base, "base")
        self.locked: frozenset[int] = frozenset(_int(m, "locked") for m in locked)
        self._validate_indices()
        self._parent, self._children = self._build_tree()
        self._validate_lattice()

    # ------------------------------------------------------------------ validity (docs/assemblies.md)
    def _validate_indices(self) -> None:
        n = self.n_modules
        if not 0 <= self.base < n:
            raise AssemblyError(f"base {self.base} is out of range 0..{n - 1}")
        for m in sorted(self.locked):
            if not 0 <= m < n:
                raise AssemblyError(f"locked module {m} is out of range 0..{n - 1}")
        c1_user: dict[int, Edge] = {}
        face_user: dict[tuple[int, int], Edge] = {}
        for e in self.edges:
            for m in (e.src, e.dst):
                if not 0 <= m < n:
                    raise AssemblyError(f"edge {tuple(e)}: module {m} is out of range 0..{n - 1}")
            if not 0 <= e.way < N_WAYS:
                raise AssemblyError(f"edge {tuple(e)}: way {e.way} is outside 0..{N_WAYS - 1}")
            if e.src == e.dst:
                raise AssemblyError(f"edge {tuple(e)}: module {e.src} cannot connect to itself")
            if e.src in c1_user:
                other = c1_user[e.src]
                raise AssemblyError(
                    f"module {e.src} uses its C1 twice (to modules {other.dst} and {e.dst}); C1 mates at most once"
                )
            c1_user[e.src] = e
            key = (e.dst, e.face)
            if key in face_user:
                other = face_user[key]
                raise AssemblyError(
                    f"face C{e.face} of module {e.dst} is used twice (by modules {other.src} and {e.src}); "
                    "a passive face mates at most once"
                )
            face_user[key] = e

    def _build_tree(self) -> tuple[tuple[Edge | None, ...], tuple[tuple[int, ...], ...]]:
        """Root the tree at the base; detect cycles and disconnected modules."""
        root = list(range(self.n_modules))

        def find(m: int) -> int:
            while root[m] != m:
                root[m] = root[root[m]]
                m = root[m]
            return m

        for e in self.edges:
            a, b = find(e.src), find(e.dst)
            if a == b:
                raise AssemblyError(f"edge {tuple(e)} closes a cycle through modules {e.src} and {e.dst}")
            root[a] = b
        adjacency: list[list[tuple[int, Edge]]] = [[] for _ in range(self.n_modules)]
        for e in self.edges:
            adjacency[e.src].append((e.dst, e))
            adjacency[e.dst].append((e.src, e))
        parent: list[Edge | None] = [None] * self.n_modules
        children: list[list[int]] = [[] for _ in range(self.n_modules)]
        seen = {self.base}
        queue = deque([self.base])
        while queue:
            m = queue.popleft()
            # children ordered by the parent's connector, so traversals do not depend on labels
            for nb, e in sorted(adjacency[m], key=lambda t: _connector_of(m, t[1])):
                if nb not in seen:
                    seen.add(nb)
                    parent[nb] = e
                    children[m].append(nb)
                    queue.append(nb)
        missing = sorted(set(range(self.n_modules)) - seen)
        if missing:
            raise AssemblyError(f"modules {missing} are not connected to the base module {self.base}")
        return tuple(parent), tuple(tuple(c) for c in children)

    def _validate_lattice(self) -> None:
        cells = self.lattice_cells()
        occupied: dict[tuple[int, ...], int] = {}
        for m in self.traversal():
            cell = tuple(int(c) for c in cells[m])
            if cell in occupied:
                raise AssemblyError(f"modules {occupied[cell]} and {m} occupy the same lattice cell {cell} at q = 0")
            occupied[cell] = m

    # ------------------------------------------------------------------ structure
    def parent(self, m: int) -> int | None:
        """The module that precedes ``m`` on the path from the base (``None`` for the base)."""
        e = self._parent[m]
        return None if e is None else (e.dst if e.src == m else e.src)

    def parent_edge(self, m: int) -> Edge | None:
        """The edge joining ``m`` to its parent (``None`` for the base)."""
        return self._parent[m]

    def children(self, m: int) -> tuple[int, ...]:
        """Modules attached to ``m`` away from the base, ordered by ``m``'s connector."""
        return self._children[m]

    @property
    def leaves(self) -> tuple[int, ...]:
        """Modules without children, in BFS order (the base only when it is alone)."""
        return tuple(m for m in self.traversal() if not self._children[m] and (m != self.base or self.n_modules == 1))

    @property
    def actuated(self) -> tuple[int, ...]:
        """Modules whose joint is free to turn (not locked), in index order."""
        return tuple(m for m in range(self.n_modules) if m not in self.locked)

    def traversal(self, order: str = "bfs") -> tuple[int, ...]:
        """Modules in breadth-first (``"bfs"``) or depth-first (``"dfs"``, pre-order) order from the base."""
        if order == "bfs":
            out, queue = [], deque([self.base])
            while queue:
                m = queue.popleft()
                out.append(m)
                queue.extend(self._children[m])
            return tuple(out)
        if order == "dfs":
            out, stack = [], [self.base]
            while stack:
                m = stack.pop()
                out.append(m)
                stack.extend(reversed(self._children[m]))
            return tuple(out)
        raise ValueError(f"order: expected 'bfs' or 'dfs', got {order!r}")

    def paths(self) -> dict[int, tuple[int, ...]]:
        """The path of modules from the base to every leaf (a tree has exactly one)."""
        out = {}
        for leaf in self.leaves:
            path, m = [leaf], leaf
            while (p := self.parent(m)) is not None:
                path.append(p)
                m = p
            out[leaf] = tuple(reversed(path))
        return out

    def depth(self) -> np.ndarray:
        """Number of edges from the base to each module."""
        depth = np.zeros(self.n_modules, dtype=int)
        for m in self.traversal()[1:]:
            depth[m] = depth[self.parent(m)] + 1
        return depth

    # ------------------------------------------------------------------ SCM and kinematics
    def scm(self, q: Sequence[float] | None = None) -> np.ndarray:
        """Spatial connection matrix, shape ``(n+1, n+1)`` (docs/assemblies.md).

        ``S[i, j] = k`` when C1 of ``i`` mates ``C_k`` of ``j``; ``S[i, n]`` is that connection's port;
        ``S[n, j] = q_j``; ``S[n, n]`` is the base index.
        """
        n = self.n_modules
        S = np.zeros((n + 1, n + 1))
        for e in self.edges:
            S[e.src, e.dst] = e.face
            S[e.src, n] = e.port
        S[n, :n] = self._module_q(q)
        S[n, n] = self.base
        return S

    def module_frames(self, q: Sequence[float] | None = None, d: float = 0.05) -> np.ndarray:
        """Module frames ``{m_i}`` in the base frame, ``(n, 4, 4)``: DMSPT products along the traversal.

        ``q`` has one angle per module (locked modules' entries are ignored); ``T_ij(q_i)`` is used
        forward along an edge and ``T_ij(q_i)⁻¹`` when the traversal runs against it.
        """
        q = self._module_q(q)
        T = np.empty((self.n_modules, 4, 4))
        T[self.base] = np.eye(4)
        for m in self.traversal()[1:]:
            e = self._parent[m]
            if e.src == m:  # m's C1 mates its parent: {m_parent} = {m} · T_m,parent
                T[m] = T[e.dst] @ inv_T(dmspt(e.way, q[m], d))
            else:
                T[m] = T[e.src] @ dmspt(e.way, q[e.src], d)
        return T

    def lattice_cells(self) -> np.ndarray:
        """Integer lattice cell of each module origin at ``q = 0`` (spacing ``2d``)."""
        return np.rint(self.module_frames(None, d=0.5)[:, :3, 3]).astype(int)

    def _module_q(self, q: Sequence[float] | None) -> np.ndarray:
        if q is None:
            return np.zeros(self.n_modules)
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.n_modules,):
            raise ValueError(f"q: expected shape ({self.n_modules},), one angle per module, got {arr.shape}")
        arr = arr.copy()
        arr[list(self.locked)] = 0.0
        return arr

    # ------------------------------------------------------------------ identity
    def canonical_string(self) -> str:
        """A string equal for assemblies that differ only by module numbering (rooted at the base).

        Each child is written with the connector of the parent it hangs from, the connector of its own
        that is used and the port; children are ordered by the parent's connector, which is unique.
        """

        def node(m: int) -> str:
            parts = []
            for c in self._children[m]:
                e = self._parent[c]
                label = f"1>{e.face}.{e.port}" if e.src == m else f"{e.face}<1.{e.port}"
                parts.append(label + node(c))
            return ("L" if m in self.locked else "J") + "(" + ",".join(parts) + ")"

        return node(self.base)

    def canonical_hash(self) -> str:
        """SHA-256 (first 16 hex digits) of :meth:`canonical_string`; stable across runs and machines."""
        return hashlib.sha256(self.canonical_string().encode()).hexdigest()[:16]

    def relabel(self, perm: Sequence[int]) -> Assembly:
        """The same assembly with module ``m`` renamed ``perm[m]``."""
        if sorted(perm) != list(range(self.n_modules)):
            raise ValueError(f"perm: expected a permutation of 0..{self.n_modules - 1}")
        return Assembly(
            self.n_modules,
            [(perm[e.src], perm[e.dst], e.way) for e in self.edges],
            base=perm[self.base],
            locked=[perm[m] for m in self.locked],
        )

    def _key(self) -> tuple:
        return (self.n_modules, tuple(sorted(self.edges)), self.base, tuple(sorted(self.locked)))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Assembly) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:
        edges = [tuple(e) for e in self.edges]
        return f"Assembly(n_modules={self.n_modules}, edges={edges}, base={self.base}, locked={sorted(self.locked)})"

    def __reduce__(self):  # pickle by value; the derived tree is rebuilt
        return (_from_key, self._key())

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """``{"n_modules", "base", "edges": [[i, j, way], ...], "locked": [...]}``."""
        return {
            "n_modules": self.n_modules,
            "base": self.base,
            "edges": [list(e) for e in self.edges],
            "locked": sorted(self.locked),
        }

    @classmethod
    def from_dict(cls, doc: Any) -> Assembly:
        """Build from a mapping; unknown keys and wrong types raise :class:`AssemblyError` naming the field."""
        doc = schema.check_keys(doc, {"n_modules"}, {"base", "edges", "locked"}, "assembly", AssemblyError)
        err = AssemblyError

        def edge(v: Any, f: str) -> tuple[int, ...]:
            items = schema.as_list(v, f, err, lambda x, g: schema.as_int(x, g, err))
            if len(items) != 3:
                raise err(f"{f}: expected [i, j, way], got {len(items)} numbers")
            return tuple(items)

        return cls(
            n_modules=schema.as_int(doc["n_modules"], "n_modules", err),
            edges=schema.as_list(doc.get("edges", []), "edges", err, edge),
            base=schema.as_int(doc.get("base", 0), "base", err),
            locked=schema.as_list(doc.get("locked", []), "locked", err, lambda x, g: schema.as_int(x, g, err)),
        )

    def to_json(self, indent: int | None = None) -> str:
        """JSON text (docs/assemblies.md); with ``indent``, one key per line and each edge on one line."""
        if indent is None:
            return json.dumps(self.to_dict())
        pad = " " * indent
        return "{\n" + ",\n".join(f"{pad}{json.dumps(k)}: {json.dumps(v)}" for k, v in self.to_dict().items()) + "\n}"

    @classmethod
    def from_json(cls, text: str) -> Assembly:
        """Parse JSON text; malformed text raises :class:`AssemblyError`."""
        return cls.from_dict(schema.load_document(text, "json", AssemblyError))

    def to_yaml(self) -> str:
        """YAML text with the same keys as :meth:`to_json`."""
        return yaml.safe_dump(self.to_dict(), default_flow_style=None, sort_keys=False)

    @classmethod
    def from_yaml(cls, text: str) -> Assembly:
        """Parse YAML text (``yaml.safe_load``); malformed text raises :class:`AssemblyError`."""
        return cls.from_dict(schema.load_document(text, "yaml", AssemblyError))

    def save(self, path: str | Path) -> None:
        """Write JSON or YAML, chosen by the suffix."""
        Path(path).write_text(self.to_json(indent=2) if schema.fmt_of(path) == "json" else self.to_yaml())

    @classmethod
    def load(cls, path: str | Path) -> Assembly:
        """Read a ``.json`` or ``.yaml`` file."""
        return cls.from_dict(schema.load_file(path, AssemblyError))

    # ------------------------------------------------------------------ the paper's assemblies
    @classmethod
    def paper_config(cls, name: str) -> Assembly:
        """The paper's configurations (docs/paper.md): ``"a"``, ``"b"``, ``"c"`` and ``"double_branch"``."""
        if name not in PAPER_CONFIGS:
            raise ValueError(f"name: expected one of {sorted(PAPER_CONFIGS)}, got {name!r}")
        return cls(**PAPER_CONFIGS[name])


def _connector_of(m: int, e: Edge) -> int:
    """Which connector of module ``m`` the edge ``e`` uses."""
    return 1 if e.src == m else e.face


def _int(value: Any, field: str) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise AssemblyError(f"{field}: expected an integer, got {type(value).__name__} {value!r}")
    return int(value)


def _from_key(n_modules: int, edges: tuple, base: int, locked: tuple) -> Assembly:
    return Assembly(n_modules, edges, base, locked)


# way = 4·(k-2) + p:  C1→C2 p → p,  C1→C3 p → 4 + p,  C1→C4 p → 8 + p
PAPER_CONFIGS: dict[str, dict[str, Any]] = {
    # 3 modules, both mates C1→C3 port 0, terminal module locked: 2 DOF
    "a": {"n_modules": 3, "edges": [(0, 1, 4), (1, 2, 4)], "base": 0, "locked": [2]},
    # 3 modules, C1→C3 port 0 then C1→C3 port 1, terminal locked: 2 DOF
    "b": {"n_modules": 3, "edges": [(0, 1, 4), (1, 2, 5)], "base": 0, "locked": [2]},
    # 4 modules, C1→C3 p0, C1→C4 p2, C1→C2 p1, terminal locked: 3 DOF
    "c": {"n_modules": 4, "edges": [(0, 1, 4), (1, 2, 10), (2, 3, 1)], "base": 0, "locked": [3]},
    # 6 modules: base 0 drives module 1, which carries two 2-module branches on its faces C2 and C4
    "double_branch": {
        "n_modules": 6,
        "edges": [(0, 1, 4), (2, 1, 0), (3, 2, 4), (4, 1, 8), (5, 4, 4)],
        "base": 0,
        "locked": [],
    },
}
