"""cartpole_course.experiments.rl_basics: chapter 7's studies, on tiny budgets."""

import json
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from cartpole_course.experiments import rl_basics as rb
from cartpole_course.experiments import studies
from cartpole_course.rl import ReinforceConfig, random_baseline, train, train_batched

SEED_002 = Path("/work/shared/seeds/002_6cfc0f907bec38b6.txt")
TINY = dict(n_seeds=3, limits=(20, 50), episodes=6, eval_every=3, eval_runs=2, test_episodes=4, test_steps=50)


@pytest.fixture(scope="module")
def tiny_study():
    return rb.variance_study(**TINY, n_jobs=1)


@pytest.fixture(scope="module")
def policies():
    return train_batched(ReinforceConfig(episodes=100, max_episode_steps=100, progress=False), seeds=[0, 1, 2]).policies


def test_studies_are_registered():
    found = studies()
    for name in ("baseline", "variance", "learning_rate"):
        assert found[name] is rb.STUDIES[name]
        assert found[name].__doc__.strip()


def test_book_sizes_are_the_reports():
    assert rb.BOOK["n_seeds"] >= 30 and len(rb.BOOK["limits"]) >= 2
    assert rb.BOOK["table_budgets"] == tuple(rb.REPORT002_TABLE1) and rb.BOOK["table_agents"] == 3
    assert rb.BOOK["eval_runs"] == 5 and rb.BOOK["test_steps"] == 500 and rb.BOOK["test_episodes"] == 100
    assert max(rb.BOOK["table_budgets"]) <= rb.BOOK["episodes"] <= rb.FULL["episodes"]


def test_report_table_numbers():
    """The transcribed Table 1 of report 002, digit for digit (when the seed file is at hand)."""
    if not SEED_002.exists():
        pytest.skip("seed 002 not available")
    text = SEED_002.read_text(encoding="utf-8")
    printed = re.findall(r"(\d+\.\d\d) ± (\d+\.\d\d)", text)
    ours = [(f"{m:.2f}", f"{s:05.2f}") for rows, _ in rb.REPORT002_TABLE1.values() for m, s in rows]
    assert ours == printed
    for _, avg in rb.REPORT002_TABLE1.values():
        assert f"{avg:.2f}" in text


def test_evaluate_policies_is_deterministic_and_batch_independent(policies):
    both = rb.evaluate_policies(policies[:2], 6, max_episode_steps=100)
    assert both.shape == (2, 6)
    np.testing.assert_array_equal(both, rb.evaluate_policies(policies[:2], 6, max_episode_steps=100))
    np.testing.assert_array_equal(both[1], rb.evaluate_policies([policies[1]], 6, max_episode_steps=100)[0])
    greedy = rb.evaluate_policies(policies, 6, max_episode_steps=100, greedy=True)
    assert greedy.shape == (3, 6) and np.all((greedy >= 1) & (greedy <= 100))
    batch = rb.evaluate_policies(policies[:1], 3, max_episode_steps=100, record_states=True, as_batch=True)
    np.testing.assert_array_equal(batch.returns, batch.lengths)  # the +1 reward
    np.testing.assert_array_equal(batch.returns, both[0, :3])  # episode e does not depend on how many follow
    assert batch.states.shape == (3, 101, 4)


def test_trained_policies_beat_random(policies):
    random_mean = random_baseline(200, seed=rb.TEST_SEED, max_episode_steps=100).lengths.mean()
    scores = rb.evaluate_policies(policies, 20, max_episode_steps=100).mean(axis=1)
    assert scores.mean() > 1.5 * random_mean


def test_variance_study_shapes_and_seeds(tiny_study):
    s = tiny_study
    assert s.limits == (20, 50) and s.seeds == [0, 1, 2]
    for T in s.limits:
        r = s.results[T]
        assert r.episode_returns.shape == (3, 6) and np.all(r.episode_returns <= T)
        assert r.eval_at.tolist() == [3, 6] and r.eval_returns.shape == (3, 2, 2)
        assert s.test_returns[T].shape == (3, 4) and s.test_scores(T).shape == (3,)
        assert s.test_scores(T, sampled=True).shape == (3,)
        assert s.checkpoint_scores(T, 3).shape == (3, 2)
    with pytest.raises(ValueError, match="no checkpoint at 4"):
        s.checkpoint_scores(20, 4)
    # seed k of the study is train(config, seed=k)
    cfg = ReinforceConfig(episodes=6, max_episode_steps=50, eval_every=3, eval_episodes=2, eval_max_steps=50,
                          eval_greedy=True, progress=False)
    single = train(cfg, seed=2)
    np.testing.assert_array_equal(single.episode_returns, s.results[50].episode_returns[2])
    np.testing.assert_array_equal(single.eval_returns, s.results[50].eval_returns[2])


def test_train_configs_same_in_parallel():
    cfgs = [ReinforceConfig(episodes=3, max_episode_steps=30), ReinforceConfig(episodes=3, max_episode_steps=60)]
    serial = rb.train_configs(cfgs, [0, 1], n_jobs=1)
    parallel = rb.train_configs(cfgs, [0, 1], n_jobs=2)
    for a, b in zip(serial, parallel):
        np.testing.assert_array_equal(a.episode_returns, b.episode_returns)


def test_table_rows_pick_distinct_seeds_per_budget():
    eval_at = np.array([200, 300, 500])
    eval_returns = np.arange(9 * 3 * 5, dtype=float).reshape(9, 3, 5)  # seed, checkpoint, run
    fake = rb.VarianceStudy((200,), list(range(9)), {200: SimpleNamespace(eval_at=eval_at, eval_returns=eval_returns)},
                            {}, {}, 500)
    rows = rb.table_rows(fake, 200, (200, 300, 500), 3)
    assert [r["seed"] for r in rows] == list(range(9))
    assert [r["budget"] for r in rows] == [200] * 3 + [300] * 3 + [500] * 3
    r = rows[4]  # budget 300, agent 2, seed 4: runs eval_returns[4, 1]
    assert r["agent"] == 2 and r["mean"] == eval_returns[4, 1].mean()
    assert r["std"] == pytest.approx(eval_returns[4, 1].std(ddof=1))
    assert r["average"] == pytest.approx(np.mean([eval_returns[s, 1].mean() for s in (3, 4, 5)]))
    assert (r["report_mean"], r["report_std"], r["report_average"]) == (211.31, 1.24, 374.13)


def test_first_reach():
    assert rb.first_reach([1, 5, 3, 9], 5) == 1
    assert rb.first_reach([1, 2], 5) is None
    assert rb.first_reach([7, 1], 5) == 0


def test_baseline_study_writes_its_numbers(tmp_path):
    summary = rb.STUDIES["baseline"](full=False, out=tmp_path)
    stored = json.loads((tmp_path / "baseline.json").read_text())
    assert stored["limit_500"]["mean"] == pytest.approx(summary["limit_500"]["mean"])
    lengths = np.load(tmp_path / "lengths_500.npy")
    assert lengths.size == rb.BOOK["baseline_episodes"]
    assert summary["limit_500"]["mean"] == pytest.approx(random_baseline(1000, seed=0).lengths.mean())
    assert summary["limit_500"]["max"] < summary["report002_at_most"]
