"""The stored benchmark run the ``bench`` blocks quote (``docs/benchmarks.json``): its records by suite and name."""

from __future__ import annotations

import fnmatch
import json
from pathlib import Path
from typing import Any

from m2r_gym.tools.bench import fmt_ratio

BENCH_JSON = "docs/benchmarks.json"


class Records:
    """The stored run's records by suite and name (exact, or a glob that matches exactly one)."""

    def __init__(self, records: list[dict[str, Any]], origin: str = BENCH_JSON):
        self.records, self.origin = records, origin

    def suite(self, suite: str) -> list[dict[str, Any]]:
        """The records of ``suite``, in their stored order (``ValueError`` for a suite the run lacks)."""
        rows = [r for r in self.records if r.get("suite") == suite]
        if not rows:
            suites = sorted({r.get("suite", "") for r in self.records})
            raise ValueError(f"bench: no suite {suite!r} in {self.origin} (suites: {suites})")
        return rows

    def get(self, suite: str, name: str) -> dict[str, Any]:
        """The one record of ``suite`` named ``name`` (exactly, or else the one that the glob ``name`` matches)."""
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


def bold_ratio(r: dict[str, Any]) -> str:
    """A record's ratio in bold with a times sign: ``**0.42×**``."""
    return f"**{fmt_ratio(r['ratio'])}×**"


def steps_text(d: dict[str, Any], prefix: str = "") -> str:
    """``"20 ms in 20 steps of 1 ms"`` from a record's details (``prefix="reference_"``: its reference's)."""
    dt, n, h = d[f"{prefix}env_dt"], d[f"{prefix}physics_steps"], d[f"{prefix}physics_dt"]
    return f"{dt * 1e3:g} ms in {n} steps of {h * 1e3:g} ms"
