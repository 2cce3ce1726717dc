"""Checkers for the exercises of chapter 6, "Swing-up by search".

Each checker calls the student's function through
:func:`~cartpole_course.checks._core.call_student`, compares the answer with
the package (:func:`cartpole_course.search.search_reward`,
:func:`cartpole_course.energy.pendulum_energy`,
:func:`cartpole_course.search.reference_gains`) or runs the student's design on
the nonlinear cart-pole, and either prints ``✓ Exercise 6.N passed.`` or raises
:class:`CheckFailed` with what was expected and a hint.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from ...control import lqr as _lqr
from ...control.energy import energy_shaping_policy, pendulum_energy
from ...params import CartPoleParams
from ...control.pfl import collocated_force as _collocated_force
from ...system.physics import derivatives
from ...control.search import X_MAX, reference_gains
from ...control.search import search_reward as _search_reward
from ...control.metrics import upright_time
from ...system.simulate import simulate, wrap_angle
from ._core import CheckFailed, call_student, compare_arrays, passed
from ._block import answers

__all__ = ["search_reward", "pole_energy", "affine_gain", "tuned_energy_gains", "swing_up_time",
           "collocated_force", "differing_forces"]
# reference_swing_up_time is public in this module (the tests call it) but not a checker of a notebook

#: The specification of Exercise 6.4 (also printed by the checker).
ENERGY_SPEC = {
    "state0": (0.0, 0.0, math.pi, 0.0),  # hanging at rest
    "steps": 1000,                       # 20 s at dt = 0.02 s
    "force_limit": 1.0,                  # |F| <= 1 N
    "tol": 0.05,                         # upright: |theta| < tol (rad) ...
    "max_hold_time": 10.0,               # ... from this time (s) on, to the end
    "max_abs_x": 0.3,                    # the cart never further than this from the centre (m)
}

#: Exercise 6.5: the 13th reference the checker adds. The time it must give is computed at check time
#: (:func:`reference_swing_up_time`), on the student's machine: a search is an argmax, and a near-tie
#: between two sequences can go either way on another CPU. This case is well conditioned: every decision
#: of the run wins by at least 5.9e-8 in reward (rounding is ~1e-15), and references moved by 1e-9 give
#: the same run (tests/test_checks_swingup.py shows both). Other references, such as [0, 0, -pi/4, 0],
#: decide by near-ties of ~1e-16 and so give different times on different CPUs.
SWING_UP_CASE = {
    "extra_reference": (0.5, 0.0, 0.0, 0.0),
    "n_macros": 25,
    "tol": 0.05,
}

_REFERENCE_TIMES: dict = {}


def reference_swing_up_time(extra_reference=None) -> float:
    """The package's answer to Exercise 6.5 on this machine: the upright-from time (s) of the search swing-up.

    With ``extra_reference`` None, the blog's 12 references alone; else those and the extra one. The
    time is the first of the final stretch with ``|wrap_angle(theta)| < tol`` up to the end of the run
    (``inf`` if it does not end upright). Cached per process (a run takes a few seconds).
    """
    from ...control import search

    key = None if extra_reference is None else tuple(float(v) for v in extra_reference)
    if key not in _REFERENCE_TIMES:
        params = CartPoleParams.blog()
        refs = search.reference_states()
        if key is not None:
            refs = np.vstack([refs, np.asarray(key, dtype=float)])
        gains = reference_gains(params, refs)
        run = search.swing_up(np.array([0.0, 0.0, math.pi, 0.0]), SWING_UP_CASE["n_macros"], params, gains, refs)
        _REFERENCE_TIMES[key] = float(upright_time(run.times, run.states, SWING_UP_CASE["tol"]))
    return _REFERENCE_TIMES[key]

_BLOG_RS = np.diag([-5.0, -1.0, -5.0, -1.0])


def _matches(got, expected, rtol=1e-6, atol=1e-9) -> bool:
    try:
        g = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return False
    e = np.asarray(expected, dtype=float)
    return g.shape == e.shape and bool(np.allclose(g, e, rtol=rtol, atol=atol))


def _diagnose(got, expected, variants, exercise: str, what: str):
    """Raise a targeted CheckFailed if ``got`` is wrong and equals one of the known wrong ``variants``.

    A variant that happens to equal ``expected`` for this case is skipped.
    """
    if _matches(got, expected):
        return
    for wrong, message in variants:
        if _matches(got, wrong) and not _matches(wrong, expected):
            raise CheckFailed(f"Exercise {exercise}: {what} is not right. Hint: {message}")


# --------------------------------------------------------------------- 6.1
def _reward_cases():
    rng = np.random.default_rng(61)
    special = np.array([
        [0.0, 0.0, 0.0, 0.0],        # centre, upright: the largest reward
        [0.0, 0.0, math.pi, 0.0],    # hanging
        [X_MAX, 0.3, 0.0, 0.0],      # exactly at the edge: still in bounds
        [-X_MAX, 0.0, 1.0, 0.0],
        [X_MAX + 0.01, 0.0, 0.0, 0.0],   # just off the track
        [-7.0, 1.0, 2.0, -1.0],
        [1.0, -2.0, 2 * math.pi, 3.0],   # a full turn: the same as upright
    ])
    batch = rng.uniform([-6.5, -3, -2 * math.pi, -5], [6.5, 3, 2 * math.pi, 5], size=(5, 7, 4))
    return [("the special states below", special, X_MAX), ("a batch of shape (5, 7, 4)", batch, X_MAX),
            ("one state of shape (4,)", np.array([0.5, 0.0, 0.2, 0.0]), X_MAX),
            ("a batch with x_max = 2.4", batch[0], 2.4)]


@answers("cartpole_course.search.search_reward",
         "cartpole_course.rewards.blog_ac_reward",  # the actor-critic blog's reward is the same formula
         "cartpole_course.rewards.get_reward")
def search_reward(fn) -> None:
    """Check ``fn(states, x_max) -> rewards`` against :func:`cartpole_course.search.search_reward`."""
    ex = "6.1"
    hint = ("R = (x_max^2 - x^2) / 100 + 1 + cos(theta) where |x| <= x_max, and 0 elsewhere; work on "
            "the whole array at once (states[..., 0], states[..., 2], np.where) and return one reward "
            "per state, of shape states.shape[:-1].")
    for label, states, x_max in _reward_cases():
        got = call_student(fn, states.copy(), x_max, exercise=ex)
        expected = _search_reward(states, x_max)
        x, th = states[..., 0], states[..., 2]
        inside = (x_max**2 - x**2) / 100.0 + 1.0 + np.cos(th)
        what = f"the reward for {label}"
        _diagnose(got, expected, [
            (inside, "you never give 0 off the track. Where |x| > x_max the reward is 0."),
            (np.where(np.abs(x) < x_max, inside, 0.0),
             "x = ±x_max is still on the track (the blog's x ∈ [−x_max, x_max]): use <=, not <."),
            (np.where(np.abs(x) <= x_max, (x_max**2 - x**2) + 1.0 + np.cos(th), 0.0),
             "the position term is divided by 100 in the blog's reward."),
            (np.where(np.abs(x) <= x_max, (x_max**2 - x**2) / 100.0 + 1.0 - np.cos(th), 0.0),
             "θ = 0 is upright in this course, and upright should earn the most: 1 + cos θ."),
        ], ex, what)
        try:
            shape = np.shape(np.asarray(got, dtype=float))
        except (TypeError, ValueError):
            shape = None
        if shape is not None and shape != expected.shape and np.size(got) == expected.size:
            raise CheckFailed(
                f"Exercise {ex}: {what} has shape {shape}, expected {expected.shape} (one reward per "
                f"state). Hint: do not flatten the batch; index with states[..., 0] and states[..., 2]."
            )
        compare_arrays(got, expected, exercise=ex, what=what, hint=hint, rtol=1e-9, atol=1e-12)
    passed(ex, "Your reward matches cartpole_course.search.search_reward on single states and batches.")


# --------------------------------------------------------------------- 6.2
@answers("cartpole_course.energy.pendulum_energy")
def pole_energy(fn) -> None:
    """Check ``fn(states, params) -> E`` against :func:`cartpole_course.energy.pendulum_energy`."""
    ex = "6.2"
    hint = ("E = 1/2 J theta_dot^2 + m g l (cos(theta) - 1) with J = 4/3 m l^2 (a rod whose centre is "
            "l = params.length from the pivot), m = params.mass_pole; 0 upright at rest, -2 m g l "
            "hanging at rest. Work on the whole batch: states[..., 2] and states[..., 3].")
    rng = np.random.default_rng(62)
    special = np.array([[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, math.pi, 0.0], [1.0, 2.0, 0.0, 1.5],
                        [0.0, 0.0, math.pi / 2, -2.0], [-1.0, 0.5, 2 * math.pi, 0.0]])
    cases = [("CartPoleParams.blog()", CartPoleParams.blog(), special),
             ("CartPoleParams.blog()", CartPoleParams.blog(), rng.normal(scale=[1, 1, 3, 4], size=(3, 2, 4))),
             ("CartPoleParams()", CartPoleParams(), rng.normal(scale=[1, 1, 3, 4], size=(6, 4))),
             ("CartPoleParams(mass_pole=0.3)", CartPoleParams(mass_pole=0.3), special[3])]
    for label, params, states in cases:
        got = call_student(fn, states.copy(), params, exercise=ex)
        expected = pendulum_energy(states, params)
        m, ell, g = params.mass_pole, params.length, params.gravity
        th, om = states[..., 2], states[..., 3]
        what = f"the energy for states of shape {states.shape} with {label}"
        _diagnose(got, expected, [
            (0.5 * m * ell**2 * om**2 + m * g * ell * (np.cos(th) - 1.0),
             "that is a point mass at distance l. Gymnasium's pole is a uniform rod with its centre l "
             "from the pivot, so J = 4/3 m l^2 about the pivot."),
            (0.5 * 4.0 / 3.0 * m * ell**2 * om**2 + m * g * ell * (np.cos(th) + 1.0),
             "measure the energy relative to the upright at rest: 0 there and -2 m g l hanging "
             "(use cos(theta) - 1)."),
            (0.5 * 4.0 / 3.0 * m * ell**2 * om**2 - m * g * ell * (np.cos(th) - 1.0),
             "theta = 0 is upright, where the potential energy is largest: m g l (cos(theta) - 1)."),
            (0.5 * 4.0 / 3.0 * m * (2 * ell) ** 2 * om**2 + m * g * 2 * ell * (np.cos(th) - 1.0),
             "params.length is already the pivot-to-centre distance l (half the pole), not the full "
             "pole length."),
        ], ex, what)
        compare_arrays(got, expected, exercise=ex, what=what, hint=hint, rtol=1e-9, atol=1e-12)
    passed(ex, "Your energy matches cartpole_course.energy.pendulum_energy for three robots.")


# --------------------------------------------------------------------- 6.3
# not linearize nor finite_horizon_lqr: the exercise hands them out, and neither calls these
@answers("cartpole_course.search.reference_gains", "cartpole_course.lqr.affine_discrete_system",
         "cartpole_course.lqr.augment_affine", "cartpole_course.lqr.discretize_euler")
def affine_gain(fn) -> None:
    """Check ``fn(params, state_ref, horizon) -> K (5,)`` against :func:`cartpole_course.search.reference_gains`."""
    ex = "6.3"
    hint = ("build Ts = [[I + dt J_s, dt (f0 - J_s s_ref)], [0, 1]] and Ta = [[dt J_a], [0]] from "
            "linearize(params, state_ref) (Euler, absolute state [s; 1]); then run the Riccati "
            "recursion for `horizon` steps with Rs = diag(-5, -1, -5, -1, 0), Ra = -1 "
            "(lqr.finite_horizon_lqr does that) and return the gain, 5 numbers.")
    blog = CartPoleParams.blog()
    cases = [
        ("the blog's example s_ref = [1.0, 0.3, 0.5, 0.7]", blog, np.array([1.0, 0.3, 0.5, 0.7]), 1000),
        ("a 13th reference [0, 0, -pi/4, 0]", blog, np.array([0.0, 0.0, -math.pi / 4, 0.0]), 1000),
        ("the hanging reference [0, 0, pi, 0]", blog, np.array([0.0, 0.0, math.pi, 0.0]), 1000),
        ("a moving reference on Gymnasium's cart-pole, horizon 300", CartPoleParams(),
         np.array([0.5, -0.2, 2.0, 1.0]), 300),
        ("the blog's example with horizon 1", blog, np.array([1.0, 0.3, 0.5, 0.7]), 1),
    ]
    first = None
    for label, params, ref, horizon in cases:
        got = call_student(fn, params, ref.copy(), horizon, exercise=ex)
        expected = reference_gains(params, [ref], horizon=horizon)[0]
        try:
            arr = np.asarray(got, dtype=float)
        except (TypeError, ValueError):
            arr = None
        if arr is not None and arr.size == 5:
            got = arr.reshape(5)  # (5,) or (1, 5) are both fine
        what = f"the gain for {label}"
        deviation = reference_gains(params, [ref], horizon=horizon, coordinates="deviation")[0]
        _diagnose(got, expected, [
            (deviation, "you built the affine column from f0 alone, the system in deviation coordinates "
                        "[s - s_ref; 1]. The blog's gain (and this exercise) uses the absolute state [s; 1], "
                        "whose affine column is dt (f0 - J_s s_ref)."),
            (-expected, "it has the opposite sign. This course uses the reward form a = K s "
                        "(Rs, Ra negative), not python-control's u = -K x."),
        ], ex, what)
        if arr is not None and arr.size == 5 and np.allclose(arr.reshape(5)[:4], expected[:4], rtol=1e-6) \
                and not np.allclose(arr.reshape(5)[4], expected[4], rtol=1e-6, atol=1e-9):
            raise CheckFailed(
                f"Exercise {ex}: {what}: the first four entries are right but the constant (5th) is not.\n"
                f"  expected: {expected[4]:.6g}\n  got:      {arr.reshape(5)[4]:.6g}\n"
                "Hint: only the affine column of Ts changes the 5th entry. It is dt (f0 - J_s s_ref), with "
                "the time step, and the 5th diagonal entry of Ts is 1."
            )
        compare_arrays(got, expected, exercise=ex, what=what, hint=hint, rtol=1e-6, atol=1e-9)
        if first is None:
            first = expected
    with np.printoptions(precision=4, suppress=True):
        passed(ex, f"Your gains match cartpole_course.search.reference_gains. For the blog's example you get "
                   f"K = {first} (the blog prints [2.080, 3.971, 44.59, 17.50, 2.589]).")


# --------------------------------------------------------------------- 6.4
def evaluate_energy_gains(k_energy, k_position, k_velocity):
    """(upright-from time (s), max |x| (m), left the track) of the design, under :data:`ENERGY_SPEC`.

    Gymnasium's cart-pole (:class:`CartPoleParams`, ±2.4 m track), the force
    clipped to ±1 N, the upright LQR gain of the blog's weights as the balancer.
    """
    spec = ENERGY_SPEC
    params = CartPoleParams()
    Ts, Ta = _lqr.upright_discrete_system(params)
    K = _lqr.finite_horizon_lqr(Ts, Ta, _BLOG_RS, -1.0, 1000)[0]
    policy = energy_shaping_policy(params, k_energy=k_energy, lqr_gain=K, force_limit=spec["force_limit"],
                                   k_position=k_position, k_velocity=k_velocity)
    r = simulate(policy, np.array(spec["state0"]), spec["steps"], params, force_limit=spec["force_limit"])
    return (float(upright_time(r.times, r.states, spec["tol"])), float(np.abs(r.states[:, 0]).max()),
            bool(r.left_track))


@answers()  # a design exercise: the package holds no answer to it
def tuned_energy_gains(fn) -> None:
    """Check ``fn() -> {"k_energy": ..., "k_position": ..., "k_velocity": ...}`` against :data:`ENERGY_SPEC`."""
    ex = "6.4"
    spec = ENERGY_SPEC
    task = (f"from hanging at rest, with |F| <= {spec['force_limit']:g} N on Gymnasium's cart-pole, the pole "
            f"must be upright (|theta| < {spec['tol']}) from {spec['max_hold_time']:g} s on (or sooner) to the "
            f"end of {spec['steps'] * 0.02:g} s, and the cart must stay within {spec['max_abs_x']} m of the centre.")
    got = call_student(fn, exercise=ex)
    keys = ("k_energy", "k_position", "k_velocity")
    if not isinstance(got, dict) or set(got) != set(keys):
        raise CheckFailed(
            f"Exercise {ex}: return a dict with exactly the keys {list(keys)}, got "
            f"{sorted(got) if isinstance(got, dict) else type(got).__name__}. "
            "Hint: return {'k_energy': ..., 'k_position': ..., 'k_velocity': ...}."
        )
    values = {}
    for k in keys:
        v = got[k]
        ok = isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v) \
            and (v > 0 if k == "k_energy" else v >= 0)
        if not ok:
            raise CheckFailed(
                f"Exercise {ex}: these gains cannot be used: {k} = {v!r}. Hint: k_energy must be a number "
                "> 0 and the cart gains k_position, k_velocity numbers >= 0."
            )
        values[k] = float(v)
    t_up, max_x, left = evaluate_energy_gains(**values)
    shown = ", ".join(f"{k} = {v:g}" for k, v in values.items())
    if left or not math.isfinite(t_up) or t_up > spec["max_hold_time"]:
        where = ("the cart left the ±2.4 m track" if left else
                 "the pole is not upright at the end" if not math.isfinite(t_up) else
                 f"the pole is upright only from {t_up:.2f} s on")
        raise CheckFailed(
            f"Exercise {ex}: with {shown}, {where}: too slow or unstable. The task: {task}\n"
            "Hint: a large k_energy asks for more than 1 N most of the time and overshoots the energy; "
            "the catch then fails. Try values of k_energy between 0.1 and 1, and watch max |x| too."
        )
    if max_x > spec["max_abs_x"]:
        raise CheckFailed(
            f"Exercise {ex}: with {shown}, the pole is up from {t_up:.2f} s, but the cart goes "
            f"{max_x:.2f} m from the centre (at most {spec['max_abs_x']} m allowed). The task: {task}\n"
            "Hint: the cart drifts while the energy law pumps; a gentler k_energy, or stiffer cart gains "
            "k_position, k_velocity, keep it nearer x = 0."
        )
    passed(ex, f"With {shown} the pole is upright from {t_up:.2f} s and the cart stays within {max_x:.2f} m.")


# --------------------------------------------------------------------- 6.5
@answers("cartpole_course.metrics.upright_time")
def swing_up_time(fn) -> None:
    """Check ``fn(extra_reference) -> float``: the swing-up's upright-from time with 13 references."""
    ex = "6.5"
    case = SWING_UP_CASE
    extra = np.array(case["extra_reference"])
    hint = ("stack the blog's 12 references (search.reference_states()) with the new one, compute the 13 "
            "gains (search.reference_gains(params, references)), run search.swing_up(np.array([0, 0, pi, 0]), "
            f"{case['n_macros']}, params, gains, references) on CartPoleParams.blog(), and return the first time "
            f"from which |wrap_angle(theta)| < {case['tol']} holds up to the end of the run (inf if it does "
            "not end upright).")
    got = call_student(fn, extra.copy(), exercise=ex)
    try:
        value = float(np.asarray(got, dtype=float).reshape(()))
    except (TypeError, ValueError):
        raise CheckFailed(f"Exercise {ex}: return one number (a time in s), got {got!r}. Hint: {hint}") from None
    where = f"with the extra reference {list(case['extra_reference'])}"
    expected = reference_swing_up_time(case["extra_reference"])  # computed now, on this machine
    if math.isclose(value, expected, abs_tol=1e-9):
        twelve = reference_swing_up_time(None)
        change = ("the same as" if twelve == expected else "faster than" if expected < twelve else "slower than")
        return passed(ex, f"{where.capitalize()} the pole is upright from {value:.2f} s, {change} "
                          f"{twelve:.2f} s with the blog's 12.")
    twelve = reference_swing_up_time(None)
    if math.isclose(value, twelve, abs_tol=1e-9):
        raise CheckFailed(
            f"Exercise {ex}: the time {where} is not right: {value:.2f} s is the time with the blog's 12 "
            f"references alone. Hint: pass the 13 references and their 13 gains to search.swing_up; "
            "without `references` it uses the 12."
        )
    if math.isinf(value):
        raise CheckFailed(
            f"Exercise {ex}: you found that the run does not end upright {where}, but it does. "
            "Hint: the pole may come up at theta = 2 pi, not 0: wrap the angle with wrap_angle before "
            "comparing it with the tolerance."
        )
    raise CheckFailed(
        f"Exercise {ex}: the time {where} is not right.\n  expected: {expected:.2f} s\n"
        f"  got:      {value:.2f} s\nHint: {hint} (The time is that of the first state of the final "
        "upright stretch, not the first time the pole passes upright.)"
    )


# --------------------------------------------------------------------- 6.6
# the dynamics are affine in the force, so any evaluation of them at two forces answers it too
@answers("cartpole_course.pfl.collocated_force", "cartpole_course.pfl.affine_in_force",
         "cartpole_course.physics.derivatives", "cartpole_course.physics._derivatives", "cartpole_course.physics.step",
         "cartpole_course.physics.step_unchecked", "cartpole_course.linearization.linearize",
         "cartpole_course.symbolic.gymnasium_closed_form", "cartpole_course.symbolic.equations_of_motion",
         "cartpole_course.symbolic.state_derivative")
def collocated_force(fn) -> None:
    """Check ``fn(states, u, params) -> forces``: the force that makes the cart accelerate at ``u`` exactly.

    Compared with :func:`cartpole_course.pfl.collocated_force` and with the
    acceleration it produces in :func:`cartpole_course.derivatives`, on 500
    random states and three sets of parameters.
    """
    ex = "6.6"
    hint = ("write the cart's and the pole's equations with both accelerations (M ẍ + m_p ℓ cos θ θ̈ − "
            "m_p ℓ θ̇² sin θ = F and (4/3) ℓ θ̈ = g sin θ − ẍ cos θ), put ẍ = u into the second, "
            "and substitute the θ̈ you get into the first.")
    rng = np.random.default_rng(66)
    for params, name in ((CartPoleParams.blog(), "the blog's robot"), (CartPoleParams(), "Gymnasium's cart-pole"),
                         (CartPoleParams(mass_pole=0.8, length=0.3), "m_p = 0.8, ℓ = 0.3")):
        states = rng.uniform([-2.0, -2.0, -np.pi, -5.0], [2.0, 2.0, np.pi, 5.0], size=(500, 4))
        u = rng.uniform(-3.0, 3.0, size=500)
        got = call_student(fn, states.copy(), u.copy(), params, exercise=ex)
        expected = _collocated_force(states, u, params)
        try:
            g = np.asarray(got, dtype=float)
            if g.shape == expected.shape and np.allclose(g, params.total_mass * u):
                hint = ("F = M u would be right if the pole were not there; the pole pushes back on "
                        "the cart. " + hint)
            elif g.shape == expected.shape and np.allclose(
                    g, expected + params.polemass_length * states[:, 3] ** 2 * np.sin(states[:, 2])):
                hint = "you are missing the centrifugal term m_p ℓ θ̇² sin θ. " + hint
        except (TypeError, ValueError):
            pass
        compare_arrays(got, expected, exercise=ex, what=f"the forces for {name}", hint=hint, rtol=1e-9, atol=1e-9)
        achieved = derivatives(states, np.asarray(got, dtype=float), params)[:, 1]
        compare_arrays(achieved, u, exercise=ex, what=f"the cart acceleration your forces give ({name})",
                       hint=hint, rtol=1e-8, atol=1e-8)
    return passed(ex, "Your forces make ẍ = u exactly on 1500 random states: the cart is now a double integrator.")


# --------------------------------------------------------------------- 6.7 (the in-text exercise 6.A, graded)
def differing_interval(K, reference, force_limit) -> tuple[float, float]:
    r"""Reference for Exercise 6.7: where two clipped controllers with the same gain differ.

    Controller 2 applies :math:`\mathrm{clip}(u)` with :math:`u = K s`; a
    controller with the same gain about ``reference`` applies
    :math:`\mathrm{clip}(u - d)` with :math:`d = K s_r`. Both clip to the same
    side when :math:`u \ge \max(F, F + d)` or :math:`u \le \min(-F, d - F)`, so
    (for :math:`d \ne 0`) they differ exactly on the open interval
    ``(min(-F, d - F), max(F, d + F))`` of :math:`u` (N).
    """
    d = float(np.asarray(K, dtype=float).reshape(4) @ np.asarray(reference, dtype=float).reshape(4))
    F = float(force_limit)
    return min(-F, d - F), max(F, d + F)


def _interval_cases():
    """``(label, K, reference, force_limit)``: the blog's upright gain with a few references, and a random gain."""
    K_up = reference_gains(CartPoleParams.blog(), np.zeros((1, 4)))[0, :4]
    rng = np.random.default_rng(67)
    K_random = rng.normal(scale=[1.0, 2.0, 20.0, 5.0])
    cases = [(K_up, [0.0, 1.0, 0.0, 0.0], 1.0), (K_up, [0.0, -1.0, 0.0, 0.0], 1.0), (K_up, [0.5, 0.0, 0.0, 0.0], 1.0),
             (K_up, [0.0, 0.2, 0.0, 0.0], 2.5), (K_random, [0.3, -0.4, 0.0, 0.0], 1.5)]
    out = []
    for K, ref, F in cases:
        gain = "the blog's upright gain" if K is K_up else "a random gain"
        out.append((f"{gain}, reference {ref}, |F| <= {F:g} N", K, np.array(ref), F))
    return out


@answers("cartpole_course.checks.swingup.differing_interval")  # no package function computes this interval
def differing_forces(fn) -> None:
    """Check ``fn(K, reference, force_limit) -> (lo, hi)`` against :func:`differing_interval`, to 1e-9 N."""
    ex = "6.7"
    hint = ("write the new controller's force in terms of controller 2's unclipped force u = K s: "
            "K (s - s_r) = u - d with d = K s_r, a constant. The clipped forces agree where both are "
            "saturated on the same side: u >= F and u - d >= F, or u <= -F and u - d <= -F. Everywhere between, "
            "they differ. Return (lo, hi) with lo < hi.")
    cases = _interval_cases()
    for label, K, ref, F in cases:
        got = call_student(fn, K.copy(), ref.copy(), F, exercise=ex)
        try:
            g = np.asarray(got, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            g = None
        if g is None or g.size != 2:
            raise CheckFailed(f"Exercise {ex}: return two numbers (lo, hi) in N, got {got!r}. Hint: {hint}")
        lo, hi = differing_interval(K, ref, F)
        d = float(K @ ref)

        def near(a, b):
            return bool(np.allclose(g, [a, b], rtol=1e-9, atol=1e-9))

        this_hint = hint
        if not np.all(np.isfinite(g)):
            this_hint = ("with a limit the forces agree wherever both controllers are saturated on the same "
                         "side, so the interval is finite. " + hint)
        elif near(hi, lo):
            this_hint = "return the ends in the order (lo, hi), with lo < hi."
        elif near(-F, F):
            this_hint = ("(-F, F) is where controller 2 itself is not saturated. The new controller is "
                         "saturated on a shifted interval, and the forces also differ where only one of "
                         "the two is saturated. " + hint)
        elif near(min(-F, -d - F), max(F, F - d)):
            this_hint = ("the shift has the wrong sign: the new force is K (s - s_r) = u - K s_r, so it "
                         "reaches +F only when u >= F + K s_r. " + hint)
        elif near(d - F, d + F):
            this_hint = ("(d - F, d + F) is where the new controller is not saturated; the forces also differ "
                         "where only controller 2 is unsaturated, or where the two saturate on opposite "
                         "sides. " + hint)
        compare_arrays(g, [lo, hi], exercise=ex, what=f"the interval of u = K s (N) for {label}",
                       hint=this_hint, rtol=1e-9, atol=1e-9)
    label, K, ref, F = cases[0]
    lo, hi = differing_interval(K, ref, F)
    return passed(ex, f"For the blog's upright gain and the reference [0, 1, 0, 0] with |F| <= 1 N the two "
                      f"controllers differ only while controller 2's unclipped force is in ({lo:.2f}, {hi:.2f}) N. "
                      "Outside it they apply the same force, tie, and the tie goes to the lower index.")
