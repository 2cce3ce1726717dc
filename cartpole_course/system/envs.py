"""A Gymnasium environment on the course's physics.

Importing this module registers ``"cartpole_course/CartPole-v1"``::

    import gymnasium as gym
    import cartpole_course  # registers the environment
    env = gym.make("cartpole_course/CartPole-v1")
    envs = gym.make_vec("cartpole_course/CartPole-v1", num_envs=8)  # a CartPoleVecEnv

With the defaults it is Gymnasium's ``CartPole-v1`` exactly: for the same seed
and actions it returns the same float32 observations, rewards, terminations and
truncations (the tests check this bit for bit). The environment is a view of a
:class:`~cartpole_course.task.CartPoleTask`, the one description of an episode
that the vector environment :class:`~cartpole_course.rl.CartPoleVecEnv` steps
too. Every field of the task is a keyword of ``gymnasium.make`` and
``gymnasium.make_vec``: ``forces``, ``reward`` (and ``reward_kwargs``),
``x_limit``, ``theta_limit``, ``reset_bounds``, ``observation``, ``params``.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import logger
from gymnasium.envs.classic_control import utils as _gym_utils

from .._validate import as_state
from .task import CartPoleTask, make_task

__all__ = ["CartPoleEnv", "ENV_ID"]

#: The id under which :class:`CartPoleEnv` is registered with Gymnasium.
ENV_ID = "cartpole_course/CartPole-v1"


class CartPoleEnv(gymnasium.Env):
    """Gymnasium's cart-pole on :func:`cartpole_course.step`: one environment of a task.

    Parameters
    ----------
    task : CartPoleTask, optional
        The episode's description (default: Gymnasium's ``CartPole-v1``).
    render_mode : {None, "rgb_array"}
        ``"rgb_array"`` draws a 600 x 400 frame with matplotlib (no pygame).
    max_episode_steps : int, optional
        Truncate after this many steps *inside* the environment. The default,
        None, leaves truncation to Gymnasium's ``TimeLimit`` wrapper, which
        ``gymnasium.make`` adds (the registered limit is 500; ``gymnasium.make(ENV_ID,
        max_episode_steps=200)`` changes it).
    **task_kwargs
        Fields of :class:`~cartpole_course.task.CartPoleTask` (``forces``,
        ``reward``, ``reward_kwargs``, ``x_limit``, ``theta_limit``,
        ``reset_bounds``, ``observation``, ``params``), applied to ``task``.

    Notes
    -----
    As in Gymnasium, stepping after termination is undefined behaviour: it warns
    once and gives reward 0.0 (whatever the reward). ``reset(options={"low": l,
    "high": h})`` draws this episode's start from [l, h) instead.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, task=None, render_mode=None, max_episode_steps=None, **task_kwargs):
        self.task = make_task(task, max_episode_steps=max_episode_steps, **task_kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.params = self.task.params
        self.forces = self.task.forces
        self.action_space = self.task.action_space()
        self.observation_space = self.task.observation_space()
        self.state = None
        self.memory = None
        self.elapsed_steps = 0
        self.steps_beyond_terminated = None
        self._figure = None

    @property
    def max_episode_steps(self):
        return self.task.max_episode_steps

    # ----------------------------------------------------------------- API
    def _observation(self):
        return self.task.observe(self.state[None], self.memory)[0]

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if options is not None and ("low" in options or "high" in options):
            low, high = _gym_utils.maybe_parse_reset_bounds(options, -0.05, 0.05)
        else:
            low, high = self.task.reset_bounds
        self.state = self.np_random.uniform(low=low, high=high, size=(4,))
        self.memory = self.task.reward.reset(1)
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
        task = self.task
        a = np.array([int(action)])
        state = self.state[None]
        next_state = task.next_states(state, a)
        terminated = bool(task.terminated(next_state)[0])

        if self.steps_beyond_terminated is None:
            if terminated:
                self.steps_beyond_terminated = 0
            r, self.memory = task.rewards(state, a, next_state, self.memory)  # checked finite by the Reward
            reward = float(np.asarray(r).reshape(-1)[0])
        else:
            if self.steps_beyond_terminated == 0:
                logger.warn(
                    "You are calling 'step()' even though this environment has already "
                    "returned terminated = True. You should always call 'reset()' once you "
                    "receive 'terminated = True' -- any further steps are undefined behavior."
                )
            self.steps_beyond_terminated += 1
            reward = 0.0
        self.state = next_state[0]
        self.elapsed_steps += 1
        limit = task.max_episode_steps
        truncated = limit is not None and self.elapsed_steps >= limit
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
        if self.memory is None:
            self.memory = self.task.reward.reset(1)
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

    def __getstate__(self):
        # a pickled environment (process-based vector envs, cluster back-ends) leaves its figure behind
        state = self.__dict__.copy()
        state["_figure"] = None
        return state


if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="cartpole_course.envs:CartPoleEnv",
        vector_entry_point="cartpole_course.rl.vecenv:CartPoleVecEnv",
        max_episode_steps=500,
        reward_threshold=475.0,
    )
