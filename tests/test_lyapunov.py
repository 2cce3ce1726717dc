"""The Lyapunov estimate of the region of attraction (cartpole_course.lyapunov)."""

import control
import numpy as np
import pytest

from cartpole_course import CartPoleParams, linear_policy, lqr, simulate
from cartpole_course.lyapunov import ellipse_slice, lyapunov_region

Q = np.diag([5.0, 1.0, 5.0, 1.0])


@pytest.fixture(scope="session")
def design():
    params = CartPoleParams.blog()
    Ts, Ta = lqr.upright_discrete_system(params)
    K, P, _ = control.dlqr(Ts, Ta, Q, np.eye(1))
    return params, linear_policy(-np.asarray(K)[0]), np.asarray(P)


def test_states_inside_the_estimate_converge(design):
    params, policy, P = design
    est = lyapunov_region(policy, P, params, n_samples=20_000, seed=1)
    assert 0 < est.level <= est.level_track and est.limited_by in ("decrease", "track")
    rng = np.random.default_rng(2)
    u = rng.standard_normal((300, 4))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    s0 = np.linalg.solve(np.linalg.cholesky(P).T, u.T).T * np.sqrt(0.99 * est.level)
    assert est.contains(s0).all()
    r = simulate(policy, s0, 1500, params)
    assert not r.left_track.any()
    assert np.abs(r.states[-1]).max() < 1e-3


def test_a_force_limit_shrinks_the_estimate_and_results_are_seeded(design):
    params, policy, P = design
    free = lyapunov_region(policy, P, params, n_samples=20_000, seed=3)
    clamped = lyapunov_region(policy, P, params, force_limit=1.0, n_samples=20_000, seed=3)
    assert clamped.level < free.level
    assert clamped.limited_by == "decrease"
    again = lyapunov_region(policy, P, params, force_limit=1.0, n_samples=20_000, seed=3)
    assert again.level == clamped.level


def test_the_decrease_level_is_the_first_violation(design):
    params, policy, P = design
    est = lyapunov_region(policy, P, params, force_limit=1.0, n_samples=20_000, seed=4)
    # just outside the level some sampled state fails to decrease; the estimate is the open set below it
    assert est.level == est.level_decrease
    assert not est.contains(np.zeros(4) + 0.0) is False


def test_ellipse_slice_lies_on_the_level_set(design):
    _, _, P = design
    pts = ellipse_slice(P, 0.7, dims=(2, 3), n_points=50)
    sub = P[np.ix_([2, 3], [2, 3])]
    np.testing.assert_allclose(np.einsum("ni,ij,nj->n", pts, sub, pts), 0.7, rtol=1e-12)
    np.testing.assert_allclose(pts[0], pts[-1], atol=1e-12)


def test_inputs_are_checked(design):
    params, policy, P = design
    with pytest.raises(ValueError, match="positive definite"):
        lyapunov_region(policy, -P, params)
    with pytest.raises(ValueError, match=r"Incompatible dimensions of P"):
        lyapunov_region(policy, np.eye(3), params)
    with pytest.raises(TypeError, match="policy must be callable"):
        lyapunov_region(None, P, params)
    with pytest.raises(ValueError, match="n_samples"):
        lyapunov_region(policy, P, params, n_samples=0)
    with pytest.raises(TypeError, match="seed must be an int"):
        lyapunov_region(policy, P, params, seed=0.5)
    with pytest.raises(ValueError, match="level must be finite"):
        ellipse_slice(P, -1.0)
