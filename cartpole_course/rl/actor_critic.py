r"""Actor-critic on the blog's cart-pole: the batch form of *Algorithms for Decision Making*, ch. 13.

One file in the CleanRL manner: the configuration, the two networks, the
training loop, in that order. The blog post "Cart Pole Actor Critic" (seed
``000``) trains, in every epoch,

* m rollouts of the current policy to a depth of at most d, all m played at
  once in the course's vector environment (one batched forward pass of the
  policy and one batched physics step per time step);
* then one update of each network from the m rollouts together. With the
  reward-to-go :math:`r^{(k)}_\text{togo} = \sum_{j \ge k} \gamma^{j-k} r^{(j)}`
  and the advantage :math:`A^{(k)} = r^{(k)}_\text{togo} - U_\phi(s^{(k)})`
  (what the blog's code computes; ``advantage="td"`` uses
  :math:`r^{(k)} + \gamma U_\phi(s^{(k+1)}) - U_\phi(s^{(k)})`, the form its
  text writes),

  .. math::

      \nabla_\theta \ell_\pi = -\frac1m \sum_{i=1}^m \sum_{k=1}^{d_i}
          A^{(k)} \gamma^{k-1} \nabla_\theta \log \pi_\theta(a^{(k)} \mid s^{(k)}),
      \qquad
      \nabla_\phi \ell_U = \frac1m \sum_{i=1}^m \sum_{k=1}^{d_i}
          \nabla_\phi\, L\big(U_\phi(s^{(k)}) - r^{(k)}_\text{togo}\big),

  with :math:`L(e) = e^2/2` (Kochenderfer, Wheeler and Wray 2022, Algorithm 13.2).

The blog's five changes to its vanilla learner, and its optimiser, are the six
switches of :class:`ActorCriticConfig` (:data:`FIXES`): ``cos_sin`` (observe cos θ and sin θ instead of θ), ``huber``
(the Huber loss for L), ``standardize`` (the reward-to-go standardised per
depth with running statistics, then clamped), ``clip_gradients`` (element-wise
clamping), ``regularize`` (L2: ``grad += w_reg * weights``) and ``adam`` (Adam
instead of plain gradient descent: the blog names Adam once, among its design
decisions, not as a fix; that its vanilla run used plain gradient descent is
our assumption). :meth:`ActorCriticConfig.vanilla` turns all
off, :meth:`ActorCriticConfig.stabilised` (the default) all on, and
:meth:`ActorCriticConfig.without` one at a time.

Randomness comes from ``seed`` only: the initial weights from a
``torch.Generator`` seeded with it (policy first, then value), the sampled
actions from ``numpy.random.default_rng((seed, 1))`` (a block of d × m
uniform numbers per epoch),
the start of rollout j from the vector environment's stream j, seeded once with
``spawn_seeds((seed, 2), m)[j]``. The rollouts' forward pass is
:func:`act_probabilities` on weights stacked with a seed axis of size 1, so
that :func:`cartpole_course.rl.actor_critic_batched.train_batched` (size S)
gives seed k exactly this run; the update is :func:`epoch_update`, the same
function in both trainers.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields, replace

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from .._validate import integer, positive_int, positive_real
from ..params import CartPoleParams
from ..system.task import CartPoleTask
from .nets import check_obs_size, init_layer, linear, mlp, register_network, sample_actions
from .returns import reward_to_go
from .runtime import keep_freed_memory, progress_bar, torch_threads
from .vecenv import CartPoleVecEnv, spawn_seeds

__all__ = [
    "ADVANTAGES",
    "FIXES",
    "ActorCriticConfig",
    "ActorCriticResult",
    "DepthStats",
    "MLPPolicy",
    "ValueNetwork",
    "act_probabilities",
    "acting_layers",
    "actor_loss",
    "blog_task",
    "critic_loss",
    "critic_targets",
    "epoch_update",
    "shape_gradients",
    "td_advantages",
    "train",
    "train_actor_critic",
]

#: The blog's fixes, one boolean field of :class:`ActorCriticConfig` each, in the blog's order.
FIXES = ("cos_sin", "huber", "standardize", "clip_gradients", "regularize", "adam")
#: How the advantage is estimated: the blog's code (reward-to-go) or its text (one-step TD).
ADVANTAGES = ("reward_to_go", "td")


def blog_task(force: float = 10.0, depth: int | None = 1000, cos_sin: bool = True, reset_bounds=(-0.05, 0.05),
              params: CartPoleParams | None = None, x_limit: float = 4.8) -> CartPoleTask:
    """The blog's problem as a :class:`~cartpole_course.task.CartPoleTask`.

    Three actions (-F, 0, +F), the ``"blog_ac"`` reward, no bound on θ, the
    episode ends when \\|x\\| > ``x_limit`` or after ``depth`` steps of 0.02 s
    (50 Hz), on the blog's robot (:meth:`CartPoleParams.blog`, ℓ = 1 m).
    """
    params = CartPoleParams.blog() if params is None else params
    return CartPoleTask(params=params, forces=(-float(force), 0.0, float(force)), reward="blog_ac",
                        reward_kwargs={"x_max": float(x_limit)}, x_limit=x_limit, theta_limit=math.inf,
                        max_episode_steps=depth, reset_bounds=reset_bounds,
                        observation="cos_sin" if cos_sin else "state")


# ---------------------------------------------------------------- config
@dataclass
class ActorCriticConfig:
    """Everything an actor-critic run on the blog's cart-pole depends on (defaults: the stabilised run).

    The blog gives the sizes, the networks and the fixes; the numbers it does
    not give (F, the start, the learning rates, the Huber δ, the clamps, w_reg,
    the initialisation) are our choices, each explained in the chapter.
    """

    seed: int = 0
    """Seeds the initial weights, the sampled actions and the rollouts' starts (>= 0)."""
    epochs: int = 500
    """Epochs: each plays ``rollouts`` rollouts, then updates each network once."""
    rollouts: int = 128
    """m, the rollouts per epoch, played at once in one vector environment."""
    depth: int = 1000
    """Maximum depth d of a rollout (steps of 0.02 s); a rollout also ends when |x| > x_limit."""
    gamma: float = 0.995
    """Discount factor, in (0, 1]."""
    cos_sin: bool = True
    """Fix 1: observe [x, x_dot, cos θ, sin θ, θ_dot] instead of [x, x_dot, θ, θ_dot]."""
    huber: bool = True
    """Fix 2: the critic's loss is the Huber loss (δ = huber_delta) instead of e²/2."""
    standardize: bool = True
    """Fix 3: targets (r_togo - μ_d) / (σ_d + 1e-3), per-depth running μ_d, σ_d; clamped to ±max_standardized."""
    clip_gradients: bool = True
    """Fix 4: clamp every gradient element to ±max_gradient (after dividing by m)."""
    regularize: bool = True
    """Fix 5: L2 regularisation, grad += w_reg * weights (w_reg_policy, w_reg_value)."""
    adam: bool = True
    """Fix 6: Adam (learning_rate); off: plain gradient descent (sgd_learning_rate)."""
    advantage: str = "reward_to_go"
    """"reward_to_go" (A = r_togo - U(s), the blog's code) or "td" (A = r + γ U(s') - U(s), its text)."""
    force: float = 10.0
    """F (N): the actions push with -F, 0, +F."""
    reset_bounds: tuple = (-0.05, 0.05)
    """Each state component starts uniform in [low, high) (numbers or 4-vectors); Gymnasium's start."""
    x_limit: float = 4.8
    """A rollout ends when |x| > x_limit (m); also the reward's Δx_max."""
    params: CartPoleParams = field(default_factory=CartPoleParams.blog)
    """Physics: the blog's robot (ℓ = 1 m), Euler steps of 0.02 s."""
    policy_hidden: tuple = (32, 32)
    """Hidden ReLU layers of the policy (softmax output over the 3 actions)."""
    value_hidden: tuple = (32,)
    """Hidden ReLU layers of the value function (linear output)."""
    learning_rate: float = 1e-3
    """Adam's step size for both networks (Flux's default)."""
    sgd_learning_rate: float = 1e-3
    """Step size of plain gradient descent, used when adam is off (Adam's, so a clamped step is no longer)."""
    huber_delta: float = 1.0
    """δ of the Huber loss (Flux's default)."""
    max_standardized: float = 5.0
    """Standardised reward-to-go is clamped to ±this."""
    max_gradient: float = 1.0
    """Gradient elements are clamped to ±this when clip_gradients is on."""
    w_reg_policy: float = 1e-2
    """L2 weight of the policy when regularize is on."""
    w_reg_value: float = 1e-2
    """L2 weight of the value function when regularize is on."""
    torch_threads: int | None = 1
    """torch threads while training (1: results do not depend on the core count; None: leave as is)."""
    progress: bool | None = None
    """tqdm progress bar: True, False, or None for automatic (terminal or Jupyter, not a book build)."""

    def __post_init__(self):
        for name in ("seed", "epochs", "rollouts", "depth"):
            integer(getattr(self, name), f"ActorCriticConfig.{name}", 0 if name == "seed" else 1, type_error=TypeError)
        for name in FIXES:
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise TypeError(f"ActorCriticConfig.{name} is a switch: True or False, got {getattr(self, name)!r}")
        positive_real(self.gamma, "ActorCriticConfig.gamma", most=1)
        if self.advantage not in ADVANTAGES:
            raise ValueError(f"ActorCriticConfig.advantage must be one of {ADVANTAGES}, got {self.advantage!r}")
        for name in ("force", "x_limit", "learning_rate", "sgd_learning_rate", "huber_delta", "max_standardized",
                     "max_gradient"):
            positive_real(getattr(self, name), f"ActorCriticConfig.{name}")
        for name in ("w_reg_policy", "w_reg_value"):
            positive_real(getattr(self, name), f"ActorCriticConfig.{name}", zero=True)
        for name in ("policy_hidden", "value_hidden"):
            sizes = tuple(getattr(self, name))
            if not sizes or any(isinstance(h, bool) or not isinstance(h, (int, np.integer)) or h < 1 for h in sizes):
                raise ValueError(f"ActorCriticConfig.{name} must be a non-empty sequence of sizes >= 1, got {sizes!r}")
            self.__dict__[name] = tuple(int(h) for h in sizes)
        self.task  # noqa: B018  (the task checks force, reset_bounds and params)

    # ------------------------------------------------------------ presets
    @classmethod
    def stabilised(cls, **fields_) -> "ActorCriticConfig":
        """Every switch on (our reading of the blog's final run)."""
        return cls(**{**{f: True for f in FIXES}, **fields_})

    @classmethod
    def vanilla(cls, **fields_) -> "ActorCriticConfig":
        """Every fix off: raw θ, e²/2, raw reward-to-go, no clamping, no L2, plain gradient descent."""
        return cls(**{**{f: False for f in FIXES}, **fields_})

    def without(self, fix: str) -> "ActorCriticConfig":
        """A copy with one fix turned off (the ablation)."""
        check_fix(fix)
        return replace(self, **{fix: False})

    def fixes(self) -> dict:
        """The six switches, name -> bool."""
        return {f: bool(getattr(self, f)) for f in FIXES}

    @property
    def task(self) -> CartPoleTask:
        """The training task: the blog's problem with this config's F, start, depth and observation."""
        return blog_task(self.force, self.depth, self.cos_sin, self.reset_bounds, self.params, self.x_limit)


def check_fix(name) -> str:
    """``name`` if it is one of :data:`FIXES`, else a ValueError listing them."""
    if name not in FIXES:
        raise ValueError(f"unknown fix {name!r}; the switches are {', '.join(FIXES)}")
    return name


def configure(config, overrides) -> ActorCriticConfig:
    """``config`` with ``overrides`` applied; an unknown field is a TypeError that lists the switches."""
    cfg = config if config is not None else ActorCriticConfig()
    if not isinstance(cfg, ActorCriticConfig):
        raise TypeError(f"config must be an ActorCriticConfig, got {type(cfg).__name__}")
    known = {f.name for f in fields(ActorCriticConfig)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise TypeError(f"unknown ActorCriticConfig field(s) {unknown}; the switches are {', '.join(FIXES)} "
                        f"and the other fields {sorted(known - set(FIXES))}")
    return replace(cfg, **overrides) if overrides else cfg


# -------------------------------------------------------------- networks
def _hidden_sizes(hidden, name) -> tuple:
    """A sequence of layer sizes >= 1 as a tuple of ints, or an error naming ``name``."""
    try:
        sizes = tuple(hidden)
    except TypeError:
        raise TypeError(f"{name} must be a sequence of layer sizes, got {hidden!r}") from None
    return tuple(positive_int(h, f"{name}[{i}]") for i, h in enumerate(sizes))


def _layers(sizes, generator):
    return [init_layer(o, i, generator) for i, o in zip(sizes[:-1], sizes[1:])]


class _MLP(nn.Module):
    """ReLU layers, weights drawn as ``torch.nn.Linear`` draws them (layer by layer, weights then biases)."""

    def __init__(self, sizes, generator):
        super().__init__()
        layers = _layers(sizes, generator)
        self.weights = nn.ParameterList([nn.Parameter(w) for w, _ in layers])
        self.biases = nn.ParameterList([nn.Parameter(b) for _, b in layers])
        self.activations = ("relu",) * (len(layers) - 1)

    def _out(self, obs, fast: bool):
        check_obs_size(obs.shape[-1], self.obs_dim)
        return mlp(obs, list(zip(self.weights, self.biases)), F.linear if fast else linear, self.activations)


@register_network
class MLPPolicy(_MLP):
    """Categorical policy: observation -> ReLU hidden layers -> softmax over the actions.

    Parameters
    ----------
    obs_dim : int
        Observation size (4 for the state, 5 with cos θ and sin θ).
    n_actions : int
        Number of discrete actions (3 for the blog: -F, 0, +F).
    hidden : sequence of int
        Units of each hidden ReLU layer: (32, 32) for the blog, (128, 128) for report ``004``.
    generator : torch.Generator, optional
        Draws the initial weights.
    """

    def __init__(self, obs_dim, n_actions=3, hidden=(32, 32), generator=None):
        self.obs_dim = positive_int(obs_dim, "MLPPolicy: obs_dim")
        self.n_actions = positive_int(n_actions, "MLPPolicy: n_actions")
        self.hidden = _hidden_sizes(hidden, "MLPPolicy: hidden")
        super().__init__([self.obs_dim, *self.hidden, self.n_actions], generator)

    def forward(self, obs):
        """Action logits, shape (..., n_actions), for float32 observations (..., obs_dim) (elementwise layers)."""
        return self._out(obs, fast=False)

    def logits_fast(self, obs):
        """The same logits through matrix products (for a training batch; rounds differently)."""
        return self._out(obs, fast=True)

    def probabilities(self, obs):
        """Action probabilities, shape (..., n_actions)."""
        return torch.softmax(self(obs), dim=-1)

    def spec(self) -> dict:
        return {"obs_dim": self.obs_dim, "n_actions": self.n_actions, "hidden": list(self.hidden)}


@register_network
class ValueNetwork(_MLP):
    """State-value function U(s): observation -> ReLU hidden layers -> one linear output.

    Parameters
    ----------
    obs_dim : int
    hidden : sequence of int
        (32,) for the blog, (128, 128) for report ``004``.
    generator : torch.Generator, optional
    """

    def __init__(self, obs_dim, hidden=(32,), generator=None):
        self.obs_dim = positive_int(obs_dim, "ValueNetwork: obs_dim")
        self.hidden = _hidden_sizes(hidden, "ValueNetwork: hidden")
        super().__init__([self.obs_dim, *self.hidden, 1], generator)

    def forward(self, obs):
        """Values, shape (...), for observations (..., obs_dim) (elementwise layers)."""
        return self._out(obs, fast=False)[..., 0]

    def values_fast(self, obs):
        """The same values through matrix products."""
        return self._out(obs, fast=True)[..., 0]

    def spec(self) -> dict:
        return {"obs_dim": self.obs_dim, "hidden": list(self.hidden)}


# ------------------------------------------------------------ the pieces
class DepthStats:
    r"""Running mean and standard deviation of the reward-to-go at each depth, over all epochs so far.

    Every observation has equal weight (Welford's running variance, batches
    merged with Chan, Golub and LeVeque's formula), as ``OnlineStats.Variance``
    in the blog's Julia code. :meth:`standardize` folds an epoch in first and
    then returns :math:`\mathrm{clamp}((r - \mu_d) / (\sigma_d + \epsilon), \pm c)`.

    Parameters
    ----------
    depth : int
        Depths 1 .. depth (index 0 .. depth - 1).
    """

    def __init__(self, depth: int):
        self.count = np.zeros(depth)
        self.mean = np.zeros(depth)
        self.m2 = np.zeros(depth)

    @property
    def std(self) -> np.ndarray:
        """Sample standard deviation per depth (ddof = 1; 0 with fewer than 2 observations), shape (depth,)."""
        return np.sqrt(np.divide(self.m2, self.count - 1, out=np.zeros_like(self.m2), where=self.count > 1))

    def update(self, r_togo, alive) -> None:
        """Fold in one epoch: ``r_togo`` and ``alive`` of shape (T, m), T <= depth; only alive entries count."""
        r = np.asarray(r_togo, dtype=np.float64)
        T = r.shape[0]
        n_b = alive.sum(axis=1).astype(np.float64)
        has = n_b > 0
        mean_b = np.divide(np.where(alive, r, 0.0).sum(axis=1), n_b, out=np.zeros(T), where=has)
        m2_b = np.where(alive, (r - mean_b[:, None]) ** 2, 0.0).sum(axis=1)
        n_a, mean_a = self.count[:T], self.mean[:T]
        n = n_a + n_b
        delta = mean_b - mean_a
        frac = np.divide(n_b, n, out=np.zeros(T), where=n > 0)
        self.mean[:T] = mean_a + delta * frac
        self.m2[:T] += m2_b + delta ** 2 * n_a * frac
        self.count[:T] = n

    def standardize(self, r_togo, alive, eps: float = 1e-3, clamp: float = 5.0) -> np.ndarray:
        """Update with this epoch, then the standardised, clamped reward-to-go, shape (T, m) (0 where not alive)."""
        self.update(r_togo, alive)
        T = np.shape(r_togo)[0]
        z = (np.asarray(r_togo, dtype=np.float64) - self.mean[:T, None]) / (self.std[:T, None] + eps)
        return np.where(alive, np.clip(z, -clamp, clamp), 0.0)


def _grad_norm(params) -> float:
    return math.sqrt(sum(float((p.grad.double() ** 2).sum()) for p in params))


def _weight_norm(params) -> float:
    return math.sqrt(sum(float((p.detach().double() ** 2).sum()) for p in params))


def make_optimizers(cfg: ActorCriticConfig, policy, value) -> tuple:
    """Adam (``learning_rate``) for both networks, or plain gradient descent (``sgd_learning_rate``)."""
    if cfg.adam:
        return (torch.optim.Adam(policy.parameters(), lr=cfg.learning_rate),
                torch.optim.Adam(value.parameters(), lr=cfg.learning_rate))
    return (torch.optim.SGD(policy.parameters(), lr=cfg.sgd_learning_rate),
            torch.optim.SGD(value.parameters(), lr=cfg.sgd_learning_rate))


def acting_layers(weights, biases, stacked: bool) -> list:
    """Views of a policy's weights as :func:`act_probabilities` takes them (transposed, with a seed axis).

    ``stacked=False``: one policy's ``(out, in)`` weights get a seed axis of
    size 1; ``stacked=True``: weights already ``(S, out, in)``. The views share
    memory with the parameters, so they follow every in-place update.
    """
    if stacked:
        return [(w.detach().transpose(-1, -2), b.detach().unsqueeze(-2)) for w, b in zip(weights, biases)]
    return [(w.detach()[None].transpose(-1, -2), b.detach()[None, None]) for w, b in zip(weights, biases)]


def act_probabilities(obs, layers) -> torch.Tensor:
    """Action probabilities of S policies at once (no gradient): the forward pass of the rollouts.

    Parameters
    ----------
    obs : Tensor, shape (S, B, obs_dim), float32
    layers : list of (weight (S, in, out), bias (S, 1, out))
        The stacked, transposed weights of S :class:`MLPPolicy` s (S = 1 for
        one seed), as :func:`acting_layers` makes them.

    Returns
    -------
    Tensor, shape (S, B, n_actions)

    Notes
    -----
    One batched matrix product per layer (``torch.baddbmm``): each seed's
    product has the same shape whatever S, and rounds the same
    (``tests/test_rl_actor_critic_batched.py`` checks it), so S seeds act in
    one batch exactly as each would alone. It is several times faster than
    the elementwise layers of :mod:`cartpole_course.rl.reinforce` at these
    sizes (``benchmarks/bench_actor_critic.py``).
    """
    last = len(layers) - 1
    h = obs
    with torch.no_grad():
        for i, (w_t, b) in enumerate(layers):
            h = torch.baddbmm(b, h, w_t)
            if i < last:
                h = torch.relu(h)
        return torch.softmax(h, dim=-1)


def critic_targets(cfg: ActorCriticConfig, stats: DepthStats | None, r_togo, alive) -> np.ndarray:
    r"""What the critic fits, one number per sample (alive entries in (t, rollout) order), shape (n,).

    The raw reward-to-go, or with ``standardize`` (fix 3) the per-depth
    standardised and clamped one, :math:`\mathrm{clamp}((r_\text{togo} -
    \mu_d)/(\sigma_d + 10^{-3}), \pm c)`, after folding this epoch into the
    running statistics (:meth:`DepthStats.standardize`).
    """
    if cfg.standardize:
        return stats.standardize(r_togo, alive, clamp=cfg.max_standardized)[alive]
    return np.asarray(r_togo, dtype=np.float64)[alive]


def td_advantages(cfg: ActorCriticConfig, stats: DepthStats | None, rewards, u, u_next, cont, t_idx) -> torch.Tensor:
    r"""The text's advantage :math:`r + \gamma U(s') - U(s)` (``advantage="td"``), shape (n,), no gradient.

    :math:`U(s') = 0` where the rollout ended (``cont`` False: it left the
    track, or it reached the maximum depth). With standardised targets
    (``stats`` given) the critic predicts :math:`(U - \mu_d) / (\sigma_d +
    10^{-3})`: the values go back to raw units with their depth's statistics,
    and the advantage is divided by :math:`\sigma_d + 10^{-3}` again.
    """
    with torch.no_grad():
        u_now, u_next = u.double().numpy(), u_next.double().numpy()
        if stats is not None:
            T = int(t_idx.max()) + 1
            t_next = np.minimum(t_idx + 1, T - 1)
            scale = stats.std[t_idx] + 1e-3
            raw_now = stats.mean[t_idx] + scale * u_now
            raw_next = stats.mean[t_next] + (stats.std[t_next] + 1e-3) * u_next
            a = (rewards + cfg.gamma * np.where(cont, raw_next, 0.0) - raw_now) / scale
        else:
            a = rewards + cfg.gamma * np.where(cont, u_next, 0.0) - u_now
        return torch.from_numpy(a.astype(np.float32))


def critic_loss(cfg: ActorCriticConfig, u, target, m: int) -> torch.Tensor:
    r""":math:`\frac1m \sum L(U(s) - \text{target})`: L = e²/2, or the Huber loss with ``huber`` (fix 2)."""
    if cfg.huber:
        return F.huber_loss(u, target, reduction="sum", delta=cfg.huber_delta) / m
    return 0.5 * ((u - target) ** 2).sum() / m


def actor_loss(advantages, discount, log_probs, m: int) -> torch.Tensor:
    r""":math:`-\frac1m \sum A\, \gamma^{d-1} \log \pi(a \mid s)`: its gradient is the blog's policy gradient."""
    return -(advantages * discount * log_probs).sum() / m


def shape_gradients(cfg: ActorCriticConfig, params, w_reg: float) -> None:
    """Fixes 4 and 5 on the gradients, in place: clamp each element to ±max_gradient, then add w_reg × weights."""
    with torch.no_grad():
        for p in params:
            if cfg.clip_gradients:
                p.grad.clamp_(-cfg.max_gradient, cfg.max_gradient)
            if cfg.regularize:
                p.grad.add_(p, alpha=w_reg)


def epoch_update(cfg: ActorCriticConfig, policy, value, optimizers, stats: DepthStats | None, obs, actions,
                 rewards, alive, terminated) -> dict:
    r"""One update of each network from one epoch's m rollouts; returns the epoch's numbers.

    Parameters
    ----------
    cfg : ActorCriticConfig
    policy : MLPPolicy
    value : ValueNetwork
    optimizers : (torch.optim.Optimizer, torch.optim.Optimizer)
        Of the policy and of the value function (:func:`make_optimizers`).
    stats : DepthStats or None
        The running per-depth statistics (used and updated when ``cfg.standardize``).
    obs : ndarray, shape (T + 1, m, obs_dim), float32
        Observation before step t (and the one after the last step).
    actions : ndarray, shape (T, m), int64
    rewards : ndarray, shape (T, m)
        0 once a rollout has ended.
    alive : ndarray, shape (T, m), bool
        Whether rollout j was still running at step t (depth t + 1).
    terminated : ndarray, shape (T, m), bool
        Whether rollout j left the track at step t.

    Returns
    -------
    dict
        ``policy_grad_norm``, ``value_grad_norm`` (before clamping and
        regularisation), ``advantage_mean``, ``advantage_std``,
        ``mean_reward_to_go`` (raw, over every step of every rollout),
        ``start_reward_to_go`` (its mean at depth 1: the discounted return),
        ``value_loss``, ``policy_weight_norm``, ``value_weight_norm``
        (after the update).
    """
    T, m = actions.shape
    r_togo = reward_to_go(rewards.T, cfg.gamma).T  # (T, m), zero rewards after the end
    t_idx = np.nonzero(alive)[0]  # depth - 1 of every sample, samples in (t, rollout) order
    targets = critic_targets(cfg, stats, r_togo, alive)
    x = torch.tensor(obs[:-1][alive])  # a copy in torch's (aligned) memory, as in every trainer
    target_t = torch.from_numpy(targets.astype(np.float32))

    u = value.values_fast(x)
    if cfg.advantage == "reward_to_go":
        with torch.no_grad():
            adv = target_t - u
    else:
        with torch.no_grad():
            u_next = value.values_fast(torch.tensor(obs[1:][alive]))
        cont = ~terminated[alive] & (t_idx + 1 < cfg.depth)
        adv = td_advantages(cfg, stats if cfg.standardize else None, rewards[alive], u, u_next, cont, t_idx)
    discount = torch.from_numpy((cfg.gamma ** t_idx).astype(np.float32))

    value_loss = critic_loss(cfg, u, target_t, m)
    log_probs = torch.log_softmax(policy.logits_fast(x), dim=-1)
    taken = log_probs.gather(-1, torch.from_numpy(actions[alive])[:, None])[:, 0]
    policy_loss = actor_loss(adv, discount, taken, m)

    out = {}
    for name, net, loss, opt, w_reg in (("policy", policy, policy_loss, optimizers[0], cfg.w_reg_policy),
                                        ("value", value, value_loss, optimizers[1], cfg.w_reg_value)):
        opt.zero_grad()
        loss.backward()
        params = list(net.parameters())
        out[f"{name}_grad_norm"] = _grad_norm(params)
        shape_gradients(cfg, params, w_reg)
        opt.step()
        out[f"{name}_weight_norm"] = _weight_norm(params)
    a = adv.double().numpy()
    out.update(advantage_mean=float(a.mean()), advantage_std=float(a.std()),
               mean_reward_to_go=float(r_togo[alive].mean()), start_reward_to_go=float(r_togo[0].mean()),
               value_loss=float(value_loss.detach()))
    return out


# ---------------------------------------------------------------- result
#: Per-epoch arrays of :class:`ActorCriticResult`, in its order.
EPOCH_FIELDS = ("mean_depth", "std_depth", "mean_return", "mean_reward_to_go", "start_reward_to_go",
                "advantage_mean", "advantage_std",
                "policy_grad_norm", "value_grad_norm", "policy_weight_norm", "value_weight_norm", "value_loss")


@dataclass
class ActorCriticResult:
    """A training run: per-epoch arrays (shape (epochs,)) and the final networks."""

    config: ActorCriticConfig
    mean_depth: np.ndarray
    """Mean depth (steps) the epoch's rollouts reached."""
    std_depth: np.ndarray
    """Their standard deviation over the m rollouts."""
    mean_return: np.ndarray
    """Mean undiscounted return of the epoch's rollouts."""
    mean_reward_to_go: np.ndarray
    """Mean (raw) reward-to-go over every step of every rollout of the epoch."""
    start_reward_to_go: np.ndarray
    """Mean reward-to-go at depth 1: the discounted return of the epoch's rollouts."""
    advantage_mean: np.ndarray
    """Mean advantage over the epoch's samples (in the critic's units)."""
    advantage_std: np.ndarray
    """Standard deviation of the advantage over the epoch's samples."""
    policy_grad_norm: np.ndarray
    """L2 norm of the policy gradient (before clamping and regularisation)."""
    value_grad_norm: np.ndarray
    """L2 norm of the value gradient (before clamping and regularisation)."""
    policy_weight_norm: np.ndarray
    """L2 norm of the policy's weights after the update."""
    value_weight_norm: np.ndarray
    """L2 norm of the value function's weights after the update."""
    value_loss: np.ndarray
    """The critic's loss before the update."""
    policy: MLPPolicy
    """The final policy."""
    value: ValueNetwork
    """The final value function."""
    env_steps: int
    """Environment steps of all rollouts."""
    seconds: float

    @property
    def episode_returns(self) -> np.ndarray:
        """Mean return of each epoch's rollouts (what ``python -m cartpole_course.rl`` prints)."""
        return self.mean_return

    def curves(self) -> dict:
        """The per-epoch arrays by name."""
        return {k: getattr(self, k) for k in EPOCH_FIELDS}


# ------------------------------------------------------------------ loop
def train(config: ActorCriticConfig | None = None, **overrides) -> ActorCriticResult:
    """Train the blog's actor-critic for one seed; ``train(config, epochs=50, huber=False)`` overrides fields.

    Raises
    ------
    TypeError
        For a field (switch) that :class:`ActorCriticConfig` does not have.
    """
    cfg = configure(config, overrides)
    keep_freed_memory()  # the update's large tensors reuse pages instead of faulting them in again
    task = cfg.task
    m, D = cfg.rollouts, cfg.depth
    gen = torch.Generator().manual_seed(cfg.seed)
    policy = MLPPolicy(task.obs_dim, task.n_actions, cfg.policy_hidden, generator=gen)
    value = ValueNetwork(task.obs_dim, cfg.value_hidden, generator=gen)
    optimizers = make_optimizers(cfg, policy, value)
    stats = DepthStats(D)
    env = CartPoleVecEnv(m, task=task, autoreset_mode="disabled")
    actions_rng = np.random.default_rng((cfg.seed, 1))
    acting = acting_layers(policy.weights, policy.biases, stacked=False)  # views: they follow the updates
    obs_buf = np.zeros((D + 1, m, task.obs_dim), dtype=np.float32)
    act_buf = np.zeros((D, m), dtype=np.int64)
    rew_buf = np.zeros((D, m))
    alive_buf = np.zeros((D, m), dtype=bool)
    term_buf = np.zeros((D, m), dtype=bool)
    curves = {k: np.zeros(cfg.epochs) for k in EPOCH_FIELDS}
    env_steps = 0
    bar = progress_bar(cfg.epochs, cfg.progress, f"actor-critic seed {cfg.seed}")
    start = time.perf_counter()
    with torch_threads(cfg.torch_threads):
        for epoch in range(cfg.epochs):
            # 1. m rollouts at once, to depth D or until |x| > x_limit
            obs, _ = env.reset(seed=spawn_seeds((cfg.seed, 2), m)) if epoch == 0 else env.reset()
            uniforms = actions_rng.random((D, m))  # step t of rollout j samples with uniforms[t, j]
            alive = np.ones(m, dtype=bool)
            T = D
            for t in range(D):
                probs = act_probabilities(torch.tensor(obs)[None], acting)[0].numpy()
                actions = sample_actions(probs, uniforms[t])
                obs_buf[t], act_buf[t], alive_buf[t] = obs, actions, alive
                obs, reward, terminated, truncated, _ = env.step(actions)
                rew_buf[t] = reward
                term_buf[t] = terminated & alive
                alive = alive & ~(terminated | truncated)
                if not alive.any():
                    T = t + 1
                    break
            obs_buf[T] = obs
            depths = alive_buf[:T].sum(axis=0)
            env_steps += int(depths.sum())

            # 2. one update of each network
            numbers = epoch_update(cfg, policy, value, optimizers, stats, obs_buf[:T + 1], act_buf[:T],
                                   rew_buf[:T], alive_buf[:T], term_buf[:T])
            numbers.update(mean_depth=depths.mean(), std_depth=depths.std(), mean_return=rew_buf[:T].sum(0).mean())
            for k in EPOCH_FIELDS:
                curves[k][epoch] = numbers[k]
            if bar is not None:
                bar.update()
                bar.set_postfix(depth=f"{depths.mean():.0f}")
    if bar is not None:
        bar.close()
    return ActorCriticResult(config=cfg, **curves, policy=policy, value=value, env_steps=env_steps,
                             seconds=time.perf_counter() - start)


train_actor_critic = train
"""The name of :func:`train` in :mod:`cartpole_course.rl`."""
