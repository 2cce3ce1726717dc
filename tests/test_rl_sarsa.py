"""n-step SARSA, one run: the update by hand, ε-greedy, determinism, a MountainCar smoke run, clear errors."""

import gymnasium
import numpy as np
import pytest

from cartpole_course.rl import (SarsaConfig, SarsaPolicy, TileCoder, action_values, epsilon_greedy,
                                evaluate_policies, load_sarsa_policies, nstep_return, save_sarsa_policies,
                                train_sarsa)
from cartpole_course.rl.sarsa import acrobot_angles


def test_nstep_return_by_hand():
    assert nstep_return([-1.0, -1.0], 1.0) == -2.0
    assert nstep_return([-1.0, -1.0], 0.9, bootstrap=-3.0) == pytest.approx(-1 - 0.9 - 0.81 * 3)
    assert nstep_return([1.0, 2.0, 3.0], 0.5, bootstrap=8.0) == pytest.approx(1 + 1 + 0.75 + 1.0)


def test_one_two_step_update_by_hand():
    # two steps, the step limit treated as terminal: tau = 0 gets G = R1 + R2, tau = 1 gets G = R2
    cfg = SarsaConfig(n=2, alpha=0.5, episodes=1, max_episode_steps=2, truncation="terminal", seed=4)
    result = train_sarsa(cfg)
    coder = cfg.tile_coder()
    env = gymnasium.make("MountainCar-v0")
    obs0, _ = env.reset(seed=cfg.seed)  # the run's first start
    rng = np.random.default_rng((cfg.seed, 1))
    w = np.zeros((3, coder.n_features))
    s0 = coder.indices(obs0)
    a0 = int(epsilon_greedy(np.zeros((1, 3)), 0.0, rng.random((1, 2)))[0])  # all ties: a random action
    obs1, r1, *_ = env.step(a0)
    s1 = coder.indices(obs1)
    a1 = int(epsilon_greedy(np.zeros((1, 3)), 0.0, rng.random((1, 2)))[0])
    obs2, r2, *_ = env.step(a1)
    step = 0.5 / 8
    w[a0, s0] += step * ((r1 + r2) - 0.0)  # q(S0, A0) = 0 before the first update
    q1 = w[a1, s1].sum()  # S1 shares tiles with S0: if A1 == A0 it already moved
    w[a1, s1] += step * (r2 - q1)
    np.testing.assert_allclose(result.weights, w, rtol=0, atol=1e-15)
    assert result.episode_lengths.tolist() == [2] and result.episode_returns.tolist() == [-2.0]
    assert result.terminated.tolist() == [False]


def test_truncation_bootstraps_from_the_last_state():
    # with one step and n = 1: the update of (S0, A0) uses R1 + q(S1, A1), which is 0 with zero weights,
    # so both modes agree on the first episode; the second episode sees the first one's weights
    boot = train_sarsa(SarsaConfig(episodes=3, max_episode_steps=5, seed=1))
    term = train_sarsa(SarsaConfig(episodes=3, max_episode_steps=5, seed=1, truncation="terminal"))
    assert not boot.terminated.any()
    assert not np.array_equal(boot.weights, term.weights)


def test_epsilon_greedy_breaks_ties_at_random_and_explores():
    u = np.random.default_rng(0).random((60_000, 2))
    q = np.tile([1.0, 3.0, 3.0, 0.0], (60_000, 1))
    greedy = np.bincount(epsilon_greedy(q, 0.0, u), minlength=4) / 60_000
    np.testing.assert_allclose(greedy, [0, 0.5, 0.5, 0], atol=0.01)
    mixed = np.bincount(epsilon_greedy(q, 0.2, u), minlength=4) / 60_000
    np.testing.assert_allclose(mixed, [0.05, 0.45, 0.45, 0.05], atol=0.01)
    assert (epsilon_greedy(q, 1.0, u) == np.floor(u[:, 1] * 4)).all()


def test_action_values_sum_the_active_weights():
    w = np.arange(12.0).reshape(2, 6)
    idx = np.array([[0, 3], [1, 5]])
    np.testing.assert_array_equal(action_values(w, idx), [[0 + 3, 6 + 9], [1 + 5, 7 + 11]])


def test_determinism_under_a_seed():
    cfg = SarsaConfig(episodes=4, n=4, epsilon=0.1, max_episode_steps=400)
    a, b, c = train_sarsa(cfg), train_sarsa(cfg), train_sarsa(cfg, seed=1)
    assert np.array_equal(a.episode_lengths, b.episode_lengths) and np.array_equal(a.weights, b.weights)
    assert not np.array_equal(a.weights, c.weights)


@pytest.mark.slow
def test_mountain_car_smoke_beats_a_random_policy():
    result = train_sarsa(SarsaConfig(n=4, episodes=12, max_episode_steps=1000, seed=0))
    random_policy = evaluate_policies(lambda obs: np.full((len(obs), 3), 1 / 3), 5, env_id="MountainCar-v0",
                                      env_kwargs={"max_episode_steps": 1000})
    # (a frozen greedy policy this young can still circle in the valley: online learning is what gets it out)
    assert result.episode_lengths[-3:].mean() < random_policy.lengths.mean() - 300
    assert result.terminated[-3:].all()


def test_policy_cost_to_go_and_snapshots():
    result = train_sarsa(SarsaConfig(episodes=2, snapshots=(1, 2), seed=0))
    assert set(result.snapshots) == {1, 2} and np.array_equal(result.snapshots[2], result.weights)
    policy = result.policy
    assert isinstance(policy, SarsaPolicy) and policy.n_actions == 3
    obs = np.array([[-0.5, 0.0], [0.3, 0.05]], dtype=np.float32)
    np.testing.assert_array_equal(policy.cost_to_go(obs), -policy.q_values(obs).max(-1))
    assert policy.act(obs).dtype == np.int64


def test_acrobot_features_recover_the_angles():
    th = np.array([[0.3, -2.0, 1.5, -7.0]])
    obs = np.array([[np.cos(0.3), np.sin(0.3), np.cos(-2.0), np.sin(-2.0), 1.5, -7.0]])
    np.testing.assert_allclose(acrobot_angles(obs), th, atol=1e-12)


def test_tile_coder_of_a_config():
    coder = SarsaConfig(env_id="CartPole-v1", tiles_per_dim=(4, 6, 8, 6)).tile_coder()
    assert isinstance(coder, TileCoder) and coder.d == 4 and coder.tiles_per_dim.tolist() == [4, 6, 8, 6]


@pytest.mark.parametrize("field, value, match", [
    ("n", 0, "n must be >= 1"), ("alpha", 0.0, "alpha must be a finite number > 0"),
    ("alpha", -0.1, "alpha must be"), ("epsilon", 1.5, r"epsilon must be in \[0, 1\]"),
    ("epsilon", -0.1, "epsilon must be"), ("env_id", "LunarLander-v3", "unknown environment 'LunarLander-v3'"),
    ("gamma", 1.1, "gamma"), ("max_episode_steps", 0, "max_episode_steps"), ("truncation", "cut", "truncation"),
    ("snapshots", (0,), "snapshots"), ("alpha_decay", 0.0, "alpha_decay"),
    ("initial_value", float("inf"), "initial_value must be a finite number"),
])
def test_bad_config_is_named(field, value, match):
    with pytest.raises(ValueError, match=match):
        SarsaConfig(**{field: value})


def test_bad_box_and_types_are_named():
    with pytest.raises(ValueError, match="low must be < high"):
        SarsaConfig(low=(0.6, -0.07), high=(-1.2, 0.07))
    with pytest.raises(ValueError, match="same size"):
        SarsaConfig(low=(-1.2, -0.07, 0.0), high=(0.6, 0.07))
    with pytest.raises(TypeError, match="n must be an integer"):
        SarsaConfig(n=2.0)


def test_initial_value_is_every_q_before_learning():
    cfg = SarsaConfig(env_id="CartPole-v1", episodes=1, max_episode_steps=1, gamma=0.99, initial_value=100.0)
    w0 = np.full((2, cfg.tile_coder().n_features), 100.0 / 8)
    states = np.random.default_rng(0).uniform(-0.05, 0.05, (5, 4))
    np.testing.assert_allclose(SarsaPolicy(w0, cfg.tile_coder(), cfg.env_id).q_values(states), 100.0)
    # bootstrapped at the step limit from q(S1, A1) = 100, the first error is 1 + 0.99 * 100 - 100 = 0: nothing moves
    assert np.array_equal(train_sarsa(cfg).weights, w0)
    # the limit as terminal: the error is 1 - 100, and only the first state-action's 8 weights move, by alpha/8 of it
    result = train_sarsa(cfg, truncation="terminal")
    moved = np.flatnonzero(result.weights != 100.0 / 8)
    assert moved.size == 8
    np.testing.assert_allclose(result.weights.flat[moved], 100.0 / 8 + 0.5 / 8 * (1 - 100.0))
    zero = train_sarsa(cfg, truncation="terminal", initial_value=0.0)
    np.testing.assert_array_equal(np.flatnonzero(zero.weights), moved)
    np.testing.assert_allclose(zero.weights.flat[moved], 0.5 / 8 * 1.0)


def test_saved_policies_load_as_the_same_greedy_policies(tmp_path):
    results = [train_sarsa(SarsaConfig(env_id="CartPole-v1", episodes=3, max_episode_steps=100, gamma=0.99,
                                       epsilon=0.2, seed=s)) for s in (0, 1)]
    path = tmp_path / "cartpole_policies.npz"
    save_sarsa_policies(path, [r.policy for r in results])
    loaded = load_sarsa_policies(path)
    states = np.random.default_rng(1).uniform(-0.3, 0.3, (200, 4))
    for r, p in zip(results, loaded):
        assert p.env_id == "CartPole-v1" and np.array_equal(p.weights, r.weights)
        np.testing.assert_array_equal(p.q_values(states), r.policy.q_values(states))
    with np.load(path, allow_pickle=False) as f:  # arrays only: it loads without pickle
        assert f["weights"].shape == (2, 2, results[0].policy.coder.n_features)


def test_saving_and_loading_bad_input_is_named(tmp_path):
    a = train_sarsa(SarsaConfig(env_id="CartPole-v1", episodes=1, max_episode_steps=5)).policy
    b = train_sarsa(SarsaConfig(env_id="CartPole-v1", episodes=1, max_episode_steps=5, tiles_per_dim=4)).policy
    with pytest.raises(ValueError, match="another environment, tile coder"):
        save_sarsa_policies(tmp_path / "x.npz", [a, b])
    with pytest.raises(ValueError, match="at least one"):
        save_sarsa_policies(tmp_path / "x.npz", [])
    with pytest.raises(FileNotFoundError, match="no saved SARSA policies"):
        load_sarsa_policies(tmp_path / "missing.npz")
    np.savez(tmp_path / "other.npz", weights=np.zeros(3))
    with pytest.raises(ValueError, match="not a SARSA policy file"):
        load_sarsa_policies(tmp_path / "other.npz")


def test_the_step_size_decays_per_update_or_per_episode():
    """Report 004 says both "after each step" and "after each epoch": SarsaConfig.alpha_decay_per runs either."""
    from dataclasses import replace

    from cartpole_course.rl import SarsaConfig, train_sarsa
    from cartpole_course.rl.sarsa_batched import train_batched

    base = SarsaConfig(env_id="CartPole-v1", episodes=3, seed=0, max_episode_steps=100)
    plain = train_sarsa(base)
    per_episode = train_sarsa(replace(base, alpha_decay=0.5, alpha_decay_per="episode"))
    per_update = train_sarsa(replace(base, alpha_decay=0.5))
    # per episode: the first episode learns with the full step, so it is the plain run's; later ones are not
    assert per_episode.episode_returns[0] == plain.episode_returns[0]
    assert not np.array_equal(per_episode.weights, plain.weights)
    assert not np.array_equal(per_episode.weights, per_update.weights)
    # a factor of 1 is no decay under either schedule, bit for bit
    same = train_sarsa(replace(base, alpha_decay=1.0, alpha_decay_per="episode"))
    assert np.array_equal(same.weights, plain.weights)
    with pytest.raises(ValueError, match="alpha_decay_per must be 'update' or 'episode'"):
        SarsaConfig(alpha_decay_per="epoch")
    with pytest.raises(ValueError, match="per update only"):
        train_batched([replace(base, alpha_decay=0.5, alpha_decay_per="episode")])
