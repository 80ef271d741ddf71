"""Every benchmark figure the docs quote comes from the stored run: ``m2r_gym.tools.docsync`` blocks are up to date."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from m2r_gym.cli import main
from m2r_gym.tools import docsync
from m2r_gym.util.timing import FUSED, PIN_MCG, THREE

ROOT = Path(__file__).resolve().parents[1]


def test_every_generated_block_matches_the_stored_run():
    paths = docsync.default_paths(ROOT)
    assert ROOT / "BENCHMARKS.md" in paths and ROOT / "docs" / "envs.md" in paths
    mismatches = docsync.check(paths, ROOT)
    assert not mismatches, "\n\n".join(map(str, mismatches)) + "\n\nrun: m2r docs --write"


def test_the_benchmark_docs_have_generated_blocks():
    for name in ("BENCHMARKS.md", "docs/dynamics.md", "docs/envs.md", "docs/assemblies.md"):
        blocks = docsync.find_blocks((ROOT / name).read_text(), name)
        assert any(b.source == "bench" for b in blocks), f"{name} quotes no generated benchmark figures"


def _record(suite: str, name: str, value: float, ref: float, unit: str = "us", **extra) -> dict:
    ref_name = f"{PIN_MCG}; ratio < 1: ours faster"
    return {"suite": suite, "name": name, "value": value, "unit": unit, "reference": ref_name, "reference_value": ref,
            "ratio": value / ref, "spread": 0.1, **extra}  # fmt: skip


@pytest.fixture
def repo(tmp_path: Path) -> Path:
    """A repository root with a two-record docs/benchmarks.json and a markdown file of generated blocks."""
    records = [
        _record("dynamics", f"{FUSED} (6 modules)", 2.0, 4.0),
        _record("dynamics", f"{THREE} (6 modules)", 6.0, 4.0),
    ]
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "benchmarks.json").write_text(json.dumps(records))
    (tmp_path / "docs" / "results.md").write_text("| a | b |\n|---|---|\n| 1 | 2 |\n")
    (tmp_path / "doc.md").write_text(
        "# Doc\n\n"
        "<!-- generated: bench dynamics -->\n<!-- end generated -->\n\n"
        "Fused: <!-- generated: bench ratio dynamics: M+C+G, fused* -->9.99<!-- end generated -->×.\n\n"
        "<!-- generated: file docs/results.md -->\nold\n<!-- end generated -->\n\n"
        "```\n<!-- generated: nosuchkind x -->\n```\n"
        "Shown, not parsed: `<!-- generated: nosuchkind -->`.\n"
    )  # fmt: skip
    return tmp_path


def test_parser_finds_blocks_and_skips_code(repo):
    blocks = docsync.find_blocks((repo / "doc.md").read_text(), "doc.md")
    assert [(b.source, b.argument, b.inline) for b in blocks] == [
        ("bench", "dynamics", False),
        ("bench", "ratio dynamics: M+C+G, fused*", True),
        ("file", "docs/results.md", False),
    ]
    assert blocks[0].line == 3 and blocks[1].line == 6


def test_check_detects_a_mismatch_and_write_fixes_it(repo):
    doc = repo / "doc.md"
    found = docsync.check([doc], repo)
    assert [m.line for m in found] == [3, 6, 8] and "out of date" in str(found[0])
    assert docsync.write([doc], repo) == [doc]
    assert docsync.check([doc], repo) == [] and docsync.write([doc], repo) == []
    text = doc.read_text()
    assert "Fused: <!-- generated: bench ratio dynamics: M+C+G, fused* -->0.50<!-- end generated -->×." in text
    assert "| 1 | 2 |\n\n<!-- end generated -->" in text and "old" not in text
    assert "| M+C+G, 3 calls vs 3 calls (6 modules) | 6.00 µs (0.10) |" in text and "1.50 (< 1: ours faster)" in text
    # the stored run changes: the doc is stale again
    records = json.loads((repo / "docs" / "benchmarks.json").read_text())
    records[0]["ratio"] = 0.6
    (repo / "docs" / "benchmarks.json").write_text(json.dumps(records))
    assert [m.spec for m in docsync.check([doc], repo)] == ["bench dynamics", "bench ratio dynamics: M+C+G, fused*"]


def test_bad_blocks_give_clear_errors(repo):
    doc = repo / "doc.md"
    with pytest.raises(ValueError, match="unknown source kind 'nosuchkind'"):
        docsync.render("nosuchkind", "x", repo)
    doc.write_text("a\n<!-- generated: nosuchkind x -->\n<!-- end generated -->\n")
    with pytest.raises(ValueError, match=r"doc.md:2: generated block 'nosuchkind x': unknown source kind"):
        docsync.check([doc], repo)
    doc.write_text("<!-- generated: bench dynamics -->\n")
    with pytest.raises(ValueError, match="without '<!-- end generated -->'"):
        docsync.check([doc], repo)
    doc.write_text("<!-- generated: bench dynamics -->\n<!-- generated: bench dynamics -->\n<!-- end generated -->\n")
    with pytest.raises(ValueError, match="opened inside"):
        docsync.check([doc], repo)
    doc.write_text("text\n<!-- generated: bench ratio dynamics: x -->1<!-- end generated --> more\n")
    with pytest.raises(ValueError, match="doc.md:2: an inline generated block must not start its line"):
        docsync.check([doc], repo)
    with pytest.raises(ValueError, match="no record named 'nope'"):
        docsync.render("bench", "dynamics: nope", repo)
    with pytest.raises(ValueError, match="outside the repository root"):
        docsync.render("file", "../x.md", repo)
    with pytest.raises(ValueError, match="cannot read"):
        docsync.render("file", "docs/missing.md", repo)


def test_a_code_block_is_the_file_in_a_fence_of_its_language(repo):
    (repo / "script.py").write_text("print('hi')\n\n")
    assert docsync.render("code", "script.py", repo) == "```python\nprint('hi')\n```\n"
    with pytest.raises(ValueError, match="outside the repository root"):
        docsync.render("code", "../x.py", repo)


def test_new_source_kinds_plug_in(repo, monkeypatch):
    monkeypatch.setitem(docsync.SOURCES, "upper", lambda argument, root: argument.upper())
    assert docsync.render("upper", "abc", repo) == "ABC"
    monkeypatch.setitem(docsync.SOURCES, "lazy", "m2r_gym.tools.docsync:render_file")  # imported on first use
    assert docsync.render("lazy", "docs/results.md", repo).startswith("| a | b |")


def test_write_renders_everything_before_writing(repo):
    good, bad = repo / "good.md", repo / "bad.md"
    good.write_text("<!-- generated: file docs/results.md -->\n<!-- end generated -->\n")
    bad.write_text("<!-- generated: nosuchkind -->\n<!-- end generated -->\n")
    with pytest.raises(ValueError, match="unknown source kind"):
        docsync.write([good, bad], repo)
    assert "| a | b |" not in good.read_text()  # untouched


def test_docs_command_checks_and_writes(tmp_path, capsys):
    doc = tmp_path / "doc.md"  # a block over the repository's stored run (read only)
    doc.write_text(
        "x <!-- generated: bench ratio dynamics: inverse dynamics (6 modules) -->9.99<!-- end generated -->\n"
    )
    assert main(["docs", "--check", str(doc)]) == 2
    captured = capsys.readouterr()
    assert "out of date" in captured.out and "run m2r docs --write" in captured.err
    assert main(["docs", "--write", str(doc)]) == 0 and main(["docs", "--check", str(doc)]) == 0
    assert "match their sources" in capsys.readouterr().out and "9.99" not in doc.read_text()


def test_stored_run_has_the_like_for_like_figures():
    records = {(r["suite"], r["name"]): r for r in json.loads((ROOT / "docs" / "benchmarks.json").read_text())}
    assert ("dynamics", f"{FUSED} (6 modules)") in records and ("dynamics", f"{THREE} (6 modules)") in records
    envs = [
        r for (suite, name), r in records.items() if suite == "envs" and "details" in r and "(reference)" not in name
    ]
    assert {"simulated s per wall-clock s", "wall time per physics step"} <= {
        r["name"].rpartition(", ")[2] for r in envs
    }
    for r in envs:
        d = r["details"]
        assert d["env_dt"] == pytest.approx(d["physics_steps"] * d["physics_dt"])
        assert d["reference_env_dt"] == pytest.approx(d["reference_physics_steps"] * d["reference_physics_dt"])
