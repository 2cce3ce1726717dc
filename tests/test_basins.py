"""Tests of cartpole_course.basins: basins of attraction of LQR with and without the limit."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from cartpole_course import CartPoleParams, linear_policy, simulate, wrap_angle  # noqa: E402
from cartpole_course.basins import BasinResult, basin_of_attraction, plot_basin  # noqa: E402
from cartpole_course.lqr import finite_horizon_lqr, upright_discrete_system  # noqa: E402

PARAMS = CartPoleParams.blog()
TS, TA = upright_discrete_system(PARAMS)
K = finite_horizon_lqr(TS, TA, np.diag([-5.0, -1.0, -5.0, -1.0]), -1.0, 2000)[0]
THETA = np.linspace(-np.pi, np.pi, 51)
THETA_DOT = np.linspace(-8.0, 8.0, 51)


@pytest.fixture(scope="session")
def basins():
    policy = linear_policy(K)
    free = basin_of_attraction(policy, THETA, THETA_DOT, PARAMS)
    clamped = basin_of_attraction(policy, THETA, THETA_DOT, PARAMS, force_limit=1.0)
    return free, clamped


def test_result_shapes_and_fraction(basins):
    free, _ = basins
    assert isinstance(free, BasinResult)
    assert free.success.shape == free.left_track.shape == (51, 51)
    assert free.final_states.shape == (51, 51, 4)
    assert free.area_fraction == pytest.approx(free.success.mean())
    assert not (free.success & free.left_track).any()


def test_lqr_basin_contains_the_origin_neighbourhood():
    theta = np.linspace(-0.1, 0.1, 5)
    theta_dot = np.linspace(-0.2, 0.2, 5)
    free = basin_of_attraction(linear_policy(K), theta, theta_dot, PARAMS)
    assert free.success.all()
    assert free.success[2, 2]  # the origin itself


def test_clamped_basin_is_smaller_and_its_extra_states_swing_through(basins):
    free, clamped = basins
    assert 0 < clamped.area_fraction < free.area_fraction
    extra = np.argwhere(clamped.success & ~free.success)
    # The clamped-only states start far from upright: the unconstrained LQR asks for
    # forces that drive the cart off the track, while the clamped one lets the pole
    # fall past horizontal, swing and be caught again.
    s0 = np.array([[0.0, 0.0, THETA[i], THETA_DOT[j]] for i, j in extra])
    assert len(s0) > 0
    free_runs = simulate(linear_policy(K), s0, 500, PARAMS)
    clamped_runs = simulate(linear_policy(K), s0, 500, PARAMS, force_limit=1.0)
    assert free_runs.left_track.all()
    assert (np.abs(wrap_angle(clamped_runs.states[..., 2])).max(axis=0) > np.pi / 2).all()


def test_per_state_loop_matches_the_batch():
    theta, theta_dot = np.linspace(-0.3, 0.3, 3), np.linspace(-1.0, 1.0, 3)
    batch = basin_of_attraction(linear_policy(K), theta, theta_dot, PARAMS, steps=200, hold_steps=20,
                                force_limit=1.0)
    calls = []

    def one_state(s):
        assert s.shape == (4,)
        calls.append(1)
        return float(np.dot(K, [s[0], s[1], wrap_angle(s[2]), s[3]]))

    loop = basin_of_attraction(one_state, theta, theta_dot, PARAMS, steps=200, hold_steps=20,
                               force_limit=1.0, vectorized=False)
    np.testing.assert_array_equal(loop.success, batch.success)
    np.testing.assert_allclose(loop.final_states, batch.final_states, atol=1e-9)
    assert len(calls) <= 9 * 200  # off-track states are skipped


def test_tolerances_decide_success():
    theta, theta_dot = np.array([0.05]), np.array([0.0])
    loose = basin_of_attraction(linear_policy(K), theta, theta_dot, PARAMS, steps=20, hold_steps=0,
                                tol=10.0)
    tight = basin_of_attraction(linear_policy(K), theta, theta_dot, PARAMS, steps=20, hold_steps=0,
                                tol=[1e-6, 1e-6, 1e-6, 1e-6])
    assert loose.success.all() and not tight.success.any()


def test_plot_basin_draws_and_labels(basins):
    ax = plot_basin(basins[0])
    assert "%" in ax.get_title() and ax.get_xlabel().startswith("initial")
    with pytest.raises(TypeError, match="result must be a BasinResult"):
        plot_basin(np.zeros((3, 3)))


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(theta_grid=np.zeros((2, 2))), ValueError, "theta_grid must be a non-empty 1-D array"),
        (dict(theta_dot_grid=[np.nan]), ValueError, "theta_dot_grid must be finite"),
        (dict(theta_grid="abc"), TypeError, "theta_grid must be a 1-D array of numbers"),
        (dict(params="blog"), TypeError, "params must be a CartPoleParams"),
        (dict(steps=0), ValueError, "steps must be >= 1"),
        (dict(steps=1.5), TypeError, "steps must be an integer"),
        (dict(hold_steps=20), ValueError, "hold_steps must be <= steps"),
        (dict(tol=[0.1, 0.1]), ValueError, "tol must be a number or have shape"),
        (dict(tol=-1.0), ValueError, "tol must be finite and > 0"),
        (dict(policy=3), TypeError, "policy must be callable"),
    ],
)
def test_bad_inputs(kwargs, exc, match):
    args = dict(policy=linear_policy(K), theta_grid=[0.0], theta_dot_grid=[0.0], params=PARAMS, steps=10,
                hold_steps=5)
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        basin_of_attraction(**args)


def test_edge_is_the_last_angle_before_the_first_failure():
    from cartpole_course.basins import BasinResult

    theta = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    ok = np.array([[True], [True], [True], [False], [True]])  # a success past the edge does not count
    r = BasinResult(theta, np.array([0.0]), ok, ~ok, np.zeros((5, 1, 4)), 0.8, 10, 2, np.ones(4), None, 0.0)
    assert r.edge() == 0.2
    none = BasinResult(theta, np.array([0.0]), ~np.ones((5, 1), bool), ok, np.zeros((5, 1, 4)), 0.0, 10, 2,
                       np.ones(4), None, 0.0)
    assert none.edge() == 0.0
    with pytest.raises(ValueError, match="theta_dot_index must be in"):
        r.edge(1)
