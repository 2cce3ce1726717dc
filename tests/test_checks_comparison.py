"""The checkers of chapter 12 pass a correct answer, fail a wrong one helpfully, and spot a stub."""

import numpy as np
from checker_contract import checker_contract, one_message_for_every_wrong_answer, stub  # noqa: F401

from cartpole_course import CartPoleParams, lqr
from cartpole_course.checks import comparison as comparison_checks


# ------------------------------------------------------------ correct answers
def paired_ok(a, b, n_boot, seed):
    a, b = np.asarray(a, float), np.asarray(b, float)
    idx = np.random.default_rng(seed).integers(0, a.size, size=(n_boot, a.size))
    return tuple(np.quantile(b[idx].mean(1) - a[idx].mean(1), [0.025, 0.975]))


def gentle_ok():
    Ts, Ta = lqr.upright_discrete_system(CartPoleParams())
    return lqr.dlqr_gain(Ts, Ta, np.diag([5.0, 1.0, 5.0, 1.0]), 100.0)[0]


def heavy_ok():  # what the arena finds (the checker's heavy_pole_truth is blocked while the answer runs)
    return {"clamped LQR": True, "MPC": True, "LQR on 2 forces": True, "random": False}


def _worst(name):  # the measurement the exercise asks for, written as a student would
    from cartpole_course import compare

    contestant = compare.build_contestants(names=[name])[0][0]
    trial = compare.balance_trial(100)
    nominal = compare.Plant().params.length
    return min(float(compare.run(contestant, trial, compare.Plant().replace(length=nominal * f)).success.mean())
               for f in (0.7, 1.3))


def _defence(choice, alternative, prop="worst_length_success", value=None, alternative_value=None):
    return {"choice": choice, "property": prop, "value": _worst(choice) if value is None else value,
            "alternative": alternative,
            "alternative_value": _worst(alternative) if alternative_value is None else alternative_value}


def length_ok():
    return _defence("clamped LQR", "REINFORCE")


# ------------------------------------------------------------ plausible mistakes
def paired_unpaired(a, b, n_boot, seed):
    a, b = np.asarray(a, float), np.asarray(b, float)
    rng = np.random.default_rng(seed)
    ia = rng.integers(0, a.size, size=(n_boot, a.size))
    ib = rng.integers(0, b.size, size=(n_boot, b.size))
    return tuple(np.quantile(b[ib].mean(1) - a[ia].mean(1), [0.025, 0.975]))


def paired_reversed(a, b, n_boot, seed):
    return paired_ok(b, a, n_boot, seed)


def gentle_report002():  # the chapter's LQR: too forceful for the specification
    Ts, Ta = lqr.upright_discrete_system(CartPoleParams())
    return lqr.dlqr_gain(Ts, Ta, 5 * np.eye(4), 1.0)[0]


def gentle_wrong_sign():  # python-control's u = -K x entered as it is
    return -gentle_ok()


def heavy_all_fail():
    return {name: False for name in comparison_checks.HEAVY}


def heavy_missing_one():
    return {"clamped LQR": True, "MPC": True}


def length_learned():  # fails some starts at both ends of the range
    return _defence("REINFORCE", "random")


def length_ideal():  # the reference row without the actuator limit
    return _defence("LQR", "REINFORCE", value=1.0)


def length_wrong_property():  # a true number, but not the one that decides the question
    return _defence("clamped LQR", "REINFORCE", prop="nominal_success")


def length_guessed():  # read off the figure at x0.71 / x1.41, not measured at x0.7 / x1.3
    return _defence("clamped LQR", "n-step SARSA", alternative_value=0.99)


def length_no_contrast():  # two rows the change does not hurt: the comparison shows nothing
    return _defence("clamped LQR", "MPC")


def length_name_only():  # the old answer: a name without a defence
    return "clamped LQR"


CASES = [
    ("paired_success_ci", "12.1", paired_ok, [(paired_unpaired, "independently"), (paired_reversed, "b - a")]),
    ("gentle_gain", "12.2", gentle_ok, [(gentle_report002, "peak force"), (gentle_wrong_sign, "sign convention")]),
    ("heavy_pole_prediction", "12.3", heavy_ok, [(heavy_all_fail, "does not match what the arena measures"),
                                                 (heavy_missing_one, "one True/False")]),
    ("uncertain_length_choice", "12.4", length_ok, [
        (length_learned, "wanted at least"), (length_ideal, "limit"), (length_wrong_property, "does not decide"),
        (length_guessed, "not what the arena measures"), (length_no_contrast, "as robust"),
        (length_name_only, "return a dict")]),
]

globals().update(checker_contract(comparison_checks, CASES))


def test_a_wrong_prediction_does_not_give_the_truth_away():
    """One wrong contestant or three, the same message: no name, no True/False, no count (issue 28)."""
    truth = heavy_ok()

    def flipped(*names):
        def answer():
            return {n: (not v) if n in names else v for n, v in truth.items()}
        return answer

    message = one_message_for_every_wrong_answer(
        comparison_checks.heavy_pole_prediction, "12.3",
        [flipped("random"), flipped("MPC"), heavy_all_fail],
        hidden=[*comparison_checks.HEAVY, "True", "False", "survive", "fails"],
        hidden_patterns=[r"\b[0-4] (of|out of) 4\b", r"\b[1-4] (right|wrong)\b"])
    assert "Robustness" in message and "reasoning" in message  # what to reconsider, and where it is measured
