"""Checkers for the exercises of chapter 8, "RL on the cart-pole".

Each checker calls the student's function through
:func:`~cartpole_course.checks._core.call_student`, compares the answer with
the package (:func:`cartpole_course.rl.reward_to_go`,
:func:`cartpole_course.rl.update_policy`, :mod:`cartpole_course.rl.stats`) on
fixed, seeded inputs, and either prints ``✓ Exercise 8.N passed.`` or raises
:class:`CheckFailed` with what was expected, what came back and a hint. Each
takes well under a second, but for Exercise 8.8's, which plays 20 000 random
episodes of the cart-pole (about a second).
"""

from __future__ import annotations

import numpy as np

from ._core import CheckFailed, call_student, compare_arrays, passed
from ._block import answers
from ._first import judge_first

__all__ = ["reward_to_go", "baseline_stats", "reinforce_loss", "bootstrap_diff_ci", "change_helped",
           "grad_log_softmax", "optimal_baseline", "baseline_helps"]


def _then(remark: str, hint: str) -> str:
    return f"{remark} {hint[:1].upper()}{hint[1:]}"


def _matches(got, candidate) -> bool:
    try:
        g = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return False
    return g.shape == np.shape(candidate) and np.allclose(g, candidate, rtol=1e-6, atol=1e-9)


def _number(value, exercise, what, hint) -> float:
    try:
        return float(np.asarray(value, dtype=float).reshape(()))
    except (TypeError, ValueError):
        raise CheckFailed(f"Exercise {exercise}: {what} should be one number, got {value!r}. Hint: {hint}") from None


# --------------------------------------------------------------------- 8.1
@answers("cartpole_course.rl.reinforce.reward_to_go",
         "cartpole_course.rl.sarsa.nstep_return",  # G_t is the n-step return of the rest of the episode
         "cartpole_course.rl.advantage.gae",  # with lam = 1 and zero values it is the reward-to-go
         "cartpole_course.rl.advantage.nstep_advantage",
         libraries={"scipy.signal.lfilter": "this exercise asks you to write the backward recursion yourself"})
def reward_to_go(fn) -> None:
    """Check ``fn(rewards, gamma) -> returns`` against :func:`cartpole_course.rl.reward_to_go`."""
    from ...rl import reward_to_go as reference

    ex = "8.1"
    hint = ("G_t = r_t + gamma * G_{t+1}, with G = 0 after the last step: loop backwards from the end "
            "of the episode. rewards[t] is the reward that followed action t, so G_t includes it.")
    rng = np.random.default_rng(71)
    cases = [(np.ones(5), 0.9), (np.array([1.0, 0.0, 2.0, -1.0]), 0.5), (np.ones(4), 1.0), (np.ones(4), 0.0),
             (np.array([3.0]), 0.99), (rng.normal(size=50), 0.99), (np.ones(200), 0.99)]
    for rewards, gamma in cases:
        got = call_student(fn, rewards.copy(), gamma, exercise=ex)
        expected = reference(rewards, gamma)
        what = f"the reward-to-go of rewards {np.array2string(rewards[:6], precision=3)}" \
               f"{'...' if rewards.size > 6 else ''} (T = {rewards.size}) with gamma = {gamma}"
        this_hint = hint
        t = np.arange(rewards.size)
        mistakes = [
            (np.cumsum(rewards * gamma ** t), "you summed from the start of the episode up to t; the "
             "reward-to-go sums from t to the end."),
            (np.cumsum(rewards[::-1])[::-1], "you did not discount (that is gamma = 1)."),
            (expected - rewards, "your G_t leaves out r_t, the reward of step t itself."),
            (np.cumsum((rewards * gamma ** t)[::-1])[::-1], "you discounted from the start of the episode "
             "(gamma^k r_k); the discount counts from t: gamma^(k - t) r_k."),
        ]
        if not _matches(got, expected):
            for wrong, remark in mistakes:
                if _matches(got, wrong):
                    this_hint = _then(remark, hint)
                    break
        compare_arrays(got, expected, exercise=ex, what=what, hint=this_hint, rtol=1e-9, atol=1e-9)
    return passed(ex, f"Your reward-to-go matches cartpole_course.rl.reward_to_go on {len(cases)} episodes.")


# --------------------------------------------------------------------- 8.2
_STATS_KEYS = ("mean", "std", "sem", "max", "above")


@answers("cartpole_course.rl.stats.episode_stats")
def baseline_stats(fn) -> None:
    """Check ``fn(lengths, threshold) -> dict`` (mean, std, sem, max, above) against the package."""
    from ...rl import random_baseline
    from ...rl.stats import episode_stats

    ex = "8.2"
    hint = ("std is the sample standard deviation (np.std(x, ddof=1)), sem = std / sqrt(n), and "
            "above = the fraction of episodes with length >= threshold (a number in [0, 1]).")
    cases = [(np.array([10, 12, 30, 14, 9]), 14),
             (np.array([8, 9, 10, 11, 12, 13, 14, 15]), 100),
             (random_baseline(1000, seed=0).lengths, 84)]
    for lengths, threshold in cases:
        got = call_student(fn, lengths.copy(), threshold, exercise=ex)
        if not isinstance(got, dict):
            raise CheckFailed(f"Exercise {ex}: return a dict with the keys {list(_STATS_KEYS)}, got "
                              f"{type(got).__name__}. Hint: {hint}")
        missing = [k for k in _STATS_KEYS if k not in got]
        if missing:
            raise CheckFailed(f"Exercise {ex}: the dict lacks the keys {missing}. Hint: {hint}")
        ref = episode_stats(lengths)
        expected = {"mean": ref["mean"], "std": ref["std"], "sem": ref["sem"], "max": ref["max"],
                    "above": float(np.mean(lengths >= threshold))}
        where = f"for {lengths.size} episodes" + (f" {lengths.tolist()}" if lengths.size < 10 else "")
        for key in _STATS_KEYS:
            value = _number(got[key], ex, f"{key!r}", hint)
            this_hint = hint
            n = lengths.size
            if key == "std" and np.isclose(value, lengths.std(), rtol=1e-9):
                this_hint = _then("your std divides by n (ddof=0); use the sample standard deviation.", hint)
            if key == "sem" and np.isclose(value, ref["std"] / n, rtol=1e-9):
                this_hint = _then("you divided by n, not by sqrt(n).", hint)
            if key == "sem" and np.isclose(value, lengths.std() / np.sqrt(n), rtol=1e-9):
                this_hint = _then("your sem uses the std with ddof=0.", hint)
            if key == "above" and np.isclose(value, np.mean(lengths > threshold)):
                this_hint = _then("count the episodes with length >= threshold (you used >).", hint)
            if key == "above" and np.isclose(value, np.sum(lengths >= threshold)):
                this_hint = _then("you returned a count; return the fraction.", hint)
            compare_arrays(value, expected[key], exercise=ex, what=f"{key!r} {where}", hint=this_hint, rtol=1e-9)
    return passed(ex, "Your statistics match cartpole_course.rl.stats.episode_stats on 3 samples, "
                      "the random baseline's 1000 episodes among them.")


# --------------------------------------------------------------------- 8.3
def _loss_problem(seed: int, T: int):
    """A small policy, a random-policy episode's observations, actions and normalised returns."""
    import torch

    from ...rl import PolicyNetwork, random_baseline
    from ...rl import reward_to_go as rtg
    from ...rl.reinforce import normalize_returns

    batch = random_baseline(1, seed=seed, record_states=True)
    n = min(T, int(batch.lengths[0]))
    obs = batch.states[0, :n].astype(np.float32)
    actions = np.random.default_rng(seed).integers(0, 2, size=n).astype(np.int64)
    rewards = np.random.default_rng(seed + 1).uniform(0.0, 2.0, size=n)
    policy = PolicyNetwork(4, 2, 12, generator=torch.Generator().manual_seed(seed))
    returns = normalize_returns(rtg(rewards, 0.99)).astype(np.float32)
    return policy, obs, actions, rewards, returns


def _reference_loss_and_grads(policy, obs, actions, rewards):
    """The package's loss (update_policy's return value) and gradient (from one SGD step of size 1)."""
    import copy

    import torch

    from ...rl import update_policy

    p = copy.deepcopy(policy)
    before = [w.detach().clone() for w in p.parameters()]
    loss = update_policy(p, torch.optim.SGD(p.parameters(), lr=1.0), obs, actions, rewards, 0.99, True)
    grads = [(b - w.detach()).numpy() for b, w in zip(before, p.parameters())]  # w_new = w - grad
    return loss, grads


@answers()  # update_policy computes this loss inside and does not return its graph
def reinforce_loss(fn) -> None:
    """Check ``fn(logits, actions, returns) -> loss`` (a torch scalar).

    The value and the gradient are compared with :func:`cartpole_course.rl.update_policy`.
    """
    import torch

    ex = "8.3"
    hint = ("the loss is a surrogate whose gradient must be minus the policy-gradient estimate: the "
            "optimiser minimises, and we want to make the actions followed by large returns more "
            "likely, hence the sign. Each step contributes one term, its return G_t weighting the "
            "log-probability (not the probability) of the action actually taken at that step, and the "
            "terms of all the steps add up. Keep it a torch tensor so that backward() works.")
    for seed, T in ((0, 40), (3, 12), (11, 60)):
        policy, obs, actions, rewards, returns = _loss_problem(seed, T)
        expected_loss, expected_grads = _reference_loss_and_grads(policy, obs, actions, rewards)
        policy.zero_grad()
        logits = policy(torch.from_numpy(obs))
        got = call_student(fn, logits, torch.from_numpy(actions), torch.from_numpy(returns), exercise=ex)
        if not isinstance(got, torch.Tensor):
            raise CheckFailed(f"Exercise {ex}: return a torch tensor (the optimiser needs its graph), got "
                              f"{type(got).__name__}. Hint: do not call .item() or convert to numpy. {hint}")
        if got.numel() != 1:
            raise CheckFailed(f"Exercise {ex}: the loss should be one number (a scalar tensor), got shape "
                              f"{tuple(got.shape)}. Hint: sum over the steps. {hint}")
        value = float(got.detach())
        where = f"for an episode of {len(actions)} steps"
        this_hint = hint
        with torch.no_grad():
            logp = torch.log_softmax(logits, -1)[torch.arange(len(actions)), torch.from_numpy(actions)]
            probs = logp.exp()
            G = torch.from_numpy(returns)
        if np.isclose(value, -expected_loss, rtol=1e-4):
            this_hint = _then("your loss has the wrong sign: its gradient points the way the "
                              "optimiser should not go.", hint)
        elif np.isclose(value, float(-(logp * G).mean()), rtol=1e-4):
            this_hint = _then("you averaged over the steps; the package sums them.", hint)
        elif np.isclose(value, float(-(probs * G).sum()), rtol=1e-4):
            this_hint = _then("you used the probabilities; REINFORCE uses their logarithm.", hint)
        compare_arrays(value, expected_loss, exercise=ex, what=f"the loss {where}", hint=this_hint, rtol=1e-4,
                       atol=1e-5)
        if not got.requires_grad:
            raise CheckFailed(f"Exercise {ex}: your loss does not depend on the logits in torch's graph "
                              f"(requires_grad is False). Hint: {hint}")
        got.reshape(()).backward()
        for (name, w), g_ref in zip(policy.named_parameters(), expected_grads):
            g = w.grad if w.grad is not None else torch.zeros_like(w)
            compare_arrays(g.numpy(), g_ref, exercise=ex,
                           what=f"the gradient of your loss for the policy's {name} {where}",
                           hint=hint, rtol=1e-3, atol=1e-5)
    return passed(ex, "Your loss and its gradient match cartpole_course.rl.update_policy on 3 episodes.")


# --------------------------------------------------------------------- 8.4
def _ci_cases():
    rng = np.random.default_rng(74)
    return [
        ("two normal samples (30 and 30)", rng.normal(300, 80, 30), rng.normal(360, 80, 30)),
        ("skewed scores (25 and 40)", 500 - rng.exponential(150, 25).clip(0, 480),
         500 - rng.exponential(100, 40).clip(0, 480)),
        ("a worse b (10 and 12)", rng.normal(400, 50, 10), rng.normal(250, 120, 12)),
    ]


@answers("cartpole_course.rl.stats.bootstrap_diff_ci", "cartpole_course.rl.stats._diff_bounds",
         libraries={"scipy.stats.bootstrap": "this exercise asks you to write the resampling yourself"})
def bootstrap_diff_ci(fn) -> None:
    """Check ``fn(a, b, n_boot, level, rng) -> (low, high)``.

    The interval is compared with :func:`cartpole_course.rl.stats.bootstrap_diff_ci`, up to Monte Carlo error.
    """
    from ...rl.stats import bootstrap_diff_ci as reference

    ex = "8.4"
    hint = ("repeat n_boot times: draw len(a) values from a and len(b) from b, with replacement "
            "(rng.choice or rng.integers), and keep mean(b*) - mean(a*). The interval is the "
            "(1 - level)/2 and (1 + level)/2 quantiles of those differences (np.quantile).")
    n_boot = 10_000
    for level in (0.95, 0.8):
        for label, a, b in _ci_cases():
            got = call_student(fn, a.copy(), b.copy(), n_boot, level, np.random.default_rng(7), exercise=ex)
            if not isinstance(got, (tuple, list)) or len(got) != 2:
                raise CheckFailed(f"Exercise {ex}: return a pair (low, high), got {type(got).__name__}. Hint: {hint}")
            low = _number(got[0], ex, "low", hint)
            high = _number(got[1], ex, "high", hint)
            ref = reference(a, b, n_boot=n_boot, level=level, seed=0)
            width = ref.high - ref.low
            where = f"for {label} at level {level}"
            if not low < high:
                raise CheckFailed(f"Exercise {ex}: {where} your interval ({low:.2f}, {high:.2f}) has low >= high. "
                                  f"Hint: {hint}")
            tol = 0.06 * width  # about 6 times the Monte Carlo error of either end with 10 000 replicates
            if abs(low - ref.low) <= tol and abs(high - ref.high) <= tol:
                continue
            this_hint = hint
            centre, diff = (low + high) / 2, ref.diff
            if abs(centre + diff) < 0.2 * width and abs(diff) > 0.2 * width:
                this_hint = _then("your interval is around mean(a) - mean(b); the difference asked for is "
                                  "mean(b) - mean(a).", hint)
            elif abs(centre) < 0.2 * width and abs(diff) > 0.3 * width:
                this_hint = _then("your interval is centred near 0: resample each group on its own, not "
                                  "from the two pooled together.", hint)
            elif high - low < 0.85 * width and abs(centre - diff) < 0.2 * width:
                this_hint = _then(f"your interval is too narrow: for level {level} take the quantiles "
                                  f"{(1 - level) / 2:g} and {(1 + level) / 2:g}.", hint)
            elif high - low > 2.0 * width:
                this_hint = _then("your interval is far too wide: bootstrap the means of the resamples, not "
                                  "single values.", hint)
            raise CheckFailed(f"Exercise {ex}: the interval {where} is not right.\n  expected about: "
                              f"({ref.low:.2f}, {ref.high:.2f}) (give or take {tol:.2f})\n  got:            "
                              f"({low:.2f}, {high:.2f})\nHint: {this_hint}")
    return passed(ex, "Your intervals match the package's percentile bootstrap on 3 pairs of samples at "
                      "two levels.")


# --------------------------------------------------------------------- 8.5
_VERDICTS = ("yes", "no", "cannot tell")


@answers("cartpole_course.rl.stats.bootstrap_diff_ci", "cartpole_course.rl.stats._diff_bounds",
         libraries={"scipy.stats.bootstrap": "this exercise asks you to use your own bootstrap from Exercise 8.4"})
def change_helped(fn) -> None:
    """Check ``fn(before, after) -> "yes" | "no" | "cannot tell"`` on score sets with a known answer."""
    from ...rl.stats import bootstrap_diff_ci as reference

    ex = "8.5"
    hint = ('say "yes" only when the whole 95 % bootstrap interval of mean(after) - mean(before) is '
            'above 0, "no" when it is below 0, and "cannot tell" when it contains 0.')
    rng = np.random.default_rng(75)
    cases = [
        ("30 seeds each, clearly better", rng.normal(250, 60, 30), rng.normal(420, 60, 30)),
        ("30 seeds each, clearly worse", rng.normal(420, 60, 30), rng.normal(250, 60, 30)),
        ("3 seeds each, higher mean but overlapping", np.array([120.0, 480.0, 300.0]),
         np.array([150.0, 500.0, 330.0])),
        ("10 seeds each, lower mean but overlapping", rng.normal(300, 150, 10).clip(9, 500),
         rng.normal(280, 150, 10).clip(9, 500)),
        ("5 seeds each, all of after above all of before", np.array([100.0, 120, 140, 160, 180]),
         np.array([400.0, 420, 440, 460, 480])),
    ]
    for label, before, after in cases:
        ref = reference(before, after, n_boot=20_000, seed=0)
        expected = {"b higher": "yes", "b lower": "no", "cannot tell": "cannot tell"}[ref.verdict]
        got = call_student(fn, before.copy(), after.copy(), exercise=ex)
        if got not in _VERDICTS:
            raise CheckFailed(f"Exercise {ex}: return one of {list(_VERDICTS)}, got {got!r}. Hint: {hint}")
        if got != expected:
            this_hint = hint
            if expected == "cannot tell":
                this_hint = _then(f"the means differ by {ref.diff:.1f}, but the interval "
                                  f"({ref.low:.1f}, {ref.high:.1f}) contains 0: with so few seeds the "
                                  "difference may be luck.", hint)
            raise CheckFailed(f"Exercise {ex}: for {label}, expected {expected!r}, got {got!r}. Hint: {this_hint}")
    return passed(ex, f"Your verdicts are right on {len(cases)} pairs of score sets.")


# --------------------------------------------------------------------- 8.6
def _softmax(z):
    e = np.exp(z - z.max())
    return e / e.sum()


_AUTOGRAD = ("torch.autograd.grad", "torch.autograd.backward", "torch.Tensor.backward", "torch.func.grad",
             "torch.func.vjp", "torch.func.jacrev", "torch.func.jacfwd")


# no package function returns this gradient; torch's autograd is the reference, and the student may not use it
@answers(libraries=dict.fromkeys(_AUTOGRAD, "this exercise asks you to derive the gradient by hand"))
def grad_log_softmax(fn) -> None:
    """Check ``fn(logits, action) -> d log softmax(logits)[action] / d logits`` against autograd."""
    import torch

    ex = "8.6"
    hint = ("write log pi_a = z_a - log(sum_b exp(z_b)) and differentiate with respect to each z_b: the "
            "first term gives a one-hot vector, the second a vector of probabilities. Compute the "
            "probabilities as a softmax that subtracts max(z) first, so that large logits do not overflow.")
    rng = np.random.default_rng(76)
    cases = [(np.array([0.0, 0.0]), 0), (np.array([1.0, -1.0]), 1), (np.array([2.0, 0.5, -1.0]), 0),
             (rng.normal(size=5), 3), (rng.normal(scale=3.0, size=4), 2), (np.array([800.0, 0.0, -800.0]), 1)]
    for logits, action in cases:
        got = call_student(fn, logits.copy(), action, exercise=ex)
        z = torch.tensor(logits, dtype=torch.float64, requires_grad=True)
        torch.log_softmax(z, dim=-1)[action].backward()
        expected = z.grad.numpy()
        pi = _softmax(logits)
        onehot = np.eye(logits.size)[action]
        this_hint = hint
        if not _matches(got, expected):
            for wrong, remark in (
                    (pi - onehot, "your gradient has the wrong sign: it is the one-hot vector minus the "
                     "probabilities."),
                    (pi[action] * (onehot - pi), "that is the gradient of pi_a, not of log pi_a: divide by pi_a."),
                    (onehot - logits, "you subtracted the logits, not the probabilities softmax(logits)."),
                    (onehot, "the normaliser log(sum_b exp(z_b)) depends on every logit too."),
                    (-pi, "the term z_a contributes a one-hot vector for the action taken.")):
                if _matches(got, wrong):
                    this_hint = _then(remark, hint)
                    break
            else:
                g = np.asarray(got, dtype=float) if np.shape(got) == logits.shape else None
                if g is not None and not np.all(np.isfinite(g)):
                    this_hint = _then("your answer is not finite for large logits: np.exp overflowed.", hint)
        compare_arrays(got, expected, exercise=ex,
                       what=f"the gradient of log pi_{action} for logits {np.array2string(logits, precision=3)}",
                       hint=this_hint, rtol=1e-6, atol=1e-9)
    return passed(ex, f"Your gradient matches PyTorch's autograd on {len(cases)} cases, large logits among them.")


# --------------------------------------------------------------------- 8.7
def _sigmoid(w: float) -> float:
    return float(0.5 * (1.0 + np.tanh(0.5 * w)))  # = 1 / (1 + exp(-w)), without overflow


def bandit_moments(w: float, r_left: float, r_right: float) -> dict:
    r"""The two-armed bandit of Exercises 8.7 and 8.8, from the definitions: sums over the two actions.

    The policy has the logits :math:`z = (0, w)` (left, right), so :math:`\pi_w(\text{right}) =
    \sigma(w)` and :math:`g(a) = \partial \log \pi_w(a) / \partial w = \mathbb 1\{a = \text{right}\}
    - \sigma(w)`; an episode is one step, :math:`G = r_a`.

    Returns
    -------
    dict
        ``pi`` (2,), ``g`` (2,), ``G`` (2,), ``b_star`` :math:`= \mathbb E[G g^2] / \mathbb E[g^2]`,
        ``v`` :math:`= \mathbb E[G]` and ``variance(b)``, the exact variance of :math:`(G - b)\, g`.
    """
    p = _sigmoid(w)
    pi, g, G = np.array([1.0 - p, p]), np.array([-p, 1.0 - p]), np.array([r_left, r_right], dtype=float)

    def variance(b):
        est = (G - b) * g
        return float(pi @ est**2 - (pi @ est) ** 2)

    return {"pi": pi, "g": g, "G": G, "b_star": float(pi @ (G * g**2) / (pi @ g**2)), "v": float(pi @ G),
            "variance": variance}


@answers("cartpole_course.checks.rl.bandit_moments")  # a derivation; the checker's own sums are the answer
def optimal_baseline(fn) -> None:
    """Check ``fn(w, r_left, r_right) -> b*``, the variance-minimising constant baseline of the bandit.

    The expected value is :func:`bandit_moments`' ``E[G g^2] / E[g^2]``, computed from the two actions at
    check time, at seeded random parameters.
    """
    ex = "8.7"
    hint = ("with the logits z = (0, w), log pi(a) = z_a - log(1 + e^w), so g(right) = 1 - sigma(w) and "
            "g(left) = -sigma(w) (Exercise 8.6's one-hot minus probabilities). Then E[g^2] = sum over a of "
            "pi(a) g(a)^2 and E[G g^2] = sum over a of pi(a) g(a)^2 r_a; their common factor "
            "sigma(w) (1 - sigma(w)) cancels in the ratio. The result is a weighted mean of r_left and r_right.")
    rng = np.random.default_rng(87)
    cases = [(1.5, 0.0, 1.0), (-2.0, 3.0, -1.0), (0.7, 10.0, 11.0)]
    cases += [(float(w), float(a), float(b)) for w, a, b in
              zip(rng.normal(0.0, 2.0, 5), rng.uniform(-5.0, 5.0, 5), rng.uniform(-5.0, 5.0, 5))]
    cases.append((0.0, 2.0, 4.0))
    for w, r_left, r_right in cases:
        got = _number(call_student(fn, w, r_left, r_right, exercise=ex), ex, "b*", hint)
        m = bandit_moments(w, r_left, r_right)
        expected, p = m["b_star"], _sigmoid(w)
        this_hint = hint
        if not np.isfinite(got):
            this_hint = _then("your b* is not a finite number. E[g] = 0 (the expected grad-log-prob lemma): "
                              "the optimal baseline divides by E[g^2], not by E[g].", hint)
        elif not np.isclose(got, expected, rtol=1e-7, atol=1e-9):
            for wrong, remark in (
                    (m["v"], "that is the mean reward v_pi = E[G], or b* with the two arms' weights swapped: "
                     "b* weights each reward by pi(a) g(a)^2, and g(a)^2 is largest for the action the policy "
                     "rarely takes."),
                    (r_right, "you left out the softmax's normalisation term: log pi(a) = z_a - log(1 + e^w) "
                     "depends on w through the log-sum too, so g(left) = -sigma(w), not 0, and g(right) = "
                     "1 - sigma(w), not 1."),
                    ((r_left + r_right) / 2, "the plain average of the two rewards is b* only at w = 0, where the "
                     "policy is uniform."),
                    (p * (1 - p) * expected, "you returned E[G g^2]; divide it by E[g^2] = sigma(w) (1 - sigma(w)).")):
                if np.isclose(got, wrong, rtol=1e-7, atol=1e-9):
                    this_hint = _then(remark, hint)
                    break
        compare_arrays(got, expected, exercise=ex,
                       what=f"b* for w = {w:.3f}, r_left = {r_left:.3f}, r_right = {r_right:.3f}",
                       hint=this_hint, rtol=1e-7, atol=1e-9)
    return passed(ex, f"Your b* matches E[G g^2] / E[g^2], computed from the two actions, at {len(cases)} "
                      "parameters.")


# --------------------------------------------------------------------- 8.8
#: Exercise 8.8's bandit setups (w, r_left, r_right), each with the baseline b = v_pi(w), the mean reward.
PREDICTION_BANDITS = ((1.0, 10.0, 11.0), (2.0, 0.0, 1.0), (2.0, 1.0, 0.0))
#: Exercise 8.8's cart-pole setup: the discount, and the random episodes of the baseline and of the variance.
CARTPOLE_GAMMA = 0.99
CARTPOLE_EPISODES = 10_000
CARTPOLE_SEEDS = (881, 882)


def cartpole_score_sums(n: int, gamma: float, seed: int, max_steps: int = 500) -> dict:
    r"""``n`` episodes of the random policy, read as the chapter's linear-softmax policy at :math:`w = 0`.

    At :math:`w = 0`, :math:`\pi_w(1 \mid s) = \sigma(w^\top \psi(s)) = 1/2` and
    :math:`g_t = \nabla_w \log \pi_w(a_t \mid s_t) = (a_t - 1/2)\, \psi(s_t)`, :math:`\psi(s) = (\theta,
    \dot\theta)`. Episode ``i`` starts where ``CartPoleVecEnv(n).reset(seed=seed)`` puts environment ``i``
    and pushes right when ``default_rng(seed).random(n)[i] < 1/2``, drawn every step.

    Returns
    -------
    dict
        ``X`` (n, 2): :math:`\sum_t G_t g_t`, the package's update without the factor :math:`\gamma^t`;
        ``Y`` (n, 2): :math:`\sum_t g_t`, so that a constant baseline b gives ``X - b * Y``;
        ``mean_G``: the mean of the :math:`G_t` over every step of every episode.
    """
    from ...rl import CartPoleVecEnv

    env = CartPoleVecEnv(n, autoreset_mode="disabled", max_episode_steps=max_steps)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    alive = np.ones(n, dtype=bool)
    Y, decayed, X = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
    count, G_sum, steps = np.zeros(n), 0.0, 0
    for _ in range(max_steps):  # by causality: sum_t G_t g_t = sum_k r_k sum_{t <= k} gamma^(k - t) g_t
        a = (rng.random(n) < 0.5).astype(np.int64)
        g = np.where(alive[:, None], (a - 0.5)[:, None] * env.state[:, 2:4], 0.0)
        Y += g
        decayed = gamma * decayed + g
        count = gamma * count + alive
        _, r, terminated, truncated, _ = env.step(a)
        r = np.where(alive, r, 0.0)
        X += r[:, None] * decayed
        G_sum += float(r @ count)  # sum_t G_t = sum_k r_k sum_{t <= k} gamma^(k - t)
        steps += int(alive.sum())
        alive &= ~(terminated | truncated)
        if not alive.any():
            break
    return {"X": X, "Y": Y, "mean_G": G_sum / steps}


def baseline_variance_ratios() -> list:
    """Exercise 8.8's measurement: for each setup, the variance with its baseline over the variance without.

    The cart-pole's entry is the pair of ratios of its two components; its baseline is the mean G_t of
    one batch of episodes, its variances those of another. The bandits' are exact.
    """
    base = cartpole_score_sums(CARTPOLE_EPISODES, CARTPOLE_GAMMA, CARTPOLE_SEEDS[0])["mean_G"]
    run = cartpole_score_sums(CARTPOLE_EPISODES, CARTPOLE_GAMMA, CARTPOLE_SEEDS[1])
    X, Y = run["X"], run["Y"]
    ratios = [tuple(float(v) for v in (X - base * Y).var(axis=0, ddof=1) / X.var(axis=0, ddof=1))]
    for w, r_left, r_right in PREDICTION_BANDITS:
        m = bandit_moments(w, r_left, r_right)
        ratios.append((m["variance"](m["v"]) / m["variance"](0.0),))
    return ratios


# the truth, measured at check time, and the exact moments it uses
@answers("cartpole_course.checks.rl.baseline_variance_ratios", "cartpole_course.checks.rl.bandit_moments")
def baseline_helps(fn) -> None:
    """Check ``fn() -> 4 booleans``: does each setup's baseline lower the variance of the estimate?

    All four must be right. Every wrong answer gets the same message: it names no setup, no expected
    outcome and no count, so that flipping one answer and resubmitting locates nothing. The message says
    how to reason (the variance is a quadratic in b, smallest at b*).
    """
    ex = "8.8"
    n = 1 + len(PREDICTION_BANDITS)
    got = call_student(fn, exercise=ex)
    if not isinstance(got, (list, tuple, np.ndarray)) or len(got) != n or \
            not all(isinstance(v, (bool, np.bool_)) for v in got):
        raise CheckFailed(f"Exercise {ex}: return a list of {n} booleans (True or False), one per setup in the "
                          f"order given, got {got!r}. Hint: True means that the baseline lowers the "
                          "variance of the estimate.")
    pred = [bool(v) for v in judge_first(ex, [bool(v) for v in got])]  # a prediction counts on its first answer
    ratios = baseline_variance_ratios()
    truth = [all(r < 1.0 for r in rs) for rs in ratios]
    if pred != truth:
        raise CheckFailed(
            f"Exercise {ex}: your predictions do not match what the checker measures. The check does not say "
            "which setups are off, nor how many: reason again rather than flipping answers. Hint: a constant "
            "baseline leaves the mean of the estimate alone, and its variance is a quadratic in b, "
            "Var(b) = Var(0) - 2 b E[G g^2] + b^2 E[g^2] = Var(0) + E[g^2] b (b - 2 b*), smallest at "
            "b* = E[G g^2] / E[g^2] (the chapter's step 4; Exercise 8.7 computes b* for the bandit). So a "
            "baseline lowers the variance exactly when it lies between 0 and 2 b*, that is, when it is closer "
            "to b* than 0 is. For the bandit, b* weights each reward by g^2, which is largest for the action "
            "the policy rarely takes, while v_pi weights each reward by how often it comes: the two lean "
            "towards opposite arms. When every return is large compared with the differences between "
            "returns, b* is close to them and so is any mean of them. On the cart-pole the same algebra holds "
            "for each component, with the episode's sum of the g_t in place of g and the sum of the G_t g_t "
            "in place of G g: ask where the mean G_t lies between 0 and 2 b* when every reward is +1 and "
            "the g_t are largest in the last steps, where the G_t are smallest.")
    described = ["cart-pole: " + " and ".join(f"{r:.2f}" for r in ratios[0])]
    described += [f"bandit w = {w:g}, rewards ({a:g}, {b:g}): {rs[0]:.3g}" for (w, a, b), rs in
                  zip(PREDICTION_BANDITS, ratios[1:])]
    return passed(ex, "Variance with the baseline over the variance without it: " + "; ".join(described) + ".")
