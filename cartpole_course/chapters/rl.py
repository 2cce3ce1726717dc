"""The RL chapter's tables and figures: the variance study, report 002's Table 1, the claims.

Everything here reads a :class:`~cartpole_course.experiments.rl_basics.VarianceStudy`
(live, or stored in ``results/variance``) and plain arrays; nothing trains.
"""

from __future__ import annotations

import numpy as np

from ..experiments.rl_basics import VarianceStudy, first_reach
from ..rl.stats import mean_std, mean_std_band
from .claims import Claim
from .sources import REPORT001, REPORT002, REPORT002_TABLE1

__all__ = ["baseline_claims", "plot_variance", "table_rows", "three_agent_range", "training_claims"]


def table_rows(study: VarianceStudy, limit=200, budgets=(200, 300, 500), agents=3) -> list:
    """Report 002 Table 1 from a study: ``agents`` different seeds per training budget.

    Row ``i`` uses seeds ``i * agents, ..., i * agents + agents - 1`` after
    ``budgets[i]`` training episodes (a seed trained for 200 episodes *is* its
    longer run stopped at 200: the first episodes do not know how many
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


def three_agent_range(scores, agents=3, draws=20_000, seed=2, level=0.95):
    """The central ``level`` range of the average of ``agents`` agents drawn from ``scores``."""
    rng = np.random.default_rng(seed)
    means = rng.choice(np.asarray(scores, dtype=float), size=(draws, agents)).mean(axis=1)
    return tuple(np.quantile(means, [(1 - level) / 2, (1 + level) / 2]))


def plot_variance(study: VarianceStudy, window: int = 20, baseline=None, axes=None):
    """Mean ± std bands of the training curves per limit (left) and the spread of test scores (right)."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 3.6), width_ratios=(2.2, 1), constrained_layout=True)
    ax, ax2 = axes
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, T in enumerate(study.limits):
        mean, std = mean_std_band(study.episode_returns[T], window)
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


def baseline_claims(baseline, many) -> list:
    """The reports' claims about the random policy, from about a thousand and from many episode lengths."""
    baseline, many = np.asarray(baseline, dtype=float), np.asarray(many, dtype=float)
    r84, r110 = REPORT001["random_average"], REPORT002["random_at_most"]
    sem = baseline.std(ddof=1) / np.sqrt(baseline.size)
    return [
        Claim("001", "random policy: average reward 84", "84", f"mean {baseline.mean():.1f}",
              bool(abs(baseline.mean() - r84) < 2 * sem), "a mean within 2 standard errors"),
        Claim("001", "... the same 84 read as the maximum of a plot", "84",
              f"max of the first {min(300, baseline.size)}: {baseline[:300].max():.0f}",
              bool(abs(baseline[:300].max() - r84) <= 0.25 * r84),
              "within 25 % of the longest of a few hundred episodes"),
        Claim("002", f"random policy never above 110 ({baseline.size} episodes)", "110",
              f"max {baseline.max():.0f}", bool(baseline.max() <= r110)),
        Claim("002", f"... over {many.size} episodes", "110", f"max {many.max():.0f}", bool(many.max() <= r110)),
    ]


def training_claims(study: VarianceStudy, ci_episodes, table_agree) -> list:
    """The reports' claims about trained agents, from the variance study.

    Parameters
    ----------
    study : VarianceStudy
    ci_episodes : DiffCI
        200 against 500 training episodes (report 002's generalisation claim).
    table_agree : dict
        Training budget -> whether report 002's row average lies in our three-agent range.
    """
    s500, s200 = study.test_scores(500), study.test_scores(200)
    reach = {T: first_reach(mean_std_band(study.episode_returns[T], 20)[0], 0.9 * T) for T in study.limits}
    out = [
        Claim("001", "trained agent: average reward 500", "500",
              f"mean over seeds {s500.mean():.0f}, best {s500.max():.0f}", bool(s500.mean() >= 475),
              "the mean over seeds reaches 475"),
        Claim("001", "trained on 200 steps, tested on 500: 500", "500",
              f"{np.sum(s200 >= 475)}/{s200.size} seeds reach 475", bool(np.mean(s200 >= 475) >= 0.5),
              "at least half the seeds"),
        Claim("001", "repeated trainings differ", "yes", f"final scores {s500.min():.0f} to {s500.max():.0f}",
              bool(s500.max() - s500.min() > 100), "a spread of more than 100"),
        Claim("002", "shorter limits stabilise sooner", "yes",
              ", ".join(f"{T}: {'never' if reach[T] is None else reach[T] + 1}" for T in study.limits),
              None if reach[200] is None else bool(reach[500] is None or reach[200] < reach[500]),
              "episodes until the mean curve reaches 90 % of its limit" if reach[200] is not None
              else "the 200-step curve never reaches 90 %"),
    ]
    if None in reach.values():
        out.append(Claim("002", "... after episodes proportional to the limit", "yes", "500 never reaches 90 %",
                         None, "not measurable: the 500-step mean curve never reaches 90 % of 500"))
    else:
        ratio = (reach[500] + 1) / (reach[200] + 1)
        out.append(Claim("002", "... after episodes proportional to the limit", "x 2.5", f"ratio {ratio:.1f}",
                         bool(1.5 <= ratio <= 4), "a ratio between 1.5 and 4"))
    out += [
        Claim("002", "Table 1 row averages", "3 rows",
              f"{sum(table_agree.values())}/{len(table_agree)} in our 3-agent range",
              bool(all(table_agree.values())), "every row inside the central 95 %"),
        Claim("002", "more training episodes generalise better", "yes",
              f"{ci_episodes.diff:+.0f}, 95 % CI [{ci_episodes.low:.0f}, {ci_episodes.high:.0f}]",
              True if ci_episodes.low > 0 else (None if ci_episodes.high >= 0 else False),
              "the interval excludes 0" if ci_episodes.low > 0 or ci_episodes.high < 0
              else "the interval contains 0: the data cannot tell"),
    ]
    return out
