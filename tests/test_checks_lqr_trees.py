"""The checkers of chapter 7 (LQR-trees) pass a correct answer, fail a wrong one helpfully, and spot a stub."""

import numpy as np
import pytest
from checker_contract import checker_contract, one_message_for_every_wrong_answer, stub  # noqa: F401

from cartpole_course import checks
from cartpole_course.checks import CheckFailed
from cartpole_course.checks import lqr_trees as tree_checks


# ------------------------------------------------------------ correct answers
def tvlqr_step_ok(S_next, A, B, Q, R):
    b = B.reshape(4)
    K = -(b @ S_next @ A) / (R + b @ S_next @ b)
    S = Q + A.T @ S_next @ A + np.outer(A.T @ S_next @ b, K)
    return K, 0.5 * (S + S.T)


def _V(state, xs, Ss):
    d = state - xs
    d[:, 2] = (d[:, 2] + np.pi) % (2 * np.pi) - np.pi
    return np.einsum("ni,nij,nj->n", d, Ss, d)


def select_node_ok(state, xs, Ss, rhos):
    V = _V(state, xs, Ss)
    inside = V <= rhos
    return int(np.argmin(np.where(inside, V, np.inf))) if inside.any() else int(np.argmin(V / rhos))


def shrink_levels_ok(rho, nodes, values, left, success, entry_step):
    new = rho.copy()
    for r in np.flatnonzero(~success):
        for t in range(nodes.shape[0]):
            j = nodes[t, r]
            if j >= 0 and (left[r] or t == entry_step[r]):
                new[j] = min(new[j], 0.99 * values[t, r])
    return new


def _picture():
    """The exercise's picture: entry nodes (theta wrapped, theta_dot) and their time-to-go (s)."""
    from cartpole_course.studies import load_results
    from cartpole_course.lqr_trees import LQRTree

    tree = LQRTree.load(load_results("lqr_trees").file("tree.npz"))
    e = np.flatnonzero(tree.entry)
    return (tree.x[e, 2] + np.pi) % (2 * np.pi) - np.pi, tree.x[e, 3], tree.ttg[e] * tree.params.dt


PICTURE = _picture()
TRUTH = list(tree_checks.prediction_truth())     # computed here, outside any student function


def predict_tree_ok():
    # read the picture: the nearest node's time-to-go, at most 9 s (the last second must be upright)
    th, om, sec = PICTURE
    out = []
    for s in tree_checks.PREDICTION_STATES:
        d = ((s[2] - th + np.pi) % (2 * np.pi) - np.pi) ** 2 + (s[3] - om) ** 2
        out.append(bool(sec[np.argmin(d)] <= 9.0))
    return out


# --------------------------------------------------------------- wrong answers
def tvlqr_step_python_control_sign(S_next, A, B, Q, R):
    K, S = tvlqr_step_ok(S_next, A, B, Q, R)
    return -K, S


def tvlqr_step_divide_by_R(S_next, A, B, Q, R):
    b = B.reshape(4)
    K = -(b @ S_next @ A) / R
    return K, Q + A.T @ S_next @ A + np.outer(A.T @ S_next @ b, K)


def tvlqr_step_no_control_term(S_next, A, B, Q, R):
    K, _ = tvlqr_step_ok(S_next, A, B, Q, R)
    return K, Q + A.T @ S_next @ A


def select_node_euclidean(state, xs, Ss, rhos):
    return int(np.argmin(np.sum((state - xs) ** 2, axis=1)))


def select_node_no_wrap(state, xs, Ss, rhos):
    d = state - xs
    V = np.einsum("ni,nij,nj->n", d, Ss, d)
    inside = V <= rhos
    return int(np.argmin(np.where(inside, V, np.inf))) if inside.any() else int(np.argmin(V / rhos))


def select_node_ignore_rho(state, xs, Ss, rhos):
    return int(np.argmin(_V(state, xs, Ss)))


def shrink_levels_every_visit(rho, nodes, values, left, success, entry_step):
    return shrink_levels_ok(rho, nodes, values, np.ones_like(left), success, entry_step)


def shrink_levels_successes_too(rho, nodes, values, left, success, entry_step):
    return shrink_levels_ok(rho, nodes, values, np.ones_like(left), np.zeros_like(success), entry_step)


def shrink_levels_in_place(rho, nodes, values, left, success, entry_step):
    new = shrink_levels_ok(rho, nodes, values, left, success, entry_step)
    rho[:] = new
    return rho


def predict_tree_two_wrong():
    return [not TRUTH[0], not TRUTH[1]] + TRUTH[2:]


def predict_tree_inverted():
    return [not v for v in TRUTH]


def predict_more_points_ok():
    # measurement 1: near points change nothing; 2 and 3: far points' gains aim elsewhere and are never tested
    return "shrinks"


def predict_more_points_grows():
    return "grows"


def predict_more_points_same():
    return "about the same"


CASES = [
    ("tvlqr_step", "7.1", tvlqr_step_ok,
     [(tvlqr_step_python_control_sign, "wrong sign"), (tvlqr_step_divide_by_R, "R + B^T S' B"),
      (tvlqr_step_no_control_term, "A^T S' B K")]),
    ("select_node", "7.2", select_node_ok,
     [(select_node_euclidean, "Euclidean"), (select_node_no_wrap, "wrap"), (select_node_ignore_rho, "V_j / rho_j")]),
    ("shrink_levels", "7.3", shrink_levels_ok,
     [(shrink_levels_every_visit, "fresh time budget"), (shrink_levels_successes_too, "proves nothing wrong"),
      (shrink_levels_in_place, "changed its input")]),
    ("predict_tree", "7.4", predict_tree_ok,
     [(predict_tree_inverted, "at least 5 of the 6 must be right"), (predict_tree_two_wrong, "does not say which")]),
    ("predict_more_points", "7.5", predict_more_points_ok,
     [(predict_more_points_grows, "does not say more"), (predict_more_points_same, "measurement 2")]),
]

globals().update(checker_contract(tree_checks, CASES))


def test_prediction_states_are_not_all_alike():
    truth = tree_checks.prediction_truth()
    assert 2 <= truth.sum() <= len(truth) - 2    # a real prediction, not "always yes"


def test_wrong_return_types_fail_readably():
    with pytest.raises(CheckFailed, match=r"\(K, S\)"):
        checks.tvlqr_step(lambda S, A, B, Q, R: np.zeros(4))
    with pytest.raises(CheckFailed, match="one node index"):
        checks.select_node(lambda s, xs, Ss, rhos: "node 0")
    with pytest.raises(CheckFailed, match="booleans"):
        checks.predict_tree(lambda: [True, False])


def _flipped(*which):
    def answer():
        return [(not v) if i in which else v for i, v in enumerate(TRUTH)]
    answer.__name__ = f"flipped_{'_'.join(str(i + 1) for i in which)}"
    return answer


def test_a_wrong_prediction_does_not_give_the_truth_away(capsys):
    """Two starts wrong or six, the same message: no start, no count, no True/False (issue 28)."""
    message = one_message_for_every_wrong_answer(
        checks.predict_tree, "7.4",
        [predict_tree_two_wrong, _flipped(3, 5), _flipped(0, 2, 4), predict_tree_inverted],
        hidden=["True", "False", "right;", "was wrong", "brings up states"],
        hidden_patterns=[r"\bstarts? [1-6]\b", r"\bstates? [1-6]\b", r"\b[0-4] of (the )?6\b",
                         r"\b[0-6] (right|wrong)\b"])
    assert "time-to-go" in message and "How much of the grid" in message


def test_one_wrong_start_still_passes(capsys):
    """The exercise allows one of the six wrong; the pass (and only the pass) then names it."""
    checks.predict_tree(_flipped(1))
    assert capsys.readouterr().out.startswith("✓ Exercise 7.4 passed. state 2 was wrong")


def test_more_points_case_is_well_conditioned():
    """Exercise 7.5's truth is far from its thresholds: the spread points keep under half the origin's basin."""
    base, spread = tree_checks.more_points_shares()
    assert base > 0.03 and spread < 0.5 * base
    assert tree_checks.more_points_truth() == "shrinks"


def test_a_wrong_more_points_prediction_does_not_give_the_truth_away():
    """Either wrong label, in any case, gets the same message: no label, no share (issue 28)."""
    message = one_message_for_every_wrong_answer(
        checks.predict_more_points, "7.5",
        [predict_more_points_grows, predict_more_points_same, lambda: "Grows", lambda: " about the same "],
        hidden=["shrinks", "about the same", "grows", "%"], hidden_patterns=[r"\b\d+ of (the )?\d+\b"])
    assert "measurement 1" in message


def test_more_points_answer_must_be_a_label():
    with pytest.raises(CheckFailed, match="should be one of"):
        checks.predict_more_points(lambda: True)
