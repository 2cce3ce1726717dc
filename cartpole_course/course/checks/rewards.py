"""Checkers for the exercises of chapter 11, "Reward design".

Each checker calls the student's function through
:func:`~cartpole_course.checks._core.call_student`, compares the answer with the
package's rewards (:mod:`cartpole_course.rewards`) and either prints
``✓ Exercise 9.N passed.`` or raises :class:`CheckFailed` with what was
expected, what came back and a hint. The last one trains a short, seeded
REINFORCE run with the student's reward (a few seconds, the same result every
time).
"""

from __future__ import annotations

import numpy as np

from ._core import CheckFailed, NotAttempted, call_student, compare_arrays, passed
from ._block import answers

__all__ = ["balance_reward", "oscillation_reward", "slide_step", "right_side_reward", "sweep_reward"]


def _then(remark: str, hint: str) -> str:
    """A specific remark, then the general hint (as a new sentence)."""
    return f"{remark} {hint[:1].upper()}{hint[1:]}"


def _call(fn, *args, exercise, hint, **kwargs):
    """:func:`call_student`, with the hint (and a word on the usual cause) added when the code crashes."""
    try:
        return call_student(fn, *args, exercise=exercise, **kwargs)
    except NotAttempted:
        raise
    except CheckFailed as exc:
        cause = exc.__cause__
        if cause is None:  # a failure of a checker inside, already explained
            raise
        remark = ""
        if isinstance(cause, ValueError) and "ambiguous" in str(cause):
            remark = (" An `if` on a whole array is ambiguous: the rewards are computed for a batch, so "
                      "choose values elementwise with np.where(condition, a, b).")
        elif isinstance(cause, IndexError):
            remark = (" Index the components of a batch of states with [..., i] (next_state[..., 0] is every "
                      "position), not with [i] (next_state[0] is the first transition).")
        raise CheckFailed(f"{exc}.{remark} Hint: {hint}") from cause


def _as_array(got, shape, *, exercise, what, hint):
    """``got`` as a float array of ``shape``, or a readable failure."""
    try:
        arr = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        raise CheckFailed(f"Exercise {exercise}: {what} should be numbers, got {got!r}. Hint: {hint}") from None
    if arr.shape != tuple(shape):
        extra = ""
        if arr.shape == () and shape:
            extra = " You returned one number: index with [..., 0] (not [0]) so that every row gets its reward."
        elif arr.ndim >= 1 and arr.shape[-1] == 4:
            extra = (" Did you index rows instead of components? next_state[0] is the first transition; "
                     "its position is next_state[..., 0].")
        raise CheckFailed(f"Exercise {exercise}: {what} should have shape {tuple(shape)}, got shape "
                          f"{arr.shape}.{extra} Hint: {hint}")
    return arr


def _first_mismatch(got, expected, candidates, hint):
    """The hint, led by the remark of the first candidate mistake that ``got`` reproduces."""
    if np.allclose(got, expected, rtol=1e-9, atol=1e-12):
        return hint
    for wrong, remark in candidates:
        if np.allclose(got, wrong, rtol=1e-9, atol=1e-12):
            return _then(remark, hint)
    return hint


def _random_transitions(rng, shape, scale=(1.2, 1.5, 0.15, 1.0)):
    state = rng.normal(scale=scale, size=(*shape, 4))
    next_state = rng.normal(scale=scale, size=(*shape, 4))
    return state, np.zeros(shape, dtype=np.int64), next_state


# --------------------------------------------------------------------- 11.1
@answers("cartpole_course.rewards.balance_reward", "cartpole_course.rewards.get_reward")
def balance_reward(fn) -> None:
    """Check ``fn(state, action, next_state, x0=0.0) -> reward (...)`` against report 001's Algorithm 1."""
    from ...system.rewards import balance_reward as reference

    ex = "11.1"
    hint = ("the reward is 1 - 0.5 |x - x0| - |theta| - 0.1 |x_dot|, taken from next_state (the state "
            "the step reached), for every row: x = next_state[..., 0], x_dot = next_state[..., 1], "
            "theta = next_state[..., 2]; use np.abs.")
    prev = np.array([[2.0, 2.0, 0.2, 1.0], [0.0, -1.0, 0.0, 0.5]])
    hand = np.array([[0.5, -1.0, 0.1, 0.3], [-1.2, 0.4, -0.05, 0.0]])
    # by hand, x0 = 0:  1 - 0.5 * 0.5 - 0.1 - 0.1 * 1.0 = 0.55  and  1 - 0.5 * 1.2 - 0.05 - 0.1 * 0.4 = 0.31
    #          x0 = -1: 1 - 0.5 * 1.5 - 0.1 - 0.1 * 1.0 = 0.05  and  1 - 0.5 * 0.2 - 0.05 - 0.1 * 0.4 = 0.81
    label = "the transitions to [0.5, -1, 0.1, 0.3] and [-1.2, 0.4, -0.05, 0]"
    cases = [(f"{label} with x0 = 0", prev, hand, 0.0, np.array([0.55, 0.31])),
             (f"{label} with x0 = -1", prev, hand, -1.0, np.array([0.05, 0.81]))]
    rng = np.random.default_rng(81)
    for shape, x0 in (((50,), 0.0), ((50,), -1.0), ((3, 5), 0.7)):
        s, _, s2 = _random_transitions(rng, shape)
        cases.append((f"a batch of shape {shape} with x0 = {x0:g}", s, s2, x0, reference(s, None, s2, x0=x0)))
    for label, s, s2, x0, expected in cases:
        a = np.zeros(s.shape[:-1], dtype=np.int64)
        got = _call(fn, s.copy(), a, s2.copy(), x0=x0, exercise=ex, hint=hint)
        what = f"the reward of {label}"
        g = _as_array(got, expected.shape, exercise=ex, what=what, hint=hint)
        x, v, th = s2[..., 0], s2[..., 1], s2[..., 2]
        candidates = [
            (reference(s2, None, s, x0=x0), "your reward uses `state` (before the step); use `next_state`."),
            (1 - 0.5 * np.abs(x + x0) - np.abs(th) - 0.1 * np.abs(v),
             "the sign of x0 is flipped: the distance to the target is |x - x0|."),
            (1 - 0.5 * np.abs(x - x0) - np.abs(th), "the velocity term -0.1 |x_dot| is missing."),
            (1 - 0.5 * np.abs(x - x0) - np.abs(th) - 0.1 * np.abs(s2[..., 3]),
             "the last term uses theta_dot (index 3); it is the cart's velocity x_dot (index 1)."),
            (1 - 0.5 * (x - x0) - th - 0.1 * v, "take absolute values: a deviation on either side is penalised."),
        ]
        compare_arrays(g, expected, exercise=ex, what=what, hint=_first_mismatch(g, expected, candidates, hint),
                       rtol=1e-9, atol=1e-12)
    return passed(ex, f"Your reward matches report 001's Algorithm 1 on {len(cases)} cases, two by hand.")


# --------------------------------------------------------------------- 11.2
#: Hand-computed transitions of Exercise 11.2: (label, previous x_dot, next state, reward).
OSCILLATION_CASES = (
    ("a reversal (x_dot 0.5 -> -0.4)", 0.5, (0.3, -0.4, 0.05, 0.0), 1.0 + 0.4 - 0.05),
    ("no reversal (x_dot 0.5 -> 0.4)", 0.5, (0.3, 0.4, 0.05, 0.0), 0.1 + 0.4 - 0.05),
    ("a large angle (theta = 0.15 > 0.1)", 0.5, (0.0, 0.4, 0.15, 0.0), 0.1 + 0.4 - 2 * 0.15),
    ("a negative large angle (theta = -0.12)", -0.3, (0.0, -0.4, -0.12, 0.0), 0.1 + 0.4 - 2 * 0.12),
    ("the right edge (x = 2.2)", 0.5, (2.2, 0.4, 0.0, 0.0), 0.1 + 0.4 - 3 * 0.2),
    ("the left edge (x = -2.3) with a reversal", 0.5, (-2.3, -0.4, 0.0, 0.0), 1.0 + 0.4 - 3 * 0.3),
    ("a start from rest (x_dot 0 -> -0.4): not a reversal", 0.0, (0.0, -0.4, 0.0, 0.0), 0.1 + 0.4),
    ("a stop (x_dot 0.4 -> 0): not a reversal", 0.4, (0.0, 0.0, 0.0, 0.0), 0.1),
)


@answers("cartpole_course.rewards.oscillation_reward", "cartpole_course.rewards.get_reward")
def oscillation_reward(fn) -> None:
    """Check ``fn(state, action, next_state) -> reward (...)`` against report 001's Algorithm 2."""
    from ...system.rewards import oscillation_reward as reference

    ex = "11.2"
    hint = ("with x, x_dot, theta from next_state and the previous velocity state[..., 1]: the angle "
            "penalty is |theta|, doubled when |theta| > 0.1; the direction term is 1 when the two "
            "velocities have strictly opposite signs (product < 0) and 0.1 otherwise; add |x_dot|; "
            "subtract 3 (|x| - 2) when |x| > 2. Use np.where, not `if`, so that a batch works.")
    n = len(OSCILLATION_CASES)
    prev = np.zeros((n, 4))
    prev[:, 1] = [c[1] for c in OSCILLATION_CASES]
    prev[:, 0] = 1.0  # the previous position and angle do not matter
    prev[:, 2] = 0.3
    nxt = np.array([c[2] for c in OSCILLATION_CASES])
    hand = np.array([c[3] for c in OSCILLATION_CASES])
    rng = np.random.default_rng(82)
    s, _, s2 = _random_transitions(rng, (200,), scale=(1.6, 1.0, 0.12, 1.0))
    s2[:20, 1] = 0.0  # some exact zeros
    batches = [("the hand-computed transitions", prev, nxt, hand),
               ("a random batch of 200 transitions", s, s2, reference(s, None, s2))]
    for label, p, q, expected in batches:
        got = _call(fn, p.copy(), np.zeros(len(p), dtype=np.int64), q.copy(), exercise=ex, hint=hint)
        g = _as_array(got, expected.shape, exercise=ex, what=f"the rewards of {label}", hint=hint)
        if np.allclose(g, expected, rtol=1e-9, atol=1e-12):
            continue
        bad = np.flatnonzero(~np.isclose(g, expected, rtol=1e-9, atol=1e-12))
        remark = _oscillation_diagnosis(p, q, g, expected)
        if label.startswith("the hand"):
            lines = [f"  {OSCILLATION_CASES[i][0]}: expected {expected[i]:.4f}, got {g[i]:.4f}" for i in bad]
            raise CheckFailed(f"Exercise {ex}: {len(bad)} of {n} hand-computed rewards are not right:\n"
                              + "\n".join(lines) + "\nHint: " + (_then(remark, hint) if remark else hint))
        compare_arrays(g, expected, exercise=ex, what=f"the rewards of {label}",
                       hint=_then(remark, hint) if remark else hint, rtol=1e-9, atol=1e-12)
    return passed(ex, f"Your reward matches report 001's Algorithm 2 on {n} hand-computed transitions "
                      "and a random batch.")


def _oscillation_diagnosis(prev, nxt, got, expected) -> str:
    x, v, th = nxt[..., 0], nxt[..., 1], nxt[..., 2]
    pv = prev[..., 1]
    ang = np.where(np.abs(th) > 0.1, 2.0, 1.0) * np.abs(th)
    edge = np.where(np.abs(x) > 2.0, 3.0 * (np.abs(x) - 2.0), 0.0)
    d = np.where(pv * v < 0, 1.0, 0.1)
    variants = [
        (np.where(pv * v <= 0, 1.0, 0.1) + np.abs(v) - ang - edge,
         "a velocity of exactly zero is not a change of direction: test prev_x_dot * x_dot < 0, not <= 0."),
        (d + np.abs(v) - np.abs(th) - edge, "the angle penalty is doubled when |theta| > 0.1."),
        (d + np.abs(v) - 2 * np.abs(th) - edge, "the angle penalty is doubled only when |theta| > 0.1."),
        (d + np.abs(v) - ang, "the edge penalty 3 (|x| - 2) for |x| > 2 is missing."),
        (d + np.abs(v) - ang - np.where(x > 2.0, 3.0 * (x - 2.0), 0.0),
         "the edge penalty applies at both ends of the track: use |x|."),
        (d + np.abs(pv) - ang - edge, "the speed term is the new velocity |next_state[..., 1]|."),
        (np.where(pv * v < 0, 1.0, 0.0) + np.abs(v) - ang - edge, "without a reversal the direction term is 0.1."),
    ]
    for wrong, remark in variants:
        if np.allclose(got, wrong, rtol=1e-9, atol=1e-12) and not np.allclose(wrong, expected):
            return remark
    return ""


# --------------------------------------------------------------------- 11.3
def _slide_trajectories(checkpoints, tolerance, steps=240):
    """Cart positions, shape (steps, 3), that visit the checkpoints in turn.

    With a tolerance of 0.25 the first trajectory is a triangle wave in steps of
    0.25 m: its turning points are exactly ``tolerance`` away from the outer
    checkpoints (exact in floating point), where ``<=`` and ``<`` differ.
    """
    lo, hi = float(min(checkpoints)), float(max(checkpoints))
    t = np.arange(steps)
    wave = 0.5 * (lo + hi) - 0.525 * (hi - lo) * np.sin(2 * np.pi * t / 80.0)
    xs = np.stack([wave, np.roll(wave, 13), np.clip(0.9 * wave, -2.3, 2.3)], axis=1)
    if tolerance == 0.25:
        ramp = np.concatenate([-0.25 * np.arange(4), -0.5 + 0.25 * np.arange(6), 0.5 - 0.25 * np.arange(6)])
        xs[:, 0] = np.resize(ramp, steps)  # 0, -0.25, -0.5, -0.75 (reached), -0.5, ..., 0.75 (reached), ...
    return xs


@answers(
    "cartpole_course.rewards.slide_reward",
    "cartpole_course.rewards.SlideReward.step",
    "cartpole_course.rewards.SlideReward.extras",
    "cartpole_course.rewards.SlideReward.__call__",
    "cartpole_course.rewards.get_reward",
)
def slide_step(fn) -> None:
    """Check ``fn(next_state, k, checkpoints, tolerance) -> (reward, new_k, one_hot)``
    step by step along trajectories, against :class:`cartpole_course.rl.SlideReward`."""
    from ...system.rewards import SlideReward

    ex = "11.3"
    hint = ("compute Eq. 3 with the checkpoint C_k the cart is heading for (k before the switch, so the "
            "step that reaches it gets the +500); a checkpoint is reached when |C_k - x| <= tolerance; "
            "then k moves on to (k + 1) % len(checkpoints); the one-hot has a 1 in column new_k.")
    cases = [((-1.8, 1.8), 0.05), ((-1.0, 1.0), 0.25), ((-1.5, 0.0, 1.5), 0.1)]
    checked = switches = 0
    for cps, tol in cases:
        ref = SlideReward(cps, tol)
        xs = _slide_trajectories(cps, tol)
        T, N = xs.shape
        k_ref = ref.reset(N)
        k = k_ref.copy()
        for t in range(T):
            s2 = np.zeros((N, 4))
            s2[:, 0] = xs[t]
            s2[:, 1] = 0.8 * np.cos(t / 7.0) * np.arange(1, N + 1)  # the speed bonus changes too
            s = np.zeros((N, 4))
            r_exp, k_next = ref.step(s, np.zeros(N, dtype=np.int64), s2, k_ref)
            h_exp = ref.extras(k_next)
            got = _call(fn, s2.copy(), k.copy(), cps, tol, exercise=ex, hint=hint)
            if not (isinstance(got, tuple) and len(got) == 3):
                raise CheckFailed(f"Exercise {ex}: slide_step should return three things, (reward, new_k, "
                                  f"one_hot); got {type(got).__name__}. Hint: {hint}")
            where = (f"at step {t} (checkpoints {list(cps)}, tolerance {tol}; x = {np.round(xs[t], 3).tolist()}, "
                     f"k = {k.tolist()})")
            r = _as_array(got[0], (N,), exercise=ex, what=f"the reward {where}", hint=hint)
            k_new = _as_array(got[1], (N,), exercise=ex, what=f"new_k {where}", hint=hint)
            h = _as_array(got[2], (N, len(cps)), exercise=ex, what=f"the one-hot {where}", hint=hint)
            this_hint = hint
            if not np.allclose(r, r_exp, rtol=1e-9, atol=1e-9):
                late = ref(s, None, s2, k_next)
                if not np.array_equal(k_next, k_ref) and np.allclose(r, late, rtol=1e-9, atol=1e-9):
                    this_hint = _then("your reward uses the checkpoint after the switch, so reaching a "
                                      "checkpoint never pays the +500: compute the reward first.", hint)
                elif np.any(np.isclose(np.abs(r - r_exp), 500.0)):
                    this_hint = _then("the +500 bonus is wrong here: reached means |C_k - x| <= tolerance "
                                      "(<=, not <).", hint)
            compare_arrays(r, r_exp, exercise=ex, what=f"the reward {where}", hint=this_hint, rtol=1e-9, atol=1e-9)
            if not np.array_equal(k_new, k_next):
                this_hint = hint
                moved = k_next != k_ref
                if np.array_equal(k_new, k_ref) and moved.any():
                    this_hint = _then("the cart reached its checkpoint but k did not move on.", hint)
                elif len(cps) > 2 and np.array_equal(k_new, np.where(moved, 1 - k_ref, k_ref)):
                    this_hint = _then("with three checkpoints `1 - k` is not the next one: use "
                                      "(k + 1) % len(checkpoints).", hint)
                elif np.any(k_new >= len(cps)):
                    this_hint = _then("k must wrap around to 0 after the last checkpoint: use % len(checkpoints).",
                                      hint)
                raise CheckFailed(f"Exercise {ex}: new_k {where} is not right.\n  expected: {k_next.tolist()}\n"
                                  f"  got:      {k_new.astype(int).tolist()}\nHint: {this_hint}")
            if not np.array_equal(h, h_exp):
                this_hint = hint
                if np.array_equal(h, ref.extras(k_ref)):
                    this_hint = _then("your one-hot codes k before the switch; it should code new_k, the "
                                      "target from now on.", hint)
                elif np.array_equal(h, h_exp[:, ::-1]):
                    this_hint = _then("your one-hot is reversed: column k holds the 1.", hint)
                compare_arrays(h, h_exp, exercise=ex, what=f"the one-hot {where}", hint=this_hint)
            switches += int(np.sum(k_next != k_ref))
            k_ref, k = k_next, k_new.astype(np.int64)
            checked += 1
    return passed(ex, f"Your slide step follows cartpole_course.rl.SlideReward for {checked} steps of three "
                      f"environments ({switches} checkpoint switches), with two and three checkpoints.")


# --------------------------------------------------------------------- 11.4
#: The learner of Exercise 11.4: the cross-entropy method over linear policies.
SEARCH = {"runs": (0, 1, 2), "iterations": 20, "population": 64, "elite": 10, "episodes": 4, "steps": 300,
          "eval_episodes": 10, "eval_steps": 500}
#: What the policy found for each run must achieve: mean episode length, fraction of time at x > 0.
RIGHT_SIDE_TARGETS = {"min_length": 400.0, "min_right": 0.8}


def __getattr__(name):
    # the learner of 11.4 lives in rl/ (it loads torch's package, so only on first use)
    if name in ("linear_policy_search", "linear_rollouts"):
        from ...rl import cross_entropy

        return getattr(cross_entropy, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def right_side_search(reward):
    """Run :data:`SEARCH` with ``reward``: per run, ``(mean_length, fraction_of_time_at_x_>_0)``."""
    from ...rl.cross_entropy import linear_policy_search, linear_rollouts

    cfg = SEARCH
    out = []
    for run in cfg["runs"]:
        theta = linear_policy_search(reward, run, iterations=cfg["iterations"], population=cfg["population"],
                                     elite=cfg["elite"], episodes=cfg["episodes"], steps=cfg["steps"])
        _, lengths, x = linear_rollouts(theta[None], reward, cfg["eval_episodes"], cfg["eval_steps"],
                                        seed=5000 + run)
        seen = np.isfinite(x)
        out.append((float(lengths.mean()), float(np.mean(x[seen] > 0))))
    return out


@answers()  # a design exercise: the package holds no answer to it
def right_side_reward(fn) -> None:
    """Check a reward ``fn(state, action, next_state) -> reward (...)`` that keeps the cart at x > 0.

    The reward is called on a batch (one finite number per transition; more on
    the right than on the left), then a short training on it: the cross-entropy
    method over linear policies, three seeded runs (:data:`SEARCH`, about a
    second each). Each run's policy must meet :data:`RIGHT_SIDE_TARGETS` over
    500-step episodes.
    """
    from ...rl import Reward

    ex = "11.4"
    hint = ("pay for staying alive (a positive reward every step, so that falling early costs reward) and "
            "pay more on the right, e.g. a reward that grows with x up to some point, or peaks at some "
            "x > 0. Keep it bounded: a reward that grows all the way to the edge sends the cart off the "
            "track.")
    rng = np.random.default_rng(84)
    s, a, s2 = _random_transitions(rng, (64,))
    g = _as_array(_call(fn, s.copy(), a.copy(), s2.copy(), exercise=ex, hint=hint), (64,), exercise=ex,
                  what="your reward of a batch of 64 transitions", hint=hint)
    if not np.all(np.isfinite(g)):
        raise CheckFailed(f"Exercise {ex}: your reward gives non-finite values (nan or inf). Hint: {hint}")
    at = {}
    for x in (-1.0, 1.0):
        state = np.array([[x, 0.0, 0.0, 0.0]])
        at[x] = _as_array(_call(fn, state, np.zeros(1, dtype=np.int64), state.copy(), exercise=ex, hint=hint),
                          (1,),
                          exercise=ex, what=f"your reward at x = {x:+g}", hint=hint)[0]
    if not at[1.0] > at[-1.0]:
        raise CheckFailed(f"Exercise {ex}: with the pole upright and the cart at rest your reward is {at[1.0]:.3g} "
                          f"at x = +1 and {at[-1.0]:.3g} at x = -1; it should pay more on the right. Hint: {hint}")

    def student_reward(state, action, next_state):
        return _call(fn, state, action, next_state, exercise=ex, hint=hint)

    runs = right_side_search(Reward("right_side", student_reward))
    target = RIGHT_SIDE_TARGETS
    steps = SEARCH["eval_steps"]
    table = "\n".join(f"  run {i}: balances {n:.0f} of {steps} steps, x > 0 {100 * f:.0f} % of the time"
                      for i, (n, f) in enumerate(runs))
    short = [n for n, _ in runs if n < target["min_length"]]
    left = [f for _, f in runs if f < target["min_right"]]
    if short:
        raise CheckFailed(
            f"Exercise {ex}: the policies trained on your reward do not keep the pole up long enough "
            f"(at least {target['min_length']:.0f} of {steps} steps on average are needed):\n{table}\n"
            "Falling early may pay under your reward (negative rewards, or a bonus that is worth "
            f"leaving the track for). Hint: {hint}")
    if left:
        raise CheckFailed(
            f"Exercise {ex}: the policies trained on your reward do not stay on the right (x > 0 at least "
            f"{100 * target['min_right']:.0f} % of the time is needed):\n{table}\nHint: {hint}")
    return passed(ex, f"Three short trainings on your reward (cross-entropy method, linear policies) each "
                      f"balance for at least {min(n for n, _ in runs):.0f} of {steps} steps with the cart "
                      f"at x > 0 at least {100 * min(f for _, f in runs):.0f} % of the time.")


# -------------------------------------------------------------------- 11.5
#: The shortest run (m) whose reversal earns Algorithm 2's bonus in exercise 11.5.
SWEEP_RUN = 0.5


def sweep_reference(state, action, next_state, memory):
    """Exercise 11.5's reward: Algorithm 2, paying a reversal only at the end of a run of at least 0.5 m.

    ``memory`` is the position at the last reversal, one per environment (None at an episode's first
    step, when the first run starts at ``state``'s position). Returns ``(reward, memory)``.
    """
    from ...system.rewards import oscillation_reward as algorithm_2

    state, next_state = np.asarray(state, dtype=float), np.asarray(next_state, dtype=float)
    start = state[..., 0] if memory is None else np.asarray(memory, dtype=float)
    x = next_state[..., 0]
    reversal = state[..., 1] * next_state[..., 1] < 0.0
    unpaid = reversal & (np.abs(x - start) < SWEEP_RUN)
    return algorithm_2(state, action, next_state) - np.where(unpaid, 0.9, 0.0), np.where(reversal, x, start)


def _sweep_paths(steps=160, dt=0.02):
    """States (steps + 1, 6, 4) of six made-up motions: sweeps, jitter, a creep, an offset start, two random.

    Within a segment the speed wanders by up to 10 % about the segment's; the velocity changes sign from
    one segment to the next, so every segment after the first starts with a reversal. No run ends within
    1 mm of 0.5 m (no ties; tests/test_checks_rewards.py checks it).
    """
    rng = np.random.default_rng(115)
    plans = [(0.0, [(1.0, 40)] * 8),                    # sweeps of 0.8 m: every reversal paid
             (0.0, [(0.09, 1)] * (steps + 1)),          # jitter on the spot: none paid
             (-0.6, [(1.0, 10), (1.0, 5)] * 16),         # creeps right 0.1 m a turn in runs of 0.2 and 0.1 m
             (0.6, [(1.0, 15)] + [(1.0, 45)] * 8),      # starts at 0.6: the first run is 0.3 m, not 0.9 m
             None, None]
    states = np.zeros((steps + 1, len(plans), 4))
    for j, plan in enumerate(plans):
        if plan is None:
            plan = (float(rng.uniform(-1.0, 1.0)),
                    [(float(rng.uniform(0.3, 1.6)), int(rng.integers(1, 45))) for _ in range(steps)])
        x, plan = plan
        v = np.concatenate([np.full(k, speed * (-1.0) ** i) for i, (speed, k) in enumerate(plan)])[:steps + 1]
        v = v * rng.uniform(0.9, 1.1, size=v.shape)
        states[:, j, 1] = v
        states[:, j, 0] = x + np.concatenate([[0.0], np.cumsum(v[1:] * dt)])
    states[:, :, 2] = rng.normal(scale=0.08, size=states.shape[:2])
    states[:, :, 3] = rng.normal(scale=0.5, size=states.shape[:2])
    return states


class _Drive:
    """The student's ``fn(state, action, next_state, memory)`` driven along ``states``, memory fed back, as one call.

    ``__globals__`` is the student's, so that blocking cleans the student's namespace as for ``fn`` itself.
    """

    def __init__(self, fn, exercise, hint):
        self.fn, self.exercise, self.hint = fn, exercise, hint

    @property
    def __globals__(self):
        return getattr(self.fn, "__globals__", None)

    def __call__(self, states):
        memory, out = None, []
        n = states.shape[1]
        for t in range(states.shape[0] - 1):
            got = self.fn(states[t].copy(), np.zeros(n, dtype=np.int64), states[t + 1].copy(), memory)
            if not isinstance(got, tuple) or len(got) != 2:
                raise CheckFailed(f"Exercise {self.exercise}: return a pair (reward, memory), got {got!r}. "
                                  f"Hint: {self.hint}")
            reward, memory = got
            out.append(_as_array(reward, (n,), exercise=self.exercise, what=f"the rewards of step {t}",
                                 hint=self.hint))
        return np.array(out)


def _drive(step, states):
    memory, out = None, []
    for t in range(states.shape[0] - 1):
        reward, memory = step(states[t], np.zeros(states.shape[1], dtype=np.int64), states[t + 1], memory)
        out.append(reward)
    return np.array(out)


def _sweep_mistakes(states):
    """(rewards along ``states``, remark) of the usual wrong designs."""
    from ...system.rewards import oscillation_reward as algorithm_2

    def every_reversal(s, a, s2, memory):
        return algorithm_2(s, a, s2), memory

    def never(s, a, s2, memory):
        return algorithm_2(s, a, s2) - np.where(s[..., 1] * s2[..., 1] < 0, 0.9, 0.0), memory

    def moved_when_paid(s, a, s2, memory):
        start = s[..., 0] if memory is None else memory
        reversal = s[..., 1] * s2[..., 1] < 0
        paid = reversal & (np.abs(s2[..., 0] - start) >= SWEEP_RUN)
        return algorithm_2(s, a, s2) - np.where(reversal & ~paid, 0.9, 0.0), np.where(paid, s2[..., 0], start)

    def from_zero(s, a, s2, memory):
        return sweep_reference(s, a, s2, np.zeros(s.shape[:-1]) if memory is None else memory)

    return [(_drive(every_reversal, states), "you pay every reversal, jitter included: that is Algorithm 2 "
             "unchanged. The memory must decide whether the run that ends here was long enough."),
            (_drive(never, states), "no reversal ever earned the bonus, not even at the end of a 0.8 m sweep: "
             "the start of the run must be remembered from one step to the next (return it as the memory, and "
             "the checker hands it back)."),
            (_drive(moved_when_paid, states), "a run ends at every reversal, paid or not: move the run's start "
             "at each reversal. Moved only when the bonus is paid, a cart that jitters while it creeps 0.5 m "
             "gets paid for the creep."),
            (_drive(from_zero, states), "the first run starts where the episode starts (the position in "
             "`state` at the first step, when the memory is None), not at x = 0.")]


@answers("cartpole_course.rewards.oscillation_reward", "cartpole_course.rewards.get_reward",
         "cartpole_course.checks.rewards.sweep_reference")  # Algorithm 2 is 11.2's answer: reuse your own
def sweep_reward(fn) -> None:
    """Check ``fn(state, action, next_state, memory) -> (reward, memory)`` driven along six made-up motions.

    The checker feeds back the memory the function returns (None at the first step) and compares the
    rewards of every step with :func:`sweep_reference` (to 1e-9).
    """
    ex = "11.5"
    hint = ("a run is the motion between two reversals. Remember, for each environment, where the current run "
            "started (the position at the last reversal, or the episode's first position while the memory is "
            f"None); at a reversal, pay the direction term 1 only if |x - start| >= {SWEEP_RUN} (0.1 otherwise) "
            "and start a new run at x, paid or not. Every other term, and every step that is not a reversal, "
            "is Algorithm 2's.")
    states = _sweep_paths()
    expected = _drive(sweep_reference, states)
    got = call_student(_Drive(fn, ex, hint), states, exercise=ex)
    if not np.allclose(got, expected, rtol=1e-9, atol=1e-9):
        this_hint = _first_mismatch(got, expected, _sweep_mistakes(states), hint)
        if this_hint == hint:
            reversal = states[:-1, :, 1] * states[1:, :, 1] < 0
            if not np.allclose(got[~reversal], expected[~reversal], rtol=1e-9, atol=1e-9):
                this_hint = _then("your reward is wrong at steps that are not reversals: there it must be "
                                  "Algorithm 2's (exercise 11.2).", hint)
        t, j = np.argwhere(~np.isclose(got, expected, rtol=1e-9, atol=1e-9))[0]
        raise CheckFailed(f"Exercise {ex}: along motion {j + 1} of 6, at step {t}, the reward should be "
                          f"{expected[t, j]:.4f}, got {got[t, j]:.4f} (velocity {states[t, j, 1]:+.2f} -> "
                          f"{states[t + 1, j, 1]:+.2f} m/s, x = {states[t + 1, j, 0]:.3f} m). Hint: {this_hint}")
    paid = int(np.sum(np.isclose(expected - _sweep_mistakes(states)[1][0], 0.9)))
    return passed(ex, f"Your reward matches on six motions ({expected.size} steps, {paid} paid reversals).")
