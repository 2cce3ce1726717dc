"""REINFORCE for S independent seeds at once, in one process.

The S environments are one :class:`~cartpole_course.rl.CartPoleVecEnv` and the S
policies act as one network whose weights carry a leading seed axis, shape
(S, out, in) (:class:`StackedPolicy`): every step is one batched forward pass
and one batched physics step for all seeds. Nobody waits: when seed k's episode
ends, seed k alone takes its REINFORCE step (with its own Adam, so Adam is
exactly per seed), its row of the stacked weights is refreshed, and its
environment starts the next episode while the others carry on.

Seed k of ``train_batched(config, seeds)`` is exactly ``train(config,
seed=seeds[k])``, same curve and same weights to the last bit
(``tests/test_rl_batched.py``), because

* each seed has its own random streams (:mod:`cartpole_course.rl.reinforce`
  lists them) and its own environment stream;
* the update is :func:`~cartpole_course.rl.reinforce.update_policy` on that
  seed's episode, as in the single-seed loop;
* the network is written elementwise (:func:`stacked_linear`), so the batched
  forward pass rounds as the single one does, whatever S.

Evaluations (``config.eval_every``) do not influence training: the weights are
snapshotted and all snapshots are evaluated together, in one batch, at the end
(or when many are waiting).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import torch
from torch import nn

from .._validate import integer
from .evaluate import TEST_SEED, evaluate_policies
from .nets import PolicyNetwork, StackedPolicy, check_obs_size, mlp, sample_actions, stacked_linear  # noqa: F401
from .reinforce import ReinforceConfig, ReinforceResult, update_policy
from .runtime import progress_bar, torch_threads
from .vecenv import CartPoleVecEnv, UniformStreams

__all__ = ["BatchedResult", "StackedPolicy", "check_seeds", "stacked_linear", "train_batched"]

_EVAL_FLUSH = 4096  # evaluate queued snapshots once this many evaluation episodes wait


def _prebroadcast_linear(x, weight, bias):
    # stacked_linear with weight.unsqueeze(-3) and bias.unsqueeze(-2) taken beforehand
    return (x.unsqueeze(-2) * weight).sum(-1) + bias


def check_seeds(seeds) -> list:
    """A non-empty list of distinct non-negative integer seeds, or a clear error."""
    try:
        seeds = list(seeds)
    except TypeError:
        raise TypeError(f"seeds must be a sequence of integers, got {type(seeds).__name__}") from None
    if not seeds:
        raise ValueError("seeds must contain at least one seed, got 0 seeds")
    for s in seeds:
        integer(s, "seeds", 0, what="non-negative integers")
    if len({int(s) for s in seeds}) != len(seeds):
        raise ValueError("seeds must be distinct (a repeated seed repeats the same run)")
    return [int(s) for s in seeds]


@dataclass
class BatchedResult:
    """S training runs; ``seed_result(k)`` is what ``train(config, seed=seeds[k])`` returns."""

    config: ReinforceConfig
    seeds: list
    episode_returns: np.ndarray
    """Shape (S, episodes); NaN after a seed stopped early."""
    episode_lengths: np.ndarray
    """Shape (S, episodes); 0 after a seed stopped early."""
    episodes_run: np.ndarray
    """Training episodes each seed ran, shape (S,)."""
    eval_at: np.ndarray
    """Training episodes completed at each evaluation, shape (n_evals,)."""
    eval_returns: np.ndarray
    """Shape (S, n_evals, eval_episodes); NaN for evaluations after a seed stopped."""
    policies: list
    """Final :class:`~cartpole_course.rl.PolicyNetwork` of each seed."""
    best_policies: list
    """Weights after each seed's best training episode (early stopping)."""
    best_episode: np.ndarray
    env_steps: int
    """Training steps of all seeds together."""
    batch_steps: int
    """Batched steps taken (each steps every running seed's environment once)."""
    seconds: float

    @property
    def n_seeds(self) -> int:
        return len(self.seeds)

    @classmethod
    def concat(cls, parts, seconds: float | None = None) -> "BatchedResult":
        """One result from runs of one configuration on disjoint seeds, in the order given.

        ``seconds`` defaults to the longest part's (parts that ran side by side).
        """
        parts = list(parts)
        if not parts:
            raise ValueError("concat needs at least one result, got 0")
        first = parts[0]
        for p in parts[1:]:
            if replace(p.config, progress=None) != replace(first.config, progress=None):
                raise ValueError("concat: the parts must share one configuration")
        cat = np.concatenate
        return cls(
            config=first.config,
            seeds=[s for p in parts for s in p.seeds],
            episode_returns=cat([p.episode_returns for p in parts]),
            episode_lengths=cat([p.episode_lengths for p in parts]),
            episodes_run=cat([p.episodes_run for p in parts]),
            eval_at=first.eval_at,
            eval_returns=cat([p.eval_returns for p in parts]),
            policies=[q for p in parts for q in p.policies],
            best_policies=[q for p in parts for q in p.best_policies],
            best_episode=cat([p.best_episode for p in parts]),
            env_steps=sum(p.env_steps for p in parts),
            batch_steps=sum(p.batch_steps for p in parts),
            seconds=max(p.seconds for p in parts) if seconds is None else seconds,
        )

    def seed_result(self, k: int) -> ReinforceResult:
        """Seed k's run as a :class:`~cartpole_course.rl.ReinforceResult`."""
        n = int(self.episodes_run[k])
        keep = self.eval_at <= n
        return ReinforceResult(
            config=replace(self.config, seed=self.seeds[k]),
            episode_returns=self.episode_returns[k, :n].copy(),
            episode_lengths=self.episode_lengths[k, :n].copy(),
            eval_at=self.eval_at[keep].copy(),
            eval_returns=self.eval_returns[k, keep].copy(),
            policy=self.policies[k],
            best_policy=self.best_policies[k],
            best_episode=int(self.best_episode[k]),
            env_steps=int(self.episode_lengths[k].sum()),
            seconds=self.seconds,
        )

    def episodes_to_reach(self, threshold: float = 475.0) -> list:
        """Per seed: training episodes before the mean evaluation return first reaches ``threshold`` (or None)."""
        return [self.seed_result(k).episodes_to_reach(threshold) for k in range(self.n_seeds)]


class _EvalQueue:
    """Snapshots of policies waiting to be evaluated, all in one call of the one evaluator."""

    def __init__(self, cfg, spec):
        self.cfg, self.spec = cfg, spec
        self.pending, self.results = [], {}

    def add(self, k, round_, policy):
        snapshot = PolicyNetwork(**self.spec)
        snapshot.load_state_dict(policy.state_dict())  # copies the weights
        self.pending.append((k, round_, snapshot))
        if len(self.pending) * self.cfg.eval_episodes >= _EVAL_FLUSH:
            self.flush()

    def flush(self):
        if not self.pending:
            return
        cfg = self.cfg
        # a policy's scores do not depend on the others evaluated with it, so one batch is exact
        tested = evaluate_policies([p for _, _, p in self.pending], cfg.eval_episodes, TEST_SEED,
                                   task=cfg.eval_task, greedy=cfg.eval_greedy)
        for (k, r, _), row in zip(self.pending, tested.returns):
            self.results[(k, r)] = row
        self.pending = []


def train_batched(config: ReinforceConfig | None = None, seeds=(0,), **overrides) -> BatchedResult:
    """Train one REINFORCE run per seed, all seeds in one batch; ``config.seed`` is not used.

    Parameters
    ----------
    config : ReinforceConfig, optional
    seeds : sequence of int
        Distinct non-negative seeds, at least one.
    **overrides
        Fields of ``config`` to change, e.g. ``episodes=300``.

    Returns
    -------
    BatchedResult
    """
    seeds = check_seeds(seeds)
    cfg = replace(config or ReinforceConfig(), **overrides)
    S, T, E = len(seeds), cfg.max_episode_steps, cfg.episodes
    env = CartPoleVecEnv(S, task=cfg.task, autoreset_mode="disabled")
    spec = dict(obs_dim=env.obs_dim, n_actions=env.single_action_space.n, hidden=cfg.hidden,
                extra_sigmoid_layer=cfg.extra_sigmoid_layer, activation=cfg.activation)
    policies = [PolicyNetwork(**spec, generator=torch.Generator().manual_seed(s)) for s in seeds]
    best_policies = [PolicyNetwork(**spec) for _ in seeds]
    for b, p in zip(best_policies, policies):
        b.load_state_dict(p.state_dict())
    optimizers = [torch.optim.Adam(p.parameters(), lr=cfg.learning_rate) for p in policies]
    stack = StackedPolicy(policies)  # what acts; row k is refreshed after seed k's update
    views = [(w.detach().unsqueeze(-3), b.detach().unsqueeze(-2)) for w, b in zip(stack.weights, stack.biases)]
    action_streams = UniformStreams([np.random.default_rng((s, 1)) for s in seeds])
    evals = _EvalQueue(cfg, spec)

    obs_buf = np.zeros((S, T, env.obs_dim), dtype=np.float32)
    act_buf = np.zeros((S, T), dtype=np.int64)
    rew_buf = np.zeros((S, T))
    episode_returns = np.full((S, E), np.nan)
    episode_lengths = np.zeros((S, E), dtype=np.int64)
    best_return = np.full(S, -np.inf)
    best_episode = np.zeros(S, dtype=np.int64)
    since_best = np.zeros(S, dtype=np.int64)
    episode = np.zeros(S, dtype=np.int64)  # episodes finished, per seed
    t = np.zeros(S, dtype=np.int64)  # steps into the current episode, per seed
    running = np.ones(S, dtype=bool)
    actions = np.zeros(S, dtype=np.int64)
    batch_steps = 0
    bar = progress_bar(S * E, cfg.progress, f"REINFORCE x {S} seeds")
    start = time.perf_counter()
    obs, _ = env.reset(seed=seeds)
    with torch_threads(cfg.torch_threads):
        while running.any():
            # 1. one batched step: every running seed acts with its own policy and stream
            with torch.no_grad():
                logits = mlp(torch.from_numpy(obs)[:, None, :], views, _prebroadcast_linear, stack.activations)
                probs = torch.softmax(logits, dim=-1)[:, 0].numpy()
            idx = running.nonzero()[0]
            ti = t[idx]
            actions[idx] = sample_actions(probs[idx], action_streams.draw(idx)[:, 0])
            obs_buf[idx, ti] = obs[idx]
            act_buf[idx, ti] = actions[idx]
            obs, reward, terminated, truncated, _ = env.step(actions)
            rew_buf[idx, ti] = reward[idx]
            t[idx] = ti + 1
            batch_steps += 1
            ended = idx[(terminated | truncated)[idx]]
            if ended.size == 0:
                continue

            # 2. seeds whose episode ended: update, bookkeeping, next episode
            restart = np.zeros(S, dtype=bool)
            for k in ended:
                n, e = int(t[k]), int(episode[k])
                cut_off = truncated[k] and not terminated[k]  # a time limit, not a fall
                update_policy(policies[k], optimizers[k], obs_buf[k, :n], act_buf[k, :n], rew_buf[k, :n],
                              cfg.gamma, cfg.normalize_returns, cfg.truncation_bootstrap if cut_off else None)
                stack.set_policy(k, policies[k])
                episode_returns[k, e] = rew_buf[k, :n].sum()
                episode_lengths[k, e] = n
                since_best[k] += 1
                if episode_returns[k, e] > best_return[k]:
                    best_return[k], best_episode[k], since_best[k] = episode_returns[k, e], e, 0
                    best_policies[k].load_state_dict(policies[k].state_dict())
                if cfg.eval_every and (e + 1) % cfg.eval_every == 0:
                    evals.add(k, (e + 1) // cfg.eval_every - 1, policies[k])
                episode[k] = e + 1
                t[k] = 0
                if episode[k] == E or (cfg.patience is not None and since_best[k] >= cfg.patience):
                    running[k] = False
                else:
                    restart[k] = True
            if bar is not None:
                bar.update(ended.size)
                bar.set_postfix(ret=f"{np.nanmean(episode_returns[ended, episode[ended] - 1]):.1f}")
            if restart.any():
                obs, _ = env.reset(options={"reset_mask": restart})
        evals.flush()
    if bar is not None:
        bar.close()

    n_evals = E // cfg.eval_every if cfg.eval_every else 0
    eval_returns = np.full((S, n_evals, cfg.eval_episodes), np.nan)
    for (k, r), row in evals.results.items():
        eval_returns[k, r] = row
    return BatchedResult(
        config=cfg,
        seeds=seeds,
        episode_returns=episode_returns,
        episode_lengths=episode_lengths,
        episodes_run=episode.copy(),
        eval_at=cfg.eval_every * np.arange(1, n_evals + 1, dtype=np.int64),
        eval_returns=eval_returns,
        policies=policies,
        best_policies=best_policies,
        best_episode=best_episode,
        env_steps=int(episode_lengths.sum()),
        batch_steps=batch_steps,
        seconds=time.perf_counter() - start,
    )
