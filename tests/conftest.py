"""Shared test fixtures (kept small). Figures render off-screen with Agg."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib  # noqa: E402

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import scipy.linalg  # noqa: E402

from cartpole_course import CartPoleParams, step  # noqa: E402


def _dlqr_gain(params: CartPoleParams) -> np.ndarray:
    """Reward-form discrete LQR gain K (a = K s) from a finite-difference linearisation
    of `step` about the upright equilibrium, Q = I, R = 1 (independent of lqr.py)."""
    eps = 1e-6
    A = np.empty((4, 4))
    for i in range(4):
        e = np.zeros(4)
        e[i] = eps
        A[:, i] = (step(e, 0.0, params) - step(-e, 0.0, params)) / (2 * eps)
    B = ((step(np.zeros(4), eps, params) - step(np.zeros(4), -eps, params)) / (2 * eps))[:, None]
    R = np.eye(1)
    P = scipy.linalg.solve_discrete_are(A, B, np.eye(4), R)
    return -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)[0]


@pytest.fixture(scope="session")
def lqr_gain() -> np.ndarray:
    """An LQR gain, shape (4,), that balances the default cart-pole."""
    return _dlqr_gain(CartPoleParams())


@pytest.fixture
def blocking():
    """The course's own answers blocked while the test runs (as in self-check and the grader), then as before."""
    from cartpole_course.checks import _block

    before = _block.blocking_enabled()
    _block.set_blocking(True)
    yield
    _block.set_blocking(before)
