"""The random policy: the baseline every learning curve is compared with.

It takes uniformly random actions from a seeded ``numpy.random.Generator``;
:func:`random_baseline` plays many seeded episodes with it (all at once, one
environment each) and returns their lengths and returns.
"""

from __future__ import annotations

import numpy as np

from .vecenv import EpisodeBatch, run_episodes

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
        if isinstance(n_actions, bool) or not isinstance(n_actions, (int, np.integer)) or n_actions < 1:
            raise ValueError(f"n_actions must be an integer >= 1, got {n_actions!r}")
        self.n_actions = int(n_actions)
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)

    def __call__(self, obs) -> np.ndarray:
        """One random action per row of ``obs`` (shape (N, obs_dim)); the observations are ignored."""
        return self.rng.integers(0, self.n_actions, size=np.shape(obs)[0])


def random_baseline(n_episodes: int = 1000, seed: int = 0, *, max_episode_steps: int = 500, reward="default",
                    forces=None, params=None, record_states: bool = False) -> EpisodeBatch:
    """Play ``n_episodes`` seeded episodes with the random policy.

    Episode i starts where ``gymnasium.make("cartpole_course/CartPole-v1").reset(seed=seed + i)``
    starts. The actions come from ``RandomPolicy(seed=(seed, 1))``, one draw per
    environment per step (finished episodes' draws are discarded), so the same
    arguments always give the same episodes.

    Parameters
    ----------
    n_episodes : int
    seed : int
    max_episode_steps : int
        Truncation limit (500 for ``CartPole-v1``).
    reward : str or Reward
        The reward summed into ``returns`` (default +1 a step: returns = lengths).
    forces, params
        As :class:`~cartpole_course.rl.CartPoleVecEnv`.
    record_states : bool

    Returns
    -------
    EpisodeBatch
        ``lengths.mean()`` and ``lengths.std()`` are the baseline's numbers.
    """
    n_actions = 2 if forces is None else len(forces)
    policy = RandomPolicy(n_actions, seed=np.random.default_rng((seed, 1)))
    return run_episodes(policy, n_episodes, seed, max_episode_steps=max_episode_steps, reward=reward,
                        params=params, forces=forces, record_states=record_states)
