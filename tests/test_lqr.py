"""Tests of cartpole_course.lqr: discretisation, the 5th state and the reward-form Riccati recursion."""

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cartpole_course import (
    CartPoleParams, affine_discrete_system, augment_affine, cost_to_reward, discretize_euler,
    discretize_zoh, dlqr_gain, finite_horizon_lqr, linearize, lqr_gain, reward_to_cost,
    riccati_step, upright_discrete_system,
)

RS = np.diag([-5.0, -1.0, -5.0, -1.0])
RA = -1.0
BLOG_K = np.array([2.06942, 3.84145, 43.32, 15.745])            # "Cart Pole Controllers"
BLOG_K5 = np.array([2.080, 3.971, 44.59, 17.50, 2.589])         # "Cart Pole with Actuator Limits"
BLOG_REF = [1.0, 0.3, 0.5, 0.7]


@pytest.fixture(scope="session")
def blog_upright():
    return upright_discrete_system(CartPoleParams.blog(), dt=0.02, method="euler")


def test_blog_gain_within_half_a_percent(blog_upright):
    K = finite_horizon_lqr(*blog_upright, RS, RA, horizon=1000)
    assert K.shape == (1, 4)
    rel = np.abs(K.ravel() - BLOG_K) / BLOG_K
    assert np.all(rel < 5e-3), rel


def test_converges_to_python_control(blog_upright):
    Ts, Ta = blog_upright
    K_control = -control.dlqr(Ts, Ta, -RS, -RA)[0]
    K = finite_horizon_lqr(Ts, Ta, RS, RA, horizon=500)  # converged to 1e-8 after ~476 steps
    np.testing.assert_allclose(K, K_control, rtol=1e-8, atol=0)
    np.testing.assert_allclose(dlqr_gain(Ts, Ta, -RS, -RA), K_control, rtol=1e-14)


def test_scalar_closed_form():
    # s' = t s + b a, reward r s^2 + rho a^2 with q = -r, c = -rho. The discrete ARE
    # p = q + t^2 p - t^2 b^2 p^2 / (c + b^2 p) is the quadratic
    # b^2 p^2 + (c - q b^2 - t^2 c) p - q c = 0, whose positive root is the value -V;
    # the gain of a = K s is K = -t b p / (c + b^2 p).
    t, b, q, c = 1.2, 0.5, 2.0, 0.7
    beta = c - q * b**2 - t**2 * c
    p = (-beta + np.sqrt(beta**2 + 4 * b**2 * q * c)) / (2 * b**2)
    K_expected = -t * b * p / (c + b**2 * p)
    gains, values = finite_horizon_lqr([[t]], [[b]], [[-q]], -c, horizon=200, return_sequence=True)
    assert gains[0, 0, 0] == pytest.approx(K_expected, rel=1e-12)
    assert values[0, 0, 0] == pytest.approx(-p, rel=1e-12)
    # continuous ARE 2 a p - b^2 p^2 / c + q = 0: p = c (a + sqrt(a^2 + b^2 q / c)) / b^2
    a = 0.3
    pc = c * (a + np.sqrt(a**2 + b**2 * q / c)) / b**2
    assert lqr_gain([[a]], [[b]], q, c)[0, 0] == pytest.approx(-b * pc / c, rel=1e-12)


def test_zoh_matches_c2d_and_integration():
    _, A, B = linearize(CartPoleParams.blog(), np.zeros(4))
    dt = 0.05
    Ts, Ta = discretize_zoh(A, B, dt)
    sys_d = control.c2d(control.ss(A, B, np.eye(4), np.zeros((4, 1))), dt, method="zoh")
    np.testing.assert_allclose(Ts, sys_d.A, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Ta, sys_d.B, rtol=1e-12, atol=1e-14)
    rng = np.random.default_rng(3)
    s0, a = rng.normal(size=4), float(rng.normal())
    sol = solve_ivp(lambda _, s: A @ s + B[:, 0] * a, (0, dt), s0, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(sol.y[:, -1], Ts @ s0 + Ta[:, 0] * a, rtol=1e-9, atol=1e-12)


def test_euler_discretisation():
    A, B = np.array([[0.0, 1.0], [2.0, 0.0]]), np.array([[0.0], [1.0]])
    Ts, Ta = discretize_euler(A, B, 0.1)
    np.testing.assert_array_equal(Ts, [[1.0, 0.1], [0.2, 1.0]])
    np.testing.assert_array_equal(Ta, [[0.0], [0.1]])


def test_augmented_system_reproduces_blog_gain():
    p = CartPoleParams.blog()
    Ts, Ta = affine_discrete_system(p, BLOG_REF, dt=0.02, method="euler")
    Rs5 = np.diag([-5.0, -1.0, -5.0, -1.0, 0.0])
    K = finite_horizon_lqr(Ts, Ta, Rs5, RA, horizon=1000).ravel()
    got = [round(k, d) for k, d in zip(K, [3, 3, 2, 2, 3])]
    np.testing.assert_allclose(got, BLOG_K5, atol=1e-12)
    # python-control refuses the uncontrollable constant state ...
    with pytest.raises((ValueError, np.linalg.LinAlgError)):
        control.dlqr(Ts, Ta, -Rs5, -RA)
    # ... whose linear part is the ordinary LQR of the 4-state linearisation.
    K4 = dlqr_gain(Ts[:4, :4], Ta[:4], -RS, -RA).ravel()
    np.testing.assert_allclose(K[:4], K4, rtol=1e-9)
    # deviation coordinates change only the constant entry
    Ts_d, Ta_d = affine_discrete_system(p, BLOG_REF, coordinates="deviation")
    K_d = finite_horizon_lqr(Ts_d, Ta_d, Rs5, RA, horizon=1000).ravel()
    np.testing.assert_allclose(K_d[:4], K[:4], rtol=1e-9)
    assert abs(K_d[4] - K[4]) > 1.0


def test_augment_affine_structure():
    f0, A, B = linearize(CartPoleParams.blog(), BLOG_REF)
    A5, B5 = augment_affine(f0, A, B, BLOG_REF, 0.0)
    np.testing.assert_array_equal(A5[:4, :4], A)
    np.testing.assert_allclose(A5[:4, 4], f0 - A @ np.array(BLOG_REF))
    np.testing.assert_array_equal(A5[4], np.zeros(5))
    np.testing.assert_array_equal(B5[:4], B)
    assert B5[4, 0] == 0.0
    # the affine model reproduces f0 at the reference
    np.testing.assert_allclose((A5 @ np.r_[BLOG_REF, 1.0])[:4], f0, atol=1e-14)


def test_return_sequence_shape_and_order(blog_upright):
    Ts, Ta = blog_upright
    h = 50
    gains, values = finite_horizon_lqr(Ts, Ta, RS, RA, horizon=h, return_sequence=True)
    assert gains.shape == (h, 1, 4) and values.shape == (h + 1, 4, 4)
    np.testing.assert_array_equal(gains[0], finite_horizon_lqr(Ts, Ta, RS, RA, horizon=h))
    np.testing.assert_array_equal(gains[-1], np.zeros((1, 4)))  # nothing ahead: do nothing
    np.testing.assert_array_equal(values[-1], np.zeros((4, 4)))
    np.testing.assert_allclose(values[-2], RS)
    for k in (0, 10, h - 1):
        K, V = riccati_step(values[k + 1], Ts, Ta, RS, RA)
        np.testing.assert_allclose(K, gains[k], rtol=1e-12)
        np.testing.assert_allclose(V, values[k], rtol=1e-12)


def test_riccati_step_fixed_point(blog_upright):
    Ts, Ta = blog_upright
    _, P, _ = control.dlqr(Ts, Ta, -RS, -RA)
    K, V = riccati_step(-P, Ts, Ta, RS, RA)
    np.testing.assert_allclose(V, -P, rtol=1e-9)
    np.testing.assert_allclose(K, dlqr_gain(Ts, Ta, -RS, -RA), rtol=1e-9)


def test_cost_reward_conversion():
    Rs, Ra = cost_to_reward(-RS, 1.0)
    np.testing.assert_array_equal(Rs, RS)
    np.testing.assert_array_equal(Ra, [[-1.0]])
    Q, R = reward_to_cost(Rs, Ra)
    np.testing.assert_array_equal(Q, -RS)


_TS = np.eye(4)
_TA = np.ones((4, 1))


@pytest.mark.parametrize(
    "call, error, match",
    [
        (lambda: finite_horizon_lqr(_TS, _TA, -np.eye(3), RA, 10), ValueError,
         r"Incompatible dimensions of Rs: expected \(4, 4\) but found \(3, 3\)"),
        (lambda: finite_horizon_lqr(_TS, _TA, RS + np.triu(np.ones((4, 4)), 1) * 0.1, RA, 10), ValueError,
         "Rs must be symmetric"),
        (lambda: finite_horizon_lqr(_TS, _TA, -RS, RA, 10), ValueError,
         r"Rs must be negative semidefinite \(reward form"),
        (lambda: finite_horizon_lqr(_TS, _TA, RS, 0.0, 10), ValueError, "Ra must be negative definite"),
        (lambda: finite_horizon_lqr(_TS, _TA, RS, 1.0, 10), ValueError, "Ra must be negative definite"),
        (lambda: finite_horizon_lqr(_TS, _TA, RS, -np.eye(2), 10), ValueError,
         r"Incompatible dimensions of Ra: expected \(1, 1\) but found \(2, 2\)"),
        (lambda: finite_horizon_lqr(np.full((4, 4), np.nan), _TA, RS, RA, 10), ValueError,
         "Ts must be finite"),
        (lambda: finite_horizon_lqr(np.ones((4, 3)), _TA, RS, RA, 10), ValueError,
         r"Ts must be a square 2-D array \(n, n\), got shape \(4, 3\)"),
        (lambda: finite_horizon_lqr(_TS, np.ones((3, 1)), RS, RA, 10), ValueError,
         r"Incompatible dimensions of Ta: expected \(4, m\)"),
        (lambda: finite_horizon_lqr(_TS, _TA, RS, RA, 0), ValueError, "horizon must be >= 1"),
        (lambda: finite_horizon_lqr(_TS, _TA, RS, RA, 2.5), TypeError, "horizon must be an int"),
        (lambda: finite_horizon_lqr([["a"] * 4] * 4, _TA, RS, RA, 10), TypeError,
         "Ts must be an array of numbers"),
        (lambda: riccati_step(np.eye(4), _TS, _TA, RS, RA), ValueError, "V must be negative semidefinite"),
        (lambda: dlqr_gain(_TS, _TA, np.triu(np.ones((4, 4))), 1.0), ValueError, "Q must be symmetric"),
        (lambda: dlqr_gain(_TS, _TA, -RS, -1.0), ValueError,
         r"R must be positive definite \(cost form"),
        (lambda: lqr_gain(_TS, _TA, RS, 1.0), ValueError, "Q must be positive semidefinite"),
        (lambda: dlqr_gain(_TS, _TA, np.diag([1.0, np.nan, 1.0, 1.0]), 1.0), ValueError, "Q must be finite"),
        (lambda: discretize_euler(_TS, _TA, -0.1), ValueError, r"dt must be finite and > 0"),
        (lambda: discretize_zoh(_TS, _TA, "0.02"), TypeError, "dt must be a real number"),
        (lambda: augment_affine(np.zeros(3), _TS, _TA, np.zeros(4)), ValueError,
         r"Incompatible dimensions of f0: expected \(4,\) but found \(3,\)"),
        (lambda: upright_discrete_system(CartPoleParams(), method="tustin"), ValueError,
         "method must be one of"),
    ],
)
def test_bad_inputs(call, error, match):
    with pytest.raises(error, match=match):
        call()
