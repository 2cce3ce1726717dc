r"""n-step SARSA for many runs at once: R runs as one numpy batch, each exactly its single run.

Sutton and Barto average their MountainCar curves over 100 runs, and Figure
10.4 sweeps n and α on top: thousands of runs of the same small computation.
:func:`train_batched` steps them in lockstep, run ``r`` in lane ``r`` of a
batched environment (:mod:`cartpole_course.rl.lanes`), with its own weights
(an array of shape (R, n_actions, n_features)), its own ε-greedy stream
``numpy.random.default_rng((seed, 1))`` and its own environment stream. Runs
may differ in ``seed``, ``n``, ``alpha``, ``epsilon`` and ``gamma``; everything else is
shared.

Every number is computed with the same operations in the same order as
:func:`cartpole_course.rl.sarsa.train` (the n-step return summed term by term,
each action value summed over the tilings of one row, the same ε-greedy
function), so run ``r`` of the batch is *exactly* ``train(configs[r])``: the same
episode lengths, returns and final weights, bit for bit
(``tests/test_rl_sarsa_batched.py``). A run that has finished its episodes
leaves the batch; the others go on.
"""

from __future__ import annotations

import time
from dataclasses import fields

import numpy as np

from .._validate import integer
from .sarsa import SarsaConfig, SarsaResult, epsilon_greedy
from .vecenv import UniformStreams

__all__ = ["PER_RUN", "evaluate_greedy", "train_batched"]

#: The fields in which the runs of one batch may differ.
PER_RUN = ("seed", "n", "alpha", "epsilon", "gamma")


def _check(configs) -> list:
    configs = list(configs)
    if not configs:
        raise ValueError("train_batched needs at least one SarsaConfig")
    for c in configs:
        if not isinstance(c, SarsaConfig):
            raise TypeError(f"train_batched takes SarsaConfig objects, got {type(c).__name__}")
    first = configs[0]
    if first.alpha_decay_per != "update" and first.alpha_decay != 1.0:
        raise ValueError("train_batched decays the step size per update only (alpha_decay_per='update'); "
                         "train a per-episode schedule with train_sarsa")
    for f in fields(SarsaConfig):
        if f.name in PER_RUN:
            continue
        for i, c in enumerate(configs):
            if getattr(c, f.name) != getattr(first, f.name):
                raise ValueError(f"configs[{i}].{f.name} = {getattr(c, f.name)!r} differs from configs[0]'s "
                                 f"{getattr(first, f.name)!r}; a batch may differ only in {PER_RUN}")
    return configs


def train_batched(configs) -> list:
    """Train every configuration, as one batch; returns their :class:`~cartpole_course.rl.SarsaResult` in order.

    Parameters
    ----------
    configs : sequence of SarsaConfig
        They may differ only in :data:`PER_RUN` (seed, n, alpha, epsilon, gamma).

    Returns
    -------
    list of SarsaResult
        ``result[r]`` equals ``train(configs[r])`` exactly.
    """
    configs = _check(configs)
    cfg = configs[0]
    start = time.perf_counter()
    R = len(configs)
    spec, coder = cfg.environment, cfg.tile_coder()
    env = spec.lanes([c.seed for c in configs])
    nA, F, nt = env.n_actions, coder.n_features, coder.n_tilings
    streams = UniformStreams([np.random.default_rng((c.seed, 1)) for c in configs], block=512)
    E, limit = cfg.episodes, cfg.max_episode_steps
    boot_trunc = cfg.truncation == "bootstrap"
    decay, hashed = cfg.alpha_decay, cfg.hash_size is not None
    decaying_eps = any(c.epsilon_decay != 1.0 for c in configs)
    any_snap = any(c.snapshots for c in configs)
    B = max(c.n for c in configs) + 1  # ring buffers: time t lives in slot t % B
    K = np.arange(B - 1)  # the terms of an n-step return
    actions = np.arange(nA)[None, :, None]
    NEVER = np.iinfo(np.int64).max // 2

    # The working set: lane j trains run rid[j]. Its weights W[j] are stored tile-major, shape (F, nA), so that
    # the nA values of one tile share a cache line; S holds each tile's flat offset into W (lane, tile), so
    # q(S, a) = sum over the tilings of Wf[S + a]. Lanes whose runs are done are dropped once they are the most.
    w = dict(
        rid=np.arange(R), W=np.full((R, F, nA), cfg.initial_value / nt),
        n=np.array([c.n for c in configs], dtype=np.int64),
        eps=np.array([c.epsilon_at(0) for c in configs]),  # this episode's epsilon
        step=np.array([c.alpha for c in configs]) / cfg.n_tilings,  # this update's step size
        g=np.array([[c.gamma ** k for k in range(B)] for c in configs]),  # (R, B): the single run's Python powers
        S=np.zeros((R, B, nt), dtype=np.int64), A=np.zeros((R, B), dtype=np.int64), Rw=np.zeros((R, B)),
        t=np.zeros(R, dtype=np.int64), T=np.full(R, NEVER), trunc=np.zeros(R, dtype=bool), ret=np.zeros(R),
        episode=np.zeros(R, dtype=np.int64), live=np.ones(R, dtype=bool))
    lengths, returns, ended = np.zeros((R, E), dtype=np.int64), np.zeros((R, E)), np.zeros((R, E), dtype=bool)
    final = [None] * R
    snapshots = [dict() for _ in range(R)]

    def tiles(J, obs):  # flat offsets of the active tiles of lanes J: (len(J), nt)
        return coder.indices(spec.features(obs)) * nA + (J * (F * nA))[:, None]

    def choose(J, rows):  # A_t for lanes J from S_t (ring rows), epsilon-greedy on q(S_t, .); returns q(S_t, A_t)
        q = Wf[Sf[rows][:, None, :] + actions].sum(-1)  # (len(J), nA), each summed over a row of tilings
        a = epsilon_greedy(q, eps[J], streams.draw(rid[J], 2))
        Af[rows] = a
        return q[np.arange(J.size), a]

    rid, eps, Wf = w["rid"], w["eps"], w["W"].reshape(-1)
    Sf, Af = w["S"].reshape(-1, nt), w["A"].reshape(-1)
    first = np.arange(R)
    Sf[first * B] = tiles(first, env.reset(rid))
    choose(first, first * B)
    while w["live"].any():
        rid, W, n, eps, step, g = w["rid"], w["W"], w["n"], w["eps"], w["step"], w["g"]
        S, A, Rw, t, T, trunc, ret, episode, live = (w[k] for k in ("S", "A", "Rw", "t", "T", "trunc", "ret",
                                                                     "episode", "live"))
        Wf, lanes = W.reshape(-1), np.arange(rid.size)
        row0 = lanes * B  # lane j's time t is row row0[j] + t % B of the flat ring buffers
        ringK = row0[:, None]
        Sf, Af, Rwf = S.reshape(-1, nt), A.reshape(-1), Rw.reshape(-1)
        qnext = np.zeros(rid.size)
        while True:
            # 1. lanes still in their episode act: R_{t+1}, S_{t+1}, and A_{t+1} unless S_{t+1} ends it
            acting = np.flatnonzero(live & (t < T))
            chosen = np.zeros(rid.size, dtype=bool)
            if acting.size:
                tA = t[acting]
                s1 = row0[acting] + (tA + 1) % B
                obs, r, term = env.step(rid[acting], Af[row0[acting] + tA % B])
                Rwf[s1] = r
                Sf[s1] = tiles(acting, obs)
                ret[acting] += r
                stop = term.copy()
                if limit is not None:
                    tr = ~term & (tA + 1 >= limit)
                    stop |= tr
                    if tr.any():
                        trunc[acting[tr]] = True
                    nxt = ~term & ~(tr & (not boot_trunc))
                else:
                    nxt = ~term
                if stop.any():
                    T[acting[stop]] = tA[stop] + 1
                J = acting[nxt]
                qnext[J] = choose(J, s1[nxt])  # the weights have not changed since: q(S_{t+1}, A_{t+1}) of the update
                chosen[J] = True
            # 2. every lane whose pair of n steps ago exists moves it towards its n-step return
            tau = t - n + 1
            due = live & (tau >= 0)
            end = np.minimum(tau + n, T)
            m = np.clip(end - tau, 0, B - 1)
            terms = np.where(K < m[:, None], g[:, :B - 1] * Rwf[ringK + (tau[:, None] + 1 + K) % B], 0.0)
            G = np.cumsum(terms, axis=1)[:, -1]  # summed left to right, as nstep_return does
            boot = due & ((tau + n < T) | (trunc & boot_trunc))
            late = np.flatnonzero(boot & ~chosen)  # bootstrapping from a pair chosen before the last updates
            if late.size:
                es = row0[late] + end[late] % B
                qnext[late] = Wf[Sf[es] + Af[es][:, None]].sum(-1)
            G = np.where(boot, G + g[lanes, m] * qnext, G)
            ts = row0 + tau % B
            flat = Sf[ts] + Af[ts][:, None]
            delta = np.where(due, step * (G - Wf[flat].sum(-1)), 0.0)
            if hashed:  # hashed tiles of one state may share a slot: add each
                np.add.at(Wf, flat.reshape(-1), np.repeat(delta, nt))
            else:
                Wf[flat] += delta[:, None]
            if decay != 1.0:
                step[due] *= decay
            # 3. a lane whose last pair is updated ends its episode
            fin = np.flatnonzero(due & (tau == T - 1))
            t += 1
            if fin.size:
                runs = rid[fin]
                e = episode[fin]
                lengths[runs, e], returns[runs, e], ended[runs, e] = T[fin], ret[fin], ~trunc[fin]
                if any_snap:
                    for j, r_, e_ in zip(fin.tolist(), runs.tolist(), e.tolist()):
                        if e_ + 1 in configs[r_].snapshots:
                            snapshots[r_][e_ + 1] = W[j].T.copy()
                episode[fin] += 1
                more = episode[fin] < E
                for j in fin[~more].tolist():
                    final[int(rid[j])] = W[j].T.copy()
                    live[j] = False
                again = fin[more]
                if again.size:
                    if decaying_eps:
                        eps[again] = [configs[r_].epsilon_at(int(k)) for r_, k in zip(rid[again], episode[again])]
                    t[again], T[again], trunc[again], ret[again] = 0, NEVER, False, 0.0
                    Sf[row0[again]] = tiles(again, env.reset(rid[again]))
                    choose(again, row0[again])
                if (~live).sum() * 2 > live.size:  # most lanes are done: drop them
                    keep = np.flatnonzero(live)
                    w = {k: v[keep] for k, v in w.items()}
                    w["S"] += ((np.arange(keep.size) - keep) * (F * nA))[:, None, None]  # the lanes' new offsets
                    break
    seconds = time.perf_counter() - start
    return [SarsaResult(c, lengths[r], returns[r], ended[r], final[r], snapshots[r], int(lengths[r].sum()),
                        seconds / R) for r, c in enumerate(configs)]


def evaluate_greedy(policies, n_episodes: int = 100, seed: int | None = None) -> tuple:
    """Greedy test episodes of many :class:`~cartpole_course.rl.SarsaPolicy` at once, as numpy lanes.

    The same episodes, bit for bit, as the one evaluator,
    ``evaluate_policies(policies, n_episodes, seed, env_id=..., greedy=True)``
    (for CartPole-v1 the course's task, ``evaluate_policies(policies, n_episodes,
    seed, greedy=True)``): episode e starts from ``reset(seed=seed + e)``, each
    policy takes its greedy action (the lowest index on a tie) on the float32
    observation, and the environment's step limit (200 for MountainCar-v0, 500
    for Acrobot-v1 and CartPole-v1) truncates it. ``tests/test_rl_sarsa_batched.py``
    proves the equality; this runs the P x E episodes as one batch of lanes
    instead of one Gymnasium environment each.

    Parameters
    ----------
    policies : sequence of SarsaPolicy
        Of one environment and one tile coder (the same ``n_features``).
    n_episodes : int
        Test episodes per policy, E >= 1.
    seed : int, optional
        Default :data:`cartpole_course.rl.TEST_SEED`.

    Returns
    -------
    returns : ndarray, shape (P, E)
    lengths : ndarray of int64, shape (P, E)
    """
    from .evaluate import TEST_SEED
    from .sarsa import ENVIRONMENTS, SarsaPolicy

    seed = TEST_SEED if seed is None else seed
    policies = list(policies)
    if not policies or not all(isinstance(p, SarsaPolicy) for p in policies):
        raise TypeError("evaluate_greedy takes a non-empty sequence of SarsaPolicy")
    first = policies[0]
    if any(p.env_id != first.env_id or p.weights.shape != first.weights.shape for p in policies):
        raise ValueError("evaluate_greedy: every policy must have the same env_id and weight shape")
    integer(n_episodes, "n_episodes", 1)
    spec, coder = ENVIRONMENTS[first.env_id], first.coder
    if spec.env_id.startswith("cartpole_course/"):
        from ..system.task import CartPoleTask

        limit = CartPoleTask().max_episode_steps
    else:
        import gymnasium

        limit = gymnasium.spec(spec.env_id).max_episode_steps
    P, E = len(policies), int(n_episodes)
    nA, F = first.weights.shape
    Wf = np.stack([p.weights.T for p in policies]).reshape(-1)  # (P, F, nA), flat
    env = spec.lanes([seed + e for e in range(E)] * P)
    offset = (np.repeat(np.arange(P), E) * (F * nA))[:, None]
    actions = np.arange(nA)[None, :, None]
    returns, lengths = np.zeros(P * E), np.zeros(P * E, dtype=np.int64)
    live = np.arange(P * E)
    obs = env.reset(live)
    while live.size:
        rows = coder.indices(spec.features(obs)) * nA + offset[live]
        q = Wf[rows[:, None, :] + actions].sum(-1)  # as SarsaPolicy.q_values sums them
        obs, r, term = env.step(live, np.argmax(q, axis=-1))
        returns[live] += r
        lengths[live] += 1
        going = ~term & (lengths[live] < (limit or np.iinfo(np.int64).max))
        live, obs = live[going], obs[going]
    return returns.reshape(P, E), lengths.reshape(P, E)
