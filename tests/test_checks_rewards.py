"""The checkers of chapter 11 pass a correct answer, fail a wrong one helpfully, and spot a stub."""

import numpy as np
import pytest
from checker_contract import checker_contract, stub  # noqa: F401

from cartpole_course import checks
from cartpole_course.checks import CheckFailed, NotAttempted
from cartpole_course.checks import rewards as reward_checks


# ------------------------------------------------------------ correct answers
def balance_ok(state, action, next_state, x0=0.0):
    x, v, th = next_state[..., 0], next_state[..., 1], next_state[..., 2]
    return 1 - 0.5 * np.abs(x - x0) - np.abs(th) - 0.1 * np.abs(v)


def oscillation_ok(state, action, next_state, reversal="<", doubled=0.1, edge="abs", speed="next", slow=0.1):
    prev_v = state[..., 1]
    x, v, th = next_state[..., 0], next_state[..., 1], next_state[..., 2]
    penalty = np.abs(th) * np.where(np.abs(th) > doubled, 2.0, 1.0)
    flipped = prev_v * v < 0 if reversal == "<" else prev_v * v <= 0
    direction = np.where(flipped, 1.0, slow)
    pos = np.abs(x) if edge == "abs" else x
    edge_pen = np.where(pos > 2.0, 3.0 * (pos - 2.0), 0.0) if edge else 0.0
    fast = np.abs(v) if speed == "next" else np.abs(prev_v)
    return -penalty + direction + fast - edge_pen


def slide_ok(next_state, k, checkpoints=(-1.8, 1.8), tolerance=0.05, order="reward first", cmp="<=",
             nxt="modulo", code="new"):
    cps = np.asarray(checkpoints, dtype=float)
    x, v = next_state[:, 0], next_state[:, 1]
    k = np.asarray(k)

    def reached(kk):
        d = np.abs(cps[kk] - x)
        return d <= tolerance if cmp == "<=" else d < tolerance

    hit = reached(k)
    step = (k + 1) % len(cps) if nxt == "modulo" else 1 - k
    k_new = np.where(hit, step, k)
    c = cps[k if order == "reward first" else k_new]
    dist = np.abs(c - x)
    reward = (4 - dist + (np.abs(v) > 0.5) * 1.0 - (np.abs(x) > 2.2) * 100.0
              + ((dist <= tolerance) if cmp == "<=" else (dist < tolerance)) * 500.0)
    one_hot = np.zeros((len(x), len(cps)))
    one_hot[np.arange(len(x)), k_new if code == "new" else k] = 1.0
    return reward, k_new, one_hot


def right_ok(state, action, next_state):
    return 1.0 + np.clip(next_state[..., 0], -1.0, 1.0)


# --------------------------------------------------------------- wrong answers
def balance_uses_state(state, action, next_state, x0=0.0):
    return balance_ok(next_state, action, state, x0)


def balance_sign(state, action, next_state, x0=0.0):
    return balance_ok(state, action, next_state, -x0)


def balance_no_velocity(state, action, next_state, x0=0.0):
    return 1 - 0.5 * np.abs(next_state[..., 0] - x0) - np.abs(next_state[..., 2])


def balance_not_batched(state, action, next_state, x0=0.0):
    x, v, th = next_state[0], next_state[1], next_state[2]  # rows, not components
    return 1 - 0.5 * np.abs(x - x0) - np.abs(th) - 0.1 * np.abs(v)


def osc_zero_counts(*args):
    return oscillation_ok(*args, reversal="<=")


def osc_never_doubled(*args):
    return oscillation_ok(*args, doubled=np.inf)


def osc_right_edge_only(*args):
    return oscillation_ok(*args, edge="right")


def osc_no_edge(*args):
    return oscillation_ok(*args, edge=None)


def osc_previous_speed(*args):
    return oscillation_ok(*args, speed="prev")


def osc_with_if(state, action, next_state):
    if state[..., 1] * next_state[..., 1] < 0:  # fails on a batch
        return 1.0
    return 0.1


def slide_switch_first(*args):
    return slide_ok(*args, order="switch first")


def slide_strict(*args):
    return slide_ok(*args, cmp="<")


def slide_toggle(*args):
    return slide_ok(*args, nxt="toggle")


def slide_old_code(*args):
    return slide_ok(*args, code="old")


def slide_no_switch(next_state, k, checkpoints=(-1.8, 1.8), tolerance=0.05):
    r, _, _ = slide_ok(next_state, k, checkpoints, tolerance)
    one_hot = np.zeros((len(k), len(checkpoints)))
    one_hot[np.arange(len(k)), k] = 1.0
    return r, np.asarray(k), one_hot


def slide_two_values(next_state, k, checkpoints=(-1.8, 1.8), tolerance=0.05):
    return slide_ok(next_state, k, checkpoints, tolerance)[:2]


def right_wrong_side(state, action, next_state):
    return 1.0 - np.clip(next_state[..., 0], -1.0, 1.0)


def right_unbounded(state, action, next_state):
    return 1.0 + 3.0 * next_state[..., 0]


def right_negative(state, action, next_state):
    return -1.0 + 0.5 * np.clip(next_state[..., 0], -1.0, 1.0)


def right_one_number(state, action, next_state):
    return float(np.mean(next_state[..., 0]))


CASES = [
    ("balance_reward", "11.1", balance_ok,
     [(balance_uses_state, "use `next_state`"), (balance_sign, "sign of x0"),
      (balance_no_velocity, "velocity term"), (balance_not_batched, "[..., 0]")]),
    ("oscillation_reward", "11.2", oscillation_ok,
     [(osc_zero_counts, "not <= 0"), (osc_never_doubled, "doubled when"), (osc_right_edge_only, "both ends"),
      (osc_no_edge, "edge penalty"), (osc_previous_speed, "new velocity"), (osc_with_if, "ambiguous")]),
    ("slide_step", "11.3", slide_ok,
     [(slide_switch_first, "after the switch"), (slide_strict, "not <"), (slide_toggle, "`1 - k`"),
      (slide_old_code, "before the switch"), (slide_no_switch, "did not move on"),
      (slide_two_values, "three things")]),
    ("right_side_reward", "11.4", right_ok,
     [(right_wrong_side, "pay more on the right"), (right_unbounded, "long enough"),
      (right_negative, "long enough"), (right_one_number, "should have shape")]),
]



# 11.5: Algorithm 2 paying a reversal only after a run of 0.5 m (the test's own Algorithm 2: the package's is blocked)
def sweep_ok(state, action, next_state, memory, *, osc=oscillation_ok, move="always", first="state"):
    start = (state[..., 0] if first == "state" else np.zeros(state.shape[:-1])) if memory is None else memory
    x = next_state[..., 0]
    reversal = state[..., 1] * next_state[..., 1] < 0
    paid = reversal & (np.abs(x - start) >= 0.5)
    reward = osc(state, action, next_state) - np.where(reversal & ~paid, 0.9, 0.0)
    return reward, np.where(paid if move == "paid" else reversal, x, start)


def sweep_every_reversal(state, action, next_state, memory):
    return oscillation_ok(state, action, next_state), memory


def sweep_never_paid(state, action, next_state, memory):  # the run's start forgotten: measured over one step
    return sweep_ok(state, action, next_state, state[..., 0])


def sweep_moved_when_paid(state, action, next_state, memory):
    return sweep_ok(state, action, next_state, memory, move="paid")


def sweep_from_zero(state, action, next_state, memory):
    return sweep_ok(state, action, next_state, memory, first="zero")


def sweep_previous_speed(state, action, next_state, memory):
    return sweep_ok(state, action, next_state, memory, osc=lambda s, a, s2: oscillation_ok(s, a, s2, speed="prev"))


def sweep_reward_only(state, action, next_state, memory):
    return sweep_ok(state, action, next_state, memory)[0]


CASES.append(("sweep_reward", "11.5", sweep_ok,
              [(sweep_every_reversal, "Algorithm 2 unchanged"), (sweep_never_paid, "remembered from one step"),
               (sweep_moved_when_paid, "paid or not"), (sweep_from_zero, "where the episode starts"),
               (sweep_previous_speed, "not reversals"), (sweep_reward_only, "a pair (reward, memory)")]))


globals().update(checker_contract(reward_checks, CASES))


def test_hand_computed_oscillation_cases_agree_with_the_package():
    from cartpole_course.rl import oscillation_reward

    for label, prev_v, nxt, expected in reward_checks.OSCILLATION_CASES:
        prev = np.array([0.0, prev_v, 0.0, 0.0])
        assert oscillation_reward(prev, 0, np.array(nxt)) == pytest.approx(expected, abs=1e-12), label


def test_slide_trajectories_switch_at_the_exact_tolerance():
    from cartpole_course.rl import SlideReward

    xs = reward_checks._slide_trajectories((-1.0, 1.0), 0.25)
    assert np.abs(xs[:, 0]).max() == 0.75  # the turning points are exactly 0.25 from the checkpoints
    ref = SlideReward((-1.0, 1.0), 0.25)
    k = ref.reset(1)
    switches = 0
    for x in xs[:, 0]:
        s2 = np.array([[x, 0.0, 0.0, 0.0]])
        _, k_next = ref.step(s2, np.zeros(1, dtype=np.int64), s2, k)
        switches += int(k_next[0] != k[0])
        k = k_next
    assert switches > 10


def test_search_is_deterministic_and_depends_on_the_reward():
    from cartpole_course.rl import Reward

    reward = Reward("right", right_ok)
    a = reward_checks.linear_policy_search(reward, 0, iterations=3, population=16, elite=4, episodes=2, steps=50)
    b = reward_checks.linear_policy_search(reward, 0, iterations=3, population=16, elite=4, episodes=2, steps=50)
    c = reward_checks.linear_policy_search(Reward("wrong", right_wrong_side), 0, iterations=3, population=16,
                                           elite=4, episodes=2, steps=50)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_sweep_motions_tell_the_designs_apart():
    """11.5's motions pay some reversals and not others, and every mistake of its hints differs from the answer."""
    states = reward_checks._sweep_paths()
    expected = reward_checks._drive(reward_checks.sweep_reference, states)
    reversal = states[:-1, :, 1] * states[1:, :, 1] < 0
    algorithm_2 = reward_checks._sweep_mistakes(states)[0][0]
    paid = np.isclose(expected, algorithm_2) & reversal
    assert paid.any() and (reversal & ~paid).any()
    assert not paid[:, 1].any() and not paid[:, 2].any()  # the jitter and the creep are never paid
    for wrong, _ in reward_checks._sweep_mistakes(states):
        assert not np.allclose(wrong, expected)


def test_no_sweep_run_ends_near_the_threshold():
    """No run of 11.5's motions ends within 1 mm of 0.5 m, so that >= and > agree and rounding cannot decide."""
    states = reward_checks._sweep_paths()
    start = states[0, :, 0]
    for t in range(states.shape[0] - 1):
        reversal = states[t, :, 1] * states[t + 1, :, 1] < 0
        x = states[t + 1, :, 0]
        assert np.all(np.abs(np.abs(x - start)[reversal] - reward_checks.SWEEP_RUN) > 1e-3)
        start = np.where(reversal, x, start)
