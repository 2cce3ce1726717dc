"""Checkers for the exercises of chapter 4, "LQR and its tuning".

Each checker calls the student's function through
:func:`~cartpole_course.checks._core.call_student`, compares the answer with
the package (:func:`cartpole_course.lqr.riccati_step`,
:func:`cartpole_course.lqr.finite_horizon_lqr`, scipy's discrete Riccati
solver) or simulates the student's design on the nonlinear cart-pole, and
either prints ``✓ Exercise 4.N passed.`` or raises :class:`CheckFailed`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ...control import lqr as _lqr
from ...control import lqr_design as _design
from ...control import margins as _margins
from ...system.linearization import linearize
from ...control.metrics import peak_force, settling_step
from ...params import CartPoleParams
from ...system.simulate import linear_policy, simulate
from ._answers import answer_number, expect_close
from ._core import CheckFailed, call_student, compare_arrays, passed
from ._block import answers
from ._first import judge_first

__all__ = ["scalar_riccati", "riccati_step", "finite_horizon", "tuned_weights", "uncontrollable_eigenvalues",
           "uncontrollable_angle", "discrete_gain_margin", "predict_weight_scaling"]

#: The specification of Exercise 4.4 (also printed by the checker).
TUNING_SPEC = {
    "state0": (0.5, 0.0, 0.1, 0.0),  # x (m), x_dot (m/s), theta (rad), theta_dot (rad/s)
    "steps": 1000,                   # 20 s at dt = 0.02 s
    "tol": 0.003,                    # every state within ±tol ...
    "max_settling_step": 250,        # ... from this step on (5 s) or earlier
    "max_force": 8.0,                # peak |F| (N)
}

_BLOG_RS = np.diag([-5.0, -1.0, -5.0, -1.0])


def _random_problem(rng: np.random.Generator, n: int, m: int):
    """A random reward-form LQR problem: Ts, Ta, Rs (nsd), Ra (nd), V (nsd)."""
    Ts = np.eye(n) + 0.3 * rng.normal(size=(n, n))
    Ta = rng.normal(size=(n, m))
    L = rng.normal(size=(n, n))
    Rs = -(L @ L.T) / n
    G = rng.normal(size=(m, m))
    Ra = -(G @ G.T + 0.5 * np.eye(m))
    W = rng.normal(size=(n, n))
    V = -(W @ W.T)
    return Ts, Ta, Rs, Ra, V


def _pair(value, exercise: str, what: str) -> tuple:
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise CheckFailed(
            f"Exercise {exercise}: your function should return a pair {what}, got "
            f"{type(value).__name__}{'' if not hasattr(value, '__len__') else f' of length {len(value)}'}. "
            "Hint: end with `return first, second`."
        )
    return tuple(value)


def _sign_hint(got, expected, base: str) -> str:
    """Add a remark when the answer is the expected one with the wrong sign."""
    try:
        g = np.asarray(got, dtype=float)
        if g.shape == np.shape(expected) and np.allclose(g, -np.asarray(expected), rtol=1e-6, atol=1e-9) \
                and np.any(np.asarray(expected) != 0):
            return ("your answer is the expected one with the opposite sign. This course uses the "
                    "reward form a = K s (R_s, R_a negative), not python-control's u = -K x. "
                    + base[:1].upper() + base[1:])
    except (TypeError, ValueError):
        pass
    return base


# --------------------------------------------------------------------- 4.1
def _scalar_reference(a, b, r_s, r_a):
    P = scipy.linalg.solve_discrete_are(np.array([[a]]), np.array([[b]]),
                                        np.array([[-r_s]]), np.array([[-r_a]]))
    p = float(P[0, 0])
    return -p, -a * b * p / (-r_a + b * b * p)


@answers(
    "cartpole_course.lqr.riccati_step",
    "cartpole_course.lqr._riccati_step",  # the private helper that holds the step
    "cartpole_course.lqr.finite_horizon_lqr",
    "cartpole_course.lqr.dlqr_gain",
    libraries=dict.fromkeys(
        ("scipy.linalg.solve_discrete_are", "control.dare", "control.dlqr"),
        "this exercise asks you to solve the fixed point's quadratic in closed form yourself"),
)
def scalar_riccati(fn) -> str:
    """Check ``fn(a, b, r_s, r_a) -> (v, k)``: the scalar Riccati fixed point and its gain."""
    ex = "4.1"
    hint = ("write the fixed point v = r_s + a^2 v - (a b v)^2 / (b^2 v + r_a) as a quadratic "
            "in v and keep the root with v < 0 (a value, a sum of negative rewards); then "
            "k = -a b v / (b^2 v + r_a).")
    rng = np.random.default_rng(41)
    cases = [(1.0, 1.0, -1.0, -1.0), (1.2, 0.5, -2.0, -0.1), (0.5, 2.0, -1.0, -3.0),
             (-1.5, 1.0, -1.0, -1.0)]
    for _ in range(20):
        cases.append((float(rng.uniform(-2, 2)), float(rng.choice([-1, 1]) * rng.uniform(0.2, 2)),
                      float(-rng.uniform(0.1, 5)), float(-rng.uniform(0.1, 5))))
    for a, b, r_s, r_a in cases:
        got = _pair(call_student(fn, a, b, r_s, r_a, exercise=ex), ex, "(v, k)")
        v_ref, k_ref = _scalar_reference(a, b, r_s, r_a)
        where = f"for a = {a:.4g}, b = {b:.4g}, r_s = {r_s:.4g}, r_a = {r_a:.4g}"
        try:
            v = float(np.asarray(got[0], dtype=float).reshape(()))
        except (TypeError, ValueError):
            raise CheckFailed(f"Exercise {ex}: v should be one number, got {got[0]!r}. Hint: {hint}") from None
        if np.isclose(v, -v_ref + 0.0, rtol=1e-6) and not np.isclose(v, v_ref, rtol=1e-6):
            raise CheckFailed(
                f"Exercise {ex}: v {where} has the wrong sign: expected {v_ref:.6g}, got {v:.6g}. "
                "Hint: in the reward form the value is negative (you may have solved the cost-form "
                "equation for p = -v)."
            )
        compare_arrays(v, v_ref, exercise=ex, what=f"the fixed point v {where}",
                       hint=hint + " (Of the two roots, the other one is positive.)")
        compare_arrays(got[1], k_ref, exercise=ex, what=f"the gain k {where}",
                       hint=_sign_hint(got[1], k_ref, hint))
    return passed(ex, f"Your (v, k) match scipy's discrete Riccati solution on {len(cases)} scalar problems.")


# --------------------------------------------------------------------- 4.2
@answers("cartpole_course.lqr.riccati_step", "cartpole_course.lqr._riccati_step")  # and its private helper
def riccati_step(fn) -> str:
    """Check ``fn(V, Ts, Ta, Rs, Ra) -> (K, V_new)`` against :func:`cartpole_course.lqr.riccati_step`."""
    ex = "4.2"
    hint = ("compare your formulas with the recursion in the chapter, term by term; K has shape "
            "(m, n), and solving a linear system is more accurate than forming an inverse.")
    rng = np.random.default_rng(42)
    problems = []
    Ts, Ta = _lqr.upright_discrete_system(CartPoleParams.blog())
    problems.append(("the blog's cart-pole with V = R_s", Ts, Ta, _BLOG_RS, np.array([[-1.0]]), _BLOG_RS))
    problems.append(("the blog's cart-pole with V = 0", Ts, Ta, _BLOG_RS, np.array([[-1.0]]), np.zeros((4, 4))))
    for i in range(6):
        n, m = [(4, 1), (3, 2), (2, 1)][i % 3]
        Ts_r, Ta_r, Rs_r, Ra_r, V_r = _random_problem(rng, n, m)
        problems.append((f"a random problem with n = {n}, m = {m}", Ts_r, Ta_r, Rs_r, Ra_r, V_r))
    for label, Ts_, Ta_, Rs_, Ra_, V_ in problems:
        got = _pair(call_student(fn, V_.copy(), Ts_.copy(), Ta_.copy(), Rs_.copy(), Ra_.copy(), exercise=ex),
                    ex, "(K, V_new)")
        K_ref, V_ref = _lqr.riccati_step(V_, Ts_, Ta_, Rs_, Ra_)
        compare_arrays(got[0], K_ref, exercise=ex, what=f"K for {label}",
                       hint=_sign_hint(got[0], K_ref, hint), rtol=1e-6, atol=1e-8)
        compare_arrays(got[1], V_ref, exercise=ex, what=f"V_new for {label}",
                       hint=_sign_hint(got[1], V_ref, hint), rtol=1e-6, atol=1e-8)
    return passed(ex, f"Your step matches cartpole_course.lqr.riccati_step on {len(problems)} problems.")


# --------------------------------------------------------------------- 4.3
@answers("cartpole_course.lqr.finite_horizon_lqr")
def finite_horizon(fn) -> str:
    """Check ``fn(Ts, Ta, Rs, Ra, horizon) -> K`` against :func:`cartpole_course.lqr.finite_horizon_lqr`."""
    ex = "4.3"
    hint = ("start from V = 0 (nothing to go) and apply the Riccati step `horizon` times; the gain "
            "of the last application is the one with the whole horizon ahead. With horizon = 1 "
            "that gain is 0. If only the long horizons fail, rounding has made V drift away from "
            "symmetry, and the drift grows: make V exactly symmetric again after each step.")
    rng = np.random.default_rng(43)
    Ts, Ta = _lqr.upright_discrete_system(CartPoleParams.blog())
    Ra = np.array([[-1.0]])
    cases = [("the blog's cart-pole", Ts, Ta, _BLOG_RS, Ra, h) for h in (1, 2, 3, 10, 60, 1000)]
    for n, m, h in [(4, 1, 7), (3, 2, 25)]:
        Ts_r, Ta_r, Rs_r, Ra_r, _ = _random_problem(rng, n, m)
        cases.append((f"a random problem with n = {n}, m = {m}", Ts_r, Ta_r, Rs_r, Ra_r, h))
    for label, Ts_, Ta_, Rs_, Ra_, h in cases:
        got = call_student(fn, Ts_.copy(), Ta_.copy(), Rs_.copy(), Ra_.copy(), h, exercise=ex)
        K_ref = _lqr.finite_horizon_lqr(Ts_, Ta_, Rs_, Ra_, h)
        this_hint = _sign_hint(got, K_ref, hint)
        try:
            g = np.asarray(got, dtype=float)
            for off in (-1, 1):
                if h + off >= 1 and g.shape == K_ref.shape and not np.allclose(g, K_ref, rtol=1e-6, atol=1e-9) \
                        and np.allclose(g, _lqr.finite_horizon_lqr(Ts_, Ta_, Rs_, Ra_, h + off), rtol=1e-6, atol=1e-9):
                    this_hint = (f"your gain is the one for horizon {h + off}, not {h}: an off-by-one in "
                                 "the loop. " + hint[:1].upper() + hint[1:])
        except (TypeError, ValueError):
            pass
        compare_arrays(got, K_ref, exercise=ex, what=f"K for {label} with horizon {h}",
                       hint=this_hint, rtol=1e-6, atol=1e-8)
        if h == 1000:
            blog_case = np.asarray(got, dtype=float).ravel()
    with np.printoptions(precision=5, suppress=True):
        return passed(ex, f"Your recursion matches cartpole_course.lqr.finite_horizon_lqr on {len(cases)} "
                          f"cases. On the blog's cart-pole with horizon 1000 your K = {blog_case}.")


# --------------------------------------------------------------------- 4.4
def evaluate_weights(Q, R, spec=None):
    """Settling step and peak force of the discrete LQR design ``(Q, R)`` on the nonlinear cart-pole.

    The design: Gymnasium's parameters, the upright linearisation discretised
    with Euler at Δt = 0.02 s, ``K = dlqr_gain(Ts, Ta, Q, R)``, applied as
    ``a = K s`` without a force limit from ``spec["state0"]``.

    Returns
    -------
    settle : int
        :func:`cartpole_course.metrics.settling_step` (-1 if not settled).
    peak : float
        Peak \\|F\\| (N).
    left : bool
        Whether the cart left the track.
    """
    spec = TUNING_SPEC if spec is None else spec
    params = CartPoleParams()
    Ts, Ta = _lqr.upright_discrete_system(params)
    K = _lqr.dlqr_gain(Ts, Ta, Q, R)
    r = simulate(linear_policy(K), spec["state0"], spec["steps"], params)
    return int(settling_step(r.states, tol=spec["tol"])), float(peak_force(r.forces)), bool(r.left_track)


@answers()  # a design exercise: the package holds no answer to it
def tuned_weights(fn) -> str:
    """Check ``fn() -> (Q, R)``: the design meets :data:`TUNING_SPEC` on the nonlinear cart-pole."""
    ex = "4.4"
    s = TUNING_SPEC
    spec_text = (f"from s0 = {list(s['state0'])}, every state within ±{s['tol']} from step "
                 f"{s['max_settling_step']} on (or earlier) and peak |F| <= {s['max_force']:g} N")
    Q, R = _pair(call_student(fn, exercise=ex), ex, "(Q, R)")
    try:
        settle, peak, left = evaluate_weights(Q, R)
    except (TypeError, ValueError) as exc:
        raise CheckFailed(
            f"Exercise {ex}: the weights cannot be used: {exc}. Hint: Q is a symmetric positive "
            "semidefinite (4, 4) array and R a positive number (or a (1, 1) array), in the cost "
            "form of python-control."
        ) from None
    except Exception as exc:  # e.g. control's error for an unstabilisable design
        raise CheckFailed(f"Exercise {ex}: python-control could not solve the design: {exc}") from None
    settle_text = "never (within 20 s)" if settle < 0 else f"step {settle}"
    report = f"settles at {settle_text} (spec <= {s['max_settling_step']}), peak |F| = {peak:.2f} N (spec <= {s['max_force']:g} N)"
    if left:
        raise CheckFailed(f"Exercise {ex}: with your weights the cart leaves the track. Spec: {spec_text}.")
    problems = []
    if settle < 0 or settle > s["max_settling_step"]:
        problems.append("too slow: weight the states more (the cart position above all) or the force less")
    if peak > s["max_force"]:
        problems.append("too much force: weight the force more, or the states less")
    if problems:
        raise CheckFailed(
            f"Exercise {ex}: your design {report}.\nSpec: {spec_text}.\nHint: " + "; ".join(problems)
            + ". The two pull against each other: change one weight at a time and watch both numbers."
        )
    return passed(ex, f"Your design {report}.")


# --------------------------------------------------------------------- 4.5
def _distinct(lams: np.ndarray) -> np.ndarray:
    """The distinct values of ``lams`` (within 1e-6), sorted: a repeated eigenvalue counts once."""
    out = []
    for lam in np.sort_complex(lams):
        if not any(abs(lam - d) <= 1e-6 * max(1.0, abs(d)) for d in out):
            out.append(lam)
    return np.asarray(out, dtype=complex)


@answers("cartpole_course.lqr_design.uncontrollable_modes")
def uncontrollable_eigenvalues(fn) -> None:
    """Check ``fn(Ts, Ta) -> eigenvalues``: the modes the input cannot move (the PBH test).

    Compared, as a set of distinct values (a repeated eigenvalue counts once), with
    :func:`cartpole_course.lqr_design.uncontrollable_modes`
    on the upright cart-pole, the blog's 5-state system, a diagonal system and a
    system with two uncontrollable modes.
    """
    ex = "4.5"
    hint = ("for each eigenvalue λ of Ts, stack λI − Ts and Ta side by side; λ is uncontrollable when "
            "that n x (n + m) matrix loses rank, i.e. its smallest singular value is (numerically) 0. "
            "Use a relative tolerance: rounding makes it 1e-16, not exactly 0.")
    params = CartPoleParams.blog()
    rng = np.random.default_rng(45)
    S = np.linalg.qr(rng.normal(size=(4, 4)))[0]
    diag = np.diag([0.5, 1.2, 0.9, 1.1])
    B_two = np.array([[1.0], [0.0], [1.0], [0.0]])
    cases = [("the upright cart-pole", *_lqr.upright_discrete_system(params)),
             ("the blog's 5-state system", *_lqr.affine_discrete_system(params, [1.0, 0.3, 0.5, 0.7])),
             ("diag(0.5, 1.2, 0.9, 1.1) with B = [1, 0, 1, 0]", diag, B_two),
             ("the same system in rotated coordinates", S @ diag @ S.T, S @ B_two)]
    for label, Ts, Ta in cases:
        got = call_student(fn, Ts.copy(), Ta.copy(), exercise=ex)
        try:
            got_arr = _distinct(np.asarray(got, dtype=complex).reshape(-1))
        except (TypeError, ValueError):
            raise CheckFailed(f"Exercise {ex}: return an array of eigenvalues, got {got!r}. Hint: {hint}") from None
        expected = _distinct(_design.uncontrollable_modes(Ts, Ta))
        if got_arr.shape != expected.shape or not np.allclose(got_arr, expected, atol=1e-6):
            raise CheckFailed(
                f"Exercise {ex}: the uncontrollable eigenvalues of {label} are not right.\n"
                f"  expected: {np.round(expected.real, 6)}\n  got:      {np.round(got_arr.real, 6)}\nHint: {hint}")
    return passed(ex, f"Your PBH test finds the uncontrollable modes of all {len(cases)} systems, "
                      "including the constant state (eigenvalue 1) that makes control.dlqr refuse the 5-state system.")


# --------------------------------------------------------------------- in-text exercises
@answers()  # an answer typed into the chapter (a value): no package function to block
def uncontrollable_angle(answer) -> None:
    """Check the angle (degrees, in [0, 180]) at which the pole at rest is uncontrollable (Exercise 4.B)."""
    ex = "4.B"
    hint = ("the force turns the pole through the term −ζ cos θ of θ̈; where does it vanish? "
            "Confirm with the rank (or the smallest singular value) of the controllability matrix.")
    got = answer_number(answer, ex, "the angle (degrees)", hint)
    A, B = linearize(CartPoleParams.blog(), [0.0, 0.0, np.radians(got), 0.0])[1:]
    if abs(got - 90.0) > 0.2:
        raise CheckFailed(f"Exercise {ex}: at {got:g}° the rank of the controllability matrix is "
                          f"{_design.controllability_rank(A, B)}, full. Hint: {hint}")
    return passed(ex, "At 90° the pole is horizontal, cos θ = 0, and the force cannot turn it: the rank drops.")


@answers()  # an answer typed into the chapter (a value): no package function to block
def discrete_gain_margin(answer) -> None:
    """Check the largest gain factor k for which the blog's discrete LQR loop is stable (Exercise 4.C)."""
    ex = "4.C"
    hint = ("scale the gain, a = k K s, and find the k at which the spectral radius of Ts + k Ta K "
            "reaches 1 (above k = 1).")
    got = answer_number(answer, ex, "k", hint)
    params = CartPoleParams.blog()
    Ts, Ta = _lqr.upright_discrete_system(params)
    K = _lqr.dlqr_gain(Ts, Ta, -_BLOG_RS, np.eye(1))
    k_low, k_high = _margins.gain_interval(Ts, Ta, K, dt=params.dt)
    expect_close(got, k_high, ex, "the largest stable factor", hint, rtol=2e-3,
                 traps=[(k_low, "that is the lower edge (a weaker motor); the question asks for a stronger one. ")])
    return passed(ex, f"The discrete loop stays stable up to k = {k_high:.4f}; the continuous LQR would "
                      "tolerate any k > 1/2.")


# --------------------------------------------------------------------- 4.6 (in-text Exercise 4.A, graded)
#: Exercise 4.6: the weights of the reference and of the seven variants, as
#: (Rs factor or matrix, Ra factor or value, V_0 of the reference, V_0 of the variant). The reference is the
#: blog's Rs = -diag(5, 1, 5, 1), Ra = -1 on the blog's upright Euler model, with SCALING_HORIZON steps to go.
SCALING_HORIZON = 10
SCALING_VARIANTS = (
    ("10 Rs", "10 Ra", "0", "0"),
    ("10 Rs", "Ra", "0", "0"),
    ("Rs / 1000", "Ra / 1000", "0", "0"),
    ("Rs - I", "Ra - 1", "0", "0"),
    ("-diag(10, 1, 10, 1)", "-2", "0", "0"),
    ("10 Rs", "10 Ra", "-I", "-I"),
    ("10 Rs", "10 Ra", "-I", "-10 I"),
)


def _scaling_gain(Rs, Ra, V0):
    Ts, Ta = _lqr.upright_discrete_system(CartPoleParams.blog())
    V, K = np.asarray(V0, dtype=float), None
    for _ in range(SCALING_HORIZON):
        K, V = _lqr.riccati_step(V, Ts, Ta, Rs, Ra)
    return K


def weight_scaling_truth() -> list[bool]:
    """Exercise 4.6's truth, computed now: does each variant of SCALING_VARIANTS give the reference's gain?

    "The same" means equal to a relative 1e-9 (rounding); the variants that differ do so by far more.
    """
    Rs, Ra, I = _BLOG_RS, -np.eye(1), np.eye(4)
    rs = {"10 Rs": 10 * Rs, "Rs": Rs, "Rs / 1000": Rs / 1000, "Rs - I": Rs - I,
          "-diag(10, 1, 10, 1)": -np.diag([10.0, 1.0, 10.0, 1.0])}
    ra = {"10 Ra": 10 * Ra, "Ra": Ra, "Ra / 1000": Ra / 1000, "Ra - 1": Ra - 1, "-2": -2 * np.eye(1)}
    v0 = {"0": 0 * I, "-I": -I, "-10 I": -10 * I}
    out = []
    for rs_name, ra_name, v_ref, v_var in SCALING_VARIANTS:
        K_ref = _scaling_gain(Rs, Ra, v0[v_ref])
        K_var = _scaling_gain(rs[rs_name], ra[ra_name], v0[v_var])
        out.append(bool(np.allclose(K_var, K_ref, rtol=1e-9, atol=0.0)))
    return out


@answers("cartpole_course.checks.lqr.weight_scaling_truth")  # a prediction; the checker's gains are the answer
def predict_weight_scaling(fn) -> None:
    """Check ``fn() -> 7 booleans``: which weight changes leave the gain K_h unchanged (Exercise 4.6)."""
    ex = "4.6"
    n = len(SCALING_VARIANTS)
    got = call_student(fn, exercise=ex)
    try:
        items = list(got)
    except TypeError:
        items = None
    if items is None or len(items) != n or not all(isinstance(v, (bool, np.bool_)) for v in items):
        raise CheckFailed(f"Exercise {ex}: return a list of {n} booleans (True or False), one per change, in "
                          f"the order given; got {got!r}. Hint: True means the gain stays the same.")
    pred = [bool(v) for v in judge_first(ex, [bool(v) for v in items])]  # a prediction counts on its first answer
    if pred != weight_scaling_truth():
        raise CheckFailed(
            f"Exercise {ex}: your predictions do not all match the gains the Riccati recursion gives. The check "
            "does not say which, nor how many: redo the argument rather than flipping answers. Hint: follow "
            "the recursion by induction. If V_{h-1} is multiplied by c, then T_a' V T_a + R_a and T_a' V T_s "
            "are both multiplied by c when R_a is, and K_h, a product of the inverse of one with the other, "
            "does not change; V_h is then multiplied by c when R_s is. So the gain survives a change exactly "
            "when every matrix that enters the recursion, R_s, R_a and the starting V_0, is multiplied by one "
            "and the same positive number. Check each change for that: a shift is not a product, a matrix may "
            "be a multiple of another entry by entry or not, and the start of the recursion counts too.")
    passed(ex, f"The gain with {SCALING_HORIZON} steps to go is unchanged exactly when R_s, R_a and V_0 are "
               "scaled together: a printed gain gives the weights up to one common factor, never more.")
