"""Shared fixtures and independent reference math for the tests."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from m2r_gym import Assembly, sample_assembly


def se3(w, v=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The 4×4 matrix ``[S]`` of a twist — written here from the definition, not taken from the package."""
    w = np.asarray(w, float)
    m = np.zeros((4, 4))
    m[:3, :3] = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
    m[:3, 3] = v
    return m


# The module's tables (docs/assemblies.md), restated for the reference implementation.
REF_NORMAL = {2: (0, 1, 0), 3: (-1, 0, 0), 4: (0, -1, 0)}
REF_PHI = {2: np.pi / 2, 3: 0.0, 4: -np.pi / 2}


def ref_dmspt(way: int, q: float, d: float) -> np.ndarray:
    """``T_ij(q) = exp([S]q)·Trans_x(2d)·Rot_z(φ_k)·exp([(n_k,0)]pπ/2)`` with scipy's matrix exponential."""
    k, p = 2 + way // 4, way % 4
    tx = np.eye(4)
    tx[0, 3] = 2 * d
    return expm(se3((0, 1, 0)) * q) @ tx @ expm(se3((0, 0, 1)) * REF_PHI[k]) @ expm(se3(REF_NORMAL[k]) * p * np.pi / 2)


def ref_module_frames(asm: Assembly, q: np.ndarray, d: float) -> np.ndarray:
    """Module frames composed along the path from the base with :func:`ref_dmspt`."""
    q = np.where(np.isin(np.arange(asm.n_modules), list(asm.locked)), 0.0, q)
    T = {asm.base: np.eye(4)}
    for m in asm.traversal("bfs")[1:]:
        e = asm.parent_edge(m)
        if e.src == m:
            T[m] = T[e.dst] @ np.linalg.inv(ref_dmspt(e.way, q[m], d))
        else:
            T[m] = T[e.src] @ ref_dmspt(e.way, q[e.src], d)
    return np.stack([T[m] for m in range(asm.n_modules)])


def random_assemblies(count: int, seed: int, n_modules=(1, 8)) -> list[Assembly]:
    """A varied set: chains and branches, random bases, locked modules, reverse edges."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        asm = sample_assembly(
            rng, n_modules=n_modules, branching=i % 3 != 0, locked_terminal=i % 2 == 0, random_base=i % 4 != 1
        )
        extra = [m for m in range(asm.n_modules) if rng.random() < 0.15]
        out.append(Assembly(asm.n_modules, asm.edges, asm.base, sorted(set(asm.locked) | set(extra))))
    return out


@pytest.fixture(scope="session")
def assemblies() -> list[Assembly]:
    return random_assemblies(200, seed=1234)


def use_rule(tmp_path, monkeypatch, conditions: dict) -> None:
    """Make ``conditions`` the default-agent rule (``configs/default_agents.yaml``'s format) for one test."""
    import yaml

    import m2r_gym.learning.agent as agent_module

    path = tmp_path / "default_agents.yaml"
    path.write_text(yaml.safe_dump({"version": 1, "protocol": 3, "set": "validation", "conditions": conditions}))
    monkeypatch.setattr(agent_module, "DEFAULT_RULE", path)


@pytest.fixture
def candidates_ship(tmp_path, monkeypatch):
    """A default-agent rule under which every condition's candidate ships (``configs/default_agents.yaml``'s
    outcome aside): for tests of how a shipped agent is picked and evaluated, not of which one passed."""
    passed = {"agent": "candidate", "baseline": "adaptive", "gain": 0.02, "ci": [0.01, 0.03], "ships": True}
    use_rule(tmp_path, monkeypatch, {c: passed for c in ("track", "track_realism", "track_events")})
