"""Statistics over assemblies: expected values are computed by hand or with numpy/scipy, never by the module itself."""

import numpy as np
import pytest
from scipy.stats import trim_mean

from m2r_gym.evaluation.statistics import (
    Estimate,
    gains,
    per_stratum,
    performance_profiles,
    score_matrix,
    summarize,
)

REPS = 300
STRATA = np.repeat([2, 3, 4, 5, 6], 12)  # 60 assemblies, 12 per module count


def errors_like(seed: int, n: int = len(STRATA), episodes: int = 3, scale: float = 0.05) -> np.ndarray:
    """Positive RMS-like errors, (n_assemblies, n_episodes)."""
    return np.random.default_rng(seed).gamma(4.0, scale, size=(n, episodes))


# --- score_matrix ------------------------------------------------------------------------------------------------


def test_score_matrix_by_hand():
    errors = np.array([[1.0, 3.0], [4.0, 6.0], [5.0, 7.0], [0.0, 2.0]])  # per-assembly means 2, 5, 6, 1
    strata = np.array([3, 2, 3, 2])
    matrix, labels = score_matrix(errors, strata)
    np.testing.assert_array_equal(labels, [2, 3])
    # column = sorted stratum, rows = assemblies of that stratum in order of appearance
    np.testing.assert_array_equal(matrix, [[5.0, 2.0], [1.0, 6.0]])


@pytest.mark.parametrize(
    ("errors", "strata", "names"),
    [
        (np.ones(4), np.array([2, 2, 3, 3]), "errors"),  # 1-D, episodes axis missing
        (np.ones((4, 2)), np.array([2, 2, 3]), "strata"),  # length mismatch
        (np.ones((4, 2)), np.array([[2, 2, 3, 3]]), "strata"),  # 2-D strata
        (np.ones((4, 2)), np.array([2.0, 2.0, 3.0, 3.0]), "strata"),  # non-integer labels
        (np.array([[1.0, np.nan], [1, 1], [1, 1], [1, 1]]), np.array([2, 2, 3, 3]), "errors"),
        (np.array([[1.0, np.inf], [1, 1], [1, 1], [1, 1]]), np.array([2, 2, 3, 3]), "errors"),
        (np.ones((0, 3)), np.array([], dtype=int), "errors"),  # no assemblies
        (np.ones((4, 0)), np.array([2, 2, 3, 3]), "errors"),  # no episodes
        (np.ones((5, 2)), np.array([2, 2, 3, 3, 3]), "strata"),  # unequal stratum sizes
    ],
)
def test_score_matrix_rejects(errors, strata, names):
    with pytest.raises(ValueError, match=f"^{names}") as exc:
        score_matrix(errors, strata)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(
    "call",
    [
        lambda e, s: summarize(e, s, reps=10),
        lambda e, s: gains(e, s, [("good", "bad")], reps=10),
        lambda e, s: per_stratum(e, s, reps=10),
        lambda e, s: performance_profiles(e, s, np.array([0.1]), reps=10),
    ],
)
def test_every_function_names_the_bad_method(call):
    good = errors_like(0)
    with pytest.raises(ValueError, match="'bad'") as exc:
        call({"good": good, "bad": good[:-1]}, STRATA)
    assert "\n" not in str(exc.value)
    with pytest.raises(ValueError, match="'bad'"):
        call({"good": good, "bad": np.where(np.arange(3) == 1, np.nan, good)}, STRATA)
    with pytest.raises(ValueError, match="no methods"):
        call({}, STRATA)


def test_gains_rejects_unknown_pair_and_zero_reference():
    x = errors_like(0)
    with pytest.raises(ValueError, match="'nope'"):
        gains({"a": x}, STRATA, [("a", "nope")], reps=10)
    with pytest.raises(ValueError, match="'zero'"):
        gains({"a": x, "zero": np.zeros_like(x)}, STRATA, [("a", "zero")], reps=10)


# --- summarize ---------------------------------------------------------------------------------------------------


def test_summarize_point_values_match_numpy_and_scipy():
    x = errors_like(1)
    per_assembly = x.mean(axis=1)
    s = summarize({"a": x}, STRATA, reps=REPS)["a"]
    assert s["mean"].value == pytest.approx(np.mean(per_assembly), rel=1e-12)
    assert s["iqm"].value == pytest.approx(trim_mean(per_assembly, 0.25), rel=1e-12)
    assert s["median"].value == pytest.approx(np.median(per_assembly), rel=1e-12)
    for est in s.values():
        assert isinstance(est, Estimate) and all(isinstance(v, float) for v in (est.value, est.ci_low, est.ci_high))
        assert est.ci_low <= est.value <= est.ci_high
        assert est.ci_low < est.ci_high


def test_summarize_ci_narrows_with_spread():
    noise = np.random.default_rng(2).normal(size=(len(STRATA), 3))
    wide = summarize({"a": 1.0 + 0.1 * noise}, STRATA, reps=REPS)["a"]
    narrow = summarize({"a": 1.0 + 0.01 * noise}, STRATA, reps=REPS)["a"]
    for key in ("mean", "iqm"):
        assert narrow[key].ci_high - narrow[key].ci_low < 0.2 * (wide[key].ci_high - wide[key].ci_low)


def test_summarize_deterministic_and_seed_dependent():
    x, y = errors_like(3), errors_like(4)
    state = np.random.get_state()[1].copy()  # noqa: NPY002
    a = summarize({"a": x}, STRATA, reps=REPS, seed=7)
    assert summarize({"a": x}, STRATA, reps=REPS, seed=7) == a
    assert summarize({"b": y, "a": x}, STRATA, reps=REPS, seed=7)["a"] == a["a"]  # independent of the other methods
    assert summarize({"a": x}, STRATA, reps=REPS, seed=8)["a"]["mean"].ci_low != a["a"]["mean"].ci_low
    np.testing.assert_array_equal(np.random.get_state()[1], state)  # noqa: NPY002 (global RNG left as it was)


# --- gains -------------------------------------------------------------------------------------------------------


def test_gain_of_exact_scaling_has_zero_width_ci():
    # Paired: every replicate resamples the same assemblies for both methods, so the ratio is exactly 0.8.
    # An unpaired bootstrap would give a CI several percentage points wide here.
    x = errors_like(5)
    (row,) = gains({"ref": x, "new": 0.8 * x}, STRATA, [("new", "ref")], reps=REPS)
    assert (row["method"], row["reference"]) == ("new", "ref")
    assert row["gain_mean"] == pytest.approx(0.2, abs=1e-12)
    assert row["gain_iqm"] == pytest.approx(0.2, abs=1e-12)
    assert row["ci_low"] == pytest.approx(0.2, abs=1e-12)
    assert row["ci_high"] == pytest.approx(0.2, abs=1e-12)
    assert all(type(row[k]) is float for k in ("gain_mean", "ci_low", "ci_high", "gain_iqm"))


def test_gain_ci_covers_true_gain_with_noise():
    covered = 0
    for seed in range(10):
        rng = np.random.default_rng(100 + seed)
        difficulty = rng.gamma(4.0, 0.05, size=(len(STRATA), 1))  # shared by both methods
        ref = difficulty * rng.lognormal(-0.02, 0.2, size=(len(STRATA), 3))
        new = 0.7 * difficulty * rng.lognormal(-0.02, 0.2, size=(len(STRATA), 3))  # true gain 0.3
        (row,) = gains({"ref": ref, "new": new}, STRATA, [("new", "ref")], reps=REPS)
        assert row["ci_low"] <= row["gain_mean"] <= row["ci_high"]
        assert row["ci_high"] - row["ci_low"] < 0.2
        covered += row["ci_low"] <= 0.3 <= row["ci_high"]
    assert covered >= 8


def test_worse_method_has_negative_gain():
    x = errors_like(6)
    rows = gains({"ref": x, "worse": 1.5 * x + 0.01}, STRATA, [("worse", "ref"), ("ref", "worse")], reps=REPS)
    assert rows[0]["gain_mean"] < 0 and rows[0]["ci_high"] < 0
    assert rows[1]["gain_mean"] > 0 and rows[1]["ci_low"] > 0


# --- stratification ----------------------------------------------------------------------------------------------


def test_strata_are_never_mixed():
    # Error levels differ by orders of magnitude between module counts; tiny spread within each.
    rng = np.random.default_rng(7)
    level = {2: 0.01, 3: 0.1, 4: 1.0, 5: 10.0, 6: 100.0}
    x = np.array([level[s] for s in STRATA])[:, None] * (1.0 + 0.01 * rng.normal(size=(len(STRATA), 2)))
    per_assembly = x.mean(axis=1)
    ps = per_stratum({"a": x}, STRATA, reps=REPS)["a"]
    assert sorted(ps) == [2, 3, 4, 5, 6]
    for s, est in ps.items():
        inside = per_assembly[STRATA == s]
        assert est.value == pytest.approx(inside.mean(), rel=1e-12)
        assert inside.min() <= est.ci_low <= est.value <= est.ci_high <= inside.max()
    # The overall mean's CI reflects only within-stratum spread (~0.3 % of the mean): resampling across strata
    # would change the mix of 0.01-rad and 100-rad assemblies and give a CI tens of percent wide.
    mean = summarize({"a": x}, STRATA, reps=REPS)["a"]["mean"]
    assert mean.ci_high - mean.ci_low < 0.01 * mean.value


# --- performance profiles ----------------------------------------------------------------------------------------


def test_performance_profile_matches_direct_count():
    # Dyadic values, so per-assembly means are exact and ties with tau really are ties.
    errors = np.array([[0.125, 0.375], [0.5, 0.5], [0.25, 0.25], [0.75, 1.25], [0.0625, 0.1875], [0.25, 0.75]])
    strata = np.array([2, 2, 3, 3, 4, 4])
    per_assembly = [0.25, 0.5, 0.25, 1.0, 0.125, 0.5]  # by hand
    taus = np.array([0.0, 0.125, 0.2, 0.25, 0.5, 0.75, 1.0, 2.0])  # ties at 0.125, 0.25, 0.5, 1.0: error <= tau
    expected = [sum(e <= t for e in per_assembly) / 6 for t in taus]
    assert expected == [0, 1 / 6, 1 / 6, 3 / 6, 5 / 6, 5 / 6, 1, 1]
    profile, lo, hi = performance_profiles({"a": errors}, strata, taus, reps=REPS)["a"]
    np.testing.assert_allclose(profile, expected)
    assert profile.shape == lo.shape == hi.shape == taus.shape
    assert np.all((lo <= profile + 1e-12) & (profile <= hi + 1e-12))


def test_performance_profile_is_a_monotone_fraction():
    taus = np.linspace(0.0, 0.6, 25)
    x = errors_like(8)
    per_assembly = x.mean(axis=1)
    profiles = performance_profiles({"a": x, "b": 0.5 * x}, STRATA, taus, reps=REPS)
    for name, scale in (("a", 1.0), ("b", 0.5)):
        profile, lo, hi = profiles[name]
        np.testing.assert_allclose(profile, [np.mean(scale * per_assembly <= t) for t in taus])
        for arr in (profile, lo, hi):
            assert np.all((arr >= 0) & (arr <= 1))
            assert np.all(np.diff(arr) >= 0)
    assert np.all(profiles["b"][0] >= profiles["a"][0])  # lower errors: profile dominates
    with pytest.raises(ValueError, match="^taus"):
        performance_profiles({"a": x}, STRATA, np.array([]), reps=10)
