"""docs/architecture.md's worked examples of extending the package (a new method, condition and task) run as
they are written there: each block of its "Extending the package" section, in order, in one namespace."""

import re
from pathlib import Path

import pytest

pytest.importorskip("rliable")

DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"


def blocks() -> list[str]:
    section = DOC.read_text().split("## Extending the package", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, re.S)


def test_the_section_has_the_three_examples():
    code = blocks()
    assert len(code) == 4  # the shared protocol, then a method, a condition and a task
    assert "pd_soft" in code[1] and "overrides=hardware" in code[2] and "peak_report" in code[3]


def test_the_worked_examples_run_as_written(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # they write into out/extending/
    namespace: dict = {}
    for code in blocks():
        exec(compile(code, str(DOC), "exec"), namespace)
    for name in ("method", "condition", "task"):
        assert (tmp_path / "out" / "extending" / name / "results.md").exists()
