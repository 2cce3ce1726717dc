"""simulate(): batched closed-loop rollouts; linear_policy(): a = a_ref + K (s - s_ref)."""

import dataclasses

import numpy as np
import pytest

from cartpole_course import CartPoleParams, Rollout, linear_policy, simulate, step, wrap_angle


def manual_rollout(policy, s, steps, params, limit=None):
    states, forces = [s], []
    for _ in range(steps):
        f = np.asarray(policy(s), dtype=float)
        if limit is not None:
            f = np.clip(f, -limit, limit)
        forces.append(f)
        s = step(s, f, params)
        states.append(s)
    return np.array(states), np.array(forces)


@pytest.mark.parametrize("integrator", ["euler", "semi-implicit", "rk4"])
def test_simulate_equals_a_loop_of_step(lqr_gain, integrator):
    params = CartPoleParams(integrator=integrator)
    s0 = np.random.default_rng(0).uniform(-0.2, 0.2, size=(6, 4))
    policy = linear_policy(lqr_gain)
    r = simulate(policy, s0, 40, params, force_limit=8.0)
    states, forces = manual_rollout(policy, s0, 40, params, limit=8.0)
    np.testing.assert_array_equal(r.states, states)
    np.testing.assert_array_equal(r.forces, forces)
    np.testing.assert_array_equal(r.times, np.arange(41) * params.dt)
    assert not r.left_track.any() and np.all(r.exit_step == -1)


@pytest.mark.parametrize("batch", [(), (5,), (2, 3)])
def test_shapes(lqr_gain, batch):
    s0 = np.zeros(batch + (4,)) + [0.0, 0.0, 0.05, 0.0]
    r = simulate(linear_policy(lqr_gain), s0, 7)
    assert isinstance(r, Rollout)
    assert r.states.shape == (8,) + batch + (4,)
    assert r.forces.shape == (7,) + batch
    assert r.left_track.shape == batch and r.left_track.dtype == bool
    assert r.exit_step.shape == batch
    assert r.times.shape == (8,)


def test_batched_equals_one_by_one(lqr_gain):
    s0 = np.random.default_rng(1).uniform(-0.3, 0.3, size=(4, 4))
    policy = linear_policy(lqr_gain)
    r = simulate(policy, s0, 30)
    for i in range(4):
        ri = simulate(policy, s0[i], 30)
        np.testing.assert_array_equal(r.states[:, i], ri.states)
        np.testing.assert_array_equal(r.forces[:, i], ri.forces)


def test_lqr_balances(lqr_gain):
    r = simulate(linear_policy(lqr_gain), [0.5, 0.0, 0.1, 0.0], 500)
    assert np.max(np.abs(r.states[-1])) < 1e-3


def test_zero_steps():
    r = simulate(lambda s: 0.0, [0.1, 0, 0, 0], 0)
    assert r.states.shape == (1, 4) and r.forces.shape == (0,)
    np.testing.assert_array_equal(r.states[0], [0.1, 0, 0, 0])


def test_policy_output_shapes_accepted():
    s0 = np.zeros((3, 4))
    a = simulate(lambda s: np.ones(s.shape[:-1]), s0, 5)
    b = simulate(lambda s: np.ones(s.shape[:-1] + (1,)), s0, 5)  # (..., 1), as K s with K (1, 4)
    c = simulate(lambda s: 1.0, s0, 5)  # a constant force
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.states, c.states)


def test_force_limit_clamps(lqr_gain):
    s0 = np.array([[0.0, 0.0, 0.2, 0.0], [0.0, 0.0, -0.2, 0.0]])
    free = simulate(linear_policy(lqr_gain), s0, 50)
    limited = simulate(linear_policy(lqr_gain), s0, 50, force_limit=5.0)
    assert np.max(np.abs(free.forces)) > 5.0
    assert np.max(np.abs(limited.forces)) == 5.0
    np.testing.assert_array_equal(limited.forces[0], np.clip(free.forces[0], -5, 5))


def test_rollouts_that_leave_the_track_are_frozen():
    params = CartPoleParams()
    s0 = np.array([[0.0, 0.0, 0.0, 0.0], [2.0, 3.0, 0.0, 0.0], [-3.0, 0.0, 0.0, 0.0]])
    r = simulate(lambda s: np.where(s[..., 0] > 1.0, 50.0, 0.0), s0, 60, params)
    np.testing.assert_array_equal(r.left_track, [False, True, True])
    k = int(r.exit_step[1])
    assert r.exit_step[2] == 0 and r.exit_step[0] == -1
    x = r.states[:, 1, 0]
    assert abs(x[k]) > params.x_threshold and np.all(np.abs(x[:k]) <= params.x_threshold)
    np.testing.assert_array_equal(r.states[k:, 1], np.broadcast_to(r.states[k, 1], (61 - k, 4)))
    np.testing.assert_array_equal(r.forces[k:, 1], 0.0)
    np.testing.assert_array_equal(r.states[:, 2], np.broadcast_to(s0[2], (61, 4)))
    np.testing.assert_array_equal(r.states[:, 0], np.zeros((61, 4)))  # untouched by the others
    assert np.all(np.isfinite(r.states))


def test_nan_policy_output_ignored_for_frozen_rollouts():
    policy = lambda s: np.where(np.abs(s[..., 0]) > 2.4, np.nan, 0.0)  # noqa: E731
    r = simulate(policy, np.array([[3.0, 0, 0, 0], [0, 0, 0, 0]]), 3)
    assert np.all(np.isfinite(r.forces))


def test_rollout_is_frozen(lqr_gain):
    r = simulate(linear_policy(lqr_gain), np.zeros(4), 2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.states = None


# ------------------------------------------------------------ linear policies
def test_linear_policy_is_K_times_state():
    K = np.array([1.0, -2.0, 30.0, 4.0])
    s = np.random.default_rng(2).uniform(-1, 1, size=(10, 4))
    np.testing.assert_allclose(linear_policy(K)(s), s @ K, rtol=1e-14, atol=1e-13)
    np.testing.assert_array_equal(linear_policy(K[None, :])(s), linear_policy(K)(s))
    np.testing.assert_array_equal(linear_policy(K)(s), [linear_policy(K)(row) for row in s])
    assert linear_policy(K)(s[0]).shape == ()
    assert linear_policy(K)(s.reshape(2, 5, 4)).shape == (2, 5)


def test_linear_policy_reference_and_affine_term():
    K = np.array([1.0, -2.0, 30.0, 4.0])
    ref = np.array([1.0, 0.3, 0.5, 0.7])
    s = np.random.default_rng(3).uniform(-1, 1, size=(10, 4))
    got = linear_policy(K, state_ref=ref, force_ref=2.5)(s)
    np.testing.assert_allclose(got, 2.5 + (s - ref) @ K, rtol=1e-14, atol=1e-13)
    K5 = np.append(K, -0.75)  # the blog's 5th (constant 1) state
    got5 = linear_policy(K5[None, :], state_ref=ref, force_ref=2.5)(s)
    np.testing.assert_allclose(got5, got - 0.75, rtol=1e-14, atol=1e-13)


def test_linear_policy_wraps_the_angle():
    K = np.array([0.0, 0.0, 10.0, 0.0])
    policy = linear_policy(K)
    for turns in (-2, -1, 1, 3):
        s = np.array([0.0, 0.0, 0.1 + 2 * np.pi * turns, 0.0])
        assert policy(s) == pytest.approx(1.0, abs=1e-12)
    ref = np.array([0.0, 0.0, np.pi, 0.0])  # about the hanging state
    hanging = linear_policy(K, state_ref=ref)
    assert hanging(np.array([0.0, 0.0, -np.pi + 0.2, 0.0])) == pytest.approx(2.0, abs=1e-12)


def test_wrap_angle():
    a = np.array([0.0, 0.3, -3.0, np.pi, -np.pi, 3 * np.pi, -2.5 * np.pi, 7.0])
    w = wrap_angle(a)
    assert np.all((w > -np.pi) & (w <= np.pi))
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
    assert w[3] == np.pi and w[4] == np.pi
    np.testing.assert_array_equal(w[:3], a[:3])  # unchanged, bit for bit, when inside


def test_linear_policy_repr_and_attributes():
    p = linear_policy([1, 2, 3, 4], force_ref=0.5)
    assert "LinearPolicy" in repr(p)
    np.testing.assert_array_equal(p.K, [1, 2, 3, 4])
    assert p.force_ref == 0.5


# --------------------------------------------------------------- bad inputs
def zero(s):
    return np.zeros(s.shape[:-1])


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        ({"policy": "lqr"}, TypeError, r"policy must be callable"),
        ({"policy": lambda s: np.zeros(7)}, ValueError, r"policy must return forces of shape \(3,\).*\(7,\)"),
        ({"policy": lambda s: np.full(3, np.nan)}, ValueError, r"policy returned NaN or inf for 3 state"),
        ({"policy": lambda s: "push"}, TypeError, r"policy must return numbers"),
        ({"state0": np.zeros((3, 5))}, ValueError, r"state0 must have shape \(\.\.\., 4\)"),
        ({"state0": np.full((3, 4), np.nan)}, ValueError, r"state0 must be finite"),
        ({"steps": -1}, ValueError, r"steps must be >= 0"),
        ({"steps": 2.5}, TypeError, r"steps must be an integer"),
        ({"steps": True}, TypeError, r"steps must be an integer"),
        ({"force_limit": 0.0}, ValueError, r"force_limit must be finite and > 0"),
        ({"force_limit": np.nan}, ValueError, r"force_limit must be finite and > 0"),
        ({"force_limit": "10"}, TypeError, r"force_limit must be None or a number"),
        ({"params": {"dt": 0.02}}, TypeError, r"params must be a CartPoleParams"),
    ],
)
def test_simulate_bad_inputs(kwargs, exc, match):
    args = {"policy": zero, "state0": np.zeros((3, 4)), "steps": 5, **kwargs}
    with pytest.raises(exc, match=match):
        simulate(**args)


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        ({"K": [1.0, 2.0, 3.0]}, ValueError, r"K must have shape \(4,\), \(1, 4\), \(5,\) or \(1, 5\), got shape \(3,\)"),
        ({"K": np.ones((2, 4))}, ValueError, r"K must have shape .*got shape \(2, 4\)"),
        ({"K": [1.0, np.nan, 3.0, 4.0]}, ValueError, r"K must be finite"),
        ({"K": ["a", "b", "c", "d"]}, TypeError, r"K must be an array of numbers"),
        ({"state_ref": [0.0, 0.0, 0.0]}, ValueError, r"state_ref must have shape"),
        ({"state_ref": np.zeros((2, 4))}, ValueError, r"state_ref must have shape \(4,\)"),
        ({"force_ref": np.inf}, ValueError, r"force_ref must be finite"),
        ({"force_ref": [1.0, 2.0]}, ValueError, r"force_ref must be a scalar"),
    ],
)
def test_linear_policy_bad_inputs(kwargs, exc, match):
    args = {"K": [1.0, 2.0, 3.0, 4.0], **kwargs}
    with pytest.raises(exc, match=match):
        linear_policy(**args)


def test_linear_policy_bad_state():
    with pytest.raises(ValueError, match=r"state must have shape \(\.\.\., 4\)"):
        linear_policy([1.0, 2.0, 3.0, 4.0])(np.zeros(3))


def test_policy_not_called_once_every_rollout_left():
    calls = []

    def push(s):
        calls.append(1)
        return np.full(s.shape[:-1], 10.0)

    r = simulate(push, np.array([2.39, 5.0, 0.0, 0.0]), 50)
    assert r.left_track and r.exit_step == 1
    assert len(calls) == 1  # the step that left; none after
    assert np.all(r.states[1:] == r.states[1]) and np.all(r.forces[1:] == 0.0)
