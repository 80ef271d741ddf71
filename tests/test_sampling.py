"""Random sampling and exhaustive enumeration of assemblies."""

import itertools

import numpy as np
import pytest
from scipy.stats import chisquare

from m2r_gym import Assembly, AssemblyError, count_assemblies, enumerate_assemblies, sample_assembly


def test_way_frequencies_are_uniform():
    rng = np.random.default_rng(2024)
    counts = np.zeros(12)
    for _ in range(3000):
        for e in sample_assembly(rng, n_modules=(2, 8)).edges:
            counts[e.way] += 1
    assert counts.sum() > 10_000
    # chi-square against uniform: a biased sampler (e.g. ways 0-3 twice as likely) gives p ~ 0
    assert chisquare(counts).pvalue > 1e-3


def test_sampler_respects_its_options():
    rng = np.random.default_rng(1)
    for _ in range(300):
        asm = sample_assembly(rng, n_modules=(3, 7), branching=False, locked_terminal=True, random_base=True)
        assert 3 <= asm.n_modules <= 7
        degree = np.bincount([m for e in asm.edges for m in (e.src, e.dst)], minlength=asm.n_modules)
        assert degree.max() <= 2
        (locked,) = asm.locked
        assert degree[locked] == 1 and locked != asm.base
    bases = {sample_assembly(rng, n_modules=6, random_base=True).base for _ in range(100)}
    assert len(bases) == 6
    branched = [sample_assembly(rng, n_modules=8) for _ in range(100)]
    assert any(max(len(a.children(m)) for m in range(8)) >= 2 for a in branched)


def test_sampler_is_reproducible():
    a = [sample_assembly(np.random.default_rng(5), n_modules=(2, 9)) for _ in range(2)]
    assert a[0] == a[1]


def test_sampler_bad_arguments():
    with pytest.raises(ValueError, match="n_modules: expected 1 <= lo <= hi"):
        sample_assembly(np.random.default_rng(0), n_modules=(5, 3))
    with pytest.raises(ValueError, match="n_modules"):
        sample_assembly(np.random.default_rng(0), n_modules=(0, 3))
    with pytest.raises(TypeError, match="rng: expected numpy.random.Generator"):
        sample_assembly(0)


def _brute_force_count(n: int) -> int:
    """Every set of n-1 edges over n labelled modules, kept if valid, deduplicated by canonical hash."""
    triples = [(i, j, w) for i in range(n) for j in range(n) if i != j for w in range(12)]
    hashes = set()
    for edges in itertools.combinations(triples, n - 1):
        try:
            hashes.add(Assembly(n, edges, base=0).canonical_hash())
        except AssemblyError:
            pass
    return len(hashes)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_enumeration_matches_brute_force(n):
    listed = list(enumerate_assemblies(n))
    assert len({a.canonical_hash() for a in listed}) == len(listed) == count_assemblies(n)
    assert count_assemblies(n) == _brute_force_count(n)


def test_enumeration_prunes_lattice_overlaps():
    # 4 modules can close a square on the lattice; those placements must be missing from the count
    listed = list(enumerate_assemblies(4))
    assert len(listed) == count_assemblies(4)
    assert len({a.canonical_hash() for a in listed}) == len(listed)
    sampled = {sample_assembly(np.random.default_rng(s), n_modules=4).canonical_hash() for s in range(300)}
    assert sampled <= {a.canonical_hash() for a in listed}
