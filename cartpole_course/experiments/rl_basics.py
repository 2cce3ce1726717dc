"""Chapter 7's studies: the random baseline, REINFORCE over many seeds, the training-episodes table.

The chapter *RL on the cart-pole* runs these functions at the sizes in
:data:`BOOK`; ``python -m cartpole_course.experiments NAME --full`` runs them at
the sizes in :data:`FULL` (the reports' sizes, or larger) and writes JSON,
arrays and figures under ``_build/experiments/NAME/full``:

``baseline``
    The random policy over many seeded episodes (report ``001``'s 84, report
    ``002``'s "under 110").
``variance``
    REINFORCE with the +1 reward, S seeds for each training episode limit
    (report ``002`` Fig. 3, report ``001`` Fig. 6), each final policy tested
    over 100 episodes of 500 steps; the training-episodes table (report ``002``
    Table 1) is read from the same runs.
``learning_rate``
    Two learning rates, S seeds each: a bootstrap interval on the difference
    of the mean test scores, and how many seeds it takes to see it.

A study's training runs are exactly reproducible: seed k of a configuration is
``cartpole_course.rl.train(config, seed=k)`` whatever the number of processes.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..rl import ReinforceConfig, StackedPolicy, UniformStreams, random_baseline, run_episodes
from ..rl.analysis import train_many
from ..rl.stats import bootstrap_diff_ci, episode_stats, mean_std, mean_std_band, separation_rate

__all__ = [
    "BOOK", "FULL", "REPORT001", "REPORT002", "REPORT002_TABLE1", "TEST_SEED",
    "VarianceStudy", "evaluate_policies", "first_reach", "plot_variance", "table_rows",
    "train_configs", "variance_study", "STUDIES",
]

#: The reports' numbers that chapter 7 reproduces (report 001 section 3.1, report 002 section 3.1).
REPORT001 = {"random_average": 84.0, "trained_average": 500.0, "train200_test500_average": 500.0}
REPORT002 = {"random_at_most": 110.0, "trained_test_average": 500.0, "runs": 30}

#: Report 002, Table 1: training episodes -> ([(mean, std) of agents 1, 2, 3], average across agents).
#: Trained on 200-step episodes, tested on 500 steps.
REPORT002_TABLE1 = {
    200: ([(413.09, 6.68), (496.99, 0.93), (210.39, 2.19)], 364.49),
    300: ([(411.09, 10.99), (211.31, 1.24), (500.00, 0.00)], 374.13),
    500: ([(489.80, 2.93), (500.00, 0.00), (267.18, 1.90)], 418.99),
}

#: Test episodes start from ``reset(seed=TEST_SEED + e)``: far from the training seeds 0, 1, ...
TEST_SEED = 1_000_000

#: The sizes the book runs (chapter 7 states them) and the full sizes of the command line.
BOOK = {
    "baseline_episodes": 1000,
    "n_seeds": 30, "limits": (200, 500), "episodes": 500, "eval_every": 100, "eval_runs": 5,
    "test_episodes": 100, "test_steps": 500,
    "table_budgets": (200, 300, 500), "table_agents": 3,
    "lr_seeds": 10, "lr_episodes": 200, "learning_rates": (0.01, 0.03),
}
FULL = dict(BOOK, baseline_episodes=100_000, episodes=1000, lr_seeds=30, lr_episodes=500)


# ------------------------------------------------------------ evaluation
def evaluate_policies(policies, n_episodes: int = 100, seed: int = TEST_SEED, *, max_episode_steps: int = 500,
                      greedy: bool = False, record_states: bool = False, as_batch: bool = False):
    """Test P policies together, ``n_episodes`` episodes each, in one batch.

    Every policy meets the same episodes: episode e starts from
    ``reset(seed=seed + e)`` and, when actions are sampled, reads its uniform
    numbers from ``numpy.random.default_rng((seed, e))``, the same numbers for
    every policy (common random numbers). So differences between policies are
    not differences between their test episodes, and a policy's returns do not
    depend on which other policies are tested with it.

    Parameters
    ----------
    policies : sequence of PolicyNetwork
        One architecture (as :class:`~cartpole_course.rl.StackedPolicy` needs).
    n_episodes : int
    seed : int
    max_episode_steps : int
    greedy : bool
        Take the most probable action instead of sampling.
    record_states : bool
        Keep the states (in the returned batch; needs ``as_batch``).
    as_batch : bool
        Return the whole :class:`~cartpole_course.rl.EpisodeBatch` (P * n_episodes
        rows, policy by policy: lengths, returns, terminated, states).

    Returns
    -------
    ndarray, shape (P, n_episodes)
        Undiscounted returns (episode lengths, with the +1 reward); or the
        ``EpisodeBatch`` with ``as_batch``.
    """
    import torch

    policies = list(policies)
    P, E = len(policies), int(n_episodes)
    stack = StackedPolicy(policies)
    streams = UniformStreams([np.random.default_rng((seed, e)) for e in range(E)])
    episodes = np.arange(E)

    def act(obs):
        with torch.no_grad():
            probs = stack.probabilities(torch.from_numpy(obs.reshape(P, E, -1))).numpy()
        if greedy:
            return probs.argmax(-1).reshape(-1)
        u = streams.draw(episodes)[:, 0]  # (E,): one number per episode, shared by the P policies
        return (np.cumsum(probs, axis=-1)[..., :-1] <= u[..., None]).sum(-1).reshape(-1)

    env_seeds = [seed + e for e in range(E)] * P
    # one torch thread, as in training: on a busy machine a second thread makes every small op wait for it
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        batch = run_episodes(act, P * E, env_seeds, max_episode_steps=max_episode_steps,
                             record_states=record_states)
    finally:
        torch.set_num_threads(threads)
    return batch if as_batch else batch.returns.reshape(P, E)


# -------------------------------------------------------------- training
def train_configs(configs, seeds, n_jobs: int = 2) -> list:
    """Train every configuration on the same seeds, one configuration per joblib process.

    Returns a list of :class:`~cartpole_course.rl.BatchedResult`, in the order of
    ``configs``. Each configuration's seeds share one batch: a batch costs about
    as much wall time as its slowest seed, so splitting a configuration over
    processes gains little, while running configurations side by side does.
    This is :func:`cartpole_course.rl.analysis.train_many` with one job per
    configuration.
    """
    seeds = list(seeds)
    return train_many([(c, seeds) for c in configs], n_jobs=n_jobs)


@dataclass
class VarianceStudy:
    """S seeds of REINFORCE for each training episode limit, and their tests."""

    limits: tuple
    seeds: list
    results: dict
    """limit -> BatchedResult (training curves; ``eval_returns``: the test runs at each checkpoint)."""
    test_returns: dict
    """limit -> ndarray (S, test_episodes): the final policies, greedy, over ``test_steps``-step episodes."""
    test_returns_sampled: dict
    """The same test with actions sampled from the policy (as in training)."""
    test_steps: int

    def test_scores(self, limit, sampled: bool = False) -> np.ndarray:
        """Each seed's mean test return, shape (S,) (greedy, or sampled actions)."""
        return (self.test_returns_sampled if sampled else self.test_returns)[limit].mean(axis=1)

    def checkpoint_scores(self, limit, episodes) -> np.ndarray:
        """Test runs of each seed after ``episodes`` training episodes, shape (S, eval_runs)."""
        r = self.results[limit]
        hit = np.flatnonzero(r.eval_at == episodes)
        if not hit.size:
            raise ValueError(f"no checkpoint at {episodes} episodes; checkpoints: {r.eval_at.tolist()}")
        return r.eval_returns[:, hit[0]]


def variance_study(n_seeds=30, limits=(200, 500), episodes=500, eval_every=100, eval_runs=5, test_episodes=100,
                   test_steps=500, n_jobs=2, **config) -> VarianceStudy:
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
    n_jobs : int
        Processes (one per limit at most).
    **config
        Other :class:`~cartpole_course.rl.ReinforceConfig` fields (learning_rate, ...).
    """
    seeds = list(range(n_seeds))
    configs = [ReinforceConfig(episodes=episodes, max_episode_steps=T, eval_every=eval_every,
                               eval_episodes=eval_runs, eval_max_steps=test_steps, eval_greedy=True, **config)
               for T in limits]
    results = dict(zip(limits, train_configs(configs, seeds, n_jobs)))
    policies = [p for T in limits for p in results[T].policies]
    tests = {}
    for greedy in (True, False):
        r = evaluate_policies(policies, test_episodes, max_episode_steps=test_steps, greedy=greedy)
        tests[greedy] = {T: r[i * n_seeds:(i + 1) * n_seeds] for i, T in enumerate(limits)}
    return VarianceStudy(tuple(limits), seeds, results, tests[True], tests[False], test_steps)


def first_reach(curve, target):
    """First index (episode) where ``curve`` reaches ``target``, or None."""
    hit = np.flatnonzero(np.asarray(curve) >= target)
    return int(hit[0]) if hit.size else None


def table_rows(study: VarianceStudy, limit=200, budgets=(200, 300, 500), agents=3) -> list:
    """Report 002 Table 1 from a study: ``agents`` different seeds per training budget.

    Row ``i`` uses seeds ``i * agents, ..., i * agents + agents - 1`` after
    ``budgets[i]`` training episodes (a seed trained for 200 episodes *is* its
    500-episode run stopped at 200: the first episodes do not know how many
    follow). Each agent's score is the mean ± std of its test runs.

    Returns
    -------
    list of dict
        ``budget``, ``agent`` (1, 2, ...), ``seed``, ``mean``, ``std``, ``average``
        (the row's average across agents), ``report_mean``, ``report_std``,
        ``report_average`` (report 002's numbers, when the budget is in its table).
    """
    rows = []
    for i, budget in enumerate(budgets):
        runs = study.checkpoint_scores(limit, budget)
        seeds = list(range(i * agents, (i + 1) * agents))
        means = [float(runs[s].mean()) for s in seeds]
        report = REPORT002_TABLE1.get(budget)
        for j, s in enumerate(seeds):
            rm, rs = report[0][j] if report and j < len(report[0]) else (np.nan, np.nan)
            rows.append({"budget": budget, "agent": j + 1, "seed": s, "mean": means[j],
                         "std": float(mean_std(runs[s])[1]), "average": float(np.mean(means)),
                         "report_mean": rm, "report_std": rs, "report_average": report[1] if report else np.nan})
    return rows


# --------------------------------------------------------------- figures
def plot_variance(study: VarianceStudy, window: int = 20, baseline=None, axes=None):
    """Mean ± std bands of the training curves per limit (left) and the spread of test scores (right)."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 3.6), width_ratios=(2.2, 1), constrained_layout=True)
    ax, ax2 = axes
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, T in enumerate(study.limits):
        r = study.results[T]
        mean, std = mean_std_band(r.episode_returns, window)
        ep = np.arange(1, mean.size + 1)
        ax.plot(ep, mean, color=colors[i], label=f"trained on {T} steps ({len(study.seeds)} seeds)")
        ax.fill_between(ep, mean - std, np.minimum(mean + std, T), color=colors[i], alpha=0.2, lw=0)
        ax.axhline(T, color=colors[i], ls=":", lw=1)
        scores = study.test_scores(T)
        jitter = np.random.default_rng(i).uniform(-0.15, 0.15, scores.size)
        ax2.plot(i + jitter, scores, "o", ms=4, color=colors[i], alpha=0.8)
        ax2.plot([i - 0.3, i + 0.3], [scores.mean()] * 2, color="k", lw=1.5)
    if baseline is not None:
        ax.axhline(baseline, color="gray", ls="--", lw=1, label="random policy (mean)")
    ax.set(xlabel="training episode", ylabel=f"return ({window}-episode mean)",
           title="training: mean ± std over seeds")
    ax.legend(loc="upper left", fontsize=8)
    ax2.set_xticks(range(len(study.limits)), [f"trained on {T}" for T in study.limits])
    ax2.set(xlim=(-0.6, len(study.limits) - 0.4), ylabel=f"mean test return ({study.test_steps} steps)",
            title="final policies, one dot per seed")
    return axes


# ---------------------------------------------------------------- studies
def _save(out: Path, name: str, data: dict) -> None:
    (out / f"{name}.json").write_text(json.dumps(data, indent=2, default=float))


def run_baseline(full: bool, out: Path) -> dict:
    """The random policy: episode lengths over many seeded episodes, for 200- and 500-step limits."""
    n = (FULL if full else BOOK)["baseline_episodes"]
    summary = {}
    for T in (200, 500):
        lengths = random_baseline(n, seed=0, max_episode_steps=T).lengths
        summary[f"limit_{T}"] = episode_stats(lengths)
        np.save(out / f"lengths_{T}.npy", lengths)
    summary["report001_average"] = REPORT001["random_average"]
    summary["report002_at_most"] = REPORT002["random_at_most"]
    _save(out, "baseline", summary)
    return summary


def _ci_dict(a, b, seed=0) -> dict:
    ci = bootstrap_diff_ci(a, b, seed=seed)
    sep = separation_rate(a, b, [3, 5, 10, 20, 30], seed=seed)
    return {"mean_a": float(np.mean(a)), "mean_b": float(np.mean(b)), "diff": ci.diff, "low": ci.low,
            "high": ci.high, "verdict": ci.verdict,
            "separation": {k: np.asarray(v).tolist() for k, v in sep.items()}}


def run_variance(full: bool, out: Path) -> dict:
    """REINFORCE, 30 seeds per training limit (200, 500): bands, test scores, report 002 Table 1."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    size = FULL if full else BOOK
    study = variance_study(size["n_seeds"], size["limits"], size["episodes"], size["eval_every"], size["eval_runs"],
                           size["test_episodes"], size["test_steps"])
    summary = {"sizes": {k: size[k] for k in ("n_seeds", "limits", "episodes", "eval_every", "eval_runs",
                                              "test_episodes", "test_steps")}}
    for T in study.limits:
        mean, std = mean_std_band(study.results[T].episode_returns, 20)
        entry = {"episodes_to_90pct_of_limit": first_reach(mean, 0.9 * T),
                 "final_band_mean": float(mean[-1]), "final_band_std": float(std[-1])}
        for tag, sampled in (("greedy", False), ("sampled", True)):
            scores = study.test_scores(T, sampled)
            entry[f"test_{tag}"] = dict(episode_stats(scores), solved=int(np.sum(scores >= 475)),
                                        scores=scores.tolist())
        summary[f"limit_{T}"] = entry
        np.save(out / f"episode_returns_{T}.npy", study.results[T].episode_returns)
        np.save(out / f"eval_returns_{T}.npy", study.results[T].eval_returns)
        np.save(out / f"test_returns_{T}.npy", study.test_returns[T])
    budgets = [b for b in size["table_budgets"] if b in study.results[200].eval_at]
    agents = {b: study.checkpoint_scores(200, b).mean(axis=1) for b in budgets}
    summary["table1"] = {
        "rows": table_rows(study, 200, budgets, size["table_agents"]),
        "all_agents": {str(b): dict(episode_stats(agents[b]), solved=int(np.sum(agents[b] >= 475)))
                       for b in budgets},
    }
    summary["compare"] = {
        "episodes_200_vs_500": _ci_dict(agents[budgets[0]], agents[budgets[-1]]),
        "limit_200_vs_500": _ci_dict(study.test_scores(200), study.test_scores(500), seed=1),
    }
    _save(out, "variance", summary)
    plot_variance(study, baseline=float(random_baseline(1000).lengths.mean()))
    plt.savefig(out / "variance.png", dpi=100)
    plt.close("all")
    return summary


def run_learning_rate(full: bool, out: Path) -> dict:
    """Two learning rates, S seeds each: bootstrap CI on the difference of mean test scores."""
    size = FULL if full else BOOK
    lrs, seeds = size["learning_rates"], range(size["lr_seeds"])
    configs = [ReinforceConfig(episodes=size["lr_episodes"], learning_rate=lr) for lr in lrs]
    results = train_configs(configs, seeds)
    tests = evaluate_policies([p for r in results for p in r.policies], size["test_episodes"], greedy=True)
    scores = tests.mean(axis=1).reshape(len(lrs), -1)
    summary = {
        "learning_rates": list(lrs), "seeds": size["lr_seeds"], "episodes": size["lr_episodes"],
        "scores": {str(lr): dict(episode_stats(s), solved=int(np.sum(s >= 475))) for lr, s in zip(lrs, scores)},
        "compare": _ci_dict(scores[0], scores[1]),
    }
    _save(out, "learning_rate", summary)
    return summary


STUDIES = {"baseline": run_baseline, "variance": run_variance, "learning_rate": run_learning_rate}
