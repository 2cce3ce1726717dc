"""The one harness of Part IV: Gymnasium's episodes, the basin map, common random numbers."""

import math

import gymnasium
import numpy as np
import pytest
import torch

from cartpole_course import CartPoleParams, linear_policy, metrics
from cartpole_course.basins import basin_of_attraction
from cartpole_course.compare import (ActionPolicy, ForcePolicy, Plant, balance_trial, grid_trial, lqr_design, run,
                                     swingup_trial)
from cartpole_course.rl import TEST_SEED, CartPoleTask, PolicyNetwork, RandomPolicy, evaluate_policies


def _networks(n=3, seed=0):
    return [PolicyNetwork(4, 2, generator=torch.Generator().manual_seed(seed + i)) for i in range(n)]


def test_balance_trial_starts_where_gymnasium_resets():
    trial = balance_trial(5)
    env = gymnasium.make("cartpole_course/CartPole-v1")
    for e in range(5):
        obs, _ = env.reset(seed=TEST_SEED + e)
        np.testing.assert_array_equal(trial.starts[e].astype(np.float32), obs)
    assert trial.x_limit == 2.4 and trial.theta_limit == CartPoleParams().theta_threshold


@pytest.mark.parametrize("greedy", [False, True])
def test_discrete_contestants_score_exactly_as_the_one_evaluator(greedy):
    nets = _networks(3) + [RandomPolicy(2)]
    trial = balance_trial(40, steps=200)
    ev = evaluate_policies(nets, 40, TEST_SEED, greedy=greedy, max_episode_steps=200)
    ours = run(ActionPolicy(nets[:3], CartPoleTask(), greedy=greedy), trial)
    np.testing.assert_array_equal(ours.lengths, ev.lengths[:3])
    np.testing.assert_array_equal(ours.failed, ev.terminated[:3])
    alone = run(ActionPolicy(nets[3], CartPoleTask(), greedy=greedy), trial)
    np.testing.assert_array_equal(alone.lengths, ev.lengths[3:])


def test_a_subset_of_episodes_scores_as_in_the_whole_trial():
    trial = balance_trial(30, bounds=(-0.2, 0.2), steps=150)
    policy = ActionPolicy(_networks(2), CartPoleTask())
    whole = run(policy, trial, Plant(sensor_noise=0.01))
    part = run(policy, trial.subset(np.array([3, 17, 29])), Plant(sensor_noise=0.01))
    for name in whole.ARRAYS:
        np.testing.assert_array_equal(getattr(part, name), getattr(whole, name)[:, [3, 17, 29]])


def test_grid_trial_is_the_basin_map():
    params = CartPoleParams()
    K = lqr_design(params)
    th, om = np.linspace(-1.0, 1.0, 9), np.linspace(-3.0, 3.0, 7)
    ref = basin_of_attraction(linear_policy(K), th, om, params, steps=300, force_limit=10.0)
    ours = run(ForcePolicy(linear_policy(K)), grid_trial(th, om, steps=300), Plant(params, force_limit=10.0))
    np.testing.assert_array_equal(ours.success[0].reshape(9, 7), ref.success)
    np.testing.assert_array_equal(ours.failed[0].reshape(9, 7), ref.left_track)


def test_measures_are_the_package_metrics():
    K = lqr_design(CartPoleParams())
    trial = balance_trial(6, bounds=(-0.2, 0.2), steps=400)
    ep = run(ForcePolicy(linear_policy(K)), trial, record=True)
    assert ep.success.all()
    np.testing.assert_array_equal(ep.settle_step[0], metrics.settling_step(ep.states[:, 0], tol=trial.tol))
    up = metrics.upright_time(np.arange(401) * 0.02, ep.states[:, 0], tol=0.05)
    np.testing.assert_allclose(np.where(ep.upright_step[0] >= 0, ep.upright_step[0] * 0.02, np.inf), up)
    np.testing.assert_allclose(ep.peak_force[0], np.abs(ep.forces[:, 0]).max(axis=0))
    np.testing.assert_allclose(ep.rms_force[0], np.sqrt((ep.forces[:, 0] ** 2).mean(axis=0)))
    within = (np.abs(ep.states[1:, 0, :, 0]) <= 0.25).mean(axis=0)
    np.testing.assert_allclose(ep.centre_fraction[0], within)


def test_actuator_limit_push_and_ideal_actuator():
    K = lqr_design(CartPoleParams())
    trial = swingup_trial(2, steps=20)
    clamped = run(ForcePolicy(linear_policy(K)), trial, Plant(force_limit=3.0), record=True)
    assert np.abs(clamped.forces).max() <= 3.0 and np.isclose(clamped.peak_force.max(), 3.0)
    zero = ForcePolicy(lambda s: np.zeros(s.shape[:-1]))
    pushed = run(zero, balance_trial(3, steps=50), Plant(push=2.0), record=True)
    assert np.all(pushed.forces == 0.0)  # the push is not the actuator's force
    free = run(zero, balance_trial(3, steps=50), record=True)
    assert np.all(pushed.states[-1, 0, :, 1] > free.states[-1, 0, :, 1])


def test_plant_and_trial_check_their_inputs():
    with pytest.raises(ValueError, match="force_limit"):
        Plant(force_limit=-1.0)
    with pytest.raises(ValueError, match="sensor_noise"):
        Plant(sensor_noise=-0.1)
    with pytest.raises(TypeError, match="params must be a CartPoleParams"):
        Plant(params={"length": 1.0})
    with pytest.raises(ValueError, match="starts must have shape"):
        balance_trial(2).__class__("x", np.zeros((3, 3)), 10, 2.4, math.inf, "hold", 0, np.arange(3), 0.1)
    bad = ForcePolicy(lambda s: np.zeros(3))
    with pytest.raises(ValueError, match="forces of shape"):
        run(bad, balance_trial(2, steps=5))
