"""Statistics over held-out assemblies: aggregate errors, gains and profiles with stratified bootstrap CIs.

Design
------
* **The assembly is the unit.** ``m2r compare`` runs every method on the same held-out assemblies, a few episodes
  each. Episodes of one assembly are not independent samples, so they are nested: an assembly's score is the mean
  of its episodes' RMS tracking errors (rad, lower is better), and all uncertainty is over assemblies.
* **Strata are module counts.** Assemblies are drawn in equal numbers per module count. The bootstrap resamples
  assemblies *within* each stratum, so every replicate keeps the design's mix of module counts. In rliable's terms
  (Agarwal et al. 2021) a stratum is a "task" (column) and its assemblies are the "runs" (rows).
* **Gains are paired.** All methods see the same assemblies, so a gain ``1 - err(method)/err(reference)`` is
  bootstrapped with the *same* resampled assemblies for both methods: assembly difficulty cancels, and the CI
  reflects only how the methods differ.
* **Percentile CIs** from ``rliable.library.StratifiedBootstrap`` (default 95 %), with rliable's IQM and mean.

rliable (the ``eval`` extra) is imported on first use, through :func:`rliable`. rliable 1.x draws its resampling
indices from numpy's *global* legacy RNG (``np.random.choice``) and ignores the ``random_state`` it is given, so
each bootstrap here runs under a scoped global seed that is restored afterwards; results are deterministic for a
given ``seed`` and independent of which other methods are summarised.

Reference: R. Agarwal, M. Schwarzer, P. S. Castro, A. Courville, M. G. Bellemare, "Deep Reinforcement Learning at
the Edge of the Statistical Precipice", NeurIPS 2021 (the ``rliable`` library).
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from m2r_gym.util.extras import require

__all__ = ["Estimate", "aggregate_iqm", "gains", "normalised_scores", "per_stratum", "performance_profiles", "rliable",
           "score_matrix", "summarize"]  # fmt: skip


def rliable() -> tuple[ModuleType, ModuleType]:
    """rliable's ``library`` and ``metrics`` modules, or a :class:`~m2r_gym.util.extras.MissingExtra` naming the
    ``eval`` extra (``m2r compare`` calls it before any episode, so a missing extra fails at once)."""
    return require("rliable.library", "statistics"), require("rliable.metrics", "statistics")


@dataclass(frozen=True)
class Estimate:
    """A point value with its bootstrap confidence interval."""

    value: float
    ci_low: float
    ci_high: float


def score_matrix(errors: np.ndarray, strata: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-assembly scores arranged for rliable: ``(matrix (per_stratum, n_strata), sorted stratum labels)``.

    ``errors`` is ``(n_assemblies, n_episodes)``; an assembly's score is its mean over episodes. Column ``j`` holds
    the assemblies of stratum ``labels[j]`` in their order of appearance. Raises ValueError on a shape mismatch,
    non-finite or empty input, or strata of unequal size (the stratified bootstrap needs a rectangular matrix).
    """
    errors = np.asarray(errors, dtype=float)
    strata = np.asarray(strata)
    if errors.ndim != 2:
        raise ValueError(f"errors: expected shape (n_assemblies, n_episodes), got {errors.shape}")
    if errors.size == 0:
        raise ValueError(f"errors: empty array of shape {errors.shape}")
    if not np.all(np.isfinite(errors)):
        raise ValueError("errors: contains NaN or inf")
    if strata.ndim != 1 or not np.issubdtype(strata.dtype, np.integer):
        raise ValueError(f"strata: expected a 1-D integer array, got dtype {strata.dtype} and shape {strata.shape}")
    if len(strata) != len(errors):
        raise ValueError(f"strata: {len(strata)} labels for {len(errors)} assemblies in errors")
    labels, counts = np.unique(strata, return_counts=True)
    if np.any(counts != counts[0]):
        sizes = ", ".join(f"{lab}: {c}" for lab, c in zip(labels, counts, strict=True))
        raise ValueError(f"strata: unequal stratum sizes ({sizes})")
    scores = errors.mean(axis=1)
    matrix = np.stack([scores[strata == lab] for lab in labels], axis=1)
    return matrix, labels


def summarize(
    errors: dict[str, np.ndarray], strata: np.ndarray, reps: int = 2000, seed: int = 0, confidence: float = 0.95
) -> dict[str, dict[str, Estimate]]:
    """Per method: ``{"mean", "iqm", "median"}`` of per-assembly errors, each with a stratified bootstrap CI.

    The IQM (25 % trimmed mean, rliable's recommended aggregate) is robust to a few failing assemblies; the mean is
    what gains are built on; the median is reported for completeness. All three are over assemblies (not strata).
    """
    matrices = _matrices(errors, strata)
    _check_bootstrap_args(reps, confidence)
    metrics = rliable()[1]

    def stats(m: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_mean(m), metrics.aggregate_iqm(m), np.median(m)])

    out = {}
    for name, m in matrices.items():
        point, ci = _bootstrap(stats, (m,), reps, seed, confidence)
        out[name] = {
            key: Estimate(*_floats(point[i], ci[0, i], ci[1, i])) for i, key in enumerate(("mean", "iqm", "median"))
        }
    return out


def gains(
    errors: dict[str, np.ndarray],
    strata: np.ndarray,
    pairs: list[tuple[str, str]],
    reps: int = 2000,
    seed: int = 0,
    confidence: float = 0.95,
    higher_is_better: bool = False,
) -> list[dict]:
    """Relative error reduction of each ``(method, reference)`` pair, with a paired stratified bootstrap CI.

    ``gain_mean = 1 - mean_err(method) / mean_err(reference)`` (positive: the method is better). Both methods are
    resampled with the same assemblies, so the CI measures the difference between methods, not assembly
    difficulty. ``gain_iqm`` is the same ratio of IQMs, as a point value only. For a score where higher is
    better (a speed) ``higher_is_better=True`` gives ``gain = mean(method) / mean(reference) - 1`` instead.
    """
    sign = -1.0 if higher_is_better else 1.0
    matrices = _matrices(errors, strata)
    _check_bootstrap_args(reps, confidence)
    metrics = rliable()[1]
    rows = []
    for method, reference in pairs:
        for name in (method, reference):
            if name not in matrices:
                raise ValueError(f"pairs: unknown method {name!r} (known: {', '.join(matrices)})")
        m, r = matrices[method], matrices[reference]
        if metrics.aggregate_mean(r) <= 0:
            raise ValueError(f"method {reference!r}: mean score must be > 0 to serve as a reference")

        def gain(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            return np.array([sign * (1.0 - metrics.aggregate_mean(a) / metrics.aggregate_mean(b))])

        point, ci = _bootstrap(gain, (m, r), reps, seed, confidence)
        gain_mean, ci_low, ci_high = _floats(point[0], ci[0, 0], ci[1, 0])
        rows.append(
            {
                "method": method,
                "reference": reference,
                "gain_mean": gain_mean,
                "ci_low": ci_low,
                "ci_high": ci_high,
                "gain_iqm": _iqm_gain(m, r, sign),
            }
        )
    return rows


def _normalised(m: np.ndarray, b: np.ndarray, o: np.ndarray, log: bool, sign: float) -> float:
    """``(A(m) − A(b)) / (A(o) − A(b))`` for a higher-is-better score (``sign`` +1), with ``A`` the mean over
    assemblies of the score or (``log``) of its log10; a lower-is-better one (``sign`` −1) flips both signs."""
    den = sign * (_anchor(o, log) - _anchor(b, log))
    return sign * (_anchor(m, log) - _anchor(b, log)) / den if den != 0 else float("nan")


def _anchor(x: np.ndarray, log: bool) -> float:
    """``A``: the mean over assemblies of the per-assembly score, or of its log10."""
    return float(np.mean(np.log10(x) if log else x))


def normalised_scores(
    scores: dict[str, np.ndarray],
    strata: np.ndarray,
    baseline: str,
    oracle: str,
    log: bool = False,
    higher_is_better: bool = False,
    reps: int = 2000,
    seed: int = 0,
    confidence: float = 0.95,
) -> tuple[Estimate, dict[str, Estimate]]:
    """Every method's score on the scale 0 = ``baseline``, 1 = ``oracle``, with a paired stratified bootstrap CI
    (the same resampled assemblies for the method and both anchors); and the headroom, ``A(oracle) − A(baseline)``
    with its CI (``A``: the mean over assemblies of the per-assembly score, of its log10 with ``log``; for a
    lower-is-better score, ``A(baseline) − A(oracle)``). A score above 1 beats the oracle; below 0, the baseline
    does better. Where the headroom's CI includes 0 the scale is not defined: the caller reports raw numbers."""
    sign = 1.0 if higher_is_better else -1.0
    matrices = _matrices(scores, strata)
    _check_bootstrap_args(reps, confidence)
    for name in (baseline, oracle):
        if name not in matrices:
            raise ValueError(f"{name!r}: not among the methods ({', '.join(matrices)})")
    if log and any(np.any(m <= 0) for m in matrices.values()):
        raise ValueError("log: every per-assembly score must be > 0")
    b, o = matrices[baseline], matrices[oracle]
    point, ci = _bootstrap(lambda bb, oo: np.array([sign * (_anchor(oo, log) - _anchor(bb, log))]), (b, o), reps, seed,
                           confidence)  # fmt: skip
    headroom = Estimate(*_floats(point[0], ci[0, 0], ci[1, 0]))
    out = {}
    for name, m in matrices.items():
        point, ci = _bootstrap(lambda mm, bb, oo: np.array([_normalised(mm, bb, oo, log, sign)]), (m, b, o), reps,
                               seed, confidence)  # fmt: skip
        out[name] = Estimate(*_floats(point[0], ci[0, 0], ci[1, 0]))
    return headroom, out


def aggregate_iqm(
    conditions: list[tuple[dict[str, np.ndarray], np.ndarray, str, str, bool, bool]],
    method: str,
    reps: int = 2000,
    seed: int = 0,
    confidence: float = 0.95,
) -> Estimate:
    """rliable's IQM over conditions of ``method``'s normalised score (:func:`normalised_scores`), with a
    percentile CI from a bootstrap that resamples each condition's assemblies within its strata.

    Each condition is ``(scores, strata, baseline, oracle, log, higher_is_better)``. The conditions' assemblies
    differ, so rliable's stratified bootstrap (one matrix of runs × tasks) does not apply; its IQM does."""
    _check_bootstrap_args(reps, confidence)
    metrics = rliable()[1]
    prepared = []
    for scores, strata, baseline, oracle, log, higher in conditions:
        mats = _matrices({k: scores[k] for k in (method, baseline, oracle)}, strata)
        prepared.append((mats[method], mats[baseline], mats[oracle], log, 1.0 if higher else -1.0))

    def iqm(sample: list[tuple[np.ndarray, ...]]) -> float:
        return float(metrics.aggregate_iqm(np.array([_normalised(m, b, o, log, s) for m, b, o, log, s in sample])))

    point = iqm(prepared)
    rng = np.random.default_rng(seed)
    draws = []
    for _ in range(int(reps)):
        sample = []
        for m, b, o, log, s in prepared:
            rows = rng.integers(m.shape[0], size=m.shape)  # assemblies resampled within each stratum (column)
            cols = np.arange(m.shape[1])
            sample.append((m[rows, cols], b[rows, cols], o[rows, cols], log, s))
        draws.append(iqm(sample))
    low, high = np.nanpercentile(draws, [50 * (1 - confidence), 50 * (1 + confidence)])
    return Estimate(*_floats(point, low, high))


def _iqm_gain(m: np.ndarray, r: np.ndarray, sign: float) -> float:
    """The gain of IQMs (NaN when the reference's IQM is 0: a quarter of assemblies or more score 0)."""
    metrics = rliable()[1]
    iqm_r = metrics.aggregate_iqm(r)
    return float(sign * (1.0 - metrics.aggregate_iqm(m) / iqm_r)) if iqm_r > 0 else float("nan")


def per_stratum(
    errors: dict[str, np.ndarray], strata: np.ndarray, reps: int = 2000, seed: int = 0, confidence: float = 0.95
) -> dict[str, dict[int, Estimate]]:
    """Per method and stratum label: the mean per-assembly error with a CI over that stratum's assemblies."""
    matrices = _matrices(errors, strata)
    _check_bootstrap_args(reps, confidence)
    labels = np.unique(strata)
    out = {}
    for name, m in matrices.items():
        point, ci = _bootstrap(lambda a: a.mean(axis=0), (m,), reps, seed, confidence)
        out[name] = {int(lab): Estimate(*_floats(point[j], ci[0, j], ci[1, j])) for j, lab in enumerate(labels)}
    return out


def performance_profiles(
    errors: dict[str, np.ndarray],
    strata: np.ndarray,
    taus: np.ndarray,
    reps: int = 2000,
    seed: int = 0,
    confidence: float = 0.95,
) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per method: ``(fraction of assemblies with error <= tau, ci_low, ci_high)`` for each tau.

    rliable's score distribution for a lower-is-better score: ``create_performance_profile`` with a ``<=`` profile
    function (rliable's own counts ``score > tau``, which on negated errors would give a strict ``<``).
    """
    taus = np.asarray(taus, dtype=float)
    if taus.ndim != 1 or taus.size == 0 or not np.all(np.isfinite(taus)):
        raise ValueError(f"taus: expected a non-empty 1-D array of finite thresholds, got shape {taus.shape}")
    matrices = _matrices(errors, strata)
    _check_bootstrap_args(reps, confidence)
    library = rliable()[0]

    def fraction_at_most(scores: np.ndarray, tau_list: np.ndarray) -> np.ndarray:
        return np.mean(scores[..., None] <= tau_list, axis=(0, 1))

    out = {}
    for name, m in matrices.items():
        with _global_seed(seed):
            profile, ci = library.create_performance_profile(
                {name: m},
                taus,
                custom_profile_func=fraction_at_most,
                reps=reps,
                confidence_interval_size=confidence,
            )
        out[name] = (np.asarray(profile[name], float), np.asarray(ci[name][0], float), np.asarray(ci[name][1], float))
    return out


# --- helpers ---------------------------------------------------------------------------------------------------------


def _matrices(errors: dict[str, np.ndarray], strata: np.ndarray) -> dict[str, np.ndarray]:
    """Each method's score matrix; a validation failure names the method."""
    if not errors:
        raise ValueError("errors: no methods given")
    out = {}
    for name, e in errors.items():
        try:
            out[name] = score_matrix(e, strata)[0]
        except ValueError as exc:
            raise ValueError(f"method {name!r}: {exc}") from None
    return out


def _check_bootstrap_args(reps: int, confidence: float) -> None:
    if int(reps) != reps or reps < 1:
        raise ValueError(f"reps: expected a positive integer, got {reps!r}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: expected a value in (0, 1), got {confidence!r}")


@contextlib.contextmanager
def _global_seed(seed: int) -> Iterator[None]:
    """Seed numpy's global legacy RNG (which rliable resamples from) and restore its state afterwards."""
    state = np.random.get_state()  # noqa: NPY002 (rliable resamples with the legacy global RNG)
    np.random.seed(seed)  # noqa: NPY002
    try:
        yield
    finally:
        np.random.set_state(state)  # noqa: NPY002


def _bootstrap(
    func: Callable[..., np.ndarray], data: tuple[np.ndarray, ...], reps: int, seed: int, confidence: float
) -> tuple[np.ndarray, np.ndarray]:
    """``(func(*data), percentile CI of shape (2, k))``; several arrays share resampling indices (paired)."""
    library = rliable()[0]
    with _global_seed(seed), warnings.catch_warnings():
        # random_state is passed in case a later rliable honours it; arch warns that it is deprecated.
        warnings.simplefilter("ignore", FutureWarning)
        bs = library.StratifiedBootstrap(*data, random_state=np.random.RandomState(seed))
        ci = bs.conf_int(func, reps=int(reps), method="percentile", size=confidence)
    return np.asarray(func(*data), float), np.asarray(ci, float)


def _floats(*xs: float) -> tuple[float, ...]:
    return tuple(float(x) for x in xs)
