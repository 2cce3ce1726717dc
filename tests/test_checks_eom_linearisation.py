"""The checkers of chapters 2 and 3 pass right answers and fail wrong ones helpfully.

For every checker: a correct function passes, a plausible wrong one raises
CheckFailed with a message saying what was expected and giving a hint, and the
student stub (raising NotImplementedError) raises NotAttempted naming the
exercise.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

from checker_contract import answers_blocked

from cartpole_course import CartPoleParams, checks, derivatives
from cartpole_course import symbolic as sym
from cartpole_course.checks import CheckFailed, NotAttempted
from cartpole_course.checks import eom as eom_checks
from cartpole_course.checks import linearisation as lin_checks


# --------------------------------------------------------------- right answers
def euler_step(state, state_dot, dt):
    return np.asarray(state, dtype=float) + dt * np.asarray(state_dot, dtype=float)


def pole_kinetic_energy(x_dot, theta, theta_dot, m_p, ell):
    v_x = x_dot + ell * sp.cos(theta) * theta_dot
    v_y = -ell * sp.sin(theta) * theta_dot
    return m_p * (v_x**2 + v_y**2) / 2 + m_p * (2 * ell) ** 2 / 12 * theta_dot**2 / 2


def cartpole_derivatives(state, force, params):
    s = np.asarray(state, dtype=float)
    th, thd = s[..., 2], s[..., 3]
    M = params.total_mass
    zeta = (force + params.polemass_length * thd**2 * np.sin(th)) / M
    thdd = (params.gravity * np.sin(th) - np.cos(th) * zeta) / (
        params.length * (4 / 3 - params.mass_pole * np.cos(th) ** 2 / M))
    xdd = zeta - params.polemass_length * thdd * np.cos(th) / M
    return np.stack([s[..., 1], xdd, thd, thdd], axis=-1)


def accelerations_from_lagrangian(L, x, theta, F, t, sign=1):
    eqs = [sp.diff(L.diff(q.diff(t)), t) - L.diff(q) - Q for q, Q in ((x, sign * F), (theta, 0))]
    sol = sp.solve(eqs, [x.diff(t, 2), theta.diff(t, 2)], dict=True)[0]
    return sol[x.diff(t, 2)], sol[theta.diff(t, 2)]


def dthetaddot_dtheta(params):
    return params.gravity / (params.length * (4 / 3 - params.mass_pole / params.total_mass))


def numerical_jacobians(fun, state_ref, force_ref, eps=1e-6):
    s = np.asarray(state_ref, dtype=float)
    A = np.column_stack([(np.asarray(fun(s + eps * e, force_ref)) - np.asarray(fun(s - eps * e, force_ref)))
                         / (2 * eps) for e in np.eye(4)])
    B = ((np.asarray(fun(s, force_ref + eps)) - np.asarray(fun(s, force_ref - eps))) / (2 * eps))[:, None]
    return A, B


def augmented_euler_system(f0, A, B, state_ref, dt):
    Ts = np.eye(5)
    Ts[:4, :4] += dt * A
    Ts[:4, 4] = dt * (f0 - A @ state_ref)
    Ta = np.zeros((5, 1))
    Ta[:4] = dt * B
    return Ts, Ta


def zoh_discretize(A, B, dt):
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A, B
    E = scipy.linalg.expm(block * dt)
    return E[:n, :n], E[:n, n:]


# --------------------------------------------------------------- wrong answers
def wrong_euler_step(state, state_dot, dt):  # forgets the current state
    return dt * np.asarray(state_dot, dtype=float)


def wrong_fixed_dt_euler_step(state, state_dot, dt):  # ignores dt
    return np.asarray(state) + 0.02 * np.asarray(state_dot)


def wrong_pole_kinetic_energy(x_dot, theta, theta_dot, m_p, ell):  # no rotation about the centre of mass
    return m_p * ((x_dot + ell * sp.cos(theta) * theta_dot) ** 2 + (ell * sp.sin(theta) * theta_dot) ** 2) / 2


def wrong_cartpole_derivatives(state, force, params):  # point-mass pole: 1 instead of 4/3
    s = np.asarray(state, dtype=float)
    th, thd = s[..., 2], s[..., 3]
    M = params.total_mass
    zeta = (force + params.polemass_length * thd**2 * np.sin(th)) / M
    thdd = (params.gravity * np.sin(th) - np.cos(th) * zeta) / (
        params.length * (1.0 - params.mass_pole * np.cos(th) ** 2 / M))
    xdd = zeta - params.polemass_length * thdd * np.cos(th) / M
    return np.stack([s[..., 1], xdd, thd, thdd], axis=-1)


def single_state_only_derivatives(state, force, params):  # indexes state[2]: breaks on batches
    s = np.asarray(state, dtype=float)
    return cartpole_derivatives(s, force, params) if s.ndim == 1 else cartpole_derivatives(s[0], 0.0, params)


def wrong_accelerations(L, x, theta, F, t):  # force on the wrong side
    return accelerations_from_lagrangian(L, x, theta, F, t, sign=-1)


def wrong_dthetaddot_dtheta(params):  # the simple pendulum's g / ℓ
    return params.gravity / params.length


def constant_dthetaddot_dtheta(params):  # Gymnasium's number, hard-coded
    return 15.775609756097564


def transposed_jacobians(fun, state_ref, force_ref, eps=1e-6):
    A, B = numerical_jacobians(fun, state_ref, force_ref, eps)
    return A.T, B


def wrong_augmented_euler_system(f0, A, B, state_ref, dt):  # forgets -A s_ref
    Ts, Ta = augmented_euler_system(f0, A, B, state_ref, dt)
    Ts[:4, 4] = dt * f0
    return Ts, Ta


def euler_instead_of_zoh(A, B, dt):
    return np.eye(A.shape[0]) + dt * A, dt * B


# ------------------------------------------------ 2.5, 3.5 and the in-text answers (2.A ... 3.B)
def identify_integrators(simulators):
    """Energy over 60 s: RK4 has the smallest error; Euler's grows, semi-implicit's does not."""
    energy = sym.as_numpy_function(sym.kinetic_energy() + sym.potential_energy())
    params = CartPoleParams()
    growth, scale = {}, {}
    for label, sim in simulators.items():
        s = np.array([0.0, 0.0, np.radians(1.0), 0.0])
        e = [energy(s, 0.0, params)]
        for _ in range(3000):
            s = sim(s, 0.0)
            e.append(energy(s, 0.0, params))
        err = np.abs(np.array(e) - e[0])
        scale[label], growth[label] = err.max(), err[1500:].max() / err[:1500].max()
    best = min(scale, key=scale.get)
    rest = [k for k in simulators if k != best]
    euler = max(rest, key=growth.get)
    return {best: "rk4", euler: "euler", next(k for k in rest if k != euler): "semi-implicit"}


def identify_always_abc(simulators):  # hard-coded, ignores the simulators
    return {"A": "euler", "B": "semi-implicit", "C": "rk4"}


def identify_two_euler(simulators):
    return {"A": "euler", "B": "euler", "C": "rk4"}


def wrong_jacobian_entry(A, B, state_ref, params):
    A_meas, B_meas = numerical_jacobians(lambda s, f: derivatives(s, f, params), state_ref, 0.0)
    errors = {("A", i, j): abs(A[i, j] - A_meas[i, j]) for i in range(4) for j in range(4)}
    errors.update({("B", i, 0): abs(B[i, 0] - B_meas[i, 0]) for i in range(4)})
    return max(errors, key=errors.get)


def wrong_entry_one_based(A, B, state_ref, params):
    m, i, j = wrong_jacobian_entry(A, B, state_ref, params)
    return m, i + 1, j + 1


def wrong_entry_always_a43(A, B, state_ref, params):
    return "A", 3, 2


def point_mass_accelerations(state, force, params):
    s = np.asarray(state, dtype=float)
    th, thd = s[..., 2], s[..., 3]
    M = params.total_mass
    zeta = (force + params.polemass_length * thd**2 * np.sin(th)) / M
    thdd = (params.gravity * np.sin(th) - np.cos(th) * zeta) / (params.length * (1 - params.mass_pole * np.cos(th) ** 2 / M))
    return zeta - params.polemass_length * thdd * np.cos(th) / M, thdd


def point_mass_as_rod(state, force, params):  # the package's uniform rod: the 4/3 kept
    d = derivatives(state, force, params)
    return d[..., 1], d[..., 3]


def point_mass_fixed_pivot(state, force, params):  # a pendulum on a fixed hinge: no recoil of the cart
    return point_mass_accelerations(state, force, params)[0], params.gravity * np.sin(state[..., 2]) / params.length


def point_mass_rod_x(state, force, params):  # right θ̈, the rod's ẍ
    return point_mass_as_rod(state, force, params)[0], point_mass_accelerations(state, force, params)[1]


def relative_error_coefficient(params):
    mu = params.mass_pole / params.total_mass
    return 1 / 6 + mu / (4 / 3 - mu)


def coefficient_sin_only(params):
    return 1 / 6


def coefficient_wrong_sign(params):
    mu = params.mass_pole / params.total_mass
    return 1 / 6 - mu / (4 / 3 - mu)


def coefficient_cos_not_squared(params):
    mu = params.mass_pole / params.total_mass
    return 1 / 6 + mu / (4 / 3 - mu) / 2


CASES_INTEXT = [
    (checks.point_mass_factor, "2.A", lambda: 1, [lambda: 4 / 3], ["rod"]),
    (checks.fall_time_prediction, "2.B", lambda: (dthetaddot_dtheta(CartPoleParams()) ** 0.5,
                                                  np.arccosh(12) / dthetaddot_dtheta(CartPoleParams()) ** 0.5),
     [lambda: (dthetaddot_dtheta(CartPoleParams()) ** 0.5, np.log(12) / dthetaddot_dtheta(CartPoleParams()) ** 0.5),
      lambda: (19.6 ** 0.5, 1.0)], ["cosh"]),
    (checks.integrator_ranking, "2.C", lambda: ["rk4", "semi-implicit", "euler"],
     [lambda: ["semi-implicit", "rk4", "euler"], lambda: ["rk4", "euler"]], ["300 s"]),
    (checks.wrapped_difference, "3.A", lambda: (-359.0, 1.0), [lambda: (-359.0, -1.0), lambda: (1.0, 1.0)],
     ["short way"]),
    (checks.taylor_coefficient, "3.B", lambda: 1 / 6 + (0.1 / 1.1) / (4 / 3 - 0.1 / 1.1), [lambda: 1 / 6],
     ["cos²θ"]),
]


def _stub(message):
    def stub(*args, **kwargs):
        raise NotImplementedError(message)
    return stub


# (checker, exercise number, right answer, wrong answers, words the failure message must contain)
CASES = [
    (checks.euler_step, "2.1", euler_step, [wrong_euler_step, wrong_fixed_dt_euler_step], ["dt"]),
    (checks.pole_kinetic_energy, "2.2", pole_kinetic_energy, [wrong_pole_kinetic_energy], ["rotation"]),
    (checks.cartpole_derivatives, "2.3", cartpole_derivatives,
     [wrong_cartpole_derivatives, single_state_only_derivatives], ["ζ"]),
    (checks.accelerations_from_lagrangian, "2.4", accelerations_from_lagrangian, [wrong_accelerations],
     ["Euler-Lagrange"]),
    (checks.dthetaddot_dtheta, "3.1", dthetaddot_dtheta,
     [wrong_dthetaddot_dtheta, constant_dthetaddot_dtheta], ["sin θ ≈ θ"]),
    (checks.numerical_jacobians, "3.2", numerical_jacobians, [transposed_jacobians], ["column"]),
    (checks.augmented_euler_system, "3.3", augmented_euler_system, [wrong_augmented_euler_system], ["s_ref"]),
    (checks.zoh_discretize, "3.4", zoh_discretize, [euler_instead_of_zoh], ["expm"]),
    (checks.identify_integrators, "2.5", identify_integrators, [identify_always_abc, identify_two_euler],
     ["energy"]),
    (checks.wrong_jacobian_entry, "3.5", wrong_jacobian_entry, [wrong_entry_one_based, wrong_entry_always_a43],
     ["entry"]),
    (checks.point_mass_accelerations, "2.6", point_mass_accelerations,
     [point_mass_as_rod, point_mass_fixed_pivot, point_mass_rod_x], ["Euler-Lagrange"]),
    (checks.relative_error_coefficient, "3.6", relative_error_coefficient,
     [coefficient_sin_only, coefficient_wrong_sign, coefficient_cos_not_squared], ["A_43 θ"]),
] + CASES_INTEXT
IDS = [case[1] for case in CASES]


def test_all_checkers_are_exported():
    names = set(eom_checks.__all__) | set(lin_checks.__all__)
    assert names == {c[0].__name__ for c in CASES}
    for name in names:
        assert callable(getattr(checks, name))


@pytest.mark.parametrize("checker, exercise, right, wrongs, words", CASES, ids=IDS)
def test_right_answer_passes(checker, exercise, right, wrongs, words, capsys):
    with answers_blocked():  # as when grading
        assert checker(right) is None  # the message is printed once, not also returned
    assert capsys.readouterr().out.startswith(f"✓ Exercise {exercise} passed.")


@pytest.mark.parametrize("checker, exercise, right, wrongs, words", CASES, ids=IDS)
def test_wrong_answer_fails_with_a_useful_message(checker, exercise, right, wrongs, words):
    for wrong in wrongs:
        with pytest.raises(CheckFailed) as info:
            checker(wrong)
        assert not isinstance(info.value, NotAttempted)
        text = str(info.value)
        assert f"Exercise {exercise}" in text
        assert "Hint" in text
        for word in words:
            assert word in text, f"{wrong.__name__}: {word!r} not in {text!r}"


@pytest.mark.parametrize("checker, exercise, right, wrongs, words", CASES, ids=IDS)
def test_stub_is_not_attempted(checker, exercise, right, wrongs, words):
    with pytest.raises(NotAttempted, match=f"Exercise {exercise}"):
        checker(_stub(f"Exercise {exercise}: write it"))


def test_numeric_wrong_answers_show_expected_and_got():
    with pytest.raises(CheckFailed, match=r"expected: .*\n\s+got: .*19\.6"):
        checks.dthetaddot_dtheta(wrong_dthetaddot_dtheta)


def test_crash_is_reported_as_a_failure():
    def crashes(state, state_dot, dt):
        return state["x"]

    with pytest.raises(CheckFailed, match="Exercise 2.1: your function raised"):
        checks.euler_step(crashes)


def test_non_function_is_rejected():
    with pytest.raises(CheckFailed, match="expected a function"):
        checks.zoh_discretize(np.eye(2))


def test_pole_energy_of_wrong_type():
    with pytest.raises(CheckFailed, match="sympy expression"):
        checks.pole_kinetic_energy(lambda *args: object())


def test_lagrangian_answer_must_be_a_pair_without_second_derivatives():
    with pytest.raises(CheckFailed, match="pair"):
        checks.accelerations_from_lagrangian(lambda L, x, theta, F, t: L)

    def leaves_second_derivative(L, x, theta, F, t):
        return x.diff(t, 2), theta.diff(t, 2)

    with pytest.raises(CheckFailed, match="second derivative"):
        checks.accelerations_from_lagrangian(leaves_second_derivative)


def test_right_derivatives_are_the_package_ones():
    # the reference answer used above is itself right (guards the test data)
    rng = np.random.default_rng(0)
    s = rng.normal(size=(10, 4))
    from cartpole_course import CartPoleParams

    p = CartPoleParams.blog()
    np.testing.assert_allclose(cartpole_derivatives(s, 1.0, p), derivatives(s, 1.0, p), rtol=1e-12)


def test_in_text_answers_accept_values_and_report_none_as_not_attempted(capsys):
    checks.point_mass_factor(1.0)
    assert capsys.readouterr().out.startswith("✓ Exercise 2.A passed.")
    with pytest.raises(NotAttempted, match="Exercise 2.A is not done yet"):
        checks.point_mass_factor(None)
    with pytest.raises(CheckFailed, match="should be 2 finite numbers"):
        checks.fall_time_prediction(3.0)


def test_corrupted_linearisations_have_one_wrong_entry():
    from cartpole_course import linearize
    from cartpole_course.checks.linearisation import corrupted_linearisation

    for seed in range(350, 356):
        ref, A, B, (m, i, j) = corrupted_linearisation(seed)
        _, A0, B0 = linearize(CartPoleParams.blog(), ref)
        diff = np.argwhere(np.abs(np.hstack([A - A0, B - B0])) > 1e-12)
        assert diff.tolist() == [[i, j if m == "A" else 4]]


def test_one_based_indices_are_named():
    with pytest.raises(CheckFailed, match="0-based"):
        checks.wrong_jacobian_entry(wrong_entry_one_based)


@pytest.mark.parametrize("wrong, fragment", [(point_mass_as_rod, "uniform rod's"),
                                             (point_mass_fixed_pivot, "fixed hinge"),
                                             (point_mass_rod_x, "this ẍ is the rod's")])
def test_point_mass_mistakes_get_their_hint(wrong, fragment):
    with pytest.raises(CheckFailed, match="Exercise 2.6") as info:
        checks.point_mass_accelerations(wrong)
    assert fragment in str(info.value)


def test_point_mass_truth_is_the_rod_with_one_instead_of_four_thirds():
    rng = np.random.default_rng(5)
    states = rng.uniform(-3, 3, size=(50, 4))
    for params in (CartPoleParams(), CartPoleParams(mass_pole=0.8, length=0.3)):
        got = eom_checks.point_mass_truth(states, 1.5, params)
        want = point_mass_accelerations(states, 1.5, params)
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("wrong, fragment", [(coefficient_sin_only, "sin θ alone"),
                                             (coefficient_wrong_sign, "mind the sign"),
                                             (coefficient_cos_not_squared, "not 1 − θ²/2")])
def test_taylor_coefficient_mistakes_get_their_hint(wrong, fragment):
    with pytest.raises(CheckFailed, match="Exercise 3.6") as info:
        checks.relative_error_coefficient(wrong)
    assert fragment in str(info.value)


def test_taylor_coefficient_truth_matches_the_curve_near_upright():
    # c θ² against the measured relative error of the linear model at a small angle (a statement of the exercise)
    from cartpole_course import linearize

    for params in (CartPoleParams(), CartPoleParams.blog(), CartPoleParams(mass_pole=1.2, mass_cart=0.4)):
        theta = 0.01
        state = np.array([0.0, 0.0, theta, 0.0])
        nonlinear = derivatives(state, 0.0, params)[3]
        linear = linearize(params, np.zeros(4))[1][3, 2] * theta
        measured = abs(linear - nonlinear) / abs(nonlinear) / theta**2
        np.testing.assert_allclose(measured, lin_checks.taylor_error_coefficient(params), rtol=1e-3)
