"""The checkers of chapter 8 pass a correct answer, fail a wrong one helpfully, and spot a stub."""

import numpy as np
import pytest
from checker_contract import checker_contract, one_message_for_every_wrong_answer, stub  # noqa: F401
import torch

from cartpole_course import checks
from cartpole_course.checks import CheckFailed, NotAttempted
from cartpole_course.checks import rl as rl_checks


# ------------------------------------------------------------ correct answers
def reward_to_go_ok(rewards, gamma):
    G = np.zeros(len(rewards))
    running = 0.0
    for t in reversed(range(len(rewards))):
        running = rewards[t] + gamma * running
        G[t] = running
    return G


def baseline_stats_ok(lengths, threshold):
    x = np.asarray(lengths, dtype=float)
    std = x.std(ddof=1)
    return {"mean": x.mean(), "std": std, "sem": std / np.sqrt(x.size), "max": x.max(),
            "above": np.mean(x >= threshold)}


def reinforce_loss_ok(logits, actions, returns):
    logp = torch.log_softmax(logits, dim=-1)
    return -(logp[torch.arange(len(actions)), actions] * returns).sum()


def bootstrap_ok(a, b, n_boot, level, rng):
    diffs = np.array([rng.choice(b, b.size).mean() - rng.choice(a, a.size).mean() for _ in range(n_boot)])
    return tuple(np.quantile(diffs, [(1 - level) / 2, (1 + level) / 2]))


def change_helped_ok(before, after):
    low, high = bootstrap_ok(before, after, 5000, 0.95, np.random.default_rng(0))
    return "yes" if low > 0 else "no" if high < 0 else "cannot tell"


# --------------------------------------------------------------- wrong answers
def reward_to_go_forward(rewards, gamma):
    return np.cumsum(rewards * gamma ** np.arange(len(rewards)))


def reward_to_go_undiscounted(rewards, gamma):
    return np.cumsum(rewards[::-1])[::-1]


def reward_to_go_excludes_now(rewards, gamma):
    return reward_to_go_ok(rewards, gamma) - rewards


def stats_ddof0(lengths, threshold):
    d = baseline_stats_ok(lengths, threshold)
    d["std"] = np.std(lengths)
    return d


def stats_sem_over_n(lengths, threshold):
    d = baseline_stats_ok(lengths, threshold)
    d["sem"] = d["std"] / len(lengths)
    return d


def stats_strict(lengths, threshold):
    d = baseline_stats_ok(lengths, threshold)
    d["above"] = np.mean(np.asarray(lengths) > threshold)
    return d


def stats_missing_key(lengths, threshold):
    d = baseline_stats_ok(lengths, threshold)
    del d["sem"]
    return d


def loss_wrong_sign(logits, actions, returns):
    return -reinforce_loss_ok(logits, actions, returns)


def loss_mean(logits, actions, returns):
    return reinforce_loss_ok(logits, actions, returns) / len(actions)


def loss_probs(logits, actions, returns):
    p = torch.softmax(logits, dim=-1)
    return -(p[torch.arange(len(actions)), actions] * returns).sum()


def loss_item(logits, actions, returns):
    return reinforce_loss_ok(logits, actions, returns).item()


def loss_detached(logits, actions, returns):
    return reinforce_loss_ok(logits.detach(), actions, returns)


def bootstrap_swapped(a, b, n_boot, level, rng):
    return bootstrap_ok(b, a, n_boot, level, rng)


def bootstrap_pooled(a, b, n_boot, level, rng):
    pooled = np.concatenate([a, b])
    return bootstrap_ok(pooled, pooled, n_boot, level, rng)


def bootstrap_narrow(a, b, n_boot, level, rng):
    diffs = np.array([rng.choice(b, b.size).mean() - rng.choice(a, a.size).mean() for _ in range(n_boot)])
    return tuple(np.quantile(diffs, [1 - level, level]))


def bootstrap_values_not_means(a, b, n_boot, level, rng):
    diffs = rng.choice(b, n_boot) - rng.choice(a, n_boot)
    return tuple(np.quantile(diffs, [(1 - level) / 2, (1 + level) / 2]))


def helped_by_means(before, after):
    return "yes" if np.mean(after) > np.mean(before) else "no"


def helped_yes_no(before, after):
    return "yes" if change_helped_ok(before, after) == "yes" else "no"


def grad_ok(logits, action):
    e = np.exp(logits - logits.max())
    return np.eye(logits.size)[action] - e / e.sum()


def grad_sign(logits, action):
    return -grad_ok(logits, action)


def grad_of_pi(logits, action):
    e = np.exp(logits - logits.max())
    pi = e / e.sum()
    return pi[action] * (np.eye(logits.size)[action] - pi)


def grad_onehot_minus_logits(logits, action):
    return np.eye(logits.size)[action] - logits


def grad_overflows(logits, action):
    with np.errstate(over="ignore", invalid="ignore"):
        e = np.exp(logits)
        return np.eye(logits.size)[action] - e / e.sum()



# ------------------------------------------------- 8.7: the optimal baseline of the bandit
def _sigma(w):
    return 1 / (1 + np.exp(-w))


def baseline_ok(w, r_left, r_right):
    return (1 - _sigma(w)) * r_right + _sigma(w) * r_left


def baseline_v_pi(w, r_left, r_right):  # the mean reward, the weights of the two arms swapped
    return _sigma(w) * r_right + (1 - _sigma(w)) * r_left


def baseline_no_normaliser(w, r_left, r_right):  # g(right) = 1, g(left) = 0: log(1 + e^w) forgotten
    return r_right


def baseline_midpoint(w, r_left, r_right):
    return (r_left + r_right) / 2


def baseline_numerator_only(w, r_left, r_right):  # E[G g^2], not divided by E[g^2]
    p = _sigma(w)
    return p * (1 - p) * baseline_ok(w, r_left, r_right)


def baseline_over_mean_score(w, r_left, r_right):  # E[G g^2] / E[g], and E[g] = 0
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.float64(baseline_numerator_only(w, r_left, r_right)) / np.float64(0.0)


# ------------------------------------------------- 8.8: does the baseline lower the variance?
#: the truth of Exercise 8.8, from the rule Var(b) < Var(0) iff 0 < b < 2 b* (b > 0 here); the margin test
#: below checks it against the checker's own measurement
PREDICTION = [True, True, False, True]


def predict_ok():
    return list(PREDICTION)


def predict_all_true():
    return [True, True, True, True]


def predict_strings():
    return ["yes", "yes", "no", "yes"]


def predict_three():
    return [True, True, False]


def _flipped(*which):
    def answer():
        return [(not v) if i in which else v for i, v in enumerate(PREDICTION)]
    answer.__name__ = f"flipped_{'_'.join(str(i + 1) for i in which)}"
    return answer


CASES = [
    ("reward_to_go", "8.1", reward_to_go_ok,
     [(reward_to_go_forward, "from the start"), (reward_to_go_undiscounted, "did not discount"),
      (reward_to_go_excludes_now, "leaves out r_t")]),
    ("baseline_stats", "8.2", baseline_stats_ok,
     [(stats_ddof0, "ddof=0"), (stats_sem_over_n, "not by sqrt(n)"), (stats_strict, "you used >"),
      (stats_missing_key, "lacks the keys ['sem']")]),
    ("reinforce_loss", "8.3", reinforce_loss_ok,
     [(loss_wrong_sign, "wrong sign"), (loss_mean, "averaged"), (loss_probs, "logarithm"),
      (loss_item, "torch tensor"), (loss_detached, "requires_grad")]),
    ("bootstrap_diff_ci", "8.4", bootstrap_ok,
     [(bootstrap_swapped, "mean(a) - mean(b)"), (bootstrap_pooled, "pooled"), (bootstrap_narrow, "too narrow"),
      (bootstrap_values_not_means, "far too wide")]),
    ("change_helped", "8.5", change_helped_ok,
     [(helped_by_means, "contains 0"), (helped_yes_no, "expected 'cannot tell', got 'no'")]),
    ("grad_log_softmax", "8.6", grad_ok,
     [(grad_sign, "wrong sign"), (grad_of_pi, "gradient of pi_a"), (grad_onehot_minus_logits, "subtracted the logits"),
      (grad_overflows, "overflowed")]),
    ("optimal_baseline", "8.7", baseline_ok,
     [(baseline_v_pi, "mean reward v_pi"), (baseline_no_normaliser, "normalisation term"),
      (baseline_midpoint, "only at w = 0"), (baseline_numerator_only, "divide it by E[g^2]"),
      (baseline_over_mean_score, "not by E[g]")]),
    ("baseline_helps", "8.8", predict_ok,
     [(predict_all_true, "do not match"), (_flipped(2), "do not match"), (predict_strings, "booleans"),
      (predict_three, "booleans")]),
]


globals().update(checker_contract(rl_checks, CASES))


def test_wrong_return_types_fail_readably():
    with pytest.raises(CheckFailed, match="shape"):
        checks.reward_to_go(lambda r, g: np.zeros(3))
    with pytest.raises(CheckFailed, match="return a dict"):
        checks.baseline_stats(lambda lengths, threshold: (1.0, 2.0))
    with pytest.raises(CheckFailed, match="scalar"):
        checks.reinforce_loss(lambda logits, actions, returns: -(torch.log_softmax(logits, -1)[:, 0] * returns))
    with pytest.raises(CheckFailed, match="pair"):
        checks.bootstrap_diff_ci(lambda a, b, n, level, rng: 1.0)
    with pytest.raises(CheckFailed, match="one of"):
        checks.change_helped(lambda before, after: True)


def test_verdict_cases_are_far_from_the_edge():
    """The known answers of 7.5 do not hinge on Monte Carlo noise: each interval end is well away from 0."""
    from cartpole_course.rl.stats import bootstrap_diff_ci

    rng = np.random.default_rng(75)
    cases = [(rng.normal(250, 60, 30), rng.normal(420, 60, 30)), (rng.normal(420, 60, 30), rng.normal(250, 60, 30)),
             (np.array([120.0, 480.0, 300.0]), np.array([150.0, 500.0, 330.0])),
             (rng.normal(300, 150, 10).clip(9, 500), rng.normal(280, 150, 10).clip(9, 500))]
    for a, b in cases:
        for seed in range(5):
            ci = bootstrap_diff_ci(a, b, n_boot=2000, seed=seed)
            assert min(abs(ci.low), abs(ci.high)) > 0.05 * (ci.high - ci.low)


def test_the_bandit_moments_are_the_definitions():
    """Exercise 8.7's expected value: E[G g^2] / E[g^2], and the variance is the quadratic of the chapter's step 4."""
    rng = np.random.default_rng(0)
    for w, r_left, r_right in zip(rng.normal(0, 2, 6), rng.uniform(-5, 5, 6), rng.uniform(-5, 5, 6)):
        m = rl_checks.bandit_moments(w, r_left, r_right)
        np.testing.assert_allclose(m["b_star"], baseline_ok(w, r_left, r_right), rtol=1e-12)
        np.testing.assert_allclose(m["v"], baseline_v_pi(w, r_left, r_right), rtol=1e-12)
        p = _sigma(w)
        assert abs(m["variance"](m["b_star"])) < 1e-12  # fixed rewards: every action gives the exact gradient
        for b in (0.0, 1.3, -2.0):  # Var(b) = Var(0) + E[g^2] b (b - 2 b*)
            np.testing.assert_allclose(m["variance"](b), m["variance"](0.0) + p * (1 - p) * b * (b - 2 * m["b_star"]),
                                       rtol=1e-9, atol=1e-12)


def test_the_baseline_returns_one_number():
    with pytest.raises(CheckFailed, match="one number"):
        checks.optimal_baseline(lambda w, r_left, r_right: (r_left, r_right))


def test_the_prediction_has_a_wide_margin():
    """Exercise 8.8's truth is far from the edge: each variance ratio is below 0.8 or above 1.25."""
    ratios = rl_checks.baseline_variance_ratios()
    assert [all(r < 1.0 for r in rs) for rs in ratios] == PREDICTION
    for rs in ratios:
        assert all(r < 0.8 for r in rs) or all(r > 1.25 for r in rs), ratios
    # the cart-pole's answer holds for other seeds and fewer episodes too, not just the checker's
    for seeds in ((1, 2), (30, 31), (500, 501)):
        b = rl_checks.cartpole_score_sums(4000, rl_checks.CARTPOLE_GAMMA, seeds[0])["mean_G"]
        run = rl_checks.cartpole_score_sums(4000, rl_checks.CARTPOLE_GAMMA, seeds[1])
        X, Y = run["X"], run["Y"]
        ratio = (X - b * Y).var(axis=0, ddof=1) / X.var(axis=0, ddof=1)
        assert np.all(ratio < 0.85), (seeds, ratio)


def test_a_wrong_baseline_prediction_does_not_give_the_truth_away():
    """One setup wrong or all four, the same message: no setup, no count, no True/False (issue 28)."""
    message = one_message_for_every_wrong_answer(
        checks.baseline_helps, "8.8",
        [_flipped(0), _flipped(2), _flipped(1, 3), _flipped(0, 1, 2, 3), predict_all_true],
        hidden=["True", "False", "w = ", "r_left", "r_right", "40.8", "ratio"],
        hidden_patterns=[r"\bsetups? [1-4]\b", r"\b[0-4] of (the )?4\b", r"\b[0-4] (right|wrong)\b",
                         r"\(\d+, \d+\)"])
    assert "between 0 and 2 b*" in message and "step 4" in message


def test_the_prediction_is_judged_on_its_first_answer(capsys):
    """After a recorded wrong first answer, the right one still fails, and says so."""
    from cartpole_course.checks import _first

    try:
        _first.use_recorded({"8.8": predict_all_true()})
        with pytest.raises(CheckFailed, match="do not match"):
            checks.baseline_helps(predict_ok)
        assert "8.8 was already answered" in capsys.readouterr().out
    finally:
        _first.forget()
