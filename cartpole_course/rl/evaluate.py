r"""The one evaluator of the course: test any policies on any task, with common random numbers.

Every trainer, study and chapter tests policies with :func:`evaluate_policies`.
Its episodes are keyed on ``(seed, episode)``:

* episode ``e`` starts where ``gymnasium.make(...).reset(seed=seed + e)`` starts;
* when actions are sampled, step ``t`` of episode ``e`` reads the ``t``-th
  uniform number of ``numpy.random.default_rng((seed, e))``, and picks the first
  action whose cumulative probability exceeds it (inverse CDF).

Every policy meets the same episodes and the same random numbers (common random
numbers), so the difference between two policies is not a difference between
their test episodes, and a policy scores exactly the same whether it is tested
alone or with others, in one batch or in chunks, in one process or several.

A policy is anything the course trains or designs:

* an object with a ``probabilities(obs)`` method (a torch module such as
  :class:`~cartpole_course.rl.PolicyNetwork`, or plain numpy), mapping float32
  observations (N, obs_dim) to action probabilities (N, n_actions);
* an object with an ``act(obs)`` method returning integer actions (N,);
* an object with an ``act_states(states)`` method returning integer actions (N,)
  from the float64 *states* (N, 4), not the float32 observations (such as
  :class:`~cartpole_course.system.rollout.LinearSwitch`, the linear switching
  policies of :func:`~cartpole_course.rl.cross_entropy.linear_rollouts`; a class
  with a ``stack(policies)`` classmethod is called once a step for all its policies);
* a plain callable returning either of the two: a float array (N, n_actions) is
  read as probabilities, an integer array (N,) as actions.

Greedy evaluation takes the most probable action (the lowest index on a tie);
a policy that returns actions is deterministic either way.

The task is a :class:`~cartpole_course.task.CartPoleTask` (or its fields as
keywords), run on the course's one episode loop
(:func:`cartpole_course.system.rollout.run_episodes`, which
:meth:`~cartpole_course.control.quadratic_task.QuadraticTask.rollouts` runs too), or a Gymnasium id with
``env_id="MountainCar-v0"`` (any registered discrete-action environment, one
single environment per episode).

:data:`TEST_SEED` is the package's one test seed: far from the training seeds
0, 1, 2, ...
"""

from __future__ import annotations

import numpy as np

from ..system.rollout import run_episodes
from ..system.task import CartPoleTask, make_task
from .nets import StackedPolicy, sample_actions
from .vecenv import CartPoleVecEnv, EpisodeBatch, UniformStreams, _check_num_envs

__all__ = ["TEST_SEED", "Evaluation", "as_policy", "evaluate_policies", "sample_actions"]

#: Test episode ``e`` starts from ``reset(seed=TEST_SEED + e)``: far from the training seeds 0, 1, ...
TEST_SEED = 1_000_000


# ------------------------------------------------------------ the protocol
class _Policy:
    """A policy seen through the protocol: ``kind`` is "probs", "actions" or "auto".

    ``on_states``: it reads the float64 states, not the observations. ``stackable``:
    a key shared by the policies that ``stack`` (a list of the raw policies -> one
    callable on inputs of shape (P, E, d)) calls at once.
    """

    def __init__(self, fn, kind, stackable=None, on_states=False, stack=None):
        self.fn, self.kind, self.stackable, self.on_states, self.stack = fn, kind, stackable, on_states, stack

    def __call__(self, obs):
        return self.fn(obs)


def _torch_probs(module):
    import torch

    def fn(obs):
        with torch.no_grad():
            return module.probabilities(torch.from_numpy(np.ascontiguousarray(obs))).numpy()

    return fn


def as_policy(policy) -> _Policy:
    """The policy as the evaluator calls it (see the module's description of the protocol).

    Raises
    ------
    TypeError
        When ``policy`` has neither ``probabilities`` nor ``act`` and is not callable.
    """
    if isinstance(policy, _Policy):
        return policy
    probs = getattr(policy, "probabilities", None)
    if callable(probs):
        try:
            import torch

            is_torch = isinstance(policy, torch.nn.Module)
        except ImportError:  # pragma: no cover - torch is a dependency of the course
            is_torch = False
        if is_torch:
            stack = policy.spec() if hasattr(policy, "spec") and hasattr(policy, "weights") else None
            return _Policy(_torch_probs(policy), "probs", stackable=stack and ("policy_network", repr(stack)),
                           stack=_stacked)
        return _Policy(probs, "probs")
    act = getattr(policy, "act", None)
    if callable(act):
        return _Policy(act, "actions")
    act_states = getattr(policy, "act_states", None)
    if callable(act_states):
        stack = getattr(type(policy), "stack", None)
        return _Policy(act_states, "actions", on_states=True, stack=stack and (lambda ps: stack(ps).act_states),
                       stackable=stack and ("states", type(policy).__module__, type(policy).__qualname__))
    if callable(policy):
        return _Policy(policy, "auto")
    raise TypeError(
        f"a policy must have a probabilities(obs), act(obs) or act_states(states) method or be callable "
        f"obs -> probabilities or obs -> actions, got {type(policy).__name__}"
    )


def _actions(policy: _Policy, obs, u, greedy, n_actions, index):
    out = np.asarray(policy(obs))
    kind = policy.kind
    if kind == "auto":
        kind = "actions" if out.dtype.kind in "iub" else "probs"
    n = obs.shape[0]
    if kind == "actions":
        if out.shape != (n,) or out.dtype.kind not in "iu":
            raise ValueError(f"policy {index} returned actions of {out.dtype} and shape {out.shape}; "
                             f"expected integers of shape ({n},)")
        if out.size and (out.min() < 0 or out.max() >= n_actions):
            raise ValueError(f"policy {index} returned actions outside [0, {n_actions})")
        return out.astype(np.int64)
    if out.shape != (n, n_actions):
        raise ValueError(f"policy {index} returned probabilities of shape {out.shape}; the task has "
                         f"{n_actions} actions, so expected ({n}, {n_actions})")
    return out.argmax(-1) if greedy else sample_actions(out, u)


def _stacked(policies):
    """One callable for several PolicyNetworks of one architecture: obs (P, E, d) -> probs (P, E, k)."""
    import torch

    stack = StackedPolicy(policies)

    def fn(obs):
        with torch.no_grad():
            return stack.probabilities(torch.from_numpy(np.ascontiguousarray(obs))).numpy()

    return fn


# ------------------------------------------------------------- the result
class Evaluation:
    """P policies × E episodes: what :func:`evaluate_policies` returns.

    Attributes
    ----------
    lengths : ndarray, shape (P, E), int
    returns : ndarray, shape (P, E)
        Undiscounted sums of the task's rewards.
    terminated : ndarray, shape (P, E), bool
        True if the episode failed, False if it was truncated.
    max_speed : ndarray, shape (P, E) or None
        Largest \\|x_dot\\| (m/s) of each cart-pole episode (None for other environments).
    states : ndarray, shape (P, E, T + 1, state_dim) or None
        With ``record_states``: the float64 states (observations for other
        environments), initial first, NaN after the end.
    rewards : ndarray, shape (P, E, T) or None
        With ``record_states``: per-step rewards, 0 after the end.
    seed, greedy
        What the episodes were keyed on, and whether actions were greedy.
    """

    def __init__(self, lengths, returns, terminated, max_speed, states, rewards, seed, greedy):
        self.lengths, self.returns, self.terminated = lengths, returns, terminated
        self.max_speed, self.states, self.rewards = max_speed, states, rewards
        self.seed, self.greedy = seed, greedy

    @property
    def n_policies(self) -> int:
        return self.lengths.shape[0]

    @property
    def n_episodes(self) -> int:
        return self.lengths.shape[1]

    def mean_returns(self) -> np.ndarray:
        """Each policy's mean return, shape (P,)."""
        return self.returns.mean(axis=1)

    def batch(self, p: int = 0) -> EpisodeBatch:
        """Policy ``p``'s episodes as an :class:`~cartpole_course.rl.EpisodeBatch`."""
        pick = (lambda a: None if a is None else a[p])
        return EpisodeBatch(self.lengths[p], self.returns[p], self.terminated[p], pick(self.max_speed),
                            pick(self.states), pick(self.rewards))

    def __repr__(self):
        return (f"Evaluation({self.n_policies} policies x {self.n_episodes} episodes, seed={self.seed}, "
                f"greedy={self.greedy}, mean returns {np.array2string(self.mean_returns(), precision=1)})")


def _concat(parts, seed, greedy):
    def cat(name):
        vals = [getattr(p, name) for p in parts]
        if vals[0] is None:
            return None
        width = max(v.shape[2] for v in vals) if vals[0].ndim > 2 else None
        if width is not None:  # chunks of record_states may stop at different lengths
            fill = np.nan if name == "states" else 0.0
            vals = [np.pad(v, [(0, 0), (0, 0), (0, width - v.shape[2])] + [(0, 0)] * (v.ndim - 3),
                           constant_values=fill) for v in vals]
        return np.concatenate(vals, axis=1)

    return Evaluation(*(cat(k) for k in ("lengths", "returns", "terminated", "max_speed", "states", "rewards")),
                      seed, greedy)


# ------------------------------------------------------------ the runners
def _run_cartpole(policies, groups, episodes, seed, task, greedy, record_states):
    """The episodes of P policies on the one episode loop (:func:`cartpole_course.system.rollout.run_episodes`)."""
    P, E = len(policies), len(episodes)
    if record_states and task.max_episode_steps is None:
        raise ValueError("record_states needs a task with max_episode_steps (the arrays' length)")
    # episode e starts where reset(seed=seed + e) starts, the same start for every policy
    first = CartPoleVecEnv(E, task=task, autoreset_mode="disabled")
    first.reset(seed=[seed + int(e) for e in episodes])
    starts = np.tile(first.state, (P, 1))
    streams = UniformStreams([np.random.default_rng((seed, int(e))) for e in episodes])
    every = np.arange(E)
    on_states = [policies[members[0]].on_states for members, _ in groups]
    observe, read_states = not all(on_states), any(on_states)
    actions = np.zeros((P, E), dtype=np.int64)

    def controller(t, states, memory):
        u = streams.draw(every)[:, 0]  # (E,): step t of episode e, the same for every policy
        o = task.observe(states, memory).reshape(P, E, -1) if observe else None
        s = states.reshape(P, E, 4).copy() if read_states else None  # a copy: the policies cannot move the carts
        for members, fn in groups:
            policy = policies[members[0]]
            x = s if policy.on_states else o
            if fn is None:
                actions[members[0]] = _actions(policy, x[members[0]], u, greedy, task.n_actions, members[0])
                continue
            out = fn(x[members])  # a stack of policies: one call for the group
            if policy.kind == "actions":
                actions[members] = out
            else:
                actions[members] = out.argmax(-1) if greedy else sample_actions(out, u)
        return actions.reshape(-1)

    ep = run_episodes(task, controller, starts, record=record_states)
    shape = (P, E)
    states = rewards = None
    if record_states:
        T = task.max_episode_steps
        states = np.ascontiguousarray(ep.states.transpose(1, 0, 2))  # (P * E, T + 1, 4)
        states[np.arange(T + 1) > ep.lengths[:, None]] = np.nan  # NaN after the end
        states = states.reshape(P, E, T + 1, 4)
        rewards = np.ascontiguousarray(ep.rewards.T).reshape(P, E, T)
    return Evaluation(ep.lengths.reshape(shape), ep.returns.reshape(shape), ep.terminated.reshape(shape),
                      ep.max_speed.reshape(shape), states, rewards, seed, greedy)


def _run_gymnasium(policies, episodes, seed, env_id, env_kwargs, greedy, record_states):
    import gymnasium

    P, E = len(policies), len(episodes)
    envs = [gymnasium.make(env_id, **env_kwargs) for _ in range(P * E)]
    space = envs[0].action_space
    if not isinstance(space, gymnasium.spaces.Discrete):
        raise ValueError(f"evaluate_policies needs discrete actions; {env_id} has {space}")
    n_actions = int(space.n)
    first = [env.reset(seed=seed + int(episodes[i % E]))[0] for i, env in enumerate(envs)]
    obs = np.asarray(first, dtype=np.float32)
    streams = UniformStreams([np.random.default_rng((seed, int(e))) for e in episodes])
    every = np.arange(E)
    lengths = np.zeros(P * E, dtype=np.int64)
    returns = np.zeros(P * E)
    terminated = np.zeros(P * E, dtype=bool)
    trace_obs, trace_rew = [obs.astype(np.float64)], []
    active = np.ones(P * E, dtype=bool)
    while active.any():
        u = streams.draw(every)[:, 0]
        o = obs.reshape(P, E, -1)
        actions = np.stack([_actions(policies[p], o[p], u, greedy, n_actions, p) for p in range(P)]).reshape(-1)
        was_active = active.copy()
        rew = np.zeros(P * E)
        for i in np.flatnonzero(active):
            o_i, r_i, term, trunc, _ = envs[i].step(int(actions[i]))
            obs[i] = o_i
            rew[i] = r_i
            lengths[i] += 1
            if term or trunc:
                active[i] = False
                terminated[i] = bool(term)
        returns += rew
        if record_states:
            trace_obs.append(np.where(was_active[:, None], obs.astype(np.float64), np.nan))
            trace_rew.append(rew)
    for env in envs:
        env.close()
    states = rewards = None
    if record_states:
        states = np.stack(trace_obs, axis=1).reshape(P, E, len(trace_obs), -1)
        rewards = np.stack(trace_rew, axis=1).reshape(P, E, -1)
    shape = (P, E)
    return Evaluation(lengths.reshape(shape), returns.reshape(shape), terminated.reshape(shape), None, states,
                      rewards, seed, greedy)


def _chunk(args):
    kind, policies, episodes, seed, target, greedy, record_states = args
    from .runtime import torch_threads

    with torch_threads(1):  # one thread: small networks, and results that do not depend on the core count
        adapted = [as_policy(p) for p in policies]
        if kind == "gymnasium":
            env_id, env_kwargs = target
            return _run_gymnasium(adapted, episodes, seed, env_id, env_kwargs, greedy, record_states)
        groups = _group(policies, adapted)
        return _run_cartpole(adapted, groups, episodes, seed, target, greedy, record_states)


def _group(raw, adapted):
    """Stack the policies that stack (PolicyNetworks of one architecture, linear switches): one call per step each."""
    keys = {}
    for p, a in enumerate(adapted):
        keys.setdefault(a.stackable if a.stackable else ("alone", p), []).append(p)
    groups = []
    for key, members in keys.items():
        if key[0] != "alone" and len(members) > 1:
            groups.append((np.array(members), adapted[members[0]].stack([raw[p] for p in members])))
        else:
            groups.extend((np.array([p]), None) for p in members)
    return groups


def evaluate_policies(policies, n_episodes: int = 100, seed: int = TEST_SEED, *, task: CartPoleTask | None = None,
                      env_id: str | None = None, env_kwargs: dict | None = None, greedy: bool = False,
                      record_states: bool = False, batch_size: int | None = None, n_jobs: int = 1,
                      **task_kwargs) -> Evaluation:
    """Test P policies on the same ``n_episodes`` episodes of a task.

    Parameters
    ----------
    policies : policy or sequence of policies
        See the module's description of the protocol.
    n_episodes : int
        Episodes per policy, E >= 1.
    seed : int
        Episode e starts from ``reset(seed=seed + e)`` and samples from
        ``numpy.random.default_rng((seed, e))``. Default :data:`TEST_SEED`.
    task : CartPoleTask, optional
        The cart-pole task (default: ``CartPole-v1``); ``**task_kwargs`` change
        its fields (``reward="balance"``, ``reward_kwargs={"x0": -1.0}``,
        ``max_episode_steps=1000``, ``forces=(-10, 0, 10)``, ``params=...``).
    env_id : str, optional
        Instead of a cart-pole task: a registered Gymnasium environment with
        discrete actions (``"MountainCar-v0"``, ``"Acrobot-v1"``), made with
        ``gymnasium.make(env_id, **env_kwargs)``.
    greedy : bool
        Take the most probable action instead of sampling.
    record_states : bool
        Keep the states and rewards of every step.
    batch_size : int, optional
        Episodes run at once (default: all); a smaller batch bounds the memory.
    n_jobs : int
        Processes (joblib) over the chunks of episodes (1: this process).

    Returns
    -------
    Evaluation
        Arrays of shape (P, E); the same whatever ``batch_size``, ``n_jobs`` and
        the other policies.

    Raises
    ------
    ValueError
        No policy, E < 1, a policy whose observation size or number of actions
        does not fit the task, or both ``task`` and ``env_id``.
    """
    if hasattr(policies, "probabilities") or hasattr(policies, "act") or callable(policies):
        policies = [policies]
    policies = list(policies)
    if not policies:
        raise ValueError("evaluate_policies needs at least one policy, got 0")
    E = _check_num_envs_named(n_episodes, "n_episodes")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    seed = int(seed)
    if batch_size is not None:
        batch_size = _check_num_envs_named(batch_size, "batch_size")
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, (int, np.integer)) or n_jobs == 0:
        raise ValueError(f"n_jobs must be a non-zero integer (-1: all cores), got {n_jobs!r}")
    for p in policies:
        as_policy(p)  # a clear TypeError now, not in a worker
    if env_id is not None:
        if task is not None or task_kwargs:
            raise ValueError("give either a cart-pole task (task=..., or its fields) or env_id, not both")
        import gymnasium

        if env_id not in gymnasium.registry:
            raise ValueError(f"unknown Gymnasium environment {env_id!r}")
        kind, target = "gymnasium", (env_id, dict(env_kwargs or {}))
        obs_dim = int(np.prod(gymnasium.spec(env_id).make(**(env_kwargs or {})).observation_space.shape))
        n_actions = None
    else:
        if env_kwargs:
            raise ValueError("env_kwargs go with env_id; for a cart-pole task pass its fields as keywords")
        kind, target = "cartpole", make_task(task, **task_kwargs)
        obs_dim, n_actions = target.obs_dim, target.n_actions
    for i, p in enumerate(policies):
        _check_fit(p, i, obs_dim, n_actions)

    size = E if batch_size is None else batch_size
    chunks = [np.arange(a, min(a + size, E)) for a in range(0, E, size)]
    jobs = [(kind, policies, c, seed, target, bool(greedy), bool(record_states)) for c in chunks]
    if n_jobs == 1 or len(jobs) == 1:
        parts = [_chunk(j) for j in jobs]
    else:
        import joblib

        parts = joblib.Parallel(n_jobs=n_jobs)(joblib.delayed(_chunk)(j) for j in jobs)
    return parts[0] if len(parts) == 1 else _concat(parts, seed, bool(greedy))


def _check_num_envs_named(value, name):
    try:
        return _check_num_envs(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}") from None


def _check_fit(policy, index, obs_dim, n_actions):
    """Catch a policy built for another task before running it (when it says what it expects)."""
    want = getattr(policy, "obs_dim", None)
    if want is not None and int(want) != obs_dim:
        hint = " (the slide task adds a 2-value one-hot to the 4 state values)" if {int(want), obs_dim} == {4, 6} else ""
        raise ValueError(f"policy {index} expects observations of size {want}, but the task gives size {obs_dim}{hint}")
    k = getattr(policy, "n_actions", None)
    if k is not None and n_actions is not None and int(k) != n_actions:
        raise ValueError(f"policy {index} has {k} actions but the task has {n_actions} (forces)")
