"""Checkers for the exercises of chapter 9, "Value-based control".

Each checker calls the student's function through
:func:`~cartpole_course.checks._core.call_student`, compares the answer with
the package (:class:`cartpole_course.rl.TileCoder`,
:func:`cartpole_course.rl.nstep_return`, :func:`cartpole_course.rl.epsilon_greedy`,
the stored MountainCar and report 004 studies) and either prints ``✓ Exercise
10.N passed.`` or raises :class:`CheckFailed` with what was expected, what came
back and a hint.
"""

from __future__ import annotations

import numpy as np

from ._block import answers
from ._core import CheckFailed, call_student, compare_arrays, passed
from ._first import judge_first
from .rl import _matches as _same, _then

__all__ = ["tile_indices", "sarsa_update", "epsilon_greedy_action", "read_cost_to_go", "diagnose_report004",
           "predict_cap"]


# -------------------------------------------------------------------- 9.1
@answers("cartpole_course.rl.tiles.TileCoder.indices", "cartpole_course.rl.tiles.TileCoder.coordinates",
         "cartpole_course.rl.tiles.TileCoder.dense_indices", "cartpole_course.rl.tiles.asymmetric_offsets")
def tile_indices(fn) -> None:
    """Check ``fn(state, low, high, n_tilings, tiles_per_dim) -> indices`` against :meth:`TileCoder.indices`."""
    from ...rl import TileCoder

    ex = "9.1"
    hint = ("clip the state to [low, high], scale it to tile widths, (s - low) / w with w = (high - low) / k, add "
            "tiling t's offsets ((2 i + 1) t mod n) / n, take the floor, then index = t (k + 1)^d + the row-major "
            "index of the coordinates in a (k + 1) x ... x (k + 1) grid.")
    cases = [([-0.5, 0.0], [-1.2, -0.07], [0.6, 0.07], 8, 8), ([0.3, 0.6], [0, 0], [1, 1], 4, 2),
             ([0.42], [0.0], [1.0], 4, 5), ([0.1, -0.02, 1.7], [-1, -1, 0], [1, 1, 2], 8, 4),
             ([2.0, -0.2], [-1.2, -0.07], [0.6, 0.07], 8, 8)]
    for state, low, high, n, k in cases:
        coder = TileCoder(low, high, n, k)
        expected = coder.indices(state)
        got = call_student(fn, np.array(state, dtype=float), np.array(low, dtype=float),
                           np.array(high, dtype=float), n, k, exercise=ex)
        this_hint = hint
        if not _same(got, expected):
            d = len(state)
            plain = TileCoder(low, high, n, k, offsets=np.zeros((n, d))).indices(state)
            uniform = TileCoder(low, high, n, k, offsets="uniform").indices(state)
            raw = np.floor((np.asarray(state) - low) / coder.width + coder.offsets).astype(int) @ coder._strides \
                + coder._base
            no_base = expected - coder._base
            if _same(got, plain):
                this_hint = _then("every tiling gave the same tile: the offsets are missing.", hint)
            elif _same(got, uniform):
                this_hint = _then("you shifted every dimension by t / n (uniform offsets); Sutton and Barto's "
                                  "asymmetric offsets shift dimension i by (2 i + 1) t / n, modulo one tile.", hint)
            elif _same(got, no_base):
                this_hint = _then("each tiling needs its own block of (k + 1)^d indices: add t (k + 1)^d.", hint)
            elif _same(got, raw):
                this_hint = _then("this state lies outside the box: clip it to [low, high] first.", hint)
        compare_arrays(got, expected, exercise=ex, what=f"the tiles of {state} (n = {n}, k = {k})",
                       hint=this_hint, rtol=0, atol=0)
    return passed(ex, f"Your tile indices match cartpole_course.rl.TileCoder on {len(cases)} states.")


# -------------------------------------------------------------------- 9.2
def _update_reference(w, tiles, a, rewards, boot_tiles, boot_a, alpha, gamma):
    from ...rl import nstep_return

    w = np.array(w, dtype=float)
    boot = None if boot_tiles is None else w[boot_a, boot_tiles].sum()
    G = nstep_return(rewards, gamma, boot)
    w[a, tiles] += alpha / len(tiles) * (G - w[a, tiles].sum())
    return w


@answers("cartpole_course.rl.sarsa.nstep_return", "cartpole_course.rl.sarsa.action_values")
def sarsa_update(fn) -> None:
    """Check ``fn(w, tiles, a, rewards, boot_tiles, boot_a, alpha, gamma) -> new w`` (one n-step update)."""
    ex = "9.2"
    hint = ("G = sum_k gamma^k r_{t+k}, plus gamma^m q(s_{t+m}, a_{t+m}) when the episode goes on "
            "(m = len(rewards)); q(s, a) = w[a, tiles].sum(); then only w[a, tiles] moves, each by "
            "alpha / n_tilings * (G - q(s_t, a_t)). Return a new array.")
    rng = np.random.default_rng(112)
    cases = []
    for n_t, m, gamma, ends in ((8, 1, 1.0, False), (8, 4, 0.9, False), (4, 3, 1.0, True), (8, 2, 0.5, False)):
        w = np.round(rng.normal(-3, 2, size=(3, 40)), 2)
        tiles = rng.choice(40, n_t, replace=False)
        boot_tiles = None if ends else rng.choice(40, n_t, replace=False)
        cases.append((w, tiles, int(rng.integers(3)), list(-np.ones(m)), boot_tiles,
                      None if ends else int(rng.integers(3)), 0.5, gamma))
    for w, tiles, a, rewards, bt, ba, alpha, gamma in cases:
        expected = _update_reference(w, tiles, a, rewards, bt, ba, alpha, gamma)
        before = w.copy()
        got = call_student(fn, w.copy(), tiles.copy(), a, list(rewards), None if bt is None else bt.copy(), ba,
                           alpha, gamma, exercise=ex)
        this_hint = hint
        if not _same(got, expected):
            from ...rl import nstep_return

            q = before[a, tiles].sum()
            G = nstep_return(rewards, gamma)
            boot = 0.0 if bt is None else before[ba, bt].sum()
            wrong = []
            full = before.copy()
            full[a, tiles] += alpha * (G + gamma ** len(rewards) * boot - q)
            wrong.append((full, "your step is alpha, not alpha / n_tilings: alpha is given per tiling."))
            short = before.copy()
            short[a, tiles] += alpha / len(tiles) * (G + gamma ** (len(rewards) - 1) * boot - q)
            if bt is not None:
                wrong.append((short, "the bootstrap term is discounted by gamma^m, m = the number of rewards."))
            noq = before.copy()
            noq[a, tiles] += alpha / len(tiles) * (G + gamma ** len(rewards) * boot)
            wrong.append((noq, "the error is G minus the current estimate q(s_t, a_t)."))
            every = before.copy()
            every[:, tiles] += alpha / len(tiles) * (G + gamma ** len(rewards) * boot - q)
            wrong.append((every, "only the weights of the action taken, a_t, move."))
            for candidate, remark in wrong:
                if _same(got, candidate):
                    this_hint = _then(remark, hint)
                    break
        compare_arrays(got, expected, exercise=ex, what=f"the weights after one update ({len(rewards)} rewards, "
                       f"gamma = {gamma}, {'episode over' if bt is None else 'bootstrapping'})",
                       hint=this_hint, rtol=1e-12, atol=1e-12)
    return passed(ex, f"Your update matches cartpole_course.rl's n-step SARSA on {len(cases)} cases.")


# -------------------------------------------------------------------- 9.3
class _Repeat:
    """The student's ``fn(q, epsilon, rng)`` called ``n`` times (a fresh copy of q each time), as one call.

    ``__globals__`` is the student's, so that blocking cleans the student's namespace as for ``fn`` itself.
    """

    def __init__(self, fn, n):
        self.fn, self.n = fn, n

    @property
    def __globals__(self):
        return getattr(self.fn, "__globals__", None)

    def __call__(self, q, epsilon, rng):
        return [self.fn(q.copy(), epsilon, rng) for _ in range(self.n)]


@answers("cartpole_course.rl.sarsa.epsilon_greedy")
def epsilon_greedy_action(fn) -> None:
    """Check ``fn(q, epsilon, rng) -> action`` by the frequencies of many seeded calls."""
    ex = "9.3"
    hint = ("with probability epsilon pick any action uniformly (the greedy ones included); otherwise pick "
            "uniformly among ALL actions whose value equals the maximum. Draw from the rng you are given.")
    cases = [(np.array([1.0, 3.0, 3.0, 0.0]), 0.0), (np.array([1.0, 3.0, 3.0, 0.0]), 0.2),
             (np.array([0.0, 0.0, 0.0]), 0.0), (np.array([-5.0, -2.0, -9.0]), 0.3), (np.array([2.0, 1.0]), 1.0)]
    draws = 4000
    for q, eps in cases:
        rng = np.random.default_rng(113)
        k = q.size
        best = q == q.max()
        expected = eps / k + (1 - eps) * best / best.sum()
        counts = np.zeros(k)
        for a in call_student(_Repeat(fn, draws), q, eps, rng, exercise=ex):  # one call: blocking set up once
            try:
                a = int(a)
            except (TypeError, ValueError):
                raise CheckFailed(f"Exercise {ex}: return one action (an integer), got {a!r}. Hint: {hint}") from None
            if not 0 <= a < k:
                raise CheckFailed(f"Exercise {ex}: action {a} is not in [0, {k}). Hint: {hint}")
            counts[a] += 1
        freq = counts / draws
        tol = 5 * np.sqrt(expected * (1 - expected) / draws) + 1e-3
        if np.any(np.abs(freq - expected) > tol):
            this_hint = hint
            if best.sum() > 1 and freq[np.flatnonzero(best)[0]] > expected[np.flatnonzero(best)[0]] + tol[0]:
                this_hint = _then("the tied greedy actions are not equally likely: np.argmax always takes the "
                                  "first; with weights at 0 every action ties, so this matters from the first step.",
                                  hint)
            elif eps > 0 and freq[best].sum() < expected[best].sum() - tol.max():
                this_hint = _then("your exploration never picks a greedy action; the book's ε-greedy draws among "
                                  "all actions.", hint)
            with np.printoptions(precision=3, suppress=True):
                raise CheckFailed(f"Exercise {ex}: for q = {q} and epsilon = {eps}, the action frequencies over "
                                  f"{draws} calls should be about\n  expected: {expected}\n  got:      {freq}\n"
                                  f"Hint: {this_hint}")
    return passed(ex, f"Your ε-greedy has the right action frequencies on {len(cases)} cases.")


# -------------------------------------------------------------------- 9.4
def _mountain_car_policy(episode: int):
    from ..._results import load_results
    from ...rl import SarsaConfig, SarsaPolicy

    stored = load_results("sarsa_mountain_car")
    w = stored.arrays("mountain_car")[f"weights_{episode}"]
    return SarsaPolicy(w, SarsaConfig().tile_coder(), "MountainCar-v0")


@answers("cartpole_course.rl.sarsa.SarsaPolicy.cost_to_go", "cartpole_course.rl.sarsa.SarsaPolicy.q_values",
         "cartpole_course.rl.sarsa.SarsaPolicy.act")
def read_cost_to_go(fn) -> None:
    """Check ``fn() -> dict`` read off the cost-to-go and greedy-action maps after 104 episodes."""
    ex = "9.4"
    policy = _mountain_car_policy(104)
    states = np.array([[-0.5, 0.0], [-1.0, 0.0], [-0.5, 0.04]], dtype=np.float32)
    cost = policy.cost_to_go(states)
    first = ["left", "nothing", "right"][int(policy.act(states[:1])[0])]
    expected = {"steps_from_rest": float(cost[0]), "first_push": first,
                "left_wall_or_valley": "left wall" if cost[1] < cost[0] else "valley",
                "moving_right_helps": bool(cost[2] < cost[0])}
    hint = ("with -1 per step and gamma = 1, -max_a q(s, a) estimates the steps left to the goal: read the colour "
            "at each state. The greedy map gives the first push; compare the colours for the last two questions.")
    got = call_student(fn, exercise=ex)
    if not isinstance(got, dict) or set(expected) - set(got):
        raise CheckFailed(f"Exercise {ex}: return a dict with the keys {sorted(expected)}, got {got!r}. Hint: {hint}")
    steps = got["steps_from_rest"]
    try:
        steps = float(steps)
    except (TypeError, ValueError):
        raise CheckFailed(f"Exercise {ex}: 'steps_from_rest' should be a number, got {steps!r}. Hint: {hint}") from None
    if steps < 0:  # a sign slip, said whatever the map reads: it gives nothing of the answer away
        raise CheckFailed(f"Exercise {ex}: 'steps_from_rest' is negative: that is the value q itself, and the "
                          f"cost-to-go is its negative. Hint: {hint}")
    got = judge_first(ex, {**{k: got[k] for k in expected}, "steps_from_rest": steps})  # a reading counts once
    steps = float(got["steps_from_rest"])
    wrong = not 0.75 * expected["steps_from_rest"] <= steps <= 1.25 * expected["steps_from_rest"]
    wrong |= any(got[key] != expected[key] for key in ("first_push", "left_wall_or_valley", "moving_right_helps"))
    if wrong:  # one message for every wrong reading: it says neither the map's values nor which answer is off
        raise CheckFailed(f"Exercise {ex}: your reading does not match the maps (the step count must be within "
                          f"25 % of the map's). The check does not say which answer is off. Hint: {hint}")
    return passed(ex, f"You read the map right: about {expected['steps_from_rest']:.0f} steps from rest, first push "
                      f"{first}.")


# -------------------------------------------------------------------- 9.5
#: The curves of exercise 9.5: the label the student sees -> the hypothesis of the stored report 004 study.
DIAGNOSIS = {"A": "alpha_decay", "B": "base", "C": "epsilon"}


def report004_curves() -> dict:
    """The curves of exercise 9.5: label -> mean CartPole training return per episode (stored report 004 study)."""
    from ..._results import load_results

    stored = load_results("sarsa_report004")
    rows, returns = stored.summary["config"]["rows"], stored.arrays("report004")["returns"]
    return {label: returns[rows.index(f"CartPole-v1/{name}")].mean(axis=0) for label, name in sorted(DIAGNOSIS.items())}


@answers()  # a diagnosis read off three plotted curves: the package holds the curves, and no function answers it
def diagnose_report004(fn) -> None:
    """Check ``fn() -> dict`` naming which setting made each of the curves A, B, C.

    A wrong diagnosis gets one message, whatever was wrong: it names no curve,
    no expected setting and no count, so that swapping two answers and
    resubmitting locates nothing. The message says what tells the settings
    apart and where the chapter measures them.
    """
    ex = "9.5"
    names = {"alpha_decay", "base", "epsilon"}
    hint = ("predict the shape of each setting's curve before you look at the plot, then match shapes, not "
            "labels. Multiplied by 0.95 after every step, the step size is down to "
            f"{0.95 ** 100:.3f} of its start after 100 steps, so learning freezes within the first episodes "
            "and the curve stays near the level of its early episodes. The schedule "
            "0.1 e^(0.1 k) / 3 grows with the episode k and passes 1 after about "
            f"{10 * np.log(30):.0f} episodes: the agent learns while exploration is rare, then acts at random "
            "and falls to a random policy's level. The working setting keeps climbing. The chapter's case "
            "study of report 004 measures each of these changes, one at a time, on the same seeds (the table "
            "of mean training return over the last 50 episodes); compare the ends and the shapes of the three "
            "curves with it.")
    got = call_student(fn, exercise=ex)
    if not isinstance(got, dict) or set(got) != set(DIAGNOSIS):
        raise CheckFailed(f"Exercise {ex}: return a dict with the keys {sorted(DIAGNOSIS)}, got {got!r}. Hint: "
                          "one entry per curve label of the plot.")
    for label in sorted(DIAGNOSIS):
        if got[label] not in names:
            raise CheckFailed(f"Exercise {ex}: curve {label}: say one of {sorted(names)}, got {got[label]!r}. "
                              "Hint: use the three names of the exercise, each for one curve.")
    got = judge_first(ex, {label: got[label] for label in DIAGNOSIS})  # a diagnosis counts on its first answer
    if any(got[label] != DIAGNOSIS[label] for label in DIAGNOSIS):
        raise CheckFailed(f"Exercise {ex}: your diagnosis does not match the study that made the curves. The "
                          "check does not say which answer is off, nor how many: go back to what each setting "
                          f"does to learning rather than swapping answers. Hint: {hint}")
    return passed(ex, "All three curves diagnosed.")


# -------------------------------------------------------------------- 9.6
#: The questions of exercise 9.6, in the order the exercise asks them.
CAP_QUESTIONS = ("every_capped_run_reaches_goal", "terminal_first_goal_later", "terminal_ends_far_worse")


def cap_truth() -> dict:
    """The answers of exercise 9.6, computed from the stored ``sarsa_cap`` study (MountainCar, one-step SARSA).

    * ``every_capped_run_reaches_goal``: under the 200-step cap, bootstrapped from the last state, every
      run reaches the goal in at least one training episode;
    * ``terminal_first_goal_later``: with the cut treated as terminal, the median (over runs) of the
      first episode that reaches the goal is later than when bootstrapped;
    * ``terminal_ends_far_worse``: with the cut treated as terminal, the final greedy test return (mean over
      runs and test episodes) is more than 10 % below the bootstrapped one.
    """
    from ..._results import load_results

    stored = load_results("sarsa_cap")
    labels = list(stored.metrics)
    arrays = stored.arrays("cap")
    boot, term = labels.index("cap 200, bootstrapped"), labels.index("cap 200, as terminal")
    reached = np.asarray(arrays["reached"], dtype=bool)  # (variant, run, episode)
    first = np.where(reached.any(axis=2), reached.argmax(axis=2), reached.shape[2])  # never: one past the end
    tests = np.asarray(arrays["test_returns"], dtype=float).mean(axis=(1, 2))  # returns are negative
    return {"every_capped_run_reaches_goal": bool(reached[boot].any(axis=1).all()),
            "terminal_first_goal_later": bool(np.median(first[term]) > np.median(first[boot])),
            "terminal_ends_far_worse": bool(tests[term] < tests[boot] - 0.1 * abs(tests[boot]))}


# a prediction: block what would compute it from the stored study instead of predicting it
@answers("cartpole_course.checks.value_based.cap_truth")
def predict_cap(fn) -> None:
    """Check ``fn() -> dict`` of three booleans: what the 200-step cap does to MountainCar's SARSA.

    Every wrong prediction gets one message: it names no question, no expected
    value and no count, so that flipping an answer and resubmitting locates
    nothing. The message says what decides each question and where the
    chapter measures it.
    """
    ex = "9.6"
    got = call_student(fn, exercise=ex)
    if not isinstance(got, dict) or set(got) != set(CAP_QUESTIONS):
        raise CheckFailed(f"Exercise {ex}: return a dict with exactly the keys {list(CAP_QUESTIONS)}, got {got!r}. "
                          "Hint: one True/False per question of the exercise.")
    for key in CAP_QUESTIONS:
        if not isinstance(got[key], (bool, np.bool_)):
            raise CheckFailed(f"Exercise {ex}: {key!r} should be True or False, got {got[key]!r}. Hint: one "
                              "True/False per question of the exercise.")
    got = judge_first(ex, {key: bool(got[key]) for key in CAP_QUESTIONS})  # a prediction counts on its first answer
    truth = cap_truth()
    if any(got[key] != truth[key] for key in CAP_QUESTIONS):
        raise CheckFailed(
            f"Exercise {ex}: your prediction does not match the stored study. The check does not say which "
            "answer is off, nor how many: reason again from the update rather than flipping answers. Hint: "
            "with every weight at 0 and a reward of -1 per step, each update lowers the values of the pairs "
            "an episode visited, while the pairs it never tried keep their 0. Ask what a greedy agent does "
            "in the next episode, and whether that can go on without it ever finding the goal. Then write out "
            "the target of the last pair before a cut: bootstrapped, -1 + q(s', a'); as terminal, -1 alone, "
            "as if s' were the goal. Which is larger once q has fallen below 0, what does that do to where the "
            "next episodes go, and how large is that error next to the optimism of the untried pairs? The "
            "chapter's section on the 200-step cap measures all three (the episode at which half the runs "
            "first reach the goal, and the greedy tests of the two capped variants): compare your reasoning "
            "with it there.")
    return passed(ex, "All three predictions match the stored study.")
