"""Checkers for the exercises of chapter 5, "Actuator limits".

Each checker calls the student's function through
:func:`~cartpole_course.checks._core.call_student`, compares the answer with
the package (:func:`numpy.clip` for the saturated policy,
:func:`cartpole_course.mpc.solve_constrained_lqr` for the constrained plan,
:func:`cartpole_course.basins.basin_of_attraction` for the basin maps), and
either prints ``✓ Exercise 5.N passed.`` or raises :class:`CheckFailed`.
Every check runs in well under five seconds.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ...control import lqr as _lqr
from ...control.basins import DEFAULT_TOL, basin_of_attraction
from ...control.lyapunov import lyapunov_region
from ...params import CartPoleParams
from ...system.simulate import linear_policy
from ._answers import answer_number, expect_close
from ._core import CheckFailed, call_student, compare_arrays, passed
from ._block import answers

__all__ = ["clamp_policy", "constrained_plan", "basin_success", "largest_recoverable_angle",
           "tuned_clamped_weights", "lyapunov_angle", "lyapunov_angles"]

_BLOG_RS = np.diag([-5.0, -1.0, -5.0, -1.0])
_BLOG_RA = -1.0

#: Force limits (N) at which Exercise 5.4 is checked, and the tolerance (rad).
ANGLE_LIMITS = (0.5, 1.0, 2.0, 4.0)
ANGLE_TOL = 0.002


def _then(remark: str, hint: str) -> str:
    """A specific remark, then the general hint (as a new sentence)."""
    return f"{remark} {hint[:1].upper()}{hint[1:]}"


@functools.lru_cache(maxsize=1)
def blog_setup():
    """``(params, Ts, Ta, K)``: the blog's robot, its Euler model and its infinite-horizon LQR gain."""
    params = CartPoleParams.blog()
    Ts, Ta = _lqr.upright_discrete_system(params)
    K = _lqr.dlqr_gain(Ts, Ta, -_BLOG_RS, np.array([[-_BLOG_RA]]))[0]
    return params, Ts, Ta, K


# --------------------------------------------------------------------- 5.1
@answers()  # the answer is np.clip; the package exports no clamp of its own
def clamp_policy(fn) -> None:
    """Check ``fn(policy, force_limit) -> policy``: the policy's force clipped to ±force_limit."""
    ex = "5.1"
    hint = ("return a new function of the states that calls `policy` and clips its output to "
            "[-force_limit, force_limit], e.g. with np.clip; forces inside the limit pass unchanged.")
    params, _, _, K = blog_setup()
    base = linear_policy(K)
    rng = np.random.default_rng(51)
    batches = [
        ("a batch of 40 states", rng.normal(scale=[0.3, 0.3, 0.1, 0.3], size=(40, 4))),
        ("a batch of shape (3, 5, 4)", rng.normal(scale=[0.3, 0.3, 0.1, 0.3], size=(3, 5, 4))),
        ("the single state [1, 1, 0.05, 0]", np.array([1.0, 1.0, 0.05, 0.0])),
    ]
    tried = 0
    for limit in (1.0, 2.5):
        clamped = call_student(fn, base, limit, exercise=ex)
        if not callable(clamped):
            raise CheckFailed(
                f"Exercise {ex}: clamp_policy should return a function (the saturated policy), got "
                f"{type(clamped).__name__}. Hint: define an inner function `def saturated(states): ...` "
                "and return it (without calling it)."
            )
        for label, states in batches:
            got = call_student(clamped, states.copy(), exercise=ex)
            expected = np.clip(base(states), -limit, limit)
            where = f"the forces for {label} with force_limit = {limit:g}"
            try:
                g = np.asarray(got, dtype=float)
            except (TypeError, ValueError):
                g = None
            this_hint = hint
            if g is not None and g.shape == expected.shape:
                if np.any(g > limit + 1e-12):
                    this_hint = _then(f"some forces are above +{limit:g} N: clip the upper side.", hint)
                elif np.any(g < -limit - 1e-12):
                    this_hint = _then(f"some forces are below -{limit:g} N: clip the lower side too.", hint)
                elif not np.allclose(g, expected, atol=1e-9) and np.any(np.abs(expected) < limit):
                    this_hint = _then("the forces are within the limit but not the policy's: clip, do "
                                      "not rescale, and keep the forces that are already inside.", hint)
            compare_arrays(got, expected, exercise=ex, what=where, hint=this_hint, rtol=1e-12, atol=1e-12)
            tried += 1
    return passed(ex, f"Your saturated policy matches np.clip on {tried} batches and two limits.")


# --------------------------------------------------------------------- 5.2
@answers("cartpole_course.mpc.solve_constrained_lqr", "cartpole_course.mpc.MPCController")
def constrained_plan(fn) -> None:
    """Check ``fn(Ts, Ta, Rs, Ra, s0, horizon, force_limit) -> actions (horizon,)``
    against :func:`cartpole_course.mpc.solve_constrained_lqr`."""
    from ...control.mpc import solve_constrained_lqr

    ex = "5.2"
    hint = ("variables a (horizon,) and s (4, horizon + 1); constraints s[:, 0] == s0, "
            "s[:, i + 1] == Ts @ s[:, i] + Ta * a[i] and -force_limit <= a <= force_limit; "
            "maximise the sum over i = 0..horizon-1 of quad_form(s[:, i], Rs) + Ra * a[i]**2 "
            "(or minimise its negative). Return a.value.")
    _, Ts, Ta, _ = blog_setup()
    horizon = 60
    cases = [([0.01, 0.0, 0.005, 0.0], 1.0, "near upright (the limit is not reached)"),
             ([0.0, 0.0, 0.1, 0.0], 1.0, "with the pole at 0.1 rad (the limit is reached)"),
             ([0.5, -0.2, -0.08, 0.1], 0.5, "from [0.5, -0.2, -0.08, 0.1] with |a| <= 0.5")]
    for s0, limit, label in cases:
        s0 = np.array(s0)
        got = call_student(fn, Ts.copy(), Ta.copy(), _BLOG_RS.copy(), _BLOG_RA, s0.copy(), horizon, limit,
                           exercise=ex)
        ref = solve_constrained_lqr(Ts, Ta, _BLOG_RS, _BLOG_RA, s0, horizon, limit).actions
        try:
            g = np.asarray(got, dtype=float)
        except (TypeError, ValueError):
            raise CheckFailed(f"Exercise {ex}: the plan should be {horizon} numbers, got {got!r}. "
                              f"Hint: {hint}") from None
        if g.size == horizon:
            g = g.reshape(horizon)
        this_hint = hint
        if g.shape == ref.shape:
            free = solve_constrained_lqr(Ts, Ta, _BLOG_RS, _BLOG_RA, s0, horizon, None).actions
            if np.max(np.abs(g)) > limit + 1e-4:
                this_hint = _then(f"your actions reach |a| = {np.max(np.abs(g)):.3f} > {limit:g}: the "
                                  "force limit is missing (or only one side of it is there).", hint)
            elif np.allclose(g, -ref, atol=1e-3) and np.any(np.abs(ref) > 1e-3):
                this_hint = _then("your plan is the expected one with the opposite sign: check the sign "
                                  "of Ta in the dynamics.", hint)
            elif np.allclose(g, np.clip(free, -limit, limit), atol=1e-3) and not np.allclose(free, ref, atol=1e-3):
                this_hint = _then("your plan is the unconstrained plan clipped afterwards. The constraint "
                                  "must be inside the optimisation, so that the later actions know about "
                                  "it.", hint)
        compare_arrays(g, ref, exercise=ex, what=f"the planned actions {label}", hint=this_hint,
                       rtol=1e-3, atol=1e-3)
    return passed(ex, f"Your plans match cartpole_course.mpc.solve_constrained_lqr (horizon {horizon}) "
                      f"from {len(cases)} states, saturated and not.")


# --------------------------------------------------------------------- 5.3
def _describe_mismatch(got, expected, theta, theta_dot):
    bad = np.argwhere(got != expected)
    i, j = bad[0]
    return (f"{len(bad)} of {expected.size} grid points differ; e.g. from theta = {theta[i]:.3f} rad, "
            f"theta_dot = {theta_dot[j]:.3f} rad/s the expected answer is {bool(expected[i, j])}, "
            f"yours {bool(got[i, j])}")


@answers("cartpole_course.basins.basin_of_attraction")
def basin_success(fn) -> None:
    """Check ``fn(policy, theta_grid, theta_dot_grid, params, force_limit, steps, hold_steps, tol)``
    -> bool array (m, k) against :func:`cartpole_course.basins.basin_of_attraction`."""
    ex = "5.3"
    hint = ("simulate every state [0, 0, theta_i, theta_dot_j] in one batch (np.meshgrid with "
            "indexing='ij', then cartpole_course.simulate with force_limit); a state succeeds if the "
            "cart never left the track and each of the last hold_steps + 1 states is within tol of "
            "the target, with the angle wrapped (cartpole_course.wrap_angle).")
    params, _, _, K = blog_setup()
    policy = linear_policy(K)
    wide = (np.linspace(-np.pi, np.pi, 21), np.linspace(-8.0, 8.0, 17))
    near = (np.linspace(-0.2, 0.2, 13), np.linspace(-1.0, 1.0, 11))
    cases = [("clamped to |F| <= 1 N on a 21 x 17 grid", wide, 1.0, 500, 50),
             ("without a limit on a 21 x 17 grid", wide, None, 500, 50),
             ("clamped to |F| <= 1 N, 13 x 11 grid near upright, 150 steps", near, 1.0, 150, 40)]
    for label, (th, om), limit, steps, hold in cases:
        got = call_student(fn, policy, th.copy(), om.copy(), params, limit, steps, hold, DEFAULT_TOL,
                           exercise=ex)
        expected = basin_of_attraction(policy, th, om, params, steps=steps, force_limit=limit,
                                       hold_steps=hold).success
        try:
            g = np.asarray(got)
        except (TypeError, ValueError):
            g = None
        if g is None or g.shape != expected.shape:
            shape = None if g is None else g.shape
            extra = (" Rows are theta, columns theta_dot: use indexing='ij'."
                     if shape == expected.shape[::-1] else "")
            raise CheckFailed(
                f"Exercise {ex}: the success grid {label} should have shape {expected.shape} "
                f"(len(theta_grid), len(theta_dot_grid)), got {shape}.{extra} Hint: {hint}"
            )
        if g.dtype != bool and not np.isin(g, (0, 1)).all():
            raise CheckFailed(f"Exercise {ex}: the success grid should hold True/False. Hint: {hint}")
        g = g.astype(bool)
        if not np.array_equal(g, expected):
            more = ""
            if (g & ~expected).any() and not (expected & ~g).any():
                more = (" Yours accepts states the reference rejects: check every one of the last "
                        "hold_steps + 1 states, not only the final one, and all four tolerances.")
            elif (expected & ~g).any() and not (g & ~expected).any():
                more = (" Yours rejects states the reference accepts: a pole that swings over and "
                        "balances ends near theta = ±2π; wrap the angle before comparing with tol.")
            raise CheckFailed(f"Exercise {ex}: the success grid {label} is not right: "
                              f"{_describe_mismatch(g, expected, th, om)}.{more} Hint: {hint}")
    return passed(ex, f"Your success grids match cartpole_course.basins.basin_of_attraction in "
                      f"{len(cases)} cases.")


# --------------------------------------------------------------------- 5.4
@functools.lru_cache(maxsize=None)
def recoverable_angle(force_limit: float, resolution: float = 0.0005, theta_max: float = 1.0) -> float:
    """Reference for Exercise 5.4: the edge of the clamped LQR's basin on the line x = ẋ = θ̇ = 0.

    The largest θ0 on a grid of spacing ``resolution`` such that every grid angle
    in [0, θ0] is a success of :func:`basin_of_attraction` (500 steps, held 50,
    default tolerances) for the blog's LQR clamped to ±``force_limit`` (N).
    """
    params, _, _, K = blog_setup()
    theta = np.arange(0.0, theta_max + resolution / 2, resolution)
    return basin_of_attraction(linear_policy(K), theta, [0.0], params, force_limit=force_limit).edge()


@answers("cartpole_course.basins.basin_of_attraction", "cartpole_course.checks.limits.recoverable_angle")
def largest_recoverable_angle(fn) -> None:
    """Check ``fn(policy, params, force_limit) -> theta (rad)`` at the force limits of
    :data:`ANGLE_LIMITS`, to within :data:`ANGLE_TOL`."""
    ex = "5.4"
    hint = ("start at x = x_dot = theta_dot = 0 and find the edge of the set of angles from which the "
            "clamped policy recovers (your basin_success from Exercise 5.3 on a fine 1-D grid of "
            f"angles, or bisection), to {ANGLE_TOL} rad or better. Below the edge every angle "
            "must recover.")
    params, _, _, K = blog_setup()
    policy = linear_policy(K)
    mg = params.total_mass * params.gravity
    rows = []
    for limit in ANGLE_LIMITS:
        got = call_student(fn, policy, params, limit, exercise=ex)
        try:
            g = float(np.asarray(got, dtype=float).reshape(()))
        except (TypeError, ValueError):
            raise CheckFailed(f"Exercise {ex}: the angle should be one number (rad), got {got!r}. "
                              f"Hint: {hint}") from None
        ref = recoverable_angle(limit)
        static = math.atan(limit / mg)
        if not abs(g - ref) <= ANGLE_TOL:
            this_hint = hint
            if abs(g - static) < ANGLE_TOL:
                this_hint = _then("that is the static bound atan(F / (M g)), where the largest force "
                                  "only just stops the pole from falling further. The clamped LQR "
                                  "recovers from less: its return swing carries the pole past upright, "
                                  "and the small force cannot stop it on the other side. Simulate.", hint)
            elif abs(abs(g) - ref) <= ANGLE_TOL and g < 0:
                this_hint = _then("give the positive angle (the problem is symmetric).", hint)
            elif g > ref:
                this_hint = _then("yours is too large: some angle between the edge and yours does not "
                                  "recover (further out successes can reappear, but they are not part "
                                  "of the connected region around upright).", hint)
            raise CheckFailed(
                f"Exercise {ex}: with |F| <= {limit:g} N the largest recoverable angle is not right.\n"
                f"  expected: {ref:.4f} rad (± {ANGLE_TOL})\n  got:      {g:.4f} rad\nHint: {this_hint}"
            )
        rows.append(f"{limit:g} N: {g:.3f} rad (static bound {static:.3f})")
    return passed(ex, "Your edges: " + "; ".join(rows) + ".")


# --------------------------------------------------------------------- 5.5
#: The specification of Exercise 5.5: the clamped LQR must recover from rest up to this angle (rad).
CLAMPED_SPEC = {"force_limit": 1.0, "min_edge": 0.080, "resolution": 0.0005, "theta_max": 0.2}


def clamped_edge(Q, R, spec=None) -> float:
    """The edge (rad) from rest of the blog robot's discrete LQR for the cost weights (Q, R), clamped.

    The design: ``dlqr_gain`` on the blog's Euler model, applied as ``a = K s``
    with the force clipped to ``spec["force_limit"]``; the edge is that of
    :func:`basin_of_attraction` on the line x = ẋ = θ̇ = 0 (500 steps, default
    tolerances), on a grid of ``spec["resolution"]`` rad.
    """
    spec = CLAMPED_SPEC if spec is None else spec
    params, Ts, Ta, _ = blog_setup()
    K = _lqr.dlqr_gain(Ts, Ta, Q, R)[0]
    theta = np.arange(0.0, spec["theta_max"] + spec["resolution"] / 2, spec["resolution"])
    return basin_of_attraction(linear_policy(K), theta, [0.0], params, force_limit=spec["force_limit"]).edge()


@answers()  # a design to a specification: the package holds no answer to it
def tuned_clamped_weights(fn) -> None:
    """Check ``fn() -> (Q, R)``: with |F| <= 1 N the design recovers from rest up to :data:`CLAMPED_SPEC`."""
    ex = "5.5"
    spec = CLAMPED_SPEC
    static = math.atan(spec["force_limit"] / (CartPoleParams.blog().total_mass * CartPoleParams.blog().gravity))
    hint = ("the blog's clamped LQR fails just past its edge because it swings the pole back through "
            "upright too fast, and one newton cannot stop it on the other side (the chapter's plot from "
            "the MPC's edge). Ask for a gentler, better damped return: change the weights one at a "
            "time and measure the edge with your Exercise 5.4.")
    got = call_student(fn, exercise=ex)
    if not isinstance(got, (tuple, list)) or len(got) != 2:
        raise CheckFailed(f"Exercise {ex}: return a pair (Q, R), got {type(got).__name__}. Hint: end with `return Q, R`.")
    Q, R = got
    try:
        edge = clamped_edge(Q, R)
    except (TypeError, ValueError) as exc:
        raise CheckFailed(f"Exercise {ex}: the weights cannot be used: {exc}. Hint: Q is a symmetric positive "
                          "semidefinite (4, 4) array and R a positive number, in cost form.") from None
    except Exception as exc:  # python-control's error for a design it cannot solve
        raise CheckFailed(f"Exercise {ex}: python-control could not solve the design: {exc}. Hint: {hint}") from None
    if edge < spec["min_edge"]:
        raise CheckFailed(f"Exercise {ex}: your clamped design recovers from rest only up to {edge:.4f} rad; the "
                          f"specification is {spec['min_edge']} rad (the static bound is {static:.4f} rad). "
                          f"Hint: {hint}")
    return passed(ex, f"Clamped to ±{spec['force_limit']:g} N your design recovers from rest up to {edge:.4f} rad, "
                      f"{edge / static:.2f} of the static bound.")


# --------------------------------------------------------------------- in-text exercise 5.A
@functools.lru_cache(maxsize=1)
def _lyapunov_reference() -> float:
    import control

    params, Ts, Ta, K = blog_setup()
    P = np.asarray(control.dlqr(Ts, Ta, -_BLOG_RS, np.array([[-_BLOG_RA]]))[1])
    est = lyapunov_region(linear_policy(K), P, params, force_limit=1.0, n_samples=200_000, seed=5)
    return math.sqrt(est.level / P[2, 2])


@answers()  # an answer typed into the chapter (a value): no package function to block
def lyapunov_angle(answer) -> None:
    """Check the largest angle from rest (rad) inside the clamped Lyapunov estimate (Exercise 5.A)."""
    ex = "5.A"
    hint = ("at rest only θ is non-zero, so V(s) = P[2, 2] θ²; the estimate is V < c with c the level of "
            "the clamped estimate (lyapunov_region with force_limit=1.0).")
    got = answer_number(answer, ex, "the angle (rad)", hint)
    ref = _lyapunov_reference()
    expect_close(got, ref, ex, "the largest angle at rest (rad)", hint, rtol=0.02,
                 traps=[(math.degrees(ref), "that looks like degrees: give the angle in radians. ")])
    return passed(ex, f"θ0 = {ref:.4f} rad: inside the static bound, as it must be (Ω_c is forward-invariant, "
                      "and from rest beyond that bound the pole keeps falling, out of Ω_c).")


# --------------------------------------------------------------------- 5.6 (the in-text exercise 5.A, graded)
def ellipsoid_angles(P, level) -> tuple[float, float]:
    r"""Reference for Exercise 5.6: how far the region :math:`s^\top P s \le c` leans.

    Returns ``(theta_rest, theta_widest)`` (rad): the largest :math:`|\theta|` at
    rest (:math:`x = \dot x = \dot\theta = 0`), :math:`\sqrt{c / P_{33}}`, and
    the largest :math:`|\theta|` anywhere in the region,
    :math:`\sqrt{c\,(P^{-1})_{33}}` (maximise :math:`e_3^\top s` subject to
    :math:`s^\top P s = c`).
    """
    P = np.asarray(P, dtype=float)
    return math.sqrt(level / P[2, 2]), math.sqrt(level * np.linalg.inv(P)[2, 2])


def _lyapunov_angle_cases():
    """``(label, P, level)``: the chapter's P with a few levels, and random positive definite P (seeded)."""
    import control

    _, Ts, Ta, _ = blog_setup()
    P_blog = np.asarray(control.dlqr(Ts, Ta, -_BLOG_RS, np.array([[-_BLOG_RA]]))[1])
    rng = np.random.default_rng(56)
    cases = [("the chapter's P with c = 1", P_blog, 1.0), ("the chapter's P with c = 0.3", P_blog, 0.3)]
    for i in range(3):
        M = rng.normal(size=(4, 4))
        cases.append((f"a random positive definite P ({i + 1})", M @ M.T + 0.2 * np.eye(4),
                      float(rng.uniform(0.05, 2.0))))
    return cases


@answers("cartpole_course.checks.limits.ellipsoid_angles")  # the package has no function that returns these angles
def lyapunov_angles(fn) -> None:
    """Check ``fn(P, level) -> (theta_rest, theta_widest)`` against :func:`ellipsoid_angles`, to 1e-8."""
    ex = "5.6"
    hint = ("at rest only theta is non-zero, so s^T P s = P[2, 2] theta^2 <= c. Away from rest the other "
            "components may be non-zero too: maximise theta = e_3^T s subject to s^T P s = c (a Lagrange "
            "multiplier, or the substitution s = P^(-1/2) u), which gives theta_max^2 = c (P^-1)[2, 2]. "
            "Index 2 is theta (the third component), in radians.")
    cases = _lyapunov_angle_cases()
    for label, P, level in cases:
        got = call_student(fn, P.copy(), level, exercise=ex)
        try:
            g = np.asarray(got, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            g = None
        if g is None or g.size != 2:
            raise CheckFailed(f"Exercise {ex}: return two angles (theta_rest, theta_widest) in rad, got {got!r}. "
                              f"Hint: {hint}")
        rest, widest = ellipsoid_angles(P, level)
        inv = np.linalg.inv(P)
        this_hint = hint
        close = lambda a, b: abs(a - b) <= 1e-8 * max(1.0, abs(b))  # noqa: E731
        if close(g[0], widest) and close(g[1], rest):
            this_hint = "the two angles are in the wrong order: first theta at rest, then the widest."
        elif close(g[0], level / P[2, 2]) or close(g[1], level * inv[2, 2]):
            this_hint = _then("V is quadratic in theta: take the square root.", hint)
        elif close(g[0], math.sqrt(level / P[3, 3])) or close(g[1], math.sqrt(level * inv[3, 3])):
            this_hint = _then("you used index 3, which is theta_dot.", hint)
        elif close(g[0], math.degrees(rest)):
            this_hint = "that looks like degrees: give the angles in radians."
        elif close(g[0], rest) and close(g[1], rest):
            this_hint = _then("the widest angle is not the one at rest: leaning further is possible while the "
                              "cart or the pole moves, because P couples theta with the other components.", hint)
        elif close(g[0], rest) and close(g[1], math.sqrt(level / np.linalg.eigvalsh(P)[0])):
            this_hint = _then("sqrt(c / lambda_min(P)) is the longest semi-axis of the ellipsoid, which points "
                              "in a mix of all four components; you need how far the ellipsoid reaches along "
                              "theta alone.", hint)
        elif close(g[0], rest) and close(g[1], math.sqrt(level / inv[2, 2])):
            this_hint = _then("the widest angle uses the inverse of P, multiplied by c, not divided.", hint)
        compare_arrays(g, [rest, widest], exercise=ex, what=f"(theta_rest, theta_widest) for {label}",
                       hint=this_hint, rtol=1e-8, atol=1e-12)
    return passed(ex, f"Your angles match sqrt(c / P[2, 2]) and sqrt(c (P^-1)[2, 2]) on {len(cases)} ellipsoids. The "
                      "widest is never smaller than the one at rest.")
