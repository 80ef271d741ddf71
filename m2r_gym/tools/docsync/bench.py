"""``bench [FORMAT] ARGUMENT`` blocks: figures of the stored run ``docs/benchmarks.json``, one format each
(:data:`BENCH_FORMATS`; the argument's first word, default ``table``)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from m2r_gym.tools.bench import fmt_ratio, fmt_value, markdown_row
from m2r_gym.tools.docsync.headline import headline, targets
from m2r_gym.tools.docsync.records import BENCH_JSON, Records, load_records
from m2r_gym.tools.docsync.scaling import scaling_fit, scaling_growth, scaling_table


def _suite_and_names(argument: str) -> tuple[str, list[str]]:
    suite, _, names = argument.partition(":")
    return suite.strip(), [n.strip() for n in names.split(";") if n.strip()]


def table(argument: str, recs: Records) -> str:
    """``SUITE``: the suite's records as a table (without its ``(reference)`` rows); ``SUITE: NAME; NAME``: only
    those records, in that order."""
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


# one number of one record, inline: field → its text
FIELDS: dict[str, Callable[[dict], str]] = {
    "value": lambda r: fmt_value(r["value"], r["unit"]),
    "ratio": lambda r: fmt_ratio(r["ratio"]),
    "reference": lambda r: fmt_value(r["reference_value"], r["unit"]),
    "spread": lambda r: fmt_value(r["spread"], r["unit"], 2),
}


def field(name: str) -> Callable[[str, Records], str]:
    """The format ``NAME SUITE: RECORD``: one field of one record (:data:`FIELDS`)."""

    def one(argument: str, recs: Records) -> str:
        suite, names = _suite_and_names(argument)
        if len(names) != 1:
            raise ValueError(f"bench {name}: expected 'SUITE: NAME' (one record)")
        return FIELDS[name](recs.get(suite, names[0]))

    return one


# bench formats: the argument's first word (else "table")
BENCH_FORMATS: dict[str, Callable[[str, Records], str]] = {
    "table": table,
    **{name: field(name) for name in FIELDS},
    "headline": headline,
    "targets": targets,
    "scaling-table": scaling_table,
    "scaling-growth": scaling_growth,
    "scaling-fit": scaling_fit,
}


def render_bench(argument: str, root: Path) -> str:
    """``bench [FORMAT] ARGUMENT``: figures of the stored run ``docs/benchmarks.json`` (see the package doc)."""
    first, _, rest = argument.partition(" ")
    fmt, arg = (first, rest.strip()) if first in BENCH_FORMATS else ("table", argument)
    try:
        return BENCH_FORMATS[fmt](arg, load_records(root))
    except KeyError as exc:  # a record without a field the format reads (e.g. an old JSON without details)
        raise ValueError(f"bench {fmt}: a record lacks {exc}; rerun m2r bench all --json {BENCH_JSON}") from None
