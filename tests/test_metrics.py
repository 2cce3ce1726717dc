"""Tests of cartpole_course.metrics: settling step, overshoot, peak force."""

import numpy as np
import pytest

from cartpole_course import CartPoleParams, linear_policy, simulate
from cartpole_course.metrics import overshoot, peak_force, settling_step


def _traj(theta):
    s = np.zeros((len(theta), 4))
    s[:, 2] = theta
    return s


# ------------------------------------------------------------- settling_step
def test_settling_step_exact_small_cases():
    assert settling_step(_traj([0.1, -0.01, 0.002, 0.0, 0.0])) == 2
    assert settling_step(_traj([0.0, 0.0, 0.0])) == 0
    # leaves the band again, then comes back: the later return counts
    assert settling_step(_traj([0.1, 0.001, 0.01, 0.001, 0.0])) == 3
    # the boundary itself is inside the band
    assert settling_step(_traj([0.1, 0.003, 0.003])) == 1


def test_settling_step_not_settled_is_minus_one():
    assert settling_step(_traj([0.1, 0.0, 0.1])) == -1


def test_settling_step_components_and_per_component_tol():
    s = np.zeros((4, 4))
    s[:, 0] = [1.0, 1.0, 0.5, 0.0]   # x settles at step 3 (tol 0.003)
    s[:, 2] = [0.1, 0.0, 0.0, 0.0]   # theta settles at step 1
    assert settling_step(s) == 3
    assert settling_step(s, components=["theta"]) == 1
    assert settling_step(s, components=(2,)) == 1
    assert settling_step(s, tol=[0.6, 1, 1, 1]) == 2


def test_settling_step_batched_matches_single():
    rng = np.random.default_rng(0)
    s = rng.normal(scale=0.01, size=(50, 3, 2, 4)) * np.geomspace(1, 1e-3, 50)[:, None, None, None]
    batched = settling_step(s)
    assert batched.shape == (3, 2)
    for i in range(3):
        for j in range(2):
            assert batched[i, j] == settling_step(s[:, i, j])


def test_settling_step_lqr_rollout(lqr_gain):
    r = simulate(linear_policy(lqr_gain), [0.02, 0.0, 0.03, 0.0], 600, CartPoleParams())
    k = int(settling_step(r.states))
    assert 0 < k < 600
    assert np.all(np.abs(r.states[k:]) <= 0.003)
    assert np.any(np.abs(r.states[k - 1]) > 0.003)


@pytest.mark.parametrize(
    "states, kwargs, match",
    [
        (np.zeros((5, 3)), {}, r"shape \(T, \.\.\., 4\)"),
        (np.zeros(4), {}, r"shape \(T, \.\.\., 4\)"),
        (np.zeros((0, 4)), {}, "at least one time step"),
        (np.full((3, 4), np.nan), {}, "NaN"),
        (np.zeros((3, 4)), {"tol": 0.0}, "tol must be finite and > 0"),
        (np.zeros((3, 4)), {"tol": [1, 2]}, r"tol must be a number or have shape \(4,\)"),
        (np.zeros((3, 4)), {"components": ["y"]}, "unknown name 'y'"),
        (np.zeros((3, 4)), {"components": [4]}, "indices 0-3"),
        (np.zeros((3, 4)), {"components": []}, "at least one"),
    ],
)
def test_settling_step_errors(states, kwargs, match):
    with pytest.raises(ValueError, match=match):
        settling_step(states, **kwargs)


def test_settling_step_type_error():
    with pytest.raises(TypeError, match="states must be an array"):
        settling_step(object())


# ----------------------------------------------------------------- overshoot
def test_overshoot_definition():
    s = _traj([0.05, 0.01, -0.02, 0.0])
    assert overshoot(s, components=["theta"]).tolist() == [0.02]
    np.testing.assert_allclose(overshoot(s, components=["theta"], relative=True), [0.4])
    # no crossing: no overshoot
    assert overshoot(_traj([0.05, 0.02, 0.0]), components=["theta"]).tolist() == [0.0]
    # negative start: excursion to the positive side
    assert overshoot(_traj([-0.05, 0.03, 0.0]), components=[2]).tolist() == [0.03]
    # zero start: any excursion
    assert overshoot(_traj([0.0, -0.01, 0.0]), components=[2]).tolist() == [0.01]


def test_overshoot_default_components_and_batch():
    s = np.zeros((3, 2, 4))
    s[:, 0, 0] = [1.0, -0.5, 0.0]
    s[:, 1, 2] = [-0.1, 0.2, 0.0]
    out = overshoot(s)
    assert out.shape == (2, 2)
    np.testing.assert_allclose(out, [[0.5, 0.0], [0.0, 0.2]])


def test_overshoot_relative_zero_start():
    out = overshoot(_traj([0.0, 0.0]), components=["theta"], relative=True)
    assert out.tolist() == [0.0]


def test_overshoot_errors():
    with pytest.raises(ValueError, match="components"):
        overshoot(np.zeros((3, 4)), components=["phi"])
    with pytest.raises(TypeError, match="relative must be True or False"):
        overshoot(np.zeros((3, 4)), relative="yes")
    with pytest.raises(ValueError, match="shape"):
        overshoot(np.zeros((3, 5)))


# ---------------------------------------------------------------- peak_force
def test_peak_force():
    assert float(peak_force([0.5, -2.0, 1.0])) == 2.0
    np.testing.assert_array_equal(peak_force([[1.0, -3.0], [-2.0, 0.5]]), [2.0, 3.0])


def test_peak_force_errors():
    with pytest.raises(ValueError, match="T >= 1"):
        peak_force([])
    with pytest.raises(ValueError, match="T >= 1"):
        peak_force(1.0)
    with pytest.raises(ValueError, match="NaN"):
        peak_force([np.nan])
    with pytest.raises(TypeError, match="forces must be an array"):
        peak_force(object())


def test_upright_time_wraps_the_angle_and_needs_the_end_upright():
    from cartpole_course.metrics import upright_time

    times = np.arange(6) * 0.5
    s = np.zeros((6, 3, 4))
    s[:, 0, 2] = [3.0, 1.0, 0.2, 0.01, 2 * np.pi + 0.02, -0.03]  # upright from t = 1.5 s
    s[:, 1, 2] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.5]                   # falls at the end
    s[:, 2, 2] = 0.0                                               # upright throughout
    got = upright_time(times, s, tol=0.05)
    assert got.shape == (3,)
    assert got[0] == 1.5 and np.isinf(got[1]) and got[2] == 0.0
    assert upright_time(times, s[:, 0], tol=0.05) == 1.5


@pytest.mark.parametrize(
    "times, tol, match",
    [(np.arange(5), 0.05, r"times must have shape \(6,\)"), (np.arange(6), 0.0, r"tol must be finite and > 0")],
)
def test_upright_time_bad_inputs(times, tol, match):
    from cartpole_course.metrics import upright_time

    with pytest.raises(ValueError, match=match):
        upright_time(times, np.zeros((6, 4)), tol=tol)
