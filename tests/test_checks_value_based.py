"""The checkers of chapter 9 pass a correct answer, fail a wrong one helpfully, and spot a stub."""

import numpy as np
import pytest
from checker_contract import checker_contract, one_message_for_every_wrong_answer, stub  # noqa: F401

from cartpole_course import checks
from cartpole_course.checks import CheckFailed
from cartpole_course.checks import value_based as vb_checks
from cartpole_course.studies import RESULTS


# ------------------------------------------------------------ correct answers
def tile_indices_ok(state, low, high, n_tilings, tiles_per_dim):
    d = len(state)
    s = np.clip(state, low, high)
    w = (high - low) / tiles_per_dim
    out = []
    for t in range(n_tilings):
        offsets = ((2 * np.arange(d) + 1) * t % n_tilings) / n_tilings
        c = np.floor((s - low) / w + offsets).astype(int)
        out.append(t * (tiles_per_dim + 1) ** d + int(np.ravel_multi_index(c, (tiles_per_dim + 1,) * d)))
    return out


def update_ok(w, tiles, a, rewards, boot_tiles, boot_a, alpha, gamma):
    w = w.copy()
    G = sum(gamma ** k * r for k, r in enumerate(rewards))
    if boot_tiles is not None:
        G += gamma ** len(rewards) * w[boot_a, boot_tiles].sum()
    w[a, tiles] += alpha / len(tiles) * (G - w[a, tiles].sum())
    return w


def egreedy_ok(q, epsilon, rng):
    if rng.random() < epsilon:
        return int(rng.integers(len(q)))
    return int(rng.choice(np.flatnonzero(q == q.max())))


# --------------------------------------------------------------- wrong answers
def tiles_no_offsets(state, low, high, n_tilings, tiles_per_dim):
    d = len(state)
    c = np.floor((np.clip(state, low, high) - low) / ((high - low) / tiles_per_dim)).astype(int)
    return [t * (tiles_per_dim + 1) ** d + int(np.ravel_multi_index(c, (tiles_per_dim + 1,) * d))
            for t in range(n_tilings)]


def tiles_uniform(state, low, high, n_tilings, tiles_per_dim):
    d = len(state)
    s = np.clip(state, low, high)
    out = []
    for t in range(n_tilings):
        c = np.floor((s - low) / ((high - low) / tiles_per_dim) + t / n_tilings).astype(int)
        out.append(t * (tiles_per_dim + 1) ** d + int(np.ravel_multi_index(c, (tiles_per_dim + 1,) * d)))
    return out


def tiles_no_base(state, low, high, n_tilings, tiles_per_dim):
    d = len(state)
    return [i - t * (tiles_per_dim + 1) ** d for t, i in enumerate(tile_indices_ok(state, low, high, n_tilings,
                                                                                     tiles_per_dim))]


def tiles_no_clip(state, low, high, n_tilings, tiles_per_dim):
    d = len(state)
    w = (high - low) / tiles_per_dim
    out = []
    for t in range(n_tilings):
        offsets = ((2 * np.arange(d) + 1) * t % n_tilings) / n_tilings
        c = np.floor((state - low) / w + offsets).astype(int)
        out.append(t * (tiles_per_dim + 1) ** d + int(np.dot(c, [(tiles_per_dim + 1) ** (d - 1 - i)
                                                               for i in range(d)])))
    return out


def update_full_alpha(w, tiles, a, rewards, boot_tiles, boot_a, alpha, gamma):
    return update_ok(w, tiles, a, rewards, boot_tiles, boot_a, alpha * len(tiles), gamma)


def update_short_discount(w, tiles, a, rewards, boot_tiles, boot_a, alpha, gamma):
    w = w.copy()
    G = sum(gamma ** k * r for k, r in enumerate(rewards))
    if boot_tiles is not None:
        G += gamma ** (len(rewards) - 1) * w[boot_a, boot_tiles].sum()
    w[a, tiles] += alpha / len(tiles) * (G - w[a, tiles].sum())
    return w


def update_no_estimate(w, tiles, a, rewards, boot_tiles, boot_a, alpha, gamma):
    w = w.copy()
    G = sum(gamma ** k * r for k, r in enumerate(rewards))
    if boot_tiles is not None:
        G += gamma ** len(rewards) * w[boot_a, boot_tiles].sum()
    w[a, tiles] += alpha / len(tiles) * G
    return w


def update_every_action(w, tiles, a, rewards, boot_tiles, boot_a, alpha, gamma):
    new = update_ok(w, tiles, a, rewards, boot_tiles, boot_a, alpha, gamma)
    step = new[a, tiles] - w[a, tiles]
    new = w.copy()
    new[:, tiles] += step
    return new


def egreedy_first_tie(q, epsilon, rng):
    if rng.random() < epsilon:
        return int(rng.integers(len(q)))
    return int(np.argmax(q))


def egreedy_explore_others(q, epsilon, rng):
    best = np.flatnonzero(q == q.max())
    if rng.random() < epsilon and len(best) < len(q):
        return int(rng.choice(np.flatnonzero(q != q.max())))
    return int(rng.choice(best))


def egreedy_greedy_only(q, epsilon, rng):
    return int(rng.choice(np.flatnonzero(q == q.max())))


CASES = [
    ("tile_indices", "9.1", tile_indices_ok,
     [(tiles_no_offsets, "offsets are missing"), (tiles_uniform, "uniform offsets"), (tiles_no_base, "own block"),
      (tiles_no_clip, "clip it")]),
    ("sarsa_update", "9.2", update_ok,
     [(update_full_alpha, "alpha / n_tilings"), (update_short_discount, "gamma^m"),
      (update_no_estimate, "current estimate"), (update_every_action, "action taken")]),
    ("epsilon_greedy_action", "9.3", egreedy_ok,
     [(egreedy_first_tie, "np.argmax always takes the first"), (egreedy_explore_others, "never picks a greedy"),
      (egreedy_greedy_only, "action frequencies")]),
]

# 9.4 and 9.5 read stored studies (results/): their cases join when those are stored
if (RESULTS / "sarsa_mountain_car" / "summary.json").exists():
    def cost_ok():  # from the stored weights and the tile coder (SarsaPolicy's methods are 10.4's blocked answers)
        from cartpole_course.studies import load_results
        from cartpole_course.rl import SarsaConfig

        w = load_results("sarsa_mountain_car").arrays("mountain_car")["weights_104"]
        s = np.array([[-0.5, 0.0], [-1.0, 0.0], [-0.5, 0.04]], dtype=np.float32)
        q = w[:, SarsaConfig().tile_coder().indices(s)].sum(-1)  # (n_actions, 3 states)
        c = -q.max(axis=0)
        return {"steps_from_rest": float(c[0]), "first_push": ["left", "nothing", "right"][int(np.argmax(q[:, 0]))],
                "left_wall_or_valley": "left wall" if c[1] < c[0] else "valley", "moving_right_helps": bool(c[2] < c[0])}

    def cost_negative():
        d = cost_ok()
        d["steps_from_rest"] = -d["steps_from_rest"]
        return d

    def cost_wrong_push():
        d = cost_ok()
        d["first_push"] = "right" if d["first_push"] != "right" else "left"
        return d

    def cost_wrong_steps():
        d = cost_ok()
        d["steps_from_rest"] = 2.0 * d["steps_from_rest"]
        return d

    def cost_all_wrong():
        d = cost_wrong_push()
        d["steps_from_rest"] = 0.5 * d["steps_from_rest"]
        d["moving_right_helps"] = not d["moving_right_helps"]
        return d

    CASES.append(("read_cost_to_go", "9.4", cost_ok, [(cost_negative, "negative"),
                                                       (cost_wrong_push, "does not match the maps")]))

    def test_reading_the_map_wrongly_gives_one_message():
        """9.4 tells no wrong reading apart: not the map's step count, the push, or which answer is off."""
        from checker_contract import one_message_for_every_wrong_answer

        truth = cost_ok()
        one_message_for_every_wrong_answer(
            checks.read_cost_to_go, "9.4", [cost_wrong_push, cost_wrong_steps, cost_all_wrong],
            hidden=("left wall", "valley", "first_push", "moving_right_helps", "expected"),  # the hint's "steps
            # left to the goal" is the same for every answer, so the push ("left", ...) is checked by the sameness
            hidden_patterns=(rf"\b{truth['steps_from_rest']:.0f}\b",))

if (RESULTS / "sarsa_report004" / "summary.json").exists():
    def diagnosis_ok():
        return dict(vb_checks.DIAGNOSIS)

    def diagnosis_swapped():
        d = dict(vb_checks.DIAGNOSIS)
        d["A"], d["C"] = d["C"], d["A"]
        return d

    CASES.append(("diagnose_report004", "9.5", diagnosis_ok, [(diagnosis_swapped, "does not match the study")]))

    def test_a_wrong_diagnosis_does_not_give_the_truth_away():
        """One curve wrong, two swapped or all three, the same message: no curve, no setting, no count (issue 28)."""
        truth = vb_checks.DIAGNOSIS
        names = sorted(set(truth.values()))

        def one_wrong():  # the first curve's setting also given to the second: one entry off
            d = dict(truth)
            d["A"] = next(n for n in names if n != truth["A"])
            return d

        def all_wrong():  # every curve moved on by one setting
            return {k: names[(names.index(v) + 1) % len(names)] for k, v in truth.items()}

        message = one_message_for_every_wrong_answer(
            checks.diagnose_report004, "9.5", [one_wrong, diagnosis_swapped, all_wrong],
            hidden=[*names, "alpha"], hidden_patterns=[r"\b[ABC]\b", r"\b[0-3] (of|out of) 3\b",
                                                       r"\b[0-3] (right|wrong)\b"])
        assert "case" in message and "last 50 episodes" in message


if (RESULTS / "sarsa_cap" / "summary.json").exists():
    def cap_ok():  # from the stored arrays, as the chapter's section on the cap reads them (cap_truth is blocked)
        from cartpole_course.studies import load_results

        stored = load_results("sarsa_cap")
        a, labels = stored.arrays("cap"), list(stored.metrics)
        boot, term = labels.index("cap 200, bootstrapped"), labels.index("cap 200, as terminal")
        first = np.argmax(a["reached"], axis=2)
        tests = a["test_returns"].mean(axis=(1, 2))
        return {"every_capped_run_reaches_goal": bool(a["reached"][boot].any(axis=1).all()),
                "terminal_first_goal_later": bool(np.median(first[term]) > np.median(first[boot])),
                "terminal_ends_far_worse": bool(tests[term] < 1.1 * tests[boot])}

    def cap_one_flipped():
        d = cap_ok()
        d["terminal_ends_far_worse"] = not d["terminal_ends_far_worse"]
        return d

    def cap_two_flipped():
        d = cap_one_flipped()
        d["every_capped_run_reaches_goal"] = not d["every_capped_run_reaches_goal"]
        return d

    def cap_all_flipped():
        return {k: not v for k, v in cap_ok().items()}

    def cap_labels():
        return {k: "yes" for k in cap_ok()}

    CASES.append(("predict_cap", "9.6", cap_ok, [(cap_one_flipped, "does not match the stored study"),
                                                  (cap_labels, "True or False")]))

    def test_a_wrong_cap_prediction_does_not_give_the_truth_away():
        """One, two or all three predictions wrong: the same message, naming no question, value or count."""
        message = one_message_for_every_wrong_answer(
            checks.predict_cap, "9.6", [cap_one_flipped, cap_two_flipped, cap_all_flipped],
            hidden=[*vb_checks.CAP_QUESTIONS, "True", "False"],
            hidden_patterns=[r"\b[0-3] (of|out of) 3\b", r"\b[0-3] (right|wrong)\b"])
        assert "section on the 200-step cap" in message

    def test_cap_truth_agrees_with_the_stored_metrics():
        """The checker's truth reads the arrays as the study's own summary does."""
        from cartpole_course.studies import load_results

        m = load_results("sarsa_cap").metrics
        boot, term = m["cap 200, bootstrapped"], m["cap 200, as terminal"]
        truth = vb_checks.cap_truth()
        assert truth["every_capped_run_reaches_goal"] == (boot["runs_never_at_goal"] == 0)
        assert truth["terminal_first_goal_later"] == (term["first_goal_episode_median"]
                                                      > boot["first_goal_episode_median"])
        assert truth == cap_ok()


contract = checker_contract(vb_checks, CASES)
if len(CASES) < 6:  # some exercises wait for stored results: the export test would fail on them
    contract.pop("test_all_lists_the_checkers")
globals().update(contract)


def test_wrong_return_types_fail_readably():
    with pytest.raises(CheckFailed, match="shape"):
        checks.tile_indices(lambda s, lo, hi, n, k: [0, 1])
    with pytest.raises(CheckFailed, match="integer"):
        checks.epsilon_greedy_action(lambda q, e, rng: "left")
