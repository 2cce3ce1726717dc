r"""REINFORCE on the cart-pole, one seed: the reports' "default" agent.

One file in the CleanRL manner: the configuration, the network, the training
loop, in that order. Monte Carlo policy gradient (Williams 1992; Sutton and
Barto 2018, section 13.3): after each episode, raise the log-probability of
each action taken in proportion to the discounted return that followed it,

.. math::

    \nabla_w J \approx \sum_t G_t \nabla_w \log \pi_w(a_t \mid s_t), \qquad
    G_t = \sum_{k \ge t} \gamma^{k - t} r_{k+1},

with a categorical policy :math:`\pi_w` (a small network: 12 hidden units, as
report ``002`` describes) and Adam. Like most implementations (and PyTorch's own
``reinforce.py`` example) we drop the :math:`\gamma^t` factor of the textbook
update and, by default, normalise the returns of each episode.

Randomness comes from ``seed`` only: the initial weights from a
``torch.Generator`` seeded with it, the sampled actions from
``numpy.random.default_rng((seed, 1))``, the first episode's initial state from
``reset(seed=seed)`` (later episodes continue that environment's stream). The
evaluations during training (``eval_every``) are the course's one evaluator,
:func:`cartpole_course.rl.evaluate_policies`, on its fixed test episodes
(:data:`~cartpole_course.rl.TEST_SEED`), so they do not disturb training.
:func:`cartpole_course.rl.train_batched` trains many seeds at once and gives
each seed exactly this run. Saving and loading, the command line and the
progress bar live in :mod:`cartpole_course.rl.io`, ``python -m
cartpole_course.rl`` and :mod:`cartpole_course.rl.runtime`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import gymnasium
import numpy as np
import torch
from torch import nn

from ..system.envs import ENV_ID
from .._validate import integer, positive_int, positive_real
from ..params import CartPoleParams
from ..system.rewards import get_reward
from ..system.task import CartPoleTask
from .evaluate import TEST_SEED, evaluate_policies
from .nets import ACTIVATIONS, PolicyNetwork, check_obs_size, init_layer, linear, mlp, sample_actions  # noqa: F401
from .returns import reward_to_go
from .runtime import progress_bar, torch_threads

__all__ = [
    "PolicyNetwork",
    "ReinforceConfig",
    "ReinforceResult",
    "normalize_returns",
    "reward_to_go",
    "train",
    "update_policy",
]


# ---------------------------------------------------------------- config
@dataclass
class ReinforceConfig:
    """Everything a REINFORCE run depends on.

    The reports do not give their learning rate or discount; the defaults are
    ours (chosen for stable 1000-episode runs), the network is report ``002``'s.
    """

    seed: int = 0
    """Seeds the initial weights, the sampled actions and the environment (>= 0)."""
    episodes: int = 1000
    """Training episodes; the policy is updated after each one."""
    max_episode_steps: int = 500
    """Training episodes are truncated after this many steps (200, 500, 2500, ...)."""
    reward: str = "default"
    """A name from ``cartpole_course.rl.REWARDS``: default, balance, oscillation, oscillation_v2, biased, slide."""
    reward_kwargs: dict = field(default_factory=dict)
    """Parameters of the reward, e.g. ``{"x0": -1.0}`` for balance or ``{"c": 1.0}`` for biased."""
    gamma: float = 0.99
    """Discount factor of the reward-to-go."""
    learning_rate: float = 0.01
    """Adam's step size."""
    hidden: int = 12
    """Units of the hidden ReLU layer (report 002's network has 12)."""
    extra_sigmoid_layer: bool = False
    """Add a second hidden layer of ``hidden`` sigmoid units (report 002's slide network)."""
    activation: str = "relu"
    """Activation of the first hidden layer: "relu", or "sigmoid" (report 002 replaces ReLU by it for the slide)."""
    normalize_returns: bool = True
    """Standardise each episode's returns (mean 0, std 1) before the update."""
    truncation_bootstrap: float | None = None
    """Value of the state where ``max_episode_steps`` cuts an episode off, added to its returns (Pardo et al. 2018); None: a cut-off ends the returns like a fall."""
    patience: int | None = None
    """Early stopping: stop after this many episodes without a new best training return (None: never)."""
    eval_every: int = 0
    """Evaluate the policy every this many episodes (0: never)."""
    eval_episodes: int = 10
    """Episodes per evaluation, played in parallel."""
    eval_max_steps: int | None = None
    """Step limit of evaluation episodes (None: ``max_episode_steps``)."""
    eval_greedy: bool = False
    """Evaluate the most probable action instead of sampling the policy."""
    forces: tuple | None = None
    """Force (N) of each action (None: Gymnasium's -10, +10)."""
    params: CartPoleParams = field(default_factory=CartPoleParams)
    """Physics and thresholds."""
    torch_threads: int | None = 1
    """torch threads while training (1: results do not depend on the core count; None: leave as is)."""
    progress: bool | None = None
    """tqdm progress bar: True, False, or None for automatic (terminal or Jupyter, not a book build)."""

    def __post_init__(self):
        for name, low in (("seed", 0), ("episodes", 1), ("max_episode_steps", 1), ("hidden", 1), ("eval_every", 0),
                          ("eval_episodes", 1)):
            integer(getattr(self, name), f"ReinforceConfig.{name}", low, type_error=TypeError)
        positive_real(self.gamma, "ReinforceConfig.gamma", zero=True, most=1)
        positive_real(self.learning_rate, "ReinforceConfig.learning_rate")
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"ReinforceConfig.activation must be one of {sorted(ACTIVATIONS)}, got {self.activation!r}")
        if self.truncation_bootstrap is not None and (
                isinstance(self.truncation_bootstrap, bool) or not isinstance(self.truncation_bootstrap, (int, float))
                or not math.isfinite(self.truncation_bootstrap)):
            raise ValueError("ReinforceConfig.truncation_bootstrap must be None or a finite number, "
                             f"got {self.truncation_bootstrap!r}")
        integer(self.patience, "ReinforceConfig.patience", 1, allow=(None,))
        get_reward(self.reward, **self.reward_kwargs)  # unknown names fail here, with the list
        integer(self.eval_max_steps, "ReinforceConfig.eval_max_steps", 1, allow=(None,))
        self.task  # noqa: B018  (the task checks params and forces)

    @property
    def eval_steps(self) -> int:
        return self.max_episode_steps if self.eval_max_steps is None else self.eval_max_steps

    def make_reward(self):
        return get_reward(self.reward, **self.reward_kwargs)

    @property
    def task(self) -> CartPoleTask:
        """The training task: reward, episode length, forces and physics of this config."""
        return CartPoleTask(params=self.params, forces=self.forces, reward=self.reward,
                            reward_kwargs=self.reward_kwargs, max_episode_steps=self.max_episode_steps)

    @property
    def eval_task(self) -> CartPoleTask:
        """The task of the evaluations during training (``eval_max_steps`` long)."""
        return self.task.replace(max_episode_steps=self.eval_steps)


# ------------------------------------------------------------ the pieces
# the network (PolicyNetwork) and its layers are in nets.py, reward_to_go in returns.py: the other learners share them


def normalize_returns(returns) -> np.ndarray:
    """``(G - mean) / (std + 1e-8)`` over one episode's returns (shape (T,))."""
    g = np.asarray(returns, dtype=np.float64)
    return (g - g.mean()) / (g.std() + 1e-8)


def update_policy(policy, optimizer, observations, actions, rewards, gamma, normalize=True,
                  bootstrap=None) -> float:
    r"""One REINFORCE step on one episode: minimise :math:`-\sum_t G_t \log \pi(a_t \mid s_t)`.

    Parameters
    ----------
    policy : PolicyNetwork
    optimizer : torch.optim.Optimizer
        Over ``policy.parameters()``.
    observations : ndarray, shape (T, obs_dim), float32
    actions : ndarray, shape (T,), int64
    rewards : ndarray, shape (T,)
    gamma : float
    normalize : bool
        Standardise the returns first (the variance reduction of PyTorch's
        ``reinforce.py`` example, among many).
    bootstrap : float, optional
        For an episode cut off by its time limit (not ended by a fall): the
        value :math:`v` of the state it was cut off in. Every return gains
        :math:`\gamma^{T-t} v`, that is, :math:`G_{T-1} = r_{T-1} + \gamma v`
        (partial-episode bootstrapping, Pardo et al. 2018, "Time limits in
        reinforcement learning"). None: the returns stop at the cut-off.

    Returns
    -------
    float
        The loss before the step.
    """
    if bootstrap is not None and len(rewards):
        rewards = np.array(rewards, dtype=np.float64)
        rewards[-1] += gamma * bootstrap  # G_{T-1} = r_{T-1} + gamma v(s_T), and so on backwards
    returns = reward_to_go(rewards, gamma)
    if normalize:
        returns = normalize_returns(returns)
    logits = policy(torch.from_numpy(observations))
    log_probs = torch.log_softmax(logits, dim=-1).gather(-1, torch.from_numpy(actions)[:, None])[:, 0]
    loss = -(log_probs * torch.from_numpy(returns.astype(np.float32))).sum()
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    return loss.item()


# ---------------------------------------------------------------- result
@dataclass
class ReinforceResult:
    """A training run: the learning curve, evaluations, and the final and best policies."""

    config: ReinforceConfig
    episode_returns: np.ndarray
    """Undiscounted return of each training episode, shape (episodes_run,)."""
    episode_lengths: np.ndarray
    """Steps of each training episode, shape (episodes_run,)."""
    eval_at: np.ndarray
    """Training episodes completed at each evaluation, shape (n_evals,)."""
    eval_returns: np.ndarray
    """Returns of the evaluation episodes, shape (n_evals, eval_episodes)."""
    policy: PolicyNetwork
    """The final weights."""
    best_policy: PolicyNetwork
    """The weights after the episode with the best training return (early stopping, report 002)."""
    best_episode: int
    """Index of that episode."""
    env_steps: int
    seconds: float

    def episodes_to_reach(self, threshold: float = 475.0) -> int | None:
        """Training episodes before the mean evaluation return first reaches ``threshold`` (None: never)."""
        hit = np.flatnonzero(self.eval_returns.mean(axis=1) >= threshold)
        return int(self.eval_at[hit[0]]) if hit.size else None


# ------------------------------------------------------------------ loop
def train(config: ReinforceConfig | None = None, **overrides) -> ReinforceResult:
    """Train REINFORCE for one seed; ``train(episodes=300, seed=1)`` overrides the config's fields."""
    cfg = replace(config or ReinforceConfig(), **overrides)
    task = cfg.task
    env = gymnasium.make(ENV_ID, task=task.replace(max_episode_steps=None), max_episode_steps=cfg.max_episode_steps)
    obs_dim, n_actions = task.obs_dim, task.n_actions
    policy = PolicyNetwork(obs_dim, n_actions, cfg.hidden, cfg.extra_sigmoid_layer, cfg.activation,
                           generator=torch.Generator().manual_seed(cfg.seed))
    best_policy = PolicyNetwork(obs_dim, n_actions, cfg.hidden, cfg.extra_sigmoid_layer, cfg.activation)
    best_policy.load_state_dict(policy.state_dict())
    optimizer = torch.optim.Adam(policy.parameters(), lr=cfg.learning_rate)
    action_rng = np.random.default_rng((cfg.seed, 1))

    episode_returns, episode_lengths, eval_at, eval_returns = [], [], [], []
    best_return, best_episode, since_best, env_steps = -np.inf, 0, 0, 0
    bar = progress_bar(cfg.episodes, cfg.progress, f"REINFORCE seed {cfg.seed}")
    start = time.perf_counter()
    with torch_threads(cfg.torch_threads):
        for episode in range(cfg.episodes):
            # 1. play one episode with the current policy
            obs, _ = env.reset(seed=cfg.seed if episode == 0 else None)
            observations, actions, rewards = [], [], []
            done = False
            while not done:
                with torch.no_grad():
                    probs = policy.probabilities(torch.from_numpy(obs)[None]).numpy()
                action = int(sample_actions(probs, action_rng.random(1))[0])
                observations.append(obs)
                actions.append(action)
                obs, r, terminated, truncated, _ = env.step(action)
                rewards.append(r)
                done = terminated or truncated
            rewards = np.array(rewards)
            env_steps += rewards.size

            # 2. one policy-gradient step on that episode
            cut_off = truncated and not terminated  # a time limit, not a fall (Pardo et al. 2018)
            update_policy(policy, optimizer, np.stack(observations), np.array(actions, dtype=np.int64), rewards,
                          cfg.gamma, cfg.normalize_returns, cfg.truncation_bootstrap if cut_off else None)

            # 3. bookkeeping: curve, best weights (early stopping), evaluation
            episode_returns.append(rewards.sum())
            episode_lengths.append(rewards.size)
            since_best += 1
            if episode_returns[-1] > best_return:
                best_return, best_episode, since_best = episode_returns[-1], episode, 0
                best_policy.load_state_dict(policy.state_dict())
            if cfg.eval_every and (episode + 1) % cfg.eval_every == 0:
                tested = evaluate_policies([policy], cfg.eval_episodes, TEST_SEED, task=cfg.eval_task,
                                           greedy=cfg.eval_greedy)
                eval_at.append(episode + 1)
                eval_returns.append(tested.returns[0])
            if bar is not None:
                bar.update()
                bar.set_postfix(ret=f"{np.mean(episode_returns[-10:]):.1f}")
            if cfg.patience is not None and since_best >= cfg.patience:
                break
    if bar is not None:
        bar.close()
    return ReinforceResult(
        config=cfg,
        episode_returns=np.array(episode_returns),
        episode_lengths=np.array(episode_lengths, dtype=np.int64),
        eval_at=np.array(eval_at, dtype=np.int64),
        eval_returns=np.array(eval_returns).reshape(len(eval_at), cfg.eval_episodes),
        policy=policy,
        best_policy=best_policy,
        best_episode=best_episode,
        env_steps=env_steps,
        seconds=time.perf_counter() - start,
    )
