"""REINFORCE with a linear-Gaussian policy."""

import numpy as np
import pytest

from cartpole_course.rl.linear_reinforce import LinearReinforceConfig, policy_gradient, train


def test_seeds_are_independent_bit_for_bit():
    cfg = LinearReinforceConfig(iterations=3, horizon=50, episodes=4)
    both = train(cfg, seeds=[0, 1])
    alone = train(cfg, seeds=[1])
    np.testing.assert_array_equal(both.gains[1], alone.gains[0])
    assert both.env_steps[-1] == 3 * 4 * 50


def test_gradient_is_the_score_function_estimate():
    rng = np.random.default_rng(0)
    H, S, M = 5, 1, 3
    states, noise = rng.normal(size=(H, S, M, 4)), rng.normal(size=(H, S, M))
    costs = rng.random((H, S, M))
    played = np.ones((H, S, M), bool)
    g = policy_gradient(states, noise, costs, played, 2.0)
    to_go = np.cumsum(costs[::-1], 0)[::-1]
    ref = np.zeros(4)
    for t in range(H):
        b = to_go[t, 0].mean()
        for i in range(M):
            ref += (to_go[t, 0, i] - b) * noise[t, 0, i] * states[t, 0, i] / 2.0
    np.testing.assert_allclose(g[0], ref / M, rtol=1e-12)


def test_it_learns_to_balance_from_zero():
    res = train(LinearReinforceConfig(iterations=60, horizon=150), seeds=[0])
    assert res.episode_costs[0, -5:].mean() < 0.5 * res.episode_costs[0, :5].mean()


def test_config_checks_its_fields():
    with pytest.raises(ValueError, match="LinearReinforceConfig.sigma"):
        LinearReinforceConfig(sigma=0.0)
    with pytest.raises(ValueError, match="LinearReinforceConfig.episodes"):
        LinearReinforceConfig(episodes=0)
