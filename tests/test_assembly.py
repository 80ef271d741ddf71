"""Assemblies: validity rules, SCM, traversals, canonical hashing, serialisation."""

import itertools

import numpy as np
import pytest
from conftest import random_assemblies

from m2r_gym import Assembly, AssemblyError


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"n_modules": 3, "edges": [(0, 1, 4), (0, 2, 4)]}, r"module 0 uses its C1 twice \(to modules 1 and 2\)"),
        (
            {"n_modules": 3, "edges": [(0, 2, 4), (1, 2, 4)]},
            r"face C3 of module 2 is used twice \(by modules 0 and 1\)",
        ),
        ({"n_modules": 3, "edges": [(0, 1, 4), (1, 2, 4), (2, 0, 0)]}, r"closes a cycle through modules 2 and 0"),
        ({"n_modules": 2, "edges": [(0, 1, 4), (1, 0, 4)]}, r"closes a cycle through modules 1 and 0"),
        ({"n_modules": 3, "edges": [(0, 1, 4)]}, r"modules \[2\] are not connected to the base module 0"),
        ({"n_modules": 2, "edges": [(0, 1, 12)]}, r"edge \(0, 1, 12\): way 12 is outside 0..11"),
        ({"n_modules": 2, "edges": [(0, 1, -1)]}, r"way -1 is outside 0..11"),
        ({"n_modules": 2, "edges": [(0, 1, 4)], "base": 2}, r"base 2 is out of range 0..1"),
        ({"n_modules": 2, "edges": [(0, 5, 4)]}, r"module 5 is out of range 0..1"),
        ({"n_modules": 2, "edges": [(0, 0, 4)]}, r"module 0 cannot connect to itself"),
        ({"n_modules": 2, "edges": [(0, 1, 4)], "locked": [7]}, r"locked module 7 is out of range"),
        ({"n_modules": 0}, r"at least 1 module"),
        ({"n_modules": 40, "edges": [(i, i + 1, 4) for i in range(39)]}, r"40 modules is more than the maximum of 32"),
        ({"n_modules": 2, "edges": [(0, 1, 4.0)]}, r"expected an integer, got float"),
        ({"n_modules": 2, "edges": [(0, 1)]}, r"expected a triple"),
    ],
)
def test_validity_rules(kwargs, pattern):
    with pytest.raises(AssemblyError, match=pattern):
        Assembly(**kwargs)


def test_lattice_overlap_names_both_modules():
    # C1→C2 port 0 places the next module at +x and turns it +90° about z: four steps close a square.
    square = [(0, 1, 0), (1, 2, 0), (2, 3, 0), (3, 4, 0)]
    with pytest.raises(AssemblyError, match=r"modules 0 and 4 occupy the same lattice cell \(0, 0, 0\) at q = 0"):
        Assembly(5, square)


def test_max_modules_is_configurable():
    chain = [(i, i + 1, 4) for i in range(5)]
    with pytest.raises(AssemblyError, match="maximum of 4"):
        Assembly(6, chain, max_modules=4)
    assert Assembly(6, chain, max_modules=6).n_modules == 6


def test_assembly_error_is_value_error():
    assert issubclass(AssemblyError, ValueError)


def test_scm_of_config_c():
    """docs/assemblies.md entries written out by hand for config (c): 0→1 C3 p0, 1→2 C4 p2, 2→3 C2 p1."""
    asm = Assembly.paper_config("c")
    q = np.array([0.1, -0.2, 0.3, 0.4])
    S = asm.scm(q)
    expected = np.zeros((5, 5))
    expected[0, 1], expected[1, 2], expected[2, 3] = 3, 4, 2
    expected[0, 4], expected[1, 4], expected[2, 4] = 0, 2, 1
    expected[4, :4] = [0.1, -0.2, 0.3, 0.0]  # module 3 is locked: its angle reads 0
    expected[4, 4] = 0
    np.testing.assert_array_equal(S, expected)
    assert np.count_nonzero(S[:4, :4], axis=1).max() <= 1


def test_paper_configs_have_the_specified_dof():
    dof = {name: len(Assembly.paper_config(name).actuated) for name in ("a", "b", "c", "double_branch")}
    assert dof == {"a": 2, "b": 2, "c": 3, "double_branch": 6}
    db = Assembly.paper_config("double_branch")
    assert max(len(db.children(m)) for m in range(6)) == 2  # two branches off one module
    with pytest.raises(ValueError, match="expected one of"):
        Assembly.paper_config("z")


def test_traversals_and_paths_of_double_branch():
    db = Assembly.paper_config("double_branch")
    assert db.traversal("bfs") == (0, 1, 2, 4, 3, 5)
    assert db.traversal("dfs") == (0, 1, 2, 3, 4, 5)
    assert db.paths() == {3: (0, 1, 2, 3), 5: (0, 1, 4, 5)}
    assert db.depth().tolist() == [0, 1, 2, 3, 2, 3]
    with pytest.raises(ValueError, match="'bfs' or 'dfs'"):
        db.traversal("astar")


def test_traversals_visit_every_module_once_parents_first(assemblies):
    for asm in assemblies:
        for order in ("bfs", "dfs"):
            seq = asm.traversal(order)
            assert sorted(seq) == list(range(asm.n_modules)) and seq[0] == asm.base
            pos = {m: i for i, m in enumerate(seq)}
            assert all(pos[asm.parent(m)] < pos[m] for m in seq[1:])
        for leaf, path in asm.paths().items():
            assert path[0] == asm.base and path[-1] == leaf and not asm.children(leaf)
            assert all(asm.parent(b) == a for a, b in itertools.pairwise(path))


def test_canonical_hash_invariant_under_relabelling(assemblies):
    rng = np.random.default_rng(0)
    for asm in assemblies:
        perm = rng.permutation(asm.n_modules).tolist()
        other = asm.relabel(perm)
        assert other.canonical_hash() == asm.canonical_hash()
        assert other.canonical_string() == asm.canonical_string()


def test_canonical_hash_differs_for_different_assemblies():
    base = Assembly.paper_config("a")
    variants = [
        Assembly.paper_config("b"),
        Assembly(3, [(0, 1, 4), (1, 2, 4)], locked=[]),  # not locked
        Assembly(3, [(0, 1, 4), (1, 2, 4)], base=1, locked=[2]),  # other base
        Assembly(3, [(1, 0, 4), (2, 1, 4)], locked=[2]),  # reversed edges
    ]
    hashes = {base.canonical_hash()} | {v.canonical_hash() for v in variants}
    assert len(hashes) == 1 + len(variants)


def test_json_and_yaml_round_trip(assemblies):
    for asm in assemblies:
        assert Assembly.from_json(asm.to_json()) == asm
        assert Assembly.from_json(asm.to_json(indent=2)) == asm
        assert Assembly.from_yaml(asm.to_yaml()) == asm


def test_save_and_load(tmp_path):
    asm = Assembly.paper_config("double_branch")
    for name in ("a.json", "a.yaml", "a.yml"):
        asm.save(tmp_path / name)
        assert Assembly.load(tmp_path / name) == asm
    with pytest.raises(AssemblyError, match="cannot read"):
        Assembly.load(tmp_path / "missing.json")


def test_pickle_round_trip():
    import pickle

    asm = random_assemblies(1, seed=5, n_modules=5)[0]
    again = pickle.loads(pickle.dumps(asm))
    assert again == asm and again.traversal() == asm.traversal()


@pytest.mark.parametrize(
    ("text", "fmt", "pattern"),
    [
        ('{"n_modules": 2, "edges": [[0, 1, 4]]', "json", r"^malformed JSON: "),
        ("n_modules: [2\nedges: 3", "yaml", r"^malformed YAML: "),
        ('{"n_modules": 2, "edges": [[0, 1, 4]], "colour": "red"}', "json", r"unknown key 'colour'"),
        ('{"edges": [[0, 1, 4]]}', "json", r"missing required key 'n_modules'"),
        ('{"n_modules": "2"}', "json", r"^n_modules: expected an integer, got str"),
        ('{"n_modules": true}', "json", r"^n_modules: expected an integer, got bool"),
        ('{"n_modules": 2, "edges": [[0, 1, "4"]]}', "json", r"^edges\[0\]\[2\]: expected an integer"),
        ('{"n_modules": 2, "edges": [[0, 1]]}', "json", r"^edges\[0\]: expected \[i, j, way\]"),
        ('{"n_modules": 2, "edges": {"a": 1}}', "json", r"^edges: expected a list"),
        ('{"n_modules": 2, "base": 1.5, "edges": [[0, 1, 4]]}', "json", r"^base: expected an integer"),
        ('{"n_modules": 2, "edges": [[0, 1, 4]], "locked": 1}', "json", r"^locked: expected a list"),
        ("[1, 2, 3]", "json", r"assembly: expected a mapping, got list"),
        ("just words", "yaml", r"assembly: expected a mapping, got str"),
        ("n_modules: !!python/object/apply:os.system ['true']", "yaml", r"^malformed YAML"),
    ],
)
def test_bad_documents_give_one_line_errors(text, fmt, pattern):
    with pytest.raises(AssemblyError, match=pattern) as info:
        Assembly.from_json(text) if fmt == "json" else Assembly.from_yaml(text)
    assert "\n" not in str(info.value)
