"""The reports' rewards on hand-computed transitions, the registry, and the slide task's checkpoints."""

import gymnasium as gym
import numpy as np
import pytest

from cartpole_course.envs import ENV_ID
from cartpole_course.rl import (
    REWARDS,
    CartPoleVecEnv,
    Reward,
    SlideReward,
    balance_reward,
    biased_reward,
    default_reward,
    get_reward,
    oscillation_reward,
    oscillation_v2_reward,
    slide_reward,
)


def s(x=0.0, x_dot=0.0, theta=0.0, theta_dot=0.0):
    return np.array([x, x_dot, theta, theta_dot])


A = np.array(0)  # the action does not enter any of the reports' rewards


def test_default_is_one_per_step_batched():
    r = default_reward(np.zeros((3, 2, 4)), np.zeros((3, 2)), np.ones((3, 2, 4)))
    assert r.shape == (3, 2) and np.all(r == 1.0)


@pytest.mark.parametrize(
    "next_state, x0, expected",
    [
        (s(0.5, -0.2, 0.1), 0.0, 1 - 0.25 - 0.1 - 0.02),
        (s(0.5, -0.2, 0.1), -1.0, 1 - 0.75 - 0.1 - 0.02),
        (s(-1.0), -1.0, 1.0),  # at x0, upright, at rest: the maximum
    ],
)
def test_balance(next_state, x0, expected):
    assert balance_reward(s(), A, next_state, x0=x0) == pytest.approx(expected, abs=1e-15)
    assert get_reward("balance", x0=x0)(s(), A, next_state) == pytest.approx(expected, abs=1e-15)


@pytest.mark.parametrize(
    "prev_v, next_state, expected",
    [
        (0.3, s(2.2, -0.5, 0.15), 1.0 + 0.5 - 2 * 0.15 - 3 * 0.2),  # reversal, big angle, near the edge
        (0.3, s(0.0, 0.4, -0.05), 0.1 + 0.4 - 0.05),  # same direction, small angle
        (-0.3, s(-2.1, 0.2, 0.1), 1.0 + 0.2 - 0.1 - 3 * 0.1),  # 0.1 is not > 0.1: single penalty
        (0.0, s(0.0, 0.2), 0.1 + 0.2),  # from rest is not a reversal
    ],
)
def test_oscillation_uses_previous_velocity(prev_v, next_state, expected):
    assert oscillation_reward(s(x_dot=prev_v), A, next_state) == pytest.approx(expected, abs=1e-12)


def test_oscillation_v2():
    assert oscillation_v2_reward(s(), A, s(x_dot=-1.5)) == 2.5


@pytest.mark.parametrize(
    "x, c, expected",
    [(1.02, 1.0, 1 + 1 - 0.02 + 5), (-1.0, 1.0, 0.0), (0.0, -0.5, 1.0), (-0.45, -0.5, 1.0 + 0.5 - 0.05 + 5)],
)
def test_biased(x, c, expected):
    assert biased_reward(s(), A, s(x), c=c) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    "next_state, checkpoint, expected",
    [
        (s(-1.77, -0.6), -1.8, 4 - 0.03 + 1 + 500),  # reached, fast
        (s(2.3, 0.1), -1.8, 4 - 4.1 - 100),  # far side, beyond 2.2
        (s(0.0, 0.5), 1.8, 4 - 1.8),  # 0.5 is not > 0.5
    ],
)
def test_slide_formula(next_state, checkpoint, expected):
    assert slide_reward(s(), A, next_state, checkpoint=checkpoint) == pytest.approx(expected, abs=1e-12)


def test_rewards_are_batched():
    rng = np.random.default_rng(0)
    states, nexts = rng.normal(size=(2, 5, 7, 4))
    for name in REWARDS:
        r = get_reward(name)
        out = r.step(states.reshape(-1, 4), np.zeros(35, dtype=int), nexts.reshape(-1, 4), r.reset(35))[0]
        one = [r.step(states.reshape(-1, 4)[i:i + 1], np.zeros(1, dtype=int), nexts.reshape(-1, 4)[i:i + 1],
                      r.reset(1))[0][0] for i in range(35)]
        np.testing.assert_array_equal(out, one, err_msg=name)


# ------------------------------------------------------------- registry
def test_registry_names():
    assert REWARDS == ("default", "balance", "oscillation", "oscillation_v2", "biased", "slide", "blog_ac")
    for name in REWARDS:
        assert get_reward(name).name == name


def test_unknown_reward_lists_known_ones():
    known = r"known rewards: 'default', 'balance', 'oscillation', 'oscillation_v2', 'biased', 'slide', 'blog_ac'"
    with pytest.raises(ValueError, match=r"unknown reward 'balanse'; " + known):
        get_reward("balanse")


def test_bad_reward_parameters():
    with pytest.raises(TypeError, match="reward 'balance' does not take parameters \\['y0'\\]"):
        get_reward("balance", y0=1.0)
    with pytest.raises(ValueError, match=r"\|c\| < 2.4"):
        get_reward("biased", c=3.0)
    with pytest.raises(TypeError, match="x0 must be a number"):
        get_reward("balance", x0="left")
    with pytest.raises(ValueError, match="at least two finite positions"):
        get_reward("slide", checkpoints=(1.0,))
    with pytest.raises(TypeError, match="parameters .* given with a Reward object"):
        get_reward(get_reward("default"), x0=1.0)


# ------------------------------------------------------ slide checkpoints
def test_slide_memory_switches_and_one_hot_follows():
    r = SlideReward()
    k = r.reset(3)
    np.testing.assert_array_equal(r.extras(k), [[1, 0]] * 3)  # everyone heads left first
    nxt = np.array([s(-1.79), s(1.79), s(0.0)])  # reaches -1.8 / is at the wrong checkpoint / nowhere
    reward, k = r.step(nxt, np.zeros(3, dtype=int), nxt, k)
    np.testing.assert_array_equal(k, [1, 0, 0])
    np.testing.assert_array_equal(r.extras(k), [[0, 1], [1, 0], [1, 0]])
    assert reward[0] == pytest.approx(4 - 0.01 + 500) and reward[1] == pytest.approx(4 - 3.59)
    nxt = np.array([s(1.8), s(1.8), s(-1.8)])
    reward, k = r.step(nxt, np.zeros(3, dtype=int), nxt, k)
    np.testing.assert_array_equal(k, [0, 0, 1])  # 0 reached +1.8 and turns back; 2 reached -1.8
    assert reward[0] == pytest.approx(504) and reward[2] == pytest.approx(504)


def test_slide_one_hot_in_the_vector_env():
    env = CartPoleVecEnv(2, reward="slide")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2, 6) and env.single_observation_space.contains(obs[0])
    np.testing.assert_array_equal(obs[:, 4:], [[1, 0], [1, 0]])
    env.set_state(np.array([s(-1.79), s(0.0)]))  # x_dot = 0: Euler keeps x for one step
    obs, reward, *_ = env.step(np.array([0, 1]))
    np.testing.assert_array_equal(obs[:, 4:], [[0, 1], [1, 0]])
    assert reward[0] > 500 > reward[1]
    env.set_state(s(1.79), mask=np.array([True, False]))
    obs, reward, *_ = env.step(np.array([0, 1]))
    np.testing.assert_array_equal(obs[0, 4:], [1, 0])  # back to "go left"
    env.reset()
    assert np.array_equal(env.memory, [0, 0])


def test_slide_memory_resets_with_autoreset():
    env = CartPoleVecEnv(1, reward="slide", max_episode_steps=2)
    env.reset(seed=0)
    env.set_state(s(-1.79))
    env.step(np.array([0]))
    assert env.memory[0] == 1
    _, _, _, truncated, _ = env.step(np.array([0]))
    assert truncated[0]
    obs, reward, *_ = env.step(np.array([0]))  # the autoreset step
    assert env.memory[0] == 0 and reward[0] == 0.0 and np.array_equal(obs[0, 4:], [1, 0])


@pytest.mark.parametrize("name, kwargs", [("slide", {}), ("oscillation", {}), ("balance", {"x0": -1.0})])
def test_single_env_equals_vector_env_on_any_reward(name, kwargs):
    reward = get_reward(name, **kwargs)
    single = gym.make(ENV_ID, max_episode_steps=100, reward=name, reward_kwargs=kwargs)
    vec = CartPoleVecEnv(1, reward=reward, max_episode_steps=100)
    rng = np.random.default_rng(5)
    for episode in range(3):
        o1, _ = single.reset(seed=7 if episode == 0 else None)
        o2, _ = vec.reset(seed=7) if episode == 0 else vec.reset()
        np.testing.assert_array_equal(o1, o2[0])
        done = False
        while not done:
            a = int(rng.integers(2))
            o1, r1, t1, tr1, _ = single.step(a)
            o2, r2, t2, tr2, _ = vec.step(np.array([a]))
            np.testing.assert_array_equal(o1, o2[0])
            assert (r1, t1, tr1) == (r2[0], t2[0], tr2[0])
            done = t1 or tr1
    assert single.observation_space.shape == (4 + reward.n_extra_obs,)


def test_custom_callable_reward():
    env = CartPoleVecEnv(3, reward=lambda st, a, nx: -np.abs(nx[..., 0]))
    env.reset(seed=0)
    _, r, *_ = env.step(np.array([0, 1, 0]))
    np.testing.assert_array_equal(r, -np.abs(env.state[:, 0]))
    assert isinstance(env.reward, Reward)
