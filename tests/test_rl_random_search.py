"""Basic random search for a linear policy."""

import numpy as np
import pytest

from cartpole_course.rl.random_search import RandomSearchConfig, train


def test_seeds_are_independent_bit_for_bit():
    cfg = RandomSearchConfig(iterations=4, horizon=60)
    both = train(cfg, seeds=[0, 1, 2])
    alone = train(cfg, seeds=[1])
    np.testing.assert_array_equal(both.gains[1], alone.gains[0])
    np.testing.assert_array_equal(both.rollout_costs[1], alone.rollout_costs[0])
    assert both.gains.shape == (3, 5, 4) and both.env_steps[-1] == 4 * 2 * 8 * 60


def test_it_learns_to_balance_from_zero():
    res = train(RandomSearchConfig(iterations=60, horizon=150), seeds=[0])
    assert res.rollout_costs[0, -5:].mean() < 0.5 * res.rollout_costs[0, :5].mean()
    assert res.gains[0, -1, 3] > 3.0  # pushes the cart under a falling pole


def test_config_checks_its_fields():
    with pytest.raises(ValueError, match="RandomSearchConfig.directions"):
        RandomSearchConfig(directions=0)
    with pytest.raises(ValueError, match="RandomSearchConfig.top_directions"):
        RandomSearchConfig(directions=4, top_directions=5)
    with pytest.raises(ValueError, match="RandomSearchConfig.initial_gain"):
        RandomSearchConfig(initial_gain=(0.0, 1.0))
