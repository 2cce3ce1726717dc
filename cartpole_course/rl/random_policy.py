"""The random policy: the baseline every learning curve is compared with.

As a policy of the course's protocol it gives every action the same
probability (:meth:`RandomPolicy.probabilities`), so the one evaluator,
:func:`~cartpole_course.rl.evaluate_policies`, samples its actions from the
same common random numbers as any other policy's; :func:`random_baseline` is
that evaluation. Called directly, it draws from its own seeded generator.
"""

from __future__ import annotations

import numpy as np

from .._validate import integer
from .evaluate import TEST_SEED, evaluate_policies
from .vecenv import EpisodeBatch

__all__ = ["RandomPolicy", "random_baseline"]


class RandomPolicy:
    """Uniformly random discrete actions.

    Parameters
    ----------
    n_actions : int
        Actions are drawn from ``{0, ..., n_actions - 1}``.
    seed : int or numpy.random.Generator
        Seed of the action stream (or the generator itself).

    Examples
    --------
    >>> RandomPolicy(2, seed=0)(np.zeros((3, 4), dtype=np.float32))
    array([1, 1, 1])
    """

    def __init__(self, n_actions: int = 2, seed=0):
        self.n_actions = integer(n_actions, "n_actions", 1)
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)

    def probabilities(self, obs) -> np.ndarray:
        """Uniform probabilities, shape (N, n_actions), for observations of shape (N, obs_dim)."""
        return np.full((np.shape(obs)[0], self.n_actions), 1.0 / self.n_actions)

    def __call__(self, obs) -> np.ndarray:
        """One random action per row of ``obs`` (shape (N, obs_dim)); the observations are ignored."""
        return self.rng.integers(0, self.n_actions, size=np.shape(obs)[0])


def random_baseline(n_episodes: int = 1000, seed: int = TEST_SEED, *, record_states: bool = False,
                    **task_kwargs) -> EpisodeBatch:
    """Play ``n_episodes`` seeded episodes with the random policy, through the one evaluator.

    Episode e starts where ``gymnasium.make("cartpole_course/CartPole-v1").reset(seed=seed + e)``
    starts and draws its actions from ``numpy.random.default_rng((seed, e))``
    (:func:`~cartpole_course.rl.evaluate_policies`), so the same arguments
    always give the same episodes, and the first k episodes of a longer run are
    those of a shorter one.

    Parameters
    ----------
    n_episodes : int
    seed : int
        Default :data:`~cartpole_course.rl.TEST_SEED`, the episodes every policy is tested on.
    record_states : bool
    **task_kwargs
        The task (:class:`~cartpole_course.task.CartPoleTask` fields, e.g.
        ``max_episode_steps=200``, ``forces=(-10, 0, 10)``, ``reward="balance"``).

    Returns
    -------
    EpisodeBatch
        ``lengths.mean()`` and ``lengths.std()`` are the baseline's numbers.
    """
    from ..system.task import make_task

    task = make_task(**task_kwargs)
    return evaluate_policies([RandomPolicy(task.n_actions)], n_episodes, seed, task=task,
                             record_states=record_states).batch(0)
