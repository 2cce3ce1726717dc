"""The batched SARSA trainer gives every run exactly its single run."""

import numpy as np
import pytest

from cartpole_course.rl import (SarsaConfig, SarsaPolicy, evaluate_policies, evaluate_sarsa_greedy, train_sarsa,
                                train_sarsa_batched)


def _same(a, b):
    return (np.array_equal(a.episode_lengths, b.episode_lengths) and np.array_equal(a.episode_returns, b.episode_returns)
            and np.array_equal(a.terminated, b.terminated) and np.array_equal(a.weights, b.weights)
            and a.snapshots.keys() == b.snapshots.keys()
            and all(np.array_equal(a.snapshots[k], b.snapshots[k]) for k in a.snapshots))


RUNS = [dict(seed=0, n=1, alpha=0.5), dict(seed=1, n=4, alpha=0.3, epsilon=0.1), dict(seed=2, n=8, alpha=0.5),
        dict(seed=0, n=2, alpha=0.2, epsilon=0.05, gamma=0.99)]


@pytest.mark.parametrize("shared", [
    dict(episodes=4, max_episode_steps=250, snapshots=(1, 4)),
    dict(episodes=4, max_episode_steps=250, truncation="terminal", hash_size=128, alpha_decay=0.999,
         epsilon_decay=1.2),
    dict(episodes=4, max_episode_steps=250, initial_value=-40.0, snapshots=(2,)),
], ids=["plain", "hashed-decays-terminal", "initial-value"])
def test_mountain_car_runs_equal_their_single_runs(shared):
    configs = [SarsaConfig(**run, **shared) for run in RUNS]
    for single, batched in zip(map(train_sarsa, configs), train_sarsa_batched(configs)):
        assert _same(single, batched)


@pytest.mark.parametrize("env_id, steps, init", [("Acrobot-v1", 120, 0.0), ("CartPole-v1", 200, 0.0),
                                                  ("CartPole-v1", 200, 100.0)])
def test_acrobot_and_cartpole_runs_equal_their_single_runs(env_id, steps, init):
    configs = [SarsaConfig(env_id=env_id, episodes=3, max_episode_steps=steps, tiles_per_dim=6, gamma=0.99,
                           initial_value=init, **run) for run in RUNS[:3]]
    for single, batched in zip(map(train_sarsa, configs), train_sarsa_batched(configs)):
        assert _same(single, batched)


def test_a_run_does_not_depend_on_its_company():
    cfg = SarsaConfig(episodes=3, max_episode_steps=200, seed=3, n=4)
    alone = train_sarsa_batched([cfg])[0]
    crowd = train_sarsa_batched([SarsaConfig(episodes=3, max_episode_steps=200, seed=s, n=4) for s in (7, 3, 9)])[1]
    assert _same(alone, crowd)


def test_batch_fields_must_agree():
    with pytest.raises(ValueError, match=r"configs\[1\]\.episodes"):
        train_sarsa_batched([SarsaConfig(episodes=2), SarsaConfig(episodes=3)])
    with pytest.raises(ValueError, match="at least one"):
        train_sarsa_batched([])
    with pytest.raises(TypeError, match="SarsaConfig"):
        train_sarsa_batched([dict(episodes=2)])


@pytest.mark.parametrize("env_id, episodes, steps", [("MountainCar-v0", 6, 200), ("Acrobot-v1", 3, 200),
                                                     ("CartPole-v1", 6, 200)])
def test_batched_greedy_tests_equal_the_one_evaluator(env_id, episodes, steps):
    configs = [SarsaConfig(env_id=env_id, episodes=episodes, max_episode_steps=steps, n=4, alpha=0.4, seed=s,
                           snapshots=(1, episodes)) for s in (0, 1)]
    coder = configs[0].tile_coder()
    policies = [SarsaPolicy(w, coder, env_id) for r in train_sarsa_batched(configs) for w in r.snapshots.values()]
    policies.append(SarsaPolicy(np.zeros_like(policies[0].weights), coder, env_id))  # every action tied
    returns, lengths = evaluate_sarsa_greedy(policies, 4, seed=123)
    kw = {} if env_id == "CartPole-v1" else dict(env_id=env_id)
    one = evaluate_policies(policies, 4, 123, greedy=True, **kw)
    assert np.array_equal(returns, one.returns) and np.array_equal(lengths, one.lengths)


def test_batched_greedy_test_rejects_other_policies():
    with pytest.raises(TypeError, match="SarsaPolicy"):
        evaluate_sarsa_greedy([lambda obs: obs])
    cfg = SarsaConfig(episodes=1)
    policy = SarsaPolicy(np.zeros((3, cfg.tile_coder().n_features)), cfg.tile_coder(), "MountainCar-v0")
    with pytest.raises(ValueError, match="n_episodes"):
        evaluate_sarsa_greedy([policy], 0)
