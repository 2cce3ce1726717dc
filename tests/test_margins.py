"""Stability margins of the LQR loop (cartpole_course.margins)."""

import math

import control
import numpy as np
import pytest

from cartpole_course import CartPoleParams, linearize_upright, lqr
from cartpole_course.margins import closed_loop_radius, gain_interval, loop_transfer, stability_margins


def test_scalar_discrete_interval_is_exact():
    # s' = 1.5 s + a, a = -s: closed loop 1.5 - k, stable for 0.5 < k < 2.5
    lo, hi = gain_interval([[1.5]], [[1.0]], [-1.0], dt=0.1)
    assert lo == pytest.approx(0.5, abs=1e-9) and hi == pytest.approx(2.5, abs=1e-9)


def test_scalar_continuous_interval_is_exact():
    # x' = 2 x + a, a = -4 x: closed loop 2 - 4k < 0 for k > 1/2
    lo, hi = gain_interval([[2.0]], [[1.0]], [-4.0])
    assert lo == pytest.approx(0.5, abs=1e-9) and math.isinf(hi)


def test_loop_transfer_sign_closes_to_a_plus_bk():
    A, B = linearize_upright(CartPoleParams())
    K = lqr.lqr_gain(A, B, np.eye(4), 1.0)
    closed = control.feedback(loop_transfer(A, B, K), 1)
    np.testing.assert_allclose(np.sort_complex(closed.poles()), np.sort_complex(np.linalg.eigvals(A + B @ K)),
                               atol=1e-8)


def test_continuous_lqr_keeps_its_guarantees():
    A, B = linearize_upright(CartPoleParams.blog())
    K = lqr.lqr_gain(A, B, np.diag([5.0, 1.0, 5.0, 1.0]), 1.0)
    m = stability_margins(A, B, K)
    assert m.gain_low <= 0.5 and math.isinf(m.gain_high)
    assert m.phase_margin >= 60.0
    assert m.return_difference >= 1.0 - 1e-6


def test_discrete_lqr_has_a_finite_upper_gain_margin():
    params = CartPoleParams.blog()
    Ts, Ta = lqr.upright_discrete_system(params)
    K = lqr.dlqr_gain(Ts, Ta, np.diag([5.0, 1.0, 5.0, 1.0]), 1.0)
    m = stability_margins(Ts, Ta, K, dt=params.dt)
    assert 1.0 < m.gain_high < math.inf and 0.0 < m.gain_low < 1.0
    assert closed_loop_radius(Ts, Ta, K, 0.999 * m.gain_high, dt=params.dt) < 1.0
    assert closed_loop_radius(Ts, Ta, K, 1.001 * m.gain_high, dt=params.dt) > 1.0


def test_inputs_are_checked():
    with pytest.raises(ValueError, match="not stable at k = 1"):
        gain_interval([[1.5]], [[1.0]], [1.0], dt=0.1)
    with pytest.raises(ValueError, match="only single-input"):
        loop_transfer(np.eye(2), np.eye(2), np.ones((2, 2)))
    with pytest.raises(ValueError, match="Incompatible dimensions of K"):
        loop_transfer(np.eye(2), np.ones((2, 1)), np.ones(3))
    with pytest.raises(ValueError, match="k_range"):
        gain_interval([[1.5]], [[1.0]], [-1.0], dt=0.1, k_range=(2.0, 3.0))
    with pytest.raises(ValueError, match="dt must be finite and > 0"):
        loop_transfer([[1.0]], [[1.0]], [-1.0], dt=-0.1)
