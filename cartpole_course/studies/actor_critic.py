"""The actor-critic chapter's blog studies: vanilla against stabilised, the ablation, the sensitivity check.

``python -m cartpole_course.studies NAME --full`` stores each in ``results/NAME``:

``ac_blog``
    The blog's run at the blog's size (500 epochs × 128 rollouts to depth
    1000, γ = 0.995, ``_BLOG_SIZE``) for three
    configurations, 5 seeds each: ``vanilla`` (every fix off, plain gradient
    descent), ``vanilla_adam`` (every fix off but Adam, the optimiser the blog
    names) and ``stabilised`` (every fix on).
``ac_ablation``
    The stabilised run and the stabilised run with one fix removed at a time
    (7 configurations, 5 seeds each, at the blog's size as ``ac_blog``). The
    six that share the task are trained in one batch
    (:func:`cartpole_course.rl.actor_critic_batched.train_configs`).

``ac_sensitivity``
    The choices the blog leaves open, the force F and the start distribution
    (:data:`SENSITIVITY`): the stabilised run with one of them changed, each
    trained and tested on its own task (5 configurations, 5 seeds each, 60
    epochs of 16 rollouts to depth 300: ``_STORED``). It holds its own full configuration, "F=10, start ±0.05".

Every study stores, per configuration, the per-epoch curves of each seed
(:data:`cartpole_course.rl.actor_critic.EPOCH_FIELDS`), the final networks,
and a test of each final policy with the one evaluator
(:func:`cartpole_course.rl.evaluate_policies`) on the package's test episodes
of the configuration's own task (:func:`test_policies`). Seed k of a configuration is
``cartpole_course.rl.train_actor_critic(config, seed=k)``, so ``verify``
trains seed 0's first epochs again and compares.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..rl import TEST_SEED, evaluate_policies, save_policies
from ..rl.actor_critic import EPOCH_FIELDS, FIXES, ActorCriticConfig, train
from ..rl.actor_critic_batched import train_configs
from ..stored.rl import TEST_FIELDS
from ..stored.rl import actor_critic_runs as stored_runs
from ._study import Budget, Check, size, study
from ._tasks import run_tasks, task

__all__ = ["ABLATION", "BLOG_CONFIGS", "SENSITIVITY", "TEST_FIELDS", "config_for", "stored_runs", "test_policies"]


@dataclass(frozen=True, kw_only=True)
class ActorCriticBudget(Budget):
    """An actor-critic study's size: the common sizes, and the rollouts of each epoch."""

    rollouts: int = size()
    """Rollouts (episodes) per training epoch."""


#: The configurations of ``ac_blog``.
BLOG_CONFIGS = {
    "vanilla": ActorCriticConfig.vanilla(),
    "vanilla_adam": ActorCriticConfig.vanilla(adam=True),
    "stabilised": ActorCriticConfig.stabilised(),
}
#: The configurations of ``ac_ablation``: the stabilised run without one fix.
ABLATION = {"stabilised": ActorCriticConfig.stabilised(),
            **{f"no_{fix}": ActorCriticConfig.stabilised().without(fix) for fix in FIXES}}
#: The configurations of ``ac_sensitivity``: F (N) and the start distribution.
SENSITIVITY = {
    "F=10, start ±0.05": ActorCriticConfig.stabilised(),
    "F=5": ActorCriticConfig.stabilised(force=5.0),
    "F=20": ActorCriticConfig.stabilised(force=20.0),
    "start ±0.2": ActorCriticConfig.stabilised(reset_bounds=(-0.2, 0.2)),
    "pole anywhere": ActorCriticConfig.stabilised(
        reset_bounds=((-0.05, -0.05, -np.pi, -0.05), (0.05, 0.05, np.pi, 0.05))),
}
ALL_CONFIGS = {**BLOG_CONFIGS, **ABLATION, **SENSITIVITY}
#: The sensitivity check is smaller than ac_blog (the issue asks for a small check there); it holds
#: its own full configuration ("F=10, start ±0.05") at its own size.

_UPRIGHT = np.cos(np.deg2rad(12.0))


def config_for(name: str, budget: ActorCriticBudget) -> ActorCriticConfig:
    """Configuration ``name`` at the budget's size (epochs, rollouts, depth)."""
    from dataclasses import replace

    return replace(ALL_CONFIGS[name], epochs=budget.episodes, rollouts=budget.rollouts,
                   depth=budget.max_episode_steps, progress=False)


def test_policies(policies, config: ActorCriticConfig, n_episodes: int, depth: int) -> dict:
    """Test policies on the blog's task with the one evaluator; per-episode arrays of shape (P, E).

    ``returns`` (undiscounted), ``lengths``, ``survived`` (the cart stayed on
    the track for the whole episode), ``balanced`` (survived, and the pole
    never fell below the horizontal: cos θ > 0 at every step),
    ``upright_fraction`` (steps with \\|θ\\| < 12°, modulo turns) and
    ``mean_abs_x`` (m). Actions are sampled from the policy, as in training.
    """
    task = config.task.replace(max_episode_steps=depth)
    run = evaluate_policies(list(policies), n_episodes, TEST_SEED, task=task, record_states=True)
    cos = np.cos(run.states[..., 1:, 2])  # (P, E, T): after each step; NaN after the end
    valid = ~np.isnan(cos)
    with np.errstate(invalid="ignore"):
        fell = np.any(valid & (cos <= 0.0), axis=-1)
        upright = np.where(valid, cos > _UPRIGHT, False).sum(-1) / np.maximum(valid.sum(-1), 1)
        mean_abs_x = np.nanmean(np.abs(run.states[..., 1:, 0]), axis=-1)
    survived = ~run.terminated
    return {"returns": run.returns, "lengths": run.lengths, "survived": survived,
            "balanced": survived & ~fell, "upright_fraction": upright, "mean_abs_x": mean_abs_x}


#: At most this many runs (configurations x seeds) in one task: a larger batch of configurations that share
#: a task is split over its seeds, so that two processes (``--jobs 2``) share the ablation's 35 runs as
#: 18 + 17 instead of 30 + 5. Each run is the same to the bit in any batch, so the split changes only the
#: wall time. A fixed number, not the number of processes: a study's tasks depend on its budget only.
RUNS_PER_TASK = 18


def seed_chunks(n_configs: int, seeds, per_task: int = RUNS_PER_TASK) -> list:
    """The seeds split into the fewest consecutive chunks of near-equal size with n_configs x chunk <= per_task.

    >>> seed_chunks(6, [0, 1, 2, 3, 4])
    [[0, 1, 2], [3, 4]]
    >>> seed_chunks(1, [0, 1, 2, 3, 4])
    [[0, 1, 2, 3, 4]]
    """
    seeds = list(seeds)
    if n_configs < 1 or per_task < 1:
        raise ValueError(f"seed_chunks needs n_configs >= 1 and per_task >= 1, got {n_configs}, {per_task}")
    per_chunk = max(1, per_task // n_configs)
    n = max(1, -(-len(seeds) // per_chunk))
    bounds = [int(b) for b in np.ceil(np.arange(n + 1) * len(seeds) / n)]
    return [seeds[a:b] for a, b in zip(bounds[:-1], bounds[1:])]


def _join_seeds(parts):
    """One BatchedActorCriticResult from the results of the same configuration on consecutive seed chunks."""
    if len(parts) == 1:
        return parts[0]
    first = parts[0]
    return type(first)(config=first.config, seeds=[s for p in parts for s in p.seeds],
                       curves={k: np.concatenate([p.curves[k] for p in parts]) for k in first.curves},
                       policies=[x for p in parts for x in p.policies], values=[x for p in parts for x in p.values],
                       env_steps=np.concatenate([p.env_steps for p in parts]),
                       batch_steps=sum(p.batch_steps for p in parts), seconds=sum(p.seconds for p in parts))


def _train_grouped(names, budget, seeds) -> dict:
    """Train every configuration; those that share a task are trained together (one batch, one task).

    A batch of more than :data:`RUNS_PER_TASK` runs is split over its seeds
    (:func:`seed_chunks`). The batches are independent tasks
    (:func:`run_tasks`), the largest first; each run is seeded on its own, so
    it is the same in any batch.
    """
    groups = {}
    for name in names:
        cfg = config_for(name, budget)
        groups.setdefault(repr(cfg.task), []).append((name, cfg))
    batches = [(members, chunk) for members in groups.values() for chunk in seed_chunks(len(members), seeds)]
    batches.sort(key=lambda b: len(b[0]) * len(b[1]), reverse=True)
    trained = run_tasks([task(train_configs, [c for _, c in members], chunk) for members, chunk in batches],
                        "batches of configurations sharing a task")
    parts = {}
    for (members, chunk), results in zip(batches, trained):
        for (name, _), res in zip(members, results):
            parts.setdefault(name, []).append((chunk[0], res))
    return {name: _join_seeds([r for _, r in sorted(parts[name], key=lambda x: x[0])]) for name in names}


def _run_configs(names, budget, out) -> dict:
    seeds = list(range(budget.seeds))
    arrays, networks, metrics, configs = {}, {}, {}, {}
    results = _train_grouped(names, budget, seeds)
    for name in names:
        cfg, res = config_for(name, budget), results[name]
        key = _key(name)
        for field in EPOCH_FIELDS:
            arrays[f"{key}__{field}"] = res.curves[field].astype(np.float32)
        tested = test_policies(res.policies, cfg, budget.test_episodes, budget.test_steps)
        for field in TEST_FIELDS:
            arrays[f"{key}__test_{field}"] = np.asarray(tested[field], dtype=np.float32)
        networks[f"{key}_policy"], networks[f"{key}_value"] = res.policies, res.values
        metrics[name] = _summary(res.curves, tested, res.env_steps, res.seconds)
        configs[name] = {**cfg.fixes(), "force": cfg.force, "reset_bounds": cfg.reset_bounds,
                         "advantage": cfg.advantage, "key": key}
    np.savez_compressed(out / "curves.npz", **arrays)
    save_policies(None, out / "networks.npz", **networks)
    return {"configs": configs, "metrics": metrics, "seeds": seeds}


def _key(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name).strip("_")


def _summary(curves, tested, env_steps, seconds) -> dict:
    last = slice(-50, None)
    per_seed = {
        "final_mean_depth": np.nanmean(curves["mean_depth"][:, last], axis=1),
        "final_mean_reward_to_go": np.nanmean(curves["mean_reward_to_go"][:, last], axis=1),
        "test_return": tested["returns"].mean(axis=1),
        "test_balanced": tested["balanced"].mean(axis=1),
        "test_survived": tested["survived"].mean(axis=1),
        "test_upright_fraction": tested["upright_fraction"].mean(axis=1),
    }
    out = {k: {"per_seed": v, "mean": float(np.mean(v)), "std": float(np.std(v, ddof=1)) if v.size > 1 else 0.0}
           for k, v in per_seed.items()}
    out["env_steps_per_seed"] = np.asarray(env_steps).tolist()
    out["train_seconds"] = round(float(seconds), 1)
    return out


def _verify(stored, epochs=2) -> list:
    """Train seed 0 of the first two configurations again for a few epochs; retest one stored policy."""
    budget = stored.budget
    checks = []
    names = list(stored.summary["config"]["configs"])
    for name in names[:2]:
        cfg = config_for(name, budget)
        again = train(cfg, seed=0, epochs=epochs)
        runs = stored_runs(stored, name)
        curves = again.curves()
        for field in ("mean_depth", "start_reward_to_go"):
            checks.append(Check.close(
                f"{name}, seed 0, first {epochs} epochs: {field}", runs["curves"][field][0, :epochs],
                curves[field].astype(np.float32), rtol=1e-5,
                why="float32 means over the epoch's rollouts; one rollout ending a step earlier or later moves "
                    "the mean by > 1e-5 of it, so this is exact on the rollouts' lengths and allows only the "
                    "summation's rounding (measured 0 under ATEN_CPU_CAPABILITY=default)"))
        checks.append(Check.close(
            f"{name}, seed 0, first {epochs} epochs: value_grad_norm", runs["curves"]["value_grad_norm"][0, :epochs],
            curves["value_grad_norm"].astype(np.float32), rtol=1e-4,
            why="the norm of a float32 gradient summed over ~10^5 steps: torch's kernels sum in another order on "
                "another CPU (AVX-512, AVX2 or scalar), so the last bits differ; measured 8.6e-7 relative after 2 "
                "epochs under the foreign-CPU mode, and 1e-4 leaves 100x for other CPUs"))
    name = names[-1]
    runs = stored_runs(stored, name)
    tested = test_policies(runs["policies"][:1], config_for(name, budget), 5, budget.test_steps)
    checks.append(Check.close(
        f"{name}: stored policy of seed 0, first 5 test episodes", runs["test"]["returns"][0, :5],
        tested["returns"][0].astype(np.float32), rtol=1e-4,
        why="float32 sums of up to 1000 shaped rewards (rounding ~1e-5 relative); a test episode that ended "
            "at another step would differ by far more"))
    return checks


#: The size of ac_sensitivity: 60 epochs x 16 rollouts to depth 300,
#: about 1/180 of the blog's steps. They were sized when the trainer was thought to need ~2.5 CPU hours
#: per configuration at the blog's size; batched, a configuration of 5 seeds takes about 29 minutes (_BLOG_SIZE).
_STORED = ActorCriticBudget(seeds=5, episodes=60, max_episode_steps=300, test_episodes=20, test_steps=300,
                            rollouts=16)


#: ac_blog and ac_ablation at the blog's size. ac_blog, stored at 6f84493: the two batches (vanilla +
#: vanilla with Adam; stabilised) trained side by side in 1910 s and 1728 s, about 311 M environment
#: steps each (a batch of two configurations made 1.8 x the steps per second of one).
_BLOG_SIZE = ActorCriticBudget(seeds=5, episodes=500, max_episode_steps=1000, test_episodes=20, test_steps=1000,
                               rollouts=128)


#: What a chapter may run live: 2 seeds x 15 epochs of 16 rollouts to depth 200 (ac_sensitivity: 10 epochs of 8).
_BOOK = ActorCriticBudget(seeds=2, episodes=15, max_episode_steps=200, test_episodes=10, test_steps=200, rollouts=16)


@study("ac_blog", book=_BOOK,
       full=_BLOG_SIZE,
       chapter="ch-actor-critic", verify=_verify)
def run_blog(budget: ActorCriticBudget, out) -> dict:
    """The blog's actor-critic at full size: vanilla, vanilla with Adam, stabilised; S seeds each."""
    res = _run_configs(list(BLOG_CONFIGS), budget, out)
    return {"config": {"configs": res["configs"], "test_seed": TEST_SEED}, "seeds": res["seeds"],
            "metrics": res["metrics"]}


@study("ac_ablation", book=_BOOK,
       full=_BLOG_SIZE,
       chapter="ch-actor-critic", verify=_verify)
def run_ablation(budget: ActorCriticBudget, out) -> dict:
    """The stabilised actor-critic with one fix removed at a time, full size, S seeds each."""
    res = _run_configs(list(ABLATION), budget, out)
    return {"config": {"configs": res["configs"], "test_seed": TEST_SEED, "full_configuration": "stabilised"},
            "seeds": res["seeds"], "metrics": res["metrics"]}


@study("ac_sensitivity", book=_BOOK.replace(episodes=10, rollouts=8),
       full=_STORED,
       chapter="ch-actor-critic", verify=_verify)
def run_sensitivity(budget: ActorCriticBudget, out) -> dict:
    """The stabilised actor-critic with another force or start distribution, each tested on its own task."""
    res = _run_configs(list(SENSITIVITY), budget, out)
    return {"config": {"configs": res["configs"], "test_seed": TEST_SEED, "full_configuration": "F=10, start ±0.05"},
            "seeds": res["seeds"], "metrics": res["metrics"]}
