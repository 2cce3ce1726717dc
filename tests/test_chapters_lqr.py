"""cartpole_course.chapters.lqr: the LQR chapter's case studies of the blog's gain and report 003."""

import control
import numpy as np
import pytest

from cartpole_course import CartPoleParams, linearize_upright, step
from cartpole_course.chapters import lqr as case


def test_semi_implicit_system_is_the_linearised_semi_implicit_step():
    params = CartPoleParams.blog(integrator="semi-implicit")
    Ts, Ta = case.semi_implicit_system(params)
    eps = 1e-6
    for i in range(4):
        e = np.zeros(4)
        e[i] = eps
        np.testing.assert_allclose(Ts[:, i], (step(e, 0.0, params) - step(-e, 0.0, params)) / (2 * eps), atol=1e-7)
    np.testing.assert_allclose(Ta[:, 0], (step(np.zeros(4), eps, params) - step(np.zeros(4), -eps, params)) / (2 * eps),
                               atol=1e-7)


def test_blog_gain_variants_find_the_pole_length():
    variants, fits = case.blog_gain_variants(CartPoleParams.blog(), np.diag([5.0, 1.0, 5.0, 1.0]), np.eye(1))
    diff = {label.split(" = ")[0]: d for label, _, d in variants}
    assert fits["length"] == pytest.approx(1.0037, abs=1e-4)
    assert diff["best length"] < 1e-3 < diff["Euler, converged (ours)"] < 0.005  # 0.30 % without the fit
    assert diff["zero-order hold"] == pytest.approx(0.0212, abs=5e-4)
    assert diff["Euler, horizon 300"] >= diff["Euler, converged (ours)"]


def test_report003_stated_design_solves_its_riccati_equation():
    A, B = linearize_upright(CartPoleParams())
    np.testing.assert_allclose(case.REPORT003["A0"], A, atol=5e-4)  # printed to three decimals
    np.testing.assert_allclose(case.REPORT003["B0"], B, rtol=1e-7)
    hyp = case.report003_hypotheses(CartPoleParams())
    K, P = hyp[0][1], hyp[0][2]
    assert np.abs(case.care_residual(P, A, B, case.REPORT003["Q"], case.REPORT003["R"])).max() < 1e-6
    assert all(np.isnan(K).any() or case.max_rel_diff(K, case.REPORT003["K0"]) > 0.5 for _, K, _ in hyp)


def test_report003_gain_is_lqr_for_round_weights():
    A, B = linearize_upright(CartPoleParams())
    ratios = case.fit_weights_to_gain(A, B, case.REPORT003["K0"])
    np.testing.assert_allclose(ratios[[0, 1, 3]], [1.05e-4, 800.0, 30.0], rtol=1e-3)
    K = -control.lqr(A, B, np.diag([1.05e-4, 800.0, 3.0, 30.0]), 1.0)[0][0]
    assert case.max_rel_diff(K, case.REPORT003["K0"]) < 1e-6


def test_report003_riccati_solution_fits_a_halved_theta_column():
    A, B = linearize_upright(CartPoleParams())
    fitted, A_fit, B_fit = case.fit_linearisation_to_riccati(case.REPORT003["P0"], case.REPORT003["Q"],
                                                             case.REPORT003["R"], [A[1, 2], A[3, 2], B[1, 0], B[3, 0]])
    P = control.lqr(A_fit, B_fit, case.REPORT003["Q"], case.REPORT003["R"])[1]
    assert case.max_rel_diff(P, case.REPORT003["P0"]) < 1e-5
    assert fitted[1] / A[3, 2] == pytest.approx(0.5, abs=1e-3)


def test_max_rel_diff_checks_shapes():
    assert case.max_rel_diff([1.1, 2.0], [1.0, 2.0]) == pytest.approx(0.1)
    with pytest.raises(ValueError, match="shape"):
        case.max_rel_diff([1.0], [1.0, 2.0])


def test_frequency_scan_of_an_integrator_loop():
    # L = k / s: crossover at k, phase -90 degrees, so a 90 degree margin; |1 + L| -> 1 from above
    scan = case.frequency_scan(np.zeros((1, 1)), np.ones((1, 1)), [-3.0])
    assert scan.crossover == pytest.approx(3.0, rel=1e-9)
    assert scan.phase_margin == pytest.approx(90.0, abs=1e-9)
    assert 1.0 <= scan.return_difference < 1.0 + 1e-6


def test_frequency_scan_keeps_the_lqr_bounds():
    from cartpole_course import lqr

    params = CartPoleParams.blog()
    Q, R = np.diag([5.0, 1.0, 5.0, 1.0]), np.eye(1)
    A, B = linearize_upright(params)
    cont = case.frequency_scan(A, B, lqr.lqr_gain(A, B, Q, R)[0])
    assert cont.return_difference >= 1.0 - 1e-9 and cont.phase_margin >= 60.0
    Ts, Ta = lqr.upright_discrete_system(params)
    P = np.asarray(control.dlqr(Ts, Ta, Q, R)[1])
    bound = float(np.sqrt(R[0, 0] / (R[0, 0] + Ta.T @ P @ Ta)[0, 0]))
    disc = case.frequency_scan(Ts, Ta, lqr.dlqr_gain(Ts, Ta, Q, R)[0], dt=params.dt)
    assert bound <= disc.return_difference < 1.0
    assert disc.phase_margin >= np.degrees(2 * np.arcsin(bound / 2))
    z = np.exp(1j * disc.crossover * params.dt)
    L = -(lqr.dlqr_gain(Ts, Ta, Q, R)[0] @ np.linalg.solve(z * np.eye(4) - Ts, Ta))[0]
    assert abs(L) == pytest.approx(1.0, abs=1e-9)


def test_frequency_scan_checks_shapes():
    with pytest.raises(ValueError, match="B must have shape"):
        case.frequency_scan(np.zeros((2, 2)), np.zeros((2, 2)), [1.0, 1.0])
    with pytest.raises(ValueError, match="K must have shape"):
        case.frequency_scan(np.zeros((2, 2)), np.zeros((2, 1)), [1.0])


def test_agrees_to_decimals_and_within_float32_step():
    A, B = linearize_upright(CartPoleParams())
    # report 003's A_0 agrees to its three decimals; its B_0 is a float32 step from ours, not eight decimals
    assert case.agrees_to_decimals(A[1, 2], case.REPORT003["A0"][1, 2], 3)
    assert not case.agrees_to_decimals(B[1, 0], case.REPORT003["B0"][1, 0], 8)
    assert all(case.within_float32_step(B[i, 0], case.REPORT003["B0"][i, 0]) for i in (1, 3))
    assert not case.within_float32_step(A[1, 2], case.REPORT003["A0"][1, 2])
    with pytest.raises(ValueError, match="decimals"):
        case.agrees_to_decimals(1.0, 1.0, -1)


def test_within_spread_uses_the_percentile_range():
    samples = np.arange(101.0)                 # percentiles are the values themselves
    assert case.within_spread(5.0, samples) and case.within_spread(95.0, samples)
    assert not case.within_spread(4.9, samples) and not case.within_spread(95.1, samples)
    assert case.within_spread(1.0, samples, low=1.0, high=99.0)
    with pytest.raises(ValueError, match="low"):
        case.within_spread(1.0, samples, low=50.0, high=50.0)
