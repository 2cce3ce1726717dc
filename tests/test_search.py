"""Tests of cartpole_course.search: the blog's hierarchical swing-up by forward search."""

import itertools

import numpy as np
import pytest

from cartpole_course import CartPoleParams, linear_policy, wrap_angle
from cartpole_course.lqr import finite_horizon_lqr, upright_discrete_system
from cartpole_course.search import (
    X_MAX,
    MacroPolicy,
    forward_search,
    reference_gains,
    reference_states,
    search_reward,
    sequence_values_loop,
    swing_up,
)

PARAMS = CartPoleParams.blog()


@pytest.fixture(scope="session")
def gains():
    return reference_gains(PARAMS)


def test_reference_states_are_the_blogs_twelve():
    refs = reference_states()
    assert refs.shape == (12, 4)
    np.testing.assert_array_equal(refs[:, [1, 3]], 0.0)
    np.testing.assert_array_equal(refs[:, 0], np.tile([-1.0, 0.0, 1.0], 4))
    np.testing.assert_allclose(np.rad2deg(refs[:, 2]), np.repeat([0.0, -90.0, 90.0, 180.0], 3))


def test_augmented_gain_reproduces_the_blog_to_its_printed_digits():
    K = reference_gains(PARAMS, references=[[1.0, 0.3, 0.5, 0.7]])[0]
    blog = [2.080, 3.971, 44.59, 17.50, 2.589]
    for k, b, digits in zip(K, blog, [3, 3, 2, 2, 3]):
        assert round(k, digits) == pytest.approx(b), (k, b)


def test_upright_gains_are_the_plain_lqr_gain(gains):
    Ts, Ta = upright_discrete_system(PARAMS)
    K4 = finite_horizon_lqr(Ts, Ta, np.diag([-5.0, -1.0, -5.0, -1.0]), -1.0, 1000)[0]
    for i in range(3):  # the three upright references
        np.testing.assert_allclose(gains[i, :4], K4, rtol=1e-9)
        assert gains[i, 4] == pytest.approx(0.0, abs=1e-9)
    dev = reference_gains(PARAMS, coordinates="deviation")
    np.testing.assert_allclose(dev[:, :4], gains[:, :4], rtol=1e-9)  # only the constant differs


def test_macro_policy_is_the_affine_linear_policy(gains):
    refs = reference_states()
    rng = np.random.default_rng(0)
    states = rng.normal(scale=[1.0, 1.0, 3.0, 2.0], size=(12, 4))
    got = MacroPolicy(gains, refs, np.arange(12))(states.copy())
    want = [linear_policy(gains[i], state_ref=refs[i])(states[i]) for i in range(12)]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_search_reward():
    s = np.array([[0.0, 0, 0.0, 0], [0.0, 0, np.pi, 0], [4.8, 0, 0.0, 0], [4.81, 0, 0.0, 0]])
    np.testing.assert_allclose(search_reward(s), [X_MAX**2 / 100 + 2, X_MAX**2 / 100, 2.0, 0.0])


def test_batch_search_equals_per_sequence_loop(gains):
    state = np.array([0.2, -0.3, 2.5, 1.0])
    d2 = forward_search(state, PARAMS, gains, depth=2)
    loop2 = sequence_values_loop(state, itertools.product(range(12), repeat=2), PARAMS, gains)
    np.testing.assert_allclose(d2.values.ravel(), loop2, rtol=0, atol=1e-9)
    assert d2.best_sequence == np.unravel_index(np.argmax(loop2), (12, 12))
    d4 = forward_search(state, PARAMS, gains, depth=4)
    assert d4.values.shape == (12,) * 4
    rng = np.random.default_rng(1)
    subset = [tuple(q) for q in rng.integers(0, 12, size=(15, 4))] + [d4.best_sequence]
    loop4 = sequence_values_loop(state, subset, PARAMS, gains)
    np.testing.assert_allclose([d4.values[q] for q in subset], loop4, rtol=0, atol=1e-9)
    assert d4.best_index == d4.best_sequence[0]


def test_swing_up_from_rest_at_the_bottom_ends_balanced(gains):
    r = swing_up([0.0, 0.0, np.pi, 0.0], 20, PARAMS, gains)
    assert r.states.shape == (20 * 50 + 1, 4) and r.forces.shape == (1000,)
    assert r.macro_indices.shape == (20,) and r.decision_times.shape == (20,)
    assert np.max(np.abs(r.forces)) <= 1.0
    assert np.max(np.abs(r.states[:, 0])) < X_MAX
    last = r.states[-100:]  # the last 2 s
    assert np.max(np.abs(wrap_angle(last[:, 2]))) < 0.05
    assert np.max(np.abs(r.forces[:100])) == pytest.approx(1.0)  # rides the rails while swinging


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(state=[0.0, 0.0, 0.0]), ValueError, "state must have shape"),
        (dict(depth=0), ValueError, "depth must be an integer in 1..6"),
        (dict(reward_at="max"), ValueError, "reward_at must be"),
        (dict(force_limit=-1.0), ValueError, "force_limit must be a finite number > 0"),
        (dict(gains=np.zeros((12, 4))), ValueError, "gains must have shape"),
        (dict(params="blog"), TypeError, "params must be a CartPoleParams"),
    ],
)
def test_bad_inputs(gains, kwargs, exc, match):
    args = dict(state=[0.0, 0.0, np.pi, 0.0], params=PARAMS, gains=gains, depth=1)
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        forward_search(**args)


def test_bad_swing_up_and_gain_inputs(gains):
    with pytest.raises(ValueError, match="n_macros must be an integer >= 1"):
        swing_up([0.0, 0.0, np.pi, 0.0], 0, PARAMS, gains)
    with pytest.raises(ValueError, match="coordinates must be"):
        reference_gains(PARAMS, coordinates="absolute")
    with pytest.raises(ValueError, match="references must have shape"):
        reference_gains(PARAMS, references=[0.0, 0.0, 0.0, 0.0])
