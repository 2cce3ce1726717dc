"""cartpole_course.rl.stats: summaries, bands and the bootstrap, against numpy and scipy."""

import numpy as np
import pytest
import scipy.stats

from cartpole_course.rl.stats import (
    DiffCI,
    bootstrap_diff_ci,
    episode_stats,
    mean_std,
    mean_std_band,
    moving_average,
    paired_bootstrap_diff_ci,
    separation_rate,
)


def test_episode_stats_by_hand():
    s = episode_stats([1, 2, 3, 4, 10])
    assert s["n"] == 5 and s["mean"] == 4.0 and s["median"] == 3.0
    assert s["min"] == 1.0 and s["max"] == 10.0
    assert s["std"] == pytest.approx(np.sqrt(50 / 4))  # squared deviations 9+4+1+0+36, ddof=1
    assert s["sem"] == pytest.approx(np.sqrt(50 / 4) / np.sqrt(5))


@pytest.mark.parametrize("bad, match", [([1.0], "at least 2"), ([[1, 2], [3, 4]], "1-d"),
                                        ([1.0, np.nan], "finite"), ("ab", "numbers")])
def test_episode_stats_rejects_bad_input(bad, match):
    with pytest.raises((ValueError, TypeError), match=match):
        episode_stats(bad)


def test_mean_std_single_value_has_zero_std():
    m, s = mean_std([3.0])
    assert m == 3.0 and s == 0.0
    m, s = mean_std(np.array([[1.0, 2.0], [3.0, 6.0]]), axis=0)
    np.testing.assert_allclose(m, [2.0, 4.0])
    np.testing.assert_allclose(s, [np.sqrt(2), np.sqrt(8)])


def test_moving_average_by_hand():
    x = np.array([[1.0, 2.0, 3.0, 4.0, 5.0], [0.0, 0.0, 6.0, 0.0, 0.0]])
    np.testing.assert_allclose(moving_average(x, 2), [[1.0, 1.5, 2.5, 3.5, 4.5], [0, 0, 3, 3, 0]])
    np.testing.assert_allclose(moving_average(x, 1), x)
    np.testing.assert_allclose(moving_average(x[0], 10), np.cumsum(x[0]) / np.arange(1, 6))
    with pytest.raises(ValueError, match="window"):
        moving_average(x, 0)


def test_mean_std_band_matches_numpy():
    rng = np.random.default_rng(0)
    curves = rng.normal(size=(7, 40))
    mean, std = mean_std_band(curves, window=5)
    smooth = moving_average(curves, 5)
    np.testing.assert_allclose(mean, smooth.mean(axis=0))
    np.testing.assert_allclose(std, smooth.std(axis=0, ddof=1))
    with pytest.raises(ValueError, match=r"\(S, T\)"):
        mean_std_band(np.zeros(5))


def test_bootstrap_is_deterministic_and_centred():
    rng = np.random.default_rng(1)
    a, b = rng.normal(0, 1, 30), rng.normal(0.5, 1, 30)
    ci = bootstrap_diff_ci(a, b, seed=3)
    assert ci == bootstrap_diff_ci(a, b, seed=3)
    assert isinstance(ci, DiffCI) and ci.level == 0.95 and (ci.n_a, ci.n_b) == (30, 30)
    assert ci.diff == pytest.approx(b.mean() - a.mean())
    assert ci.low < ci.diff < ci.high


def test_bootstrap_agrees_with_scipy():
    rng = np.random.default_rng(2)
    a, b = rng.exponential(100, 25), rng.exponential(150, 30)
    ours = bootstrap_diff_ci(a, b, n_boot=20_000, seed=0)
    ref = scipy.stats.bootstrap((a, b), lambda x, y, axis=-1: y.mean(axis=axis) - x.mean(axis=axis),
                                n_resamples=20_000, method="percentile", random_state=0, vectorized=True)
    width = ref.confidence_interval.high - ref.confidence_interval.low
    assert abs(ours.low - ref.confidence_interval.low) < 0.03 * width
    assert abs(ours.high - ref.confidence_interval.high) < 0.03 * width


def test_bootstrap_covers_about_95_percent():
    """Over many simulated experiments the 95 % interval covers the true difference about 95 % of the time."""
    rng = np.random.default_rng(4)
    covered = 0
    for k in range(300):
        a, b = rng.normal(0, 1, 40), rng.normal(1, 1, 40)
        ci = bootstrap_diff_ci(a, b, n_boot=1000, seed=k)
        covered += ci.low <= 1.0 <= ci.high
    assert 0.90 <= covered / 300 <= 0.98


def test_verdicts():
    low = np.array([10.0, 11.0, 12.0, 9.0])
    high = low + 100.0
    assert bootstrap_diff_ci(low, high).verdict == "b higher"
    assert bootstrap_diff_ci(high, low).verdict == "b lower"
    same = bootstrap_diff_ci(low, low[::-1])
    assert same.verdict == "cannot tell" and not same.excludes_zero


@pytest.mark.parametrize("kwargs, match", [({"level": 1.5}, "level"), ({"n_boot": 10}, "n_boot"),
                                           ({"a": [1.0]}, "at least 2")])
def test_bootstrap_rejects_bad_input(kwargs, match):
    args = {"a": [1.0, 2.0, 3.0], "b": [2.0, 3.0, 4.0], **kwargs}
    with pytest.raises(ValueError, match=match):
        bootstrap_diff_ci(**args)


def test_separation_rate_grows_with_seeds():
    rng = np.random.default_rng(5)
    a, b = rng.normal(0, 1, 30), rng.normal(0.8, 1, 30)
    sep = separation_rate(a, b, [3, 10, 30], n_experiments=100, n_boot=500, seed=0)
    assert sep["sizes"] == [3, 10, 30]
    assert sep["higher"][0] < sep["higher"][1] < sep["higher"][2]
    assert np.all(sep["lower"] <= 0.05)
    assert sep["width"][0] > sep["width"][2]
    again = separation_rate(a, b, [3, 10, 30], n_experiments=100, n_boot=500, seed=0)
    np.testing.assert_array_equal(sep["higher"], again["higher"])
    with pytest.raises(ValueError, match="size"):
        separation_rate(a, b, [1])
    with pytest.raises(ValueError, match="at least one"):
        separation_rate(a, b, [])


# ------------------------------------------------------------------ paired scores
def test_paired_bootstrap_by_hand():
    """The replicates are means of resampled pairwise differences, drawn as the function draws them."""
    a = np.array([10.0, 20.0, 30.0, 40.0, 50.0])
    b = a + np.array([1.0, 3.0, 2.0, 5.0, 4.0])
    ci = paired_bootstrap_diff_ci(a, b, n_boot=1000, seed=7)
    rng = np.random.default_rng(7)
    d = b - a
    means = d[rng.integers(0, 5, size=(1000, 5))].mean(axis=1)
    assert ci.diff == pytest.approx(3.0)
    assert (ci.low, ci.high) == tuple(np.quantile(means, [0.025, 0.975]))
    assert ci.verdict == "b higher" and (ci.n_a, ci.n_b) == (5, 5)


def test_paired_interval_is_narrower_for_correlated_scores():
    rng = np.random.default_rng(8)
    seed_quality = rng.normal(0, 10, 30)  # a good seed is good at both checkpoints
    a, b = seed_quality + rng.normal(0, 1, 30), seed_quality + 1.0 + rng.normal(0, 1, 30)
    paired, unpaired = paired_bootstrap_diff_ci(a, b, seed=0), bootstrap_diff_ci(a, b, seed=0)
    assert paired.diff == pytest.approx(unpaired.diff)
    assert paired.high - paired.low < 0.3 * (unpaired.high - unpaired.low)
    assert paired.excludes_zero and not unpaired.excludes_zero


def test_paired_bootstrap_rejects_unpaired_input():
    with pytest.raises(ValueError, match="one b for every a"):
        paired_bootstrap_diff_ci([1.0, 2.0, 3.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="one b for every a"):
        separation_rate([1.0, 2.0, 3.0], [1.0, 2.0], [2], paired=True)
    with pytest.raises(ValueError, match="n_boot"):
        paired_bootstrap_diff_ci([1.0, 2.0], [2.0, 3.0], n_boot=5)


def test_paired_separation_rate_finds_a_paired_effect_sooner():
    rng = np.random.default_rng(9)
    quality = rng.normal(0, 10, 30)
    a, b = quality + rng.normal(0, 1, 30), quality + 1.5 + rng.normal(0, 1, 30)
    paired = separation_rate(a, b, [5, 10], n_experiments=100, n_boot=500, seed=0, paired=True)
    unpaired = separation_rate(a, b, [5, 10], n_experiments=100, n_boot=500, seed=0)
    assert np.all(paired["higher"] > unpaired["higher"] + 0.3)


def test_one_first_reach_with_two_explicit_meanings():
    from cartpole_course.studies import policy_gradient, rl_basics
    from cartpole_course.rl.stats import episodes_to_reach, first_index_reaching

    assert first_index_reaching([1, 5, 3, 9], 5) == 1 and episodes_to_reach([1, 5, 3, 9], 5) == 2
    assert first_index_reaching([1, 2], 5) is None and episodes_to_reach([1, 2], 5) is None
    assert first_index_reaching([7, 1], 5) == 0 and episodes_to_reach([7, 1], 5) == 1
    assert rl_basics.first_reach is first_index_reaching and policy_gradient.first_reach is episodes_to_reach


def test_the_bootstrap_compares_medians_with_the_same_resampling():
    """statistic="median": the same draws as the mean's, the median of each replicate (checked by hand here)."""
    from cartpole_course.rl.stats import bootstrap_diff_ci

    a, b = np.array([1.0, 2.0, 3.0, 100.0]), np.array([2.0, 3.0, 4.0, 5.0, 6.0])
    ci = bootstrap_diff_ci(a, b, n_boot=500, seed=3, statistic="median")
    rng = np.random.default_rng(3)
    ma = np.median(a[rng.integers(0, a.size, size=(500, a.size))], axis=1)
    mb = np.median(b[rng.integers(0, b.size, size=(500, b.size))], axis=1)
    assert ci.diff == np.median(b) - np.median(a) == 1.5
    assert (ci.low, ci.high) == tuple(float(q) for q in np.quantile(mb - ma, [0.025, 0.975]))
    assert bootstrap_diff_ci(a, b, n_boot=500, seed=3).diff == b.mean() - a.mean()
    with pytest.raises(ValueError, match="statistic must be one of"):
        bootstrap_diff_ci(a, b, statistic="mode")
