r"""Basic random search for a linear policy (Mania, Guy and Recht 2018), many seeds at once.

One file in the CleanRL manner: the configuration, the policy, the training
loop, in that order. The policy is a gain, :math:`a = K s`, and the learner
sees the cart-pole only through rollouts of :class:`~cartpole_course.control.quadratic_task.QuadraticTask`
(their costs; never the model). Each iteration draws N directions
:math:`\delta_i` (standard normal, shape (4,)), plays :math:`K \pm \nu\delta_i`
from one shared random start each, and moves along the directions that lowered
the cost (Mania et al. 2018, Algorithm 1):

.. math::

    K \leftarrow K - \frac{\alpha}{b\,\sigma_C} \sum_{i \in \text{top } b}
        \big[C(K + \nu\delta_i) - C(K - \nu\delta_i)\big]\,\delta_i,

where :math:`\sigma_C` is the standard deviation of the 2b costs used
("ARS V1"; ``scale_by_std=False`` drops it, the paper's "basic random search"),
and the top b directions are those with the smallest :math:`\min(C^+, C^-)`
(``top_directions=None``: all N).

Randomness: seed k's directions and starts come from
``numpy.random.default_rng((k, 3))``, one block per iteration, so
:func:`train` on seeds ``[0, 1, 2]`` gives each seed exactly its run on its own.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .._validate import integer, positive_real
from ..control.quadratic_task import QuadraticTask

__all__ = ["RandomSearchConfig", "RandomSearchResult", "train"]


# ---------------------------------------------------------------- config
@dataclass
class RandomSearchConfig:
    """Everything a random-search run depends on (one value for every seed)."""

    seed: int = 0
    """The first seed (``python -m cartpole_course.rl random_search`` trains this one)."""
    iterations: int = 300
    """Updates of K."""
    directions: int = 8
    """N, random directions per iteration (2N rollouts)."""
    top_directions: int | None = None
    """b, the directions kept (the best by min(C+, C-)); None: all N."""
    step_size: float = 1.0
    """alpha (N per state unit per iteration; the step is also divided by the costs' spread)."""
    noise: float = 0.3
    """nu, the size of the perturbation (N per state unit)."""
    scale_by_std: bool = True
    """Divide the step by the standard deviation of the costs (ARS V1); False: basic random search."""
    horizon: int = 500
    """Steps per rollout H."""
    initial_gain: tuple = (0.0, 0.0, 0.0, 0.0)
    """K at the start."""
    task: QuadraticTask = field(default_factory=QuadraticTask)
    """The quadratic-cost problem on the simulator (its horizon is replaced by ``horizon``)."""

    def __post_init__(self):
        for name in ("iterations", "directions", "horizon", "seed"):
            integer(getattr(self, name), f"RandomSearchConfig.{name}", 0 if name == "seed" else 1)
        integer(self.top_directions, "RandomSearchConfig.top_directions", 1, self.directions, allow=(None,),
                what="None or in [1, directions]")
        for name in ("step_size", "noise"):
            positive_real(getattr(self, name), f"RandomSearchConfig.{name}")
        if not isinstance(self.task, QuadraticTask):
            raise TypeError(f"RandomSearchConfig.task must be a QuadraticTask, got {type(self.task).__name__}")
        if np.shape(self.initial_gain) != (4,):
            raise ValueError(f"RandomSearchConfig.initial_gain must have 4 entries, got {self.initial_gain!r}")

    @property
    def rollout_task(self) -> QuadraticTask:
        from dataclasses import replace

        return replace(self.task, horizon=self.horizon)

    @property
    def steps_per_iteration(self) -> int:
        return 2 * self.directions * self.horizon


# ---------------------------------------------------------------- policy
# The policy is the gain itself, a = K s (QuadraticTask.rollouts plays it, a system.rollout.LinearFeedback):
# K has shape (S, 4), one row per seed, in the course's sign convention.


# ---------------------------------------------------------------- result
@dataclass
class RandomSearchResult:
    """S seeds of random search."""

    config: RandomSearchConfig
    seeds: list
    gains: np.ndarray
    """K after each iteration, shape (S, iterations + 1, 4) (the initial gain first)."""
    env_steps: np.ndarray
    """Simulator steps before each entry of ``gains``, shape (iterations + 1,)."""
    rollout_costs: np.ndarray
    """Mean cost of the 2N rollouts of each iteration, shape (S, iterations)."""
    seconds: float

    @property
    def final_gains(self) -> np.ndarray:
        """K after the last iteration, shape (S, 4)."""
        return self.gains[:, -1]


# ------------------------------------------------------------------ loop
def train(config: RandomSearchConfig | None = None, seeds=None, **overrides) -> RandomSearchResult:
    """Random search on ``seeds`` (default ``[config.seed]``) at once; each seed's run does not depend on the others."""
    from dataclasses import replace

    cfg = replace(config or RandomSearchConfig(), **overrides)
    seeds = [cfg.seed] if seeds is None else [int(s) for s in seeds]
    task = cfg.rollout_task
    S, N, b = len(seeds), cfg.directions, cfg.top_directions or cfg.directions
    rngs = [np.random.default_rng((s, 3)) for s in seeds]
    K = np.tile(np.asarray(cfg.initial_gain, dtype=np.float64), (S, 1))
    history, costs_seen = [K.copy()], []
    start = time.perf_counter()
    for _ in range(cfg.iterations):
        # 1. N directions and one start per direction, per seed
        draws = [(g.standard_normal((N, 4)), task.starts(g, N)) for g in rngs]
        delta = np.stack([d for d, _ in draws])                      # (S, N, 4)
        s0 = np.stack([s for _, s in draws])                         # (S, N, 4)
        # 2. play K + nu delta and K - nu delta from the same start
        gains = np.stack([K[:, None] + cfg.noise * delta, K[:, None] - cfg.noise * delta], axis=2)  # (S, N, 2, 4)
        c = task.rollouts(gains, np.repeat(s0[:, :, None], 2, axis=2))                            # (S, N, 2)
        # 3. keep the b best directions, scale by the spread of their costs, step
        order = np.argsort(c.min(axis=2), axis=1, kind="stable")[:, :b]
        kept = np.take_along_axis(c, order[..., None], axis=1)                                  # (S, b, 2)
        diff = kept[..., 0] - kept[..., 1]                                                      # (S, b)
        dirs = np.take_along_axis(delta, order[..., None], axis=1)                              # (S, b, 4)
        scale = kept.reshape(S, -1).std(axis=1) if cfg.scale_by_std else np.ones(S)
        scale = np.where(scale > 0, scale, 1.0)
        step = np.ascontiguousarray((diff[..., None] * dirs).transpose(0, 2, 1)).sum(axis=-1)  # (S, 4)
        K = K - cfg.step_size / (b * scale[:, None]) * step
        history.append(K.copy())
        costs_seen.append(c.reshape(S, -1).mean(axis=1))
    seconds = time.perf_counter() - start
    env_steps = np.arange(cfg.iterations + 1) * cfg.steps_per_iteration
    return RandomSearchResult(cfg, seeds, np.stack(history, axis=1), env_steps,
                              np.stack(costs_seen, axis=1) if costs_seen else np.zeros((S, 0)), seconds)
