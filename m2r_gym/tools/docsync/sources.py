"""The registry of block sources: kind → ``function(argument, root) -> str``, and :func:`render`, which
dispatches on it (a new kind is one function and one entry of :data:`SOURCES`)."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path

from m2r_gym.tools.docsync.bench import render_bench
from m2r_gym.util.resources import checkout

ROOT = checkout() or Path.cwd()  # the repository root (an editable install's checkout)


def render_file(argument: str, root: Path) -> str:
    """``file PATH``: the text of ``root / PATH``, verbatim (PATH must stay inside the repository)."""
    if not argument:
        raise ValueError("file: expected a path relative to the repository root")
    path = (root / argument).resolve()
    if not path.is_relative_to(root.resolve()):
        raise ValueError(f"file: {argument!r} is outside the repository root")
    try:
        return path.read_text()
    except OSError as exc:
        raise ValueError(f"file: cannot read {argument}: {exc.strerror or exc}") from None


def render_code(argument: str, root: Path) -> str:
    """``code PATH``: the text of ``root / PATH`` in a fenced code block of its language (``.py``: python)."""
    language = {".py": "python", ".yaml": "yaml", ".yml": "yaml", ".sh": "bash"}.get(Path(argument).suffix, "")
    return f"```{language}\n{render_file(argument, root).rstrip()}\n```\n"


# source kind → renderer(argument, root) -> text, or "module:function" of one; add a kind with one entry
SOURCES: dict[str, Callable[[str, Path], str] | str] = {
    "bench": render_bench,
    "file": render_file,
    "code": render_code,
    "tuned": "m2r_gym.search.tune:render_tuned",
    "gait": "m2r_gym.search.tune:render_gait",
}


def render(source: str, argument: str, root: str | Path = ROOT) -> str:
    """The text of a generated block: ``SOURCES[source](argument, root)``.

    An entry of :data:`SOURCES` is a function or the ``"module:function"`` path of one, imported on first
    use (so a source kind that needs heavy imports costs nothing to the others).
    """
    if source not in SOURCES:
        raise ValueError(f"unknown source kind {source!r}: expected one of {sorted(SOURCES)}")
    fn = SOURCES[source]
    if isinstance(fn, str):
        module, _, name = fn.partition(":")
        fn = SOURCES[source] = getattr(importlib.import_module(module), name)
    return fn(argument.strip(), Path(root))
