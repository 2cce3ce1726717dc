"""The reward-design studies at a toy size: structure, determinism, storage and its check."""

import dataclasses

import numpy as np
import pytest

from cartpole_course.studies import Budget, StoredStudy, get_study, run_study
from cartpole_course.studies import rewards as rx

TINY = {name: Budget(2, 5, 40, 3, 60) for name in rx.SPECS}


@pytest.fixture(scope="session")
def tiny():
    return rx.run_studies(list(rx.SPECS), TINY, seed_parts=1)


def test_the_studies_are_registered():
    for name in ("balance", "oscillation", "biased", "slide", "slide_relu"):
        spec = get_study(name)
        assert spec.chapter == "ch-rewards" and spec.verify is not None
        assert spec.full == rx.FULL[name] and spec.book == rx.BOOK[name]


def test_full_budgets_are_the_reports_sizes():
    assert rx.FULL["slide"] == Budget(10, 2750, 2500, 100, 3000)  # report 002
    o = rx.FULL["oscillation"]
    assert (o.episodes, o.max_episode_steps, o.test_steps, o.seeds) == (1000, 500, 1000, 10)  # report 001
    assert (rx.FULL["balance"].episodes, rx.FULL["balance"].max_episode_steps) == (1000, 500)


def test_studies_have_their_runs_and_tests(tiny):
    assert set(tiny) == set(rx.SPECS)
    assert set(tiny["balance"]) == {"x0=0", "x0=-1"}
    assert set(tiny["oscillation"]) == {"oscillation", "oscillation_v2"}
    assert set(tiny["slide"]) == {"best", "final"}
    for name, study in tiny.items():
        for label, runs in study.items():
            b = TINY[name]
            assert runs.per_run("lengths").shape == (b.seeds, b.test_episodes)
            assert runs.per_run("states").shape == (b.seeds, b.test_episodes, b.test_steps + 1, 4)
            assert runs.result.episode_returns.shape == (b.seeds, b.episodes)
            assert runs.x_histograms().shape == (b.seeds, 96)
    slide = tiny["slide"]["best"]
    assert slide.result.config.extra_sigmoid_layer and slide.result.config.activation == "sigmoid"
    assert slide.result.policies[0].activations == ("sigmoid", "sigmoid")  # report 002: ReLU replaced
    assert tiny["slide_relu"]["best"].result.policies[0].activations == ("relu", "sigmoid")
    assert slide.result.policies[0].obs_dim == 6  # the one-hot direction
    assert tiny["slide"]["final"].result is slide.result
    assert tiny["balance"]["x0=-1"].result.config.reward_kwargs == {"x0": -1.0}
    assert tiny["biased"]["biased"].weights == "final"  # report 002 stops early for the slide task only


def test_split_training_is_the_same_as_one_batch(tiny):
    split = rx.run_studies(["biased"], TINY, seed_parts=2)["biased"]["biased"]
    whole = tiny["biased"]["biased"]
    assert np.array_equal(split.result.episode_returns, whole.result.episode_returns)
    assert np.array_equal(split.tests.lengths, whole.tests.lengths)


def test_same_budget_same_numbers(tiny):
    again = rx.run_studies(["oscillation"], TINY, seed_parts=1)["oscillation"]["oscillation_v2"]
    first = tiny["oscillation"]["oscillation_v2"]
    assert np.array_equal(again.result.episode_returns, first.result.episode_returns)
    assert np.array_equal(again.tests.states, first.tests.states, equal_nan=True)


def test_summaries(tiny):
    s = rx.summarise(tiny["balance"]["x0=-1"])
    assert s["target"] == -1.0 and s["test_length"].shape == (2,) and np.all(s["learned_at"] == 6)
    assert "trace_checkpoints" in rx.summarise(tiny["slide"]["best"])
    assert rx.pick_slider([1.0, 3.0, 3.0], [5.0, 1.0, 2.0]) == 2


def test_unknown_study_is_refused():
    with pytest.raises(ValueError, match="unknown studies"):
        rx.run_studies(["nope"], TINY)


def test_slide_study_stores_what_the_chapter_reads_and_verifies(tmp_path, monkeypatch):
    from cartpole_course.studies import _study

    spec = get_study("slide")
    monkeypatch.setitem(_study._REGISTRY, "slide", dataclasses.replace(spec, book=TINY["slide"]))
    summary = run_study("slide", "book", tmp_path)
    assert set(summary["metrics"]) == {"best", "final"}
    stored = StoredStudy(tmp_path)
    a = stored.arrays("best")
    k, e = int(a["slider"]), int(a["slider_episode"])
    assert a["slider_states"].shape[0] == a["test_lengths"][k, e] + 1
    assert {c.what.split(":")[0] for c in stored.verify()} and all(c.ok for c in stored.verify())
    assert "policies.npz" in {p.name for p in tmp_path.iterdir()}
