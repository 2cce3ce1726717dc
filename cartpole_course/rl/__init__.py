"""Reinforcement learning on the cart-pole: environments, rewards, agents.

The front door of the RL part of the course; chapters import from here::

    from cartpole_course.rl import CartPoleVecEnv, get_reward, ReinforceConfig, train, train_batched

* environments: :class:`CartPoleVecEnv` (N cart-poles in lockstep on the course's
  physics, Gymnasium 1.x conventions), :func:`run_episodes`;
* rewards of reports ``001`` and ``002``: :func:`get_reward`, :data:`REWARDS`,
  the functions themselves, :class:`SlideReward`, :class:`RewardWrapper`;
* agents: :class:`RandomPolicy` and :func:`random_baseline`; REINFORCE for one
  seed (:func:`train`, :class:`ReinforceConfig`, :class:`PolicyNetwork`), for S
  seeds in one process (:func:`train_batched`) and over processes or a cluster
  (:func:`train_parallel`);
* statistics over seeds: :func:`mean_std_band`, :func:`bootstrap_diff_ci`,
  :func:`separation_rate` and friends.

The environment and reward names need only numpy; the agents import torch when
first used.
"""

from .random_policy import RandomPolicy, random_baseline
from .rewards import (
    REWARDS,
    Reward,
    RewardWrapper,
    SlideReward,
    balance_reward,
    biased_reward,
    default_reward,
    get_reward,
    oscillation_reward,
    oscillation_v2_reward,
    slide_reward,
)
from .stats import (
    DiffCI,
    bootstrap_diff_ci,
    episode_stats,
    mean_std,
    mean_std_band,
    moving_average,
    separation_rate,
)
from .vecenv import CartPoleVecEnv, EpisodeBatch, UniformStreams, run_episodes, spawn_seeds

_LAZY = {
    "PolicyNetwork": "reinforce",
    "ReinforceConfig": "reinforce",
    "ReinforceResult": "reinforce",
    "evaluate": "reinforce",
    "load_policy": "reinforce",
    "make_env": "reinforce",
    "reward_to_go": "reinforce",
    "train": "reinforce",
    "update_policy": "reinforce",
    "BatchedResult": "batched",
    "StackedPolicy": "batched",
    "train_batched": "batched",
    "train_parallel": "parallel",
}

__all__ = [
    "REWARDS",
    "CartPoleVecEnv",
    "EpisodeBatch",
    "RandomPolicy",
    "Reward",
    "RewardWrapper",
    "SlideReward",
    "UniformStreams",
    "balance_reward",
    "biased_reward",
    "default_reward",
    "get_reward",
    "oscillation_reward",
    "oscillation_v2_reward",
    "random_baseline",
    "run_episodes",
    "slide_reward",
    "spawn_seeds",
    "DiffCI",
    "bootstrap_diff_ci",
    "episode_stats",
    "mean_std",
    "mean_std_band",
    "moving_average",
    "separation_rate",
    *_LAZY,
]


def __getattr__(name):
    # torch is imported only when an agent is first used
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
