"""Checkers for the exercises of chapter 3, "Linearisation".

Each checker calls the student's function through
:func:`~cartpole_course.checks._core.call_student`, compares the answer with the
package's reference (:func:`cartpole_course.linearize` and the discretisations
of :mod:`cartpole_course.lqr`), and either prints ``✓ Exercise 3.N passed.`` or
raises :class:`CheckFailed` with what was expected, what came back and a hint.
"""

from __future__ import annotations

import functools

import numpy as np
import sympy as sp

from ...system.linearization import linearize
from ...control.lqr import augment_affine, discretize_euler, discretize_zoh
from ...params import CartPoleParams
from ...system import symbolic as sym
from ...system.physics import derivatives
from ._answers import answer_number, answer_numbers, expect_close
from ._core import CheckFailed, call_student, compare_arrays, passed
from ._block import answers

__all__ = [
    "dthetaddot_dtheta",
    "numerical_jacobians",
    "augmented_euler_system",
    "zoh_discretize",
    "wrong_jacobian_entry",
    "wrapped_difference",
    "taylor_coefficient",
    "relative_error_coefficient",
]

#: The blog's example reference state (seed 000, "Cart Pole with Actuator Limits").
_BLOG_REF = np.array([1.0, 0.3, 0.5, 0.7])


def _param_sets():
    rng = np.random.default_rng(31)
    draws = rng.uniform([2.0, 0.3, 0.05, 0.2], [12.0, 3.0, 1.5, 2.0], size=(3, 4))
    named = [(CartPoleParams(), "Gymnasium's parameters"), (CartPoleParams.blog(), "the blog's parameters")]
    for g, mc, mp, ell in draws:
        named.append((CartPoleParams(gravity=g, mass_cart=mc, mass_pole=mp, length=ell),
                      f"g = {g:.2f}, m_c = {mc:.2f}, m_p = {mp:.2f}, ℓ = {ell:.2f}"))
    return named


def _pair(value, exercise, what):
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise CheckFailed(f"Exercise {exercise}: expected a pair {what}, got {type(value).__name__}. "
                          f"Hint: return both, e.g. `return Ts, Ta`.")
    return value


# --------------------------------------------------------------------- 3.1
@answers(
    "cartpole_course.linearization.linearize",
    "cartpole_course.linearization.linearize_upright",
    "cartpole_course.lqr.upright_discrete_system",
    "cartpole_course.symbolic.jacobians",
    "cartpole_course.symbolic.upright_jacobians",
    "cartpole_course.symbolic.blog_upright_jacobians",
)
def dthetaddot_dtheta(fn) -> str:
    """Check ``fn(params) -> float``: ∂θ̈/∂θ at the upright equilibrium."""
    ex = "3.1"
    hint = ("in θ̈ = (g sin θ − ζ cos θ)/(ℓ(4/3 − m_p cos²θ/(m_c + m_p))) set F = 0 and θ̇ = 0 (so ζ = 0), "
            "then use sin θ ≈ θ and cos θ ≈ 1: θ̈ becomes a constant times θ. For comparison, a rod on a "
            "fixed pivot would give (3/4) g/ℓ; the cart's recoil makes the answer a little larger.")
    for params, name in _param_sets():
        got = call_student(fn, params, exercise=ex)
        expected = linearize(params, np.zeros(4))[1][3, 2]
        if np.ndim(got) != 0:
            raise CheckFailed(f"Exercise {ex}: expected one number, got an array of shape {np.shape(got)}. "
                              f"Hint: return a float.")
        compare_arrays(got, expected, exercise=ex, what=f"∂θ̈/∂θ at upright with {name}",
                       hint=hint, rtol=1e-9)
    return passed(ex, "Your formula matches the Jacobian of cartpole_course.linearize for 5 sets of parameters.")


# --------------------------------------------------------------------- 3.2
@answers()  # the first case is no cart-pole: only finite differences answer it
def numerical_jacobians(fn) -> str:
    """Check ``fn(fun, state_ref, force_ref, eps) -> (A (4, 4), B (4, 1))`` (finite differences)."""
    ex = "3.2"
    hint = ("column j of A is (fun(s_ref + ε e_j, a_ref) − fun(s_ref − ε e_j, a_ref)) / (2ε), "
            "where e_j is the j-th unit vector; B is the same with the force nudged. "
            "A[i, j] = ∂f_i/∂s_j: row = output, column = input.")
    # a function with a known, non-symmetric Jacobian, so a transposed answer fails
    M = np.array([[0.0, 1.0, 0.0, 0.0], [2.0, -1.0, 0.5, 0.0],
                  [0.0, 0.0, 0.0, 1.0], [-3.0, 0.0, 4.0, 0.2]])
    b = np.array([0.0, 1.5, 0.0, -2.5])

    def smooth(s, a):
        s = np.asarray(s, dtype=float)
        return M @ s + b * a + np.array([0.0, 0.0, 0.0, np.sin(s[2]) * a])

    s0 = np.array([0.2, -0.1, 0.3, 0.4])
    A_exp = M.copy()
    A_exp[3, 2] += np.cos(s0[2]) * 1.5
    B_exp = (b + np.array([0.0, 0.0, 0.0, np.sin(s0[2])]))[:, None]
    cases = [(smooth, s0, 1.5, A_exp, B_exp, "a test function with a known Jacobian")]
    for params, ref, name in ((CartPoleParams.blog(), _BLOG_REF, "the blog's example, s_ref = [1.0, 0.3, 0.5, 0.7]"),
                              (CartPoleParams(), np.zeros(4), "Gymnasium's cart-pole at upright"),
                              (CartPoleParams(), np.array([0.0, 0.5, np.pi / 2, -1.0]), "a pole lying horizontal")):
        _, A, B = linearize(params, ref)
        cases.append((lambda s, a, p=params: derivatives(s, a, p), ref, 0.0, A, B, name))
    for fun, ref, a_ref, A_exp, B_exp, name in cases:
        got = _pair(call_student(fn, fun, ref.copy(), a_ref, 1e-6, exercise=ex), ex, "(A, B)")
        compare_arrays(got[0], A_exp, exercise=ex, what=f"A for {name}", hint=hint, rtol=1e-5, atol=1e-6)
        compare_arrays(got[1], B_exp, exercise=ex, what=f"B for {name} (a column, shape (4, 1))",
                       hint=hint, rtol=1e-5, atol=1e-6)
    return passed(ex, "Your finite differences match the exact Jacobians to 1e-5 at 4 reference points.")


# --------------------------------------------------------------------- 3.3
@answers(
    "cartpole_course.lqr.augment_affine",
    "cartpole_course.lqr.discretize_euler",
    "cartpole_course.lqr.affine_discrete_system",
)
def augmented_euler_system(fn) -> str:
    """Check ``fn(f0, A, B, state_ref, dt) -> (Ts (5, 5), Ta (5, 1))``, the blog's 5-state system."""
    ex = "3.3"
    hint = ("s' ≈ (I + Δt A) s + Δt (f0 − A s_ref) + Δt B a, so Ts = [[I + Δt A, Δt (f0 − A s_ref)], "
            "[0 0 0 0, 1]] and Ta = [[Δt B], [0]]. The bottom-right 1 keeps the 5th state equal to 1.")
    cases = [(CartPoleParams.blog(), _BLOG_REF, 0.02, "the blog's example"),
             (CartPoleParams(), np.array([-1.0, 0.0, np.pi / 2, 0.0]), 0.02, "Gymnasium's pole at 90°"),
             (CartPoleParams(), np.array([0.3, -0.2, 0.1, 0.5]), 0.05, "another reference, Δt = 0.05")]
    for params, ref, dt, name in cases:
        f0, A, B = linearize(params, ref)
        expected = discretize_euler(*augment_affine(f0, A, B, ref), dt)
        got = _pair(call_student(fn, f0.copy(), A.copy(), B.copy(), ref.copy(), dt, exercise=ex),
                    ex, "(Ts, Ta)")
        compare_arrays(got[0], expected[0], exercise=ex, what=f"Ts for {name}", hint=hint, rtol=1e-9, atol=1e-12)
        compare_arrays(got[1], expected[1], exercise=ex, what=f"Ta for {name}", hint=hint, rtol=1e-9, atol=1e-12)
    return passed(ex, "Your 5-state system matches discretize_euler(*augment_affine(...)) at 3 references.")


# --------------------------------------------------------------------- 3.4
@answers("cartpole_course.lqr.discretize_zoh",
         # scipy.linalg.expm stays allowed: the exercise is the block matrix that gives Ts and Ta from one exponential
         libraries=dict.fromkeys(
             ("scipy.signal.cont2discrete", "control.c2d", "control.sample_system"),
             "this exercise asks you to build the discretisation yourself from one matrix exponential "
             "(scipy.linalg.expm is allowed)"))
def zoh_discretize(fn) -> str:
    """Check ``fn(A, B, dt) -> (Ts, Ta)``, the exact zero-order-hold discretisation."""
    ex = "3.4"
    hint = ("build the (n + m) x (n + m) block matrix [[A, B], [0, 0]], multiply by Δt and take "
            "scipy.linalg.expm: Ts is the top-left n x n block, Ta the top-right n x m block. "
            "(I + Δt A, Δt B) is only Euler's first-order approximation of it.")
    _, A_up, B_up = linearize(CartPoleParams(), np.zeros(4))
    rng = np.random.default_rng(34)
    A_rand, B_rand = rng.normal(size=(3, 3)), rng.normal(size=(3, 2))
    cases = [(A_up, B_up, 0.02, "the upright cart-pole, Δt = 0.02"),
             (A_up, B_up, 0.5, "the upright cart-pole, Δt = 0.5"),
             (A_rand, B_rand, 0.3, "a random system with 3 states and 2 inputs")]
    for A, B, dt, name in cases:
        expected = discretize_zoh(A, B, dt)
        got = _pair(call_student(fn, A.copy(), B.copy(), dt, exercise=ex), ex, "(Ts, Ta)")
        compare_arrays(got[0], expected[0], exercise=ex, what=f"Ts for {name}", hint=hint, rtol=1e-8, atol=1e-10)
        compare_arrays(got[1], expected[1], exercise=ex, what=f"Ta for {name}", hint=hint, rtol=1e-8, atol=1e-10)
    return passed(ex, "Your discretisation matches cartpole_course.discretize_zoh on 3 systems.")


# --------------------------------------------------------------------- 3.5
def corrupted_linearisation(seed: int):
    """A linearisation of the blog's robot with exactly one wrong entry, and where it is.

    Returns ``(state_ref, A, B, (matrix, i, j))`` with ``matrix`` "A" or "B". The
    reference state and the corrupted entry are drawn with ``seed``; the wrong
    entry is off by 3 % to 30 % of its size (or by 0.03 to 0.3 if it is about 0), the
    kind of slip a hand derivation or a stale linearisation makes.
    """
    rng = np.random.default_rng(seed)
    params = CartPoleParams.blog()
    ref = rng.uniform([-1.0, -1.0, -np.pi, -2.0], [1.0, 1.0, np.pi, 2.0])
    _, A, B = linearize(params, ref)
    A, B = A.copy(), B.copy()
    candidates = [("A", i, j) for i in (1, 3) for j in (2, 3)] + [("B", 1, 0), ("B", 3, 0)]
    where = candidates[int(rng.integers(len(candidates)))]
    M = A if where[0] == "A" else B
    value = M[where[1], where[2]]
    change = rng.uniform(0.03, 0.3) * rng.choice([-1.0, 1.0])
    M[where[1], where[2]] = value * (1 + change) if abs(value) > 1e-3 else value + change
    return ref, A, B, where


@answers(
    "cartpole_course.linearization.linearize",
    "cartpole_course.symbolic.jacobians",
    "cartpole_course.checks.linearisation.corrupted_linearisation",
)
def wrong_jacobian_entry(fn) -> None:
    """Check ``fn(A, B, state_ref, params) -> (matrix, i, j)``: the one wrong entry of a linearisation.

    ``A`` (4, 4) and ``B`` (4, 1) are the blog robot's Jacobians at ``state_ref``
    (with force 0) with exactly one entry wrong; ``matrix`` is "A" or "B" and
    ``i``, ``j`` are 0-based indices (``j = 0`` for B).
    """
    ex = "3.5"
    hint = ("do not trust the matrices: measure the Jacobians of cartpole_course.derivatives at the "
            "reference by central differences (your Exercise 3.2), compare entry by entry, and "
            "report the entry whose disagreement is far larger than the finite-difference error.")
    params = CartPoleParams.blog()
    n_cases = 6
    for seed in range(350, 350 + n_cases):
        ref, A, B, where = corrupted_linearisation(seed)
        got = call_student(fn, A.copy(), B.copy(), ref.copy(), params, exercise=ex)
        try:
            matrix, i, j = got
            answer = (str(matrix).strip().upper(), int(i), int(j))
        except (TypeError, ValueError):
            raise CheckFailed(f"Exercise {ex}: return a triple (matrix, i, j) such as ('A', 3, 2), got {got!r}. "
                              f"Hint: {hint}") from None
        if answer == (where[0], where[1] + 1, where[2] + 1) or (answer[0] == "B" and answer[1:] == (where[1] + 1, 1)):
            raise CheckFailed(f"Exercise {ex}: your answer {answer} is the right entry counted from 1. "
                              f"Hint: give 0-based indices, as numpy does.")
        if answer != where:
            raise CheckFailed(
                f"Exercise {ex}: at s_ref = {np.round(ref, 3).tolist()} the wrong entry is not {answer}. "
                f"Hint: {hint}")
    return passed(ex, f"You found the wrong entry in all {n_cases} linearisations.")


# --------------------------------------------------------------------- in-text exercises
@answers()  # an answer typed into the chapter (a value): no package function to block
def wrapped_difference(answer) -> None:
    """Check ``(unwrapped, wrapped)``: θ − θ_ref in degrees for θ = −179°, θ_ref = 180° (Exercise 3.A)."""
    ex = "3.A"
    hint = ("without wrapping the model subtracts the two numbers as they are; wrapping brings the "
            "difference into (−180°, 180°], the short way round.")
    unwrapped, wrapped = answer_numbers(answer, 2, ex, "(unwrapped, wrapped)", hint)
    expect_close(unwrapped, -359.0, ex, "the unwrapped difference (°)", hint, rtol=0.0, atol=1e-6)
    expect_close(wrapped, 1.0, ex, "the wrapped difference (°)", hint, rtol=0.0, atol=1e-6,
                 traps=[(-1.0, "mind the sign: −179° is 1° past 180° going the positive way round. ")])
    return passed(ex, "The linear model sees −359° unwrapped and 1° wrapped: the pole is 1° from its reference.")


@answers()  # an answer typed into the chapter (a value): no package function to block
def taylor_coefficient(answer) -> None:
    """Check c in "relative error of θ̈ ≈ c θ²" for Gymnasium's cart-pole (Exercise 3.B)."""
    ex = "3.B"
    hint = ("expand sin θ ≈ θ − θ³/6 and cos²θ ≈ 1 − θ² in θ̈ = g sin θ / (ℓ (4/3 − μ cos²θ)), "
            "μ = m_p/(m_c + m_p), and collect the θ³ terms relative to A_43 θ.")
    got = answer_number(answer, ex, "c", hint)
    p = CartPoleParams()
    mu = p.mass_pole / p.total_mass
    c = 1 / 6 + mu / (4 / 3 - mu)
    expect_close(got, c, ex, "c", hint,
                 traps=[(1 / 6, "1/6 comes from sin θ alone; the denominator's cos²θ adds to it. ")])
    return passed(ex, f"c = {c:.4f} for Gymnasium's cart-pole.")  # the formula is Exercise 3.6's answer


# --------------------------------------------------------------------- 3.6 (in-text Exercise 3.B, graded)
@functools.lru_cache(maxsize=None)
def _taylor_coefficient_expr() -> sp.Expr:
    """c(g, m_c, m_p, ℓ), with θ̈ / (A_43 θ) = 1 − c θ² + O(θ⁴) at rest and with no force, from sympy's series."""
    theta = sym.theta
    thdd = sym.gymnasium_closed_form()[1].subs({sym.theta_dot: 0, sym.F: 0})
    a43 = sp.limit(thdd / theta, theta, 0)
    ratio = sp.series(sp.simplify(thdd / (a43 * theta)), theta, 0, 4).removeO()
    return sp.simplify(-ratio.coeff(theta, 2))


def taylor_error_coefficient(params: CartPoleParams) -> float:
    """c in "relative error of the linear θ̈ ≈ c θ²" for ``params``: the checker's own answer to 3.6."""
    c = _taylor_coefficient_expr()
    values = {sym.g: params.gravity, sym.m_c: params.mass_cart, sym.m_p: params.mass_pole, sym.ell: params.length}
    return float(c.subs(values))


@answers("cartpole_course.checks.linearisation.taylor_error_coefficient")
def relative_error_coefficient(fn) -> None:
    """Check ``fn(params) -> c`` with relative error of θ̈ ≈ c θ² near upright (Exercise 3.6).

    Compared, for five parameter sets, with the coefficient the checker takes
    from sympy's series of Gymnasium's θ̈ at check time, to a relative 1e-9.
    """
    ex = "3.6"
    hint = ("At rest and with no force, θ̈ = g sin θ / (ℓ (4/3 − μ cos²θ)) with μ = m_p/(m_c + m_p). Expand "
            "the numerator and the denominator to second order in θ, divide by the linear model's A_43 θ, and "
            "read off the θ² term. Both corrections make the nonlinear θ̈ smaller than the linear one.")
    for params, name in _param_sets():
        got = answer_number(call_student(fn, params, exercise=ex), ex, f"c with {name}", hint)
        c = taylor_error_coefficient(params)
        mu = params.mass_pole / params.total_mass
        sin_part, cos_part = 1 / 6, mu / (4 / 3 - mu)
        expect_close(got, c, ex, f"c with {name}", hint, rtol=1e-9, traps=[
            (sin_part, "1/6 is the curvature of sin θ alone; the denominator's cos²θ changes with θ too. "),
            (cos_part, "that is the denominator's part alone; sin θ ≈ θ − θ³/6 adds its own. "),
            (sin_part - cos_part, "mind the sign of the denominator's part: 4/3 − μ cos²θ grows away from "
                                  "upright, so it makes θ̈ smaller, as sin θ < θ does. "),
            (sin_part + cos_part / 2, "cos²θ ≈ 1 − θ² to second order (not 1 − θ²/2, which is cos θ). "),
        ])
    return passed(ex, "Your c matches the Taylor coefficient of θ̈ for 5 sets of parameters.")
