"""Intelligent Trial and Error (Cully et al., Nature 2015) over the expert library: a Gaussian process over the
repertoire's gaits, its prior mean the repertoire's own performance, one trial per step chosen by UCB.

The repertoire is the library's gaits of the assembly's module count, moved onto the assembly
(:func:`~m2r_gym.search.trials.repertoire_for`), each with its *prior*: the speed its search reached on its own
assembly, scaled by how much of it the trials so far kept (``s``: least squares of the observed speeds on the
priors, 1 before any trial). The GP models the trial speeds minus that prior with a Matérn 5/2 kernel over the
gaits' points in the per-module unit box; the next trial is the untried gait of largest ``μ + κ σ``. The
hyperparameters are set beforehand, not fitted: :data:`LENGTH_SCALE` per unit-box dimension (scaled by the
square root of the dimension), :data:`SIGNAL` and :data:`NOISE` [m/s] from the spread of the library's speeds
and of one gait's speed over episodes, :data:`KAPPA`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from m2r_gym.control.cpg import ModuleGait

LENGTH_SCALE = 0.3  #: the kernel's length scale per √dimension of the unit box
SIGNAL = 0.1  #: [m/s] the prior's standard deviation of a gait's speed about its prior mean
NOISE = 0.03  #: [m/s] one trial's noise: a gait's speed varies this much between episodes
KAPPA = 1.0  #: UCB's exploration weight


def matern52(a: np.ndarray, b: np.ndarray, length: float, signal: float) -> np.ndarray:
    """The Matérn 5/2 kernel ``σ² (1 + √5 r/ℓ + 5 r²/(3ℓ²)) exp(−√5 r/ℓ)`` between the rows of ``a`` and ``b``."""
    r = np.sqrt(np.maximum(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1), 0.0)) / length
    return signal**2 * (1 + np.sqrt(5) * r + 5 * r**2 / 3) * np.exp(-np.sqrt(5) * r)


def posterior(x: np.ndarray, observed: np.ndarray, residuals: np.ndarray, length: float, signal: float = SIGNAL,
              noise: float = NOISE) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The GP's posterior mean and standard deviation at the rows of ``x`` of the residuals (observed speed −
    prior mean) seen at the rows of ``observed``; zero prior mean for the residuals."""
    prior_var = np.full(len(x), signal**2)
    if len(observed) == 0:
        return np.zeros(len(x)), np.sqrt(prior_var)
    k = matern52(observed, observed, length, signal) + noise**2 * np.eye(len(observed))
    ks = matern52(x, observed, length, signal)
    chol = np.linalg.cholesky(k)
    alpha = np.linalg.solve(chol.T, np.linalg.solve(chol, residuals))
    v = np.linalg.solve(chol, ks.T)
    return ks @ alpha, np.sqrt(np.maximum(prior_var - (v**2).sum(0), 0.0))


def prior_scale(priors: np.ndarray, speeds: np.ndarray) -> float:
    """The least-squares scale of the priors onto the observed speeds (1 before any trial or for zero priors)."""
    denom = float(priors @ priors)
    return float(priors @ speeds) / denom if len(priors) and denom > 0 else 1.0


def ite(gaits: Sequence[ModuleGait], priors: Sequence[float], points: np.ndarray):
    """The proposer of IT&E over ``gaits`` (their ``priors`` [m/s] and unit-box ``points``): a generator that
    yields the next gait to try and is sent its trial's speed; it never tries a gait twice."""
    priors, untried = np.asarray(priors, float), list(range(len(gaits)))
    length = LENGTH_SCALE * np.sqrt(points.shape[1]) if len(points) else 1.0
    tried: list[int] = []
    speeds: list[float] = []
    while untried:
        scale = prior_scale(priors[tried], np.asarray(speeds))
        mean, sd = posterior(points[untried], points[tried], np.asarray(speeds) - scale * priors[tried], length)
        pick = untried[int(np.argmax(scale * priors[untried] + mean + KAPPA * sd))]
        speeds.append((yield gaits[pick]))
        tried.append(pick)
        untried.remove(pick)
