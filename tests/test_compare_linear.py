"""The LQR problem for model-free learners, and its judge."""

import math

import numpy as np
import pytest

from cartpole_course.compare import QuadraticTask, exact_cost, gain_distance, identify_and_design


@pytest.fixture(scope="module")
def task():
    return QuadraticTask()


def test_exact_cost_sums_the_linear_model(task):
    Ts, Ta = task.linear_model()
    K = task.optimal_gain()
    A = Ts + Ta @ K[None]
    cost, sigma = 0.0, task.start_covariance
    W = 5 * np.eye(4) + K[:, None] @ K[None]
    for _ in range(5000):
        cost += np.trace(W @ sigma)
        sigma = A @ sigma @ A.T
    assert math.isclose(exact_cost(K, Ts, Ta, 5 * np.eye(4), 1.0, sigma * 0 + task.start_covariance), cost, rel_tol=1e-9)
    assert exact_cost(np.zeros(4), Ts, Ta, 5 * np.eye(4), 1.0, task.start_covariance) == math.inf


def test_k_inf_is_the_best_gain(task):
    Ts, Ta = task.linear_model()
    K = task.optimal_gain()
    c = exact_cost(K, Ts, Ta, 5 * np.eye(4), 1.0, task.start_covariance)
    rng = np.random.default_rng(0)
    for d in rng.normal(size=(20, 4)):
        assert exact_cost(K + 0.1 * d, Ts, Ta, 5 * np.eye(4), 1.0, task.start_covariance) > c
    assert gain_distance(K, K) == 0.0 and math.isclose(float(gain_distance(2 * K, K)), 1.0)


def test_simulator_cost_near_the_linear_models(task):
    K = task.optimal_gain()
    starts = task.starts(np.random.default_rng(1), 4000)
    sim = task.rollouts(K, starts).mean()
    Ts, Ta = task.linear_model()
    exact = exact_cost(K, Ts, Ta, 5 * np.eye(4), 1.0, task.start_covariance)
    assert abs(sim / exact - 1) < 0.05  # sampling error of 4000 starts and a 10 s horizon


def test_failures_pay_the_fail_cost(task):
    costs, states, step_costs, played = task.rollouts(np.zeros(4), np.array([[0.0, 0.0, 0.05, 0.0]]), record=True)
    assert not played[-1, 0] and step_costs[-1, 0] == task.fail_cost
    assert costs[0] > task.fail_cost * (~played).sum() - 1e-9


def test_certainty_equivalence_with_enough_data(task):
    K, Ts_hat, _ = identify_and_design(task, 5000, np.random.default_rng(2))
    assert gain_distance(K, task.optimal_gain()) < 0.05


def test_task_checks_its_fields():
    with pytest.raises(ValueError, match="QuadraticTask.horizon"):
        QuadraticTask(horizon=0)
    with pytest.raises(ValueError, match="QuadraticTask.fail_cost"):
        QuadraticTask(fail_cost=-1.0)
