"""Checkers for the exercises of chapter 2, "Equations of motion".

Each checker calls the student's function through
:func:`~cartpole_course.checks._core.call_student`, compares the answer with the
package's own implementation (:func:`cartpole_course.step`,
:func:`cartpole_course.derivatives`) or with an exact sympy identity, and either
prints ``✓ Exercise 2.N passed.`` or raises :class:`CheckFailed`.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import sympy as sp

from ...params import CartPoleParams
from ...system import symbolic as sym
from ...system.physics import derivatives, step, step_unchecked
from ._answers import answer_number, answer_numbers, answer_value, expect_close
from ._core import CheckFailed, call_student, compare_arrays, passed
from ._block import answers

__all__ = [
    "euler_step",
    "pole_kinetic_energy",
    "cartpole_derivatives",
    "accelerations_from_lagrangian",
    "identify_integrators",
    "point_mass_factor",
    "fall_time_prediction",
    "integrator_ranking",
    "point_mass_accelerations",
]

INTEGRATOR_NAMES = ("euler", "semi-implicit", "rk4")


def _random_states(rng: np.random.Generator, n: int) -> np.ndarray:
    """States spread over a generous box (angles up to a full turn)."""
    lo = np.array([-2.4, -3.0, -np.pi, -6.0])
    return rng.uniform(lo, -lo, size=(n, 4))


def _as_expr(value, exercise: str, what: str):
    try:
        return sp.sympify(value)
    except (sp.SympifyError, TypeError):
        raise CheckFailed(
            f"Exercise {exercise}: {what} should be a sympy expression, got "
            f"{type(value).__name__}. Hint: build it from the sympy symbols you are given."
        ) from None


# --------------------------------------------------------------------- 2.1
@answers()  # step() needs the force, not the derivative: the package holds no answer
def euler_step(fn) -> str:
    """Check ``fn(state, state_dot, dt) -> next_state`` (one explicit Euler step)."""
    ex = "2.1"
    hint = ("one Euler step moves every component along its derivative: "
            "next = state + dt * state_dot, for a single state and for a batch alike.")
    rng = np.random.default_rng(21)
    params = CartPoleParams()  # integrator "euler": step = state + dt * derivatives
    states = _random_states(rng, 200)
    forces = rng.uniform(-10.0, 10.0, size=200)
    state_dots = derivatives(states, forces, params)
    # one state first (the shape a student tries first), then a batch
    got = call_student(fn, states[0].copy(), state_dots[0].copy(), params.dt, exercise=ex)
    compare_arrays(got, step(states[0], forces[0], params), exercise=ex,
                   what=f"the next state from {np.round(states[0], 3)}", hint=hint)
    got = call_student(fn, states.copy(), state_dots.copy(), params.dt, exercise=ex)
    compare_arrays(got, step(states, forces, params), exercise=ex,
                   what="the next states of a batch of shape (200, 4)", hint=hint)
    got = call_student(fn, states[:3].copy(), state_dots[:3].copy(), 0.1, exercise=ex)
    compare_arrays(got, states[:3] + 0.1 * state_dots[:3], exercise=ex,
                   what="the next states with dt = 0.1", hint="use the dt argument, not a fixed 0.02.")
    return passed(ex, "Your step matches cartpole_course.step (integrator='euler') on 200 states.")


# --------------------------------------------------------------------- 2.2
def _reference_pole_kinetic_energy() -> sp.Expr:
    """The package's pole energy: translation of the centre of mass plus rotation about it."""
    return sym.pole_translational_kinetic_energy() + sym.pole_rotational_kinetic_energy()


@answers(
    "cartpole_course.symbolic.pole_translational_kinetic_energy",
    "cartpole_course.symbolic.pole_rotational_kinetic_energy",
    "cartpole_course.symbolic.kinetic_energy",
    "cartpole_course.symbolic.lagrangian",
)
def pole_kinetic_energy(fn) -> str:
    """Check ``fn(x_dot, theta, theta_dot, m_p, ell) -> sympy expression``."""
    ex = "2.2"
    x_dot, theta, theta_dot, m_p, ell = sym.x_dot, sym.theta, sym.theta_dot, sym.m_p, sym.ell
    got = _as_expr(call_student(fn, x_dot, theta, theta_dot, m_p, ell, exercise=ex),
                   ex, "the kinetic energy")
    expected = _reference_pole_kinetic_energy()
    diff = sp.simplify(sp.expand(got - expected))
    if diff != 0:
        rotation = m_p * ell**2 * theta_dot**2 / 6
        if sp.simplify(diff + rotation) == 0:
            hint = ("you have the translation of the centre of mass but not the rotation "
                    "about it: add (1/2) I θ̇² with I = m_p (2ℓ)²/12 for a uniform rod of length 2ℓ.")
        elif sp.simplify(diff.subs(theta_dot, 0)) != 0:
            hint = ("with θ̇ = 0 the pole only slides with the cart, so its energy must be "
                    "m_p ẋ²/2; check the translational part.")
        else:
            hint = ("the centre of mass is at (x + ℓ sin θ, ℓ cos θ); differentiate it in time, "
                    "square and add, and remember the rotation about the centre of mass.")
        raise CheckFailed(
            f"Exercise {ex}: the kinetic energy is not right.\n"
            f"  expected: {sp.simplify(expected)}\n  got:      {sp.simplify(got)}\n"
            f"  difference (got - expected) simplifies to {diff}\nHint: {hint}"
        )
    return passed(ex, "Your expression equals the reference exactly (sympy.simplify of the difference is 0).")


# --------------------------------------------------------------------- 2.3
@answers(
    "cartpole_course.physics.derivatives",
    "cartpole_course.physics._derivatives",  # the private kernel behind it
    "cartpole_course.physics.step",
    "cartpole_course.physics.step_unchecked",
    "cartpole_course.linearization.linearize",  # its f0 is the derivative at the reference
    "cartpole_course.symbolic.gymnasium_closed_form",
    "cartpole_course.symbolic.equations_of_motion",
    "cartpole_course.symbolic.derive_equations_of_motion",
    "cartpole_course.symbolic.state_derivative",
)
def cartpole_derivatives(fn) -> str:
    """Check ``fn(state, force, params) -> state_dot`` against :func:`cartpole_course.derivatives`."""
    ex = "2.3"
    hint = ("ζ = (F + m_p ℓ θ̇² sin θ)/(m_c + m_p), θ̈ = (g sin θ − ζ cos θ) / "
            "(ℓ (4/3 − m_p cos²θ/(m_c + m_p))), ẍ = ζ − m_p ℓ θ̈ cos θ/(m_c + m_p); "
            "return [ẋ, ẍ, θ̇, θ̈] and index the state with state[..., i] so batches work.")
    rng = np.random.default_rng(23)
    for params, name in ((CartPoleParams(), "Gymnasium's parameters"),
                         (CartPoleParams.blog(), "the blog's parameters (ℓ = 1)"),
                         (CartPoleParams(mass_pole=0.7, gravity=3.7, length=0.3), "m_p = 0.7, g = 3.7, ℓ = 0.3")):
        state = _random_states(rng, 1)[0]
        force = float(rng.uniform(-10, 10))
        got = call_student(fn, state.copy(), force, params, exercise=ex)
        compare_arrays(got, derivatives(state, force, params), exercise=ex,
                       what=f"the derivative at state {np.round(state, 3)}, force {force:.3f}, with {name}",
                       hint=hint, rtol=1e-9, atol=1e-12)
        states = _random_states(rng, 500)
        forces = rng.uniform(-10, 10, size=500)
        got = call_student(fn, states.copy(), forces.copy(), params, exercise=ex)
        compare_arrays(got, derivatives(states, forces, params), exercise=ex,
                       what=f"the derivatives of a batch of shape (500, 4) with {name}",
                       hint=hint, rtol=1e-9, atol=1e-12)
    return passed(ex, "Your derivatives match cartpole_course.derivatives on 1503 random states and 3 parameter sets.")


# --------------------------------------------------------------------- 2.4
def _lagrangian_problem():
    """The package's Lagrangian, rewritten with x(t) and θ(t) as functions of time."""
    t = sp.symbols("t", real=True)
    x = sp.Function("x", real=True)(t)
    theta = sp.Function("theta", real=True)(t)
    as_functions = {sym.x_dot: x.diff(t), sym.theta_dot: theta.diff(t)}
    L = sym.lagrangian().subs(as_functions).subs({sym.x: x, sym.theta: theta})
    return t, x, theta, L


@answers(
    "cartpole_course.symbolic.euler_lagrange_equations",
    "cartpole_course.symbolic.equations_of_motion",
    "cartpole_course.symbolic.derive_equations_of_motion",
    "cartpole_course.symbolic.gymnasium_closed_form",
    "cartpole_course.symbolic.state_derivative",
)
def accelerations_from_lagrangian(fn) -> str:
    """Check ``fn(L, x, theta, F, t) -> (x_ddot, theta_ddot)`` against Gymnasium's closed form.

    ``x`` and ``theta`` are sympy functions of ``t``; the answers may contain
    them, their first derivatives, ``F`` and the parameters ``g, m_c, m_p, ell``
    (but no second derivatives). They are compared with
    :func:`cartpole_course.symbolic.gymnasium_closed_form` at 50 random points
    of state, force and parameters.
    """
    ex = "2.4"
    t, x, theta, L = _lagrangian_problem()
    hint = ("write the two Euler-Lagrange equations d/dt(∂L/∂q̇) − ∂L/∂q = F_q with F_x = F and "
            "F_θ = 0, then solve them together for the two second derivatives of x(t) and θ(t).")
    got = call_student(fn, L, x, theta, sym.F, t, exercise=ex)
    if not isinstance(got, (tuple, list)) or len(got) != 2:
        raise CheckFailed(f"Exercise {ex}: expected a pair (x_ddot, theta_ddot), got "
                          f"{type(got).__name__}. Hint: return x_ddot, theta_ddot")
    allowed = set(sym.STATE) | {sym.F} | set(sym.PARAMETERS)

    def plain(expr, what):
        expr = _as_expr(expr, ex, what)
        if expr.has(sp.Derivative(x, (t, 2))) or expr.has(sp.Derivative(theta, (t, 2))):
            raise CheckFailed(f"Exercise {ex}: {what} still contains a second derivative. "
                              f"Hint: solve the two equations together for both accelerations.")
        expr = expr.subs({x.diff(t): sym.x_dot, theta.diff(t): sym.theta_dot})
        expr = expr.subs({x: sym.x, theta: sym.theta})
        extra = expr.free_symbols - allowed
        if extra:
            raise CheckFailed(f"Exercise {ex}: {what} contains unexpected symbols {sorted(map(str, extra))}. "
                              f"Hint: use only the arguments you are given.")
        return expr

    rng = np.random.default_rng(24)
    states = _random_states(rng, 50)
    forces = rng.uniform(-10.0, 10.0, size=50)
    draws = rng.uniform([1.0, 0.3, 0.05, 0.2], [12.0, 3.0, 1.0, 2.0], size=(50, 4))
    param_sets = [CartPoleParams(gravity=a, mass_cart=b, mass_pole=c, length=d) for a, b, c, d in draws]
    for got_expr, expected, what in zip(got, sym.gymnasium_closed_form(), ("x_ddot", "theta_ddot")):
        f_got = sym.as_numpy_function(plain(got_expr, what))
        f_exp = sym.as_numpy_function(expected)
        values = np.array([f_got(s, f, p) for s, f, p in zip(states, forces, param_sets)])
        reference = np.array([f_exp(s, f, p) for s, f, p in zip(states, forces, param_sets)])
        compare_arrays(values[:5], reference[:5], exercise=ex,
                       what=f"{what} at 5 random states, forces and parameters", hint=hint, rtol=1e-8)
        compare_arrays(values, reference, exercise=ex,
                       what=f"{what} at 50 random states, forces and parameters", hint=hint, rtol=1e-8)
    return passed(ex, "Your accelerations equal Gymnasium's closed form at 50 random points.")


# --------------------------------------------------------------------- 2.5
def _energy_drift(simulator, seconds: float, dt: float) -> tuple:
    """(largest |ΔE| over the first 3 s, over the whole run) of an unforced run from 1°."""
    energy = sym.as_numpy_function(sym.kinetic_energy() + sym.potential_energy())
    params = CartPoleParams()
    n = int(round(seconds / dt))
    states = np.empty((n + 1, 4))
    states[0] = (0.0, 0.0, math.radians(1.0), 0.0)
    for k in range(n):
        states[k + 1] = simulator(states[k], 0.0)
    err = np.abs(energy(states, 0.0, params) - energy(states[0], 0.0, params))
    return float(err[: int(round(3.0 / dt)) + 1].max()), float(err.max())


@functools.lru_cache(maxsize=None)
def _reference_drift(seconds: float = 300.0) -> dict:
    params = CartPoleParams()
    return {name: _energy_drift(lambda s, f, p=params.replace(integrator=name): step(s, f, p), seconds, params.dt)
            for name in INTEGRATOR_NAMES}


def _mystery_simulators(order) -> dict:
    """Three unlabelled step functions ``simulator(state (4,), force) -> next state``."""
    params = CartPoleParams()
    # the kernel is bound here, so that blocking cartpole_course.step (the answer) leaves these working
    return {label: (lambda s, f, p=params.replace(integrator=name), _advance=step_unchecked:
                    _advance(np.array(s, dtype=np.float64), float(f), p))
            for label, name in zip("ABC", order)}


@answers("cartpole_course.physics.step", "cartpole_course.physics.step_unchecked")  # match by replaying
def identify_integrators(fn) -> None:
    """Check ``fn(simulators) -> {"A": name, "B": name, "C": name}``: which integrator is which.

    ``simulators`` maps the labels "A", "B", "C" to step functions
    ``(state (4,), force) -> next state`` of Gymnasium's cart-pole, each with a
    different one of ``"euler"``, ``"semi-implicit"`` and ``"rk4"``. The checker
    tries three orders (seeded), so the answer must come from the simulators.
    """
    ex = "2.5"
    hint = ("run each simulator for a few minutes of simulated time with no force from a small "
            "tilt, and watch the total energy: one integrator gains energy swing after swing, one "
            "keeps its error bounded but visible, one keeps it tiny.")
    rng = np.random.default_rng(25)
    orders = [tuple(rng.permutation(INTEGRATOR_NAMES)) for _ in range(3)]
    for order in orders:
        truth = dict(zip("ABC", order))
        got = call_student(fn, _mystery_simulators(order), exercise=ex)
        if not isinstance(got, dict) or set(got) != set("ABC"):
            raise CheckFailed(f"Exercise {ex}: return a dict with the keys 'A', 'B', 'C', got {got!r}. "
                              f"Hint: {hint}")
        names = {k: str(v).strip().lower() for k, v in got.items()}
        if set(names.values()) != set(INTEGRATOR_NAMES):
            raise CheckFailed(f"Exercise {ex}: each of {list(INTEGRATOR_NAMES)} should appear once, got "
                              f"{got!r}. Hint: {hint}")
        wrong = sorted(k for k in "ABC" if names[k] != truth[k])
        if wrong:
            raise CheckFailed(
                f"Exercise {ex}: simulators {', '.join(wrong)} are not what you said (you said "
                f"{ {k: names[k] for k in wrong} }). Hint: {hint} Euler and semi-implicit Euler look "
                "alike over one swing; only a long run separates them."
            )
    return passed(ex, f"You identified the three integrators in {len(orders)} different orders.")


# --------------------------------------------------------------------- in-text exercises
@answers()  # an answer typed into the chapter (a value): no package function to block
def point_mass_factor(answer) -> None:
    """Check the number that replaces 4/3 in θ̈ when the pole is a point mass (Exercise 2.A)."""
    ex = "2.A"
    hint = ("the 4/3 is the rod's moment of inertia about the hinge in units of m_p ℓ²; "
            "what is a point mass's moment of inertia about the hinge in those units?")
    got = answer_number(answer, ex, "the factor", hint)
    expect_close(got, 1.0, ex, "the factor", hint, rtol=1e-6,
                 traps=[(4 / 3, "4/3 belongs to the rod, whose rotation about its own centre adds m_p ℓ²/3; ")])
    return passed(ex, "A point mass has I_pivot = m_p ℓ², so the 4/3 becomes 1.")


def _gym_lambda() -> float:
    p = CartPoleParams()
    return math.sqrt(p.gravity / (p.length * (4 / 3 - p.mass_pole / p.total_mass)))


@answers()  # an answer typed into the chapter (a value): no package function to block
def fall_time_prediction(answer) -> None:
    """Check ``(lam, t12)``: the growth rate (1/s) and the predicted time from 1° to 12° (s) (Exercise 2.B)."""
    ex = "2.B"
    hint = ("linearise θ̈ at the top with F = 0: θ̈ = λ²θ with λ² = g / (ℓ (4/3 − m_p/(m_c + m_p))); "
            "from rest the solution is θ0 cosh(λt), not θ0 exp(λt).")
    lam_got, t_got = answer_numbers(answer, 2, ex, "(lam, t12)", hint)
    lam = _gym_lambda()
    t12 = math.acosh(12.0) / lam
    expect_close(lam_got, lam, ex, "λ (1/s) for Gymnasium's pole", hint)
    expect_close(t_got, t12, ex, "λ is right, but the time to 12° (s)", hint,
                 traps=[(math.log(12.0) / lam, "you used exp(λt); starting at rest, θ(t) = θ0 cosh(λt). ")])
    return passed(ex, f"λ = {lam:.3f} 1/s, and from rest the pole needs arccosh(12)/λ = {t12:.3f} s.")


@answers()  # an answer typed into the chapter (a value): no package function to block
def integrator_ranking(answer) -> None:
    """Check a ranking of the integrators by energy conservation over five minutes, best first (Exercise 2.C)."""
    ex = "2.C"
    hint = ("simulate 300 s with no force from a 1° tilt with each integrator and compare the "
            "largest |E − E(0)| of each run; best means smallest.")
    got = answer_value(answer, ex)
    try:
        names = [str(n).strip().lower() for n in got]
    except TypeError:
        raise CheckFailed(f"Exercise {ex}: give a list of the three names, got {got!r}. Hint: {hint}") from None
    if sorted(names) != sorted(INTEGRATOR_NAMES):
        raise CheckFailed(f"Exercise {ex}: the list should hold {list(INTEGRATOR_NAMES)}, once each, in your "
                          f"order; got {got!r}. Hint: {hint}")
    drift = _reference_drift()
    expected = sorted(INTEGRATOR_NAMES, key=lambda n: drift[n][1])
    if names != expected:
        raise CheckFailed(f"Exercise {ex}: the ranking {names} is not right. Hint: {hint}")
    return passed(ex, "Over five minutes: " + ", ".join(f"{n} {drift[n][1]:.1e} J" for n in expected) + ".")


# --------------------------------------------------------------------- 2.6 (in-text Exercise 2.A, graded)
@functools.lru_cache(maxsize=None)
def _point_mass_equations():
    """(x_ddot, theta_ddot) of a cart carrying a point mass m_p at distance ℓ on a massless rod, derived now.

    The Lagrangian is the package's with the pole's rotation about its own centre left out
    (a point has no such rotation); the Euler-Lagrange equations are solved by sympy.
    """
    x_dd, th_dd = sp.symbols("x_ddot theta_ddot", real=True)
    L = sym.cart_kinetic_energy() + sym.pole_translational_kinetic_energy() - sym.potential_energy()
    q, q_dot, q_ddot = (sym.x, sym.theta), (sym.x_dot, sym.theta_dot), (x_dd, th_dd)

    def d_dt(expr):
        return sum(expr.diff(a) * b for a, b in zip(q + q_dot, q_dot + q_ddot))

    equations = [d_dt(L.diff(v)) - L.diff(c) - force for c, v, force in zip(q, q_dot, (sym.F, 0))]
    solution = sp.solve(equations, q_ddot, dict=True)[0]
    return tuple(sym.as_numpy_function(sp.simplify(solution[a])) for a in q_ddot)


def point_mass_truth(state, force, params):
    """``(x_ddot, theta_ddot)`` (m/s², rad/s²) of the point-mass cart-pole: the checker's own answer to 2.6."""
    return tuple(np.broadcast_to(f(state, force, params), np.shape(state)[:-1]).astype(float)
                 for f in _point_mass_equations())


def _rod_accelerations(state, force, params):
    d = derivatives(state, force, params)
    return d[..., 1], d[..., 3]


def _fixed_pivot_theta_ddot(state, force, params):
    return params.gravity * np.sin(np.asarray(state)[..., 2]) / params.length


@answers("cartpole_course.checks.eom.point_mass_truth")  # the package models only the rod
def point_mass_accelerations(fn) -> None:
    """Check ``fn(state, force, params) -> (x_ddot, theta_ddot)`` for a point-mass pole (Exercise 2.6).

    The pole's mass ``params.mass_pole`` sits in a point at ``params.length`` from
    the hinge, on a massless rod. Compared with the checker's own derivation
    (:func:`point_mass_truth`, solved by sympy at check time) at one state and a
    batch of 300 for each of three parameter sets, to a relative tolerance of 1e-9.
    """
    ex = "2.6"
    hint = ("Write the Lagrangian again: the cart's ½ m_c ẋ², the point's ½ m_p |v|² with the point at "
            "(x + ℓ sin θ, ℓ cos θ), minus m_p g ℓ cos θ. There is no ½ I_cm θ̇² term, because a point has "
            "no rotation about itself. Solve the two Euler-Lagrange equations for ẍ and θ̈, or follow what "
            "changes in Gymnasium's closed form when the moment of inertia about the hinge changes.")
    rng = np.random.default_rng(26)
    for params, name in ((CartPoleParams(), "Gymnasium's parameters"),
                         (CartPoleParams.blog(), "the blog's parameters (ℓ = 1)"),
                         (CartPoleParams(mass_pole=0.8, mass_cart=0.6, gravity=3.7, length=0.3),
                          "m_c = 0.6, m_p = 0.8, g = 3.7, ℓ = 0.3")):
        single = _random_states(rng, 1)[0], float(rng.uniform(-10.0, 10.0))
        batch = _random_states(rng, 300), rng.uniform(-10.0, 10.0, size=300)
        for (state, force), what in ((single, f"at state {np.round(single[0], 3)}, force {single[1]:.3f}"),
                                     (batch, "for a batch of shape (300, 4)")):
            got = call_student(fn, state.copy(), np.copy(force), params, exercise=ex)
            if not isinstance(got, (tuple, list)) or len(got) != 2:
                raise CheckFailed(f"Exercise {ex}: expected a pair (x_ddot, theta_ddot), got "
                                  f"{type(got).__name__}. Hint: end with `return x_ddot, theta_ddot`.")
            x_dd, th_dd = point_mass_truth(state, force, params)
            rod_x_dd, rod_th_dd = _rod_accelerations(state, force, params)
            try:
                got_th = np.broadcast_to(np.asarray(got[1], dtype=float), th_dd.shape)
            except (TypeError, ValueError):
                got_th = None  # compare_arrays names the shape or type
            if got_th is not None and not np.allclose(got_th, th_dd, rtol=1e-9, atol=1e-12):
                if np.allclose(got_th, rod_th_dd, rtol=1e-9, atol=1e-12):
                    extra = ("this θ̈ is the uniform rod's: its 4/3 is the rod's moment of inertia about the "
                             "hinge in units of m_p ℓ², and a point mass has a different one. ")
                elif np.allclose(got_th, _fixed_pivot_theta_ddot(state, force, params), rtol=1e-9, atol=1e-12):
                    extra = ("this θ̈ is a pendulum on a fixed hinge: the cart recoils when the pole swings and "
                             "is pushed by F, so ẍ enters the θ equation. ")
                else:
                    extra = ""
                compare_arrays(got[1], th_dd, exercise=ex, what=f"θ̈ {what} with {name}", hint=extra + hint,
                               rtol=1e-9, atol=1e-12)
            compare_arrays(got[1], th_dd, exercise=ex, what=f"θ̈ {what} with {name}", hint=hint,
                           rtol=1e-9, atol=1e-12)
            x_hint = ("θ̈ is right. ẍ follows from the Euler-Lagrange equation of x, (m_c + m_p) ẍ + m_p ℓ (θ̈ cos θ − θ̇² sin θ) = F; "
                      "put your θ̈ into it.")
            try:
                rod_x = np.allclose(np.asarray(got[0], dtype=float), rod_x_dd, rtol=1e-9, atol=1e-12)
            except (TypeError, ValueError):
                rod_x = False
            if rod_x:
                x_hint = "this ẍ is the rod's: it uses the rod's θ̈, not yours. " + x_hint
            compare_arrays(got[0], x_dd, exercise=ex, what=f"ẍ {what} with {name}", hint=x_hint,
                           rtol=1e-9, atol=1e-12)
    return passed(ex, "Your point-mass accelerations match the checker's derivation at 903 states and 3 parameter "
                      "sets.")
