"""Sentences computed whole (actor-critic, rewards) and the verdict helpers the labs show (rewards, comparison)."""

import math

import numpy as np
import pytest

from cartpole_course.chapters import actor_critic as ac
from cartpole_course.chapters import comparison as cmp
from cartpole_course.chapters import rewards as rw


def _sentences(text):
    """Every branch is whole sentences: a capital first, a full stop last."""
    assert text[:1].isupper() and text.endswith("."), text
    return text


# -- rewards: the shaping verdict --------------------------------------------------------------------------

def _crossing(gap=(0.05, 3.0), pot=(1e-5, 0.0), bon=(-0.3, -1.8)):
    out = {}
    for g, gp, pt, bn in zip((0.99, 1.0), gap, pot, bon):
        out[g] = {"gap": gp, "pot": pt, "bon": bn, "c_bonus": -gp / bn if bn < 0 else math.inf,
                  "c_pot": -gp / pt if pt < 0 else math.inf}
    return out


def test_shaping_verdict_when_the_bonus_reverses_the_order_and_the_potential_never_does():
    verdict, summary = rw.shaping_verdict(_crossing())
    _sentences(verdict), _sentences(summary)
    assert "the quiet policy is the better one" in verdict and "never reverses that order" in verdict
    assert "towards the quiet policy" in verdict
    assert "from c = 0.17 per rad at γ = 0.99 (1.67 undiscounted)" in verdict and "reward hacking" in verdict
    assert "from c = 0.17 per rad it ranks a wobbling pole above a quiet one" in summary


def test_shaping_verdict_when_the_potential_reverses_it_and_the_bonus_does_not():
    verdict, summary = rw.shaping_verdict(_crossing(pot=(-1e-3, 0.0), bon=(0.1, -1.0)))
    _sentences(verdict), _sentences(summary)
    assert "reverses it only from c = 50 per rad at γ = 0.99, and never reverses it undiscounted" in verdict
    assert "towards the wobbly policy" in verdict
    assert "for no c at γ = 0.99" in verdict and "reward hacking" in verdict  # undiscounted it still does
    assert "farmed in principle" in summary


def test_shaping_verdict_when_neither_hint_reverses_anything():
    verdict, summary = rw.shaping_verdict(_crossing(pot=(0.0, 0.0), bon=(0.1, 0.2)))
    _sentences(verdict), _sentences(summary)
    assert "does not move the difference at all" in verdict and "does not reverse the order either" in verdict
    assert "reward hacking" not in verdict


def test_shaping_verdict_when_the_quiet_policy_is_not_better():
    verdict, summary = rw.shaping_verdict(_crossing(gap=(-0.01, 2.0)))
    _sentences(verdict), _sentences(summary)
    assert "is not the better one under both discounts" in verdict and "-0.010" in verdict
    assert "reverses" not in verdict
    with pytest.raises(ValueError, match="missing \\[1.0\\]"):
        rw.shaping_verdict({0.99: _crossing()[0.99]})


# -- rewards: the claims, one function per study ----------------------------------------------------------

def test_the_claims_are_the_concatenation_of_the_studies_rows():
    from cartpole_course.studies import Budget

    per_run = {"learned_at": [101, 101], "test_return": [300.0, 320.0], "test_length": [500, 500],
               "median_distance": [0.3, 0.2]}
    biased = {"within_025": [0.6, 0.7], "target": 1.0}
    rows = rw.claims({"balance": {"x0=0": per_run, "x0=-1": per_run}, "biased": {"biased": biased}},
                     {"balance": Budget(2, 100), "biased": Budget(2, 100)})
    arr = rw.as_arrays(per_run)
    assert rows == rw.balance_claims(arr, arr, 100) + rw.biased_claims(rw.as_arrays(biased))
    assert rows[-1].agrees is True  # the median run spends at least half its time near C


def test_slide_claims_cannot_judge_an_oscillation_when_no_run_slides():
    sb = {"train_return_last_tenth": [100.0, 300.0], "trace_checkpoints": [1.0, 2.0], "test_return": [1.0, 2.0],
          "trace_r2": [np.nan, 0.9], "trace_peak_speed": [1.0, 1.4], "trace_full_length": [1.0, 1.0]}
    sf = {"test_return": [0.5, 1.0]}
    rows = rw.slide_claims(rw.as_arrays(sb), rw.as_arrays(sf), "test")
    by_claim = {c.claim: c for c in rows}
    assert by_claim["slide (test): a trained policy slides end to end"].agrees is False
    assert by_claim["slide (test): x(t) like a harmonic oscillator"].agrees is None
    assert by_claim["slide (test): early stopping's best weights beat the final"].agrees is True


# -- actor-critic: the GAE sentence and the PPO comparisons -----------------------------------------------

def test_best_lambda_words_says_whether_the_best_lambda_grows_with_n():
    grows = _sentences(ac.best_lambda_words({1: 0.0, 10: 0.5, 100: 0.9, 1000: 0.95}))
    assert "0 for N = 1, 0.5 for N = 10, 0.9 for N = 100 and 0.95 for N = 1000" in grows
    assert "the larger the λ it can afford" in grows
    jumbled = _sentences(ac.best_lambda_words({1: 0.5, 10: 0.0}))
    assert "does not grow steadily with N" in jumbled
    with pytest.raises(ValueError, match="at least two"):
        ac.best_lambda_words({1: 0.0})
    with pytest.raises(ValueError, match="must increase"):
        ac.best_lambda_words({10: 0.0, 1: 0.5})


@pytest.mark.parametrize("kl_plain, clip, entropy_plain", [(0.2, 7.0, 0.3), (0.001, 0.0, 0.6)])
def test_ppo_words_are_whole_sentences_either_way(kl_plain, clip, entropy_plain):
    words = ac.ppo_words(0.005, kl_plain, clip, 0.45, entropy_plain)
    assert set(words) == {"kl", "clip", "entropy"}
    for text in words.values():
        _sentences(text)
    if kl_plain > 0.005:
        assert words["kl"] == "That is 40 times as far." and "median 7 %" in words["clip"]
        assert words["entropy"].startswith("The larger steps also make the policy sure")
    else:
        assert "did not make the steps smaller" in words["kl"] and "is 0" in words["clip"]
        assert "did not make the unclipped policy surer" in words["entropy"]


# -- comparison: a tie is not a win ----------------------------------------------------------------------

def test_learned_wins_counts_a_column_only_when_no_established_row_ties_it():
    best = {"success": ["LQR", "random search"], "peak_force": ["random search"], "rms_force": ["LQR"],
            "settled": []}
    won, tied = cmp.learned_wins(best, ["random search", "REINFORCE"])
    assert won == ["peak_force"] and tied == ["success"]
    assert cmp.learned_wins(best, []) == ([], [])
