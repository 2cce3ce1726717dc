"""Measures, bootstrap intervals over the shared states, the best of each column."""

import numpy as np

from cartpole_course.compare import (BALANCE_COLUMNS, Estimate, Missing, balance_trial, best_rows, build_contestants,
                                     format_table, run, summarize)
from cartpole_course.compare.measures import estimate


def test_estimate_is_a_ratio_of_sums_with_a_percentile_interval():
    num, den = np.array([1.0, 0.0, 1.0, 1.0]), np.ones(4)
    e = estimate(num, den, np.random.default_rng(0).integers(0, 4, (500, 4)), scale=100.0)
    assert e.value == 75.0 and 0.0 <= e.low <= 75.0 <= e.high <= 100.0
    assert np.isnan(estimate(np.zeros(3), np.zeros(3)).value)


def test_summaries_and_best_rows():
    contestants, _ = build_contestants(names=["clamped LQR", "random"])
    trial = balance_trial(30, steps=200)
    sums = {c.name: summarize(run(c, trial), 0.02, n_boot=200) for c in contestants}
    assert sums["clamped LQR"]["success"].value == 100.0
    assert sums["random"]["success"].value == 0.0
    best = best_rows(sums)
    assert best["success"] == ["clamped LQR"] and best["rms_force"] == ["clamped LQR"]
    table = format_table(sums, missing=[Missing("PID", "model-based", "ch-x", "not landed yet: no module")])
    assert "100.0" in table and "*" in table and "not landed yet: no module" in table


def test_ties_are_all_best():
    s = {"a": {"success": Estimate(100.0, 99, 100)}, "b": {"success": Estimate(100.0, 98, 100)},
         "c": {"success": Estimate(90.0, 80, 95)}}
    assert best_rows(s, BALANCE_COLUMNS[:1]) == {"success": ["a", "b"]}
    assert best_rows(s, BALANCE_COLUMNS[:1], exclude=["a"]) == {"success": ["b"]}
