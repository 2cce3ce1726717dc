r"""The one problem where the answer is known: a linear policy for a quadratic reward.

Part IV closes the loop between the two halves of the course on the LQR
problem itself. The policy is linear, :math:`a = K s`; the reward of a step is
:math:`-(s^\top Q s + R a^2)` with report ``002``'s :math:`Q = 5I`, :math:`R = 1`;
the starts are Gymnasium's. On the linear model :math:`s' = T_s s + T_a a`
the best gain is the LQR gain :math:`K_\infty`, and the expected cost of any
gain is known in closed form (Fazel et al. 2018):

.. math::

    C(K) = \mathbb{E}_{s_0}\Big[\sum_{t \ge 0} s_t^\top Q s_t + R a_t^2\Big]
         = \operatorname{tr}(P_K \Sigma_0), \qquad
    P_K = Q + R K^\top K + (T_s + T_a K)^\top P_K (T_s + T_a K),

with :math:`\Sigma_0 = \mathbb{E}[s_0 s_0^\top]`; :math:`C(K) = \infty` when
:math:`T_s + T_a K` is unstable. A learner that does not know the model meets
the same problem through the simulator: :class:`QuadraticTask` runs batches of
linear policies on the nonlinear cart-pole (on the course's one episode loop,
:func:`cartpole_course.system.rollout.run_episodes`, which the evaluator of the
learned policies runs too) and returns their costs. The learners are
:mod:`cartpole_course.rl.random_search` (Mania et al. 2018) and :mod:`cartpole_course.rl.linear_reinforce`; the
judge is :func:`exact_cost` and :func:`gain_distance`, which do know the model.
:func:`identify_and_design` is the certainty-equivalent alternative of Recht
(2019): fit :math:`T_s, T_a` to N simulator steps by least squares, then solve
the Riccati equation for the fitted model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from ..params import CartPoleParams
from ..system.physics import step_unchecked
from ..system.rollout import LinearFeedback, run_episodes
from ..system.task import CartPoleTask

__all__ = ["QuadraticTask", "exact_cost", "gain_distance", "identify_and_design"]


@dataclass(frozen=True)
class QuadraticTask:
    """The LQR problem as the simulator poses it: H steps of quadratic cost from Gymnasium's starts.

    Parameters
    ----------
    params : CartPoleParams
        The robot (Gymnasium's by default).
    q : float
        :math:`Q = q I` (report 002: 5).
    r : float
        :math:`R` (report 002: ρ = 1).
    horizon : int
        Steps per rollout H.
    reset_bounds : float
        Each start component is uniform in [-reset_bounds, reset_bounds] (Gymnasium: 0.05).
    x_limit, theta_limit : float, optional
        A rollout that crosses \\|x\\| > x_limit or \\|θ\\| > theta_limit has failed (the
        episode's termination is :meth:`cartpole_course.CartPoleTask.terminated`, written once; by
        default the robot's own limits, ``params.x_threshold`` and ``params.theta_threshold``,
        Gymnasium's 2.4 m and 12°): it stops, and pays ``fail_cost`` for each step it did
        not play.
    fail_cost : float
        The cost of a step lost by failing; well above the cost of any state
        inside the limits, so that surviving comes first. A gain that never
        fails from these starts never pays it, so the optimum is unchanged.
    """

    params: CartPoleParams = field(default_factory=CartPoleParams)
    q: float = 5.0
    r: float = 1.0
    horizon: int = 500
    reset_bounds: float = 0.05
    x_limit: float | None = None
    theta_limit: float | None = None
    fail_cost: float = 100.0

    def __post_init__(self):
        if not isinstance(self.params, CartPoleParams):
            raise TypeError(f"QuadraticTask.params must be a CartPoleParams, got {type(self.params).__name__}")
        if self.x_limit is None:
            object.__setattr__(self, "x_limit", float(self.params.x_threshold))
        if self.theta_limit is None:
            object.__setattr__(self, "theta_limit", float(self.params.theta_threshold))
        for name in ("q", "r", "reset_bounds", "x_limit", "theta_limit", "fail_cost"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"QuadraticTask.{name} must be a finite number > 0, got {v!r}")
        if isinstance(self.horizon, bool) or not isinstance(self.horizon, (int, np.integer)) or self.horizon < 1:
            raise ValueError(f"QuadraticTask.horizon must be an integer >= 1, got {self.horizon!r}")

    # ------------------------------------------------------------ the model
    def linear_model(self):
        """``(Ts (4, 4), Ta (4, 1))``: the Euler model about the upright (what a designer would use)."""
        from . import lqr

        return lqr.upright_discrete_system(self.params)

    def optimal_gain(self) -> np.ndarray:
        r""":math:`K_\infty`, shape (4,): :func:`cartpole_course.lqr.dlqr_gain` for :math:`Q = qI`, :math:`R = r`."""
        from . import lqr

        return lqr.dlqr_gain(*self.linear_model(), self.q * np.eye(4), self.r)[0]

    @property
    def start_covariance(self) -> np.ndarray:
        """:math:`\\Sigma_0`, shape (4, 4): the uniform starts' second moment, ``b² / 3 I``."""
        return self.reset_bounds**2 / 3.0 * np.eye(4)

    @property
    def episode_task(self) -> CartPoleTask:
        """The episode's description (its termination): the robot, ``x_limit`` and ``theta_limit``."""
        return CartPoleTask(params=self.params, x_limit=self.x_limit, theta_limit=self.theta_limit,
                            max_episode_steps=self.horizon)

    # -------------------------------------------------------- the simulator
    def starts(self, rng: np.random.Generator, shape) -> np.ndarray:
        """Start states of the given batch shape (..., 4), uniform in ±``reset_bounds``."""
        return rng.uniform(-self.reset_bounds, self.reset_bounds, size=tuple(np.atleast_1d(shape)) + (4,))

    def rollouts(self, gains, starts, force_noise=None, record: bool = False):
        """Play linear policies on the nonlinear cart-pole for ``horizon`` steps.

        Parameters
        ----------
        gains : ndarray, shape (..., 4)
            One gain per rollout (N per state unit), :math:`a = K s`.
        starts : ndarray, shape (..., 4)
            One start per rollout.
        force_noise : ndarray, shape (horizon, ...), optional
            Added to the force of each step (N): the exploration of a Gaussian policy.
        record : bool
            Also return the states (horizon, ..., 4), the step costs (horizon, ...)
            and whether each step was played (horizon, ...) bool.

        Returns
        -------
        costs : ndarray, shape (...)
            :math:`\\sum_{t < H} c_t` with :math:`c_t = s_t^\\top Q s_t + R a_t^2` for the
            steps played and ``fail_cost`` for each step lost to a failure.
        """
        K = np.asarray(gains, dtype=np.float64)
        s = np.array(starts, dtype=np.float64)
        if K.shape[-1] != 4 or s.shape[-1] != 4 or np.broadcast_shapes(K.shape, s.shape) != s.shape:
            raise ValueError(f"gains {K.shape} and starts {s.shape} must both have shape (..., 4)")
        batch, H = s.shape[:-1], self.horizon
        flat = s.reshape(-1, 4)
        noise = None if force_noise is None else np.broadcast_to(force_noise, (H,) + batch).reshape(H, -1)
        controller = LinearFeedback(np.broadcast_to(K, s.shape).reshape(-1, 4), noise)
        # the one episode loop; a failed rollout pays fail_cost for each step it did not play
        ep = run_episodes(self.episode_task, controller, flat, rewards=self.step_costs,
                          lost_step_reward=self.fail_cost, record=record)
        costs = ep.returns.reshape(batch)
        if record:
            played = np.arange(H)[:, None] < ep.lengths
            return (costs, ep.states[:H].reshape((H,) + s.shape), ep.rewards.reshape((H,) + batch),
                    played.reshape((H,) + batch))
        return costs

    def step_costs(self, states, forces, next_states=None, memory=None):
        """``(c (N,), memory)``: :math:`c = s^\\top Q s + R a^2` of each step (the loop's ``rewards``)."""
        s, a = states, forces
        c = self.q * (s[..., 0] ** 2 + s[..., 1] ** 2 + s[..., 2] ** 2 + s[..., 3] ** 2) + self.r * a * a
        return c, memory


def exact_cost(K, Ts, Ta, Q, R, sigma0) -> float:
    r"""The infinite-horizon expected cost :math:`C(K) = \operatorname{tr}(P_K \Sigma_0)` on the linear model.

    Parameters
    ----------
    K : array_like, shape (4,) or (1, 4)
        The gain, :math:`a = K s`.
    Ts, Ta : ndarray, shape (n, n) and (n, 1)
    Q : ndarray, shape (n, n)
    R : float
    sigma0 : ndarray, shape (n, n)
        :math:`\mathbb{E}[s_0 s_0^\top]`.

    Returns
    -------
    float
        ``inf`` if the closed loop :math:`T_s + T_a K` has an eigenvalue on or outside the unit circle.
    """
    k = np.asarray(K, dtype=np.float64).reshape(1, -1)
    A = Ts + Ta @ k
    if np.max(np.abs(np.linalg.eigvals(A))) >= 1.0:
        return math.inf
    P = scipy.linalg.solve_discrete_lyapunov(A.T, Q + R * k.T @ k)
    return float(np.trace(P @ sigma0))


def gain_distance(K, K_ref) -> np.ndarray:
    r"""Relative distance :math:`\|K - K_\mathrm{ref}\| / \|K_\mathrm{ref}\|` (Euclidean), for K of shape (..., 4)."""
    K = np.asarray(K, dtype=np.float64)
    ref = np.asarray(K_ref, dtype=np.float64).reshape(4)
    return np.linalg.norm(K - ref, axis=-1) / np.linalg.norm(ref)


def identify_and_design(task: QuadraticTask, n_steps: int, rng: np.random.Generator, rollout_steps: int = 10,
                        force_std: float = 1.0):
    r"""Certainty equivalence (Recht 2019): fit the model to ``n_steps`` simulator steps, then design LQR.

    Short rollouts of ``rollout_steps`` steps from the task's starts, with random
    forces :math:`a \sim N(0, \text{force\_std}^2)`, give transitions
    :math:`(s, a, s')`; least squares fits :math:`s' \approx \hat T_s s + \hat T_a a`
    and :func:`cartpole_course.lqr.dlqr_gain` solves the fitted problem.

    Parameters
    ----------
    task : QuadraticTask
    n_steps : int
        Simulator steps (a multiple of ``rollout_steps``; at least 5 transitions).
    rng : numpy.random.Generator
        Draws the starts and the forces.
    rollout_steps : int
    force_std : float
        (N).

    Returns
    -------
    K : ndarray, shape (4,)
        The gain for the fitted model (NaN if that model cannot be stabilised).
    Ts_hat, Ta_hat : ndarray, shape (4, 4) and (4, 1)
    """
    from . import lqr

    n_roll = max(1, int(n_steps) // int(rollout_steps))
    s = task.starts(rng, n_roll)
    forces = rng.normal(0.0, force_std, size=(rollout_steps, n_roll))
    X, Y = [], []
    for t in range(rollout_steps):
        nxt = step_unchecked(s, forces[t], task.params)
        X.append(np.concatenate([s, forces[t][:, None]], axis=1))
        Y.append(nxt)
        s = nxt
    X, Y = np.concatenate(X), np.concatenate(Y)
    theta, *_ = np.linalg.lstsq(X, Y, rcond=None)  # Y = X theta, theta (5, 4)
    Ts_hat, Ta_hat = theta[:4].T, theta[4:].T
    try:
        K = lqr.dlqr_gain(Ts_hat, Ta_hat, task.q * np.eye(4), task.r)[0]
    except (ValueError, np.linalg.LinAlgError, ArithmeticError):
        K = np.full(4, np.nan)
    return K, Ts_hat, Ta_hat
