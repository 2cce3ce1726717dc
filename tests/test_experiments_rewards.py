"""The reward-design studies (chapter 8) at a toy size: structure, determinism, claims, the command."""

import json

import numpy as np
import pytest

from cartpole_course.experiments import rewards as rx
from cartpole_course.experiments import studies

TINY = {name: rx.Budget(2, 5, 40, 3, 60) for name in rx.SPECS}


@pytest.fixture(scope="module")
def tiny():
    return rx.run_studies(list(rx.SPECS), TINY, n_jobs=1)


def test_the_four_studies_are_registered():
    found = studies()
    for name in ("balance", "oscillation", "biased", "slide"):
        assert found[name] is rx.STUDIES[name]
        assert "--full" in found[name].__doc__


def test_full_budgets_are_the_reports_sizes():
    assert rx.FULL["slide"] == rx.Budget(10, 2750, 2500, 100, 3000)  # report 002
    assert (rx.FULL["oscillation"].episodes, rx.FULL["oscillation"].max_episode_steps,
            rx.FULL["oscillation"].test_steps, rx.FULL["oscillation"].runs) == (1000, 500, 1000, 10)  # report 001
    assert (rx.FULL["balance"].episodes, rx.FULL["balance"].max_episode_steps) == (1000, 500)
    for name in rx.SPECS:
        assert rx.BOOK[name].runs <= rx.FULL[name].runs and rx.BOOK[name].episodes <= rx.FULL[name].episodes


def test_studies_have_their_runs_and_tests(tiny):
    assert set(tiny) == set(rx.SPECS)
    assert set(tiny["balance"]) == {0.0, -1.0}
    assert set(tiny["oscillation"]) == {"oscillation", "oscillation_v2"}
    assert set(tiny["slide"]) == {"best", "final"}
    for name, study in tiny.items():
        for label, runs in study.items():
            b = TINY[name]
            assert runs.per_run("lengths").shape == (b.runs, b.test_episodes)
            assert runs.per_run("states").shape == (b.runs, b.test_episodes, b.test_steps + 1, 4)
            assert runs.result.episode_returns.shape == (b.runs, b.episodes)
    slide = tiny["slide"]["best"]
    assert slide.result.config.extra_sigmoid_layer
    assert slide.result.policies[0].obs_dim == 6  # the one-hot direction
    assert tiny["slide"]["final"].result is slide.result
    assert tiny["balance"][-1.0].result.config.reward_kwargs == {"x0": -1.0}


def test_split_training_is_the_same_as_one_batch(tiny):
    # biased and slide are trained in parts (by seeds) when n_jobs > 1; the parts join to the same runs
    split = rx.run_studies(["biased"], TINY, n_jobs=2)["biased"]["biased"]
    whole = tiny["biased"]["biased"]
    assert np.array_equal(split.result.episode_returns, whole.result.episode_returns)
    assert np.array_equal(split.tests.lengths, whole.tests.lengths)


def test_same_budget_same_numbers(tiny):
    again = rx.run_studies(["oscillation"], TINY, n_jobs=1)["oscillation"]["oscillation_v2"]
    first = tiny["oscillation"]["oscillation_v2"]
    assert np.array_equal(again.result.episode_returns, first.result.episode_returns)
    assert np.array_equal(again.tests.states, first.tests.states, equal_nan=True)


def test_summaries_and_claims(tiny):
    s = rx.summarise(tiny["balance"][-1.0])
    assert s["target"] == -1.0 and s["test_length"].shape == (2,) and np.all(s["learned_at"] == 6)
    assert "trace_checkpoints" in rx.summarise(tiny["slide"]["best"])
    rows = rx.claims(tiny)
    assert len(rows) == 17
    assert {r[0] for r in rows} == {"001", "002"}
    assert all(r[4] in ("yes", "no", "n/a") for r in rows)
    # five training episodes cannot test "a good policy by episode 400"
    assert rows[0][4] == "n/a"
    table = rx.format_claims(rows)
    assert table.splitlines()[0].split() == ["claim", "report", "ours", "agree?"]


def test_unknown_study_is_refused():
    with pytest.raises(ValueError, match="unknown studies"):
        rx.run_studies(["nope"], TINY)


def test_command_writes_results(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(rx.BOOK, "slide", TINY["slide"])
    summary = rx.STUDIES["slide"](False, tmp_path)
    data = json.loads((tmp_path / "results.json").read_text())
    assert data == summary
    assert set(data) == {"best", "final", "claims"}
    assert (tmp_path / "figure.png").stat().st_size > 0
    assert (tmp_path / "policies.pt").exists()
    assert "slide: extreme variance" in capsys.readouterr().out
