"""The batched trainer: seed k of a batch is the single-seed run of seed k, bit for bit."""

import numpy as np
import pytest
import torch

from cartpole_course.rl import PolicyNetwork, ReinforceConfig, StackedPolicy, train, train_batched


def assert_same_run(single, batched):
    np.testing.assert_array_equal(single.episode_returns, batched.episode_returns)
    np.testing.assert_array_equal(single.episode_lengths, batched.episode_lengths)
    np.testing.assert_array_equal(single.eval_at, batched.eval_at)
    np.testing.assert_array_equal(single.eval_returns, batched.eval_returns)
    assert single.best_episode == batched.best_episode
    for a, b in zip(single.policy.parameters(), batched.policy.parameters()):
        assert torch.equal(a, b)
    for a, b in zip(single.best_policy.parameters(), batched.best_policy.parameters()):
        assert torch.equal(a, b)


CFG = ReinforceConfig(episodes=40, eval_every=10, eval_episodes=4, progress=False)


def test_one_seed_is_the_single_seed_trainer():
    single = train(CFG, seed=11)
    batched = train_batched(CFG, seeds=[11])
    assert_same_run(single, batched.seed_result(0))
    assert batched.env_steps == single.env_steps == batched.batch_steps


def test_each_seed_of_a_batch_is_its_single_run():
    seeds = [3, 0, 8]
    batched = train_batched(CFG, seeds=seeds)
    assert batched.episode_returns.shape == (3, 40) and batched.eval_returns.shape == (3, 4, 4)
    for k, s in enumerate(seeds):
        assert_same_run(train(CFG, seed=s), batched.seed_result(k))
    # nobody waits: fewer batched steps than the seeds' steps added up
    assert batched.batch_steps == batched.episode_lengths.sum(axis=1).max() < batched.env_steps


def test_early_stopping_per_seed():
    cfg = ReinforceConfig(episodes=80, patience=10, eval_every=5, eval_episodes=2, progress=False)
    batched = train_batched(cfg, seeds=[1, 2])
    assert batched.episodes_run.min() < 80
    for k, s in enumerate([1, 2]):
        single = train(cfg, seed=s)
        assert_same_run(single, batched.seed_result(k))
        n = batched.episodes_run[k]
        assert np.all(np.isnan(batched.episode_returns[k, n:])) and np.all(batched.episode_lengths[k, n:] == 0)


def test_slide_task_with_extra_layer_batched():
    cfg = ReinforceConfig(episodes=4, reward="slide", extra_sigmoid_layer=True, max_episode_steps=60,
                          eval_every=2, eval_episodes=2, progress=False)
    batched = train_batched(cfg, seeds=[0, 1])
    for k in range(2):
        assert_same_run(train(cfg, seed=k), batched.seed_result(k))
    assert batched.policies[0].obs_dim == 6


def test_stacked_policy_forward_is_the_per_seed_forward():
    nets = [PolicyNetwork(4, 3, hidden=5, generator=torch.Generator().manual_seed(s)) for s in range(4)]
    stack = StackedPolicy(nets)
    x = torch.randn(4, 7, 4, generator=torch.Generator().manual_seed(0))
    out = stack(x)
    for k, net in enumerate(nets):
        assert torch.equal(out[k], net(x[k]))
        assert all(torch.equal(a, b) for a, b in zip(stack.unstack(k).parameters(), net.parameters()))


@pytest.mark.parametrize(
    "seeds, match",
    [([], "at least one seed, got 0 seeds"), ([1, 1], "distinct"), ([-3], "non-negative"),
     ([0.5], "non-negative")],
)
def test_bad_seeds(seeds, match):
    with pytest.raises(ValueError, match=match):
        train_batched(CFG, seeds=seeds)


def test_stacked_policy_needs_one_architecture():
    with pytest.raises(ValueError, match="at least one policy, got 0"):
        StackedPolicy([])
    with pytest.raises(ValueError, match="same architecture"):
        StackedPolicy([PolicyNetwork(4), PolicyNetwork(6)])
