"""The checkers of chapter 5 pass a correct answer, fail a wrong one helpfully, and spot a stub."""

import math

import numpy as np
import pytest
from checker_contract import checker_contract, stub  # noqa: F401

cp = pytest.importorskip("cvxpy")

from cartpole_course import checks, simulate, wrap_angle  # noqa: E402
from cartpole_course.checks import CheckFailed, NotAttempted  # noqa: E402
from cartpole_course.checks import limits as limit_checks  # noqa: E402


# ------------------------------------------------------------ correct answers
def clamp_ok(policy, force_limit):
    def saturated(states):
        return np.clip(policy(states), -force_limit, force_limit)
    return saturated


def plan_ok(Ts, Ta, Rs, Ra, s0, horizon, force_limit, limited=True, sign=1.0):
    Ta = np.asarray(Ta, dtype=float).reshape(-1)
    a = cp.Variable(horizon)
    s = cp.Variable((len(s0), horizon + 1))
    cons = [s[:, 0] == s0]
    reward = 0
    for i in range(horizon):
        cons.append(s[:, i + 1] == Ts @ s[:, i] + sign * Ta * a[i])
        reward = reward + cp.quad_form(s[:, i], Rs) + Ra * cp.square(a[i])
    if limited:
        cons += [a <= force_limit, a >= -force_limit]
    cp.Problem(cp.Maximize(reward), cons).solve()
    return a.value


def success_ok(policy, theta_grid, theta_dot_grid, params, force_limit, steps, hold_steps, tol,
               wrap=True, final_only=False, transpose=False):
    T, O = np.meshgrid(theta_grid, theta_dot_grid, indexing="ij")
    s0 = np.stack([np.zeros_like(T), np.zeros_like(T), T, O], axis=-1)
    r = simulate(policy, s0, steps, params, force_limit=force_limit)
    tail = r.states[-1:] if final_only else r.states[-(hold_steps + 1):]
    theta = wrap_angle(tail[..., 2]) if wrap else tail[..., 2]
    err = np.abs(np.stack([tail[..., 0], tail[..., 1], theta, tail[..., 3]], axis=-1))
    ok = ~r.left_track & np.all(err <= np.asarray(tol), axis=(0, -1))
    return ok.T if transpose else ok


def angle_ok(policy, params, force_limit):
    theta = np.arange(0.0, 1.0, 0.001)
    ok = success_ok(policy, theta, [0.0], params, force_limit, 500, 50, limit_checks.DEFAULT_TOL)[:, 0]
    return float(theta[np.argmax(~ok) - 1])


# --------------------------------------------------------------- wrong answers
def clamp_upper_only(policy, force_limit):
    return lambda states: np.minimum(policy(states), force_limit)


def clamp_rescaled(policy, force_limit):
    def scaled(states):
        f = np.asarray(policy(states), dtype=float)
        return f * force_limit / max(np.abs(f).max(), force_limit)
    return scaled


def clamp_returns_forces(policy, force_limit):
    return np.clip(policy(np.zeros(4)), -force_limit, force_limit)


def plan_no_limit(*args):
    return plan_ok(*args, limited=False)


def plan_wrong_sign(*args):
    return plan_ok(*args, sign=-1.0)


def plan_clipped_afterwards(Ts, Ta, Rs, Ra, s0, horizon, force_limit):
    return np.clip(plan_ok(Ts, Ta, Rs, Ra, s0, horizon, force_limit, limited=False), -force_limit, force_limit)


def success_no_wrap(*args):
    return success_ok(*args, wrap=False)


def success_final_only(*args):
    return success_ok(*args, final_only=True)


def success_transposed(*args):
    return success_ok(*args, transpose=True)


def angle_static_bound(policy, params, force_limit):
    return math.atan(force_limit / (params.total_mass * params.gravity))


def angle_anywhere(policy, params, force_limit):
    """The largest recovering angle anywhere on the line, not the edge of the connected region."""
    theta = np.arange(0.0, 1.0, 0.001)
    ok = success_ok(policy, theta, [0.0], params, force_limit, 500, 50, limit_checks.DEFAULT_TOL)[:, 0]
    return float(theta[ok].max())


def clamped_weights_ok():
    return np.diag([5.0, 1.0, 5.0, 1.0]), 10.0  # edge 0.084 rad (R = 100 gives only 0.075)


def clamped_weights_blog():
    return np.diag([5.0, 1.0, 5.0, 1.0]), 1.0


def clamped_weights_not_a_pair():
    return np.eye(4)


# Exercise 5.6: the angles of the region s^T P s <= c
def angles_ok(P, level):
    return math.sqrt(level / P[2, 2]), math.sqrt(level * np.linalg.inv(P)[2, 2])


def angles_swapped(P, level):
    return angles_ok(P, level)[::-1]


def angles_no_sqrt(P, level):
    return level / P[2, 2], level * np.linalg.inv(P)[2, 2]


def angles_theta_dot_index(P, level):
    return math.sqrt(level / P[3, 3]), math.sqrt(level * np.linalg.inv(P)[3, 3])


def angles_widest_is_rest(P, level):
    rest = angles_ok(P, level)[0]
    return rest, rest


def angles_longest_axis(P, level):
    return angles_ok(P, level)[0], math.sqrt(level / np.linalg.eigvalsh(P)[0])


def angles_divided_by_inverse(P, level):
    return angles_ok(P, level)[0], math.sqrt(level / np.linalg.inv(P)[2, 2])


def angles_degrees(P, level):
    return tuple(math.degrees(a) for a in angles_ok(P, level))


CASES = [
    ("clamp_policy", "5.1", clamp_ok,
     [(clamp_upper_only, "below -1"), (clamp_rescaled, "do not rescale"),
      (clamp_returns_forces, "should return a function")]),
    ("constrained_plan", "5.2", plan_ok,
     [(plan_no_limit, "force limit is missing"), (plan_wrong_sign, "opposite sign"),
      (plan_clipped_afterwards, "clipped afterwards")]),
    ("basin_success", "5.3", success_ok,
     [(success_no_wrap, "wrap the angle"), (success_final_only, "not only the final one"),
      (success_transposed, "indexing='ij'")]),
    ("largest_recoverable_angle", "5.4", angle_ok,
     [(angle_static_bound, "static bound"), (angle_anywhere, "connected region")]),
    ("tuned_clamped_weights", "5.5", clamped_weights_ok,
     [(clamped_weights_blog, "specification"), (clamped_weights_not_a_pair, "(Q, R)")]),
    ("lyapunov_angle", "5.A", lambda: limit_checks._lyapunov_reference(),
     [(lambda: math.degrees(limit_checks._lyapunov_reference()), "radians"), (lambda: 0.0926, "P[2, 2]")]),
    ("lyapunov_angles", "5.6", angles_ok,
     [(angles_swapped, "wrong order"), (angles_no_sqrt, "square root"), (angles_theta_dot_index, "index 3"),
      (angles_widest_is_rest, "not the one at rest"), (angles_longest_axis, "longest semi-axis"),
      (angles_divided_by_inverse, "multiplied by c"), (angles_degrees, "degrees")]),
]


globals().update(checker_contract(limit_checks, CASES))


def test_wrong_return_types_fail_readably():
    with pytest.raises(CheckFailed, match="shape"):
        checks.constrained_plan(lambda *args: np.zeros(3))
    with pytest.raises(CheckFailed, match="should have shape"):
        checks.basin_success(lambda *args: np.zeros(5, dtype=bool))
    with pytest.raises(CheckFailed, match="one number"):
        checks.largest_recoverable_angle(lambda *args: [0.1, 0.2])
    with pytest.raises(CheckFailed, match="ZeroDivisionError"):
        checks.clamp_policy(lambda policy, limit: (lambda s: 1 / 0))


def test_reference_angle_grows_with_the_limit_and_stays_below_the_static_bound():
    params = limit_checks.blog_setup()[0]
    mg = params.total_mass * params.gravity
    angles = [limit_checks.recoverable_angle(f) for f in limit_checks.ANGLE_LIMITS]
    assert all(a < b for a, b in zip(angles, angles[1:]))
    assert all(0 < a < math.atan(f / mg) for a, f in zip(angles, limit_checks.ANGLE_LIMITS))


def test_clamped_spec_is_achievable_and_the_blog_gain_misses_it():
    spec = limit_checks.CLAMPED_SPEC
    assert limit_checks.clamped_edge(*clamped_weights_ok()) >= spec["min_edge"]
    assert limit_checks.clamped_edge(*clamped_weights_blog()) < spec["min_edge"]
