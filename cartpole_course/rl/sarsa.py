r"""Episodic semi-gradient n-step SARSA, linear in tile-coded features, one run.

One file in the CleanRL manner: the configuration, the value function, the
training loop, in that order (Sutton and Barto 2018, section 10.2, the box
"Episodic semi-gradient n-step Sarsa"). The action value is linear in the
binary features :math:`\mathbf{x}(s)` of a :class:`~cartpole_course.rl.TileCoder`,
one weight vector per action,

.. math::

    \hat q(s, a, \mathbf{w}) = \mathbf{w}_a^\top \mathbf{x}(s)
        = \sum_{t=1}^{n_\text{tilings}} w_{a, i_t(s)},

so its gradient with respect to :math:`\mathbf{w}_a` is :math:`\mathbf{x}(s)`
and an update touches only the ``n_tilings`` active weights. After each step
the pair of :math:`n` steps ago, :math:`(S_\tau, A_\tau)` with :math:`\tau = t - n + 1`,
moves towards its n-step return,

.. math::

    G_{\tau:\tau+n} = \sum_{i=\tau+1}^{\min(\tau+n, T)} \gamma^{i-\tau-1} R_i
        + \gamma^n \hat q(S_{\tau+n}, A_{\tau+n}, \mathbf{w})\,[\tau + n < T],
    \qquad
    \mathbf{w}_{A_\tau} \leftarrow \mathbf{w}_{A_\tau}
        + \frac{\alpha}{n_\text{tilings}}\,\big[G_{\tau:\tau+n} - \hat q(S_\tau, A_\tau, \mathbf{w})\big]\,
        \mathbf{x}(S_\tau).

``alpha`` is given per tiling, as in the book's figures: ``alpha=0.5`` is a step
size of 0.5/8 with 8 tilings. The weights start at 0, which is optimistic when
every reward is −1 (MountainCar, Acrobot): an untried action looks better than
a tried one, and that alone drives exploration, with ``epsilon = 0``.

Actions are ε-greedy: with probability ε uniform over all actions, otherwise
the greedy action, with ties broken uniformly at random. Each choice reads two
uniform numbers from the run's stream ``numpy.random.default_rng((seed, 1))``
(:func:`epsilon_greedy`); the environment's starts come from
``reset(seed=seed)`` at the first episode and continue its stream after. A step
limit truncates an episode without ending it: the pending updates bootstrap
from the last state (``truncation="bootstrap"``) unless it is treated as
terminal, as a naive loop does (``truncation="terminal"``).

The environments (:data:`ENVIRONMENTS`) are Gymnasium's ``MountainCar-v0`` and
``Acrobot-v1`` and the course's ``CartPole-v1``, without Gymnasium's step limit
(``max_episode_steps`` sets ours; None, Sutton and Barto's MountainCar, has
none). The tile coder's box for each is documented there.
:func:`cartpole_course.rl.sarsa_batched.train_batched` runs many
configurations at once and gives each exactly this run.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from .._validate import integer, positive_real
from .tiles import TileCoder

__all__ = ["ENVIRONMENTS", "SarsaConfig", "SarsaEnvironment", "SarsaPolicy", "SarsaResult", "action_values",
           "epsilon_greedy", "load_sarsa_policies", "nstep_return", "save_sarsa_policies", "train"]


# ---------------------------------------------------------- environments
def _identity(obs):
    return np.asarray(obs, dtype=np.float64)


def acrobot_angles(obs) -> np.ndarray:
    """Acrobot's observation (..., 6) as its state (..., 4): ``[theta1, theta2, dtheta1, dtheta2]`` (rad, rad/s)."""
    o = np.asarray(obs, dtype=np.float64)
    return np.stack([np.arctan2(o[..., 1], o[..., 0]), np.arctan2(o[..., 3], o[..., 2]), o[..., 4], o[..., 5]], -1)


@dataclass(frozen=True)
class SarsaEnvironment:
    """How SARSA sees one environment: its Gymnasium id, the tiled features and the box they are tiled over."""

    env_id: str
    """The Gymnasium id (the course's cart-pole is ``cartpole_course/CartPole-v1``)."""
    low: tuple
    """Lower corner of the tiled box, one value per feature."""
    high: tuple
    """Upper corner of the tiled box."""
    features: object = _identity
    """obs (N, obs_dim) float32 -> the tiled features (N, d) float64."""
    why: str = ""
    """Why this box."""

    def make(self):
        """The single Gymnasium environment, without Gymnasium's step limit (the trainer truncates)."""
        import gymnasium

        from ..system import envs  # noqa: F401  (registers the course's cart-pole)

        return gymnasium.make(self.env_id, max_episode_steps=-1)

    def lanes(self, seeds):
        """The batched port of this environment (:mod:`cartpole_course.rl.lanes`), one lane per seed."""
        from . import lanes

        kind = {"MountainCar-v0": lanes.MountainCarLanes, "Acrobot-v1": lanes.AcrobotLanes}.get(self.env_id,
                                                                                          lanes.CartPoleLanes)
        return kind(seeds)


#: SARSA's environments, by the id a config names.
ENVIRONMENTS = {
    "MountainCar-v0": SarsaEnvironment(
        "MountainCar-v0", (-1.2, -0.07), (0.6, 0.07),
        why="the environment's own bounds on position and speed (Sutton and Barto's tiling): nothing is clipped"),
    "Acrobot-v1": SarsaEnvironment(
        "Acrobot-v1", (-math.pi, -math.pi, -4 * math.pi, -9 * math.pi), (math.pi, math.pi, 4 * math.pi, 9 * math.pi),
        features=acrobot_angles,
        why="the two angles recovered from their cosines and sines (4 features instead of 6, so 8^4 tiles a tiling "
            "instead of 8^6), over a full turn, and the angular speeds over the bounds at which the environment "
            "clips them (4 pi and 9 pi rad/s): nothing is clipped"),
    "CartPole-v1": SarsaEnvironment(
        "cartpole_course/CartPole-v1", (-2.4, -3.0, -0.2095, -3.5), (2.4, 3.0, 0.2095, 3.5),
        why="position and angle over the limits that end an episode (2.4 m, 12 degrees); the speeds are unbounded, "
            "and ±3 m/s and ±3.5 rad/s cover the speeds of a balancing pole with room to spare (faster states are "
            "clipped to the edge tiles: they are about to fail anyway)"),
}
ENVIRONMENTS["cartpole_course/CartPole-v1"] = ENVIRONMENTS["CartPole-v1"]


# ---------------------------------------------------------------- config
@dataclass
class SarsaConfig:
    """Everything an n-step SARSA run depends on (defaults: Sutton and Barto's MountainCar, Figure 10.1)."""

    env_id: str = "MountainCar-v0"
    """MountainCar-v0, Acrobot-v1 or CartPole-v1 (the course's cart-pole task)."""
    n: int = 1
    """Steps before bootstrapping (1: one-step SARSA)."""
    alpha: float = 0.5
    """Step size per tiling, as in the book's figures: the step is alpha / n_tilings."""
    epsilon: float = 0.0
    """Probability of a uniformly random action (0: greedy; optimistic weights explore)."""
    gamma: float = 1.0
    """Discount factor."""
    n_tilings: int = 8
    """Tilings of the tile coder."""
    tiles_per_dim: int | tuple = 8
    """Tiles across the box in each dimension (an integer, or one per dimension)."""
    low: tuple | None = None
    """Lower corner of the tiled box (None: the environment's, see ENVIRONMENTS)."""
    high: tuple | None = None
    """Upper corner of the tiled box (None: the environment's)."""
    hash_size: int | None = None
    """Hash the tiles into a table of this many weights per action (None: one weight per tile)."""
    offsets: str = "asymmetric"
    """Tilings' offsets: asymmetric (Sutton and Barto's 1, 3, 5, ...) or uniform."""
    episodes: int = 500
    """Training episodes."""
    max_episode_steps: int | None = None
    """Truncate episodes after this many steps (None: no limit, Sutton and Barto's MountainCar)."""
    truncation: str = "bootstrap"
    """At a step limit: bootstrap from the last state, or treat it as terminal (a common mistake)."""
    initial_value: float = 0.0
    """q̂'s value for every state and action before learning: each weight starts at initial_value / n_tilings
    (0: the book's zero weights; above the true values it is optimistic and makes a greedy agent explore)."""
    epsilon_decay: float = 1.0
    """Episode k explores with min(1, epsilon * epsilon_decay**k) (report 004 prints e^0.1: a growth)."""
    alpha_decay: float = 1.0
    """The step size is multiplied by this after every update, or every episode (``alpha_decay_per``;
    report 004: 0.95, "after each step" in one place and "after each epoch" in another)."""
    alpha_decay_per: str = "update"
    """When ``alpha_decay`` applies: "update" (after every weight update) or "episode" (after every episode)."""
    seed: int = 0
    """Seeds the ε-greedy draws and the environment's starts (>= 0)."""
    snapshots: tuple = ()
    """Keep a copy of the weights after each of these episodes (1 = after the first)."""

    def __post_init__(self):
        for name, least in (("n", 1), ("n_tilings", 1), ("episodes", 1), ("seed", 0)):
            integer(getattr(self, name), f"SarsaConfig.{name}", least, type_error=TypeError)
        positive_real(self.alpha, "SarsaConfig.alpha")
        positive_real(self.epsilon, "SarsaConfig.epsilon", zero=True, most=1)
        positive_real(self.gamma, "SarsaConfig.gamma", zero=True, most=1)
        if not (isinstance(self.initial_value, (int, float, np.number)) and math.isfinite(self.initial_value)):
            raise ValueError(f"SarsaConfig.initial_value must be a finite number, got {self.initial_value!r}")
        for name in ("epsilon_decay", "alpha_decay"):
            positive_real(getattr(self, name), f"SarsaConfig.{name}")
        if self.alpha_decay_per not in ("update", "episode"):
            raise ValueError(f"SarsaConfig.alpha_decay_per must be 'update' or 'episode', "
                             f"got {self.alpha_decay_per!r}")
        integer(self.max_episode_steps, "SarsaConfig.max_episode_steps", 1, allow=(None,))
        if self.truncation not in ("bootstrap", "terminal"):
            raise ValueError(f"SarsaConfig.truncation must be 'bootstrap' or 'terminal', got {self.truncation!r}")
        if self.env_id not in ENVIRONMENTS:
            known = ", ".join(k for k in ENVIRONMENTS if "/" not in k)
            raise ValueError(f"SarsaConfig.env_id: unknown environment {self.env_id!r}; SARSA knows {known}")
        self.snapshots = tuple(int(k) for k in self.snapshots)
        if any(k < 1 or k > self.episodes for k in self.snapshots):
            raise ValueError(f"SarsaConfig.snapshots must be episodes in [1, {self.episodes}], got {self.snapshots}")
        coder = self.tile_coder()  # low >= high, a wrong size: the tile coder's own errors
        d = len(self.environment.low)
        if coder.d != d:
            raise ValueError(f"SarsaConfig.low and .high must have one value per feature of {self.env_id} ({d}), "
                             f"got {coder.d}")

    @property
    def environment(self) -> SarsaEnvironment:
        return ENVIRONMENTS[self.env_id]

    def tile_coder(self) -> TileCoder:
        env = self.environment
        low = env.low if self.low is None else self.low
        high = env.high if self.high is None else self.high
        return TileCoder(low, high, self.n_tilings, self.tiles_per_dim, self.offsets, self.hash_size)

    def epsilon_at(self, episode: int) -> float:
        """ε of episode ``episode`` (0-based)."""
        return min(1.0, self.epsilon * self.epsilon_decay ** episode)


# --------------------------------------------------------- value function
def action_values(weights, idx) -> np.ndarray:
    r"""Linear action values :math:`\hat q(s, a) = \sum_t w_{a, i_t(s)}` for every action.

    Parameters
    ----------
    weights : ndarray, shape (n_actions, n_features)
    idx : ndarray of int, shape (..., n_tilings)
        Active features (:meth:`TileCoder.indices`).

    Returns
    -------
    ndarray, shape (..., n_actions)
    """
    g = np.take(weights, idx, axis=1)  # (n_actions, ..., n_tilings)
    return np.moveaxis(g.sum(-1), 0, -1)


def epsilon_greedy(q, epsilon, u) -> np.ndarray:
    """ε-greedy actions with ties broken at random, from two uniform numbers per choice.

    Parameters
    ----------
    q : ndarray, shape (N, n_actions)
        Action values.
    epsilon : float or ndarray, shape (N,)
    u : ndarray, shape (N, 2)
        Uniform [0, 1) numbers: ``u[:, 0] < epsilon`` explores, and ``u[:, 1]``
        picks the action, uniformly among all actions when exploring and among
        the greedy ones (every action of the maximal value) otherwise.

    Returns
    -------
    ndarray of int64, shape (N,)
    """
    q = np.asarray(q)
    k = q.shape[-1]
    ties = q == q.max(axis=-1, keepdims=True)
    n_ties = ties.sum(axis=-1)
    explore = u[:, 0] < epsilon
    pick = np.where(explore, np.floor(u[:, 1] * k), np.floor(u[:, 1] * n_ties)).astype(np.int64)
    # the pick-th allowed action: every action when exploring, the tied ones otherwise
    allowed = ties | explore[:, None]
    return np.argmax(np.cumsum(allowed, axis=-1) > pick[:, None], axis=-1)


def nstep_return(rewards, gamma: float, bootstrap: float | None = None) -> float:
    r"""The n-step return :math:`\sum_k \gamma^k R_{\tau+1+k}` (+ :math:`\gamma^{m}` ``bootstrap``), summed in order.

    Parameters
    ----------
    rewards : sequence of float
        :math:`R_{\tau+1}, \dots, R_{\tau+m}` (m = n, or fewer at the end of an episode).
    gamma : float
    bootstrap : float, optional
        :math:`\hat q(S_{\tau+m}, A_{\tau+m})`; None when :math:`S_{\tau+m}` is terminal.
    """
    G = 0.0
    for k, r in enumerate(rewards):
        G += gamma ** k * r
    if bootstrap is not None:
        G += gamma ** len(rewards) * bootstrap
    return G


class SarsaPolicy:
    """The greedy policy of a linear tile-coded q̂, for the course's evaluator (``act(obs)``).

    Parameters
    ----------
    weights : ndarray, shape (n_actions, n_features)
    coder : TileCoder
    env_id : str
        A key of :data:`ENVIRONMENTS` (which features the coder tiles).
    """

    def __init__(self, weights, coder: TileCoder, env_id: str):
        if not isinstance(coder, TileCoder):
            raise TypeError(f"SarsaPolicy: coder must be a TileCoder, got {type(coder).__name__}")
        if not isinstance(env_id, str) or env_id not in ENVIRONMENTS:
            known = ", ".join(k for k in ENVIRONMENTS if "/" not in k)
            raise ValueError(f"SarsaPolicy: unknown env_id {env_id!r}; SARSA knows {known}")
        try:
            self.weights = np.asarray(weights, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"SarsaPolicy: weights must be an array of numbers, got {type(weights).__name__}") from exc
        if self.weights.ndim != 2 or self.weights.shape[0] < 1 or self.weights.shape[1] != coder.n_features:
            raise ValueError(f"SarsaPolicy: weights must have shape (n_actions, n_features) = (n_actions, "
                             f"{coder.n_features}) for this coder ({coder!r}), got shape {self.weights.shape}")
        d = len(ENVIRONMENTS[env_id].low)
        if coder.d != d:
            raise ValueError(f"SarsaPolicy: the coder tiles {coder.d} features, but {env_id} gives {d}")
        self.coder, self.env_id = coder, env_id
        self.n_actions = self.weights.shape[0]
        self._features = ENVIRONMENTS[env_id].features

    def q_values(self, obs) -> np.ndarray:
        """q̂(s, ·) of observations (N, obs_dim): shape (N, n_actions)."""
        return action_values(self.weights, self.coder.indices(self._features(obs)))

    def cost_to_go(self, obs) -> np.ndarray:
        """Sutton and Barto's cost-to-go, −max_a q̂(s, a), shape (N,)."""
        return -self.q_values(obs).max(axis=-1)

    def act(self, obs) -> np.ndarray:
        """Greedy actions (the lowest index on a tie), shape (N,) int64."""
        return np.argmax(self.q_values(obs), axis=-1).astype(np.int64)


#: The format tag of :func:`save_sarsa_policies`' files.
SARSA_FORMAT = "cartpole_course.sarsa_policies/1"


def save_sarsa_policies(path, policies) -> None:
    """Write greedy SARSA policies that share one tile coder to a portable ``.npz`` (arrays only, no pickle).

    The file holds the weights, shape (P, n_actions, n_features), the coder's
    box, tilings, tiles, offsets and hash size, and the environment id;
    :func:`load_sarsa_policies` rebuilds the same policies from it.
    """
    policies = list(policies)
    if not policies:
        raise ValueError("save_sarsa_policies needs at least one SarsaPolicy, got 0")
    first = policies[0]
    for i, p in enumerate(policies):
        if not isinstance(p, SarsaPolicy):
            raise TypeError(f"policy {i} is a {type(p).__name__}, not a SarsaPolicy")
        c, c0 = p.coder, first.coder
        same = (p.env_id == first.env_id and p.weights.shape == first.weights.shape
                and np.array_equal(c.low, c0.low) and np.array_equal(c.high, c0.high)
                and np.array_equal(c.tiles_per_dim, c0.tiles_per_dim) and np.array_equal(c.offsets, c0.offsets)
                and c.hash_size == c0.hash_size)
        if not same:
            raise ValueError(f"policy {i} has another environment, tile coder or weight shape than policy 0; "
                             "save them in separate files")
    c = first.coder
    np.savez_compressed(path, format=np.array(SARSA_FORMAT), env_id=np.array(first.env_id),
                        weights=np.stack([p.weights for p in policies]), low=c.low, high=c.high,
                        n_tilings=np.array(c.n_tilings), tiles_per_dim=c.tiles_per_dim, offsets=c.offsets,
                        hash_size=np.array(-1 if c.hash_size is None else c.hash_size))


def load_sarsa_policies(path) -> list:
    """The greedy policies written by :func:`save_sarsa_policies`, as :class:`SarsaPolicy` objects.

    Raises
    ------
    FileNotFoundError
        If there is no file at ``path``.
    ValueError
        If the file is not one of :func:`save_sarsa_policies` (another kind of file, a
        damaged or truncated one, or arrays that do not fit each other); the message
        names the file, what was expected and what was found.
    """
    import zipfile
    import zlib
    from pathlib import Path

    from .._validate import check_file_kind

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no saved SARSA policies at {path}")
    expected = "a numpy .npz archive written by cartpole_course.rl.sarsa.save_sarsa_policies"
    check_file_kind(path, expected, ("a numpy .npz archive",), what="SARSA policy file")
    try:
        with np.load(path, allow_pickle=False) as f:
            arrays = {k: f[k] for k in f.files}
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError) as exc:
        raise ValueError(f"SARSA policy file {path}: expected {expected}, but found a damaged archive "
                         f"({type(exc).__name__}: {exc})") from None
    if "format" not in arrays or str(arrays["format"]) != SARSA_FORMAT:
        found = f"format {str(arrays['format'])!r}" if "format" in arrays else f"the arrays {sorted(arrays)}"
        raise ValueError(f"{path} is not a SARSA policy file of format {SARSA_FORMAT} "
                         f"(written by cartpole_course.rl.sarsa.save_sarsa_policies): found {found}")
    missing = sorted({"env_id", "weights", "low", "high", "n_tilings", "tiles_per_dim", "offsets",
                      "hash_size"} - set(arrays))
    if missing:
        raise ValueError(f"SARSA policy file {path}: expected the arrays of save_sarsa_policies, "
                         f"but {missing} are missing")
    weights = arrays["weights"]
    try:
        hash_size, env_id = int(arrays["hash_size"]), str(arrays["env_id"])
        coder = TileCoder(arrays["low"], arrays["high"], int(arrays["n_tilings"]), arrays["tiles_per_dim"],
                          arrays["offsets"], None if hash_size < 0 else hash_size)
        if weights.ndim != 3:
            raise ValueError(f"weights must have shape (P, n_actions, n_features), got shape {weights.shape}")
        return [SarsaPolicy(w, coder, env_id) for w in weights]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"SARSA policy file {path}: its arrays do not fit each other: {exc}") from None


# ---------------------------------------------------------------- result
@dataclass
class SarsaResult:
    """A training run: the learning curve, the final weights and their greedy policy."""

    config: SarsaConfig
    episode_lengths: np.ndarray
    """Steps of each training episode, shape (episodes,)."""
    episode_returns: np.ndarray
    """Undiscounted return of each training episode, shape (episodes,)."""
    terminated: np.ndarray
    """Whether each episode reached a terminal state (False: truncated), shape (episodes,)."""
    weights: np.ndarray
    """Final weights, shape (n_actions, n_features)."""
    snapshots: dict = field(default_factory=dict)
    """episode -> copy of the weights after it (``config.snapshots``)."""
    env_steps: int = 0
    seconds: float = 0.0

    @property
    def policy(self) -> SarsaPolicy:
        """The greedy policy of the final weights."""
        return SarsaPolicy(self.weights, self.config.tile_coder(), self.config.env_id)


# ------------------------------------------------------------------ loop
def train(config: SarsaConfig | None = None, **overrides) -> SarsaResult:
    """Train n-step SARSA for one run; ``train(alpha=0.2, seed=3)`` overrides the config's fields."""
    cfg = replace(config or SarsaConfig(), **overrides)
    spec = cfg.environment
    env = spec.make()
    coder = cfg.tile_coder()
    n_actions = int(env.action_space.n)
    w = np.full((n_actions, coder.n_features), cfg.initial_value / cfg.n_tilings)
    rng = np.random.default_rng((cfg.seed, 1))
    n, gamma, limit = cfg.n, cfg.gamma, cfg.max_episode_steps
    bootstrap_truncated = cfg.truncation == "bootstrap"
    add = np.add.at if cfg.hash_size is not None else None  # hashed tiles of one state may share a slot

    def tiles(obs):
        return coder.indices(spec.features(obs[None]))[0]

    def choose(idx, eps):
        return int(epsilon_greedy(action_values(w, idx)[None], eps, rng.random((1, 2)))[0])

    lengths, returns, ended, snapshots = [], [], [], {}
    step, env_steps = cfg.alpha / cfg.n_tilings, 0  # the step size, multiplied by alpha_decay (alpha_decay_per)
    per_update = cfg.alpha_decay if cfg.alpha_decay_per == "update" else 1.0
    per_episode = cfg.alpha_decay if cfg.alpha_decay_per == "episode" else 1.0
    start = time.perf_counter()
    for episode in range(cfg.episodes):
        eps = cfg.epsilon_at(episode)
        obs, _ = env.reset(seed=cfg.seed if episode == 0 else None)
        S = [tiles(obs)]  # S[t]: active tiles of S_t
        A = [choose(S[0], eps)]
        R = [0.0]  # R[t]: reward of the step into S_t (R[0] unused)
        T, t, truncated = math.inf, 0, False
        while True:
            if t < T:
                # 1. act, observe R_{t+1} and S_{t+1}, choose A_{t+1}
                obs, r, terminated, _, _ = env.step(A[t])
                R.append(float(r))
                S.append(tiles(obs))
                truncated = not terminated and limit is not None and t + 1 >= limit
                if terminated or truncated:
                    T = t + 1
                if not terminated and not (truncated and not bootstrap_truncated):
                    A.append(choose(S[t + 1], eps))
            # 2. update the pair of n steps ago towards its n-step return
            tau = t - n + 1
            if tau >= 0:
                end = min(tau + n, T)
                boot = None
                if tau + n < T or (truncated and bootstrap_truncated):
                    boot = w[A[end], S[end]].sum()
                G = nstep_return(R[tau + 1:end + 1], gamma, boot)
                delta = G - w[A[tau], S[tau]].sum()
                if add is None:
                    w[A[tau], S[tau]] += step * delta
                else:
                    add(w[A[tau]], S[tau], step * delta)
                step *= per_update
            if tau == T - 1:
                break
            t += 1
        step *= per_episode
        env_steps += T
        lengths.append(T)
        returns.append(sum(R[1:]))
        ended.append(not truncated)
        if episode + 1 in cfg.snapshots:
            snapshots[episode + 1] = w.copy()
    env.close()
    return SarsaResult(cfg, np.array(lengths, dtype=np.int64), np.array(returns), np.array(ended), w, snapshots,
                       env_steps, time.perf_counter() - start)
