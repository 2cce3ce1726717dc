"""Tests of cartpole_course.linearization and of the blog's affine 5-state system."""

import numpy as np
import pytest

from cartpole_course import CartPoleParams, affine_discrete_system, derivatives, linearize
from cartpole_course.linearization import linearize_upright

BLOG_REF = [1.0, 0.3, 0.5, 0.7]


def test_blog_linearisation_to_printed_digits():
    # "Cart Pole with Actuator Limits" (seed 000): f0, J_s and J_a, 3 decimals.
    f0, A, B = linearize(CartPoleParams.blog(), BLOG_REF)
    np.testing.assert_array_equal(np.round(f0, 3), [0.300, -0.274, 0.700, 3.704])
    printed_A = [[0, 1, 0, 0], [0, 0, -0.323, 0.064], [0, 0, 0, 1], [0, 0, 6.564, -0.042]]
    np.testing.assert_array_equal(np.round(A, 3), printed_A)
    np.testing.assert_array_equal(np.round(B.ravel(), 3), [0, 0.959, 0, -0.632])
    assert f0.shape == (4,) and A.shape == (4, 4) and B.shape == (4, 1)


def test_blog_affine_euler_system_to_printed_digits():
    Ts, Ta = affine_discrete_system(CartPoleParams.blog(), BLOG_REF, dt=0.02, method="euler")
    assert Ts.shape == (5, 5) and Ta.shape == (5, 1)
    # rows as printed, each entry to the decimals the blog prints
    printed = {
        0: ([1, 0.02, 0, 0, 0], [0, 2, 0, 0, 0]),
        1: ([0, 1, -0.00646, 0.00129, -0.00315], [0, 0, 5, 5, 5]),
        2: ([0, 0, 1, 0.02, 0], [0, 0, 0, 2, 0]),
        3: ([0, 0, 0.131, 0.999, 0.00903], [0, 0, 3, 3, 5]),
        4: ([0, 0, 0, 0, 1], [0, 0, 0, 0, 0]),
    }
    for i, (row, decimals) in printed.items():
        got = [round(v, d) for v, d in zip(Ts[i], decimals)]
        np.testing.assert_allclose(got, row, atol=1e-12, err_msg=f"row {i}")
    got_Ta = [round(v, d) for v, d in zip(Ta.ravel(), [0, 3, 0, 4, 0])]
    np.testing.assert_allclose(got_Ta, [0, 0.019, 0, -0.0126, 0], atol=1e-12)


def _central_differences(params, s, a, h=1e-6):
    A = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        A[:, j] = (derivatives(s + e, a, params) - derivatives(s - e, a, params)) / (2 * h)
    B = (derivatives(s, a + h, params) - derivatives(s, a - h, params)) / (2 * h)
    return A, B[:, None]


@pytest.mark.parametrize("params", [CartPoleParams(), CartPoleParams.blog()])
def test_jacobians_match_finite_differences(params):
    rng = np.random.default_rng(7)
    for _ in range(10):
        s = rng.uniform([-2, -2, -np.pi, -3], [2, 2, np.pi, 3])
        a = float(rng.uniform(-10, 10))
        f0, A, B = linearize(params, s, a)
        A_fd, B_fd = _central_differences(params, s, a)
        np.testing.assert_allclose(f0, derivatives(s, a, params), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(A, A_fd, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(B, B_fd, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("params", [CartPoleParams(), CartPoleParams.blog(),
                                    CartPoleParams(mass_cart=2.5, mass_pole=0.4, length=0.8, gravity=9.81)])
def test_upright_matches_closed_form(params):
    A, B = linearize_upright(params)
    M, mp, g, l = params.total_mass, params.mass_pole, params.gravity, params.length
    d = 4 / 3 * M - mp
    A_expected = np.array([[0, 1, 0, 0], [0, 0, -mp * g / d, 0], [0, 0, 0, 1], [0, 0, M * g / (l * d), 0]])
    B_expected = np.array([[0], [4 / 3 / d], [0], [-1 / (l * d)]])
    np.testing.assert_allclose(A, A_expected, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(B, B_expected, rtol=1e-13, atol=1e-14)
    f0, _, _ = linearize(params, np.zeros(4))
    np.testing.assert_array_equal(f0, np.zeros(4))


def test_report003_appendix_matrices_are_gymnasium_upright():
    # Report 003's A_0, B_0 are the upright linearisation with Gymnasium's l = 0.5.
    A, B = linearize_upright(CartPoleParams())
    assert round(A[1, 2], 3) == -0.717 and round(A[3, 2], 3) == 15.776
    np.testing.assert_allclose(B.ravel(), [0, 0.97560972, 0, -1.46341467], atol=5e-9)


@pytest.mark.parametrize(
    "args, error, match",
    [
        (({"length": 1.0}, BLOG_REF), TypeError, "params must be a CartPoleParams"),
        ((CartPoleParams(), [1.0, 0.3, 0.5]), ValueError, r"state_ref must have shape \(\.\.\., 4\)"),
        ((CartPoleParams(), np.zeros((2, 4))), ValueError, r"state_ref must have shape \(4,\)"),
        ((CartPoleParams(), [1.0, np.nan, 0.5, 0.7]), ValueError, "state_ref must be finite"),
        ((CartPoleParams(), ["a", "b", "c", "d"]), TypeError, "state_ref must be an array of numbers"),
        ((CartPoleParams(), BLOG_REF, np.inf), ValueError, "force_ref must be finite"),
        ((CartPoleParams(), BLOG_REF, [1.0, 2.0]), ValueError, "force_ref must be a scalar"),
    ],
)
def test_bad_inputs(args, error, match):
    with pytest.raises(error, match=match):
        linearize(*args)


def test_affine_bad_inputs():
    with pytest.raises(ValueError, match="method must be one of"):
        affine_discrete_system(CartPoleParams.blog(), BLOG_REF, method="rk4")
    with pytest.raises(ValueError, match="coordinates must be one of"):
        affine_discrete_system(CartPoleParams.blog(), BLOG_REF, coordinates="relative")
    with pytest.raises(ValueError, match=r"dt must be finite and > 0"):
        affine_discrete_system(CartPoleParams.blog(), BLOG_REF, dt=-0.02)
