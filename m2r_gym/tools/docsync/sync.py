"""Checking and re-rendering the generated blocks of markdown files (``m2r docs --check`` / ``--write``)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from m2r_gym.tools.docsync.blocks import Mismatch, content, find_blocks
from m2r_gym.tools.docsync.sources import ROOT, render


def _sync(path: Path, root: Path) -> tuple[str, str, list[Mismatch]]:
    """The file's text, its text with every block re-rendered, and the blocks that differ."""
    text = path.read_text()
    out, last, mismatches = [], 0, []
    for b in find_blocks(text, path):
        try:
            expected = content(render(b.source, b.argument, root), b.inline)
        except ValueError as exc:
            raise ValueError(f"{path}:{b.line}: generated block '{b.spec}': {exc}") from None
        found = text[b.start : b.end]
        if found != expected:
            mismatches.append(Mismatch(path, b.line, b.spec, expected.strip(), found.strip()))
        out += [text[last : b.start], expected]
        last = b.end
    out.append(text[last:])
    return text, "".join(out), mismatches


def default_paths(root: Path = ROOT) -> list[Path]:
    """The docs that may hold generated blocks: README.md, BENCHMARKS.md and docs/*.md."""
    paths = [root / "README.md", root / "BENCHMARKS.md", *sorted((root / "docs").glob("*.md"))]
    return [p for p in paths if p.exists()]


def check(paths: Iterable[str | Path] | None = None, root: str | Path = ROOT) -> list[Mismatch]:
    """The generated blocks of ``paths`` (default: :func:`default_paths`) that their sources render differently."""
    root = Path(root)
    return [m for p in (default_paths(root) if paths is None else paths) for m in _sync(Path(p), root)[2]]


def write(paths: Iterable[str | Path] | None = None, root: str | Path = ROOT) -> list[Path]:
    """Re-render every generated block of ``paths`` in place; returns the files that changed.

    Every block is rendered before any file is written: a block that cannot be rendered leaves all files as
    they were.
    """
    root = Path(root)
    synced = [(Path(p), *_sync(Path(p), root)[:2]) for p in (default_paths(root) if paths is None else paths)]
    changed = [p for p, text, new in synced if new != text]
    for p, _, new in synced:
        if p in changed:
            p.write_text(new)
    return changed
