"""Generated blocks in the markdown docs: every benchmark figure they quote comes from one stored run.

A generated block is a pair of HTML comments (invisible once rendered) around text that is rendered,
not written by hand::

    <!-- generated: SOURCE ARGUMENT -->

    ... rendered text ...

    <!-- end generated -->

An opening marker that ends its line opens a *block* (the rendered text sits between blank lines, so
tables and lists stay valid markdown); one followed by more text on its line is *inline*, for a number
inside a sentence: ``… is <!-- generated: bench ratio dynamics: NAME -->0.72<!-- end generated -->× …``
(not at the start of a line: CommonMark reads a line that starts with ``<!--`` as raw HTML).
Markers inside fenced code blocks, or right after a backtick, are ignored, so the docs can show them.

``check(paths)`` lists the blocks whose text differs from what their source renders now (the test suite
runs it over README.md, BENCHMARKS.md and docs/*.md); ``write(paths)`` re-renders them in place. From
the command line: ``m2r docs --check`` / ``m2r docs --write``.

Sources are a registry, :data:`SOURCES`: kind → ``function(argument, root) -> str`` (or its
``"module:function"`` path, imported when first used); :func:`render` dispatches on it, so a new kind is
one function and one dict entry. The kinds:

``bench ARGUMENT``
    from the stored run ``docs/benchmarks.json`` (``m2r bench all --json docs/benchmarks.json``); the
    argument's first word picks a format (:data:`BENCH_FORMATS`), default ``table``:

    - ``SUITE`` or ``table SUITE``: the suite's records as a table (without its ``(reference)`` rows);
    - ``SUITE: NAME; NAME; …``: only those records, in that order (a name may be a glob, ``*``);
    - ``value|ratio|reference|spread SUITE: NAME``: one number, inline (``2.15 µs``, ``0.72``);
    - ``headline``: the headline statements, each naming the work compared;
    - ``targets``: the headline figures against their targets;
    - ``scaling-table``, ``scaling-growth``, ``scaling-fit``: the scaling suite by module count, its
      growth exponents, and a straight line (fixed + per-module cost) through it.
``file PATH``
    the text of a file (relative to the repository root), verbatim.
``tuned table``, ``tuned realism-table``
    the tuning studies of ``configs/tuned.yaml`` and ``configs/tuned_realism.yaml``
    (:func:`m2r_gym.search.tune.tuning_table`).
"""

from __future__ import annotations

import difflib
import fnmatch
import importlib
import json
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from m2r_gym.tools.bench import UNITS, fmt_number, fmt_ratio, fmt_value, markdown_row, split_reference
from m2r_gym.util.resources import checkout
from m2r_gym.util.timing import FUSED, PIN_ALL, THREE

ROOT = checkout() or Path.cwd()  # the repository root (an editable install's checkout)
BENCH_JSON = "docs/benchmarks.json"
OPEN = re.compile(r"<!-- generated: (?P<source>[A-Za-z][\w-]*)(?: +(?P<argument>(?:(?!-->).)*?))? *-->")
CLOSE = re.compile(r"<!-- end generated -->")
FENCE = re.compile(r"^ {0,3}(```|~~~)", re.M)


# --------------------------------------------------------------------------------------------- blocks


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


def find_blocks(text: str, path: str | Path = "<text>") -> list[Block]:
    """The generated blocks of a markdown text, in order.

    Raises ``ValueError`` (naming the file and line) for an opening marker without its end, an end
    without an opening, or a block opened inside another.
    """
    fenced = _fenced_spans(text)

    def ignored(pos: int) -> bool:
        return (pos > 0 and text[pos - 1] == "`") or any(a <= pos < b for a, b in fenced)

    def line(pos: int) -> int:
        return text.count("\n", 0, pos) + 1

    marks = sorted(
        [(m.start(), "open", m) for m in OPEN.finditer(text) if not ignored(m.start())]
        + [(m.start(), "close", m) for m in CLOSE.finditer(text) if not ignored(m.start())],
        key=lambda t: t[0],
    )
    blocks, opened = [], None
    for pos, kind, m in marks:
        if kind == "open":
            if opened is not None:
                raise ValueError(
                    f"{path}:{line(pos)}: generated block opened inside the block of line "
                    f"{line(opened.start())} (missing '<!-- end generated -->')"
                )
            opened = m
        else:
            if opened is None:
                raise ValueError(f"{path}:{line(pos)}: '<!-- end generated -->' without an opening marker")
            inline = not text.startswith("\n", opened.end())
            if inline and text[text.rfind("\n", 0, opened.start()) + 1 : opened.start()].strip() == "":
                raise ValueError(
                    f"{path}:{line(opened.start())}: an inline generated block must not start its line "
                    "(markdown would read the whole line as raw HTML): put a word before it"
                )
            blocks.append(
                Block(
                    Path(path),
                    line(opened.start()),
                    opened["source"],
                    (opened["argument"] or "").strip(),
                    opened.end(),
                    pos,
                    inline,
                )
            )
            opened = None
    if opened is not None:
        raise ValueError(f"{path}:{line(opened.start())}: generated block without '<!-- end generated -->'")
    return blocks


def _content(rendered: str, inline: bool) -> str:
    """What goes between the markers: inline, the text itself; a block, the text between blank lines."""
    return rendered.strip() if inline else "\n\n" + rendered.strip("\n") + "\n\n"


def _sync(path: Path, root: Path) -> tuple[str, str, list[Mismatch]]:
    """The file's text, its text with every block re-rendered, and the blocks that differ."""
    text = path.read_text()
    out, last, mismatches = [], 0, []
    for b in find_blocks(text, path):
        try:
            expected = _content(render(b.source, b.argument, root), b.inline)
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


# -------------------------------------------------------------------------------------------- sources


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


class Records:
    """The stored run's records by suite and name (exact, or a glob that matches exactly one)."""

    def __init__(self, records: list[dict[str, Any]], origin: str = BENCH_JSON):
        self.records, self.origin = records, origin

    def suite(self, suite: str) -> list[dict[str, Any]]:
        rows = [r for r in self.records if r.get("suite") == suite]
        if not rows:
            suites = sorted({r.get("suite", "") for r in self.records})
            raise ValueError(f"bench: no suite {suite!r} in {self.origin} (suites: {suites})")
        return rows

    def get(self, suite: str, name: str) -> dict[str, Any]:
        rows = self.suite(suite)
        exact = [r for r in rows if r["name"] == name]
        hits = exact or [r for r in rows if fnmatch.fnmatchcase(r["name"], name)]
        if len(hits) != 1:
            what = "no record" if not hits else f"{len(hits)} records"
            raise ValueError(f"bench: {what} named {name!r} in suite {suite!r} of {self.origin}")
        return hits[0]


_cache: dict[tuple[Path, int, int], Records] = {}


def load_records(root: Path) -> Records:
    """The records of ``root / docs/benchmarks.json`` (cached while the file is unchanged)."""
    path = root / BENCH_JSON
    try:
        st = path.stat()
        key = (path.resolve(), st.st_mtime_ns, st.st_size)
        if key not in _cache:
            _cache[key] = Records(json.loads(path.read_text()), BENCH_JSON)
        return _cache[key]
    except (OSError, ValueError) as exc:
        raise ValueError(f"bench: cannot read benchmark records from {path}: {exc}") from None


def _suite_and_names(argument: str) -> tuple[str, list[str]]:
    suite, _, names = argument.partition(":")
    return suite.strip(), [n.strip() for n in names.split(";") if n.strip()]


def _bench_table(argument: str, recs: Records) -> str:
    suite, names = _suite_and_names(argument)
    if not suite:
        raise ValueError("bench: expected 'SUITE' or 'SUITE: NAME; NAME'")
    rows = (
        [recs.get(suite, n) for n in names]
        if names
        else [r for r in recs.suite(suite) if not r["name"].endswith("(reference)")]
    )
    head = "| figure | median (IQR) | reference, same run | ratio (value ÷ reference) |\n|---|---:|---|---:|\n"
    return head + "\n".join(markdown_row(r, suite_column=False) for r in rows) + "\n"


def _bench_field(field: str) -> Callable[[str, Records], str]:
    def one(argument: str, recs: Records) -> str:
        suite, names = _suite_and_names(argument)
        if len(names) != 1:
            raise ValueError(f"bench {field}: expected 'SUITE: NAME' (one record)")
        r = recs.get(suite, names[0])
        return {
            "value": lambda: fmt_value(r["value"], r["unit"]),
            "ratio": lambda: fmt_ratio(r["ratio"]),
            "reference": lambda: fmt_value(r["reference_value"], r["unit"]),
            "spread": lambda: fmt_value(r["spread"], r["unit"], 2),
        }[field]()

    return one


# the records the headlines and targets quote (6 modules; env names carry their physics steps: a glob)
DYN = "dynamics"
FUSED6, THREE6, ALL6 = f"{FUSED} (6 modules)", f"{THREE} (6 modules)", f"{PIN_ALL} (6 modules)"
RNEA6, GEN6 = "inverse dynamics (6 modules)", "generate() (6 modules)"
BATCH6 = "M+C+G, terms_batch per state (B = 1000, 1 thread) (6 modules)"
BATCH6_2 = "M+C+G, terms_batch per state (B = 1000, 2 threads) (6 modules)"
TRACK = "Track-v0 residual (adaptive base)"
TRACK_RATE = f"{TRACK} (6 modules, *), env steps/s"
TRACK_SIM = f"{TRACK} (6 modules), simulated s per wall-clock s"
TRACK_PHYS = f"{TRACK} (6 modules), wall time per physics step"
TRACK_RESET = "Track-v0 reset (6 modules: sample, build, compile, generate)"
LOCO = "Locomotion-v0 residual (adaptive base)"
LOCO_RATE = f"{LOCO} (6 modules, *), env steps/s"
LOCO_SIM = f"{LOCO} (6 modules), simulated s per wall-clock s"
LOCO_PHYS = f"{LOCO} (6 modules), wall time per physics step"
LOCO_RESET = "Locomotion-v0 reset (6 modules: sample, build, compile, generate, rest on the floor)"
RSS_GROWTH = "RSS growth over * Track-v0 resets"
INFERENCE10 = "inference per step (10 modules, batch 1)"
VEC_CORES = "Track-v0 residual, M2rVectorEnv, 8 envs, one thread per core"
VEC_SUBPROC = "Track-v0 residual, M2rVectorEnv, 8 envs (one thread per core) vs SB3 SubprocVecEnv, 2 processes"
ONE_ENV_LIMIT = "Track-v0 residual, one env vs its physics limit"


def _x(r: dict[str, Any]) -> str:
    return f"**{fmt_ratio(r['ratio'])}×**"


def _steps(d: dict[str, Any], prefix: str = "") -> str:
    """``"20 ms in 20 steps of 1 ms"`` from a record's details."""
    dt, n, h = d[f"{prefix}env_dt"], d[f"{prefix}physics_steps"], d[f"{prefix}physics_dt"]
    return f"{dt * 1e3:g} ms in {n} steps of {h * 1e3:g} ms"


def _bench_headline(argument: str, recs: Records) -> str:
    fused, three, alt = recs.get(DYN, FUSED6), recs.get(DYN, THREE6), recs.get(DYN, ALL6)
    rnea, batch, batch2 = recs.get(DYN, RNEA6), recs.get(DYN, BATCH6), recs.get(DYN, BATCH6_2)
    rate, sim, phys = recs.get("envs", TRACK_RATE), recs.get("envs", TRACK_SIM), recs.get("envs", TRACK_PHYS)
    d = rate["details"]
    but = "but" if (rate["ratio"] - 1) * (sim["ratio"] - 1) < 0 else "and"
    lines = [
        f"- **M + C + G, fused** (6 modules): our `terms()` (1 call) vs Pinocchio `crba` + `computeCoriolisMatrix` + "
        f"`computeGeneralizedGravity` (3 calls, Pinocchio's cheapest way to the three terms): {_x(fused)} the time "
        f"({fmt_value(fused['value'], 'us')} vs {fmt_value(fused['reference_value'], 'us')}; ratio < 1: ours "
        f"faster). Pinocchio has no single call that returns C; its fused `computeAllTerms` (M, nonlinear "
        f"effects, g, plus Jacobians and centroidal terms) + `computeCoriolisMatrix` takes {_x(alt)} its 3 calls.",
        f"- **M + C + G, 3 calls vs 3 calls** (6 modules): our `mass_matrix` + `coriolis_matrix` + `gravity` vs "
        f"the same 3 Pinocchio calls: {_x(three)} the time ({fmt_value(three['value'], 'us')} vs "
        f"{fmt_value(three['reference_value'], 'us')}; ratio < 1: ours faster). Each of our calls computes its "
        "own term alone, but each repeats the poses and screws that `terms()` computes once.",
        f"- **Inverse dynamics** (6 modules): `inverse_dynamics` vs `pin.rnea`, 1 call each: {_x(rnea)} the time.",
        f"- **M + C + G, batched** (6 modules): `terms_batch` over 1000 states vs Pinocchio's 3 calls state by "
        f"state, per state: {_x(batch)} the time in one thread, {_x(batch2)} shared between two threads.",
        f"- **Track-v0 vs Ant-v5** (residual mode, adaptive base, 6 modules): env steps/s {_x(rate)} Ant-v5's, "
        f"{but} simulated seconds per wall-clock second {_x(sim)} (ratio > 1: ours faster): a Track-v0 step "
        f"simulates {_steps(d)}, an Ant-v5 step {_steps(d, 'reference_')}. Per physics step (wall time per env "
        f"step ÷ physics steps per env step) Track-v0 costs {_x(phys)} Ant-v5's (ratio < 1: ours cheaper), "
        f"controller and env overhead included.",
    ]
    loco = [recs.get("envs", n) for n in (LOCO_RATE, LOCO_SIM, LOCO_PHYS)]
    lines.append(
        f"- **Locomotion-v0 vs Ant-v5** (the like-for-like pair: both floating with floor contacts; residual "
        f"mode, 6 modules): env steps/s {_x(loco[0])} Ant-v5's, simulated seconds per wall-clock second "
        f"{_x(loco[1])}, wall time per physics step {_x(loco[2])} (ratio < 1: ours cheaper); a Locomotion-v0 "
        f"step simulates {_steps(loco[0]['details'])}."
    )
    return "\n".join(lines) + "\n"


def _bench_targets(argument: str, recs: Records) -> str:
    def steps(r: dict[str, Any]) -> str:
        d = r["details"]
        return (
            f"{d['physics_steps']} × {d['physics_dt'] * 1e3:g} ms vs {d['reference_physics_steps']} × "
            f"{d['reference_physics_dt'] * 1e3:g} ms physics steps"
        )

    # (suite, name, label, field, comparison, target); target None: reported, no target
    rows: list[tuple[str, str, Callable[[dict[str, Any]], str], str, str, float | None]] = [
        (
            DYN,
            FUSED6,
            lambda r: "M + C + G: fused `terms()` (1 call) ÷ Pinocchio's 3 calls, 6 modules",
            "ratio",
            "≤",
            1.0,
        ),
        (DYN, THREE6, lambda r: "M + C + G: our 3 calls ÷ Pinocchio's 3 calls, 6 modules", "ratio", "≤", 1.0),
        (DYN, RNEA6, lambda r: "inverse dynamics ÷ `pin.rnea`, 6 modules", "ratio", "≤", 1.0),
        (DYN, GEN6, lambda r: "`generate()`, 6 modules", "value", "≤", 2.0),
        (
            DYN,
            BATCH6,
            lambda r: (
                "M + C + G batched: `terms_batch` per state (B = 1000, 1 thread) ÷ Pinocchio's 3 calls state "
                "by state, 6 modules (3× faster)"
            ),
            "ratio",
            "≤",
            1 / 3,
        ),
        (
            "envs",
            TRACK_RATE,
            lambda r: f"Track-v0 env steps/s ÷ Ant-v5 env steps/s, residual mode ({steps(r)})",
            "ratio",
            "≥",
            1.0,
        ),
        (
            "envs",
            TRACK_SIM,
            lambda r: "Track-v0 simulated s per wall-clock s ÷ Ant-v5's, residual mode",
            "ratio",
            "≥",
            None,
        ),
        (
            "envs",
            TRACK_RESET,
            lambda r: "Track-v0 reset, 6 modules (sample, build, compile, generate)",
            "value",
            "≤",
            5.0,
        ),
        (
            "envs",
            LOCO_RATE,
            lambda r: f"Locomotion-v0 env steps/s ÷ Ant-v5 env steps/s, residual mode ({steps(r)}; both floating)",
            "ratio",
            "≥",
            1.0,
        ),
        ("envs", LOCO_SIM, lambda r: "Locomotion-v0 simulated s per wall-clock s ÷ Ant-v5's", "ratio", "≥", 1.0),
        (
            "envs",
            LOCO_RESET,
            lambda r: "Locomotion-v0 reset, 6 modules (sample, build, compile, generate, rest on the floor)",
            "value",
            "≤",
            5.0,
        ),
        ("memory", RSS_GROWTH, lambda r: r["name"], "value", "<", 50.0),
        ("policies", f"Transformer ModularPolicy {INFERENCE10}", lambda r: r["name"], "value", "≤", 1.0),
        ("policies", f"GNN ModularPolicy {INFERENCE10}", lambda r: r["name"], "value", "≤", 1.0),
        ("vec", VEC_CORES, lambda r: f"{VEC_CORES} ({r['details']['threads']} threads) ÷ one env", "ratio", "≥", 2.0),
        ("vec", VEC_SUBPROC, lambda r: r["name"], "ratio", "≥", 3.0),
        ("vec", ONE_ENV_LIMIT, lambda r: "Track-v0 residual, one env ÷ its physics limit", "ratio", "≥", 0.85),
    ]
    out = ["| figure (work compared) | target | stored run | met? |", "|---|---|---:|---|"]
    for suite, name, label, field, op, target in rows:
        r = recs.get(suite, name)
        x = r[field]
        shown = fmt_ratio(x) if field == "ratio" else fmt_value(x, r["unit"])
        if target is None:
            tgt, met = "none (the like-for-like figure)", "—"
        else:
            digits = 1 if round(target, 1) == target else 2  # 1.0, 0.85
            tgt = f"{op} {target:.{digits}f}" if field == "ratio" else f"{op} {fmt_value(target, r['unit'])}"
            ok = {"≤": x <= target, "≥": x >= target, "<": x < target}[op]
            met = "yes" if ok else "no"
        out.append(f"| {label(r)} | {tgt} | {shown} | {met} |")
    return "\n".join(out) + "\n"


_SIZE = re.compile(r"^inverse dynamics \((\d+) modules\)$")


def _sizes(recs: Records) -> list[int]:
    return sorted(int(m[1]) for r in recs.suite("scaling") if (m := _SIZE.match(r["name"])))


# scaling-table columns: header, record name (n: module count), field
SCALING_COLUMNS = [
    ("terms(), 1 call", f"{FUSED} ({{n}} modules)", "value"),
    ("÷ Pinocchio 3 calls", f"{FUSED} ({{n}} modules)", "ratio"),
    ("our 3 calls ÷ Pinocchio 3 calls", f"{THREE} ({{n}} modules)", "ratio"),
    ("inverse dynamics", "inverse dynamics ({n} modules)", "value"),
    ("÷ pin.rnea", "inverse dynamics ({n} modules)", "ratio"),
    ("Track-v0 env step, residual", "Track-v0 residual env step ({n} modules)", "value"),
    ("÷ Ant-v5 env step", "Track-v0 residual env step ({n} modules)", "ratio"),
    ("÷ Ant-v5, per simulated s", "Track-v0 residual, wall time per simulated second ({n} modules)", "ratio"),
    ("pure RL env step", "Track-v0 pure RL env step ({n} modules)", "value"),
    ("mj_step (pair list)", "mj_step, contact pair list ({n} modules)", "value"),
    ("÷ broadphase", "mj_step, contact pair list ({n} modules)", "ratio"),
]


def _bench_scaling_table(argument: str, recs: Records) -> str:
    sizes = _sizes(recs)
    out = [
        "| modules | " + " | ".join(h for h, _, _ in SCALING_COLUMNS) + " |",
        "|" + "---:|" * (len(SCALING_COLUMNS) + 1),
    ]
    for n in sizes:
        cells = []
        for _, name, field in SCALING_COLUMNS:
            r = recs.get("scaling", name.format(n=n))
            cells.append(fmt_ratio(r["ratio"]) if field == "ratio" else fmt_value(r["value"], r["unit"]))
        out.append(f"| {n} | " + " | ".join(cells) + " |")
    steps = [recs.get("scaling", f"Track-v0 residual env step ({n} modules)") for n in sizes]
    ant = [r["reference_value"] for r in steps]
    d = steps[0]["details"]
    out += [
        "",
        f"All ratios: ours ÷ the reference, ratio < 1: ours faster. Ant-v5's env step, timed beside each "
        f"size: {fmt_number(min(ant))}–{fmt_value(max(ant), 'us')} ({_steps(d, 'reference_')}); a Track-v0 step "
        f"simulates {_steps(d)}.",
    ]
    return "\n".join(out) + "\n"


def _bench_scaling_growth(argument: str, recs: Records) -> str:
    rows = [r for r in recs.suite("scaling") if r["name"].startswith("growth exponent of ")]
    if not rows:
        raise ValueError("bench scaling-growth: no growth exponents in the scaling suite")
    span = rows[0]["name"].rpartition("(")[2].rstrip(")")
    out = [f"| growth exponent, {span} (cost ∝ n^k) | k, ours | k, reference | reference |", "|---|---:|---:|---|"]
    for r in rows:
        label = r["name"].removeprefix("growth exponent of ").rpartition(" (")[0]
        ref = split_reference(r["reference"])[0].removesuffix(" exponent")
        out.append(f"| {label} | {r['value']:.2f} | {r['reference_value']:.2f} | {ref} |")
    return "\n".join(out) + "\n"


def _faster_for(ours: np.ndarray, ref: np.ndarray, lo: int, hi: int) -> str:
    """Where the line ``ours`` (slope, intercept) lies below ``ref`` over n = lo … hi."""
    slope, gap = ours[0] - ref[0], ours[1] - ref[1]  # ours − ref = slope·n + gap
    if slope == 0:
        return f"all n = {lo}…{hi}" if gap < 0 else "none"
    cross = -gap / slope
    if slope < 0:  # ours cheaper above the crossing
        return f"all n = {lo}…{hi}" if cross < lo else ("none" if cross >= hi else f"n > {cross:.1f}")
    return f"all n = {lo}…{hi}" if cross > hi else ("none" if cross <= lo else f"n < {cross:.1f}")


def _bench_scaling_fit(argument: str, recs: Records) -> str:
    sizes = _sizes(recs)
    out = [
        "| cost per call, least-squares line over n modules | ours | reference | ours cheaper for | reference |",
        "|---|---:|---:|---|---|",
    ]
    for label, name in [
        ("`terms()`, M + C + G (1 call)", f"{FUSED} ({{n}} modules)"),
        ("our 3 calls, M + C + G", f"{THREE} ({{n}} modules)"),
        ("`inverse_dynamics`", "inverse dynamics ({n} modules)"),
    ]:
        rs = [recs.get("scaling", name.format(n=n)) for n in sizes]
        ours = np.polyfit(sizes, [r["value"] for r in rs], 1)
        ref = np.polyfit(sizes, [r["reference_value"] for r in rs], 1)
        unit = UNITS.get(rs[0]["unit"], rs[0]["unit"])

        def line(c: np.ndarray, unit: str = unit) -> str:
            return f"{fmt_number(c[1], 2)} {unit} + {fmt_number(c[0], 2)} {unit} × n"

        where = _faster_for(ours, ref, sizes[0], sizes[-1])
        out.append(f"| {label} | {line(ours)} | {line(ref)} | {where} | {split_reference(rs[0]['reference'])[0]} |")
    return "\n".join(out) + "\n"


# bench formats: the argument's first word (else "table")
BENCH_FORMATS: dict[str, Callable[[str, Records], str]] = {
    "table": _bench_table,
    "value": _bench_field("value"),
    "ratio": _bench_field("ratio"),
    "reference": _bench_field("reference"),
    "spread": _bench_field("spread"),
    "headline": _bench_headline,
    "targets": _bench_targets,
    "scaling-table": _bench_scaling_table,
    "scaling-growth": _bench_scaling_growth,
    "scaling-fit": _bench_scaling_fit,
}


def render_bench(argument: str, root: Path) -> str:
    """``bench [FORMAT] ARGUMENT``: figures of the stored run ``docs/benchmarks.json`` (see the module doc)."""
    first, _, rest = argument.partition(" ")
    fmt, arg = (first, rest.strip()) if first in BENCH_FORMATS else ("table", argument)
    try:
        return BENCH_FORMATS[fmt](arg, load_records(root))
    except KeyError as exc:  # a record without a field the format reads (e.g. an old JSON without details)
        raise ValueError(f"bench {fmt}: a record lacks {exc}; rerun m2r bench all --json {BENCH_JSON}") from None


# source kind → renderer(argument, root) -> text, or "module:function" of one; add a kind with one entry
SOURCES: dict[str, Callable[[str, Path], str] | str] = {
    "bench": render_bench,
    "file": render_file,
    "tuned": "m2r_gym.search.tune:render_tuned",
    "gait": "m2r_gym.search.tune:render_gait",
}
