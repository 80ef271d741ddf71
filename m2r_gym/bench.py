"""Benchmarks: each figure is printed beside a reference measured in the same run (machines are noisy)."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from m2r_gym.model import build_mjspec
from m2r_gym.sampling import sample_assembly


def timeit(fn: Callable[[], Any], repeats: int, warmup: int = 3) -> np.ndarray:
    """Wall time of each of ``repeats`` calls, in seconds."""
    for _ in range(warmup):
        fn()
    out = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t0
    return out


def record(name: str, value: float, unit: str, reference: str, ref_value: float, spread: float) -> dict[str, Any]:
    """One benchmark figure: ``name, value, unit, reference, ratio`` (value ÷ reference) and its spread."""
    return {
        "name": name,
        "value": value,
        "unit": unit,
        "reference": reference,
        "ratio": value / ref_value if ref_value else float("nan"),
        "spread": spread,
    }


def _iqr(x: np.ndarray) -> float:
    q1, q3 = np.percentile(x, [25, 75])
    return float(q3 - q1)


def bench_build(n_modules: int = 6, repeats: int = 200, seed: int = 0) -> list[dict[str, Any]]:
    """Median time of sample + ``build_mjspec`` + compile, against compiling Gymnasium's ``Ant-v5`` XML."""
    from gymnasium.envs.mujoco import ant_v5

    ant_xml = Path(ant_v5.__file__).parent / "assets" / "ant.xml"
    rng = np.random.default_rng(seed)

    def ours() -> None:
        build_mjspec(sample_assembly(rng, n_modules=n_modules)).compile()

    t_ours = timeit(ours, repeats)
    t_sample = timeit(lambda: sample_assembly(rng, n_modules=n_modules), repeats)
    t_ant = timeit(lambda: mujoco.MjModel.from_xml_path(str(ant_xml)), repeats)
    ref = float(np.median(t_ant)) * 1e3
    return [
        record(f"sample+build+compile ({n_modules} modules)", float(np.median(t_ours)) * 1e3, "ms",
               "compile Ant-v5 XML", ref, _iqr(t_ours) * 1e3),
        record(f"sample only ({n_modules} modules)", float(np.median(t_sample)) * 1e3, "ms",
               "compile Ant-v5 XML", ref, _iqr(t_sample) * 1e3),
        record("compile Ant-v5 XML (reference)", ref, "ms", "compile Ant-v5 XML", ref, _iqr(t_ant) * 1e3),
    ]  # fmt: skip


SUITES: dict[str, Callable[..., list[dict[str, Any]]]] = {"build": bench_build}


def run(suite: str, quick: bool = False, json_path: str | Path | None = None) -> list[dict[str, Any]]:
    """Run one suite, print a table, and optionally write the JSON records."""
    if suite not in SUITES:
        raise ValueError(f"suite: expected one of {sorted(SUITES)}, got {suite!r}")
    records = SUITES[suite](repeats=20 if quick else 200)
    print(f"{'figure':48s} {'median':>10s} {'IQR':>8s}  {'ratio':>7s}  reference")
    for r in records:
        print(
            f"{r['name']:48s} {r['value']:8.3f} {r['unit']:2s} {r['spread']:8.3f}  {r['ratio']:7.2f}  {r['reference']}"
        )
    if json_path is not None:
        Path(json_path).write_text(json.dumps(records, indent=2))
    return records
