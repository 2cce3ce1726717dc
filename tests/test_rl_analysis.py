"""Side-by-side training and the trace measures of the reward-design chapter."""

import numpy as np
import pytest

from cartpole_course.rl import ReinforceConfig, train_batched
from cartpole_course.rl.analysis import (
    checkpoints_reached,
    concat_results,
    direction_reversals,
    fit_sine,
    train_many,
    turning_points,
)


@pytest.fixture(scope="session")
def trained():
    cfg = ReinforceConfig(episodes=4, max_episode_steps=40, reward="balance", reward_kwargs={"x0": -1.0},
                          progress=False)
    return cfg, train_batched(cfg, seeds=[0, 1, 2])


def test_train_many_matches_train_batched_and_concat_joins_parts(trained):
    cfg, result = trained
    a, b = train_many([(cfg, [0, 1]), (cfg, [2])], n_jobs=1)
    joined = concat_results([a, b])
    assert joined.seeds == [0, 1, 2]
    assert np.array_equal(joined.episode_returns, result.episode_returns)
    assert np.array_equal(joined.best_episode, result.best_episode)
    with pytest.raises(ValueError, match="one configuration"):
        concat_results([a, train_many([(cfg.__class__(episodes=4, max_episode_steps=40, progress=False), [5])])[0]])
    with pytest.raises(ValueError, match="n_jobs"):
        train_many([(cfg, [0])], n_jobs=0)
    with pytest.raises(ValueError, match="at least one"):
        train_many([])


def test_checkpoints_and_reversals_count_what_they_say():
    rewards = np.array([[4.0, 504.9, 3.0, -96.0, 505.0, 0.0], [1.0, 2.0, 3.0, 4.0, 5.0, 0.0]])
    assert checkpoints_reached(rewards).tolist() == [2, 0]
    v = np.array([0.1, -0.1, 0.1, 0.0, -0.1, 1.0, 1.2, -0.8, np.nan])
    assert direction_reversals(v) == 4  # a step through exactly 0 is not a reversal
    assert direction_reversals(v, min_speed=0.5) == 1


def test_turning_points_ignore_jitter_and_count_sweeps():
    t = np.arange(0, 20, 0.02)
    sweep = 1.5 * np.sin(2 * np.pi * t / 4)  # 5 periods: 10 turns
    jitter = 0.1 * np.sin(2 * np.pi * t / 0.2)
    drift = np.linspace(0.0, 2.0, t.size)
    x = np.stack([sweep, sweep + jitter, jitter, drift])
    assert turning_points(x, 0.5).tolist() == [10, 10, 0, 0]
    x[0, 500:] = np.nan  # ended after 10 s: 5 turns
    assert turning_points(x[0], 0.5) == 5


def test_fit_sine_recovers_an_oscillation_and_scores_noise_low():
    t = np.arange(0, 30, 0.02)
    fit = fit_sine(t, 0.2 + 1.6 * np.sin(2 * np.pi * t / 12 + 1.0))
    assert fit.amplitude == pytest.approx(1.6, rel=1e-6)
    assert fit.period == pytest.approx(12.0, rel=1e-6)
    assert fit.offset == pytest.approx(0.2, abs=1e-6)
    assert fit.r2 == pytest.approx(1.0, abs=1e-9)
    noise = np.random.default_rng(0).normal(size=t.size)
    assert fit_sine(t, noise).r2 < 0.05
    with pytest.raises(ValueError, match="at least 8"):
        fit_sine(t[:5], t[:5])
