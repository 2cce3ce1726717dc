"""Checkers for the prerequisites self-check (exercises 0.x): linear algebra, ODEs, probability, numpy.

The same contract as every chapter's checkers: each calls the student's
function through :func:`~cartpole_course.checks._core.call_student` on fixed
inputs, prints ``✓ Exercise 0.N passed.`` or raises :class:`CheckFailed`
with what was expected, what came back, and a hint that names the idea
without handing over the code.
"""

from __future__ import annotations

import numpy as np

from ._block import answers
from ._core import CheckFailed, call_student, compare_arrays, passed
from .rl import _matches as _close  # the same shape and values, to rounding

__all__ = ["is_stable", "euler_update", "mean_and_variance", "quadratic_forms"]


# --------------------------------------------------------------------- 0.1
@answers()
def is_stable(fn) -> None:
    """Check ``fn(T) -> bool``: does ``s_{k+1} = T s_k`` go to 0 from every start?"""
    ex = "0.1"
    hint = ("s_k = T^k s_0, and T^k shrinks to 0 exactly when every eigenvalue of T has modulus below 1 "
            "(np.linalg.eigvals). This is the discrete-time test: Re(lambda) < 0 is the test for ds/dt = A s.")
    cases = [
        ("a contraction", np.diag([0.5, 0.9]), True),
        ("one mode at modulus 1.1", np.diag([0.5, 1.1]), False),
        ("a rotation shrinking by 0.95", 0.95 * np.array([[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]]),
         True),
        ("eigenvalues -0.5 and -1.2 (negative real parts, but |-1.2| > 1)", np.diag([-0.5, -1.2]), False),
        ("the upright cart-pole's Euler step (an eigenvalue just above 1)",
         np.array([[1.0, 0.02], [0.3, 1.0]]), False),
        ("a large off-diagonal entry with eigenvalues 0.5 and 0.6", np.array([[0.5, 100.0], [0.0, 0.6]]), True),
    ]
    for label, T, expected in cases:
        got = call_student(fn, T.copy(), exercise=ex)
        if not isinstance(got, (bool, np.bool_)):
            raise CheckFailed(f"Exercise {ex}: return True or False, got {got!r}. Hint: {hint}")
        if bool(got) != expected:
            extra = ""
            if "negative real parts" in label:
                extra = " Negative real parts is the continuous-time test; here each step multiplies by T."
            if "off-diagonal" in label:
                extra = " Large entries do not make a matrix unstable; its eigenvalues decide."
            raise CheckFailed(f"Exercise {ex}: for {label}, expected {expected}, got {bool(got)}.{extra} "
                              f"Hint: {hint}")
    return passed(ex, f"Your test is right on {len(cases)} matrices.")


# --------------------------------------------------------------------- 0.2
@answers()  # the package integrates the cart-pole only (cartpole_course.physics), not a given f
def euler_update(fn) -> None:
    """Check ``fn(f, s, dt) -> s_next``: one explicit Euler step of ds/dt = f(s)."""
    ex = "0.2"
    hint = "the explicit Euler step follows the slope at the start of the step for a time dt: s + dt * f(s)."

    def decay(s):
        return -2.0 * s

    def pendulum(s):
        return np.array([s[1], -9.8 * np.sin(s[0])])

    for name, f, s, dt in (("ds/dt = -2 s", decay, np.array([1.0, -3.0]), 0.1),
                           ("a pendulum", pendulum, np.array([0.3, -0.2]), 0.02)):
        got = call_student(fn, f, s.copy(), dt, exercise=ex)
        expected = s + dt * f(s)
        this_hint = hint
        if _close(got, s + f(s)):
            this_hint = f"you left out the time step dt. {hint}"
        elif _close(got, dt * f(s)):
            this_hint = f"that is the change over the step; add it to s. {hint}"
        elif _close(got, s - dt * f(s)):
            this_hint = f"your step goes against the slope. {hint}"
        compare_arrays(got, expected, exercise=ex, what=f"one Euler step of {name} from {s} with dt = {dt}",
                       hint=this_hint, rtol=1e-12)
    return passed(ex, "Your Euler step is right on a linear decay and a pendulum.")


# --------------------------------------------------------------------- 0.3
@answers()
def mean_and_variance(fn) -> None:
    """Check ``fn(values, probs) -> (mean, variance)`` of a discrete distribution."""
    ex = "0.3"
    hint = ("E[X] = sum_i p_i x_i and Var[X] = E[(X - E[X])^2] = sum_i p_i (x_i - E[X])^2, weighted by the "
            "probabilities, not averaged over the values.")
    cases = [(np.array([0.0, 1.0]), np.array([0.5, 0.5])), (np.array([1.0, 2.0, 10.0]), np.array([0.7, 0.2, 0.1])),
             (np.array([-1.0, 1.0]), np.array([0.9, 0.1]))]
    for values, probs in cases:
        got = call_student(fn, values.copy(), probs.copy(), exercise=ex)
        try:
            mean, var = (float(v) for v in got)
        except (TypeError, ValueError):
            raise CheckFailed(f"Exercise {ex}: return a pair (mean, variance), got {got!r}. Hint: {hint}") from None
        m = float(probs @ values)
        v = float(probs @ (values - m) ** 2)
        this_hint = hint
        if np.isclose(mean, values.mean()) and not np.isclose(m, values.mean()):
            this_hint = f"your mean ignores the probabilities. {hint}"
        elif np.isclose(var, float(probs @ values**2)):
            this_hint = f"that is E[X^2]; subtract E[X]^2 (or centre the values first). {hint}"
        elif np.isclose(var, np.sqrt(v)):
            this_hint = f"that is the standard deviation; the variance is its square. {hint}"
        compare_arrays([mean, var], [m, v], exercise=ex,
                       what=f"(mean, variance) of values {values} with probabilities {probs}", hint=this_hint)
    return passed(ex, f"Your mean and variance are right on {len(cases)} distributions.")


# --------------------------------------------------------------------- 0.4
@answers()
def quadratic_forms(fn) -> None:
    """Check ``fn(S, P) -> q`` with ``q[i] = S[i] @ P @ S[i]``, for S of shape (N, n), without a Python loop."""
    ex = "0.4"
    hint = ("for one state s the value is s @ P @ s. For N states at once, (S @ P) has the rows s_i^T P; "
            "multiply it elementwise by S and sum over the last axis (or use np.einsum('ni,ij,nj->n', ...)).")
    rng = np.random.default_rng(4)
    P = rng.normal(size=(4, 4))
    P = P @ P.T
    for N in (3, 1, 1000):
        S = rng.normal(size=(N, 4))
        got = call_student(fn, S.copy(), P.copy(), exercise=ex)
        expected = np.array([s @ P @ s for s in S])
        this_hint = hint
        if np.shape(got) == (N, N):
            this_hint = f"S @ P @ S.T is the N x N matrix of every pair s_i^T P s_j; you want its diagonal only. {hint}"
        elif np.ndim(got) == 0 and N > 1 and np.isclose(float(got), expected.sum()):
            this_hint = f"you summed over the states; return one value per state. {hint}"
        compare_arrays(got, expected, exercise=ex, what=f"the quadratic forms of {N} states", hint=this_hint)
    return passed(ex, "Your batched quadratic forms are right for 3, 1 and 1000 states.")
