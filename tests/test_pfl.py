"""Partial feedback linearisation (cartpole_course.pfl)."""

import numpy as np
import pytest

from cartpole_course import CartPoleParams, derivatives, lqr
from cartpole_course.pfl import affine_in_force, collocated_force, noncollocated_force, pfl_policy


@pytest.fixture(scope="session")
def states():
    rng = np.random.default_rng(5)
    return rng.uniform([-2, -3, -np.pi, -6], [2, 3, np.pi, 6], size=(500, 4))


@pytest.mark.parametrize("params", [CartPoleParams(), CartPoleParams.blog()])
def test_collocated_force_makes_x_ddot_follow(states, params):
    u = np.linspace(-3, 3, len(states))
    F = collocated_force(states, u, params)
    np.testing.assert_allclose(derivatives(states, F, params)[:, 1], u, atol=1e-10)
    # the closed form derived in the swing-up chapter
    th, thd = states[:, 2], states[:, 3]
    m, M, ell, g = params.mass_pole, params.total_mass, params.length, params.gravity
    closed = (M - 0.75 * m * np.cos(th) ** 2) * u - m * ell * thd**2 * np.sin(th) + 0.75 * m * g * np.sin(th) * np.cos(th)
    np.testing.assert_allclose(F, closed, rtol=1e-10, atol=1e-10)


def test_noncollocated_force_makes_theta_ddot_follow_except_when_horizontal(states):
    params = CartPoleParams()
    keep = np.abs(np.cos(states[:, 2])) > 0.05
    v = np.linspace(-5, 5, len(states))[keep]
    F = noncollocated_force(states[keep], v, params)
    np.testing.assert_allclose(derivatives(states[keep], F, params)[:, 3], v, rtol=1e-8, atol=1e-8)
    assert abs(float(noncollocated_force([0.0, 0.0, np.pi / 2, 0.0], 1.0, params))) > 1e10


def test_the_coupling_coefficients():
    params = CartPoleParams()
    c0, c1, d0, d1 = affine_in_force(np.array([0.0, 0.0, 0.3, 0.0]), params)
    M, m = params.total_mass, params.mass_pole
    assert c1 == pytest.approx(1.0 / (M - 0.75 * m * np.cos(0.3) ** 2), rel=1e-12)
    assert d1 < 0 and c1 > 0


def test_pfl_policy_is_clipped_and_hands_over_to_lqr():
    params = CartPoleParams.blog()
    Ts, Ta = lqr.upright_discrete_system(params)
    K = lqr.finite_horizon_lqr(Ts, Ta, np.diag([-5.0, -1.0, -5.0, -1.0]), -1.0, 1000)[0]
    policy = pfl_policy(params, lqr_gain=K, force_limit=1.0)
    s = np.array([[0.0, 0.0, np.pi, 0.0], [0.0, 0.0, 1.57, 0.1], [0.1, 0.0, 0.05, 0.0]])
    F = policy(s)
    assert np.all(np.abs(F) <= 1.0)
    assert F[2] == pytest.approx(np.clip(s[2] @ K, -1, 1))
    assert np.all(np.isfinite(policy.requested_force(s[:2])))


def test_inputs_are_checked():
    params = CartPoleParams()
    with pytest.raises(TypeError, match="lqr_gain is required"):
        pfl_policy(params)
    with pytest.raises(ValueError, match="lqr_gain must be 4"):
        pfl_policy(params, lqr_gain=[1.0, 2.0])
    with pytest.raises(ValueError, match="k_p must be finite and > 0"):
        pfl_policy(params, k_p=0.0, lqr_gain=np.ones(4))
    with pytest.raises(ValueError, match="force_limit"):
        pfl_policy(params, lqr_gain=np.ones(4), force_limit=0.0)
    with pytest.raises(ValueError, match=r"state must have shape \(\.\.\., 4\)"):
        collocated_force(np.zeros(3), 0.0, params)
    with pytest.raises(TypeError, match="params must be a CartPoleParams"):
        collocated_force(np.zeros(4), 0.0, None)
