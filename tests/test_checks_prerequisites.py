"""The checkers of the prerequisites self-check pass a correct answer, fail a wrong one helpfully, and spot a stub."""

import numpy as np
from checker_contract import checker_contract, stub  # noqa: F401

from cartpole_course.checks import prerequisites as prerequisite_checks


# ------------------------------------------------------------ correct answers
def is_stable_ok(T):
    return bool(np.abs(np.linalg.eigvals(T)).max() < 1)


def euler_ok(f, s, dt):
    return s + dt * f(s)


def mean_var_ok(values, probs):
    m = probs @ values
    return m, probs @ (values - m) ** 2


def quadratic_ok(S, P):
    return np.einsum("ni,ij,nj->n", S, P, S)


# --------------------------------------------------------------- wrong answers
def is_stable_continuous(T):
    return bool(np.real(np.linalg.eigvals(T)).max() < 0) or bool(np.all(np.real(np.linalg.eigvals(T)) < 1))


def is_stable_entries(T):
    return bool(np.abs(T).max() < 1)


def euler_no_dt(f, s, dt):
    return s + f(s)


def euler_change_only(f, s, dt):
    return dt * f(s)


def mean_var_unweighted(values, probs):
    return values.mean(), values.var()


def mean_var_second_moment(values, probs):
    return probs @ values, probs @ values**2


def quadratic_full_matrix(S, P):
    return S @ P @ S.T


def quadratic_summed(S, P):
    return float(np.einsum("ni,ij,nj->", S, P, S))


CASES = [
    ("is_stable", "0.1", is_stable_ok,
     [(is_stable_continuous, "continuous-time test"), (is_stable_entries, "eigenvalues decide")]),
    ("euler_update", "0.2", euler_ok, [(euler_no_dt, "left out the time step"), (euler_change_only, "add it to s")]),
    ("mean_and_variance", "0.3", mean_var_ok,
     [(mean_var_unweighted, "ignores the probabilities"), (mean_var_second_moment, "that is E[X^2]")]),
    ("quadratic_forms", "0.4", quadratic_ok,
     [(quadratic_full_matrix, "diagonal only"), (quadratic_summed, "summed over the states")]),
]

globals().update(checker_contract(prerequisite_checks, CASES))
