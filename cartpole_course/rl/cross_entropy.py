"""The cross-entropy method over linear threshold policies: the reward-design chapter's quick learner.

A policy pushes right when ``w . s + b > 0``. :func:`linear_policy_search` draws a Gaussian population
of ``theta = [w, b]``, plays each on the vector environment (:func:`linear_rollouts`, the same seeded
starts for every policy), and refits the Gaussian to the best (Kochenderfer, Wheeler and Wray,
*Algorithms for Decision Making*, 2022, chapter 10). Exercise 9.4's checker trains it on the student's
reward to see what that reward teaches.
"""

from __future__ import annotations

import numpy as np

from .vecenv import CartPoleVecEnv

__all__ = ["linear_policy_search", "linear_rollouts"]


def linear_rollouts(theta, reward, episodes, steps, seed):
    """Play the linear policies ``push right if w . s + b > 0`` (one row of ``theta`` each).

    Parameters
    ----------
    theta : ndarray, shape (P, 5)
        ``[w_x, w_xdot, w_theta, w_thetadot, b]`` per policy.
    reward : Reward
    episodes, steps : int
        Episodes per policy (the same initial states for every policy) and their step limit.
    seed : int
        Episode e starts from ``reset(seed=seed + e)``.

    Returns
    -------
    returns : ndarray, shape (P,)
        Mean return over the episodes.
    lengths : ndarray, shape (P, episodes)
    x : ndarray, shape (P * episodes, steps)
        Cart positions after each step, NaN after the end.
    """
    P = theta.shape[0]
    env = CartPoleVecEnv(P * episodes, reward=reward, max_episode_steps=steps, autoreset_mode="disabled")
    env.reset(seed=[seed + e for _ in range(P) for e in range(episodes)])
    w = np.repeat(theta, episodes, axis=0)
    returns, lengths = np.zeros(P * episodes), np.zeros(P * episodes)
    x = np.full((P * episodes, steps), np.nan)
    active = np.ones(P * episodes, dtype=bool)
    t = 0
    while active.any():
        actions = ((env.state * w[:, :4]).sum(axis=1) + w[:, 4] > 0).astype(np.int64)
        _, r, terminated, truncated, _ = env.step(actions)
        returns += r
        lengths += active
        x[active, t] = env.state[active, 0]
        active = ~(terminated | truncated)
        t += 1
    return returns.reshape(P, episodes).mean(axis=1), lengths.reshape(P, episodes), x


def linear_policy_search(reward, seed, *, iterations=20, population=64, elite=10, episodes=4, steps=300):
    """The cross-entropy method over linear policies: the mean ``theta`` (5,) after ``iterations``.

    Each iteration draws ``population`` policies from a Gaussian, plays each for
    ``episodes`` episodes, and refits the Gaussian to the ``elite`` best (mean
    return); see Kochenderfer, Wheeler and Wray, *Algorithms for Decision
    Making* (2022), chapter 10 (policy search).
    """
    rng = np.random.default_rng((seed, 84))
    mean, std = np.zeros(5), np.ones(5)
    for it in range(iterations):
        theta = mean + std * rng.standard_normal((population, 5))
        score, _, _ = linear_rollouts(theta, reward, episodes, steps, seed=10_000 * seed + 100 * it)
        best = theta[np.argsort(score, kind="stable")[-elite:]]
        mean, std = best.mean(axis=0), best.std(axis=0) + 0.05
    return mean
