"""The checkers of chapter 6 pass a correct answer, fail a wrong one helpfully, and spot a stub."""

import math
from pathlib import Path

import numpy as np
import pytest
from checker_contract import checker_contract, stub  # noqa: F401

from cartpole_course import CartPoleParams, linearize, lqr, wrap_angle
from cartpole_course import checks, search
from cartpole_course.checks import CheckFailed, NotAttempted
from cartpole_course.checks import swingup as swingup_checks


# ------------------------------------------------------------ correct answers
def search_reward_ok(states, x_max=4.8):
    x, theta = states[..., 0], states[..., 2]
    return np.where(np.abs(x) <= x_max, (x_max**2 - x**2) / 100 + 1 + np.cos(theta), 0.0)


def pole_energy_ok(states, params):
    m, ell, g = params.mass_pole, params.length, params.gravity
    return 0.5 * (4 / 3) * m * ell**2 * states[..., 3] ** 2 + m * g * ell * (np.cos(states[..., 2]) - 1)


def _augmented(params, s_ref, affine):
    f0, A, B = linearize(params, s_ref)
    dt = params.dt
    Ts = np.eye(5)
    Ts[:4, :4] += dt * A
    Ts[:4, 4] = dt * affine(f0, A, s_ref)
    Ta = np.zeros((5, 1))
    Ta[:4] = dt * np.reshape(B, (4, 1))
    return Ts, Ta


RS5 = np.diag([-5.0, -1.0, -5.0, -1.0, 0.0])


def affine_gain_ok(params, state_ref, horizon):
    Ts, Ta = _augmented(params, np.asarray(state_ref, float), lambda f0, A, s: f0 - A @ s)
    return lqr.finite_horizon_lqr(Ts, Ta, RS5, -1.0, horizon)  # shape (1, 5) is accepted


def tuned_energy_gains_ok():
    return {"k_energy": 0.3, "k_position": 2.0, "k_velocity": 3.0}


def _time_upright(times, thetas, wrap=True):
    th = wrap_angle(thetas) if wrap else thetas
    upright = np.abs(th) < 0.05
    if not upright[-1]:
        return math.inf
    outside = np.flatnonzero(~upright)
    return float(times[outside[-1] + 1]) if outside.size else float(times[0])


def swing_up_time_ok(extra_reference):
    params = CartPoleParams.blog()
    refs = np.vstack([search.reference_states(), extra_reference])
    run = search.swing_up(np.array([0.0, 0.0, np.pi, 0.0]), 25, params, search.reference_gains(params, refs), refs)
    return _time_upright(run.times, run.states[:, 2])


# --------------------------------------------------------------- wrong answers
def search_reward_no_bounds(states, x_max=4.8):
    x, theta = states[..., 0], states[..., 2]
    return (x_max**2 - x**2) / 100 + 1 + np.cos(theta)


def search_reward_strict_edge(states, x_max=4.8):
    return np.where(np.abs(states[..., 0]) < x_max, search_reward_no_bounds(states, x_max), 0.0)


def search_reward_no_hundred(states, x_max=4.8):
    x, theta = states[..., 0], states[..., 2]
    return np.where(np.abs(x) <= x_max, (x_max**2 - x**2) + 1 + np.cos(theta), 0.0)


def search_reward_flattened(states, x_max=4.8):
    return search_reward_ok(np.reshape(states, (-1, 4)), x_max)


def pole_energy_point_mass(states, params):
    m, ell, g = params.mass_pole, params.length, params.gravity
    return 0.5 * m * ell**2 * states[..., 3] ** 2 + m * g * ell * (np.cos(states[..., 2]) - 1)


def pole_energy_from_bottom(states, params):
    return pole_energy_ok(states, params) + 2 * params.mass_pole * params.gravity * params.length


def pole_energy_full_length(states, params):
    return pole_energy_ok(states, params.replace(length=2 * params.length))


def affine_gain_deviation(params, state_ref, horizon):
    Ts, Ta = _augmented(params, np.asarray(state_ref, float), lambda f0, A, s: f0)
    return lqr.finite_horizon_lqr(Ts, Ta, RS5, -1.0, horizon)[0]


def affine_gain_no_dt_on_affine(params, state_ref, horizon):
    Ts, Ta = _augmented(params, np.asarray(state_ref, float), lambda f0, A, s: (f0 - A @ s) / params.dt)
    return lqr.finite_horizon_lqr(Ts, Ta, RS5, -1.0, horizon)[0]


def affine_gain_zoh(params, state_ref, horizon):
    Ts, Ta = lqr.affine_discrete_system(params, state_ref, method="zoh")
    return lqr.finite_horizon_lqr(Ts, Ta, RS5, -1.0, horizon)[0]


def tuned_energy_gains_default():
    return {"k_energy": 0.5, "k_position": 2.0, "k_velocity": 3.0}


def tuned_energy_gains_aggressive():
    return {"k_energy": 3.0, "k_position": 2.0, "k_velocity": 3.0}


def swing_up_time_twelve(extra_reference):
    return swingup_checks.reference_swing_up_time(None)


def swing_up_time_unwrapped(extra_reference):
    return math.inf  # what an unwrapped |theta| < 0.05 test finds when the pole comes up at 2 pi


def swing_up_time_first_pass(extra_reference):
    return swingup_checks.reference_swing_up_time(extra_reference) - 3.0


def collocated_ok(states, u, params):
    th, thd = states[..., 2], states[..., 3]
    m, M, ell, g = params.mass_pole, params.total_mass, params.length, params.gravity
    return (M - 0.75 * m * np.cos(th) ** 2) * u - m * ell * thd**2 * np.sin(th) + 0.75 * m * g * np.sin(th) * np.cos(th)


def collocated_point_cart(states, u, params):
    return params.total_mass * u


def collocated_no_centrifugal(states, u, params):
    return collocated_ok(states, u, params) + params.polemass_length * states[..., 3] ** 2 * np.sin(states[..., 2])


CASES = [
    ("search_reward", "6.1", search_reward_ok,
     [(search_reward_no_bounds, "0 off the track"), (search_reward_strict_edge, "use <="),
      (search_reward_no_hundred, "divided by 100"), (search_reward_flattened, "shape")]),
    ("pole_energy", "6.2", pole_energy_ok,
     [(pole_energy_point_mass, "point mass"), (pole_energy_from_bottom, "relative to the upright"),
      (pole_energy_full_length, "pivot-to-centre")]),
    ("affine_gain", "6.3", affine_gain_ok,
     [(affine_gain_deviation, "deviation coordinates"), (affine_gain_no_dt_on_affine, "constant (5th)"),
      (affine_gain_zoh, "Riccati")]),
    ("tuned_energy_gains", "6.4", tuned_energy_gains_ok,
     [(tuned_energy_gains_default, "from the centre"), (tuned_energy_gains_aggressive, "too slow or unstable")]),
    ("swing_up_time", "6.5", swing_up_time_ok,
     [(swing_up_time_twelve, "12 references alone"), (swing_up_time_unwrapped, "wrap the angle"),
      (swing_up_time_first_pass, "expected: 13.18")]),
]


CASES.append(("collocated_force", "6.6", collocated_ok,
              [(collocated_point_cart, "pole pushes back"), (collocated_no_centrifugal, "centrifugal")]))


# Exercise 6.7: where the 13th reference's clipped force differs from controller 2's
def differing_ok(K, reference, force_limit):
    d = float(np.dot(K, reference))
    return min(-force_limit, d - force_limit), max(force_limit, d + force_limit)


def differing_unshifted(K, reference, force_limit):
    return -force_limit, force_limit


def differing_wrong_sign(K, reference, force_limit):
    return differing_ok(K, -np.asarray(reference), force_limit)


def differing_new_only(K, reference, force_limit):
    d = float(np.dot(K, reference))
    return d - force_limit, d + force_limit


def differing_reversed(K, reference, force_limit):
    return differing_ok(K, reference, force_limit)[::-1]


def differing_unlimited(K, reference, force_limit):
    return -np.inf, np.inf


CASES.append(("differing_forces", "6.7", differing_ok,
              [(differing_unshifted, "not saturated"), (differing_wrong_sign, "wrong sign"),
               (differing_new_only, "opposite sides"), (differing_reversed, "lo < hi"),
               (differing_unlimited, "finite")]))

globals().update(checker_contract(swingup_checks, CASES))


def test_wrong_return_types_fail_readably():
    with pytest.raises(CheckFailed, match="should be numbers"):
        checks.search_reward(lambda states, x_max: "high")
    with pytest.raises(CheckFailed, match="shape"):
        checks.affine_gain(lambda params, s, h: np.zeros(4))
    with pytest.raises(CheckFailed, match="exactly the keys"):
        checks.tuned_energy_gains(lambda: (0.3, 2.0, 3.0))
    with pytest.raises(CheckFailed, match="cannot be used"):
        checks.tuned_energy_gains(lambda: {"k_energy": -1.0, "k_position": 2.0, "k_velocity": 3.0})
    with pytest.raises(CheckFailed, match="one number"):
        checks.swing_up_time(lambda ref: [1.0, 2.0])


def test_energy_spec_is_achievable_and_default_fails():
    spec = swingup_checks.ENERGY_SPEC
    t_up, max_x, left = swingup_checks.evaluate_energy_gains(**tuned_energy_gains_ok())
    assert not left and t_up <= spec["max_hold_time"] and max_x <= spec["max_abs_x"]
    t_up, max_x, left = swingup_checks.evaluate_energy_gains(**tuned_energy_gains_default())
    assert t_up <= spec["max_hold_time"] and max_x > spec["max_abs_x"]  # in time, but the cart goes too far


def test_affine_gain_checker_reports_the_blog_gain(capsys):
    checks.affine_gain(affine_gain_ok)
    out = capsys.readouterr().out
    assert "2.0796" in out and "2.5885" in out


def test_the_twelve_reference_time_quoted_by_the_checker():
    params = CartPoleParams.blog()
    run = search.swing_up(np.array([0.0, 0.0, np.pi, 0.0]), 25, params, search.reference_gains(params))
    assert _time_upright(run.times, run.states[:, 2]) == pytest.approx(swingup_checks.reference_swing_up_time(None),
                                                                       abs=1e-9)


def test_the_exercise_quotes_the_times_computed_now():
    """Exercise 6.5's text quotes 16.72 s (12 references) and 13.18 s (the checker's 13): computed here."""
    text = (Path(__file__).resolve().parents[1] / "exercises" / "swingup.md").read_text(encoding="utf-8")
    twelve = swingup_checks.reference_swing_up_time(None)
    thirteen = swingup_checks.reference_swing_up_time(swingup_checks.SWING_UP_CASE["extra_reference"])
    assert f"{twelve:.2f} s" in text and f"from {thirteen:.2f} s instead of {twelve:.2f} s" in text
    assert thirteen != twelve


@pytest.mark.slow
def test_the_swing_up_case_is_well_conditioned():
    """Exercise 6.5's answer is the same on any CPU: every decision of its run wins by far more than rounding,
    and references moved by 1e-9 give the same run (a near-tie would flip on another machine)."""
    from cartpole_course.studies.swingup import decision_margin

    params = CartPoleParams.blog()
    extra = np.asarray(swingup_checks.SWING_UP_CASE["extra_reference"], dtype=float)
    refs = np.vstack([search.reference_states(), extra])
    gains = search.reference_gains(params, refs)
    run = search.swing_up(np.array([0.0, 0.0, np.pi, 0.0]), 25, params, gains, refs)
    margins = [decision_margin(search.forward_search(run.states[50 * k], params, gains, refs)) for k in range(25)]
    assert min(margins) > 1e-9, min(margins)
    assert 12 in run.macro_indices  # the new controller is chosen
    refs2 = np.vstack([search.reference_states(), extra + np.array([1e-9, 0.0, 1e-9, -1e-9])])
    run2 = search.swing_up(np.array([0.0, 0.0, np.pi, 0.0]), 25, params, search.reference_gains(params, refs2), refs2)
    assert np.array_equal(run2.macro_indices, run.macro_indices)
    assert _time_upright(run2.times, run2.states[:, 2]) == _time_upright(run.times, run.states[:, 2])
