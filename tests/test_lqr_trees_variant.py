"""Report 003's variant (lqr_trees_variant), the iLQR planner (lqr_trees_plan) and the reach test."""

import math

import numpy as np
import pytest

from cartpole_course import CartPoleParams, lqr, simulate
from cartpole_course.linearization import linearize
from cartpole_course.lqr_trees_plan import EnergyPlanner, PlanCost, euler_jacobians, ilqr, rollout_open_loop
from cartpole_course.lqr_trees_reach import reach_test
from cartpole_course.lqr_trees_tvlqr import goal_lqr
from cartpole_course.lqr_trees_variant import (Q_003, R_003, NearestPointPolicy, control_points, convergence_step,
                                               local_equilibrium, point_gains)
from cartpole_course.physics import step_unchecked

GYM = CartPoleParams()
BLOG = CartPoleParams.blog()


# ------------------------------------------------------------ the variant
def test_control_points_are_seeded_with_the_origin_first():
    a = control_points(5, 3, (-0.3, 0.3), (-1.0, 1.0))
    np.testing.assert_array_equal(a, control_points(5, 3, (-0.3, 0.3), (-1.0, 1.0)))
    assert a.shape == (6, 2) and np.all(a[0] == 0.0)
    assert np.all(np.abs(a[1:, 0]) <= 0.3) and np.all(np.abs(a[1:, 1]) <= 1.0)
    assert control_points(5, 3, include_origin=False).shape == (5, 2)
    with pytest.raises(ValueError, match="n must be an integer >= 0"):
        control_points(-1, 0)


def test_point_gains_at_the_origin_are_the_lqr_designs():
    _, A, B = linearize(GYM, np.zeros(4))
    K = point_gains(GYM, [[0.0, 0.0]])[0]
    np.testing.assert_allclose(K, lqr.lqr_gain(A, B, Q_003, R_003)[0], rtol=1e-12)
    # the affine design at the origin: the affine column is zero, the rest is the discrete design
    Kd = point_gains(GYM, [[0.0, 0.0]], method="discrete")[0]
    Ka = point_gains(GYM, [[0.0, 0.0]], method="affine")[0]
    np.testing.assert_allclose(Ka[:4], Kd, rtol=1e-9)
    assert abs(Ka[4]) < 1e-9
    with pytest.raises(ValueError, match="points must have shape"):
        point_gains(GYM, [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="method must be"):
        point_gains(GYM, [[0.0, 0.0]], method="exact")


def test_local_equilibrium_is_the_origin_only_at_the_origin():
    K = point_gains(GYM, [[0.0, 0.0], [0.2, 0.5]])
    np.testing.assert_allclose(local_equilibrium(GYM, [0.0, 0.0], K[0]), 0.0, atol=1e-12)
    eq = local_equilibrium(GYM, [0.2, 0.5], K[1])
    ref = np.array([0.0, 0.0, 0.2, 0.5])
    f0, A, B = linearize(GYM, ref)
    # it is where the local affine model with a = K s rests
    np.testing.assert_allclose(f0 + A @ (eq - ref) + B[:, 0] * (K[1] @ eq), 0.0, atol=1e-9)
    assert np.abs(eq).max() > 1e-3


def test_nearest_point_policy_wraps_the_angle_and_applies_its_gain():
    pts = np.array([[0.0, 0.0], [3.0, 0.0]])
    gains = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 2.0, 0.0]])
    pol = NearestPointPolicy(pts, gains)
    s = np.array([[0.5, 0.0, 0.1, 0.0], [0.0, 0.0, -3.1, 0.0]])   # -3.1 is 0.18 rad from 3.0, wrapped
    np.testing.assert_array_equal(pol.nearest(s), [0, 1])
    np.testing.assert_allclose(pol(s), [0.5, 2.0 * -3.1])
    with pytest.raises(ValueError, match="gains must have shape"):
        NearestPointPolicy(pts, gains[:1])
    aff = NearestPointPolicy(pts[:1], np.array([[0.0, 0.0, 0.0, 0.0, 0.7]]))
    assert aff(np.zeros(4)) == pytest.approx(0.7)


def test_convergence_step_first_entry_or_minus_one():
    states = np.zeros((5, 2, 4))
    states[:, 0, 2] = [0.5, 0.1, 0.005, 0.001, 0.0]
    states[:, 1, 2] = 0.5
    np.testing.assert_array_equal(convergence_step(states, 0.01), [2, -1])
    states[:, 0, 0] = 1.0                                   # x is far off: only (theta, theta_dot) counts
    np.testing.assert_array_equal(convergence_step(states, 0.01, components=(2, 3)), [2, -1])
    np.testing.assert_array_equal(convergence_step(states, 0.01), [-1, -1])


# -------------------------------------------------------------- the planner
def test_euler_jacobians_match_finite_differences():
    s = np.array([0.3, -0.2, 2.0, 1.5])
    a = 0.4
    Ad, Bd = euler_jacobians(BLOG, s, np.array(a))
    h = 1e-6
    fd = np.column_stack([(step_unchecked(s + h * e, a, BLOG) - step_unchecked(s - h * e, a, BLOG)) / (2 * h)
                          for e in np.eye(4)])
    np.testing.assert_allclose(Ad, fd, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(Bd, (step_unchecked(s, a + h, BLOG) - step_unchecked(s, a - h, BLOG)) / (2 * h),
                               rtol=1e-6, atol=1e-9)


def test_ilqr_respects_the_limit_lowers_the_cost_and_is_feasible():
    s0 = np.array([[0.0, 0.0, 0.6, 0.0], [0.0, 0.0, -0.4, 0.5]])
    cost = PlanCost()
    zero = ilqr(BLOG, s0, 150, 1.0, iterations=1, cost=cost)
    plan = ilqr(BLOG, s0, 150, 1.0, iterations=30, cost=cost)
    assert np.all(np.abs(plan.forces) <= 1.0)
    assert np.all(plan.cost <= zero.cost + 1e-9)
    np.testing.assert_allclose(rollout_open_loop(BLOG, s0, plan.forces), plan.states, rtol=0, atol=1e-12)


def test_energy_planner_stays_within_its_limit():
    pol = EnergyPlanner(BLOG, 0.85)
    rng = np.random.default_rng(4)
    s = rng.uniform([-2, -2, -math.pi, -8], [2, 2, math.pi, 8], size=(500, 4))
    assert np.all(np.abs(pol(s)) <= 0.85 + 1e-12)
    with pytest.raises(ValueError, match="force_limit must be finite and > 0"):
        EnergyPlanner(BLOG, 0.0)


@pytest.mark.slow
def test_reach_test_certifies_a_start_near_upright_and_not_one_off_the_track():
    K, _ = goal_lqr(BLOG, (1.0, 1.0, 10.0, 1.0), 10.0)
    starts = np.array([[0.0, 0.0, 0.02, 0.0], [2.3, 3.0, 0.0, 0.0]])
    res = reach_test(BLOG, starts, 300, 1.0, K, iterations=5, k_energies=(1.0,))
    assert res.reached.tolist() == [True, False]
    assert res.forces.shape == (2, 250) and np.all(np.abs(res.forces) <= 1.0)
    # the certificate is a real trajectory: replaying the forces stays on the track
    replay = simulate(lambda _s, it=iter(res.forces[0]): next(it), starts[0], 250, BLOG)
    assert not replay.left_track
