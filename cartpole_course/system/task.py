r"""What an episode of the cart-pole is: one task description for every environment.

A :class:`CartPoleTask` says everything that makes one episode: the physics
(:class:`~cartpole_course.CartPoleParams`), the force of each discrete action,
the reward, when an episode terminates, when it is truncated, where it starts
and what the agent observes. The single Gymnasium environment
(:class:`cartpole_course.envs.CartPoleEnv`) and the vector environment
(:class:`cartpole_course.rl.CartPoleVecEnv`) are two views of the same task:
both call the batched methods below, so they cannot drift apart.

>>> task = CartPoleTask()                           # Gymnasium's CartPole-v1
>>> blog = CartPoleTask(params=CartPoleParams.blog(), forces=(-10, 0, 10),
...                     x_limit=4.8, theta_limit=math.inf, observation="cos_sin")

Every field can also be given by keyword to ``gymnasium.make`` and
``gymnasium.make_vec`` (:func:`make_task` turns the keywords into a task).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace

import numpy as np
from gymnasium import spaces

from .._validate import check_params, integer, positive_real
from ..params import CartPoleParams
from .physics import step_unchecked
from .rewards import as_reward, get_reward

__all__ = ["OBSERVATIONS", "CartPoleTask", "make_task"]

#: What the agent can observe: the state itself, or the angle replaced by its cosine and sine.
OBSERVATIONS = ("state", "cos_sin")


def _limit(value, name):
    """None, or a limit > 0 as a float: a TypeError for a non-number, a ValueError for one <= 0 or NaN."""
    if value is None:
        return None
    return positive_real(value, name, allow=(math.inf,), type_error=TypeError,
                         note="math.inf: no limit, None: the params' threshold")


def _bounds(value):
    try:
        low, high = value
        low = np.asarray(low, dtype=np.float64)
        high = np.asarray(high, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"reset_bounds must be a pair (low, high) of numbers or of 4-vectors, got {value!r}") from None
    for b in (low, high):
        if b.shape not in ((), (4,)):
            raise ValueError(f"reset_bounds: low and high must be numbers or have shape (4,), got shape {b.shape}")
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low < high)):
        raise ValueError(f"reset_bounds must be finite (low, high) with low < high, got {value!r}")
    as_tuple = (lambda b: float(b) if b.ndim == 0 else tuple(float(v) for v in b))
    return as_tuple(low), as_tuple(high)


def _forces(forces, params):
    if forces is None:
        return (-params.force_mag, params.force_mag)
    try:
        arr = np.asarray(forces, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"forces must be a sequence of numbers (N), got {forces!r}") from None
    if arr.ndim != 1 or arr.shape[0] == 0:
        raise ValueError(f"forces must be a non-empty 1-d sequence of forces (N), one per action, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"forces must be finite, got {forces!r}")
    return tuple(float(f) for f in arr)


@dataclass(frozen=True)
class CartPoleTask:
    """One cart-pole task: physics, actions, reward, termination, length, start and observation.

    Parameters
    ----------
    params : CartPoleParams or mapping
        Physics, time step and integrator; a mapping of overrides
        (``{"length": 1.0}``) is accepted. Its thresholds are the default limits.
    forces : sequence of float, optional
        The force (N) of each discrete action. Default ``(-force_mag, +force_mag)``
        (Gymnasium's 0 = push left, 1 = push right).
    reward : str, Reward or callable
        A name of :data:`cartpole_course.rl.REWARDS`, a
        :class:`~cartpole_course.rl.Reward` or ``fn(state, action, next_state)``.
    reward_kwargs : mapping
        Parameters of a named reward, e.g. ``{"x0": -1.0}``.
    x_limit, theta_limit : float, optional
        An episode terminates when \\|x\\| > ``x_limit`` (m) or \\|θ\\| >
        ``theta_limit`` (rad). None: ``params.x_threshold`` /
        ``params.theta_threshold``; ``math.inf``: no limit (the pole may turn over).
    max_episode_steps : int or None
        Truncate after this many steps (None: never).
    reset_bounds : (low, high)
        Each state component starts uniform in [low, high); numbers, or 4-vectors
        for one interval per component. Gymnasium's is ``(-0.05, 0.05)``.
    observation : {"state", "cos_sin"}
        ``"state"``: the float32 state ``[x, x_dot, theta, theta_dot]``;
        ``"cos_sin"``: ``[x, x_dot, cos theta, sin theta, theta_dot]``, continuous
        when the pole turns over. The reward's extras (the slide task's one-hot)
        follow.
    """

    params: CartPoleParams = field(default_factory=CartPoleParams)
    forces: tuple | None = None
    reward: object = "default"
    reward_kwargs: Mapping = field(default_factory=dict)
    x_limit: float | None = None
    theta_limit: float | None = None
    max_episode_steps: int | None = 500
    reset_bounds: tuple = (-0.05, 0.05)
    observation: str = "state"

    def __post_init__(self):
        params = self.params
        if isinstance(params, Mapping):
            params = CartPoleParams(**params)  # errors name the field
        check_params(params)
        set_ = object.__setattr__
        set_(self, "params", params)
        set_(self, "forces", _forces(self.forces, params))
        if not isinstance(self.reward_kwargs, Mapping):
            raise TypeError(f"reward_kwargs must be a mapping, got {type(self.reward_kwargs).__name__}")
        if isinstance(self.reward, str):
            set_(self, "reward", get_reward(self.reward, **self.reward_kwargs))
        else:
            reward = as_reward(self.reward)
            if self.reward_kwargs and dict(self.reward_kwargs) != reward.params:
                raise TypeError("reward_kwargs go with a reward name, not with a Reward object or a callable")
            set_(self, "reward", reward)
        set_(self, "reward_kwargs", dict(self.reward.params))
        xl = _limit(self.x_limit, "x_limit")
        tl = _limit(self.theta_limit, "theta_limit")
        set_(self, "x_limit", params.x_threshold if xl is None else xl)
        set_(self, "theta_limit", params.theta_threshold if tl is None else tl)
        if self.max_episode_steps is not None:
            set_(self, "max_episode_steps", integer(self.max_episode_steps, "max_episode_steps", 1,
                                                    type_error=TypeError, note="None: never truncate"))
        set_(self, "reset_bounds", _bounds(self.reset_bounds))
        if self.observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {OBSERVATIONS}, got {self.observation!r}")

    def replace(self, **changes) -> "CartPoleTask":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    # ------------------------------------------------------------ spaces
    @property
    def n_actions(self) -> int:
        return len(self.forces)

    @property
    def obs_dim(self) -> int:
        """Size of an observation: 4 (or 5 with ``cos_sin``) plus the reward's extras."""
        return (4 if self.observation == "state" else 5) + self.reward.n_extra_obs

    def observation_space(self) -> spaces.Box:
        """The float32 Box of one observation (twice the limits, as Gymnasium, so a failing state is inside)."""
        xl, tl = 2 * self.x_limit, 2 * self.theta_limit
        if self.observation == "state":
            high = [xl, np.inf, tl, np.inf]
            low = [-v for v in high]
        else:
            high = [xl, np.inf, 1.0, 1.0, np.inf]
            low = [-v for v in high]
        k = self.reward.n_extra_obs
        return spaces.Box(np.array(low + [0.0] * k, dtype=np.float32), np.array(high + [1.0] * k, dtype=np.float32),
                          dtype=np.float32)

    def action_space(self) -> spaces.Discrete:
        return spaces.Discrete(self.n_actions)

    # ---------------------------------------------------- batched pieces
    def initial_states(self, uniforms, low=None, high=None) -> np.ndarray:
        """States of fresh episodes from uniform [0, 1) numbers, shape (N, 4).

        ``low + (high - low) * u``, the numbers ``numpy.random.Generator.uniform``
        produces (so the single environment's ``np_random.uniform`` and this agree).
        """
        lo, hi = self.reset_bounds if low is None else (low, high)
        lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        return lo + (hi - lo) * uniforms

    def next_states(self, states, actions) -> np.ndarray:
        """One step of the physics for a batch: states (N, 4), integer actions (N,)."""
        return step_unchecked(states, np.take(self.forces, actions), self.params)

    def terminated(self, states) -> np.ndarray:
        """Whether each state ends its episode, shape (N,) bool: \\|x\\| > x_limit or \\|θ\\| > theta_limit."""
        out = np.abs(states[..., 0]) > self.x_limit
        if self.theta_limit != math.inf:
            out |= np.abs(states[..., 2]) > self.theta_limit
        return out

    def rewards(self, states, actions, next_states, memory):
        """``(reward (N,) float64, new memory)`` of a batch of transitions (the reward's own memory)."""
        return self.reward.step(states, actions, next_states, memory)

    def observe(self, states, memory) -> np.ndarray:
        """The float32 observations of a batch of states, shape (N, obs_dim)."""
        k = self.reward.n_extra_obs
        if self.observation == "state" and k == 0:
            return states.astype(np.float32)
        n = states.shape[0]
        obs = np.empty((n, self.obs_dim), dtype=np.float32)
        if self.observation == "state":
            obs[:, :4] = states
        else:
            obs[:, 0:2] = states[:, 0:2]
            obs[:, 2] = np.cos(states[:, 2])
            obs[:, 3] = np.sin(states[:, 2])
            obs[:, 4] = states[:, 3]
        if k:
            obs[:, -k:] = self.reward.extras(memory)
        return obs

    def describe(self) -> dict:
        """The task as plain values (for results files and error messages)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["params"] = {f.name: getattr(self.params, f.name) for f in fields(self.params)}
        out["reward"] = self.reward.name
        out["reward_kwargs"] = dict(self.reward.params)
        return out


#: The keywords of :class:`CartPoleTask`, which ``gymnasium.make``/``make_vec`` pass through.
TASK_FIELDS = tuple(f.name for f in fields(CartPoleTask))


def make_task(task=None, **kwargs) -> CartPoleTask:
    """A :class:`CartPoleTask` from a task, from keywords, or from a task with some fields changed.

    Raises
    ------
    TypeError
        For a keyword that is not a field of the task (the message lists them).
    """
    unknown = sorted(set(kwargs) - set(TASK_FIELDS))
    if unknown:
        raise TypeError(f"unknown task keywords {unknown}; a CartPoleTask takes {list(TASK_FIELDS)}")
    if task is None:
        return CartPoleTask(**kwargs)
    if not isinstance(task, CartPoleTask):
        raise TypeError(f"task must be a CartPoleTask or None, got {type(task).__name__}")
    return replace(task, **kwargs) if kwargs else task
