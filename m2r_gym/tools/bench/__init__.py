"""Benchmarks: every figure is printed beside a reference measured in the same run (these machines are noisy).

``m2r bench SUITE [--quick] [--json FILE]`` runs one suite (or ``all``); each figure is a record
``name, value, unit, reference, ratio`` (plus ``reference_value``, ``spread`` = IQR of the repeats, and
``suite``; ``details`` where a figure needs them). Every ratio is value ÷ reference; the reference string
says which side of 1 is better (``"…; ratio < 1: ours faster"``). ``docs/benchmarks.json`` is the stored
run that every figure in the docs is rendered from (:mod:`m2r_gym.tools.docsync`). The suites, one module each:

========== ==========================================================================================
build      sample + build + compile an assembly's MuJoCo model vs compiling Ant-v5 (:mod:`.build`)
dynamics   M + C + G (fused; 3 calls vs 3) and inverse dynamics vs Pinocchio and MuJoCo (:mod:`.dynamics`)
envs       the envs vs Ant-v5: steps/s, simulated s/s, per physics step; reset (:mod:`.envs`)
scaling    cost per dynamics call and per env step for n = 2 … 16 modules, growth order (:mod:`.scaling`)
vec        M2rVectorEnv (threads), 1 and 2 worker processes vs one in-process env; its physics limit (:mod:`.vec`)
memory     RSS per env vs Ant-v5, RSS growth over 10 000 resets (:mod:`.memory`)
policies   inference per agent step at 10 modules: Transformer, GNN and MLP policies vs 1 ms (:mod:`.policies`)
startup    import m2r_gym, the first Track-v0 step: cold (empty numba cache), warm; vs import mujoco (:mod:`.startup`)
warp       Track-v0's physics for W worlds on a Warp device vs one CPU core; only when named (:mod:`.warp`)
========== ==========================================================================================
"""

from __future__ import annotations

import importlib
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from m2r_gym.util.extras import require
from m2r_gym.util.timing import record, rss_mb, timeit

__all__ = ["SUITES", "markdown_table", "record", "rss_mb", "run", "timeit"]


# suite → (module of m2r_gym.tools.bench, its function, full-run kwargs, --quick kwargs); imported when run
SUITES: dict[str, tuple[str, str, dict[str, Any], dict[str, Any]]] = {
    "build": ("build", "bench_build", {}, {"repeats": 20}),
    "dynamics": ("dynamics", "bench_dynamics", {}, {"repeats": 5}),
    "envs": ("envs", "bench_envs", {}, {"repeats": 2, "steps": 300}),
    "scaling": ("scaling", "bench_scaling", {}, {"sizes": (2, 6, 16), "repeats": 3, "env_steps": 100}),
    "vec": ("vec", "bench_vec", {}, {"repeats": 1, "steps": 100}),
    "memory": ("memory", "bench_memory", {}, {"count": 3, "resets": 300}),
    "policies": ("policies", "bench_policies", {}, {"repeats": 3, "inner": 10}),
    "startup": ("startup", "bench_startup", {}, {"repeats": 2, "cold_repeats": 1}),
    "warp": ("warp", "bench_warp", {}, {"worlds": (1, 64), "env_steps": 5, "repeats": 1}),
}
#: suites that ``all`` leaves out: the MuJoCo Warp prototype's, meant for a GPU (docs/warp.md)
NOT_IN_ALL = frozenset({"warp"})
#: suite → the optional libraries it measures against or with (:data:`m2r_gym.util.extras.INSTALLS`), checked
#: before any suite runs
NEEDS: dict[str, tuple[str, ...]] = {
    "dynamics": ("pinocchio",),
    "vec": ("stable_baselines3",),
    "policies": ("stable_baselines3", "torch"),
    "warp": ("mujoco_warp",),
}


def run(
    suite: str,
    quick: bool = False,
    json_path: str | Path | None = None,
    plot: str | Path | None = None,
    sizes: tuple[int, ...] | None = None,
    markdown_path: str | Path | None = None,
    baseline: str | Path | None = None,
    update: str | Path | None = None,
    device: str | None = None,
    worlds: tuple[int, ...] | None = None,
) -> list[dict[str, Any]]:
    """Run one suite (or ``"all"``), print each figure with its ratio, optionally write the records as JSON
    and as a markdown table.

    ``plot`` is where the scaling suite draws its cost-vs-modules figure; ``sizes`` overrides its module counts.
    ``baseline``: a JSON file of an earlier run (e.g. ``docs/benchmarks.json``) whose ratios are printed
    beside this run's, figure by figure. ``update``: a JSON file of records whose records of the suites
    run here are replaced by this run's (the others kept, in order): re-measuring one suite of a stored run.
    ``device`` (a Warp device, ``"cuda:0"``) and ``worlds`` (world counts) are the warp suite's.
    """
    if suite not in (*SUITES, "all"):
        raise ValueError(f"suite: expected one of {[*SUITES, 'all']}, got {suite!r}")
    if sizes is not None and (not sizes or min(sizes) < 1):
        raise ValueError(f"sizes: expected module counts ≥ 1, got {list(sizes)}")
    if worlds is not None and (not worlds or min(worlds) < 1):
        raise ValueError(f"worlds: expected world counts ≥ 1, got {list(worlds)}")
    stored = {}
    if baseline is not None:
        try:
            stored = {(r["suite"], r["name"]): r["ratio"] for r in json.loads(Path(baseline).read_text())}
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"baseline: cannot read benchmark records from {baseline}: {exc}") from None
    names = tuple(s for s in SUITES if s not in NOT_IN_ALL) if suite == "all" else (suite,)
    for name in names:
        for module in NEEDS.get(name, ()):
            require(module, f"bench {name}")
    records: list[dict[str, Any]] = []
    for name in names:
        module, function, full, fast = SUITES[name]
        fn: Callable[..., list[dict[str, Any]]] = getattr(
            importlib.import_module(f"m2r_gym.tools.bench.{module}"), function
        )
        kwargs = dict(fast if quick else full)
        if name == "scaling":
            kwargs["plot"] = plot
            if sizes is not None:
                kwargs["sizes"] = tuple(sizes)
        if name == "warp":
            kwargs["device"] = device
            if worlds is not None:
                kwargs["worlds"] = tuple(worlds)
        suite_records = fn(**kwargs)
        for r in suite_records:
            r["suite"] = name
        records += suite_records
        print(f"\n[{name}]\n{text_table(suite_records, stored)}", end="")
    if json_path is not None:
        Path(json_path).write_text(json.dumps(records, indent=2))
    if update is not None:
        kept = [r for r in json.loads(Path(update).read_text()) if r["suite"] not in {r["suite"] for r in records}]
        Path(update).write_text(json.dumps(_in_suite_order(kept + records), indent=2))
    if markdown_path is not None:
        Path(markdown_path).write_text(markdown_table(records))
    return records


def _in_suite_order(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Records grouped by suite in :data:`SUITES` order, each suite's records in their own order."""
    order = {name: i for i, name in enumerate(SUITES)}
    return sorted(records, key=lambda r: order.get(r["suite"], len(order)))  # a stable sort


UNITS = {"us": "µs", "-": ""}  # how a record's unit is printed


def fmt_number(x: float, digits: int = 3) -> str:
    """``x`` to ``digits`` significant digits, thousands set off by a space: ``5 741``, ``2.15``, ``0.406``."""
    if not math.isfinite(x):
        return str(x)
    if x == 0:
        return "0"
    decimals = max(digits - 1 - math.floor(math.log10(abs(x))), 0)
    return f"{x:,.{decimals}f}".replace(",", " ")


def fmt_value(x: float, unit: str, digits: int = 3) -> str:
    """A number with its unit as printed in the docs: ``2.15 µs``, ``5 741 steps/s``."""
    shown = UNITS.get(unit, unit)
    return f"{fmt_number(x, digits)} {shown}".rstrip()


def fmt_ratio(x: float) -> str:
    """A ratio: two decimals (``0.72``), two significant digits below 0.1 (``0.035``)."""
    return f"{x:.2f}" if not math.isfinite(x) or abs(x) >= 0.1 else fmt_number(x, 2)


def split_reference(reference: str) -> tuple[str, str]:
    """``"Pinocchio rnea; ratio < 1: ours faster"`` → ``("Pinocchio rnea", "< 1: ours faster")``."""
    what, sep, direction = reference.rpartition("; ratio ")
    return (what, direction) if sep else (reference, "")


def reference_text(r: dict[str, Any]) -> str:
    """A record's reference and its value: ``"Pinocchio rnea: 1.20 µs"``, ``"… steps/s: 4 736"`` (the unit
    not repeated)."""
    what = split_reference(r["reference"])[0]
    shown = UNITS.get(r["unit"], r["unit"])
    ref_value = fmt_number(r["reference_value"]) if what.endswith(shown) else fmt_value(r["reference_value"], r["unit"])
    return f"{what}: {ref_value}"


def text_table(records: list[dict[str, Any]], stored: dict[tuple[str, str], float] | None = None) -> str:
    """One suite's records as aligned text columns: figure, median, IQR (both with units), ratio = median ÷
    the reference measured in the same run, which side of 1 is better (``< 1: ours faster``), [the ``stored``
    run's ratio,] the reference and its median."""
    stored = stored or {}
    head = ["figure", "median", "IQR", "ratio", "ratio means", *(["stored"] if stored else []), "reference: its median"]
    rows = []
    for r in records:
        direction = split_reference(r["reference"])[1]
        key = (r["suite"], r["name"])  # names repeat across suites (the scaling suite re-measures 6 modules)
        old = [f"{stored[key]:.2f}" if key in stored else ""] if stored else []
        spread = fmt_value(r["spread"], r["unit"]) if r["spread"] else ""
        rows.append([r["name"], fmt_value(r["value"], r["unit"]), spread, fmt_ratio(r["ratio"]), direction, *old,
                     reference_text(r)])  # fmt: skip
    widths = [max(len(row[i]) for row in [head, *rows]) for i in range(len(head) - 1)]
    right = {1, 2, 3, *([5] if stored else [])}  # numbers right-aligned

    def line(row: list[str]) -> str:
        cells = [
            c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(row[:-1], widths, strict=True))
        ]
        return "  ".join([*cells, row[-1]])

    lines = [line(row) for row in [head, *rows]]
    return "\n".join(lines) + "\nratio = median ÷ the reference's median, both measured in this run\n"


def markdown_row(r: dict[str, Any], suite_column: bool = True) -> str:
    """One record as a markdown table row (see :func:`markdown_table`)."""
    value = fmt_value(r["value"], r["unit"]) + (f" ({fmt_number(r['spread'], 2)})" if r["spread"] else "")
    direction = split_reference(r["reference"])[1]
    ratio = fmt_ratio(r["ratio"]) + (f" ({direction})" if direction else "")
    cells = [r.get("suite", "")] if suite_column else []
    cells += [r["name"], value, reference_text(r), ratio]
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def markdown_table(records: list[dict[str, Any]], suite_column: bool = True) -> str:
    """The records as one markdown table: [suite,] figure, median (IQR), reference (same run), ratio.

    The ratio is value ÷ reference; its direction (e.g. ``< 1: ours faster``), where the reference string
    states it after ``"; ratio "``, is printed beside it.
    """
    head = ["figure", "median (IQR)", "reference, same run", "ratio (value ÷ reference)"]
    align = ["---", "---:", "---", "---:"]
    if suite_column:
        head, align = ["suite", *head], ["---", *align]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(align) + "|"]
    lines += [markdown_row(r, suite_column) for r in records]
    return "\n".join(lines) + "\n"
