"""The Gymnasium environment: exactly CartPole-v1 by default, a view of a configurable CartPoleTask."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from cartpole_course import CartPoleParams, step
import math

from cartpole_course.envs import ENV_ID, CartPoleEnv
from cartpole_course.task import CartPoleTask


def make_pair(integrator="euler"):
    ours = gym.make(ENV_ID, params=CartPoleParams(integrator=integrator))
    theirs = gym.make("CartPole-v1")
    theirs.unwrapped.kinematics_integrator = integrator
    return ours, theirs


def run_both(ours, theirs, seed, choose, extra_steps=0):
    """Step both with the same actions until the episode ends; compare every output exactly."""
    obs_a, info_a = ours.reset(seed=seed)
    obs_b, info_b = theirs.reset(seed=seed)
    assert obs_a.dtype == obs_b.dtype == np.float32
    np.testing.assert_array_equal(obs_a, obs_b)
    assert info_a == info_b
    n, done, after = 0, False, 0
    while not done or after < extra_steps:
        if done:
            after += 1
        action = choose(obs_a)
        out_a, out_b = ours.step(action), theirs.step(action)
        np.testing.assert_array_equal(out_a[0], out_b[0])
        assert out_a[0].dtype == np.float32
        assert out_a[1:4] == out_b[1:4], (n, out_a[1:4], out_b[1:4])
        assert type(out_a[1]) is type(out_b[1])
        obs_a, n = out_a[0], n + 1
        done = done or out_a[2] or out_a[3]
    return n, out_a


@pytest.mark.parametrize("integrator", ["euler", "semi-implicit"])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_random_actions_equal_gymnasium(integrator, seed):
    ours, theirs = make_pair(integrator)
    rng = np.random.default_rng(100 + seed)
    n, last = run_both(ours, theirs, seed, lambda obs: int(rng.integers(2)))
    assert last[2] and not last[3] and n < 500  # a random policy falls


@pytest.mark.parametrize("integrator", ["euler", "semi-implicit"])
@pytest.mark.parametrize("seed", [10, 11])
def test_balancing_policy_equal_gymnasium_through_truncation(integrator, seed, lqr_gain):
    ours, theirs = make_pair(integrator)
    rng = np.random.default_rng(seed)

    def choose(obs):  # the LQR force thresholded to the two actions, 10 % random
        if rng.random() < 0.1:
            return int(rng.integers(2))
        return int(lqr_gain @ obs > 0.0)

    n, last = run_both(ours, theirs, seed, choose)
    assert n == 500 and last[3] and not last[2]


def test_reward_after_termination_equals_gymnasium():
    ours, theirs = make_pair()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # both warn about stepping after termination
        _, last = run_both(ours, theirs, 4, lambda obs: 1, extra_steps=3)
    assert last[1] == 0.0 and last[2]


def test_registered_like_cartpole_v1():
    spec = gym.spec(ENV_ID)
    assert spec.max_episode_steps == gym.spec("CartPole-v1").max_episode_steps == 500
    assert spec.reward_threshold == gym.spec("CartPole-v1").reward_threshold
    env = gym.make(ENV_ID)
    assert env.observation_space == gym.make("CartPole-v1").observation_space
    assert env.action_space == gym.make("CartPole-v1").action_space


def strict_check_env(env):
    """check_env, with every warning an error except the infinite observation bounds that
    Gymnasium's own CartPole-v1 has too (we keep its observation space)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*(minimum|maximum) value is .?infinity")
        check_env(env)


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"render_mode": "rgb_array"},
        {"forces": (-10.0, 0.0, 10.0), "params": {"integrator": "rk4"}},
    ],
)
def test_check_env_passes(kwargs):
    strict_check_env(gym.make(ENV_ID, **kwargs).unwrapped)


def test_cos_sin_observation_passes_check_env():
    env = gym.make(ENV_ID, observation="cos_sin")
    strict_check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    s = env.unwrapped.state
    assert obs.shape == (5,) and obs.dtype == np.float32
    np.testing.assert_array_equal(obs, np.array([s[0], s[1], np.cos(s[2]), np.sin(s[2]), s[3]], dtype=np.float32))


# ------------------------------------------------------------ configurable
def test_three_actions():
    env = gym.make(ENV_ID, forces=(-10, 0, 10))
    assert env.action_space.n == 3
    env.reset(seed=0)
    s = env.unwrapped.state.copy()
    env.step(1)
    np.testing.assert_array_equal(env.unwrapped.state, step(s, 0.0))
    env.step(2)
    np.testing.assert_array_equal(env.unwrapped.state, step(step(s, 0.0), 10.0))


def test_custom_reward_and_limits():
    def reward(s, a, s2):  # a batched reward: arrays of transitions
        return -np.abs(s2[..., 0])

    env = gym.make(ENV_ID, reward=reward, x_limit=0.2, theta_limit=math.inf)
    env.reset(seed=1)
    terminated = False
    while not terminated:
        _, r, terminated, truncated, _ = env.step(1)
        s = env.unwrapped.state
        assert r == -abs(s[0])
    assert abs(s[0]) > 0.2


def test_no_angle_limit_lets_the_pole_turn_over():
    env = CartPoleEnv(x_limit=4.8, theta_limit=math.inf)
    env.reset(seed=0)
    env.set_state([0.0, 0.0, 3.0, 0.0])
    _, _, terminated, _, _ = env.step(0)
    assert not terminated and env.observation_space.contains(env._observation())


def test_default_termination_is_gymnasium_thresholds():
    task = CartPoleTask(params=CartPoleParams(x_threshold=1.0))
    states = np.array([[1.1, 0, 0, 0], [0.9, 0, 0.1, 0], [0.0, 0, -0.25, 0]])
    assert task.terminated(states).tolist() == [True, False, True]


def test_episode_length():
    env = gym.make(ENV_ID, max_episode_steps=20)  # gymnasium's TimeLimit
    env.reset(seed=0)
    outs = [env.step(i % 2) for i in range(20)]
    assert [o[3] for o in outs] == [False] * 19 + [True]
    direct = CartPoleEnv(max_episode_steps=10)  # no wrapper: the env truncates itself
    direct.reset(seed=0)
    outs = [direct.step(i % 2) for i in range(10)]
    assert [o[3] for o in outs] == [False] * 9 + [True]


def test_params_reach_the_physics():
    params = CartPoleParams.blog(integrator="rk4")
    env = CartPoleEnv(params=params)
    env.reset(seed=0)
    s = env.state.copy()
    env.step(0)
    np.testing.assert_array_equal(env.state, step(s, -params.force_mag, params))
    assert env.forces == (-10.0, 10.0)


def test_reset_bounds_and_options():
    env = CartPoleEnv(reset_bounds=(-0.2, 0.2))
    env.reset(seed=0, options={"low": 0.1, "high": 0.15})
    assert np.all((env.state >= 0.1) & (env.state <= 0.15))
    env.reset(seed=0)
    assert np.all(np.abs(env.state) <= 0.2) and np.any(np.abs(env.state) > 0.05)


def test_set_state():
    env = CartPoleEnv()
    env.reset(seed=0)
    env.set_state([0.0, 0.0, 0.3, 0.0])
    _, _, terminated, _, _ = env.step(0)
    assert terminated


def test_render_rgb_array():
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (400, 600, 3) and frame.dtype == np.uint8
    assert frame.min() < 100 and frame.max() == 255  # something dark on white
    env.close()


def test_render_without_mode_warns():
    env = CartPoleEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="without a render mode"):
        assert env.render() is None


# --------------------------------------------------------------- bad inputs
@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        ({"params": {"integrator": "leapfrog"}}, ValueError, r"CartPoleParams\.integrator must be one of"),
        ({"params": {"length": -1.0}}, ValueError, r"CartPoleParams\.length must be finite and > 0"),
        ({"params": "euler"}, TypeError, r"params must be a CartPoleParams"),
        ({"reward": 1.0}, TypeError, r"reward must be a name, a Reward or a callable"),
        ({"reward": "speed"}, ValueError, r"unknown reward 'speed'; known rewards"),
        ({"reward_kwargs": {"x0": 1.0}}, TypeError, r"reward 'default' does not take parameters"),
        ({"x_limit": "wide"}, TypeError, r"x_limit must be a number"),
        ({"theta_limit": -1.0}, ValueError, r"theta_limit must be > 0"),
        ({"observation": "pixels"}, ValueError, r"observation must be one of \('state', 'cos_sin'\)"),
        ({"colour": "red"}, TypeError, r"unknown task keywords \['colour'\]"),
        ({"forces": ()}, ValueError, r"forces must be a non-empty 1-d sequence"),
        ({"forces": [[-10.0, 10.0]]}, ValueError, r"forces must be a non-empty 1-d sequence"),
        ({"forces": (-10.0, np.nan)}, ValueError, r"forces must be finite"),
        ({"forces": ("left", "right")}, TypeError, r"forces must be a sequence of numbers"),
        ({"max_episode_steps": 0}, ValueError, r"max_episode_steps must be >= 1"),
        ({"max_episode_steps": 2.5}, TypeError, r"max_episode_steps must be an integer"),
        ({"reset_bounds": (0.1, -0.1)}, ValueError, r"reset_bounds must be finite"),
        ({"reset_bounds": 0.05}, TypeError, r"reset_bounds must be a pair"),
        ({"render_mode": "human"}, ValueError, r"render_mode must be None or one of \['rgb_array'\]"),
    ],
)
def test_bad_constructor_arguments(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        CartPoleEnv(**kwargs)


def test_bad_step_calls():
    env = CartPoleEnv()
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        env.step(0)
    env.reset(seed=0)
    for action in (2, -1, 0.5, "left"):
        with pytest.raises(ValueError, match=r"action must be an integer in \[0, 2\)"):
            env.step(action)
    with pytest.raises(ValueError, match=r"state must have shape \(4,\)"):
        env.set_state(np.zeros((2, 4)))


@pytest.mark.parametrize(
    "reward, exc, match",
    [(lambda *a: "one", TypeError, r"the reward '<lambda>' must return numbers"),
     (lambda *a: np.nan, ValueError, r"the reward '<lambda>' returned a non-finite value")],
)
def test_bad_reward_values(reward, exc, match):
    env = CartPoleEnv(reward=reward)
    env.reset(seed=0)
    with pytest.raises(exc, match=match):
        env.step(0)


def test_pickles_after_rendering():
    import pickle

    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    env.render()
    copy = pickle.loads(pickle.dumps(env))
    np.testing.assert_array_equal(copy.reset(seed=3)[0], env.reset(seed=3)[0])
    assert copy.render().shape == (400, 600, 3)
