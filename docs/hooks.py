"""How the repository's markdown and docstrings become the docs site (mkdocs.yml loads this file twice).

As mkdocs hooks: BENCHMARKS.md, at the repository root, is a page of the site too. The docs link it as
``../BENCHMARKS.md``, right on GitHub; on the site it sits beside them, so those links lose their ``../``
and its own links into ``docs/`` lose their ``docs/``; mkdocs then checks them all.

As a griffe extension (:class:`RestToMarkdown`): the docstrings are written in reST's inline markup, which
mkdocstrings renders as markdown.
"""

import re
from pathlib import Path

import griffe
from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]
ROOT_PAGES = ("BENCHMARKS.md",)
TO_ROOT_PAGE = re.compile(r"\]\(\.\./(" + "|".join(map(re.escape, ROOT_PAGES)) + r")")


def on_files(files, config):
    for name in ROOT_PAGES:
        files.append(File.generated(config, name, abs_src_path=str(ROOT / name)))
    return files


def on_page_markdown(markdown, page, config, files):
    if page.file.src_uri in ROOT_PAGES:
        return markdown.replace("](docs/", "](")
    return TO_ROOT_PAGE.sub(r"](\1", markdown)


RULE = re.compile(r"^ *=+( +=+)+ *$")  # a border of a reST simple table
LITERAL = re.compile(r"``(.+?)``")
CODE = re.compile(r"(``.+?``|`[^`]+`)")  # a code span: its pipes are no cell borders
ROLE = re.compile(r":(?:class|func|meth|mod|data|attr|exc|obj):`(~?)([^`]+)`")


def cell_text(cell: str) -> str:
    """A markdown table cell: pipes escaped, except in code spans."""
    parts = CODE.split(cell)
    return "".join(p if k % 2 else p.replace("|", "\\|") for k, p in enumerate(parts))


def simple_tables(text: str) -> str:
    """reST simple tables (``=== ===`` borders, one header row) as markdown tables; a row whose first cell
    is blank continues the row above it."""
    lines, out, i = text.split("\n"), [], 0
    while i < len(lines):
        if not RULE.match(lines[i]):
            out.append(lines[i])
            i += 1
            continue
        starts = [m.start() for m in re.finditer("=+", lines[i])]
        rows, rules, i = [], 1, i + 1
        while i < len(lines) and rules < 3:
            line = lines[i]
            i += 1
            if RULE.match(line):
                rules += 1
            elif line.strip():
                cells = [line[a:b].strip() for a, b in zip(starts, [*starts[1:], None], strict=True)]
                if cells[0] or not rows:
                    rows.append(cells)
                else:
                    rows[-1] = [f"{old} {new}".strip() for old, new in zip(rows[-1], cells, strict=True)]
        indent = " " * starts[0]
        table = [[cell_text(c) for c in row] for row in rows]
        out += [indent + "| " + " | ".join(table[0]) + " |", indent + "|---" * len(starts) + "|"]
        out += [indent + "| " + " | ".join(row) + " |" for row in table[1:]]
    return "\n".join(out)


def rest_to_markdown(text: str) -> str:
    """reST's simple tables, double-backquoted literals, roles (a ``~`` shows the last name only) and the
    ``::`` before a literal block, in markdown."""
    text = LITERAL.sub(r"`\1`", simple_tables(text))
    text = ROLE.sub(lambda m: f"`{m[2].rsplit('.', 1)[-1] if m[1] else m[2]}`", text)
    return re.sub(r"::$", ":", text, flags=re.MULTILINE)


class RestToMarkdown(griffe.Extension):
    """Rewrites every docstring with :func:`rest_to_markdown` before mkdocstrings parses it."""

    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = rest_to_markdown(obj.docstring.value)
