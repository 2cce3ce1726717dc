"""One evaluator: the episode loop is written once (system/rollout.py: run_episodes).

``evaluate_policies``, ``linear_rollouts`` (through ``evaluate_policies``) and
``QuadraticTask.rollouts`` get their numbers from :func:`run_episodes`, and give
bit for bit what their own loops gave (the naive loops below are those loops).
"""

import ast
import inspect
import textwrap

import numpy as np
import pytest

from cartpole_course.control import quadratic_task
from cartpole_course.control.quadratic_task import QuadraticTask
from cartpole_course.rl import cross_entropy, evaluate
from cartpole_course.rl.cross_entropy import linear_rollouts
from cartpole_course.rl.evaluate import evaluate_policies
from cartpole_course.rl.vecenv import CartPoleVecEnv
from cartpole_course.system import rollout
from cartpole_course.system.physics import step_unchecked
from cartpole_course.system.rewards import Reward, SlideReward, get_reward
from cartpole_course.system.rollout import LinearFeedback, LinearSwitch, run_episodes
from cartpole_course.system.task import CartPoleTask


# ------------------------------------------------------------ the naive loops (the code before)
def naive_linear_rollouts(theta, reward, episodes, steps, seed):
    P = theta.shape[0]
    env = CartPoleVecEnv(P * episodes, reward=reward, max_episode_steps=steps, autoreset_mode="disabled")
    env.reset(seed=[seed + e for _ in range(P) for e in range(episodes)])
    w = np.repeat(theta, episodes, axis=0)
    returns, lengths = np.zeros(P * episodes), np.zeros(P * episodes)
    x = np.full((P * episodes, steps), np.nan)
    active = np.ones(P * episodes, dtype=bool)
    t = 0
    while active.any():
        actions = ((env.state * w[:, :4]).sum(axis=1) + w[:, 4] > 0).astype(np.int64)
        _, r, terminated, truncated, _ = env.step(actions)
        returns += r
        lengths += active
        x[active, t] = env.state[active, 0]
        active = ~(terminated | truncated)
        t += 1
    return returns.reshape(P, episodes).mean(axis=1), lengths.reshape(P, episodes), x


def naive_quadratic_rollouts(task, gains, starts, force_noise=None):
    K = np.broadcast_to(np.asarray(gains, dtype=np.float64), np.shape(starts))
    s = np.array(starts, dtype=np.float64)
    terminated = task.episode_task.terminated
    failed = np.zeros(s.shape[:-1], dtype=bool)
    costs = np.zeros(s.shape[:-1])
    states = np.empty((task.horizon,) + s.shape)
    step_costs = np.empty((task.horizon,) + s.shape[:-1])
    played = np.empty((task.horizon,) + s.shape[:-1], dtype=bool)
    for t in range(task.horizon):
        a = s[..., 0] * K[..., 0] + s[..., 1] * K[..., 1] + s[..., 2] * K[..., 2] + s[..., 3] * K[..., 3]
        if force_noise is not None:
            a = a + force_noise[t]
        c = task.q * (s[..., 0] ** 2 + s[..., 1] ** 2 + s[..., 2] ** 2 + s[..., 3] ** 2) + task.r * a * a
        c = np.where(failed, task.fail_cost, c)
        costs += c
        states[t], step_costs[t], played[t] = s, c, ~failed
        nxt = step_unchecked(s, a, task.params)
        s = np.where(failed[..., None], s, nxt)
        failed |= terminated(s)
    return costs, states, step_costs, played


def naive_evaluate(fn_of_obs, n_episodes, seed, task):
    """One deterministic policy of the observations on the vector environment, as the evaluator did."""
    env = CartPoleVecEnv(n_episodes, task=task, autoreset_mode="disabled")
    obs, _ = env.reset(seed=[seed + e for e in range(n_episodes)])
    lengths, returns = np.zeros(n_episodes, dtype=np.int64), np.zeros(n_episodes)
    max_speed = np.abs(env.state[:, 1])
    active = np.ones(n_episodes, dtype=bool)
    while active.any():
        obs, r, term, trunc, _ = env.step(fn_of_obs(obs))
        returns += r
        lengths += active
        max_speed = np.where(active, np.maximum(max_speed, np.abs(env.state[:, 1])), max_speed)
        active = ~(term | trunc)
    return lengths, returns, env._terminated.copy(), max_speed


def same(a, b):
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)


# ------------------------------------------------------------ fixed inputs
@pytest.fixture(scope="module")
def thetas():
    rng = np.random.default_rng(123)
    good = np.array([0.1, 0.5, 10.0, 1.5, 0.0])  # balances for hundreds of steps
    return np.concatenate([rng.standard_normal((6, 5)), good[None], good + 0.05 * rng.standard_normal((2, 5))])


def _right_side(state, action, next_state):
    return np.where(np.asarray(next_state)[..., 0] > 0, 1.0, 0.2)


REWARDS = [get_reward("default"), get_reward("balance", x0=-1.0), SlideReward(), get_reward("oscillation"),
           Reward("right_side", _right_side)]


@pytest.mark.parametrize("reward", REWARDS, ids=lambda r: r.name)
def test_linear_rollouts_are_the_naive_loop_bit_for_bit(thetas, reward):
    for steps, episodes, seed in ((120, 3, 7), (400, 2, 5001)):
        new = linear_rollouts(thetas, reward, episodes, steps, seed)
        old = naive_linear_rollouts(thetas, reward, episodes, steps, seed)
        for a, b in zip(new, old):
            assert a.dtype == b.dtype and same(a, b)
    assert old[1].max() == steps  # some episodes run to the step limit, others fail early
    assert old[1].min() < 50


def test_quadratic_rollouts_are_the_naive_loop_bit_for_bit():
    task = QuadraticTask(horizon=200)
    K = task.optimal_gain()
    g = np.random.default_rng(5)
    delta = g.standard_normal((2, 4, 4))
    gains = np.stack([K + 0.3 * delta, K - 0.3 * delta], axis=2)
    gains[0, 0, 0] = 0.0  # fails
    starts = np.repeat(task.starts(g, (2, 4))[:, :, None], 2, axis=2)
    ref = naive_quadratic_rollouts(task, gains, starts)
    assert same(task.rollouts(gains, starts), ref[0])
    assert ref[3].sum() < ref[3].size and ref[3][-1].any()  # some rollouts fail, some play to the end
    noise = 2.0 * g.standard_normal((task.horizon, 3, 5))
    Ks = np.repeat(np.stack([np.zeros(4), K, 0.5 * K])[:, None], 5, axis=1)
    s1 = task.starts(g, (3, 5))
    new = task.rollouts(Ks, s1, force_noise=noise, record=True)
    for a, b in zip(new, naive_quadratic_rollouts(task, Ks, s1, noise)):
        assert a.dtype == b.dtype and same(a, b)
    # every rollout fails early: the steps left still cost fail_cost each (added one by one, as before)
    short = QuadraticTask(horizon=40, x_limit=0.5, theta_limit=0.1, fail_cost=37.5, q=2.0, r=0.3)
    s2 = np.full((3, 4), 0.04)
    assert same(short.rollouts(np.zeros(4), s2), naive_quadratic_rollouts(short, np.zeros(4), s2)[0])
    one = task.rollouts(K, np.array([0.01, 0.0, -0.02, 0.0]))  # one rollout: a 0-d array, as before
    assert one.shape == () and same(one, naive_quadratic_rollouts(task, K, np.array([0.01, 0.0, -0.02, 0.0]))[0])


@pytest.mark.parametrize("kw", [dict(max_episode_steps=150), dict(reward="balance", max_episode_steps=90),
                                dict(reward="slide", max_episode_steps=120, observation="state")])
def test_evaluator_is_the_naive_loop_bit_for_bit(kw):
    task = CartPoleTask(**kw)

    def fn(obs):
        return (obs[:, 2] + 0.3 * obs[:, 3] + 0.01 * obs[:, 1] > 0).astype(np.int64)

    ev = evaluate_policies(fn, 9, 31, task=task)
    for a, b in zip((ev.lengths[0], ev.returns[0], ev.terminated[0], ev.max_speed[0]), naive_evaluate(fn, 9, 31, task)):
        assert same(a, b)


# ------------------------------------------------------------ everything goes through run_episodes
def _shifted(monkeypatch, module):
    """Replace ``module.run_episodes`` by the real loop with 1000 added to every return; count the calls."""
    calls = []

    def spy(*args, **kwargs):
        ep = run_episodes(*args, **kwargs)
        calls.append(ep.returns.size)
        ep.returns = ep.returns + 1000.0
        return ep

    monkeypatch.setattr(module, "run_episodes", spy)
    return calls


def test_the_numbers_come_from_run_episodes(monkeypatch, thetas):
    """A caller that ran its own loop again would not see the shift of the one loop."""
    reward = get_reward("balance")
    before_lr = linear_rollouts(thetas, reward, 2, 60, 3)[0]
    task = QuadraticTask(horizon=50)
    gains, starts = task.optimal_gain() + np.zeros((2, 3, 4)), task.starts(np.random.default_rng(0), (2, 3))
    before_q = task.rollouts(gains, starts)
    before_ev = evaluate_policies(LinearSwitch(thetas[-1]), 4, 9, max_episode_steps=80).returns

    calls = _shifted(monkeypatch, evaluate)
    assert np.allclose(linear_rollouts(thetas, reward, 2, 60, 3)[0], before_lr + 1000.0, rtol=0, atol=1e-9)
    assert same(evaluate_policies(LinearSwitch(thetas[-1]), 4, 9, max_episode_steps=80).returns, before_ev + 1000.0)
    assert calls == [thetas.shape[0] * 2, 4]  # one loop for all the linear policies together
    calls = _shifted(monkeypatch, quadratic_task)
    assert same(task.rollouts(gains, starts), before_q + 1000.0) and calls == [6]


def _function_source(module, qualname):
    tree = ast.parse(textwrap.dedent(inspect.getsource(module)))
    parts = qualname.split(".")
    nodes = tree.body
    for part in parts:
        node = next(n for n in nodes if isinstance(n, (ast.FunctionDef, ast.ClassDef)) and n.name == part)
        nodes = node.body
    return node


@pytest.mark.parametrize("module, qualname", [(cross_entropy, "linear_rollouts"),
                                              (cross_entropy, "linear_policy_search"),
                                              (quadratic_task, "QuadraticTask.rollouts"),
                                              (evaluate, "_run_cartpole")])
def test_no_caller_steps_the_cart_pole_itself(module, qualname):
    """No loop of its own: no physics step, no environment step, no termination test in the callers."""
    node = _function_source(module, qualname)
    names = {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}
    names |= {n.attr for n in ast.walk(node) if isinstance(n, ast.Attribute)}
    assert not names & {"step_unchecked", "step", "next_states", "terminated_at", "CartPoleEnv"}, names
    assert not any(isinstance(n, ast.While) for n in ast.walk(node))
    called = {getattr(c.func, "attr", getattr(c.func, "id", None)) for c in ast.walk(node) if isinstance(c, ast.Call)}
    assert "terminated" not in called
    assert called & {"run_episodes", "evaluate_policies", "linear_rollouts"}


# ------------------------------------------------------------ the loop itself
def test_linear_switch_scores_the_same_alone_and_stacked(thetas):
    kw = dict(n_episodes=3, seed=4, max_episode_steps=100, record_states=True)
    together = evaluate_policies([LinearSwitch(w) for w in thetas], **kw)
    for p in (0, 6, 8):
        alone = evaluate_policies(LinearSwitch(thetas[p]), **kw)
        for f in ("lengths", "returns", "terminated", "max_speed", "states", "rewards"):
            assert same(getattr(together, f)[p], getattr(alone, f)[0]), f
    with pytest.raises(ValueError, match="has 2 actions but the task has 3"):
        evaluate_policies(LinearSwitch(thetas[0]), 2, forces=(-10.0, 0.0, 10.0))


def test_discrete_and_continuous_controllers_meet_the_same_physics(thetas):
    """Actions through task.forces, or the same forces given directly: the same episodes."""
    task = CartPoleTask(max_episode_steps=200)
    starts = task.initial_states(np.random.default_rng(2).random((5, 4)))
    switch = LinearSwitch(thetas[[0, 6, 1, 7, 2]])
    forces = np.asarray(task.forces)
    a = run_episodes(task, switch, starts, record=True)
    b = run_episodes(task, lambda t, s, m: forces[switch(t, s)], starts, record=True)
    for f in ("lengths", "returns", "terminated", "max_speed", "states", "rewards"):
        assert same(getattr(a, f), getattr(b, f)), f
    assert a.states.shape == (201, 5, 4) and a.rewards.shape == (200, 5)
    ended = a.lengths < 200
    assert ended.any() and (a.lengths == 200).any()
    assert np.array_equal(a.terminated, ended)
    k = int(a.lengths[ended][0])
    i = int(np.flatnonzero(ended)[0])
    assert np.all(a.states[k:, i] == a.states[k, i]) and np.all(a.rewards[k:, i] == 0.0)  # held, unpaid


def test_lost_steps_are_paid_to_the_horizon():
    task = CartPoleTask(max_episode_steps=30, x_limit=0.3)
    starts = np.array([[0.29, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    ep = run_episodes(task, LinearFeedback(np.zeros(4)), starts, lost_step_reward=-2.0, record=True)
    assert ep.lengths.tolist() == [1, 30] and ep.terminated.tolist() == [True, False]
    assert ep.returns.tolist() == [1.0 - 2.0 * 29, 30.0]
    assert np.all(ep.rewards[1:, 0] == -2.0)
    with pytest.raises(ValueError, match="need a task with max_episode_steps"):
        run_episodes(CartPoleTask(max_episode_steps=None), LinearFeedback(np.zeros(4)), starts, record=True)


def test_a_bad_controller_is_a_clear_error():
    task = CartPoleTask(max_episode_steps=5)
    starts = np.zeros((3, 4))
    with pytest.raises(ValueError, match=r"actions must be in \[0, 2\)"):
        run_episodes(task, lambda t, s, m: np.full(3, -1), starts)
    with pytest.raises(ValueError, match="returned shape"):
        run_episodes(task, lambda t, s, m: np.zeros(2, dtype=int), starts)
    with pytest.raises(TypeError, match="integer actions or float forces"):
        run_episodes(task, lambda t, s, m: np.zeros(3, dtype=bool), starts)
    with pytest.raises(ValueError, match=r"theta must have shape \(\.\.\., 5\)"):
        LinearSwitch(np.zeros(4))
    assert rollout.__all__ == ["Episodes", "LinearFeedback", "LinearSwitch", "run_episodes"]
