"""Many cart-poles in lockstep: a batched, seeded, Gymnasium 1.x vector environment.

:class:`CartPoleVecEnv` steps N environments as one (N, 4) array through the
course's one physics (:func:`cartpole_course.step`'s inner loop). With one
environment it is ``gymnasium.make("cartpole_course/CartPole-v1")`` exactly: the
same float32 observations, rewards, terminations and truncations for the same
seed and actions (``tests/test_rl_vecenv.py`` checks it bit for bit). Each
environment has its own random stream, so N environments seeded ``s, s+1, ...``
are N single environments seeded the same, side by side.

:class:`EpisodeBatch` holds a set of finished episodes (what the one evaluator,
:func:`cartpole_course.rl.evaluate_policies`, gives for each policy).
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from .._validate import integer, positive_int
from ..system.task import make_task
from ..system.rewards import Reward, default_reward

__all__ = ["CartPoleVecEnv", "EpisodeBatch", "UniformStreams", "spawn_seeds"]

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
        for i, g in enumerate(self.generators):
            if not isinstance(g, np.random.Generator):
                raise TypeError(f"generators[{i}] must be a numpy.random.Generator, got {type(g).__name__}")
        self.block = positive_int(block, "block")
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
    """The number of environments: a TypeError for a non-integer, a ValueError below 1."""
    return integer(num_envs, "num_envs", 1, type_error=TypeError)


class CartPoleVecEnv(gymnasium.vector.VectorEnv):
    """N cart-poles of one task stepped together on the course's physics.

    ``gymnasium.make_vec("cartpole_course/CartPole-v1", num_envs=N)`` returns one
    (its ``vector_entry_point``), with the same keywords as ``gymnasium.make``.

    Parameters
    ----------
    num_envs : int
        Number of environments N, >= 1.
    task : CartPoleTask, optional
        The episode's description (default: Gymnasium's ``CartPole-v1``, 500 steps).
    autoreset_mode : {"next_step", "disabled"}
        ``"next_step"`` (Gymnasium 1.x's default): the step *after* an episode ends
        resets that environment and returns its first observation, with reward
        0.0 and ``terminated = truncated = False``; the action given for it is
        ignored. ``"disabled"``: a finished environment stays where it ended
        (its state is no longer advanced) and keeps returning its last
        observation, reward 0.0 and its final ``terminated``/``truncated`` flags
        until ``reset(options={"reset_mask": mask})`` or ``reset()``.
    **task_kwargs
        Fields of :class:`~cartpole_course.task.CartPoleTask` (``params``,
        ``forces``, ``reward``, ``reward_kwargs``, ``x_limit``, ``theta_limit``,
        ``max_episode_steps``, ``reset_bounds``, ``observation``), applied to ``task``.

    Notes
    -----
    Differences from Gymnasium's ``CartPoleVectorEnv``: rewards are float64 (those
    of the single environment; Gymnasium's vector env gives float32), every
    environment has its own random stream (Gymnasium's draws all resets from one
    generator), and ``info`` is always empty. ``reset(seed=s)`` seeds environment
    i with ``s + i``, as :class:`gymnasium.vector.SyncVectorEnv` does;
    ``reset(seed=[s0, s1, ...])`` gives each its own seed. So N environments
    seeded ``s`` step exactly as ``SyncVectorEnv`` over N single environments.

    Attributes
    ----------
    state : ndarray, shape (N, 4)
        The float64 states (read-only use; see :meth:`set_state`).
    memory : ndarray or None
        The reward's per-environment memory (the slide task's checkpoint index).
    """

    def __init__(self, num_envs, task=None, autoreset_mode="next_step", **task_kwargs):
        self.num_envs = _check_num_envs(num_envs)
        self.task = make_task(task, **task_kwargs)
        self.params = self.task.params
        self.forces = np.asarray(self.task.forces)
        self.reward = self.task.reward
        self.max_episode_steps = self.task.max_episode_steps
        self._plus_one = self.reward.fn is default_reward and type(self.reward) is Reward
        if autoreset_mode not in AUTORESET_MODES:
            raise ValueError(f"autoreset_mode must be one of {AUTORESET_MODES}, got {autoreset_mode!r}")
        self.autoreset_mode = autoreset_mode
        self.metadata = {
            "autoreset_mode": AutoresetMode.NEXT_STEP if autoreset_mode == "next_step" else AutoresetMode.DISABLED
        }
        self.render_mode = None
        self.single_observation_space = self.task.observation_space()
        self.single_action_space = self.task.action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.obs_dim = self.task.obs_dim

        self.state = None
        self.memory = None
        self.steps = np.zeros(self.num_envs, dtype=np.int64)
        self._done = np.zeros(self.num_envs, dtype=bool)
        self._terminated = np.zeros(self.num_envs, dtype=bool)
        self._truncated = np.zeros(self.num_envs, dtype=bool)
        self._any_done = False
        self._streams = None
        self._bounds = self.task.reset_bounds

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
        # numpy's Generator.uniform(low, high) is low + (high - low) * random(): same bits
        return self.task.initial_states(self._streams.draw(idx, 4), *self._bounds)

    def _observe(self):
        return self.task.observe(self.state, self.memory)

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
            that follow it (a reset without them goes back to the task's
            ``reset_bounds``, as the single environment does); ``"reset_mask"``:
            bool array (N,), reset only these environments (the others keep going).

        Returns
        -------
        obs : ndarray, shape (N, obs_dim), float32
        info : dict
        """
        options = {} if options is None else dict(options)
        mask = options.pop("reset_mask", None)
        if "low" in options or "high" in options:
            low, high = float(options.pop("low", -0.05)), float(options.pop("high", 0.05))
            if not low < high:
                raise ValueError(f"reset options need low < high, got low={low}, high={high}")
            self._bounds = (low, high)  # also for the autoresets that follow, until the next reset()
        else:
            self._bounds = self.task.reset_bounds
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}; known: 'low', 'high', 'reset_mask'")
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
            An action index in ``[0, n_actions)`` per environment.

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
        task = self.task
        state = self.state
        next_state = task.next_states(state, a)
        terminated = task.terminated(next_state)
        if self._plus_one:  # Gymnasium's reward, without the call
            reward, memory = np.ones(self.num_envs), None
        else:
            reward, memory = task.rewards(state, a, next_state, self.memory)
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
        limit = self.max_episode_steps
        truncated = steps >= limit if limit is not None else np.zeros(self.num_envs, dtype=bool)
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
    """A set of finished episodes, one per row (one policy's part of an :class:`~cartpole_course.rl.Evaluation`).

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
