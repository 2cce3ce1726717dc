r"""REINFORCE with a linear-Gaussian policy, many seeds at once: the policy gradient on the LQR problem.

One file in the CleanRL manner: the configuration, the policy, the training
loop, in that order. The policy draws the force from a Gaussian around a
linear feedback, :math:`a = K s + \sigma\varepsilon`, :math:`\varepsilon \sim N(0, 1)`,
so :math:`\nabla_K \log\pi(a \mid s) = \varepsilon\, s / \sigma`. The learner
sees the cart-pole only through episodes of
:class:`~cartpole_course.control.quadratic_task.QuadraticTask` (states, forces and step
costs; never the model). After M episodes it steps along the REINFORCE
estimate of the gradient of the expected cost (Williams 1992; with the
cost-to-go :math:`C_t = \sum_{t' \ge t} c_{t'}` and a baseline :math:`b_t`, the
mean cost-to-go at step t of the episodes still playing),

.. math::

    \hat g = \frac{1}{M} \sum_{i=1}^{M} \sum_{t} \big(C^{(i)}_t - b_t\big)\,
        \frac{\varepsilon^{(i)}_t s^{(i)}_t}{\sigma},
    \qquad K \leftarrow K - \text{Adam}(\hat g),

with Adam's step (Kingma and Ba 2015) because :math:`\hat g` spans orders of
magnitude between a falling pole and a balanced one. This is the policy
gradient that Fazel et al. (2018) prove converges to :math:`K_\infty` on the
linear problem; here it runs on the nonlinear simulator.

Randomness: seed k's starts and noise come from
``numpy.random.default_rng((k, 4))``, one block per iteration, so
:func:`train` on several seeds gives each exactly its run on its own.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from .._validate import integer, positive_real
from ..control.quadratic_task import QuadraticTask

__all__ = ["LinearReinforceConfig", "LinearReinforceResult", "policy_gradient", "train"]


# ---------------------------------------------------------------- config
@dataclass
class LinearReinforceConfig:
    """Everything a linear-Gaussian REINFORCE run depends on (one value for every seed)."""

    seed: int = 0
    """The first seed (``python -m cartpole_course.rl linear_reinforce`` trains this one)."""
    iterations: int = 300
    """Updates of K."""
    episodes: int = 16
    """M, episodes per update."""
    sigma: float = 2.0
    """Standard deviation of the policy's force noise (N)."""
    learning_rate: float = 0.5
    """Adam's step size (N per state unit)."""
    beta1: float = 0.9
    """Adam's first-moment decay."""
    beta2: float = 0.999
    """Adam's second-moment decay."""
    horizon: int = 500
    """Steps per episode H."""
    initial_gain: tuple = (0.0, 0.0, 0.0, 0.0)
    """K at the start."""
    task: QuadraticTask = field(default_factory=QuadraticTask)
    """The quadratic-cost problem on the simulator (its horizon is replaced by ``horizon``)."""

    def __post_init__(self):
        for name in ("iterations", "episodes", "horizon", "seed"):
            integer(getattr(self, name), f"LinearReinforceConfig.{name}", 0 if name == "seed" else 1)
        for name in ("sigma", "learning_rate"):
            positive_real(getattr(self, name), f"LinearReinforceConfig.{name}")
        if not (0 <= self.beta1 < 1 and 0 <= self.beta2 < 1):
            raise ValueError("LinearReinforceConfig.beta1 and beta2 must be in [0, 1)")
        if not isinstance(self.task, QuadraticTask):
            raise TypeError(f"LinearReinforceConfig.task must be a QuadraticTask, got {type(self.task).__name__}")
        if np.shape(self.initial_gain) != (4,):
            raise ValueError(f"LinearReinforceConfig.initial_gain must have 4 entries, got {self.initial_gain!r}")

    @property
    def rollout_task(self) -> QuadraticTask:
        return replace(self.task, horizon=self.horizon)

    @property
    def steps_per_iteration(self) -> int:
        return self.episodes * self.horizon


# ---------------------------------------------------------------- policy
def policy_gradient(states, noise, step_costs, played, sigma) -> np.ndarray:
    r"""The REINFORCE estimate :math:`\hat g` for S seeds' batches of M episodes.

    Parameters
    ----------
    states : ndarray, shape (H, S, M, 4)
    noise : ndarray, shape (H, S, M)
        :math:`\varepsilon_t`, the standard normal draws of the forces.
    step_costs : ndarray, shape (H, S, M)
    played : ndarray of bool, shape (H, S, M)
        Steps the episode played (the others are lost to a failure: no action, no term).
    sigma : float

    Returns
    -------
    ndarray, shape (S, 4)
        The gradient of the expected cost with respect to K.
    """
    to_go = np.cumsum(step_costs[::-1], axis=0)[::-1]                # C_t, (H, S, M)
    w = played.astype(np.float64)
    baseline = (to_go * w).sum(axis=-1) / np.maximum(w.sum(axis=-1), 1.0)
    advantage = (to_go - baseline[..., None]) * w                    # (H, S, M)
    score = noise[..., None] * states / sigma                        # grad of log pi, (H, S, M, 4)
    H, S, M = advantage.shape
    # sum each seed's H * M terms along one contiguous axis: the same bits whatever S
    terms = np.ascontiguousarray((advantage[..., None] * score).transpose(1, 3, 0, 2)).reshape(S, 4, H * M)
    return terms.sum(axis=-1) / M


# ---------------------------------------------------------------- result
@dataclass
class LinearReinforceResult:
    """S seeds of linear-Gaussian REINFORCE."""

    config: LinearReinforceConfig
    seeds: list
    gains: np.ndarray
    """The mean gain K after each iteration, shape (S, iterations + 1, 4) (the initial gain first)."""
    env_steps: np.ndarray
    """Simulator steps before each entry of ``gains``, shape (iterations + 1,)."""
    episode_costs: np.ndarray
    """Mean cost of the M episodes of each iteration, shape (S, iterations)."""
    seconds: float

    @property
    def final_gains(self) -> np.ndarray:
        """K after the last iteration, shape (S, 4)."""
        return self.gains[:, -1]


# ------------------------------------------------------------------ loop
def train(config: LinearReinforceConfig | None = None, seeds=None, **overrides) -> LinearReinforceResult:
    """REINFORCE on ``seeds`` (default ``[config.seed]``) at once; each seed's run does not depend on the others."""
    cfg = replace(config or LinearReinforceConfig(), **overrides)
    seeds = [cfg.seed] if seeds is None else [int(s) for s in seeds]
    task = cfg.rollout_task
    S, M, H = len(seeds), cfg.episodes, cfg.horizon
    rngs = [np.random.default_rng((s, 4)) for s in seeds]
    K = np.tile(np.asarray(cfg.initial_gain, dtype=np.float64), (S, 1))
    m, v = np.zeros((S, 4)), np.zeros((S, 4))
    history, costs_seen = [K.copy()], []
    start = time.perf_counter()
    for i in range(cfg.iterations):
        # 1. M episodes of the Gaussian policy per seed
        draws = [(task.starts(g, M), g.standard_normal((H, M))) for g in rngs]
        s0 = np.stack([d[0] for d in draws])                         # (S, M, 4)
        eps = np.stack([d[1] for d in draws], axis=1)                # (H, S, M)
        costs, states, step_costs, played = task.rollouts(np.repeat(K[:, None], M, axis=1), s0,
                                                          force_noise=cfg.sigma * eps, record=True)
        # 2. the REINFORCE gradient with a per-step baseline
        g = policy_gradient(states, eps, step_costs, played, cfg.sigma)
        # 3. Adam's step (Kingma and Ba 2015)
        m = cfg.beta1 * m + (1 - cfg.beta1) * g
        v = cfg.beta2 * v + (1 - cfg.beta2) * g * g
        m_hat, v_hat = m / (1 - cfg.beta1 ** (i + 1)), v / (1 - cfg.beta2 ** (i + 1))
        K = K - cfg.learning_rate * m_hat / (np.sqrt(v_hat) + 1e-8)
        history.append(K.copy())
        costs_seen.append(costs.mean(axis=1))
    seconds = time.perf_counter() - start
    env_steps = np.arange(cfg.iterations + 1) * cfg.steps_per_iteration
    return LinearReinforceResult(cfg, seeds, np.stack(history, axis=1), env_steps,
                                 np.stack(costs_seen, axis=1) if costs_seen else np.zeros((S, 0)), seconds)
