r"""Many independent episodes of one environment stepped as numpy arrays ("lanes").

The batched SARSA trainer (:mod:`cartpole_course.rl.sarsa_batched`) runs R
independent training runs side by side; run ``r`` owns lane ``r`` of a
:class:`Lanes` object, with its own random stream. Three environments:

* :class:`MountainCarLanes`, a port of Gymnasium's ``MountainCar-v0``
  dynamics (Moore 1990; Sutton and Barto 2018, section 10.1);
* :class:`AcrobotLanes`, a port of Gymnasium's ``Acrobot-v1`` (Sutton 1996;
  the "book" dynamics, RK4 over 0.2 s);
* :class:`CartPoleLanes`, the course's cart-pole task on its one physics
  (:class:`~cartpole_course.task.CartPoleTask`).

Each port repeats its Gymnasium environment's arithmetic operation for
operation, so it returns the same float32 observations, rewards and
terminations as ``gymnasium.make(env_id)`` step for step and bit for bit
(``tests/test_rl_lanes.py`` checks it over thousands of random steps). Two
details make that work: numpy's scalar ``x ** 2`` calls ``pow``, which is not
always ``x * x``, so the Acrobot port squares with :func:`numpy.float_power`;
and every reset draws its uniform numbers exactly as the single environment's
``np_random.uniform`` does.

Lane ``r`` is seeded like ``env.reset(seed=seeds[r])`` at its first reset;
later resets continue its stream, like ``env.reset()``. The lanes know nothing
of step limits: the trainer truncates.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium.utils import seeding

from ..system.task import CartPoleTask
from .vecenv import UniformStreams

__all__ = ["AcrobotLanes", "CartPoleLanes", "Lanes", "MountainCarLanes"]


class Lanes:
    """R episodes of one environment, stepped together; each lane has its own seeded stream.

    Parameters
    ----------
    seeds : sequence of int
        Lane r's stream is ``gymnasium.utils.seeding.np_random(seeds[r])``, the
        generator of ``env.reset(seed=seeds[r])``.

    Attributes
    ----------
    n_lanes, obs_dim, n_actions : int
    """

    obs_dim: int
    n_actions: int
    state_dim: int

    def __init__(self, seeds):
        seeds = [int(s) for s in seeds]
        if not seeds:
            raise ValueError("Lanes needs at least one seed")
        self.n_lanes = len(seeds)
        self._streams = UniformStreams([seeding.np_random(s)[0] for s in seeds], block=64)
        self.state = np.zeros((self.n_lanes, self.state_dim))

    def reset(self, lanes) -> np.ndarray:
        """Start new episodes in ``lanes`` (int array); their float32 observations, shape (len(lanes), obs_dim)."""
        lanes = np.asarray(lanes, dtype=np.int64)
        self.state[lanes] = self._initial(self._streams.draw(lanes, self._draws))
        return self._observe(self.state[lanes])

    def step(self, lanes, actions):
        """One step in ``lanes`` with integer ``actions``: ``(obs float32, rewards float64, terminated bool)``."""
        lanes = np.asarray(lanes, dtype=np.int64)
        new, reward, terminated = self._step(self.state[lanes], np.asarray(actions, dtype=np.int64))
        self.state[lanes] = new
        return self._observe(new), reward, terminated


class MountainCarLanes(Lanes):
    r"""Gymnasium's ``MountainCar-v0`` dynamics: position and velocity, actions 0 left, 1 none, 2 right.

    .. math::

        v \leftarrow \operatorname{clip}(v + (a - 1)\, 0.001 - 0.0025 \cos 3x,\; \pm 0.07), \qquad
        x \leftarrow \operatorname{clip}(x + v,\; [-1.2, 0.6]),

    with :math:`v = 0` when the car hits the left wall; reward −1 per step; the
    episode terminates at :math:`x \ge 0.5`. Starts at rest, :math:`x` uniform
    in [−0.6, −0.4).
    """

    obs_dim, n_actions, state_dim = 2, 3, 2
    _draws = 1
    force, gravity, max_speed = 0.001, 0.0025, 0.07
    min_position, max_position, goal_position = -1.2, 0.6, 0.5

    def _initial(self, u):
        out = np.zeros((u.shape[0], 2))
        out[:, 0] = -0.6 + (-0.4 - -0.6) * u[:, 0]  # np_random.uniform(low=-0.6, high=-0.4)
        return out

    def _observe(self, state):
        return state.astype(np.float32)

    def _step(self, state, actions):
        position, velocity = state[:, 0].copy(), state[:, 1].copy()
        velocity += (actions - 1) * self.force + np.cos(3 * position) * (-self.gravity)
        velocity = np.clip(velocity, -self.max_speed, self.max_speed)
        position += velocity
        position = np.clip(position, self.min_position, self.max_position)
        velocity[(position == self.min_position) & (velocity < 0)] = 0.0
        terminated = (position >= self.goal_position) & (velocity >= 0.0)  # goal_velocity = 0
        return np.stack([position, velocity], axis=1), np.full(state.shape[0], -1.0), terminated


def _sq(x):
    # numpy's scalar x ** 2 (what Gymnasium's Acrobot computes) is C pow, not always x * x
    return np.float_power(x, 2.0)


class AcrobotLanes(Lanes):
    r"""Gymnasium's ``Acrobot-v1`` ("book" dynamics, RK4 over dt = 0.2 s): torques −1, 0, +1.

    The state is ``[theta1, theta2, dtheta1, dtheta2]``; the observation
    ``[cos theta1, sin theta1, cos theta2, sin theta2, dtheta1, dtheta2]``;
    reward −1 per step and 0 on the step that ends the episode, when the tip
    rises above the pivot by one link: :math:`-\cos\theta_1 - \cos(\theta_1 +
    \theta_2) > 1`.
    """

    obs_dim, n_actions, state_dim = 6, 3, 4
    _draws = 4
    dt = 0.2
    torques = np.array([-1.0, 0.0, 1.0])
    max_vel_1, max_vel_2 = 4 * math.pi, 9 * math.pi

    def _initial(self, u):
        # np_random.uniform(low=-0.1, high=0.1, size=(4,)).astype(np.float32)
        return (-0.1 + (0.1 - -0.1) * u).astype(np.float32).astype(np.float64)

    def _observe(self, s):
        return np.stack([np.cos(s[:, 0]), np.sin(s[:, 0]), np.cos(s[:, 1]), np.sin(s[:, 1]), s[:, 2], s[:, 3]],
                        axis=1).astype(np.float32)

    @staticmethod
    def _dsdt(y):
        # Gymnasium's AcrobotEnv._dsdt, operation for operation, on a column per lane
        m1 = m2 = l1 = 1.0
        lc1 = lc2 = 0.5
        I1 = I2 = 1.0
        g = 9.8
        a = y[:, 4]
        theta1, theta2, dtheta1, dtheta2 = y[:, 0], y[:, 1], y[:, 2], y[:, 3]
        d1 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * np.cos(theta2)) + I1 + I2
        d2 = m2 * (lc2**2 + l1 * lc2 * np.cos(theta2)) + I2
        phi2 = m2 * lc2 * g * np.cos(theta1 + theta2 - math.pi / 2.0)
        phi1 = (-m2 * l1 * lc2 * _sq(dtheta2) * np.sin(theta2)
                - 2 * m2 * l1 * lc2 * dtheta2 * dtheta1 * np.sin(theta2)
                + (m1 * lc1 + m2 * l1) * g * np.cos(theta1 - math.pi / 2)
                + phi2)
        ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * _sq(dtheta1) * np.sin(theta2) - phi2) / (
            m2 * lc2**2 + I2 - _sq(d2) / d1)
        ddtheta1 = -(d2 * ddtheta2 + phi1) / d1
        return np.stack([dtheta1, dtheta2, ddtheta1, ddtheta2, np.zeros_like(a)], axis=1)

    @staticmethod
    def _wrap(x, m, M):
        diff = M - m
        x = x.copy()
        while (x > M).any():
            x = np.where(x > M, x - diff, x)
        while (x < m).any():
            x = np.where(x < m, x + diff, x)
        return x

    def _step(self, s, actions):
        y0 = np.concatenate([s, self.torques[actions][:, None]], axis=1)
        dt = self.dt - 0  # rk4(self._dsdt, s_augmented, [0, self.dt])
        dt2 = dt / 2.0
        k1 = self._dsdt(y0)
        k2 = self._dsdt(y0 + dt2 * k1)
        k3 = self._dsdt(y0 + dt2 * k2)
        k4 = self._dsdt(y0 + dt * k3)
        ns = (y0 + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4))[:, :4]
        ns[:, 0] = self._wrap(ns[:, 0], -math.pi, math.pi)
        ns[:, 1] = self._wrap(ns[:, 1], -math.pi, math.pi)
        ns[:, 2] = np.minimum(np.maximum(ns[:, 2], -self.max_vel_1), self.max_vel_1)
        ns[:, 3] = np.minimum(np.maximum(ns[:, 3], -self.max_vel_2), self.max_vel_2)
        terminated = -np.cos(ns[:, 0]) - np.cos(ns[:, 1] + ns[:, 0]) > 1.0
        return ns, np.where(terminated, 0.0, -1.0), terminated


class CartPoleLanes(Lanes):
    """The course's cart-pole task (default: Gymnasium's ``CartPole-v1``) on :mod:`cartpole_course.physics`.

    Parameters
    ----------
    seeds : sequence of int
    task : CartPoleTask, optional
        Its physics, forces, reward, termination, reset bounds and observation;
        its step limit is ignored (the trainer truncates). A reward with memory
        (the slide task) is not supported.
    """

    state_dim = 4
    _draws = 4

    def __init__(self, seeds, task: CartPoleTask | None = None):
        if task is not None and not isinstance(task, CartPoleTask):
            raise TypeError(f"task must be a CartPoleTask or None, got {type(task).__name__}")
        self.task = CartPoleTask() if task is None else task
        if self.task.reward.n_extra_obs or self.task.reward.reset(1) is not None:
            raise ValueError("CartPoleLanes supports rewards without memory only")
        self.obs_dim, self.n_actions = self.task.obs_dim, self.task.n_actions
        super().__init__(seeds)

    def _initial(self, u):
        return self.task.initial_states(u)

    def _observe(self, state):
        return self.task.observe(state, None)

    def _step(self, state, actions):
        new = self.task.next_states(state, actions)
        reward, _ = self.task.rewards(state, actions, new, None)
        return new, np.asarray(reward, dtype=np.float64).reshape(-1), self.task.terminated(new)
