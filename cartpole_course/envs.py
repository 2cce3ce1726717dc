"""A Gymnasium environment on the course's physics.

Importing this module registers ``"cartpole_course/CartPole-v1"``::

    import gymnasium as gym
    import cartpole_course  # registers the environment
    env = gym.make("cartpole_course/CartPole-v1")

With the defaults it is Gymnasium's ``CartPole-v1`` exactly: for the same seed
and actions it returns the same float32 observations, rewards, terminations and
truncations (the tests check this bit for bit). Everything a later chapter may
change is a constructor argument, so nobody has to copy the class: the action
set (``forces``), the reward, the termination rule, the episode length, the
physical parameters and the observation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import gymnasium
import numpy as np
from gymnasium import logger, spaces
from gymnasium.envs.classic_control import utils as _gym_utils

from ._validate import as_state, check_params
from .params import CartPoleParams
from .physics import _step

__all__ = ["CartPoleEnv", "ENV_ID", "gymnasium_reward", "gymnasium_termination"]

#: The id under which :class:`CartPoleEnv` is registered with Gymnasium.
ENV_ID = "cartpole_course/CartPole-v1"


def gymnasium_reward(state, action, next_state, terminated) -> float:
    """Gymnasium's default reward: +1 for every step, the terminating one included.

    Parameters
    ----------
    state, next_state : ndarray, shape (4,)
        The state before and after the step (float64, not the float32 observation).
    action : int
        Index of the action taken.
    terminated : bool
        Whether ``next_state`` ends the episode.

    Returns
    -------
    float
    """
    return 1.0


def gymnasium_termination(params: CartPoleParams = CartPoleParams()):
    """Gymnasium's termination rule: \\|x\\| > ``x_threshold`` or \\|θ\\| > ``theta_threshold``.

    Parameters
    ----------
    params : CartPoleParams
        Gives the thresholds ``x_threshold`` (m) and ``theta_threshold`` (rad).

    Returns
    -------
    callable
        ``terminated(next_state) -> bool`` for a state of shape (4,).
    """
    check_params(params)
    xt, tt = params.x_threshold, params.theta_threshold

    def terminated(state) -> bool:
        x, theta = state[0], state[2]
        # Gymnasium's comparisons, in its order.
        return bool(x < -xt or x > xt or theta < -tt or theta > tt)

    return terminated


def _as_params(params) -> CartPoleParams:
    if isinstance(params, Mapping):
        return CartPoleParams(**params)  # errors name the field
    return check_params(params)


def _as_forces(forces, params: CartPoleParams) -> tuple:
    if forces is None:
        return (-params.force_mag, params.force_mag)
    try:
        arr = np.asarray(forces, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"forces must be a sequence of numbers (N), got {forces!r}") from exc
    if arr.ndim != 1 or arr.shape[0] == 0:
        raise ValueError(
            f"forces must be a non-empty 1-d sequence of forces (N), one per action, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"forces must be finite, got {forces!r}")
    return tuple(float(f) for f in arr)


def _check_callable(fn, name, signature):
    if fn is not None and not callable(fn):
        raise TypeError(f"{name} must be callable {signature} or None, got {type(fn).__name__}")


class CartPoleEnv(gymnasium.Env):
    """Gymnasium's cart-pole on :func:`cartpole_course.step`, configurable.

    Parameters
    ----------
    params : CartPoleParams or mapping, optional
        Physics, time step, thresholds and integrator (``"rk4"`` too). A mapping
        of overrides (``{"integrator": "semi-implicit"}``) is handy through
        ``gymnasium.make(ENV_ID, params={...})``.
    forces : sequence of float, optional
        The force (N) of each discrete action; default ``(-force_mag, +force_mag)``
        (Gymnasium's 0 = left, 1 = right). For example ``(-10, 0, 10)``.
    reward_fn : callable, optional
        ``reward_fn(state, action, next_state, terminated) -> float`` with float64
        states of shape (4,). Default :func:`gymnasium_reward`.
    termination_fn : callable, optional
        ``termination_fn(next_state) -> bool``. Default
        :func:`gymnasium_termination` with ``params``' thresholds.
    max_episode_steps : int, optional
        Truncate after this many steps *inside* the environment, for direct
        construction. Through ``gymnasium.make`` use its own
        ``max_episode_steps`` argument (the registered default is 500).
    observation_fn : callable, optional
        ``observation_fn(state) -> observation`` replaces the float32 copy of the
        state (for example to append features); needs ``observation_space``.
    observation_space : gymnasium.spaces.Space, optional
        The space of ``observation_fn``'s outputs.
    reset_bounds : (float, float)
        Each state component starts uniform in this interval (Gymnasium's
        ``(-0.05, 0.05)``); ``reset(options={"low": ..., "high": ...})`` overrides it.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"`` draws a 600 x 400 frame with matplotlib (no pygame).

    Notes
    -----
    As in Gymnasium, stepping after termination is undefined behaviour: it warns
    once and gives reward 0.0 (whatever ``reward_fn``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        params=None,
        forces=None,
        reward_fn=None,
        termination_fn=None,
        max_episode_steps=None,
        observation_fn=None,
        observation_space=None,
        reset_bounds=(-0.05, 0.05),
        render_mode=None,
    ):
        self.params = CartPoleParams() if params is None else _as_params(params)
        self.forces = _as_forces(forces, self.params)
        _check_callable(reward_fn, "reward_fn", "(state, action, next_state, terminated) -> float")
        _check_callable(termination_fn, "termination_fn", "(next_state) -> bool")
        _check_callable(observation_fn, "observation_fn", "(state) -> observation")
        self.reward_fn = gymnasium_reward if reward_fn is None else reward_fn
        self.termination_fn = (
            gymnasium_termination(self.params) if termination_fn is None else termination_fn
        )
        if max_episode_steps is not None:
            if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, (int, np.integer)):
                raise TypeError(f"max_episode_steps must be an integer or None, got {max_episode_steps!r}")
            if max_episode_steps < 1:
                raise ValueError(f"max_episode_steps must be >= 1, got {max_episode_steps}")
            max_episode_steps = int(max_episode_steps)
        self.max_episode_steps = max_episode_steps
        try:
            low, high = (float(b) for b in reset_bounds)
        except (TypeError, ValueError):
            raise TypeError(f"reset_bounds must be a pair of numbers (low, high), got {reset_bounds!r}") from None
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ValueError(f"reset_bounds must be finite (low, high) with low < high, got {reset_bounds!r}")
        self.reset_bounds = (float(low), float(high))
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.render_mode = render_mode

        self.action_space = spaces.Discrete(len(self.forces))
        if observation_fn is None:
            if observation_space is not None:
                raise ValueError("observation_space is only used with observation_fn")
            p = self.params
            # As Gymnasium: twice the thresholds, so a failing state is still inside.
            high_obs = np.array(
                [p.x_threshold * 2, np.inf, p.theta_threshold * 2, np.inf], dtype=np.float32
            )
            self.observation_space = spaces.Box(-high_obs, high_obs, dtype=np.float32)
        else:
            if not isinstance(observation_space, spaces.Space):
                raise TypeError(
                    "observation_fn needs observation_space, a gymnasium.spaces.Space, "
                    f"got {type(observation_space).__name__}"
                )
            self.observation_space = observation_space
        self.observation_fn = observation_fn

        self.state = None
        self.elapsed_steps = 0
        self.steps_beyond_terminated = None
        self._figure = None

    # ----------------------------------------------------------------- API
    def _observation(self):
        if self.observation_fn is None:
            return np.array(self.state, dtype=np.float32)
        return self.observation_fn(self.state.copy())

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        low, high = _gym_utils.maybe_parse_reset_bounds(options, *self.reset_bounds)
        self.state = self.np_random.uniform(low=low, high=high, size=(4,))
        self.elapsed_steps = 0
        self.steps_beyond_terminated = None
        return self._observation(), {}

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(
                f"action must be an integer in [0, {self.action_space.n}), got {action!r} "
                f"({type(action).__name__})"
            )
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        a = int(action)
        state = self.state
        next_state = _step(state, self.forces[a], self.params)
        self.state = next_state
        terminated = bool(self.termination_fn(next_state))

        if self.steps_beyond_terminated is None:
            if terminated:
                self.steps_beyond_terminated = 0
            reward = self.reward_fn(state, a, next_state, terminated)
            try:
                reward = float(reward)
            except (TypeError, ValueError) as exc:
                raise TypeError(f"reward_fn must return a number, got {type(reward).__name__}") from exc
            if not math.isfinite(reward):
                raise ValueError(f"reward_fn returned a non-finite reward {reward!r}")
        else:
            if self.steps_beyond_terminated == 0:
                logger.warn(
                    "You are calling 'step()' even though this environment has already "
                    "returned terminated = True. You should always call 'reset()' once you "
                    "receive 'terminated = True' -- any further steps are undefined behavior."
                )
            self.steps_beyond_terminated += 1
            reward = 0.0

        self.elapsed_steps += 1
        truncated = self.max_episode_steps is not None and self.elapsed_steps >= self.max_episode_steps
        return self._observation(), reward, terminated, truncated, {}

    def set_state(self, state) -> None:
        """Put the environment in a given state (for experiments and tests).

        Parameters
        ----------
        state : array_like, shape (4,)
            ``[x (m), x_dot (m/s), theta (rad), theta_dot (rad/s)]``.
        """
        s = as_state(state)
        if s.shape != (4,):
            raise ValueError(f"state must have shape (4,), got shape {s.shape}")
        self.state = s.copy()
        self.steps_beyond_terminated = None

    # --------------------------------------------------------------- render
    def render(self):
        if self.render_mode is None:
            logger.warn(
                "You are calling render() without a render mode; create the environment "
                f'with render_mode="rgb_array", e.g. gymnasium.make("{ENV_ID}", render_mode="rgb_array")'
            )
            return None
        from .plotting import _agg_figure, _CartPoleDrawing

        if self._figure is None:
            fig = _agg_figure((6.0, 4.0), 100)  # 600 x 400 pixels, as Gymnasium
            self._figure = (fig, _CartPoleDrawing(fig.add_subplot(), self.params))
        fig, drawing = self._figure
        state = np.zeros(4) if self.state is None else self.state
        drawing.update(state)
        fig.canvas.draw()
        return np.array(fig.canvas.buffer_rgba())[..., :3]

    def close(self):
        self._figure = None


if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="cartpole_course.envs:CartPoleEnv",
        max_episode_steps=500,
        reward_threshold=475.0,
    )
