"""Timing and memory helpers shared by the benchmark suites: every figure is a record with a reference."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


def timeit(fn: Callable[[], Any], repeats: int, warmup: int = 3, inner: int = 1) -> np.ndarray:
    """Seconds per call, for each of ``repeats`` batches of ``inner`` calls (batches hide the timer's cost)."""
    for _ in range(warmup):
        fn()
    out = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        out[i] = (time.perf_counter() - t0) / inner
    return out


def timeit_interleaved(
    fns: dict[str, Callable[[], Any]], repeats: int, warmup: int = 3, inner: int = 1
) -> dict[str, np.ndarray]:
    """:func:`timeit` of several functions, their batches interleaved (batch i of each, then batch i + 1 …),
    so that a burst of load on a shared machine hits every function alike and their ratios stay fair.
    """
    for fn in fns.values():
        for _ in range(warmup):
            fn()
    out = {name: np.empty(repeats) for name in fns}
    for i in range(repeats):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            for _ in range(inner):
                fn()
            out[name][i] = (time.perf_counter() - t0) / inner
    return out


def iqr(x: np.ndarray | list[float]) -> float:
    """Interquartile range: the spread reported beside every median."""
    q1, q3 = np.percentile(np.asarray(x, float), [25, 75])
    return float(q3 - q1)


# Every ratio is value ÷ reference; the reference string says which way is better, after "; ".
LOWER_IS_FASTER = "ratio < 1: ours faster"
HIGHER_IS_FASTER = "ratio > 1: ours faster"

# M + C + G figures (dynamics and scaling suites; the docs select them by these names + " (n modules)")
PIN_MCG = "Pinocchio crba+computeCoriolisMatrix+computeGeneralizedGravity (3 calls)"
PIN_ALL = "Pinocchio computeAllTerms+computeCoriolisMatrix (2 calls)"
FUSED = "M+C+G, fused terms() (1 call) vs Pinocchio's cheapest (3 calls)"
THREE = "M+C+G, 3 calls vs 3 calls"


def record(
    name: str,
    value: float,
    unit: str,
    reference: str,
    ref_value: float,
    spread: float,
    details: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """One benchmark figure: ``name, value, unit, reference, ratio`` (value ÷ reference) and its spread.

    ``details``: optional facts about the work timed (e.g. an env's ``dt`` and physics steps per env step),
    stored under ``"details"`` for the docs to quote.
    """
    out = {
        "name": name,
        "value": float(value),
        "unit": unit,
        "reference": reference,
        "reference_value": float(ref_value),
        "ratio": float(value) / ref_value if ref_value else float("nan"),
        "spread": float(spread),
    }
    if details:
        out["details"] = dict(details)
    return out


def median_record(
    name: str,
    samples: np.ndarray | list[float],
    unit: str,
    reference: str,
    ref_samples: np.ndarray | list[float],
    details: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """:func:`record` of the medians of ``samples`` and ``ref_samples``, with the IQR of ``samples``."""
    median, ref = float(np.median(samples)), float(np.median(ref_samples))
    return record(name, median, unit, reference, ref, iqr(samples), details)


def compile_ant_ms(repeats: int) -> np.ndarray:
    """Milliseconds per compile of Gymnasium's ``Ant-v5`` XML: the reference for building and resetting."""
    import mujoco
    from gymnasium.envs.mujoco import ant_v5

    ant_xml = str(Path(ant_v5.__file__).parent / "assets" / "ant.xml")
    return timeit(lambda: mujoco.MjModel.from_xml_path(ant_xml), repeats) * 1e3


def env_steps_per_second(env, steps: int, seed: int = 0) -> float:
    """Env steps per second of ``env`` with zero actions (resets included when episodes end)."""
    env.reset(seed=seed)
    action = np.zeros(env.action_space.shape, env.action_space.dtype)

    def run(n: int) -> None:
        for _ in range(n):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()

    run(20)  # warm up (JIT caches, first allocations)
    t0 = time.perf_counter()
    run(steps)
    return steps / (time.perf_counter() - t0)


def rss_mb() -> float:
    """Resident set size of this process [MB] (Linux ``/proc``; NaN elsewhere)."""
    if not Path("/proc/self/status").exists():
        return float("nan")
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")
