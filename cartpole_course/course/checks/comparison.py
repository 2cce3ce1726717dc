"""Checkers for the exercises of chapter 12, "Control against learning".

Each checker calls the student's function through
:func:`~cartpole_course.checks._core.call_student`, compares the answer with
the package (:mod:`cartpole_course.compare`) on fixed, seeded inputs, and
either prints ``✓ Exercise 12.N passed.`` or raises :class:`CheckFailed` with
what was expected, what came back and a hint. The arena checks run the one
harness (:func:`cartpole_course.compare.run`) on a few of the shared states,
in a few seconds.
"""

from __future__ import annotations

import numpy as np

from ._block import answers
from ._core import CheckFailed, call_student, passed
from ._first import judge_first

__all__ = ["gentle_gain", "heavy_pole_prediction", "paired_success_ci", "uncertain_length_choice"]

#: Exercise 12.2's specification, on the first SPEC_EPISODES of the balance trial.
SPEC = {"success": 1.0, "peak_force": 1.5, "centre": 0.95}
SPEC_EPISODES = 100
#: Exercise 12.3: the contestants whose fate under a doubled pole mass the student predicts.
HEAVY = ("clamped LQR", "MPC", "LQR on 2 forces", "random")
HEAVY_EPISODES = 100
#: Exercise 12.4: the pole length is known to within ±30 %; the choice must balance at both ends.
LENGTH_FACTORS = (0.7, 1.3)
LENGTH_EPISODES = 100
LENGTH_SUCCESS = 0.99


def _pair(a, b, n_boot, seed):
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, a.size, size=(n_boot, a.size))
    return np.quantile(b[idx].mean(axis=1) - a[idx].mean(axis=1), [0.025, 0.975])


def _unpaired(a, b, n_boot, seed):
    rng = np.random.default_rng(seed)
    ia = rng.integers(0, a.size, size=(n_boot, a.size))
    ib = rng.integers(0, b.size, size=(n_boot, b.size))
    return np.quantile(b[ib].mean(axis=1) - a[ia].mean(axis=1), [0.025, 0.975])


# -------------------------------------------------------------------- 12.1
# the paired bootstrap of cartpole_course.rl.stats draws the same indices from the same seed
@answers("cartpole_course.rl.stats.paired_bootstrap_diff_ci", "cartpole_course.rl.stats._paired_bounds")
def paired_success_ci(fn) -> None:
    """Check ``fn(success_a, success_b, n_boot, seed) -> (low, high)``: a paired bootstrap over shared states."""
    ex = "12.1"
    hint = ("both contestants met the same states, so resample the states once and use the same resampled "
            "indices for a and b: idx = rng.integers(0, E, size=(n_boot, E)) with rng = "
            "np.random.default_rng(seed), then the 2.5 % and 97.5 % quantiles (np.quantile) of "
            "mean(b[idx]) - mean(a[idx]) along each resample.")
    rng = np.random.default_rng(121)
    E = 400
    common = rng.random(E)
    cases = [((common < 0.90), (common < 0.93)), ((rng.random(E) < 0.5), (rng.random(E) < 0.55)),
             ((common < 0.2), (common < 0.2))]
    for a, b in cases:
        for n_boot, seed in ((1000, 0), (500, 7)):
            got = call_student(fn, a.copy(), b.copy(), n_boot, seed, exercise=ex)
            try:
                low, high = (float(v) for v in got)
            except (TypeError, ValueError):
                raise CheckFailed(f"Exercise {ex}: return two numbers (low, high), got {got!r}. Hint: {hint}") \
                    from None
            want = _pair(a.astype(float), b.astype(float), n_boot, seed)
            if np.allclose([low, high], want, rtol=1e-9, atol=1e-12):
                continue
            remark = ""
            if np.allclose([low, high], _unpaired(a.astype(float), b.astype(float), n_boot, seed), atol=1e-12):
                remark = ("You resampled a and b independently; that throws away the pairing, and the interval "
                          "comes out much wider than the states allow. ")
            elif np.allclose([low, high], -want[::-1], atol=1e-12):
                remark = "Your interval is for a - b; the exercise asks for b - a. "
            raise CheckFailed(f"Exercise {ex}: for {E} states with success rates {a.mean():.3f} (a) and "
                              f"{b.mean():.3f} (b), n_boot = {n_boot}, seed = {seed}:\n  expected: "
                              f"({want[0]:.5f}, {want[1]:.5f})\n  got:      ({low:.5f}, {high:.5f})\n"
                              f"Hint: {remark}{hint}")
    return passed(ex, "Your paired interval resamples the shared starts once for both contestants.")


# -------------------------------------------------------------------- 12.2
def _spec_result(K):
    from ...compare import ForcePolicy, balance_trial, run
    from ...system.simulate import linear_policy

    ep = run(ForcePolicy(linear_policy(K)), balance_trial(SPEC_EPISODES))
    return {"success": float(ep.success.mean()), "peak_force": float(ep.peak_force.max()),
            "centre": float(ep.centre_fraction[ep.success].mean()) if ep.success.any() else 0.0}


@answers()  # a design to a specification: no package function returns a gain that meets it
def gentle_gain(fn) -> None:
    """Check ``fn() -> K (4,)``: a gain that meets the gentle-controller specification in the arena."""
    ex = "12.2"
    hint = ("start from lqr.dlqr_gain(Ts, Ta, Q, R) on the arena's model and trade effort for speed: a "
            "larger R asks for smaller forces, a larger weight on x keeps the cart near the centre. "
            "Run your gain with cartpole_course.compare.run on balance_trial(100) and look at peak_force and "
            "centre_fraction before you submit.")
    K = call_student(fn, exercise=ex)
    try:
        k = np.asarray(K, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise CheckFailed(f"Exercise {ex}: return a gain of 4 numbers, got {K!r}. Hint: {hint}") from None
    if k.shape != (4,) or not np.all(np.isfinite(k)):
        raise CheckFailed(f"Exercise {ex}: return a gain of 4 finite numbers (a = K s), got shape {k.shape}. "
                          f"Hint: {hint}")
    got = _spec_result(k)
    problems = []
    if got["success"] < SPEC["success"]:
        problems.append(f"it balances {100 * got['success']:.0f} % of the {SPEC_EPISODES} starts (wanted 100 %)")
    if got["peak_force"] > SPEC["peak_force"]:
        problems.append(f"its peak force is {got['peak_force']:.2f} N (wanted at most {SPEC['peak_force']:g} N)")
    if got["centre"] < SPEC["centre"]:
        problems.append(f"the cart is within 0.25 m of the centre {100 * got['centre']:.1f} % of the time "
                        f"(wanted at least {100 * SPEC['centre']:.0f} %)")
    if problems:
        sign = " The sign convention is a = K s (the LQR chapter's); python-control's gain enters as -K." \
            if got["success"] == 0 else ""
        raise CheckFailed(f"Exercise {ex}: your gain {np.round(k, 3).tolist()} misses the specification: "
                          + "; ".join(problems) + f".{sign} Hint: {hint}")
    return passed(ex, f"Peak force {got['peak_force']:.2f} N, near the centre {100 * got['centre']:.1f} % of "
                      f"the time, every start balanced.")


# -------------------------------------------------------------------- 12.3
def heavy_pole_truth() -> dict:
    """Whether each of :data:`HEAVY` balances at least 95 % of the first starts with the pole mass doubled."""
    from ...compare import CHANGES, Plant, balance_trial, build_contestants, changed_plant, run

    plant = changed_plant(Plant(), CHANGES[0], 2.0)
    contestants, _ = build_contestants(names=HEAVY)
    trial = balance_trial(HEAVY_EPISODES)
    return {c.name: bool(run(c, trial, plant).success.mean() >= 0.95) for c in contestants}


@answers("cartpole_course.checks.comparison.heavy_pole_truth")
def heavy_pole_prediction(fn) -> None:
    """Check ``fn() -> {name: bool}``: which contestants still balance with the pole mass doubled.

    A wrong prediction gets one message, whatever was wrong: it names no
    contestant, no expected outcome and no count, so that flipping one answer
    and resubmitting locates nothing. The message says what decides the
    prediction and where the chapter measures it.
    """
    ex = "12.3"
    hint = ("ask the same three questions of every contestant. (1) What does the heavier pole change? It falls "
            "with almost the same angular acceleration per unit of angle (its mass hardly enters g / l), but "
            "the cart has to push harder to move it. (2) Does the contestant's force follow the state through "
            "a model designed for the nominal pole, or not follow the state at all? A fixed gain or a plan "
            "from the nominal model is now slightly wrong; ask whether it is wrong enough to matter. (3) How "
            "much margin do its forces have below the 10 N limit from these small starts? The chapter's leader "
            "table gives the peak forces, its basin maps the margin around upright, and its Robustness section "
            "measures exactly this change (the pole-mass panel at x2, with one point recomputed live). Write "
            "your reasoning down, then run the four with compare.changed_plant(Plant(), compare.CHANGES[0], "
            "2.0) and find where your argument went wrong.")
    got = call_student(fn, exercise=ex)
    if not isinstance(got, dict) or set(got) != set(HEAVY):
        raise CheckFailed(f"Exercise {ex}: return a dict with one True/False per contestant {list(HEAVY)}, "
                          f"got {got!r}. Hint: {hint}")
    got = judge_first(ex, {n: bool(got[n]) for n in HEAVY})  # a prediction counts on its first answer
    truth = heavy_pole_truth()
    if any(bool(got[n]) != truth[n] for n in HEAVY):
        raise CheckFailed(f"Exercise {ex}: your prediction does not match what the arena measures with the pole "
                          "mass doubled. The check does not say which answer is off, nor how many: go back to "
                          f"the reasoning rather than flipping answers. Hint: {hint}")
    return passed(ex, "Your prediction matches the arena: " + ", ".join(f"{n} {'survives' if truth[n] else 'fails'}"
                                                                        for n in HEAVY) + ".")


# -------------------------------------------------------------------- 12.4
#: The measured properties a defence of 12.4 may rest on; only the first decides the question asked.
LENGTH_PROPERTIES = {
    "worst_length_success": "the smaller success rate over the first 100 starts at x0.7 and x1.3",
    "nominal_success": "the success rate on the nominal pole",
    "peak_force": "the largest force on the nominal pole",
    "design_steps": "the environment steps the row needed to be designed or trained",
}
#: How far a stated success rate may be from the arena's (one start in 100, and room for another CPU's rounding).
LENGTH_RATE_TOLERANCE = 0.015


def worst_length_success(contestant) -> float:
    """The smaller success rate of ``contestant`` over the first 100 balance starts at the two lengths of 12.4."""
    from ...compare import Plant, balance_trial, run

    trial = balance_trial(LENGTH_EPISODES)
    return min(float(run(contestant, trial, Plant().replace(length=Plant().params.length * f)).success.mean())
               for f in LENGTH_FACTORS)


@answers("cartpole_course.checks.comparison.worst_length_success")  # the choice is the student's; this measures it
def uncertain_length_choice(fn) -> None:
    """Check ``fn() -> dict``: a contestant for a pole whose length is off by up to 30 %, and its defence.

    The defence is structured (issue 28: the reason is graded, not only the
    name): ``choice``, the ``property`` that decides the question (a key of
    :data:`LENGTH_PROPERTIES`), its ``value`` for the choice, an
    ``alternative`` contestant and its ``alternative_value``. The checker
    measures both values itself, so the claim is tested, not trusted.
    """
    from ...compare import ENTRIES, build_contestants

    ex = "12.4"
    hint = ("the team's risk is a pole of the wrong length, so the defence rests on what a row does when the length "
            "is off: build it with compare.build_contestants(names=[name]), run compare.run on the first 100 starts "
            "of compare.balance_trial(100) with Plant().replace(length=...) at x0.7 and x1.3, and take the smaller "
            "success rate. Then do the same for a row the change hurts, so the comparison says what the choice buys. "
            "A row that ignores the actuator limit (the plain LQR) is not a robot you can build.")
    keys = ("choice", "property", "value", "alternative", "alternative_value")
    got = call_student(fn, exercise=ex)
    if not isinstance(got, dict) or set(got) != set(keys):
        raise CheckFailed(f"Exercise {ex}: return a dict with the keys {list(keys)}, got {got!r}. Hint: {hint}")
    known = [e.name for e in ENTRIES]
    for key in ("choice", "alternative"):
        if not isinstance(got[key], str) or got[key] not in known:
            raise CheckFailed(f"Exercise {ex}: {key!r} must name one contestant of the registry, one of {known}; "
                              f"got {got[key]!r}. Hint: {hint}")
    if got["alternative"] == got["choice"]:
        raise CheckFailed(f"Exercise {ex}: the alternative must be another row than the choice. Hint: {hint}")
    if got["property"] not in LENGTH_PROPERTIES:
        raise CheckFailed(f"Exercise {ex}: 'property' must be one of {list(LENGTH_PROPERTIES)}, got "
                          f"{got['property']!r}. Hint: {hint}")
    values = {}
    for key in ("value", "alternative_value"):
        try:
            values[key] = float(got[key])
        except (TypeError, ValueError):
            raise CheckFailed(f"Exercise {ex}: {key!r} should be a number (a success rate between 0 and 1), got "
                              f"{got[key]!r}. Hint: {hint}") from None
    built = {}
    for key in ("choice", "alternative"):
        rows, missing = build_contestants(names=[got[key]])
        if missing:
            raise CheckFailed(f"Exercise {ex}: {got[key]} cannot play here ({missing[0].reason}); choose a row that "
                              f"the leader table shows. Hint: {hint}")
        if rows[0].ideal_actuator:
            raise CheckFailed(f"Exercise {ex}: {got[key]} ignores the actuator's ±10 N limit (it is the table's "
                              f"reference row, not a controller for this robot). Hint: {hint}")
        built[key] = rows[0]
    if got["property"] != "worst_length_success":
        raise CheckFailed(f"Exercise {ex}: {LENGTH_PROPERTIES[got['property']]} does not decide this question: "
                          "every row you could build was designed or trained for the nominal pole, and the "
                          "question is what it does on a pole it never saw. Hint: " + hint)
    worst = {key: worst_length_success(c) for key, c in built.items()}
    choice, alternative = got["choice"], got["alternative"]
    if worst["choice"] < LENGTH_SUCCESS:
        raise CheckFailed(f"Exercise {ex}: {choice}, designed or trained for the nominal pole, balances only "
                          f"{100 * worst['choice']:.0f} % of the first {LENGTH_EPISODES} starts at one end of the "
                          f"range (wanted at least {100 * LENGTH_SUCCESS:.0f} % at both ends, x"
                          + " and x".join(f"{v:g}" for v in LENGTH_FACTORS) + f"). Hint: {hint}")
    for key, value_key, name in (("choice", "value", choice), ("alternative", "alternative_value", alternative)):
        if abs(values[value_key] - worst[key]) > LENGTH_RATE_TOLERANCE:
            raise CheckFailed(f"Exercise {ex}: the number you give for {name} is not what the arena measures (it "
                              f"must be within {LENGTH_RATE_TOLERANCE:g} of the measured rate, about one start in "
                              f"100): measure it rather than read it off a figure. Hint: {hint}")
    if worst["alternative"] >= worst["choice"]:
        raise CheckFailed(f"Exercise {ex}: by your own numbers {alternative} is as robust as {choice}, so the "
                          "comparison does not show what the choice buys. Compare with a row that the length "
                          f"change hurts. Hint: {hint}")
    return passed(ex, f"{choice}: {100 * worst['choice']:.0f} % at the worse end of the range, against "
                      f"{100 * worst['alternative']:.0f} % for {alternative}. Your defence rests on the measurement "
                      "that decides it; on the real robot, measure the length and redesign if you can.")
