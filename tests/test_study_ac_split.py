"""The actor-critic studies split a large batch of configurations over its seeds; every run stays the same."""

import doctest

import numpy as np
import pytest

from cartpole_course.rl.actor_critic import EPOCH_FIELDS
from cartpole_course.rl.runtime import keep_freed_memory
from cartpole_course.studies import actor_critic as study

TINY = study.ActorCriticBudget(seeds=3, episodes=2, max_episode_steps=30, test_episodes=1, test_steps=30,
                               rollouts=4)


def test_seed_chunks():
    assert doctest.testmod(study, verbose=False).failed == 0
    assert study.seed_chunks(6, range(5)) == [[0, 1, 2], [3, 4]]
    assert study.seed_chunks(7, range(5), per_task=18) == [[0, 1], [2, 3], [4]]
    assert study.seed_chunks(30, range(2), per_task=18) == [[0], [1]]  # a chunk holds one seed at least
    for n_configs in (1, 2, 5, 6, 9):
        chunks = study.seed_chunks(n_configs, range(10))
        assert [s for c in chunks for s in c] == list(range(10))
        assert max(len(c) for c in chunks) * n_configs <= max(18, n_configs)
        assert max(map(len, chunks)) - min(map(len, chunks)) <= 1
    with pytest.raises(ValueError):
        study.seed_chunks(0, range(3))


def test_split_batches_give_every_run_as_one_batch_does(monkeypatch):
    names = ["stabilised", "no_huber", "no_cos_sin"]
    whole = study._train_grouped(names, TINY, [0, 1, 2])
    monkeypatch.setattr(study, "RUNS_PER_TASK", 2)  # the two-config batch now splits into three seed chunks
    assert study.seed_chunks(2, [0, 1, 2], per_task=2) == [[0], [1], [2]]
    split = study._train_grouped(names, TINY, [0, 1, 2])
    for name in names:
        assert split[name].seeds == [0, 1, 2]
        for field in EPOCH_FIELDS:
            np.testing.assert_array_equal(split[name].curves[field], whole[name].curves[field], err_msg=field)
        for a, b in zip(split[name].policies, whole[name].policies):
            for wa, wb in zip(a.weights, b.weights):
                assert np.array_equal(wa.detach().numpy(), wb.detach().numpy())
        np.testing.assert_array_equal(split[name].env_steps, whole[name].env_steps)


def test_keeping_freed_memory_changes_no_value(tmp_path):
    """A run in a process that returns freed memory to the system equals one in a process that keeps it."""
    import os
    import subprocess
    import sys

    from cartpole_course.rl.actor_critic import train

    out = tmp_path / "plain.npz"
    code = ("import numpy as np; from cartpole_course.studies import actor_critic as s; "
            "from cartpole_course.rl.actor_critic import train; from cartpole_course.rl.runtime import keep_freed_memory; "
            f"b = s.ActorCriticBudget(**{TINY.__dict__!r}); r = train(s.config_for('stabilised', b), seed=4); "
            "assert keep_freed_memory() is False; "
            f"np.savez({str(out)!r}, **r.curves())")
    subprocess.run([sys.executable, "-c", code], check=True,
                   env={**os.environ, "CARTPOLE_COURSE_KEEP_MEMORY": "0"})
    kept = train(study.config_for("stabilised", TINY), seed=4)
    plain = np.load(out)
    for field in EPOCH_FIELDS:
        np.testing.assert_array_equal(plain[field], kept.curves()[field], err_msg=field)
