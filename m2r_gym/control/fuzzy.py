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
def basis(q, qd, c_q, c_qd, w_q, w_qd, xi, mu) -> None:
    """``ξ(q, q̇)`` into ``xi`` (length ``len(c_q)·len(c_qd)``, row-major over (q set, q̇ set)).

    Inputs beyond the outer centres are clipped to them, so the outer rules hold there. ``mu`` is scratch
    of length ``len(c_q) + len(c_qd)``: the memberships factorise, so only ``n_a + n_b`` exponentials.
    """
    n_a, n_b = c_q.shape[0], c_qd.shape[0]
    q = min(max(q, c_q[0]), c_q[n_a - 1])
    qd = min(max(qd, c_qd[0]), c_qd[n_b - 1])
    sum_a = sum_b = 0.0
    for a in range(n_a):
        mu[a] = np.exp(-(((q - c_q[a]) / w_q) ** 2))
        sum_a += mu[a]
    for b in range(n_b):
        mu[n_a + b] = np.exp(-(((qd - c_qd[b]) / w_qd) ** 2))
        sum_b += mu[n_a + b]
    norm = 1.0 / (sum_a * sum_b)
    for a in range(n_a):
        for b in range(n_b):
            xi[a * n_b + b] = mu[a] * mu[n_a + b] * norm
