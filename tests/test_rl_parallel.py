"""joblib over seeds: the same numbers as the batched trainer, whatever the jobs or chunks."""

import numpy as np
import pytest
import torch
from joblib import parallel_config

from cartpole_course.rl import ReinforceConfig, train_batched, train_parallel

CFG = ReinforceConfig(episodes=15, eval_every=5, eval_episodes=2, progress=False)
SEEDS = [5, 6, 7]


@pytest.fixture(scope="session")
def reference():
    return train_batched(CFG, seeds=SEEDS)


def assert_same(a, b):
    assert a.seeds == b.seeds
    np.testing.assert_array_equal(a.episode_returns, b.episode_returns)
    np.testing.assert_array_equal(a.eval_returns, b.eval_returns)
    for p, q in zip(a.policies, b.policies):
        assert all(torch.equal(x, y) for x, y in zip(p.parameters(), q.parameters()))


def test_two_processes_give_the_batched_result(reference):
    assert_same(train_parallel(CFG, seeds=SEEDS, n_jobs=2), reference)


def test_chunking_and_backend_do_not_matter(reference):
    assert_same(train_parallel(CFG, seeds=SEEDS, n_jobs=1, seeds_per_job=1), reference)
    with parallel_config(backend="threading"):  # how a Dask or Ray backend is chosen, too
        assert_same(train_parallel(CFG, seeds=SEEDS, n_jobs=2, seeds_per_job=2), reference)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"seeds": []}, "at least one seed, got 0 seeds"),
        ({"seeds": [1], "n_jobs": 0}, "n_jobs must be a non-zero integer"),
        ({"seeds": [1], "seeds_per_job": 0}, "seeds_per_job must be an integer >= 1"),
    ],
)
def test_bad_inputs(kwargs, match):
    with pytest.raises(ValueError, match=match):
        train_parallel(CFG, **kwargs)
