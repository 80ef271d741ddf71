"""The generated blocks of a markdown text: finding the marker pairs, and what goes between them.

A block opens with ``<!-- generated: SOURCE ARGUMENT -->`` and closes with ``<!-- end generated -->``; an
opening marker that ends its line opens a *block* (its text sits between blank lines), one followed by more
text on its line is *inline*. Markers inside fenced code blocks, or right after a backtick, are ignored.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass
from pathlib import Path

OPEN = re.compile(r"<!-- generated: (?P<source>[A-Za-z][\w-]*)(?: +(?P<argument>(?:(?!-->).)*?))? *-->")
CLOSE = re.compile(r"<!-- end generated -->")
FENCE = re.compile(r"^ {0,3}(```|~~~)", re.M)


@dataclass(frozen=True)
class Block:
    """One generated block of a markdown file: its source, and where its rendered text lies."""

    path: Path
    line: int  # 1-based line of the opening marker
    source: str
    argument: str
    start: int  # offsets of the text between the two markers
    end: int
    inline: bool

    @property
    def spec(self) -> str:
        """``SOURCE ARGUMENT``, as written in the opening marker."""
        return f"{self.source} {self.argument}".strip()


@dataclass(frozen=True)
class Mismatch:
    """A block whose text differs from what its source renders now."""

    path: Path
    line: int
    spec: str
    expected: str
    found: str

    def __str__(self) -> str:
        diff = difflib.unified_diff(
            self.found.splitlines(), self.expected.splitlines(), "in the file", "rendered", lineterm="", n=0
        )
        body = "\n".join(list(diff)[2:12])
        return f"{self.path}:{self.line}: generated block '{self.spec}' is out of date\n{body}"


def _fenced_spans(text: str) -> list[tuple[int, int]]:
    """Offsets of fenced code blocks (``` or ~~~ … the same fence, or the end of the file)."""
    spans, opened = [], None
    for m in FENCE.finditer(text):
        if opened is None:
            opened = m
        elif m.group(1) == opened.group(1):
            spans.append((opened.start(), m.end()))
            opened = None
    if opened is not None:
        spans.append((opened.start(), len(text)))
    return spans


def _markers(text: str) -> list[tuple[int, str, re.Match[str]]]:
    """``(offset, "open" | "close", match)`` of every marker outside code, in order."""
    fenced = _fenced_spans(text)

    def ignored(pos: int) -> bool:
        return (pos > 0 and text[pos - 1] == "`") or any(a <= pos < b for a, b in fenced)

    marks = [(m.start(), "open", m) for m in OPEN.finditer(text) if not ignored(m.start())]
    marks += [(m.start(), "close", m) for m in CLOSE.finditer(text) if not ignored(m.start())]
    return sorted(marks, key=lambda t: t[0])


def _line(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


def _block(text: str, path: str | Path, opened: re.Match[str], end: int) -> Block:
    """The block that ``opened`` opens and the end marker at offset ``end`` closes."""
    inline = not text.startswith("\n", opened.end())
    if inline and text[text.rfind("\n", 0, opened.start()) + 1 : opened.start()].strip() == "":
        raise ValueError(
            f"{path}:{_line(text, opened.start())}: an inline generated block must not start its line "
            "(markdown would read the whole line as raw HTML): put a word before it"
        )
    argument = (opened["argument"] or "").strip()
    return Block(Path(path), _line(text, opened.start()), opened["source"], argument, opened.end(), end, inline)


def find_blocks(text: str, path: str | Path = "<text>") -> list[Block]:
    """The generated blocks of a markdown text, in order.

    Raises ``ValueError`` (naming the file and line) for an opening marker without its end, an end
    without an opening, or a block opened inside another.
    """
    blocks, opened = [], None
    for pos, kind, m in _markers(text):
        if kind == "open" and opened is not None:
            raise ValueError(
                f"{path}:{_line(text, pos)}: generated block opened inside the block of line "
                f"{_line(text, opened.start())} (missing '<!-- end generated -->')"
            )
        if kind == "close" and opened is None:
            raise ValueError(f"{path}:{_line(text, pos)}: '<!-- end generated -->' without an opening marker")
        if kind == "open":
            opened = m
        else:
            blocks.append(_block(text, path, opened, pos))
            opened = None
    if opened is not None:
        raise ValueError(f"{path}:{_line(text, opened.start())}: generated block without '<!-- end generated -->'")
    return blocks


def content(rendered: str, inline: bool) -> str:
    """What goes between the markers: inline, the text itself; a block, the text between blank lines."""
    return rendered.strip() if inline else "\n\n" + rendered.strip("\n") + "\n\n"
