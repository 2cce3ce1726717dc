"""Reward design (chapter 8): the reports' rewards trained with REINFORCE and tested, one study each.

``python -m cartpole_course.experiments balance --full`` (and ``oscillation``,
``biased``, ``slide``) runs a study at the reports' size (:data:`FULL`); the
book runs :data:`BOOK`. Each study trains ``runs`` seeds of REINFORCE
(:func:`cartpole_course.rl.train_batched`) on one reward and tests the trained
policies on fresh episodes, every policy on the same initial states
(:func:`cartpole_course.rl.analysis.evaluate_policies`):

* ``balance``: report ``001``'s Algorithm 1 for x0 = 0 and x0 = -1;
* ``oscillation``: report ``001``'s Algorithm 2 (previous state) and "v2",
  tested on 1000-step episodes as in its Table 1;
* ``biased``: report ``002``'s Eq. 2 with C = :data:`C_BIASED`;
* ``slide``: report ``002``'s Eq. 3 with checkpoints, one-hot inputs and the
  extra sigmoid layer, trained on 2500-step episodes and tested on 3000.

Report ``001`` does not say which weights it tested; we test the final ones.
Report ``002`` keeps the weights of the best training episode (early
stopping); we test those for its rewards (and the final ones too, for the slide).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..rl.analysis import (checkpoints_reached, concat_results, evaluate_policies, fit_sine, train_many,
                           turning_points)
from ..rl.rewards import get_reward
from ..rl.stats import mean_std_band, moving_average

__all__ = ["BOOK", "C_BIASED", "FULL", "SPECS", "STUDIES", "TEST_SEED", "Budget", "RewardRuns", "balance_study",
           "best_run", "biased_study", "claims", "format_claims", "oscillation_study", "plot_band", "plot_runs",
           "plot_trace", "run_studies", "slide_study", "slide_traces", "slider", "summarise"]

TEST_SEED = 10_000
"""Test episode e starts from ``reset(seed=TEST_SEED + e)``; training uses seeds 0, 1, ..."""
C_BIASED = 1.0
"""Our choice of C for report 002's biased reward (the report leaves it open)."""


@dataclass(frozen=True)
class Budget:
    """How big a study is."""

    runs: int
    """Independent trainings (seeds 0 .. runs - 1)."""
    episodes: int
    """Training episodes per run."""
    max_episode_steps: int
    """Step limit of the training episodes."""
    test_episodes: int
    """Test episodes per trained policy."""
    test_steps: int
    """Step limit of the test episodes."""

    def describe(self) -> str:
        return (f"{self.runs} runs × {self.episodes} episodes of at most {self.max_episode_steps} steps, "
                f"tested on {self.test_episodes} episodes of {self.test_steps} steps per run")


#: The reports' sizes (report 001 trains one model per reward; we train 10 runs).
FULL = {"balance": Budget(10, 1000, 500, 100, 500), "oscillation": Budget(10, 1000, 500, 100, 1000),
        "biased": Budget(10, 1000, 500, 100, 500), "slide": Budget(10, 2750, 2500, 100, 3000)}
#: What the book runs (about 100 s for the whole chapter on two cores).
BOOK = {"balance": Budget(4, 400, 500, 20, 500), "oscillation": Budget(10, 300, 500, 20, 1000),
        "biased": Budget(4, 400, 500, 20, 500), "slide": Budget(4, 300, 2500, 10, 3000)}


@dataclass
class RewardRuns:
    """The runs of one reward: the training (a BatchedResult) and the tests of their policies."""

    label: str
    reward: str
    reward_kwargs: dict
    budget: Budget
    result: object
    """:class:`~cartpole_course.rl.BatchedResult`."""
    tests: object
    """:class:`~cartpole_course.rl.EpisodeBatch`, runs × test episodes, run by run."""
    weights: str
    """"final" or "best" (the weights tested)."""

    def per_run(self, name: str) -> np.ndarray:
        """A field of the tests (``"lengths"``, ``"returns"``, ``"max_speed"``, ``"states"``, ...),
        shaped (runs, test episodes, ...)."""
        value = getattr(self.tests, name)
        return value.reshape(self.budget.runs, self.budget.test_episodes, *value.shape[1:])

    def positions(self) -> np.ndarray:
        """Cart position after every test step of every run, pooled (NaN dropped)."""
        x = self.tests.states[:, 1:, 0]
        return x[np.isfinite(x)]


#: The trainings of each study: (label, reward, reward parameters, weights tested, extra sigmoid layer).
SPECS = {
    "balance": [(0.0, "balance", {"x0": 0.0}, "final", False), (-1.0, "balance", {"x0": -1.0}, "final", False)],
    "oscillation": [("oscillation", "oscillation", {}, "final", False),
                    ("oscillation_v2", "oscillation_v2", {}, "final", False)],
    "biased": [("biased", "biased", {"c": C_BIASED}, "best", False)],
    "slide": [("slide", "slide", {}, "best", True)],
}


def _config(reward, kwargs, budget, extra_sigmoid_layer=False):
    from ..rl import ReinforceConfig

    return ReinforceConfig(episodes=budget.episodes, max_episode_steps=budget.max_episode_steps, reward=reward,
                           reward_kwargs=dict(kwargs), extra_sigmoid_layer=extra_sigmoid_layer, progress=False)


def _test(label, reward, kwargs, budget, result, weights):
    policies = result.best_policies if weights == "best" else result.policies
    tests = evaluate_policies(policies, budget.test_episodes, TEST_SEED, reward=reward, reward_kwargs=kwargs,
                              max_episode_steps=budget.test_steps, record_states=True)
    return RewardRuns(label, reward, dict(kwargs), budget, result, tests, weights)


def run_studies(names, budgets=None, n_jobs: int = 2) -> dict:
    """Train and test the studies ``names`` together, every training side by side on ``n_jobs`` processes.

    A study with a single training (biased, slide) is split into ``n_jobs``
    parts by seeds. The longest jobs go first. The results do not depend on
    ``n_jobs``.

    Returns
    -------
    dict
        Study name -> {label: RewardRuns}; the slide study's labels are
        "best" and "final" (the weights tested, from the same training).
    """
    budgets = BOOK if budgets is None else budgets
    unknown = [n for n in names if n not in SPECS]
    if unknown:
        raise ValueError(f"unknown studies {unknown}; known: {sorted(SPECS)}")
    jobs, where = [], []
    for name in names:
        b = budgets[name]
        for i, (_, reward, kwargs, _, sigmoid) in enumerate(SPECS[name]):
            parts = n_jobs if (len(SPECS[name]) == 1 and n_jobs > 1) else 1
            for chunk in np.array_split(np.arange(b.runs), min(parts, b.runs)):
                cost = len(chunk) ** 0.5 * b.episodes * b.max_episode_steps
                jobs.append((cost, _config(reward, kwargs, b, sigmoid), chunk.tolist()))
                where.append((name, i))
    order = sorted(range(len(jobs)), key=lambda j: -jobs[j][0])
    results = train_many([jobs[j][1:] for j in order], n_jobs=n_jobs)
    parts = {}
    for j, res in zip(order, results):
        parts.setdefault(where[j], []).append((jobs[j][2][0], res))
    out = {}
    for name in names:
        study = out.setdefault(name, {})
        for i, (label, reward, kwargs, weights, _) in enumerate(SPECS[name]):
            result = concat_results([r for _, r in sorted(parts[(name, i)], key=lambda p: p[0])])
            for w in (("best", "final") if name == "slide" else (weights,)):
                study[w if name == "slide" else label] = _test(label, reward, kwargs, budgets[name], result, w)
    return out


def balance_study(budget: Budget, n_jobs: int = 2) -> dict:
    """Report 001's Algorithm 1 for x0 = 0 and x0 = -1: ``{x0: RewardRuns}``."""
    return run_studies(["balance"], {"balance": budget}, n_jobs)["balance"]


def oscillation_study(budget: Budget, n_jobs: int = 2) -> dict:
    """Report 001's Algorithm 2 and v2: ``{"oscillation": RewardRuns, "oscillation_v2": RewardRuns}``."""
    return run_studies(["oscillation"], {"oscillation": budget}, n_jobs)["oscillation"]


def biased_study(budget: Budget, n_jobs: int = 2) -> dict:
    """Report 002's Eq. 2 with C = :data:`C_BIASED`, best weights tested: ``{"biased": RewardRuns}``."""
    return run_studies(["biased"], {"biased": budget}, n_jobs)["biased"]


def slide_study(budget: Budget, n_jobs: int = 2) -> dict:
    """Report 002's slide task: ``{"best": RewardRuns, "final": RewardRuns}`` (one training, two weights)."""
    return run_studies(["slide"], {"slide": budget}, n_jobs)["slide"]


# ----------------------------------------------------------------- summaries
LEARN_WINDOW = 50
"""Episodes in the moving average of the training curves."""
SWEEP = 1.0
"""A turn counts after a sweep of at least this many metres (:func:`~cartpole_course.rl.analysis.turning_points`)."""


def learned_at(runs: RewardRuns, fraction: float = 0.9) -> np.ndarray:
    """Per run: first episode at which the moving average of the training episode length reaches
    ``fraction`` of the step limit; ``budget.episodes + 1`` for a run that never gets there."""
    lengths = moving_average(runs.result.episode_lengths.astype(float), LEARN_WINDOW)
    hit = lengths >= fraction * runs.budget.max_episode_steps
    return np.where(hit.any(axis=1), hit.argmax(axis=1) + 1, runs.budget.episodes + 1)


def failed_runs(runs: RewardRuns, below: float = 100.0) -> int:
    """Runs whose training episodes of the last tenth last fewer than ``below`` steps on average
    (a random policy lasts about 22)."""
    tail = max(1, runs.budget.episodes // 10)
    return int(np.sum(runs.result.episode_lengths[:, -tail:].mean(axis=1) < below))


def spikiness(runs: RewardRuns) -> float:
    """Median over runs of mean |G_(e+1) - G_e| / |mean G| over the second half of training."""
    g = runs.result.episode_returns[:, runs.budget.episodes // 2:]
    return float(np.median(np.abs(np.diff(g, axis=1)).mean(axis=1) / np.abs(g.mean(axis=1))))


def slide_traces(runs: RewardRuns) -> dict:
    """Per run: checkpoints per test episode, the share of test episodes that reach the step limit,
    and, for its longest test episode, the sine fit of x(t) (NaN unless the episode covers two
    periods) and the median |x_dot| where x(t) crosses 0."""
    dt = runs.result.config.params.dt
    states, lengths = runs.per_run("states"), runs.per_run("lengths")
    out = {"checkpoints": checkpoints_reached(runs.per_run("rewards")).mean(axis=1),
           "full_length": (lengths >= runs.budget.test_steps).mean(axis=1),
           "episode": [], "r2": [], "period": [], "amplitude": [], "peak_speed": []}
    for k in range(runs.budget.runs):
        e = int(np.argmax(lengths[k]))
        x, v = states[k, e, : lengths[k, e] + 1, 0], states[k, e, : lengths[k, e] + 1, 1]
        fit = fit_sine(dt * np.arange(x.size), x) if x.size >= 8 else None
        if fit is not None and not fit.period <= dt * x.size / 2:
            fit = None  # a drift, not an oscillation
        crossings = np.flatnonzero(np.diff(np.sign(x)) != 0)
        out["episode"].append(e)
        for key in ("r2", "period", "amplitude"):
            out[key].append(np.nan if fit is None else getattr(fit, key))
        out["peak_speed"].append(float(np.median(np.abs(v[crossings]))) if crossings.size else np.nan)
    return {k: np.asarray(v) for k, v in out.items()}


def summarise(runs: RewardRuns) -> dict:
    """The numbers of one reward's runs (arrays: one entry per run)."""
    tail = max(1, runs.budget.episodes // 10)
    out = {"budget": runs.budget.describe(), "weights": runs.weights,
           "test_length": runs.per_run("lengths").mean(axis=1),
           "test_return": runs.per_run("returns").mean(axis=1),
           "max_speed": runs.per_run("max_speed").max(axis=1),
           "train_return_last_tenth": runs.result.episode_returns[:, -tail:].mean(axis=1),
           "learned_at": learned_at(runs), "failed_runs": failed_runs(runs), "spikiness": spikiness(runs),
           "turns": turning_points(runs.per_run("states")[..., 0], SWEEP).mean(axis=1),
           "train_seconds": runs.result.seconds, "env_steps": runs.result.env_steps}
    x = runs.per_run("states")[:, :, 1:, 0].reshape(runs.budget.runs, -1)
    target = runs.reward_kwargs.get("x0", runs.reward_kwargs.get("c"))
    if target is not None:
        d = [np.abs(xk[np.isfinite(xk)] - target) for xk in x]
        out.update(target=target, mean_x=float(np.nanmean(x)), median_distance=np.array([np.median(dk) for dk in d]),
                   within_025=np.array([np.mean(dk <= 0.25) for dk in d]))
    if runs.reward == "slide":
        out.update({f"trace_{k}": v for k, v in slide_traces(runs).items()})
    return out


def best_run(runs: RewardRuns) -> int:
    """The run with the highest mean test return."""
    return int(np.argmax(runs.per_run("returns").mean(axis=1)))


def slider(runs: RewardRuns) -> int:
    """The slide run that reaches the most checkpoints per test episode (ties: the higher test return)."""
    cps = checkpoints_reached(runs.per_run("rewards")).mean(axis=1)
    ret = runs.per_run("returns").mean(axis=1)
    return int(np.lexsort((ret, cps))[-1])


def claims(studies: dict) -> list:
    """The reports' claims beside ours: rows ``(source, claim, report, ours, agree)``.

    ``agree`` is "yes", "no", or "n/a" when the budget cannot test the claim.
    """
    rows = []

    def row(source, claim, report, ours, ok, testable=True):
        rows.append((source, claim, report, ours, ("yes" if ok else "no") if testable else "n/a"))

    if "balance" in studies:
        b0, b1 = (summarise(studies["balance"][x0]) for x0 in (0.0, -1.0))
        n = studies["balance"][0.0].budget.episodes
        m0, m1 = np.median(b0["learned_at"]), np.median(b1["learned_at"])

        def ep(m):
            return f"> {n}" if m > n else f"{m:.0f}"

        row("001", "x0 = 0: good policy by episode ~400", "~400", f"median {ep(m0)}", m0 <= 400, n >= 400)
        row("001", "x0 = -1 learns more slowly", "~800 vs ~400", f"{ep(m1)} vs {ep(m0)}", m1 > m0, min(m0, m1) <= n)
        r0, r1 = np.median(b0["test_return"]), np.median(b1["test_return"])
        row("001", "test return ~333 (500 steps), both x0", "~333",
            f"{r0:.0f} / {r1:.0f}", all(abs(r - 333) <= 0.2 * 333 for r in (r0, r1)))
        l0, l1 = np.median(b0["test_length"]), np.median(b1["test_length"])
        row("001", "test episodes last 500 steps, both x0", "500", f"{l0:.0f} / {l1:.0f}", min(l0, l1) >= 490)
        d0, d1 = np.median(b0["median_distance"]), np.median(b1["median_distance"])
        row("001", "the cart stays near x0 (the goal)", "-", f"|x - x0| {d0:.2f} / {d1:.2f} m",
            max(d0, d1) < 0.5)
    if "oscillation" in studies:
        a, v2 = (summarise(studies["oscillation"][k]) for k in ("oscillation", "oscillation_v2"))
        sa, sv = np.median(a["max_speed"]), np.median(v2["max_speed"])
        row("001", "Alg. 2 reaches a higher top speed than v2", "3.27 vs 2.07 m/s", f"{sa:.2f} vs {sv:.2f} m/s",
            sa > sv)
        la, lv = np.median(a["test_length"]), np.median(v2["test_length"])
        row("001", "Alg. 2's test episodes are shorter (of 1000)", "432 vs 681", f"{la:.0f} vs {lv:.0f}", la < lv)
        runs = studies["oscillation"]["oscillation"].budget.runs
        row("001", "some Alg. 2 trainings fail completely", "some of 10", f"{a['failed_runs']} of {runs}",
            a["failed_runs"] >= 1)
        ta, tv = np.median(a["turns"]), np.median(v2["turns"])
        row("001", f"both make the cart turn after a {SWEEP:g} m sweep", "yes", f"{ta:.1f} / {tv:.1f} turns per test",
            min(ta, tv) >= 1)
        row("001", "v2's training curve is spikier", "-", f"{v2['spikiness']:.2f} vs {a['spikiness']:.2f}",
            v2["spikiness"] > a["spikiness"])
    if "biased" in studies:
        bz = summarise(studies["biased"]["biased"])
        w = np.median(bz["within_025"])
        row("002", f"biased (C = {bz['target']:g}): the cart stays near C", "-",
            f"{100 * w:.0f} % of the time within 0.25 m", w >= 0.5)
    if "slide" in studies:
        best, final = studies["slide"]["best"], studies["slide"]["final"]
        sb = summarise(best)
        last = sb["train_return_last_tenth"]
        cv = float(np.std(last) / abs(np.mean(last)))
        row("002", "slide: extreme variance between runs", "-", f"CV of final returns {cv:.2f}", cv >= 0.5)
        k = slider(best)
        cps = sb["trace_checkpoints"][k]
        sliding = cps >= 4
        row("002", "slide: a trained policy slides end to end", "-", f"run {k}: {cps:.1f} checkpoints per test",
            sliding)
        r2 = sb["trace_r2"][k]
        row("002", "slide: x(t) like a harmonic oscillator", "-",
            "no oscillation" if np.isnan(r2) else f"run {k}: sine fit R² = {r2:.2f}", sliding and r2 >= 0.8)
        sp = sb["trace_peak_speed"][k]
        row("002", "slide: |x_dot| near 1.5 m/s", "~1.5", f"run {k}: {sp:.2f} m/s at x = 0",
            sliding and abs(sp - 1.5) <= 0.3)
        full = sb["trace_full_length"][k]
        row("002", "slide: 2500-step training holds for 3000", "yes",
            f"run {k}: {100 * full:.0f} % of tests reach 3000", full >= 0.9)
        rb, rf = np.median(sb["test_return"]), np.median(summarise(final)["test_return"])
        row("002", "early stopping: best weights beat final", "-", f"median test return {rb:.0f} vs {rf:.0f}",
            rb > rf)
    return rows


def format_claims(rows) -> str:
    """The claims as a fixed-width table."""
    head = ("", "claim", "report", "ours", "agree?")
    widths = [max(len(str(r[i])) for r in [head, *rows]) for i in range(5)]
    lines = ["  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip() for r in [head, *rows]]
    return "\n".join(lines)


# --------------------------------------------------------------------- plots
def plot_band(ax, runs: RewardRuns, what: str = "episode_returns", window: int = LEARN_WINDOW, **kw):
    """Mean ± std over runs of a training curve (moving average of ``window`` episodes)."""
    mean, std = mean_std_band(getattr(runs.result, what).astype(float), window)
    e = np.arange(1, mean.size + 1)
    line, = ax.plot(e, mean, **kw)
    ax.fill_between(e, mean - std, mean + std, color=line.get_color(), alpha=0.2, lw=0)
    ax.set_xlabel("training episode")
    return line


def plot_runs(ax, runs: RewardRuns, what: str = "episode_returns", window: int = 20, **kw):
    """Every run's training curve (moving average), one line each: the variance between trainings."""
    for c in moving_average(getattr(runs.result, what).astype(float), window):
        ax.plot(np.arange(1, c.size + 1), c, lw=1, **kw)
    ax.set_xlabel("training episode")


def plot_trace(ax, runs: RewardRuns, run: int, episode: int | None = None, seconds: float | None = None, **kw):
    """x(t) of one test episode of one run (default: its longest); the slide task's checkpoints dotted."""
    states, lengths = runs.per_run("states"), runs.per_run("lengths")
    e = int(np.argmax(lengths[run])) if episode is None else episode
    dt = runs.result.config.params.dt
    n = lengths[run, e] + 1 if seconds is None else min(lengths[run, e] + 1, int(round(seconds / dt)) + 1)
    ax.plot(dt * np.arange(n), states[run, e, :n, 0], **kw)
    if runs.reward == "slide":
        for c in get_reward("slide").checkpoints:
            ax.axhline(c, color="k", ls=":", lw=0.8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("x (m)")
    return e


# ------------------------------------------------------------ command line
def _jsonable(value):
    """Plain JSON values; NaN becomes null (strict JSON has no NaN)."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.integer, np.floating, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def _run(name: str, full: bool, out: Path) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import torch

    budget = (FULL if full else BOOK)[name]
    study = run_studies([name], {name: budget})[name]
    summary = {str(label): summarise(runs) for label, runs in study.items()}
    summary["claims"] = [dict(zip(("source", "claim", "report", "ours", "agree"), r))
                         for r in claims({name: study})]
    out = Path(out)
    items = list(study.items())
    fig, axes = plt.subplots(2, len(items), figsize=(5.5 * len(items), 6.5), squeeze=False)
    for j, (label, runs) in enumerate(items):
        plot_runs(axes[0, j], runs)
        axes[0, j].set_title(f"{name} {label}: training return, each run")
        if runs.reward == "slide":
            plot_trace(axes[1, j], runs, slider(runs), seconds=30)
        else:
            axes[1, j].hist(runs.positions(), bins=60, range=(-2.4, 2.4))
            axes[1, j].set_xlabel("x (m), every test step")
        np.savez_compressed(out / f"training_{label}.npz", returns=runs.result.episode_returns,
                            lengths=runs.result.episode_lengths, test_lengths=runs.per_run("lengths"),
                            test_returns=runs.per_run("returns"))
    fig.tight_layout()
    fig.savefig(out / "figure.png", dpi=120)
    first = items[0][1].result
    torch.save({"best": [p.state_dict() for p in first.best_policies],
                "final": [p.state_dict() for p in first.policies]} if name == "slide" else
               {str(label): [p.state_dict() for p in runs.result.policies] for label, runs in items},
               out / "policies.pt")
    summary = _jsonable(summary)
    (out / "results.json").write_text(json.dumps(summary, indent=2, allow_nan=False))
    print(format_claims(claims({name: study})))
    return summary


def _runner(name):
    def run(full: bool, out: Path) -> dict:
        return _run(name, full, out)

    run.__doc__ = f"Chapter 8, the {name} reward(s); --full: {FULL[name].describe()}."
    return run


STUDIES = {name: _runner(name) for name in SPECS}
