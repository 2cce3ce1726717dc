"""Report 004's SARSA, point by point: which of its settings, alone, turns a working SARSA into its failure?

``python -m cartpole_course.studies sarsa_report004 --full`` starts from the
configuration that solves each environment (:data:`~cartpole_course.studies.value_based.SOLVE`)
and changes one thing at a time to what report ``004`` describes:

``neural``
    Its Algorithm 3 is not linear: an "ActionNetwork" (two ReLU layers; 64
    units, its best CartPole size) maps the ``n_tilings`` tile indices of a
    state-action pair, as numbers, to q̂, trained with Adam (learning rate
    0.001). :func:`train_neural` is that, in our n-step SARSA loop.
``epsilon``
    The exploration schedule as printed, ε_k = 0.1 e^{0.1 k} / 3: it grows,
    and from episode 34 every action is random.
``alpha_decay``
    The step size multiplied by 0.95 after every step: after 100 updates it is
    0.6 % of its start.
``tilings``
    100 tilings, hashed into a table (2^20 weights per action).
``cap_terminal``
    MountainCar only: the 200-step cap with its −1 rewards, the cap treated as
    a terminal state, as a loop that stops on ``terminated or truncated``
    without bootstrapping does.

Each is trained on several seeds and judged on the report's own measure, the
training return of the last 50 episodes, against the report's failure level
(:data:`FAILURE`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from ..rl import SarsaConfig, train_sarsa, train_sarsa_batched
from ..rl.sarsa_neural import train_neural
from ._study import Budget, Check, size, study
from ._tasks import run_tasks, task
from .value_based import SARSA_WHY, SOLVE

__all__ = ["FAILURE", "HYPOTHESES", "hypothesis_config", "train_neural"]


@dataclass(frozen=True, kw_only=True)
class Report004Budget(Budget):
    """sarsa_report004's size: the tile-coded runs' sizes, and the neural SARSA's."""

    neural_seeds: int = size()
    """Seeds of the neural-network SARSA (slow)."""
    neural_episodes: int = size()
    """Training episodes of each neural run."""


#: What report 004 saw, as a mean training return over the last 50 episodes: at most this is "their failure".
FAILURE = {"CartPole-v1": 50.0, "MountainCar-v0": -195.0, "Acrobot-v1": -290.0}

#: name -> (their setting, ours, fields changed); "neural" is a different value function (train_neural).
HYPOTHESES = {
    "neural": ("a Q-network on the tile indices (2 x 64 ReLU, Adam 1e-3)", "linear in the tile features", {}),
    "epsilon": ("epsilon_k = 0.1 e^(0.1 k) / 3 (grows)", "epsilon = 0",
                {"epsilon": 0.1 / 3, "epsilon_decay": math.exp(0.1)}),
    "alpha_decay": ("step size x 0.95 after every step", "constant step size", {"alpha_decay": 0.95}),
    "tilings": ("100 tilings, hashed into 2^20 weights", "8 tilings, one weight per tile",
                {"n_tilings": 100, "hash_size": 2**20}),
    "cap_terminal": ("200-step cap (-1 per step) ended as if terminal", "the cap bootstrapped",
                     {"truncation": "terminal"}),
}
APPLIES = {"cap_terminal": ("MountainCar-v0",)}


def hypothesis_config(env_id, name, seed, episodes) -> SarsaConfig:
    """Our working configuration for ``env_id`` with hypothesis ``name``'s change (``"base"``: none)."""
    fields = dict(SOLVE[env_id], episodes=episodes)
    if name != "base":
        fields.update(HYPOTHESES[name][2])
    return SarsaConfig(env_id=env_id, seed=seed, **fields)


# ------------------------------------------------------------------ study
def _run_group(kind, row, seeds, episodes):
    """One row of the study: (training returns (len(seeds), episodes), seconds). Run in a worker process."""
    env_id, name = row.split("/")
    start = time.perf_counter()
    if kind == "linear":
        results = train_sarsa_batched([hypothesis_config(env_id, name, s, episodes) for s in seeds])
        returns = np.stack([r.episode_returns for r in results])
    else:
        returns = np.stack([train_neural(hypothesis_config(env_id, "base", s, episodes))["episode_returns"]
                            for s in seeds])
    return returns, round(time.perf_counter() - start, 1)


def _verify(stored):
    a = stored.arrays("report004")
    cfg = hypothesis_config("MountainCar-v0", "alpha_decay", 0, 10)
    again = train_sarsa(cfg).episode_returns
    row = stored.summary["config"]["rows"].index("MountainCar-v0/alpha_decay")
    return [Check("MountainCar-v0, step size x 0.95 per step, seed 0, first 10 training returns",
                  a["returns"][row, 0, :10], again, why=SARSA_WHY)]


@study("sarsa_report004", book=Report004Budget(seeds=2, episodes=30, neural_seeds=1, neural_episodes=10),
       full=Report004Budget(seeds=2, episodes=100, neural_seeds=1, neural_episodes=30),
       chapter="ch-value-based", verify=_verify)
def run_report004(budget: Report004Budget, out) -> dict:
    """Report 004's SARSA settings, one at a time, on our working SARSA: which alone reproduces its failure?"""
    seeds = list(range(budget.seeds))
    E = budget.episodes
    rows = [f"{env_id}/{name}" for env_id in FAILURE for name in ("base", *HYPOTHESES)
            if name != "neural" and env_id in APPLIES.get(name, (env_id,))]
    neural_rows = [f"{env_id}/neural" for env_id in FAILURE]
    # the slowest first (the networks, then the 100 tilings), over a few processes; the results do not
    # depend on the order or the number of processes
    jobs = [("neural", row, [s], budget.neural_episodes) for row in neural_rows
            for s in range(budget.neural_seeds)]
    jobs += sorted([("linear", row, seeds, E) for row in rows], key=lambda job: "tilings" not in job[1])
    done = run_tasks([task(_run_group, *job) for job in jobs], "rows (the neural ones one per seed)")
    parts, timing = {}, {}
    for (kind, row, _, _), (returns_, seconds) in zip(jobs, done):
        parts.setdefault(row, []).append(returns_)
        timing[row] = round(timing.get(row, 0.0) + seconds, 1)
    curves = [np.concatenate(parts[row]) for row in rows]
    neural_curves = [np.concatenate(parts[row]) for row in neural_rows]
    returns = np.stack(curves)
    np.savez_compressed(out / "report004.npz", returns=returns.astype(np.float32),
                        neural_returns=np.stack(neural_curves).astype(np.float32))
    collisions = {}
    for env_id in FAILURE:
        coder = replace(hypothesis_config(env_id, "tilings", 0, 1)).tile_coder()
        spec = hypothesis_config(env_id, "tilings", 0, 1).environment
        grid = np.random.default_rng(0).uniform(spec.low, spec.high, size=(20_000, len(spec.low)))
        c = coder.collisions(grid)
        collisions[env_id] = {"tiles": c.tiles, "slots": c.slots, "collisions": c.collisions}
    metrics = {"last_50": {}, "failure_level": FAILURE, "collisions_20000_states": collisions, "seconds": timing}
    for row, r in zip(rows + neural_rows, list(returns) + list(neural_curves)):
        env_id = row.split("/")[0]
        last = r[:, -50:].mean(axis=1)
        metrics["last_50"][row] = {"mean": float(last.mean()), "per_seed": last.tolist(),
                                   "failure": bool(np.all(last <= FAILURE[env_id]))}
    config = {"rows": rows, "neural_rows": neural_rows, "episodes": E, "neural_episodes": budget.neural_episodes,
              "hypotheses": {k: {"theirs": v[0], "ours": v[1], "fields": v[2]} for k, v in HYPOTHESES.items()},
              "solve": SOLVE}
    return {"config": config, "seeds": seeds, "metrics": metrics}
