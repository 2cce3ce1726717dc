r"""The one contestant protocol: every controller and learned policy seen as a batched policy.

A contestant of Part IV decides, for a batch of states, the force on the cart:

.. code-block:: text

    contestant.reset(n_episodes)                       # before a batch of episodes
    forces = contestant.decide(states, u, active)      # at every step
    states : (M, E, 4) float64   the states [x, x_dot, theta, theta_dot] it observes
    u      : (E,) float64        this step's common uniform number of each episode
    active : (M, E) bool         which episodes are still running
    forces : (M, E) float64      newtons, before the actuator's limit

``M`` is the number of *members*: 1 for a controller, S for a learned method
trained with S seeds (each seed is a member, and all meet the same episodes).
Two adaptors turn the course's objects into contestants:

* :class:`ForcePolicy` wraps a batched force policy ``fn(states (..., 4)) ->
  forces (...)`` (an LQR gain, an MPC controller, energy shaping, an LQR-tree);
* :class:`ActionPolicy` wraps discrete-action policies (networks with
  ``probabilities(obs)``, objects with ``act(obs)``) with the force table and
  the observation of their *home task*, the :class:`~cartpole_course.CartPoleTask`
  they were trained on: observations are built exactly as in training
  (:meth:`CartPoleTask.observe`), actions are sampled by inverse CDF from the
  same uniform numbers as :func:`cartpole_course.rl.evaluate_policies` draws
  (:func:`cartpole_course.rl.sample_actions`), or taken greedily.

:class:`Contestant` adds what the leader table reports beside the
measurements: where the contestant comes from and what it needed before it
could act (:class:`Needs`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["ActionPolicy", "Contestant", "ForcePolicy", "GainsPolicy", "Needs", "NotLanded"]


class NotLanded(RuntimeError):
    """A contestant's chapter (its module or its stored results) is not in this checkout yet."""


@dataclass(frozen=True)
class Needs:
    """What a contestant needed before it could act.

    Attributes
    ----------
    model : bool
        It used the equations of motion (the simulator's model).
    derivatives : bool
        It used their derivatives (a linearisation A, B).
    env_steps : float or None
        Environment steps of training, per member (None: no training).
    train_seconds : float or None
        Wall time of training per member (s), as stored with the study.
    design_seconds : float or None
        Wall time of computing it from the model (s), measured here.
    note : str
        Anything else (the training task, the stored study).
    """

    model: bool
    derivatives: bool
    env_steps: float | None = None
    train_seconds: float | None = None
    design_seconds: float | None = None
    note: str = ""


def _batch(states):
    s = np.asarray(states, dtype=np.float64)
    if s.ndim != 3 or s.shape[-1] != 4:
        raise ValueError(f"states must have shape (M, E, 4) = (members, episodes, 4), got shape {s.shape}")
    return s


class ForcePolicy:
    """A batched force policy as a contestant's decision rule (one member).

    Parameters
    ----------
    fn : callable
        ``fn(states (n, 4)) -> forces (n,)`` (N); the course's controllers take any
        leading shape.
    per_state : bool
        The policy is expensive per state (one QP per state, a search): call it
        only on the episodes still running (the others get force 0).
    stateful : bool
        ``fn`` keeps memory between steps (the search decides once per macro):
        it has a ``reset(n_episodes)`` method and is called as ``fn(states (E, 4),
        active (E,))`` on every episode at every step, in order.
    """

    kind = "force"
    stochastic = False

    def __init__(self, fn, per_state: bool = False, stateful: bool = False):
        if not callable(fn):
            raise TypeError(f"fn must be callable (states -> forces), got {type(fn).__name__}")
        if stateful and not callable(getattr(fn, "reset", None)):
            raise TypeError(f"a stateful fn must have a reset(n_episodes) method; this {type(fn).__name__} has none")
        self.fn, self.per_state, self.stateful = fn, bool(per_state), bool(stateful)
        self.members = 1

    def reset(self, n_episodes: int) -> None:
        if self.stateful:
            self.fn.reset(n_episodes)

    def decide(self, states, u, active) -> np.ndarray:
        s = _batch(states)
        if s.shape[0] != 1:
            raise ValueError(f"a ForcePolicy has 1 member, got states for {s.shape[0]}")
        out = np.zeros(s.shape[:2])
        if self.stateful:
            out[0] = self._forces(self.fn(s[0], active[0]), s.shape[1])
            return out
        if self.per_state:
            rows = np.flatnonzero(active[0])
            if rows.size:
                out[0, rows] = self._forces(self.fn(s[0, rows]), rows.size)
            return out
        out[0] = self._forces(self.fn(s[0]), s.shape[1])
        return out

    @staticmethod
    def _forces(value, n):
        f = np.asarray(value, dtype=np.float64)
        if f.shape not in ((n,), (n, 1)):
            raise ValueError(f"the policy returned forces of shape {f.shape} for {n} states; expected ({n},)")
        return f.reshape(n)


class GainsPolicy:
    r"""Linear state feedback :math:`F = K_m s`, one gain per member (S seeds of a learned linear policy).

    Parameters
    ----------
    gains : array_like, shape (S, 4) or (4,)
        :math:`K` in the course's convention :math:`a = K s` (N per state unit).
    """

    kind = "force"
    stochastic = False
    per_state = stateful = False

    def __init__(self, gains):
        k = np.asarray(gains, dtype=np.float64)
        if k.ndim == 1:
            k = k[None]
        if k.ndim != 2 or k.shape[1] != 4 or not np.all(np.isfinite(k)):
            raise ValueError(f"gains must be finite with shape (S, 4) or (4,), got shape {np.shape(gains)}")
        self.gains, self.members = k, k.shape[0]

    def reset(self, n_episodes: int) -> None:
        pass

    def decide(self, states, u, active) -> np.ndarray:
        s = _batch(states)
        k = self.gains[:, None, :]
        # a fixed order of the sum (as LinearPolicy): the same forces whatever the batch
        return s[..., 0] * k[..., 0] + s[..., 1] * k[..., 1] + s[..., 2] * k[..., 2] + s[..., 3] * k[..., 3]


def _probability_fn(policies):
    """One callable obs (M, E, d) float32 -> probabilities (M, E, k) or actions (M, E), and its kind."""
    import torch

    nets = list(policies)
    torch_nets = all(isinstance(p, torch.nn.Module) and callable(getattr(p, "probabilities", None)) for p in nets)
    if torch_nets and len(nets) > 1 and all(hasattr(p, "weights") and hasattr(p, "spec") for p in nets) \
            and len({repr(p.spec()) for p in nets}) == 1 and type(nets[0]).__name__ == "PolicyNetwork":
        from ..rl.batched import StackedPolicy  # elementwise layers: the same bits as each network alone

        stack = StackedPolicy(nets)

        def fn(obs):
            with torch.no_grad():
                return stack.probabilities(torch.from_numpy(np.ascontiguousarray(obs))).numpy()

        return fn, "probs"
    if torch_nets:
        def fn(obs):
            with torch.no_grad():
                return np.stack([p.probabilities(torch.from_numpy(np.ascontiguousarray(o))).numpy()
                                 for p, o in zip(nets, obs)])

        return fn, "probs"
    if all(callable(getattr(p, "probabilities", None)) for p in nets):
        return (lambda obs: np.stack([np.asarray(p.probabilities(o)) for p, o in zip(nets, obs)])), "probs"
    if all(callable(getattr(p, "act", None)) for p in nets):
        return (lambda obs: np.stack([np.asarray(p.act(o)) for p, o in zip(nets, obs)])), "actions"
    raise TypeError("each policy must have a probabilities(obs) or an act(obs) method")


class ActionPolicy:
    """Discrete-action policies (one per member) on their home task's observation and forces.

    Parameters
    ----------
    policies : policy or sequence of policies
        Networks with ``probabilities(obs (n, d)) -> (n, k)`` (torch or numpy),
        or objects with ``act(obs) -> int actions (n,)``; S of them for S
        trained seeds.
    task : CartPoleTask
        The task they were trained on: its ``observe`` builds their
        observations (state or cos/sin), its ``forces`` give the force of each
        action (N).
    greedy : bool
        Take the most probable action instead of sampling.

    Raises
    ------
    ValueError
        If a policy's ``obs_dim`` or ``n_actions`` does not fit the task
        (the message names both sizes), or the task's observation needs a
        reward's memory (the slide task's one-hot).
    """

    kind = "action"

    def __init__(self, policies, task, greedy: bool = False):
        from ..system.task import CartPoleTask

        if not isinstance(task, CartPoleTask):
            raise TypeError(f"task must be a CartPoleTask (the policies' training task), got {type(task).__name__}")
        if hasattr(policies, "probabilities") or hasattr(policies, "act"):
            policies = [policies]
        self.policies = list(policies)
        if not self.policies:
            raise ValueError("ActionPolicy needs at least one policy, got 0")
        if task.reward.n_extra_obs:
            raise ValueError(f"the task's reward {task.reward.name!r} adds {task.reward.n_extra_obs} values to "
                             "the observation from its memory; contestants observe the state only")
        for i, p in enumerate(self.policies):
            want = getattr(p, "obs_dim", None)
            if want is not None and int(want) != task.obs_dim:
                raise ValueError(f"policy {i} expects observations of size {int(want)}, but its task "
                                 f"({task.observation!r} observation) gives size {task.obs_dim}")
            k = getattr(p, "n_actions", None)
            if k is not None and int(k) != task.n_actions:
                raise ValueError(f"policy {i} has {int(k)} actions but its task has {task.n_actions} forces "
                                 f"{task.forces}")
        self.task, self.greedy = task, bool(greedy)
        self.forces = np.asarray(task.forces, dtype=np.float64)
        self.members = len(self.policies)
        self.stochastic = not self.greedy
        self.per_state, self.stateful = False, False
        self._fn, self._kind = _probability_fn(self.policies)

    def reset(self, n_episodes: int) -> None:
        pass

    def observe(self, states) -> np.ndarray:
        """Observations of states (M, E, 4): the home task's float32 (M, E, obs_dim)."""
        s = _batch(states)
        M, E = s.shape[:2]
        return self.task.observe(s.reshape(M * E, 4), None).reshape(M, E, -1)

    def actions(self, states, u) -> np.ndarray:
        """Integer actions (M, E): inverse-CDF samples from ``u`` (E,), or the most probable one."""
        from ..rl import sample_actions

        out = np.asarray(self._fn(self.observe(states)))
        M, E = np.shape(states)[:2]
        if self._kind == "actions":
            return out.astype(np.int64).reshape(M, E)
        if out.shape != (M, E, self.forces.size):
            raise ValueError(f"the policies returned probabilities of shape {out.shape}; expected "
                             f"({M}, {E}, {self.forces.size})")
        return out.argmax(-1) if self.greedy else sample_actions(out, np.asarray(u)[None, :])

    def decide(self, states, u, active) -> np.ndarray:
        return self.forces[self.actions(states, u)]


@dataclass
class Contestant:
    """One row of the leader table: a decision rule and where it comes from.

    Attributes
    ----------
    name : str
    family : {"model-based", "learned", "floor", "analysis"}
        "analysis" marks a control experiment made for this chapter (an LQR
        whose force is rounded to discrete actions), not a chapter's contestant.
    policy : ForcePolicy or ActionPolicy
    needs : Needs
    source : str
        The algorithm file, relative to the package (``"control/lqr.py"``).
    chapter : str
        The label of the chapter it comes from.
    note : str
    ideal_actuator : bool
        Ignore the plant's force limit (the LQR as designed, a reference row).
    """

    name: str
    family: str
    policy: object
    needs: Needs
    source: str
    chapter: str
    note: str = ""
    ideal_actuator: bool = False
    extra: dict = field(default_factory=dict)

    @property
    def members(self) -> int:
        return self.policy.members

    @property
    def stochastic(self) -> bool:
        return bool(getattr(self.policy, "stochastic", False))

    def reset(self, n_episodes: int) -> None:
        self.policy.reset(n_episodes)

    def decide(self, states, u, active) -> np.ndarray:
        """Forces (M, E) for states (M, E, 4); see the module's description of the protocol."""
        return self.policy.decide(states, u, active)
