"""Checkers for the exercises of chapter 7, "LQR-trees".

Each checker calls the student's function through
:func:`~cartpole_course.checks._core.call_student`, compares the answer with
the package (:func:`cartpole_course.lqr.riccati_step`,
:meth:`cartpole_course.lqr_trees.LQRTree.select`,
:func:`cartpole_course.lqr_trees_build.shrunk_levels`) or with a simulation of the
chapter's stored tree, and either prints ``✓ Exercise 7.N passed.`` or raises
:class:`CheckFailed` with what was expected and a hint.
"""

from __future__ import annotations

import numpy as np

from ...control import lqr as _lqr
from ...lqr_trees import LQRTree, quadratic_forms
from ...lqr_trees.build import TreeRun, shrunk_levels
from ...params import CartPoleParams
from ...system.simulate import simulate, wrap_angle
from ._block import answers
from ._core import CheckFailed, call_student, compare_arrays, passed
from ._first import judge_first

__all__ = ["tvlqr_step", "select_node", "shrink_levels", "predict_tree", "predict_more_points"]

#: Exercise 7.4: the six starts [x, x_dot, theta, theta_dot] whose outcome the student predicts.
PREDICTION_STATES = np.array([
    [0.0, 0.0, 0.78, 2.12],
    [0.0, 0.0, -3.07, -1.83],
    [0.0, 0.0, -1.24, 3.32],
    [0.0, 0.0, -0.2, 5.16],
    [0.0, 0.0, 2.46, -4.73],
    [0.0, 0.0, 1.84, -7.0],
])
#: Basin test of Exercise 7.4: 10 s (the actuator-limits chapter's test), the tolerances for the last second.
PREDICTION_STEPS = 500


def _as_float_array(got):
    try:
        return np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return None


# --------------------------------------------------------------------- 7.1
def _tvlqr_cases():
    rng = np.random.default_rng(71)
    p = CartPoleParams.blog()
    from ...lqr_trees.plan import euler_jacobians

    Ad, Bd = euler_jacobians(p, np.array([[0.2, -0.3, 2.5, 1.0], [0.0, 0.0, 0.0, 0.0]]), np.array([0.4, 0.0]))
    cases = []
    for i, (A, B) in enumerate(zip(Ad, Bd)):
        M = rng.normal(size=(4, 4))
        S_next = M @ M.T + np.eye(4)
        cases.append((f"case {i + 1}", S_next, A, B.reshape(4, 1), np.diag([1.0, 1.0, 10.0, 1.0]), 10.0))
    cases.append(("a scalar-like case with R = 0.5", np.eye(4) * 3.0, np.eye(4) + 0.02 * np.eye(4, k=1),
                  np.array([[0.0], [0.02], [0.0], [-0.01]]), np.eye(4), 0.5))
    return cases


@answers("cartpole_course.lqr.riccati_step", "cartpole_course.lqr._riccati_step",  # and its private helper
         "cartpole_course.lqr.finite_horizon_lqr", "cartpole_course.lqr.dlqr_gain",
         "cartpole_course.lqr_trees_tvlqr.tvlqr", "cartpole_course.lqr_trees_tvlqr.goal_lqr")
def tvlqr_step(fn) -> None:
    """Check ``fn(S_next, A, B, Q, R) -> (K, S)`` against one step of :func:`cartpole_course.lqr.riccati_step`."""
    ex = "7.1"
    hint = ("cost form: with S' = S_next, K = -(R + B^T S' B)^{-1} B^T S' A is the gain in this course's "
            "convention (a = K z), and S = Q + A^T S' A + A^T S' B K (symmetric). Return K with shape (4,) "
            "or (1, 4) and S with shape (4, 4).")
    for label, S_next, A, B, Q, R in _tvlqr_cases():
        got = call_student(fn, S_next.copy(), A.copy(), B.copy(), Q.copy(), R, exercise=ex)
        if not isinstance(got, (tuple, list)) or len(got) != 2:
            raise CheckFailed(f"Exercise {ex}: return two things, (K, S); got {type(got).__name__}. Hint: {hint}")
        K_exp, V = _lqr.riccati_step(-S_next, A, B, -Q, -R)
        K_exp, S_exp = K_exp.reshape(4), -V
        K_got = _as_float_array(got[0])
        if K_got is not None and K_got.size == 4:
            K_got = K_got.reshape(4)
            if np.allclose(K_got, -K_exp, rtol=1e-6):
                raise CheckFailed(f"Exercise {ex}: the gain for {label} has the wrong sign. Hint: this course "
                                  "uses a = K z; python-control's u = -K x gives the opposite sign.")
            BSB = (B.T @ S_next @ B).item()
            if np.allclose(K_got, K_exp * (R + BSB) / R, rtol=1e-6):
                raise CheckFailed(f"Exercise {ex}: the gain for {label} is not right. Hint: divide by "
                                  "R + B^T S' B, not by R alone: the next step's cost also depends on a.")
        compare_arrays(K_got if K_got is not None and K_got.size == 4 else got[0], K_exp, exercise=ex,
                       what=f"K for {label}", hint=hint)
        S_got = _as_float_array(got[1])
        if S_got is not None and S_got.shape == (4, 4) and np.allclose(S_got, Q + A.T @ S_next @ A, rtol=1e-6):
            raise CheckFailed(f"Exercise {ex}: S for {label} is not right. Hint: the control lowers the "
                              "cost-to-go: add the term A^T S' B K (it is negative semidefinite).")
        compare_arrays(got[1], S_exp, exercise=ex, what=f"S for {label}", hint=hint)
    passed(ex, "One backward step of the time-varying LQR, as lqr.riccati_step computes it.")


# --------------------------------------------------------------------- 7.2
def _select_cases():
    S_wide = np.diag([0.01, 0.01, 400.0, 1.0])      # tolerant in x, strict in theta
    S_round = np.eye(4)
    xs = np.array([[1.0, 0.0, 0.1, 0.0], [0.0, 0.0, 0.5, 0.0], [0.0, 0.0, 3.1, 0.0]])
    Ss = np.array([S_wide, S_round, S_round])
    rhos = np.array([5.0, 0.5, 1.0])
    return [
        # Euclidean-nearest is node 1 (distance 0.4), but node 0's metric says 1.0 m in x is cheap
        ("a state 1 m from node 0 in x but right on its angle", np.array([0.0, 0.0, 0.1, 0.0]), xs, Ss, rhos),
        ("a state near -pi: the angle wraps to node 2", np.array([0.0, 0.0, -3.1, 0.2]), xs, Ss, rhos),
        ("a state in no funnel: smallest V / rho", np.array([0.0, 0.0, 1.6, 0.0]), xs, Ss,
         np.array([5.0, 0.5, 2.0])),
        ("a state in two funnels: the smaller V wins", np.array([0.5, 0.0, 0.45, 0.0]), xs, Ss, np.array([50, 3, 1.0])),
    ]


@answers("cartpole_course.lqr_trees.LQRTree.select", "cartpole_course.lqr_trees.LQRTree.contains",
         "cartpole_course.lqr_trees.quadratic_forms")
def select_node(fn) -> None:
    """Check ``fn(state, xs, Ss, rhos) -> int`` against :meth:`cartpole_course.lqr_trees.LQRTree.select`."""
    ex = "7.2"
    hint = ("compute V_j = d^T S_j d with d = state - xs[j] and the angle difference wrapped into "
            "(-pi, pi]; among the nodes with V_j <= rhos[j] take the smallest V_j; if there is none, take "
            "the smallest V_j / rhos[j]. The Euclidean distance ignores how each funnel is shaped.")
    for label, s, xs, Ss, rhos in _select_cases():
        got = call_student(fn, s.copy(), xs.copy(), Ss.copy(), rhos.copy(), exercise=ex)
        V = quadratic_forms(s[None], xs, Ss)[0]
        inside = V <= rhos
        expected = int(np.argmin(np.where(inside, V, np.inf))) if inside.any() else int(np.argmin(V / rhos))
        try:
            got_i = int(got)
        except (TypeError, ValueError):
            raise CheckFailed(f"Exercise {ex}: return one node index (an int), got {got!r}. Hint: {hint}") from None
        if got_i == expected:
            continue
        d = s - xs
        euclid = int(np.argmin(np.sum(d**2, axis=1)))
        d_nowrap = np.einsum("ni,nij,nj->n", d, Ss, d)
        if not inside.any() and got_i == int(np.argmin(V)):
            why = "no funnel contains the state: compare V_j / rho_j, how far outside each funnel it is."
        elif got_i == euclid:
            why = "that is the Euclidean-nearest node. Measure with each node's own S_j."
        elif inside.any() and got_i == int(np.argmin(np.where(inside, V / rhos, np.inf))):
            why = "inside funnels, take the smallest V_j itself (the closest in cost-to-go), not V_j / rho_j."
        elif got_i == int(np.argmin(d_nowrap)):
            why = "wrap the angle difference: theta = -3.1 and 3.1 rad are 0.08 rad apart."
        else:
            why = hint
        raise CheckFailed(f"Exercise {ex}: for {label} expected node {expected}, got {got_i}. Hint: {why}")
    passed(ex, "Your rule picks the node the tree's policy picks, also where the Euclidean distance would not.")


# --------------------------------------------------------------------- 7.3
def _shrink_case():
    rho = np.array([120.0, 40.0, 30.0, 25.0])
    nodes = np.array([[2, 1, 0], [3, -1, 0], [-1, 2, 0], [1, 3, 0]])      # (steps, rollouts)
    values = np.array([[20.0, 35.0, 200.0], [10.0, np.inf, 150.0], [np.inf, 12.0, 90.0], [8.0, 28.0, 60.0]])
    left = np.array([True, False, False])
    success = np.array([False, False, True])
    entry = np.array([0, 0, 0])
    return rho, nodes, values, left, success, entry


@answers("cartpole_course.lqr_trees_build.shrunk_levels", "cartpole_course.lqr_trees_build.falsify")
def shrink_levels(fn) -> None:
    """Check ``fn(rho, nodes, values, left, success, entry_step) -> new rho`` against
    :func:`cartpole_course.lqr_trees_build.shrunk_levels`."""
    ex = "7.3"
    hint = ("for every rollout that failed: if it left the track, each (node, V) it visited is a failing "
            "state, so rho[node] <- min(rho[node], 0.99 V); if it only ran out of time, only its first "
            "visit (the step it entered the tree) counts. Successful rollouts change nothing; node -1 means "
            "no entry node. Do not modify the input array.")
    rho, nodes, values, left, success, entry = _shrink_case()
    given = rho.copy()
    got = call_student(fn, given, nodes.copy(), values.copy(), left.copy(), success.copy(), entry.copy(),
                       exercise=ex)
    if not np.array_equal(given, rho):
        raise CheckFailed(f"Exercise {ex}: your function changed its input rho. Hint: work on a copy "
                          "(rho.copy()) and return the new levels.")
    run = TreeRun(nodes.shape[1], nodes.shape[0] - 1)
    run.visit_node[:], run.visit_value[:] = nodes, values
    run.left[:], run.success[:], run.entry_step[:] = left, success, entry
    expected = shrunk_levels(rho, run, margin=0.99)
    arr = _as_float_array(got)
    if arr is not None and arr.shape == expected.shape and not np.allclose(arr, expected):
        every = rho.copy()
        fail = ~success
        np.minimum.at(every, nodes[:, fail][nodes[:, fail] >= 0], 0.99 * values[:, fail][nodes[:, fail] >= 0])
        if np.allclose(arr, every):
            raise CheckFailed(f"Exercise {ex}: the levels are not right. Hint: the rollout that ran out of "
                              "time proves only its first state wrong: a state further along its path would "
                              "have had a fresh time budget.")
        with_success = rho.copy()
        np.minimum.at(with_success, nodes[nodes >= 0], 0.99 * values[nodes >= 0])
        if np.allclose(arr, with_success):
            raise CheckFailed(f"Exercise {ex}: the levels are not right. Hint: a rollout that reached the "
                              "goal proves nothing wrong; only failed rollouts shrink funnels.")
    compare_arrays(got, expected, exercise=ex, what="the new levels rho", hint=hint)
    passed(ex, f"New levels {np.round(expected, 2).tolist()}: only failed rollouts shrink, and only where they prove it.")


# --------------------------------------------------------------------- 7.4
_TRUTH = {}


def prediction_truth(tree: LQRTree | None = None) -> np.ndarray:
    """Whether the chapter's stored tree brings each of :data:`PREDICTION_STATES` up in 10 s (simulated)."""
    key = "stored" if tree is None else id(tree)
    if key not in _TRUTH:
        if tree is None:
            from ..._results import load_results

            tree = LQRTree.load(load_results("lqr_trees").file("tree.npz"))
        roll = simulate(tree.policy, PREDICTION_STATES, PREDICTION_STEPS, tree.params, force_limit=tree.force_limit)
        tail = roll.states[-51:].copy()
        tail[..., 2] = wrap_angle(tail[..., 2])
        ok = ~roll.left_track & np.all(np.abs(tail) <= np.array([0.1, 0.1, 0.05, 0.1]), axis=(0, -1))
        _TRUTH[key] = ok
    return _TRUTH[key]


# a prediction read off the picture: block what would compute it instead of reading it
@answers("cartpole_course.checks.lqr_trees.prediction_truth", "cartpole_course.lqr_trees.LQRTree.contains",
         "cartpole_course.lqr_trees.LQRTree.select", "cartpole_course.lqr_trees.TreePolicy.__call__",
         "cartpole_course.basins.basin_of_attraction")
def predict_tree(fn) -> None:
    """Check ``fn() -> 6 booleans``: which of :data:`PREDICTION_STATES` the stored tree brings up in 10 s.

    At least five of the six must be right (the exercise says so). Below that,
    every answer gets the same message: it names no start, no expected outcome
    and no count, so that flipping one answer and resubmitting locates nothing.
    The message says how to read the picture and where the chapter measures
    the same test.
    """
    ex = "7.4"
    n = len(PREDICTION_STATES)
    got = call_student(fn, exercise=ex)
    try:
        pred = np.asarray([bool(v) for v in got])
    except TypeError:
        raise CheckFailed(f"Exercise {ex}: return a list of {n} booleans, got {got!r}. "
                          "Hint: one True/False per state, in the order given.") from None
    if pred.shape != (n,):
        raise CheckFailed(f"Exercise {ex}: return {n} booleans, got {pred.size}. Hint: one "
                          "per state, in the order given.")
    pred = np.asarray(judge_first(ex, pred.tolist()), dtype=bool)  # a prediction counts on its first answer
    truth = prediction_truth()
    wrong = np.flatnonzero(pred != truth)
    if wrong.size > 1:
        raise CheckFailed(
            f"Exercise {ex}: your predictions do not match what the stored tree does closely enough (at least "
            f"{n - 1} of the {n} must be right). The check does not say which starts are off, nor how many: read "
            "the picture again rather than flipping answers. Hint: what decides a start is the time-to-go of "
            "the entry node it joins, the nearest one in the (theta, theta_dot) plane, with the angle "
            "difference wrapped into (-pi, pi] (theta = pi and -pi are the same hanging pole). Read that "
            "node's colour. The test allows 10 s, of which the last second must already be upright, so the "
            "tree must get there in about 9 s. A start near upright but spinning fast has to swing round "
            "first, and a start between branches joins whichever node is nearest, not the colour you would "
            "like. The chapter measures the same 10 s test on the whole grid: compare your reading with the "
            "tree's 10 s basin map in 'How much of the grid does the tree bring up?'.")
    detail = "all right" if wrong.size == 0 else f"state {int(wrong[0]) + 1} was wrong"
    passed(ex, f"{detail}; the tree brings up states {[int(i) + 1 for i in np.flatnonzero(truth)]}.")


# --------------------------------------------------------------------- 7.5 (the in-text exercise 7.A, graded)
#: Exercise 7.5: report 003's variant with many control points spread over its whole grid (rad/s reading),
#: against the origin's gain alone, on a coarse copy of the chapter's grid. "grows"/"shrinks" means that the share
#: of grid states whose (theta, theta_dot) comes within eps of the origin changes by more than ``threshold`` of
#: itself (a quarter). Measured on one machine (not used by the check): 25 of the 441 states with the origin
#: alone, 5 with the spread points; other seeds of the points give 1 to 14.
MORE_POINTS_CASE = {"n_points": 200, "seed": 1, "theta": (-np.pi / 2, np.pi / 2), "theta_dot": (-100.0, 100.0),
                    "grid": 21, "steps": 500, "eps": 0.01, "threshold": 0.25}
MORE_POINTS_LABELS = ("grows", "about the same", "shrinks")
_MORE_POINTS = {}


def more_points_shares() -> tuple[float, float]:
    """``(share with the origin's gain alone, share with the spread points)`` of Exercise 7.5, simulated."""
    if "shares" not in _MORE_POINTS:
        from ...lqr_trees.variant import NearestPointPolicy, control_points, convergence_step, point_gains

        c = MORE_POINTS_CASE
        params = CartPoleParams(x_threshold=1e6)     # the variant's unbounded track, Gymnasium's robot
        th, om = np.linspace(*c["theta"], c["grid"]), np.linspace(*c["theta_dot"], c["grid"])
        T, O = np.meshgrid(th, om, indexing="ij")
        s0 = np.stack([0 * T, 0 * T, T, O], axis=-1)
        pts = control_points(c["n_points"], c["seed"], c["theta"], c["theta_dot"])   # the origin first
        gains = point_gains(params, pts)
        shares = []
        for p, k in ((pts[:1], gains[:1]), (pts, gains)):
            with np.errstate(over="ignore", invalid="ignore"):
                roll = simulate(NearestPointPolicy(p, k), s0, c["steps"], params)
                shares.append(float(np.mean(convergence_step(roll.states, c["eps"], components=(2, 3)) >= 0)))
        _MORE_POINTS["shares"] = tuple(shares)
    return _MORE_POINTS["shares"]


def more_points_truth() -> str:
    """The label of Exercise 7.5: "grows", "about the same" or "shrinks" (see :data:`MORE_POINTS_CASE`)."""
    base, spread = more_points_shares()
    limit = MORE_POINTS_CASE["threshold"] * base
    return "grows" if spread > base + limit else "shrinks" if spread < base - limit else "about the same"


# a prediction from the chapter's measurements: block what would simulate it instead
@answers("cartpole_course.checks.lqr_trees.more_points_truth", "cartpole_course.checks.lqr_trees.more_points_shares",
         "cartpole_course.lqr_trees_variant.NearestPointPolicy.__call__",
         "cartpole_course.lqr_trees_variant.convergence_step")
def predict_more_points(fn) -> None:
    """Check ``fn() -> label``: what spreading report 003's control points over its grid does to its basin.

    Every wrong label gets the same message, which names neither the right
    label nor the measured shares.
    """
    from ._answers import answer_word

    ex = "7.5"
    got = answer_word(fn, ex, MORE_POINTS_LABELS, "your prediction",
                      f"return one of {list(MORE_POINTS_LABELS)}, as a string.")
    first = str(judge_first(ex, got))   # a prediction counts on its first answer
    truth = more_points_truth()
    if first != truth:
        raise CheckFailed(
            f"Exercise {ex}: your prediction does not match what the simulation of the variant finds. The check "
            "does not say more: reason from the chapter's measurements rather than trying another label. Hint: "
            "sort the new points into two kinds. For a point near the origin, how different is its gain from the "
            "origin's (measurement 1)? For a point far out, what state does its controller drive the robot "
            "towards when its gain is applied to the state itself (measurement 2), and did anything check that "
            "it hands the state on to a controller that reaches the goal (measurement 3)? Then compare with what "
            "the chapter measured for its near and wide sets, which already differ in spread.")
    base, spread = more_points_shares()
    passed(ex, f"With the origin's gain alone {100 * base:.1f} % of the {MORE_POINTS_CASE['grid']}² grid states "
               f"come within eps in (theta, theta_dot), with {MORE_POINTS_CASE['n_points']} spread points "
               f"{100 * spread:.1f} %: {truth}.")
