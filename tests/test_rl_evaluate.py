"""The one evaluator: common random numbers, independent of company, batch size and processes."""

import gymnasium as gym
import numpy as np
import pytest
import torch

from cartpole_course.envs import ENV_ID
from cartpole_course.rl import (
    TEST_SEED,
    PolicyNetwork,
    RandomPolicy,
    ReinforceConfig,
    balance_reward,
    evaluate_policies,
    random_baseline,
    sample_actions,
    train_batched,
)


@pytest.fixture(scope="session")
def policies():
    """Three different, partly trained policies (sampled actions differ between them)."""
    cfg = ReinforceConfig(episodes=6, max_episode_steps=60, progress=False)
    return train_batched(cfg, seeds=[0, 1, 2]).policies


def fields(ev, p):
    return ev.lengths[p], ev.returns[p], ev.terminated[p], ev.states[p]


def same(a, b):
    return all(np.array_equal(x, y, equal_nan=True) for x, y in zip(a, b))


def test_a_policy_scores_the_same_whatever_its_company(policies):
    kw = dict(n_episodes=6, seed=5, max_episode_steps=80, record_states=True)
    together = evaluate_policies(policies, **kw)
    alone = evaluate_policies([policies[1]], **kw)
    reordered = evaluate_policies([policies[2], policies[1], policies[0]], **kw)
    with_others = evaluate_policies([RandomPolicy(2), policies[1], lambda obs: np.zeros(len(obs), dtype=int)], **kw)
    for other, p in ((alone, 0), (reordered, 1), (with_others, 1)):
        assert same(fields(together, 1), fields(other, p))
    # the company really is different: the policies do not all score alike
    assert not np.array_equal(together.lengths[0], together.lengths[1])


def test_independent_of_batch_size_and_processes(policies):
    kw = dict(n_episodes=7, seed=11, max_episode_steps=60, record_states=True)
    whole = evaluate_policies(policies, **kw)
    for other in (evaluate_policies(policies, batch_size=3, **kw), evaluate_policies(policies, n_jobs=2, batch_size=4, **kw)):
        for p in range(3):
            assert same(fields(whole, p), fields(other, p))


def test_common_random_numbers_are_keyed_on_seed_and_episode(policies):
    """Episode e starts from reset(seed=seed + e) and samples from default_rng((seed, e)): replayed by hand."""
    policy, seed, E = policies[0], 21, 3
    ev = evaluate_policies(policy, E, seed, max_episode_steps=70)
    for e in range(E):
        env = gym.make(ENV_ID, max_episode_steps=70)
        obs, _ = env.reset(seed=seed + e)
        rng = np.random.default_rng((seed, e))
        n, done = 0, False
        while not done:
            with torch.no_grad():
                p = policy.probabilities(torch.from_numpy(obs)[None]).numpy()
            obs, _, term, trunc, _ = env.step(int(sample_actions(p, rng.random(1))[0]))
            n, done = n + 1, term or trunc
        assert ev.lengths[0, e] == n


def test_episode_e_is_the_same_for_every_seed_count():
    long, short = random_baseline(50, 3), random_baseline(20, 3)
    assert np.array_equal(long.lengths[:20], short.lengths)
    assert random_baseline(5).lengths.tolist() == random_baseline(5, TEST_SEED).lengths.tolist()


def test_policy_protocol_probabilities_actions_and_greedy(policies):
    net = policies[0]

    def probs(obs):
        with torch.no_grad():
            return net.probabilities(torch.from_numpy(obs)).numpy()

    class Acts:
        def act(self, obs):
            return probs(obs).argmax(-1)

    kw = dict(n_episodes=4, seed=2, max_episode_steps=60)
    sampled = evaluate_policies([net, probs], **kw)
    assert np.array_equal(sampled.lengths[0], sampled.lengths[1])  # torch module and numpy callable agree
    greedy = evaluate_policies([net, probs, Acts(), lambda o: probs(o).argmax(-1)], greedy=True, **kw)
    for p in (1, 2, 3):
        assert np.array_equal(greedy.lengths[0], greedy.lengths[p])
    # a policy that returns actions is deterministic: sampling does not change it
    assert np.array_equal(evaluate_policies(Acts(), **kw).lengths, greedy.lengths[2:3])


def test_any_reward_length_and_action_set():
    kw = dict(reward="balance", reward_kwargs={"x0": -1.0}, max_episode_steps=30, forces=(-10.0, 0.0, 10.0))
    ev = evaluate_policies(RandomPolicy(3), 3, 7, record_states=True, **kw)
    s = ev.states[0]
    for e in range(3):
        n = ev.lengths[0, e]
        r = balance_reward(s[e, :n], 0, s[e, 1:n + 1], x0=-1.0)
        assert ev.returns[0, e] == pytest.approx(r.sum(), abs=1e-9)
    assert ev.lengths.max() <= 30


def test_a_gymnasium_environment_by_id():
    def push_right(obs):
        return np.full(len(obs), 2)

    ev = evaluate_policies([push_right, RandomPolicy(3)], 3, 4, env_id="MountainCar-v0", record_states=True)
    assert ev.lengths.shape == (2, 3) and ev.max_speed is None
    assert np.all(ev.lengths[0] == 200) and np.all(ev.returns[0] == -200.0)  # pushing right never gets there
    env = gym.make("MountainCar-v0")
    obs, _ = env.reset(seed=4 + 1)
    np.testing.assert_array_equal(ev.states[0, 1, 0], obs)
    rng = np.random.default_rng((4, 2))
    env.reset(seed=4 + 2)
    n, done = 0, False
    while not done:
        _, _, term, trunc, _ = env.step(int(sample_actions(np.full(3, 1 / 3), rng.random())))
        n, done = n + 1, term or trunc
    assert ev.lengths[1, 2] == n


@pytest.mark.parametrize("call, match", [
    (lambda p: evaluate_policies([], 2), "at least one policy"),
    (lambda p: evaluate_policies(p, 0), "n_episodes must be an integer >= 1"),
    (lambda p: evaluate_policies(p, 2, -1), "seed must be a non-negative integer"),
    (lambda p: evaluate_policies(p, 2, reward="slide"), "expects observations of size 4, but the task gives size 6"),
    (lambda p: evaluate_policies(p, 2, forces=(-1.0, 0.0, 1.0)), "has 2 actions but the task has 3"),
    (lambda p: evaluate_policies(p, 2, env_id="NoSuchEnv-v0"), "unknown Gymnasium environment"),
    (lambda p: evaluate_policies(p, 2, env_id="Acrobot-v1", reward="slide"), "not both"),
    (lambda p: evaluate_policies(p, 2, n_jobs=0), "n_jobs"),
])
def test_bad_inputs(policies, call, match):
    with pytest.raises(ValueError, match=match):
        call(policies[0])


def test_bad_policies_are_named():
    with pytest.raises(TypeError, match="a policy must have a probabilities"):
        evaluate_policies([object()], 2)
    with pytest.raises(ValueError, match="policy 0 returned probabilities of shape"):
        evaluate_policies(lambda obs: np.ones((len(obs), 3)) / 3, 2)
    with pytest.raises(ValueError, match=r"policy 0 returned actions outside \[0, 2\)"):
        evaluate_policies(lambda obs: np.full(len(obs), 5), 2)
