"""cartpole_course.studies.rl_basics: the RL chapter's studies, on tiny budgets."""

import numpy as np
import pytest

from cartpole_course.studies import Budget, StoredStudy, get_study, run_study
from cartpole_course.studies import rl_basics as rb
from cartpole_course.rl import TEST_SEED, ReinforceConfig, evaluate_policies, random_baseline, train, train_batched

TINY = dict(n_seeds=3, limits=(20, 50), episodes=6, eval_every=3, eval_runs=2, test_episodes=4, test_steps=50)


@pytest.fixture(scope="session")
def tiny_study():
    return rb.variance_study(**TINY)


def test_studies_are_registered_with_the_reports_sizes():
    for name in ("baseline", "variance", "learning_rate"):
        spec = get_study(name)
        assert spec.chapter == "ch-rl" and spec.description and spec.verify is not None
    v = get_study("variance").full
    assert (v.seeds, v.episodes, v.test_episodes, v.test_steps) == (30, 1000, 100, 500)  # report 002: 30 runs
    assert v.limits == (200, 500) and v.eval_runs == 5  # report 002 Table 1: five runs per agent
    assert get_study("baseline").full.test_episodes == 100_000


def test_trained_policies_beat_random():
    policies = train_batched(ReinforceConfig(episodes=100, max_episode_steps=100, progress=False), seeds=[0, 1]).policies
    random_mean = random_baseline(200, max_episode_steps=100).lengths.mean()
    scores = evaluate_policies(policies, 20, max_episode_steps=100).mean_returns()
    assert scores.mean() > 1.5 * random_mean


def test_variance_study_shapes_and_seeds(tiny_study):
    s = tiny_study
    assert s.limits == (20, 50) and s.seeds == [0, 1, 2]
    for T in s.limits:
        assert s.episode_returns[T].shape == (3, 6) and np.all(s.episode_returns[T] <= T)
        assert s.eval_at.tolist() == [3, 6] and s.eval_returns[T].shape == (3, 2, 2)
        assert s.test_returns[T].shape == (3, 4) and s.test_scores(T).shape == (3,)
        assert s.test_scores(T, sampled=True).shape == (3,)
        assert s.checkpoint_scores(T, 3).shape == (3, 2)
        assert len(s.policies[T]) == 3
    with pytest.raises(ValueError, match="no checkpoint at 4"):
        s.checkpoint_scores(20, 4)
    # seed k of the study is train(config, seed=k), its evaluations included
    cfg = rb.variance_configs(6, [50], eval_every=3, eval_runs=2, test_steps=50)[0]
    single = train(cfg, seed=2)
    np.testing.assert_array_equal(single.episode_returns, s.episode_returns[50][2])
    np.testing.assert_array_equal(single.eval_returns, s.eval_returns[50][2])
    # the final test is the one evaluator on the package's test episodes
    again = evaluate_policies(s.policies[50], 4, TEST_SEED, max_episode_steps=50, greedy=True).returns
    np.testing.assert_array_equal(again, s.test_returns[50])


def test_variance_study_stores_and_loads_exactly(tiny_study, tmp_path):
    tiny_study.save(tmp_path)
    # the shape of what run_variance writes: summary config with limits and test_steps
    import json

    (tmp_path / "summary.json").write_text(json.dumps({"study": "variance", "seeds": [0, 1, 2],
                                                       "config": {"limits": [20, 50], "test_steps": 50}}))
    back = rb.VarianceStudy.from_stored(StoredStudy(tmp_path))
    for T in (20, 50):
        np.testing.assert_array_equal(back.episode_returns[T], tiny_study.episode_returns[T])
        np.testing.assert_array_equal(back.test_returns_sampled[T], tiny_study.test_returns_sampled[T])
        np.testing.assert_array_equal(evaluate_policies(back.policies[T], 3, max_episode_steps=50).returns,
                                      evaluate_policies(tiny_study.policies[T], 3, max_episode_steps=50).returns)


def test_train_configs_same_in_parallel():
    cfgs = [ReinforceConfig(episodes=3, max_episode_steps=30), ReinforceConfig(episodes=3, max_episode_steps=60)]
    from cartpole_course.studies._tasks import running_on

    serial = rb.train_configs(cfgs, [0, 1])
    with running_on(2):  # one task per configuration, on two processes
        parallel = rb.train_configs(cfgs, [0, 1])
    for a, b in zip(serial, parallel):
        np.testing.assert_array_equal(a.episode_returns, b.episode_returns)


def test_first_reach():
    assert rb.first_reach([1, 5, 3, 9], 5) == 1
    assert rb.first_reach([1, 2], 5) is None
    assert rb.first_reach([7, 1], 5) == 0


def test_baseline_study_writes_its_numbers_and_verifies(tmp_path):
    summary = run_study("baseline", "book", tmp_path)
    stored = StoredStudy(tmp_path)
    lengths = stored.arrays("baseline")["lengths_500"]
    assert lengths.size == get_study("baseline").book.test_episodes == summary["metrics"]["limit_500"]["n"]
    np.testing.assert_array_equal(lengths, random_baseline(lengths.size).lengths)
    assert all(c.ok for c in stored.verify())
    # a hand edit is caught
    import json

    data = dict(np.load(tmp_path / "baseline.npz"))
    data["lengths_200"][5] += 1
    np.savez_compressed(tmp_path / "baseline.npz", **data)
    assert not all(c.ok for c in stored.verify())


def test_learning_rate_study_at_a_toy_size(tmp_path, monkeypatch):
    import dataclasses

    from cartpole_course.studies import _study

    spec = get_study("learning_rate")
    toy = spec.book.replace(seeds=2, episodes=8, test_episodes=3, test_steps=60, learning_rates=[0.01, 0.05])
    monkeypatch.setitem(_study._REGISTRY, "learning_rate", dataclasses.replace(spec, book=toy))
    summary = run_study("learning_rate", "book", tmp_path)
    assert set(summary["metrics"]["scores"]) == {"0.01", "0.05"}
    assert StoredStudy(tmp_path).arrays("learning_rate")["episode_lengths"].shape == (2, 2, 8)
