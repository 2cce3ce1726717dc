"""Many cart-poles in lockstep: a batched, seeded, Gymnasium 1.x vector environment.

:class:`CartPoleVecEnv` steps N environments as one (N, 4) array through the
course's one physics (:func:`cartpole_course.step`'s inner loop). With one
environment it is ``gymnasium.make("cartpole_course/CartPole-v1")`` exactly: the
same float32 observations, rewards, terminations and truncations for the same
seed and actions (``tests/test_rl_vecenv.py`` checks it bit for bit). Each
environment has its own random stream, so N environments seeded ``s, s+1, ...``
are N single environments seeded the same, side by side.

:func:`run_episodes` plays a given number of episodes, one per environment, and
collects their lengths and returns (and, if asked, their states).
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from ..params import CartPoleParams
from ..physics import _step
from .rewards import Reward, as_reward, default_reward

__all__ = ["CartPoleVecEnv", "EpisodeBatch", "UniformStreams", "run_episodes", "spawn_seeds"]

AUTORESET_MODES = ("next_step", "disabled")


def spawn_seeds(seed, n: int) -> list[int]:
    """``n`` independent integer seeds derived from ``seed`` (numpy's ``SeedSequence``).

    Parameters
    ----------
    seed : int or sequence of int
        Entropy for :class:`numpy.random.SeedSequence`.
    n : int
        How many seeds.

    Returns
    -------
    list of int
        Each in [0, 2**32), usable as a Gymnasium reset seed.
    """
    return [int(v) for v in np.random.SeedSequence(seed).generate_state(n)]


class UniformStreams:
    """Independent streams of uniform [0, 1) doubles, read in blocks.

    Stream ``i`` belongs to ``generators[i]``; reading ``k`` numbers from it gives
    exactly what ``k`` successive ``generators[i].random()`` calls would (numpy
    fills arrays with the same doubles, in order), but a batch of streams is
    read with one fancy index instead of one Python call per stream.

    Parameters
    ----------
    generators : sequence of numpy.random.Generator
    block : int
        Numbers fetched from a generator at a time.
    """

    def __init__(self, generators, block: int = 256):
        self.generators = list(generators)
        self.block = int(block)
        n = len(self.generators)
        self._buf = np.empty((n, self.block))
        for i, g in enumerate(self.generators):
            self._buf[i] = g.random(self.block)
        self._flat = self._buf.reshape(-1)  # a view: refills show through
        self._offsets = np.arange(self.block)
        self._ptr = np.zeros(n, dtype=np.int64)

    def __len__(self):
        return len(self.generators)

    def draw(self, idx, k: int = 1) -> np.ndarray:
        """The next ``k`` numbers of each stream in ``idx`` (distinct indices), shape (len(idx), k)."""
        idx = np.asarray(idx, dtype=np.int64)
        if k > self.block:
            raise ValueError(f"cannot draw k={k} numbers at once from blocks of {self.block}")
        ptr = self._ptr[idx]
        if idx.size and ptr.max() > self.block - k:
            for j in np.flatnonzero(ptr > self.block - k):  # refill (rare), keeping the unread tail
                i = idx[j]
                tail = self._buf[i, ptr[j]:].copy()
                self._buf[i, : tail.size] = tail
                self._buf[i, tail.size:] = self.generators[i].random(self.block - tail.size)
                ptr[j] = 0
        out = self._flat.take((idx * self.block + ptr)[:, None] + self._offsets[:k])
        self._ptr[idx] = ptr + k
        return out


def _check_num_envs(num_envs):
    if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
        raise TypeError(f"num_envs must be an integer, got {num_envs!r}")
    if num_envs < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    return int(num_envs)


def _check_steps(value, name):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if value < 1:
        raise ValueError(f"{name} must be >= 1, got {value}")
    return int(value)


class CartPoleVecEnv(gymnasium.vector.VectorEnv):
    """N cart-poles stepped together on the course's physics.

    Parameters
    ----------
    num_envs : int
        Number of environments N, >= 1.
    params : CartPoleParams, optional
        Physics, thresholds and integrator (default: Gymnasium's ``CartPole-v1``).
    forces : sequence of float, optional
        Force (N) of each discrete action; default ``(-force_mag, +force_mag)``.
    reward : str, Reward or callable, optional
        A name from :data:`~cartpole_course.rl.REWARDS`, a
        :class:`~cartpole_course.rl.Reward` (for parameters:
        ``get_reward("balance", x0=-1.0)``) or ``fn(state, action, next_state)``.
        Default ``"default"`` (+1 a step).
    max_episode_steps : int
        Truncate an episode after this many steps (default 500, as ``CartPole-v1``).
    reset_bounds : (float, float)
        Each state component starts uniform in this interval.
    autoreset_mode : {"next_step", "disabled"}
        ``"next_step"`` (Gymnasium 1.x's default): the step *after* an episode ends
        resets that environment and returns its first observation, with reward
        0.0 and ``terminated = truncated = False``; the action given for it is
        ignored. ``"disabled"``: a finished environment stays where it ended
        (its state is no longer advanced) and keeps returning its last
        observation, reward 0.0 and its final ``terminated``/``truncated`` flags
        until ``reset(options={"reset_mask": mask})`` or ``reset()``.

    Notes
    -----
    Differences from Gymnasium's ``CartPoleVectorEnv``: rewards are float64 (those
    of the single environment; Gymnasium's vector env gives float32), every
    environment has its own random stream (Gymnasium's draws all resets from one
    generator), and ``info`` is always empty. ``reset(seed=s)`` seeds environment
    i with ``s + i``, as :class:`gymnasium.vector.SyncVectorEnv` does;
    ``reset(seed=[s0, s1, ...])`` gives each its own seed.

    Attributes
    ----------
    state : ndarray, shape (N, 4)
        The float64 states (read-only use; see :meth:`set_state`).
    memory : ndarray or None
        The reward's per-environment memory (the slide task's checkpoint index).
    """

    def __init__(
        self,
        num_envs,
        params=None,
        forces=None,
        reward=None,
        max_episode_steps=500,
        reset_bounds=(-0.05, 0.05),
        autoreset_mode="next_step",
    ):
        self.num_envs = _check_num_envs(num_envs)
        self.params = CartPoleParams() if params is None else params
        if not isinstance(self.params, CartPoleParams):
            raise TypeError(f"params must be a CartPoleParams or None, got {type(params).__name__}")
        if forces is None:
            forces = (-self.params.force_mag, self.params.force_mag)
        f = np.asarray(forces, dtype=np.float64)
        if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)):
            raise ValueError(f"forces must be a non-empty 1-d sequence of finite forces (N), got {forces!r}")
        self.forces = f
        self.reward = as_reward(reward)
        self._plus_one = self.reward.fn is default_reward and type(self.reward) is Reward
        self.max_episode_steps = _check_steps(max_episode_steps, "max_episode_steps")
        low, high = (float(b) for b in reset_bounds)
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ValueError(f"reset_bounds must be finite (low, high) with low < high, got {reset_bounds!r}")
        self.reset_bounds = (low, high)
        if autoreset_mode not in AUTORESET_MODES:
            raise ValueError(f"autoreset_mode must be one of {AUTORESET_MODES}, got {autoreset_mode!r}")
        self.autoreset_mode = autoreset_mode
        self.metadata = {
            "autoreset_mode": AutoresetMode.NEXT_STEP if autoreset_mode == "next_step" else AutoresetMode.DISABLED
        }
        self.render_mode = None

        p = self.params
        k = self.reward.n_extra_obs
        high_obs = np.array([p.x_threshold * 2, np.inf, p.theta_threshold * 2, np.inf] + [1.0] * k,
                            dtype=np.float32)
        low_obs = np.concatenate([-high_obs[:4], np.zeros(k, dtype=np.float32)])
        self.single_observation_space = spaces.Box(low_obs, high_obs, dtype=np.float32)
        self.single_action_space = spaces.Discrete(f.size)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.obs_dim = 4 + k

        self.state = None
        self.memory = None
        self.steps = np.zeros(self.num_envs, dtype=np.int64)
        self._done = np.zeros(self.num_envs, dtype=bool)
        self._terminated = np.zeros(self.num_envs, dtype=bool)
        self._truncated = np.zeros(self.num_envs, dtype=bool)
        self._any_done = False
        self._streams = None
        self._bounds = self.reset_bounds

    # --------------------------------------------------------------- helpers
    def _seeds(self, seed):
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            return [int(seed) + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(
                f"seed must be an int or one seed per environment ({self.num_envs}), got {len(seeds)} seeds"
            )
        return [int(s) for s in seeds]

    def _fresh_states(self, idx):
        low, high = self._bounds
        # numpy's Generator.uniform(low, high) is low + (high - low) * random(): same bits
        return low + (high - low) * self._streams.draw(idx, 4)

    def _observe(self):
        if self.obs_dim == 4:
            return self.state.astype(np.float32)
        obs = np.empty((self.num_envs, self.obs_dim), dtype=np.float32)
        obs[:, :4] = self.state
        obs[:, 4:] = self.reward.extras(self.memory)
        return obs

    def _reset_memory(self, idx):
        if self.memory is not None:
            self.memory[idx] = self.reward.reset(len(idx))

    # ------------------------------------------------------------------- API
    def reset(self, *, seed=None, options=None):
        """Reset every environment (or those in ``options["reset_mask"]``).

        Parameters
        ----------
        seed : int or sequence of int, optional
            ``s`` seeds environment i with ``s + i``; a sequence gives one seed per
            environment. Without a seed each environment continues its own stream
            (a first reset without a seed takes fresh entropy, as Gymnasium).
        options : dict, optional
            ``"low"``, ``"high"``: reset bounds for this reset and the autoresets
            that follow it (a reset without them goes back to ``reset_bounds``, as
            the single environment does); ``"reset_mask"``: bool array (N,), reset
            only these environments (the others keep going).

        Returns
        -------
        obs : ndarray, shape (N, obs_dim), float32
        info : dict
        """
        options = {} if options is None else dict(options)
        mask = options.pop("reset_mask", None)
        low = float(options.pop("low", self.reset_bounds[0]))
        high = float(options.pop("high", self.reset_bounds[1]))
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}; known: 'low', 'high', 'reset_mask'")
        if not low < high:
            raise ValueError(f"reset options need low < high, got low={low}, high={high}")
        self._bounds = (low, high)  # also for the autoresets that follow, until the next reset()
        if seed is not None or self._streams is None:
            gens = [seeding.np_random(s)[0] for s in self._seeds(seed)]
            if mask is not None and self._streams is not None:
                raise ValueError("reset with a seed resets every environment; do not pass reset_mask with it")
            # big blocks make refills (a Python call per stream) rare; cap the buffer at ~16 MB
            self._streams = UniformStreams(gens, block=int(np.clip(2**21 // self.num_envs, 64, 1024)))
            mask = None
        if mask is None:
            idx = np.arange(self.num_envs)
            self.state = self._fresh_states(idx)
            self.memory = self.reward.reset(self.num_envs)
        else:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != bool:
                raise ValueError(
                    f"reset_mask must be a bool array of shape ({self.num_envs},), got {mask.dtype} {mask.shape}"
                )
            if self.state is None:
                raise RuntimeError("the first reset() must reset every environment")
            idx = np.flatnonzero(mask)
            self.state[idx] = self._fresh_states(idx)
            self._reset_memory(idx)
        self.steps[idx] = 0
        self._done[idx] = False
        self._terminated[idx] = False
        self._truncated[idx] = False
        self._any_done = bool(self._done.any())
        return self._observe(), {}

    def step(self, actions):
        """Advance every environment one step.

        Parameters
        ----------
        actions : array_like of int, shape (N,)
            An action index in ``[0, len(forces))`` per environment.

        Returns
        -------
        obs : ndarray, shape (N, obs_dim), float32
        reward : ndarray, shape (N,), float64
        terminated, truncated : ndarray, shape (N,), bool
        info : dict (empty)
        """
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(actions)
        if a.shape != (self.num_envs,) or a.dtype.kind not in "iu":
            raise ValueError(
                f"actions must be an integer array of shape ({self.num_envs},), "
                f"got {a.dtype} array of shape {a.shape}"
            )
        # one reduction: seen as unsigned, a negative index is huge
        if a.size and a.view(a.dtype.str.replace("i", "u")).max() >= self.forces.size:
            raise ValueError(f"actions must be in [0, {self.forces.size}), got values in [{a.min()}, {a.max()}]")
        state = self.state
        next_state = _step(state, self.forces.take(a), self.params)
        p = self.params
        terminated = (np.abs(next_state[:, 0]) > p.x_threshold) | (np.abs(next_state[:, 2]) > p.theta_threshold)
        if self._plus_one:  # Gymnasium's reward, without the call
            reward, memory = np.ones(self.num_envs), None
        else:
            reward, memory = self.reward.step(state, a, next_state, self.memory)
            if np.shape(reward) != (self.num_envs,):
                reward = np.broadcast_to(reward, (self.num_envs,)).astype(np.float64)
        steps = self.steps + 1
        if self._any_done:
            done = self._done
            idx = done.nonzero()[0]
            if self.autoreset_mode == "next_step":
                next_state[idx] = self._fresh_states(idx)
                steps[idx] = 0  # so truncated is False too
                terminated[idx] = False
            else:  # disabled: finished environments stay as they ended
                next_state[idx] = state[idx]
                steps[idx] = self.steps[idx]
                terminated[idx] = self._terminated[idx]
            reward = np.where(done, 0.0, reward)  # a new array: never write into the reward's own
            if memory is not None:
                memory = memory.copy()
                disabled = self.autoreset_mode == "disabled"
                memory[idx] = self.memory[idx] if disabled else self.reward.reset(idx.size)
        truncated = steps >= self.max_episode_steps
        if self._any_done and self.autoreset_mode == "disabled":
            truncated[idx] = self._truncated[idx]
        self.state, self.memory, self.steps = next_state, memory, steps
        self._terminated, self._truncated = terminated, truncated
        self._done = terminated | truncated
        self._any_done = bool(self._done.any())
        return self._observe(), reward, terminated, truncated, {}

    def set_state(self, state, mask=None) -> None:
        """Put the environments (or those in ``mask``) in given states (experiments, tests).

        Parameters
        ----------
        state : array_like, shape (N, 4) or (4,)
            ``[x (m), x_dot (m/s), theta (rad), theta_dot (rad/s)]``.
        mask : bool array, shape (N,), optional
        """
        s = np.asarray(state, dtype=np.float64)
        if s.shape not in ((4,), (self.num_envs, 4)):
            raise ValueError(f"state must have shape (4,) or ({self.num_envs}, 4), got {s.shape}")
        if self.state is None:
            raise RuntimeError("call reset() before set_state()")
        m = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        self.state[m] = s if s.ndim == 1 else s[m]

    def close(self, **kwargs):
        pass


class EpisodeBatch:
    """What :func:`run_episodes` returns: one episode per row.

    Attributes
    ----------
    lengths : ndarray, shape (E,), int
        Steps of each episode.
    returns : ndarray, shape (E,)
        Undiscounted sum of rewards.
    terminated : ndarray, shape (E,), bool
        True if the episode failed (fell or left the track), False if truncated.
    max_speed : ndarray, shape (E,)
        Largest \\|x_dot\\| (m/s) reached during each episode.
    states : ndarray, shape (E, T + 1, 4) or None
        The float64 states, initial state first; rows of shorter episodes end
        with NaN. Only with ``record_states=True``.
    rewards : ndarray, shape (E, T) or None
        Per-step rewards (0 after the end); only with ``record_states=True``.
    """

    def __init__(self, lengths, returns, terminated, max_speed, states=None, rewards=None):
        self.lengths, self.returns, self.terminated = lengths, returns, terminated
        self.max_speed, self.states, self.rewards = max_speed, states, rewards

    def __repr__(self):
        return (f"EpisodeBatch({self.lengths.size} episodes, mean length {self.lengths.mean():.2f}, "
                f"mean return {self.returns.mean():.2f})")


def run_episodes(act, n_episodes, seed, *, max_episode_steps=500, reward=None, params=None,
                 forces=None, record_states=False) -> EpisodeBatch:
    """Play ``n_episodes`` episodes at once, one per environment, with a policy.

    Parameters
    ----------
    act : callable
        ``act(obs) -> actions``: obs float32 (E, obs_dim) -> int array (E,).
        Called once per step for every environment (finished ones included;
        their actions are ignored).
    n_episodes : int
    seed : int or sequence of int
        Episode i starts from ``reset(seed=seed + i)`` of the single environment
        (or ``seed[i]`` for a sequence).
    max_episode_steps : int
    reward, params, forces
        As :class:`CartPoleVecEnv`.
    record_states : bool
        Keep every state and reward (memory E x T x 4 doubles).

    Returns
    -------
    EpisodeBatch
    """
    n = _check_num_envs(n_episodes)
    env = CartPoleVecEnv(n, params=params, forces=forces, reward=reward,
                         max_episode_steps=max_episode_steps, autoreset_mode="disabled")
    obs, _ = env.reset(seed=seed)
    lengths = np.zeros(n, dtype=np.int64)
    returns = np.zeros(n)
    max_speed = np.abs(env.state[:, 1])
    states = rewards = None
    if record_states:
        T = env.max_episode_steps
        states = np.full((n, T + 1, 4), np.nan)
        states[:, 0] = env.state
        rewards = np.zeros((n, T))
    active = np.ones(n, dtype=bool)
    while active.any():
        obs, r, term, trunc, _ = env.step(np.asarray(act(obs)))
        returns += r
        lengths += active
        max_speed = np.where(active, np.maximum(max_speed, np.abs(env.state[:, 1])), max_speed)
        if record_states:
            t = env.steps
            idx = np.flatnonzero(active)
            states[idx, t[idx]] = env.state[idx]
            rewards[idx, t[idx] - 1] = r[idx]
        active = ~(term | trunc)
    return EpisodeBatch(lengths, returns, env._terminated.copy(), max_speed, states, rewards)
