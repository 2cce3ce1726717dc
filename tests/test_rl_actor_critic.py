"""The blog's actor-critic: its task, each switch, the pieces of the update, determinism and errors."""

import math
from dataclasses import fields, replace

import numpy as np
import pytest
import torch

from cartpole_course.rewards import blog_ac_reward, get_reward
from cartpole_course.rl import load_policy, save_policy
from cartpole_course.rl.actor_critic import (
    FIXES,
    ActorCriticConfig,
    DepthStats,
    MLPPolicy,
    ValueNetwork,
    actor_loss,
    blog_task,
    critic_loss,
    critic_targets,
    epoch_update,
    make_optimizers,
    shape_gradients,
    td_advantages,
    train,
)

SMALL = dict(epochs=3, rollouts=8, depth=120, progress=False)


def s(x=0.0, v=0.0, th=0.0, w=0.0):
    return np.array([[x, v, th, w]])


# ------------------------------------------------------------ the task
@pytest.mark.parametrize("state, expected", [
    (s(), 4.8 ** 2 / 100 + 2.0),                        # centred and upright: the maximum, 2.2304
    (s(x=3.0, th=math.pi / 2), (23.04 - 9.0) / 100 + 1.0),
    (s(x=-4.8, th=math.pi), 0.0),                        # at the edge, hanging down
    (s(x=4.81), 0.0),                                    # out of bounds: nothing
    (s(th=2 * math.pi + 0.3), 0.2304 + 1.0 + math.cos(0.3)),  # a pole that turned over is paid by its cosine
])
def test_blog_reward_on_hand_computed_states(state, expected):
    assert blog_ac_reward(s(), np.zeros(1), state)[0] == pytest.approx(expected, abs=1e-12)
    assert get_reward("blog_ac")(s(), np.zeros(1), state)[0] == pytest.approx(expected, abs=1e-12)


def test_blog_task_is_the_blogs_problem():
    task = blog_task()
    assert task.forces == (-10.0, 0.0, 10.0) and task.n_actions == 3
    assert task.params.length == 1.0 and task.params.dt == 0.02  # the blog's robot at 50 Hz
    assert task.x_limit == 4.8 and task.theta_limit == math.inf and task.max_episode_steps == 1000
    assert task.reward.name == "blog_ac" and task.reward.params == {"x_max": 4.8}
    states = np.array([[4.8, 0, 0, 0], [4.81, 0, 0, 0], [-4.81, 0, 0, 0], [0, 0, 50.0, 0]])
    np.testing.assert_array_equal(task.terminated(states), [False, True, True, False])  # no bound on theta


def test_observations_cos_sin_and_raw():
    state = np.array([[1.0, -0.5, math.pi / 3, 2.0]])
    np.testing.assert_allclose(blog_task(cos_sin=True).observe(state, None),
                               [[1.0, -0.5, 0.5, math.sqrt(3) / 2, 2.0]], rtol=1e-6)
    np.testing.assert_allclose(blog_task(cos_sin=False).observe(state, None), state, rtol=1e-6)
    turned = state + [0, 0, 2 * math.pi, 0]  # one full turn later: the same cos/sin, a different raw angle
    np.testing.assert_allclose(blog_task().observe(turned, None), blog_task().observe(state, None), atol=1e-6)
    assert blog_task(cos_sin=False).observe(turned, None)[0, 2] != pytest.approx(state[0, 2])


# ---------------------------------------------------------- the switches
def test_presets_and_without():
    assert ActorCriticConfig().fixes() == {f: True for f in FIXES}
    assert ActorCriticConfig.vanilla().fixes() == {f: False for f in FIXES}
    full = ActorCriticConfig.stabilised()
    for fix in FIXES:
        other = full.without(fix)
        changed = [f.name for f in fields(full) if getattr(full, f.name) != getattr(other, f.name)]
        assert changed == [fix]


def test_cos_sin_changes_only_the_observation():
    on, off = ActorCriticConfig(), ActorCriticConfig(cos_sin=False)
    assert on.task.obs_dim == 5 and off.task.obs_dim == 4
    assert on.task.replace(observation="state") == off.task


def test_standardize_off_targets_are_the_raw_reward_to_go():
    r_togo = np.array([[10.0, 20.0], [5.0, 0.0]])
    alive = np.array([[True, True], [True, False]])
    raw = critic_targets(ActorCriticConfig(standardize=False), None, r_togo, alive)
    np.testing.assert_array_equal(raw, [10.0, 20.0, 5.0])
    z = critic_targets(ActorCriticConfig(), DepthStats(2), r_togo, alive)
    sd0 = np.std([10.0, 20.0], ddof=1)
    np.testing.assert_allclose(z, [(10 - 15) / (sd0 + 1e-3), (20 - 15) / (sd0 + 1e-3), 0.0])


def test_standardized_targets_are_clamped():
    stats = DepthStats(1)
    stats.update(np.zeros((1, 50)), np.ones((1, 50), dtype=bool))
    z = critic_targets(ActorCriticConfig(max_standardized=2.0), stats, np.array([[1000.0, -1000.0]]),
                       np.ones((1, 2), dtype=bool))
    np.testing.assert_array_equal(z, [2.0, -2.0])


def test_huber_changes_only_the_critic_loss():
    u = torch.tensor([0.0, 0.0, 0.0])
    target = torch.tensor([0.5, 3.0, -10.0])
    square = critic_loss(ActorCriticConfig(huber=False), u, target, m=2)
    huber = critic_loss(ActorCriticConfig(huber=True, huber_delta=1.0), u, target, m=2)
    assert square.item() == pytest.approx((0.125 + 4.5 + 50.0) / 2)
    assert huber.item() == pytest.approx((0.125 + 2.5 + 9.5) / 2)  # quadratic inside delta, linear outside


def test_actor_loss_is_minus_discounted_advantage_times_log_prob():
    adv, disc, logp = torch.tensor([2.0, -1.0]), torch.tensor([1.0, 0.5]), torch.tensor([-0.1, -2.0])
    assert actor_loss(adv, disc, logp, m=4).item() == pytest.approx(-(2.0 * -0.1 + -1.0 * 0.5 * -2.0) / 4)


def test_td_advantage_by_hand():
    cfg = ActorCriticConfig(gamma=0.5, standardize=False, advantage="td")
    a = td_advantages(cfg, None, np.array([1.0, 2.0]), torch.tensor([3.0, 4.0]), torch.tensor([10.0, 10.0]),
                      np.array([True, False]), np.array([0, 1]))
    np.testing.assert_allclose(a.numpy(), [1 + 0.5 * 10 - 3, 2 - 4])  # U(s') = 0 where the rollout ended


def test_clamping_and_regularisation_shape_the_gradients():
    p = torch.nn.Parameter(torch.tensor([0.5, -2.0, 3.0]))
    for clip, reg, expected in ((False, False, [5.0, -0.1, 0.2]), (True, False, [1.0, -0.1, 0.2]),
                                (False, True, [5.05, -0.3, 0.5]), (True, True, [1.05, -0.3, 0.5])):
        p.grad = torch.tensor([5.0, -0.1, 0.2])
        shape_gradients(ActorCriticConfig(clip_gradients=clip, regularize=reg, max_gradient=1.0), [p], 0.1)
        np.testing.assert_allclose(p.grad.numpy(), expected, rtol=1e-6)


def test_adam_switch_picks_the_optimiser():
    pol, val = MLPPolicy(5), ValueNetwork(5)
    assert all(isinstance(o, torch.optim.Adam) for o in make_optimizers(ActorCriticConfig(), pol, val))
    sgd = make_optimizers(ActorCriticConfig(adam=False, sgd_learning_rate=0.02), pol, val)
    assert all(type(o) is torch.optim.SGD and o.param_groups[0]["lr"] == 0.02 for o in sgd)


def _epoch_batch(seed=0, T=30, m=6):
    rng = np.random.default_rng(seed)
    alive = np.ones((T, m), dtype=bool)
    ends = rng.integers(5, T + 1, size=m)
    for j, e in enumerate(ends):
        alive[e:, j] = False
    terminated = np.zeros((T, m), dtype=bool)
    terminated[ends[ends < T] - 1, np.flatnonzero(ends < T)] = True
    obs = rng.normal(size=(T + 1, m, 5)).astype(np.float32)
    actions = rng.integers(0, 3, size=(T, m))
    rewards = np.where(alive, rng.uniform(0, 2.23, size=(T, m)), 0.0)
    return obs, actions, rewards, alive, terminated


def _update(cfg, batch):
    gen = torch.Generator().manual_seed(0)
    policy, value = MLPPolicy(5, generator=gen), ValueNetwork(5, generator=gen)
    epoch_update(cfg, policy, value, make_optimizers(cfg, policy, value), DepthStats(cfg.depth), *batch)
    return [p.detach().clone() for p in policy.parameters()], [p.detach().clone() for p in value.parameters()]


def test_huber_does_not_touch_the_policy_update():
    batch = _epoch_batch()
    cfg = ActorCriticConfig(depth=30)
    pol_a, val_a = _update(cfg, batch)
    pol_b, val_b = _update(replace(cfg, huber=False), batch)
    assert all(torch.equal(a, b) for a, b in zip(pol_a, pol_b))
    assert not all(torch.equal(a, b) for a, b in zip(val_a, val_b))


# ------------------------------------------------------------ the pieces
def test_depth_stats_are_the_running_mean_and_std_of_each_depth():
    rng = np.random.default_rng(3)
    stats, seen = DepthStats(4), [[] for _ in range(4)]
    for T in (4, 2, 3, 4):
        r = rng.normal(10, 3, size=(T, 5))
        alive = rng.random((T, 5)) < 0.7
        stats.update(r, alive)
        for d in range(T):
            seen[d].extend(r[d, alive[d]])
    for d in range(4):
        np.testing.assert_allclose(stats.mean[d], np.mean(seen[d]), rtol=1e-12)
        np.testing.assert_allclose(stats.std[d], np.std(seen[d], ddof=1), rtol=1e-12)
        assert stats.count[d] == len(seen[d])


def test_networks_have_the_blogs_shapes():
    pol, val = MLPPolicy(5), ValueNetwork(5)
    assert [tuple(w.shape) for w in pol.weights] == [(32, 5), (32, 32), (3, 32)]
    assert [tuple(w.shape) for w in val.weights] == [(32, 5), (1, 32)]
    obs = torch.zeros(7, 5)
    assert pol.probabilities(obs).shape == (7, 3) and val(obs).shape == (7,)
    torch.testing.assert_close(pol.probabilities(obs).sum(-1), torch.ones(7))
    torch.testing.assert_close(pol.logits_fast(obs), pol(obs))


# -------------------------------------------------------- training runs
def test_determinism_under_a_seed():
    a, b, c = train(seed=4, **SMALL), train(seed=4, **SMALL), train(seed=5, **SMALL)
    for k in a.curves():
        np.testing.assert_array_equal(a.curves()[k], b.curves()[k])
    assert not np.array_equal(a.mean_depth, c.mean_depth)
    assert all(torch.equal(p, q) for p, q in zip(a.policy.parameters(), b.policy.parameters()))


def test_result_arrays():
    r = train(**SMALL)
    assert r.mean_depth.shape == r.mean_reward_to_go.shape == r.policy_grad_norm.shape == (3,)
    assert np.all((1 <= r.mean_depth) & (r.mean_depth <= 120))
    assert r.env_steps == pytest.approx(r.mean_depth.sum() * 8)
    np.testing.assert_array_equal(r.episode_returns, r.mean_return)


def test_td_advantage_option_trains():
    r = train(advantage="td", **SMALL)
    assert np.all(np.isfinite(r.advantage_mean))


@pytest.mark.slow
def test_stabilised_beats_vanilla():
    size = dict(epochs=12, rollouts=16, depth=200, progress=False)
    stab = train(ActorCriticConfig.stabilised(), **size)
    van = train(ActorCriticConfig.vanilla(), **size)
    assert stab.mean_depth[-4:].mean() > van.mean_depth[-4:].mean() + 50
    assert np.nanmax(van.value_grad_norm) > 100 * np.nanmax(stab.policy_grad_norm)


# --------------------------------------------------------------- errors
def test_unknown_switch_name():
    with pytest.raises(TypeError, match=r"unknown ActorCriticConfig field\(s\) \['hubber'\]; the switches are cos_sin"):
        train(hubber=False)
    with pytest.raises(ValueError, match="unknown fix 'adamw'; the switches are cos_sin, huber"):
        ActorCriticConfig().without("adamw")


@pytest.mark.parametrize("gamma", [0.0, -0.5, 1.5, math.nan])
def test_gamma_outside_0_1(gamma):
    with pytest.raises(ValueError, match=r"gamma must be in \(0, 1\]"):
        ActorCriticConfig(gamma=gamma)


@pytest.mark.parametrize("field, value, match", [
    ("rollouts", 0, "rollouts must be >= 1, got 0"),
    ("epochs", 0, "epochs must be >= 1"),
    ("depth", 2.5, "depth must be an integer"),
    ("huber", 1, "huber is a switch"),
    ("advantage", "gae", "advantage must be one of"),
    ("force", -1.0, "force must be a finite number > 0"),
    ("policy_hidden", (), "policy_hidden must be a non-empty sequence"),
])
def test_bad_config_values(field, value, match):
    with pytest.raises((TypeError, ValueError), match=match):
        ActorCriticConfig(**{field: value})


def test_saved_policy_into_the_wrong_observation_size(tmp_path):
    path = tmp_path / "policy.npz"
    save_policy(MLPPolicy(5), path)
    assert load_policy(path, obs_dim=5, n_actions=3).spec() == MLPPolicy(5).spec()
    with pytest.raises(ValueError, match="the saved policy takes obs_dim = 5, but 4 was asked for"):
        load_policy(path, obs_dim=4)
    with pytest.raises(ValueError, match="expects observations of size 5, got size 4"):
        MLPPolicy(5)(torch.zeros(2, 4))
