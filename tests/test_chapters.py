"""cartpole_course.chapters: the transcribed numbers of the seeds, claims tables, chapter support."""

import re

import numpy as np
import pytest

from cartpole_course.chapters import rewards as ch_rewards
from cartpole_course.chapters import rl as ch_rl
from cartpole_course.chapters.claims import Claim, claims_table, tally, verdict_words
from cartpole_course.chapters.sources import (REPORT001, REPORT001_TABLE1, REPORT002, REPORT002_TABLE1, SEEDS,
                                              seed_text)


def _seed(name):
    text = seed_text(name)
    if text is None:
        pytest.skip(f"the seed documents are not at {SEEDS} (they sit next to the repository in ../shared/seeds/)")
    return text


def test_report_002_table_1_digit_for_digit():
    text = _seed("002")
    printed = re.findall(r"(\d+\.\d\d) ± (\d+\.\d\d)", text)
    ours = [(f"{m:.2f}", f"{s:05.2f}") for rows, _ in REPORT002_TABLE1.values() for m, s in rows]
    assert ours == printed
    for _, avg in REPORT002_TABLE1.values():
        assert f"{avg:.2f}" in text
    assert "never" in text and "110" in text and "30 independent runs" in text


def test_report_001_numbers_digit_for_digit():
    text = _seed("001")
    assert "average reward of 84" in text and "average reward of 500" in text
    for name, (speed, length) in REPORT001_TABLE1.items():
        assert f"{speed:.7f}\t{length:.2f}" in text
    assert "after episode 800" in text and "after 400 episodes" in text and "333" in text
    assert REPORT001["balance_learned_x0_m1"] == 800 and REPORT001["balance_test_return"] == 333.0


def test_seed_text_names_the_documents():
    with pytest.raises(ValueError, match="unknown seed document '005'"):
        seed_text("005")


def test_claims_verdicts_and_tally():
    rows = [Claim("001", "a", "84", "22", False), Claim("002", "b", "-", "x", None, "budget too small"),
            Claim("002", "c", "1", "1", np.bool_(True))]
    assert [c.verdict for c in rows] == ["no", "cannot tell", "yes"]
    assert tally(rows) == {"agree": 1, "disagree": 1, "untested": 1, "total": 3}
    assert verdict_words(rows) == "1 of 3 agree, 1 does not, 1 cannot be tested"
    table = claims_table(rows).splitlines()
    assert table[0].split()[:3] == ["claim", "source", "says"] and "budget too small" in table[3]
    with pytest.raises(ValueError, match="needs a note saying why"):
        Claim("001", "d", "-", "-", None)
    with pytest.raises(TypeError, match="must be True, False or None"):
        Claim("001", "d", "-", "-", "yes")


def test_baseline_claims_read_84_as_a_maximum():
    lengths = np.r_[np.full(100, 20.0), 84.0, np.full(899, 20.0)]
    rows = ch_rl.baseline_claims(lengths, np.r_[lengths, 150.0])
    assert [c.agrees for c in rows] == [False, True, True, False]
    late = ch_rl.baseline_claims(np.r_[np.full(999, 20.0), 84.0], np.full(10, 20.0))
    assert late[1].agrees is False  # the longest of the first 300 is 20


def test_three_agent_range_is_seeded_and_central():
    scores = np.linspace(0, 500, 30)
    lo, hi = ch_rl.three_agent_range(scores)
    assert (lo, hi) == ch_rl.three_agent_range(scores) and 0 < lo < 250 < hi < 500


def test_reward_claims_cannot_test_long_training_on_a_short_budget():
    from cartpole_course.experiments import Budget

    per_run = {"learned_at": [101, 101], "test_return": [300.0, 320.0], "test_length": [500, 500],
               "median_distance": [0.3, 0.2]}
    rows = ch_rewards.claims({"balance": {"x0=0": per_run, "x0=-1": per_run}}, {"balance": Budget(2, 100)})
    assert rows[0].agrees is None and "too few" in rows[0].note
    assert rows[1].agrees is None
    assert rows[2].agrees is True and rows[3].agrees is True  # about 333 within 20 %; 500-step episodes


def test_reward_claims_on_json_nulls():
    arrays = ch_rewards.as_arrays({"trace_r2": [None, 0.5], "weights": "best"})
    assert np.isnan(arrays["trace_r2"][0]) and arrays["weights"] == "best"
