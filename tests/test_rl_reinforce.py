"""Single-seed REINFORCE: its pieces, determinism, a smoke run that beats chance, saved policies."""

import numpy as np
import pytest
import torch

from cartpole_course.rl import (
    PolicyNetwork,
    ReinforceConfig,
    evaluate_policies,
    load_policy,
    random_baseline,
    reward_to_go,
    sample_actions,
    save_policy,
    train,
)
from cartpole_course.rl.reinforce import linear, normalize_returns


def test_reward_to_go_by_hand():
    np.testing.assert_allclose(reward_to_go([1.0, 1.0, 1.0], 0.5), [1.75, 1.5, 1.0])
    np.testing.assert_array_equal(reward_to_go([1.0, 2.0, 3.0], 1.0), [6.0, 5.0, 3.0])
    batch = reward_to_go([[1.0, 1.0, 0.0], [2.0, 0.0, 1.0]], 0.9)  # batched over leading axes
    np.testing.assert_allclose(batch, [[1.9, 1.0, 0.0], [2.81, 0.9, 1.0]])


def test_reward_to_go_is_the_backward_recursion_exactly():
    r = np.random.default_rng(0).normal(size=(3, 257))
    expected, running = np.empty_like(r), np.zeros(3)
    for t in range(r.shape[1] - 1, -1, -1):
        running = r[:, t] + 0.99 * running
        expected[:, t] = running
    np.testing.assert_array_equal(reward_to_go(r, 0.99), expected)
    assert reward_to_go(np.zeros(0), 0.9).shape == (0,)


def test_normalize_returns():
    g = normalize_returns([1.0, 2.0, 3.0])
    assert g.mean() == pytest.approx(0.0) and g.std() == pytest.approx(1.0, abs=1e-7)
    assert np.all(normalize_returns([5.0]) == 0.0)  # one step: no NaN


def test_sample_actions_inverse_cdf():
    assert sample_actions(np.array([0.2, 0.8]), 0.1) == 0
    assert sample_actions(np.array([0.2, 0.8]), 0.2) == 1
    assert sample_actions(np.array([0.5, 0.25, 0.25]), 0.74) == 1
    assert sample_actions(np.array([0.5, 0.25, 0.25]), 0.9999) == 2
    assert sample_actions(np.array([[0.2, 0.8], [0.9, 0.1]]), np.array([0.5, 0.5])).tolist() == [1, 0]
    # the frequencies are the probabilities
    u = np.random.default_rng(0).random(20000)
    freq = np.bincount(sample_actions(np.tile([0.1, 0.6, 0.3], (u.size, 1)), u)) / u.size
    np.testing.assert_allclose(freq, [0.1, 0.6, 0.3], atol=0.01)


def test_network_shapes_and_init():
    torch.manual_seed(123)  # must not matter: the generator draws the weights
    net = PolicyNetwork(6, 2, hidden=12, extra_sigmoid_layer=True, generator=torch.Generator().manual_seed(0))
    assert [tuple(w.shape) for w in net.weights] == [(12, 6), (12, 12), (2, 12)]
    again = PolicyNetwork(6, 2, hidden=12, extra_sigmoid_layer=True, generator=torch.Generator().manual_seed(0))
    assert all(torch.equal(a, b) for a, b in zip(net.parameters(), again.parameters()))
    assert net.weights[0].abs().max() <= 1 / np.sqrt(6) and net.weights[1].abs().max() <= 1 / np.sqrt(12)
    x = torch.randn(5, 6, generator=torch.Generator().manual_seed(1))
    p = net.probabilities(x)
    assert p.shape == (5, 2) and torch.allclose(p.sum(-1), torch.ones(5))
    # the elementwise layer is the usual linear layer (to rounding)
    ref = torch.nn.functional.linear(x, net.weights[0], net.biases[0])
    torch.testing.assert_close(linear(x, net.weights[0], net.biases[0]), ref)


def test_same_seed_same_curve_other_seed_other_curve():
    cfg = ReinforceConfig(episodes=25, eval_every=10, eval_episodes=3, progress=False)
    a, b, c = train(cfg, seed=4), train(cfg, seed=4), train(cfg, seed=5)
    np.testing.assert_array_equal(a.episode_returns, b.episode_returns)
    np.testing.assert_array_equal(a.eval_returns, b.eval_returns)
    assert all(torch.equal(x, y) for x, y in zip(a.policy.parameters(), b.policy.parameters()))
    assert not np.array_equal(a.episode_lengths, c.episode_lengths)
    assert a.eval_returns.shape == (2, 3) and a.eval_at.tolist() == [10, 20]


def test_first_episode_starts_like_gymnasium_reset():
    import gymnasium as gym

    from cartpole_course.envs import ENV_ID
    r = train(episodes=1, seed=9, progress=False)
    env = gym.make(ENV_ID)
    n = 0
    rng = np.random.default_rng((9, 1))
    net = PolicyNetwork(4, 2, generator=torch.Generator().manual_seed(9))
    obs, done = env.reset(seed=9)[0], False
    while not done:  # replay the episode by hand from the documented streams
        with torch.no_grad():
            p = net.probabilities(torch.from_numpy(obs)[None]).numpy()
        obs, _, t, tr, _ = env.step(int(sample_actions(p, rng.random(1))[0]))
        done, n = t or tr, n + 1
    assert r.episode_lengths.tolist() == [n]


def test_smoke_training_beats_random():
    result = train(episodes=80, seed=0, progress=False)
    trained = evaluate_policies(result.policy, 50, seed=1000).batch(0)
    chance = random_baseline(50, seed=1000)

    def sem(x):
        return x.std() / np.sqrt(x.size)

    # about 94 +- 8 steps against 20 +- 1.5 for chance: far more than 5 standard errors apart
    margin = 5 * (sem(trained.lengths) + sem(chance.lengths))
    assert trained.lengths.mean() > chance.lengths.mean() + margin, (trained.lengths.mean(), chance.lengths.mean())
    assert result.episode_lengths[-20:].mean() > result.episode_lengths[:20].mean()


def test_early_stopping_keeps_the_best_weights():
    r = train(episodes=200, seed=1, patience=15, progress=False)
    assert len(r.episode_returns) < 200  # stopped early
    assert r.best_episode == int(np.argmax(r.episode_returns))
    assert len(r.episode_returns) == r.best_episode + 1 + 15
    assert not all(torch.equal(x, y) for x, y in zip(r.policy.parameters(), r.best_policy.parameters()))


def test_slide_network_trains_and_saved_policy_checks_its_input(tmp_path):
    r = train(episodes=3, seed=0, reward="slide", extra_sigmoid_layer=True, max_episode_steps=50, progress=False)
    assert r.policy.obs_dim == 6 and len(r.policy.weights) == 3
    path = tmp_path / "slide.npz"
    save_policy(r.policy, path)
    policy = load_policy(path)
    assert all(torch.equal(x, y) for x, y in zip(policy.parameters(), r.policy.parameters()))
    batch = evaluate_policies(policy, 2, seed=0, reward="slide", max_episode_steps=20)
    assert batch.lengths.shape == (1, 2)
    with pytest.raises(ValueError, match="expects observations of size 6, but the task gives size 4"):
        evaluate_policies(policy, 2, reward="default")
    with pytest.raises(ValueError, match="expects observations of size 6, got size 4"):
        policy(torch.zeros(3, 4))
    with pytest.raises(ValueError, match="policy 0 has 2 actions but the task has 3"):
        evaluate_policies(policy, 2, reward="slide", forces=(-10.0, 0.0, 10.0))
    with pytest.raises(ValueError, match="the saved policy takes obs_dim = 6, but 4 was asked for"):
        load_policy(path, obs_dim=4)


def test_report_002_slide_network_is_sigmoid_throughout():
    r = train(episodes=2, seed=0, reward="slide", extra_sigmoid_layer=True, activation="sigmoid",
              max_episode_steps=30, progress=False)
    net = r.policy
    assert net.activations == ("sigmoid", "sigmoid")
    x = torch.zeros(1, 6)
    h1 = torch.sigmoid(linear(x, net.weights[0], net.biases[0]))
    h2 = torch.sigmoid(linear(h1, net.weights[1], net.biases[1]))
    torch.testing.assert_close(net(x), linear(h2, net.weights[2], net.biases[2]), rtol=0, atol=0)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"reward": "upright"}, ValueError, "unknown reward 'upright'; known rewards: 'default'"),
        ({"seed": -1}, ValueError, "seed must be >= 0"),
        ({"episodes": 0}, ValueError, "episodes must be >= 1"),
        ({"gamma": 1.5}, ValueError, r"gamma must be in \[0, 1\]"),
        ({"hidden": 2.5}, TypeError, "hidden must be an integer"),
        ({"patience": 0}, ValueError, "patience must be None or an integer >= 1"),
        ({"activation": "tanh"}, ValueError, "activation must be one of"),
        ({"truncation_bootstrap": "100"}, ValueError, "truncation_bootstrap must be None or a finite number"),
        ({"truncation_bootstrap": float("inf")}, ValueError, "truncation_bootstrap must be None or a finite number"),
        ({"reward": "balance", "reward_kwargs": {"x1": 0}}, TypeError, "does not take parameters"),
    ],
)
def test_bad_config(kwargs, error, match):
    with pytest.raises(error, match=match):
        ReinforceConfig(**kwargs)


def test_progress_bar_on_request_quiet_otherwise(capsys, monkeypatch):
    monkeypatch.delenv("CARTPOLE_COURSE_PROGRESS", raising=False)
    train(episodes=3, seed=0, progress=True)
    assert "REINFORCE seed 0" in capsys.readouterr().err
    train(episodes=3, seed=0)  # automatic: not a terminal, not a Jupyter server's kernel (a book build)
    assert capsys.readouterr().err == ""
    monkeypatch.setenv("CARTPOLE_COURSE_PROGRESS", "1")
    train(episodes=3, seed=0)
    assert "REINFORCE seed 0" in capsys.readouterr().err


def test_command_line(capsys, tmp_path):
    from cartpole_course.rl.__main__ import main

    assert main(["reinforce", "--episodes", "5", "--seed", "1", "--save", str(tmp_path / "p.npz")]) == 0
    assert "5 episodes" in capsys.readouterr().out
    assert load_policy(tmp_path / "p.npz").obs_dim == 4
    with pytest.raises(SystemExit):   # a torch file name is refused before training, not after
        main(["reinforce", "--episodes", "5", "--save", str(tmp_path / "p.pt")])
    assert "give a name ending in .npz" in capsys.readouterr().err and not (tmp_path / "p.pt").exists()


# ------------------------------------------------- the time-limit option (Pardo et al. 2018)
def _loss_of(returns_seen, bootstrap, rewards, gamma=0.9):
    """update_policy's loss with SGD of step 0, and the loss for the returns given, on one fixed episode."""
    from cartpole_course.rl import update_policy

    T = len(rewards)
    policy = PolicyNetwork(4, 2, 12, generator=torch.Generator().manual_seed(0))
    obs = np.random.default_rng(0).normal(size=(T, 4)).astype(np.float32)
    actions = (np.arange(T) % 2).astype(np.int64)
    loss = update_policy(policy, torch.optim.SGD(policy.parameters(), lr=0.0), obs, actions, rewards, gamma,
                         normalize=False, bootstrap=bootstrap)
    with torch.no_grad():
        logp = torch.log_softmax(policy(torch.from_numpy(obs)), -1)[torch.arange(T), torch.from_numpy(actions)]
        expected = -(logp * torch.from_numpy(np.asarray(returns_seen, dtype=np.float32))).sum().item()
    return loss, expected


def test_bootstrap_adds_the_discounted_value_of_the_last_state():
    rewards, gamma, v = np.array([1.0, 2.0, 0.5, 1.0]), 0.9, 7.0
    t = np.arange(4)
    by_hand = reward_to_go(rewards, gamma) + gamma ** (4 - t) * v  # G_t + gamma^(T - t) v
    loss, expected = _loss_of(by_hand, v, rewards, gamma)
    assert loss == pytest.approx(expected, rel=1e-6)
    loss0, expected0 = _loss_of(reward_to_go(rewards, gamma), None, rewards, gamma)
    assert loss0 == pytest.approx(expected0, rel=1e-6) and loss0 != pytest.approx(loss)


def test_bootstrap_with_the_value_of_balancing_forever_makes_every_return_equal():
    gamma = 0.99
    rewards = np.ones(500)
    G = reward_to_go(np.r_[rewards[:-1], 1.0 + gamma / (1 - gamma)], gamma)
    np.testing.assert_allclose(G, 1 / (1 - gamma), rtol=1e-12)


def test_time_limit_option_changes_only_cut_off_episodes_and_batched_agrees():
    from cartpole_course.rl import train_batched

    base = dict(episodes=12, max_episode_steps=15, progress=False)
    plain = train(ReinforceConfig(**base), seed=0)
    boot = train(ReinforceConfig(**base, truncation_bootstrap=100.0), seed=0)
    cut = np.flatnonzero(plain.episode_lengths == 15)
    assert cut.size, "the test needs an episode cut off by the time limit"
    first = cut[0]  # the runs agree up to and including the first cut-off episode, then differ
    np.testing.assert_array_equal(boot.episode_lengths[:first + 1], plain.episode_lengths[:first + 1])
    assert any(not torch.equal(a, b) for a, b in zip(boot.policy.parameters(), plain.policy.parameters()))
    batched = train_batched(ReinforceConfig(**base, truncation_bootstrap=100.0), seeds=[0, 1])
    np.testing.assert_array_equal(batched.episode_lengths[0], boot.episode_lengths)
    for a, b in zip(batched.policies[0].parameters(), boot.policy.parameters()):
        assert torch.equal(a, b)


def test_default_config_has_no_bootstrap():
    assert ReinforceConfig().truncation_bootstrap is None


@pytest.mark.parametrize("gamma", [0.0, 0.5, 0.99, 0.995, 1.0])
def test_reward_to_go_has_the_bits_of_the_linear_filter(gamma):
    """The batched backward loop gives scipy.signal.lfilter's numbers exactly (what the stored studies used)."""
    import scipy.signal

    rng = np.random.default_rng(3)
    for r in (rng.normal(size=(6, 300)) * 10, np.ones((2, 3, 1000)), rng.integers(-3, 4, size=40).astype(float)):
        ref = scipy.signal.lfilter([1.0], [1.0, -gamma], r[..., ::-1], axis=-1)[..., ::-1]
        assert np.array_equal(reward_to_go(r, gamma), ref)
