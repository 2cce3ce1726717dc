"""n-step SARSA with a neural value function: report 004's Algorithm 3, in the course's SARSA loop.

Report 004 describes tile-coded SARSA but trains, in its Algorithm 3, a ReLU network on the tile
indices; :func:`train_neural` is that network in :func:`cartpole_course.rl.train_sarsa`'s loop (the
value-based chapter's study ``sarsa_report004`` runs it). One seed, one episode at a time: a learner of
``rl/`` like the others, not part of a study.
"""

from __future__ import annotations

import math

import numpy as np

from .sarsa import SarsaConfig, epsilon_greedy, nstep_return

__all__ = ["train_neural"]


def train_neural(config: SarsaConfig, hidden: int = 64, learning_rate: float = 1e-3) -> dict:
    """n-step SARSA with report 004's value function: an MLP on the tile indices of (s, a), trained by Adam.

    The input of q̂(s, a) is the vector of the ``n_tilings`` tile indices of s,
    offset by ``a * n_features`` so that each action has its own tiles (the
    report keys its hash table on tiling, state and action), as float numbers:
    two ReLU layers of ``hidden`` units, then one output. The semi-gradient
    update is one Adam step on ``(G - q̂(S_tau, A_tau))^2 / 2`` with G held fixed.
    Everything else (the loop, ε-greedy, the environment) is
    :func:`cartpole_course.rl.train_sarsa`'s.

    Returns
    -------
    dict
        ``episode_lengths`` and ``episode_returns``, shape (episodes,).
    """
    import torch

    from .runtime import torch_threads

    cfg = config
    spec, coder = cfg.environment, cfg.tile_coder()
    env = spec.make()
    n_actions = int(env.action_space.n)
    torch.manual_seed(cfg.seed)
    net = torch.nn.Sequential(torch.nn.Linear(coder.n_tilings, hidden), torch.nn.ReLU(),
                              torch.nn.Linear(hidden, hidden), torch.nn.ReLU(), torch.nn.Linear(hidden, 1))
    opt = torch.optim.Adam(net.parameters(), lr=learning_rate)
    offsets = (np.arange(n_actions) * coder.n_features)[:, None]
    rng = np.random.default_rng((cfg.seed, 1))
    n, gamma, limit = cfg.n, cfg.gamma, cfg.max_episode_steps

    def inputs(idx):  # (n_actions, n_tilings): the tile indices of (s, a) for every a, as numbers
        return torch.as_tensor(idx[None, :] + offsets, dtype=torch.float32)

    def q_all(idx):
        with torch.no_grad():
            return net(inputs(idx))[:, 0].numpy().astype(np.float64)

    lengths, returns = [], []
    with torch_threads(1):
        for episode in range(cfg.episodes):
            eps = cfg.epsilon_at(episode)
            obs, _ = env.reset(seed=cfg.seed if episode == 0 else None)
            S = [coder.indices(spec.features(obs[None]))[0]]
            A = [int(epsilon_greedy(q_all(S[0])[None], eps, rng.random((1, 2)))[0])]
            R, T, t, truncated = [0.0], math.inf, 0, False
            while True:
                if t < T:
                    obs, r, terminated, _, _ = env.step(A[t])
                    R.append(float(r))
                    S.append(coder.indices(spec.features(obs[None]))[0])
                    truncated = not terminated and limit is not None and t + 1 >= limit
                    if terminated or truncated:
                        T = t + 1
                    if not terminated and not (truncated and cfg.truncation == "terminal"):
                        A.append(int(epsilon_greedy(q_all(S[t + 1])[None], eps, rng.random((1, 2)))[0]))
                tau = t - n + 1
                if tau >= 0:
                    end = min(tau + n, T)
                    boot = None
                    if tau + n < T or (truncated and cfg.truncation == "bootstrap"):
                        boot = float(q_all(S[end])[A[end]])
                    G = nstep_return(R[tau + 1:end + 1], gamma, boot)
                    q = net(inputs(S[tau])[A[tau]][None])[0, 0]
                    loss = 0.5 * (G - q) ** 2
                    opt.zero_grad()
                    loss.backward()
                    opt.step()
                if tau == T - 1:
                    break
                t += 1
            lengths.append(T)
            returns.append(sum(R[1:]))
    env.close()
    return {"episode_lengths": np.array(lengths, dtype=np.int64), "episode_returns": np.array(returns)}
