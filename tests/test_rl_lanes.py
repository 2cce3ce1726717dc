"""The batched ports equal Gymnasium's environments step for step, bit for bit."""

import gymnasium
import numpy as np
import pytest

from cartpole_course.envs import ENV_ID
from cartpole_course.rl import AcrobotLanes, CartPoleLanes, MountainCarLanes


def _pump(obs, rng):
    """MountainCar: push with the velocity (reaches the goal), with some random actions."""
    a = np.where(obs[:, 1] >= 0, 2, 0)
    return np.where(rng.random(a.size) < 0.3, rng.integers(0, 3, a.size), a)


@pytest.mark.parametrize("env_id, cls, steps", [("MountainCar-v0", MountainCarLanes, 1500),
                                                ("Acrobot-v1", AcrobotLanes, 1000),
                                                (ENV_ID, CartPoleLanes, 600)])
def test_lanes_equal_gymnasium(env_id, cls, steps):
    seeds = [0, 1, 2, 12345]
    lanes = cls(seeds)
    envs = [gymnasium.make(env_id, max_episode_steps=-1) for _ in seeds]
    every = np.arange(len(seeds))
    obs = lanes.reset(every)
    np.testing.assert_array_equal(obs, np.stack([e.reset(seed=s)[0] for e, s in zip(envs, seeds)]))
    assert obs.dtype == np.float32
    rng = np.random.default_rng(5)
    ends = 0
    for _ in range(steps):
        a = _pump(obs, rng) if cls is MountainCarLanes else rng.integers(0, lanes.n_actions, len(seeds))
        obs, r, term = lanes.step(every, a)
        out = [e.step(int(ai)) for e, ai in zip(envs, a)]
        np.testing.assert_array_equal(obs, np.stack([o[0] for o in out]))
        np.testing.assert_array_equal(r, [o[1] for o in out])
        np.testing.assert_array_equal(term, [o[2] for o in out])
        if term.any():
            done = np.flatnonzero(term)
            ends += done.size
            obs[done] = lanes.reset(done)
            np.testing.assert_array_equal(obs[done], np.stack([envs[i].reset()[0] for i in done]))
    assert ends > 0 or cls is AcrobotLanes  # random Acrobot episodes are long


def test_a_subset_of_lanes_steps_alone():
    lanes = MountainCarLanes([0, 1, 2])
    lanes.reset(np.arange(3))
    before = lanes.state.copy()
    lanes.step(np.array([1]), np.array([2]))
    assert np.array_equal(lanes.state[[0, 2]], before[[0, 2]]) and not np.array_equal(lanes.state[1], before[1])


def test_lanes_need_seeds():
    with pytest.raises(ValueError, match="at least one seed"):
        AcrobotLanes([])
