"""The RL chapter's studies: the random baseline, REINFORCE over many seeds, two learning rates.

``python -m cartpole_course.studies NAME --full`` stores each in ``results/NAME``:

``baseline``
    The random policy over many seeded episodes, for 200- and 500-step limits
    (report ``001``'s 84, report ``002``'s "under 110").
``variance``
    REINFORCE with the +1 reward, S seeds for each training episode limit
    (report ``002`` Fig. 3, report ``001`` Fig. 6), tested during training
    (the "runs" of report ``002`` Table 1) and at the end (greedy and sampled);
    the final policies are stored.
``learning_rate``
    Two learning rates, S seeds each, tested at the end.

Every test is the one evaluator, :func:`cartpole_course.rl.evaluate_policies`,
on the package's test episodes (:data:`~cartpole_course.rl.TEST_SEED`). Seed k
of a configuration is ``cartpole_course.rl.train(config, seed=k)`` whatever the
number of processes, so a stored study can be checked by training one seed
again (each study's ``verify``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..rl import (TEST_SEED, ReinforceConfig, evaluate_policies, load_policies, random_baseline,
                  train_batched)
from ..rl.stats import bootstrap_diff_ci, episode_stats, first_index_reaching, mean_std_band, separation_rate
from ..stored.rl import VarianceStudy
from ._study import PREFIX_WHY, Budget, Check, size, study
from ._tasks import run_tasks, task

__all__ = ["VarianceStudy", "first_reach", "train_configs", "variance_configs", "variance_study"]


@dataclass(frozen=True, kw_only=True)
class VarianceBudget(Budget):
    """variance's size: the common sizes, the training limits and the evaluations during training."""

    limits: tuple = size("ints")
    """Step limits of the training episodes, one set of seeds each."""
    eval_every: int = size()
    """Evaluate the policy every this many episodes."""
    eval_runs: int = size()
    """Episodes of each evaluation."""


@dataclass(frozen=True, kw_only=True)
class LearningRateBudget(Budget):
    """learning_rate's size: the common sizes, and the learning rates compared."""

    learning_rates: tuple = size("numbers", least=0)
    """The learning rates, one set of seeds each."""


LIMITS = (200, 500)


# -------------------------------------------------------------- training
def train_configs(configs, seeds) -> list:
    """Train every configuration on the same seeds, one task (:func:`run_tasks`) per configuration.

    Returns a list of :class:`~cartpole_course.rl.BatchedResult`, in the order of
    ``configs`` (each is :func:`cartpole_course.rl.train_batched` of the seeds, in one batch).
    """
    seeds = list(seeds)
    return run_tasks([task(train_batched, replace(c, progress=False), seeds) for c in configs],
                     "configurations (all seeds in one batch)")


def variance_configs(episodes, limits=LIMITS, eval_every=100, eval_runs=5, test_steps=500, **config) -> list:
    """The study's REINFORCE configurations, one per training episode limit."""
    return [ReinforceConfig(episodes=episodes, max_episode_steps=T, eval_every=eval_every, eval_episodes=eval_runs,
                            eval_max_steps=test_steps, eval_greedy=True, progress=False, **config) for T in limits]


def variance_study(n_seeds=30, limits=LIMITS, episodes=500, eval_every=100, eval_runs=5, test_episodes=100,
                   test_steps=500, **config) -> VarianceStudy:
    """Train ``n_seeds`` seeds per training episode limit and test the final policies.

    Parameters
    ----------
    n_seeds : int
        Seeds 0, ..., n_seeds - 1 for every limit.
    limits : sequence of int
        Training episodes are truncated after this many steps.
    episodes : int
        Training episodes per seed.
    eval_every, eval_runs : int
        Every ``eval_every`` episodes, each seed's policy plays ``eval_runs``
        greedy test episodes of ``test_steps`` steps (the "runs" of report 002
        Table 1).
    test_episodes, test_steps : int
        The final test: each final policy over ``test_episodes`` episodes,
        greedy and with sampled actions.
    **config
        Other :class:`~cartpole_course.rl.ReinforceConfig` fields (learning_rate, ...).
    """
    seeds = list(range(n_seeds))
    configs = variance_configs(episodes, limits, eval_every, eval_runs, test_steps, **config)
    results = dict(zip(limits, train_configs(configs, seeds)))
    policies = [p for T in limits for p in results[T].policies]
    tests = {}
    for greedy in (True, False):
        r = evaluate_policies(policies, test_episodes, TEST_SEED, max_episode_steps=test_steps,
                              greedy=greedy).returns
        tests[greedy] = {T: r[i * n_seeds:(i + 1) * n_seeds] for i, T in enumerate(limits)}
    first = results[limits[0]]
    return VarianceStudy(tuple(limits), seeds, {T: results[T].episode_returns for T in limits}, first.eval_at,
                         {T: results[T].eval_returns for T in limits}, tests[True], tests[False], test_steps,
                         {T: results[T].policies for T in limits})


#: The first index (0-based episode) at which a curve reaches a target (this chapter's plots' x axis).
first_reach = first_index_reaching


def _ci_dict(a, b, seed=0) -> dict:
    ci = bootstrap_diff_ci(a, b, seed=seed)
    sep = separation_rate(a, b, [3, 5, 10, 20, 30], seed=seed)
    return {"mean_a": float(np.mean(a)), "mean_b": float(np.mean(b)), "diff": ci.diff, "low": ci.low,
            "high": ci.high, "verdict": ci.verdict,
            "separation": {k: np.asarray(v).tolist() for k, v in sep.items()}}


# ---------------------------------------------------------------- studies
def _verify_baseline(stored):
    a = stored.arrays("baseline")
    checks = []
    for T in LIMITS:
        n = min(2000, a[f"lengths_{T}"].size)
        again = random_baseline(n, stored.summary["config"]["seed"], max_episode_steps=T).lengths
        checks.append(Check(f"random policy, first {n} episodes of {T} steps", a[f"lengths_{T}"][:n], again,
                            why="the random policy's actions come from a seeded generator, not from the "
                                "arithmetic; a length changes only if a state lands within rounding (1e-15) of "
                                "the 2.4 m or 12° limit"))
    return checks


@study("baseline", book=Budget(seeds=1, test_episodes=1000), full=Budget(seeds=1, test_episodes=100_000),
       chapter="ch-rl", verify=_verify_baseline)
def run_baseline(budget: Budget, out) -> dict:
    """The random policy over many seeded episodes, for 200- and 500-step limits."""
    metrics, arrays = {}, {}
    done = run_tasks([task(random_baseline, budget.test_episodes, TEST_SEED, max_episode_steps=T) for T in LIMITS],
                     "step limits")
    for T, baseline in zip(LIMITS, done):
        lengths = baseline.lengths
        metrics[f"limit_{T}"] = episode_stats(lengths)
        arrays[f"lengths_{T}"] = lengths.astype(np.int16)
    np.savez_compressed(out / "baseline.npz", **arrays)
    return {"config": {"seed": TEST_SEED, "limits": list(LIMITS), "episodes": budget.test_episodes},
            "seeds": [TEST_SEED], "metrics": metrics}


def _verify_variance(stored):
    cfg = stored.summary["config"]
    n = 30
    configs = variance_configs(n, cfg["limits"], cfg["eval_every"], cfg["eval_runs"], cfg["test_steps"])
    a = stored.arrays("variance")
    checks = []
    from ..rl import train

    for c in configs[:1]:
        again = train(c, seed=0).episode_lengths
        T = c.max_episode_steps
        checks.append(Check(f"seed 0, {T}-step training, first {n} episodes", a[f"episode_lengths_{T}"][0, :n],
                            again, why=PREFIX_WHY))
    T = cfg["limits"][-1]
    policy = load_policies(stored.file("policies.npz"), f"limit_{T}")[0]
    test = evaluate_policies([policy], 10, TEST_SEED, max_episode_steps=cfg["test_steps"], greedy=True).returns[0]
    checks.append(Check(f"stored policy of seed 0 ({T} steps), first 10 greedy test episodes",
                        a[f"test_greedy_{T}"][0, :10], test,
                        why="a stored network acting greedily: an action changes only where its two logits lie "
                            "within rounding (~1e-7) of each other, which the visited states do not"))
    return checks




@study("variance", book=VarianceBudget(seeds=30, episodes=500, test_episodes=100, test_steps=500, limits=[200, 500],
                                       eval_every=100, eval_runs=5),
       full=VarianceBudget(seeds=30, episodes=1000, test_episodes=100, test_steps=500, limits=[200, 500],
                           eval_every=100, eval_runs=5),
       chapter="ch-rl", verify=_verify_variance)
def run_variance(budget: VarianceBudget, out) -> dict:
    """REINFORCE, S seeds per training limit (200, 500): curves, tests, report 002's Table 1 runs."""
    limits = budget.limits
    s = variance_study(budget.seeds, limits, budget.episodes, budget.eval_every, budget.eval_runs,
                       budget.test_episodes, budget.test_steps)
    s.save(out)
    metrics = {}
    for T in limits:
        mean, std = mean_std_band(s.episode_returns[T], 20)
        entry = {"episodes_to_90pct_of_limit": first_reach(mean, 0.9 * T),
                 "final_band_mean": float(mean[-1]), "final_band_std": float(std[-1])}
        for tag, sampled in (("greedy", False), ("sampled", True)):
            scores = s.test_scores(T, sampled)
            entry[f"test_{tag}"] = dict(episode_stats(scores), solved=int(np.sum(scores >= 475)))
        metrics[f"limit_{T}"] = entry
    budgets = [b for b in (200, 300, 500) if b in s.eval_at]
    agents = {b: s.checkpoint_scores(200, b).mean(axis=1) for b in budgets}
    metrics["compare"] = {"limit_200_vs_500": _ci_dict(s.test_scores(200), s.test_scores(500), seed=1)}
    if len(budgets) > 1:
        metrics["compare"]["episodes_200_vs_500"] = _ci_dict(agents[budgets[0]], agents[budgets[-1]])
    config = {"reinforce": variance_configs(budget.episodes)[0], "limits": list(limits),
              "eval_every": budget.eval_every, "eval_runs": budget.eval_runs,
              "test_episodes": budget.test_episodes, "test_steps": budget.test_steps, "test_seed": TEST_SEED}
    return {"config": config, "seeds": s.seeds, "metrics": metrics}


def _verify_learning_rate(stored):
    from ..rl import train

    cfg = stored.summary["config"]
    lr = cfg["learning_rates"][-1]
    n = 20
    again = train(ReinforceConfig(episodes=n, learning_rate=lr, progress=False), seed=0).episode_lengths
    return [Check(f"lr {lr}, seed 0, first {n} episodes", stored.arrays("learning_rate")["episode_lengths"][-1, 0, :n],
                  again, why=PREFIX_WHY)]




@study("learning_rate",
       book=LearningRateBudget(seeds=10, episodes=200, test_episodes=100, test_steps=500, learning_rates=[0.01, 0.03]),
       full=LearningRateBudget(seeds=30, episodes=500, test_episodes=100, test_steps=500, learning_rates=[0.01, 0.03]),
       chapter="ch-rl", verify=_verify_learning_rate)
def run_learning_rate(budget: LearningRateBudget, out) -> dict:
    """Two learning rates, S seeds each: bootstrap CI on the difference of mean test scores."""
    lrs, seeds = budget.learning_rates, list(range(budget.seeds))
    configs = [ReinforceConfig(episodes=budget.episodes, learning_rate=lr, progress=False) for lr in lrs]
    results = train_configs(configs, seeds)
    tests = evaluate_policies([p for r in results for p in r.policies], budget.test_episodes, TEST_SEED,
                              max_episode_steps=budget.test_steps, greedy=True).returns
    scores = tests.mean(axis=1).reshape(len(lrs), -1)
    np.savez_compressed(out / "learning_rate.npz", scores=scores,
                        episode_lengths=np.stack([r.episode_lengths for r in results]).astype(np.int16))
    metrics = {"scores": {str(lr): dict(episode_stats(s), solved=int(np.sum(s >= 475))) for lr, s in zip(lrs, scores)},
               "compare": _ci_dict(scores[0], scores[1])}
    return {"config": {"learning_rates": list(lrs), "episodes": budget.episodes, "test_seed": TEST_SEED,
                       "test_episodes": budget.test_episodes, "greedy": True}, "seeds": seeds, "metrics": metrics}
