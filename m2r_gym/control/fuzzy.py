"""Fuzzy basis functions: normalised products of Gaussian memberships on ``x_i = (q_i, q̇_i)``.

With ``n`` Gaussian sets per input the rule base has ``n²`` rules and

    ξ_l(x) = μ_a(q) μ_b(q̇) / Σ_{a,b} μ_a(q) μ_b(q̇),     μ_a(q) = exp(−((q − c_a) / σ)²)

so ``Σ_l ξ_l = 1`` and ``f̂(x | θ) = θᵀ ξ(x)`` is a weighted average of the rule consequents ``θ``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def centres(half_range: float, n_sets: int) -> tuple[np.ndarray, float]:
    """``n_sets`` evenly spaced centres on ``[-half_range, half_range]`` and the width (their spacing)."""
    if n_sets < 2 or not half_range > 0:
        raise ValueError(f"sets, range: expected at least 2 sets on a positive range, got {n_sets}, {half_range}")
    c = np.linspace(-half_range, half_range, n_sets)
    return c, float(c[1] - c[0])


@njit(cache=True, error_model="numpy")
def basis(q: float, qd: float, c_q: np.ndarray, c_qd: np.ndarray, w_q: float, w_qd: float, xi: np.ndarray) -> None:
    """``ξ(q, q̇)`` into ``xi`` (length ``len(c_q)·len(c_qd)``, row-major over (q set, q̇ set)).

    Inputs beyond the outer centres are clipped to them, so the outer rules hold there.
    """
    q = min(max(q, c_q[0]), c_q[-1])
    qd = min(max(qd, c_qd[0]), c_qd[-1])
    total = 0.0
    n_b = c_qd.shape[0]
    for a in range(c_q.shape[0]):
        mu_a = np.exp(-(((q - c_q[a]) / w_q) ** 2))
        for b in range(n_b):
            v = mu_a * np.exp(-(((qd - c_qd[b]) / w_qd) ** 2))
            xi[a * n_b + b] = v
            total += v
    for k in range(xi.shape[0]):
        xi[k] /= total
