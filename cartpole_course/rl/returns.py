"""Returns: the discounted reward-to-go that the policy-gradient learners weight their updates with."""

from __future__ import annotations

import numpy as np

__all__ = ["reward_to_go"]


def reward_to_go(rewards, gamma: float) -> np.ndarray:
    r"""Discounted reward-to-go :math:`G_t = r_{t+1} + \gamma G_{t+1}`, with :math:`G_T = 0`.

    Parameters
    ----------
    rewards : array_like, shape (..., T)
        Rewards of the steps of an episode (zeros after the end are harmless).
    gamma : float

    Returns
    -------
    ndarray, shape (..., T), float64
    """
    r = np.asarray(rewards, dtype=np.float64)
    if r.shape[-1] == 0:
        return r.copy()
    # The recursion run backwards in time, one step for the whole batch at a time: a product and a
    # sum, each rounded once (the bits of scipy.signal.lfilter([1], [1, -gamma]) on the reversed
    # rewards, which tests/test_rl_reinforce.py checks; scipy.signal takes 3 s to import).
    out = np.empty_like(r)
    acc = np.zeros(r.shape[:-1])
    g = float(gamma)
    for t in range(r.shape[-1] - 1, -1, -1):
        acc = r[..., t] + g * acc
        out[..., t] = acc
    return out
