"""S seeds of the blog's actor-critic in one batch: seed k is the single-seed run of seed k, bit for bit."""

import numpy as np
import pytest
import torch

from cartpole_course.rl.actor_critic import ActorCriticConfig, MLPPolicy, act_probabilities, acting_layers, train
from cartpole_course.rl.actor_critic_batched import train_batched, train_configs
from cartpole_course.rl.batched import StackedPolicy


def assert_same_run(single, batched):
    for name, curve in single.curves().items():
        np.testing.assert_array_equal(curve, batched.curves()[name], err_msg=name)
    assert single.env_steps == batched.env_steps
    for a, b in zip(list(single.policy.parameters()) + list(single.value.parameters()),
                    list(batched.policy.parameters()) + list(batched.value.parameters())):
        assert torch.equal(a, b)


@pytest.mark.parametrize("config", [
    ActorCriticConfig(epochs=3, rollouts=8, depth=150, progress=False),
    ActorCriticConfig.vanilla(epochs=3, rollouts=8, depth=150, progress=False),
    ActorCriticConfig(epochs=2, rollouts=8, depth=100, advantage="td", cos_sin=False, progress=False),
], ids=["stabilised", "vanilla", "td-raw-angle"])
def test_each_seed_of_a_batch_is_its_single_run(config):
    seeds = [3, 0, 5]
    batched = train_batched(config, seeds=seeds)
    assert batched.mean_depth.shape == (3, config.epochs)
    for k, s in enumerate(seeds):
        assert_same_run(train(config, seed=s), batched.seed_result(k))
    assert batched.batch_steps <= batched.env_steps.sum()


def test_the_acting_pass_is_the_same_for_any_number_of_seeds():
    gen = torch.Generator().manual_seed(0)
    policies = [MLPPolicy(5, generator=gen) for _ in range(4)]
    obs = torch.randn(4, 128, 5, generator=gen)
    stack = StackedPolicy(policies)
    together = act_probabilities(obs, acting_layers(stack.weights, stack.biases, stacked=True))
    for k, p in enumerate(policies):
        alone = act_probabilities(obs[k:k + 1].clone(), acting_layers(p.weights, p.biases, stacked=False))
        assert torch.equal(alone[0], together[k])
        torch.testing.assert_close(alone[0], p.probabilities(obs[k]))


def test_bad_seeds():
    with pytest.raises(ValueError, match="seeds must be distinct"):
        train_batched(ActorCriticConfig(epochs=1, rollouts=2, depth=5, progress=False), seeds=[1, 1])
    with pytest.raises(TypeError, match="unknown ActorCriticConfig field"):
        train_batched(seeds=[0], rollout=3)


def test_several_configurations_in_one_batch():
    base = ActorCriticConfig(epochs=2, rollouts=6, depth=80, progress=False)
    configs = [base, base.without("huber"), base.without("adam")]
    results = train_configs(configs, seeds=[1, 2])
    for cfg, res in zip(configs, results):
        assert res.config == cfg
        for k, s in enumerate([1, 2]):
            assert_same_run(train(cfg, seed=s), res.seed_result(k))
    with pytest.raises(ValueError, match="must share the task"):
        train_configs([base, base.without("cos_sin")], seeds=[0])
