"""The dynamics-aware train/test split, checked against MuJoCo's equations of motion."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
import pytest

from m2r_gym import Assembly, build_model, enumerate_assemblies, sample_assembly
from m2r_gym.dynamics.classes import dynamics_signature, invariant_grid, split_of


def mujoco_terms(model: mujoco.MjModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's mass matrix and gravity forces (``qfrc_bias`` at rest) at ``q``."""
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    return M, data.qfrc_bias.copy()


def signed_permutations(n: int):
    for perm in itertools.permutations(range(n)):
        for signs in itertools.product((1.0, -1.0), repeat=n):
            T = np.zeros((n, n))
            T[np.arange(n), perm] = signs
            yield T


def mujoco_equivalent(a: dict, b: dict) -> bool:
    """Whether ``M_b(Tq) = T M_a(q) Tᵀ`` and ``G_b(Tq) = T G_a(q)`` at every probe ``q``, for one signed
    permutation ``T``."""
    n = a["model"].nv
    if n != b["model"].nv:
        return False
    for T in signed_permutations(n):
        if all(np.allclose(mujoco_terms(b["model"], T @ q)[0], T @ Ma @ T.T, atol=1e-9)
               and np.allclose(mujoco_terms(b["model"], T @ q)[1], T @ Ga, atol=1e-9)
               for q, (Ma, Ga) in zip(a["probes"], a["terms"], strict=True)):  # fmt: skip
            return True
    return False


def every_small_assembly() -> list[Assembly]:
    """Every assembly of 2 and 3 modules (base 0), and each with one leaf locked (the envs' payload)."""
    out = []
    for n in (2, 3):
        for asm in enumerate_assemblies(n):
            out.append(asm)
            out += [Assembly(n, asm.edges, asm.base, [leaf]) for leaf in asm.leaves if leaf != asm.base]
    return out


@pytest.fixture(scope="module")
def mujoco_classes() -> list[list[Assembly]]:
    """Dynamics classes found with MuJoCo alone: union of pairs equivalent under a signed joint permutation."""
    rng = np.random.default_rng(0)
    items = []
    for asm in every_small_assembly():
        model = build_model(asm)
        probes = [rng.uniform(-1.2, 1.2, model.nv) for _ in range(3)]
        M0, G0 = mujoco_terms(model, np.zeros(model.nv))
        # a coarse invariant to bucket candidates (exactly equal for equivalent assemblies, up to rounding)
        key = (model.nv, tuple(np.round(np.linalg.eigvalsh(M0), 6)), tuple(np.round(np.sort(np.abs(G0)), 6)))
        items.append({"asm": asm, "model": model, "probes": probes, "key": key,
                      "terms": [mujoco_terms(model, q) for q in probes]})  # fmt: skip
    classes: list[list[dict]] = []
    buckets: dict[tuple, list[list[dict]]] = {}
    for item in items:
        for cls in buckets.setdefault(item["key"], []):
            if mujoco_equivalent(cls[0], item):
                cls.append(item)
                break
        else:
            buckets[item["key"]].append([item])
            classes.append(buckets[item["key"]][-1])
    return [[it["asm"] for it in cls] for cls in classes]


def test_no_dynamics_class_crosses_the_split(mujoco_classes):
    for cls in mujoco_classes:
        assert len({split_of(a) for a in cls}) == 1, [a.to_json() for a in cls]


def test_the_signature_is_exactly_mujocos_equivalence(mujoco_classes):
    """Same signature within each MuJoCo class, different signatures across classes (no over-merging)."""
    signatures = [{dynamics_signature(a, cached=False) for a in cls} for cls in mujoco_classes]
    assert all(len(s) == 1 for s in signatures)
    assert len({next(iter(s)) for s in signatures}) == len(mujoco_classes)


def test_identical_twins_with_different_hashes_exist_and_share_a_split(mujoco_classes):
    twins = [cls for cls in mujoco_classes if len({a.canonical_hash() for a in cls}) > 1]
    assert twins  # the reason for this split: a split by hash would separate these
    for cls in twins:
        assert len({split_of(a) for a in cls}) == 1


def test_split_is_stable_relabel_invariant_and_about_a_fifth_test():
    rng = np.random.default_rng(0)
    asms = [sample_assembly(rng, n_modules=(4, 6)) for _ in range(300)]
    splits = [split_of(a) for a in asms]
    assert 0.1 < splits.count("test") / len(splits) < 0.3
    for a in asms[:30]:
        b = a.relabel(list(rng.permutation(a.n_modules)))
        assert dynamics_signature(b, cached=False) == dynamics_signature(a, cached=False)
    with pytest.raises(ValueError, match="test_fraction"):
        split_of(asms[0], 1.5)
    with pytest.raises(TypeError, match="asm"):
        dynamics_signature("not an assembly")


def test_invariant_grid_is_closed_under_signed_permutations():
    grid = invariant_grid(4)
    assert len(grid) == 1 + 2 * 4 + 4 * 6
    as_set = {tuple(np.round(q, 12)) for q in grid}
    for T in list(signed_permutations(4))[::37]:
        assert {tuple(np.round(T @ q, 12) + 0.0) for q in grid} == as_set
