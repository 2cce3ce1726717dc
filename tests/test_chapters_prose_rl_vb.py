"""The RL and value-based chapters' sentences that are computed whole: every branch is a true, complete sentence.

Each helper returns the sentence(s) that a chapter glues for a result of live training or random draws; the
tests take every branch with made-up numbers. The verdict rules behind the labs' tables (shown in the chapters
with ``show_source``) are tested here on small made-up studies too.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from cartpole_course.chapters import rl
from cartpole_course.chapters import value_based as vb


def _is_sentences(text):
    return text[:1].isupper() and text.endswith(".") and "  " not in text


# ------------------------------------------------------------------ RL: the policy-gradient check
@pytest.mark.parametrize("p_with, p_without, p_half", [(0.6, 1e-8, 0.9), (0.01, 0.3, 0.001)])
def test_gradient_check_sentences_are_whole_sentences_for_every_outcome(p_with, p_without, p_half):
    out = rl.gradient_check_sentences(p_with, p_without, p_half, 0.1, [1.0, 9.0], 20_000, 0, 170)
    assert set(out) == {"with", "half", "cut", "without", "signs"}
    assert all(_is_sentences(s) for s in out.values())
    assert (" agree (" in out["with"]) == (p_with > 0.05)
    assert ("disagrees with them" in out["without"]) == (p_without <= 0.05)
    assert ("less than their noise" in out["half"]) == (p_half > 0.05)
    assert "h to 0.05" in out["half"]


def test_gradient_check_sentences_on_cut_episodes_and_mixed_signs():
    out = rl.gradient_check_sentences(0.6, 1e-8, 0.9, 0.1, [1.0, -2.0], 1000, 7, 500)
    assert out["cut"].startswith("Of the 1000 episodes, 7 reached the time limit")
    assert _is_sentences(out["signs"]) and "not both positive" in out["signs"] and "-2.00" in out["signs"]
    none = rl.gradient_check_sentences(0.6, 1e-8, 0.9, 0.1, [1.0, 2.0], 1000, 0, 170)
    assert none["cut"].startswith("None of the 1000 episodes") and "170 steps" in none["cut"]
    assert none["signs"].startswith("Both components of the gradient are positive")


# ------------------------------------------------------------------ RL: Monte Carlo against TD
@pytest.mark.parametrize("ratio, words, agrees", [(0.07, "a small fraction", True), (0.5, "but not a small", True),
                                                  (1.2, "not below", False)])
def test_mc_td_sentence_matches_the_claim_in_every_branch(ratio, words, agrees):
    text = rl.mc_td_sentence(ratio, ratio * 2)
    assert _is_sentences(text) and words in text and f"{ratio:.2f}" in text
    assert ("the variance claim agrees" in text) == agrees == rl.mc_td_claim(ratio).agrees


# ------------------------------------------------------------------ RL: the claims of lab 3
def _study(reach_200, reach_500, s200=(500.0, 300.0), s500=(500.0, 100.0), episodes=100):
    """A made-up variance study whose mean training curves cross 90 % of the limit at the given episodes."""
    def curves(T, reach):
        ramp = np.full((2, episodes), 0.5 * T)
        if reach is not None:
            ramp[:, reach:] = T
        return ramp
    tests = {200: np.array(s200)[:, None].repeat(4, axis=1), 500: np.array(s500)[:, None].repeat(4, axis=1)}
    returns = {200: curves(200, reach_200), 500: curves(500, reach_500)}
    return SimpleNamespace(limits=(200, 500), episode_returns=returns,
                           test_scores=lambda T, sampled=False: tests[T].mean(axis=1))


def test_stabilisation_claims_cannot_tell_proportionality_when_a_curve_never_settles():
    claims = rl.stabilisation_claims(_study(30, None))
    assert [c.agrees for c in claims] == [True, None]
    assert "never" in claims[0].ours and claims[1].note.startswith("not measurable")


def test_stabilisation_claims_measure_the_ratio_when_both_settle():
    claims = rl.stabilisation_claims(_study(20, 60))
    assert claims[0].agrees is True
    # settling at episodes 20 and 60, seen through a 20-episode moving average
    assert claims[1].agrees is True and claims[1].ours.startswith("ratio 2.")
    assert rl.stabilisation_claims(_study(60, 20))[0].agrees is False


def test_training_claims_keep_their_rows_and_order():
    ci = SimpleNamespace(diff=100.0, low=30.0, high=170.0)
    claims = rl.training_claims(_study(30, None), ci, {200: True, 300: True, 500: True})
    assert [c.claim for c in claims][:3] == ["trained agent: average reward 500",
                                            "trained on 200 steps, tested on 500: 500", "repeated trainings differ"]
    assert len(claims) == 7 and claims[3].claim == "shorter limits stabilise sooner"
    assert [c.agrees for c in claims] == [False, True, True, True, None, True, True]


# ------------------------------------------------------------------ value-based: Q-learning against SARSA
@pytest.mark.parametrize("low, high, start", [(60.0, 100.0, "So Q-learning's"), (-100.0, -60.0, "So SARSA's"),
                                              (-10.0, 20.0, "So the data cannot tell")])
def test_q_learning_sentences_follow_the_interval(low, high, start):
    out = vb.q_learning_sentences(160.0, 246.0, SimpleNamespace(low=low, high=high), 14.2, 39.2, 19.5, 22.2, 20)
    assert set(out) == {"verdict", "sarsa_value", "q_value", "both", "summary"}
    assert all(_is_sentences(s) for s in out.values())
    assert out["verdict"].startswith(start)
    assert out["summary"].startswith("From the same random pushing on CartPole")
    assert "246 against 160 steps over 20 seeds" in out["summary"]


def test_q_learning_sentences_on_values_that_turn_the_other_way():
    ci = SimpleNamespace(low=1.0, high=2.0)
    usual = vb.q_learning_sentences(160.0, 246.0, ci, 14.2, 39.2, 19.5, 22.2, 20)
    assert "has not got there yet" in usual["sarsa_value"] and "already above" in usual["q_value"]
    assert usual["both"].startswith("Both greedy policies balance far longer")
    other = vb.q_learning_sentences(30.0, 40.0, ci, 25.0, 10.0, 19.5, 22.2, 20)
    assert "has reached" in other["sarsa_value"] and "is not above" in other["q_value"]
    assert other["both"].startswith("The two greedy policies do not both")
    assert all(_is_sentences(s) for s in other.values())


# ------------------------------------------------------------------ value-based: report 004
def test_decay_sentences_say_whether_the_two_readings_agree():
    differ = vb.decay_sentences(["MountainCar", "Acrobot"], [])
    assert "on MountainCar and Acrobot; read per episode, on none of the environments" in differ[0]
    assert "depends on which of its two sentences" in differ[0]
    same = vb.decay_sentences(["CartPole"], ["CartPole"])
    assert "both readings give the same verdict" in same[0]
    assert all(_is_sentences(s) for s in differ + same)
    assert vb.decay_sentences(["A", "B", "C"], ["A"])[1].startswith(
        'The report\'s step-size schedule reproduces the failure on A, B and C read "after each step"')


def test_failing_settings_and_base_failures():
    rows = [{"hypothesis": "epsilon", "failure": True}, {"hypothesis": "epsilon", "failure": True},
            {"hypothesis": "alpha_decay", "failure": True}, {"hypothesis": "alpha_decay", "failure": False},
            {"hypothesis": "tilings", "failure": False}]
    assert vb.failing_settings(rows) == (["alpha_decay", "epsilon"], ["epsilon"])
    assert vb.failing_settings([{"hypothesis": "tilings", "failure": False}]) == ([], [])
    stored = SimpleNamespace(metrics={"last_50": {"CartPole-v1/base": {"failure": False},
                                                  "Acrobot-v1/base": {"failure": True},
                                                  "Acrobot-v1/epsilon": {"failure": True}}})
    assert vb.base_failures(stored) == ["Acrobot-v1"]
