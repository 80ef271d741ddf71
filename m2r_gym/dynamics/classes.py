"""The train/test split of assemblies, by dynamics class.

Two assemblies with different canonical hashes can have the same equations of motion: the 24
two-module structures have only 6 distinct ``M(q), G(q)``. A split by canonical hash would then test an
agent on a robot it trained on. Here an assembly's split is decided by its **dynamics class**: the
fixed-base equations ``M(q), C(q, q̇), G(q)`` of the nominal modules, up to the order and the signs of
the joints (``C`` follows from ``M``, so ``M`` and ``G`` decide it).

The class is identified by a numerical signature that is exactly invariant under a signed permutation
``q ↦ P S q`` of the joints: the grid of joint vectors with at most two non-zero entries ``±a`` is
mapped onto itself by every such map, and at each grid point the features (eigenvalues and sorted
diagonal of ``M``, sorted ``|G_i|`` and ``q_i G_i``, ``qᵀ M q``, ``Gᵀ M⁻¹ G``) do not change under
``q ↦ PS q``, ``M ↦ PS M SPᵀ``, ``G ↦ PS G`` (``q_i G_i`` ties the sign of ``G`` to the joint's). The sorted
multiset of per-point features, rounded, is hashed. ``tests/test_split.py`` checks it against MuJoCo
for every assembly of up to 3 modules: assemblies get the same signature exactly when MuJoCo's ``M`` and
gravity forces agree under some signed permutation (docs/assemblies.md, "Dynamics classes").
"""

from __future__ import annotations

import hashlib
import itertools

import numpy as np

from m2r_gym.dynamics import generate
from m2r_gym.robot.assembly import Assembly

GRID_ANGLE = 0.7  # [rad]: the non-zero entries of the grid points (inside the ±π/2 joint range)
DECIMALS = 8  # rounding of the features before hashing (SI units: kg·m², N·m)
TEST_FRACTION = 0.2
SPLITS = ("train", "test")
_CACHE: dict[str, str] = {}  # canonical hash → signature (envs draw the same small assemblies again and again)
_CACHE_SIZE = 1 << 16


def invariant_grid(n: int, a: float = GRID_ANGLE) -> np.ndarray:
    """The joint vectors with at most two non-zero entries, each ``±a``: ``(1 + 2n + 4·C(n, 2), n)``.

    Every signed permutation of the coordinates maps this set onto itself.
    """
    points = [np.zeros(n)]
    for k in (1, 2):
        for idx in itertools.combinations(range(n), k):
            for signs in itertools.product((-a, a), repeat=k):
                q = np.zeros(n)
                q[list(idx)] = signs
                points.append(q)
    return np.array(points, dtype=float).reshape(len(points), n)


def _signature(asm: Assembly) -> str:
    dyn = generate(asm)
    data = dyn.create_data()
    grid = invariant_grid(dyn.nv)
    k, n = grid.shape
    M, G = np.empty((k, n, n)), np.empty((k, n))
    for i, q in enumerate(grid):
        M[i], G[i] = dyn.mass_matrix(q, data), dyn.gravity(q, data)
    eig = np.linalg.eigvalsh(M) if n else np.zeros((k, 0))
    m_inv_g = np.linalg.solve(M, G[..., None])[..., 0] if n else np.zeros((k, 0))
    qMq = [q @ Mq @ q for q, Mq in zip(grid, M, strict=True)]
    gMg = [g @ x for g, x in zip(G, m_inv_g, strict=True)]
    feats = np.concatenate([eig, np.sort(np.diagonal(M, axis1=1, axis2=2), axis=1), np.sort(np.abs(G), axis=1),
                            np.sort(grid * G, axis=1), np.c_[qMq, gMg]], axis=1)  # fmt: skip
    rows = sorted(tuple(r) for r in np.round(feats, DECIMALS) + 0.0)  # + 0.0: no negative zeros
    return hashlib.sha256(repr((dyn.nv, rows)).encode()).hexdigest()[:16]


def dynamics_signature(asm: Assembly, cached: bool = True) -> str:
    """The assembly's dynamics class: 16 hex digits, equal for assemblies with the same equations of motion
    up to joint order and sign (fixed base, nominal module parameters).

    ``cached``: reuse the signature of an earlier assembly with the same canonical hash (a relabelled copy).
    """
    if not isinstance(asm, Assembly):
        raise TypeError(f"asm: expected an Assembly, got {type(asm).__name__}")
    if not cached:
        return _signature(asm)
    key = asm.canonical_hash()  # relabelled copies share it, and their equations
    if key not in _CACHE:
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.clear()
        _CACHE[key] = _signature(asm)
    return _CACHE[key]


def split_of(asm: Assembly, test_fraction: float = TEST_FRACTION) -> str:
    """``"train"`` or ``"test"``, decided by the dynamics class, so dynamically identical assemblies
    (relabelled copies among them) always fall on the same side."""
    if not 0.0 <= test_fraction <= 1.0:
        raise ValueError(f"test_fraction: expected a value in [0, 1], got {test_fraction}")
    return "test" if int(dynamics_signature(asm), 16) / 16**16 < test_fraction else "train"


def class_counts(n: int, locked_leaf: bool = False) -> dict[str, int]:
    """Every assembly of ``n`` modules (base 0; with ``locked_leaf``, each variant with one non-base leaf
    locked): how many there are, how many dynamics classes they form, and how many classes are test."""
    from m2r_gym.robot.sampling import enumerate_assemblies

    classes: dict[str, str] = {}
    count = 0
    for asm in enumerate_assemblies(n):
        variants = [Assembly(n, asm.edges, asm.base, [leaf]) for leaf in asm.leaves if leaf != asm.base]
        for a in variants if locked_leaf else [asm]:
            count += 1
            classes.setdefault(dynamics_signature(a), split_of(a))
    tests = sum(s == "test" for s in classes.values())
    return {"assemblies": count, "classes": len(classes), "test_classes": tests}
