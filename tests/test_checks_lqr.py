"""The checkers of chapter 4 pass a correct answer, fail a wrong one helpfully, and spot a stub."""

import numpy as np
import pytest
from checker_contract import checker_contract, one_message_for_every_wrong_answer, stub  # noqa: F401

from cartpole_course import checks
from cartpole_course.checks import CheckFailed, NotAttempted
from cartpole_course.checks import lqr as lqr_checks


# ------------------------------------------------------------ correct answers
def scalar_riccati_ok(a, b, r_s, r_a):
    q, r = -r_s, -r_a
    c = r * (1 - a * a) - q * b * b
    p = (-c + np.sqrt(c * c + 4 * b * b * q * r)) / (2 * b * b)
    return -p, -a * b * p / (r + b * b * p)


def riccati_step_ok(V, Ts, Ta, Rs, Ra):
    K = -np.linalg.solve(Ta.T @ V @ Ta + Ra, Ta.T @ V @ Ts)
    return K, Rs + Ts.T @ V @ Ts + Ts.T @ V @ Ta @ K


def finite_horizon_ok(Ts, Ta, Rs, Ra, horizon):
    V = np.zeros_like(Rs)
    for _ in range(horizon):
        K, V = riccati_step_ok(V, Ts, Ta, Rs, Ra)
    return K


def tuned_weights_ok():
    return np.diag([30.0, 1.0, 1.0, 1.0]), 1.0


# --------------------------------------------------------------- wrong answers
def scalar_riccati_cost_form(a, b, r_s, r_a):
    v, k = scalar_riccati_ok(a, b, r_s, r_a)
    return -v, k


def scalar_riccati_wrong_gain(a, b, r_s, r_a):
    v, k = scalar_riccati_ok(a, b, r_s, r_a)
    return v, -k


def riccati_step_no_feedback(V, Ts, Ta, Rs, Ra):
    K, _ = riccati_step_ok(V, Ts, Ta, Rs, Ra)
    return K, Rs + Ts.T @ V @ Ts


def riccati_step_cost_sign(V, Ts, Ta, Rs, Ra):
    K, V_new = riccati_step_ok(V, Ts, Ta, Rs, Ra)
    return -K, V_new


def finite_horizon_off_by_one(Ts, Ta, Rs, Ra, horizon):
    return finite_horizon_ok(Ts, Ta, Rs, Ra, horizon + 1)


def finite_horizon_drifting(Ts, Ta, Rs, Ra, horizon):
    """Mixes V and V.T and never symmetrises: rounding errors grow over long horizons."""
    V = np.zeros_like(Rs)
    K = None
    for _ in range(horizon):
        VTa = V @ Ta
        K = -np.linalg.solve(Ta.T @ VTa + Ra, VTa.T @ Ts)
        V = Rs + Ts.T @ V @ Ts + Ts.T @ VTa @ K
    return K


def tuned_weights_default():
    return np.eye(4), 1.0


def tuned_weights_aggressive():
    return np.diag([100.0, 0.1, 1.0, 0.1]), 0.1


def uncontrollable_ok(Ts, Ta):
    n = Ts.shape[0]
    scale = np.linalg.norm(np.hstack([Ts, Ta]), 2)
    return np.array([lam for lam in np.linalg.eigvals(Ts)
                     if np.linalg.svd(np.hstack([lam * np.eye(n) - Ts, Ta]), compute_uv=False)[-1] < 1e-9 * scale])


def uncontrollable_exact_zero(Ts, Ta):  # asks for an exact zero: rounding hides every mode
    n = Ts.shape[0]
    return np.array([lam for lam in np.linalg.eigvals(Ts)
                     if np.linalg.svd(np.hstack([lam * np.eye(n) - Ts, Ta]), compute_uv=False)[-1] == 0.0])


def uncontrollable_all(Ts, Ta):  # every eigenvalue
    return np.linalg.eigvals(Ts)


def _blog_margin():
    from cartpole_course import CartPoleParams, lqr, margins
    params = CartPoleParams.blog()
    Ts, Ta = lqr.upright_discrete_system(params)
    K = lqr.dlqr_gain(Ts, Ta, np.diag([5.0, 1.0, 5.0, 1.0]), np.eye(1))
    return margins.gain_interval(Ts, Ta, K, dt=params.dt)


#: Exercise 4.6's answer, argued by hand (the test checks it against the checker's gains)
WEIGHT_SCALING_ANSWER = (True, False, True, False, False, False, True)


CASES = [
    ("scalar_riccati", "4.1", scalar_riccati_ok,
     [(scalar_riccati_cost_form, "wrong sign"), (scalar_riccati_wrong_gain, "opposite sign")]),
    ("riccati_step", "4.2", riccati_step_ok,
     [(riccati_step_no_feedback, "V_new"), (riccati_step_cost_sign, "reward form a = K s")]),
    ("finite_horizon", "4.3", finite_horizon_ok,
     [(finite_horizon_off_by_one, "off-by-one"), (finite_horizon_drifting, "horizon 1000")]),
    ("tuned_weights", "4.4", tuned_weights_ok,
     [(tuned_weights_default, "too slow"), (tuned_weights_aggressive, "too much force")]),
    ("uncontrollable_eigenvalues", "4.5", uncontrollable_ok,
     [(uncontrollable_exact_zero, "relative tolerance"), (uncontrollable_all, "loses rank")]),
    ("uncontrollable_angle", "4.B", lambda: 90.0, [(lambda: 0.0, "cos θ"), (lambda: 45.0, "full")]),
    ("discrete_gain_margin", "4.C", lambda: _blog_margin()[1],
     [(lambda: _blog_margin()[0], "lower edge"), (lambda: 100.0, "spectral radius")]),
    ("predict_weight_scaling", "4.6", lambda: list(WEIGHT_SCALING_ANSWER),
     [(lambda: [True] * 7, "same positive number"), (lambda: [not v for v in WEIGHT_SCALING_ANSWER], "induction")]),
]


globals().update(checker_contract(lqr_checks, CASES))


def test_wrong_return_types_fail_readably():
    with pytest.raises(CheckFailed, match="should return a pair"):
        checks.scalar_riccati(lambda a, b, r_s, r_a: 1.0)
    with pytest.raises(CheckFailed, match="shape"):
        checks.riccati_step(lambda V, Ts, Ta, Rs, Ra: (np.zeros(3), V))
    with pytest.raises(CheckFailed, match="cannot be used"):
        checks.tuned_weights(lambda: (np.eye(3), 1.0))
    with pytest.raises(CheckFailed, match="cannot be used"):
        checks.tuned_weights(lambda: (-np.eye(4), 1.0))


def test_tuning_spec_is_achievable_and_default_fails():
    spec = lqr_checks.TUNING_SPEC
    settle, peak, left = lqr_checks.evaluate_weights(*tuned_weights_ok())
    assert not left and 0 < settle <= spec["max_settling_step"] and peak <= spec["max_force"]
    settle, peak, left = lqr_checks.evaluate_weights(*tuned_weights_default())
    assert settle > spec["max_settling_step"]


def test_bryson_first_guess_in_the_chapter_is_what_the_checker_measures():
    from cartpole_course import lqr_design

    Q, R = lqr_design.bryson_weights([0.5, 1.0, 0.1, 1.0], 8.0)
    settle, peak, left = lqr_checks.evaluate_weights(Q, R)
    assert not left and settle > 0 and peak > 0


def test_weight_scaling_truth_is_the_argument_and_far_from_rounding():
    """The checker's gains agree with the induction argument, and "the same" is far from "different"."""
    assert lqr_checks.weight_scaling_truth() == list(WEIGHT_SCALING_ANSWER)
    Rs, Ra, I = lqr_checks._BLOG_RS, -np.eye(1), np.eye(4)
    K = lqr_checks._scaling_gain(Rs, Ra, 0 * I)
    assert np.abs(lqr_checks._scaling_gain(10 * Rs, 10 * Ra, 0 * I) - K).max() < 1e-12 * np.abs(K).max()
    for Rs2, Ra2, V0, V0_ref in ((10 * Rs, Ra, 0 * I, 0 * I), (Rs - I, Ra - 1, 0 * I, 0 * I),
                                 (-np.diag([10.0, 1.0, 10.0, 1.0]), -2 * np.eye(1), 0 * I, 0 * I),
                                 (10 * Rs, 10 * Ra, -I, -I)):
        K_ref = lqr_checks._scaling_gain(Rs, Ra, V0_ref)
        assert np.abs(lqr_checks._scaling_gain(Rs2, Ra2, V0) - K_ref).max() > 1e-3 * np.abs(K_ref).max()


def test_weight_scaling_has_one_message_for_every_wrong_answer():
    truth = list(WEIGHT_SCALING_ANSWER)
    wrongs = []
    for flip in ([0], [5], [1, 4], [0, 2, 6], list(range(7))):
        answer = list(truth)
        for i in flip:
            answer[i] = not answer[i]
        wrongs.append(lambda a=answer: a)
    one_message_for_every_wrong_answer(checks.predict_weight_scaling, "4.6", wrongs,
                                       hidden=("True", "False", "10 Rs", "-10 I", "line"),
                                       hidden_patterns=(r"\d+ of \d+", r"item \d", r"change \d"))


def test_weight_scaling_wants_seven_booleans():
    with pytest.raises(CheckFailed, match="7 booleans"):
        checks.predict_weight_scaling(lambda: [1, 0, 1, 0, 0, 0, 1])
    with pytest.raises(CheckFailed, match="7 booleans"):
        checks.predict_weight_scaling(lambda: [True] * 6)
