r"""The one episode loop of the course: many episodes of a task at once, to the end.

:func:`run_episodes` plays N episodes of a :class:`~cartpole_course.task.CartPoleTask`
side by side, one call of the physics per step for the whole batch: it steps,
pays the reward, ends the episodes the task terminates or truncates, counts
their lengths and returns, and records the states if asked. Everything that
tests a policy on the cart-pole goes through it:

* :func:`cartpole_course.rl.evaluate_policies`, the evaluator of every trained
  policy (and through it :func:`cartpole_course.rl.cross_entropy.linear_rollouts`);
* :meth:`cartpole_course.control.quadratic_task.QuadraticTask.rollouts`, the
  linear feedback of the LQR learners on the quadratic cost.

A *controller* is what the loop asks for the next actions: a callable
``controller(t, states, memory)`` of the step index ``t``, the float64 states
(N, 4) (a finished episode's state is held where it ended) and the reward's
memory (None for most rewards), returning either

* integer actions (N,), indices into ``task.forces`` (a discrete policy), or
* float forces (N,) in newtons (a continuous policy).

Two linear controllers are here: :class:`LinearSwitch` (push right where
:math:`w \cdot s + b > 0`) and :class:`LinearFeedback` (:math:`a = K s`, plus
exploration noise).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .physics import step_unchecked
from .rewards import Reward, default_reward
from .task import CartPoleTask

__all__ = ["Episodes", "LinearFeedback", "LinearSwitch", "run_episodes"]


@dataclass
class Episodes:
    """N finished episodes: what :func:`run_episodes` returns.

    Attributes
    ----------
    lengths : ndarray, shape (N,), int64
        Steps played.
    returns : ndarray, shape (N,)
        Sum of the rewards of the steps played, plus ``lost_step_reward`` for
        every step between the end and the horizon.
    terminated : ndarray, shape (N,), bool
        True if the episode failed, False if it was truncated.
    max_speed : ndarray, shape (N,)
        Largest \\|x_dot\\| (m/s) of each episode, its start included.
    states : ndarray, shape (T + 1, N, 4) or None
        With ``record``: the state after each step, the start first (time
        first); a finished episode's state is held where it ended.
    rewards : ndarray, shape (T, N) or None
        With ``record``: the reward of each step, ``lost_step_reward`` after the end.
    """

    lengths: np.ndarray
    returns: np.ndarray
    terminated: np.ndarray
    max_speed: np.ndarray
    states: np.ndarray | None = None
    rewards: np.ndarray | None = None


def run_episodes(task: CartPoleTask, controller, starts, *, rewards=None, lost_step_reward: float = 0.0,
                 record: bool = False) -> Episodes:
    """Play N episodes of ``task`` from ``starts`` with ``controller``, all to their end.

    Parameters
    ----------
    task : CartPoleTask
        The physics, the forces of the actions, the reward, the termination and
        the truncation (``max_episode_steps``; None: episodes end only by failing).
    controller : callable
        ``controller(t, states, memory) -> actions or forces`` (see the module).
    starts : ndarray, shape (N, 4)
        The float64 start of each episode (the loop does not check them).
    rewards : callable, optional
        Instead of the task's reward: ``rewards(states, actions, next_states,
        memory) -> (values (N,), memory)``; ``actions`` are what the controller
        returned (forces for a continuous controller).
    lost_step_reward : float
        The reward of each step between an episode's end and the horizon
        ``task.max_episode_steps`` (0: returns are the rewards of the steps
        played; the quadratic task's failure cost is another).
    record : bool
        Also return the states and rewards of every step (needs ``max_episode_steps``).

    Returns
    -------
    Episodes

    Notes
    -----
    Every episode starts at step 0 and all advance together, so the active ones
    are all at the same step ``t``. A finished episode is no longer advanced
    (its state, memory and flags stay as they ended) and is paid
    ``lost_step_reward`` per step; the controller is still called on the whole
    batch, so that its calls do not depend on which episodes are still playing.
    """
    T = task.max_episode_steps
    if T is None and (record or lost_step_reward != 0.0):
        raise ValueError("record and lost_step_reward need a task with max_episode_steps (the horizon)")
    states = np.array(starts, dtype=np.float64)
    if states.ndim != 2 or states.shape[1] != 4:
        raise ValueError(f"starts must have shape (N, 4), got {states.shape}")
    N = states.shape[0]
    lost = float(lost_step_reward)
    plus_one = rewards is None and task.reward.fn is default_reward and type(task.reward) is Reward
    pay = task.rewards if rewards is None else rewards
    memory = task.reward.reset(N) if rewards is None else None
    n_forces = len(task.forces)

    lengths = np.zeros(N, dtype=np.int64)
    returns = np.zeros(N)
    terminated = np.zeros(N, dtype=bool)
    max_speed = np.abs(states[:, 1])
    active = np.ones(N, dtype=bool)
    if record:
        rec_states = np.empty((T + 1, N, 4))
        rec_rewards = np.empty((T, N))
        rec_states[0] = states
    any_done = False
    t = 0
    while active.any():
        a = np.asarray(controller(t, states, memory))
        if a.shape != (N,):
            raise ValueError(f"the controller returned shape {a.shape} for {N} episodes; expected ({N},)")
        if a.dtype.kind in "iu":
            # one reduction: seen as unsigned, a negative index is huge
            if N and a.view(a.dtype.str.replace("i", "u")).max() >= n_forces:
                raise ValueError(f"actions must be in [0, {n_forces}), got values in [{a.min()}, {a.max()}]")
            nxt = task.next_states(states, a)
        elif a.dtype.kind == "f":
            nxt = step_unchecked(states, a.astype(np.float64, copy=False), task.params)
        else:
            raise TypeError(f"the controller must return integer actions or float forces, got {a.dtype}")
        if any_done:  # finished episodes are no longer advanced
            np.copyto(nxt, states, where=~active[:, None])
        if plus_one:  # Gymnasium's reward, without the call
            r, new_memory = np.ones(N), None
        else:
            r, new_memory = pay(states, a, nxt, memory)
            if np.shape(r) != (N,):
                r = np.broadcast_to(r, (N,)).astype(np.float64)
        if any_done:
            r = np.where(active, r, lost)
            if new_memory is not None and new_memory is not memory:
                new_memory = new_memory.copy()
                done = ~active
                new_memory[done] = memory[done]
        returns += r
        lengths += active
        terminated |= task.terminated(nxt) & active
        np.maximum(max_speed, np.abs(nxt[:, 1]), out=max_speed)
        states, memory = nxt, new_memory
        t += 1
        if record:
            rec_states[t] = states
            rec_rewards[t - 1] = r
        active = ~terminated if T is None or t < T else np.zeros(N, dtype=bool)
        any_done = any_done or not active.all()
    if T is not None and t < T:  # every episode ended before the horizon: the steps left are lost
        if lost != 0.0:
            for _ in range(T - t):
                returns += lost
        if record:
            rec_states[t + 1:] = states
            rec_rewards[t:] = lost
    return Episodes(lengths, returns, terminated, max_speed, rec_states if record else None,
                    rec_rewards if record else None)


# ------------------------------------------------------------ two linear controllers
class LinearSwitch:
    r"""Linear switching (bang-bang) policies: push right (action 1) where :math:`w \cdot s + b > 0`, else left (0).

    A controller of :func:`run_episodes` and a policy of
    :func:`cartpole_course.rl.evaluate_policies` (of the float64 state, not the
    float32 observation; the evaluator stacks several into one call).

    Parameters
    ----------
    theta : array_like, shape (..., 5)
        ``[w_x, w_xdot, w_theta, w_thetadot, b]``; one row per policy,
        broadcast against the states (..., 4).
    """

    n_actions = 2

    def __init__(self, theta):
        self.theta = np.asarray(theta, dtype=np.float64)
        if self.theta.ndim == 0 or self.theta.shape[-1] != 5:
            raise ValueError(f"theta must have shape (..., 5), got {self.theta.shape}")
        self._w, self._b = self.theta[..., :4], self.theta[..., 4]

    @classmethod
    def stack(cls, policies) -> LinearSwitch:
        """P policies of one row each as one, for states of shape (P, E, 4)."""
        return cls(np.stack([p.theta for p in policies])[:, None, :])

    def act_states(self, states) -> np.ndarray:
        """Integer actions (...) for float64 states (..., 4)."""
        return ((states * self._w).sum(axis=-1) + self._b > 0).astype(np.int64)

    def __call__(self, t, states, memory=None) -> np.ndarray:
        return self.act_states(states)

    def __repr__(self):
        return f"LinearSwitch(theta of shape {self.theta.shape})"


class LinearFeedback:
    r"""Linear state feedback, one gain per episode: the force :math:`a = K s` (+ noise), for :func:`run_episodes`.

    The course's sign convention (:func:`cartpole_course.linear_policy`): a
    gain from :math:`u = -Kx` enters as ``-K``. No angle wrapping, no clipping.

    Parameters
    ----------
    gains : array_like, shape (N, 4) or (4,)
        (N per state unit.)
    noise : array_like, shape (T, N), optional
        Added to the force of step t (N): the exploration of a Gaussian policy.
    """

    def __init__(self, gains, noise=None):
        K = np.asarray(gains, dtype=np.float64)
        if K.ndim == 0 or K.shape[-1] != 4:
            raise ValueError(f"gains must have shape (N, 4) or (4,), got {K.shape}")
        self.gains = K
        self.noise = None if noise is None else np.asarray(noise, dtype=np.float64)
        self._k = tuple(np.ascontiguousarray(K[..., i]) for i in range(4))

    def __call__(self, t, states, memory=None) -> np.ndarray:
        k = self._k
        # an explicit sum in a fixed order, not `s @ K`: the same forces row by row whatever the batch
        a = states[:, 0] * k[0] + states[:, 1] * k[1] + states[:, 2] * k[2] + states[:, 3] * k[3]
        return a if self.noise is None else a + self.noise[t]

    def __repr__(self):
        return f"LinearFeedback(gains of shape {self.gains.shape}, noise={self.noise is not None})"
