"""``bench scaling-table``, ``scaling-growth``, ``scaling-fit``: the scaling suite by module count, its growth
exponents, and a straight line (fixed + per-module cost) through it."""

from __future__ import annotations

import re

import numpy as np

from m2r_gym.tools.bench import UNITS, fmt_number, fmt_ratio, fmt_value, split_reference
from m2r_gym.tools.docsync.records import Records, steps_text
from m2r_gym.util.timing import FUSED, THREE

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


def _scaling_row(n: int, recs: Records) -> str:
    cells = []
    for _, name, field in SCALING_COLUMNS:
        r = recs.get("scaling", name.format(n=n))
        cells.append(fmt_ratio(r["ratio"]) if field == "ratio" else fmt_value(r["value"], r["unit"]))
    return f"| {n} | " + " | ".join(cells) + " |"


def scaling_table(argument: str, recs: Records) -> str:
    """``bench scaling-table``: :data:`SCALING_COLUMNS` by module count, then what the env steps simulate."""
    sizes = _sizes(recs)
    out = [
        "| modules | " + " | ".join(h for h, _, _ in SCALING_COLUMNS) + " |",
        "|" + "---:|" * (len(SCALING_COLUMNS) + 1),
        *(_scaling_row(n, recs) for n in sizes),
    ]
    steps = [recs.get("scaling", f"Track-v0 residual env step ({n} modules)") for n in sizes]
    ant = [r["reference_value"] for r in steps]
    d = steps[0]["details"]
    out += [
        "",
        f"All ratios: ours ÷ the reference, ratio < 1: ours faster. Ant-v5's env step, timed beside each "
        f"size: {fmt_number(min(ant))}–{fmt_value(max(ant), 'us')} ({steps_text(d, 'reference_')}); a Track-v0 "
        f"step simulates {steps_text(d)}.",
    ]
    return "\n".join(out) + "\n"


def scaling_growth(argument: str, recs: Records) -> str:
    """``bench scaling-growth``: the growth exponents of the scaling suite, ours beside the reference's."""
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


# scaling-fit rows: label, record name (n: module count)
FITS = [
    ("`terms()`, M + C + G (1 call)", f"{FUSED} ({{n}} modules)"),
    ("our 3 calls, M + C + G", f"{THREE} ({{n}} modules)"),
    ("`inverse_dynamics`", "inverse dynamics ({n} modules)"),
]


def _fit_row(label: str, name: str, sizes: list[int], recs: Records) -> str:
    rs = [recs.get("scaling", name.format(n=n)) for n in sizes]
    ours = np.polyfit(sizes, [r["value"] for r in rs], 1)
    ref = np.polyfit(sizes, [r["reference_value"] for r in rs], 1)
    unit = UNITS.get(rs[0]["unit"], rs[0]["unit"])

    def line(c: np.ndarray) -> str:
        return f"{fmt_number(c[1], 2)} {unit} + {fmt_number(c[0], 2)} {unit} × n"

    where = _faster_for(ours, ref, sizes[0], sizes[-1])
    return f"| {label} | {line(ours)} | {line(ref)} | {where} | {split_reference(rs[0]['reference'])[0]} |"


def scaling_fit(argument: str, recs: Records) -> str:
    """``bench scaling-fit``: a least-squares line (fixed + per-module cost) through each of :data:`FITS`."""
    sizes = _sizes(recs)
    out = [
        "| cost per call, least-squares line over n modules | ours | reference | ours cheaper for | reference |",
        "|---|---:|---:|---|---|",
        *(_fit_row(label, name, sizes, recs) for label, name in FITS),
    ]
    return "\n".join(out) + "\n"
