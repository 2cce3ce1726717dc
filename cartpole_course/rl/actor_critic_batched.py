"""The blog's actor-critic for S seeds (and several configurations) at once, in one process.

The S × m rollouts of an epoch are one :class:`~cartpole_course.rl.CartPoleVecEnv`
and the S policies act as one network with stacked weights, shape (S, out, in)
(:class:`~cartpole_course.rl.StackedPolicy`): every time step is one batched
forward pass and one batched physics step for every rollout of every seed.
When an epoch's rollouts have all ended, each seed takes its update with
:func:`~cartpole_course.rl.actor_critic.epoch_update` (its own networks,
optimisers and running statistics), and its row of the stacked weights is
refreshed.

Seed k of ``train_batched(config, seeds)`` is exactly ``train(config,
seed=seeds[k])``, to the last bit (``tests/test_rl_actor_critic_batched.py``):
each seed has its own random streams, the update is the same function on the
same arrays, and the policies act through
:func:`~cartpole_course.rl.actor_critic.act_probabilities`, whose batched
matrix products give each seed the bits it gets alone.

:func:`train_configs` batches several configurations of one task the same way
(the ablation: the stabilised run without one fix at a time); run (c, k) is
``train(configs[c], seed=seeds[k])``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import torch

from .actor_critic import (EPOCH_FIELDS, ActorCriticConfig, ActorCriticResult, DepthStats, MLPPolicy, ValueNetwork,
                           act_probabilities, acting_layers, configure, epoch_update, make_optimizers)
from .batched import check_seeds
from .nets import StackedPolicy
from .nets import sample_actions
from .runtime import keep_freed_memory, progress_bar, torch_threads
from .vecenv import CartPoleVecEnv, spawn_seeds

__all__ = ["BatchedActorCriticResult", "train_actor_critic_batched", "train_batched", "train_configs"]


@dataclass
class BatchedActorCriticResult:
    """S runs of one configuration; ``seed_result(k)`` is what ``train(config, seed=seeds[k])`` returns."""

    config: ActorCriticConfig
    seeds: list
    curves: dict
    """Name (:data:`~cartpole_course.rl.actor_critic.EPOCH_FIELDS`) -> array of shape (S, epochs)."""
    policies: list
    """Final :class:`~cartpole_course.rl.MLPPolicy` of each seed."""
    values: list
    """Final :class:`~cartpole_course.rl.ValueNetwork` of each seed."""
    env_steps: np.ndarray
    """Environment steps of each seed, shape (S,)."""
    batch_steps: int
    """Batched time steps taken (each steps every rollout of every seed once)."""
    seconds: float

    @property
    def n_seeds(self) -> int:
        return len(self.seeds)

    def __getattr__(self, name):
        curves = self.__dict__.get("curves", {})
        if name in curves:
            return curves[name]
        raise AttributeError(f"{type(self).__name__} has no attribute {name!r}")

    def seed_result(self, k: int) -> ActorCriticResult:
        """Seed k's run as an :class:`~cartpole_course.rl.ActorCriticResult`."""
        return ActorCriticResult(config=replace(self.config, seed=self.seeds[k]),
                                 **{name: self.curves[name][k].copy() for name in EPOCH_FIELDS},
                                 policy=self.policies[k], value=self.values[k], env_steps=int(self.env_steps[k]),
                                 seconds=self.seconds)


def train_batched(config: ActorCriticConfig | None = None, seeds=(0,), **overrides) -> BatchedActorCriticResult:
    """Train one actor-critic run per seed, all seeds in one batch; ``config.seed`` is not used.

    Parameters
    ----------
    config : ActorCriticConfig, optional
    seeds : sequence of int
        Distinct non-negative seeds, at least one.
    **overrides
        Fields of ``config`` to change, e.g. ``epochs=50`` or ``huber=False``.

    Returns
    -------
    BatchedActorCriticResult
    """
    return train_configs([configure(config, overrides)], seeds)[0]


_SHARED = ("epochs", "rollouts", "depth", "policy_hidden")


def train_configs(configs, seeds=(0,)) -> list:
    """Train several configurations on the same seeds, every run in one batch.

    The configurations must share the task (F, start, observation, physics)
    and the sizes (epochs, rollouts, depth, policy layers); they may differ in
    everything else (the fixes but ``cos_sin``, the learning rates, ...). Run
    (c, k) is exactly ``train(configs[c], seed=seeds[k])``.

    Returns
    -------
    list of BatchedActorCriticResult
        One per configuration, in order.
    """
    seeds = check_seeds(seeds)
    configs = [configure(c, {}) for c in configs]
    if not configs:
        raise ValueError("train_configs needs at least one configuration, got 0")
    first = configs[0]
    for c in configs[1:]:
        if c.task != first.task or any(getattr(c, f) != getattr(first, f) for f in _SHARED):
            raise ValueError(f"configurations trained together must share the task and {', '.join(_SHARED)}")
    members = [(c, s) for c in configs for s in seeds]
    keep_freed_memory()
    task = first.task
    S, m, D, d = len(members), first.rollouts, first.depth, task.obs_dim
    policies, values = [], []
    for cfg, s in members:
        gen = torch.Generator().manual_seed(s)
        policies.append(MLPPolicy(d, task.n_actions, cfg.policy_hidden, generator=gen))
        values.append(ValueNetwork(d, cfg.value_hidden, generator=gen))
    optimizers = [make_optimizers(cfg, p, v) for (cfg, _), p, v in zip(members, policies, values)]
    stats = [DepthStats(D) for _ in members]
    stack = StackedPolicy(policies)  # what acts; row k is refreshed after run k's update
    acting = acting_layers(stack.weights, stack.biases, stacked=True)
    env = CartPoleVecEnv(S * m, task=task, autoreset_mode="disabled")
    actions_rngs = [np.random.default_rng((s, 1)) for _, s in members]
    obs_buf = np.zeros((D + 1, S, m, d), dtype=np.float32)
    act_buf = np.zeros((D, S, m), dtype=np.int64)
    rew_buf = np.zeros((D, S, m))
    alive_buf = np.zeros((D, S, m), dtype=bool)
    term_buf = np.zeros((D, S, m), dtype=bool)
    actions = np.zeros((S, m), dtype=np.int64)
    curves = {k: np.zeros((S, first.epochs)) for k in EPOCH_FIELDS}
    env_steps = np.zeros(S, dtype=np.int64)
    batch_steps = 0
    bar = progress_bar(first.epochs, first.progress, f"actor-critic x {S} runs")
    start = time.perf_counter()
    with torch_threads(first.torch_threads):
        for epoch in range(first.epochs):
            # 1. S x m rollouts at once; a run draws actions while any of its rollouts runs
            if epoch == 0:
                obs, _ = env.reset(seed=[x for _, s in members for x in spawn_seeds((s, 2), m)])
            else:
                obs, _ = env.reset()
            obs = obs.reshape(S, m, d)
            uniforms = np.stack([g.random((D, m)) for g in actions_rngs], axis=1)  # (D, S, m)
            alive = np.ones((S, m), dtype=bool)
            ends = np.full(S, D)  # T of each run: steps until its last rollout ended
            T = D
            for t in range(D):
                running = np.flatnonzero(alive.any(axis=1))
                probs = act_probabilities(torch.tensor(obs), acting).numpy()
                actions[running] = sample_actions(probs[running], uniforms[t, running])
                obs_buf[t], act_buf[t], alive_buf[t] = obs, actions, alive
                flat_obs, reward, terminated, truncated, _ = env.step(actions.reshape(-1))
                obs = flat_obs.reshape(S, m, d)
                rew_buf[t] = reward.reshape(S, m)
                term_buf[t] = terminated.reshape(S, m) & alive
                alive = alive & ~(terminated | truncated).reshape(S, m)
                batch_steps += 1
                done_now = running[~alive[running].any(axis=1)]
                ends[done_now] = t + 1
                if not alive.any():
                    T = t + 1
                    break
            obs_buf[T] = obs

            # 2. each run's update, on its own arrays
            for k, (cfg, _) in enumerate(members):
                n = int(ends[k])
                depths = alive_buf[:n, k].sum(axis=0)
                env_steps[k] += int(depths.sum())
                numbers = epoch_update(cfg, policies[k], values[k], optimizers[k], stats[k], obs_buf[:n + 1, k],
                                       act_buf[:n, k], rew_buf[:n, k], alive_buf[:n, k], term_buf[:n, k])
                numbers.update(mean_depth=depths.mean(), std_depth=depths.std(),
                               mean_return=rew_buf[:n, k].sum(0).mean())
                for name in EPOCH_FIELDS:
                    curves[name][k, epoch] = numbers[name]
                stack.set_policy(k, policies[k])
            if bar is not None:
                bar.update()
                bar.set_postfix(depth=f"{curves['mean_depth'][:, epoch].mean():.0f}")
    if bar is not None:
        bar.close()
    seconds = time.perf_counter() - start
    out, n = [], len(seeds)
    for c, cfg in enumerate(configs):
        rows = slice(c * n, (c + 1) * n)
        out.append(BatchedActorCriticResult(config=cfg, seeds=seeds, curves={k: v[rows] for k, v in curves.items()},
                                            policies=policies[rows], values=values[rows], env_steps=env_steps[rows],
                                            batch_steps=batch_steps, seconds=seconds))
    return out

train_actor_critic_batched = train_batched
"""The name of :func:`train_batched` in :mod:`cartpole_course.rl`."""
