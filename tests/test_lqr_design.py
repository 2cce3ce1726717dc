"""Controllability, stabilisability, detectability and Bryson's rule (cartpole_course.lqr_design)."""

import control
import numpy as np
import pytest

from cartpole_course import CartPoleParams, lqr
from cartpole_course.lqr_design import (bryson_weights, controllability_matrix, controllability_rank,
                                        is_detectable, is_stabilisable, uncontrollable_modes)


def test_controllability_matrix_is_kalmans():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    np.testing.assert_array_equal(controllability_matrix(A, B), [[0.0, 1.0], [1.0, 0.0]])
    assert controllability_rank(A, B) == 2
    assert uncontrollable_modes(A, B).size == 0


def test_upright_cartpole_is_controllable_and_the_affine_system_is_not():
    params = CartPoleParams.blog()
    Ts, Ta = lqr.upright_discrete_system(params)
    assert controllability_rank(Ts, Ta) == 4
    Ts5, Ta5 = lqr.affine_discrete_system(params, [1.0, 0.3, 0.5, 0.7])
    assert controllability_rank(Ts5, Ta5) == 4          # of 5: the constant state
    modes = uncontrollable_modes(Ts5, Ta5)
    np.testing.assert_allclose(modes, [1.0], atol=1e-9)  # the constant state's eigenvalue, on the unit circle
    assert not is_stabilisable(Ts5, Ta5, discrete=True)
    assert is_stabilisable(Ts, Ta, discrete=True)


def test_diagonal_system_modes():
    A = np.diag([-1.0, 2.0, 0.5])
    B = np.array([[1.0], [0.0], [1.0]])
    np.testing.assert_allclose(np.sort(uncontrollable_modes(A, B).real), [2.0])
    assert not is_stabilisable(A, B, discrete=False)
    A2 = np.diag([-1.0, -2.0, 0.5])
    assert is_stabilisable(A2, B, discrete=False)


def test_detectability():
    A = np.diag([2.0, -1.0])
    assert is_detectable(A, np.eye(2), discrete=False)
    assert is_detectable(A, np.diag([1.0, 0.0]), discrete=False)      # the hidden mode is stable
    assert not is_detectable(A, np.diag([0.0, 1.0]), discrete=False)  # the unstable mode is invisible
    Q5 = np.diag([5.0, 1.0, 5.0, 1.0, 0.0])
    # away from an equilibrium the constant feeds the weighted states through the affine column: seen
    Ts5, _ = lqr.affine_discrete_system(CartPoleParams.blog(), [1.0, 0.3, 0.5, 0.7])
    assert is_detectable(Ts5, Q5, discrete=True)
    # at the upright equilibrium the affine column is 0 and the unweighted constant is invisible
    Ts5_up, _ = lqr.affine_discrete_system(CartPoleParams.blog(), np.zeros(4))
    assert not is_detectable(Ts5_up, Q5, discrete=True)


def test_dlqr_refuses_the_affine_system():
    Ts5, Ta5 = lqr.affine_discrete_system(CartPoleParams.blog(), [1.0, 0.3, 0.5, 0.7])
    with pytest.raises(Exception):
        control.dlqr(Ts5, Ta5, np.diag([5.0, 1.0, 5.0, 1.0, 0.0]), np.eye(1))


def test_bryson_weights():
    Q, R = bryson_weights([0.5, 1.0, 0.1, np.inf], 8.0)
    np.testing.assert_allclose(np.diag(Q), [4.0, 1.0, 100.0, 0.0])
    np.testing.assert_allclose(R, [[1 / 64]])


@pytest.mark.parametrize("kwargs, err, match", [
    (dict(state_max=[1.0, 0.0], force_max=1.0), ValueError, "state_max must be > 0"),
    (dict(state_max=[[1.0]], force_max=1.0), ValueError, r"state_max must have shape \(n,\)"),
    (dict(state_max=[1.0], force_max=-1.0), ValueError, "force_max must be finite and > 0"),
    (dict(state_max="a", force_max=1.0), TypeError, "state_max must be numbers"),
])
def test_bryson_checks_its_inputs(kwargs, err, match):
    with pytest.raises(err, match=match):
        bryson_weights(**kwargs)


def test_inputs_are_checked():
    with pytest.raises(ValueError, match="Incompatible dimensions of B"):
        controllability_matrix(np.eye(2), np.ones((3, 1)))
    with pytest.raises(TypeError, match="discrete must be a bool"):
        is_stabilisable(np.eye(2), np.ones((2, 1)), discrete=1)
    with pytest.raises(ValueError, match="Q must be positive semidefinite"):
        is_detectable(np.eye(2), -np.eye(2), discrete=True)
    with pytest.raises(ValueError, match="Incompatible dimensions of Q"):
        is_detectable(np.eye(2), np.eye(3), discrete=True)
    with pytest.raises(ValueError, match="tol must be"):
        controllability_rank(np.eye(2), np.ones((2, 1)), tol=-1.0)
