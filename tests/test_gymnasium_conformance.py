"""Gymnasium's own environment tests, run on every environment id the package registers.

Gymnasium checks its environments in ``tests/envs/test_envs.py`` (upstream,
Farama-Foundation/Gymnasium) with four tests: ``check_env`` with no
unexpected warning, the passive environment checker of ``gymnasium.make``, a
determinism rollout of two environments made with the same seed, and a pickle
round trip. The test file is not shipped in Gymnasium's wheel or sdist, so
these are the same four tests, with Gymnasium's own checkers
(``check_env``, ``data_equivalence``, ``make``'s passive checker), on our ids
and on configured variants made with ``gymnasium.make(id, **kwargs)``. The
vector environment registered as the ids' ``vector_entry_point`` is checked
against ``SyncVectorEnv`` over the single environment, transition for
transition.
"""

import math
import pickle
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

import cartpole_course  # noqa: F401  (registers the ids)
from cartpole_course import CartPoleParams
from cartpole_course.rl import CartPoleVecEnv

OUR_IDS = sorted(i for i in gym.registry if i.startswith("cartpole_course/"))

# Gymnasium's CHECK_ENV_IGNORE_WARNINGS: the infinite bounds its own CartPole-v1 has too.
CHECK_ENV_IGNORE = [
    "A Box observation space minimum value is -infinity. This is probably too low.",
    "A Box observation space maximum value is infinity. This is probably too high.",
]
PASSIVE_IGNORE = re.compile(r"The environment (.*?) is out of date")

#: Configured variants, each through gymnasium.make(id, **kwargs) and make_vec(id, **kwargs).
VARIANTS = {
    "default": {},
    "three_actions": {"forces": (-10.0, 0.0, 10.0)},
    "slide": {"reward": "slide"},
    "balance_x0": {"reward": "balance", "reward_kwargs": {"x0": -1.0}, "max_episode_steps": 50},
    "blog": {"params": CartPoleParams.blog(), "forces": (-10.0, 0.0, 10.0), "reward": "blog_ac", "x_limit": 4.8,
             "theta_limit": math.inf, "observation": "cos_sin", "max_episode_steps": 80},
    "rk4_wide_start": {"params": {"integrator": "rk4"}, "reset_bounds": (-0.2, 0.2)},
}
CASES = [(i, v) for i in OUR_IDS for v in VARIANTS]


def test_the_package_registers_ids():
    assert "cartpole_course/CartPole-v1" in OUR_IDS


def _unexpected(caught, allowed):
    return [str(w.message) for w in caught if not allowed(str(w.message))]


@pytest.mark.parametrize("env_id, variant", CASES)
def test_all_env_api(env_id, variant):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make(env_id, **VARIANTS[variant]).unwrapped
        check_env(env, skip_render_check=True)
        env.close()
    assert _unexpected(caught, lambda m: any(ok in m for ok in CHECK_ENV_IGNORE)) == []


@pytest.mark.parametrize("env_id, variant", CASES)
def test_all_env_passive_env_checker(env_id, variant):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make(env_id, **VARIANTS[variant])
        env.reset()
        env.step(env.action_space.sample())
        env.close()
    assert _unexpected(caught, lambda m: PASSIVE_IGNORE.search(m) is not None) == []


@pytest.mark.parametrize("env_id, variant", CASES)
def test_env_determinism_rollout(env_id, variant):
    seed, steps = 0, 50
    env_1 = gym.make(env_id, disable_env_checker=True, **VARIANTS[variant])
    env_2 = gym.make(env_id, disable_env_checker=True, **VARIANTS[variant])
    obs_1, info_1 = env_1.reset(seed=seed)
    obs_2, info_2 = env_2.reset(seed=seed)
    assert data_equivalence(obs_1, obs_2, exact=True)
    env_1.action_space.seed(seed)
    for t in range(steps):
        action = env_1.action_space.sample()
        out_1, out_2 = env_1.step(action), env_2.step(action)
        assert data_equivalence(out_1[0], out_2[0], exact=True), t
        assert env_1.observation_space.contains(out_1[0]), t
        assert out_1[1:4] == out_2[1:4], t
        assert data_equivalence(out_1[4], out_2[4], exact=True), t
        if out_1[2] or out_1[3]:
            env_1.reset(seed=seed)
            env_2.reset(seed=seed)
    env_1.close()
    env_2.close()


@pytest.mark.parametrize("env_id, variant", CASES)
def test_pickle_env(env_id, variant):
    env = gym.make(env_id, **VARIANTS[variant])
    action = env.action_space.sample()
    env_reset = env.reset(seed=123)
    env_step = env.step(action)
    pickled = pickle.loads(pickle.dumps(env))
    assert data_equivalence(env_reset, pickled.reset(seed=123))
    assert data_equivalence(env_step, pickled.step(action))
    env.close()
    pickled.close()


# ------------------------------------------------------- the vector entry point
@pytest.mark.parametrize("env_id, variant", CASES)
def test_make_vec_vector_entry_point_equals_sync_vector_env(env_id, variant):
    kwargs = VARIANTS[variant]
    n = 4
    ours = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    assert isinstance(ours, CartPoleVecEnv)
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", **kwargs)
    assert ours.single_observation_space == sync.single_observation_space
    assert ours.single_action_space == sync.single_action_space
    obs_a, _ = ours.reset(seed=7)
    obs_b, _ = sync.reset(seed=7)
    np.testing.assert_array_equal(obs_a, obs_b)
    rng = np.random.default_rng(3)
    k = ours.single_action_space.n
    done_seen = 0
    for t in range(300):
        actions = rng.integers(0, k, size=n)
        a, b = ours.step(actions), sync.step(actions)
        np.testing.assert_array_equal(a[0], b[0], err_msg=f"observations, step {t}")
        np.testing.assert_array_equal(a[1], b[1], err_msg=f"rewards, step {t}")
        np.testing.assert_array_equal(a[2], b[2], err_msg=f"terminated, step {t}")
        np.testing.assert_array_equal(a[3], b[3], err_msg=f"truncated, step {t}")
        done_seen += int(np.sum(a[2] | a[3]))
    assert done_seen > 0  # the comparison crossed next-step autoresets
    ours.close()
    sync.close()


def test_make_vec_defaults_to_the_vector_entry_point():
    env = gym.make_vec("cartpole_course/CartPole-v1", num_envs=3)
    assert isinstance(env, CartPoleVecEnv) and env.max_episode_steps == 500
    assert gym.make_vec("cartpole_course/CartPole-v1", num_envs=2, max_episode_steps=20).max_episode_steps == 20


def test_vector_env_pickles():
    env = gym.make_vec("cartpole_course/CartPole-v1", num_envs=3, reward="slide")
    env.reset(seed=1)
    copy = pickle.loads(pickle.dumps(env))
    actions = np.array([0, 1, 1])
    np.testing.assert_array_equal(env.step(actions)[0], copy.step(actions)[0])
